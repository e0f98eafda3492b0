//! The sections of a scenario file that are plain parameters: sensor, GPS, people and static
//! objects.
//!
//! In: TOML (through serde, unknown fields refused). Out: the structs, with the defaults a file
//! may leave out. No behaviour lives here: the simulator, [`super::Scene`] and the body model
//! read these fields. The terrain ([`super::Ground`]) and the paths ([`super::PathSpec`]) are
//! parts of the file too, but they sit with the code that evaluates them.

use serde::{Deserialize, Serialize};

use super::paths::{default_speed, PathSpec};

/// Simulated LiDAR (an HDL-32E; the beam table is fixed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimSensor {
    /// Rotation rate, hertz, 5–20.
    pub rotation_hz: f64,
    /// Height of the optical centre above the ground under the vehicle, metres.
    pub height_m: f64,
    /// Longest range that returns, metres.
    pub max_range_m: f64,
    /// Standard deviation of the Gaussian range noise, metres.
    pub range_noise_sigma_m: f64,
    /// Probability that a ray which hits something returns nothing, 0–1.
    pub dropout_probability: f64,
}

impl Default for SimSensor {
    fn default() -> Self {
        Self {
            rotation_hz: 10.0,
            height_m: 1.8,
            max_range_m: 100.0,
            range_noise_sigma_m: 0.02,
            dropout_probability: 0.01,
        }
    }
}

/// GPS/INS pose model: white Gaussian noise on each sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GpsModel {
    /// Samples per second, hertz; 0 turns GPS off.
    pub rate_hz: f64,
    /// Standard deviation of the x and y position error, metres.
    pub position_sigma_m: f64,
    /// Standard deviation of the heading error, radians.
    pub heading_sigma_rad: f64,
}

impl Default for GpsModel {
    fn default() -> Self {
        Self {
            rate_hz: 20.0,
            position_sigma_m: 0.05,
            heading_sigma_rad: 0.005,
        }
    }
}

/// A person: two legs (cylinders), torso (ellipsoid), neck (cylinder) and head (ellipsoid).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PersonSpec {
    /// Label for humans; not used by the simulator.
    #[serde(default)]
    pub name: String,
    /// Standing height, metres (built-ins use 1.5–1.95).
    pub height_m: f64,
    /// Shoulder width, metres.
    pub width_m: f64,
    /// Chest depth, metres.
    pub depth_m: f64,
    /// Waypoints `[x, y]`, world frame, metres.
    pub path: Vec<[f64; 2]>,
    /// Walking speed, metres per second.
    #[serde(default = "default_speed")]
    pub speed_mps: f64,
    /// Time at which the person leaves the first waypoint, seconds.
    #[serde(default)]
    pub start_s: f64,
    /// Wait at each waypoint on arrival, seconds.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub waits_s: Vec<f64>,
    /// Speed of each segment, metres per second; missing entries use `speed_mps` (as for
    /// [`PathSpec::speeds_mps`]).
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        deserialize_with = "super::paths::non_empty_speeds"
    )]
    pub speeds_mps: Vec<f64>,
}

impl PersonSpec {
    /// The walk as a path.
    pub fn walk(&self) -> PathSpec {
        PathSpec {
            path: self.path.clone(),
            speed_mps: self.speed_mps,
            start_s: self.start_s,
            waits_s: self.waits_s.clone(),
            speeds_mps: self.speeds_mps.clone(),
            initial_yaw_rad: 0.0,
        }
    }
}

/// A box on the ground (wall or parked car).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Centre of the footprint, world x, metres.
    pub x_m: f64,
    /// Centre of the footprint, world y, metres.
    pub y_m: f64,
    /// Heading of the length axis, radians.
    #[serde(default)]
    pub yaw_rad: f64,
    /// Extent along the heading, metres.
    pub length_m: f64,
    /// Extent across the heading, metres.
    pub width_m: f64,
    /// Height above the ground, metres.
    pub height_m: f64,
}

/// A pole (upright cylinder).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoleSpec {
    /// Axis, world x, metres.
    pub x_m: f64,
    /// Axis, world y, metres.
    pub y_m: f64,
    /// Radius, metres.
    pub radius_m: f64,
    /// Height above the ground, metres.
    pub height_m: f64,
}

/// A tree: trunk cylinder and an ellipsoid crown on top of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TreeSpec {
    /// Trunk axis, world x, metres.
    pub x_m: f64,
    /// Trunk axis, world y, metres.
    pub y_m: f64,
    /// Trunk radius, metres.
    pub trunk_radius_m: f64,
    /// Trunk height (where the crown's centre sits), metres.
    pub trunk_height_m: f64,
    /// Horizontal semi-axis of the crown, metres.
    pub crown_radius_m: f64,
    /// Vertical semi-axis of the crown, metres.
    pub crown_half_height_m: f64,
}
