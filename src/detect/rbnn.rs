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
//! neighbour count with early exit at `N_r` (whole cells counted at once when their box lies
//! within `r`), and union-find over cells. No allocation per point;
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
    packed: Vec<u64>,
    packed_tmp: Vec<u64>,
    hist: Vec<u32>,
    pts: Vec<[f32; 3]>,
    orig: Vec<u32>,
    cell_key: Vec<u64>,
    /// The cells in key order, then five sentinels (see [`Cell`]).
    cells: Vec<Cell>,
    kept: Vec<bool>,
    parent: Vec<u32>,
    root_label: Vec<i32>,
    root_min: Vec<u32>,
    roots: Vec<(u32, u32)>,
    cols: Columns,
    /// Forward positions: per neighbour column in the border pass, per cluster in the CSR pass.
    cursor: Vec<u32>,
    out: Clustering,
}

/// Bits per axis in a cell key; cell indices are offset by `2^20` so they stay positive.
const AXIS_BITS: u32 = 21;
const AXIS_OFFSET: i64 = 1 << 20;
/// Largest column key span searched through the occupancy bitmap (2²⁴ bits, 2 MiB).
const MAX_COLUMN_BITS: u64 = 1 << 24;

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
    /// cell key `(ix, iy, iz)` (counting sort); cells with equal `(ix, iy)` form a column. The
    /// occupied columns among the 25 `(ix+a, iy+b)` around a column are found once per column
    /// from an occupancy bitmap of the columns with popcounts (five forward-only cursors for
    /// clouds wider than the bitmap takes), and dropped when their tight x/y box is farther
    /// than `r`; within each, the cells `iz−2 … iz+2` of each cell of the column
    /// follow a forward-only pointer. A cell's neighbour cells (tight boxes within `r`) are
    /// listed once and serve both its points' neighbour counts and its joins with earlier
    /// cells, in one sweep; a sparse cell lists the columns after its own only if a point's
    /// count still needs them. Kept points of one cell form one union-find node. Box tests are
    /// conservative in the arithmetic of [`dist2`], so no pair is decided differently from it.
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

        // The box of the valid points' cells (padded by 2 so a column never wraps), from the
        // bounds of their scaled coordinates: the floor is monotone, so the floor of the least
        // value is the least cell index. The key pass below scales each point again: cheaper
        // than storing the cell indices for it (one-off timing, docs/detection.md, fifth round).
        let (mut vlo, mut vhi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in points {
            let (v, ok) = scaled(p, inv_side, limit);
            for k in 0..3 {
                vlo[k] = min_nn(vlo[k], if ok { v[k] } else { f64::INFINITY });
                vhi[k] = max_nn(vhi[k], if ok { v[k] } else { f64::NEG_INFINITY });
            }
        }
        let (lo, hi) = (vlo.map(floor_in_range), vhi.map(floor_in_range));
        let space = if vlo[0] == f64::INFINITY {
            KeySpace::wide()
        } else {
            let dims = [0, 1, 2].map(|k| (hi[k] as i64 - lo[k] as i64 + 5) as u128);
            if dims[0] * dims[1] * dims[2] < (1u128 << 32) {
                KeySpace {
                    base: [lo[0] as i64 - 2, lo[1] as i64 - 2, lo[2] as i64 - 2],
                    ny: dims[1] as i64,
                    nz: dims[2] as i64,
                }
            } else {
                KeySpace::wide()
            }
        };
        // Sort the valid points by cell key; invalid points (non-finite or beyond ±10⁵ m) take
        // no part. Compact keys (below 2³²) go with their index into one u64 for a two-pass
        // counting sort, whose two digit histograms are counted here.
        let compact = space.ny < (1 << AXIS_BITS);
        self.keyed.clear();
        self.packed.clear();
        let digit = if compact {
            let max_key = space.key([hi[0] as i64, hi[1] as i64, hi[2] as i64]);
            (64 - max_key.leading_zeros()).div_ceil(2).max(1)
        } else {
            1
        };
        let mask = (1u64 << digit) - 1;
        self.hist.clear();
        self.hist.resize(2 << digit, 0);
        let (h0, h1) = self.hist.split_at_mut(1 << digit);
        for (i, p) in points.iter().enumerate() {
            let (v, ok) = scaled(p, inv_side, limit);
            if !ok {
                continue;
            }
            let c = v.map(|x| floor_in_range(x) as i64);
            let key = space.key(c);
            if compact {
                h0[(key & mask) as usize] += 1;
                h1[(key >> digit & mask) as usize] += 1;
                self.packed.push(key << 32 | i as u64);
            } else {
                self.keyed.push((key, i as u32));
            }
        }
        if compact {
            radix_sort_packed(
                &mut self.packed,
                &mut self.packed_tmp,
                &mut self.hist,
                digit,
            );
        } else {
            self.keyed.sort_unstable();
            self.packed
                .extend(self.keyed.iter().map(|&(_, i)| i as u64));
        }
        // Points in cell order, the cells, and the tight box of each cell's points: a cell whose
        // box is farther than r from a point (or from another cell's box) holds no neighbour of
        // it, which saves most corner-cell scans.
        self.pts.clear();
        self.orig.clear();
        self.cell_key.clear();
        self.cells.clear();
        for (k, &e) in self.packed.iter().enumerate() {
            let (key, i) = if compact {
                (e >> 32, e as u32)
            } else {
                (self.keyed[k].0, e as u32)
            };
            let p = points[i as usize];
            let pw = wide(&p);
            if self.cell_key.last() != Some(&key) {
                self.cell_key.push(key);
                if let Some(prev) = self.cells.last_mut() {
                    prev.end = k as u32;
                }
                self.cells.push(Cell {
                    lo: pw,
                    hi: pw,
                    start: k as u32,
                    end: 0,
                    core: 0,
                });
            } else if let Some(cell) = self.cells.last_mut() {
                for (k, &v) in pw.iter().enumerate() {
                    cell.lo[k] = min_nn(cell.lo[k], v);
                    cell.hi[k] = max_nn(cell.hi[k], v);
                }
            }
            self.pts.push(p);
            self.orig.push(i);
        }
        let m = self.pts.len(); // valid points, sorted by cell
        let cells = self.cell_key.len();
        if let Some(last) = self.cells.last_mut() {
            last.end = m as u32;
        }
        // One sweep over the cells. For cell c: its neighbour cells (boxes within r) from the 25
        // columns, once; the kept flags of its points; then its kept pairs with earlier cells,
        // whose flags are final, join the union-find (each unordered pair of cells once).
        self.kept.clear();
        self.kept.resize(m, false);
        self.parent.clear();
        self.parent.extend(0..cells as u32);
        self.cols.build(&self.cell_key, &self.cells, space, compact);
        let ncols = self.cols.key.len();
        // Sentinel cells past the last one: a key above every window and an empty box, so a
        // window of five cells never needs a bounds test.
        for _ in 0..5 {
            self.cell_key.push(u64::MAX);
            self.cells.push(Cell {
                lo: [f64::INFINITY; 3],
                hi: [f64::NEG_INFINITY; 3],
                start: m as u32,
                end: m as u32,
                core: 0,
            });
        }
        let keys = &self.cell_key[..];
        let mut nb_lo = [0u32; 128];
        let mut nb_hi = [0u32; 128];
        let mut cursor = [0u32; 5];
        // Per column: its neighbour columns present in the cloud, by rank (nearest first) in
        // `slot` with a bit per rank in `mask`, then packed in rank order into `around` as
        // (column, key offset of the column, whether it comes after this column). Declared once:
        // only the entries just written are read.
        let mut slot = [(0u32, 0i64, false); 25];
        let mut around = [(0u32, 0i64, false); 25];
        let mut ptr = [0u32; 25];
        for k in 0..ncols {
            let mut mask = self.cols.around(k, &mut cursor, r2, &mut slot);
            let mut na = 0;
            while mask != 0 {
                around[na] = slot[mask.trailing_zeros() as usize];
                mask &= mask - 1;
                na += 1;
            }
            let around = &around[..na];
            // Per neighbour column, the first cell not yet below the current cell's z window;
            // and the positions in `around` of the columns that come before this one or are
            // this one (`early`: all a full cell looks at), and of those after it (`late`).
            let mut early = [0u8; 25];
            let mut late = [0u8; 25];
            let (mut ne, mut nla) = (0, 0);
            for (i, (pt, e)) in ptr.iter_mut().zip(around.iter()).enumerate() {
                *pt = self.cols.first[e.0 as usize];
                early[ne] = i as u8;
                ne += !e.2 as usize;
                late[nla] = i as u8;
                nla += e.2 as usize;
            }
            for c in self.cols.first[k] as usize..self.cols.first[k + 1] as usize {
                let (s, e) = (self.cells[c].start as usize, self.cells[c].end as usize);
                let full = e - s > min_neighbours;
                let key = self.cell_key[c] as i64;
                let (clo, chi) = (self.cells[c].lo, self.cells[c].hi);
                // Candidate cells: earlier ones (q < c) into `nb_lo`, later ones into `nb_hi`,
                // each in rank order. The window of a neighbour column is the first five cells
                // from the first key ≥ iz − 2; a full cell tests all five with one flag each
                // (no branch on the outcome), which the sentinel keys past the last cell allow.
                let (mut nl, mut nh) = (0usize, 0usize);
                let mut core = 0u32;
                if full {
                    // A full cell only needs earlier cells (for the joins), and tests boxes
                    // later, only against cells not yet joined to it. Every point of it has the
                    // other e − s − 1 ≥ N_r as neighbours.
                    for &i in &early[..ne] {
                        let i = i as usize;
                        let mid = key + around[i].1;
                        let (lo, hi) = ((mid - 2) as u64, (mid + 2) as u64);
                        let q = skip_below(keys, &mut ptr[i], lo);
                        for (t, &kq) in keys[q..q + 5].iter().enumerate() {
                            nb_lo[nl & 127] = (q + t) as u32;
                            nl += ((kq <= hi) & (q + t < c)) as usize;
                        }
                    }
                    self.kept[s..e].fill(true);
                    core = (e - s) as u32;
                } else {
                    // A sparse cell lists the earlier columns and its own (which the joins need)
                    // first, and the later columns only when a point's count needs them: most
                    // points reach N_r among the first.
                    let cells = &self.cells[..];
                    let mut list = |cols: &[u8],
                                    nb_lo: &mut [u32; 128],
                                    nl: &mut usize,
                                    nb_hi: &mut [u32; 128],
                                    nh: &mut usize| {
                        for &i in cols {
                            let i = i as usize;
                            let mid = key + around[i].1;
                            let (lo, hi) = ((mid - 2) as u64, (mid + 2) as u64);
                            let mut q = skip_below(keys, &mut ptr[i], lo);
                            while keys[q] <= hi {
                                let ok = box_dist2(&clo, &chi, &cells[q].lo, &cells[q].hi) <= r2;
                                nb_lo[*nl & 127] = q as u32;
                                *nl += (ok & (q < c)) as usize;
                                nb_hi[*nh & 127] = q as u32;
                                *nh += (ok & (q > c)) as usize;
                                q += 1;
                            }
                        }
                    };
                    list(&early[..ne], &mut nb_lo, &mut nl, &mut nb_hi, &mut nh);
                    let mut all_listed = nla == 0;
                    let pts = &self.pts[..];
                    let near = |p: &[f32; 3], cand: &[u32], count| {
                        count_near(p, cand, cells, pts, r2, count, min_neighbours)
                    };
                    for (i, p) in (s..e).zip(&pts[s..e]) {
                        let mut count = near(p, &nb_lo[..nl], e - s - 1);
                        count = near(p, &nb_hi[..nh], count);
                        if count < min_neighbours && !all_listed {
                            let from = nh;
                            list(&late[..nla], &mut nb_lo, &mut nl, &mut nb_hi, &mut nh);
                            all_listed = true;
                            count = near(p, &nb_hi[from..nh], count);
                        }
                        if count >= min_neighbours {
                            self.kept[i] = true;
                            core += 1;
                        }
                    }
                }
                self.cells[c].core = core;
                if core == 0 {
                    continue;
                }
                // The root of this cell's set, kept current through the joins below (a join
                // makes the smaller root the root of both).
                let mut rc = find(&mut self.parent, c as u32);
                for &q in &nb_lo[..nl] {
                    let q = q as usize;
                    let cq = &self.cells[q];
                    if cq.core == 0 {
                        continue;
                    }
                    let rq = find(&mut self.parent, q as u32);
                    // (a sparse cell's candidates passed this box test when they were listed)
                    if rq == rc || (full && box_dist2(&clo, &chi, &cq.lo, &cq.hi) > r2) {
                        continue;
                    }
                    let (qs, qe) = (cq.start as usize, cq.end as usize);
                    let all = core as usize == e - s && cq.core as usize == qe - qs;
                    if all && box_far_boxes2(&clo, &chi, &cq.lo, &cq.hi) <= r2 {
                        // Every point of both cells is kept and every cross pair is within r.
                        rc = link(&mut self.parent, rc, rq);
                        continue;
                    }
                    'pair: for i in s..e {
                        if !self.kept[i] {
                            continue;
                        }
                        let p = self.pts[i];
                        for j in qs..qe {
                            if self.kept[j] && dist2(&p, &self.pts[j]) <= r2 {
                                rc = link(&mut self.parent, rc, rq);
                                break 'pair;
                            }
                        }
                    }
                }
            }
        }
        // Labels in order of each cluster's smallest input index. One pass over the cells gives
        // each root the smallest input index of its kept points and labels every kept point with
        // its root; a pass in input order then turns roots into ranks and counts the members.
        // A cell's points keep their input order (the sort is stable on the key, and the wide
        // path sorts by key then index), so its first kept point has its smallest index.
        self.root_min.clear();
        self.root_min.resize(cells, u32::MAX);
        let out = &mut self.out;
        out.labels.clear();
        out.labels.resize(n, -1);
        for c in 0..cells {
            let core = self.cells[c].core as usize;
            if core == 0 {
                continue;
            }
            let (s, e) = (self.cells[c].start as usize, self.cells[c].end as usize);
            let root = find(&mut self.parent, c as u32);
            let kept = &self.kept[s..e];
            let first = if core == e - s {
                0
            } else {
                kept.iter().position(|&k| k).unwrap_or(0)
            };
            let lowest = &mut self.root_min[root as usize];
            *lowest = (*lowest).min(self.orig[s + first]);
            for (&k, &o) in kept.iter().zip(&self.orig[s..e]) {
                if k {
                    out.labels[o as usize] = root as i32;
                }
            }
        }
        self.roots.clear();
        for (c, &mn) in self.root_min.iter().enumerate() {
            if mn != u32::MAX {
                self.roots.push((mn, c as u32));
            }
        }
        self.roots.sort_unstable();
        self.root_label.clear();
        self.root_label.resize(cells, -1);
        for (label, &(_, root)) in self.roots.iter().enumerate() {
            self.root_label[root as usize] = label as i32;
        }
        let num_clusters = self.roots.len() as i32;
        let k = num_clusters as usize;
        out.num_clusters = k;
        out.offsets.clear();
        out.offsets.resize(k + 1, 0);
        for l in out.labels.iter_mut() {
            if *l >= 0 {
                *l = self.root_label[*l as usize];
                out.offsets[*l as usize + 1] += 1;
            }
        }
        if border == BorderRule::Dbscan {
            self.cursor.clear();
            self.cursor.resize(25, 0);
            for c in 0..cells {
                let (s, e) = (self.cells[c].start as usize, self.cells[c].end as usize);
                if self.cells[c].core as usize == e - s {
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
                        // (the first sentinel starts at the end of the points)
                        let (js, je) =
                            (self.cells[q0].start as usize, self.cells[q1].start as usize);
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
                        let label = out.labels[j as usize];
                        out.labels[self.orig[i] as usize] = label;
                        out.offsets[label as usize + 1] += 1;
                    }
                }
            }
        }
        // CSR members by counting sort on the label (the counts are in place).
        for c in 0..k {
            out.offsets[c + 1] += out.offsets[c];
        }
        let total = out.offsets[k] as usize;
        out.members.clear();
        out.members.resize(total, 0);
        self.cursor.clear();
        self.cursor.extend_from_slice(&out.offsets[..k]);
        for (orig, &l) in out.labels.iter().enumerate() {
            if l >= 0 {
                let slot = &mut self.cursor[l as usize];
                out.members[*slot as usize] = orig as u32;
                *slot += 1;
            }
        }
        &self.out
    }
}

/// One grid cell, in one cache line: the tight box of its points (widened to `f64` once, the
/// box tests' arithmetic), its points `start..end` in cell order, and how many of them are kept.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
struct Cell {
    lo: [f64; 3],
    hi: [f64; 3],
    start: u32,
    end: u32,
    core: u32,
}

const _: () = assert!(std::mem::size_of::<Cell>() == 64);

/// The columns of the grid (runs of cells with equal `(ix, iy)`) and how to find the ones
/// around a column.
#[derive(Debug, Default)]
struct Columns {
    /// Column key `(ix − bx)·ny + (iy − by)`, ascending.
    key: Vec<u64>,
    /// First cell of each column, then the number of cells.
    first: Vec<u32>,
    /// Tight x/y box of each column's points.
    lo: Vec<[f64; 2]>,
    hi: Vec<[f64; 2]>,
    /// Occupancy bitmap, bit = column key, and per word the number of columns in the words
    /// before it; empty when the cursors are used instead (see [`Columns::around`]).
    bits: Vec<u64>,
    rank: Vec<u32>,
    ny: i64,
    nz: i64,
}

impl Columns {
    /// The columns of `cells` (in key order, `cell_key` their keys).
    fn build(&mut self, cell_key: &[u64], cells: &[Cell], space: KeySpace, compact: bool) {
        (self.ny, self.nz) = (space.ny, space.nz);
        self.key.clear();
        self.first.clear();
        self.lo.clear();
        self.hi.clear();
        for (c, (&key, cell)) in cell_key.iter().zip(cells).enumerate() {
            let ck = key / space.nz as u64;
            let (lo, hi) = (cell.lo, cell.hi);
            if self.key.last() != Some(&ck) {
                self.key.push(ck);
                self.first.push(c as u32);
                self.lo.push([lo[0], lo[1]]);
                self.hi.push([hi[0], hi[1]]);
            } else if let (Some(l), Some(h)) = (self.lo.last_mut(), self.hi.last_mut()) {
                for k in 0..2 {
                    l[k] = min_nn(l[k], lo[k]);
                    h[k] = max_nn(h[k], hi[k]);
                }
            }
        }
        self.first.push(cell_key.len() as u32);
        // The bitmap only for a compact key space of at most `MAX_COLUMN_BITS` column keys
        // (±350 m square at r = 0.3 m); larger clouds use the cursors.
        self.bits.clear();
        self.rank.clear();
        let span = self.key.last().map_or(0, |&c| c + 2 * space.ny as u64 + 3);
        if compact && span <= MAX_COLUMN_BITS {
            self.bits.resize((span / 64) as usize + 2, 0);
            for &c in &self.key {
                self.bits[(c / 64) as usize] |= 1 << (c % 64);
            }
            let mut sum = 0u32;
            for &w in &self.bits {
                self.rank.push(sum);
                sum += w.count_ones();
            }
        }
    }

    /// The columns among the 25 `(ix + a, iy + b)` around column `k` whose x/y box is within
    /// `r` (`r2` = r²) of column `k`'s: each goes into `slot` at its rank in [`COLS`] (nearest
    /// first) as (column, key offset of the column, whether it comes after column `k`), and
    /// the returned mask has a bit per rank filled. With the bitmap, the five 5-bit windows of
    /// the rows `ix − 2 … ix + 2` and popcounts give the columns, with no data-dependent loop.
    /// Without it, five `cursors` (one per row, only moving forward over calls with increasing
    /// `k`) search the sorted keys.
    fn around(
        &self,
        k: usize,
        cursors: &mut [u32; 5],
        r2: f64,
        slot: &mut [(u32, i64, bool); 25],
    ) -> u32 {
        let (ny, nz, last) = (self.ny, self.nz, self.key.len() - 1);
        let ck = self.key[k] as i64;
        let (kl, kh) = (self.lo[k], self.hi[k]);
        let gap2 = |p: usize| {
            let (l, h) = (self.lo[p], self.hi[p]);
            let mut gap2 = 0.0;
            for d in 0..2 {
                let gap = max_nn(max_nn(l[d] - kh[d], kl[d] - h[d]), 0.0);
                gap2 += gap * gap;
            }
            gap2
        };
        // Column keys are ix·ny + iy with |b| ≤ 2 < ny: a later column has a > 0, or a = 0
        // and b > 0.
        let entry =
            |p: usize, a: i64, b: i64| (p as u32, (a * ny + b) * nz, a > 0 || (a == 0 && b > 0));
        let mut mask = 0u32;
        if !self.bits.is_empty() {
            for (ai, ranks) in COL_RANK.iter().enumerate() {
                let a = ai as i64 - 2;
                // Columns (ix + a, iy − 2 … iy + 2) are bits pos … pos + 4 (the key space's
                // padding keeps them inside the bitmap); `first` is the index of the first
                // column at or after pos.
                let pos = (ck + a * ny - 2) as u64;
                let (w, sh) = ((pos / 64) as usize, (pos % 64) as u32);
                let pair = self.bits[w] as u128 | (self.bits[w + 1] as u128) << 64;
                let win = (pair >> sh) as u32 & 31;
                let first = self.rank[w] + (self.bits[w] & ((1u64 << sh) - 1)).count_ones();
                for (bi, &rank) in ranks.iter().enumerate() {
                    // (an empty position reads some existing column and is masked out)
                    let p = (first + (win & ((1 << bi) - 1)).count_ones()) as usize;
                    let rank = rank as usize;
                    slot[rank] = entry(p, a, bi as i64 - 2);
                    let ok = ((win >> bi) & 1 != 0) & (gap2(p.min(last)) <= r2);
                    mask |= (ok as u32) << rank;
                }
            }
            return mask;
        }
        for (ai, cur) in cursors.iter_mut().enumerate() {
            let a = ai as i64 - 2;
            let lo = (ck + a * ny - 2) as u64;
            let mut p = advance(&self.key, cur, lo);
            while p <= last && self.key[p] <= lo + 4 {
                if gap2(p) <= r2 {
                    let b = self.key[p] as i64 - (ck + a * ny);
                    let rank = COL_RANK[ai][(b + 2) as usize] as usize;
                    slot[rank] = entry(p, a, b);
                    mask |= 1 << rank;
                }
                p += 1;
            }
        }
        mask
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

/// Rank of column offset `(a, b)` (indexed `[a + 2][b + 2]`) in [`COLS`]: nearest first.
const COL_RANK: [[u8; 5]; 5] = {
    let mut rank = [[0u8; 5]; 5];
    let mut i = 0;
    while i < 25 {
        let (a, b) = COLS[i];
        rank[(a + 2) as usize][(b + 2) as usize] = i as u8;
        i += 1;
    }
    rank
};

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

/// Sorts `key << 32 | index` words by two stable counting-sort passes over the key's digits of
/// `digit` bits (small tables stay in the L1 cache). `hist` holds the counts of the low digit,
/// then of the high digit (`2 · 2^digit` entries); the keys must fit in `2 · digit` bits.
fn radix_sort_packed(v: &mut Vec<u64>, tmp: &mut Vec<u64>, hist: &mut [u32], digit: u32) {
    let mask = (1u64 << digit) - 1;
    tmp.clear();
    tmp.resize(v.len(), 0);
    for (pass, h) in hist.chunks_exact_mut(1 << digit).enumerate() {
        let shift = 32 + digit * pass as u32;
        let mut sum = 0u32;
        for c in h.iter_mut() {
            let count = *c;
            *c = sum;
            sum += count;
        }
        for &e in v.iter() {
            let d = ((e >> shift) & mask) as usize;
            tmp[h[d] as usize] = e;
            h[d] += 1;
        }
        std::mem::swap(v, tmp);
    }
}

/// A point's coordinates divided by the cell side (`inv_side` its inverse), in `f64`, and
/// whether they give a valid cell index on every axis (see [`cell_ok`]).
#[inline(always)]
fn scaled(p: &[f32; 3], inv_side: f64, limit: f64) -> ([f64; 3], bool) {
    let v = [
        p[0] as f64 * inv_side,
        p[1] as f64 * inv_side,
        p[2] as f64 * inv_side,
    ];
    let ok = cell_ok(v[0], limit) & cell_ok(v[1], limit) & cell_ok(v[2], limit);
    (v, ok)
}

/// Whether `floor(v)` is a valid cell index, `|floor(v)| < limit` (`limit` an integer), i.e.
/// `1 − limit ≤ v < limit`; false for NaN and ±∞.
#[inline(always)]
fn cell_ok(v: f64, limit: f64) -> bool {
    (v >= 1.0 - limit) & (v < limit)
}

/// `floor(v)` for `v` within the `i32` range, without a branch or a libm call (the value where
/// [`cell_ok`] fails is discarded).
#[inline(always)]
fn floor_in_range(v: f64) -> i32 {
    let t = v as i32; // rounds toward zero; saturates (NaN: 0) outside the range
    t - ((t as f64) > v) as i32
}

/// `count` plus the neighbours of `p` in the candidate cells `cand`, stopping as soon as the
/// sum reaches `need`. Whole cells within `r` of `p` count at once; cells whose box is farther
/// are skipped.
#[inline(always)]
fn count_near(
    p: &[f32; 3],
    cand: &[u32],
    cells: &[Cell],
    pts: &[[f32; 3]],
    r2: f64,
    mut count: usize,
    need: usize,
) -> usize {
    if count >= need {
        return count;
    }
    let pw = wide(p);
    for &q in cand {
        let cq = &cells[q as usize];
        if box_dist2(&pw, &pw, &cq.lo, &cq.hi) > r2 {
            continue;
        }
        let (qs, qe) = (cq.start as usize, cq.end as usize);
        if box_far2(&pw, &cq.lo, &cq.hi) <= r2 {
            count += qe - qs;
        } else {
            for j in &pts[qs..qe] {
                count += (dist2(p, j) <= r2) as usize;
            }
        }
        if count >= need {
            return count;
        }
    }
    count
}

/// `a.max(b)` for values that are never NaN (coordinates of valid points, their boxes, the
/// sentinels' infinities, and differences of these), as one `maxsd`: `f64::max` spends three
/// more instructions per call on NaN, and the box tests make millions of calls per scan. Which
/// zero it returns for `±0` may differ from `f64::max`, which changes no sum of squares and no
/// comparison.
#[inline(always)]
fn max_nn(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// `a.min(b)` for values that are never NaN (see [`max_nn`]).
#[inline(always)]
fn min_nn(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// A point widened to `f64`, exactly (the arithmetic of [`dist2`] and the box tests).
#[inline(always)]
fn wide(p: &[f32; 3]) -> [f64; 3] {
    [p[0] as f64, p[1] as f64, p[2] as f64]
}

/// Largest squared distance from `p` to a point of the box `[lo, hi]`, in the arithmetic of
/// [`dist2`]: never below the `dist2` of `p` and any point inside (rounding is monotone).
#[inline(always)]
fn box_far2(p: &[f64; 3], lo: &[f64; 3], hi: &[f64; 3]) -> f64 {
    let mut d2 = 0.0;
    for k in 0..3 {
        let far = max_nn(p[k] - lo[k], hi[k] - p[k]);
        d2 += far * far;
    }
    d2
}

/// Largest squared distance between a point of box `a` and a point of box `b`, in the
/// arithmetic of [`dist2`] (an upper bound of every cross pair's `dist2`).
#[inline(always)]
fn box_far_boxes2(alo: &[f64; 3], ahi: &[f64; 3], blo: &[f64; 3], bhi: &[f64; 3]) -> f64 {
    let mut d2 = 0.0;
    for k in 0..3 {
        let far = max_nn(bhi[k] - alo[k], ahi[k] - blo[k]);
        d2 += far * far;
    }
    d2
}

/// Squared distance between boxes `[alo, ahi]` and `[blo, bhi]` in the arithmetic of
/// [`dist2`]; never above the `dist2` of any pair of points inside them (subtracting, squaring
/// and summing each round monotonically, so a smaller per-axis gap never gives a larger sum).
#[inline(always)]
fn box_dist2(alo: &[f64; 3], ahi: &[f64; 3], blo: &[f64; 3], bhi: &[f64; 3]) -> f64 {
    let mut d2 = 0.0;
    for k in 0..3 {
        let gap = max_nn(max_nn(blo[k] - ahi[k], alo[k] - bhi[k]), 0.0);
        d2 += gap * gap;
    }
    d2
}

/// Moves `cursor` forward to the first cell with key ≥ `lo` and returns it; the keys end with
/// a sentinel above every `lo`, so no bounds test is needed.
#[inline(always)]
fn skip_below(keys: &[u64], cursor: &mut u32, lo: u64) -> usize {
    let mut q = *cursor as usize;
    while keys[q] < lo {
        q += 1;
    }
    *cursor = q as u32;
    q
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

/// Joins the sets of the distinct roots `ra` and `rb`; the smaller becomes the root of both
/// and is returned.
#[inline]
fn link(parent: &mut [u32], ra: u32, rb: u32) -> u32 {
    let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
    parent[hi as usize] = lo;
    lo
}

#[cfg(test)]
mod tests {
    use super::*;

    const INVALID_CELL: i32 = i32::MIN;

    /// The per-axis rule of the cell pass.
    fn cell_index(v: f64, limit: f64) -> i32 {
        if cell_ok(v, limit) {
            floor_in_range(v)
        } else {
            INVALID_CELL
        }
    }

    #[test]
    fn cell_index_is_floor() {
        let limit = (AXIS_OFFSET - 3) as f64;
        let mut vals = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.999_999_999,
            -2.000_000_001,
        ];
        vals.extend([
            1e-300,
            -1e-300,
            123_456.7,
            -123_456.7,
            limit - 0.5,
            -limit + 0.5,
            limit - 1e-9,
            1.0 - limit,
            1.0 - limit - 1e-9,
            2.0 - limit - 1e-9,
        ]);
        for k in -2000..2000 {
            vals.push(k as f64 * 0.173_205_08);
            vals.push(k as f64);
        }
        for v in vals {
            let want = v.floor();
            let got = cell_index(v, limit);
            if want.abs() < limit {
                assert_eq!(got as f64, want, "{v}");
            } else {
                assert_eq!(got, INVALID_CELL, "{v}");
            }
        }
        for v in [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            limit,
            -limit,
            1e30,
            -1e30,
        ] {
            assert_eq!(cell_index(v, limit), INVALID_CELL, "{v}");
        }
    }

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

    #[test]
    fn radix_sort_orders_packed_keys() {
        let v: Vec<u64> = (0..500u64)
            .map(|i| ((i * 7919 % 1000) << 32) | (499 - i))
            .collect();
        let mut want = v.clone();
        want.sort_by_key(|e| e >> 32); // stable: equal keys keep their order
        let mut tmp = vec![];
        // Keys below 1000 need 10 bits: two 5-bit digits, or wider ones.
        for digit in [5, 6, 11] {
            let mut v = v.clone();
            let mut hist = digit_counts(&v, digit);
            radix_sort_packed(&mut v, &mut tmp, &mut hist, digit);
            assert_eq!(v, want, "{digit}-bit digits");
        }
        let mut one = vec![5u64 << 32, 3];
        let mut hist = digit_counts(&one, 2);
        radix_sort_packed(&mut one, &mut tmp, &mut hist, 2);
        assert_eq!(one, vec![3, 5u64 << 32]);
    }

    /// The two digit histograms `radix_sort_packed` expects, counted plainly.
    fn digit_counts(v: &[u64], digit: u32) -> Vec<u32> {
        let mut hist = vec![0u32; 2 << digit];
        for &e in v {
            let key = e >> 32;
            hist[(key % (1 << digit)) as usize] += 1;
            hist[(1 << digit) + (key >> digit) as usize] += 1;
        }
        hist
    }

    #[test]
    fn columns_come_from_the_bitmap_unless_the_cloud_is_too_wide() {
        // A scan-sized cloud uses the bitmap; blobs a kilometre apart in x and y (more than
        // 2²⁴ column keys, still compact keys) use the cursors. tests/detect_rbnn.rs checks
        // both against brute force.
        let mut rb = Rbnn::new();
        let near: Vec<[f32; 3]> = (0..200).map(|i| [i as f32 * 0.1, 40.0, -1.0]).collect();
        rb.cluster(&near, 0.3, 4, BorderRule::None);
        assert!(!rb.cols.bits.is_empty());
        let wide: Vec<[f32; 3]> = (0..200)
            .map(|i| {
                let off = (i % 2) as f32 * 1000.0;
                [off + (i / 2) as f32 * 0.1, off, 0.0]
            })
            .collect();
        rb.cluster(&wide, 0.3, 4, BorderRule::None);
        assert!(rb.cols.bits.is_empty());
        assert!(rb.cols.ny < 1 << AXIS_BITS, "compact keys");
    }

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
