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

use crate::check::limits;
use crate::check::Limits;
use crate::propulsion::burn::{BurnType, ThrustDirection};
use crate::{ApsisError, Result};

/// Which elements a goal refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ElementKind {
    /// Osculating two-body elements of the EME2000 state (mu = 398600.4415).
    Osculating,
    /// Brouwer-Lyddane mean elements ([`crate::elements::mean`], GMAT `BrouwerMeanShort`).
    Mean,
    /// The measured orbit ([`crate::orbit_measure`]): Brouwer mean elements averaged
    /// over the two orbits of coast after the goal epoch. What campaigns, the optimizer
    /// and the end of life aim at: it does not swing with where the burn ends.
    Measured,
}

impl ElementKind {
    /// `"osculating"` or `"mean"`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Osculating => "osculating",
            Self::Mean => "mean",
            Self::Measured => "measured",
        }
    }
}

/// One goal on the orbit at the goal epoch. Altitudes are above `R_EARTH_KM`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Goal {
    /// Semi-major axis, km.
    SmaKm(f64),
    /// Eccentricity.
    Ecc(f64),
    /// Perigee altitude `a (1 - e) - R_E`, km.
    PerigeeAltKm(f64),
    /// Apogee altitude `a (1 + e) - R_E`, km.
    ApogeeAltKm(f64),
}

impl Goal {
    /// The target value in the goal's unit.
    pub fn target(&self) -> f64 {
        match *self {
            Self::SmaKm(v) | Self::Ecc(v) | Self::PerigeeAltKm(v) | Self::ApogeeAltKm(v) => v,
        }
    }

    /// A short name with unit, for messages: `"SMA (km)"`.
    pub fn label(&self) -> &'static str {
        match self {
            Self::SmaKm(_) => "SMA (km)",
            Self::Ecc(_) => "eccentricity",
            Self::PerigeeAltKm(_) => "perigee altitude (km)",
            Self::ApogeeAltKm(_) => "apogee altitude (km)",
        }
    }

    /// The same goal with another target value.
    pub fn with_target(&self, v: f64) -> Self {
        match self {
            Self::SmaKm(_) => Self::SmaKm(v),
            Self::Ecc(_) => Self::Ecc(v),
            Self::PerigeeAltKm(_) => Self::PerigeeAltKm(v),
            Self::ApogeeAltKm(_) => Self::ApogeeAltKm(v),
        }
    }
}

impl std::fmt::Display for Goal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} = {}", self.label(), self.target())
    }
}

/// A goal and its tolerance (the goal's unit); the tolerance is also the goal's
/// weight in the least-squares cost (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalSpec {
    /// The goal.
    pub goal: Goal,
    /// Tolerance, > 0, in the goal's unit.
    pub tolerance: f64,
}

/// Where the goals are evaluated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GoalEpoch {
    /// At burn cut-off.
    BurnEnd,
    /// At a fixed epoch after the burn.
    At(Epoch),
}

/// How the burn sits relative to the given burn epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Placement {
    /// Ignition at the epoch.
    StartAt(Epoch),
    /// The burn's mid-point at the epoch.
    CentredOn(Epoch),
}

impl Placement {
    /// The given epoch.
    pub fn epoch(&self) -> Epoch {
        match *self {
            Self::StartAt(e) | Self::CentredOn(e) => e,
        }
    }

    /// Ignition epoch of a burn of `duration_s`.
    pub fn start_for(&self, duration_s: f64) -> Epoch {
        match *self {
            Self::StartAt(e) => e,
            Self::CentredOn(e) => e - hifitime::Duration::from_seconds(0.5 * duration_s),
        }
    }
}

/// What to design.

const CORRECTOR_CONTEXT: &str = "target.corrector";

/// How the Jacobian is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum CorrectorMethod {
    /// Finite differences at every iteration.
    #[default]
    Newton,
    /// Finite differences once, then Broyden rank-one updates.
    Broyden,
}

/// Corrector settings; the `[target.corrector]` table of a problem file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CorrectorSettings {
    /// Jacobian method. Default `newton`.
    #[serde(default)]
    pub method: CorrectorMethod,
    /// Iteration limit. Default 20.
    #[serde(default = "default_max_iterations")]
    pub max_iterations: usize,
    /// Converged when every control moves less than this, s. Default 1e-3 (about
    /// 6e-5 m/s of delta-V, 0.1 m of semi-major axis on Fermi).
    #[serde(default = "default_step_tolerance")]
    pub step_tolerance_s: f64,
    /// Finite-difference step of the duration and start controls, s. Default 0.1.
    #[serde(default = "default_fd_step")]
    pub fd_step_s: f64,
    /// Largest change of the duration in one iteration, s. Default 60.
    #[serde(default = "default_max_duration_step")]
    pub max_duration_step_s: f64,
    /// Largest change of the ignition epoch in one iteration, s. Default 300.
    #[serde(default = "default_max_start_step")]
    pub max_start_step_s: f64,
    /// Scale of the duration control, s. Default 10.
    #[serde(default = "default_duration_scale")]
    pub duration_scale_s: f64,
    /// Scale of the start control, s. Default 60.
    #[serde(default = "default_start_scale")]
    pub start_scale_s: f64,
    /// Largest shift of the ignition epoch from the given burn epoch when the start
    /// is varied, s. Default 1800.
    #[serde(default = "default_max_start_shift")]
    pub max_start_shift_s: f64,
    /// Fuel kept in the tank: the duration bound is the burn that leaves this much, kg.
    /// Default 0.
    #[serde(default)]
    pub fuel_reserve_kg: f64,
    /// Finite-difference step of the impulsive seed, m/s. Default 0.01.
    #[serde(default = "default_impulsive_fd_step")]
    #[serde(rename = "impulsive_fd_step_ms")]
    pub impulsive_fd_step_m_s: f64,
    /// Largest change of the impulsive delta-V in one iteration, m/s. Default 5.
    #[serde(default = "default_impulsive_max_step")]
    #[serde(rename = "impulsive_max_step_ms")]
    pub impulsive_max_step_m_s: f64,
    /// Converged when the impulsive delta-V moves less than this, m/s. Default 1e-5.
    #[serde(default = "default_impulsive_step_tolerance")]
    #[serde(rename = "impulsive_step_tolerance_ms")]
    pub impulsive_step_tolerance_m_s: f64,
    /// Largest number of step halvings in the line search. Default 8.
    #[serde(default = "default_halvings")]
    pub line_search_halvings: usize,
}

fn default_max_iterations() -> usize {
    20
}
fn default_step_tolerance() -> f64 {
    1e-3
}
fn default_fd_step() -> f64 {
    0.1
}
fn default_max_duration_step() -> f64 {
    60.0
}
fn default_max_start_step() -> f64 {
    300.0
}
fn default_duration_scale() -> f64 {
    10.0
}
fn default_start_scale() -> f64 {
    60.0
}
fn default_max_start_shift() -> f64 {
    1800.0
}
fn default_impulsive_fd_step() -> f64 {
    0.01
}
fn default_impulsive_max_step() -> f64 {
    5.0
}
fn default_impulsive_step_tolerance() -> f64 {
    1e-5
}
fn default_halvings() -> usize {
    8
}

impl Default for CorrectorSettings {
    fn default() -> Self {
        Self {
            method: CorrectorMethod::default(),
            max_iterations: default_max_iterations(),
            step_tolerance_s: default_step_tolerance(),
            fd_step_s: default_fd_step(),
            max_duration_step_s: default_max_duration_step(),
            max_start_step_s: default_max_start_step(),
            duration_scale_s: default_duration_scale(),
            start_scale_s: default_start_scale(),
            max_start_shift_s: default_max_start_shift(),
            fuel_reserve_kg: 0.0,
            impulsive_fd_step_m_s: default_impulsive_fd_step(),
            impulsive_max_step_m_s: default_impulsive_max_step(),
            impulsive_step_tolerance_m_s: default_impulsive_step_tolerance(),
            line_search_halvings: default_halvings(),
        }
    }
}

impl CorrectorSettings {
    /// [`Self::validate`] for a table of a problem file: the error names the file
    /// `ctx` and the full key path `table.field` (for example
    /// `campaign.targeter.max_iterations`).
    pub fn validate_at(&self, ctx: &str, table: &str) -> Result<()> {
        self.validate().map_err(|e| match e {
            ApsisError::InvalidInput {
                field,
                value,
                reason,
                ..
            } => ApsisError::invalid(ctx, format!("{table}.{field}"), value, reason),
            other => ApsisError::invalid(ctx, table, "settings", other.to_string()),
        })
    }

    /// Range checks; the error names the field and its value.
    pub fn validate(&self) -> Result<()> {
        if self.max_iterations == 0 {
            return Err(ApsisError::invalid(
                CORRECTOR_CONTEXT,
                "max_iterations",
                0,
                "must be >= 1",
            ));
        }
        // Times up to a day (a burn's scale), impulses up to 1 km/s.
        const SECONDS: Limits = Limits::above(0.0, 86400.0, "s");
        const METRES_PER_SECOND: Limits = Limits::above(0.0, 1000.0, "m/s");
        for (field, v, range) in [
            ("step_tolerance_s", self.step_tolerance_s, SECONDS),
            ("fd_step_s", self.fd_step_s, SECONDS),
            ("max_duration_step_s", self.max_duration_step_s, SECONDS),
            ("max_start_step_s", self.max_start_step_s, SECONDS),
            ("duration_scale_s", self.duration_scale_s, SECONDS),
            ("start_scale_s", self.start_scale_s, SECONDS),
            ("max_start_shift_s", self.max_start_shift_s, SECONDS),
            (
                "impulsive_fd_step_ms",
                self.impulsive_fd_step_m_s,
                METRES_PER_SECOND,
            ),
            (
                "impulsive_max_step_ms",
                self.impulsive_max_step_m_s,
                METRES_PER_SECOND,
            ),
            (
                "impulsive_step_tolerance_ms",
                self.impulsive_step_tolerance_m_s,
                METRES_PER_SECOND,
            ),
        ] {
            range.check(CORRECTOR_CONTEXT, field, v)?;
        }
        Limits::closed(0.0, 1e6, "kg").check(
            CORRECTOR_CONTEXT,
            "fuel_reserve_kg",
            self.fuel_reserve_kg,
        )?;
        Ok(())
    }
}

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
