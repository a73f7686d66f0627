//! The burn summary of `apsis target`, rendered from the targeter's data
//! ([`crate::targeter::TargetReport`]): Markdown tables of the burn, the goals and,
//! when one control cannot meet every goal, the compromise (paper, Section 2.4);
//! and the writer of the JSON and Markdown summaries (`target.json`, `target.md`).

use std::fmt::Write as _;
use std::path::Path;

use crate::files::atomic::write_atomic_str;
use crate::report::document::status_line;
use crate::targeter::products::ProductPaths;
use crate::targeter::TargetReport;
use crate::{ApsisError, Result};

/// Write the JSON and Markdown summaries of a report under `out_dir`, at the paths
/// of [`ProductPaths::new`] (those the report names).
pub fn write_summaries(report: &TargetReport, out_dir: &Path) -> Result<()> {
    let paths = ProductPaths::new(out_dir);
    let json = serde_json::to_string_pretty(report)
        .map_err(|e| ApsisError::Numerical(format!("burn summary JSON: {e}")))?;
    write_atomic_str(&paths.summary_json, &(json + "\n"))?;
    write_atomic_str(&paths.summary_markdown, &render_markdown(report))
}

/// The burn summary as Markdown tables.
pub fn render_markdown(report: &TargetReport) -> String {
    let mut s = String::new();
    // Writing to a String cannot fail.
    let _ = writeln!(s, "# Burn summary\n");
    let status = if report.converged {
        "converged"
    } else {
        "not converged"
    };
    let _ = writeln!(s, "{}\n", status_line(status, &report.message));
    burn_table(&mut s, report);
    goals_table(&mut s, report);
    single_goal_table(&mut s, report);
    sensitivity_table(&mut s, report);
    let _ = writeln!(s, "\nThrust history: `{}`.", report.thrust_history_file);
    s
}

/// The burn's quantities and its impulsive seed.
fn burn_table(s: &mut String, report: &TargetReport) {
    let b = &report.burn;
    let _ = writeln!(s, "| Quantity | Value |\n|---|---|");
    for (k, v) in [
        ("Ignition (UTC)", b.start_utc.clone()),
        ("Cut-off (UTC)", b.end_utc.clone()),
        ("Duration (s)", format!("{:.3}", b.duration_s)),
        ("Fuel used (kg)", format!("{:.6}", b.fuel_kg)),
        ("Delta-V (m/s)", format!("{:.4}", b.delta_v_m_s)),
        (
            "Mean thrust per jet (N)",
            format!("{:.4}", b.mean_thrust_per_jet_n),
        ),
        (
            "Tank pressure before (kPa)",
            format!("{:.4}", b.tank_pressure_start_kpa),
        ),
        (
            "Tank pressure after (kPa)",
            format!("{:.4}", b.tank_pressure_end_kpa),
        ),
        (
            "Impulsive seed delta-V (m/s)",
            format!("{:.4}", report.impulsive_seed.delta_v_m_s),
        ),
        (
            "Impulsive seed duration (s)",
            format!("{:.3}", report.impulsive_seed.duration_s),
        ),
    ] {
        let _ = writeln!(s, "| {k} | {v} |");
    }
}

/// The achieved orbit and each goal's miss, the binding goal marked.
fn goals_table(s: &mut String, report: &TargetReport) {
    let a = &report.achieved;
    let _ = writeln!(
        s,
        "\nAchieved at {} UTC ({} elements): a = {:.4} km, e = {:.6} (osculating a = {:.4} km, e = {:.6}; mean a = {:.4} km, e = {:.6}).\n",
        a.epoch_utc, a.elements, a.sma_km, a.ecc, a.osculating.sma_km, a.osculating.ecc, a.mean.sma_km, a.mean.ecc
    );
    let _ = writeln!(s, "| Goal | Target | Achieved | Miss | Tolerance | Scaled miss | Met |\n|---|---|---|---|---|---|---|");
    for (i, g) in report.goals.iter().enumerate() {
        let bind = if report.binding_goal_index == Some(i) {
            " (binding)"
        } else {
            ""
        };
        let _ = writeln!(
            s,
            "| {}{bind} | {} | {:.6} | {:+.6} | {} | {:.3} | {} |",
            g.goal.label(),
            g.goal.target(),
            g.achieved,
            g.miss,
            g.tolerance,
            g.scaled_miss,
            if g.met { "yes" } else { "no" }
        );
    }
}

/// Each goal solved alone, when there are more goals than controls.
fn single_goal_table(s: &mut String, report: &TargetReport) {
    if report.single_goal_solutions.is_empty() {
        return;
    }
    let _ = writeln!(s, "\n## Single-goal solutions\n\n| Goal alone | Duration (s) | Delta-V (m/s) | Fuel (kg) | a (km) | e | Status |\n|---|---|---|---|---|---|---|");
    for g in &report.single_goal_solutions {
        let _ = writeln!(
            s,
            "| {} | {:.3} | {:.4} | {:.4} | {:.4} | {:.6} | {} |",
            g.goal, g.duration_s, g.delta_v_m_s, g.fuel_kg, g.sma_km, g.ecc, g.status
        );
    }
}

/// The compromise against a factor on the first goal's weight.
fn sensitivity_table(s: &mut String, report: &TargetReport) {
    if report.sensitivity.is_empty() {
        return;
    }
    let _ = writeln!(s, "\n## Compromise against goal scaling\n\nWeight ratio multiplies the weight (1/tolerance) of the first goal.\n\n| Weight ratio | Duration (s) | Delta-V (m/s) | Misses | Binding |\n|---|---|---|---|---|");
    for row in &report.sensitivity {
        let misses = row
            .misses
            .iter()
            .map(|m| format!("{m:+.6}"))
            .collect::<Vec<_>>()
            .join(", ");
        let _ = writeln!(
            s,
            "| {} | {:.3} | {:.4} | {misses} | {} |",
            row.weight_ratio, row.duration_s, row.delta_v_m_s, row.binding_goal
        );
    }
}
