//! The KITTI tracking readers and frame transforms on the real files in
//! `$LIDARTRACK_TEST_DATA/kitti-tracking/`: every format reads completely, the oxts → pose chain
//! agrees with hand computations and with the oxts velocities, and parked cars stay put in the
//! world frame while the vehicle drives past them (a check of calib + oxts + pose together).

use std::path::PathBuf;

use lidartrack::types::wrap_angle;
use lidartrack_studies::kitti::dataset::{self as kt, DetectionClass, Sequence};

fn dir(test: &str) -> Option<PathBuf> {
    crate::common::data_file(test, "kitti-tracking")
}

fn lines(p: PathBuf) -> usize {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .count()
}

#[test]
fn all_four_formats_read_completely() {
    let Some(d) = dir("kitti all formats") else {
        return;
    };
    for seq in [0u32, 2, 3, 4, 5, 7, 9, 11, 17, 20] {
        let name = format!("{seq:04}.txt");
        let s = Sequence::load(&d, seq).unwrap();
        let labels = s.labels.as_ref().unwrap();
        assert_eq!(labels.len(), lines(d.join("label_02").join(&name)));
        assert_eq!(s.poses.len(), lines(d.join("oxts").join(&name)));
        for class in [
            DetectionClass::Pedestrian,
            DetectionClass::Car,
            DetectionClass::Cyclist,
        ] {
            let det = s.detections(&d, class).unwrap();
            let path = d.join(format!("detection/pointrcnn_{}/{name}", class.name()));
            assert_eq!(det.len(), lines(path));
            assert!(det.iter().all(|x| x.class == class));
            // Every detection frame has a pose.
            assert!(
                det.iter().all(|x| s.pose(x.frame).is_ok()),
                "{seq} {class:?}"
            );
        }
        // Labels: every object of a class has an id, DontCare has −1.
        assert!(labels
            .iter()
            .all(|o| (o.class == "DontCare") == (o.track_id == -1)));
        // P2's focal length and the camera 2 baseline offset (KITTI: ~0.06 m left of cam 0).
        let p2 = s.calib.p[2];
        assert!(p2[(0, 0)] > 700.0 && p2[(0, 0)] < 730.0);
        assert!((p2[(0, 3)] / p2[(0, 0)] - 0.06).abs() < 0.01);
    }
    let s = Sequence::load(&d, 0).unwrap();
    let first = &s.labels.as_ref().unwrap()[2];
    assert_eq!(
        (first.frame, first.track_id, first.class.as_str()),
        (0, 0, "Van")
    );
    assert_eq!(first.loc_cam, [-4.552284, 1.858523, 13.410495]);
}

/// Hand check of the first rows of sequence 0000: the IMU starts at the origin; the velodyne
/// sits 0.81 m ahead, 0.32 m right and 0.80 m above it (Tr_imu_velo); the pose heading is the
/// oxts yaw; one frame later the IMU has moved by the latitude/longitude difference on a local
/// tangent plane (north = Δlat·R, east = Δlon·R·cos lat — not the Mercator formula used in
/// the code, but equal to it to well under a millimetre over such a step).
#[test]
fn oxts_to_pose_first_rows_by_hand() {
    let Some(d) = dir("kitti oxts pose") else {
        return;
    };
    let oxts = kt::read_oxts(&d.join("oxts/0000.txt")).unwrap();
    let calib = kt::read_calib(&d.join("calib/0000.txt")).unwrap();
    let imu = kt::imu_poses(&oxts);
    assert!(imu[0].fixed_view::<3, 1>(0, 3).norm() < 1e-9);
    let poses = kt::poses(&oxts, &calib);
    assert_eq!((poses[0].time_s, poses[1].time_s), (0.0, 0.1));
    let yaw0 = oxts[0].yaw_rad();
    assert!((wrap_angle(poses[0].yaw_rad - yaw0)).abs() < 0.01);
    // Lever arm IMU → velodyne in the IMU frame (0.81, −0.32, 0.80), rotated by the yaw.
    let (s, c) = yaw0.sin_cos();
    let (ex, ey) = (0.81 * c + 0.32 * s, 0.81 * s - 0.32 * c);
    assert!((poses[0].x_m - ex).abs() < 0.02 && (poses[0].y_m - ey).abs() < 0.02);
    assert!((poses[0].z_m - 0.80).abs() < 0.03, "{:?}", poses[0]);

    let r = kt::EARTH_RADIUS_M;
    let deg = std::f64::consts::PI / 180.0;
    let north = (oxts[1].lat_deg() - oxts[0].lat_deg()) * deg * r;
    let east = (oxts[1].lon_deg() - oxts[0].lon_deg()) * deg * r * (oxts[0].lat_deg() * deg).cos();
    assert!(
        (imu[1][(0, 3)] - east).abs() < 1e-3,
        "{} vs {east}",
        imu[1][(0, 3)]
    );
    assert!(
        (imu[1][(1, 3)] - north).abs() < 1e-3,
        "{} vs {north}",
        imu[1][(1, 3)]
    );
    assert!((imu[1][(2, 3)] - (oxts[1].alt_m() - oxts[0].alt_m())).abs() < 1e-9);
}

/// The positions agree with the oxts's own velocities (ve, vn: east and north, m/s): per 0.1 s
/// step, the pose displacement has the length and direction of the mean velocity × 0.1 s (the
/// median over the moving steps; single steps scatter because the frames are not exactly
/// 0.1 s apart), and the heading follows the integrated yaw rate wu.
#[test]
fn poses_agree_with_oxts_velocities() {
    let Some(d) = dir("kitti pose vs velocity") else {
        return;
    };
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    for seq in [0u32, 4, 9, 20] {
        let name = format!("{seq:04}.txt");
        let oxts = kt::read_oxts(&d.join("oxts").join(&name)).unwrap();
        let imu = kt::imu_poses(&oxts);
        let (mut ratio, mut angle) = (Vec::new(), Vec::new());
        for k in 0..oxts.len() - 1 {
            let (a, b) = (&oxts[k].values, &oxts[k + 1].values);
            let (ve, vn) = (0.5 * (a[7] + b[7]), 0.5 * (a[6] + b[6]));
            if ve.hypot(vn) < 2.0 {
                continue;
            }
            let dx = imu[k + 1][(0, 3)] - imu[k][(0, 3)];
            let dy = imu[k + 1][(1, 3)] - imu[k][(1, 3)];
            ratio.push(dx.hypot(dy) / (0.1 * ve.hypot(vn)));
            angle.push(wrap_angle(dy.atan2(dx) - vn.atan2(ve)).abs());
        }
        assert!(ratio.len() > 50, "seq {seq}: too few moving steps");
        let (r, a) = (median(ratio), median(angle));
        assert!((r - 1.0).abs() < 0.01, "seq {seq}: step/velocity ratio {r}");
        assert!(a < 0.02, "seq {seq}: step direction off by {a} rad");
        // Heading: integrate wu over the first 5 s (10 Hz samples, so 5 % of the turn).
        let n = 50.min(oxts.len() - 1);
        let mut yaw = oxts[0].yaw_rad();
        for k in 0..n {
            yaw += 0.05 * (oxts[k].wu_radps() + oxts[k + 1].wu_radps());
        }
        let turn = wrap_angle(oxts[n].yaw_rad() - oxts[0].yaw_rad()).abs();
        let yaw_err = wrap_angle(oxts[n].yaw_rad() - yaw).abs();
        assert!(
            yaw_err < 0.01 + 0.05 * turn,
            "seq {seq}: yaw off by {yaw_err} in a {turn} turn"
        );
    }
}

/// Parked cars (chosen by listing the Car tracks whose world positions hardly move) stay within
/// a few decimetres in the world frame while the vehicle drives 17–79 m past them; in the
/// vehicle frame the same boxes move by about as much as the vehicle does.
#[test]
fn parked_cars_stay_put_in_the_world_frame() {
    let Some(d) = dir("kitti static objects") else {
        return;
    };
    // (sequence, track id, max distance from the mean world position in metres)
    for (seq, id, max_spread) in [(0u32, 14i64, 0.35), (2, 1, 0.6), (4, 20, 0.3), (3, 6, 0.15)] {
        let s = Sequence::load(&d, seq).unwrap();
        let obs: Vec<_> = s
            .labels
            .as_ref()
            .unwrap()
            .iter()
            .filter(|o| o.track_id == id)
            .collect();
        assert!(obs.len() >= 20 && obs.iter().all(|o| o.class == "Car"));
        let world: Vec<[f64; 2]> = obs
            .iter()
            .map(|o| kt::cam_to_world(&s.calib, s.pose(o.frame).unwrap(), o.loc_cam).0)
            .collect();
        let velo: Vec<[f64; 3]> = obs
            .iter()
            .map(|o| s.calib.point_cam_to_velo(o.loc_cam))
            .collect();
        let spread = |p: &[[f64; 2]]| {
            let n = p.len() as f64;
            let (mx, my) = (
                p.iter().map(|q| q[0]).sum::<f64>() / n,
                p.iter().map(|q| q[1]).sum::<f64>() / n,
            );
            p.iter()
                .map(|q| ((q[0] - mx).powi(2) + (q[1] - my).powi(2)).sqrt())
                .fold(0.0, f64::max)
        };
        let w = spread(&world);
        let v = spread(&velo.iter().map(|q| [q[0], q[1]]).collect::<Vec<_>>());
        assert!(w < max_spread, "seq {seq} id {id}: world spread {w} m");
        assert!(
            v > 8.0,
            "seq {seq} id {id}: vehicle-frame spread only {v} m"
        );
        // And back: world → camera gives the label again (the planar pose round trip).
        for (o, p) in obs.iter().zip(&world) {
            let z_velo = s.calib.point_cam_to_velo(o.loc_cam)[2];
            let back = kt::world_to_cam(&s.calib, s.pose(o.frame).unwrap(), *p, z_velo);
            for (b, l) in back.iter().zip(&o.loc_cam) {
                assert!((b - l).abs() < 1e-9);
            }
        }
    }
}

/// Projecting the labels' 3D boxes with P2 reproduces their 2D boxes (for objects fully in the
/// image: KITTI's 2D boxes are clipped to the image and drawn by annotators, so a few pixels).
#[test]
fn projected_label_boxes_match_2d_boxes() {
    let Some(d) = dir("kitti box projection") else {
        return;
    };
    let s = Sequence::load(&d, 0).unwrap();
    let mut errs = Vec::new();
    for o in s.labels.as_ref().unwrap() {
        if o.class != "Car" || o.truncated > 0.0 || o.occluded > 0 || o.loc_cam[2] < 5.0 {
            continue;
        }
        let b = s.calib.project_box(o.dims_hwl, o.loc_cam, o.rot_y).unwrap();
        if b[0] < 5.0 || b[2] > 1235.0 || b[3] > 370.0 {
            continue;
        }
        let e = (0..4).map(|k| (b[k] - o.bbox[k]).abs()).fold(0.0, f64::max);
        errs.push(e);
        // alpha from the location agrees with the label's.
        let a = kt::observation_angle(o.loc_cam, o.rot_y);
        assert!(wrap_angle(a - o.alpha).abs() < 0.05, "{a} vs {}", o.alpha);
    }
    errs.sort_by(f64::total_cmp);
    assert!(errs.len() >= 20, "{}", errs.len());
    let median = errs[errs.len() / 2];
    assert!(median < 3.0, "median 2D box error {median} px");
}
