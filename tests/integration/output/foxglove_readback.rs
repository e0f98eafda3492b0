//! The Foxglove MCAP writer checked by an independent reader: the `mcap` Python package with its
//! protobuf decoder (`tests/py/mcap_readback.py`) must find every channel with Foxglove's schema
//! names, decode every message, and see exactly the points, labels and tracks written here.

use std::process::Command;

use crate::common as testing;
use lidartrack::output::foxglove::{FoxgloveFrame, FoxgloveOptions, FoxgloveWriter, TrackBox};
use lidartrack::types::{Point, Pose};

/// Points, labels, tracks and ego pose of one scan.
type Frame = (Vec<Point>, Vec<i32>, Vec<TrackBox>, Pose);

fn frames() -> Vec<Frame> {
    (0..3)
        .map(|k| {
            let points: Vec<Point> = (0..5 + k)
                .map(|i| Point::from_xyz(i as f32 + 0.5, k as f32, 0.0, 1.0))
                .collect();
            let labels: Vec<i32> = (0..points.len())
                .map(|i| if i == 0 { -1 } else { k as i32 })
                .collect();
            let tracks: Vec<TrackBox> = (0..[1, 2, 0][k])
                .map(|j| TrackBox {
                    id: 7 + j as u64,
                    centre_m: [10.0 + j as f64, 2.0, 0.8],
                    size_m: [4.5, 1.8, 1.6],
                    yaw_rad: 0.3,
                    velocity_mps: [3.0, 4.0],
                    trail_m: (0..=k).map(|s| [s as f64, 0.0, 0.0]).collect(),
                    label: if j == 0 { "car".into() } else { String::new() },
                    moving: true,
                    class: lidartrack::classify::SemanticClass::Vehicle,
                })
                .collect();
            let ego = Pose {
                time_s: 1.0 + 0.1 * k as f64,
                x_m: 100.0 + k as f64,
                y_m: 50.0,
                z_m: 0.0,
                yaw_rad: 0.0,
            };
            (points, labels, tracks, ego)
        })
        .collect()
}

#[test]
fn foxglove_mcap_reads_back_in_python() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("out.mcap");
    let mut w = FoxgloveWriter::create(&path, FoxgloveOptions::default()).unwrap();
    for (points, labels, tracks, ego) in &frames() {
        w.write_frame(&FoxgloveFrame {
            time_s: ego.time_s,
            points,
            segment_labels: labels,
            tracks,
            ego: *ego,
        })
        .unwrap();
    }
    // A label list of the wrong length is refused, and nothing is written for it.
    let bad = w.write_frame(&FoxgloveFrame {
        time_s: 2.0,
        points: &frames()[0].0,
        segment_labels: &[1, 2],
        tracks: &[],
        ego: Pose::default(),
    });
    assert!(bad.is_err());
    let counts = w.finish().unwrap();
    assert_eq!(
        (
            counts.point_clouds,
            counts.scene_updates,
            counts.frame_transforms
        ),
        (3, 3, 6)
    );

    let Some(py) = testing::python("foxglove_readback") else {
        return;
    };
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/py/mcap_readback.py");
    let out = Command::new(py).arg(script).arg(&path).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();

    let ch = &v["channels"];
    for (topic, schema, n) in [
        ("/lidartrack/points", "foxglove.PointCloud", 3),
        ("/lidartrack/tracks", "foxglove.SceneUpdate", 3),
        ("/tf", "foxglove.FrameTransform", 6),
    ] {
        assert_eq!(ch[topic]["schema"], schema, "{topic}");
        assert_eq!(ch[topic]["schema_encoding"], "protobuf");
        assert_eq!(ch[topic]["message_encoding"], "protobuf");
        assert_eq!(ch[topic]["count"], n, "{topic}");
        assert_eq!(v["decoded_counts"][topic], n, "{topic}");
    }
    assert_eq!(ch.as_object().unwrap().len(), 3);

    let clouds = v["clouds"].as_array().unwrap();
    for (k, c) in clouds.iter().enumerate() {
        assert_eq!(c["points"], 5 + k);
        assert_eq!(c["frame_id"], "lidar");
        assert_eq!(c["log_time"], 1_000_000_000 + 100_000_000 * k as u64);
        let segs: Vec<i64> = serde_json::from_value(c["segments"].clone()).unwrap();
        assert_eq!(segs[0], -1);
        assert!(segs[1..].iter().all(|&s| s == k as i64));
        assert_eq!(c["x"][2], 2.5);
        let fields: Vec<String> = serde_json::from_value(c["fields"].clone()).unwrap();
        assert_eq!(fields, ["intensity", "segment", "x", "y", "z"]);
    }

    let scenes = v["scenes"].as_array().unwrap();
    let n_entities: Vec<usize> = scenes
        .iter()
        .map(|s| s["entities"].as_array().unwrap().len())
        .collect();
    assert_eq!(n_entities, [1, 2, 0]);
    // Every update clears the previous tracks first (deletion type ALL = 1).
    assert!(scenes
        .iter()
        .all(|s| s["deletions"] == serde_json::json!([1])));
    let e = &scenes[1]["entities"][0];
    assert_eq!(e["id"], "track-7");
    assert_eq!(e["frame_id"], "world");
    assert_eq!(e["cubes"][0], serde_json::json!([10.0, 2.0, 4.5, 1.8, 1.6]));
    assert_eq!(e["texts"][0], "#7 car 5.0 m/s");
    assert_eq!(e["arrows"][0], 5.0);
    assert_eq!(e["lines"][0], 2);
    assert_eq!(scenes[0]["entities"][0]["lines"], serde_json::json!([]));
    assert_eq!(scenes[1]["entities"][1]["texts"][0], "#8 5.0 m/s");

    let tf = v["transforms"].as_array().unwrap();
    assert_eq!(tf[2], serde_json::json!(["world", "vehicle", 101.0, 50.0]));
    assert_eq!(tf[3], serde_json::json!(["vehicle", "lidar", 0.0, 0.0]));
}

/// A second writer into the same path truncates the file (the SDK's own file constructor
/// refused an existing one, so a second `run --mcap` into the same path failed): the file then
/// holds the second writer's messages only, as the `mcap` crate reads them.
#[test]
fn foxglove_writer_truncates_an_existing_mcap() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("again.mcap");
    let frames = frames();
    for n in [3, 1] {
        let mut w = FoxgloveWriter::create(&path, FoxgloveOptions::default()).unwrap();
        for (points, labels, tracks, ego) in &frames[..n] {
            w.write_frame(&FoxgloveFrame {
                time_s: ego.time_s,
                points,
                segment_labels: labels,
                tracks,
                ego: *ego,
            })
            .unwrap();
        }
        w.finish().unwrap();
    }
    let bytes = std::fs::read(&path).unwrap();
    let messages = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap().channel.topic.clone())
        .collect::<Vec<_>>();
    // One frame: two transforms, one cloud, one scene update.
    assert_eq!(messages.len(), 4, "{messages:?}");
}
