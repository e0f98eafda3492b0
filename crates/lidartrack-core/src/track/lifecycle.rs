//! Track life cycle rules (paper §2.2.2, docs/method.md §9) as small pure functions.
//!
//! In: a track's hit history, coasting time, velocity estimate and covariance, and this frame's
//! observations seen from the sensor. Out: confirmation, deletion, occlusion and moving/stationary
//! decisions. The tracker applies them; keeping them here makes each rule testable alone.
//!
//! - **Confirmation**: a tentative track is confirmed once `M` of its last `N` scans were hits;
//!   it is dropped after `N − M + 1` consecutive misses (from then on its last `N` scans can no
//!   longer hold `M` hits without new evidence, so the old evidence is stale).
//! - **Occlusion**: an unobserved track is *occluded* when an observation of this frame lies
//!   closer to it than `occlusion_near_m` (the paper's merged segment: two people seen as one), or
//!   lies in front of it from the sensor within the angular half-width `atan(w / r_obs)` of an
//!   occluder of half-width `w` (a person behind a pole or another person). Occluded tracks may
//!   coast for `occluded_max_coast_s` instead of `max_coast_s`; the longer limit holds for the
//!   rest of that coast, since a coasting track may leave the shadow before its object
//!   reappears (its predicted position runs ahead or behind on an imperfect velocity).
//! - **Moving**: a stationary track becomes moving when `|v| − k σ_|v| > v_on`; a moving one
//!   becomes stationary when `|v| < v_off` (`v_off ≤ v_on`), so noise around a threshold does not
//!   toggle the flag. `σ_|v|` is the velocity covariance projected on the velocity direction.

use nalgebra::Matrix2;

/// Shifts a scan into a hit history (bit 0 = the latest scan).
pub fn record_scan(history: u32, hit: bool) -> u32 {
    (history << 1) | u32::from(hit)
}

/// Hits among the last `window` scans of `history`.
pub fn hits_in_window(history: u32, window: u32) -> u32 {
    let mask = if window >= 32 {
        u32::MAX
    } else {
        (1u32 << window) - 1
    };
    (history & mask).count_ones()
}

/// True when a tentative track with this history and these consecutive misses should be dropped.
pub fn tentative_expired(consecutive_misses: u32, m: u32, n: u32) -> bool {
    consecutive_misses > n - m
}

/// The moving flag after this frame (see the module docs for the rule).
pub fn update_moving(
    moving: bool,
    velocity_mps: [f64; 2],
    velocity_cov: &Matrix2<f64>,
    on_mps: f64,
    off_mps: f64,
    sigmas: f64,
) -> bool {
    let speed = (velocity_mps[0].powi(2) + velocity_mps[1].powi(2)).sqrt();
    if moving {
        return speed >= off_mps;
    }
    if speed <= 0.0 {
        return false;
    }
    let u = [velocity_mps[0] / speed, velocity_mps[1] / speed];
    let var = u[0] * u[0] * velocity_cov[(0, 0)]
        + 2.0 * u[0] * u[1] * velocity_cov[(0, 1)]
        + u[1] * u[1] * velocity_cov[(1, 1)];
    speed - sigmas * var.max(0.0).sqrt() > on_mps
}

/// This frame's observations as seen from the sensor, sorted by bearing, for shadow queries.
#[derive(Debug, Clone, Default)]
pub struct OcclusionIndex {
    sensor: [f64; 2],
    half_width_m: f64,
    near_m: f64,
    /// (bearing rad in (−π, π], range m, world x, world y)
    by_bearing: Vec<(f64, f64, f64, f64)>,
    max_half_angle_rad: f64,
}

impl OcclusionIndex {
    /// Rebuilds the index for a sensor at `sensor` (world m) and observations at `obs` (world m).
    pub fn rebuild(
        &mut self,
        sensor: [f64; 2],
        obs: &[[f64; 2]],
        occluder_half_width_m: f64,
        near_m: f64,
    ) {
        self.sensor = sensor;
        self.half_width_m = occluder_half_width_m;
        self.near_m = near_m;
        self.by_bearing.clear();
        let mut min_range = f64::INFINITY;
        for z in obs {
            let (dx, dy) = (z[0] - sensor[0], z[1] - sensor[1]);
            let r = dx.hypot(dy);
            min_range = min_range.min(r);
            self.by_bearing.push((dy.atan2(dx), r, z[0], z[1]));
        }
        self.by_bearing.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        self.max_half_angle_rad = if min_range.is_finite() {
            self.half_angle(min_range)
        } else {
            0.0
        };
    }

    fn half_angle(&self, range_m: f64) -> f64 {
        // An occluder closer than its own half width covers up to a right angle either side.
        (self.half_width_m / range_m.max(1e-6)).atan()
    }

    /// True when a track at `p` (world m) is merged with or shadowed by one of the observations.
    pub fn is_occluded(&self, p: [f64; 2]) -> bool {
        if self.by_bearing.is_empty() {
            return false;
        }
        let (dx, dy) = (p[0] - self.sensor[0], p[1] - self.sensor[1]);
        let range = dx.hypot(dy);
        let bearing = dy.atan2(dx);
        let check = |&(b, r, x, y): &(f64, f64, f64, f64)| {
            if (x - p[0]).hypot(y - p[1]) <= self.near_m {
                return true;
            }
            let db = crate::types::wrap_angle(b - bearing).abs();
            r < range && db <= self.half_angle(r)
        };
        // Near observations are within near_m, i.e. within asin(near_m / range) in bearing when
        // the track is farther than near_m; shadows within max_half_angle. Scan that window.
        let near_angle = if range > self.near_m {
            (self.near_m / range).asin()
        } else {
            std::f64::consts::PI
        };
        let window = self.max_half_angle_rad.max(near_angle);
        if window >= std::f64::consts::FRAC_PI_2 {
            return self.by_bearing.iter().any(check);
        }
        let (lo, hi) = (bearing - window, bearing + window);
        let scan = |a: f64, b: f64| {
            let start = self.by_bearing.partition_point(|e| e.0 < a);
            self.by_bearing[start..]
                .iter()
                .take_while(|e| e.0 <= b)
                .any(check)
        };
        let pi = std::f64::consts::PI;
        scan(lo, hi)
            || (lo < -pi && scan(lo + 2.0 * pi, pi))
            || (hi > pi && scan(-pi, hi - 2.0 * pi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn m_of_n_confirmation_and_expiry() {
        let mut h = 0;
        for hit in [true, false, true] {
            h = record_scan(h, hit);
        }
        assert_eq!(hits_in_window(h, 3), 2);
        assert_eq!(hits_in_window(h, 1), 1);
        assert_eq!(hits_in_window(u32::MAX, 32), 32);
        // M = 2 of N = 3: one miss is tolerated, two are not.
        assert!(!tentative_expired(1, 2, 3));
        assert!(tentative_expired(2, 2, 3));
    }

    #[test]
    fn moving_hysteresis() {
        let tight = Matrix2::identity() * 1e-4;
        let loose = Matrix2::identity() * 1.0;
        // 1 m/s with a tight covariance: moving; with a loose one (σ = 1 m/s): not yet.
        assert!(update_moving(false, [1.0, 0.0], &tight, 0.5, 0.3, 2.0));
        assert!(!update_moving(false, [1.0, 0.0], &loose, 0.5, 0.3, 2.0));
        // Between the thresholds the flag keeps its value.
        assert!(update_moving(true, [0.4, 0.0], &tight, 0.5, 0.3, 2.0));
        assert!(!update_moving(false, [0.4, 0.0], &tight, 0.5, 0.3, 2.0));
        assert!(!update_moving(true, [0.2, 0.0], &tight, 0.5, 0.3, 2.0));
    }

    #[test]
    fn shadow_and_merge_occlusion() {
        let mut idx = OcclusionIndex::default();
        // A pole 5 m ahead of the sensor; wrap-around case with an observation at bearing ≈ π.
        idx.rebuild([0.0, 0.0], &[[5.0, 0.0], [-10.0, 0.01]], 0.4, 1.0);
        assert!(idx.is_occluded([8.0, 0.3])); // behind the pole, inside its shadow
        assert!(!idx.is_occluded([8.0, 1.5])); // beside the shadow
        assert!(!idx.is_occluded([3.0, 0.0])); // in front of the pole, not near it... 2 m away
        assert!(idx.is_occluded([4.5, 0.5])); // merged with the pole's observation
        assert!(idx.is_occluded([-14.0, -0.05])); // behind the one at bearing ≈ π, across ±π
        let mut empty = OcclusionIndex::default();
        empty.rebuild([0.0, 0.0], &[], 0.4, 1.0);
        assert!(!empty.is_occluded([1.0, 1.0]));
    }
}
