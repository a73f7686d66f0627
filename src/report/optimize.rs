//! The products of `apsis optimize` people read, rendered from the optimizer's data
//! ([`crate::optimize::OptimizeReport`], [`crate::optimize::trade::TradeReport`],
//! [`crate::optimize::calibration::CalibrationTrade`]): the Markdown report (plan in
//! Table 2 columns, comparison, bound, log), the iteration and verification tables, the
//! convergence, trade and calibration-trade plots, and the writers of them. The data
//! products (JSON, `plan.json`, thrust histories) are written by the library
//! ([`crate::optimize::output::write_data`] and the trade runners).
//!
//! | file | what |
//! |---|---|
//! | `optimize.md` | the optimization for people: plan in Table 2 columns, comparison, bound, log |
//! | `iterations.md` | the iteration log, every iterate's verification |
//! | `campaign.json`, `campaign.md`, `burns.csv`, `history.csv`, `altitude.svg` | the evaluate document of the plan ([`crate::report::campaign::write_products`]) |
//! | `convergence.svg` | fuel and largest violation per iteration |
//! | `trade.md`, `trade.svg` | the trade study (`--trade`) |
//! | `calibration-trade.md`, `calibration-trade.svg` | the calibration trade (`--calibration-trade`) |

use std::fmt::Write as _;
use std::path::Path;

use crate::files::atomic::write_atomic_str;
use crate::optimize::calibration::CalibrationTrade;
use crate::optimize::robust_verify::RobustVerification;
use crate::optimize::trade::{TradeReport, TradeRow};
use crate::optimize::{Baseline, Comparison, IterationLog, OptimizeReport, Verification};
use crate::Result;

/// The iteration log as a Markdown table, with the independent re-flight of every
/// verified candidate ([`crate::optimize::verify::verify_iterate`]): its fuel, the largest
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
            // Passes numbered from 1, as on stderr ([`crate::optimize::progress::iteration_line`]).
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

/// The verification figures of named plans as a Markdown table ([`crate::optimize::verify`]).
pub fn verification_markdown(plans: &[(&str, &Verification)]) -> String {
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
    header(&mut s, r);
    plan_table(&mut s, r);
    totals(&mut s, r);
    comparison(&mut s, r);
    verification(&mut s, r);
    lower_bound(&mut s, r);
    polish(&mut s, r);
    work_and_iterations(&mut s, r);
    s
}

/// Title, status, the baseline's error if any, template and target.
fn header(s: &mut String, r: &OptimizeReport) {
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
}

/// The plan in the paper's Table 2 columns, plus epochs.
fn plan_table(s: &mut String, r: &OptimizeReport) {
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
            p.delta_v_m_s,
            p.mean_thrust_per_jet_n,
            p.ignition_utc,
            p.centre_utc,
            p.revolution,
            p.offset_orbits
        );
    }
}

/// Totals, the end of life of the plan and the reserve model of the loop.
fn totals(s: &mut String, r: &OptimizeReport) {
    let e = &r.evaluation;
    let _ = writeln!(
        s,
        "\nTotals: fuel {:.4} kg, finite-burn delta-V {:.4} m/s, burn time {:.1} s. Final mean orbit {:.3} x {:.3} km.\n",
        e.total_fuel_kg, e.total_delta_v_m_s, e.total_burn_duration_s, e.final_orbit.perigee_alt_km, e.final_orbit.apogee_alt_km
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
}

/// The comparison with the hand design, when there is one.
fn comparison(s: &mut String, r: &OptimizeReport) {
    if let (Some(b), Some(c)) = (&r.baseline, &r.comparison) {
        comparison_table(s, r, b, c);
        equal_orbit_note(s, b, c);
    }
}

/// The table of the hand design beside the optimized plan.
fn comparison_table(s: &mut String, r: &OptimizeReport, b: &Baseline, c: &Comparison) {
    let e = &r.evaluation;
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
        b.total_delta_v_m_s, e.total_delta_v_m_s, c.delta_v_difference_m_s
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
}

/// What the plan needs at the hand design's own final orbit, when that was optimized.
fn equal_orbit_note(s: &mut String, b: &Baseline, c: &Comparison) {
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

/// The independent verification of the optimum and of the equal-orbit plan.
fn verification(s: &mut String, r: &OptimizeReport) {
    let mut checked: Vec<(&str, &Verification)> = Vec::new();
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
}

/// The lower bound: its transfers and the optimum against it.
fn lower_bound(s: &mut String, r: &OptimizeReport) {
    let e = &r.evaluation;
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
        e.total_delta_v_m_s,
        e.total_fuel_kg,
        100.0 * r.excess_over_bound,
        lb.cosine_loss_upper_estimate_m_s,
        lb.template_path_delta_v_m_s.map_or(String::new(), |d| format!(" The template's own apsidal path needs {d:.4} m/s."))
    );
}

/// The targeter polish of the goal burns, when it ran.
fn polish(s: &mut String, r: &OptimizeReport) {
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
}

/// The schedule section, the work done, the iteration log and the figures.
fn work_and_iterations(s: &mut String, r: &OptimizeReport) {
    if let Some(sched) = &r.schedule {
        let _ = writeln!(
            s,
            "\n{}",
            crate::optimize::schedule::summary_markdown(sched)
        );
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
}

/// Writes the rendered products of an optimization into `out_dir` (module table): the
/// evaluate document of the plan, `optimize.md`, `iterations.md` and `convergence.svg`.
pub fn write_products(report: &OptimizeReport, out_dir: &Path) -> Result<()> {
    crate::report::campaign::write_products(&report.evaluation, out_dir)?;
    write_atomic_str(&out_dir.join("optimize.md"), &markdown(report))?;
    write_atomic_str(
        &out_dir.join("iterations.md"),
        &iterations_markdown(&report.iterations),
    )?;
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

/// Fuel, deorbit fuel and margin against the circular target altitude, with the
/// required reserve as a line (`trade.svg`).
pub fn trade_svg(r: &TradeReport) -> Result<String> {
    use crate::report::plot::{xy_plot_svg, Series, SeriesStyle};
    let rows: Vec<&TradeRow> = r.rows.iter().collect();
    let x: Vec<f64> = rows.iter().map(|row| row.target_alt_km).collect();
    let line = |label: &str, y: Vec<f64>| Series {
        label: label.into(),
        x: x.clone(),
        y,
        style: SeriesStyle::Line,
    };
    let mut series = vec![
        line(
            "orbit-raise fuel (kg)",
            rows.iter().map(|row| row.fuel_kg).collect(),
        ),
        line(
            "margin after reentry (kg)",
            rows.iter().map(|row| row.margin_kg).collect(),
        ),
        line(
            &format!("required reserve {} kg", r.reserve_kg),
            vec![r.reserve_kg; x.len()],
        ),
    ];
    if let (Some(h), Some(at)) = (r.max_altitude_km, &r.at_max) {
        series.push(Series {
            label: format!("highest altitude {h:.2} km"),
            x: vec![h],
            y: vec![at.margin_kg],
            style: SeriesStyle::Scatter,
        });
    }
    xy_plot_svg(
        "Reserve trade: fuel and margin against circular target altitude",
        "circular target altitude (km, mean)",
        "fuel (kg)",
        &series,
    )
}

/// The trade as a Markdown table.
pub fn trade_markdown(r: &TradeReport) -> String {
    let mut s =
        String::from("# Reserve trade: fuel and margin against circular target altitude\n\n");
    let _ = writeln!(s, "{}.\n", r.statement);
    let chance = r.rows.iter().any(|row| row.reserve_probability.is_some());
    if chance {
        let _ = writeln!(s, "| Target (km) | Status | Fuel (kg) | Finite dV (m/s) | Deorbit fuel (kg) | Margin (kg) | Margin needed (kg) | P(reserve), linear covariance | Reserve {} kg |\n|---|---|---|---|---|---|---|---|---|", r.reserve_kg);
    } else {
        let _ = writeln!(s, "| Target (km) | Status | Fuel (kg) | Finite dV (m/s) | Deorbit fuel (kg) | Margin (kg) | Reserve {} kg |\n|---|---|---|---|---|---|---|", r.reserve_kg);
    }
    for row in r.rows.iter().chain(r.at_max.iter()) {
        let extra = match row.reserve_probability {
            Some(p) => format!(" {:.3} | {p:.5} |", row.required_margin_kg),
            None => String::new(),
        };
        let _ = writeln!(
            s,
            "| {:.2} | {} | {:.3} | {:.3} | {:.3} | {:.3} |{extra} {} |",
            row.target_alt_km,
            row.status,
            row.fuel_kg,
            row.delta_v_m_s,
            row.deorbit_fuel_kg,
            row.margin_kg,
            if row.reserve_met { "met" } else { "NOT met" }
        );
    }
    let _ = writeln!(s, "\nThe last row is the optimization at the highest altitude with the reserve constraint active. A status `unverified` marks a plan that failed the independent verification.\n\n![fuel and margin against target altitude](trade.svg)");
    let names: Vec<String> = r
        .rows
        .iter()
        .chain(r.at_max.iter())
        .map(|row| format!("{:.2} km", row.target_alt_km))
        .collect();
    let checked: Vec<(&str, &Verification)> = r
        .rows
        .iter()
        .chain(r.at_max.iter())
        .zip(&names)
        .filter_map(|(row, n)| row.verification.as_ref().map(|v| (n.as_str(), v)))
        .collect();
    if !checked.is_empty() {
        let _ = writeln!(
            s,
            "\n## Independent verification of each point\n\n{}",
            verification_markdown(&checked)
        );
    }
    s
}

/// Writes the trade's `trade.md` and `trade.svg` into `out_dir`.
pub fn write_trade(r: &TradeReport, out_dir: &Path) -> Result<()> {
    write_atomic_str(&out_dir.join("trade.md"), &trade_markdown(r))?;
    write_atomic_str(&out_dir.join("trade.svg"), &trade_svg(r)?)?;
    Ok(())
}

/// The calibration trade as Markdown.
pub fn calibration_markdown(t: &CalibrationTrade) -> String {
    let mut s =
        String::from("# Calibration trade: checkout-burn length against what it calibrates\n\n");
    let _ = writeln!(s, "{}.\n", t.statement);
    let _ = writeln!(
        s,
        "| Factor | Checkout burns (s) | Checkout dV (m/s) | Status | Fuel (kg) | Margin (kg) | Posterior sd of k (prior {}) | Final perigee sd (km) | Final apogee sd (km) | Margin sd (kg) | P(reserve {} kg) |\n|---|---|---|---|---|---|---|---|---|---|---|",
        t.prior_sigma_thrust_scale, t.reserve_kg
    );
    let list = |v: &[f64], d: usize| {
        v.iter()
            .map(|x| format!("{x:.d$}"))
            .collect::<Vec<_>>()
            .join(" + ")
    };
    for r in &t.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.3} | {:.3} | {:.4} | {:.3} | {:.3} | {:.3} | {:.5} |",
            r.factor,
            list(&r.checkout_durations_s, 1),
            list(&r.checkout_delta_v_m_s, 3),
            r.status,
            r.fuel_kg,
            r.margin_kg,
            r.posterior_sigma_thrust_scale,
            r.final_perigee_sigma_km,
            r.final_apogee_sigma_km,
            r.margin_sigma_kg,
            r.reserve_probability
        );
    }
    let _ = writeln!(
        s,
        "\nEach row is the fuel optimum with the checkout burns pinned at the factor times their template durations (reserve relaxed); the spreads and P are the linear-covariance model's (`src/optimize/robust.rs`) with the full EOL model's margin as the mean.\n\n![checkout-burn length against calibration](calibration-trade.svg)"
    );
    s
}

/// Posterior sd of the thrust scale, margin sd and P against the total checkout duration.
pub fn calibration_svg(t: &CalibrationTrade) -> Result<String> {
    use crate::report::plot::{xy_plot_svg, Series, SeriesStyle};
    let x: Vec<f64> = t
        .rows
        .iter()
        .map(|r| r.checkout_durations_s.iter().sum::<f64>())
        .collect();
    let line = |label: String, y: Vec<f64>| Series {
        label,
        x: x.clone(),
        y,
        style: SeriesStyle::Line,
    };
    let series = vec![
        line(
            "posterior sd of the thrust scale (%)".into(),
            t.rows
                .iter()
                .map(|r| 100.0 * r.posterior_sigma_thrust_scale)
                .collect(),
        ),
        line(
            "final apogee sd (km)".into(),
            t.rows.iter().map(|r| r.final_apogee_sigma_km).collect(),
        ),
        line(
            "margin sd (kg)".into(),
            t.rows.iter().map(|r| r.margin_sigma_kg).collect(),
        ),
        line(
            format!("P(reserve) x 10 (required {} x 10)", t.probability),
            t.rows
                .iter()
                .map(|r| 10.0 * r.reserve_probability)
                .collect(),
        ),
        line(
            format!("required P x 10"),
            vec![10.0 * t.probability; x.len()],
        ),
    ];
    xy_plot_svg(
        "Calibration trade: checkout-burn length against the thrust calibration",
        "total checkout burn time (s)",
        "value (units in the legend)",
        &series,
    )
}

/// Writes the calibration trade's `calibration-trade.md` and `calibration-trade.svg` into
/// `out_dir`.
pub fn write_calibration_trade(t: &CalibrationTrade, out_dir: &Path) -> Result<()> {
    write_atomic_str(
        &out_dir.join("calibration-trade.md"),
        &calibration_markdown(t),
    )?;
    write_atomic_str(&out_dir.join("calibration-trade.svg"), &calibration_svg(t)?)?;
    Ok(())
}

/// The Monte Carlo verification of a chance-constrained optimum as Markdown
/// (`robust-verification.md`, [`crate::optimize::robust_verify`]).
pub fn robust_markdown(v: &RobustVerification) -> String {
    let p = v.probability;
    let mut md = String::from("# Chance-constrained reserve: Monte Carlo verification\n\n");
    let _ = writeln!(md, "{}.\n", v.statement);
    let _ = writeln!(
        md,
        "| status | trials | successes | P | Clopper-Pearson 95 % | Wilson 95 % | required p | fewest trials to verify p |\n|---|---|---|---|---|---|---|---|\n| {} | {} | {} | {:.5} | {:.5}-{:.5} | {:.5}-{:.5} | {} | {} |\n",
        v.status.word(),
        v.trials,
        v.successes,
        v.monte_carlo.estimate,
        v.monte_carlo.clopper_pearson95_low,
        v.monte_carlo.clopper_pearson95_high,
        v.monte_carlo.wilson95_low,
        v.monte_carlo.wilson95_high,
        p,
        v.fewest_trials_to_verify
    );
    let _ = writeln!(
        md,
        "Decision (module docs of `apsis::commands::robust`): verified when the 95 % \
         Clopper-Pearson lower end is at least p, failed when its upper end is below p, \
         inconclusive otherwise."
    );
    md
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
