//! Reader for segment folders in the LiDARNet layout: `ROOT/<Class>/<name>.csv`, each CSV with a
//! header and columns `origin_x,origin_y,origin_z,relative_x,relative_y,relative_z,object,...`.
//! Points in, `(class, points)` out.
//!
//! LiDARNet does not state its units; a pedestrian spans about 8.3 units vertically (median over
//! its 110 pedestrians), so a unit is about 0.2 m. [`read_segment_csv`] scales the coordinates by
//! `unit_m` (metres per unit) so the size-dependent features (f5, f7, f8) come out in metres. The
//! second axis is vertical there; that does not change any feature (all eight are invariant to a
//! permutation of the axes).

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// One segment read from a CSV.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentFile {
    /// The class: the name of the folder the file is in.
    pub class: String,
    /// The file.
    pub path: PathBuf,
    /// The points (`origin_*` columns times `unit_m`), metres.
    pub points: Vec<[f64; 3]>,
}

/// Reads the `origin_x, origin_y, origin_z` columns of one segment CSV, times `unit_m`.
pub fn read_segment_csv(path: &Path, unit_m: f64) -> Result<Vec<[f64; 3]>> {
    let text = crate::error::read_regular_text(path)?;
    parse_segment_csv(&text, &path.display().to_string(), unit_m)
}

/// As [`read_segment_csv`], from the file's text; `name` (the file) is used in errors.
pub fn parse_segment_csv(text: &str, name: &str, unit_m: f64) -> Result<Vec<[f64; 3]>> {
    let mut lines = text.lines().enumerate();
    let (_, header) = lines
        .next()
        .ok_or_else(|| Error::format(format!("{name}: line 1"), "empty file"))?;
    let cols: Vec<&str> = header.split(',').map(|s| s.trim()).collect();
    let idx = |col: &str| {
        cols.iter().position(|c| *c == col).ok_or_else(|| {
            Error::format(
                format!("{name}: line 1"),
                format!("header lacks column '{col}'"),
            )
        })
    };
    let (ix, iy, iz) = (idx("origin_x")?, idx("origin_y")?, idx("origin_z")?);
    let mut pts = Vec::new();
    for (ln, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != cols.len() {
            // A short or long row is a cut or merged line: its origin columns may belong to
            // another point.
            return Err(Error::format(
                format!("{name}: line {}", ln + 1),
                format!("{} fields, the header has {}", f.len(), cols.len()),
            ));
        }
        // In metres, so that a large value times the unit cannot overflow to infinity.
        let get = |i: usize| -> Result<f64> {
            let s = f.get(i).map(|s| s.trim()).unwrap_or("");
            s.parse::<f64>()
                .ok()
                .map(|v| v * unit_m)
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    Error::format(
                        format!("{name}: line {}", ln + 1),
                        format!("column {} ('{s}') is not a finite number", i + 1),
                    )
                })
        };
        pts.push([get(ix)?, get(iy)?, get(iz)?]);
    }
    if pts.is_empty() {
        // Counted, an empty file would be a segment of zero points in every statistic.
        return Err(Error::format(
            format!("{name}: line 2"),
            "no points (a header only)",
        ));
    }
    Ok(pts)
}

/// Reads every `ROOT/<Class>/*.csv`, sorted by class then file name.
pub fn read_segment_folder(root: &Path, unit_m: f64) -> Result<Vec<SegmentFile>> {
    let mut out = Vec::new();
    let mut classes: Vec<PathBuf> = std::fs::read_dir(root)
        .map_err(|e| Error::io(root, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    classes.sort();
    for dir in classes {
        let class = dir
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .map_err(|e| Error::io(&dir, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "csv"))
            .collect();
        files.sort();
        for path in files {
            let points = read_segment_csv(&path, unit_m)?;
            out.push(SegmentFile {
                class: class.clone(),
                path,
                points,
            });
        }
    }
    if out.is_empty() {
        return Err(Error::invalid(
            root.display().to_string(),
            "no <Class>/*.csv segment files found",
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str =
        "origin_x,origin_y,origin_z,relative_x,relative_y,relative_z,object,complexity\n";

    fn read(body: &str) -> Result<Vec<[f64; 3]>> {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("seg.csv");
        std::fs::write(&path, format!("{HEADER}{body}")).expect("write");
        read_segment_csv(&path, 0.5)
    }

    #[test]
    fn origins_are_scaled_to_metres() {
        let pts = read("2,4,-6,0,0,0,pedestrian,1\n\n1,1,1,0,0,0,pedestrian,1\n").unwrap();
        assert_eq!(pts, vec![[1.0, 2.0, -3.0], [0.5, 0.5, 0.5]]);
    }

    #[test]
    fn corrupt_files_are_errors_naming_the_line() {
        let e = read("1,2,3,0,0,0,pedestrian,1\n1,2,3\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 3") && e.contains("3 fields, the header has 8"),
            "{e}"
        );
        let e = read("1,x,3,0,0,0,pedestrian,1\n").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("('x')"), "{e}");
        let e = read("1,NaN,3,0,0,0,pedestrian,1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a finite number"), "{e}");
        let e = read("").unwrap_err().to_string();
        assert!(e.contains("no points"), "{e}");
    }
}
