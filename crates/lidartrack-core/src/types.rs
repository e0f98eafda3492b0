//! Core data types shared by every pipeline stage.
//!
//! Frames and units, used everywhere in lidartrack:
//! - **sensor frame**: origin at the LiDAR's optical centre, x forward, y left, z up (right-handed,
//!   the Velodyne/ROS convention). Points are stored in this frame.
//! - **vehicle frame**: origin on the ground below the vehicle reference point, x forward, y left,
//!   z up. The sensor sits at a fixed mounting offset in it (see `lidartrack::sensor::SensorConfig`).
//! - **world frame**: a fixed, locally flat metric frame (x east, y north, z up unless a dataset
//!   says otherwise) in which the ego pose from GPS/INS is given and in which tracks live.
//!
//! Lengths are metres, times seconds, angles radians, unless a field name says otherwise.

use serde::{Deserialize, Serialize};

/// One LiDAR return, in the sensor frame.
///
/// Stored as `f32` to keep a 70k-point frame small (about 2.2 MB); every stage that accumulates
/// (features, scatter matrices) works in `f64`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[repr(C)] // fields in this order: the Velodyne decoder writes a point as eight 4-byte words
pub struct Point {
    /// x in the sensor frame, metres (forward).
    pub x: f32,
    /// y in the sensor frame, metres (left).
    pub y: f32,
    /// z in the sensor frame, metres (up).
    pub z: f32,
    /// Return intensity as the sensor reports it (0–255 for Velodyne), unitless.
    pub intensity: f32,
    /// Laser index ordered by elevation: 0 is the lowest beam. Not the firing order.
    pub ring: u16,
    /// Horizontal angle of the ray in the sensor frame, radians, counter-clockwise from +x,
    /// in `[0, 2π)`.
    pub azimuth_rad: f32,
    /// Distance from the sensor's optical centre to the return, metres.
    pub range_m: f32,
    /// Time of the firing relative to the scan's start ([`Scan::timestamp_s`]), seconds, ≥ 0.
    pub time_offset_s: f32,
}

impl Point {
    /// A point from Cartesian sensor-frame coordinates; azimuth and range are derived, ring and
    /// time offset are left at 0.
    pub fn from_xyz(x: f32, y: f32, z: f32, intensity: f32) -> Self {
        let mut azimuth = y.atan2(x);
        if azimuth < 0.0 {
            azimuth += std::f32::consts::TAU;
        }
        // atan2 can round up to exactly 2π for tiny negative y; keep the half-open interval.
        if azimuth >= std::f32::consts::TAU {
            azimuth = 0.0;
        }
        Self {
            x,
            y,
            z,
            intensity,
            ring: 0,
            azimuth_rad: azimuth,
            range_m: (x * x + y * y + z * z).sqrt(),
            time_offset_s: 0.0,
        }
    }

    /// Elevation angle of the ray, radians, positive up.
    pub fn elevation_rad(&self) -> f32 {
        let horizontal = (self.x * self.x + self.y * self.y).sqrt();
        self.z.atan2(horizontal)
    }
}

/// Which sensor produced a scan; decides beam tables and firing timing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum SensorModel {
    /// Velodyne HDL-32E: 32 lasers, −30.67° … +10.67°, the paper's sensor.
    #[default]
    Hdl32e,
    /// Velodyne VLP-16 (Puck): 16 lasers, −15° … +15°.
    Vlp16,
    /// Velodyne VLP-32C (Ultra Puck): 32 lasers, −25° … +15°.
    Vlp32c,
    /// Velodyne HDL-64E as used by KITTI: 64 lasers, about −24.9° … +2°.
    Hdl64e,
    /// A cloud of a sensor without a beam table here (Hesai, Ouster, Robosense, another
    /// driver's PCD): rings come with the data, or are found from the scan itself (its point
    /// order or its elevations, `lidartrack::sensor::rings`). Also spelled `auto`.
    #[serde(alias = "auto")]
    Unknown,
}

impl SensorModel {
    /// Number of lasers (rings), or `None` for [`SensorModel::Unknown`].
    pub fn num_lasers(self) -> Option<usize> {
        match self {
            SensorModel::Hdl32e | SensorModel::Vlp32c => Some(32),
            SensorModel::Vlp16 => Some(16),
            SensorModel::Hdl64e => Some(64),
            SensorModel::Unknown => None,
        }
    }
}

impl std::fmt::Display for SensorModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = match self {
            SensorModel::Hdl32e => "hdl32e",
            SensorModel::Vlp16 => "vlp16",
            SensorModel::Vlp32c => "vlp32c",
            SensorModel::Hdl64e => "hdl64e",
            SensorModel::Unknown => "unknown",
        };
        f.write_str(s)
    }
}

impl std::str::FromStr for SensorModel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().replace(['-', '_'], "").as_str() {
            "hdl32e" | "hdl32" => Ok(SensorModel::Hdl32e),
            "vlp16" | "puck" => Ok(SensorModel::Vlp16),
            "vlp32c" | "vlp32" => Ok(SensorModel::Vlp32c),
            "hdl64e" | "hdl64" | "kitti" => Ok(SensorModel::Hdl64e),
            "unknown" | "auto" => Ok(SensorModel::Unknown),
            other => Err(format!(
                "unknown sensor model '{other}' (expected hdl32e, vlp16, vlp32c, hdl64e, or auto \
                 for rings from the scan itself)"
            )),
        }
    }
}

/// One revolution of the sensor (a frame): all points, in the sensor frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scan {
    /// Time of the scan's first firing, seconds, on the clock the poses use.
    pub timestamp_s: f64,
    /// Which sensor produced it.
    pub sensor: SensorModel,
    /// The returns, in firing order where the source has one.
    pub points: Vec<Point>,
    /// True when the scan does not cover a whole revolution (first or last of a capture).
    pub partial: bool,
}

/// The vehicle's pose in the world frame at one instant: the transform from the vehicle frame to
/// the world frame, restricted to the ground plane plus height.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Time of the pose, seconds, on the same clock as [`Scan::timestamp_s`].
    pub time_s: f64,
    /// Vehicle x in the world frame, metres.
    pub x_m: f64,
    /// Vehicle y in the world frame, metres.
    pub y_m: f64,
    /// Vehicle z in the world frame, metres (informational; tracking is planar).
    pub z_m: f64,
    /// Heading: angle of the vehicle's +x axis from the world +x axis, counter-clockwise, radians.
    pub yaw_rad: f64,
}

impl Pose {
    /// Maps a point from the vehicle frame into the world frame (docs/method.md §2.4):
    /// `z_x = x_b + x_v cos θ − y_v sin θ`, `z_y = y_b + x_v sin θ + y_v cos θ`.
    pub fn vehicle_to_world(&self, x_v: f64, y_v: f64) -> (f64, f64) {
        let (s, c) = self.yaw_rad.sin_cos();
        (self.x_m + x_v * c - y_v * s, self.y_m + x_v * s + y_v * c)
    }

    /// Inverse of [`Pose::vehicle_to_world`].
    pub fn world_to_vehicle(&self, x_w: f64, y_w: f64) -> (f64, f64) {
        let (s, c) = self.yaw_rad.sin_cos();
        let (dx, dy) = (x_w - self.x_m, y_w - self.y_m);
        (dx * c + dy * s, -dx * s + dy * c)
    }

    /// Linear interpolation between two poses at `time_s` (heading along the shorter arc).
    /// Outside `[a.time_s, b.time_s]` it extrapolates linearly.
    pub fn interpolate(a: &Pose, b: &Pose, time_s: f64) -> Pose {
        let span = b.time_s - a.time_s;
        let t = if span.abs() < 1e-12 {
            0.0
        } else {
            (time_s - a.time_s) / span
        };
        let dyaw = wrap_angle(b.yaw_rad - a.yaw_rad);
        Pose {
            time_s,
            x_m: a.x_m + t * (b.x_m - a.x_m),
            y_m: a.y_m + t * (b.y_m - a.y_m),
            z_m: a.z_m + t * (b.z_m - a.z_m),
            yaw_rad: wrap_angle(a.yaw_rad + t * dyaw),
        }
    }
}

/// Wraps an angle into `(−π, π]`, radians.
pub fn wrap_angle(a: f64) -> f64 {
    let mut w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI {
        w -= std::f64::consts::TAU;
    }
    w
}

/// A time-ordered series of ego poses with interpolation to any instant.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PoseTrack {
    poses: Vec<Pose>,
}

impl PoseTrack {
    /// Builds a pose track; poses are sorted by time. Returns an error for an empty list or
    /// non-finite values.
    pub fn new(mut poses: Vec<Pose>) -> Result<Self, crate::Error> {
        if poses.is_empty() {
            return Err(crate::Error::invalid("pose list", "no poses"));
        }
        if let Some((i, _)) = poses.iter().enumerate().find(|(_, p)| {
            !(p.time_s.is_finite()
                && p.x_m.is_finite()
                && p.y_m.is_finite()
                && p.z_m.is_finite()
                && p.yaw_rad.is_finite())
        }) {
            return Err(crate::Error::invalid(
                "pose list",
                format!("pose {i} has a non-finite value"),
            ));
        }
        poses.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
        Ok(Self { poses })
    }

    /// The poses, sorted by time.
    pub fn poses(&self) -> &[Pose] {
        &self.poses
    }

    /// The pose at `time_s`, interpolated between the neighbouring poses; clamped to the first or
    /// last pose outside the covered interval (extrapolating a GPS track is worse than holding it).
    pub fn at(&self, time_s: f64) -> Pose {
        let p = &self.poses;
        let idx = p.partition_point(|q| q.time_s <= time_s);
        if idx == 0 {
            return Pose { time_s, ..p[0] };
        }
        if idx >= p.len() {
            return Pose {
                time_s,
                ..p[p.len() - 1]
            };
        }
        Pose::interpolate(&p[idx - 1], &p[idx], time_s)
    }
}

/// Eight geometric features of a segment, in the order of docs/method.md §5.2 (f1 … f8).
pub type FeatureVector = [f64; 8];

/// Names of the eight features, in [`FeatureVector`] order.
pub const FEATURE_NAMES: [&str; 8] = [
    "num_points",
    "sphericity",
    "flatness",
    "linearity",
    "std_dev",
    "kurtosis",
    "avg_dev_median",
    "residual_planarity",
];

/// Which ego pose to read from a recording that holds several (a ROS 2 bag). Every field is optional: with no topic, the first Odometry
/// topic is used, else the first PoseStamped topic, else `/tf`. Frame names filter Odometry and
/// PoseStamped messages (`header.frame_id` = world, `child_frame_id` = vehicle) and pick the
/// chain for `/tf` (default world `map`, falling back to `odom`; default vehicle `base_link`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PoseSelector {
    /// Topic to read.
    pub topic: Option<String>,
    /// Fixed world frame name.
    pub world_frame: Option<String>,
    /// Vehicle (body) frame name.
    pub vehicle_frame: Option<String>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vehicle_world_round_trip() {
        let pose = Pose {
            time_s: 0.0,
            x_m: 10.0,
            y_m: -5.0,
            z_m: 0.0,
            yaw_rad: 0.7,
        };
        let (wx, wy) = pose.vehicle_to_world(3.0, 4.0);
        let (vx, vy) = pose.world_to_vehicle(wx, wy);
        assert!((vx - 3.0).abs() < 1e-12 && (vy - 4.0).abs() < 1e-12);
        // Hand check: a quarter turn maps vehicle +x to world +y.
        let quarter = Pose {
            yaw_rad: std::f64::consts::FRAC_PI_2,
            ..Pose::default()
        };
        let (x, y) = quarter.vehicle_to_world(1.0, 0.0);
        assert!(x.abs() < 1e-12 && (y - 1.0).abs() < 1e-12);
    }

    #[test]
    fn pose_interpolation_takes_short_arc() {
        let a = Pose {
            time_s: 0.0,
            yaw_rad: 3.0,
            ..Pose::default()
        };
        let b = Pose {
            time_s: 1.0,
            yaw_rad: -3.0,
            x_m: 2.0,
            ..Pose::default()
        };
        let m = Pose::interpolate(&a, &b, 0.5);
        assert!((m.x_m - 1.0).abs() < 1e-12);
        // Halfway between 3.0 and −3.0 the short way round is ±π, not 0.
        assert!((m.yaw_rad.abs() - std::f64::consts::PI).abs() < 1e-9);
    }

    #[test]
    fn pose_track_clamps_and_interpolates() {
        let track = PoseTrack::new(vec![
            Pose {
                time_s: 1.0,
                x_m: 0.0,
                ..Pose::default()
            },
            Pose {
                time_s: 2.0,
                x_m: 10.0,
                ..Pose::default()
            },
        ])
        .unwrap();
        assert_eq!(track.at(0.0).x_m, 0.0);
        assert!((track.at(1.25).x_m - 2.5).abs() < 1e-12);
        assert_eq!(track.at(5.0).x_m, 10.0);
        assert!(PoseTrack::new(vec![]).is_err());
    }

    #[test]
    fn point_azimuth_in_range() {
        let p = Point::from_xyz(0.0, -1.0, 0.0, 0.0);
        assert!((p.azimuth_rad - 1.5 * std::f32::consts::PI).abs() < 1e-6);
        let q = Point::from_xyz(1.0, -1e-30, 0.0, 0.0);
        assert!(q.azimuth_rad >= 0.0 && q.azimuth_rad < std::f32::consts::TAU);
    }

    #[test]
    fn sensor_model_parses() {
        assert_eq!(
            "HDL-32E".parse::<SensorModel>().unwrap(),
            SensorModel::Hdl32e
        );
        assert!("lidar9000".parse::<SensorModel>().is_err());
    }
}
