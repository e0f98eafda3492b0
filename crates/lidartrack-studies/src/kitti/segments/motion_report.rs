//! The motion evidence of segments against the labels (`--detection-report`): do the segments
//! of labelled objects that move carry free-space evidence of motion, and do those of static
//! ones (parked cars, standing people) and the unlabelled ones (walls, trees, poles) not?
//!
//! In, per frame: the labelled boxes, each object's world-frame speed (`agnostic`'s rule:
//! moving above 0.5 m/s), the scan's points, the segments and their evidence
//! ([`lidartrack::motion::FrameMotion`]). Out: object-frames and segment-frames by group and
//! labelled state, and how many carry evidence. A segment *carries evidence* when its arrival
//! test (this frame) or its departure test (a later frame's, against this segment) found at
//! least `motion_free_on` of at least `motion_min_tested` points free: the threshold at which
//! the tracker counts a vote for moving.

use std::collections::{HashMap, VecDeque};

use super::report::LabelBox;
use crate::kitti::agnostic::{Group, MOVING_MPS};
use lidartrack::motion::{FrameMotion, MotionEvidence};
use lidartrack::track::TrackingConfig;
use lidartrack::types::Point;

/// Labelled state of an object in one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum State {
    Moving,
    Static,
}

/// Who a segment belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Owner {
    /// A labelled object of a group: (group, state, frame, label id).
    Object(Group, State, i64, i64),
    /// A labelled object of no group (Misc), or none.
    Other,
}

/// One cell: how many, and how many carry evidence.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EvidenceCell {
    /// Object-frames (labelled rows) or segment-frames.
    pub total: usize,
    /// Those with a segment carrying evidence.
    pub with_evidence: usize,
}

/// See the module docs.
#[derive(Debug, Clone, Default)]
pub struct MotionReport {
    min_tested: u32,
    free_on: f64,
    /// `[group][state]`: labelled object-frames with at least one segment.
    objects: [[EvidenceCell; 2]; 2],
    /// Segment-frames of no labelled object of a group.
    unlabelled: EvidenceCell,
    /// Per object-frame with a segment: whether one carries evidence.
    object_evidence: HashMap<(Group, State, i64, i64), bool>,
    /// The owners of recent frames' segments, newest last (for their departure tests).
    recent: VecDeque<Vec<Owner>>,
    /// Per recent frame and segment of no labelled object: whether it carries evidence yet.
    recent_unlabelled: VecDeque<Vec<bool>>,
}

impl MotionReport {
    /// An empty report with the tracker's vote thresholds.
    pub fn new(cfg: &TrackingConfig) -> Self {
        Self {
            min_tested: cfg.motion_min_tested,
            free_on: cfg.motion_free_on,
            ..Self::default()
        }
    }

    fn carries(&self, e: &MotionEvidence) -> bool {
        e.tested >= self.min_tested && f64::from(e.free) >= self.free_on * f64::from(e.tested)
    }

    /// Adds frame `frame`: its labels, each label's speed by `(frame, id)`, the scan's points,
    /// its segments' point indices and the motion evidence of the frame.
    pub fn add_frame(
        &mut self,
        frame: i64,
        labels: &[LabelBox],
        speeds: &HashMap<(i64, i64), f64>,
        points: &[Point],
        segments: &[&[u32]],
        motion: Option<&FrameMotion>,
    ) {
        let owners: Vec<Owner> = segments
            .iter()
            .map(|seg| owner(frame, labels, speeds, points, seg))
            .collect();
        let n = owners.len();
        self.recent.push_back(owners);
        self.recent_unlabelled.push_back(vec![false; n]);
        let newest = self.recent.len() - 1;
        for k in 0..n {
            let e = motion
                .and_then(|m| m.arrival.get(k))
                .is_some_and(|e| self.carries(e));
            self.mark(newest, k, e, true);
        }
        if let Some(m) = motion.filter(|m| m.departure_frames_ago > 0) {
            if let Some(i) = newest.checked_sub(m.departure_frames_ago) {
                for k in 0..self.recent[i].len() {
                    if m.departure.get(k).is_some_and(|e| self.carries(e)) {
                        self.mark(i, k, true, false);
                    }
                }
            }
        }
        while self.recent.len() > lidartrack::motion::MotionConfig::MAX_STORED_SCANS {
            self.recent.pop_front();
            self.recent_unlabelled.pop_front();
        }
    }

    /// Counts segment `k` of the stored frame `i` with evidence `e`: `first` when the segment
    /// is seen (counted once), else a later departure test that may add evidence to it.
    fn mark(&mut self, i: usize, k: usize, e: bool, first: bool) {
        match self.recent[i][k] {
            Owner::Object(g, s, f, id) => {
                let key = (g, s, f, id);
                let cell = &mut self.objects[g.index()][s as usize];
                match self.object_evidence.get(&key).copied() {
                    None => {
                        cell.total += 1;
                        cell.with_evidence += usize::from(e);
                        self.object_evidence.insert(key, e);
                    }
                    Some(false) if e => {
                        cell.with_evidence += 1;
                        self.object_evidence.insert(key, true);
                    }
                    Some(_) => {}
                }
            }
            Owner::Other => {
                let seen = &mut self.recent_unlabelled[i][k];
                if first {
                    self.unlabelled.total += 1;
                }
                if e && !*seen {
                    *seen = true;
                    self.unlabelled.with_evidence += 1;
                }
            }
        }
    }

    /// The cell of labelled `group` objects in `moving` or static state.
    pub fn objects(&self, group: Group, moving: bool) -> EvidenceCell {
        self.objects[group.index()][if moving { 0 } else { 1 }]
    }

    /// The report as a text table (what `lidartrack kitti --detection-report` prints).
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "motion evidence: segments with at least {:.0} % of at least {} tested points free \
             (arrival or departure), by labelled object-frames",
            100.0 * self.free_on,
            self.min_tested
        );
        let _ = writeln!(
            s,
            "{:<9} {:<8} {:>14} {:>14} {:>7}",
            "group", "labelled", "object-frames", "with evidence", "%"
        );
        for g in Group::ALL {
            for moving in [true, false] {
                let c = self.objects(g, moving);
                let _ = writeln!(
                    s,
                    "{:<9} {:<8} {:>14} {:>14} {:>7.1}",
                    g.name(),
                    if moving { "moving" } else { "static" },
                    c.total,
                    c.with_evidence,
                    pct(c)
                );
            }
        }
        let c = self.unlabelled;
        let _ = writeln!(
            s,
            "{:<18} {:>14} {:>14} {:>7.1}   (segment-frames)",
            "unlabelled",
            c.total,
            c.with_evidence,
            pct(c)
        );
        s
    }
}

fn pct(c: EvidenceCell) -> f64 {
    if c.total == 0 {
        0.0
    } else {
        100.0 * c.with_evidence as f64 / c.total as f64
    }
}

/// The labelled object holding most of a segment's points (more than half, box grown 0.1 m),
/// with its group and state; `Other` for none or an object of no group.
fn owner(
    frame: i64,
    labels: &[LabelBox],
    speeds: &HashMap<(i64, i64), f64>,
    points: &[Point],
    seg: &[u32],
) -> Owner {
    let mut count = vec![0usize; labels.len()];
    for &i in seg {
        let p = &points[i as usize];
        if let Some(k) = labels.iter().position(|l| l.contains(p, 0.1)) {
            count[k] += 1;
        }
    }
    let Some(k) = (0..labels.len()).find(|&k| 2 * count[k] > seg.len().max(1)) else {
        return Owner::Other;
    };
    let l = &labels[k];
    let Some(g) = l.group else {
        return Owner::Other;
    };
    let moving = speeds.get(&(frame, l.id)).is_some_and(|&v| v > MOVING_MPS);
    Owner::Object(
        g,
        if moving { State::Moving } else { State::Static },
        frame,
        l.id,
    )
}
