//! Settings of the SCvx engine; also the `[optimizer]` schema of a problem file.

use super::Curvature;
use crate::{ApsisError, Result};
use serde::{Deserialize, Serialize};

/// Settings of [`crate::scp::solve()`]. Every length is in scaled units (one unit is one
/// [`crate::scp::ScpProblem::scales`] step); residual tolerances are in the problem's own
/// (O(1)) units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScpSettings {
    /// Maximum number of SCvx iterations (convex subproblems). Default 100.
    pub max_iterations: usize,
    /// Initial trust-region radius (infinity norm of the scaled step). Default 1.
    pub trust_radius_initial: f64,
    /// Smallest trust radius; shrinking below it ends the run. Default 1e-7.
    pub trust_radius_min: f64,
    /// Largest trust radius. Default 4.
    pub trust_radius_max: f64,
    /// Below this `rho` the step is rejected and the radius shrunk. Default 0.
    pub rho_reject: f64,
    /// Below this `rho` the step is accepted and the radius shrunk. Default 0.1.
    pub rho_shrink: f64,
    /// At or above this `rho` the step is accepted and the radius grown. Default 0.7.
    pub rho_grow: f64,
    /// Factor dividing the radius on shrinking. Default 2.
    pub shrink_factor: f64,
    /// Factor multiplying the radius on growing. Default 2.
    pub growth_factor: f64,
    /// Initial weight `lambda` of the violations in the merit function and subproblem.
    /// It must exceed the Lagrange multipliers for the exact penalty to work. Default 100.
    pub penalty_weight: f64,
    /// Factor applied to `lambda` when a stationary point still violates a constraint.
    /// Default 10.
    pub penalty_growth: f64,
    /// Largest `lambda`; a violation left at a stationary point with this weight is
    /// reported as infeasible. Default 1e6.
    pub penalty_max: f64,
    /// Stop when the predicted merit decrease `J - L` is below this times `max(1, |J|)`.
    /// Default 1e-9.
    pub tol_predicted_decrease: f64,
    /// Stop when the scaled step (inside the trust region) is below this. Default 1e-8.
    pub tol_step: f64,
    /// Largest violation `max(|h_i|, g_j)` accepted as feasible. Default 1e-6.
    pub tol_feasibility: f64,
    /// Curvature term of the subproblem model: `damped_bfgs` (Lagrangian Hessian model,
    /// superlinear convergence), `objective_hessian` (the problem's) or `linear` (plain SCvx,
    /// linear convergence where the optimum is not a vertex). Default `damped_bfgs`.
    pub curvature: Curvature,
    /// Try one second-order correction of a rejected step (one more evaluation) before
    /// shrinking the trust region. Default true.
    pub second_order_correction: bool,
    /// Weight `w` of a proximal term `w/2 ||x||^2` added to the subproblem objective
    /// (Malyuta et al. 2022, §4.2); 0 disables it. Default 0.
    pub proximal_weight: f64,
    /// Evaluate the finite differences in parallel with rayon. Default true.
    pub parallel: bool,
    /// Clarabel iteration limit per subproblem. Default 200.
    pub solver_max_iterations: u32,
    /// Clarabel wall-clock limit per subproblem, seconds. Default 5.
    pub solver_time_limit_s: f64,
    /// Largest residual of the subproblem constraints accepted from an `AlmostSolved`
    /// status. Default 1e-6.
    pub almost_solved_max_residual: f64,
    /// Largest violation of a linear constraint tolerated at the start point. Default 1e-9.
    pub tol_linear_start: f64,
    /// Largest number of consecutive accepted iterates linearised by a secant (Broyden
    /// 1965 "good") update of the last computed Jacobian instead of a new one
    /// ([`crate::scp::linearize::secant_update`]); 0: a new Jacobian at every accepted
    /// iterate. A stationary model, two steps rejected in a row or a collapsing trust
    /// region with an updated Jacobian recompute it first, so convergence is only ever declared on a
    /// computed Jacobian. Default 0.
    pub jacobian_updates: usize,
}

impl Default for ScpSettings {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            trust_radius_initial: 1.0,
            trust_radius_min: 1e-7,
            trust_radius_max: 4.0,
            rho_reject: 0.0,
            rho_shrink: 0.1,
            rho_grow: 0.7,
            shrink_factor: 2.0,
            growth_factor: 2.0,
            penalty_weight: 100.0,
            penalty_growth: 10.0,
            penalty_max: 1e6,
            tol_predicted_decrease: 1e-9,
            tol_step: 1e-8,
            tol_feasibility: 1e-6,
            curvature: Curvature::DampedBfgs,
            second_order_correction: true,
            proximal_weight: 0.0,
            parallel: true,
            solver_max_iterations: 200,
            solver_time_limit_s: 5.0,
            almost_solved_max_residual: 1e-6,
            tol_linear_start: 1e-9,
            jacobian_updates: 0,
        }
    }
}

impl ScpSettings {
    /// Checks every field; the error names the field and its value.
    pub fn validate(&self) -> Result<()> {
        self.check_ranges()?;
        self.check_order()?;
        self.check_counts()
    }

    /// Each real field alone: tolerances, radii and weights finite and positive, the
    /// trust-region factors above 1, the penalty growth at least 1, the proximal weight
    /// at least 0.
    fn check_ranges(&self) -> Result<()> {
        let positive = [
            ("trust_radius_initial", self.trust_radius_initial),
            ("trust_radius_min", self.trust_radius_min),
            ("trust_radius_max", self.trust_radius_max),
            ("penalty_weight", self.penalty_weight),
            ("penalty_max", self.penalty_max),
            ("tol_predicted_decrease", self.tol_predicted_decrease),
            ("tol_step", self.tol_step),
            ("tol_feasibility", self.tol_feasibility),
            ("solver_time_limit_s", self.solver_time_limit_s),
            (
                "almost_solved_max_residual",
                self.almost_solved_max_residual,
            ),
            ("tol_linear_start", self.tol_linear_start),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return bad(field, value, "must be finite and > 0");
            }
        }
        for (field, value) in [
            ("shrink_factor", self.shrink_factor),
            ("growth_factor", self.growth_factor),
        ] {
            if !(value.is_finite() && value > 1.0) {
                return bad(field, value, "must be finite and > 1");
            }
        }
        if !(self.penalty_growth.is_finite() && self.penalty_growth >= 1.0) {
            return bad(
                "penalty_growth",
                self.penalty_growth,
                "must be finite and >= 1",
            );
        }
        if !(self.proximal_weight.is_finite() && self.proximal_weight >= 0.0) {
            return bad(
                "proximal_weight",
                self.proximal_weight,
                "must be finite and >= 0",
            );
        }
        Ok(())
    }

    /// The fields that bound each other: `trust_radius_min <= trust_radius_initial <=
    /// trust_radius_max`, `penalty_weight <= penalty_max`, and the acceptance thresholds
    /// `0 <= rho_reject < rho_shrink < rho_grow < 1`.
    fn check_order(&self) -> Result<()> {
        if self.trust_radius_min > self.trust_radius_initial {
            return bad(
                "trust_radius_min",
                self.trust_radius_min,
                "must not exceed trust_radius_initial",
            );
        }
        if self.trust_radius_initial > self.trust_radius_max {
            return bad(
                "trust_radius_initial",
                self.trust_radius_initial,
                "must not exceed trust_radius_max",
            );
        }
        if self.penalty_weight > self.penalty_max {
            return bad(
                "penalty_weight",
                self.penalty_weight,
                "must not exceed penalty_max",
            );
        }
        // The acceptance thresholds must be ordered: 0 <= rho_reject < rho_shrink < rho_grow < 1.
        if !(self.rho_reject >= 0.0 && self.rho_reject < self.rho_shrink) {
            return bad(
                "rho_reject",
                self.rho_reject,
                "must satisfy 0 <= rho_reject < rho_shrink",
            );
        }
        if self.rho_grow.is_nan() || self.rho_shrink >= self.rho_grow {
            return bad(
                "rho_shrink",
                self.rho_shrink,
                "must satisfy rho_shrink < rho_grow",
            );
        }
        if self.rho_grow >= 1.0 {
            return bad("rho_grow", self.rho_grow, "must be < 1");
        }
        Ok(())
    }

    /// The iteration limits of the loop and of the solver, at least 1 each.
    fn check_counts(&self) -> Result<()> {
        if self.max_iterations == 0 {
            return Err(ApsisError::invalid(
                "scp settings",
                "max_iterations",
                0,
                "must be >= 1",
            ));
        }
        if self.solver_max_iterations == 0 {
            return Err(ApsisError::invalid(
                "scp settings",
                "solver_max_iterations",
                0,
                "must be >= 1",
            ));
        }
        Ok(())
    }
}

/// The error for a settings field `field` of value `value` that breaks `reason`.
fn bad(field: &str, value: f64, reason: &str) -> Result<()> {
    Err(ApsisError::invalid("scp settings", field, value, reason))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        ScpSettings::default().validate().unwrap();
    }

    #[test]
    fn unknown_field_is_an_error() {
        let err = toml::from_str::<ScpSettings>("max_iteration = 3\n").unwrap_err();
        assert!(err.to_string().contains("max_iteration"));
    }

    #[test]
    fn partial_file_takes_defaults() {
        let s: ScpSettings = toml::from_str("max_iterations = 7\nparallel = false\n").unwrap();
        assert_eq!(s.max_iterations, 7);
        assert!(!s.parallel);
        assert_eq!(s.rho_grow, ScpSettings::default().rho_grow);
    }

    #[test]
    fn disordered_thresholds_are_rejected() {
        let s = ScpSettings {
            rho_shrink: 0.8,
            ..ScpSettings::default()
        };
        let msg = s.validate().unwrap_err().to_string();
        assert!(msg.contains("rho_shrink") && msg.contains("0.8"), "{msg}");
    }

    #[test]
    fn nan_is_rejected() {
        let s = ScpSettings {
            tol_step: f64::NAN,
            ..ScpSettings::default()
        };
        assert!(s.validate().unwrap_err().to_string().contains("tol_step"));
    }

    fn field_of(s: &ScpSettings) -> Option<String> {
        match s.validate() {
            Ok(()) => None,
            Err(ApsisError::InvalidInput { field, .. }) => Some(field),
            Err(e) => panic!("not an input error: {e}"),
        }
    }

    /// Every real field that must be finite and > 0 is named when it is not.
    #[test]
    fn each_positive_field_is_checked() {
        type Set = fn(&mut ScpSettings, f64);
        let fields: [(&str, Set); 11] = [
            ("trust_radius_initial", |s, v| s.trust_radius_initial = v),
            ("trust_radius_min", |s, v| s.trust_radius_min = v),
            ("trust_radius_max", |s, v| s.trust_radius_max = v),
            ("penalty_weight", |s, v| s.penalty_weight = v),
            ("penalty_max", |s, v| s.penalty_max = v),
            ("tol_predicted_decrease", |s, v| {
                s.tol_predicted_decrease = v
            }),
            ("tol_step", |s, v| s.tol_step = v),
            ("tol_feasibility", |s, v| s.tol_feasibility = v),
            ("solver_time_limit_s", |s, v| s.solver_time_limit_s = v),
            ("almost_solved_max_residual", |s, v| {
                s.almost_solved_max_residual = v
            }),
            ("tol_linear_start", |s, v| s.tol_linear_start = v),
        ];
        for (name, set) in fields {
            for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
                let mut s = ScpSettings::default();
                set(&mut s, bad);
                assert_eq!(field_of(&s).as_deref(), Some(name), "{name} = {bad}");
            }
        }
    }

    /// Factors: shrink and growth > 1, penalty growth >= 1, proximal weight >= 0.
    #[test]
    fn factors_and_weights() {
        let with = |f: fn(&mut ScpSettings)| {
            let mut s = ScpSettings::default();
            f(&mut s);
            field_of(&s)
        };
        assert_eq!(
            with(|s| s.shrink_factor = 1.0).as_deref(),
            Some("shrink_factor")
        );
        assert_eq!(
            with(|s| s.shrink_factor = f64::INFINITY).as_deref(),
            Some("shrink_factor")
        );
        assert_eq!(with(|s| s.shrink_factor = 1.5), None);
        assert_eq!(
            with(|s| s.growth_factor = 0.5).as_deref(),
            Some("growth_factor")
        );
        assert_eq!(
            with(|s| s.growth_factor = f64::NAN).as_deref(),
            Some("growth_factor")
        );
        assert_eq!(with(|s| s.penalty_growth = 1.0), None);
        assert_eq!(
            with(|s| s.penalty_growth = 0.99).as_deref(),
            Some("penalty_growth")
        );
        assert_eq!(
            with(|s| s.penalty_growth = f64::INFINITY).as_deref(),
            Some("penalty_growth")
        );
        assert_eq!(with(|s| s.proximal_weight = 0.5), None);
        assert_eq!(
            with(|s| s.proximal_weight = -1e-9).as_deref(),
            Some("proximal_weight")
        );
        assert_eq!(
            with(|s| s.proximal_weight = f64::INFINITY).as_deref(),
            Some("proximal_weight")
        );
    }

    /// The ordered fields, at and beyond their limits.
    #[test]
    fn ordered_fields() {
        let with = |f: fn(&mut ScpSettings)| {
            let mut s = ScpSettings::default();
            f(&mut s);
            field_of(&s)
        };
        assert_eq!(with(|s| s.trust_radius_min = 1.0), None, "min = initial");
        assert_eq!(
            with(|s| s.trust_radius_min = 1.5).as_deref(),
            Some("trust_radius_min")
        );
        assert_eq!(
            with(|s| s.trust_radius_initial = 4.0),
            None,
            "initial = max"
        );
        assert_eq!(
            with(|s| s.trust_radius_initial = 4.5).as_deref(),
            Some("trust_radius_initial")
        );
        assert_eq!(with(|s| s.penalty_weight = 1e6), None);
        assert_eq!(
            with(|s| s.penalty_weight = 2e6).as_deref(),
            Some("penalty_weight")
        );
        assert_eq!(
            with(|s| s.rho_reject = -0.01).as_deref(),
            Some("rho_reject")
        );
        assert_eq!(with(|s| s.rho_reject = 0.1).as_deref(), Some("rho_reject"));
        assert_eq!(
            with(|s| s.rho_reject = f64::NAN).as_deref(),
            Some("rho_reject")
        );
        assert_eq!(with(|s| s.rho_reject = 0.05), None);
        assert_eq!(with(|s| s.rho_shrink = 0.7).as_deref(), Some("rho_shrink"));
        assert_eq!(
            with(|s| s.rho_grow = f64::NAN).as_deref(),
            Some("rho_shrink")
        );
        assert_eq!(with(|s| s.rho_grow = 1.0).as_deref(), Some("rho_grow"));
        assert_eq!(with(|s| s.rho_grow = 0.99), None);
        assert_eq!(
            with(|s| s.max_iterations = 0).as_deref(),
            Some("max_iterations")
        );
        assert_eq!(
            with(|s| s.solver_max_iterations = 0).as_deref(),
            Some("solver_max_iterations")
        );
        assert_eq!(with(|s| s.max_iterations = 1), None);
        assert_eq!(with(|s| s.solver_max_iterations = 1), None);
    }

    /// The documented defaults.
    #[test]
    fn documented_defaults() {
        let s = ScpSettings::default();
        assert_eq!(
            (
                s.max_iterations,
                s.trust_radius_initial,
                s.trust_radius_min,
                s.trust_radius_max
            ),
            (100, 1.0, 1e-7, 4.0)
        );
        assert_eq!((s.rho_reject, s.rho_shrink, s.rho_grow), (0.0, 0.1, 0.7));
        assert_eq!((s.shrink_factor, s.growth_factor), (2.0, 2.0));
        assert_eq!(
            (s.penalty_weight, s.penalty_growth, s.penalty_max),
            (100.0, 10.0, 1e6)
        );
        assert_eq!(
            (s.tol_predicted_decrease, s.tol_step, s.tol_feasibility),
            (1e-9, 1e-8, 1e-6)
        );
        assert_eq!(s.curvature, Curvature::DampedBfgs);
        assert!(s.second_order_correction && s.parallel);
        assert_eq!(s.proximal_weight, 0.0);
        assert_eq!((s.solver_max_iterations, s.solver_time_limit_s), (200, 5.0));
        assert_eq!(
            (s.almost_solved_max_residual, s.tol_linear_start),
            (1e-6, 1e-9)
        );
    }
}
