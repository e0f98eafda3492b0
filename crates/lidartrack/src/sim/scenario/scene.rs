//! The scene: a validated scenario, its objects with ids and classes, placed at any instant.
//!
//! In: a [`Scenario`]. Out: a [`Scene`] that has checked every parameter (with the name of the
//! offending field in the error), prepared the paths and assigned the object ids; for a time `t`
//! it gives the ego pose and each object's solids and ground-truth centre ([`PlacedObject`]).
//! The class of each object ([`ObjectClass`]) and the return intensities live here because they
//! are properties of the scene's objects, not of how rays are cast at them.

use serde::{Deserialize, Serialize};

use super::body::Body;
use super::motion::Motion;
use super::{BoxSpec, Path, PoleSpec, Scenario, TreeSpec};
use crate::error::{Error, Result};
use crate::sim::geometry::Primitive;
use crate::sim::hdl32e;
use crate::types::Pose;

/// First id given to static objects.
pub const FIRST_STATIC_ID: u32 = 1001;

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

/// One object of the scene.
#[derive(Debug, Clone)]
pub struct SceneObject {
    /// Id as in the ground truth.
    pub id: u32,
    /// Class.
    pub class: ObjectClass,
    /// For a person from a `[[recorded]]` entry: the entry's index and the person's id in the
    /// recording.
    pub recorded: Option<(usize, i64)>,
    kind: ObjectKind,
}

#[derive(Debug, Clone)]
enum ObjectKind {
    Person { body: Body, motion: Motion },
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
    /// Whether the object is in the scene at that instant (a recorded person exists only from
    /// their first to their last sample; then `primitives` is empty and no ground truth is
    /// written for them).
    pub present: bool,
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

/// Tallest person a scenario may hold, metres (the tallest adult measured was 2.72 m): a person
/// 10³⁰ m tall was simulated, and no detector is built for one.
pub const MAX_PERSON_HEIGHT_M: f64 = 3.0;

/// Widest shoulder width or chest depth of a person, metres.
pub const MAX_PERSON_WIDTH_M: f64 = 1.5;

/// `v` in (0, `max`].
fn at_most(what: &str, field: &str, v: f64, max: f64) -> Result<()> {
    positive(what, field, v)?;
    if v > max {
        return Err(Error::invalid(
            what,
            format!(
                "{field} = {} m is more than a person's {max} m",
                if v >= 1e6 {
                    format!("{v:e}")
                } else {
                    format!("{v}")
                }
            ),
        ));
    }
    Ok(())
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
        // A run of 0 s has no frame (`simulate --frames 3` made three of a scene of no length).
        if !(scenario.duration_s > 0.0 && scenario.duration_s.is_finite()) {
            return Err(Error::invalid(
                "duration_s",
                format!("must be positive, got {} s", scenario.duration_s),
            ));
        }
        let ego = Path::new(&scenario.ego, "ego")?;
        let mut objects = Vec::new();
        for (i, p) in scenario.people.iter().enumerate() {
            let what = format!("person {}", i + 1);
            at_most(&what, "height_m", p.height_m, MAX_PERSON_HEIGHT_M)?;
            at_most(&what, "width_m", p.width_m, MAX_PERSON_WIDTH_M)?;
            at_most(&what, "depth_m", p.depth_m, MAX_PERSON_WIDTH_M)?;
            objects.push(SceneObject {
                id: i as u32 + 1,
                class: ObjectClass::Person,
                recorded: None,
                kind: ObjectKind::Person {
                    body: Body::new(p.height_m, p.width_m, p.depth_m),
                    motion: Motion::of_person(p, &what)?,
                },
            });
        }
        for (e, spec) in scenario.recorded.iter().enumerate() {
            let what = format!("recorded {} ({})", e + 1, spec.file.display());
            for person in spec.people(scenario.duration_s, &what)? {
                let id = objects.len() as u32 + 1;
                if id >= FIRST_STATIC_ID {
                    return Err(Error::invalid(
                        what,
                        format!(
                            "more than {} people: choose ids or a shorter window",
                            FIRST_STATIC_ID - 1
                        ),
                    ));
                }
                objects.push(SceneObject {
                    id,
                    class: ObjectClass::Person,
                    recorded: Some((e, person.recording_id)),
                    kind: ObjectKind::Person {
                        body: person.body,
                        motion: Motion::Recorded(person.motion),
                    },
                });
            }
        }
        let mut id = FIRST_STATIC_ID;
        let mut next = |class, kind| {
            let o = SceneObject {
                id,
                class,
                recorded: None,
                kind,
            };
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
        out.present = true;
        match &self.objects[index].kind {
            ObjectKind::Person { body, motion } => {
                let s = motion.at(t);
                if !motion.present(t) {
                    // Not (yet, or any more) in the scene: no solids; the centre is kept where
                    // the walk begins or ends, but nothing reads it.
                    out.present = false;
                    out.centre = [s.x_m, s.y_m, ground.height(s.x_m, s.y_m)];
                    out.yaw_rad = s.yaw_rad;
                    return;
                }
                let z0 = ground.height(s.x_m, s.y_m);
                body.primitives(&s, z0, &mut out.primitives);
                out.centre = [s.x_m, s.y_m, z0 + body.height_m() / 2.0];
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
            ObjectKind::Person { body, .. } => Some(body.bounds()),
            _ => None,
        }
    }

    /// The frame count of the scenario at its rotation rate.
    pub fn num_frames(&self) -> usize {
        (self.scenario.duration_s * self.scenario.sensor.rotation_hz).floor() as usize
    }
}
