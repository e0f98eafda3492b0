//! The distance of the definition, and bounds on it between points and cell boxes.
//!
//! Every bound is computed in the arithmetic of [`dist2`] (the `f32` coordinates widened to
//! `f64`, differences squared and summed in the order x, y, z). Rounding is monotone in each
//! step, so a bound computed from a larger (smaller) per-axis difference is never smaller
//! (larger): a box test never decides a pair differently from [`dist2`] itself.

/// Squared distance as the clustering defines it: `f64` arithmetic on `f32` coordinates.
#[inline(always)]
pub(super) fn dist2(a: &[f32; 3], b: &[f32; 3]) -> f64 {
    let dx = a[0] as f64 - b[0] as f64;
    let dy = a[1] as f64 - b[1] as f64;
    let dz = a[2] as f64 - b[2] as f64;
    dx * dx + dy * dy + dz * dz
}

/// A point widened to `f64`, exactly (the arithmetic of [`dist2`] and the box tests).
#[inline(always)]
pub(super) fn wide(p: &[f32; 3]) -> [f64; 3] {
    [p[0] as f64, p[1] as f64, p[2] as f64]
}

/// `a.max(b)` for values that are never NaN (coordinates of valid points, their boxes, the
/// sentinels' infinities, and differences of these), as one `maxsd`: `f64::max` spends three
/// more instructions per call on NaN, and the box tests make millions of calls per scan. Which
/// zero it returns for `±0` may differ from `f64::max`, which changes no sum of squares and no
/// comparison.
#[inline(always)]
pub(super) fn max_nn(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// `a.min(b)` for values that are never NaN (see [`max_nn`]).
#[inline(always)]
pub(super) fn min_nn(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// Largest squared distance from `p` to a point of the box `[lo, hi]`: never below the
/// [`dist2`] of `p` and any point inside.
#[inline(always)]
pub(super) fn box_far2(p: &[f64; 3], lo: &[f64; 3], hi: &[f64; 3]) -> f64 {
    let mut d2 = 0.0;
    for k in 0..3 {
        let far = max_nn(p[k] - lo[k], hi[k] - p[k]);
        d2 += far * far;
    }
    d2
}

/// Largest squared distance between a point of box `a` and a point of box `b` (an upper bound
/// of every cross pair's [`dist2`]).
#[inline(always)]
pub(super) fn box_far_boxes2(
    alo: &[f64; 3],
    ahi: &[f64; 3],
    blo: &[f64; 3],
    bhi: &[f64; 3],
) -> f64 {
    let mut d2 = 0.0;
    for k in 0..3 {
        let far = max_nn(bhi[k] - alo[k], ahi[k] - blo[k]);
        d2 += far * far;
    }
    d2
}

/// Squared distance between boxes `[alo, ahi]` and `[blo, bhi]`; never above the [`dist2`] of
/// any pair of points inside them. A point is the box `[p, p]`.
#[inline(always)]
pub(super) fn box_dist2(alo: &[f64; 3], ahi: &[f64; 3], blo: &[f64; 3], bhi: &[f64; 3]) -> f64 {
    let mut d2 = 0.0;
    for k in 0..3 {
        let gap = max_nn(max_nn(blo[k] - ahi[k], alo[k] - bhi[k]), 0.0);
        d2 += gap * gap;
    }
    d2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_bounds_enclose_every_pair() {
        // The far bounds must be at least the dist2 of any pair inside the boxes (else a whole
        // cell could be counted or joined wrongly); the near bound at most.
        let a = [[0.1f32, -0.2, 0.3], [0.25, -0.05, 0.31], [0.11, -0.1, 0.45]];
        let b = [[0.4f32, 0.1, 0.3], [0.41, 0.0, 0.2], [0.5, 0.05, 0.35]];
        let bounds = |v: &[[f32; 3]]| {
            let mut lo = v[0];
            let mut hi = v[0];
            for p in v {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            (lo, hi)
        };
        let ((alo, ahi), (blo, bhi)) = (bounds(&a), bounds(&b));
        let [alo, ahi, blo, bhi] = [alo, ahi, blo, bhi].map(|v| wide(&v));
        for p in &a {
            for q in &b {
                let d = dist2(p, q);
                let pw = wide(p);
                assert!(box_far_boxes2(&alo, &ahi, &blo, &bhi) >= d);
                assert!(box_far2(&pw, &blo, &bhi) >= d);
                assert!(box_dist2(&alo, &ahi, &blo, &bhi) <= d);
                assert!(box_dist2(&pw, &pw, &blo, &bhi) <= d);
            }
        }
    }
}
