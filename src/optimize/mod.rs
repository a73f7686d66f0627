//! Fuel-optimal orbit-raise campaigns by sequential convex programming (issue 5).
//!
//! ## The problem
//! For a campaign of `N` burns whose types and order come from a template (the paper's
//! Table 2, or one picked from the start and target orbits, [`seed`]), choose each burn's
//! epoch and duration `p = (phi_k, d_k)` ([`plan`]) to
//!
//! ```text
//! minimise    fuel(p)
//! subject to  final mean orbit = target                    (a, and e vector or a e)
//!             band_min <= post-burn mean perigee,  post-burn mean apogee <= band_max
//!             usable fuel after - deorbit fuel(final orbit) >= reserve (9 kg)
//!             d_min,k <= d_k <= d_max,k   (calibration burns: at most their template duration)
//!             ignition_{k+1} >= cut-off_k + checkout,  campaign window
//! ```
//!
//! where every function value is a full-fidelity simulation of the whole campaign with fixed
//! burns ([`problem`]). The SCvx engine ([`crate::scp`]) linearises by parallel central
//! differences (re-propagating only from the perturbed burn on, through the segment cache),
//! solves the trust-region subproblem with Clarabel and accepts or rejects on the exact
//! penalty. Every iterate is re-simulated in one continuous propagation (the engine's hook),
//! and logged.
//!
//! ## Sequence of a run ([`optimize`])
//! 1. Seed from impulsive apsidal steps ([`seed::impulsive_seed`]).
//! 2. Calibrate the deorbit surrogate against the full EOL model ([`crate::eol::deorbit`],
//!    four targeted finite burns) at the seed: the loop uses the cheap surrogate plus that
//!    bias ([`problem::ImpulsiveDeorbit`]).
//! 3. SCvx. If the full EOL model then shows the reserve violated, re-calibrate and resume
//!    (at most `max_surrogate_updates` times).
//! 4. Polish each goal burn with the single-burn targeter ([`crate::target::design_burn`])
//!    on its post-burn mean apsis altitude (the target's for the last burn controlling each
//!    apsis) and re-verify the whole campaign; the polished plan is kept if it meets every
//!    constraint.
//! 5. The final plan is re-simulated continuously with thrust sampling (the evaluate
//!    document, thrust histories) and its end of life with the full model; the independent
//!    lower bound ([`bound`]) and, when the template is a hand design, its own evaluation
//!    (`apsis evaluate`) are reported beside it.

pub mod bound;
pub mod config;
pub mod output;
pub mod plan;
pub mod problem;
pub mod progress;
pub mod screen;
pub mod seed;
pub mod status;
pub mod trade;
pub mod verify;

pub use status::{binding_constraints, final_status, physical_violation, violated_constraints};
pub use verify::IterateVerification;

use self::status::{statement, status_name};

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use hifitime::Duration;
use serde::{Deserialize, Serialize};

use self::bound::LowerBound;
use self::config::OptimizerConfig;
use self::plan::{controlled_apsis, seconds_between, Apsis, Plan};
use self::problem::{
    Band, CampaignModel, CampaignProblem, CampaignRun, DeorbitModel, ImpulsiveDeorbit, MeanApsides,
    ReserveSpec, TargetOrbit, FUEL_UNIT_KG,
};
use self::seed::{DurationLimits, Template, TemplateBurn};
use crate::campaign::config::CampaignConfig;
use crate::campaign::report::CampaignReport;
use crate::eol::{EolConfig, EolContext, EolReport};
use crate::io::problem::Problem;
use crate::propagate::Propagator;
use crate::propulsion::thruster::PropulsionSystem;
use crate::scenario::Scenario;
use crate::scp::{self, ScpOutcome, ScpSettings, ScpStatus};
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

/// Builds the [`Setup`] of a problem (see the module docs).
pub fn setup(problem: &Problem) -> Result<Setup> {
    let ctx = problem.source_path.display().to_string();
    let config = problem.optimizer.clone().unwrap_or_default();
    config.validate(&ctx)?;
    let scp = config.scp_settings(&ctx)?;
    let campaign = problem.campaign.clone();
    let eol = problem.eol.clone().unwrap_or_default();
    let propulsion = crate::campaign::propulsion_config(problem)?;
    let system = Arc::new(PropulsionSystem::new(&propulsion)?);
    let dry_mass_kg = problem.dry_mass_kg()?;
    let initial = crate::scenario::initial_state(problem)?;
    let start = apsides_of(&initial)?;
    let tolerance_km = config
        .target_tolerance_km
        .or(campaign.as_ref().map(|c| c.altitude_tolerance_km))
        .unwrap_or(0.01);
    let target = target_of(&config, campaign.as_ref(), tolerance_km, &ctx);
    let template = template_of(
        campaign.as_ref(),
        &start,
        target
            .as_ref()
            .ok()
            .map(|t| MeanApsides {
                perigee_alt_km: t.perigee_alt_km,
                apogee_alt_km: t.apogee_alt_km,
            })
            .as_ref(),
        &ctx,
    )?;
    let target = target?;
    let checkout_s = campaign
        .as_ref()
        .map(|c| c.checkout_interval_s)
        .or(config.checkout_interval_s)
        .unwrap_or(86400.0);
    let band = config
        .band
        .or(campaign.as_ref().map(|c| c.band))
        .unwrap_or_default();
    // Default window: a day, plus per burn its checkout and two orbits of the start orbit
    // (the seed waits at most one orbit for its apsis, and the burn itself is short).
    let start_period_s = std::f64::consts::TAU
        * ((crate::constants::R_EARTH_KM + 0.5 * (start.perigee_alt_km + start.apogee_alt_km))
            .powi(3)
            / crate::constants::MU_EARTH_KM3S2)
            .sqrt();
    let window_days = config.window_days.unwrap_or_else(|| {
        1.0 + template.burns.len() as f64 * (checkout_s + 2.0 * start_period_s) / 86400.0
    });
    let window_end = initial.epoch + Duration::from_days(window_days);
    let end = window_end + Duration::from_seconds(eol.span_bound_s() + 86400.0);
    let scenario = Scenario::new(problem.clone(), end)?;
    let mut propagator = scenario.propagator()?;
    // The loop needs no thrust history: only the two end samples are taken.
    propagator.thrust_sample_step_s = f64::MAX;
    let mut output_propagator = scenario.propagator()?;
    output_propagator.thrust_sample_step_s =
        campaign.as_ref().map_or(1.0, |c| c.thrust_sample_step_s);
    let eol_context = EolContext {
        propagator: crate::eol::eol_propagator(&scenario, &eol, end)?,
        system: system.clone(),
        dry_mass_kg,
    };
    let deorbit = Arc::new(ImpulsiveDeorbit {
        system: system.clone(),
        dry_mass_kg,
        perigee_steps_km: eol.perigee_steps_km.clone(),
        bias_kg: 0.0,
    });
    let model = CampaignModel {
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
        },
        checkout_s,
        final_coast_s: campaign
            .as_ref()
            .and_then(|c| c.final_coast_s)
            .unwrap_or(checkout_s),
        window_start: initial.epoch,
        window_end,
    };
    Ok(Setup {
        limits: DurationLimits {
            calibration_min_fraction: config.calibration_min_fraction,
            max_burn_s: config.max_burn_s,
        },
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

impl Setup {
    /// The gravity field and Earth orientation of the Jacobi bound ([`bound`]).
    pub fn jacobi_field(&self) -> bound::JacobiField {
        bound::JacobiField {
            gravity: self.scenario.library.gravity().clone(),
            earth: self.model.propagator.dynamics.earth.clone(),
        }
    }

    /// `(Cr, area m^2)` when the force model has solar radiation pressure.
    pub fn srp(&self) -> Option<(f64, f64)> {
        let sc = &self.problem.spacecraft;
        self.problem
            .force_model
            .srp
            .as_ref()
            .map(|_| (sc.cr, sc.srp_area_m2))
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

    /// The full EOL model from the state after the campaign.
    ///
    /// On a nearly circular final orbit (mean e of a few 1e-5, which a circular target
    /// asks for) the mean apogee is barely defined and the EOL model's mean-apsis search
    /// can fail to settle; the sequence is then flown at the osculating apogees instead,
    /// where on such an orbit the placement of the burns changes nothing measurable, and
    /// the report says so in its assumptions.
    pub fn full_eol(&self, final_state: &SpacecraftState) -> Result<EolReport> {
        match crate::eol::deorbit(&self.eol_context, final_state, &self.eol) {
            Ok(r) => Ok(r),
            Err(e) if e.to_string().contains("mean apsis search") => {
                let mut cfg = self.eol.clone();
                cfg.apsis = crate::campaign::config::ApsisDefinition::Osculating;
                let mut r = crate::eol::deorbit(&self.eol_context, final_state, &cfg)?;
                r.assumptions.push(format!(
                    "The mean-apogee search failed on the nearly circular final orbit ({e}); the deorbit burns are centred on osculating apogees."
                ));
                Ok(r)
            }
            Err(e) => Err(e),
        }
    }
}

/// One line of the iteration log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationLog {
    /// Pass of the surrogate calibration (0 first).
    pub pass: usize,
    /// Iteration within the pass, 1-based.
    pub iteration: usize,
    /// Fuel at the iterate after the decision, kg.
    pub fuel_kg: f64,
    /// Largest violation at the iterate (problem units: 10 km, 10 kg).
    pub max_violation: f64,
    /// Trust radius of the subproblem (scaled).
    pub trust_radius: f64,
    /// Whether the candidate was accepted.
    pub accepted: bool,
    /// Clarabel status.
    pub solver_status: String,
    /// Clarabel solve time, s.
    #[serde(skip_serializing, default)]
    pub solve_time_s: f64,
    /// Actual/predicted merit decrease ratio.
    pub rho: Option<f64>,
    /// The same after the second-order correction.
    pub rho_corrected: Option<f64>,
    /// Predicted merit decrease.
    pub predicted_decrease: Option<f64>,
    /// Candidate's fuel, kg.
    pub candidate_fuel_kg: Option<f64>,
    /// Penalty weight.
    pub penalty_weight: f64,
    /// Evaluations spent.
    pub n_evaluations: usize,
    /// What else happened.
    pub event: Option<String>,
    /// The verification of this iteration's candidate ([`verify`]), if it passed the
    /// ratio test and was verified (a failed one was rejected).
    pub verification: Option<IterateVerification>,
}

/// Result of one optimization (before products).
#[derive(Debug, Clone)]
pub struct Optimized {
    /// Final status of the last pass.
    pub status: ScpStatus,
    /// The plan the SCvx loop ended at.
    pub scp_plan: Plan,
    /// The final plan (polished if that was kept).
    pub plan: Plan,
    /// Simulation of the final plan (loop model, with the calibrated surrogate).
    pub run: CampaignRun,
    /// The log, all passes.
    pub iterations: Vec<IterationLog>,
    /// The engine's outcome of the last pass.
    pub outcome: ScpOutcome,
    /// The full EOL model at the final plan.
    pub eol: EolReport,
    /// Surrogate bias used in the last pass, kg.
    pub surrogate_bias_kg: f64,
    /// Passes run.
    pub passes: usize,
    /// Polish records (empty if off).
    pub polish: Vec<PolishRecord>,
    /// Whether the polished plan was kept.
    pub polish_kept: bool,
    /// Evaluations, all passes.
    pub n_evaluations: usize,
    /// Segment propagations and reuses.
    pub segments: (usize, usize),
    /// Wall time of the optimization, s.
    pub wall_time_s: f64,
    /// A sentence saying how it ended.
    pub statement: String,
}

/// Runs the SCvx loop (with the surrogate calibration passes), the polish and the full
/// EOL check from `start` (see the module docs).
pub fn optimize(setup: &Setup, start: &Plan) -> Result<Optimized> {
    let clock = Instant::now();
    let mut model = setup.model.clone();
    let start = seed::repair_spacing(&model, start, setup.config.max_offset_orbits)?;
    // Calibrate the surrogate at the start point.
    let steps = setup.eol.perigee_steps_km.clone();
    let surrogate = |bias_kg: f64| ImpulsiveDeorbit {
        system: model.system.clone(),
        dry_mass_kg: model.dry_mass_kg,
        perigee_steps_km: steps.clone(),
        bias_kg,
    };
    let calibrate = |model: &CampaignModel, run: &CampaignRun| -> Result<(f64, EolReport)> {
        let end = run
            .burns
            .last()
            .and_then(|b| b.end_state)
            .unwrap_or(model.initial);
        let full = setup.full_eol(&end)?;
        let raw = surrogate(0.0).raw_fuel_kg(&run.final_orbit, end.mass_kg)?;
        Ok((full.deorbit_fuel_kg - raw, full))
    };
    let first = model.simulate(&start)?;
    let (mut bias, seed_eol) = calibrate(&model, &first)?;
    // Necessary conditions first: a problem no plan can meet is refused before the loop.
    let max_durations_s: Vec<f64> = start.slots.iter().map(|s| s.max_duration_s).collect();
    let screen = screen::screen(setup, &max_durations_s)?;
    if let Some((constraint, sentence)) = &screen.refusal {
        return refused(setup, &start, first, seed_eol, bias, constraint, sentence, clock);
    }
    let mut p = start.to_vector();
    let mut log = Vec::new();
    let mut n_evaluations = 0;
    let mut segments = (0, 0);
    let mut pass = 0;
    let (outcome, problem, eol) = loop {
        model.reserve.deorbit = Arc::new(surrogate(bias));
        let mut problem = CampaignProblem::new(
            model.clone(),
            start.clone(),
            setup.scp.trust_radius_max,
            setup.config.max_offset_step_orbits,
        );
        problem.max_offset_orbits = setup.config.max_offset_orbits;
        if setup.config.verify_iterates {
            problem.verification = Some(verify::VerifySettings {
                tol_feasibility: setup.scp.tol_feasibility,
                corrector: corrector_settings(setup),
            });
        }
        let outcome = scp::solve_with_hook(&problem, &p, &setup.scp, &mut |view| {
            setup.observer.emit(&progress::Event::Iteration {
                pass,
                record: view.record.clone(),
            });
            None
        })?;
        for r in &outcome.iterations {
            log.push(IterationLog {
                pass,
                iteration: r.iteration,
                fuel_kg: r.objective * FUEL_UNIT_KG,
                max_violation: r.max_violation,
                trust_radius: r.trust_radius,
                accepted: r.accepted,
                solver_status: r.solver_status.clone(),
                solve_time_s: r.solve_time_s,
                rho: r.rho,
                rho_corrected: r.rho_corrected,
                predicted_decrease: r.predicted_decrease,
                candidate_fuel_kg: r.candidate_objective.map(|f| f * FUEL_UNIT_KG),
                penalty_weight: r.penalty_weight,
                n_evaluations: r.n_evaluations,
                event: r.event.clone(),
                verification: r
                    .candidate_verification
                    .as_ref()
                    .and_then(|v| serde_json::from_str(&v.record).ok()),
            });
        }
        n_evaluations += outcome.n_evaluations;
        segments.0 += problem
            .segments_propagated
            .load(std::sync::atomic::Ordering::Relaxed);
        segments.1 += problem
            .segments_reused
            .load(std::sync::atomic::Ordering::Relaxed);
        p = outcome.p.clone();
        let run = problem.run(&p)?;
        let (new_bias, full) = calibrate(&model, &run)?;
        let margin_ok =
            full.margin_kg >= model.reserve.reserve_kg - setup.scp.tol_feasibility * FUEL_UNIT_KG;
        pass += 1;
        // Done when the full model agrees that the reserve is met and the loop did not end
        // on the reserve (an infeasible end may be the surrogate's calibration error at a
        // binding reserve), or when re-calibrating would change nothing.
        let settled = margin_ok && !matches!(outcome.status, ScpStatus::Infeasible { .. });
        // A reserve the loop could not meet, missed by more than twice what re-calibrating
        // moves the surrogate, cannot be met after re-calibrating either.
        let shortfall_kg = model.reserve.reserve_kg - full.margin_kg;
        let hopeless = matches!(outcome.status, ScpStatus::Infeasible { .. })
            && shortfall_kg > 2.0 * (new_bias - bias).abs();
        if settled
            || hopeless
            || pass > setup.config.max_surrogate_updates
            || (new_bias - bias).abs() < 1e-3
        {
            break (outcome, problem, full);
        }
        bias = new_bias;
    };
    let scp_plan = problem.plan.with_vector(&outcome.p);
    let scp_run = problem.run(&outcome.p)?;
    // Polish with the targeter and keep it if it still meets every constraint.
    let (polish, polished) = if setup.config.polish {
        polish_plan(setup, &model, &scp_plan, &scp_run)?
    } else {
        (Vec::new(), None)
    };
    let mut plan = scp_plan.clone();
    let mut run = scp_run;
    let mut polish_kept = false;
    let mut eol = eol;
    if let Some(pp) = polished {
        let prun = model.simulate(&pp)?;
        let eval = model.evaluation(&prun);
        let ok = eval.max_violation() <= setup.scp.tol_feasibility
            || eval.max_violation() <= outcome.max_violation;
        if ok && prun.total_fuel_kg <= run.total_fuel_kg + 0.01 {
            let end = prun
                .burns
                .last()
                .and_then(|b| b.end_state)
                .unwrap_or(model.initial);
            eol = setup.full_eol(&end)?;
            plan = pp;
            run = prun;
            polish_kept = true;
        }
    }
    let statement = statement(&problem, &outcome, &run, &eol, setup);
    Ok(Optimized {
        status: outcome.status.clone(),
        scp_plan,
        plan,
        run,
        iterations: log,
        surrogate_bias_kg: bias,
        passes: pass,
        eol,
        polish,
        polish_kept,
        n_evaluations,
        segments,
        wall_time_s: clock.elapsed().as_secs_f64(),
        statement,
        outcome,
    })
}

/// The outcome of a problem the feasibility screen ([`screen`]) refused: the seed plan, as
/// simulated, with status `infeasible` on `constraint` and the screen's `sentence`.
#[allow(clippy::too_many_arguments)]
fn refused(
    setup: &Setup,
    start: &Plan,
    run: CampaignRun,
    eol: EolReport,
    bias_kg: f64,
    constraint: &str,
    sentence: &str,
    clock: Instant,
) -> Result<Optimized> {
    use scp::ScpProblem;
    let problem = CampaignProblem::new(
        setup.model.clone(),
        start.clone(),
        setup.scp.trust_radius_max,
        setup.config.max_offset_step_orbits,
    );
    let p = start.to_vector();
    let evaluation = problem.evaluate(&p)?;
    let violation = evaluation.max_violation();
    let status = ScpStatus::Infeasible {
        constraint: constraint.to_string(),
        violation,
    };
    let outcome = ScpOutcome {
        status: status.clone(),
        variable_names: problem.variable_names(),
        p,
        max_violation: violation,
        evaluation,
        penalty_weight: 0.0,
        iterations: Vec::new(),
        n_evaluations: 1,
        solve_time_s: 0.0,
        wall_time_s: clock.elapsed().as_secs_f64(),
        verified: None,
        start_verification: None,
    };
    Ok(Optimized {
        status,
        scp_plan: start.clone(),
        plan: start.clone(),
        run,
        iterations: Vec::new(),
        outcome,
        eol,
        surrogate_bias_kg: bias_kg,
        passes: 0,
        polish: Vec::new(),
        polish_kept: false,
        n_evaluations: 1,
        segments: (0, 0),
        wall_time_s: clock.elapsed().as_secs_f64(),
        statement: format!(
            "infeasible: {sentence}; the plan reported is the unoptimized seed"
        ),
    })
}

/// The single-burn corrector settings of the problem (`[campaign.targeter]`, else the
/// defaults): the polish and the verification of iterates use the same.
fn corrector_settings(setup: &Setup) -> crate::target::CorrectorSettings {
    setup
        .campaign
        .as_ref()
        .and_then(|c| c.targeter)
        .unwrap_or_default()
}

/// One polished burn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolishRecord {
    /// Burn label.
    pub name: String,
    /// What the targeter was given (e.g. `perigee_alt_km 563.000`), or why it was skipped.
    pub goal: String,
    /// Duration before, s.
    pub duration_before_s: f64,
    /// Duration after, s.
    pub duration_after_s: f64,
    /// Targeter status.
    pub status: String,
}

/// Polishes each goal burn with the single-burn targeter, in order, each from the state
/// the polished burns before it leave (module docs, step 4).
fn polish_plan(
    setup: &Setup,
    model: &CampaignModel,
    plan: &Plan,
    run: &CampaignRun,
) -> Result<(Vec<PolishRecord>, Option<Plan>)> {
    use crate::target::{
        design_burn, ElementKind, Goal, GoalEpoch, GoalSpec, Placement, TargetRequest,
    };
    let mut out = plan.clone();
    let mut records = Vec::new();
    let mut state = model.initial;
    let tol = model.target.tolerance_km;
    // Every burn aims at the post-burn mean apsis altitude the optimized plan gives it; the
    // last one at the target's value of the apsis it controls.
    let last = plan.len().saturating_sub(1);
    let settings = corrector_settings(setup);
    for k in 0..plan.len() {
        let slot = &plan.slots[k];
        let before_s = out.durations_s[k];
        if slot.calibration || before_s <= 0.0 {
            records.push(PolishRecord {
                name: slot.name.clone(),
                goal: if slot.calibration {
                    "calibration burn: duration kept".into()
                } else {
                    "no burn".into()
                },
                duration_before_s: before_s,
                duration_after_s: before_s,
                status: "skipped".into(),
            });
            let one = model.simulate_from(&out, k, &state)?;
            state = one;
            continue;
        }
        let apsis = controlled_apsis(slot.burn_type);
        let achieved = match apsis {
            Apsis::Perigee => run.burns[k].perigee_alt_km,
            Apsis::Apogee => run.burns[k].apogee_alt_km,
        };
        let centre = out.centre(k);
        // The pre-burn mean orbit at the burn centre decides how the goal is posed: away
        // from circular, the controlled altitude; near the circularisation kink (where
        // that altitude stops moving with the duration, see
        // `crate::campaign::targeter_goal`) the post-burn mean semi-major axis instead,
        // taken from the optimized run rather than from the on-apsis formula, because an
        // optimized burn may sit off its apsis.
        let pre_state = self::plan::coast(&model.propagator, &state, centre)?;
        let pre =
            crate::elements::mean::mean_elements(&pre_state.position_km, &pre_state.velocity_kms)?;
        let b = &run.burns[k];
        let sma_after = crate::constants::R_EARTH_KM + 0.5 * (b.perigee_alt_km + b.apogee_alt_km);
        let h_burn = match apsis {
            Apsis::Perigee => pre.apogee_altitude_km(),
            Apsis::Apogee => pre.perigee_altitude_km(),
        };
        let (goal, tolerance) = if k == last && model.target.is_circular() {
            (Goal::SmaKm(model.target.sma_km()), 0.5 * tol)
        } else {
            let goal_km = match (k == last, apsis) {
                (true, Apsis::Perigee) => model.target.perigee_alt_km,
                (true, Apsis::Apogee) => model.target.apogee_alt_km,
                (false, _) => achieved,
            };
            if (goal_km - h_burn).abs() < crate::campaign::CIRCULARISATION_BAND_KM && k != last {
                (Goal::SmaKm(sma_after), 0.5 * tol)
            } else {
                match apsis {
                    Apsis::Perigee => (Goal::PerigeeAltKm(goal_km), tol),
                    Apsis::Apogee => (Goal::ApogeeAltKm(goal_km), tol),
                }
            }
        };
        let request = TargetRequest {
            initial: state,
            placement: Placement::CentredOn(centre),
            direction: slot.burn_type.direction(),
            goals: vec![GoalSpec { goal, tolerance }],
            elements: ElementKind::Measured,
            goal_epoch: GoalEpoch::BurnEnd,
            vary_start: false,
            settings,
        };
        let r = design_burn(
            &model.propagator,
            model.system.clone(),
            model.dry_mass_kg,
            &request,
        )?;
        let status = if r.converged() {
            "converged".to_string()
        } else {
            r.message()
        };
        let after_s = r.duration_s.clamp(slot.min_duration_s, slot.max_duration_s);
        records.push(PolishRecord {
            name: slot.name.clone(),
            goal: format!("{} {:.3}", goal.label(), goal.target()),
            duration_before_s: before_s,
            duration_after_s: after_s,
            status,
        });
        out.durations_s[k] = after_s;
        state = model.simulate_from(&out, k, &state)?;
    }
    Ok((records, Some(out)))
}

impl CampaignModel {
    /// The state after burn `k` of `plan`, flown from `from` (the state after burn `k - 1`).
    pub fn simulate_from(
        &self,
        plan: &Plan,
        k: usize,
        from: &SpacecraftState,
    ) -> Result<SpacecraftState> {
        let one = Plan {
            slots: vec![plan.slots[k].clone()],
            offsets_orbits: vec![plan.offsets_orbits[k]],
            durations_s: vec![plan.durations_s[k]],
        };
        let burns = self.scheduled_burns(&one);
        let end = one.cutoff(0);
        Ok(self
            .propagator
            .propagate(from, end, &burns, None)?
            .final_state)
    }
}

/// The hand design's numbers, from `apsis evaluate` on the same problem.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    /// Total fuel, kg.
    pub total_fuel_kg: f64,
    /// Total finite-burn delta-V, m/s.
    pub total_delta_v_ms: f64,
    /// Usable fuel after the deorbit, kg.
    pub margin_kg: Option<f64>,
    /// First ignition to last cut-off, s.
    pub campaign_length_s: f64,
    /// Final mean perigee altitude, km.
    pub final_perigee_alt_km: f64,
    /// Final mean apogee altitude, km.
    pub final_apogee_alt_km: f64,
    /// Fuel of the optimizer run to the hand design's own final orbit (like for like), kg.
    pub optimized_fuel_at_equal_orbit_kg: Option<f64>,
    /// Status of that run.
    pub equal_orbit_status: Option<String>,
}

/// Optimized plan against the hand design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Optimized minus hand fuel, kg (negative: the optimizer saves fuel).
    pub fuel_difference_kg: f64,
    /// Optimized (to the hand design's final orbit) minus hand fuel, kg.
    pub fuel_difference_equal_orbit_kg: Option<f64>,
    /// Optimized minus hand delta-V, m/s.
    pub delta_v_difference_ms: f64,
    /// Optimized minus hand reserve margin, kg.
    pub margin_difference_kg: Option<f64>,
    /// Optimized minus hand campaign length, s.
    pub campaign_length_difference_s: f64,
}

/// Timing and work.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Whole `run_optimize`, s.
    // Timings are in the run log (`run.log`), not in the results: a re-run on the
    // same inputs leaves the results byte for byte unchanged.
    #[serde(skip_serializing, default)]
    pub wall_time_s: f64,
    /// The optimization (seed excluded), s.
    #[serde(skip_serializing, default)]
    pub optimize_time_s: f64,
    /// Clarabel time, s.
    #[serde(skip_serializing, default)]
    pub solver_time_s: f64,
    /// Campaign evaluations.
    pub evaluations: usize,
    /// Segment propagations done.
    pub segments_propagated: usize,
    /// Segment results reused from the cache.
    pub segments_reused: usize,
}

/// One burn of the optimized plan in the paper's Table 2 columns, plus its epochs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanRow {
    /// Label.
    pub name: String,
    /// `"PR"` ...
    #[serde(rename = "type")]
    pub burn_type: String,
    /// Post-burn mean perigee altitude, km.
    pub post_perigee_alt_km: f64,
    /// Post-burn mean apogee altitude, km.
    pub post_apogee_alt_km: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Fuel, kg.
    pub fuel_kg: f64,
    /// Finite-burn delta-V, m/s.
    pub delta_v_ms: f64,
    /// Mean thrust per jet, N.
    pub mean_thrust_per_jet_n: f64,
    /// Ignition, UTC.
    pub ignition_utc: String,
    /// Centre, UTC.
    pub centre_utc: String,
    /// Cut-off, UTC.
    pub cutoff_utc: String,
    /// Orbit number of the reference apsis.
    pub revolution: u32,
    /// Offset of the centre from the reference (seed) apsis, orbits.
    pub offset_orbits: f64,
    /// The same in seconds.
    pub offset_s: f64,
}

/// What `apsis optimize` reports: the evaluate document of the optimized plan, plus the
/// optimizer's status, log, baseline and bound.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct OptimizeReport {
    /// The campaign evaluate document of the optimized plan.
    #[serde(flatten)]
    pub evaluation: CampaignReport,
    /// `converged`, `infeasible`, `max-iterations`, `trust-region-collapsed`,
    /// `solver-failure` or `evaluation-failure`.
    pub status: String,
    /// How it ended, in one sentence (names the constraint and the miss when infeasible).
    pub statement: String,
    /// Where the template came from.
    pub template: String,
    /// The target orbit.
    pub target: TargetOrbit,
    /// The optimized plan, Table 2 columns plus epochs.
    pub plan: Vec<PlanRow>,
    /// The iteration log.
    pub iterations: Vec<IterationLog>,
    /// The hand design, when the template is one and its evaluation ran.
    pub baseline: Option<Baseline>,
    /// Why the hand design could not be evaluated, if it could not (the optimized result
    /// stands on its own).
    pub baseline_error: Option<String>,
    /// Whether the returned plan passed the verification of [`verify`] (`None`: not run).
    pub verified: Option<bool>,
    /// The process exit code this report maps to: 0 when the status is `converged` (the
    /// loop converged, the plan is verified and the re-simulated plan breaks no constraint
    /// of `constraint_violations` or the band), else 1.
    pub exit_code: i32,
    /// Optimized against hand design.
    pub comparison: Option<Comparison>,
    /// The lower bound, kg: the Jacobi (rotating-frame energy) bound in the full force
    /// model through the rocket equation ([`bound`]).
    pub lower_bound_fuel_kg: f64,
    /// Its derivation.
    pub lower_bound: LowerBound,
    /// Optimized fuel over the bound, minus one (fraction).
    pub excess_over_bound: f64,
    /// The targeter polish.
    pub polish: Vec<PolishRecord>,
    /// Whether the polished plan was kept.
    pub polish_kept: bool,
    /// The deorbit surrogate used in the loop, and its calibration.
    pub reserve_model: String,
    /// Surrogate calibration passes.
    pub surrogate_passes: usize,
    /// The starts of the multi-start run.
    pub starts: Vec<StartSummary>,
    /// Timing.
    pub timing: Timing,
}

/// The Table 2 rows of a simulated plan.
pub fn plan_rows(plan: &Plan, run: &CampaignRun) -> Vec<PlanRow> {
    (0..plan.len())
        .map(|k| {
            let b = &run.burns[k];
            let s = &plan.slots[k];
            PlanRow {
                name: s.name.clone(),
                burn_type: self::plan::burn_type_code(s.burn_type).into(),
                post_perigee_alt_km: b.perigee_alt_km,
                post_apogee_alt_km: b.apogee_alt_km,
                duration_s: b.duration_s,
                fuel_kg: b.fuel_used_kg,
                delta_v_ms: b.delta_v_ms,
                mean_thrust_per_jet_n: b.mean_thrust_per_jet_n,
                ignition_utc: crate::time::format_iso_utc(b.ignition),
                centre_utc: crate::time::format_iso_utc(plan.centre(k)),
                cutoff_utc: crate::time::format_iso_utc(b.cutoff),
                revolution: s.revolution,
                offset_orbits: plan.offsets_orbits[k],
                offset_s: plan.offsets_orbits[k] * s.period_s,
            }
        })
        .collect()
}

/// The hand design of the problem, if its template is one (`apsis evaluate`).
pub fn hand_design(setup: &Setup) -> Result<Option<CampaignReport>> {
    if setup.campaign.is_none() {
        return Ok(None);
    }
    Ok(Some(crate::campaign::evaluate(&setup.problem)?.0))
}

/// Length of a campaign report: first ignition to last cut-off, s.
fn report_length_s(r: &CampaignReport) -> Result<f64> {
    match (r.burns.first(), r.burns.last()) {
        (Some(a), Some(b)) => Ok(seconds_between(
            crate::time::parse_epoch(&a.start_utc)?,
            crate::time::parse_epoch(&b.end_utc)?,
        )),
        _ => Ok(0.0),
    }
}

/// One start of a multi-start run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartSummary {
    /// Offset added to every burn of the seed, orbits.
    pub offset_orbits: f64,
    /// How it ended.
    pub status: String,
    /// Fuel, kg.
    pub fuel_kg: f64,
    /// Largest violation at its end.
    pub max_violation: f64,
    /// Iterations.
    pub iterations: usize,
    /// Whether it is the one kept.
    pub kept: bool,
}

/// Runs [`optimize`] from the seed moved by each of `config.multi_start_offsets_orbits`
/// and keeps the converged run of least fuel (else the least violated one).
pub fn optimize_multistart(setup: &Setup, seed: &Plan) -> Result<(Optimized, Vec<StartSummary>)> {
    let mut best: Option<(usize, Optimized)> = None;
    let mut starts = Vec::new();
    let key = |o: &Optimized| {
        let converged = matches!(o.status, ScpStatus::Converged);
        (
            !converged,
            if converged {
                o.run.total_fuel_kg
            } else {
                o.outcome.max_violation
            },
        )
    };
    let offsets = &setup.config.multi_start_offsets_orbits;
    setup.observer.emit(&progress::Event::Starts {
        count: offsets.len(),
    });
    for (i, &shift) in offsets.iter().enumerate() {
        setup.observer.emit(&progress::Event::Start {
            index: i,
            offset_orbits: shift,
        });
        let start = seed::perturbed(seed, shift, 1.0);
        let o = optimize(setup, &start)?;
        starts.push(StartSummary {
            offset_orbits: shift,
            status: status_name(&o.status).into(),
            fuel_kg: o.run.total_fuel_kg,
            max_violation: o.outcome.max_violation,
            iterations: o.outcome.iterations.len(),
            kept: false,
        });
        let better = best.as_ref().is_none_or(|(_, b)| key(&o) < key(b));
        if better {
            best = Some((i, o));
        }
    }
    let (i, mut o) = best.ok_or_else(|| {
        ApsisError::invalid("optimizer", "multi_start_offsets_orbits", "[]", "no start")
    })?;
    starts[i].kept = true;
    if starts.len() < 2 {
        return Ok((o, starts));
    }
    o.statement = format!(
        "{} (best of {} starts: {})",
        o.statement,
        starts.len(),
        starts
            .iter()
            .map(|s| format!(
                "{:+.3} orbit -> {} {:.4} kg",
                s.offset_orbits, s.status, s.fuel_kg
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok((o, starts))
}

/// `apsis optimize FILE`: optimize the campaign of `problem` and write the products into
/// `out_dir` (see [`output::write_products`]).
pub fn run_optimize(problem: &Problem, out_dir: &Path) -> Result<OptimizeReport> {
    run_optimize_observed(problem, out_dir, progress::Observer::default())
}

/// [`run_optimize`], telling `observer` of the starts, iterations and phases.
pub fn run_optimize_observed(
    problem: &Problem,
    out_dir: &Path,
    observer: progress::Observer,
) -> Result<OptimizeReport> {
    let clock = Instant::now();
    let mut setup = setup(problem)?;
    setup.observer = observer;
    let seed = setup.seed()?;
    let (opt, starts) = optimize_multistart(&setup, &seed)?;
    setup.observer.emit(&progress::Event::Phase(
        "checking the plan with the full model and the hand design".into(),
    ));
    let mut report = report(&setup, &opt, clock)?;
    report.starts = starts;
    setup
        .observer
        .emit(&progress::Event::Phase("writing the products".into()));
    output::write_products(&setup, &opt, &report, out_dir)?;
    Ok(report)
}

/// Builds the report of an optimization (evaluate document, baseline, bound).
pub fn report(setup: &Setup, opt: &Optimized, clock: Instant) -> Result<OptimizeReport> {
    let (evaluation, _) = output::evaluate_plan(setup, &opt.plan, &opt.eol)?;
    // A hand design that cannot be evaluated is reported beside the optimum, never in
    // place of it.
    let (hand, baseline_error) = match hand_design(setup) {
        Ok(h) => (h, None),
        Err(e) => (None, Some(e.to_string())),
    };
    let model = &setup.model;
    // The start orbit as every other orbit is read: measured over the two orbits after it.
    let start = crate::orbit_measure::measure(&model.propagator, &model.initial)?
        .orbit
        .apsides();
    let target = MeanApsides {
        perigee_alt_km: model.target.perigee_alt_km,
        apogee_alt_km: model.target.apogee_alt_km,
    };
    let steps: Vec<MeanApsides> = setup
        .campaign
        .as_ref()
        .map(|c| {
            c.burns
                .iter()
                .filter(|b| {
                    b.perigee_alt_km.is_some()
                        && b.apogee_alt_km.is_some()
                        && b.duration_s.is_none()
                })
                .map(|b| MeanApsides {
                    perigee_alt_km: b.perigee_alt_km.unwrap_or_default(),
                    apogee_alt_km: b.apogee_alt_km.unwrap_or_default(),
                })
                .collect()
        })
        .unwrap_or_default();
    let lower = bound::lower_bound(
        model,
        &start,
        &target,
        &opt.run.burns,
        (!steps.is_empty()).then_some(steps.as_slice()),
        bound::full_model_impulsive(model, &model.target)?,
        &setup.jacobi_field(),
        setup.srp(),
    )?;
    let (baseline, comparison) = match &hand {
        None => (None, None),
        Some(h) => {
            let length = report_length_s(h)?;
            let equal = if setup.config.compare_at_equal_orbit
                && matches!(opt.status, ScpStatus::Converged)
            {
                let t = TargetOrbit {
                    perigee_alt_km: h.final_orbit.perigee_alt_km,
                    apogee_alt_km: h.final_orbit.apogee_alt_km,
                    tolerance_km: model.target.tolerance_km,
                };
                let mut s = setup.with_target(t);
                s.config.polish = false;
                s.config.verify_iterates = false;
                s.config.compare_at_equal_orbit = false;
                match optimize(&s, &opt.scp_plan) {
                    Ok(o) => Some((o.run.total_fuel_kg, status_name(&o.status).to_string())),
                    Err(e) => Some((f64::NAN, format!("failed: {e}"))),
                }
            } else {
                None
            };
            let b = Baseline {
                total_fuel_kg: h.total_fuel_kg,
                total_delta_v_ms: h.total_delta_v_ms,
                margin_kg: h.eol.as_ref().map(|e| e.margin_kg),
                campaign_length_s: length,
                final_perigee_alt_km: h.final_orbit.perigee_alt_km,
                final_apogee_alt_km: h.final_orbit.apogee_alt_km,
                optimized_fuel_at_equal_orbit_kg: equal
                    .as_ref()
                    .map(|e| e.0)
                    .filter(|f| f.is_finite()),
                equal_orbit_status: equal.map(|e| e.1),
            };
            let c = Comparison {
                fuel_difference_kg: opt.run.total_fuel_kg - h.total_fuel_kg,
                fuel_difference_equal_orbit_kg: b
                    .optimized_fuel_at_equal_orbit_kg
                    .map(|f| f - h.total_fuel_kg),
                delta_v_difference_ms: opt.run.total_delta_v_ms - h.total_delta_v_ms,
                margin_difference_kg: b.margin_kg.map(|m| opt.eol.margin_kg - m),
                campaign_length_difference_s: opt.run.campaign_length_s - length,
            };
            (Some(b), Some(c))
        }
    };
    let (status, statement) = final_status(opt, &evaluation);
    Ok(OptimizeReport {
        exit_code: if status == "converged" { 0 } else { 1 },
        status,
        statement,
        baseline_error,
        verified: opt.outcome.verified,
        template: setup.template.source.clone(),
        target: model.target,
        plan: plan_rows(&opt.plan, &opt.run),
        iterations: opt.iterations.clone(),
        baseline,
        comparison,
        excess_over_bound: opt.run.total_fuel_kg / lower.bound_fuel_kg - 1.0,
        lower_bound_fuel_kg: lower.bound_fuel_kg,
        lower_bound: lower,
        polish: opt.polish.clone(),
        polish_kept: opt.polish_kept,
        reserve_model: format!(
            "{}; verified with the full EOL model (targeted finite burns)",
            ImpulsiveDeorbit {
                system: model.system.clone(),
                dry_mass_kg: model.dry_mass_kg,
                perigee_steps_km: setup.eol.perigee_steps_km.clone(),
                bias_kg: opt.surrogate_bias_kg,
            }
            .name()
        ),
        surrogate_passes: opt.passes,
        starts: Vec::new(),
        timing: Timing {
            wall_time_s: clock.elapsed().as_secs_f64(),
            optimize_time_s: opt.wall_time_s,
            solver_time_s: opt.outcome.solve_time_s,
            evaluations: opt.n_evaluations,
            segments_propagated: opt.segments.0,
            segments_reused: opt.segments.1,
        },
        evaluation,
    })
}
