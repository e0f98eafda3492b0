//! `evaluate_json`: ground truth and tracks in (CSV paths or `(N, 4)` frame, id, x, y
//! arrays), the metrics out as the JSON text `lidartrack eval --json` prints.

use std::path::PathBuf;

use lidartrack::eval::{self, HotaSimilarity, MetricsOptions, Row};
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;

use crate::convert::{err, invalid};

fn hota_of(name: &str) -> PyResult<HotaSimilarity> {
    name.parse().map_err(|m: String| invalid("hota_sim", m))
}

fn rows_of(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<Row>> {
    let a = a.as_array();
    if a.dim().1 != 4 {
        return Err(invalid(
            name,
            format!("expected (N, 4) frame, id, x, y, got {:?}", a.dim()),
        ));
    }
    a.outer_iter()
        .enumerate()
        .map(|(i, r)| {
            let whole = |v: f64| v.is_finite() && v.fract() == 0.0 && v.abs() < 9.0e15;
            if !(whole(r[0]) && whole(r[1])) {
                return Err(invalid(
                    name,
                    format!(
                        "row {i}: frame and id must be whole numbers, got {} {}",
                        r[0], r[1]
                    ),
                ));
            }
            Ok(Row {
                frame: r[0] as i64,
                id: r[1] as i64,
                x_m: r[2],
                y_m: r[3],
            })
        })
        .collect()
}

/// Metrics of `tracks` against `gt`, as `lidartrack eval --json` prints them (the JSON text).
/// Each of `gt` / `tracks` is a CSV path (`frame,id,x,y`) or an (N, 4) float64 array.
#[pyfunction]
#[pyo3(signature = (gt_path=None, tracks_path=None, gt_rows=None, track_rows=None, max_dist_m=1.0, hota_sim="half"))]
pub(crate) fn evaluate_json(
    py: Python<'_>,
    gt_path: Option<PathBuf>,
    tracks_path: Option<PathBuf>,
    gt_rows: Option<PyReadonlyArray2<'_, f64>>,
    track_rows: Option<PyReadonlyArray2<'_, f64>>,
    max_dist_m: f64,
    hota_sim: &str,
) -> PyResult<String> {
    let load = |path: Option<PathBuf>, rows: Option<PyReadonlyArray2<'_, f64>>, name: &str| match (
        path, rows,
    ) {
        // The ground truth as `eval` reads it (a file without rows is an error).
        (Some(p), None) if name == "gt" => eval::csv::read_truth(&p).map_err(err),
        (Some(p), None) => eval::csv::read_rows(&p).map_err(err),
        (None, Some(r)) => rows_of(&r, name),
        _ => Err(invalid(name, "give a CSV path or an (N, 4) array")),
    };
    let gt = load(gt_path, gt_rows, "gt")?;
    let hyp = load(tracks_path, track_rows, "tracks")?;
    let opts = MetricsOptions {
        max_dist_m,
        hota_similarity: hota_of(hota_sim)?,
    };
    let m = py
        .detach(|| eval::evaluate(&gt, &hyp, &opts))
        .map_err(err)?;
    serde_json::to_string(&m).map_err(|e| invalid("metrics", e.to_string()))
}
