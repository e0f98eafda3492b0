//! Rings of a sensor without a beam table (`--sensor auto` / `unknown`), from the scan alone
//! (`sensor::rings`, way 3), against the rings the real data carry: the Velodyne decoder's
//! (the firing order gives every point its laser) for the HDL-32E and VLP-16 captures, and the
//! KITTI point order read with the HDL-64E's table for KITTI's scans.

use lidartrack::formats::kitti_bin;
use lidartrack::sensor::pcap::{CaptureFilter, CaptureSource};
use lidartrack::sensor::rings::{infer_rings_how, RingSource};
use lidartrack::sensor::velodyne::DecodeOptions;
use lidartrack::source::ScanSource;
use lidartrack::types::{Point, SensorModel};

/// The share of points whose ring, inferred with the table hidden, is the one they carry.
fn agreement(points: &[Point]) -> (f64, Option<RingSource>) {
    let mut hidden: Vec<Point> = points.to_vec();
    for p in &mut hidden {
        p.ring = 0;
    }
    let how = infer_rings_how(&mut hidden, SensorModel::Unknown);
    let same = hidden
        .iter()
        .zip(points)
        .filter(|(a, b)| a.ring == b.ring)
        .count();
    (same as f64 / points.len().max(1) as f64, how)
}

#[test]
fn velodyne_captures_rings_come_back_from_the_elevations() {
    for (file, lasers) in [
        ("velodyne/hdl32e_drive.pcap", 32),
        ("velodyne/vlp16_indoor.pcap", 16),
    ] {
        let Some(path) = crate::common::data_file("rings_unknown", file) else {
            return;
        };
        let mut src =
            CaptureSource::open(&path, DecodeOptions::default(), CaptureFilter::default()).unwrap();
        let mut scans = 0;
        while let Some(scan) = src.next_scan() {
            let scan = scan.unwrap();
            // The VLP-16 capture holds about one revolution, cut in two: partial scans count.
            if scan.points.len() < 1000 {
                continue;
            }
            scans += 1;
            // Every point is compared, also the near ones the clustering leaves out (they get
            // the nearest beam).
            let (share, how) = agreement(&scan.points);
            // A beam that returned (almost) nothing cannot be seen: the HDL-32E's two top
            // beams look at the sky of the drive.
            assert!(
                matches!(how, Some(RingSource::Clusters { rings, .. })
                    if rings <= lasers && rings + 4 >= lasers),
                "{file}: {how:?}"
            );
            assert!(share > 0.998, "{file}: {:.4} of the rings", share);
        }
        assert!(scans >= 1, "{file}: no scan");
    }
}

#[test]
fn kitti_scans_rings_come_back_from_the_point_order_without_the_table() {
    let Some(dir) = crate::common::data_file("rings_unknown_kitti", "kitti-tracking/velodyne/0000")
    else {
        return;
    };
    for frame in [0, 50, 100, 153] {
        let path = dir.join(format!("{frame:06}.bin"));
        let mut with_table = kitti_bin::read(&path).unwrap();
        let how = infer_rings_how(&mut with_table, SensorModel::Hdl64e);
        assert!(
            matches!(how, Some(RingSource::PointOrder { .. })),
            "{how:?}"
        );
        let mut hidden = with_table.clone();
        for p in &mut hidden {
            p.ring = 0;
        }
        let how = infer_rings_how(&mut hidden, SensorModel::Unknown);
        assert!(
            matches!(how, Some(RingSource::PointOrder { .. })),
            "{frame}: {how:?}"
        );
        // The same lasers, numbered from the lowest one the scan has: frame 153 stops after 53
        // of the 64 lasers, and without a table nothing says which 11 are missing, so its
        // rings are the table's less 11. The layer count and the ground order see no
        // difference.
        let offset = i32::from(with_table[0].ring) - i32::from(hidden[0].ring);
        assert!(
            with_table
                .iter()
                .zip(&hidden)
                .all(|(a, b)| i32::from(a.ring) - i32::from(b.ring) == offset),
            "frame {frame}"
        );
        assert_eq!(offset, if frame == 153 { 11 } else { 0 }, "frame {frame}");
    }
}
