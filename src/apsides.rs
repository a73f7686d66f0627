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
//! [`impulsive_estimate`] (the vis-viva cost of moving one apsis by a tangential burn
//! at the other). The campaign, the end of life, the optimizer and the Monte Carlo
//! all use them, so they sit below all four ([`crate::layers`]); `campaign::apsis`
//! and the `campaign::` paths of these items re-export them.

use std::f64::consts::TAU;

use hifitime::Epoch;
use serde::{Deserialize, Serialize};

use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
use crate::elements::mean::{mean_elements, MeanElements};
use crate::io::config::campaign::ApsisDefinition;
pub use crate::orbit_measure::coast;
use crate::orbit_measure::{anomalistic_mean_motion_rad_s, next_measured_apsis, MeanOrbit};
pub use crate::orbit_measure::{Apsis, ApsisFix, UNDEFINED_ECC};
use crate::propagate::Propagator;
use crate::propulsion::thruster::PropulsionSystem;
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
    let base = coast(prop, state, after)?;
    match definition {
        ApsisDefinition::Mean => next_measured_apsis(prop, &base, apsis),
        ApsisDefinition::Osculating => next_osculating_apsis(prop, &base, apsis),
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
    pub delta_v_ms: f64,
    /// Fuel by the rocket equation with the current exhaust velocity, kg.
    pub fuel_kg: f64,
    /// Duration at the current mass flow, s.
    pub duration_s: f64,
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
    let v = |a: f64| (MU_EARTH_KM3S2 * (2.0 / r_burn - 1.0 / a)).max(0.0).sqrt();
    let dv_ms = (v(a_new) - v(mean.sma_km)).abs() * 1e3;
    let perf = system.performance((mass_kg - dry_mass_kg).max(0.0))?;
    let c_ms = perf.thrust_n / perf.mass_flow_kg_s;
    let fuel_kg = mass_kg * (1.0 - (-dv_ms / c_ms).exp());
    Ok(ImpulsiveEstimate {
        delta_v_ms: dv_ms,
        fuel_kg,
        duration_s: fuel_kg / perf.mass_flow_kg_s,
    })
}
