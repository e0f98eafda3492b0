//! A job: one input of any kind [`crate::input::open_input`] opens (simulation folder, scan
//! folder, capture, ROS 2 bag, live sensor) through the whole pipeline; track files, an optional
//! Foxglove MCAP and, where ground truth is known, metrics out. This is what `lidartrack run`
//! does; a batch of recordings is a list of jobs.
//!
//! Files written into [`JobOptions::out_dir`]: `tracks.csv` and `tracks.jsonl` (every
//! non-tentative track in every frame, world frame, see [`crate::output::tracks`]) and, with
//! ground truth, `metrics.json` (as `lidartrack eval --json`).

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::eval::{self, Metrics, MetricsOptions, Row};
use crate::input::{open_input, InputKind, InputSpec};
#[cfg(feature = "foxglove")]
use crate::output::foxglove::{FoxgloveCounts, FoxgloveSink};
use crate::output::tracks::{self, TrackRow, TrackRowSink};
use crate::pipeline::{run_source, FrameSink, Pipeline, RunOptions};
use crate::source::SkipCounts;
use crate::types::{Pose, PoseTrack};

/// What to run and where to write it.
#[derive(Debug, Clone, Default)]
pub struct JobOptions {
    /// The input.
    pub input: InputSpec,
    /// Output folder (created).
    pub out_dir: PathBuf,
    /// Also write a Foxglove MCAP here.
    pub mcap: Option<PathBuf>,
    /// Ground truth CSV `frame,id,x,y` (world metres) to score against, replacing the input's
    /// own (a simulation folder's people).
    pub ground_truth: Option<PathBuf>,
    /// Matching distance of the metrics, metres.
    pub max_dist_m: f64,
}

/// What a job did.
#[derive(Debug, Clone)]
pub struct JobReport {
    /// The kind of input found.
    pub kind: InputKind,
    /// Frames processed.
    pub frames: usize,
    /// Segments detected over all frames.
    pub segments: usize,
    /// Distinct confirmed tracks written.
    pub confirmed_tracks: usize,
    /// Wall time of the frame loop, seconds.
    pub elapsed_s: f64,
    /// Everything skipped: by the source, while reading poses, and by the run.
    pub skipped: SkipCounts,
    /// The source's account of what it skipped (the file and why), see
    /// [`ScanSource::warnings`](crate::source::ScanSource::warnings).
    pub warnings: Vec<String>,
    /// True when the job ended on the stop flag (Ctrl-C) rather than at the end of the input.
    pub interrupted: bool,
    /// What the MCAP holds, when one was written.
    #[cfg(feature = "foxglove")]
    pub mcap: Option<FoxgloveCounts>,
    /// Scores against the ground truth, when there is one.
    pub metrics: Option<Metrics>,
}

/// Runs one job. `note` receives what the job chose or noticed (pose source, listening address,
/// a missing ego pose), as soon as it is known. `stop` ends a live job cleanly when set; the
/// files are still written.
pub fn run_job(
    opts: &JobOptions,
    cfg: &Config,
    stop: Option<&AtomicBool>,
    note: &mut dyn FnMut(&str),
) -> Result<JobReport> {
    let mut input = open_input(&opts.input, cfg)?;
    for n in &input.notes {
        note(n);
    }
    if let Some(gt) = &opts.ground_truth {
        input.truth = Some(eval::csv::read_rows(gt)?);
        input.moving_only = false;
    }
    let live_poses = opts.input.udp_position.is_some();
    if input.poses.is_none() && !live_poses {
        note("no ego poses given: the vehicle frame is used as the world frame");
    }
    let poses = match input.poses.take() {
        Some(p) => p,
        None => PoseTrack::new(vec![Pose::default()])?,
    };
    std::fs::create_dir_all(&opts.out_dir).map_err(|e| Error::io(&opts.out_dir, e))?;

    let mut pipeline = Pipeline::new(cfg)?;
    let mut rows = TrackRowSink::new(0);
    #[cfg(feature = "foxglove")]
    let mut fox = match &opts.mcap {
        Some(p) => Some(FoxgloveSink::create(p, &cfg.sensor)?),
        None => None,
    };
    #[cfg(not(feature = "foxglove"))]
    if let Some(p) = &opts.mcap {
        return Err(Error::invalid(
            p.display().to_string(),
            "an MCAP was asked for, but lidartrack was built without the `foxglove` feature",
        ));
    }
    let started = Instant::now();
    let summary = {
        let mut sinks: Vec<&mut dyn FrameSink> = vec![&mut rows];
        #[cfg(feature = "foxglove")]
        if let Some(f) = fox.as_mut() {
            sinks.push(f);
        }
        run_source(
            input.source.as_mut(),
            &poses,
            &mut pipeline,
            &mut sinks,
            RunOptions {
                require_live_poses: live_poses,
                stop,
            },
        )?
    };
    let elapsed_s = started.elapsed().as_secs_f64();
    let mut skipped = input.source.skipped();
    skipped.merge(&input.pose_skipped);
    skipped.merge(&summary.skipped);
    #[cfg(feature = "foxglove")]
    let mcap = fox.map(FoxgloveSink::finish).transpose()?;

    let rows = rows.rows;
    tracks::write_csv(&opts.out_dir.join("tracks.csv"), &rows)?;
    tracks::write_jsonl(&opts.out_dir.join("tracks.jsonl"), &rows)?;
    let confirmed_tracks = rows.iter().map(|r| r.id).collect::<BTreeSet<u64>>().len();
    let metrics = match &input.truth {
        Some(truth) => {
            let hyp: Vec<Row> = rows
                .iter()
                .filter(|r| !input.moving_only || r.moving)
                .map(TrackRow::eval_row)
                .collect();
            let m = eval::evaluate(
                truth,
                &hyp,
                &MetricsOptions {
                    max_dist_m: opts.max_dist_m,
                    ..MetricsOptions::default()
                },
            )?;
            let path = opts.out_dir.join("metrics.json");
            let json = serde_json::to_string_pretty(&m)
                .map_err(|e| Error::invalid("metrics", e.to_string()))?;
            std::fs::write(&path, json + "\n").map_err(|e| Error::io(&path, e))?;
            Some(m)
        }
        None => None,
    };
    Ok(JobReport {
        kind: input.kind,
        frames: summary.frames,
        segments: summary.segments,
        confirmed_tracks,
        elapsed_s,
        skipped,
        warnings: input.source.warnings(),
        interrupted: summary.interrupted,
        #[cfg(feature = "foxglove")]
        mcap,
        metrics,
    })
}
