//! How a run ended, in words and in one status (issue 10, item 6): the engine's status,
//! the violated and binding constraints by name with their physical size, the reserve
//! sentence of the full end-of-life model, and [`final_status`], which reconciles the loop's
//! status with the re-simulated final plan so that the statement, the exit code and the
//! report's `constraint_violations` never disagree.

use super::problem::{CampaignRun, Scaling};
use super::program::CampaignProblem;
use super::{Optimized, Setup};
use crate::campaign::report::CampaignReport;
use crate::eol::EolReport;
use crate::scp::{self, ScpOutcome, ScpStatus};

/// The physical size of a residual: the reserve constraint is scaled by the fuel unit of
/// `scaling`, every other one (altitudes, `a e`) by its altitude unit.
pub fn physical_violation(scaling: &Scaling, name: &str, residual: f64) -> (f64, &'static str) {
    if name.starts_with("end-of-life reserve") {
        (residual * scaling.fuel_unit_kg, "kg")
    } else {
        (residual * scaling.alt_unit_km, "km")
    }
}

/// Names and physical sizes of every violated constraint of an evaluation, worst first.
pub fn violated_constraints(
    problem: &CampaignProblem,
    eval: &scp::Evaluation,
    tol: f64,
) -> Vec<(String, f64, &'static str)> {
    use scp::ScpProblem;
    let mut out = Vec::new();
    for (n, h) in problem.equality_names().iter().zip(&eval.equalities) {
        if h.abs() > tol {
            let (v, u) = physical_violation(&problem.model.scaling, n, h.abs());
            out.push((n.clone(), v, u));
        }
    }
    for (n, g) in problem.inequality_names().iter().zip(&eval.inequalities) {
        if *g > tol {
            let (v, u) = physical_violation(&problem.model.scaling, n, *g);
            out.push((n.clone(), v, u));
        }
    }
    out.sort_by(|a, b| b.1.total_cmp(&a.1));
    out
}

/// The report's name of an engine status.
pub fn status_name(s: &ScpStatus) -> &'static str {
    match s {
        ScpStatus::Converged => "converged",
        ScpStatus::MaxIterations => "max-iterations",
        ScpStatus::Infeasible { .. } => "infeasible",
        ScpStatus::TrustRegionCollapsed => "trust-region-collapsed",
        ScpStatus::SolverFailure { .. } => "solver-failure",
        ScpStatus::EvaluationFailure { .. } => "evaluation-failure",
    }
}

/// The sentence that says how a run ended and, if a constraint cannot be met, which and by
/// how much.
pub(crate) fn statement(
    problem: &CampaignProblem,
    outcome: &ScpOutcome,
    run: &CampaignRun,
    eol: &EolReport,
    setup: &Setup,
) -> String {
    let tol = setup.scp.tol_feasibility;
    let violated = violated_constraints(problem, &outcome.evaluation, tol);
    let list = |v: &[(String, f64, &str)]| {
        v.iter()
            .map(|(n, x, u)| format!("`{n}` is missed by {x:.3} {u}"))
            .collect::<Vec<_>>()
            .join("; ")
    };
    let reserve = model_reserve_sentence(setup, run, eol);
    let binding = binding_constraints(problem, &outcome.evaluation, tol);
    let binding = if binding.is_empty() {
        String::new()
    } else {
        format!(" Binding at that point: {}.", binding.join("; "))
    };
    match &outcome.status {
        ScpStatus::Converged => format!(
            "converged in {} iterations: fuel {:.4} kg, final mean orbit {:.3} x {:.3} km, every constraint met; {reserve}",
            outcome.iterations.len(),
            run.total_fuel_kg,
            run.final_orbit.perigee_alt_km,
            run.final_orbit.apogee_alt_km
        ),
        ScpStatus::Infeasible { constraint, violation } => {
            let (v, u) = physical_violation(&problem.model.scaling, constraint, *violation);
            format!(
                "infeasible: `{constraint}` cannot be met: it is missed by {v:.3} {u} at the best compromise \
                 the optimizer found; all violations: {}.{binding} {reserve}",
                list(&violated)
            )
        }
        other => {
            let base = format!("{} after {} iterations", status_name(other), outcome.iterations.len());
            if violated.is_empty() {
                format!("{base}: the last iterate meets every constraint (fuel {:.4} kg); {reserve}", run.total_fuel_kg)
            } else {
                format!("{base}: {}.{binding} {reserve}", list(&violated))
            }
        }
    }
}

/// Inequalities active (within `tol` of their bound, not violated) at an evaluation, with
/// their slack in physical units.
pub fn binding_constraints(
    problem: &CampaignProblem,
    eval: &scp::Evaluation,
    tol: f64,
) -> Vec<String> {
    use scp::ScpProblem;
    problem
        .inequality_names()
        .iter()
        .zip(&eval.inequalities)
        .filter(|(_, g)| g.abs() <= 10.0 * tol)
        .map(|(n, g)| {
            let (v, u) = physical_violation(&problem.model.scaling, n, *g);
            format!("`{n}` ({v:+.3} {u})")
        })
        .collect()
}

/// The full EOL model's reserve in one clause.
fn model_reserve_sentence(setup: &Setup, run: &CampaignRun, eol: &EolReport) -> String {
    let need = setup.model.reserve.reserve_kg;
    if let Some(chance) = &setup.model.reserve.chance {
        return chance_sentence(setup, chance, run, eol);
    }
    if eol.margin_kg >= need - 1e-6 {
        format!(
            "full EOL model: {:.3} kg usable after a {:.3} kg deorbit (reserve {need} kg met)",
            eol.margin_kg, eol.deorbit_fuel_kg
        )
    } else {
        format!(
            "full EOL model: {:.3} kg usable after a {:.3} kg deorbit: the {need} kg reserve is short by {:.3} kg",
            eol.margin_kg,
            eol.deorbit_fuel_kg,
            need - eol.margin_kg
        )
    }
}

/// The chance-constrained reserve of a run: the probability the linear model gives the
/// full EOL model's margin, and the margin `reserve + z sd` the probability needs.
fn chance_sentence(
    setup: &Setup,
    chance: &super::robust::ChanceConstraint,
    run: &CampaignRun,
    eol: &EolReport,
) -> String {
    let need = setup.model.reserve.reserve_kg;
    match chance.of_run(run, &setup.model.reserve) {
        Ok(lc) => {
            let sd = lc.margin_sigma_kg;
            let mut lc_full = lc.clone();
            lc_full.margin_mean_kg = eol.margin_kg;
            let reached = lc_full.probability(need);
            let required = need + chance.z * sd;
            // The probability belongs to the orbit the plan reaches: on a plan that misses
            // the target it is not the chance constraint of the problem met.
            let t = &setup.model.target;
            let o = &run.final_orbit;
            let missed = (o.perigee_alt_km - t.perigee_alt_km).abs() > t.tolerance_km
                || (o.apogee_alt_km - t.apogee_alt_km).abs() > t.tolerance_km;
            let verdict = if missed {
                format!(
                    "NOT met: this holds at the plan's final orbit {:.3} x {:.3} km, which misses \
                     the {:.3} x {:.3} km target; no plan found reaches the target with P >= {}",
                    o.perigee_alt_km,
                    o.apogee_alt_km,
                    t.perigee_alt_km,
                    t.apogee_alt_km,
                    chance.probability
                )
            } else if eol.margin_kg >= required - 1e-6 {
                "met".to_string()
            } else {
                format!("NOT met: the margin would need to be {required:.3} kg")
            };
            format!(
                "full EOL model: {:.3} kg usable after a {:.3} kg deorbit; linear covariance: margin sd {sd:.3} kg, \
                 P(reserve {need} kg) = {reached:.5} against the required {} (margin needed {required:.3} kg: {verdict})",
                eol.margin_kg, eol.deorbit_fuel_kg, chance.probability
            )
        }
        Err(e) => format!("the linear covariance of the margin failed: {e}"),
    }
}

/// The status and statement of a finished run, from the loop's status AND the
/// re-simulated final plan (`evaluation`), so that the statement, the exit code and the
/// report's `constraint_violations` never disagree: a loop that converged on a plan whose
/// re-simulation breaks a constraint (or that failed verification) is not `converged`.
pub fn final_status(opt: &Optimized, evaluation: &CampaignReport) -> (String, String) {
    let loop_status = status_name(&opt.status).to_string();
    let mut broken: Vec<String> = evaluation
        .constraint_violations
        .iter()
        .map(|v| format!("{}: {}: {}", v.burn_name, v.constraint, v.message))
        .collect();
    broken.extend(evaluation.band_violations.iter().map(|v| {
        format!(
            "{} ({}): {} {} km: {:.3} km from {}",
            v.burn_name, v.phase, v.constraint, v.limit_km, v.altitude_km, v.epoch_utc
        )
    }));
    let unverified = opt.verification.as_ref().is_some_and(|v| !v.passed);
    let base = match &opt.polish_note {
        Some(note) => format!("{}. Polish: {note}", opt.statement),
        None => opt.statement.clone(),
    };
    if broken.is_empty() && !unverified {
        return (loop_status, base);
    }
    let status = if matches!(opt.status, ScpStatus::Converged) {
        if broken.is_empty() {
            "unverified".to_string()
        } else {
            "infeasible".to_string()
        }
    } else {
        loop_status
    };
    let mut statement = base;
    if !broken.is_empty() {
        statement = format!(
            "{statement}. The re-simulated final plan breaks: {}",
            broken.join("; ")
        );
    }
    if unverified {
        statement = format!(
            "{statement}. The returned plan failed the independent verification: {}",
            opt.verification
                .as_ref()
                .and_then(|v| v.failure.clone())
                .unwrap_or_default()
        );
    }
    (status, statement)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn residuals_are_given_back_in_their_physical_units() {
        let scaling = Scaling {
            alt_unit_km: 10.0,
            fuel_unit_kg: 11.0,
        };
        let (v, u) = physical_violation(
            &scaling,
            "end-of-life reserve: usable fuel after the deorbit >= 9 kg",
            0.05,
        );
        assert_eq!(u, "kg");
        assert!((v - 0.55).abs() < 1e-12);
        let (v, u) = physical_violation(&scaling, "final mean semi-major axis", 0.2);
        assert_eq!(u, "km");
        assert!((v - 2.0).abs() < 1e-12);
    }

    #[test]
    fn every_engine_status_has_a_distinct_name() {
        let all = [
            ScpStatus::Converged,
            ScpStatus::MaxIterations,
            ScpStatus::Infeasible {
                constraint: "c".into(),
                violation: 1.0,
            },
            ScpStatus::TrustRegionCollapsed,
            ScpStatus::SolverFailure {
                solver_status: "s".into(),
                message: "m".into(),
            },
            ScpStatus::EvaluationFailure {
                message: "m".into(),
            },
        ];
        let names: std::collections::BTreeSet<_> = all.iter().map(status_name).collect();
        assert_eq!(names.len(), all.len());
        // Only a converged loop can map to exit 0 (cli).
        assert_eq!(status_name(&ScpStatus::Converged), "converged");
    }
}
