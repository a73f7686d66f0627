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

use std::f64::consts::TAU;

use hifitime::{Duration, Epoch, TimeScale};
use serde::{Deserialize, Serialize};

use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
use crate::elements::mean::{mean_elements, J2_EARTH_GMAT};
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
    let w_s = window_s(state)?;
    let step_s = w_s / (WINDOW_ORBITS * SAMPLES_PER_ORBIT as f64);
    let run = prop.propagate(
        state,
        state.epoch + Duration::from_seconds(w_s),
        &[],
        Some(step_s),
    )?;
    let orbit = measure_samples(&run.samples, w_s)?;
    Ok(Measurement {
        orbit,
        epoch: state.epoch,
        window_s: w_s,
        end_state: run.final_state,
    })
}

/// The mean orbit of the first `window_s` seconds of a sampled coast (samples in time
/// order, the first at the epoch measured, spaced evenly enough for the Hann sum).
pub fn measure_samples(samples: &[SpacecraftState], window_s: f64) -> Result<MeanOrbit> {
    let first = samples.first().ok_or_else(|| {
        ApsisError::Numerical("orbit measure: no samples in the averaging window".into())
    })?;
    let t0 = first.epoch.to_time_scale(TimeScale::TAI);
    let (mut wsum, mut a, mut ex, mut ey) = (0.0, 0.0, 0.0, 0.0);
    let mut used = 0usize;
    for s in samples {
        let t_s = (s.epoch.to_time_scale(TimeScale::TAI) - t0).to_seconds();
        if t_s > window_s * (1.0 + 1e-9) {
            break;
        }
        let w = (std::f64::consts::PI * t_s / window_s).sin().powi(2);
        if w <= 0.0 {
            continue;
        }
        let m = MeanOrbit::point(s)?;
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
}
