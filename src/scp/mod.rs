//! Sequential convex programming in parameter space (SCvx).
//!
//! The campaign optimizer chooses a handful of parameters `p` (burn epochs and durations) to
//!
//! ```text
//! minimise    f(p)
//! subject to  h(p)  = 0                 (nonlinear equalities, e.g. the terminal mean orbit)
//!             g(p) <= 0                 (nonlinear inequalities, e.g. altitude band, fuel reserve)
//!             lb <= p <= ub             (exact box bounds, e.g. duration limits)
//!             a_l^T p <= b_l            (exact linear constraints, e.g. burn spacing)
//! ```
//!
//! where each evaluation of `f, h, g` is an expensive high-fidelity propagation. This module
//! is independent of the physics: anything that implements [`ScpProblem`] can be solved.
//!
//! ## Algorithm (Mao, Szmuk & Acikmese 2018, arXiv 1804.06539, Algorithm 1)
//! At the current iterate `p_k` the functions are linearised (central finite differences of
//! [`ScpProblem::evaluate`], run in parallel, or a Jacobian the problem supplies; with
//! [`ScpSettings::jacobian_updates`] > 0, up to that many consecutive accepted iterates take
//! a secant update of the last one instead, [`linearize::secant_update`], and a model that
//! is stationary on an updated Jacobian is re-linearised before convergence is declared,
//! so the stopping rule is always met on a computed one). In the
//! scaled step `x = S^-1 dp` (`S = diag(scales)`), the convex subproblem
//!
//! ```text
//! minimise    grad_f^T S x + 1/2 x^T P x + lambda (sum(nu+ + nu-) + sum(t))
//! subject to  h + H S x = nu+ - nu-,        nu+, nu- >= 0   (virtual control)
//!             g + G S x <= t,               t >= 0          (virtual buffer)
//!             lb <= p + S x <= ub,  a_l^T (p + S x) <= b_l   (exact)
//!             ||x||_inf <= r                                 (trust region)
//! ```
//!
//! is solved with Clarabel ([`subproblem`]). `P` is a damped BFGS model of the Lagrangian's
//! curvature (the engine's default, [`ScpSettings::curvature`]; [`curvature`]; Fletcher's
//! Sl1QP step), the problem's objective Hessian, or zero (the plain linear SCvx subproblem,
//! which the campaign optimizer ships: `schema::optimizer::default_scp_settings` says why). The slacks make it feasible whenever `p_k`
//! satisfies the exact constraints, so an infeasible subproblem is a modelling error.
//! The step is judged on the exact penalty (merit) function
//! `J(p) = f(p) + lambda (sum |h_i(p)| + sum max(0, g_j(p)))` against its convex model `L`:
//! `rho = (J(p_k) - J(p_k + dp)) / (J(p_k) - L(x))`, and the trust radius follows the rule in
//! [`trust`]; a rejected step first gets one second-order correction (the subproblem
//! re-solved with the residuals at the candidate, one more evaluation) against the Maratos
//! effect of a large penalty weight. A candidate that passes the ratio test is then
//! verified by the problem ([`ScpProblem::verify`], e.g. an independent re-simulation); a
//! failed verification rejects it and shrinks the trust region like a failed ratio test, so
//! every accepted iterate, and the point returned, is a verified one. The verification
//! runs beside the linearisation at the candidate (one core each; a failed verdict
//! discards the linearisation). The iteration stops when the predicted decrease `J - L` (or the step) vanishes:
//! the point is then a stationary point of the exact penalty; it is a KKT point of the
//! original problem if the violations are within tolerance. Otherwise the penalty weight is
//! raised (up to a limit) and, if the violation persists, the outcome names the constraint
//! that cannot be met and by how much. See also Malyuta et al. 2022 (arXiv 2106.09125) §4.
//!
//! ## Scaling
//! Variables are scaled by [`ScpProblem::scales`] so that one scaled unit is one natural unit
//! of change (e.g. an eighth of an orbit in an epoch, a minute of burn). The residuals `h, g`
//! and the objective should also be expressed by the problem in O(1) units (e.g. altitudes
//! in units of 10 km, fuel in units of 10 kg): the penalty weight, the tolerances of
//! [`ScpSettings`] and the subproblem's conditioning all assume it.
//!
//! ## Example
//! ```
//! use apsis::scp::{self, Evaluation, ScpProblem, ScpSettings, ScpStatus};
//!
//! /// minimise p0 + p1 subject to p0 p1 = 1 (optimum (1, 1)).
//! struct Hyperbola;
//! impl ScpProblem for Hyperbola {
//!     fn n_vars(&self) -> usize { 2 }
//!     fn n_equalities(&self) -> usize { 1 }
//!     fn n_inequalities(&self) -> usize { 0 }
//!     fn evaluate(&self, p: &[f64]) -> apsis::Result<Evaluation> {
//!         Ok(Evaluation { objective: p[0] + p[1], equalities: vec![p[0] * p[1] - 1.0],
//!                         inequalities: vec![] })
//!     }
//!     fn scales(&self) -> Vec<f64> { vec![1.0, 1.0] }
//!     fn bounds(&self) -> (Vec<f64>, Vec<f64>) { (vec![0.1, 0.1], vec![10.0, 10.0]) }
//! }
//!
//! let outcome = scp::solve(&Hyperbola, &[3.0, 0.5], &ScpSettings::default()).unwrap();
//! assert_eq!(outcome.status, ScpStatus::Converged);
//! assert!((outcome.p[0] - 1.0).abs() < 1e-3 && (outcome.p[1] - 1.0).abs() < 1e-3);
//! ```

pub mod curvature;
pub mod linearize;
pub mod settings;
pub mod solve;
pub mod subproblem;
pub mod trust;

pub use curvature::Curvature;
pub use linearize::Linearization;
pub use settings::ScpSettings;
pub use solve::{solve, solve_with_hook, IterateView, IterationRecord, ScpOutcome, ScpStatus};
pub use trust::TrustDecision;

use crate::{ApsisError, Result};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Values of the functions of an [`ScpProblem`] at one point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Objective `f(p)`, to be minimised (e.g. fuel in units of 10 kg).
    pub objective: f64,
    /// Equality residuals `h(p)`, wanted `= 0`.
    pub equalities: Vec<f64>,
    /// Inequality residuals `g(p)`, wanted `<= 0`.
    pub inequalities: Vec<f64>,
}

impl Evaluation {
    /// Largest constraint violation: `max(max_i |h_i|, max_j max(0, g_j))`, 0 if none.
    pub fn max_violation(&self) -> f64 {
        self.worst_violation().map_or(0.0, |(_, v)| v)
    }

    /// Index and size of the largest violation, as `(Equality(i) | Inequality(j), value)`.
    pub fn worst_violation(&self) -> Option<(ConstraintRef, f64)> {
        let eq = self
            .equalities
            .iter()
            .enumerate()
            .map(|(i, h)| (ConstraintRef::Equality(i), h.abs()));
        let ineq = self
            .inequalities
            .iter()
            .enumerate()
            .map(|(j, g)| (ConstraintRef::Inequality(j), g.max(0.0)));
        // The first of equal violations wins, so the answer does not depend on rounding order.
        eq.chain(ineq).fold(
            None,
            |best: Option<(ConstraintRef, f64)>, (c, v)| match best {
                Some((_, bv)) if bv >= v => best,
                _ => Some((c, v)),
            },
        )
    }

    /// Exact penalty (merit) `J = f + lambda (sum |h_i| + sum max(0, g_j))`.
    pub fn merit(&self, penalty_weight: f64) -> f64 {
        let eq: f64 = self.equalities.iter().map(|h| h.abs()).sum();
        let ineq: f64 = self.inequalities.iter().map(|g| g.max(0.0)).sum();
        self.objective + penalty_weight * (eq + ineq)
    }

    /// Checks the sizes against the problem and that every value is finite.
    pub(crate) fn check(&self, problem: &dyn ScpProblem) -> Result<()> {
        if self.equalities.len() != problem.n_equalities()
            || self.inequalities.len() != problem.n_inequalities()
        {
            return Err(ApsisError::Numerical(format!(
                "scp: evaluation returned {} equalities and {} inequalities, the problem declares {} and {}",
                self.equalities.len(),
                self.inequalities.len(),
                problem.n_equalities(),
                problem.n_inequalities()
            )));
        }
        let finite = self.objective.is_finite()
            && self.equalities.iter().all(|v| v.is_finite())
            && self.inequalities.iter().all(|v| v.is_finite());
        if !finite {
            return Err(ApsisError::Numerical(
                "scp: evaluation returned a non-finite value".into(),
            ));
        }
        Ok(())
    }
}

/// Which nonlinear constraint an index refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConstraintRef {
    /// The i-th equality `h_i`.
    Equality(usize),
    /// The j-th inequality `g_j`.
    Inequality(usize),
}

/// An exact linear constraint `sum_k coefficients[k].1 * p[coefficients[k].0] <= upper`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinearConstraint {
    /// Name for the log and error messages, e.g. `"spacing burn 2 after burn 1"`.
    pub name: String,
    /// Sparse coefficients `(variable index, a_i)`.
    pub coefficients: Vec<(usize, f64)>,
    /// Right-hand side `b`.
    pub upper: f64,
}

impl LinearConstraint {
    /// `a^T p`.
    pub fn value(&self, p: &[f64]) -> f64 {
        self.coefficients.iter().map(|&(i, a)| a * p[i]).sum()
    }
}

/// Jacobians supplied by a problem: rows are functions, columns variables (unscaled units).
#[derive(Debug, Clone, PartialEq)]
pub struct Jacobian {
    /// `df/dp`, length `n_vars`.
    pub objective: Vec<f64>,
    /// `dh/dp`, `n_equalities x n_vars`.
    pub equalities: DMatrix<f64>,
    /// `dg/dp`, `n_inequalities x n_vars`.
    pub inequalities: DMatrix<f64>,
}

/// A nonlinear program for the SCvx engine. Implementations must be deterministic (the same
/// `p` gives the same bits) so that parallel and serial runs agree exactly.
pub trait ScpProblem: Sync {
    /// Number of decision variables `n`.
    fn n_vars(&self) -> usize;
    /// Number of equality residuals returned by [`Self::evaluate`].
    fn n_equalities(&self) -> usize;
    /// Number of inequality residuals returned by [`Self::evaluate`].
    fn n_inequalities(&self) -> usize;

    /// Evaluates objective `f(p)`, equalities `h(p)` (`= 0` wanted) and inequalities `g(p)`
    /// (`<= 0` wanted). An `Err` at a candidate point rejects the step.
    fn evaluate(&self, p: &[f64]) -> Result<Evaluation>;

    /// Natural unit of each variable: the trust region is `|dp_i| / scale_i <= r`.
    fn scales(&self) -> Vec<f64>;

    /// Finite-difference step of each variable, in the variable's own units.
    /// Default: `1e-5 * scale_i`, near the optimum `eps^(1/3)` for central differences of a
    /// function computed to machine precision; noisy evaluations need larger steps.
    fn fd_steps(&self) -> Vec<f64> {
        self.scales().iter().map(|s| 1e-5 * s).collect()
    }

    /// Exact box bounds `(lb, ub)`; `f64::NEG_INFINITY` / `f64::INFINITY` for none.
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (
            vec![f64::NEG_INFINITY; self.n_vars()],
            vec![f64::INFINITY; self.n_vars()],
        )
    }

    /// Exact linear constraints `a^T p <= b` (e.g. burn spacing). Default: none.
    fn linear_constraints(&self) -> Vec<LinearConstraint> {
        Vec::new()
    }

    /// Names of the variables, for the log. Default `p[i]`.
    fn variable_names(&self) -> Vec<String> {
        (0..self.n_vars()).map(|i| format!("p[{i}]")).collect()
    }
    /// Names of the equalities, for the log and infeasibility statements. Default `h[i]`.
    fn equality_names(&self) -> Vec<String> {
        (0..self.n_equalities())
            .map(|i| format!("h[{i}]"))
            .collect()
    }
    /// Names of the inequalities. Default `g[j]`.
    fn inequality_names(&self) -> Vec<String> {
        (0..self.n_inequalities())
            .map(|j| format!("g[{j}]"))
            .collect()
    }

    /// Optional analytic (or state-transition-matrix) Jacobian at `p`, where `evaluation` is
    /// the value at `p`. `None` (the default) selects central finite differences.
    fn jacobian(&self, _p: &[f64], _evaluation: &Evaluation) -> Option<Result<Jacobian>> {
        None
    }

    /// Optional independent verification of a candidate the trust-region test would accept
    /// (`value` is its evaluation): e.g. a continuous re-simulation and a re-design of each
    /// burn by another method. `None` (the default) means no verification; a verdict that
    /// fails (or an `Err`) rejects the step and shrinks the trust region, exactly like a
    /// failed ratio test. The engine also verifies the start point, and reports in
    /// [`ScpOutcome::verified`] whether the point it returns passed.
    fn verify(&self, _p: &[f64], _value: &Evaluation) -> Option<Result<Verdict>> {
        None
    }

    /// The inequalities that have a second-order-cone form ([`ConeTerm`]): pairs of
    /// (inequality index, length of its vector). The structure is fixed for a run, so the
    /// subproblem is built once with these cones (default: none, every subproblem an LP or
    /// QP).
    fn cone_dimensions(&self) -> Vec<(usize, usize)> {
        Vec::new()
    }

    /// The cone terms at `p` (`value` is the evaluation there), one per entry of
    /// [`Self::cone_dimensions`], in that order. `None` (the default) when the problem has
    /// none.
    fn cone_terms(&self, _p: &[f64], _value: &Evaluation) -> Option<Result<Vec<ConeTerm>>> {
        None
    }

    /// Optional Hessian of the objective in unscaled units (`n x n`, positive semidefinite),
    /// used as the subproblem's quadratic term with [`Curvature::ObjectiveHessian`].
    fn objective_hessian(&self, _p: &[f64]) -> Option<DMatrix<f64>> {
        None
    }
}

/// The second-order-cone form of one inequality: `g_j(p) = m_j(p) + ||sigma(p)||`, where
/// the problem supplies `sigma` at the iterate and its Jacobian. The subproblem then keeps
/// the norm instead of its linearisation (a chance constraint `mean - z sd >= reserve`,
/// with `sd = ||sigma||` a linear-covariance standard deviation, is the use that motivates
/// it; Boyd & Vandenberghe 2004, section 4.4.2):
///
/// ```text
/// m_j + M_j S x + ||sigma_0 + Sigma S x|| <= t_j,
/// m_j = g_j - ||sigma_0||,   M_j = G_j - sigma_0^T Sigma / ||sigma_0||
/// ```
///
/// so that the cone agrees with the linearised inequality to first order (same value and
/// gradient at `x = 0`) and carries the norm's curvature beyond it.
#[derive(Debug, Clone, PartialEq)]
pub struct ConeTerm {
    /// Index of the inequality in [`Evaluation::inequalities`].
    pub inequality: usize,
    /// `sigma(p)`, in the inequality's units.
    pub vector: Vec<f64>,
    /// `d sigma / dp` (`len(vector) x n_vars`, unscaled units).
    pub jacobian: DMatrix<f64>,
}

impl ConeTerm {
    /// `||sigma||`.
    pub fn norm(&self) -> f64 {
        self.vector.iter().map(|v| v * v).sum::<f64>().sqrt()
    }

    /// `d ||sigma|| / dp = sigma^T Sigma / ||sigma||` (zero at `sigma = 0`, a subgradient).
    pub fn norm_gradient(&self) -> Vec<f64> {
        let n = self.norm();
        (0..self.jacobian.ncols())
            .map(|j| {
                if n > 0.0 {
                    (0..self.vector.len())
                        .map(|i| self.vector[i] * self.jacobian[(i, j)])
                        .sum::<f64>()
                        / n
                } else {
                    0.0
                }
            })
            .collect()
    }
}

/// Outcome of [`ScpProblem::verify`] at one point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// Whether the point passed every check.
    pub passed: bool,
    /// Why it failed (the first failed check, with its figure and tolerance), if it did.
    pub failure: Option<String>,
    /// The problem's own record of the checks (serialised), kept in the iteration log.
    pub record: String,
}

/// Name of a nonlinear constraint.
pub(crate) fn constraint_name(problem: &dyn ScpProblem, c: ConstraintRef) -> String {
    let names = match c {
        ConstraintRef::Equality(_) => problem.equality_names(),
        ConstraintRef::Inequality(_) => problem.inequality_names(),
    };
    let (i, kind) = match c {
        ConstraintRef::Equality(i) => (i, "h"),
        ConstraintRef::Inequality(j) => (j, "g"),
    };
    names
        .get(i)
        .cloned()
        .unwrap_or_else(|| format!("{kind}[{i}]"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(objective: f64, equalities: Vec<f64>, inequalities: Vec<f64>) -> Evaluation {
        Evaluation {
            objective,
            equalities,
            inequalities,
        }
    }

    /// A problem that keeps every default of the trait.
    struct Defaults;
    impl ScpProblem for Defaults {
        fn n_vars(&self) -> usize {
            2
        }
        fn n_equalities(&self) -> usize {
            1
        }
        fn n_inequalities(&self) -> usize {
            2
        }
        fn evaluate(&self, _p: &[f64]) -> Result<Evaluation> {
            Ok(ev(0.0, vec![0.0], vec![0.0, 0.0]))
        }
        fn scales(&self) -> Vec<f64> {
            vec![2.0, 0.5]
        }
    }

    /// Violations: `|h|` for equalities, the positive part of `g`; the first of equal
    /// violations wins; none is 0.
    #[test]
    fn worst_violation_and_merit() {
        let e = ev(3.0, vec![-0.5, 0.25], vec![0.7, -2.0]);
        assert_eq!(
            e.worst_violation(),
            Some((ConstraintRef::Inequality(0), 0.7))
        );
        assert_eq!(e.max_violation(), 0.7);
        // J = 3 + 10 (0.5 + 0.25 + 0.7 + 0).
        assert!((e.merit(10.0) - 17.5).abs() < 1e-12);
        let e = ev(0.0, vec![-0.5, 0.5], vec![0.5]);
        assert_eq!(e.worst_violation(), Some((ConstraintRef::Equality(0), 0.5)));
        let e = ev(0.0, vec![0.1], vec![0.4, 0.4]);
        assert_eq!(
            e.worst_violation(),
            Some((ConstraintRef::Inequality(0), 0.4))
        );
        let e = ev(0.0, vec![-0.9], vec![-1.0]);
        assert_eq!(e.worst_violation(), Some((ConstraintRef::Equality(0), 0.9)));
        // Satisfied inequalities count 0; nothing to violate: None and 0.
        let e = ev(1.0, vec![], vec![-1.0]);
        assert_eq!(
            e.worst_violation(),
            Some((ConstraintRef::Inequality(0), 0.0))
        );
        assert_eq!(e.max_violation(), 0.0);
        assert_eq!(e.merit(100.0), 1.0);
        let e = ev(1.0, vec![], vec![]);
        assert_eq!(e.worst_violation(), None);
        assert_eq!(e.max_violation(), 0.0);
    }

    /// The sizes and finiteness check names the mismatch.
    #[test]
    fn evaluation_check() {
        assert!(ev(0.0, vec![0.0], vec![0.0, 0.0]).check(&Defaults).is_ok());
        for bad in [
            ev(0.0, vec![], vec![0.0, 0.0]),
            ev(0.0, vec![0.0], vec![0.0]),
        ] {
            let msg = bad.check(&Defaults).unwrap_err().to_string();
            assert!(msg.contains("the problem declares 1 and 2"), "{msg}");
        }
        for bad in [
            ev(f64::NAN, vec![0.0], vec![0.0, 0.0]),
            ev(0.0, vec![f64::INFINITY], vec![0.0, 0.0]),
            ev(0.0, vec![0.0], vec![0.0, f64::NEG_INFINITY]),
        ] {
            let msg = bad.check(&Defaults).unwrap_err().to_string();
            assert!(msg.contains("non-finite"), "{msg}");
        }
    }

    /// The trait's defaults as documented.
    #[test]
    fn trait_defaults() {
        let p = Defaults;
        assert_eq!(p.fd_steps(), [2e-5, 5e-6]);
        let (lb, ub) = p.bounds();
        assert_eq!(lb, [f64::NEG_INFINITY; 2]);
        assert_eq!(ub, [f64::INFINITY; 2]);
        assert!(p.linear_constraints().is_empty());
        assert_eq!(p.variable_names(), ["p[0]", "p[1]"]);
        assert_eq!(p.equality_names(), ["h[0]"]);
        assert_eq!(p.inequality_names(), ["g[0]", "g[1]"]);
        let e = p.evaluate(&[0.0, 0.0]).unwrap();
        assert!(p.jacobian(&[0.0, 0.0], &e).is_none());
        assert!(p.verify(&[0.0, 0.0], &e).is_none());
        assert!(p.cone_dimensions().is_empty());
        assert!(p.cone_terms(&[0.0, 0.0], &e).is_none());
        assert!(p.objective_hessian(&[0.0, 0.0]).is_none());
        assert_eq!(constraint_name(&p, ConstraintRef::Equality(0)), "h[0]");
        assert_eq!(constraint_name(&p, ConstraintRef::Inequality(1)), "g[1]");
        // Beyond the names given: the generic name.
        assert_eq!(constraint_name(&p, ConstraintRef::Inequality(5)), "g[5]");
        assert_eq!(constraint_name(&p, ConstraintRef::Equality(3)), "h[3]");
    }

    /// A problem's own names are used.
    #[test]
    fn constraint_names_of_the_problem() {
        struct Named;
        impl ScpProblem for Named {
            fn n_vars(&self) -> usize {
                1
            }
            fn n_equalities(&self) -> usize {
                1
            }
            fn n_inequalities(&self) -> usize {
                1
            }
            fn evaluate(&self, _p: &[f64]) -> Result<Evaluation> {
                Ok(ev(0.0, vec![0.0], vec![0.0]))
            }
            fn scales(&self) -> Vec<f64> {
                vec![1.0]
            }
            fn equality_names(&self) -> Vec<String> {
                vec!["apogee".into()]
            }
            fn inequality_names(&self) -> Vec<String> {
                vec!["band".into()]
            }
        }
        assert_eq!(
            constraint_name(&Named, ConstraintRef::Equality(0)),
            "apogee"
        );
        assert_eq!(
            constraint_name(&Named, ConstraintRef::Inequality(0)),
            "band"
        );
    }

    /// `a^T p` with repeated indices summed; the cone norm and its gradient
    /// `sigma^T Sigma / |sigma|` against the hand-computed values.
    #[test]
    fn linear_value_and_cone_norm() {
        let c = LinearConstraint {
            name: "c".into(),
            coefficients: vec![(0, 2.0), (2, -1.0), (0, 0.5)],
            upper: 0.0,
        };
        assert_eq!(c.value(&[1.0, 7.0, 3.0]), 2.0 - 3.0 + 0.5);
        let t = ConeTerm {
            inequality: 0,
            vector: vec![3.0, 4.0],
            jacobian: DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 2.0, 0.0, 1.0, -1.0]),
        };
        assert_eq!(t.norm(), 5.0);
        // (3 * [1, 0, 2] + 4 * [0, 1, -1]) / 5.
        let g = t.norm_gradient();
        let want = [0.6, 0.8, 0.4];
        for (g, w) in g.iter().zip(want) {
            assert!((g - w).abs() < 1e-15, "{g} vs {w}");
        }
        let zero = ConeTerm {
            vector: vec![0.0, 0.0],
            ..t
        };
        assert_eq!(zero.norm(), 0.0);
        assert_eq!(zero.norm_gradient(), [0.0; 3]);
    }
}
