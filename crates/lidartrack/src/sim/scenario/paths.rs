//! Scripted paths: waypoints followed at constant speed, with optional waits.
//!
//! In: a [`PathSpec`] (the ego vehicle's `[ego]`, or the walk of a `[[person]]`). Out: a
//! prepared [`Path`] that says for any time `t` where its walker is, which way it faces and how
//! far it has gone ([`PathState`]). The state knows nothing of what walks the path, so the same
//! paths move the vehicle and the people.

use serde::{Deserialize, Serialize};

use super::PathState;
use crate::error::{Error, Result};

/// A path of waypoints followed at constant speed, with optional waits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSpec {
    /// Waypoints `[x, y]`, world frame, metres. One waypoint: standing still.
    pub path: Vec<[f64; 2]>,
    /// Speed along the path, metres per second.
    #[serde(default = "default_speed")]
    pub speed_mps: f64,
    /// Time at which it leaves the first waypoint, seconds.
    #[serde(default)]
    pub start_s: f64,
    /// Wait at each waypoint on arrival, seconds (missing entries: no wait).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub waits_s: Vec<f64>,
    /// Speed of each segment (waypoint i → i+1), metres per second; missing entries use
    /// `speed_mps`. At most one per segment; an empty list in a file is refused (it gives no
    /// speed, and was surely meant to give some).
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        deserialize_with = "non_empty_speeds"
    )]
    pub speeds_mps: Vec<f64>,
    /// Heading while standing still before the path starts (used when the path has one
    /// waypoint), radians.
    #[serde(default)]
    pub initial_yaw_rad: f64,
}

pub(super) fn default_speed() -> f64 {
    1.4
}

/// `speeds_mps` as written in a file: a list with at least one speed.
pub(super) fn non_empty_speeds<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Vec<f64>, D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    if v.is_empty() {
        return Err(serde::de::Error::custom(
            "speeds_mps = [] gives no speed: leave it out to use speed_mps on every segment, \
             or give one speed per segment",
        ));
    }
    Ok(v)
}

/// A path prepared for evaluation: timed segments.
#[derive(Debug, Clone)]
pub struct Path {
    points: Vec<[f64; 2]>,
    /// Per segment `i` (points i → i+1): departure time, arrival time, cumulative distance at
    /// departure, heading.
    segments: Vec<(f64, f64, f64, f64)>,
    initial_yaw: f64,
}

impl Path {
    /// Prepares `spec`; `what` names it in errors.
    pub fn new(spec: &PathSpec, what: &str) -> Result<Self> {
        if spec.path.is_empty() {
            return Err(Error::invalid(what, "path has no waypoints"));
        }
        if !(spec.speed_mps > 0.0 && spec.speed_mps.is_finite()) {
            return Err(Error::invalid(what, "speed_mps must be positive"));
        }
        if spec.speeds_mps.iter().any(|v| !(*v > 0.0 && v.is_finite())) {
            return Err(Error::invalid(what, "speeds_mps must be positive"));
        }
        let segments = spec.path.len() - 1;
        if spec.speeds_mps.len() > segments {
            return Err(Error::invalid(
                what,
                format!(
                    "{} speeds_mps for {segments} path segment{} ({} waypoints): one speed per \
                     segment at most",
                    spec.speeds_mps.len(),
                    if segments == 1 { "" } else { "s" },
                    spec.path.len()
                ),
            ));
        }
        if spec.waits_s.iter().any(|w| w.is_nan() || *w < 0.0) || !spec.start_s.is_finite() {
            return Err(Error::invalid(what, "waits_s and start_s must be ≥ 0"));
        }
        if spec.path.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::invalid(what, "a waypoint is not finite"));
        }
        let wait = |i: usize| spec.waits_s.get(i).copied().unwrap_or(0.0);
        let mut t = spec.start_s + wait(0);
        let mut dist = 0.0;
        let mut segments = Vec::new();
        let mut last_yaw = spec.initial_yaw_rad;
        for i in 0..spec.path.len().saturating_sub(1) {
            let (a, b) = (spec.path[i], spec.path[i + 1]);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            let yaw = if len > 1e-9 {
                (b[1] - a[1]).atan2(b[0] - a[0])
            } else {
                last_yaw
            };
            last_yaw = yaw;
            let speed = spec.speeds_mps.get(i).copied().unwrap_or(spec.speed_mps);
            let arrive = t + len / speed;
            segments.push((t, arrive, dist, yaw));
            dist += len;
            t = arrive + wait(i + 1);
        }
        let initial_yaw = segments
            .first()
            .map(|s| s.3)
            .unwrap_or(spec.initial_yaw_rad);
        Ok(Self {
            points: spec.path.clone(),
            segments,
            initial_yaw,
        })
    }

    /// Position and heading at time `t`, seconds. Before the start it stands at the first
    /// waypoint, after the end at the last one.
    pub fn at(&self, t: f64) -> PathState {
        let first = self.points[0];
        let mut state = PathState {
            x_m: first[0],
            y_m: first[1],
            yaw_rad: self.initial_yaw,
            travelled_m: 0.0,
        };
        for (i, &(t0, t1, d0, yaw)) in self.segments.iter().enumerate() {
            if t < t0 {
                break;
            }
            let (a, b) = (self.points[i], self.points[i + 1]);
            let f = if t1 > t0 {
                ((t - t0) / (t1 - t0)).min(1.0)
            } else {
                1.0
            };
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            state = PathState {
                x_m: a[0] + f * (b[0] - a[0]),
                y_m: a[1] + f * (b[1] - a[1]),
                yaw_rad: yaw,
                travelled_m: d0 + f * len,
            };
        }
        state
    }

    /// Time at which the last waypoint is reached, seconds.
    pub fn end_time_s(&self) -> f64 {
        self.segments.last().map(|s| s.1).unwrap_or(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_timing_with_waits() {
        let spec = PathSpec {
            path: vec![[0.0, 0.0], [10.0, 0.0], [10.0, 5.0]],
            speed_mps: 2.0,
            start_s: 1.0,
            waits_s: vec![0.0, 3.0],
            speeds_mps: vec![],
            initial_yaw_rad: 0.0,
        };
        let p = Path::new(&spec, "t").unwrap();
        assert_eq!(p.at(0.5).x_m, 0.0);
        assert!((p.at(3.5).x_m - 5.0).abs() < 1e-12);
        // Arrives at (10, 0) at t = 6, waits until 9, then 2.5 s to (10, 5).
        let w = p.at(7.0);
        assert!((w.x_m - 10.0).abs() < 1e-12 && w.y_m.abs() < 1e-12);
        let q = p.at(10.0);
        assert!((q.y_m - 2.0).abs() < 1e-12);
        assert!((q.yaw_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((p.end_time_s() - 11.5).abs() < 1e-12);
        assert_eq!(p.at(100.0).y_m, 5.0);
    }
}
