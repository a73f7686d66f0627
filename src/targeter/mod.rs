//! The single-burn targeter (paper, Section 2.4): design one finite burn along a
//! fixed local direction so that the orbit reaches given elements.
//!
//! ## The problem
//! Controls `x` are the burn duration `d` (s) and, optionally, a shift `s` (s) of the
//! ignition epoch. Goals `g_i(x)` (semi-major axis, eccentricity, perigee or apogee
//! altitude; osculating or Brouwer-Lyddane mean) are evaluated at the goal epoch
//! (burn end or a fixed epoch) on the full-model propagation. With tolerances `tol_i`
//! the corrector minimises the weighted sum of squares
//!
//! ```text
//! J(x) = sum_i ((g_i(x) - g_i*) / tol_i)^2,      0 <= d <= d_max,  |s| <= s_max
//! ```
//!
//! by Gauss-Newton with a finite-difference Jacobian (or Broyden's rank-one update),
//! scaled controls, step limits, bounds and a backtracking line search
//! ([`corrector`]). When there are as many goals as controls this is the usual
//! Newton-Raphson differential corrector (GMAT's `DifferentialCorrector`); with one
//! control and two goals (the paper's burn: `a = 6917 km`, `e = 0`) it is a
//! weighted least-squares problem whose answer depends on the ratio of the
//! tolerances. The paper says "the target semi-major axis and eccentricity
//! tolerances are scaled to reliably allow the single burn to target both
//! parameters": the tolerances are the weights, and a goal is met when its miss is
//! within its tolerance. The *binding* goal is the one with the largest scaled miss
//! `|g_i - g_i*| / tol_i`.
//!
//! An eccentricity goal of exactly zero is imposed through the components of the
//! eccentricity vector (osculating: EME2000 `e` vector; mean: `e cos(w + W)`,
//! `e sin(w + W)`), whose squares sum to `e^2`: the same cost, but smooth where
//! `e` itself has a kink.
//!
//! For the paper's burn the goals are Brouwer mean elements: only then is the
//! single burn the circularisation the paper describes, and only then does the
//! compromise put the SMA several km above target as the paper's Monte Carlo mean
//! (6920.53 km) does; the evidence is in `problems/fermi-2022-appendix-a-burn.toml`.
//!
//! ## Seed
//! The impulsive solution seeds the finite burn ([`seed`]): the same weighted
//! problem solved for an impulsive velocity change at the burn epoch with the same
//! propagator, then the rocket-equation duration of that delta-V
//! ([`crate::propulsion::burn_for_delta_v`]), placed to start at, or to be centred
//! on, the burn epoch.
//!
//! ## Outcomes
//! [`design_burn`] returns `Err` only for bad input or a failed propagation. A goal
//! that cannot be met is a [`TargetStatus`] with the best point reached: a bound
//! (no burn, or an empty tank) holding the solution, a compromise between goals a
//! single control cannot meet together, or an iteration limit.

pub mod corrector;
pub mod evaluate;
pub mod products;
pub mod replay;
pub mod run;
pub mod seed;

use std::sync::Arc;

use hifitime::Epoch;
use serde::{Deserialize, Serialize};

use crate::propagate::{BurnExecution, Propagator, PropulsiveBurn, ScheduledBurn};
use crate::propulsion::burn::ThrustDirection;
use crate::propulsion::thruster::PropulsionSystem;
use crate::{ApsisError, Result, SpacecraftState};

use crate::schema::target::CorrectorMethod;
use crate::schema::target::CorrectorSettings;
/// The goal vocabulary is part of the problem-file schema (config floor, see
/// [`crate::layers`]); re-exported here, where the targeter uses it.
use crate::schema::target::{ElementKind, Goal, GoalEpoch, GoalSpec, Placement};
pub use run::{run_target, run_target_in, TargetReport};

#[derive(Debug, Clone)]
pub struct TargetRequest {
    /// Any state at or before ignition (EME2000).
    pub initial: SpacecraftState,
    /// Burn placement.
    pub placement: Placement,
    /// Thrust direction (VNB +V for the paper's raises).
    pub direction: ThrustDirection,
    /// Goals with tolerances.
    pub goals: Vec<GoalSpec>,
    /// Osculating or mean elements.
    pub elements: ElementKind,
    /// Where the goals are evaluated.
    pub goal_epoch: GoalEpoch,
    /// Second control: the ignition epoch.
    pub vary_start: bool,
    /// Corrector settings.
    pub settings: CorrectorSettings,
}

/// How a design ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "kebab-case")]
pub enum TargetStatus {
    /// The corrector converged and every goal is within its tolerance.
    Converged,
    /// The iteration limit or a stalled line search stopped the corrector.
    NotConverged {
        /// Why.
        reason: String,
    },
    /// The corrector converged, but `goal` misses its tolerance at the best point:
    /// a bound holds the solution (no burn, an empty tank, the goal epoch) or the
    /// controls cannot meet all goals together.
    Unreachable {
        /// The binding goal.
        goal: Goal,
        /// Why.
        reason: String,
    },
}

/// One goal at the final point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GoalOutcome {
    /// The goal.
    pub goal: Goal,
    /// Achieved value, goal's unit.
    pub achieved: f64,
    /// `achieved - target`, goal's unit.
    pub miss: f64,
    /// Tolerance, goal's unit.
    pub tolerance: f64,
    /// `|miss| / tolerance`.
    pub scaled_miss: f64,
    /// `|miss| <= tolerance`.
    pub met: bool,
}

/// The impulsive solution that seeded the finite burn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ImpulsiveSeed {
    /// Impulsive delta-V, m/s.
    #[serde(rename = "delta_v_ms")]
    pub delta_v_m_s: f64,
    /// Rocket-equation duration of the finite burn with the same delta-V, s.
    pub duration_s: f64,
    /// Fuel of that finite burn, kg.
    pub fuel_kg: f64,
    /// Whether the impulsive corrector converged.
    pub converged: bool,
}

/// One corrector iteration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetIteration {
    /// Controls: duration s, then the start shift s when varied.
    pub controls: Vec<f64>,
    /// Scaled residuals `(g - g*) / tol` (an eccentricity goal of 0 has one per
    /// component of the eccentricity vector).
    pub residuals: Vec<f64>,
    /// Cost, the sum of squared scaled residuals.
    pub cost: f64,
    /// The step taken, in control units.
    pub step: Vec<f64>,
}

/// A designed burn.
#[derive(Debug, Clone)]
pub struct TargetResult {
    /// Outcome.
    pub status: TargetStatus,
    /// Ignition epoch.
    pub start: Epoch,
    /// Duration, s.
    pub duration_s: f64,
    /// The executed burn, measured by the propagation.
    pub execution: BurnExecution,
    /// Tank pressure at ignition, kPa.
    pub tank_pressure_start_kpa: f64,
    /// Tank pressure at cut-off, kPa.
    pub tank_pressure_end_kpa: f64,
    /// Each goal at the final point.
    pub achieved: Vec<GoalOutcome>,
    /// Index of the goal with the largest scaled miss (None without goals).
    pub binding_goal: Option<usize>,
    /// State at the goal epoch.
    pub final_state: SpacecraftState,
    /// The impulsive seed.
    pub impulsive_seed: ImpulsiveSeed,
    /// Corrector history.
    pub iterations: Vec<TargetIteration>,
}

impl TargetResult {
    /// Whether every goal was met.
    pub fn converged(&self) -> bool {
        self.status == TargetStatus::Converged
    }

    /// One sentence for the operator: the status, the goal concerned and the best
    /// point reached.
    pub fn message(&self) -> String {
        let point = format!(
            "best point: burn of {:.3} s from {} ({:.3} m/s, {:.3} kg), {}",
            self.duration_s,
            crate::time::format_iso_utc(self.start),
            self.execution.delta_v_m_s,
            self.execution.fuel_used_kg,
            self.achieved
                .iter()
                .map(|g| format!(
                    "{} achieved {:.6} (miss {:+.6}, tolerance {})",
                    g.goal.label(),
                    g.achieved,
                    g.miss,
                    g.tolerance
                ))
                .collect::<Vec<_>>()
                .join("; ")
        );
        match &self.status {
            TargetStatus::Converged => format!("converged; {point}"),
            TargetStatus::NotConverged { reason } => {
                let goal = self
                    .binding_goal
                    .map(|i| format!(" on {}", self.achieved[i].goal))
                    .unwrap_or_default();
                format!("not converged{goal}: {reason}; {point}")
            }
            TargetStatus::Unreachable { goal, reason } => {
                format!("goal {goal} unreachable: {reason}; {point}")
            }
        }
    }
}

/// A design is accepted when the targeter converged, or when it stopped without
/// declaring convergence but every goal is within its tolerance (its line search
/// can fail to improve a point that already meets the goal).
pub fn goals_met(r: &TargetResult) -> bool {
    r.converged() || (!r.achieved.is_empty() && r.achieved.iter().all(|g| g.met))
}

/// The [`ScheduledBurn`] of a designed burn: `system` firing along `direction`
/// from `start` for `duration_s`.
pub fn scheduled_burn(
    system: Arc<PropulsionSystem>,
    dry_mass_kg: f64,
    direction: ThrustDirection,
    start: Epoch,
    duration_s: f64,
) -> ScheduledBurn {
    ScheduledBurn {
        start,
        duration_s,
        source: Arc::new(PropulsiveBurn {
            system,
            direction,
            dry_mass_kg,
        }),
    }
}

/// Design one burn: the impulsive seed, then the finite-burn corrector (module docs).
pub fn design_burn(
    propagator: &Propagator,
    system: Arc<PropulsionSystem>,
    dry_mass_kg: f64,
    request: &TargetRequest,
) -> Result<TargetResult> {
    validate_request(request, dry_mass_kg)?;
    let problem = evaluate::BurnProblem::new(propagator, system, dry_mass_kg, request)?;
    let seed = seed::impulsive_seed(&problem)?;
    problem.solve_finite(&seed, None)
}

/// Where a neighbouring design ended: its duration and its raw Jacobian `dr/dx` (one
/// column, the duration). A Monte Carlo trial designs the same burn as its nominal from
/// a slightly different state, so the nominal's answer is a better start than the
/// impulsive seed, and its Jacobian spares the finite differences: Broyden's update
/// (`CorrectorMethod::Broyden`) then needs one propagation an iteration instead of two.
#[derive(Debug, Clone, PartialEq)]
pub struct WarmStart {
    /// Duration the neighbour converged to, s.
    pub duration_s: f64,
    /// Its raw Jacobian, residuals x controls.
    pub jacobian: Vec<Vec<f64>>,
    /// The caller's impulsive estimate of the neighbour's burn, s, when it recorded one
    /// ([`Self::shifted`]).
    pub estimate_s: Option<f64>,
}

impl WarmStart {
    /// This warm start for a burn whose impulsive estimate is `estimate_s`: the
    /// neighbour's duration moved by the difference of the two estimates. The estimate
    /// carries the first-order effect of the new state and mass (a trial's deorbit
    /// burn differs from its nominal's by tens of seconds, nearly all of it in the
    /// estimate), so the corrector starts within a fraction of a second of the answer
    /// and needs one or two propagations fewer. Unchanged without a recorded estimate.
    pub fn shifted(&self, estimate_s: f64) -> WarmStart {
        let mut w = self.clone();
        if let Some(e0) = self.estimate_s {
            let d = self.duration_s + (estimate_s - e0);
            if d.is_finite() && d > 0.0 {
                w.duration_s = d;
            }
        }
        w.estimate_s = Some(estimate_s);
        w
    }
}

/// [`design_burn`], started from `warm` when given (then Broyden from the warm
/// Jacobian, and no impulsive seed: the result's `impulsive_seed` is the warm duration
/// with zero delta-V and `converged = false`), also returning where this design ended
/// as the warm start of its neighbours. The converged answer meets the same step
/// tolerance either way (`settings.step_tolerance_s`), so a warm design agrees with the
/// cold one to that tolerance.
pub fn design_burn_warm(
    propagator: &Propagator,
    system: Arc<PropulsionSystem>,
    dry_mass_kg: f64,
    request: &TargetRequest,
    warm: Option<&WarmStart>,
) -> Result<(TargetResult, WarmStart)> {
    validate_request(request, dry_mass_kg)?;
    let usable = |w: &WarmStart| {
        w.duration_s.is_finite()
            && w.duration_s > 0.0
            && w.jacobian.len() == request.goals.len()
            && w.jacobian
                .iter()
                .all(|row| row.len() == 1 && row[0].is_finite())
            && !request.vary_start
    };
    let Some(w) = warm.filter(|w| usable(w)) else {
        let problem = evaluate::BurnProblem::new(propagator, system, dry_mass_kg, request)?;
        let seed = seed::impulsive_seed(&problem)?;
        return solve_keeping(&problem, seed, request.settings.method, None);
    };
    // The durations a warm design may reach: the neighbour's, a quarter longer and 30 s.
    // Bounding the duration there (as a fuel reserve: the tank bound of the problem)
    // lets the problem coast once to the earliest ignition that bound allows, instead of
    // re-propagating the tank-limited coast in every evaluation. A design that ends on
    // the bound is redone cold.
    let longest_s = 1.25 * w.duration_s + 30.0;
    let fuel_kg = request.initial.mass_kg - dry_mass_kg;
    let mut bounded = request.clone();
    if let Ok(b) = crate::propulsion::burn::simulate_burn(
        &system,
        request.initial.mass_kg,
        dry_mass_kg,
        longest_s,
    ) {
        let reserve_kg = fuel_kg - b.fuel_used_kg;
        if reserve_kg
            > bounded
                .settings
                .fuel_reserve_kg
                .max(evaluate::MIN_FUEL_LEFT_KG)
        {
            bounded.settings.fuel_reserve_kg = reserve_kg;
        }
    }
    let problem = evaluate::BurnProblem::new(propagator, system.clone(), dry_mass_kg, &bounded)?;
    let seed = ImpulsiveSeed {
        delta_v_m_s: 0.0,
        duration_s: w.duration_s,
        fuel_kg: 0.0,
        converged: false,
    };
    let (mut result, next) = solve_keeping(
        &problem,
        seed,
        CorrectorMethod::Broyden,
        Some(w.jacobian.clone()),
    )?;
    let (upper_s, _) = problem.duration_upper_s();
    if result.duration_s >= upper_s - request.settings.step_tolerance_s {
        return design_burn_warm(propagator, system, dry_mass_kg, request, None);
    }
    // Anything but convergence is judged by the cold design: the bound was this
    // function's, not the request's, and Newton may converge where Broyden stalls.
    if result.status != TargetStatus::Converged {
        return design_burn_warm(propagator, system, dry_mass_kg, request, None);
    }
    result.impulsive_seed = seed;
    Ok((result, next))
}

/// Correct from `seed` and turn the outcome into a result, reusing the corrector's last
/// evaluation when it is at the outcome's controls.
fn solve_keeping(
    problem: &evaluate::BurnProblem<'_>,
    seed: ImpulsiveSeed,
    method: CorrectorMethod,
    jacobian: Option<Vec<Vec<f64>>>,
) -> Result<(TargetResult, WarmStart)> {
    let (out, last) = problem.correct_keeping_last(seed.duration_s, 0.0, method, jacobian)?;
    let result = match last {
        Some((x, ev)) if x == out.x => problem.result_of(&out, seed, &ev)?,
        _ => problem.result(&out, seed, None)?.0,
    };
    let next = WarmStart {
        duration_s: out.x[0],
        jacobian: out.jacobian.clone(),
        estimate_s: None,
    };
    Ok((result, next))
}

fn validate_request(request: &TargetRequest, dry_mass_kg: f64) -> Result<()> {
    const CTX: &str = "target request";
    request.settings.validate()?;
    if request.goals.is_empty() {
        return Err(ApsisError::invalid(
            CTX,
            "goals",
            0,
            "give at least one goal",
        ));
    }
    for (i, g) in request.goals.iter().enumerate() {
        let t = g.goal.target();
        if !t.is_finite() {
            return Err(ApsisError::invalid(
                CTX,
                format!("goals[{i}]"),
                g.goal,
                "target must be finite",
            ));
        }
        if !(g.tolerance.is_finite() && g.tolerance > 0.0) {
            return Err(ApsisError::invalid(
                CTX,
                format!("goals[{i}].tolerance"),
                g.tolerance,
                "must be finite and > 0",
            ));
        }
        let bad = match g.goal {
            Goal::SmaKm(a) => a <= crate::constants::R_EARTH_KM,
            Goal::Ecc(e) => !(0.0..1.0).contains(&e),
            Goal::PerigeeAltKm(h) | Goal::ApogeeAltKm(h) => h < 0.0,
        };
        if bad {
            return Err(ApsisError::invalid(
                CTX,
                format!("goals[{i}]"),
                g.goal,
                "SMA must exceed the Earth radius, eccentricity lie in [0, 1), altitudes be >= 0",
            ));
        }
    }
    if !(dry_mass_kg.is_finite() && dry_mass_kg > 0.0 && dry_mass_kg < request.initial.mass_kg) {
        return Err(ApsisError::invalid(
            CTX,
            "dry_mass_kg",
            dry_mass_kg,
            format!(
                "must be > 0 and below the initial mass {} kg",
                request.initial.mass_kg
            ),
        ));
    }
    let burn_epoch = request.placement.epoch();
    if burn_epoch < request.initial.epoch {
        return Err(ApsisError::invalid(
            CTX,
            "burn epoch",
            crate::time::format_iso_utc(burn_epoch),
            format!(
                "precedes the initial state epoch {}",
                crate::time::format_iso_utc(request.initial.epoch)
            ),
        ));
    }
    if let GoalEpoch::At(e) = request.goal_epoch {
        if e <= burn_epoch {
            return Err(ApsisError::invalid(
                CTX,
                "goal epoch",
                crate::time::format_iso_utc(e),
                "must follow the burn epoch",
            ));
        }
    }
    Ok(())
}
