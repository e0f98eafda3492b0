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
//! **Speed**: points are counting-sorted into a hash of grid cells of side slightly above `r`
//! (so every neighbour lies in the 27 surrounding cells), stored in flat arrays; pass 1 counts
//! neighbours with an early exit at `N_r`, pass 2 joins kept neighbours with union-find. No
//! allocation per point; all buffers live in [`Rbnn`] and are reused across frames. Coordinates
//! must lie within ±10⁵ m of the origin for the cell bound to hold.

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
    bucket_start: Vec<u32>,
    bucket_of: Vec<u32>,
    cell_of: Vec<[i32; 3]>,
    sorted_pts: Vec<[f32; 3]>,
    sorted_orig: Vec<u32>,
    sorted_cell: Vec<[i32; 3]>,
    kept: Vec<bool>,
    parent: Vec<u32>,
    root_label: Vec<i32>,
    sorted_label: Vec<i32>,
    out: Clustering,
}

const NEIGHBOUR_CELLS: usize = 27;

impl Rbnn {
    /// An empty clusterer.
    pub fn new() -> Self {
        Self::default()
    }

    /// Clusters `points` with radius `radius_m` and minimum neighbour count `min_neighbours`
    /// (module docs give the exact rule). Non-finite points are noise.
    pub fn cluster(
        &mut self,
        points: &[[f32; 3]],
        radius_m: f64,
        min_neighbours: usize,
        border: BorderRule,
    ) -> &Clustering {
        let n = points.len();
        let r2 = radius_m * radius_m;
        // Cells a hair larger than r: a pair at computed distance ≤ r then never lies two cells
        // apart on any axis, whatever the rounding of the division below.
        let inv_cell = 1.0 / (radius_m * (1.0 + 1e-6));
        let table = (2 * n).next_power_of_two().max(16);
        let mask = table - 1;

        self.bucket_start.clear();
        self.bucket_start.resize(table + 1, 0);
        self.bucket_of.clear();
        self.cell_of.clear();
        for p in points {
            let c = if p.iter().all(|v| v.is_finite()) {
                [
                    (p[0] as f64 * inv_cell).floor() as i32,
                    (p[1] as f64 * inv_cell).floor() as i32,
                    (p[2] as f64 * inv_cell).floor() as i32,
                ]
            } else {
                [i32::MIN, i32::MIN, i32::MIN]
            };
            let b = hash(c, mask);
            self.cell_of.push(c);
            self.bucket_of.push(b as u32);
            self.bucket_start[b + 1] += 1;
        }
        for b in 0..table {
            self.bucket_start[b + 1] += self.bucket_start[b];
        }
        self.sorted_pts.clear();
        self.sorted_pts.resize(n, [0.0; 3]);
        self.sorted_orig.clear();
        self.sorted_orig.resize(n, 0);
        self.sorted_cell.clear();
        self.sorted_cell.resize(n, [0; 3]);
        {
            // Fill positions with a running cursor per bucket (reuse `parent` as the cursor).
            self.parent.clear();
            self.parent.extend_from_slice(&self.bucket_start[..table]);
            for (i, p) in points.iter().enumerate() {
                let b = self.bucket_of[i] as usize;
                let pos = self.parent[b] as usize;
                self.parent[b] += 1;
                self.sorted_pts[pos] = *p;
                self.sorted_orig[pos] = i as u32;
                self.sorted_cell[pos] = self.cell_of[i];
            }
        }

        // Pass 1: neighbour counts, stopping at N_r.
        self.kept.clear();
        self.kept.resize(n, false);
        let mut buckets = [0u32; NEIGHBOUR_CELLS];
        let mut nb = 0usize;
        let mut last_cell = [i32::MIN, 0, 0];
        let invalid = [i32::MIN, i32::MIN, i32::MIN];
        for i in 0..n {
            let c = self.sorted_cell[i];
            if c == invalid {
                continue;
            }
            if c != last_cell {
                nb = neighbour_buckets(c, mask, &mut buckets);
                last_cell = c;
            }
            if min_neighbours == 0 {
                self.kept[i] = true;
                continue;
            }
            let p = self.sorted_pts[i];
            let mut count = 0usize;
            'outer: for &b in &buckets[..nb] {
                let (s, e) = (
                    self.bucket_start[b as usize] as usize,
                    self.bucket_start[b as usize + 1] as usize,
                );
                for j in s..e {
                    if j != i && dist2(&p, &self.sorted_pts[j]) <= r2 {
                        count += 1;
                        if count >= min_neighbours {
                            break 'outer;
                        }
                    }
                }
            }
            self.kept[i] = count >= min_neighbours;
        }

        // Pass 2: union-find over kept neighbour pairs (each pair once, j > i).
        self.parent.clear();
        self.parent.extend(0..n as u32);
        last_cell = [i32::MIN, 0, 0];
        for i in 0..n {
            if !self.kept[i] {
                continue;
            }
            let c = self.sorted_cell[i];
            if c != last_cell {
                nb = neighbour_buckets(c, mask, &mut buckets);
                last_cell = c;
            }
            let p = self.sorted_pts[i];
            for &b in &buckets[..nb] {
                let (s, e) = (
                    self.bucket_start[b as usize] as usize,
                    self.bucket_start[b as usize + 1] as usize,
                );
                for j in s.max(i + 1)..e {
                    if self.kept[j] && dist2(&p, &self.sorted_pts[j]) <= r2 {
                        union(&mut self.parent, i as u32, j as u32);
                    }
                }
            }
        }

        // Labels in order of each cluster's smallest input index.
        self.root_label.clear();
        self.root_label.resize(n, -1);
        self.sorted_label.clear();
        self.sorted_label.resize(n, -1);
        // position of each input index in the sorted order
        self.bucket_of.clear();
        self.bucket_of.resize(n, 0);
        for (pos, &o) in self.sorted_orig.iter().enumerate() {
            self.bucket_of[o as usize] = pos as u32;
        }
        let out = &mut self.out;
        out.labels.clear();
        out.labels.resize(n, -1);
        let mut num_clusters = 0i32;
        for orig in 0..n {
            let pos = self.bucket_of[orig] as usize;
            if !self.kept[pos] {
                continue;
            }
            let root = find(&mut self.parent, pos as u32) as usize;
            if self.root_label[root] < 0 {
                self.root_label[root] = num_clusters;
                num_clusters += 1;
            }
            out.labels[orig] = self.root_label[root];
            self.sorted_label[pos] = self.root_label[root];
        }

        if border == BorderRule::Dbscan {
            last_cell = [i32::MIN, 0, 0];
            for i in 0..n {
                let c = self.sorted_cell[i];
                if self.kept[i] || c == invalid {
                    continue;
                }
                if c != last_cell {
                    nb = neighbour_buckets(c, mask, &mut buckets);
                    last_cell = c;
                }
                let p = self.sorted_pts[i];
                let mut best: Option<(f64, u32, i32)> = None;
                for &b in &buckets[..nb] {
                    let (s, e) = (
                        self.bucket_start[b as usize] as usize,
                        self.bucket_start[b as usize + 1] as usize,
                    );
                    for j in s..e {
                        if !self.kept[j] {
                            continue;
                        }
                        let d = dist2(&p, &self.sorted_pts[j]);
                        if d <= r2 {
                            let cand = (d, self.sorted_orig[j], self.sorted_label[j]);
                            best = match best {
                                Some(bb) if (bb.0, bb.1) <= (cand.0, cand.1) => Some(bb),
                                _ => Some(cand),
                            };
                        }
                    }
                }
                if let Some((_, _, label)) = best {
                    out.labels[self.sorted_orig[i] as usize] = label;
                }
            }
        }

        // CSR members by counting sort on the label.
        let k = num_clusters as usize;
        out.num_clusters = k;
        out.offsets.clear();
        out.offsets.resize(k + 1, 0);
        for &l in &out.labels {
            if l >= 0 {
                out.offsets[l as usize + 1] += 1;
            }
        }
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

#[inline(always)]
fn hash(c: [i32; 3], mask: usize) -> usize {
    let h = (c[0] as u32).wrapping_mul(73_856_093)
        ^ (c[1] as u32).wrapping_mul(19_349_663)
        ^ (c[2] as u32).wrapping_mul(83_492_791);
    // Mix the high bits down so a small mask still sees all three coordinates.
    let h = h ^ (h >> 15);
    (h.wrapping_mul(0x2c1b_3c6d) ^ (h >> 12)) as usize & mask
}

/// The distinct buckets of the 27 cells around `c`; returns how many.
#[inline]
fn neighbour_buckets(c: [i32; 3], mask: usize, out: &mut [u32; NEIGHBOUR_CELLS]) -> usize {
    let mut n = 0;
    for dx in -1..=1 {
        for dy in -1..=1 {
            for dz in -1..=1 {
                let b = hash(
                    [
                        c[0].wrapping_add(dx),
                        c[1].wrapping_add(dy),
                        c[2].wrapping_add(dz),
                    ],
                    mask,
                ) as u32;
                // Two cells can share a bucket; visit each bucket once or counts double.
                if !out[..n].contains(&b) {
                    out[n] = b;
                    n += 1;
                }
            }
        }
    }
    n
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

#[inline]
fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        // Smaller index becomes the root: deterministic and keeps trees shallow enough here.
        if ra < rb {
            parent[rb as usize] = ra;
        } else {
            parent[ra as usize] = rb;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
