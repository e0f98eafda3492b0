//! The one place where a scan becomes tracks.
//!
//! In: a [`Scan`] (sensor frame) and the ego poses around its time ([`PoseTrack`], vehicle →
//! world), or a frame of external observations (3D boxes of a learned detector, vehicle frame)
//! with its ego pose. Out: a [`Frame`]: the segments, the observations made of them and the
//! tracks (world frame) of every tracker.
//!
//! - [`Perception`] turns a scan into observations (rings, detection, deskewing, features);
//! - [`Pipeline`] feeds them to one tracker, or to one tracker per association mode so that the
//!   modes are compared on exactly the same detections ([`Pipeline::with_modes`]);
//! - [`frame_loop`] drives any [`crate::source::ScanSource`] through a pipeline into
//!   [`FrameSink`]s (track rows, Foxglove, KITTI rows, your own).
//!
//! Every buffer is reused from frame to frame, so a stream of scans allocates next to nothing
//! after the first frames.

pub mod feedback;
pub mod frame_loop;
pub mod perception;

pub use feedback::Feedback;
pub use frame_loop::{process_source, FrameLoopOptions, FrameLoopSummary, FrameSink};
pub use perception::{observations_from_segments, Perceived, Perception};

use std::time::Instant;

use crate::config::Config;
use crate::detect::Segment;
use crate::error::{Error, Result};
use crate::motion::FrameMotion;
use crate::track::{AssociationMode, Observation, Track, Tracker, TrackingConfig};
use crate::types::{Pose, PoseTrack, Scan};

/// What one frame produced.
#[derive(Debug)]
pub struct Frame<'a> {
    /// Frame index: the number of frames this pipeline processed before this one.
    pub index: usize,
    /// Frame time, seconds (the scan's timestamp).
    pub time_s: f64,
    /// The reference ego pose of the frame, vehicle → world.
    pub ego: Pose,
    /// The scan, when the frame came from one.
    pub scan: Option<&'a Scan>,
    /// The object segments the first tracker was given, sensor frame (empty for external
    /// observations): as detected, or re-segmented by its tracks ([`Frame::segments_of`]).
    pub segments: &'a [Segment],
    /// The observations the first tracker was given (vehicle frame of `ego`).
    pub observations: &'a [Observation],
    /// Each segment's class probabilities (empty for external observations or with
    /// `[classification] enabled = false`).
    pub classes: &'a [crate::classify::ClassProbs],
    /// The segments' free-space motion evidence, when perception gathered it.
    pub motion: Option<&'a FrameMotion>,
    trackers: &'a [Tracker],
    update_s: &'a [f64],
    /// Per tracker, its re-segmentation (empty when `[resegmentation]` is off).
    feedback: &'a [Feedback],
}

impl<'a> Frame<'a> {
    /// The segments tracker `i` was given (its tracks' `last_observation` index them).
    pub fn segments_of(&self, i: usize) -> &'a [Segment] {
        self.feedback
            .get(i)
            .map_or(self.segments, Feedback::segments)
    }

    /// The observations tracker `i` was given.
    pub fn observations_of(&self, i: usize) -> &'a [Observation] {
        self.feedback
            .get(i)
            .map_or(self.observations, Feedback::observations)
    }

    /// The class probabilities of [`Frame::segments_of`]`(i)`.
    pub fn classes_of(&self, i: usize) -> &'a [crate::classify::ClassProbs] {
        self.feedback.get(i).map_or(self.classes, Feedback::classes)
    }

    /// The motion evidence of [`Frame::segments_of`]`(i)`.
    pub fn motion_of(&self, i: usize) -> Option<&'a FrameMotion> {
        match self.feedback.get(i) {
            Some(f) => f.motion(),
            None => self.motion,
        }
    }

    /// Tracker `i`'s re-segmentation, when `[resegmentation]` is on.
    pub fn feedback_of(&self, i: usize) -> Option<&'a Feedback> {
        self.feedback.get(i)
    }

    /// The tracks of the first (or only) tracker after this frame, world frame.
    pub fn tracks(&self) -> &'a [Track] {
        self.trackers[0].tracks()
    }

    /// The tracks of tracker `i` (the order of [`Pipeline::with_modes`]'s modes).
    pub fn tracks_of(&self, i: usize) -> &'a [Track] {
        self.trackers[i].tracks()
    }

    /// Number of trackers.
    pub fn num_trackers(&self) -> usize {
        self.trackers.len()
    }

    /// The association mode of tracker `i`.
    pub fn mode_of(&self, i: usize) -> AssociationMode {
        self.trackers[i].config().association
    }

    /// Wall time tracker `i` took to update with this frame, seconds.
    pub fn update_s(&self, i: usize) -> f64 {
        self.update_s[i]
    }
}

/// Perception and tracking of one sensor, one frame at a time.
pub struct Pipeline {
    perception: Option<Perception>,
    trackers: Vec<Tracker>,
    feedback: Vec<Feedback>,
    update_s: Vec<f64>,
    frames: usize,
}

impl Pipeline {
    /// Perception and one tracker, with the configuration's association mode.
    pub fn new(cfg: &Config) -> Result<Self> {
        Self::with_modes(cfg, &[cfg.tracking.association])
    }

    /// Perception once and one tracker per mode, each given exactly the same observations:
    /// the paper's comparison of association modes.
    pub fn with_modes(cfg: &Config, modes: &[AssociationMode]) -> Result<Self> {
        Self::with_trackings(cfg, &Self::per_mode(&cfg.tracking, modes))
    }

    /// Perception once (with `cfg`'s sensor and detection settings) and one tracker per
    /// tracking configuration, each given exactly the same observations: association variants
    /// compared on one detection pass.
    pub fn with_trackings(cfg: &Config, trackings: &[TrackingConfig]) -> Result<Self> {
        let mut p = Self::trackers_for(trackings)?;
        p.perception = Some(Perception::new(cfg)?);
        for _ in trackings {
            if let Some(f) = Feedback::of(cfg)? {
                p.feedback.push(f);
            }
        }
        Ok(p)
    }

    /// Tracking only, for external observations ([`Pipeline::track`]): one tracker per mode,
    /// no detector.
    pub fn trackers_only(tracking: &TrackingConfig, modes: &[AssociationMode]) -> Result<Self> {
        Self::trackers_for(&Self::per_mode(tracking, modes))
    }

    fn per_mode(tracking: &TrackingConfig, modes: &[AssociationMode]) -> Vec<TrackingConfig> {
        modes
            .iter()
            .map(|&mode| TrackingConfig {
                association: mode,
                ..tracking.clone()
            })
            .collect()
    }

    /// Tracking only, one tracker per configuration.
    pub fn trackers_for(trackings: &[TrackingConfig]) -> Result<Self> {
        if trackings.is_empty() {
            return Err(Error::invalid("pipeline", "no tracker configuration given"));
        }
        let trackers = trackings
            .iter()
            .map(|t| Tracker::new(t.clone()))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            perception: None,
            feedback: Vec::new(),
            update_s: vec![0.0; trackers.len()],
            trackers,
            frames: 0,
        })
    }

    /// Processes one scan: rings where missing, detection, observations, every tracker.
    /// `poses` must cover the scan's time (it is clamped outside).
    pub fn process<'a>(&'a mut self, scan: &'a mut Scan, poses: &PoseTrack) -> Result<Frame<'a>> {
        let perception = self.perception.as_mut().ok_or_else(|| {
            Error::invalid(
                "pipeline",
                "made for external observations (trackers_only): it has no detector",
            )
        })?;
        let p = perception.perceive(scan, poses)?;
        let index = self.frames;
        let time_s = scan.timestamp_s;
        if self.feedback.is_empty() {
            Self::update_trackers(
                &mut self.trackers,
                &mut self.update_s,
                time_s,
                &p.ego,
                p.observations,
                p.motion,
            )?;
        } else {
            let inputs = self.trackers.iter_mut().zip(&mut self.feedback);
            for ((tracker, f), took) in inputs.zip(self.update_s.iter_mut()) {
                let started = Instant::now();
                f.apply(tracker, time_s, &scan.points, &p);
                tracker.update_with_motion(time_s, &p.ego, f.observations(), f.motion())?;
                *took = started.elapsed().as_secs_f64();
            }
        }
        self.frames += 1;
        let shared = (p.segments, p.observations, p.classes, p.motion);
        let (segments, observations, classes, motion) = match self.feedback.first() {
            Some(f) => (f.segments(), f.observations(), f.classes(), f.motion()),
            None => shared,
        };
        Ok(Frame {
            index,
            time_s,
            ego: p.ego,
            scan: Some(scan),
            segments,
            observations,
            classes,
            motion,
            trackers: &self.trackers,
            update_s: &self.update_s,
            feedback: &self.feedback,
        })
    }

    /// Processes one frame of external observations (vehicle frame of `ego`, taken at
    /// `time_s`), e.g. the 3D boxes of a learned detector.
    pub fn track<'a>(
        &'a mut self,
        time_s: f64,
        ego: &Pose,
        observations: &'a [Observation],
    ) -> Result<Frame<'a>> {
        self.track_with_motion(time_s, ego, observations, None)
    }

    /// As [`Pipeline::track`], with the observations' free-space motion evidence (as
    /// [`Frame::motion`] of the frame they were perceived in: observations that were detected
    /// once and are tracked again).
    pub fn track_with_motion<'a>(
        &'a mut self,
        time_s: f64,
        ego: &Pose,
        observations: &'a [Observation],
        motion: Option<&'a FrameMotion>,
    ) -> Result<Frame<'a>> {
        let index = self.frames;
        Self::update_trackers(
            &mut self.trackers,
            &mut self.update_s,
            time_s,
            ego,
            observations,
            motion,
        )?;
        self.frames += 1;
        Ok(Frame {
            index,
            time_s,
            ego: *ego,
            scan: None,
            segments: &[],
            observations,
            classes: &[],
            motion,
            trackers: &self.trackers,
            update_s: &self.update_s,
            feedback: &[],
        })
    }

    fn update_trackers(
        trackers: &mut [Tracker],
        update_s: &mut [f64],
        time_s: f64,
        ego: &Pose,
        observations: &[Observation],
        motion: Option<&FrameMotion>,
    ) -> Result<()> {
        for (tracker, took) in trackers.iter_mut().zip(update_s.iter_mut()) {
            let started = Instant::now();
            tracker.update_with_motion(time_s, ego, observations, motion)?;
            *took = started.elapsed().as_secs_f64();
        }
        Ok(())
    }

    /// The first (or only) tracker, for its configuration and statistics.
    pub fn tracker(&self) -> &Tracker {
        &self.trackers[0]
    }

    /// Every tracker, in the order of the modes given.
    pub fn trackers(&self) -> &[Tracker] {
        &self.trackers
    }

    /// The perception stage (`None` for a tracking-only pipeline).
    pub fn perception(&self) -> Option<&Perception> {
        self.perception.as_ref()
    }

    /// Frames processed so far.
    pub fn frames(&self) -> usize {
        self.frames
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One tracker per configuration, in order, each with exactly its configuration; the
    /// per-mode constructors are the special case; none is an error.
    #[test]
    fn one_tracker_per_tracking_configuration() {
        let base = TrackingConfig::default();
        let wide = TrackingConfig {
            gate_chi2: 40.0,
            association: AssociationMode::Conventional,
            ..base.clone()
        };
        let p = Pipeline::trackers_for(&[base.clone(), wide.clone()]).unwrap();
        let got: Vec<&TrackingConfig> = p.trackers().iter().map(|t| t.config()).collect();
        assert_eq!(got, vec![&base, &wide]);
        let p = Pipeline::trackers_only(&wide, &[AssociationMode::Enhanced]).unwrap();
        assert_eq!(p.tracker().config().gate_chi2, 40.0);
        assert_eq!(p.tracker().config().association, AssociationMode::Enhanced);
        assert!(Pipeline::trackers_for(&[]).is_err());
        let p = Pipeline::with_trackings(&Config::default(), std::slice::from_ref(&wide)).unwrap();
        assert!(p.perception().is_some());
        assert_eq!(p.tracker().config(), &wide);
    }
}
