//! Global-nearest-neighbour assignment over the admissible pairs, one independent group at a time.
//!
//! In: the admissible pairs of a frame with their kinematic cost, the association mode and a
//! geometric score function. Out: for every track, the observation it gets (or none).
//!
//! Groups are the connected components of the bipartite gate graph (tracks and observations are
//! nodes, admissible pairs are edges); no assignment in one group can change the best one in
//! another, so solving each group alone is exactly the global optimum, at a cost set by the group
//! sizes. A group with one pair is assigned directly.
//!
//! Objective inside a group (the same one the brute-force test enumerates): first the largest
//! number of assigned pairs, then the smallest sum of costs. It is solved with `lsap` (the
//! shortest-augmenting-path LSAP of scipy's `linear_sum_assignment`) on the rectangular group
//! matrix, with inadmissible pairs priced at `max + δ`, `δ > n·(max − min)`, so that one more
//! admissible pair always beats any saving in cost; inadmissible pairs it returns are dropped.
//!
//! Cost per pair: `conventional` — the kinematic cost everywhere. `enhanced` (docs/method.md §8.3)
//! — in a group where some gate holds two or more observations or some observation lies in two or
//! more gates (equivalently: a component with at least two pairs), the geometric score plus
//! `w ×` the kinematic cost; elsewhere the kinematic cost.

use super::AssociationMode;
use crate::error::{Error, Result};

use super::gating::UnionFind;

/// An admissible pair with its kinematic cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Edge {
    /// Track index.
    pub track: usize,
    /// Observation index.
    pub obs: usize,
    /// Kinematic cost (the tracker uses `L^m + ln det S`).
    pub kinematic: f64,
}

/// What the last [`Associator::solve`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AssociationStats {
    /// Groups with at least one pair.
    pub groups: usize,
    /// Groups with two or more pairs (where enhanced mode uses the geometric score).
    pub ambiguous_groups: usize,
    /// Pairs in the largest group.
    pub largest_group_pairs: usize,
}

/// Reusable buffers for the per-frame assignment.
#[derive(Debug, Clone, Default)]
pub(crate) struct Associator {
    uf: UnionFind,
    order: Vec<(usize, usize)>,
    local_track: Vec<usize>,
    local_obs: Vec<usize>,
    rows: Vec<usize>,
    cols: Vec<usize>,
    cost: Vec<f64>,
    /// Per track of the last solve: whether it was in an ambiguous group.
    pub in_ambiguous_group: Vec<bool>,
    /// Enhanced mode: consult the geometric score only in groups whose kinematic margin
    /// ([`super::variants::kinematic_margin`]) is below this; `None`: always (the paper).
    pub kinematic_margin: Option<f64>,
}

const NONE: usize = usize::MAX;

impl Associator {
    /// Assigns observations to tracks. `geometric(track, obs)` is called only for pairs in
    /// ambiguous groups in enhanced mode. `track_to_obs` is resized to `n_tracks`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn solve(
        &mut self,
        n_tracks: usize,
        n_obs: usize,
        edges: &[Edge],
        mode: AssociationMode,
        kinematic_weight: f64,
        mut geometric: impl FnMut(usize, usize) -> f64,
        track_to_obs: &mut Vec<Option<usize>>,
    ) -> Result<AssociationStats> {
        track_to_obs.clear();
        track_to_obs.resize(n_tracks, None);
        self.in_ambiguous_group.clear();
        self.in_ambiguous_group.resize(n_tracks, false);
        let mut stats = AssociationStats::default();
        if edges.is_empty() {
            return Ok(stats);
        }
        self.uf.reset(n_tracks + n_obs);
        for e in edges {
            if e.track >= n_tracks || e.obs >= n_obs || !e.kinematic.is_finite() {
                return Err(Error::invalid(
                    "assignment",
                    format!("bad pair {e:?} for {n_tracks} tracks, {n_obs} observations"),
                ));
            }
            self.uf.union(e.track, n_tracks + e.obs);
        }
        self.order.clear();
        for (i, e) in edges.iter().enumerate() {
            let root = self.uf.find(e.track);
            self.order.push((root, i));
        }
        self.order.sort_unstable();
        self.local_track.clear();
        self.local_track.resize(n_tracks, NONE);
        self.local_obs.clear();
        self.local_obs.resize(n_obs, NONE);

        let mut start = 0;
        while start < self.order.len() {
            let root = self.order[start].0;
            let mut end = start;
            while end < self.order.len() && self.order[end].0 == root {
                end += 1;
            }
            stats.groups += 1;
            let n_pairs = end - start;
            stats.largest_group_pairs = stats.largest_group_pairs.max(n_pairs);
            if n_pairs == 1 {
                let e = edges[self.order[start].1];
                track_to_obs[e.track] = Some(e.obs);
            } else {
                stats.ambiguous_groups += 1;
                self.solve_group(
                    edges,
                    start,
                    end,
                    mode,
                    kinematic_weight,
                    &mut geometric,
                    track_to_obs,
                )?;
            }
            start = end;
        }
        Ok(stats)
    }

    #[allow(clippy::too_many_arguments)]
    fn solve_group(
        &mut self,
        edges: &[Edge],
        start: usize,
        end: usize,
        mode: AssociationMode,
        kinematic_weight: f64,
        geometric: &mut impl FnMut(usize, usize) -> f64,
        track_to_obs: &mut [Option<usize>],
    ) -> Result<()> {
        self.rows.clear();
        self.cols.clear();
        for &(_, i) in &self.order[start..end] {
            let e = edges[i];
            if self.local_track[e.track] == NONE {
                self.local_track[e.track] = self.rows.len();
                self.rows.push(e.track);
                self.in_ambiguous_group[e.track] = true;
            }
            if self.local_obs[e.obs] == NONE {
                self.local_obs[e.obs] = self.cols.len();
                self.cols.push(e.obs);
            }
        }
        let (nr, nc) = (self.rows.len(), self.cols.len());
        // Opt-in (`enhanced_kinematic_margin`): kinematics keeps a group it is sure of.
        let group: Vec<(usize, usize, f64)> = match (mode, self.kinematic_margin) {
            (AssociationMode::Enhanced, Some(_)) => self.order[start..end]
                .iter()
                .map(|&(_, i)| {
                    let e = edges[i];
                    (
                        self.local_track[e.track],
                        self.local_obs[e.obs],
                        e.kinematic,
                    )
                })
                .collect(),
            _ => Vec::new(),
        };
        let mode = match self.kinematic_margin {
            Some(m)
                if !group.is_empty() && super::variants::kinematic_margin(nr, nc, &group)? >= m =>
            {
                AssociationMode::Conventional
            }
            _ => mode,
        };
        self.cost.clear();
        self.cost.resize(nr * nc, f64::NAN);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &(_, i) in &self.order[start..end] {
            let e = edges[i];
            let c = match mode {
                AssociationMode::Conventional => e.kinematic,
                AssociationMode::Enhanced => {
                    geometric(e.track, e.obs) + kinematic_weight * e.kinematic
                }
            };
            if !c.is_finite() {
                return Err(Error::invalid(
                    "assignment",
                    format!(
                        "non-finite cost for track {} / observation {}",
                        e.track, e.obs
                    ),
                ));
            }
            lo = lo.min(c);
            hi = hi.max(c);
            self.cost[self.local_track[e.track] * nc + self.local_obs[e.obs]] = c;
        }
        let forbidden = hi + (nr.max(nc) as f64 + 1.0) * (hi - lo) + 1.0;
        for c in self.cost.iter_mut() {
            if c.is_nan() {
                *c = forbidden;
            }
        }
        let (ri, ci) = lsap::solve(nr, nc, &self.cost, false)
            .map_err(|e| Error::invalid("assignment", format!("lsap failed: {e:?}")))?;
        for (r, c) in ri.into_iter().zip(ci) {
            if self.cost[r * nc + c] < forbidden {
                track_to_obs[self.rows[r]] = Some(self.cols[c]);
            }
        }
        for &t in &self.rows {
            self.local_track[t] = NONE;
        }
        for &o in &self.cols {
            self.local_obs[o] = NONE;
        }
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Best (most pairs, then least cost) partial matching by exhaustive enumeration.
    pub(crate) fn brute_force(
        n_tracks: usize,
        n_obs: usize,
        cost: &dyn Fn(usize, usize) -> Option<f64>,
    ) -> (usize, f64) {
        #[allow(clippy::too_many_arguments)]
        fn rec(
            t: usize,
            n_tracks: usize,
            n_obs: usize,
            used: &mut Vec<bool>,
            cost: &dyn Fn(usize, usize) -> Option<f64>,
            count: usize,
            sum: f64,
            best: &mut (usize, f64),
        ) {
            if t == n_tracks {
                if count > best.0 || (count == best.0 && sum < best.1) {
                    *best = (count, sum);
                }
                return;
            }
            rec(t + 1, n_tracks, n_obs, used, cost, count, sum, best);
            for o in 0..n_obs {
                if used[o] {
                    continue;
                }
                if let Some(c) = cost(t, o) {
                    used[o] = true;
                    rec(t + 1, n_tracks, n_obs, used, cost, count + 1, sum + c, best);
                    used[o] = false;
                }
            }
        }
        let mut best = (0, f64::INFINITY);
        rec(
            0,
            n_tracks,
            n_obs,
            &mut vec![false; n_obs],
            cost,
            0,
            0.0,
            &mut best,
        );
        if best.0 == 0 {
            best.1 = 0.0;
        }
        best
    }

    fn random_edges(rng: &mut impl Rng, nt: usize, no: usize, density: f64) -> Vec<Edge> {
        let mut edges = Vec::new();
        for t in 0..nt {
            for o in 0..no {
                if rng.gen_bool(density) {
                    edges.push(Edge {
                        track: t,
                        obs: o,
                        kinematic: rng.gen_range(-2.0..9.21),
                    });
                }
            }
        }
        edges
    }

    fn check_one_to_one(out: &[Option<usize>], edges: &[Edge]) {
        let mut seen = std::collections::HashSet::new();
        for (t, o) in out.iter().enumerate() {
            if let Some(o) = o {
                assert!(seen.insert(*o), "observation {o} assigned twice");
                assert!(edges.iter().any(|e| e.track == t && e.obs == *o));
            }
        }
    }

    #[test]
    fn grouped_lsap_equals_brute_force_conventional() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut assoc = Associator::default();
        let mut out = Vec::new();
        for _ in 0..500 {
            let nt = rng.gen_range(0..7);
            let no = rng.gen_range(0..7);
            let density = rng.gen_range(0.1..0.8);
            let edges = random_edges(&mut rng, nt, no, density);
            assoc
                .solve(
                    nt,
                    no,
                    &edges,
                    AssociationMode::Conventional,
                    0.0,
                    |_, _| unreachable!(),
                    &mut out,
                )
                .unwrap();
            check_one_to_one(&out, &edges);
            let cost = |t: usize, o: usize| {
                edges
                    .iter()
                    .find(|e| e.track == t && e.obs == o)
                    .map(|e| e.kinematic)
            };
            let (bc, bs) = brute_force(nt, no, &cost);
            let count = out.iter().flatten().count();
            let sum: f64 = out
                .iter()
                .enumerate()
                .filter_map(|(t, o)| o.map(|o| cost(t, o).unwrap()))
                .sum();
            assert_eq!(count, bc, "{edges:?}");
            assert!((sum - bs).abs() < 1e-9, "{sum} vs {bs} for {edges:?}");
        }
    }

    /// Enhanced mode: the effective cost is geometric (+ w·kinematic) inside groups with ≥ 2
    /// pairs and kinematic in single-pair groups; the result is the brute-force optimum of that.
    #[test]
    fn grouped_lsap_equals_brute_force_enhanced() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let mut assoc = Associator::default();
        let mut out = Vec::new();
        let w = 0.1;
        for _ in 0..300 {
            let nt = rng.gen_range(1..6);
            let no = rng.gen_range(1..6);
            let edges = random_edges(&mut rng, nt, no, 0.4);
            let geo: Vec<f64> = (0..nt * no).map(|_| rng.gen_range(0.0..20.0)).collect();
            assoc
                .solve(
                    nt,
                    no,
                    &edges,
                    AssociationMode::Enhanced,
                    w,
                    |t, o| geo[t * no + o],
                    &mut out,
                )
                .unwrap();
            check_one_to_one(&out, &edges);
            // Degree of each node decides the group type: a component has ≥ 2 pairs iff one of
            // its nodes has degree ≥ 2; compute component pair counts the slow way.
            let mut comp: Vec<usize> = (0..nt + no).collect();
            fn root(c: &[usize], mut a: usize) -> usize {
                while c[a] != a {
                    a = c[a];
                }
                a
            }
            for e in &edges {
                let (a, b) = (root(&comp, e.track), root(&comp, nt + e.obs));
                comp[a] = b;
            }
            let pairs_in = |t: usize| {
                let r = root(&comp, t);
                edges.iter().filter(|e| root(&comp, e.track) == r).count()
            };
            let eff: Vec<Option<f64>> = (0..nt * no)
                .map(|k| {
                    let (t, o) = (k / no, k % no);
                    edges.iter().find(|e| e.track == t && e.obs == o).map(|e| {
                        if pairs_in(t) >= 2 {
                            geo[k] + w * e.kinematic
                        } else {
                            e.kinematic
                        }
                    })
                })
                .collect();
            let cost = |t: usize, o: usize| eff[t * no + o];
            let (bc, bs) = brute_force(nt, no, &cost);
            let count = out.iter().flatten().count();
            let sum: f64 = out
                .iter()
                .enumerate()
                .filter_map(|(t, o)| o.map(|o| cost(t, o).unwrap()))
                .sum();
            assert_eq!(count, bc);
            assert!((sum - bs).abs() < 1e-9, "{sum} vs {bs}");
        }
    }

    /// Two tracks, two observations, all four pairs admissible: kinematics prefers the swap,
    /// geometry prefers the straight assignment; each mode follows its cost.
    #[test]
    fn enhanced_lets_geometry_decide_ambiguous_group() {
        let edges = [
            Edge {
                track: 0,
                obs: 0,
                kinematic: 3.0,
            },
            Edge {
                track: 0,
                obs: 1,
                kinematic: 0.5,
            },
            Edge {
                track: 1,
                obs: 0,
                kinematic: 0.5,
            },
            Edge {
                track: 1,
                obs: 1,
                kinematic: 3.0,
            },
        ];
        let geo = |t: usize, o: usize| if t == o { 0.5 } else { 8.0 };
        let mut assoc = Associator::default();
        let mut out = Vec::new();
        assoc
            .solve(
                2,
                2,
                &edges,
                AssociationMode::Conventional,
                0.1,
                geo,
                &mut out,
            )
            .unwrap();
        assert_eq!(out, vec![Some(1), Some(0)]);
        let stats = assoc
            .solve(2, 2, &edges, AssociationMode::Enhanced, 0.1, geo, &mut out)
            .unwrap();
        assert_eq!(out, vec![Some(0), Some(1)]);
        assert_eq!(stats.ambiguous_groups, 1);
        assert!(assoc.in_ambiguous_group.iter().all(|&a| a));
    }
}
