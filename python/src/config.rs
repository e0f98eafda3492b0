//! The configuration: TOML text in (validated by the library, as a file is), JSON or
//! documented TOML out, and the field docs as a dict; `config_of` (`config_with`, with
//! `sensor=` / `mode=` over it) is how every other entry point takes its `config=` argument.

use std::path::PathBuf;

use lidartrack::config::{Config, ConfigOverrides};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{err, invalid, mode_named, sensor_named};

/// The configuration from TOML text (`None`: the defaults), parsed and validated by the
/// library, as a configuration file is. TOML, not JSON, crosses this way because the `toml`
/// parser reads floats exactly, which keeps the bindings on the same dependency features as the
/// crate (serde_json would need `float_roundtrip`, and CI would build everything twice).
pub(crate) fn config_of(toml_text: Option<&str>) -> PyResult<Config> {
    match toml_text {
        None => Ok(Config::default()),
        Some(text) => Config::from_toml_str(text).map_err(err),
    }
}

/// The configuration of `config=` with the `sensor=` and `mode=` arguments over it, by the
/// library's one rule (`Config::resolve`, as `--sensor` and `--mode` over `--config` in the
/// CLI). With either given, `resolve` validates again; no rule of `validate` depends on the
/// model or the mode, so what parsed still passes.
pub(crate) fn config_with(
    toml_text: Option<&str>,
    sensor: Option<&str>,
    mode: Option<&str>,
) -> PyResult<Config> {
    let cfg = config_of(toml_text)?;
    let overrides = ConfigOverrides {
        sensor: sensor_named(sensor)?,
        association: mode_named(mode)?,
    };
    Config::resolve(None, || cfg, overrides).map_err(err)
}

/// The default configuration as JSON.
#[pyfunction]
pub(crate) fn config_default_json() -> PyResult<String> {
    serde_json::to_string(&Config::default()).map_err(|e| invalid("config", e.to_string()))
}

/// Reads and validates a TOML configuration file; its JSON form out. Errors name the file.
#[pyfunction]
pub(crate) fn config_load_json(path: PathBuf) -> PyResult<String> {
    let cfg = Config::from_file(&path).map_err(err)?;
    serde_json::to_string(&cfg).map_err(|e| invalid("config", e.to_string()))
}

/// Parses and validates TOML text; its JSON form out.
#[pyfunction]
pub(crate) fn config_from_toml_json(text: &str) -> PyResult<String> {
    let cfg = Config::from_toml_str(text).map_err(err)?;
    serde_json::to_string(&cfg).map_err(|e| invalid("config", e.to_string()))
}

/// Validates a configuration given as TOML (raises with the field's name and why).
#[pyfunction]
pub(crate) fn config_validate(toml_text: &str) -> PyResult<()> {
    config_of(Some(toml_text)).map(|_| ())
}

/// The configuration as documented TOML (as `lidartrack config --print-default` prints it).
#[pyfunction]
pub(crate) fn config_documented_toml(toml_text: &str) -> PyResult<String> {
    config_of(Some(toml_text))?
        .to_documented_toml()
        .map_err(err)
}

/// The `///` documentation of every section and field: `{section: (doc, {field: doc})}`, read
/// from the library's own doc comments (the `documented` derive), as `config --print-default`
/// prints them. Keys are the serialised ones, as in the TOML file.
#[pyfunction]
pub(crate) fn config_docs(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    use documented::DocumentedFields;
    use lidartrack::classify::ClassifyConfig;
    use lidartrack::detect::DetectionConfig;
    use lidartrack::motion::MotionConfig;
    use lidartrack::resegment::ResegmentConfig;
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
    section::<ClassifyConfig>(py, &out, "classification", &cfg.classification)?;
    section::<MotionConfig>(py, &out, "motion", &cfg.motion)?;
    section::<ResegmentConfig>(py, &out, "resegmentation", &cfg.resegmentation)?;
    section::<TrackingConfig>(py, &out, "tracking", &cfg.tracking)?;
    section::<VelodyneConfig>(py, &out, "velodyne", &cfg.velodyne)?;
    Ok(out)
}
