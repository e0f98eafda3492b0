//! `lidartrack run`: any supported input through the whole pipeline to track files, with
//! metrics when ground truth is known.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{bail, Context};
use clap::Args;
use lidartrack::config::Config;
use lidartrack::formats::rosbag::PoseSelector;
use lidartrack::input::InputSpec;
use lidartrack::run::{run_input_with_progress, RunOptions};

#[derive(Debug, Args)]
#[command(after_help = "Examples:\n  \
    lidartrack simulate --out out/sim && lidartrack run --input out/sim --out out/run\n  \
    lidartrack run --input scans/ --poses poses.csv --rate 10 --sensor hdl64e --out out/run\n  \
    lidartrack run --input out/sim --mode conventional --config my.toml --out out/conv\n  \
    lidartrack run --input drive.pcap --out out/drive --mcap out/drive.mcap\n  \
    lidartrack run --input bag/ --topic /velodyne_packets --pose-topic /odom --out out/bag\n  \
    lidartrack run --udp 0.0.0.0:2368 --idle-timeout 0 --out out/live\n  \
    lidartrack run --udp 0.0.0.0:2368 --idle-timeout 0 --foxglove-ws --out out/live\n  \
    lidartrack run --input drive.pcap --foxglove-ws --realtime --out out/drive\n\n\
Inputs: a folder written by `lidartrack simulate` (scans, GPS/INS poses and ground truth are\n\
picked up by themselves); a folder of .pcd / .bin scans in name order with --poses\n\
(CSV time,x,y,yaw or KITTI odometry 3x4 rows), timed by its times.txt or else by --rate; a Velodyne pcap/pcapng capture\n\
(ego poses from its GPRMC position packets, else --poses); a ROS 2 bag folder (PointCloud2\n\
or VelodyneScan --topic; poses from --pose-topic or the tf chain --world-frame ->\n\
--vehicle-frame, else the bag's first Odometry/PoseStamped/tf); or --udp for a live sensor\n\
(ends after --idle-timeout seconds without packets, or on Ctrl-C or SIGTERM, which write\n\
every output as at the normal end). Without poses the vehicle\n\
frame is the world frame (a warning says so).\n\
Outputs in --out: tracks.csv (frame,id,x,y,...), tracks.jsonl (full state and covariance),\n\
metrics.json when ground truth is known (as `lidartrack eval --json`).\n\
Live view: with --foxglove-ws, open Foxglove, Open connection, Foxglove WebSocket,\n\
ws://127.0.0.1:8765; Ctrl-C ends the run cleanly (the files are written).")]
pub struct RunArgs {
    /// Input: a simulation folder, a folder of scans, a Velodyne pcap/pcapng capture or a
    /// ROS 2 bag folder.
    #[arg(long, value_name = "PATH")]
    input: Option<PathBuf>,
    /// Live Velodyne sensor: receive its data packets on this address (e.g. 0.0.0.0:2368).
    #[arg(long, value_name = "ADDR:PORT", conflicts_with = "input")]
    udp: Option<SocketAddr>,
    /// Live sensor: also receive its position (GPS) packets on this address (the sensor sends
    /// them to port 8308, e.g. 0.0.0.0:8308) and take the ego pose from their $GPRMC fixes;
    /// scans before the first valid fix are skipped and counted.
    #[arg(long, value_name = "ADDR:PORT", requires = "udp")]
    gps_udp: Option<SocketAddr>,
    /// Live sensor: stop after this many seconds without a packet (0 = wait until Ctrl-C; at
    /// most one week).
    #[arg(long, default_value_t = 10.0, value_name = "SECONDS", value_parser = parse_idle_timeout)]
    idle_timeout: f64,
    /// ROS 2 bag: the PointCloud2 or VelodyneScan topic (default: the bag's only one).
    #[arg(long, value_name = "TOPIC")]
    topic: Option<String>,
    /// ROS 2 bag: the Odometry, PoseStamped or /tf topic of the ego pose.
    #[arg(long, value_name = "TOPIC")]
    pose_topic: Option<String>,
    /// ROS 2 bag: the fixed world frame of the ego pose (tf chain, or header frame filter).
    #[arg(long, value_name = "FRAME")]
    world_frame: Option<String>,
    /// ROS 2 bag: the vehicle frame of the ego pose.
    #[arg(long, value_name = "FRAME")]
    vehicle_frame: Option<String>,
    /// Also write a Foxglove MCAP: points with segment labels, track boxes, the ego transform.
    #[arg(long, value_name = "FILE.mcap")]
    mcap: Option<PathBuf>,
    /// Live view: serve what --mcap writes (same topics and schemas) over the Foxglove
    /// WebSocket protocol as the frames are processed. Default address 127.0.0.1:8765, reachable
    /// from this machine only; give e.g. 0.0.0.0:8765 to let other machines connect.
    #[arg(
        long,
        value_name = "ADDR:PORT",
        num_args = 0..=1,
        default_missing_value = DEFAULT_FOXGLOVE_WS,
    )]
    foxglove_ws: Option<SocketAddr>,
    /// With --foxglove-ws: hold the first frame until a Foxglove client subscribes, so it sees
    /// the whole run.
    #[arg(long, requires = "foxglove_ws")]
    foxglove_wait: bool,
    /// Process the frames no faster than their timestamps, so an offline input plays at its
    /// recorded speed (for --foxglove-ws; gaps over 1 s are shortened to 1 s).
    #[arg(long)]
    realtime: bool,
    /// Ego poses (vehicle → world): CSV time,x,y,yaw (seconds, metres, radians) or KITTI
    /// odometry rows. Without poses the vehicle frame is taken as the world frame.
    #[arg(long, value_name = "FILE")]
    poses: Option<PathBuf>,
    /// Frame rate of a folder of scans without a times.txt, hertz: numbered scans (000007.bin)
    /// are at (number − first number) / rate, others at their position in name order / rate.
    #[arg(long, default_value_t = 10.0, value_name = "HZ")]
    rate: f64,
    #[command(flatten)]
    sensor: super::flags::SensorFlag,
    #[command(flatten)]
    config: super::flags::ConfigFlag,
    #[command(flatten)]
    mode: super::flags::ModeFlag,
    /// Ground truth CSV frame,id,x,y (world metres) to score against.
    #[arg(long, value_name = "GT.csv")]
    gt: Option<PathBuf>,
    /// Matching distance for the metrics, metres.
    #[arg(long, default_value_t = 1.0, value_name = "METRES")]
    max_dist: f64,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

/// `--foxglove-ws` without an address: Foxglove's usual port, on loopback only, so a live view
/// is not served to the network unless the user says so.
const DEFAULT_FOXGLOVE_WS: &str = "127.0.0.1:8765";

/// Longest `--idle-timeout`: a week. Longer is "wait until Ctrl-C" in practice, which `0` says.
const MAX_IDLE_TIMEOUT_S: f64 = 7.0 * 86_400.0;

/// `--idle-timeout`: a number of seconds in [0, one week]. Negative and NaN used to mean "wait
/// forever" silently, and 1e30 panicked converting to a Duration.
fn parse_idle_timeout(s: &str) -> Result<f64, String> {
    super::number(
        s,
        |v| (0.0..=MAX_IDLE_TIMEOUT_S).contains(&v),
        &format!("in [0, {MAX_IDLE_TIMEOUT_S}] seconds (0 = wait until Ctrl-C)"),
    )
}

fn input_spec(args: &RunArgs) -> InputSpec {
    InputSpec {
        path: args.input.clone(),
        udp: args.udp,
        udp_position: args.gps_udp,
        poses: args.poses.clone(),
        rate_hz: args.rate,
        sensor: args.sensor.model,
        topic: args.topic.clone(),
        bag_poses: PoseSelector {
            topic: args.pose_topic.clone(),
            world_frame: args.world_frame.clone(),
            vehicle_frame: args.vehicle_frame.clone(),
        },
        idle_timeout: (args.idle_timeout > 0.0)
            .then(|| std::time::Duration::from_secs_f64(args.idle_timeout)),
    }
}

pub fn run(args: RunArgs) -> anyhow::Result<()> {
    let cfg = args
        .config
        .resolve(Config::default, Some(&args.sensor), Some(&args.mode))?;
    if args.input.is_none() == args.udp.is_none() {
        bail!("give exactly one of --input PATH and --udp ADDR");
    }
    // Ctrl-C (SIGINT), SIGTERM and SIGHUP end a live run cleanly, also while the sensor is
    // quiet (the source checks the flag between its 0.1 s receive timeouts): every file is
    // written as at the normal end, exit 0. A second signal exits at once with 130.
    // Also for a live view of an offline input, which a user watches and may cut short.
    let stop = Arc::new(AtomicBool::new(false));
    if args.udp.is_some() || args.foxglove_ws.is_some() {
        let s = stop.clone();
        ctrlc::set_handler(move || {
            if s.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        })
        .context("installing the Ctrl-C handler")?;
    }
    let opts = RunOptions {
        input: input_spec(&args),
        out_dir: args.out.clone(),
        mcap: args.mcap.clone(),
        foxglove_ws: args.foxglove_ws,
        wait_for_viewer: args.foxglove_wait,
        realtime: args.realtime,
        ground_truth: args.gt.clone(),
        max_dist_m: args.max_dist,
    };
    let bar = super::progress::Progress::new("lidartrack run", "frames", None);
    let report = run_input_with_progress(
        &opts,
        &cfg,
        Some(&stop),
        &mut |n| bar.println(&format!("lidartrack run: {n}")),
        &mut |done, total| match total {
            Some(t) => bar.set(done, t),
            None => bar.inc(),
        },
    )?;
    drop(bar);
    // Every skipped item by name, the first few: the counts below say how many in all.
    const MAX_WARNINGS: usize = 10;
    for w in report.warnings.iter().take(MAX_WARNINGS) {
        eprintln!("lidartrack run: warning: {w}");
    }
    if report.warnings.len() > MAX_WARNINGS {
        eprintln!(
            "lidartrack run: ... and {} more warnings",
            report.warnings.len() - MAX_WARNINGS
        );
    }
    if report.interrupted {
        eprintln!("lidartrack run: interrupted, wrote what was tracked");
    }
    if let (Some(c), Some(p)) = (report.mcap, &args.mcap) {
        println!(
            "wrote {} ({} point clouds, {} scene updates, {} transforms)",
            p.display(),
            c.point_clouds,
            c.scene_updates,
            c.frame_transforms
        );
    }
    println!(
        "lidartrack run: {} frames, {} segments, {} confirmed tracks in {:.2} s ({:.0} frames/s); \
         input skipped: {}",
        report.frames,
        report.segments,
        report.confirmed_tracks,
        report.elapsed_s,
        report.frames as f64 / report.elapsed_s.max(1e-9),
        report.skipped
    );
    if let Some(l) = &report.live {
        println!("live input: {l}");
    }
    if let Some(s) = report.largest_step {
        println!(
            "{} of them flagged moving at some time; largest step between two rows of a track: \
             {:.2} m (track {}, frame {})",
            report.moving_tracks, s.step_m, s.id, s.frame
        );
    }
    if let Some(m) = &report.metrics {
        println!(
            "MOTA {:.1} %  IDF1 {:.1} %  HOTA {:.1} %  IDSW {}  FP {}  FN {}  (metrics.json)",
            100.0 * m.mota,
            100.0 * m.idf1,
            100.0 * m.hota,
            m.idsw,
            m.fp,
            m.fn_
        );
    }
    println!("wrote {}", args.out.display());
    // An input of which nothing could be used is an error, not an empty success. A live sensor
    // that sent nothing skippable before it went quiet is not (there was nothing to reject).
    if report.frames == 0 && (report.skipped.total() > 0 || args.udp.is_none()) {
        bail!(
            "no frame of the input could be used: 0 frames; input skipped: {}",
            report.skipped
        );
    }
    Ok(())
}
