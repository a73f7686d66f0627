//! The Monte Carlo verification of a chance-constrained optimum (issue 22, item 2):
//! after `apsis optimize` converges under `[optimizer] reserve_probability = p`, the plan
//! is flown through the campaign Monte Carlo ([`crate::mc::campaign_mc::fly_plan`], the
//! same closed loop the linear-covariance model of [`crate::optimize::robust`] stands for)
//! with at least [`MIN_TRIALS`] trials. The status stays `converged` only if the 95 %
//! Wilson interval of `P(margin >= reserve)` reaches `p`; the report puts the linear
//! model's predicted sd and P beside the Monte Carlo's.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::io::atomic::write_atomic_str;
use crate::io::problem::Problem;
use crate::mc::campaign_mc::{campaign_settings, fly_plan, Probability};
use crate::mc::flow::McOverrides;
use crate::optimize::flight_plan::{flight_plan, read_plan};
use crate::optimize::OptimizeReport;
use crate::{ApsisError, Result};

/// Fewest trials of the verification (the 1000: a 95 % interval of about +-0.6
/// points around a 1 % tail).
pub const MIN_TRIALS: u64 = 1000;

/// What the verification found.
#[derive(Debug, Clone, Serialize)]
pub struct RobustVerification {
    /// Required probability.
    pub probability: f64,
    /// Required reserve, kg.
    pub reserve_kg: f64,
    /// Trials flown.
    pub trials: u64,
    /// Seed.
    pub seed: u64,
    /// The Monte Carlo's P(reserve) with its intervals.
    pub monte_carlo: Probability,
    /// Monte Carlo margin mean and sd, kg.
    pub mc_margin_mean_kg: f64,
    /// See `mc_margin_mean_kg`.
    pub mc_margin_sd_kg: f64,
    /// Linear model: margin mean (nominal, loop model) and sd, kg, and its P.
    pub lincov_margin_mean_kg: f64,
    /// See `lincov_margin_mean_kg`.
    pub lincov_margin_sd_kg: f64,
    /// See `lincov_margin_mean_kg`.
    pub lincov_probability: f64,
    /// Whether the 95 % Wilson interval reaches p.
    pub verified: bool,
    /// One sentence.
    pub statement: String,
}

/// Flies the plan `out_dir/plan.json` of `report` (module docs) and amends the report's
/// status; writes `robust-verification.{json,md}`.
pub fn verify(
    problem: &Problem,
    report: &mut OptimizeReport,
    out_dir: &Path,
    quiet: bool,
) -> Result<Option<RobustVerification>> {
    let Some(p) = problem
        .optimizer
        .as_ref()
        .and_then(|o| o.reserve_probability)
    else {
        return Ok(None);
    };
    let plan = read_plan(&out_dir.join("plan.json"), problem)?;
    let settings = campaign_settings(
        problem,
        &McOverrides {
            trials: None,
            seed: None,
            shard: None,
            quiet,
        },
    )?;
    let trials = settings.trials.max(MIN_TRIALS);
    let flown = fly_plan(
        problem,
        flight_plan(&plan, &format!("robust optimum p = {p}"), "apsis optimize"),
        &settings,
        trials,
        settings.seed,
        quiet,
    )?;
    // The linear model of the same plan, as the loop saw it.
    let setup = crate::optimize::setup(problem)?;
    let run = setup.model.simulate(&plan)?;
    let chance = setup.model.reserve.chance.as_ref().ok_or_else(|| {
        ApsisError::Numerical("reserve_probability without a chance constraint".into())
    })?;
    // The mean is the full EOL model's margin of the plan (the loop's surrogate is
    // calibrated only inside the run), as the optimizer's statement takes it.
    let mut lc = chance.of_run(&run, &setup.model.reserve)?;
    let end = run
        .burns
        .last()
        .and_then(|b| b.end_state)
        .unwrap_or(setup.model.initial);
    lc.margin_mean_kg = setup.full_eol(&end)?.margin_kg;
    let reserve = setup.model.reserve.reserve_kg;
    let s = &flown.summary;
    let mc = s.reserve_probability.clone();
    let verified = mc.wilson95_high >= p;
    let statement = format!(
        "Monte Carlo verification ({trials} trials, seed {}): P(reserve {reserve} kg) = {:.4} (95 % Wilson {:.4}-{:.4}, Clopper-Pearson {:.4}-{:.4}) against the required {p}: {}; margin {:.3} +- {:.3} kg; the linear model predicted {:.3} +- {:.3} kg, P = {:.5} (sd {:+.1} % off the Monte Carlo's)",
        settings.seed,
        mc.estimate,
        mc.wilson95_low,
        mc.wilson95_high,
        mc.clopper_pearson95_low,
        mc.clopper_pearson95_high,
        if verified { "the interval reaches p (verified)" } else { "the interval does NOT reach p" },
        s.margin_kg.mean,
        s.margin_kg.std,
        lc.margin_mean_kg,
        lc.margin_sigma_kg,
        lc.probability(reserve),
        100.0 * (lc.margin_sigma_kg / s.margin_kg.std - 1.0),
    );
    let v = RobustVerification {
        probability: p,
        reserve_kg: reserve,
        trials,
        seed: settings.seed,
        monte_carlo: mc,
        mc_margin_mean_kg: s.margin_kg.mean,
        mc_margin_sd_kg: s.margin_kg.std,
        lincov_margin_mean_kg: lc.margin_mean_kg,
        lincov_margin_sd_kg: lc.margin_sigma_kg,
        lincov_probability: lc.probability(reserve),
        verified,
        statement,
    };
    if !verified && report.status == "converged" {
        report.status = "chance-constraint-not-verified".into();
        report.exit_code = 1;
    }
    report.statement = format!("{} {}", report.statement, v.statement);
    // optimize.json was written before the verification: re-written with the amended status.
    let amended = serde_json::to_string_pretty(&*report)
        .map_err(|e| ApsisError::Numerical(format!("optimize JSON: {e}")))?;
    write_atomic_str(&out_dir.join("optimize.json"), &(amended + "\n"))?;
    let json = serde_json::to_string_pretty(&v)
        .map_err(|e| ApsisError::Numerical(format!("verification JSON: {e}")))?;
    write_atomic_str(&out_dir.join("robust-verification.json"), &(json + "\n"))?;
    let mut md = String::from("# Chance-constrained reserve: Monte Carlo verification\n\n");
    let _ = writeln!(md, "{}.\n", v.statement);
    write_atomic_str(&out_dir.join("robust-verification.md"), &md)?;
    Ok(Some(v))
}
