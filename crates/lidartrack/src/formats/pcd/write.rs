//! PCD (Point Cloud Library) writer. In: a scan's points. Out: a binary PCD v0.7 file with the
//! fields `x y z intensity ring azimuth time`: x, y, z in metres (sensor frame), intensity as the
//! sensor reports it, ring (u16, 0 = lowest beam), azimuth (radians, counter-clockwise from +x,
//! `[0, 2π)`), time (seconds after the scan's first firing), all f32 except ring. One record of
//! 26 bytes per point, little-endian, unorganised (`HEIGHT 1`).

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};
use crate::types::Point;

/// Bytes per point record.
const RECORD_LEN: usize = 26;

/// The PCD header for `n` points.
pub fn header(n: usize) -> String {
    format!(
        "# .PCD v0.7 - Point Cloud Data file format (lidartrack)\n\
         VERSION 0.7\n\
         FIELDS x y z intensity ring azimuth time\n\
         SIZE 4 4 4 4 2 4 4\n\
         TYPE F F F F U F F\n\
         COUNT 1 1 1 1 1 1 1\n\
         WIDTH {n}\n\
         HEIGHT 1\n\
         VIEWPOINT 0 0 0 1 0 0 0\n\
         POINTS {n}\n\
         DATA binary\n"
    )
}

/// Encodes points as a binary PCD file into `out` (cleared first; reuse it across scans).
pub fn encode_into(points: &[Point], out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(header(points.len()).as_bytes());
    out.reserve(points.len() * RECORD_LEN);
    for p in points {
        out.extend_from_slice(&p.x.to_le_bytes());
        out.extend_from_slice(&p.y.to_le_bytes());
        out.extend_from_slice(&p.z.to_le_bytes());
        out.extend_from_slice(&p.intensity.to_le_bytes());
        out.extend_from_slice(&p.ring.to_le_bytes());
        out.extend_from_slice(&p.azimuth_rad.to_le_bytes());
        out.extend_from_slice(&p.time_offset_s.to_le_bytes());
    }
}

/// Writes `points` to `path` as binary PCD.
pub fn write(path: &Path, points: &[Point]) -> Result<()> {
    let mut buf = Vec::new();
    encode_into(points, &mut buf);
    let mut f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    f.write_all(&buf).map_err(|e| Error::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_sit_where_the_header_says() {
        let p = Point {
            x: 1.5,
            y: -2.0,
            z: 0.25,
            intensity: 7.0,
            ring: 31,
            azimuth_rad: 5.0,
            range_m: 0.0,
            time_offset_s: 0.05,
        };
        let mut out = Vec::new();
        encode_into(&[p, p], &mut out);
        let text_end = out.windows(12).position(|w| w == b"DATA binary\n").unwrap() + 12;
        assert_eq!(out.len() - text_end, 2 * RECORD_LEN);
        let r = &out[text_end + RECORD_LEN..];
        assert_eq!(f32::from_le_bytes(r[4..8].try_into().unwrap()), -2.0);
        assert_eq!(u16::from_le_bytes(r[16..18].try_into().unwrap()), 31);
        assert_eq!(f32::from_le_bytes(r[22..26].try_into().unwrap()), 0.05);
    }
}
