//! The streaming tracker: one frame of observations and the ego pose in, the current tracks out.
//!
//! Per [`Tracker::update`]: predict every track to the frame's time (Δt from timestamps); move the
//! observations from the vehicle frame into the world frame with the ego pose (docs/method.md §6.3); gate
//! through the spatial grid; assign per independent group (conventional or enhanced); update the
//! assigned tracks (Kalman, geometric model, hits); coast, occlude or delete the others; start
//! tentative tracks from the unassigned observations; merge duplicates; set the moving flags.
//! All buffers are kept between frames, so a steady scene allocates nothing per frame except for
//! new tracks.

use nalgebra::Matrix2;

use super::assignment::{AssociationStats, Associator, Edge};
use super::bev::{giou, OrientedBox};
use super::gating::{gate_pairs, GatedPair, Grid};
use super::geometric::{GeometricKind, GeometricModel, GeometricParams};
use super::kalman::{self, Covariance, Innovation, State};
use super::lifecycle::{self, OcclusionIndex};
use super::{Observation, TrackingConfig};
use crate::error::{Error, Result};
use crate::types::Pose;

/// Where a track is in its life cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TrackStatus {
    /// Not yet confirmed (fewer than M hits in the last N scans).
    Tentative,
    /// Confirmed and observed in this frame.
    Confirmed,
    /// Confirmed, not observed in this frame, coasting on its prediction.
    Coasting,
    /// Confirmed, not observed, and merged with or shadowed by another observation of this frame;
    /// may coast for `occluded_max_coast_s`.
    Occluded,
}

/// One tracked object, in the world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Stable identity, unique over the tracker's life, starting at 1.
    pub id: u64,
    /// `[x, y, ẋ, ẏ]`, world frame, m and m/s, at the last update's time.
    pub state: State,
    /// Covariance of `state`.
    pub covariance: Covariance,
    /// Life-cycle status after this frame.
    pub status: TrackStatus,
    /// Whether the object moves (velocity test with hysteresis).
    pub moving: bool,
    /// Time since the track was created, seconds.
    pub age_s: f64,
    /// Frames since the track was created (0 in its first frame).
    pub age_frames: u64,
    /// Frames in which the track was observed.
    pub hits: u64,
    /// Consecutive frames without an observation.
    pub misses: u64,
    /// Time since the last observation, seconds.
    pub time_since_update_s: f64,
    /// `source_index` of the observation assigned in this frame.
    pub last_observation: Option<usize>,
    geometric: GeometricModel,
    history: u32,
    /// Occluded at some point since the last observation: keeps the longer coasting limit while
    /// the track drifts out of the shadow on an imperfect velocity estimate.
    occluded_this_coast: bool,
    /// Heading of the last observed box in the world frame, radians (external detections).
    box_heading_rad: Option<f64>,
}

impl Track {
    /// The track's geometric model (last K feature vectors or sizes).
    pub fn geometric(&self) -> &GeometricModel {
        &self.geometric
    }

    /// Position `(x, y)`, world frame, metres.
    pub fn position_m(&self) -> [f64; 2] {
        [self.state[0], self.state[1]]
    }

    /// Velocity `(ẋ, ẏ)`, world frame, m/s.
    pub fn velocity_mps(&self) -> [f64; 2] {
        [self.state[2], self.state[3]]
    }

    /// True once confirmed (confirmed, coasting or occluded).
    pub fn is_confirmed(&self) -> bool {
        self.status != TrackStatus::Tentative
    }

    /// The track's box in the ground plane: its (predicted) position, the mean length and width
    /// of its size model, the heading of its last observed box. `None` without a size model or
    /// a heading.
    pub fn ground_box(&self) -> Option<OrientedBox> {
        let heading_rad = self.box_heading_rad?;
        if self.geometric.kind() != Some(GeometricKind::Size) {
            return None;
        }
        let m = self.geometric.mean();
        Some(OrientedBox {
            centre_m: self.position_m(),
            length_m: m[0],
            width_m: m[1],
            heading_rad,
        })
    }
}

/// The ground-plane box of an observation at world position `z` seen from `ego`, when it has a
/// size and a heading.
fn observation_box(o: &Observation, z: [f64; 2], ego: &Pose) -> Option<OrientedBox> {
    let s = o.size_m?;
    Some(OrientedBox {
        centre_m: z,
        length_m: s[0],
        width_m: s[1],
        heading_rad: o.yaw_rad? + ego.yaw_rad,
    })
}

/// Whether an observation's detector score reaches `min` (never without a threshold or a score).
fn scores_at_least(o: &Observation, min: Option<f64>) -> bool {
    matches!((min, o.score), (Some(m), Some(s)) if s >= m)
}

/// Kalman-filter GNN tracker with the paper's enhanced association.
#[derive(Debug, Clone)]
pub struct Tracker {
    cfg: TrackingConfig,
    geo: GeometricParams,
    tracks: Vec<Track>,
    next_id: u64,
    last_time_s: Option<f64>,
    stats: AssociationStats,
    // Reused per-frame buffers.
    obs_world: Vec<[f64; 2]>,
    innovations: Vec<Option<Innovation>>,
    pairs: Vec<GatedPair>,
    edges: Vec<Edge>,
    stage_edges: Vec<Edge>,
    stage_track_to_obs: Vec<Option<usize>>,
    grid: Grid,
    assoc: Associator,
    track_to_obs: Vec<Option<usize>>,
    obs_used: Vec<bool>,
    obs_gates: Vec<u32>,
    occlusion: OcclusionIndex,
    keep: Vec<bool>,
    merge_grid: Grid,
    updated: Vec<usize>,
    updated_pos: Vec<[f64; 2]>,
}

impl Tracker {
    /// A tracker with no tracks. Fails when the configuration is out of range.
    pub fn new(cfg: TrackingConfig) -> Result<Self> {
        cfg.validate()?;
        let geo = GeometricParams {
            feature_floor: cfg.feature_spread_floor,
            size_floor_m: cfg.size_spread_floor_m,
            size_prior_m: cfg.size_prior_spread_m,
        };
        Ok(Self {
            cfg,
            geo,
            tracks: Vec::new(),
            next_id: 1,
            last_time_s: None,
            stats: AssociationStats::default(),
            obs_world: Vec::new(),
            innovations: Vec::new(),
            pairs: Vec::new(),
            edges: Vec::new(),
            stage_edges: Vec::new(),
            stage_track_to_obs: Vec::new(),
            grid: Grid::default(),
            assoc: Associator::default(),
            track_to_obs: Vec::new(),
            obs_used: Vec::new(),
            obs_gates: Vec::new(),
            occlusion: OcclusionIndex::default(),
            keep: Vec::new(),
            merge_grid: Grid::default(),
            updated: Vec::new(),
            updated_pos: Vec::new(),
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &TrackingConfig {
        &self.cfg
    }

    /// The current tracks (all statuses; filter with [`Track::is_confirmed`] for output).
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// Group statistics of the last frame's association.
    pub fn last_association_stats(&self) -> AssociationStats {
        self.stats
    }

    /// Processes one frame taken at `time_s` (seconds, strictly after the previous frame's) with
    /// the ego pose `ego` (vehicle → world, at `time_s`) and the frame's observations (vehicle
    /// frame). Returns the tracks after the frame.
    pub fn update(
        &mut self,
        time_s: f64,
        ego: &Pose,
        observations: &[Observation],
    ) -> Result<&[Track]> {
        self.validate_input(time_s, ego, observations)?;
        let dt = self.last_time_s.map_or(0.0, |t0| time_s - t0);
        let cfg = self.cfg.clone();
        let r = cfg.measurement_noise_m2;

        // Predict.
        self.innovations.clear();
        for t in &mut self.tracks {
            if dt > 0.0 {
                kalman::predict(
                    &mut t.state,
                    &mut t.covariance,
                    dt,
                    cfg.process_noise_psd_m2_s3,
                );
            }
            t.age_s += dt;
            t.age_frames += 1;
            t.last_observation = None;
            self.innovations
                .push(Innovation::new(&t.state, &t.covariance, r));
        }

        // Observations into the world frame.
        self.obs_world.clear();
        self.obs_world.extend(observations.iter().map(|o| {
            let (x, y) = ego.vehicle_to_world(o.position_vehicle_m[0], o.position_vehicle_m[1]);
            [x, y]
        }));

        // Gate and associate.
        self.grid
            .rebuild(cfg.grid_cell_m, self.obs_world.iter().copied());
        self.pairs.clear();
        gate_pairs(
            &self.innovations,
            &self.obs_world,
            &self.grid,
            cfg.gate_chi2,
            &mut self.pairs,
        );
        self.edges.clear();
        self.obs_gates.clear();
        self.obs_gates.resize(observations.len(), 0);
        for p in &self.pairs {
            let ln_det = self.innovations[p.track].map_or(0.0, |i| i.ln_det_s);
            let mut kinematic = p.mahalanobis2 + ln_det;
            // The boxes' overlap sees what the centres do not: a box of another size or heading
            // (a parked car beside the tracked one) costs up to 2·w more.
            if let Some(w) = cfg.box_cost_weight {
                let tb = self.tracks[p.track].ground_box();
                let ob = observation_box(&observations[p.obs], self.obs_world[p.obs], ego);
                if let (Some(tb), Some(ob)) = (tb, ob) {
                    kinematic += w * (1.0 - giou(&tb, &ob));
                }
            }
            self.edges.push(Edge {
                track: p.track,
                obs: p.obs,
                kinematic,
            });
            self.obs_gates[p.obs] += 1;
        }
        let tracks = &self.tracks;
        let geo = self.geo;
        // An observation or model without comparable geometry scores the expected value of a
        // matching one (1), so kinematics (the weighted term) decides those pairs.
        let geometric = |t: usize, o: usize| {
            tracks[t]
                .geometric
                .score(&observations[o], &geo)
                .unwrap_or(1.0)
        };
        let low = |o: usize| {
            cfg.second_stage_below_score
                .is_some_and(|min| observations[o].score.is_some_and(|s| s < min))
        };
        let two_stage = cfg.second_stage_below_score.is_some();
        self.stage_edges.clear();
        if two_stage {
            // First stage: the confident observations alone.
            self.stage_edges
                .extend(self.edges.iter().filter(|e| !low(e.obs)).copied());
        }
        self.assoc.kinematic_margin = cfg.enhanced_kinematic_margin;
        self.stats = self.assoc.solve(
            self.tracks.len(),
            observations.len(),
            if two_stage {
                &self.stage_edges
            } else {
                &self.edges
            },
            cfg.association,
            cfg.enhanced_kinematic_weight,
            &geometric,
            &mut self.track_to_obs,
        )?;
        if two_stage {
            // Second stage: the weak observations, offered to the tracks still without one.
            let track_to_obs = &self.track_to_obs;
            self.stage_edges.clear();
            self.stage_edges.extend(
                self.edges
                    .iter()
                    .filter(|e| low(e.obs) && track_to_obs[e.track].is_none())
                    .copied(),
            );
            let second = self.assoc.solve(
                self.tracks.len(),
                observations.len(),
                &self.stage_edges,
                cfg.association,
                cfg.enhanced_kinematic_weight,
                &geometric,
                &mut self.stage_track_to_obs,
            )?;
            for (t, o) in self.track_to_obs.iter_mut().zip(&self.stage_track_to_obs) {
                if t.is_none() {
                    *t = *o;
                }
            }
            self.stats.groups += second.groups;
            self.stats.ambiguous_groups += second.ambiguous_groups;
            self.stats.largest_group_pairs = self
                .stats
                .largest_group_pairs
                .max(second.largest_group_pairs);
        }

        // An observation that lay in several gates while one of those tracks went without one may
        // be a merged segment of two objects: it updates the winner's position but not its shape
        // model, which it does not describe.
        let mut possibly_merged = std::mem::take(&mut self.obs_used);
        possibly_merged.clear();
        possibly_merged.resize(observations.len(), false);
        for p in &self.pairs {
            if self.track_to_obs[p.track].is_none() {
                possibly_merged[p.obs] = true;
            }
        }

        // Update the assigned tracks, coast the others.
        self.occlusion.rebuild(
            [ego.x_m, ego.y_m],
            &self.obs_world,
            cfg.occluder_half_width_m,
            cfg.occlusion_near_m,
        );
        self.keep.clear();
        for (ti, t) in self.tracks.iter_mut().enumerate() {
            let mut keep = true;
            match self.track_to_obs[ti] {
                Some(o) => {
                    kalman::update(&mut t.state, &mut t.covariance, self.obs_world[o], r);
                    if !(possibly_merged[o] && self.obs_gates[o] > 1) {
                        t.geometric.push(&observations[o]);
                    }
                    t.hits += 1;
                    t.misses = 0;
                    t.time_since_update_s = 0.0;
                    t.occluded_this_coast = false;
                    t.last_observation = Some(observations[o].source_index);
                    t.box_heading_rad = observations[o].yaw_rad.map(|y| y + ego.yaw_rad);
                    t.history = lifecycle::record_scan(t.history, true);
                    if t.status != TrackStatus::Tentative
                        || lifecycle::hits_in_window(t.history, cfg.confirm_window)
                            >= cfg.confirm_hits
                        || scores_at_least(&observations[o], cfg.confirm_min_score)
                    {
                        t.status = TrackStatus::Confirmed;
                    }
                }
                None => {
                    t.misses += 1;
                    t.time_since_update_s += dt;
                    t.history = lifecycle::record_scan(t.history, false);
                    if t.status == TrackStatus::Tentative {
                        keep = !lifecycle::tentative_expired(
                            t.misses.min(u32::MAX as u64) as u32,
                            cfg.confirm_hits,
                            cfg.confirm_window,
                        );
                    } else {
                        let occluded = self.occlusion.is_occluded([t.state[0], t.state[1]]);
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
                        keep = t.time_since_update_s <= limit;
                    }
                }
            }
            self.keep.push(keep);
        }
        self.obs_used = possibly_merged;

        // New tentative tracks from unassigned observations.
        self.obs_used.clear();
        self.obs_used.resize(observations.len(), false);
        for o in self.track_to_obs.iter().flatten() {
            self.obs_used[*o] = true;
        }
        for (o, obs) in observations.iter().enumerate() {
            if self.obs_used[o] {
                continue;
            }
            // A weak detection may confirm an object already tracked, but alone it is too
            // likely a false positive to start one.
            if let (Some(min), Some(score)) = (cfg.birth_min_score, obs.score) {
                if score < min {
                    continue;
                }
            }
            let z = self.obs_world[o];
            let mut cov = Covariance::zeros();
            cov[(0, 0)] = r;
            cov[(1, 1)] = r;
            cov[(2, 2)] = cfg.initial_velocity_variance_m2_s2;
            cov[(3, 3)] = cfg.initial_velocity_variance_m2_s2;
            let mut geometric = GeometricModel::new(cfg.geometric_window);
            geometric.push(obs);
            let status = if cfg.confirm_hits <= 1 || scores_at_least(obs, cfg.confirm_min_score) {
                TrackStatus::Confirmed
            } else {
                TrackStatus::Tentative
            };
            self.tracks.push(Track {
                id: self.next_id,
                state: State::new(z[0], z[1], 0.0, 0.0),
                covariance: cov,
                status,
                moving: false,
                age_s: 0.0,
                age_frames: 0,
                hits: 1,
                misses: 0,
                time_since_update_s: 0.0,
                last_observation: Some(obs.source_index),
                geometric,
                history: 1,
                occluded_this_coast: false,
                box_heading_rad: obs.yaw_rad.map(|y| y + ego.yaw_rad),
            });
            self.next_id += 1;
            self.keep.push(true);
        }

        self.merge_duplicates();

        for t in &mut self.tracks {
            let vcov = Matrix2::new(
                t.covariance[(2, 2)],
                t.covariance[(2, 3)],
                t.covariance[(3, 2)],
                t.covariance[(3, 3)],
            );
            t.moving = lifecycle::update_moving(
                t.moving,
                [t.state[2], t.state[3]],
                &vcov,
                cfg.moving_speed_on_mps,
                cfg.moving_speed_off_mps,
                cfg.moving_confidence_sigmas,
            );
        }

        let mut i = 0;
        let keep = &self.keep;
        self.tracks.retain(|_| {
            i += 1;
            keep[i - 1]
        });
        self.last_time_s = Some(time_s);
        Ok(&self.tracks)
    }

    /// A tentative track observed in this frame closer than the merge distance to another observed
    /// track follows the same object (a segment split in two): the tentative one (of two
    /// tentatives, the one with fewer hits, then the younger) is dropped. Two confirmed tracks are
    /// never merged: both were observed by separate segments, so they are two objects.
    fn merge_duplicates(&mut self) {
        let d = self.cfg.duplicate_merge_distance_m;
        if d <= 0.0 {
            return;
        }
        self.updated.clear();
        self.updated_pos.clear();
        for (i, t) in self.tracks.iter().enumerate() {
            if self.keep[i] && t.last_observation.is_some() {
                self.updated.push(i);
                self.updated_pos.push([t.state[0], t.state[1]]);
            }
        }
        self.merge_grid.rebuild(d, self.updated_pos.iter().copied());
        for a in 0..self.updated.len() {
            let ia = self.updated[a];
            if !self.keep[ia] {
                continue;
            }
            let p = self.updated_pos[a];
            let mut drop_a = false;
            let (tracks, keep, updated, updated_pos) = (
                &self.tracks,
                &mut self.keep,
                &self.updated,
                &self.updated_pos,
            );
            self.merge_grid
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
                self.keep[ia] = false;
            }
        }
    }

    fn validate_input(&self, time_s: f64, ego: &Pose, observations: &[Observation]) -> Result<()> {
        if !time_s.is_finite() {
            return Err(Error::invalid(
                "tracker update",
                format!("time {time_s} s is not finite"),
            ));
        }
        if let Some(t0) = self.last_time_s {
            if time_s <= t0 {
                return Err(Error::invalid(
                    "tracker update",
                    format!("time {time_s} s is not after the previous frame's {t0} s"),
                ));
            }
        }
        if !(ego.x_m.is_finite() && ego.y_m.is_finite() && ego.yaw_rad.is_finite()) {
            return Err(Error::invalid(
                "tracker update",
                format!("ego pose at {time_s} s has a non-finite value: {ego:?}"),
            ));
        }
        for (i, o) in observations.iter().enumerate() {
            let bad_pos = o.position_vehicle_m.iter().any(|v| !v.is_finite());
            let bad_feat = o.features.is_some_and(|f| f.iter().any(|v| !v.is_finite()));
            let bad_size = o
                .size_m
                .is_some_and(|s| s.iter().any(|v| !(v.is_finite() && *v >= 0.0)));
            if bad_pos || bad_feat || bad_size {
                return Err(Error::invalid(
                    "tracker update",
                    format!(
                        "observation {i} (source index {}) at {time_s} s has a non-finite {}",
                        o.source_index,
                        if bad_pos {
                            "position"
                        } else if bad_feat {
                            "feature"
                        } else {
                            "or negative size"
                        }
                    ),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_non_increasing_time_and_bad_input() {
        let mut tr = Tracker::new(TrackingConfig::default()).unwrap();
        let ego = Pose::default();
        tr.update(1.0, &ego, &[Observation::at(1.0, 2.0, 0)])
            .unwrap();
        let err = tr.update(1.0, &ego, &[]).unwrap_err().to_string();
        assert!(err.contains("not after"), "{err}");
        assert!(tr.update(0.5, &ego, &[]).is_err());
        let err = tr
            .update(1.1, &ego, &[Observation::at(f64::NAN, 0.0, 7)])
            .unwrap_err()
            .to_string();
        assert!(err.contains("source index 7"), "{err}");
        // A refused frame changes nothing: the next good frame still works.
        assert_eq!(
            tr.update(1.1, &ego, &[Observation::at(1.0, 2.0, 0)])
                .unwrap()
                .len(),
            1
        );
        let bad = TrackingConfig {
            gate_chi2: -1.0,
            ..TrackingConfig::default()
        };
        assert!(Tracker::new(bad)
            .unwrap_err()
            .to_string()
            .contains("gate_chi2"));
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

    /// One stage: the weak detection next to the track takes it and the strong one 0.3 m away
    /// starts a track of its own. Two stages: the strong one is assigned first.
    #[test]
    fn second_stage_offers_weak_detections_only_to_tracks_left_over() {
        let ego = Pose::default();
        for (two_stage, want) in [(None, 0), (Some(2.0), 1)] {
            let cfg = TrackingConfig {
                association: crate::track::AssociationMode::Conventional,
                second_stage_below_score: two_stage,
                ..TrackingConfig::default()
            };
            let mut tr = Tracker::new(cfg).unwrap();
            for k in 0..4 {
                tr.update(0.1 * k as f64, &ego, &[scored(10.0, 0.0, 5.0, 0)])
                    .unwrap();
            }
            let id = tr.tracks()[0].id;
            let frame = [scored(10.05, 0.0, 1.0, 0), scored(10.3, 0.0, 5.0, 1)];
            let t = tr.update(0.4, &ego, &frame).unwrap();
            let old = t.iter().find(|t| t.id == id).unwrap();
            assert_eq!(old.last_observation, Some(want), "{two_stage:?}");
        }
        // A weak detection still goes to a track the strong ones left without one.
        let cfg = TrackingConfig {
            second_stage_below_score: Some(2.0),
            ..TrackingConfig::default()
        };
        let mut tr = Tracker::new(cfg).unwrap();
        for k in 0..3 {
            let f = [scored(10.0, 0.0, 5.0, 0), scored(-10.0, 0.0, 5.0, 1)];
            tr.update(0.1 * k as f64, &ego, &f).unwrap();
        }
        let t = tr
            .update(
                0.3,
                &ego,
                &[scored(10.0, 0.0, 5.0, 0), scored(-10.0, 0.0, 1.0, 1)],
            )
            .unwrap();
        assert_eq!(t.len(), 2);
        assert!(t.iter().all(|t| t.last_observation.is_some()));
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

    /// A car box tracked at heading 0; two detections: one 0.5 m ahead along its length, the
    /// same box; one 0.45 m to its side, turned by 90°. The centres prefer the turned one
    /// (d² 0.2025 against 0.25); the box term (1 − GIoU: 0.22 for the shifted box, 0.8 or more
    /// for the turned one) prefers the same box.
    #[test]
    fn box_cost_prefers_the_box_that_overlaps() {
        let ego = Pose::default();
        let car = |x: f64, y: f64, yaw: f64, i: usize| Observation {
            size_m: Some([4.0, 1.8, 1.5]),
            yaw_rad: Some(yaw),
            ..Observation::at(x, y, i)
        };
        for (w, want) in [(None, 1), (Some(2.0), 0)] {
            let cfg = TrackingConfig {
                association: crate::track::AssociationMode::Conventional,
                measurement_noise_m2: 0.1,
                gate_chi2: 40.0,
                box_cost_weight: w,
                ..TrackingConfig::default()
            };
            let mut tr = Tracker::new(cfg).unwrap();
            for k in 0..5 {
                tr.update(0.1 * k as f64, &ego, &[car(10.0, 0.0, 0.0, 0)])
                    .unwrap();
            }
            let id = tr.tracks()[0].id;
            let b = tr.tracks()[0].ground_box().unwrap();
            assert!((b.length_m - 4.0).abs() < 1e-9 && (b.width_m - 1.8).abs() < 1e-9);
            let frame = [
                car(10.5, 0.0, 0.0, 0),
                car(10.0, -0.45, std::f64::consts::FRAC_PI_2, 1),
            ];
            let t = tr.update(0.5, &ego, &frame).unwrap();
            let old = t.iter().find(|t| t.id == id).unwrap();
            assert_eq!(old.last_observation, Some(want), "{w:?}");
        }
    }
}
