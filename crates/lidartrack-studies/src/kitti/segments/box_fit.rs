//! A segment's oriented 3D box in the velodyne (= vehicle) frame, and that box as a KITTI
//! result row (rectified camera frame).
//!
//! The box: in the ground plane, the smallest-area rectangle around the segment's points over
//! headings in steps of [`HEADING_STEP_DEG`] (the usual search of L-shape fitting; exact enough
//! for a box whose centre is what is scored); vertically, from the lowest to the highest point.
//! Its length is the longer horizontal side and its heading that side's direction, turned to
//! within 90° of the track's velocity when the track moves (a rectangle has no front). The
//! box covers the points the sensor saw: a car seen from behind is a shallow box on its rear
//! face, not KITTI's whole-car box (the limit is measured in `docs/evaluation.md, "KITTI tracking 0000: the seed method on raw scans"`).

use crate::kitti::dataset::{self as kt, Calib, KittiObject};
use crate::kitti::results::NO_BOX;
use lidartrack::types::{wrap_angle, Point};

/// Step of the heading search, degrees.
pub const HEADING_STEP_DEG: f64 = 2.0;

/// An oriented box, velodyne frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FittedBox {
    /// Centre of the box's footprint, velodyne frame `(x, y)`, metres.
    pub centre_m: [f64; 2],
    /// Height of the box's bottom (the lowest point), velodyne frame, metres.
    pub bottom_z_m: f64,
    /// Height, width, length, metres (KITTI's order).
    pub dims_hwl: [f64; 3],
    /// Heading of the length axis, velodyne frame, radians (counter-clockwise from x).
    pub heading_rad: f64,
}

impl FittedBox {
    /// Whether the ground-plane point `p_m` (velodyne frame) lies in the footprint grown by
    /// `margin_m` on every side.
    pub fn footprint_holds(&self, p_m: [f64; 2], margin_m: f64) -> bool {
        let (s, c) = self.heading_rad.sin_cos();
        let (dx, dy) = (p_m[0] - self.centre_m[0], p_m[1] - self.centre_m[1]);
        let u = c * dx + s * dy;
        let v = -s * dx + c * dy;
        u.abs() <= 0.5 * self.dims_hwl[2] + margin_m && v.abs() <= 0.5 * self.dims_hwl[1] + margin_m
    }
}

/// The box of the points `indices` of `points` (see the module docs); `None` without points.
/// `prefer_heading_rad` (e.g. the direction of the track's velocity) picks which way along the
/// length axis the heading points, and for a square footprint which side is the length.
pub fn fit_box(
    points: &[Point],
    indices: &[u32],
    prefer_heading_rad: Option<f64>,
) -> Option<FittedBox> {
    let first = points.get(*indices.first()? as usize)?;
    let (mut z_lo, mut z_hi) = (f64::from(first.z), f64::from(first.z));
    for &i in indices {
        let z = f64::from(points[i as usize].z);
        z_lo = z_lo.min(z);
        z_hi = z_hi.max(z);
    }
    // Rectangles for headings in [0°, 90°): beyond, the same rectangles come back rotated.
    let steps = (90.0 / HEADING_STEP_DEG).round() as usize;
    let mut best: Option<(f64, f64, [f64; 4])> = None;
    for k in 0..steps {
        let a = (k as f64 * HEADING_STEP_DEG).to_radians();
        let (s, c) = a.sin_cos();
        let mut r = [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for &i in indices {
            let p = &points[i as usize];
            let (x, y) = (f64::from(p.x), f64::from(p.y));
            let u = c * x + s * y;
            let v = -s * x + c * y;
            r = [r[0].min(u), r[1].max(u), r[2].min(v), r[3].max(v)];
        }
        let area = (r[1] - r[0]) * (r[3] - r[2]);
        if best.is_none_or(|(b, _, _)| area < b) {
            best = Some((area, a, r));
        }
    }
    let (_, a, r) = best?;
    let (s, c) = a.sin_cos();
    let (um, vm) = (0.5 * (r[0] + r[1]), 0.5 * (r[2] + r[3]));
    let centre = [c * um - s * vm, s * um + c * vm];
    let (du, dv) = (r[1] - r[0], r[3] - r[2]);
    // The length axis: the longer side; within 5 % of square, the side nearer the preferred
    // heading.
    let along_u = match prefer_heading_rad {
        Some(h) if (du - dv).abs() <= 0.05 * du.max(dv) => {
            wrap_angle(h - a).cos().abs() >= wrap_angle(h - a).sin().abs()
        }
        _ => du >= dv,
    };
    let (length, width, mut heading) = if along_u {
        (du, dv, a)
    } else {
        (dv, du, a + std::f64::consts::FRAC_PI_2)
    };
    if let Some(h) = prefer_heading_rad {
        if wrap_angle(h - heading).cos() < 0.0 {
            heading += std::f64::consts::PI;
        }
    }
    Some(FittedBox {
        centre_m: centre,
        bottom_z_m: z_lo,
        dims_hwl: [z_hi - z_lo, width, length],
        heading_rad: wrap_angle(heading),
    })
}

/// Per track, the largest footprint its segments have shown, to report an *amodal* box: the
/// object's whole extent, not only the faces the sensor sees now. A vehicle seen from the side
/// shows its length; once it drives ahead, only its rear face is seen, and the segment's box
/// shrinks to that face, with a centre half a vehicle length before the object's. The memory
/// keeps the largest extent along and across the track's direction of travel (its velocity;
/// the box's own length axis while it does not move) and grows a smaller box back to it,
/// keeping the faces nearer the sensor (at the vehicle-frame origin) where they are observed and
/// extending away from it, where the unseen part of the object is.
#[derive(Debug, Clone, Default)]
pub struct ExtentMemory {
    by_track: std::collections::HashMap<u64, [f64; 2]>,
}

impl ExtentMemory {
    /// An empty memory.
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets every track for which `alive` is false (call it with the tracker's current
    /// tracks, so that the memory of an hours-long run holds only living tracks).
    pub fn retain(&mut self, mut alive: impl FnMut(u64) -> bool) {
        self.by_track.retain(|&id, _| alive(id));
    }

    /// Number of tracks remembered.
    pub fn len(&self) -> usize {
        self.by_track.len()
    }

    /// Whether no track is remembered.
    pub fn is_empty(&self) -> bool {
        self.by_track.is_empty()
    }

    /// `b`, track `track_id`'s segment box this frame, as the amodal box: turned so its length
    /// axis is the one nearer `heading_rad` (the track's direction of travel in the vehicle
    /// frame, when it moves), grown to the largest length and width the track has shown.
    pub fn amodal(&mut self, track_id: u64, b: &FittedBox, heading_rad: Option<f64>) -> FittedBox {
        let mut b = *b;
        if let Some(h) = heading_rad {
            // Which box axis is the direction of travel: a rear face is wider than deep, so its
            // fitted length axis lies across the motion.
            if wrap_angle(h - b.heading_rad).cos().abs() < std::f64::consts::FRAC_1_SQRT_2 {
                b.dims_hwl.swap(1, 2);
                b.heading_rad += std::f64::consts::FRAC_PI_2;
            }
            if wrap_angle(h - b.heading_rad).cos() < 0.0 {
                b.heading_rad += std::f64::consts::PI;
            }
            b.heading_rad = wrap_angle(b.heading_rad);
        }
        let seen = [b.dims_hwl[2], b.dims_hwl[1]];
        let mem = self.by_track.entry(track_id).or_insert(seen);
        *mem = [mem[0].max(seen[0]), mem[1].max(seen[1])];
        let (s, c) = b.heading_rad.sin_cos();
        let axes = [[c, s], [-s, c]];
        for ((axis, seen), mem) in axes.iter().zip(seen).zip(*mem) {
            let grow = mem - seen;
            if grow > 0.0 {
                // Away from the sensor along this axis: the side the centre lies on.
                let side = axis[0] * b.centre_m[0] + axis[1] * b.centre_m[1];
                let sign = if side >= 0.0 { 1.0 } else { -1.0 };
                b.centre_m[0] += sign * 0.5 * grow * axis[0];
                b.centre_m[1] += sign * 0.5 * grow * axis[1];
            }
        }
        b.dims_hwl[2] = mem[0];
        b.dims_hwl[1] = mem[1];
        b
    }
}

/// The box as a KITTI result row of `frame` and `track_id`: location (bottom centre) and yaw in
/// the rectified camera frame, `alpha` from them, the 2D box by projecting with `P2`
/// ([`NO_BOX`] when a corner is behind the camera). Type `Object`: the tracker gives no class.
pub fn result_row(
    calib: &Calib,
    frame: i64,
    track_id: i64,
    b: &FittedBox,
    score: f64,
) -> KittiObject {
    let loc_cam = calib.point_velo_to_cam([b.centre_m[0], b.centre_m[1], b.bottom_z_m]);
    let rot_y = kt::velo_yaw_to_rot_y(b.heading_rad);
    KittiObject {
        frame,
        track_id,
        class: "Object".to_string(),
        truncated: 0.0,
        occluded: 0,
        alpha: kt::observation_angle(loc_cam, rot_y),
        bbox: calib
            .project_box(b.dims_hwl, loc_cam, rot_y)
            .unwrap_or(NO_BOX),
        dims_hwl: b.dims_hwl,
        loc_cam,
        rot_y,
        score: Some(score),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect_points(cx: f64, cy: f64, l: f64, w: f64, heading_deg: f64) -> Vec<Point> {
        let (s, c) = heading_deg.to_radians().sin_cos();
        let mut pts = Vec::new();
        for i in 0..=20 {
            for j in 0..=10 {
                for z in [-1.5f64, 0.0] {
                    let u = -l / 2.0 + l * i as f64 / 20.0;
                    let v = -w / 2.0 + w * j as f64 / 10.0;
                    pts.push(Point::from_xyz(
                        (cx + c * u - s * v) as f32,
                        (cy + s * u + c * v) as f32,
                        z as f32,
                        0.0,
                    ));
                }
            }
        }
        pts
    }

    #[test]
    fn a_rotated_car_footprint_comes_back() {
        let pts = rect_points(12.0, -3.0, 4.2, 1.8, 30.0);
        let idx: Vec<u32> = (0..pts.len() as u32).collect();
        let b = fit_box(&pts, &idx, None).unwrap();
        assert!((b.centre_m[0] - 12.0).abs() < 0.02 && (b.centre_m[1] + 3.0).abs() < 0.02);
        assert!((b.dims_hwl[2] - 4.2).abs() < 0.05 && (b.dims_hwl[1] - 1.8).abs() < 0.05);
        assert!((b.dims_hwl[0] - 1.5).abs() < 1e-6 && (b.bottom_z_m + 1.5).abs() < 1e-6);
        // The heading is the length axis, either way round without a preference.
        let d = wrap_angle(b.heading_rad - 30f64.to_radians());
        assert!(
            d.abs() < 0.02 || (d.abs() - std::f64::consts::PI).abs() < 0.02,
            "{d}"
        );
        // With a velocity pointing backwards along the car, the heading turns round.
        let back = fit_box(&pts, &idx, Some(210f64.to_radians())).unwrap();
        assert!(wrap_angle(back.heading_rad - 210f64.to_radians()).abs() < 0.02);
        assert!(fit_box(&pts, &[], None).is_none());
    }

    /// Hand-computed: a 4.4 × 2.0 m van seen from the side at (10, 5), driving along +x; then
    /// only its rear face (0.3 deep, 2.0 wide) at (20, 0), 20 m ahead of the sensor. The rear
    /// face's fitted length axis lies across the motion; the amodal box turns it along the
    /// motion and grows it back to 4.4 m away from the sensor: centre 20 + (4.4 − 0.3)/2 =
    /// 22.05 m. A van ahead and to the left (centre y = +6, seen at its right side only, 1.0 m
    /// of its 2.0 m width) grows across the motion away from the sensor, to y = 6.5.
    #[test]
    fn amodal_boxes_keep_the_near_faces_and_the_largest_extent() {
        let side = FittedBox {
            centre_m: [10.0, 5.0],
            bottom_z_m: -1.7,
            dims_hwl: [2.5, 2.0, 4.4],
            heading_rad: 0.0,
        };
        let rear = FittedBox {
            centre_m: [20.0, 0.0],
            bottom_z_m: -1.7,
            dims_hwl: [2.5, 0.3, 2.0],
            heading_rad: std::f64::consts::FRAC_PI_2,
        };
        let mut m = ExtentMemory::new();
        let a = m.amodal(7, &side, Some(0.0));
        assert_eq!(a, side);
        let b = m.amodal(7, &rear, Some(0.0));
        assert!(
            (b.centre_m[0] - 22.05).abs() < 1e-12 && b.centre_m[1].abs() < 1e-12,
            "{b:?}"
        );
        assert_eq!(b.dims_hwl, [2.5, 2.0, 4.4]);
        assert!(b.heading_rad.abs() < 1e-12);
        // Another track has its own memory: its first box is reported as seen (turned along
        // its motion).
        let c = m.amodal(8, &rear, Some(0.0));
        assert_eq!(c.dims_hwl, [2.5, 2.0, 0.3]);
        assert_eq!(c.centre_m, rear.centre_m);
        let half = FittedBox {
            centre_m: [15.0, 6.0],
            dims_hwl: [2.5, 1.0, 4.4],
            heading_rad: 0.0,
            ..side
        };
        let d = m.amodal(7, &half, Some(0.0));
        assert!((d.centre_m[1] - 6.5).abs() < 1e-12 && (d.centre_m[0] - 15.0).abs() < 1e-12);
        // Track 8 ends: forgotten, while 7 keeps its extent.
        assert_eq!(m.len(), 2);
        m.retain(|id| id == 7);
        assert_eq!(m.len(), 1);
        assert_eq!(m.amodal(7, &rear, Some(0.0)), b);
        assert_eq!(m.amodal(8, &rear, Some(0.0)), c);
    }
}
