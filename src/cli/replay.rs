//! `lidartrack replay`: sends a capture's Velodyne data (and optionally position) packets over UDP with their recorded
//! timing (scaled by `--rate`), as a live sensor would, for `run --udp` or other drivers.

use std::net::SocketAddr;
use std::path::PathBuf;

use clap::Args;
use lidartrack::sensor::pcap::CaptureFilter;

#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  lidartrack replay drive.pcap --to 127.0.0.1:2368\n  \
    lidartrack replay drive.pcap --to 127.0.0.1:2368 --rate 0.5\n  \
    lidartrack replay drive.pcap --to 127.0.0.1:2368 --drop-fraction 0.05 --seed 7\n  \
    lidartrack replay drive.pcap --to 127.0.0.1:2368 --reorder-window 8\n  \
    lidartrack replay drive.pcap --to 127.0.0.1:2368 --from-packet 450"
)]
pub struct ReplayArgs {
    /// The capture (pcap or pcapng).
    capture: PathBuf,
    /// Destination address and port.
    #[arg(long, default_value = "127.0.0.1:2368")]
    to: SocketAddr,
    /// Also send the capture's position (GPS) packets to this address (for `run --gps-udp`).
    #[arg(long, value_name = "ADDR:PORT")]
    gps_to: Option<SocketAddr>,
    /// Speed factor: 1.0 = as recorded, 2.0 = twice as fast.
    #[arg(long, default_value_t = 1.0)]
    rate: f64,
    /// Longest pause between two records, recorded seconds; longer gaps (a paused or joined
    /// capture, a broken timestamp) are shortened to it, with a warning.
    #[arg(long, default_value_t = lidartrack::sensor::udp::DEFAULT_MAX_GAP_S, value_name = "SECONDS",
          value_parser = super::non_negative, conflicts_with = "honour_gaps")]
    max_gap: f64,
    /// Wait for every gap as recorded, however long.
    #[arg(long)]
    honour_gaps: bool,
    /// Testing a receiver: drop this fraction of the data packets at random (0.05 = 5 %).
    #[arg(long, default_value_t = 0.0, value_name = "FRACTION", value_parser = parse_fraction)]
    drop_fraction: f64,
    /// Testing a receiver: send the data packets in blocks of N, each block shuffled.
    #[arg(long, default_value_t = 0, value_name = "N")]
    reorder_window: usize,
    /// Seed of --drop-fraction and --reorder-window.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Start with the capture's data packet K (0 = the first), as a sender started mid-way.
    #[arg(long, default_value_t = 0, value_name = "K")]
    from_packet: u64,
    /// Stop after N data packets (from --from-packet), as a sender that stops mid-way.
    #[arg(long, value_name = "N")]
    packets: Option<u64>,
    #[command(flatten)]
    config: super::flags::ConfigFlag,
}

fn parse_fraction(s: &str) -> Result<f64, String> {
    super::number(s, |v| (0.0..=1.0).contains(&v), "in [0, 1]")
}

pub fn run(args: ReplayArgs) -> anyhow::Result<()> {
    let config = args.config.load()?;
    let filter = CaptureFilter::from_config(&config.velodyne)?;
    let max_gap_s = (!args.honour_gaps).then_some(args.max_gap);
    let bar = super::progress::Progress::new("replay", "packets", None);
    let faults = lidartrack::sensor::udp::ReplayFaults {
        drop_fraction: args.drop_fraction,
        reorder_window: args.reorder_window,
        seed: args.seed,
        first_packet: args.from_packet,
        max_packets: args.packets,
    };
    let stats = lidartrack::sensor::udp::replay_with_faults(
        &args.capture,
        args.to,
        args.gps_to,
        args.rate,
        max_gap_s,
        &filter,
        &faults,
        |_| bar.inc(),
    )?;
    drop(bar);
    if stats.capped_gaps > 0 {
        eprintln!(
            "warning: {}: {} gap(s) between records longer than {} s shortened to it \
             ({:.3} s of recorded time skipped; --honour-gaps waits for them)",
            args.capture.display(),
            stats.capped_gaps,
            args.max_gap,
            stats.capped_s
        );
    }
    let positions = match args.gps_to {
        Some(p) => format!(" and {} position packets to {p}", stats.sent_positions),
        None => String::new(),
    };
    eprintln!(
        "sent {} packets to {}{positions} in {:.2} s; dropped on purpose: {}; sent out of \
         order: {}; not sent: {}",
        stats.sent, args.to, stats.duration_s, stats.dropped, stats.reordered, stats.skipped
    );
    Ok(())
}
