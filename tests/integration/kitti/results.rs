//! KITTI results writer round trips through kitti-score's `kitti_to_bev.py` (the reader of
//! issue 8's scoring rule): real labels written as results, and labels taken to the world frame
//! and written back from there (the path a tracker's output takes), give kitti_to_bev the same
//! bird's-eye-view rows as the labels themselves.

use std::path::{Path, PathBuf};
use std::process::Command;

use lidartrack::eval;
use lidartrack::types::wrap_angle;
use lidartrack_studies::kitti;
use lidartrack_studies::kitti::dataset::{self as kt, KittiObject, Sequence};
use lidartrack_studies::kitti::results::{self, WorldBox};

fn tools(test: &str) -> Option<(PathBuf, PathBuf, PathBuf)> {
    let data = crate::common::data_file(test, "kitti-tracking")?;
    let py = crate::common::python(test)?;
    let script = data.join("../../tools/kitti-score/kitti_to_bev.py");
    assert!(script.exists(), "{} is missing", script.display());
    Some((data, py, script))
}

fn bev(py: &Path, script: &Path, kind: &str, class: &str, input: &Path, out: &Path) -> String {
    let o = Command::new(py)
        .arg(script)
        .args([kind, "--class", class])
        .arg(input)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read_to_string(out).unwrap()
}

fn of_class(labels: &[KittiObject], classes: &[&str]) -> Vec<KittiObject> {
    labels
        .iter()
        .filter(|o| classes.contains(&o.class.as_str()))
        .cloned()
        .collect::<Vec<_>>()
}

#[test]
fn labels_written_as_results_read_back_by_kitti_to_bev() {
    let Some((data, py, script)) = tools("kitti_results labels round trip") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let labels_path = data.join("label_02/0000.txt");
    let labels = kt::read_labels(&labels_path).unwrap();
    let mut objs = of_class(&labels, &["Car", "Pedestrian", "Cyclist"]);
    for (k, o) in objs.iter_mut().enumerate() {
        o.score = Some(k as f64 * 0.01);
    }
    let res = dir.path().join("data/0000.txt");
    results::write_results(&res, &objs).unwrap();
    for class in ["Car", "Pedestrian"] {
        let want = bev(
            &py,
            &script,
            "gt",
            class,
            &labels_path,
            &dir.path().join("g.csv"),
        );
        let got = bev(&py, &script, "trk", class, &res, &dir.path().join("t.csv"));
        assert!(want.lines().count() > 10, "{class}");
        assert_eq!(got, want, "{class}");
    }
}

#[test]
fn world_frame_boxes_written_as_results_match_the_labels() {
    let Some((data, py, script)) = tools("kitti_results world round trip") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let s = Sequence::load(&data, 20).unwrap();
    let labels = of_class(s.labels.as_ref().unwrap(), &["Car"]);
    let mut out = Vec::new();
    let mut alpha_err: Vec<f64> = Vec::new();
    for o in &labels {
        let pose = s.pose(o.frame).unwrap();
        let (xy, z_velo) = kt::cam_to_world(&s.calib, pose, o.loc_cam);
        let b = WorldBox {
            xy_world_m: xy,
            z_velo_m: z_velo,
            dims_hwl: o.dims_hwl,
            heading_world_rad: kt::rot_y_to_velo_yaw(o.rot_y) + pose.yaw_rad,
        };
        let r = results::object_from_world(&s.calib, pose, o.frame, o.track_id, "Car", &b, 1.0);
        for (a, b) in r.loc_cam.iter().zip(&o.loc_cam) {
            assert!((a - b).abs() < 1e-9);
        }
        assert!(wrap_angle(r.rot_y - o.rot_y).abs() < 1e-9);
        alpha_err.push(wrap_angle(r.alpha - o.alpha).abs());
        out.push(r);
    }
    // KITTI's alpha is rot_y − atan2(x, z) up to annotation rounding (worst: a car 1.5 m ahead).
    alpha_err.sort_by(f64::total_cmp);
    assert!(alpha_err[alpha_err.len() / 2] < 0.005 && alpha_err[alpha_err.len() - 1] < 0.1);
    let res = dir.path().join("0020.txt");
    results::write_results(&res, &out).unwrap();
    let labels_path = data.join("label_02/0020.txt");
    let want = bev(
        &py,
        &script,
        "gt",
        "Car",
        &labels_path,
        &dir.path().join("g.csv"),
    );
    let got = bev(&py, &script, "trk", "Car", &res, &dir.path().join("t.csv"));
    assert_eq!(got.lines().count(), want.lines().count());
    for (a, b) in got.lines().zip(want.lines()).skip(1) {
        let a: Vec<f64> = a.split(',').map(|v| v.parse().unwrap()).collect();
        let b: Vec<f64> = b.split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!((a[0], a[1]), (b[0], b[1]));
        assert!(
            (a[2] - b[2]).abs() < 2e-6 && (a[3] - b[3]).abs() < 2e-6,
            "{a:?} {b:?}"
        );
    }
}

/// `kitti::score::bev_rows` gives the rows kitti_to_bev.py writes (single file and `--concat`).
#[test]
fn bev_rows_equal_kitti_to_bev() {
    let Some((data, py, script)) = tools("kitti_results bev rows") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    for (seq, class) in [
        (17u32, kt::DetectionClass::Pedestrian),
        (5, kt::DetectionClass::Car),
    ] {
        let p = data.join(format!("label_02/{seq:04}.txt"));
        let labels = kt::read_labels(&p).unwrap();
        let out = dir.path().join("b.csv");
        bev(&py, &script, "gt", class.name(), &p, &out);
        let want = eval::csv::read_rows(&out).unwrap();
        assert!(want.len() > 100);
        let got = kitti::score::bev_rows(&labels, class, None);
        assert_eq!(got.len(), want.len());
        for (a, b) in got.iter().zip(&want) {
            assert_eq!((a.frame, a.id), (b.frame, b.id));
            assert!((a.x_m - b.x_m).abs() < 1e-6 && (a.y_m - b.y_m).abs() < 1e-6);
        }
        let o = Command::new(&py)
            .arg(&script)
            .args(["gt", "--class", class.name(), "--concat"])
            .arg(&p)
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success());
        let want = eval::csv::read_rows(&out).unwrap();
        let got = kitti::score::bev_rows(&labels, class, Some(seq));
        assert_eq!(
            got.iter().map(|r| (r.frame, r.id)).collect::<Vec<_>>(),
            want.iter().map(|r| (r.frame, r.id)).collect::<Vec<_>>()
        );
    }
}
