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
//! ## The definition used: the mean apsis
//! The short-period terms average out of the Brouwer-Lyddane mean elements
//! ([`crate::elements::mean`]), whose argument of perigee and mean anomaly describe
//! the ellipse the orbit follows over a revolution (including the slow J3 drift of
//! the eccentricity vector, which is physical). The mean perigee is where the mean
//! anomaly `M` is 0 and the mean apogee where it is `pi`; that is where an impulsive
//! tangential burn changes the opposite mean apsis most, and it is the epoch a
//! finite burn is centred on.
//!
//! ## Search
//! From the state at the earliest allowed epoch, the time to go is
//! `dt = wrap_[0, 2 pi)(M* - M) / Mdot` with Brouwer's secular mean-anomaly rate
//!
//! ```text
//! Mdot = n (1 + (3/2) J2 (Re/p)^2 sqrt(1 - e^2) (1 - (3/2) sin^2 i)),   n = sqrt(mu / a^3)
//! ```
//!
//! and the estimate is refined by propagating there with the full force model,
//! recomputing `M`, and correcting by `wrap_(-pi, pi](M* - M) / Mdot` until the step
//! is below [`EPOCH_TOL_S`]. When the mean eccentricity is below
//! [`UNDEFINED_ECC`] the apsis is undefined (a circular orbit) and the earliest
//! allowed epoch is used.

use std::f64::consts::{PI, TAU};

use hifitime::{Duration, Epoch};
use serde::{Deserialize, Serialize};

use super::config::{Apsis, ApsisDefinition};
use crate::elements::kepler::{wrap_pi, wrap_two_pi};
use crate::elements::mean::{mean_elements, BrouwerModel, MeanElements};
use crate::propagate::Propagator;
use crate::{ApsisError, Result, SpacecraftState};

/// Convergence of the apsis epoch, s: a burn centred 0.01 s off its apsis loses
/// nothing measurable (the cosine loss is below 1e-12 of the delta-V).
pub const EPOCH_TOL_S: f64 = 0.01;
/// Below this mean eccentricity the apsis is undefined: the apsides differ in
/// altitude by `2 a e < 0.14 km` and where the burn is centred no longer matters.
pub const UNDEFINED_ECC: f64 = 1e-5;
/// Most refinement steps; two or three are needed.
const MAX_ITERATIONS: usize = 20;

/// The apsis a burn is centred on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApsisFix {
    /// Epoch of the apsis.
    pub epoch: Epoch,
    /// State there (coasting, full force model).
    pub state: SpacecraftState,
    /// Mean elements there.
    pub mean: MeanElements,
    /// Whether the apsis was defined (false: circular orbit, earliest epoch used).
    pub defined: bool,
    /// Refinement steps taken.
    pub iterations: usize,
}

/// Serialisable summary of how the apsis was found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ApsisSummary {
    /// Definition used.
    pub definition: ApsisDefinition,
    /// Apsis sought.
    pub apsis: Apsis,
    /// Whether the apsis was defined.
    pub defined: bool,
    /// Mean eccentricity there.
    pub mean_ecc: f64,
    /// Mean argument of perigee there, deg.
    pub mean_argp_deg: f64,
    /// Refinement steps.
    pub iterations: usize,
}

impl ApsisFix {
    /// Summary for reports.
    pub fn summary(&self, definition: ApsisDefinition, apsis: Apsis) -> ApsisSummary {
        ApsisSummary {
            definition,
            apsis,
            defined: self.defined,
            mean_ecc: self.mean.ecc,
            mean_argp_deg: self.mean.argp_rad.to_degrees(),
            iterations: self.iterations,
        }
    }
}

/// Brouwer's secular rate of the mean anomaly, rad/s (module docs).
pub fn mean_anomaly_rate_rad_s(model: &BrouwerModel, m: &MeanElements) -> f64 {
    let n = (model.mu_km3s2 / m.sma_km.powi(3)).sqrt();
    let p = m.sma_km * (1.0 - m.ecc * m.ecc);
    let s2 = m.inc_rad.sin().powi(2);
    n * (1.0
        + 1.5
            * model.j2
            * (model.re_km / p).powi(2)
            * (1.0 - m.ecc * m.ecc).sqrt()
            * (1.0 - 1.5 * s2))
}

/// Coast `state` to `epoch` (not before it).
pub fn coast(prop: &Propagator, state: &SpacecraftState, epoch: Epoch) -> Result<SpacecraftState> {
    if epoch <= state.epoch {
        return Ok(*state);
    }
    Ok(prop.propagate(state, epoch, &[], None)?.final_state)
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
        ApsisDefinition::Mean => next_mean_apsis(prop, &base, apsis),
        ApsisDefinition::Osculating => next_osculating_apsis(prop, &base, apsis),
    }
}

fn next_mean_apsis(prop: &Propagator, base: &SpacecraftState, apsis: Apsis) -> Result<ApsisFix> {
    let model = BrouwerModel::earth();
    let m0 = mean_elements(&base.position_km, &base.velocity_kms)?;
    if m0.ecc < UNDEFINED_ECC {
        return Ok(ApsisFix {
            epoch: base.epoch,
            state: *base,
            mean: m0,
            defined: false,
            iterations: 0,
        });
    }
    let target = match apsis {
        Apsis::Perigee => 0.0,
        Apsis::Apogee => PI,
    };
    let rate = mean_anomaly_rate_rad_s(&model, &m0);
    let period_s = TAU / rate;
    let mut dt_s = wrap_two_pi(target - m0.mean_anomaly_rad) / rate;
    for iteration in 1..=MAX_ITERATIONS {
        let epoch = base.epoch + Duration::from_seconds(dt_s);
        let s = coast(prop, base, epoch)?;
        let m = mean_elements(&s.position_km, &s.velocity_kms)?;
        let step_s = wrap_pi(target - m.mean_anomaly_rad) / mean_anomaly_rate_rad_s(&model, &m);
        if step_s.abs() < EPOCH_TOL_S {
            return Ok(ApsisFix {
                epoch,
                state: s,
                mean: m,
                defined: m.ecc >= UNDEFINED_ECC,
                iterations: iteration,
            });
        }
        dt_s += step_s;
        // The apsis just before `after` is not allowed: take the next one.
        if dt_s < 0.0 {
            dt_s += period_s;
        }
    }
    Err(ApsisError::Model {
        model: "mean apsis search".into(),
        reason: format!(
            "no convergence in {MAX_ITERATIONS} steps from {} (mean e = {:.3e})",
            crate::time::format_iso_utc(base.epoch),
            m0.ecc
        ),
    })
}

fn next_osculating_apsis(
    prop: &Propagator,
    base: &SpacecraftState,
    apsis: Apsis,
) -> Result<ApsisFix> {
    let m0 = mean_elements(&base.position_km, &base.velocity_kms)?;
    let period_s = TAU / mean_anomaly_rate_rad_s(&BrouwerModel::earth(), &m0);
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
        defined: true,
        iterations: 1,
    })
}
