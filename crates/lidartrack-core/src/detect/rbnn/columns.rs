//! Columns (runs of cells with equal `(ix, iy)`) and the search for the occupied columns among
//! the 25 `(ix + a, iy + b)`, `|a|, |b| ≤ 2`, around each.
//!
//! The search runs once per column, not per cell: all cells of a column share it, and within
//! each neighbour column the cells `iz − 2 … iz + 2` of successive cells follow a forward-only
//! pointer (see [`Around`]).

use super::distance::{max_nn, min_nn};
use super::grid::{Cells, KeySpace};

/// Largest column key span searched through the occupancy bitmap (2²⁴ bits, 2 MiB).
const MAX_COLUMN_BITS: u64 = 1 << 24;

/// The 25 columns `(a, b)` around a cell, nearest first (early exits come sooner).
pub(super) const COLS: [(i64, i64); 25] = [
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

/// A neighbour column of a column: its index, the offset `(a·ny + b)·nz` from a cell's key to
/// the key of the cell at the same height in it, and whether it comes after the column.
pub(super) type Near = (u32, i64, bool);

/// The columns of the grid and how to find the ones around a column.
#[derive(Debug, Default)]
pub(super) struct Columns {
    /// Column key `(ix − bx)·ny + (iy − by)`, ascending.
    key: Vec<u64>,
    /// First cell of each column, then the number of cells.
    pub(super) first: Vec<u32>,
    /// Tight x/y box of each column's points.
    lo: Vec<[f64; 2]>,
    hi: Vec<[f64; 2]>,
    /// Occupancy bitmap, bit = column key, and per word the number of columns in the words
    /// before it; empty when the cursors are used instead (see [`Columns::around`]).
    pub(super) bits: Vec<u64>,
    rank: Vec<u32>,
    pub(super) ny: i64,
    nz: i64,
}

impl Columns {
    /// The columns of `cells` (in key order) and, for a compact key space of at most
    /// [`MAX_COLUMN_BITS`] column keys (±350 m square at r = 0.3 m), their occupancy bitmap;
    /// larger clouds use the cursors.
    pub(super) fn build(&mut self, cells: &Cells, space: KeySpace) {
        (self.ny, self.nz) = (space.ny, space.nz);
        self.key.clear();
        self.first.clear();
        self.lo.clear();
        self.hi.clear();
        let keys = cells.keys();
        for (c, (&key, cell)) in keys.iter().zip(cells.cells()).enumerate() {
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
        self.first.push(keys.len() as u32);
        self.bits.clear();
        self.rank.clear();
        let span = self.key.last().map_or(0, |&c| c + 2 * space.ny as u64 + 3);
        if space.compact() && span <= MAX_COLUMN_BITS {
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

    /// Number of columns.
    pub(super) fn len(&self) -> usize {
        self.key.len()
    }

    /// The columns among the 25 `(ix + a, iy + b)` around column `k` whose x/y box is within
    /// `r` (`r2` = r²) of column `k`'s: each goes into `slot` at its rank in [`COLS`] (nearest
    /// first), and the returned mask has a bit per rank filled. With the bitmap, the five 5-bit
    /// windows of the rows `ix − 2 … ix + 2` and popcounts give the columns, with no
    /// data-dependent loop. Without it, five `cursors` (one per row, only moving forward over
    /// calls with increasing `k`) search the sorted keys.
    fn around(&self, k: usize, cursors: &mut [u32; 5], r2: f64, slot: &mut [Near; 25]) -> u32 {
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

/// The neighbour columns of one column, nearest first, as the cells of the column use them.
///
/// Declared once per sweep: only the entries just written are read.
pub(super) struct Around {
    /// The neighbour columns present in the cloud whose box is within `r`, nearest first.
    pub(super) near: [Near; 25],
    /// Positions in `near` of the columns before this one or this one (all that a full cell
    /// looks at), then of those after it (which a sparse cell lists only when it needs them).
    early: [u8; 25],
    num_early: usize,
    late: [u8; 25],
    num_late: usize,
    /// [`Columns::around`]'s output by rank, and its cursors for wide clouds.
    slot: [Near; 25],
    cursors: [u32; 5],
}

impl Around {
    /// Before the first column of a sweep.
    pub(super) fn new() -> Self {
        Self {
            near: [(0, 0, false); 25],
            early: [0; 25],
            num_early: 0,
            late: [0; 25],
            num_late: 0,
            slot: [(0, 0, false); 25],
            cursors: [0; 5],
        }
    }

    /// The neighbour columns of column `k` (columns in increasing order over a sweep). Also
    /// points `ptr[i]`, the cell pointer into neighbour column `i`, at that column's first cell:
    /// the cells of column `k` then move it forward only.
    #[inline(always)]
    pub(super) fn gather(&mut self, cols: &Columns, k: usize, r2: f64, ptr: &mut [u32; 25]) {
        let mut mask = cols.around(k, &mut self.cursors, r2, &mut self.slot);
        let mut na = 0;
        while mask != 0 {
            self.near[na] = self.slot[mask.trailing_zeros() as usize];
            mask &= mask - 1;
            na += 1;
        }
        let (mut ne, mut nla) = (0, 0);
        for (i, (pt, e)) in ptr.iter_mut().zip(self.near[..na].iter()).enumerate() {
            *pt = cols.first[e.0 as usize];
            self.early[ne] = i as u8;
            ne += !e.2 as usize;
            self.late[nla] = i as u8;
            nla += e.2 as usize;
        }
        (self.num_early, self.num_late) = (ne, nla);
    }

    /// Positions in [`Around::near`] of the columns up to and including this one.
    #[inline(always)]
    pub(super) fn early(&self) -> &[u8] {
        &self.early[..self.num_early]
    }

    /// Positions in [`Around::near`] of the columns after this one.
    #[inline(always)]
    pub(super) fn late(&self) -> &[u8] {
        &self.late[..self.num_late]
    }
}

/// Moves `cursor` forward to the first key ≥ `lo` and returns it. Targets only grow during a
/// sweep, so each cursor crosses the keys once.
#[inline(always)]
pub(super) fn advance(keys: &[u64], cursor: &mut u32, lo: u64) -> usize {
    let mut q = *cursor as usize;
    while q < keys.len() && keys[q] < lo {
        q += 1;
    }
    *cursor = q as u32;
    q
}
