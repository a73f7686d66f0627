//! `apsis target FILE`: design one burn from a problem file, analyse the compromise
//! between goals when a single control cannot meet them all, and write the
//! operations products.
//!
//! ## The compromise
//! With one control (the duration) and two goals the answer is the weighted
//! least-squares point, and it moves with the ratio of the weights `1/tol`. Beside
//! the solution the report gives each goal solved alone (the ends of the
//! compromise) and a table of the solution against a factor on the first goal's
//! weight. These extra solves start from the converged point and its Jacobian with
//! Broyden updates, so each costs a few propagations.

use std::path::Path;
use std::sync::Arc;

use hifitime::Duration;
use serde::Serialize;

use super::corrector::{CorrectorOutcome, Termination};
use super::evaluate::{residuals, time_to_burn, BurnProblem, GoalElements};
use super::products::{self, ProductPaths};
use super::{
    ElementKind, GoalEpoch, GoalOutcome, GoalSpec, ImpulsiveSeed, TargetIteration, TargetRequest,
    TargetStatus,
};
use crate::propulsion::burn::simulate_burn;
use crate::propulsion::thruster::PropulsionSystem;
use crate::scenario::Scenario;
use crate::schema::problem::Problem;
use crate::schema::target::CorrectorMethod;
use crate::time::format_iso_utc;
use crate::{ApsisError, Result};

/// Margin after the longest possible burn when the goal is at burn end, for the
/// models' coverage.
const COVERAGE_MARGIN_S: f64 = 3600.0;

/// The burn, as the JSON names it.
#[derive(Debug, Clone, Serialize)]
pub struct BurnReport {
    /// Ignition, ISO 8601 UTC.
    pub start_utc: String,
    /// Cut-off, ISO 8601 UTC.
    pub end_utc: String,
    /// Duration, s.
    pub duration_s: f64,
    /// Fuel used, kg.
    pub fuel_kg: f64,
    /// Finite-burn delta-V `int |F/m| dt`, m/s.
    #[serde(rename = "delta_v_ms")]
    pub delta_v_m_s: f64,
    /// Time-mean model thrust of one jet, N.
    pub mean_thrust_per_jet_n: f64,
    /// Tank pressure at ignition, kPa.
    pub tank_pressure_start_kpa: f64,
    /// Tank pressure at cut-off, kPa.
    pub tank_pressure_end_kpa: f64,
}

/// Semi-major axis, eccentricity and apsis altitudes of one kind.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ElementSet {
    /// Semi-major axis, km.
    pub sma_km: f64,
    /// Eccentricity.
    pub ecc: f64,
    /// Perigee altitude above 6378.1363 km, km.
    pub perigee_alt_km: f64,
    /// Apogee altitude, km.
    pub apogee_alt_km: f64,
}

impl ElementSet {
    fn of(el: &GoalElements) -> Self {
        let re = crate::constants::R_EARTH_KM;
        Self {
            sma_km: el.sma_km,
            ecc: el.ecc,
            perigee_alt_km: el.sma_km * (1.0 - el.ecc) - re,
            apogee_alt_km: el.sma_km * (1.0 + el.ecc) - re,
        }
    }
}

/// The achieved orbit at the goal epoch.
#[derive(Debug, Clone, Serialize)]
pub struct AchievedReport {
    /// Semi-major axis of the goals' element kind, km.
    pub sma_km: f64,
    /// Eccentricity of the goals' element kind.
    pub ecc: f64,
    /// `osculating` or `mean`.
    pub elements: &'static str,
    /// Goal epoch, ISO 8601 UTC.
    pub epoch_utc: String,
    /// Osculating elements.
    pub osculating: ElementSet,
    /// Brouwer-Lyddane mean elements.
    pub mean: ElementSet,
}

/// One goal solved alone.
#[derive(Debug, Clone, Serialize)]
pub struct SingleGoalSolution {
    /// The goal (text).
    pub goal: String,
    /// Duration, s.
    pub duration_s: f64,
    /// Delta-V, m/s.
    #[serde(rename = "delta_v_ms")]
    pub delta_v_m_s: f64,
    /// Fuel, kg.
    pub fuel_kg: f64,
    /// Achieved SMA of the goals' kind, km.
    pub sma_km: f64,
    /// Achieved eccentricity of the goals' kind.
    pub ecc: f64,
    /// Misses of every goal of the full problem at this point, goals' units.
    pub misses: Vec<f64>,
    /// `converged`, `lower bound`, `upper bound` or `not converged`.
    pub status: String,
}

/// One row of the compromise table.
#[derive(Debug, Clone, Serialize)]
pub struct SensitivityRow {
    /// Factor on the first goal's weight (1/tolerance).
    pub weight_ratio: f64,
    /// Tolerances used, goals' units.
    pub tolerances: Vec<f64>,
    /// Duration, s.
    pub duration_s: f64,
    /// Delta-V, m/s.
    #[serde(rename = "delta_v_ms")]
    pub delta_v_m_s: f64,
    /// Fuel, kg.
    pub fuel_kg: f64,
    /// Misses, goals' units.
    pub misses: Vec<f64>,
    /// Misses over the nominal tolerances.
    pub scaled_misses: Vec<f64>,
    /// The goal with the largest scaled miss under the nominal tolerances.
    pub binding_goal: String,
}

/// What `apsis target` reports (the JSON, and more).
#[derive(Debug, Clone, Serialize)]
pub struct TargetReport {
    /// The burn.
    pub burn: BurnReport,
    /// The achieved orbit.
    pub achieved: AchievedReport,
    /// Position at the goal epoch, EME2000, km.
    pub final_position_km: [f64; 3],
    /// Velocity at the goal epoch, EME2000, km/s.
    pub final_velocity_kms: [f64; 3],
    /// Mass at the goal epoch, kg.
    pub final_mass_kg: f64,
    /// Whether the corrector converged with every goal met.
    pub converged: bool,
    /// The status in detail.
    pub status: TargetStatus,
    /// One sentence: status, goal and best point.
    pub message: String,
    /// Each goal: achieved, miss, tolerance.
    pub goals: Vec<GoalOutcome>,
    /// The goal with the largest scaled miss.
    pub binding_goal: Option<String>,
    /// Its index in `goals`.
    pub binding_goal_index: Option<usize>,
    /// The impulsive seed.
    pub impulsive_seed: ImpulsiveSeed,
    /// Each goal solved alone (when there are more goals than controls).
    pub single_goal_solutions: Vec<SingleGoalSolution>,
    /// The compromise against the goal scaling.
    pub sensitivity: Vec<SensitivityRow>,
    /// Corrector history.
    pub iterations: Vec<TargetIteration>,
    /// The GMAT thrust history file.
    pub thrust_history_file: String,
    /// The CCSDS OEM predicted ephemeris.
    pub ephemeris_file: String,
    /// The JSON summary (this report).
    pub summary_json_file: String,
    /// The Markdown summary.
    pub summary_markdown_file: String,
}

/// Design the burn of `problem`'s `[target]` table and write the operations products
/// under `out_dir` (thrust history, OEM). The JSON and Markdown summaries of the
/// returned report, at the paths it names, are [`crate::report::target::write_summaries`]'s.
pub fn run_target(problem: &Problem, out_dir: &Path) -> Result<TargetReport> {
    run_target_in(
        problem,
        out_dir,
        crate::frames::convert::StateFrame::Eme2000,
    )
}

/// [`run_target`] with the predicted ephemeris `ephemeris.oem` in `frame` (`apsis target
/// --frame`; the design and every other product stay EME2000).
pub fn run_target_in(
    problem: &Problem,
    out_dir: &Path,
    frame: crate::frames::convert::StateFrame,
) -> Result<TargetReport> {
    let ctx = problem.source_path.display().to_string();
    let cfg = problem.target.as_ref().ok_or_else(|| {
        ApsisError::invalid(
            &ctx,
            "target",
            "missing",
            "`apsis target` needs a [target] table",
        )
    })?;
    let prop_cfg = problem.propulsion.as_ref().ok_or_else(|| {
        ApsisError::invalid(
            &ctx,
            "propulsion",
            "missing",
            "`apsis target` needs a [propulsion] table",
        )
    })?;
    let plan = cfg.plan(&ctx)?;
    let system = Arc::new(PropulsionSystem::new(prop_cfg)?);
    let dry_mass_kg = problem.dry_mass_kg()?;
    let fuel_kg = problem.spacecraft.total_mass_kg - dry_mass_kg;
    let end = models_end(&plan, cfg, &system, fuel_kg)?;
    let scenario = Scenario::new(problem.clone(), end)?;
    let propagator = scenario.propagator()?;
    let request = TargetRequest {
        initial: scenario.initial,
        placement: plan.placement,
        direction: plan.direction,
        goals: plan.goals.clone(),
        elements: cfg.elements,
        goal_epoch: plan.goal_epoch,
        vary_start: cfg.vary_start,
        settings: cfg.corrector,
    };
    super::validate_request(&request, dry_mass_kg)?;
    let bp = BurnProblem::new(&propagator, system.clone(), dry_mass_kg, &request)?;
    let seed = super::seed::impulsive_seed(&bp)?;
    let main = bp.correct(seed.duration_s, 0.0, cfg.corrector.method, None)?;
    let (result, ev) = bp.result(&main, seed, Some(cfg.ephemeris_step_s))?;
    let (single, sensitivity) = compromise(&bp, &main, &request, cfg)?;

    let paths = ProductPaths::new(out_dir);
    write_operations_products(problem, &scenario, frame, &paths, &result, &ev)?;
    Ok(TargetReport {
        burn: burn_report(&result),
        achieved: achieved_report(&bp, &request, &result.final_state)?,
        final_position_km: result.final_state.position_km.into(),
        final_velocity_kms: result.final_state.velocity_kms.into(),
        final_mass_kg: result.final_state.mass_kg,
        converged: result.converged(),
        status: result.status.clone(),
        message: result.message(),
        goals: result.achieved.clone(),
        binding_goal: result
            .binding_goal
            .map(|i| result.achieved[i].goal.to_string()),
        binding_goal_index: result.binding_goal,
        impulsive_seed: seed,
        single_goal_solutions: single,
        sensitivity,
        iterations: result.iterations.clone(),
        thrust_history_file: if result.duration_s > 0.0 {
            paths.thrust_history.display().to_string()
        } else {
            String::new()
        },
        ephemeris_file: paths.ephemeris.display().to_string(),
        summary_json_file: paths.summary_json.display().to_string(),
        summary_markdown_file: paths.summary_markdown.display().to_string(),
    })
}

/// The epoch the models must cover to: the goal epoch when it is given, else the
/// placement epoch plus the longest burn the fuel `fuel_kg` allows, the corrector's
/// largest start shift and [`COVERAGE_MARGIN_S`].
fn models_end(
    plan: &crate::schema::target::TargetPlan,
    cfg: &crate::schema::target::TargetConfig,
    system: &PropulsionSystem,
    fuel_kg: f64,
) -> Result<hifitime::Epoch> {
    Ok(match plan.goal_epoch {
        GoalEpoch::At(e) => e,
        GoalEpoch::BurnEnd => {
            let longest_s = time_to_burn(system, 1e-6, fuel_kg)?;
            plan.placement.epoch()
                + Duration::from_seconds(
                    longest_s + cfg.corrector.max_start_shift_s + COVERAGE_MARGIN_S,
                )
        }
    })
}

/// The compromise (module docs) when `request` has more goals than controls: each goal
/// solved alone (when `single_goal_solutions` asks) and the weight-ratio table; both
/// empty otherwise.
fn compromise(
    bp: &BurnProblem<'_>,
    main: &CorrectorOutcome,
    request: &TargetRequest,
    cfg: &crate::schema::target::TargetConfig,
) -> Result<(Vec<SingleGoalSolution>, Vec<SensitivityRow>)> {
    let n_controls = main.x.len();
    let analyse = request.goals.len() > n_controls;
    let single = if analyse && cfg.single_goal_solutions {
        single_goal_solutions(bp, main)?
    } else {
        Vec::new()
    };
    let sensitivity = if analyse {
        compromise_table(bp, main, &cfg.sensitivity_weight_ratios)?
    } else {
        Vec::new()
    };
    Ok((single, sensitivity))
}

/// Write the operations products at `paths`: the thrust history (when the burn has a
/// duration) and the predicted ephemeris of the evaluation `ev` in `frame`.
fn write_operations_products(
    problem: &Problem,
    scenario: &Scenario,
    frame: crate::frames::convert::StateFrame,
    paths: &ProductPaths,
    result: &super::TargetResult,
    ev: &super::evaluate::Evaluation,
) -> Result<()> {
    if result.duration_s > 0.0 {
        products::write_thrust_history(&paths.thrust_history, &result.execution)?;
    }
    let meta = crate::formats::oem::OemMeta {
        frame,
        ..crate::formats::oem::OemMeta::eme2000(problem.spacecraft.object(problem.name.as_deref()))
    };
    let (oem_states, _) = crate::frames::convert::states_in_frame(
        &ev.propagation.samples,
        &[],
        frame,
        Some(scenario.library.earth()),
    )?;
    products::write_ephemeris(&paths.ephemeris, &meta, &oem_states)
}

/// The designed burn as the report gives it: its times, fuel, delta-V, mean thrust
/// and tank pressures.
fn burn_report(result: &super::TargetResult) -> BurnReport {
    let exec = &result.execution;
    BurnReport {
        start_utc: format_iso_utc(result.start),
        end_utc: format_iso_utc(result.start + Duration::from_seconds(result.duration_s)),
        duration_s: result.duration_s,
        fuel_kg: exec.fuel_used_kg,
        delta_v_m_s: exec.delta_v_m_s,
        mean_thrust_per_jet_n: exec.mean_thrust_per_jet_n,
        tank_pressure_start_kpa: result.tank_pressure_start_kpa,
        tank_pressure_end_kpa: result.tank_pressure_end_kpa,
    }
}

/// The orbit reached at `final_state`: the semi-major axis and eccentricity of the
/// kind `request` targets (a measured orbit with `bp`'s propagator), and the
/// osculating and mean element sets.
fn achieved_report(
    bp: &BurnProblem<'_>,
    request: &TargetRequest,
    final_state: &crate::SpacecraftState,
) -> Result<AchievedReport> {
    let osc = GoalElements::of(final_state, ElementKind::Osculating)?;
    let mean = GoalElements::of(final_state, ElementKind::Mean)?;
    let measured = GoalElements::measure(bp.propagator, final_state, ElementKind::Measured)?;
    let chosen = match request.elements {
        ElementKind::Osculating => &osc,
        ElementKind::Mean => &mean,
        ElementKind::Measured => &measured,
    };
    Ok(AchievedReport {
        sma_km: chosen.sma_km,
        ecc: chosen.ecc,
        elements: request.elements.name(),
        epoch_utc: format_iso_utc(final_state.epoch),
        osculating: ElementSet::of(&osc),
        mean: ElementSet::of(&mean),
    })
}

/// Rows of the residual vector that belong to each goal.
fn rows_of(goals: &[GoalSpec]) -> Vec<usize> {
    let probe = GoalElements {
        sma_km: 0.0,
        ecc: 0.0,
        ecc_vector: nalgebra::Vector3::zeros(),
    };
    residuals(goals, &probe).1
}

/// Misses of `goals` from raw residual rows: the norm of the eccentricity-vector
/// rows for a zero-eccentricity goal, the row itself otherwise.
fn misses_from_rows(goals: &[GoalSpec], r: &[f64]) -> Vec<f64> {
    let rows = rows_of(goals);
    (0..goals.len())
        .map(|i| {
            let mine: Vec<f64> = rows
                .iter()
                .zip(r)
                .filter(|(g, _)| **g == i)
                .map(|(_, v)| *v)
                .collect();
            if mine.len() > 1 {
                mine.iter().map(|v| v * v).sum::<f64>().sqrt()
            } else {
                mine[0]
            }
        })
        .collect()
}

/// Re-solve with other goals or weights from the converged point and its Jacobian.
fn resolve(
    bp: &BurnProblem<'_>,
    main: &CorrectorOutcome,
    keep: &[usize],
    goals: Vec<GoalSpec>,
) -> Result<CorrectorOutcome> {
    let rows = rows_of(&bp.request.goals);
    let jac: Vec<Vec<f64>> = rows
        .iter()
        .zip(&main.jacobian)
        .filter(|(g, _)| keep.contains(g))
        .map(|(_, row)| row.clone())
        .collect();
    let shift = main.x.get(1).copied().unwrap_or(0.0);
    bp.with_goals(goals)
        .correct(main.x[0], shift, CorrectorMethod::Broyden, Some(jac))
}

/// Full-problem misses at a point found for a sub-problem: every goal needs the
/// full residual vector, so evaluate the full problem's rows from the kept ones
/// where possible, else propagate once.
fn full_misses(bp: &BurnProblem<'_>, x: &[f64]) -> Result<(Vec<f64>, GoalElements)> {
    let shift = x.get(1).copied().unwrap_or(0.0);
    let ev = bp.evaluate(x[0], shift, None)?;
    let (r, _) = residuals(&bp.request.goals, &ev.elements);
    Ok((misses_from_rows(&bp.request.goals, &r), ev.elements))
}

fn burn_numbers(bp: &BurnProblem<'_>, duration_s: f64) -> Result<(f64, f64)> {
    if duration_s <= 0.0 {
        return Ok((0.0, 0.0));
    }
    let s = simulate_burn(
        &bp.system,
        bp.request.initial.mass_kg,
        bp.dry_mass_kg,
        duration_s,
    )?;
    Ok((s.delta_v_m_s, s.fuel_used_kg))
}

fn outcome_text(out: &CorrectorOutcome) -> String {
    match (out.termination, out.active.first().copied().flatten()) {
        (Termination::Converged, None) => "converged".into(),
        (Termination::Converged, Some(super::corrector::ActiveBound::Lower)) => {
            "lower bound".into()
        }
        (Termination::Converged, Some(super::corrector::ActiveBound::Upper)) => {
            "upper bound".into()
        }
        _ => "not converged".into(),
    }
}

fn single_goal_solutions(
    bp: &BurnProblem<'_>,
    main: &CorrectorOutcome,
) -> Result<Vec<SingleGoalSolution>> {
    let goals = &bp.request.goals;
    let mut out = Vec::with_capacity(goals.len());
    for (i, g) in goals.iter().enumerate() {
        let sol = resolve(bp, main, &[i], vec![*g])?;
        let (misses, el) = full_misses(bp, &sol.x)?;
        let (dv, fuel) = burn_numbers(bp, sol.x[0])?;
        out.push(SingleGoalSolution {
            goal: g.goal.to_string(),
            duration_s: sol.x[0],
            delta_v_m_s: dv,
            fuel_kg: fuel,
            sma_km: el.sma_km,
            ecc: el.ecc,
            misses,
            status: outcome_text(&sol),
        });
    }
    Ok(out)
}

fn compromise_table(
    bp: &BurnProblem<'_>,
    main: &CorrectorOutcome,
    ratios: &[f64],
) -> Result<Vec<SensitivityRow>> {
    let goals = &bp.request.goals;
    let all: Vec<usize> = (0..goals.len()).collect();
    let mut rows = Vec::with_capacity(ratios.len());
    for &ratio in ratios {
        let mut scaled = goals.clone();
        scaled[0].tolerance /= ratio;
        let sol = if ratio == 1.0 {
            main.clone()
        } else {
            resolve(bp, main, &all, scaled.clone())?
        };
        // The corrector's last residuals are those of the returned point.
        let misses = misses_from_rows(goals, &sol.residuals);
        let scaled_misses: Vec<f64> = misses
            .iter()
            .zip(goals)
            .map(|(m, g)| m.abs() / g.tolerance)
            .collect();
        let binding = scaled_misses
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, _)| goals[i].goal.to_string())
            .unwrap_or_default();
        let (dv, fuel) = burn_numbers(bp, sol.x[0])?;
        rows.push(SensitivityRow {
            weight_ratio: ratio,
            tolerances: scaled.iter().map(|g| g.tolerance).collect(),
            duration_s: sol.x[0],
            delta_v_m_s: dv,
            fuel_kg: fuel,
            misses,
            scaled_misses,
            binding_goal: binding,
        });
    }
    Ok(rows)
}
