//! Replay of a GMAT thrust history file: a [`ThrustSource`] that applies the
//! recorded thrust (or acceleration) vectors and mass flow, as GMAT's
//! `ThrustHistoryFile` does when a `BeginFileThrust` command runs.
//!
//! Between records the vector and the mass flow are interpolated as the segment
//! says (linear or held, [`ThrustSegment::value_at`]); outside every segment the
//! source gives nothing. Vectors must be in EarthMJ2000Eq (EME2000), the frame the
//! propagator integrates in. Thrust records (N) become accelerations by dividing by
//! the current mass: `a = 1e-3 F / m` km/s^2.

use std::sync::Arc;

use hifitime::Epoch;
use nalgebra::Vector3;

use crate::formats::thrust_history::{ThrustHistory, ThrustSegment, EARTH_MJ2000_EQ};
use crate::propagate::{ScheduledBurn, ThrustSample, ThrustSource};
use crate::{ApsisError, Result, SpacecraftState};

/// One segment of a thrust history, as a thrust source.
#[derive(Debug, Clone)]
pub struct ThrustHistoryReplay {
    segment: ThrustSegment,
}

impl ThrustHistoryReplay {
    /// A replay of `segment`; its vectors must be in EarthMJ2000Eq and it must not
    /// use cubic splines (not evaluated by apsis).
    pub fn new(segment: ThrustSegment) -> Result<Self> {
        segment.validate()?;
        if segment.coordinate_system != EARTH_MJ2000_EQ {
            return Err(ApsisError::invalid(
                format!("thrust segment `{}`", segment.name),
                "coordinate_system",
                &segment.coordinate_system,
                format!("only {EARTH_MJ2000_EQ} can be replayed"),
            ));
        }
        // value_at refuses splines: probe once so the error comes now, not mid-run.
        segment.value_at(segment.start_epoch)?;
        Ok(Self { segment })
    }

    /// The segment.
    pub fn segment(&self) -> &ThrustSegment {
        &self.segment
    }

    /// One scheduled burn per segment of `history`, spanning its records.
    pub fn scheduled_burns(history: &ThrustHistory) -> Result<Vec<ScheduledBurn>> {
        history.validate()?;
        let mut burns = history
            .segments
            .iter()
            .map(|s| {
                let first_s = s.points.first().map_or(0.0, |p| p.time_s);
                let last_s = s.points.last().map_or(0.0, |p| p.time_s);
                Ok(ScheduledBurn {
                    start: s.start_epoch + hifitime::Duration::from_seconds(first_s),
                    duration_s: last_s - first_s,
                    source: Arc::new(Self::new(s.clone())?),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        burns.sort_by_key(|b| b.start);
        Ok(burns)
    }
}

impl ThrustSource for ThrustHistoryReplay {
    fn thrust(&self, epoch: Epoch, state: &SpacecraftState) -> Result<ThrustSample> {
        let Some((vector, mass_flow_kg_s)) = self.segment.value_at(epoch)? else {
            return Ok(ThrustSample {
                acceleration_kms2: Vector3::zeros(),
                mass_flow_kg_s: 0.0,
                thrust_per_jet_n: 0.0,
            });
        };
        // N / kg = m/s^2; the 1e-3 converts to km/s^2.
        let acceleration_kms2 = if self.segment.model.is_thrust() {
            vector * (1e-3 / state.mass_kg)
        } else {
            vector * 1e-3
        };
        Ok(ThrustSample {
            acceleration_kms2,
            mass_flow_kg_s: if self.segment.model.has_mass_rate() {
                mass_flow_kg_s
            } else {
                0.0
            },
            thrust_per_jet_n: 0.0,
        })
    }
}
