//! People from a recording: a scenario's `[[recorded]]` entries, and scenarios made around a
//! window of a recording.
//!
//! In: a trajectory CSV (`t,id,x,y`, [`crate::dataset::trajectories`]), which ids or time
//! window, where the recording's ground plane lies in the world (rotation, then offset), and
//! whose body sizes to draw ([`Population`]). Out: one person per recorded id, each a body of a
//! drawn build moving along its interpolated walk ([`RecordedPath`]), existing only between
//! their first and last sample.
//!
//! [`window_scenario`] builds a whole scenario around one time window of a recording: the scene
//! centred on the world origin, the vehicle parked at its edge or driving through or past it
//! ([`VehiclePlan`]). It is what `lidartrack compare --trajectories` runs on every window, and
//! what `lidartrack simulate --trajectories` writes; it assumes nothing about the recording but
//! its format.

use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::body::Body;
use super::builds::Population;
use super::interpolate::RecordedPath;
use super::paths::PathSpec;
use super::{GpsModel, Ground, Scenario, SimSensor};
use crate::dataset::trajectories::Trajectories;
use crate::error::{Error, Result};

/// A `[[recorded]]` entry: people taken from a trajectory CSV.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordedSpec {
    /// The CSV (`t,id,x,y`: seconds, integer id, metres). A relative path is taken from the
    /// scenario file's folder (or the working directory for a scenario given as text).
    pub file: PathBuf,
    /// Recording time shown at simulation time 0, seconds. Everyone with a sample between this
    /// and `start_s + duration_s` takes part.
    #[serde(default)]
    pub start_s: f64,
    /// Only these recording ids (default: everyone in the window).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ids: Vec<i64>,
    /// Rotation of the recording's ground plane into the world, counter-clockwise, radians
    /// (applied first).
    #[serde(default)]
    pub rotation_rad: f64,
    /// Then this translation, world frame, metres.
    #[serde(default)]
    pub offset_m: [f64; 2],
    /// Seed of the body builds: a person's build depends only on this seed and their recording
    /// id, so the same person has the same body in every window.
    #[serde(default = "default_build_seed")]
    pub build_seed: u64,
    /// Whose sizes the builds are drawn from.
    #[serde(default)]
    pub population: Population,
}

fn default_build_seed() -> u64 {
    1
}

/// One recorded person, ready for the scene.
#[derive(Debug, Clone)]
pub(super) struct RecordedPerson {
    pub recording_id: i64,
    pub body: Body,
    pub motion: RecordedPath,
}

impl RecordedSpec {
    /// Maps a recording position into the world frame, metres.
    pub fn place(&self, x: f64, y: f64) -> [f64; 2] {
        let (s, c) = self.rotation_rad.sin_cos();
        [
            self.offset_m[0] + c * x - s * y,
            self.offset_m[1] + s * x + c * y,
        ]
    }

    /// The people of this entry for a run of `duration_s` seconds; `what` names the entry in
    /// errors.
    pub(super) fn people(&self, duration_s: f64, what: &str) -> Result<Vec<RecordedPerson>> {
        if !(self.start_s.is_finite() && self.rotation_rad.is_finite())
            || self.offset_m.iter().any(|v| !v.is_finite())
        {
            return Err(Error::invalid(
                what,
                "start_s, rotation_rad and offset_m must be finite",
            ));
        }
        let traj = Trajectories::read(&self.file)?;
        let end = self.start_s + duration_s;
        let ids = if self.ids.is_empty() {
            traj.ids_present(self.start_s, end)
        } else {
            if let Some(missing) = self.ids.iter().find(|id| !traj.people.contains_key(id)) {
                return Err(Error::invalid(
                    what,
                    format!("id {missing} is not in {}", self.file.display()),
                ));
            }
            self.ids.clone()
        };
        let mut out = Vec::with_capacity(ids.len());
        for id in ids {
            let samples: Vec<(f64, f64, f64)> = traj.people[&id]
                .iter()
                .map(|s| {
                    let [x, y] = self.place(s.x_m, s.y_m);
                    (s.t_s - self.start_s, x, y)
                })
                .collect();
            let motion = RecordedPath::new(&samples, &format!("{what}, id {id}"))?;
            let mut rng = ChaCha8Rng::seed_from_u64(self.build_seed);
            rng.set_stream(id as u64);
            let b = self.population.draw(&mut rng);
            out.push(RecordedPerson {
                recording_id: id,
                body: Body::new(b.height_m, b.width_m, b.depth_m),
                motion,
            });
        }
        Ok(out)
    }
}

/// Where the vehicle is while a recorded scene plays.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum VehiclePlan {
    /// Parked 1 m outside the middle of the scene's longer side, facing the scene's centre.
    Parked,
    /// Driving laps of a rectangle through the scene (half the scene's extent, at least 3 m ×
    /// 3 m), counter-clockwise, at this speed, m/s.
    Through {
        /// Speed, metres per second.
        speed_mps: f64,
    },
    /// Driving once along the scene's longer side, 2 m outside it, at this speed, m/s; beside
    /// the scene's middle at the middle of the window.
    Past {
        /// Speed, metres per second.
        speed_mps: f64,
    },
}

impl VehiclePlan {
    /// Parses `parked`, `through[:SPEED]`, `past[:SPEED]` (speed in m/s, default 1.5: the paper's
    /// UGV at walking pace).
    pub fn parse(s: &str) -> Result<Self> {
        let (kind, speed) = match s.split_once(':') {
            Some((k, v)) => (
                k,
                v.parse::<f64>()
                    .ok()
                    .filter(|v| *v > 0.0 && v.is_finite())
                    .ok_or_else(|| {
                        Error::invalid("vehicle", format!("speed '{v}' is not a positive number"))
                    })?,
            ),
            None => (s, 1.5),
        };
        match kind {
            "parked" => Ok(VehiclePlan::Parked),
            "through" => Ok(VehiclePlan::Through { speed_mps: speed }),
            "past" => Ok(VehiclePlan::Past { speed_mps: speed }),
            other => Err(Error::invalid(
                "vehicle",
                format!("'{other}' is not parked, through[:SPEED] or past[:SPEED]"),
            )),
        }
    }

    /// The plan as [`VehiclePlan::parse`] reads it.
    pub fn label(&self) -> String {
        match self {
            VehiclePlan::Parked => "parked".into(),
            VehiclePlan::Through { speed_mps } => format!("through:{speed_mps}"),
            VehiclePlan::Past { speed_mps } => format!("past:{speed_mps}"),
        }
    }

    /// The ego path around a scene whose people lie in `[-hx, hx] × [-hy, hy]` (world frame,
    /// metres, centred on the origin) for a run of `duration_s` seconds.
    pub fn ego(&self, hx: f64, hy: f64, duration_s: f64) -> PathSpec {
        let wide = hx >= hy;
        let still = |p: [f64; 2], yaw: f64| PathSpec {
            path: vec![p],
            speed_mps: 1.4,
            start_s: 0.0,
            waits_s: Vec::new(),
            speeds_mps: Vec::new(),
            initial_yaw_rad: yaw,
        };
        let half_pi = std::f64::consts::FRAC_PI_2;
        match *self {
            VehiclePlan::Parked if wide => still([0.0, -hy - 1.0], half_pi),
            VehiclePlan::Parked => still([-hx - 1.0, 0.0], 0.0),
            VehiclePlan::Through { speed_mps } => {
                let (a, b) = ((hx / 2.0).max(1.5), (hy / 2.0).max(1.5));
                let corners = [[-a, -b], [a, -b], [a, b], [-a, b]];
                let laps = (speed_mps * duration_s / (4.0 * (a + b))).ceil() as usize + 1;
                let mut path: Vec<[f64; 2]> = (0..4 * laps).map(|k| corners[k % 4]).collect();
                path.push(corners[0]);
                PathSpec {
                    path,
                    speed_mps,
                    start_s: 0.0,
                    waits_s: Vec::new(),
                    speeds_mps: Vec::new(),
                    initial_yaw_rad: 0.0,
                }
            }
            VehiclePlan::Past { speed_mps } => {
                let half = (speed_mps * duration_s / 2.0).max(if wide { hx } else { hy } + 15.0);
                let path = if wide {
                    vec![[-half, -hy - 2.0], [half, -hy - 2.0]]
                } else {
                    vec![[-hx - 2.0, -half], [-hx - 2.0, half]]
                };
                // Start early enough to be beside the middle at half time.
                let lead = (half - speed_mps * duration_s / 2.0) / speed_mps;
                PathSpec {
                    path,
                    speed_mps,
                    start_s: -lead,
                    waits_s: Vec::new(),
                    speeds_mps: Vec::new(),
                    initial_yaw_rad: if wide { 0.0 } else { half_pi },
                }
            }
        }
    }
}

/// How to make a scenario of one window of a recording ([`window_scenario`]).
#[derive(Debug, Clone, PartialEq)]
pub struct WindowOptions {
    /// Length of the window, seconds.
    pub duration_s: f64,
    /// The vehicle.
    pub vehicle: VehiclePlan,
    /// Rotation of the recording into the world, radians (the scene is then centred).
    pub rotation_rad: f64,
    /// Seed of the body builds.
    pub build_seed: u64,
    /// Whose sizes.
    pub population: Population,
}

impl Default for WindowOptions {
    fn default() -> Self {
        Self {
            duration_s: 30.0,
            vehicle: VehiclePlan::Through { speed_mps: 1.5 },
            rotation_rad: 0.0,
            build_seed: 1,
            population: Population::Ansur2,
        }
    }
}

/// A scenario of the window `[start_s, start_s + duration_s]` of `traj` (read from `file`): the
/// people in it, placed so that their samples in the window are centred on the world origin, a
/// flat ground, the default HDL-32E and GPS/INS, and the vehicle of `opts`. `None` when nobody
/// has a sample in the window.
pub fn window_scenario(
    traj: &Trajectories,
    file: &Path,
    name: &str,
    start_s: f64,
    opts: &WindowOptions,
) -> Result<Option<Scenario>> {
    if !(opts.duration_s > 0.0 && opts.duration_s.is_finite()) {
        return Err(Error::invalid(
            "window",
            format!("duration must be positive, got {} s", opts.duration_s),
        ));
    }
    let end = start_s + opts.duration_s;
    let ids = traj.ids_present(start_s, end);
    let mut spec = RecordedSpec {
        file: file.to_path_buf(),
        start_s,
        ids: Vec::new(),
        rotation_rad: opts.rotation_rad,
        offset_m: [0.0, 0.0],
        build_seed: opts.build_seed,
        population: opts.population,
    };
    // Bounds of the rotated samples in the window, then the offset that centres them.
    let mut b = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for id in &ids {
        for s in traj.people[id]
            .iter()
            .filter(|s| s.t_s >= start_s && s.t_s <= end)
        {
            let [x, y] = spec.place(s.x_m, s.y_m);
            b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
        }
    }
    if !b.0.is_finite() {
        return Ok(None);
    }
    spec.offset_m = [-(b.0 + b.1) / 2.0, -(b.2 + b.3) / 2.0];
    let (hx, hy) = ((b.1 - b.0) / 2.0, (b.3 - b.2) / 2.0);
    Ok(Some(Scenario {
        name: name.to_string(),
        description: format!(
            "{} people of {} between {start_s} s and {end} s of the recording, centred on the \
             origin (scene {:.1} m × {:.1} m); vehicle {}",
            ids.len(),
            file.display(),
            2.0 * hx,
            2.0 * hy,
            opts.vehicle.label()
        ),
        duration_s: opts.duration_s,
        sensor: SimSensor::default(),
        gps: GpsModel::default(),
        ground: Ground::default(),
        ego: opts.vehicle.ego(hx, hy, opts.duration_s),
        people: Vec::new(),
        recorded: vec![spec],
        walls: Vec::new(),
        cars: Vec::new(),
        poles: Vec::new(),
        trees: Vec::new(),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vehicle_plans_parse_and_stay_near_the_scene() {
        assert_eq!(VehiclePlan::parse("parked").unwrap(), VehiclePlan::Parked);
        assert_eq!(
            VehiclePlan::parse("through:4").unwrap(),
            VehiclePlan::Through { speed_mps: 4.0 }
        );
        assert!(VehiclePlan::parse("past:-1").is_err());
        assert!(VehiclePlan::parse("fly").is_err());
        let ego = VehiclePlan::Through { speed_mps: 4.0 }.ego(10.0, 8.0, 30.0);
        // 4 m/s × 30 s = 120 m; a lap of the 10 × 8 m rectangle is 36 m: at least 4 laps.
        let p = super::super::Path::new(&ego, "ego").unwrap();
        assert!(p.end_time_s() >= 30.0, "{}", p.end_time_s());
        let past = VehiclePlan::Past { speed_mps: 1.5 }.ego(10.0, 8.0, 30.0);
        let p = super::super::Path::new(&past, "ego").unwrap();
        let mid = p.at(15.0);
        assert!(
            mid.x_m.abs() < 1e-9 && (mid.y_m + 10.0).abs() < 1e-9,
            "{mid:?}"
        );
    }
}
