//! Training and scoring the segment classifier: a multinomial logistic regression (linfa-logistic,
//! exported as the product's [`LinearModel`]) with or without squared entries, and a decision
//! tree (linfa-trees) as the second model family. In: [`Sample`]s. Out: a fitted model and its
//! per-class precision and recall on other samples.

use linfa::prelude::*;
use linfa_logistic::MultiLogisticRegression;
use linfa_trees::DecisionTree;
use ndarray::{Array1, Array2};

use super::samples::Sample;
use lidartrack::classify::{
    LinearModel, SemanticClass, DESCRIPTOR_LEN, DESCRIPTOR_NAMES, NUM_CLASSES,
};
use lidartrack::error::{Error, Result};

/// A model family and its setting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Family {
    /// Multinomial logistic regression with L2 weight `alpha`, on the standardised entries
    /// (and their squares when `quadratic`).
    Logistic {
        /// Squares of the standardised entries as further inputs.
        quadratic: bool,
        /// L2 regularisation weight.
        alpha: f64,
    },
    /// A decision tree (Gini) of at most `depth` levels.
    Tree {
        /// Maximum depth.
        depth: usize,
    },
}

impl Family {
    /// Short name for tables.
    pub fn name(&self) -> String {
        match self {
            Family::Logistic { quadratic, alpha } => format!(
                "logistic{} α={alpha}",
                if *quadratic { " + squares" } else { "" }
            ),
            Family::Tree { depth } => format!("decision tree depth {depth}"),
        }
    }
}

/// A fitted model of either family.
pub enum Fitted {
    /// The product's model.
    Linear(LinearModel),
    /// A tree (studies only).
    Tree(DecisionTree<f64, usize>),
}

impl Fitted {
    /// The most likely class of each sample.
    pub fn predict(&self, samples: &[&Sample]) -> Vec<SemanticClass> {
        match self {
            Fitted::Linear(m) => samples
                .iter()
                .map(|s| {
                    let p = m.predict(&s.descriptor);
                    let k = (0..NUM_CLASSES)
                        .max_by(|&a, &b| p[a].total_cmp(&p[b]))
                        .unwrap_or(NUM_CLASSES - 1);
                    SemanticClass::ALL[k]
                })
                .collect(),
            Fitted::Tree(t) => {
                let x = matrix(samples);
                t.predict(&x)
                    .iter()
                    .map(|&k| SemanticClass::ALL[k.min(NUM_CLASSES - 1)])
                    .collect()
            }
        }
    }
}

fn matrix(samples: &[&Sample]) -> Array2<f64> {
    let mut x = Array2::zeros((samples.len(), DESCRIPTOR_LEN));
    for (i, s) in samples.iter().enumerate() {
        for k in 0..DESCRIPTOR_LEN {
            let v = s.descriptor[k];
            x[(i, k)] = if v.is_finite() { v } else { 0.0 };
        }
    }
    x
}

/// The training set with every (source, class) cell brought to the same size, so neither the
/// most numerous class (other) nor the largest source decides the model: cells larger than
/// the median cell are thinned evenly, smaller ones repeated.
pub fn balanced<'a>(samples: &[&'a Sample]) -> Vec<&'a Sample> {
    let mut cells: std::collections::BTreeMap<(super::samples::Source, usize), Vec<&'a Sample>> =
        Default::default();
    for s in samples {
        cells
            .entry((s.source, s.class.index()))
            .or_default()
            .push(s);
    }
    let mut sizes: Vec<usize> = cells.values().map(Vec::len).collect();
    sizes.sort_unstable();
    let target = sizes.get(sizes.len() / 2).copied().unwrap_or(0).max(1);
    let mut out = Vec::new();
    for cell in cells.values() {
        for k in 0..target {
            out.push(cell[k * cell.len() / target]);
        }
    }
    out
}

/// Fits `family` on `samples` (balanced first).
pub fn fit(family: Family, samples: &[&Sample], about: &str) -> Result<Fitted> {
    let train = balanced(samples);
    if train.is_empty() {
        return Err(Error::invalid("classifier training", "no samples"));
    }
    let x = matrix(&train);
    let y: Array1<usize> = train.iter().map(|s| s.class.index()).collect();
    match family {
        Family::Tree { depth } => {
            let ds = Dataset::new(x, y);
            let t = DecisionTree::params()
                .max_depth(Some(depth))
                .min_weight_leaf(5.0)
                .fit(&ds)
                .map_err(|e| Error::invalid("decision tree", e.to_string()))?;
            Ok(Fitted::Tree(t))
        }
        Family::Logistic { quadratic, alpha } => {
            let n = x.nrows() as f64;
            let mean: Vec<f64> = (0..DESCRIPTOR_LEN).map(|k| x.column(k).sum() / n).collect();
            let std: Vec<f64> = (0..DESCRIPTOR_LEN)
                .map(|k| {
                    let v = x
                        .column(k)
                        .iter()
                        .map(|v| (v - mean[k]).powi(2))
                        .sum::<f64>()
                        / n;
                    v.sqrt().max(1e-6)
                })
                .collect();
            let inputs = DESCRIPTOR_LEN * if quadratic { 2 } else { 1 };
            let mut z = Array2::zeros((x.nrows(), inputs));
            for i in 0..x.nrows() {
                for k in 0..DESCRIPTOR_LEN {
                    let v = (x[(i, k)] - mean[k]) / std[k];
                    z[(i, k)] = v;
                    if quadratic {
                        z[(i, DESCRIPTOR_LEN + k)] = v * v;
                    }
                }
            }
            let ds = Dataset::new(z, y);
            let m = MultiLogisticRegression::default()
                .alpha(alpha)
                .max_iterations(300)
                .fit(&ds)
                .map_err(|e| Error::invalid("logistic regression", e.to_string()))?;
            // linfa orders its outputs by the classes present; a class absent from training
            // gets no weight and a bias that never wins.
            let mut weights = vec![vec![0.0; inputs]; NUM_CLASSES];
            let mut bias = vec![-50.0; NUM_CLASSES];
            for (j, &c) in m.classes().iter().enumerate() {
                for (k, w) in weights[c].iter_mut().enumerate() {
                    *w = m.params()[(k, j)];
                }
                bias[c] = m.intercept()[j];
            }
            Ok(Fitted::Linear(LinearModel {
                about: about.to_string(),
                descriptor: DESCRIPTOR_NAMES.iter().map(|s| s.to_string()).collect(),
                classes: SemanticClass::ALL
                    .iter()
                    .map(|c| c.as_str().to_string())
                    .collect(),
                quadratic,
                mean,
                std,
                weights,
                bias,
            }))
        }
    }
}

/// A confusion matrix: `counts[truth][predicted]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Confusion {
    /// Counts by true class (rows) and predicted class (columns).
    pub counts: [[usize; NUM_CLASSES]; NUM_CLASSES],
}

impl Confusion {
    /// The confusion of `predicted` against the samples' classes.
    pub fn of(samples: &[&Sample], predicted: &[SemanticClass]) -> Self {
        let mut c = Self::default();
        for (s, p) in samples.iter().zip(predicted) {
            c.counts[s.class.index()][p.index()] += 1;
        }
        c
    }

    /// Adds another's counts.
    pub fn add(&mut self, o: &Confusion) {
        for i in 0..NUM_CLASSES {
            for j in 0..NUM_CLASSES {
                self.counts[i][j] += o.counts[i][j];
            }
        }
    }

    /// Precision of `c` (`None` when nothing was predicted `c`).
    pub fn precision(&self, c: SemanticClass) -> Option<f64> {
        let k = c.index();
        let col: usize = (0..NUM_CLASSES).map(|i| self.counts[i][k]).sum();
        (col > 0).then(|| self.counts[k][k] as f64 / col as f64)
    }

    /// Recall of `c` (`None` without samples of `c`).
    pub fn recall(&self, c: SemanticClass) -> Option<f64> {
        let k = c.index();
        let row: usize = self.counts[k].iter().sum();
        (row > 0).then(|| self.counts[k][k] as f64 / row as f64)
    }

    /// Mean F1 over the classes with samples (a class predicted never scores 0).
    pub fn macro_f1(&self) -> f64 {
        let mut sum = 0.0;
        let mut n = 0;
        for c in SemanticClass::ALL {
            let Some(r) = self.recall(c) else { continue };
            let p = self.precision(c).unwrap_or(0.0);
            sum += if p + r > 0.0 {
                2.0 * p * r / (p + r)
            } else {
                0.0
            };
            n += 1;
        }
        if n == 0 {
            0.0
        } else {
            sum / n as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::samples::Source;
    use super::*;

    /// Three classes that differ in height and length, with noise.
    fn toy() -> Vec<Sample> {
        let mut out = Vec::new();
        for i in 0..300 {
            let c = SemanticClass::ALL[i % 3];
            let mut d = [0.0; DESCRIPTOR_LEN];
            let jitter = ((i * 7919) % 100) as f64 / 100.0 - 0.5;
            d[0] = [1.7, 1.5, 3.0][i % 3] + 0.2 * jitter;
            d[1] = [0.5, 4.0, 0.6][i % 3] + 0.2 * jitter;
            out.push(Sample {
                descriptor: d,
                class: c,
                source: Source::Simulator,
                block: i % 5,
            });
        }
        out
    }

    #[test]
    fn both_families_learn_a_separable_toy_problem() {
        let s = toy();
        let refs: Vec<&Sample> = s.iter().collect();
        for f in [
            Family::Logistic {
                quadratic: false,
                alpha: 0.01,
            },
            Family::Logistic {
                quadratic: true,
                alpha: 0.01,
            },
            Family::Tree { depth: 4 },
        ] {
            let m = fit(f, &refs, "toy").unwrap();
            let c = Confusion::of(&refs, &m.predict(&refs));
            assert!(c.macro_f1() > 0.99, "{}: {:?}", f.name(), c.counts);
        }
    }

    #[test]
    fn precision_and_recall_are_those_of_the_hand_counted_matrix() {
        let c = Confusion {
            counts: [[8, 1, 1], [0, 5, 5], [2, 0, 18]],
        };
        assert_eq!(c.recall(SemanticClass::Person), Some(0.8));
        assert_eq!(c.precision(SemanticClass::Person), Some(0.8));
        assert_eq!(c.recall(SemanticClass::Vehicle), Some(0.5));
        assert!((c.precision(SemanticClass::Vehicle).unwrap() - 5.0 / 6.0).abs() < 1e-12);
        assert!((c.precision(SemanticClass::Other).unwrap() - 18.0 / 24.0).abs() < 1e-12);
    }

    #[test]
    fn balancing_gives_every_cell_the_median_size() {
        let mut s = toy();
        s.truncate(30); // 10 per class
        s.extend(toy().into_iter().take(3).map(|mut x| {
            x.source = Source::Kitti;
            x
        }));
        let refs: Vec<&Sample> = s.iter().collect();
        let b = balanced(&refs);
        // Six cells (two sources × three classes): sizes 1,1,1,10,10,10 → median 10.
        assert_eq!(b.len(), 60);
    }
}
