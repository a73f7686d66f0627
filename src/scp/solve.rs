//! The SCvx loop (Mao, Szmuk & Acikmese 2018, Algorithm 1), its log and its outcome.

use super::curvature::{lagrangian_gradient_scaled, Curvature, DampedBfgs};
use super::linearize::{linearize, secant_update, Linearization};
use super::subproblem::{SolverLimits, StatusClass, Subproblem, SubproblemData};
use super::{
    constraint_name, Evaluation, LinearConstraint, ScpProblem, ScpSettings, TrustDecision, Verdict,
};
use crate::{ApsisError, Result};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status")]
pub enum ScpStatus {
    /// Stationary point of the exact penalty with every violation within `tol_feasibility`.
    Converged,
    /// `max_iterations` subproblems solved without meeting the stopping rule.
    MaxIterations,
    /// Stationary point of the exact penalty at the largest penalty weight that still violates
    /// a constraint: `constraint` is the most violated one, `violation` its residual
    /// (`|h|` or `g > 0`, in the problem's units).
    Infeasible { constraint: String, violation: f64 },
    /// The trust radius fell below `trust_radius_min` (steps kept failing) before the
    /// stopping rule was met.
    TrustRegionCollapsed,
    /// Clarabel returned an infeasibility certificate (`solver_status`), impossible for a
    /// correctly built subproblem: a modelling error, or the solver could not be set up.
    SolverFailure {
        solver_status: String,
        message: String,
    },
    /// The derivatives at an accepted point could not be evaluated.
    EvaluationFailure { message: String },
}

/// One SCvx iteration (one convex subproblem), for the log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationRecord {
    /// 1-based iteration number.
    pub iteration: usize,
    /// Objective at the iterate after this iteration's decision.
    pub objective: f64,
    /// Largest violation at that iterate.
    pub max_violation: f64,
    /// Merit `J` at that iterate (with `penalty_weight`).
    pub merit: f64,
    /// Penalty weight `lambda` in use after this iteration.
    pub penalty_weight: f64,
    /// Trust radius of this subproblem (scaled).
    pub trust_radius: f64,
    /// Whether the candidate became the iterate.
    pub accepted: bool,
    /// Trust-region decision, if a step was judged.
    pub decision: Option<TrustDecision>,
    /// Ratio of actual to predicted merit decrease, if the candidate was evaluated.
    pub rho: Option<f64>,
    /// The same ratio for the second-order-corrected candidate, if one was tried.
    pub rho_corrected: Option<f64>,
    /// Predicted merit decrease `J - L`, if the subproblem was solved.
    pub predicted_decrease: Option<f64>,
    /// Actual merit decrease `J_old - J_new`, if the candidate was evaluated.
    pub actual_decrease: Option<f64>,
    /// Infinity norm of the scaled step, if the subproblem was solved.
    pub step_norm_scaled: Option<f64>,
    /// Objective and largest violation at the candidate, if it was evaluated.
    pub candidate_objective: Option<f64>,
    pub candidate_max_violation: Option<f64>,
    /// Clarabel status, by name.
    pub solver_status: String,
    /// Clarabel interior-point iterations.
    pub solver_iterations: u32,
    /// Wall-clock time of the Clarabel solve, seconds.
    pub solve_time_s: f64,
    /// Problem evaluations spent in this iteration (candidate and derivatives).
    pub n_evaluations: usize,
    /// What else happened (failed evaluation, penalty raised, convergence...).
    pub event: Option<String>,
    /// The problem's verification of the candidate ([`ScpProblem::verify`]), if one was
    /// run (only for candidates that passed the ratio test).
    pub candidate_verification: Option<Verdict>,
    /// Whatever the caller's hook returned for this iteration.
    pub verification: Option<String>,
}

/// What the caller's hook sees after each iteration.
#[derive(Debug, Clone, Copy)]
pub struct IterateView<'a> {
    /// The record of the iteration just finished (without `verification`).
    pub record: &'a IterationRecord,
    /// The current iterate (after the decision).
    pub p: &'a [f64],
    /// The values at the current iterate.
    pub evaluation: &'a Evaluation,
}

/// Result of a run: the status, the final iterate (the accepted point of lowest merit at the
/// final penalty weight) and the log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScpOutcome {
    pub status: ScpStatus,
    /// Final iterate (unscaled).
    pub p: Vec<f64>,
    /// Names of the variables, in the order of `p`.
    pub variable_names: Vec<String>,
    /// Values at `p`.
    pub evaluation: Evaluation,
    /// Largest violation at `p`.
    pub max_violation: f64,
    /// Final penalty weight.
    pub penalty_weight: f64,
    /// One record per iteration.
    pub iterations: Vec<IterationRecord>,
    /// Total problem evaluations, including the start point.
    pub n_evaluations: usize,
    /// Total Clarabel solve time, seconds.
    pub solve_time_s: f64,
    /// Wall-clock time of the whole run, seconds.
    pub wall_time_s: f64,
    /// Whether `p` passed the problem's verification: the verdict of the check that ran on
    /// `p` itself (the start's, or the last accepted candidate's; `None`: no check ran on
    /// it, e.g. the problem has none).
    pub verified: Option<bool>,
    /// The verification of the start point, if the problem has one.
    pub start_verification: Option<Verdict>,
}

/// Minimises `problem` from `p0` (see the [module documentation](super)).
///
/// Bad input (settings, dimensions, bounds, a start point that violates a linear constraint
/// or cannot be evaluated) is an error; how the iteration ended is the outcome's status.
pub fn solve(problem: &dyn ScpProblem, p0: &[f64], settings: &ScpSettings) -> Result<ScpOutcome> {
    solve_with_hook(problem, p0, settings, &mut |_| None)
}

/// As [`solve`], calling `hook` after each iteration; what it returns is stored in the
/// record's `verification` field (e.g. a high-fidelity re-simulation of the iterate).
pub fn solve_with_hook(
    problem: &dyn ScpProblem,
    p0: &[f64],
    settings: &ScpSettings,
    hook: &mut dyn FnMut(&IterateView) -> Option<String>,
) -> Result<ScpOutcome> {
    let wall = Instant::now();
    settings.validate()?;
    let checked = check_problem(problem, p0, settings)?;
    let p = checked.start;
    let p_start = p.clone();
    let value = problem
        .evaluate(&p)
        .and_then(|e| e.check(problem).map(|_| e))
        .map_err(|e| ApsisError::Numerical(format!("scp: start point cannot be evaluated: {e}")))?;
    let start_verification = problem.verify(&p, &value).map(verdict_of);
    let mut run = Run {
        problem,
        settings,
        subproblem: Subproblem::new(
            problem.n_vars(),
            problem.n_equalities(),
            problem.n_inequalities(),
            &checked.scales,
            (&checked.lower, &checked.upper),
            &checked.linear,
            SolverLimits {
                max_iterations: settings.solver_max_iterations,
                time_limit_s: settings.solver_time_limit_s,
                proximal_weight: settings.proximal_weight,
            },
        )?
        .with_cones(&problem.cone_dimensions())?,
        scales: checked.scales,
        lower: checked.lower,
        upper: checked.upper,
        log: Vec::new(),
        n_evaluations: 1,
        solve_time_s: 0.0,
    };
    let status = match linearize(problem, &p, value.clone(), settings.parallel) {
        Ok(lin) => {
            run.n_evaluations += lin.n_evaluations;
            run.iterate(p, lin, hook)
        }
        Err(e) => Finish {
            status: ScpStatus::EvaluationFailure {
                message: e.to_string(),
            },
            p,
            value,
            penalty_weight: settings.penalty_weight,
        },
    };
    // Whether the returned point passed a check that ran on it: the start's, or that of the
    // last accepted candidate (the returned point unless the loop stayed at the start).
    let verified = returned_verdict(&run.log, &status.p, &p_start, start_verification.as_ref());
    Ok(ScpOutcome {
        verified,
        start_verification,
        status: status.status,
        max_violation: status.value.max_violation(),
        p: status.p,
        variable_names: problem.variable_names(),
        evaluation: status.value,
        penalty_weight: status.penalty_weight,
        iterations: run.log,
        n_evaluations: run.n_evaluations,
        solve_time_s: run.solve_time_s,
        wall_time_s: wall.elapsed().as_secs_f64(),
    })
}

/// The verdict on the point the run returns, `p`: the start's when `p` is the start, else
/// that of the last accepted candidate, which is `p` (`None`: no check ran on it).
fn returned_verdict(
    log: &[IterationRecord],
    p: &[f64],
    p_start: &[f64],
    start: Option<&Verdict>,
) -> Option<bool> {
    if p == p_start {
        return start.map(|v| v.passed);
    }
    log.iter()
        .rev()
        .find(|r| r.accepted)
        .and_then(|r| r.candidate_verification.as_ref())
        .map(|v| v.passed)
}

/// Validated, clipped problem data.
struct Checked {
    start: Vec<f64>,
    scales: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    linear: Vec<LinearConstraint>,
}

/// The context of every error of [`check_problem`].
const PROBLEM_CONTEXT: &str = "scp problem";

/// The problem's dimensions and data checked (the error names what is wrong), the start
/// projected onto the box.
fn check_problem(problem: &dyn ScpProblem, p0: &[f64], settings: &ScpSettings) -> Result<Checked> {
    let n = problem.n_vars();
    let names = problem.variable_names();
    if n == 0 {
        return Err(ApsisError::invalid(
            PROBLEM_CONTEXT,
            "n_vars",
            0,
            "must be >= 1",
        ));
    }
    if p0.len() != n {
        return Err(ApsisError::invalid(
            PROBLEM_CONTEXT,
            "start point length",
            p0.len(),
            format!("the problem has {n} variables"),
        ));
    }
    let scales = problem.scales();
    let steps = problem.fd_steps();
    let (lower, upper) = problem.bounds();
    for (field, v) in [
        ("scales", &scales),
        ("fd_steps", &steps),
        ("lower bounds", &lower),
        ("upper bounds", &upper),
    ] {
        if v.len() != n {
            return Err(ApsisError::invalid(
                PROBLEM_CONTEXT,
                format!("{field} length"),
                v.len(),
                format!("the problem has {n} variables"),
            ));
        }
    }
    check_variables(&names, p0, (&scales, &steps), (&lower, &upper))?;
    // The start is projected onto the box; the step then keeps it there exactly.
    let start: Vec<f64> = (0..n).map(|i| p0[i].clamp(lower[i], upper[i])).collect();
    let linear = problem.linear_constraints();
    check_linear(&linear, &start, n, settings)?;
    Ok(Checked {
        start,
        scales,
        lower,
        upper,
        linear,
    })
}

/// Each variable's data: scale and finite-difference step finite and positive, bounds
/// ordered (not NaN), start value finite; the error names the variable.
fn check_variables(
    names: &[String],
    p0: &[f64],
    (scales, steps): (&[f64], &[f64]),
    (lower, upper): (&[f64], &[f64]),
) -> Result<()> {
    let name = |i: usize| names.get(i).cloned().unwrap_or_else(|| format!("p[{i}]"));
    for i in 0..p0.len() {
        if !(scales[i].is_finite() && scales[i] > 0.0) {
            return Err(ApsisError::invalid(
                PROBLEM_CONTEXT,
                format!("scale of {}", name(i)),
                scales[i],
                "must be finite and > 0",
            ));
        }
        if !(steps[i].is_finite() && steps[i] > 0.0) {
            return Err(ApsisError::invalid(
                PROBLEM_CONTEXT,
                format!("finite-difference step of {}", name(i)),
                steps[i],
                "must be finite and > 0",
            ));
        }
        if lower[i].is_nan() || upper[i].is_nan() || lower[i] > upper[i] {
            return Err(ApsisError::invalid(
                PROBLEM_CONTEXT,
                format!("bounds of {}", name(i)),
                format!("[{}, {}]", lower[i], upper[i]),
                "need lower <= upper",
            ));
        }
        if !p0[i].is_finite() {
            return Err(ApsisError::invalid(
                PROBLEM_CONTEXT,
                format!("start value of {}", name(i)),
                p0[i],
                "must be finite",
            ));
        }
    }
    Ok(())
}

/// The exact linear constraints: indices below `n`, finite coefficients not all zero
/// and a finite bound, and met by the (projected) `start` to within
/// `tol_linear_start`, since every subproblem keeps `x = 0` feasible only then.
fn check_linear(
    linear: &[LinearConstraint],
    start: &[f64],
    n: usize,
    settings: &ScpSettings,
) -> Result<()> {
    for c in linear {
        let field = format!("linear constraint `{}`", c.name);
        let ok = c.coefficients.iter().all(|&(i, a)| i < n && a.is_finite())
            && c.upper.is_finite()
            && c.coefficients.iter().any(|&(_, a)| a != 0.0);
        if !ok {
            return Err(ApsisError::invalid(
                PROBLEM_CONTEXT,
                field,
                format!("{:?} <= {}", c.coefficients, c.upper),
                "needs indices < n_vars, finite coefficients (not all zero) and a finite bound",
            ));
        }
        // Every subproblem keeps x = 0 feasible only if the start meets the linear constraints.
        let excess = c.value(start) - c.upper;
        if excess > settings.tol_linear_start * c.upper.abs().max(1.0) {
            return Err(ApsisError::invalid(
                PROBLEM_CONTEXT,
                field,
                format!("a^T p = {} > {}", c.value(start), c.upper),
                "the start point must satisfy the exact linear constraints",
            ));
        }
    }
    Ok(())
}

/// State shared by the iterations of one run.
struct Run<'a> {
    problem: &'a dyn ScpProblem,
    settings: &'a ScpSettings,
    subproblem: Subproblem,
    scales: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    log: Vec<IterationRecord>,
    n_evaluations: usize,
    solve_time_s: f64,
}

/// Where the loop stopped.
struct Finish {
    status: ScpStatus,
    p: Vec<f64>,
    value: Evaluation,
    penalty_weight: f64,
}

/// The loop's moving parts: the iterate `p` and its linearisation, the trust radius, the
/// penalty weight `lambda` and the curvature model.
struct LoopState {
    p: Vec<f64>,
    lin: Linearization,
    radius: f64,
    lambda: f64,
    model: CurvatureModel,
    /// Secant updates since `lin`'s Jacobian was last computed (0: computed at `p`).
    updates: usize,
    /// Steps rejected in a row on the updated Jacobian.
    rejected_on_update: usize,
}

/// What one iteration tells the loop: go on, stop with a status, or return at once.
enum Next {
    Continue,
    Stop(ScpStatus),
    Return(Finish),
}

/// The subproblem's answer, as the loop uses it.
enum SubproblemStep {
    /// A usable scaled step and its multipliers.
    Step(Vec<f64>, Multipliers),
    /// The solver gave up or its reduced-accuracy answer failed the residual check
    /// (the residual).
    Unsolved(f64),
}

/// The iteration's record before anything is decided: the current iterate's values and
/// the subproblem's radius and weight, every outcome field empty.
fn blank_record(
    iteration: usize,
    lin: &Linearization,
    merit: f64,
    lambda: f64,
    radius: f64,
) -> IterationRecord {
    IterationRecord {
        iteration,
        objective: lin.value.objective,
        max_violation: lin.value.max_violation(),
        merit,
        penalty_weight: lambda,
        trust_radius: radius,
        accepted: false,
        decision: None,
        rho: None,
        rho_corrected: None,
        predicted_decrease: None,
        actual_decrease: None,
        step_norm_scaled: None,
        candidate_objective: None,
        candidate_max_violation: None,
        solver_status: String::new(),
        solver_iterations: 0,
        solve_time_s: 0.0,
        n_evaluations: 0,
        event: None,
        candidate_verification: None,
        verification: None,
    }
}

impl Run<'_> {
    /// The SCvx iterations from the linearised start `(p, lin)`.
    fn iterate(
        &mut self,
        p: Vec<f64>,
        lin: Linearization,
        hook: &mut dyn FnMut(&IterateView) -> Option<String>,
    ) -> Finish {
        let s = self.settings;
        let mut model = CurvatureModel::new(s.curvature);
        model.refresh(self.problem, &p, &self.scales);
        let mut st = LoopState {
            p,
            lin,
            radius: s.trust_radius_initial,
            lambda: s.penalty_weight,
            model,
            updates: 0,
            rejected_on_update: 0,
        };
        let mut status = ScpStatus::MaxIterations;
        for k in 1..=s.max_iterations {
            match self.iteration(k, &mut st, hook) {
                Next::Continue => {}
                Next::Stop(why) => {
                    status = why;
                    break;
                }
                Next::Return(finish) => return finish,
            }
        }
        Finish {
            status,
            p: st.p,
            value: st.lin.value,
            penalty_weight: st.lambda,
        }
    }

    /// One SCvx iteration: solve the subproblem, stop if stationary, judge the candidate
    /// (ratio test, second-order correction, verification), move or stay, resize the
    /// trust region.
    fn iteration(
        &mut self,
        k: usize,
        st: &mut LoopState,
        hook: &mut dyn FnMut(&IterateView) -> Option<String>,
    ) -> Next {
        let s = self.settings;
        let j_old = st.lin.value.merit(st.lambda);
        let data = SubproblemData {
            lin: &st.lin,
            p: &st.p,
            radius: st.radius,
            penalty_weight: st.lambda,
            curvature: st.model.matrix(),
        };
        let mut rec = blank_record(k, &st.lin, j_old, st.lambda, st.radius);
        let (x, z) = match self.solve_subproblem(&data, &mut rec) {
            Err(status) => {
                self.record(rec, &st.p, &st.lin.value, hook);
                return Next::Stop(status);
            }
            Ok(SubproblemStep::Unsolved(residual)) => {
                // The solver gave up (or its reduced-accuracy answer failed the residual
                // check): same linearisation, smaller trust region.
                rec.decision = Some(TrustDecision::RejectShrink);
                rec.event = Some(format!("subproblem not solved (residual {residual:.3e})"));
                st.radius = TrustDecision::RejectShrink.next_radius(st.radius, s);
                self.record(rec, &st.p, &st.lin.value, hook);
                if st.radius < s.trust_radius_min {
                    return Next::Stop(ScpStatus::TrustRegionCollapsed);
                }
                return Next::Continue;
            }
            Ok(SubproblemStep::Step(x, z)) => (x, z),
        };

        let predicted = j_old - self.subproblem.model_merit(&data, &x);
        let step_norm = x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        rec.predicted_decrease = Some(predicted);
        rec.step_norm_scaled = Some(step_norm);
        // Stationary: the model sees no decrease, or the best step is tiny and strictly
        // inside the trust region (so not merely cut short by it).
        let stationary = predicted <= s.tol_predicted_decrease * j_old.abs().max(1.0)
            || (step_norm <= s.tol_step && step_norm < 0.5 * st.radius);
        if stationary && st.updates > 0 {
            // Only a computed Jacobian may declare the point stationary.
            rec.event = Some("stationary on an updated Jacobian: Jacobian recomputed".into());
            return self.recompute(st, rec, hook);
        }
        if stationary {
            return self.at_stationary(rec, &st.p, &st.lin, &mut st.lambda, hook);
        }

        let (trial, decision, z) = self.judge_step(&data, &x, z, j_old, predicted, &mut rec);
        self.conclude(st, (trial, decision, z), rec, hook)
    }

    /// The end of an iteration whose candidate was judged (`trial`, its ratio-test
    /// `decision` and multipliers `z`): verified and linearised if it passed, moved to if
    /// the verification agrees, the trust radius resized, the record logged.
    fn conclude(
        &mut self,
        st: &mut LoopState,
        (trial, decision, z): (Trial, TrustDecision, Multipliers),
        mut rec: IterationRecord,
        hook: &mut dyn FnMut(&IterateView) -> Option<String>,
    ) -> Next {
        let s = self.settings;
        let mut decision = decision;
        if decision.accepted() {
            let (verdict, new_lin) = self.verify_and_linearize(st, &trial, decision, &mut rec);
            decision = verdict;
            if decision.accepted() {
                rec = match self.accept(st, trial, decision, z, new_lin, rec, hook) {
                    Ok(rec) => rec,
                    Err(finish) => return Next::Return(finish),
                };
            }
        }
        rec.accepted = decision.accepted();
        rec.decision = Some(decision);
        st.radius = decision.next_radius(st.radius, s);
        let current = st.lin.value.clone();
        self.fill_iterate(&mut rec, &current, st.lambda);
        st.rejected_on_update = if decision.accepted() || st.updates == 0 {
            0
        } else {
            st.rejected_on_update + 1
        };
        // A secant slope is the mean of the derivative over the step it came from, not the
        // derivative at its end: where the next, shorter steps fail on it twice in a row
        // (or the trust region would collapse on it), the Jacobian is computed anew.
        if st.rejected_on_update >= 2 || (st.radius < s.trust_radius_min && st.updates > 0) {
            st.radius = st.radius.max(s.trust_radius_min);
            let what = rec.event.take().map_or(String::new(), |e| format!("{e}; "));
            rec.event = Some(format!(
                "{what}steps failing on an updated Jacobian: recomputed"
            ));
            return self.recompute(st, rec, hook);
        }
        self.record(rec, &st.p, &current, hook);
        if st.radius < s.trust_radius_min {
            return Next::Stop(ScpStatus::TrustRegionCollapsed);
        }
        Next::Continue
    }

    /// The Jacobian at the current iterate computed anew (it was a secant update), the
    /// record logged with the evaluations spent; a failure ends the run at the iterate.
    fn recompute(
        &mut self,
        st: &mut LoopState,
        mut rec: IterationRecord,
        hook: &mut dyn FnMut(&IterateView) -> Option<String>,
    ) -> Next {
        match linearize(
            self.problem,
            &st.p,
            st.lin.value.clone(),
            self.settings.parallel,
        ) {
            Ok(lin) => {
                rec.n_evaluations += lin.n_evaluations;
                self.n_evaluations += lin.n_evaluations;
                st.lin = lin;
                st.updates = 0;
                st.rejected_on_update = 0;
                let current = st.lin.value.clone();
                self.record(rec, &st.p, &current, hook);
                if st.radius < self.settings.trust_radius_min {
                    return Next::Stop(ScpStatus::TrustRegionCollapsed);
                }
                Next::Continue
            }
            Err(e) => {
                let value = st.lin.value.clone();
                self.record(rec, &st.p, &value, hook);
                Next::Return(Finish {
                    status: ScpStatus::EvaluationFailure {
                        message: e.to_string(),
                    },
                    p: st.p.clone(),
                    value,
                    penalty_weight: st.lambda,
                })
            }
        }
    }

    /// Solves the subproblem and logs the solver's status, iterations and time; a solver
    /// that cannot be set up, or a subproblem with slacks found infeasible or unbounded
    /// (a modelling error), ends the run with that status.
    fn solve_subproblem(
        &mut self,
        data: &SubproblemData,
        rec: &mut IterationRecord,
    ) -> std::result::Result<SubproblemStep, ScpStatus> {
        let sol = match self
            .subproblem
            .solve(data, self.settings.almost_solved_max_residual)
        {
            Ok(sol) => sol,
            Err(e) => {
                rec.solver_status = "SetupFailed".into();
                return Err(ScpStatus::SolverFailure {
                    solver_status: rec.solver_status.clone(),
                    message: e.to_string(),
                });
            }
        };
        self.solve_time_s += sol.solve_time_s;
        rec.solver_status = format!("{:?}", sol.status);
        rec.solver_iterations = sol.iterations;
        rec.solve_time_s = sol.solve_time_s;
        match sol.class {
            StatusClass::ModellingError => Err(ScpStatus::SolverFailure {
                solver_status: rec.solver_status.clone(),
                message: "the subproblem with slacks cannot be infeasible or unbounded: \
                          check the problem's bounds, linear constraints and Hessian"
                    .into(),
            }),
            StatusClass::Retry => Ok(SubproblemStep::Unsolved(sol.residual)),
            StatusClass::Solved | StatusClass::AlmostSolved => Ok(SubproblemStep::Step(
                sol.step_scaled,
                (sol.z_equalities, sol.z_inequalities),
            )),
        }
    }

    /// At a stationary point of the model: converged if feasible; else the penalty weight
    /// raised (an exact penalty needs `lambda` above the multipliers) while it may grow,
    /// and infeasible at the largest weight.
    fn at_stationary(
        &mut self,
        mut rec: IterationRecord,
        p: &[f64],
        lin: &Linearization,
        lambda: &mut f64,
        hook: &mut dyn FnMut(&IterateView) -> Option<String>,
    ) -> Next {
        let s = self.settings;
        let violation = lin.value.max_violation();
        if violation <= s.tol_feasibility {
            rec.event = Some("converged".into());
            self.record(rec, p, &lin.value, hook);
            return Next::Stop(ScpStatus::Converged);
        }
        if *lambda < s.penalty_max {
            // An exact penalty needs lambda above the multipliers; raise it and go on.
            *lambda = (*lambda * s.penalty_growth).min(s.penalty_max);
            rec.penalty_weight = *lambda;
            rec.merit = lin.value.merit(*lambda);
            rec.event = Some(format!(
                "stationary with violation {violation:.3e}: penalty weight raised to {:.3e}",
                *lambda
            ));
            self.record(rec, p, &lin.value, hook);
            return Next::Continue;
        }
        let (which, violation) = lin.value.worst_violation().expect("violation > 0");
        let status = ScpStatus::Infeasible {
            constraint: constraint_name(self.problem, which),
            violation,
        };
        rec.event = Some("stationary and infeasible at the largest penalty weight".into());
        self.record(rec, p, &lin.value, hook);
        Next::Stop(status)
    }

    /// The candidate `p + S x` evaluated and judged: the ratio test, once more with the
    /// second-order correction if it failed, then the problem's verification of a
    /// candidate that passed. Returns the trial kept, its decision and its multipliers.
    fn judge_step(
        &mut self,
        data: &SubproblemData,
        x: &[f64],
        z: Multipliers,
        j_old: f64,
        predicted: f64,
        rec: &mut IterationRecord,
    ) -> (Trial, TrustDecision, Multipliers) {
        let (s, lambda) = (self.settings, data.penalty_weight);
        let mut z = z;
        let mut trial = self.try_step(data.p, x);
        rec.n_evaluations += 1;
        rec.rho = trial.rho(j_old, predicted, lambda);
        let mut decision = trial.decision(j_old, predicted, lambda, s);
        // Second-order correction (Fletcher's Sl1QP; Nocedal & Wright Algorithm 18.4): a
        // step spoiled by the curvature of the constraints (the Maratos effect, strong
        // when lambda is large) is corrected once with the residuals at the candidate.
        if s.second_order_correction && !decision.accepted() {
            if let Some(value) = &trial.value {
                if let Some((x_c, z_c)) = self.correction(data, x, value) {
                    let corrected = self.try_step(data.p, &x_c);
                    rec.n_evaluations += 1;
                    rec.rho_corrected = corrected.rho(j_old, predicted, lambda);
                    let d = corrected.decision(j_old, predicted, lambda, s);
                    rec.event = Some(format!(
                        "second-order correction {}",
                        if d.accepted() { "accepted" } else { "rejected" }
                    ));
                    if d.accepted() {
                        (trial, decision, z) = (corrected, d, z_c);
                    }
                }
            }
        }
        if let Err(e) = &trial.failure {
            rec.event = Some(format!("candidate evaluation failed: {e}"));
        }
        if let Some(value) = &trial.value {
            rec.actual_decrease = Some(j_old - value.merit(lambda));
            rec.candidate_objective = Some(value.objective);
            rec.candidate_max_violation = Some(value.max_violation());
        }
        (trial, decision, z)
    }

    /// A candidate that passed the ratio test: the problem's independent verification
    /// (which has the last word) and, beside it on the other core, the linearisation at
    /// the candidate (a secant update while [`ScpSettings::jacobian_updates`] allows,
    /// else computed), which a failed verdict discards (its evaluations are counted). A
    /// failed verdict turns the decision into a rejection (shrink); the verdict is logged.
    fn verify_and_linearize(
        &mut self,
        st: &LoopState,
        trial: &Trial,
        decision: TrustDecision,
        rec: &mut IterationRecord,
    ) -> (TrustDecision, Result<(Linearization, bool)>) {
        let (problem, s, scales) = (self.problem, self.settings, &self.scales);
        let value = trial.value.as_ref().expect("accepted");
        let candidate = &trial.candidate;
        let linearize_there = || {
            let secant = (st.updates < s.jacobian_updates)
                .then(|| secant_update(problem, &st.lin, (&st.p, candidate), value.clone(), scales))
                .flatten();
            let updated = secant.is_some();
            let lin =
                secant.unwrap_or_else(|| linearize(problem, candidate, value.clone(), s.parallel));
            lin.map(|l| (l, updated))
        };
        let (verdict, new_lin) = rayon::join(|| problem.verify(candidate, value), linearize_there);
        let spent = new_lin.as_ref().map_or(0, |l| l.0.n_evaluations);
        rec.n_evaluations += spent;
        self.n_evaluations += spent;
        let mut decision = decision;
        if let Some(v) = verdict {
            let v = verdict_of(v);
            if !v.passed {
                decision = TrustDecision::RejectShrink;
                rec.event = Some(format!(
                    "candidate failed verification: {}",
                    v.failure.as_deref().unwrap_or("no reason given")
                ));
            }
            rec.candidate_verification = Some(v);
        }
        (decision, new_lin)
    }

    /// Moves to an accepted candidate linearised there (`new_lin`, and whether by a secant
    /// update), teaches the curvature model the
    /// step and refreshes it. If the derivatives there cannot be evaluated, the run ends
    /// at the candidate (a valid, better point) with that failure: the record is logged
    /// and the run's end returned as the error.
    fn accept(
        &mut self,
        st: &mut LoopState,
        trial: Trial,
        decision: TrustDecision,
        z: Multipliers,
        new_lin: Result<(Linearization, bool)>,
        mut rec: IterationRecord,
        hook: &mut dyn FnMut(&IterateView) -> Option<String>,
    ) -> std::result::Result<IterationRecord, Finish> {
        let (candidate, value) = (trial.candidate, trial.value.expect("accepted"));
        match new_lin {
            Ok((new_lin, updated)) => {
                st.updates = if updated { st.updates + 1 } else { 0 };
                st.model.learn(
                    (&st.p, &st.lin),
                    (&candidate, &new_lin),
                    (&z.0, &z.1),
                    &self.scales,
                );
                st.p = candidate;
                st.lin = new_lin;
                st.model.refresh(self.problem, &st.p, &self.scales);
                Ok(rec)
            }
            Err(e) => {
                // The candidate is a valid, better point; keep it.
                rec.accepted = true;
                rec.decision = Some(decision);
                let status = ScpStatus::EvaluationFailure {
                    message: e.to_string(),
                };
                self.fill_iterate(&mut rec, &value, st.lambda);
                self.record(rec, &candidate, &value, hook);
                Err(Finish {
                    status,
                    p: candidate,
                    value,
                    penalty_weight: st.lambda,
                })
            }
        }
    }

    /// Evaluates the point `p + S x` (clipped to the box).
    fn try_step(&mut self, p: &[f64], x: &[f64]) -> Trial {
        let candidate: Vec<f64> = (0..p.len())
            .map(|i| (p[i] + self.scales[i] * x[i]).clamp(self.lower[i], self.upper[i]))
            .collect();
        self.n_evaluations += 1;
        let result = self
            .problem
            .evaluate(&candidate)
            .and_then(|e| e.check(self.problem).map(|_| e));
        match result {
            Ok(value) => Trial {
                candidate,
                value: Some(value),
                failure: Ok(()),
            },
            Err(e) => Trial {
                candidate,
                value: None,
                failure: Err(e.to_string()),
            },
        }
    }

    /// The second-order correction: the subproblem re-solved with the constant terms
    /// `h(p + dp) - H dp` and `g(p + dp) - G dp`, so that its linearised constraints are
    /// exact at the first candidate. Returns the corrected step and its multipliers.
    fn correction(
        &mut self,
        data: &SubproblemData,
        x: &[f64],
        at_candidate: &Evaluation,
    ) -> Option<(Vec<f64>, Multipliers)> {
        let lin = data.lin;
        let dp = DVector::from_fn(x.len(), |j, _| x[j] * self.scales[j]);
        let he = &lin.jac_equalities * &dp;
        let gi = &lin.jac_inequalities * &dp;
        let mut shifted = lin.clone();
        for (r, h) in shifted.value.equalities.iter_mut().enumerate() {
            *h = at_candidate.equalities[r] - he[r];
        }
        for (r, g) in shifted.value.inequalities.iter_mut().enumerate() {
            *g = at_candidate.inequalities[r] - gi[r];
        }
        let data = SubproblemData {
            lin: &shifted,
            ..*data
        };
        let sol = self
            .subproblem
            .solve(&data, self.settings.almost_solved_max_residual)
            .ok()?;
        self.solve_time_s += sol.solve_time_s;
        matches!(sol.class, StatusClass::Solved | StatusClass::AlmostSolved)
            .then_some((sol.step_scaled, (sol.z_equalities, sol.z_inequalities)))
    }

    /// Fills the record's description of the current iterate.
    fn fill_iterate(&self, rec: &mut IterationRecord, value: &Evaluation, lambda: f64) {
        rec.objective = value.objective;
        rec.max_violation = value.max_violation();
        rec.merit = value.merit(lambda);
    }

    /// Calls the hook and appends the record to the log.
    fn record(
        &mut self,
        mut rec: IterationRecord,
        p: &[f64],
        value: &Evaluation,
        hook: &mut dyn FnMut(&IterateView) -> Option<String>,
    ) {
        rec.verification = hook(&IterateView {
            record: &rec,
            p,
            evaluation: value,
        });
        self.log.push(rec);
    }
}

/// A verification that could not be run is a failed one.
fn verdict_of(v: Result<Verdict>) -> Verdict {
    v.unwrap_or_else(|e| Verdict {
        passed: false,
        failure: Some(format!("verification could not be run: {e}")),
        record: String::new(),
    })
}

/// Multipliers `(z_e, z_i)` of a subproblem's linearised equalities and inequalities.
type Multipliers = (Vec<f64>, Vec<f64>);

/// An evaluated candidate.
struct Trial {
    candidate: Vec<f64>,
    value: Option<Evaluation>,
    failure: std::result::Result<(), String>,
}

impl Trial {
    /// `rho = (J_old - J_new) / (J_old - L)`, if the candidate could be evaluated.
    fn rho(&self, j_old: f64, predicted: f64, lambda: f64) -> Option<f64> {
        self.value
            .as_ref()
            .map(|v| (j_old - v.merit(lambda)) / predicted)
    }

    /// The trust-region decision; a failed evaluation is a rejection.
    fn decision(&self, j_old: f64, predicted: f64, lambda: f64, s: &ScpSettings) -> TrustDecision {
        self.rho(j_old, predicted, lambda)
            .map_or(TrustDecision::RejectShrink, |rho| {
                TrustDecision::from_rho(rho, s)
            })
    }
}

/// The curvature term `B` of the subproblem model, in scaled variables.
struct CurvatureModel {
    kind: Curvature,
    bfgs: DampedBfgs,
    objective: Option<DMatrix<f64>>,
}

impl CurvatureModel {
    fn new(kind: Curvature) -> Self {
        Self {
            kind,
            bfgs: DampedBfgs::default(),
            objective: None,
        }
    }

    fn matrix(&self) -> Option<&DMatrix<f64>> {
        match self.kind {
            Curvature::Linear => None,
            Curvature::ObjectiveHessian => self.objective.as_ref(),
            Curvature::DampedBfgs => self.bfgs.matrix(),
        }
    }

    /// At a new iterate: the problem's objective Hessian, scaled `S Hess S`, if in use.
    fn refresh(&mut self, problem: &dyn ScpProblem, p: &[f64], scales: &[f64]) {
        if self.kind != Curvature::ObjectiveHessian {
            return;
        }
        let n = scales.len();
        self.objective = problem.objective_hessian(p).and_then(|h| {
            let ok = h.shape() == (n, n) && h.iter().all(|v| v.is_finite());
            ok.then(|| DMatrix::from_fn(n, n, |i, j| scales[i] * h[(i, j)] * scales[j]))
        });
    }

    /// After an accepted step from `old` to `new`, with the subproblem's multipliers `z`.
    fn learn(
        &mut self,
        (p_old, lin_old): (&[f64], &Linearization),
        (p_new, lin_new): (&[f64], &Linearization),
        (z_e, z_i): (&[f64], &[f64]),
        scales: &[f64],
    ) {
        if self.kind != Curvature::DampedBfgs {
            return;
        }
        // The step actually taken (after clipping to the box), in scaled units.
        let step = DVector::from_fn(scales.len(), |j, _| (p_new[j] - p_old[j]) / scales[j]);
        let y = lagrangian_gradient_scaled(lin_new, z_e, z_i, scales)
            - lagrangian_gradient_scaled(lin_old, z_e, z_i, scales);
        self.bfgs.update(&step, &y);
    }
}

#[cfg(test)]
mod tests {
    //! The loop on toy programs whose optima, traces and counts follow in closed form from
    //! the rules of the module documentation and of [`super::super::trust`] (radius halved
    //! on rejection, doubled on `rho >= 0.7` up to `trust_radius_max`; `rho` = actual /
    //! predicted decrease; an evaluation costs one, a finite-difference Jacobian `2n`).
    use super::*;
    use crate::scp::{Curvature, Jacobian};

    type EvalFn = fn(&[f64]) -> Result<Evaluation>;
    type VerifyFn = fn(&[f64]) -> Option<Result<Verdict>>;

    /// A problem assembled from plain functions.
    struct Toy {
        n: usize,
        m_e: usize,
        m_i: usize,
        eval: EvalFn,
        scales: Vec<f64>,
        steps: Option<Vec<f64>>,
        lower: Vec<f64>,
        upper: Vec<f64>,
        linear: Vec<LinearConstraint>,
        verify: Option<VerifyFn>,
        hessian: Option<fn(&[f64]) -> DMatrix<f64>>,
        jacobian: Option<fn(&[f64]) -> Jacobian>,
        equality_names: Option<Vec<String>>,
    }

    impl Toy {
        fn new(n: usize, m_e: usize, m_i: usize, eval: EvalFn) -> Self {
            Self {
                n,
                m_e,
                m_i,
                eval,
                scales: vec![1.0; n],
                steps: None,
                lower: vec![-10.0; n],
                upper: vec![10.0; n],
                linear: Vec::new(),
                verify: None,
                hessian: None,
                jacobian: None,
                equality_names: None,
            }
        }
    }

    impl ScpProblem for Toy {
        fn n_vars(&self) -> usize {
            self.n
        }
        fn n_equalities(&self) -> usize {
            self.m_e
        }
        fn n_inequalities(&self) -> usize {
            self.m_i
        }
        fn evaluate(&self, p: &[f64]) -> Result<Evaluation> {
            (self.eval)(p)
        }
        fn scales(&self) -> Vec<f64> {
            self.scales.clone()
        }
        fn fd_steps(&self) -> Vec<f64> {
            self.steps
                .clone()
                .unwrap_or_else(|| self.scales.iter().map(|s| 1e-5 * s).collect())
        }
        fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (self.lower.clone(), self.upper.clone())
        }
        fn linear_constraints(&self) -> Vec<LinearConstraint> {
            self.linear.clone()
        }
        fn equality_names(&self) -> Vec<String> {
            self.equality_names
                .clone()
                .unwrap_or_else(|| (0..self.m_e).map(|i| format!("h[{i}]")).collect())
        }
        fn verify(&self, p: &[f64], _value: &Evaluation) -> Option<Result<Verdict>> {
            self.verify.and_then(|v| v(p))
        }
        fn objective_hessian(&self, p: &[f64]) -> Option<DMatrix<f64>> {
            self.hessian.map(|h| h(p))
        }
        fn jacobian(&self, p: &[f64], _evaluation: &Evaluation) -> Option<Result<Jacobian>> {
            self.jacobian.map(|j| Ok(j(p)))
        }
    }

    fn ev(objective: f64, equalities: Vec<f64>, inequalities: Vec<f64>) -> Result<Evaluation> {
        Ok(Evaluation {
            objective,
            equalities,
            inequalities,
        })
    }

    fn serial() -> ScpSettings {
        ScpSettings {
            parallel: false,
            ..ScpSettings::default()
        }
    }

    fn verdict(passed: bool) -> Option<Result<Verdict>> {
        Some(Ok(Verdict {
            passed,
            failure: (!passed).then(|| "refused".to_string()),
            record: String::new(),
        }))
    }

    /// The iteration log, for failure messages.
    fn trace(o: &ScpOutcome) -> String {
        o.iterations
            .iter()
            .map(|r| {
                format!(
                    "{} r {:e} acc {} {:?} rho {:?}/{:?} pred {:?} act {:?} step {:?} f {} n {} {} {:?}",
                    r.iteration,
                    r.trust_radius,
                    r.accepted,
                    r.decision,
                    r.rho,
                    r.rho_corrected,
                    r.predicted_decrease,
                    r.actual_decrease,
                    r.step_norm_scaled,
                    r.objective,
                    r.n_evaluations,
                    r.solver_status,
                    r.event
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    /// Clarabel's default tolerances (1e-8 feasibility and gap) bound the error of a step.
    const TOL_STEP: f64 = 1e-6;

    /// `min x` over `[-20, 20]` with scale 2 from 0: the linear model is exact, so every
    /// step has `rho = 1`, goes to the trust boundary (`dp = 2 r`) and doubles the radius,
    /// capped at 4: x = -2, -6, -14, then the bound -20, then a stationary iteration.
    #[test]
    fn linear_objective_doubles_the_radius_to_the_cap_and_stops_on_the_bound() {
        let mut problem = Toy::new(1, 0, 0, |p| ev(p[0], vec![], vec![]));
        problem.scales = vec![2.0];
        problem.lower = vec![-20.0];
        problem.upper = vec![20.0];
        let mut seen = Vec::new();
        let o = solve_with_hook(&problem, &[0.0], &serial(), &mut |view| {
            seen.push((view.record.iteration, view.p[0], view.evaluation.objective));
            Some(format!("hook {}", view.record.iteration))
        })
        .unwrap();
        assert_eq!(o.status, ScpStatus::Converged, "{}", trace(&o));
        assert_eq!(o.iterations.len(), 5, "{}", trace(&o));
        let radii: Vec<f64> = o.iterations.iter().map(|r| r.trust_radius).collect();
        assert_eq!(radii, [1.0, 2.0, 4.0, 4.0, 4.0]);
        let x = [-2.0, -6.0, -14.0, -20.0, -20.0];
        let predicted = [2.0, 4.0, 8.0, 6.0];
        for (k, r) in o.iterations.iter().enumerate() {
            assert_eq!(r.iteration, k + 1);
            assert!((r.objective - x[k]).abs() < TOL_STEP, "{}", trace(&o));
            assert_eq!(r.merit, r.objective, "no constraint: J = f");
            assert_eq!(r.max_violation, 0.0);
            assert_eq!(r.penalty_weight, 100.0);
            assert_eq!(r.verification.as_deref(), Some(&*format!("hook {}", k + 1)));
            assert_eq!(seen[k].0, k + 1);
            assert!((seen[k].1 - x[k]).abs() < TOL_STEP && seen[k].2 == r.objective);
            assert!(r.solver_status == "Solved", "{}", r.solver_status);
            assert!(r.solver_iterations > 0);
            if k < 4 {
                assert!(r.accepted);
                assert_eq!(r.decision, Some(TrustDecision::AcceptGrow));
                let pred = r.predicted_decrease.unwrap();
                assert!((pred - predicted[k]).abs() < TOL_STEP, "{}", trace(&o));
                assert!((r.actual_decrease.unwrap() - pred).abs() < TOL_STEP);
                assert!((r.rho.unwrap() - 1.0).abs() < 1e-6);
                assert!((r.step_norm_scaled.unwrap() - predicted[k] / 2.0).abs() < TOL_STEP);
                assert!((r.candidate_objective.unwrap() - x[k]).abs() < TOL_STEP);
                assert_eq!(r.candidate_max_violation, Some(0.0));
                // One candidate and a two-point difference at the new iterate.
                assert_eq!(r.n_evaluations, 3);
                assert_eq!(r.event, None);
            } else {
                assert!(!r.accepted);
                assert_eq!(r.decision, None);
                assert_eq!(r.rho, None);
                assert_eq!(r.n_evaluations, 0);
                assert_eq!(r.event.as_deref(), Some("converged"));
            }
        }
        assert!((o.p[0] + 20.0).abs() < TOL_STEP);
        assert_eq!(o.evaluation.objective, o.p[0]);
        assert_eq!(o.max_violation, 0.0);
        assert_eq!(o.penalty_weight, 100.0);
        // The start, its derivatives (2) and four accepted steps of 3.
        assert_eq!(o.n_evaluations, 15);
        assert_eq!(o.variable_names, ["p[0]"]);
        assert_eq!(o.verified, None, "the problem has no verification");
        assert_eq!(o.start_verification, None);
        assert!(o.solve_time_s > 0.0 && o.wall_time_s >= o.solve_time_s);
        let summed: f64 = o.iterations.iter().map(|r| r.solve_time_s).sum();
        assert!((o.solve_time_s - summed).abs() < 1e-12);
    }

    /// Projection of (1, 2) onto x + y = 1 is (0, 1), f* = 2 (multiplier 2 < lambda). With
    /// the exact objective Hessian (scaled S H S) and an exact Jacobian the subproblem is
    /// the problem itself: one accepted step with rho = 1, then a stationary iteration, and
    /// no evaluation beyond the start and the candidate.
    #[test]
    fn quadratic_with_linear_equality_takes_one_newton_step() {
        let mut problem = Toy::new(2, 1, 0, |p| {
            ev(
                (p[0] - 1.0).powi(2) + (p[1] - 2.0).powi(2),
                vec![p[0] + p[1] - 1.0],
                vec![],
            )
        });
        problem.scales = vec![2.0, 1.0];
        problem.hessian = Some(|_| DMatrix::from_diagonal_element(2, 2, 2.0));
        problem.jacobian = Some(|p| Jacobian {
            objective: vec![2.0 * (p[0] - 1.0), 2.0 * (p[1] - 2.0)],
            equalities: DMatrix::from_row_slice(1, 2, &[1.0, 1.0]),
            inequalities: DMatrix::zeros(0, 2),
        });
        let settings = ScpSettings {
            curvature: Curvature::ObjectiveHessian,
            ..serial()
        };
        let o = solve(&problem, &[0.5, 0.5], &settings).unwrap();
        assert_eq!(o.status, ScpStatus::Converged, "{}", trace(&o));
        assert_eq!(o.iterations.len(), 2, "{}", trace(&o));
        let r = &o.iterations[0];
        assert!(
            r.accepted && (r.rho.unwrap() - 1.0).abs() < 1e-6,
            "{}",
            trace(&o)
        );
        // f(0.5, 0.5) - f* = 2.5 - 2.
        assert!((r.predicted_decrease.unwrap() - 0.5).abs() < TOL_STEP);
        // dp = (-0.5, 0.5) is (-0.25, 0.5) in scaled units.
        assert!((r.step_norm_scaled.unwrap() - 0.5).abs() < TOL_STEP);
        assert!(
            (o.p[0]).abs() < TOL_STEP && (o.p[1] - 1.0).abs() < TOL_STEP,
            "{:?}",
            o.p
        );
        assert!((o.evaluation.objective - 2.0).abs() < TOL_STEP);
        assert_eq!(o.n_evaluations, 2, "exact Jacobian: start + candidate");
        assert_eq!((r.n_evaluations, o.iterations[1].n_evaluations), (1, 0));
    }

    /// The same quadratic by finite differences and the damped BFGS model on a 1-D
    /// `min (x - 2.5)^2` with scale 2 from 0: the first (linear) step goes to x = 2 (rho =
    /// (6.25 - 0.25) / 10 = 0.6, radius kept); the first BFGS matrix `y^T y / s^T y` is
    /// then the exact curvature (N&W eq. 6.20), so the second step is Newton's, to 2.5.
    #[test]
    fn damped_bfgs_learns_the_exact_curvature_of_a_1d_quadratic() {
        let mut problem = Toy::new(1, 0, 0, |p| ev((p[0] - 2.5).powi(2), vec![], vec![]));
        problem.scales = vec![2.0];
        let o = solve(&problem, &[0.0], &serial()).unwrap();
        assert_eq!(o.status, ScpStatus::Converged, "{}", trace(&o));
        assert_eq!(o.iterations.len(), 3, "{}", trace(&o));
        let r = &o.iterations;
        assert!((r[0].rho.unwrap() - 0.6).abs() < 1e-6, "{}", trace(&o));
        assert_eq!(r[0].decision, Some(TrustDecision::Accept));
        assert_eq!(r[1].trust_radius, 1.0);
        // Newton's step: predicted = actual = f(2) - f(2.5) = 0.25, dp = 0.5 (0.25 scaled).
        assert!(
            (r[1].predicted_decrease.unwrap() - 0.25).abs() < 1e-5,
            "{}",
            trace(&o)
        );
        assert!((r[1].step_norm_scaled.unwrap() - 0.25).abs() < 1e-5);
        assert!((r[1].rho.unwrap() - 1.0).abs() < 1e-4);
        assert!((o.p[0] - 2.5).abs() < 1e-5, "{:?}", o.p);
        // Finite differences: 1 + 2 at the start, 1 + 2 per accepted step.
        assert_eq!(o.n_evaluations, 9);
    }

    /// `min x + y` on the circle `x^2 + y^2 = 1`: `(-1, -1) / sqrt 2`, f* = -sqrt 2.
    #[test]
    fn circle_constraint_reaches_minus_sqrt_two() {
        let problem = Toy::new(2, 1, 0, |p| {
            ev(p[0] + p[1], vec![p[0] * p[0] + p[1] * p[1] - 1.0], vec![])
        });
        let o = solve(&problem, &[1.0, 0.0], &serial()).unwrap();
        assert_eq!(o.status, ScpStatus::Converged, "{}", trace(&o));
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!(
            (o.p[0] + s).abs() < 1e-4 && (o.p[1] + s).abs() < 1e-4,
            "{:?}",
            o.p
        );
        assert!((o.evaluation.objective + 2f64.sqrt()).abs() < 1e-4);
        assert!(o.max_violation <= 1e-6);
        // The parallel differences give the same bits.
        let par = solve(&problem, &[1.0, 0.0], &ScpSettings::default()).unwrap();
        assert_eq!(par.p, o.p);
        assert_eq!(par.iterations.len(), o.iterations.len());
        check_trace_rules(&o, &serial());
    }

    /// Rosenbrock `(1 - x)^2 + 100 (y - x^2)^2` with the bound `x <= 0.5`: along `y = x^2`
    /// the objective falls with x (`df/dx = -2 (1 - x) = -1` at 0.5), so the optimum is the
    /// bound, `(0.5, 0.25)`, f* = 0.25.
    #[test]
    fn rosenbrock_with_an_active_bound() {
        let mut problem = Toy::new(2, 0, 0, |p| {
            ev(
                (1.0 - p[0]).powi(2) + 100.0 * (p[1] - p[0] * p[0]).powi(2),
                vec![],
                vec![],
            )
        });
        problem.lower = vec![-2.0, -2.0];
        problem.upper = vec![0.5, 2.0];
        let o = solve(&problem, &[-1.2, 1.0], &serial()).unwrap();
        assert_eq!(o.status, ScpStatus::Converged, "{}", trace(&o));
        assert!(
            (o.p[0] - 0.5).abs() < 1e-6 && (o.p[1] - 0.25).abs() < 1e-4,
            "{:?}",
            o.p
        );
        assert!((o.evaluation.objective - 0.25).abs() < 1e-6);
        check_trace_rules(&o, &serial());
    }

    /// The rules every record obeys, from the module and trust-region documentation.
    fn check_trace_rules(o: &ScpOutcome, s: &ScpSettings) {
        for (k, r) in o.iterations.iter().enumerate() {
            if let (Some(rho), Some(pred), Some(act)) =
                (r.rho, r.predicted_decrease, r.actual_decrease)
            {
                // The kept trial's ratio is actual / predicted.
                let kept = if r.rho_corrected.is_some() && r.accepted {
                    r.rho_corrected.unwrap()
                } else {
                    rho
                };
                assert!(
                    (kept - act / pred).abs() < 1e-9 * kept.abs().max(1.0),
                    "{r:?}"
                );
            }
            if r.rho_corrected.is_some() {
                assert!(
                    r.rho.unwrap() < s.rho_reject,
                    "correction only after rejection"
                );
            }
            if let Some(d) = r.decision {
                assert_eq!(r.accepted, d.accepted());
                if let Some(next) = o.iterations.get(k + 1) {
                    assert_eq!(next.trust_radius, d.next_radius(r.trust_radius, s), "{r:?}");
                }
            }
        }
    }

    /// With a linear model and a large penalty weight the tangent step off the circle is
    /// rejected (Maratos) and the second-order correction is tried: two candidates in
    /// that iteration, and when the correction is accepted its ratio is the kept one.
    #[test]
    fn second_order_correction_after_a_rejected_step() {
        let mut problem = Toy::new(2, 1, 0, |p| {
            ev(p[0] + p[1], vec![p[0] * p[0] + p[1] * p[1] - 1.0], vec![])
        });
        problem.scales = vec![0.5, 0.5];
        let s = ScpSettings {
            curvature: Curvature::Linear,
            ..serial()
        };
        let o = solve(&problem, &[1.0, 0.0], &s).unwrap();
        check_trace_rules(&o, &s);
        assert_eq!(o.status, ScpStatus::Converged, "{}", trace(&o));
        assert!((o.evaluation.objective + 2f64.sqrt()).abs() < 1e-6);
        // The corrections' solves count in the run's solver time, not in a record's.
        let summed: f64 = o.iterations.iter().map(|r| r.solve_time_s).sum();
        assert!(o.solve_time_s > summed, "{} vs {summed}", o.solve_time_s);
        let corrected: Vec<_> = o
            .iterations
            .iter()
            .filter(|r| r.rho_corrected.is_some())
            .collect();
        assert!(!corrected.is_empty(), "{}", trace(&o));
        // The correction exists to rescue such steps: here it does, at least once.
        assert!(corrected.iter().any(|r| r.accepted), "{}", trace(&o));
        for r in &corrected {
            let accepted = TrustDecision::from_rho(r.rho_corrected.unwrap(), &s).accepted();
            let word = if accepted { "accepted" } else { "rejected" };
            assert_eq!(
                r.event.as_deref(),
                Some(&*format!("second-order correction {word}"))
            );
            assert_eq!(r.accepted, accepted);
            assert_eq!(r.n_evaluations, 2 + 4 * usize::from(accepted));
        }
        // Without the correction no record has a second ratio.
        let plain = ScpSettings {
            second_order_correction: false,
            ..s
        };
        let o = solve(&problem, &[1.0, 0.0], &plain).unwrap();
        assert!(o.iterations.iter().all(|r| r.rho_corrected.is_none()));
        check_trace_rules(&o, &plain);
    }

    /// Two equalities `x = 1` and `x = -1` cannot both hold; `|x - 1| + |x + 1| = 2` is flat
    /// on [-1, 1], so from 0 every iteration is stationary with violation 1: the weight is
    /// raised 100 -> 1e3 -> ... -> 1e6 (four times), then the first of the two equal
    /// violations is named.
    #[test]
    fn inconsistent_pair_is_infeasible_at_the_largest_weight() {
        let mut problem = Toy::new(1, 2, 0, |p| ev(0.0, vec![p[0] - 1.0, p[0] + 1.0], vec![]));
        problem.equality_names = Some(vec!["x = 1".into(), "x = -1".into()]);
        let o = solve(&problem, &[0.0], &serial()).unwrap();
        assert_eq!(
            o.status,
            ScpStatus::Infeasible {
                constraint: "x = 1".into(),
                violation: 1.0
            },
            "{}",
            trace(&o)
        );
        assert_eq!(o.iterations.len(), 5, "{}", trace(&o));
        let weights = [1e3, 1e4, 1e5, 1e6, 1e6];
        for (r, w) in o.iterations.iter().zip(weights) {
            assert!((r.penalty_weight - w).abs() < 1e-9 * w, "{}", trace(&o));
            assert!((r.merit - 2.0 * w).abs() < 1e-9 * w, "J = lambda (1 + 1)");
            assert_eq!(r.trust_radius, 1.0, "stationary iterations keep the radius");
            assert!(!r.accepted);
        }
        assert_eq!(
            o.iterations[0].event.as_deref(),
            Some("stationary with violation 1.000e0: penalty weight raised to 1.000e3")
        );
        assert_eq!(
            o.iterations[4].event.as_deref(),
            Some("stationary and infeasible at the largest penalty weight")
        );
        assert_eq!(o.penalty_weight, 1e6);
        assert_eq!(o.p, [0.0]);
    }

    /// `min -500 x` with `x = 0` and `|x| <= 1`: the multiplier is 500, so with lambda = 100
    /// the exact penalty is minimised at the bound x = 1 (stationary, violation 1); raised
    /// to 1000 it is minimised at x = 0, f* = 0.
    #[test]
    fn penalty_weight_is_raised_past_the_multiplier() {
        let mut problem = Toy::new(1, 1, 0, |p| ev(-500.0 * p[0], vec![p[0]], vec![]));
        problem.lower = vec![-1.0];
        problem.upper = vec![1.0];
        let o = solve(&problem, &[0.0], &serial()).unwrap();
        assert_eq!(o.status, ScpStatus::Converged, "{}", trace(&o));
        assert!(o.p[0].abs() < TOL_STEP, "{:?}", o.p);
        assert_eq!(o.penalty_weight, 1000.0);
        let r = &o.iterations;
        assert!(
            r[0].accepted && (r[0].objective + 500.0).abs() < 1e-4,
            "{}",
            trace(&o)
        );
        assert_eq!(
            r[1].event.as_deref(),
            Some("stationary with violation 1.000e0: penalty weight raised to 1.000e3")
        );
        // J at x = 1 with the new weight: -500 + 1000 * 1.
        assert!((r[1].merit - 500.0).abs() < 1e-3, "{}", trace(&o));
        assert_eq!(r.last().unwrap().event.as_deref(), Some("converged"));
        check_trace_rules(&o, &serial());
    }

    /// `max_iterations` subproblems without convergence: the status says so.
    #[test]
    fn iteration_limit() {
        let problem = Toy::new(1, 0, 0, |p| ev(p[0], vec![], vec![]));
        let s = ScpSettings {
            max_iterations: 2,
            ..serial()
        };
        let o = solve(&problem, &[0.0], &s).unwrap();
        assert_eq!(o.status, ScpStatus::MaxIterations);
        assert_eq!(o.iterations.len(), 2);
        assert!((o.p[0] + 3.0).abs() < TOL_STEP, "x = -1 then -3");
    }

    /// A verification that refuses every point: each candidate passes the ratio test (rho
    /// = 1) and is rejected, the radius halves 1, 1/2, ..., 2^-23 and falls below 1e-7 after
    /// the 24th iteration; the start is returned, and so is its (failed) verdict.
    #[test]
    fn refused_verification_halves_the_radius_until_collapse() {
        let mut problem = Toy::new(1, 0, 0, |p| ev(p[0], vec![], vec![]));
        problem.verify = Some(|_| verdict(false));
        let o = solve(&problem, &[0.0], &serial()).unwrap();
        assert_eq!(o.status, ScpStatus::TrustRegionCollapsed, "{}", trace(&o));
        assert_eq!(o.iterations.len(), 24, "{}", trace(&o));
        for (k, r) in o.iterations.iter().enumerate() {
            assert_eq!(r.trust_radius, 0.5_f64.powi(k as i32));
            assert!(!r.accepted);
            assert_eq!(r.decision, Some(TrustDecision::RejectShrink));
            assert!((r.rho.unwrap() - 1.0).abs() < 1e-3, "{}", trace(&o));
            assert_eq!(r.rho_corrected, None, "the ratio test passed");
            assert_eq!(
                r.event.as_deref(),
                Some("candidate failed verification: refused")
            );
            assert!(!r.candidate_verification.as_ref().unwrap().passed);
            // The candidate, and its linearisation run beside the verification (two
            // central differences for n = 1), which the refusal discards but counts.
            assert_eq!(r.n_evaluations, 1 + 2);
            assert_eq!(r.objective, 0.0, "the iterate stays at the start");
        }
        assert_eq!(o.p, [0.0]);
        assert_eq!(o.verified, Some(false));
        assert!(!o.start_verification.as_ref().unwrap().passed);
        assert_eq!(o.n_evaluations, 3 + 24 * (1 + 2));
    }

    /// The same with a verification that accepts only the start: the run stays there and
    /// `verified` is the start's verdict, a pass.
    #[test]
    fn staying_at_a_verified_start_is_verified() {
        let mut problem = Toy::new(1, 0, 0, |p| ev(p[0], vec![], vec![]));
        problem.verify = Some(|p| verdict(p[0] == 0.0));
        let o = solve(&problem, &[0.0], &serial()).unwrap();
        assert_eq!(o.status, ScpStatus::TrustRegionCollapsed);
        assert_eq!(o.p, [0.0]);
        assert_eq!(o.verified, Some(true));
    }

    /// A verification that accepts `x >= -0.3`: the candidates -1 and -0.5 are refused
    /// (radius 1 -> 1/2 -> 1/4), -0.25 is accepted with rho = 1 (radius doubled to 1/2),
    /// and the run ends at the edge of the verified region, verified.
    #[test]
    fn verification_bounds_the_accepted_region() {
        let mut problem = Toy::new(1, 0, 0, |p| ev(p[0], vec![], vec![]));
        problem.verify = Some(|p| verdict(p[0] >= -0.3));
        let o = solve(&problem, &[0.0], &serial()).unwrap();
        let r = &o.iterations;
        let radii: Vec<f64> = r.iter().take(4).map(|r| r.trust_radius).collect();
        assert_eq!(radii, [1.0, 0.5, 0.25, 0.5], "{}", trace(&o));
        assert_eq!(
            r.iter().take(3).map(|r| r.accepted).collect::<Vec<_>>(),
            [false, false, true]
        );
        assert!(r[2].candidate_verification.as_ref().unwrap().passed);
        assert_eq!(r[2].decision, Some(TrustDecision::AcceptGrow));
        assert_eq!(r[2].event, None);
        assert_eq!(o.status, ScpStatus::TrustRegionCollapsed);
        assert!(o.p[0] >= -0.3 && o.p[0] < -0.3 + 1e-6, "{:?}", o.p);
        assert_eq!(o.verified, Some(true));
        assert!(o.start_verification.as_ref().unwrap().passed);
        for r in r {
            let v = r.candidate_verification.as_ref().unwrap();
            assert_eq!(r.accepted, v.passed, "{r:?}");
        }
    }

    /// A verification that cannot be run is a failed one, and says why.
    #[test]
    fn verification_error_is_a_failure() {
        let mut problem = Toy::new(1, 0, 0, |p| ev(p[0], vec![], vec![]));
        problem.verify = Some(|_| Some(Err(ApsisError::Numerical("no re-run".into()))));
        let s = ScpSettings {
            max_iterations: 1,
            ..serial()
        };
        let o = solve(&problem, &[0.0], &s).unwrap();
        let start = o.start_verification.unwrap();
        assert!(!start.passed);
        let why = start.failure.as_deref().unwrap();
        assert!(
            why.starts_with("verification could not be run: ") && why.contains("no re-run"),
            "{why}"
        );
        let r = &o.iterations[0];
        assert!(!r.accepted);
        let event = r.event.as_deref().unwrap();
        assert!(
            event.starts_with("candidate failed verification: verification could not be run:")
                && event.contains("no re-run"),
            "{event}"
        );
        assert_eq!(o.verified, Some(false));
    }

    /// A failed verdict with no reason still names the failure.
    #[test]
    fn verification_failure_without_reason() {
        let mut problem = Toy::new(1, 0, 0, |p| ev(p[0], vec![], vec![]));
        problem.verify = Some(|p| {
            Some(Ok(Verdict {
                passed: p[0] == 0.0,
                failure: None,
                record: "r".into(),
            }))
        });
        let s = ScpSettings {
            max_iterations: 1,
            ..serial()
        };
        let o = solve(&problem, &[0.0], &s).unwrap();
        assert_eq!(
            o.iterations[0].event.as_deref(),
            Some("candidate failed verification: no reason given")
        );
        assert_eq!(
            o.iterations[0]
                .candidate_verification
                .as_ref()
                .unwrap()
                .record,
            "r"
        );
    }

    fn record(accepted: bool, passed: Option<bool>) -> IterationRecord {
        let lin = Linearization {
            value: Evaluation {
                objective: 0.0,
                equalities: vec![],
                inequalities: vec![],
            },
            grad_objective: vec![0.0],
            jac_equalities: DMatrix::zeros(0, 1),
            jac_inequalities: DMatrix::zeros(0, 1),
            n_evaluations: 0,
            cones: Vec::new(),
        };
        let mut r = blank_record(1, &lin, 0.0, 1.0, 1.0);
        r.accepted = accepted;
        r.candidate_verification = passed.map(|passed| Verdict {
            passed,
            failure: None,
            record: String::new(),
        });
        r
    }

    /// `verified` is the verdict of the last accepted candidate (the returned point), or
    /// the start's when the run returns the start; never a later rejected candidate's.
    #[test]
    fn returned_verdict_is_that_of_the_returned_point() {
        let pass = Verdict {
            passed: true,
            failure: None,
            record: String::new(),
        };
        let log = [
            record(true, Some(true)),
            record(true, Some(false)),
            record(false, Some(true)),
        ];
        assert_eq!(
            returned_verdict(&log, &[1.0], &[0.0], Some(&pass)),
            Some(false)
        );
        let log = [record(true, Some(false)), record(true, Some(true))];
        assert_eq!(returned_verdict(&log, &[1.0], &[0.0], None), Some(true));
        // Accepted with no check on it: nothing claimed.
        let log = [record(true, Some(true)), record(true, None)];
        assert_eq!(returned_verdict(&log, &[1.0], &[0.0], Some(&pass)), None);
        // The returned point is the start: the start's verdict, whatever the log says.
        let log = [record(false, Some(false))];
        assert_eq!(
            returned_verdict(&log, &[0.0], &[0.0], Some(&pass)),
            Some(true)
        );
        assert_eq!(returned_verdict(&log, &[0.0], &[0.0], None), None);
    }

    /// The derivatives at an accepted candidate (x = -1, rho = 1) fail: the run ends there,
    /// the record says accepted with its decision.
    #[test]
    fn failed_derivatives_at_an_accepted_candidate_end_the_run_there() {
        let problem = Toy::new(1, 0, 0, |p| {
            if p[0] < -1.000_001 && p[0] > -1.000_1 {
                return Err(ApsisError::Numerical("hole".into()));
            }
            ev(p[0], vec![], vec![])
        });
        let o = solve_with_hook(&problem, &[0.0], &serial(), &mut |v| {
            Some(format!("{}", v.p[0]))
        })
        .unwrap();
        assert!(
            matches!(&o.status, ScpStatus::EvaluationFailure { message } if message.contains("hole")),
            "{:?}",
            o.status
        );
        assert_eq!(o.iterations.len(), 1);
        let r = &o.iterations[0];
        assert!(r.accepted);
        assert_eq!(r.decision, Some(TrustDecision::AcceptGrow));
        assert!((o.p[0] + 1.0).abs() < TOL_STEP);
        assert_eq!(r.objective, o.p[0]);
        assert_eq!(r.merit, o.p[0]);
        assert_eq!(r.verification.as_deref(), Some(&*format!("{}", o.p[0])));
        assert_eq!(o.penalty_weight, 100.0);
        // Start 1 + 2, candidate 1 (the failed differences are not counted).
        assert_eq!(o.n_evaluations, 4);
    }

    /// The derivatives at the start fail: no iteration, the start returned.
    #[test]
    fn failed_derivatives_at_the_start() {
        let problem = Toy::new(1, 0, 0, |p| {
            if p[0] != 0.0 {
                return Err(ApsisError::Numerical("hole".into()));
            }
            ev(p[0], vec![], vec![])
        });
        let o = solve(&problem, &[0.0], &serial()).unwrap();
        assert!(matches!(o.status, ScpStatus::EvaluationFailure { .. }));
        assert!(o.iterations.is_empty());
        assert_eq!(o.p, [0.0]);
        assert_eq!(o.penalty_weight, 100.0);
        assert_eq!(o.n_evaluations, 1);
    }

    /// A candidate that cannot be evaluated, or whose values are not finite, is rejected
    /// and the radius halved.
    #[test]
    fn failed_or_non_finite_candidate_is_rejected() {
        for eval in [
            (|p| {
                if p[0] < -0.75 {
                    return Err(ApsisError::Numerical("hole".into()));
                }
                ev(p[0], vec![], vec![])
            }) as EvalFn,
            |p| ev(if p[0] < -0.75 { f64::NAN } else { p[0] }, vec![], vec![]),
        ] {
            let problem = Toy::new(1, 0, 0, eval);
            let s = ScpSettings {
                max_iterations: 2,
                ..serial()
            };
            let o = solve(&problem, &[0.0], &s).unwrap();
            let r = &o.iterations[0];
            assert!(!r.accepted && r.rho.is_none() && r.actual_decrease.is_none());
            assert_eq!(r.decision, Some(TrustDecision::RejectShrink));
            assert!(r
                .event
                .as_deref()
                .unwrap()
                .starts_with("candidate evaluation failed: "));
            assert_eq!(r.n_evaluations, 1);
            assert_eq!(o.iterations[1].trust_radius, 0.5);
            assert!(o.iterations[1].accepted, "x = -0.5 is fine");
        }
    }

    /// From a start outside the box the run starts at its projection: `min -x` on
    /// [-10, 10] from 50 is stationary at 10 at once.
    #[test]
    fn start_is_projected_onto_the_box() {
        let problem = Toy::new(1, 0, 0, |p| ev(-p[0], vec![], vec![]));
        let o = solve(&problem, &[50.0], &serial()).unwrap();
        assert_eq!(o.status, ScpStatus::Converged, "{}", trace(&o));
        assert_eq!(o.p, [10.0]);
        assert_eq!(o.iterations.len(), 1);
    }

    /// A stationary start (at the optimum) converges in one iteration without a step; so
    /// does a start whose best step (1e-9) is below tol_step and inside the region, though
    /// its predicted decrease (100 * 1e-9) is above the tolerance.
    #[test]
    fn stationary_starts() {
        let problem = Toy::new(1, 0, 0, |p| ev(p[0] * p[0], vec![], vec![]));
        let o = solve(&problem, &[0.0], &serial()).unwrap();
        assert_eq!(o.status, ScpStatus::Converged);
        assert_eq!((o.iterations.len(), o.p[0]), (1, 0.0));
        let problem = Toy::new(1, 1, 0, |p| ev(0.0, vec![p[0] - 1e-9], vec![]));
        let o = solve(&problem, &[0.0], &serial()).unwrap();
        assert_eq!(o.status, ScpStatus::Converged, "{}", trace(&o));
        assert_eq!((o.iterations.len(), o.p[0]), (1, 0.0), "{}", trace(&o));
        assert!(o.iterations[0].predicted_decrease.unwrap() > 1e-8);
    }

    /// The subproblem solver stopped after one interior-point iteration every time: each
    /// iteration is a rejection that halves the radius, until it collapses.
    #[test]
    fn unsolved_subproblems_shrink_the_region() {
        let problem = Toy::new(2, 1, 0, |p| {
            ev(p[0] + p[1], vec![p[0] * p[0] + p[1] * p[1] - 1.0], vec![])
        });
        let s = ScpSettings {
            solver_max_iterations: 1,
            ..serial()
        };
        let o = solve(&problem, &[1.0, 0.0], &s).unwrap();
        assert_eq!(o.status, ScpStatus::TrustRegionCollapsed, "{}", trace(&o));
        assert_eq!(o.iterations.len(), 24, "{}", trace(&o));
        for (k, r) in o.iterations.iter().enumerate() {
            assert_eq!(r.trust_radius, 0.5_f64.powi(k as i32));
            assert_eq!(r.decision, Some(TrustDecision::RejectShrink));
            assert_eq!(r.solver_status, "MaxIterations");
            assert!(r
                .event
                .as_deref()
                .unwrap()
                .starts_with("subproblem not solved (residual "));
        }
        assert_eq!(o.p, [1.0, 0.0]);
    }

    /// Linear constraints: `min -x - y` with `x + y <= 1` on [0, 10]^2 reaches f* = -1.
    #[test]
    fn linear_constraint_is_kept_exactly() {
        let mut problem = Toy::new(2, 0, 0, |p| ev(-p[0] - p[1], vec![], vec![]));
        problem.lower = vec![0.0, 0.0];
        problem.linear = vec![LinearConstraint {
            name: "sum".into(),
            coefficients: vec![(0, 1.0), (1, 1.0)],
            upper: 1.0,
        }];
        let o = solve(&problem, &[0.0, 0.0], &serial()).unwrap();
        assert_eq!(o.status, ScpStatus::Converged, "{}", trace(&o));
        assert!((o.evaluation.objective + 1.0).abs() < TOL_STEP);
        // Kept to Clarabel's feasibility tolerance (1e-8); 1.8e-9 over is seen.
        assert!(o.p[0] + o.p[1] <= 1.0 + 1e-8, "{:?}", o.p);
    }

    fn field_of(e: ApsisError) -> String {
        match e {
            ApsisError::InvalidInput { field, .. } => field,
            other => panic!("not an input error: {other}"),
        }
    }

    /// Each bad datum is an input error naming the datum.
    #[test]
    fn bad_problem_data_is_named() {
        let base = || Toy::new(2, 0, 0, |p| ev(p[0], vec![], vec![]));
        let s = serial();
        let err = |t: &Toy, p0: &[f64]| field_of(solve(t, p0, &s).unwrap_err());
        let mut t = base();
        t.n = 0;
        assert_eq!(err(&t, &[]), "n_vars");
        assert_eq!(err(&base(), &[0.0]), "start point length");
        let mut t = base();
        t.scales = vec![1.0];
        assert_eq!(err(&t, &[0.0, 0.0]), "scales length");
        let mut t = base();
        t.steps = Some(vec![1.0]);
        assert_eq!(err(&t, &[0.0, 0.0]), "fd_steps length");
        let mut t = base();
        t.lower = vec![0.0];
        assert_eq!(err(&t, &[0.0, 0.0]), "lower bounds length");
        let mut t = base();
        t.upper = vec![0.0; 3];
        assert_eq!(err(&t, &[0.0, 0.0]), "upper bounds length");
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let mut t = base();
            t.scales = vec![1.0, bad];
            assert_eq!(err(&t, &[0.0, 0.0]), "scale of p[1]", "{bad}");
            let mut t = base();
            t.steps = Some(vec![1.0, bad]);
            assert_eq!(err(&t, &[0.0, 0.0]), "finite-difference step of p[1]");
        }
        for (lo, hi) in [(1.0, 0.0), (f64::NAN, 1.0), (0.0, f64::NAN)] {
            let mut t = base();
            t.lower = vec![-1.0, lo];
            t.upper = vec![1.0, hi];
            assert_eq!(err(&t, &[0.0, 0.5]), "bounds of p[1]");
        }
        // Equal bounds are a fixed variable, not an error.
        let mut t = base();
        t.lower = vec![-1.0, 0.5];
        t.upper = vec![1.0, 0.5];
        assert!(solve(&t, &[0.0, 0.5], &s).is_ok());
        for bad in [f64::NAN, f64::INFINITY] {
            assert_eq!(err(&base(), &[0.0, bad]), "start value of p[1]");
        }
        // The start cannot be evaluated, or returns the wrong sizes.
        let t = Toy::new(1, 0, 0, |_| Err(ApsisError::Numerical("down".into())));
        let msg = solve(&t, &[0.0], &s).unwrap_err().to_string();
        assert!(msg.contains("start point cannot be evaluated") && msg.contains("down"));
        let t = Toy::new(1, 1, 0, |p| ev(p[0], vec![], vec![]));
        let msg = solve(&t, &[0.0], &s).unwrap_err().to_string();
        assert!(msg.contains("the problem declares 1 and 0"), "{msg}");
        // Bad settings.
        let bad = ScpSettings {
            max_iterations: 0,
            ..serial()
        };
        assert_eq!(
            field_of(solve(&base(), &[0.0, 0.0], &bad).unwrap_err()),
            "max_iterations"
        );
    }

    /// Linear constraints: indices, coefficients and bound checked; the start must meet
    /// them within `tol_linear_start * max(1, |b|)`.
    #[test]
    fn bad_linear_constraints_are_named() {
        let s = serial();
        let with = |coefficients: Vec<(usize, f64)>, upper: f64, p0: [f64; 2]| {
            let mut t = Toy::new(2, 0, 0, |p| ev(p[0], vec![], vec![]));
            t.lower = vec![-1e4; 2];
            t.upper = vec![1e4; 2];
            t.linear = vec![LinearConstraint {
                name: "spacing".into(),
                coefficients,
                upper,
            }];
            solve(&t, &p0, &s).map_err(field_of)
        };
        let field = Err("linear constraint `spacing`".to_string());
        assert_eq!(with(vec![(2, 1.0)], 1.0, [0.0; 2]).map(|_| ()), field);
        assert_eq!(with(vec![(0, f64::NAN)], 1.0, [0.0; 2]).map(|_| ()), field);
        assert_eq!(
            with(vec![(0, 1.0)], f64::INFINITY, [0.0; 2]).map(|_| ()),
            field
        );
        assert_eq!(
            with(vec![(0, 0.0), (1, 0.0)], 1.0, [0.0; 2]).map(|_| ()),
            field
        );
        assert!(with(vec![(1, 1.0)], 1.0, [0.0; 2]).is_ok());
        assert!(with(vec![(0, 0.0), (1, 1.0)], 1.0, [0.0; 2]).is_ok());
        // 1e-9 relative to |b| = 1000: 5e-7 over is tolerated, 2e-6 over is not.
        assert!(with(vec![(0, 1.0)], 1000.0, [1000.0 + 5e-7, 0.0]).is_ok());
        assert_eq!(
            with(vec![(0, 1.0)], 1000.0, [1000.0 + 2e-6, 0.0]).map(|_| ()),
            field
        );
        // Below |b| = 1 the tolerance is 1e-9 absolute.
        assert!(with(vec![(0, 1.0)], 0.001, [0.001 + 5e-10, 0.0]).is_ok());
        assert_eq!(
            with(vec![(0, 1.0)], 0.001, [0.001 + 2e-9, 0.0]).map(|_| ()),
            field
        );
    }

    /// The collapse rule is `radius < trust_radius_min`: with the minimum 0.25, the radius
    /// 1 -> 0.5 -> 0.25 goes on and 0.125 stops, after three iterations, for refused
    /// verifications and for unsolved subproblems alike.
    #[test]
    fn collapse_is_strictly_below_the_minimum_radius() {
        let mut problem = Toy::new(1, 0, 0, |p| ev(p[0], vec![], vec![]));
        problem.verify = Some(|_| verdict(false));
        let s = ScpSettings {
            trust_radius_min: 0.25,
            ..serial()
        };
        let o = solve(&problem, &[0.0], &s).unwrap();
        assert_eq!(o.status, ScpStatus::TrustRegionCollapsed);
        assert_eq!(o.iterations.len(), 3, "{}", trace(&o));
        let problem = Toy::new(2, 1, 0, |p| {
            ev(p[0] + p[1], vec![p[0] * p[0] + p[1] * p[1] - 1.0], vec![])
        });
        let s = ScpSettings {
            solver_max_iterations: 1,
            ..s
        };
        let o = solve(&problem, &[1.0, 0.0], &s).unwrap();
        assert_eq!(o.status, ScpStatus::TrustRegionCollapsed);
        assert_eq!(o.iterations.len(), 3, "{}", trace(&o));
    }

    /// The predicted-decrease test is relative to `max(1, |J|)`: `f = 1e6 + 1e-4 x`
    /// predicts 1e-4 per unit step, below 1e-9 * 1e6, so it is stationary at once; `f =
    /// 1e-4 x` (|J| < 1) is not.
    #[test]
    fn predicted_decrease_tolerance_is_relative() {
        let problem = Toy::new(1, 0, 0, |p| ev(1e6 + 1e-4 * p[0], vec![], vec![]));
        let o = solve(&problem, &[0.0], &serial()).unwrap();
        assert_eq!(o.status, ScpStatus::Converged);
        assert_eq!((o.iterations.len(), o.p[0]), (1, 0.0), "{}", trace(&o));
        let problem = Toy::new(1, 0, 0, |p| ev(1e-4 * p[0], vec![], vec![]));
        let s = ScpSettings {
            max_iterations: 1,
            ..serial()
        };
        let o = solve(&problem, &[0.0], &s).unwrap();
        assert!(o.iterations[0].accepted, "{}", trace(&o));
    }

    /// A step below `tol_step` that is cut short by the trust region (radius 1e-7, step on
    /// its boundary, tol_step 1e-6) is not a stationary point: it is taken.
    #[test]
    fn small_step_on_the_trust_boundary_is_taken() {
        let problem = Toy::new(1, 0, 0, |p| ev(p[0], vec![], vec![]));
        let s = ScpSettings {
            trust_radius_initial: 1e-7,
            trust_radius_min: 1e-9,
            tol_step: 1e-6,
            max_iterations: 1,
            ..serial()
        };
        let o = solve(&problem, &[0.0], &s).unwrap();
        let r = &o.iterations[0];
        assert!(r.accepted, "{}", trace(&o));
        assert!((o.p[0] + 1e-7).abs() < 1e-9, "{:?}", o.p);
    }

    /// An objective Hessian of the wrong shape or with a non-finite entry is ignored: the
    /// run is then bit for bit the linear-model run.
    #[test]
    fn bad_objective_hessian_is_ignored() {
        let mut problem = Toy::new(2, 1, 0, |p| {
            ev(
                (p[0] - 1.0).powi(2) + (p[1] - 2.0).powi(2),
                vec![p[0] + p[1] - 1.0],
                vec![],
            )
        });
        let linear = ScpSettings {
            curvature: Curvature::Linear,
            max_iterations: 6,
            ..serial()
        };
        let reference = solve(&problem, &[0.5, 0.5], &linear).unwrap();
        let hessian = ScpSettings {
            curvature: Curvature::ObjectiveHessian,
            ..linear
        };
        for bad in [
            (|_| DMatrix::from_diagonal_element(3, 3, 2.0)) as fn(&[f64]) -> DMatrix<f64>,
            |_| DMatrix::from_diagonal_element(2, 2, f64::NAN),
            |_| DMatrix::from_row_slice(2, 2, &[2.0, f64::INFINITY, 0.0, 2.0]),
        ] {
            problem.hessian = Some(bad);
            let o = solve(&problem, &[0.5, 0.5], &hessian).unwrap();
            assert_eq!(o.p, reference.p);
            assert_eq!(o.iterations.len(), reference.iterations.len());
        }
    }

    /// A start exactly `tol_linear_start` over a linear constraint (b = 0, so the
    /// tolerance is 1e-9 absolute) is accepted: the test is `excess > tol`.
    #[test]
    fn linear_start_exactly_at_the_tolerance() {
        let mut t = Toy::new(1, 0, 0, |p| ev(-p[0], vec![], vec![]));
        t.linear = vec![LinearConstraint {
            name: "cap".into(),
            coefficients: vec![(0, 1.0)],
            upper: 0.0,
        }];
        assert!(solve(&t, &[1e-9], &serial()).is_ok());
    }

    /// The second-order correction of an inequality: `min x + y` with `x^2 + y^2 <= 1`
    /// (optimum `-(1, 1) / sqrt 2`, f* = -sqrt 2) from the boundary point (1, 0), linear
    /// model, scales 0.5: tangent steps leave the disc and are corrected.
    #[test]
    fn second_order_correction_of_an_inequality() {
        let mut problem = Toy::new(2, 0, 1, |p| {
            ev(p[0] + p[1], vec![], vec![p[0] * p[0] + p[1] * p[1] - 1.0])
        });
        problem.scales = vec![0.5, 0.5];
        let s = ScpSettings {
            curvature: Curvature::Linear,
            ..serial()
        };
        let o = solve(&problem, &[1.0, 0.0], &s).unwrap();
        check_trace_rules(&o, &s);
        assert_eq!(o.status, ScpStatus::Converged, "{}", trace(&o));
        assert!((o.evaluation.objective + 2f64.sqrt()).abs() < 1e-6);
        let corrected = o.iterations.iter().filter(|r| r.rho_corrected.is_some());
        assert!(corrected.clone().any(|r| r.accepted), "{}", trace(&o));
    }
}
