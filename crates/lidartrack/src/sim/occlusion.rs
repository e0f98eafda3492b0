//! Occlusion intervals: when was a person near the vehicle but (nearly) unseen.
//!
//! In: the simulator's ground-truth rows and the true vehicle poses, frame by frame (from a run
//! or read back from an output folder). Out: per person, the runs of consecutive frames with at
//! most a given number of returns. It reads only the records, not the simulator, so it works as
//! well on a folder read back with [`super::read_folder`] as on a run (`simulate --occlusions`).

use super::{GroundTruth, ObjectClass};
use crate::types::Pose;

/// A time interval during which a person was (nearly) invisible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OcclusionInterval {
    /// Person id.
    pub id: u32,
    /// First and last frame of the interval.
    pub frames: (usize, usize),
    /// Times of the first and last frame, seconds.
    pub time_s: (f64, f64),
    /// Fewest points seen in the interval.
    pub min_points: u32,
}

/// Intervals of consecutive frames in which a person within `max_distance_m` of the vehicle
/// (horizontal, true pose) had at most `max_points` returns. `poses` holds the true pose of
/// each frame, indexed by frame; truth rows of other classes are ignored.
pub fn occlusion_intervals(
    truth: &[GroundTruth],
    poses: &[Pose],
    max_points: u32,
    max_distance_m: f64,
) -> Vec<OcclusionInterval> {
    let mut rows: Vec<&GroundTruth> = truth
        .iter()
        .filter(|g| g.class == ObjectClass::Person)
        .collect();
    rows.sort_by_key(|g| (g.id, g.frame));
    let mut out: Vec<OcclusionInterval> = Vec::new();
    let mut open: Option<OcclusionInterval> = None;
    for g in rows {
        let near = poses
            .get(g.frame)
            .map(|p| (g.x_m - p.x_m).hypot(g.y_m - p.y_m) <= max_distance_m)
            .unwrap_or(false);
        let hidden = near && g.visible_points <= max_points;
        match (&mut open, hidden) {
            (Some(iv), true) if iv.id == g.id && iv.frames.1 + 1 == g.frame => {
                iv.frames.1 = g.frame;
                iv.time_s.1 = g.time_s;
                iv.min_points = iv.min_points.min(g.visible_points);
            }
            (_, true) => {
                out.extend(open.take());
                open = Some(OcclusionInterval {
                    id: g.id,
                    frames: (g.frame, g.frame),
                    time_s: (g.time_s, g.time_s),
                    min_points: g.visible_points,
                });
            }
            (_, false) => out.extend(open.take()),
        }
    }
    out.extend(open);
    out
}
