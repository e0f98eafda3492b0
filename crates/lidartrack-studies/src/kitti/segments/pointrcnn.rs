//! PointRCNN's boxes on a KITTI sequence: its three classes' detection files read once and
//! merged with the class dropped, filtered per preset, tracked, and measured by the box rule.
//! In: the sequence and a tracking configuration. Out: result rows ([`TrackRows`]) and a
//! [`BoxReport`], read by [`super::sequence`].

use std::collections::HashMap;
use std::ops::Range;

use super::box_fit::{result_row, FittedBox};
use super::box_report::BoxReport;
use super::options::SegmentsOptions;
use super::report::LabelBox;
use super::sinks::TrackRows;
use crate::kitti::dataset::{self as kt, Calib, Detection, DetectionClass, KittiObject, Sequence};
use crate::kitti::presets::{preset, Latency};
use lidartrack::error::Result;
use lidartrack::pipeline::Pipeline;
use lidartrack::track::{Observation, TrackingConfig};

/// PointRCNN's detections of all three classes in `range`, by frame.
pub(super) fn pointrcnn_merged(
    opts: &SegmentsOptions,
    seq: &Sequence,
    range: &Range<i64>,
) -> Result<HashMap<i64, Vec<Detection>>> {
    let mut by_frame: HashMap<i64, Vec<Detection>> = HashMap::new();
    for c in [
        DetectionClass::Pedestrian,
        DetectionClass::Car,
        DetectionClass::Cyclist,
    ] {
        for d in seq.detections(&opts.data, c)? {
            if range.contains(&d.frame) {
                by_frame.entry(d.frame).or_default().push(d);
            }
        }
    }
    Ok(by_frame)
}

/// The detections of `merged` scoring at least `min_score`, by frame, and their number.
fn scoring_at_least(
    merged: &HashMap<i64, Vec<Detection>>,
    min_score: f64,
) -> (HashMap<i64, Vec<Detection>>, usize) {
    let mut n = 0;
    let kept = merged
        .iter()
        .map(|(&frame, dets)| {
            let kept: Vec<Detection> = dets
                .iter()
                .filter(|d| d.score >= min_score)
                .cloned()
                .collect();
            n += kept.len();
            (frame, kept)
        })
        .collect();
    (kept, n)
}

/// A detection's box in the velodyne frame.
fn velo_box(calib: &Calib, d: &Detection) -> FittedBox {
    let v = calib.point_cam_to_velo(d.loc_cam);
    FittedBox {
        centre_m: [v[0], v[1]],
        bottom_z_m: v[2],
        dims_hwl: d.dims_hwl,
        heading_rad: kt::rot_y_to_velo_yaw(d.rot_y),
    }
}

/// The box rule over PointRCNN's merged detections as the runs are fed them: every class,
/// scores from the lower of the two online presets' `min_score` (both 0: every detection).
pub(super) fn pointrcnn_box_report(
    seq: &Sequence,
    labels: &[KittiObject],
    range: &Range<i64>,
    merged: &HashMap<i64, Vec<Detection>>,
) -> BoxReport {
    let min_score = preset(DetectionClass::Pedestrian, Latency::Online)
        .min_score
        .min(preset(DetectionClass::Car, Latency::Online).min_score);
    let (by_frame, _) = scoring_at_least(merged, min_score);
    let by_label = LabelBox::by_frame(&seq.calib, labels);
    let mut report = BoxReport::new("PointRCNN, all classes");
    let mut boxes = Vec::new();
    for frame in range.clone() {
        boxes.clear();
        if let Some(dets) = by_frame.get(&frame) {
            boxes.extend(dets.iter().map(|d| velo_box(&seq.calib, d)));
        }
        let frame_labels = by_label.get(&frame).map(Vec::as_slice).unwrap_or(&[]);
        report.add_frame(frame_labels, &boxes, &seq.calib);
    }
    report
}

/// PointRCNN's boxes of all classes, class dropped, tracked with `cfg` (the online preset of
/// `class` with the run's association mode and variant); rows by the preset's online rule
/// (score filter, birth threshold, running mean score), written only in frames a track is
/// updated, as for segments. Returns the rows and the number of detections tracked.
pub(super) fn track_pointrcnn(
    seq: &Sequence,
    class: DetectionClass,
    cfg: &TrackingConfig,
    range: &Range<i64>,
    merged: &HashMap<i64, Vec<Detection>>,
) -> Result<(TrackRows, usize)> {
    let p = preset(class, Latency::Online);
    let (by_frame, n) = scoring_at_least(merged, p.min_score);
    let mut pipeline = Pipeline::trackers_for(std::slice::from_ref(cfg))?;
    let mut rows = TrackRows::default();
    let mut scores: HashMap<u64, (f64, u32)> = HashMap::new();
    let mut obs = Vec::new();
    for frame in range.clone() {
        let pose = *seq.pose(frame)?;
        let dets = by_frame.get(&frame).map(Vec::as_slice).unwrap_or(&[]);
        let boxes: Vec<FittedBox> = dets.iter().map(|d| velo_box(&seq.calib, d)).collect();
        obs.clear();
        for (i, (d, b)) in dets.iter().zip(&boxes).enumerate() {
            obs.push(Observation {
                position_vehicle_m: b.centre_m,
                features: None,
                size_m: Some([d.dims_hwl[2], d.dims_hwl[1], d.dims_hwl[0]]),
                score: Some(d.score),
                yaw_rad: Some(b.heading_rad),
                source_index: i,
                class_probs: None,
                keep_out_of_model: false,
            });
        }
        let tracked = pipeline
            .track(pose.time_s, &pose, &obs)
            .map_err(|e| e.in_context(format_args!("sequence {:04} frame {frame}", seq.seq)))?;
        for t in tracked.tracks() {
            let Some(j) = t.last_observation else {
                continue;
            };
            let e = scores.entry(t.id).or_insert((0.0, 0));
            e.0 += dets[j].score;
            e.1 += 1;
            let mean = e.0 / f64::from(e.1);
            if !t.is_confirmed() || mean < p.rule.min_confidence {
                continue;
            }
            let mut row = result_row(&seq.calib, frame, t.id as i64, &boxes[j], dets[j].score);
            // The detection's own camera-frame box, as the per-class path writes it.
            row.bbox = dets[j].bbox;
            rows.push(&pose, t, &boxes[j], row);
        }
    }
    Ok((rows, n))
}
