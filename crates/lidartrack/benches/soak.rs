//! Soak: an hour of scans at 10 Hz through the whole pipeline with its outputs on, resident
//! memory and per-frame time sampled every simulated minute ([`lidartrack::soak`], which
//! `lidartrack bench soak` runs too). A benchmark, not a test: `cargo bench --bench soak`
//! (`SOAK_MINUTES=5` for a short run; the track files go to a temporary folder).

use lidartrack::config::Config;
use lidartrack::soak::{soak, SoakOptions};

fn main() {
    let minutes: usize = std::env::var("SOAK_MINUTES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(60);
    let dir = tempfile::tempdir().expect("a temporary folder");
    let opts = SoakOptions {
        minutes,
        out_dir: dir.path().to_path_buf(),
        ..SoakOptions::default()
    };
    println!("| minute | resident MB | frame p50 ms | frame p99 ms | live tracks | largest id |");
    println!("|---|---|---|---|---|---|");
    let report = soak(&opts, &Config::default(), &mut |s| {
        println!(
            "| {} | {:.1} | {:.2} | {:.2} | {} | {} |",
            s.minute, s.resident_mb, s.frame_p50_ms, s.frame_p99_ms, s.live_tracks, s.largest_id
        );
    })
    .expect("the soak");
    println!(
        "{} frames in {:.0} s; memory at the end / at the first minute: {:.3}",
        report.frames,
        report.elapsed_s,
        report.memory_ratio().unwrap_or(f64::NAN)
    );
}
