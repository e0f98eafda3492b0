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

// The decision rule: in an ambiguous group the cost is `L^g + w·kinematic`. A larger `w`
// leaves kinematics in charge and lets the geometric score only break near-ties (w → ∞ is the
// conventional mode), for when the features separate people less reliably than the filter.
fn kinematic_x2(c: &mut TrackingConfig) {
    c.enhanced_kinematic_weight = 2.0;
}

fn kinematic_x4(c: &mut TrackingConfig) {
    c.enhanced_kinematic_weight = 4.0;
}

fn kinematic_x8(c: &mut TrackingConfig) {
    c.enhanced_kinematic_weight = 8.0;
}

// The score's confidence: a person's features vary with range and viewpoint from scan to scan
// far more than between people (intraclass correlation ≤ 0.04 on the recorded scenes), so a
// model whose window happens to be steady over-rates small differences. A higher floor caps
// each feature's weight.
fn floor_half(c: &mut TrackingConfig) {
    c.feature_spread_floor = 0.5;
}

fn floor_one(c: &mut TrackingConfig) {
    c.feature_spread_floor = 1.0;
}

// The model update: the features drift with range as a person walks, so a short window
// follows the drift instead of averaging over ranges the person has left.
fn window_five(c: &mut TrackingConfig) {
    c.geometric_window = 5;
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
    Variant {
        name: "kinematic-x2",
        description: "decision rule: kinematic weight 2, geometry a weaker second opinion",
        apply: kinematic_x2,
    },
    Variant {
        name: "kinematic-x4",
        description: "decision rule: kinematic weight 4",
        apply: kinematic_x4,
    },
    Variant {
        name: "kinematic-x8",
        description: "decision rule: kinematic weight 8, geometry breaks near-ties only",
        apply: kinematic_x8,
    },
    Variant {
        name: "floor-0.5",
        description: "normalisation: feature spread floor 0.5 η (paper defaults: 0.2)",
        apply: floor_half,
    },
    Variant {
        name: "floor-1",
        description: "normalisation: feature spread floor 1 η, the population spread: every \
                      feature scored as if the model knew only the population",
        apply: floor_one,
    },
    Variant {
        name: "window-5",
        description: "model update: the last 5 observations instead of 20, following the \
                      features' drift with range",
        apply: window_five,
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
