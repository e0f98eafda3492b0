//! The HDL-64E on KITTI tracking 0000's raw scans (issue 18): rings come from KITTI's
//! laser-by-laser point order on every scan, each ring's returns sit at their laser's
//! elevation, and the segments of the two moving objects (van 0, cyclist 1) span many rings.

use lidartrack::config::Config;
use lidartrack::detect::Detector;
use lidartrack::formats::kitti_bin;
use lidartrack::sensor::rings::{infer_rings_how, RingSource, HDL64E_KITTI_ELEVATIONS_DEG};
use lidartrack::types::{Scan, SensorModel};

#[test]
fn kitti_0000_rings_from_point_order_on_every_scan() {
    let Some(dir) = crate::common::data_file("kitti_hdl64e_rings", "kitti-tracking/velodyne/0000")
    else {
        return;
    };
    let mut runs_seen = Vec::new();
    for frame in 0..154 {
        let path = dir.join(format!("{frame:06}.bin"));
        let mut points = kitti_bin::read(&path).unwrap();
        let how = infer_rings_how(&mut points, SensorModel::Hdl64e);
        let Some(RingSource::PointOrder { runs }) = how else {
            panic!(
                "{}: rings not from the point order: {how:?}",
                path.display()
            );
        };
        runs_seen.push(runs);
        // Each ring's mean elevation lies within 1° of its laser's (the point-order check's
        // own bound is a mean of 1°), and the rings are ordered by elevation.
        let mut sum = [0.0f64; 64];
        let mut n = [0usize; 64];
        for p in &points {
            let e = f64::from(p.z).atan2(f64::from(p.x).hypot(f64::from(p.y)));
            sum[p.ring as usize] += e.to_degrees();
            n[p.ring as usize] += 1;
        }
        let means: Vec<(usize, f64)> = (0..64)
            .filter(|&r| n[r] >= 8)
            .map(|r| (r, sum[r] / n[r] as f64))
            .collect();
        for &(r, m) in &means {
            assert!(
                (m - HDL64E_KITTI_ELEVATIONS_DEG[r]).abs() < 1.0,
                "frame {frame} ring {r}: mean elevation {m:.2}°, laser {:.2}°",
                HDL64E_KITTI_ELEVATIONS_DEG[r]
            );
        }
    }
    // Every whole scan has its 64 lasers; the last scan of the sequence stops after 53.
    assert!(runs_seen[..153].iter().all(|&r| r == 64), "{runs_seen:?}");
    assert_eq!(runs_seen[153], 53);
}

#[test]
fn kitti_0000_moving_objects_span_many_rings() {
    let Some(dir) = crate::common::data_file("kitti_hdl64e_layers", "kitti-tracking/velodyne/0000")
    else {
        return;
    };
    // Frame 10: the cyclist about 7 m ahead, the van about 17 m (label_02/0000.txt).
    let mut points = kitti_bin::read(&dir.join("000010.bin")).unwrap();
    infer_rings_how(&mut points, SensorModel::Hdl64e).unwrap();
    let mut cfg = Config::default();
    cfg.sensor.model = SensorModel::Hdl64e;
    let mut det = Detector::new(&cfg.detection).unwrap();
    let scan = Scan {
        timestamp_s: 1.0,
        sensor: SensorModel::Hdl64e,
        points,
        partial: false,
    };
    let segs = det.detect(&scan).unwrap();
    // Label centres of frame 10 in the velodyne frame, within 2 m (camera → velodyne by
    // hand from the label rows, KITTI's velodyne sits 0.27 m behind the camera: x ≈ z_cam +
    // 0.27, y ≈ −x_cam). A 1.7 m cyclist at 6 m spans about 15° of elevation, a 2 m van at
    // 15 m about 7°: tens of rings at the HDL-64E's 1/3–1/2° steps.
    // The van's segment centroid lies on the faces the sensor sees, 1.5 m from its centre.
    for (what, x, y, min_layers) in [("cyclist", 6.3, -2.0, 20), ("van", 15.4, 5.5, 12)] {
        let s = segs
            .iter()
            .find(|s| (s.centroid_m[0] - x).hypot(s.centroid_m[1] - y) < 2.0)
            .unwrap_or_else(|| panic!("no segment at the {what}"));
        assert!(
            s.num_layers >= min_layers,
            "{what}: {} layers, {} points",
            s.num_layers,
            s.point_indices.len()
        );
    }
}
