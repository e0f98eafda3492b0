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
//! - **Birth**: an observation no track took starts a tentative track, or a confirmed one when
//!   `M ≤ 1` or its detector score reaches `confirm_min_score`; below `birth_min_score` it starts
//!   none.
//! - **Duplicates**: of two tracks observed in this frame closer than the merge distance, the
//!   tentative one is dropped ([`DuplicateMerge`]).
//!
//! The rules are pure functions of numbers; [`observed`], [`missed`] and [`refresh_moving`] apply
//! them to a [`Track`], and the tracker calls those as its named steps.

use nalgebra::Matrix2;

use super::gating::Grid;
use super::tracked_object::{Track, TrackStatus};
use super::{Observation, TrackingConfig};

/// Shifts a scan into a hit history (bit 0 = the latest scan).
pub(crate) fn record_scan(history: u32, hit: bool) -> u32 {
    (history << 1) | u32::from(hit)
}

/// Hits among the last `window` scans of `history`.
pub(crate) fn hits_in_window(history: u32, window: u32) -> u32 {
    let mask = if window >= 32 {
        u32::MAX
    } else {
        (1u32 << window) - 1
    };
    (history & mask).count_ones()
}

/// True when a tentative track with this history and these consecutive misses should be dropped.
pub(crate) fn tentative_expired(consecutive_misses: u32, m: u32, n: u32) -> bool {
    consecutive_misses > n - m
}

/// The moving flag after this frame (see the module docs for the rule).
pub(crate) fn update_moving(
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

/// Whether an observation's detector score reaches `min` (never without a threshold or a score).
pub(crate) fn scores_at_least(o: &Observation, min: Option<f64>) -> bool {
    matches!((min, o.score), (Some(m), Some(s)) if s >= m)
}

/// Records a hit on track `t` observed by `obs`: counters, hit history, and confirmation (M of N
/// hits, or one detection scoring at least `confirm_min_score`).
pub(crate) fn observed(t: &mut Track, obs: &Observation, cfg: &TrackingConfig) {
    t.hits += 1;
    t.misses = 0;
    t.time_since_update_s = 0.0;
    t.occluded_this_coast = false;
    t.history = record_scan(t.history, true);
    if t.status != TrackStatus::Tentative
        || hits_in_window(t.history, cfg.confirm_window) >= cfg.confirm_hits
        || scores_at_least(obs, cfg.confirm_min_score)
    {
        t.status = TrackStatus::Confirmed;
    }
}

/// Records a miss on track `t`, `dt` seconds after the last frame: a tentative track expires, a
/// confirmed one coasts or is occluded (by this frame's `occlusion` index) until its coasting
/// limit. Returns whether the track is kept.
pub(crate) fn missed(
    t: &mut Track,
    dt: f64,
    occlusion: &OcclusionIndex,
    cfg: &TrackingConfig,
) -> bool {
    t.misses += 1;
    t.time_since_update_s += dt;
    t.history = record_scan(t.history, false);
    if t.status == TrackStatus::Tentative {
        return !tentative_expired(
            t.misses.min(u32::MAX as u64) as u32,
            cfg.confirm_hits,
            cfg.confirm_window,
        );
    }
    let occluded = occlusion.is_occluded([t.state[0], t.state[1]]);
    t.status = if occluded {
        TrackStatus::Occluded
    } else {
        TrackStatus::Coasting
    };
    t.occluded_this_coast |= occluded;
    let limit = if t.occluded_this_coast {
        cfg.occluded_max_coast_s
    } else {
        cfg.max_coast_s
    };
    t.time_since_update_s <= limit
}

/// Whether an observation no track took starts a track.
pub(crate) fn may_start_track(obs: &Observation, cfg: &TrackingConfig) -> bool {
    // A weak detection may confirm an object already tracked, but alone it is too likely a false
    // positive to start one.
    !matches!((cfg.birth_min_score, obs.score), (Some(min), Some(score)) if score < min)
}

/// The status a track starts with.
pub(crate) fn birth_status(obs: &Observation, cfg: &TrackingConfig) -> TrackStatus {
    if cfg.confirm_hits <= 1 || scores_at_least(obs, cfg.confirm_min_score) {
        TrackStatus::Confirmed
    } else {
        TrackStatus::Tentative
    }
}

/// Sets the moving flag of track `t` after this frame ([`update_moving`] on its velocity
/// estimate and velocity covariance).
pub(crate) fn refresh_moving(t: &mut Track, cfg: &TrackingConfig) {
    let vcov = Matrix2::new(
        t.covariance[(2, 2)],
        t.covariance[(2, 3)],
        t.covariance[(3, 2)],
        t.covariance[(3, 3)],
    );
    t.moving = update_moving(
        t.moving,
        [t.state[2], t.state[3]],
        &vcov,
        cfg.moving_speed_on_mps,
        cfg.moving_speed_off_mps,
        cfg.moving_confidence_sigmas,
    );
}

/// A tentative track observed in this frame closer than the merge distance to another observed
/// track follows the same object (a segment split in two): the tentative one (of two
/// tentatives, the one with fewer hits, then the younger) is dropped. Two confirmed tracks are
/// never merged: both were observed by separate segments, so they are two objects.
///
/// Holds the buffers of the merge, kept between frames.
#[derive(Debug, Clone, Default)]
pub(crate) struct DuplicateMerge {
    grid: Grid,
    updated: Vec<usize>,
    updated_pos: Vec<[f64; 2]>,
}

impl DuplicateMerge {
    /// Clears `keep[i]` of every track `i` that duplicates another at less than `d` metres
    /// (nothing when `d ≤ 0`). `keep` is indexed like `tracks`; tracks already dropped take
    /// no part.
    pub(crate) fn mark(&mut self, tracks: &[Track], keep: &mut [bool], d: f64) {
        if d <= 0.0 {
            return;
        }
        self.updated.clear();
        self.updated_pos.clear();
        for (i, t) in tracks.iter().enumerate() {
            if keep[i] && t.last_observation.is_some() {
                self.updated.push(i);
                self.updated_pos.push([t.state[0], t.state[1]]);
            }
        }
        self.grid.rebuild(d, self.updated_pos.iter().copied());
        for a in 0..self.updated.len() {
            let ia = self.updated[a];
            if !keep[ia] {
                continue;
            }
            let p = self.updated_pos[a];
            let mut drop_a = false;
            let (updated, updated_pos) = (&self.updated, &self.updated_pos);
            self.grid
                .for_each_in_box([p[0] - d, p[1] - d], [p[0] + d, p[1] + d], |b| {
                    let ib = updated[b];
                    if ib == ia || !keep[ib] || drop_a {
                        return;
                    }
                    let q = updated_pos[b];
                    if (p[0] - q[0]).hypot(p[1] - q[1]) >= d {
                        return;
                    }
                    let (ta, tb) = (&tracks[ia], &tracks[ib]);
                    // Two confirmed tracks with an observation each are two objects passing
                    // close (people side by side); only a tentative newcomer is a duplicate.
                    if ta.is_confirmed() && tb.is_confirmed() {
                        return;
                    }
                    if (ta.is_confirmed(), ta.hits, std::cmp::Reverse(ta.id))
                        >= (tb.is_confirmed(), tb.hits, std::cmp::Reverse(tb.id))
                    {
                        keep[ib] = false;
                    } else {
                        drop_a = true;
                    }
                });
            if drop_a {
                keep[ia] = false;
            }
        }
    }
}

/// This frame's observations as seen from the sensor, sorted by bearing, for shadow queries.
#[derive(Debug, Clone, Default)]
pub(crate) struct OcclusionIndex {
    sensor: [f64; 2],
    half_width_m: f64,
    near_m: f64,
    /// (bearing rad in (−π, π], range m, world x, world y)
    by_bearing: Vec<(f64, f64, f64, f64)>,
    max_half_angle_rad: f64,
}

impl OcclusionIndex {
    /// Rebuilds the index for a sensor at `sensor` (world m) and observations at `obs` (world m).
    pub(crate) fn rebuild(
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
    pub(crate) fn is_occluded(&self, p: [f64; 2]) -> bool {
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
    use crate::track::Tracker;
    use crate::types::Pose;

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

    #[test]
    fn tentative_confirms_after_m_hits_and_expires_without() {
        let mut tr = Tracker::new(TrackingConfig::default()).unwrap();
        let ego = Pose::default();
        let obs = [Observation::at(5.0, 0.0, 0)];
        let t = tr.update(0.0, &ego, &obs).unwrap();
        assert_eq!(t[0].status, TrackStatus::Tentative);
        let t = tr.update(0.1, &ego, &obs).unwrap();
        assert_eq!(t[0].status, TrackStatus::Confirmed);
        assert_eq!(t[0].hits, 2);
        // A one-off observation elsewhere dies after N − M + 1 = 2 misses.
        tr.update(0.2, &ego, &[obs[0].clone(), Observation::at(-20.0, 0.0, 1)])
            .unwrap();
        assert_eq!(tr.tracks().len(), 2);
        tr.update(0.3, &ego, &obs).unwrap();
        assert_eq!(tr.tracks().len(), 2);
        tr.update(0.4, &ego, &obs).unwrap();
        assert_eq!(tr.tracks().len(), 1);
    }

    #[test]
    fn duplicates_observed_together_are_merged() {
        let mut tr = Tracker::new(TrackingConfig::default()).unwrap();
        let ego = Pose::default();
        let one = [Observation::at(5.0, 0.0, 0)];
        for k in 0..5 {
            tr.update(k as f64 * 0.1, &ego, &one).unwrap();
        }
        let id = tr.tracks()[0].id;
        // The object's segment splits in two, 0.2 m apart, for a few frames.
        let split = [Observation::at(5.0, 0.1, 0), Observation::at(5.0, -0.1, 1)];
        for k in 5..8 {
            tr.update(k as f64 * 0.1, &ego, &split).unwrap();
        }
        assert_eq!(tr.tracks().len(), 1);
        assert_eq!(tr.tracks()[0].id, id);
    }

    #[test]
    fn low_score_observations_update_but_do_not_start_tracks() {
        let cfg = TrackingConfig {
            birth_min_score: Some(2.0),
            ..TrackingConfig::default()
        };
        let mut tr = Tracker::new(cfg).unwrap();
        let ego = Pose::default();
        let scored = |x: f64, s: f64, i: usize| Observation {
            score: Some(s),
            ..Observation::at(x, 0.0, i)
        };
        // A weak detection alone starts nothing; a strong one does.
        assert!(tr
            .update(0.0, &ego, &[scored(5.0, 1.0, 0)])
            .unwrap()
            .is_empty());
        let t = tr.update(0.1, &ego, &[scored(5.0, 3.0, 0)]).unwrap();
        assert_eq!(t.len(), 1);
        let id = t[0].id;
        // The weak detection now updates (and confirms) the existing track.
        let t = tr
            .update(0.2, &ego, &[scored(5.0, 1.0, 0), scored(-20.0, 1.0, 1)])
            .unwrap();
        assert_eq!(t.len(), 1);
        assert_eq!((t[0].id, t[0].last_observation), (id, Some(0)));
        assert_eq!(t[0].status, TrackStatus::Confirmed);
        // Observations without a score are not affected by the rule.
        assert_eq!(
            tr.update(0.3, &ego, &[Observation::at(-20.0, 0.0, 0)])
                .unwrap()
                .len(),
            2
        );
    }

    fn scored(x: f64, y: f64, score: f64, i: usize) -> Observation {
        Observation {
            score: Some(score),
            ..Observation::at(x, y, i)
        }
    }

    #[test]
    fn a_strong_detection_confirms_at_once() {
        let cfg = TrackingConfig {
            confirm_hits: 3,
            confirm_window: 3,
            confirm_min_score: Some(4.0),
            ..TrackingConfig::default()
        };
        let mut tr = Tracker::new(cfg).unwrap();
        let ego = Pose::default();
        // A strong detection starts a confirmed track; a weak one a tentative track.
        let t = tr
            .update(
                0.0,
                &ego,
                &[scored(5.0, 0.0, 5.0, 0), scored(-5.0, 0.0, 1.0, 1)],
            )
            .unwrap();
        let status = |t: &[Track], x: f64| {
            t.iter()
                .find(|t| (t.position_m()[0] - x).abs() < 0.5)
                .map(|t| t.status)
        };
        assert_eq!(status(t, 5.0), Some(TrackStatus::Confirmed));
        assert_eq!(status(t, -5.0), Some(TrackStatus::Tentative));
        // Two weak hits of 3 needed: still tentative; a strong second hit confirms.
        let t = tr
            .update(
                0.1,
                &ego,
                &[scored(5.0, 0.0, 5.0, 0), scored(-5.0, 0.0, 1.0, 1)],
            )
            .unwrap();
        assert_eq!(status(t, -5.0), Some(TrackStatus::Tentative));
        let t = tr
            .update(
                0.2,
                &ego,
                &[scored(5.0, 0.0, 5.0, 0), scored(-5.0, 0.0, 4.5, 1)],
            )
            .unwrap();
        assert_eq!(status(t, -5.0), Some(TrackStatus::Confirmed));
    }
}
