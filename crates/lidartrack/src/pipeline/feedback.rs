//! Segmentation feedback: one tracker's predictions and the scan's perceived segments in, the
//! segments and observations that tracker is given out, where a segment that holds more than
//! one of its tracks (or two bodies by its shape) is split ([`crate::resegment`]).
//!
//! Each tracker of a pipeline gets its own, since its own tracks claim the segments. A part's
//! observation is its parent's moved by the part's offset from the parent's centroid (so the
//! parent's deskewing carries over), with the part's own features, size and class; its motion
//! evidence is the parent's.

use crate::classify::{ClassProbs, Classifier, SemanticClass};
use crate::config::Config;
use crate::detect::{Normaliser, Segment};
use crate::error::Result;
use crate::motion::FrameMotion;
use crate::resegment::{ResegmentStats, Resegmenter, SegmentLimits};
use crate::track::{Observation, Tracker};
use crate::types::{FeatureVector, Point};

use super::perception::{classifier_of, Perceived};

/// The observation of a part of a split segment: its parent's (`whole`) moved by the part's
/// centroid offset from the parent's (`offset_m`, x and y, metres: the parent's deskewing
/// carries over), with the part's own raw `features` (normalised here) and box `extent_m`;
/// `keep_out_of_model` as `[resegmentation] parts_update_geometric_model` is false. The class
/// is left as the parent's for the caller to replace.
pub fn part_observation(
    whole: &Observation,
    offset_m: [f64; 2],
    features: &FeatureVector,
    extent_m: [f64; 3],
    normaliser: &Normaliser,
    keep_out_of_model: bool,
) -> Observation {
    let mut o = whole.clone();
    o.position_vehicle_m[0] += offset_m[0];
    o.position_vehicle_m[1] += offset_m[1];
    o.features = Some(normaliser.apply(features));
    o.size_m = Some(extent_m);
    o.keep_out_of_model = keep_out_of_model;
    o
}

/// One tracker's re-segmentation and what it made of the last scan.
#[derive(Debug)]
pub struct Feedback {
    resegmenter: Resegmenter,
    classifier: Option<Classifier>,
    normaliser: Normaliser,
    offset_m: [f64; 2],
    parts_in_model: bool,
    min_part_person: f64,
    /// Parents of the parts the classifier refused this scan.
    no_body: Vec<usize>,
    claims_world: Vec<[f64; 2]>,
    claims: Vec<[f64; 2]>,
    observations: Vec<Observation>,
    classes: Vec<ClassProbs>,
    motion: FrameMotion,
    has_motion: bool,
}

impl Feedback {
    /// The feedback `[resegmentation]` asks for (`None` when it is disabled).
    pub fn of(cfg: &Config) -> Result<Option<Self>> {
        if !cfg.resegmentation.enabled {
            return Ok(None);
        }
        let limits = SegmentLimits {
            min_points: cfg.detection.min_points,
            min_layers: cfg.detection.min_layers,
        };
        Ok(Some(Self {
            resegmenter: Resegmenter::new(&cfg.resegmentation, limits)?,
            classifier: classifier_of(cfg)?,
            normaliser: cfg.detection.normaliser(),
            offset_m: [cfg.sensor.offset_x_m, cfg.sensor.offset_y_m],
            parts_in_model: cfg.resegmentation.parts_update_geometric_model,
            min_part_person: cfg.resegmentation.min_part_person_probability,
            no_body: Vec::new(),
            claims_world: Vec::new(),
            claims: Vec::new(),
            observations: Vec::new(),
            classes: Vec::new(),
            motion: FrameMotion::default(),
            has_motion: false,
        }))
    }

    /// Re-segments the scan `points` perceived as `p` with `tracker`'s predictions for
    /// `time_s`.
    pub fn apply(&mut self, tracker: &Tracker, time_s: f64, points: &[Point], p: &Perceived<'_>) {
        let ground = p.ground_mask;
        self.claims_world.clear();
        tracker.predicted_positions(time_s, &mut self.claims_world);
        self.claims.clear();
        self.claims.extend(self.claims_world.iter().map(|&[x, y]| {
            let (x_v, y_v) = p.ego.world_to_vehicle(x, y);
            [x_v - self.offset_m[0], y_v - self.offset_m[1]]
        }));
        self.resegmenter
            .resegment(points, p.segments, p.classes, &self.claims);
        // Classes of the output segments: the detected ones' unless a split happened, when the
        // parts are classified; a part the classifier does not take for a person is no body, so
        // its segment is made whole again (docs/method.md §6.5) and the rest classified anew.
        self.classes.clear();
        let mut classified = false;
        if let Some(c) = &mut self.classifier {
            // Each round that refuses a part makes at least one segment whole again: it ends.
            loop {
                if !self.resegmenter.is_part().iter().any(|&b| b) {
                    break;
                }
                let probs = c.classify(points, ground, self.resegmenter.segments());
                let person = SemanticClass::Person.index();
                self.no_body.clear();
                self.no_body.extend(
                    probs
                        .iter()
                        .zip(self.resegmenter.parents())
                        .zip(self.resegmenter.is_part())
                        .filter(|((q, _), &part)| part && q[person] < self.min_part_person)
                        .map(|((_, &parent), _)| parent),
                );
                if self.no_body.is_empty() {
                    self.classes.extend_from_slice(probs);
                    classified = true;
                    break;
                }
                let no_body = &self.no_body;
                self.resegmenter
                    .undo_splits(p.segments, |parent| no_body.contains(&parent));
            }
        }
        let segments = self.resegmenter.segments();
        let parents = self.resegmenter.parents();
        let is_part = self.resegmenter.is_part();
        self.observations.clear();
        for (k, (seg, &parent)) in segments.iter().zip(parents).enumerate() {
            let whole = &p.observations[parent];
            let o = if is_part[k] {
                let c = p.segments[parent].centroid_m;
                part_observation(
                    whole,
                    [seg.centroid_m[0] - c[0], seg.centroid_m[1] - c[1]],
                    &seg.features,
                    seg.extent_m,
                    &self.normaliser,
                    !self.parts_in_model,
                )
            } else {
                whole.clone()
            };
            self.observations.push(Observation {
                source_index: k,
                ..o
            });
        }
        if classified {
            for (o, q) in self.observations.iter_mut().zip(&self.classes) {
                o.class_probs = Some(*q);
            }
        } else {
            self.classes
                .extend(parents.iter().filter_map(|&s| p.classes.get(s).copied()));
        }
        self.has_motion = p.motion.is_some();
        if let Some(m) = p.motion {
            self.resegmenter.remap_motion(m, &mut self.motion);
        }
    }

    /// The segments the tracker was given (sensor frame).
    pub fn segments(&self) -> &[Segment] {
        self.resegmenter.segments()
    }

    /// The observations the tracker was given (vehicle frame).
    pub fn observations(&self) -> &[Observation] {
        &self.observations
    }

    /// The segments' class probabilities (empty without classification).
    pub fn classes(&self) -> &[ClassProbs] {
        &self.classes
    }

    /// The segments' motion evidence, when perception gathered it.
    pub fn motion(&self) -> Option<&FrameMotion> {
        self.has_motion.then_some(&self.motion)
    }

    /// Each segment's detected parent.
    pub fn parents(&self) -> &[usize] {
        self.resegmenter.parents()
    }

    /// Per segment, whether it is a part of a split segment.
    pub fn is_part(&self) -> &[bool] {
        self.resegmenter.is_part()
    }

    /// What re-segmentation did so far.
    pub fn stats(&self) -> ResegmentStats {
        self.resegmenter.stats()
    }
}
