//! Fuel-optimal orbit-raise campaigns by sequential convex programming (issue 5).
//!
//! ## The problem
//! For a campaign of `N` burns whose types and order come from a template (the paper's
//! Table 2, or one picked from the start and target orbits, [`seed`]), choose each burn's
//! epoch and duration `p = (phi_k, d_k)` ([`plan`]) to
//!
//! ```text
//! minimise    fuel(p)
//! subject to  final mean orbit = target                    (a, and e vector or a e)
//!             band_min <= post-burn mean perigee,  post-burn mean apogee <= band_max
//!             usable fuel after - deorbit fuel(final orbit) >= reserve (9 kg)
//!             d_min,k <= d_k <= d_max,k   (calibration burns: at most their template duration)
//!             ignition_{k+1} >= cut-off_k + checkout,  campaign window
//! ```
//!
//! where every function value is a full-fidelity simulation of the whole campaign with fixed
//! burns ([`problem`]). The SCvx engine ([`crate::scp`]) linearises by parallel central
//! differences (re-propagating only from the perturbed burn on, through the segment cache),
//! with secant updates of them at up to [`setup::JACOBIAN_UPDATES`] accepted iterates in a
//! row (convergence is declared on computed differences only),
//! solves the trust-region subproblem with Clarabel and accepts or rejects on the exact
//! penalty. Every candidate the engine would accept is first re-flown by an independent
//! integrator ([`verify::verify_iterate`], the engine's hook); one that disagrees with the
//! chain is rejected and the trust region shrinks.
//!
//! ## Sequence of a run ([`optimize`])
//! 1. Seed from impulsive apsidal steps ([`seed::impulsive_seed`]).
//! 2. Calibrate the deorbit surrogate against the full EOL model ([`crate::eol::deorbit`],
//!    four targeted finite burns) at the seed: the loop uses the cheap surrogate plus that
//!    bias ([`problem::ImpulsiveDeorbit`]).
//! 3. SCvx. If the full EOL model then shows the reserve violated, re-calibrate and resume
//!    (at most `max_surrogate_updates` times).
//! 4. Verify the loop's plan in full ([`verify::verify_plan`]: re-flown by DOP853 at 1e-12
//!    from the initial state, the band measured along the whole trajectory, the final orbit
//!    and reserve against the stated goals, every burn re-designed by the single-burn
//!    corrector to the stated target). Polish each goal burn with the single-burn targeter
//!    ([`crate::targeter::design_burn`]) on its post-burn mean apsis altitude (the target's for
//!    the last burn controlling each apsis) and verify the polished plan the same way; it is
//!    kept if it meets every constraint and passes, else the verified plan before polish is
//!    returned and the report says why. `verified` in the report is that verification's
//!    verdict.
//! 5. The final plan is re-simulated continuously with thrust sampling (the evaluate
//!    document, thrust histories) and its end of life with the full model; the independent
//!    lower bound ([`bound`]) and, when the template is a hand design, its own evaluation
//!    (`apsis evaluate`) are reported beside it, with the plan optimized (and verified) to
//!    the hand design's own final orbit.

pub mod bound;
pub mod calibration;
pub mod flight_plan;
pub mod jacobian;
pub mod model;
pub mod multistart;
pub mod output;
pub mod plan;
pub mod polish;
pub mod problem;
pub mod program;
pub mod progress;
pub mod report;
pub mod robust;
pub mod robust_verify;
pub mod run;
pub mod schedule;
pub mod screen;
pub mod seed;
pub mod setup;
pub mod status;
pub mod trade;
pub mod verify;
pub mod windows;

pub use multistart::{optimize_multistart, StartSummary};
pub use polish::PolishRecord;
pub use report::{
    hand_design, plan_rows, report, Baseline, Comparison, OptimizeReport, PlanRow, Timing,
};
pub use run::{optimize, IterationLog, Optimized};
pub use setup::{setup, Setup};
pub use status::{binding_constraints, final_status, physical_violation, violated_constraints};
pub use verify::{verify_plan, Verification};

use std::path::Path;
use std::time::Instant;

use crate::schema::problem::Problem;
use crate::Result;

/// `apsis optimize FILE`: optimize the campaign of `problem` and write the data products
/// into `out_dir` (see [`output::write_data`]; the rendered ones are
/// [`crate::report::optimize::write_products`]'s).
pub fn run_optimize(problem: &Problem, out_dir: &Path) -> Result<OptimizeReport> {
    run_optimize_observed(problem, out_dir, progress::Observer::default())
}

/// [`run_optimize`], telling `observer` of the starts, iterations and phases.
pub fn run_optimize_observed(
    problem: &Problem,
    out_dir: &Path,
    observer: progress::Observer,
) -> Result<OptimizeReport> {
    let clock = Instant::now();
    let mut setup = setup(problem)?;
    setup.observer = observer;
    let (setup, opt, starts, alternatives, hand) = if schedule::searches(&setup) {
        let s = schedule::search(&setup)?;
        (s.setup, s.opt, s.starts, s.alternatives, None)
    } else {
        let seed = setup.seed()?;
        // The hand design (`apsis evaluate`, one core) beside the optimization.
        let (found, hand) = rayon::join(
            || optimize_multistart(&setup, &seed),
            || report::hand_design(&setup),
        );
        let (opt, starts) = found?;
        (setup, opt, starts, Vec::new(), Some(hand))
    };
    setup.observer.emit(&progress::Event::Phase(
        "checking the plan with the full model and the hand design".into(),
    ));
    let mut report = report::report_with(&setup, &opt, clock, hand)?;
    report.starts = starts;
    // The schedule rules, checked on the flown burns, when the problem sets any beyond the
    // checkout interval.
    let has_rules = !alternatives.is_empty()
        || !setup.model.windows.is_empty()
        || setup.config.schedule != crate::schema::optimizer::ScheduleConfig::default()
        || setup
            .template
            .burns
            .iter()
            .any(|b| b.wait_after_s != Some(setup.model.checkout_s));
    if has_rules {
        let compliance = schedule::check(&setup, &opt.plan)?;
        let compliant = compliance.iter().all(|c| c.compliant);
        if !compliant && report.exit_code == 0 {
            report.status = "infeasible".into();
            report.exit_code = 1;
            report.statement = format!(
                "{}. The flown burns break an operational rule (schedule section)",
                report.statement
            );
        }
        report.schedule = Some(schedule::ScheduleSummary {
            alternatives,
            rules: schedule::rule_lines(&setup),
            compliance,
            compliant,
        });
    }
    setup
        .observer
        .emit(&progress::Event::Phase("writing the products".into()));
    output::write_data(&setup, &opt, &report, out_dir)?;
    Ok(report)
}
