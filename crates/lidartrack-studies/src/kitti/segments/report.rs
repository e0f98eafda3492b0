//! Detection quality of segments against KITTI's labelled 3D boxes, before any tracking: per
//! labelled object whether a segment covers it, by range and group; how often one object
//! splits into several segments or one segment merges several objects; how many segments
//! have no label; and how the ground removal treats the labelled objects' points.
//!
//! Rules (all in the velodyne frame, metres):
//! - A point is **inside** a labelled box when it lies within the box's footprint grown by
//!   [`BOX_MARGIN_M`] on every side and between the box's bottom and top, each moved out by the
//!   same margin (labels are drawn by hand; KITTI's own point-in-box counts use no margin).
//! - A segment **belongs** to the labelled object that holds more than half of its points; a
//!   segment with no such object is **unlabelled** (a pole, a wall, a tree, or an object KITTI
//!   did not label: only objects in the camera's view are labelled, so unlabelled segments are
//!   counted inside and outside the view apart).
//! - An object is **covered** when a segment belongs to it; **split** when two or more do;
//!   **merged** when a segment that belongs to it, or to no object, also holds at least
//!   [`MERGE_MIN_POINTS`] points of another object (two objects in one segment).
//! - An object's **range** is the horizontal distance of its box centre from the sensor; it is
//!   **visible** with at least [`VISIBLE_MIN_POINTS`] points inside (a segment needs 20).
//! - **Object points taken as ground**: points inside a box higher than [`GROUND_CHECK_M`] above
//!   its bottom that the ground removal flagged (the road under a box is ground, the body not).
//!
//! Labelled objects of neither group (Misc) count only for the unlabelled rule, not in the
//! coverage table.

use std::collections::HashMap;
use std::ops::AddAssign;

use nalgebra::Vector4;

use super::box_fit::FittedBox;
use crate::kitti::agnostic::{Group, IMAGE_SIZE_PX, MIN_DEPTH_M};
use crate::kitti::dataset::{self as kt, Calib, KittiObject};
use lidartrack::types::Point;

/// Margin added to every side of a labelled box when testing points, metres.
pub const BOX_MARGIN_M: f64 = 0.1;
/// Points of a second object in one segment that make it a merge.
pub const MERGE_MIN_POINTS: usize = 10;
/// Points inside its box for an object to count as visible to the sensor.
pub const VISIBLE_MIN_POINTS: usize = 20;
/// Height above a box's bottom from which its points should not be ground, metres.
pub const GROUND_CHECK_M: f64 = 0.3;
/// Upper edges of the range bins, metres (the last bin is open).
const RANGE_BINS_M: [f64; 4] = [10.0, 20.0, 30.0, 50.0];
/// Names of the range bins.
pub const RANGE_BIN_NAMES: [&str; 5] = ["0-10 m", "10-20 m", "20-30 m", "30-50 m", ">50 m"];

/// A labelled object's box in the velodyne frame.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelBox {
    /// Frame.
    pub frame: i64,
    /// Track id of the label.
    pub id: i64,
    /// KITTI type as written.
    pub class: String,
    /// Its group, if any.
    pub group: Option<Group>,
    /// The box.
    pub b: FittedBox,
}

impl LabelBox {
    /// The box of a label row (camera frame) in the velodyne frame; `None` for DontCare.
    pub fn from_label(calib: &Calib, o: &KittiObject) -> Option<Self> {
        if o.class.eq_ignore_ascii_case("dontcare") {
            return None;
        }
        let v = calib.point_cam_to_velo(o.loc_cam);
        Some(Self {
            frame: o.frame,
            id: o.track_id,
            class: o.class.clone(),
            group: Group::of_type(&o.class),
            b: FittedBox {
                centre_m: [v[0], v[1]],
                bottom_z_m: v[2],
                dims_hwl: o.dims_hwl,
                heading_rad: kt::rot_y_to_velo_yaw(o.rot_y),
            },
        })
    }

    /// The boxes of label rows by frame (DontCare rows dropped).
    pub fn by_frame<'a>(
        calib: &Calib,
        labels: impl IntoIterator<Item = &'a KittiObject>,
    ) -> HashMap<i64, Vec<LabelBox>> {
        let mut by_frame: HashMap<i64, Vec<LabelBox>> = HashMap::new();
        for l in labels
            .into_iter()
            .filter_map(|o| LabelBox::from_label(calib, o))
        {
            by_frame.entry(l.frame).or_default().push(l);
        }
        by_frame
    }

    /// Whether a velodyne-frame point lies inside the box grown by `margin_m`.
    pub fn contains(&self, p: &Point, margin_m: f64) -> bool {
        let b = &self.b;
        let z = f64::from(p.z);
        if z < b.bottom_z_m - margin_m || z > b.bottom_z_m + b.dims_hwl[0] + margin_m {
            return false;
        }
        b.footprint_holds([f64::from(p.x), f64::from(p.y)], margin_m)
    }

    /// Horizontal range of the box centre from the sensor, metres.
    pub fn range_m(&self) -> f64 {
        self.b.centre_m[0].hypot(self.b.centre_m[1])
    }
}

/// The range bin of a range, index into [`RANGE_BIN_NAMES`].
pub fn range_bin(range_m: f64) -> usize {
    RANGE_BINS_M.partition_point(|&edge| edge <= range_m)
}

/// Counts of one (group, range bin) cell of the coverage table, over labelled object-frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CoverageCell {
    /// Labelled objects (one per object per frame).
    pub objects: usize,
    /// Of those, with at least [`VISIBLE_MIN_POINTS`] points inside.
    pub visible: usize,
    /// Covered by a segment.
    pub covered: usize,
    /// Visible and covered.
    pub visible_covered: usize,
    /// Split into two or more segments.
    pub split: usize,
    /// In a segment with another object.
    pub merged: usize,
}

impl AddAssign for CoverageCell {
    fn add_assign(&mut self, o: Self) {
        self.objects += o.objects;
        self.visible += o.visible;
        self.covered += o.covered;
        self.visible_covered += o.visible_covered;
        self.split += o.split;
        self.merged += o.merged;
    }
}

/// A row of range bins summed.
pub(super) fn total<C: Copy + Default + AddAssign>(row: &[C; 5]) -> C {
    let mut t = C::default();
    for c in row {
        t += *c;
    }
    t
}

/// The rows of a coverage table, as both reports print them: per group its range bins, then
/// `all`, leaving out cells without objects (`objects` counts a cell's).
pub(super) fn table_rows<C: Copy + Default + AddAssign>(
    coverage: &[[C; 5]; 2],
    objects: impl Fn(&C) -> usize,
) -> Vec<(Group, &'static str, C)> {
    let mut rows = Vec::new();
    for group in Group::ALL {
        let row = &coverage[group.index()];
        for (name, c) in RANGE_BIN_NAMES
            .into_iter()
            .zip(row.iter().copied())
            .chain(std::iter::once(("all", total(row))))
        {
            if objects(&c) > 0 {
                rows.push((group, name, c));
            }
        }
    }
    rows
}

/// `a` of `b` in percent as the tables print it (`-` for none of none).
pub(super) fn pct(a: usize, b: usize) -> String {
    if b == 0 {
        "    -".to_string()
    } else {
        format!("{:5.1}", 100.0 * a as f64 / b as f64)
    }
}

/// The detection report of a run (see the module docs).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DetectionReport {
    /// Frames looked at.
    pub frames: usize,
    /// `[group][range bin]`, groups in [`Group::ALL`] order.
    pub coverage: [[CoverageCell; 5]; 2],
    /// Segments over all frames.
    pub segments: usize,
    /// Segments that belong to a labelled object of either group.
    pub segments_on_objects: usize,
    /// Segments that belong to a labelled object of no group (Misc and the like).
    pub segments_on_other_labels: usize,
    /// Unlabelled segments whose centre lies in image 2 (where KITTI labels).
    pub unlabelled_in_view: usize,
    /// Unlabelled segments outside image 2.
    pub unlabelled_out_of_view: usize,
    /// Points inside labelled boxes higher than [`GROUND_CHECK_M`] above their bottom.
    pub object_points_above_check: usize,
    /// Of those, flagged ground.
    pub object_points_taken_as_ground: usize,
    /// Points over all frames.
    pub points: usize,
    /// Of those, flagged ground.
    pub ground_points: usize,
}

impl DetectionReport {
    /// Adds one frame: its labelled boxes (velodyne frame), the scan's points, the ground
    /// flags, the segments' point indices, and the calibration (for the camera's view).
    pub fn add_frame(
        &mut self,
        labels: &[LabelBox],
        points: &[Point],
        ground: &[bool],
        segments: &[&[u32]],
        calib: &Calib,
    ) {
        self.frames += 1;
        self.points += points.len();
        self.ground_points += ground.iter().filter(|g| **g).count();
        // Ground check and visibility: one pass over the points per box, only near the box.
        let mut visible = vec![false; labels.len()];
        for (k, l) in labels.iter().enumerate() {
            let reach = 0.5 * l.b.dims_hwl[1].hypot(l.b.dims_hwl[2]) + BOX_MARGIN_M;
            let mut inside = 0usize;
            for (i, p) in points.iter().enumerate() {
                if (f64::from(p.x) - l.b.centre_m[0]).abs() > reach
                    || (f64::from(p.y) - l.b.centre_m[1]).abs() > reach
                    || !l.contains(p, BOX_MARGIN_M)
                {
                    continue;
                }
                inside += 1;
                if f64::from(p.z) > l.b.bottom_z_m + GROUND_CHECK_M {
                    self.object_points_above_check += 1;
                    if ground.get(i).copied().unwrap_or(false) {
                        self.object_points_taken_as_ground += 1;
                    }
                }
            }
            visible[k] = inside >= VISIBLE_MIN_POINTS;
        }
        // Per segment: its points in each box.
        let mut belongs_to: Vec<Vec<usize>> = vec![Vec::new(); labels.len()];
        let mut merged = vec![false; labels.len()];
        let mut in_box = vec![0usize; labels.len()];
        for seg in segments {
            self.segments += 1;
            in_box.iter_mut().for_each(|c| *c = 0);
            let (mut cx, mut cy, mut cz) = (0.0f64, 0.0f64, 0.0f64);
            for &i in seg.iter() {
                let p = &points[i as usize];
                cx += f64::from(p.x);
                cy += f64::from(p.y);
                cz += f64::from(p.z);
                for (k, l) in labels.iter().enumerate() {
                    if l.contains(p, BOX_MARGIN_M) {
                        in_box[k] += 1;
                        break;
                    }
                }
            }
            let n = seg.len().max(1);
            let owner = (0..labels.len()).find(|&k| 2 * in_box[k] > n);
            let holding: Vec<usize> = (0..labels.len())
                .filter(|&k| in_box[k] >= MERGE_MIN_POINTS)
                .collect();
            if holding.len() >= 2 {
                for &k in &holding {
                    merged[k] = true;
                }
            }
            match owner {
                Some(k) => {
                    belongs_to[k].push(self.segments);
                    if labels[k].group.is_some() {
                        self.segments_on_objects += 1;
                    } else {
                        self.segments_on_other_labels += 1;
                    }
                }
                None => {
                    let c = [cx / n as f64, cy / n as f64, cz / n as f64];
                    if in_view(calib, c) {
                        self.unlabelled_in_view += 1;
                    } else {
                        self.unlabelled_out_of_view += 1;
                    }
                }
            }
        }
        for (k, l) in labels.iter().enumerate() {
            let Some(group) = l.group else { continue };
            let cell = &mut self.coverage[group.index()][range_bin(l.range_m())];
            let covered = !belongs_to[k].is_empty();
            cell.objects += 1;
            cell.visible += usize::from(visible[k]);
            cell.covered += usize::from(covered);
            cell.visible_covered += usize::from(visible[k] && covered);
            cell.split += usize::from(belongs_to[k].len() >= 2);
            cell.merged += usize::from(merged[k]);
        }
    }

    /// The cells of a group summed over the range bins.
    pub fn group_total(&self, group: Group) -> CoverageCell {
        total(&self.coverage[group.index()])
    }

    /// The report as a text table (what `lidartrack kitti --detection-report` prints).
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "point rule (segments: a segment belongs to the labelled object holding more than \
             half its points; a point is inside a box grown by {BOX_MARGIN_M} m)"
        );
        let _ = writeln!(
            s,
            "{:<9} {:<8} {:>7} {:>7} {:>9} {:>10} {:>7} {:>7}",
            "group", "range", "objects", "visible", "covered %", "vis.cov. %", "split %", "merge %"
        );
        for (group, name, c) in table_rows(&self.coverage, |c| c.objects) {
            let _ = writeln!(
                s,
                "{:<9} {:<8} {:>7} {:>7} {:>9} {:>10} {:>7} {:>7}",
                group.name(),
                name,
                c.objects,
                c.visible,
                pct(c.covered, c.objects),
                pct(c.visible_covered, c.visible),
                pct(c.split, c.covered),
                pct(c.merged, c.covered),
            );
        }
        let f = self.frames.max(1) as f64;
        let _ = writeln!(
            s,
            "segments per frame: {:.1} (on labelled people/vehicles {:.1}, on other labels {:.1}, \
             unlabelled in the camera's view {:.1}, outside it {:.1})",
            self.segments as f64 / f,
            self.segments_on_objects as f64 / f,
            self.segments_on_other_labels as f64 / f,
            self.unlabelled_in_view as f64 / f,
            self.unlabelled_out_of_view as f64 / f
        );
        let _ = writeln!(
            s,
            "ground: {:.1} % of the points; points of labelled objects more than {} m above \
             their box's bottom taken as ground: {} of {} ({:.2} %)",
            100.0 * self.ground_points as f64 / self.points.max(1) as f64,
            GROUND_CHECK_M,
            self.object_points_taken_as_ground,
            self.object_points_above_check,
            100.0 * self.object_points_taken_as_ground as f64
                / self.object_points_above_check.max(1) as f64
        );
        s
    }
}

/// Whether a velodyne-frame point projects into image 2 (the rule's field of view).
pub fn in_view(calib: &Calib, p_velo: [f64; 3]) -> bool {
    let c = calib.point_velo_to_cam(p_velo);
    if c[2] <= MIN_DEPTH_M {
        return false;
    }
    let q = calib.p[2] * Vector4::new(c[0], c[1], c[2], 1.0);
    let (u, v) = (q[0] / q[2], q[1] / q[2]);
    (0.0..IMAGE_SIZE_PX[0]).contains(&u) && (0.0..IMAGE_SIZE_PX[1]).contains(&v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn label(id: i64, x: f64, y: f64, group: Group) -> LabelBox {
        LabelBox {
            frame: 0,
            id,
            class: match group {
                Group::People => "Pedestrian".into(),
                Group::Vehicles => "Car".into(),
            },
            group: Some(group),
            b: FittedBox {
                centre_m: [x, y],
                bottom_z_m: -1.7,
                dims_hwl: [1.6, 1.0, 1.0],
                heading_rad: 0.0,
            },
        }
    }

    fn column(x: f64, y: f64, n: usize) -> Vec<Point> {
        (0..n)
            .map(|k| Point::from_xyz(x as f32, y as f32, (-1.2 + 0.02 * k as f64) as f32, 0.0))
            .collect()
    }

    #[test]
    fn cover_split_merge_and_unlabelled() {
        // Object 1 at 5 m (two segments: split), objects 2 and 3 side by side at 15 m in one
        // segment (merged), a pole at 8 m with no label.
        let labels = vec![
            label(1, 5.0, 0.0, Group::People),
            label(2, 15.0, 2.0, Group::People),
            label(3, 15.0, 2.9, Group::Vehicles),
        ];
        let mut pts = column(5.0, 0.2, 30);
        pts.extend(column(5.0, -0.2, 30));
        pts.extend(column(15.0, 2.0, 30));
        pts.extend(column(15.0, 2.9, 20));
        pts.extend(column(8.0, -3.0, 30));
        let seg = |a: u32, b: u32| (a..b).collect::<Vec<u32>>();
        let segs = [seg(0, 30), seg(30, 60), seg(60, 110), seg(110, 140)];
        let refs: Vec<&[u32]> = segs.iter().map(|s| s.as_slice()).collect();
        let ground = vec![false; pts.len()];
        let calib = identity_calib();
        let mut r = DetectionReport::default();
        r.add_frame(&labels, &pts, &ground, &refs, &calib);
        let people = r.group_total(Group::People);
        assert_eq!((people.objects, people.covered, people.split), (2, 2, 1));
        assert_eq!(people.merged, 1);
        let vehicles = r.group_total(Group::Vehicles);
        // Object 3 holds 20 of the merged segment's 50 points: merged, but not its owner.
        assert_eq!((vehicles.covered, vehicles.merged), (0, 1));
        assert_eq!(r.coverage[0][range_bin(5.0)].split, 1);
        assert_eq!(r.unlabelled_in_view + r.unlabelled_out_of_view, 1);
        assert_eq!(r.segments_on_objects, 3);
        assert_eq!(range_bin(9.99), 0);
        assert_eq!(range_bin(10.0), 1);
        assert_eq!(range_bin(75.0), 4);
    }

    fn identity_calib() -> Calib {
        use nalgebra::{Matrix3, Matrix3x4};
        let p2 = Matrix3x4::new(
            700.0, 0.0, 621.0, 0.0, 0.0, 700.0, 187.0, 0.0, 0.0, 0.0, 1.0, 0.0,
        );
        Calib {
            p: [p2; 4],
            r_rect: Matrix3::identity(),
            tr_velo_cam: Matrix3x4::new(
                0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0,
            ),
            tr_imu_velo: Matrix3x4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0),
        }
    }
}
