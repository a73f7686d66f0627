//! A campaign plan: the burns, where they sit on the orbit and how long they fire.
//!
//! ## Epoch parameterisation
//! Fuel as a function of a burn's epoch is periodic with the orbit and has a local minimum
//! near every apsis, so a gradient method must never be allowed to jump revolutions
//! (design notes, "Epochs"). Each burn `k` therefore has a fixed *slot*, chosen once from
//! the seed:
//!
//! - `revolution`: the orbit (counted from 0 at the campaign start) in which the burn's
//!   reference apsis falls, and `reference_apsis`, the epoch of that apsis in the seed
//!   trajectory: where the Brouwer-Lyddane mean anomaly is `0` (perigee, for AR/AL burns)
//!   or `pi` (apogee, for PR/PL burns);
//! - `period_s`: the anomalistic period `2 pi / (dM/dt)` there.
//!
//! The optimizer varies only the continuous *offset* `phi_k` of the burn centre from that
//! apsis, in fractions of an orbit, and the duration `d_k`:
//!
//! ```text
//! centre_k   = reference_apsis_k + phi_k period_k
//! ignition_k = centre_k - d_k / 2,    cut-off_k = centre_k + d_k / 2
//! ```
//!
//! Centring the burn on the apsis is what makes a finite burn most efficient at moving the
//! opposite apsis (its arc is symmetric about the point where an impulse would be applied),
//! so the optimum has `phi_k` near 0 and the two variables are nearly decoupled. Because
//! every epoch is affine in `(phi, d)`, the burn spacing and the campaign window are exact
//! linear constraints.
//!
//! The reference apsis is fixed when the plan is seeded; when the optimizer changes earlier
//! burns the real apsis drifts by a small fraction of an orbit, which `phi` absorbs. The
//! report gives the offset from the apsis actually flown as well.

use hifitime::{Duration, Epoch, TimeScale};
use serde::{Deserialize, Serialize};

use crate::propulsion::burn::BurnType;

/// The fixed part of one burn of a plan (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BurnSlot {
    /// Label, e.g. `burn 3`.
    pub name: String,
    /// Burn type (direction and apsis).
    pub burn_type: BurnType,
    /// A calibration burn (short, bounded by its template duration).
    pub calibration: bool,
    /// Orbit number (0 = the orbit in progress at the campaign start) of the reference apsis.
    pub revolution: u32,
    /// Epoch of the reference apsis in the seed trajectory.
    #[serde(with = "epoch_iso")]
    pub reference_apsis: Epoch,
    /// Anomalistic period at the reference apsis, s.
    pub period_s: f64,
    /// Smallest duration, s.
    pub min_duration_s: f64,
    /// Largest duration, s.
    pub max_duration_s: f64,
    /// The template's goal on the altitude the burn controls (mean, km), if any: used by
    /// the seed and by the targeter polish.
    pub goal_alt_km: Option<f64>,
    /// Least wait from this burn's cut-off to the next ignition (its checkout period), s.
    #[serde(default)]
    pub wait_after_s: f64,
    /// The span the whole burn must lie in, from the operational windows
    /// ([`super::windows`], margins applied); `None` without windows.
    #[serde(default)]
    pub window: Option<Span>,
}

/// A span of time `[start, end]` (UTC epochs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Span {
    /// Start.
    #[serde(with = "epoch_iso")]
    pub start: Epoch,
    /// End.
    #[serde(with = "epoch_iso")]
    pub end: Epoch,
}

impl Span {
    /// Length, s.
    pub fn length_s(&self) -> f64 {
        seconds_between(self.start, self.end)
    }
}

/// A plan: the slots and the continuous variables.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// One slot per burn, in execution order.
    pub slots: Vec<BurnSlot>,
    /// Offsets of the burn centres from their reference apsides, orbits.
    pub offsets_orbits: Vec<f64>,
    /// Durations, s.
    pub durations_s: Vec<f64>,
}

/// Seconds per duration unit of the optimization vector (durations are in minutes).
pub const DURATION_UNIT_S: f64 = 60.0;

impl Plan {
    /// Number of burns.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// True when there are no burns.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// The optimization vector `p = (phi_1, d_1 / 60 s, phi_2, d_2 / 60 s, ...)`.
    pub fn to_vector(&self) -> Vec<f64> {
        self.offsets_orbits
            .iter()
            .zip(&self.durations_s)
            .flat_map(|(&phi, &d)| [phi, d / DURATION_UNIT_S])
            .collect()
    }

    /// The plan with the variables of `p` (see [`Self::to_vector`]).
    pub fn with_vector(&self, p: &[f64]) -> Self {
        let mut out = self.clone();
        for k in 0..self.len() {
            out.offsets_orbits[k] = p[2 * k];
            out.durations_s[k] = p[2 * k + 1] * DURATION_UNIT_S;
        }
        out
    }

    /// Epoch of the centre of burn `k`.
    pub fn centre(&self, k: usize) -> Epoch {
        let s = &self.slots[k];
        s.reference_apsis + Duration::from_seconds(self.offsets_orbits[k] * s.period_s)
    }

    /// Ignition epoch of burn `k`.
    pub fn ignition(&self, k: usize) -> Epoch {
        self.centre(k) - Duration::from_seconds(0.5 * self.durations_s[k])
    }

    /// Duration of burn `k` as its epochs hold it (rounded to whole nanoseconds), s: what
    /// the propagator must be given so that ignition plus duration is the cut-off exactly.
    pub fn duration_exact_s(&self, k: usize) -> f64 {
        (self.cutoff(k) - self.ignition(k)).to_seconds()
    }

    /// Cut-off epoch of burn `k`: ignition plus duration (so that the propagator, which
    /// adds the duration to the ignition, ends the burn exactly there).
    pub fn cutoff(&self, k: usize) -> Epoch {
        self.ignition(k) + Duration::from_seconds(self.durations_s[k])
    }
}

/// Serde of an epoch as an ISO 8601 UTC string.
pub mod epoch_iso {
    use hifitime::Epoch;
    use serde::{Deserialize, Deserializer, Serializer};

    /// Writes `2022-08-07T04:36:09.000`.
    pub fn serialize<S: Serializer>(e: &Epoch, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(&crate::time::format_iso_utc(*e))
    }

    /// Reads any form [`crate::time::parse_epoch`] accepts.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<Epoch, D::Error> {
        let text = String::deserialize(d)?;
        crate::time::parse_epoch(&text).map_err(serde::de::Error::custom)
    }
}

/// Seconds from `from` to `to`, counted in TAI (exact across leap seconds).
pub fn seconds_between(from: Epoch, to: Epoch) -> f64 {
    (to.to_time_scale(TimeScale::TAI) - from.to_time_scale(TimeScale::TAI)).to_seconds()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
    use crate::elements::mean::J2_EARTH_GMAT;
    use crate::orbit_measure::Apsis;
    use crate::schema::campaign::{burn_apsis, controlled_apsis};

    #[test]
    fn burn_types_sit_opposite_the_apsis_they_move() {
        assert_eq!(burn_apsis(BurnType::PeriapsisRaise), Apsis::Apogee);
        assert_eq!(controlled_apsis(BurnType::PeriapsisRaise), Apsis::Perigee);
        assert_eq!(burn_apsis(BurnType::ApoapsisRaise), Apsis::Perigee);
        assert_eq!(controlled_apsis(BurnType::ApoapsisLower), Apsis::Apogee);
    }

    #[test]
    fn vector_round_trip_and_epochs() {
        let t0 = Epoch::from_gregorian_utc_hms(2022, 8, 7, 5, 0, 0);
        let slot = BurnSlot {
            name: "burn 1".into(),
            burn_type: BurnType::PeriapsisRaise,
            calibration: false,
            revolution: 0,
            reference_apsis: t0,
            period_s: 5700.0,
            min_duration_s: 0.0,
            max_duration_s: 600.0,
            goal_alt_km: None,
            wait_after_s: 0.0,
            window: None,
        };
        let plan = Plan {
            slots: vec![slot],
            offsets_orbits: vec![0.25],
            durations_s: vec![120.0],
        };
        assert_eq!(plan.to_vector(), vec![0.25, 2.0]);
        assert_eq!(plan.with_vector(&[0.25, 2.0]), plan);
        // Centre a quarter orbit after the apsis; the burn straddles it symmetrically.
        assert!((seconds_between(t0, plan.centre(0)) - 1425.0).abs() < 1e-6);
        assert!((seconds_between(plan.ignition(0), plan.cutoff(0)) - 120.0).abs() < 1e-6);
    }

    /// The J2 correction of the mean motion against Vallado (2013) eq. 9-41 evaluated by
    /// hand for a 6900 km, e = 0.001, i = 25.6 deg orbit: dM/dt - n = 3 n J2 Re^2
    /// sqrt(1-e^2) (2 - 3 sin^2 i) / (4 p^2).
    #[test]
    fn anomalistic_rate_matches_vallado() {
        let (a, e, i) = (6900.0_f64, 0.001_f64, 25.6_f64.to_radians());
        let n = (MU_EARTH_KM3S2 / a.powi(3)).sqrt();
        let p = a * (1.0 - e * e);
        let vallado = n + 3.0
            * n
            * J2_EARTH_GMAT
            * R_EARTH_KM.powi(2)
            * (1.0 - e * e).sqrt()
            * (2.0 - 3.0 * i.sin().powi(2))
            / (4.0 * p * p);
        let ours = crate::orbit_measure::anomalistic_mean_motion_rad_s(a, e, i);
        // Same formula rearranged: agreement to rounding.
        assert!((ours - vallado).abs() < 1e-15, "{ours} vs {vallado}");
    }
}
