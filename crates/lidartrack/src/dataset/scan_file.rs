//! Scan files for detection runs: a `.pcd` or KITTI `.bin` path in, a [`Scan`] with rings out
//! (inferred from elevation when the file has none, see [`crate::sensor::rings`]), plus the record map
//! needed to write per-record outputs in input order. Also [`resample`], which thins or densifies
//! a real scan for scaling measurements.

use std::path::Path;

use crate::error::Result;
use crate::formats::{kitti_bin, pcd};
use crate::types::{Point, Scan, SensorModel};

/// A scan read from a file.
#[derive(Debug, Clone)]
pub struct ScanFile {
    /// The scan (finite points only, in record order).
    pub scan: Scan,
    /// For each point of the scan, its record index in the file.
    pub record_index: Vec<u32>,
    /// Number of records in the file (points plus dropped non-finite records).
    pub num_records: usize,
    /// True when rings were inferred from elevation.
    pub rings_inferred: bool,
}

/// Reads a `.pcd` or `.bin` (KITTI) file; rings are inferred for `sensor` when the file has none.
pub fn read_scan_file(path: &Path, sensor: SensorModel) -> Result<ScanFile> {
    let is_bin = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("bin"));
    let (mut points, record_index, num_records, has_ring) = if is_bin {
        let pts = kitti_bin::read(path)?;
        let n = pts.len();
        require_points(&path.display().to_string(), n, n)?;
        (pts, (0..n as u32).collect(), n, false)
    } else {
        let c = pcd::read_pcd(path)?;
        require_points(&path.display().to_string(), c.points.len(), c.num_records)?;
        (c.points, c.record_index, c.num_records, c.has_ring)
    };
    let rings_inferred = !has_ring && crate::sensor::rings::infer_rings(&mut points, sensor);
    Ok(ScanFile {
        scan: Scan {
            timestamp_s: 0.0,
            sensor,
            points,
            partial: false,
        },
        record_index,
        num_records,
        rings_inferred,
    })
}

/// Refuses a scan file (`name`) of which no point can be used: `points` finite points out of
/// `records` records. An empty file or one whose every point is NaN or Inf held nothing, and a
/// run of it would report "0 points, 0 segments" as if the scene were empty (issue 32).
pub fn require_points(name: &str, points: usize, records: usize) -> Result<()> {
    if points > 0 {
        return Ok(());
    }
    let why = if records == 0 {
        "the file holds no point record".to_string()
    } else {
        format!("all {records} records have a non-finite coordinate (NaN or Inf)")
    };
    Err(crate::error::Error::format(
        name,
        format!("no usable point: {why}"),
    ))
}

/// A scan with about `factor` times the points: `factor < 1` keeps every k-th point
/// (`k = round(1/factor)`); `factor > 1` inserts `round(factor) − 1` points between each point and
/// the next one of the same ring when they are within 0.5 m (otherwise copies shifted by 1 mm),
/// which mimics a sensor with a finer azimuth step. Rings are kept.
pub fn resample(points: &[Point], factor: f64) -> Vec<Point> {
    if factor <= 0.0 || points.is_empty() {
        return Vec::new();
    }
    if factor < 1.0 {
        let k = (1.0 / factor).round().max(1.0) as usize;
        return points.iter().step_by(k).copied().collect();
    }
    let m = factor.round().max(1.0) as usize;
    // Next point of the same ring in record order.
    let max_ring = points.iter().map(|p| p.ring as usize).max().unwrap_or(0);
    let mut last_of_ring = vec![usize::MAX; max_ring + 1];
    let mut next = vec![usize::MAX; points.len()];
    for (i, p) in points.iter().enumerate().rev() {
        next[i] = last_of_ring[p.ring as usize];
        last_of_ring[p.ring as usize] = i;
    }
    let mut out = Vec::with_capacity(points.len() * m);
    for (i, p) in points.iter().enumerate() {
        out.push(*p);
        for s in 1..m {
            let t = s as f32 / m as f32;
            let q = match next[i] {
                j if j != usize::MAX => {
                    let q = &points[j];
                    let d2 = (q.x - p.x).powi(2) + (q.y - p.y).powi(2) + (q.z - p.z).powi(2);
                    if d2 < 0.25 {
                        Some(*q)
                    } else {
                        None
                    }
                }
                _ => None,
            };
            let mut np = match q {
                Some(q) => Point::from_xyz(
                    p.x + t * (q.x - p.x),
                    p.y + t * (q.y - p.y),
                    p.z + t * (q.z - p.z),
                    p.intensity,
                ),
                None => Point::from_xyz(p.x + 0.001 * s as f32, p.y, p.z, p.intensity),
            };
            np.ring = p.ring;
            out.push(np);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_without_a_usable_point_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let bin = d.path().join("empty.bin");
        std::fs::write(&bin, []).unwrap();
        let e = read_scan_file(&bin, SensorModel::Hdl64e)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("empty.bin") && e.contains("no point record"),
            "{e}"
        );
        let nan = d.path().join("nan.pcd");
        std::fs::write(
            &nan,
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\n\
             HEIGHT 1\nPOINTS 2\nDATA ascii\nnan 1 1\n1 inf 1\n",
        )
        .unwrap();
        let e = read_scan_file(&nan, SensorModel::Hdl32e)
            .unwrap_err()
            .to_string();
        assert!(e.contains("nan.pcd") && e.contains("all 2 records"), "{e}");
    }

    #[test]
    fn resample_counts_and_midpoints() {
        let mut pts: Vec<Point> = (0..10)
            .map(|i| Point::from_xyz(i as f32 * 0.1, 0.0, 0.0, 0.0))
            .collect();
        for p in &mut pts {
            p.ring = 3;
        }
        assert_eq!(resample(&pts, 0.5).len(), 5);
        let d = resample(&pts, 2.0);
        assert_eq!(d.len(), 20);
        assert!((d[1].x - 0.05).abs() < 1e-6 && d[1].ring == 3);
        assert_eq!(resample(&pts, 4.0).len(), 40);
    }
}
