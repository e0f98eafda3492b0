//! KITTI velodyne `.bin` scans: a flat array of little-endian `f32` records `x, y, z, intensity`
//! (16 bytes per point), sensor frame, metres. Rings, azimuth and time are not stored in the
//! format; azimuth and range are derived from x, y, z, ring and time are left at 0 (ring inference
//! from elevation is the detection stage's business).

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};
use crate::types::Point;

/// Bytes per point record.
const RECORD_BYTES: usize = 16;

/// Parses the bytes of a `.bin` file. `name` is used in error messages.
pub fn parse(bytes: &[u8], name: &str) -> Result<Vec<Point>> {
    if !bytes.len().is_multiple_of(RECORD_BYTES) {
        return Err(Error::format(
            format!("{name}: byte {}", bytes.len() - bytes.len() % RECORD_BYTES),
            format!(
                "file length {} is not a multiple of the {RECORD_BYTES}-byte point record \
                 (truncated file?)",
                bytes.len()
            ),
        ));
    }
    let mut points = Vec::with_capacity(bytes.len() / RECORD_BYTES);
    for (i, rec) in bytes.chunks_exact(RECORD_BYTES).enumerate() {
        let f = |k: usize| {
            f32::from_le_bytes([rec[4 * k], rec[4 * k + 1], rec[4 * k + 2], rec[4 * k + 3]])
        };
        let (x, y, z, intensity) = (f(0), f(1), f(2), f(3));
        if !(x.is_finite() && y.is_finite() && z.is_finite()) {
            return Err(Error::format(
                format!("{name}: byte {}", i * RECORD_BYTES),
                format!("point {i} has a non-finite coordinate"),
            ));
        }
        points.push(Point::from_xyz(x, y, z, intensity));
    }
    Ok(points)
}

/// Reads a `.bin` file.
pub fn read(path: &Path) -> Result<Vec<Point>> {
    let bytes = crate::error::read_regular_file(path)?;
    parse(&bytes, &path.display().to_string())
}

/// Encodes points as `.bin` bytes.
pub fn encode(points: &[Point]) -> Vec<u8> {
    let mut out = Vec::with_capacity(points.len() * RECORD_BYTES);
    for p in points {
        for v in [p.x, p.y, p.z, p.intensity] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// Writes points to a `.bin` file.
pub fn write(path: &Path, points: &[Point]) -> Result<()> {
    let mut f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    f.write_all(&encode(points)).map_err(|e| Error::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_hand_decoded_record() {
        let pts = vec![
            Point::from_xyz(1.0, 2.0, -0.5, 7.0),
            Point::from_xyz(-3.0, 0.0, 0.0, 0.0),
        ];
        let bytes = encode(&pts);
        assert_eq!(bytes.len(), 32);
        // 1.0f32 little-endian is 00 00 80 3f.
        assert_eq!(&bytes[0..4], &[0x00, 0x00, 0x80, 0x3f]);
        let back = parse(&bytes, "mem").unwrap();
        assert_eq!(back, pts);
        assert!((back[0].range_m - (1.0f32 + 4.0 + 0.25).sqrt()).abs() < 1e-6);
    }

    #[test]
    fn truncated_file_names_offset() {
        let mut bytes = encode(&[Point::from_xyz(1.0, 1.0, 1.0, 1.0)]);
        bytes.extend_from_slice(&[0, 1, 2]);
        let err = parse(&bytes, "scan.bin").unwrap_err().to_string();
        assert!(err.contains("scan.bin: byte 16"), "{err}");
    }

    #[test]
    fn nan_is_rejected() {
        let bytes = encode(&[Point {
            x: f32::NAN,
            ..Point::default()
        }]);
        assert!(parse(&bytes, "nan.bin").is_err());
    }
}
