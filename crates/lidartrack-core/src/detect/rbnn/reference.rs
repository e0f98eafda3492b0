//! The statement of the algorithm: RBNN-2 exactly as the [module docs](super) define it, as
//! plain code, for clarity rather than speed. [`Rbnn::cluster`](super::Rbnn::cluster) gives the
//! same [`Clustering`] for every input, which the tests check on random, adversarial and real
//! clouds.
//!
//! It lists every point's neighbours, keeps the points with at least `N_r` of them, labels the
//! connected components by a flood fill from each unlabelled kept point in input order (so the
//! ids come in the order of each cluster's smallest input index), then applies the border
//! rule. Cost: a sort by x, one distance test per pair of points at most `r` apart in x, and
//! memory for every neighbour list; fine for a scan, though much slower than [`Rbnn`].
//!
//! [`Rbnn`]: super::Rbnn

use super::grid::in_range;
use super::{BorderRule, Clustering};

/// RBNN-2 of `points` with radius `radius_m` and minimum neighbour count `min_neighbours`:
/// the result [`Rbnn::cluster`](super::Rbnn::cluster) must give.
pub fn cluster(
    points: &[[f32; 3]],
    radius_m: f64,
    min_neighbours: usize,
    border: BorderRule,
) -> Clustering {
    let n = points.len();
    let neighbours = neighbour_lists(points, radius_m);
    let kept: Vec<bool> = (0..n)
        .map(|i| in_range(&points[i], radius_m) && neighbours[i].len() >= min_neighbours)
        .collect();

    let mut labels = vec![-1i32; n];
    let mut num_clusters = 0;
    for seed in 0..n {
        if !kept[seed] || labels[seed] >= 0 {
            continue;
        }
        let id = num_clusters as i32;
        num_clusters += 1;
        labels[seed] = id;
        let mut stack = vec![seed];
        while let Some(i) = stack.pop() {
            for &j in &neighbours[i] {
                if kept[j] && labels[j] < 0 {
                    labels[j] = id;
                    stack.push(j);
                }
            }
        }
    }

    if border == BorderRule::Dbscan {
        // Only kept points' labels are read, so no noise point passes its new label on.
        for i in 0..n {
            if kept[i] {
                continue;
            }
            let nearest = neighbours[i]
                .iter()
                .filter(|&&j| kept[j])
                .map(|&j| (squared_distance(&points[i], &points[j]), j))
                .min_by(|a, b| a.partial_cmp(b).unwrap());
            if let Some((_, j)) = nearest {
                labels[i] = labels[j];
            }
        }
    }

    let mut by_cluster = vec![Vec::new(); num_clusters];
    for (i, &label) in labels.iter().enumerate() {
        if label >= 0 {
            by_cluster[label as usize].push(i as u32);
        }
    }
    let mut offsets = vec![0u32];
    let mut members = Vec::new();
    for cluster in by_cluster {
        members.extend(cluster);
        offsets.push(members.len() as u32);
    }
    Clustering {
        labels,
        num_clusters,
        offsets,
        members,
    }
}

/// The squared distance of the definition: each coordinate difference in `f64` from the `f32`
/// values, squares summed in the order x, y, z.
fn squared_distance(a: &[f32; 3], b: &[f32; 3]) -> f64 {
    let dx = a[0] as f64 - b[0] as f64;
    let dy = a[1] as f64 - b[1] as f64;
    let dz = a[2] as f64 - b[2] as f64;
    dx * dx + dy * dy + dz * dz
}

/// Per point, the indices of its neighbours (points `j ≠ i` with squared distance ≤ r²);
/// empty for the points that take no part.
fn neighbour_lists(points: &[[f32; 3]], radius_m: f64) -> Vec<Vec<usize>> {
    let r2 = radius_m * radius_m;
    let mut by_x: Vec<usize> = (0..points.len())
        .filter(|&i| in_range(&points[i], radius_m))
        .collect();
    by_x.sort_by(|&a, &b| points[a][0].total_cmp(&points[b][0]));
    let mut neighbours = vec![Vec::new(); points.len()];
    for (k, &i) in by_x.iter().enumerate() {
        for &j in &by_x[k + 1..] {
            // The squared distance is at least its x term, rounding included (adding a square
            // never lowers a sum), and the x term only grows along `by_x`: past the first x
            // term above r², no point is a neighbour of point i.
            let dx = points[j][0] as f64 - points[i][0] as f64;
            if dx * dx > r2 {
                break;
            }
            if squared_distance(&points[i], &points[j]) <= r2 {
                neighbours[i].push(j);
                neighbours[j].push(i);
            }
        }
    }
    neighbours
}
