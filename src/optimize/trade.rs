//! Trade study: fuel and end-of-life margin against the circular target altitude, and the
//! highest circular altitude that keeps the reserve (paper, Section 2.3: 9 kg after
//! reentry).
//!
//! For each altitude `h` of `[optimizer.trade]` the campaign is optimized to an `h x h` km
//! mean orbit with the reserve constraint *relaxed* (so that the fuel and margin are known
//! beyond the point where it binds), and the full EOL model gives the margin. The margin
//! falls with `h` (about 1.1 kg of campaign fuel and 0.5 kg of deorbit fuel per km); the
//! highest altitude with `margin = reserve` is found by regula falsi (Illinois variant) on
//! the optimized margin (each step one more optimization), bracketed by the sweep, and then
//! verified by an optimization with the reserve constraint active (asking for the reserve
//! plus the loop's feasibility tolerance, so that the answer keeps the whole reserve).

use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::problem::TargetOrbit;
use super::{optimize, setup, Setup};
use crate::files::atomic::write_atomic_str;
use crate::schema::problem::Problem;
use crate::{ApsisError, Result};

/// One row of the trade.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TradeRow {
    /// Circular target altitude (mean), km.
    pub target_alt_km: f64,
    /// Optimizer status.
    pub status: String,
    /// Campaign fuel, kg.
    pub fuel_kg: f64,
    /// Finite-burn delta-V, m/s.
    #[serde(rename = "delta_v_ms")]
    pub delta_v_m_s: f64,
    /// Deorbit fuel (full EOL model), kg.
    pub deorbit_fuel_kg: f64,
    /// Usable fuel after the deorbit (full model), kg.
    pub margin_kg: f64,
    /// Whether the reserve is kept (with the required probability under a chance
    /// constraint: the margin at least `required_margin_kg`).
    pub reserve_met: bool,
    /// The independent verification of the point's plan ([`super::verify::verify_plan`]).
    #[serde(default)]
    pub verification: Option<super::Verification>,
    /// The margin the reserve needs: the reserve, plus `z_p sd` under
    /// `reserve_probability` ([`super::robust`]), kg.
    #[serde(default)]
    pub required_margin_kg: f64,
    /// `P(margin >= reserve)` of the linear covariance model, under a chance constraint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reserve_probability: Option<f64>,
}

/// The trade report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TradeReport {
    /// Required reserve, kg.
    pub reserve_kg: f64,
    /// The sweep.
    pub rows: Vec<TradeRow>,
    /// Highest circular altitude keeping the reserve, km (None if none of the sweep does,
    /// or all do: then the bracket is outside it).
    pub max_altitude_km: Option<f64>,
    /// The optimization at that altitude with the reserve constraint active.
    pub at_max: Option<TradeRow>,
    /// How the answer was found.
    pub statement: String,
    /// Wall time, s.
    // Timings are in the run log (`run.log`), not in the results: a re-run on the
    // same inputs leaves the results byte for byte unchanged.
    #[serde(skip_serializing, default)]
    pub wall_time_s: f64,
}

/// Optimizes to a circular `alt_km` orbit; `reserve_active` keeps the reserve constraint.
pub fn trade_point(base: &Setup, alt_km: f64, reserve_active: bool) -> Result<TradeRow> {
    let mut s = base.with_target(TargetOrbit {
        perigee_alt_km: alt_km,
        apogee_alt_km: alt_km,
        tolerance_km: base.model.target.tolerance_km,
    });
    // No polish (the loop's plan meets the target to its tolerance); every iterate gated and
    // the plan verified as the main run's ([`super::verify`]).
    s.config.polish = false;
    s.config.compare_at_equal_orbit = false;
    if reserve_active {
        // The loop meets a constraint to its feasibility tolerance (4.4 g of fuel on the
        // bundled problem): asking for that much more makes the answer keep the full reserve
        // rather than the reserve less the tolerance.
        s.model.reserve.reserve_kg += s.scp.tol_feasibility * s.model.scaling.fuel_unit_kg;
    } else {
        // Far below any margin, but an O(1e3) residual, not an overflow risk for Clarabel.
        s.model.reserve.reserve_kg = -1.0e4;
        s.config.max_surrogate_updates = 0;
    }
    let seed = s.seed()?;
    let o = optimize(&s, &seed)?;
    let reserve = base.model.reserve.reserve_kg;
    // Under a chance constraint the margin must cover z_p sd of this plan's margin too.
    let (required, probability) = match &base.model.reserve.chance {
        Some(c) => {
            let mut lc = c.of_run(&o.run, &s.model.reserve)?;
            lc.margin_mean_kg = o.eol.margin_kg;
            (
                reserve + c.z * lc.margin_sigma_kg,
                Some(lc.probability(reserve)),
            )
        }
        None => (reserve, None),
    };
    let verified = o.verification.as_ref().is_some_and(|v| v.passed);
    let status = match super::status::status_name(&o.status) {
        "converged" if !verified => "unverified",
        other => other,
    };
    Ok(TradeRow {
        target_alt_km: alt_km,
        status: status.into(),
        fuel_kg: o.run.total_fuel_kg,
        delta_v_m_s: o.run.total_delta_v_m_s,
        deorbit_fuel_kg: o.eol.deorbit_fuel_kg,
        margin_kg: o.eol.margin_kg,
        reserve_met: o.eol.margin_kg >= required,
        required_margin_kg: required,
        reserve_probability: probability,
        verification: o.verification,
    })
}

/// Secant steps of the root search.
const MAX_SECANT_STEPS: usize = 6;
/// Stop when the margin is within this of the reserve, kg.
const MARGIN_TOL_KG: f64 = 0.02;

/// The sweep and the highest altitude (module docs).
pub fn trade(base: &Setup) -> Result<TradeReport> {
    let clock = Instant::now();
    let t = &base.config.trade;
    let reserve = base.model.reserve.reserve_kg;
    let n = ((t.max_alt_km - t.min_alt_km) / t.step_km).round() as usize;
    base.observer
        .emit(&super::progress::Event::TradePoints { count: n + 1 });
    let points = std::cell::Cell::new(0usize);
    let trade_point = |base: &Setup, h: f64, reserve_active: bool| {
        base.observer.emit(&super::progress::Event::TradePoint {
            index: points.get(),
            target_alt_km: h,
        });
        points.set(points.get() + 1);
        trade_point(base, h, reserve_active)
    };
    let mut rows = Vec::new();
    for i in 0..=n {
        let h = (t.min_alt_km + i as f64 * t.step_km).min(t.max_alt_km);
        rows.push(trade_point(base, h, false)?);
    }
    // Bracket: the last altitude that keeps the reserve and the first that does not.
    let bracket = rows
        .windows(2)
        .find(|w| w[0].reserve_met && !w[1].reserve_met)
        .map(|w| (w[0].clone(), w[1].clone()));
    let (max_altitude_km, at_max, statement) = match bracket {
        None if rows.iter().all(|r| r.reserve_met) => (
            None,
            None,
            format!(
                "every altitude up to {} km keeps the {reserve} kg reserve",
                t.max_alt_km
            ),
        ),
        None => (
            None,
            None,
            format!(
                "no altitude from {} km keeps the {reserve} kg reserve",
                t.min_alt_km
            ),
        ),
        Some((lo, hi)) => {
            let lo = illinois_search(lo, hi, |h| trade_point(base, h, false))?;
            confirmed(base, lo.target_alt_km, |h| trade_point(base, h, true))?
        }
    };
    Ok(TradeReport {
        reserve_kg: reserve,
        rows,
        max_altitude_km,
        at_max,
        statement,
        wall_time_s: clock.elapsed().as_secs_f64(),
    })
}

/// The highest altitude known to keep the reserve, by regula falsi with the Illinois
/// modification on the margin less the margin needed, from the bracket `lo` (keeps it)
/// and `hi` (does not); `point` optimizes at an altitude. At most [`MAX_SECANT_STEPS`]
/// steps, stopping within [`MARGIN_TOL_KG`].
fn illinois_search(
    mut lo: TradeRow,
    mut hi: TradeRow,
    point: impl Fn(f64) -> Result<TradeRow>,
) -> Result<TradeRow> {
    // Regula falsi with the Illinois modification (Dowell & Jarratt 1971): when the
    // same end is kept twice its function value is halved, so the bracket shrinks
    // from both sides instead of stagnating at one.
    let f = |r: &TradeRow| r.margin_kg - r.required_margin_kg;
    let (mut f_lo, mut f_hi) = (f(&lo), f(&hi));
    let mut last_side = 0i8;
    for _ in 0..MAX_SECANT_STEPS {
        let h = lo.target_alt_km - f_lo * (hi.target_alt_km - lo.target_alt_km) / (f_hi - f_lo);
        let r = point(h)?;
        let fr = f(&r);
        let done = fr.abs() < MARGIN_TOL_KG;
        if fr >= 0.0 {
            lo = r;
            f_lo = fr;
            if last_side == 1 {
                f_hi *= 0.5;
            }
            last_side = 1;
        } else {
            hi = r;
            f_hi = fr;
            if last_side == -1 {
                f_lo *= 0.5;
            }
            last_side = -1;
        }
        if done {
            break;
        }
    }
    Ok(lo)
}

/// The answer `h` checked by `check` (the optimization at it with the reserve constraint
/// active): the altitude, that row and the statement, saying whether it holds.
fn confirmed(
    base: &Setup,
    h: f64,
    check: impl Fn(f64) -> Result<TradeRow>,
) -> Result<(Option<f64>, Option<TradeRow>, String)> {
    let reserve = base.model.reserve.reserve_kg;
    // The answer is the highest altitude known to keep the reserve.
    let check = check(h)?;
    let kept = match &base.model.reserve.chance {
        Some(c) => format!(
            "{reserve} kg after reentry with probability {} (linear covariance, margin needed {:.3} kg, P = {:.5})",
            c.probability,
            check.required_margin_kg,
            check.reserve_probability.unwrap_or(f64::NAN)
        ),
        None => format!("{reserve} kg after reentry"),
    };
    // The answer stands only if the optimization at it, with the reserve (or the
    // chance constraint) active, converged, passed the independent verification
    // and keeps the margin it needs.
    let holds = check.status == "converged" && check.reserve_met;
    let st = format!(
        "highest circular altitude keeping {kept}: {h:.2} km (margin {:.3} kg against {:.3} kg needed with the reserve constraint active, status {}){}",
        check.margin_kg,
        check.required_margin_kg,
        check.status,
        if holds {
            String::new()
        } else {
            "; NOT confirmed: the check at that altitude did not converge to a verified plan keeping the margin".to_string()
        }
    );
    Ok((Some(h), Some(check), st))
}

/// `apsis optimize --trade FILE` (for the lead to wire): the trade study of the problem,
/// written as `trade.json` into `out_dir` (`trade.md` and `trade.svg`:
/// [`crate::report::optimize::write_trade`]).
pub fn run_trade(problem: &Problem, out_dir: &Path) -> Result<TradeReport> {
    run_trade_observed(problem, out_dir, super::progress::Observer::default())
}

/// [`run_trade`], telling `observer` of each trade point and optimizer iteration.
pub fn run_trade_observed(
    problem: &Problem,
    out_dir: &Path,
    observer: super::progress::Observer,
) -> Result<TradeReport> {
    let mut s = setup(problem)?;
    s.observer = observer;
    let r = trade(&s)?;
    std::fs::create_dir_all(out_dir).map_err(|e| ApsisError::io(out_dir, e))?;
    let json = super::output::to_json("trade report", &r)?;
    write_atomic_str(&out_dir.join("trade.json"), &json)?;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(h: f64, margin_kg: f64) -> TradeRow {
        TradeRow {
            target_alt_km: h,
            status: "converged".into(),
            fuel_kg: 0.0,
            delta_v_m_s: 0.0,
            deorbit_fuel_kg: 0.0,
            margin_kg,
            reserve_met: margin_kg >= 9.0,
            required_margin_kg: 9.0,
            reserve_probability: None,
            verification: None,
        }
    }

    /// A margin linear in the altitude, 9 kg needed and 9 kg kept at 500 km: the first
    /// secant step from the bracket 450-550 km lands on 500 km.
    #[test]
    fn a_linear_margin_is_solved_in_one_step() {
        let margin = |h: f64| 9.0 + 0.5 * (500.0 - h);
        let calls = std::cell::Cell::new(0);
        let lo = illinois_search(row(450.0, margin(450.0)), row(550.0, margin(550.0)), |h| {
            calls.set(calls.get() + 1);
            Ok(row(h, margin(h)))
        })
        .unwrap();
        assert!((lo.target_alt_km - 500.0).abs() < 1e-9);
        assert_eq!(calls.get(), 1);
    }

    /// A margin excess `100 - (h - 450)^2 / 25` kg, zero at 500 km (by hand): the search
    /// ends on the side that keeps the reserve, within the tolerance of the root.
    #[test]
    fn a_curved_margin_ends_keeping_the_reserve_near_the_root() {
        let margin = |h: f64| 9.0 + 100.0 - (h - 450.0).powi(2) / 25.0;
        let lo = illinois_search(row(450.0, margin(450.0)), row(550.0, margin(550.0)), |h| {
            Ok(row(h, margin(h)))
        })
        .unwrap();
        let excess = lo.margin_kg - lo.required_margin_kg;
        assert!((0.0..MARGIN_TOL_KG).contains(&excess), "{excess}");
        assert!(lo.target_alt_km <= 500.0 && lo.target_alt_km > 499.99);
    }
}
