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
    cell_idx: Vec<[i32; 3]>,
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
    col_key: Vec<u64>,
    col_first: Vec<u32>,
    col_lo: Vec<[f64; 2]>,
    col_hi: Vec<[f64; 2]>,
    cursor: Vec<u32>,
    out: Clustering,
}

/// Bits per axis in a cell key; cell indices are offset by `2^20` so they stay positive.
const AXIS_BITS: u32 = 21;
const AXIS_OFFSET: i64 = 1 << 20;
const INVALID_CELL: i32 = i32::MIN;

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
    /// by five cursors (one per `a`) that only move forward, and dropped when their tight x/y
    /// box is farther than `r`; within each, the cells `iz−2 … iz+2` of each cell of the column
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

        // Cell indices, and the box they span (padded by 2 so a column never wraps). Validity is
        // one range test per axis and the floor a truncation corrected by one comparison, with
        // no second bounds test on the result (the compiler keeps the predictable validity
        // branch; the loop does not vectorise).
        self.cell_idx.clear();
        self.cell_idx.reserve(n);
        let (mut lo, mut hi) = ([i32::MAX; 3], [i32::MIN; 3]);
        for p in points {
            let v = [
                p[0] as f64 * inv_side,
                p[1] as f64 * inv_side,
                p[2] as f64 * inv_side,
            ];
            let ok = cell_ok(v[0], limit) & cell_ok(v[1], limit) & cell_ok(v[2], limit);
            let c = v.map(floor_in_range);
            for k in 0..3 {
                lo[k] = lo[k].min(if ok { c[k] } else { i32::MAX });
                hi[k] = hi[k].max(if ok { c[k] } else { i32::MIN });
            }
            // non-finite or beyond ±10⁵ m: never a neighbour
            self.cell_idx.push(if ok { c } else { [INVALID_CELL; 3] });
        }
        let space = if lo[0] == i32::MAX {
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
        // Sort the valid points by cell key. Invalid points take no part. Compact keys (below
        // 2³²) go with their index into one u64 for a two-pass counting sort.
        let compact = space.ny < (1 << AXIS_BITS);
        self.keyed.clear();
        self.packed.clear();
        let mut max_key = 0u64;
        for (i, c) in self.cell_idx.iter().enumerate() {
            if c[0] != INVALID_CELL {
                let key = space.key([c[0] as i64, c[1] as i64, c[2] as i64]);
                if compact {
                    max_key = max_key.max(key);
                    self.packed.push(key << 32 | i as u64);
                } else {
                    self.keyed.push((key, i as u32));
                }
            }
        }
        if compact {
            radix_sort_packed(
                &mut self.packed,
                &mut self.packed_tmp,
                &mut self.hist,
                max_key,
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
                    cell.lo[k] = cell.lo[k].min(v);
                    cell.hi[k] = cell.hi[k].max(v);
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
        // Columns (runs of cells with equal (ix, iy)); the columns around a column come from
        // five cursors, one per x offset, that only move forward.
        let (ny, nz) = (space.ny, space.nz);
        self.col_key.clear();
        self.col_first.clear();
        self.col_lo.clear();
        self.col_hi.clear();
        for (c, &key) in self.cell_key.iter().enumerate() {
            let ck = key / nz as u64;
            let (lo, hi) = (self.cells[c].lo, self.cells[c].hi);
            if self.col_key.last() != Some(&ck) {
                self.col_key.push(ck);
                self.col_first.push(c as u32);
                self.col_lo.push([lo[0], lo[1]]);
                self.col_hi.push([hi[0], hi[1]]);
            } else if let (Some(l), Some(h)) = (self.col_lo.last_mut(), self.col_hi.last_mut()) {
                for k in 0..2 {
                    l[k] = l[k].min(lo[k]);
                    h[k] = h[k].max(hi[k]);
                }
            }
        }
        let ncols = self.col_key.len();
        self.col_first.push(cells as u32);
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
            let ck = self.col_key[k] as i64;
            let mut mask = 0u32;
            for (ai, cur) in cursor.iter_mut().enumerate() {
                let a = ai as i64 - 2;
                let lo = (ck + a * ny - 2) as u64;
                let mut p = advance(&self.col_key, cur, lo);
                while p < ncols && self.col_key[p] <= lo + 4 {
                    let b = self.col_key[p] as i64 - (ck + a * ny);
                    let (l, h) = (self.col_lo[p], self.col_hi[p]);
                    let (kl, kh) = (self.col_lo[k], self.col_hi[k]);
                    let mut gap2 = 0.0;
                    for d in 0..2 {
                        let gap = (l[d] - kh[d]).max(kl[d] - h[d]).max(0.0);
                        gap2 += gap * gap;
                    }
                    if gap2 > r2 {
                        p += 1;
                        continue;
                    }
                    let rank = COL_RANK[ai][(b + 2) as usize];
                    // Column keys are ix·ny + iy with |b| ≤ 2 < ny: a later column has a > 0,
                    // or a = 0 and b > 0.
                    slot[rank as usize] = (p as u32, (a * ny + b) * nz, a > 0 || (a == 0 && b > 0));
                    mask |= 1 << rank;
                    p += 1;
                }
            }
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
                *pt = self.col_first[e.0 as usize];
                early[ne] = i as u8;
                ne += !e.2 as usize;
                late[nla] = i as u8;
                nla += e.2 as usize;
            }
            for c in self.col_first[k] as usize..self.col_first[k + 1] as usize {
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

/// Sorts `key << 32 | index` words with keys `≤ max_key < 2³²` by two counting-sort passes
/// (stable) of just enough bits each: small digit tables stay in the L1 cache.
fn radix_sort_packed(v: &mut Vec<u64>, tmp: &mut Vec<u64>, hist: &mut Vec<u32>, max_key: u64) {
    let bits = 64 - max_key.leading_zeros();
    let digit = bits.div_ceil(2).max(1);
    let mask = (1u64 << digit) - 1;
    tmp.clear();
    tmp.resize(v.len(), 0);
    for shift in [32, 32 + digit] {
        hist.clear();
        hist.resize(1 << digit, 0);
        for &e in v.iter() {
            hist[((e >> shift) & mask) as usize] += 1;
        }
        let mut sum = 0u32;
        for h in hist.iter_mut() {
            let c = *h;
            *h = sum;
            sum += c;
        }
        for &e in v.iter() {
            let d = ((e >> shift) & mask) as usize;
            tmp[hist[d] as usize] = e;
            hist[d] += 1;
        }
        std::mem::swap(v, tmp);
    }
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
        let far = (p[k] - lo[k]).max(hi[k] - p[k]);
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
        let far = (bhi[k] - alo[k]).max(ahi[k] - blo[k]);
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
        let gap = (blo[k] - ahi[k]).max(alo[k] - bhi[k]).max(0.0);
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
        let mut v: Vec<u64> = (0..500u64)
            .map(|i| ((i * 7919 % 1000) << 32) | (499 - i))
            .collect();
        let mut want = v.clone();
        want.sort_by_key(|e| e >> 32); // stable: equal keys keep their order
        let (mut tmp, mut hist) = (vec![], vec![]);
        radix_sort_packed(&mut v, &mut tmp, &mut hist, 999);
        assert_eq!(v, want);
        let mut one = vec![5u64 << 32, 3];
        radix_sort_packed(&mut one, &mut tmp, &mut hist, 5);
        assert_eq!(one, vec![3, 5u64 << 32]);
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
