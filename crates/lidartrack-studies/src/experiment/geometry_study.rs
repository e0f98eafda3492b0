//! What identifies a person from scan to scan: a study of the segment descriptors on detected
//! windows, judged by the decision the enhanced association has to make.
//!
//! In: detected windows (each observation with the person most of its points belong to, from
//! the simulator's labels). Out: per descriptor (the eight features, the box extents, the
//! range-compensated point count) and per normalisation (none, or standardised per range bin by
//! a model of people learned on *other* scenes), the **swap accuracy**: over every frame in which
//! two people within [`PAIR_DISTANCE_M`] of each other both have an observation and a history of
//! at least [`MIN_HISTORY`] observations, the fraction for which the descriptor's distance to the
//! two people's models (the mean of their last [`MODEL_WINDOW`] observations) prefers the true
//! assignment over the swapped one (ties count half). 50 % means the descriptor cannot tell the
//! two apart; it is the decision an ambiguous group asks for, without kinematics. The paper's
//! score (`track::GeometricModel` on all eight LiDARNet-normalised features) is measured the same
//! way, and so are the same form of score over all eleven range-standardised descriptors and,
//! as the yardstick the geometry competes with, a kinematic rule (each person's last two
//! observations extrapolated at constant velocity; the nearer prediction wins). Also reported:
//! the paper's score on only the tests the kinematic rule gets wrong (what geometry could add
//! if it spoke only there), and the intraclass correlation of each descriptor (between-person variance
//! over total, after the range normalisation), the classic measure of how much of a
//! descriptor's spread is identity rather than noise.

use std::collections::BTreeMap;

use serde::Serialize;

use super::windows::DetectedWindow;
use lidartrack::detect::Normaliser;
use lidartrack::track::geometric::{GeometricModel, GeometricParams};
use lidartrack::track::Observation;

/// People this close (true positions, metres) make a pair to test.
pub const PAIR_DISTANCE_M: f64 = 1.5;
/// Observations a person needs before a pair test.
pub const MIN_HISTORY: usize = 5;
/// A person's model: the mean of this many last observations (the paper's window).
pub const MODEL_WINDOW: usize = 20;
/// Width of a range bin of the range model, metres.
const RANGE_BIN_M: f64 = 1.0;
/// Number of range bins (0 … 16 m; beyond, the last).
const RANGE_BINS: usize = 16;
/// Observations a range bin needs to have its own statistics (else it takes the overall ones).
const MIN_BIN_SAMPLES: usize = 30;

/// The descriptors studied, in order.
const DESCRIPTORS: [&str; 11] = [
    "f1 num_points",
    "f2 sphericity",
    "f3 flatness",
    "f4 linearity",
    "f5 std_dev",
    "f6 kurtosis",
    "f7 avg_dev_median",
    "f8 residual_planarity",
    "extent xy (max)",
    "extent z",
    "points x range^2",
];

/// Number of descriptors.
const NDESC: usize = DESCRIPTORS.len();

/// The descriptor vector of an observation (raw features recovered from the normalised ones
/// with `norm`), or `None` without features or size.
fn descriptors(obs: &Observation, norm: &Normaliser) -> Option<[f64; NDESC]> {
    let f = obs.features?;
    let s = obs.size_m?;
    let mut d = [0.0; NDESC];
    for k in 0..8 {
        d[k] = f[k] * norm.std[k] + norm.mean[k];
    }
    d[8] = s[0].max(s[1]);
    d[9] = s[2];
    let r = obs.position_vehicle_m[0].hypot(obs.position_vehicle_m[1]);
    d[10] = d[0] * r * r;
    Some(d)
}

/// Horizontal range of an observation from the vehicle's reference point, metres.
fn range_of(obs: &Observation) -> f64 {
    obs.position_vehicle_m[0].hypot(obs.position_vehicle_m[1])
}

/// Per range bin, the mean and standard deviation of every descriptor over people.
#[derive(Debug, Clone, PartialEq, Serialize)]
struct RangeModel {
    /// `[bin][descriptor]` means.
    pub mean: Vec<[f64; NDESC]>,
    /// `[bin][descriptor]` standard deviations (> 0).
    pub sd: Vec<[f64; NDESC]>,
}

fn bin_of(range_m: f64) -> usize {
    ((range_m / RANGE_BIN_M).floor().max(0.0) as usize).min(RANGE_BINS - 1)
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, var.sqrt().max(1e-9))
}

impl RangeModel {
    /// Learns the model from `(range, descriptors)` of people's observations.
    pub(crate) fn learn(samples: &[(f64, [f64; NDESC])]) -> Self {
        let mut overall_m = [0.0; NDESC];
        let mut overall_s = [1.0; NDESC];
        if samples.len() >= 2 {
            for k in 0..NDESC {
                let v: Vec<f64> = samples.iter().map(|s| s.1[k]).collect();
                (overall_m[k], overall_s[k]) = mean_sd(&v);
            }
        }
        let mut mean = vec![overall_m; RANGE_BINS];
        let mut sd = vec![overall_s; RANGE_BINS];
        for b in 0..RANGE_BINS {
            let in_bin: Vec<&[f64; NDESC]> = samples
                .iter()
                .filter(|s| bin_of(s.0) == b)
                .map(|s| &s.1)
                .collect();
            if in_bin.len() < MIN_BIN_SAMPLES {
                continue;
            }
            for k in 0..NDESC {
                let v: Vec<f64> = in_bin.iter().map(|d| d[k]).collect();
                (mean[b][k], sd[b][k]) = mean_sd(&v);
            }
        }
        Self { mean, sd }
    }

    /// The descriptors standardised by the statistics of their range bin.
    pub(crate) fn standardise(&self, range_m: f64, d: &[f64; NDESC]) -> [f64; NDESC] {
        let b = bin_of(range_m);
        let mut z = [0.0; NDESC];
        for k in 0..NDESC {
            z[k] = (d[k] - self.mean[b][k]) / self.sd[b][k];
        }
        z
    }
}

/// One observation of a known person.
#[derive(Debug, Clone)]
struct Seen {
    frame: i64,
    time_s: f64,
    /// Segment position in the world (through the ego pose the tracker gets).
    world_m: [f64; 2],
    range_m: f64,
    d: [f64; NDESC],
    obs: Observation,
}

/// People's observations of one window, per person in frame order, and the pairs to test.
struct WindowPeople {
    people: BTreeMap<i64, Vec<Seen>>,
    /// `(frame, a, b)`: both within [`PAIR_DISTANCE_M`] at that frame.
    pairs: Vec<(i64, i64, i64)>,
}

fn window_people(w: &DetectedWindow, norm: &Normaliser) -> WindowPeople {
    let mut people: BTreeMap<i64, Vec<Seen>> = BTreeMap::new();
    for f in &w.frames {
        let mut taken = std::collections::BTreeSet::new();
        for (o, id) in f.observations.iter().zip(&f.truth_ids) {
            let Some(id) = id else { continue };
            // A person split into two segments in one frame: keep the first.
            if !taken.insert(*id) {
                continue;
            }
            if let Some(d) = descriptors(o, norm) {
                let (x, y) = f
                    .ego
                    .vehicle_to_world(o.position_vehicle_m[0], o.position_vehicle_m[1]);
                people.entry(*id).or_default().push(Seen {
                    frame: f.frame,
                    time_s: f.time_s,
                    world_m: [x, y],
                    range_m: range_of(o),
                    d,
                    obs: o.clone(),
                });
            }
        }
    }
    let mut by_frame: BTreeMap<i64, Vec<&lidartrack::eval::Row>> = BTreeMap::new();
    for r in &w.truth {
        by_frame.entry(r.frame).or_default().push(r);
    }
    let mut pairs = Vec::new();
    for (&f, rows) in &by_frame {
        for (i, a) in rows.iter().enumerate() {
            for b in &rows[i + 1..] {
                if (a.x_m - b.x_m).hypot(a.y_m - b.y_m) <= PAIR_DISTANCE_M {
                    pairs.push((f, a.id, b.id));
                }
            }
        }
    }
    WindowPeople { people, pairs }
}

/// The swap accuracy of one scoring rule over some windows, and the number of tests.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Accuracy {
    /// Fraction of pair tests decided right (ties half).
    pub accuracy: f64,
    /// Pair tests.
    pub tests: usize,
}

/// One row of the study: a descriptor (or the paper's score) and its accuracy per scene.
#[derive(Debug, Clone, Serialize)]
pub struct StudyRow {
    /// Descriptor or rule.
    pub name: String,
    /// Normalisation: `raw` or `range` (people's statistics per range bin, learned on the other
    /// scenes).
    pub normalisation: &'static str,
    /// Scene → accuracy on that scene.
    pub per_scene: BTreeMap<String, Accuracy>,
    /// Pooled over scenes.
    pub pooled: Accuracy,
    /// Intraclass correlation (between-person share of the variance), pooled.
    pub icc: f64,
}

/// Runs the study on `windows` (from several scenes). The range model used on a scene is
/// learned on the others (all of them when there is only one scene, which the caller should
/// say is in-sample).
pub fn study(
    windows: &[DetectedWindow],
    norm: &Normaliser,
    geo: &GeometricParams,
) -> Vec<StudyRow> {
    let scenes = scene_names(windows);
    let wp: Vec<(String, WindowPeople)> = windows
        .iter()
        .map(|w| (w.spec.scene.clone(), window_people(w, norm)))
        .collect();
    let models = range_models(&scenes, &wp);

    // Per scene, per rule: (right, tests).
    let mut tally: BTreeMap<&str, Vec<(f64, usize)>> = BTreeMap::new();
    // For the ICC: per descriptor (normalised by range), the values per person.
    let mut icc_values: IccValues = vec![BTreeMap::new(); NDESC];
    for (scene, p) in &wp {
        let rm = &models[scene];
        let t = tally
            .entry(scene.as_str())
            .or_insert_with(|| vec![(0.0, 0); N_RULES]);
        add_icc_values(&mut icc_values, scene, p, rm);
        for &(f, a, b) in &p.pairs {
            if let Some(test) = PairTest::at(p, f, a, b) {
                test.vote(rm, geo, t);
            }
        }
    }
    let icc: Vec<f64> = icc_values.iter().map(icc_of).collect();
    (0..N_RULES)
        .map(|rule| study_row(rule, &tally, &icc))
        .collect()
}

// The rules, by index into a scene's tally: each descriptor raw (`0..NDESC`) and
// range-normalised (`NDESC..2·NDESC`), then the paper's score, the same form of score over all
// eleven range-standardised descriptors, a kinematic yardstick (constant velocity from the last
// two observations), and the paper's score on the tests the yardstick gets wrong.
const RULE_PAPER: usize = 2 * NDESC;
const RULE_PAPER_FORM: usize = 2 * NDESC + 1;
const RULE_KINEMATICS: usize = 2 * NDESC + 2;
const RULE_PAPER_WHERE_KINEMATICS_ERRS: usize = 2 * NDESC + 3;
const N_RULES: usize = 2 * NDESC + 4;

/// Per descriptor, the range-normalised values of each `(scene, person)`.
type IccValues = Vec<BTreeMap<(String, i64), Vec<f64>>>;

/// The scenes of `windows`, sorted, each once.
fn scene_names(windows: &[DetectedWindow]) -> Vec<String> {
    let mut s: Vec<String> = windows.iter().map(|w| w.spec.scene.clone()).collect();
    s.dedup();
    s.sort();
    s.dedup();
    s
}

/// Per scene, the range model learned on the people of the other scenes (of all of them when
/// there is only one scene).
fn range_models(scenes: &[String], wp: &[(String, WindowPeople)]) -> BTreeMap<String, RangeModel> {
    scenes
        .iter()
        .map(|s| {
            let train: Vec<(f64, [f64; NDESC])> = wp
                .iter()
                .filter(|(sc, _)| sc != s || scenes.len() == 1)
                .flat_map(|(_, p)| p.people.values().flatten().map(|x| (x.range_m, x.d)))
                .collect();
            (s.clone(), RangeModel::learn(&train))
        })
        .collect()
}

/// Adds every observation of the people of one window of `scene`, standardised by `rm`.
fn add_icc_values(values: &mut IccValues, scene: &str, p: &WindowPeople, rm: &RangeModel) {
    for (id, seen) in &p.people {
        for s in seen {
            let z = rm.standardise(s.range_m, &s.d);
            for k in 0..NDESC {
                values[k]
                    .entry((scene.to_string(), *id))
                    .or_default()
                    .push(z[k]);
            }
        }
    }
}

/// One pair test: two people near each other at one frame, each with the history before it (at
/// most the last [`MODEL_WINDOW`] observations) and the observation at it.
struct PairTest<'a> {
    hist_a: &'a [Seen],
    hist_b: &'a [Seen],
    now_a: &'a Seen,
    now_b: &'a Seen,
}

impl<'a> PairTest<'a> {
    /// The test of people `a` and `b` at frame `f`, if both are observed then and have at
    /// least [`MIN_HISTORY`] observations before.
    fn at(p: &'a WindowPeople, f: i64, a: i64, b: i64) -> Option<Self> {
        let (sa, sb) = (p.people.get(&a)?, p.people.get(&b)?);
        let now = |s: &[Seen]| s.iter().position(|x| x.frame == f);
        let (ia, ib) = (now(sa)?, now(sb)?);
        if ia < MIN_HISTORY || ib < MIN_HISTORY {
            return None;
        }
        Some(Self {
            hist_a: &sa[ia.saturating_sub(MODEL_WINDOW)..ia],
            hist_b: &sb[ib.saturating_sub(MODEL_WINDOW)..ib],
            now_a: &sa[ia],
            now_b: &sb[ib],
        })
    }

    /// Every rule's vote on this test into a scene's tally `t`.
    fn vote(&self, rm: &RangeModel, geo: &GeometricParams, t: &mut [(f64, usize)]) {
        self.vote_descriptors(rm, t);
        let paper = self.paper_costs(geo);
        vote(&mut t[RULE_PAPER], paper.0, paper.1);
        let (straight, swapped) = self.paper_form_costs(rm, geo);
        vote(&mut t[RULE_PAPER_FORM], straight, swapped);
        let (straight, swapped) = self.kinematic_costs();
        vote(&mut t[RULE_KINEMATICS], straight, swapped);
        // Where kinematics errs, how often the geometry would have been right: what the
        // geometric score could add if it only spoke there.
        if straight >= swapped {
            vote(&mut t[RULE_PAPER_WHERE_KINEMATICS_ERRS], paper.0, paper.1);
        }
    }

    /// Each descriptor alone, raw and range-normalised: squared distance to the mean of each
    /// person's history.
    fn vote_descriptors(&self, rm: &RangeModel, t: &mut [(f64, usize)]) {
        for (norm_i, range_norm) in [false, true].into_iter().enumerate() {
            let v = |s: &Seen| {
                if range_norm {
                    rm.standardise(s.range_m, &s.d)
                } else {
                    s.d
                }
            };
            let mean = |h: &[Seen]| {
                let mut m = [0.0; NDESC];
                for s in h {
                    let x = v(s);
                    for k in 0..NDESC {
                        m[k] += x[k] / h.len() as f64;
                    }
                }
                m
            };
            let (ma, mb) = (mean(self.hist_a), mean(self.hist_b));
            let (oa, ob) = (v(self.now_a), v(self.now_b));
            for k in 0..NDESC {
                let straight = (oa[k] - ma[k]).powi(2) + (ob[k] - mb[k]).powi(2);
                let swapped = (oa[k] - mb[k]).powi(2) + (ob[k] - ma[k]).powi(2);
                vote(&mut t[norm_i * NDESC + k], straight, swapped);
            }
        }
    }

    /// The paper's score, with its own models of the two people: `(true, swapped)` costs.
    fn paper_costs(&self, geo: &GeometricParams) -> (f64, f64) {
        let model = |h: &[Seen]| {
            let mut m = GeometricModel::new(MODEL_WINDOW);
            for s in h {
                m.push(&s.obs);
            }
            m
        };
        let (ga, gb) = (model(self.hist_a), model(self.hist_b));
        let sc = |m: &GeometricModel, o: &Observation| m.score(o, geo).unwrap_or(1.0);
        let straight = sc(&ga, &self.now_a.obs) + sc(&gb, &self.now_b.obs);
        let swapped = sc(&ga, &self.now_b.obs) + sc(&gb, &self.now_a.obs);
        (straight, swapped)
    }

    /// The paper's form of score (diagonal, model spread shrunk towards the population's 1 and
    /// floored) over the eleven range-standardised descriptors: `(true, swapped)` costs.
    fn paper_form_costs(&self, rm: &RangeModel, geo: &GeometricParams) -> (f64, f64) {
        let z = |s: &Seen| rm.standardise(s.range_m, &s.d);
        let zscore = |h: &[Seen], o: &Seen| {
            let n = h.len() as f64;
            let zo = z(o);
            let mut sum = 0.0;
            for (k, zk) in zo.iter().enumerate() {
                let m = h.iter().map(|s| z(s)[k]).sum::<f64>() / n;
                let var = if h.len() > 1 {
                    h.iter().map(|s| (z(s)[k] - m).powi(2)).sum::<f64>() / (n - 1.0)
                } else {
                    0.0
                };
                let shrunk = ((n - 1.0) * var + 2.0) / (n + 1.0);
                sum += (zk - m).powi(2) / shrunk.max(geo.feature_floor.powi(2));
            }
            sum / NDESC as f64
        };
        let straight = zscore(self.hist_a, self.now_a) + zscore(self.hist_b, self.now_b);
        let swapped = zscore(self.hist_a, self.now_b) + zscore(self.hist_b, self.now_a);
        (straight, swapped)
    }

    /// Kinematics: each person's last two observations extrapolated to now; squared distances
    /// of the predictions to the observations, `(true, swapped)`.
    fn kinematic_costs(&self) -> (f64, f64) {
        // The history holds at least MIN_HISTORY ≥ 2 observations, the last two just before now.
        let predict = |hist: &[Seen], at_s: f64| {
            let (p, q) = (&hist[hist.len() - 2], &hist[hist.len() - 1]);
            let dt = (q.time_s - p.time_s).max(1e-6);
            let h = at_s - q.time_s;
            [
                q.world_m[0] + (q.world_m[0] - p.world_m[0]) / dt * h,
                q.world_m[1] + (q.world_m[1] - p.world_m[1]) / dt * h,
            ]
        };
        let (pa, pb) = (
            predict(self.hist_a, self.now_a.time_s),
            predict(self.hist_b, self.now_b.time_s),
        );
        let d2 =
            |p: [f64; 2], s: &Seen| (p[0] - s.world_m[0]).powi(2) + (p[1] - s.world_m[1]).powi(2);
        let straight = d2(pa, self.now_a) + d2(pb, self.now_b);
        let swapped = d2(pa, self.now_b) + d2(pb, self.now_a);
        (straight, swapped)
    }
}

/// A rule's row: its name, normalisation and ICC, and its accuracy per scene and pooled.
fn study_row(rule: usize, tally: &BTreeMap<&str, Vec<(f64, usize)>>, icc: &[f64]) -> StudyRow {
    let (name, normalisation, icc) = match rule {
        RULE_PAPER => (
            "paper score (8 features, LiDARNet η)".to_string(),
            "raw",
            f64::NAN,
        ),
        RULE_PAPER_FORM => (
            "paper-form score, all 11 descriptors".to_string(),
            "range",
            f64::NAN,
        ),
        RULE_KINEMATICS => (
            "kinematics: constant velocity, last 2".to_string(),
            "-",
            f64::NAN,
        ),
        RULE_PAPER_WHERE_KINEMATICS_ERRS => (
            "paper score where kinematics errs".to_string(),
            "raw",
            f64::NAN,
        ),
        _ => {
            let k = rule % NDESC;
            (
                DESCRIPTORS[k].to_string(),
                if rule < NDESC { "raw" } else { "range" },
                icc[k],
            )
        }
    };
    let mut per_scene = BTreeMap::new();
    let (mut right, mut tests) = (0.0, 0usize);
    for (scene, t) in tally {
        let (r, n) = t[rule];
        per_scene.insert(
            scene.to_string(),
            Accuracy {
                accuracy: if n > 0 { r / n as f64 } else { f64::NAN },
                tests: n,
            },
        );
        right += r;
        tests += n;
    }
    StudyRow {
        name,
        normalisation,
        per_scene,
        pooled: Accuracy {
            accuracy: if tests > 0 {
                right / tests as f64
            } else {
                f64::NAN
            },
            tests,
        },
        icc,
    }
}

/// Counts one pair test: right when the true assignment costs less, half on a tie.
fn vote(tally: &mut (f64, usize), straight: f64, swapped: f64) {
    tally.0 += if straight < swapped {
        1.0
    } else if straight == swapped {
        0.5
    } else {
        0.0
    };
    tally.1 += 1;
}

/// Intraclass correlation ICC(1): `(MSB − MSW) / (MSB + (k̄ − 1) MSW)` over groups (people)
/// with at least two values, `k̄` the mean group size.
fn icc_of(groups: &BTreeMap<(String, i64), Vec<f64>>) -> f64 {
    let groups: Vec<&Vec<f64>> = groups.values().filter(|g| g.len() >= 2).collect();
    let n: usize = groups.iter().map(|g| g.len()).sum();
    let a = groups.len();
    if a < 2 || n <= a {
        return f64::NAN;
    }
    let grand = groups.iter().flat_map(|g| g.iter()).sum::<f64>() / n as f64;
    let (mut ssb, mut ssw) = (0.0, 0.0);
    for g in &groups {
        let m = g.iter().sum::<f64>() / g.len() as f64;
        ssb += g.len() as f64 * (m - grand).powi(2);
        ssw += g.iter().map(|x| (x - m).powi(2)).sum::<f64>();
    }
    let msb = ssb / (a - 1) as f64;
    let msw = ssw / (n - a) as f64;
    let k = n as f64 / a as f64;
    (msb - msw) / (msb + (k - 1.0) * msw)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icc_by_hand() {
        // Two people, values {0, 2} and {10, 12}: MSB = 2·(5)²·2/1 = 100, MSW = (2+2)/2 = 2,
        // k = 2 → (100 − 2)/(100 + 2) = 0.9608.
        let mut g = BTreeMap::new();
        g.insert(("s".to_string(), 1), vec![0.0, 2.0]);
        g.insert(("s".to_string(), 2), vec![10.0, 12.0]);
        assert!((icc_of(&g) - 98.0 / 102.0).abs() < 1e-12);
    }
}
