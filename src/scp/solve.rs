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
