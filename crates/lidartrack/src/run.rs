//! `lidartrack run` as a library call: one input of any kind [`crate::input::open_input`] opens (simulation folder, scan
//! folder, capture, ROS 2 bag, live sensor) through the whole pipeline; track files, an optional
//! Foxglove MCAP and, where ground truth is known, metrics out. This is what `lidartrack run`
//! does; a batch of recordings is a list of runs.
//!
//! Files written into [`RunOptions::out_dir`]: `tracks.csv` and `tracks.jsonl` (every
//! non-tentative track in every frame, world frame, see [`crate::output::tracks`]), written as
//! the frames come ([`TrackFileWriter`]: a run of any length, a live sensor's too, holds no
//! rows), and, with ground truth, `metrics.json` (as `lidartrack eval --json`; only then are
//! the rows kept, for the scoring at the end).
//!
//! With [`RunOptions::foxglove_ws`] the frames are also served live over the Foxglove WebSocket
//! protocol (the MCAP's topics and schemas, [`crate::output::foxglove`]), optionally paced at
//! the recording's own speed ([`RunOptions::realtime`]) so an offline input can be watched.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::config::Config;
use crate::error::{Error, Result};
use crate::eval::{self, Metrics, MetricsOptions, Row};
use crate::input::{open_input, InputKind, InputSpec};
#[cfg(feature = "foxglove")]
use crate::output::foxglove::{FoxgloveCounts, FoxgloveSink, FoxgloveWriter};
use crate::output::tracks::{self, TrackFileWriter, TrackRow, TrackRowSink};
use crate::pipeline::{process_source, Frame, FrameLoopOptions, FrameSink, Pipeline};
use crate::source::{LiveStats, SkipCounts};
use crate::types::{Pose, PoseTrack};

/// What to run and where to write it.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// The input.
    pub input: InputSpec,
    /// Output folder (created).
    pub out_dir: PathBuf,
    /// Also write a Foxglove MCAP here.
    pub mcap: Option<PathBuf>,
    /// Also serve the frames live over the Foxglove WebSocket protocol on this address (port 0:
    /// any free port; the `note` of [`run_input`] says which). Needs the `live-view` feature.
    pub foxglove_ws: Option<SocketAddr>,
    /// With `foxglove_ws`: hold the first frame until a client has subscribed, so it sees the
    /// whole run (Ctrl-C goes on without one).
    pub wait_for_viewer: bool,
    /// Process the frames no faster than their timestamps say (gaps capped at
    /// [`MAX_PACE_GAP_S`]), so an offline input plays at its recorded speed; a live one already
    /// does.
    pub realtime: bool,
    /// Ground truth CSV `frame,id,x,y` (world metres) to score against, replacing the input's
    /// own (a simulation folder's people).
    pub ground_truth: Option<PathBuf>,
    /// Matching distance of the metrics, metres.
    pub max_dist_m: f64,
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct RunReport {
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
    /// True when the run ended on the stop flag (Ctrl-C) rather than at the end of the input.
    pub interrupted: bool,
    /// What the MCAP (or the live view) was given, when there was one.
    #[cfg(feature = "foxglove")]
    pub mcap: Option<FoxgloveCounts>,
    /// Scores against the ground truth, when there is one.
    pub metrics: Option<Metrics>,
    /// The largest step between two consecutive rows of one track (`None`: no track has two).
    pub largest_step: Option<tracks::LargestStep>,
    /// Distinct tracks flagged moving in some frame.
    pub moving_tracks: usize,
    /// A live input's account of its packet stream (lost, reordered, late packets, sender
    /// restarts); `None` for files.
    pub live: Option<LiveStats>,
}

/// Runs one input. `note` receives what the run chose or noticed (pose source, listening address,
/// a missing ego pose), as soon as it is known. `stop` ends a live run cleanly when set; the
/// files are still written.
pub fn run_input(
    opts: &RunOptions,
    cfg: &Config,
    stop: Option<&AtomicBool>,
    note: &mut dyn FnMut(&str),
) -> Result<RunReport> {
    run_input_with_progress(opts, cfg, stop, note, &mut |_, _| {})
}

/// As [`run_input`], calling `progress(frames_done, frames_total)` after every frame; the total
/// is known for folders of scans (and simulations), `None` for captures, bags and sockets.
pub fn run_input_with_progress(
    opts: &RunOptions,
    cfg: &Config,
    stop: Option<&AtomicBool>,
    note: &mut dyn FnMut(&str),
    progress: &mut dyn FnMut(usize, Option<usize>),
) -> Result<RunReport> {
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
    // The track files are written as the frames come; rows are kept only to score them.
    let mut files = TrackFileWriter::create(&opts.out_dir, 0)?;
    let mut rows = input.truth.is_some().then(|| TrackRowSink::new(0));
    #[cfg(feature = "foxglove")]
    let mut fox = foxglove_sink(opts, cfg, stop, note)?;
    #[cfg(not(feature = "foxglove"))]
    if let Some(p) = &opts.mcap {
        return Err(Error::invalid(
            p.display().to_string(),
            "an MCAP was asked for, but lidartrack was built without the `foxglove` feature",
        ));
    }
    #[cfg(not(feature = "live-view"))]
    if let Some(a) = opts.foxglove_ws {
        return Err(Error::invalid(
            format!("Foxglove WebSocket {a}"),
            "a live view was asked for, but lidartrack was built without the `live-view` feature",
        ));
    }
    let mut pace = opts.realtime.then(|| Pace::new(stop));
    let mut counter = Counter {
        done: 0,
        total: input.source.len_hint(),
        progress,
    };
    let started = Instant::now();
    let summary = {
        let mut sinks: Vec<&mut dyn FrameSink> = vec![&mut files, &mut counter];
        if let Some(r) = rows.as_mut() {
            sinks.push(r);
        }
        #[cfg(feature = "foxglove")]
        if let Some(f) = fox.as_mut() {
            sinks.push(f);
        }
        // Last: a frame is held only after every other sink has it.
        if let Some(p) = pace.as_mut() {
            sinks.push(p);
        }
        process_source(
            input.source.as_mut(),
            &poses,
            &mut pipeline,
            &mut sinks,
            FrameLoopOptions {
                require_live_poses: live_poses,
                stop,
            },
        )?
    };
    let elapsed_s = started.elapsed().as_secs_f64();
    if let Some(how) = pipeline.perception().and_then(|p| p.rings_inferred()) {
        note(&format!("the points came without rings: rings from {how}"));
    }
    let mut skipped = input.source.skipped();
    skipped.merge(&input.pose_skipped);
    skipped.merge(&summary.skipped);
    #[cfg(feature = "foxglove")]
    let mcap = fox.map(FoxgloveSink::finish).transpose()?;

    let written = files.finish()?;
    let metrics = match (&input.truth, rows) {
        (Some(truth), Some(rows)) => {
            Some(write_metrics(truth, &rows.rows, input.moving_only, opts)?)
        }
        _ => None,
    };
    Ok(RunReport {
        kind: input.kind,
        frames: summary.frames,
        segments: summary.segments,
        confirmed_tracks: written.confirmed_tracks,
        elapsed_s,
        skipped,
        warnings: input.source.warnings(),
        interrupted: summary.interrupted,
        #[cfg(feature = "foxglove")]
        mcap,
        metrics,
        largest_step: written.largest_step,
        moving_tracks: written.moving_tracks,
        live: input.source.live_stats(),
    })
}

/// Scores the run's `rows` against the ground truth `truth` (only the moving tracks when
/// `moving_only`) and writes the scores to `metrics.json` in the output folder.
fn write_metrics(
    truth: &[Row],
    rows: &[TrackRow],
    moving_only: bool,
    opts: &RunOptions,
) -> Result<Metrics> {
    let hyp: Vec<Row> = rows
        .iter()
        .filter(|r| !moving_only || r.moving)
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
    let json =
        serde_json::to_string_pretty(&m).map_err(|e| Error::invalid("metrics", e.to_string()))?;
    std::fs::write(&path, json + "\n").map_err(|e| Error::io(&path, e))?;
    Ok(m)
}

/// The Foxglove sink of a run: its MCAP file and/or live view, or `None` when neither is asked
/// for. With a live view, says where it listens and, if asked, waits for a first subscriber.
#[cfg(feature = "foxglove")]
fn foxglove_sink(
    opts: &RunOptions,
    cfg: &Config,
    stop: Option<&AtomicBool>,
    note: &mut dyn FnMut(&str),
) -> Result<Option<FoxgloveSink>> {
    if opts.mcap.is_none() && opts.foxglove_ws.is_none() {
        return Ok(None);
    }
    let mut writer = FoxgloveWriter::new(FoxgloveSink::options(&cfg.sensor));
    if let Some(p) = &opts.mcap {
        writer = writer.mcap(p)?;
    }
    #[cfg(feature = "live-view")]
    if let Some(a) = opts.foxglove_ws {
        writer = writer.serve(a)?;
        if let Some(bound) = writer.live_addr() {
            note(&format!(
                "Foxglove live view on ws://{bound} (Foxglove: Open connection, Foxglove WebSocket)"
            ));
        }
        if opts.wait_for_viewer {
            note("waiting for a Foxglove client to subscribe (Ctrl-C to stop)");
            if writer.wait_for_subscriber(stop) {
                note("a Foxglove client subscribed");
            }
        }
    }
    #[cfg(not(feature = "live-view"))]
    let _ = (stop, &note);
    Ok(Some(FoxgloveSink::with_writer(writer, &cfg.sensor)))
}

/// Calls the progress callback of [`run_input_with_progress`] once per frame.
struct Counter<'a> {
    done: usize,
    total: Option<usize>,
    progress: &'a mut dyn FnMut(usize, Option<usize>),
}

impl FrameSink for Counter<'_> {
    fn frame(&mut self, _frame: &Frame) -> Result<()> {
        self.done += 1;
        (self.progress)(self.done, self.total);
        Ok(())
    }
}

/// The longest pause [`RunOptions::realtime`] makes between two frames, seconds: a longer gap
/// in the timestamps is a paused or joined recording, not something to wait for.
pub const MAX_PACE_GAP_S: f64 = 1.0;

/// A sink that holds each frame until its time has come on the wall clock (counted from the
/// first frame), in slices short enough that the stop flag is seen within 0.1 s.
struct Pace<'a> {
    stop: Option<&'a AtomicBool>,
    /// Wall time of the first frame, and the scan time it stands for.
    start: Option<(Instant, f64)>,
    /// The previous frame's time, and the recorded time taken out by capped gaps, seconds.
    prev_s: f64,
    skipped_s: f64,
}

impl<'a> Pace<'a> {
    fn new(stop: Option<&'a AtomicBool>) -> Self {
        Self {
            stop,
            start: None,
            prev_s: 0.0,
            skipped_s: 0.0,
        }
    }
}

impl FrameSink for Pace<'_> {
    fn frame(&mut self, frame: &Frame) -> Result<()> {
        let t = frame.time_s;
        let Some((wall0, t0)) = self.start else {
            self.start = Some((Instant::now(), t));
            self.prev_s = t;
            return Ok(());
        };
        let gap = t - self.prev_s;
        if gap > MAX_PACE_GAP_S {
            self.skipped_s += gap - MAX_PACE_GAP_S;
        }
        self.prev_s = t;
        // Non-finite or backwards times are not waited for.
        let due_s = t - t0 - self.skipped_s;
        let Ok(due) = Duration::try_from_secs_f64(due_s.max(0.0)) else {
            return Ok(());
        };
        const SLICE: Duration = Duration::from_millis(100);
        loop {
            if self.stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
                return Ok(());
            }
            let now = wall0.elapsed();
            if now >= due {
                return Ok(());
            }
            std::thread::sleep((due - now).min(SLICE));
        }
    }
}
