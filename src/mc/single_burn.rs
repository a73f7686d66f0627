//! The single-burn trial of the paper's Figure 3 (right side), on the full force model.
//!
//! # The flow of one trial
//! 1. **Data cut-off (DCO).** The orbit-determination state of Appendix A (07 Aug 2022
//!    04:36:09 UTC) gets the trial's offset drawn from the Appendix A covariance, and
//!    the spacecraft gets the trial's Cd and Cr (Table 3).
//! 2. **Coast to the burn epoch** (05:11:09 UTC) with the trial's coefficients: one
//!    35-minute propagation per trial.
//! 3. **Retarget** the burn from that state with the nominal goals (`a = 6917 km`,
//!    `e = 0` at 08 Aug 2022 11:21:30.809 UTC, the element convention of the problem's
//!    `[target]` table). One control, the duration `d`, and the residuals
//!    `r = (a - a*, e_x, e_y, e_z)` (eccentricity vector: smooth at `e = 0`, see
//!    [`crate::targeter`]) with weights `w_i = 1 / tol_i`. The Gauss-Newton step from
//!    the nominal duration `d0` is
//!
//!    ```text
//!    d1 = d0 - sum_i w_i^2 J_i r_i(d0) / sum_i w_i^2 J_i^2,     J = dr/dd at the nominal
//!    ```
//!
//!    and the residual at `d0` for the perturbed state is either predicted to first
//!    order from the nominal sensitivities ([`RetargetMethod::Linear`], no extra
//!    propagation),
//!
//!    ```text
//!    r(d0) = r_nom(d0) + (dr/dx_b) (x_b - x_b,nom) + (dr/dCd) dCd + (dr/dCr) dCr,
//!    ```
//!
//!    or measured by propagating the planned burn ([`RetargetMethod::Newton`], one
//!    or two full propagations and steps). The perturbations are small (3 m, 1.5 cm/s
//!    and 10 % of drag at the DCO), so the second-order terms the linear prediction
//!    drops are far below the corrector's own tolerance; the test
//!    `linear_retarget_matches_newton` in `tests/mc_flow.rs` checks the two against
//!    each other.
//! 4. **Execute** the retargeted burn with the trial's errors: the thrust
//!    acceleration is scaled by `|dv_exec| / |dv_planned|` (equations 1-2; the mass
//!    flow is left as planned, so the executed finite-burn delta-V is exactly that
//!    factor times the planned one) and the VNB thrust direction is tilted by the
//!    cone error (Figure 2), both fixed for the whole burn.
//! 5. **Post-burn arc** to the target epoch with the stochastic kicks (equations 3-4)
//!    applied instantaneously between propagation legs, 12 h and 24 h after the
//!    nominal ignition.
//!
//! The outcome is the final state, its osculating and Brouwer-Lyddane mean SMA and
//! eccentricity, and the burn's planned and executed delta-V, duration and fuel. The
//! nominal trial (every error off) is run through the same code, so a study with all
//! sources switched off reproduces it exactly and the RIC offsets are about it.
//!
//! # Sensitivities
//! The nominal residual Jacobian with respect to the duration, the six components of
//! the burn-epoch state and the two coefficients is taken once per study by central
//! differences (18 propagations, run in parallel). Central differences have a
//! truncation error `h^2 r''' / 6`; with steps comparable to the dispersions the
//! prediction error is second order in the dispersion in any case.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

use hifitime::{Duration, Epoch};
use nalgebra::{Vector3, Vector6};
use rayon::prelude::*;

use super::plan::{McModel, TrialPlan};
use super::results::{ResultsTable, Shard, TrialOutcome};
use super::{driver, maneuver::ManeuverErrorDraw};
use crate::constants::MU_EARTH_KM3S2;
use crate::dynamics::spaceweather::FluxScale;
use crate::elements::kepler::KeplerianElements;
use crate::elements::mean::mean_elements;
use crate::propagate::{
    Propagation, Propagator, PropulsiveBurn, ScheduledBurn, ThrustSample, ThrustSource,
};
use crate::propulsion::burn::{simulate_burn, ThrustDirection};
use crate::propulsion::thruster::PropulsionSystem;
use crate::scenario::{Scenario, SpacecraftCoefficients};
use crate::schema::montecarlo::McSettings;
use crate::schema::problem::Problem;
use crate::schema::target::ElementKind;
use crate::schema::target::GoalEpoch;
use crate::schema::target::GoalSpec;
use crate::schema::target::Placement;
use crate::schema::target::TargetPlan;
use crate::targeter::evaluate::{residuals, GoalElements};
use crate::targeter::{design_burn, TargetRequest};
use crate::{ApsisError, Result, SpacecraftState};

/// The `[montecarlo.flow]` table lives with the problem-file schema (see [`crate::layers`]).
use crate::schema::montecarlo_flow::{FlowSettings, PlannerCoefficients, RetargetMethod};

/// Number of controls and parameters in the sensitivity matrix: duration, six
/// state components, Cd, Cr.
const N_PARAMS: usize = 9;

/// The nominal design and its linearisation.
#[derive(Debug, Clone)]
pub struct NominalBurn {
    /// Orbit-determination state at the data cut-off, EME2000.
    pub dco_state: SpacecraftState,
    /// Nominal state at the burn epoch.
    pub burn_state: SpacecraftState,
    /// Burn epoch (ignition).
    pub burn_epoch: Epoch,
    /// Target (goal) epoch.
    pub goal_epoch: Epoch,
    /// Nominal coefficients.
    pub coefficients: SpacecraftCoefficients,
    /// Thrust direction (VNB +V for the paper's burn).
    pub direction: ThrustDirection,
    /// Goals with tolerances.
    pub goals: Vec<GoalSpec>,
    /// Element kind of the goals.
    pub elements: ElementKind,
    /// Duration designed by the targeter, s.
    pub design_duration_s: f64,
    /// Status of that design, as text.
    pub design_status: String,
    /// Whether that design met its goals (a study on a failed design is a failed study).
    pub design_converged: bool,
    /// Weights `1 / tol` per residual row.
    pub weights: Vec<f64>,
    /// Raw residuals at the designed duration.
    pub residuals: Vec<f64>,
    /// Raw Jacobian, one row per residual, columns: duration (per s), burn-epoch
    /// state (per km, per km/s), Cd, Cr.
    pub jacobian: Vec<[f64; N_PARAMS]>,
    /// The nominal trial (no errors): duration after its retarget step, s.
    pub duration_s: f64,
    /// The nominal trial's outcome.
    pub outcome: TrialOutcome,
}

impl NominalBurn {
    /// Nominal final state as the results header stores it (EME2000 km, km/s).
    pub fn final_state6(&self) -> [f64; 6] {
        let r = &self.outcome.final_position_km;
        let v = &self.outcome.final_velocity_kms;
        [r.x, r.y, r.z, v.x, v.y, v.z]
    }
}

/// A thrust source with a magnitude error: the acceleration of `burn` times
/// `magnitude_scale`, the mass flow unchanged.
#[derive(Debug, Clone)]
struct ExecutedThrust {
    burn: PropulsiveBurn,
    magnitude_scale: f64,
}

impl ThrustSource for ExecutedThrust {
    fn thrust(&self, epoch: Epoch, state: &SpacecraftState) -> Result<ThrustSample> {
        let mut t = self.burn.thrust(epoch, state)?;
        t.acceleration_kms2 *= self.magnitude_scale;
        Ok(t)
    }
}

/// Propagations and force-model evaluations counted over a phase of a study (for
/// `run.log`; shared by the threads of the phase).
#[derive(Debug, Default)]
pub struct PropagationTally {
    propagations: AtomicU64,
    evaluations: AtomicU64,
}

impl PropagationTally {
    fn add(&self, p: &Propagation) {
        self.propagations.fetch_add(1, Ordering::Relaxed);
        self.evaluations
            .fetch_add(p.stats.rhs_evaluations, Ordering::Relaxed);
    }

    /// Propagations and right-hand-side evaluations so far.
    pub fn counts(&self) -> (u64, u64) {
        (
            self.propagations.load(Ordering::Relaxed),
            self.evaluations.load(Ordering::Relaxed),
        )
    }
}

/// What the setup of a study took, by step (wall times on this run's threads).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SetupProfile {
    /// The targeter's design of the nominal burn, s.
    pub design_wall_s: f64,
    /// Its corrector iterations.
    pub design_iterations: usize,
    /// The central-difference sensitivities, s.
    pub sensitivities_wall_s: f64,
    /// Their propagations and force-model evaluations.
    pub sensitivity_counts: (u64, u64),
    /// The nominal trial, s.
    pub nominal_trial_wall_s: f64,
}

impl SetupProfile {
    /// One `run.log` line.
    pub fn log_line(&self) -> String {
        format!(
            "montecarlo setup: nominal design {:.2} s wall ({} corrector iterations); \
             sensitivities {:.2} s wall ({} propagations, {} force evaluations); nominal trial \
             {:.2} s wall",
            self.design_wall_s,
            self.design_iterations,
            self.sensitivities_wall_s,
            self.sensitivity_counts.0,
            self.sensitivity_counts.1,
            self.nominal_trial_wall_s
        )
    }
}

/// A single-burn Monte Carlo study: models, nominal design and its sensitivities.
#[derive(Debug, Clone)]
pub struct SingleBurnStudy {
    scenario: Scenario,
    nominal_propagator: Propagator,
    system: Arc<PropulsionSystem>,
    dry_mass_kg: f64,
    flow: FlowSettings,
    nominal: NominalBurn,
    duration_upper_s: f64,
    setup: SetupProfile,
    /// Propagations of the trials run so far (every study run of this value).
    tally: Arc<PropagationTally>,
}

/// The burn's ignition and the target epoch of a `[target]` plan, both fixed: the
/// Monte Carlo retargets the duration only, from a fixed ignition, to a fixed epoch.
fn fixed_epochs(ctx: &str, plan: &TargetPlan, vary_start: bool) -> Result<(Epoch, Epoch)> {
    let burn_epoch = match plan.placement {
        Placement::StartAt(e) => e,
        Placement::CentredOn(_) => {
            return Err(ApsisError::invalid(
                ctx,
                "target.placement",
                "centred",
                "the Monte Carlo retargets the duration with a fixed ignition: use `start`",
            ))
        }
    };
    let goal_epoch = match plan.goal_epoch {
        GoalEpoch::At(e) => e,
        GoalEpoch::BurnEnd => {
            return Err(ApsisError::invalid(
                ctx,
                "target.goal_epoch",
                "burn-end",
                "the Monte Carlo needs a fixed target epoch (Appendix A item 7)",
            ))
        }
    };
    if vary_start {
        return Err(ApsisError::invalid(
            ctx,
            "target.vary_start",
            true,
            "the Monte Carlo retargets the duration only (the paper's one control)",
        ));
    }
    Ok((burn_epoch, goal_epoch))
}

impl SingleBurnStudy {
    /// Build the study of `problem`: design the nominal burn with the targeter and
    /// linearise it.
    pub fn new(problem: &Problem, flow: FlowSettings) -> Result<Self> {
        flow.validate()?;
        let ctx = problem.source_path.display().to_string();
        let need = |what: &str| {
            ApsisError::invalid(
                &ctx,
                what,
                "missing",
                "the single-burn Monte Carlo needs [propulsion] and [target] tables",
            )
        };
        let cfg = problem.target.as_ref().ok_or_else(|| need("target"))?;
        let prop_cfg = problem
            .propulsion
            .as_ref()
            .ok_or_else(|| need("propulsion"))?;
        let plan = cfg.plan(&ctx)?;
        let (burn_epoch, goal_epoch) = fixed_epochs(&ctx, &plan, cfg.vary_start)?;
        let system = Arc::new(PropulsionSystem::new(prop_cfg)?);
        let dry_mass_kg = problem.dry_mass_kg()?;
        let scenario = Scenario::new(problem.clone(), goal_epoch)?;
        let nominal_propagator = scenario.propagator()?;
        let request = TargetRequest {
            initial: scenario.initial,
            placement: plan.placement,
            direction: plan.direction,
            goals: plan.goals.clone(),
            elements: cfg.elements,
            goal_epoch: plan.goal_epoch,
            vary_start: false,
            settings: cfg.corrector,
        };
        let t_design = Instant::now();
        let design = design_burn(&nominal_propagator, system.clone(), dry_mass_kg, &request)?;
        let design_wall_s = t_design.elapsed().as_secs_f64();
        let burn_state = nominal_propagator
            .propagate(&scenario.initial, burn_epoch, &[], None)?
            .final_state;
        let mut study = Self {
            duration_upper_s: crate::targeter::evaluate::time_to_burn(
                &system,
                cfg.corrector.fuel_reserve_kg.max(1e-6),
                scenario.initial.mass_kg - dry_mass_kg,
            )?,
            nominal: NominalBurn {
                dco_state: scenario.initial,
                burn_state,
                burn_epoch,
                goal_epoch,
                coefficients: scenario.coefficients,
                direction: plan.direction,
                goals: plan.goals.clone(),
                elements: cfg.elements,
                design_duration_s: design.duration_s,
                design_status: design.message(),
                design_converged: design.converged(),
                weights: Vec::new(),
                residuals: Vec::new(),
                jacobian: Vec::new(),
                duration_s: design.duration_s,
                outcome: placeholder_outcome(),
            },
            scenario,
            nominal_propagator,
            system,
            dry_mass_kg,
            flow,
            setup: SetupProfile {
                design_wall_s,
                design_iterations: design.iterations.len(),
                ..SetupProfile::default()
            },
            tally: Arc::default(),
        };
        let t_sens = Instant::now();
        study.linearise()?;
        study.setup.sensitivities_wall_s = t_sens.elapsed().as_secs_f64();
        study.setup.sensitivity_counts = study.tally.counts();
        study.fly_nominal_trial()?;
        Ok(study)
    }

    /// The nominal trial: every error off, through the same code as the trials (its
    /// propagations are not counted with the trials').
    fn fly_nominal_trial(&mut self) -> Result<()> {
        let t_nominal = Instant::now();
        let zero = self.zero_plan();
        let (outcome, duration_s) = self.trial_with_duration(&McSettings::default(), &zero)?;
        self.nominal.outcome = outcome;
        self.nominal.duration_s = duration_s;
        self.setup.nominal_trial_wall_s = t_nominal.elapsed().as_secs_f64();
        self.tally = Arc::default();
        Ok(())
    }

    /// The nominal design and linearisation.
    pub fn nominal(&self) -> &NominalBurn {
        &self.nominal
    }

    /// What the setup took.
    pub fn setup_profile(&self) -> SetupProfile {
        self.setup
    }

    /// Propagations and force-model evaluations of the trials run so far.
    pub fn trial_counts(&self) -> (u64, u64) {
        self.tally.counts()
    }

    /// The flow settings.
    pub fn flow(&self) -> &FlowSettings {
        &self.flow
    }

    /// The scenario (models, nominal coefficients).
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The post-burn arc over which kicks are drawn: ignition to target epoch.
    pub fn post_burn_arc(&self) -> Duration {
        self.nominal.goal_epoch - self.nominal.burn_epoch
    }

    /// A plan with every error off (the nominal trial).
    pub fn zero_plan(&self) -> TrialPlan {
        TrialPlan {
            seed: 0,
            trial: 0,
            initial_delta_position_km: Vector3::zeros(),
            initial_delta_velocity_kms: Vector3::zeros(),
            cd: self.nominal.coefficients.cd,
            cr: self.nominal.coefficients.cr,
            maneuver: ManeuverErrorDraw::default(),
            kicks: Vec::new(),
            flux_scale: FluxScale::NOMINAL,
        }
    }

    /// Residuals at the goal epoch of a burn of `duration_s` from the burn-epoch
    /// state `at_burn`, with `propagator`; also the final state.
    fn residuals_of(
        &self,
        propagator: &Propagator,
        at_burn: &SpacecraftState,
        duration_s: f64,
    ) -> Result<(Vec<f64>, SpacecraftState)> {
        let burns = self.planned_burn(duration_s);
        let p = propagator.propagate(at_burn, self.nominal.goal_epoch, &burns, None)?;
        self.tally.add(&p);
        let el = GoalElements::of(&p.final_state, self.nominal.elements)?;
        Ok((residuals(&self.nominal.goals, &el).0, p.final_state))
    }

    fn planned_burn(&self, duration_s: f64) -> Vec<ScheduledBurn> {
        if duration_s > 0.0 {
            vec![crate::targeter::scheduled_burn(
                self.system.clone(),
                self.dry_mass_kg,
                self.nominal.direction,
                self.nominal.burn_epoch,
                duration_s,
            )]
        } else {
            Vec::new()
        }
    }

    /// Central-difference sensitivities at the designed duration (module docs).
    fn linearise(&mut self) -> Result<()> {
        let h = self.flow.sensitivity_steps;
        let d0 = self.nominal.design_duration_s;
        let x0 = self.nominal.burn_state;
        let c0 = self.nominal.coefficients;
        let (r0, _) = self.residuals_of(&self.nominal_propagator, &x0, d0)?;
        let weights: Vec<f64> = {
            let probe = GoalElements {
                sma_km: 0.0,
                ecc: 0.0,
                ecc_vector: Vector3::zeros(),
            };
            let (_, rows) = residuals(&self.nominal.goals, &probe);
            rows.iter()
                .map(|&i| 1.0 / self.nominal.goals[i].tolerance)
                .collect()
        };
        let jobs: Vec<(usize, f64)> = (0..N_PARAMS).flat_map(|k| [(k, 1.0), (k, -1.0)]).collect();
        let evals = jobs
            .par_iter()
            .map(|&(k, sign)| {
                let mut x = x0;
                let mut d = d0;
                let mut c = c0;
                let step = match k {
                    0 => h.duration_s,
                    1..=3 => h.position_km,
                    4..=6 => h.velocity_kms,
                    _ => h.coefficient,
                };
                match k {
                    0 => d += sign * step,
                    1..=3 => x.position_km[k - 1] += sign * step,
                    4..=6 => x.velocity_kms[k - 4] += sign * step,
                    7 => c.cd += sign * step,
                    _ => c.cr += sign * step,
                }
                let prop = if k >= 7 {
                    self.scenario.propagator_with(c)?
                } else {
                    self.nominal_propagator.clone()
                };
                Ok((self.residuals_of(&prop, &x, d)?.0, step))
            })
            .collect::<Vec<Result<(Vec<f64>, f64)>>>()
            .into_iter()
            .collect::<Result<Vec<_>>>()?;
        let mut jacobian = vec![[0.0; N_PARAMS]; r0.len()];
        for k in 0..N_PARAMS {
            let (plus, step) = &evals[2 * k];
            let (minus, _) = &evals[2 * k + 1];
            for (row, jr) in jacobian.iter_mut().enumerate() {
                jr[k] = (plus[row] - minus[row]) / (2.0 * step);
            }
        }
        self.nominal.weights = weights;
        self.nominal.residuals = r0;
        self.nominal.jacobian = jacobian;
        Ok(())
    }

    /// One Gauss-Newton step in the duration from `d` with residuals `r`.
    fn gauss_newton_step(&self, d: f64, r: &[f64]) -> f64 {
        let n = &self.nominal;
        let (mut num, mut den) = (0.0, 0.0);
        for ((ri, w), j) in r.iter().zip(&n.weights).zip(&n.jacobian) {
            num += w * w * j[0] * ri;
            den += w * w * j[0] * j[0];
        }
        let step = if den > 0.0 { -num / den } else { 0.0 };
        (d + step).clamp(0.0, self.duration_upper_s)
    }

    /// The planner's retargeted duration for a burn-epoch state it believes in, with
    /// coefficient offsets `dc` (Cd, Cr) from the nominal.
    fn retarget(
        &self,
        planner: &Propagator,
        at_burn: &SpacecraftState,
        dc: [f64; 2],
    ) -> Result<f64> {
        let n = &self.nominal;
        let d0 = n.design_duration_s;
        match self.flow.retarget {
            RetargetMethod::Linear => {
                let dx = Vector6::new(
                    at_burn.position_km.x - n.burn_state.position_km.x,
                    at_burn.position_km.y - n.burn_state.position_km.y,
                    at_burn.position_km.z - n.burn_state.position_km.z,
                    at_burn.velocity_kms.x - n.burn_state.velocity_kms.x,
                    at_burn.velocity_kms.y - n.burn_state.velocity_kms.y,
                    at_burn.velocity_kms.z - n.burn_state.velocity_kms.z,
                );
                let predicted: Vec<f64> = n
                    .residuals
                    .iter()
                    .zip(&n.jacobian)
                    .map(|(r, j)| {
                        r + (0..6).map(|k| j[k + 1] * dx[k]).sum::<f64>()
                            + j[7] * dc[0]
                            + j[8] * dc[1]
                    })
                    .collect();
                Ok(self.gauss_newton_step(d0, &predicted))
            }
            RetargetMethod::Newton => {
                let mut d = d0;
                for _ in 0..self.flow.newton_steps {
                    let (r, _) = self.residuals_of(planner, at_burn, d)?;
                    d = self.gauss_newton_step(d, &r);
                }
                Ok(d)
            }
        }
    }

    /// Run one trial (module docs).
    pub fn trial(&self, settings: &McSettings, plan: &TrialPlan) -> Result<TrialOutcome> {
        self.trial_with_duration(settings, plan).map(|(o, _)| o)
    }

    /// The burn duration the planner retargets for the trial: from the trial's own
    /// coefficients at the true burn state (with the nominal space weather), or from the
    /// nominal coefficients at the state it believes (the DCO state coasted nominally).
    fn planned_duration(
        &self,
        plan: &TrialPlan,
        truth: &Propagator,
        truth_c: SpacecraftCoefficients,
        dco: &SpacecraftState,
        at_burn: &SpacecraftState,
    ) -> Result<f64> {
        let n = &self.nominal;
        Ok(match self.flow.planner_coefficients {
            PlannerCoefficients::Trial => {
                // The planner knows the trial's Cd and Cr but predicts the nominal
                // space weather: the F10.7 / ap factors are an error of the forecast.
                let planner = if plan.flux_scale == FluxScale::NOMINAL {
                    truth.clone()
                } else {
                    self.truth_propagator(truth_c, FluxScale::NOMINAL)?
                };
                self.retarget(
                    &planner,
                    at_burn,
                    [plan.cd - n.coefficients.cd, plan.cr - n.coefficients.cr],
                )?
            }
            PlannerCoefficients::Nominal => {
                let believed = self
                    .nominal_propagator
                    .propagate(dco, n.burn_epoch, &[], None)?;
                self.tally.add(&believed);
                let believed = believed.final_state;
                self.retarget(&self.nominal_propagator, &believed, [0.0, 0.0])?
            }
        })
    }

    fn trial_with_duration(
        &self,
        settings: &McSettings,
        plan: &TrialPlan,
    ) -> Result<(TrialOutcome, f64)> {
        let n = &self.nominal;
        let dco = SpacecraftState {
            position_km: n.dco_state.position_km + plan.initial_delta_position_km,
            velocity_kms: n.dco_state.velocity_kms + plan.initial_delta_velocity_kms,
            ..n.dco_state
        };
        let truth_c = SpacecraftCoefficients {
            cd: plan.cd,
            cr: plan.cr,
        };
        let truth = self.truth_propagator(truth_c, plan.flux_scale)?;
        let coast = truth.propagate(&dco, n.burn_epoch, &[], None)?;
        self.tally.add(&coast);
        let at_burn = coast.final_state;

        let duration_s = self.planned_duration(plan, &truth, truth_c, &dco, &at_burn)?;

        let (burns, planned_dv_kms) =
            self.executed_burn(settings, plan, at_burn.mass_kg, duration_s)?;
        let mut state = at_burn;
        let mut pending = burns;
        let mut execution = None;
        for kick in &plan.kicks {
            let epoch = n.burn_epoch + kick.offset;
            if epoch >= n.goal_epoch {
                break;
            }
            let p = truth.propagate(&state, epoch, &pending, None)?;
            self.tally.add(&p);
            execution = execution.or_else(|| p.burns.first().cloned());
            pending.clear();
            state = p.final_state;
            state.position_km += kick.delta_position_km;
            state.velocity_kms += kick.delta_velocity_kms;
        }
        let p = truth.propagate(&state, n.goal_epoch, &pending, None)?;
        self.tally.add(&p);
        execution = execution.or_else(|| p.burns.first().cloned());
        let fin = p.final_state;
        let osc =
            KeplerianElements::from_cartesian(&fin.position_km, &fin.velocity_kms, MU_EARTH_KM3S2)?;
        let mean = mean_elements(&fin.position_km, &fin.velocity_kms)?;
        let outcome = TrialOutcome {
            final_position_km: fin.position_km,
            final_velocity_kms: fin.velocity_kms,
            osc_sma_km: osc.sma_km,
            osc_ecc: osc.ecc,
            mean_sma_km: Some(mean.sma_km),
            mean_ecc: Some(mean.ecc),
            planned_dv_kms: Some(planned_dv_kms),
            executed_dv_kms: Some(execution.as_ref().map_or(0.0, |e| e.delta_v_m_s * 1e-3)),
            burn_duration_s: Some(duration_s),
            fuel_used_kg: Some(execution.as_ref().map_or(0.0, |e| e.fuel_used_kg)),
        };
        Ok((outcome, duration_s))
    }

    /// The propagator of a trial's truth: coefficients `c`, space-weather factors
    /// `scale`, and the trials' integrator ([`FlowSettings::integrator`]).
    fn truth_propagator(&self, c: SpacecraftCoefficients, scale: FluxScale) -> Result<Propagator> {
        let mut p = if scale == FluxScale::NOMINAL {
            self.scenario.propagator_with(c)?
        } else {
            let library = self.scenario.library.with_flux_scale(scale)?;
            Propagator::new(Arc::new(library.dynamics(c)?), self.scenario.settings)
        };
        if let Some(i) = &self.flow.integrator {
            p.settings = i.apply(p.settings);
        }
        Ok(p)
    }

    /// The burn as executed (magnitude and direction errors) and the planned delta-V.
    fn executed_burn(
        &self,
        settings: &McSettings,
        plan: &TrialPlan,
        mass_kg: f64,
        duration_s: f64,
    ) -> Result<(Vec<ScheduledBurn>, f64)> {
        if duration_s <= 0.0 {
            return Ok((Vec::new(), 0.0));
        }
        let planned_dv_kms =
            simulate_burn(&self.system, mass_kg, self.dry_mass_kg, duration_s)?.delta_v_m_s * 1e-3;
        let dir = self.nominal.direction;
        let err = plan.maneuver.for_finite_burn(
            &settings.maneuver_magnitude,
            planned_dv_kms,
            &dir.unit(),
        );
        let source = ExecutedThrust {
            burn: PropulsiveBurn {
                system: self.system.clone(),
                direction: ThrustDirection::new(dir.frame(), err.thrust_direction)?,
                dry_mass_kg: self.dry_mass_kg,
            },
            magnitude_scale: err.magnitude_scale,
        };
        let burn = ScheduledBurn {
            start: self.nominal.burn_epoch,
            duration_s,
            source: Arc::new(source),
        };
        Ok((vec![burn], planned_dv_kms))
    }

    /// Run shard `shard` of the study `model` (progress bar unless `quiet`).
    pub fn run(&self, model: &McModel, shard: Shard, quiet: bool) -> Result<ResultsTable> {
        self.run_labelled(model, shard, quiet, "trials")
    }

    /// [`Self::run`] with the progress bar's name for the batch.
    pub fn run_labelled(
        &self,
        model: &McModel,
        shard: Shard,
        quiet: bool,
        label: &'static str,
    ) -> Result<ResultsTable> {
        let options = driver::RunOptions {
            post_burn_arc: self.post_burn_arc(),
            quiet,
            label,
            extra_config_hash: self.config_hash(),
            nominal_final: Some(self.nominal.final_state6()),
        };
        let settings = model.settings().clone();
        driver::run_shard(model, shard, &options, |plan| self.trial(&settings, plan))
    }

    /// Hash of what defines the trials besides the error settings: the problem (its
    /// serialised form) and the flow settings.
    pub fn config_hash(&self) -> u64 {
        let mut text = serde_json::to_string(&self.scenario.problem).unwrap_or_default();
        text.push_str(&serde_json::to_string(&self.flow).unwrap_or_default());
        crate::schema::montecarlo::fnv1a_64(text.as_bytes())
    }
}

fn placeholder_outcome() -> TrialOutcome {
    TrialOutcome {
        final_position_km: Vector3::zeros(),
        final_velocity_kms: Vector3::zeros(),
        osc_sma_km: 0.0,
        osc_ecc: 0.0,
        mean_sma_km: None,
        mean_ecc: None,
        planned_dv_kms: None,
        executed_dv_kms: None,
        burn_duration_s: None,
        fuel_used_kg: None,
    }
}
