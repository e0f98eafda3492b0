//! The terrain: a plane, optionally sloped, optionally with a sinusoidal heightfield on it.
//!
//! In: the `[ground]` section of a scenario ([`Ground`]). Out: the ground height at any `(x, y)`
//! (where the vehicle, people and objects stand) and the distance along a ray to the ground (the
//! simulator's ground returns). The parameters and the maths sit together because the ray
//! intersection depends on the exact form of the height function.

use serde::{Deserialize, Serialize};

/// Terrain height `z = z_m + slope_x·x + slope_y·y + amplitude_m·sin(2πx/λ)·sin(2πy/λ)`, world
/// frame, metres. Flat: all zero; sloped: slopes only; heightfield: an amplitude.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Ground {
    /// Height at the origin, metres.
    pub z_m: f64,
    /// Rise per metre along world x (unitless).
    pub slope_x: f64,
    /// Rise per metre along world y (unitless).
    pub slope_y: f64,
    /// Amplitude of the undulation, metres.
    pub amplitude_m: f64,
    /// Wavelength λ of the undulation, metres.
    pub wavelength_m: f64,
}

impl Default for Ground {
    fn default() -> Self {
        Self {
            z_m: 0.0,
            slope_x: 0.0,
            slope_y: 0.0,
            amplitude_m: 0.0,
            wavelength_m: 20.0,
        }
    }
}

impl Ground {
    /// Terrain height at world `(x, y)`, metres.
    #[inline]
    pub fn height(&self, x: f64, y: f64) -> f64 {
        let mut z = self.z_m + self.slope_x * x + self.slope_y * y;
        if self.amplitude_m != 0.0 {
            let k = std::f64::consts::TAU / self.wavelength_m;
            z += self.amplitude_m * (k * x).sin() * (k * y).sin();
        }
        z
    }

    /// Largest slope of the terrain in any direction (unitless), a bound used by ray marching.
    pub fn max_slope(&self) -> f64 {
        let k = std::f64::consts::TAU / self.wavelength_m;
        self.slope_x.hypot(self.slope_y) + self.amplitude_m.abs() * k * std::f64::consts::SQRT_2
    }

    /// Distance along a ray to the terrain, below `t_max`. Analytic for a plane. For an
    /// undulating terrain the ray is clipped to the slab `plane ± amplitude` that holds the
    /// surface, marched through it in steps of [`HEIGHTFIELD_STEP_M`] until it is below the
    /// terrain, and the crossing is refined by regula falsi. (A crest
    /// thinner than one step along a grazing ray can be missed.)
    #[inline]
    pub fn intersect(&self, o: [f64; 3], d: [f64; 3], t_max: f64) -> Option<f64> {
        let plane = self.z_m + self.slope_x * o[0] + self.slope_y * o[1];
        // Height of the ray above the mean plane: g0 + t·gd.
        let g0 = o[2] - plane;
        let gd = d[2] - self.slope_x * d[0] - self.slope_y * d[1];
        if self.amplitude_m == 0.0 {
            if gd >= -1e-12 {
                return None;
            }
            let t = -g0 / gd;
            return (t > 0.0 && t < t_max).then_some(t);
        }
        let a = self.amplitude_m.abs();
        if gd >= -1e-12 && g0 > a {
            return None;
        }
        let k = std::f64::consts::TAU / self.wavelength_m;
        let f = |t: f64| {
            let (x, y) = (o[0] + t * d[0], o[1] + t * d[1]);
            g0 + t * gd - self.amplitude_m * (k * x).sin() * (k * y).sin()
        };
        let t_enter = if g0 > a { (a - g0) / gd } else { 0.0 };
        let t_exit = if gd < -1e-12 {
            ((-a - g0) / gd).min(t_max)
        } else {
            t_max
        };
        if t_enter >= t_max || f(t_enter) <= 0.0 && t_enter == 0.0 {
            return None;
        }
        // March with the sines advanced by the angle-addition rule: no trigonometry per step.
        let step = HEIGHTFIELD_STEP_M;
        let (mut sx, mut cx) = (k * (o[0] + t_enter * d[0])).sin_cos();
        let (mut sy, mut cy) = (k * (o[1] + t_enter * d[1])).sin_cos();
        let (dsx, dcx) = (k * step * d[0]).sin_cos();
        let (dsy, dcy) = (k * step * d[1]).sin_cos();
        let (mut lo, mut f_lo) = (t_enter, g0 + t_enter * gd - self.amplitude_m * sx * sy);
        let (hi, f_hi) = loop {
            let t = lo + step;
            if t >= t_exit {
                let fe = f(t_exit);
                if fe > 0.0 {
                    return None;
                }
                break (t_exit, fe);
            }
            (sx, cx) = (sx * dcx + cx * dsx, cx * dcx - sx * dsx);
            (sy, cy) = (sy * dcy + cy * dsy, cy * dcy - sy * dsy);
            let ft = g0 + t * gd - self.amplitude_m * sx * sy;
            if ft <= 0.0 {
                break (t, ft);
            }
            (lo, f_lo) = (t, ft);
        };
        // Two regula-falsi steps: over one step the terrain is nearly straight (its curvature
        // is amplitude·k², under 0.01 /m for the built-ins), so this is sub-millimetre.
        let mut bracket = (lo, f_lo, hi, f_hi);
        let mut t = hi;
        for _ in 0..2 {
            let (l, fl, h, fh) = bracket;
            t = l + (h - l) * fl / (fl - fh);
            let ft = f(t);
            bracket = if ft > 0.0 {
                (t, ft, h, fh)
            } else {
                (l, fl, t, ft)
            };
        }
        (t > 0.0 && t < t_max).then_some(t)
    }
}

/// Step along the ray when marching through an undulating terrain, metres.
pub const HEIGHTFIELD_STEP_M: f64 = 0.25;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sloped_and_undulating_ground_hits_lie_on_terrain() {
        for g in [
            Ground {
                slope_x: 0.05,
                slope_y: -0.03,
                ..Ground::default()
            },
            Ground {
                amplitude_m: 0.3,
                wavelength_m: 15.0,
                slope_x: 0.02,
                ..Ground::default()
            },
        ] {
            let o = [1.0, 2.0, g.height(1.0, 2.0) + 1.8];
            let mut hits = 0;
            for i in 0..200 {
                let az = i as f64 * 0.0314;
                let el = -0.02 - (i % 23) as f64 * 0.023;
                let d = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
                if let Some(t) = g.intersect(o, d, 100.0) {
                    hits += 1;
                    let p = [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
                    assert!((p[2] - g.height(p[0], p[1])).abs() < 1e-3, "{g:?}");
                    // Nothing of the ray before the hit is under the terrain.
                    for k in 1..50 {
                        let s = t * k as f64 / 50.0;
                        let z = o[2] + s * d[2];
                        assert!(z > g.height(o[0] + s * d[0], o[1] + s * d[1]) - 1e-3);
                    }
                }
            }
            assert!(hits > 150, "{hits}");
        }
    }
}
