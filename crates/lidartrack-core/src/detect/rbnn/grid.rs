//! The grid: cell indices and keys, the sort of the points by cell, and the cell records.
//!
//! Cells have side `s = r/√3 · (1 − 10⁻⁶)`: two points of one cell are always neighbours, and a
//! neighbour is at most two cells away on each axis. A cell key orders cells by `(ix, iy, iz)`,
//! so the cells of one column (equal `(ix, iy)`) are a run of consecutive keys and the cells
//! `iz − 2 … iz + 2` of a nearby column a contiguous key range.

use super::distance::{max_nn, min_nn, wide};

/// Bits per axis in a wide cell key; cell indices are offset by `2^20` so they stay positive.
pub(super) const AXIS_BITS: u32 = 21;
const AXIS_OFFSET: i64 = 1 << 20;
/// Largest cell index magnitude (exclusive) on any axis; points beyond it are noise. Three
/// short of the wide key's offset, so the padding of the key space never wraps.
const CELL_LIMIT: f64 = (AXIS_OFFSET - 3) as f64;

/// How a radius turns into cells: the inverse of the cell side.
#[derive(Debug, Clone, Copy)]
pub(super) struct Scale {
    inv_side: f64,
}

impl Scale {
    /// The grid for radius `radius_m`.
    pub(super) fn new(radius_m: f64) -> Self {
        Self {
            inv_side: 3f64.sqrt() / (radius_m * (1.0 - 1e-6)),
        }
    }

    /// A point's coordinates divided by the cell side, in `f64`, and whether they give a valid
    /// cell index on every axis (see [`cell_ok`]).
    #[inline(always)]
    fn scaled(self, p: &[f32; 3]) -> ([f64; 3], bool) {
        let v = [
            p[0] as f64 * self.inv_side,
            p[1] as f64 * self.inv_side,
            p[2] as f64 * self.inv_side,
        ];
        let ok = cell_ok(v[0]) & cell_ok(v[1]) & cell_ok(v[2]);
        (v, ok)
    }
}

/// Whether `p` takes part in a clustering with radius `radius_m`: finite, and within the
/// grid's reach (about `6·10⁵·r` from the origin on every axis). The reference applies the
/// same rule, so the two agree on points beyond the reach too.
pub(crate) fn in_range(p: &[f32; 3], radius_m: f64) -> bool {
    Scale::new(radius_m).scaled(p).1
}

/// Whether `floor(v)` is a valid cell index, `|floor(v)| < CELL_LIMIT` (an integer), i.e.
/// `1 − CELL_LIMIT ≤ v < CELL_LIMIT`; false for NaN and ±∞.
#[inline(always)]
#[allow(clippy::manual_range_contains)] // `&`, not `contains`' `&&`: no branch per axis
fn cell_ok(v: f64) -> bool {
    (v >= 1.0 - CELL_LIMIT) & (v < CELL_LIMIT)
}

/// `floor(v)` for `v` within the `i32` range, without a branch or a libm call (the value where
/// [`cell_ok`] fails is discarded).
#[inline(always)]
fn floor_in_range(v: f64) -> i32 {
    let t = v as i32; // rounds toward zero; saturates (NaN: 0) outside the range
    t - ((t as f64) > v) as i32
}

/// How cell indices become sortable keys: `((ix − bx)·ny + (iy − by))·nz + (iz − bz)`. The
/// box is padded by two cells on every side, so the column `(ix+a, iy+b)`, cells `iz−2 … iz+2`,
/// is the contiguous key range `key + (a·ny + b)·nz ± 2` and never wraps into another column.
#[derive(Debug, Clone, Copy)]
pub(super) struct KeySpace {
    base: [i64; 3],
    pub(super) ny: i64,
    pub(super) nz: i64,
    /// The largest key of a valid point (0 for wide keys, which do not need it).
    max_key: u64,
}

impl KeySpace {
    /// The key space of the valid points' cells: their box, padded by 2 so a column never
    /// wraps, in compact keys below 2³² when the box allows, else in wide keys.
    ///
    /// The box comes from the bounds of the scaled coordinates: the floor is monotone, so the
    /// floor of the least value is the least cell index. The key pass scales each point again:
    /// cheaper than storing the cell indices for it (one-off timing, docs/history.md, detection
    /// speed round 5).
    pub(super) fn of(points: &[[f32; 3]], scale: Scale) -> Self {
        let (mut vlo, mut vhi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in points {
            let (v, ok) = scale.scaled(p);
            for k in 0..3 {
                vlo[k] = min_nn(vlo[k], if ok { v[k] } else { f64::INFINITY });
                vhi[k] = max_nn(vhi[k], if ok { v[k] } else { f64::NEG_INFINITY });
            }
        }
        if vlo[0] == f64::INFINITY {
            return Self::wide();
        }
        let (lo, hi) = (vlo.map(floor_in_range), vhi.map(floor_in_range));
        let dims = [0, 1, 2].map(|k| (hi[k] as i64 - lo[k] as i64 + 5) as u128);
        if dims[0] * dims[1] * dims[2] >= (1u128 << 32) {
            return Self::wide();
        }
        let mut space = Self {
            base: [lo[0] as i64 - 2, lo[1] as i64 - 2, lo[2] as i64 - 2],
            ny: dims[1] as i64,
            nz: dims[2] as i64,
            max_key: 0,
        };
        space.max_key = space.key([hi[0] as i64, hi[1] as i64, hi[2] as i64]);
        space
    }

    /// Fallback for clouds whose box does not fit 32-bit keys: 21 bits per axis.
    fn wide() -> Self {
        Self {
            base: [-AXIS_OFFSET; 3],
            ny: 1 << AXIS_BITS,
            nz: 1 << AXIS_BITS,
            max_key: 0,
        }
    }

    /// Whether keys fit in 32 bits (and so sort by counting); wide keys use a comparison sort.
    pub(super) fn compact(&self) -> bool {
        self.ny < (1 << AXIS_BITS)
    }

    #[inline(always)]
    fn key(&self, c: [i64; 3]) -> u64 {
        (((c[0] - self.base[0]) * self.ny + (c[1] - self.base[1])) * self.nz
            + (c[2] - self.base[2])) as u64
    }

    /// The key range of the cells `iz − 2 … iz + 2` of column `(ix + a, iy + b)` around the
    /// cell with key `key`.
    #[inline(always)]
    pub(super) fn column_range(&self, key: u64, (a, b): (i64, i64)) -> (u64, u64) {
        let mid = key as i64 + (a * self.ny + b) * self.nz;
        ((mid - 2) as u64, (mid + 2) as u64)
    }
}

/// The valid points' input indices in cell-key order, and the sort's buffers.
///
/// Compact keys go with their index into one `u64` for a two-pass counting sort (stable, so a
/// cell's points keep their input order); wide keys sort as `(key, index)` pairs, which gives
/// the same order.
#[derive(Debug, Default)]
pub(super) struct KeySort {
    /// Wide keys: `(key, index)`, sorted.
    keyed: Vec<(u64, u32)>,
    /// Compact keys: `key << 32 | index`, sorted; wide keys: the indices, in `keyed`'s order.
    packed: Vec<u64>,
    packed_tmp: Vec<u64>,
    hist: Vec<u32>,
    compact: bool,
}

impl KeySort {
    /// Sorts the valid points of `points` by their cell key in `space`; invalid points
    /// (non-finite or beyond the grid's reach) take no part. The key pass also counts the two
    /// digit histograms of the counting sort, so the sort itself reads the keys twice only.
    pub(super) fn sort(&mut self, points: &[[f32; 3]], scale: Scale, space: KeySpace) {
        let compact = space.compact();
        self.compact = compact;
        self.keyed.clear();
        self.packed.clear();
        let digit = if compact {
            (64 - space.max_key.leading_zeros()).div_ceil(2).max(1)
        } else {
            1
        };
        let mask = (1u64 << digit) - 1;
        self.hist.clear();
        self.hist.resize(2 << digit, 0);
        let (h0, h1) = self.hist.split_at_mut(1 << digit);
        for (i, p) in points.iter().enumerate() {
            let (v, ok) = scale.scaled(p);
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
    }
}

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

/// One grid cell, in one cache line: the tight box of its points (widened to `f64` once, the
/// box tests' arithmetic), its points `start..end` in cell order, and how many of them are kept.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
pub(super) struct Cell {
    pub(super) lo: [f64; 3],
    pub(super) hi: [f64; 3],
    pub(super) start: u32,
    pub(super) end: u32,
    /// Kept points, set by the sweep.
    pub(super) core: u32,
}

const _: () = assert!(std::mem::size_of::<Cell>() == 64);

/// Number of sentinel cells after the last cell (a window of a column holds five cells).
const SENTINELS: usize = 5;

/// The occupied cells in key order, and the valid points in cell order.
#[derive(Debug, Default)]
pub(super) struct Cells {
    /// The valid points, cell by cell.
    pub(super) pts: Vec<[f32; 3]>,
    /// Input index of each point of `pts`.
    pub(super) orig: Vec<u32>,
    /// Key of each cell, then [`SENTINELS`] keys `u64::MAX`.
    pub(super) key: Vec<u64>,
    /// The cells, then [`SENTINELS`] empty cells starting at the end of the points.
    pub(super) cell: Vec<Cell>,
}

impl Cells {
    /// The cells of the sorted points and the tight box of each cell's points: a cell whose
    /// box is farther than r from a point (or from another cell's box) holds no neighbour of
    /// it, which saves most corner-cell scans. Sentinel cells follow, with a key above every
    /// window and an empty box, so that a window of five cells never needs a bounds test.
    pub(super) fn build(&mut self, points: &[[f32; 3]], sorted: &KeySort) {
        self.pts.clear();
        self.orig.clear();
        self.key.clear();
        self.cell.clear();
        for (k, &e) in sorted.packed.iter().enumerate() {
            let (key, i) = if sorted.compact {
                (e >> 32, e as u32)
            } else {
                (sorted.keyed[k].0, e as u32)
            };
            let p = points[i as usize];
            let pw = wide(&p);
            if self.key.last() != Some(&key) {
                self.key.push(key);
                if let Some(prev) = self.cell.last_mut() {
                    prev.end = k as u32;
                }
                self.cell.push(Cell {
                    lo: pw,
                    hi: pw,
                    start: k as u32,
                    end: 0,
                    core: 0,
                });
            } else if let Some(cell) = self.cell.last_mut() {
                for (k, &v) in pw.iter().enumerate() {
                    cell.lo[k] = min_nn(cell.lo[k], v);
                    cell.hi[k] = max_nn(cell.hi[k], v);
                }
            }
            self.pts.push(p);
            self.orig.push(i);
        }
        let m = self.pts.len() as u32;
        if let Some(last) = self.cell.last_mut() {
            last.end = m;
        }
        for _ in 0..SENTINELS {
            self.key.push(u64::MAX);
            self.cell.push(Cell {
                lo: [f64::INFINITY; 3],
                hi: [f64::NEG_INFINITY; 3],
                start: m,
                end: m,
                core: 0,
            });
        }
    }

    /// Number of cells (without the sentinels).
    pub(super) fn len(&self) -> usize {
        self.key.len() - SENTINELS
    }

    /// The cells' keys, without the sentinels.
    pub(super) fn keys(&self) -> &[u64] {
        &self.key[..self.len()]
    }

    /// The cells, without the sentinels.
    pub(super) fn cells(&self) -> &[Cell] {
        &self.cell[..self.len()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const INVALID_CELL: i32 = i32::MIN;

    /// The per-axis rule of the key pass.
    fn cell_index(v: f64) -> i32 {
        if cell_ok(v) {
            floor_in_range(v)
        } else {
            INVALID_CELL
        }
    }

    #[test]
    fn cell_index_is_floor() {
        let limit = CELL_LIMIT;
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
            let got = cell_index(v);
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
            assert_eq!(cell_index(v), INVALID_CELL, "{v}");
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
}
