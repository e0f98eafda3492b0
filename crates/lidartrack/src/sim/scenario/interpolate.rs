//! A recorded walk between its samples: where a person is at any instant, given positions at a
//! few instants (2.5 Hz in the ETH/UCY recordings).
//!
//! In: one person's samples (simulation time, seconds; world frame, metres), in increasing time.
//! Out: a [`RecordedPath`] that answers [`RecordedPath::at`] with position, heading and distance
//! walked (the leg swing follows it), and [`RecordedPath::present`]: a person exists only from
//! their first to their last sample.
//!
//! How, in order:
//!
//! 1. **Stops.** A run of samples lasting at least [`STOP_MIN_S`] that all lie within
//!    [`STOP_RADIUS_M`] of the run's first sample is a stop: every sample of the run is moved to
//!    the run's per-axis median, and the interpolant's velocity is zero at each of them. Hand
//!    annotations of a standing person jitter by a few centimetres from frame to frame (HOTEL's
//!    tram stop); without this rule the person would shuffle, swing their legs and turn on the
//!    spot. With it, a person whose samples do not move stands still, exactly.
//! 2. **Redundant samples.** A sample within [`LINEAR_TOLERANCE_M`] of the straight,
//!    constant-speed line between its two neighbours carries nothing the neighbours do not, and
//!    is dropped as a knot (not a stop sample, never the first or last). The UCY (ZARA) rows are
//!    linear interpolation between hand-placed control points about 1.3 s apart; keeping those
//!    rows as knots would put a velocity kink at every control point, while dropping them lets
//!    the curve bend smoothly through the control points.
//! 3. **Monotone cubic per axis** (Fritsch & Carlson 1980, with the end-slope rule of scipy's
//!    `PchipInterpolator`): a cubic Hermite curve per interval whose slopes are chosen so that on
//!    each axis the curve never leaves the range of its two end samples. It therefore never
//!    overshoots a sample, holds still between two equal samples, and is continuously
//!    differentiable, so speed changes smoothly between samples (people do not have corners in
//!    time).
//!
//! The heading is the direction of motion while the speed is at least [`TURN_MIN_SPEED_MPS`],
//! otherwise the heading the person last walked in (a standing person keeps facing the way they
//! came). The distance walked is the integral of the speed (Simpson's rule), so the legs swing at
//! the real pace and stop when the person stops.

use super::PathState;
use crate::error::{Error, Result};

/// A stop lasts at least this long, seconds (three samples at 2.5 Hz).
pub const STOP_MIN_S: f64 = 0.8;
/// All samples of a stop lie within this distance of its first one, metres.
pub const STOP_RADIUS_M: f64 = 0.10;
/// A sample this close to the constant-speed line between its neighbours is redundant, metres.
pub const LINEAR_TOLERANCE_M: f64 = 0.01;
/// Below this speed the heading is held, metres per second.
pub(super) const TURN_MIN_SPEED_MPS: f64 = 0.2;

/// A person's recorded walk, ready to evaluate at any instant.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedPath {
    /// Knot times, seconds, strictly increasing.
    t: Vec<f64>,
    /// Knot positions, world frame, metres.
    p: Vec<[f64; 2]>,
    /// Slope of each axis at each knot, metres per second.
    m: Vec<[f64; 2]>,
    /// Heading at each knot (held while slow), radians.
    yaw: Vec<f64>,
    /// Distance walked when reaching each knot, metres.
    walked: Vec<f64>,
    /// First and last instant the person exists, seconds.
    exists: (f64, f64),
}

/// Slope at an interior knot: zero at a local extremum or flat secant, else the weighted
/// harmonic mean of the two secants (Fritsch–Butland, as scipy).
fn interior_slope(h0: f64, h1: f64, d0: f64, d1: f64) -> f64 {
    if d0 == 0.0 || d1 == 0.0 || (d0 > 0.0) != (d1 > 0.0) {
        return 0.0;
    }
    let w1 = 2.0 * h1 + h0;
    let w2 = h1 + 2.0 * h0;
    (w1 + w2) / (w1 / d0 + w2 / d1)
}

/// Slope at an end knot: the one-sided three-point estimate, kept from pointing against the
/// first secant or exceeding three times it when the secants change sign (scipy's rule).
fn end_slope(h0: f64, h1: f64, d0: f64, d1: f64) -> f64 {
    let m = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
    if m == 0.0 || d0 == 0.0 || (m > 0.0) != (d0 > 0.0) {
        0.0
    } else if (d0 > 0.0) != (d1 > 0.0) && m.abs() > 3.0 * d0.abs() {
        3.0 * d0
    } else {
        m
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Refuses what cannot be a walk: no samples, a sample that is not finite, times that do not
/// increase.
fn check_samples(samples: &[(f64, f64, f64)], what: &str) -> Result<()> {
    if samples.is_empty() {
        return Err(Error::invalid(
            what,
            "a recorded walk needs at least one sample",
        ));
    }
    if samples
        .iter()
        .any(|s| !(s.0.is_finite() && s.1.is_finite() && s.2.is_finite()))
    {
        return Err(Error::invalid(what, "a sample is not finite"));
    }
    if let Some(w) = samples.windows(2).find(|w| w[1].0 <= w[0].0) {
        return Err(Error::invalid(
            what,
            format!("sample times must increase: {} s then {} s", w[0].0, w[1].0),
        ));
    }
    Ok(())
}

/// Step 1, stops: moves every sample of a stop to the stop's per-axis median; true for the
/// samples of a stop.
fn hold_stops(t: &[f64], p: &mut [[f64; 2]]) -> Vec<bool> {
    let n = t.len();
    let mut stopped = vec![false; n];
    let mut i = 0;
    while i < n {
        let mut j = i;
        while j + 1 < n {
            let q = p[j + 1];
            if (q[0] - p[i][0]).hypot(q[1] - p[i][1]) > STOP_RADIUS_M {
                break;
            }
            j += 1;
        }
        if j > i && t[j] - t[i] >= STOP_MIN_S - 1e-9 {
            let mut xs: Vec<f64> = p[i..=j].iter().map(|q| q[0]).collect();
            let mut ys: Vec<f64> = p[i..=j].iter().map(|q| q[1]).collect();
            let at = [median(&mut xs), median(&mut ys)];
            for k in i..=j {
                p[k] = at;
                stopped[k] = true;
            }
            i = j + 1;
        } else {
            i += 1;
        }
    }
    stopped
}

/// Step 2, redundant samples: false for a sample the straight line between its neighbours
/// already gives. Judged against the original neighbours, so the rule does not depend on the
/// order in which samples are dropped.
fn knots_to_keep(t: &[f64], p: &[[f64; 2]], stopped: &[bool]) -> Vec<bool> {
    let n = t.len();
    let mut keep = vec![true; n];
    for k in 1..n.saturating_sub(1) {
        if stopped[k] || stopped[k - 1] || stopped[k + 1] {
            continue;
        }
        let f = (t[k] - t[k - 1]) / (t[k + 1] - t[k - 1]);
        let lin = [
            p[k - 1][0] + f * (p[k + 1][0] - p[k - 1][0]),
            p[k - 1][1] + f * (p[k + 1][1] - p[k - 1][1]),
        ];
        if (p[k][0] - lin[0]).hypot(p[k][1] - lin[1]) <= LINEAR_TOLERANCE_M {
            keep[k] = false;
        }
    }
    keep
}

/// Keeps the elements of `v` whose `keep` is true.
fn retain_kept<T>(v: &mut Vec<T>, keep: &[bool]) {
    let mut k = 0;
    v.retain(|_| {
        k += 1;
        keep[k - 1]
    });
}

/// Step 3, the slope of each axis at each knot: monotone cubic (module docs), zero at a stop.
fn slopes(t: &[f64], p: &[[f64; 2]], stopped: &[bool]) -> Vec<[f64; 2]> {
    let n = t.len();
    let mut m = vec![[0.0; 2]; n];
    if n == 2 {
        let h = t[1] - t[0];
        for a in 0..2 {
            let d = (p[1][a] - p[0][a]) / h;
            m[0][a] = d;
            m[1][a] = d;
        }
    } else if n > 2 {
        for a in 0..2 {
            let h = |k: usize| t[k + 1] - t[k];
            let d = |k: usize| (p[k + 1][a] - p[k][a]) / h(k);
            m[0][a] = end_slope(h(0), h(1), d(0), d(1));
            m[n - 1][a] = end_slope(h(n - 2), h(n - 3), d(n - 2), d(n - 3));
            for (k, mk) in m.iter_mut().enumerate().take(n - 1).skip(1) {
                mk[a] = interior_slope(h(k - 1), h(k), d(k - 1), d(k));
            }
        }
    }
    for (k, s) in stopped.iter().enumerate() {
        if *s {
            m[k] = [0.0; 2];
        }
    }
    m
}

impl RecordedPath {
    /// Prepares a walk from `(t, x, y)` samples (seconds, metres) in strictly increasing time;
    /// `what` names the person in errors. The person exists from the first sample to the last.
    pub fn new(samples: &[(f64, f64, f64)], what: &str) -> Result<Self> {
        check_samples(samples, what)?;
        let n = samples.len();
        let mut t: Vec<f64> = samples.iter().map(|s| s.0).collect();
        let mut p: Vec<[f64; 2]> = samples.iter().map(|s| [s.1, s.2]).collect();

        let stopped = hold_stops(&t, &mut p);
        let keep = knots_to_keep(&t, &p, &stopped);
        let stopped: Vec<bool> = (0..n).filter(|&k| keep[k]).map(|k| stopped[k]).collect();
        retain_kept(&mut t, &keep);
        retain_kept(&mut p, &keep);
        let m = slopes(&t, &p, &stopped);

        let n = t.len();
        let exists = (t[0], t[n - 1]);
        let mut path = Self {
            t,
            p,
            m,
            yaw: vec![0.0; n],
            walked: vec![0.0; n],
            exists,
        };
        path.fill_walked();
        path.fill_headings();
        Ok(path)
    }

    /// The distance walked when reaching each knot.
    fn fill_walked(&mut self) {
        for k in 1..self.t.len() {
            self.walked[k] = self.walked[k - 1] + self.arc(k - 1, self.t[k]);
        }
    }

    /// The heading at each knot: of the motion while fast enough, else held (module docs).
    fn fill_headings(&mut self) {
        let n = self.t.len();
        let mut held: Option<f64> = None;
        for k in 0..n {
            let v = self.m[k];
            let chord = (k + 1 < n).then(|| {
                [
                    self.p[k + 1][0] - self.p[k][0],
                    self.p[k + 1][1] - self.p[k][1],
                ]
            });
            let heading = if v[0].hypot(v[1]) >= TURN_MIN_SPEED_MPS {
                Some(v[1].atan2(v[0]))
            } else {
                match chord {
                    // Slow here and no heading yet: face where the next interval goes.
                    Some(c) if held.is_none() && c[0].hypot(c[1]) > 1e-6 => Some(c[1].atan2(c[0])),
                    _ => None,
                }
            };
            if let Some(h) = heading {
                held = Some(h);
            }
            self.yaw[k] = held.unwrap_or(f64::NAN);
        }
        // Before the first heading is known, face the first one found (or +x if never moving).
        let first = self
            .yaw
            .iter()
            .copied()
            .find(|y| y.is_finite())
            .unwrap_or(0.0);
        for y in self.yaw.iter_mut() {
            if !y.is_finite() {
                *y = first;
            } else {
                break;
            }
        }
    }

    /// The knot interval holding `t` (clamped to the first and last), and `t` clamped.
    fn interval(&self, t: f64) -> (usize, f64) {
        let n = self.t.len();
        if n == 1 || t <= self.t[0] {
            return (0, self.t[0]);
        }
        if t >= self.t[n - 1] {
            return (n - 2, self.t[n - 1]);
        }
        // The last knot at or before t.
        let k = self.t.partition_point(|&tk| tk <= t) - 1;
        (k.min(n - 2), t)
    }

    /// Position and velocity at `t` inside interval `k` (Hermite basis and its derivative).
    fn eval(&self, k: usize, t: f64) -> ([f64; 2], [f64; 2]) {
        if self.t.len() == 1 {
            return (self.p[0], [0.0; 2]);
        }
        let h = self.t[k + 1] - self.t[k];
        let s = (t - self.t[k]) / h;
        let (s2, s3) = (s * s, s * s * s);
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = s3 - 2.0 * s2 + s;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = s3 - s2;
        let d00 = (6.0 * s2 - 6.0 * s) / h;
        let d10 = 3.0 * s2 - 4.0 * s + 1.0;
        let d01 = -d00;
        let d11 = 3.0 * s2 - 2.0 * s;
        let (a, b) = (self.p[k], self.p[k + 1]);
        let (ma, mb) = (self.m[k], self.m[k + 1]);
        if a == b && ma == [0.0; 2] && mb == [0.0; 2] {
            // Standing: exactly the sample, not the sample times a basis sum that rounds.
            return (a, [0.0; 2]);
        }
        let mut pos = [0.0; 2];
        let mut vel = [0.0; 2];
        for i in 0..2 {
            pos[i] = h00 * a[i] + h10 * h * ma[i] + h01 * b[i] + h11 * h * mb[i];
            vel[i] = d00 * a[i] + d10 * ma[i] + d01 * b[i] + d11 * mb[i];
        }
        (pos, vel)
    }

    /// Distance walked from knot `k` to time `t` (inside interval `k`): Simpson's rule on the
    /// speed with four panels (the speed of a cubic segment is smooth, so this is within
    /// millimetres over a 0.4 s interval).
    fn arc(&self, k: usize, t: f64) -> f64 {
        let t0 = self.t[k];
        if t <= t0 || self.t.len() == 1 {
            return 0.0;
        }
        let speed = |u: f64| {
            let v = self.eval(k, u).1;
            v[0].hypot(v[1])
        };
        let step = (t - t0) / 4.0;
        let w = [1.0, 4.0, 2.0, 4.0, 1.0];
        let sum: f64 = (0..5).map(|j| w[j] * speed(t0 + j as f64 * step)).sum();
        sum * step / 3.0
    }

    /// Whether the person exists at time `t` (from the first sample to the last, inclusive).
    pub fn present(&self, t: f64) -> bool {
        t >= self.exists.0 && t <= self.exists.1
    }

    /// First and last instant of the walk, seconds.
    pub fn span_s(&self) -> (f64, f64) {
        self.exists
    }

    /// Where the person is at `t`, seconds (held at the first or last sample outside the walk).
    pub fn at(&self, t: f64) -> PathState {
        let (k, t) = self.interval(t);
        let (pos, vel) = self.eval(k, t);
        let yaw = if vel[0].hypot(vel[1]) >= TURN_MIN_SPEED_MPS {
            vel[1].atan2(vel[0])
        } else {
            self.yaw[k]
        };
        PathState {
            x_m: pos[0],
            y_m: pos[1],
            yaw_rad: yaw,
            travelled_m: self.walked[k] + self.arc(k, t),
        }
    }

    /// Speed at `t`, metres per second (0 outside the walk).
    pub fn speed_mps(&self, t: f64) -> f64 {
        if !self.present(t) {
            return 0.0;
        }
        let (k, t) = self.interval(t);
        let v = self.eval(k, t).1;
        v[0].hypot(v[1])
    }

    /// Number of knots left after dropping redundant samples.
    pub fn num_knots(&self) -> usize {
        self.t.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pchip_slopes_match_scipy() {
        // scipy.interpolate.PchipInterpolator([0, 1, 2, 3], [0, 1, 3, 3]).derivative()(x):
        // [0.5, 1.33333333, 0, 0] ... computed by hand with the rules above:
        // d = [1, 2, 0]; interior k=1: h equal, w1 = w2 = 3 → 6 / (3/1 + 3/2) = 4/3;
        // k=2: d1 = 2, d2 = 0 → 0; end 0: ((2+1)·1 − 1·2)/2 = 0.5; end 3: secants 0, 2 → 0.
        let s = [
            (0.0, 0.0, 0.0),
            (1.0, 1.0, 0.0),
            (2.0, 3.0, 0.0),
            (3.0, 3.0, 0.0),
        ];
        let p = RecordedPath::new(&s, "t").unwrap();
        let slopes: Vec<f64> = p.m.iter().map(|m| m[0]).collect();
        let want = [0.5, 4.0 / 3.0, 0.0, 0.0];
        for (a, b) in slopes.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{slopes:?}");
        }
    }
}
