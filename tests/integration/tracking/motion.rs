//! The motion state from free-space evidence, end to end (docs/method.md §6.4, §9.6): on the
//! simulator's scenarios, whose per-point labels say which segment is a wall, a parked car, a
//! pole, a tree or a person, and on KITTI 0000's real scans.
//!
//! - structure is never flagged moving, and walking people are, within their first second;
//! - no track is ever farther from where it was last observed than its reach.

use std::collections::HashMap;

use lidartrack::config::Config;
use lidartrack::pipeline::{Frame, Pipeline};
use lidartrack::sim::sim_source::SimSource;
use lidartrack::sim::{Label, Scenario};
use lidartrack::source::ScanSource;
use lidartrack::track::motion_state::reach_m;
use lidartrack::track::{MotionState, TrackingConfig};
use lidartrack::types::PoseTrack;

/// What a track was the frame before: where it was last observed, its motion state, the time
/// it had been unseen, and that frame's time.
#[derive(Clone, Copy)]
struct Before {
    anchor: [f64; 2],
    motion: MotionState,
    unseen_s: f64,
    time_s: f64,
}

/// Checks every track of `frame` against its reach from the frame before; returns the largest
/// share of the reach used.
fn check_reach(
    frame: &Frame,
    cfg: &TrackingConfig,
    before: &mut HashMap<u64, Before>,
    context: &str,
) -> f64 {
    let mut worst = 0.0f64;
    let mut now = HashMap::new();
    for t in frame.tracks() {
        if let Some(b) = before.get(&t.id) {
            let reach = reach_m(b.motion, b.unseen_s + (frame.time_s - b.time_s), cfg);
            let p = t.position_m();
            let d = (p[0] - b.anchor[0]).hypot(p[1] - b.anchor[1]);
            assert!(
                d <= reach + 1e-9,
                "{context}, frame {}: track {} is {d:.3} m from where it was last seen, its \
                 reach ({:?}) is {reach:.3} m",
                frame.index,
                t.id,
                b.motion
            );
            worst = worst.max(d / reach);
        }
        if let Some(anchor) = t.anchor_m() {
            now.insert(
                t.id,
                Before {
                    anchor,
                    motion: t.motion,
                    unseen_s: t.time_since_update_s,
                    time_s: frame.time_s,
                },
            );
        }
    }
    *before = now;
    worst
}

/// The label most of a segment's points carry, if more than half do.
fn segment_label(labels: &[Label], indices: &[u32]) -> Option<Label> {
    let mut count: HashMap<Label, usize> = HashMap::new();
    for &i in indices {
        if let Some(l) = labels.get(i as usize) {
            *count.entry(*l).or_default() += 1;
        }
    }
    count
        .into_iter()
        .find(|(_, n)| 2 * n > indices.len())
        .map(|(l, _)| l)
}

/// Per scenario: (frames, static segment-frames whose track was flagged moving, track-frames
/// on a walking person (faster than 0.5 m/s by the truth) after the track's first second, of
/// them flagged moving).
fn run_scenario(name: &str) -> (usize, usize, usize, usize) {
    let cfg = Config::default();
    let scenario = Scenario::load(name).unwrap();
    let mut source = SimSource::spawn(&scenario, 1, None).unwrap();
    let mut pipeline = Pipeline::new(&cfg).unwrap();
    let mut before = HashMap::new();
    let (mut frames, mut static_moving, mut person_frames, mut person_moving) = (0, 0, 0, 0);
    // When each track first took a person's segment.
    let mut first_seen: HashMap<u64, f64> = HashMap::new();
    let mut seen: Vec<(usize, u64, u32, bool)> = Vec::new(); // (frame, track, person, moving)
    while let Some(scan) = source.next_scan() {
        let mut scan = scan.unwrap();
        let Some(poses) = source.live_poses() else {
            continue;
        };
        let poses: PoseTrack = poses.clone();
        let sim_frame = source.true_poses().len() - 1;
        let labels = source.last_labels().to_vec();
        let frame = pipeline.process(&mut scan, &poses).unwrap();
        frames += 1;
        check_reach(&frame, &cfg.tracking, &mut before, name);
        for t in frame.tracks() {
            let Some(o) = t.last_observation else {
                continue;
            };
            let seg = &frame.segments[o];
            match segment_label(&labels, &seg.point_indices) {
                Some(Label::Static(_)) => static_moving += usize::from(t.moving),
                Some(Label::Person(id)) if t.is_confirmed() => {
                    let since = *first_seen.entry(t.id).or_insert(frame.time_s);
                    if frame.time_s - since >= 1.0 {
                        seen.push((sim_frame, t.id, id, t.moving));
                    }
                }
                _ => {}
            }
        }
    }
    // The people's true speeds over ±5 frames.
    let mut at: HashMap<(u32, usize), [f64; 2]> = HashMap::new();
    for g in source.ground_truth() {
        at.insert((g.id, g.frame), [g.x_m, g.y_m]);
    }
    let speed = |id: u32, f: usize| -> Option<f64> {
        let a = at.get(&(id, f.checked_sub(5)?))?;
        let b = at.get(&(id, f + 5))?;
        Some((b[0] - a[0]).hypot(b[1] - a[1]) * scenario.sensor.rotation_hz / 10.0)
    };
    for (f, _, id, moving) in seen {
        if speed(id, f).is_some_and(|v| v > 0.5) {
            person_frames += 1;
            person_moving += usize::from(moving);
        }
    }
    (frames, static_moving, person_frames, person_moving)
}

#[test]
fn structure_never_moves_and_walkers_do_within_a_second_in_the_scenarios() {
    // Every built-in scenario has walls, parked cars, poles or trees beside walking people.
    for name in ["paper-crossing", "behind-pole", "side-by-side"] {
        let (frames, static_moving, person_frames, person_moving) = run_scenario(name);
        assert!(frames > 100, "{name}: {frames} frames");
        assert_eq!(
            static_moving, 0,
            "{name}: a track on a wall, car, pole or tree was flagged moving"
        );
        assert!(person_frames > 40, "{name}: {person_frames}");
        // A person who walks is flagged moving once the track is a second old.
        assert!(
            person_moving as f64 >= 0.9 * person_frames as f64,
            "{name}: moving in {person_moving} of {person_frames} person track-frames"
        );
    }
}

#[test]
fn no_track_on_kitti_0000_leaves_its_reach() {
    let Some(data) = crate::common::data_file("motion_reach_kitti", "kitti-tracking/velodyne/0000")
    else {
        return;
    };
    let kitti = data.parent().unwrap().parent().unwrap();
    let seq = lidartrack_studies::kitti::Sequence::load(kitti, 0).unwrap();
    let cfg = lidartrack_studies::kitti::segments::kitti_config();
    let poses = PoseTrack::new(seq.poses.clone()).unwrap();
    let n = seq.poses.len() as i64;
    let mut source = lidartrack_studies::kitti::segments::KittiScans::open(kitti, 0, 0..n).unwrap();
    let mut pipeline = Pipeline::new(&cfg).unwrap();
    let mut before = HashMap::new();
    let mut worst = 0.0f64;
    let mut static_tracks = 0;
    while let Some(scan) = source.next_scan() {
        let mut scan = scan.unwrap();
        let frame = pipeline.process(&mut scan, &poses).unwrap();
        worst = worst.max(check_reach(
            &frame,
            &cfg.tracking,
            &mut before,
            "KITTI 0000",
        ));
        static_tracks = static_tracks.max(
            frame
                .tracks()
                .iter()
                .filter(|t| t.motion == MotionState::Static)
                .count(),
        );
    }
    // The check saw tracks that the evidence made static (so bounded by the static speed).
    assert!(static_tracks > 20, "{static_tracks}");
    assert!(worst > 0.1, "the reach was never approached: {worst}");
}
