//! A segment's descriptor: the numbers the classifier reads, from its points (sensor frame,
//! metres) and the scan's angular resolution. Every entry is either a size in metres, a
//! scale-free shape ratio, or a count normalised by what the sensor could have seen at the
//! segment's range, so a model trained on one sensor's segments can be applied to another's:
//! nothing here names a sensor, only the resolution the scan itself shows ([`AngularResolution`]).

use crate::types::{FeatureVector, Point};

/// Number of entries in a [`Descriptor`].
pub const DESCRIPTOR_LEN: usize = 15;

/// A segment's descriptor, in the order of [`DESCRIPTOR_NAMES`].
pub type Descriptor = [f64; DESCRIPTOR_LEN];

/// What each entry of a [`Descriptor`] is. Logarithms are natural; sizes in metres.
pub const DESCRIPTOR_NAMES: [&str; DESCRIPTOR_LEN] = [
    "height_m",              // vertical extent of the points
    "length_m",              // extent along the main horizontal axis (2-D PCA of x, y)
    "width_m",               // extent across it
    "sphericity",            // f2
    "flatness",              // f3
    "linearity",             // f4
    "ln_spread_m",           // ln f5 (point spread σ)
    "ln_kurtosis",           // ln f6
    "ln_median_distance_m",  // ln f7
    "ln_plane_residual_m",   // ln √f8
    "ln_fill",               // ln(points / (expected columns × expected rows)) at this range
    "layer_fill",            // rings hit / rings the height spans at this range
    "centroid_height_ratio", // (centroid z − lowest z) / height: where the mass sits
    "bottom_above_ground_m", // lowest point above the ground under the segment
    "top_above_ground_m",    // highest point above it
];

/// The smallest value a logarithm's argument is clamped to (a degenerate segment: one column,
/// coplanar points).
const LN_FLOOR: f64 = 1e-4;

/// One return in this many is counted by [`AngularResolution::of_scan`].
const RING_STRIDE: usize = 4;

/// A scan's angular sampling: the angle between neighbouring columns and between neighbouring
/// rings, radians. It turns a segment's size at its range into the number of returns a fully
/// reflecting surface of that size would give.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AngularResolution {
    /// Between successive firings of one laser, radians.
    pub horizontal_rad: f64,
    /// Between neighbouring rings, radians (mean over the sensor's span).
    pub vertical_rad: f64,
}

impl AngularResolution {
    /// Velodyne HDL-32E at 10 Hz (about 2,170 firings per laser and turn; 32 rings over
    /// −30.67° … +10.67°): for segments cut from its scans elsewhere (LiDARNet), where the scan
    /// itself is not at hand.
    pub const HDL32E_10HZ: Self = Self {
        horizontal_rad: std::f64::consts::TAU / 2170.0,
        vertical_rad: (41.34 / 31.0) * std::f64::consts::PI / 180.0,
    };

    /// The resolution a scan shows: horizontally a full turn over the largest number of
    /// returns of any ring; vertically the elevation span of the rings over their count less
    /// one, elevations taken from the first return of each ring. `counts` is scratch space
    /// (one entry per ring, reused between scans). `None` for a scan with fewer than two rings
    /// or too few returns to say.
    pub fn of_scan(points: &[Point], counts: &mut Vec<(u32, f64)>) -> Option<Self> {
        counts.clear();
        // Every RING_STRIDE-th return: the counts scale back, and a ring's most populated
        // count is all that is read of them.
        for p in points.iter().step_by(RING_STRIDE) {
            let r = p.ring as usize;
            if counts.len() <= r {
                counts.resize(r + 1, (0, f64::NAN));
            }
            let c = &mut counts[r];
            if c.0 == 0 {
                c.1 = (p.z as f64).atan2((p.x as f64).hypot(p.y as f64));
            }
            c.0 += 1;
        }
        let mut rings = 0usize;
        let mut most = 0u32;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &(n, el) in counts.iter() {
            if n == 0 || !el.is_finite() {
                continue;
            }
            rings += 1;
            most = most.max(n * RING_STRIDE as u32);
            lo = lo.min(el);
            hi = hi.max(el);
        }
        (rings >= 2 && most >= 64 && hi > lo).then(|| Self {
            horizontal_rad: std::f64::consts::TAU / most as f64,
            vertical_rad: (hi - lo) / (rings - 1) as f64,
        })
    }
}

/// The descriptor of one segment: its points `xyz` (sensor frame, metres, the sensor at the
/// origin, z up; all of them, or an even subset for a large segment), its number of points
/// `num_points` (all of them), its eight raw features (`docs/method.md` §5.2), the number of
/// rings it covers, the scan's resolution and the ground height under it (`None`: unknown, the segment
/// is taken to stand on its lowest point). An empty point set gives zeros (and a model's bias).
pub fn describe(
    xyz: &[[f64; 3]],
    num_points: usize,
    features: &FeatureVector,
    layers: usize,
    res: &AngularResolution,
    ground_z_m: Option<f64>,
) -> Descriptor {
    let n = xyz.len();
    if n == 0 {
        return [0.0; DESCRIPTOR_LEN];
    }
    let nf = n as f64;
    let mut c = [0.0f64; 3];
    let (mut zlo, mut zhi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in xyz {
        for k in 0..3 {
            c[k] += p[k] / nf;
        }
        zlo = zlo.min(p[2]);
        zhi = zhi.max(p[2]);
    }
    // Horizontal principal axis: the eigenvector of the 2×2 scatter of x, y.
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in xyz {
        let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (ax, ay) = (theta.cos(), theta.sin());
    // Across the line of sight, for the columns a surface of this width would take.
    let r_xy = c[0].hypot(c[1]);
    let (sx, sy) = if r_xy > 1e-9 {
        (-c[1] / r_xy, c[0] / r_xy)
    } else {
        (0.0, 1.0)
    };
    let mut major = (f64::INFINITY, f64::NEG_INFINITY);
    let mut minor = major;
    let mut across = major;
    for p in xyz {
        let a = p[0] * ax + p[1] * ay;
        let b = -p[0] * ay + p[1] * ax;
        let s = p[0] * sx + p[1] * sy;
        major = (major.0.min(a), major.1.max(a));
        minor = (minor.0.min(b), minor.1.max(b));
        across = (across.0.min(s), across.1.max(s));
    }
    let height = zhi - zlo;
    // Horizontal distance: what a column's and (to the small-angle approximation) a ring's
    // spacing on an upright surface scale with.
    let range = r_xy.max(0.5);
    let columns = (across.1 - across.0) / (range * res.horizontal_rad) + 1.0;
    let rows = height / (range * res.vertical_rad) + 1.0;
    let ln = |v: f64| v.max(LN_FLOOR).ln();
    [
        height,
        major.1 - major.0,
        minor.1 - minor.0,
        features[1],
        features[2],
        features[3],
        ln(features[4]),
        ln(features[5]),
        ln(features[6]),
        ln(features[7].max(0.0).sqrt()),
        ln(num_points.max(n) as f64 / (columns * rows)),
        layers as f64 / rows,
        if height > 0.0 {
            (c[2] - zlo) / height
        } else {
            0.5
        },
        zlo - ground_z_m.unwrap_or(zlo),
        zhi - ground_z_m.unwrap_or(zlo),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::FeatureExtractor;

    /// A vertical rectangle of returns facing the sensor, sampled exactly at the resolution.
    fn wall(range_m: f64, width_m: f64, height_m: f64, res: &AngularResolution) -> Vec<[f64; 3]> {
        let cols = (width_m / (range_m * res.horizontal_rad)).round() as usize + 1;
        let rows = (height_m / (range_m * res.vertical_rad)).round() as usize + 1;
        let mut out = Vec::new();
        for i in 0..cols {
            for j in 0..rows {
                out.push([
                    range_m,
                    -width_m / 2.0 + width_m * i as f64 / (cols - 1) as f64,
                    height_m * j as f64 / (rows - 1) as f64,
                ]);
            }
        }
        out
    }

    fn desc(xyz: &[[f64; 3]], layers: usize, res: &AngularResolution) -> Descriptor {
        let f = FeatureExtractor::new()
            .compute(xyz.iter().copied())
            .features;
        describe(xyz, xyz.len(), &f, layers, res, None)
    }

    #[test]
    fn a_fully_sampled_surface_fills_one_and_its_sizes_are_metres() {
        let res = AngularResolution {
            horizontal_rad: 0.01,
            vertical_rad: 0.02,
        };
        let pts = wall(10.0, 2.0, 1.0, &res); // 21 columns × 6 rows
        assert_eq!(pts.len(), 21 * 6);
        let d = desc(&pts, 6, &res);
        assert!((d[0] - 1.0).abs() < 1e-9, "height {}", d[0]);
        assert!((d[1] - 2.0).abs() < 1e-9, "length {}", d[1]);
        assert!(d[2].abs() < 1e-9, "width {}", d[2]);
        // Every expected return is there (to the small-angle approximation).
        assert!(d[10].abs() < 0.01, "ln fill {}", d[10]);
        assert!((d[11] - 1.0).abs() < 0.01, "layer fill {}", d[11]);
        assert!((d[12] - 0.5).abs() < 1e-9);
    }

    #[test]
    fn the_same_surface_twice_as_far_with_a_quarter_of_the_returns_still_fills_one() {
        let res = AngularResolution {
            horizontal_rad: 0.005,
            vertical_rad: 0.01,
        };
        let near = desc(&wall(5.0, 2.0, 1.0, &res), 21, &res);
        let far = desc(&wall(10.0, 2.0, 1.0, &res), 11, &res);
        for k in [0, 1, 10, 11] {
            assert!(
                (near[k] - far[k]).abs() < 0.01,
                "entry {k}: {} vs {}",
                near[k],
                far[k]
            );
        }
    }

    #[test]
    fn the_descriptor_does_not_depend_on_the_heading_of_the_object() {
        let res = AngularResolution::HDL32E_10HZ;
        let mut pts = Vec::new();
        for i in 0..40 {
            for j in 0..6 {
                pts.push([4.0 * i as f64 / 39.0, 1.5 * (j % 2) as f64, 0.3 * j as f64]);
            }
        }
        let at = |yaw: f64| -> Vec<[f64; 3]> {
            pts.iter()
                .map(|p| {
                    let (s, c) = yaw.sin_cos();
                    [20.0 + c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]]
                })
                .collect()
        };
        let a = desc(&at(0.3), 6, &res);
        let b = desc(&at(1.1), 6, &res);
        for k in [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 12] {
            assert!(
                (a[k] - b[k]).abs() < 1e-6,
                "entry {k}: {} vs {}",
                a[k],
                b[k]
            );
        }
    }

    #[test]
    fn the_resolution_of_a_scan_is_read_from_its_rings() {
        let mut pts = Vec::new();
        for ring in 0..4u16 {
            let el = (-10.0 + 2.0 * ring as f64).to_radians();
            for k in 0..100 {
                let az = std::f64::consts::TAU * k as f64 / 100.0;
                let mut p = Point::from_xyz(
                    (10.0 * el.cos() * az.cos()) as f32,
                    (10.0 * el.cos() * az.sin()) as f32,
                    (10.0 * el.sin()) as f32,
                    0.0,
                );
                p.ring = ring;
                pts.push(p);
            }
        }
        let r = AngularResolution::of_scan(&pts, &mut Vec::new()).unwrap();
        assert!((r.horizontal_rad - std::f64::consts::TAU / 100.0).abs() < 1e-12);
        assert!(
            (r.vertical_rad - 2f64.to_radians()).abs() < 1e-6,
            "{}",
            r.vertical_rad
        );
        assert!(AngularResolution::of_scan(&pts[..100], &mut Vec::new()).is_none());
    }
}
