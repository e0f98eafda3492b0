//! Free-space motion evidence (docs/method.md §6.4): is a segment where earlier scans saw through,
//! or has it left where it was? In: each scan (sensor frame, rings set) with the sensor's pose
//! at its firings, and its segments. Out: per segment of this scan, how many of its sampled
//! points lie in space that a scan about `lag_s` earlier saw *through* (arrival), and per
//! segment of that earlier scan, how many of its points this scan sees through (departure).
//!
//! The idea is Azim & Aycard's (IV 2012: a moving object's points fall in cells an earlier scan
//! observed free) and Dynablox's (Schmid et al., RA-L 2023: free space from ray casting, with
//! unknown kept apart from free); the test is done on range images instead of a voxel map, as in
//! visibility-based map cleaning (Removert, Kim & Kim, IROS 2020; Yoon et al., CRV 2019): a point
//! `P` projected into another scan's range image is *free* there when every ray of that scan
//! around `P`'s direction returned from beyond `P`, *occupied* when one returned at `P`, and
//! *unknown* otherwise (a ray returned before `P`: occlusion; or no ray returned at all). Unknown
//! is never taken as free. Both directions are needed: an object walking across or towards the
//! sensor lands in space seen free before (arrival), one driving away from the sensor (the van
//! ahead of KITTI's car) only ever lands where it hid the space itself, but leaves space this
//! scan sees through (departure).
//!
//! The hard cases, and what handles them:
//! - **grazing angles, thin structures, edges**: a point counts as free only if *all* rays
//!   within `lateral_margin_m` of its direction (at least one column and one ring either side)
//!   returned from beyond it, so a point at a pole's silhouette or on a wall seen edge-on, whose
//!   neighbouring rays hit the same surface, is occupied or unknown, not free;
//! - **range noise and far range**: beyond means farther than `depth_margin_m +
//!   depth_margin_per_m · range`;
//! - **the vehicle's own motion**: every range image keeps the sensor's world pose per azimuth
//!   column (the pose at that column's firing time), and a point is projected from the pose of
//!   the column it falls in;
//! - **the first scans**: until a scan `lag_s` old is stored there is no evidence (`None`), not
//!   "static";
//! - **memory over hours**: only the scans still needed for the lag are kept (a handful).
//!
//! What the tracker makes of the evidence (a track's motion state) is `track::motion`'s.

mod config;
mod range_image;

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

pub use config::MotionConfig;
pub use range_image::{RangeImage, Visibility};

use crate::detect::Segment;
use crate::types::Point;

/// Where the sensor was at one firing, in the world frame: origin (metres) and heading
/// (radians, counter-clockwise from world +x). Heights are the sensor frame's: the poses are
/// planar and the sensor keeps its height, so a point's world z is its sensor-frame z.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorPose {
    /// Sensor origin, world x, metres.
    pub x_m: f64,
    /// Sensor origin, world y, metres.
    pub y_m: f64,
    /// Heading of the sensor's +x axis, radians.
    pub yaw_rad: f64,
}

impl SensorPose {
    /// A sensor-frame point in the world frame.
    pub fn to_world(&self, p: &Point) -> [f64; 3] {
        let (s, c) = self.yaw_rad.sin_cos();
        let (x, y) = (f64::from(p.x), f64::from(p.y));
        [
            self.x_m + x * c - y * s,
            self.y_m + x * s + y * c,
            f64::from(p.z),
        ]
    }

    /// A world point in this pose's sensor frame.
    pub fn to_sensor(&self, w: [f64; 3]) -> [f64; 3] {
        let (s, c) = self.yaw_rad.sin_cos();
        let (dx, dy) = (w[0] - self.x_m, w[1] - self.y_m);
        [dx * c + dy * s, -dx * s + dy * c, w[2]]
    }
}

/// How many of a segment's sampled points had a definite answer, and how many of those were
/// free (see the module docs). A segment with no definite point has `tested == 0`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct MotionEvidence {
    /// Points found free or occupied (unknown ones are not counted).
    pub tested: u32,
    /// Points found free.
    pub free: u32,
}

impl MotionEvidence {
    /// Adds another count to this one.
    pub fn add(&mut self, other: MotionEvidence) {
        self.tested += other.tested;
        self.free += other.free;
    }

    /// Free share of the tested points, or `None` without any.
    pub fn ratio(&self) -> Option<f64> {
        (self.tested > 0).then(|| f64::from(self.free) / f64::from(self.tested))
    }
}

/// What one scan's segments showed, against the scan about `lag_s` before it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameMotion {
    /// Per segment of this scan, in order: its points in space the earlier scan saw through.
    /// Empty when there is no earlier scan yet.
    pub arrival: Vec<MotionEvidence>,
    /// The earlier scan's position in the stream: this many scans before this one (`0` when
    /// there is none yet).
    pub departure_frames_ago: usize,
    /// Per segment of the earlier scan, in its order: its points that this scan sees through.
    pub departure: Vec<MotionEvidence>,
}

/// Scan times that differ from the lag by less than this count as the lag (a 10 Hz clock of
/// `0.1 · k` seconds rounds by about 1e-16 s), seconds.
const LAG_TOLERANCE_S: f64 = 1e-9;

/// One stored scan: its range image and its segments' sampled points in the world frame.
#[derive(Debug)]
struct StoredScan {
    /// The scan's position in the stream (count of `observe` calls before it).
    index: usize,
    time_s: f64,
    image: RangeImage,
    /// Sampled segment points, world frame, all segments one after the other.
    samples: Vec<[f64; 3]>,
    /// Per segment, its samples' end in `samples` (start: the previous end).
    sample_ends: Vec<usize>,
}

impl StoredScan {
    fn samples_of(&self, k: usize) -> &[[f64; 3]] {
        let start = if k == 0 { 0 } else { self.sample_ends[k - 1] };
        &self.samples[start..self.sample_ends[k]]
    }
}

/// The recent scans and the evidence between them. Keeps only what the lag needs, and reuses
/// the buffers of the scans it drops.
#[derive(Debug)]
pub struct FreeSpace {
    cfg: MotionConfig,
    scans: VecDeque<StoredScan>,
    spare: Vec<StoredScan>,
    observed: usize,
}

impl FreeSpace {
    /// An empty history (no evidence until a scan `lag_s` old is stored).
    pub fn new(cfg: &MotionConfig) -> Self {
        Self {
            cfg: cfg.clone(),
            scans: VecDeque::new(),
            spare: Vec::new(),
            observed: 0,
        }
    }

    /// Scans stored now (bounded: the lag's worth, at most `MotionConfig::MAX_STORED_SCANS`).
    pub fn stored_scans(&self) -> usize {
        self.scans.len()
    }

    /// Takes one scan: `points` in the sensor frame (rings set), `pose_at(time_offset_s)` the
    /// sensor's world pose at a firing `time_offset_s` after `time_s`, and the scan's
    /// `segments`. Returns the evidence of this scan's segments and of the earlier scan's (see
    /// [`FrameMotion`]) into `out`. Scans must come in time order; one out of order clears the
    /// history (a restarted recording), and gives no evidence.
    pub fn observe(
        &mut self,
        time_s: f64,
        points: &[Point],
        pose_at: impl Fn(f32) -> SensorPose,
        segments: &[Segment],
        out: &mut FrameMotion,
    ) {
        out.arrival.clear();
        out.departure.clear();
        out.departure_frames_ago = 0;
        if self.scans.back().is_some_and(|s| time_s <= s.time_s) {
            while let Some(s) = self.scans.pop_front() {
                self.spare.push(s);
            }
        }
        let mut current = self.spare.pop().unwrap_or_else(|| StoredScan {
            index: 0,
            time_s,
            image: RangeImage::default(),
            samples: Vec::new(),
            sample_ends: Vec::new(),
        });
        current.index = self.observed;
        current.time_s = time_s;
        current
            .image
            .fill(points, &pose_at, self.cfg.azimuth_bin_deg);
        sample_segments(points, &pose_at, segments, &self.cfg, &mut current);
        self.observed += 1;

        if let Some(earlier) = self.reference(time_s) {
            for k in 0..current.sample_ends.len() {
                out.arrival
                    .push(evidence(&earlier.image, current.samples_of(k), &self.cfg));
            }
            for k in 0..earlier.sample_ends.len() {
                out.departure
                    .push(evidence(&current.image, earlier.samples_of(k), &self.cfg));
            }
            out.departure_frames_ago = current.index - earlier.index;
        }
        self.scans.push_back(current);
        self.forget(time_s);
    }

    /// The newest stored scan at least `lag_s` older than `time_s`.
    fn reference(&self, time_s: f64) -> Option<&StoredScan> {
        self.scans
            .iter()
            .rev()
            .find(|s| time_s - s.time_s >= self.cfg.lag_s - LAG_TOLERANCE_S)
    }

    /// Drops the scans the next one cannot need: the oldest goes once the next oldest is
    /// itself `lag_s` old (the next scan comes later, so it would pick that one), and never more
    /// than the cap are kept (a source far faster than the lag expects).
    fn forget(&mut self, now_s: f64) {
        while self.scans.len() > 1
            && (self.scans.len() > MotionConfig::MAX_STORED_SCANS
                || now_s - self.scans[1].time_s >= self.cfg.lag_s - LAG_TOLERANCE_S)
        {
            if let Some(s) = self.scans.pop_front() {
                self.spare.push(s);
            }
        }
        self.spare.truncate(2);
    }
}

/// Up to `max_samples_per_segment` points of each segment, evenly spread over its points, in
/// the world frame.
fn sample_segments(
    points: &[Point],
    pose_at: &impl Fn(f32) -> SensorPose,
    segments: &[Segment],
    cfg: &MotionConfig,
    into: &mut StoredScan,
) {
    into.samples.clear();
    into.sample_ends.clear();
    let cap = cfg.max_samples_per_segment.max(1);
    for seg in segments {
        let n = seg.point_indices.len();
        let step = n.div_ceil(cap).max(1);
        for &i in seg.point_indices.iter().step_by(step) {
            let p = &points[i as usize];
            into.samples.push(pose_at(p.time_offset_s).to_world(p));
        }
        into.sample_ends.push(into.samples.len());
    }
}

/// The evidence of `samples` (world frame) against `image`.
fn evidence(image: &RangeImage, samples: &[[f64; 3]], cfg: &MotionConfig) -> MotionEvidence {
    let mut e = MotionEvidence::default();
    for &w in samples {
        match image.visibility(w, cfg) {
            Visibility::Free => {
                e.tested += 1;
                e.free += 1;
            }
            Visibility::Occupied => e.tested += 1,
            Visibility::Unknown => {}
        }
    }
    e
}

#[cfg(test)]
mod tests;
