//! Verification of every candidate iterate (issue 10, item 4).
//!
//! The SCvx loop evaluates a plan as a chain of segments (one propagation per burn, each
//! from the state the previous one left, [`super::problem`]) with the burns at fixed epochs
//! and durations. Before the engine accepts a candidate ([`crate::scp::ScpProblem::verify`])
//! it is checked two independent ways:
//!
//! 1. **Continuous re-simulation.** The whole campaign is flown again in one propagation from
//!    the initial state with every burn scheduled, and the objective and every constraint
//!    residual are recomputed from it. Each must agree with the chained evaluation to the
//!    engine's feasibility tolerance `tol_feasibility` (scaled units,
//!    [`super::problem::Scaling`]: 0.4 of the target tolerance in altitude, 4.4 g of fuel
//!    on the bundled problem): a disagreement below it cannot change whether the
//!    point counts as feasible, one above it means the chain is not the campaign it stands
//!    for.
//! 2. **Burn-by-burn re-design.** Each burn is designed again by the single-burn
//!    differential corrector ([`crate::target`]) from that iterate's own pre-burn state (the
//!    chain's state at the previous cut-off), centred where the iterate centres it, aimed at
//!    the iterate's own burn goal: the post-burn mean value of the quantity the burn
//!    controls (the perigee altitude for a PR burn, the apogee for an AR burn; the mean
//!    semi-major axis near the circularisation kink, as the campaign targeter poses it,
//!    [`crate::campaign::CIRCULARISATION_BAND_KM`]). The corrector's duration must match
//!    the iterate's (the corrector starts from its own impulsive seed, not from the
//!    iterate's duration): the tolerance is the duration that moves the goal by the feasibility
//!    tolerance, `tol_s = tol_feasibility x alt_unit / rate`, with `rate` the burn's own
//!    change of the goal quantity per second. The corrector is given a goal tolerance ten
//!    times tighter, so its own convergence does not use up the check's tolerance.
//!
//! The final-orbit miss (continuous run against the target, km) is recorded beside it, for
//! the iteration table; it is a property of the iterate, not a verification failure (the
//! penalty handles it).
//!
//! All checks of one candidate run in parallel (rayon): the continuous run and one corrector
//! per burn are independent given the chain, whose segments come from the problem's cache.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::plan::{controlled_apsis, Apsis};
use super::problem::{CampaignProblem, CampaignRun};
use crate::constants::R_EARTH_KM;
use crate::scp::{Evaluation, Verdict};
use crate::target::{
    CorrectorSettings, ElementKind, Goal, GoalEpoch, GoalSpec, Placement, TargetRequest,
};
use crate::{Result, SpacecraftState};

/// What the verification of a campaign candidate needs besides the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerifySettings {
    /// The engine's feasibility tolerance, scaled units ([`super::problem::Scaling`]).
    pub tol_feasibility: f64,
    /// Corrector settings of the re-design (the campaign's `[campaign.targeter]`).
    pub corrector: CorrectorSettings,
}

/// One burn re-designed by the single-burn corrector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BurnCheck {
    /// Burn label.
    pub name: String,
    /// The goal given to the corrector (e.g. `perigee altitude (km) 526.1234`).
    pub goal: String,
    /// The iterate's duration, s.
    pub duration_s: f64,
    /// The corrector's duration, s.
    pub targeter_duration_s: f64,
    /// `targeter - iterate`, s.
    pub difference_s: f64,
    /// Largest accepted `|difference|`, s (module docs).
    pub tolerance_s: f64,
    /// Corrector status.
    pub status: String,
    /// Whether the check passed.
    pub passed: bool,
}

/// The verification of one candidate (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterateVerification {
    /// Fuel of the continuous run, kg.
    pub fuel_kg: f64,
    /// Final mean perigee altitude of the continuous run, km.
    pub final_perigee_alt_km: f64,
    /// Final mean apogee altitude of the continuous run, km.
    pub final_apogee_alt_km: f64,
    /// Largest miss of the final mean perigee or apogee altitude against the target, km.
    pub final_miss_km: f64,
    /// Largest violation recomputed from the continuous run (problem units).
    pub max_violation: f64,
    /// Largest difference between a continuous and a chained residual or objective
    /// (problem units); must be within `tol_feasibility`.
    pub largest_residual_difference: f64,
    /// Distance between the continuous and the segment-chained final positions, m.
    pub chain_difference_m: f64,
    /// Their fuel difference, kg.
    pub chain_fuel_difference_kg: f64,
    /// One re-design per burn that fires (calibration burns included).
    pub burns: Vec<BurnCheck>,
    /// Whether every check passed.
    pub passed: bool,
    /// The first failed check, in words.
    pub failure: Option<String>,
}

impl IterateVerification {
    /// As the engine's [`Verdict`].
    pub fn verdict(&self) -> Verdict {
        Verdict {
            passed: self.passed,
            failure: self.failure.clone(),
            record: serde_json::to_string(self).unwrap_or_default(),
        }
    }
}

/// The continuous re-simulation of `p`: the chained run recomputed from one propagation.
fn continuous(
    problem: &CampaignProblem,
    p: &[f64],
    chained: &CampaignRun,
) -> Result<(CampaignRun, f64)> {
    let model = &problem.model;
    let plan = problem.plan.with_vector(p);
    // The burns exactly as the chain flew them (a segment's ignition is clamped to the
    // previous cut-off when a candidate overlaps them by solver round-off).
    let burns: Vec<_> = chained
        .burns
        .iter()
        .zip(&plan.slots)
        .filter(|(b, _)| b.duration_s > 0.0)
        .map(|(b, slot)| crate::propagate::ScheduledBurn {
            start: b.ignition,
            duration_s: b.duration_s,
            source: model.source(slot),
        })
        .collect();
    let end = chained
        .burns
        .last()
        .map_or(model.initial.epoch, |b| b.cutoff);
    let run = model
        .propagator
        .propagate(&model.initial, end, &burns, None)?;
    let chained_end = chained
        .burns
        .last()
        .and_then(|b| b.end_state)
        .unwrap_or(model.initial);
    let chain_difference_m = 1e3 * (run.final_state.position_km - chained_end.position_km).norm();
    // The constraints again, on the continuous run's final orbit and mass (the post-burn
    // orbits are the chain's: the continuous run is sampled only at its end).
    let fin = model.final_orbit_after(&run.final_state)?;
    let mut cont = chained.clone();
    cont.final_mean = fin;
    cont.final_orbit = fin.apsides();
    cont.total_fuel_kg = model.initial.mass_kg - run.final_state.mass_kg;
    cont.final_mass_kg = run.final_state.mass_kg;
    let usable = run.final_state.mass_kg - model.dry_mass_kg - model.reserve.unusable_fuel_kg;
    cont.usable_fuel_after_kg = usable;
    cont.deorbit_fuel_kg = model
        .reserve
        .deorbit
        .deorbit_fuel_kg(&cont.final_orbit, run.final_state.mass_kg)?;
    cont.fuel_after_deorbit_kg = usable - cont.deorbit_fuel_kg;
    Ok((cont, chain_difference_m))
}

/// Largest absolute difference between two evaluations (objective and every residual).
fn largest_difference(a: &Evaluation, b: &Evaluation) -> f64 {
    let pairs = a
        .equalities
        .iter()
        .zip(&b.equalities)
        .chain(a.inequalities.iter().zip(&b.inequalities));
    pairs.fold((a.objective - b.objective).abs(), |m, (x, y)| {
        m.max((x - y).abs())
    })
}

/// The goal quantity of burn `k` and its value before (from the orbit the previous burn
/// left) and after (the iterate's own post-burn mean orbit), km.
fn own_goal(run: &CampaignRun, initial: &super::problem::MeanApsides, k: usize) -> (Goal, f64) {
    let after = &run.burns[k];
    let before = if k == 0 {
        *initial
    } else {
        super::problem::MeanApsides {
            perigee_alt_km: run.burns[k - 1].perigee_alt_km,
            apogee_alt_km: run.burns[k - 1].apogee_alt_km,
        }
    };
    let sma = |p: f64, a: f64| R_EARTH_KM + 0.5 * (p + a);
    // The altitude of the apsis the burn fires at, before the burn: near it the controlled
    // altitude stops moving with the duration (the kink), and the semi-major axis is used.
    let (controlled_after, controlled_before, h_burn) = match controlled_apsis(after.burn_type) {
        Apsis::Perigee => (
            after.perigee_alt_km,
            before.perigee_alt_km,
            before.apogee_alt_km,
        ),
        Apsis::Apogee => (
            after.apogee_alt_km,
            before.apogee_alt_km,
            before.perigee_alt_km,
        ),
    };
    let near_kink = (controlled_after - h_burn).abs() < crate::campaign::CIRCULARISATION_BAND_KM;
    if near_kink {
        let a1 = sma(after.perigee_alt_km, after.apogee_alt_km);
        let a0 = sma(before.perigee_alt_km, before.apogee_alt_km);
        (Goal::SmaKm(a1), (a1 - a0).abs())
    } else {
        let goal = match controlled_apsis(after.burn_type) {
            Apsis::Perigee => Goal::PerigeeAltKm(controlled_after),
            Apsis::Apogee => Goal::ApogeeAltKm(controlled_after),
        };
        (goal, (controlled_after - controlled_before).abs())
    }
}

/// Re-designs burn `k` of the iterate `p` (module docs, check 2).
fn redesign(
    problem: &CampaignProblem,
    settings: &VerifySettings,
    p: &[f64],
    run: &CampaignRun,
    k: usize,
) -> Result<Option<BurnCheck>> {
    let model = &problem.model;
    let plan = problem.plan.with_vector(p);
    let duration_s = run.burns[k].duration_s;
    if duration_s <= 0.0 {
        return Ok(None);
    }
    let from: SpacecraftState = if k == 0 {
        model.initial
    } else {
        run.burns[k - 1].end_state.unwrap_or(model.initial)
    };
    let start = super::problem::MeanApsides::point(&model.initial)?;
    let (goal, change) = own_goal(run, &start, k);
    let tol_km = settings.tol_feasibility * model.scaling.alt_unit_km;
    let rate_km_s = change / duration_s;
    let tolerance_s = if rate_km_s > 0.0 {
        tol_km / rate_km_s
    } else {
        f64::INFINITY
    };
    let request = TargetRequest {
        initial: from,
        placement: Placement::CentredOn(plan.centre(k)),
        direction: plan.slots[k].burn_type.direction(),
        goals: vec![GoalSpec {
            goal,
            tolerance: 0.1 * tol_km,
        }],
        elements: ElementKind::Measured,
        goal_epoch: GoalEpoch::BurnEnd,
        vary_start: false,
        settings: settings.corrector,
    };
    // The corrector's own design from its impulsive seed, knowing nothing of the iterate's
    // duration.
    let r = crate::target::design_burn(
        &model.propagator,
        model.system.clone(),
        model.dry_mass_kg,
        &request,
    )?;
    let difference_s = r.duration_s - duration_s;
    let converged = r.converged();
    Ok(Some(BurnCheck {
        name: plan.slots[k].name.clone(),
        goal: format!("{} {:.4}", goal.label(), goal.target()),
        duration_s,
        targeter_duration_s: r.duration_s,
        difference_s,
        tolerance_s,
        status: if converged {
            "converged".into()
        } else {
            r.message()
        },
        passed: converged && difference_s.abs() <= tolerance_s,
    }))
}

/// Verifies the candidate `p` of `problem` (module docs).
pub fn verify_candidate(
    problem: &CampaignProblem,
    settings: &VerifySettings,
    p: &[f64],
) -> Result<IterateVerification> {
    let model = &problem.model;
    let chained = problem.run(p)?;
    let n = chained.burns.len();
    // Task 0 is the continuous run, tasks 1..=n the burn re-designs.
    let (cont, burns): (Vec<_>, Vec<_>) = (0..=n)
        .into_par_iter()
        .map(|i| {
            if i == 0 {
                continuous(problem, p, &chained).map(|c| (Some(c), None))
            } else {
                redesign(problem, settings, p, &chained, i - 1).map(|b| (None, b))
            }
        })
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .unzip();
    let (cont, chain_difference_m) =
        cont.into_iter().flatten().next().ok_or_else(|| {
            crate::ApsisError::Numerical("verification: no continuous run".into())
        })?;
    let burns: Vec<BurnCheck> = burns.into_iter().flatten().collect();
    let eval_chain = model.evaluation(&chained);
    let eval_cont = model.evaluation(&cont);
    let diff = largest_difference(&eval_chain, &eval_cont);
    let t = &model.target;
    let final_miss_km = (cont.final_orbit.perigee_alt_km - t.perigee_alt_km)
        .abs()
        .max((cont.final_orbit.apogee_alt_km - t.apogee_alt_km).abs());
    let mut failure = None;
    if diff > settings.tol_feasibility {
        failure = Some(format!(
            "the continuous re-simulation differs from the chained evaluation by {diff:.3e} \
             (scaled units), more than the feasibility tolerance {:.1e}",
            settings.tol_feasibility
        ));
    } else if let Some(b) = burns.iter().find(|b| !b.passed) {
        failure = Some(format!(
            "{}: the single-burn corrector aimed at {} needs {:.4} s, the iterate fires {:.4} s \
             (difference {:+.4} s, tolerance {:.4} s; corrector {})",
            b.name,
            b.goal,
            b.targeter_duration_s,
            b.duration_s,
            b.difference_s,
            b.tolerance_s,
            b.status
        ));
    }
    Ok(IterateVerification {
        fuel_kg: cont.total_fuel_kg,
        final_perigee_alt_km: cont.final_orbit.perigee_alt_km,
        final_apogee_alt_km: cont.final_orbit.apogee_alt_km,
        final_miss_km,
        max_violation: eval_cont.max_violation(),
        largest_residual_difference: diff,
        chain_difference_m,
        chain_fuel_difference_kg: cont.total_fuel_kg - chained.total_fuel_kg,
        passed: failure.is_none(),
        failure,
        burns,
    })
}
