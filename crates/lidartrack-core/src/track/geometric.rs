//! Geometric model of a track (docs/method.md §8.1–8.2, paper §2.3.2) and the geometric score `L^g_ij`.
//!
//! In: the normalised feature vectors (or, for external detections, the box sizes) of the
//! observations a track was assigned, the last `K` of them. Out: per-dimension mean and spread,
//! and the score of a new observation against them.
//!
//! **Score.** With `d` dimensions (8 features, or 3 sizes), model mean `μ_k` and spread `σ_k`:
//!
//! ```text
//! L^g = (1/d) Σ_k (f_k − μ_k)² / σ_k²,
//! σ_k² = max(floor², ((n−1) s_k² + n₀ σ₀²) / ((n−1) + n₀)),   n₀ = 2
//! ```
//!
//! a diagonal Mahalanobis distance per dimension, averaged so its expected value is 1 for an
//! observation of the modelled object whatever `d` is. `s_k²` is the sample variance of the
//! window, shrunk towards the population spread `σ₀` (1 for η-normalised features, by
//! construction of η; a configured prior for sizes) with two pseudo-samples so a young track
//! neither divides by zero nor is over-confident, and floored so a very steady object cannot make
//! every other observation look infinitely far. The negative log-likelihood under the same
//! Gaussians was rejected: its `Σ ln σ_k` term rewards the track with the tighter model whatever
//! the observation, which in a crossing favours the steadier object for both observations.

use super::Observation;

/// Which quantity a model accumulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GeometricKind {
    /// The eight normalised segment features.
    Features,
    /// Box size (length, width, height) in metres, for external detections.
    Size,
}

impl GeometricKind {
    fn dims(self) -> usize {
        match self {
            GeometricKind::Features => 8,
            GeometricKind::Size => 3,
        }
    }
}

/// The score's tuning (from the `[tracking]` section).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeometricParams {
    /// Spread floor for features, normalised units.
    pub feature_floor: f64,
    /// Spread floor for sizes, metres.
    pub size_floor_m: f64,
    /// Prior spread of a size, metres.
    pub size_prior_m: f64,
}

const PRIOR_SAMPLES: f64 = 2.0;

/// The last `K` geometric vectors of one track, with their mean and sample variance.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometricModel {
    kind: Option<GeometricKind>,
    window: usize,
    samples: Vec<[f64; 8]>,
    next: usize,
    mean: [f64; 8],
    var: [f64; 8],
}

fn vector_of(obs: &Observation) -> Option<(GeometricKind, [f64; 8])> {
    if let Some(f) = obs.features {
        return Some((GeometricKind::Features, f));
    }
    obs.size_m.map(|s| {
        let mut v = [0.0; 8];
        v[..3].copy_from_slice(&s);
        (GeometricKind::Size, v)
    })
}

impl GeometricModel {
    /// An empty model keeping the last `window` vectors.
    pub fn new(window: usize) -> Self {
        Self {
            kind: None,
            window: window.max(1),
            samples: Vec::new(),
            next: 0,
            mean: [0.0; 8],
            var: [0.0; 8],
        }
    }

    /// What the model holds, `None` while empty.
    pub fn kind(&self) -> Option<GeometricKind> {
        self.kind
    }

    /// Number of vectors in the window.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// True while no vector has been added.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Per-dimension mean (first `d` entries are meaningful).
    pub fn mean(&self) -> &[f64] {
        &self.mean[..self.kind.map_or(0, GeometricKind::dims)]
    }

    /// Per-dimension sample standard deviation of the window (0 with fewer than two vectors).
    pub fn spread(&self) -> Vec<f64> {
        self.var[..self.kind.map_or(0, GeometricKind::dims)]
            .iter()
            .map(|v| v.sqrt())
            .collect()
    }

    /// Adds an observation's features (or size). An observation of the other kind than the model
    /// holds restarts the model: a track should not mix the two.
    pub fn push(&mut self, obs: &Observation) {
        let Some((kind, v)) = vector_of(obs) else {
            return;
        };
        if v.iter().any(|x| !x.is_finite()) {
            return;
        }
        if self.kind != Some(kind) {
            self.kind = Some(kind);
            self.samples.clear();
            self.next = 0;
        }
        if self.samples.len() < self.window {
            self.samples.push(v);
        } else {
            self.samples[self.next] = v;
            self.next = (self.next + 1) % self.window;
        }
        let n = self.samples.len() as f64;
        let d = kind.dims();
        for k in 0..d {
            let mean = self.samples.iter().map(|s| s[k]).sum::<f64>() / n;
            let var = if self.samples.len() > 1 {
                self.samples
                    .iter()
                    .map(|s| (s[k] - mean).powi(2))
                    .sum::<f64>()
                    / (n - 1.0)
            } else {
                0.0
            };
            self.mean[k] = mean;
            self.var[k] = var;
        }
    }

    /// `L^g` of an observation against this model (see the module docs), or `None` when the model
    /// is empty or holds another kind than the observation carries.
    pub fn score(&self, obs: &Observation, p: &GeometricParams) -> Option<f64> {
        let kind = self.kind?;
        let (okind, v) = vector_of(obs)?;
        if okind != kind {
            return None;
        }
        let (floor, prior) = match kind {
            GeometricKind::Features => (p.feature_floor, 1.0),
            GeometricKind::Size => (p.size_floor_m, p.size_prior_m),
        };
        let dof = self.samples.len() as f64 - 1.0;
        let d = kind.dims();
        let mut sum = 0.0;
        for ((vk, mean), var) in v.iter().zip(&self.mean).zip(&self.var).take(d) {
            let shrunk = (dof * var + PRIOR_SAMPLES * prior * prior) / (dof + PRIOR_SAMPLES);
            sum += (vk - mean).powi(2) / shrunk.max(floor * floor);
        }
        Some(sum / d as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: GeometricParams = GeometricParams {
        feature_floor: 0.2,
        size_floor_m: 0.05,
        size_prior_m: 0.3,
    };

    fn feat(v: [f64; 8]) -> Observation {
        Observation {
            features: Some(v),
            ..Observation::default()
        }
    }

    #[test]
    fn window_keeps_last_k_and_statistics_are_right() {
        let mut m = GeometricModel::new(3);
        for x in [100.0, 1.0, 2.0, 3.0] {
            m.push(&feat([x; 8]));
        }
        assert_eq!(m.len(), 3);
        assert!((m.mean()[0] - 2.0).abs() < 1e-12);
        assert!((m.spread()[7] - 1.0).abs() < 1e-12);
    }

    /// Hand-computed score: window {0, 1, 2} (mean 1, s² = 1), n−1 = 2, shrunk variance
    /// (2·1 + 2·1)/4 = 1; observation 3 on every feature → (3 − 1)² / 1 = 4.
    #[test]
    fn score_matches_hand_computation() {
        let mut m = GeometricModel::new(20);
        for x in [0.0, 1.0, 2.0] {
            m.push(&feat([x; 8]));
        }
        let s = m.score(&feat([3.0; 8]), &P).unwrap();
        assert!((s - 4.0).abs() < 1e-12, "{s}");
        // A steady model: floor 0.2 → variance max(0.04, (n−1)·0 + 2)/(n−1+2)) for n = 20:
        // 2/21 ≈ 0.0952 > 0.04, so the distance 0.5 scores 0.25 / (2/21) = 2.625.
        let mut steady = GeometricModel::new(20);
        for _ in 0..20 {
            steady.push(&feat([0.0; 8]));
        }
        let s = steady.score(&feat([0.5; 8]), &P).unwrap();
        assert!((s - 0.25 * 21.0 / 2.0).abs() < 1e-12, "{s}");
    }

    #[test]
    fn size_model_and_kind_mismatch() {
        let mut m = GeometricModel::new(20);
        let size = |l: f64| Observation {
            size_m: Some([l, 0.6, 1.7]),
            ..Observation::default()
        };
        for _ in 0..10 {
            m.push(&size(0.5));
        }
        assert_eq!(m.kind(), Some(GeometricKind::Size));
        let near = m.score(&size(0.55), &P).unwrap();
        let far = m.score(&size(4.0), &P).unwrap();
        assert!(near < 1.0 && far > 10.0, "{near} {far}");
        assert_eq!(m.score(&feat([0.0; 8]), &P), None);
        assert_eq!(GeometricModel::new(5).score(&size(1.0), &P), None);
    }
}
