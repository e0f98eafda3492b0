//! The segment classifier's training and its study (docs/evaluation.md, "Segment classes"):
//! labelled descriptors from LiDARNet, the simulator and KITTI ([`samples`]), two model
//! families fitted with linfa ([`learn`]), and their precision and recall on data they were
//! not trained on ([`study`]). In: the datasets. Out: a [`lidartrack::classify::LinearModel`]
//! (JSON) and markdown tables.

pub mod kitti_blocks;
pub mod learn;
pub mod samples;
pub mod study;

use std::path::PathBuf;

use lidartrack::classify::LinearModel;
use lidartrack::config::Config;
use lidartrack::error::{Error, Result};

pub use learn::{Confusion, Family, Fitted};
pub use samples::{Sample, Source};

/// The family and setting the shipped model uses: of the families that give probabilities (a
/// track's belief needs them), the best mean macro F1 over the study's three train-on-two,
/// test-on-the-third rows (α = 1: 0.607; α = 0.1: 0.602, α = 0.01: 0.595; within 0.01 the most
/// regularised would be taken, the differences being the folds' noise). Decision trees do
/// better there (0.637–0.652) but give a class, not a probability (docs/evaluation.md).
pub const SHIPPED_FAMILY: Family = Family::Logistic {
    quadratic: false,
    alpha: 1.0,
};

/// What to gather samples from.
#[derive(Debug, Clone)]
pub struct SampleOptions {
    /// LiDARNet's folder and its metres per unit.
    pub lidarnet: Option<(PathBuf, f64)>,
    /// The simulator's built-in scenarios, every `n`-th frame.
    pub simulator_step: Option<usize>,
    /// Seed of the simulator's scans and of its first clutter yard (the yards take the seeds
    /// from it on).
    pub simulator_seed: u64,
    /// KITTI tracking data and the sequences to take.
    pub kitti: Option<(PathBuf, Vec<u32>)>,
    /// Frames per KITTI fold block.
    pub kitti_block_frames: usize,
}

/// The samples `opts` names.
pub fn gather(opts: &SampleOptions) -> Result<Vec<Sample>> {
    let mut out = Vec::new();
    if let Some((root, unit)) = &opts.lidarnet {
        out.extend(samples::lidarnet(root, *unit)?);
    }
    if let Some(step) = opts.simulator_step {
        out.extend(samples::simulator(
            &Config::default(),
            step,
            opts.simulator_seed,
        )?);
    }
    if let Some((data, seqs)) = &opts.kitti {
        for &s in seqs {
            out.extend(samples::kitti(data, s, opts.kitti_block_frames)?);
        }
    }
    if out.is_empty() {
        return Err(Error::invalid("classifier samples", "no source given"));
    }
    Ok(out)
}

/// The shipped family trained on `samples`; `about` says on what.
pub fn train(samples: &[Sample], about: &str) -> Result<LinearModel> {
    let refs: Vec<&Sample> = samples.iter().collect();
    match learn::fit(SHIPPED_FAMILY, &refs, about)? {
        Fitted::Linear(m) => Ok(m),
        Fitted::Tree(_) => Err(Error::invalid("classifier", "the shipped family is linear")),
    }
}
