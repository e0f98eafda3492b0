//! Soak: an hour of scans at 10 Hz through the whole pipeline (rings, detection, free-space
//! motion evidence, tracking), resident memory and per-frame time sampled every simulated
//! minute. A benchmark, not a test: `cargo bench --bench soak` (`SOAK_MINUTES=5` for a short
//! run).
//!
//! The scans: the built-in `crowd` scenario (20 people, parked cars, poles, trees, walls, the
//! vehicle driving), one minute simulated once and looped, each loop later in time and 1 km
//! further east in the world, so every loop starts a fresh scene for the tracker (its tracks of
//! the loop before coast out and are deleted) and nothing can be reused by accident. Memory is
//! the process's resident set (`/proc/self/statm`, Linux) less what it held once the looped
//! scans were loaded. The track rows a run writes are not kept here: `lidartrack run` collects
//! them until the end (issue 32's subject), this measures the pipeline.

use std::time::Instant;

use lidartrack::config::Config;
use lidartrack::pipeline::Pipeline;
use lidartrack::sim::sim_source::SimSource;
use lidartrack::sim::Scenario;
use lidartrack::source::ScanSource;
use lidartrack::types::{Pose, PoseTrack, Scan};

const FRAMES_PER_MINUTE: usize = 600;

fn resident_mb() -> f64 {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    let pages: f64 = statm
        .split_whitespace()
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0);
    pages * 4096.0 / 1e6
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let minutes: usize = std::env::var("SOAK_MINUTES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(60);
    let mut scenario = Scenario::builtin("crowd").expect("the crowd scenario");
    scenario.duration_s = scenario.duration_s.max(60.0);
    let mut source = SimSource::spawn(&scenario, 1, Some(FRAMES_PER_MINUTE)).expect("simulator");
    let mut scans: Vec<Scan> = Vec::new();
    while let Some(scan) = source.next_scan() {
        scans.push(scan.expect("a simulated scan"));
    }
    let poses: Vec<Pose> = source.live_poses().expect("GPS/INS poses").poses().to_vec();
    let loop_s = FRAMES_PER_MINUTE as f64 * 0.1;
    println!(
        "soak: {minutes} min of {} scans/min ({} points each on average), crowd scenario looped",
        scans.len(),
        scans.iter().map(|s| s.points.len()).sum::<usize>() / scans.len().max(1)
    );
    // The looped scans themselves are most of the process; what the pipeline holds is the rest.
    let loaded_mb = resident_mb();
    println!("resident with the scans loaded: {loaded_mb:.1} MB; the table gives what is added");
    println!("| minute | pipeline MB (resident − scans) | frame p50 ms | frame p99 ms | tracks |");
    println!("|---|---|---|---|---|");
    let mut pipeline = Pipeline::new(&Config::default()).expect("pipeline");
    let mut times = Vec::with_capacity(FRAMES_PER_MINUTE);
    for minute in 0..minutes {
        let shift = |p: &Pose| Pose {
            time_s: p.time_s + minute as f64 * loop_s,
            x_m: p.x_m + 1000.0 * minute as f64,
            ..*p
        };
        let track = PoseTrack::new(poses.iter().map(shift).collect()).expect("poses");
        times.clear();
        let mut tracks = 0;
        for s in &scans {
            let mut scan = Scan {
                timestamp_s: s.timestamp_s + minute as f64 * loop_s,
                ..s.clone()
            };
            let t0 = Instant::now();
            let frame = pipeline.process(&mut scan, &track).expect("a frame");
            tracks = frame.tracks().len();
            times.push(t0.elapsed().as_secs_f64() * 1e3);
        }
        if minute == 0 || (minute + 1) % 5 == 0 || minute + 1 == minutes {
            println!(
                "| {} | {:.1} | {:.2} | {:.2} | {tracks} |",
                minute + 1,
                resident_mb() - loaded_mb,
                percentile(&mut times, 0.5),
                percentile(&mut times, 0.99)
            );
        }
    }
}
