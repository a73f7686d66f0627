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

    fn v(x: &[f64]) -> DVector<f64> {
        DVector::from_row_slice(x)
    }

    /// First update from `B0 = (y^T y / s^T y) I` (s and y within 84 degrees): s = (1, 0),
    /// y = (2, 0.5) give gamma = 4.25 / 2, theta = 1 (s^T y = 2 >= 0.2 gamma), and
    /// `B+ = gamma I - diag(gamma, 0) + y y^T / 2 = [[2, 0.5], [0.5, gamma + 0.125]]`.
    #[test]
    fn first_update_scales_by_y_y_over_s_y() {
        let mut bfgs = DampedBfgs::default();
        assert!(bfgs.matrix().is_none());
        bfgs.update(&v(&[1.0, 0.0]), &v(&[2.0, 0.5]));
        let b = bfgs.matrix().unwrap();
        let gamma = 4.25 / 2.0;
        let want = [2.0, 0.5, 0.5, gamma + 0.125];
        for (k, w) in want.iter().enumerate() {
            assert!((b[(k / 2, k % 2)] - w).abs() < 1e-14, "{b}");
        }
    }

    /// s and y nearly orthogonal (s^T y = 0.05 < 0.1 |s| |y|): `B0 = (|y| / |s|) I`, and the
    /// damping `theta = 0.8 gamma / (gamma - 0.05)` gives `r = (0.2 gamma, theta)`, so
    /// `B+ = gamma I - diag(gamma, 0) + r r^T / r_1 = [[0.2 gamma, theta], [theta, gamma +
    /// theta^2 / (0.2 gamma)]]`.
    #[test]
    fn nearly_orthogonal_first_pair_is_damped_from_the_norm_ratio() {
        let mut bfgs = DampedBfgs::default();
        bfgs.update(&v(&[1.0, 0.0]), &v(&[0.05, 1.0]));
        let b = bfgs.matrix().unwrap();
        let gamma = 1.0025_f64.sqrt();
        let theta = 0.8 * gamma / (gamma - 0.05);
        let want = [
            0.2 * gamma,
            theta,
            theta,
            gamma + theta * theta / (0.2 * gamma),
        ];
        for (k, w) in want.iter().enumerate() {
            assert!((b[(k / 2, k % 2)] - w).abs() < 1e-13, "{b} vs {want:?}");
        }
    }

    /// Nothing to learn: a zero step, a non-finite or (relatively) zero gradient change.
    #[test]
    fn uninformative_pairs_leave_b_unchanged() {
        let mut bfgs = DampedBfgs::default();
        bfgs.update(&v(&[0.0, 0.0]), &v(&[1.0, 1.0]));
        assert!(bfgs.matrix().is_none(), "zero step");
        bfgs.update(&v(&[1.0, 0.0]), &v(&[0.0, 0.0]));
        assert!(bfgs.matrix().is_none(), "linear functions");
        bfgs.update(&v(&[1.0, 0.0]), &v(&[1e-13, 0.0]));
        assert!(bfgs.matrix().is_none(), "gamma below 1e-12");
        bfgs.update(&v(&[1.0, 0.0]), &v(&[f64::NAN, 0.0]));
        assert!(bfgs.matrix().is_none(), "non-finite");
        bfgs.update(&v(&[1.0, 0.0]), &v(&[1e-11, 0.0]));
        let b = bfgs.matrix().unwrap();
        assert!((b[(0, 0)] - 1e-11).abs() < 1e-24 && (b[(1, 1)] - 1e-11).abs() < 1e-24);
        // With a matrix: the same pairs change nothing.
        let mut bfgs = DampedBfgs::default();
        bfgs.update(&v(&[1.0, 0.0]), &v(&[2.0, 0.0]));
        let before = bfgs.matrix().unwrap().clone();
        bfgs.update(&v(&[0.0, 0.0]), &v(&[1.0, 1.0]));
        bfgs.update(&v(&[1.0, 0.0]), &v(&[f64::INFINITY, 0.0]));
        assert_eq!(bfgs.matrix().unwrap(), &before);
        // Overflowing entries are not kept.
        bfgs.update(&v(&[1e-300, 0.0]), &v(&[1e300, 1e300]));
        assert_eq!(bfgs.matrix().unwrap(), &before);
    }

    /// `S (grad f + H^T z_e + G^T z_i)` against the hand-computed sum.
    #[test]
    fn lagrangian_gradient_in_scaled_variables() {
        let lin = Linearization {
            value: crate::scp::Evaluation {
                objective: 0.0,
                equalities: vec![0.0],
                inequalities: vec![0.0, 0.0],
            },
            grad_objective: vec![1.0, 2.0],
            jac_equalities: DMatrix::from_row_slice(1, 2, &[3.0, 4.0]),
            jac_inequalities: DMatrix::from_row_slice(2, 2, &[5.0, 6.0, 7.0, 8.0]),
            n_evaluations: 0,
            cones: Vec::new(),
        };
        let g = lagrangian_gradient_scaled(&lin, &[0.5], &[2.0, -0.5], &[2.0, 3.0]);
        // (1 + 1.5 + 10 - 3.5) 2 and (2 + 2 + 12 - 4) 3.
        assert_eq!(g.as_slice(), [18.0, 36.0]);
    }

    /// The documented update for a step along e1 (`s = (a, 0)`), written out in scalars:
    /// `B+ = gamma I - diag(gamma, 0) + r r^T / (a r_1)` from `B0 = gamma I`.
    fn first_update_along_e1(a: f64, y: [f64; 2], gamma: f64) -> [f64; 4] {
        let (sy, sbs) = (a * y[0], gamma * a * a);
        let theta = if sy >= 0.2 * sbs {
            1.0
        } else {
            0.8 * sbs / (sbs - sy)
        };
        let r = [theta * y[0] + (1.0 - theta) * gamma * a, theta * y[1]];
        let sr = a * r[0];
        [
            r[0] * r[0] / sr,
            r[0] * r[1] / sr,
            r[0] * r[1] / sr,
            gamma + r[1] * r[1] / sr,
        ]
    }

    /// The choice of B0 at the 84-degree boundary `s^T y = 0.1 |s| |y|`, with |s| = 2 and
    /// |y| = 3 (boundary s^T y = 0.6): just inside (0.62) gamma = y^T y / s^T y, just
    /// outside (0.58) gamma = |y| / |s|.
    #[test]
    fn initial_scaling_either_side_of_84_degrees() {
        for (y0, gamma) in [(0.31_f64, 9.0 / 0.62), (0.29, 1.5)] {
            let y = [y0, (9.0 - y0 * y0).sqrt()];
            let mut bfgs = DampedBfgs::default();
            bfgs.update(&v(&[2.0, 0.0]), &v(&y));
            let b = bfgs.matrix().unwrap();
            let want = first_update_along_e1(2.0, y, gamma);
            for (k, w) in want.iter().enumerate() {
                assert!(
                    (b[(k / 2, k % 2)] - w).abs() < 1e-12 * w.abs().max(1.0),
                    "y0 {y0}: {b} vs {want:?}"
                );
            }
        }
    }

    /// BFGS is invariant under a common scaling of s and y: the pair (1, 0), (0.4, 0.2)
    /// (gamma = 0.5, undamped: B+ = [[0.4, 0.2], [0.2, 0.6]]) gives the same B scaled by
    /// 1e-7, where s^T B s = 5e-15 is far above the guard 1e-12 s^T s.
    #[test]
    fn update_is_invariant_to_the_step_length() {
        for k in [1.0, 1e-7] {
            let mut bfgs = DampedBfgs::default();
            bfgs.update(&v(&[k, 0.0]), &v(&[0.4 * k, 0.2 * k]));
            let b = bfgs.matrix().unwrap();
            let want = [0.4, 0.2, 0.2, 0.6];
            for (i, w) in want.iter().enumerate() {
                assert!((b[(i / 2, i % 2)] - w).abs() < 1e-12, "k {k}: {b}");
            }
        }
    }

    /// An update whose result overflows is not kept: no non-finite B is ever handed to
    /// the subproblem (the model then restarts from B0 at the next informative pair).
    #[test]
    fn overflowing_update_is_dropped() {
        let mut bfgs = DampedBfgs::default();
        bfgs.update(&v(&[1.0, 0.0]), &v(&[2.0, 0.0]));
        assert!(bfgs.matrix().is_some());
        // r r^T / s^T r = 1e400 / 1e200: infinite entries.
        bfgs.update(&v(&[1.0, 0.0]), &v(&[1e200, 1e200]));
        assert!(bfgs.matrix().is_none(), "{:?}", bfgs.matrix());
    }

    /// A step along a direction where B is (numerically) singular, `s^T B s <= 1e-12 s^T
    /// s`, carries no curvature information for the update: B is kept as it is.
    #[test]
    fn step_along_a_singular_direction_keeps_b() {
        let mut bfgs = DampedBfgs::default();
        // Nearly orthogonal pair: B0 = |y| / |s| I = 1e-11 I, damped (r_1 = 0.2 gamma) to
        // `[[r_1, r_2], [r_2, gamma + r_2^2 / r_1]]`, whose smallest eigenvalue is about
        // 0.05 gamma = 5e-13.
        bfgs.update(&v(&[1.0, 0.0]), &v(&[1e-16, 1e-11]));
        let before = bfgs.matrix().unwrap().clone();
        let eig = before.clone().symmetric_eigen();
        let k = eig.eigenvalues.imin();
        assert!(eig.eigenvalues[k] < 1e-12, "{}", eig.eigenvalues);
        let s = eig.eigenvectors.column(k).into_owned();
        bfgs.update(&s, &s.clone());
        assert_eq!(bfgs.matrix().unwrap(), &before);
    }

    /// Exactly on the boundary (`s^T y = 0.1 |s| |y|` in floating point: s = (1, 0), y =
    /// (0.10050378152592121, 1), a fixed point of `y0 = 0.1 sqrt(y0^2 + 1)`) the rule is
    /// strict: gamma = |y| / |s|.
    #[test]
    fn initial_scaling_exactly_at_84_degrees() {
        let y = [0.100_503_781_525_921_21_f64, 1.0];
        let y_norm = (y[0] * y[0] + y[1] * y[1]).sqrt();
        assert_eq!(y[0], 0.1 * 1.0 * y_norm, "on the boundary");
        let mut bfgs = DampedBfgs::default();
        bfgs.update(&v(&[1.0, 0.0]), &v(&y));
        let b = bfgs.matrix().unwrap();
        let want = first_update_along_e1(1.0, y, y_norm);
        for (k, w) in want.iter().enumerate() {
            assert!((b[(k / 2, k % 2)] - w).abs() < 1e-12, "{b} vs {want:?}");
        }
    }
}
