//! Fuzzes the PCD reader (`DATA ascii`, `binary`, `binary_compressed`, any header).
//!
//! Input: one mode byte, then the payload.
//! - Mode byte even: the payload is a PCD file. Reading it must give an error that names the
//!   file and a byte offset, or a cloud that keeps its own promises: one record index per point,
//!   indices increasing and below the header's record count, every point with finite x, y, z.
//! - Mode byte odd: the payload is points, 22 bytes each (x, y, z, intensity as f32, ring as
//!   u16, time as f32, little-endian), written by one of the library's two PCD writers
//!   (bits 1–2 of the mode byte: `encode_pcd` ascii, binary, binary_compressed, or the
//!   `pcd::write` layout with azimuth). Reading the file back must give exactly the points with
//!   finite coordinates, bit for bit, each with its record index.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lidartrack::formats::pcd::read::{encode_pcd, parse_pcd, PcdEncoding};
use lidartrack::formats::pcd::write::encode_into;
use lidartrack::types::Point;

const NAME: &str = "fuzz.pcd";

fn points_of(payload: &[u8]) -> Vec<Point> {
    payload
        .chunks_exact(22)
        .map(|c| {
            let f = |o: usize| f32::from_le_bytes([c[o], c[o + 1], c[o + 2], c[o + 3]]);
            let mut p = Point::from_xyz(f(0), f(4), f(8), f(12));
            p.ring = u16::from_le_bytes([c[16], c[17]]);
            p.time_offset_s = f(18);
            p
        })
        .collect()
}

/// Same f32, or both NaN: ascii text has one NaN, whatever the payload bits were.
fn same(a: f32, b: f32) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

fn check_cloud(data: &[u8]) {
    match parse_pcd(data, NAME) {
        Ok(cloud) => {
            assert_eq!(cloud.points.len(), cloud.record_index.len());
            assert!(cloud.points.len() <= cloud.num_records);
            assert!(cloud.record_index.windows(2).all(|w| w[0] < w[1]));
            assert!(cloud
                .record_index
                .iter()
                .all(|&r| (r as usize) < cloud.num_records));
            assert!(cloud
                .points
                .iter()
                .all(|p| p.x.is_finite() && p.y.is_finite() && p.z.is_finite()));
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.starts_with("fuzz.pcd: byte "), "{msg}");
        }
    }
}

fn check_round_trip(mode: u8, payload: &[u8]) {
    let points = points_of(payload);
    let bytes = match (mode >> 1) & 3 {
        0 => encode_pcd(&points, PcdEncoding::Ascii),
        1 => encode_pcd(&points, PcdEncoding::Binary),
        2 => encode_pcd(&points, PcdEncoding::BinaryCompressed),
        _ => {
            let mut out = Vec::new();
            encode_into(&points, &mut out);
            Ok(out)
        }
    }
    .expect("encoding to memory cannot fail");
    let cloud = parse_pcd(&bytes, NAME)
        .unwrap_or_else(|e| panic!("a file the library wrote is unreadable: {e}"));
    assert_eq!(cloud.num_records, points.len());
    let kept: Vec<(usize, &Point)> = points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.x.is_finite() && p.y.is_finite() && p.z.is_finite())
        .collect();
    assert_eq!(cloud.points.len(), kept.len(), "points kept");
    for ((i, want), (got, &rec)) in kept
        .iter()
        .zip(cloud.points.iter().zip(&cloud.record_index))
    {
        assert_eq!(rec as usize, *i, "record index");
        for (what, a, b) in [
            ("x", want.x, got.x),
            ("y", want.y, got.y),
            ("z", want.z, got.z),
            ("intensity", want.intensity, got.intensity),
            ("time", want.time_offset_s, got.time_offset_s),
        ] {
            assert!(same(a, b), "record {i} {what}: wrote {a:e}, read {b:e}");
        }
        assert_eq!(want.ring, got.ring, "record {i} ring");
    }
}

fuzz_target!(|data: &[u8]| {
    let [mode, payload @ ..] = data else {
        return;
    };
    if mode & 1 == 0 {
        check_cloud(payload);
    } else {
        check_round_trip(*mode, payload);
    }
});
