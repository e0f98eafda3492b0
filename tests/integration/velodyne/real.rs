//! Real Velodyne captures (LIDARTRACK_TEST_DATA): what any correct decoder must give.

use std::path::Path;

use crate::common::data_file;
use lidartrack::sensor::pcap::{CaptureFilter, CaptureSource, PcapReader};
use lidartrack::sensor::velodyne::{decode_packets, DecodeOptions, ModelChoice};
use lidartrack::source::ScanSource;
use lidartrack::types::{Scan, SensorModel};

fn read_all(path: &Path, options: DecodeOptions) -> (Vec<Scan>, CaptureSource) {
    let mut src = CaptureSource::open(path, options, CaptureFilter::default()).unwrap();
    let mut scans = Vec::new();
    while let Some(s) = src.next_scan() {
        scans.push(s.unwrap());
    }
    (scans, src)
}

#[test]
fn hdl32e_drive_rings_ground_rate_and_counts() {
    let Some(path) = data_file("hdl32e_drive", "velodyne/hdl32e_drive.pcap") else {
        return;
    };
    let (scans, src) = read_all(&path, DecodeOptions::default());
    assert_eq!(src.model(), Some(SensorModel::Hdl32e));
    assert!(src.warnings().is_empty(), "{:?}", src.warnings());
    // 876 data + 100 position packets, nothing else in the file: nothing skipped.
    assert_eq!(src.skipped().total(), 0, "{}", src.skipped());
    let full: Vec<&Scan> = scans.iter().filter(|s| !s.partial).collect();
    eprintln!(
        "scans {} full {} points {:?}",
        scans.len(),
        full.len(),
        scans
            .iter()
            .map(|s| (s.points.len(), s.partial))
            .collect::<Vec<_>>()
    );
    // ~5.5 revolutions: first and last partial, 4 complete ones between.
    assert!(scans.first().unwrap().partial && scans.last().unwrap().partial);
    assert!(full.len() >= 4, "{}", full.len());

    // Revolution rate from scan start times agrees with the azimuth progress per unit time.
    let periods: Vec<f64> = full
        .windows(2)
        .map(|w| w[1].timestamp_s - w[0].timestamp_s)
        .collect();
    for p in &periods {
        let hz = 1.0 / p;
        assert!((10.5..12.5).contains(&hz), "revolution rate {hz} Hz");
    }
    // Within a complete scan the last firing time is one period after the first (±2 packets).
    for (s, p) in full.iter().zip(&periods) {
        let span = s
            .points
            .iter()
            .map(|q| q.time_offset_s)
            .fold(0f32, f32::max) as f64;
        assert!((span - p).abs() < 2.0 * 552.96e-6, "span {span} period {p}");
    }
    // Points per revolution: at most 32 lasers × (revolution time / 46.08 µs) firings; a street
    // scene returns most of them (the upper beams see sky).
    for (s, p) in full.iter().zip(&periods) {
        let firings = 32.0 * p / 46.08e-6;
        let n = s.points.len() as f64;
        assert!(n > 0.5 * firings && n <= firings * 1.01, "{n} of {firings}");
    }
    // All 32 rings, each at its table elevation (no horizontal offsets in the HDL-32E table).
    let table = [
        -30.67, -29.33, -28.00, -26.67, -25.33, -24.00, -22.67, -21.33, -20.00, -18.67, -17.33,
        -16.00, -14.67, -13.33, -12.00, -10.67, -9.33, -8.00, -6.67, -5.33, -4.00, -2.67, -1.33,
        0.00, 1.33, 2.67, 4.00, 5.33, 6.67, 8.00, 9.33, 10.67,
    ];
    let s = full[0];
    let mut seen = [0usize; 32];
    for p in &s.points {
        seen[p.ring as usize] += 1;
        if p.range_m > 2.0 {
            let el = (p.elevation_rad() as f64).to_degrees();
            assert!(
                (el - table[p.ring as usize]).abs() < 0.01,
                "ring {} el {el}",
                p.ring
            );
            let back = p.y.atan2(p.x).rem_euclid(std::f32::consts::TAU);
            let d = (back - p.azimuth_rad).abs();
            assert!(d < 1e-3 || (d - std::f32::consts::TAU).abs() < 1e-3);
        }
    }
    assert!(seen.iter().all(|&c| c > 100), "{seen:?}");
    assert!(seen[..16].iter().all(|&c| c > 1000), "{seen:?}");
    // Ground: the lowest rings hit a road; their height below the sensor is a mount height.
    // Ground: the lowest rings hit the road. A plane fitted to them (least squares, refitted
    // without points more than 0.15 m off, to drop cars and kerbs) must lie 1.5–2.3 m below the
    // sensor's optical centre, the roof mount of a car; the sensor may be tilted on it.
    let ground: Vec<[f64; 3]> = s
        .points
        .iter()
        .filter(|p| p.ring < 8 && p.range_m > 2.5 && p.range_m < 15.0)
        .map(|p| [p.x as f64, p.y as f64, p.z as f64])
        .collect();
    let mut keep = vec![true; ground.len()];
    let mut plane = nalgebra::Vector3::zeros();
    for _ in 0..5 {
        let mut ata = nalgebra::Matrix3::<f64>::zeros();
        let mut atb = nalgebra::Vector3::<f64>::zeros();
        for (q, _) in ground.iter().zip(&keep).filter(|(_, k)| **k) {
            let row = nalgebra::Vector3::new(q[0], q[1], 1.0);
            ata += row * row.transpose();
            atb += row * q[2];
        }
        plane = ata.lu().solve(&atb).unwrap();
        for (q, k) in ground.iter().zip(keep.iter_mut()) {
            *k = (q[2] - (plane[0] * q[0] + plane[1] * q[1] + plane[2])).abs() < 0.15;
        }
    }
    let inliers = keep.iter().filter(|k| **k).count();
    let height = -plane[2] / (1.0 + plane[0].powi(2) + plane[1].powi(2)).sqrt();
    let tilt = (plane[0].hypot(plane[1])).atan().to_degrees();
    eprintln!(
        "ground plane: height {height:.3} m, tilt {tilt:.2}°, {inliers} of {} points",
        ground.len()
    );
    assert!(inliers > ground.len() / 2);
    assert!((1.5..2.3).contains(&height), "sensor height {height} m");
    assert!(tilt < 8.0, "tilt {tilt}°");

    // GPS: the $GPRMC of a car at 28.8 kn.
    let fixes = src.positions();
    assert_eq!(fixes.len(), 100);
    let g = fixes[0].gprmc.as_ref().unwrap();
    assert!(g.valid);
    assert_eq!(g.speed_knots, 28.8);
    assert_eq!(g.course_deg, 158.3);
    assert!((g.latitude_deg - 37.143015).abs() < 1e-5);
    assert!((g.longitude_deg + 121.663022).abs() < 1e-5);
    // Position timestamps lie within the scans' time span, on the same clock.
    let t0 = scans[0].timestamp_s;
    let t1 = scans.last().unwrap().timestamp_s + 0.1;
    assert!(fixes
        .iter()
        .all(|f| f.time_s >= t0 - 0.01 && f.time_s <= t1));
    let track = src.pose_track().unwrap();
    let p = track.poses()[0];
    assert!((p.yaw_rad - (90f64 - 158.3).to_radians()).abs() < 1e-9);
}

#[test]
fn vlp16_indoor_is_a_vlp16_with_short_ranges() {
    let Some(path) = data_file("vlp16_indoor", "velodyne/vlp16_indoor.pcap") else {
        return;
    };
    let (scans, src) = read_all(&path, DecodeOptions::default());
    assert_eq!(src.model(), Some(SensorModel::Vlp16));
    assert!(src.warnings().is_empty(), "{:?}", src.warnings());
    let n: usize = scans.iter().map(|s| s.points.len()).sum();
    assert!(n > 20_000, "{n}");
    // Every scan is labelled with the decoded model, also one flushed in the middle of a packet.
    assert!(scans.iter().all(|s| s.sensor == SensorModel::Vlp16));
    let mut rings = [false; 16];
    for s in &scans {
        for p in &s.points {
            assert!(p.range_m < 20.0, "{}", p.range_m);
            rings[p.ring as usize] = true;
            let el = (p.elevation_rad() as f64).to_degrees();
            assert!((el - (-15.0 + 2.0 * p.ring as f64)).abs() < 0.01);
        }
    }
    assert!(rings.iter().all(|&r| r));
    // ~1.1 revolutions: at most one wrap.
    assert!(scans.len() <= 3, "{}", scans.len());
}

#[test]
fn mislabelled_vlp16_fails_clearly_or_decodes_as_configured() {
    let Some(path) = data_file("mislabelled", "velodyne/vlp16_mislabelled_product.pcap") else {
        return;
    };
    // Product byte 0x21 says HDL-32E, the timing says VLP-16: auto mode refuses.
    let mut src =
        CaptureSource::open(&path, DecodeOptions::default(), CaptureFilter::default()).unwrap();
    let err = match src.next_scan() {
        Some(Err(e)) => e.to_string(),
        Some(Ok(_)) => panic!("decoded a mislabelled capture silently"),
        None => panic!("no error for a mislabelled capture"),
    };

    assert!(
        err.contains("0x21") && err.contains("VLP-16") || err.contains("vlp16"),
        "{err}"
    );
    assert!(err.contains("1327"), "{err}");
    eprintln!("{err}");
    // Configured as a VLP-16: a warning about the product byte, then a proper VLP-16 decode.
    let options = DecodeOptions {
        model: ModelChoice::Fixed(SensorModel::Vlp16),
        ..DecodeOptions::default()
    };
    let (scans, src) = read_all(&path, options);
    assert_eq!(src.model(), Some(SensorModel::Vlp16));
    let w = src.warnings();
    assert!(w.iter().any(|w| w.contains("0x21")), "{w:?}");
    assert!(scans.iter().map(|s| s.points.len()).sum::<usize>() > 10_000);
    // Configured wrongly as an HDL-32E: decoded as told, but with a warning naming the timing.
    let options = DecodeOptions {
        model: ModelChoice::Fixed(SensorModel::Hdl32e),
        ..DecodeOptions::default()
    };
    let (_, src) = read_all(&path, options);
    assert!(
        src.warnings().iter().any(|w| w.contains("1327")),
        "{:?}",
        src.warnings()
    );
}

#[test]
fn decode_packets_matches_the_capture_source() {
    let Some(path) = data_file("decode_packets", "velodyne/hdl32e_drive.pcap") else {
        return;
    };
    let mut reader = PcapReader::open(&path).unwrap();
    let mut packets = Vec::new();
    while let Some(d) = reader.next_datagram() {
        if d.dst.port() == 2368 {
            packets.push((d.time_s, d.payload.to_vec()));
        }
    }
    let decoded = decode_packets(
        &DecodeOptions::default(),
        packets.iter().map(|(t, b)| (*t, b.as_slice())),
    )
    .unwrap();
    let (scans, _) = read_all(&path, DecodeOptions::default());
    assert_eq!(decoded.scans, scans);
    assert_eq!(decoded.model, Some(SensorModel::Hdl32e));
}

#[test]
fn reused_buffers_give_the_same_scans_as_fresh_ones() {
    // next_scan_into (buffers handed back and overwritten) and a restarted source must give
    // exactly what a fresh source read with next_scan gives.
    let Some(path) = data_file(
        "reused_buffers_give_the_same_scans_as_fresh_ones",
        "velodyne/hdl32e_drive.pcap",
    ) else {
        return;
    };
    let (fresh, fresh_src) = read_all(&path, DecodeOptions::default());
    assert!(fresh.len() >= 3);
    let mut src =
        CaptureSource::open(&path, DecodeOptions::default(), CaptureFilter::default()).unwrap();
    for pass in 0..3 {
        if pass > 0 {
            src.restart(PcapReader::open(&path).unwrap());
        }
        let mut scan = Scan::default();
        let mut i = 0;
        while let Some(r) = src.next_scan_into(&mut scan) {
            r.unwrap();
            assert_eq!(scan, fresh[i], "pass {pass} scan {i}");
            i += 1;
        }
        assert_eq!(i, fresh.len(), "pass {pass}");
        assert_eq!(src.skipped(), fresh_src.skipped(), "pass {pass}");
        assert_eq!(src.positions().len(), fresh_src.positions().len());
    }
}
