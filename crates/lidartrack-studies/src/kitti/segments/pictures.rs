//! Pictures of a KITTI run (SVG, `plots` feature): the top view of the tracks over the drive
//! (world frame, one colour per identity, the labelled objects' paths in grey beside them), and
//! per-frame views of chosen frames (vehicle frame: points, segments, track boxes with ids,
//! labelled boxes).

use std::collections::{BTreeMap, HashMap};
use std::ops::Range;
use std::path::Path;

use super::box_fit::{fit_box, FittedBox};
use super::report::LabelBox;
use crate::kitti::dataset::{cam_to_world, Calib, KittiObject, Sequence};
use crate::plots::kitti::{FrameView, NamedPath};
use lidartrack::detect::GroundFilter;
#[cfg(not(feature = "plots"))]
use lidartrack::error::Error;
use lidartrack::error::Result;
use lidartrack::eval::Row;
use lidartrack::pipeline::{Frame, FrameSink};

/// The footprint corners of a box, in order round it.
fn footprint(b: &FittedBox) -> [(f64, f64); 4] {
    let (s, c) = b.heading_rad.sin_cos();
    let (hl, hw) = (0.5 * b.dims_hwl[2], 0.5 * b.dims_hwl[1]);
    [(hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)]
        .map(|(u, v)| (b.centre_m[0] + c * u - s * v, b.centre_m[1] + s * u + c * v))
}

#[cfg(not(feature = "plots"))]
fn no_plots() -> Error {
    Error::invalid(
        "pictures",
        "lidartrack was built without the `plots` feature",
    )
}

/// Draws the top view of the drive: `tracks` (world-frame rows of the tracks; those with a row
/// in `moving` in colour, the others grey) and the labelled people and vehicles of `labels`
/// within `range`, with the vehicle's path.
pub fn top_view(
    path: &Path,
    seq: &Sequence,
    labels: &[KittiObject],
    tracks: &[Row],
    moving: &[KittiObject],
    range: &Range<i64>,
) -> Result<()> {
    let moving_ids: std::collections::BTreeSet<i64> = moving.iter().map(|o| o.track_id).collect();
    let mut by_id: BTreeMap<i64, Vec<(f64, f64)>> = BTreeMap::new();
    for r in tracks {
        by_id.entry(r.id).or_default().push((r.x_m, r.y_m));
    }
    // Tracks of fewer than 3 rows are clutter in a picture of the whole drive.
    by_id.retain(|_, v| v.len() >= 3);
    let mut label_paths: BTreeMap<i64, NamedPath> = BTreeMap::new();
    for o in labels {
        if crate::kitti::agnostic::Group::of_type(&o.class).is_none() {
            continue;
        }
        let pose = seq.pose(o.frame)?;
        let (xy, _) = cam_to_world(&seq.calib, pose, o.loc_cam);
        let e = label_paths.entry(o.track_id).or_insert_with(|| NamedPath {
            label: format!("{} {}", o.class, o.track_id),
            points: Vec::new(),
        });
        e.points.push((xy[0], xy[1]));
    }
    let labels: Vec<NamedPath> = label_paths.into_values().collect();
    let vehicle: Vec<(f64, f64)> = seq.poses[range.start as usize..range.end as usize]
        .iter()
        .map(|p| (p.x_m, p.y_m))
        .collect();
    let n_moving = by_id.keys().filter(|id| moving_ids.contains(id)).count();
    let title = format!(
        "KITTI tracking {:04}, frames {}..{}: {} tracks of 3 rows or more, {} flagged moving \
         (coloured, numbered), the others light grey; labelled objects (broad grey)",
        seq.seq,
        range.start,
        range.end,
        by_id.len(),
        n_moving
    );
    #[cfg(feature = "plots")]
    {
        crate::plots::kitti::drive_top_view_svg(
            path,
            &title,
            &by_id,
            &moving_ids,
            &labels,
            &vehicle,
        )
    }
    #[cfg(not(feature = "plots"))]
    {
        let _ = (path, title, vehicle, labels, moving_ids, n_moving);
        Err(no_plots())
    }
}

/// A [`FrameSink`] that keeps what the chosen frames' pictures show (the tracks of one tracker,
/// 0 unless [`FrameViewSink::for_tracker`] says otherwise).
pub struct FrameViewSink {
    labels: HashMap<i64, Vec<LabelBox>>,
    first_frame: i64,
    wanted: Vec<i64>,
    ground: GroundFilter,
    params: lidartrack::detect::GroundParams,
    mask: Vec<bool>,
    views: Vec<(i64, FrameView)>,
    tracker: usize,
}

impl FrameViewSink {
    /// Keeps the frames `wanted` (KITTI frame numbers) of a run starting at `first_frame`,
    /// whose detector has the configuration `detection`.
    pub fn new(
        calib: &Calib,
        labels: &[KittiObject],
        first_frame: i64,
        wanted: &[i64],
        detection: &lidartrack::detect::DetectionConfig,
    ) -> Self {
        Self {
            labels: LabelBox::by_frame(calib, labels.iter().filter(|o| wanted.contains(&o.frame))),
            first_frame,
            wanted: wanted.to_vec(),
            ground: GroundFilter::new(),
            params: detection.ground_params(),
            mask: Vec::new(),
            views: Vec::new(),
            tracker: 0,
        }
    }

    /// Draws the tracks of the pipeline's tracker `i` (default 0).
    pub fn for_tracker(mut self, i: usize) -> Self {
        self.tracker = i;
        self
    }

    /// Writes `frame_NNNNNN.svg` into `dir` for each kept frame.
    pub fn write(&self, dir: &Path) -> Result<()> {
        #[cfg(feature = "plots")]
        for (frame, view) in &self.views {
            let path = dir.join(format!("frame_{frame:06}.svg"));
            crate::plots::kitti::frame_view_svg(&path, view, (0.0, 50.0), (-25.0, 25.0))?;
        }
        #[cfg(not(feature = "plots"))]
        if !self.views.is_empty() {
            let _ = dir;
            return Err(no_plots());
        }
        Ok(())
    }
}

impl FrameSink for FrameViewSink {
    fn frame(&mut self, frame: &Frame) -> Result<()> {
        let kitti_frame = self.first_frame + frame.index as i64;
        let Some(scan) = frame.scan else {
            return Ok(());
        };
        if !self.wanted.contains(&kitti_frame) {
            return Ok(());
        }
        // The detector's ground flags are not part of the frame: the same filter again.
        self.ground
            .set_bounded_descent(lidartrack::detect::ground::bounded_descent_for(scan.sensor));
        self.ground
            .classify(&scan.points, &self.params, &mut self.mask);
        let mut in_segment = vec![false; scan.points.len()];
        let mut view = FrameView {
            title: format!(
                "frame {kitti_frame}: {} segments, {} confirmed tracks observed",
                frame.segments_of(self.tracker).len(),
                frame
                    .tracks_of(self.tracker)
                    .iter()
                    .filter(|t| t.is_confirmed() && t.last_observation.is_some())
                    .count()
            ),
            ..FrameView::default()
        };
        for s in frame.segments_of(self.tracker) {
            let mut pts = Vec::with_capacity(s.point_indices.len());
            for &i in &s.point_indices {
                let p = &scan.points[i as usize];
                in_segment[i as usize] = true;
                pts.push((f64::from(p.x), f64::from(p.y)));
            }
            view.segments.push(pts);
        }
        for (i, p) in scan.points.iter().enumerate() {
            let xy = (f64::from(p.x), f64::from(p.y));
            if self.mask[i] {
                // Every third ground return is enough to see the road.
                if i % 3 == 0 {
                    view.ground.push(xy);
                }
            } else if !in_segment[i] {
                view.points.push(xy);
            }
        }
        for t in frame.tracks_of(self.tracker) {
            let (true, Some(j)) = (t.is_confirmed(), t.last_observation) else {
                continue;
            };
            let Some(s) = frame.segments_of(self.tracker).get(j) else {
                continue;
            };
            if let Some(b) = fit_box(&scan.points, &s.point_indices, None) {
                view.tracks.push((t.id as i64, footprint(&b), t.moving));
            }
        }
        for l in self
            .labels
            .get(&kitti_frame)
            .map(Vec::as_slice)
            .unwrap_or(&[])
        {
            view.labels
                .push((format!("{} {}", l.class, l.id), footprint(&l.b)));
        }
        self.views.push((kitti_frame, view));
        Ok(())
    }
}
