//! Tracking (SPEC §3–4, paper §2.2–2.3): one frame of observations (segment centroids in the
//! vehicle frame, with their normalised geometric features or an external detection's size) plus
//! the ego pose in, the current tracks out (world frame, stable ids, state and covariance,
//! status, moving flag).
//!
//! As in Autoware's `multi_object_tracker`, three concerns are kept apart:
//! - **motion model** ([`kalman`]): constant-velocity Kalman filter on `[x, y, ẋ, ẏ]` in the world
//!   frame, white-acceleration process noise, Joseph-form update;
//! - **association** ([`gating`], [`assignment`], [`geometric`]): χ² gate on the squared
//!   Mahalanobis distance, a spatial grid for candidate pairs, independent gated groups
//!   (connected components), optimal one-to-one assignment per group with `lsap`, and in
//!   `enhanced` mode the paper's geometric model deciding inside ambiguous groups;
//! - **life cycle** ([`lifecycle`]): tentative → confirmed (M of N), coasting, occluded,
//!   deletion, duplicate merge, moving/stationary with hysteresis.
//!
//! [`Tracker`] puts them together; it owns no I/O. The method and every default are argued in
//! `docs/tracking.md`.

pub mod assignment;
pub mod boxes;
pub mod gating;
pub mod geometric;
pub mod kalman;
pub mod lifecycle;
mod tracker;

pub use geometric::{GeometricKind, GeometricModel};
pub use tracker::{Track, TrackStatus, Tracker};

use serde::{Deserialize, Serialize};

use crate::config::Documented;
use crate::error::{Error, Result};
use crate::types::FeatureVector;

/// How observations are assigned to tracks inside an ambiguous gated group.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum AssociationMode {
    /// Plain GNN: the kinematic cost everywhere.
    Conventional,
    /// The paper's: kinematics first; where a gate holds two or more observations or an
    /// observation falls in two or more gates, the geometric score decides in that group.
    #[default]
    Enhanced,
}

impl AssociationMode {
    /// The mode's name as written in configuration files and reports.
    pub fn as_str(self) -> &'static str {
        match self {
            AssociationMode::Conventional => "conventional",
            AssociationMode::Enhanced => "enhanced",
        }
    }
}

/// The `[tracking]` section. Defaults are argued in `docs/tracking.md`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackingConfig {
    /// `conventional` or `enhanced`.
    pub association: AssociationMode,
    /// Spectral density `q` of the white acceleration noise per axis, m²/s³.
    pub process_noise_psd_m2_s3: f64,
    /// Measurement noise variance per axis of an observed centroid, m² (`R = r·I`).
    pub measurement_noise_m2: f64,
    /// χ² gate on the squared Mahalanobis distance (2 dof).
    pub gate_chi2: f64,
    /// Variance of the velocity of a new track per axis, m²/s².
    pub initial_velocity_variance_m2_s2: f64,
    /// Hits needed within the last `confirm_window` scans to confirm a tentative track.
    pub confirm_hits: u32,
    /// Window, in scans, for `confirm_hits`.
    pub confirm_window: u32,
    /// A confirmed track unobserved for longer than this is deleted, seconds.
    pub max_coast_s: f64,
    /// The same for a track that is occluded (shadowed by, or merged with, another observation), s.
    pub occluded_max_coast_s: f64,
    /// Half width of the shadow an observation casts behind itself, metres.
    pub occluder_half_width_m: f64,
    /// An unobserved track this close to an observation counts as merged with it, metres.
    pub occlusion_near_m: f64,
    /// A tentative track observed closer than this to another observed track is a duplicate, m.
    pub duplicate_merge_distance_m: f64,
    /// Number of recent feature vectors in a track's geometric model (paper: 20).
    pub geometric_window: usize,
    /// Floor on a feature's spread in the geometric score, in normalised (η) units.
    pub feature_spread_floor: f64,
    /// Floor on a size dimension's spread for external detections, metres.
    pub size_spread_floor_m: f64,
    /// Prior spread of a size dimension before a track has seen many detections, metres.
    pub size_prior_spread_m: f64,
    /// Weight of the kinematic cost added to the geometric score in ambiguous groups.
    pub enhanced_kinematic_weight: f64,
    /// A stationary track becomes moving when speed − k·σ exceeds this, m/s.
    pub moving_speed_on_mps: f64,
    /// A moving track becomes stationary when its speed falls below this, m/s.
    pub moving_speed_off_mps: f64,
    /// `k`, the number of speed standard deviations for `moving_speed_on_mps`.
    pub moving_confidence_sigmas: f64,
    /// Cell size of the spatial grid that finds candidate pairs, metres.
    pub grid_cell_m: f64,
    /// Observations with a detector score below this may update tracks but start none
    /// (default: off, every unassigned observation starts a tentative track).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub birth_min_score: Option<f64>,
    /// Two-stage association (ByteTrack, SimpleTrack): observations with a detector score below
    /// this are offered only to the tracks the other observations left unassigned (default: off,
    /// one assignment for all).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub second_stage_below_score: Option<f64>,
    /// Score-driven confirmation: a tentative track updated with (or started by) an observation
    /// whose detector score is at least this is confirmed at once, whatever its M of N
    /// (default: off).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub confirm_min_score: Option<f64>,
    /// Weight of the box term `1 − GIoU` (bird's-eye view, oriented boxes; in [0, 2]) added to
    /// the kinematic cost of a pair whose observation and track both carry a box (external
    /// detections with size and heading); default: off, centres only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub box_cost_weight: Option<f64>,
}

impl Default for TrackingConfig {
    fn default() -> Self {
        Self {
            association: AssociationMode::Enhanced,
            process_noise_psd_m2_s3: 1.0,
            measurement_noise_m2: 0.02,
            gate_chi2: 9.21,
            initial_velocity_variance_m2_s2: 4.0,
            confirm_hits: 2,
            confirm_window: 3,
            max_coast_s: 2.0,
            occluded_max_coast_s: 4.0,
            occluder_half_width_m: 0.4,
            occlusion_near_m: 1.0,
            duplicate_merge_distance_m: 0.3,
            geometric_window: 20,
            feature_spread_floor: 0.2,
            size_spread_floor_m: 0.05,
            size_prior_spread_m: 0.3,
            enhanced_kinematic_weight: 1.0,
            moving_speed_on_mps: 0.5,
            moving_speed_off_mps: 0.3,
            moving_confidence_sigmas: 2.0,
            grid_cell_m: 2.0,
            birth_min_score: None,
            second_stage_below_score: None,
            confirm_min_score: None,
            box_cost_weight: None,
        }
    }
}

impl TrackingConfig {
    /// Checks ranges; the message names the field.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("process_noise_psd_m2_s3", self.process_noise_psd_m2_s3),
            ("measurement_noise_m2", self.measurement_noise_m2),
            ("gate_chi2", self.gate_chi2),
            (
                "initial_velocity_variance_m2_s2",
                self.initial_velocity_variance_m2_s2,
            ),
            ("max_coast_s", self.max_coast_s),
            ("occluded_max_coast_s", self.occluded_max_coast_s),
            ("feature_spread_floor", self.feature_spread_floor),
            ("size_spread_floor_m", self.size_spread_floor_m),
            ("size_prior_spread_m", self.size_prior_spread_m),
            ("grid_cell_m", self.grid_cell_m),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(
                    format!("tracking.{name}"),
                    format!("must be a positive finite number, got {v}"),
                ));
            }
        }
        let non_negative = [
            ("occluder_half_width_m", self.occluder_half_width_m),
            ("occlusion_near_m", self.occlusion_near_m),
            (
                "duplicate_merge_distance_m",
                self.duplicate_merge_distance_m,
            ),
            ("enhanced_kinematic_weight", self.enhanced_kinematic_weight),
            ("moving_speed_on_mps", self.moving_speed_on_mps),
            ("moving_speed_off_mps", self.moving_speed_off_mps),
            ("moving_confidence_sigmas", self.moving_confidence_sigmas),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(
                    format!("tracking.{name}"),
                    format!("must be a non-negative finite number, got {v}"),
                ));
            }
        }
        if self.confirm_hits == 0 || self.confirm_window < self.confirm_hits {
            return Err(Error::invalid(
                "tracking.confirm_hits",
                format!(
                    "need 1 ≤ confirm_hits ≤ confirm_window, got {} of {}",
                    self.confirm_hits, self.confirm_window
                ),
            ));
        }
        if self.confirm_window > 32 {
            return Err(Error::invalid(
                "tracking.confirm_window",
                format!("at most 32 scans, got {}", self.confirm_window),
            ));
        }
        for (name, v) in [
            ("birth_min_score", self.birth_min_score),
            ("second_stage_below_score", self.second_stage_below_score),
            ("confirm_min_score", self.confirm_min_score),
        ] {
            if let Some(s) = v {
                if !s.is_finite() {
                    return Err(Error::invalid(
                        format!("tracking.{name}"),
                        format!("must be a finite number, got {s}"),
                    ));
                }
            }
        }
        if let Some(w) = self.box_cost_weight {
            if !(w.is_finite() && w >= 0.0) {
                return Err(Error::invalid(
                    "tracking.box_cost_weight",
                    format!("must be a non-negative finite number, got {w}"),
                ));
            }
        }
        if self.geometric_window == 0 {
            return Err(Error::invalid(
                "tracking.geometric_window",
                "must be at least 1",
            ));
        }
        if self.moving_speed_off_mps > self.moving_speed_on_mps {
            return Err(Error::invalid(
                "tracking.moving_speed_off_mps",
                "must not exceed moving_speed_on_mps (hysteresis)",
            ));
        }
        if self.occluded_max_coast_s < self.max_coast_s {
            return Err(Error::invalid(
                "tracking.occluded_max_coast_s",
                "must be at least max_coast_s",
            ));
        }
        Ok(())
    }
}

impl Documented for TrackingConfig {
    const SECTION: &'static str = "tracking";
    const SECTION_DOC: &'static str =
        "Kalman-filter GNN tracking with the paper's geometric model (docs/tracking.md).";
    const FIELD_DOCS: &'static [(&'static str, &'static str)] = &[
        (
            "association",
            "conventional (plain GNN) or enhanced (geometric score decides ambiguous groups).",
        ),
        (
            "process_noise_psd_m2_s3",
            "White-acceleration spectral density q per axis, m²/s³.",
        ),
        (
            "measurement_noise_m2",
            "Centroid measurement variance per axis, m² (R = r·I).",
        ),
        (
            "gate_chi2",
            "Chi-square gate on the squared Mahalanobis distance (9.21 = 99 %, 2 dof).",
        ),
        (
            "initial_velocity_variance_m2_s2",
            "Velocity variance per axis of a new track, m²/s².",
        ),
        (
            "confirm_hits",
            "M: hits within the last N scans that confirm a tentative track.",
        ),
        (
            "confirm_window",
            "N: window for confirm_hits, scans (≤ 32).",
        ),
        (
            "max_coast_s",
            "A track unobserved for longer than this is deleted, seconds.",
        ),
        (
            "occluded_max_coast_s",
            "Deletion time for a track hidden behind or merged with another object, seconds.",
        ),
        (
            "occluder_half_width_m",
            "Half width of the shadow an observation casts away from the sensor, metres.",
        ),
        (
            "occlusion_near_m",
            "An unobserved track this close to an observation counts as merged with it, metres.",
        ),
        (
            "duplicate_merge_distance_m",
            "A tentative track observed this close to another observed track is dropped, metres.",
        ),
        (
            "geometric_window",
            "K: recent feature vectors kept per track (paper: 20).",
        ),
        (
            "feature_spread_floor",
            "Floor on a feature's spread in the geometric score, normalised units.",
        ),
        (
            "size_spread_floor_m",
            "Floor on a size dimension's spread (external detections), metres.",
        ),
        (
            "size_prior_spread_m",
            "Prior spread of a size dimension for young tracks, metres.",
        ),
        (
            "enhanced_kinematic_weight",
            "Weight of the kinematic cost added to the geometric score in ambiguous groups.",
        ),
        (
            "moving_speed_on_mps",
            "Becomes moving when speed − k·σ_speed exceeds this, m/s.",
        ),
        (
            "moving_speed_off_mps",
            "Becomes stationary when the speed estimate falls below this, m/s.",
        ),
        (
            "moving_confidence_sigmas",
            "k for moving_speed_on_mps, standard deviations.",
        ),
        (
            "grid_cell_m",
            "Cell size of the spatial grid for candidate pairs, metres.",
        ),
        (
            "birth_min_score",
            "Detections scoring below this update tracks but start none (unset: off).",
        ),
        (
            "second_stage_below_score",
            "Detections scoring below this go only to tracks the others left unassigned (unset: off).",
        ),
        (
            "confirm_min_score",
            "A detection scoring at least this confirms its tentative track at once (unset: off).",
        ),
        (
            "box_cost_weight",
            "Weight of 1 − GIoU of the bird's-eye-view boxes in the pair cost (unset: centres only).",
        ),
    ];
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    #[test]
    fn tracking_section_parses_and_validates() {
        let cfg = Config::from_toml_str(
            "[tracking]\nassociation = \"conventional\"\nmax_coast_s = 1.5\n",
        )
        .unwrap();
        assert_eq!(cfg.tracking.association, AssociationMode::Conventional);
        assert_eq!(cfg.tracking.max_coast_s, 1.5);
        assert_eq!(cfg.tracking.gate_chi2, 9.21);
        let err = Config::from_toml_str("[tracking]\nassociation = \"greedy\"\n").unwrap_err();
        assert!(err.to_string().contains("greedy"), "{err}");
        assert!(TrackingConfig::default().validate().is_ok());
        let bad = TrackingConfig {
            confirm_hits: 4,
            confirm_window: 3,
            ..TrackingConfig::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("confirm_hits"));
        let bad = TrackingConfig {
            occluded_max_coast_s: 1.0,
            ..TrackingConfig::default()
        };
        assert!(bad.validate().is_err());
    }
}
