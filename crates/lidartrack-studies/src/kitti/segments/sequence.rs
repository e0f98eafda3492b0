//! One KITTI tracking sequence end to end: raw scans (or PointRCNN's boxes) in; KITTI result
//! rows of every confirmed track (`OUT/data/SSSS.txt`) and of the tracks flagged moving
//! (`OUT/moving/SSSS.txt`), world-frame track rows, the detection report and the scores under
//! the class-agnostic rule out.
//!
//! Which rows are written: a confirmed track in each frame it is observed in, with its
//! observation's box (a segment's fitted box, or the detection's box) and a score; coasting
//! tracks write nothing. A row goes to `moving/` too when the tracker flags its track moving in
//! that frame ([`lidartrack::track::Track::moving`]; every track starts stationary, so a moving
//! object's first frames are missing there). The score of a segment row is the share of its
//! track's frames in which it was observed (`hits / frames`, in (0, 1]); of a detection row,
//! the detection's PointRCNN score.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::box_report::BoxReport;
use super::kitti_scans::KittiScans;
use super::motion_report::MotionReport;
use super::options::{tracking_with, DetectorKind, SegmentsOptions};
use super::pointrcnn::{pointrcnn_box_report, pointrcnn_merged, track_pointrcnn};
use super::report::DetectionReport;
use super::sinks::{ReportSink, SegmentRowsSink, TrackRows};
use crate::kitti::agnostic::{self, AgnosticCounts, Group};
use crate::kitti::dataset::{self as kt, Calib, DetectionClass, KittiObject, Sequence};
use crate::kitti::presets::{preset, Latency};
use crate::kitti::results;
use lidartrack::error::{Error, Result};
use lidartrack::eval::{self, Metrics, Row};
#[cfg(not(feature = "foxglove"))]
use lidartrack::pipeline::Frame;
use lidartrack::pipeline::{process_source, FrameLoopOptions, FrameSink, Pipeline};
use lidartrack::track::TrackingConfig;
use lidartrack::types::PoseTrack;

/// One line of the score table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScoreRow {
    /// The ground-truth group.
    pub group: Group,
    /// Only moving objects scored (and only moving tracks' rows).
    pub moving: bool,
    /// The metrics.
    pub metrics: Metrics,
    /// What the rule did with the rows.
    pub counts: AgnosticCounts,
}

/// How one labelled object was followed (scored alone against all the rows of its group's
/// run: its identity switches and matched frames).
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectFollow {
    /// Label track id.
    pub id: i64,
    /// KITTI type.
    pub class: String,
    /// Labelled frames (rows scored).
    pub rows: u64,
    /// Frames matched (CLEAR true positives).
    pub matched: u64,
    /// Identity switches.
    pub idsw: u64,
    /// Distinct track ids matched to it over the sequence.
    pub identities: usize,
}

/// What a run gave.
#[derive(Debug, Clone)]
pub struct SegmentsReport {
    /// Scores: people, vehicles; all, moving.
    pub scores: Vec<ScoreRow>,
    /// The detection report by points (segments with `detection_report`).
    pub detection: Option<DetectionReport>,
    /// The detection report by boxes (either detector with `detection_report`).
    pub detection_boxes: Option<BoxReport>,
    /// The segments' motion evidence against the labels (segments with `detection_report`).
    pub detection_motion: Option<MotionReport>,
    /// Every labelled person and vehicle that moves (> 0.5 m/s) in some frame, as followed by
    /// the moving rows.
    pub moving_objects: Vec<ObjectFollow>,
    /// Frames run.
    pub frames: usize,
    /// Segments (or detections) over all frames.
    pub detections: usize,
    /// Wall time of the frame loop, seconds (shared by every arm of one [`run_arms`]).
    pub loop_s: f64,
    /// What was tracked.
    pub detector: DetectorKind,
    /// The largest step between two consecutive world rows of one track (the vehicles run's
    /// rows for PointRCNN): `(track, frame of the later row, frames between, metres)`.
    pub largest_step: Option<(i64, i64, i64, f64)>,
}

/// The frames of a run: the asked range, checked against the oxts poses.
fn frame_range(seq: &Sequence, frames: &Option<Range<i64>>) -> Result<Range<i64>> {
    let all = 0..seq.poses.len() as i64;
    let r = frames.clone().unwrap_or(all.clone());
    if r.start < 0 || r.end > all.end || r.start >= r.end {
        return Err(Error::invalid(
            format!("sequence {:04}", seq.seq),
            format!(
                "frames {}..{} are not within the {} frames with an oxts pose",
                r.start, r.end, all.end
            ),
        ));
    }
    Ok(r)
}

/// Runs the seed method (or PointRCNN's boxes) on one sequence, writes the rows and returns the
/// scores (see the module docs).
pub fn run_segments(opts: &SegmentsOptions) -> Result<SegmentsReport> {
    let arm = Arm {
        variant: opts.variant.clone(),
        out_dir: opts.out_dir.clone(),
        mcap: opts.mcap.clone(),
    };
    let mut reports = run_arms(opts, std::slice::from_ref(&arm))?;
    Ok(reports.remove(0))
}

/// One tracker of a run over shared detections: its association variant (as
/// [`SegmentsOptions::variant`]) and where its files go.
#[derive(Debug, Clone)]
pub struct Arm {
    /// The variant, or `None` for the configured tracking.
    pub variant: Option<String>,
    /// Its output folder (created).
    pub out_dir: PathBuf,
    /// Its MCAP file, if any (segments).
    pub mcap: Option<PathBuf>,
}

/// Runs `opts` with one tracker per arm on the same detections (the sequence is read and, for
/// segments, detected once), writes each arm's rows into its folder and returns each arm's
/// scores, in order. `opts.variant`, `opts.out_dir` and `opts.mcap` are the arms' business and
/// not read here.
pub fn run_arms(opts: &SegmentsOptions, arms: &[Arm]) -> Result<Vec<SegmentsReport>> {
    if arms.is_empty() {
        return Err(Error::invalid("KITTI run", "no tracker asked for"));
    }
    let seq = Sequence::load(&opts.data, opts.seq)?;
    let name = format!("{:04}.txt", opts.seq);
    let oxts = kt::read_oxts(&opts.data.join("oxts").join(&name))?;
    let labels = seq.labels.clone().ok_or_else(|| {
        Error::invalid(
            format!("sequence {:04}", opts.seq),
            format!("no label_02/{name} to score against"),
        )
    })?;
    let range = frame_range(&seq, &opts.frames)?;
    let labels: Vec<KittiObject> = labels
        .into_iter()
        .filter(|o| range.contains(&o.frame))
        .collect();
    for arm in arms {
        std::fs::create_dir_all(&arm.out_dir).map_err(|e| Error::io(&arm.out_dir, e))?;
    }
    let started = Instant::now();
    // Per arm, the rows of each group's run (`None`: one run for both groups).
    let (per_arm, detection, detection_boxes, detection_motion, frames, detections) = match opts
        .detector
    {
        DetectorKind::Segments => {
            let (rows, detection, frames, n) =
                track_segments(opts, &seq, &oxts, &labels, &range, arms)?;
            let (points, boxes, motion) = match detection {
                Some((p, b, m)) => (Some(p), Some(b), Some(m)),
                None => (None, None, None),
            };
            // With classes, each group is scored on the rows of its own class's tracks (and
            // data/ holds the people rows, data_vehicles/ the vehicles'); without, both on all.
            let per_arm = rows
                .into_iter()
                .map(|(all, [people, vehicles])| {
                    if opts.config.classification.enabled {
                        vec![
                            (Some(Group::People), people),
                            (Some(Group::Vehicles), vehicles),
                        ]
                    } else {
                        vec![(None, all)]
                    }
                })
                .collect();
            (per_arm, points, boxes, motion, frames, n)
        }
        DetectorKind::PointRcnn => {
            // Read once: every run and the report take the same detections.
            let merged = pointrcnn_merged(opts, &seq, &range)?;
            let mut per_arm = Vec::new();
            let mut n = 0;
            for arm in arms {
                let mut out = Vec::new();
                for (group, class) in [
                    (Group::People, DetectionClass::Pedestrian),
                    (Group::Vehicles, DetectionClass::Car),
                ] {
                    let tracking = tracking_with(
                        arm.variant.as_deref(),
                        &TrackingConfig {
                            association: opts.config.tracking.association,
                            ..preset(class, Latency::Online).tracking
                        },
                    )?;
                    let (rows, dets) = track_pointrcnn(&seq, class, &tracking, &range, &merged)?;
                    n = dets;
                    out.push((Some(group), rows));
                }
                per_arm.push(out);
            }
            let boxes = opts
                .detection_report
                .then(|| pointrcnn_box_report(&seq, &labels, &range, &merged));
            (
                per_arm,
                None,
                boxes,
                None,
                (range.end - range.start) as usize,
                n,
            )
        }
    };
    let loop_s = started.elapsed().as_secs_f64();
    let scored = Scored {
        seq: &seq,
        oxts: &oxts,
        labels: &labels,
        range: &range,
        name: &name,
    };
    arms.iter()
        .zip(per_arm)
        .map(|(arm, per_group)| {
            let (scores, moving_objects) =
                scored.write_and_score(opts, &arm.out_dir, &per_group)?;
            let world = per_group
                .iter()
                .find(|(g, _)| *g != Some(Group::People))
                .map(|(_, r)| &r.world[..])
                .unwrap_or_default();
            if detection.is_some() || detection_boxes.is_some() {
                let text: String = detection
                    .iter()
                    .map(DetectionReport::table)
                    .chain(detection_boxes.iter().map(BoxReport::table))
                    .chain(detection_motion.iter().map(MotionReport::table))
                    .collect::<Vec<_>>()
                    .join("\n");
                let p = arm.out_dir.join("detection.txt");
                std::fs::write(&p, text).map_err(|e| Error::io(&p, e))?;
            }
            Ok(SegmentsReport {
                scores,
                detection: detection.clone(),
                detection_boxes: detection_boxes.clone(),
                detection_motion: detection_motion.clone(),
                moving_objects,
                frames,
                detections,
                loop_s,
                detector: opts.detector,
                largest_step: largest_step(world),
            })
        })
        .collect()
}

/// The largest step between consecutive rows of one track in `rows` (frame order):
/// `(track, frame, frames between, metres)`.
fn largest_step(rows: &[Row]) -> Option<(i64, i64, i64, f64)> {
    let mut last: std::collections::HashMap<i64, (i64, f64, f64)> = Default::default();
    let mut best: Option<(i64, i64, i64, f64)> = None;
    for r in rows {
        if let Some((f, x, y)) = last.insert(r.id, (r.frame, r.x_m, r.y_m)) {
            let d = (r.x_m - x).hypot(r.y_m - y);
            if best.is_none_or(|b| d > b.3) {
                best = Some((r.id, r.frame, r.frame - f, d));
            }
        }
    }
    best
}

/// What one arm's rows are written and scored against.
struct Scored<'a> {
    seq: &'a Sequence,
    oxts: &'a [kt::OxtsRow],
    labels: &'a [KittiObject],
    range: &'a Range<i64>,
    /// `SSSS.txt`.
    name: &'a str,
}

impl Scored<'_> {
    /// Writes one arm's rows into `out_dir` (for PointRCNN, one file per group's run:
    /// data/SSSS.txt holds the people run's rows, data_vehicles/ the vehicles run's), its
    /// metrics.json and top view; returns its scores and how it followed the moving objects.
    fn write_and_score(
        &self,
        opts: &SegmentsOptions,
        out_dir: &Path,
        per_group: &[(Option<Group>, TrackRows)],
    ) -> Result<(Vec<ScoreRow>, Vec<ObjectFollow>)> {
        let (seq, labels) = (self.seq, self.labels);
        for (group, rows) in per_group {
            let suffix = match group {
                Some(Group::Vehicles) => "_vehicles",
                _ => "",
            };
            results::write_results(
                &out_dir.join(format!("data{suffix}")).join(self.name),
                &rows.all,
            )?;
            results::write_results(
                &out_dir.join(format!("moving{suffix}")).join(self.name),
                &rows.moving,
            )?;
            eval::csv::write_rows(
                &out_dir.join(format!("tracks{suffix}_{:04}.csv", opts.seq)),
                &rows.world,
            )?;
        }
        // (Segments only: PointRCNN's two runs number their tracks independently.)
        if opts.detector == DetectorKind::Segments
            && per_group.len() == 2
            && per_group.iter().all(|(g, _)| g.is_some())
        {
            // Both groups' rows in one file, with their type column, for the per-class rule
            // (kitti_to_bev.py + mot_oracle.py).
            let mut both: Vec<KittiObject> = per_group
                .iter()
                .flat_map(|(_, r)| r.all.iter().cloned())
                .collect();
            both.sort_by_key(|o| (o.frame, o.track_id));
            results::write_results(&out_dir.join("data_classes").join(self.name), &both)?;
        }
        let rows_for = |g: Group| -> &TrackRows {
            per_group
                .iter()
                .find(|(pg, _)| pg.is_none() || *pg == Some(g))
                .map(|(_, r)| r)
                .unwrap_or(&per_group[0].1)
        };
        let mut scores = Vec::new();
        for group in Group::ALL {
            for moving in [false, true] {
                let rows = rows_for(group);
                let hyp = if moving { &rows.moving } else { &rows.all };
                let a = agnostic::agnostic_rows(labels, &seq.calib, self.oxts, hyp, group, moving)?;
                let metrics = eval::evaluate(&a.gt, &a.hyp, &group.metrics_options())?;
                scores.push(ScoreRow {
                    group,
                    moving,
                    metrics,
                    counts: a.counts,
                });
            }
        }
        let moving_objects =
            follow_moving_objects(labels, &seq.calib, self.oxts, &|g| rows_for(g))?;
        write_metrics_json(&out_dir.join("metrics.json"), &scores)?;
        if opts.pictures {
            super::pictures::top_view(
                &out_dir.join(format!("tracks_{:04}.svg", opts.seq)),
                seq,
                labels,
                &rows_for(Group::Vehicles).world,
                &rows_for(Group::Vehicles).moving,
                self.range,
            )?;
        }
        Ok((scores, moving_objects))
    }
}

/// What [`track_segments`] returns: each arm's rows, the detection reports (by points, by
/// boxes) if asked, frames and segments.
type SegmentsRun = (
    Vec<(TrackRows, [TrackRows; 2])>,
    Option<(DetectionReport, BoxReport, MotionReport)>,
    usize,
    usize,
);

/// The seed method over the scans of `range`, detected once, one tracker per arm: each arm's
/// rows, the detection report if asked, frames and segments.
fn track_segments(
    opts: &SegmentsOptions,
    seq: &Sequence,
    oxts: &[kt::OxtsRow],
    labels: &[KittiObject],
    range: &Range<i64>,
    arms: &[Arm],
) -> Result<SegmentsRun> {
    let mut source = KittiScans::open(&opts.data, opts.seq, range.clone())?;
    let poses = PoseTrack::new(seq.poses.clone())?;
    let trackings = arms
        .iter()
        .map(|a| tracking_with(a.variant.as_deref(), &opts.config.tracking))
        .collect::<Result<Vec<_>>>()?;
    let mut pipeline = Pipeline::with_trackings(&opts.config, &trackings)?;
    let mut rows: Vec<SegmentRowsSink> = (0..arms.len())
        .map(|i| {
            SegmentRowsSink::new(
                &seq.calib,
                range.start,
                i,
                opts.amodal,
                opts.config.tracking.class_decided_probability,
            )
        })
        .collect();
    let speeds = if opts.detection_report {
        let objects: Vec<&KittiObject> = labels.iter().collect();
        agnostic::label_speeds(&objects, oxts, &seq.calib)?
    } else {
        Default::default()
    };
    let mut report = ReportSink::new(&seq.calib, labels, speeds, range.start, &opts.config);
    let mut views: Vec<super::pictures::FrameViewSink> = (0..arms.len())
        .map(|i| {
            super::pictures::FrameViewSink::new(
                &seq.calib,
                labels,
                range.start,
                &opts.picture_frames,
                &opts.config.detection,
            )
            .for_tracker(i)
        })
        .collect();
    let mut mcaps = arms
        .iter()
        .enumerate()
        .map(|(i, a)| open_mcap(a.mcap.as_deref(), opts, i))
        .collect::<Result<Vec<_>>>()?;
    let summary = {
        let mut sinks: Vec<&mut dyn FrameSink> = Vec::new();
        for r in &mut rows {
            sinks.push(r);
        }
        if opts.detection_report {
            sinks.push(&mut report);
        }
        if !opts.picture_frames.is_empty() {
            for v in &mut views {
                sinks.push(v);
            }
        }
        for m in mcaps.iter_mut().flatten() {
            sinks.push(m);
        }
        process_source(
            &mut source,
            &poses,
            &mut pipeline,
            &mut sinks,
            FrameLoopOptions::default(),
        )
        .map_err(|e| e.in_context(format_args!("sequence {:04}", opts.seq)))?
    };
    for (v, arm) in views.iter().zip(arms) {
        v.write(&arm.out_dir)?;
    }
    for m in mcaps {
        close_mcap(m)?;
    }
    let detection =
        opts.detection_report
            .then_some((report.report, report.box_report, report.motion_report));
    Ok((
        rows.into_iter().map(|r| (r.rows, r.by_class)).collect(),
        detection,
        summary.frames,
        summary.segments,
    ))
}

/// The MCAP sink of file `path`, drawing tracker `tracker`.
#[cfg(feature = "foxglove")]
fn open_mcap(
    path: Option<&Path>,
    opts: &SegmentsOptions,
    tracker: usize,
) -> Result<Option<lidartrack::output::foxglove::FoxgloveSink>> {
    path.map(|p| {
        lidartrack::output::foxglove::FoxgloveSink::create(p, &opts.config.sensor)
            .map(|s| s.for_tracker(tracker))
    })
    .transpose()
}

#[cfg(feature = "foxglove")]
fn close_mcap(sink: Option<lidartrack::output::foxglove::FoxgloveSink>) -> Result<()> {
    if let Some(s) = sink {
        s.finish()?;
    }
    Ok(())
}

/// Without the `foxglove` feature there is no writer: asking for an MCAP is an error.
#[cfg(not(feature = "foxglove"))]
fn open_mcap(path: Option<&Path>, _: &SegmentsOptions, _: usize) -> Result<Option<NoMcap>> {
    match path {
        Some(p) => Err(Error::invalid(
            p.display().to_string(),
            "writing an MCAP needs lidartrack built with the foxglove feature",
        )),
        None => Ok(None),
    }
}

#[cfg(not(feature = "foxglove"))]
struct NoMcap;

#[cfg(not(feature = "foxglove"))]
impl FrameSink for NoMcap {
    fn frame(&mut self, _: &Frame) -> Result<()> {
        Ok(())
    }
}

#[cfg(not(feature = "foxglove"))]
fn close_mcap(_: Option<NoMcap>) -> Result<()> {
    Ok(())
}

/// Every labelled person or vehicle that moves in some frame, scored alone against the moving
/// rows of its group's run.
fn follow_moving_objects<'r>(
    labels: &[KittiObject],
    calib: &Calib,
    oxts: &[kt::OxtsRow],
    rows_for: &dyn Fn(Group) -> &'r TrackRows,
) -> Result<Vec<ObjectFollow>> {
    let objects: Vec<&KittiObject> = labels
        .iter()
        .filter(|o| !o.class.eq_ignore_ascii_case("dontcare"))
        .collect();
    let speed = agnostic::label_speeds(&objects, oxts, calib)?;
    let mut ids: Vec<(i64, String, Group)> = Vec::new();
    for o in &objects {
        let Some(g) = Group::of_type(&o.class) else {
            continue;
        };
        let fast = speed.get(&(o.frame, o.track_id)).copied().unwrap_or(0.0) > agnostic::MOVING_MPS;
        if fast && !ids.iter().any(|(id, _, _)| *id == o.track_id) {
            ids.push((o.track_id, o.class.clone(), g));
        }
    }
    ids.sort_by_key(|(id, _, _)| *id);
    let mut out = Vec::new();
    for (id, class, group) in ids {
        let a = agnostic::agnostic_rows(labels, calib, oxts, &rows_for(group).moving, group, true)?;
        let gt: Vec<Row> = a.gt.iter().filter(|r| r.id == id).copied().collect();
        let m = eval::evaluate(&gt, &a.hyp, &group.metrics_options())?;
        let identities = matched_identities(&gt, &a.hyp, group.gate_m());
        out.push(ObjectFollow {
            id,
            class,
            rows: m.gt,
            matched: m.tp,
            idsw: m.idsw,
            identities,
        });
    }
    Ok(out)
}

/// Distinct hypothesis ids that come nearest to one object within the gate in some frame.
fn matched_identities(gt: &[Row], hyp: &[Row], gate_m: f64) -> usize {
    let mut ids = std::collections::BTreeSet::new();
    for g in gt {
        let best = hyp
            .iter()
            .filter(|h| h.frame == g.frame)
            .map(|h| ((h.x_m - g.x_m).hypot(h.y_m - g.y_m), h.id))
            .filter(|(d, _)| *d <= gate_m)
            .min_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((_, id)) = best {
            ids.insert(id);
        }
    }
    ids.len()
}

fn write_metrics_json(path: &Path, scores: &[ScoreRow]) -> Result<()> {
    let mut json = serde_json::Map::new();
    for s in scores {
        let key = format!(
            "{}{}",
            s.group.name(),
            if s.moving { "_moving" } else { "" }
        );
        let v = serde_json::to_value(s.metrics)
            .map_err(|e| Error::invalid("metrics", e.to_string()))?;
        json.insert(key, v);
    }
    let text = serde_json::to_string_pretty(&json)
        .map_err(|e| Error::invalid("metrics", e.to_string()))?;
    std::fs::write(path, text + "\n").map_err(|e| Error::io(path, e))
}
