//! Neighbour counts: which points of a cell are kept (at least `N_r` neighbours), from the
//! candidate cells around it.
//!
//! A point's neighbours lie in the cells `iz − 2 … iz + 2` of the neighbour columns of its
//! column ([`Around`]); of those, the cells whose tight box is within `r` of the cell's box are
//! its candidates. Counting stops at `N_r`; a candidate cell whose whole box is within `r` of
//! the point counts at once, one whose box is farther is skipped.

use super::columns::Around;
use super::distance::{box_dist2, box_far2, dist2, wide};
use super::grid::Cell;

/// What the sweep reads of the grid: the cells in key order and their keys (both followed by
/// the sentinels), and the points in cell order.
#[derive(Clone, Copy)]
pub(super) struct Grid<'a> {
    pub(super) keys: &'a [u64],
    pub(super) cells: &'a [Cell],
    pub(super) pts: &'a [[f32; 3]],
    /// r², in `f64`.
    pub(super) r2: f64,
}

/// Size of a candidate list: at most 25 columns × 5 cells, rounded up to a power of two so
/// that a masked index needs no bounds test.
const CAP: usize = 128;

/// The candidate cells of one cell, in rank order (nearest column first): those before it in
/// key order, which its joins need, apart from those after it, which only its counts need.
pub(super) struct Candidates {
    earlier: [u32; CAP],
    num_earlier: usize,
    later: [u32; CAP],
    num_later: usize,
}

impl Candidates {
    /// Empty lists, declared once per sweep: only the entries just written are read.
    pub(super) fn new() -> Self {
        Self {
            earlier: [0; CAP],
            num_earlier: 0,
            later: [0; CAP],
            num_later: 0,
        }
    }

    /// The candidates before the cell.
    #[inline(always)]
    pub(super) fn earlier(&self) -> &[u32] {
        &self.earlier[..self.num_earlier]
    }

    /// For a full cell (more than `N_r` points, so all of them kept): every cell before cell
    /// `c` (key `key`) in the windows of the columns `early` (positions in `around.near`),
    /// without box tests; the joins test boxes later, only against cells not yet joined to it.
    /// The window of a neighbour column is the first five cells from the first key ≥ iz − 2;
    /// all five are tested with one flag each (no branch on the outcome), which the sentinel
    /// keys past the last cell allow.
    #[inline(always)]
    pub(super) fn list_windows(
        &mut self,
        early: &[u8],
        around: &Around,
        ptr: &mut [u32; 25],
        keys: &[u64],
        key: i64,
        c: usize,
    ) {
        let mut nl = 0usize;
        for &i in early {
            let i = i as usize;
            let mid = key + around.near[i].1;
            let (lo, hi) = ((mid - 2) as u64, (mid + 2) as u64);
            let q = skip_below(keys, &mut ptr[i], lo);
            for (t, &kq) in keys[q..q + 5].iter().enumerate() {
                self.earlier[nl & (CAP - 1)] = (q + t) as u32;
                nl += ((kq <= hi) & (q + t < c)) as usize;
            }
        }
        self.num_earlier = nl;
        self.num_later = 0;
    }

    /// Adds the cells of the windows of the columns `cols` (positions in `around.near`) around
    /// cell `c` (key `key`, box `[lo, hi]`) whose box is within `r` of the cell's, before or
    /// after it.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn list_near(
        &mut self,
        cols: &[u8],
        around: &Around,
        ptr: &mut [u32; 25],
        g: Grid,
        key: i64,
        c: usize,
        (lo, hi): (&[f64; 3], &[f64; 3]),
    ) {
        let (mut nl, mut nh) = (self.num_earlier, self.num_later);
        for &i in cols {
            let i = i as usize;
            let mid = key + around.near[i].1;
            let (wlo, whi) = ((mid - 2) as u64, (mid + 2) as u64);
            let mut q = skip_below(g.keys, &mut ptr[i], wlo);
            while g.keys[q] <= whi {
                let ok = box_dist2(lo, hi, &g.cells[q].lo, &g.cells[q].hi) <= g.r2;
                self.earlier[nl & (CAP - 1)] = q as u32;
                nl += (ok & (q < c)) as usize;
                self.later[nh & (CAP - 1)] = q as u32;
                nh += (ok & (q > c)) as usize;
                q += 1;
            }
        }
        (self.num_earlier, self.num_later) = (nl, nh);
    }
}

/// For a sparse cell `c` (at most `N_r` points): sets `kept` for those of its points with at
/// least `min_neighbours` neighbours and returns how many they are; leaves its candidates in
/// `cand`. The earlier columns and its own (which the joins need) are listed first, and the
/// later columns only when a point's count needs them: most points reach `N_r` among the first.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn keep_sparse(
    g: Grid,
    c: usize,
    min_neighbours: usize,
    around: &Around,
    ptr: &mut [u32; 25],
    cand: &mut Candidates,
    kept: &mut [bool],
) -> u32 {
    let (s, e) = (g.cells[c].start as usize, g.cells[c].end as usize);
    let key = g.keys[c] as i64;
    let (clo, chi) = (g.cells[c].lo, g.cells[c].hi);
    cand.num_earlier = 0;
    cand.num_later = 0;
    cand.list_near(around.early(), around, ptr, g, key, c, (&clo, &chi));
    let mut all_listed = around.late().is_empty();
    let near = |p: &[f32; 3], cand: &[u32], count| count_near(p, cand, g, count, min_neighbours);
    let mut core = 0u32;
    for (i, p) in (s..e).zip(&g.pts[s..e]) {
        // The other points of the cell are all neighbours.
        let mut count = near(p, cand.earlier(), e - s - 1);
        count = near(p, &cand.later[..cand.num_later], count);
        if count < min_neighbours && !all_listed {
            let from = cand.num_later;
            cand.list_near(around.late(), around, ptr, g, key, c, (&clo, &chi));
            all_listed = true;
            count = near(p, &cand.later[from..cand.num_later], count);
        }
        if count >= min_neighbours {
            kept[i] = true;
            core += 1;
        }
    }
    core
}

/// `count` plus the neighbours of `p` in the candidate cells `cand`, stopping as soon as the
/// sum reaches `need`. Whole cells within `r` of `p` count at once; cells whose box is farther
/// are skipped.
#[inline(always)]
fn count_near(p: &[f32; 3], cand: &[u32], g: Grid, mut count: usize, need: usize) -> usize {
    if count >= need {
        return count;
    }
    let pw = wide(p);
    for &q in cand {
        let cq = &g.cells[q as usize];
        if box_dist2(&pw, &pw, &cq.lo, &cq.hi) > g.r2 {
            continue;
        }
        let (qs, qe) = (cq.start as usize, cq.end as usize);
        if box_far2(&pw, &cq.lo, &cq.hi) <= g.r2 {
            count += qe - qs;
        } else {
            for j in &g.pts[qs..qe] {
                count += (dist2(p, j) <= g.r2) as usize;
            }
        }
        if count >= need {
            return count;
        }
    }
    count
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
