//! What `apsis optimize` reports ([`OptimizeReport`]): the evaluate document of the plan,
//! the hand design beside it (and the optimum at the hand design's own final orbit), the
//! lower bound and the status that reconciles them (module docs of [`super`], step 5).

use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::bound::LowerBound;
use super::plan::{seconds_between, Plan};
use super::problem::{CampaignRun, DeorbitModel, TargetOrbit};
use super::status::{final_status, status_name};
use super::*;
use crate::campaign::report::CampaignReport;
use crate::orbit_measure::MeanApsides;
use crate::scp::ScpStatus;
use crate::Result;

/// The hand design's numbers, from `apsis evaluate` on the same problem.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    /// Total fuel, kg.
    pub total_fuel_kg: f64,
    /// Total finite-burn delta-V, m/s.
    #[serde(rename = "total_delta_v_ms")]
    pub total_delta_v_m_s: f64,
    /// Usable fuel after the deorbit, kg.
    pub margin_kg: Option<f64>,
    /// First ignition to last cut-off, s.
    pub campaign_length_s: f64,
    /// Final mean perigee altitude, km.
    pub final_perigee_alt_km: f64,
    /// Final mean apogee altitude, km.
    pub final_apogee_alt_km: f64,
    /// Fuel of the optimizer run to the hand design's own final orbit (like for like), kg.
    pub optimized_fuel_at_equal_orbit_kg: Option<f64>,
    /// Status of that run (`unverified` when its plan failed the independent verification:
    /// its fuel is then not given).
    pub equal_orbit_status: Option<String>,
    /// The independent verification of that run's plan ([`super::verify::verify_plan`]).
    #[serde(default)]
    pub equal_orbit_verification: Option<Verification>,
}

/// Optimized plan against the hand design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Optimized minus hand fuel, kg (negative: the optimizer saves fuel).
    pub fuel_difference_kg: f64,
    /// Optimized (to the hand design's final orbit) minus hand fuel, kg.
    pub fuel_difference_equal_orbit_kg: Option<f64>,
    /// Optimized minus hand delta-V, m/s.
    #[serde(rename = "delta_v_difference_ms")]
    pub delta_v_difference_m_s: f64,
    /// Optimized minus hand reserve margin, kg.
    pub margin_difference_kg: Option<f64>,
    /// Optimized minus hand campaign length, s.
    pub campaign_length_difference_s: f64,
}

/// Timing and work.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Whole `run_optimize`, s.
    // Timings are in the run log (`run.log`), not in the results: a re-run on the
    // same inputs leaves the results byte for byte unchanged.
    #[serde(skip_serializing, default)]
    pub wall_time_s: f64,
    /// The optimization (seed excluded), s.
    #[serde(skip_serializing, default)]
    pub optimize_time_s: f64,
    /// Clarabel time, s.
    #[serde(skip_serializing, default)]
    pub solver_time_s: f64,
    /// Campaign evaluations.
    pub evaluations: usize,
    /// Segment propagations done.
    pub segments_propagated: usize,
    /// Segment results reused from the cache.
    pub segments_reused: usize,
}

/// One burn of the optimized plan in the paper's Table 2 columns, plus its epochs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanRow {
    /// Label.
    pub name: String,
    /// `"PR"` ...
    #[serde(rename = "type")]
    pub burn_type: String,
    /// Post-burn mean perigee altitude, km.
    pub post_perigee_alt_km: f64,
    /// Post-burn mean apogee altitude, km.
    pub post_apogee_alt_km: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Fuel, kg.
    pub fuel_kg: f64,
    /// Finite-burn delta-V, m/s.
    #[serde(rename = "delta_v_ms")]
    pub delta_v_m_s: f64,
    /// Mean thrust per jet, N.
    pub mean_thrust_per_jet_n: f64,
    /// Ignition, UTC.
    pub ignition_utc: String,
    /// Centre, UTC.
    pub centre_utc: String,
    /// Cut-off, UTC.
    pub cutoff_utc: String,
    /// Orbit number of the reference apsis.
    pub revolution: u32,
    /// Offset of the centre from the reference (seed) apsis, orbits.
    pub offset_orbits: f64,
    /// The same in seconds.
    pub offset_s: f64,
}

/// What `apsis optimize` reports: the evaluate document of the optimized plan, plus the
/// optimizer's status, log, baseline and bound.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct OptimizeReport {
    /// The campaign evaluate document of the optimized plan.
    #[serde(flatten)]
    pub evaluation: CampaignReport,
    /// `converged`, `infeasible`, `max-iterations`, `trust-region-collapsed`,
    /// `solver-failure` or `evaluation-failure`.
    pub status: String,
    /// How it ended, in one sentence (names the constraint and the miss when infeasible).
    pub statement: String,
    /// Where the template came from.
    pub template: String,
    /// The target orbit.
    pub target: TargetOrbit,
    /// The optimized plan, Table 2 columns plus epochs.
    pub plan: Vec<PlanRow>,
    /// The iteration log.
    pub iterations: Vec<IterationLog>,
    /// The hand design, when the template is one and its evaluation ran.
    pub baseline: Option<Baseline>,
    /// Why the hand design could not be evaluated, if it could not (the optimized result
    /// stands on its own).
    pub baseline_error: Option<String>,
    /// Whether the returned plan passed the independent verification
    /// ([`super::verify::verify_plan`]; `None`: not run, for a problem the screen refused).
    pub verified: Option<bool>,
    /// That verification's figures.
    pub verification: Option<Verification>,
    /// The process exit code this report maps to: 0 when the status is `converged` (the
    /// loop converged, the plan is verified and the re-simulated plan breaks no constraint
    /// of `constraint_violations` or the band), else 1.
    pub exit_code: i32,
    /// Optimized against hand design.
    pub comparison: Option<Comparison>,
    /// The lower bound, kg: the Jacobi (rotating-frame energy) bound in the full force
    /// model through the rocket equation ([`bound`]).
    pub lower_bound_fuel_kg: f64,
    /// Its derivation.
    pub lower_bound: LowerBound,
    /// Optimized fuel over the bound, minus one (fraction).
    pub excess_over_bound: f64,
    /// The targeter polish.
    pub polish: Vec<PolishRecord>,
    /// Whether the polished plan was kept.
    pub polish_kept: bool,
    /// The deorbit surrogate used in the loop, and its calibration.
    pub reserve_model: String,
    /// Surrogate calibration passes.
    pub surrogate_passes: usize,
    /// The starts of the multi-start run.
    pub starts: Vec<StartSummary>,
    /// Timing.
    pub timing: Timing,
    /// The schedule search and the operational-window check, when the problem sets
    /// either ([`super::schedule`], [`super::windows`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schedule: Option<super::schedule::ScheduleSummary>,
}

/// The Table 2 rows of a simulated plan.
pub fn plan_rows(plan: &Plan, run: &CampaignRun) -> Vec<PlanRow> {
    (0..plan.len())
        .map(|k| {
            let b = &run.burns[k];
            let s = &plan.slots[k];
            PlanRow {
                name: s.name.clone(),
                burn_type: crate::schema::campaign::burn_type_code(s.burn_type).into(),
                post_perigee_alt_km: b.perigee_alt_km,
                post_apogee_alt_km: b.apogee_alt_km,
                duration_s: b.duration_s,
                fuel_kg: b.fuel_used_kg,
                delta_v_m_s: b.delta_v_m_s,
                mean_thrust_per_jet_n: b.mean_thrust_per_jet_n,
                ignition_utc: crate::time::format_iso_utc(b.ignition),
                centre_utc: crate::time::format_iso_utc(plan.centre(k)),
                cutoff_utc: crate::time::format_iso_utc(b.cutoff),
                revolution: s.revolution,
                offset_orbits: plan.offsets_orbits[k],
                offset_s: plan.offsets_orbits[k] * s.period_s,
            }
        })
        .collect()
}

/// The hand design of the problem, if its template is one (`apsis evaluate`).
pub fn hand_design(setup: &Setup) -> Result<Option<CampaignReport>> {
    if setup.campaign.is_none() {
        return Ok(None);
    }
    Ok(Some(crate::campaign::evaluate(&setup.problem)?.0))
}

/// Length of a campaign report: first ignition to last cut-off, s.
fn report_length_s(r: &CampaignReport) -> Result<f64> {
    match (r.burns.first(), r.burns.last()) {
        (Some(a), Some(b)) => Ok(seconds_between(
            crate::time::parse_epoch(&a.start_utc)?,
            crate::time::parse_epoch(&b.end_utc)?,
        )),
        _ => Ok(0.0),
    }
}

/// Builds the report of an optimization (evaluate document, baseline, bound).
pub fn report(setup: &Setup, opt: &Optimized, clock: Instant) -> Result<OptimizeReport> {
    report_with(setup, opt, clock, None)
}

/// [`report`] with the hand design already evaluated (`hand`, [`hand_design`]'s answer;
/// `None`: evaluated here). The re-simulated plan and the lower bound are computed beside
/// the plan optimized to the hand design's orbit, one a core.
pub fn report_with(
    setup: &Setup,
    opt: &Optimized,
    clock: Instant,
    hand: Option<Result<Option<CampaignReport>>>,
) -> Result<OptimizeReport> {
    // A hand design that cannot be evaluated is reported beside the optimum, never in
    // place of it.
    let (hand, baseline_error) = match hand.unwrap_or_else(|| hand_design(setup)) {
        Ok(h) => (h, None),
        Err(e) => (None, Some(e.to_string())),
    };
    let model = &setup.model;
    let (ours, theirs) = rayon::join(
        || -> Result<_> {
            let (evaluation, _) = output::evaluate_plan(setup, &opt.plan, &opt.eol)?;
            Ok((evaluation, lower_bound_of(setup, opt)?))
        },
        || {
            hand.as_ref()
                .map(|h| against_hand_design(setup, opt, h))
                .transpose()
        },
    );
    let ((evaluation, lower), compared) = (ours?, theirs?);
    let (baseline, comparison) = match compared {
        None => (None, None),
        Some((b, c)) => (Some(b), Some(c)),
    };
    let (status, statement) = final_status(opt, &evaluation);
    Ok(OptimizeReport {
        exit_code: if status == "converged" { 0 } else { 1 },
        status,
        statement,
        baseline_error,
        verified: opt.verification.as_ref().map(|v| v.passed),
        verification: opt.verification.clone(),
        template: setup.template.source.clone(),
        target: model.target,
        plan: plan_rows(&opt.plan, &opt.run),
        iterations: opt.iterations.clone(),
        baseline,
        comparison,
        excess_over_bound: opt.run.total_fuel_kg / lower.bound_fuel_kg - 1.0,
        lower_bound_fuel_kg: lower.bound_fuel_kg,
        lower_bound: lower,
        polish: opt.polish.clone(),
        polish_kept: opt.polish_kept,
        reserve_model: format!(
            "{}; verified with the full EOL model (targeted finite burns)",
            super::run::surrogate(model, &setup.eol.perigee_steps_km, opt.surrogate_bias_kg).name()
        ),
        surrogate_passes: opt.passes,
        starts: Vec::new(),
        timing: Timing {
            wall_time_s: clock.elapsed().as_secs_f64(),
            optimize_time_s: opt.wall_time_s,
            solver_time_s: opt.outcome.solve_time_s,
            evaluations: opt.n_evaluations,
            segments_propagated: opt.segments.0,
            segments_reused: opt.segments.1,
        },
        schedule: None,
        evaluation,
    })
}

/// The independent lower bound of the optimum ([`bound::lower_bound`]) from the start
/// orbit as every other orbit is read, with the hand design's apsidal goal steps when
/// the template has any.
fn lower_bound_of(setup: &Setup, opt: &Optimized) -> Result<LowerBound> {
    let model = &setup.model;
    // The start orbit as every other orbit is read: measured over the two orbits after it.
    let start = crate::orbit_measure::measure(&model.propagator, &model.initial)?
        .orbit
        .apsides();
    let target = MeanApsides {
        perigee_alt_km: model.target.perigee_alt_km,
        apogee_alt_km: model.target.apogee_alt_km,
    };
    let steps: Vec<MeanApsides> = setup
        .campaign
        .as_ref()
        .map(|c| {
            c.burns
                .iter()
                .filter(|b| {
                    b.perigee_alt_km.is_some()
                        && b.apogee_alt_km.is_some()
                        && b.duration_s.is_none()
                })
                .map(|b| MeanApsides {
                    perigee_alt_km: b.perigee_alt_km.unwrap_or_default(),
                    apogee_alt_km: b.apogee_alt_km.unwrap_or_default(),
                })
                .collect()
        })
        .unwrap_or_default();
    bound::lower_bound(
        model,
        &start,
        &target,
        &opt.run.burns,
        (!steps.is_empty()).then_some(steps.as_slice()),
        bound::full_model_impulsive(model, &model.target)?,
        &setup.jacobi_field(),
        &setup.surface_forces(),
    )
}

/// The hand design `h` beside the optimum: its figures, with the plan optimized to its
/// own final orbit ([`equal_orbit_run`]), and the differences.
fn against_hand_design(
    setup: &Setup,
    opt: &Optimized,
    h: &CampaignReport,
) -> Result<(Baseline, Comparison)> {
    let length = report_length_s(h)?;
    let equal = if setup.config.compare_at_equal_orbit && matches!(opt.status, ScpStatus::Converged)
    {
        Some(equal_orbit_run(setup, opt, h))
    } else {
        None
    };
    let b = Baseline {
        total_fuel_kg: h.total_fuel_kg,
        total_delta_v_m_s: h.total_delta_v_m_s,
        margin_kg: h.eol.as_ref().map(|e| e.margin_kg),
        campaign_length_s: length,
        final_perigee_alt_km: h.final_orbit.perigee_alt_km,
        final_apogee_alt_km: h.final_orbit.apogee_alt_km,
        optimized_fuel_at_equal_orbit_kg: equal.as_ref().map(|e| e.0).filter(|f| f.is_finite()),
        equal_orbit_status: equal.as_ref().map(|e| e.1.clone()),
        equal_orbit_verification: equal.and_then(|e| e.2),
    };
    let c = Comparison {
        fuel_difference_kg: opt.run.total_fuel_kg - h.total_fuel_kg,
        fuel_difference_equal_orbit_kg: b
            .optimized_fuel_at_equal_orbit_kg
            .map(|f| f - h.total_fuel_kg),
        delta_v_difference_m_s: opt.run.total_delta_v_m_s - h.total_delta_v_m_s,
        margin_difference_kg: b.margin_kg.map(|m| opt.eol.margin_kg - m),
        campaign_length_difference_s: opt.run.campaign_length_s - length,
    };
    Ok((b, c))
}

/// The optimum re-optimized to the hand design's final orbit (like for like): its fuel
/// (NaN unless verified), status (`unverified` for a converged plan that failed the
/// verification, `failed: ...` for an error) and verification.
fn equal_orbit_run(
    setup: &Setup,
    opt: &Optimized,
    h: &CampaignReport,
) -> (f64, String, Option<Verification>) {
    let t = TargetOrbit {
        perigee_alt_km: h.final_orbit.perigee_alt_km,
        apogee_alt_km: h.final_orbit.apogee_alt_km,
        tolerance_km: setup.model.target.tolerance_km,
    };
    let mut s = setup.with_target(t);
    // A warm start: the target moves by metres, so the re-optimization begins
    // with the trust region the converged run ended with.
    if let Some(last) = opt.outcome.iterations.last() {
        s.scp.trust_radius_initial = last.trust_radius.min(s.scp.trust_radius_initial);
    }
    // The same run as the main one (polish, verified iterates, the full
    // verification of the plan), so that the comparison is like for like.
    s.config.compare_at_equal_orbit = false;
    // Its propagation is the main run's (only the target differs): it starts on the main
    // run's cached segments, its first values and Jacobian already computed.
    match super::run::optimize_sharing(&s, &opt.scp_plan, opt.segment_cache.clone()) {
        Ok(o) => {
            let verified = o.verification.as_ref().is_some_and(|v| v.passed);
            let status = match status_name(&o.status) {
                "converged" if !verified => "unverified".to_string(),
                other => other.to_string(),
            };
            let fuel = if verified {
                o.run.total_fuel_kg
            } else {
                f64::NAN
            };
            (fuel, status, o.verification)
        }
        Err(e) => (f64::NAN, format!("failed: {e}"), None),
    }
}
