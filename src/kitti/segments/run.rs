//! One KITTI tracking sequence end to end: raw scans (or PointRCNN's boxes) in; KITTI result
//! rows of every confirmed track (`OUT/data/SSSS.txt`) and of the tracks flagged moving
//! (`OUT/moving/SSSS.txt`), world-frame track rows, the detection report and the scores under
//! the class-agnostic rule out.
//!
//! Which rows are written: a confirmed track in each frame it is observed in, with its
//! observation's box (a segment's fitted box, or the detection's box) and a score; coasting
//! tracks write nothing. A row goes to `moving/` too when the tracker flags its track moving in
//! that frame ([`crate::track::Track::moving`]; every track starts stationary, so a moving
//! object's first frames are missing there). The score of a segment row is the share of its
//! track's frames in which it was observed (`hits / frames`, in (0, 1]); of a detection row,
//! the detection's PointRCNN score.

use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::box_report::BoxReport;
use super::boxes::{fit_box, result_row, ExtentMemory, OrientedBox};
use super::report::{DetectionReport, LabelBox};
use super::source::KittiScans;
use crate::config::Config;
use crate::detect::GroundFilter;
use crate::error::{Error, Result};
use crate::eval::{self, Metrics, Row};
use crate::kitti::agnostic::{self, AgnosticCounts, Group};
use crate::kitti::dataset::{self as kt, Calib, Detection, DetectionClass, KittiObject, Sequence};
use crate::kitti::presets::{preset, Latency};
use crate::kitti::results;
use crate::pipeline::{run_source, Frame, FrameSink, Pipeline, RunOptions};
use crate::track::{AssociationMode, Observation, Track, TrackingConfig};
use crate::types::{Pose, PoseTrack, SensorModel};

/// Which detections are tracked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DetectorKind {
    /// The seed method on the raw scans: ground removal, RBNN-2, segments.
    Segments,
    /// PointRCNN's boxes of all three classes merged, class dropped; people are scored on a
    /// run with the Pedestrian online preset, vehicles on one with the Car online preset
    /// ([`crate::kitti::presets`]; only the association mode is taken from the configuration).
    PointRcnn,
}

impl DetectorKind {
    /// Name as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            DetectorKind::Segments => "segments",
            DetectorKind::PointRcnn => "pointrcnn",
        }
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct SegmentsOptions {
    /// A folder laid out like KITTI tracking (calib/, oxts/, label_02/, velodyne/SSSS/,
    /// detection/).
    pub data: PathBuf,
    /// Sequence number.
    pub seq: u32,
    /// Frames to run (`None`: every frame with an oxts pose).
    pub frames: Option<Range<i64>>,
    /// Sensor, detection and tracking settings (the association mode is `tracking.association`).
    pub config: Config,
    /// Which detections.
    pub detector: DetectorKind,
    /// Also measure detection quality against the labels (segments: by points and by boxes;
    /// PointRCNN: by boxes).
    pub detection_report: bool,
    /// Frames to draw a per-frame picture of (segments only; needs the `plots` feature).
    pub picture_frames: Vec<i64>,
    /// Draw the top view of the tracks over the drive (needs the `plots` feature).
    pub pictures: bool,
    /// Segments: also write the run as an MCAP file for Foxglove (points with segment labels,
    /// track boxes with ids, the ego pose in the OXTS world frame; needs the `foxglove`
    /// feature).
    pub mcap: Option<PathBuf>,
    /// Segments: report each track's amodal box ([`ExtentMemory`]: the largest extent it has
    /// shown, grown away from the sensor) instead of its segment's box this frame.
    pub amodal: bool,
    /// An association variant of [`crate::track::variants`] (or `conventional`) applied on top
    /// of the run's tracking configuration, whichever that is: `config.tracking` for segments,
    /// each group's preset for PointRCNN. Set it with [`SegmentsOptions::tracking_variant`].
    pub variant: Option<String>,
    /// Output folder (created).
    pub out_dir: PathBuf,
}

impl SegmentsOptions {
    /// The tracking configuration of this run on top of `base`: `base` itself without a
    /// variant, plain GNN for `conventional`, else the variant's change in enhanced mode.
    pub fn tracking_on(&self, base: &TrackingConfig) -> Result<TrackingConfig> {
        match self.variant.as_deref() {
            None => Ok(base.clone()),
            Some("conventional") => Ok(TrackingConfig {
                association: AssociationMode::Conventional,
                ..base.clone()
            }),
            Some(name) => crate::track::variants::variant(name, base),
        }
    }
}

/// The configuration of the seed method on KITTI: the paper's detection and tracking
/// parameters, the HDL-64E, mounted 1.73 m above the road (KITTI's setup), no deskewing (KITTI's
/// scans carry no firing times and are already motion-compensated).
pub fn kitti_config() -> Config {
    let mut c = Config::default();
    c.sensor.model = SensorModel::Hdl64e;
    c.sensor.height_m = 1.73;
    c.sensor.deskew = false;
    c
}

/// The fewest rings a segment must span on `model` to cover the vertical angle that the
/// paper's `paper_min_layers` rings span on the paper's HDL-32E (`paper_min_layers − 1` beam
/// steps of 1.33°), from the mean beam step of each sensor's table
/// ([`crate::sensor::rings::beam_elevations_deg`]); `None` for a sensor without a table.
/// For KITTI's HDL-64E (mean step 0.42°) the paper's 3 become 8: a 3-ring segment there is
/// 0.8° tall (0.25 m at 18 m), a strip of a car's body or a kerb, where on the HDL-32E it is
/// 2.7° (0.84 m).
pub fn equivalent_min_layers(model: SensorModel, paper_min_layers: usize) -> Option<usize> {
    let step = |m: SensorModel| -> Option<f64> {
        let t = crate::sensor::rings::beam_elevations_deg(m)?;
        let (lo, hi) = (t.first()?, t.last()?);
        (t.len() >= 2).then(|| (hi - lo) / (t.len() - 1) as f64)
    };
    let span_deg = paper_min_layers.saturating_sub(1) as f64 * step(SensorModel::Hdl32e)?;
    Some((span_deg / step(model)?).ceil() as usize + 1)
}

/// The HDL-64E profile (`docs/kitti-hdl64e.toml`): [`kitti_config`] with the minimum layer
/// count of [`equivalent_min_layers`], the only change. Chosen from the beam tables, before
/// any score; reported beside the paper's parameters, not instead of them.
pub fn kitti_hdl64e_profile() -> Config {
    let mut c = kitti_config();
    if let Some(n) = equivalent_min_layers(SensorModel::Hdl64e, c.detection.min_layers) {
        c.detection.min_layers = n;
    }
    c
}

/// One line of the score table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScoreRow {
    /// The ground-truth group.
    pub group: Group,
    /// Only moving objects scored (and only moving tracks' rows).
    pub moving: bool,
    /// The metrics.
    pub metrics: Metrics,
    /// What the rule did with the rows.
    pub counts: AgnosticCounts,
}

/// How one labelled object was followed (scored alone against all the rows of its group's
/// run: its identity switches and matched frames).
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectFollow {
    /// Label track id.
    pub id: i64,
    /// KITTI type.
    pub class: String,
    /// Labelled frames (rows scored).
    pub rows: u64,
    /// Frames matched (CLEAR true positives).
    pub matched: u64,
    /// Identity switches.
    pub idsw: u64,
    /// Distinct track ids matched to it over the sequence.
    pub identities: usize,
}

/// What a run gave.
#[derive(Debug, Clone)]
pub struct SegmentsReport {
    /// Scores: people, vehicles; all, moving.
    pub scores: Vec<ScoreRow>,
    /// The detection report by points (segments with `detection_report`).
    pub detection: Option<DetectionReport>,
    /// The detection report by boxes (either detector with `detection_report`).
    pub detection_boxes: Option<BoxReport>,
    /// Every labelled person and vehicle that moves (> 0.5 m/s) in some frame, as followed by
    /// the moving rows.
    pub moving_objects: Vec<ObjectFollow>,
    /// Frames run.
    pub frames: usize,
    /// Segments (or detections) over all frames.
    pub detections: usize,
    /// Wall time of the frame loop, seconds.
    pub loop_s: f64,
    /// What was tracked.
    pub detector: DetectorKind,
}

/// Result rows of one tracker: every confirmed, observed track's row and those flagged moving;
/// and the world-frame rows (track id, box centre) for pictures.
#[derive(Debug, Clone, Default)]
pub struct TrackRows {
    /// Every row.
    pub all: Vec<KittiObject>,
    /// Rows of tracks flagged moving in their frame.
    pub moving: Vec<KittiObject>,
    /// `frame,id,x,y` of every row, world frame, metres.
    pub world: Vec<Row>,
}

impl TrackRows {
    fn push(&mut self, pose: &Pose, track: &Track, b: &OrientedBox, row: KittiObject) {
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

/// A [`FrameSink`] that writes the KITTI rows of one tracker's tracks from segment frames.
pub struct SegmentRowsSink<'a> {
    calib: &'a Calib,
    first_frame: i64,
    tracker: usize,
    memory: Option<ExtentMemory>,
    /// The rows so far.
    pub rows: TrackRows,
}

impl<'a> SegmentRowsSink<'a> {
    /// Rows of tracker `tracker` of a pipeline whose frame 0 is KITTI frame `first_frame`;
    /// with `amodal`, each track's amodal box ([`ExtentMemory`]) instead of its segment's.
    pub fn new(calib: &'a Calib, first_frame: i64, tracker: usize, amodal: bool) -> Self {
        Self {
            calib,
            first_frame,
            tracker,
            memory: amodal.then(ExtentMemory::new),
            rows: TrackRows::default(),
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
            let seg = frame.segments.get(j).ok_or_else(|| {
                Error::invalid("KITTI rows", format!("track {} names no segment {j}", t.id))
            })?;
            let heading = velocity_heading(t, &frame.ego);
            let Some(mut b) = fit_box(&scan.points, &seg.point_indices, heading) else {
                continue;
            };
            if let Some(m) = &mut self.memory {
                b = m.amodal(t.id, &b, heading);
            }
            let row = result_row(self.calib, kitti_frame, t.id as i64, &b, observed_share(t));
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
pub struct ReportSink<'a> {
    calib: &'a Calib,
    labels: HashMap<i64, Vec<LabelBox>>,
    first_frame: i64,
    ground: GroundFilter,
    params: crate::detect::GroundParams,
    ground_removal: bool,
    mask: Vec<bool>,
    boxes: Vec<OrientedBox>,
    /// The report so far.
    pub report: DetectionReport,
    /// The same segments by the box rule, so far.
    pub box_report: BoxReport,
}

impl<'a> ReportSink<'a> {
    /// A report against `labels` (label rows of the sequence) for frames from `first_frame`.
    pub fn new(
        calib: &'a Calib,
        labels: &[KittiObject],
        first_frame: i64,
        detection: &crate::detect::DetectionConfig,
    ) -> Self {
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
                .set_bounded_descent(crate::detect::ground::bounded_descent_for(scan.sensor));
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
        Ok(())
    }
}

/// The frames of a run: the asked range, checked against the oxts poses.
fn frame_range(seq: &Sequence, frames: &Option<Range<i64>>) -> Result<Range<i64>> {
    let all = 0..seq.poses.len() as i64;
    let r = frames.clone().unwrap_or(all.clone());
    if r.start < 0 || r.end > all.end || r.start >= r.end {
        return Err(Error::invalid(
            format!("sequence {:04}", seq.seq),
            format!(
                "frames {}..{} are not within the {} frames with an oxts pose",
                r.start, r.end, all.end
            ),
        ));
    }
    Ok(r)
}

/// Runs the seed method (or PointRCNN's boxes) on one sequence, writes the rows and returns the
/// scores (see the module docs).
pub fn run_segments(opts: &SegmentsOptions) -> Result<SegmentsReport> {
    let seq = Sequence::load(&opts.data, opts.seq)?;
    let name = format!("{:04}.txt", opts.seq);
    let oxts = kt::read_oxts(&opts.data.join("oxts").join(&name))?;
    let labels = seq.labels.clone().ok_or_else(|| {
        Error::invalid(
            format!("sequence {:04}", opts.seq),
            format!("no label_02/{name} to score against"),
        )
    })?;
    let range = frame_range(&seq, &opts.frames)?;
    let labels: Vec<KittiObject> = labels
        .into_iter()
        .filter(|o| range.contains(&o.frame))
        .collect();
    std::fs::create_dir_all(&opts.out_dir).map_err(|e| Error::io(&opts.out_dir, e))?;
    let started = Instant::now();
    let (per_group, detection, detection_boxes, frames, detections) = match opts.detector {
        DetectorKind::Segments => {
            let (rows, detection, frames, n) = track_segments(opts, &seq, &labels, &range)?;
            let (points, boxes) = detection.unzip();
            (vec![(None, rows)], points, boxes, frames, n)
        }
        DetectorKind::PointRcnn => {
            // Read once: both groups' runs and the report take the same detections.
            let merged = pointrcnn_merged(opts, &seq, &range)?;
            let mut out = Vec::new();
            let mut n = 0;
            for (group, class) in [
                (Group::People, DetectionClass::Pedestrian),
                (Group::Vehicles, DetectionClass::Car),
            ] {
                let (rows, dets) = track_pointrcnn(opts, &seq, class, &range, &merged)?;
                n = dets;
                out.push((Some(group), rows));
            }
            let boxes = opts
                .detection_report
                .then(|| pointrcnn_box_report(&seq, &labels, &range, &merged));
            (out, None, boxes, (range.end - range.start) as usize, n)
        }
    };
    let loop_s = started.elapsed().as_secs_f64();
    // Write the rows (for PointRCNN, one file per group's run: data/SSSS.txt holds the people
    // run's rows, data_vehicles/ the vehicles run's).
    for (group, rows) in &per_group {
        let suffix = match group {
            Some(Group::Vehicles) => "_vehicles",
            _ => "",
        };
        results::write_results(
            &opts.out_dir.join(format!("data{suffix}")).join(&name),
            &rows.all,
        )?;
        results::write_results(
            &opts.out_dir.join(format!("moving{suffix}")).join(&name),
            &rows.moving,
        )?;
        eval::csv::write_rows(
            &opts
                .out_dir
                .join(format!("tracks{suffix}_{:04}.csv", opts.seq)),
            &rows.world,
        )?;
    }
    let rows_for = |g: Group| -> &TrackRows {
        per_group
            .iter()
            .find(|(pg, _)| pg.is_none() || *pg == Some(g))
            .map(|(_, r)| r)
            .unwrap_or(&per_group[0].1)
    };
    let mut scores = Vec::new();
    for group in Group::ALL {
        for moving in [false, true] {
            let rows = rows_for(group);
            let hyp = if moving { &rows.moving } else { &rows.all };
            let a = agnostic::agnostic_rows(&labels, &seq.calib, &oxts, hyp, group, moving)?;
            let metrics = eval::evaluate(&a.gt, &a.hyp, &group.metrics_options())?;
            scores.push(ScoreRow {
                group,
                moving,
                metrics,
                counts: a.counts,
            });
        }
    }
    let moving_objects = follow_moving_objects(&labels, &seq.calib, &oxts, &|g| rows_for(g))?;
    write_metrics_json(&opts.out_dir.join("metrics.json"), &scores)?;
    if detection.is_some() || detection_boxes.is_some() {
        let text: String = detection
            .iter()
            .map(DetectionReport::table)
            .chain(detection_boxes.iter().map(BoxReport::table))
            .collect::<Vec<_>>()
            .join("\n");
        let p = opts.out_dir.join("detection.txt");
        std::fs::write(&p, text).map_err(|e| Error::io(&p, e))?;
    }
    if opts.pictures {
        super::pictures::top_view(
            &opts.out_dir.join(format!("tracks_{:04}.svg", opts.seq)),
            &seq,
            &labels,
            &rows_for(Group::Vehicles).world,
            &range,
        )?;
    }
    Ok(SegmentsReport {
        scores,
        detection,
        detection_boxes,
        moving_objects,
        frames,
        detections,
        loop_s,
        detector: opts.detector,
    })
}

/// What [`track_segments`] returns: rows, the detection reports (by points, by boxes) if
/// asked, frames and segments.
type SegmentsRun = (
    TrackRows,
    Option<(DetectionReport, BoxReport)>,
    usize,
    usize,
);

/// The seed method over the scans of `range`: rows, the detection report if asked, frames and
/// segments.
fn track_segments(
    opts: &SegmentsOptions,
    seq: &Sequence,
    labels: &[KittiObject],
    range: &Range<i64>,
) -> Result<SegmentsRun> {
    let mut source = KittiScans::open(&opts.data, opts.seq, range.clone())?;
    let poses = PoseTrack::new(seq.poses.clone())?;
    let config = Config {
        tracking: opts.tracking_on(&opts.config.tracking)?,
        ..opts.config.clone()
    };
    let mut pipeline = Pipeline::new(&config)?;
    let mut rows = SegmentRowsSink::new(&seq.calib, range.start, 0, opts.amodal);
    let mut report = ReportSink::new(&seq.calib, labels, range.start, &opts.config.detection);
    let mut views = super::pictures::FrameViewSink::new(
        &seq.calib,
        labels,
        range.start,
        &opts.picture_frames,
        &opts.config.detection,
    );
    let mut mcap = open_mcap(opts)?;
    let summary = {
        let mut sinks: Vec<&mut dyn FrameSink> = vec![&mut rows];
        if opts.detection_report {
            sinks.push(&mut report);
        }
        if !opts.picture_frames.is_empty() {
            sinks.push(&mut views);
        }
        if let Some(m) = &mut mcap {
            sinks.push(m);
        }
        run_source(
            &mut source,
            &poses,
            &mut pipeline,
            &mut sinks,
            RunOptions::default(),
        )
        .map_err(|e| e.in_context(format_args!("sequence {:04}", opts.seq)))?
    };
    views.write(&opts.out_dir)?;
    close_mcap(mcap)?;
    let detection = opts
        .detection_report
        .then_some((report.report, report.box_report));
    Ok((rows.rows, detection, summary.frames, summary.segments))
}

/// The MCAP sink `opts.mcap` asks for.
#[cfg(feature = "foxglove")]
fn open_mcap(opts: &SegmentsOptions) -> Result<Option<crate::output::foxglove::FoxgloveSink>> {
    opts.mcap
        .as_deref()
        .map(|p| crate::output::foxglove::FoxgloveSink::create(p, &opts.config.sensor))
        .transpose()
}

#[cfg(feature = "foxglove")]
fn close_mcap(sink: Option<crate::output::foxglove::FoxgloveSink>) -> Result<()> {
    if let Some(s) = sink {
        s.finish()?;
    }
    Ok(())
}

/// Without the `foxglove` feature there is no writer: asking for an MCAP is an error.
#[cfg(not(feature = "foxglove"))]
fn open_mcap(opts: &SegmentsOptions) -> Result<Option<NoMcap>> {
    match &opts.mcap {
        Some(p) => Err(Error::invalid(
            p.display().to_string(),
            "writing an MCAP needs lidartrack built with the foxglove feature",
        )),
        None => Ok(None),
    }
}

#[cfg(not(feature = "foxglove"))]
struct NoMcap;

#[cfg(not(feature = "foxglove"))]
impl FrameSink for NoMcap {
    fn frame(&mut self, _: &Frame) -> Result<()> {
        Ok(())
    }
}

#[cfg(not(feature = "foxglove"))]
fn close_mcap(_: Option<NoMcap>) -> Result<()> {
    Ok(())
}

/// PointRCNN's detections of all three classes in `range`, by frame.
fn pointrcnn_merged(
    opts: &SegmentsOptions,
    seq: &Sequence,
    range: &Range<i64>,
) -> Result<HashMap<i64, Vec<Detection>>> {
    let mut by_frame: HashMap<i64, Vec<Detection>> = HashMap::new();
    for c in [
        DetectionClass::Pedestrian,
        DetectionClass::Car,
        DetectionClass::Cyclist,
    ] {
        for d in seq.detections(&opts.data, c)? {
            if range.contains(&d.frame) {
                by_frame.entry(d.frame).or_default().push(d);
            }
        }
    }
    Ok(by_frame)
}

/// The detections of `merged` scoring at least `min_score`, by frame, and their number.
fn scoring_at_least(
    merged: &HashMap<i64, Vec<Detection>>,
    min_score: f64,
) -> (HashMap<i64, Vec<Detection>>, usize) {
    let mut n = 0;
    let kept = merged
        .iter()
        .map(|(&frame, dets)| {
            let kept: Vec<Detection> = dets
                .iter()
                .filter(|d| d.score >= min_score)
                .cloned()
                .collect();
            n += kept.len();
            (frame, kept)
        })
        .collect();
    (kept, n)
}

/// A detection's box in the velodyne frame.
fn velo_box(calib: &Calib, d: &Detection) -> OrientedBox {
    let v = calib.point_cam_to_velo(d.loc_cam);
    OrientedBox {
        centre_m: [v[0], v[1]],
        bottom_z_m: v[2],
        dims_hwl: d.dims_hwl,
        heading_rad: kt::rot_y_to_velo_yaw(d.rot_y),
    }
}

/// The box rule over PointRCNN's merged detections as the runs are fed them: every class,
/// scores from the lower of the two online presets' `min_score` (both 0: every detection).
fn pointrcnn_box_report(
    seq: &Sequence,
    labels: &[KittiObject],
    range: &Range<i64>,
    merged: &HashMap<i64, Vec<Detection>>,
) -> BoxReport {
    let min_score = preset(DetectionClass::Pedestrian, Latency::Online)
        .min_score
        .min(preset(DetectionClass::Car, Latency::Online).min_score);
    let (by_frame, _) = scoring_at_least(merged, min_score);
    let by_label = LabelBox::by_frame(&seq.calib, labels);
    let mut report = BoxReport::new("PointRCNN, all classes");
    let mut boxes = Vec::new();
    for frame in range.clone() {
        boxes.clear();
        if let Some(dets) = by_frame.get(&frame) {
            boxes.extend(dets.iter().map(|d| velo_box(&seq.calib, d)));
        }
        let frame_labels = by_label.get(&frame).map(Vec::as_slice).unwrap_or(&[]);
        report.add_frame(frame_labels, &boxes, &seq.calib);
    }
    report
}

/// PointRCNN's boxes of all classes, class dropped, tracked with the online preset of `class`
/// and the configuration's association mode; rows by the preset's online rule (score filter,
/// birth threshold, running mean score), written only in frames a track is updated, as for
/// segments. Returns the rows and the number of detections tracked.
fn track_pointrcnn(
    opts: &SegmentsOptions,
    seq: &Sequence,
    class: DetectionClass,
    range: &Range<i64>,
    merged: &HashMap<i64, Vec<Detection>>,
) -> Result<(TrackRows, usize)> {
    let p = preset(class, Latency::Online);
    // The preset's kinematics with the configured association mode, then the variant, if any.
    let cfg = opts.tracking_on(&TrackingConfig {
        association: opts.config.tracking.association,
        ..p.tracking.clone()
    })?;
    let (by_frame, n) = scoring_at_least(merged, p.min_score);
    let mut pipeline = Pipeline::trackers_only(&cfg, &[cfg.association])?;
    let mut rows = TrackRows::default();
    let mut scores: HashMap<u64, (f64, u32)> = HashMap::new();
    let mut obs = Vec::new();
    for frame in range.clone() {
        let pose = *seq.pose(frame)?;
        let dets = by_frame.get(&frame).map(Vec::as_slice).unwrap_or(&[]);
        let boxes: Vec<OrientedBox> = dets.iter().map(|d| velo_box(&seq.calib, d)).collect();
        obs.clear();
        for (i, (d, b)) in dets.iter().zip(&boxes).enumerate() {
            obs.push(Observation {
                position_vehicle_m: b.centre_m,
                features: None,
                size_m: Some([d.dims_hwl[2], d.dims_hwl[1], d.dims_hwl[0]]),
                score: Some(d.score),
                yaw_rad: Some(b.heading_rad),
                source_index: i,
            });
        }
        let tracked = pipeline
            .track(pose.time_s, &pose, &obs)
            .map_err(|e| e.in_context(format_args!("sequence {:04} frame {frame}", seq.seq)))?;
        for t in tracked.tracks() {
            let Some(j) = t.last_observation else {
                continue;
            };
            let e = scores.entry(t.id).or_insert((0.0, 0));
            e.0 += dets[j].score;
            e.1 += 1;
            let mean = e.0 / f64::from(e.1);
            if !t.is_confirmed() || mean < p.rule.min_confidence {
                continue;
            }
            let mut row = result_row(&seq.calib, frame, t.id as i64, &boxes[j], dets[j].score);
            // The detection's own camera-frame box, as the per-class path writes it.
            row.bbox = dets[j].bbox;
            rows.push(&pose, t, &boxes[j], row);
        }
    }
    Ok((rows, n))
}

/// Every labelled person or vehicle that moves in some frame, scored alone against the moving
/// rows of its group's run.
fn follow_moving_objects<'r>(
    labels: &[KittiObject],
    calib: &Calib,
    oxts: &[kt::OxtsRow],
    rows_for: &dyn Fn(Group) -> &'r TrackRows,
) -> Result<Vec<ObjectFollow>> {
    let objects: Vec<&KittiObject> = labels
        .iter()
        .filter(|o| !o.class.eq_ignore_ascii_case("dontcare"))
        .collect();
    let speed = agnostic::label_speeds(&objects, oxts, calib)?;
    let mut ids: Vec<(i64, String, Group)> = Vec::new();
    for o in &objects {
        let Some(g) = Group::of_type(&o.class) else {
            continue;
        };
        let fast = speed.get(&(o.frame, o.track_id)).copied().unwrap_or(0.0) > agnostic::MOVING_MPS;
        if fast && !ids.iter().any(|(id, _, _)| *id == o.track_id) {
            ids.push((o.track_id, o.class.clone(), g));
        }
    }
    ids.sort_by_key(|(id, _, _)| *id);
    let mut out = Vec::new();
    for (id, class, group) in ids {
        let a = agnostic::agnostic_rows(labels, calib, oxts, &rows_for(group).moving, group, true)?;
        let gt: Vec<Row> = a.gt.iter().filter(|r| r.id == id).copied().collect();
        let m = eval::evaluate(&gt, &a.hyp, &group.metrics_options())?;
        let identities = matched_identities(&gt, &a.hyp, group.gate_m());
        out.push(ObjectFollow {
            id,
            class,
            rows: m.gt,
            matched: m.tp,
            idsw: m.idsw,
            identities,
        });
    }
    Ok(out)
}

/// Distinct hypothesis ids that come nearest to one object within the gate in some frame.
fn matched_identities(gt: &[Row], hyp: &[Row], gate_m: f64) -> usize {
    let mut ids = std::collections::BTreeSet::new();
    for g in gt {
        let best = hyp
            .iter()
            .filter(|h| h.frame == g.frame)
            .map(|h| ((h.x_m - g.x_m).hypot(h.y_m - g.y_m), h.id))
            .filter(|(d, _)| *d <= gate_m)
            .min_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((_, id)) = best {
            ids.insert(id);
        }
    }
    ids.len()
}

fn write_metrics_json(path: &Path, scores: &[ScoreRow]) -> Result<()> {
    let mut json = serde_json::Map::new();
    for s in scores {
        let key = format!(
            "{}{}",
            s.group.name(),
            if s.moving { "_moving" } else { "" }
        );
        let v = serde_json::to_value(s.metrics)
            .map_err(|e| Error::invalid("metrics", e.to_string()))?;
        json.insert(key, v);
    }
    let text = serde_json::to_string_pretty(&json)
        .map_err(|e| Error::invalid("metrics", e.to_string()))?;
    std::fs::write(path, text + "\n").map_err(|e| Error::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hdl64e_profile_spans_the_papers_vertical_angle() {
        assert_eq!(equivalent_min_layers(SensorModel::Hdl32e, 3), Some(3));
        assert_eq!(equivalent_min_layers(SensorModel::Hdl64e, 3), Some(8));
        assert_eq!(equivalent_min_layers(SensorModel::Unknown, 3), None);
        // The shipped file is this profile.
        let shipped = Config::from_toml_str(include_str!("../../../docs/kitti-hdl64e.toml"))
            .expect("docs/kitti-hdl64e.toml");
        assert_eq!(shipped, kitti_hdl64e_profile());
        assert_ne!(shipped, kitti_config());
    }
}
