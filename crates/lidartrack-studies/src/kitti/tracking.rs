//! KITTI tracking with external detections: one sequence's PointRCNN boxes (camera frame) and
//! OXTS poses in; the tracks as KITTI results rows (camera frame) and world-frame rows out,
//! after the output rule ([`super::rows`]).

use std::collections::HashMap;

use super::dataset::{self as kt, Detection, DetectionClass, KittiObject, Sequence};
use super::interpolate::interpolate_gaps;
use super::results::{object_from_world, WorldBox};
use super::rows::{
    passes_confidence, select_rows, Candidate, ConfidenceRule, OutputRule, TrackHistory,
};
use lidartrack::error::Result;
use lidartrack::eval::Row;
use lidartrack::pipeline::Pipeline;
use lidartrack::track::{GeometricKind, Observation, TrackingConfig};

/// What was tracked in one sequence.
#[derive(Debug, Clone)]
pub struct SequenceRun {
    /// The rows written, KITTI results (camera frame), in frame then track order.
    pub results: Vec<KittiObject>,
    /// The same rows in the world frame (`frame,id,x,y`).
    pub tracks_world: Vec<Row>,
    /// Frames of the sequence.
    pub frames: usize,
    /// Time spent inside the tracker's update, seconds.
    pub tracking_s: f64,
}

/// Tracks the `detections` (one class, already filtered by score) of `seq` with `cfg`, frame by
/// frame in the world frame of the sequence's OXTS poses, and applies `rule` to the rows.
pub fn track_sequence(
    seq: &Sequence,
    detections: &[Detection],
    class: DetectionClass,
    cfg: &TrackingConfig,
    rule: OutputRule,
) -> Result<SequenceRun> {
    let mut by_frame: HashMap<i64, Vec<&Detection>> = HashMap::new();
    for d in detections {
        by_frame.entry(d.frame).or_default().push(d);
    }
    let mut pipeline = Pipeline::trackers_only(cfg, &[cfg.association])?;
    let mut obs = Vec::new();
    // Last detection each track was updated with, for coasting boxes.
    let mut last_det: HashMap<u64, (Detection, f64)> = HashMap::new();
    // Per track: (sum, count) of the scores of the detections it was updated with.
    let mut scores: HashMap<u64, (f64, u32)> = HashMap::new();
    let mut candidates: Vec<Candidate> = Vec::new();
    let mut tracking_s = 0.0;
    for (frame, pose) in seq.poses.iter().enumerate() {
        let frame = frame as i64;
        let dets = by_frame.get(&frame).map(Vec::as_slice).unwrap_or(&[]);
        obs.clear();
        for (i, d) in dets.iter().enumerate() {
            let v = seq.calib.point_cam_to_velo(d.loc_cam);
            obs.push(Observation {
                position_vehicle_m: [v[0], v[1]],
                features: None,
                size_m: Some([d.dims_hwl[2], d.dims_hwl[1], d.dims_hwl[0]]),
                score: Some(d.score),
                yaw_rad: Some(kt::rot_y_to_velo_yaw(d.rot_y)),
                source_index: i,
            });
        }
        let tracked = pipeline
            .track(pose.time_s, pose, &obs)
            .map_err(|e| e.in_context(format_args!("sequence {:04} frame {frame}", seq.seq)))?;
        tracking_s += tracked.update_s(0);
        let tracks = tracked.tracks();
        for t in tracks {
            if let Some(i) = t.last_observation {
                let e = scores.entry(t.id).or_insert((0.0, 0));
                e.0 += dets[i].score;
                e.1 += 1;
            }
        }
        for t in tracks {
            let id = t.id as i64;
            let confirmed = t.is_confirmed();
            if rule.confidence == ConfidenceRule::Online {
                let (sum, n) = scores.get(&t.id).copied().unwrap_or((0.0, 0));
                if !confirmed || !passes_confidence(sum, n as usize, rule) {
                    continue;
                }
            }
            // A track of a taller object than the class holds (a van for `Car`) writes nothing
            // while its mean detected height says so.
            if let (Some(max_h), Some(GeometricKind::Size)) =
                (rule.max_mean_height_m, t.geometric().kind())
            {
                if t.geometric().mean().get(2).is_some_and(|&h| h > max_h) {
                    continue;
                }
            }
            let mut detection_world = None;
            let object = match t.last_observation {
                Some(i) => {
                    let d = dets[i];
                    last_det.insert(
                        t.id,
                        ((*d).clone(), kt::rot_y_to_velo_yaw(d.rot_y) + pose.yaw_rad),
                    );
                    let mut o = KittiObject {
                        frame,
                        track_id: id,
                        class: class.name().to_string(),
                        truncated: 0.0,
                        occluded: 0,
                        alpha: d.alpha,
                        bbox: d.bbox,
                        dims_hwl: d.dims_hwl,
                        loc_cam: d.loc_cam,
                        rot_y: d.rot_y,
                        score: Some(d.score),
                    };
                    o.alpha = kt::observation_angle(o.loc_cam, o.rot_y);
                    let (xy, z_velo) = kt::cam_to_world(&seq.calib, pose, d.loc_cam);
                    detection_world = Some(WorldBox {
                        xy_world_m: xy,
                        z_velo_m: z_velo,
                        dims_hwl: d.dims_hwl,
                        heading_world_rad: kt::rot_y_to_velo_yaw(d.rot_y) + pose.yaw_rad,
                    });
                    o
                }
                None if confirmed && t.misses <= rule.coasting_frames => {
                    let Some((d, heading)) = last_det.get(&t.id) else {
                        continue;
                    };
                    let z_velo = seq.calib.point_cam_to_velo(d.loc_cam)[2];
                    let b = WorldBox {
                        xy_world_m: t.position_m(),
                        z_velo_m: z_velo,
                        dims_hwl: d.dims_hwl,
                        heading_world_rad: *heading,
                    };
                    object_from_world(&seq.calib, pose, frame, id, class.name(), &b, d.score)
                }
                None => continue,
            };
            let p = t.position_m();
            candidates.push(Candidate {
                track_id: t.id,
                confirmed,
                object,
                world: Row {
                    frame,
                    id,
                    x_m: p[0],
                    y_m: p[1],
                },
                detection_world,
            });
        }
    }
    let histories = TrackHistory::build(&candidates, rule.backfill);
    let mut keep = select_rows(&candidates, &histories, rule);
    if rule.confidence == ConfidenceRule::Track && rule.interpolate_frames > 0 {
        let filled = interpolate_gaps(seq, class, &candidates, &histories, &mut keep, rule);
        keep.extend(std::iter::repeat_n(true, filled.len()));
        candidates.extend(filled);
    }
    let mut kept: Vec<Candidate> = candidates
        .into_iter()
        .zip(keep)
        .filter_map(|(c, k)| k.then_some(c))
        .collect();
    kept.sort_by_key(|c| (c.object.frame, c.track_id));
    let (results, tracks_world) = kept.into_iter().map(|c| (c.object, c.world)).unzip();
    Ok(SequenceRun {
        results,
        tracks_world,
        frames: seq.poses.len(),
        tracking_s,
    })
}
