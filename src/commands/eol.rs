//! `apsis eol`: the end-of-life budget of a problem.
//!
//! One end-of-life margin per problem: a problem with a `[campaign]` has its margin
//! after that campaign (exactly `apsis evaluate`'s); `eol.fuel_kg` asks for the
//! budget from the initial orbit instead. Running the campaign first is why this
//! lives on the command floor and not in [`crate::eol`], which the campaign itself
//! uses ([`crate::layers`]).

use std::path::Path;

use super::output::{emit, load, log_run, PlotSnapshot, RunClock, RunReport};
use super::progress::Spinner;
use super::{summary, Common, Outcome};
use crate::eol::{run_eol_from_initial_orbit, EolReport};
use crate::report::eol::write_products;
use crate::schema::problem::Problem;
use crate::Result;

/// `apsis eol FILE`: the budget, its products and review report; exit 1 when the
/// reserve is not met.
pub fn run(common: &Common, file: &Path) -> Result<Outcome> {
    let clock = RunClock::start();
    let (problem, out) = load(common, file)?;
    let before = PlotSnapshot::of(&out);
    let spinner = Spinner::start(common, "designing the reentry burns");
    let report = run_eol(&problem, &out)?;
    spinner.finish();
    let md = crate::report::eol::markdown(&report);
    let review = RunReport::of(&problem, "eol", &summary::eol(&report));
    review.write(&md, &out, &before)?;
    let csv = crate::report::document::first_table_csv(&md).unwrap_or_default();
    emit(common, &report, &md, &csv, &out)?;
    log_run(&out, "eol", &problem, clock);
    Ok(if report.reserve_met {
        Outcome::Success
    } else {
        Outcome::GoalNotMet
    })
}

/// `apsis eol FILE`: writes `eol.json`, `eol.md` and `deorbit.svg` into `out_dir`.
pub fn run_eol(problem: &Problem, out_dir: &Path) -> Result<EolReport> {
    let ctx_name = problem.source_path.display().to_string();
    let config = problem.eol.clone().unwrap_or_default();
    config.validate(&ctx_name)?;
    if problem.campaign.is_some() && config.fuel_kg.is_none() {
        let (campaign, _) = crate::campaign::evaluate(problem)?;
        if let Some(mut report) = campaign.eol {
            report.assumptions.insert(
                0,
                "Starts from the orbit and fuel the problem's campaign leaves (as `apsis evaluate`); set `eol.fuel_kg` for the budget from the initial orbit instead.".into(),
            );
            write_products(&report, out_dir)?;
            return Ok(report);
        }
    }
    let report = run_eol_from_initial_orbit(problem, &config)?;
    write_products(&report, out_dir)?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use crate::schema::problem::Problem;
    use crate::ApsisError;

    /// `eol::run_eol` no longer runs the campaign (it sits below it): on a problem
    /// with a `[campaign]` and no `eol.fuel_kg` it refuses, naming the key, instead of
    /// giving a second end-of-life margin (it writes nothing: the products are the
    /// command's, [`crate::report::eol::write_products`]).
    #[test]
    fn the_eol_floor_refuses_a_campaign_problem_without_fuel_kg() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("problems/fermi-2022-table2.toml");
        let problem = Problem::from_file(&path).unwrap();
        assert!(problem.campaign.is_some());
        let err = crate::eol::run_eol(&problem).unwrap_err();
        match err {
            ApsisError::InvalidInput { field, .. } => assert_eq!(field, "eol.fuel_kg"),
            other => panic!("expected an eol.fuel_kg error, got {other}"),
        }
    }
}
