//! `run_input`: the `lidartrack run` command on one input. Paths and options in; the output
//! files written into `out_dir` by the library, and a report dict out.

use std::path::PathBuf;

use lidartrack::input::InputSpec;
use lidartrack::run::RunOptions;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::config::config_with;
use crate::convert::{err, invalid};
use crate::scans::kind_name;

/// `lidartrack run` on one input: writes `tracks.csv`, `tracks.jsonl` and (with ground truth)
/// `metrics.json` into `out_dir`; returns a report dict (frames, segments, confirmed tracks,
/// elapsed seconds, skipped, warnings, metrics as `eval --json`).
#[pyfunction]
#[pyo3(signature = (input, out_dir, config=None, poses=None, gt=None, max_dist_m=1.0, rate_hz=10.0, sensor=None, topic=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_input<'py>(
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
    // As `lidartrack run --sensor`: the model becomes the configuration's, and the input's.
    let cfg = config_with(config, sensor, None)?;
    let sensor = sensor.map(|_| cfg.sensor.model);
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
