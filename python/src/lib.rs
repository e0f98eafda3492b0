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
//! file is) and back to Python as JSON (serde's form of `Config`); errors are `LidartrackError`
//! with the library's message, which is what the CLI prints after `lidartrack: error:`.
//!
//! One file per class or concern; this one only registers them:
//! - `convert.rs`: `LidartrackError`, library errors into it, `sensor=` / `mode=` names.
//! - `arrays.rs`: numpy ↔ Rust shared by the classes: points and rings, poses, track rows.
//! - `config.rs`: the `config_*` functions, and `config=` TOML text into a `Config`.
//! - `scans.rs`: `Scan`, `scan_from_numpy`, `read_scan`; `open` and its iterator `Input`.
//! - `detect.rs`: `Detector` (segments as a dict of columns), `feature_names`.
//! - `tracker.rs`: `Tracker`, tracking of external boxes or segments.
//! - `pipeline.rs`: `Pipeline`, detection and tracking of scans or a whole `Input`.
//! - `run.rs`: `run_input`, the `lidartrack run` command.
//! - `eval.rs`: `evaluate_json`, the `lidartrack eval --json` metrics.

use pyo3::prelude::*;

mod arrays;
mod config;
mod convert;
mod detect;
mod eval;
mod pipeline;
mod run;
mod scans;
mod tracker;

use config::{
    config_default_json, config_docs, config_documented_toml, config_from_toml_json,
    config_load_json, config_validate,
};
use convert::LidartrackError;
use detect::{feature_names, PyDetector};
use eval::evaluate_json;
use pipeline::Pipeline;
use run::run_input;
use scans::{open, read_scan, scan_from_numpy, Input, Scan};
use tracker::Tracker;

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
