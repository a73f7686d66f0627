//! Operations products of a designed burn (paper, Section 2.4: "once the target of
//! the finite burn is achieved, a thrust history file is generated for the
//! operations team"): the GMAT thrust history file, the predicted ephemeris as a
//! CCSDS OEM, and a burn summary in JSON and Markdown. Every file is written
//! atomically ([`crate::files::atomic`]).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use hifitime::Duration;

use super::run::TargetReport;
use crate::files::atomic::write_atomic_str;
use crate::formats::oem::{render_oem, OemMeta};
use crate::formats::thrust_history::{
    Interpolation, ThrustDataModel, ThrustHistory, ThrustSample, ThrustSegment,
};
use crate::propagate::BurnExecution;
use crate::{ApsisError, Result, SpacecraftState};

/// Name of the thrust segment in the file (the GMAT `ThrustSegment` resource).
pub const SEGMENT_NAME: &str = "ApsisBurn";

/// Where the products go, under one folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProductPaths {
    /// GMAT thrust history file (`.thf`).
    pub thrust_history: PathBuf,
    /// CCSDS OEM ephemeris (`.oem`).
    pub ephemeris: PathBuf,
    /// Burn summary, JSON.
    pub summary_json: PathBuf,
    /// Burn summary, Markdown.
    pub summary_markdown: PathBuf,
}

impl ProductPaths {
    /// `out_dir/burn.thf`, `ephemeris.oem` (the name `propagate` uses), `target.json`,
    /// `target.md`: the same names whatever the problem is called.
    pub fn new(out_dir: &Path) -> Self {
        Self {
            thrust_history: out_dir.join("burn.thf"),
            ephemeris: out_dir.join("ephemeris.oem"),
            summary_json: out_dir.join("target.json"),
            summary_markdown: out_dir.join("target.md"),
        }
    }
}

/// The thrust history of an executed burn: `ModelThrustAndMassRate` in
/// EarthMJ2000Eq, linear interpolation, start epoch in UTC, one record per thrust
/// sample of the propagation (the last at cut-off).
pub fn thrust_history(execution: &BurnExecution) -> Result<ThrustHistory> {
    if execution.thrust_samples.len() < 2 {
        return Err(ApsisError::invalid(
            "thrust history",
            "burn duration_s",
            execution.duration_s,
            "a burn of zero length has no thrust history",
        ));
    }
    let ignition = execution.start.epoch;
    let samples: Vec<ThrustSample> = execution
        .thrust_samples
        .iter()
        .map(|(t_s, f_n, mdot)| ThrustSample {
            epoch: ignition + Duration::from_seconds(*t_s),
            vector: *f_n,
            mass_flow_kg_s: *mdot,
        })
        .collect();
    let segment = ThrustSegment::from_samples(
        SEGMENT_NAME,
        ThrustDataModel::ThrustAndMassRate,
        Interpolation::Linear,
        &samples,
    )?;
    Ok(ThrustHistory {
        segments: vec![segment],
    })
}

/// Write the thrust history file.
pub fn write_thrust_history(path: &Path, execution: &BurnExecution) -> Result<()> {
    write_atomic_str(path, &thrust_history(execution)?.to_gmat_string()?)
}

/// Write the predicted ephemeris (in `meta.frame`, UTC) of the object `meta` names.
pub fn write_ephemeris(path: &Path, meta: &OemMeta, states: &[SpacecraftState]) -> Result<()> {
    write_atomic_str(path, &render_oem(meta, states)?)
}

/// Write the JSON and Markdown summaries of a report.
pub fn write_summaries(paths: &ProductPaths, report: &TargetReport) -> Result<()> {
    let json = serde_json::to_string_pretty(report)
        .map_err(|e| ApsisError::Numerical(format!("burn summary JSON: {e}")))?;
    write_atomic_str(&paths.summary_json, &(json + "\n"))?;
    write_atomic_str(&paths.summary_markdown, &render_markdown(report))
}

/// The burn summary as Markdown tables.
pub fn render_markdown(report: &TargetReport) -> String {
    let mut s = String::new();
    let b = &report.burn;
    // Writing to a String cannot fail.
    let _ = writeln!(s, "# Burn summary\n");
    let status = if report.converged {
        "converged"
    } else {
        "not converged"
    };
    let _ = writeln!(
        s,
        "{}\n",
        crate::report::document::status_line(status, &report.message)
    );
    let _ = writeln!(s, "| Quantity | Value |\n|---|---|");
    for (k, v) in [
        ("Ignition (UTC)", b.start_utc.clone()),
        ("Cut-off (UTC)", b.end_utc.clone()),
        ("Duration (s)", format!("{:.3}", b.duration_s)),
        ("Fuel used (kg)", format!("{:.6}", b.fuel_kg)),
        ("Delta-V (m/s)", format!("{:.4}", b.delta_v_ms)),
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
            format!("{:.4}", report.impulsive_seed.delta_v_ms),
        ),
        (
            "Impulsive seed duration (s)",
            format!("{:.3}", report.impulsive_seed.duration_s),
        ),
    ] {
        let _ = writeln!(s, "| {k} | {v} |");
    }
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
    if !report.single_goal_solutions.is_empty() {
        let _ = writeln!(s, "\n## Single-goal solutions\n\n| Goal alone | Duration (s) | Delta-V (m/s) | Fuel (kg) | a (km) | e | Status |\n|---|---|---|---|---|---|---|");
        for g in &report.single_goal_solutions {
            let _ = writeln!(
                s,
                "| {} | {:.3} | {:.4} | {:.4} | {:.4} | {:.6} | {} |",
                g.goal, g.duration_s, g.delta_v_ms, g.fuel_kg, g.sma_km, g.ecc, g.status
            );
        }
    }
    if !report.sensitivity.is_empty() {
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
                row.weight_ratio, row.duration_s, row.delta_v_ms, row.binding_goal
            );
        }
    }
    let _ = writeln!(s, "\nThrust history: `{}`.", report.thrust_history_file);
    s
}
