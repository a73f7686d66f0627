//! The `[target]` table of a problem file: one burn to design.
//!
//! ```toml
//! [target]
//! burn_epoch = "07 Aug 2022 05:11:09.000"     # UTC unless a scale suffix is given
//! placement = "start"                          # or "centred" on the burn epoch
//! burn_type = "PR"                             # AR, AL, PR, PL; or a `direction` table
//! elements = "osculating"                      # or "mean" (Brouwer-Lyddane)
//! goal_epoch = "08 Aug 2022 11:21:30.809"      # or "burn-end"
//! goals = [ { sma_km = 6917.0, tolerance = 5.0 }, { ecc = 0.0, tolerance = 0.002 } ]
//! [target.corrector]                           # optional, see CorrectorSettings
//! max_iterations = 20
//! ```

use hifitime::Epoch;
use serde::{Deserialize, Serialize};

use super::corrector::CorrectorSettings;
use super::{ElementKind, Goal, GoalEpoch, GoalSpec, Placement};
use crate::io::check::Limits;
use crate::io::problem::limits;
use crate::propulsion::burn::{BurnType, ThrustDirection};
use crate::{ApsisError, Result};

/// Burn placement relative to `burn_epoch`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PlacementChoice {
    /// Ignition at the burn epoch (the paper's case).
    #[default]
    Start,
    /// The burn centred on the burn epoch.
    Centred,
}

/// One goal: exactly one of the element keys, and its tolerance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalConfig {
    /// Semi-major axis, km. Default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sma_km: Option<f64>,
    /// Eccentricity (dimensionless). Default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ecc: Option<f64>,
    /// Perigee altitude above 6378.1363 km, km. Default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perigee_alt_km: Option<f64>,
    /// Apogee altitude above 6378.1363 km, km. Default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub apogee_alt_km: Option<f64>,
    /// Tolerance in the goal's unit (km, or dimensionless for `ecc`), > 0; also its
    /// least-squares weight 1/tol. Required.
    pub tolerance: f64,
}

impl GoalConfig {
    /// The goal, or an error naming the field.
    pub fn spec(&self, ctx: &str, field: &str) -> Result<GoalSpec> {
        let given: Vec<Goal> = [
            self.sma_km.map(Goal::SmaKm),
            self.ecc.map(Goal::Ecc),
            self.perigee_alt_km.map(Goal::PerigeeAltKm),
            self.apogee_alt_km.map(Goal::ApogeeAltKm),
        ]
        .into_iter()
        .flatten()
        .collect();
        let [goal] = given[..] else {
            return Err(ApsisError::invalid(
                ctx,
                field,
                format!("{} element keys", given.len()),
                "give exactly one of sma_km, ecc, perigee_alt_km, apogee_alt_km",
            ));
        };
        let range = match goal {
            Goal::SmaKm(_) => limits::RADIUS_KM,
            Goal::Ecc(_) => limits::ECC,
            Goal::PerigeeAltKm(_) | Goal::ApogeeAltKm(_) => limits::ALTITUDE_KM,
        };
        range.check(ctx, &format!("{field}.{}", key(&goal)), goal.target())?;
        let tolerance = match goal {
            Goal::Ecc(_) => Limits::above(0.0, 1.0, ""),
            _ => Limits::above(0.0, 1000.0, "km"),
        };
        tolerance.check(ctx, &format!("{field}.tolerance"), self.tolerance)?;
        Ok(GoalSpec {
            goal,
            tolerance: self.tolerance,
        })
    }
}

fn key(goal: &Goal) -> &'static str {
    match goal {
        Goal::SmaKm(_) => "sma_km",
        Goal::Ecc(_) => "ecc",
        Goal::PerigeeAltKm(_) => "perigee_alt_km",
        Goal::ApogeeAltKm(_) => "apogee_alt_km",
    }
}

/// The `[target]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetConfig {
    /// Burn epoch (GMAT or ISO form, UTC unless suffixed). Required.
    pub burn_epoch: String,
    /// `start` (ignition at the burn epoch, default) or `centred`.
    #[serde(default)]
    pub placement: PlacementChoice,
    /// The paper's burn type (`AR`, `PR`: VNB +V; `AL`, `PL`: VNB -V). Give this or
    /// `direction`; default `PR` (posigrade).
    #[serde(default)]
    pub burn_type: Option<BurnType>,
    /// Thrust direction `{ frame = "vnb" | "ric" | "inertial", vector = [x, y, z] }`
    /// (any finite, non-zero length; normalised on reading). Default: none.
    #[serde(default)]
    pub direction: Option<ThrustDirection>,
    /// Goals. Required, at least one.
    pub goals: Vec<GoalConfig>,
    /// `osculating` (default) or `mean` (Brouwer-Lyddane).
    #[serde(default = "default_elements")]
    pub elements: ElementKind,
    /// `"burn-end"` (default) or an epoch after the burn epoch (GMAT or ISO form,
    /// UTC unless suffixed).
    #[serde(default = "default_goal_epoch")]
    pub goal_epoch: String,
    /// Also vary the ignition epoch (default false).
    #[serde(default)]
    pub vary_start: bool,
    /// Corrector settings (defaults in [`CorrectorSettings`]).
    #[serde(default)]
    pub corrector: CorrectorSettings,
    /// Weight ratios of the compromise table: each multiplies the first goal's
    /// weight (1/tolerance), each > 0 (dimensionless). Default `[0.1, 0.3, 1, 3, 10]`;
    /// empty to skip.
    #[serde(default = "default_ratios")]
    pub sensitivity_weight_ratios: Vec<f64>,
    /// Compute the single-goal solutions when there are more goals than controls
    /// (default true).
    #[serde(default = "yes")]
    pub single_goal_solutions: bool,
    /// Step of the predicted ephemeris, s, > 0 (default 60).
    #[serde(default = "default_ephemeris_step")]
    pub ephemeris_step_s: f64,
}

fn default_elements() -> ElementKind {
    ElementKind::Osculating
}
fn default_goal_epoch() -> String {
    "burn-end".into()
}
fn default_ratios() -> Vec<f64> {
    vec![0.1, 0.3, 1.0, 3.0, 10.0]
}
fn yes() -> bool {
    true
}
fn default_ephemeris_step() -> f64 {
    60.0
}

/// The typed contents of a `[target]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetPlan {
    /// Placement.
    pub placement: Placement,
    /// Direction.
    pub direction: ThrustDirection,
    /// Goals.
    pub goals: Vec<GoalSpec>,
    /// Goal epoch.
    pub goal_epoch: GoalEpoch,
}

impl TargetConfig {
    /// Check and convert; `ctx` (the file) and the field name appear in errors.
    pub fn plan(&self, ctx: &str) -> Result<TargetPlan> {
        let epoch = |field: &str, text: &str| -> Result<Epoch> {
            crate::time::parse_epoch(text)
                .map_err(|e| ApsisError::invalid(ctx, field, text, e.to_string()))
        };
        let burn = epoch("target.burn_epoch", &self.burn_epoch)?;
        let placement = match self.placement {
            PlacementChoice::Start => Placement::StartAt(burn),
            PlacementChoice::Centred => Placement::CentredOn(burn),
        };
        let direction = match (self.burn_type, self.direction) {
            (Some(_), Some(_)) => {
                return Err(ApsisError::invalid(
                    ctx,
                    "target.direction",
                    "burn_type and direction",
                    "give burn_type or direction, not both",
                ))
            }
            (Some(t), None) => t.direction(),
            (None, Some(d)) => d,
            (None, None) => ThrustDirection::posigrade(),
        };
        if self.goals.is_empty() {
            return Err(ApsisError::invalid(
                ctx,
                "target.goals",
                "[]",
                "give at least one goal",
            ));
        }
        let goals = self
            .goals
            .iter()
            .enumerate()
            .map(|(i, g)| g.spec(ctx, &format!("target.goals[{i}]")))
            .collect::<Result<Vec<_>>>()?;
        let goal_epoch = if self.goal_epoch.trim() == "burn-end" {
            GoalEpoch::BurnEnd
        } else {
            let e = epoch("target.goal_epoch", &self.goal_epoch)?;
            if e <= burn {
                return Err(ApsisError::invalid(
                    ctx,
                    "target.goal_epoch",
                    &self.goal_epoch,
                    format!("must follow the burn epoch {}", self.burn_epoch),
                ));
            }
            GoalEpoch::At(e)
        };
        self.corrector.validate_at(ctx, "target.corrector")?;
        for (i, r) in self.sensitivity_weight_ratios.iter().enumerate() {
            Limits::above(0.0, 1e6, "").check(
                ctx,
                &format!("target.sensitivity_weight_ratios[{i}]"),
                *r,
            )?;
        }
        limits::SPAN_S.check(ctx, "target.ephemeris_step_s", self.ephemeris_step_s)?;
        Ok(TargetPlan {
            placement,
            direction,
            goals,
            goal_epoch,
        })
    }
}
