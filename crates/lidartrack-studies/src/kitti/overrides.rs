//! What a user sets on top of a class preset (the `kitti` command's flags) in, the preset or the
//! cross-validation grid with those values fixed out; plus the parsers of the command's list
//! arguments (sequences, `NAME=V1,V2` knobs, `FIRST..END` frame ranges), so a program driving
//! the library gets the same meaning and the same errors as the command line.

use std::ops::Range;
use std::path::Path;

use super::benchmark::list_sequences;
use super::presets::{knob, Grid, Knob, Preset};
use super::rows::ConfidenceRule;
use lidartrack::error::{Error, Result};
use lidartrack::track::{AssociationMode, TrackingConfig};

/// Values set on top of a class preset; `None` keeps the preset's.
#[derive(Debug, Clone, Default)]
pub struct PresetOverrides {
    /// Replaces the preset's whole `[tracking]` section (a configuration file's); applied
    /// before the single values below.
    pub tracking: Option<TrackingConfig>,
    /// The association mode.
    pub association: Option<AssociationMode>,
    /// Detections below this score may update tracks but start none.
    pub birth_min_score: Option<f64>,
    /// Drop detections below this PointRCNN score.
    pub min_score: Option<f64>,
    /// Cross-class non-maximum suppression on or off.
    pub cross_class_nms: Option<bool>,
    /// The output rule's confidence threshold.
    pub min_confidence: Option<f64>,
    /// The output rule's evidence threshold.
    pub min_evidence: Option<f64>,
    /// The output rule's mean box height limit, metres; `Some(None)` turns it off.
    pub max_mean_height_m: Option<Option<f64>>,
    /// How the confidence threshold applies.
    pub confidence: Option<ConfidenceRule>,
    /// Frames a coasting confirmed track is still written.
    pub coasting_frames: Option<u64>,
    /// Whether a confirmed track's frames before its confirmation are written.
    pub backfill: Option<bool>,
    /// Longest gap filled by interpolation, frames.
    pub interpolate_frames: Option<u64>,
    /// Fixed-lag output, frames.
    pub lag_frames: Option<u64>,
}

impl PresetOverrides {
    /// Sets the values on `preset`.
    pub fn apply(&self, preset: &mut Preset) {
        if let Some(t) = &self.tracking {
            preset.tracking = t.clone();
        }
        if let Some(v) = self.birth_min_score {
            preset.tracking.birth_min_score = Some(v);
        }
        if let Some(v) = self.association {
            preset.tracking.association = v;
        }
        if let Some(v) = self.min_score {
            preset.min_score = v;
        }
        if let Some(v) = self.cross_class_nms {
            preset.cross_class_nms = v;
        }
        let rule = &mut preset.rule;
        if let Some(v) = self.min_confidence {
            rule.min_confidence = v;
        }
        if let Some(v) = self.min_evidence {
            rule.min_evidence = v;
        }
        if let Some(v) = self.max_mean_height_m {
            rule.max_mean_height_m = v;
        }
        if let Some(v) = self.confidence {
            rule.confidence = v;
        }
        if let Some(v) = self.coasting_frames {
            rule.coasting_frames = v;
        }
        if let Some(v) = self.backfill {
            rule.backfill = v;
        }
        if let Some(v) = self.interpolate_frames {
            rule.interpolate_frames = v;
        }
        if let Some(v) = self.lag_frames {
            rule.lag_frames = Some(v);
        }
    }

    /// The grid's knobs these values fix (a value set by the user is the same in every
    /// candidate, so its knob is no longer tuned).
    pub fn fixed_knobs(&self) -> Vec<&'static str> {
        [
            ("birth_min_score", self.birth_min_score.is_some()),
            ("conventional", self.association.is_some()),
            ("min_confidence", self.min_confidence.is_some()),
            ("min_evidence", self.min_evidence.is_some()),
            ("max_mean_height_m", self.max_mean_height_m.is_some()),
            ("coasting_frames", self.coasting_frames.is_some()),
            ("interpolate_frames", self.interpolate_frames.is_some()),
            ("lag_frames", self.lag_frames.is_some()),
            ("min_score", self.min_score.is_some()),
            ("cross_class_nms", self.cross_class_nms.is_some()),
        ]
        .into_iter()
        .filter_map(|(name, set)| set.then_some(name))
        .collect()
    }

    /// Sets the values on the grid's base and drops the knobs they fix.
    pub fn apply_to_grid(&self, grid: &mut Grid) {
        self.apply(&mut grid.base);
        let fixed = self.fixed_knobs();
        grid.knobs.retain(|k| !fixed.contains(&k.name));
    }
}

/// A knob's value as written by a user: a number, or `none` (NaN: the knob's "off").
pub fn parse_knob_value(s: &str) -> Result<f64> {
    if s.trim().eq_ignore_ascii_case("none") {
        return Ok(f64::NAN);
    }
    s.trim()
        .parse::<f64>()
        .map_err(|_| Error::invalid(format!("`{s}`"), "not a number (or `none`)"))
}

/// A grid knob from `NAME=V1,V2,...` (names: [`super::presets::KNOBS`]).
pub fn parse_knob(spec: &str) -> Result<Knob> {
    let what = format!("knob `{spec}`");
    let (name, values) = spec
        .split_once('=')
        .ok_or_else(|| Error::invalid(&what, "expected NAME=V1,V2,..."))?;
    let values = values
        .split(',')
        .map(parse_knob_value)
        .collect::<Result<Vec<f64>>>()
        .map_err(|e| Error::invalid(&what, e.to_string()))?;
    knob(name, &values)
}

/// Sequence numbers as a user gives them (`0017`, or `all` for every `calib/SSSS.txt` of
/// `data`).
pub fn parse_sequences(data: &Path, specs: &[String]) -> Result<Vec<u32>> {
    if specs.iter().any(|s| s == "all") {
        return list_sequences(data);
    }
    let mut out: Vec<u32> = Vec::with_capacity(specs.len());
    for s in specs {
        let seq = s.parse::<u32>().map_err(|_| {
            Error::invalid(
                format!("sequence `{s}`"),
                "not a sequence number (or `all`)",
            )
        })?;
        // Twice the same sequence would be tracked twice and its ground truth rows counted
        // twice, reported as a duplicated row of an internal frame key (frame 1700000).
        if out.contains(&seq) {
            return Err(Error::invalid(
                format!("sequence `{s}`"),
                format!("sequence {seq:04} is given twice"),
            ));
        }
        out.push(seq);
    }
    Ok(out)
}

/// A frame range `FIRST..END` (END not included).
pub fn parse_frame_range(spec: &str) -> Result<Range<i64>> {
    let bad = || Error::invalid(format!("frames `{spec}`"), "expected FIRST..END (integers)");
    let (a, b) = spec.split_once("..").ok_or_else(bad)?;
    let first = a.trim().parse::<i64>().map_err(|_| bad())?;
    let end = b.trim().parse::<i64>().map_err(|_| bad())?;
    Ok(first..end)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kitti::{grid, preset, DetectionClass, Latency};

    #[test]
    fn a_sequence_given_twice_is_refused() {
        let specs = ["0017".to_string(), "17".to_string()];
        let e = parse_sequences(Path::new("."), &specs)
            .unwrap_err()
            .to_string();
        assert!(e.contains("sequence 0017 is given twice"), "{e}");
    }

    #[test]
    fn unset_overrides_leave_the_preset_and_grid_alone() {
        let p = preset(DetectionClass::Car, Latency::DEFAULT);
        let mut q = p.clone();
        PresetOverrides::default().apply(&mut q);
        assert_eq!(format!("{p:?}"), format!("{q:?}"));
        let g = grid(DetectionClass::Car, Latency::DEFAULT);
        let mut h = g.clone();
        PresetOverrides::default().apply_to_grid(&mut h);
        assert_eq!(g.knobs.len(), h.knobs.len());
    }

    #[test]
    fn a_set_value_reaches_the_preset_and_fixes_its_knob() {
        let ov = PresetOverrides {
            min_confidence: Some(3.25),
            max_mean_height_m: Some(None),
            ..Default::default()
        };
        let mut p = preset(DetectionClass::Car, Latency::DEFAULT);
        ov.apply(&mut p);
        assert_eq!(p.rule.min_confidence, 3.25);
        assert_eq!(p.rule.max_mean_height_m, None);
        let mut g = grid(DetectionClass::Car, Latency::DEFAULT);
        let had = g.knobs.iter().any(|k| k.name == "min_confidence");
        assert!(had, "the Car grid tunes min_confidence");
        ov.apply_to_grid(&mut g);
        assert!(g.knobs.iter().all(|k| k.name != "min_confidence"));
        assert_eq!(g.base.rule.min_confidence, 3.25);
    }

    #[test]
    fn list_arguments_parse_or_say_what_is_wrong() {
        assert_eq!(parse_frame_range("10..20").unwrap(), 10..20);
        assert!(parse_frame_range("10-20").is_err());
        assert!(parse_frame_range("a..3").is_err());
        let k = parse_knob("min_confidence=3,none").unwrap();
        assert_eq!(k.values[0], 3.0);
        assert!(k.values[1].is_nan());
        let e = parse_knob("min_confidence=3,x").unwrap_err().to_string();
        assert!(e.contains("min_confidence=3,x") && e.contains("`x`"), "{e}");
        assert!(parse_knob("no_such_knob=1").is_err());
        assert!(parse_knob("min_confidence").is_err());
        let dir = Path::new("/nonexistent");
        assert_eq!(
            parse_sequences(dir, &["0017".into(), "3".into()]).unwrap(),
            vec![17, 3]
        );
        assert!(parse_sequences(dir, &["x".into()]).is_err());
        assert!(parse_sequences(dir, &["all".into()]).is_err());
    }
}
