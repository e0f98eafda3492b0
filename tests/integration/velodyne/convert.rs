//! `lidartrack convert` end to end: the PCD and KITTI files hold exactly the decoded points.

use std::process::Command;

use crate::common::{data_file, python};
use lidartrack::sensor::pcap::{CaptureFilter, CaptureSource};
use lidartrack::sensor::velodyne::DecodeOptions;
use lidartrack::source::ScanSource;

fn f32_at(b: &[u8], o: usize) -> f32 {
    f32::from_le_bytes(b[o..o + 4].try_into().unwrap())
}

#[test]
fn convert_writes_every_scan_as_pcd_and_kitti() {
    let Some(path) = data_file("convert", "velodyne/hdl32e_drive.pcap") else {
        return;
    };
    let mut src =
        CaptureSource::open(&path, DecodeOptions::default(), CaptureFilter::default()).unwrap();
    let mut scans = Vec::new();
    while let Some(s) = src.next_scan() {
        scans.push(s.unwrap());
    }
    let dir = tempfile::tempdir().unwrap();
    let pcd_dir = dir.path().join("pcd");
    let out = Command::new(env!("CARGO_BIN_EXE_lidartrack"))
        .args([
            "convert",
            path.to_str().unwrap(),
            "--out",
            pcd_dir.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!("{} scans (hdl32e)", scans.len())),
        "{stderr}"
    );
    assert!(stderr.contains("nothing skipped"), "{stderr}");
    let index = std::fs::read_to_string(pcd_dir.join("scans.csv")).unwrap();
    assert_eq!(index.lines().count(), scans.len() + 1);
    for (i, scan) in scans.iter().enumerate() {
        let bytes = std::fs::read(pcd_dir.join(format!("{i:06}.pcd"))).unwrap();
        let end = bytes
            .windows(12)
            .position(|w| w == b"DATA binary\n")
            .unwrap()
            + 12;
        let header = std::str::from_utf8(&bytes[..end]).unwrap();
        assert!(header.contains("FIELDS x y z intensity ring azimuth time"));
        assert!(header.contains(&format!("POINTS {}", scan.points.len())));
        let body = &bytes[end..];
        assert_eq!(body.len(), scan.points.len() * 26);
        for (k, p) in scan.points.iter().enumerate().step_by(997) {
            let r = &body[k * 26..];
            assert_eq!(f32_at(r, 0), p.x);
            assert_eq!(f32_at(r, 8), p.z);
            assert_eq!(u16::from_le_bytes([r[16], r[17]]), p.ring);
            assert_eq!(f32_at(r, 18), p.azimuth_rad);
            assert_eq!(f32_at(r, 22), p.time_offset_s);
        }
    }
    // An independent reader: numpy's structured dtype over the same bytes.
    if let Some(py) = python("convert_numpy") {
        let script = r#"
import sys, numpy as np
b = open(sys.argv[1], 'rb').read()
i = b.index(b'DATA binary\n') + 12
dt = np.dtype([('x','<f4'),('y','<f4'),('z','<f4'),('intensity','<f4'),('ring','<u2'),('azimuth','<f4'),('time','<f4')])
a = np.frombuffer(b[i:], dtype=dt)
print(len(a), int(a['ring'].max()), float(a['time'].max()), float(np.hypot(a['x'], a['y']).max()))
"#;
        let out = Command::new(py)
            .args(["-c", script, pcd_dir.join("000001.pcd").to_str().unwrap()])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout);
        let v: Vec<f64> = text
            .split_whitespace()
            .map(|t| t.parse().unwrap())
            .collect();
        let s = &scans[1];
        assert_eq!(v[0] as usize, s.points.len());
        assert_eq!(v[1] as u16, s.points.iter().map(|p| p.ring).max().unwrap());
        let tmax = s
            .points
            .iter()
            .map(|p| p.time_offset_s)
            .fold(0f32, f32::max) as f64;
        assert!((v[2] - tmax).abs() < 1e-6);
    }

    let kitti_dir = dir.path().join("kitti");
    let out = Command::new(env!("CARGO_BIN_EXE_lidartrack"))
        .args([
            "convert",
            path.to_str().unwrap(),
            "--out",
            kitti_dir.to_str().unwrap(),
            "--format",
            "kitti",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let pts = lidartrack::formats::kitti_bin::read(&kitti_dir.join("000002.bin")).unwrap();
    let extra = std::fs::read(kitti_dir.join("000002.extra.bin")).unwrap();
    assert_eq!(pts.len(), scans[2].points.len());
    assert_eq!(extra.len(), pts.len() * 10);
    let k = pts.len() / 2;
    assert_eq!(pts[k].x, scans[2].points[k].x);
    assert_eq!(
        u16::from_le_bytes([extra[k * 10], extra[k * 10 + 1]]),
        scans[2].points[k].ring
    );
    assert_eq!(f32_at(&extra, k * 10 + 6), scans[2].points[k].time_offset_s);

    // A file that is not a capture: exit code 1 and a message naming it.
    let junk = dir.path().join("junk.pcap");
    std::fs::write(&junk, b"definitely not a capture file").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_lidartrack"))
        .args([
            "convert",
            junk.to_str().unwrap(),
            "--out",
            dir.path().join("j").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("junk.pcap: byte 0"), "{stderr}");
}
