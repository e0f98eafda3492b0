//! Tracking (docs/method.md §7–9, paper §2.2–2.3): one frame of observations (segment centroids in the
//! vehicle frame, with their normalised geometric features or an external detection's size) plus
//! the ego pose in, the current tracks out (world frame, stable ids, state and covariance,
//! status, moving flag).
//!
//! As in Autoware's `multi_object_tracker`, three concerns are kept apart:
//! - **motion model** ([`kalman`]): constant-velocity Kalman filter on `[x, y, ẋ, ẏ]` in the world
//!   frame, white-acceleration process noise, Joseph-form update;
//! - **association**: `association` runs a frame's association and holds its rules (edge costs:
//!   kinematic `L^m + ln det S`, the box term `w·(1 − GIoU)` of [`bev`], the geometric score of
//!   [`geometric`]; the two-stage solve; merged segments), calling `gating` (spatial grid, χ²
//!   gate on the squared Mahalanobis distance, union-find) and `assignment` (the solver:
//!   independent gated groups, optimal one-to-one assignment per group with `lsap`, and in
//!   `enhanced` mode the geometric score deciding inside ambiguous groups);
//! - **life cycle** (`lifecycle`): tentative → confirmed (M of N), coasting, occluded,
//!   deletion, birth, duplicate merge, moving/stationary with hysteresis; and
//!   ([`motion_state`]) the motion state from free-space evidence, which with evidence replaces
//!   the velocity rule and bounds how far a track may be from where it was last seen.
//!
//! A track itself ([`Track`], `tracked_object`) holds its filter state and models and is born
//! from or takes an observation. [`Tracker`] (`tracker`) puts them together, one named step per
//! phase: predict, associate, update and coast, birth, duplicate merge, moving flags, prune; it
//! owns no I/O. The method and every default are argued in `docs/tracking.md`.

pub(crate) mod assignment;
mod association;
pub mod bev;
mod config;
pub(crate) mod gating;
pub mod geometric;
pub mod kalman;
pub(crate) mod lifecycle;
pub mod motion_state;
mod tracked_object;
mod tracker;
pub mod variants;

pub use config::{AssociationMode, TrackingConfig};
pub use geometric::{GeometricKind, GeometricModel};
pub use motion_state::MotionState;
pub use tracked_object::{Track, TrackStatus};
pub use tracker::Tracker;

use crate::types::FeatureVector;

/// One detected object in one frame, as the tracker sees it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Observation {
    /// Centroid `(x_v, y_v)` in the vehicle frame, metres.
    pub position_vehicle_m: [f64; 2],
    /// The segment's eight features, already normalised with the detection stage's η.
    pub features: Option<FeatureVector>,
    /// Box size `(length, width, height)`, metres, for external detections without points.
    pub size_m: Option<[f64; 3]>,
    /// Detector confidence, if any (informational).
    pub score: Option<f64>,
    /// Heading of an external box in the vehicle frame, radians (informational).
    pub yaw_rad: Option<f64>,
    /// Index of this observation in the caller's list, reported back on the track.
    pub source_index: usize,
    /// The segment's class probabilities ([`crate::classify`]), when it was classified.
    pub class_probs: Option<crate::classify::ClassProbs>,
    /// Used for association but kept out of the track's geometric model: a part of a split
    /// segment ([`crate::resegment`]) when `[resegmentation] parts_update_geometric_model` is
    /// false.
    pub keep_out_of_model: bool,
}

impl Observation {
    /// An observation at a vehicle-frame position with nothing else.
    pub fn at(x_v: f64, y_v: f64, source_index: usize) -> Self {
        Self {
            position_vehicle_m: [x_v, y_v],
            source_index,
            ..Self::default()
        }
    }
}
