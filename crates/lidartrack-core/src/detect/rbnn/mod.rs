//! RBNN-2 clustering (radially bounded nearest neighbour, docs/method.md §4.4): points in (sensor frame,
//! metres), a cluster label per point out.
//!
//! **Definition** (exact, so the partition is reproducible and comparable with DBSCAN; stated
//! as code in [`reference::cluster`]):
//! - distance: `d²(i, j) = (xᵢ−xⱼ)² + (yᵢ−yⱼ)² + (zᵢ−zⱼ)²`, evaluated in `f64` from the `f32`
//!   coordinates (each difference of the two coordinates widened to `f64`, squares summed in the
//!   order x, y, z). Points `i ≠ j` are **neighbours** when `d² ≤ r²` (`r²` in `f64`). A point
//!   is never its own neighbour; duplicates of it are.
//! - a point with at least `N_r` neighbours is **kept** (a DBSCAN *core point* with
//!   `min_samples = N_r + 1`, because DBSCAN counts the point itself); the others are **noise**.
//! - the **clusters** are the connected components of the kept points under the neighbour
//!   relation. Noise points only join a cluster with the optional border rule
//!   ([`BorderRule::Dbscan`]): a noise point with at least one kept neighbour takes the cluster
//!   of its nearest kept neighbour (ties: the one with the smallest input index). Unlike DBSCAN,
//!   whose border assignment depends on visiting order, this is order-independent.
//! - cluster ids are numbered in the order of each cluster's smallest input index.
//! - non-finite points, and points farther than about `6·10⁵·r` from the origin on some axis
//!   (1.8·10⁵ m at r = 0.3 m, where the grid's cell index would overflow), take no part: they
//!   are noise and nobody's neighbour, whatever `N_r`.
//!
//! **Speed**: a uniform grid of side `r/√3` (see [`Rbnn::cluster`]), flat sorted arrays, a
//! neighbour count with early exit at `N_r` (whole cells counted at once when their box lies
//! within `r`), and union-find over cells. No allocation per point; all buffers live in
//! [`Rbnn`] and are reused across frames.
//!
//! The phases, one file each: `grid` (cell keys, the sort by cell, cell records), `columns`
//! (the columns around a column), `neighbours` (candidate cells and neighbour counts), `join`
//! (union-find over cells), `sweep` (the pass that runs the last two together), `labels`
//! (cluster ids, CSR members), `border` (the DBSCAN border rule); `distance` holds `dist2`
//! (the distance above) and the box bounds in its arithmetic.

mod border;
mod columns;
mod distance;
mod grid;
mod join;
mod labels;
mod neighbours;
pub mod reference;
mod sweep;

use columns::Columns;
use grid::{Cells, KeySort, KeySpace, Scale};
use join::UnionFind;
use labels::Numbering;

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

/// Result of one clustering run.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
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
    sort: KeySort,
    grid: Cells,
    cols: Columns,
    /// Per point in cell order: whether it is kept.
    kept: Vec<bool>,
    sets: UnionFind,
    numbering: Numbering,
    /// Forward positions: per neighbour column in the border pass, per cluster in the CSR pass.
    cursor: Vec<u32>,
    out: Clustering,
}

impl Rbnn {
    /// An empty clusterer.
    pub fn new() -> Self {
        Self::default()
    }

    /// Clusters `points` with radius `radius_m` and minimum neighbour count `min_neighbours`
    /// (module docs give the exact rule, [`reference::cluster`] the same as plain code).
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
    /// conservative in the arithmetic of the distance, so no pair is decided differently from it.
    pub fn cluster(
        &mut self,
        points: &[[f32; 3]],
        radius_m: f64,
        min_neighbours: usize,
        border: BorderRule,
    ) -> &Clustering {
        let r2 = radius_m * radius_m;
        let scale = Scale::new(radius_m);
        let space = KeySpace::of(points, scale);
        self.sort.sort(points, scale, space);
        self.grid.build(points, &self.sort);
        self.cols.build(&self.grid, space);
        sweep::sweep(
            &mut self.grid,
            &self.cols,
            r2,
            min_neighbours,
            &mut self.kept,
            &mut self.sets,
        );
        self.numbering.label(
            &self.grid,
            &self.kept,
            &mut self.sets,
            points.len(),
            &mut self.out,
        );
        if border == BorderRule::Dbscan {
            border::assign_border(
                &self.grid,
                &self.kept,
                space,
                r2,
                &mut self.cursor,
                &mut self.out,
            );
        }
        labels::members(&mut self.out, &mut self.cursor);
        &self.out
    }
}

#[cfg(test)]
mod tests {
    use super::grid::AXIS_BITS;
    use super::*;

    #[test]
    fn columns_come_from_the_bitmap_unless_the_cloud_is_too_wide() {
        // A scan-sized cloud uses the bitmap; blobs a kilometre apart in x and y (more than
        // 2²⁴ column keys, still compact keys) use the cursors. tests/detect_rbnn.rs checks
        // both against the reference.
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
        // Five points 0.25 apart on a line (exactly representable, r = 0.25): ends have 1
        // neighbour, inner points 2. With N_r = 2 the inner three are kept. The reference
        // gives the same on each case.
        let pts: Vec<[f32; 3]> = (0..5).map(|i| [i as f32 * 0.25, 0.0, 0.0]).collect();
        let mut rb = Rbnn::new();
        let c = rb.cluster(&pts, 0.25, 2, BorderRule::None).clone();
        assert_eq!(c.labels, vec![-1, 0, 0, 0, -1]);
        assert_eq!(c.cluster(0), &[1, 2, 3]);
        assert_eq!(c, reference::cluster(&pts, 0.25, 2, BorderRule::None));
        let c = rb.cluster(&pts, 0.25, 2, BorderRule::Dbscan).clone();
        assert_eq!(c.labels, vec![0, 0, 0, 0, 0]);
        assert_eq!(c, reference::cluster(&pts, 0.25, 2, BorderRule::Dbscan));
        // Just below the spacing: nobody has a neighbour.
        let c = rb.cluster(&pts, 0.2499, 1, BorderRule::None).clone();
        assert_eq!(c.num_clusters, 0);
        assert_eq!(c, reference::cluster(&pts, 0.2499, 1, BorderRule::None));
    }
}
