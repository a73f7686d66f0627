//! A fixed-step Störmer-Cowell / Adams predictor-corrector for the coasts of an orbit,
//! `r'' = a(t, r, v)`.
//!
//! With step `h` and the backward differences `∇^j a_n` of the past accelerations:
//!
//! ```text
//! Störmer  (predictor)  r[n+1] - 2 r[n] + r[n-1] = h² Σ_{j=0..k}   σ_j  ∇^j a[n]
//! Cowell   (corrector)  r[n+1] - 2 r[n] + r[n-1] = h² Σ_{j=0..k+1} σ*_j ∇^j a[n+1]
//! Adams-Bashforth       v[n+1] - v[n]            = h  Σ_{j=0..k}   γ_j  ∇^j a[n]
//! Adams-Moulton         v[n+1] - v[n]            = h  Σ_{j=0..k+1} γ*_j ∇^j a[n+1]
//! ```
//!
//! with the generating functions (Hairer, Nørsett and Wanner, *Solving Ordinary
//! Differential Equations I*, 2nd ed., 1993, eqs. III.1.5, III.1.8 and III.10.4-10.5)
//!
//! ```text
//! Σ γ*_j t^j = -t / ln(1-t)        Σ γ_j t^j = Σ γ*_j t^j / (1-t)
//! Σ σ*_j t^j = t² / ln²(1-t)       Σ σ_j t^j = Σ σ*_j t^j / (1-t)
//! ```
//!
//! The method is the ordinate form of the Gauss-Jackson / Störmer-Cowell family used
//! for orbit propagation (M. M. Berry, L. M. Healy, *Implementation of Gauss-Jackson
//! Integration for Orbit Propagation*, J. Astronaut. Sci. 52(3), 2004). One step costs
//! one force evaluation at the predicted state and, in PECE mode, one more at the
//! corrected state, against twelve for a DOP853 step. The price is a fixed step: the
//! orbit must be smooth over the `k + 2` points of the history, so the propagator uses it
//! only on coasts and starts it with DOP853 at a tight tolerance.
//!
//! Rounding: the position is carried as `r[n]` plus the first difference
//! `d[n] = r[n] - r[n-1]`, and `r` is summed with Kahan compensation, so the second
//! difference of the Störmer form never subtracts two positions of 7,000 km.

use nalgebra::Vector3;

/// Ordinate weights of the four formulas for `k` backward differences in the predictors.
#[derive(Debug, Clone, PartialEq)]
pub struct StormerWeights {
    /// Störmer: weights on `a[n], a[n-1], .., a[n-k]`.
    pub predictor_position: Vec<f64>,
    /// Cowell: weights on `a[n+1], a[n], .., a[n-k]`.
    pub corrector_position: Vec<f64>,
    /// Adams-Bashforth: weights on `a[n], .., a[n-k]`.
    pub predictor_velocity: Vec<f64>,
    /// Adams-Moulton: weights on `a[n+1], a[n], .., a[n-k]`.
    pub corrector_velocity: Vec<f64>,
}

/// The first `len` coefficients of `1 / s(t)` for a power series `s` with `s[0] != 0`.
fn series_reciprocal(s: &[f64], len: usize) -> Vec<f64> {
    let mut out = vec![0.0; len];
    out[0] = 1.0 / s[0];
    for n in 1..len {
        let acc: f64 = (1..=n.min(s.len() - 1)).map(|i| s[i] * out[n - i]).sum();
        out[n] = -acc / s[0];
    }
    out
}

fn series_product(a: &[f64], b: &[f64], len: usize) -> Vec<f64> {
    (0..len)
        .map(|n| (0..=n).map(|i| a[i] * b[n - i]).sum())
        .collect()
}

/// Division by `1 - t`: running sums.
fn series_cumulative(a: &[f64]) -> Vec<f64> {
    a.iter()
        .scan(0.0, |acc, x| {
            *acc += x;
            Some(*acc)
        })
        .collect()
}

/// Backward-difference coefficients to ordinate weights:
/// `Σ_j c_j ∇^j f = Σ_i w_i f[-i]` with `w_i = (-1)^i Σ_{j>=i} c_j C(j, i)`.
fn to_ordinates(c: &[f64]) -> Vec<f64> {
    let n = c.len();
    let mut binom = vec![vec![0.0f64; n]; n];
    for j in 0..n {
        binom[j][0] = 1.0;
        for i in 1..=j {
            binom[j][i] = binom[j - 1][i - 1] + if i < j { binom[j - 1][i] } else { 0.0 };
        }
    }
    (0..n)
        .map(|i| {
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            sign * (i..n).map(|j| c[j] * binom[j][i]).sum::<f64>()
        })
        .collect()
}

impl StormerWeights {
    /// Weights for `k` backward differences in the predictors (`k + 1` in the correctors).
    pub fn new(k: usize) -> Self {
        let len = k + 2;
        // -ln(1-t)/t = Σ t^j / (j+1).
        let log_series: Vec<f64> = (0..len).map(|j| 1.0 / (j as f64 + 1.0)).collect();
        let gamma_star = series_reciprocal(&log_series, len);
        let gamma = series_cumulative(&gamma_star);
        let sigma_star = series_product(&gamma_star, &gamma_star, len);
        let sigma = series_cumulative(&sigma_star);
        Self {
            predictor_position: to_ordinates(&sigma[..=k]),
            corrector_position: to_ordinates(&sigma_star[..=k + 1]),
            predictor_velocity: to_ordinates(&gamma[..=k]),
            corrector_velocity: to_ordinates(&gamma_star[..=k + 1]),
        }
    }
}

/// One grid point of the fixed-step solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridPoint {
    /// Time, s.
    pub t_s: f64,
    /// Position.
    pub r: Vector3<f64>,
    /// Velocity.
    pub v: Vector3<f64>,
    /// Acceleration at `(t, r, v)`.
    pub a: Vector3<f64>,
}

/// The quintic Hermite interpolant between two grid points, from position, velocity and
/// acceleration at both ends (error `O(h^6)`: 0.2 µm at 30 s steps in LEO).
pub fn hermite(p0: &GridPoint, p1: &GridPoint, t_s: f64) -> (Vector3<f64>, Vector3<f64>) {
    let h = p1.t_s - p0.t_s;
    let s = (t_s - p0.t_s) / h;
    let (s2, s3) = (s * s, s * s * s);
    let (s4, s5) = (s3 * s, s3 * s2);
    let h00 = 1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5;
    let h10 = s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5;
    let h20 = 0.5 * (s2 - 3.0 * s3 + 3.0 * s4 - s5);
    let h01 = 10.0 * s3 - 15.0 * s4 + 6.0 * s5;
    let h11 = -4.0 * s3 + 7.0 * s4 - 3.0 * s5;
    let h21 = 0.5 * (s3 - 2.0 * s4 + s5);
    let r = p0.r * h00
        + p0.v * (h * h10)
        + p0.a * (h * h * h20)
        + p1.r * h01
        + p1.v * (h * h11)
        + p1.a * (h * h * h21);
    // Derivatives of the basis with respect to s, divided by h.
    let d00 = -30.0 * s2 + 60.0 * s3 - 30.0 * s4;
    let d10 = 1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4;
    let d20 = 0.5 * (2.0 * s - 9.0 * s2 + 12.0 * s3 - 5.0 * s4);
    let d01 = -d00;
    let d11 = -12.0 * s2 + 28.0 * s3 - 15.0 * s4;
    let d21 = 0.5 * (3.0 * s2 - 8.0 * s3 + 5.0 * s4);
    let v = (p0.r * d00 + p1.r * d01) / h + p0.v * d10 + p1.v * d11 + (p0.a * d20 + p1.a * d21) * h;
    (r, v)
}

/// What a step of the force model's inputs inside the grid changes in the next steps.
///
/// The inputs step at `t*`, a time `tau` after the grid point `t[n]`, and the acceleration
/// with them, by `Δa` (taken as constant over two steps). The history is replaced by
/// the accelerations of the past points under the new inputs, so the differences stay
/// smooth; the formulas then integrate the new acceleration over `[t[n-1], t*]` too, where
/// the old one acted. The exact difference of the two, under the kernels of the two steps
/// that reach back before `t*` (the second difference weighs `h - |t - t_centre|`, the
/// velocity increment 1), is
///
/// ```text
/// step n -> n+1:    d += -Δa (h²/2 + h tau - tau²/2)     v += -Δa tau
/// step n+1 -> n+2:  d += -Δa tau²/2
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepCorrection {
    /// Added to the increment of the first difference `r[n+1] - r[n]`.
    pub d_km: Vector3<f64>,
    /// Added to the velocity increment.
    pub v_kms: Vector3<f64>,
}

/// The corrections of the two steps after a jump `delta_a` at `tau_s` past a grid point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JumpCorrection {
    /// For the step that contains the jump.
    pub first: StepCorrection,
    /// For the step after it.
    pub second: StepCorrection,
}

impl JumpCorrection {
    /// The two corrections for a jump `delta_a` at `tau_s` in `(0, h_s]` after the grid
    /// point that starts its step.
    pub fn new(delta_a: Vector3<f64>, tau_s: f64, h_s: f64) -> Self {
        let (h, t) = (h_s, tau_s);
        Self {
            first: StepCorrection {
                d_km: -delta_a * (0.5 * h * h + h * t - 0.5 * t * t),
                v_kms: -delta_a * t,
            },
            second: StepCorrection {
                d_km: -delta_a * (0.5 * t * t),
                v_kms: Vector3::zeros(),
            },
        }
    }
}

/// The fixed-step integrator, started from `k + 1` grid points.
#[derive(Debug, Clone)]
pub struct StormerCowell {
    weights: StormerWeights,
    h_s: f64,
    /// Accelerations, newest first: `a[n], a[n-1], .., a[n-k]`.
    history: Vec<Vector3<f64>>,
    t_s: f64,
    r: Vector3<f64>,
    r_carry: Vector3<f64>,
    d: Vector3<f64>,
    v: Vector3<f64>,
    v_carry: Vector3<f64>,
    /// Second force evaluation at the corrected state.
    pece: bool,
    evaluations: u64,
}

/// Kahan-compensated `sum += x`.
fn kahan(sum: &mut Vector3<f64>, carry: &mut Vector3<f64>, x: Vector3<f64>) {
    let y = x - *carry;
    let t = *sum + y;
    *carry = (t - *sum) - y;
    *sum = t;
}

impl StormerCowell {
    /// Start from `start`, `k + 1` grid points `h_s` apart in time order (the last is the
    /// current point). `pece` adds the force evaluation at the corrected state.
    pub fn new(weights: StormerWeights, h_s: f64, start: &[GridPoint], pece: bool) -> Self {
        let k = weights.predictor_position.len() - 1;
        assert_eq!(start.len(), k + 1, "the start needs k + 1 grid points");
        let last = start[k];
        let prev = start[k - 1];
        Self {
            weights,
            h_s,
            history: start.iter().rev().map(|p| p.a).collect(),
            t_s: last.t_s,
            r: last.r,
            r_carry: Vector3::zeros(),
            d: last.r - prev.r,
            v: last.v,
            v_carry: Vector3::zeros(),
            pece,
            evaluations: 0,
        }
    }

    /// Force evaluations made by [`Self::step`] so far.
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// The current grid point.
    pub fn point(&self) -> GridPoint {
        GridPoint {
            t_s: self.t_s,
            r: self.r,
            v: self.v,
            a: self.history[0],
        }
    }

    /// Replace the acceleration history (newest first, `k + 1` values): after a step of
    /// the force model's inputs, the accelerations the past grid points have under the new
    /// inputs (see [`JumpCorrection`]).
    pub fn replace_history(&mut self, newest_first: &[Vector3<f64>]) {
        assert_eq!(newest_first.len(), self.history.len());
        self.history.copy_from_slice(newest_first);
    }

    /// One step to `t_next_s` (which must be `h_s` ahead of the current time to within
    /// rounding; the caller passes the exact grid time to avoid accumulating it).
    pub fn step<F, E>(&mut self, accel: &mut F, t_next_s: f64) -> Result<GridPoint, E>
    where
        F: FnMut(f64, &Vector3<f64>, &Vector3<f64>) -> Result<Vector3<f64>, E>,
    {
        self.step_corrected(accel, t_next_s, &StepCorrection::default())
    }

    /// [`Self::step`] with `correction` added to the increments of the position's first
    /// difference and of the velocity (predictor and corrector alike).
    pub fn step_corrected<F, E>(
        &mut self,
        accel: &mut F,
        t_next_s: f64,
        correction: &StepCorrection,
    ) -> Result<GridPoint, E>
    where
        F: FnMut(f64, &Vector3<f64>, &Vector3<f64>) -> Result<Vector3<f64>, E>,
    {
        let h = self.h_s;
        let h2 = h * h;
        let w = &self.weights;
        let dot = |weights: &[f64], first: Option<&Vector3<f64>>, hist: &[Vector3<f64>]| {
            let mut acc = Vector3::zeros();
            let mut iw = weights.iter();
            if let Some(f) = first {
                acc += f * *iw.next().expect("weights");
            }
            for (wi, a) in iw.zip(hist) {
                acc += a * *wi;
            }
            acc
        };
        // Predict.
        let dd = dot(&w.predictor_position, None, &self.history) * h2 + correction.d_km;
        let d_p = self.d + dd;
        let r_p = self.r + d_p;
        let v_p = self.v + dot(&w.predictor_velocity, None, &self.history) * h + correction.v_kms;
        let a_p = accel(t_next_s, &r_p, &v_p)?;
        self.evaluations += 1;
        // Correct.
        let d_c =
            self.d + dot(&w.corrector_position, Some(&a_p), &self.history) * h2 + correction.d_km;
        let dv_c = dot(&w.corrector_velocity, Some(&a_p), &self.history) * h + correction.v_kms;
        kahan(&mut self.r, &mut self.r_carry, d_c);
        kahan(&mut self.v, &mut self.v_carry, dv_c);
        self.d = d_c;
        self.t_s = t_next_s;
        let a_c = if self.pece {
            self.evaluations += 1;
            accel(t_next_s, &self.r, &self.v)?
        } else {
            a_p
        };
        self.history.rotate_right(1);
        self.history[0] = a_c;
        Ok(self.point())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The textbook coefficients (Hairer-Nørsett-Wanner I, Tables III.1.1, III.1.2 and
    /// III.10.1).
    #[test]
    fn generating_functions_give_the_tabulated_coefficients() {
        let len = 6;
        let log_series: Vec<f64> = (0..len).map(|j| 1.0 / (j as f64 + 1.0)).collect();
        let gs = series_reciprocal(&log_series, len);
        let g = series_cumulative(&gs);
        let ss = series_product(&gs, &gs, len);
        let s = series_cumulative(&ss);
        let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-15);
        assert!(close(
            &g,
            &[1.0, 0.5, 5.0 / 12.0, 3.0 / 8.0, 251.0 / 720.0, 95.0 / 288.0]
        ));
        assert!(close(
            &gs,
            &[
                1.0,
                -0.5,
                -1.0 / 12.0,
                -1.0 / 24.0,
                -19.0 / 720.0,
                -3.0 / 160.0
            ]
        ));
        assert!(close(
            &s,
            &[1.0, 0.0, 1.0 / 12.0, 1.0 / 12.0, 19.0 / 240.0, 3.0 / 40.0]
        ));
        assert!(close(
            &ss,
            &[1.0, -1.0, 1.0 / 12.0, 0.0, -1.0 / 240.0, -1.0 / 240.0]
        ));
    }

    /// Every formula is exact for a quadratic acceleration, so the weights sum to the
    /// right moments: Σ w = 1 for the second difference and for the velocity.
    #[test]
    fn weights_integrate_constants_exactly() {
        for k in [4, 8, 12] {
            let w = StormerWeights::new(k);
            for v in [
                &w.predictor_position,
                &w.corrector_position,
                &w.predictor_velocity,
                &w.corrector_velocity,
            ] {
                let sum: f64 = v.iter().sum();
                assert!((sum - 1.0).abs() < 1e-12, "k {k}: sum {sum}");
            }
        }
    }

    /// A constant acceleration that switches on between two grid points: the corrected
    /// steps give the closed form `r = (t - t*)²/2`, `v = t - t*` after it, exactly (the
    /// formulas are exact for polynomials, so only the jump could spoil them).
    #[test]
    fn a_jump_between_grid_points_is_integrated_exactly() {
        let k = 8;
        let h = 10.0;
        let t_jump = 93.7; // between grid points 9 and 10
        let exact = |t: f64| {
            let s = (t - t_jump).max(0.0);
            (0.5 * s * s, s, if t > t_jump { 1.0 } else { 0.0 })
        };
        let point = |t: f64, a: f64| {
            let (r, v, _) = exact(t);
            GridPoint {
                t_s: t,
                r: Vector3::new(r, 0.0, 0.0),
                v: Vector3::new(v, 0.0, 0.0),
                a: Vector3::new(a, 0.0, 0.0),
            }
        };
        let start: Vec<GridPoint> = (0..=k).map(|i| point(i as f64 * h, 0.0)).collect();
        let mut sc = StormerCowell::new(StormerWeights::new(k), h, &start, true);
        let mut accel = |t: f64, _r: &Vector3<f64>, _v: &Vector3<f64>| {
            Ok::<_, ()>(Vector3::new(if t > t_jump { 1.0 } else { 0.0 }, 0.0, 0.0))
        };
        // Step 8 -> 9 is before the jump.
        sc.step(&mut accel, 9.0 * h).unwrap();
        // The jump lies in step 9 -> 10: the history under the new input is all ones.
        sc.replace_history(&[Vector3::new(1.0, 0.0, 0.0); 9]);
        let jc = JumpCorrection::new(Vector3::new(1.0, 0.0, 0.0), t_jump - 9.0 * h, h);
        sc.step_corrected(&mut accel, 10.0 * h, &jc.first).unwrap();
        sc.step_corrected(&mut accel, 11.0 * h, &jc.second).unwrap();
        for i in 12..40 {
            sc.step(&mut accel, i as f64 * h).unwrap();
        }
        let p = sc.point();
        let (r, v, _) = exact(39.0 * h);
        assert!((p.r.x - r).abs() < 1e-9 * r, "r {} against {r}", p.r.x);
        assert!((p.v.x - v).abs() < 1e-12 * v, "v {} against {v}", p.v.x);
    }

    /// A harmonic oscillator `r'' = -r` over 100 periods at 100 steps a period, against
    /// the closed form.
    #[test]
    fn harmonic_oscillator_against_the_closed_form() {
        let k = 10;
        let h = 2.0 * std::f64::consts::PI / 100.0;
        let exact = |t: f64| GridPoint {
            t_s: t,
            r: Vector3::new(t.cos(), t.sin(), 0.0),
            v: Vector3::new(-t.sin(), t.cos(), 0.0),
            a: Vector3::new(-t.cos(), -t.sin(), 0.0),
        };
        let start: Vec<GridPoint> = (0..=k).map(|i| exact(i as f64 * h)).collect();
        let mut sc = StormerCowell::new(StormerWeights::new(k), h, &start, true);
        let n = 100 * 100;
        let mut accel = |_t: f64, r: &Vector3<f64>, _v: &Vector3<f64>| Ok::<_, ()>(-r);
        for i in (k + 1)..=n {
            sc.step(&mut accel, i as f64 * h).unwrap();
        }
        let p = sc.point();
        let e = exact(n as f64 * h);
        assert!(
            (p.r - e.r).norm() < 1e-10,
            "position error {}",
            (p.r - e.r).norm()
        );
        assert!(
            (p.v - e.v).norm() < 1e-10,
            "velocity error {}",
            (p.v - e.v).norm()
        );
        // The interpolant between two grid points, against the remainder of quintic
        // Hermite interpolation, |f^(6)| s³(1-s)³ h^6 / 6! (|f^(6)| <= 1 here), and its
        // derivative, 3 s²(1-s)²|1-2s| h^5 / 6!.
        let (p0, p1) = (exact(0.3), exact(0.3 + h));
        let s = 0.37;
        let (r, v) = hermite(&p0, &p1, 0.3 + s * h);
        let m = exact(0.3 + s * h);
        let r_bound = (s * (1.0 - s)).powi(3) * h.powi(6) / 720.0;
        let v_bound = 3.0 * (s * (1.0 - s)).powi(2) * (1.0 - 2.0 * s).abs() * h.powi(5) / 720.0;
        assert!(
            (r - m.r).norm() <= r_bound,
            "{} > {r_bound}",
            (r - m.r).norm()
        );
        assert!(
            (v - m.v).norm() <= v_bound,
            "{} > {v_bound}",
            (v - m.v).norm()
        );
    }
}
