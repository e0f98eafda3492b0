//! The frame sinks of a KITTI run: each tracker's result rows ([`SegmentRowsSink`] into
//! [`TrackRows`]: KITTI rows of confirmed, observed tracks, those flagged moving, world-frame
//! rows) and the detection reports against the labels ([`ReportSink`]: by points and by boxes).
//! In: the pipeline's frames. Out: the rows and reports, read by [`super::sequence`].

use std::collections::HashMap;

use super::box_fit::{fit_box, result_row, ExtentMemory, FittedBox};
use super::box_report::BoxReport;
use super::motion_report::MotionReport;
use super::report::{DetectionReport, LabelBox};
use crate::kitti::dataset::{Calib, KittiObject};
use lidartrack::classify::SemanticClass;
use lidartrack::detect::GroundFilter;
use lidartrack::error::{Error, Result};
use lidartrack::eval::Row;
use lidartrack::pipeline::{Frame, FrameSink};
use lidartrack::track::Track;
use lidartrack::types::Pose;

/// Result rows of one tracker: every confirmed, observed track's row and those flagged moving;
/// and the world-frame rows (track id, box centre) for pictures.
#[derive(Debug, Clone, Default)]
pub(super) struct TrackRows {
    /// Every row.
    pub all: Vec<KittiObject>,
    /// Rows of tracks flagged moving in their frame.
    pub moving: Vec<KittiObject>,
    /// `frame,id,x,y` of every row, world frame, metres.
    pub world: Vec<Row>,
}

impl TrackRows {
    pub(super) fn push(&mut self, pose: &Pose, track: &Track, b: &FittedBox, row: KittiObject) {
        let (x, y) = pose.vehicle_to_world(b.centre_m[0], b.centre_m[1]);
        self.world.push(Row {
            frame: row.frame,
            id: row.track_id,
            x_m: x,
            y_m: y,
        });
        if track.moving {
            self.moving.push(row.clone());
        }
        self.all.push(row);
    }
}

/// The heading a track's velocity suggests in the vehicle frame of `pose`, when it moves faster
/// than 0.5 m/s.
fn velocity_heading(track: &Track, pose: &Pose) -> Option<f64> {
    let [vx, vy] = track.velocity_mps();
    (vx.hypot(vy) > 0.5).then(|| vy.atan2(vx) - pose.yaw_rad)
}

/// The share of a track's frames in which it was observed, in (0, 1].
fn observed_share(track: &Track) -> f64 {
    track.hits as f64 / (track.age_frames + 1) as f64
}

/// The class a track's rows are written as: a moving track is a person or a vehicle, whichever
/// its segments make more likely (what moves is not a wall); a still one only when its class
/// reaches probability `decided`; `None`: no row.
pub(super) fn row_class(track: &Track, decided: f64) -> Option<SemanticClass> {
    let p = track.class.probabilities();
    let (person, vehicle) = (
        SemanticClass::Person.index(),
        SemanticClass::Vehicle.index(),
    );
    if track.moving {
        return Some(if p[person] >= p[vehicle] {
            SemanticClass::Person
        } else {
            SemanticClass::Vehicle
        });
    }
    [SemanticClass::Person, SemanticClass::Vehicle]
        .into_iter()
        .find(|c| track.class.is(*c, decided))
}

/// A [`FrameSink`] that writes the KITTI rows of one tracker's tracks from segment frames.
pub(super) struct SegmentRowsSink<'a> {
    calib: &'a Calib,
    first_frame: i64,
    tracker: usize,
    memory: Option<ExtentMemory>,
    decided: f64,
    /// The rows so far.
    pub rows: TrackRows,
    /// The rows of tracks whose most likely class is person (type `Pedestrian`), then vehicle
    /// (type `Car`), so far.
    pub by_class: [TrackRows; 2],
}

impl<'a> SegmentRowsSink<'a> {
    /// Rows of tracker `tracker` of a pipeline whose frame 0 is KITTI frame `first_frame`;
    /// with `amodal`, each track's amodal box ([`ExtentMemory`]) instead of its segment's.
    pub(super) fn new(
        calib: &'a Calib,
        first_frame: i64,
        tracker: usize,
        amodal: bool,
        decided: f64,
    ) -> Self {
        Self {
            decided,
            calib,
            first_frame,
            tracker,
            memory: amodal.then(ExtentMemory::new),
            rows: TrackRows::default(),
            by_class: Default::default(),
        }
    }
}

impl FrameSink for SegmentRowsSink<'_> {
    fn frame(&mut self, frame: &Frame) -> Result<()> {
        let scan = frame
            .scan
            .ok_or_else(|| Error::invalid("KITTI rows", "a segment frame without its scan"))?;
        let kitti_frame = self.first_frame + frame.index as i64;
        for t in frame.tracks_of(self.tracker) {
            let (true, Some(j)) = (t.is_confirmed(), t.last_observation) else {
                continue;
            };
            let seg = frame.segments_of(self.tracker).get(j).ok_or_else(|| {
                Error::invalid("KITTI rows", format!("track {} names no segment {j}", t.id))
            })?;
            let heading = velocity_heading(t, &frame.ego);
            let Some(mut b) = fit_box(&scan.points, &seg.point_indices, heading) else {
                continue;
            };
            if let Some(m) = &mut self.memory {
                b = m.amodal(t.id, &b, heading);
            }
            let mut row = result_row(self.calib, kitti_frame, t.id as i64, &b, observed_share(t));
            let k = match row_class(t, self.decided) {
                Some(SemanticClass::Person) => Some((0, "Pedestrian")),
                Some(SemanticClass::Vehicle) => Some((1, "Car")),
                _ => None,
            };
            if let Some((k, name)) = k {
                row.class = name.to_string();
                self.by_class[k].push(&frame.ego, t, &b, row.clone());
            }
            self.rows.push(&frame.ego, t, &b, row);
        }
        if let Some(m) = &mut self.memory {
            // Track ids are never reused, so a deleted track's extent is never needed again.
            // A tracker holds at most a few hundred tracks: a scan per remembered id is cheaper
            // than building a set each frame.
            let tracks = frame.tracks_of(self.tracker);
            m.retain(|id| tracks.iter().any(|t| t.id == id));
        }
        Ok(())
    }
}

/// A [`FrameSink`] that adds every frame to a [`DetectionReport`]; it recomputes the ground
/// flags with the detector's own filter and parameters (the frame does not carry them).
pub(super) struct ReportSink<'a> {
    calib: &'a Calib,
    labels: HashMap<i64, Vec<LabelBox>>,
    first_frame: i64,
    ground: GroundFilter,
    params: lidartrack::detect::GroundParams,
    ground_removal: bool,
    mask: Vec<bool>,
    boxes: Vec<FittedBox>,
    /// The report so far.
    pub report: DetectionReport,
    /// The same segments by the box rule, so far.
    pub box_report: BoxReport,
    /// Their motion evidence against the labelled objects' motion, so far.
    pub motion_report: MotionReport,
    /// Each labelled object's world speed by `(frame, id)`, m/s.
    speeds: HashMap<(i64, i64), f64>,
}

impl<'a> ReportSink<'a> {
    /// A report against `labels` (label rows of the sequence, whose world speeds are
    /// `speeds`) for frames from `first_frame`.
    pub(super) fn new(
        calib: &'a Calib,
        labels: &[KittiObject],
        speeds: HashMap<(i64, i64), f64>,
        first_frame: i64,
        cfg: &lidartrack::config::Config,
    ) -> Self {
        let detection = &cfg.detection;
        Self {
            calib,
            labels: LabelBox::by_frame(calib, labels),
            first_frame,
            ground: GroundFilter::new(),
            params: detection.ground_params(),
            ground_removal: detection.ground_removal,
            mask: Vec::new(),
            boxes: Vec::new(),
            report: DetectionReport::default(),
            box_report: BoxReport::new("segments"),
            motion_report: MotionReport::new(&cfg.tracking),
            speeds,
        }
    }
}

impl FrameSink for ReportSink<'_> {
    fn frame(&mut self, frame: &Frame) -> Result<()> {
        let Some(scan) = frame.scan else {
            return Ok(());
        };
        if self.ground_removal {
            self.ground
                .set_bounded_descent(lidartrack::detect::ground::bounded_descent_for(scan.sensor));
            self.ground
                .classify(&scan.points, &self.params, &mut self.mask);
        } else {
            self.mask.clear();
            self.mask.resize(scan.points.len(), false);
        }
        let kitti_frame = self.first_frame + frame.index as i64;
        let labels = self
            .labels
            .get(&kitti_frame)
            .map(Vec::as_slice)
            .unwrap_or(&[]);
        let segs: Vec<&[u32]> = frame
            .segments
            .iter()
            .map(|s| s.point_indices.as_slice())
            .collect();
        self.report
            .add_frame(labels, &scan.points, &self.mask, &segs, self.calib);
        self.boxes.clear();
        self.boxes.extend(
            segs.iter()
                .filter_map(|idx| fit_box(&scan.points, idx, None)),
        );
        self.box_report.add_frame(labels, &self.boxes, self.calib);
        self.motion_report.add_frame(
            kitti_frame,
            labels,
            &self.speeds,
            &scan.points,
            &segs,
            frame.motion,
        );
        Ok(())
    }
}
