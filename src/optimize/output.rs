//! Products of `apsis optimize` and their re-verification from the files alone.
//!
//! Written into the output folder:
//!
//! | file | what |
//! |---|---|
//! | `optimize.json` | the [`super::OptimizeReport`]: evaluate document + status, log, baseline, bound |
//! | `optimize.md` | the same for people: plan in Table 2 columns, comparison, bound, log |
//! | `iterations.json`, `iterations.md` | the iteration log, every iterate's verification |
//! | `plan.json` | the plan (slots and variables): enough to re-simulate it |
//! | `campaign.json`, `campaign.md`, `burns.csv`, `history.csv`, `altitude.svg` | the evaluate document of the plan (perigee/apogee against time with the band) |
//! | `burnN.thf` | GMAT thrust history of burn N (1 s samples, EME2000) |
//! | `convergence.svg` | fuel and largest violation per iteration |
//!
//! [`verify_products`] reads `plan.json` and the thrust-history files back and re-simulates
//! the campaign from them, both from the plan (the propulsion model) and by replaying the
//! recorded thrust and mass flow, and checks every constraint on both.

use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;

use hifitime::{Duration, Epoch};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::plan::{seconds_between, Plan};
use super::{IterationLog, OptimizeReport, Optimized, Setup};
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
use crate::propagate::{ScheduledBurn, ThrustSample as SourceSample, ThrustSource};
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
    // Burn by burn (as the loop flies them) for the pre/post orbits and the chain check.
    let mut state = initial;
    let mut burns = Vec::new();
    let mut histories = Vec::new();
    let mut executions = replay.burns.iter();
    for k in 0..plan.len() {
        let slot = &plan.slots[k];
        let centre = plan.centre(k);
        let at_centre = crate::orbit_measure::coast(prop, &state, centre.max(state.epoch))?;
        let pre = mean_elements(&at_centre.position_km, &at_centre.velocity_kms)?;
        let after = model.simulate_from(plan, k, &state)?;
        let post = crate::orbit_measure::measured_mean_elements(prop, &after)?;
        let d = plan.durations_s[k];
        let ex = if d > 0.0 { executions.next() } else { None };
        let (fuel, dv, thrust) = ex.map_or((0.0, 0.0, 0.0), |e| {
            (e.fuel_used_kg, e.delta_v_ms, e.mean_thrust_per_jet_n)
        });
        let pressure = |m: f64| {
            model
                .system
                .performance((m - model.dry_mass_kg).max(0.0))
                .map(|p| p.pressure_kpa)
        };
        let spec = setup.campaign.as_ref().and_then(|c| c.burns.get(k));
        let thf = if let Some(e) = ex {
            let samples: Vec<ThrustSample> = e
                .thrust_samples
                .iter()
                .map(|(t, v, mdot)| ThrustSample {
                    epoch: plan.ignition(k) + Duration::from_seconds(*t),
                    vector: *v,
                    mass_flow_kg_s: *mdot,
                })
                .collect();
            if samples.len() >= 2 {
                let seg = ThrustSegment::from_samples(
                    &format!("Burn{}", k + 1),
                    ThrustDataModel::ThrustAndMassRate,
                    Interpolation::Linear,
                    &samples,
                )?;
                histories.push(ThrustHistory {
                    segments: vec![seg],
                });
                Some(format!("burn{}.thf", k + 1))
            } else {
                None
            }
        } else {
            None
        };
        let apsis = burn_apsis(slot.burn_type);
        burns.push(BurnReport {
            index: k + 1,
            name: slot.name.clone(),
            burn_type: burn_type_code(slot.burn_type).into(),
            start_utc: crate::time::format_iso_utc(plan.ignition(k)),
            centre_utc: crate::time::format_iso_utc(centre),
            centre_elapsed_days: seconds_between(t0, centre) / 86400.0,
            end_utc: crate::time::format_iso_utc(plan.cutoff(k)),
            duration_s: d,
            fuel_kg: fuel,
            delta_v_ms: dv,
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
            impulsive_delta_v_ms: None,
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
            post_burn: Some(crate::campaign::report::PostBurnOrbit::new(&after, &post)?),
            reference: spec.and_then(|s| s.reference),
            thrust_history_file: thf,
        });
        state = after;
    }
    let final_state = crate::orbit_measure::coast(prop, &state, end)?;
    let replay_difference_m =
        1e3 * (replay.final_state.position_km - final_state.position_km).norm();
    let cutoffs: Vec<Epoch> = (0..plan.len()).map(|k| plan.cutoff(k)).collect();
    let mut history = Vec::with_capacity(replay.samples.len());
    for s in &replay.samples {
        let m = mean_elements(&s.position_km, &s.velocity_kms)?;
        history.push(HistoryPoint {
            elapsed_days: seconds_between(t0, s.epoch) / 86400.0,
            perigee_alt_km: m.perigee_altitude_km(),
            apogee_alt_km: m.apogee_altitude_km(),
            burns_done: cutoffs.iter().filter(|c| **c <= s.epoch).count(),
        });
    }
    let m_init = mean_elements(&initial.position_km, &initial.velocity_kms)?;
    let m_final = crate::orbit_measure::measured_mean_elements(prop, &final_state)?;
    let band = setup
        .config
        .band
        .or(setup.campaign.as_ref().map(|c| c.band))
        .unwrap_or_default();
    let band_violations = band_check(&band, &burns, t0, &m_init);
    let mut violations = Vec::new();
    let fin = MeanApsides {
        perigee_alt_km: m_final.perigee_altitude_km(),
        apogee_alt_km: m_final.apogee_altitude_km(),
    };
    let t = &model.target;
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
    if !eol.reserve_met {
        violations.push(ConstraintViolation {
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
        });
    }
    let fuel_remaining_kg = final_state.mass_kg - model.dry_mass_kg;
    let total_fuel_kg = burns.iter().map(|b| b.fuel_kg).sum();
    let total_delta_v_ms = burns.iter().map(|b| b.delta_v_ms).sum();
    let total_burn_duration_s = burns.iter().map(|b| b.duration_s).sum();
    let summary = |s: &SpacecraftState, m: &crate::elements::mean::MeanElements| {
        crate::apsides::orbit_summary(s, m)
    };
    let report = CampaignReport {
        name: setup.problem.name.clone(),
        problem_file: setup.problem.source_path.display().to_string(),
        force_models: prop.dynamics.names(),
        propulsion: format!("{:?}", crate::schema::problem::propulsion_config(&setup.problem)?.convention),
        assumptions: vec![
            "Plan optimized by sequential convex programming (apsis::optimize); burns at fixed epochs and durations, no targeting in the replay.".into(),
            format!("Final orbit: Brouwer-Lyddane mean at {} (the last cut-off plus the campaign's final coast).", crate::time::format_iso_utc(end)),
            format!("Altitudes are Brouwer-Lyddane mean, above the equatorial radius {} km.", crate::constants::R_EARTH_KM),
            format!("Dry mass {:.2} kg.", model.dry_mass_kg),
        ],
        initial_orbit: summary(&initial, &m_init),
        burns,
        total_fuel_kg,
        total_delta_v_ms,
        total_burn_duration_s,
        fuel_remaining_kg,
        tank_pressure_final_kpa: model.system.performance(fuel_remaining_kg.max(0.0))?.pressure_kpa,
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

fn to_json<T: Serialize>(what: &str, v: &T) -> Result<String> {
    serde_json::to_string_pretty(v).map_err(|e| ApsisError::Model {
        model: what.into(),
        reason: e.to_string(),
    })
}

/// The iteration log as a Markdown table, with the independent re-flight of every
/// verified candidate ([`super::verify::verify_iterate`]): its fuel, the largest
/// difference of a residual from the chain's, the largest state difference at a cut-off
/// and the final-orbit miss.
pub fn iterations_markdown(log: &[IterationLog]) -> String {
    let mut s = String::from(
        "| pass | it | fuel (kg) | max violation | trust radius | accepted | rho | solver | evals | re-flown fuel (kg) | residual diff | state diff (m) | final miss (km) | verified | event |\n|",
    );
    for _ in 0..15 {
        s.push_str("---|");
    }
    s.push('\n');
    for r in log {
        let (vf, vv, vd, miss, ok) = r.verification.as_ref().map_or(
            (
                "--".to_string(),
                "--".to_string(),
                "--".to_string(),
                "--".to_string(),
                "--",
            ),
            |v| {
                (
                    format!("{:.4}", v.fuel_kg),
                    format!("{:.2e}", v.largest_residual_difference),
                    format!("{:.2e}", v.max_state_difference_m),
                    format!("{:.4}", v.final_miss_km),
                    if v.passed { "yes" } else { "FAILED" },
                )
            },
        );
        let _ = writeln!(
            s,
            "| {} | {} | {:.4} | {:.2e} | {:.4} | {} | {} | {} | {} | {vf} | {vv} | {vd} | {miss} | {ok} | {} |",
            // Passes numbered from 1, as on stderr ([`super::progress::iteration_line`]).
            r.pass + 1,
            r.iteration,
            r.fuel_kg,
            r.max_violation,
            r.trust_radius,
            if r.accepted { "yes" } else { "no" },
            rho_cell(r),
            r.solver_status,
            r.n_evaluations,
            r.event.as_deref().unwrap_or("")
        );
    }
    s
}

/// The verification figures of named plans as a Markdown table ([`super::verify`]).
pub fn verification_markdown(plans: &[(&str, &super::Verification)]) -> String {
    let mut s = String::from(
        "| Plan | Passed | Largest state difference (m) | Orbits apart, gated (m) | Least measured perigee (km, UTC) | Greatest measured apogee (km, UTC) | Osculating range (km) | Final orbit (km) | Re-designed duration differences (s) |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    let opt = |x: Option<f64>, t: &Option<String>| {
        x.map_or("--".to_string(), |x| {
            format!("{x:.3} at {}", t.as_deref().unwrap_or(""))
        })
    };
    for (name, v) in plans {
        let dd: Vec<String> = v
            .burn_duration_differences_s
            .iter()
            .map(|d| format!("{d:+.4}"))
            .collect();
        let _ = writeln!(
            s,
            "| {name} | {} | {:.4} | {:.4} | {} | {} | {:.3} to {:.3} | {:.4} x {:.4} | {} |",
            if v.passed {
                "yes".to_string()
            } else {
                format!("NO: {}", v.failure.as_deref().unwrap_or(""))
            },
            v.max_state_difference_m,
            1e3 * v.orbit_difference_km,
            opt(v.min_alt_km, &v.min_alt_utc),
            opt(v.max_alt_km, &v.max_alt_utc),
            v.osculating_min_alt_km,
            v.osculating_max_alt_km,
            v.final_perigee_alt_km,
            v.final_apogee_alt_km,
            dd.join(", ")
        );
    }
    s
}

/// The ratio of the step that decided the iteration: when the plain step was
/// rejected and its second-order correction tried, the correction's (the candidate
/// accepted or rejected last), marked, with the plain step's beside it.
fn rho_cell(r: &IterationLog) -> String {
    match (r.rho, r.rho_corrected) {
        (plain, Some(corrected)) => format!(
            "{corrected:.3} (corrected; plain {})",
            plain.map_or("--".into(), |x| format!("{x:.3}"))
        ),
        (Some(plain), None) => format!("{plain:.3}"),
        (None, None) => "--".into(),
    }
}

/// The optimization's Markdown report without its `## Iterations` section (what
/// stdout prints without `--verbose`; the table stays in the report files).
pub fn without_iterations(markdown: &str) -> String {
    const HEADING: &str = "\n## Iterations\n";
    let Some(start) = markdown.find(HEADING) else {
        return markdown.to_string();
    };
    let body = start + HEADING.len();
    // The section ends at the next heading or at the figures after the table.
    let end = [
        markdown[body..].find("\n## "),
        markdown[body..].find("\n!["),
    ]
    .into_iter()
    .flatten()
    .min()
    .map_or(markdown.len(), |i| body + i + 1);
    format!(
        "{}The iteration log: `--verbose`, or `iterations.md`.\n\n{}",
        &markdown[..start + 1],
        &markdown[end..]
    )
}

/// The Markdown report of an optimization.
pub fn markdown(r: &OptimizeReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Optimized campaign {}\n",
        r.evaluation.name.as_deref().unwrap_or("")
    );
    let _ = writeln!(
        s,
        "{}\n",
        crate::report::document::status_line(&r.status, &r.statement)
    );
    if let Some(e) = &r.baseline_error {
        let _ = writeln!(
            s,
            "The hand design (baseline) could not be evaluated: {e}. The optimized result above stands on its own.\n"
        );
    }
    let _ = writeln!(
        s,
        "Template: {}. Target: {:.3} x {:.3} km mean (tolerance {} km).\n",
        r.template, r.target.perigee_alt_km, r.target.apogee_alt_km, r.target.tolerance_km
    );
    let _ = writeln!(s, "## Plan (paper Table 2 columns, plus epochs)\n");
    let _ = writeln!(s, "| Burn | Type | Post perigee (km) | Post apogee (km) | Duration (s) | Fuel (kg) | Finite dV (m/s) | Mean thrust/jet (N) | Ignition (UTC) | Centre (UTC) | Rev | Offset (orbit) |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for p in &r.plan {
        let _ = writeln!(
            s,
            "| {} | {} | {:.3} | {:.3} | {:.2} | {:.3} | {:.3} | {:.2} | {} | {} | {} | {:+.4} |",
            p.name,
            p.burn_type,
            p.post_perigee_alt_km,
            p.post_apogee_alt_km,
            p.duration_s,
            p.fuel_kg,
            p.delta_v_ms,
            p.mean_thrust_per_jet_n,
            p.ignition_utc,
            p.centre_utc,
            p.revolution,
            p.offset_orbits
        );
    }
    let e = &r.evaluation;
    let _ = writeln!(
        s,
        "\nTotals: fuel {:.4} kg, finite-burn delta-V {:.4} m/s, burn time {:.1} s. Final mean orbit {:.3} x {:.3} km.\n",
        e.total_fuel_kg, e.total_delta_v_ms, e.total_burn_duration_s, e.final_orbit.perigee_alt_km, e.final_orbit.apogee_alt_km
    );
    if let Some(eol) = &e.eol {
        let _ = writeln!(
            s,
            "End of life (full model): deorbit {:.3} kg, margin {:.3} kg against {} kg required.\n",
            eol.deorbit_fuel_kg, eol.margin_kg, eol.required_reserve_kg
        );
    }
    let _ = writeln!(
        s,
        "Reserve in the loop: {} ({} {}).\n",
        r.reserve_model,
        r.surrogate_passes,
        if r.surrogate_passes == 1 {
            "pass"
        } else {
            "passes"
        }
    );
    if let (Some(b), Some(c)) = (&r.baseline, &r.comparison) {
        let _ = writeln!(
            s,
            "## Against the hand design (`apsis evaluate` of the same problem)\n"
        );
        let _ = writeln!(
            s,
            "| | Hand design | Optimized | Difference |\n|---|---|---|---|"
        );
        // Like for like first: the two plans at the same final orbit (issue 23 item
        // 4), then each side's miss of the target, then each at its own orbit.
        if let (Some(f), Some(d)) = (
            b.optimized_fuel_at_equal_orbit_kg,
            c.fuel_difference_equal_orbit_kg,
        ) {
            let _ = writeln!(
                s,
                "| Fuel at an equal final orbit, the hand design's (kg) | {:.4} | {f:.4} | {d:+.4} |",
                b.total_fuel_kg
            );
        }
        let t = &r.target;
        let _ = writeln!(
            s,
            "| Miss of the target {:.3} x {:.3} km, perigee / apogee (km) | {:+.3} / {:+.3} | {:+.3} / {:+.3} | |",
            t.perigee_alt_km,
            t.apogee_alt_km,
            b.final_perigee_alt_km - t.perigee_alt_km,
            b.final_apogee_alt_km - t.apogee_alt_km,
            e.final_orbit.perigee_alt_km - t.perigee_alt_km,
            e.final_orbit.apogee_alt_km - t.apogee_alt_km
        );
        let _ = writeln!(
            s,
            "| Fuel, each at its own final orbit (kg) | {:.4} | {:.4} | {:+.4} |",
            b.total_fuel_kg, e.total_fuel_kg, c.fuel_difference_kg
        );
        let _ = writeln!(
            s,
            "| Finite-burn delta-V (m/s) | {:.4} | {:.4} | {:+.4} |",
            b.total_delta_v_ms, e.total_delta_v_ms, c.delta_v_difference_ms
        );
        let _ = writeln!(
            s,
            "| EOL margin (kg) | {} | {} | {} |",
            b.margin_kg.map_or("--".into(), |m| format!("{m:.3}")),
            e.eol
                .as_ref()
                .map_or("--".into(), |m| format!("{:.3}", m.margin_kg)),
            c.margin_difference_kg
                .map_or("--".into(), |m| format!("{m:+.3}"))
        );
        let _ = writeln!(
            s,
            "| Campaign length (h) | {:.3} | {:.3} | {:+.3} |",
            b.campaign_length_s / 3600.0,
            (b.campaign_length_s + c.campaign_length_difference_s) / 3600.0,
            c.campaign_length_difference_s / 3600.0
        );
        let _ = writeln!(
            s,
            "| Final mean orbit (km) | {:.3} x {:.3} | {:.3} x {:.3} | |",
            b.final_perigee_alt_km,
            b.final_apogee_alt_km,
            e.final_orbit.perigee_alt_km,
            e.final_orbit.apogee_alt_km
        );
        if let (Some(f), Some(d)) = (
            b.optimized_fuel_at_equal_orbit_kg,
            c.fuel_difference_equal_orbit_kg,
        ) {
            let _ = writeln!(
                s,
                "\nThe hand design ends at {:.3} x {:.3} km rather than the target; optimized to that same final orbit the plan needs {f:.4} kg ({d:+.4} kg against the hand design; status {}).\n",
                b.final_perigee_alt_km,
                b.final_apogee_alt_km,
                b.equal_orbit_status.as_deref().unwrap_or("")
            );
        }
    }
    let mut checked: Vec<(&str, &super::Verification)> = Vec::new();
    if let Some(v) = &r.verification {
        checked.push(("optimum", v));
    }
    if let Some(v) = r
        .baseline
        .as_ref()
        .and_then(|b| b.equal_orbit_verification.as_ref())
    {
        checked.push(("equal-orbit plan", v));
    }
    if !checked.is_empty() {
        let _ = writeln!(
            s,
            "## Independent verification\n\nEach plan re-flown from the initial state by DOP853 at 1e-12 with steps of at most 60 s (no segment cache; the loop coasts by Störmer-Cowell at 15 s), the band measured along the whole trajectory, every burn re-designed by the single-burn corrector to the stated target (module docs of `optimize::verify`).\n\n{}",
            verification_markdown(&checked)
        );
    }
    let lb = &r.lower_bound;
    let _ = writeln!(s, "## Lower bound\n\n{}\n", lb.explanation);
    let _ = writeln!(
        s,
        "| Transfer | First (m/s) | Second (m/s) | Total (m/s) |\n|---|---|---|---|"
    );
    for t in &lb.transfers {
        let _ = writeln!(
            s,
            "| {} then {} | {:.4} | {:.4} | {:.4} |",
            t.first_at, t.second_at, t.first_m_s, t.second_m_s, t.total_m_s
        );
    }
    let _ = writeln!(
        s,
        "\nTwo-body (vis-viva) minimum {:.4} kg, not a bound in this model; apsidal impulses in the full model {:.4} kg ({:.4} m/s). Lower bound (Jacobi, full model) {:.4} m/s, {:.4} kg; optimized {:.4} m/s, {:.4} kg is {:+.3} % above it in fuel. Naive cosine loss (not in the bound) {:.4} m/s.{}\n",
        lb.fuel_kg,
        lb.full_model_fuel_kg,
        lb.full_model_impulsive_delta_v_m_s,
        lb.bound_delta_v_total_m_s,
        r.lower_bound_fuel_kg,
        e.total_delta_v_ms,
        e.total_fuel_kg,
        100.0 * r.excess_over_bound,
        lb.cosine_loss_upper_estimate_m_s,
        lb.template_path_delta_v_m_s.map_or(String::new(), |d| format!(" The template's own apsidal path needs {d:.4} m/s."))
    );
    if !r.polish.is_empty() {
        let _ = writeln!(
            s,
            "## Targeter polish ({})\n",
            if r.polish_kept { "kept" } else { "not kept" }
        );
        let _ = writeln!(
            s,
            "| Burn | Goal | Before (s) | After (s) | Status |\n|---|---|---|---|---|"
        );
        for p in &r.polish {
            let _ = writeln!(
                s,
                "| {} | {} | {:.3} | {:.3} | {} |",
                p.name, p.goal, p.duration_before_s, p.duration_after_s, p.status
            );
        }
    }
    if let Some(sched) = &r.schedule {
        let _ = writeln!(s, "\n{}", super::schedule::summary_markdown(sched));
    }
    let t = &r.timing;
    let _ = writeln!(
        s,
        "\n## Work\n\n{} evaluations, {} segments propagated, {} reused from the cache (wall times in `run.log`).\n",
        t.evaluations, t.segments_propagated, t.segments_reused
    );
    let _ = writeln!(s, "## Iterations\n\n{}", iterations_markdown(&r.iterations));
    let _ = writeln!(
        s,
        "\n![convergence](convergence.svg)\n\n![perigee and apogee](altitude.svg)"
    );
    s
}

/// Writes every product (module table) into `out_dir`.
pub fn write_products(
    setup: &Setup,
    opt: &Optimized,
    report: &OptimizeReport,
    out_dir: &Path,
) -> Result<()> {
    std::fs::create_dir_all(out_dir).map_err(|e| ApsisError::io(out_dir, e))?;
    let (_, histories) = evaluate_plan(setup, &opt.plan, &opt.eol)?;
    crate::report::campaign::write_products(&report.evaluation, out_dir)?;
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
    write_atomic_str(&out_dir.join("optimize.md"), &markdown(report))?;
    write_atomic_str(
        &out_dir.join("iterations.json"),
        &to_json("iteration log", &report.iterations)?,
    )?;
    write_atomic_str(
        &out_dir.join("iterations.md"),
        &iterations_markdown(&report.iterations),
    )?;
    write_atomic_str(&out_dir.join("plan.json"), &to_json("plan", &opt.plan)?)?;
    let fuel: Vec<f64> = report.iterations.iter().map(|r| r.fuel_kg).collect();
    let viol: Vec<f64> = report.iterations.iter().map(|r| r.max_violation).collect();
    if !fuel.is_empty() {
        let svg = crate::report::plot::convergence_svg(
            "SCvx convergence: fuel (kg) and largest violation",
            &fuel,
            &viol,
        )?;
        write_atomic_str(&out_dir.join("convergence.svg"), &svg)?;
    }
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
    let end = run
        .burns
        .last()
        .and_then(|b| b.end_state)
        .unwrap_or(model.initial);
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

    fn record(
        pass: usize,
        rho: Option<f64>,
        rho_corrected: Option<f64>,
        accepted: bool,
    ) -> IterationLog {
        IterationLog {
            pass,
            iteration: 1,
            fuel_kg: 51.45,
            max_violation: 1e-4,
            trust_radius: 0.5,
            accepted,
            solver_status: "Solved".into(),
            solve_time_s: 0.0,
            rho,
            rho_corrected,
            predicted_decrease: Some(1e-3),
            candidate_fuel_kg: Some(51.45),
            penalty_weight: 10.0,
            n_evaluations: 2,
            event: rho_corrected.map(|_| "second-order correction accepted".to_string()),
            verification: None,
        }
    }

    /// Issue 28 item 10: a step accepted through its second-order correction shows
    /// the correction's rho (the one that decided), not the plain step's negative one;
    /// passes are numbered from 1 as on stderr.
    #[test]
    fn the_table_shows_the_deciding_rho_and_passes_from_one() {
        let log = [
            record(0, Some(0.82), None, true),
            record(0, Some(-0.31), Some(0.64), true),
            record(1, None, None, false),
        ];
        let table = iterations_markdown(&log);
        let rows: Vec<&str> = table.lines().skip(2).collect();
        assert!(
            rows[0].starts_with("| 1 | 1 |") && rows[0].contains("| yes | 0.820 |"),
            "{}",
            rows[0]
        );
        assert!(
            rows[1].contains("| yes | 0.640 (corrected; plain -0.310) |"),
            "{}",
            rows[1]
        );
        assert!(
            rows[2].starts_with("| 2 | 1 |") && rows[2].contains("| no | -- |"),
            "{}",
            rows[2]
        );
        // The stderr line of the same iteration says the same pass.
        let rec = crate::scp::IterationRecord {
            iteration: 1,
            objective: 1.0,
            max_violation: 0.0,
            merit: 1.0,
            penalty_weight: 10.0,
            trust_radius: 0.5,
            accepted: true,
            decision: None,
            rho: None,
            rho_corrected: None,
            predicted_decrease: None,
            actual_decrease: None,
            step_norm_scaled: None,
            candidate_objective: None,
            candidate_max_violation: None,
            solver_status: "Solved".into(),
            solver_iterations: 1,
            solve_time_s: 0.0,
            n_evaluations: 1,
            event: None,
            candidate_verification: None,
            verification: None,
        };
        assert!(crate::optimize::progress::iteration_line(1, &rec, 1.0).starts_with("pass 2 "));
    }

    /// Without `--verbose` stdout gets the report without its iteration table; the
    /// sections after it stay.
    #[test]
    fn the_iteration_table_is_cut_from_the_printed_report() {
        let md = "# Optimized\n\n## Work\n\n3 evaluations.\n\n## Iterations\n\n| pass | it |\n|---|---|\n| 1 | 1 |\n\n![convergence](convergence.svg)\n";
        let cut = without_iterations(md);
        assert!(
            !cut.contains("| pass | it |") && !cut.contains("## Iterations"),
            "{cut}"
        );
        assert!(
            cut.contains("## Work\n\n3 evaluations.") && cut.contains("![convergence]"),
            "{cut}"
        );
        assert!(cut.contains("`--verbose`"), "{cut}");
        assert_eq!(without_iterations("# No table\n"), "# No table\n");
    }
}
