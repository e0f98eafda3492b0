//! Per-laser calibration of a Velodyne sensor: built-in factory tables (HDL-32E, VLP-16,
//! VLP-32C) and the ROS velodyne driver's YAML calibration files (angles in radians, offsets in
//! metres). In: a model or a YAML file. Out: a [`Calibration`] with, for every laser in firing
//! (channel) order, its elevation, azimuth offset, distance correction and ring (0 = lowest).
//!
//! Sources checked: the Velodyne user manuals' tables as carried by the velodyne_decoder and ROS
//! velodyne drivers (HDL-32E −30.67° … +10.67° interleaved; VLP-16 −15° … +15° interleaved in
//! 2° steps; VLP-32C −25° … +15° with azimuth offsets of ±1.4° / ±4.2°).

use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::types::SensorModel;

/// One laser's corrections, ROS velodyne driver conventions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaserCalibration {
    /// Elevation of the beam, radians, positive up.
    pub vert_rad: f64,
    /// Azimuth offset subtracted from the encoder angle (ROS `rot_correction`), radians, in the
    /// sensor's clockwise angle convention.
    pub rot_rad: f64,
    /// Added to every measured distance, metres.
    pub dist_correction_m: f64,
    /// Vertical offset of the beam origin, metres.
    pub vert_offset_m: f64,
    /// Horizontal offset of the beam origin, metres.
    pub horiz_offset_m: f64,
    /// Elevation order, 0 = lowest beam.
    pub ring: u16,
    // Cached trigonometry: computed once, used per point.
    pub(crate) sin_vert: f64,
    pub(crate) cos_vert: f64,
}

/// The calibration of one sensor: lasers in channel order and the distance unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Lasers in channel (firing) order, as the packet lists them.
    pub lasers: Vec<LaserCalibration>,
    /// Metres per distance count: 0.002 for HDL-32E and VLP-16, 0.004 for VLP-32C.
    pub distance_resolution_m: f64,
}

const HDL32E_VERT_DEG: [f64; 32] = [
    -30.67, -9.33, -29.33, -8.00, -28.00, -6.67, -26.67, -5.33, -25.33, -4.00, -24.00, -2.67,
    -22.67, -1.33, -21.33, 0.00, -20.00, 1.33, -18.67, 2.67, -17.33, 4.00, -16.00, 5.33, -14.67,
    6.67, -13.33, 8.00, -12.00, 9.33, -10.67, 10.67,
];

const VLP16_VERT_DEG: [f64; 16] = [
    -15.0, 1.0, -13.0, 3.0, -11.0, 5.0, -9.0, 7.0, -7.0, 9.0, -5.0, 11.0, -3.0, 13.0, -1.0, 15.0,
];

/// VLP-32C (vertical, azimuth offset) in degrees, channel order (VLP-32C manual table 9-2).
const VLP32C_DEG: [(f64, f64); 32] = [
    (-25.0, 1.4),
    (-1.0, -4.2),
    (-1.667, 1.4),
    (-15.639, -1.4),
    (-11.31, 1.4),
    (0.0, -1.4),
    (-0.667, 4.2),
    (-8.843, -1.4),
    (-7.254, 1.4),
    (0.333, -4.2),
    (-0.333, 1.4),
    (-6.148, -1.4),
    (-5.333, 4.2),
    (1.333, -1.4),
    (0.667, 4.2),
    (-4.0, -1.4),
    (-4.667, 1.4),
    (1.667, -4.2),
    (1.0, 1.4),
    (-3.667, -4.2),
    (-3.333, 4.2),
    (3.333, -1.4),
    (2.333, 1.4),
    (-2.667, -1.4),
    (-3.0, 1.4),
    (7.0, -1.4),
    (4.667, 1.4),
    (-2.333, -4.2),
    (-2.0, 4.2),
    (15.0, -1.4),
    (10.333, 1.4),
    (-1.333, -1.4),
];

#[derive(Deserialize)]
struct RosYaml {
    lasers: Vec<RosLaser>,
    #[serde(default)]
    distance_resolution: Option<f64>,
    #[serde(default)]
    num_lasers: Option<usize>,
}

#[derive(Deserialize)]
struct RosLaser {
    laser_id: usize,
    #[serde(default)]
    rot_correction: f64,
    vert_correction: f64,
    #[serde(default)]
    dist_correction: f64,
    #[serde(default)]
    vert_offset_correction: f64,
    #[serde(default)]
    horiz_offset_correction: f64,
}

impl Calibration {
    /// The built-in factory table of `model`; `Err` for models without one.
    pub fn builtin(model: SensorModel) -> Result<Self> {
        let deg = std::f64::consts::PI / 180.0;
        let (table, res): (Vec<(f64, f64)>, f64) = match model {
            SensorModel::Hdl32e => (HDL32E_VERT_DEG.iter().map(|&v| (v, 0.0)).collect(), 0.002),
            SensorModel::Vlp16 => (VLP16_VERT_DEG.iter().map(|&v| (v, 0.0)).collect(), 0.002),
            // The manual's azimuth offset δ is added to the encoder angle; ROS stores it negated
            // as rot_correction (subtracted), which is what `rot_rad` holds.
            SensorModel::Vlp32c => (VLP32C_DEG.iter().map(|&(v, a)| (v, -a)).collect(), 0.004),
            other => {
                return Err(Error::invalid(
                    "velodyne calibration",
                    format!("no built-in calibration for sensor model {other}"),
                ))
            }
        };
        let lasers = table
            .iter()
            .map(|&(v, r)| LaserCalibration::new(v * deg, r * deg, 0.0, 0.0, 0.0))
            .collect();
        Ok(Self::with_rings(lasers, res))
    }

    /// Reads a ROS velodyne driver calibration YAML (`lasers: [{laser_id, vert_correction,
    /// rot_correction, dist_correction, ...}]`, radians and metres). `dist_correction_x/y` and
    /// the focal parameters (used by the HDL-64E's two-point correction) are not applied.
    /// The distance resolution comes from the file's `distance_resolution`, else `model`'s.
    pub fn from_ros_yaml(path: &Path, model: SensorModel) -> Result<Self> {
        let text = crate::error::read_regular_text(path)?;
        Self::from_ros_yaml_str(&text, &path.display().to_string(), model)
    }

    /// As [`Calibration::from_ros_yaml`], from text; `name` is used in error messages.
    pub fn from_ros_yaml_str(text: &str, name: &str, model: SensorModel) -> Result<Self> {
        let doc: RosYaml =
            serde_yaml_ng::from_str(text).map_err(|e| Error::format(name, e.to_string()))?;
        let n = doc.lasers.len();
        if n == 0 {
            return Err(Error::format(name, "calibration lists no lasers"));
        }
        if let Some(declared) = doc.num_lasers {
            if declared != n {
                return Err(Error::format(
                    name,
                    format!("num_lasers is {declared} but {n} lasers are listed"),
                ));
            }
        }
        let mut slots: Vec<Option<LaserCalibration>> = vec![None; n];
        for l in &doc.lasers {
            let slot = slots.get_mut(l.laser_id).ok_or_else(|| {
                Error::format(
                    name,
                    format!("laser_id {} out of range for {n} lasers", l.laser_id),
                )
            })?;
            if slot.is_some() {
                return Err(Error::format(
                    name,
                    format!("laser_id {} listed twice", l.laser_id),
                ));
            }
            let vals = [
                l.vert_correction,
                l.rot_correction,
                l.dist_correction,
                l.vert_offset_correction,
                l.horiz_offset_correction,
            ];
            if vals.iter().any(|v| !v.is_finite()) || l.vert_correction.abs() > 1.6 {
                return Err(Error::format(
                    name,
                    format!(
                        "laser_id {}: non-finite value or vert_correction beyond ±90° (radians expected)",
                        l.laser_id
                    ),
                ));
            }
            *slot = Some(LaserCalibration::new(
                l.vert_correction,
                l.rot_correction,
                l.dist_correction,
                l.vert_offset_correction,
                l.horiz_offset_correction,
            ));
        }
        let lasers: Vec<LaserCalibration> = slots.into_iter().flatten().collect();
        let res = match doc.distance_resolution {
            Some(r) if r > 0.0 && r.is_finite() => r,
            Some(r) => {
                return Err(Error::format(
                    name,
                    format!("distance_resolution {r} is not a positive number"),
                ))
            }
            None => Self::builtin(model)
                .map(|c| c.distance_resolution_m)
                .unwrap_or(0.002),
        };
        Ok(Self::with_rings(lasers, res))
    }

    /// Number of lasers.
    pub fn num_lasers(&self) -> usize {
        self.lasers.len()
    }

    /// Assigns rings by elevation rank (ties keep channel order).
    fn with_rings(mut lasers: Vec<LaserCalibration>, distance_resolution_m: f64) -> Self {
        let mut order: Vec<usize> = (0..lasers.len()).collect();
        order.sort_by(|&a, &b| lasers[a].vert_rad.total_cmp(&lasers[b].vert_rad));
        for (ring, &channel) in order.iter().enumerate() {
            lasers[channel].ring = ring as u16;
        }
        Self {
            lasers,
            distance_resolution_m,
        }
    }
}

impl LaserCalibration {
    fn new(vert: f64, rot: f64, dist: f64, vert_off: f64, horiz_off: f64) -> Self {
        Self {
            vert_rad: vert,
            rot_rad: rot,
            dist_correction_m: dist,
            vert_offset_m: vert_off,
            horiz_offset_m: horiz_off,
            ring: 0,
            sin_vert: vert.sin(),
            cos_vert: vert.cos(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hdl32e_rings_follow_elevation() {
        let c = Calibration::builtin(SensorModel::Hdl32e).unwrap();
        assert_eq!(c.num_lasers(), 32);
        // Channel 0 is the lowest beam, channel 31 the highest, channel 1 (−9.33°) is ring 16.
        assert_eq!(c.lasers[0].ring, 0);
        assert_eq!(c.lasers[31].ring, 31);
        assert_eq!(c.lasers[1].ring, 16);
        let mut by_ring = c.lasers.clone();
        by_ring.sort_by_key(|l| l.ring);
        for w in by_ring.windows(2) {
            // 1.33° steps (4/3 degree rounding in the table)
            let step = (w[1].vert_rad - w[0].vert_rad).to_degrees();
            assert!((step - 1.333).abs() < 0.01, "{step}");
        }
    }

    #[test]
    fn vlp32c_spans_minus25_to_plus15() {
        let c = Calibration::builtin(SensorModel::Vlp32c).unwrap();
        let lo = c.lasers.iter().find(|l| l.ring == 0).unwrap();
        let hi = c.lasers.iter().find(|l| l.ring == 31).unwrap();
        assert!((lo.vert_rad.to_degrees() + 25.0).abs() < 1e-9);
        assert!((hi.vert_rad.to_degrees() - 15.0).abs() < 1e-9);
        assert_eq!(c.distance_resolution_m, 0.004);
    }

    #[test]
    fn yaml_errors_name_the_problem() {
        let bad = "lasers:\n- {laser_id: 0, vert_correction: 0.1}\n- {laser_id: 0, vert_correction: 0.2}\n";
        let e = Calibration::from_ros_yaml_str(bad, "x.yaml", SensorModel::Hdl32e).unwrap_err();
        assert!(
            e.to_string().contains("x.yaml") && e.to_string().contains("twice"),
            "{e}"
        );
        let degrees = "lasers:\n- {laser_id: 0, vert_correction: -30.67}\n";
        assert!(Calibration::from_ros_yaml_str(degrees, "d", SensorModel::Hdl32e).is_err());
        assert!(Calibration::from_ros_yaml_str("lasers: 3", "t", SensorModel::Hdl32e).is_err());
    }
}
