//! Scenario description (TOML, serde) and the scene it produces at any instant.
//!
//! In: a scenario file or the name of a built-in one. Out: a validated [`Scenario`], and for a
//! time `t` the ego pose and every object's solids ([`Scene::objects_at`]). Object ids are
//! assigned in file order: people `1, 2, …`; static objects from `1001` on, walls first, then
//! cars, poles, trees. The file format is documented in `docs/simulator.md`.

use serde::{Deserialize, Serialize};

use super::geometry::Primitive;
use super::hdl32e;
use crate::error::{Error, Result};
use crate::types::Pose;

/// First id given to static objects.
pub const FIRST_STATIC_ID: u32 = 1001;

/// Names of the built-in scenarios.
pub const BUILTIN_NAMES: [&str; 4] = ["paper-crossing", "side-by-side", "behind-pole", "crowd"];

/// A whole simulated experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name.
    pub name: String,
    /// What happens, in words.
    #[serde(default)]
    pub description: String,
    /// Length of the run, seconds; the number of frames is `duration_s × rotation_hz`.
    pub duration_s: f64,
    /// LiDAR parameters.
    #[serde(default)]
    pub sensor: SimSensor,
    /// GPS/INS model.
    #[serde(default)]
    pub gps: GpsModel,
    /// The terrain.
    #[serde(default)]
    pub ground: Ground,
    /// The vehicle carrying the sensor.
    pub ego: PathSpec,
    /// People, ids 1, 2, … in this order.
    #[serde(default, rename = "person")]
    pub people: Vec<PersonSpec>,
    /// Walls (boxes).
    #[serde(default, rename = "wall")]
    pub walls: Vec<BoxSpec>,
    /// Parked cars (boxes).
    #[serde(default, rename = "car")]
    pub cars: Vec<BoxSpec>,
    /// Poles (cylinders).
    #[serde(default, rename = "pole")]
    pub poles: Vec<PoleSpec>,
    /// Trees: trunk cylinder plus ellipsoid crown.
    #[serde(default, rename = "tree")]
    pub trees: Vec<TreeSpec>,
}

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

/// Terrain height `z = z_m + slope_x·x + slope_y·y + amplitude_m·sin(2πx/λ)·sin(2πy/λ)`, world
/// frame, metres. Flat: all zero; sloped: slopes only; heightfield: an amplitude.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Ground {
    /// Height at the origin, metres.
    pub z_m: f64,
    /// Rise per metre along world x (unitless).
    pub slope_x: f64,
    /// Rise per metre along world y (unitless).
    pub slope_y: f64,
    /// Amplitude of the undulation, metres.
    pub amplitude_m: f64,
    /// Wavelength λ of the undulation, metres.
    pub wavelength_m: f64,
}

impl Default for Ground {
    fn default() -> Self {
        Self {
            z_m: 0.0,
            slope_x: 0.0,
            slope_y: 0.0,
            amplitude_m: 0.0,
            wavelength_m: 20.0,
        }
    }
}

impl Ground {
    /// Terrain height at world `(x, y)`, metres.
    #[inline]
    pub fn height(&self, x: f64, y: f64) -> f64 {
        let mut z = self.z_m + self.slope_x * x + self.slope_y * y;
        if self.amplitude_m != 0.0 {
            let k = std::f64::consts::TAU / self.wavelength_m;
            z += self.amplitude_m * (k * x).sin() * (k * y).sin();
        }
        z
    }

    /// Largest slope of the terrain in any direction (unitless), a bound used by ray marching.
    pub fn max_slope(&self) -> f64 {
        let k = std::f64::consts::TAU / self.wavelength_m;
        self.slope_x.hypot(self.slope_y) + self.amplitude_m.abs() * k * std::f64::consts::SQRT_2
    }

    /// Distance along a ray to the terrain, below `t_max`. Analytic for a plane. For an
    /// undulating terrain the ray is clipped to the slab `plane ± amplitude` that holds the
    /// surface, marched through it in steps of [`HEIGHTFIELD_STEP_M`] until it is below the
    /// terrain, and the crossing is refined by regula falsi. (A crest
    /// thinner than one step along a grazing ray can be missed.)
    #[inline]
    pub fn intersect(&self, o: [f64; 3], d: [f64; 3], t_max: f64) -> Option<f64> {
        let plane = self.z_m + self.slope_x * o[0] + self.slope_y * o[1];
        // Height of the ray above the mean plane: g0 + t·gd.
        let g0 = o[2] - plane;
        let gd = d[2] - self.slope_x * d[0] - self.slope_y * d[1];
        if self.amplitude_m == 0.0 {
            if gd >= -1e-12 {
                return None;
            }
            let t = -g0 / gd;
            return (t > 0.0 && t < t_max).then_some(t);
        }
        let a = self.amplitude_m.abs();
        if gd >= -1e-12 && g0 > a {
            return None;
        }
        let k = std::f64::consts::TAU / self.wavelength_m;
        let f = |t: f64| {
            let (x, y) = (o[0] + t * d[0], o[1] + t * d[1]);
            g0 + t * gd - self.amplitude_m * (k * x).sin() * (k * y).sin()
        };
        let t_enter = if g0 > a { (a - g0) / gd } else { 0.0 };
        let t_exit = if gd < -1e-12 {
            ((-a - g0) / gd).min(t_max)
        } else {
            t_max
        };
        if t_enter >= t_max || f(t_enter) <= 0.0 && t_enter == 0.0 {
            return None;
        }
        // March with the sines advanced by the angle-addition rule: no trigonometry per step.
        let step = HEIGHTFIELD_STEP_M;
        let (mut sx, mut cx) = (k * (o[0] + t_enter * d[0])).sin_cos();
        let (mut sy, mut cy) = (k * (o[1] + t_enter * d[1])).sin_cos();
        let (dsx, dcx) = (k * step * d[0]).sin_cos();
        let (dsy, dcy) = (k * step * d[1]).sin_cos();
        let (mut lo, mut f_lo) = (t_enter, g0 + t_enter * gd - self.amplitude_m * sx * sy);
        let (hi, f_hi) = loop {
            let t = lo + step;
            if t >= t_exit {
                let fe = f(t_exit);
                if fe > 0.0 {
                    return None;
                }
                break (t_exit, fe);
            }
            (sx, cx) = (sx * dcx + cx * dsx, cx * dcx - sx * dsx);
            (sy, cy) = (sy * dcy + cy * dsy, cy * dcy - sy * dsy);
            let ft = g0 + t * gd - self.amplitude_m * sx * sy;
            if ft <= 0.0 {
                break (t, ft);
            }
            (lo, f_lo) = (t, ft);
        };
        // Two regula-falsi steps: over one step the terrain is nearly straight (its curvature
        // is amplitude·k², under 0.01 /m for the built-ins), so this is sub-millimetre.
        let mut bracket = (lo, f_lo, hi, f_hi);
        let mut t = hi;
        for _ in 0..2 {
            let (l, fl, h, fh) = bracket;
            t = l + (h - l) * fl / (fl - fh);
            let ft = f(t);
            bracket = if ft > 0.0 {
                (t, ft, h, fh)
            } else {
                (l, fl, t, ft)
            };
        }
        (t > 0.0 && t < t_max).then_some(t)
    }
}

/// Step along the ray when marching through an undulating terrain, metres.
pub const HEIGHTFIELD_STEP_M: f64 = 0.25;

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
    /// `speed_mps`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub speeds_mps: Vec<f64>,
    /// Heading while standing still before the path starts (used when the path has one
    /// waypoint), radians.
    #[serde(default)]
    pub initial_yaw_rad: f64,
}

fn default_speed() -> f64 {
    1.4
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
    /// Speed of each segment, metres per second; missing entries use `speed_mps`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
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

/// Class of a simulated object, as written in `ground_truth.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectClass {
    /// A walking person.
    Person,
    /// A wall.
    Wall,
    /// A parked car.
    Car,
    /// A pole.
    Pole,
    /// A tree.
    Tree,
}

impl ObjectClass {
    /// Name used in files.
    pub fn as_str(self) -> &'static str {
        match self {
            ObjectClass::Person => "person",
            ObjectClass::Wall => "wall",
            ObjectClass::Car => "car",
            ObjectClass::Pole => "pole",
            ObjectClass::Tree => "tree",
        }
    }

    /// Parses [`ObjectClass::as_str`].
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "person" => ObjectClass::Person,
            "wall" => ObjectClass::Wall,
            "car" => ObjectClass::Car,
            "pole" => ObjectClass::Pole,
            "tree" => ObjectClass::Tree,
            _ => return None,
        })
    }

    /// Return intensity the simulator gives this class (0–255; no angle or range falloff).
    pub fn intensity(self) -> f32 {
        match self {
            ObjectClass::Person => 60.0,
            ObjectClass::Wall => 120.0,
            ObjectClass::Car => 150.0,
            ObjectClass::Pole => 90.0,
            ObjectClass::Tree => 45.0,
        }
    }
}

/// Intensity of ground returns.
pub const GROUND_INTENSITY: f32 = 25.0;

/// Where a path puts its walker at time `t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathState {
    /// World x, metres.
    pub x_m: f64,
    /// World y, metres.
    pub y_m: f64,
    /// Heading, radians.
    pub yaw_rad: f64,
    /// Distance travelled so far, metres (drives the leg swing).
    pub travelled_m: f64,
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

/// One object of the scene.
#[derive(Debug, Clone)]
pub struct SceneObject {
    /// Id as in the ground truth.
    pub id: u32,
    /// Class.
    pub class: ObjectClass,
    kind: ObjectKind,
}

#[derive(Debug, Clone)]
enum ObjectKind {
    Person(PersonSpec, Path),
    Wall(BoxSpec),
    Car(BoxSpec),
    Pole(PoleSpec),
    Tree(TreeSpec),
}

/// An object placed at one instant: its solids and ground-truth centre.
#[derive(Debug, Clone, Default)]
pub struct PlacedObject {
    /// Solids, world frame.
    pub primitives: Vec<Primitive>,
    /// Centre, world frame, metres: for a person the point at half its height above the ground
    /// under it, for the others the centre of the bounding box.
    pub centre: [f64; 3],
    /// Heading of the object, radians (walking direction for people).
    pub yaw_rad: f64,
}

/// A validated scenario ready to evaluate at any time.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The scenario as given.
    pub scenario: Scenario,
    /// Ego path.
    pub ego: Path,
    /// Objects with their ids.
    pub objects: Vec<SceneObject>,
}

fn positive(what: &str, field: &str, v: f64) -> Result<()> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(
            what,
            format!("{field} must be positive, got {v}"),
        ))
    }
}

impl Scene {
    /// Validates `scenario` and prepares its paths.
    pub fn new(scenario: &Scenario) -> Result<Self> {
        let s = &scenario.sensor;
        let (lo, hi) = hdl32e::ROTATION_HZ_RANGE;
        if !(s.rotation_hz >= lo && s.rotation_hz <= hi) {
            return Err(Error::invalid(
                "sensor.rotation_hz",
                format!("{} Hz is outside the HDL-32E's {lo}–{hi} Hz", s.rotation_hz),
            ));
        }
        positive("sensor", "height_m", s.height_m)?;
        positive("sensor", "max_range_m", s.max_range_m)?;
        if s.range_noise_sigma_m.is_nan() || s.range_noise_sigma_m < 0.0 {
            return Err(Error::invalid("sensor.range_noise_sigma_m", "must be ≥ 0"));
        }
        if !(0.0..1.0).contains(&s.dropout_probability) {
            return Err(Error::invalid(
                "sensor.dropout_probability",
                "must be in [0, 1)",
            ));
        }
        let g = &scenario.gps;
        if !(g.rate_hz >= 0.0 && g.position_sigma_m >= 0.0 && g.heading_sigma_rad >= 0.0) {
            return Err(Error::invalid("gps", "rate and sigmas must be ≥ 0"));
        }
        positive("ground", "wavelength_m", scenario.ground.wavelength_m)?;
        if scenario.ground.max_slope() > 0.5 {
            return Err(Error::invalid(
                "ground",
                "terrain steeper than 0.5 (27°) is not supported",
            ));
        }
        if !(scenario.duration_s >= 0.0 && scenario.duration_s.is_finite()) {
            return Err(Error::invalid("duration_s", "must be ≥ 0"));
        }
        let ego = Path::new(&scenario.ego, "ego")?;
        let mut objects = Vec::new();
        for (i, p) in scenario.people.iter().enumerate() {
            let what = format!("person {}", i + 1);
            positive(&what, "height_m", p.height_m)?;
            positive(&what, "width_m", p.width_m)?;
            positive(&what, "depth_m", p.depth_m)?;
            objects.push(SceneObject {
                id: i as u32 + 1,
                class: ObjectClass::Person,
                kind: ObjectKind::Person(p.clone(), Path::new(&p.walk(), &what)?),
            });
        }
        let mut id = FIRST_STATIC_ID;
        let mut next = |class, kind| {
            let o = SceneObject { id, class, kind };
            id += 1;
            o
        };
        for w in &scenario.walls {
            positive("wall", "size", w.length_m.min(w.width_m).min(w.height_m))?;
            objects.push(next(ObjectClass::Wall, ObjectKind::Wall(w.clone())));
        }
        for c in &scenario.cars {
            positive("car", "size", c.length_m.min(c.width_m).min(c.height_m))?;
            objects.push(next(ObjectClass::Car, ObjectKind::Car(c.clone())));
        }
        for p in &scenario.poles {
            positive("pole", "size", p.radius_m.min(p.height_m))?;
            objects.push(next(ObjectClass::Pole, ObjectKind::Pole(p.clone())));
        }
        for t in &scenario.trees {
            positive(
                "tree",
                "size",
                t.trunk_radius_m
                    .min(t.trunk_height_m)
                    .min(t.crown_radius_m)
                    .min(t.crown_half_height_m),
            )?;
            objects.push(next(ObjectClass::Tree, ObjectKind::Tree(t.clone())));
        }
        Ok(Self {
            scenario: scenario.clone(),
            ego,
            objects,
        })
    }

    /// True vehicle pose at time `t` (z is the ground height under the vehicle).
    pub fn ego_pose(&self, t: f64) -> Pose {
        let s = self.ego.at(t);
        Pose {
            time_s: t,
            x_m: s.x_m,
            y_m: s.y_m,
            z_m: self.scenario.ground.height(s.x_m, s.y_m),
            yaw_rad: s.yaw_rad,
        }
    }

    /// Places object `index` at time `t`, writing into `out` (its buffers are reused).
    pub fn place(&self, index: usize, t: f64, out: &mut PlacedObject) {
        let ground = &self.scenario.ground;
        out.primitives.clear();
        match &self.objects[index].kind {
            ObjectKind::Person(spec, path) => {
                let s = path.at(t);
                let z0 = ground.height(s.x_m, s.y_m);
                person_primitives(spec, &s, z0, &mut out.primitives);
                out.centre = [s.x_m, s.y_m, z0 + spec.height_m / 2.0];
                out.yaw_rad = s.yaw_rad;
            }
            ObjectKind::Wall(b) | ObjectKind::Car(b) => {
                let z0 = ground.height(b.x_m, b.y_m);
                // Sunk 0.3 m into the ground so a slope leaves no gap under the box.
                let sink = 0.3;
                out.primitives.push(Primitive::Box {
                    centre: [b.x_m, b.y_m, z0 + (b.height_m - sink) / 2.0],
                    half: [b.length_m / 2.0, b.width_m / 2.0, (b.height_m + sink) / 2.0],
                    yaw: b.yaw_rad,
                });
                out.centre = [b.x_m, b.y_m, z0 + b.height_m / 2.0];
                out.yaw_rad = b.yaw_rad;
            }
            ObjectKind::Pole(p) => {
                let z0 = ground.height(p.x_m, p.y_m);
                out.primitives.push(Primitive::Cylinder {
                    centre: [p.x_m, p.y_m],
                    z_range: [z0 - 0.3, z0 + p.height_m],
                    radius: p.radius_m,
                });
                out.centre = [p.x_m, p.y_m, z0 + p.height_m / 2.0];
                out.yaw_rad = 0.0;
            }
            ObjectKind::Tree(tr) => {
                let z0 = ground.height(tr.x_m, tr.y_m);
                out.primitives.push(Primitive::Cylinder {
                    centre: [tr.x_m, tr.y_m],
                    z_range: [z0 - 0.3, z0 + tr.trunk_height_m],
                    radius: tr.trunk_radius_m,
                });
                out.primitives.push(Primitive::Ellipsoid {
                    centre: [tr.x_m, tr.y_m, z0 + tr.trunk_height_m],
                    radii: [tr.crown_radius_m, tr.crown_radius_m, tr.crown_half_height_m],
                    yaw: 0.0,
                });
                let top = tr.trunk_height_m + tr.crown_half_height_m;
                out.centre = [tr.x_m, tr.y_m, z0 + top / 2.0];
                out.yaw_rad = 0.0;
            }
        }
    }

    /// Bounds of a person's body in its own frame (x along the walking direction, y to its
    /// left, z up from the ground under its centre), metres: `(half_along, half_across,
    /// height)`. Every return from the person lies inside them. `None` if `index` is not a
    /// person.
    pub fn person_bounds(&self, index: usize) -> Option<(f64, f64, f64)> {
        match &self.objects[index].kind {
            ObjectKind::Person(p, _) => {
                let b = body(p);
                let along = (b.swing + b.leg_r).max(p.depth_m / 2.0).max(b.head[0]);
                let across = (b.leg_dy + b.leg_r).max(p.width_m / 2.0).max(b.head[1]);
                Some((along, across, p.height_m))
            }
            _ => None,
        }
    }

    /// The frame count of the scenario at its rotation rate.
    pub fn num_frames(&self) -> usize {
        (self.scenario.duration_s * self.scenario.sensor.rotation_hz).floor() as usize
    }
}

/// Body proportions derived from height, width and depth.
struct Body {
    leg_r: f64,
    leg_dy: f64,
    hip_z: f64,
    swing: f64,
    torso_z: [f64; 2],
    neck_r: f64,
    head: [f64; 3],
}

fn body(p: &PersonSpec) -> Body {
    let h = p.height_m;
    let head_scale = h / 1.75;
    let head = [0.10 * head_scale, 0.08 * head_scale, 0.12 * head_scale];
    Body {
        leg_r: 0.3 * p.depth_m,
        leg_dy: 0.22 * p.width_m,
        hip_z: 0.50 * h,
        swing: 0.08 * h,
        torso_z: [0.42 * h, 0.82 * h],
        neck_r: 0.05 * head_scale,
        head,
    }
}

fn person_primitives(p: &PersonSpec, s: &PathState, z0: f64, out: &mut Vec<Primitive>) {
    let b = body(p);
    let (sy, cy) = s.yaw_rad.sin_cos();
    let at = |along: f64, across: f64| {
        [
            s.x_m + cy * along - sy * across,
            s.y_m + sy * along + cy * across,
        ]
    };
    // A stride of two steps is about 0.8 × height; the legs swing opposite each other.
    let phase = std::f64::consts::TAU * s.travelled_m / (0.8 * p.height_m);
    let swing = b.swing * phase.sin();
    for (side, fore) in [(1.0, swing), (-1.0, -swing)] {
        out.push(Primitive::Cylinder {
            centre: at(fore, side * b.leg_dy),
            z_range: [z0, z0 + b.hip_z],
            radius: b.leg_r,
        });
    }
    let [t0, t1] = b.torso_z;
    out.push(Primitive::Ellipsoid {
        centre: [s.x_m, s.y_m, z0 + (t0 + t1) / 2.0],
        radii: [p.depth_m / 2.0, p.width_m / 2.0, (t1 - t0) / 2.0],
        yaw: s.yaw_rad,
    });
    let head_z = p.height_m - b.head[2];
    out.push(Primitive::Cylinder {
        centre: [s.x_m, s.y_m],
        z_range: [z0 + t1 - 0.05 * p.height_m, z0 + head_z],
        radius: b.neck_r,
    });
    out.push(Primitive::Ellipsoid {
        centre: [s.x_m, s.y_m, z0 + head_z],
        radii: b.head,
        yaw: s.yaw_rad,
    });
}

impl Scenario {
    /// Parses scenario TOML; `name` (a file name) is used in errors.
    pub fn from_toml_str(text: &str, name: &str) -> Result<Self> {
        let s: Scenario = toml::from_str(text).map_err(|e| Error::format(name, e.to_string()))?;
        Scene::new(&s).map_err(|e| Error::format(name, e.to_string()))?;
        Ok(s)
    }

    /// Reads a scenario file.
    pub fn from_file(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// A built-in scenario by name ([`BUILTIN_NAMES`]).
    pub fn builtin(name: &str) -> Result<Self> {
        let text = match name {
            "paper-crossing" => include_str!("scenarios/paper-crossing.toml"),
            "side-by-side" => include_str!("scenarios/side-by-side.toml"),
            "behind-pole" => include_str!("scenarios/behind-pole.toml"),
            "crowd" => include_str!("scenarios/crowd.toml"),
            other => {
                return Err(Error::invalid(
                    "scenario",
                    format!(
                        "no built-in scenario '{other}' (built-ins: {})",
                        BUILTIN_NAMES.join(", ")
                    ),
                ))
            }
        };
        Self::from_toml_str(text, &format!("built-in scenario {name}"))
    }

    /// A built-in name or else a file path.
    pub fn load(name_or_path: &str) -> Result<Self> {
        let path = std::path::Path::new(name_or_path);
        if BUILTIN_NAMES.contains(&name_or_path) {
            Self::builtin(name_or_path)
        } else if !path.exists() {
            Err(Error::invalid(
                "scenario",
                format!(
                    "'{name_or_path}' is neither a built-in scenario ({}) nor an existing file",
                    BUILTIN_NAMES.join(", ")
                ),
            ))
        } else {
            Self::from_file(path)
        }
    }

    /// The scenario as TOML (what `simulate` writes as `scenario.toml`).
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| Error::invalid("scenario", e.to_string()))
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

    #[test]
    fn builtins_parse_and_round_trip() {
        for name in BUILTIN_NAMES {
            let s = Scenario::builtin(name).unwrap();
            let back = Scenario::from_toml_str(&s.to_toml().unwrap(), "rt").unwrap();
            assert_eq!(back, s, "{name}");
            for p in &s.people {
                assert!((1.5..=1.95).contains(&p.height_m), "{name}: {}", p.height_m);
            }
        }
        assert_eq!(Scenario::builtin("crowd").unwrap().people.len(), 20);
    }

    #[test]
    fn bad_scenarios_are_refused_with_reason() {
        let base = Scenario::builtin("behind-pole").unwrap();
        let mut s = base.clone();
        s.sensor.rotation_hz = 30.0;
        assert!(Scene::new(&s)
            .unwrap_err()
            .to_string()
            .contains("rotation_hz"));
        let err = Scenario::from_toml_str(
            "name = 'x'\nduration_s = 1\n[ego]\npath = [[0,0]]\nbogus = 1\n",
            "f.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("f.toml") && err.contains("bogus"), "{err}");
        let err = Scenario::load("no-such-scene").unwrap_err().to_string();
        assert!(
            err.contains("paper-crossing") && err.contains("no-such-scene"),
            "{err}"
        );
    }

    #[test]
    fn sloped_and_undulating_ground_hits_lie_on_terrain() {
        for g in [
            Ground {
                slope_x: 0.05,
                slope_y: -0.03,
                ..Ground::default()
            },
            Ground {
                amplitude_m: 0.3,
                wavelength_m: 15.0,
                slope_x: 0.02,
                ..Ground::default()
            },
        ] {
            let o = [1.0, 2.0, g.height(1.0, 2.0) + 1.8];
            let mut hits = 0;
            for i in 0..200 {
                let az = i as f64 * 0.0314;
                let el = -0.02 - (i % 23) as f64 * 0.023;
                let d = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
                if let Some(t) = g.intersect(o, d, 100.0) {
                    hits += 1;
                    let p = [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
                    assert!((p[2] - g.height(p[0], p[1])).abs() < 1e-3, "{g:?}");
                    // Nothing of the ray before the hit is under the terrain.
                    for k in 1..50 {
                        let s = t * k as f64 / 50.0;
                        let z = o[2] + s * d[2];
                        assert!(z > g.height(o[0] + s * d[0], o[1] + s * d[1]) - 1e-3);
                    }
                }
            }
            assert!(hits > 150, "{hits}");
        }
    }
}
