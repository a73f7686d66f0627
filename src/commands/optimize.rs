//! `apsis optimize`: the campaign optimizer ([`crate::optimize`]), its trade study
//! (`--trade`) or its calibration trade (`--calibration-trade`), with the optimizer's
//! progress on stderr ([`super::progress::OptimizeProgress`]).

use std::path::Path;

use super::output::{emit, load, log_run, PlotSnapshot, RunClock, RunReport};
use super::progress::OptimizeProgress;
use super::{summary, Common, Outcome};
use crate::schema::problem::Problem;
use crate::Result;

/// What `apsis optimize` was asked to run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Study {
    /// The optimization (and its Monte Carlo verification when the reserve is chance
    /// constrained), with the plan also written in `export`'s formats.
    Optimum {
        /// `--export`.
        export: Vec<crate::commands::export::ExportFormat>,
    },
    /// `--trade`.
    Trade,
    /// `--calibration-trade`.
    CalibrationTrade,
}

/// `apsis optimize FILE` (`--verification-trials` is checked before any study runs); exit 1 when the optimum's status is not met.
pub fn run(
    common: &Common,
    file: &Path,
    verification_trials: Option<u64>,
    study: &Study,
) -> Result<Outcome> {
    let clock = RunClock::start();
    let (problem, out) = load(common, file)?;
    // The verification's trial count is checked before any optimization runs.
    crate::optimize::robust_verify::check_trials_flag(&problem, verification_trials)?;
    let before = PlotSnapshot::of(&out);
    let progress = OptimizeProgress::new(common);
    let run = Run {
        common,
        problem: &problem,
        out: &out,
        before: &before,
        clock,
    };
    match study {
        Study::CalibrationTrade => calibration_trade(&run, progress),
        Study::Trade => trade(&run, progress),
        Study::Optimum { export } => optimum(&run, progress, verification_trials, export),
    }
}

/// What the three studies share once the problem is loaded.
struct Run<'a> {
    common: &'a Common,
    problem: &'a Problem,
    out: &'a Path,
    before: &'a PlotSnapshot,
    clock: RunClock,
}

/// `--calibration-trade`.
fn calibration_trade(run: &Run, progress: OptimizeProgress) -> Result<Outcome> {
    let (common, problem, out, before, clock) =
        (run.common, run.problem, run.out, run.before, run.clock);
    let report = crate::optimize::calibration::run_calibration_trade_observed(
        problem,
        out,
        progress.observer(),
    )?;
    progress.finish();
    crate::report::optimize::write_calibration_trade(&report, out)?;
    let md = crate::report::optimize::calibration_markdown(&report);
    RunReport::of(
        problem,
        "optimize --calibration-trade",
        &summary::calibration_trade(&report),
    )
    .write(&md, out, before)?;
    let csv = crate::report::document::first_table_csv(&md).unwrap_or_default();
    emit(common, &report, &md, &csv, out)?;
    log_run(out, "optimize --calibration-trade", problem, clock);
    Ok(Outcome::Success)
}

/// `--trade`.
fn trade(run: &Run, progress: OptimizeProgress) -> Result<Outcome> {
    let (common, problem, out, before, clock) =
        (run.common, run.problem, run.out, run.before, run.clock);
    let report = crate::optimize::trade::run_trade_observed(problem, out, progress.observer())?;
    progress.finish();
    crate::report::optimize::write_trade(&report, out)?;
    let md = crate::report::optimize::trade_markdown(&report);
    let review = RunReport::of(problem, "optimize --trade", &summary::trade(&report));
    review.write(&md, out, before)?;
    let csv = crate::report::document::first_table_csv(&md).unwrap_or_default();
    emit(common, &report, &md, &csv, out)?;
    log_run(out, "optimize --trade", problem, clock);
    Ok(Outcome::Success)
}

/// The optimization itself.
fn optimum(
    run: &Run,
    progress: OptimizeProgress,
    verification_trials: Option<u64>,
    export: &[crate::commands::export::ExportFormat],
) -> Result<Outcome> {
    let (common, problem, out, before, clock) =
        (run.common, run.problem, run.out, run.before, run.clock);
    let report = optimize_verified(
        problem,
        out,
        progress.observer(),
        common.quiet,
        verification_trials,
    )?;
    progress.finish();
    let md = crate::report::optimize::markdown(&report);
    crate::commands::export::write_exports(problem, &report.evaluation, out, export)?;
    let review = RunReport::of(problem, "optimize", &summary::optimize(&report));
    review.write(&md, out, before)?;
    let csv = crate::report::campaign::burns_csv(&report.evaluation);
    // The iteration table is for `--verbose` (it is in the report and
    // `iterations.md` in any case).
    let printed = if common.verbose {
        md
    } else {
        crate::report::optimize::without_iterations(&md)
    };
    emit(common, &report, &printed, &csv, out)?;
    log_run(out, "optimize", problem, clock);
    // The report's own exit code: its status already accounts for every
    // constraint violation of the re-simulated plan.
    Ok(if report.exit_code == 0 {
        Outcome::Success
    } else {
        Outcome::GoalNotMet
    })
}

/// `apsis optimize` without `--trade`: the optimization, then, for a chance-constrained
/// reserve, its campaign Monte Carlo verification (`commands::robust`), as the command
/// line and the Python package run it.
pub fn optimize_verified(
    problem: &Problem,
    out: &Path,
    observer: crate::optimize::progress::Observer,
    quiet: bool,
    verification_trials: Option<u64>,
) -> Result<crate::optimize::OptimizeReport> {
    let mut report = crate::optimize::run_optimize_observed(problem, out, observer)?;
    // The rendered products show the optimum before its Monte Carlo verification (which
    // re-writes `optimize.json` only).
    crate::report::optimize::write_products(&report, out)?;
    crate::commands::robust::verify(problem, &mut report, out, quiet, verification_trials)?;
    Ok(report)
}
