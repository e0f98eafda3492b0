//! What crosses the boundary besides arrays: a library error out as `LidartrackError` (the
//! library's message, `invalid` for a refused argument), and a `sensor=` / `mode=` name in as
//! the library's `SensorModel` / `AssociationMode` (parsed by their `FromStr`; `None`: the
//! configuration's).

use lidartrack::config::Config;
use lidartrack::track::AssociationMode;
use lidartrack::types::SensorModel;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

create_exception!(
    _lidartrack,
    LidartrackError,
    PyException,
    "An error of the lidartrack library: bad input (the message names the file and where), or \
     a refused value (the message names the parameter)."
);

/// A library error as `LidartrackError`, with the library's message.
pub(crate) fn err(e: lidartrack::Error) -> PyErr {
    LidartrackError::new_err(e.to_string())
}

/// A refused value of `what` (an argument, an array), as the library words it.
pub(crate) fn invalid(what: &str, message: impl Into<String>) -> PyErr {
    err(lidartrack::Error::invalid(what, message))
}

/// A `sensor=` name as the library's model; `None` stays `None`.
pub(crate) fn sensor_named(name: Option<&str>) -> PyResult<Option<SensorModel>> {
    name.map(|s| s.parse().map_err(|m: String| invalid("sensor", m)))
        .transpose()
}

/// A `sensor=` name as the library's model, or without one the configuration's.
pub(crate) fn sensor_of(name: Option<&str>, cfg: &Config) -> PyResult<SensorModel> {
    Ok(sensor_named(name)?.unwrap_or(cfg.sensor.model))
}

/// A `mode=` name as the library's association mode; `None` stays `None`.
pub(crate) fn mode_named(name: Option<&str>) -> PyResult<Option<AssociationMode>> {
    name.map(|s| s.parse().map_err(|m: String| invalid("mode", m)))
        .transpose()
}
