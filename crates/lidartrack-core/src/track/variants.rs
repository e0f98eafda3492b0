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
// each feature's weight. The default is 1 (docs/method.md §8.2); 0.2 was the default until
// 2026-12-21 and stays here so the study of it can be rerun.
fn floor_fifth(c: &mut TrackingConfig) {
    c.feature_spread_floor = 0.2;
}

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

// The decision rule, gated: constant-velocity kinematics picks the right assignment of two
// nearby people 99 % of the time, the paper's score 84 %, but 76 % of the time where kinematics
// errs (docs/real-motion.md). So the geometric score decides a group only when kinematics is
// unsure: its best assignment beats the next best by less than Δ in kinematic cost (−2 ln of
// the likelihood ratio: Δ = 2 is a ratio of e, Δ = 8 of e⁴ ≈ 55).
fn margin_one(c: &mut TrackingConfig) {
    c.enhanced_kinematic_margin = Some(1.0);
}

fn margin_two(c: &mut TrackingConfig) {
    c.enhanced_kinematic_margin = Some(2.0);
}

fn margin_four(c: &mut TrackingConfig) {
    c.enhanced_kinematic_margin = Some(4.0);
}

fn margin_eight(c: &mut TrackingConfig) {
    c.enhanced_kinematic_margin = Some(8.0);
}

// The motion state (docs/method.md §9.6; `motion_state`): how much free-space evidence makes
// a vote, how many votes decide, what displacement the kinematics want, and how far a static
// track may be from where it was last seen. Chosen by leave-one-scene-out with these (the
// defaults are the middle of each range).
fn still_speed_1(c: &mut TrackingConfig) {
    c.static_max_speed_mps = 1.0;
}

fn still_speed_2(c: &mut TrackingConfig) {
    c.static_max_speed_mps = 2.0;
}

fn reach_base_half(c: &mut TrackingConfig) {
    c.reach_base_m = 0.5;
}

fn reach_base_2(c: &mut TrackingConfig) {
    c.reach_base_m = 2.0;
}

fn votes_1(c: &mut TrackingConfig) {
    c.motion_votes_on = 1;
}

fn votes_3(c: &mut TrackingConfig) {
    c.motion_votes_on = 3;
}

fn free_on_02(c: &mut TrackingConfig) {
    c.motion_free_on = 0.2;
    c.motion_free_off = 0.05;
}

fn free_on_05(c: &mut TrackingConfig) {
    c.motion_free_on = 0.5;
}

fn displacement_03(c: &mut TrackingConfig) {
    c.moving_min_displacement_m = 0.3;
}

fn displacement_08(c: &mut TrackingConfig) {
    c.moving_min_displacement_m = 0.8;
}

fn motion_off(c: &mut TrackingConfig) {
    // Votes that can never be cast: no track ever gets an evidence-based state, so the moving
    // flag is the velocity rule's and nothing is bounded, as before the evidence.
    c.motion_min_tested = u32::MAX;
}

/// How sure kinematics is of a group: the kinematic cost of the group's second-best
/// assignment minus its best, among assignments with as many pairs as the best (fewer pairs
/// never win in either mode). `pairs` are (row, column, kinematic cost) of the group's
/// admissible pairs in an `nr × nc` matrix. Infinite when no other assignment has as many
/// pairs.
///
/// Any other assignment with as many pairs lacks at least one pair of the best, so the second
/// best is the best of the problems that forbid one pair of the best in turn (Murty's split).
pub fn kinematic_margin(nr: usize, nc: usize, pairs: &[(usize, usize, f64)]) -> Result<f64> {
    if pairs
        .iter()
        .any(|&(r, c, k)| r >= nr || c >= nc || !k.is_finite())
    {
        return Err(Error::invalid(
            "assignment",
            format!("bad group pair for a {nr} × {nc} group: {pairs:?}"),
        ));
    }
    let (lo, hi) = pairs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.2), hi.max(p.2))
        });
    // As in the assignment: one more admissible pair always beats any saving in cost.
    let forbidden = hi + (nr.max(nc) as f64 + 1.0) * (hi - lo) + 1.0;
    let mut cost = vec![forbidden; nr * nc];
    for &(r, c, k) in pairs {
        cost[r * nc + c] = k;
    }
    let best = |cost: &Vec<f64>| -> Result<(Vec<(usize, usize)>, f64)> {
        let (ri, ci) = lsap::solve(nr, nc, cost, false)
            .map_err(|e| Error::invalid("assignment", format!("lsap failed: {e:?}")))?;
        let chosen: Vec<(usize, usize)> = ri
            .into_iter()
            .zip(ci)
            .filter(|&(r, c)| cost[r * nc + c] < forbidden)
            .collect();
        let sum = chosen.iter().map(|&(r, c)| cost[r * nc + c]).sum();
        Ok((chosen, sum))
    };
    let (first, first_sum) = best(&cost)?;
    let mut margin = f64::INFINITY;
    for &(r, c) in &first {
        let keep = cost[r * nc + c];
        cost[r * nc + c] = forbidden;
        let (other, other_sum) = best(&cost)?;
        if other.len() == first.len() {
            margin = margin.min(other_sum - first_sum);
        }
        cost[r * nc + c] = keep;
    }
    Ok(margin)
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
        name: "floor-0.2",
        description: "normalisation: feature spread floor 0.2 η (the default until \
                      2026-12-21): a steady 20-scan window may score a feature 25 times \
                      tighter than the population spread",
        apply: floor_fifth,
    },
    Variant {
        name: "floor-0.5",
        description: "normalisation: feature spread floor 0.5 η (default: 1)",
        apply: floor_half,
    },
    Variant {
        name: "floor-1",
        description: "normalisation: feature spread floor 1 η, the population spread (the \
                      default since 2026-12-21, so the same as paper; kept so earlier \
                      commands still run)",
        apply: floor_one,
    },
    Variant {
        name: "window-5",
        description: "model update: the last 5 observations instead of 20, following the \
                      features' drift with range",
        apply: window_five,
    },
    Variant {
        name: "margin-1",
        description: "decision rule: geometry decides an ambiguous group only when its best \
                      kinematic assignment beats the next by less than 1 (cost units, \
                      −2 ln likelihood ratio); otherwise the kinematic assignment stands",
        apply: margin_one,
    },
    Variant {
        name: "margin-2",
        description: "decision rule: geometry only below a kinematic margin of 2",
        apply: margin_two,
    },
    Variant {
        name: "margin-4",
        description: "decision rule: geometry only below a kinematic margin of 4",
        apply: margin_four,
    },
    Variant {
        name: "margin-8",
        description: "decision rule: geometry only below a kinematic margin of 8",
        apply: margin_eight,
    },
    Variant {
        name: "still-speed-1",
        description: "motion state: a static track's reach grows at 1 m/s (default 0.5)",
        apply: still_speed_1,
    },
    Variant {
        name: "still-speed-2",
        description: "motion state: a static track's reach grows at 2 m/s (default 0.5)",
        apply: still_speed_2,
    },
    Variant {
        name: "reach-base-0.5",
        description: "motion state: the reach's fixed part 0.5 m (default 1)",
        apply: reach_base_half,
    },
    Variant {
        name: "reach-base-2",
        description: "motion state: the reach's fixed part 2 m (default 1)",
        apply: reach_base_2,
    },
    Variant {
        name: "votes-1",
        description: "motion state: one net vote decides (default 2)",
        apply: votes_1,
    },
    Variant {
        name: "votes-3",
        description: "motion state: three net votes decide (default 2)",
        apply: votes_3,
    },
    Variant {
        name: "free-on-0.2",
        description: "motion state: a vote for moving at 20 % free points, for static at 5 % \
                      (default 30 %, 10 %)",
        apply: free_on_02,
    },
    Variant {
        name: "free-on-0.5",
        description: "motion state: a vote for moving at 50 % free points (default 30 %)",
        apply: free_on_05,
    },
    Variant {
        name: "displacement-0.3",
        description: "motion state: moving needs 0.3 m over the window (default 0.5)",
        apply: displacement_03,
    },
    Variant {
        name: "displacement-0.8",
        description: "motion state: moving needs 0.8 m over the window (default 0.5)",
        apply: displacement_08,
    },
    Variant {
        name: "motion-off",
        description: "no evidence-based motion state: the velocity rule decides the moving flag \
                      as before 2026-12-22; only the loose reach of max_speed_mps remains",
        apply: motion_off,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::assignment::{Associator, Edge};

    fn square(straight: f64, swap: f64) -> Vec<Edge> {
        let mut edges = Vec::new();
        for t in 0..2 {
            for o in 0..2 {
                edges.push(Edge {
                    track: t,
                    obs: o,
                    kinematic: if t == o { straight } else { swap },
                });
            }
        }
        edges
    }

    #[test]
    fn margin_is_second_best_minus_best() {
        // 2 × 2, straight 0.5 + 0.5, swap 3 + 3: margin 5.
        let pairs = [(0, 0, 0.5), (0, 1, 3.0), (1, 0, 3.0), (1, 1, 0.5)];
        assert!((kinematic_margin(2, 2, &pairs).unwrap() - 5.0).abs() < 1e-12);
        // 2 × 3: best 0→0 (1), 1→1 (1) = 2; next: 0→0, 1→2 (4) = 5, or 0→2 (2), 1→1 = 3.
        let pairs = [(0, 0, 1.0), (0, 2, 2.0), (1, 1, 1.0), (1, 2, 4.0)];
        assert!((kinematic_margin(2, 3, &pairs).unwrap() - 1.0).abs() < 1e-12);
        // The only alternative has fewer pairs: kinematics is certain.
        let pairs = [(0, 0, 5.0), (0, 1, 0.1), (1, 1, 5.0)];
        assert_eq!(kinematic_margin(2, 2, &pairs).unwrap(), f64::INFINITY);
        assert!(kinematic_margin(1, 1, &[(1, 0, 1.0)]).is_err());
    }

    /// Geometry prefers the swap in both cases. Where kinematics is clear (margin 5 > Δ = 2)
    /// its straight assignment stands; in a near-tie (margin 0.4 < 2) geometry decides, as in
    /// the paper's mode (no margin).
    #[test]
    fn geometry_decides_only_near_ties() {
        let geo = |t: usize, o: usize| if t == o { 8.0 } else { 0.5 };
        let mut assoc = Associator::default();
        let mut out = Vec::new();
        let mut run = |assoc: &mut Associator, edges: &[Edge]| {
            assoc
                .solve(2, 2, edges, AssociationMode::Enhanced, 1.0, geo, &mut out)
                .unwrap();
            out.clone()
        };
        let clear = square(0.5, 3.0);
        let near_tie = square(1.0, 1.2);
        assert_eq!(run(&mut assoc, &clear), vec![Some(1), Some(0)]);
        assoc.kinematic_margin = Some(2.0);
        assert_eq!(run(&mut assoc, &clear), vec![Some(0), Some(1)]);
        assert_eq!(run(&mut assoc, &near_tie), vec![Some(1), Some(0)]);
        // Conventional mode ignores the margin.
        assoc
            .solve(
                2,
                2,
                &near_tie,
                AssociationMode::Conventional,
                1.0,
                geo,
                &mut out,
            )
            .unwrap();
        assert_eq!(out, vec![Some(0), Some(1)]);
    }

    #[test]
    fn margin_variants_only_set_the_margin() {
        let base = TrackingConfig::default();
        let c = variant("margin-4", &base).unwrap();
        assert_eq!(c.enhanced_kinematic_margin, Some(4.0));
        let mut expect = base.clone();
        expect.association = AssociationMode::Enhanced;
        expect.enhanced_kinematic_margin = Some(4.0);
        assert_eq!(c, expect);
    }
}
