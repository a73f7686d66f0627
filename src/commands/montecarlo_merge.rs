//! `apsis montecarlo-merge`: merge the per-trial CSV files of `montecarlo --shard`
//! runs into one study ([`crate::mc::flow::run_montecarlo_merge`]).

use std::path::{Path, PathBuf};

use super::output::{emit, read_csv, record_identity, PlotSnapshot, RunReport};
use super::{identity, summary, Common, Outcome};
use crate::Result;

/// `apsis montecarlo-merge FILES... [--problem P]`: into `--output`, else
/// `results/montecarlo-merged/`.
pub fn run(common: &Common, files: &[PathBuf], problem: Option<&Path>) -> Result<Outcome> {
    let out = common
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from("results/montecarlo-merged"));
    // The study's problem: given, or the one the shards' folders recorded.
    let problem_file = match problem {
        Some(p) => Some(p.to_path_buf()),
        None => identity::recorded_problem(files),
    };
    let problem = problem_file
        .as_deref()
        .map(crate::schema::problem::Problem::from_file)
        .transpose()?;
    if let Some(p) = &problem {
        identity::claim(&out, &p.source_path, common.force)?;
    }
    let before = PlotSnapshot::of(&out);
    let run = crate::mc::flow::run_montecarlo_merge(files, &out, problem.as_ref())?;
    let report = crate::report::montecarlo::write_products(run)?;
    let md = crate::report::montecarlo::markdown(&report, &[]);
    let review = match &problem {
        Some(p) => RunReport::of(p, "montecarlo-merge", &summary::montecarlo(&report)),
        None => RunReport {
            command: "montecarlo-merge",
            title: format!(
                "apsis montecarlo-merge: {}",
                report.problem.as_deref().unwrap_or("merged shards")
            ),
            intro: "The shards' problem file was not found (give it with `--problem`): \
                    no nominal burn and no variance shares."
                .into(),
            summary: summary::montecarlo(&report),
            problem: None,
        },
    };
    review.write(&md, &out, &before)?;
    let csv = read_csv(&out.join("trials.csv"))?;
    emit(common, &report, &md, &csv, &out)?;
    if let Some(p) = &problem {
        record_identity(&out, p);
    }
    Ok(Outcome::Success)
}
