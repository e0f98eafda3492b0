//! The body model of a walking person: two legs, torso, neck and head.
//!
//! In: a person's build (height, width, depth) and where they are at one instant
//! ([`PathState`]: position, heading, distance walked). Out: the solids of the body in the world
//! frame, and bounds that hold every return from it. The body takes the state, not the path,
//! so that it does not care what moves the person, and it takes the three build numbers, not
//! the `[[person]]` entry, so that it does not care where a build comes from.

use super::PathState;
use crate::sim::geometry::Primitive;

/// Body proportions, derived once from the build since they do not change while walking.
#[derive(Debug, Clone)]
pub(super) struct Body {
    height: f64,
    width: f64,
    depth: f64,
    leg_r: f64,
    leg_dy: f64,
    hip_z: f64,
    swing: f64,
    torso_z: [f64; 2],
    neck_r: f64,
    head: [f64; 3],
}

impl Body {
    /// Standing height, shoulder width and chest depth, metres (checked positive by the scene).
    pub(super) fn new(height_m: f64, width_m: f64, depth_m: f64) -> Self {
        let h = height_m;
        let head_scale = h / 1.75;
        let head = [0.10 * head_scale, 0.08 * head_scale, 0.12 * head_scale];
        Body {
            height: height_m,
            width: width_m,
            depth: depth_m,
            leg_r: 0.3 * depth_m,
            leg_dy: 0.22 * width_m,
            hip_z: 0.50 * h,
            swing: 0.08 * h,
            torso_z: [0.42 * h, 0.82 * h],
            neck_r: 0.05 * head_scale,
            head,
        }
    }

    /// Standing height, metres.
    pub(super) fn height_m(&self) -> f64 {
        self.height
    }

    /// `(half_along, half_across, height)` in the body's own frame
    /// ([`super::Scene::person_bounds`]).
    pub(super) fn bounds(&self) -> (f64, f64, f64) {
        let along = (self.swing + self.leg_r)
            .max(self.depth / 2.0)
            .max(self.head[0]);
        let across = (self.leg_dy + self.leg_r)
            .max(self.width / 2.0)
            .max(self.head[1]);
        (along, across, self.height)
    }

    /// Appends the solids of the body standing at `s` on ground of height `z0` to `out`.
    pub(super) fn primitives(&self, s: &PathState, z0: f64, out: &mut Vec<Primitive>) {
        let b = self;
        let (sy, cy) = s.yaw_rad.sin_cos();
        let at = |along: f64, across: f64| {
            [
                s.x_m + cy * along - sy * across,
                s.y_m + sy * along + cy * across,
            ]
        };
        // A stride of two steps is about 0.8 × height; the legs swing opposite each other.
        let phase = std::f64::consts::TAU * s.travelled_m / (0.8 * b.height);
        let swing = b.swing * phase.sin();
        for (side, fore) in [(1.0, swing), (-1.0, -swing)] {
            out.push(Primitive::Cylinder {
                centre: at(fore, side * b.leg_dy),
                z_range: [z0, z0 + b.hip_z],
                radius: b.leg_r,
            });
        }
        let [t0, t1] = b.torso_z;
        out.push(Primitive::Ellipsoid {
            centre: [s.x_m, s.y_m, z0 + (t0 + t1) / 2.0],
            radii: [b.depth / 2.0, b.width / 2.0, (t1 - t0) / 2.0],
            yaw: s.yaw_rad,
        });
        let head_z = b.height - b.head[2];
        out.push(Primitive::Cylinder {
            centre: [s.x_m, s.y_m],
            z_range: [z0 + t1 - 0.05 * b.height, z0 + head_z],
            radius: b.neck_r,
        });
        out.push(Primitive::Ellipsoid {
            centre: [s.x_m, s.y_m, z0 + head_z],
            radii: b.head,
            yaw: s.yaw_rad,
        });
    }
}
