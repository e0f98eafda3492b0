//! `lidartrack._lidartrack`: the Python bindings of the lidartrack library (PyO3 + rust-numpy).
//!
//! Thin wrappers only: every computation is the library's, so Python and the CLI give the same
//! numbers. The Python package around this module (`python/lidartrack/__init__.py`) adds the
//! typed `Config`, the result classes and argument coercion; the type stub is
//! `python/lidartrack/_lidartrack.pyi`.
//!
//! Arrays: point arrays are read in place (a read-only view of the caller's float32 buffer; the
//! library's `Point` is an array of structs, so one pass builds it, and nothing else is copied);
//! results are handed to numpy as the `Vec`s they were computed in (no copy). The GIL is
//! released while the library works.
//!
//! Configuration crosses into Rust as TOML text (parsed and validated by the library, as a
//! file is) and back to Python as JSON (serde's form of `Config`); errors are `LidartrackError` with the library's
//! message, which is what the CLI prints after `lidartrack: error:`.

use std::path::PathBuf;

use lidartrack::config::Config;
use lidartrack::detect::{Detector, Segment};
use lidartrack::eval::{self, HotaSimilarity, MetricsOptions, Row};
use lidartrack::input::{open_input, InputKind, InputSpec, OpenedInput};
use lidartrack::output::tracks::{status_str, TrackRow, TrackRowSink};
use lidartrack::pipeline::{
    observations_from_segments, process_source, FrameLoopOptions, FrameSink, Pipeline as RsPipeline,
};
use lidartrack::run::RunOptions;
use lidartrack::sensor::rings;
use lidartrack::track::{AssociationMode, Observation, TrackStatus};
use lidartrack::types::{Point, Pose, PoseTrack, Scan as RsScan, SensorModel, FEATURE_NAMES};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;

create_exception!(
    _lidartrack,
    LidartrackError,
    PyException,
    "An error of the lidartrack library: bad input (the message names the file and where), or \
     a refused value (the message names the parameter)."
);

fn err(e: lidartrack::Error) -> PyErr {
    LidartrackError::new_err(e.to_string())
}

fn invalid(what: &str, message: impl Into<String>) -> PyErr {
    err(lidartrack::Error::invalid(what, message))
}

/// The configuration from TOML text (`None`: the defaults), parsed and validated by the
/// library, as a configuration file is. TOML, not JSON, crosses this way because the `toml`
/// parser reads floats exactly, which keeps the bindings on the same dependency features as the
/// crate (serde_json would need `float_roundtrip`, and CI would build everything twice).
fn config_of(toml_text: Option<&str>) -> PyResult<Config> {
    match toml_text {
        None => Ok(Config::default()),
        Some(text) => Config::from_toml_str(text).map_err(err),
    }
}

fn sensor_of(name: Option<&str>, cfg: &Config) -> PyResult<SensorModel> {
    match name {
        None => Ok(cfg.sensor.model),
        Some(s) => s.parse().map_err(|m: String| invalid("sensor", m)),
    }
}

fn mode_of(name: Option<&str>, cfg: &Config) -> PyResult<AssociationMode> {
    match name {
        None => Ok(cfg.tracking.association),
        Some(s) => s.parse().map_err(|m: String| invalid("mode", m)),
    }
}

// ---------------------------------------------------------------------------------------------
// Configuration

/// The default configuration as JSON.
#[pyfunction]
fn config_default_json() -> PyResult<String> {
    serde_json::to_string(&Config::default()).map_err(|e| invalid("config", e.to_string()))
}

/// Reads and validates a TOML configuration file; its JSON form out. Errors name the file.
#[pyfunction]
fn config_load_json(path: PathBuf) -> PyResult<String> {
    let cfg = Config::from_file(&path).map_err(err)?;
    serde_json::to_string(&cfg).map_err(|e| invalid("config", e.to_string()))
}

/// Parses and validates TOML text; its JSON form out.
#[pyfunction]
fn config_from_toml_json(text: &str) -> PyResult<String> {
    let cfg = Config::from_toml_str(text).map_err(err)?;
    serde_json::to_string(&cfg).map_err(|e| invalid("config", e.to_string()))
}

/// Validates a configuration given as TOML (raises with the field's name and why).
#[pyfunction]
fn config_validate(toml_text: &str) -> PyResult<()> {
    config_of(Some(toml_text)).map(|_| ())
}

/// The configuration as documented TOML (as `lidartrack config --print-default` prints it).
#[pyfunction]
fn config_documented_toml(toml_text: &str) -> PyResult<String> {
    config_of(Some(toml_text))?
        .to_documented_toml()
        .map_err(err)
}

/// The `///` documentation of every section and field: `{section: (doc, {field: doc})}`, read
/// from the library's own doc comments (the `documented` derive), as `config --print-default`
/// prints them. Keys are the serialised ones, as in the TOML file.
#[pyfunction]
fn config_docs(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    use documented::DocumentedFields;
    use lidartrack::detect::DetectionConfig;
    use lidartrack::sensor::velodyne::VelodyneConfig;
    use lidartrack::sensor::SensorConfig;
    use lidartrack::track::TrackingConfig;

    fn section<'py, S: DocumentedFields + serde::Serialize>(
        py: Python<'py>,
        out: &Bound<'py, PyDict>,
        name: &str,
        value: &S,
    ) -> PyResult<()> {
        let doc = Config::get_field_docs(name).map_err(|e| invalid(name, e.to_string()))?;
        let fields = PyDict::new(py);
        let json = serde_json::to_value(value).map_err(|e| invalid(name, e.to_string()))?;
        for key in json.as_object().into_iter().flat_map(|o| o.keys()) {
            let d = S::get_field_docs(key)
                .map_err(|e| invalid(&format!("{name}.{key}"), e.to_string()))?;
            fields.set_item(key, d)?;
        }
        out.set_item(name, (doc, fields))
    }
    let cfg = Config::default();
    let out = PyDict::new(py);
    section::<SensorConfig>(py, &out, "sensor", &cfg.sensor)?;
    section::<DetectionConfig>(py, &out, "detection", &cfg.detection)?;
    section::<TrackingConfig>(py, &out, "tracking", &cfg.tracking)?;
    section::<VelodyneConfig>(py, &out, "velodyne", &cfg.velodyne)?;
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// Scans

/// One scan: the library's scan, kept as it is (pipelines take it without conversion); the
/// properties give numpy arrays.
#[pyclass(module = "lidartrack._lidartrack")]
struct Scan {
    inner: RsScan,
}

macro_rules! column {
    ($self:ident, $py:ident, $t:ty, $f:expr) => {{
        let v: Vec<$t> = $self.inner.points.iter().map($f).collect();
        v.into_pyarray($py)
    }};
}

#[pymethods]
impl Scan {
    /// Time of the scan's first firing, seconds.
    #[getter]
    fn timestamp_s(&self) -> f64 {
        self.inner.timestamp_s
    }
    /// The sensor model's name.
    #[getter]
    fn sensor(&self) -> String {
        self.inner.sensor.to_string()
    }
    /// True for a scan that does not cover a whole revolution.
    #[getter]
    fn partial(&self) -> bool {
        self.inner.partial
    }
    fn __len__(&self) -> usize {
        self.inner.points.len()
    }
    /// `(N, 4)` float32: x, y, z (sensor frame, metres) and intensity.
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let mut flat = Vec::with_capacity(self.inner.points.len() * 4);
        for p in &self.inner.points {
            flat.extend_from_slice(&[p.x, p.y, p.z, p.intensity]);
        }
        let n = self.inner.points.len();
        flat.into_pyarray(py)
            .reshape([n, 4])
            .map_err(|e| invalid("scan", e.to_string()))
    }
    /// `(N,)` uint16 ring (laser index by elevation, 0 lowest).
    #[getter]
    fn ring<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u16>> {
        column!(self, py, u16, |p| p.ring)
    }
    /// `(N,)` float32 azimuth, radians in [0, 2π).
    #[getter]
    fn azimuth_rad<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        column!(self, py, f32, |p| p.azimuth_rad)
    }
    /// `(N,)` float32 range, metres.
    #[getter]
    fn range_m<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        column!(self, py, f32, |p| p.range_m)
    }
    /// `(N,)` float32 firing time relative to `timestamp_s`, seconds.
    #[getter]
    fn time_offset_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        column!(self, py, f32, |p| p.time_offset_s)
    }
    fn __repr__(&self) -> String {
        format!(
            "Scan(timestamp_s={}, sensor={}, points={}, partial={})",
            self.inner.timestamp_s,
            self.inner.sensor,
            self.inner.points.len(),
            if self.inner.partial { "True" } else { "False" }
        )
    }
}

/// Points from a `(N, 3|4)` float32 array (x, y, z[, intensity]); records with a non-finite
/// coordinate are dropped, as the PCD reader drops them. Returns the points and, for each, its
/// record (row) index.
fn points_of(a: &PyReadonlyArray2<'_, f32>) -> PyResult<(Vec<Point>, Vec<u32>)> {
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
fn set_rings(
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

/// A scan from numpy arrays (see `lidartrack.scan_from_numpy`).
#[pyfunction]
#[pyo3(signature = (points, rings=None, timestamp_s=0.0, time_offset_s=None, sensor=None, partial=false))]
fn scan_from_numpy(
    points: PyReadonlyArray2<'_, f32>,
    rings: Option<PyReadonlyArray1<'_, u16>>,
    timestamp_s: f64,
    time_offset_s: Option<PyReadonlyArray1<'_, f32>>,
    sensor: Option<&str>,
    partial: bool,
) -> PyResult<Scan> {
    let sensor = sensor_of(sensor, &Config::default())?;
    let n_rows = points.as_array().dim().0;
    let (mut pts, record) = points_of(&points)?;
    if let Some(r) = rings {
        set_rings(&mut pts, &record, Some(r), n_rows, sensor)?;
    }
    if let Some(t) = time_offset_s {
        let t = t.as_array();
        if t.len() != n_rows {
            return Err(invalid(
                "time_offset_s",
                format!("{} values for {n_rows} points", t.len()),
            ));
        }
        for (p, &k) in pts.iter_mut().zip(&record) {
            p.time_offset_s = t[k as usize];
        }
    }
    Ok(Scan {
        inner: RsScan {
            timestamp_s,
            sensor,
            points: pts,
            partial,
        },
    })
}

/// One scan file (`.pcd`, KITTI `.bin`), rings inferred for `sensor` where the file has none.
#[pyfunction]
#[pyo3(signature = (path, sensor=None))]
fn read_scan(path: PathBuf, sensor: Option<&str>) -> PyResult<Scan> {
    let sensor = sensor_of(sensor, &Config::default())?;
    let file = lidartrack::dataset::scan_file::read_scan_file(&path, sensor).map_err(err)?;
    Ok(Scan { inner: file.scan })
}

// ---------------------------------------------------------------------------------------------
// Detection

fn segments_dict<'py>(
    py: Python<'py>,
    segs: &[Segment],
    labels: Vec<i32>,
    ground: Vec<bool>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let n = segs.len();
    let rows3 = |f: &dyn Fn(&Segment) -> [f64; 3]| -> PyResult<Bound<'py, PyArray2<f64>>> {
        let flat: Vec<f64> = segs.iter().flat_map(f).collect();
        flat.into_pyarray(py)
            .reshape([n, 3])
            .map_err(|e| invalid("segments", e.to_string()))
    };
    d.set_item("centroid_m", rows3(&|s| s.centroid_m)?)?;
    d.set_item("bbox_min_m", rows3(&|s| s.bbox_min_m)?)?;
    d.set_item("bbox_max_m", rows3(&|s| s.bbox_max_m)?)?;
    d.set_item("extent_m", rows3(&|s| s.extent_m)?)?;
    let features: Vec<f64> = segs.iter().flat_map(|s| s.features).collect();
    d.set_item(
        "features",
        features
            .into_pyarray(py)
            .reshape([n, FEATURE_NAMES.len()])
            .map_err(|e| invalid("segments", e.to_string()))?,
    )?;
    let num_points: Vec<u64> = segs.iter().map(|s| s.num_points as u64).collect();
    let num_layers: Vec<u64> = segs.iter().map(|s| s.num_layers as u64).collect();
    d.set_item("num_points", num_points.into_pyarray(py))?;
    d.set_item("num_layers", num_layers.into_pyarray(py))?;
    d.set_item("labels", labels.into_pyarray(py))?;
    d.set_item("ground", ground.into_pyarray(py))?;
    Ok(d)
}

/// Detection with one detector whose buffers are reused from scan to scan (as the pipeline's
/// is), on arrays or on a `Scan`.
#[pyclass(module = "lidartrack._lidartrack", name = "Detector")]
struct PyDetector {
    cfg: Config,
    detector: Detector,
}

impl PyDetector {
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        scan: &RsScan,
        record: Option<(&[u32], usize)>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let det = &mut self.detector;
        let result = py.detach(|| -> lidartrack::Result<_> {
            let segs = det.detect(scan)?.to_vec();
            let (labels, ground) = match record {
                // Per input row: rows dropped as non-finite stay -1 / not ground.
                Some((record, n_rows)) => {
                    let mut labels = vec![-1i32; n_rows];
                    let mut ground = vec![false; n_rows];
                    for (k, (&l, &g)) in det.labels().iter().zip(det.ground_mask()).enumerate() {
                        labels[record[k] as usize] = l;
                        ground[record[k] as usize] = g;
                    }
                    (labels, ground)
                }
                None => (det.labels().to_vec(), det.ground_mask().to_vec()),
            };
            Ok((segs, labels, ground))
        });
        let (segs, labels, ground) = result.map_err(err)?;
        segments_dict(py, &segs, labels, ground)
    }
}

#[pymethods]
impl PyDetector {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(config: Option<&str>) -> PyResult<Self> {
        let cfg = config_of(config)?;
        let detector = Detector::new(&cfg.detection).map_err(err)?;
        Ok(Self { cfg, detector })
    }

    /// Detection on one scan as `lidartrack detect --labels` does it (see `lidartrack.detect`).
    /// Labels are per input row: -1 for ground, noise, non-finite rows and clusters that are
    /// not segments, else the segment index.
    #[pyo3(signature = (points, rings=None, sensor=None))]
    fn detect<'py>(
        &mut self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f32>,
        rings: Option<PyReadonlyArray1<'py, u16>>,
        sensor: Option<&str>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let sensor = sensor_of(sensor, &self.cfg)?;
        let n_rows = points.as_array().dim().0;
        let (mut pts, record) = points_of(&points)?;
        set_rings(&mut pts, &record, rings, n_rows, sensor)?;
        let scan = RsScan {
            timestamp_s: 0.0,
            sensor,
            points: pts,
            partial: false,
        };
        self.run(py, &scan, Some((&record, n_rows)))
    }

    /// Detection on a `Scan` as the pipeline sees it (its own rings, azimuths and times; rings
    /// inferred where the scan has none, as `Perception::prepare` does). Labels are per point.
    fn detect_scan<'py>(&mut self, py: Python<'py>, scan: &Scan) -> PyResult<Bound<'py, PyDict>> {
        if scan.inner.sensor != SensorModel::Unknown && !rings::rings_missing(&scan.inner.points) {
            return self.run(py, &scan.inner, None);
        }
        // Only a scan that needs preparing is copied.
        let mut prepared = scan.inner.clone();
        lidartrack::pipeline::Perception::new(&self.cfg)
            .and_then(|p| p.prepare(&mut prepared))
            .map_err(err)?;
        self.run(py, &prepared, None)
    }
}

/// The eight feature names, in the order of the `features` columns (docs/method.md §5.2).
#[pyfunction]
fn feature_names() -> Vec<&'static str> {
    FEATURE_NAMES.to_vec()
}

// ---------------------------------------------------------------------------------------------
// Track rows

/// Track rows as columns, the columns of `tracks.csv`.
fn rows_dict<'py>(py: Python<'py>, rows: &[TrackRow]) -> PyResult<Bound<'py, PyDict>> {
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
    d.set_item("hits", col_u(&|r| r.hits).into_pyarray(py))?;
    d.set_item("age_s", col_f(&|r| r.age_s).into_pyarray(py))?;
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

fn pose_of(time_s: f64, pose: Option<(f64, f64, f64)>) -> PyResult<Pose> {
    let (x_m, y_m, yaw_rad) = pose.unwrap_or((0.0, 0.0, 0.0));
    if !(time_s.is_finite() && x_m.is_finite() && y_m.is_finite() && yaw_rad.is_finite()) {
        return Err(invalid("pose", "time and pose must be finite numbers"));
    }
    Ok(Pose {
        time_s,
        x_m,
        y_m,
        z_m: 0.0,
        yaw_rad,
    })
}

/// Poses from a `(K, 4)` (time_s, x_m, y_m, yaw_rad) or `(K, 5)` (time_s, x_m, y_m, z_m,
/// yaw_rad) float64 array.
fn pose_track_of(a: &PyReadonlyArray2<'_, f64>) -> PyResult<PoseTrack> {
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

fn poses_array<'py>(py: Python<'py>, poses: &PoseTrack) -> PyResult<Bound<'py, PyArray2<f64>>> {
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

// ---------------------------------------------------------------------------------------------
// Tracker

/// Tracking only: observations (external boxes, or a detection's segments) and the ego pose in,
/// the tracks out; the library's `Pipeline::trackers_only`.
#[pyclass(module = "lidartrack._lidartrack")]
struct Tracker {
    pipeline: RsPipeline,
    cfg: Config,
    rows: Vec<TrackRow>,
    all_rows: Vec<TrackRow>,
}

impl Tracker {
    fn step(&mut self, time_s: f64, ego: &Pose, obs: &[Observation]) -> PyResult<()> {
        let frame = self.pipeline.track(time_s, ego, obs).map_err(err)?;
        self.rows.clear();
        self.all_rows.clear();
        for t in frame.tracks() {
            let row = TrackRow::new(frame.index, frame.time_s, t);
            if t.status != TrackStatus::Tentative {
                self.rows.push(row);
            }
            self.all_rows.push(row);
        }
        Ok(())
    }
}

fn rows2<'a>(
    a: &'a Option<PyReadonlyArray2<'_, f64>>,
    name: &str,
    n: usize,
    cols: usize,
) -> PyResult<Option<numpy::ndarray::ArrayView2<'a, f64>>> {
    match a {
        None => Ok(None),
        Some(a) => {
            let v = a.as_array();
            if v.dim() != (n, cols) {
                return Err(invalid(
                    name,
                    format!("expected ({n}, {cols}), got {:?}", v.dim()),
                ));
            }
            Ok(Some(v))
        }
    }
}

#[pymethods]
impl Tracker {
    #[new]
    #[pyo3(signature = (config=None, mode=None))]
    fn new(config: Option<&str>, mode: Option<&str>) -> PyResult<Self> {
        let cfg = config_of(config)?;
        let mode = mode_of(mode, &cfg)?;
        Ok(Self {
            pipeline: RsPipeline::trackers_only(&cfg.tracking, &[mode]).map_err(err)?,
            cfg,
            rows: Vec::new(),
            all_rows: Vec::new(),
        })
    }

    /// One frame of external observations in the vehicle frame of `pose`: `positions_m` (M, 2);
    /// optional box sizes (M, 3: length, width, height), normalised features (M, 8), scores
    /// (M,), headings (M,). Returns the frame's non-tentative track rows (all with
    /// `include_tentative`).
    #[pyo3(signature = (time_s, pose, positions_m, sizes_m=None, features=None, scores=None, yaw_rad=None, include_tentative=false))]
    #[allow(clippy::too_many_arguments)]
    fn update_boxes<'py>(
        &mut self,
        py: Python<'py>,
        time_s: f64,
        pose: Option<(f64, f64, f64)>,
        positions_m: PyReadonlyArray2<'py, f64>,
        sizes_m: Option<PyReadonlyArray2<'py, f64>>,
        features: Option<PyReadonlyArray2<'py, f64>>,
        scores: Option<PyReadonlyArray1<'py, f64>>,
        yaw_rad: Option<PyReadonlyArray1<'py, f64>>,
        include_tentative: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let ego = pose_of(time_s, pose)?;
        let p = positions_m.as_array();
        let (n, cols) = p.dim();
        if cols != 2 {
            return Err(invalid(
                "positions_m",
                format!("expected (M, 2), got (M, {cols})"),
            ));
        }
        let sizes = rows2(&sizes_m, "sizes_m", n, 3)?;
        let feats = rows2(&features, "features", n, FEATURE_NAMES.len())?;
        let one =
            |a: &Option<PyReadonlyArray1<'py, f64>>, name: &str| -> PyResult<Option<Vec<f64>>> {
                match a {
                    None => Ok(None),
                    Some(a) if a.as_array().len() == n => Ok(Some(a.as_array().to_vec())),
                    Some(a) => Err(invalid(
                        name,
                        format!("{} values for {n} observations", a.as_array().len()),
                    )),
                }
            };
        let scores = one(&scores, "scores")?;
        let yaws = one(&yaw_rad, "yaw_rad")?;
        let obs: Vec<Observation> = (0..n)
            .map(|i| Observation {
                position_vehicle_m: [p[[i, 0]], p[[i, 1]]],
                features: feats.as_ref().map(|f| std::array::from_fn(|k| f[[i, k]])),
                size_m: sizes.as_ref().map(|s| [s[[i, 0]], s[[i, 1]], s[[i, 2]]]),
                score: scores.as_ref().map(|s| s[i]),
                yaw_rad: yaws.as_ref().map(|y| y[i]),
                source_index: i,
            })
            .collect();
        self.step(time_s, &ego, &obs)?;
        rows_dict(
            py,
            if include_tentative {
                &self.all_rows
            } else {
                &self.rows
            },
        )
    }

    /// One frame of segments (a `detect` result's centroids, extents and raw features, sensor
    /// frame): turned into observations as the pipeline does (mounting offset, the detection
    /// stage's feature normaliser; no per-point deskewing: the points' firing times are not
    /// passed). Returns the frame's track rows.
    #[pyo3(signature = (time_s, pose, centroid_m, extent_m, features, include_tentative=false))]
    #[allow(clippy::too_many_arguments)]
    fn update_segments<'py>(
        &mut self,
        py: Python<'py>,
        time_s: f64,
        pose: Option<(f64, f64, f64)>,
        centroid_m: PyReadonlyArray2<'py, f64>,
        extent_m: PyReadonlyArray2<'py, f64>,
        features: PyReadonlyArray2<'py, f64>,
        include_tentative: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let ego = pose_of(time_s, pose)?;
        let c = centroid_m.as_array();
        let n = c.dim().0;
        if c.dim().1 != 3 {
            return Err(invalid(
                "centroid_m",
                format!("expected (M, 3), got {:?}", c.dim()),
            ));
        }
        let (extent_m, features) = (Some(extent_m), Some(features));
        let (Some(e), Some(f)) = (
            rows2(&extent_m, "extent_m", n, 3)?,
            rows2(&features, "features", n, FEATURE_NAMES.len())?,
        ) else {
            return Err(invalid("segments", "extent_m and features are required"));
        };
        let segs: Vec<Segment> = (0..n)
            .map(|i| Segment {
                centroid_m: [c[[i, 0]], c[[i, 1]], c[[i, 2]]],
                extent_m: [e[[i, 0]], e[[i, 1]], e[[i, 2]]],
                features: std::array::from_fn(|k| f[[i, k]]),
                num_points: f[[i, 0]] as usize,
                ..Segment::default()
            })
            .collect();
        let scan = RsScan {
            timestamp_s: time_s,
            ..RsScan::default()
        };
        let poses = PoseTrack::new(vec![ego]).map_err(err)?;
        let mut obs = Vec::with_capacity(n);
        observations_from_segments(
            &scan,
            &segs,
            &poses,
            &self.cfg.sensor,
            &self.cfg.detection.normaliser(),
            &mut obs,
        );
        self.step(time_s, &ego, &obs)?;
        rows_dict(
            py,
            if include_tentative {
                &self.all_rows
            } else {
                &self.rows
            },
        )
    }

    /// Frames processed so far.
    #[getter]
    fn frames(&self) -> usize {
        self.pipeline.frames()
    }
}

// ---------------------------------------------------------------------------------------------
// Inputs

/// Any input the CLI's `run --input` takes: a Velodyne pcap/pcapng capture, a ROS 2 bag folder,
/// a folder of `.pcd` / KITTI `.bin` scans, a simulation folder; iterating yields `Scan`s.
#[pyclass(module = "lidartrack._lidartrack", unsendable)]
struct Input {
    inner: OpenedInput,
    path: PathBuf,
}

#[pyfunction]
#[pyo3(signature = (path, config=None, poses=None, rate_hz=10.0, sensor=None, topic=None))]
fn open(
    path: PathBuf,
    config: Option<&str>,
    poses: Option<PathBuf>,
    rate_hz: f64,
    sensor: Option<&str>,
    topic: Option<String>,
) -> PyResult<Input> {
    let cfg = config_of(config)?;
    let sensor = match sensor {
        Some(_) => Some(sensor_of(sensor, &cfg)?),
        None => None,
    };
    let spec = InputSpec {
        path: Some(path.clone()),
        poses,
        rate_hz,
        sensor,
        topic,
        ..InputSpec::default()
    };
    let inner = open_input(&spec, &cfg).map_err(err)?;
    Ok(Input { inner, path })
}

fn kind_name(k: InputKind) -> &'static str {
    match k {
        InputKind::Simulation => "simulation",
        InputKind::ScanFolder => "scan_folder",
        InputKind::Capture => "capture",
        InputKind::Bag => "bag",
        InputKind::Udp => "udp",
    }
}

#[pymethods]
impl Input {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }
    fn __next__(&mut self) -> PyResult<Option<Scan>> {
        match self.inner.source.next_scan() {
            None => Ok(None),
            Some(Ok(scan)) => Ok(Some(Scan { inner: scan })),
            Some(Err(e)) => Err(err(e)),
        }
    }
    /// What was found: capture, bag, scan_folder, simulation.
    #[getter]
    fn kind(&self) -> &'static str {
        kind_name(self.inner.kind)
    }
    /// The path opened.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }
    /// Ego poses (vehicle → world) as `(K, 5)` float64 time_s, x_m, y_m, z_m, yaw_rad, or None.
    #[getter]
    fn poses<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        self.inner
            .poses
            .as_ref()
            .map(|p| poses_array(py, p))
            .transpose()
    }
    /// The ego pose at `time_s` (interpolated, clamped outside): (x_m, y_m, yaw_rad), or None
    /// without poses.
    fn pose_at(&self, time_s: f64) -> Option<(f64, f64, f64)> {
        self.inner.poses.as_ref().map(|p| {
            let q = p.at(time_s);
            (q.x_m, q.y_m, q.yaw_rad)
        })
    }
    /// The choices made while opening (pose source, topic).
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.inner.notes.clone()
    }
    /// What was skipped so far, by reason.
    #[getter]
    fn skipped(&self) -> Vec<(String, u64)> {
        let mut s = self.inner.source.skipped();
        s.merge(&self.inner.pose_skipped);
        s.iter().map(|(k, v)| (k.to_string(), v)).collect()
    }
    /// The source's account of what it skipped (the file and why).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.source.warnings()
    }
}

// ---------------------------------------------------------------------------------------------
// Pipeline

/// Scans (+ ego poses) → segments → tracks: the library's `Pipeline`, as `lidartrack run` uses it.
#[pyclass(module = "lidartrack._lidartrack")]
struct Pipeline {
    inner: RsPipeline,
    frame_rows: Vec<TrackRow>,
}

#[pymethods]
impl Pipeline {
    #[new]
    #[pyo3(signature = (config=None, mode=None))]
    fn new(config: Option<&str>, mode: Option<&str>) -> PyResult<Self> {
        let cfg = config_of(config)?;
        let mode = mode_of(mode, &cfg)?;
        Ok(Self {
            inner: RsPipeline::with_modes(&cfg, &[mode]).map_err(err)?,
            frame_rows: Vec::new(),
        })
    }

    /// One scan; `poses` (K, 4|5) cover its time (None: the vehicle frame is the world frame).
    /// Returns `(rows, num_segments)`: the frame's non-tentative track rows.
    #[pyo3(signature = (scan, poses=None))]
    fn process<'py>(
        &mut self,
        py: Python<'py>,
        scan: &mut Scan,
        poses: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<(Bound<'py, PyDict>, usize)> {
        let poses = match poses {
            Some(p) => pose_track_of(&p)?,
            None => PoseTrack::new(vec![Pose::default()]).map_err(err)?,
        };
        let mut sink = TrackRowSink::new(0);
        let frame = self.inner.process(&mut scan.inner, &poses).map_err(err)?;
        let segments = frame.segments.len();
        sink.frame(&frame).map_err(err)?;
        self.frame_rows = sink.rows;
        Ok((rows_dict(py, &self.frame_rows)?, segments))
    }

    /// Every scan of `input` (an `Input`), with its poses (or, without any, the identity; as
    /// `lidartrack run`). Returns `(rows, frames, segments)` over the whole input, the rows of
    /// `tracks.csv`.
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        input: &mut Input,
    ) -> PyResult<(Bound<'py, PyDict>, usize, usize)> {
        let poses = match input.inner.poses.take() {
            Some(p) => p,
            None => PoseTrack::new(vec![Pose::default()]).map_err(err)?,
        };
        let mut rows = TrackRowSink::new(0);
        let summary = {
            let mut sinks: Vec<&mut dyn FrameSink> = vec![&mut rows];
            process_source(
                input.inner.source.as_mut(),
                &poses,
                &mut self.inner,
                &mut sinks,
                FrameLoopOptions::default(),
            )
        };
        input.inner.poses = Some(poses);
        let summary = summary.map_err(err)?;
        Ok((rows_dict(py, &rows.rows)?, summary.frames, summary.segments))
    }

    /// Frames processed so far.
    #[getter]
    fn frames(&self) -> usize {
        self.inner.frames()
    }
}

/// `lidartrack run` on one input: writes `tracks.csv`, `tracks.jsonl` and (with ground truth)
/// `metrics.json` into `out_dir`; returns a report dict (frames, segments, confirmed tracks,
/// elapsed seconds, skipped, warnings, metrics as `eval --json`).
#[pyfunction]
#[pyo3(signature = (input, out_dir, config=None, poses=None, gt=None, max_dist_m=1.0, rate_hz=10.0, sensor=None, topic=None))]
#[allow(clippy::too_many_arguments)]
fn run_input<'py>(
    py: Python<'py>,
    input: PathBuf,
    out_dir: PathBuf,
    config: Option<&str>,
    poses: Option<PathBuf>,
    gt: Option<PathBuf>,
    max_dist_m: f64,
    rate_hz: f64,
    sensor: Option<&str>,
    topic: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut cfg = config_of(config)?;
    let sensor = match sensor {
        Some(_) => Some(sensor_of(sensor, &cfg)?),
        None => None,
    };
    // As `lidartrack run --sensor`: the model also becomes the configuration's.
    if let Some(s) = sensor {
        cfg.sensor.model = s;
    }
    let opts = RunOptions {
        input: InputSpec {
            path: Some(input),
            poses,
            rate_hz,
            sensor,
            topic,
            ..InputSpec::default()
        },
        out_dir,
        mcap: None,
        foxglove_ws: None,
        wait_for_viewer: false,
        realtime: false,
        ground_truth: gt,
        max_dist_m,
    };
    let mut notes = Vec::new();
    let report = py
        .detach(|| {
            lidartrack::run::run_input(&opts, &cfg, None, &mut |n| notes.push(n.to_string()))
        })
        .map_err(err)?;
    if report.frames == 0 {
        return Err(invalid(
            &opts
                .input
                .path
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
            format!(
                "no frame of the input could be used: 0 frames; input skipped: {}",
                report.skipped
            ),
        ));
    }
    let d = PyDict::new(py);
    d.set_item("kind", kind_name(report.kind))?;
    d.set_item("frames", report.frames)?;
    d.set_item("segments", report.segments)?;
    d.set_item("confirmed_tracks", report.confirmed_tracks)?;
    d.set_item("elapsed_s", report.elapsed_s)?;
    d.set_item("skipped", report.skipped.to_string())?;
    d.set_item("warnings", report.warnings)?;
    d.set_item("notes", notes)?;
    let metrics = report
        .metrics
        .map(|m| serde_json::to_string(&m))
        .transpose()
        .map_err(|e| invalid("metrics", e.to_string()))?;
    d.set_item("metrics_json", metrics)?;
    Ok(d)
}

// ---------------------------------------------------------------------------------------------
// Evaluation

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
fn evaluate_json(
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

#[pymodule]
fn _lidartrack(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("LidartrackError", m.py().get_type::<LidartrackError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Scan>()?;
    m.add_class::<PyDetector>()?;
    m.add_class::<Tracker>()?;
    m.add_class::<Pipeline>()?;
    m.add_class::<Input>()?;
    for f in [
        wrap_pyfunction!(config_default_json, m)?,
        wrap_pyfunction!(config_load_json, m)?,
        wrap_pyfunction!(config_from_toml_json, m)?,
        wrap_pyfunction!(config_validate, m)?,
        wrap_pyfunction!(config_documented_toml, m)?,
        wrap_pyfunction!(config_docs, m)?,
        wrap_pyfunction!(scan_from_numpy, m)?,
        wrap_pyfunction!(read_scan, m)?,
        wrap_pyfunction!(feature_names, m)?,
        wrap_pyfunction!(open, m)?,
        wrap_pyfunction!(run_input, m)?,
        wrap_pyfunction!(evaluate_json, m)?,
    ] {
        m.add_function(f)?;
    }
    Ok(())
}
