//! Motion model: a constant-velocity Kalman filter on `x = [x, y, ẋ, ẏ]ᵀ` (world frame, metres
//! and m/s) with position-only measurements (docs/method.md §7.1–7.2).
//!
//! In: state and covariance, the time step `Δt` (seconds, from timestamps), the white-acceleration
//! spectral density `q` (m²/s³) and the measurement variance `r` (m²). Out: the predicted or
//! updated state and covariance, and the innovation statistics used for gating.
//!
//! Process noise (continuous white acceleration, discretised exactly; Bar-Shalom, Li &
//! Kirubarajan 2001, §6.2.2), per axis on `[position, velocity]`:
//!
//! ```text
//! Q_axis = q · [[Δt³/3, Δt²/2],
//!               [Δt²/2, Δt   ]]
//! ```
//!
//! The update uses the Joseph form `P = (I − KH) P⁻ (I − KH)ᵀ + K R Kᵀ`, which stays symmetric
//! positive definite under rounding where the short form `(I − KH) P⁻` does not; the result is
//! also explicitly symmetrised.

use nalgebra::{Matrix2, Matrix2x4, Matrix4, Matrix4x2, Vector2, Vector4};

/// State `[x, y, ẋ, ẏ]`, world frame, m and m/s.
pub type State = Vector4<f64>;
/// State covariance.
pub type Covariance = Matrix4<f64>;

/// The measurement matrix `H`: position only.
fn measurement_matrix() -> Matrix2x4<f64> {
    Matrix2x4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0)
}

/// The transition matrix `A` for a step of `dt_s` seconds.
fn transition(dt_s: f64) -> Matrix4<f64> {
    let mut a = Matrix4::identity();
    a[(0, 2)] = dt_s;
    a[(1, 3)] = dt_s;
    a
}

/// The white-acceleration process noise `Q` for a step of `dt_s` seconds and spectral density
/// `q` (m²/s³), same on both axes and uncorrelated between them.
fn process_noise(dt_s: f64, q: f64) -> Matrix4<f64> {
    let dt2 = dt_s * dt_s;
    let pp = q * dt2 * dt_s / 3.0;
    let pv = q * dt2 / 2.0;
    let vv = q * dt_s;
    let mut m = Matrix4::zeros();
    m[(0, 0)] = pp;
    m[(1, 1)] = pp;
    m[(0, 2)] = pv;
    m[(2, 0)] = pv;
    m[(1, 3)] = pv;
    m[(3, 1)] = pv;
    m[(2, 2)] = vv;
    m[(3, 3)] = vv;
    m
}

/// Time update: `x⁻ = A x`, `P⁻ = A P Aᵀ + Q`.
pub fn predict(x: &mut State, p: &mut Covariance, dt_s: f64, q: f64) {
    let a = transition(dt_s);
    *x = a * *x;
    let pp = a * *p * a.transpose() + process_noise(dt_s, q);
    *p = (pp + pp.transpose()) * 0.5;
}

/// Innovation statistics of a predicted track: `S = H P⁻ Hᵀ + R`, its inverse and `ln det S`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Innovation {
    /// Predicted measurement `H x⁻`, world m.
    pub predicted_m: Vector2<f64>,
    /// `S`, m².
    pub s: Matrix2<f64>,
    /// `S⁻¹`.
    pub s_inv: Matrix2<f64>,
    /// `ln det S` (for the normalised distance `d² + ln det S`).
    pub ln_det_s: f64,
}

impl Innovation {
    /// The innovation of a predicted state with measurement variance `r` (m² per axis). `None`
    /// when `S` is not positive definite (cannot happen with `r > 0` and a PSD `P`).
    pub fn new(x: &State, p: &Covariance, r: f64) -> Option<Self> {
        let s = p.fixed_view::<2, 2>(0, 0).into_owned() + Matrix2::identity() * r;
        let det = s.determinant();
        if !(det > 0.0 && det.is_finite()) {
            return None;
        }
        let s_inv = s.try_inverse()?;
        Some(Self {
            predicted_m: Vector2::new(x[0], x[1]),
            s,
            s_inv,
            ln_det_s: det.ln(),
        })
    }

    /// Squared Mahalanobis distance `L^m = (z − Hx⁻)ᵀ S⁻¹ (z − Hx⁻)` of a world-frame position.
    pub fn mahalanobis2(&self, z: [f64; 2]) -> f64 {
        let d = Vector2::new(z[0], z[1]) - self.predicted_m;
        (d.transpose() * self.s_inv * d)[(0, 0)]
    }

    /// Half widths (x, y) of the axis-aligned box around the gate ellipse `d² ≤ gate`, metres.
    pub fn gate_half_widths_m(&self, gate: f64) -> [f64; 2] {
        [
            (gate * self.s[(0, 0)]).sqrt(),
            (gate * self.s[(1, 1)]).sqrt(),
        ]
    }
}

/// Measurement update with a world-frame position `z` and variance `r` (m² per axis), Joseph
/// form. Returns `false` (state untouched) when `S` is singular.
pub fn update(x: &mut State, p: &mut Covariance, z: [f64; 2], r: f64) -> bool {
    let h = measurement_matrix();
    let rm = Matrix2::identity() * r;
    let s = h * *p * h.transpose() + rm;
    let Some(s_inv) = s.try_inverse() else {
        return false;
    };
    let k: Matrix4x2<f64> = *p * h.transpose() * s_inv;
    let innovation = Vector2::new(z[0], z[1]) - h * *x;
    *x += k * innovation;
    let ikh = Matrix4::identity() - k * h;
    let joseph = ikh * *p * ikh.transpose() + k * rm * k.transpose();
    *p = (joseph + joseph.transpose()) * 0.5;
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    /// One predict and one update worked by hand in fractions:
    /// x = [0,0,1,0], P = I, Δt = 0.5 s, q = 1, z = (1, 0), r = 0.5.
    #[test]
    fn predict_update_match_hand_computation() {
        let mut x = State::new(0.0, 0.0, 1.0, 0.0);
        let mut p = Covariance::identity();
        predict(&mut x, &mut p, 0.5, 1.0);
        // A P Aᵀ per axis = [[1 + Δt², Δt], [Δt, 1]] = [[5/4, 1/2], [1/2, 1]];
        // Q per axis = [[1/24, 1/8], [1/8, 1/2]]; sum = [[31/24, 5/8], [5/8, 3/2]].
        assert!(close(x[0], 0.5) && close(x[2], 1.0));
        assert!(close(p[(0, 0)], 31.0 / 24.0));
        assert!(close(p[(0, 2)], 5.0 / 8.0));
        assert!(close(p[(2, 2)], 1.5));
        assert!(close(p[(1, 1)], 31.0 / 24.0));
        assert!(close(p[(0, 1)], 0.0));

        let inn = Innovation::new(&x, &p, 0.5).unwrap();
        // S_xx = 31/24 + 1/2 = 43/24; d² = 0.5² / (43/24) = 6/43.
        assert!(close(inn.mahalanobis2([1.0, 0.0]), 6.0 / 43.0));
        assert!(close(inn.ln_det_s, (43.0f64 / 24.0).powi(2).ln()));

        assert!(update(&mut x, &mut p, [1.0, 0.0], 0.5));
        // K = [31/43, 15/43] on the x axis; innovation 0.5.
        assert!(close(x[0], 0.5 + 0.5 * 31.0 / 43.0));
        assert!(close(x[2], 1.0 + 0.5 * 15.0 / 43.0));
        assert!(close(x[1], 0.0) && close(x[3], 0.0));
        assert!(close(p[(0, 0)], 372.0 / 1032.0));
        assert!(close(p[(0, 2)], 60.0 / 344.0));
        assert!(close(p[(2, 2)], 1.5 - 75.0 / 344.0));
        assert!(close(p[(1, 1)], 372.0 / 1032.0));
    }

    /// Many tiny-noise updates: P stays symmetric with positive eigenvalues.
    #[test]
    fn joseph_form_keeps_covariance_positive_definite() {
        let mut x = State::new(0.0, 0.0, 0.0, 0.0);
        let mut p = Covariance::identity() * 1e6;
        for k in 0..2000 {
            predict(&mut x, &mut p, 0.1, 1e-6);
            assert!(update(&mut x, &mut p, [k as f64 * 0.1, 0.0], 1e-8));
        }
        assert_eq!(p, p.transpose());
        let eig = p.symmetric_eigenvalues();
        assert!(eig.iter().all(|&e| e > 0.0), "{eig}");
    }

    #[test]
    fn process_noise_scales_with_dt() {
        let q1 = process_noise(0.1, 2.0);
        assert!(close(q1[(0, 0)], 2.0 * 0.001 / 3.0));
        assert!(close(q1[(0, 2)], 2.0 * 0.01 / 2.0));
        assert!(close(q1[(3, 3)], 0.2));
        assert_eq!(q1, q1.transpose());
    }
}
