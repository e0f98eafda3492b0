//! A track's class, accumulated over its segments (Teichman, Levinson & Thrun 2011): the log of
//! each class's probability summed over the observed segments, with a forgetting factor so an
//! early run of merged or cut segments does not fix the class for ever. In: one segment's
//! [`ClassProbs`] per observation. Out: the track's probabilities and most likely class.

use super::model::softmax;
use super::{ClassProbs, SemanticClass, NUM_CLASSES};

/// The smallest probability one segment can give a class: one odd segment (a person merged
/// with a bush) moves the belief but cannot veto a class on its own.
const PROB_FLOOR: f64 = 0.05;
/// Weight of the evidence so far against a new segment's: about the last 20 segments count.
const FORGET: f64 = 0.95;

/// A track's accumulated class evidence.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ClassBelief {
    log_evidence: [f64; NUM_CLASSES],
    segments: u32,
}

impl ClassBelief {
    /// Adds one segment's probabilities.
    pub fn observe(&mut self, p: &ClassProbs) {
        for (e, &q) in self.log_evidence.iter_mut().zip(p) {
            let q = if q.is_finite() {
                q
            } else {
                1.0 / NUM_CLASSES as f64
            };
            *e = FORGET * *e + q.max(PROB_FLOOR).ln();
        }
        self.segments = self.segments.saturating_add(1);
    }

    /// Segments seen (0: no classified observation yet).
    pub fn segments(&self) -> u32 {
        self.segments
    }

    /// The probability of each class given the segments so far (uniform before any).
    pub fn probabilities(&self) -> ClassProbs {
        softmax(self.log_evidence)
    }

    /// The most likely class and its probability; [`SemanticClass::Other`] at 1/3 before any
    /// segment.
    pub fn most_likely(&self) -> (SemanticClass, f64) {
        let p = self.probabilities();
        if self.segments == 0 {
            return (SemanticClass::Other, p[SemanticClass::Other.index()]);
        }
        let mut best = 0;
        for k in 1..NUM_CLASSES {
            if p[k] > p[best] {
                best = k;
            }
        }
        (SemanticClass::ALL[best], p[best])
    }

    /// True when the belief gives `class` at least probability `p`.
    pub fn is(&self, class: SemanticClass, p: f64) -> bool {
        self.segments > 0 && self.probabilities()[class.index()] >= p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_odd_segment_does_not_flip_a_settled_class() {
        let mut b = ClassBelief::default();
        assert_eq!(b.most_likely().0, SemanticClass::Other);
        for _ in 0..10 {
            b.observe(&[0.8, 0.1, 0.1]);
        }
        assert_eq!(b.most_likely().0, SemanticClass::Person);
        b.observe(&[0.0, 1.0, 0.0]);
        let (c, p) = b.most_likely();
        assert_eq!(c, SemanticClass::Person);
        assert!(p > 0.9, "{p}");
    }

    #[test]
    fn a_long_run_of_other_evidence_does_flip_it() {
        let mut b = ClassBelief::default();
        for _ in 0..10 {
            b.observe(&[0.8, 0.1, 0.1]);
        }
        let mut frames = 0;
        while b.most_likely().0 == SemanticClass::Person {
            b.observe(&[0.1, 0.1, 0.8]);
            frames += 1;
            assert!(frames < 30, "never flipped");
        }
        // The evidence of ten segments at 8:1 is worth about as many at 1:8, a little less
        // for having been forgotten a little.
        assert!((6..=10).contains(&frames), "{frames}");
        assert_eq!(b.most_likely().0, SemanticClass::Other);
    }

    #[test]
    fn two_segments_compose_as_a_product_of_probabilities() {
        let mut b = ClassBelief::default();
        b.observe(&[0.5, 0.3, 0.2]);
        b.observe(&[0.2, 0.6, 0.2]);
        let p = b.probabilities();
        let raw = [
            0.5f64.powf(FORGET) * 0.2,
            0.3f64.powf(FORGET) * 0.6,
            0.2f64.powf(FORGET) * 0.2,
        ];
        let s: f64 = raw.iter().sum();
        for k in 0..3 {
            assert!((p[k] - raw[k] / s).abs() < 1e-12);
        }
    }
}
