//! Data products of `apsis optimize` and their re-verification from the files alone.
//!
//! Written into the output folder by [`write_data`]:
//!
//! | file | what |
//! |---|---|
//! | `optimize.json` | the [`super::OptimizeReport`]: evaluate document + status, log, baseline, bound |
//! | `iterations.json` | the iteration log, every iterate's verification |
//! | `plan.json` | the plan (slots and variables): enough to re-simulate it |
//! | `burnN.thf` | GMAT thrust history of burn N (1 s samples, EME2000) |
//!
//! The rendered products (`optimize.md`, `iterations.md`, the evaluate document of the
//! plan, `convergence.svg`) are written by [`crate::report::optimize::write_products`]
//! from the [`super::OptimizeReport`].
//!
//! [`verify_products`] reads `plan.json` and the thrust-history files back and re-simulates
//! the campaign from them, both from the plan (the propulsion model) and by replaying the
//! recorded thrust and mass flow, and checks every constraint on both.

use std::path::Path;
use std::sync::Arc;

use hifitime::{Duration, Epoch};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::plan::{seconds_between, Plan};
use super::problem::TargetOrbit;
use super::{OptimizeReport, Optimized, Setup};
use crate::apsides::ApsisSummary;
use crate::campaign::report::{
    BandViolation, BurnReport, CampaignReport, ConstraintViolation, HistoryPoint,
};
use crate::elements::mean::mean_elements;
use crate::eol::EolReport;
use crate::files::atomic::write_atomic_str;
use crate::formats::thrust_history::{
    Interpolation, ThrustDataModel, ThrustHistory, ThrustSample, ThrustSegment,
};
use crate::orbit_measure::MeanApsides;
use crate::propagate::{BurnExecution, ScheduledBurn, ThrustSample as SourceSample, ThrustSource};
use crate::schema::campaign::ApsisDefinition;
use crate::schema::campaign::{burn_apsis, burn_type_code, controlled_apsis};
use crate::schema::problem::Problem;
use crate::{ApsisError, Result, SpacecraftState};

/// End of the final coast after the last cut-off (the campaign's rule).
fn final_epoch(setup: &Setup, last_cutoff: Epoch) -> Epoch {
    last_cutoff + Duration::from_seconds(setup.model.final_coast_s)
}

/// The campaign evaluate document of a plan: one continuous propagation with thrust
/// sampling and the perigee/apogee history, the burns in Table 2 columns, band and other
/// constraint checks, and the end of life `eol` (full model) of that plan.
pub fn evaluate_plan(
    setup: &Setup,
    plan: &Plan,
    eol: &EolReport,
) -> Result<(CampaignReport, Vec<ThrustHistory>)> {
    let clock = std::time::Instant::now();
    let model = &setup.model;
    let prop = &setup.output_propagator;
    let initial = model.initial;
    let t0 = initial.epoch;
    let history_step = setup.campaign.as_ref().map_or(300.0, |c| c.history_step_s);
    let schedules = model.scheduled_burns(plan);
    let last_cutoff = (0..plan.len()).map(|k| plan.cutoff(k)).max().unwrap_or(t0);
    let end = final_epoch(setup, last_cutoff);
    let replay = prop.propagate(&initial, end, &schedules, Some(history_step))?;
    let (burns, histories, state) = fly_burns(setup, plan, &replay.burns)?;
    let final_state = crate::orbit_measure::coast(prop, &state, end)?;
    let replay_difference_m =
        1e3 * (replay.final_state.position_km - final_state.position_km).norm();
    let cutoffs: Vec<Epoch> = (0..plan.len()).map(|k| plan.cutoff(k)).collect();
    let history = history_points(&replay.samples, t0, &cutoffs)?;
    let m_init = mean_elements(&initial.position_km, &initial.velocity_kms)?;
    let m_final = crate::orbit_measure::measured_mean_elements(prop, &final_state)?;
    let band = setup
        .config
        .band
        .or(setup.campaign.as_ref().map(|c| c.band))
        .unwrap_or_default();
    let band_violations = band_check(&band, &burns, t0, &m_init);
    let fin = MeanApsides {
        perigee_alt_km: m_final.perigee_altitude_km(),
        apogee_alt_km: m_final.apogee_altitude_km(),
    };
    let mut violations = target_violations(&model.target, &fin);
    violations.extend(checkout_violations(plan));
    violations.extend(reserve_violation(eol));
    let fuel_remaining_kg = final_state.mass_kg - model.dry_mass_kg;
    let total_fuel_kg = burns.iter().map(|b| b.fuel_kg).sum();
    let total_delta_v_m_s = burns.iter().map(|b| b.delta_v_m_s).sum();
    let total_burn_duration_s = burns.iter().map(|b| b.duration_s).sum();
    let summary = |s: &SpacecraftState, m: &crate::elements::mean::MeanElements| {
        crate::apsides::orbit_summary(s, m)
    };
    let report = CampaignReport {
        name: setup.problem.name.clone(),
        problem_file: setup.problem.source_path.display().to_string(),
        force_models: prop.dynamics.names(),
        propulsion: crate::campaign::propulsion_summary(
            &crate::schema::problem::propulsion_config(&setup.problem)?,
        ),
        assumptions: assumptions(model.dry_mass_kg, end),
        initial_orbit: summary(&initial, &m_init),
        burns,
        total_fuel_kg,
        total_delta_v_m_s,
        total_burn_duration_s,
        fuel_remaining_kg,
        tank_pressure_final_kpa: model
            .system
            .performance(fuel_remaining_kg.max(0.0))?
            .pressure_kpa,
        final_orbit: summary(&final_state, &m_final),
        replay_difference_m,
        band,
        band_violations,
        constraint_violations: violations,
        warnings: Vec::new(),
        eol: Some(eol.clone()),
        history,
        wall_time_s: clock.elapsed().as_secs_f64(),
    };
    Ok((report, histories))
}

/// The burns flown one by one from the initial state (as the loop flies them) for the
/// pre/post orbits and the chain check, with the thrust histories of the continuous
/// replay's `executions` (one per burn of positive duration); also the state after the
/// last burn.
fn fly_burns(
    setup: &Setup,
    plan: &Plan,
    executions: &[BurnExecution],
) -> Result<(Vec<BurnReport>, Vec<ThrustHistory>, SpacecraftState)> {
    // Burn by burn (as the loop flies them) for the pre/post orbits and the chain check.
    let mut state = setup.model.initial;
    let mut burns = Vec::new();
    let mut histories = Vec::new();
    let mut executions = executions.iter();
    for k in 0..plan.len() {
        let flown = fly_burn(setup, plan, k, &state)?;
        let ex = if plan.durations_s[k] > 0.0 {
            executions.next()
        } else {
            None
        };
        let thf = thrust_history_file(plan, k, ex, &mut histories)?;
        burns.push(burn_report(setup, plan, k, &state, &flown, ex, thf)?);
        state = flown.after;
    }
    Ok((burns, histories, state))
}

/// One burn flown from the state before it: its centre, the mean orbit there before the
/// burn, the state at cut-off and the measured mean orbit after it.
struct FlownBurn {
    centre: Epoch,
    pre: crate::elements::mean::MeanElements,
    after: SpacecraftState,
    post: crate::elements::mean::MeanElements,
}

/// Flies burn `k` of `plan` from `state` (the state before it).
fn fly_burn(setup: &Setup, plan: &Plan, k: usize, state: &SpacecraftState) -> Result<FlownBurn> {
    let prop = &setup.output_propagator;
    let centre = plan.centre(k);
    let at_centre = crate::orbit_measure::coast(prop, state, centre.max(state.epoch))?;
    let pre = mean_elements(&at_centre.position_km, &at_centre.velocity_kms)?;
    let after = setup.model.simulate_from(plan, k, state)?;
    let post = crate::orbit_measure::measured_mean_elements(prop, &after)?;
    Ok(FlownBurn {
        centre,
        pre,
        after,
        post,
    })
}

/// The GMAT thrust history of burn `k` from its execution's samples (at least two),
/// pushed onto `histories`; its file name, `burnN.thf`.
fn thrust_history_file(
    plan: &Plan,
    k: usize,
    ex: Option<&BurnExecution>,
    histories: &mut Vec<ThrustHistory>,
) -> Result<Option<String>> {
    let Some(e) = ex else {
        return Ok(None);
    };
    let samples: Vec<ThrustSample> = e
        .thrust_samples
        .iter()
        .map(|(t, v, mdot)| ThrustSample {
            epoch: plan.ignition(k) + Duration::from_seconds(*t),
            vector: *v,
            mass_flow_kg_s: *mdot,
        })
        .collect();
    if samples.len() < 2 {
        return Ok(None);
    }
    let seg = ThrustSegment::from_samples(
        &format!("Burn{}", k + 1),
        ThrustDataModel::ThrustAndMassRate,
        Interpolation::Linear,
        &samples,
    )?;
    histories.push(ThrustHistory {
        segments: vec![seg],
    });
    Ok(Some(format!("burn{}.thf", k + 1)))
}

/// Burn `k`'s row of the evaluate document (Table 2 columns), from the state before it,
/// its flight and its execution in the continuous replay.
fn burn_report(
    setup: &Setup,
    plan: &Plan,
    k: usize,
    state: &SpacecraftState,
    flown: &FlownBurn,
    ex: Option<&BurnExecution>,
    thf: Option<String>,
) -> Result<BurnReport> {
    let model = &setup.model;
    let t0 = model.initial.epoch;
    let slot = &plan.slots[k];
    let (centre, pre, after, post) = (flown.centre, &flown.pre, &flown.after, &flown.post);
    let d = plan.durations_s[k];
    let (fuel, dv, thrust) = ex.map_or((0.0, 0.0, 0.0), |e| {
        (e.fuel_used_kg, e.delta_v_m_s, e.mean_thrust_per_jet_n)
    });
    let pressure = |m: f64| {
        model
            .system
            .performance((m - model.dry_mass_kg).max(0.0))
            .map(|p| p.pressure_kpa)
    };
    let spec = setup.campaign.as_ref().and_then(|c| c.burns.get(k));
    let apsis = burn_apsis(slot.burn_type);
    Ok(BurnReport {
        index: k + 1,
        name: slot.name.clone(),
        burn_type: burn_type_code(slot.burn_type).into(),
        start_utc: crate::time::format_iso_utc(plan.ignition(k)),
        centre_utc: crate::time::format_iso_utc(centre),
        centre_elapsed_days: seconds_between(t0, centre) / 86400.0,
        end_utc: crate::time::format_iso_utc(plan.cutoff(k)),
        duration_s: d,
        fuel_kg: fuel,
        delta_v_m_s: dv,
        mean_thrust_per_jet_n: thrust,
        post_perigee_alt_km: post.perigee_altitude_km(),
        post_apogee_alt_km: post.apogee_altitude_km(),
        pre_perigee_alt_km: pre.perigee_altitude_km(),
        pre_apogee_alt_km: pre.apogee_altitude_km(),
        controlled: if slot.calibration {
            "duration".into()
        } else {
            controlled_apsis(slot.burn_type).name().into()
        },
        goal_alt_km: None,
        targeted: format!(
            "optimized: centre {:+.4} orbit ({:+.1} s) from the seed's mean {}, revolution {}",
            plan.offsets_orbits[k],
            plan.offsets_orbits[k] * slot.period_s,
            apsis.name(),
            slot.revolution
        ),
        expected_other_alt_km: None,
        tank_pressure_start_kpa: pressure(state.mass_kg)?,
        tank_pressure_end_kpa: pressure(after.mass_kg)?,
        fuel_remaining_kg: after.mass_kg - model.dry_mass_kg,
        mass_after_kg: after.mass_kg,
        impulsive_delta_v_m_s: None,
        status: "optimized".into(),
        iterations: 0,
        apsis: Some(ApsisSummary {
            definition: ApsisDefinition::Mean,
            apsis,
            defined: true,
            mean_ecc: pre.ecc,
            mean_argp_deg: pre.argp_rad.to_degrees(),
            iterations: 0,
        }),
        post_burn: Some(crate::campaign::report::PostBurnOrbit::new(after, post)?),
        reference: spec.and_then(|s| s.reference),
        thrust_history_file: thf,
    })
}

/// The mean perigee/apogee history of the continuous replay's `samples`, with the number
/// of burns cut off by each sample.
fn history_points(
    samples: &[SpacecraftState],
    t0: Epoch,
    cutoffs: &[Epoch],
) -> Result<Vec<HistoryPoint>> {
    let mut history = Vec::with_capacity(samples.len());
    for s in samples {
        let m = mean_elements(&s.position_km, &s.velocity_kms)?;
        history.push(HistoryPoint {
            elapsed_days: seconds_between(t0, s.epoch) / 86400.0,
            perigee_alt_km: m.perigee_altitude_km(),
            apogee_alt_km: m.apogee_altitude_km(),
            burns_done: cutoffs.iter().filter(|c| **c <= s.epoch).count(),
        });
    }
    Ok(history)
}

/// The final mean orbit `fin` against the target, each apsis beyond its tolerance.
fn target_violations(t: &TargetOrbit, fin: &MeanApsides) -> Vec<ConstraintViolation> {
    let mut violations = Vec::new();
    for (name, got, want) in [
        ("final mean perigee", fin.perigee_alt_km, t.perigee_alt_km),
        ("final mean apogee", fin.apogee_alt_km, t.apogee_alt_km),
    ] {
        // The engine meets the target to its feasibility tolerance; allow that on top.
        if (got - want).abs() > t.tolerance_km + 1e-6 {
            violations.push(ConstraintViolation {
                burn: None,
                burn_name: "campaign".into(),
                constraint: "target".into(),
                message: format!("{name} altitude {got:.4} km misses the {want:.3} km target by {:.4} km (tolerance {} km)", got - want, t.tolerance_km),
            });
        }
    }
    violations
}

/// Burns igniting sooner after the previous cut-off than its wait.
fn checkout_violations(plan: &Plan) -> Vec<ConstraintViolation> {
    let mut violations = Vec::new();
    for k in 1..plan.len() {
        let gap = seconds_between(plan.cutoff(k - 1), plan.ignition(k));
        let wait_s = plan.slots[k - 1].wait_after_s;
        if gap < wait_s - 1e-3 {
            violations.push(ConstraintViolation {
                burn: Some(k + 1),
                burn_name: plan.slots[k].name.clone(),
                constraint: "checkout interval".into(),
                message: format!(
                    "ignites {gap:.3} s after the previous cut-off, less than {wait_s} s"
                ),
            });
        }
    }
    violations
}

/// The end-of-life reserve, when not met: the deorbit not flown as designed, or the
/// margin below the required reserve.
fn reserve_violation(eol: &EolReport) -> Option<ConstraintViolation> {
    if eol.reserve_met {
        return None;
    }
    Some(ConstraintViolation {
        burn: None,
        burn_name: "campaign".into(),
        constraint: "end-of-life reserve".into(),
        message: if eol.margin_kg >= eol.required_reserve_kg {
            format!(
                "the deorbit sequence could not be flown as designed ({}); its estimated margin is {:.3} kg",
                eol.assumptions.last().cloned().unwrap_or_default(),
                eol.margin_kg
            )
        } else {
            format!(
                "margin {:.3} kg after a {:.3} kg deorbit is below the required {:.3} kg",
                eol.margin_kg, eol.deorbit_fuel_kg, eol.required_reserve_kg
            )
        },
    })
}

/// The document's assumptions: how the plan was made and replayed, the final epoch `end`
/// of the mean orbit, the altitude convention and the dry mass.
fn assumptions(dry_mass_kg: f64, end: Epoch) -> Vec<String> {
    vec![
        "Plan optimized by sequential convex programming (apsis::optimize); burns at fixed epochs and durations, no targeting in the replay.".into(),
        format!("Final orbit: Brouwer-Lyddane mean at {} (the last cut-off plus the campaign's final coast).", crate::time::format_iso_utc(end)),
        format!("Altitudes are Brouwer-Lyddane mean, above the equatorial radius {} km.", crate::constants::R_EARTH_KM),
        format!("Dry mass {:.2} kg.", dry_mass_kg),
    ]
}

/// Post-burn and coast orbits against the band.
fn band_check(
    band: &crate::schema::campaign::BandConfig,
    burns: &[BurnReport],
    t0: Epoch,
    m_init: &crate::elements::mean::MeanElements,
) -> Vec<BandViolation> {
    let mut out = Vec::new();
    let mut check =
        |burn: Option<usize>, name: String, epoch: String, perigee: f64, apogee: f64| {
            if perigee < band.min_alt_km {
                out.push(BandViolation {
                    burn,
                    burn_name: name.clone(),
                    constraint: "band minimum".into(),
                    phase: "post-burn orbit".into(),
                    epoch_utc: epoch.clone(),
                    altitude_km: perigee,
                    limit_km: band.min_alt_km,
                });
            }
            if apogee > band.max_alt_km {
                out.push(BandViolation {
                    burn,
                    burn_name: name,
                    constraint: "band maximum".into(),
                    phase: "post-burn orbit".into(),
                    epoch_utc: epoch,
                    altitude_km: apogee,
                    limit_km: band.max_alt_km,
                });
            }
        };
    check(
        None,
        "initial orbit".into(),
        crate::time::format_iso_utc(t0),
        m_init.perigee_altitude_km(),
        m_init.apogee_altitude_km(),
    );
    for b in burns {
        check(
            Some(b.index),
            b.name.clone(),
            b.end_utc.clone(),
            b.post_perigee_alt_km,
            b.post_apogee_alt_km,
        );
    }
    out
}

/// `v` as pretty JSON; a failure names `what`.
pub(crate) fn to_json<T: Serialize>(what: &str, v: &T) -> Result<String> {
    serde_json::to_string_pretty(v).map_err(|e| ApsisError::Model {
        model: what.into(),
        reason: e.to_string(),
    })
}

/// Writes the data products (module table: the thrust histories, `optimize.json`,
/// `iterations.json`, `plan.json`) into `out_dir`; the rendered ones are
/// [`crate::report::optimize::write_products`]'s.
pub fn write_data(
    setup: &Setup,
    opt: &Optimized,
    report: &OptimizeReport,
    out_dir: &Path,
) -> Result<()> {
    std::fs::create_dir_all(out_dir).map_err(|e| ApsisError::io(out_dir, e))?;
    let (_, histories) = evaluate_plan(setup, &opt.plan, &opt.eol)?;
    for (h, b) in histories.iter().zip(
        report
            .evaluation
            .burns
            .iter()
            .filter(|b| b.thrust_history_file.is_some()),
    ) {
        if let Some(f) = &b.thrust_history_file {
            h.write(&out_dir.join(f))?;
        }
    }
    write_atomic_str(
        &out_dir.join("optimize.json"),
        &to_json("optimize report", report)?,
    )?;
    write_atomic_str(
        &out_dir.join("iterations.json"),
        &to_json("iteration log", &report.iterations)?,
    )?;
    write_atomic_str(&out_dir.join("plan.json"), &to_json("plan", &opt.plan)?)?;
    Ok(())
}

/// A thrust-history segment replayed as a thrust source: the recorded EME2000 thrust and
/// mass flow, linearly interpolated (what GMAT does with the file).
#[derive(Debug, Clone)]
struct Replay {
    segment: ThrustSegment,
}

impl ThrustSource for Replay {
    fn thrust(&self, epoch: Epoch, state: &SpacecraftState) -> Result<SourceSample> {
        let (f_n, mdot) = self
            .segment
            .value_at(epoch)?
            .unwrap_or((Vector3::zeros(), 0.0));
        Ok(SourceSample {
            // N / kg = m/s^2; 1e-3 to km/s^2.
            acceleration_kms2: f_n * (1e-3 / state.mass_kg),
            mass_flow_kg_s: mdot,
            thrust_per_jet_n: 0.0,
        })
    }
}

/// One re-simulation of the products.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProductRun {
    /// Fuel, kg.
    pub fuel_kg: f64,
    /// Final mean apsides.
    pub final_orbit: MeanApsides,
    /// Post-burn mean apsides.
    pub post_burn: Vec<MeanApsides>,
    /// Violated constraints: (name, miss, unit).
    pub violations: Vec<(String, f64, String)>,
}

/// [`verify_products`]'s answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProductCheck {
    /// From `plan.json` with the propulsion model.
    pub from_plan: ProductRun,
    /// Replaying the `burnN.thf` files.
    pub from_thrust_files: ProductRun,
    /// Full EOL margin of the plan's final state, kg.
    pub eol_margin_kg: f64,
    /// Required reserve, kg.
    pub reserve_kg: f64,
}

fn check_run(
    setup: &Setup,
    fuel_kg: f64,
    final_state: &SpacecraftState,
    post: Vec<MeanApsides>,
    plan: &Plan,
) -> Result<ProductRun> {
    let model = &setup.model;
    let fin = model.final_orbit_after(final_state)?.apsides();
    let mut violations = Vec::new();
    let t = &model.target;
    // The loop's feasibility tolerance (0.4 of the target tolerance, [`Scaling`]) on top of
    // the target tolerance.
    let slack = setup.scp.tol_feasibility * model.scaling.alt_unit_km;
    for (name, got, want) in [
        (
            "final mean perigee altitude",
            fin.perigee_alt_km,
            t.perigee_alt_km,
        ),
        (
            "final mean apogee altitude",
            fin.apogee_alt_km,
            t.apogee_alt_km,
        ),
    ] {
        if (got - want).abs() > t.tolerance_km + slack {
            violations.push((name.to_string(), (got - want).abs(), "km".to_string()));
        }
    }
    for (k, a) in post.iter().enumerate() {
        if a.perigee_alt_km < model.band.min_alt_km - slack {
            violations.push((
                format!("{} band minimum", plan.slots[k].name),
                model.band.min_alt_km - a.perigee_alt_km,
                "km".into(),
            ));
        }
        if a.apogee_alt_km > model.band.max_alt_km + slack {
            violations.push((
                format!("{} band maximum", plan.slots[k].name),
                a.apogee_alt_km - model.band.max_alt_km,
                "km".into(),
            ));
        }
    }
    for k in 1..plan.len() {
        let gap = seconds_between(plan.cutoff(k - 1), plan.ignition(k));
        let wait_s = plan.slots[k - 1].wait_after_s;
        if gap < wait_s - 1e-3 {
            violations.push((
                format!("{} spacing", plan.slots[k].name),
                wait_s - gap,
                "s".into(),
            ));
        }
    }
    if let Some(last) = (0..plan.len()).last() {
        let over = seconds_between(model.window_end, plan.cutoff(last));
        if over > 1e-3 {
            violations.push(("campaign window".into(), over, "s".into()));
        }
    }
    Ok(ProductRun {
        fuel_kg,
        final_orbit: fin,
        post_burn: post,
        violations,
    })
}

/// Re-simulates the campaign from the products in `out_dir` alone (module docs).
pub fn verify_products(problem: &Problem, out_dir: &Path) -> Result<ProductCheck> {
    let setup = super::setup(problem)?;
    let model = &setup.model;
    let path = out_dir.join("plan.json");
    let text = std::fs::read_to_string(&path).map_err(|e| ApsisError::io(&path, e))?;
    let plan: Plan = serde_json::from_str(&text)
        .map_err(|e| ApsisError::parse(&path, e.line(), e.to_string()))?;
    // From the plan.
    let run = model.simulate(&plan)?;
    let end = super::run::end_state(model, &run);
    let post: Vec<MeanApsides> = run
        .burns
        .iter()
        .map(|b| MeanApsides {
            perigee_alt_km: b.perigee_alt_km,
            apogee_alt_km: b.apogee_alt_km,
        })
        .collect();
    let mut from_plan = check_run(&setup, run.total_fuel_kg, &end, post, &plan)?;
    let eol = setup.full_eol(&end)?;
    if eol.margin_kg < model.reserve.reserve_kg - 1e-6 {
        from_plan.violations.push((
            "end-of-life reserve".into(),
            model.reserve.reserve_kg - eol.margin_kg,
            "kg".into(),
        ));
    }
    // From the thrust-history files, burn by burn.
    let mut state = model.initial;
    let mut post = Vec::new();
    for k in 0..plan.len() {
        if plan.durations_s[k] <= 0.0 {
            state = crate::orbit_measure::coast(&model.propagator, &state, plan.cutoff(k))?;
            post.push(MeanApsides::point(&state)?);
            continue;
        }
        let f = out_dir.join(format!("burn{}.thf", k + 1));
        let history = ThrustHistory::read(&f)?;
        let segment = history
            .segments
            .into_iter()
            .next()
            .ok_or_else(|| ApsisError::parse(&f, 0, "no thrust segment"))?;
        let start = segment.start_epoch;
        let duration_s = (segment.end_epoch() - start).to_seconds();
        let burn = ScheduledBurn {
            start,
            duration_s,
            source: Arc::new(Replay { segment }),
        };
        let cutoff = start + Duration::from_seconds(duration_s);
        state = model
            .propagator
            .propagate(&state, cutoff, &[burn], None)?
            .final_state;
        post.push(MeanApsides::point(&state)?);
    }
    let from_files = check_run(
        &setup,
        model.initial.mass_kg - state.mass_kg,
        &state,
        post,
        &plan,
    )?;
    Ok(ProductCheck {
        from_plan,
        from_thrust_files: from_files,
        eol_margin_kg: eol.margin_kg,
        reserve_kg: model.reserve.reserve_kg,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 500 x 500 km target with 0.1 km tolerance: a perigee 0.05 km high is within it, an
    /// apogee 0.2 km low is not (miss -0.2 km by hand); a miss of exactly the tolerance
    /// passes.
    #[test]
    fn the_target_check_flags_only_the_apsis_beyond_its_tolerance() {
        let t = TargetOrbit {
            perigee_alt_km: 500.0,
            apogee_alt_km: 500.0,
            tolerance_km: 0.1,
        };
        let v = target_violations(
            &t,
            &MeanApsides {
                perigee_alt_km: 500.05,
                apogee_alt_km: 499.8,
            },
        );
        assert_eq!(v.len(), 1);
        assert_eq!(v[0].constraint, "target");
        assert!(
            v[0].message.starts_with(
                "final mean apogee altitude 499.8000 km misses the 500.000 km target by -0.2000 km"
            ),
            "{}",
            v[0].message
        );
        let at_tolerance = MeanApsides {
            perigee_alt_km: 500.1,
            apogee_alt_km: 499.9,
        };
        assert!(target_violations(&t, &at_tolerance).is_empty());
    }
}
