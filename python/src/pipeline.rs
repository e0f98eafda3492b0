//! `Pipeline`: detection and tracking together, as `lidartrack run` does them. A `Scan` (and
//! the poses covering it) or a whole `Input` in; track rows out, with the frame and segment
//! counts.

use lidartrack::output::tracks::{TrackRow, TrackRowSink};
use lidartrack::pipeline::{process_source, FrameLoopOptions, FrameSink, Pipeline as RsPipeline};
use lidartrack::types::{Pose, PoseTrack};
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{pose_track_of, rows_dict};
use crate::config::config_with;
use crate::convert::err;
use crate::scans::{Input, Scan};

/// Scans (+ ego poses) → segments → tracks: the library's `Pipeline`, as `lidartrack run` uses it.
#[pyclass(module = "lidartrack._lidartrack")]
pub(crate) struct Pipeline {
    inner: RsPipeline,
    frame_rows: Vec<TrackRow>,
}

#[pymethods]
impl Pipeline {
    #[new]
    #[pyo3(signature = (config=None, mode=None))]
    fn new(config: Option<&str>, mode: Option<&str>) -> PyResult<Self> {
        let cfg = config_with(config, None, mode)?;
        Ok(Self {
            inner: RsPipeline::with_modes(&cfg, &[cfg.tracking.association]).map_err(err)?,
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
