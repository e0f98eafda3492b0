//! `lidartrack simulate`: run a scenario through the HDL-32E simulator and write the folder
//! described in `docs/simulator.md`; with `--occlusions`, also print when each person was hidden.

use super::progress::Progress;
use std::net::{Ipv4Addr, SocketAddrV4};
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use lidartrack::sensor::pcap::PcapWriter;
use lidartrack::sensor::velodyne::encode::Hdl32eEncoder;
use lidartrack::sim::{self, Scenario};

#[derive(Debug, Args)]
#[command(after_help = "Examples:\n  lidartrack simulate --out out/sim\n  \
    lidartrack simulate --scenario crowd --seed 7 --frames 50 --out out/crowd\n  \
    lidartrack simulate --scenario my_scene.toml --out out/mine\n  \
    lidartrack simulate --frames 50 --out out/sim --pcap out/sim.pcap\n  \
    lidartrack simulate --list\n\n\
    Built-in scenarios: paper-crossing (default), side-by-side, behind-pole, crowd.")]
pub struct SimulateArgs {
    /// A built-in scenario name or a scenario TOML file.
    #[arg(long, default_value = "paper-crossing", value_name = "NAME|FILE")]
    scenario: String,
    /// Random seed; the same seed gives byte-identical output.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Number of frames, at least 1 (default: the scenario's whole duration).
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    frames: Option<usize>,
    /// Refuse runs of more frames than this (a scenario's duration_s of 10^12 would write until
    /// the disk is full); the default is one hour at 10 Hz, about 40 GB of scans.
    #[arg(long, default_value_t = 36_000, value_name = "FRAMES")]
    max_frames: usize,
    /// Output folder (created if missing).
    #[arg(long, value_name = "DIR", required_unless_present_any = ["list", "print"])]
    out: Option<PathBuf>,
    /// Print the occlusion intervals of each person (at most this many points, within 25 m).
    #[arg(long, value_name = "MAX_POINTS")]
    occlusions: Option<u32>,
    /// Also write the scans as HDL-32E strongest-return data packets into this pcap (UDP from
    /// 192.168.1.201 to port 2368, record times = firing times), for `run --input` / `replay`.
    #[arg(long, value_name = "FILE.pcap")]
    pcap: Option<PathBuf>,
    /// List the built-in scenarios and exit.
    #[arg(long)]
    list: bool,
    /// Print the scenario as TOML and exit.
    #[arg(long)]
    print: bool,
}

pub fn run(args: SimulateArgs) -> anyhow::Result<()> {
    if args.list {
        for name in sim::scenario::BUILTIN_NAMES {
            let s = Scenario::builtin(name)?;
            println!("{name}: {}\n", s.description.replace('\n', " "));
        }
        return Ok(());
    }
    let scenario = Scenario::load(&args.scenario)?;
    if args.print {
        print!("{}", scenario.to_toml()?);
        return Ok(());
    }
    let out = args.out.context("--out DIR is required")?;
    let mut run = sim::run(&scenario, args.seed)?;
    let n_frames = args.frames.unwrap_or_else(|| run.simulator().num_frames());
    if n_frames > args.max_frames {
        anyhow::bail!(
            "scenario '{}': {n_frames} frames (duration_s = {} s at {} Hz{}) is more than \
             --max-frames {}; pass --frames N, or a larger --max-frames if you mean it",
            args.scenario,
            scenario.duration_s,
            scenario.sensor.rotation_hz,
            if args.frames.is_some() {
                ", --frames"
            } else {
                ""
            },
            args.max_frames
        );
    }
    if let Some(n) = args.frames {
        run = run.with_frames(n);
    }
    let mut truth = Vec::new();
    let mut poses = Vec::new();
    let want_occ = args.occlusions.is_some();
    // Packets are written as the frames pass (one revolution's grid in memory, not the run).
    let mut pcap = match &args.pcap {
        Some(path) => Some((
            path,
            Hdl32eEncoder::new(scenario.sensor.rotation_hz)?,
            PcapWriter::create(path)?,
            0u64,
        )),
        None => None,
    };
    let mut pcap_error: Option<anyhow::Error> = None;
    let src = SocketAddrV4::new(Ipv4Addr::new(192, 168, 1, 201), 2368);
    let dst = SocketAddrV4::new(Ipv4Addr::BROADCAST, 2368);
    let frames = run.inspect(|f| {
        if want_occ {
            truth.extend_from_slice(&f.ground_truth);
            poses.push(f.true_pose);
        }
        if let (Some((_, enc, w, n)), None) = (pcap.as_mut(), &pcap_error) {
            let mut emit = |t: f64, bytes: &[u8]| {
                *n += 1;
                w.write_udp(t, src, dst, bytes)
            };
            if let Err(e) = enc.push_scan(&f.scan, &mut emit) {
                pcap_error = Some(e.into());
            }
        }
    });
    let start = std::time::Instant::now();
    let bar = Progress::new("simulate", "frames", Some(n_frames as u64));
    let summary = sim::write_folder(&out, &scenario, args.seed, frames, |i| {
        bar.set(i + 1, n_frames)
    })
    .with_context(|| format!("writing {}", out.display()))?;
    drop(bar);
    eprintln!(
        "simulate: {} frames, {} points of scenario '{}' (seed {}) written to {} in {:.1} s",
        summary.frames,
        summary.points,
        scenario.name,
        args.seed,
        out.display(),
        start.elapsed().as_secs_f64()
    );
    if let Some(e) = pcap_error {
        return Err(e.context("writing the pcap"));
    }
    if let Some((path, enc, mut w, mut n)) = pcap {
        let dropped = enc.finish(&mut |t, bytes| {
            n += 1;
            w.write_udp(t, src, dst, bytes)
        })?;
        w.finish()?;
        eprintln!(
            "simulate: {n} HDL-32E packets written to {} ({dropped} points not encodable: two on \
             one firing slot, or out of range)",
            path.display(),
        );
    }
    if let Some(max_points) = args.occlusions {
        println!("person,first_frame,last_frame,start_s,end_s,min_points");
        for iv in sim::occlusion_intervals(&truth, &poses, max_points, 25.0) {
            println!(
                "{},{},{},{:.1},{:.1},{}",
                iv.id, iv.frames.0, iv.frames.1, iv.time_s.0, iv.time_s.1, iv.min_points
            );
        }
    }
    Ok(())
}
