//! Feature normalisers `η_k` (docs/method.md §5.5): learned per-feature mean and spread in, normalised
//! feature vectors out; plus the per-class separation statistics used to judge the features.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::types::FeatureVector;

/// Per-feature affine normaliser: `η_k(f) = (f_k − mean_k) / std_k`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Normaliser {
    /// Mean of each feature over the training segments (feature units).
    pub mean: [f64; 8],
    /// Sample standard deviation of each feature (feature units, > 0).
    pub std: [f64; 8],
}

impl Normaliser {
    /// Learns mean and sample standard deviation (`n − 1`) from `features`. Needs at least two
    /// vectors; a feature with zero spread gets `std = 1` (it carries no information).
    pub fn learn(features: &[FeatureVector]) -> Result<Self> {
        if features.len() < 2 {
            return Err(Error::invalid(
                "normaliser training set",
                format!("needs at least 2 segments, got {}", features.len()),
            ));
        }
        for (i, f) in features.iter().enumerate() {
            if let Some(k) = f.iter().position(|x| !x.is_finite()) {
                return Err(Error::invalid(
                    "normaliser training set",
                    format!("segment {i}: feature f{} is {}", k + 1, f[k]),
                ));
            }
        }
        let n = features.len() as f64;
        let mut mean = [0.0; 8];
        let mut std = [0.0; 8];
        for k in 0..8 {
            mean[k] = features.iter().map(|f| f[k]).sum::<f64>() / n;
            let var = features
                .iter()
                .map(|f| (f[k] - mean[k]).powi(2))
                .sum::<f64>()
                / (n - 1.0);
            std[k] = if var > 0.0 && var.is_finite() {
                var.sqrt()
            } else {
                1.0
            };
        }
        Ok(Self { mean, std })
    }

    /// The normalised vector.
    pub fn apply(&self, f: &FeatureVector) -> FeatureVector {
        let mut out = [0.0; 8];
        for k in 0..8 {
            out[k] = (f[k] - self.mean[k]) / self.std[k];
        }
        out
    }

    /// Checks that every spread is positive and finite.
    pub fn validate(&self) -> Result<()> {
        for k in 0..8 {
            if !(self.std[k] > 0.0 && self.std[k].is_finite() && self.mean[k].is_finite()) {
                return Err(Error::invalid(
                    "detection.normaliser",
                    format!(
                        "feature {} has mean {} and std {}; std must be positive and finite",
                        k + 1,
                        self.mean[k],
                        self.std[k]
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// How well one feature separates a positive class from a negative one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Separation {
    /// Mean and sample standard deviation of the positive class.
    pub pos_mean_std: (f64, f64),
    /// Mean and sample standard deviation of the negative class.
    pub neg_mean_std: (f64, f64),
    /// Area under the ROC curve of the raw feature as a score for "positive" (Mann–Whitney,
    /// ties count ½); 0.5 is no separation, 0 or 1 perfect separation.
    pub auc: f64,
    /// Fisher ratio `(μ₊ − μ₋)² / (σ₊² + σ₋²)`.
    pub fisher: f64,
}

/// Mean and sample standard deviation (0 for fewer than two values).
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (m, 0.0);
    }
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, var.sqrt())
}

/// Separation of `pos` from `neg` for one feature.
pub fn separation(pos: &[f64], neg: &[f64]) -> Separation {
    let (pm, ps) = mean_std(pos);
    let (nm, ns) = mean_std(neg);
    // AUC by ranks: sort all values, average ranks over ties.
    let mut all: Vec<(f64, bool)> = pos
        .iter()
        .map(|&v| (v, true))
        .chain(neg.iter().map(|&v| (v, false)))
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut rank_sum_pos = 0.0;
    let mut i = 0;
    while i < all.len() {
        let mut j = i;
        while j < all.len() && all[j].0 == all[i].0 {
            j += 1;
        }
        let avg_rank = (i + 1 + j) as f64 / 2.0; // ranks i+1 ..= j
        rank_sum_pos += avg_rank * all[i..j].iter().filter(|e| e.1).count() as f64;
        i = j;
    }
    let (np, nn) = (pos.len() as f64, neg.len() as f64);
    let auc = (rank_sum_pos - np * (np + 1.0) / 2.0) / (np * nn);
    let fisher = (pm - nm).powi(2) / (ps * ps + ns * ns);
    Separation {
        pos_mean_std: (pm, ps),
        neg_mean_std: (nm, ns),
        auc,
        fisher,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn learn_and_apply_by_hand() {
        let mut a = [0.0; 8];
        let mut b = [0.0; 8];
        a[0] = 10.0;
        b[0] = 20.0;
        a[4] = 1.0;
        b[4] = 1.0;
        let n = Normaliser::learn(&[a, b]).unwrap();
        // mean 15, sample std √50.
        assert_eq!(n.mean[0], 15.0);
        assert!((n.std[0] - 50f64.sqrt()).abs() < 1e-12);
        assert_eq!(n.std[4], 1.0); // zero spread → 1
        let z = n.apply(&a);
        assert!((z[0] + 5.0 / 50f64.sqrt()).abs() < 1e-12);
        assert!(Normaliser::learn(&[a]).is_err());
    }

    #[test]
    fn a_non_finite_feature_is_refused_not_averaged() {
        let a = [1.0; 8];
        let mut b = [2.0; 8];
        b[6] = f64::NAN;
        let e = Normaliser::learn(&[a, b]).unwrap_err().to_string();
        assert!(e.contains("segment 1") && e.contains("f7 is NaN"), "{e}");
        b[6] = f64::INFINITY;
        assert!(Normaliser::learn(&[a, b]).is_err());
    }

    #[test]
    fn auc_by_hand() {
        // pos {3, 4}, neg {1, 2, 3}: pairs pos>neg: 3>1,3>2,3=3(½),4>all(3) → 5.5 of 6.
        let s = separation(&[3.0, 4.0], &[1.0, 2.0, 3.0]);
        assert!((s.auc - 5.5 / 6.0).abs() < 1e-12);
        assert!(separation(&[5.0, 6.0], &[1.0, 2.0]).auc == 1.0);
    }
}
