//! Oriented boxes in the ground plane (bird's-eye view) and their overlap: intersection over
//! union (IoU) and generalised IoU (GIoU, Rezatofighi et al. 2019), as AB3DMOT and SimpleTrack
//! score box pairs.
//!
//! In: two boxes, each a centre (m), a length along its heading, a width across it (m) and the
//! heading (rad, counter-clockwise from +x). Out: IoU in [0, 1]; GIoU in (−1, 1], which keeps
//! telling apart two boxes that do not overlap by how far apart they are. The polygon
//! intersection and the convex hull are `geo`'s.

use geo::{Area, BooleanOps, ConvexHull, Coord, LineString, MultiPolygon, Polygon};

/// A rectangle in the ground plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientedBox {
    /// Centre, metres.
    pub centre_m: [f64; 2],
    /// Extent along the heading, metres.
    pub length_m: f64,
    /// Extent across the heading, metres.
    pub width_m: f64,
    /// Heading of the length axis, radians, counter-clockwise from +x.
    pub heading_rad: f64,
}

impl OrientedBox {
    /// The four corners, counter-clockwise.
    pub fn corners(&self) -> [[f64; 2]; 4] {
        let (s, c) = self.heading_rad.sin_cos();
        let (hl, hw) = (0.5 * self.length_m, 0.5 * self.width_m);
        let at = |a: f64, b: f64| {
            [
                self.centre_m[0] + a * c - b * s,
                self.centre_m[1] + a * s + b * c,
            ]
        };
        [at(hl, hw), at(-hl, hw), at(-hl, -hw), at(hl, -hw)]
    }

    /// Area, m².
    pub fn area_m2(&self) -> f64 {
        self.length_m * self.width_m
    }

    fn polygon(&self) -> Polygon<f64> {
        let ring: Vec<Coord<f64>> = self
            .corners()
            .iter()
            .map(|p| Coord { x: p[0], y: p[1] })
            .collect();
        Polygon::new(LineString::from(ring), Vec::new())
    }

    /// Radius of the circle around the centre that holds the box, metres.
    fn radius_m(&self) -> f64 {
        0.5 * self.length_m.hypot(self.width_m)
    }
}

/// Area of the intersection of two boxes, m² (0 when they do not overlap or one is degenerate).
pub fn intersection_m2(a: &OrientedBox, b: &OrientedBox) -> f64 {
    let d = (a.centre_m[0] - b.centre_m[0]).hypot(a.centre_m[1] - b.centre_m[1]);
    // Boxes whose bounding circles are apart cannot meet: skip the polygon clipping.
    if d >= a.radius_m() + b.radius_m() || a.area_m2() <= 0.0 || b.area_m2() <= 0.0 {
        return 0.0;
    }
    a.polygon().intersection(&b.polygon()).unsigned_area()
}

/// Intersection over union in [0, 1] (0 when either box has no area). The tracker scores pairs
/// by [`giou`]; plain IoU is kept for the tests, whose hand-computed cases are stated in it.
#[cfg(test)]
pub fn iou(a: &OrientedBox, b: &OrientedBox) -> f64 {
    let inter = intersection_m2(a, b);
    let union = a.area_m2() + b.area_m2() - inter;
    if union > 0.0 {
        (inter / union).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// Generalised IoU: `IoU − (C − U) / C` with `C` the area of the convex hull of both boxes and
/// `U` their union; in (−1, 1], 1 for identical boxes, towards −1 as they move apart.
pub fn giou(a: &OrientedBox, b: &OrientedBox) -> f64 {
    let inter = intersection_m2(a, b);
    let union = a.area_m2() + b.area_m2() - inter;
    if union <= 0.0 {
        return -1.0;
    }
    let both = MultiPolygon::new(vec![a.polygon(), b.polygon()]);
    let hull = both.convex_hull().unsigned_area().max(union);
    inter / union - (hull - union) / hull
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_4;

    fn bx(x: f64, y: f64, l: f64, w: f64, h: f64) -> OrientedBox {
        OrientedBox {
            centre_m: [x, y],
            length_m: l,
            width_m: w,
            heading_rad: h,
        }
    }

    #[test]
    fn iou_of_hand_computed_cases() {
        let a = bx(0.0, 0.0, 4.0, 2.0, 0.0);
        assert!((iou(&a, &a) - 1.0).abs() < 1e-12);
        assert!((giou(&a, &a) - 1.0).abs() < 1e-12);
        // Shifted by 1 m along the length: intersection 3 × 2 = 6, union 8 + 8 − 6 = 10.
        let b = bx(1.0, 0.0, 4.0, 2.0, 0.0);
        assert!((iou(&a, &b) - 0.6).abs() < 1e-12);
        // Hull 5 × 2 = 10 = union: GIoU = IoU.
        assert!((giou(&a, &b) - 0.6).abs() < 1e-12);
        // The same box turned by 180° is the same rectangle.
        let c = bx(0.0, 0.0, 4.0, 2.0, std::f64::consts::PI);
        assert!((iou(&a, &c) - 1.0).abs() < 1e-9);
        // A 2 × 2 square and the same square turned 45°: the intersection is the regular
        // octagon of inradius 1, area 8(√2 − 1); union 8 − that.
        let s = bx(0.0, 0.0, 2.0, 2.0, 0.0);
        let r = bx(0.0, 0.0, 2.0, 2.0, FRAC_PI_4);
        let oct = 8.0 * (2f64.sqrt() - 1.0);
        // geo's boolean operations snap the vertices to a fixed-point grid (i_overlay): the
        // area is exact to about 1e-9 here.
        let e = iou(&s, &r) - oct / (8.0 - oct);
        assert!(e.abs() < 1e-8, "{e}");
    }

    #[test]
    fn giou_keeps_ranking_boxes_that_do_not_overlap() {
        let a = bx(0.0, 0.0, 2.0, 2.0, 0.0);
        // 1 m gap: union 8, hull 4 × 2... the hull of [−1, 1] and [2, 4] along x is 5 × 2 = 10.
        let near = bx(3.0, 0.0, 2.0, 2.0, 0.0);
        let far = bx(6.0, 0.0, 2.0, 2.0, 0.0);
        assert_eq!(iou(&a, &near), 0.0);
        assert!((giou(&a, &near) - (0.0 - (10.0 - 8.0) / 10.0)).abs() < 1e-12);
        assert!(giou(&a, &far) < giou(&a, &near));
        assert!(giou(&a, &far) > -1.0);
        // A degenerate box has no area: no overlap, the worst GIoU.
        let flat = bx(0.0, 0.0, 2.0, 0.0, 0.0);
        assert_eq!(iou(&a, &flat), 0.0);
        assert_eq!(giou(&flat, &flat), -1.0);
    }
}
