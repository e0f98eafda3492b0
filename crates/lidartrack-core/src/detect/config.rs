//! The `[detection]` configuration section: the parameters of every detection stage, checked
//! once ([`DetectionConfig::validate`]) and handed to each stage in the form it takes.

use documented::DocumentedFields;
use serde::{Deserialize, Serialize};

use super::ground::{self, GroundParams};
use super::normaliser::Normaliser;
use super::rbnn::BorderRule;
use crate::error::{Error, Result};

/// The `[detection]` configuration section. Defaults: the paper's RBNN-2 and segmentation values
/// (`r` = 0.30 m, `N_r` = 4, 20 points, more than 2 layers); ground and extent values are ours.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(default, deny_unknown_fields)]
pub struct DetectionConfig {
    /// RBNN-2 neighbour radius `r`, metres: points at distance ≤ `r` are neighbours
    /// (paper: 0.30).
    pub radius_m: f64,
    /// RBNN-2 minimum neighbour count `N_r`: a point with at least this many neighbours
    /// (itself not counted) is kept, the others are noise (paper: 4; DBSCAN's `min_samples` =
    /// `N_r` + 1).
    pub min_neighbours: usize,
    /// Noise points next to a cluster: `none` (RBNN-2: noise stays noise) or `dbscan` (a noise
    /// point next to a kept point joins the cluster of its nearest kept neighbour).
    pub border_points: BorderRule,
    /// Returns with a horizontal range below this are dropped (the ego vehicle), metres.
    pub min_range_m: f64,
    /// Remove the ground before clustering.
    pub ground_removal: bool,
    /// Ground filter: azimuth sector width, degrees, from 0.01 (a Velodyne's azimuth step)
    /// to 360.
    pub ground_sector_deg: f64,
    /// Ground filter: steepest slope followed between consecutive ground returns, degrees.
    pub ground_max_slope_deg: f64,
    /// Ground filter: rise above the reference ground point (the last ground return in beam
    /// order) tolerated at any slope, metres.
    pub ground_height_tolerance_m: f64,
    /// Ground filter: longest horizontal run over which the slope allowance grows, metres.
    pub ground_slope_run_cap_m: f64,
    /// Segment: minimum number of points, `min{P_s}` (paper: 20).
    pub min_points: usize,
    /// Segment: minimum number of distinct laser layers (rings), `min{a_s}` (paper: more than
    /// 2, so 3).
    pub min_layers: usize,
    /// Segment: the largest bounding-box side must be at least this, metres.
    pub min_extent_m: f64,
    /// Segment: the larger horizontal bounding-box side must be at most this, metres.
    pub max_extent_xy_m: f64,
    /// Segment: the vertical bounding-box side must be at most this, metres.
    pub max_extent_z_m: f64,
    /// Feature normaliser means, f1..f8 in the order and units of docs/method.md §5.2 (f5, f7
    /// metres, f8 square metres). Default learned from the LiDARNet segments at 0.2 m per unit.
    pub normaliser_mean: [f64; 8],
    /// Feature normaliser standard deviations, f1..f8 as `normaliser_mean`, positive.
    pub normaliser_std: [f64; 8],
}

/// Shipped normaliser: learned by
/// `lidartrack features learn --segments objects/lidarnet --unit-m 0.2` from the 715 real
/// HDL-32E LiDARNet segments (110 pedestrians, 93 cars, 244 bushes, 268 trunks/poles), taking
/// 0.2 m per LiDARNet unit (its median pedestrian is 8.3 units tall). A test re-learns it and
/// checks these numbers.
pub const DEFAULT_NORMALISER: Normaliser = Normaliser {
    mean: [
        451.0993006993007,
        0.13510127583566323,
        0.20537106048195522,
        0.6595276636823817,
        0.8949014803012177,
        1.7913915451521545,
        0.8012508130682438,
        0.04284557931568506,
    ],
    std: [
        383.5852027550326,
        0.12881829247767188,
        0.18444294255164306,
        0.2965567971305446,
        0.2575771278786886,
        0.3370245821336378,
        0.23678509402465125,
        0.047048701375722285,
    ],
};

impl Default for DetectionConfig {
    fn default() -> Self {
        Self {
            radius_m: 0.30,
            min_neighbours: 4,
            border_points: BorderRule::None,
            min_range_m: 1.0,
            ground_removal: true,
            ground_sector_deg: 0.5,
            ground_max_slope_deg: 10.0,
            ground_height_tolerance_m: 0.08,
            ground_slope_run_cap_m: 2.0,
            min_points: 20,
            min_layers: 3,
            min_extent_m: 0.1,
            max_extent_xy_m: 8.0,
            max_extent_z_m: 4.0,
            normaliser_mean: DEFAULT_NORMALISER.mean,
            normaliser_std: DEFAULT_NORMALISER.std,
        }
    }
}

impl DetectionConfig {
    /// The normaliser of this configuration.
    pub fn normaliser(&self) -> Normaliser {
        Normaliser {
            mean: self.normaliser_mean,
            std: self.normaliser_std,
        }
    }

    /// Checks that every value is usable.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, msg: String| Err(Error::invalid(format!("detection.{field}"), msg));
        if !(self.radius_m > 0.0 && self.radius_m.is_finite()) {
            return bad("radius_m", format!("{} must be positive", self.radius_m));
        }
        if !(self.ground_sector_deg >= ground::MIN_SECTOR_DEG && self.ground_sector_deg <= 360.0) {
            return bad(
                "ground_sector_deg",
                format!(
                    "{} must be in [{}, 360]",
                    self.ground_sector_deg,
                    ground::MIN_SECTOR_DEG
                ),
            );
        }
        if !(0.0..90.0).contains(&self.ground_max_slope_deg) {
            return bad(
                "ground_max_slope_deg",
                format!("{} must be in [0, 90)", self.ground_max_slope_deg),
            );
        }
        for (name, v) in [
            ("min_range_m", self.min_range_m),
            ("ground_height_tolerance_m", self.ground_height_tolerance_m),
            ("ground_slope_run_cap_m", self.ground_slope_run_cap_m),
            ("min_extent_m", self.min_extent_m),
            ("max_extent_xy_m", self.max_extent_xy_m),
            ("max_extent_z_m", self.max_extent_z_m),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(name, format!("{v} must be a finite value >= 0"));
            }
        }
        self.normaliser().validate()
    }

    /// The ground filter's parameters from this configuration.
    pub fn ground_params(&self) -> GroundParams {
        GroundParams {
            sector_deg: self.ground_sector_deg,
            max_slope_deg: self.ground_max_slope_deg,
            height_tolerance_m: self.ground_height_tolerance_m,
            slope_run_cap_m: self.ground_slope_run_cap_m,
        }
    }
}
