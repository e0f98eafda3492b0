//! The `[classification]` configuration section: whether segments are classified and with which
//! model (docs/method.md §5.5). What tracking does with a track's class is `[tracking]`'s
//! `class_decided_probability` and `person_max_speed_mps`.

use documented::DocumentedFields;
use serde::{Deserialize, Serialize};

/// The `[classification]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(default, deny_unknown_fields)]
pub struct ClassifyConfig {
    /// Classify every segment (person, vehicle, other) and accumulate a class per track (false:
    /// every track's class stays `other` at probability 1/3, as before 2026-12-22).
    pub enabled: bool,
    /// A model file written by `lidartrack classify train` (JSON); empty: the shipped model.
    pub model: String,
}

impl Default for ClassifyConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            model: String::new(),
        }
    }
}
