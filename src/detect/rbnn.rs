//! RBNN-2 clustering (radially bounded nearest neighbour, SPEC §2.2): points in (sensor frame,
//! metres), a cluster label per point out.
//!
//! **Definition** (exact, so the partition is reproducible and comparable with DBSCAN):
//! - distance: `d²(i, j) = (xᵢ−xⱼ)² + (yᵢ−yⱼ)² + (zᵢ−zⱼ)²`, evaluated in `f64` from the `f32`
//!   coordinates (each difference of the two coordinates widened to `f64`, squares summed in the
//!   order x, y, z); see [`dist2`]. Points `i ≠ j` are **neighbours** when `d² ≤ r²` (`r²` in
//!   `f64`). A point is never its own neighbour; duplicates of it are.
//! - a point with at least `N_r` neighbours is **kept** (a DBSCAN *core point* with
//!   `min_samples = N_r + 1`, because DBSCAN counts the point itself); the others are **noise**.
//! - the **clusters** are the connected components of the kept points under the neighbour
//!   relation. Noise points only join a cluster with the optional border rule
//!   ([`BorderRule::Dbscan`]): a noise point with at least one kept neighbour takes the cluster
//!   of its nearest kept neighbour (ties: the one with the smallest input index). Unlike DBSCAN,
//!   whose border assignment depends on visiting order, this is order-independent.
//! - cluster ids are numbered in the order of each cluster's smallest input index.
//!
//! **Speed**: a uniform grid of side `r/√3` (see [`Rbnn::cluster`]), flat sorted arrays, a
//! neighbour count with early exit at `N_r`, and union-find over cells. No allocation per point;
//! all buffers live in [`Rbnn`] and are reused across frames. Points farther than about
//! 1.8·10⁵·r from the origin are treated as noise (the cell index would overflow).

/// What happens to noise points next to a cluster.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BorderRule {
    /// RBNN-2 as in the paper: points with fewer than `N_r` neighbours are noise.
    #[default]
    None,
    /// DBSCAN's border points: noise next to a kept point joins that point's cluster.
    Dbscan,
}

/// Squared distance as the clustering defines it: `f64` arithmetic on `f32` coordinates.
#[inline(always)]
pub fn dist2(a: &[f32; 3], b: &[f32; 3]) -> f64 {
    let dx = a[0] as f64 - b[0] as f64;
    let dy = a[1] as f64 - b[1] as f64;
    let dz = a[2] as f64 - b[2] as f64;
    dx * dx + dy * dy + dz * dz
}

/// Result of one clustering run.
#[derive(Debug, Clone, Default)]
pub struct Clustering {
    /// Per input point: cluster id (`0..num_clusters`), or −1 for noise.
    pub labels: Vec<i32>,
    /// Number of clusters.
    pub num_clusters: usize,
    /// `members[offsets[c]..offsets[c + 1]]` are the input indices of cluster `c`, ascending.
    pub offsets: Vec<u32>,
    /// Input indices of all clustered points, grouped by cluster.
    pub members: Vec<u32>,
}

impl Clustering {
    /// Input indices of cluster `c`, ascending.
    pub fn cluster(&self, c: usize) -> &[u32] {
        &self.members[self.offsets[c] as usize..self.offsets[c + 1] as usize]
    }
}

/// Reusable RBNN-2 clusterer (keeps its buffers between frames).
#[derive(Debug, Default)]
pub struct Rbnn {
    keyed: Vec<(u64, u32)>,
    keyed_tmp: Vec<(u64, u32)>,
    cell_idx: Vec<[i64; 3]>,
    hist: Vec<u32>,
    pts: Vec<[f32; 3]>,
    orig: Vec<u32>,
    cell_key: Vec<u64>,
    cell_start: Vec<u32>,
    cell_core: Vec<u32>,
    cell_lo: Vec<[f32; 3]>,
    cell_hi: Vec<[f32; 3]>,
    kept: Vec<bool>,
    parent: Vec<u32>,
    root_label: Vec<i32>,
    pos_of: Vec<u32>,
    cursor: Vec<u32>,
    out: Clustering,
}

/// Bits per axis in a cell key; cell indices are offset by `2^20` so they stay positive.
const AXIS_BITS: u32 = 21;
const AXIS_OFFSET: i64 = 1 << 20;
const INVALID_KEY: u64 = u64::MAX;

impl Rbnn {
    /// An empty clusterer.
    pub fn new() -> Self {
        Self::default()
    }

    /// Clusters `points` with radius `radius_m` and minimum neighbour count `min_neighbours`
    /// (module docs give the exact rule). Non-finite points are noise.
    ///
    /// Grid: cells of side `s = r/√3 · (1 − 10⁻⁶)`, so two points of one cell are always
    /// neighbours and a neighbour is at most two cells away on each axis. Points are sorted by
    /// cell key `(ix, iy, iz)`; the 25 columns `(ix+a, iy+b)` around a cell, each a contiguous run
    /// of keys `iz−2 … iz+2`, are found by 25 cursors that only move forward as the sweep moves
    /// through the sorted cells (no hashing). Kept points of one cell form one union-find node.
    pub fn cluster(
        &mut self,
        points: &[[f32; 3]],
        radius_m: f64,
        min_neighbours: usize,
        border: BorderRule,
    ) -> &Clustering {
        let n = points.len();
        let r2 = radius_m * radius_m;
        let inv_side = 3f64.sqrt() / (radius_m * (1.0 - 1e-6));
        let limit = (AXIS_OFFSET - 3) as f64;

        // Cell indices, and the box they span (padded by 2 so a column never wraps).
        self.cell_idx.clear();
        let (mut lo, mut hi) = ([i64::MAX; 3], [i64::MIN; 3]);
        for p in points {
            let c = [
                (p[0] as f64 * inv_side).floor(),
                (p[1] as f64 * inv_side).floor(),
                (p[2] as f64 * inv_side).floor(),
            ];
            let c = if c.iter().all(|v| v.abs() < limit) {
                let c = [c[0] as i64, c[1] as i64, c[2] as i64];
                for k in 0..3 {
                    lo[k] = lo[k].min(c[k]);
                    hi[k] = hi[k].max(c[k]);
                }
                c
            } else {
                [i64::MIN; 3] // non-finite or beyond ±10⁵ m: never a neighbour
            };
            self.cell_idx.push(c);
        }
        let space = if lo[0] == i64::MAX {
            KeySpace::wide()
        } else {
            let dims = [0, 1, 2].map(|k| (hi[k] - lo[k] + 5) as u128);
            if dims[0] * dims[1] * dims[2] < (1u128 << 32) {
                KeySpace {
                    base: [lo[0] - 2, lo[1] - 2, lo[2] - 2],
                    ny: dims[1] as i64,
                    nz: dims[2] as i64,
                }
            } else {
                KeySpace::wide()
            }
        };
        self.keyed.clear();
        for (i, c) in self.cell_idx.iter().enumerate() {
            let key = if c[0] == i64::MIN {
                INVALID_KEY
            } else {
                space.key(*c)
            };
            self.keyed.push((key, i as u32));
        }
        // Invalid points take no part; dropping them keeps the 32-bit sort exact.
        self.keyed.retain(|e| e.0 != INVALID_KEY);
        if space.ny < (1 << AXIS_BITS) {
            // Compact 32-bit keys (invalid keys kept apart): two 16-bit counting-sort passes.
            radix_sort_u32_keys(&mut self.keyed, &mut self.keyed_tmp, &mut self.hist);
        } else {
            self.keyed.sort_unstable();
        }
        self.pts.clear();
        self.orig.clear();
        self.cell_key.clear();
        self.cell_start.clear();
        for (k, &(key, i)) in self.keyed.iter().enumerate() {
            if self.cell_key.last() != Some(&key) {
                self.cell_key.push(key);
                self.cell_start.push(k as u32);
            }
            self.pts.push(points[i as usize]);
            self.orig.push(i);
        }
        let m = self.pts.len(); // valid points, sorted by cell
        let cells = self.cell_key.len();
        self.cell_start.push(m as u32);
        // Tight box of each cell's points: a cell whose box is farther than r from a point (or
        // from another cell's box) holds no neighbour of it, which saves most corner-cell scans.
        self.cell_lo.clear();
        self.cell_hi.clear();
        for c in 0..cells {
            let (s, e) = (self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
            let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
            for p in &self.pts[s..e] {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            self.cell_lo.push(lo);
            self.cell_hi.push(hi);
        }

        // Sweep 1: kept (core) flags.
        self.kept.clear();
        self.kept.resize(m, false);
        self.cursor.clear();
        self.cursor.resize(25, 0);
        for c in 0..cells {
            let (s, e) = (self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
            if e - s > min_neighbours {
                // Every point of the cell has the other e − s − 1 ≥ N_r as neighbours.
                self.kept[s..e].fill(true);
                continue;
            }
            let key = self.cell_key[c];
            for i in s..e {
                let mut count = e - s - 1;
                if count >= min_neighbours {
                    self.kept[i] = true;
                    continue;
                }
                let p = self.pts[i];
                'cols: for (col, &offset) in COLS.iter().enumerate() {
                    let (lo, hi) = space.column_range(key, offset);
                    let mut q = advance(&self.cell_key, &mut self.cursor[col], lo);
                    while q < cells && self.cell_key[q] <= hi {
                        if q != c && box_dist2(&p, &p, &self.cell_lo[q], &self.cell_hi[q]) <= r2 {
                            let (qs, qe) =
                                (self.cell_start[q] as usize, self.cell_start[q + 1] as usize);
                            for j in qs..qe {
                                if dist2(&p, &self.pts[j]) <= r2 {
                                    count += 1;
                                    if count >= min_neighbours {
                                        break 'cols;
                                    }
                                }
                            }
                        }
                        q += 1;
                    }
                }
                self.kept[i] = count >= min_neighbours;
            }
        }

        // Cells with a kept point; a cell's kept points are one node.
        self.cell_core.clear();
        self.cell_core.extend((0..cells).map(|c| {
            let (s, e) = (self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
            self.kept[s..e].iter().filter(|k| **k).count() as u32
        }));

        // Sweep 2: join neighbouring cells that hold a kept pair within r.
        self.parent.clear();
        self.parent.extend(0..cells as u32);
        self.cursor.clear();
        self.cursor.resize(25, 0);
        for c in 0..cells {
            if self.cell_core[c] == 0 {
                continue;
            }
            let key = self.cell_key[c];
            let (s, e) = (self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
            for (col, &offset) in COLS.iter().enumerate() {
                // Columns at smaller x, or equal x and smaller y, hold only cells before c.
                let (a, b) = offset;
                if a < 0 || (a == 0 && b < 0) {
                    continue;
                }
                let (lo, hi) = space.column_range(key, offset);
                let mut q = advance(&self.cell_key, &mut self.cursor[col], lo);
                while q < cells && self.cell_key[q] <= hi {
                    // Each unordered pair of cells once.
                    if q > c
                        && self.cell_core[q] > 0
                        && find(&mut self.parent, c as u32) != find(&mut self.parent, q as u32)
                        && box_dist2(
                            &self.cell_lo[c],
                            &self.cell_hi[c],
                            &self.cell_lo[q],
                            &self.cell_hi[q],
                        ) <= r2
                    {
                        let (qs, qe) =
                            (self.cell_start[q] as usize, self.cell_start[q + 1] as usize);
                        'pair: for i in s..e {
                            if !self.kept[i] {
                                continue;
                            }
                            let p = self.pts[i];
                            for j in qs..qe {
                                if self.kept[j] && dist2(&p, &self.pts[j]) <= r2 {
                                    union(&mut self.parent, c as u32, q as u32);
                                    break 'pair;
                                }
                            }
                        }
                    }
                    q += 1;
                }
            }
        }

        // Labels in order of each cluster's smallest input index.
        self.pos_of.clear();
        self.pos_of.resize(n, u32::MAX);
        for (pos, &o) in self.orig.iter().enumerate() {
            self.pos_of[o as usize] = pos as u32;
        }
        // cell of each sorted position, stored in `keyed` (reused) as (cell, _)
        self.keyed.clear();
        for c in 0..cells {
            let (s, e) = (self.cell_start[c], self.cell_start[c + 1]);
            for _ in s..e {
                self.keyed.push((c as u64, 0));
            }
        }
        self.root_label.clear();
        self.root_label.resize(cells, -1);
        let out = &mut self.out;
        out.labels.clear();
        out.labels.resize(n, -1);
        let mut num_clusters = 0i32;
        for orig in 0..n {
            let pos = self.pos_of[orig];
            if pos == u32::MAX || !self.kept[pos as usize] {
                continue;
            }
            let cell = self.keyed[pos as usize].0 as u32;
            let root = find(&mut self.parent, cell) as usize;
            if self.root_label[root] < 0 {
                self.root_label[root] = num_clusters;
                num_clusters += 1;
            }
            out.labels[orig] = self.root_label[root];
        }

        if border == BorderRule::Dbscan {
            self.cursor.clear();
            self.cursor.resize(25, 0);
            for c in 0..cells {
                let (s, e) = (self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
                if self.cell_core[c] as usize == e - s {
                    continue; // no noise point here
                }
                let key = self.cell_key[c];
                let mut ranges = [(0usize, 0usize); 25];
                for (col, rg) in ranges.iter_mut().enumerate() {
                    let (lo, hi) = space.column_range(key, COLS[col]);
                    let q0 = advance(&self.cell_key, &mut self.cursor[col], lo);
                    let mut q1 = q0;
                    while q1 < cells && self.cell_key[q1] <= hi {
                        q1 += 1;
                    }
                    *rg = (q0, q1);
                }
                for i in s..e {
                    if self.kept[i] {
                        continue;
                    }
                    let p = self.pts[i];
                    let mut best: Option<(f64, u32)> = None;
                    for &(q0, q1) in &ranges {
                        let (js, je) = (self.cell_start[q0] as usize, self.cell_start[q1] as usize);
                        for j in js..je {
                            if !self.kept[j] {
                                continue;
                            }
                            let d = dist2(&p, &self.pts[j]);
                            if d <= r2 {
                                let cand = (d, self.orig[j]);
                                if best.is_none_or(|b| cand < b) {
                                    best = Some(cand);
                                }
                            }
                        }
                    }
                    if let Some((_, j)) = best {
                        out.labels[self.orig[i] as usize] = out.labels[j as usize];
                    }
                }
            }
        }

        // CSR members by counting sort on the label.
        let k = num_clusters as usize;
        out.num_clusters = k;
        out.offsets.clear();
        out.offsets.resize(k + 1, 0);
        for &l in &out.labels {
            if l >= 0 {
                out.offsets[l as usize + 1] += 1;
            }
        }
        for c in 0..k {
            out.offsets[c + 1] += out.offsets[c];
        }
        let total = out.offsets[k] as usize;
        out.members.clear();
        out.members.resize(total, 0);
        self.parent.clear();
        self.parent.extend_from_slice(&out.offsets[..k]);
        for (orig, &l) in out.labels.iter().enumerate() {
            if l >= 0 {
                let slot = &mut self.parent[l as usize];
                out.members[*slot as usize] = orig as u32;
                *slot += 1;
            }
        }
        &self.out
    }
}

/// How cell indices become sortable keys: `((ix − bx)·ny + (iy − by))·nz + (iz − bz)`. The
/// box is padded by two cells on every side, so the column `(ix+a, iy+b)`, cells `iz−2 … iz+2`,
/// is the contiguous key range `key + (a·ny + b)·nz ± 2` and never wraps into another column.
#[derive(Debug, Clone, Copy)]
struct KeySpace {
    base: [i64; 3],
    ny: i64,
    nz: i64,
}

impl KeySpace {
    /// Fallback for clouds whose box does not fit 32-bit keys: 21 bits per axis.
    fn wide() -> Self {
        Self {
            base: [-AXIS_OFFSET; 3],
            ny: 1 << AXIS_BITS,
            nz: 1 << AXIS_BITS,
        }
    }

    #[inline(always)]
    fn key(&self, c: [i64; 3]) -> u64 {
        (((c[0] - self.base[0]) * self.ny + (c[1] - self.base[1])) * self.nz
            + (c[2] - self.base[2])) as u64
    }

    #[inline(always)]
    fn column_range(&self, key: u64, (a, b): (i64, i64)) -> (u64, u64) {
        let mid = key as i64 + (a * self.ny + b) * self.nz;
        ((mid - 2) as u64, (mid + 2) as u64)
    }
}

/// The 25 columns `(a, b)` around a cell, nearest first (early exits come sooner).
const COLS: [(i64, i64); 25] = [
    (0, 0),
    (-1, 0),
    (1, 0),
    (0, -1),
    (0, 1),
    (-1, -1),
    (-1, 1),
    (1, -1),
    (1, 1),
    (-2, 0),
    (2, 0),
    (0, -2),
    (0, 2),
    (-2, -1),
    (-2, 1),
    (2, -1),
    (2, 1),
    (-1, -2),
    (-1, 2),
    (1, -2),
    (1, 2),
    (-2, -2),
    (-2, 2),
    (2, -2),
    (2, 2),
];

/// Sorts `(key, index)` pairs with keys below 2³² by two 16-bit counting-sort passes (stable).
fn radix_sort_u32_keys(v: &mut Vec<(u64, u32)>, tmp: &mut Vec<(u64, u32)>, hist: &mut Vec<u32>) {
    tmp.clear();
    tmp.resize(v.len(), (0, 0));
    for shift in [0u32, 16] {
        hist.clear();
        hist.resize(1 << 16, 0);
        for e in v.iter() {
            hist[((e.0 >> shift) & 0xFFFF) as usize] += 1;
        }
        let mut sum = 0u32;
        for h in hist.iter_mut() {
            let c = *h;
            *h = sum;
            sum += c;
        }
        for e in v.iter() {
            let d = ((e.0 >> shift) & 0xFFFF) as usize;
            tmp[hist[d] as usize] = *e;
            hist[d] += 1;
        }
        std::mem::swap(v, tmp);
    }
}

/// Squared distance between boxes `[alo, ahi]` and `[blo, bhi]` in the arithmetic of
/// [`dist2`]; never above the `dist2` of any pair of points inside them (per-axis differences of
/// f32 values are exact in f64, and squaring and summing round monotonically).
#[inline(always)]
fn box_dist2(alo: &[f32; 3], ahi: &[f32; 3], blo: &[f32; 3], bhi: &[f32; 3]) -> f64 {
    let mut d2 = 0.0;
    for k in 0..3 {
        let gap = (blo[k] as f64 - ahi[k] as f64)
            .max(alo[k] as f64 - bhi[k] as f64)
            .max(0.0);
        d2 += gap * gap;
    }
    d2
}

/// Moves `cursor` forward to the first cell with key ≥ `lo` and returns it. Targets only grow
/// during a sweep, so each cursor crosses the cell list once.
#[inline(always)]
fn advance(keys: &[u64], cursor: &mut u32, lo: u64) -> usize {
    let mut q = *cursor as usize;
    while q < keys.len() && keys[q] < lo {
        q += 1;
    }
    *cursor = q as u32;
    q
}

#[inline]
fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = p;
    }
    x
}

#[inline]
fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        if ra < rb {
            parent[rb as usize] = ra;
        } else {
            parent[ra as usize] = rb;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_made_chain_and_noise() {
        // Five points 0.3 apart on a line (exactly representable: 0.25 spacing, r = 0.25):
        // ends have 1 neighbour, inner points 2. With N_r = 2 the inner three are kept.
        let pts: Vec<[f32; 3]> = (0..5).map(|i| [i as f32 * 0.25, 0.0, 0.0]).collect();
        let mut rb = Rbnn::new();
        let c = rb.cluster(&pts, 0.25, 2, BorderRule::None).clone();
        assert_eq!(c.labels, vec![-1, 0, 0, 0, -1]);
        assert_eq!(c.cluster(0), &[1, 2, 3]);
        let c = rb.cluster(&pts, 0.25, 2, BorderRule::Dbscan).clone();
        assert_eq!(c.labels, vec![0, 0, 0, 0, 0]);
        // Just below the spacing: nobody has a neighbour.
        let c = rb.cluster(&pts, 0.2499, 1, BorderRule::None);
        assert_eq!(c.num_clusters, 0);
    }
}
