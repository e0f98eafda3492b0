//! kitti-score's class-agnostic rule (`tools/kitti-score/kitti_agnostic.py`), in Rust: for
//! trackers whose tracks carry no class, such as the seed method's segments.
//!
//! In: one sequence's labels, calibration and OXTS rows, the tracker's result rows (KITTI
//! results, camera frame; their type is ignored), a [`Group`] and whether only moving objects
//! are scored. Out: ground-truth and hypothesis [`Row`]s on the camera ground plane (`x` =
//! camera x, `y` = camera z, metres) for [`lidartrack::eval::evaluate`] with [`Group::gate_m`], and
//! [`AgnosticCounts`] of what happened to the hypotheses.
//!
//! The rule, step by step as the script does it:
//! - **groups**: people (Pedestrian, Person, Person_sitting, Cyclist; gate 1 m) and vehicles
//!   (Car, Van, Truck, Tram; gate 2 m). Every other labelled object (the other group, Misc, and
//!   with `moving` the group's own objects at ≤ 0.5 m/s) is an *ignore* object, with its own
//!   group's gate (1 m for types of no group). DontCare rows are image regions (their 2D box).
//! - **moving**: an object's world-frame speed at frame `k` is its displacement between the
//!   first and last of its labelled frames within `k ± 5`, over their time at 10 Hz (0 when
//!   only one frame); world frame: the KITTI devkit's OXTS poses (Mercator, `Rz·Ry·Rx`) and the
//!   calibration (camera → velodyne → IMU). Moving is `> 0.5 m/s`.
//! - **hypotheses**: a result row counts only when its location (the box's bottom centre)
//!   projects into image 2 with `P2` (`0 ≤ u < 1242`, `0 ≤ v < 375`, camera depth `> 0.5 m`).
//!   One within the gate of no scored object of its frame is *dropped* (neither a hit nor a
//!   false positive) when it lies within the gate of an ignore object, or projects inside a
//!   DontCare box (edges included). Every other row is scored.
//!
//! Rows are kept at full precision (the script writes 4 decimals; a difference only at a
//! gate's edge, checked in `tests/integration/kitti/segments.rs`).

use nalgebra::{Matrix4, Vector4};

use super::dataset::{imu_poses, Calib, KittiObject, OxtsRow, FRAME_RATE_HZ};
use lidartrack::error::{Error, Result};
use lidartrack::eval::{HotaSimilarity, MetricsOptions, Row};

/// Image 2's size, pixels (KITTI tracking's usual 1242 × 375).
pub const IMAGE_SIZE_PX: [f64; 2] = [1242.0, 375.0];
/// Speed above which a labelled object counts as moving, m/s.
pub const MOVING_MPS: f64 = 0.5;
/// Half-width of the speed window, frames (k − 5 … k + 5).
const SPEED_HALF_WINDOW_FRAMES: i64 = 5;
/// Gate of labelled objects of no group (Misc), metres.
const MISC_GATE_M: f64 = 1.0;
/// Least camera depth of a hypothesis in view, metres.
pub const MIN_DEPTH_M: f64 = 0.5;

/// The two ground-truth groups of the rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Group {
    /// Pedestrian, Person, Person_sitting, Cyclist.
    People,
    /// Car, Van, Truck, Tram.
    Vehicles,
}

impl Group {
    /// Both groups, people first.
    pub const ALL: [Group; 2] = [Group::People, Group::Vehicles];

    /// The group's position in [`Group::ALL`], for tables indexed by group.
    pub fn index(self) -> usize {
        match self {
            Group::People => 0,
            Group::Vehicles => 1,
        }
    }

    /// The group's name (`people`, `vehicles`).
    pub fn name(self) -> &'static str {
        match self {
            Group::People => "people",
            Group::Vehicles => "vehicles",
        }
    }

    /// Lower-case KITTI types of the group.
    pub fn members(self) -> &'static [&'static str] {
        match self {
            Group::People => &["pedestrian", "person", "person_sitting", "cyclist"],
            Group::Vehicles => &["car", "van", "truck", "tram"],
        }
    }

    /// Match gate on the ground plane, metres.
    pub fn gate_m(self) -> f64 {
        match self {
            Group::People => 1.0,
            Group::Vehicles => 2.0,
        }
    }

    /// The group of a KITTI type (case-insensitive), if any.
    pub fn of_type(class: &str) -> Option<Group> {
        let c = class.to_ascii_lowercase();
        Group::ALL
            .into_iter()
            .find(|g| g.members().contains(&c.as_str()))
    }

    /// The scoring options of the group: its gate, HOTA with `mot_oracle.py`'s command-line
    /// scale (similarity 0 at twice the gate).
    pub fn metrics_options(self) -> MetricsOptions {
        MetricsOptions {
            max_dist_m: self.gate_m(),
            hota_similarity: HotaSimilarity::Half,
        }
    }
}

/// What the rule did with one sequence's hypotheses (the script's JSON counts).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AgnosticCounts {
    /// Ground-truth rows scored.
    pub gt_rows: usize,
    /// Result rows given.
    pub hyp_rows: usize,
    /// Result rows outside image 2.
    pub hyp_outside_fov: usize,
    /// Result rows dropped near an ignore object.
    pub hyp_dropped_ignore: usize,
    /// Result rows dropped inside a DontCare box.
    pub hyp_dropped_dontcare: usize,
    /// Result rows scored.
    pub hyp_scored: usize,
}

/// The rows to score under the rule, sorted by (frame, id).
#[derive(Debug, Clone, Default)]
pub struct AgnosticRows {
    /// Scored ground truth, camera ground plane.
    pub gt: Vec<Row>,
    /// Scored hypotheses, camera ground plane.
    pub hyp: Vec<Row>,
    /// What happened to the hypotheses.
    pub counts: AgnosticCounts,
}

/// Rectified camera → IMU, as the script computes it: `Tr_imu_velo⁻¹ · (R_rect · Tr_velo_cam)⁻¹`.
fn cam_to_imu(calib: &Calib) -> Matrix4<f64> {
    let velo_to_imu = calib
        .imu_to_velo()
        .try_inverse()
        .unwrap_or_else(Matrix4::identity);
    velo_to_imu * calib.cam_to_velo()
}

/// World-frame speed (m/s) of every labelled object (not DontCare) per `(frame, id)`, the
/// script's `speeds`. Errors when a label frame has no OXTS row.
pub fn label_speeds(
    objects: &[&KittiObject],
    oxts: &[OxtsRow],
    calib: &Calib,
) -> Result<std::collections::HashMap<(i64, i64), f64>> {
    use std::collections::{BTreeMap, HashMap};
    let poses = imu_poses(oxts);
    let c2i = cam_to_imu(calib);
    let mut by_id: HashMap<i64, BTreeMap<i64, [f64; 2]>> = HashMap::new();
    for o in objects {
        let pose = usize::try_from(o.frame)
            .ok()
            .and_then(|f| poses.get(f))
            .ok_or_else(|| {
                Error::invalid(
                    "labels",
                    format!(
                        "label frame {} has no OXTS row ({} rows)",
                        o.frame,
                        poses.len()
                    ),
                )
            })?;
        let w = pose * c2i * Vector4::new(o.loc_cam[0], o.loc_cam[1], o.loc_cam[2], 1.0);
        by_id
            .entry(o.track_id)
            .or_default()
            .insert(o.frame, [w[0], w[1]]);
    }
    let mut out = HashMap::new();
    for (id, track) in &by_id {
        for &k in track.keys() {
            // The first and last labelled frames of this object within k ± 5 (k itself is one).
            let (&lo, a) = track
                .range(k - SPEED_HALF_WINDOW_FRAMES..)
                .next()
                .unwrap_or((&k, &[0.0; 2]));
            let (&hi, b) = track
                .range(..=k + SPEED_HALF_WINDOW_FRAMES)
                .next_back()
                .unwrap_or((&k, &[0.0; 2]));
            let speed = if hi == lo {
                0.0
            } else {
                (b[0] - a[0]).hypot(b[1] - a[1]) / ((hi - lo) as f64 / FRAME_RATE_HZ)
            };
            out.insert((k, *id), speed);
        }
    }
    Ok(out)
}

/// Projects a camera-frame point with `P2`: pixel `(u, v)` and the depth `w`.
fn project(calib: &Calib, p: [f64; 3]) -> (f64, f64, f64) {
    let q = calib.p[2] * Vector4::new(p[0], p[1], p[2], 1.0);
    (q[0] / q[2], q[1] / q[2], q[2])
}

/// The rows of one sequence to score for `group` (see the module docs). `labels` are the
/// sequence's `label_02` rows, `results` the tracker's rows (type ignored).
pub fn agnostic_rows(
    labels: &[KittiObject],
    calib: &Calib,
    oxts: &[OxtsRow],
    results: &[KittiObject],
    group: Group,
    moving: bool,
) -> Result<AgnosticRows> {
    use std::collections::HashMap;
    let gate = group.gate_m();
    let objects: Vec<&KittiObject> = labels
        .iter()
        .filter(|o| !o.class.eq_ignore_ascii_case("dontcare"))
        .collect();
    let speed = if moving {
        label_speeds(&objects, oxts, calib)?
    } else {
        HashMap::new()
    };
    let mut dontcare: HashMap<i64, Vec<[f64; 4]>> = HashMap::new();
    for o in labels
        .iter()
        .filter(|o| o.class.eq_ignore_ascii_case("dontcare"))
    {
        dontcare.entry(o.frame).or_default().push(o.bbox);
    }
    let mut scored: HashMap<i64, Vec<&KittiObject>> = HashMap::new();
    let mut ignore: HashMap<i64, Vec<(&KittiObject, f64)>> = HashMap::new();
    for o in &objects {
        let own = Group::of_type(&o.class);
        let is_member = own == Some(group);
        let fast =
            !moving || speed.get(&(o.frame, o.track_id)).copied().unwrap_or(0.0) > MOVING_MPS;
        if is_member && fast {
            scored.entry(o.frame).or_default().push(o);
        } else {
            let g = own.map_or(MISC_GATE_M, Group::gate_m);
            ignore.entry(o.frame).or_default().push((o, g));
        }
    }
    let near = |a: &KittiObject, b: &KittiObject, g: f64| {
        (a.loc_cam[0] - b.loc_cam[0]).hypot(a.loc_cam[2] - b.loc_cam[2]) <= g
    };
    let mut counts = AgnosticCounts {
        gt_rows: scored.values().map(Vec::len).sum(),
        hyp_rows: results.len(),
        ..AgnosticCounts::default()
    };
    let mut hyp = Vec::new();
    for h in results {
        if h.loc_cam[2] <= MIN_DEPTH_M {
            counts.hyp_outside_fov += 1;
            continue;
        }
        let (u, v, _) = project(calib, h.loc_cam);
        if !((0.0..IMAGE_SIZE_PX[0]).contains(&u) && (0.0..IMAGE_SIZE_PX[1]).contains(&v)) {
            counts.hyp_outside_fov += 1;
            continue;
        }
        let near_scored = scored
            .get(&h.frame)
            .is_some_and(|gs| gs.iter().any(|g| near(h, g, gate)));
        if !near_scored {
            if ignore
                .get(&h.frame)
                .is_some_and(|os| os.iter().any(|(o, g)| near(h, o, *g)))
            {
                counts.hyp_dropped_ignore += 1;
                continue;
            }
            if dontcare.get(&h.frame).is_some_and(|bs| {
                bs.iter()
                    .any(|b| b[0] <= u && u <= b[2] && b[1] <= v && v <= b[3])
            }) {
                counts.hyp_dropped_dontcare += 1;
                continue;
            }
        }
        hyp.push(Row {
            frame: h.frame,
            id: h.track_id,
            x_m: h.loc_cam[0],
            y_m: h.loc_cam[2],
        });
    }
    counts.hyp_scored = hyp.len();
    let mut gt: Vec<Row> = scored
        .values()
        .flatten()
        .map(|o| Row {
            frame: o.frame,
            id: o.track_id,
            x_m: o.loc_cam[0],
            y_m: o.loc_cam[2],
        })
        .collect();
    gt.sort_by_key(|a| (a.frame, a.id));
    hyp.sort_by_key(|a| (a.frame, a.id));
    Ok(AgnosticRows { gt, hyp, counts })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Matrix3x4};

    /// The script's self-test scene: identity-like calibration, the ego standing still, a
    /// walking pedestrian, a parked car and a DontCare box on the left of the image.
    fn scene() -> (Calib, Vec<OxtsRow>, Vec<KittiObject>, Vec<KittiObject>) {
        let p2 = Matrix3x4::new(
            700.0, 0.0, 621.0, 0.0, 0.0, 700.0, 187.0, 0.0, 0.0, 0.0, 1.0, 0.0,
        );
        let calib = Calib {
            p: [p2; 4],
            r_rect: Matrix3::identity(),
            tr_velo_cam: Matrix3x4::new(
                0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0,
            ),
            tr_imu_velo: Matrix3x4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0),
        };
        let mut values = [0.0; 30];
        values[..3].copy_from_slice(&[49.0, 8.4, 100.0]);
        let oxts = vec![OxtsRow { values }; 12];
        let obj = |frame, id, class: &str, bbox, loc: [f64; 3]| KittiObject {
            frame,
            track_id: id,
            class: class.into(),
            truncated: 0.0,
            occluded: 0,
            alpha: 0.0,
            bbox,
            dims_hwl: [1.5, 1.0, 1.0],
            loc_cam: loc,
            rot_y: 0.0,
            score: Some(1.0),
        };
        let mut labels = Vec::new();
        let mut res = Vec::new();
        for k in 0..12i64 {
            let x = 0.12 * k as f64 - 1.0;
            labels.push(obj(
                k,
                1,
                "Pedestrian",
                [600.0, 150.0, 640.0, 250.0],
                [x, 1.6, 10.0],
            ));
            labels.push(obj(
                k,
                2,
                "Car",
                [700.0, 150.0, 800.0, 250.0],
                [3.0, 1.6, 15.0],
            ));
            labels.push(obj(
                k,
                -1,
                "DontCare",
                [0.0, 0.0, 100.0, 375.0],
                [-1000.0, -1000.0, -1000.0],
            ));
            res.push(obj(k, 10, "Object", [0.0; 4], [x + 0.1, 1.6, 10.1]));
            res.push(obj(k, 20, "Object", [0.0; 4], [3.3, 1.6, 15.2]));
            if k == 5 {
                res.push(obj(k, 30, "Object", [0.0; 4], [-2.0, 1.6, 6.0]));
                res.push(obj(k, 31, "Object", [0.0; 4], [-30.0, 1.6, 5.0]));
                res.push(obj(k, 32, "Object", [0.0; 4], [-6.5, 1.6, 8.0]));
            }
        }
        (calib, oxts, labels, res)
    }

    #[test]
    fn the_scripts_self_test_cases() {
        let (calib, oxts, labels, res) = scene();
        for moving in [false, true] {
            let r = agnostic_rows(&labels, &calib, &oxts, &res, Group::People, moving).unwrap();
            let c = r.counts;
            assert_eq!(
                (
                    c.gt_rows,
                    c.hyp_scored,
                    c.hyp_dropped_ignore,
                    c.hyp_outside_fov,
                    c.hyp_dropped_dontcare
                ),
                (12, 13, 12, 1, 1),
                "moving {moving}"
            );
            let ids: std::collections::BTreeSet<i64> = r.hyp.iter().map(|h| h.id).collect();
            assert_eq!(ids.into_iter().collect::<Vec<_>>(), [10, 30]);
        }
        // The car is parked: nothing moving to score among vehicles.
        let r = agnostic_rows(&labels, &calib, &oxts, &res, Group::Vehicles, true).unwrap();
        assert_eq!(r.counts.gt_rows, 0);
        assert_eq!(Group::Vehicles.gate_m(), 2.0);
    }

    #[test]
    fn a_label_frame_without_oxts_is_an_error() {
        let (calib, oxts, mut labels, res) = scene();
        labels[0].frame = 40;
        let e = agnostic_rows(&labels, &calib, &oxts, &res, Group::People, true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("frame 40") && e.contains("12 rows"), "{e}");
    }
}
