//! The one configuration of lidartrack: a typed struct, read from and written to TOML, whose
//! defaults are the values of Cho, Baeg & Park (2014) where the paper gives one.
//!
//! Every stage owns its section type (next to its code) and takes only that section; this
//! module puts them together and prints the whole thing as documented TOML
//! (`lidartrack config --print-default`). A field is documented once, by its `///` comment,
//! which the `documented` crate's derive makes available at run time (and refuses to compile
//! without); a section's comment is the `///` on its field of [`Config`].

use std::path::Path;

use documented::DocumentedFields;
use serde::{Deserialize, Serialize};

use crate::classify::ClassifyConfig;
use crate::detect::DetectionConfig;
use crate::error::{Error, Result};
use crate::motion::MotionConfig;
use crate::resegment::ResegmentConfig;
use crate::sensor::velodyne::VelodyneConfig;
use crate::sensor::SensorConfig;
use crate::track::{AssociationMode, TrackingConfig};
use crate::types::SensorModel;

/// The whole configuration. Unknown keys are an error, so a typo does not go unnoticed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default, DocumentedFields)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// The LiDAR and where it is mounted on the vehicle.
    pub sensor: SensorConfig,
    /// Ground removal, RBNN-2 clustering, segmentation and feature normalisers (docs/method.md
    /// §4–5). Defaults: the paper's `r`, `N_r`, minimum points and layers.
    pub detection: DetectionConfig,
    /// Segment classes (person, vehicle, other) from the segments' own geometry, accumulated
    /// per track, and the limits tracking takes from them (docs/method.md §5.5).
    pub classification: ClassifyConfig,
    /// Free-space motion evidence: does a segment lie where a scan `lag_s` earlier saw
    /// through, and does that scan's segment leave space this one sees through
    /// (docs/method.md §6.4).
    pub motion: MotionConfig,
    /// Track-assisted re-segmentation: a segment that two or more tracks claim, or whose
    /// footprint holds two bodies, is split between them before association (docs/method.md
    /// §6.5).
    pub resegmentation: ResegmentConfig,
    /// Kalman-filter GNN tracking with the paper's geometric model, and the track life cycle
    /// (`docs/tracking.md`).
    pub tracking: TrackingConfig,
    /// Velodyne packet decoding (captures, live UDP): model choice, calibration, scan cut, ports.
    pub velodyne: VelodyneConfig,
}

/// What every command (and the Python package) lets a user set on top of a configuration file:
/// `--sensor` and `--mode` (Python's `sensor=`, `mode=`). `None` leaves the file's value.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ConfigOverrides {
    /// `[sensor] model`.
    pub sensor: Option<SensorModel>,
    /// `[tracking] association`.
    pub association: Option<AssociationMode>,
}

impl Config {
    /// The configuration a user asked for, by one rule everywhere: a flag over the file over the
    /// default. `file` (validated, errors naming it) or, without one, `default()` (the command's
    /// own starting point: the paper's values, or a dataset's profile); then `overrides`; then
    /// the whole is validated again, since a sensor model decides which calibration fits.
    pub fn resolve(
        file: Option<&Path>,
        default: impl FnOnce() -> Config,
        overrides: ConfigOverrides,
    ) -> Result<Self> {
        let mut cfg = match file {
            Some(p) => Self::from_file(p)?,
            None => default(),
        };
        if let Some(s) = overrides.sensor {
            cfg.sensor.model = s;
        }
        if let Some(m) = overrides.association {
            cfg.tracking.association = m;
        }
        if overrides != ConfigOverrides::default() {
            cfg.validate()?;
        }
        Ok(cfg)
    }

    /// Reads a TOML configuration file; missing fields take their defaults. The result is
    /// [validated](Self::validate); errors name the file and the field.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = crate::error::read_regular_text(path)?;
        Self::from_toml_str(&text).map_err(|e| match e {
            Error::Format { message, .. } => Error::format(path.display().to_string(), message),
            other => other.in_context(path.display()),
        })
    }

    /// Parses TOML text and [validates](Self::validate) it. Every command reads its
    /// configuration through here (or starts from the valid default), so none starts with a
    /// value that a stage would refuse later, or worse, accept.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let cfg: Self = toml::from_str(text).map_err(|e| Error::format("config", e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every section's ranges and cross-field rules, and that what the configuration
    /// names exists: the calibration file is read and the source address parsed. The error
    /// names the field (`detection.radius_m`, …) and why.
    pub fn validate(&self) -> Result<()> {
        let s = &self.sensor;
        for (name, v) in [
            ("height_m", s.height_m),
            ("offset_x_m", s.offset_x_m),
            ("offset_y_m", s.offset_y_m),
        ] {
            if !v.is_finite() {
                return Err(Error::invalid(
                    format!("sensor.{name}"),
                    format!("must be a finite number, got {v}"),
                ));
            }
        }
        self.detection.validate()?;
        let d = &self.detection;
        // A segment passes when its largest extent reaches min_extent_m while x, y stay within
        // max_extent_xy_m and z within max_extent_z_m (detect/mod.rs): impossible when the
        // minimum exceeds both maxima.
        if d.min_extent_m > d.max_extent_xy_m.max(d.max_extent_z_m) {
            return Err(Error::invalid(
                "detection.min_extent_m",
                format!(
                    "{} exceeds both max_extent_xy_m {} and max_extent_z_m {}: no segment could \
                     pass",
                    d.min_extent_m, d.max_extent_xy_m, d.max_extent_z_m
                ),
            ));
        }
        self.motion.validate()?;
        self.resegmentation.validate()?;
        self.tracking.validate()?;
        let v = &self.velodyne;
        if !(v.cut_azimuth_deg.is_finite() && (0.0..360.0).contains(&v.cut_azimuth_deg)) {
            return Err(Error::invalid(
                "velodyne.cut_azimuth_deg",
                format!("must be in [0, 360), got {}", v.cut_azimuth_deg),
            ));
        }
        if v.data_port == 0 || v.position_port == 0 {
            return Err(Error::invalid(
                "velodyne.data_port / position_port",
                "port 0 is not a port packets are sent to",
            ));
        }
        crate::sensor::pcap::CaptureFilter::from_config(v)?;
        crate::sensor::velodyne::DecodeOptions::from_config(v, s)
            .map_err(|e| e.in_context("velodyne.calibration"))?;
        Ok(())
    }

    /// The configuration as TOML with a comment above every section and field.
    pub fn to_documented_toml(&self) -> Result<String> {
        let mut out = String::from(
            "# lidartrack configuration. Defaults are the values of Cho, Baeg & Park (2014)\n\
             # where the paper gives one. Units are in the field names: _m metres, _s seconds,\n\
             # _rad radians, _hz hertz.\n",
        );
        section(&mut out, "sensor", &self.sensor)?;
        section(&mut out, "detection", &self.detection)?;
        section(&mut out, "classification", &self.classification)?;
        section(&mut out, "motion", &self.motion)?;
        section(&mut out, "resegmentation", &self.resegmentation)?;
        section(&mut out, "tracking", &self.tracking)?;
        section(&mut out, "velodyne", &self.velodyne)?;
        Ok(out)
    }
}

/// Appends `[name]` with its comment from [`Config`]'s field docs, then every key that `value`
/// serialises to with its comment from `S`'s field docs. Keys come from serialisation, not from
/// the struct, so a field that serde renames or skips cannot print a wrong or missing comment
/// silently: a key without a doc is an error.
fn section<S: DocumentedFields + Serialize>(out: &mut String, name: &str, value: &S) -> Result<()> {
    let doc = Config::get_field_docs(name).map_err(|e| Error::invalid(name, e.to_string()))?;
    let table = toml::Value::try_from(value).map_err(|e| Error::invalid(name, e.to_string()))?;
    let table = table
        .as_table()
        .ok_or_else(|| Error::invalid(name, "section is not a table"))?;
    out.push('\n');
    push_comment(out, doc);
    out.push_str(&format!("[{name}]\n"));
    for (key, v) in table {
        let doc = S::get_field_docs(key)
            .map_err(|e| Error::invalid(format!("{name}.{key}"), e.to_string()))?;
        push_comment(out, doc);
        out.push_str(&format!("{key} = {v}\n"));
    }
    Ok(())
}

/// One `#` line per line of a doc comment, so the file keeps the source's line breaks.
fn push_comment(out: &mut String, doc: &str) {
    for line in doc.lines() {
        if line.is_empty() {
            out.push_str("#\n");
        } else {
            out.push_str(&format!("# {line}\n"));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolve_puts_a_flag_over_the_file_over_the_default() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("c.toml");
        std::fs::write(
            &f,
            "[sensor]\nmodel = \"vlp16\"\n[tracking]\nassociation = \"conventional\"\n",
        )
        .unwrap();
        let none = ConfigOverrides::default();
        // No file: the command's default, untouched.
        let hdl64 = || {
            let mut c = Config::default();
            c.sensor.model = SensorModel::Hdl64e;
            c
        };
        assert_eq!(Config::resolve(None, hdl64, none).unwrap(), hdl64());
        // The file replaces the default as a whole.
        let c = Config::resolve(Some(&f), hdl64, none).unwrap();
        assert_eq!(c.sensor.model, SensorModel::Vlp16);
        assert_eq!(c.tracking.association, AssociationMode::Conventional);
        // Flags win over the file.
        let flags = ConfigOverrides {
            sensor: Some(SensorModel::Hdl32e),
            association: Some(AssociationMode::Enhanced),
        };
        let c = Config::resolve(Some(&f), Config::default, flags).unwrap();
        assert_eq!(c.sensor.model, SensorModel::Hdl32e);
        assert_eq!(c.tracking.association, AssociationMode::Enhanced);
        // A bad file is an error naming it, whatever the flags.
        std::fs::write(&f, "[tracking]\nconfirm_hits = 0\n").unwrap();
        let e = Config::resolve(Some(&f), Config::default, flags).unwrap_err();
        assert!(e.to_string().contains("c.toml"), "{e}");
    }
    use crate::types::SensorModel;

    /// Every `key = value` line of the documented TOML has a comment right above it.
    fn assert_every_key_commented(text: &str) {
        let lines: Vec<&str> = text.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            if line.is_empty() || line.starts_with('#') || line.starts_with('[') {
                continue;
            }
            assert!(
                i > 0 && lines[i - 1].starts_with("# "),
                "'{line}' has no comment above it"
            );
        }
    }

    #[test]
    fn documented_default_round_trips() {
        let cfg = Config::default();
        let text = cfg.to_documented_toml().expect("every field documented");
        let back = Config::from_toml_str(&text).unwrap();
        assert_eq!(back, cfg);
        assert!(text.contains("# Height of the sensor"));
        assert_every_key_commented(&text);
    }

    #[test]
    fn optional_keys_are_documented_when_set() {
        // birth_min_score is left out while unset, so the default does not show its comment.
        let mut cfg = Config::default();
        cfg.tracking.birth_min_score = Some(0.5);
        let text = cfg.to_documented_toml().unwrap();
        assert!(text.contains("\nbirth_min_score = 0.5\n"), "{text}");
        assert_every_key_commented(&text);
        assert_eq!(Config::from_toml_str(&text).unwrap(), cfg);
    }

    #[test]
    fn sections_and_multi_line_docs_print_as_comment_lines() {
        let text = Config::default().to_documented_toml().unwrap();
        // The section comment comes from Config's field, the key's from its own field, each
        // source line a comment line of its own.
        assert!(text.contains("\n# The LiDAR and where it is mounted on the vehicle.\n[sensor]\n"));
        let doc = DetectionConfig::get_field_docs("min_layers").unwrap();
        assert!(doc.contains('\n'), "expected a multi-line doc: {doc}");
        let expected: String = doc.lines().map(|l| format!("# {l}\n")).collect();
        assert!(
            text.contains(&format!("{expected}min_layers = 3\n")),
            "{text}"
        );
    }

    #[test]
    fn unknown_key_is_an_error_naming_it() {
        let err = Config::from_toml_str("[sensor]\nheigth_m = 2.0\n").unwrap_err();
        assert!(err.to_string().contains("heigth_m"), "{err}");
    }

    #[test]
    fn partial_file_keeps_defaults() {
        let cfg = Config::from_toml_str("[sensor]\nheight_m = 2.5\n").unwrap();
        assert_eq!(cfg.sensor.height_m, 2.5);
        assert_eq!(cfg.sensor.model, SensorModel::Hdl32e);
    }

    #[test]
    fn tracking_section_parses_through_the_config() {
        let cfg = Config::from_toml_str(
            "[tracking]\nassociation = \"conventional\"\nmax_coast_s = 1.5\n",
        )
        .unwrap();
        assert_eq!(
            cfg.tracking.association,
            crate::track::AssociationMode::Conventional
        );
        assert_eq!(cfg.tracking.max_coast_s, 1.5);
        assert_eq!(cfg.tracking.gate_chi2, 9.21);
    }

    /// The file that restores the spread floor of before 2026-12-21 is exactly the defaults
    /// with the `floor-0.2` variant's change, so the documented reruns of the study of then
    /// (docs/real-motion.md) stay the same configuration.
    #[test]
    fn shipped_floor_file_is_the_floor_variant() {
        let shipped =
            Config::from_toml_str(include_str!("../../../config/tracking-floor-0.2.toml"))
                .expect("config/tracking-floor-0.2.toml");
        let mut expect = Config::default();
        expect.tracking.feature_spread_floor = 0.2;
        assert_eq!(shipped.tracking, expect.tracking);
        let variant =
            crate::track::variants::variant("floor-0.2", &Config::default().tracking).unwrap();
        assert_eq!(variant, shipped.tracking);
        assert_ne!(Config::default().tracking.feature_spread_floor, 0.2);
    }

    #[test]
    fn invalid_configs_are_rejected_naming_the_field() {
        let cases = [
            ("[detection]\nradius_m = 0.0", "detection.radius_m"),
            ("[detection]\nradius_m = -0.3", "detection.radius_m"),
            ("[detection]\nradius_m = nan", "detection.radius_m"),
            ("[detection]\nradius_m = inf", "detection.radius_m"),
            (
                "[detection]\nground_sector_deg = 0.0",
                "detection.ground_sector_deg",
            ),
            (
                "[detection]\nground_sector_deg = 720.0",
                "detection.ground_sector_deg",
            ),
            (
                "[detection]\nground_max_slope_deg = 90.0",
                "detection.ground_max_slope_deg",
            ),
            ("[detection]\nmin_range_m = -1.0", "detection.min_range_m"),
            ("[detection]\nmin_extent_m = 50.0", "detection.min_extent_m"),
            (
                "[tracking]\nprocess_noise_psd_m2_s3 = nan",
                "tracking.process_noise_psd_m2_s3",
            ),
            (
                "[tracking]\nmeasurement_noise_m2 = -0.02",
                "tracking.measurement_noise_m2",
            ),
            ("[tracking]\ngate_chi2 = -1.0", "tracking.gate_chi2"),
            ("[tracking]\ngate_chi2 = inf", "tracking.gate_chi2"),
            ("[tracking]\nconfirm_hits = 0", "tracking.confirm_hits"),
            ("[tracking]\nconfirm_window = 40", "tracking.confirm_window"),
            ("[tracking]\ngrid_cell_m = 0.0", "tracking.grid_cell_m"),
            (
                "[tracking]\noccluder_half_width_m = -1.0",
                "tracking.occluder_half_width_m",
            ),
            (
                "[tracking]\nmoving_speed_off_mps = 9.0",
                "tracking.moving_speed_off_mps",
            ),
            ("[sensor]\nheight_m = nan", "sensor.height_m"),
            (
                "[velodyne]\ncut_azimuth_deg = 400.0",
                "velodyne.cut_azimuth_deg",
            ),
            ("[velodyne]\ndata_port = 0", "velodyne.data_port"),
            (
                "[velodyne]\nsource_address = \"not-an-ip\"",
                "velodyne.source_address",
            ),
            (
                "[velodyne]\ncalibration = \"/no/such/calibration.yaml\"",
                "/no/such/calibration.yaml",
            ),
        ];
        for (text, field) in cases {
            let err = Config::from_toml_str(text)
                .err()
                .unwrap_or_else(|| panic!("accepted: {text}"))
                .to_string();
            assert!(err.contains(field), "{text}: {err}");
        }
        // The same through a file: the message names the file too.
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.toml");
        std::fs::write(&p, "[tracking]\nconfirm_hits = 0\n").unwrap();
        let err = Config::from_file(&p).unwrap_err().to_string();
        assert!(
            err.contains("bad.toml") && err.contains("tracking.confirm_hits"),
            "{err}"
        );
        Config::default().validate().unwrap();
    }
}
