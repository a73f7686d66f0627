//! `apsis evaluate`: fly a whole multi-burn campaign in high fidelity
//! ([`crate::campaign::run_evaluate`]), check the altitude band and the end-of-life
//! reserve, and write the plan for other tools ([`super::export`]).

use std::path::Path;

use super::output::{emit, load, log_run, PlotSnapshot, RunClock, RunReport};
use super::progress::Spinner;
use super::{summary, Common, Outcome};
use crate::Result;

/// `apsis evaluate FILE [--export F]...`; exit 1 when the campaign is infeasible.
pub fn run(
    common: &Common,
    file: &Path,
    export: &[crate::commands::export::ExportFormat],
) -> Result<Outcome> {
    let clock = RunClock::start();
    let (problem, out) = load(common, file)?;
    let before = PlotSnapshot::of(&out);
    let spinner = Spinner::start(common, "running the campaign");
    let report = crate::campaign::run_evaluate(&problem, &out)?;
    crate::report::campaign::write_products(&report, &out)?;
    spinner.finish();
    let md = crate::report::campaign::markdown(&report);
    crate::commands::export::write_exports(&problem, &report, &out, export)?;
    let review = RunReport::of(&problem, "evaluate", &summary::evaluate(&report));
    review.write(&md, &out, &before)?;
    let csv = crate::report::campaign::burns_csv(&report);
    emit(common, &report, &md, &csv, &out)?;
    log_run(&out, "evaluate", &problem, clock);
    Ok(if report.feasible() {
        Outcome::Success
    } else {
        Outcome::GoalNotMet
    })
}
