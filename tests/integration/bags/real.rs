//! The real rosbag2 SQLite bags from Nebula's test resources: topics, counts, and the raw
//! VelodyneScan packets, checked against the Velodyne packet format (12 blocks each starting with
//! the 0xFFEE flag, the factory bytes naming return mode and product) — a wrong CDR alignment
//! or packet size would shift every one of these.

use crate::common as testing;
use lidartrack::formats::rosbag::{Bag, StorageKind, VELODYNE_SCAN};
use lidartrack::sensor::velodyne::DecodeOptions;
use lidartrack::types::SensorModel;

fn check_bag(
    rel: &str,
    topic: &str,
    messages: usize,
    return_mode: u8,
    product: u8,
    model: SensorModel,
) {
    let Some(dir) = testing::data_file("rosbag_real", rel) else {
        return;
    };
    let bag = Bag::open(&dir).unwrap();
    assert_eq!(bag.metadata().storage, StorageKind::Sqlite);
    assert_eq!(bag.topics().len(), 1);
    assert_eq!(bag.topics()[0].name, topic);
    assert_eq!(bag.topics()[0].type_name, VELODYNE_SCAN);
    assert_eq!(bag.count_messages().unwrap(), vec![messages as u64]);
    assert_eq!(bag.default_lidar_topic().unwrap().name, topic);

    let mut reader = bag.velodyne_scans(topic).unwrap();
    let mut n = 0;
    let mut last_stamp = 0.0;
    for msg in reader.by_ref() {
        let msg = msg.unwrap();
        assert_eq!(msg.index, n as u64);
        assert!(msg.num_packets() > 50, "{}", msg.num_packets());
        // The message stamp is within a scan period of the storage time.
        assert!(
            (msg.stamp_s - msg.log_time_s).abs() < 0.2,
            "{} {}",
            msg.stamp_s,
            msg.log_time_s
        );
        for (stamp_s, p) in msg.packets() {
            for block in 0..12 {
                assert_eq!(
                    &p[block * 100..block * 100 + 2],
                    &[0xFF, 0xEE],
                    "block {block}"
                );
            }
            assert_eq!((p[1204], p[1205]), (return_mode, product));
            assert!(stamp_s >= last_stamp - 1e-3, "packet stamps go back");
            assert!((stamp_s - msg.stamp_s).abs() < 0.2);
            last_stamp = stamp_s;
        }
        n += 1;
    }
    assert_eq!(n, messages);
    assert_eq!(reader.skipped().total(), 0);

    // Through the generic entry point: the only LiDAR topic, decoded into scans of the model
    // the product byte names.
    let mut src = bag
        .scan_source(None, SensorModel::Unknown, DecodeOptions::default())
        .unwrap();
    let mut scans = 0;
    while let Some(scan) = src.next_scan() {
        let scan = scan.unwrap();
        assert_eq!(scan.sensor, model);
        assert!(scan
            .points
            .iter()
            .all(|p| (p.ring as usize) < model.num_lasers().unwrap()));
        scans += 1;
    }
    assert!(scans >= messages, "{scans} scans from {messages} messages");
}

#[test]
fn vlp16_dual_return_bag() {
    // 0x39 = dual return, 0x22 = VLP-16.
    check_bag(
        "ros2bag/vlp16/1673400471837873222",
        "/velodyne_packets",
        4,
        0x39,
        0x22,
        SensorModel::Vlp16,
    );
}

#[test]
fn vlp32c_strongest_return_bag() {
    // 0x37 = strongest return, 0x28 = VLP-32C.
    check_bag(
        "ros2bag/vlp32/1713492677464078412",
        "/sensing/lidar/front/velodyne_packets",
        5,
        0x37,
        0x28,
        SensorModel::Vlp32c,
    );
}
