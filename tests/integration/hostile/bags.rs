//! ROS 2 bag metadata that disagrees with the bag (issue 32): a metadata version newer than any
//! known (read, with a warning naming the file), a serialization format other than CDR, and a
//! topic whose type in the storage file is not the one `metadata.yaml` gives (refused).

use std::path::Path;

use lidartrack::formats::rosbag::cdr::{self, ByteOrder, Header, PointCloud2, PointField, Time};
use lidartrack::formats::rosbag::{BagWriter, StorageKind};

use super::{fails, s, succeeds};

fn cloud(k: usize) -> Vec<u8> {
    let mut data = Vec::new();
    for i in 0..40 {
        for v in [5.0 + 0.05 * i as f32, 0.1 * k as f32, -1.0] {
            data.extend_from_slice(&v.to_le_bytes());
        }
    }
    let pc = PointCloud2 {
        header: Header {
            stamp: Time::from_secs_f64(k as f64 * 0.1),
            frame_id: "lidar".into(),
        },
        height: 1,
        width: 40,
        fields: ["x", "y", "z"]
            .iter()
            .enumerate()
            .map(|(i, n)| PointField {
                name: n.to_string(),
                offset: 4 * i as u32,
                datatype: 7,
                count: 1,
            })
            .collect(),
        is_bigendian: false,
        point_step: 12,
        row_step: 480,
        data: &data,
        is_dense: true,
    };
    cdr::encode(&pc, ByteOrder::Little).unwrap()
}

/// A bag of three clouds on `/points`, stored (in the `.db3`) as type `stored_type`.
fn bag(dir: &Path, storage: StorageKind, stored_type: &str) {
    let mut w = BagWriter::create(dir, storage).unwrap();
    let t = w.add_topic("/points", stored_type).unwrap();
    for k in 0..3 {
        w.write(t, k as i64 * 100_000_000, &cloud(k)).unwrap();
    }
    w.finish().unwrap();
}

fn edit(path: &Path, from: &str, to: &str) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.contains(from), "{from} not in {text}");
    std::fs::write(path, text.replace(from, to)).unwrap();
}

#[test]
fn a_newer_metadata_version_is_read_with_a_warning() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    bag(&dir, StorageKind::Sqlite, "sensor_msgs/msg/PointCloud2");
    let meta = dir.join("metadata.yaml");
    edit(&meta, "version: 5", "version: 999");
    let out = tmp.path().join("out");
    let (stdout, stderr) = succeeds(&["run", "--input", s(&dir), "--out", s(&out)]);
    assert!(
        stderr.contains(&format!(
            "warning: {}: metadata version 999 is newer than this reader knows",
            s(&meta)
        )),
        "{stderr}"
    );
    assert!(stdout.contains("3 frames"), "{stdout}");
}

#[test]
fn a_serialization_format_other_than_cdr_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    bag(&dir, StorageKind::Sqlite, "sensor_msgs/msg/PointCloud2");
    edit(
        &dir.join("metadata.yaml"),
        "serialization_format: cdr",
        "serialization_format: json",
    );
    let out = tmp.path().join("out");
    let e = fails(&["run", "--input", s(&dir), "--out", s(&out)], 1);
    assert!(
        e.contains(s(&dir)) && e.contains("/points") && e.contains("'json'"),
        "{e}"
    );
}

#[test]
fn a_storage_type_other_than_the_metadata_is_refused() {
    for storage in [StorageKind::Sqlite, StorageKind::Mcap] {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("bag");
        bag(&dir, storage, "sensor_msgs/msg/LaserScan");
        edit(
            &dir.join("metadata.yaml"),
            "type: sensor_msgs/msg/LaserScan",
            "type: sensor_msgs/msg/PointCloud2",
        );
        let out = tmp.path().join("out");
        let e = fails(&["run", "--input", s(&dir), "--out", s(&out)], 1);
        assert!(
            e.contains(
                "topic /points has type sensor_msgs/msg/LaserScan in the storage file but \
                        sensor_msgs/msg/PointCloud2 in metadata.yaml"
            ),
            "{storage:?}: {e}"
        );
        let ext = if storage == StorageKind::Sqlite {
            ".db3"
        } else {
            ".mcap"
        };
        assert!(e.contains(ext), "{storage:?}: {e}");
    }
}
