//! `Tracker`: tracking without detection. One frame at a time, the ego pose and either
//! external boxes or a `detect` result's segments in; the frame's track rows out (a dict of
//! columns, see `arrays::rows_dict`).

use lidartrack::config::Config;
use lidartrack::detect::Segment;
use lidartrack::output::tracks::TrackRow;
use lidartrack::pipeline::{observations_from_segments, Pipeline as RsPipeline};
use lidartrack::track::{Observation, TrackStatus};
use lidartrack::types::{Pose, PoseTrack, Scan as RsScan, FEATURE_NAMES};
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::rows_dict;
use crate::config::config_with;
use crate::convert::{err, invalid};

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

/// Tracking only: observations (external boxes, or a detection's segments) and the ego pose in,
/// the tracks out; the library's `Pipeline::trackers_only`.
#[pyclass(module = "lidartrack._lidartrack")]
pub(crate) struct Tracker {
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
        let cfg = config_with(config, None, mode)?;
        Ok(Self {
            pipeline: RsPipeline::trackers_only(&cfg.tracking, &[cfg.tracking.association])
                .map_err(err)?,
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
                class_probs: None,
                keep_out_of_model: false,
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
