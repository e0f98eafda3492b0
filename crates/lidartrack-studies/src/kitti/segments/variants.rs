//! The association variants of the recorded-motion study ([`lidartrack::track::variants`]) on one
//! KITTI sequence: each variant's tracker over the same sequence, one row per variant with the
//! scores of the moving rows and how each long-moving labelled object was followed.
//!
//! In: [`SegmentsOptions`] and variant names (`conventional` for plain GNN, `paper` for the
//! enhanced reference). Out: every variant's [`SegmentsReport`] (its rows written under
//! `OUT/variant-NAME/`) and a table.
//!
//! The variants were defined, and chosen between, on the recorded pedestrian scenes
//! (docs/real-motion.md); this runs them unchanged on a real LiDAR sequence so the two domains
//! can be read side by side. It is a report, not a tuning loop: nothing here picks a variant.

use std::fmt::{self, Display, Formatter};

use super::options::{tracking_with, SegmentsOptions};
use super::sequence::{run_arms, Arm, SegmentsReport};
use crate::kitti::agnostic::Group;
use lidartrack::error::{Error, Result};
use lidartrack::track::variants;

/// A moving labelled object is listed when it moves in at least this many labelled frames, or
/// in half the frames of a shorter run (shorter ones, a few frames of a parked car starting
/// off, decide nothing).
const LONG_MOVING_FRAMES: u64 = 50;

/// One variant's run.
#[derive(Debug, Clone)]
pub struct VariantRun {
    /// `conventional`, or a name of [`variants::VARIANTS`].
    pub name: String,
    /// What the run gave.
    pub report: SegmentsReport,
}

/// Every variant's run, in the order asked for.
#[derive(Debug, Clone)]
pub struct VariantsReport {
    /// The runs.
    pub runs: Vec<VariantRun>,
}

/// The variant names `all` stands for: plain GNN, then every variant (the paper's first).
pub fn all_names() -> Vec<String> {
    std::iter::once("conventional".to_string())
        .chain(variants::VARIANTS.iter().map(|v| v.name.to_string()))
        .collect()
}

/// Runs `opts` with one tracker per variant in `names` (`all` expands to [`all_names`]) on one
/// reading and detection of the sequence, each variant's files into `opts.out_dir/variant-NAME/`
/// (its MCAP too, under `opts.mcap`'s file name).
pub fn run_variants(opts: &SegmentsOptions, names: &[String]) -> Result<VariantsReport> {
    let mut expanded = Vec::new();
    for n in names {
        if n == "all" {
            expanded.extend(all_names());
        } else {
            expanded.push(n.clone());
        }
    }
    if expanded.is_empty() {
        return Err(Error::invalid("variants", "no variant named"));
    }
    let mut arms = Vec::new();
    for name in &expanded {
        // An unknown name fails here, before the sequence is read.
        tracking_with(Some(name), &opts.config.tracking)?;
        let out_dir = opts.out_dir.join(format!("variant-{name}"));
        let mcap = opts
            .mcap
            .as_ref()
            .map(|m| out_dir.join(m.file_name().unwrap_or("run.mcap".as_ref())));
        arms.push(Arm {
            variant: Some(name.clone()),
            out_dir,
            mcap,
        });
    }
    let reports = run_arms(opts, &arms)?;
    Ok(VariantsReport {
        runs: expanded
            .into_iter()
            .zip(reports)
            .map(|(name, report)| VariantRun { name, report })
            .collect(),
    })
}

impl SegmentsOptions {
    /// Makes `name` (a variant of [`variants::VARIANTS`], or `conventional` for plain GNN) the
    /// run's association variant ([`SegmentsOptions::variant`]); an unknown name is an error.
    pub fn tracking_variant(&mut self, name: &str) -> Result<()> {
        if name != "conventional" {
            variants::variant(name, &self.config.tracking)?;
        }
        self.variant = Some(name.to_string());
        Ok(())
    }
}

impl Display for VariantsReport {
    /// Per variant: MOTA, IDF1, IDSW of the moving rows for vehicles and people, then for each
    /// labelled object that moves in at least 50 frames (half of a shorter run) its matched
    /// frames and switches.
    fn fmt(&self, f: &mut Formatter<'_>) -> fmt::Result {
        let Some(first) = self.runs.first() else {
            return Ok(());
        };
        let long = LONG_MOVING_FRAMES
            .min(first.report.frames as u64 / 2)
            .max(1);
        let objects: Vec<(i64, String)> = first
            .report
            .moving_objects
            .iter()
            .filter(|o| o.rows >= long)
            .map(|o| (o.id, o.class.clone()))
            .collect();
        write!(
            f,
            "{:<16} {:>9} {:>6} {:>5} {:>9} {:>6} {:>5}",
            "variant", "veh MOTA", "IDF1", "IDSW", "ppl MOTA", "IDF1", "IDSW"
        )?;
        for (id, class) in &objects {
            write!(f, " {:>16}", format!("{class} {id} match/IDSW"))?;
        }
        writeln!(f)?;
        for run in &self.runs {
            let moving = |g: Group| run.report.scores.iter().find(|s| s.group == g && s.moving);
            write!(f, "{:<16}", run.name)?;
            for g in [Group::Vehicles, Group::People] {
                match moving(g) {
                    Some(s) => write!(
                        f,
                        " {:>9.2} {:>6.2} {:>5}",
                        100.0 * s.metrics.mota,
                        100.0 * s.metrics.idf1,
                        s.metrics.idsw
                    )?,
                    None => write!(f, " {:>9} {:>6} {:>5}", "-", "-", "-")?,
                }
            }
            for (id, _) in &objects {
                match run.report.moving_objects.iter().find(|o| o.id == *id) {
                    Some(o) => write!(f, " {:>16}", format!("{}/{}", o.matched, o.idsw))?,
                    None => write!(f, " {:>16}", "-")?,
                }
            }
            writeln!(f)?;
        }
        writeln!(
            f,
            "moving rows scored by the class-agnostic rule; objects listed move in at least \
             {long} labelled frames"
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lidartrack::track::{AssociationMode, TrackingConfig};

    #[test]
    fn all_is_plain_gnn_then_every_variant_and_names_are_checked() {
        let names = all_names();
        assert_eq!(names[0], "conventional");
        assert_eq!(names[1], "paper");
        assert_eq!(names.len(), variants::VARIANTS.len() + 1);
        let mut o = SegmentsOptions {
            data: "nowhere".into(),
            seq: 0,
            frames: None,
            config: super::super::kitti_config(),
            detector: super::super::DetectorKind::Segments,
            detection_report: false,
            picture_frames: Vec::new(),
            pictures: false,
            amodal: false,
            mcap: None,
            variant: None,
            out_dir: "nowhere".into(),
        };
        let base = o.config.tracking.clone();
        assert_eq!(o.tracking_on(&base).unwrap(), base);
        o.tracking_variant("floor-0.2").unwrap();
        let t = o.tracking_on(&base).unwrap();
        assert_eq!(t.feature_spread_floor, 0.2);
        assert_eq!(t.association, AssociationMode::Enhanced);
        // On another base (a PointRCNN preset's), the variant changes only what it changes.
        let preset = TrackingConfig {
            gate_chi2: 40.0,
            ..base.clone()
        };
        let t = o.tracking_on(&preset).unwrap();
        assert_eq!((t.gate_chi2, t.feature_spread_floor), (40.0, 0.2));
        o.tracking_variant("conventional").unwrap();
        assert_eq!(
            o.tracking_on(&base).unwrap().association,
            AssociationMode::Conventional
        );
        let e = o.tracking_variant("no-such").unwrap_err().to_string();
        assert!(e.contains("no-such") && e.contains("floor-1"), "{e}");
    }
}
