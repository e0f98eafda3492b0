//! Scans in: `Scan` (the library's scan, its columns out as numpy arrays), made by
//! `scan_from_numpy` from arrays or `read_scan` from one file; and `open`, any input `run`
//! takes, as `Input`, an iterator of `Scan`s with the input's poses, notes and skip counts.

use std::path::PathBuf;

use lidartrack::config::Config;
use lidartrack::input::{open_input, InputKind, InputSpec, OpenedInput};
use lidartrack::types::Scan as RsScan;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use crate::arrays::{points_of, poses_array, set_rings};
use crate::config::config_of;
use crate::convert::{err, invalid, sensor_named, sensor_of};

/// One scan: the library's scan, kept as it is (pipelines take it without conversion); the
/// properties give numpy arrays.
#[pyclass(module = "lidartrack._lidartrack")]
pub(crate) struct Scan {
    pub(crate) inner: RsScan,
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

/// A scan from numpy arrays (see `lidartrack.scan_from_numpy`).
#[pyfunction]
#[pyo3(signature = (points, rings=None, timestamp_s=0.0, time_offset_s=None, sensor=None, partial=false))]
pub(crate) fn scan_from_numpy(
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
pub(crate) fn read_scan(path: PathBuf, sensor: Option<&str>) -> PyResult<Scan> {
    let sensor = sensor_of(sensor, &Config::default())?;
    let file = lidartrack::dataset::scan_file::read_scan_file(&path, sensor).map_err(err)?;
    Ok(Scan { inner: file.scan })
}

/// Any input the CLI's `run --input` takes: a Velodyne pcap/pcapng capture, a ROS 2 bag folder,
/// a folder of `.pcd` / KITTI `.bin` scans, a simulation folder; iterating yields `Scan`s.
#[pyclass(module = "lidartrack._lidartrack", unsendable)]
pub(crate) struct Input {
    pub(crate) inner: OpenedInput,
    path: PathBuf,
}

#[pyfunction]
#[pyo3(signature = (path, config=None, poses=None, rate_hz=10.0, sensor=None, topic=None))]
pub(crate) fn open(
    path: PathBuf,
    config: Option<&str>,
    poses: Option<PathBuf>,
    rate_hz: f64,
    sensor: Option<&str>,
    topic: Option<String>,
) -> PyResult<Input> {
    let cfg = config_of(config)?;
    let sensor = sensor_named(sensor)?;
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

/// An input kind's name, as `Input.kind` and the run report's `kind` give it.
pub(crate) fn kind_name(k: InputKind) -> &'static str {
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
