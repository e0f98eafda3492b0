//! Cross-checks against independent Python references (`tests/py/`):
//! - scikit-learn `DBSCAN(eps = r, min_samples = N_r + 1)` on real HDL-32E scans: its core points
//!   are exactly our kept points, partitioned into exactly the same clusters;
//! - numpy features on the 715 LiDARNet segments: all eight equal ours to 1e-9 relative.

use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

use crate::common as testing;
use lidartrack::dataset::lidarnet::read_segment_folder;
use lidartrack::dataset::scan_file::read_scan_file;
use lidartrack::detect::{DetectionConfig, Detector, FeatureExtractor};
use lidartrack::types::SensorModel;

fn script(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/py")
        .join(name)
}

fn read_i32(path: &Path) -> Vec<i32> {
    std::fs::read(path)
        .unwrap()
        .chunks_exact(4)
        .map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

/// Same partition: a bijection between the two label sets over points labelled ≥ 0, and the
/// same set of labelled points.
fn assert_same_partition(ours: &[i32], theirs: &[i32], what: &str) {
    assert_eq!(ours.len(), theirs.len());
    let mut fwd: HashMap<i32, i32> = HashMap::new();
    let mut back: HashMap<i32, i32> = HashMap::new();
    for (i, (&a, &b)) in ours.iter().zip(theirs).enumerate() {
        assert_eq!(
            a >= 0,
            b >= 0,
            "{what}: point {i} kept by one side only ({a} vs {b})"
        );
        if a < 0 {
            continue;
        }
        assert_eq!(
            *fwd.entry(a).or_insert(b),
            b,
            "{what}: our cluster {a} is split"
        );
        assert_eq!(
            *back.entry(b).or_insert(a),
            a,
            "{what}: their cluster {b} is split"
        );
    }
    assert!(fwd.len() > 10, "{what}: only {} clusters", fwd.len());
}

#[test]
fn core_partition_equals_sklearn_dbscan_on_real_hdl32e_scans() {
    let test = "core_partition_equals_sklearn_dbscan";
    let (Some(dir), Some(py)) = (testing::data_dir(test), testing::python(test)) else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let cfg = DetectionConfig::default();
    let mut det = Detector::new(&cfg).unwrap();
    // One whole scan, and the other cut to 12 m around the sensor (keeps the suite quick).
    for (name, crop_m) in [("251370668.pcd", f32::INFINITY), ("251371071.pcd", 12.0)] {
        let mut file =
            read_scan_file(&dir.join("pcd/hdl32e").join(name), SensorModel::Hdl32e).unwrap();
        file.scan
            .points
            .retain(|p| p.x.abs() < crop_m && p.y.abs() < crop_m);
        let mut bytes = vec![];
        for p in &file.scan.points {
            for v in [p.x, p.y, p.z] {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
        let pts = tmp.path().join("pts.f32");
        let out = tmp.path().join("labels.i32");
        std::fs::write(&pts, bytes).unwrap();
        let status = Command::new(&py)
            .arg(script("dbscan_ref.py"))
            .arg(&pts)
            .arg(cfg.radius_m.to_string())
            .arg((cfg.min_neighbours + 1).to_string())
            .arg(&out)
            .status()
            .expect("running python");
        assert!(status.success(), "dbscan_ref.py failed");
        let theirs = read_i32(&out);
        let ours = det.cluster_only(&file.scan).unwrap().to_vec();
        assert_same_partition(&ours, &theirs, name);
        eprintln!(
            "{name}: {} points, {} kept, partitions equal",
            ours.len(),
            ours.iter().filter(|l| **l >= 0).count()
        );
    }
}

#[test]
fn features_equal_numpy_on_lidarnet_segments() {
    let test = "features_equal_numpy_on_lidarnet_segments";
    let (Some(dir), Some(py)) = (testing::data_dir(test), testing::python(test)) else {
        return;
    };
    let root = dir.join("objects/lidarnet");
    let unit_m = 0.2;
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("features.csv");
    let status = Command::new(&py)
        .arg(script("features_ref.py"))
        .arg(&root)
        .arg(unit_m.to_string())
        .arg(&out)
        .status()
        .expect("running python");
    assert!(status.success(), "features_ref.py failed");
    let text = std::fs::read_to_string(&out).unwrap();
    let theirs: HashMap<String, Vec<f64>> = text
        .lines()
        .map(|l| {
            let mut it = l.split(',');
            let path = it.next().unwrap().to_string();
            (path, it.map(|v| v.parse().unwrap()).collect())
        })
        .collect();
    let segs = read_segment_folder(&root, unit_m).unwrap();
    assert_eq!(segs.len(), 715);
    assert_eq!(theirs.len(), 715);
    let mut ex = FeatureExtractor::new();
    let mut worst = 0.0f64;
    for s in &segs {
        let ours = ex.compute(s.points.iter().copied()).features;
        let want = &theirs[&s.path.display().to_string()];
        for k in 0..8 {
            let rel = (ours[k] - want[k]).abs() / want[k].abs().max(f64::MIN_POSITIVE);
            worst = worst.max(rel);
            assert!(
                rel <= 1e-9,
                "{}: f{} ours {} numpy {} (relative {rel:e})",
                s.path.display(),
                k + 1,
                ours[k],
                want[k]
            );
        }
    }
    eprintln!("715 segments, worst relative difference {worst:e}");
}
