//! `apsis target`: design one finite burn with the differential corrector (paper
//! section 2.4, [`crate::targeter`]) and write its thrust history, predicted
//! ephemeris, burn summary and review report.

use std::path::Path;

use super::output::{emit, load, log_run, PlotSnapshot, RunClock, RunReport};
use super::progress::Spinner;
use super::{summary, Common, Outcome};
use crate::Result;

/// `apsis target FILE [--frame F]`; exit 1 when the corrector did not converge.
pub fn run(
    common: &Common,
    file: &Path,
    frame: crate::frames::convert::StateFrame,
) -> Result<Outcome> {
    let clock = RunClock::start();
    let (problem, out) = load(common, file)?;
    let before = PlotSnapshot::of(&out);
    let spinner = Spinner::start(common, "designing the burn");
    let report = crate::targeter::run_target_in(&problem, &out, frame)?;
    crate::report::target::write_summaries(&report, &out)?;
    spinner.finish();
    let md = crate::report::target::render_markdown(&report);
    let review = RunReport::of(&problem, "target", &summary::target(&report));
    review.write(&md, &out, &before)?;
    let csv = crate::report::document::first_table_csv(&md).unwrap_or_default();
    emit(common, &report, &md, &csv, &out)?;
    log_run(&out, "target", &problem, clock);
    Ok(if report.converged {
        Outcome::Success
    } else {
        Outcome::GoalNotMet
    })
}
