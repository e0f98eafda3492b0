//! The fast ground filter (counting sort into bins, one scatter pass that also gathers the
//! heights for the ground under the sensor, small sorts per bin) against a plain restatement of the
//! method in its module docs (a comparison sort of each sector's returns by ring and range, a
//! separate median), on the real HDL-32E and KITTI scans: the masks must be identical.

use crate::common as testing;
use lidartrack::dataset::scan_file::read_scan_file;
use lidartrack::detect::ground::{Z0_MIN_RETURNS, Z0_RINGS};
use lidartrack::detect::{DetectionConfig, GroundFilter, GroundParams};
use lidartrack::types::{Point, SensorModel};

/// The method as the module docs state it, with no shortcut.
fn reference(points: &[Point], p: &GroundParams) -> Vec<bool> {
    let lowest = points.iter().map(|q| q.ring).min().unwrap_or(0);
    let highest = points.iter().map(|q| q.ring).max().unwrap_or(0);
    let has_rings = lowest != highest;
    let in_window = |q: &&Point| {
        let rho2 = q.x * q.x + q.y * q.y;
        rho2 < 900.0 && rho2 > 1.0
    };
    // The ring under the sensor: of the `Z0_RINGS` lowest, the lowest with `Z0_MIN_RETURNS`
    // returns, else the one with the most (the smallest of equals).
    let ring_count = |r: u16| points.iter().filter(|q| q.ring == r).count();
    let candidates: Vec<u16> = (0..Z0_RINGS as u16)
        .map(|k| lowest.saturating_add(k))
        .filter(|&r| r <= highest)
        .collect();
    let ground_ring = candidates
        .iter()
        .copied()
        .find(|&r| ring_count(r) >= Z0_MIN_RETURNS)
        .unwrap_or_else(|| {
            let most = candidates.iter().map(|&r| ring_count(r)).max().unwrap_or(0);
            candidates
                .iter()
                .copied()
                .find(|&r| ring_count(r) == most)
                .unwrap_or(lowest)
        });
    let mut near: Vec<f32> = points
        .iter()
        .filter(in_window)
        .filter(|q| !has_rings || q.ring == ground_ring)
        .map(|q| q.z)
        .collect();
    near.sort_by(f32::total_cmp);
    let z0 = if near.is_empty() {
        points.iter().map(|q| q.z).fold(f32::INFINITY, f32::min)
    } else {
        let quantile = if has_rings { 0.5 } else { 0.1 };
        near[((near.len() - 1) as f32 * quantile) as usize]
    };
    let sectors = ((360.0 / p.sector_deg).ceil() as usize).max(1);
    let per_rad = sectors as f32 / std::f32::consts::TAU;
    let mut order: Vec<(usize, u16, f32, usize)> = points
        .iter()
        .enumerate()
        .map(|(i, q)| {
            let s = ((q.azimuth_rad * per_rad) as usize).min(sectors - 1);
            (s, q.ring, (q.x * q.x + q.y * q.y).sqrt(), i)
        })
        .collect();
    order.sort_by(|a, b| {
        (a.0, a.1)
            .cmp(&(b.0, b.1))
            .then(a.2.total_cmp(&b.2))
            .then(a.3.cmp(&b.3))
    });
    let tan_slope = p.max_slope_deg.to_radians().tan() as f32;
    let (tol, cap) = (p.height_tolerance_m as f32, p.slope_run_cap_m as f32);
    let mut ground = vec![false; points.len()];
    let mut sector = usize::MAX;
    let (mut g_rho, mut g_z) = (0.0f32, z0);
    for &(s, _, rho, i) in &order {
        if s != sector {
            sector = s;
            (g_rho, g_z) = (0.0, z0);
        }
        let z = points[i].z;
        if z - g_z <= tol + tan_slope * (rho - g_rho).clamp(0.0, cap) {
            ground[i] = true;
            (g_rho, g_z) = (rho, z);
        }
    }
    ground
}

#[test]
fn ground_mask_equals_the_plain_method_on_real_scans() {
    let params = DetectionConfig::default().ground_params();
    let mut filter = GroundFilter::new();
    let mut mask = vec![];
    for (rel, sensor) in [
        ("pcd/hdl32e/251370668.pcd", SensorModel::Hdl32e),
        ("pcd/hdl32e/251371071.pcd", SensorModel::Hdl32e),
        ("pcd/kitti-drive/0000000000.pcd", SensorModel::Hdl64e),
        ("pcd/kitti-drive/0000000001.pcd", SensorModel::Hdl64e),
        // Five returns 1.1 m below the road fall below the lowest beam's nominal elevation and
        // make a ring of their own: they must not set the ground under the sensor (they once
        // left 72 of 114,969 points as ground).
        ("pcd/kitti-drive/0000000005.pcd", SensorModel::Hdl64e),
    ] {
        let Some(path) = testing::data_file("ground_reference", rel) else {
            return;
        };
        let points = read_scan_file(&path, sensor).unwrap().scan.points;
        // The same filter reused across scans, as in a run.
        filter.classify(&points, &params, &mut mask);
        let want = reference(&points, &params);
        let differ = mask.iter().zip(&want).filter(|(a, b)| a != b).count();
        let ground = want.iter().filter(|g| **g).count();
        assert!(
            ground > points.len() / 5,
            "{rel}: only {ground} ground points"
        );
        assert_eq!(
            differ,
            0,
            "{rel}: {differ} of {} points differ",
            points.len()
        );
    }
}

#[test]
fn every_scan_of_the_kitti_drive_finds_the_road_under_the_sensor() {
    // KITTI's Velodyne sits 1.73 m above the road (the dataset's sensor setup), and on this
    // urban street the road and pavement are a large share of every scan. A wrong ground under
    // the sensor shows as a height far from −1.73 m and a ground share near 0 or 1.
    let mut filter = GroundFilter::new();
    let mut mask = vec![];
    for k in 0..22 {
        let rel = format!("pcd/kitti-drive/{k:010}.pcd");
        let Some(path) = testing::data_file("kitti_drive_ground", &rel) else {
            return;
        };
        let points = read_scan_file(&path, SensorModel::Hdl64e)
            .unwrap()
            .scan
            .points;
        filter.classify(
            &points,
            &DetectionConfig::default().ground_params(),
            &mut mask,
        );
        let z0 = filter.ground_z0_m();
        let share = mask.iter().filter(|g| **g).count() as f64 / points.len() as f64;
        assert!(
            (-2.2..=-1.5).contains(&z0),
            "{rel}: ground under the sensor at {z0} m"
        );
        assert!(
            (0.25..=0.65).contains(&share),
            "{rel}: ground share {share}"
        );
    }
}
