//! Statistics over windows: pooled metrics, their bootstrap intervals, and the paired difference
//! of two modes on the same windows.
//!
//! In: per window and per mode the counts a metric is made of ([`Counts`]). Out: pooled values
//! ([`Counts::pooled`]) and percentile intervals from a seeded bootstrap over windows
//! ([`bootstrap`], [`percentile`]).
//!
//! Pooling: MOTA `= 1 − Σ(FN + FP + IDSW) / Σ GT` and IDF1 `= 2 Σ IDTP / (Σ GT + Σ HYP)` over the
//! windows' counts, which is what one evaluation of all windows together would give (windows
//! share no identities); HOTA, which does not decompose into counts, is the mean of the windows'
//! HOTA weighted by their ground-truth rows; IDSW, Frag and the switches at ambiguous events are
//! totals.
//!
//! Bootstrap: the unit of resampling is the window (frames within a window are not independent,
//! windows nearly are), drawn with replacement within each stratum (scene), so a pooled interval
//! keeps each scene's share. Each resample is scored for both modes, so the paired difference
//! `enhanced − conventional` gets its own interval: it is tight when the modes move together
//! across windows even if each mode's own interval is wide. Percentile intervals, numpy's
//! default quantile rule (linear between order statistics).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use lidartrack::eval::Metrics;

/// What the pooled metrics are made of, for one mode in one window (or summed over windows).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Counts {
    /// Ground-truth rows.
    pub gt: f64,
    /// Hypothesis rows.
    pub hyp: f64,
    /// Misses.
    pub fn_: f64,
    /// False positives.
    pub fp: f64,
    /// Identity switches.
    pub idsw: f64,
    /// Fragmentations.
    pub frag: f64,
    /// Identity true positives.
    pub idtp: f64,
    /// HOTA × GT rows (for the GT-weighted mean).
    pub hota_gt: f64,
    /// Identity switches at ambiguous events.
    pub idsw_at_events: f64,
}

impl Counts {
    /// The counts of one evaluation, with `at_events` of its switches at ambiguous events.
    pub fn of(m: &Metrics, at_events: usize) -> Self {
        let gt = m.gt as f64;
        Self {
            gt,
            hyp: m.hyp as f64,
            fn_: m.fn_ as f64,
            fp: m.fp as f64,
            idsw: m.idsw as f64,
            frag: m.frag as f64,
            idtp: m.idtp as f64,
            hota_gt: if m.hota.is_finite() { m.hota * gt } else { 0.0 },
            idsw_at_events: at_events as f64,
        }
    }

    /// Adds another window's counts.
    pub fn add(&mut self, o: &Counts) {
        self.gt += o.gt;
        self.hyp += o.hyp;
        self.fn_ += o.fn_;
        self.fp += o.fp;
        self.idsw += o.idsw;
        self.frag += o.frag;
        self.idtp += o.idtp;
        self.hota_gt += o.hota_gt;
        self.idsw_at_events += o.idsw_at_events;
    }

    /// The pooled value of `metric` from summed counts.
    pub fn pooled(&self, metric: Metric) -> f64 {
        match metric {
            Metric::Mota => 1.0 - (self.fn_ + self.fp + self.idsw) / self.gt,
            Metric::Idf1 => 2.0 * self.idtp / (self.gt + self.hyp),
            Metric::Hota => self.hota_gt / self.gt,
            Metric::Idsw => self.idsw,
            Metric::Frag => self.frag,
            Metric::IdswAtEvents => self.idsw_at_events,
        }
    }
}

/// A reported metric.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// MOTA (fraction).
    Mota,
    /// IDF1 (fraction).
    Idf1,
    /// HOTA (fraction, GT-weighted mean over windows).
    Hota,
    /// Identity switches (total).
    Idsw,
    /// Fragmentations (total).
    Frag,
    /// Identity switches at ambiguous events (total).
    IdswAtEvents,
}

impl Metric {
    /// Every reported metric, in table order.
    pub const ALL: [Metric; 6] = [
        Metric::Mota,
        Metric::Idf1,
        Metric::Hota,
        Metric::Idsw,
        Metric::Frag,
        Metric::IdswAtEvents,
    ];

    /// Column name.
    pub fn as_str(self) -> &'static str {
        match self {
            Metric::Mota => "MOTA",
            Metric::Idf1 => "IDF1",
            Metric::Hota => "HOTA",
            Metric::Idsw => "IDSW",
            Metric::Frag => "Frag",
            Metric::IdswAtEvents => "IDSW@ev",
        }
    }

    /// Whether the metric is a fraction (printed in percent).
    pub fn is_ratio(self) -> bool {
        matches!(self, Metric::Mota | Metric::Idf1 | Metric::Hota)
    }
}

/// A value with its percentile interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// The value on the windows as they are.
    pub value: f64,
    /// Lower end of the interval.
    pub lo: f64,
    /// Upper end of the interval.
    pub hi: f64,
}

impl Interval {
    /// Whether the interval lies entirely on one side of zero.
    pub fn excludes_zero(&self) -> bool {
        self.lo > 0.0 || self.hi < 0.0
    }
}

/// The `q`-quantile (`0 ≤ q ≤ 1`) of `sorted` (ascending), linear between order statistics
/// (numpy's default): position `q·(n − 1)`. NaN for an empty slice.
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    let f = pos - lo as f64;
    sorted[lo] + f * (sorted[hi] - sorted[lo])
}

/// One bootstrap resample: for each stratum (a list of unit indices), as many draws with
/// replacement as the stratum has units. Returns the drawn unit indices.
pub fn resample(strata: &[Vec<usize>], rng: &mut impl Rng, out: &mut Vec<usize>) {
    out.clear();
    for s in strata {
        for _ in 0..s.len() {
            out.push(s[rng.gen_range(0..s.len())]);
        }
    }
}

/// The statistic `stat(units)` on the original units and on `resamples` bootstrap resamples
/// (seeded), with the central `level` percentile interval (e.g. 0.95). Resamples on which the
/// statistic is not finite (a resample with no ground truth) are left out of the interval.
pub fn bootstrap(
    strata: &[Vec<usize>],
    resamples: usize,
    seed: u64,
    level: f64,
    mut stat: impl FnMut(&[usize]) -> f64,
) -> Interval {
    let all: Vec<usize> = strata.iter().flatten().copied().collect();
    let value = stat(&all);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut draw = Vec::with_capacity(all.len());
    let mut values = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        resample(strata, &mut rng, &mut draw);
        let v = stat(&draw);
        if v.is_finite() {
            values.push(v);
        }
    }
    values.sort_by(f64::total_cmp);
    let tail = (1.0 - level) / 2.0;
    Interval {
        value,
        lo: percentile(&values, tail),
        hi: percentile(&values, 1.0 - tail),
    }
}

/// Sums the counts of the given units.
pub fn sum_counts(units: &[usize], counts: &[Counts]) -> Counts {
    let mut c = Counts::default();
    for &u in units {
        c.add(&counts[u]);
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_is_numpy_linear() {
        let v = [1.0, 2.0, 4.0, 8.0];
        // numpy.percentile([1, 2, 4, 8], [0, 25, 50, 97.5]) = [1, 1.75, 3, 7.7]
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert!((percentile(&v, 0.25) - 1.75).abs() < 1e-12);
        assert!((percentile(&v, 0.5) - 3.0).abs() < 1e-12);
        assert!((percentile(&v, 0.975) - 7.7).abs() < 1e-12);
        assert!(percentile(&[], 0.5).is_nan());
    }

    #[test]
    fn pooled_mota_is_one_evaluation_of_all_windows() {
        let a = Counts {
            gt: 100.0,
            fn_: 10.0,
            fp: 5.0,
            idsw: 1.0,
            ..Counts::default()
        };
        let b = Counts {
            gt: 50.0,
            fn_: 20.0,
            fp: 0.0,
            idsw: 4.0,
            ..Counts::default()
        };
        let s = sum_counts(&[0, 1], &[a, b]);
        assert!((s.pooled(Metric::Mota) - (1.0 - 40.0 / 150.0)).abs() < 1e-12);
        assert_eq!(s.pooled(Metric::Idsw), 5.0);
    }
}
