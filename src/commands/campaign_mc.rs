//! `apsis montecarlo --campaign`: which plans to fly, and the side-by-side table.
//!
//! - no `--plan`: the problem's own plan, its deterministic optimum when it has an
//!   `[optimizer]` table (optimized in the run), else its hand `[campaign]`;
//! - `--plan PLAN.json` (repeatable): the written plans, each checked against the problem
//!   before anything runs ([`crate::optimize::flight_plan::read_plan`]);
//! - `--compare`: the problem's own plans first (the hand design, and the optimum when
//!   the problem has an `[optimizer]`), then every `--plan`, in one table.
//!
//! Every plan is flown with the same `[montecarlo]` settings, seed and trial count, so
//! trial `i` draws the same errors in every plan (common random numbers, see
//! [`crate::mc::campaign_mc::CampaignStudy::trial`]): the differences in the table are
//! the plans', not the draws'.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::files::atomic::write_atomic_str;
use crate::mc::campaign_mc::CampaignTrial;
use crate::mc::campaign_mc::{
    campaign_of, campaign_settings, run_plan_montecarlo, CampaignMcReport, PlanSummary,
};
use crate::mc::campaign_plan::FlightPlan;
use crate::mc::flow::McOverrides;
use crate::optimize::flight_plan::{flight_plan, read_plan};
use crate::report::plot::{xy_plot_svg, Series, SeriesStyle};
use crate::schema::montecarlo_campaign::CampaignMcSettings;
use crate::schema::problem::Problem;
use crate::{ApsisError, Result};

/// What `montecarlo --campaign` ran: one plan's report, or several side by side.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum CampaignMcOutcome {
    /// One plan.
    One(Box<CampaignMcReport>),
    /// Several plans with the same draws.
    Compared(Comparison),
}

/// Several plans flown with the same draws.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// Problem name.
    pub problem: Option<String>,
    /// Trials per plan.
    pub trials: u64,
    /// Seed (the same draws for every plan).
    pub seed: u64,
    /// One row per plan, in the order flown.
    pub plans: Vec<PlanSummary>,
    /// Each plan's own report folder.
    pub folders: Vec<String>,
    /// `comparison.md`.
    pub summary_markdown: String,
}

/// The problem's own plans: the hand design, and the deterministic optimum when the
/// problem has an `[optimizer]` (`optimum_only`: that one alone).
fn own_plans(
    problem: &Problem,
    settings: &CampaignMcSettings,
    optimum_only: bool,
) -> Result<Vec<FlightPlan>> {
    let ctx = problem.source_path.display().to_string();
    let config = campaign_of(problem)?;
    let mut plans = Vec::new();
    if !(optimum_only && problem.optimizer.is_some()) {
        plans.push(FlightPlan::from_campaign(
            &config,
            &settings.calibration.burns,
            &ctx,
        )?);
    }
    if problem.optimizer.is_some() {
        let setup = crate::optimize::setup(problem)?;
        let seed = setup.seed()?;
        let (opt, _) = crate::optimize::optimize_multistart(&setup, &seed)?;
        // A problem with `reserve_probability` optimizes under the chance constraint.
        let label = match setup.config.reserve_probability {
            Some(p) => format!("robust optimum p = {p}"),
            None => "deterministic optimum".to_string(),
        };
        plans.push(flight_plan(
            &opt.plan,
            &label,
            &format!(
                "the {label} of {ctx}'s [optimizer], optimized in this run \
                 (status {:?}, {:.4} kg planned)",
                opt.status, opt.run.total_fuel_kg
            ),
        ));
    }
    Ok(plans)
}

/// A short label for a plan file: its folder and name, `fermi-2022-optimized/plan.json`.
fn file_label(path: &Path) -> String {
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    match path
        .parent()
        .and_then(|p| p.file_name())
        .map(|s| s.to_string_lossy().into_owned())
    {
        Some(dir) => format!("{dir}/{name}"),
        None => name,
    }
}

/// Run `montecarlo --campaign` (module docs) into `out`.
pub fn run(
    problem: &Problem,
    plan_files: &[PathBuf],
    compare: bool,
    out: &Path,
    overrides: &McOverrides,
) -> Result<CampaignMcOutcome> {
    let settings = campaign_settings(problem, overrides)?;
    settings.validate(
        problem
            .campaign
            .as_ref()
            .map_or(0, |c| c.burns.len())
            .max(1),
    )?;
    let mut plans = plans_to_fly(problem, plan_files, compare, &settings)?;
    if plans.len() == 1 {
        let plan = plans.remove(0);
        let (mut r, trials) = run_plan_montecarlo(problem, plan, &settings, out, overrides.quiet)?;
        crate::report::montecarlo_campaign::write_products(&mut r, &trials, out)?;
        return Ok(CampaignMcOutcome::One(Box::new(r)));
    }
    let mut rows = Vec::new();
    let mut folders = Vec::new();
    let mut curves = Vec::new();
    for (k, plan) in plans.into_iter().enumerate() {
        let dir = out.join(plan_folder(k, &plan.label));
        let (mut r, trials) = run_plan_montecarlo(problem, plan, &settings, &dir, overrides.quiet)?;
        crate::report::montecarlo_campaign::write_products(&mut r, &trials, &dir)?;
        curves.push(margin_cdf(&r.plan.label, &trials));
        rows.push(r.plan);
        folders.push(dir.display().to_string());
    }
    std::fs::create_dir_all(out).map_err(|e| ApsisError::io(out, e))?;
    let md_path = out.join("comparison.md");
    let cmp = Comparison {
        problem: problem.name.clone(),
        trials: settings.trials,
        seed: settings.seed,
        plans: rows,
        folders,
        summary_markdown: md_path.display().to_string(),
    };
    let json = serde_json::to_string_pretty(&cmp)
        .map_err(|e| ApsisError::Numerical(format!("comparison JSON: {e}")))?;
    write_atomic_str(&out.join("comparison.json"), &(json + "\n"))?;
    if let Some(first) = cmp.plans.first() {
        write_margin_cdfs(out, first.required_reserve_kg, curves)?;
    }
    write_atomic_str(&md_path, &comparison_markdown(&cmp))?;
    Ok(CampaignMcOutcome::Compared(cmp))
}

/// The plans to fly: the problem's own (when no plan file is given, or with
/// `--compare`; [`own_plans`]), then the written plans, every one read and checked
/// before any trial runs.
fn plans_to_fly(
    problem: &Problem,
    plan_files: &[PathBuf],
    compare: bool,
    settings: &CampaignMcSettings,
) -> Result<Vec<FlightPlan>> {
    // Every written plan is read and checked before any trial runs.
    let mut written = Vec::new();
    for p in plan_files {
        let plan = read_plan(p, problem)?;
        written.push(flight_plan(
            &plan,
            &file_label(p),
            &format!("the written plan {}", p.display()),
        ));
    }
    let mut plans = if plan_files.is_empty() || compare {
        own_plans(problem, settings, !compare)?
    } else {
        Vec::new()
    };
    plans.extend(written);
    Ok(plans)
}

/// The folder of the `k`-th plan (from 0) of a comparison: its number from 1 and its
/// label with every character but ASCII letters and digits made `-`.
fn plan_folder(k: usize, label: &str) -> String {
    let slug: String = label
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    format!("{}-{}", k + 1, slug.trim_matches('-'))
}

/// The plans' margin distributions on one plot, with the required reserve
/// (`comparison_margin_cdf.svg`).
fn write_margin_cdfs(out: &Path, reserve: f64, mut curves: Vec<Series>) -> Result<()> {
    curves.push(Series {
        label: format!("required reserve {reserve} kg"),
        x: vec![reserve, reserve],
        y: vec![0.0, 1.0],
        style: SeriesStyle::Line,
    });
    let svg = xy_plot_svg(
        "End-of-life margin, empirical distribution per plan (same draws)",
        "margin (kg)",
        "fraction of trials with a smaller margin",
        &curves,
    )?;
    write_atomic_str(&out.join("comparison_margin_cdf.svg"), &svg)
}

/// The side-by-side table.
pub fn comparison_markdown(c: &Comparison) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Campaign Monte Carlo, plans side by side: {}\n\n\
         {} trials per plan, seed {}: trial i draws the same thrust scale, burn errors and \
         measurement noise in every plan (common random numbers), so the rows differ by the \
         plans alone. P with 95 % Wilson and Clopper-Pearson (exact) intervals.\n",
        c.problem.as_deref().unwrap_or("campaign"),
        c.trials,
        c.seed
    );
    let reserve = c.plans.first().map_or(0.0, |p| p.required_reserve_kg);
    let tol = c.plans.first().map_or(0.0, |p| p.orbit.tolerance_km);
    let _ = writeln!(
        s,
        "| plan | nominal fuel (kg) | fuel mean (kg) | P(margin >= {reserve} kg) | Wilson 95 % | Clopper-Pearson 95 % | margin mean (kg) | margin 1 % (kg) | margin min (kg) | P(orbit within {tol} km) | Wilson 95 % |\n\
         |---|---|---|---|---|---|---|---|---|---|---|"
    );
    for p in &c.plans {
        let v = cells(p);
        let _ = writeln!(
            s,
            "| {} | {:.3} | {:.3} | {:.4} ({}/{}) | {:.4}-{:.4} | {:.4}-{:.4} | {:.3} | {:.3} | {:.3} | {:.4} | {:.4}-{:.4} |",
            p.label,
            v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], v[9], v[10], v[11], v[12], v[13], v[14]
        );
    }
    let _ = writeln!(
        s,
        "\nPlot: `comparison_margin_cdf.svg` (each plan's margins, sorted, against the \
         fraction of trials).\n\nPlans:\n"
    );
    for (p, f) in c.plans.iter().zip(&c.folders) {
        let _ = writeln!(s, "- **{}**: {}; report in `{f}`", p.label, p.source);
    }
    s
}

/// The side-by-side table as CSV (`--format csv`).
pub fn comparison_csv(c: &Comparison) -> String {
    let mut s = String::from(
        "plan,nominal_fuel_kg,fuel_mean_kg,p_reserve,reserve_successes,trials,wilson95_low,wilson95_high,clopper_pearson95_low,clopper_pearson95_high,margin_mean_kg,margin_p01_kg,margin_min_kg,p_orbit,orbit_wilson95_low,orbit_wilson95_high\n",
    );
    for p in &c.plans {
        let v: Vec<String> = cells(p).iter().map(|x| x.to_string()).collect();
        let _ = writeln!(s, "\"{}\",{}", p.label.replace('"', "'"), v.join(","));
    }
    s
}

/// The empirical distribution function of the trials' margins: the sorted margins
/// against `i / n`.
fn margin_cdf(label: &str, trials: &[CampaignTrial]) -> Series {
    let mut x: Vec<f64> = trials.iter().map(|t| t.margin_kg).collect();
    x.sort_by(f64::total_cmp);
    let n = x.len().max(1) as f64;
    let y = (0..x.len()).map(|i| (i + 1) as f64 / n).collect();
    Series {
        label: label.into(),
        x,
        y,
        style: SeriesStyle::Line,
    }
}

/// One plan's numbers, in the table's column order (the label aside): nominal fuel, fuel
/// mean, P(reserve), its successes and trials, Wilson and Clopper-Pearson ends, margin
/// mean, 1st percentile and minimum, P(orbit) and its Wilson ends.
fn cells(p: &PlanSummary) -> [f64; 15] {
    let r = &p.reserve_probability;
    let o = &p.orbit.probability;
    [
        p.nominal_campaign_fuel_kg,
        p.campaign_fuel_kg.mean,
        r.estimate,
        r.successes as f64,
        r.trials as f64,
        r.wilson95_low,
        r.wilson95_high,
        r.clopper_pearson95_low,
        r.clopper_pearson95_high,
        p.margin_kg.mean,
        p.margin_quantiles_kg.p01,
        p.margin_quantiles_kg.min,
        o.estimate,
        o.wilson95_low,
        o.wilson95_high,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// "Hand design (v2)" keeps its letters and digits; the space and parentheses
    /// become `-` and the trailing one is trimmed.
    #[test]
    fn plan_folders_are_numbered_slugs() {
        assert_eq!(plan_folder(0, "Hand design (v2)"), "1-Hand-design--v2");
        assert_eq!(plan_folder(2, "optimum"), "3-optimum");
    }
}
