//! `apsis propagate`: propagate the initial state with the full force model.
//!
//! The flight (with the OPM's own maneuvers) and the report's data are the library's
//! ([`crate::scenario::propagation`]); the summary, the CSV and the review report are
//! rendered in [`crate::report::propagate`]. This runner resolves the span, writes the
//! files and prints.

use std::path::Path;

use super::output::{emit, load_output, log_run, print_out, RunClock};
use super::progress::Spinner;
use super::{Common, Format, Outcome};
use crate::files::atomic::write_atomic_str;
use crate::formats::oem::{render_oem, OemMeta};
use crate::report::propagate::{ephemeris_csv, summary_markdown, write_review_report};
use crate::scenario::propagation::{
    propagate_span, propagate_with_opm_maneuvers, FinalKey, PropagateReport, StateReport,
};
use crate::scenario::Scenario;
use crate::schema::problem::Problem;
use crate::{Result, SpacecraftState};

/// `apsis propagate FILE [--frame F]`: the ephemeris, the summaries and the review
/// report into the output folder; prints the summary (`--format json`: the report with
/// its final state spelled `final`).
pub fn run(
    common: &Common,
    file: &Path,
    frame: crate::frames::convert::StateFrame,
) -> Result<Outcome> {
    let clock = RunClock::start();
    // The one command that flies an OPM's own maneuvers.
    let (problem, out) = load_output(common, crate::schema::problem::Problem::from_file(file)?)?;
    let spinner = Spinner::start(common, "propagating");
    let report = run_propagate_in(&problem, &out, frame)?;
    spinner.finish();
    let csv_path = out.join("ephemeris.csv");
    let csv =
        std::fs::read_to_string(&csv_path).map_err(|e| crate::ApsisError::io(&csv_path, e))?;
    match common.format {
        Format::Json => print_out(&format!(
            "{}\n",
            serde_json::to_string_pretty(&propagate_json(&report)?)
                .map_err(|e| crate::ApsisError::Numerical(format!("JSON output: {e}")))?
        )),
        _ => emit(common, &report, &summary_markdown(&report), &csv, &out)?,
    }
    log_run(&out, "propagate", &problem, clock);
    Ok(Outcome::Success)
}

/// [`super::report_json`] of `apsis propagate` (whose report spells its final state `final`).
pub fn propagate_json(report: &PropagateReport) -> Result<serde_json::Value> {
    super::report_json(&FinalKey(report))
}

/// Run `apsis propagate` on a problem, writing an OEM and a CSV ephemeris to `out_dir`.
pub fn run_propagate(problem: &Problem, out_dir: &Path) -> Result<PropagateReport> {
    run_propagate_in(
        problem,
        out_dir,
        crate::frames::convert::StateFrame::Eme2000,
    )
}

/// [`run_propagate`] with the OEM in `frame` (`apsis propagate --frame`; the CSV stays
/// EME2000, the frame of its osculating and mean elements).
pub fn run_propagate_in(
    problem: &Problem,
    out_dir: &Path,
    frame: crate::frames::convert::StateFrame,
) -> Result<PropagateReport> {
    propagate_with_samples(problem, out_dir, frame).map(|(report, _)| report)
}

/// [`run_propagate_in`], also returning the ephemeris samples (EME2000, every
/// `output_step_s`) at full precision, for callers that want them as numbers rather
/// than as the CSV (the Python package's `propagate`).
pub fn propagate_with_samples(
    problem: &Problem,
    out_dir: &Path,
    frame: crate::frames::convert::StateFrame,
) -> Result<(PropagateReport, Vec<SpacecraftState>)> {
    let ctx = problem.source_path.display().to_string();
    let (cfg, end) = propagate_span(problem)?;
    let scenario = Scenario::new(problem.clone(), end)?;
    let prop = scenario.propagator()?;
    let clock = std::time::Instant::now();
    let (out, maneuvers) = propagate_with_opm_maneuvers(
        &ctx,
        &prop,
        &scenario.initial,
        end,
        &problem.initial_state.resolved_maneuvers,
        cfg.output_step_s,
    )?;
    let run_time_s = clock.elapsed().as_secs_f64();
    let oem_path = out_dir.join("ephemeris.oem");
    let csv_path = out_dir.join("ephemeris.csv");
    let json_path = out_dir.join("summary.json");
    let md_path = out_dir.join("summary.md");
    let (oem_states, _) = crate::frames::convert::states_in_frame(
        &out.samples,
        &[],
        frame,
        Some(scenario.library.earth()),
    )?;
    let meta = OemMeta {
        frame,
        ..OemMeta::eme2000(problem.spacecraft.object(problem.name.as_deref()))
    };
    write_atomic_str(&oem_path, &render_oem(&meta, &oem_states)?)?;
    write_atomic_str(&csv_path, &ephemeris_csv(&out.samples)?)?;
    let report = PropagateReport {
        problem: problem.name.clone().unwrap_or_else(|| "problem".into()),
        initial: StateReport::of(&scenario.initial)?,
        final_: StateReport::of(&out.final_state)?,
        force_models: prop.dynamics.names(),
        force_evaluations: out.stats.rhs_evaluations,
        steps: out.stats.accepted_steps,
        run_time_s,
        models: crate::scenario::models_in_use(problem),
        files: vec![oem_path, csv_path, json_path.clone(), md_path.clone()],
        data_files: scenario.library.data_files.clone(),
        maneuvers,
    };
    write_atomic_str(&json_path, &report.to_json())?;
    write_atomic_str(&md_path, &summary_markdown(&report))?;
    write_review_report(
        problem,
        &report,
        &out.samples,
        out_dir,
        &super::report_stem("propagate"),
    )?;
    let mut report = report;
    report
        .files
        .push(out_dir.join(format!("{}.html", super::report_stem("propagate"))));
    Ok((report, out.samples))
}
