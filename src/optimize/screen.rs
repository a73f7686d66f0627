//! Feasibility screen: necessary conditions every plan must meet, checked before the
//! sequential convex programme runs.
//!
//! The SCP finds out that a problem is infeasible only by driving its exact penalty to a
//! stationary point, and on a hopeless problem (a target the reserve cannot afford) that
//! takes tens of iterations per surrogate pass, each with its finite differences: the
//! 750 km case of `tests/fixtures/optimize/unaffordable.toml` ran over 20 minutes. Two
//! conditions decide such cases at once, from quantities that hold for *every* plan:
//!
//! 1. **Delta-V capacity.** The total finite-burn delta-V `dV = int F/m dt` of the
//!    campaign is at least the Jacobi bound `dV_min` ([`super::bound::jacobi_bound`]).
//!    With `F = c mdot`, `c <= c_max` and `mdot <= mdot_max` over the fuel range, the
//!    burns deliver at most `dV_cap = c_max ln(m0 / max(m_empty, m0 - mdot_max T))`, with
//!    `T` the sum of the burns' largest durations (the calibration limits and
//!    `optimizer.max_burn_s`). `dV_min > dV_cap` names the duration limits.
//! 2. **End-of-life reserve.** The usable fuel after the deorbit is
//!    `F0 - f - D(m0 - f) - residual` for a raise costing `f` kg and a deorbit costing
//!    `D(m)` from mass `m`. Since `D` grows with the mass more slowly than the mass itself
//!    (`0 < dD/dm = D/m` for the rocket equation), the margin falls as `f` grows, so the
//!    least raise fuel `f_min` (the Jacobi bound's) gives the largest margin any plan can
//!    have. `D` is taken from the problem's own end-of-life model (targeted finite burns,
//!    full force model) flown from the target orbit at the start epoch. If that largest
//!    margin misses the reserve by more than the refusal slack, no plan can keep it.
//!
//! The second condition evaluates `D` on one state of the target orbit, at the start
//! epoch, where the real end of life starts from the plan's own final state hours to days
//! later: the slack ([`REFUSAL_SLACK_FRACTION`] of the deorbit fuel) covers that
//! difference, and a problem inside it goes to the optimizer, which ends it by its own
//! means (exit 1 naming the violated constraint).
//! Lowerings get no capacity condition (their Jacobi bound is 0: drag can do the work).

use serde::{Deserialize, Serialize};

use super::bound::JacobiBound;
use super::model::CampaignModel;
use super::Setup;
use crate::constants::MU_EARTH_KM3S2;
use crate::elements::mean::{mean_elements, mean_to_osculating, BrouwerModel, MeanElements};
use crate::{Result, SpacecraftState};

/// How far below the reserve the largest possible margin must fall before the screen
/// refuses: this fraction of the deorbit fuel, and at least [`REFUSAL_SLACK_MIN_KG`]. The
/// deorbit from the target orbit moves with the epoch and phase the campaign ends at:
/// measured on the bundled problem (291.1 kg from the constructed state at the start epoch),
/// by 0.13 kg over the phases of half an orbit, by 0.35 kg five hours later, and the
/// optimized plan's own end of life needs 0.08 kg less. 1 % (2.9 kg there) is eight
/// times the largest of those.
pub const REFUSAL_SLACK_FRACTION: f64 = 0.01;
/// Least refusal slack, kg.
pub const REFUSAL_SLACK_MIN_KG: f64 = 1.0;

/// Fuel samples over which the largest mass flow is taken.
const FLOW_SAMPLES: usize = 64;

/// What the screen found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Screen {
    /// The Jacobi bound on the campaign's finite-burn delta-V, m/s.
    pub delta_v_needed_m_s: f64,
    /// The most delta-V the burns can deliver within their duration limits, m/s.
    pub delta_v_capacity_m_s: f64,
    /// Sum of the burns' largest durations, s.
    pub burn_time_limit_s: f64,
    /// The least raise fuel (the Jacobi bound's), kg.
    pub fuel_needed_kg: f64,
    /// The end-of-life deorbit fuel from the target orbit after that least raise, kg.
    pub deorbit_fuel_kg: f64,
    /// The largest margin any plan can keep after the deorbit, kg.
    pub best_margin_kg: f64,
    /// The reserve, kg.
    pub reserve_kg: f64,
    /// Why no plan can meet the constraints, if that is what the screen shows: the
    /// constraint's name and the sentence.
    pub refusal: Option<(String, String)>,
}

/// A state on the target mean orbit at the start epoch: the start's Brouwer mean
/// inclination, node, perigee and anomaly, the target's mean semi-major axis and
/// eccentricity, and mass `mass_kg`.
pub fn target_state(model: &CampaignModel, mass_kg: f64) -> Result<SpacecraftState> {
    let s = &model.initial;
    let m = mean_elements(&s.position_km, &s.velocity_kms)?;
    let t = &model.target;
    let mean = MeanElements::new(
        t.sma_km(),
        // The mean-to-osculating map is singular at e = 0.
        (t.ae_km() / t.sma_km()).max(1e-6),
        m.inc_rad,
        m.raan_rad,
        m.argp_rad,
        m.mean_anomaly_rad,
    );
    let (r, v) = mean_to_osculating(&BrouwerModel::earth(), &mean)?.to_cartesian(MU_EARTH_KM3S2)?;
    Ok(SpacecraftState {
        epoch: s.epoch,
        position_km: r,
        velocity_kms: v,
        mass_kg,
    })
}

/// The most delta-V burns of `burn_time_s` in all can give (module docs, condition 1):
/// `c_max ln(m0 / max(m_empty, m0 - mdot_max T))`, m/s.
pub fn delta_v_capacity_m_s(
    c_max_m_s: f64,
    flow_max_kg_s: f64,
    m0_kg: f64,
    m_empty_kg: f64,
    burn_time_s: f64,
) -> f64 {
    let m_end = (m0_kg - flow_max_kg_s * burn_time_s).max(m_empty_kg);
    c_max_m_s * (m0_kg / m_end).ln()
}

/// Runs the screen of the module docs for `setup`, whose burns last at most
/// `max_durations_s`.
pub fn screen(setup: &Setup, max_durations_s: &[f64]) -> Result<Screen> {
    let model = &setup.model;
    let system = &model.system;
    let m0 = model.initial.mass_kg;
    let fuel0 = m0 - model.dry_mass_kg;
    let (mut c_max, mut flow_max) = (0.0_f64, 0.0_f64);
    for i in 0..=FLOW_SAMPLES {
        let p = system.performance(fuel0 * i as f64 / FLOW_SAMPLES as f64)?;
        c_max = c_max.max(p.exhaust_velocity_m_s());
        flow_max = flow_max.max(p.mass_flow_kg_s);
    }
    // The exhaust velocity over the whole tank: a larger one only lowers the fuel bound.
    let jacobi: JacobiBound =
        super::bound::jacobi_bound(model, &setup.jacobi_field(), &setup.surface_forces(), c_max)?;
    let burn_time_limit_s: f64 = max_durations_s.iter().sum();
    let m_empty = model.dry_mass_kg + model.reserve.unusable_fuel_kg;
    let capacity = delta_v_capacity_m_s(c_max, flow_max, m0, m_empty, burn_time_limit_s);
    let needed = jacobi.delta_v_m_s;
    let reserve_kg = model.reserve.reserve_kg;
    let mut screen = Screen {
        delta_v_needed_m_s: needed,
        delta_v_capacity_m_s: capacity,
        burn_time_limit_s,
        fuel_needed_kg: jacobi.fuel_kg,
        deorbit_fuel_kg: f64::NAN,
        best_margin_kg: f64::NAN,
        reserve_kg,
        refusal: None,
    };
    if needed > capacity {
        screen.refusal = Some((
            "burn durations".into(),
            format!(
                "the burns cannot deliver the delta-V: any plan to {:.3} x {:.3} km needs at least {needed:.3} m/s \
                 (Jacobi bound), and within their duration limits ({burn_time_limit_s:.1} s in all: the calibration \
                 limits and `optimizer.max_burn_s` = {} s) the burns give at most {capacity:.3} m/s",
                model.target.perigee_alt_km, model.target.apogee_alt_km, setup.limits.max_burn_s
            ),
        ));
        return Ok(screen);
    }
    // No margin the model can give is below minus the spacecraft's mass (the deorbit
    // fuel, flown or estimated by the rocket equation, is less than the mass): a reserve
    // below that (the trade sweep's relaxed reserve) cannot bind, and the end of life
    // from the target orbit is not flown for it.
    if reserve_kg < -m0 {
        return Ok(screen);
    }
    let after_raise = (m0 - jacobi.fuel_kg).max(m_empty);
    let eol = setup.full_eol(&target_state(model, after_raise)?)?;
    screen.deorbit_fuel_kg = eol.deorbit_fuel_kg;
    screen.best_margin_kg = eol.margin_kg;
    let slack_kg = (REFUSAL_SLACK_FRACTION * eol.deorbit_fuel_kg).max(REFUSAL_SLACK_MIN_KG);
    if eol.margin_kg < reserve_kg - slack_kg {
        screen.refusal = Some((
            "end-of-life reserve".into(),
            format!(
                "`end-of-life reserve` cannot be met by any plan: the least fuel that reaches {:.3} x {:.3} km \
                 is {:.3} kg (Jacobi bound on {needed:.3} m/s), and the deorbit from there takes {:.3} kg \
                 (the full end-of-life model from the target orbit), which leaves at most {:.3} kg: the \
                 {reserve_kg} kg reserve is missed by {:.3} kg, more than the {slack_kg:.1} kg the screen allows \
                 for where and when a campaign ends. The problem was not optimized",
                model.target.perigee_alt_km,
                model.target.apogee_alt_km,
                jacobi.fuel_kg,
                eol.deorbit_fuel_kg,
                eol.margin_kg,
                reserve_kg - eol.margin_kg
            ),
        ));
    }
    Ok(screen)
}

#[cfg(test)]
mod tests {
    use super::delta_v_capacity_m_s;

    #[test]
    fn capacity_is_the_rocket_equation_of_the_longest_burns() {
        // Constant 2169 m/s and 0.1 kg/s for 1000 s from 4356 kg: the rocket equation.
        let dv = delta_v_capacity_m_s(2169.0, 0.1, 4356.0, 4002.5, 1000.0);
        assert!(
            (dv - 2169.0 * (4356.0_f64 / 4256.0).ln()).abs() < 1e-9,
            "{dv}"
        );
        // Burns longer than the tank lasts stop at the empty mass.
        let dv = delta_v_capacity_m_s(2169.0, 0.1, 4356.0, 4002.5, 1e6);
        assert!(
            (dv - 2169.0 * (4356.0_f64 / 4002.5).ln()).abs() < 1e-9,
            "{dv}"
        );
        // No burn time, no delta-V.
        assert_eq!(delta_v_capacity_m_s(2169.0, 0.1, 4356.0, 4002.5, 0.0), 0.0);
    }
}
