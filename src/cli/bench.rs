//! `lidartrack bench ...`: timing of pipeline stages on real files, medians over repeated runs
//! (one thread). A subcommand group: each stage adds its own `bench <stage>`.

use super::progress::Progress;
use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, Subcommand};
use lidartrack::config::Config;
use lidartrack::dataset::scan_file::{read_scan_file, resample};
use lidartrack::detect::Detector;
use lidartrack::types::Scan;

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    what: BenchCommand,
}

#[derive(Debug, Subcommand)]
enum BenchCommand {
    /// Ground removal, clustering, segmentation and features on one scan.
    Detect(BenchDetectArgs),
    /// An hour (or --minutes) of simulated scans at 10 Hz through the whole pipeline with its
    /// outputs on: resident memory and per-frame time every simulated minute.
    Soak(BenchSoakArgs),
}

#[derive(Debug, Args)]
#[command(after_help = "Examples:\n  \
    lidartrack bench soak --out out/soak\n  \
    lidartrack bench soak --minutes 5 --mcap out/soak/soak.mcap --out out/soak\n  \
    lidartrack bench soak --mcap /dev/null --out out/soak\n\n\
    The scenario is simulated again and again (another seed each pass, 1 km further east), as\n\
    fast as the machine allows, not in real time. Writes tracks.csv, tracks.jsonl and\n\
    soak.json into --out; the table is printed as it goes. An hour of crowd MCAP is about\n\
    40 GB: --mcap /dev/null does all the MCAP work without the disk.")]
struct BenchSoakArgs {
    /// Simulated minutes, 600 scans each.
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    minutes: u64,
    /// Built-in scenario to loop.
    #[arg(long, default_value = "crowd")]
    scenario: String,
    /// Seed of the first pass (each pass takes the next).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Also write the Foxglove MCAP here.
    #[arg(long, value_name = "FILE.mcap")]
    mcap: Option<PathBuf>,
    #[command(flatten)]
    config: super::flags::ConfigFlag,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

#[derive(Debug, Args)]
#[command(after_help = "Examples:\n  \
    lidartrack bench detect --input ../shared/data/pcd/hdl32e/251370668.pcd\n  \
    lidartrack bench detect --input ../shared/data/pcd/kitti-drive/0000000000.pcd --sensor hdl64e\n  \
    lidartrack bench detect --input scan.pcd --scales 0.5,1,2,4 --repeat 30\n\n\
    Scales other than 1 thin the scan (every k-th point) or densify it (points interpolated\n\
    between neighbours of the same ring).")]
struct BenchDetectArgs {
    /// Scan file (.pcd or KITTI .bin).
    #[arg(long, value_name = "SCAN")]
    input: PathBuf,
    #[command(flatten)]
    sensor: super::flags::SensorFlag,
    #[command(flatten)]
    config: super::flags::ConfigFlag,
    /// Timed runs per measurement (after 3 warm-up runs), at least 1.
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    repeat: u64,
    /// Point-count factors to measure, comma separated, each above 0 and at most 64.
    #[arg(long, value_delimiter = ',', default_value = "1", value_parser = parse_scale)]
    scales: Vec<f64>,
}

/// Largest `--scales` factor: 64 × a 130,000-point KITTI scan is 8 million points (≈ 300 MB),
/// already more than any sensor gives; larger factors only exhaust memory.
const MAX_SCALE: f64 = 64.0;

fn parse_scale(s: &str) -> Result<f64, String> {
    super::number(
        s,
        |v| v > 0.0 && v <= MAX_SCALE,
        &format!("in (0, {MAX_SCALE}]"),
    )
}

pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    match args.what {
        BenchCommand::Detect(a) => bench_detect(a),
        BenchCommand::Soak(a) => bench_soak(a),
    }
}

/// CPU time of the calling thread, seconds. On a shared, loaded machine the wall clock counts
/// the time other processes hold the core; this does not.
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec into the valid pointer we pass.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn bench_detect(args: BenchDetectArgs) -> anyhow::Result<()> {
    let cfg = args
        .config
        .resolve(Config::default, Some(&args.sensor), None)?;
    let file = read_scan_file(&args.input, cfg.sensor.model)?;
    let repeat = args.repeat as usize;
    println!(
        "{} ({} points, rings {}), median of {repeat} runs, milliseconds (stages: wall clock)",
        args.input.display(),
        file.scan.points.len(),
        if file.rings_inferred {
            "inferred"
        } else {
            "from file"
        }
    );
    println!(
        "| scale | points | ground | cluster | segment | features | total wall | total CPU | Mpoints/s (CPU) | segments | cluster only, all points (wall / CPU) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    // Timed runs and the 3 warm-up runs of each, for the full pipeline and clustering only.
    let bar = Progress::new(
        "bench detect",
        "runs",
        Some((args.scales.len() * 2 * (repeat + 3)) as u64),
    );
    for &scale in &args.scales {
        let scan = Scan {
            points: resample(&file.scan.points, scale),
            ..file.scan.clone()
        };
        let mut det = Detector::new(&cfg.detection)?;
        let mut t = [vec![], vec![], vec![], vec![], vec![], vec![]];
        let mut nseg = 0;
        for run in 0..repeat + 3 {
            let (t0, c0) = (Instant::now(), thread_cpu_s());
            nseg = det.detect(&scan)?.len();
            let (total, cpu) = (t0.elapsed().as_secs_f64(), thread_cpu_s() - c0);
            bar.inc();
            if run >= 3 {
                let s = det.stage_times();
                for (k, v) in [
                    s.ground_s,
                    s.cluster_s,
                    s.segment_s,
                    s.features_s,
                    total,
                    cpu,
                ]
                .into_iter()
                .enumerate()
                {
                    t[k].push(v * 1e3);
                }
            }
        }
        let (mut c, mut ccpu) = (vec![], vec![]);
        for run in 0..repeat + 3 {
            let (t0, c0) = (Instant::now(), thread_cpu_s());
            det.cluster_only(&scan)?;
            if run >= 3 {
                c.push(t0.elapsed().as_secs_f64() * 1e3);
                ccpu.push((thread_cpu_s() - c0) * 1e3);
            }
            // After the clocks are read: the bar's drawing is not timed.
            bar.inc();
        }
        let m: Vec<f64> = t.iter_mut().map(|v| median(v)).collect();
        let n = scan.points.len();
        println!(
            "| {scale} | {n} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.1} | {nseg} | {:.3} / {:.3} |",
            m[0],
            m[1],
            m[2],
            m[3],
            m[4],
            m[5],
            n as f64 / (m[5] * 1e-3) / 1e6,
            median(&mut c),
            median(&mut ccpu)
        );
    }
    let (wall, cpu, segments) = motion_stage(&file.scan, &cfg, repeat)?;
    println!(
        "\nmotion evidence (range image of the scan, and its {segments} segments against the \
         scan {:.1} s before and back, the sensor 0.5 m further each scan): median {wall:.3} ms \
         wall, {cpu:.3} ms CPU",
        cfg.motion.lag_s
    );
    let (wall, cpu, segments) = classify_stage(&file.scan, &cfg, repeat)?;
    println!(
        "classification (descriptors of the scan's {segments} segments and the shipped model): \
         median {wall:.3} ms wall, {cpu:.3} ms CPU"
    );
    Ok(())
}

/// Times the classification stage on `scan`'s segments: the scan's resolution, every
/// segment's descriptor and the model. Median wall and CPU milliseconds, and the segments.
fn classify_stage(scan: &Scan, cfg: &Config, repeat: usize) -> anyhow::Result<(f64, f64, usize)> {
    let mut det = Detector::new(&cfg.detection)?;
    det.detect(scan)?;
    let (segments, ground) = (det.segments(), det.ground_mask());
    let mut c = lidartrack::classify::Classifier::shipped()?;
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    for k in 0..repeat + 3 {
        let (t0, c0) = (Instant::now(), thread_cpu_s());
        std::hint::black_box(c.classify(&scan.points, ground, segments));
        if k >= 3 {
            wall.push(t0.elapsed().as_secs_f64() * 1e3);
            cpu.push((thread_cpu_s() - c0) * 1e3);
        }
    }
    Ok((median(&mut wall), median(&mut cpu), segments.len()))
}

/// Times the motion-evidence stage on `scan`: the same scan again and again, `lag_s` apart,
/// seen from a sensor that drives 0.5 m forward each time, so every call builds a range image
/// and tests the segments both ways. Median wall and CPU milliseconds, and the segments.
fn motion_stage(scan: &Scan, cfg: &Config, repeat: usize) -> anyhow::Result<(f64, f64, usize)> {
    use lidartrack::motion::{FrameMotion, FreeSpace, SensorPose};
    let segments = Detector::new(&cfg.detection)?.detect(scan)?.to_vec();
    let mut fs = FreeSpace::new(&cfg.motion);
    let mut out = FrameMotion::default();
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    for k in 0..repeat + 3 {
        let pose = SensorPose {
            x_m: 0.5 * k as f64,
            ..SensorPose::default()
        };
        let (t0, c0) = (Instant::now(), thread_cpu_s());
        fs.observe(
            cfg.motion.lag_s * k as f64,
            &scan.points,
            |_| pose,
            &segments,
            &mut out,
        );
        if k >= 3 {
            wall.push(t0.elapsed().as_secs_f64() * 1e3);
            cpu.push((thread_cpu_s() - c0) * 1e3);
        }
    }
    Ok((median(&mut wall), median(&mut cpu), segments.len()))
}

fn bench_soak(args: BenchSoakArgs) -> anyhow::Result<()> {
    use lidartrack::soak::{soak, SoakOptions};
    let cfg = args.config.resolve(Config::default, None, None)?;
    let opts = SoakOptions {
        minutes: args.minutes as usize,
        scenario: args.scenario,
        seed: args.seed,
        out_dir: args.out,
        mcap: args.mcap,
    };
    println!(
        "soak: {} min of the {} scenario at 10 Hz, outputs in {}{}",
        opts.minutes,
        opts.scenario,
        opts.out_dir.display(),
        if opts.mcap.is_some() {
            " (and the MCAP)"
        } else {
            ""
        }
    );
    println!(
        "| minute | resident MB | frame p50 ms | frame p99 ms | frame max ms | live tracks | largest id | tracks written | rows |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let report = soak(&opts, &cfg, &mut |s| {
        println!(
            "| {} | {:.1} | {:.2} | {:.2} | {:.1} | {} | {} | {} | {} |",
            s.minute,
            s.resident_mb,
            s.frame_p50_ms,
            s.frame_p99_ms,
            s.frame_max_ms,
            s.live_tracks,
            s.largest_id,
            s.confirmed_tracks,
            s.rows
        );
    })?;
    println!(
        "{} frames ({:.0} points a scan) in {:.0} s; resident memory at the end {} the first \
         minute's; wrote {}",
        report.frames,
        report.points_per_scan,
        report.elapsed_s,
        report
            .memory_ratio()
            .map_or("(unknown)".to_string(), |r| format!("{:.3} ×", r)),
        opts.out_dir.join("soak.json").display()
    );
    Ok(())
}
