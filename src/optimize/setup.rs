//! The [`Setup`] of a run: the problem file turned into the campaign model, the template,
//! the target, the SCvx settings and the end-of-life model (module docs of [`super`]).

use std::sync::Arc;

use hifitime::Duration;

use super::model::CampaignModel;
use super::plan::{seconds_between, Plan};
use super::problem::{Band, ImpulsiveDeorbit, Scaling, TargetOrbit};
use super::robust::ReserveSpec;
use super::seed::{DurationLimits, Template, TemplateBurn};
use super::*;
use crate::eol::{EolContext, EolReport};
use crate::orbit_measure::Apsis;
use crate::orbit_measure::MeanApsides;
use crate::propagate::Propagator;
use crate::propulsion::thruster::PropulsionSystem;
use crate::scenario::Scenario;
use crate::schema::campaign::controlled_apsis;
use crate::schema::campaign::CampaignConfig;
use crate::schema::eol::EolConfig;
use crate::schema::optimizer::OptimizerConfig;
use crate::schema::problem::Problem;
use crate::scp::ScpSettings;
use crate::{ApsisError, Result, SpacecraftState};

/// Everything a run needs, built from a problem file.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The problem.
    pub problem: Problem,
    /// Its `[optimizer]` table (or the defaults).
    pub config: OptimizerConfig,
    /// SCvx settings.
    pub scp: ScpSettings,
    /// The scenario (models valid over the window and the end of life).
    pub scenario: Scenario,
    /// The campaign model of the loop (propagator without thrust sampling).
    pub model: CampaignModel,
    /// The template.
    pub template: Template,
    /// Duration limits.
    pub limits: DurationLimits,
    /// The `[eol]` table (or its defaults).
    pub eol: EolConfig,
    /// The full EOL model.
    pub eol_context: EolContext,
    /// Propagator with 1 s thrust sampling, for products.
    pub output_propagator: Propagator,
    /// The `[campaign]` table, if the problem has one.
    pub campaign: Option<CampaignConfig>,
    /// Who is told of the progress (nobody by default).
    pub observer: progress::Observer,
}

/// Mean apsides of a state's orbit.
fn apsides_of(state: &SpacecraftState) -> Result<MeanApsides> {
    MeanApsides::point(state)
}

/// The template of a problem: its `[campaign]` burns, or a generated one.
fn template_of(
    campaign: Option<&CampaignConfig>,
    start: &MeanApsides,
    target: Option<&MeanApsides>,
    ctx: &str,
) -> Result<Template> {
    match campaign {
        Some(c) => Ok(Template {
            burns: c
                .burns
                .iter()
                .enumerate()
                .map(|(i, b)| TemplateBurn {
                    name: b.name.clone().unwrap_or_else(|| format!("burn {}", i + 1)),
                    burn_type: b.burn_type,
                    calibration_duration_s: b.duration_s,
                    goal_alt_km: b.controlled_goal_km(),
                    wait_after_s: Some(c.wait_after_s(i)),
                    extra_revolutions: 0,
                })
                .collect(),
            source: format!("problem file [campaign]: {} burns", c.burns.len()),
        }),
        None => {
            let target = target.ok_or_else(|| {
                ApsisError::invalid(
                    ctx,
                    "optimizer.target_perigee_alt_km",
                    "missing",
                    "without [campaign] burns, give the target orbit in [optimizer]",
                )
            })?;
            Ok(seed::generated_template(start, target))
        }
    }
}

/// The target: the `[optimizer]` values, else the template's last burn's goals.
fn target_of(
    config: &OptimizerConfig,
    campaign: Option<&CampaignConfig>,
    tolerance_km: f64,
    ctx: &str,
) -> Result<TargetOrbit> {
    let last = campaign.and_then(|c| c.burns.last());
    let from_template = |apsis: Apsis| -> Option<f64> {
        let c = campaign?;
        // The last burn's own values, else the last goal on that apsis.
        let own = match apsis {
            Apsis::Perigee => last?.perigee_alt_km,
            Apsis::Apogee => last?.apogee_alt_km,
        };
        own.or_else(|| {
            c.burns
                .iter()
                .rev()
                .find(|b| {
                    controlled_apsis(b.burn_type) == apsis && b.controlled_goal_km().is_some()
                })
                .and_then(|b| b.controlled_goal_km())
        })
    };
    let perigee = config
        .target_perigee_alt_km
        .or_else(|| from_template(Apsis::Perigee));
    let apogee = config
        .target_apogee_alt_km
        .or_else(|| from_template(Apsis::Apogee));
    match (perigee, apogee) {
        (Some(p), Some(a)) if a >= p => Ok(TargetOrbit {
            perigee_alt_km: p,
            apogee_alt_km: a,
            tolerance_km,
        }),
        (Some(p), Some(a)) => Err(ApsisError::invalid(
            ctx,
            "optimizer.target_apogee_alt_km",
            a,
            format!("below the target perigee {p} km"),
        )),
        (None, _) => Err(ApsisError::invalid(
            ctx,
            "optimizer.target_perigee_alt_km",
            "missing",
            "give it, or goals in the [campaign] burns",
        )),
        (_, None) => Err(ApsisError::invalid(
            ctx,
            "optimizer.target_apogee_alt_km",
            "missing",
            "give it, or goals in the [campaign] burns",
        )),
    }
}

/// The optimizer's default for [`ScpSettings::jacobian_updates`] (`[optimizer.scp]
/// jacobian_updates` overrides it): up to this many consecutive accepted iterates take a
/// secant update of the central-difference Jacobian instead of 20 new campaign
/// simulations (5 burns), and any stationary point is re-checked on a computed one.
pub const JACOBIAN_UPDATES: usize = 3;

/// Builds the [`Setup`] of a problem (see the module docs).
pub fn setup(problem: &Problem) -> Result<Setup> {
    let ctx = problem.source_path.display().to_string();
    let config = problem.optimizer.clone().unwrap_or_default();
    config.validate(&ctx)?;
    let mut scp = config.scp_settings(&ctx)?;
    let set_by_file = config
        .scp
        .as_ref()
        .is_some_and(|t| t.contains_key("jacobian_updates"));
    if !set_by_file {
        scp.jacobian_updates = JACOBIAN_UPDATES;
    }
    let campaign = problem.campaign.clone();
    let eol = problem.eol.clone().unwrap_or_default();
    let propulsion = crate::schema::problem::propulsion_config(problem)?;
    let system = Arc::new(PropulsionSystem::new(&propulsion)?);
    let dry_mass_kg = problem.dry_mass_kg()?;
    let initial = crate::scenario::initial_state(problem)?;
    let start = apsides_of(&initial)?;
    check_directions(&ctx, campaign.as_ref(), &initial, &system, dry_mass_kg)?;
    let (target, template) = goals(&config, campaign.as_ref(), &start, &ctx)?;
    let checkout_s = campaign
        .as_ref()
        .map(|c| c.checkout_interval_s)
        .or(config.checkout_interval_s)
        .unwrap_or(86400.0);
    let (not_before, window_end) =
        schedule_window(&ctx, &config, &template, &initial, &start, checkout_s)?;
    let end = window_end + Duration::from_seconds(eol.span_bound_s() + 86400.0);
    let scenario = Scenario::new(problem.clone(), end)?;
    let (propagator, output_propagator) = propagators(&scenario, campaign.as_ref())?;
    let eol_context = EolContext {
        propagator: crate::eol::eol_propagator(&scenario, &eol, end)?,
        system: system.clone(),
        dry_mass_kg,
    };
    let mut model = campaign_model(ModelInputs {
        ctx: &ctx,
        config: &config,
        campaign: campaign.as_ref(),
        eol: &eol,
        scp: &scp,
        propagator,
        system,
        dry_mass_kg,
        initial,
        target,
        checkout_s,
        not_before,
        window_end,
    })?;
    if let Some(p) = config.reserve_probability {
        let chance = chance_of_seed(
            problem,
            &ctx,
            p,
            &config,
            &template,
            &model,
            &eol_context,
            &eol,
        )?;
        model.reserve.chance = Some(Arc::new(chance));
    }
    Ok(Setup {
        limits: limits_of(&config),
        problem: problem.clone(),
        config,
        scp,
        scenario,
        model,
        template,
        eol,
        eol_context,
        output_propagator,
        campaign,
        observer: progress::Observer::default(),
    })
}

/// The template's goals must lie the way its burns thrust, as in `evaluate`
/// ([`crate::apsides::check_burn_directions`] from the initial mean orbit).
fn check_directions(
    ctx: &str,
    campaign: Option<&CampaignConfig>,
    initial: &SpacecraftState,
    system: &PropulsionSystem,
    dry_mass_kg: f64,
) -> Result<()> {
    if let Some(c) = campaign {
        // The template's goals must lie the way its burns thrust, as in `evaluate`.
        crate::apsides::check_burn_directions(
            ctx,
            &c.burns,
            &crate::elements::mean::mean_elements(&initial.position_km, &initial.velocity_kms)?,
            system,
            dry_mass_kg,
            initial.mass_kg,
        )?;
    }
    Ok(())
}

/// What [`campaign_model`] builds the loop's model from.
struct ModelInputs<'a> {
    ctx: &'a str,
    config: &'a OptimizerConfig,
    campaign: Option<&'a CampaignConfig>,
    eol: &'a EolConfig,
    scp: &'a ScpSettings,
    propagator: Propagator,
    system: Arc<PropulsionSystem>,
    dry_mass_kg: f64,
    initial: SpacecraftState,
    target: TargetOrbit,
    checkout_s: f64,
    not_before: hifitime::Epoch,
    window_end: hifitime::Epoch,
}

/// The campaign model of the loop: the band (`[optimizer]`, else `[campaign]`), the
/// reserve with the impulsive deorbit surrogate (no chance constraint yet), the scaling
/// and the window rules.
fn campaign_model(m: ModelInputs) -> Result<CampaignModel> {
    let ModelInputs {
        ctx,
        config,
        campaign,
        eol,
        scp,
        propagator,
        system,
        dry_mass_kg,
        initial,
        target,
        checkout_s,
        not_before,
        window_end,
    } = m;
    let band = config.band.or(campaign.map(|c| c.band)).unwrap_or_default();
    let deorbit = Arc::new(ImpulsiveDeorbit {
        system: system.clone(),
        dry_mass_kg,
        perigee_steps_km: eol.perigee_steps_km.clone(),
        bias_kg: 0.0,
    });
    let scaling = Scaling::derive(
        target.tolerance_km,
        scp.tol_feasibility,
        &initial,
        system
            .performance(initial.mass_kg - dry_mass_kg)?
            .exhaust_velocity_m_s(),
    )?;
    Ok(CampaignModel {
        propagator,
        system,
        dry_mass_kg,
        initial,
        target,
        band: Band {
            min_alt_km: band.min_alt_km,
            max_alt_km: band.max_alt_km,
        },
        reserve: ReserveSpec {
            reserve_kg: config.reserve_kg.unwrap_or(eol.required_reserve_kg),
            unusable_fuel_kg: eol.unusable_residual_kg,
            deorbit,
            chance: None,
        },
        checkout_s,
        final_coast_s: campaign.and_then(|c| c.final_coast_s).unwrap_or(checkout_s),
        window_start: not_before,
        window_end,
        scaling,
        windows: Arc::new(super::windows::Rules::from_config(
            &config.windows,
            config.max_offset_orbits,
            ctx,
        )?),
    })
}

/// The duration limits of the `[optimizer]` table.
fn limits_of(config: &OptimizerConfig) -> DurationLimits {
    DurationLimits {
        calibration_min_fraction: config.calibration_min_fraction,
        calibration_max_fraction: config.calibration_max_fraction,
        max_burn_s: config.max_burn_s,
    }
}

/// The target (its tolerance from `[optimizer]`, else `[campaign]`, else 10 m) and the
/// template picked for it from the start orbit `start`.
fn goals(
    config: &OptimizerConfig,
    campaign: Option<&CampaignConfig>,
    start: &MeanApsides,
    ctx: &str,
) -> Result<(TargetOrbit, Template)> {
    let tolerance_km = config
        .target_tolerance_km
        .or(campaign.map(|c| c.altitude_tolerance_km))
        .unwrap_or(0.01);
    let target = target_of(config, campaign, tolerance_km, ctx);
    let template = template_of(
        campaign,
        start,
        target
            .as_ref()
            .ok()
            .map(|t| MeanApsides {
                perigee_alt_km: t.perigee_alt_km,
                apogee_alt_km: t.apogee_alt_km,
            })
            .as_ref(),
        ctx,
    )?;
    let target = target?;
    Ok((target, template))
}

/// Period of the orbit whose mean altitude is the average of `start`'s perigee and
/// apogee altitudes (two-body), s.
fn start_period_s(start: &MeanApsides) -> f64 {
    std::f64::consts::TAU
        * ((crate::constants::R_EARTH_KM + 0.5 * (start.perigee_alt_km + start.apogee_alt_km))
            .powi(3)
            / crate::constants::MU_EARTH_KM3S2)
            .sqrt()
}

/// The campaign window: its start (`optimizer.schedule.not_before`, at the earliest the
/// initial epoch) and its end (`last_cutoff_by`, else the default length below); refused
/// when the end is not after the start.
fn schedule_window(
    ctx: &str,
    config: &OptimizerConfig,
    template: &Template,
    initial: &SpacecraftState,
    start: &MeanApsides,
    checkout_s: f64,
) -> Result<(hifitime::Epoch, hifitime::Epoch)> {
    // Default window: a day, plus per burn its least wait and two orbits of the start orbit
    // (the seed waits at most one orbit for its apsis, and the burn itself is short), plus
    // the revolutions the schedule search may pass over and the burns an alternative may
    // add (each with the longest wait).
    let start_period_s = start_period_s(start);
    let sched = &config.schedule;
    let waits: Vec<f64> = template
        .burns
        .iter()
        .map(|b| b.wait_after_s.unwrap_or(checkout_s))
        .collect();
    let longest_wait_s = waits
        .iter()
        .copied()
        .chain(sched.intermediate_wait_s)
        .fold(checkout_s, f64::max);
    let most_burns = sched.max_burns.unwrap_or(0).max(template.burns.len());
    let added = (most_burns - template.burns.len()) as f64;
    let revolutions = (2 + sched.revolution_search) as f64;
    let not_before = sched
        .not_before
        .as_deref()
        .map(|t| crate::schema::optimizer::epoch_key(ctx, "optimizer.schedule.not_before", t))
        .transpose()?
        .unwrap_or(initial.epoch)
        .max(initial.epoch);
    let window_end = match sched.last_cutoff_by.as_deref() {
        Some(t) => {
            crate::schema::optimizer::epoch_key(ctx, "optimizer.schedule.last_cutoff_by", t)?
        }
        None => {
            let window_days = config.window_days.unwrap_or_else(|| {
                1.0 + seconds_between(initial.epoch, not_before) / 86400.0
                    + (waits.iter().sum::<f64>()
                        + added * longest_wait_s
                        + most_burns as f64 * revolutions * start_period_s)
                        / 86400.0
            });
            initial.epoch + Duration::from_days(window_days)
        }
    };
    if window_end <= not_before {
        return Err(ApsisError::invalid(
            ctx,
            "optimizer.schedule.last_cutoff_by",
            crate::time::format_iso_utc(window_end),
            "must be after the initial epoch and optimizer.schedule.not_before",
        ));
    }
    Ok((not_before, window_end))
}

/// The loop's propagator (no thrust history, DOP853 phases no looser than
/// `LOOP_DOP853_*`) and the products' (thrust sampled at the campaign's step, 1 s by
/// default).
fn propagators(
    scenario: &Scenario,
    campaign: Option<&CampaignConfig>,
) -> Result<(Propagator, Propagator)> {
    let mut propagator = scenario.propagator()?;
    // The loop needs no thrust history: only the two end samples are taken.
    propagator.thrust_sample_step_s = f64::MAX;
    // Its DOP853 phases (the burns, the Störmer-Cowell start-up and coasts too short for
    // it) no looser than LOOP_DOP853_*: at the [integrator] defaults (1e-10, 60 s) the
    // burns alone put the chain 0.05-0.87 m from the independent re-flight at the
    // bundled problem's cut-offs, and the multi-day coasts of a checkout schedule carry
    // that to 2.4 m (9.6 m of semi-major axis, above the gate's 0.6 tol = 6 m); with the
    // burns at 1e-12 the difference falls to 0.3-4.8 mm with the coasts unchanged
    // (Störmer-Cowell 15 s: 2.9 cm from DOP853 1e-12 / 30 s over a 4-day coast), and the
    // bundled optimum moves by 0.02 g. The burns are a few hundred seconds of a campaign
    // of days, so the cost is small.
    let s = &mut propagator.settings;
    s.rel_tol = s.rel_tol.min(LOOP_DOP853_REL_TOL);
    s.abs_tol = s.abs_tol.min(LOOP_DOP853_ABS_TOL);
    s.max_step_s = s.max_step_s.min(LOOP_DOP853_MAX_STEP_S);
    let mut output_propagator = scenario.propagator()?;
    output_propagator.thrust_sample_step_s = campaign.map_or(1.0, |c| c.thrust_sample_step_s);
    Ok((propagator, output_propagator))
}

/// The chance constraint of `reserve_probability = p` ([`chance_constraint`]) with the
/// deorbit's dependence on the true thrust taken at the final state of the impulsive seed.
#[allow(clippy::too_many_arguments)]
fn chance_of_seed(
    problem: &Problem,
    ctx: &str,
    p: f64,
    config: &OptimizerConfig,
    template: &Template,
    model: &CampaignModel,
    eol_context: &EolContext,
    eol: &EolConfig,
) -> Result<super::robust::ChanceConstraint> {
    let mut chance = chance_constraint(problem, ctx, p, template, model)?;
    // The deorbit's dependence on the true thrust, from the seed's final state.
    let limits = limits_of(config);
    let seed_plan = seed::impulsive_seed(model, template, limits)?;
    let seed_run = model.simulate(&seed_plan)?;
    let end = super::run::end_state(model, &seed_run);
    let start = model.campaign_end(&end)?;
    chance.deorbit_per_thrust_scale_kg =
        super::robust::deorbit_thrust_sensitivity_kg(eol_context, &start, eol)?;
    Ok(chance)
}

/// The chance constraint of `reserve_probability = p`: the problem's `[montecarlo]`
/// campaign error model, refused (naming the key) when the problem has none.
fn chance_constraint(
    problem: &Problem,
    ctx: &str,
    p: f64,
    template: &Template,
    model: &CampaignModel,
) -> Result<super::robust::ChanceConstraint> {
    use crate::schema::montecarlo_campaign::CampaignMcSettings;
    let refuse = |why: String| ApsisError::invalid(ctx, "optimizer.reserve_probability", p, why);
    let table = problem.montecarlo.as_ref().ok_or_else(|| {
        refuse(
            "needs the campaign error model of a [montecarlo] table (thrust_scale, \
             maneuver_magnitude, calibration: see problems/fermi-2022-table2-mc.toml)"
                .into(),
        )
    })?;
    let is_campaign = table.as_table().is_some_and(|t| {
        ["thrust_scale", "calibration"]
            .iter()
            .any(|k| t.contains_key(*k))
    });
    if !is_campaign {
        return Err(refuse(
            "the [montecarlo] table is a single-burn study's; the chance constraint needs the \
             campaign error model (thrust_scale, calibration)"
                .into(),
        ));
    }
    let settings: CampaignMcSettings = table.clone().try_into().map_err(|e: toml::de::Error| {
        ApsisError::invalid(ctx, "montecarlo", "(table)", e.to_string())
    })?;
    settings
        .validate(template.burns.len())
        .map_err(|e| crate::schema::montecarlo::rename_settings_error(ctx, e))?;
    let beta = super::robust::mass_flow_exponent(
        &model.system,
        model.initial.mass_kg - model.dry_mass_kg,
    )?;
    let errors = super::robust::ErrorModel::from_settings(&settings, beta);
    let fixed = template
        .burns
        .iter()
        .map(|b| b.calibration_duration_s.is_some())
        .collect();
    // The start orbit as every other orbit is read: measured over two orbits.
    let start = crate::orbit_measure::measure(&model.propagator, &model.initial)?
        .orbit
        .apsides();
    Ok(super::robust::ChanceConstraint::new(
        p, errors, fixed, start,
    ))
}

/// Relative tolerance of the loop's DOP853 phases at most (see [`setup`]).
pub const LOOP_DOP853_REL_TOL: f64 = 1e-12;
/// Absolute tolerance of the loop's DOP853 phases at most, km and km/s.
pub const LOOP_DOP853_ABS_TOL: f64 = 1e-12;
/// Largest DOP853 step of the loop, s: below the verification's 30 s, so the two
/// computations do not share a step sequence.
pub const LOOP_DOP853_MAX_STEP_S: f64 = 20.0;

impl Setup {
    /// The gravity field and Earth orientation of the Jacobi bound ([`bound`]).
    pub fn jacobi_field(&self) -> bound::JacobiField {
        bound::JacobiField {
            gravity: self.scenario.library.gravity().clone(),
            earth: self.model.propagator.dynamics.earth.clone(),
        }
    }

    /// The non-gravitational forces the bound accounts for ([`bound::SurfaceForces`]):
    /// `(Cr, area m^2)` with solar radiation pressure, the drag model with drag.
    pub fn surface_forces(&self) -> bound::SurfaceForces {
        let sc = &self.problem.spacecraft;
        let library = &self.scenario.library;
        bound::SurfaceForces {
            srp: self
                .problem
                .force_model
                .srp
                .as_ref()
                .map(|_| (sc.cr, sc.srp_area_m2)),
            drag: library.atmosphere().map(|atmosphere| bound::DragModel {
                cd: sc.cd,
                area_m2: library.drag_area_m2(),
                atmosphere,
            }),
        }
    }

    /// The seed: the impulsive seed of the template, with the durations and offsets of
    /// `seed_durations_s` / `seed_offsets_orbits` over it where the problem gives them.
    pub fn seed(&self) -> Result<Plan> {
        let mut plan = seed::impulsive_seed(&self.model, &self.template, self.limits)?;
        let ctx = self.problem.source_path.display().to_string();
        let n = plan.len();
        for (field, values) in [
            ("optimizer.seed_durations_s", &self.config.seed_durations_s),
            (
                "optimizer.seed_offsets_orbits",
                &self.config.seed_offsets_orbits,
            ),
        ] {
            if let Some(v) = values {
                if v.len() != n {
                    return Err(ApsisError::invalid(
                        &ctx,
                        field,
                        format!("{} values", v.len()),
                        format!("give one per burn: the campaign has {n}"),
                    ));
                }
            }
        }
        if let Some(d) = &self.config.seed_durations_s {
            for (k, &d) in d.iter().enumerate() {
                let s = &plan.slots[k];
                plan.durations_s[k] = d.clamp(s.min_duration_s, s.max_duration_s);
            }
        }
        if let Some(o) = &self.config.seed_offsets_orbits {
            let m = self.config.max_offset_orbits;
            for (k, &o) in o.iter().enumerate() {
                plan.offsets_orbits[k] = o.clamp(-m, m);
            }
        }
        Ok(plan)
    }

    /// The same setup with another target (trade studies, like-for-like comparisons).
    pub fn with_target(&self, target: TargetOrbit) -> Self {
        let mut s = self.clone();
        let old = MeanApsides {
            perigee_alt_km: self.model.target.perigee_alt_km,
            apogee_alt_km: self.model.target.apogee_alt_km,
        };
        let new = MeanApsides {
            perigee_alt_km: target.perigee_alt_km,
            apogee_alt_km: target.apogee_alt_km,
        };
        s.template = seed::retarget(&self.template, &old, &new);
        s.model.target = target;
        s
    }

    /// The full EOL model ([`crate::eol::deorbit`]) after the campaign whose last cut-off
    /// state is `last_cutoff`: the deorbit starts at the end of the final coast
    /// ([`CampaignModel::campaign_end`]), where `apsis evaluate` and the campaign Monte
    /// Carlo start it (its apogee search converges at any eccentricity,
    /// [`crate::orbit_measure`]).
    pub fn full_eol(&self, last_cutoff: &SpacecraftState) -> Result<EolReport> {
        let start = self.model.campaign_end(last_cutoff)?;
        crate::eol::deorbit(&self.eol_context, &start, &self.eol)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The two-body period at the mean of the apsis altitudes: a = 6378.1363 + 400 km
    /// gives 2 pi sqrt(a^3 / mu) = 5553.623 s (by hand, mu = 398600.4415), and a
    /// 300 x 700 km orbit the period of a = R + 500 km, 5676.977 s.
    #[test]
    fn the_start_period_is_the_mean_altitude_kepler_period() {
        let p = |perigee_alt_km, apogee_alt_km| {
            start_period_s(&MeanApsides {
                perigee_alt_km,
                apogee_alt_km,
            })
        };
        assert!((p(400.0, 400.0) - 5553.6234).abs() < 1e-3);
        assert!((p(300.0, 700.0) - 5676.9772).abs() < 1e-3);
    }

    fn table2_campaign() -> CampaignConfig {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("problems/fermi-2022-table2.toml");
        Problem::from_file(&path)
            .expect("the bundled Table 2 problem parses")
            .campaign
            .expect("it has a campaign")
    }

    fn orbit(p: f64, a: f64) -> MeanApsides {
        MeanApsides {
            perigee_alt_km: p,
            apogee_alt_km: a,
        }
    }

    #[test]
    fn the_target_comes_from_the_template_unless_the_optimizer_table_gives_it() {
        let c = table2_campaign();
        let t = target_of(&OptimizerConfig::default(), Some(&c), 0.01, "ctx").unwrap();
        assert_eq!((t.perigee_alt_km, t.apogee_alt_km), (563.0, 563.0));
        let cfg = OptimizerConfig {
            target_apogee_alt_km: Some(600.0),
            ..OptimizerConfig::default()
        };
        let t = target_of(&cfg, Some(&c), 0.01, "ctx").unwrap();
        assert_eq!((t.perigee_alt_km, t.apogee_alt_km), (563.0, 600.0));
    }

    #[test]
    fn a_target_apogee_below_its_perigee_or_no_target_is_refused_by_field() {
        let c = table2_campaign();
        let cfg = OptimizerConfig {
            target_apogee_alt_km: Some(500.0),
            ..OptimizerConfig::default()
        };
        let e = target_of(&cfg, Some(&c), 0.01, "f.toml").unwrap_err();
        assert!(
            e.to_string().contains("optimizer.target_apogee_alt_km"),
            "{e}"
        );
        let e = target_of(&OptimizerConfig::default(), None, 0.01, "f.toml").unwrap_err();
        assert!(
            e.to_string().contains("optimizer.target_perigee_alt_km"),
            "{e}"
        );
    }

    #[test]
    fn without_campaign_burns_the_template_is_generated_from_the_target() {
        let start = orbit(506.0, 526.0);
        assert!(template_of(None, &start, None, "f.toml").is_err());
        let t = template_of(None, &start, Some(&orbit(563.0, 563.0)), "f.toml").unwrap();
        assert!(!t.burns.is_empty());
        assert!(t.source.starts_with("generated"), "{}", t.source);
        let hand = template_of(Some(&table2_campaign()), &start, None, "f.toml").unwrap();
        assert_eq!(hand.burns.len(), 5);
        assert_eq!(hand.burns[0].calibration_duration_s, Some(10.0));
    }
}
