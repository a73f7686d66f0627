//! The Monte Carlo verification of a chance-constrained optimum (issue 22, item 2): the
//! plan of `apsis optimize` under `[optimizer] reserve_probability = p` flown through the
//! campaign Monte Carlo ([`crate::mc::campaign_mc::fly_plan`], the same closed loop the
//! linear-covariance model of [`super::robust`] stands for), the linear model's predicted
//! sd and P beside the Monte Carlo's, and the decision. The decision (two-sided 95 %
//! Clopper-Pearson interval against `p`) and the trial count are explained in the module
//! docs of `apsis::commands::robust`, which runs this and writes
//! `robust-verification.{json,md}`.

use std::path::Path;

use serde::Serialize;

use crate::mc::campaign_mc::{campaign_settings, clopper_pearson_interval, fly_plan, Probability};
use crate::mc::flow::McOverrides;
use crate::optimize::flight_plan::{flight_plan, read_plan};
use crate::optimize::robust::LinCov;
use crate::optimize::OptimizeReport;
use crate::schema::problem::Problem;
use crate::{ApsisError, Result};

/// Fewest trials of the default verification (the 1000: a 95 % interval of
/// about +-0.6 points around a 1 % tail).
pub const MIN_TRIALS: u64 = 1000;

/// One minus the confidence of the two-sided decision interval.
pub const ALPHA: f64 = 0.05;

/// The fewest trials with which a run without a single failure verifies `p`
/// (module docs): the least `n` with `(ALPHA / 2)^(1/n) >= p`.
pub fn fewest_trials_to_verify(p: f64) -> u64 {
    let n = ((ALPHA / 2.0).ln() / p.ln()).ceil() as u64;
    // Rounding of the logarithms at an exact boundary: step to the first n that verifies.
    (n.saturating_sub(1).max(1)..)
        .find(|&n| (ALPHA / 2.0).powf(1.0 / n as f64) >= p)
        .unwrap_or(n)
}

/// The default trial count at `p` (module docs): twice [`fewest_trials_to_verify`], at
/// least [`MIN_TRIALS`], rounded up to a hundred.
pub fn default_trials(p: f64) -> u64 {
    (2 * fewest_trials_to_verify(p))
        .max(MIN_TRIALS)
        .div_ceil(100)
        * 100
}

/// The outcome of the verification (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum VerificationStatus {
    /// The decision interval's lower end is at least `p`.
    Verified,
    /// The interval contains `p`.
    Inconclusive,
    /// Its upper end is below `p`.
    Failed,
}

impl VerificationStatus {
    /// The decision for `successes` of `trials` against `p`, with the interval it used.
    pub fn decide(successes: u64, trials: u64, p: f64) -> (Self, (f64, f64)) {
        let (low, high) = clopper_pearson_interval(successes, trials, ALPHA);
        let status = if low >= p {
            Self::Verified
        } else if high < p {
            Self::Failed
        } else {
            Self::Inconclusive
        };
        (status, (low, high))
    }

    /// The status word.
    pub fn word(self) -> &'static str {
        match self {
            Self::Verified => "verified",
            Self::Inconclusive => "inconclusive",
            Self::Failed => "failed",
        }
    }
}

/// The trial count of a verification at `p`: `requested`, else [`default_trials`];
/// a count with which no run could verify `p` is refused, naming the flag.
pub fn verification_trials(p: f64, requested: Option<u64>) -> Result<u64> {
    let fewest = fewest_trials_to_verify(p);
    match requested {
        None => Ok(default_trials(p)),
        Some(n) if n < fewest => Err(ApsisError::invalid(
            "apsis optimize",
            "--verification-trials",
            n,
            format!(
                "cannot verify reserve_probability = {p}: even with no failure the 95 % \
                 Clopper-Pearson lower bound reaches p only from {fewest} trials"
            ),
        )),
        Some(n) => Ok(n),
    }
}

/// `--verification-trials` against the problem: refused without a chance constraint to
/// verify, or when too small to verify its p ([`verification_trials`]).
pub fn check_trials_flag(problem: &Problem, requested: Option<u64>) -> Result<()> {
    let Some(n) = requested else {
        return Ok(());
    };
    match problem
        .optimizer
        .as_ref()
        .and_then(|o| o.reserve_probability)
    {
        Some(p) => verification_trials(p, Some(n)).map(|_| ()),
        None => Err(ApsisError::invalid(
            &problem.source_path.display().to_string(),
            "--verification-trials",
            n,
            "there is no chance constraint to verify: the problem sets no \
             [optimizer] reserve_probability",
        )),
    }
}

/// What the verification found.
#[derive(Debug, Clone, Serialize)]
pub struct RobustVerification {
    /// Required probability.
    pub probability: f64,
    /// Required reserve, kg.
    pub reserve_kg: f64,
    /// Trials flown.
    pub trials: u64,
    /// Trials that kept the reserve.
    pub successes: u64,
    /// Seed.
    pub seed: u64,
    /// The Monte Carlo's P(reserve) with its 95 % Wilson and Clopper-Pearson intervals.
    pub monte_carlo: Probability,
    /// The interval the decision uses.
    pub decision_interval: &'static str,
    /// The fewest trials with which a failure-free run verifies p.
    pub fewest_trials_to_verify: u64,
    /// verified, inconclusive or failed (module docs).
    pub status: VerificationStatus,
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
    /// Whether the status is `verified`.
    pub verified: bool,
    /// One sentence.
    pub statement: String,
}

/// Flies the plan `out_dir/plan.json` through the campaign Monte Carlo (`requested_trials`,
/// else [`default_trials`]) and decides (module docs); `None` without a chance constraint.
pub fn fly_and_decide(
    problem: &Problem,
    out_dir: &Path,
    quiet: bool,
    requested_trials: Option<u64>,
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
    let trials = verification_trials(p, requested_trials)?;
    let flown = fly_plan(
        problem,
        flight_plan(&plan, &format!("robust optimum p = {p}"), "apsis optimize"),
        &settings,
        trials,
        settings.seed,
        quiet,
    )?;
    let (lc, reserve) = linear_model(problem, &plan)?;
    let s = &flown.summary;
    let mc = s.reserve_probability.clone();
    let (status, _) = VerificationStatus::decide(mc.successes, mc.trials, p);
    let verified = status == VerificationStatus::Verified;
    let statement = statement(p, trials, settings.seed, reserve, status, s, &lc);
    Ok(Some(RobustVerification {
        probability: p,
        reserve_kg: reserve,
        trials,
        successes: mc.successes,
        seed: settings.seed,
        monte_carlo: mc,
        decision_interval: "Clopper-Pearson 95 % (two-sided)",
        fewest_trials_to_verify: fewest_trials_to_verify(p),
        status,
        mc_margin_mean_kg: s.margin_kg.mean,
        mc_margin_sd_kg: s.margin_kg.std,
        lincov_margin_mean_kg: lc.margin_mean_kg,
        lincov_margin_sd_kg: lc.margin_sigma_kg,
        lincov_probability: lc.probability(reserve),
        verified,
        statement,
    }))
}

/// The linear model of the same plan, as the loop saw it, with the full EOL model's
/// margin as its mean; and the required reserve, kg.
fn linear_model(problem: &Problem, plan: &crate::optimize::plan::Plan) -> Result<(LinCov, f64)> {
    // The linear model of the same plan, as the loop saw it.
    let setup = crate::optimize::setup(problem)?;
    let run = setup.model.simulate(plan)?;
    let chance = setup.model.reserve.chance.as_ref().ok_or_else(|| {
        ApsisError::Numerical("reserve_probability without a chance constraint".into())
    })?;
    // The mean is the full EOL model's margin of the plan (the loop's surrogate is
    // calibrated only inside the run), as the optimizer's statement takes it.
    let mut lc = chance.of_run(&run, &setup.model.reserve)?;
    let end = crate::optimize::run::end_state(&setup.model, &run);
    lc.margin_mean_kg = setup.full_eol(&end)?.margin_kg;
    Ok((lc, setup.model.reserve.reserve_kg))
}

/// The verification's sentence: the Monte Carlo's P with its intervals against `p`, the
/// verdict, and the margin beside the linear model's prediction.
fn statement(
    p: f64,
    trials: u64,
    seed: u64,
    reserve: f64,
    status: VerificationStatus,
    s: &crate::mc::campaign_mc::PlanSummary,
    lc: &LinCov,
) -> String {
    let mc = &s.reserve_probability;
    let verdict = match status {
        VerificationStatus::Verified => "the lower end reaches p: verified".to_string(),
        VerificationStatus::Inconclusive => format!(
            "the interval contains p: inconclusive (more trials: --verification-trials, now {trials})"
        ),
        VerificationStatus::Failed => "the upper end is below p: failed".to_string(),
    };
    format!(
        "Monte Carlo verification ({trials} trials, seed {}): P(reserve {reserve} kg) = {:.4} ({}/{}; 95 % Clopper-Pearson {:.4}-{:.4}, Wilson {:.4}-{:.4}) against the required {p}: {verdict}; margin {:.3} +- {:.3} kg; the linear model predicted {:.3} +- {:.3} kg, P = {:.5} (sd {:+.1} % off the Monte Carlo's)",
        seed,
        mc.estimate,
        mc.successes,
        mc.trials,
        mc.clopper_pearson95_low,
        mc.clopper_pearson95_high,
        mc.wilson95_low,
        mc.wilson95_high,
        s.margin_kg.mean,
        s.margin_kg.std,
        lc.margin_mean_kg,
        lc.margin_sigma_kg,
        lc.probability(reserve),
        100.0 * (lc.margin_sigma_kg / s.margin_kg.std - 1.0),
    )
}

/// Amends the optimizer's status by the verification: a converged optimum keeps its word
/// only when verified; a failed verification is a goal not met (exit 1); an inconclusive
/// one says so and leaves the exit code. The verification's sentence is appended.
pub fn amend(report: &mut OptimizeReport, v: &RobustVerification) {
    let status = v.status;
    // A converged optimum keeps its word only when verified; a failed verification is a
    // goal not met (exit 1); an inconclusive one says so and leaves the exit code.
    if report.status == "converged" {
        match status {
            VerificationStatus::Verified => {}
            VerificationStatus::Inconclusive => {
                report.status = "chance-constraint-inconclusive".into();
            }
            VerificationStatus::Failed => {
                report.status = "chance-constraint-failed".into();
                report.exit_code = 1;
            }
        }
    } else if status == VerificationStatus::Failed {
        report.exit_code = 1;
    }
    report.statement = format!("{} {}", report.statement, v.statement);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `(alpha / 2)^(1/n) >= p` solved by hand: `ln 0.025 / ln 0.99 = 367.04` and
    /// `ln 0.025 / ln 0.999 = 3687.03`, so 368 and 3688 trials; one fewer does not reach p.
    #[test]
    fn fewest_trials_solve_the_failure_free_bound() {
        assert_eq!(fewest_trials_to_verify(0.99), 368);
        assert_eq!(fewest_trials_to_verify(0.999), 3688);
        for p in [0.9, 0.99, 0.999, 0.9999] {
            let n = fewest_trials_to_verify(p);
            assert!(0.025_f64.powf(1.0 / n as f64) >= p);
            assert!(0.025_f64.powf(1.0 / (n - 1) as f64) < p);
        }
        assert_eq!(default_trials(0.99), 1000);
        assert_eq!(default_trials(0.999), 7400);
    }

    /// Failure-free runs: the Clopper-Pearson lower end is `0.025^(1/n)` (closed form), so
    /// p = 0.99 is verified from 368 trials and inconclusive at 367 (the upper end is 1).
    #[test]
    fn failure_free_runs_verify_from_the_bound() {
        let (s, (low, high)) = VerificationStatus::decide(368, 368, 0.99);
        assert_eq!(s, VerificationStatus::Verified);
        // The bisection's 200 halvings leave rounding only.
        assert!((low - 0.025_f64.powf(1.0 / 368.0)).abs() < 1e-12);
        assert_eq!(high, 1.0);
        let (s, _) = VerificationStatus::decide(367, 367, 0.99);
        assert_eq!(s, VerificationStatus::Inconclusive);
    }

    /// One failure in n: the upper end solves `1 - p^n = 0.025`, `p_U = 0.975^(1/n)`
    /// (closed form; 0.9999747 at n = 1000); the lower end solves
    /// `p^n + n p^(n-1) (1 - p) = 0.025` (checked by that sum). Against p = 0.99999 the run
    /// fails, against 0.9999 it is inconclusive, against 0.99 verified.
    #[test]
    fn one_failure_against_closed_form_ends() {
        let n = 1000_u64;
        let (s, (low, high)) = VerificationStatus::decide(n - 1, n, 0.99999);
        assert_eq!(s, VerificationStatus::Failed);
        assert!((high - 0.975_f64.powf(1.0 / n as f64)).abs() < 1e-12);
        let nf = n as f64;
        let tail = low.powf(nf) + nf * low.powf(nf - 1.0) * (1.0 - low);
        assert!((tail - 0.025).abs() < 1e-9, "tail {tail} at {low}");
        assert_eq!(
            VerificationStatus::decide(n - 1, n, 0.9999).0,
            VerificationStatus::Inconclusive
        );
        assert_eq!(
            VerificationStatus::decide(n - 1, n, 0.99).0,
            VerificationStatus::Verified
        );
    }

    /// No success: the upper end is `1 - 0.025^(1/n)` (closed form): failed.
    #[test]
    fn no_success_fails() {
        let (s, (low, high)) = VerificationStatus::decide(0, 1000, 0.99);
        assert_eq!(s, VerificationStatus::Failed);
        assert_eq!(low, 0.0);
        assert!((high - (1.0 - 0.025_f64.powf(1e-3))).abs() < 1e-12);
    }

    #[test]
    fn too_few_trials_are_refused_by_flag() {
        let e = verification_trials(0.99, Some(300))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--verification-trials") && e.contains("368"),
            "{e}"
        );
        assert_eq!(verification_trials(0.99, Some(368)).unwrap(), 368);
        assert_eq!(verification_trials(0.99, None).unwrap(), 1000);
    }
}
