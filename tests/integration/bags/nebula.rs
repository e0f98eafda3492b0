//! Point-by-point check of the Velodyne decoder on the real ROS 2 bags against the clouds Nebula
//! (Autoware's driver) decoded from the same packets (`.pcd` beside each bag).
//!
//! Frames: Nebula's test feeds the packets one by one and saves the cloud that completes while
//! the bag's last message is processed, cut at scan phase 0°; it keeps ranges 0.3–300 m and
//! azimuths 0°–359°. We decode every packet of the bag (cut at 0° too) and, for each Nebula point,
//! search the nearest of all our points (hash grid, exact nearest within the search radius). The
//! scan most Nebula points fall into is "the same frame"; its points are then matched back.
//! Dual return (VLP-16): both of Nebula's returns are points of ours (it may drop a second return
//! that repeats the first; the nearest-neighbour match is indifferent to such duplicates).

use std::collections::HashMap;
use std::path::Path;

use crate::common as testing;
use lidartrack::formats::rosbag::Bag;
use lidartrack::sensor::velodyne::DecodeOptions;
use lidartrack::source::ScanSource;
use lidartrack::types::Scan;

/// Tolerance of the match, metres: both decoders use the same calibration, so points should
/// agree to float rounding; 1 cm leaves room for a different azimuth interpolation.
const TOL_M: f64 = 0.01;

/// Reads x, y, z of a binary PCD (the header, then POINTS fixed-size records).
fn read_pcd_xyz(path: &Path) -> Vec<[f32; 3]> {
    let bytes = std::fs::read(path).unwrap();
    let mut pos = 0;
    let mut fields = Vec::new();
    let mut sizes = Vec::new();
    let mut counts = Vec::new();
    let mut points = 0usize;
    loop {
        let end = pos + bytes[pos..].iter().position(|&b| b == b'\n').unwrap();
        let line = std::str::from_utf8(&bytes[pos..end])
            .unwrap()
            .trim()
            .to_string();
        pos = end + 1;
        let mut it = line.split_whitespace();
        match it.next() {
            Some("FIELDS") => fields = it.map(String::from).collect(),
            Some("SIZE") => sizes = it.map(|s| s.parse::<usize>().unwrap()).collect(),
            Some("COUNT") => counts = it.map(|s| s.parse::<usize>().unwrap()).collect(),
            Some("POINTS") => points = it.next().unwrap().parse().unwrap(),
            Some("DATA") => {
                assert_eq!(it.next(), Some("binary"));
                break;
            }
            _ => {}
        }
    }
    if counts.is_empty() {
        counts = vec![1; sizes.len()];
    }
    let offsets: Vec<usize> = sizes
        .iter()
        .zip(&counts)
        .scan(0, |acc, (s, c)| {
            let o = *acc;
            *acc += s * c;
            Some(o)
        })
        .collect();
    let record: usize = sizes.iter().zip(&counts).map(|(s, c)| s * c).sum();
    let off = |name: &str| offsets[fields.iter().position(|f| f == name).unwrap()];
    let (ox, oy, oz) = (off("x"), off("y"), off("z"));
    let f = |b: &[u8], o: usize| f32::from_le_bytes(b[o..o + 4].try_into().unwrap());
    (0..points)
        .map(|i| {
            let r = &bytes[pos + i * record..pos + (i + 1) * record];
            [f(r, ox), f(r, oy), f(r, oz)]
        })
        .collect()
}

struct Grid {
    cell: f64,
    map: HashMap<(i64, i64, i64), Vec<(usize, usize)>>,
}

impl Grid {
    fn key(&self, p: [f32; 3]) -> (i64, i64, i64) {
        let k = |v: f32| (v as f64 / self.cell).floor() as i64;
        (k(p[0]), k(p[1]), k(p[2]))
    }

    fn new(cell: f64, scans: &[Vec<[f32; 3]>]) -> Self {
        let mut g = Grid {
            cell,
            map: HashMap::new(),
        };
        for (s, pts) in scans.iter().enumerate() {
            for (i, p) in pts.iter().enumerate() {
                let k = g.key(*p);
                g.map.entry(k).or_default().push((s, i));
            }
        }
        g
    }

    /// Nearest point within one cell (so exact for distances up to `cell`): (distance, scan).
    fn nearest(&self, scans: &[Vec<[f32; 3]>], p: [f32; 3]) -> Option<(f64, usize)> {
        let (kx, ky, kz) = self.key(p);
        let mut best: Option<(f64, usize)> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    for &(s, i) in self
                        .map
                        .get(&(kx + dx, ky + dy, kz + dz))
                        .into_iter()
                        .flatten()
                    {
                        let q = scans[s][i];
                        let d = ((p[0] - q[0]) as f64).powi(2)
                            + ((p[1] - q[1]) as f64).powi(2)
                            + ((p[2] - q[2]) as f64).powi(2);
                        if best.is_none_or(|b| d < b.0 * b.0) {
                            best = Some((d.sqrt(), s));
                        }
                    }
                }
            }
        }
        best
    }
}

/// What a comparison must show.
struct Expect {
    /// Fraction of Nebula's points with one of ours within [`TOL_M`].
    min_match: f64,
    /// Largest allowed median nearest-neighbour distance, metres.
    max_median_m: f64,
    /// Whether Nebula's frame must coincide with one of our scans (same cut).
    same_frame: bool,
}

fn compare(test: &str, bag_rel: &str, pcd_rel: &str, topic: &str, want: Expect) {
    let min_match = want.min_match;
    let (Some(bag_dir), Some(pcd)) = (
        testing::data_file(test, bag_rel),
        testing::data_file(test, pcd_rel),
    ) else {
        return;
    };
    let nebula = read_pcd_xyz(&pcd);
    let bag = Bag::open(&bag_dir).unwrap();
    let mut src = bag
        .velodyne_source(topic, DecodeOptions::default())
        .unwrap();
    let mut scans: Vec<Scan> = Vec::new();
    while let Some(s) = src.next_scan() {
        scans.push(s.unwrap());
    }
    let ours: Vec<Vec<[f32; 3]>> = scans
        .iter()
        .map(|s| {
            s.points
                .iter()
                .filter(|p| p.range_m >= 0.3)
                .map(|p| [p.x, p.y, p.z])
                .collect()
        })
        .collect();
    let grid = Grid::new(TOL_M, &ours);
    let mut per_scan = vec![0usize; ours.len()];
    let mut matched = 0;
    let mut dists = Vec::with_capacity(nebula.len());
    for p in &nebula {
        if let Some((d, s)) = grid.nearest(&ours, *p) {
            if d <= TOL_M {
                matched += 1;
                per_scan[s] += 1;
                dists.push(d);
            }
        }
    }
    dists.sort_by(f64::total_cmp);
    // Quantiles over all Nebula points (unmatched ones count as beyond the tolerance).
    let q = |f: f64| {
        dists
            .get((nebula.len() as f64 * f) as usize)
            .copied()
            .unwrap_or(f64::INFINITY)
    };
    let (median, p90) = (q(0.5), q(0.9));
    let frame = (0..ours.len()).max_by_key(|&s| per_scan[s]).unwrap();
    let frac = matched as f64 / nebula.len() as f64;
    // The way back: how many of our points in that frame have a Nebula point within TOL_M.
    let neb_grid = Grid::new(TOL_M, std::slice::from_ref(&nebula));
    let back = ours[frame]
        .iter()
        .filter(|p| {
            neb_grid
                .nearest(std::slice::from_ref(&nebula), **p)
                .is_some_and(|(d, _)| d <= TOL_M)
        })
        .count();
    let back_frac = back as f64 / ours[frame].len() as f64;
    eprintln!(
        "{test}: Nebula {} points, {:.4} within {TOL_M} m of ours (median {median:.2e} m, 90% {p90:.2e} m), {:.4} of them in our scan {frame} of {} ({} points, partial {}); of that scan {:.4} have a Nebula point within {TOL_M} m; per scan {per_scan:?}",
        nebula.len(),
        frac,
        per_scan[frame] as f64 / matched.max(1) as f64,
        ours.len(),
        ours[frame].len(),
        scans[frame].partial,
        back_frac
    );
    assert!(
        frac >= min_match,
        "{test}: only {frac:.4} of Nebula's points matched"
    );
    assert!(
        median <= want.max_median_m,
        "{test}: median distance {median:.2e} m"
    );
    if want.same_frame {
        // Static surroundings repeat in every revolution, so some nearest neighbours fall into
        // neighbouring scans; most must fall into one, of Nebula's size.
        assert!(
            per_scan[frame] as f64 >= 0.85 * matched as f64,
            "{test}: Nebula's frame spreads over our scans {per_scan:?}"
        );
        let rel = (ours[frame].len() as f64 / nebula.len() as f64 - 1.0).abs();
        assert!(
            rel < 0.01,
            "{test}: {} points against Nebula's {}",
            ours[frame].len(),
            nebula.len()
        );
        // Measured 0.948: our points near the cut (Nebula keeps azimuths 0°–359° only) and
        // second returns Nebula folds into one point have no partner.
        assert!(
            back_frac >= 0.94,
            "{test}: only {back_frac:.4} of our frame matched"
        );
    }
}

#[test]
fn vlp16_dual_return_matches_nebula() {
    compare(
        "vlp16_matches_nebula",
        "ros2bag/vlp16/1673400471837873222",
        "ros2bag/vlp16/1673400472138016708.pcd",
        "/velodyne_packets",
        // Measured: 0.977 within 1 cm, median 1.3e-7 m (identical), 90 % within 2.1 mm.
        Expect {
            min_match: 0.97,
            max_median_m: 1e-5,
            same_frame: true,
        },
    );
}

#[test]
fn vlp32c_strongest_matches_nebula() {
    compare(
        "vlp32c_matches_nebula",
        "ros2bag/vlp32/1713492677464078412",
        "ros2bag/vlp32/1713492677464078412.pcd",
        "/sensing/lidar/front/velodyne_packets",
        // Measured: 0.92 within 1 cm, median 3.2 mm: a systematic few-millimetre difference
        // (calibration or azimuth interpolation), and Nebula's cloud straddles two of our scans
        // (a different cut), so the frame is not asserted. Known gap, see docs/ros.md.
        Expect {
            min_match: 0.90,
            max_median_m: 0.005,
            same_frame: false,
        },
    );
}
