//! Ring (laser index) inference for clouds that arrive without a ring field (PCD x y z
//! intensity, KITTI `.bin`): points in, each point's `ring` set (0 = the lowest beam).
//!
//! Two ways, tried in this order:
//!
//! 1. **Point order (HDL-64E, KITTI).** KITTI stores a scan laser by laser, top laser first, and
//!    each laser's returns in the order of its sweep: azimuth (counter-clockwise from +x, in
//!    `[0, 2π)`) rising from the front (0) round to the front again. A new laser therefore
//!    begins wherever the azimuth falls back by more than [`RUN_DROP_DEG`]; inside one laser it
//!    never falls by more than 0.015° (motion-compensation jitter, measured on all 176 KITTI
//!    scans in the shared data). Cropping a scan (the shared sequence keeps only x > 0) keeps the
//!    order, so the rule holds for the front half too. The runs are accepted only if they look
//!    like 64 lasers, top first: at least [`MIN_RUNS`] and at most 64 runs of
//!    [`MIN_RUN_POINTS`] points or more (smaller runs are stray points, e.g. a `(0, 0, 0)` pad
//!    point at the end of the KITTI drive's PCDs, and join the run before them), and each run's
//!    mean elevation lies near the measured elevation of the laser it is given (mean deviation
//!    at most [`MAX_MEAN_DEVIATION_DEG`], every run within [`MAX_RUN_DEVIATION_DEG`]). Then run
//!    `k` is ring `63 − k`, exactly the sensor's laser, which elevation cannot give (below).
//!    A truncated scan (the last of KITTI tracking sequence 0000 stops after 53 lasers) loses
//!    its lowest rings, not the numbering; a laser with no return at all would shift the rings
//!    below it by one (never seen in the 176 scans), which neither the layer count nor the
//!    ground order notices.
//! 2. **Elevation (every model, and HDL-64E clouds in another order).** The elevation
//!    `atan2(z, √(x²+y²))` of every point is compared with the sensor's beam elevations and the
//!    nearest beam wins.
//!    - **HDL-32E**: 32 beams from −30.67° to +10.67° in steps of 4/3° (the sensor manual's
//!      table; the beams have no vertical offset, so elevation recovers the ring exactly up to
//!      range noise).
//!    - **HDL-64E (KITTI)**: [`HDL64E_KITTI_ELEVATIONS_DEG`], each laser's elevation as it shows
//!      in KITTI's clouds (the median over the 22 KITTI drive scans of each point-order run's
//!      mean elevation). The nominal two-block table (+2.0° … −8.33° in 1/3° steps, −8.83° …
//!      −24.33° in 1/2° steps) lies 0.6–0.9° below what KITTI's scans show, one to two beams,
//!      so it left ring 0 empty and gave 4 % of the points their laser; the measured table gives
//!      96 % of the lower block's points their laser but only 9 % of the upper block's, whose
//!      returns spread over about 1° per laser (vertical offsets and motion compensation) while
//!      the beams are 1/3° apart (figures: `docs/evaluation.md, "KITTI tracking 0000: the seed method on raw scans"`).
//!    - **VLP-16**: −15° … +15° in 2° steps. **VLP-32C**: the manual's 32 uneven angles.
//! 3. **From the scan alone (`unknown`, `--sensor auto`: Hesai, Ouster, Robosense, a PCD of
//!    another driver).** No beam table: first the point order as in 1, accepted when it has
//!    between [`MIN_UNTABLED_RUNS`] and 128 laser runs whose mean elevations fall (top laser
//!    first) or rise (bottom first) from run to run, but for at most one run in ten, over at
//!    least [`MIN_UNTABLED_SPAN_DEG`]; else the elevations themselves, clustered: sorted, the
//!    clusters are separated by gaps wider than [`CLUSTER_GAP_DEG`] (a beam's returns share one
//!    ray angle, so they lie within a few hundredths of a degree of each other when the laser
//!    has no vertical offset), clusters with too few points join their neighbour, and each
//!    cluster's mean is a beam of a table made for this scan ([`RingSource::Clusters`]). Only
//!    returns farther than [`CLUSTER_MIN_RANGE_M`] are clustered: near ones show a laser's
//!    vertical offset as elevation.

use crate::types::{Point, SensorModel};

/// Each HDL-64E laser's elevation in KITTI's clouds, degrees, ascending (index = ring): for
/// every one of the 22 KITTI drive scans (`pcd/kitti-drive/`, not the tracking sequence) the
/// mean elevation of each point-order run, then the median over the scans, rounded to 0.01°.
/// Lower block (rings 0–31) about 0.5° apart, upper block (32–63) about 1/3°.
pub const HDL64E_KITTI_ELEVATIONS_DEG: [f64; 64] = [
    -23.65, -23.13, -22.63, -22.02, -21.58, -21.18, -20.68, -20.09, -19.56, -19.03, -18.57, -18.15,
    -17.65, -17.18, -16.6, -16.1, -15.48, -15.11, -14.61, -14.17, -13.58, -13.08, -12.52, -12.1,
    -11.65, -11.21, -10.72, -10.13, -9.64, -9.22, -8.75, -8.21, -7.53, -7.14, -6.96, -6.58, -6.2,
    -5.87, -5.61, -5.29, -4.88, -4.59, -4.26, -3.91, -3.6, -3.23, -2.96, -2.58, -2.27, -1.92, -1.6,
    -1.27, -0.89, -0.56, -0.27, 0.13, 0.45, 0.81, 1.08, 1.49, 1.76, 2.21, 2.47, 2.84,
];

/// A fall of the azimuth by more than this starts a new laser's run, degrees. Real laser
/// boundaries in KITTI's scans fall by 300° or more, the jitter inside a laser by at most
/// 0.015°.
pub const RUN_DROP_DEG: f32 = 5.0;
/// Runs with fewer points than this are stray points, not a laser; they join the run before.
pub const MIN_RUN_POINTS: u32 = 8;
/// Fewest laser runs for the point order to be trusted (a firing-order or sorted cloud has far
/// fewer or far more).
pub const MIN_RUNS: usize = 32;
/// Largest mean |run elevation − its laser's elevation| accepted, degrees (KITTI's scans:
/// median 0.13°, worst 0.54°; a bottom-first or interleaved order: 6–13°).
pub const MAX_MEAN_DEVIATION_DEG: f64 = 1.0;
/// Largest |run elevation − its laser's elevation| of any one run accepted, degrees (KITTI's
/// scans: worst 0.95°).
pub const MAX_RUN_DEVIATION_DEG: f64 = 2.0;
/// Returns closer to the sensor's axis than this (horizontally) have no usable azimuth and
/// start no run, metres.
const MIN_AZIMUTH_RANGE_M: f32 = 0.1;

/// Fewest laser runs the point order of an unknown sensor must show (way 3).
pub const MIN_UNTABLED_RUNS: usize = 8;
/// Least elevation span of those runs, degrees.
pub const MIN_UNTABLED_SPAN_DEG: f64 = 5.0;
/// Elevation gap that separates two beams of an unknown sensor, degrees (the tightest beam
/// spacing of a common sensor: a VLP-32C's 0.33°).
pub const CLUSTER_GAP_DEG: f64 = 0.15;
/// Returns nearer than this (horizontally) are not clustered, metres.
pub const CLUSTER_MIN_RANGE_M: f32 = 3.0;
/// Fewest clusters (beams) accepted for an unknown sensor.
pub const MIN_CLUSTERS: usize = 4;

/// How [`infer_rings_how`] set the rings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RingSource {
    /// From the order of the points (KITTI's laser-by-laser layout), with the number of laser
    /// runs found.
    PointOrder {
        /// Laser runs found (64 for a whole KITTI scan).
        runs: usize,
    },
    /// From each point's elevation and the beam table.
    Elevation,
    /// An unknown sensor: from the elevations' clusters (way 3).
    Clusters {
        /// Beams found.
        rings: usize,
        /// The lowest beam's elevation, degrees.
        lowest_deg: f64,
        /// The highest beam's elevation, degrees.
        highest_deg: f64,
    },
}

impl std::fmt::Display for RingSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RingSource::PointOrder { runs } => write!(f, "{runs} lasers from the point order"),
            RingSource::Elevation => f.write_str("the sensor's beam table"),
            RingSource::Clusters {
                rings,
                lowest_deg,
                highest_deg,
            } => write!(
                f,
                "{rings} beams found in the points' elevations, {lowest_deg:.2}° to {highest_deg:.2}°"
            ),
        }
    }
}

/// Beam elevations of `model`, degrees, ascending (index = ring), or `None`. For the HDL-64E,
/// the elevations measured in KITTI's clouds ([`HDL64E_KITTI_ELEVATIONS_DEG`]).
pub fn beam_elevations_deg(model: SensorModel) -> Option<Vec<f64>> {
    match model {
        SensorModel::Hdl32e => Some((0..32).map(|i| -30.67 + i as f64 * 4.0 / 3.0).collect()),
        SensorModel::Hdl64e => Some(HDL64E_KITTI_ELEVATIONS_DEG.to_vec()),
        SensorModel::Vlp16 => Some((0..16).map(|i| -15.0 + 2.0 * i as f64).collect()),
        SensorModel::Vlp32c => {
            let mut v = vec![
                -25.0, -15.639, -11.31, -8.843, -7.254, -6.148, -5.333, -4.667, -4.0, -3.667,
                -3.333, -3.0, -2.667, -2.333, -2.0, -1.667, -1.333, -1.0, -0.667, -0.333, 0.0,
                0.333, 0.667, 1.0, 1.333, 1.667, 2.333, 3.333, 4.667, 7.0, 10.333, 15.0,
            ];
            v.sort_by(f64::total_cmp);
            Some(v)
        }
        SensorModel::Unknown => None,
    }
}

/// Sets every point's `ring` (see the module docs). Returns false (and changes nothing) when
/// the rings cannot be found: an unknown sensor whose scan shows neither a laser order nor
/// beams.
pub fn infer_rings(points: &mut [Point], model: SensorModel) -> bool {
    infer_rings_how(points, model).is_some()
}

/// As [`infer_rings`], and says how: from the point order (HDL-64E clouds in KITTI's layout,
/// or an unknown sensor's), the beam table, or the elevations' clusters (unknown sensors);
/// `None` when nothing worked (nothing changed).
pub fn infer_rings_how(points: &mut [Point], model: SensorModel) -> Option<RingSource> {
    if model == SensorModel::Unknown {
        return rings_from_scan_alone(points);
    }
    if model == SensorModel::Hdl64e {
        if let Some(runs) = rings_from_point_order(points, &HDL64E_KITTI_ELEVATIONS_DEG) {
            return Some(RingSource::PointOrder { runs });
        }
    }
    let table = beam_elevations_deg(model)?;
    rings_from_elevation(points, &table);
    Some(RingSource::Elevation)
}

/// Sets every point's ring to the nearest beam of `table_deg` (ascending) by elevation.
fn rings_from_elevation(points: &mut [Point], table_deg: &[f64]) {
    let table_rad: Vec<f32> = table_deg.iter().map(|d| d.to_radians() as f32).collect();
    // Midpoints between neighbouring beams; the ring is the number of midpoints below.
    let mids: Vec<f32> = table_rad.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
    for p in points.iter_mut() {
        let e = p.elevation_rad();
        p.ring = mids.partition_point(|&m| m < e) as u16;
    }
}

/// One raw run of the point order: its points with a usable azimuth and the sum of their
/// elevation tangents.
#[derive(Debug, Clone, Copy, Default)]
struct Run {
    points: u32,
    tan_sum: f64,
}

/// Most raw runs looked at (twice the lasers: stray runs included); a cloud with more is not in
/// laser order.
const MAX_RAW_RUNS: usize = 128;

/// Walks the points in order and calls `f(raw run index, point)` for each; the run index rises
/// where the azimuth falls back by more than [`RUN_DROP_DEG`] (points without a usable azimuth
/// stay in the current run). Stops early, returning `None`, at [`MAX_RAW_RUNS`] runs; else
/// returns the number of raw runs.
fn walk_runs(points: &mut [Point], mut f: impl FnMut(usize, &mut Point)) -> Option<usize> {
    let drop = RUN_DROP_DEG.to_radians();
    let min_r2 = MIN_AZIMUTH_RANGE_M * MIN_AZIMUTH_RANGE_M;
    let mut run = 0usize;
    let mut last_az: Option<f32> = None;
    for p in points.iter_mut() {
        if p.x * p.x + p.y * p.y >= min_r2 {
            if last_az.is_some_and(|a| p.azimuth_rad < a - drop) {
                run += 1;
                if run >= MAX_RAW_RUNS {
                    return None;
                }
            }
            last_az = Some(p.azimuth_rad);
        }
        f(run, p);
    }
    Some(run + 1)
}

/// Rings from KITTI's laser-by-laser order (module docs, way 1) against the lasers' elevations
/// `table_deg` (ascending, index = ring). Returns the number of laser runs, or `None` (points
/// unchanged) when the order does not look like one run per laser, top laser first.
/// Two passes over the points, no allocation.
fn rings_from_point_order(points: &mut [Point], table_deg: &[f64]) -> Option<usize> {
    let lasers = table_deg.len();
    if points.is_empty() || lasers == 0 || lasers > MAX_RAW_RUNS {
        return None;
    }
    let min_r2 = MIN_AZIMUTH_RANGE_M * MIN_AZIMUTH_RANGE_M;
    let mut runs = [Run::default(); MAX_RAW_RUNS];
    let raw = walk_runs(points, |r, p| {
        let rho2 = p.x * p.x + p.y * p.y;
        if rho2 >= min_r2 {
            runs[r].points += 1;
            runs[r].tan_sum += f64::from(p.z) / f64::from(rho2.sqrt());
        }
    })?;
    // Each raw run's ring: the laser runs (enough points) count down from the top laser; a
    // stray run takes the ring of the laser run before it (the first laser run's, if first).
    let mut ring_of = [0u16; MAX_RAW_RUNS];
    let mut laser_runs = 0usize;
    let (mut dev_sum, mut dev_max) = (0.0f64, 0.0f64);
    for (r, run) in runs[..raw].iter().enumerate() {
        if run.points < MIN_RUN_POINTS {
            continue;
        }
        if laser_runs == lasers {
            return None;
        }
        let ring = lasers - 1 - laser_runs;
        let elevation_deg = (run.tan_sum / f64::from(run.points)).atan().to_degrees();
        let dev = (elevation_deg - table_deg[ring]).abs();
        dev_sum += dev;
        dev_max = dev_max.max(dev);
        // Stray runs before the first laser run take its ring; those after a laser run take
        // that run's (below).
        ring_of[r] = ring as u16;
        if laser_runs == 0 {
            ring_of[..r].fill(ring as u16);
        }
        laser_runs += 1;
    }
    if laser_runs < MIN_RUNS.min(lasers)
        || dev_sum / laser_runs as f64 > MAX_MEAN_DEVIATION_DEG
        || dev_max > MAX_RUN_DEVIATION_DEG
    {
        return None;
    }
    for r in 1..raw {
        if runs[r].points < MIN_RUN_POINTS {
            ring_of[r] = ring_of[r - 1];
        }
    }
    walk_runs(points, |r, p| p.ring = ring_of[r])?;
    Some(laser_runs)
}

/// Way 3 of the module docs: the rings of a scan of an unknown sensor.
fn rings_from_scan_alone(points: &mut [Point]) -> Option<RingSource> {
    if let Some(runs) = rings_from_untabled_order(points) {
        return Some(RingSource::PointOrder { runs });
    }
    let table = elevation_clusters_deg(points)?;
    rings_from_elevation(points, &table);
    Some(RingSource::Clusters {
        rings: table.len(),
        lowest_deg: table[0],
        highest_deg: table[table.len() - 1],
    })
}

/// The point order of an unknown sensor (way 3): laser runs whose mean elevations fall (or
/// rise) monotonically but for one run in ten. Returns the number of runs; `None` (points
/// unchanged) otherwise.
fn rings_from_untabled_order(points: &mut [Point]) -> Option<usize> {
    let min_r2 = MIN_AZIMUTH_RANGE_M * MIN_AZIMUTH_RANGE_M;
    let mut runs = [Run::default(); MAX_RAW_RUNS];
    let raw = walk_runs(points, |r, p| {
        let rho2 = p.x * p.x + p.y * p.y;
        if rho2 >= min_r2 {
            runs[r].points += 1;
            runs[r].tan_sum += f64::from(p.z) / f64::from(rho2.sqrt());
        }
    })?;
    let laser: Vec<(usize, f64)> = runs[..raw]
        .iter()
        .enumerate()
        .filter(|(_, r)| r.points >= MIN_RUN_POINTS)
        .map(|(i, r)| (i, (r.tan_sum / f64::from(r.points)).atan().to_degrees()))
        .collect();
    let n = laser.len();
    if n < MIN_UNTABLED_RUNS {
        return None;
    }
    let span = laser[0].1 - laser[n - 1].1;
    if span.abs() < MIN_UNTABLED_SPAN_DEG {
        return None;
    }
    let top_first = span > 0.0;
    let against = laser
        .windows(2)
        .filter(|w| (w[1].1 > w[0].1) == top_first)
        .count();
    if against * 10 > n {
        return None;
    }
    let mut ring_of = [0u16; MAX_RAW_RUNS];
    let mut k = 0usize;
    for r in 0..raw {
        if k < n && laser[k].0 == r {
            let ring = if top_first { n - 1 - k } else { k };
            ring_of[r] = ring as u16;
            if k == 0 {
                ring_of[..r].fill(ring as u16);
            }
            k += 1;
        } else if r > 0 {
            ring_of[r] = ring_of[r - 1];
        }
    }
    walk_runs(points, |r, p| p.ring = ring_of[r])?;
    Some(n)
}

/// The beams of an unknown sensor from the elevations of one scan (way 3), degrees ascending;
/// `None` with fewer than [`MIN_CLUSTERS`] beams.
pub fn elevation_clusters_deg(points: &[Point]) -> Option<Vec<f64>> {
    let min_r2 = CLUSTER_MIN_RANGE_M * CLUSTER_MIN_RANGE_M;
    let mut e: Vec<f32> = points
        .iter()
        .filter(|p| p.x * p.x + p.y * p.y >= min_r2 && p.z.is_finite())
        .map(|p| p.elevation_rad().to_degrees())
        .filter(|e| e.is_finite())
        .collect();
    if e.len() < 100 {
        return None;
    }
    e.sort_unstable_by(f32::total_cmp);
    // Clusters: runs of sorted elevations without a gap wider than CLUSTER_GAP_DEG.
    let mut clusters: Vec<(f64, usize)> = Vec::new(); // (sum, count)
    let mut sum = f64::from(e[0]);
    let mut count = 1usize;
    for w in e.windows(2) {
        if f64::from(w[1] - w[0]) > CLUSTER_GAP_DEG {
            clusters.push((sum, count));
            sum = 0.0;
            count = 0;
        }
        sum += f64::from(w[1]);
        count += 1;
    }
    clusters.push((sum, count));
    // A cluster with far fewer points than a beam has (stray returns between two beams) joins
    // the nearer neighbour.
    let typical = {
        let mut c: Vec<usize> = clusters.iter().map(|c| c.1).collect();
        c.sort_unstable();
        c[c.len() / 2]
    };
    let small = |c: &(f64, usize)| c.1 * 20 < typical;
    let mut i = 0;
    while i < clusters.len() && clusters.len() > 1 {
        if !small(&clusters[i]) {
            i += 1;
            continue;
        }
        let mean = |c: &(f64, usize)| c.0 / c.1 as f64;
        let here = mean(&clusters[i]);
        let to = match (i.checked_sub(1), clusters.get(i + 1)) {
            (Some(l), Some(r)) => {
                if here - mean(&clusters[l]) <= mean(r) - here {
                    l
                } else {
                    i + 1
                }
            }
            (Some(l), None) => l,
            (None, _) => i + 1,
        };
        let c = clusters.remove(i);
        let to = if to > i { to - 1 } else { to };
        clusters[to].0 += c.0;
        clusters[to].1 += c.1;
        i = i.min(to);
    }
    let table: Vec<f64> = clusters.iter().map(|c| c.0 / c.1 as f64).collect();
    (table.len() >= MIN_CLUSTERS && table.len() <= 256).then_some(table)
}

/// True when every point has ring 0, i.e. the cloud most likely came without rings.
pub fn rings_missing(points: &[Point]) -> bool {
    points.iter().all(|p| p.ring == 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hdl32e_beams_map_back_to_their_ring() {
        let table = beam_elevations_deg(SensorModel::Hdl32e).unwrap();
        assert_eq!(table.len(), 32);
        assert!((table[31] - 10.66333).abs() < 1e-3);
        let mut pts: Vec<Point> = table
            .iter()
            .map(|e| {
                let e = e.to_radians();
                // 20 m range, with 0.2° of error: still the same ring (beams are 1.33° apart).
                let e2 = e + 0.2f64.to_radians();
                Point::from_xyz((20.0 * e2.cos()) as f32, 0.0, (20.0 * e2.sin()) as f32, 0.0)
            })
            .collect();
        assert_eq!(
            infer_rings_how(&mut pts, SensorModel::Hdl32e),
            Some(RingSource::Elevation)
        );
        for (i, p) in pts.iter().enumerate() {
            assert_eq!(p.ring as usize, i);
        }
    }

    #[test]
    fn hdl64e_table_is_ascending_and_unknown_is_untouched() {
        let t = beam_elevations_deg(SensorModel::Hdl64e).unwrap();
        assert_eq!(t.len(), 64);
        assert!(t.windows(2).all(|w| w[0] < w[1]));
        // One point of an unknown sensor shows no beams: nothing is changed.
        let mut pts = vec![Point::from_xyz(1.0, 0.0, 0.5, 0.0)];
        pts[0].ring = 7;
        assert!(!infer_rings(&mut pts, SensorModel::Unknown));
        assert_eq!(pts[0].ring, 7);
    }

    /// A KITTI-like front-half scan: 64 lasers top first, each sweeping azimuth from 0 to
    /// 90° and then from 270° to 360°, `per_laser` returns each, elevations off the table by
    /// `offset_deg` plus an alternating `spread_deg` (the upper block's spread in KITTI).
    fn kitti_like(per_laser: usize, offset_deg: f64, spread_deg: f64) -> Vec<Point> {
        let mut pts = Vec::new();
        for ring in (0..64).rev() {
            for k in 0..per_laser {
                let phase = k as f64 / per_laser as f64 * 180.0;
                let az = if phase < 90.0 { phase } else { phase + 180.0 };
                let wobble = if k % 2 == 0 { spread_deg } else { -spread_deg };
                let el = (HDL64E_KITTI_ELEVATIONS_DEG[ring] + offset_deg + wobble).to_radians();
                let (rho, az) = (15.0, az.to_radians());
                let z = rho * el.tan();
                pts.push(Point::from_xyz(
                    (rho * az.cos()) as f32,
                    (rho * az.sin()) as f32,
                    z as f32,
                    0.0,
                ));
            }
        }
        pts
    }

    #[test]
    fn hdl64e_rings_come_from_the_point_order_where_elevation_cannot_tell() {
        // Returns spread ±0.4° about their laser's elevation, more than the upper block's
        // beam spacing: elevation misplaces many, the order none.
        let mut pts = kitti_like(200, 0.2, 0.4);
        let truth: Vec<u16> = (0..64u16).rev().flat_map(|r| [r; 200]).collect();
        let mut by_elevation = pts.clone();
        rings_from_elevation(&mut by_elevation, &HDL64E_KITTI_ELEVATIONS_DEG);
        let wrong = by_elevation
            .iter()
            .zip(&truth)
            .filter(|(p, t)| p.ring != **t)
            .count();
        assert!(wrong > 1000, "{wrong}");
        assert_eq!(
            infer_rings_how(&mut pts, SensorModel::Hdl64e),
            Some(RingSource::PointOrder { runs: 64 })
        );
        assert!(pts.iter().zip(&truth).all(|(p, t)| p.ring == *t));
    }

    #[test]
    fn stray_points_truncated_scans_and_points_on_the_axis_keep_the_numbering() {
        let mut pts = kitti_like(50, 0.0, 0.0);
        // A pad point at the origin after the last laser, and one stray return at azimuth 0
        // (a run of its own), as in KITTI's files: both join the lowest laser.
        pts.push(Point::from_xyz(12.3, 0.0, -5.6, 0.0));
        pts.push(Point::from_xyz(0.0, 0.0, 0.0, 0.0));
        assert_eq!(
            rings_from_point_order(&mut pts, &HDL64E_KITTI_ELEVATIONS_DEG),
            Some(64)
        );
        assert_eq!(pts[63 * 50].ring, 0);
        assert!(pts[64 * 50..].iter().all(|p| p.ring == 0));
        // A scan cut after 40 lasers: the top 40 rings, numbered from the top.
        let mut cut = kitti_like(50, 0.0, 0.0);
        cut.truncate(40 * 50);
        assert_eq!(
            rings_from_point_order(&mut cut, &HDL64E_KITTI_ELEVATIONS_DEG),
            Some(40)
        );
        assert_eq!((cut[0].ring, cut[40 * 50 - 1].ring), (63, 24));
    }

    #[test]
    fn other_orders_fall_back_to_elevation() {
        let base = kitti_like(50, 0.0, 0.0);
        // Bottom laser first: 64 runs, but their elevations contradict the numbering.
        let mut reversed_lasers: Vec<Point> = base.chunks(50).rev().flatten().copied().collect();
        assert_eq!(
            rings_from_point_order(&mut reversed_lasers, &HDL64E_KITTI_ELEVATIONS_DEG),
            None
        );
        assert!(reversed_lasers.iter().all(|p| p.ring == 0));
        assert_eq!(
            infer_rings_how(&mut reversed_lasers, SensorModel::Hdl64e),
            Some(RingSource::Elevation)
        );
        assert_eq!(
            (reversed_lasers[0].ring, reversed_lasers[3199].ring),
            (0, 63)
        );
        // Firing order (all lasers at one azimuth, then the next azimuth): one run.
        let mut firing: Vec<Point> = (0..50)
            .flat_map(|k| base.iter().skip(k).step_by(50).copied())
            .collect();
        assert_eq!(
            rings_from_point_order(&mut firing, &HDL64E_KITTI_ELEVATIONS_DEG),
            None
        );
        // Every point reversed: each run mixes two lasers' halves, bottom lasers first.
        let mut backwards: Vec<Point> = base.iter().rev().copied().collect();
        assert_eq!(
            rings_from_point_order(&mut backwards, &HDL64E_KITTI_ELEVATIONS_DEG),
            None
        );
    }

    #[test]
    fn an_unknown_sensor_gets_its_rings_from_the_order_or_the_elevations() {
        // KITTI's layout without the table: the same 64 runs, top laser first.
        let mut pts = kitti_like(200, 0.2, 0.4);
        let truth: Vec<u16> = (0..64u16).rev().flat_map(|r| [r; 200]).collect();
        assert_eq!(
            infer_rings_how(&mut pts, SensorModel::Unknown),
            Some(RingSource::PointOrder { runs: 64 })
        );
        assert!(pts.iter().zip(&truth).all(|(p, t)| p.ring == *t));
        // Bottom laser first is an order too.
        let mut up: Vec<Point> = kitti_like(50, 0.0, 0.0)
            .chunks(50)
            .rev()
            .flatten()
            .copied()
            .collect();
        assert_eq!(
            infer_rings_how(&mut up, SensorModel::Unknown),
            Some(RingSource::PointOrder { runs: 64 })
        );
        assert_eq!((up[0].ring, up[up.len() - 1].ring), (0, 63));
        // Firing order (no laser runs): 16 beams 2° apart, clustered; stray returns between
        // beams do not make beams of their own.
        let mut firing = Vec::new();
        for k in 0..400 {
            let az = (k as f64 * 0.9).to_radians();
            for ring in 0..16 {
                let el = (-15.0 + 2.0 * ring as f64).to_radians();
                let r = 8.0 + (k % 7) as f64;
                let mut p = Point::from_xyz(
                    (r * el.cos() * az.cos()) as f32,
                    (r * el.cos() * az.sin()) as f32,
                    (r * el.sin()) as f32,
                    0.0,
                );
                p.ring = 0;
                firing.push(p);
            }
        }
        firing.push(Point::from_xyz(10.0, 0.0, 10.0 * 0.01f32.tan(), 0.0));
        let got = infer_rings_how(&mut firing, SensorModel::Unknown);
        assert!(
            matches!(got, Some(RingSource::Clusters { rings: 16, .. })),
            "{got:?}"
        );
        for (i, p) in firing.iter().take(16 * 400).enumerate() {
            assert_eq!(p.ring as usize, i % 16);
        }
    }
}
