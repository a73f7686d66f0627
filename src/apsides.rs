//! Where to burn: the next perigee or apogee of a near-circular LEO orbit under J2.
//!
//! ## Why not the osculating apsis
//! The osculating apsides are the zeros of `r . v`. Under J2 the radius carries a
//! short-period oscillation at twice the argument of latitude, of amplitude about
//! `(J2/4) (Re/a)^2 a sin^2 i`, 0.3 km at Fermi's 25.6 deg (Brouwer 1959, section
//! 8), on top of the `a e` of the orbit-averaged ellipse. The radial velocity it
//! adds shifts the zeros of `r . v` away from the geometric apsis of the mean
//! ellipse by roughly `2 x 0.3 km / (a e)` rad at worst. Measured with J2 alone
//! (`tests/campaign_eol.rs`): on the 506 x 526 km orbit (`a e` = 10 km) the
//! osculating perigee sits 27-41 s (2 deg) from the mean one; on a 526 x 527 km
//! orbit (`a e` = 3.5 km, what is left after a circularising burn) about 260 s
//! (16 deg); with `a e` below about 0.6 km `r . v` can vanish four times per
//! revolution and "the" osculating apsis stops existing. The goals are mean
//! altitudes, so the burn belongs at the apsis of the mean ellipse.
//!
//! ## The definition used: the apsis of the measured orbit
//! The goals are mean altitudes of the measured orbit ([`crate::orbit_measure`]), so the
//! burn belongs at the apsis of that orbit: where the Brouwer mean longitude reaches the
//! measured longitude of perigee (or that plus `pi`). The search itself lives in
//! [`crate::orbit_measure::next_measured_apsis`] (one implementation for the campaign, the
//! end of life, the optimizer's seed and the Monte Carlo); it converges at any
//! eccentricity, and below [`UNDEFINED_ECC`] it says the apsis line is not defined.
//! This module adds the osculating definition (zeros of `r . v`) and report summaries.
//!
//! ## Also here: what the mean apsides say
//! [`OrbitSummary`] (the mean perigee and apogee altitudes of a state, for reports) and
//! the vis-viva cost of moving one apsis by a tangential burn at the other: the speeds
//! ([`vis_viva_speed_kms`], [`apsis_speed_kms`]), [`impulsive_estimate`] from mean
//! elements with the rocket equation (the campaign, the end of life and the Monte
//! Carlo) and [`apsidal_delta_v_m_s`] from mean apsis altitudes (the optimizer's seed;
//! its bounds use [`apsis_speed_kms`]). They sit below all four users ([`crate::layers`]).

use std::f64::consts::TAU;

use hifitime::Epoch;
use serde::{Deserialize, Serialize};

use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
use crate::elements::mean::{mean_elements, MeanElements};
use crate::orbit_measure::coast;
use crate::orbit_measure::{anomalistic_mean_motion_rad_s, next_measured_apsis_sampled, MeanOrbit};
use crate::orbit_measure::{Apsis, ApsisFix, MeanApsides};
use crate::propagate::Propagator;
use crate::propulsion::thruster::PropulsionSystem;
use crate::schema::campaign::ApsisDefinition;
use crate::{ApsisError, Result, SpacecraftState};

/// Serialisable summary of how the apsis was found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ApsisSummary {
    /// Definition used.
    pub definition: ApsisDefinition,
    /// Apsis sought.
    pub apsis: Apsis,
    /// Whether the apsis line was defined (measured e >= 1e-6); when false the burn
    /// sits at a deterministic but physically arbitrary point of a circular orbit.
    pub defined: bool,
    /// Measured mean eccentricity.
    pub mean_ecc: f64,
    /// Measured mean argument of perigee, deg.
    pub mean_argp_deg: f64,
    /// Newton corrections.
    pub iterations: usize,
}

/// Summary for reports.
pub fn summary(fix: &ApsisFix, definition: ApsisDefinition, apsis: Apsis) -> ApsisSummary {
    ApsisSummary {
        definition,
        apsis,
        defined: fix.defined,
        mean_ecc: fix.measured.ecc(),
        mean_argp_deg: (fix.measured.lon_perigee_rad() - fix.mean.raan_rad)
            .rem_euclid(TAU)
            .to_degrees(),
        iterations: fix.iterations,
    }
}

/// The first apsis at or after `after` (`state` is at or before `after`).
pub fn next_apsis(
    prop: &Propagator,
    state: &SpacecraftState,
    apsis: Apsis,
    after: Epoch,
    definition: ApsisDefinition,
) -> Result<ApsisFix> {
    Ok(next_apsis_sampled(prop, state, apsis, after, definition)?.0)
}

/// [`next_apsis`], also returning states on the coast from `after` towards the apsis, in
/// time order (the first at `after`): the measurement window's samples for the mean
/// apsis, the state at `after` alone for the osculating one. A burn centred on the apsis
/// can start its design from the latest of them before its ignition
/// ([`crate::orbit_measure::latest_at_or_before`]) instead of coasting `state` again.
pub fn next_apsis_sampled(
    prop: &Propagator,
    state: &SpacecraftState,
    apsis: Apsis,
    after: Epoch,
    definition: ApsisDefinition,
) -> Result<(ApsisFix, Vec<SpacecraftState>)> {
    let base = coast(prop, state, after)?;
    match definition {
        ApsisDefinition::Mean => next_measured_apsis_sampled(prop, &base, apsis),
        ApsisDefinition::Osculating => Ok((next_osculating_apsis(prop, &base, apsis)?, vec![base])),
    }
}

fn next_osculating_apsis(
    prop: &Propagator,
    base: &SpacecraftState,
    apsis: Apsis,
) -> Result<ApsisFix> {
    let m0 = mean_elements(&base.position_km, &base.velocity_kms)?;
    let period_s = TAU / anomalistic_mean_motion_rad_s(m0.sma_km, m0.ecc, m0.inc_rad);
    let found = prop.next_apsis(base, apsis == Apsis::Apogee, 2.0 * period_s)?;
    let s = found.ok_or_else(|| ApsisError::Model {
        model: "osculating apsis search".into(),
        reason: format!(
            "no {} within two orbits of {}",
            apsis.name(),
            crate::time::format_iso_utc(base.epoch)
        ),
    })?;
    Ok(ApsisFix {
        epoch: s.epoch,
        state: s,
        mean: mean_elements(&s.position_km, &s.velocity_kms)?,
        measured: MeanOrbit::point(&s)?,
        defined: true,
        period_s,
        iterations: 1,
    })
}

/// Mean (Brouwer-Lyddane) perigee and apogee altitudes of an orbit at an epoch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OrbitSummary {
    /// Epoch, UTC ISO 8601.
    pub epoch_utc: String,
    /// Mean perigee altitude above 6378.1363 km, km.
    pub perigee_alt_km: f64,
    /// Mean apogee altitude, km.
    pub apogee_alt_km: f64,
    /// Mean semi-major axis, km.
    pub sma_km: f64,
    /// Mean eccentricity.
    pub ecc: f64,
    /// Mean inclination, deg.
    pub inc_deg: f64,
    /// Total mass, kg.
    pub mass_kg: f64,
}

/// The mean orbit of a state, for reports.
pub fn orbit_summary(state: &SpacecraftState, m: &MeanElements) -> OrbitSummary {
    OrbitSummary {
        epoch_utc: crate::time::format_iso_utc(state.epoch),
        perigee_alt_km: m.perigee_altitude_km(),
        apogee_alt_km: m.apogee_altitude_km(),
        sma_km: m.sma_km,
        ecc: m.ecc,
        inc_deg: m.inc_rad.to_degrees(),
        mass_kg: state.mass_kg,
    }
}

/// Impulsive estimate of a tangential burn at one apsis that moves the other.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpulsiveEstimate {
    /// Delta-V, m/s.
    pub delta_v_m_s: f64,
    /// Fuel by the rocket equation with the current exhaust velocity, kg.
    pub fuel_kg: f64,
    /// Duration at the current mass flow, s.
    pub duration_s: f64,
}

/// Vis-viva speed at radius `r_km` on an orbit of semi-major axis `sma_km`, km/s:
/// `sqrt(mu (2/r - 1/a))`, 0 where the radius lies beyond the orbit's reach (and for a
/// NaN radicand: `f64::max` drops it).
pub fn vis_viva_speed_kms(r_km: f64, sma_km: f64) -> f64 {
    (MU_EARTH_KM3S2 * (2.0 / r_km - 1.0 / sma_km))
        .max(0.0)
        .sqrt()
}

/// Speed at apsis radius `r_km` of the orbit whose other apsis is `r_other_km`, km/s:
/// vis-viva with `a = (r + r_other)/2` written as `sqrt(mu (2/r - 2/(r + r_other)))`,
/// unclamped (the optimizer's seed and bounds; equal bit for bit to
/// [`vis_viva_speed_kms`] at `a = 0.5 (r + r_other)` wherever the radicand is positive,
/// NaN where that one is 0).
pub fn apsis_speed_kms(r_km: f64, r_other_km: f64) -> f64 {
    (MU_EARTH_KM3S2 * (2.0 / r_km - 2.0 / (r_km + r_other_km))).sqrt()
}

/// Impulsive delta-V of a burn of `burn_type` at its apsis (the opposite of the one it
/// controls) that takes the controlled apsis of the point mean orbit `orbit` to
/// `goal_alt_km`, m/s: `dV = |v(r; R + h*) - v(r; r_other)|` ([`apsis_speed_kms`]). The
/// optimizer's impulsive seed uses it; [`impulsive_estimate`] is the same vis-viva step
/// taken from mean elements (`a`, `e`) rather than mean apsis altitudes, so the two are
/// not interchangeable bit for bit.
pub fn apsidal_delta_v_m_s(
    burn_type: crate::propulsion::burn::BurnType,
    orbit: &MeanApsides,
    goal_alt_km: f64,
) -> f64 {
    let (here, other) = match crate::schema::campaign::burn_apsis(burn_type) {
        Apsis::Apogee => (orbit.apogee_alt_km, orbit.perigee_alt_km),
        Apsis::Perigee => (orbit.perigee_alt_km, orbit.apogee_alt_km),
    };
    let r = R_EARTH_KM + here;
    1e3 * (apsis_speed_kms(r, R_EARTH_KM + goal_alt_km) - apsis_speed_kms(r, R_EARTH_KM + other))
        .abs()
}

/// Vis-viva estimate of the burn that sets the mean `changed` apsis to altitude
/// `goal_alt_km` by firing at the opposite apsis: `dV = |v(a') - v(a)|` at that
/// apsis radius `r_b`, `v(a) = sqrt(mu (2/r_b - 1/a))`, `a' = (r_b + R + h*)/2`.
pub fn impulsive_estimate(
    system: &PropulsionSystem,
    dry_mass_kg: f64,
    mean: &MeanElements,
    changed: Apsis,
    goal_alt_km: f64,
    mass_kg: f64,
) -> Result<ImpulsiveEstimate> {
    let r_burn = match changed {
        Apsis::Perigee => mean.sma_km * (1.0 + mean.ecc),
        Apsis::Apogee => mean.sma_km * (1.0 - mean.ecc),
    };
    let a_new = 0.5 * (r_burn + R_EARTH_KM + goal_alt_km);
    let v = |a: f64| vis_viva_speed_kms(r_burn, a);
    let dv_m_s = (v(a_new) - v(mean.sma_km)).abs() * 1e3;
    let perf = system.performance((mass_kg - dry_mass_kg).max(0.0))?;
    let c_m_s = perf.thrust_n / perf.mass_flow_kg_s;
    let fuel_kg = mass_kg * (1.0 - (-dv_m_s / c_m_s).exp());
    Ok(ImpulsiveEstimate {
        delta_v_m_s: dv_m_s,
        fuel_kg,
        duration_s: fuel_kg / perf.mass_flow_kg_s,
    })
}

/// How far (km) a goal may lie on the wrong side of the orbit a burn is planned to
/// start from before [`check_burn_directions`] refuses the campaign. The planned
/// chain (each goal met, each fixed-duration burn by vis-viva) ignores the drift
/// between burns (drag, the J3 eccentricity cycle: a few tenths of a km over days),
/// so a goal closer than this is left to the flight, which checks the burn against
/// its real pre-burn orbit ([`wrong_way`] with the targeter's tolerance).
pub const PLANNED_DIRECTION_MARGIN_KM: f64 = 1.0;

/// Why a burn of `burn_type` cannot reach `goal_km` on its controlled altitude from
/// an orbit of mean `perigee_km` x `apogee_km`, or None when it can: a raise (PR/AR,
/// posigrade) only lifts the altitude it controls and a lowering (PL/AL, retrograde)
/// only lowers it (vis-viva: a tangential impulse at one apsis moves the other the
/// way of the impulse). `margin_km` is the slack allowed before the goal counts as
/// the other way.
pub fn wrong_way(
    burn_type: crate::propulsion::burn::BurnType,
    goal_km: f64,
    perigee_km: f64,
    apogee_km: f64,
    margin_km: f64,
    whence: &str,
) -> Option<String> {
    use crate::propulsion::burn::BurnType as T;
    use crate::schema::campaign::{burn_type_code, controlled_apsis};
    let controlled = controlled_apsis(burn_type);
    let now_km = match controlled {
        Apsis::Perigee => perigee_km,
        Apsis::Apogee => apogee_km,
    };
    let raise = matches!(burn_type, T::PeriapsisRaise | T::ApoapsisRaise);
    let against_km = if raise {
        now_km - goal_km
    } else {
        goal_km - now_km
    };
    (against_km > margin_km).then(|| {
        let (verb, other) = if raise {
            ("lower", if controlled == Apsis::Perigee { "PL" } else { "AL" })
        } else {
            ("raise", if controlled == Apsis::Perigee { "PR" } else { "AR" })
        };
        format!(
            "a {} burn ({}) cannot {verb} the {} altitude: its goal {goal_km:.3} km lies {against_km:.3} km {} the {now_km:.3} km of the {perigee_km:.3} x {apogee_km:.3} km orbit (mean perigee x apogee; {whence}) it starts from; use type = \"{other}\", or remove the burn",
            burn_type_code(burn_type),
            if raise { "posigrade" } else { "retrograde" },
            controlled.name(),
            if raise { "below" } else { "above" },
        )
    })
}

/// Refuse a campaign with a goal burn whose goal lies the other way (issue 28 item
/// 1), before any burn is flown: the same check in every command that flies the
/// `[campaign]` burns (evaluate, eol, optimize, montecarlo). The orbit each burn
/// starts from is the planned one: the initial mean orbit `start`, then each goal
/// burn's controlled altitude at its goal (the burn point staying where it is), and
/// each fixed-duration burn's vis-viva effect (`dV = c ln(m0/m1)` at the current
/// mass flow, tangential at the burn apsis). An operations-plan burn
/// (`ignition_epoch`) ends the check: its effect depends on where it fires.
pub fn check_burn_directions(
    ctx: &str,
    burns: &[crate::schema::campaign::BurnSpec],
    start: &MeanElements,
    system: &PropulsionSystem,
    dry_mass_kg: f64,
    mass_kg: f64,
) -> Result<()> {
    use crate::schema::campaign::{burn_apsis, controlled_apsis};
    let (mut perigee_km, mut apogee_km) = (start.perigee_altitude_km(), start.apogee_altitude_km());
    let mut mass_kg = mass_kg;
    for (i, b) in burns.iter().enumerate() {
        if b.ignition_epoch.is_some() {
            return Ok(());
        }
        let burn_point_km = match burn_apsis(b.burn_type) {
            Apsis::Perigee => perigee_km,
            Apsis::Apogee => apogee_km,
        };
        let far_km = match (b.duration_s, b.controlled_goal_km()) {
            (_, Some(goal_km)) => {
                let planned = if i == 0 {
                    "the initial orbit".to_string()
                } else {
                    format!("the initial orbit after burns 1-{i} as planned")
                };
                if let Some(why) = wrong_way(
                    b.burn_type,
                    goal_km,
                    perigee_km,
                    apogee_km,
                    PLANNED_DIRECTION_MARGIN_KM,
                    &planned,
                ) {
                    let key = match controlled_apsis(b.burn_type) {
                        Apsis::Perigee => "perigee_alt_km",
                        Apsis::Apogee => "apogee_alt_km",
                    };
                    return Err(ApsisError::invalid(
                        ctx,
                        format!("campaign.burns[{i}].{key}"),
                        goal_km,
                        format!("{why}; nothing was flown"),
                    ));
                }
                goal_km
            }
            (Some(duration_s), None) => {
                let perf = system.performance((mass_kg - dry_mass_kg).max(0.0))?;
                let fuel_kg = (perf.mass_flow_kg_s * duration_s).min(mass_kg - dry_mass_kg);
                let dv_kms =
                    1e-3 * perf.exhaust_velocity_m_s() * (mass_kg / (mass_kg - fuel_kg)).ln();
                mass_kg -= fuel_kg;
                let r_b = R_EARTH_KM + burn_point_km;
                let a = R_EARTH_KM + 0.5 * (perigee_km + apogee_km);
                let v = vis_viva_speed_kms(r_b, a);
                let signed = if matches!(
                    b.burn_type,
                    crate::propulsion::burn::BurnType::PeriapsisRaise
                        | crate::propulsion::burn::BurnType::ApoapsisRaise
                ) {
                    dv_kms
                } else {
                    -dv_kms
                };
                let v1 = (v + signed).max(0.0);
                let inv_a1 = 2.0 / r_b - v1 * v1 / MU_EARTH_KM3S2;
                if inv_a1 <= 0.0 {
                    return Ok(()); // escape: nothing left to plan against
                }
                2.0 / inv_a1 - r_b - R_EARTH_KM
            }
            (None, None) => return Ok(()),
        };
        perigee_km = burn_point_km.min(far_km);
        apogee_km = burn_point_km.max(far_km);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::propulsion::burn::BurnType;

    /// Vis-viva against the hand computation of Table 2's burn 5 (PR at the 563 km apogee
    /// of a 526 x 563 km orbit, raising the perigee to 563 km): sqrt(mu/r) - v_a.
    #[test]
    fn apsidal_delta_v_is_vis_viva() {
        let orbit = MeanApsides {
            perigee_alt_km: 526.0,
            apogee_alt_km: 563.0,
        };
        let dv = apsidal_delta_v_m_s(BurnType::PeriapsisRaise, &orbit, 563.0);
        let (rp, ra) = (R_EARTH_KM + 526.0, R_EARTH_KM + 563.0);
        let hand = 1e3
            * ((MU_EARTH_KM3S2 / ra).sqrt()
                - (MU_EARTH_KM3S2 * (2.0 / ra - 2.0 / (ra + rp))).sqrt());
        assert!((dv - hand).abs() < 1e-9, "{dv} vs {hand}");
        // Table 2 lists 10.142 m/s finite for this burn; the impulse is within 0.02 m/s.
        assert!((dv - 10.142).abs() < 0.02, "{dv}");
    }

    /// On a circular orbit both forms give the circular speed `sqrt(mu/r)`, and at the
    /// apsis of an ellipse the apsis form is vis-viva at `a = (r + r_other)/2`, bit for bit.
    #[test]
    fn apsis_speed_is_vis_viva_at_the_mean_radius() {
        let r = R_EARTH_KM + 500.0;
        let circular = (MU_EARTH_KM3S2 / r).sqrt();
        assert!((apsis_speed_kms(r, r) - circular).abs() < 1e-12);
        assert!((vis_viva_speed_kms(r, r) - circular).abs() < 1e-12);
        for (r, r_other) in [(6884.0, 6904.0), (6904.0, 6884.0), (6700.0, 42164.0)] {
            assert_eq!(
                apsis_speed_kms(r, r_other).to_bits(),
                vis_viva_speed_kms(r, 0.5 * (r + r_other)).to_bits()
            );
        }
        // Beyond the orbit's reach (r > 2a) the clamped form is 0.
        assert_eq!(vis_viva_speed_kms(3.0 * r, r), 0.0);
    }
}
