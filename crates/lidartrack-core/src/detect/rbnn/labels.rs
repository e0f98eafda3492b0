//! Labels: the union-find's sets become cluster ids in order of each cluster's smallest input
//! index, and the clusters' members a CSR list.

use super::grid::Cells;
use super::join::UnionFind;
use super::Clustering;

/// The buffers of the numbering (per cell: the smallest input index of its set's kept points
/// and the label of its set, both at the root; the roots by smallest index).
#[derive(Debug, Default)]
pub(super) struct Numbering {
    root_min: Vec<u32>,
    roots: Vec<(u32, u32)>,
    root_label: Vec<i32>,
}

impl Numbering {
    /// Writes `out.labels` (−1 for the `n` input points, then the cluster id of every kept
    /// point), `out.num_clusters`, and in `out.offsets[l + 1]` the number of members of
    /// cluster `l`.
    ///
    /// One pass over the cells gives each root the smallest input index of its kept points and
    /// labels every kept point with its root; a pass in input order then turns roots into
    /// ranks and counts the members. A cell's points keep their input order (the sort is
    /// stable on the key, and the wide path sorts by key then index), so its first kept point
    /// has its smallest index.
    pub(super) fn label(
        &mut self,
        grid: &Cells,
        kept: &[bool],
        sets: &mut UnionFind,
        n: usize,
        out: &mut Clustering,
    ) {
        let cells = grid.len();
        self.root_min.clear();
        self.root_min.resize(cells, u32::MAX);
        out.labels.clear();
        out.labels.resize(n, -1);
        for (c, cell) in grid.cells().iter().enumerate() {
            let core = cell.core as usize;
            if core == 0 {
                continue;
            }
            let (s, e) = (cell.start as usize, cell.end as usize);
            let root = sets.find(c as u32);
            let kept = &kept[s..e];
            let first = if core == e - s {
                0
            } else {
                kept.iter().position(|&k| k).unwrap_or(0)
            };
            let lowest = &mut self.root_min[root as usize];
            *lowest = (*lowest).min(grid.orig[s + first]);
            for (&k, &o) in kept.iter().zip(&grid.orig[s..e]) {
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
        let k = self.roots.len();
        out.num_clusters = k;
        out.offsets.clear();
        out.offsets.resize(k + 1, 0);
        for l in out.labels.iter_mut() {
            if *l >= 0 {
                *l = self.root_label[*l as usize];
                out.offsets[*l as usize + 1] += 1;
            }
        }
    }
}

/// Turns the member counts in `out.offsets[l + 1]` into offsets and fills `out.members` by a
/// counting sort on the label (`cursor`: a reused buffer), so each cluster's members come in
/// ascending input order.
pub(super) fn members(out: &mut Clustering, cursor: &mut Vec<u32>) {
    let k = out.num_clusters;
    for c in 0..k {
        out.offsets[c + 1] += out.offsets[c];
    }
    let total = out.offsets[k] as usize;
    out.members.clear();
    out.members.resize(total, 0);
    cursor.clear();
    cursor.extend_from_slice(&out.offsets[..k]);
    for (orig, &l) in out.labels.iter().enumerate() {
        if l >= 0 {
            let slot = &mut cursor[l as usize];
            out.members[*slot as usize] = orig as u32;
            *slot += 1;
        }
    }
}
