//! One scan as a range image: rows are the rings (ascending elevation, each row's elevation
//! measured from its own points), columns azimuth bins; a pixel holds the nearest return of
//! its ray bundle (0: none). In: the scan's points (sensor frame, rings set) and the sensor's
//! world pose at each firing. Out: for a world point, what the scan saw there
//! ([`Visibility`]).
//!
//! Nothing here depends on the sensor model: the rows' elevations and the azimuth step are
//! read off the scan itself.

use super::{MotionConfig, SensorPose};
use crate::types::Point;

/// What a scan saw at a world point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Visibility {
    /// Every ray around the point's direction returned from beyond it: the scan saw through
    /// the point's place.
    Free,
    /// A ray around the point's direction returned at the point's depth.
    Occupied,
    /// Neither: something in front hid the place, a ray returned nothing, or the point is out
    /// of the scan's field of view.
    Unknown,
}

/// See the module docs. Buffers are kept from scan to scan.
#[derive(Debug, Default)]
pub struct RangeImage {
    rows: usize,
    cols: usize,
    /// Column width, radians.
    bin_rad: f64,
    /// Columns per radian.
    inv_bin: f64,
    /// `rows × cols`, row-major; 0 = no return.
    range_m: Vec<f32>,
    /// Mean elevation of each row's points, radians; NaN for a row without points.
    row_elevation_rad: Vec<f64>,
    /// Lowest and highest row with points.
    row_span: Option<(usize, usize)>,
    /// The rows with points, ascending (their elevations ascend too, but for the noise of
    /// mean elevations of neighbouring beams, which the nearest-row search tolerates).
    known_rows: Vec<usize>,
    /// The sensor's pose at each column's firing time (`None`: no point in the column).
    col_pose: Vec<Option<Frame2>>,
    /// The pose at the scan's mean firing time, to find a point's column before refining.
    ref_pose: Frame2,
    // Scratch.
    row_sum: Vec<(f64, u32)>,
    col_time: Vec<(f64, u32)>,
}

/// A sensor pose with its heading's sine and cosine, for many world → sensor transforms.
#[derive(Debug, Clone, Copy, Default)]
struct Frame2 {
    x_m: f64,
    y_m: f64,
    sin: f64,
    cos: f64,
}

impl Frame2 {
    fn new(p: SensorPose) -> Self {
        let (sin, cos) = p.yaw_rad.sin_cos();
        Self {
            x_m: p.x_m,
            y_m: p.y_m,
            sin,
            cos,
        }
    }

    /// A world point in this sensor frame (as [`SensorPose::to_sensor`]).
    fn to_sensor(self, w: [f64; 3]) -> [f64; 3] {
        let (dx, dy) = (w[0] - self.x_m, w[1] - self.y_m);
        [
            dx * self.cos + dy * self.sin,
            -dx * self.sin + dy * self.cos,
            w[2],
        ]
    }
}

/// Every this many points is used for the azimuth step (the 4° cells a ring covers are seen
/// from a sample as well as from all its points, once a ring has hundreds).
const STEP_STRIDE: usize = 4;

/// Every this many points is used for the rows' elevations (the mean of thousands of points
/// per ring needs no more).
const ELEVATION_STRIDE: usize = 16;

impl RangeImage {
    /// Rebuilds the image from one scan. `min_bin_deg` is the narrowest column allowed; a scan
    /// whose rings hold fewer returns per degree gets wider columns (see
    /// [`MotionConfig::azimuth_bin_deg`]).
    pub fn fill(
        &mut self,
        points: &[Point],
        pose_at: &impl Fn(f32) -> SensorPose,
        min_bin_deg: f64,
    ) {
        let rows = points
            .iter()
            .map(|p| usize::from(p.ring) + 1)
            .max()
            .unwrap_or(0);
        // Half again the scan's own step, so that jitter leaves no column of a ring empty.
        let bin_deg = (1.5 * azimuth_step_deg(points, rows))
            .max(min_bin_deg)
            .min(10.0);
        let cols = (360.0 / bin_deg).ceil() as usize;
        self.rows = rows;
        self.cols = cols;
        self.bin_rad = std::f64::consts::TAU / cols as f64;
        self.range_m.clear();
        self.range_m.resize(rows * cols, 0.0);
        self.row_sum.clear();
        self.row_sum.resize(rows, (0.0, 0));
        self.inv_bin = cols as f64 / std::f64::consts::TAU;
        self.col_time.clear();
        self.col_time.resize(cols, (0.0, 0));
        let mut time_sum = 0.0;
        let mut used = 0u32;
        for (k, p) in points.iter().enumerate() {
            if !(p.range_m.is_finite() && p.range_m > 0.0 && p.azimuth_rad.is_finite()) {
                continue;
            }
            let c = self.col_of(f64::from(p.azimuth_rad));
            let i = usize::from(p.ring) * cols + c;
            let r = &mut self.range_m[i];
            if *r == 0.0 || p.range_m < *r {
                *r = p.range_m;
            }
            // A column's returns fire within microseconds of each other: its first one's time
            // is the column's.
            let t = &mut self.col_time[c];
            if t.1 == 0 {
                t.0 = f64::from(p.time_offset_s);
                t.1 = 1;
            }
            time_sum += f64::from(p.time_offset_s);
            used += 1;
            if k % ELEVATION_STRIDE == 0 {
                let e = &mut self.row_sum[usize::from(p.ring)];
                e.0 += f64::from(p.elevation_rad());
                e.1 += 1;
            }
        }
        self.row_elevation_rad.clear();
        self.row_elevation_rad
            .extend(
                self.row_sum
                    .iter()
                    .map(|&(s, n)| if n > 0 { s / f64::from(n) } else { f64::NAN }),
            );
        let known = |r: &usize| self.row_elevation_rad[*r].is_finite();
        self.row_span = (0..rows).find(known).zip((0..rows).rev().find(known));
        self.known_rows.clear();
        self.known_rows.extend((0..rows).filter(known));
        self.ref_pose = Frame2::new(pose_at(if used > 0 {
            (time_sum / f64::from(used)) as f32
        } else {
            0.0
        }));
        self.col_pose.clear();
        self.col_pose.extend(
            self.col_time
                .iter()
                .map(|&(t, n)| (n > 0).then(|| Frame2::new(pose_at(t as f32)))),
        );
    }

    /// Rows (rings) of the image.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Columns (azimuth bins) of the image.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The column of an azimuth in (−2π, 2π) (an `atan2`, or a point's `[0, 2π)` azimuth); a
    /// branch, not `rem_euclid`, whose `fmod` cost most of the image's time.
    #[inline]
    fn col_of(&self, azimuth_rad: f64) -> usize {
        let a = if azimuth_rad < 0.0 {
            azimuth_rad + std::f64::consts::TAU
        } else {
            azimuth_rad
        };
        // A float-to-int cast saturates: negative or NaN give 0.
        ((a * self.inv_bin) as usize).min(self.cols - 1)
    }

    /// The row whose elevation is nearest `elevation_rad`, if the elevation is within the
    /// scan's vertical field of view (half a row spacing beyond its outer rows).
    fn row_of(&self, elevation_rad: f64) -> Option<usize> {
        let (lo, hi) = self.row_span?;
        let (e_lo, e_hi) = (self.row_elevation_rad[lo], self.row_elevation_rad[hi]);
        let half_spacing = if hi > lo {
            0.5 * (e_hi - e_lo) / (hi - lo) as f64
        } else {
            0.01
        };
        if elevation_rad < e_lo - half_spacing || elevation_rad > e_hi + half_spacing {
            return None;
        }
        // Rows with points ascend in elevation; the nearest is at the insertion point or just
        // below it.
        let known = &self.known_rows;
        let i = known.partition_point(|&r| self.row_elevation_rad[r] < elevation_rad);
        let below = i.checked_sub(1).map(|k| known[k]);
        let above = known.get(i).copied();
        match (below, above) {
            (Some(b), Some(a)) => {
                let db = elevation_rad - self.row_elevation_rad[b];
                let da = self.row_elevation_rad[a] - elevation_rad;
                Some(if db <= da { b } else { a })
            }
            (b, a) => b.or(a),
        }
    }

    /// What this scan saw at world point `w` (see [`Visibility`] and the module docs of
    /// [`super`]).
    pub fn visibility(&self, w: [f64; 3], cfg: &MotionConfig) -> Visibility {
        if self.rows == 0 || self.cols == 0 {
            return Visibility::Unknown;
        }
        // The column from the scan's mean pose, then the point again from that column's own
        // pose: the sensor moved during the revolution.
        let v = self.ref_pose.to_sensor(w);
        let c0 = self.col_of(v[1].atan2(v[0]));
        let pose = self.col_pose[c0].unwrap_or(self.ref_pose);
        let v = pose.to_sensor(w);
        let horizontal = v[0].hypot(v[1]);
        let range = horizontal.hypot(v[2]);
        if range < cfg.min_range_m.max(1e-3) {
            return Visibility::Unknown;
        }
        let Some(row) = self.row_of(v[2].atan2(horizontal)) else {
            return Visibility::Unknown;
        };
        let col = self.col_of(v[1].atan2(v[0]));
        let half_cols = ((cfg.lateral_margin_m / range).atan() / self.bin_rad)
            .ceil()
            .clamp(1.0, 32.0) as isize;
        let margin = cfg.depth_margin_m + cfg.depth_margin_per_m * range;
        let mut all_beyond = true;
        for r in row.saturating_sub(1)..=(row + 1).min(self.rows - 1) {
            if !self.row_elevation_rad[r].is_finite() {
                continue;
            }
            let line = &self.range_m[r * self.cols..(r + 1) * self.cols];
            for dc in -half_cols..=half_cols {
                let c = (col as isize + dc).rem_euclid(self.cols as isize) as usize;
                let got = f64::from(line[c]);
                if got == 0.0 {
                    all_beyond = false;
                } else if (got - range).abs() <= margin {
                    return Visibility::Occupied;
                } else if got < range {
                    all_beyond = false;
                }
            }
        }
        if all_beyond {
            Visibility::Free
        } else {
            Visibility::Unknown
        }
    }
}

/// The scan's azimuth step, degrees: per ring, the azimuth span its returns cover over their
/// count; the median over the rings with enough returns. 0 when there are none.
fn azimuth_step_deg(points: &[Point], rows: usize) -> f64 {
    // Per ring: count, and the azimuth span seen, in 4° cells (a cropped scan covers part of
    // the circle; the sample's points are closer than a cell for any scan of under 1° steps).
    let mut count = vec![0u32; rows];
    let mut seen = vec![[0u64; 2]; rows];
    // Every STEP_STRIDE-th point: a ring's span and its count both scale with the sample.
    for p in points.iter().step_by(STEP_STRIDE) {
        if !p.azimuth_rad.is_finite() {
            continue;
        }
        let r = usize::from(p.ring);
        count[r] += 1;
        // Azimuths are in [0, 2π); the cast saturates anything else into the first or last cell.
        let d = ((p.azimuth_rad * (45.0 / std::f32::consts::PI)) as usize).min(89);
        seen[r][d / 64] |= 1 << (d % 64);
    }
    let mut steps: Vec<f64> = (0..rows)
        .filter(|&r| count[r] as usize * STEP_STRIDE >= 100)
        .map(|r| {
            let span: u32 = seen[r].iter().map(|w| w.count_ones()).sum();
            4.0 * f64::from(span) / (f64::from(count[r]) * STEP_STRIDE as f64)
        })
        .collect();
    if steps.is_empty() {
        return 0.0;
    }
    steps.sort_by(f64::total_cmp);
    steps[steps.len() / 2]
}
