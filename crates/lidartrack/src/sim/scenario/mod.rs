//! Scenarios: what a simulated experiment contains, and the file it is read from.
//!
//! In: scenario TOML (a file, or the name of a built-in one). Out: a [`Scenario`] that has been
//! checked by building its [`Scene`], and the scene itself, which gives for any time `t` the ego
//! pose and every object's solids ([`Scene::place`]). Object ids are assigned in file order:
//! people `1, 2, …` (the scripted `[[person]]` entries, then the people of each `[[recorded]]`
//! entry in increasing recording id); static objects from `1001` on, walls first, then cars,
//! poles, trees. The file format is documented in `docs/simulator.md`.
//!
//! One concept per file, so that each can change alone:
//! - `schema`: the sections of the file other than terrain and paths (sensor, GPS, people,
//!   static objects) as serde structs;
//! - `terrain`: the ground, its height and where a ray meets it;
//! - `paths`: scripted waypoint paths, and where they put their walker at time `t`;
//! - `motion`: how a person moves (along a scripted path or a recorded trajectory), kept apart
//!   from the body;
//! - `interpolate`: a recorded trajectory between its samples (monotone cubic, stops kept);
//! - `recorded`: people from a trajectory CSV (`[[recorded]]`), and scenarios made around a
//!   window of a recording;
//! - `body`: what a person's body is made of, given their build and where they are;
//! - `builds`: real adults' builds (ANSUR II statistics), drawn with a seed;
//! - `scene`: the validated scenario, its objects with ids and classes, placed at time `t`;
//! - `builtins`: the scenarios shipped with the program.
//!
//! Every public item is re-exported here: callers name `sim::scenario::X`, never a file.

mod body;
mod builds;
mod builtins;
mod interpolate;
mod motion;
mod paths;
mod recorded;
mod scene;
mod schema;
mod terrain;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
pub use builds::{Build, Population};
pub use builtins::BUILTIN_NAMES;
pub use interpolate::{RecordedPath, LINEAR_TOLERANCE_M, STOP_MIN_S, STOP_RADIUS_M};
pub use motion::PathState;
pub use paths::{Path, PathSpec};
pub use recorded::{window_scenario, RecordedSpec, VehiclePlan, WindowOptions};
pub use scene::{ObjectClass, PlacedObject, Scene, SceneObject, FIRST_STATIC_ID, GROUND_INTENSITY};
pub use schema::{BoxSpec, GpsModel, PersonSpec, PoleSpec, SimSensor, TreeSpec};
pub use terrain::{Ground, HEIGHTFIELD_STEP_M};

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
    /// People from recorded trajectories, ids after the scripted people's, per entry in
    /// increasing recording id.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub recorded: Vec<RecordedSpec>,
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

impl Scenario {
    /// Parses scenario TOML; `name` (a file name) is used in errors.
    pub fn from_toml_str(text: &str, name: &str) -> Result<Self> {
        let s: Scenario = toml::from_str(text).map_err(|e| Error::format(name, e.to_string()))?;
        Scene::new(&s).map_err(|e| Error::format(name, e.to_string()))?;
        Ok(s)
    }

    /// Reads a scenario file. The relative paths of its `[[recorded]]` files are taken from
    /// the file's folder.
    pub fn from_file(path: &std::path::Path) -> Result<Self> {
        let text = crate::error::read_regular_text(path)?;
        let name = path.display().to_string();
        let mut s: Scenario =
            toml::from_str(&text).map_err(|e| Error::format(&name, e.to_string()))?;
        let folder = path.parent().unwrap_or(std::path::Path::new(""));
        for r in &mut s.recorded {
            if r.file.is_relative() {
                r.file = folder.join(&r.file);
            }
        }
        Scene::new(&s).map_err(|e| Error::format(&name, e.to_string()))?;
        Ok(s)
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
        // Issue 32: accepted without a word before.
        let base_toml = "name = 'x'\nduration_s = 1\n";
        for (text, want) in [
            (
                "[ego]\npath = [[0,0],[5,0]]\nspeeds_mps = []\n",
                "speeds_mps = []",
            ),
            (
                "[ego]\npath = [[0,0],[5,0],[9,0]]\nspeeds_mps = [1,1,1,1,1]\n",
                "5 speeds_mps for 2 path segments",
            ),
            (
                "[ego]\npath = [[0,0]]\n[[person]]\nheight_m = 1e30\nwidth_m = 0.5\n\
                 depth_m = 0.3\npath = [[1,1]]\n",
                "height_m = 1e30 m",
            ),
        ] {
            let err = Scenario::from_toml_str(&format!("{base_toml}{text}"), "f.toml")
                .unwrap_err()
                .to_string();
            assert!(
                err.contains("f.toml") && err.contains(want),
                "{text}: {err}"
            );
        }
        let err = Scenario::from_toml_str(
            "name = 'x'\nduration_s = 0\n[ego]\npath = [[0,0]]\n",
            "f.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("f.toml") && err.contains("duration_s"),
            "{err}"
        );
        let err = Scenario::load("no-such-scene").unwrap_err().to_string();
        assert!(
            err.contains("paper-crossing") && err.contains("no-such-scene"),
            "{err}"
        );
    }
}
