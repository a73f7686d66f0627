//! Goal evaluation on the full-model propagation, and the finite-burn solve.
//!
//! The coast from the initial state to the earliest ignition the controls allow is
//! integrated once and shared by every evaluation; each evaluation then propagates
//! from there through the burn to the goal epoch.

use std::sync::Arc;

use hifitime::{Duration, Epoch};
use nalgebra::Vector3;

use super::corrector::{self, ActiveBound, Control, CorrectorOutcome, Termination};
use super::{
    ElementKind, Goal, GoalEpoch, GoalOutcome, GoalSpec, ImpulsiveSeed, Placement, TargetRequest,
    TargetResult, TargetStatus,
};
use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
use crate::elements::kepler::KeplerianElements;
use crate::elements::mean::mean_elements;
use crate::propagate::{BurnExecution, Propagation, Propagator};
use crate::propulsion::thruster::PropulsionSystem;
use crate::{ApsisError, Result, SpacecraftState};

/// Fuel left in the tank at the duration bound at least, kg: keeps the blow-down
/// model away from an empty tank.
pub(crate) const MIN_FUEL_LEFT_KG: f64 = 1e-6;
/// Simpson panels of the empty-tank duration quadrature.
const TANK_QUADRATURE_PANELS: usize = 2000;

/// The elements a goal may refer to, at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalElements {
    /// Semi-major axis, km.
    pub sma_km: f64,
    /// Eccentricity.
    pub ecc: f64,
    /// Eccentricity vector components whose squares sum to `ecc^2` (osculating:
    /// EME2000 `e` vector; mean: `(e cos(w + W), e sin(w + W), 0)`).
    pub ecc_vector: Vector3<f64>,
}

impl GoalElements {
    /// The elements of `state` of the given kind; the measured orbit coasts `state`
    /// over the measurement window with `prop`.
    pub fn measure(prop: &Propagator, state: &SpacecraftState, kind: ElementKind) -> Result<Self> {
        match kind {
            ElementKind::Measured => {
                let m = crate::orbit_measure::measure(prop, state)?.orbit;
                Ok(Self {
                    sma_km: m.sma_km,
                    ecc: m.ecc(),
                    ecc_vector: Vector3::new(m.ex, m.ey, 0.0),
                })
            }
            _ => Self::of(state, kind),
        }
    }

    /// The elements of `state` of the given kind (point values: the measured orbit
    /// needs a propagator, [`Self::measure`]).
    pub fn of(state: &SpacecraftState, kind: ElementKind) -> Result<Self> {
        let (r, v) = (&state.position_km, &state.velocity_kms);
        match kind {
            ElementKind::Osculating => {
                let k = KeplerianElements::from_cartesian(r, v, MU_EARTH_KM3S2)?;
                // e = ((v^2 - mu/r) r - (r . v) v) / mu.
                let e_vec = (r * (v.norm_squared() - MU_EARTH_KM3S2 / r.norm()) - v * r.dot(v))
                    / MU_EARTH_KM3S2;
                Ok(Self {
                    sma_km: k.sma_km,
                    ecc: e_vec.norm(),
                    ecc_vector: e_vec,
                })
            }
            ElementKind::Measured => Err(ApsisError::Numerical(
                "the measured orbit needs a propagation (GoalElements::measure)".into(),
            )),
            ElementKind::Mean => {
                let m = mean_elements(r, v)?;
                let lp = m.argp_rad + m.raan_rad;
                Ok(Self {
                    sma_km: m.sma_km,
                    ecc: m.ecc,
                    ecc_vector: Vector3::new(m.ecc * lp.cos(), m.ecc * lp.sin(), 0.0),
                })
            }
        }
    }

    /// The value a goal measures.
    pub fn value(&self, goal: &Goal) -> f64 {
        match goal {
            Goal::SmaKm(_) => self.sma_km,
            Goal::Ecc(_) => self.ecc,
            Goal::PerigeeAltKm(_) => self.sma_km * (1.0 - self.ecc) - R_EARTH_KM,
            Goal::ApogeeAltKm(_) => self.sma_km * (1.0 + self.ecc) - R_EARTH_KM,
        }
    }
}

/// Whether a goal is imposed through the eccentricity-vector components.
fn uses_ecc_vector(goal: &Goal) -> bool {
    matches!(goal, Goal::Ecc(e) if *e == 0.0)
}

/// Raw residual rows of the goals (goal units) and, per row, its goal index.
pub fn residuals(goals: &[GoalSpec], el: &GoalElements) -> (Vec<f64>, Vec<usize>) {
    let mut r = Vec::with_capacity(goals.len() + 2);
    let mut rows = Vec::with_capacity(goals.len() + 2);
    for (i, g) in goals.iter().enumerate() {
        if uses_ecc_vector(&g.goal) {
            r.extend(el.ecc_vector.iter().copied());
            rows.extend([i, i, i]);
        } else {
            r.push(el.value(&g.goal) - g.goal.target());
            rows.push(i);
        }
    }
    (r, rows)
}

/// Outcomes of the goals at `el`.
pub fn outcomes(goals: &[GoalSpec], el: &GoalElements) -> Vec<GoalOutcome> {
    goals
        .iter()
        .map(|g| {
            let achieved = el.value(&g.goal);
            let miss = achieved - g.goal.target();
            GoalOutcome {
                goal: g.goal,
                achieved,
                miss,
                tolerance: g.tolerance,
                scaled_miss: miss.abs() / g.tolerance,
                met: miss.abs() <= g.tolerance,
            }
        })
        .collect()
}

/// The goal with the largest scaled miss.
pub fn binding(outcomes: &[GoalOutcome]) -> Option<usize> {
    outcomes
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.scaled_miss.total_cmp(&b.1.scaled_miss))
        .map(|(i, _)| i)
}

/// One finite-burn evaluation.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Ignition.
    pub start: Epoch,
    /// Duration, s.
    pub duration_s: f64,
    /// The propagation to the goal epoch.
    pub propagation: Propagation,
    /// The burn (a zero burn when the duration is 0).
    pub execution: BurnExecution,
    /// Elements at the goal epoch.
    pub elements: GoalElements,
}

/// A burn-design problem, ready to evaluate.
#[derive(Debug, Clone)]
pub struct BurnProblem<'a> {
    /// The propagator.
    pub propagator: &'a Propagator,
    /// The propulsion system.
    pub system: Arc<PropulsionSystem>,
    /// Dry mass, kg.
    pub dry_mass_kg: f64,
    /// The request (goals may be replaced by [`Self::with_goals`]).
    pub request: TargetRequest,
    /// Coast state at the earliest ignition the controls allow.
    pub coast: SpacecraftState,
    /// Longest burn the tank allows (leaving the reserve), s.
    pub tank_duration_s: f64,
    /// Fuel at the start, kg.
    pub fuel_kg: f64,
}

impl<'a> BurnProblem<'a> {
    /// Prepare: compute the tank-limited duration and coast to the earliest ignition.
    pub fn new(
        propagator: &'a Propagator,
        system: Arc<PropulsionSystem>,
        dry_mass_kg: f64,
        request: &TargetRequest,
    ) -> Result<Self> {
        let fuel_kg = request.initial.mass_kg - dry_mass_kg;
        let reserve = request.settings.fuel_reserve_kg.max(MIN_FUEL_LEFT_KG);
        if fuel_kg <= reserve {
            return Err(ApsisError::invalid(
                "target request",
                "fuel",
                format!("{fuel_kg} kg"),
                format!("no usable fuel above the reserve of {reserve} kg"),
            ));
        }
        let tank_duration_s = time_to_burn(&system, reserve, fuel_kg)?;
        let mut problem = Self {
            propagator,
            system,
            dry_mass_kg,
            request: request.clone(),
            coast: request.initial,
            tank_duration_s,
            fuel_kg,
        };
        let earliest = problem.earliest_start();
        if earliest > request.initial.epoch {
            problem.coast = propagator
                .propagate(&request.initial, earliest, &[], None)?
                .final_state;
        }
        Ok(problem)
    }

    /// The same problem with other goals (shares the coast).
    pub fn with_goals(&self, goals: Vec<GoalSpec>) -> Self {
        let mut p = self.clone();
        p.request.goals = goals;
        p
    }

    fn shift_bound_s(&self) -> f64 {
        if self.request.vary_start {
            self.request.settings.max_start_shift_s
        } else {
            0.0
        }
    }

    fn earliest_start(&self) -> Epoch {
        let d_max = self.duration_upper_s_unclipped();
        let e =
            self.request.placement.start_for(d_max) - Duration::from_seconds(self.shift_bound_s());
        // CentredOn with a short duration starts later than with a long one.
        let e = e.min(
            self.request.placement.start_for(0.0) - Duration::from_seconds(self.shift_bound_s()),
        );
        e.max(self.request.initial.epoch)
    }

    fn duration_upper_s_unclipped(&self) -> f64 {
        let mut d = self.tank_duration_s;
        if let GoalEpoch::At(goal) = self.request.goal_epoch {
            // The burn must end by the goal epoch for the latest ignition allowed.
            let burn_epoch = self.request.placement.epoch();
            let room_s = (goal - burn_epoch).to_seconds() - self.shift_bound_s();
            let room_s = match self.request.placement {
                Placement::StartAt(_) => room_s,
                Placement::CentredOn(_) => 2.0 * room_s,
            };
            d = d.min(room_s.max(0.0));
        }
        d
    }

    /// The bound on the duration, s, and whether the tank sets it.
    pub fn duration_upper_s(&self) -> (f64, bool) {
        let d = self.duration_upper_s_unclipped();
        (d, d >= self.tank_duration_s)
    }

    /// Ignition epoch for the controls.
    pub fn start_epoch(&self, duration_s: f64, shift_s: f64) -> Epoch {
        self.request.placement.start_for(duration_s) + Duration::from_seconds(shift_s)
    }

    /// Propagate a burn of `duration_s` shifted by `shift_s` to the goal epoch,
    /// with an ephemeris every `output_step_s` when given.
    pub fn evaluate(
        &self,
        duration_s: f64,
        shift_s: f64,
        output_step_s: Option<f64>,
    ) -> Result<Evaluation> {
        let start = self.start_epoch(duration_s, shift_s);
        let end = start + Duration::from_seconds(duration_s);
        let goal_epoch = match self.request.goal_epoch {
            GoalEpoch::BurnEnd => end,
            GoalEpoch::At(e) => e,
        };
        let burn = super::scheduled_burn(
            self.system.clone(),
            self.dry_mass_kg,
            self.request.direction,
            start,
            duration_s,
        );
        // The ephemeris starts at the initial state; the corrector's evaluations at the coast.
        let (from, propagation) = match output_step_s {
            Some(step) => {
                let p = self.propagator.propagate(
                    &self.request.initial,
                    goal_epoch,
                    &[burn],
                    Some(step),
                )?;
                (self.request.initial, p)
            }
            None => (
                self.coast,
                self.propagator
                    .propagate(&self.coast, goal_epoch, &[burn], None)?,
            ),
        };
        let execution = match propagation.burns.first() {
            Some(b) => b.clone(),
            None => {
                // A zero-length burn: the state at its epoch, nothing burned.
                let at = if start > from.epoch {
                    self.propagator
                        .propagate(&from, start, &[], None)?
                        .final_state
                } else {
                    from
                };
                BurnExecution {
                    start: at,
                    end: at,
                    duration_s: 0.0,
                    fuel_used_kg: 0.0,
                    delta_v_m_s: 0.0,
                    mean_thrust_per_jet_n: 0.0,
                    thrust_samples: Vec::new(),
                }
            }
        };
        let elements = GoalElements::measure(
            self.propagator,
            &propagation.final_state,
            self.request.elements,
        )?;
        Ok(Evaluation {
            start,
            duration_s,
            propagation,
            execution,
            elements,
        })
    }

    /// Weights `1 / tol` per residual row.
    pub fn weights(&self) -> Vec<f64> {
        let probe = GoalElements {
            sma_km: 0.0,
            ecc: 0.0,
            ecc_vector: Vector3::zeros(),
        };
        let (_, rows) = residuals(&self.request.goals, &probe);
        rows.iter()
            .map(|&i| 1.0 / self.request.goals[i].tolerance)
            .collect()
    }

    /// The corrector's controls from a starting duration.
    fn controls(&self, duration_s: f64, shift_s: f64) -> Vec<Control> {
        let s = &self.request.settings;
        let (upper, _) = self.duration_upper_s();
        let mut c = vec![Control {
            value: duration_s.clamp(0.0, upper),
            lower: 0.0,
            upper,
            scale: s.duration_scale_s,
            max_step: s.max_duration_step_s,
            fd_step: s.fd_step_s,
            tolerance: s.step_tolerance_s,
        }];
        if self.request.vary_start {
            let lim = s.max_start_shift_s;
            // Never before the initial state.
            let lower = -(self.request.placement.epoch() - self.request.initial.epoch)
                .to_seconds()
                .min(lim);
            c.push(Control {
                value: shift_s.clamp(lower, lim),
                lower,
                upper: lim,
                scale: s.start_scale_s,
                max_step: s.max_start_step_s,
                fd_step: s.fd_step_s,
                tolerance: s.step_tolerance_s,
            });
        }
        c
    }

    /// Run the finite-burn corrector from `duration_s` (and `shift_s`), optionally
    /// with a raw Jacobian to start from.
    pub fn correct(
        &self,
        duration_s: f64,
        shift_s: f64,
        method: crate::schema::target::CorrectorMethod,
        initial_jacobian: Option<Vec<Vec<f64>>>,
    ) -> Result<CorrectorOutcome> {
        Ok(self
            .correct_keeping_last(duration_s, shift_s, method, initial_jacobian)?
            .0)
    }

    /// [`Self::correct`], also returning the corrector's last evaluation with its
    /// controls: when those are the outcome's, [`Self::result_of`] needs no further
    /// propagation.
    pub fn correct_keeping_last(
        &self,
        duration_s: f64,
        shift_s: f64,
        method: crate::schema::target::CorrectorMethod,
        initial_jacobian: Option<Vec<Vec<f64>>>,
    ) -> Result<(CorrectorOutcome, Option<(Vec<f64>, Evaluation)>)> {
        let controls = self.controls(duration_s, shift_s);
        let goals = &self.request.goals;
        let last = std::sync::Mutex::new(None);
        let f = |x: &[f64]| -> Result<Vec<f64>> {
            let shift = x.get(1).copied().unwrap_or(0.0);
            let ev = self.evaluate(x[0], shift, None)?;
            let r = residuals(goals, &ev.elements).0;
            if let Ok(mut l) = last.lock() {
                *l = Some((x.to_vec(), ev));
            }
            Ok(r)
        };
        let out = corrector::solve(
            &f,
            &controls,
            &self.weights(),
            method,
            self.request.settings.max_iterations,
            self.request.settings.line_search_halvings,
            initial_jacobian,
        )?;
        Ok((out, last.into_inner().ok().flatten()))
    }

    /// The finite-burn solve from the impulsive seed.
    pub fn solve_finite(
        &self,
        seed: &ImpulsiveSeed,
        initial_jacobian: Option<Vec<Vec<f64>>>,
    ) -> Result<TargetResult> {
        let method = self.request.settings.method;
        let out = self.correct(seed.duration_s, 0.0, method, initial_jacobian)?;
        self.result(&out, *seed, None).map(|(r, _)| r)
    }

    /// Turn a corrector outcome into a result (one more propagation, with an
    /// ephemeris when `output_step_s` is given).
    pub fn result(
        &self,
        out: &CorrectorOutcome,
        seed: ImpulsiveSeed,
        output_step_s: Option<f64>,
    ) -> Result<(TargetResult, Evaluation)> {
        let shift = out.x.get(1).copied().unwrap_or(0.0);
        let ev = self.evaluate(out.x[0], shift, output_step_s)?;
        let result = self.result_of(out, seed, &ev)?;
        Ok((result, ev))
    }

    /// The result of `out` from `ev`, the evaluation at its controls.
    pub fn result_of(
        &self,
        out: &CorrectorOutcome,
        seed: ImpulsiveSeed,
        ev: &Evaluation,
    ) -> Result<TargetResult> {
        let achieved = outcomes(&self.request.goals, &ev.elements);
        let binding_goal = binding(&achieved);
        let status = self.status(out, &achieved, binding_goal);
        let tank = self.system.tank();
        let fuel0 = ev.execution.start.mass_kg - self.dry_mass_kg;
        let fuel1 = ev.execution.end.mass_kg - self.dry_mass_kg;
        let result = TargetResult {
            status,
            start: ev.start,
            duration_s: ev.duration_s,
            execution: ev.execution.clone(),
            tank_pressure_start_kpa: tank.pressure_kpa(fuel0)?,
            tank_pressure_end_kpa: tank.pressure_kpa(fuel1)?,
            achieved,
            binding_goal,
            final_state: ev.propagation.final_state,
            impulsive_seed: seed,
            iterations: out.iterations.clone(),
        };
        Ok(result)
    }

    fn status(
        &self,
        out: &CorrectorOutcome,
        achieved: &[GoalOutcome],
        binding_goal: Option<usize>,
    ) -> TargetStatus {
        let all_met = achieved.iter().all(|g| g.met);
        let goal = binding_goal
            .map(|i| achieved[i].goal)
            .unwrap_or(Goal::SmaKm(f64::NAN));
        match out.termination {
            Termination::MaxIterations => {
                return TargetStatus::NotConverged {
                    reason: format!(
                        "iteration limit of {} reached",
                        self.request.settings.max_iterations
                    ),
                }
            }
            Termination::Stalled => {
                return TargetStatus::NotConverged {
                    reason: "no step along the Gauss-Newton direction reduced the cost".into(),
                }
            }
            Termination::Converged => {}
        }
        if all_met {
            return TargetStatus::Converged;
        }
        let (upper, tank_limited) = self.duration_upper_s();
        let reason = match out.active.first().copied().flatten() {
            Some(ActiveBound::Lower) => "even no burn is too much: a burn along this direction \
                 moves the goal further from its target (for example a target below the current \
                 perigee with a posigrade burn), so the duration stops at its lower bound 0 s"
                .to_string(),
            Some(ActiveBound::Upper) if tank_limited => format!(
                "the goal needs more fuel than the tank holds: the longest burn, {upper:.3} s, \
                 uses the {:.3} kg of usable fuel (reserve {} kg)",
                self.fuel_kg - self.request.settings.fuel_reserve_kg.max(MIN_FUEL_LEFT_KG),
                self.request.settings.fuel_reserve_kg
            ),
            Some(ActiveBound::Upper) => format!(
                "the burn cannot be longer than {upper:.3} s without running past the goal epoch"
            ),
            None if achieved.len() > out.x.len() => format!(
                "{} control(s) cannot meet {} goals together; this is the weighted \
                 least-squares compromise (scaled misses {}); loosen the tolerances to accept it",
                out.x.len(),
                achieved.len(),
                achieved
                    .iter()
                    .map(|g| format!("{:.3}", g.scaled_miss))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            None => "the corrector reached a stationary point that misses the goal".into(),
        };
        TargetStatus::Unreachable { goal, reason }
    }
}

/// Time to burn the fuel from `fuel_kg` down to `reserve_kg`, s:
/// `int_{reserve}^{fuel} dm / mdot(m)` (Simpson's rule; `mdot` is smooth in the fuel
/// for both the blow-down and tabulated models).
pub fn time_to_burn(system: &PropulsionSystem, reserve_kg: f64, fuel_kg: f64) -> Result<f64> {
    let n = TANK_QUADRATURE_PANELS;
    let h = (fuel_kg - reserve_kg) / n as f64;
    let mut sum = 0.0;
    for k in 0..=n {
        let m = reserve_kg + k as f64 * h;
        let w = if k == 0 || k == n {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let flow = system.performance(m)?.mass_flow_kg_s;
        if flow.is_nan() || flow <= 0.0 {
            return Err(ApsisError::Model {
                model: "propulsion".into(),
                reason: format!(
                    "no mass flow with {m} kg of fuel left: the tank cannot be emptied"
                ),
            });
        }
        sum += w / flow;
    }
    Ok(sum * h / 3.0)
}
