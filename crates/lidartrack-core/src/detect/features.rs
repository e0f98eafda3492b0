//! The eight geometric features of docs/method.md §5.2: a segment's points in (any frame, metres), a
//! [`FeatureVector`] out, plus centroid and bounding box. All arithmetic is `f64`.
//!
//! Definitions, for `n` points `Xᵢ`, centroid `X̄`, `dᵢ = Xᵢ − X̄`:
//! - scatter `S = Σ dᵢ dᵢᵀ`, computed from the already centred `dᵢ` (two passes: no
//!   cancellation from subtracting large sums), eigenvalues `λ1 ≥ λ2 ≥ λ3` by nalgebra's
//!   `SymmetricEigen`, tiny negative rounding clamped to 0. The ratios f2–f4 do not depend on
//!   whether `S` is divided by `n`.
//! - f1 `n`; f2 sphericity `3λ3/Σλ`; f3 flatness `2(λ2−λ3)/Σλ`; f4 linearity `(λ1−λ2)/Σλ`
//!   (all three 0 when `Σλ = 0`);
//! - f5 `σ = √(Σ‖dᵢ‖²/(n−1))` (0 for `n < 2`);
//! - f6 kurtosis `(1/n)Σ‖dᵢ‖⁴ / σ⁴` (0 when `σ = 0`). The paper's garbled formula and its reported
//!   magnitudes (about 1e16) suggest another scaling; this normalised one is scale-free.
//! - f7 `(1/n)Σ‖Xᵢ − x̃‖` with `x̃` the per-axis median (mean of the two middle values for even
//!   `n`, as numpy's `median`);
//! - f8 `Σ(a xᵢ + b yᵢ + c zᵢ + d)²/n` for the plane through `X̄` whose unit normal `(a, b, c)` is
//!   the eigenvector of `λ3` (`d = −(a, b, c)·X̄`); it equals `λ3/n`, square metres.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use crate::types::FeatureVector;

/// Shape statistics of one point set.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Shape {
    /// The eight features, in the order of docs/method.md §5.2.
    pub features: FeatureVector,
    /// Mean of the points.
    pub centroid: [f64; 3],
    /// Per-axis minimum.
    pub bbox_min: [f64; 3],
    /// Per-axis maximum.
    pub bbox_max: [f64; 3],
}

/// Reusable scratch space for [`FeatureExtractor::compute`] (per-axis median buffers).
#[derive(Debug, Default)]
pub struct FeatureExtractor {
    axis: Vec<f64>,
}

impl FeatureExtractor {
    /// An extractor with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Features of the points yielded by `points` (called up to three times, so pass something
    /// cheap to clone, like a mapped slice iterator). An empty set gives all zeros.
    pub fn compute<I>(&mut self, points: I) -> Shape
    where
        I: Iterator<Item = [f64; 3]> + Clone,
    {
        let mut n = 0usize;
        let mut sum = [0.0f64; 3];
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points.clone() {
            n += 1;
            for k in 0..3 {
                sum[k] += p[k];
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if n == 0 {
            return Shape::default();
        }
        let nf = n as f64;
        let c = [sum[0] / nf, sum[1] / nf, sum[2] / nf];
        let mut s = [0.0f64; 6]; // xx xy xz yy yz zz
        let mut sum_d2 = 0.0;
        for p in points.clone() {
            let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
            s[0] += d[0] * d[0];
            s[1] += d[0] * d[1];
            s[2] += d[0] * d[2];
            s[3] += d[1] * d[1];
            s[4] += d[1] * d[2];
            s[5] += d[2] * d[2];
            sum_d2 += d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        }
        let std = if n >= 2 {
            (sum_d2 / (nf - 1.0)).sqrt()
        } else {
            0.0
        };
        let m = Matrix3::new(s[0], s[1], s[2], s[1], s[3], s[4], s[2], s[4], s[5]);
        let eig = SymmetricEigen::new(m);
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let l1 = eig.eigenvalues[order[0]].max(0.0);
        let l2 = eig.eigenvalues[order[1]].max(0.0);
        let l3 = eig.eigenvalues[order[2]].max(0.0);
        let normal: Vector3<f64> = eig.eigenvectors.column(order[2]).into_owned();
        let normal = normal / normal.norm();
        let total = l1 + l2 + l3;
        let (sph, flat, lin) = if total > 0.0 {
            (3.0 * l3 / total, 2.0 * (l2 - l3) / total, (l1 - l2) / total)
        } else {
            (0.0, 0.0, 0.0)
        };

        // Per-axis median (numpy convention for even n).
        let mut med = [0.0f64; 3];
        for (k, mk) in med.iter_mut().enumerate() {
            self.axis.clear();
            self.axis.extend(points.clone().map(|p| p[k]));
            *mk = median(&mut self.axis);
        }
        let mut sum_d4 = 0.0;
        let mut sum_med = 0.0;
        let mut sum_plane = 0.0;
        for p in points {
            let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
            let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            sum_d4 += d2 * d2;
            let e = [p[0] - med[0], p[1] - med[1], p[2] - med[2]];
            sum_med += (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
            // a·x + b·y + c·z + d with d = −n·X̄ is n·(X − X̄): evaluate it on the centred
            // point, same value without cancellation.
            let r = normal[0] * d[0] + normal[1] * d[1] + normal[2] * d[2];
            sum_plane += r * r;
        }
        let kurt = if std > 0.0 {
            (sum_d4 / nf) / (std * std * std * std)
        } else {
            0.0
        };
        Shape {
            features: [nf, sph, flat, lin, std, kurt, sum_med / nf, sum_plane / nf],
            centroid: c,
            bbox_min: lo,
            bbox_max: hi,
        }
    }
}

fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    let mid = n / 2;
    let (lower, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    let m = *m;
    if n % 2 == 1 {
        m
    } else {
        let below = lower.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (below + m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feats(pts: &[[f64; 3]]) -> Shape {
        FeatureExtractor::new().compute(pts.iter().copied())
    }

    #[test]
    fn line_has_linearity_one() {
        let pts: Vec<[f64; 3]> = (0..30)
            .map(|i| [1.0 + 0.1 * i as f64, 2.0 + 0.2 * i as f64, -0.05 * i as f64])
            .collect();
        let f = feats(&pts).features;
        assert!((f[3] - 1.0).abs() < 1e-12, "{f:?}");
        assert!(f[1].abs() < 1e-12 && f[2].abs() < 1e-12);
        assert!(f[7] < 1e-20);
    }

    #[test]
    fn plane_is_flat_with_zero_residual() {
        // A 10 × 10 square grid in a tilted plane: λ1 = λ2 (so flatness 2/2 = 1), λ3 = 0.
        let (u, v) = ([0.6, 0.8, 0.0], [0.0, 0.0, 1.0]);
        let mut pts = vec![];
        for i in 0..10 {
            for j in 0..10 {
                let (a, b) = (i as f64 * 0.1, j as f64 * 0.1);
                pts.push([
                    5.0 + a * u[0] + b * v[0],
                    a * u[1] + b * v[1],
                    a * u[2] + b * v[2],
                ]);
            }
        }
        let f = feats(&pts).features;
        assert!((f[2] - 1.0).abs() < 1e-9, "{f:?}");
        assert!(f[1].abs() < 1e-9 && f[3].abs() < 1e-9 && f[7] < 1e-20);
    }

    #[test]
    fn sphere_surface_is_spherical() {
        // Fibonacci sphere: near-uniform, scatter ≈ (n/3)·R²·I, so sphericity → 1.
        let n = 2000;
        let pts: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                let phi = i as f64 * std::f64::consts::PI * (3.0 - 5f64.sqrt());
                [2.0 * r * phi.cos(), 2.0 * r * phi.sin(), 2.0 * z]
            })
            .collect();
        let f = feats(&pts).features;
        assert!(f[1] > 0.99, "{f:?}");
        // Every point is 2 m from the centre: σ = 2·√(n/(n−1)), kurtosis = ((n−1)/n)².
        let nf = n as f64;
        assert!((f[4] - 2.0 * (nf / (nf - 1.0)).sqrt()).abs() < 1e-9);
        assert!((f[5] - ((nf - 1.0) / nf).powi(2)).abs() < 1e-9);
    }

    #[test]
    fn four_points_by_hand() {
        // (0,0,0) (2,0,0) (0,1,0) (2,1,0): centroid (1, 0.5, 0), d = (±1, ±0.5, 0).
        // S = diag(4, 1, 0) → λ = 4, 1, 0, Σλ = 5.
        // sphericity 0, flatness 2·1/5 = 0.4, linearity 3/5 = 0.6.
        // ‖d‖² = 1.25 each: σ = √(5/3), kurtosis = 1.25² / (5/3)² = 0.5625.
        // median per axis = (1, 0.5, 0) → avg deviation √1.25; residual planarity 0.
        let pts = [
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [2.0, 1.0, 0.0],
        ];
        let s = feats(&pts);
        let f = s.features;
        let want = [
            4.0,
            0.0,
            0.4,
            0.6,
            (5.0f64 / 3.0).sqrt(),
            0.5625,
            1.25f64.sqrt(),
            0.0,
        ];
        for k in 0..8 {
            assert!(
                (f[k] - want[k]).abs() < 1e-12,
                "f{} {} vs {}",
                k + 1,
                f[k],
                want[k]
            );
        }
        assert_eq!(s.centroid, [1.0, 0.5, 0.0]);
        assert_eq!(s.bbox_max, [2.0, 1.0, 0.0]);
    }

    #[test]
    fn three_points_with_odd_median_and_residual() {
        // (0,0,0) (3,0,0) (0,0,3): centroid (1,0,1); plane y = 0 contains all → residual 0,
        // λ3 = 0 (normal ±y). Per-axis median (0, 0, 0): distances 0, 3, 3 → f7 = 2.
        let f = feats(&[[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 0.0, 3.0]]).features;
        assert!((f[6] - 2.0).abs() < 1e-12);
        assert!(f[7].abs() < 1e-20 && f[1].abs() < 1e-12);
        // S = [[6,0,-3],[0,0,0],[-3,0,6]] → λ = 9, 3, 0: flatness 2·3/12, linearity 6/12.
        assert!((f[2] - 0.5).abs() < 1e-12 && (f[3] - 0.5).abs() < 1e-12);
        // ‖d‖² = 2, 5, 5 → σ² = 12/2 = 6; kurtosis = (4 + 25 + 25)/3 / 36 = 0.5.
        assert!((f[4] - 6f64.sqrt()).abs() < 1e-12 && (f[5] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn degenerate_sets_do_not_produce_nan() {
        assert_eq!(feats(&[]).features, [0.0; 8]);
        let f = feats(&[[1.0, 1.0, 1.0]; 5]).features;
        assert!(f.iter().all(|v| v.is_finite()));
        assert_eq!(f[0], 5.0);
    }
}
