//! What the campaign Monte Carlo flies: a [`FlightPlan`], one [`PlannedBurn`] per burn,
//! whatever wrote it.
//!
//! Three writers give the same closed loop ([`super::campaign_mc`]):
//!
//! | source | timing | duration |
//! |---|---|---|
//! | the problem's hand `[campaign]` | centred on the first mean apsis of the type after the earliest ignition (today's rule of [`crate::campaign`]) | the fixed `duration_s`, or re-targeted to the burn's goal |
//! | an optimizer plan (`plan.json` of `apsis optimize`, or a run's optimum; `crate::optimize::flight_plan`) | centred on the plan's epoch, `reference_apsis + offset x period` | calibration slots fixed; every other burn re-targeted to the controlled altitude the plan reaches when flown without errors |
//! | an operations plan (`[[campaign.burns]]` with `ignition_epoch`) | ignition at the epoch | calibration burns fixed; every other burn re-targeted to the controlled altitude the plan reaches without errors |
//!
//! "Re-targeted" is the operations loop a flight dynamics team flies: the burn keeps its
//! place in the plan and its duration is re-designed from the dispersed state with the
//! calibrated thrust estimate, to put the altitude it controls where the plan put it. A
//! plan's own goals are resolved from its nominal flight
//! ([`super::campaign_mc::CampaignStudy::with_plan`]), so the error-free trial flies the
//! plan exactly (to the targeter's tolerance).

use hifitime::Epoch;
use serde::Serialize;

use crate::orbit_measure::Apsis;
use crate::propulsion::burn::{BurnType, ThrustDirection};
use crate::schema::campaign::{controlled_apsis, CampaignConfig};
use crate::{ApsisError, Result};

/// Where a burn sits on the orbit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum BurnTiming {
    /// Centred on the first mean apsis its type requires after the earliest ignition
    /// (the previous cut-off plus the checkout interval, and `not_before`).
    NextApsis,
    /// Centred on this epoch.
    #[serde(with = "crate::mc::campaign_plan::epoch_iso")]
    CentredAt(Epoch),
    /// Ignition at this epoch.
    #[serde(with = "crate::mc::campaign_plan::epoch_iso")]
    StartAt(Epoch),
}

/// How long a burn fires.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum BurnLength {
    /// A fixed duration, s (calibration burns, fixed burns of a hand campaign).
    Fixed(f64),
    /// Re-targeted in every trial to this mean altitude of the controlled apsis, km (a
    /// hand campaign's goal).
    Goal(f64),
    /// Re-targeted in every trial to the controlled altitude the plan reaches without
    /// errors; this is the plan's duration, s, which the nominal flight fires.
    PlanGoal(f64),
}

/// One burn of a [`FlightPlan`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlannedBurn {
    /// Label.
    pub name: String,
    /// Type: the apsis the burn controls and, unless `direction` says otherwise, its
    /// direction.
    pub burn_type: BurnType,
    /// Thrust direction (local frame).
    #[serde(skip)]
    pub direction: ThrustDirection,
    /// Where it sits.
    pub timing: BurnTiming,
    /// Earliest ignition (the hand campaign's `not_before`).
    #[serde(skip)]
    pub not_before: Option<Epoch>,
    /// How long it fires.
    pub length: BurnLength,
}

impl PlannedBurn {
    /// The apsis whose altitude the burn controls.
    pub fn controlled(&self) -> Apsis {
        controlled_apsis(self.burn_type)
    }
}

/// A plan the campaign Monte Carlo can fly (module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlightPlan {
    /// Short label for tables ("hand design", a file name).
    pub label: String,
    /// Where the plan comes from, for reports.
    pub source: String,
    /// The burns, in execution order.
    pub burns: Vec<PlannedBurn>,
    /// Burns (1-based) whose achieved delta-V calibrates the thrust estimate, when the
    /// plan says so (an optimizer plan's calibration slots); `None`: the
    /// `[montecarlo.calibration] burns` list.
    pub calibration_burns: Option<Vec<usize>>,
}

impl FlightPlan {
    /// The hand design of a `[campaign]` table (validated by the caller). A burn with
    /// `ignition_epoch` is an operations-plan burn: it fires at that epoch, for its
    /// duration if it is one of `calibration_burns` (1-based), else re-targeted to the
    /// controlled altitude its nominal flight reaches.
    pub fn from_campaign(
        config: &CampaignConfig,
        calibration_burns: &[usize],
        source: &str,
    ) -> Result<Self> {
        let burns = config
            .burns
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let field = |f: &str| format!("campaign.burns[{i}].{f}");
                let not_before = b
                    .not_before
                    .as_deref()
                    .map(crate::time::parse_epoch)
                    .transpose()
                    .map_err(|e| {
                        ApsisError::invalid(
                            source,
                            field("not_before"),
                            b.not_before.as_deref().unwrap_or_default(),
                            e.to_string(),
                        )
                    })?;
                let (timing, length) = match (&b.ignition_epoch, b.duration_s) {
                    (Some(t), Some(d)) => {
                        let at = crate::time::parse_epoch(t).map_err(|e| {
                            ApsisError::invalid(source, field("ignition_epoch"), t, e.to_string())
                        })?;
                        let length = if calibration_burns.contains(&(i + 1)) {
                            BurnLength::Fixed(d)
                        } else {
                            BurnLength::PlanGoal(d)
                        };
                        (BurnTiming::StartAt(at), length)
                    }
                    (_, Some(d)) => (BurnTiming::NextApsis, BurnLength::Fixed(d)),
                    (_, None) => match b.controlled_goal_km() {
                        Some(g) => (BurnTiming::NextApsis, BurnLength::Goal(g)),
                        None => {
                            return Err(ApsisError::invalid(
                                source,
                                field("duration_s"),
                                "missing",
                                "a burn needs a duration or the goal its type controls",
                            ))
                        }
                    },
                };
                Ok(PlannedBurn {
                    name: b.name.clone().unwrap_or_else(|| format!("burn {}", i + 1)),
                    burn_type: b.burn_type,
                    direction: b.thrust_direction()?,
                    timing,
                    not_before,
                    length,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let fixed_epoch = burns
            .iter()
            .any(|b| matches!(b.timing, BurnTiming::StartAt(_)));
        Ok(Self {
            label: if fixed_epoch {
                "operations plan".into()
            } else {
                "hand design".into()
            },
            source: format!(
                "{} of {source}",
                if fixed_epoch {
                    "the fixed-epoch burns of [campaign]"
                } else {
                    "the hand-designed [campaign]"
                }
            ),
            burns,
            calibration_burns: None,
        })
    }

    /// Number of burns.
    pub fn len(&self) -> usize {
        self.burns.len()
    }

    /// True with no burns.
    pub fn is_empty(&self) -> bool {
        self.burns.is_empty()
    }
}

/// Serde of an epoch as an ISO 8601 UTC string (write only).
pub mod epoch_iso {
    use hifitime::Epoch;
    use serde::Serializer;

    /// Writes `2022-08-07T04:36:09.000`.
    pub fn serialize<S: Serializer>(e: &Epoch, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(&crate::time::format_iso_utc(*e))
    }
}
