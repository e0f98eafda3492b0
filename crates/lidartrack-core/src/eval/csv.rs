//! `frame,id,x,y` CSV files for [`Row`]s.
//!
//! In: a CSV file whose header names at least the columns `frame`, `id`, `x`, `y` (or `x_m`,
//! `y_m`; any order, surrounding spaces allowed, extra columns ignored); `x`, `y` in metres. Out: [`Row`]s in file
//! order. Errors name the file and the line. [`write_rows`] writes the same format.

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};
use crate::eval::Row;

/// Reads a `frame,id,x,y` CSV file.
pub fn read_rows(path: &Path) -> Result<Vec<Row>> {
    let file = crate::error::open_regular_file(path)?;
    read_rows_from(file, &path.display().to_string())
}

/// Reads a ground-truth file as [`read_rows`] does, refusing one without rows: with no ground
/// truth every metric is NaN (or 0), nothing is scored, and a caller printing the figures
/// would hide that.
pub fn read_truth(path: &Path) -> Result<Vec<Row>> {
    let rows = read_rows(path)?;
    if rows.is_empty() {
        return Err(Error::format(
            path.display().to_string(),
            "no ground-truth rows (a header only): nothing to score",
        ));
    }
    Ok(rows)
}

/// Reads `frame,id,x,y` CSV from any reader; `name` is used in error messages.
pub fn read_rows_from(reader: impl std::io::Read, name: &str) -> Result<Vec<Row>> {
    let mut rdr = ::csv::ReaderBuilder::new()
        .trim(::csv::Trim::All)
        .flexible(false)
        .from_reader(reader);
    let headers = rdr
        .headers()
        .map_err(|e| Error::format(format!("{name}: line 1"), format!("bad header: {e}")))?
        .clone();
    // `x_m`, `y_m` (the simulator's ground_truth.csv, the units-in-names rule) count as `x`, `y`.
    let col = |want: &str| -> Result<usize> {
        let alias = format!("{want}_m");
        let found = headers.iter().position(|h| h == want);
        let found = found.or_else(|| {
            (want == "x" || want == "y")
                .then(|| headers.iter().position(|h| h == alias))
                .flatten()
        });
        found.ok_or_else(|| {
            Error::format(
                format!("{name}: line 1"),
                format!(
                    "header must name the columns frame,id,x,y (or x_m,y_m); `{want}` is missing (header: {})",
                    headers.iter().collect::<Vec<_>>().join(",")
                ),
            )
        })
    };
    let (cf, ci, cx, cy) = (col("frame")?, col("id")?, col("x")?, col("y")?);
    let mut rows = Vec::new();
    let mut lines = Vec::new();
    let mut record = ::csv::StringRecord::new();
    loop {
        let more = rdr.read_record(&mut record).map_err(|e| {
            let line = e.position().map(|p| p.line()).unwrap_or(0);
            Error::format(format!("{name}: line {line}"), e.to_string())
        })?;
        if !more {
            break;
        }
        let line = record.position().map(|p| p.line()).unwrap_or(0);
        let loc = || format!("{name}: line {line}");
        let field = |c: usize, what: &str| -> Result<&str> {
            record
                .get(c)
                .ok_or_else(|| Error::format(loc(), format!("no `{what}` field")))
        };
        let int = |c: usize, what: &str| -> Result<i64> {
            let s = field(c, what)?;
            crate::text::integer(s).ok_or_else(|| {
                Error::format(loc(), format!("`{what}` must be an integer, got `{s}`"))
            })
        };
        let real = |c: usize, what: &str| -> Result<f64> {
            let s = field(c, what)?;
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(Error::format(
                    loc(),
                    format!("`{what}` must be a finite number of metres, got `{s}`"),
                )),
            }
        };
        rows.push(Row {
            frame: int(cf, "frame")?,
            id: int(ci, "id")?,
            x_m: real(cx, "x")?,
            y_m: real(cy, "y")?,
        });
        lines.push(line);
    }
    check_unique(&rows, &lines, name)?;
    Ok(rows)
}

/// Refuses a `(frame, id)` pair that occurs twice; `lines[i]` is the line of `rows[i]`.
fn check_unique(rows: &[Row], lines: &[u64], name: &str) -> Result<()> {
    let mut seen = std::collections::HashMap::with_capacity(rows.len());
    for (i, r) in rows.iter().enumerate() {
        if let Some(first) = seen.insert((r.frame, r.id), i) {
            return Err(Error::format(
                format!("{name}: line {}", lines[i]),
                format!(
                    "(frame {}, id {}) occurs twice (first on line {})",
                    r.frame, r.id, lines[first]
                ),
            ));
        }
    }
    Ok(())
}

/// Writes rows as `frame,id,x,y` CSV (positions with 6 decimals, millimetre-fine and more).
pub fn write_rows(path: &Path, rows: &[Row]) -> Result<()> {
    let file = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    let mut w = std::io::BufWriter::new(file);
    let io = |e| Error::io(path, e);
    writeln!(w, "frame,id,x,y").map_err(io)?;
    for r in rows {
        writeln!(w, "{},{},{:.6},{:.6}", r.frame, r.id, r.x_m, r.y_m).map_err(io)?;
    }
    w.flush().map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_extra_columns_in_any_order() {
        let text = "x, y ,frame,score,id\n1.5,2,0,0.9,7\n-1,3.25,1,0.1,8\n";
        let rows = read_rows_from(text.as_bytes(), "t.csv").unwrap();
        assert_eq!(
            rows,
            vec![
                Row {
                    frame: 0,
                    id: 7,
                    x_m: 1.5,
                    y_m: 2.0
                },
                Row {
                    frame: 1,
                    id: 8,
                    x_m: -1.0,
                    y_m: 3.25
                }
            ]
        );
    }

    #[test]
    fn a_ground_truth_without_rows_is_an_error() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("gt.csv");
        std::fs::write(&p, "frame,id,x,y\n").unwrap();
        assert!(read_rows(&p).unwrap().is_empty());
        let e = read_truth(&p).unwrap_err().to_string();
        assert!(
            e.contains("gt.csv") && e.contains("no ground-truth rows"),
            "{e}"
        );
        std::fs::write(&p, "frame,id,x,y\n0,1,2.5,3\n").unwrap();
        assert_eq!(read_truth(&p).unwrap().len(), 1);
    }

    #[test]
    fn errors_name_file_and_line() {
        let e = read_rows_from("frame,id,x\n0,1,2\n".as_bytes(), "a.csv").unwrap_err();
        assert!(e.to_string().contains("a.csv: line 1") && e.to_string().contains("`y`"));
        let e = read_rows_from("frame,id,x,y\n0,1,2,3\n1,1,zz,3\n".as_bytes(), "b.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("b.csv: line 3") && e.contains("`x`"), "{e}");
        let e = read_rows_from("frame,id,x,y\n0,1,2,3\n0,1,2\n".as_bytes(), "c.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("c.csv: line 3"), "{e}");
        let e = read_rows_from("frame,id,x,y\n0,1,2,3\n0,1,5,3\n".as_bytes(), "d.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("d.csv: line 3") && e.contains("twice"), "{e}");
        let e = read_rows_from("frame,id,x,y\n0.5,1,2,3\n".as_bytes(), "e.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("e.csv: line 2") && e.contains("integer"), "{e}");
    }

    #[test]
    fn write_then_read_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.csv");
        let rows = vec![
            Row {
                frame: 3,
                id: -1,
                x_m: 1.0 / 3.0,
                y_m: -2.5,
            },
            Row {
                frame: 4,
                id: 2,
                x_m: 0.0,
                y_m: 1e3,
            },
        ];
        write_rows(&p, &rows).unwrap();
        let back = read_rows(&p).unwrap();
        assert_eq!(back.len(), 2);
        assert!((back[0].x_m - 1.0 / 3.0).abs() < 1e-6);
        assert_eq!((back[1].frame, back[1].id, back[1].y_m), (4, 2, 1000.0));
    }

    #[test]
    fn simulator_ground_truth_columns_are_read() {
        // The header `simulate` writes to ground_truth.csv.
        let text =
            "frame,time_s,id,class,x_m,y_m,z_m,visible_points\n3,0.3,7,person,1.5,-2.0,0.9,40\n";
        let rows = read_rows_from(text.as_bytes(), "ground_truth.csv").unwrap();
        assert_eq!(rows.len(), 1);
        assert_eq!((rows[0].frame, rows[0].id), (3, 7));
        assert_eq!((rows[0].x_m, rows[0].y_m), (1.5, -2.0));
    }
}
