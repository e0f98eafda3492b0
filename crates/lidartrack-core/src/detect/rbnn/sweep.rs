//! The sweep: one pass over the columns and their cells that decides which points are kept and
//! joins the cells into clusters.
//!
//! Counting and joining go together because a cell's candidate cells serve both: listed once
//! per cell, they give its points' neighbour counts, and those before it, whose kept flags are
//! final by then, its joins.

use super::columns::{Around, Columns};
use super::grid::Cells;
use super::join::{join_earlier, UnionFind};
use super::neighbours::{keep_sparse, Candidates, Grid};

/// Sets `kept` (per point in cell order) and each cell's `core` (its number of kept points),
/// and joins in `sets` every two cells holding kept neighbours.
pub(super) fn sweep(
    grid: &mut Cells,
    cols: &Columns,
    r2: f64,
    min_neighbours: usize,
    kept: &mut Vec<bool>,
    sets: &mut UnionFind,
) {
    kept.clear();
    kept.resize(grid.pts.len(), false);
    sets.reset(grid.len());
    let (keys, cells, pts) = (&grid.key[..], &mut grid.cell[..], &grid.pts[..]);
    let mut around = Around::new();
    let mut cand = Candidates::new();
    // Per neighbour column, the first cell not yet below the current cell's z window.
    let mut ptr = [0u32; 25];
    for k in 0..cols.len() {
        around.gather(cols, k, r2, &mut ptr);
        for c in cols.first[k] as usize..cols.first[k + 1] as usize {
            let g = Grid {
                keys,
                cells: &*cells,
                pts,
                r2,
            };
            let (s, e) = (cells[c].start as usize, cells[c].end as usize);
            let full = e - s > min_neighbours;
            let core = if full {
                // Every point has the other e − s − 1 ≥ N_r points of the cell as neighbours.
                let key = keys[c] as i64;
                cand.list_windows(around.early(), &around, &mut ptr, keys, key, c);
                kept[s..e].fill(true);
                (e - s) as u32
            } else {
                keep_sparse(g, c, min_neighbours, &around, &mut ptr, &mut cand, kept)
            };
            cells[c].core = core;
            if core == 0 {
                continue;
            }
            let g = Grid {
                keys,
                cells: &*cells,
                pts,
                r2,
            };
            join_earlier(sets, g, kept, c, core, full, cand.earlier());
        }
    }
}
