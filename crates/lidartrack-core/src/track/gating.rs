//! Gating: which observation–track pairs are admissible, and which of them form independent
//! groups.
//!
//! In: the tracks' innovation statistics and the observations' world-frame positions. Out: the
//! admissible pairs `(track, observation, L^m)` with `L^m ≤ G`, found through a uniform spatial
//! grid so the cost is about `tracks × cells per gate` rather than `tracks × observations`; and a
//! union-find over the bipartite gate graph whose connected components are the independent
//! assignment problems.

use super::kalman::Innovation;

/// A uniform grid of points in the plane, rebuilt each frame into reused buffers.
///
/// Points are kept sorted by cell key; a cell's points are found by binary search.
#[derive(Debug, Clone, Default)]
pub(crate) struct Grid {
    cell_m: f64,
    entries: Vec<(u64, usize)>,
}

fn cell_coord(v: f64, cell_m: f64) -> i32 {
    // Saturating cast: positions far outside ±2e9 cells share the edge cell, which only costs
    // candidates, never correctness (the caller checks each pair exactly).
    (v / cell_m).floor() as i32
}

fn key(cx: i32, cy: i32) -> u64 {
    ((cx as u32 as u64) << 32) | (cy as u32 as u64)
}

impl Grid {
    /// Rebuilds the grid over `points` (world metres) with cells of `cell_m` metres.
    pub(crate) fn rebuild(&mut self, cell_m: f64, points: impl Iterator<Item = [f64; 2]>) {
        self.cell_m = cell_m;
        self.entries.clear();
        for (i, p) in points.enumerate() {
            self.entries
                .push((key(cell_coord(p[0], cell_m), cell_coord(p[1], cell_m)), i));
        }
        self.entries.sort_unstable();
    }

    /// Calls `f` with the index of every point whose cell overlaps the box `[min, max]`
    /// (a superset of the points inside the box).
    pub(crate) fn for_each_in_box(&self, min: [f64; 2], max: [f64; 2], mut f: impl FnMut(usize)) {
        if self.entries.is_empty() {
            return;
        }
        let (x0, x1) = (
            cell_coord(min[0], self.cell_m),
            cell_coord(max[0], self.cell_m),
        );
        let (y0, y1) = (
            cell_coord(min[1], self.cell_m),
            cell_coord(max[1], self.cell_m),
        );
        let cells = (x1 as i64 - x0 as i64 + 1) * (y1 as i64 - y0 as i64 + 1);
        // A huge gate (a long-coasting track) touches more cells than there are points: scanning
        // all points is then cheaper than visiting the cells.
        if cells > self.entries.len() as i64 {
            for &(_, i) in &self.entries {
                f(i);
            }
            return;
        }
        for cx in x0..=x1 {
            for cy in y0..=y1 {
                let k = key(cx, cy);
                let start = self.entries.partition_point(|e| e.0 < k);
                for &(ek, i) in &self.entries[start..] {
                    if ek != k {
                        break;
                    }
                    f(i);
                }
            }
        }
    }
}

/// One admissible pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GatedPair {
    /// Index into the tracker's track list.
    pub track: usize,
    /// Index into this frame's observations.
    pub obs: usize,
    /// Squared Mahalanobis distance `L^m`.
    pub mahalanobis2: f64,
}

/// Appends to `out` every pair with `L^m ≤ gate`, using `grid` built over `obs_world`.
/// Tracks without innovation statistics (`None`) gate nothing.
pub(crate) fn gate_pairs(
    innovations: &[Option<Innovation>],
    obs_world: &[[f64; 2]],
    grid: &Grid,
    gate: f64,
    out: &mut Vec<GatedPair>,
) {
    for (t, inn) in innovations.iter().enumerate() {
        let Some(inn) = inn else { continue };
        let [hx, hy] = inn.gate_half_widths_m(gate);
        let c = inn.predicted_m;
        grid.for_each_in_box([c[0] - hx, c[1] - hy], [c[0] + hx, c[1] + hy], |o| {
            let d2 = inn.mahalanobis2(obs_world[o]);
            if d2 <= gate {
                out.push(GatedPair {
                    track: t,
                    obs: o,
                    mahalanobis2: d2,
                });
            }
        });
    }
}

/// Union-find with path halving and union by size, over reused buffers.
#[derive(Debug, Clone, Default)]
pub(crate) struct UnionFind {
    parent: Vec<usize>,
    size: Vec<usize>,
}

impl UnionFind {
    /// Resets to `n` singleton sets.
    pub(crate) fn reset(&mut self, n: usize) {
        self.parent.clear();
        self.parent.extend(0..n);
        self.size.clear();
        self.size.resize(n, 1);
    }

    /// The representative of `a`'s set.
    pub(crate) fn find(&mut self, mut a: usize) -> usize {
        while self.parent[a] != a {
            self.parent[a] = self.parent[self.parent[a]];
            a = self.parent[a];
        }
        a
    }

    /// Joins the sets of `a` and `b`.
    pub(crate) fn union(&mut self, a: usize, b: usize) {
        let (mut ra, mut rb) = (self.find(a), self.find(b));
        if ra == rb {
            return;
        }
        if self.size[ra] < self.size[rb] {
            std::mem::swap(&mut ra, &mut rb);
        }
        self.parent[rb] = ra;
        self.size[ra] += self.size[rb];
    }
}

#[cfg(test)]
mod tests {
    use super::super::kalman::{Covariance, State};
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The grid finds exactly the pairs a full tracks × observations scan finds.
    #[test]
    fn grid_gating_equals_exhaustive_gating() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let gate = 9.21;
        let mut inns = Vec::new();
        for _ in 0..200 {
            let x = State::new(
                rng.gen_range(-50.0..50.0),
                rng.gen_range(-50.0..50.0),
                0.0,
                0.0,
            );
            let s = rng.gen_range(0.01..3.0);
            let mut p = Covariance::identity() * s;
            p[(0, 1)] = 0.3 * s;
            p[(1, 0)] = 0.3 * s;
            inns.push(Innovation::new(&x, &p, 0.02));
        }
        inns.push(None);
        let obs: Vec<[f64; 2]> = (0..300)
            .map(|_| [rng.gen_range(-55.0..55.0), rng.gen_range(-55.0..55.0)])
            .collect();
        let mut grid = Grid::default();
        grid.rebuild(2.0, obs.iter().copied());
        let mut fast = Vec::new();
        gate_pairs(&inns, &obs, &grid, gate, &mut fast);
        let mut slow = Vec::new();
        for (t, inn) in inns.iter().enumerate() {
            let Some(inn) = inn else { continue };
            for (o, z) in obs.iter().enumerate() {
                if inn.mahalanobis2(*z) <= gate {
                    slow.push((t, o));
                }
            }
        }
        let mut fast: Vec<(usize, usize)> = fast.iter().map(|p| (p.track, p.obs)).collect();
        fast.sort_unstable();
        slow.sort_unstable();
        assert!(!slow.is_empty());
        assert_eq!(fast, slow);
    }

    #[test]
    fn union_find_components() {
        let mut uf = UnionFind::default();
        uf.reset(6);
        uf.union(0, 3);
        uf.union(3, 4);
        uf.union(1, 5);
        assert_eq!(uf.find(0), uf.find(4));
        assert_eq!(uf.find(1), uf.find(5));
        assert_ne!(uf.find(0), uf.find(1));
        assert_ne!(uf.find(2), uf.find(0));
    }
}
