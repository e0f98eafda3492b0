//! Detection quality by boxes alone, one rule for any detector: the seed method's segments
//! (each as its fitted box) and PointRCNN's boxes are measured against KITTI's labels the same
//! way, so the two can stand side by side. The point rule of [`super::report`] needs a
//! detector's points, which learned boxes do not carry.
//!
//! Rules (velodyne frame, ground plane, metres):
//! - A detection **belongs** to the labelled object whose footprint, grown by
//!   [`super::report::BOX_MARGIN_M`] on every side, holds the detection's centre (the nearest
//!   label centre when several do); a detection with no such object is **unlabelled**, counted
//!   inside and outside the camera's view apart.
//! - An object is **covered** when a detection belongs to it, **split** when two or more do,
//!   **merged** when a detection's own footprint (grown by the same margin) holds its centre
//!   and another labelled object's centre (one box over two objects).
//! - An object is **in gate** when some detection's centre lies within its group's match gate
//!   ([`Group::gate_m`]: 1 m for people, 2 m for vehicles) of its centre: what the tracking
//!   score can match at best. A box on the visible face of a vehicle covers it but may sit
//!   beyond the gate from the labelled centre.
//! - Range and range bins as in [`super::report`].

use std::ops::AddAssign;

use super::box_fit::FittedBox;
use super::report::{in_view, pct, range_bin, table_rows, total, LabelBox, BOX_MARGIN_M};
use crate::kitti::agnostic::Group;

/// Counts of one (group, range bin) cell, over labelled object-frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BoxCell {
    /// Labelled objects (one per object per frame).
    pub objects: usize,
    /// Covered by a detection.
    pub covered: usize,
    /// With a detection centre within the group's gate.
    pub in_gate: usize,
    /// Covered by two or more detections.
    pub split: usize,
    /// Under one detection with another object.
    pub merged: usize,
}

impl AddAssign for BoxCell {
    fn add_assign(&mut self, o: Self) {
        self.objects += o.objects;
        self.covered += o.covered;
        self.in_gate += o.in_gate;
        self.split += o.split;
        self.merged += o.merged;
    }
}

/// The box-rule detection report of a run (see the module docs).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BoxReport {
    /// What the detections are (for the table's title), e.g. "segments".
    pub detector: String,
    /// Frames looked at.
    pub frames: usize,
    /// `[group][range bin]`, groups in [`Group::ALL`] order.
    pub coverage: [[BoxCell; 5]; 2],
    /// Detections over all frames.
    pub detections: usize,
    /// Detections that belong to a labelled person or vehicle.
    pub on_objects: usize,
    /// Detections that belong to a labelled object of no group (Misc and the like).
    pub on_other_labels: usize,
    /// Unlabelled detections whose centre lies in image 2.
    pub unlabelled_in_view: usize,
    /// Unlabelled detections outside image 2.
    pub unlabelled_out_of_view: usize,
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

impl BoxReport {
    /// An empty report for detections described as `detector`.
    pub fn new(detector: &str) -> Self {
        Self {
            detector: detector.to_string(),
            ..Self::default()
        }
    }

    /// Adds one frame: its labelled boxes and the detections' boxes (velodyne frame), and the
    /// calibration (for the camera's view).
    pub fn add_frame(
        &mut self,
        labels: &[LabelBox],
        detections: &[FittedBox],
        calib: &crate::kitti::dataset::Calib,
    ) {
        self.frames += 1;
        let mut owners = vec![0usize; labels.len()];
        let mut in_gate = vec![false; labels.len()];
        let mut merged = vec![false; labels.len()];
        for d in detections {
            self.detections += 1;
            let owner = labels
                .iter()
                .enumerate()
                .filter(|(_, l)| l.b.footprint_holds(d.centre_m, BOX_MARGIN_M))
                .min_by(|(_, a), (_, b)| {
                    distance(a.b.centre_m, d.centre_m)
                        .total_cmp(&distance(b.b.centre_m, d.centre_m))
                })
                .map(|(k, _)| k);
            for (k, l) in labels.iter().enumerate() {
                if let Some(g) = l.group {
                    in_gate[k] |= distance(l.b.centre_m, d.centre_m) <= g.gate_m();
                }
            }
            let under = |l: &LabelBox| d.footprint_holds(l.b.centre_m, BOX_MARGIN_M);
            if labels.iter().filter(|l| under(l)).count() >= 2 {
                for (k, l) in labels.iter().enumerate() {
                    merged[k] |= under(l);
                }
            }
            match owner {
                Some(k) => {
                    owners[k] += 1;
                    if labels[k].group.is_some() {
                        self.on_objects += 1;
                    } else {
                        self.on_other_labels += 1;
                    }
                }
                None => {
                    let c = [
                        d.centre_m[0],
                        d.centre_m[1],
                        d.bottom_z_m + 0.5 * d.dims_hwl[0],
                    ];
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
            cell.objects += 1;
            cell.covered += usize::from(owners[k] >= 1);
            cell.in_gate += usize::from(in_gate[k]);
            cell.split += usize::from(owners[k] >= 2);
            cell.merged += usize::from(merged[k]);
        }
    }

    /// The cells of a group summed over the range bins.
    pub fn group_total(&self, group: Group) -> BoxCell {
        total(&self.coverage[group.index()])
    }

    /// The report as a text table (part of what `lidartrack kitti --detection-report` prints).
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "box rule ({}: a detection's centre inside a labelled box grown by {} m; in gate: \
             a centre within 1 m (people) or 2 m (vehicles) of the labelled centre)",
            self.detector, BOX_MARGIN_M
        );
        let _ = writeln!(
            s,
            "{:<9} {:<8} {:>7} {:>9} {:>9} {:>7} {:>7}",
            "group", "range", "objects", "covered %", "in gate %", "split %", "merge %"
        );
        for (group, name, c) in table_rows(&self.coverage, |c| c.objects) {
            let _ = writeln!(
                s,
                "{:<9} {:<8} {:>7} {:>9} {:>9} {:>7} {:>7}",
                group.name(),
                name,
                c.objects,
                pct(c.covered, c.objects),
                pct(c.in_gate, c.objects),
                pct(c.split, c.covered),
                pct(c.merged, c.covered),
            );
        }
        let f = self.frames.max(1) as f64;
        let _ = writeln!(
            s,
            "detections per frame: {:.1} (on labelled people/vehicles {:.1}, on other labels \
             {:.1}, unlabelled in the camera's view {:.1}, outside it {:.1})",
            self.detections as f64 / f,
            self.on_objects as f64 / f,
            self.on_other_labels as f64 / f,
            self.unlabelled_in_view as f64 / f,
            self.unlabelled_out_of_view as f64 / f
        );
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kitti::dataset::Calib;

    fn boxed(x: f64, y: f64, l: f64, w: f64) -> FittedBox {
        FittedBox {
            centre_m: [x, y],
            bottom_z_m: -1.7,
            dims_hwl: [1.6, w, l],
            heading_rad: 0.0,
        }
    }

    fn label(id: i64, b: FittedBox, class: &str) -> LabelBox {
        LabelBox {
            frame: 0,
            id,
            class: class.into(),
            group: Group::of_type(class),
            b,
        }
    }

    fn calib() -> Calib {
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

    /// Hand-built frame: a 4.4 m van at 15 m seen only on its rear face (a shallow box 2.1 m
    /// before its centre: covered, not in the 2 m gate) plus a strip of its side (split); a
    /// person at 5 m hit at 0.3 m (covered, in gate); two people 0.6 m apart at 8 m under one
    /// wide box (merged); a pole at 12 m with no label, in view; a box behind the sensor.
    #[test]
    fn cover_gate_split_merge_and_unlabelled_by_hand() {
        let labels = vec![
            label(0, boxed(15.0, 0.0, 4.4, 1.9), "Van"),
            label(1, boxed(5.0, 2.0, 0.6, 0.6), "Pedestrian"),
            label(2, boxed(8.0, -2.0, 0.6, 0.6), "Pedestrian"),
            label(3, boxed(8.0, -2.6, 0.6, 0.6), "Cyclist"),
        ];
        let dets = vec![
            boxed(12.9, 0.0, 0.2, 1.8),  // the van's rear face
            boxed(16.8, 0.9, 2.0, 0.25), // a strip of its side, 2.01 m off
            boxed(5.3, 2.0, 0.5, 0.5),   // the person
            boxed(8.0, -2.3, 0.6, 1.4),  // both people at 8 m
            boxed(12.0, 4.0, 0.3, 0.3),  // a pole
            boxed(-6.0, 0.0, 0.5, 0.5),  // behind the sensor
        ];
        let mut r = BoxReport::new("test");
        r.add_frame(&labels, &dets, &calib());
        let v = r.group_total(Group::Vehicles);
        assert_eq!(
            (v.objects, v.covered, v.in_gate, v.split, v.merged),
            (1, 1, 0, 1, 0)
        );
        let p = r.group_total(Group::People);
        // Person 1 covered and in gate; 2 and 3 both covered by the wide box (its centre lies
        // in both grown footprints, nearest wins for ownership: 2 at 0.3 m and 3 at 0.3 m
        // tie, the first is kept) and merged.
        assert_eq!((p.objects, p.in_gate, p.merged), (3, 3, 2));
        assert_eq!(p.covered, 2);
        assert_eq!(r.coverage[1][range_bin(15.0)].objects, 1);
        assert_eq!((r.on_objects, r.on_other_labels), (4, 0));
        assert_eq!((r.unlabelled_in_view, r.unlabelled_out_of_view), (1, 1));
        let t = r.table();
        assert!(
            t.contains("box rule (test") && t.contains("detections per frame: 6.0"),
            "{t}"
        );
    }
}
