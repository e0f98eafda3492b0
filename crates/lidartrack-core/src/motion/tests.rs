//! Hand-built scenes, ray-cast here: a wall, a box that moves or stands, a sensor that moves.

use super::*;

/// A vertical box (axis-aligned in the world), ground-plane footprint `[x0, x1] × [y0, y1]`,
/// from the ground (z = −1.8 m in the sensor frame) up to `top` (sensor frame).
#[derive(Clone, Copy)]
struct Block {
    x: [f64; 2],
    y: [f64; 2],
    top: f64,
}

/// Distance along a ray from `o` in direction `d` (world, unit) to the block, if hit.
fn hit(b: &Block, o: [f64; 3], d: [f64; 3]) -> Option<f64> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for (axis, (lo, hi)) in [
        (0, (b.x[0], b.x[1])),
        (1, (b.y[0], b.y[1])),
        (2, (-1.8, b.top)),
    ] {
        if d[axis].abs() < 1e-12 {
            if o[axis] < lo || o[axis] > hi {
                return None;
            }
            continue;
        }
        let (a, c) = ((lo - o[axis]) / d[axis], (hi - o[axis]) / d[axis]);
        t0 = t0.max(a.min(c));
        t1 = t1.min(a.max(c));
    }
    (t0 <= t1 && t0 > 0.0).then_some(t0)
}

/// A scan of `blocks` from `pose`: 16 rings from −15° to +15°, 0.5° azimuth steps over the
/// front half (x > 0), and the points (sensor frame) with their ring. Returns the points and,
/// per block, the indices of the points that hit it.
fn scan(pose: SensorPose, blocks: &[Block]) -> (Vec<Point>, Vec<Vec<u32>>) {
    let mut points = Vec::new();
    let mut owners = vec![Vec::new(); blocks.len()];
    for ring in 0..16u16 {
        let el = (-15.0 + 2.0 * f64::from(ring)).to_radians();
        for k in 0..360 {
            let az = (-90.0 + 0.5 * f64::from(k)).to_radians();
            let ds = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
            let (s, c) = pose.yaw_rad.sin_cos();
            let dw = [ds[0] * c - ds[1] * s, ds[0] * s + ds[1] * c, ds[2]];
            let o = [pose.x_m, pose.y_m, 0.0];
            let best = blocks
                .iter()
                .enumerate()
                .filter_map(|(i, b)| hit(b, o, dw).map(|t| (t, i)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((t, i)) = best {
                let p = [ds[0] * t, ds[1] * t, ds[2] * t];
                let mut pt = Point::from_xyz(p[0] as f32, p[1] as f32, p[2] as f32, 0.0);
                pt.ring = ring;
                owners[i].push(points.len() as u32);
                points.push(pt);
            }
        }
    }
    (points, owners)
}

fn segment(indices: &[u32]) -> Segment {
    Segment {
        point_indices: indices.to_vec(),
        num_points: indices.len(),
        ..Segment::default()
    }
}

const WALL: Block = Block {
    x: [20.0, 20.5],
    y: [-30.0, 30.0],
    top: 3.0,
};

fn person_at(x: f64, y: f64) -> Block {
    Block {
        x: [x - 0.25, x + 0.25],
        y: [y - 0.25, y + 0.25],
        top: -0.1,
    }
}

/// Runs two scans `lag` apart through a fresh history: the second scan's motion.
fn two_scans(first: (SensorPose, &[Block]), second: (SensorPose, &[Block])) -> FrameMotion {
    let cfg = MotionConfig::default();
    let mut fs = FreeSpace::new(&cfg);
    let mut out = FrameMotion::default();
    let (p0, o0) = scan(first.0, first.1);
    let segs0: Vec<Segment> = o0.iter().map(|i| segment(i)).collect();
    fs.observe(0.0, &p0, |_| first.0, &segs0, &mut out);
    assert!(
        out.arrival.is_empty(),
        "no evidence without an earlier scan"
    );
    let (p1, o1) = scan(second.0, second.1);
    let segs1: Vec<Segment> = o1.iter().map(|i| segment(i)).collect();
    fs.observe(cfg.lag_s, &p1, |_| second.0, &segs1, &mut out);
    out
}

fn ratio(e: MotionEvidence) -> f64 {
    e.ratio().unwrap_or(f64::NAN)
}

#[test]
fn a_static_scene_is_occupied_where_it_was_seen() {
    let origin = SensorPose::default();
    let scene = [WALL, person_at(10.0, 2.0)];
    let m = two_scans((origin, &scene), (origin, &scene));
    for (k, e) in m.arrival.iter().chain(&m.departure).enumerate() {
        assert!(e.tested > 20, "{k}: {e:?}");
        assert_eq!(e.free, 0, "{k}: {e:?}");
    }
}

#[test]
fn the_vehicle_own_motion_does_not_make_static_things_move() {
    // The sensor drives 2 m forward and turns 5°: the wall and a standing person stay put.
    let scene = [WALL, person_at(12.0, 2.0)];
    let later = SensorPose {
        x_m: 2.0,
        y_m: 0.1,
        yaw_rad: 5f64.to_radians(),
    };
    let m = two_scans((SensorPose::default(), &scene), (later, &scene));
    for e in m.arrival.iter().chain(&m.departure) {
        assert!(e.tested >= 15, "{e:?}");
        assert!(ratio(*e) < 0.05, "{e:?}");
    }
}

#[test]
fn a_person_who_walked_across_arrives_in_free_space_and_leaves_free_space() {
    let origin = SensorPose::default();
    let before = [WALL, person_at(10.0, 2.0)];
    let after = [WALL, person_at(10.0, 1.2)];
    let m = two_scans((origin, &before), (origin, &after));
    // Arrival: the person's points now lie where the first scan saw the wall behind.
    assert!(ratio(m.arrival[1]) > 0.5, "{:?}", m.arrival[1]);
    // Departure: where the person stood, this scan sees the wall.
    assert!(ratio(m.departure[1]) > 0.5, "{:?}", m.departure[1]);
    // The wall has not moved (the person's shadow on it moved: those points are unknown, not
    // free).
    assert!(ratio(m.arrival[0]) < 0.05 && ratio(m.departure[0]) < 0.05);
    assert_eq!(m.departure_frames_ago, 1);
}

#[test]
fn an_object_driving_away_shows_only_by_the_space_it_leaves() {
    // A block ahead moves 1.5 m away along the sensor's axis: its new points lie where the
    // first scan's rays ended on it (hidden space: unknown, never free), but where it was, this
    // scan sees through.
    let origin = SensorPose::default();
    let van = |x: f64| Block {
        x: [x, x + 4.0],
        y: [-1.0, 1.0],
        top: 0.5,
    };
    let m = two_scans((origin, &[WALL, van(8.0)]), (origin, &[WALL, van(9.5)]));
    assert_eq!(m.arrival[1].free, 0, "{:?}", m.arrival[1]);
    assert!(ratio(m.departure[1]) > 0.5, "{:?}", m.departure[1]);
}

#[test]
fn what_was_hidden_is_unknown_not_free() {
    // In the first scan a near block hides the person; in the second it is gone and the person
    // is seen. The person stood still: their points are not free, just untested.
    let origin = SensorPose::default();
    let blocker = Block {
        x: [5.0, 5.5],
        y: [0.5, 3.5],
        top: 1.0,
    };
    let person = person_at(10.0, 2.0);
    let m = two_scans(
        (origin, &[WALL, blocker, person]),
        (origin, &[WALL, person]),
    );
    // Second scan's segments: wall, person.
    assert_eq!(m.arrival.len(), 2);
    assert_eq!(m.arrival[1].free, 0, "{:?}", m.arrival[1]);
    assert!(m.arrival[1].tested < 5, "{:?}", m.arrival[1]);
}

#[test]
fn history_stays_bounded_and_restarts_when_time_goes_back() {
    let cfg = MotionConfig::default();
    let mut fs = FreeSpace::new(&cfg);
    let mut out = FrameMotion::default();
    let (p, o) = scan(SensorPose::default(), &[WALL]);
    let segs = vec![segment(&o[0])];
    for k in 0..3000 {
        fs.observe(
            0.1 * f64::from(k),
            &p,
            |_| SensorPose::default(),
            &segs,
            &mut out,
        );
        assert!(fs.stored_scans() <= 7, "{k}: {}", fs.stored_scans());
        if k >= 5 {
            assert_eq!(out.arrival.len(), 1);
            assert_eq!(out.departure_frames_ago, 5);
        }
    }
    // A clock that jumps back starts over: no evidence against the future.
    fs.observe(1.0, &p, |_| SensorPose::default(), &segs, &mut out);
    assert!(out.arrival.is_empty());
    assert_eq!(fs.stored_scans(), 1);
    // A source far faster than the lag is capped.
    let mut fast = FreeSpace::new(&cfg);
    for k in 0..500 {
        fast.observe(
            1e-4 * f64::from(k),
            &p,
            |_| SensorPose::default(),
            &segs,
            &mut out,
        );
    }
    assert!(fast.stored_scans() <= MotionConfig::MAX_STORED_SCANS);
}

#[test]
fn the_image_reads_its_rows_and_step_off_the_scan() {
    let (p, _) = scan(SensorPose::default(), &[WALL]);
    let mut img = RangeImage::default();
    img.fill(&p, &|_| SensorPose::default(), 0.1);
    // Rings up to the highest with a return: the wall (3 m tall at 20 m) reaches ring 11 (7°).
    assert_eq!(img.rows(), 12);
    // 0.5° steps, half again for jitter: about 0.75° columns, about 480 of them.
    assert!((470..=490).contains(&img.cols()), "{}", img.cols());
    let cfg = MotionConfig::default();
    // Behind the wall nothing is known; in front of it, space is free; on it, occupied.
    assert_eq!(img.visibility([25.0, 0.0, 0.0], &cfg), Visibility::Unknown);
    assert_eq!(img.visibility([12.0, 0.0, 0.0], &cfg), Visibility::Free);
    assert_eq!(img.visibility([20.0, 0.0, 0.0], &cfg), Visibility::Occupied);
    // Above the top ring: out of view.
    assert_eq!(img.visibility([10.0, 0.0, 6.0], &cfg), Visibility::Unknown);
    // Behind the sensor (no rays there): unknown.
    assert_eq!(img.visibility([-10.0, 0.0, 0.0], &cfg), Visibility::Unknown);
}
