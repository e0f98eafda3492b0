//! Ground removal for spinning multi-beam sensors: a scan's points in (sensor frame, with rings),
//! a ground / not-ground flag per point out.
//!
//! Method: the ray-wise local-slope test of Autoware's `ray_ground_filter` /
//! `scan_ground_filter` (Tier IV, after Petrovskaya & Thrun's radial-slope idea), walked in beam
//! order like the column pass of Bogoslavskyi & Stachniss (2016/17):
//! 1. The horizontal plane is cut into azimuth sectors of `sector_deg`; each sector's points are
//!    ordered by ring (lowest beam first) and, within a ring, by horizontal range `ρ`. For the
//!    ground, beam order is range order; for an object, it is the order in which the beams climb
//!    up its face.
//! 2. A reference ground point `g = (ρ_g, z_g)` starts under the sensor at `(0, z₀)`, `z₀` the
//!    median height of the lowest ring's returns at 1–30 m (the ground under the sensor,
//!    estimated per scan so the mounting height need not be known; a tilted or sloped vehicle
//!    shifts all sectors alike). When the lowest ring sees objects beside the vehicle as much as
//!    the ground (its median more than [`Z0_SPLIT_M`] above its lower quartile: cars and walls
//!    closer than where the beam meets the road), the lower quartile stands in for the median.
//!    A ring counts as the lowest only with at least [`Z0_MIN_RETURNS`] returns: a few strays below the lowest beam that sees the ground (a
//!    ditch, a kerb drop, a stray reflection), to which a nominal beam table gives a ring of
//!    their own, would otherwise set the ground a metre too low and leave nearly every point
//!    standing.
//! 3. A point is ground when it rises above `g` by at most
//!    `height_tolerance_m + tan(max_slope_deg) · clamp(ρ − ρ_g, 0, slope_run_cap_m)`;
//!    points below `g` are ground too (dips, kerb drops, lower terrain). A ground point becomes
//!    the new `g`, so the reference follows slopes and uneven terrain while a face that climbs
//!    faster than `max_slope_deg` (a leg, a pole, a car's side) is left standing. The run cap
//!    stops a long gap behind an occluder from excusing a tall rise. With a *bounded descent*
//!    ([`GroundFilter::set_bounded_descent`], the HDL-64E's, [`bounded_descent_for`]) a ground
//!    point further below `g` than the same allowance does not become the new `g`: a reflection
//!    seen under the road must not pull the reference down and leave the road standing.
//!
//! What this keeps: a person's or pole's points from about `height_tolerance_m` plus one beam
//! step up; the lowest return on the object's foot, which lies within the tolerance of the ground
//! before it, counts as ground. Cost: one counting sort into (sector, ring) bins and a small sort
//! per bin (branch-free for the usual bins of up to four returns), O(n log(n/bins)); buffers are
//! reused across frames.

use crate::types::{Point, SensorModel};

/// Parameters of [`GroundFilter::classify`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundParams {
    /// Azimuth sector width, degrees; below [`MIN_SECTOR_DEG`] it counts as that.
    pub sector_deg: f64,
    /// Steepest ground slope followed between consecutive ground returns, degrees.
    pub max_slope_deg: f64,
    /// Height a return may rise above the reference ground point regardless of slope, metres.
    pub height_tolerance_m: f64,
    /// Longest horizontal run over which the slope allowance grows, metres.
    pub slope_run_cap_m: f64,
}

/// Narrowest azimuth sector, degrees: a Velodyne's azimuth step. It bounds the bin table
/// (36,000 sectors per ring) and lets a sector index fit 16 bits.
pub const MIN_SECTOR_DEG: f64 = 0.01;

#[derive(Debug, Clone, Copy)]
struct Entry {
    rho: f32,
    z: f32,
    idx: u32,
}

/// Reusable ground classifier.
#[derive(Debug, Default)]
pub struct GroundFilter {
    sorted: Vec<Entry>,
    sector_start: Vec<u32>,
    sector_of: Vec<u32>,
    cursor: Vec<u32>,
    zbuf: Vec<f32>,
    ground_z0_m: f64,
    bounded_descent: bool,
}

impl GroundFilter {
    /// An empty filter.
    pub fn new() -> Self {
        Self::default()
    }

    /// Whether the reference may drop only within the slope band ([`bounded_descent_for`]);
    /// off by default.
    pub fn set_bounded_descent(&mut self, on: bool) {
        self.bounded_descent = on;
    }

    /// Height of the ground under the sensor estimated for the last scan, metres (sensor frame).
    pub fn ground_z0_m(&self) -> f64 {
        self.ground_z0_m
    }

    /// Sets `is_ground[i]` for every point (the vector is resized to `points.len()`).
    pub fn classify(&mut self, points: &[Point], params: &GroundParams, is_ground: &mut Vec<bool>) {
        let n = points.len();
        is_ground.clear();
        is_ground.resize(n, false);
        if n == 0 {
            return;
        }
        let sectors = ((360.0 / params.sector_deg.max(MIN_SECTOR_DEG)).ceil() as usize).max(1);
        let per_rad = sectors as f32 / std::f32::consts::TAU;
        // The ring span and each point's (sector, ring) in one pass over the (large) points;
        // the bins follow from the compact tags once the span is known.
        let (mut lowest, mut highest) = (u16::MAX, 0u16);
        self.sector_of.clear();
        for p in points {
            // The point's azimuth is in [0, 2π) (see `Point::azimuth_rad`).
            // Through i32: the same value as `as usize` then `min` for every input (NaN and
            // negatives give 0), without the branches of a conversion to unsigned.
            let s = ((p.azimuth_rad * per_rad) as i32).clamp(0, sectors as i32 - 1) as u32;
            lowest = lowest.min(p.ring);
            highest = highest.max(p.ring);
            self.sector_of.push(s << 16 | p.ring as u32);
        }
        let rings = highest as usize + 1;
        // One counting sort by (sector, ring); within a bin (a few returns) order by range.
        let bins = sectors * rings;
        self.sector_start.clear();
        self.sector_start.resize(bins + 1, 0);
        for t in self.sector_of.iter_mut() {
            let bin = (*t >> 16) as usize * rings + (*t & 0xffff) as usize;
            self.sector_start[bin + 1] += 1;
            *t = bin as u32;
        }
        // The ring under the sensor, from the bins' counts: of the `Z0_RINGS` lowest rings, the
        // lowest with `Z0_MIN_RETURNS` returns, else the one with the most (the lowest of
        // equals).
        let low = lowest as usize;
        let mut population = [0usize; Z0_RINGS];
        for (r, pop) in (low..rings).zip(population.iter_mut()) {
            *pop = (0..sectors)
                .map(|s| self.sector_start[s * rings + r + 1] as usize)
                .sum();
        }
        let most = (0..Z0_RINGS)
            .rev()
            .max_by_key(|&k| population[k])
            .unwrap_or(0);
        let above = (0..Z0_RINGS)
            .find(|&k| population[k] >= Z0_MIN_RETURNS)
            .unwrap_or(most);
        let ground_ring = (low + above) as u16;
        let mut sum = 0;
        for v in self.sector_start.iter_mut() {
            sum += *v;
            *v = sum;
        }
        // (four entries of padding, so a small bin's sort can always read four)
        self.sorted.clear();
        self.sorted.resize(
            n + 4,
            Entry {
                rho: 0.0,
                z: 0.0,
                idx: 0,
            },
        );
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.sector_start[..bins]);
        // The heights for the ground under the sensor (see `z0`) are gathered in the same pass.
        let has_rings = highest != lowest;
        self.zbuf.clear();
        let mut min_z = f32::INFINITY;
        for (i, (p, &b)) in points.iter().zip(&self.sector_of).enumerate() {
            let slot = &mut self.cursor[b as usize];
            let rho2 = p.x * p.x + p.y * p.y;
            self.sorted[*slot as usize] = Entry {
                rho: rho2.sqrt(),
                z: p.z,
                idx: i as u32,
            };
            *slot += 1;
            if rho2 < 900.0 && rho2 > 1.0 && (!has_rings || p.ring == ground_ring) {
                self.zbuf.push(p.z);
            }
            min_z = min_z.min(p.z);
        }
        let z0 = self.z0(has_rings, min_z);
        self.ground_z0_m = z0 as f64;
        for b in 0..bins {
            let (lo, hi) = (
                self.sector_start[b] as usize,
                self.sector_start[b + 1] as usize,
            );
            // Most bins hold at most four returns (94 % of a KITTI scan's 46k bins, nearly all
            // of an HDL-32E's): those go through a sort without branches, since the order of
            // three returns is a coin toss for the branch predictor.
            if hi - lo <= 4 {
                sort_four_by_rho(&mut self.sorted[lo..lo + 4], hi - lo);
            } else if hi - lo > SMALL_BIN {
                self.sorted[lo..hi].sort_unstable_by_key(|p| p.rho.to_bits());
            } else {
                insertion_sort_by_rho(&mut self.sorted[lo..hi]);
            }
        }
        let tan_slope = params.max_slope_deg.to_radians().tan() as f32;
        let tol = params.height_tolerance_m as f32;
        let cap = params.slope_run_cap_m as f32;
        for s in 0..sectors {
            let (a, b) = (
                self.sector_start[s * rings] as usize,
                self.sector_start[(s + 1) * rings] as usize,
            );
            let (mut g_rho, mut g_z) = (0.0f32, z0);
            for e in &self.sorted[a..b] {
                let run = (e.rho - g_rho).clamp(0.0, cap);
                let band = tol + tan_slope * run;
                let dz = e.z - g_z;
                if dz <= band {
                    is_ground[e.idx as usize] = true;
                    // With a bounded descent the reference follows the terrain down as it
                    // does up, within the slope band; a return further below (a reflection
                    // seen under the road) is ground but does not drag the reference down.
                    if !self.bounded_descent || dz >= -band {
                        g_rho = e.rho;
                        g_z = e.z;
                    }
                }
            }
        }
    }

    /// The ground under the sensor from the heights in `zbuf`: the median of the returns of the
    /// ring under the sensor (see the module docs) at 1–30 m horizontal range, or their lower
    /// quartile when the median lies more than [`Z0_SPLIT_M`] above it; without rings, a low
    /// quantile of all returns there stands in for the ground; with none there, the lowest
    /// height `min_z`.
    fn z0(&mut self, has_rings: bool, min_z: f32) -> f32 {
        if self.zbuf.is_empty() {
            return min_z;
        }
        let q = if has_rings { 0.5 } else { 0.1 };
        let n = self.zbuf.len();
        let k = ((n - 1) as f32 * q) as usize;
        let (below, m, _) = self.zbuf.select_nth_unstable_by(k, f32::total_cmp);
        let m = *m;
        if !has_rings {
            return m;
        }
        // The lower quartile of all the heights is the one of those below the median.
        let k25 = ((n - 1) as f32 * 0.25) as usize;
        if k25 >= below.len() {
            return m;
        }
        let (_, q25, _) = below.select_nth_unstable_by(k25, f32::total_cmp);
        if m - *q25 > Z0_SPLIT_M {
            *q25
        } else {
            m
        }
    }
}

/// Height between the median and the lower quartile of the lowest ring's returns beyond which
/// the ring is taken to see objects beside the vehicle as much as the ground, metres; the
/// lower quartile then gives the ground. On the road the two lie within 0.24 m (the two real
/// HDL-32E scans: 0.20 and 0.24 m; 174 of the 176 KITTI scans at most 0.23 m); in the KITTI
/// drive's scans 7 and 8, where cars and walls stand 2 m beside the vehicle, closer than the
/// 3.9 m at which the HDL-64E's lowest beam meets the road, 0.59 and 0.75 m.
pub const Z0_SPLIT_M: f32 = 0.4;

/// Whether the ground reference of `model`'s scans drops only within the slope band, as it
/// rises (see the module docs): for the HDL-64E. KITTI's lowest beams see reflections under
/// the road (sequence 0000, frame 40: returns of rings 0–3 4 m below the road 13 m ahead,
/// which left the road of their sectors standing and merged it with the cyclist there). On
/// the HDL-32E the rule would move 613 of a real scan's 69,088 points to the ground
/// (`pcd/hdl32e/251370668.pcd`, 21,161 → 21,774); it is left off there so that the paper's
/// sensor gives what it gave.
pub fn bounded_descent_for(model: SensorModel) -> bool {
    model == SensorModel::Hdl64e
}

/// How many of the lowest rings may give the ground under the sensor.
pub const Z0_RINGS: usize = 4;
/// Fewest returns for a ring to give the ground under the sensor: far below what a beam that
/// sees the ground returns in one revolution (hundreds at least), far above a few strays.
pub const Z0_MIN_RETURNS: usize = 64;

/// Bins of five returns up to this size are insertion-sorted (fewer: [`sort_four_by_rho`];
/// more: the standard library's sort).
const SMALL_BIN: usize = 16;

/// Stable sort by `rho` of the first `n ≤ 4` entries of `v` (four long; the entries from `n` on
/// are left as they are), with no branch on the data: a five-comparator network sorts the keys
/// `range bits << 2 | position`, which are distinct, so their order is the stable one; the
/// entries from `n` on get keys above all others in position order, so they stay in place.
#[inline(always)]
fn sort_four_by_rho(v: &mut [Entry], n: usize) {
    let e = [v[0], v[1], v[2], v[3]];
    let key: [u64; 4] = std::array::from_fn(|i| {
        let real = (e[i].rho.to_bits() as u64) << 2 | i as u64;
        if i < n {
            real
        } else {
            u64::MAX - 3 + i as u64
        }
    });
    // A sorting network on the keys, whose low two bits then say which entry goes where.
    let mut k = key;
    for (a, b) in [(0, 1), (2, 3), (0, 2), (1, 3), (1, 2)] {
        let (x, y) = (k[a], k[b]);
        k[a] = x.min(y);
        k[b] = x.max(y);
    }
    for (slot, &k) in v.iter_mut().zip(&k) {
        *slot = e[(k & 3) as usize];
    }
}

/// Stable sort by `rho` for the few returns of one bin; insertion sort beats a general sort
/// call on these short runs. Ranges are square roots, never negative, so their bit patterns
/// order like the numbers (a NaN from a non-finite input goes last; it is never ground and
/// moves no reference, so where it goes changes nothing).
fn insertion_sort_by_rho(v: &mut [Entry]) {
    for i in 1..v.len() {
        let e = v[i];
        let key = e.rho.to_bits();
        let mut j = i;
        while j > 0 && v[j - 1].rho.to_bits() > key {
            v[j] = v[j - 1];
            j -= 1;
        }
        v[j] = e;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> GroundParams {
        GroundParams {
            sector_deg: 1.0,
            max_slope_deg: 10.0,
            height_tolerance_m: 0.08,
            slope_run_cap_m: 2.0,
        }
    }

    /// Rays of a 16-beam sensor 1.8 m above a ground given by `height(ρ)`, plus a vertical
    /// pole of points at `pole_rho` (ring above the ground ring it blocks).
    fn scene(height: impl Fn(f32) -> f32) -> (Vec<Point>, Vec<bool>) {
        let mut pts = vec![];
        let mut truth = vec![];
        for a in 0..360 {
            let az = (a as f32 + 0.5).to_radians();
            for ring in 0..12u16 {
                let elev = (-25.0f32 + ring as f32 * 2.0).to_radians();
                // March along the ray until it meets the ground.
                let mut rho = 0.5f32;
                while rho < 80.0 && rho * elev.tan() > height(rho) - 1.8 {
                    rho += 0.01;
                }
                if rho >= 80.0 {
                    continue;
                }
                let z = height(rho) - 1.8;
                let mut p = Point::from_xyz(rho * az.cos(), rho * az.sin(), z, 0.0);
                p.ring = ring;
                pts.push(p);
                truth.push(true);
            }
        }
        (pts, truth)
    }

    #[test]
    fn four_entry_sort_is_the_stable_sort_and_leaves_the_rest() {
        // Every assignment of ranges from {0.5, 1, 2, 3} (2 twice as likely, for ties) to the
        // four entries, sorting the first 0–4, against the standard library's stable sort; the entries after n belong to
        // the next bin and must come back unchanged.
        let vals = [1.0f32, 2.0, 2.0, 3.0, 0.5];
        for n in 0..=4 {
            for code in 0..5usize.pow(4) {
                let v: Vec<Entry> = (0..4)
                    .map(|i| Entry {
                        rho: vals[code / 5usize.pow(i as u32) % 5],
                        z: i as f32,
                        idx: 10 + i as u32,
                    })
                    .collect();
                let mut want = v[..n].to_vec();
                want.sort_by(|a, b| a.rho.total_cmp(&b.rho));
                want.extend_from_slice(&v[n..]);
                let mut got = v.clone();
                sort_four_by_rho(&mut got, n);
                let ids = |x: &[Entry]| {
                    x.iter()
                        .map(|e| (e.idx, e.rho.to_bits()))
                        .collect::<Vec<_>>()
                };
                assert_eq!(ids(&got), ids(&want), "n = {n}, code = {code}");
            }
        }
    }

    #[test]
    fn flat_sloped_and_bumpy_ground_is_ground() {
        for (name, h) in [
            (
                "flat",
                Box::new(|_r: f32| 0.0f32) as Box<dyn Fn(f32) -> f32>,
            ),
            ("slope 6°", Box::new(|r: f32| r * 6f32.to_radians().tan())),
            (
                "bumps",
                Box::new(|r: f32| 0.05 * (r * 1.7).sin() + 0.03 * (r * 5.3).cos()),
            ),
        ] {
            let (pts, truth) = scene(|r| h(r) - 0.0);
            let mut g = GroundFilter::new();
            let mut flag = vec![];
            g.classify(&pts, &params(), &mut flag);
            let correct = flag.iter().zip(&truth).filter(|(a, b)| a == b).count();
            assert!(
                correct as f64 / pts.len() as f64 > 0.99,
                "{name}: {correct} of {}",
                pts.len()
            );
        }
    }

    #[test]
    fn a_few_returns_below_the_lowest_beam_do_not_set_the_ground() {
        // The scene's beams move up one ring; ring 0 then holds only five returns 1.1 m below
        // the road at 6.5 m, as a nominal beam table makes of strays from a ditch. The ground
        // under the sensor must still come from the beam that sees the road.
        let (mut pts, _) = scene(|_| 0.0);
        for p in &mut pts {
            p.ring += 1;
        }
        let road = pts.len();
        let stray = |k: usize| {
            let az = (40.0f32 + k as f32 * 0.2).to_radians();
            let mut p = Point::from_xyz(6.5 * az.cos(), 6.5 * az.sin(), -2.9, 0.0);
            p.ring = 0;
            p
        };
        pts.extend((0..5).map(stray));
        let mut g = GroundFilter::new();
        let mut flag = vec![];
        g.classify(&pts, &params(), &mut flag);
        assert!((g.ground_z0_m() + 1.8).abs() < 1e-3, "{}", g.ground_z0_m());
        let ground = flag[..road].iter().filter(|f| **f).count();
        assert!(ground as f64 > 0.99 * road as f64, "{ground} of {road}");
        // With `Z0_MIN_RETURNS` such returns, ring 0 counts as a beam (the rule's bound): the
        // ground then starts in the ditch.
        pts.extend((5..Z0_MIN_RETURNS).map(stray));
        g.classify(&pts, &params(), &mut flag);
        assert!((g.ground_z0_m() + 2.9).abs() < 1e-3, "{}", g.ground_z0_m());
    }

    #[test]
    fn a_reflection_under_the_road_drags_the_reference_down_only_without_bounded_descent() {
        // One return 4 m under a flat road in the sector of azimuth 30°, ring 1, just beyond
        // that ring's road return (KITTI 0000 frame 40 has such returns 13 m ahead).
        let (mut pts, _) = scene(|_| 0.0);
        let az = 30.5f32.to_radians();
        let mut p = Point::from_xyz(4.3 * az.cos(), 4.3 * az.sin(), -5.8, 0.0);
        p.ring = 1;
        pts.push(p);
        let in_sector: Vec<usize> = (0..pts.len() - 1)
            .filter(|&i| pts[i].azimuth_rad.to_degrees().floor() as i32 == 30)
            .collect();
        assert!(in_sector.len() >= 10);
        let mut flag = vec![];
        for (bounded, road_kept_as_ground) in [(false, false), (true, true)] {
            let mut g = GroundFilter::new();
            g.set_bounded_descent(bounded);
            g.classify(&pts, &params(), &mut flag);
            // The reflection itself is ground either way (below the reference).
            assert!(flag[pts.len() - 1]);
            let ground = in_sector.iter().filter(|&&i| flag[i]).count();
            assert_eq!(
                ground == in_sector.len(),
                road_kept_as_ground,
                "bounded {bounded}: {ground} of {} road returns ground",
                in_sector.len()
            );
        }
        assert!(bounded_descent_for(SensorModel::Hdl64e));
        assert!(!bounded_descent_for(SensorModel::Hdl32e));
    }

    #[test]
    fn pole_above_ground_is_kept() {
        let (mut pts, _) = scene(|_| 0.0);
        // A pole at 6 m in the sector of azimuth 30°, hit by each beam that reaches 6 m above the
        // ground, in three columns; it hides the ground behind it.
        pts.retain(|p| !(p.azimuth_rad.to_degrees().floor() as i32 == 30 && p.x.hypot(p.y) > 6.0));
        let start = pts.len();
        for az in [30.2f32, 30.4, 30.8] {
            let az = az.to_radians();
            for ring in 0..12u16 {
                let z = 6.0 * (-25.0f32 + ring as f32 * 2.0).to_radians().tan();
                if z > -1.8 && z < 0.2 {
                    let mut p = Point::from_xyz(6.0 * az.cos(), 6.0 * az.sin(), z, 0.0);
                    p.ring = ring;
                    pts.push(p);
                }
            }
        }
        let total = pts.len() - start;
        assert_eq!(total, 21);
        let mut g = GroundFilter::new();
        let mut flag = vec![];
        g.classify(&pts, &params(), &mut flag);
        let kept = flag[start..].iter().filter(|f| !**f).count();
        // The lowest hit is 0.19 m above the ground: every pole point stays.
        assert_eq!(kept, total);
        assert!((g.ground_z0_m() + 1.8).abs() < 1e-3);
    }
}
