//! Named configurations of the geometric model and the enhanced decision, for comparing them
//! on the same detections (`lidartrack compare --trajectories … --variant NAME`).
//!
//! In: a variant's name and the configuration it modifies (usually the enhanced mode of the
//! defaults). Out: the modified [`TrackingConfig`]. `paper` is the reference: the configuration
//! as `docs/method.md` §8 describes it; every other variant says what it changes and why in its
//! description, and `docs/real-motion.md` gives what each one measured.

use super::{AssociationMode, TrackingConfig};
use crate::error::{Error, Result};

/// One named variant.
#[derive(Debug, Clone, Copy)]
pub struct Variant {
    /// Name on the command line and in reports.
    pub name: &'static str,
    /// What it changes.
    pub description: &'static str,
    apply: fn(&mut TrackingConfig),
}

fn paper(_: &mut TrackingConfig) {}

fn geometry_alone(c: &mut TrackingConfig) {
    c.enhanced_kinematic_weight = 0.0;
}

/// Every variant, the reference first.
pub const VARIANTS: &[Variant] = &[
    Variant {
        name: "paper",
        description: "the reference: eight LiDARNet-normalised features, diagonal score averaged \
                      over them, plus the kinematic cost (weight 1) in ambiguous groups",
        apply: paper,
    },
    Variant {
        name: "geometry-alone",
        description: "the paper's text taken literally: the geometric score alone decides \
                      ambiguous groups (kinematic weight 0)",
        apply: geometry_alone,
    },
];

/// The configuration of variant `name`: `base` with the variant's changes, in enhanced mode.
pub fn variant(name: &str, base: &TrackingConfig) -> Result<TrackingConfig> {
    let v = VARIANTS.iter().find(|v| v.name == name).ok_or_else(|| {
        Error::invalid(
            "variant",
            format!(
                "no variant '{name}' (variants: {})",
                VARIANTS
                    .iter()
                    .map(|v| v.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )
    })?;
    let mut c = base.clone();
    c.association = AssociationMode::Enhanced;
    (v.apply)(&mut c);
    c.validate()?;
    Ok(c)
}
