//! `apsis montecarlo`: the single-burn Monte Carlo of paper section 3
//! ([`crate::mc::flow::run_montecarlo`], optionally one shard of it, its products
//! written by [`crate::report::montecarlo::write_products`]), or with
//! `--campaign` the campaign Monte Carlo of one or several plans
//! ([`super::campaign_mc`]).

use std::path::{Path, PathBuf};

use super::output::{
    emit, log_run, read_csv, writable_output_dir, PlotSnapshot, RunClock, RunReport,
};
use super::{identity, summary, Common, Format, Outcome};
use crate::schema::problem::Problem;
use crate::Result;

/// The command line's choices of `apsis montecarlo`.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// `--trials`.
    pub trials: Option<u64>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--shard K/N`.
    pub shard: Option<crate::mc::Shard>,
    /// `--campaign`.
    pub campaign: bool,
    /// `--plan` (repeatable).
    pub plan: Vec<PathBuf>,
    /// `--compare`.
    pub compare: bool,
}

/// `apsis montecarlo FILE`; exit 1 when the single-burn study's nominal design failed.
pub fn run(common: &Common, file: &Path, options: &Options) -> Result<Outcome> {
    let clock = RunClock::start();
    let Options {
        trials,
        seed,
        shard,
        campaign,
        plan,
        compare,
    } = options;
    if !*campaign && (!plan.is_empty() || *compare) {
        return Err(crate::ApsisError::invalid(
            "command line",
            if *compare { "--compare" } else { "--plan" },
            "given",
            "only with --campaign (the single-burn study flies its [target] burn)",
        ));
    }
    let problem = crate::schema::problem::Problem::from_file(file)?;
    problem.refuse_opm_maneuvers()?;
    let out = writable_output_dir(common, &problem)?;
    let overrides = crate::mc::flow::McOverrides {
        trials: *trials,
        seed: *seed,
        shard: *shard,
        quiet: common.quiet || common.format != Format::Text,
    };
    if *campaign {
        return campaign_montecarlo(common, &problem, out, options, &overrides, clock);
    }
    identity::claim(&out, &problem.source_path, common.force)?;
    let before = PlotSnapshot::of(&out);
    let run = crate::mc::flow::run_montecarlo(&problem, &out, &overrides)?;
    let report = crate::report::montecarlo::write_products(run)?;
    let md = crate::report::montecarlo::markdown(&report, &[]);
    let review = RunReport::of(&problem, "montecarlo", &summary::montecarlo(&report));
    review.write(&md, &out, &before)?;
    let trials_csv = match shard {
        Some(s) if *s != crate::mc::Shard::WHOLE => {
            format!("trials-shard-{}-of-{}.csv", s.index, s.count)
        }
        _ => "trials.csv".to_string(),
    };
    let csv = read_csv(&out.join(trials_csv))?;
    emit(common, &report, &md, &csv, &out)?;
    log_run(&out, "montecarlo", &problem, clock);
    // A failed nominal design is a failed study (exit 1).
    if report.nominal.as_ref().is_some_and(|n| !n.converged) {
        eprintln!("{}", report.status);
        return Ok(Outcome::GoalNotMet);
    }
    Ok(Outcome::Success)
}

/// `--campaign`: into `<out>/campaign-mc/` unless `--output` names the folder.
fn campaign_montecarlo(
    common: &Common,
    problem: &Problem,
    out: PathBuf,
    options: &Options,
    overrides: &crate::mc::flow::McOverrides,
    clock: RunClock,
) -> Result<Outcome> {
    let (plan, compare) = (&options.plan, &options.compare);
    let out = if common.output.is_some() {
        out
    } else {
        out.join("campaign-mc")
    };
    identity::claim(&out, &problem.source_path, common.force)?;
    let before = PlotSnapshot::of(&out);
    let outcome = crate::commands::campaign_mc::run(problem, plan, *compare, &out, overrides)?;
    let (md, csv, boxed) = match &outcome {
        crate::commands::campaign_mc::CampaignMcOutcome::One(r) => (
            std::fs::read_to_string(&r.summary_markdown).unwrap_or_default(),
            read_csv(&out.join("campaign_trials.csv"))?,
            summary::campaign_montecarlo(r),
        ),
        crate::commands::campaign_mc::CampaignMcOutcome::Compared(c) => (
            std::fs::read_to_string(&c.summary_markdown).unwrap_or_default(),
            crate::commands::campaign_mc::comparison_csv(c),
            summary::campaign_comparison(c),
        ),
    };
    RunReport::of(problem, "montecarlo --campaign", &boxed).write(&md, &out, &before)?;
    emit(common, &outcome, &md, &csv, &out)?;
    log_run(&out, "montecarlo --campaign", problem, clock);
    Ok(Outcome::Success)
}
