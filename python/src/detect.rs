//! Detection: points (an array, or a `Scan`) in, a dict of segment columns out (centroids,
//! boxes, extents, features, point and layer counts, per-point labels and ground mask), from
//! the library's `Detector`; and the feature names, the order of the `features` columns.

use lidartrack::config::Config;
use lidartrack::detect::{Detector, Segment};
use lidartrack::sensor::rings;
use lidartrack::types::{Scan as RsScan, SensorModel, FEATURE_NAMES};
use numpy::{IntoPyArray, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{points_of, set_rings};
use crate::config::config_of;
use crate::convert::{err, invalid, sensor_of};
use crate::scans::Scan;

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
pub(crate) struct PyDetector {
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
            .and_then(|mut p| p.prepare(&mut prepared))
            .map_err(err)?;
        self.run(py, &prepared, None)
    }
}

/// The eight feature names, in the order of the `features` columns (docs/method.md §5.2).
#[pyfunction]
pub(crate) fn feature_names() -> Vec<&'static str> {
    FEATURE_NAMES.to_vec()
}
