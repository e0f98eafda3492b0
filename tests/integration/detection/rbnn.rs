//! RBNN-2 against the library's reference (`detect::rbnn::reference`, the plain statement of the
//! definition: neighbour: another point with `dist2 ≤ r²` in f64 from the f32 coordinates;
//! kept: ≥ N_r neighbours; clusters: connected components of kept points), under both border
//! rules, on random, adversarial and real clouds. The reference is checked against hand-made
//! cases here and against scikit-learn's DBSCAN in tests/detect_python.rs.

use crate::common as testing;
use lidartrack::dataset::scan_file::read_scan_file;
use lidartrack::detect::rbnn::{reference, BorderRule, Clustering, Rbnn};
use lidartrack::detect::DetectionConfig;
use lidartrack::types::SensorModel;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The fast clusterer and the reference give the same clustering (labels, cluster count and
/// members), under both border rules.
fn check(name: &str, pts: &[[f32; 3]], r: f64, nr: usize) {
    let mut rb = Rbnn::new();
    for border in [BorderRule::None, BorderRule::Dbscan] {
        let want = reference::cluster(pts, r, nr, border);
        let got = rb.cluster(pts, r, nr, border);
        assert_same(got, &want, &format!("{name} r={r} N_r={nr} {border:?}"));
    }
}

/// Equal clusterings, with a message that names the first difference.
fn assert_same(got: &Clustering, want: &Clustering, what: &str) {
    assert_eq!(got.labels.len(), want.labels.len(), "{what}: point count");
    if let Some(i) = (0..want.labels.len()).find(|&i| got.labels[i] != want.labels[i]) {
        panic!(
            "{what}: point {i} labelled {} (reference: {})",
            got.labels[i], want.labels[i]
        );
    }
    assert_eq!(got.num_clusters, want.num_clusters, "{what}: cluster count");
    assert_eq!(got.offsets, want.offsets, "{what}: offsets");
    assert_eq!(got.members, want.members, "{what}: members");
}

#[test]
fn random_clouds_match_the_reference() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for trial in 0..12 {
        let n = rng.gen_range(50..700);
        let side = rng.gen_range(0.5f32..6.0);
        // Blobs plus uniform noise, some far from the origin (large coordinates).
        let offset = if trial % 3 == 0 { 3000.0 } else { -2.0 };
        let pts: Vec<[f32; 3]> = (0..n)
            .map(|i| {
                let c = (i % 5) as f32 * side * 0.3;
                [
                    offset + c + rng.gen_range(0.0..side * 0.3),
                    c - rng.gen_range(0.0..side * 0.2),
                    rng.gen_range(-0.5..0.5) * side * 0.1,
                ]
            })
            .collect();
        for (r, nr) in [(0.3, 4), (0.15, 1), (0.5, 0), (0.3, 10)] {
            check(&format!("random {trial}"), &pts, r, nr);
        }
    }
}

#[test]
fn exact_distance_ties() {
    // Points on a 0.25 grid (exact in f32 and f64) with r = 0.25: axis neighbours are at exactly
    // r and count; diagonal ones (0.3536) do not. Also r = 0.5 where two-step ties count.
    let mut pts = vec![];
    for i in 0..8 {
        for j in 0..6 {
            for k in 0..3 {
                pts.push([i as f32 * 0.25, j as f32 * 0.25, k as f32 * 0.25]);
            }
        }
    }
    for (r, nr) in [(0.25, 1), (0.25, 4), (0.25, 6), (0.5, 6), (0.5, 9)] {
        check("grid ties", &pts, r, nr);
    }
    // r = 0.3 as f64, points exactly 0.3 apart in f32: the f32 values differ by
    // 0.30000001192…, just over 0.3 in f64, so they are NOT neighbours; the reference agrees.
    let pts: Vec<[f32; 3]> = (0..10).map(|i| [0.3f32 * i as f32, 0.0, 0.0]).collect();
    check("f32 0.3 steps", &pts, 0.3, 1);
    let d = (0.3f32 as f64) * (0.3f32 as f64);
    assert!(d > 0.09, "f32 0.3 widened is above 0.3: {d}");
}

#[test]
fn duplicates_chain_and_empty() {
    check("empty", &[], 0.3, 4);
    // 40 copies of one point: everybody has 39 neighbours.
    let dup = vec![[1.5f32, -2.0, 0.25]; 40];
    check("duplicates", &dup, 0.3, 4);
    check("duplicates, N_r above count", &dup, 0.3, 40);
    // A single long chain of 2000 points 0.2 apart (one cluster, each has 2 neighbours except
    // the ends), plus a second chain that touches it at one point.
    let mut chain: Vec<[f32; 3]> = (0..2000).map(|i| [i as f32 * 0.2, 0.0, 0.0]).collect();
    chain.extend((1..300).map(|i| [100.0, i as f32 * 0.2, 0.0]));
    check("chain", &chain, 0.25, 1);
    check("chain N_r=2", &chain, 0.25, 2);
    // Points sitting exactly on grid cell boundaries of the sweep (multiples of r/√3).
    let s = 0.3f64 / 3f64.sqrt();
    let edge: Vec<[f32; 3]> = (0..400)
        .map(|i| {
            let a = (i % 20) as f64 * s;
            let b = (i / 20) as f64 * s * 0.5;
            [a as f32, b as f32, ((i % 7) as f64 * s) as f32]
        })
        .collect();
    check("cell edges", &edge, 0.3, 3);
}

#[test]
fn non_finite_points_are_noise() {
    let mut pts: Vec<[f32; 3]> = (0..30).map(|i| [i as f32 * 0.05, 0.0, 0.0]).collect();
    pts.push([f32::NAN, 0.0, 0.0]);
    pts.push([f32::INFINITY, 0.0, 0.0]);
    let mut rb = Rbnn::new();
    let c = rb.cluster(&pts, 0.3, 4, BorderRule::Dbscan);
    assert_eq!(c.labels[30], -1);
    assert_eq!(c.labels[31], -1);
    assert_eq!(c.num_clusters, 1);
    // Even with N_r = 0 (every point kept) they stay noise, in the reference too.
    for nr in [0, 4] {
        check("non-finite", &pts, 0.3, nr);
    }
    let c = rb.cluster(&pts, 0.3, 0, BorderRule::None);
    assert_eq!((c.labels[30], c.labels[31]), (-1, -1));
}

#[test]
fn dense_cells_and_whole_cell_shortcuts_match_the_reference() {
    // A fine 1/16 m lattice (exact in f32 and f64; many pairs at exactly r = 0.25) fills the
    // grid's cells well beyond N_r, so cells are kept whole, whole neighbour cells are counted at
    // once, and cell pairs are joined by their boxes alone; a sparse tail at exactly r spacing
    // and a cloud of random points around it need the point-by-point paths.
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut pts = vec![];
    for i in 0..10 {
        for j in 0..8 {
            for k in 0..4 {
                pts.push([i as f32 / 16.0, j as f32 / 16.0, k as f32 / 16.0]);
            }
        }
    }
    for i in 1..12 {
        pts.push([0.5625 + 0.25 * i as f32, 0.25, 0.0]);
    }
    for _ in 0..150 {
        pts.push([
            rng.gen_range(-0.5f32..3.5),
            rng.gen_range(-0.5f32..1.0),
            rng.gen_range(-0.3f32..0.5),
        ]);
    }
    for (r, nr) in [
        (0.25, 1),
        (0.25, 4),
        (0.25, 12),
        (0.25, 40),
        (0.125, 6),
        (0.3, 25),
    ] {
        check("dense lattice", &pts, r, nr);
    }
}

#[test]
fn whole_cells_just_beyond_or_at_r() {
    // Two tight blobs of 8 points (each inside one grid cell, so each cell is kept whole), the
    // gap between their facing faces exactly r (joined) or one step over r (apart; every pair
    // is then within 1.1 r, which a loose box shortcut would join), plus lone points whose
    // whole-cell counts decide whether they are kept. Every coordinate is a multiple of
    // 1/256, exact in f32 and f64.
    const STEP: f32 = 1.0 / 256.0;
    let blob = |x0: f32| -> Vec<[f32; 3]> {
        let mut v = vec![];
        for i in 0..2 {
            for j in 0..2 {
                for k in 0..2 {
                    v.push([x0 + i as f32 * STEP, j as f32 * STEP, k as f32 * STEP]);
                }
            }
        }
        v
    };
    for gap in [0.25f32, 0.25 + STEP, 0.25 - STEP] {
        let mut pts = blob(0.0);
        pts.extend(blob(STEP + gap));
        // Exactly r from the far face of the first blob: all 8 within r.
        pts.push([-0.25 + STEP, 0.0, 0.0]);
        // One step beyond r from the nearest face: none within r.
        pts.push([0.0, 0.25 + 2.0 * STEP, 0.0]);
        for nr in [1, 4, 7, 8] {
            check(&format!("blobs gap {gap}"), &pts, 0.25, nr);
        }
    }
    // Two cells whose boxes are exactly r apart while every cross pair is farther (the points
    // sit on opposite corners): they must stay two clusters.
    let pts = [
        [0.0, STEP, 0.0],
        [STEP, 0.0, 0.0],
        [STEP + 0.25, STEP, 0.0],
        [2.0 * STEP + 0.25, 0.0, 0.0],
    ];
    check("opposite corners", &pts, 0.25, 1);
    let mut rb = Rbnn::new();
    assert_eq!(rb.cluster(&pts, 0.25, 1, BorderRule::None).num_clusters, 2);
}

/// `per_blob` random points in a 2 × 2 × 1 m box around each centre (seeded).
fn blobs(seed: u64, centres: &[[f32; 3]], per_blob: usize) -> Vec<[f32; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pts = vec![];
    for c in centres {
        for _ in 0..per_blob {
            pts.push([
                c[0] + rng.gen_range(-1.0f32..1.0),
                c[1] + rng.gen_range(-1.0f32..1.0),
                c[2] + rng.gen_range(-0.5f32..0.5),
            ]);
        }
    }
    pts
}

#[test]
fn clouds_spanning_a_huge_box_use_wide_keys() {
    // Blobs tens of kilometres apart on every axis: the box holds more than 2³² grid cells, so
    // the clusterer falls back to 21-bit keys per axis and a comparison sort.
    let pts = blobs(
        5,
        &[
            [-60_000.0, -40_000.0, -30_000.0],
            [60_000.0, 40_000.0, 30_000.0],
            [0.0, 0.0, 0.0],
            [60_000.0, -40_000.0, 0.0],
        ],
        120,
    );
    for (r, nr) in [(0.3, 2), (0.3, 4), (0.5, 8)] {
        check("wide keys", &pts, r, nr);
    }
}

#[test]
fn clouds_a_kilometre_wide_find_columns_by_cursor() {
    // Blobs a kilometre apart in x and y: more column keys than the occupancy bitmap takes,
    // but compact cell keys, so the columns around a column come from the sorted-key cursors
    // (crates/lidartrack-core/src/detect/rbnn/mod.rs checks which path runs).
    let pts = blobs(
        11,
        &[
            [0.0, 0.0, 0.0],
            [1000.0, 1000.0, 0.0],
            [1000.0, 0.0, 0.0],
            [-3.0, 999.0, 0.0],
        ],
        150,
    );
    for (r, nr) in [(0.3, 2), (0.3, 4), (0.5, 8)] {
        check("cursor columns", &pts, r, nr);
    }
}

#[test]
fn points_beyond_the_grid_s_reach_are_noise() {
    // Beyond about 6·10⁵·r from the origin on some axis (1.8·10⁵ m at r = 0.3 m) a point takes
    // no part, even among its own duplicates; just inside, duplicates form a cluster.
    let mut pts = blobs(3, &[[0.0, 0.0, 0.0]], 100);
    let far = pts.len();
    pts.extend([[1.0e6f32, 0.0, 0.0]; 10]);
    pts.extend([[0.0f32, -3.0e5, 2.0]; 10]);
    let inside = pts.len();
    pts.extend([[1.7e5f32, 0.0, 0.0]; 10]);
    for nr in [0, 4] {
        check("beyond reach", &pts, 0.3, nr);
    }
    let mut rb = Rbnn::new();
    let c = rb.cluster(&pts, 0.3, 4, BorderRule::Dbscan);
    assert!(c.labels[far..inside].iter().all(|&l| l == -1));
    assert!(c.labels[inside..].iter().all(|&l| l >= 0));
}

#[test]
fn border_points_take_the_nearest_kept_neighbour_smallest_index_first() {
    // r = 0.25, N_r = 3, points on a 0.25 grid in the plane z = 0, so neighbours are the axis
    // neighbours exactly r away. Two plus-shaped groups mirrored about the origin; in each only
    // the two points on the x axis nearest the origin are kept (4 neighbours each; the others
    // have at most 2). The point at the origin is noise with two kept neighbours at exactly r
    // in different clusters: the tie goes to the one with the smaller input index (index 1,
    // cluster 1), not to the smaller cluster id (0, which holds index 0).
    let group = |s: f32| -> Vec<[f32; 3]> {
        [
            (-0.5, 0.0),   // kept: its cluster's smallest index
            (-0.25, 0.0),  // kept, next to the origin
            (-0.25, 0.25), // the rest: noise next to a kept point
            (-0.25, -0.25),
            (-0.75, 0.0),
            (-0.5, 0.25),
            (-0.5, -0.25),
        ]
        .iter()
        .map(|&(x, y)| [s * x, y, 0.0])
        .collect()
    };
    let (left, right) = (group(1.0), group(-1.0));
    // Input: left[0], right[1], left[1], origin, then the rest of each group.
    let mut pts = vec![left[0], right[1], left[1], [0.0, 0.0, 0.0]];
    pts.extend(&left[2..]);
    pts.extend(&right[2..]);
    pts.push(right[0]);
    let mut none = vec![0, 1, 0, -1];
    none.extend([-1; 10]);
    none.push(1);
    let mut dbscan = vec![0, 1, 0, 1];
    dbscan.extend([0; 5]);
    dbscan.extend([1; 5]);
    dbscan.push(1);
    let mut rb = Rbnn::new();
    for (border, want) in [(BorderRule::None, none), (BorderRule::Dbscan, dbscan)] {
        let r = reference::cluster(&pts, 0.25, 3, border);
        assert_eq!(r.labels, want, "reference {border:?}");
        assert_same(
            rb.cluster(&pts, 0.25, 3, border),
            &r,
            &format!("{border:?}"),
        );
    }
}

#[test]
fn real_scans_match_the_reference() {
    // Every point of a real HDL-32E scan and of a KITTI (HDL-64E) scan, ground included, at the
    // default parameters.
    let test = "real_scans_match_the_reference";
    let cfg = DetectionConfig::default();
    let mut rb = Rbnn::new();
    for (rel, sensor) in [
        ("pcd/hdl32e/251370668.pcd", SensorModel::Hdl32e),
        ("pcd/kitti-drive/0000000000.pcd", SensorModel::Hdl64e),
    ] {
        let Some(path) = testing::data_file(test, rel) else {
            return;
        };
        let scan = read_scan_file(&path, sensor).unwrap().scan;
        let pts: Vec<[f32; 3]> = scan.points.iter().map(|p| [p.x, p.y, p.z]).collect();
        for border in [BorderRule::None, BorderRule::Dbscan] {
            let want = reference::cluster(&pts, cfg.radius_m, cfg.min_neighbours, border);
            let got = rb.cluster(&pts, cfg.radius_m, cfg.min_neighbours, border);
            assert_same(got, &want, &format!("{rel} {border:?}"));
            assert!(
                want.num_clusters > 10,
                "{rel}: {} clusters",
                want.num_clusters
            );
        }
    }
}
