//! KITTI inputs that cannot be right (issue 32): NaN in `Tr_velo_to_cam`, a detection of
//! negative size, the same `--seq` twice. Each refused, naming the file and line (or the flag),
//! not an internal frame or observation number.

use std::path::Path;

use super::{fails, s};

const CALIB: &str = "P0: 700 0 600 0 0 700 180 0 0 0 1 0
P1: 700 0 600 0 0 700 180 0 0 0 1 0
P2: 700 0 600 0 0 700 180 0 0 0 1 0
P3: 700 0 600 0 0 700 180 0 0 0 1 0
R0_rect: 1 0 0 0 1 0 0 0 1
Tr_velo_to_cam: 0 -1 0 0 0 0 -1 0 1 0 0 0
Tr_imu_to_velo: 1 0 0 0 0 1 0 0 0 0 1 0
";

const DETECTION: &str = "1,500,150,550,250,5.0,1.7,0.6,0.8,0,1.5,10,0,0";

/// A KITTI tracking layout of sequence 0017: three frames, one pedestrian.
fn layout(root: &Path, calib: &str, detections: &str) {
    for d in [
        "calib",
        "oxts",
        "label_02",
        "detection/pointrcnn_Pedestrian",
    ] {
        std::fs::create_dir_all(root.join(d)).unwrap();
    }
    std::fs::write(root.join("calib/0017.txt"), calib).unwrap();
    let oxts = format!("49.0 8.4 100{}\n", " 0".repeat(27)).repeat(3);
    std::fs::write(root.join("oxts/0017.txt"), oxts).unwrap();
    let label = "Pedestrian 0 0 0 500 150 550 250 1.7 0.6 0.8 0 1.5 10 0";
    std::fs::write(
        root.join("label_02/0017.txt"),
        format!("0 1 {label}\n1 1 {label}\n"),
    )
    .unwrap();
    std::fs::write(
        root.join("detection/pointrcnn_Pedestrian/0017.txt"),
        detections,
    )
    .unwrap();
}

fn kitti(data: &Path, out: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "kitti",
        "--data",
        s(data),
        "--seq",
        "0017",
        "--class",
        "Pedestrian",
        "--out",
        s(out),
    ];
    args.extend_from_slice(extra);
    fails(&args, 1)
}

fn detections(h_w_l: &[&str]) -> String {
    h_w_l
        .iter()
        .enumerate()
        .map(|(f, d)| format!("{f},{}\n", DETECTION.replace("1.7,0.6,0.8", d)))
        .collect()
}

#[test]
fn nan_in_the_calibration_is_refused_naming_file_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("kitti");
    let ok = detections(&["1.7,0.6,0.8"; 3]);
    layout(
        &data,
        &CALIB.replace("Tr_velo_to_cam: 0 -1", "Tr_velo_to_cam: 0 nan"),
        &ok,
    );
    let e = kitti(&data, &tmp.path().join("o"), &[]);
    let calib = data.join("calib/0017.txt");
    assert!(
        e.contains(&format!("{}: line 6", s(&calib))) && e.contains("`nan` is not finite"),
        "{e}"
    );
}

#[test]
fn a_detection_of_negative_size_is_refused_naming_file_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("kitti");
    layout(
        &data,
        CALIB,
        &detections(&["1.7,0.6,0.8", "1.7,0.6,0.8", "1.7,-0.6,0.8"]),
    );
    let e = kitti(&data, &tmp.path().join("o"), &[]);
    let file = data.join("detection/pointrcnn_Pedestrian/0017.txt");
    assert!(
        e.contains(&format!("{}: line 3", s(&file))) && e.contains("box w -0.6 is negative"),
        "{e}"
    );
    assert!(!e.contains("source index"), "{e}");
}

#[test]
fn the_same_sequence_twice_is_refused_naming_it() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("kitti");
    layout(&data, CALIB, &detections(&["1.7,0.6,0.8"; 3]));
    let e = kitti(&data, &tmp.path().join("o"), &["--seq", "17"]);
    assert!(e.contains("sequence 0017 is given twice"), "{e}");
    assert!(!e.contains("1700000"), "{e}");
}
