//! The Monte Carlo verification of a chance-constrained optimum (issue 22, item 2):
//! after `apsis optimize` converges under `[optimizer] reserve_probability = p`, the plan
//! is flown through the campaign Monte Carlo ([`crate::mc::campaign_mc::fly_plan`], the
//! same closed loop the linear-covariance model of [`crate::optimize::robust`] stands for).
//! The report puts the linear model's predicted sd and P beside the Monte Carlo's. The
//! flight and the decision are [`crate::optimize::robust_verify`]'s; this runner amends the
//! optimizer's report and writes `robust-verification.{json,md}`.
//!
//! # The decision
//! With `x` of `n` trials keeping the reserve, the decision interval is the two-sided 95 %
//! Clopper-Pearson (1934) interval `[p_L, p_U]` ([`crate::mc::campaign_mc::clopper_pearson_interval`]): exact, its
//! coverage is at least 95 % whatever the true probability (Wilson's is 95 % only on
//! average and can fall below it near 0 and 1, where a reserve probability lives). The
//! plan is
//! - **verified** when `p_L >= p`: the data exclude any probability below `p` at the
//!   one-sided 97.5 % level;
//! - **failed** when `p_U < p`: they exclude `p` and everything above it (exit 1);
//! - **inconclusive** otherwise: the interval contains `p`, more trials are needed.
//!
//! # How many trials
//! Even with no failure at all the plan can be verified only if `n` is large enough: at
//! `x = n` the lower end is `(alpha / 2)^(1/n)`, so `p_L >= p` needs
//! `n >= ln(alpha / 2) / ln(p)`, about `3.69 / (1 - p)` ([`crate::optimize::robust_verify::fewest_trials_to_verify`]: 368
//! at `p = 0.99`, 3688 at `p = 0.999`). A plan whose true probability is just above `p`
//! has failures and needs more, so the default ([`crate::optimize::robust_verify::default_trials`]) is twice that bound
//! and at least [`crate::optimize::robust_verify::MIN_TRIALS`], rounded up to a hundred: 1000 at `p = 0.99`, 7400 at
//! `p = 0.999`. `apsis optimize --verification-trials N` sets it; a count with which even
//! a failure-free run could not verify `p` is refused (exit 2).

use std::path::Path;

use crate::files::atomic::write_atomic_str;
use crate::optimize::robust_verify::{amend, fly_and_decide, RobustVerification};
use crate::optimize::OptimizeReport;
use crate::schema::problem::Problem;
use crate::{ApsisError, Result};

/// Flies the plan `out_dir/plan.json` of `report` (module docs) and amends the report's
/// status; writes `robust-verification.{json,md}`.
pub fn verify(
    problem: &Problem,
    report: &mut OptimizeReport,
    out_dir: &Path,
    quiet: bool,
    requested_trials: Option<u64>,
) -> Result<Option<RobustVerification>> {
    let Some(v) = fly_and_decide(problem, out_dir, quiet, requested_trials)? else {
        return Ok(None);
    };
    amend(report, &v);
    // optimize.json was written before the verification: re-written with the amended status.
    let amended = serde_json::to_string_pretty(&*report)
        .map_err(|e| ApsisError::Numerical(format!("optimize JSON: {e}")))?;
    write_atomic_str(&out_dir.join("optimize.json"), &(amended + "\n"))?;
    let json = serde_json::to_string_pretty(&v)
        .map_err(|e| ApsisError::Numerical(format!("verification JSON: {e}")))?;
    write_atomic_str(&out_dir.join("robust-verification.json"), &(json + "\n"))?;
    write_atomic_str(
        &out_dir.join("robust-verification.md"),
        &crate::report::optimize::robust_markdown(&v),
    )?;
    Ok(Some(v))
}
