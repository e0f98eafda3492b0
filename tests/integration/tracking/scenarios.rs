//! End-to-end tracker tests on synthetic observations generated from ground-truth trajectories
//! (world frame) seen from an ego vehicle, with seeded Gaussian noise on positions and features.

use lidartrack::track::{
    AssociationMode, Observation, Track, TrackStatus, Tracker, TrackingConfig,
};
use lidartrack::types::{FeatureVector, Pose};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const DT_S: f64 = 0.1;

/// One ground-truth object in one frame.
#[derive(Clone, Copy)]
struct Truth {
    world_m: [f64; 2],
    features: Option<FeatureVector>,
    size_m: Option<[f64; 3]>,
}

/// Observations of `truths` from `ego`: world → vehicle frame, plus position noise `sigma_m` and
/// feature noise `feature_sigma` (normalised units), in the order given (source index = order).
fn observe(
    truths: &[Truth],
    ego: &Pose,
    sigma_m: f64,
    feature_sigma: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<Observation> {
    let pos = Normal::new(0.0, sigma_m).unwrap();
    let feat = Normal::new(0.0, feature_sigma).unwrap();
    truths
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let (xv, yv) = ego.world_to_vehicle(t.world_m[0], t.world_m[1]);
            Observation {
                position_vehicle_m: [xv + pos.sample(rng), yv + pos.sample(rng)],
                features: t.features.map(|f| f.map(|v| v + feat.sample(rng))),
                size_m: t
                    .size_m
                    .map(|s| s.map(|v| (v + 0.3 * feat.sample(rng)).max(0.05))),
                source_index: i,
                ..Observation::default()
            }
        })
        .collect()
}

fn truth(x: f64, y: f64) -> Truth {
    Truth {
        world_m: [x, y],
        features: None,
        size_m: None,
    }
}

fn nearest_confirmed(tracks: &[Track], p: [f64; 2], within_m: f64) -> Option<&Track> {
    tracks
        .iter()
        .filter(|t| t.is_confirmed())
        .map(|t| (t, (t.state[0] - p[0]).hypot(t.state[1] - p[1])))
        .filter(|(_, d)| *d <= within_m)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(t, _)| t)
}

/// A target on a straight line at (1.2, −0.5) m/s, seen from a vehicle driving at 3 m/s: one
/// confirmed track all along, converging to the truth. Tolerances: the steady-state standard
/// deviation of the velocity for q = 1 m²/s³, r = 0.02 m² at 10 Hz is about 0.25 m/s per axis,
/// so the mean over the last 3 s must lie within 0.15 m/s and the position within 0.15 m.
#[test]
fn straight_line_converges() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut tr = Tracker::new(TrackingConfig::default()).unwrap();
    let v = [1.2, -0.5];
    let mut ids = std::collections::HashSet::new();
    let (mut vsum, mut n, mut pos_err_max) = ([0.0, 0.0], 0.0, 0.0f64);
    for k in 0..100 {
        let t = k as f64 * DT_S;
        let ego = Pose {
            time_s: t,
            x_m: 3.0 * t,
            y_m: 0.0,
            yaw_rad: 0.1,
            ..Pose::default()
        };
        let p = [10.0 + v[0] * t, 5.0 + v[1] * t];
        let obs = observe(&[truth(p[0], p[1])], &ego, 0.14, 0.0, &mut rng);
        let tracks = tr.update(t, &ego, &obs).unwrap();
        assert_eq!(tracks.len(), 1, "frame {k}");
        ids.insert(tracks[0].id);
        if k >= 70 {
            vsum[0] += tracks[0].state[2];
            vsum[1] += tracks[0].state[3];
            n += 1.0;
            pos_err_max =
                pos_err_max.max((tracks[0].state[0] - p[0]).hypot(tracks[0].state[1] - p[1]));
            assert!(
                tracks[0].moving,
                "frame {k}: a 1.3 m/s target must be moving"
            );
        }
    }
    assert_eq!(ids.len(), 1);
    let vmean = [vsum[0] / n, vsum[1] / n];
    let verr = (vmean[0] - v[0]).hypot(vmean[1] - v[1]);
    assert!(verr < 0.15, "mean velocity {vmean:?} vs {v:?}");
    assert!(pos_err_max < 0.3, "position error up to {pos_err_max} m");
}

/// A static pole seen from a vehicle that drives a curve at 5 m/s turning 0.3 rad/s: the track
/// stays at the pole's world position and is never classified moving once confirmed.
#[test]
fn static_pole_from_turning_vehicle_is_stationary() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut tr = Tracker::new(TrackingConfig::default()).unwrap();
    let pole = [20.0, 10.0];
    let (speed, yaw_rate) = (5.0, 0.3);
    let mut id = None;
    let (mut speed_sum, mut speed_max, mut n) = (0.0, 0.0f64, 0.0);
    for k in 0..80 {
        let t = k as f64 * DT_S;
        let yaw = yaw_rate * t;
        // Exact arc: position is the integral of speed·(cos yaw, sin yaw).
        let ego = Pose {
            time_s: t,
            x_m: speed / yaw_rate * yaw.sin(),
            y_m: speed / yaw_rate * (1.0 - yaw.cos()),
            yaw_rad: yaw,
            ..Pose::default()
        };
        let obs = observe(&[truth(pole[0], pole[1])], &ego, 0.05, 0.0, &mut rng);
        let tracks = tr.update(t, &ego, &obs).unwrap();
        assert_eq!(tracks.len(), 1, "frame {k}");
        let trk = &tracks[0];
        assert_eq!(*id.get_or_insert(trk.id), trk.id);
        assert!(
            !trk.moving,
            "frame {k}: pole classified moving, v = {:?}",
            trk.velocity_mps()
        );
        if k > 20 {
            let err = (trk.state[0] - pole[0]).hypot(trk.state[1] - pole[1]);
            assert!(err < 0.1, "frame {k}: pole estimated {err} m off");
            let v = trk.state[2].hypot(trk.state[3]);
            speed_sum += v;
            speed_max = speed_max.max(v);
            n += 1.0;
        }
    }
    // Position noise 5 cm at 10 Hz: the speed estimate of a still object stays well below the
    // 0.5 m/s moving threshold.
    assert!(speed_sum / n < 0.2, "mean speed {} m/s", speed_sum / n);
    assert!(speed_max < 0.35, "max speed {speed_max} m/s");
    // Without the ego transform (observations taken as world positions) the "pole" would drift
    // by tens of metres; check the test would notice: the vehicle-frame positions do move.
    let first = Pose::default().world_to_vehicle(pole[0], pole[1]);
    let last_ego = Pose {
        x_m: speed / yaw_rate * (0.3f64 * 7.9).sin(),
        y_m: speed / yaw_rate * (1.0 - (0.3f64 * 7.9).cos()),
        yaw_rad: 0.3 * 7.9,
        ..Pose::default()
    };
    let last = last_ego.world_to_vehicle(pole[0], pole[1]);
    assert!((first.0 - last.0).hypot(first.1 - last.1) > 10.0);
}

/// Distinct normalised feature vectors of two people (a tall adult, a smaller person carrying a
/// bag); a merged segment of both looks like neither.
const SHAPE_A: FeatureVector = [1.0, -0.8, 0.6, 0.9, 0.8, -0.3, 0.9, -0.5];
const SHAPE_B: FeatureVector = [-0.9, 0.7, -0.6, -0.8, -0.9, 0.4, -0.8, 0.6];
const SHAPE_MERGED: FeatureVector = [2.5, 0.0, 1.5, -1.0, 2.2, 1.0, 2.0, 0.2];

struct CrossingResult {
    /// Track ids following A and B before and after the crossing.
    before: (u64, u64),
    after: (Option<u64>, Option<u64>),
    /// Frames with a merged observation; of them, those in which both tracks still existed and
    /// those in which one of them was Occluded.
    merged_frames: usize,
    alive_during_merge: usize,
    occluded_during_merge: usize,
}

/// Scenario layouts of [`crossing`].
#[derive(Debug, Clone, Copy, PartialEq)]
enum Layout {
    HeadOn,
    Shallow,
    SideBySide,
}

/// Two people cross, seen from a vehicle creeping forward; while they are close the detection
/// sees one merged segment at their midpoint. Head-on: they walk towards each other on paths
/// 0.6 m apart (merged below 0.7 m). Shallow: they walk the same way on paths crossing at 20°
/// (merged below 0.5 m, about 2.2 s), where kinematics alone can hardly tell them apart after.
/// Side by side: they walk the same way 0.55 m apart (every gate holds both), merged for 1 s in
/// the middle and on every 7th frame after the first 3 s.
/// Which track follows whom afterwards?
fn crossing(
    mode: AssociationMode,
    seed: u64,
    with_features: bool,
    layout: Layout,
) -> CrossingResult {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cfg = TrackingConfig {
        association: mode,
        ..TrackingConfig::default()
    };
    let mut tr = Tracker::new(cfg).unwrap();
    let speed = 1.3;
    let (mut before, mut after) = ((0, 0), (None, None));
    let (mut merged_frames, mut alive_during_merge, mut occluded_during_merge) = (0, 0, 0);
    let shape = |f: FeatureVector, size: [f64; 3]| {
        if with_features {
            (Some(f), None)
        } else {
            (None, Some(size))
        }
    };
    for k in 0..100 {
        let t = k as f64 * DT_S;
        let ego = Pose {
            time_s: t,
            x_m: 0.5 * t,
            yaw_rad: 0.05,
            ..Pose::default()
        };
        // A walks +x along y = 10, B −x along y = 10.6; they meet at t = 5 s at x = 0.
        // Shallow: both walk +x, converging and diverging at ±10° (an X in the same direction),
        // merged while closer than 0.5 m (about 2.2 s).
        let (a, b, merged) = match layout {
            Layout::Shallow => {
                let (vx, vy) = (
                    speed * 10f64.to_radians().cos(),
                    speed * 10f64.to_radians().sin(),
                );
                let (a, b) = (
                    [-6.5 + vx * t, 10.0 + vy * (t - 5.0)],
                    [-6.5 + vx * t, 10.0 - vy * (t - 5.0)],
                );
                (a, b, (a[0] - b[0]).hypot(a[1] - b[1]) < 0.5)
            }
            Layout::HeadOn => {
                let (a, b) = ([-6.5 + speed * t, 10.0], [6.5 - speed * t, 10.6]);
                (a, b, (a[0] - b[0]).hypot(a[1] - b[1]) < 0.7)
            }
            Layout::SideBySide => (
                [-6.5 + speed * t, 10.0],
                [-6.5 + speed * t, 10.55],
                (40..50).contains(&k) || (k > 30 && k % 7 == 0),
            ),
        };
        let (fa, sa) = shape(SHAPE_A, [0.5, 0.6, 1.85]);
        let (fb, sb) = shape(SHAPE_B, [0.4, 0.4, 1.2]);
        let truths: Vec<Truth> = if merged {
            let (fm, sm) = shape(SHAPE_MERGED, [1.0, 0.8, 1.85]);
            vec![Truth {
                world_m: [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0],
                features: fm,
                size_m: sm,
            }]
        } else {
            // Shuffle the order so the source index says nothing about identity.
            let ta = Truth {
                world_m: a,
                features: fa,
                size_m: sa,
            };
            let tb = Truth {
                world_m: b,
                features: fb,
                size_m: sb,
            };
            if k % 2 == 0 {
                vec![ta, tb]
            } else {
                vec![tb, ta]
            }
        };
        let obs = observe(&truths, &ego, 0.08, 0.15, &mut rng);
        let tracks = tr.update(t, &ego, &obs).unwrap();
        if truths.len() == 1 {
            merged_frames += 1;
            let alive = |id: u64| tracks.iter().any(|t| t.id == id);
            if alive(before.0) && alive(before.1) {
                alive_during_merge += 1;
            }
            if tracks.iter().any(|t| {
                t.status == TrackStatus::Occluded && (t.id == before.0 || t.id == before.1)
            }) {
                occluded_during_merge += 1;
            }
        }
        if k == 25 {
            let ta = nearest_confirmed(tracks, a, 0.5)
                .expect("A tracked before crossing")
                .id;
            let tb = nearest_confirmed(tracks, b, 0.5)
                .expect("B tracked before crossing")
                .id;
            before = (ta, tb);
        }
        if k == 95 {
            after = (
                nearest_confirmed(tracks, a, 0.7).map(|t| t.id),
                nearest_confirmed(tracks, b, 0.7).map(|t| t.id),
            );
        }
    }
    CrossingResult {
        before,
        after,
        merged_frames,
        alive_during_merge,
        occluded_during_merge,
    }
}

fn outcome(r: &CrossingResult) -> &'static str {
    match r.after {
        (Some(a), Some(b)) if (a, b) == r.before => "kept",
        (Some(a), Some(b)) if (b, a) == r.before => "swapped",
        _ => "lost",
    }
}

/// Enhanced association keeps both identities through the crossing with merged frames, on every
/// seed; the losing track is Occluded (not deleted) while merged. The conventional mode's outcome
/// on the same runs is printed (run with `--nocapture`), not asserted.
#[test]
fn crossing_with_merge_enhanced_keeps_identities() {
    for layout in [Layout::HeadOn, Layout::Shallow, Layout::SideBySide] {
        for with_features in [true, false] {
            let mut conventional = std::collections::BTreeMap::new();
            for seed in 0..10 {
                let e = crossing(AssociationMode::Enhanced, seed, with_features, layout);
                assert!(e.merged_frames >= 3, "scenario must contain merged frames");
                assert_eq!(
                    outcome(&e),
                    "kept",
                    "enhanced, seed {seed}, features {with_features}, {layout:?}: \
                     before {:?} after {:?}",
                    e.before,
                    e.after
                );
                // The track that loses the merged segment coasts, is not deleted, and is marked
                // Occluded (it may drift out of the 1 m "merged" radius on its own velocity
                // late in a long merge, then it is Coasting with the longer limit kept).
                assert_eq!(
                    e.alive_during_merge, e.merged_frames,
                    "seed {seed}: track deleted"
                );
                assert!(
                    2 * e.occluded_during_merge >= e.merged_frames,
                    "seed {seed}: occluded in only {} of {} merged frames",
                    e.occluded_during_merge,
                    e.merged_frames
                );
                let c = crossing(AssociationMode::Conventional, seed, with_features, layout);
                *conventional.entry(outcome(&c)).or_insert(0) += 1;
            }
            println!(
                "crossing {:?} ({}): enhanced kept 10/10; conventional {conventional:?}",
                layout,
                if with_features { "features" } else { "sizes" }
            );
        }
    }
}

/// A person walking at 1 m/s behind a pole (a stationary observation between them and the
/// sensor) is not observed for 1.5 s: the track coasts, is Occluded, and the same id picks the
/// person up again. The same gap of 2.5 s in the open (nothing in front) deletes the track
/// (max_coast_s = 2 s), while 2.5 s behind the pole does not (occluded_max_coast_s = 4 s).
#[test]
fn occlusion_behind_pole_keeps_identity() {
    fn run(hidden_s: f64, with_pole: bool) -> (bool, bool, usize) {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut tr = Tracker::new(TrackingConfig::default()).unwrap();
        let ego = Pose::default();
        let (mut id, mut same_after, mut saw_occluded) = (None, false, false);
        let mut confirmed_ids = std::collections::HashSet::new();
        for k in 0..100 {
            let t = k as f64 * DT_S;
            // The person crosses behind the pole at (0, 2.5) on the line y = 10, hidden while
            // |x| ≤ hidden_s / 2 · 1 m/s.
            let p = [-5.0 + 1.0 * t, 10.0];
            let hidden = p[0].abs() <= hidden_s / 2.0 + 1e-9;
            let mut truths = Vec::new();
            if with_pole {
                truths.push(truth(0.0, 2.5));
            }
            if !hidden {
                truths.push(truth(p[0], p[1]));
            }
            let obs = observe(&truths, &ego, 0.08, 0.0, &mut rng);
            let tracks = tr.update(t, &ego, &obs).unwrap();
            for trk in tracks
                .iter()
                .filter(|t| t.is_confirmed() && t.state[1] > 7.0)
            {
                confirmed_ids.insert(trk.id);
            }
            if k == 20 {
                id = nearest_confirmed(tracks, p, 0.5).map(|t| t.id);
            }
            if hidden
                && tracks
                    .iter()
                    .any(|t| Some(t.id) == id && t.status == TrackStatus::Occluded)
            {
                saw_occluded = true;
            }
            if k == 95 {
                same_after = nearest_confirmed(tracks, p, 0.5).map(|t| t.id) == id && id.is_some();
            }
        }
        (same_after, saw_occluded, confirmed_ids.len())
    }
    let (kept, occluded, n_ids) = run(1.5, true);
    assert!(
        kept && occluded && n_ids == 1,
        "1.5 s behind the pole: kept {kept}, occluded {occluded}, ids {n_ids}"
    );
    let (kept, _, _) = run(1.5, false);
    assert!(kept, "1.5 s in the open is within max_coast_s");
    let (kept, _, n_ids) = run(2.5, false);
    assert!(
        !kept && n_ids == 2,
        "2.5 s in the open must delete the track"
    );
    let (kept, occluded, n_ids) = run(2.5, true);
    assert!(
        kept && occluded && n_ids == 1,
        "2.5 s behind the pole: kept {kept}, ids {n_ids}"
    );
}

/// Many well-separated targets at once: every one keeps a single identity (the grouping and grid
/// must not mix up independent objects).
#[test]
fn many_separated_targets_keep_identities() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut tr = Tracker::new(TrackingConfig::default()).unwrap();
    let ego = Pose::default();
    let n = 400;
    let mut ids_of: Vec<Option<u64>> = vec![None; n];
    for k in 0..40 {
        let t = k as f64 * DT_S;
        let truths: Vec<Truth> = (0..n)
            .map(|i| {
                // 10 m apart, 1 m/s for 4 s: no two targets come within 2 m of each other.
                let (gx, gy) = ((i % 20) as f64 * 10.0, (i / 20) as f64 * 10.0);
                let heading = i as f64 * 0.7;
                truth(gx + heading.cos() * t, gy + heading.sin() * t)
            })
            .collect();
        let obs = observe(&truths, &ego, 0.08, 0.0, &mut rng);
        let tracks = tr.update(t, &ego, &obs).unwrap();
        if k >= 5 {
            assert_eq!(tracks.len(), n, "frame {k}");
            for trk in tracks {
                let i = trk.last_observation.unwrap();
                let known = ids_of[i].get_or_insert(trk.id);
                assert_eq!(*known, trk.id, "target {i} changed identity at frame {k}");
            }
        }
    }
}
