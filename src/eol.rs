//! End of life: the controlled-reentry fuel budget (paper, Sections 2.3 and 2.5).
//!
//! The paper requires at least 9 kg of usable fuel after all orbit-raise burns,
//! "approximately 10% of the fuel used for the largest deorbit burn", and says the
//! end-of-mission plan is "a standard deorbit sequence, modified only by the
//! altered final altitude". This module models that sequence as Compton GRO's
//! (2000) controlled reentry did: retrograde burns (VNB `-V`), each centred on the
//! mean apogee, lowering the mean perigee in steps to a final reentry perigee, a
//! few orbits apart so that each burn can be checked before the next.
//!
//! ## The sequence chosen for Fermi (the defaults)
//! Perigee steps 350, 250, 150 km, then a final burn to a 50 km reentry perigee
//! (GRO's 510 -> 350 -> 250 -> 150 km steps continued to reentry), three orbits
//! apart. From Fermi's 2022 orbit (506 x 526 km) the first, largest burn
//! (526 x 350 km, about 46 m/s) takes close to 90 kg, of which 9 kg is the paper's
//! "10 percent of the largest deorbit burn"; this is the reading of the paper this
//! default represents. From a raised orbit the first step is larger.
//!
//! Each burn is designed by the single-burn targeter ([`crate::targeter`]) on the
//! mean perigee altitude at cut-off, with the thrust and mass flow of the
//! blow-down tank as it empties (the low-pressure end of the thrust curve). The
//! margin is
//!
//! ```text
//! margin = fuel after the campaign - sum(deorbit burn fuel) - unusable residual
//! ```
//!
//! and the reserve is met when `margin >= required_reserve_kg`. A burn the tank
//! cannot complete is reported as infeasible, with its fuel (and that of the steps
//! after it) estimated by the rocket equation, so that the margin is negative by
//! the shortfall.

use std::sync::Arc;

use hifitime::{Duration, Epoch};
use serde::{Deserialize, Serialize};

use crate::apsides::{impulsive_estimate, next_apsis_sampled, orbit_summary, OrbitSummary};
use crate::elements::mean::MeanElements;
use crate::orbit_measure::coast;
use crate::orbit_measure::Apsis;
use crate::orbit_measure::{anomalistic_mean_motion_rad_s, latest_at_or_before};
use crate::propagate::Propagator;
use crate::propulsion::burn::ThrustDirection;
use crate::propulsion::thruster::PropulsionSystem;
use crate::scenario::Scenario;
use crate::schema::campaign::ApsisDefinition;
use crate::schema::problem::propulsion_config;
use crate::schema::problem::Problem;
use crate::schema::target::CorrectorSettings;
use crate::schema::target::ElementKind;
use crate::schema::target::Goal;
use crate::schema::target::GoalEpoch;
use crate::schema::target::GoalSpec;
use crate::schema::target::Placement;
use crate::targeter::{design_burn_warm, TargetRequest, TargetResult, WarmStart};
use crate::{ApsisError, Result, SpacecraftState};

/// The `[eol]` table lives with the problem-file schema (see [`crate::layers`]).
use crate::schema::eol::EolConfig;

/// One deorbit burn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeorbitBurn {
    /// 1-based step.
    pub step: usize,
    /// Goal mean perigee altitude, km.
    pub goal_perigee_alt_km: f64,
    /// Ignition, UTC (empty when not designed).
    pub start_utc: String,
    /// Duration, s.
    pub duration_s: f64,
    /// Fuel, kg.
    pub fuel_kg: f64,
    /// Finite-burn delta-V, m/s.
    #[serde(rename = "delta_v_ms")]
    pub delta_v_m_s: f64,
    /// Mean raw thrust per jet, N.
    pub mean_thrust_per_jet_n: f64,
    /// Tank pressure at ignition and cut-off, kPa.
    pub tank_pressure_start_kpa: f64,
    /// Tank pressure at cut-off, kPa.
    pub tank_pressure_end_kpa: f64,
    /// Mean perigee altitude before, km.
    pub pre_perigee_alt_km: f64,
    /// Mean perigee altitude after, km.
    pub post_perigee_alt_km: f64,
    /// Mean apogee altitude after, km.
    pub post_apogee_alt_km: f64,
    /// Fuel left after, kg.
    pub fuel_remaining_kg: f64,
    /// `"converged"`, the targeter's message, or `"infeasible: ..."`.
    pub status: String,
    /// True when the fuel is a rocket-equation estimate (the burn could not be flown).
    pub estimated: bool,
}

/// The end-of-life budget.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EolReport {
    /// Orbit the sequence starts from.
    pub start_orbit: OrbitSummary,
    /// Fuel in the tank at the start, kg.
    pub fuel_available_kg: f64,
    /// Tank pressure at the start, kPa.
    pub tank_pressure_start_kpa: f64,
    /// The burns.
    pub deorbit_burns: Vec<DeorbitBurn>,
    /// Their total fuel, kg.
    pub deorbit_fuel_kg: f64,
    /// The largest, kg.
    pub largest_deorbit_burn_kg: f64,
    /// Unusable residual, kg.
    pub unusable_residual_kg: f64,
    /// Fuel left after the deorbit, less the residual, kg.
    pub margin_kg: f64,
    /// Required reserve, kg.
    pub required_reserve_kg: f64,
    /// `margin_kg >= required_reserve_kg` and every burn flown.
    pub reserve_met: bool,
    /// The reserve as a fraction of the largest deorbit burn (paper: about 0.1).
    pub reserve_fraction_of_largest: f64,
    /// Force models of the deorbit propagation.
    pub force_models: Vec<String>,
    /// Assumptions, one a line.
    pub assumptions: Vec<String>,
}

/// What a deorbit needs: the propagator, the propulsion system and the dry mass.
#[derive(Debug, Clone)]
pub struct EolContext {
    /// Propagator for the deorbit (full or reduced model).
    pub propagator: Propagator,
    /// Propulsion system (the campaign's tank, as it has emptied).
    pub system: Arc<PropulsionSystem>,
    /// Dry mass, kg.
    pub dry_mass_kg: f64,
}

/// A propagator for the deorbit: the scenario's own, or one with the reduced
/// gravity field of `config.gravity_degree`, valid to `end`.
pub fn eol_propagator(scenario: &Scenario, config: &EolConfig, end: Epoch) -> Result<Propagator> {
    match config.gravity_degree {
        None => scenario.propagator(),
        Some(d) => {
            let mut p = scenario.problem.clone();
            p.force_model.gravity.degree = d;
            p.force_model.gravity.order = d;
            Scenario::new(p, end)?.propagator()
        }
    }
}

/// Run the deorbit sequence from `state` (mass = dry + fuel left).
pub fn deorbit(ctx: &EolContext, state: &SpacecraftState, config: &EolConfig) -> Result<EolReport> {
    Ok(deorbit_warm(ctx, state, config, &[])?.0)
}

/// [`deorbit`], each step's burn designed from `warm[k]` when given
/// ([`crate::targeter::design_burn_warm`]: a Monte Carlo trial starts from its nominal's
/// deorbit), also returning where each designed step ended (`None` for an estimated step).
pub fn deorbit_warm(
    ctx: &EolContext,
    state: &SpacecraftState,
    config: &EolConfig,
    warm: &[Option<WarmStart>],
) -> Result<(EolReport, Vec<Option<WarmStart>>)> {
    let mut ends = vec![None; config.perigee_steps_km.len()];
    let fuel0 = state.mass_kg - ctx.dry_mass_kg;
    let p0 = ctx.system.performance(fuel0.max(0.0))?.pressure_kpa;
    let m0 = crate::orbit_measure::measured_mean_elements(&ctx.propagator, state)?;
    let settings = config.targeter.unwrap_or_default();
    let mut s = *state;
    let mut steps = Steps {
        burns: Vec::new(),
        infeasible: None,
        estimated: None,
    };
    for (k, &goal) in config.perigee_steps_km.iter().enumerate() {
        let (mean, mass_kg) = steps.start(k, &m0, &s)?;
        let fuel = mass_kg - ctx.dry_mass_kg;
        let est = impulsive_estimate(
            &ctx.system,
            ctx.dry_mass_kg,
            &mean,
            Apsis::Perigee,
            goal,
            mass_kg.max(ctx.dry_mass_kg + 1e-3),
        )?;
        if steps.infeasible.is_some() || est.fuel_kg > fuel {
            let why = steps.infeasible.clone().unwrap_or_else(|| {
                format!("needs about {:.2} kg, {:.2} kg left", est.fuel_kg, fuel)
            });
            steps.estimate(k, goal, &mean, mass_kg, est.delta_v_m_s, est.fuel_kg, why);
            continue;
        }
        // The nominal's design, moved by the difference of the impulsive estimates.
        let step = StepDesign {
            ctx,
            config,
            settings,
            goal,
            warm_k: warm
                .get(k)
                .and_then(Option::as_ref)
                .map(|w| w.shifted(est.duration_s)),
        };
        let res = match step.designed(&s, k, &mean, est.duration_s, warm.is_empty())? {
            Ok((r, mut end)) => {
                end.estimate_s = Some(est.duration_s);
                ends[k] = Some(end);
                r
            }
            Err(e) => {
                let why = format!("step {} could not be designed: {e}", k + 1);
                steps.estimate(k, goal, &mean, mass_kg, est.delta_v_m_s, est.fuel_kg, why);
                continue;
            }
        };
        // Point values: the deorbit goals are perigee heights where a window could decay.
        let post = crate::elements::mean::mean_elements(
            &res.final_state.position_km,
            &res.final_state.velocity_kms,
        )?;
        steps
            .burns
            .push(flown_burn(k, goal, &mean, &post, &res, ctx.dry_mass_kg));
        if !crate::targeter::goals_met(&res) {
            steps.rest_of_step(ctx, k, goal, &post, &res)?;
        }
        s = res.final_state;
    }
    let start_orbit = orbit_summary(state, &m0);
    let force_models = ctx.propagator.dynamics.names();
    let report = budget(config, start_orbit, fuel0, p0, steps, force_models);
    Ok((report, ends))
}

/// The burns of a deorbit so far, and why the sequence became infeasible if it did.
struct Steps {
    burns: Vec<DeorbitBurn>,
    infeasible: Option<String>,
    /// Once a step cannot be flown, the rest are estimated in a chain: each from the orbit
    /// and mass the previous estimate left (never again from the last flown orbit).
    estimated: Option<(MeanElements, f64)>,
}

impl Steps {
    /// The orbit and mass step `k` starts from: the previous estimate's when the
    /// sequence is being estimated, else the last cut-off `s` (measured as `m0` for the
    /// first step).
    fn start(
        &self,
        k: usize,
        m0: &MeanElements,
        s: &SpacecraftState,
    ) -> Result<(MeanElements, f64)> {
        Ok(match self.estimated {
            Some(v) => v,
            // The first step starts from the measured orbit; later ones from the point
            // value at the previous cut-off (a low perigee can decay inside a window).
            // `s` is still `state`: its measured orbit is `m0`.
            None if k == 0 => (*m0, s.mass_kg),
            None => (
                crate::elements::mean::mean_elements(&s.position_km, &s.velocity_kms)?,
                s.mass_kg,
            ),
        })
    }

    /// Step `k` (goal perigee `goal`, km) not flown for `why`: its rocket-equation
    /// estimate (`dv` m/s, `fuel` kg) from the orbit `mean` and `mass_kg`, from which
    /// the next step's estimate starts.
    #[allow(clippy::too_many_arguments)]
    fn estimate(
        &mut self,
        k: usize,
        goal: f64,
        mean: &MeanElements,
        mass_kg: f64,
        dv: f64,
        fuel: f64,
        why: String,
    ) {
        self.infeasible = Some(why.clone());
        self.burns
            .push(estimated_burn(k, goal, mean, dv, fuel, &why));
        self.estimated = Some((lowered_perigee(mean, goal), mass_kg - fuel));
    }

    /// A flown step `k` that did not reach its goal: the sequence is infeasible, and what
    /// the flown part left undone (typically the tank ran dry mid-burn) is still needed.
    fn rest_of_step(
        &mut self,
        ctx: &EolContext,
        k: usize,
        goal: f64,
        post: &MeanElements,
        res: &TargetResult,
    ) -> Result<()> {
        let why = format!("step {} did not reach its goal: {}", k + 1, res.message());
        self.infeasible = Some(why.clone());
        // What the flown part left undone (typically the tank ran dry mid-burn) is
        // still needed: estimated from the orbit and mass it reached, so that the
        // margin counts it instead of stopping at an empty tank.
        let left_kg = res.final_state.mass_kg;
        let rest = impulsive_estimate(
            &ctx.system,
            ctx.dry_mass_kg,
            post,
            Apsis::Perigee,
            goal,
            left_kg.max(ctx.dry_mass_kg + 1e-3),
        )?;
        if rest.delta_v_m_s > 0.0 {
            self.burns.push(estimated_burn(
                k,
                goal,
                post,
                rest.delta_v_m_s,
                rest.fuel_kg,
                &format!(
                    "the rest of step {}, which the flown burn did not reach (rocket-equation estimate)",
                    k + 1
                ),
            ));
            self.estimated = Some((lowered_perigee(post, goal), left_kg - rest.fuel_kg));
        }
        Ok(())
    }
}

/// The design of one deorbit step: a retrograde burn centred on the apogee to the mean
/// perigee altitude `goal`, km, at cut-off, from the warm start `warm_k` when given.
struct StepDesign<'a> {
    ctx: &'a EolContext,
    config: &'a EolConfig,
    settings: CorrectorSettings,
    goal: f64,
    warm_k: Option<WarmStart>,
}

impl StepDesign<'_> {
    /// The targeter's design from `initial`, the burn centred on `at`.
    fn design(&self, initial: SpacecraftState, at: Epoch) -> Result<(TargetResult, WarmStart)> {
        let request = TargetRequest {
            initial,
            placement: Placement::CentredOn(at),
            direction: ThrustDirection::retrograde(),
            goals: vec![GoalSpec {
                goal: Goal::PerigeeAltKm(self.goal),
                tolerance: self.config.altitude_tolerance_km,
            }],
            elements: ElementKind::Mean,
            goal_epoch: GoalEpoch::BurnEnd,
            vary_start: false,
            settings: self.settings,
        };
        design_burn_warm(
            &self.ctx.propagator,
            self.ctx.system.clone(),
            self.ctx.dry_mass_kg,
            &request,
            self.warm_k.as_ref(),
        )
    }

    /// Step `k`'s burn from the last cut-off `s` (orbit `mean`, impulsive estimate
    /// `est_duration_s`): after the wait of `orbits_between_burns` (none for the first),
    /// centred on the next apogee. `stand_alone` is a deorbit without warm starts. The
    /// outer error is the coast's or the apsis search's (the deorbit fails); the inner
    /// one the design's (the step is estimated instead).
    fn designed(
        &self,
        s: &SpacecraftState,
        k: usize,
        mean: &MeanElements,
        est_duration_s: f64,
        stand_alone: bool,
    ) -> Result<Result<(TargetResult, WarmStart)>> {
        let (ctx, config) = (self.ctx, self.config);
        let wait_s = if k == 0 {
            0.0
        } else {
            config.orbits_between_burns * std::f64::consts::TAU
                / anomalistic_mean_motion_rad_s(mean.sma_km, mean.ecc, mean.inc_rad)
        };
        let earliest = s.epoch + Duration::from_seconds(wait_s);
        let after = earliest + Duration::from_seconds(0.75 * est_duration_s + 30.0);
        if stand_alone {
            // A stand-alone deorbit: coast to the end of the wait, search the apsis from
            // there and design from there.
            let s_early = coast(&ctx.propagator, s, earliest)?;
            let fix = next_apsis_sampled(
                &ctx.propagator,
                &s_early,
                Apsis::Apogee,
                after,
                config.apsis,
            )?
            .0;
            Ok(self.design(s_early, fix.epoch))
        } else {
            // A Monte Carlo trial's (warm) deorbit: one coast from the last cut-off through
            // the wait to the apsis search, whose window passes the burn; the design starts
            // from the window's latest state with room before the ignition for a burn half
            // as long again as the longer of the estimate and the warm start, instead of
            // coasting the wait's end once more. It agrees with the stand-alone path to the
            // integrator's and the targeter's tolerances (tests/mc_campaign.rs).
            let (fix, states) =
                next_apsis_sampled(&ctx.propagator, s, Apsis::Apogee, after, config.apsis)?;
            let longest_s = est_duration_s.max(self.warm_k.as_ref().map_or(0.0, |w| w.duration_s));
            let from = latest_at_or_before(
                &states,
                fix.epoch - Duration::from_seconds(0.75 * longest_s + 60.0),
            )
            .filter(|x| x.epoch >= earliest);
            // A design that cannot start there (a burn much longer than foreseen), or that
            // would ignite before the wait is over, is redone from the earliest ignition.
            Ok(
                match from
                    .and_then(|x| self.design(x, fix.epoch).ok())
                    .filter(|(r, _)| r.start >= earliest)
                {
                    Some(d) => Ok(d),
                    None => self.design(coast(&ctx.propagator, s, earliest)?, fix.epoch),
                },
            )
        }
    }
}

/// The row of a flown step `k`: the targeter's result `res` from the orbit `mean` to
/// the point-value orbit `post` at cut-off.
fn flown_burn(
    k: usize,
    goal: f64,
    mean: &MeanElements,
    post: &MeanElements,
    res: &TargetResult,
    dry_mass_kg: f64,
) -> DeorbitBurn {
    let ex = &res.execution;
    let status = if crate::targeter::goals_met(res) {
        "converged".to_string()
    } else {
        res.message()
    };
    DeorbitBurn {
        step: k + 1,
        goal_perigee_alt_km: goal,
        start_utc: crate::time::format_iso_utc(res.start),
        duration_s: res.duration_s,
        fuel_kg: ex.fuel_used_kg,
        delta_v_m_s: ex.delta_v_m_s,
        mean_thrust_per_jet_n: ex.mean_thrust_per_jet_n,
        tank_pressure_start_kpa: res.tank_pressure_start_kpa,
        tank_pressure_end_kpa: res.tank_pressure_end_kpa,
        pre_perigee_alt_km: mean.perigee_altitude_km(),
        post_perigee_alt_km: post.perigee_altitude_km(),
        post_apogee_alt_km: post.apogee_altitude_km(),
        fuel_remaining_kg: res.final_state.mass_kg - dry_mass_kg,
        status,
        estimated: false,
    }
}

/// The budget of the burns: their total and largest fuel, the margin
/// `fuel0 - sum(burn fuel) - unusable residual` against the required reserve, and the
/// assumptions, from the start orbit with `fuel0` kg at `p0` kPa.
fn budget(
    config: &EolConfig,
    start_orbit: OrbitSummary,
    fuel0: f64,
    p0: f64,
    steps: Steps,
    force_models: Vec<String>,
) -> EolReport {
    let Steps {
        burns, infeasible, ..
    } = steps;
    let deorbit_fuel_kg: f64 = burns.iter().map(|b| b.fuel_kg).sum();
    let largest = burns.iter().map(|b| b.fuel_kg).fold(0.0, f64::max);
    let margin_kg = fuel0 - deorbit_fuel_kg - config.unusable_residual_kg;
    let reserve_met = infeasible.is_none() && margin_kg >= config.required_reserve_kg;
    EolReport {
        start_orbit,
        fuel_available_kg: fuel0,
        tank_pressure_start_kpa: p0,
        deorbit_burns: burns,
        deorbit_fuel_kg,
        largest_deorbit_burn_kg: largest,
        unusable_residual_kg: config.unusable_residual_kg,
        margin_kg,
        required_reserve_kg: config.required_reserve_kg,
        reserve_met,
        reserve_fraction_of_largest: if largest > 0.0 {
            config.required_reserve_kg / largest
        } else {
            0.0
        },
        force_models,
        assumptions: assumptions(config, infeasible.as_deref()),
    }
}

/// The deorbit's assumptions in words, with why it is infeasible when it is.
fn assumptions(config: &EolConfig, infeasible: Option<&str>) -> Vec<String> {
    let mut assumptions = vec![
        format!(
            "Deorbit: retrograde (VNB -V) burns centred on the {} apogee lowering the mean perigee to {:?} km, {} orbits apart; the last is the reentry perigee.",
            match config.apsis { ApsisDefinition::Mean => "Brouwer-mean", ApsisDefinition::Osculating => "osculating" },
            config.perigee_steps_km,
            config.orbits_between_burns
        ),
        "Each burn designed by the single-burn targeter on the mean perigee altitude at cut-off, with the blow-down tank's thrust and mass flow as it empties.".to_string(),
        format!("Unusable residual {:.2} kg; required reserve {:.2} kg (paper Section 2.3).", config.unusable_residual_kg, config.required_reserve_kg),
        match config.gravity_degree {
            Some(d) => format!("Deorbit propagated with a reduced {d}x{d} gravity field and the problem's other forces."),
            None => "Deorbit propagated with the problem's full force model.".to_string(),
        },
    ];
    if let Some(why) = infeasible {
        assumptions.push(format!(
            "Infeasible: {why}; the remaining steps' fuel is a rocket-equation estimate."
        ));
    }
    assumptions
}

/// The mean orbit `m` with its perigee lowered to `perigee_alt_km` (apogee kept): where an
/// estimated step leaves the orbit.
fn lowered_perigee(
    m: &crate::elements::mean::MeanElements,
    perigee_alt_km: f64,
) -> crate::elements::mean::MeanElements {
    let ra = m.sma_km * (1.0 + m.ecc);
    let rp = (m.re_km + perigee_alt_km).min(ra);
    crate::elements::mean::MeanElements {
        sma_km: 0.5 * (ra + rp),
        ecc: (ra - rp) / (ra + rp),
        ..*m
    }
}

fn estimated_burn(
    k: usize,
    goal: f64,
    mean: &crate::elements::mean::MeanElements,
    dv: f64,
    fuel: f64,
    why: &str,
) -> DeorbitBurn {
    DeorbitBurn {
        step: k + 1,
        goal_perigee_alt_km: goal,
        start_utc: String::new(),
        duration_s: 0.0,
        fuel_kg: fuel,
        delta_v_m_s: dv,
        mean_thrust_per_jet_n: 0.0,
        tank_pressure_start_kpa: 0.0,
        tank_pressure_end_kpa: 0.0,
        pre_perigee_alt_km: mean.perigee_altitude_km(),
        post_perigee_alt_km: goal,
        post_apogee_alt_km: mean.apogee_altitude_km(),
        fuel_remaining_kg: 0.0,
        status: format!("infeasible: {why}"),
        estimated: true,
    }
}

/// The deorbit budget from the problem's initial orbit with `eol.fuel_kg` (default
/// the full tank). Writes nothing: `apsis eol` writes `eol.json`, `eol.md` and
/// `deorbit.svg` ([`crate::report::eol::write_products`]).
///
/// One end-of-life margin per problem: a problem with a `[campaign]` has its margin
/// after that campaign, which needs the campaign (a floor above this one,
/// [`crate::layers`]). `apsis eol` runs it ([`crate::commands::eol::run_eol`]); here,
/// such a problem without `eol.fuel_kg` is refused rather than given a second margin.
pub fn run_eol(problem: &Problem) -> Result<EolReport> {
    let ctx_name = problem.source_path.display().to_string();
    let config = problem.eol.clone().unwrap_or_default();
    config.validate(&ctx_name)?;
    if problem.campaign.is_some() && config.fuel_kg.is_none() {
        return Err(ApsisError::invalid(
            &ctx_name,
            "eol.fuel_kg",
            "(none)",
            "the problem has a [campaign], so its end of life starts from the orbit and \
             fuel that campaign leaves (`apsis eol`, `commands::eol::run_eol`); set \
             eol.fuel_kg for the budget from the initial orbit",
        ));
    }
    run_eol_from_initial_orbit(problem, &config)
}

/// [`run_eol`] once the start is known to be the initial orbit: `config` is the
/// problem's validated `[eol]` table.
pub fn run_eol_from_initial_orbit(problem: &Problem, config: &EolConfig) -> Result<EolReport> {
    let ctx_name = problem.source_path.display().to_string();
    let pc = propulsion_config(problem)?;
    let system = Arc::new(PropulsionSystem::new(&pc)?);
    let dry_mass_kg = problem.dry_mass_kg()?;
    let fuel = config.fuel_kg.unwrap_or(pc.tank.fuel_mass_kg);
    if fuel > pc.tank.fuel_mass_kg {
        return Err(ApsisError::invalid(
            &ctx_name,
            "eol.fuel_kg",
            fuel,
            format!(
                "exceeds the tank's initial fuel {} kg",
                pc.tank.fuel_mass_kg
            ),
        ));
    }
    let initial = crate::scenario::initial_state(problem)?;
    let end = initial.epoch + Duration::from_seconds(config.span_bound_s() + 86400.0);
    let scenario = Scenario::new(problem.clone(), end)?;
    let propagator = eol_propagator(&scenario, &config, end)?;
    let start = SpacecraftState {
        mass_kg: dry_mass_kg + fuel,
        ..scenario.initial
    };
    let ctx = EolContext {
        propagator,
        system,
        dry_mass_kg,
    };
    let mut report = deorbit(&ctx, &start, &config)?;
    report.assumptions.insert(
        0,
        format!("Starts from the problem's initial orbit with {fuel:.3} kg of fuel (`eol.fuel_kg`, default the full tank)."),
    );
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_documented_sequence() {
        let c: EolConfig = toml::from_str("").unwrap();
        assert_eq!(c, EolConfig::default());
        assert_eq!(c.perigee_steps_km, vec![350.0, 250.0, 150.0, 50.0]);
        assert_eq!(c.required_reserve_kg, 9.0);
        c.validate("t").unwrap();
    }

    #[test]
    fn bad_sequences_name_the_field() {
        let c: EolConfig = toml::from_str("perigee_steps_km = [350.0, 400.0]").unwrap();
        let e = c.validate("t").unwrap_err().to_string();
        assert!(e.contains("eol.perigee_steps_km[1]"), "{e}");
        assert!(toml::from_str::<EolConfig>("perigee_step_km = [1.0]").is_err());
    }

    fn orbit() -> MeanElements {
        let p = nalgebra::Vector3::new(6878.0, 0.0, 0.0);
        let v = nalgebra::Vector3::new(0.0, 5.4, 5.4);
        crate::elements::mean::mean_elements(&p, &v).unwrap()
    }

    /// An estimated step keeps the apogee radius `a (1 + e)` and puts the perigee at
    /// `Re + h`: `a' = (ra + rp) / 2`, `e' = (ra - rp) / (ra + rp)`.
    #[test]
    fn a_lowered_perigee_keeps_the_apogee() {
        let m = orbit();
        let ra = m.sma_km * (1.0 + m.ecc);
        let low = lowered_perigee(&m, 150.0);
        assert!((low.sma_km * (1.0 + low.ecc) - ra).abs() < 1e-9);
        assert!((low.sma_km * (1.0 - low.ecc) - (m.re_km + 150.0)).abs() < 1e-9);
        assert_eq!(low.inc_rad, m.inc_rad);
    }

    /// The budget by hand: burns of 40, 30 and 10 kg from 100 kg with the default
    /// residual leave `100 - 80 - residual`; 9 kg is `9 / 40` of the largest burn; an
    /// infeasible sequence never meets the reserve, and says why in its assumptions.
    #[test]
    fn the_budget_is_fuel_less_burns_less_residual() {
        let config = EolConfig::default();
        let m = orbit();
        let start = crate::apsides::orbit_summary(
            &SpacecraftState {
                epoch: Epoch::from_gregorian_utc_at_midnight(2022, 1, 1),
                position_km: nalgebra::Vector3::new(6878.0, 0.0, 0.0),
                velocity_kms: nalgebra::Vector3::new(0.0, 5.4, 5.4),
                mass_kg: 1100.0,
            },
            &m,
        );
        let steps = |infeasible: Option<String>| Steps {
            burns: [40.0, 30.0, 10.0]
                .iter()
                .enumerate()
                .map(|(k, &f)| estimated_burn(k, 300.0, &m, 10.0, f, "t"))
                .collect(),
            infeasible,
            estimated: None,
        };
        let r = budget(&config, start.clone(), 100.0, 2000.0, steps(None), vec![]);
        assert_eq!(r.deorbit_fuel_kg, 80.0);
        assert_eq!(r.largest_deorbit_burn_kg, 40.0);
        assert_eq!(r.margin_kg, 100.0 - 80.0 - config.unusable_residual_kg);
        assert_eq!(r.reserve_fraction_of_largest, 9.0 / 40.0);
        assert_eq!(r.reserve_met, r.margin_kg >= 9.0);
        assert_eq!(r.assumptions.len(), 4);
        let r = budget(
            &config,
            start,
            100.0,
            2000.0,
            steps(Some("why".into())),
            vec![],
        );
        assert!(!r.reserve_met);
        assert!(
            r.assumptions[4].starts_with("Infeasible: why;"),
            "{:?}",
            r.assumptions
        );
    }
}
