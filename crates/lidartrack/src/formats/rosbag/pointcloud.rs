//! `sensor_msgs/msg/PointCloud2` → [`Scan`]: maps whatever field layout a driver chose onto
//! lidartrack's [`Point`].
//!
//! Fields are found by their common names: `x`, `y`, `z` (required); intensity as `intensity`,
//! `i` or `reflectivity`; ring as `ring`, `channel`, `laser_id` or `line` (taken as given: most
//! drivers number rings from the lowest beam up, as lidartrack does); per-point time as `time`,
//! `t`, `timestamp`, `time_stamp`, `time_offset` or `offset_time`. Any numeric datatype is
//! accepted for every field, in either byte order, with any padding between fields.
//!
//! Time units are recognised by datatype and size, because drivers disagree: floating-point times
//! are seconds (the ROS velodyne driver's `time`, Hesai's `timestamp`), integer times nanoseconds
//! (Ouster's `t`, Nebula's `time_stamp`); a value above 1e8 s or 1e15 ns is an absolute epoch time
//! (Livox, Hesai) and the header stamp is subtracted from it. The scan's timestamp is then the
//! earliest point time, and point time offsets count from it (so they are ≥ 0 even for drivers
//! that stamp the end of the sweep).
//!
//! Points with a non-finite coordinate (organised clouds mark missing returns with NaN) or exactly
//! at the origin (Ouster's "no return") are dropped.

use super::cdr::PointCloud2;
use crate::types::{Point, Scan, SensorModel};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Kind {
    fn from_code(code: u8) -> Option<Kind> {
        Some(match code {
            1 => Kind::I8,
            2 => Kind::U8,
            3 => Kind::I16,
            4 => Kind::U16,
            5 => Kind::I32,
            6 => Kind::U32,
            7 => Kind::F32,
            8 => Kind::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Kind::I8 | Kind::U8 => 1,
            Kind::I16 | Kind::U16 => 2,
            Kind::I32 | Kind::U32 | Kind::F32 => 4,
            Kind::F64 => 8,
        }
    }

    fn is_float(self) -> bool {
        matches!(self, Kind::F32 | Kind::F64)
    }
}

#[derive(Debug, Clone, Copy)]
struct Field {
    offset: usize,
    kind: Kind,
}

impl Field {
    /// Reads the field from a point record already checked to be long enough.
    #[inline]
    fn read(&self, rec: &[u8], big: bool) -> f64 {
        let b = &rec[self.offset..self.offset + self.kind.size()];
        macro_rules! get {
            ($t:ty, $n:expr) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(b);
                if big {
                    <$t>::from_be_bytes(a) as f64
                } else {
                    <$t>::from_le_bytes(a) as f64
                }
            }};
        }
        match self.kind {
            Kind::I8 => b[0] as i8 as f64,
            Kind::U8 => b[0] as f64,
            Kind::I16 => get!(i16, 2),
            Kind::U16 => get!(u16, 2),
            Kind::I32 => get!(i32, 4),
            Kind::U32 => get!(u32, 4),
            Kind::F32 => get!(f32, 4),
            Kind::F64 => get!(f64, 8),
        }
    }
}

/// The fields lidartrack uses, located in a PointCloud2's record layout.
#[derive(Debug, Clone)]
pub struct CloudLayout {
    x: Field,
    y: Field,
    z: Field,
    intensity: Option<Field>,
    ring: Option<Field>,
    time: Option<Field>,
    point_step: usize,
    big_endian: bool,
}

impl CloudLayout {
    /// Locates the fields; the error says which field is missing or malformed.
    pub fn new(pc: &PointCloud2) -> Result<Self, String> {
        let point_step = pc.point_step as usize;
        let find = |names: &[&str]| -> Result<Option<Field>, String> {
            for name in names {
                if let Some(f) = pc.fields.iter().find(|f| f.name == *name) {
                    let kind = Kind::from_code(f.datatype).ok_or_else(|| {
                        format!("field '{}' has unknown datatype {}", f.name, f.datatype)
                    })?;
                    if f.offset as usize + kind.size() > point_step {
                        return Err(format!(
                            "field '{}' (offset {}, {} bytes) does not fit in point_step {}",
                            f.name,
                            f.offset,
                            kind.size(),
                            point_step
                        ));
                    }
                    return Ok(Some(Field {
                        offset: f.offset as usize,
                        kind,
                    }));
                }
            }
            Ok(None)
        };
        let names: Vec<&str> = pc.fields.iter().map(|f| f.name.as_str()).collect();
        let need = |n: &str| -> Result<Field, String> {
            find(&[n])?.ok_or_else(|| {
                format!(
                    "PointCloud2 has no '{n}' field (fields: {}); lidartrack needs x, y and z",
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        names.join(", ")
                    }
                )
            })
        };
        Ok(Self {
            x: need("x")?,
            y: need("y")?,
            z: need("z")?,
            intensity: find(&["intensity", "i", "reflectivity"])?,
            ring: find(&["ring", "channel", "laser_id", "line"])?,
            time: find(&[
                "time",
                "t",
                "timestamp",
                "time_stamp",
                "time_offset",
                "offset_time",
            ])?,
            point_step,
            big_endian: pc.is_bigendian,
        })
    }

    /// True when the cloud carries per-point times.
    pub fn has_time(&self) -> bool {
        self.time.is_some()
    }

    /// True when the cloud carries ring numbers.
    pub fn has_ring(&self) -> bool {
        self.ring.is_some()
    }
}

/// Converts a decoded PointCloud2 into a scan, appending points to `points` (cleared first).
/// Returns the scan timestamp, seconds.
pub fn decode_points(
    pc: &PointCloud2,
    layout: &CloudLayout,
    points: &mut Vec<Point>,
) -> Result<f64, String> {
    points.clear();
    let (h, w) = (pc.height as usize, pc.width as usize);
    let step = layout.point_step;
    let row_step = pc.row_step as usize;
    if h > 0 && w > 0 {
        if step == 0 || row_step < w.saturating_mul(step) {
            return Err(format!(
                "inconsistent layout: width {w} × point_step {step} exceeds row_step {row_step}"
            ));
        }
        let needed = (h - 1)
            .saturating_mul(row_step)
            .saturating_add(w.saturating_mul(step));
        if pc.data.len() < needed {
            return Err(format!(
                "data holds {} bytes, but {h} × {w} points of {step} bytes (row_step {row_step}) need {needed}",
                pc.data.len()
            ));
        }
    }
    let stamp_s = pc.header.stamp.as_secs_f64();
    let big = layout.big_endian;
    // Decide the time convention once per message, from the first point that has one.
    let mut time_scale = 1.0;
    let mut time_shift = 0.0;
    if let Some(tf) = layout.time {
        let scale = if tf.kind.is_float() { 1.0 } else { 1e-9 };
        time_scale = scale;
        if let Some(first) = (h > 0 && w > 0).then(|| tf.read(&pc.data[..step], big)) {
            let absolute = if tf.kind.is_float() {
                first > 1e15 || first > 1e8
            } else {
                first > 1e15
            };
            if absolute {
                if tf.kind.is_float() && first > 1e15 {
                    time_scale = 1e-9;
                }
                time_shift = -stamp_s;
            }
        }
    }
    points.reserve(h * w);
    let (mut min_t, mut max_t) = (f64::INFINITY, f64::NEG_INFINITY);
    // A cloud of zero width has no points, whatever its height and row_step say (the bounds
    // check above only holds for non-empty rows; found by the rosbag_cdr fuzz target).
    let rows = if w == 0 { 0 } else { h };
    for row in 0..rows {
        let row_data = &pc.data[row * row_step..row * row_step + w * step];
        for (col, rec) in row_data.chunks_exact(step).enumerate() {
            let x = layout.x.read(rec, big) as f32;
            let y = layout.y.read(rec, big) as f32;
            let z = layout.z.read(rec, big) as f32;
            if !(x.is_finite() && y.is_finite() && z.is_finite())
                || (x == 0.0 && y == 0.0 && z == 0.0)
            {
                continue;
            }
            let intensity = layout.intensity.map_or(0.0, |f| f.read(rec, big) as f32);
            let mut p = Point::from_xyz(x, y, z, intensity);
            if let Some(f) = layout.ring {
                p.ring = f.read(rec, big).clamp(0.0, u16::MAX as f64) as u16;
            }
            if let Some(f) = layout.time {
                // Relative to the header stamp, seconds; absolute times have the stamp removed.
                let t = (f.read(rec, big) * time_scale + time_shift) as f32;
                // A NaN time would pass `min` unnoticed and reach deskewing as a NaN offset.
                if !t.is_finite() {
                    return Err(format!(
                        "point {} (row {row}, column {col}) has a non-finite time",
                        row * w + col
                    ));
                }
                // The minimum of the stored f32 values, not of the f64 times: the earliest
                // point's f32 can round below its f64 time, and its offset would be negative.
                min_t = min_t.min(t as f64);
                max_t = max_t.max(t as f64);
                p.time_offset_s = t;
            }
            points.push(p);
        }
    }
    if layout.time.is_some() && min_t.is_finite() {
        // Offsets are stored as f32: a span beyond its range would become infinite.
        if !((max_t - min_t) as f32).is_finite() {
            return Err(format!(
                "point times span {:e} s, more than a scan's offsets can hold",
                max_t - min_t
            ));
        }
        for p in points.iter_mut() {
            p.time_offset_s = (p.time_offset_s as f64 - min_t) as f32;
        }
        Ok(stamp_s + min_t)
    } else {
        Ok(stamp_s)
    }
}

/// One PointCloud2 as a [`Scan`].
pub fn cloud_to_scan(pc: &PointCloud2, sensor: SensorModel) -> Result<Scan, String> {
    let layout = CloudLayout::new(pc)?;
    let mut points = Vec::new();
    let timestamp_s = decode_points(pc, &layout, &mut points)?;
    Ok(Scan {
        timestamp_s,
        sensor,
        points,
        partial: false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::rosbag::cdr::{Header, PointField};

    /// The bytes of `x y z time` F32 records.
    fn records(points: &[[f32; 4]]) -> Vec<u8> {
        points
            .iter()
            .flat_map(|r| r.iter().flat_map(|v| v.to_le_bytes()))
            .collect()
    }

    /// One row of the records in `data`.
    fn cloud(data: &[u8]) -> PointCloud2<'_> {
        let field = |name: &str, offset: u32| PointField {
            name: name.into(),
            offset,
            datatype: 7,
            count: 1,
        };
        PointCloud2 {
            header: Header::default(),
            height: 1,
            width: (data.len() / 16) as u32,
            fields: vec![
                field("x", 0),
                field("y", 4),
                field("z", 8),
                field("time", 12),
            ],
            is_bigendian: false,
            point_step: 16,
            row_step: data.len() as u32,
            data,
            is_dense: true,
        }
    }

    /// Seen while writing the `rosbag_cdr` fuzz target's property (time offsets finite and
    /// ≥ 0): a NaN or infinite point time gave the scan a NaN or infinite offset, silently.
    #[test]
    fn a_cloud_of_zero_width_has_no_points_whatever_its_rows_say() {
        let data = records(&[[1.0, 2.0, 3.0, 0.01]]);
        let mut pc = cloud(&data);
        // Found by the rosbag_cdr fuzz target: height 3, width 0, rows 1024 bytes apart in a
        // shorter data block used to slice past its end.
        (pc.height, pc.width, pc.row_step) = (3, 0, 1024);
        let scan = cloud_to_scan(&pc, SensorModel::Vlp16).unwrap();
        assert!(scan.points.is_empty());
    }

    #[test]
    fn non_finite_point_times_are_errors() {
        for bad in [f32::NAN, f32::INFINITY] {
            let data = records(&[[1.0, 2.0, 3.0, 0.01], [4.0, 5.0, 6.0, bad]]);
            let e = cloud_to_scan(&cloud(&data), SensorModel::Vlp16).unwrap_err();
            assert!(
                e.contains("point 1 (row 0, column 1)") && e.contains("time"),
                "{e}"
            );
        }
        // f64 times (x, y, z as f32, time as f64: 20-byte records), each an f32, whose span no
        // f32 holds.
        let mut data = Vec::new();
        for (x, t) in [(1.0f32, -3e38f64), (2.0, 3e38)] {
            for v in [x, 1.0, 1.0] {
                data.extend_from_slice(&v.to_le_bytes());
            }
            data.extend_from_slice(&t.to_le_bytes());
        }
        let mut pc = cloud(&data);
        (pc.width, pc.point_step) = (2, 20);
        (pc.fields[3].offset, pc.fields[3].datatype) = (12, 8);
        let e = cloud_to_scan(&pc, SensorModel::Vlp16).unwrap_err();
        assert!(e.contains("span"), "{e}");
        // Found by the rosbag_cdr fuzz target: an f64 time whose f32 rounds down (0.7) gave
        // the earliest point a negative offset (-1.2e-8).
        let mut data = Vec::new();
        for t in [0.9f64, 0.7] {
            for v in [1.0f32, 1.0, 1.0] {
                data.extend_from_slice(&v.to_le_bytes());
            }
            data.extend_from_slice(&t.to_le_bytes());
        }
        let mut pc = cloud(&data);
        (pc.width, pc.point_step) = (2, 20);
        (pc.fields[3].offset, pc.fields[3].datatype) = (12, 8);
        let scan = cloud_to_scan(&pc, SensorModel::Vlp16).unwrap();
        assert_eq!(scan.points[1].time_offset_s, 0.0);
        assert!((scan.points[0].time_offset_s - 0.2).abs() < 1e-6);
        assert!((scan.timestamp_s - 0.7).abs() < 1e-6);
        // Finite times still give offsets from the earliest point.
        let data = records(&[[1.0, 2.0, 3.0, 0.03], [4.0, 5.0, 6.0, 0.01]]);
        let scan = cloud_to_scan(&cloud(&data), SensorModel::Vlp16).unwrap();
        assert!((scan.points[0].time_offset_s - 0.02).abs() < 1e-7);
        assert_eq!(scan.points[1].time_offset_s, 0.0);
    }
}
