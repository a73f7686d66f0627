//! One optimization from one start ([`optimize`]): the feasibility screen, the SCvx passes
//! with the deorbit surrogate re-calibrated against the full end-of-life model between
//! them, and the targeter polish (module docs of [`super`], steps 2-4).

use std::sync::Arc;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::model::CampaignModel;
use super::plan::Plan;
use super::polish::{corrector_settings, polish_plan, PolishRecord};
use super::problem::{CampaignRun, ImpulsiveDeorbit};
use super::program::{CampaignProblem, SegmentCache};
use super::status::statement;
use super::{progress, screen, seed, verify, Setup, Verification};
use crate::eol::EolReport;
use crate::scp::{self, ScpOutcome, ScpStatus};
use crate::Result;

/// One line of the iteration log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationLog {
    /// Pass of the surrogate calibration (0 first).
    pub pass: usize,
    /// Iteration within the pass, 1-based.
    pub iteration: usize,
    /// Fuel at the iterate after the decision, kg.
    pub fuel_kg: f64,
    /// Largest violation at the iterate (scaled: the altitude and fuel units of
    /// [`super::problem::Scaling`]).
    pub max_violation: f64,
    /// Trust radius of the subproblem (scaled).
    pub trust_radius: f64,
    /// Whether the candidate was accepted.
    pub accepted: bool,
    /// Clarabel status.
    pub solver_status: String,
    /// Clarabel solve time, s.
    #[serde(skip_serializing, default)]
    pub solve_time_s: f64,
    /// Actual/predicted merit decrease ratio.
    pub rho: Option<f64>,
    /// The same after the second-order correction.
    pub rho_corrected: Option<f64>,
    /// Predicted merit decrease.
    pub predicted_decrease: Option<f64>,
    /// Candidate's fuel, kg.
    pub candidate_fuel_kg: Option<f64>,
    /// Penalty weight.
    pub penalty_weight: f64,
    /// Evaluations spent.
    pub n_evaluations: usize,
    /// What else happened.
    pub event: Option<String>,
    /// The verification of this iteration's candidate ([`verify`]), if it passed the
    /// ratio test and was verified (a failed one was rejected).
    pub verification: Option<Verification>,
}

/// Result of one optimization (before products).
#[derive(Debug, Clone)]
pub struct Optimized {
    /// Final status of the last pass.
    pub status: ScpStatus,
    /// The plan the SCvx loop ended at.
    pub scp_plan: Plan,
    /// The final plan (polished if that was kept).
    pub plan: Plan,
    /// Simulation of the final plan (loop model, with the calibrated surrogate).
    pub run: CampaignRun,
    /// The log, all passes.
    pub iterations: Vec<IterationLog>,
    /// The engine's outcome of the last pass.
    pub outcome: ScpOutcome,
    /// The full EOL model at the final plan.
    pub eol: EolReport,
    /// Surrogate bias used in the last pass, kg.
    pub surrogate_bias_kg: f64,
    /// Passes run.
    pub passes: usize,
    /// Polish records (empty if off).
    pub polish: Vec<PolishRecord>,
    /// Whether the polished plan was kept.
    pub polish_kept: bool,
    /// Why a polished plan was not kept, when the verification refused it.
    pub polish_note: Option<String>,
    /// The full verification of the plan returned ([`verify::verify_plan`]; `None` for a
    /// problem the screen refused).
    pub verification: Option<Verification>,
    /// Evaluations, all passes.
    pub n_evaluations: usize,
    /// Segment propagations and reuses.
    pub segments: (usize, usize),
    /// Wall time of the optimization, s.
    pub wall_time_s: f64,
    /// A sentence saying how it ended.
    pub statement: String,
    /// The segment cache of the loop ([`CampaignProblem::share_cache`]): a re-optimization
    /// from this one's plan (e.g. to the hand design's orbit) starts with its values and
    /// Jacobian already propagated.
    pub segment_cache: Arc<SegmentCache>,
}

/// Runs the SCvx loop (with the surrogate calibration passes), the polish and the full
/// EOL check from `start` (see the module docs).
pub fn optimize(setup: &Setup, start: &Plan) -> Result<Optimized> {
    optimize_sharing(setup, start, Arc::default())
}

/// [`optimize`] with the segment cache `cache` (that of an earlier optimization of the
/// same setup or of one [`Setup::with_target`] made from it, [`Optimized::segment_cache`]).
pub fn optimize_sharing(
    setup: &Setup,
    start: &Plan,
    cache: Arc<SegmentCache>,
) -> Result<Optimized> {
    let clock = Instant::now();
    let mut model = setup.model.clone();
    let start = seed::repair_spacing(&model, start, setup.config.max_offset_orbits)?;
    // Calibrate the surrogate at the start point.
    let steps = setup.eol.perigee_steps_km.clone();
    let first = model.simulate(&start)?;
    let (bias, seed_eol) = calibrate(setup, &model, &steps, &first)?;
    // Necessary conditions first: a problem no plan can meet is refused before the loop.
    let max_durations_s: Vec<f64> = start.slots.iter().map(|s| s.max_duration_s).collect();
    let screen = screen::screen(setup, &max_durations_s)?;
    if let Some((constraint, sentence)) = &screen.refusal {
        return refused(
            setup, &start, first, seed_eol, bias, constraint, sentence, clock,
        );
    }
    let Passes {
        outcome,
        problem,
        eol,
        log,
        n_evaluations,
        segments,
        pass,
        bias,
    } = run_passes(setup, &mut model, (&start, &cache), &steps, bias)?;
    let scp_plan = problem.plan.with_vector(&outcome.p);
    let scp_run = problem.run(&outcome.p)?;
    let (scp_check, polish, polished) = check_and_polish(setup, &model, &scp_plan, &scp_run)?;
    let returned = Returned {
        plan: scp_plan.clone(),
        run: scp_run,
        eol,
        verification: scp_check,
        polish_kept: false,
        polish_note: None,
    };
    let Returned {
        plan,
        run,
        eol,
        verification,
        polish_kept,
        polish_note,
    } = keep_polished(setup, &model, polished, outcome.max_violation, returned)?;
    let statement = statement(&problem, &outcome, &run, &eol, setup);
    Ok(Optimized {
        status: outcome.status.clone(),
        scp_plan,
        plan,
        run,
        iterations: log,
        surrogate_bias_kg: bias,
        passes: pass,
        eol,
        polish,
        polish_kept,
        polish_note,
        verification: Some(verification),
        n_evaluations,
        segments,
        wall_time_s: clock.elapsed().as_secs_f64(),
        statement,
        outcome,
        segment_cache: cache,
    })
}

/// The full verification of the loop's plan `plan` ([`verify::verify_plan`]) with the model
/// of the last pass (the calibrated surrogate), against the chain already simulated for it
/// (`run`: the re-flight is the independent part; the chain is not simulated twice), and,
/// beside it on the other core, the targeter polish of the same plan when the problem asks
/// for it (its records and polished plan).
fn check_and_polish(
    setup: &Setup,
    model: &CampaignModel,
    plan: &Plan,
    run: &CampaignRun,
) -> Result<(Verification, Vec<PolishRecord>, Option<Plan>)> {
    let (check, polished) = rayon::join(
        || verify::verify_plan_against(model, &verify_settings(setup), plan, run),
        || {
            if setup.config.polish {
                polish_plan(setup, model, plan, run)
            } else {
                Ok((Vec::new(), None))
            }
        },
    );
    let (polish, polished) = polished?;
    Ok((check?, polish, polished))
}

/// The deorbit surrogate of the loop with the calibration bias `bias_kg`.
pub(crate) fn surrogate(model: &CampaignModel, steps: &[f64], bias_kg: f64) -> ImpulsiveDeorbit {
    ImpulsiveDeorbit {
        system: model.system.clone(),
        dry_mass_kg: model.dry_mass_kg,
        perigee_steps_km: steps.to_vec(),
        bias_kg,
    }
}

/// The surrogate's calibration at `run`: the full EOL model's deorbit fuel at the run's
/// end minus the raw surrogate's, and the full model's report.
fn calibrate(
    setup: &Setup,
    model: &CampaignModel,
    steps: &[f64],
    run: &CampaignRun,
) -> Result<(f64, EolReport)> {
    let end = end_state(model, run);
    let full = setup.full_eol(&end)?;
    let raw = surrogate(model, steps, 0.0).raw_fuel_kg(&run.final_orbit, end.mass_kg)?;
    Ok((full.deorbit_fuel_kg - raw, full))
}

/// What the SCvx passes ended with: the last pass's outcome and problem, the full EOL
/// model there, the log of all passes, their evaluations and segment counts, the number
/// of passes and the surrogate bias of the last.
struct Passes {
    outcome: ScpOutcome,
    problem: CampaignProblem,
    eol: EolReport,
    log: Vec<IterationLog>,
    n_evaluations: usize,
    segments: (usize, usize),
    pass: usize,
    bias: f64,
}

/// The SCvx passes from `start` with the surrogate bias `bias`, re-calibrated against the
/// full EOL model after each pass until the reserve settles (module docs of [`super`],
/// step 3); leaves the last pass's surrogate in `model`.
fn run_passes(
    setup: &Setup,
    model: &mut CampaignModel,
    (start, cache): (&Plan, &Arc<SegmentCache>),
    steps: &[f64],
    mut bias: f64,
) -> Result<Passes> {
    let fuel_unit = model.scaling.fuel_unit_kg;
    let mut p = start.to_vector();
    let mut log = Vec::new();
    let mut n_evaluations = 0;
    let mut segments = (0, 0);
    let mut pass = 0;
    let (outcome, problem, eol) = loop {
        model.reserve.deorbit = Arc::new(surrogate(model, steps, bias));
        let (outcome, problem) = solve_pass(setup, model, (start, cache), &p, pass)?;
        log.extend(
            outcome
                .iterations
                .iter()
                .map(|r| iteration_log(pass, r, fuel_unit)),
        );
        n_evaluations += outcome.n_evaluations;
        segments.0 += problem
            .segments_propagated
            .load(std::sync::atomic::Ordering::Relaxed);
        segments.1 += problem
            .segments_reused
            .load(std::sync::atomic::Ordering::Relaxed);
        p = outcome.p.clone();
        let run = problem.run(&p)?;
        let (new_bias, full) = calibrate(setup, model, steps, &run)?;
        // The margin the reserve needs: the reserve itself, plus z_p sd under a chance
        // constraint (the loop's linear covariance of this run).
        let required_kg = model.reserve.required_margin_kg(&run)?;
        let margin_ok = full.margin_kg >= required_kg - setup.scp.tol_feasibility * fuel_unit;
        pass += 1;
        // Done when the full model agrees that the reserve is met and the loop converged, or
        // when re-calibrating would change nothing. A loop that ended short of convergence
        // (infeasible, out of iterations, trust region collapsed) may have been held back
        // by the surrogate's calibration error at a binding reserve: the 564.22 km check of
        // the Fermi trade ran out of iterations 0.119 km short of its target with the loop
        // holding the reserve at +0.000 kg while the full model kept 9.201 kg.
        let settled = margin_ok && matches!(outcome.status, ScpStatus::Converged);
        // A reserve the loop could not meet, missed by more than twice what re-calibrating
        // moves the surrogate, cannot be met after re-calibrating either.
        let hopeless = recalibration_cannot_help(
            matches!(outcome.status, ScpStatus::Infeasible { .. }),
            required_kg - full.margin_kg,
            new_bias - bias,
        );
        if settled
            || hopeless
            || pass > setup.config.max_surrogate_updates
            || (new_bias - bias).abs() < 1e-3
        {
            break (outcome, problem, full);
        }
        bias = new_bias;
    };
    Ok(Passes {
        outcome,
        problem,
        eol,
        log,
        n_evaluations,
        segments,
        pass,
        bias,
    })
}

/// One SCvx pass of `model` from the vector `p` (the plan `start`'s slots), telling the
/// observer of each iteration.
fn solve_pass(
    setup: &Setup,
    model: &CampaignModel,
    (start, cache): (&Plan, &Arc<SegmentCache>),
    p: &[f64],
    pass: usize,
) -> Result<(ScpOutcome, CampaignProblem)> {
    let fuel_unit = model.scaling.fuel_unit_kg;
    let mut problem = CampaignProblem::new(
        model.clone(),
        start.clone(),
        setup.scp.trust_radius_max,
        setup.config.max_offset_step_orbits,
    );
    problem.max_offset_orbits = setup.config.max_offset_orbits;
    problem.jacobian = setup.config.jacobian;
    // Every pass of one optimization propagates alike (only the surrogate changes).
    problem.share_cache(cache.clone());
    if setup.config.verify_iterates {
        problem.verification = Some(verify_settings(setup));
    }
    let mut hook = |view: &scp::IterateView| {
        setup.observer.emit(&progress::Event::Iteration {
            pass,
            record: view.record.clone(),
            fuel_unit_kg: fuel_unit,
        });
        None
    };
    let outcome = scp::solve_with_hook(&problem, p, &setup.scp, &mut hook)?;
    Ok((outcome, problem))
}

/// The log line of the engine's record `r` in pass `pass`: the scaled objectives in kg
/// (`fuel_unit` kg per unit), the candidate's verification read back from its record.
fn iteration_log(pass: usize, r: &scp::IterationRecord, fuel_unit: f64) -> IterationLog {
    IterationLog {
        pass,
        iteration: r.iteration,
        fuel_kg: r.objective * fuel_unit,
        max_violation: r.max_violation,
        trust_radius: r.trust_radius,
        accepted: r.accepted,
        solver_status: r.solver_status.clone(),
        solve_time_s: r.solve_time_s,
        rho: r.rho,
        rho_corrected: r.rho_corrected,
        predicted_decrease: r.predicted_decrease,
        candidate_fuel_kg: r.candidate_objective.map(|f| f * fuel_unit),
        penalty_weight: r.penalty_weight,
        n_evaluations: r.n_evaluations,
        event: r.event.clone(),
        verification: r
            .candidate_verification
            .as_ref()
            .and_then(|v| serde_json::from_str(&v.record).ok()),
    }
}

/// The plan an optimization returns, with its run, full EOL model, verification and
/// what became of the polish.
struct Returned {
    plan: Plan,
    run: CampaignRun,
    eol: EolReport,
    verification: Verification,
    polish_kept: bool,
    polish_note: Option<String>,
}

/// The polished plan `polished` replaces the SCvx plan of `scp` when it meets every
/// constraint (or violates no more than the loop's end, `scp_max_violation`), needs no
/// more than 10 g more fuel, and passes the verification (or the plan before it does not
/// either); a polished plan refused by the verification leaves a note.
fn keep_polished(
    setup: &Setup,
    model: &CampaignModel,
    polished: Option<Plan>,
    scp_max_violation: f64,
    scp: Returned,
) -> Result<Returned> {
    let mut r = scp;
    if let Some(pp) = polished {
        let prun = model.simulate(&pp)?;
        let eval = model.evaluation(&prun);
        let ok = eval.max_violation() <= setup.scp.tol_feasibility
            || eval.max_violation() <= scp_max_violation;
        if ok && prun.total_fuel_kg <= r.run.total_fuel_kg + 0.01 {
            // The full EOL model of the polished plan beside its verification (one a
            // core); it is used only if the polished plan is kept.
            let end = end_state(model, &prun);
            let (pcheck, eol) = rayon::join(
                || verify::verify_plan_against(model, &verify_settings(setup), &pp, &prun),
                || setup.full_eol(&end),
            );
            let pcheck = pcheck?;
            if pcheck.passed || !r.verification.passed {
                r.eol = eol?;
                r.plan = pp;
                r.run = prun;
                r.polish_kept = true;
                r.verification = pcheck;
            } else {
                r.polish_note = Some(format!(
                    "the polished plan failed the verification ({}); the verified plan \
                     before polish is returned",
                    pcheck.failure.as_deref().unwrap_or("")
                ));
            }
        }
    }
    Ok(r)
}

/// The verification settings of `setup`: the loop's feasibility tolerance and the
/// problem's corrector.
pub fn verify_settings(setup: &Setup) -> verify::VerifySettings {
    verify::VerifySettings {
        tol_feasibility: setup.scp.tol_feasibility,
        corrector: corrector_settings(setup),
    }
}

/// The loop's model of `setup` with the deorbit surrogate calibrated against the full EOL
/// model at `plan` (what the loop's last pass would use there), and that full EOL report.
pub fn calibrated_model(setup: &Setup, plan: &Plan) -> Result<(CampaignModel, EolReport)> {
    let mut model = setup.model.clone();
    let steps = &setup.eol.perigee_steps_km;
    let run = model.simulate(plan)?;
    let (bias, full) = calibrate(setup, &model, steps, &run)?;
    model.reserve.deorbit = Arc::new(surrogate(&model, steps, bias));
    Ok((model, full))
}

/// The state after the last burn of `run` that has one, else `model`'s initial state:
/// where the campaign of `run` leaves the spacecraft.
pub(crate) fn end_state(model: &CampaignModel, run: &CampaignRun) -> crate::SpacecraftState {
    run.burns
        .last()
        .and_then(|b| b.end_state)
        .unwrap_or(model.initial)
}

/// Whether another surrogate pass is pointless: the loop ended infeasible with the full
/// model's reserve short by `shortfall_kg`, and re-calibrating moves the surrogate (hence
/// the reserve constraint) by `bias_change_kg`, which cannot recover a shortfall more than
/// twice its size.
fn recalibration_cannot_help(
    loop_infeasible: bool,
    shortfall_kg: f64,
    bias_change_kg: f64,
) -> bool {
    loop_infeasible && shortfall_kg > 2.0 * bias_change_kg.abs()
}

/// The outcome of a problem the feasibility screen ([`screen`]) refused: the seed plan, as
/// simulated, with status `infeasible` on `constraint` and the screen's `sentence`.
#[allow(clippy::too_many_arguments)]
fn refused(
    setup: &Setup,
    start: &Plan,
    run: CampaignRun,
    eol: EolReport,
    bias_kg: f64,
    constraint: &str,
    sentence: &str,
    clock: Instant,
) -> Result<Optimized> {
    use scp::ScpProblem;
    let problem = CampaignProblem::new(
        setup.model.clone(),
        start.clone(),
        setup.scp.trust_radius_max,
        setup.config.max_offset_step_orbits,
    );
    let p = start.to_vector();
    // The seed was simulated already (`run`, with the same model): its residuals, not a
    // second simulation.
    let evaluation = setup.model.evaluation(&run);
    let violation = evaluation.max_violation();
    let status = ScpStatus::Infeasible {
        constraint: constraint.to_string(),
        violation,
    };
    let outcome = ScpOutcome {
        status: status.clone(),
        variable_names: problem.variable_names(),
        p,
        max_violation: violation,
        evaluation,
        penalty_weight: 0.0,
        iterations: Vec::new(),
        n_evaluations: 1,
        solve_time_s: 0.0,
        wall_time_s: clock.elapsed().as_secs_f64(),
        verified: None,
        start_verification: None,
    };
    Ok(Optimized {
        status,
        scp_plan: start.clone(),
        plan: start.clone(),
        run,
        iterations: Vec::new(),
        outcome,
        eol,
        surrogate_bias_kg: bias_kg,
        passes: 0,
        polish: Vec::new(),
        polish_kept: false,
        polish_note: None,
        verification: None,
        n_evaluations: 1,
        segments: (0, 0),
        wall_time_s: clock.elapsed().as_secs_f64(),
        statement: format!("infeasible: {sentence}; the plan reported is the unoptimized seed"),
        segment_cache: Arc::default(),
    })
}

#[cfg(test)]
mod tests {
    use super::{iteration_log, recalibration_cannot_help};

    /// The log line scales the engine's objectives by the fuel unit: 25 and 24.5 units of
    /// 2 kg are 50 and 49 kg; the other fields are the record's, the pass the one given.
    #[test]
    fn the_log_line_is_the_record_in_kilograms() {
        let rec = crate::scp::IterationRecord {
            iteration: 3,
            objective: 25.0,
            max_violation: 1e-5,
            merit: 25.0,
            penalty_weight: 10.0,
            trust_radius: 0.25,
            accepted: true,
            decision: None,
            rho: Some(0.9),
            rho_corrected: None,
            predicted_decrease: Some(0.5),
            actual_decrease: None,
            step_norm_scaled: None,
            candidate_objective: Some(24.5),
            candidate_max_violation: None,
            solver_status: "Solved".into(),
            solver_iterations: 7,
            solve_time_s: 0.0,
            n_evaluations: 4,
            event: None,
            candidate_verification: None,
            verification: None,
        };
        let l = iteration_log(1, &rec, 2.0);
        assert_eq!((l.pass, l.iteration), (1, 3));
        assert_eq!(l.fuel_kg, 50.0);
        assert_eq!(l.candidate_fuel_kg, Some(49.0));
        assert_eq!((l.rho, l.n_evaluations, l.accepted), (Some(0.9), 4, true));
        assert!(l.verification.is_none());
    }

    #[test]
    fn a_pass_is_skipped_only_when_the_shift_cannot_close_the_shortfall() {
        // 27 kg short, the surrogate moves by 0.3 kg: no pass can help.
        assert!(recalibration_cannot_help(true, 27.0, -0.3));
        // 0.2 kg short after a 0.3 kg shift: the next pass may well meet it.
        assert!(!recalibration_cannot_help(true, 0.2, 0.3));
        // A reserve met, or a loop that did not end infeasible, goes on by the other rules.
        assert!(!recalibration_cannot_help(true, -1.0, 0.0));
        assert!(!recalibration_cannot_help(false, 27.0, 0.0));
    }
}
