//! The `[motion]` configuration section: free-space motion evidence (docs/method.md §6.4). Every
//! default is argued there.

use documented::DocumentedFields;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The `[motion]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(default, deny_unknown_fields)]
pub struct MotionConfig {
    /// Gather free-space motion evidence (false: a track's motion state comes from its
    /// velocity alone, as before 2026-12-22).
    pub enabled: bool,
    /// Age of the earlier scan each scan is compared with, seconds: long enough for a walking
    /// person to move more than the depth margin (1.2 m/s · 0.5 s = 0.6 m).
    pub lag_s: f64,
    /// Narrowest azimuth column of a range image, degrees; a scan's own azimuth step is used
    /// when it is coarser, so that every column of a ring holds a return.
    pub azimuth_bin_deg: f64,
    /// A return is beyond a point when it is farther than this plus `depth_margin_per_m` ×
    /// range, metres; within it, the point's place is occupied.
    pub depth_margin_m: f64,
    /// Range-proportional part of the depth margin, metres per metre of range.
    pub depth_margin_per_m: f64,
    /// Rays within this distance of a point's direction (at its range) must all return from
    /// beyond it for the point to be free, metres; at least one column and one ring either
    /// side are always checked.
    pub lateral_margin_m: f64,
    /// Points of a segment tested, at most (evenly spread over its points).
    pub max_samples_per_segment: usize,
    /// Points closer to the sensor than this are not tested, metres.
    pub min_range_m: f64,
}

impl MotionConfig {
    /// Scans kept at most, whatever the lag and the rate (memory stays flat for any source).
    pub const MAX_STORED_SCANS: usize = 64;

    /// Checks ranges; the error names the field.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("lag_s", self.lag_s, 10.0),
            ("azimuth_bin_deg", self.azimuth_bin_deg, 10.0),
        ];
        for (name, v, max) in positive {
            if !(v.is_finite() && v > 0.0 && v <= max) {
                return Err(Error::invalid(
                    format!("motion.{name}"),
                    format!("must be in (0, {max}], got {v}"),
                ));
            }
        }
        let non_negative = [
            ("depth_margin_m", self.depth_margin_m, 10.0),
            ("depth_margin_per_m", self.depth_margin_per_m, 1.0),
            ("lateral_margin_m", self.lateral_margin_m, 5.0),
            ("min_range_m", self.min_range_m, 100.0),
        ];
        for (name, v, max) in non_negative {
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                return Err(Error::invalid(
                    format!("motion.{name}"),
                    format!("must be in [0, {max}], got {v}"),
                ));
            }
        }
        if !(1..=100_000).contains(&self.max_samples_per_segment) {
            return Err(Error::invalid(
                "motion.max_samples_per_segment",
                format!(
                    "must be in [1, 100000], got {}",
                    self.max_samples_per_segment
                ),
            ));
        }
        Ok(())
    }
}

impl Default for MotionConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            lag_s: 0.5,
            azimuth_bin_deg: 0.1,
            depth_margin_m: 0.3,
            depth_margin_per_m: 0.01,
            lateral_margin_m: 0.15,
            max_samples_per_segment: 64,
            min_range_m: 1.0,
        }
    }
}
