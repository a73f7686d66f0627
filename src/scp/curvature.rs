//! Second-order term of the convex model: `1/2 x^T B x` with `B` positive semidefinite.
//!
//! With a linear model (`B = 0`, the plain SCvx of Mao et al. 2018) every step ends on the
//! trust-region boundary and, where the optimum is not a vertex (a curved equality, a
//! concave fuel law), the iterates approach it only linearly while the radius shrinks. A
//! model of the curvature of the Lagrangian `l(p) = f + z_e^T h + z_i^T g` turns the
//! subproblem into Fletcher's Sl1QP step (Fletcher 1985; Nocedal & Wright 2006, §18.5),
//! which converges superlinearly, while the merit function, the ratio `rho` and the trust
//! region stay exactly those of SCvx.
//!
//! `B` is the damped BFGS approximation (Powell 1978; Nocedal & Wright Procedure 18.2) in
//! scaled variables: with the accepted step `s` and `y = grad l(p+) - grad l(p)` (both
//! gradients with the multipliers `z` of the subproblem that produced the step),
//!
//! ```text
//! theta = 1                                       if s^T y >= 0.2 s^T B s
//!       = 0.8 s^T B s / (s^T B s - s^T y)         otherwise
//! r = theta y + (1 - theta) B s
//! B+ = B - (B s)(B s)^T / (s^T B s) + r r^T / (s^T r)
//! ```
//!
//! which keeps `B` positive definite although the Lagrangian Hessian may be indefinite. The
//! first update starts from `B0 = (y^T y / s^T y) I` (Nocedal & Wright eq. 6.20), or
//! `(|y| / |s|) I` when `s` and `y` are nearly orthogonal.

use super::Linearization;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Which curvature the subproblem's quadratic term carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Curvature {
    /// No quadratic term besides the proximal one: plain SCvx.
    Linear,
    /// The problem's [`super::ScpProblem::objective_hessian`] (constraint curvature ignored).
    ObjectiveHessian,
    /// Damped BFGS approximation of the Lagrangian Hessian (module documentation).
    DampedBfgs,
}

/// Relative size below which a curvature pair carries no information.
const TINY: f64 = 1e-12;

/// The damped BFGS matrix, absent until the first informative step.
#[derive(Debug, Clone, Default)]
pub struct DampedBfgs {
    b: Option<DMatrix<f64>>,
}

impl DampedBfgs {
    /// Current `B` (scaled variables), if any.
    pub fn matrix(&self) -> Option<&DMatrix<f64>> {
        self.b.as_ref()
    }

    /// Updates with the scaled step `s` and gradient change `y` of the Lagrangian.
    pub fn update(&mut self, s: &DVector<f64>, y: &DVector<f64>) {
        let ss = s.norm_squared();
        if ss == 0.0 || !y.iter().all(|v| v.is_finite()) {
            return;
        }
        let sy = s.dot(y);
        let b = match self.b.take() {
            Some(b) => b,
            None => {
                let (s_norm, y_norm) = (ss.sqrt(), y.norm());
                // y^T y / s^T y exceeds |y| / |s| by 1 / cos(s, y): use it only while s and y
                // are within 84 degrees, so that B0 is at most 10 |y| / |s|; otherwise (a step
                // nearly orthogonal to its gradient change, or negative curvature) take the
                // magnitude |y| / |s|.
                let gamma = if sy > 0.1 * s_norm * y_norm {
                    y_norm * y_norm / sy
                } else {
                    y_norm / s_norm
                };
                if gamma.is_nan() || gamma <= TINY {
                    // The functions are linear along s: nothing to learn yet.
                    return;
                }
                DMatrix::identity(s.len(), s.len()) * gamma
            }
        };
        let bs = &b * s;
        let sbs = s.dot(&bs);
        if sbs.is_nan() || sbs <= TINY * ss {
            self.b = Some(b);
            return;
        }
        let theta = if sy >= 0.2 * sbs {
            1.0
        } else {
            0.8 * sbs / (sbs - sy)
        };
        let r = y * theta + &bs * (1.0 - theta);
        // s^T r >= 0.2 s^T B s > 0 by construction of theta.
        let sr = s.dot(&r);
        let mut next = b - (&bs * bs.transpose()) / sbs + (&r * r.transpose()) / sr;
        // Keep it exactly symmetric against rounding.
        next = (&next + next.transpose()) * 0.5;
        if next.iter().all(|v| v.is_finite()) {
            self.b = Some(next);
        }
    }
}

/// Gradient of the Lagrangian `f + z_e^T h + z_i^T g` in scaled variables, `S (grad f +
/// H^T z_e + G^T z_i)`.
pub fn lagrangian_gradient_scaled(
    lin: &Linearization,
    z_equalities: &[f64],
    z_inequalities: &[f64],
    scales: &[f64],
) -> DVector<f64> {
    let n = scales.len();
    DVector::from_fn(n, |j, _| {
        let mut g = lin.grad_objective[j];
        for (r, z) in z_equalities.iter().enumerate() {
            g += lin.jac_equalities[(r, j)] * z;
        }
        for (r, z) in z_inequalities.iter().enumerate() {
            g += lin.jac_inequalities[(r, j)] * z;
        }
        g * scales[j]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a quadratic `1/2 x^T Q x` (y = Q s exactly), BFGS with n linearly independent
    /// steps satisfies the secant equation on the last step and stays symmetric positive
    /// definite; with the conjugate directions of Q it recovers Q exactly (Nocedal & Wright
    /// Theorem 6.4 for exact line searches). Here: secant equation and positivity.
    #[test]
    fn secant_equation_and_positive_definiteness() {
        let q = DMatrix::from_row_slice(2, 2, &[3.0, 1.0, 1.0, 2.0]);
        let mut bfgs = DampedBfgs::default();
        for s in [[1.0, 0.0], [0.3, -0.7], [-0.2, 0.5]] {
            let s = DVector::from_row_slice(&s);
            let y = &q * &s;
            bfgs.update(&s, &y);
            let b = bfgs.matrix().unwrap();
            // Rounding only: entries O(1), a few operations.
            assert!((b * &s - &y).norm() < 1e-12, "secant equation");
            assert!(b.clone().symmetric_eigenvalues().min() > 0.0);
        }
    }

    /// Negative curvature (an indefinite Lagrangian) is damped, not copied.
    #[test]
    fn negative_curvature_is_damped() {
        let mut bfgs = DampedBfgs::default();
        let s = DVector::from_row_slice(&[1.0, 0.0]);
        bfgs.update(&s, &DVector::from_row_slice(&[2.0, 0.0]));
        bfgs.update(&s, &DVector::from_row_slice(&[-5.0, 0.0]));
        let b = bfgs.matrix().unwrap();
        assert!(b.clone().symmetric_eigenvalues().min() > 0.0);
        // theta gives s^T r = 0.2 s^T B s: the new curvature along s is 0.2 of the old (2).
        assert!((b[(0, 0)] - 0.4).abs() < 1e-12, "{b}");
    }
}
