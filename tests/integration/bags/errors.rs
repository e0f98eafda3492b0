//! Bad bags: each failure gives an error naming the bag (or file), the topic and the message
//! index; corrupt messages inside an otherwise good bag are skipped, counted, and the rest read.
//! Corrupted copies are made in a temporary folder; the shared data is never written.

use std::path::Path;

use crate::common as testing;
use lidartrack::formats::rosbag::cdr::{self, ByteOrder, Header, PointCloud2, PointField, Time};
use lidartrack::formats::rosbag::{Bag, BagWriter, StorageKind};
use lidartrack::source::ScanSource;
use lidartrack::types::SensorModel;

fn cloud_bytes(k: usize, with_z: bool) -> Vec<u8> {
    let mut data = Vec::new();
    for i in 0..4 {
        for v in [k as f32, i as f32, 1.0] {
            data.extend_from_slice(&v.to_le_bytes());
        }
    }
    let names: &[&str] = if with_z {
        &["x", "y", "z"]
    } else {
        &["x", "y", "w"]
    };
    let pc = PointCloud2 {
        header: Header {
            stamp: Time::from_secs_f64(k as f64 * 0.1),
            frame_id: "lidar".into(),
        },
        height: 1,
        width: 4,
        fields: names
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
        row_step: 48,
        data: &data,
        is_dense: true,
    };
    cdr::encode(&pc, ByteOrder::Little).unwrap()
}

/// A bag of `n` clouds; `bad(k)` replaces message k by garbage, `no_z(k)` drops its z field.
fn make_bag(
    dir: &Path,
    storage: StorageKind,
    n: usize,
    bad: impl Fn(usize) -> bool,
    no_z: impl Fn(usize) -> bool,
) {
    let mut w = BagWriter::create(dir, storage).unwrap();
    let t = w
        .add_topic("/points", "sensor_msgs/msg/PointCloud2")
        .unwrap();
    let o = w.add_topic("/odom", "nav_msgs/msg/Odometry").unwrap();
    for k in 0..n {
        let mut msg = cloud_bytes(k, !no_z(k));
        if bad(k) {
            // Keep the header, break a length field: the message no longer decodes.
            msg.truncate(30);
        }
        w.write(t, k as i64 * 100_000_000, &msg).unwrap();
    }
    w.write(o, 0, &[0, 1, 0, 0]).unwrap();
    w.finish().unwrap();
}

fn err_text<T>(r: Option<lidartrack::Result<T>>) -> String {
    match r {
        Some(Err(e)) => e.to_string(),
        Some(Ok(_)) => panic!("expected an error, got a value"),
        None => panic!("expected an error, got the end"),
    }
}

#[test]
fn missing_and_corrupt_metadata() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    make_bag(&dir, StorageKind::Sqlite, 2, |_| false, |_| false);
    let meta = dir.join("metadata.yaml");
    let good = std::fs::read_to_string(&meta).unwrap();

    std::fs::remove_file(&meta).unwrap();
    let e = Bag::open(&dir).unwrap_err().to_string();
    assert!(
        e.contains("metadata.yaml") && e.contains(&*dir.to_string_lossy()),
        "{e}"
    );

    std::fs::write(
        &meta,
        good.replace("topics_with_message_count:", "topics_with_message_count: ["),
    )
    .unwrap();
    let e = Bag::open(&dir).unwrap_err().to_string();
    assert!(
        e.contains("metadata.yaml") && e.contains("line") && e.contains("corrupt"),
        "{e}"
    );

    std::fs::write(&meta, good.replace("sqlite3", "rocksdb")).unwrap();
    let e = Bag::open(&dir).unwrap_err().to_string();
    assert!(e.contains("rocksdb"), "{e}");

    let e = Bag::open(tmp.path().join("nope")).unwrap_err().to_string();
    assert!(e.contains("nope"), "{e}");
}

#[test]
fn unknown_type_and_missing_xyz_name_topic_and_index() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    make_bag(&dir, StorageKind::Mcap, 5, |_| false, |k| k == 3);
    let bag = Bag::open(&dir).unwrap();

    let e = bag
        .point_clouds("/odom", SensorModel::Unknown)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("/odom") && e.contains("nav_msgs/msg/Odometry") && e.contains("bag"),
        "{e}"
    );
    let e = bag
        .point_clouds("/nothere", SensorModel::Unknown)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("/nothere") && e.contains("/points"), "{e}");
    let e = bag.velodyne_scans("/points").err().unwrap().to_string();
    assert!(e.contains("VelodyneScan"), "{e}");

    let mut src = bag.point_clouds("/points", SensorModel::Unknown).unwrap();
    for _ in 0..3 {
        assert_eq!(src.next_scan().unwrap().unwrap().points.len(), 4);
    }
    let e = err_text(src.next_scan());
    assert!(
        e.contains("topic /points: message 3") && e.contains("no 'z' field"),
        "{e}"
    );
    assert!(e.contains(&*dir.to_string_lossy()), "{e}");
}

#[test]
fn corrupt_messages_are_skipped_and_counted() {
    for storage in [StorageKind::Sqlite, StorageKind::Mcap] {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("bag");
        make_bag(&dir, storage, 40, |k| k % 10 == 3, |_| false);
        let bag = Bag::open(&dir).unwrap();
        let mut src = bag.point_clouds("/points", SensorModel::Unknown).unwrap();
        let mut xs = Vec::new();
        while let Some(scan) = src.next_scan() {
            xs.push(scan.unwrap().points[0].x as usize);
        }
        let expected: Vec<usize> = (0..40).filter(|k| k % 10 != 3).collect();
        assert_eq!(xs, expected, "{storage:?}");
        assert_eq!(src.skipped().total(), 4);
        let reason = src.last_skip_reason().unwrap();
        assert!(reason.contains("message 33"), "{reason}");
    }
}

#[test]
fn truncated_mcap_storage() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    make_bag(&dir, StorageKind::Mcap, 20, |_| false, |_| false);
    let file = dir.join("bag_0.mcap");
    let bytes = std::fs::read(&file).unwrap();
    // Cut inside the data: the small bag is a single chunk, so no message survives.
    std::fs::write(&file, &bytes[..bytes.len() / 3]).unwrap();
    let bag = Bag::open(&dir).unwrap();
    let mut src = bag.point_clouds("/points", SensorModel::Unknown).unwrap();
    let mut n = 0;
    let e = loop {
        match src.next_scan() {
            Some(Ok(_)) => n += 1,
            Some(Err(e)) => break e.to_string(),
            None => panic!("truncation not reported after {n} scans"),
        }
    };
    assert!(n < 20, "{n}");
    assert!(
        e.contains("topic /points")
            && e.contains(&format!("message {n}"))
            && e.contains("bag_0.mcap"),
        "{e}"
    );
    assert!(e.contains("truncated"), "{e}");
}

#[test]
fn truncated_db3_storage_of_real_bag() {
    let Some(src_dir) = testing::data_file("truncated_db3", "ros2bag/vlp16/1673400471837873222")
    else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("vlp16");
    std::fs::create_dir(&dir).unwrap();
    std::fs::copy(src_dir.join("metadata.yaml"), dir.join("metadata.yaml")).unwrap();
    let db = std::fs::read(src_dir.join("1673400471837873222_0.db3")).unwrap();
    std::fs::write(dir.join("1673400471837873222_0.db3"), &db[..db.len() / 2]).unwrap();
    let bag = Bag::open(&dir).unwrap();
    let mut reader = bag.velodyne_scans("/velodyne_packets").unwrap();
    let mut n = 0;
    let e = loop {
        match reader.next() {
            Some(Ok(_)) => n += 1,
            Some(Err(e)) => break e.to_string(),
            None => panic!("truncation not reported after {n} messages"),
        }
    };
    assert!(
        e.contains("topic /velodyne_packets") && e.contains("message") && e.contains(".db3"),
        "{e}"
    );
    // The query's start key is no timestamp to show a user.
    assert!(!e.contains(&i64::MIN.to_string()), "{e}");
}
