//! `lidartrack run` on the real data in `LIDARTRACK_TEST_DATA` (skipped without it): the KITTI
//! folder sequence (22 PCD scans, no poses), the two ROS 2 bags (VelodyneScan topics, no pose
//! topic) and the HDL-32E capture with GPS. Each must finish without error, say which poses it
//! used, and produce confirmed tracks.

use std::path::Path;
use std::process::Command;

use crate::common as testing;

/// Runs `lidartrack run --input INPUT ARGS --out TMP`; returns (stdout+stderr, track rows).
fn run(input: &Path, args: &[&str]) -> (String, usize) {
    let tmp = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_lidartrack"))
        .arg("run")
        .arg("--input")
        .arg(input)
        .args(args)
        .arg("--out")
        .arg(tmp.path())
        .output()
        .unwrap();
    let log =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{}: {log}", input.display());
    let csv = std::fs::read_to_string(tmp.path().join("tracks.csv")).unwrap();
    (log, csv.lines().count() - 1)
}

#[test]
fn run_on_the_kitti_folder_sequence() {
    let Some(dir) = testing::data_file("run_kitti", "pcd/kitti-drive") else {
        return;
    };
    let (log, rows) = run(&dir, &["--rate", "10", "--sensor", "hdl64e"]);
    assert!(log.contains("22 frames"), "{log}");
    assert!(
        log.contains("no ego poses given"),
        "identity warning missing: {log}"
    );
    assert!(rows > 0, "{log}");
}

#[test]
fn run_on_the_ros2_bags() {
    for (rel, topic, frames) in [
        ("ros2bag/vlp16/1673400471837873222", "/velodyne_packets", 5),
        (
            "ros2bag/vlp32/1713492677464078412",
            "/sensing/lidar/front/velodyne_packets",
            6,
        ),
    ] {
        let Some(dir) = testing::data_file("run_ros2bag", rel) else {
            return;
        };
        let (log, rows) = run(&dir, &["--topic", topic]);
        assert!(log.contains(&format!("{frames} frames")), "{rel}: {log}");
        assert!(log.contains("no ego pose in the bag"), "{rel}: {log}");
        assert!(rows > 0, "{rel}: {log}");
    }
}

#[test]
fn run_on_the_hdl32e_capture_uses_its_gps() {
    let Some(pcap) = testing::data_file("run_capture", "velodyne/hdl32e_drive.pcap") else {
        return;
    };
    let (log, rows) = run(&pcap, &[]);
    assert!(log.contains("GPRMC fixes of the capture"), "{log}");
    assert!(!log.contains("no ego poses given"), "{log}");
    assert!(rows > 0, "{log}");
}
