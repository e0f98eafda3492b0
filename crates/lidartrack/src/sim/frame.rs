//! What the simulator produces for one revolution.
//!
//! In: filled by [`super::Simulator::frame_into`]. Out: the scan with a ground-truth [`Label`]
//! per point, the true and GPS/INS poses and a [`GroundTruth`] row per object, which the output
//! folder, the occlusion intervals and the metrics read. These records are kept apart from the
//! ray caster because their readers need the records, not how they were made.

use super::ObjectClass;
use crate::types::{Pose, Scan};

/// What a point hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Label {
    /// The terrain.
    Ground,
    /// A static object (wall, car, pole, tree) with its id (≥ 1001).
    Static(u32),
    /// A person with their id (1, 2, …).
    Person(u32),
}

impl Label {
    /// The object id, `None` for ground.
    pub fn object_id(self) -> Option<u32> {
        match self {
            Label::Ground => None,
            Label::Static(id) | Label::Person(id) => Some(id),
        }
    }
}

/// One object in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundTruth {
    /// Frame index.
    pub frame: usize,
    /// Frame time, seconds (the object is at this position at that time).
    pub time_s: f64,
    /// Object id.
    pub id: u32,
    /// Class.
    pub class: ObjectClass,
    /// Centre, world x, metres.
    pub x_m: f64,
    /// Centre, world y, metres.
    pub y_m: f64,
    /// Centre, world z, metres (half height for people, box centre for the rest).
    pub z_m: f64,
    /// Returns from this object in the frame (0 = occluded or out of view).
    pub visible_points: u32,
}

/// One simulated revolution.
#[derive(Debug, Clone, Default)]
pub struct SimFrame {
    /// Frame index from 0.
    pub index: usize,
    /// The points, sensor frame, in firing order; `timestamp_s` is the frame time.
    pub scan: Scan,
    /// Ground truth of each point, parallel to `scan.points`.
    pub labels: Vec<Label>,
    /// Firing laser id (0–31, firing order) of each point, parallel to `scan.points`.
    pub lasers: Vec<u8>,
    /// True vehicle pose at the frame time.
    pub true_pose: Pose,
    /// Latest GPS/INS sample at or before the frame time (`None` with GPS off).
    pub gps_pose: Option<Pose>,
    /// GPS/INS samples with times in `[t_i, t_{i+1})`.
    pub gps_samples: Vec<Pose>,
    /// Every object present in the scene at the frame time (all of them, except recorded
    /// people before their first or after their last sample).
    pub ground_truth: Vec<GroundTruth>,
}
