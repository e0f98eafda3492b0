//! Fuzzes the CDR decoding of every message type the bag reader decodes (PointCloud2,
//! VelodyneScan, PoseStamped, Odometry, TFMessage) and the PointCloud2 → scan conversion.
//!
//! Input: one selector byte, then the payload.
//! - Selector 0–4 (modulo 8): the payload is a serialized message (encapsulation header
//!   included) of that type. Decoding must give an error or a message that, encoded again in
//!   its byte order, decodes to the same bytes on the next round (encode ∘ decode is the
//!   identity on what the encoder writes). A PointCloud2 goes on to the scan conversion, whose
//!   points must have finite coordinates, be no more than `height × width`, and have finite
//!   time offsets ≥ 0.
//! - Selector 5–7: the payload is points (16 bytes: x, y, z, intensity as f32) written into a
//!   PointCloud2 (`x y z intensity` F32 fields, then a `ring` U16 and a `time` F32 taken from the
//!   point's bytes, in the byte order of selector bit 0 for the CDR and bit 1 for the records).
//!   The scan read back must hold exactly the points with finite coordinates that are not
//!   at the origin, bit for bit, in order.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lidartrack::formats::rosbag::cdr::{
    self, encapsulation, ByteOrder, Header, OdometryPose, PointCloud2, PointField, PoseStamped,
    TfMessage, Time, VelodyneScan,
};
use lidartrack::formats::rosbag::pointcloud::cloud_to_scan;
use lidartrack::types::SensorModel;
use serde::de::DeserializeOwned;
use serde::Serialize;

/// Decodes `data` as `T`; when that works, checks that the re-encoded message is a fixed
/// point of decode-then-encode, and returns the message.
fn round<T: DeserializeOwned + Serialize>(data: &[u8]) -> Option<T> {
    let msg: T = cdr::decode(data).ok()?;
    let (order, _) = encapsulation(data).expect("decoded, so the header is valid");
    let once = cdr::encode(&msg, order).expect("a decoded message encodes");
    check_fixed_point::<T>(&once, order);
    Some(msg)
}

/// `bytes` (what the encoder wrote) decode and encode to themselves.
fn check_fixed_point<T: DeserializeOwned + Serialize>(bytes: &[u8], order: ByteOrder) {
    let again: T = cdr::decode(bytes).unwrap_or_else(|e| panic!("own encoding undecodable: {e}"));
    let twice = cdr::encode(&again, order).expect("encodes");
    assert_eq!(bytes, &twice[..], "decode ∘ encode changed the bytes");
}

fn check_cloud(data: &[u8]) {
    let Ok(pc) = cdr::decode::<PointCloud2>(data) else {
        return;
    };
    let (order, _) = encapsulation(data).expect("decoded");
    let once = cdr::encode(&pc, order).expect("encodes");
    let again: PointCloud2 = cdr::decode(&once).expect("own encoding decodes");
    assert_eq!(cdr::encode(&again, order).expect("encodes"), once);
    if let Ok(scan) = cloud_to_scan(&pc, SensorModel::Vlp16) {
        let max = pc.height as u64 * pc.width as u64;
        assert!(scan.points.len() as u64 <= max);
        for p in &scan.points {
            assert!(p.x.is_finite() && p.y.is_finite() && p.z.is_finite());
            assert!(
                p.time_offset_s.is_finite() && p.time_offset_s >= 0.0,
                "time offset {}",
                p.time_offset_s
            );
        }
        assert!(scan.timestamp_s.is_finite());
    }
}

fn field(name: &str, offset: u32, datatype: u8) -> PointField {
    PointField {
        name: name.into(),
        offset,
        datatype,
        count: 1,
    }
}

fn f32_at(r: &[u8], o: usize) -> f32 {
    f32::from_le_bytes([r[o], r[o + 1], r[o + 2], r[o + 3]])
}

fn check_written_cloud(selector: u8, payload: &[u8]) {
    let records = payload.chunks_exact(16).collect::<Vec<_>>();
    let big_records = selector & 2 != 0;
    // 22-byte records: x y z intensity (f32), ring (u16), time (f32): the ROS velodyne
    // driver's PointXYZIRT, unaligned as PCL packs it.
    let mut data = Vec::with_capacity(records.len() * 22);
    for r in &records {
        for k in 0..4 {
            let v = f32_at(r, 4 * k);
            data.extend_from_slice(&if big_records {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            });
        }
        let ring = u16::from_le_bytes([r[0], r[5]]);
        data.extend_from_slice(&if big_records {
            ring.to_be_bytes()
        } else {
            ring.to_le_bytes()
        });
        // A small non-negative time, so no point's time reads as an absolute epoch time.
        let t = (r[1] as f32) * 1e-4;
        data.extend_from_slice(&if big_records {
            t.to_be_bytes()
        } else {
            t.to_le_bytes()
        });
    }
    let pc = PointCloud2 {
        header: Header {
            stamp: Time {
                sec: 1_700_000_000,
                nanosec: 5,
            },
            frame_id: "velodyne".into(),
        },
        height: 1,
        width: records.len() as u32,
        fields: vec![
            field("x", 0, 7),
            field("y", 4, 7),
            field("z", 8, 7),
            field("intensity", 12, 7),
            field("ring", 16, 4),
            field("time", 18, 7),
        ],
        is_bigendian: big_records,
        point_step: 22,
        row_step: 22 * records.len() as u32,
        data: &data,
        is_dense: false,
    };
    let order = if selector & 1 != 0 {
        ByteOrder::Big
    } else {
        ByteOrder::Little
    };
    let bytes = cdr::encode(&pc, order).expect("encodes");
    let back: PointCloud2 = cdr::decode(&bytes).expect("own encoding decodes");
    let scan = cloud_to_scan(&back, SensorModel::Vlp16).expect("own cloud converts");
    let kept: Vec<_> = records
        .iter()
        .filter(|r| {
            let (x, y, z) = (f32_at(r, 0), f32_at(r, 4), f32_at(r, 8));
            x.is_finite() && y.is_finite() && z.is_finite() && !(x == 0.0 && y == 0.0 && z == 0.0)
        })
        .collect();
    assert_eq!(scan.points.len(), kept.len(), "points kept");
    let min_t = kept
        .iter()
        .map(|r| r[1] as f32 * 1e-4)
        .fold(f32::INFINITY, f32::min);
    for (i, (r, p)) in kept.iter().zip(&scan.points).enumerate() {
        let same = |a: f32, b: f32| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        assert!(same(p.x, f32_at(r, 0)), "point {i} x");
        assert!(same(p.y, f32_at(r, 4)), "point {i} y");
        assert!(same(p.z, f32_at(r, 8)), "point {i} z");
        assert!(same(p.intensity, f32_at(r, 12)), "point {i} intensity");
        assert_eq!(p.ring, u16::from_le_bytes([r[0], r[5]]), "point {i} ring");
        // Offsets count from the earliest point; f64 arithmetic, so allow an f32 rounding.
        let want = r[1] as f32 * 1e-4 - min_t;
        assert!(
            (p.time_offset_s - want).abs() <= 1e-6,
            "point {i} time {} vs {want}",
            p.time_offset_s
        );
    }
}

fuzz_target!(|data: &[u8]| {
    let [selector, payload @ ..] = data else {
        return;
    };
    match selector % 8 {
        0 => check_cloud(payload),
        1 => {
            round::<VelodyneScan>(payload);
        }
        2 => {
            round::<PoseStamped>(payload);
        }
        3 => {
            round::<OdometryPose>(payload);
        }
        4 => {
            round::<TfMessage>(payload);
        }
        s => check_written_cloud(s, payload),
    }
});
