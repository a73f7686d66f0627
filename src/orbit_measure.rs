//! One way to measure an orbit: the mean semi-major axis, eccentricity vector and mean
//! apsis altitudes of a state, as every part of apsis reads them (campaign goals and
//! reports, the optimizer's target and band rows, the end of life, the Monte Carlo and
//! the targeter goals).
//!
//! ## Why a point value is not enough
//! The Brouwer-Lyddane mean elements ([`crate::elements::mean`]) remove the first-order
//! short-period terms of J2 only. In the 70x70 field the tesseral harmonics (chiefly the
//! `m = 1, 2` terms at frequencies `k n - m w_E` close to the orbital harmonics) and the
//! second-order J2 terms stay in them: at 563 km the Brouwer mean semi-major axis read at
//! one instant swings about 320 m peak to peak over a day (`tests/orbit_measure.rs`). A
//! goal read from such a value depends on where it is read, and an optimizer can time a
//! cut-off against the swing and "beat" the two-impulse minimum.
//!
//! ## The definition
//! The measured orbit of a state `x(t0)` is the weighted average of the Brouwer-Lyddane
//! mean elements of the full-model coast that follows it,
//!
//! ```text
//! q_bar(t0) = sum_i w_i q(t0 + t_i) / sum_i w_i,    w(t) = sin^2(pi t / W),   0 <= t <= W
//! ```
//!
//! for `q = a, e cos(w + W), e sin(w + W)` (the equinoctial eccentricity vector, smooth
//! through `e = 0`), with `W` = [`WINDOW_ORBITS`] anomalistic periods sampled at
//! [`SAMPLES_PER_ORBIT`] points per orbit. The apsis altitudes are `a (1 -+ e) - R_e`
//! above the equatorial radius (the convention of the paper's Table 2).
//!
//! ## The choice of window
//! - *Averaging the Brouwer elements rather than the osculating ones*: Brouwer's theory
//!   has already removed the km-sized J2 terms analytically, so what the window must
//!   suppress is the 100-m residual, not the 10-km J2 oscillation; the average agrees
//!   with Brouwer's at first order (the short-period terms have zero mean over the mean
//!   anomaly), so targets written as Brouwer mean altitudes keep their meaning.
//! - *A Hann (raised-cosine) window over two orbits*: a rectangle over one period nulls
//!   the exact orbital harmonics but the tesseral terms sit at `k n - m w_E`, off them by
//!   `m / 15` of the mean motion, where a rectangle keeps about 6 % of the amplitude; the
//!   Hann window's side lobes fall as `1/f^3`, and over two orbits it keeps below 0.5 % at
//!   `2 n - 2 w_E` and about 3 % at `n - w_E` (measured result in the module test).
//! - *Following the epoch*, not centred on it: the orbit after a cut-off is measured on
//!   the coast after it, so no choice of cut-off time can gain from a swing, and no state
//!   before the epoch is needed (the propagator runs forward only).
//!
//! The measure includes the drag decay over half the window (a few m at 563 km); it is
//! the orbit the spacecraft flies in the two orbits after the epoch.
//!
//! ## Cost
//! One coast of [`WINDOW_ORBITS`] orbits per measurement. Callers that propagate the
//! coast anyway can pass its samples to [`measure_samples`].
//!
//! ## Where the apsides are, at any eccentricity
//! A burn that moves one apsis is centred on the other ([`Apsis`]). The apsis of the
//! measured orbit is where the Brouwer mean longitude `lambda = W + w + M` (smooth and
//! well defined at `e = 0`, unlike `w` and `M` apart) reaches the measured longitude of
//! perigee `varpi = atan2(e_y, e_x)` (perigee) or `varpi + pi` (apogee):
//!
//! ```text
//! g(t) = wrap(lambda(t) - varpi(t) - M*) = 0,   M* = 0 (perigee) or pi (apogee),
//! varpi(t) = varpi_bar + (dw/dt + dW/dt)_J2 (t - t_c)
//! ```
//!
//! with `varpi_bar` the measured value at the window centre `t_c` and the secular J2
//! apsidal and nodal rates (Brouwer 1959) carrying it to `t`. Newton's method on `g`
//! with the anomalistic mean motion as slope converges in two or three corrections
//! whatever the eccentricity, because neither `lambda` nor the measured `varpi` is
//! ill-conditioned at small `e`. The point Brouwer `M` used before was: at `e ~ 1e-5`
//! the tesseral short-period terms (about `5e-5` in `e`) turn `w` and `M` around
//! within a revolution and the search did not converge.
//!
//! Below [`UNDEFINED_ECC`] the measured eccentricity vector is at the level of what
//! the window leaves of the short-period terms, and the "apsis" is a deterministic but
//! physically arbitrary point of the orbit: the burn is then placed by argument of
//! latitude relative to that direction, the fix says `defined = false`, and reports
//! say that a PR/AR label on such an orbit names the burn's direction and goal only.

use std::f64::consts::TAU;

use hifitime::{Duration, Epoch, TimeScale};
use serde::{Deserialize, Serialize};

use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
use crate::elements::kepler::{wrap_pi, wrap_two_pi};
use crate::elements::mean::{mean_elements, MeanElements, J2_EARTH_GMAT};
use crate::propagate::Propagator;
use crate::{ApsisError, Result, SpacecraftState};

/// Length of the averaging window, anomalistic orbits.
pub const WINDOW_ORBITS: f64 = 2.0;
/// Samples per orbit in the window (the Hann sum is exact for harmonics below half of it).
pub const SAMPLES_PER_ORBIT: usize = 36;

/// The in-plane mean orbit: semi-major axis and the eccentricity vector in equinoctial
/// form `(e cos(w + W), e sin(w + W))`, smooth through `e = 0` where the apsis altitudes
/// `a (1 -+ |e|)` have a kink.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeanOrbit {
    /// Mean semi-major axis, km.
    pub sma_km: f64,
    /// `e cos(argp + raan)`.
    pub ex: f64,
    /// `e sin(argp + raan)`.
    pub ey: f64,
}

/// Mean apsis altitudes of an orbit, km.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeanApsides {
    /// Mean perigee altitude, km.
    pub perigee_alt_km: f64,
    /// Mean apogee altitude, km.
    pub apogee_alt_km: f64,
}

impl MeanApsides {
    /// Brouwer-Lyddane mean apsides of one state (a point value, [`MeanOrbit::point`]).
    pub fn point(state: &SpacecraftState) -> Result<Self> {
        Ok(MeanOrbit::point(state)?.apsides())
    }
}

impl MeanOrbit {
    /// Brouwer-Lyddane mean orbit of one state (a point value: it keeps the tesseral
    /// short-period terms; see the module docs).
    pub fn point(state: &SpacecraftState) -> Result<Self> {
        let m = mean_elements(&state.position_km, &state.velocity_kms)?;
        let lon = m.argp_rad + m.raan_rad;
        Ok(Self {
            sma_km: m.sma_km,
            ex: m.ecc * lon.cos(),
            ey: m.ecc * lon.sin(),
        })
    }

    /// Eccentricity.
    pub fn ecc(&self) -> f64 {
        self.ex.hypot(self.ey)
    }

    /// Longitude of perigee `argp + raan`, rad (meaningless when `ecc` is 0).
    pub fn lon_perigee_rad(&self) -> f64 {
        self.ey.atan2(self.ex)
    }

    /// Mean apsis altitudes `a (1 -+ e) - R_e`.
    pub fn apsides(&self) -> MeanApsides {
        let e = self.ecc();
        MeanApsides {
            perigee_alt_km: self.sma_km * (1.0 - e) - R_EARTH_KM,
            apogee_alt_km: self.sma_km * (1.0 + e) - R_EARTH_KM,
        }
    }
}

/// Convergence of an apsis epoch, s: a burn centred 1 ms off its apsis loses nothing
/// measurable (the cosine loss is below 1e-12 of the delta-V).
pub const APSIS_EPOCH_TOL_S: f64 = 1e-3;
/// Below this measured eccentricity the apsis line is not defined (module docs): the
/// apsides differ in altitude by `2 a e < 14 m`, what the window leaves of the
/// short-period terms.
pub const UNDEFINED_ECC: f64 = 1e-6;
/// Most Newton corrections of an apsis search (two or three are needed).
const APSIS_MAX_CORRECTIONS: usize = 12;

/// The two apsides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Apsis {
    /// Perigee (mean anomaly 0).
    Perigee,
    /// Apogee (mean anomaly pi).
    Apogee,
}

impl Apsis {
    /// The other apsis.
    pub fn opposite(self) -> Self {
        match self {
            Self::Perigee => Self::Apogee,
            Self::Apogee => Self::Perigee,
        }
    }

    /// Lower-case name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Perigee => "perigee",
            Self::Apogee => "apogee",
        }
    }

    /// Mean anomaly at the apsis, rad.
    pub fn mean_anomaly_rad(self) -> f64 {
        match self {
            Self::Perigee => 0.0,
            Self::Apogee => std::f64::consts::PI,
        }
    }
}

/// A measured orbit: the mean orbit and the window it was averaged over.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// The averaged mean orbit.
    pub orbit: MeanOrbit,
    /// Start of the window (the epoch measured).
    pub epoch: Epoch,
    /// Length of the window, s.
    pub window_s: f64,
    /// The state at the end of the window (where a caller may continue coasting).
    pub end_state: SpacecraftState,
}

/// Secular rate of the mean anomaly under J2 (Brouwer 1959), rad/s:
/// `n (1 + 3/2 J2 (Re/p)^2 sqrt(1 - e^2) (1 - 3/2 sin^2 i))`.
pub fn anomalistic_mean_motion_rad_s(sma_km: f64, ecc: f64, inc_rad: f64) -> f64 {
    let n = (MU_EARTH_KM3S2 / sma_km.powi(3)).sqrt();
    let p = sma_km * (1.0 - ecc * ecc);
    let s2 = inc_rad.sin().powi(2);
    n * (1.0
        + 1.5
            * J2_EARTH_GMAT
            * (R_EARTH_KM / p).powi(2)
            * (1.0 - ecc * ecc).sqrt()
            * (1.0 - 1.5 * s2))
}

/// Coast `state` forward to `epoch` with no burns (no step when `epoch` is not after it).
pub fn coast(prop: &Propagator, state: &SpacecraftState, epoch: Epoch) -> Result<SpacecraftState> {
    if epoch <= state.epoch {
        return Ok(*state);
    }
    Ok(prop.propagate(state, epoch, &[], None)?.final_state)
}

/// Anomalistic period of the Brouwer mean elements of `state`, s.
pub fn anomalistic_period_s(state: &SpacecraftState) -> Result<f64> {
    let m = mean_elements(&state.position_km, &state.velocity_kms)?;
    Ok(TAU / anomalistic_mean_motion_rad_s(m.sma_km, m.ecc, m.inc_rad))
}

/// Length of the window that measures `state`, s.
pub fn window_s(state: &SpacecraftState) -> Result<f64> {
    Ok(WINDOW_ORBITS * anomalistic_period_s(state)?)
}

/// Measures the orbit of `state` by coasting it over the window (module docs).
pub fn measure(prop: &Propagator, state: &SpacecraftState) -> Result<Measurement> {
    Ok(measure_with_samples(prop, state)?.0)
}

/// [`measure`], also returning the window's samples (the first is `state`).
fn measure_with_samples(
    prop: &Propagator,
    state: &SpacecraftState,
) -> Result<(Measurement, Vec<SpacecraftState>)> {
    let w_s = window_s(state)?;
    let step_s = w_s / (WINDOW_ORBITS * SAMPLES_PER_ORBIT as f64);
    let run = prop.propagate(
        state,
        state.epoch + Duration::from_seconds(w_s),
        &[],
        Some(step_s),
    )?;
    let orbit = measure_samples(&run.samples, w_s)?;
    Ok((
        Measurement {
            orbit,
            epoch: state.epoch,
            window_s: w_s,
            end_state: run.final_state,
        },
        run.samples,
    ))
}

/// Brouwer mean elements of `state` whose semi-major axis, eccentricity and argument of
/// perigee are those of the measured orbit (the node, inclination and mean longitude
/// stay the point values): what reports and the impulsive estimates read.
pub fn measured_mean_elements(prop: &Propagator, state: &SpacecraftState) -> Result<MeanElements> {
    let mut m = mean_elements(&state.position_km, &state.velocity_kms)?;
    let o = measure(prop, state)?.orbit;
    let lambda = m.raan_rad + m.argp_rad + m.mean_anomaly_rad;
    m.sma_km = o.sma_km;
    m.ecc = o.ecc();
    m.argp_rad = wrap_two_pi(o.lon_perigee_rad() - m.raan_rad);
    m.mean_anomaly_rad = wrap_two_pi(lambda - m.raan_rad - m.argp_rad);
    Ok(m)
}

/// Secular J2 rate of the longitude of perigee `dw/dt + dW/dt`, rad/s (Brouwer 1959):
/// `(3/4) n J2 (Re/p)^2 (4 - 5 sin^2 i - 2 cos i)`.
pub fn perigee_longitude_rate_rad_s(sma_km: f64, ecc: f64, inc_rad: f64) -> f64 {
    let n = (MU_EARTH_KM3S2 / sma_km.powi(3)).sqrt();
    let p = sma_km * (1.0 - ecc * ecc);
    let k = 0.75 * n * J2_EARTH_GMAT * (R_EARTH_KM / p).powi(2);
    k * (4.0 - 5.0 * inc_rad.sin().powi(2) - 2.0 * inc_rad.cos())
}

/// An apsis of the measured orbit (module docs, "Where the apsides are").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApsisFix {
    /// Epoch of the apsis.
    pub epoch: Epoch,
    /// State there (coasting, full force model).
    pub state: SpacecraftState,
    /// Brouwer mean elements of that state (a point value).
    pub mean: MeanElements,
    /// The orbit measured from where the search started.
    pub measured: MeanOrbit,
    /// Whether the apsis line is defined (measured `e >= UNDEFINED_ECC`).
    pub defined: bool,
    /// Anomalistic period there, s.
    pub period_s: f64,
    /// Newton corrections taken.
    pub iterations: usize,
}

/// The first apsis of the measured orbit at or after `base` (module docs). Costs one
/// measurement window and a few short coasts from its samples.
pub fn next_measured_apsis(
    prop: &Propagator,
    base: &SpacecraftState,
    apsis: Apsis,
) -> Result<ApsisFix> {
    Ok(next_measured_apsis_sampled(prop, base, apsis)?.0)
}

/// [`next_measured_apsis`], also returning the states the search integrated: the
/// window's samples from `base` on, in time order. A caller that flies on from a point
/// before the apsis starts from the latest of them instead of coasting `base` again.
pub fn next_measured_apsis_sampled(
    prop: &Propagator,
    base: &SpacecraftState,
    apsis: Apsis,
) -> Result<(ApsisFix, Vec<SpacecraftState>)> {
    let (meas, samples) = measure_with_samples(prop, base)?;
    let orbit = meas.orbit;
    let m0 = mean_elements(&base.position_km, &base.velocity_kms)?;
    let varpi_rate = perigee_longitude_rate_rad_s(orbit.sma_km, orbit.ecc(), m0.inc_rad);
    let t_c_s = 0.5 * meas.window_s;
    let target_rad =
        |t_s: f64| orbit.lon_perigee_rad() + varpi_rate * (t_s - t_c_s) + apsis.mean_anomaly_rad();
    let lambda = |m: &MeanElements| m.raan_rad + m.argp_rad + m.mean_anomaly_rad;
    let rate =
        |m: &MeanElements| anomalistic_mean_motion_rad_s(m.sma_km, m.ecc.min(0.5), m.inc_rad);
    let t0 = base.epoch.to_time_scale(TimeScale::TAI);
    let elapsed = |s: &SpacecraftState| (s.epoch.to_time_scale(TimeScale::TAI) - t0).to_seconds();
    // First estimate: forward from `base` to where `g` next vanishes.
    let mut dt_s = wrap_two_pi(target_rad(0.0) - lambda(&m0)) / rate(&m0);
    for iteration in 1..=APSIS_MAX_CORRECTIONS {
        // Coast from the last window sample at or before the estimate (the window
        // covers two orbits, the apsis is within one of them).
        let start = samples
            .iter()
            .rev()
            .find(|s| elapsed(s) <= dt_s)
            .unwrap_or(base);
        let epoch = base.epoch + Duration::from_seconds(dt_s);
        let s = if epoch <= start.epoch {
            *start
        } else {
            prop.propagate(start, epoch, &[], None)?.final_state
        };
        let m = mean_elements(&s.position_km, &s.velocity_kms)?;
        let step_s = wrap_pi(target_rad(dt_s) - lambda(&m)) / rate(&m);
        if step_s.abs() < APSIS_EPOCH_TOL_S {
            let fix = ApsisFix {
                epoch,
                state: s,
                mean: m,
                measured: orbit,
                defined: orbit.ecc() >= UNDEFINED_ECC,
                period_s: TAU / rate(&m),
                iterations: iteration,
            };
            return Ok((fix, samples));
        }
        dt_s += step_s;
        // An apsis just before `base` is not allowed: take the next one.
        if dt_s < 0.0 {
            dt_s += TAU / rate(&m);
        }
    }
    Err(ApsisError::Numerical(format!(
        "{} search from {}: no convergence in {APSIS_MAX_CORRECTIONS} corrections (measured e = {:.2e})",
        apsis.name(),
        crate::time::format_iso_utc(base.epoch),
        orbit.ecc()
    )))
}

/// The latest of `states` (in time order) at or before `epoch`.
pub fn latest_at_or_before(states: &[SpacecraftState], epoch: Epoch) -> Option<SpacecraftState> {
    states.iter().rev().find(|s| s.epoch <= epoch).copied()
}

/// The mean orbit of the first `window_s` seconds of a sampled coast (samples in time
/// order, the first at the epoch measured, spaced evenly enough for the Hann sum).
pub fn measure_samples(samples: &[SpacecraftState], window_s: f64) -> Result<MeanOrbit> {
    let first = samples.first().ok_or_else(|| {
        ApsisError::Numerical("orbit measure: no samples in the averaging window".into())
    })?;
    let t0 = first.epoch.to_time_scale(TimeScale::TAI);
    let mut points = Vec::new();
    for s in samples {
        let t_s = (s.epoch.to_time_scale(TimeScale::TAI) - t0).to_seconds();
        if t_s > window_s * (1.0 + 1e-9) {
            break;
        }
        points.push((t_s, MeanOrbit::point(s)?));
    }
    measure_points(&points, window_s)
}

/// [`measure_samples`] from the samples' point values already computed: `(t_s, point)`
/// with `t_s` the time after the first sample, s (a caller that measures at many epochs
/// of one coast converts each sample once).
pub fn measure_points(points: &[(f64, MeanOrbit)], window_s: f64) -> Result<MeanOrbit> {
    let (mut wsum, mut a, mut ex, mut ey) = (0.0, 0.0, 0.0, 0.0);
    let mut used = 0usize;
    let t0 = points.first().map_or(0.0, |p| p.0);
    for (t, m) in points {
        let t_s = t - t0;
        if t_s > window_s * (1.0 + 1e-9) {
            break;
        }
        let w = (std::f64::consts::PI * t_s / window_s).sin().powi(2);
        if w <= 0.0 {
            continue;
        }
        wsum += w;
        a += w * m.sma_km;
        ex += w * m.ex;
        ey += w * m.ey;
        used += 1;
    }
    if used < 8 || !(wsum > 0.0) {
        return Err(ApsisError::Numerical(format!(
            "orbit measure: {used} samples inside the {window_s:.0} s window, need at least 8"
        )));
    }
    Ok(MeanOrbit {
        sma_km: a / wsum,
        ex: ex / wsum,
        ey: ey / wsum,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Hann weights form a weighted mean: a constant orbit measures as itself, and
    /// too few samples are refused.
    #[test]
    fn hann_sum_is_a_weighted_mean() {
        let t0 = Epoch::from_gregorian_utc_hms(2022, 8, 7, 0, 0, 0);
        let r = 6941.0;
        let v = (MU_EARTH_KM3S2 / r).sqrt();
        let samples: Vec<SpacecraftState> = (0..=72)
            .map(|i| SpacecraftState {
                epoch: t0 + Duration::from_seconds(i as f64 * 100.0),
                position_km: nalgebra::Vector3::new(r, 0.0, 0.0),
                velocity_kms: nalgebra::Vector3::new(0.0, v * 0.9, v * 0.1_f64.sqrt()),
                mass_kg: 1000.0,
            })
            .collect();
        let one = MeanOrbit::point(&samples[0]).unwrap();
        let avg = measure_samples(&samples, 7200.0).unwrap();
        assert!((avg.sma_km - one.sma_km).abs() < 1e-9 * one.sma_km);
        assert!((avg.ex - one.ex).abs() < 1e-12 && (avg.ey - one.ey).abs() < 1e-12);
        assert!(measure_samples(&samples[..3], 7200.0).is_err());
    }

    /// `apsides` from a 3-4-5 eccentricity vector, by hand: `e = 5e-3`, `a (1 -+ e)` is
    /// 6965 and 7035 km, less the equatorial radius 6378.1363 km.
    #[test]
    fn apsides_of_a_three_four_five_eccentricity_vector() {
        /// Rounding of the arithmetic on km-sized numbers.
        const ROUNDING_KM: f64 = 1e-9;
        let o = MeanOrbit {
            sma_km: 7000.0,
            ex: 3e-3,
            ey: 4e-3,
        };
        assert!((o.ecc() - 5e-3).abs() < 1e-15, "{}", o.ecc());
        assert!((o.lon_perigee_rad() - 4.0_f64.atan2(3.0)).abs() < 1e-15);
        let ap = o.apsides();
        assert!((ap.perigee_alt_km - 586.8637).abs() < ROUNDING_KM, "{ap:?}");
        assert!((ap.apogee_alt_km - 656.8637).abs() < ROUNDING_KM, "{ap:?}");
    }

    /// The inclination where `1 - 3/2 sin^2 i` vanishes (sin^2 i = 2/3, 54.7356 deg): the
    /// J2 term of the anomalistic mean motion is zero there at any `a` and `e`.
    fn magic_inclination_rad() -> f64 {
        (2.0_f64 / 3.0).sqrt().asin()
    }

    /// Brouwer's secular mean-anomaly rate against laws it must obey: at the magic
    /// inclination it is Kepler's (a geostationary radius 42164.17 km has the sidereal
    /// day, 86164.09 s); the J2 term relative to Kepler's rate is `3/2 J2 (Re/a)^2` on an
    /// equatorial circle (1.34822e-3 at 7000 km, by hand with J2 = 1.0826269e-3), falls
    /// as `a^-2`, grows as `(1 - e^2)^(-3/2)` (1.953125 at e = 0.6) and is `-1/2` as large
    /// on a polar orbit as on an equatorial one.
    #[test]
    fn anomalistic_mean_motion_obeys_keplers_law_and_the_j2_scalings() {
        let magic = magic_inclination_rad();
        // The sidereal day is 86164.0905 s; 42164.17 km is rounded to 5 m (0.015 s);
        // achieved 0.0012 s.
        let period_s = TAU / anomalistic_mean_motion_rad_s(42164.17, 0.0, magic);
        assert!((period_s - 86164.0905).abs() < 0.01, "{period_s}");
        let kepler = anomalistic_mean_motion_rad_s(7000.0, 0.3, magic);
        let n = (MU_EARTH_KM3S2 / 7000.0_f64.powi(3)).sqrt();
        assert!((kepler - n).abs() < 1e-15 * n, "{kepler} vs {n}");
        let corr = |a: f64, e: f64, i: f64| {
            anomalistic_mean_motion_rad_s(a, e, i) / anomalistic_mean_motion_rad_s(a, e, magic)
                - 1.0
        };
        let c0 = corr(7000.0, 0.0, 0.0);
        assert!((c0 - 1.348_222_574_8e-3).abs() < 1e-12, "{c0}");
        let ratio_a = corr(14000.0, 0.0, 0.0) / c0;
        assert!((ratio_a - 0.25).abs() < 1e-9, "{ratio_a}");
        let ratio_e = corr(7000.0, 0.6, 0.0) / c0;
        assert!((ratio_e - 1.953125).abs() < 1e-9, "{ratio_e}");
        let ratio_i = corr(7000.0, 0.0, std::f64::consts::FRAC_PI_2) / c0;
        assert!((ratio_i + 0.5).abs() < 1e-9, "{ratio_i}");
    }

    /// The secular rate of `w + W` against two published facts: its nodal part
    /// `(f(i) - f(pi - i)) / 2` is the sun-synchronous rate 2 pi / 365.2422 d at 98.19 deg
    /// for a 700 km circle (Wertz, *Space Mission Analysis and Design*, sun-synchronous
    /// inclinations; 0.005 deg of rounding is 6e-4 of the rate, achieved 2.5e-4), and its
    /// apsidal part `(f(i) + f(pi - i)) / 2` vanishes at the critical inclination
    /// 63.4349 deg; and the J2 law `(1 - e^2)^-2` in eccentricity (2.44140625 at e = 0.6).
    #[test]
    fn perigee_longitude_rate_has_the_sun_synchronous_node_and_the_critical_inclination() {
        use std::f64::consts::PI;
        let a = R_EARTH_KM + 700.0;
        let f = |i_deg: f64| perigee_longitude_rate_rad_s(a, 0.0, i_deg.to_radians());
        let f_retro = |i_deg: f64| perigee_longitude_rate_rad_s(a, 0.0, PI - i_deg.to_radians());
        let node = 0.5 * (f(98.19) - f_retro(98.19));
        let sso = TAU / (365.2422 * 86400.0);
        assert!((node / sso - 1.0).abs() < 6e-4, "{node} vs {sso}");
        // The critical inclination, sin^2 i = 4/5 (63.4349 deg).
        let critical_deg = (0.8_f64).sqrt().asin().to_degrees();
        let apsidal = 0.5 * (f(critical_deg) + f_retro(critical_deg));
        assert!(
            apsidal.abs() < 1e-12 * f(0.0).abs(),
            "{apsidal} vs {}",
            f(0.0)
        );
        let ratio_e = perigee_longitude_rate_rad_s(7000.0, 0.6, 0.3)
            / perigee_longitude_rate_rad_s(7000.0, 0.0, 0.3);
        assert!((ratio_e - 2.441_406_25).abs() < 1e-9, "{ratio_e}");
    }

    /// `n + 1` points over one window, `sma = 7000 + 10 cos(2 pi t / W)`,
    /// `ex = 1e-3 t / W`, `ey = 2e-3 + 1e-3 cos(2 pi t / W)`, the first at `t0_s`.
    fn cosine_points(n: usize, window_s: f64, t0_s: f64) -> Vec<(f64, MeanOrbit)> {
        (0..=n)
            .map(|k| {
                let x = k as f64 / n as f64;
                let c = (TAU * x).cos();
                let orbit = MeanOrbit {
                    sma_km: 7000.0 + 10.0 * c,
                    ex: 1e-3 * x,
                    ey: 2e-3 + 1e-3 * c,
                };
                (t0_s + x * window_s, orbit)
            })
            .collect()
    }

    /// The Hann mean in closed form: with `w = sin^2(pi t / W) = (1 - cos(2 pi t / W)) / 2`
    /// on `n` even samples, `sum w = n / 2` and `sum w cos = -n / 4`, so a cosine of
    /// amplitude `A` averages to `-A / 2` and a line to its value at `W / 2` (the window
    /// is symmetric): 6995 km, 0.5e-3 and 1.5e-3. The same when the first sample is not at
    /// `t = 0`, and samples past the window (here 0.5 s and 100 s past, far off) count
    /// for nothing.
    #[test]
    fn hann_mean_of_a_cosine_and_a_line_in_closed_form() {
        let window_s = 7200.0;
        for t0_s in [0.0, 1000.0] {
            let mut points = cosine_points(36, window_s, t0_s);
            let far = MeanOrbit {
                sma_km: 1e6,
                ex: 1.0,
                ey: 1.0,
            };
            points.push((t0_s + window_s + 0.5, far));
            points.push((t0_s + window_s + 100.0, far));
            let m = measure_points(&points, window_s).unwrap();
            assert!((m.sma_km - 6995.0).abs() < 1e-9, "{m:?}");
            assert!((m.ex - 0.5e-3).abs() < 1e-15, "{m:?}");
            assert!((m.ey - 1.5e-3).abs() < 1e-15, "{m:?}");
        }
    }

    /// The sample count: points `k = 0..=m` at `t = k W / m` weigh `sin^2(pi k / m)`,
    /// zero at `k = 0` only (at `k = m`, `sin(pi)` is 1.2e-16 in floating point), so `m`
    /// of them count. Eight are accepted, seven refused; with one of the eight past the
    /// window by a tenth of its length only seven count.
    #[test]
    fn measure_needs_eight_weighted_samples_in_the_window() {
        let orbit = MeanOrbit {
            sma_km: 7000.0,
            ex: 1e-3,
            ey: 0.0,
        };
        let points = |m: usize| -> Vec<(f64, MeanOrbit)> {
            (0..=m).map(|k| (k as f64 * 100.0, orbit)).collect()
        };
        let eight = measure_points(&points(8), 800.0).unwrap();
        assert!((eight.sma_km - 7000.0).abs() < 1e-9 && (eight.ex - 1e-3).abs() < 1e-15);
        assert!(measure_points(&points(7), 700.0).is_err());
        assert!(measure_points(&points(8), 727.0).is_err());
        assert!(measure_points(&[], 800.0).is_err());
    }

    /// `latest_at_or_before` picks the last state not after the epoch: of states at
    /// 0, 100 and 200 s, 150 s gives the one at 100 s, 100 s that one too, -1 s none.
    #[test]
    fn latest_state_at_or_before_an_epoch() {
        let t0 = Epoch::from_gregorian_utc_hms(2022, 8, 7, 0, 0, 0);
        let states: Vec<SpacecraftState> = (0..3)
            .map(|i| SpacecraftState {
                epoch: t0 + Duration::from_seconds(100.0 * i as f64),
                position_km: nalgebra::Vector3::new(7000.0 + i as f64, 0.0, 0.0),
                velocity_kms: nalgebra::Vector3::new(0.0, 7.5, 0.0),
                mass_kg: 1000.0,
            })
            .collect();
        let at = |s: f64| latest_at_or_before(&states, t0 + Duration::from_seconds(s));
        assert_eq!(at(150.0).map(|s| s.position_km.x), Some(7001.0));
        assert_eq!(at(100.0).map(|s| s.position_km.x), Some(7001.0));
        assert_eq!(at(250.0).map(|s| s.position_km.x), Some(7002.0));
        assert!(at(-1.0).is_none());
    }
}
