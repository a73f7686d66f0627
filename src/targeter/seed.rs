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
const MIN_SEED_DELTA_V_M_S: f64 = 1e-9;

/// Solve the impulsive problem and convert it into a finite-burn duration.
pub fn impulsive_seed(problem: &BurnProblem<'_>) -> Result<ImpulsiveSeed> {
    let req = &problem.request;
    let at_burn = state_at_burn(problem)?;
    let fuel_kg = at_burn.mass_kg - problem.dry_mass_kg;
    let reserve = req.settings.fuel_reserve_kg;
    let c_m_s = problem.system.performance(fuel_kg)?.exhaust_velocity_m_s();
    let (d_upper_s, _) = problem.duration_upper_s();
    // The largest impulse: all usable fuel at the initial exhaust velocity, but
    // no more than the duration bound allows.
    let dv_tank = delta_v_for_fuel_m_s(at_burn.mass_kg, (fuel_kg - reserve).max(0.0), c_m_s)?;
    let apply = |dv_m_s: f64| -> Result<GoalElements> {
        let u = req
            .direction
            .to_eme2000(&at_burn.position_km, &at_burn.velocity_kms)?;
        let kicked = kick(&at_burn, &u, dv_m_s, c_m_s)?;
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
    let guess = gauss_guess_m_s(&at_burn, &req.goals[0].goal).clamp(0.0, dv_tank);
    let control = Control {
        value: guess,
        lower: 0.0,
        upper: dv_tank,
        scale: 1.0,
        max_step: s.impulsive_max_step_m_s,
        fd_step: s.impulsive_fd_step_m_s,
        tolerance: s.impulsive_step_tolerance_m_s,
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
    let converged = out.termination == corrector::Termination::Converged;
    Ok(finite_seed(
        problem,
        at_burn.mass_kg,
        out.x[0],
        converged,
        d_upper_s,
        fuel_kg - reserve,
    ))
}

/// The state at the burn epoch: the coast state propagated there when the epoch is
/// later, else the coast state itself.
fn state_at_burn(problem: &BurnProblem<'_>) -> Result<SpacecraftState> {
    let epoch = problem.request.placement.epoch();
    Ok(if epoch > problem.coast.epoch {
        problem
            .propagator
            .propagate(&problem.coast, epoch, &[], None)?
            .final_state
    } else {
        problem.coast
    })
}

/// `state` after an impulse of `dv_m_s` along the unit vector `u`: the velocity
/// changes by `dV u` and the mass by the rocket equation at exhaust velocity `c_m_s`.
fn kick(
    state: &SpacecraftState,
    u: &nalgebra::Vector3<f64>,
    dv_m_s: f64,
    c_m_s: f64,
) -> Result<SpacecraftState> {
    // The corrector's finite differences probe just outside [0, dv_tank]; a
    // small negative impulse is a retrograde kick and costs fuel like its size.
    let fuel = fuel_for_delta_v_kg(state.mass_kg, dv_m_s.abs(), c_m_s)?;
    Ok(SpacecraftState {
        velocity_kms: state.velocity_kms + u * (dv_m_s * 1e-3),
        mass_kg: state.mass_kg - fuel,
        ..*state
    })
}

/// The seed from the solved impulse `delta_v_m_s` at mass `mass_kg`: the blow-down
/// burn with that delta-V, at most `d_upper_s` long; the longest burn (with
/// `usable_fuel_kg`) when the tank cannot give it; no burn below
/// [`MIN_SEED_DELTA_V_M_S`].
fn finite_seed(
    problem: &BurnProblem<'_>,
    mass_kg: f64,
    delta_v_m_s: f64,
    converged: bool,
    d_upper_s: f64,
    usable_fuel_kg: f64,
) -> ImpulsiveSeed {
    if delta_v_m_s < MIN_SEED_DELTA_V_M_S {
        return ImpulsiveSeed {
            delta_v_m_s,
            duration_s: 0.0,
            fuel_kg: 0.0,
            converged,
        };
    }
    let (duration_s, fuel) =
        match burn_for_delta_v(&problem.system, mass_kg, problem.dry_mass_kg, delta_v_m_s) {
            Ok(b) => (b.duration_s.min(d_upper_s), b.fuel_used_kg),
            // More delta-V than the blow-down tank gives: start from the longest burn.
            Err(_) => (d_upper_s, usable_fuel_kg),
        };
    ImpulsiveSeed {
        delta_v_m_s,
        duration_s,
        fuel_kg: fuel,
        converged,
    }
}

/// First guess of the size of a tangential impulse, m/s (module docs). Its sign is
/// dropped: the direction is fixed, and a goal the burn moves away from ends on the
/// lower bound anyway.
fn gauss_guess_m_s(state: &SpacecraftState, goal: &Goal) -> f64 {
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

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn a_kick_moves_the_velocity_along_u_and_spends_fuel_by_the_rocket_equation() {
        let state = SpacecraftState {
            epoch: hifitime::Epoch::from_gregorian_utc_at_midnight(2026, 1, 1),
            position_km: Vector3::new(7000.0, 0.0, 0.0),
            velocity_kms: Vector3::new(0.0, 7.5, 0.0),
            mass_kg: 100.0,
        };
        let u = Vector3::new(0.0, 1.0, 0.0);
        let c = 2000.0;
        let k = kick(&state, &u, 10.0, c).unwrap();
        assert!((k.velocity_kms.y - 7.51).abs() < 1e-12);
        assert_eq!(k.position_km, state.position_km);
        assert_eq!(k.epoch, state.epoch);
        // m1 = m0 exp(-dV / c).
        assert!((k.mass_kg - 100.0 * (-10.0f64 / c).exp()).abs() < 1e-12);
        // A retrograde kick costs fuel like its size.
        let back = kick(&state, &u, -10.0, c).unwrap();
        assert!((back.velocity_kms.y - 7.49).abs() < 1e-12);
        assert!((back.mass_kg - k.mass_kg).abs() < 1e-12);
    }
}
