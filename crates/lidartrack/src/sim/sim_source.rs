//! The simulator as a [`ScanSource`]: a scenario and a seed in; its scans (sensor frame, rings
//! set), its GPS/INS poses as live poses and its ground truth out, exactly as a run on a real
//! sensor with a GPS would see them.
//!
//! The simulator runs on its own thread one or two frames ahead, so ray casting and
//! detection/tracking overlap on two cores.
//!
//! Ego poses: the tracker must see the noisy GPS/INS pose at the GPS rate, never the true one.
//! Each delivered scan updates [`ScanSource::live_poses`] to the last eight GPS samples up to
//! the end of that scan (the sample at or before the frame time when the frame brings none, the
//! true pose with GPS off).

use std::sync::mpsc::{sync_channel, Receiver};
use std::thread::JoinHandle;

use super::{GroundTruth, Label, Scenario, SimFrame};
use crate::error::{Error, Result};
use crate::source::ScanSource;
use crate::types::{Pose, PoseTrack, Scan};

/// GPS samples kept for the live pose track: enough to interpolate across one scan.
const GPS_KEPT: usize = 8;

/// A scenario's frames, one scan at a time, simulated on a thread of their own.
pub struct SimSource {
    rx: Receiver<SimFrame>,
    worker: Option<JoinHandle<()>>,
    total: usize,
    gps_history: Vec<Pose>,
    live: Option<PoseTrack>,
    truth: Vec<GroundTruth>,
    true_poses: Vec<Pose>,
    last_labels: Vec<Label>,
}

impl SimSource {
    /// Starts simulating `scenario` with `seed`; `frames` stops after that many frames
    /// (default: the scenario's duration).
    pub fn spawn(scenario: &Scenario, seed: u64, frames: Option<usize>) -> Result<Self> {
        let mut run = super::run(scenario, seed)?;
        if let Some(n) = frames {
            run = run.with_frames(n);
        }
        let total = frames.unwrap_or_else(|| run.simulator().num_frames());
        let (tx, rx) = sync_channel(2);
        let worker = std::thread::Builder::new()
            .name("lidartrack-sim".into())
            .spawn(move || {
                for frame in run {
                    if tx.send(frame).is_err() {
                        break; // the consumer stopped early
                    }
                }
            })
            .map_err(|e| Error::invalid("simulator", format!("cannot start its thread: {e}")))?;
        Ok(Self {
            rx,
            worker: Some(worker),
            total,
            gps_history: Vec::new(),
            live: None,
            truth: Vec::new(),
            true_poses: Vec::new(),
            last_labels: Vec::new(),
        })
    }

    /// Frames the source will deliver in all.
    pub fn total_frames(&self) -> usize {
        self.total
    }

    /// Every object of every frame delivered so far, in frame order.
    pub fn ground_truth(&self) -> &[GroundTruth] {
        &self.truth
    }

    /// The true vehicle pose of every frame delivered so far.
    pub fn true_poses(&self) -> &[Pose] {
        &self.true_poses
    }

    /// What each point of the last delivered scan hit, parallel to its points (for judging
    /// segments against the truth, e.g. a segment holding two people).
    pub fn last_labels(&self) -> &[Label] {
        &self.last_labels
    }
}

impl ScanSource for SimSource {
    fn next_scan(&mut self) -> Option<Result<Scan>> {
        let Ok(frame) = self.rx.recv() else {
            // The channel closes when the simulator is done, or when its thread died.
            let died = self.worker.take().map(JoinHandle::join);
            return match died {
                Some(Err(_)) => Some(Err(Error::invalid(
                    "simulator",
                    "its thread panicked; the scans after this point are missing",
                ))),
                _ => None,
            };
        };
        self.truth.extend(frame.ground_truth.iter().copied());
        self.true_poses.push(frame.true_pose);
        self.last_labels = frame.labels;
        self.gps_history.extend(frame.gps_samples.iter().copied());
        if self.gps_history.is_empty() {
            self.gps_history
                .push(frame.gps_pose.unwrap_or(frame.true_pose));
        }
        let keep_from = self.gps_history.len().saturating_sub(GPS_KEPT);
        self.gps_history.drain(..keep_from);
        match PoseTrack::new(self.gps_history.clone()) {
            Ok(track) => self.live = Some(track),
            Err(e) => return Some(Err(e)),
        }
        Some(Ok(frame.scan))
    }

    fn live_poses(&self) -> Option<PoseTrack> {
        self.live.clone()
    }
}
