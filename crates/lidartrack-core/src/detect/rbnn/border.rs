//! The DBSCAN border rule ([`BorderRule::Dbscan`](super::BorderRule::Dbscan)): a noise point
//! with a kept neighbour takes the cluster of its nearest kept neighbour (ties: the smallest
//! input index), which makes the assignment independent of any visiting order.

use super::columns::{advance, COLS};
use super::distance::dist2;
use super::grid::{Cells, KeySpace};
use super::Clustering;

/// Labels the noise points of `grid` that have a kept neighbour (`kept` per point in cell
/// order) and adds them to the member counts in `out.offsets[l + 1]`; `cursor` is a reused
/// buffer. Runs after the numbering, which it reads the kept points' labels from.
///
/// Only cells with noise points are visited. The pass finds the windows of the 25 columns
/// around each with cursors of its own (one per column offset, forward-only since the cells
/// come in key order), not with the sweep's column search, and tests every kept point in them:
/// the rule needs the nearest kept neighbour, not a count, so there is no early exit.
pub(super) fn assign_border(
    grid: &Cells,
    kept: &[bool],
    space: KeySpace,
    r2: f64,
    cursor: &mut Vec<u32>,
    out: &mut Clustering,
) {
    let cells = grid.len();
    cursor.clear();
    cursor.resize(25, 0);
    for c in 0..cells {
        let (s, e) = (grid.cell[c].start as usize, grid.cell[c].end as usize);
        if grid.cell[c].core as usize == e - s {
            continue; // no noise point here
        }
        let key = grid.key[c];
        let mut ranges = [(0usize, 0usize); 25];
        for (col, rg) in ranges.iter_mut().enumerate() {
            let (lo, hi) = space.column_range(key, COLS[col]);
            let q0 = advance(&grid.key, &mut cursor[col], lo);
            let mut q1 = q0;
            while q1 < cells && grid.key[q1] <= hi {
                q1 += 1;
            }
            *rg = (q0, q1);
        }
        for i in s..e {
            if kept[i] {
                continue;
            }
            let p = grid.pts[i];
            let mut best: Option<(f64, u32)> = None;
            for &(q0, q1) in &ranges {
                // (the first sentinel starts at the end of the points)
                let (js, je) = (grid.cell[q0].start as usize, grid.cell[q1].start as usize);
                let window = kept[js..je].iter().zip(&grid.pts[js..je]);
                for ((&kj, q), &o) in window.zip(&grid.orig[js..je]) {
                    if !kj {
                        continue;
                    }
                    let d = dist2(&p, q);
                    if d <= r2 {
                        let cand = (d, o);
                        if best.is_none_or(|b| cand < b) {
                            best = Some(cand);
                        }
                    }
                }
            }
            if let Some((_, j)) = best {
                let label = out.labels[j as usize];
                out.labels[grid.orig[i] as usize] = label;
                out.offsets[label as usize + 1] += 1;
            }
        }
    }
}
