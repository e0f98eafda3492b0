//! End-to-end: the `lidartrack detect` and `features` commands on real and written files.

use std::process::Command;

use crate::common as testing;
use lidartrack::dataset::lidarnet::read_segment_folder;
use lidartrack::dataset::scan_file::read_scan_file;
use lidartrack::detect::{
    DetectionConfig, Detector, FeatureExtractor, Normaliser, DEFAULT_NORMALISER,
};
use lidartrack::formats::pcd;
use lidartrack::types::SensorModel;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_lidartrack"))
}

fn read_i32(path: &std::path::Path) -> Vec<i32> {
    std::fs::read(path)
        .unwrap()
        .chunks_exact(4)
        .map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

#[test]
fn detect_writes_segments_and_labels_in_record_order() {
    let Some(path) = testing::data_file("detect_cli", "pcd/hdl32e/251370668.pcd") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("det");
    let labels = tmp.path().join("labels.i32");
    let st = bin()
        .args(["detect", "--input"])
        .arg(&path)
        .arg("--out")
        .arg(&out)
        .arg("--labels")
        .arg(&labels)
        .status()
        .unwrap();
    assert!(st.success());
    let l = read_i32(&labels);
    assert_eq!(l.len(), 69088);
    let csv = std::fs::read_to_string(out.join("segments.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let unique: std::collections::HashSet<&str> = header.iter().copied().collect();
    assert_eq!(
        unique.len(),
        header.len(),
        "a column name twice: {header:?}"
    );
    assert_eq!(header[1], "num_points");
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    let nseg = rows.len() as i32;
    assert!(nseg > 5);
    assert_eq!(l.iter().copied().max().unwrap(), nseg - 1);
    // The label counts agree with the num_points column.
    for (i, row) in rows.iter().enumerate() {
        let n: usize = row.split(',').nth(1).unwrap().parse().unwrap();
        assert_eq!(l.iter().filter(|&&x| x == i as i32).count(), n);
        assert!(n >= 20);
    }
    // Clusters-only labels equal the library's.
    let st = bin()
        .args(["detect", "--clusters-only", "--input"])
        .arg(&path)
        .arg("--labels")
        .arg(&labels)
        .status()
        .unwrap();
    assert!(st.success());
    let file = read_scan_file(&path, SensorModel::Hdl32e).unwrap();
    let mut det = Detector::new(&DetectionConfig::default()).unwrap();
    assert_eq!(read_i32(&labels), det.cluster_only(&file.scan).unwrap());
}

#[test]
fn kitti_pcd_with_trailing_bytes_reads_exactly_points_records() {
    let Some(path) = testing::data_file("kitti_pcd", "pcd/kitti-drive/0000000000.pcd") else {
        return;
    };
    let c = pcd::read_pcd(&path).unwrap();
    assert_eq!(c.num_records, 119_978);
    assert_eq!(c.points.len(), 119_978);
    // Rings from the HDL-64E table span most of the 64 beams, ordered by elevation.
    let f = read_scan_file(&path, SensorModel::Hdl64e).unwrap();
    let max_ring = f.scan.points.iter().map(|p| p.ring).max().unwrap();
    assert!(f.rings_inferred && max_ring >= 60, "max ring {max_ring}");
    // Written and read back in all three encodings: same points.
    let tmp = tempfile::tempdir().unwrap();
    for enc in [
        pcd::PcdEncoding::Ascii,
        pcd::PcdEncoding::Binary,
        pcd::PcdEncoding::BinaryCompressed,
    ] {
        let p = tmp.path().join("k.pcd");
        pcd::write_pcd(&p, &f.scan.points[..5000], enc).unwrap();
        assert_eq!(
            pcd::read_pcd(&p).unwrap().points,
            f.scan.points[..5000],
            "{enc:?}"
        );
    }
}

#[test]
fn shipped_normaliser_is_what_learning_on_lidarnet_gives() {
    let Some(dir) = testing::data_file("normaliser", "objects/lidarnet") else {
        return;
    };
    let segs = read_segment_folder(&dir, 0.2).unwrap();
    let mut ex = FeatureExtractor::new();
    let f: Vec<_> = segs
        .iter()
        .map(|s| ex.compute(s.points.iter().copied()).features)
        .collect();
    let n = Normaliser::learn(&f).unwrap();
    for k in 0..8 {
        assert!((n.mean[k] - DEFAULT_NORMALISER.mean[k]).abs() <= 1e-9 * n.mean[k].abs());
        assert!((n.std[k] - DEFAULT_NORMALISER.std[k]).abs() <= 1e-9 * n.std[k].abs());
    }
    // The command writes the same into a config file that reads back.
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("lt.toml");
    let st = bin()
        .args(["features", "learn", "--unit-m", "0.2", "--segments"])
        .arg(&dir)
        .arg("--out")
        .arg(&cfg)
        .status()
        .unwrap();
    assert!(st.success());
    let back = lidartrack::config::Config::from_file(&cfg).unwrap();
    assert_eq!(back.detection.normaliser(), n);
}

/// `--sensor` means the same in every command: a flag over the file over the default. Before
/// the shared flag layer, `detect` ignored the configuration's `[sensor] model` (always hdl32e
/// unless the flag was given) while `run` used it.
#[test]
fn detect_takes_the_sensor_from_the_flag_over_the_config_over_the_default() {
    let Some(path) =
        testing::data_file("detect_sensor_precedence", "pcd/kitti-drive/0000000000.pcd")
    else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("kitti.toml");
    std::fs::write(&cfg, "[sensor]\nmodel = \"hdl64e\"\n").unwrap();
    let detect = |extra: &[&str]| {
        let out = bin()
            .args(["detect", "--input"])
            .arg(&path)
            .arg("--labels")
            .arg(tmp.path().join("l.i32"))
            .args(extra)
            .output()
            .unwrap();
        // The summary line is on stderr (stdout stays for data).
        let said = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{said}");
        said
    };
    let c = cfg.to_str().unwrap();
    let d = detect(&[]);
    assert!(d.contains("rings inferred for hdl32e"), "{d}");
    assert!(detect(&["--config", c]).contains("rings inferred for hdl64e"));
    assert!(detect(&["--config", c, "--sensor", "vlp16"]).contains("rings inferred for vlp16"));
}
