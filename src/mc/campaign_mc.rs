//! Campaign Monte Carlo (the paper's future work, section 3.1): the whole Table 2
//! orbit raise under execution errors and an uncertain thrust scale factor, each
//! later burn retargeted from the dispersed state with a thrust estimate calibrated
//! on the first, small burns; the end-of-life margin of every trial.
//!
//! # Error model (stated; every number is a setting)
//! Equations 1-2 split the magnitude error into a proportional "thrust performance"
//! part (2.5 % of the planned delta-V) and a flat part from the attitude-control
//! thrusters (1.33e-4 km/s). Over a campaign the two behave differently:
//! - the **thrust scale factor** is a property of the hardware, common to every
//!   burn: the true factor is `k = 1 + sigma_k N(0, 1)` times the file's
//!   `thrust_scale_factor`, drawn once per trial (default `sigma_k = 2.5 %`, the
//!   proportional part of equation 2 read as a bias). It enters thrust and mass flow
//!   as the problem's `convention` says (Table 2's `scale_both`: same Isp);
//! - the **flat part** is random from burn to burn (default 1.33e-4 km/s 1-sigma,
//!   no proportional random part), and the **direction error** is Table 3's 1 deg
//!   cone with uniform azimuth, drawn per burn.
//!
//! # Calibration
//! The planner starts from `k_hat = 1`. After each calibration burn (default burns 1
//! and 2, the 10 s and 20 s checkout burns) it measures the achieved finite-burn
//! delta-V `y = dv_exec + N(0, sigma_y)` (orbit determination before and after the
//! burn; default `sigma_y = 5 mm/s`), inverts its burn model for the factor that
//! gives it, `dv(k_i) = y` (the delta-V is nearly, not exactly, proportional to `k`:
//! the blow-down thrust curve depends on the fuel used), and combines these
//! measurements with the prior as a scalar Kalman filter in information form, each
//! weighted by `H_i^2 / R_i` with `H_i = d dv / dk` and
//! `R_i = sigma_y^2 + sigma_exec^2`:
//!
//! ```text
//! 1/P = 1/sigma_k^2 + sum H_i^2 / R_i,      k_hat = P (1/sigma_k^2 + sum k_i H_i^2 / R_i)
//! ```
//!
//! With Table 3's flat error (0.133 m/s against burns of 0.58 and 1.13 m/s) the
//! posterior sigma is barely below the prior: small burns calibrate the thrust only
//! if the attitude-control contribution is small or itself known. The report gives
//! the posterior sigma and the realised estimate errors.
//!
//! # Trial
//! Burn by burn, as [`crate::campaign`] flies the plan: the earliest ignition, the
//! mean apsis the type requires, the fixed duration or the targeter's design (with
//! the planner's thrust estimate) of the controlled mean altitude at cut-off, centred
//! on that apsis; the burn is then executed with the true thrust and that burn's
//! errors, and the next burn is planned from the resulting (dispersed) state. The
//! planner knows the state and the mass after each burn (GPS orbit determination
//! and tank telemetry; the 3 m OD error of Appendix A is negligible here). After
//! the final coast the end-of-life deorbit ([`crate::eol::deorbit`]) is designed
//! with the true thrust from the trial's final orbit and fuel, giving the margin
//! over the unusable residual; the reserve holds when the margin is at least the
//! required 9 kg.

use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use hifitime::{Duration, Epoch};
use rand::Rng;
use rand_chacha::ChaCha20Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use serde::Serialize;

use super::campaign_plan::{BurnLength, BurnTiming, FlightPlan, PlannedBurn};
use super::flow::McOverrides;
use super::maneuver::{elevation_from_normals, tilt, ManeuverErrorDraw};
use super::report::Stat;
use super::shares::{regression_shares, SourceRegressors};
use super::stats::summarize;
use crate::apsides::impulsive_estimate;
use crate::apsides::next_apsis_sampled;
use crate::campaign::targeter_goal;
use crate::dynamics::spaceweather::FluxScale;
use crate::elements::mean::mean_elements;
use crate::eol::{deorbit_warm, eol_propagator, EolContext};
use crate::files::atomic::write_atomic_str;
use crate::orbit_measure::coast;
use crate::orbit_measure::latest_at_or_before;
use crate::orbit_measure::Apsis;
use crate::propagate::{Propagator, PropulsiveBurn, ScheduledBurn, ThrustSample, ThrustSource};
use crate::propulsion::burn::{simulate_burn, ThrustDirection};
use crate::propulsion::thruster::PropulsionSystem;
use crate::scenario::Scenario;
use crate::schema::campaign::{burn_apsis, placed_burn_span_s, CampaignConfig, ASSUMED_BURN_S};
use crate::schema::eol::EolConfig;
use crate::schema::problem::Problem;
use crate::schema::target::Goal;
use crate::schema::target::GoalEpoch;
use crate::schema::target::GoalSpec;
use crate::schema::target::Placement;
use crate::targeter::evaluate::GoalElements;
use crate::targeter::{design_burn_warm, TargetRequest, WarmStart};
use crate::{ApsisError, Result, SpacecraftState};

/// The campaign study's `[montecarlo]` table lives with the problem-file schema
/// (see [`crate::layers`]).
use crate::schema::montecarlo_campaign::{CalibrationSettings, CampaignMcSettings};

/// Key tags of this module's random streams (distinct from the single-burn sources
/// 1-7 of [`super::rng::RandomSource`]).
const TAG_THRUST_SCALE: u64 = 101;
const TAG_MAGNITUDE: u64 = 200;
const TAG_DIRECTION: u64 = 300;
const TAG_CALIBRATION: u64 = 400;
const TAG_SPACE_WEATHER: u64 = 500;

/// The stream of (seed, `tag`, trial): [`super::rng::tagged_rng`], the single-burn
/// study's construction.
fn stream(seed: u64, trial: u64, tag: u64) -> ChaCha20Rng {
    super::rng::tagged_rng(seed, trial, tag)
}

/// Every random input of one campaign trial.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignDraws {
    /// True thrust scale over the file's.
    pub thrust_scale: f64,
    /// Per burn: magnitude and direction errors.
    pub burns: Vec<ManeuverErrorDraw>,
    /// Per burn: standard normal of the delta-V measurement.
    pub measurement_z: Vec<f64>,
    /// Factors on F10.7 and ap for the whole trial.
    pub flux_scale: FluxScale,
}

impl CampaignMcSettings {
    /// The 1-sigma of the true thrust scale (0 when that error is off).
    fn thrust_scale_sigma(&self) -> f64 {
        if self.thrust_scale.enabled {
            self.thrust_scale.sigma_fraction
        } else {
            0.0
        }
    }

    /// The draws of trial `trial` for `n_burns` burns.
    pub fn draws(&self, trial: u64, n_burns: usize) -> CampaignDraws {
        let thrust_scale = if self.thrust_scale.enabled {
            let z: f64 = stream(self.seed, trial, TAG_THRUST_SCALE).sample(StandardNormal);
            1.0 + self.thrust_scale.sigma_fraction * z
        } else {
            1.0
        };
        let burns = (0..n_burns as u64)
            .map(|j| {
                let magnitude_z = if self.maneuver_magnitude.enabled {
                    stream(self.seed, trial, TAG_MAGNITUDE + j).sample(StandardNormal)
                } else {
                    0.0
                };
                if !self.maneuver_direction.enabled {
                    return ManeuverErrorDraw {
                        magnitude_z,
                        ..Default::default()
                    };
                }
                let mut r = stream(self.seed, trial, TAG_DIRECTION + j);
                let n1: f64 = r.sample(StandardNormal);
                let n2: f64 = r.sample(StandardNormal);
                let azimuth_rad = std::f64::consts::TAU * r.random::<f64>();
                ManeuverErrorDraw {
                    magnitude_z,
                    elevation_rad: elevation_from_normals(&self.maneuver_direction, n1, n2),
                    azimuth_rad,
                }
            })
            .collect();
        let measurement_z = (0..n_burns as u64)
            .map(|j| stream(self.seed, trial, TAG_CALIBRATION + j).sample(StandardNormal))
            .collect();
        let flux_scale = self
            .space_weather
            .draw(&mut stream(self.seed, trial, TAG_SPACE_WEATHER));
        CampaignDraws {
            thrust_scale,
            burns,
            measurement_z,
            flux_scale,
        }
    }
}

/// A thrust source with a per-burn magnitude error: the acceleration times
/// `magnitude_scale`, the mass flow unchanged.
#[derive(Debug, Clone)]
struct ScaledThrust {
    burn: PropulsiveBurn,
    magnitude_scale: f64,
}

impl ThrustSource for ScaledThrust {
    fn thrust(&self, epoch: Epoch, state: &SpacecraftState) -> Result<ThrustSample> {
        let mut t = self.burn.thrust(epoch, state)?;
        t.acceleration_kms2 *= self.magnitude_scale;
        Ok(t)
    }
}

/// One burn of one trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrialBurn {
    /// Commanded duration, s.
    pub duration_s: f64,
    /// Delta-V the planner expected, m/s.
    #[serde(rename = "planned_dv_ms")]
    pub planned_dv_m_s: f64,
    /// Executed finite-burn delta-V, m/s.
    #[serde(rename = "executed_dv_ms")]
    pub executed_dv_m_s: f64,
    /// Fuel used, kg.
    pub fuel_kg: f64,
    /// Mean perigee altitude at cut-off, km.
    pub post_perigee_alt_km: f64,
    /// Mean apogee altitude at cut-off, km.
    pub post_apogee_alt_km: f64,
    /// Planner's thrust estimate used for this burn (over the file's factor).
    pub thrust_estimate: f64,
}

/// What one campaign trial gives.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CampaignTrial {
    /// Trial index.
    pub trial: u64,
    /// True thrust scale over the file's.
    pub thrust_scale: f64,
    /// Final thrust estimate.
    pub thrust_estimate: f64,
    /// Its posterior 1-sigma.
    pub thrust_estimate_sigma: f64,
    /// The burns.
    pub burns: Vec<TrialBurn>,
    /// Final mean perigee altitude, km.
    pub final_perigee_alt_km: f64,
    /// Final mean apogee altitude, km.
    pub final_apogee_alt_km: f64,
    /// Final mean SMA, km.
    pub final_sma_km: f64,
    /// Final mean eccentricity.
    pub final_ecc: f64,
    /// Total campaign fuel, kg.
    pub campaign_fuel_kg: f64,
    /// Fuel left after the campaign, kg.
    pub fuel_remaining_kg: f64,
    /// Deorbit fuel, kg (NaN-free: 0 when the deorbit was not run).
    pub deorbit_fuel_kg: f64,
    /// End-of-life margin over the unusable residual, kg.
    pub margin_kg: f64,
    /// Whether the deorbit was feasible and the margin meets the reserve.
    pub reserve_met: bool,
}

/// The problem's validated `[campaign]`: the execution settings every plan flies with
/// (checkout, final coast, apsis and goal measure, tolerance, targeter).
pub fn campaign_of(problem: &Problem) -> Result<CampaignConfig> {
    let ctx = problem.source_path.display().to_string();
    let config = problem.campaign.clone().ok_or_else(|| {
        ApsisError::invalid(
            &ctx,
            "campaign",
            "missing",
            "the campaign Monte Carlo needs a [campaign] table",
        )
    })?;
    config.validate(&ctx)?;
    Ok(config)
}

/// A bound on the last cut-off of any trial of `plan`: as the campaign's own bound
/// ([`placed_burn_span_s`]), each apsis-placed burn waiting the campaign's checkout
/// interval plus the apsis search window; a burn at a fixed epoch ends by that epoch
/// plus twice its duration and ten minutes (a re-targeted burn may grow). A
/// [`FlightPlan`]'s burns carry no per-burn `wait_after_s`, so this bound uses the
/// checkout interval where [`CampaignConfig::end_bound`] uses each burn's own wait; the
/// models' span is the later of the two.
pub(crate) fn plan_span_end(plan: &FlightPlan, config: &CampaignConfig, t0: Epoch) -> Epoch {
    let mut t = t0;
    for b in &plan.burns {
        let d = match b.length {
            BurnLength::Fixed(d) | BurnLength::PlanGoal(d) => d,
            BurnLength::Goal(_) => ASSUMED_BURN_S,
        };
        match b.timing {
            BurnTiming::NextApsis => {
                if let Some(nb) = b.not_before {
                    t = t.max(nb);
                }
                t += Duration::from_seconds(placed_burn_span_s(config.checkout_interval_s, d));
            }
            BurnTiming::CentredAt(e) | BurnTiming::StartAt(e) => {
                t = t.max(e) + Duration::from_seconds(2.0 * d + 600.0);
            }
        }
    }
    t
}

/// A campaign Monte Carlo of one [`FlightPlan`], ready to run.
#[derive(Debug, Clone)]
pub struct CampaignStudy {
    scenario: Scenario,
    propagator: Propagator,
    eol_propagator: Propagator,
    nominal_system: Arc<PropulsionSystem>,
    dry_mass_kg: f64,
    config: CampaignConfig,
    eol: EolConfig,
    settings: CampaignMcSettings,
    plan: FlightPlan,
    /// Per burn, the goal a [`BurnLength::PlanGoal`] burn is re-targeted to (resolved
    /// from the nominal flight; `None` for the other burns).
    plan_goals: Vec<Option<(Goal, f64)>>,
    /// Calibration burns (1-based): the plan's, else the settings'.
    calibration_burns: Vec<usize>,
    /// The nominal trial, flown cold when the study is built.
    nominal: Option<CampaignTrial>,
    /// Where the nominal's designs ended: every trial's designs start there.
    warm: WarmStarts,
}

/// Where the nominal trial's burn designs ended ([`crate::targeter::WarmStart`]), per
/// campaign burn (with the goal's kind: a warm start is used only for the same kind of
/// goal) and per deorbit step.
#[derive(Debug, Clone, Default)]
struct WarmStarts {
    burns: Vec<Option<(std::mem::Discriminant<Goal>, WarmStart)>>,
    deorbit: Vec<Option<WarmStart>>,
}

/// One flight of the plan.
struct Flight {
    trial: CampaignTrial,
    /// Resolved plan goals (resolving flights).
    goals: Vec<Option<(Goal, f64)>>,
    /// Where the designs ended.
    warm: WarmStarts,
}

/// One burn's timing in a trial: the placement, the mean elements before the burn
/// (the targeter's goal form) and the ignition-side state.
struct Placed {
    placement: Placement,
    pre: crate::elements::mean::MeanElements,
    /// States the apsis search integrated from the earliest ignition on (time order;
    /// empty for a burn at a fixed epoch).
    states: Vec<SpacecraftState>,
    /// The impulsive estimate of a goal burn's duration at the apsis, s.
    estimate_s: Option<f64>,
}

/// Burn `j` of the plan in one trial: where it sits and what the planner flies it with.
struct Leg<'a> {
    j: usize,
    spec: &'a PlannedBurn,
    placed: &'a Placed,
    /// The state at the earliest ignition.
    s_early: SpacecraftState,
    /// The truth's propagator (the design's own when it flies the nominal weather).
    prop: &'a Propagator,
    planner: &'a Arc<PropulsionSystem>,
}

/// A goal burn to design ([`CampaignStudy::design_goal_burn`]): the leg, its resolved
/// goal and the nominal's warm starts.
struct GoalBurn<'a> {
    leg: &'a Leg<'a>,
    goal: Goal,
    tolerance: f64,
    warm: Option<&'a WarmStarts>,
}

/// A designed goal burn: its ignition and duration, the state the truth flies it from
/// (the design's ignition state when the truth flies the same weather), and where the
/// design ended (with the goal's kind).
struct DesignedBurn {
    start: Epoch,
    duration_s: f64,
    flight_from: Option<SpacecraftState>,
    end: (std::mem::Discriminant<Goal>, WarmStart),
}

/// One burn as the truth flies it ([`CampaignStudy::execute_burn`]).
struct Execution<'a> {
    trial: u64,
    spec: &'a PlannedBurn,
    /// The trial's magnitude and direction errors of this burn.
    draw: &'a ManeuverErrorDraw,
    planner: &'a Arc<PropulsionSystem>,
    truth: &'a Arc<PropulsionSystem>,
    prop: &'a Propagator,
    start: Epoch,
    duration_s: f64,
    /// The state the flight starts from (at or before `start`).
    from: SpacecraftState,
    /// Mass at ignition, kg.
    mass_kg: f64,
}

/// What an executed burn did: the planned and executed delta-V (m/s), its fuel, and
/// the state at its end.
struct Executed {
    planned_m_s: f64,
    executed_dv_m_s: f64,
    fuel_kg: f64,
    state: SpacecraftState,
    end: Epoch,
}

impl Executed {
    /// The trial's record of this burn of `duration_s`, flown with the thrust estimate
    /// `k_hat`: what it did and the mean apsides after it.
    fn record(&self, duration_s: f64, k_hat: f64) -> Result<TrialBurn> {
        let post = mean_elements(&self.state.position_km, &self.state.velocity_kms)?;
        Ok(TrialBurn {
            duration_s,
            planned_dv_m_s: self.planned_m_s,
            executed_dv_m_s: self.executed_dv_m_s,
            fuel_kg: self.fuel_kg,
            post_perigee_alt_km: post.perigee_altitude_km(),
            post_apogee_alt_km: post.apogee_altitude_km(),
            thrust_estimate: k_hat,
        })
    }
}

/// The end of a trial's flight ([`CampaignStudy::end_of_life`]).
struct EndOfLife {
    /// Final mean elements.
    mean: crate::elements::mean::MeanElements,
    fuel_remaining_kg: f64,
    deorbit_fuel_kg: f64,
    margin_kg: f64,
    reserve_met: bool,
    /// Where the deorbit designs ended.
    deorbit_ends: Vec<Option<WarmStart>>,
}

/// The scalar Kalman filter of the thrust scale in information form (module docs):
/// information, information-weighted sum, and the estimate `k_hat` the planner uses.
struct ThrustFilter {
    info: f64,
    weighted: f64,
    k_hat: f64,
}

impl ThrustFilter {
    /// The prior of a thrust-scale 1-sigma `sigma_k` about 1 (infinite information,
    /// no update, when it is 0).
    fn new(sigma_k: f64) -> Self {
        let (info, weighted) = if sigma_k > 0.0 {
            (1.0 / (sigma_k * sigma_k), 1.0 / (sigma_k * sigma_k))
        } else {
            (f64::INFINITY, f64::INFINITY)
        };
        Self {
            info,
            weighted,
            k_hat: 1.0,
        }
    }

    /// Fold in a measurement `k_meas` of k with weight (inverse variance) `w`.
    fn update(&mut self, w: f64, k_meas: f64) {
        self.info += w;
        self.weighted += w * k_meas;
        self.k_hat = self.weighted / self.info;
    }

    /// The estimate's posterior 1-sigma (0 when there is no prior).
    fn sigma(&self) -> f64 {
        if self.info.is_finite() {
            self.info.sqrt().recip()
        } else {
            0.0
        }
    }
}

/// Refuse a burn of trial `trial` that would ignite before `s_early` (the previous
/// burn's cut-off or the initial epoch).
fn ignites_in_order(
    trial: u64,
    spec: &PlannedBurn,
    start: Epoch,
    s_early: &SpacecraftState,
) -> Result<()> {
    if start < s_early.epoch {
        return Err(ApsisError::Model {
            model: "campaign Monte Carlo".into(),
            reason: format!(
                "trial {trial}: {} would ignite at {}, before the previous cut-off or the \
                 initial epoch ({})",
                spec.name,
                crate::time::format_iso_utc(start),
                crate::time::format_iso_utc(s_early.epoch)
            ),
        });
    }
    Ok(())
}

/// A burn of no length: the coast to its ignition `start` and the mean apsides there,
/// with the thrust estimate `k_hat` it would have used.
fn coasted_burn(
    prop: &Propagator,
    s_early: &SpacecraftState,
    start: Epoch,
    k_hat: f64,
) -> Result<(TrialBurn, SpacecraftState)> {
    let at = coast(prop, s_early, start)?;
    let m = mean_elements(&at.position_km, &at.velocity_kms)?;
    let burn = TrialBurn {
        duration_s: 0.0,
        planned_dv_m_s: 0.0,
        executed_dv_m_s: 0.0,
        fuel_kg: 0.0,
        post_perigee_alt_km: m.perigee_altitude_km(),
        post_apogee_alt_km: m.apogee_altitude_km(),
        thrust_estimate: k_hat,
    };
    Ok((burn, at))
}

/// One trial's record: its draws' thrust scale, the filter's final estimate, its
/// burns (whose fuel sums to the campaign's) and its end of life.
fn campaign_trial(
    trial: u64,
    draws: &CampaignDraws,
    filter: &ThrustFilter,
    burns: Vec<TrialBurn>,
    end: &EndOfLife,
) -> CampaignTrial {
    let m = &end.mean;
    CampaignTrial {
        trial,
        thrust_scale: draws.thrust_scale,
        thrust_estimate: filter.k_hat,
        thrust_estimate_sigma: filter.sigma(),
        campaign_fuel_kg: burns.iter().map(|b| b.fuel_kg).sum(),
        burns,
        final_perigee_alt_km: m.perigee_altitude_km(),
        final_apogee_alt_km: m.apogee_altitude_km(),
        final_sma_km: m.sma_km,
        final_ecc: m.ecc,
        fuel_remaining_kg: end.fuel_remaining_kg,
        deorbit_fuel_kg: end.deorbit_fuel_kg,
        margin_kg: end.margin_kg,
        reserve_met: end.reserve_met,
    }
}

impl CampaignStudy {
    /// The study of the problem's own hand design: its `[campaign]`, `[propulsion]` and
    /// `[montecarlo]` (as [`FlightPlan::from_campaign`] reads it).
    pub fn new(problem: &Problem, settings: CampaignMcSettings) -> Result<Self> {
        let ctx = problem.source_path.display().to_string();
        let config = campaign_of(problem)?;
        let plan = FlightPlan::from_campaign(&config, &settings.calibration.burns, &ctx)?;
        Self::with_plan(problem, settings, plan)
    }

    /// The study of `plan` flown on `problem` (its initial state, spacecraft, force
    /// model, propulsion, `[campaign]` execution settings and `[eol]`) under the error
    /// model `settings`. The plan's re-targeted burns get their goals from its nominal
    /// flight here (module docs of [`super::campaign_plan`]).
    pub fn with_plan(
        problem: &Problem,
        settings: CampaignMcSettings,
        plan: FlightPlan,
    ) -> Result<Self> {
        let ctx = problem.source_path.display().to_string();
        let config = campaign_of(problem)?;
        if plan.is_empty() {
            return Err(ApsisError::invalid(&ctx, "plan", 0, "a plan needs a burn"));
        }
        let calibration_burns = plan
            .calibration_burns
            .clone()
            .unwrap_or_else(|| settings.calibration.burns.clone());
        let mut check = settings.clone();
        check.calibration.burns = calibration_burns.clone();
        check.validate(plan.len())?;
        let eol = problem.eol.clone().unwrap_or_default();
        eol.validate(&ctx)?;
        let propulsion = crate::schema::problem::propulsion_config(problem)?;
        let nominal_system = Arc::new(PropulsionSystem::new(&propulsion)?);
        let dry_mass_kg = problem.dry_mass_kg()?;
        let initial = crate::scenario::initial_state(problem)?;
        // The template's goals must lie the way its burns thrust, as in `evaluate`.
        crate::apsides::check_burn_directions(
            &ctx,
            &config.burns,
            &crate::elements::mean::mean_elements(&initial.position_km, &initial.velocity_kms)?,
            &nominal_system,
            dry_mass_kg,
            initial.mass_kg,
        )?;
        // Models must cover the longest trial: the campaign's own bound, or the plan's.
        let end = (plan_span_end(&plan, &config, initial.epoch)
            + Duration::from_seconds(config.final_coast_s.unwrap_or(config.checkout_interval_s))
            + Duration::from_seconds(eol.span_bound_s() + 86400.0))
        .max(config.end_bound(&ctx, initial.epoch, eol.span_bound_s() + 86400.0)?);
        let scenario = Scenario::new(problem.clone(), end)?;
        let mut propagator = scenario.propagator()?;
        // No thrust-history samples are needed: one per burn.
        propagator.thrust_sample_step_s = 1e9;
        let mut eol_propagator = eol_propagator(&scenario, &eol, end)?;
        eol_propagator.thrust_sample_step_s = 1e9;
        if let Some(i) = &settings.integrator {
            propagator.settings = i.apply(propagator.settings);
            eol_propagator.settings = i.apply(eol_propagator.settings);
        }
        let n = plan.len();
        let mut study = Self {
            scenario,
            propagator,
            eol_propagator,
            nominal_system,
            dry_mass_kg,
            config,
            eol,
            settings,
            plan,
            plan_goals: vec![None; n],
            calibration_burns,
            nominal: None,
            warm: WarmStarts::default(),
        };
        let draws = study.nominal_draws();
        if study
            .plan
            .burns
            .iter()
            .any(|b| matches!(b.length, BurnLength::PlanGoal(_)))
        {
            study.plan_goals = study.fly(u64::MAX, &draws, true, None)?.goals;
        }
        // The nominal, cold: the reference every trial's designs start from.
        let nominal = study.fly(u64::MAX, &draws, false, None)?;
        study.nominal = Some(nominal.trial);
        study.warm = nominal.warm;
        Ok(study)
    }

    /// The settings.
    pub fn settings(&self) -> &CampaignMcSettings {
        &self.settings
    }

    /// The plan flown.
    pub fn plan(&self) -> &FlightPlan {
        &self.plan
    }

    /// The calibration burns (1-based) the trials measure.
    pub fn calibration_burns(&self) -> &[usize] {
        &self.calibration_burns
    }

    fn system_with_scale(&self, k: f64) -> Result<Arc<PropulsionSystem>> {
        if k == 1.0 {
            return Ok(self.nominal_system.clone());
        }
        // Scaled from the validated system: a per-trial factor is not a value the
        // user wrote, so it gets no "unusual value" warning.
        Ok(Arc::new(self.nominal_system.with_thrust_scale(k)?))
    }

    /// The thrust factor `k` whose burn of `duration_s` from `mass_kg` gives the
    /// finite-burn delta-V `y_m_s` (Newton's method from `k0` on the burn summary,
    /// which carries the blow-down thrust curve: the delta-V is not exactly
    /// proportional to `k`, since a stronger burn also runs further down the curve),
    /// and `d dv / dk` there, m/s.
    fn invert_delta_v(
        &self,
        y_m_s: f64,
        mass_kg: f64,
        duration_s: f64,
        k0: f64,
    ) -> Result<(f64, f64)> {
        const DK: f64 = 1e-4;
        let dv = |k: f64| -> Result<f64> {
            let system = self.system_with_scale(k)?;
            Ok(simulate_burn(&system, mass_kg, self.dry_mass_kg, duration_s)?.delta_v_m_s)
        };
        let mut k = k0;
        let mut slope = 0.0;
        for _ in 0..8 {
            let f = dv(k)? - y_m_s;
            slope = (dv(k + DK)? - dv(k - DK)?) / (2.0 * DK);
            // A flat or NaN slope: keep the last point.
            if slope.is_nan() || slope <= 0.0 {
                break;
            }
            let step = f / slope;
            // The delta-V is nearly linear in k: one or two steps reach 1e-12.
            k = (k - step).clamp(0.5, 1.5);
            if step.abs() < 1e-12 {
                break;
            }
        }
        Ok((k, slope))
    }

    fn nominal_draws(&self) -> CampaignDraws {
        CampaignDraws {
            thrust_scale: 1.0,
            burns: vec![ManeuverErrorDraw::default(); self.plan.len()],
            measurement_z: vec![0.0; self.plan.len()],
            flux_scale: FluxScale::NOMINAL,
        }
    }

    /// The nominal trial: every error off, every burn designed from its impulsive seed.
    pub fn nominal(&self) -> Result<CampaignTrial> {
        match &self.nominal {
            Some(t) => Ok(t.clone()),
            None => Ok(self
                .fly(u64::MAX, &self.nominal_draws(), false, None)?
                .trial),
        }
    }

    /// Trial `trial`: the draws of (seed, trial) whatever the plan (common random
    /// numbers: burn `j` of every plan gets the same errors). Each burn and deorbit
    /// design starts from where the nominal's ended ([`crate::targeter::design_burn_warm`]).
    pub fn trial(&self, trial: u64) -> Result<CampaignTrial> {
        let draws = self.settings.draws(trial, self.plan.len());
        Ok(self.fly(trial, &draws, false, Some(&self.warm))?.trial)
    }

    /// Trial `trial` with every design started cold, from its impulsive seed (as the
    /// nominal): the reference the warm-started [`Self::trial`] agrees with to the
    /// targeter's step tolerance.
    pub fn trial_cold(&self, trial: u64) -> Result<CampaignTrial> {
        let draws = self.settings.draws(trial, self.plan.len());
        Ok(self.fly(trial, &draws, false, None)?.trial)
    }

    /// Where burn `j` sits in this trial, from the state `s_early` at its earliest
    /// ignition.
    fn place(
        &self,
        prop: &Propagator,
        burn: &PlannedBurn,
        s_early: &SpacecraftState,
        earliest: Epoch,
        planner: &PropulsionSystem,
    ) -> Result<Placed> {
        match burn.timing {
            BurnTiming::NextApsis => {
                let estimate = |m: &crate::elements::mean::MeanElements, g: f64| {
                    Ok::<_, ApsisError>(
                        impulsive_estimate(
                            planner,
                            self.dry_mass_kg,
                            m,
                            burn.controlled(),
                            g,
                            s_early.mass_kg,
                        )?
                        .duration_s,
                    )
                };
                let est_s = match burn.length {
                    BurnLength::Fixed(d) | BurnLength::PlanGoal(d) => d,
                    BurnLength::Goal(g) => estimate(
                        &mean_elements(&s_early.position_km, &s_early.velocity_kms)?,
                        g,
                    )?,
                };
                let after = earliest + Duration::from_seconds(0.75 * est_s + 30.0);
                let (fix, states) = next_apsis_sampled(
                    prop,
                    s_early,
                    burn_apsis(burn.burn_type),
                    after,
                    self.config.apsis,
                )?;
                // The estimate at the apsis, from the orbit the burn starts on: what
                // moves a trial's burn from its nominal's (`WarmStart::shifted`).
                let estimate_s = match burn.length {
                    BurnLength::Goal(g) => Some(estimate(&fix.mean, g)?),
                    _ => None,
                };
                Ok(Placed {
                    placement: Placement::CentredOn(fix.epoch),
                    pre: fix.mean,
                    states,
                    estimate_s,
                })
            }
            BurnTiming::CentredAt(e) | BurnTiming::StartAt(e) => Ok(Placed {
                placement: match burn.timing {
                    BurnTiming::StartAt(_) => Placement::StartAt(e),
                    _ => Placement::CentredOn(e),
                },
                pre: mean_elements(&s_early.position_km, &s_early.velocity_kms)?,
                states: Vec::new(),
                estimate_s: None,
            }),
        }
    }

    /// Fly the plan with `draws`. With `resolving`, every [`BurnLength::PlanGoal`] burn
    /// fires its plan duration and the goal it reaches is returned for the trials.
    fn fly(
        &self,
        trial: u64,
        draws: &CampaignDraws,
        resolving: bool,
        warm: Option<&WarmStarts>,
    ) -> Result<Flight> {
        let s = &self.settings;
        // The truth flies with the trial's space weather; the planner's designs use
        // the nominal forecast (`design`).
        let design = &self.propagator;
        let scaled = self.weather_propagator(draws.flux_scale)?;
        let prop = scaled.as_ref().unwrap_or(design);
        let truth = self.system_with_scale(draws.thrust_scale)?;
        let sigma_k = s.thrust_scale_sigma();
        // Information form of the scalar Kalman filter (module docs).
        let mut filter = ThrustFilter::new(sigma_k);
        let mut state = self.scenario.initial;
        let mut prev_end: Option<Epoch> = None;
        let mut burns = Vec::with_capacity(self.plan.len());
        let mut resolved = vec![None; self.plan.len()];
        let mut ends = WarmStarts {
            burns: vec![None; self.plan.len()],
            deorbit: Vec::new(),
        };
        for (j, spec) in self.plan.burns.iter().enumerate() {
            let earliest = self.earliest_ignition(j, spec, &state, prev_end);
            let s_early = coast(prop, &state, earliest)?;
            let planner = self.system_with_scale(filter.k_hat)?;
            let placed = self.place(prop, spec, &s_early, earliest, &planner)?;
            let leg = Leg {
                j,
                spec,
                placed: &placed,
                s_early,
                prop,
                planner: &planner,
            };
            let (start, duration_s, flight_from) =
                self.time_burn(&leg, resolving, warm, &mut ends)?;
            ignites_in_order(trial, spec, start, &s_early)?;
            if duration_s <= 0.0 {
                let (burn, at) = coasted_burn(prop, &s_early, start, filter.k_hat)?;
                burns.push(burn);
                state = at;
                prev_end = Some(start);
                continue;
            }
            // Mass at ignition: the coast does not change it.
            let m0 = s_early.mass_kg;
            let x = self.execute_burn(&Execution {
                trial,
                spec,
                draw: &draws.burns[j],
                planner: &planner,
                truth: &truth,
                prop,
                start,
                duration_s,
                from: flight_from.filter(|x| x.epoch <= start).unwrap_or(s_early),
                mass_kg: m0,
            })?;
            state = x.state;
            prev_end = Some(x.end);
            let record = x.record(duration_s, filter.k_hat)?;
            if resolving && matches!(spec.length, BurnLength::PlanGoal(_)) {
                resolved[j] = Some(self.reached_goal(spec, &state, &placed)?);
            }
            burns.push(record);
            if s.calibration.enabled && sigma_k > 0.0 && self.calibration_burns.contains(&(j + 1)) {
                let y =
                    x.executed_dv_m_s + s.calibration.delta_v_noise_m_s * draws.measurement_z[j];
                self.calibrate(&mut filter, y, x.planned_m_s, m0, duration_s)?;
            }
        }
        let mut end = self.end_of_life(prop, &truth, &state, prev_end, warm)?;
        ends.deorbit = std::mem::take(&mut end.deorbit_ends);
        Ok(Flight {
            trial: campaign_trial(trial, draws, &filter, burns, &end),
            goals: resolved,
            warm: ends,
        })
    }

    /// When burn `leg.j` ignites and how long it fires: a fixed length at its placement,
    /// or the targeter's design of its goal (recording where the design ended in
    /// `ends`); and the state the burn flies from: the designed ignition state, or the
    /// latest state of the apsis search before the ignition, else (none) the earliest
    /// ignition.
    fn time_burn(
        &self,
        leg: &Leg<'_>,
        resolving: bool,
        warm: Option<&WarmStarts>,
        ends: &mut WarmStarts,
    ) -> Result<(Epoch, f64, Option<SpacecraftState>)> {
        let placed = leg.placed;
        Ok(
            match self.burn_target(leg.j, leg.spec, resolving, placed)? {
                Err(d) => {
                    let start = placed.placement.start_for(d);
                    (start, d, latest_at_or_before(&placed.states, start))
                }
                Ok((goal, tolerance)) => {
                    let d = self.design_goal_burn(&GoalBurn {
                        leg,
                        goal,
                        tolerance,
                        warm,
                    })?;
                    ends.burns[leg.j] = Some(d.end);
                    (d.start, d.duration_s, d.flight_from)
                }
            },
        )
    }

    /// The propagator the truth flies with the trial's space weather `flux` (none
    /// when it is the nominal forecast: the truth then flies the design's own).
    fn weather_propagator(&self, flux: FluxScale) -> Result<Option<Propagator>> {
        if flux == FluxScale::NOMINAL {
            return Ok(None);
        }
        let library = self.scenario.library.with_flux_scale(flux)?;
        let mut p = Propagator::new(
            Arc::new(library.dynamics(self.scenario.coefficients)?),
            self.propagator.settings,
        );
        p.thrust_sample_step_s = self.propagator.thrust_sample_step_s;
        Ok(Some(p))
    }

    /// The earliest ignition of burn `j`: after the current `state` and the burn's
    /// `not_before`, and for the hand design's next-apsis burns the checkout wait after
    /// the previous burn's end.
    fn earliest_ignition(
        &self,
        j: usize,
        spec: &PlannedBurn,
        state: &SpacecraftState,
        prev_end: Option<Epoch>,
    ) -> Epoch {
        let mut earliest = state.epoch;
        if let Some(nb) = spec.not_before {
            earliest = earliest.max(nb);
        }
        // The checkout rule places the hand design's burns; a plan's epochs are its own.
        if let (Some(e), BurnTiming::NextApsis) = (prev_end, spec.timing) {
            earliest = earliest.max(e + Duration::from_seconds(self.config.wait_after_s(j - 1)));
        }
        earliest
    }

    /// What burn `j` fires: `Err(duration)` for a fixed length (or a plan goal while
    /// resolving), else `Ok((goal, tolerance))` for the targeter.
    fn burn_target(
        &self,
        j: usize,
        spec: &PlannedBurn,
        resolving: bool,
        placed: &Placed,
    ) -> Result<std::result::Result<(Goal, f64), f64>> {
        Ok(match (spec.length, resolving) {
            (BurnLength::Fixed(d), _) | (BurnLength::PlanGoal(d), true) => Err(d),
            (BurnLength::Goal(g), _) => Ok(targeter_goal(
                spec.controlled(),
                g,
                &placed.pre,
                self.config.altitude_tolerance_km,
            )),
            (BurnLength::PlanGoal(_), false) => {
                Ok(self.plan_goals[j].ok_or_else(|| ApsisError::Model {
                    model: "campaign Monte Carlo".into(),
                    reason: format!("{}: the plan's goal was not resolved", spec.name),
                })?)
            }
        })
    }

    /// Design goal burn `g.leg.j` with the planner's thrust on the design propagator,
    /// warm-started where the nominal's design of the same kind of goal ended.
    fn design_goal_burn(&self, g: &GoalBurn<'_>) -> Result<DesignedBurn> {
        let (goal, tolerance, placed) = (g.goal, g.tolerance, g.leg.placed);
        let design = &self.propagator;
        let direction = g.leg.spec.direction;
        let kind = std::mem::discriminant(&goal);
        let from = g
            .warm
            .and_then(|w| w.burns.get(g.leg.j))
            .and_then(Option::as_ref)
            .filter(|(k, _)| *k == kind)
            .map(|(_, w)| match placed.estimate_s {
                Some(e) => w.shifted(e),
                _ => w.clone(),
            });
        let design_from = |initial: SpacecraftState| {
            let request = TargetRequest {
                initial,
                placement: placed.placement,
                direction,
                goals: vec![GoalSpec { goal, tolerance }],
                elements: self.config.goal_elements,
                goal_epoch: GoalEpoch::BurnEnd,
                vary_start: false,
                settings: self.config.targeter.unwrap_or_default(),
            };
            design_burn_warm(
                design,
                g.leg.planner.clone(),
                self.dry_mass_kg,
                &request,
                from.as_ref(),
            )
        };
        // The design starts from the search's latest state with room before
        // the ignition for half as long a burn again; one that cannot is
        // redone from the earliest ignition.
        let longest_s = placed
            .estimate_s
            .unwrap_or(0.0)
            .max(from.as_ref().map_or(0.0, |w| w.duration_s));
        let near = latest_at_or_before(
            &placed.states,
            placed.placement.epoch() - Duration::from_seconds(0.75 * longest_s + 60.0),
        );
        let (r, mut end) = match near.and_then(|x| design_from(x).ok()) {
            Some(d) => d,
            None => design_from(g.leg.s_early)?,
        };
        end.estimate_s = placed.estimate_s;
        // The truth coasts as the design did when it flies the same weather.
        let mut flight_from = None;
        if std::ptr::eq(g.leg.prop, design) {
            let mut at = r.execution.start;
            if (at.epoch - r.start).to_seconds().abs() < 1e-6 {
                at.epoch = r.start;
                flight_from = Some(at);
            }
        }
        Ok(DesignedBurn {
            start: r.start,
            duration_s: r.duration_s,
            flight_from,
            end: (kind, end),
        })
    }

    /// Fly one burn as the truth does: the true thrust, the trial's magnitude error
    /// (its deviation from the planned delta-V) and pointing tilt.
    fn execute_burn(&self, x: &Execution<'_>) -> Result<Executed> {
        let s = &self.settings;
        let (m0, duration_s, start) = (x.mass_kg, x.duration_s, x.start);
        let planned_m_s = simulate_burn(x.planner, m0, self.dry_mass_kg, duration_s)?.delta_v_m_s;
        let truth_m_s = simulate_burn(x.truth, m0, self.dry_mass_kg, duration_s)?.delta_v_m_s;
        let d = x.draw;
        // The random part is the error model's deviation from the planned delta-V,
        // added to what the true thrust gives.
        let eps_m_s = (d.executed_magnitude_kms(&s.maneuver_magnitude, planned_m_s * 1e-3)
            - planned_m_s * 1e-3)
            * 1e3;
        let scale = ((truth_m_s + eps_m_s) / truth_m_s).max(0.0);
        let direction = x.spec.direction;
        let tilted = ThrustDirection::new(
            direction.frame(),
            tilt(&direction.unit(), d.elevation_rad, d.azimuth_rad),
        )?;
        let burn = ScheduledBurn {
            start,
            duration_s,
            source: Arc::new(ScaledThrust {
                burn: PropulsiveBurn {
                    system: x.truth.clone(),
                    direction: tilted,
                    dry_mass_kg: self.dry_mass_kg,
                },
                magnitude_scale: scale,
            }),
        };
        let end = burn.end();
        let p = x.prop.propagate(&x.from, end, &[burn], None)?;
        let ex = p.burns.first().ok_or_else(|| ApsisError::Model {
            model: "campaign Monte Carlo".into(),
            reason: format!("trial {}: {} was not executed", x.trial, x.spec.name),
        })?;
        Ok(Executed {
            planned_m_s,
            executed_dv_m_s: ex.delta_v_m_s,
            fuel_kg: ex.fuel_used_kg,
            state: p.final_state,
            end,
        })
    }

    /// The goal a plan-goal burn reached, in the targeter's own measure and form.
    fn reached_goal(
        &self,
        spec: &PlannedBurn,
        state: &SpacecraftState,
        placed: &Placed,
    ) -> Result<(Goal, f64)> {
        let el = GoalElements::measure(&self.propagator, state, self.config.goal_elements)?;
        let h_km = el.value(&match spec.controlled() {
            Apsis::Perigee => Goal::PerigeeAltKm(0.0),
            Apsis::Apogee => Goal::ApogeeAltKm(0.0),
        });
        let (goal, tolerance) = targeter_goal(
            spec.controlled(),
            h_km,
            &placed.pre,
            self.config.altitude_tolerance_km,
        );
        Ok((goal.with_target(el.value(&goal)), tolerance))
    }

    /// Fold a calibration burn's measured delta-V `y_m_s` into the thrust filter: the
    /// measurement of k it inverts to, weighted by its variance.
    fn calibrate(
        &self,
        filter: &mut ThrustFilter,
        y_m_s: f64,
        planned_m_s: f64,
        m0: f64,
        duration_s: f64,
    ) -> Result<()> {
        let s = &self.settings;
        let sigma_exec_m_s =
            super::maneuver::magnitude_sigma_kms(&s.maneuver_magnitude, planned_m_s * 1e-3) * 1e3;
        let r = s.calibration.delta_v_noise_m_s.powi(2) + sigma_exec_m_s.powi(2);
        if r > 0.0 {
            let (k_meas, slope) = self.invert_delta_v(y_m_s, m0, duration_s, filter.k_hat)?;
            // The measurement of k has variance R / (d dv / dk)^2.
            let w = slope * slope / r;
            filter.update(w, k_meas);
        }
        Ok(())
    }

    /// After the last burn: the final coast, the final mean elements, the fuel left
    /// and (with `eol`) the deorbit and the margin over the required reserve.
    fn end_of_life(
        &self,
        prop: &Propagator,
        truth: &Arc<PropulsionSystem>,
        state: &SpacecraftState,
        prev_end: Option<Epoch>,
        warm: Option<&WarmStarts>,
    ) -> Result<EndOfLife> {
        let s = &self.settings;
        let final_epoch = prev_end.unwrap_or(state.epoch)
            + Duration::from_seconds(
                self.config
                    .final_coast_s
                    .unwrap_or(self.config.checkout_interval_s),
            );
        let fin = coast(prop, state, final_epoch)?;
        let m = mean_elements(&fin.position_km, &fin.velocity_kms)?;
        let fuel_remaining_kg = fin.mass_kg - self.dry_mass_kg;
        let mut deorbit_ends = Vec::new();
        let (deorbit_fuel_kg, margin_kg, reserve_met) = if s.eol {
            let ctx = EolContext {
                propagator: self.eol_propagator.clone(),
                system: truth.clone(),
                dry_mass_kg: self.dry_mass_kg,
            };
            let from = warm.map_or(&[][..], |w| &w.deorbit[..]);
            let (e, ends) = deorbit_warm(&ctx, &fin, &self.eol, from)?;
            deorbit_ends = ends;
            (e.deorbit_fuel_kg, e.margin_kg, e.reserve_met)
        } else {
            (
                0.0,
                fuel_remaining_kg - self.eol.unusable_residual_kg,
                false,
            )
        };
        Ok(EndOfLife {
            mean: m,
            fuel_remaining_kg,
            deorbit_fuel_kg,
            margin_kg,
            reserve_met,
            deorbit_ends,
        })
    }

    /// Run trials `0..n` in parallel, in trial order (progress bar unless `quiet`).
    pub fn run(&self, n: u64, quiet: bool) -> Result<Vec<CampaignTrial>> {
        let bar = super::driver::progress_bar(n, "campaign trials", quiet);
        let out: Vec<Result<CampaignTrial>> = (0..n)
            .into_par_iter()
            .panic_fuse() // a cancelled batch starts no more trials (`driver::TrialBar`)
            .map(|t| {
                let r = self.trial(t).map_err(|e| ApsisError::Model {
                    model: format!("campaign Monte Carlo trial {t}"),
                    reason: e.to_string(),
                });
                bar.inc(1);
                r
            })
            .collect();
        bar.finish_and_clear();
        out.into_iter().collect()
    }
}

/// The probability estimate of a yes/no outcome with its 95 % Wilson interval.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Probability {
    /// Successes.
    pub successes: u64,
    /// Trials.
    pub trials: u64,
    /// `successes / trials`.
    pub estimate: f64,
    /// Lower end of the 95 % Wilson score interval.
    pub wilson95_low: f64,
    /// Upper end.
    pub wilson95_high: f64,
    /// Lower end of the 95 % Clopper-Pearson (exact) interval.
    pub clopper_pearson95_low: f64,
    /// Upper end.
    pub clopper_pearson95_high: f64,
}

/// Wilson (1927) score interval, `z = 1.96`:
/// `(p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)`.
pub fn wilson_interval(successes: u64, trials: u64) -> Probability {
    let n = trials.max(1) as f64;
    let p = successes as f64 / n;
    let z: f64 = 1.96;
    let denom = 1.0 + z * z / n;
    let centre = p + z * z / (2.0 * n);
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    let (cp_low, cp_high) = clopper_pearson_interval(successes, trials, 0.05);
    Probability {
        successes,
        trials,
        estimate: p,
        wilson95_low: ((centre - half) / denom).max(0.0),
        wilson95_high: ((centre + half) / denom).min(1.0),
        clopper_pearson95_low: cp_low,
        clopper_pearson95_high: cp_high,
    }
}

/// `P(X >= x)` for `X ~ Binomial(n, p)`, summed in log space (exact to rounding
/// for any `n` a study runs).
fn binomial_upper_tail(x: u64, n: u64, p: f64) -> f64 {
    if x == 0 {
        return 1.0;
    }
    if p <= 0.0 {
        return 0.0;
    }
    if p >= 1.0 {
        return 1.0;
    }
    let (lp, lq) = (p.ln(), (-p).ln_1p());
    // ln C(n, k) by the recurrence C(n, k) = C(n, k - 1) (n - k + 1) / k.
    let mut ln_c = 0.0;
    let mut sum = 0.0;
    for k in 0..=n {
        if k > 0 {
            ln_c += ((n - k + 1) as f64).ln() - (k as f64).ln();
        }
        if k >= x {
            sum += (ln_c + k as f64 * lp + (n - k) as f64 * lq).exp();
        }
    }
    sum.min(1.0)
}

/// The Clopper-Pearson (1934) exact `1 - alpha` interval for `x` successes in `n`
/// trials: the lower end `p_L` solves `P(X >= x | p_L) = alpha / 2` (0 when
/// `x = 0`), the upper end `p_U` solves `P(X <= x | p_U) = alpha / 2` (1 when
/// `x = n`); both found by bisection on the binomial tail. Closed forms at the
/// ends: `x = n` gives `p_L = (alpha / 2)^(1/n)`, `x = 0` gives
/// `p_U = 1 - (alpha / 2)^(1/n)`.
pub fn clopper_pearson_interval(x: u64, n: u64, alpha: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let x = x.min(n);
    let half = alpha / 2.0;
    // Solve f(p) = target for f increasing in p.
    let bisect = |f: &dyn Fn(f64) -> f64, target: f64| {
        let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if f(mid) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let low = if x == 0 {
        0.0
    } else {
        bisect(&|p| binomial_upper_tail(x, n, p), half)
    };
    // P(X <= x | p) = 1 - P(X >= x + 1 | p) decreases in p: solve
    // P(X >= x + 1 | p) = 1 - alpha / 2.
    let high = if x == n {
        1.0
    } else {
        bisect(&|p| binomial_upper_tail(x + 1, n, p), 1.0 - half)
    };
    (low, high)
}

/// Per-burn statistics.
#[derive(Debug, Clone, Serialize)]
pub struct BurnDispersion {
    /// Burn number, 1-based.
    pub burn: usize,
    /// Duration, s.
    pub duration_s: Stat,
    /// Executed delta-V, m/s.
    #[serde(rename = "executed_dv_ms")]
    pub executed_dv_m_s: Stat,
    /// Fuel, kg.
    pub fuel_kg: Stat,
    /// Post-burn mean perigee altitude, km.
    pub post_perigee_alt_km: Stat,
    /// Post-burn mean apogee altitude, km.
    pub post_apogee_alt_km: Stat,
    /// Thrust estimate used.
    pub thrust_estimate: Stat,
}

/// What `run_campaign_montecarlo` reports.
#[derive(Debug, Clone, Serialize)]
pub struct CampaignMcReport {
    /// Problem name.
    pub problem: Option<String>,
    /// Trials.
    pub trials: u64,
    /// Seed.
    pub seed: u64,
    /// The settings.
    pub settings: CampaignMcSettings,
    /// The nominal (error-free) trial.
    pub nominal: CampaignTrial,
    /// True thrust scale over the file's.
    pub thrust_scale: Stat,
    /// Final thrust estimate error `k_hat - k`.
    pub thrust_estimate_error: Stat,
    /// Posterior 1-sigma of the thrust estimate after calibration.
    pub thrust_estimate_sigma: f64,
    /// Per burn.
    pub burns: Vec<BurnDispersion>,
    /// Final mean perigee altitude, km.
    pub final_perigee_alt_km: Stat,
    /// Final mean apogee altitude, km.
    pub final_apogee_alt_km: Stat,
    /// Final mean SMA, km.
    pub final_sma_km: Stat,
    /// Final mean eccentricity.
    pub final_ecc: Stat,
    /// Campaign fuel, kg.
    pub campaign_fuel_kg: Stat,
    /// Fuel left after the campaign, kg.
    pub fuel_remaining_kg: Stat,
    /// Deorbit fuel, kg.
    pub deorbit_fuel_kg: Stat,
    /// End-of-life margin, kg.
    pub margin_kg: Stat,
    /// Required reserve, kg.
    pub required_reserve_kg: f64,
    /// Probability that the reserve holds.
    pub reserve_probability: Probability,
    /// Variance shares of the margin, the final SMA and the campaign fuel by
    /// regression on the drawn inputs (none with fewer trials than regressors + 2).
    pub regression_shares: Option<CampaignShares>,
    /// The plan's figures (the comparison table's row): P(reserve), P(orbit), the
    /// margin's quantiles.
    pub plan: PlanSummary,
    /// The plan flown, burn by burn (timing and duration rule; re-targeted goals resolved).
    pub flight_plan: FlightPlan,
    /// Calibration burns measured (1-based).
    pub calibration_burns: Vec<usize>,
    /// Timing: wall s of the trials. This and the next two fields are not
    /// serialised: results carry no timings; the run appends them to `run.log`.
    #[serde(skip)]
    pub wall_s: f64,
    /// Rayon threads.
    #[serde(skip)]
    pub threads: usize,
    /// CPU time per trial, s.
    #[serde(skip)]
    pub per_trial_cpu_s: f64,
    /// Per-trial CSV.
    pub per_trial_csv: String,
    /// Summary JSON.
    pub summary_json: String,
    /// Summary Markdown.
    pub summary_markdown: String,
    /// Plots.
    pub plots: Vec<String>,
}

fn stat(what: &str, v: &[f64]) -> Result<Stat> {
    summarize(what, v).map(Stat::from)
}

/// The campaign `[montecarlo]` settings of `problem` (defaults without the table), with
/// the command line's `--trials` and `--seed`.
pub fn campaign_settings(problem: &Problem, overrides: &McOverrides) -> Result<CampaignMcSettings> {
    let ctx = problem.source_path.display().to_string();
    if overrides.shard.is_some() {
        return Err(ApsisError::invalid(
            &ctx,
            "--shard",
            "K/N",
            "the campaign Monte Carlo runs unsharded",
        ));
    }
    let mut settings: CampaignMcSettings = match &problem.montecarlo {
        Some(v) => v.clone().try_into().map_err(|e: toml::de::Error| {
            ApsisError::invalid(&ctx, "montecarlo", "(table)", e.to_string())
        })?,
        None => CampaignMcSettings::default(),
    };
    if let Some(n) = overrides.trials {
        settings.trials = n;
    }
    if let Some(s) = overrides.seed {
        settings.seed = s;
    }
    Ok(settings)
}

/// Quantiles of one outcome over the trials.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Quantiles {
    /// Smallest.
    pub min: f64,
    /// 1st percentile.
    pub p01: f64,
    /// 5th percentile.
    pub p05: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

impl Quantiles {
    /// The quantiles of `v` ([`super::stats::percentile_sorted`]: linear interpolation
    /// between order statistics).
    pub fn of(what: &str, v: &[f64]) -> Result<Self> {
        let s = summarize(what, v)?;
        let mut sorted = v.to_vec();
        sorted.sort_by(f64::total_cmp);
        Ok(Self {
            min: s.min,
            p01: s.p01,
            p05: s.p05,
            p50: s.p50,
            p95: s.p95,
            p99: super::stats::percentile_sorted(&sorted, 99.0).unwrap_or(s.max),
            max: s.max,
        })
    }
}

/// The final orbit against the target, within a tolerance.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct OrbitProbability {
    /// Target mean perigee altitude, km.
    pub target_perigee_alt_km: f64,
    /// Target mean apogee altitude, km.
    pub target_apogee_alt_km: f64,
    /// Where the target comes from: `"last burn's goals"` or `"nominal final orbit"`.
    pub target_source: &'static str,
    /// Tolerance on each of the two altitudes, km (`[montecarlo] orbit_tolerance_km`).
    pub tolerance_km: f64,
    /// P(|perigee - target| <= tol and |apogee - target| <= tol).
    pub probability: Probability,
}

/// The target orbit: the last burn's two goals when it gives both (the optimizer's
/// rule), else the nominal trial's final orbit.
fn target_orbit(config: &CampaignConfig, nominal: &CampaignTrial) -> (f64, f64, &'static str) {
    match config
        .burns
        .last()
        .and_then(|b| b.perigee_alt_km.zip(b.apogee_alt_km))
    {
        Some((p, a)) => (p, a, "last burn's goals"),
        None => (
            nominal.final_perigee_alt_km,
            nominal.final_apogee_alt_km,
            "nominal final orbit",
        ),
    }
}

/// One plan's figures, as the comparison table prints them.
#[derive(Debug, Clone, Serialize)]
pub struct PlanSummary {
    /// The plan's label.
    pub label: String,
    /// Where it comes from.
    pub source: String,
    /// Trials.
    pub trials: u64,
    /// Seed.
    pub seed: u64,
    /// Nominal (error-free) campaign fuel, kg.
    pub nominal_campaign_fuel_kg: f64,
    /// Nominal end-of-life margin, kg.
    pub nominal_margin_kg: f64,
    /// Campaign fuel over the trials, kg.
    pub campaign_fuel_kg: Stat,
    /// End-of-life margin over the trials, kg.
    pub margin_kg: Stat,
    /// Its quantiles, kg.
    pub margin_quantiles_kg: Quantiles,
    /// Required reserve, kg.
    pub required_reserve_kg: f64,
    /// P(reserve holds) with its 95 % Wilson and Clopper-Pearson intervals.
    pub reserve_probability: Probability,
    /// P(final mean orbit within the tolerance of the target).
    pub orbit: OrbitProbability,
}

/// What [`fly_plan`] gives: the plan, its nominal trial, every trial and the summary.
#[derive(Debug, Clone)]
pub struct FlownPlan {
    /// The plan flown (goals resolved).
    pub plan: FlightPlan,
    /// Calibration burns the trials measured (1-based).
    pub calibration_burns: Vec<usize>,
    /// The error-free trial.
    pub nominal: CampaignTrial,
    /// Trials `0..n`, in order.
    pub trials: Vec<CampaignTrial>,
    /// The summary.
    pub summary: PlanSummary,
    /// Wall time of the trials, s.
    pub wall_s: f64,
}

/// **The library entry point**: fly `plan` on `problem` through the campaign Monte Carlo's
/// closed loop (module docs) under the error model `settings`, `trials` trials from
/// `seed` (overriding the settings' two), and return the trial table and its summary.
/// Trial `i` draws the same errors whatever the plan (common random numbers), so two
/// plans flown with the same settings are compared trial by trial. Progress bar unless
/// `quiet`; trials run in parallel (rayon), bit-identical whatever the thread count.
pub fn fly_plan(
    problem: &Problem,
    plan: FlightPlan,
    settings: &CampaignMcSettings,
    trials: u64,
    seed: u64,
    quiet: bool,
) -> Result<FlownPlan> {
    let settings = CampaignMcSettings {
        trials,
        seed,
        ..settings.clone()
    };
    let study = CampaignStudy::with_plan(problem, settings, plan)?;
    let nominal = study.nominal()?;
    let clock = Instant::now();
    let table = study.run(trials, quiet)?;
    let wall_s = clock.elapsed().as_secs_f64();
    let summary = study.summary(&nominal, &table)?;
    Ok(FlownPlan {
        plan: study.plan.clone(),
        calibration_burns: study.calibration_burns.clone(),
        nominal,
        trials: table,
        summary,
        wall_s,
    })
}

impl CampaignStudy {
    /// The summary of `trials` of this study.
    pub fn summary(
        &self,
        nominal: &CampaignTrial,
        trials: &[CampaignTrial],
    ) -> Result<PlanSummary> {
        let col = |f: &dyn Fn(&CampaignTrial) -> f64| trials.iter().map(f).collect::<Vec<f64>>();
        let margin = col(&|t| t.margin_kg);
        let held = trials.iter().filter(|t| t.reserve_met).count() as u64;
        let (tp, ta, target_source) = target_orbit(&self.config, nominal);
        let tol = self.settings.orbit_tolerance_km;
        let within = trials
            .iter()
            .filter(|t| {
                (t.final_perigee_alt_km - tp).abs() <= tol
                    && (t.final_apogee_alt_km - ta).abs() <= tol
            })
            .count() as u64;
        Ok(PlanSummary {
            label: self.plan.label.clone(),
            source: self.plan.source.clone(),
            trials: trials.len() as u64,
            seed: self.settings.seed,
            nominal_campaign_fuel_kg: nominal.campaign_fuel_kg,
            nominal_margin_kg: nominal.margin_kg,
            campaign_fuel_kg: stat("fuel", &col(&|t| t.campaign_fuel_kg))?,
            margin_kg: stat("margin", &margin)?,
            margin_quantiles_kg: Quantiles::of("margin", &margin)?,
            required_reserve_kg: self.eol.required_reserve_kg,
            reserve_probability: wilson_interval(held, trials.len() as u64),
            orbit: OrbitProbability {
                target_perigee_alt_km: tp,
                target_apogee_alt_km: ta,
                target_source,
                tolerance_km: tol,
                probability: wilson_interval(within, trials.len() as u64),
            },
        })
    }
}

/// Run the campaign Monte Carlo of `problem`'s own hand design (its `[campaign]` and a
/// `[montecarlo]` table of [`CampaignMcSettings`]), writing its trials under `out_dir`
/// ([`run_plan_montecarlo`]).
pub fn run_campaign_montecarlo(
    problem: &Problem,
    out_dir: &Path,
    overrides: &McOverrides,
) -> Result<(CampaignMcReport, Vec<CampaignTrial>)> {
    let settings = campaign_settings(problem, overrides)?;
    let ctx = problem.source_path.display().to_string();
    let config = campaign_of(problem)?;
    let plan = FlightPlan::from_campaign(&config, &settings.calibration.burns, &ctx)?;
    run_plan_montecarlo(problem, plan, &settings, out_dir, overrides.quiet)
}

/// Fly `plan` on `problem` ([`fly_plan`] with the settings' trials and seed), write
/// `campaign_trials.csv` (and the trials' wall time to `run.log`) under `out_dir`, and
/// return the summary (its `plots` still empty) with the trials: the commands write
/// `campaign_summary.json`, `campaign_summary.md` and the SVG histograms from them
/// ([`crate::report::montecarlo_campaign::write_products`]).
pub fn run_plan_montecarlo(
    problem: &Problem,
    plan: FlightPlan,
    settings: &CampaignMcSettings,
    out_dir: &Path,
    quiet: bool,
) -> Result<(CampaignMcReport, Vec<CampaignTrial>)> {
    let settings = settings.clone();
    let phase = super::driver::phase_spinner(
        &format!(
            "Flying the nominal campaign of the {} and its deorbit (no errors)",
            plan.label
        ),
        quiet,
    );
    // Built (every input checked, the nominal flown) before anything is written.
    let study = CampaignStudy::with_plan(problem, settings.clone(), plan)?;
    std::fs::create_dir_all(out_dir).map_err(|e| ApsisError::io(out_dir, e))?;
    let nominal = study.nominal()?;
    super::driver::finish_phase(&phase, "Nominal campaign flown");
    let (trials, wall_s, threads) = timed_trials(&study, settings.trials, quiet, out_dir)?;
    let summary = study.summary(&nominal, &trials)?;

    let csv_path = out_dir.join("campaign_trials.csv");
    write_atomic_str(&csv_path, &trials_csv(&trials))?;
    let col = |f: &dyn Fn(&CampaignTrial) -> f64| trials.iter().map(f).collect::<Vec<f64>>();
    let burns = burn_dispersions(&trials, study.plan.len())?;
    let held = trials.iter().filter(|t| t.reserve_met).count() as u64;
    let margin = col(&|t| t.margin_kg);
    let perigee = col(&|t| t.final_perigee_alt_km);
    let apogee = col(&|t| t.final_apogee_alt_km);
    let report = CampaignMcReport {
        problem: problem.name.clone(),
        trials: trials.len() as u64,
        seed: settings.seed,
        settings: settings.clone(),
        thrust_scale: stat("k", &col(&|t| t.thrust_scale))?,
        thrust_estimate_error: stat("k_hat - k", &col(&|t| t.thrust_estimate - t.thrust_scale))?,
        thrust_estimate_sigma: trials.first().map_or(0.0, |t| t.thrust_estimate_sigma),
        burns,
        final_perigee_alt_km: stat("perigee", &perigee)?,
        final_apogee_alt_km: stat("apogee", &apogee)?,
        final_sma_km: stat("sma", &col(&|t| t.final_sma_km))?,
        final_ecc: stat("ecc", &col(&|t| t.final_ecc))?,
        campaign_fuel_kg: stat("fuel", &col(&|t| t.campaign_fuel_kg))?,
        fuel_remaining_kg: stat("fuel left", &col(&|t| t.fuel_remaining_kg))?,
        deorbit_fuel_kg: stat("deorbit fuel", &col(&|t| t.deorbit_fuel_kg))?,
        margin_kg: stat("margin", &margin)?,
        required_reserve_kg: study.eol.required_reserve_kg,
        reserve_probability: wilson_interval(held, trials.len() as u64),
        regression_shares: campaign_shares(&study.flown_settings(), &trials, study.plan.len())?,
        plan: summary,
        flight_plan: study.plan.clone(),
        calibration_burns: study.calibration_burns.clone(),
        nominal,
        wall_s,
        threads,
        per_trial_cpu_s: wall_s * threads as f64 / trials.len().max(1) as f64,
        per_trial_csv: csv_path.display().to_string(),
        summary_json: out_dir.join("campaign_summary.json").display().to_string(),
        summary_markdown: out_dir.join("campaign_summary.md").display().to_string(),
        plots: Vec::new(),
    };
    Ok((report, trials))
}

/// Run the study's `n` trials, logging their wall time to `out_dir/run.log`; returns
/// the trials, the wall time (s) and the thread count.
fn timed_trials(
    study: &CampaignStudy,
    n: u64,
    quiet: bool,
    out_dir: &Path,
) -> Result<(Vec<CampaignTrial>, f64, usize)> {
    let clock = Instant::now();
    let trials = study.run(n, quiet)?;
    let wall_s = clock.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads();
    super::report::append_run_log(
        out_dir,
        &format!(
            "montecarlo --campaign phases ({}): {} trials {wall_s:.1} s wall on {threads} threads \
             ({:.2} s CPU per trial)",
            study.plan.label,
            trials.len(),
            wall_s * threads as f64 / trials.len().max(1) as f64
        ),
    );
    Ok((trials, wall_s, threads))
}

/// Each of the `n_burns` burns' dispersion over the trials.
fn burn_dispersions(trials: &[CampaignTrial], n_burns: usize) -> Result<Vec<BurnDispersion>> {
    (0..n_burns)
        .map(|j| {
            let b = |f: &dyn Fn(&TrialBurn) -> f64| {
                trials.iter().map(|t| f(&t.burns[j])).collect::<Vec<f64>>()
            };
            Ok(BurnDispersion {
                burn: j + 1,
                duration_s: stat("duration", &b(&|x| x.duration_s))?,
                executed_dv_m_s: stat("dv", &b(&|x| x.executed_dv_m_s))?,
                fuel_kg: stat("fuel", &b(&|x| x.fuel_kg))?,
                post_perigee_alt_km: stat("perigee", &b(&|x| x.post_perigee_alt_km))?,
                post_apogee_alt_km: stat("apogee", &b(&|x| x.post_apogee_alt_km))?,
                thrust_estimate: stat("k_hat", &b(&|x| x.thrust_estimate))?,
            })
        })
        .collect()
}

impl CampaignStudy {
    /// The settings as flown: the calibration on the study's own calibration burns
    /// (what the regression shares draw their inputs from).
    fn flown_settings(&self) -> CampaignMcSettings {
        let settings = &self.settings;
        CampaignMcSettings {
            calibration: CalibrationSettings {
                burns: self.calibration_burns.clone(),
                ..settings.calibration.clone()
            },
            ..settings.clone()
        }
    }
}

/// One error source's share of three campaign outcomes.
#[derive(Debug, Clone, Serialize)]
pub struct CampaignShare {
    /// Source name (the `[montecarlo]` sub-table).
    pub source: String,
    /// Share of the end-of-life margin variance.
    pub share_margin: f64,
    /// Share of the final mean SMA variance.
    pub share_final_sma: f64,
    /// Share of the campaign fuel variance.
    pub share_campaign_fuel: f64,
}

/// Variance shares by regression on the drawn inputs ([`super::shares`]).
#[derive(Debug, Clone, Serialize)]
pub struct CampaignShares {
    /// Fraction of the margin variance the linear, additive fit explains.
    pub r_squared_margin: f64,
    /// The same for the final mean SMA.
    pub r_squared_final_sma: f64,
    /// The same for the campaign fuel.
    pub r_squared_campaign_fuel: f64,
    /// Per source.
    pub sources: Vec<CampaignShare>,
}

/// The drawn inputs of `trials` grouped by source: the thrust factor; per burn the
/// magnitude normal and the direction error's components across the planned
/// direction and its square (as the single-burn study,
/// [`super::flow::source_regressors`]); the calibration burns' measurement normals;
/// the logarithms of the space-weather factors when they are drawn.
pub fn campaign_regressors(
    settings: &CampaignMcSettings,
    trials: &[CampaignTrial],
    n_burns: usize,
) -> Vec<SourceRegressors> {
    let draws: Vec<CampaignDraws> = trials
        .iter()
        .map(|t| settings.draws(t.trial, n_burns))
        .collect();
    let col = |f: &dyn Fn(&CampaignDraws) -> f64| draws.iter().map(f).collect::<Vec<f64>>();
    let group = |name: &str, columns: Vec<Vec<f64>>| SourceRegressors {
        source: name.into(),
        columns,
    };
    let magnitude = (0..n_burns)
        .map(|j| col(&|d| d.burns[j].magnitude_z))
        .collect();
    let mut direction = Vec::new();
    for j in 0..n_burns {
        let (th, az) = (
            |d: &CampaignDraws| d.burns[j].elevation_rad,
            |d: &CampaignDraws| d.burns[j].azimuth_rad,
        );
        direction.push(col(&|d| th(d) * az(d).cos()));
        direction.push(col(&|d| th(d) * az(d).sin()));
        direction.push(col(&|d| th(d) * th(d)));
    }
    let calibration = if settings.calibration.enabled {
        settings
            .calibration
            .burns
            .iter()
            .map(|&b| col(&|d| d.measurement_z[b - 1]))
            .collect()
    } else {
        Vec::new()
    };
    let mut groups = vec![
        group("thrust_scale", vec![col(&|d| d.thrust_scale)]),
        group("maneuver_magnitude", magnitude),
        group("maneuver_direction", direction),
        group("calibration", calibration),
    ];
    if settings.space_weather.is_on() {
        groups.push(group(
            "space_weather",
            vec![
                col(&|d| d.flux_scale.f107.ln()),
                col(&|d| d.flux_scale.ap.ln()),
            ],
        ));
    }
    groups
}

fn campaign_shares(
    settings: &CampaignMcSettings,
    trials: &[CampaignTrial],
    n_burns: usize,
) -> Result<Option<CampaignShares>> {
    let sources = campaign_regressors(settings, trials, n_burns);
    let regressors: usize = sources.iter().map(|s| s.columns.len()).sum();
    if trials.len() < regressors + 2 {
        return Ok(None);
    }
    let col = |f: &dyn Fn(&CampaignTrial) -> f64| trials.iter().map(f).collect::<Vec<f64>>();
    let margin = regression_shares(&col(&|t| t.margin_kg), &sources)?;
    let sma = regression_shares(&col(&|t| t.final_sma_km), &sources)?;
    let fuel = regression_shares(&col(&|t| t.campaign_fuel_kg), &sources)?;
    let (m, a, f) = (margin.shares(), sma.shares(), fuel.shares());
    Ok(Some(CampaignShares {
        r_squared_margin: margin.r_squared,
        r_squared_final_sma: sma.r_squared,
        r_squared_campaign_fuel: fuel.r_squared,
        sources: sources
            .iter()
            .enumerate()
            .map(|(k, s)| CampaignShare {
                source: s.source.clone(),
                share_margin: m[k],
                share_final_sma: a[k],
                share_campaign_fuel: f[k],
            })
            .collect(),
    }))
}

fn trials_csv(trials: &[CampaignTrial]) -> String {
    let mut s = String::from("trial,thrust_scale,thrust_estimate,thrust_estimate_sigma");
    let n = trials.first().map_or(0, |t| t.burns.len());
    for j in 1..=n {
        let _ = write!(
            s,
            ",b{j}_duration_s,b{j}_planned_dv_ms,b{j}_executed_dv_ms,b{j}_fuel_kg,b{j}_post_perigee_alt_km,b{j}_post_apogee_alt_km,b{j}_thrust_estimate"
        );
    }
    s.push_str(",final_perigee_alt_km,final_apogee_alt_km,final_sma_km,final_ecc,campaign_fuel_kg,fuel_remaining_kg,deorbit_fuel_kg,margin_kg,reserve_met\n");
    for t in trials {
        let _ = write!(
            s,
            "{},{},{},{}",
            t.trial, t.thrust_scale, t.thrust_estimate, t.thrust_estimate_sigma
        );
        for b in &t.burns {
            let _ = write!(
                s,
                ",{},{},{},{},{},{},{}",
                b.duration_s,
                b.planned_dv_m_s,
                b.executed_dv_m_s,
                b.fuel_kg,
                b.post_perigee_alt_km,
                b.post_apogee_alt_km,
                b.thrust_estimate
            );
        }
        let _ = writeln!(
            s,
            ",{},{},{},{},{},{},{},{},{}",
            t.final_perigee_alt_km,
            t.final_apogee_alt_km,
            t.final_sma_km,
            t.final_ecc,
            t.campaign_fuel_kg,
            t.fuel_remaining_kg,
            t.deorbit_fuel_kg,
            t.margin_kg,
            t.reserve_met
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Newcombe's table prints four decimals.
    const TABLE_TOL: f64 = 1e-4;

    /// The information-form filter is the conjugate normal update: prior k ~ N(1, 0.1^2)
    /// (information 100) and one measurement 1.2 of variance 0.01 (weight 100) give the
    /// precision-weighted mean (100 * 1 + 100 * 1.2) / 200 = 1.1 with sigma 1/sqrt(200).
    #[test]
    fn thrust_filter_is_the_conjugate_normal_update() {
        let mut f = ThrustFilter::new(0.1);
        assert!((f.info - 100.0).abs() < 1e-9);
        assert_eq!(f.k_hat, 1.0);
        assert!((f.sigma() - 0.1).abs() < 1e-12);
        f.update(100.0, 1.2);
        assert!((f.k_hat - 1.1).abs() < 1e-12);
        assert!((f.sigma() - 200f64.sqrt().recip()).abs() < 1e-12);
        let none = ThrustFilter::new(0.0);
        assert!(none.info.is_infinite());
        assert_eq!(none.sigma(), 0.0);
    }

    #[test]
    fn wilson_interval_matches_newcombe_1998() {
        // Newcombe, "Two-sided confidence intervals for the single proportion",
        // Statistics in Medicine 17 (1998), Table II, method 3 (score interval
        // without continuity correction): 81/263, 15/148, 0/20, 1/29.
        for (x, n, lo, hi) in [
            (81, 263, 0.2553, 0.3662),
            (15, 148, 0.0624, 0.1605),
            (0, 20, 0.0000, 0.1611),
            (1, 29, 0.0061, 0.1718),
        ] {
            let w = wilson_interval(x, n);
            assert!(
                (w.wilson95_low - lo).abs() < TABLE_TOL,
                "{x}/{n}: {}",
                w.wilson95_low
            );
            assert!(
                (w.wilson95_high - hi).abs() < TABLE_TOL,
                "{x}/{n}: {}",
                w.wilson95_high
            );
        }
    }

    #[test]
    fn clopper_pearson_matches_closed_forms_and_tables() {
        // The ends in closed form: 1000/1000 and 0/1000, 100/100.
        for n in [100_u64, 1000] {
            let (lo, hi) = clopper_pearson_interval(n, n, 0.05);
            assert!((lo - 0.025_f64.powf(1.0 / n as f64)).abs() < 1e-12, "{lo}");
            assert_eq!(hi, 1.0);
            let (lo, hi) = clopper_pearson_interval(0, n, 0.05);
            assert_eq!(lo, 0.0);
            assert!((hi - (1.0 - 0.025_f64.powf(1.0 / n as f64))).abs() < 1e-12);
        }
        // 5/10: the textbook 0.1871 to 0.8129 (symmetric about 1/2).
        let (lo, hi) = clopper_pearson_interval(5, 10, 0.05);
        assert!(
            (lo - 0.1871).abs() < 1e-4 && (hi - 0.8129).abs() < 1e-4,
            "{lo} {hi}"
        );
        assert!((lo + hi - 1.0).abs() < 1e-12);
        // 1/29 (Newcombe 1998, Table II, method 5, exact): 0.0009 to 0.1776.
        let (lo, hi) = clopper_pearson_interval(1, 29, 0.05);
        assert!(
            (lo - 0.0009).abs() < 1e-4 && (hi - 0.1776).abs() < 1e-4,
            "{lo} {hi}"
        );
        // 1/n by hand: P(X >= 1 | p) = 1 - (1 - p)^n = 0.025.
        let (lo, _) = clopper_pearson_interval(1, 29, 0.05);
        assert!((1.0 - (1.0 - lo).powi(29) - 0.025).abs() < 1e-12);
        // The report carries both intervals.
        let w = wilson_interval(1000, 1000);
        assert_eq!(
            w.clopper_pearson95_low,
            clopper_pearson_interval(1000, 1000, 0.05).0
        );
    }

    #[test]
    fn settings_reject_bad_values_by_name() {
        let mut s = CampaignMcSettings::default();
        s.calibration.burns = vec![1, 7];
        let e = s.validate(5).unwrap_err().to_string();
        assert!(e.contains("calibration.burns[1]") && e.contains('7'), "{e}");
        let mut s = CampaignMcSettings::default();
        s.thrust_scale.sigma_fraction = -0.1;
        let e = s.validate(5).unwrap_err().to_string();
        assert!(e.contains("thrust_scale.sigma_fraction"), "{e}");
        let v: toml::Value = toml::from_str("trials = 10\n[calibration]\nburnz = [1]\n").unwrap();
        let e = v.try_into::<CampaignMcSettings>().unwrap_err().to_string();
        assert!(e.contains("burnz"), "{e}");
    }

    #[test]
    fn draws_depend_on_seed_and_trial_only() {
        let s = CampaignMcSettings::default();
        let a = s.draws(3, 5);
        assert_eq!(a, s.draws(3, 5));
        assert_ne!(a, s.draws(4, 5));
        // Switching the direction error off leaves the thrust factor and magnitudes.
        let mut t = s.clone();
        t.maneuver_direction.enabled = false;
        let b = t.draws(3, 5);
        assert_eq!(a.thrust_scale, b.thrust_scale);
        assert_eq!(a.burns[2].magnitude_z, b.burns[2].magnitude_z);
        assert_eq!(b.burns[2].elevation_rad, 0.0);
    }
}
