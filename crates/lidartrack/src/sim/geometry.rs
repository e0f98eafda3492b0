//! Solid primitives in the world frame and exact ray intersection with them.
//!
//! In: a ray (origin, unit direction, world frame, metres) and a primitive. Out: the distance to
//! the first surface the ray enters, or `None`. Also each primitive's azimuth interval as seen
//! from a point, which the caster uses to test each ray only against the few primitives in its
//! direction.
//!
//! Rays are assumed to start outside every primitive (the sensor is never inside an object).

use std::f64::consts::{PI, TAU};

/// Smallest accepted hit distance, metres (rejects self-hits at the origin).
const T_MIN: f64 = 1e-6;

/// A solid in the world frame. All lengths metres, angles radians (yaw counter-clockwise from
/// world +x).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Primitive {
    /// Upright circular cylinder with flat caps.
    Cylinder {
        /// Axis position, world x, y.
        centre: [f64; 2],
        /// Bottom and top heights, world z.
        z_range: [f64; 2],
        /// Radius.
        radius: f64,
    },
    /// Ellipsoid with one axis vertical, turned by `yaw` about it.
    Ellipsoid {
        /// Centre, world.
        centre: [f64; 3],
        /// Semi-axes along its local x (forward), y (left), z (up).
        radii: [f64; 3],
        /// Heading of the local x axis.
        yaw: f64,
    },
    /// Box with one axis vertical, turned by `yaw` about it.
    Box {
        /// Centre, world.
        centre: [f64; 3],
        /// Half extents along its local x, y, z.
        half: [f64; 3],
        /// Heading of the local x axis.
        yaw: f64,
    },
}

/// Azimuths covered by a primitive as seen from a point, radians, counter-clockwise from world +x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AzimuthSpan {
    /// The viewpoint is inside the footprint: every direction can hit it.
    Full,
    /// Directions from `start` to `start + width` (width in `[0, π]`).
    Arc {
        /// First azimuth, `[0, 2π)`.
        start: f64,
        /// Angular width.
        width: f64,
    },
}

fn rotate_into(yaw: f64, v: [f64; 2]) -> [f64; 2] {
    let (s, c) = yaw.sin_cos();
    [c * v[0] + s * v[1], -s * v[0] + c * v[1]]
}

impl Primitive {
    /// Distance along the ray to the first entry into the solid, if below `t_max`.
    /// `dir` must be a unit vector.
    #[inline]
    pub fn intersect(&self, origin: [f64; 3], dir: [f64; 3], t_max: f64) -> Option<f64> {
        let t = match *self {
            Primitive::Cylinder {
                centre,
                z_range,
                radius,
            } => intersect_cylinder(origin, dir, centre, z_range, radius),
            Primitive::Ellipsoid { centre, radii, yaw } => {
                let o = rotate_into(yaw, [origin[0] - centre[0], origin[1] - centre[1]]);
                let d = rotate_into(yaw, [dir[0], dir[1]]);
                let o = [
                    o[0] / radii[0],
                    o[1] / radii[1],
                    (origin[2] - centre[2]) / radii[2],
                ];
                let d = [d[0] / radii[0], d[1] / radii[1], dir[2] / radii[2]];
                let a = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                let b = o[0] * d[0] + o[1] * d[1] + o[2] * d[2];
                let c = o[0] * o[0] + o[1] * o[1] + o[2] * o[2] - 1.0;
                let disc = b * b - a * c;
                if disc < 0.0 {
                    None
                } else {
                    Some((-b - disc.sqrt()) / a)
                }
            }
            Primitive::Box { centre, half, yaw } => {
                let o = rotate_into(yaw, [origin[0] - centre[0], origin[1] - centre[1]]);
                let d = rotate_into(yaw, [dir[0], dir[1]]);
                let o = [o[0], o[1], origin[2] - centre[2]];
                let d = [d[0], d[1], dir[2]];
                let mut t_near = f64::NEG_INFINITY;
                let mut t_far = f64::INFINITY;
                for k in 0..3 {
                    if d[k].abs() < 1e-12 {
                        if o[k].abs() > half[k] {
                            return None;
                        }
                        continue;
                    }
                    let inv = 1.0 / d[k];
                    let (mut t0, mut t1) = ((-half[k] - o[k]) * inv, (half[k] - o[k]) * inv);
                    if t0 > t1 {
                        std::mem::swap(&mut t0, &mut t1);
                    }
                    t_near = t_near.max(t0);
                    t_far = t_far.min(t1);
                }
                if t_near > t_far {
                    None
                } else {
                    Some(t_near)
                }
            }
        }?;
        (t > T_MIN && t < t_max).then_some(t)
    }

    /// Whether `p` (world) lies inside the solid or on its surface, with tolerance `tol` metres
    /// for boxes and cylinders and a relative `tol` for ellipsoids. Used by tests to check labels.
    pub fn contains(&self, p: [f64; 3], tol: f64) -> bool {
        match *self {
            Primitive::Cylinder {
                centre,
                z_range,
                radius,
            } => {
                let r = ((p[0] - centre[0]).powi(2) + (p[1] - centre[1]).powi(2)).sqrt();
                r <= radius + tol && p[2] >= z_range[0] - tol && p[2] <= z_range[1] + tol
            }
            Primitive::Ellipsoid { centre, radii, yaw } => {
                let o = rotate_into(yaw, [p[0] - centre[0], p[1] - centre[1]]);
                let q = [
                    o[0] / (radii[0] + tol),
                    o[1] / (radii[1] + tol),
                    (p[2] - centre[2]) / (radii[2] + tol),
                ];
                q[0] * q[0] + q[1] * q[1] + q[2] * q[2] <= 1.0
            }
            Primitive::Box { centre, half, yaw } => {
                let o = rotate_into(yaw, [p[0] - centre[0], p[1] - centre[1]]);
                o[0].abs() <= half[0] + tol
                    && o[1].abs() <= half[1] + tol
                    && (p[2] - centre[2]).abs() <= half[2] + tol
            }
        }
    }

    /// Horizontal distance from `(x, y)` to the nearest point of the footprint's bounding
    /// circle, metres (0 when inside). Used to skip primitives beyond the sensor's range.
    pub fn min_horizontal_distance(&self, x: f64, y: f64) -> f64 {
        let (c, r) = self.bounding_circle();
        ((c[0] - x).hypot(c[1] - y) - r).max(0.0)
    }

    fn bounding_circle(&self) -> ([f64; 2], f64) {
        match *self {
            Primitive::Cylinder { centre, radius, .. } => (centre, radius),
            Primitive::Ellipsoid { centre, radii, .. } => {
                ([centre[0], centre[1]], radii[0].max(radii[1]))
            }
            Primitive::Box { centre, half, .. } => ([centre[0], centre[1]], half[0].hypot(half[1])),
        }
    }

    /// Lowest and highest world z of the solid.
    pub fn z_extent(&self) -> [f64; 2] {
        match *self {
            Primitive::Cylinder { z_range, .. } => z_range,
            Primitive::Ellipsoid { centre, radii, .. } => {
                [centre[2] - radii[2], centre[2] + radii[2]]
            }
            Primitive::Box { centre, half, .. } => [centre[2] - half[2], centre[2] + half[2]],
        }
    }

    /// Azimuths from the viewpoint `(x, y)` under which a ray can hit the solid (conservative:
    /// exact for boxes, the bounding circle for round footprints).
    pub fn azimuth_span(&self, x: f64, y: f64) -> AzimuthSpan {
        match *self {
            Primitive::Box { centre, half, yaw } => {
                let o = rotate_into(yaw, [x - centre[0], y - centre[1]]);
                if o[0].abs() <= half[0] && o[1].abs() <= half[1] {
                    return AzimuthSpan::Full;
                }
                let mid = (centre[1] - y).atan2(centre[0] - x);
                let (s, c) = yaw.sin_cos();
                let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                    let (lx, ly) = (sx * half[0], sy * half[1]);
                    let wx = centre[0] + c * lx - s * ly - x;
                    let wy = centre[1] + s * lx + c * ly - y;
                    let rel = wrap_pi(wy.atan2(wx) - mid);
                    lo = lo.min(rel);
                    hi = hi.max(rel);
                }
                AzimuthSpan::Arc {
                    start: (mid + lo).rem_euclid(TAU),
                    width: hi - lo,
                }
            }
            _ => {
                let (c, r) = self.bounding_circle();
                let (dx, dy) = (c[0] - x, c[1] - y);
                let d = dx.hypot(dy);
                if d <= r * 1.0001 {
                    return AzimuthSpan::Full;
                }
                let half = (r / d).asin();
                AzimuthSpan::Arc {
                    start: (dy.atan2(dx) - half).rem_euclid(TAU),
                    width: 2.0 * half,
                }
            }
        }
    }
}

fn wrap_pi(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI {
        w + TAU
    } else {
        w
    }
}

#[inline]
fn intersect_cylinder(
    o: [f64; 3],
    d: [f64; 3],
    centre: [f64; 2],
    z_range: [f64; 2],
    radius: f64,
) -> Option<f64> {
    let (ox, oy) = (o[0] - centre[0], o[1] - centre[1]);
    let mut best = f64::INFINITY;
    let a = d[0] * d[0] + d[1] * d[1];
    if a > 1e-14 {
        let b = ox * d[0] + oy * d[1];
        let c = ox * ox + oy * oy - radius * radius;
        let disc = b * b - a * c;
        if disc >= 0.0 {
            let t = (-b - disc.sqrt()) / a;
            let z = o[2] + t * d[2];
            if t > T_MIN && z >= z_range[0] && z <= z_range[1] {
                best = t;
            }
        }
    }
    if d[2].abs() > 1e-14 {
        // A ray from above enters through the top cap, from below through the bottom cap.
        let zc = if d[2] < 0.0 { z_range[1] } else { z_range[0] };
        let t = (zc - o[2]) / d[2];
        if t > T_MIN && t < best {
            let (x, y) = (ox + t * d[0], oy + t * d[1]);
            if x * x + y * y <= radius * radius {
                best = t;
            }
        }
    }
    best.is_finite().then_some(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn norm(v: [f64; 3]) -> [f64; 3] {
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / n, v[1] / n, v[2] / n]
    }

    #[test]
    fn hand_computed_hits() {
        let o = [0.0, 0.0, 1.0];
        let x = [1.0, 0.0, 0.0];
        let cyl = Primitive::Cylinder {
            centre: [10.0, 0.0],
            z_range: [0.0, 2.0],
            radius: 0.5,
        };
        assert!((cyl.intersect(o, x, 100.0).unwrap() - 9.5).abs() < 1e-12);
        // Too high: passes over the top.
        assert!(cyl.intersect([0.0, 0.0, 3.0], x, 100.0).is_none());
        // Straight down onto the top cap.
        let t = cyl
            .intersect([10.1, 0.0, 5.0], [0.0, 0.0, -1.0], 100.0)
            .unwrap();
        assert!((t - 3.0).abs() < 1e-12);
        let ell = Primitive::Ellipsoid {
            centre: [5.0, 0.0, 1.0],
            radii: [0.2, 1.0, 0.5],
            yaw: std::f64::consts::FRAC_PI_2,
        };
        // Turned a quarter: its 1.0 semi-axis now points along world x.
        assert!((ell.intersect(o, x, 100.0).unwrap() - 4.0).abs() < 1e-12);
        let bx = Primitive::Box {
            centre: [0.0, 8.0, 1.0],
            half: [2.0, 0.1, 1.0],
            yaw: 0.0,
        };
        assert!((bx.intersect(o, [0.0, 1.0, 0.0], 100.0).unwrap() - 7.9).abs() < 1e-12);
        assert!(bx.intersect(o, [0.0, 1.0, 0.0], 7.0).is_none());
        let diag = norm([1.0, 1.0, 0.0]);
        assert!(bx.intersect(o, diag, 100.0).is_none());
    }

    #[test]
    fn hits_lie_on_the_surface() {
        let shapes = [
            Primitive::Box {
                centre: [6.0, 2.0, 0.5],
                half: [1.0, 0.4, 0.5],
                yaw: 0.6,
            },
            Primitive::Ellipsoid {
                centre: [6.0, 2.0, 0.5],
                radii: [0.3, 0.7, 0.4],
                yaw: -1.1,
            },
            Primitive::Cylinder {
                centre: [6.0, 2.0],
                z_range: [0.0, 1.0],
                radius: 0.3,
            },
        ];
        let o = [0.0, 0.0, 1.8];
        for s in shapes {
            let mut hits = 0;
            for i in 0..400 {
                let az = 0.2 + i as f64 * 0.001;
                let el = -0.3 + (i % 20) as f64 * 0.02;
                let d = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
                if let Some(t) = s.intersect(o, d, 100.0) {
                    hits += 1;
                    let p = [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
                    assert!(s.contains(p, 1e-9), "{s:?} {p:?}");
                    // Just before the hit the ray is still outside.
                    let q = [p[0] - 1e-4 * d[0], p[1] - 1e-4 * d[1], p[2] - 1e-4 * d[2]];
                    assert!(!s.contains(q, 0.0), "{s:?} entered early");
                    // Every hit direction is inside the azimuth span.
                    match s.azimuth_span(o[0], o[1]) {
                        AzimuthSpan::Full => panic!("outside"),
                        AzimuthSpan::Arc { start, width } => {
                            let rel = (az - start).rem_euclid(TAU);
                            assert!(rel <= width + 1e-12, "{s:?} az {az} {start} {width}");
                        }
                    }
                }
            }
            assert!(hits > 10, "{s:?} only {hits} hits");
        }
    }
}
