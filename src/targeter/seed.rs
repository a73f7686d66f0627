//! The impulsive seed (paper, Section 2.4: "a impulsive targeting problem that
//! dovetails as an initial guess to the finite burn targeting solution").
//!
//! At the burn epoch the velocity changes by `dV u` (u the burn direction there) and
//! the mass by the rocket equation `m0 (1 - exp(-dV / c))` with the exhaust velocity
//! `c = T / mdot` at the current fuel; the orbit is then propagated with the same
//! force model to the goal epoch and the same weighted goals are solved for the one
//! control `dV`. The first guess comes from the Gauss variational equations of a
//! near-circular orbit for a tangential impulse (Vallado, 4th ed., eq. 9-24):
//! `da = 2 a^2 v dV / mu`, `de = 2 dV / v` at an apsis, and a change of
//! `4 a dV / v` in the opposite apsis radius.
//!
//! The finite burn's duration is the blow-down burn with the same delta-V
//! ([`crate::propulsion::burn_for_delta_v`]).

use super::corrector::{self, Control};
use super::evaluate::{residuals, BurnProblem, GoalElements};
use super::{Goal, GoalEpoch, ImpulsiveSeed};
use crate::constants::MU_EARTH_KM3S2;
use crate::elements::kepler::KeplerianElements;
use crate::propulsion::burn::{burn_for_delta_v, delta_v_for_fuel_m_s, fuel_for_delta_v_kg};
use crate::{Result, SpacecraftState};

/// Smallest seed delta-V converted into a finite burn, m/s; below it the seed burn
/// has zero length.
const MIN_SEED_DELTA_V_MS: f64 = 1e-9;

/// Solve the impulsive problem and convert it into a finite-burn duration.
pub fn impulsive_seed(problem: &BurnProblem<'_>) -> Result<ImpulsiveSeed> {
    let req = &problem.request;
    let epoch = req.placement.epoch();
    let at_burn = if epoch > problem.coast.epoch {
        problem
            .propagator
            .propagate(&problem.coast, epoch, &[], None)?
            .final_state
    } else {
        problem.coast
    };
    let fuel_kg = at_burn.mass_kg - problem.dry_mass_kg;
    let reserve = req.settings.fuel_reserve_kg;
    let c_ms = problem.system.performance(fuel_kg)?.exhaust_velocity_m_s();
    let (d_upper_s, _) = problem.duration_upper_s();
    // The largest impulse: all usable fuel at the initial exhaust velocity, but
    // no more than the duration bound allows.
    let dv_tank = delta_v_for_fuel_m_s(at_burn.mass_kg, (fuel_kg - reserve).max(0.0), c_ms)?;
    let apply = |dv_ms: f64| -> Result<GoalElements> {
        let u = req
            .direction
            .to_eme2000(&at_burn.position_km, &at_burn.velocity_kms)?;
        // The corrector's finite differences probe just outside [0, dv_tank]; a
        // small negative impulse is a retrograde kick and costs fuel like its size.
        let fuel = fuel_for_delta_v_kg(at_burn.mass_kg, dv_ms.abs(), c_ms)?;
        let kicked = SpacecraftState {
            velocity_kms: at_burn.velocity_kms + u * (dv_ms * 1e-3),
            mass_kg: at_burn.mass_kg - fuel,
            ..at_burn
        };
        let end = match req.goal_epoch {
            GoalEpoch::BurnEnd => kicked,
            GoalEpoch::At(e) => {
                problem
                    .propagator
                    .propagate(&kicked, e, &[], None)?
                    .final_state
            }
        };
        GoalElements::measure(problem.propagator, &end, req.elements)
    };
    let s = &req.settings;
    let guess = gauss_guess_ms(&at_burn, &req.goals[0].goal).clamp(0.0, dv_tank);
    let control = Control {
        value: guess,
        lower: 0.0,
        upper: dv_tank,
        scale: 1.0,
        max_step: s.impulsive_max_step_ms,
        fd_step: s.impulsive_fd_step_ms,
        tolerance: s.impulsive_step_tolerance_ms,
    };
    let f = |x: &[f64]| Ok(residuals(&req.goals, &apply(x[0])?).0);
    let out = corrector::solve(
        &f,
        &[control],
        &problem.weights(),
        s.method,
        s.max_iterations,
        s.line_search_halvings,
        None,
    )?;
    let delta_v_ms = out.x[0];
    let converged = out.termination == corrector::Termination::Converged;
    if delta_v_ms < MIN_SEED_DELTA_V_MS {
        return Ok(ImpulsiveSeed {
            delta_v_ms,
            duration_s: 0.0,
            fuel_kg: 0.0,
            converged,
        });
    }
    let (duration_s, fuel) = match burn_for_delta_v(
        &problem.system,
        at_burn.mass_kg,
        problem.dry_mass_kg,
        delta_v_ms,
    ) {
        Ok(b) => (b.duration_s.min(d_upper_s), b.fuel_used_kg),
        // More delta-V than the blow-down tank gives: start from the longest burn.
        Err(_) => (d_upper_s, fuel_kg - reserve),
    };
    Ok(ImpulsiveSeed {
        delta_v_ms,
        duration_s,
        fuel_kg: fuel,
        converged,
    })
}

/// First guess of the size of a tangential impulse, m/s (module docs). Its sign is
/// dropped: the direction is fixed, and a goal the burn moves away from ends on the
/// lower bound anyway.
fn gauss_guess_ms(state: &SpacecraftState, goal: &Goal) -> f64 {
    let Ok(k) =
        KeplerianElements::from_cartesian(&state.position_km, &state.velocity_kms, MU_EARTH_KM3S2)
    else {
        return 0.0;
    };
    let v = state.velocity_kms.norm();
    let a = k.sma_km;
    let dv_kms = match *goal {
        Goal::SmaKm(t) => (t - a) * MU_EARTH_KM3S2 / (2.0 * a * a * v),
        Goal::Ecc(t) => (k.ecc - t).abs() * v / 2.0,
        Goal::PerigeeAltKm(t) => (t - k.perigee_altitude_km()) * v / (4.0 * a),
        Goal::ApogeeAltKm(t) => (t - k.apogee_altitude_km()) * v / (4.0 * a),
    };
    (dv_kms * 1e3).abs()
}
