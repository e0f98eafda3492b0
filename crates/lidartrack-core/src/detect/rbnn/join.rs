//! Joins: the connected components of the kept points, as a union-find over cells.
//!
//! The kept points of one cell are pairwise neighbours (the cell's diagonal is below `r`), so
//! they form one node. Two cells are joined when some kept point of one is a neighbour of some
//! kept point of the other; each unordered pair is looked at once, from the later cell, when
//! the kept flags of both are final.

use super::distance::{box_dist2, box_far_boxes2, dist2};
use super::neighbours::Grid;

/// A union-find over the cells in which the smallest index of a set is its root.
#[derive(Debug, Default)]
pub(super) struct UnionFind {
    parent: Vec<u32>,
}

impl UnionFind {
    /// `n` singletons.
    pub(super) fn reset(&mut self, n: usize) {
        self.parent.clear();
        self.parent.extend(0..n as u32);
    }

    /// The root of `x`'s set (halving the path on the way).
    #[inline]
    pub(super) fn find(&mut self, mut x: u32) -> u32 {
        let parent = &mut self.parent;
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
    fn link(&mut self, ra: u32, rb: u32) -> u32 {
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        self.parent[hi as usize] = lo;
        lo
    }
}

/// Joins cell `c`, with `core > 0` kept points, to each of its candidate cells before it
/// (`earlier`) that holds a kept neighbour of one of its kept points. A full cell's candidates
/// have not had their boxes tested yet (a sparse cell's passed when they were listed), which
/// is done here only for cells not already in the same set.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn join_earlier(
    sets: &mut UnionFind,
    g: Grid,
    kept: &[bool],
    c: usize,
    core: u32,
    full: bool,
    earlier: &[u32],
) {
    let cell = &g.cells[c];
    let (s, e) = (cell.start as usize, cell.end as usize);
    let (clo, chi) = (cell.lo, cell.hi);
    // The root of this cell's set, kept current through the joins (a join makes the smaller
    // root the root of both).
    let mut rc = sets.find(c as u32);
    for &q in earlier {
        let q = q as usize;
        let cq = &g.cells[q];
        if cq.core == 0 {
            continue;
        }
        let rq = sets.find(q as u32);
        if rq == rc || (full && box_dist2(&clo, &chi, &cq.lo, &cq.hi) > g.r2) {
            continue;
        }
        let (qs, qe) = (cq.start as usize, cq.end as usize);
        let all = core as usize == e - s && cq.core as usize == qe - qs;
        if all && box_far_boxes2(&clo, &chi, &cq.lo, &cq.hi) <= g.r2 {
            // Every point of both cells is kept and every cross pair is within r.
            rc = sets.link(rc, rq);
            continue;
        }
        'pair: for i in s..e {
            if !kept[i] {
                continue;
            }
            let p = g.pts[i];
            for (&kj, q) in kept[qs..qe].iter().zip(&g.pts[qs..qe]) {
                if kj && dist2(&p, q) <= g.r2 {
                    rc = sets.link(rc, rq);
                    break 'pair;
                }
            }
        }
    }
}
