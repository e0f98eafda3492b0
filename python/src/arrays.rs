//! numpy ↔ Rust for what several classes share: a `(N, 3|4)` point array and its rings in as
//! the library's `Point`s, a `(K, 4|5)` pose array in as a `PoseTrack` (and out again), and
//! track rows out as a dict of columns (those of `tracks.csv`).

use lidartrack::output::tracks::{status_str, TrackRow};
use lidartrack::sensor::rings;
use lidartrack::types::{Point, Pose, PoseTrack, SensorModel};
use numpy::{IntoPyArray, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{err, invalid};

/// Points from a `(N, 3|4)` float32 array (x, y, z[, intensity]); records with a non-finite
/// coordinate are dropped, as the PCD reader drops them. Returns the points and, for each, its
/// record (row) index.
pub(crate) fn points_of(a: &PyReadonlyArray2<'_, f32>) -> PyResult<(Vec<Point>, Vec<u32>)> {
    let a = a.as_array();
    let (n, cols) = a.dim();
    if !(cols == 3 || cols == 4) {
        return Err(invalid(
            "points",
            format!("expected an (N, 3) or (N, 4) array, got (N, {cols})"),
        ));
    }
    if n > u32::MAX as usize {
        return Err(invalid("points", format!("{n} rows: at most 2^32 - 1")));
    }
    let mut points = Vec::with_capacity(n);
    let mut record = Vec::with_capacity(n);
    let mut push = |i: usize, x: f32, y: f32, z: f32, intensity: f32| {
        if x.is_finite() && y.is_finite() && z.is_finite() {
            points.push(Point::from_xyz(x, y, z, intensity));
            record.push(i as u32);
        }
    };
    match a.as_slice() {
        // A C-contiguous array (what the Python wrapper passes): plain rows of 3 or 4 floats.
        Some(flat) => {
            for (i, r) in flat.chunks_exact(cols).enumerate() {
                push(i, r[0], r[1], r[2], if cols == 4 { r[3] } else { 0.0 });
            }
        }
        None => {
            for (i, r) in a.outer_iter().enumerate() {
                push(i, r[0], r[1], r[2], if cols == 4 { r[3] } else { 0.0 });
            }
        }
    }
    Ok((points, record))
}

/// Rings: the caller's (one per row), else inferred from elevation for `sensor` (as
/// `lidartrack detect` does for files without a ring field).
pub(crate) fn set_rings(
    points: &mut [Point],
    record: &[u32],
    rings_in: Option<PyReadonlyArray1<'_, u16>>,
    n_rows: usize,
    sensor: SensorModel,
) -> PyResult<bool> {
    match rings_in {
        Some(r) => {
            let r = r.as_array();
            if r.len() != n_rows {
                return Err(invalid(
                    "rings",
                    format!("{} values for {n_rows} points", r.len()),
                ));
            }
            for (p, &k) in points.iter_mut().zip(record) {
                p.ring = r[k as usize];
            }
            Ok(false)
        }
        None => {
            if points.is_empty() || rings::infer_rings(points, sensor) {
                Ok(true)
            } else {
                Err(invalid(
                    "rings",
                    format!(
                        "none given, and the sensor model ({sensor}) has no beam table to infer \
                         them from: pass rings=, or sensor="
                    ),
                ))
            }
        }
    }
}

/// Track rows as columns, the columns of `tracks.csv`.
pub(crate) fn rows_dict<'py>(py: Python<'py>, rows: &[TrackRow]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let col_u = |f: &dyn Fn(&TrackRow) -> u64| -> Vec<u64> { rows.iter().map(f).collect() };
    let col_f = |f: &dyn Fn(&TrackRow) -> f64| -> Vec<f64> { rows.iter().map(f).collect() };
    d.set_item("frame", col_u(&|r| r.frame as u64).into_pyarray(py))?;
    d.set_item("id", col_u(&|r| r.id).into_pyarray(py))?;
    d.set_item("x", col_f(&|r| r.x_m).into_pyarray(py))?;
    d.set_item("y", col_f(&|r| r.y_m).into_pyarray(py))?;
    d.set_item("time_s", col_f(&|r| r.time_s).into_pyarray(py))?;
    d.set_item("vx", col_f(&|r| r.vx_mps).into_pyarray(py))?;
    d.set_item("vy", col_f(&|r| r.vy_mps).into_pyarray(py))?;
    let status: Vec<&str> = rows.iter().map(|r| status_str(r.status)).collect();
    d.set_item("status", status)?;
    let moving: Vec<bool> = rows.iter().map(|r| r.moving).collect();
    d.set_item("moving", moving.into_pyarray(py))?;
    let motion: Vec<&str> = rows.iter().map(|r| r.motion.as_str()).collect();
    d.set_item("motion", motion)?;
    d.set_item("hits", col_u(&|r| r.hits).into_pyarray(py))?;
    d.set_item("age_s", col_f(&|r| r.age_s).into_pyarray(py))?;
    let class: Vec<&str> = rows.iter().map(|r| r.class.as_str()).collect();
    d.set_item("class", class)?;
    d.set_item("class_p", col_f(&|r| r.class_probability).into_pyarray(py))?;
    let cov: Vec<f64> = rows
        .iter()
        .flat_map(|r| r.covariance.into_iter().flatten())
        .collect();
    d.set_item(
        "covariance",
        cov.into_pyarray(py)
            .reshape([rows.len(), 4, 4])
            .map_err(|e| invalid("tracks", e.to_string()))?,
    )?;
    Ok(d)
}

/// Poses from a `(K, 4)` (time_s, x_m, y_m, yaw_rad) or `(K, 5)` (time_s, x_m, y_m, z_m,
/// yaw_rad) float64 array.
pub(crate) fn pose_track_of(a: &PyReadonlyArray2<'_, f64>) -> PyResult<PoseTrack> {
    let a = a.as_array();
    let cols = a.dim().1;
    let poses = a
        .outer_iter()
        .map(|r| match cols {
            4 => Ok(Pose {
                time_s: r[0],
                x_m: r[1],
                y_m: r[2],
                z_m: 0.0,
                yaw_rad: r[3],
            }),
            5 => Ok(Pose {
                time_s: r[0],
                x_m: r[1],
                y_m: r[2],
                z_m: r[3],
                yaw_rad: r[4],
            }),
            _ => Err(invalid(
                "poses",
                format!("expected (K, 4) time,x,y,yaw or (K, 5) time,x,y,z,yaw, got (K, {cols})"),
            )),
        })
        .collect::<PyResult<Vec<_>>>()?;
    PoseTrack::new(poses).map_err(err)
}

pub(crate) fn poses_array<'py>(
    py: Python<'py>,
    poses: &PoseTrack,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = poses
        .poses()
        .iter()
        .flat_map(|p| [p.time_s, p.x_m, p.y_m, p.z_m, p.yaw_rad])
        .collect();
    let n = flat.len() / 5;
    flat.into_pyarray(py)
        .reshape([n, 5])
        .map_err(|e| invalid("poses", e.to_string()))
}
