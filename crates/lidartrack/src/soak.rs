//! The soak benchmark (`lidartrack bench soak`): an hour of scans at 10 Hz through the whole
//! pipeline with its outputs on, resident memory and per-frame time sampled every simulated
//! minute. Its question: does anything grow with time? (`docs/soak.md` has the figures and
//! the bound of everything that could.)
//!
//! The scans: a built-in scenario (default `crowd`: 20 people, parked cars, poles, trees,
//! walls, the vehicle driving) simulated again and again on the simulator's own thread, each
//! pass with another seed, later in time and 1 km further east in the world, so every pass is a
//! fresh scene for the tracker: the tracks of the pass before coast out and are deleted, new
//! ones are born, track ids keep climbing, exactly as a long drive past people who come and go.
//! Nothing is held in memory but the pass being simulated (a few scans ahead).
//!
//! Outputs, as `lidartrack run` writes them: `tracks.csv` and `tracks.jsonl` in the output
//! folder, written as the frames come ([`TrackFileWriter`]), and with
//! [`SoakOptions::mcap`] the Foxglove MCAP (points with segment labels, track boxes and
//! trails, the ego transform). `soak.json` there holds the samples.
//!
//! Per-frame time is the wall time of the pipeline's frame (detection, classification,
//! motion evidence, re-segmentation, tracking) and of every output's writing, not the wait
//! for the simulator. Resident memory is the process's (`VmRSS` of `/proc/self/status`,
//! Linux; 0 elsewhere), all threads, the simulator's included.
//!
//! Measured (`docs/soak.md`): 24.6 MB at 1 min, 22.6 MB at 60 min; every store that lives as
//! long as the run is bounded, and that page lists each bound.

use std::path::PathBuf;
use std::time::Instant;

use serde::Serialize;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::output::tracks::{TrackFileSummary, TrackFileWriter};
use crate::pipeline::{FrameSink, Pipeline};
use crate::sim::sim_source::SimSource;
use crate::sim::Scenario;
use crate::source::ScanSource;
use crate::types::{Pose, PoseTrack};

/// Scans per simulated minute at 10 Hz.
pub const FRAMES_PER_MINUTE: usize = 600;

/// How far east each pass of the scenario is moved, metres: far beyond any track's reach.
const PASS_SHIFT_M: f64 = 1000.0;

/// What to soak.
#[derive(Debug, Clone)]
pub struct SoakOptions {
    /// Simulated minutes (600 scans each).
    pub minutes: usize,
    /// The built-in scenario looped.
    pub scenario: String,
    /// Seed of the first pass (pass k uses `seed + k`).
    pub seed: u64,
    /// Output folder (created): the track files and `soak.json`.
    pub out_dir: PathBuf,
    /// Also write the Foxglove MCAP here (e.g. `/dev/null` to do all its work without the
    /// disk: an hour of `crowd` is about 40 GB).
    pub mcap: Option<PathBuf>,
}

impl Default for SoakOptions {
    fn default() -> Self {
        Self {
            minutes: 60,
            scenario: "crowd".into(),
            seed: 1,
            out_dir: PathBuf::from("out/soak"),
            mcap: None,
        }
    }
}

/// One simulated minute.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MinuteSample {
    /// Minutes done (1 = the first).
    pub minute: usize,
    /// Resident memory of the process at the minute's end, MB (10⁶ bytes).
    pub resident_mb: f64,
    /// Per-frame time over the minute's frames, milliseconds: median, 99th percentile, largest.
    pub frame_p50_ms: f64,
    /// 99th percentile.
    pub frame_p99_ms: f64,
    /// Largest.
    pub frame_max_ms: f64,
    /// Tracks the tracker holds after the minute's last frame (any status).
    pub live_tracks: usize,
    /// Tracks the track-file writer remembers (the live non-tentative ones).
    pub writer_tracks: usize,
    /// The largest track id so far (ids only grow; they are `u64`).
    pub largest_id: u64,
    /// Distinct non-tentative tracks written so far.
    pub confirmed_tracks: usize,
    /// Track rows written so far (each file).
    pub rows: u64,
}

/// What a soak did.
#[derive(Debug, Clone, Serialize)]
pub struct SoakReport {
    /// The scenario looped.
    pub scenario: String,
    /// Frames processed.
    pub frames: usize,
    /// Scans per pass of the scenario.
    pub frames_per_pass: usize,
    /// Mean points per scan.
    pub points_per_scan: f64,
    /// Wall time of the whole soak, seconds.
    pub elapsed_s: f64,
    /// Whether the MCAP was written too.
    pub mcap: bool,
    /// One sample per simulated minute.
    pub samples: Vec<MinuteSample>,
}

impl SoakReport {
    /// Resident memory at the last minute relative to the first (1.0 = flat).
    pub fn memory_ratio(&self) -> Option<f64> {
        let (first, last) = (self.samples.first()?, self.samples.last()?);
        (first.resident_mb > 0.0).then(|| last.resident_mb / first.resident_mb)
    }
}

/// The process's resident memory, MB (`VmRSS`); 0 where `/proc` is missing.
pub fn resident_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(0.0, |kb| kb * 1024.0 / 1e6)
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// The scenario's passes, one after another, as one stream of scans and live poses.
struct Passes {
    scenario: Scenario,
    seed: u64,
    pass: usize,
    frames_per_pass: usize,
    source: Option<SimSource>,
}

impl Passes {
    fn offset_s(&self) -> f64 {
        self.pass as f64 * self.frames_per_pass as f64 * 0.1
    }

    /// Next scan (time-shifted) and its live poses (shifted in time and space).
    fn next(&mut self) -> Result<(crate::types::Scan, PoseTrack)> {
        loop {
            if self.source.is_none() {
                self.source = Some(SimSource::spawn(
                    &self.scenario,
                    self.seed + self.pass as u64,
                    Some(self.frames_per_pass),
                )?);
            }
            let src = self.source.as_mut().expect("just spawned");
            match src.next_scan() {
                Some(scan) => {
                    let mut scan = scan?;
                    let poses = src.live_poses().ok_or_else(|| {
                        Error::invalid("soak", "the simulator gave a scan without poses")
                    })?;
                    let (dt, dx) = (self.offset_s(), PASS_SHIFT_M * self.pass as f64);
                    scan.timestamp_s += dt;
                    let shifted = poses
                        .poses()
                        .iter()
                        .map(|p| Pose {
                            time_s: p.time_s + dt,
                            x_m: p.x_m + dx,
                            ..*p
                        })
                        .collect();
                    return Ok((scan, PoseTrack::new(shifted)?));
                }
                None => {
                    self.source = None;
                    self.pass += 1;
                }
            }
        }
    }
}

/// Runs the soak with `cfg`; `on_minute` gets each sample as it is taken. Writes `soak.json`
/// into the output folder at the end.
pub fn soak(
    opts: &SoakOptions,
    cfg: &Config,
    on_minute: &mut dyn FnMut(&MinuteSample),
) -> Result<SoakReport> {
    if opts.minutes == 0 {
        return Err(Error::invalid("soak", "at least one minute"));
    }
    let scenario = Scenario::builtin(&opts.scenario)?;
    let frames_per_pass = ((scenario.duration_s * 10.0).round() as usize).max(1);
    std::fs::create_dir_all(&opts.out_dir).map_err(|e| Error::io(&opts.out_dir, e))?;
    let mut passes = Passes {
        scenario,
        seed: opts.seed,
        pass: 0,
        frames_per_pass,
        source: None,
    };
    let mut pipeline = Pipeline::new(cfg)?;
    let mut files = TrackFileWriter::create(&opts.out_dir, 0)?;
    #[cfg(feature = "foxglove")]
    let mut fox = opts
        .mcap
        .as_ref()
        .map(|p| crate::output::foxglove::FoxgloveSink::create(p, &cfg.sensor))
        .transpose()?;
    #[cfg(not(feature = "foxglove"))]
    if let Some(p) = &opts.mcap {
        return Err(Error::invalid(
            p.display().to_string(),
            "an MCAP was asked for, but lidartrack was built without the `foxglove` feature",
        ));
    }
    let started = Instant::now();
    let mut samples = Vec::with_capacity(opts.minutes);
    let mut times = Vec::with_capacity(FRAMES_PER_MINUTE);
    let (mut frames, mut points) = (0usize, 0usize);
    for minute in 1..=opts.minutes {
        times.clear();
        let (mut live_tracks, mut largest_id) = (0, 0);
        for _ in 0..FRAMES_PER_MINUTE {
            let (mut scan, poses) = passes.next()?;
            points += scan.points.len();
            let t0 = Instant::now();
            let frame = pipeline
                .process(&mut scan, &poses)
                .map_err(|e| e.in_context(format_args!("frame {frames}")))?;
            live_tracks = frame.tracks().len();
            largest_id = largest_id.max(frame.tracks().iter().map(|t| t.id).max().unwrap_or(0));
            files.frame(&frame)?;
            #[cfg(feature = "foxglove")]
            if let Some(f) = fox.as_mut() {
                f.frame(&frame)?;
            }
            times.push(t0.elapsed().as_secs_f64() * 1e3);
            frames += 1;
        }
        times.sort_by(f64::total_cmp);
        let written: TrackFileSummary = files.summary();
        let sample = MinuteSample {
            minute,
            resident_mb: resident_mb(),
            frame_p50_ms: percentile(&times, 0.5),
            frame_p99_ms: percentile(&times, 0.99),
            frame_max_ms: times.last().copied().unwrap_or(f64::NAN),
            live_tracks,
            writer_tracks: files.live_tracks(),
            largest_id,
            confirmed_tracks: written.confirmed_tracks,
            rows: written.rows,
        };
        on_minute(&sample);
        samples.push(sample);
    }
    files.finish()?;
    #[cfg(feature = "foxglove")]
    if let Some(f) = fox {
        f.finish()?;
    }
    let report = SoakReport {
        scenario: opts.scenario.clone(),
        frames,
        frames_per_pass,
        points_per_scan: points as f64 / frames.max(1) as f64,
        elapsed_s: started.elapsed().as_secs_f64(),
        mcap: opts.mcap.is_some(),
        samples,
    };
    let path = opts.out_dir.join("soak.json");
    let json =
        serde_json::to_string_pretty(&report).map_err(|e| Error::invalid("soak", e.to_string()))?;
    std::fs::write(&path, json + "\n").map_err(|e| Error::io(&path, e))?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resident_memory_is_read() {
        if cfg!(target_os = "linux") {
            assert!(resident_mb() > 0.0);
        }
    }

    #[test]
    fn percentiles_of_sorted_times() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.5), 51.0);
        assert_eq!(percentile(&v, 0.99), 99.0);
        assert!(percentile(&[], 0.5).is_nan());
    }
}
