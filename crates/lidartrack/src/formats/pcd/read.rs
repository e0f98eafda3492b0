//! PCD (Point Cloud Library) files: bytes in, [`PcdCloud`] out (points in the sensor frame,
//! metres), and [`write_pcd`] for the way back.
//!
//! Reads `DATA ascii`, `binary` and `binary_compressed` (LZF, fields stored one after another),
//! with fields found by name: `x y z` are required, `intensity`, `ring` and `time` are used when
//! present (any numeric PCD type, any size; `COUNT` > 1 takes the first element). Exactly `POINTS`
//! records are read: files may carry bytes after the declared data (the KITTI PCDs in the shared
//! data have 3,906), and those are ignored. Records with a non-finite `x`, `y` or `z` (the NaN
//! holes of organised clouds) are dropped; [`PcdCloud::record_index`] maps every kept point back
//! to its record so per-record outputs (label files) stay in input order.
//!
//! The header is read and checked against itself by the `header` module; here its record count
//! is checked against the bytes present before anything is allocated, then one decoder per
//! `DATA` kind turns the records into points.
//!
//! Written files use the Velodyne ROS driver's `PointXYZIRT` layout: `x y z intensity` (F4),
//! `ring` (U2), `time` (F4, seconds after the scan start).

use std::io::Write;
use std::path::Path;

use super::header::{line_end, DataKind, Field, FmtErr, PcdHeader, PointFields};
use crate::error::{Error, Result};
use crate::types::Point;

/// A cloud read from a PCD file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PcdCloud {
    /// The points with finite coordinates, in record order. Azimuth and range are derived from
    /// x, y, z; ring and time offset come from the `ring` and `time` fields or are 0.
    pub points: Vec<Point>,
    /// For every point, the index of its record in the file (`POINTS` records).
    pub record_index: Vec<u32>,
    /// The `POINTS` count of the header.
    pub num_records: usize,
    /// True when the file had a `ring` field.
    pub has_ring: bool,
    /// True when the file had a `time` field.
    pub has_time: bool,
}

/// How [`write_pcd`] stores the data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PcdEncoding {
    /// One text line per point.
    Ascii,
    /// Little-endian records, one after another.
    Binary,
    /// LZF-compressed, fields one after another (PCL's `binary_compressed`).
    BinaryCompressed,
}

/// Reads a PCD file.
pub fn read_pcd(path: &Path) -> Result<PcdCloud> {
    let bytes = crate::error::read_regular_file(path)?;
    parse_pcd(&bytes, &path.display().to_string())
}

/// Parses the bytes of a PCD file; `name` is used in error messages.
pub fn parse_pcd(bytes: &[u8], name: &str) -> Result<PcdCloud> {
    let fmt_err = |offset: usize, msg: String| Error::format(format!("{name}: byte {offset}"), msg);
    let header = PcdHeader::parse(bytes, &fmt_err)?;
    check_data_size(bytes, &header, &fmt_err)?;
    // Only now that the bytes present are known to hold `num` records is anything allocated.
    let num = header.num_records;
    let mut cloud = PcdCloud {
        points: Vec::with_capacity(num),
        record_index: Vec::with_capacity(num),
        num_records: num,
        has_ring: header.fields.ring.is_some(),
        has_time: header.fields.time.is_some(),
    };
    match header.data_kind {
        DataKind::Binary => decode_binary(bytes, &header, &mut cloud, &fmt_err)?,
        DataKind::Compressed => decode_compressed(bytes, &header, &mut cloud, &fmt_err)?,
        DataKind::Ascii => decode_ascii(bytes, &header, &mut cloud, &fmt_err)?,
    }
    Ok(cloud)
}

impl PcdCloud {
    /// Adds record `rec`, whose field values `value` reads, unless its x, y or z is not finite.
    #[inline]
    fn push_record(&mut self, rec: usize, fields: &PointFields, value: impl Fn(Field) -> f64) {
        let get = |f: Option<Field>| f.map_or(0.0, &value);
        let (x, y, z) = (value(fields.x), value(fields.y), value(fields.z));
        let (i, r, t) = (get(fields.intensity), get(fields.ring), get(fields.time));
        if !(x.is_finite() && y.is_finite() && z.is_finite()) {
            return;
        }
        let mut p = Point::from_xyz(x as f32, y as f32, z as f32, i as f32);
        p.ring = r.clamp(0.0, u16::MAX as f64) as u16;
        p.time_offset_s = t as f32;
        self.points.push(p);
        self.record_index.push(rec as u32);
    }
}

/// `DATA binary`: the records one after another, each field at its offset in the record.
fn decode_binary(
    bytes: &[u8],
    header: &PcdHeader,
    cloud: &mut PcdCloud,
    fmt_err: &FmtErr,
) -> Result<()> {
    let (data_start, num, record_bytes) =
        (header.data_start, header.num_records, header.record_bytes);
    let need = num.saturating_mul(record_bytes);
    if bytes.len() - data_start < need {
        return Err(fmt_err(
            bytes.len(),
            format!(
                "binary data holds {} bytes but POINTS {num} × {record_bytes}-byte records \
                 need {need} (truncated file?)",
                bytes.len() - data_start
            ),
        ));
    }
    let data = &bytes[data_start..data_start + need];
    for (rec, r) in data.chunks_exact(record_bytes.max(1)).enumerate() {
        cloud.push_record(rec, &header.fields, |f| read_value(&r[f.offset..], f));
    }
    Ok(())
}

/// `DATA binary_compressed`: compressed and uncompressed sizes (u32 each), then the LZF data,
/// which expands to every field's values for all records, one field after another.
fn decode_compressed(
    bytes: &[u8],
    header: &PcdHeader,
    cloud: &mut PcdCloud,
    fmt_err: &FmtErr,
) -> Result<()> {
    let (data_start, num, record_bytes) =
        (header.data_start, header.num_records, header.record_bytes);
    if bytes.len() < data_start + 8 {
        return Err(fmt_err(
            data_start,
            "binary_compressed data lacks its 8-byte size header".into(),
        ));
    }
    let u32_at = |o: usize| {
        u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]) as usize
    };
    let (csize, usize_) = (u32_at(data_start), u32_at(data_start + 4));
    let need = num.saturating_mul(record_bytes);
    if usize_ != need {
        return Err(fmt_err(
            data_start + 4,
            format!(
                "uncompressed size {usize_} differs from POINTS {num} × {record_bytes} = {need}"
            ),
        ));
    }
    let cstart = data_start + 8;
    if bytes.len() - cstart < csize {
        return Err(fmt_err(
            bytes.len(),
            format!(
                "compressed data holds {} bytes, header says {csize} (truncated file?)",
                bytes.len() - cstart
            ),
        ));
    }
    let raw = if need == 0 {
        Vec::new()
    } else {
        lzf::decompress(&bytes[cstart..cstart + csize], need)
            .map_err(|e| fmt_err(cstart, format!("LZF data is corrupt: {e}")))?
    };
    if raw.len() != need {
        return Err(fmt_err(
            cstart,
            format!("LZF data expands to {} bytes, expected {need}", raw.len()),
        ));
    }
    // Field-major layout: each field's values for all points, one field after another.
    let base = |f: Field| f.offset * num;
    let stride = |f: Field| f.size * f.count;
    for rec in 0..num {
        cloud.push_record(rec, &header.fields, |f| {
            read_value(&raw[base(f) + rec * stride(f)..], f)
        });
    }
    Ok(())
}

/// `DATA ascii`: one line of whitespace-separated values per record (blank lines skipped), each
/// field at its column.
fn decode_ascii(
    bytes: &[u8],
    header: &PcdHeader,
    cloud: &mut PcdCloud,
    fmt_err: &FmtErr,
) -> Result<()> {
    let (data_start, num, column) = (header.data_start, header.num_records, header.columns);
    let text = &bytes[data_start..];
    let mut line_no = 0usize;
    let mut rec = 0usize;
    let mut off = 0usize;
    let mut vals: Vec<f64> = Vec::with_capacity(column);
    while rec < num {
        if off >= text.len() {
            return Err(fmt_err(
                data_start + off,
                format!("ascii data ends after {rec} of POINTS {num} records"),
            ));
        }
        let end = line_end(text, off);
        let line_off = data_start + off;
        let line = std::str::from_utf8(&text[off..end])
            .map_err(|_| fmt_err(line_off, "data line is not UTF-8 text".into()))?
            .trim();
        off = end + 1;
        line_no += 1;
        if line.is_empty() {
            continue;
        }
        vals.clear();
        for tok in line.split_whitespace() {
            let v = tok.parse::<f64>().map_err(|_| {
                fmt_err(
                    line_off,
                    format!("data line {line_no}: '{tok}' is not a number"),
                )
            })?;
            vals.push(v);
        }
        if vals.len() != column {
            return Err(fmt_err(
                line_off,
                format!(
                    "data line {line_no} has {} values, the fields need {column}",
                    vals.len()
                ),
            ));
        }
        cloud.push_record(rec, &header.fields, |f| vals[f.column]);
        rec += 1;
    }
    Ok(())
}

/// Most bytes one byte of LZF data expands to: a 3-byte back reference copies up to 264 bytes.
const LZF_MAX_EXPANSION: usize = 88;

/// Checks the header's record count against the bytes after the header, before anything is
/// allocated for the records, so a lying count is an error instead of an allocation failure.
fn check_data_size(bytes: &[u8], header: &PcdHeader, fmt_err: &FmtErr) -> Result<()> {
    let PcdHeader {
        data_kind: kind,
        data_start,
        num_records: num,
        record_bytes,
        columns,
        ..
    } = *header;
    let available = bytes.len() - data_start;
    let need = num.checked_mul(record_bytes).ok_or_else(|| {
        fmt_err(
            0,
            format!("POINTS {num} × {record_bytes}-byte records overflows a byte count"),
        )
    })?;
    match kind {
        DataKind::Binary if available < need => Err(fmt_err(
            bytes.len(),
            format!(
                "binary data holds {available} bytes but POINTS {num} × {record_bytes}-byte \
                 records need {need} (truncated file?)"
            ),
        )),
        DataKind::Ascii => {
            // Every value takes at least one character and one separator (the last line may
            // lack its newline).
            let min = num
                .saturating_mul(columns)
                .saturating_mul(2)
                .saturating_sub(1);
            if available < min {
                return Err(fmt_err(
                    bytes.len(),
                    format!(
                        "ascii data holds {available} bytes, too few for POINTS {num} records of \
                         {columns} values (at least {min} bytes; truncated file or wrong POINTS?)"
                    ),
                ));
            }
            Ok(())
        }
        DataKind::Compressed => {
            if available >= 8 {
                let csize = u32::from_le_bytes([
                    bytes[data_start],
                    bytes[data_start + 1],
                    bytes[data_start + 2],
                    bytes[data_start + 3],
                ]) as usize;
                let max = csize.min(available - 8).saturating_mul(LZF_MAX_EXPANSION);
                if need > max {
                    return Err(fmt_err(
                        data_start,
                        format!(
                            "POINTS {num} × {record_bytes}-byte records need {need} bytes, more \
                             than {} compressed bytes can hold",
                            csize.min(available - 8)
                        ),
                    ));
                }
            }
            Ok(())
        }
        DataKind::Binary => Ok(()),
    }
}

fn read_value(b: &[u8], f: Field) -> f64 {
    let a = |n: usize| -> [u8; 8] {
        let mut out = [0u8; 8];
        out[..n].copy_from_slice(&b[..n]);
        out
    };
    let v = a(f.size);
    match (f.kind, f.size) {
        (b'F', 4) => f32::from_le_bytes([v[0], v[1], v[2], v[3]]) as f64,
        (b'F', _) => f64::from_le_bytes(v),
        (b'U', 1) => v[0] as f64,
        (b'U', 2) => u16::from_le_bytes([v[0], v[1]]) as f64,
        (b'U', 4) => u32::from_le_bytes([v[0], v[1], v[2], v[3]]) as f64,
        (b'U', _) => u64::from_le_bytes(v) as f64,
        (_, 1) => v[0] as i8 as f64,
        (_, 2) => i16::from_le_bytes([v[0], v[1]]) as f64,
        (_, 4) => i32::from_le_bytes([v[0], v[1], v[2], v[3]]) as f64,
        _ => i64::from_le_bytes(v) as f64,
    }
}

/// Encodes points as a PCD file (`x y z intensity ring time`, see the module docs).
pub fn encode_pcd(points: &[Point], encoding: PcdEncoding) -> Result<Vec<u8>> {
    let n = points.len();
    let data = match encoding {
        PcdEncoding::Ascii => "ascii",
        PcdEncoding::Binary => "binary",
        PcdEncoding::BinaryCompressed => "binary_compressed",
    };
    let mut out = format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n\
         FIELDS x y z intensity ring time\nSIZE 4 4 4 4 2 4\nTYPE F F F F U F\n\
         COUNT 1 1 1 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n"
    )
    .into_bytes();
    match encoding {
        PcdEncoding::Ascii => {
            for p in points {
                // `{}` prints the shortest text that reads back to the same f32.
                writeln!(
                    out,
                    "{} {} {} {} {} {}",
                    p.x, p.y, p.z, p.intensity, p.ring, p.time_offset_s
                )
                .map_err(|e| Error::io("pcd buffer", e))?;
            }
        }
        PcdEncoding::Binary => {
            out.reserve(n * 22);
            for p in points {
                for v in [p.x, p.y, p.z, p.intensity] {
                    out.extend_from_slice(&v.to_le_bytes());
                }
                out.extend_from_slice(&p.ring.to_le_bytes());
                out.extend_from_slice(&p.time_offset_s.to_le_bytes());
            }
        }
        PcdEncoding::BinaryCompressed => {
            let mut raw = Vec::with_capacity(n * 22);
            let getters: [fn(&Point) -> f32; 4] = [|p| p.x, |p| p.y, |p| p.z, |p| p.intensity];
            for get in getters {
                for p in points {
                    raw.extend_from_slice(&get(p).to_le_bytes());
                }
            }
            for p in points {
                raw.extend_from_slice(&p.ring.to_le_bytes());
            }
            for p in points {
                raw.extend_from_slice(&p.time_offset_s.to_le_bytes());
            }
            let compressed = match lzf::compress(&raw) {
                Ok(c) => c,
                // LZF refuses input it cannot shrink (tiny or random clouds): store the bytes as
                // one literal run per 32 bytes, which is valid LZF.
                Err(_) => literal_lzf(&raw),
            };
            out.extend_from_slice(&(compressed.len() as u32).to_le_bytes());
            out.extend_from_slice(&(raw.len() as u32).to_le_bytes());
            out.extend_from_slice(&compressed);
        }
    }
    Ok(out)
}

/// LZF stream made only of literal runs (control byte `len − 1`, at most 32 bytes each).
fn literal_lzf(raw: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(raw.len() + raw.len() / 32 + 1);
    for chunk in raw.chunks(32) {
        out.push((chunk.len() - 1) as u8);
        out.extend_from_slice(chunk);
    }
    out
}

/// Writes points to a PCD file.
pub fn write_pcd(path: &Path, points: &[Point], encoding: PcdEncoding) -> Result<()> {
    let bytes = encode_pcd(points, encoding)?;
    let mut f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    f.write_all(&bytes).map_err(|e| Error::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Vec<Point> {
        (0..50)
            .map(|i| {
                let mut p = Point::from_xyz(i as f32 * 0.37 - 3.0, 1.5, -0.25 * i as f32, i as f32);
                p.ring = (i % 32) as u16;
                p.time_offset_s = i as f32 * 1e-4;
                p
            })
            .collect()
    }

    #[test]
    fn round_trip_all_encodings() {
        let pts = sample();
        for enc in [
            PcdEncoding::Ascii,
            PcdEncoding::Binary,
            PcdEncoding::BinaryCompressed,
        ] {
            let bytes = encode_pcd(&pts, enc).unwrap();
            let cloud = parse_pcd(&bytes, "mem").unwrap();
            assert_eq!(cloud.points, pts, "{enc:?}");
            assert!(cloud.has_ring && cloud.has_time);
            assert_eq!(cloud.num_records, 50);
        }
        // Incompressible tiny cloud takes the literal path.
        let one = vec![Point::from_xyz(1.0, 2.0, 3.0, 4.0)];
        let bytes = encode_pcd(&one, PcdEncoding::BinaryCompressed).unwrap();
        assert_eq!(parse_pcd(&bytes, "mem").unwrap().points, one);
    }

    #[test]
    fn hand_written_ascii_with_extra_fields_and_trailing_bytes() {
        let text = "VERSION .7\nFIELDS rgb x y z ring\nSIZE 4 4 4 8 1\nTYPE U F F F U\n\
                    COUNT 1 1 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n\
                    7 1 2 3 5\n8 nan 0 0 1\n9 9 9 9 9\n";
        let c = parse_pcd(text.as_bytes(), "a.pcd").unwrap();
        // Record 1 has a NaN and is dropped; the third line is beyond POINTS.
        assert_eq!(c.points.len(), 1);
        assert_eq!(c.record_index, vec![0]);
        assert_eq!(
            (c.points[0].x, c.points[0].z, c.points[0].ring),
            (1.0, 3.0, 5)
        );
    }

    #[test]
    fn binary_reads_exactly_points_records() {
        let mut bytes = encode_pcd(&sample(), PcdEncoding::Binary).unwrap();
        bytes.extend_from_slice(&[0xAB; 3906]);
        assert_eq!(parse_pcd(&bytes, "m").unwrap().points.len(), 50);
    }

    #[test]
    fn errors_name_file_and_offset() {
        let bytes = encode_pcd(&sample(), PcdEncoding::Binary).unwrap();
        let err = parse_pcd(&bytes[..bytes.len() - 5], "cut.pcd")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("cut.pcd: byte") && err.contains("truncated"),
            "{err}"
        );
        let err = parse_pcd(
            b"FIELDS a b\nSIZE 4 4\nTYPE F F\nPOINTS 1\nDATA binary\n",
            "f.pcd",
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("lack one of x, y, z"), "{err}");
        let err = parse_pcd(b"FIELDS x\nSIZE 4\n", "h.pcd")
            .unwrap_err()
            .to_string();
        assert!(err.contains("DATA"), "{err}");
        let mut c = encode_pcd(&sample(), PcdEncoding::BinaryCompressed).unwrap();
        let n = c.len();
        c[n - 10] ^= 0xFF;
        c[n - 20] ^= 0xFF;
        // Corruption is an error or a differing cloud, never a panic.
        let _ = parse_pcd(&c, "z.pcd");
    }

    fn header(fields: &str, extra: &str, data: &str) -> String {
        let n = fields.split_whitespace().count();
        format!(
            "FIELDS {fields}\nSIZE {}\nTYPE {}\nCOUNT {}\n{extra}DATA {data}\n",
            vec!["4"; n].join(" "),
            vec!["F"; n].join(" "),
            vec!["1"; n].join(" ")
        )
    }

    fn err_of(bytes: &[u8]) -> String {
        parse_pcd(bytes, "bad.pcd").unwrap_err().to_string()
    }

    #[test]
    fn lying_counts_are_errors_before_any_allocation() {
        // 1 MB of data that claims 10⁹ records: an error, not a 12 GB allocation.
        let mut b = header(
            "x y z",
            "WIDTH 1000000000\nHEIGHT 1\nPOINTS 1000000000\n",
            "binary",
        )
        .into_bytes();
        b.extend(vec![0u8; 1 << 20]);
        let e = err_of(&b);
        assert!(
            e.contains("bad.pcd: byte") && e.contains("POINTS 1000000000"),
            "{e}"
        );
        // u64::MAX records: overflow of the byte count, not a capacity-overflow panic.
        let max = u64::MAX;
        for data in ["binary", "ascii", "binary_compressed"] {
            let e = err_of(header("x y z", &format!("POINTS {max}\n"), data).as_bytes());
            assert!(
                e.contains("bad.pcd") && e.contains(&max.to_string()),
                "{data}: {e}"
            );
        }
        // HEIGHT 4·10⁹ without POINTS.
        let e = err_of(header("x y z", "WIDTH 1\nHEIGHT 4000000000\n", "binary").as_bytes());
        assert!(e.contains("4000000000"), "{e}");
        // An ascii file with a huge count and three short lines.
        let mut a = header("x y z", "POINTS 4000000000\n", "ascii");
        a.push_str("1 2 3\n4 5 6\n7 8 9\n");
        let e = err_of(a.as_bytes());
        assert!(e.contains("ascii data holds 18 bytes"), "{e}");
        // A compressed header whose uncompressed size matches the lie but not the data.
        let mut c = header("x y z", "POINTS 100000000\n", "binary_compressed").into_bytes();
        c.extend_from_slice(&10u32.to_le_bytes());
        c.extend_from_slice(&1_200_000_000u32.to_le_bytes());
        c.extend(vec![0u8; 10]);
        let e = err_of(&c);
        assert!(e.contains("more than 10 compressed bytes"), "{e}");
    }

    #[test]
    fn inconsistent_headers_are_errors() {
        let e = err_of(header("x y z", "WIDTH 3\nHEIGHT 2\nPOINTS 5\n", "ascii").as_bytes());
        assert!(
            e.contains("POINTS 5 differs from WIDTH 3 × HEIGHT 2 = 6"),
            "{e}"
        );
        // WIDTH × HEIGHT wraps to exactly POINTS in 64 bits: still refused.
        let e = err_of(
            header(
                "x y z",
                "WIDTH 4294967296\nHEIGHT 4294967297\nPOINTS 4294967296\n",
                "ascii",
            )
            .as_bytes(),
        );
        assert!(e.contains("overflows"), "{e}");
        let e = err_of(
            b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 0 1\nPOINTS 1\nDATA ascii\n1 2 3\n",
        );
        assert!(e.contains("field 'y' has COUNT 0"), "{e}");
        let mut a = header("x y z", "WIDTH 2\nPOINTS 2\n", "ascii");
        a.push_str("1 2 3\n4 5 6 7\n");
        let e = err_of(a.as_bytes());
        assert!(
            e.contains("data line 2 has 4 values, the fields need 3"),
            "{e}"
        );
    }
}
