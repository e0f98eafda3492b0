//! Simulator ground truth: occlusion, labels against the shapes, body bounds, and that the
//! built-in scenarios do what they promise.

use lidartrack::sim::scenario::PlacedObject;
use lidartrack::sim::{occlusion_intervals, Label, ObjectClass, Scenario, SimFrame, Simulator};

/// Sensor origin and world position of point `k` of `f`, with the pose of the point's own
/// firing column (the simulator's rolling shutter).
fn sensor_to_world(sim: &Simulator, f: &SimFrame, k: usize, height: f64) -> ([f64; 3], [f64; 3]) {
    let pt = &f.scan.points[k];
    let p = [pt.x as f64, pt.y as f64, pt.z as f64];
    let pose = sim.column_pose(
        f.index,
        Simulator::point_column(pt.time_offset_s, f.lasers[k]),
    );
    let (s, c) = pose.yaw_rad.sin_cos();
    let origin = [pose.x_m, pose.y_m, pose.z_m + height];
    let world = [
        origin[0] + c * p[0] - s * p[1],
        origin[1] + s * p[0] + c * p[1],
        origin[2] + p[2],
    ];
    (origin, world)
}

fn person_scene(with_wall: bool) -> Scenario {
    let wall = if with_wall {
        "[[wall]]\nx_m = 10.0\ny_m = 0.0\nyaw_rad = 1.5707963\nlength_m = 12.0\nwidth_m = 0.3\nheight_m = 2.5\n"
    } else {
        ""
    };
    Scenario::from_toml_str(
        &format!(
            "name = 'hidden'\nduration_s = 2.0\n[ego]\npath = [[0.0, 0.0]]\n\
             [[person]]\nheight_m = 1.9\nwidth_m = 0.5\ndepth_m = 0.3\n\
             path = [[15.0, -2.0], [15.0, 2.0]]\nspeed_mps = 1.5\n{wall}"
        ),
        "hidden.toml",
    )
    .unwrap()
}

#[test]
fn person_behind_wall_gets_no_points() {
    // Control first: without the wall the same person is well seen.
    for f in lidartrack::sim::run(&person_scene(false), 1).unwrap() {
        let gt = f.ground_truth.iter().find(|g| g.id == 1).unwrap();
        assert!(
            gt.visible_points > 15,
            "frame {}: {}",
            f.index,
            gt.visible_points
        );
    }
    // A 2.5 m wall 10 m away hides a 1.9 m person 15 m away: the ray over the wall's top
    // reaches 1.8 + 0.7 × 1.5 = 2.85 m at the person.
    for f in lidartrack::sim::run(&person_scene(true), 1).unwrap() {
        let gt = f.ground_truth.iter().find(|g| g.id == 1).unwrap();
        assert_eq!(gt.visible_points, 0, "frame {}", f.index);
        assert!(!f.labels.contains(&Label::Person(1)));
        assert!(f.labels.iter().any(|l| matches!(l, Label::Static(1001))));
    }
}

/// Brute force: the nearest surface along the ray among all solids and the ground, no culling.
fn brute_force(sim: &Simulator, t: f64, o: [f64; 3], d: [f64; 3]) -> (Option<u32>, f64) {
    let scene = sim.scene();
    let mut best = (
        None,
        scene.scenario.ground.intersect(o, d, 1e9).unwrap_or(1e9),
    );
    let mut placed = PlacedObject::default();
    for (i, obj) in scene.objects.iter().enumerate() {
        scene.place(i, t, &mut placed);
        for prim in &placed.primitives {
            if let Some(tp) = prim.intersect(o, d, best.1) {
                best = (Some(obj.id), tp);
            }
        }
    }
    best
}

#[test]
fn labels_match_the_shapes_they_hit() {
    // The crowd (parked sensor, many shapes) and paper-crossing at 1.5 and 4 m/s, where the
    // rolling shutter moves the sensor 0.15–0.4 m during a revolution: every point must be
    // what a brute-force cast from its own column's pose hits, so the widened culling loses
    // nothing.
    for (name, frames) in [("crowd", [0, 57, 143]), ("paper-crossing", [30, 450, 600])] {
        labels_match_brute_force(name, &frames);
    }
}

fn labels_match_brute_force(name: &str, frames: &[usize]) {
    let mut scenario = Scenario::builtin(name).unwrap();
    scenario.sensor.range_noise_sigma_m = 0.0;
    scenario.sensor.dropout_probability = 0.0;
    let mut sim = Simulator::new(&scenario, 9).unwrap();
    let height = scenario.sensor.height_m;
    let mut checked = [0usize; 3];
    for &index in frames {
        let f = sim.frame(index);
        let t = f.scan.timestamp_s;
        // Every 7th point, to keep the brute force quick.
        for (k, (p, l)) in f.scan.points.iter().zip(&f.labels).enumerate().step_by(7) {
            let (o, w) = sensor_to_world(&sim, &f, k, height);
            let r = p.range_m as f64;
            let d = [(w[0] - o[0]) / r, (w[1] - o[1]) / r, (w[2] - o[2]) / r];
            let (id, range) = brute_force(&sim, t, o, d);
            assert_eq!(id, l.object_id(), "frame {index} point {p:?}");
            assert!((range - r).abs() < 1e-3, "range {range} vs {r}");
            match l {
                Label::Ground => {
                    let g = scenario.ground.height(w[0], w[1]);
                    assert!((w[2] - g).abs() < 2e-3, "ground point {w:?} vs {g}");
                    checked[0] += 1;
                }
                Label::Static(_) => checked[1] += 1,
                Label::Person(_) => checked[2] += 1,
            }
        }
    }
    assert!(checked.iter().all(|&n| n > 50), "{name}: {checked:?}");
}

#[test]
fn person_points_lie_within_body_bounds() {
    let scenario = Scenario::builtin("crowd").unwrap();
    let mut sim = Simulator::new(&scenario, 2).unwrap();
    let height = scenario.sensor.height_m;
    let tol = 0.1; // 5 σ of the 2 cm range noise
    let mut placed = PlacedObject::default();
    let mut n = 0;
    for index in [10, 100, 200] {
        let f = sim.frame(index);
        for (point, l) in f.labels.iter().enumerate() {
            let Label::Person(id) = *l else { continue };
            let k = sim.scene().objects.iter().position(|o| o.id == id).unwrap();
            sim.scene().place(k, f.scan.timestamp_s, &mut placed);
            let (half_along, half_across, h) = sim.scene().person_bounds(k).unwrap();
            let (_, w) = sensor_to_world(&sim, &f, point, height);
            let (s, c) = placed.yaw_rad.sin_cos();
            let (dx, dy) = (w[0] - placed.centre[0], w[1] - placed.centre[1]);
            let along = c * dx + s * dy;
            let across = -s * dx + c * dy;
            let base = placed.centre[2] - h / 2.0;
            assert!(
                along.abs() <= half_along + tol,
                "person {id}: along {along}"
            );
            assert!(
                across.abs() <= half_across + tol,
                "person {id}: across {across}"
            );
            assert!(
                w[2] >= base - tol && w[2] <= base + h + tol,
                "person {id}: z {}",
                w[2]
            );
            n += 1;
        }
    }
    assert!(n > 500, "{n} person points");
}

#[test]
fn two_people_differ_in_shape() {
    let s = Scenario::builtin("paper-crossing").unwrap();
    let (a, b) = (&s.people[0], &s.people[1]);
    assert!((a.height_m - b.height_m).abs() > 0.2 && (a.width_m - b.width_m).abs() > 0.1);
}

fn truth_over(
    sim: &mut Simulator,
    frames: impl Iterator<Item = usize>,
) -> (
    Vec<lidartrack::sim::GroundTruth>,
    Vec<lidartrack::types::Pose>,
) {
    let mut truth = Vec::new();
    let n = sim.num_frames();
    let mut poses = vec![lidartrack::types::Pose::default(); n];
    for i in frames {
        let f = sim.frame(i);
        truth.extend(f.ground_truth);
        poses[i] = f.true_pose;
    }
    (truth, poses)
}

#[test]
fn paper_crossing_has_four_occlusions() {
    let scenario = Scenario::builtin("paper-crossing").unwrap();
    let mut sim = Simulator::new(&scenario, 1).unwrap();
    // Around the four swaps (t = 5, 15, 25, 35 s) plus a visible stretch in between.
    let frames = (0..4).flat_map(|k| (30 + 100 * k)..(70 + 100 * k));
    let (truth, poses) = truth_over(&mut sim, frames);
    let far = occlusion_intervals(&truth, &poses, 10, 25.0);
    let hidden: Vec<_> = far.iter().filter(|iv| iv.id == 2).collect();
    assert_eq!(hidden.len(), 4, "{far:?}");
    for (k, iv) in hidden.iter().enumerate() {
        let mid = 5.0 + 10.0 * k as f64;
        assert!(iv.time_s.0 < mid && iv.time_s.1 > mid, "{iv:?}");
        assert!(iv.time_s.1 - iv.time_s.0 >= 0.8, "{iv:?}");
        assert_eq!(iv.min_points, 0, "{iv:?}");
    }
    // The near person is never hidden, and the far one is seen well between the swaps.
    assert!(far.iter().all(|iv| iv.id == 2));
    for g in truth
        .iter()
        .filter(|g| g.id == 2 && [30, 130, 230].contains(&g.frame))
    {
        assert!(g.visible_points >= 25, "{g:?}");
    }
}

#[test]
fn behind_pole_hides_for_one_to_two_seconds_twice() {
    let scenario = Scenario::builtin("behind-pole").unwrap();
    let mut sim = Simulator::new(&scenario, 1).unwrap();
    let n = sim.num_frames();
    let (truth, poses) = truth_over(&mut sim, 0..n);
    let hidden = occlusion_intervals(&truth, &poses, 0, 25.0);
    assert_eq!(hidden.len(), 2, "{hidden:?}");
    for iv in hidden {
        let len = iv.time_s.1 - iv.time_s.0 + 0.1;
        assert!((1.0..=2.0).contains(&len), "{iv:?}");
    }
}

#[test]
fn side_by_side_people_come_within_clustering_radius_then_part() {
    let scenario = Scenario::builtin("side-by-side").unwrap();
    let mut sim = Simulator::new(&scenario, 1).unwrap();
    let gap = |f: &SimFrame| {
        let pts = |id| -> Vec<[f32; 3]> {
            f.scan
                .points
                .iter()
                .zip(&f.labels)
                .filter(|(_, l)| **l == Label::Person(id))
                .map(|(p, _)| [p.x, p.y, p.z])
                .collect()
        };
        let (a, b) = (pts(1), pts(2));
        let mut best = f32::INFINITY;
        for p in &a {
            for q in &b {
                best = best.min(
                    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt(),
                );
            }
        }
        (best, a.len().min(b.len()))
    };
    // Walking together (t = 6 s, 12 m away) the closest points are nearer than 0.3 m.
    let (together, seen) = gap(&sim.frame(60));
    assert!(seen > 15 && together < 0.3, "{together} m, {seen} points");
    // At t = 18 s they are metres apart.
    let (apart, seen) = gap(&sim.frame(180));
    assert!(seen > 15 && apart > 2.0, "{apart} m, {seen} points");
}

#[test]
fn crowd_has_twenty_people_and_clutter_in_view() {
    let scenario = Scenario::builtin("crowd").unwrap();
    let mut sim = Simulator::new(&scenario, 1).unwrap();
    let f = sim.frame(100);
    let people = f
        .ground_truth
        .iter()
        .filter(|g| g.class == ObjectClass::Person);
    assert_eq!(people.clone().count(), 20);
    assert!(people.filter(|g| g.visible_points > 20).count() >= 10);
    for class in [
        ObjectClass::Pole,
        ObjectClass::Tree,
        ObjectClass::Car,
        ObjectClass::Wall,
    ] {
        assert!(
            f.ground_truth
                .iter()
                .any(|g| g.class == class && g.visible_points > 0),
            "{class:?}"
        );
    }
}
