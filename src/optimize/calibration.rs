//! Calibration burns that calibrate (issue 22, item 3): the trade of the checkout-burn
//! length against what the thrust calibration gives, `apsis optimize --calibration-trade`.
//!
//! The checkout burns measure the thrust scale through their achieved delta-V, against a
//! flat execution error that does not shrink with the burn (Table 3: 0.133 m/s, 12-23 % of
//! a 10-20 s burn's delta-V). The posterior of the scalar filter (module docs of
//! [`super::robust`], eq. 2) is
//!
//! ```text
//! 1 / sd_k^2 = 1 / s_k^2 + sum_c dv_c^2 / (s_y^2 + s_flat^2)
//! ```
//!
//! so the information grows as the square of the checkout delta-V: halving the prior
//! needs `sum dv_c^2 = 3 (s_y^2 + s_flat^2) / s_k^2`, about 85 (m/s)^2 with Table 3's
//! numbers, i.e. checkout burns of several minutes, not seconds.
//!
//! For each multiple `f` of the template's checkout durations
//! (`[optimizer] calibration_trade_factors`), the campaign is optimized for fuel with the
//! checkout burns pinned at `f` times their template duration (the later burns free, the
//! reserve relaxed so that every row has a number), and the linear-covariance model of the
//! problem's `reserve_probability` gives, for that plan, the thrust-scale posterior, the
//! final-orbit spread, the margin's standard deviation and `P(reserve)` (with the full EOL
//! model's margin as the mean).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{optimize, setup, Setup};
use crate::files::atomic::write_atomic_str;
use crate::schema::problem::Problem;
use crate::{ApsisError, Result};

/// One checkout-burn length.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationRow {
    /// Multiple of the template's checkout durations.
    pub factor: f64,
    /// The checkout burns' durations, s.
    pub checkout_durations_s: Vec<f64>,
    /// Their finite-burn delta-Vs, m/s.
    #[serde(rename = "checkout_delta_v_ms")]
    pub checkout_delta_v_m_s: Vec<f64>,
    /// Optimizer status.
    pub status: String,
    /// Campaign fuel, kg.
    pub fuel_kg: f64,
    /// Margin after the deorbit (full EOL model), kg.
    pub margin_kg: f64,
    /// Thrust-scale posterior 1-sigma after the checkout burns.
    pub posterior_sigma_thrust_scale: f64,
    /// 1-sigma of the final mean perigee and apogee altitudes, km.
    pub final_perigee_sigma_km: f64,
    /// See `final_perigee_sigma_km`.
    pub final_apogee_sigma_km: f64,
    /// Standard deviation of the margin, kg.
    pub margin_sigma_kg: f64,
    /// `P(margin >= reserve)` (linear covariance, full-model mean).
    pub reserve_probability: f64,
}

/// The trade.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationTrade {
    /// Required reserve, kg.
    pub reserve_kg: f64,
    /// Required probability.
    pub probability: f64,
    /// Thrust-scale prior 1-sigma.
    pub prior_sigma_thrust_scale: f64,
    /// Rows, by factor.
    pub rows: Vec<CalibrationRow>,
    /// The answer: how long the checkout burns must be.
    pub statement: String,
}

/// One row: the optimum with the checkout burns at `factor` times their template
/// durations.
pub fn calibration_point(base: &Setup, factor: f64) -> Result<CalibrationRow> {
    let chance = base.model.reserve.chance.clone().ok_or_else(|| {
        ApsisError::invalid(
            base.problem.source_path.display().to_string(),
            "optimizer.reserve_probability",
            "missing",
            "the calibration trade needs the chance-constrained reserve and its [montecarlo] error model",
        )
    })?;
    let mut s = base.clone();
    s.limits.calibration_min_fraction = factor;
    s.limits.calibration_max_fraction = factor;
    s.config.polish = false;
    s.config.verify_iterates = false;
    s.config.compare_at_equal_orbit = false;
    s.config.max_surrogate_updates = 0;
    s.model.reserve.reserve_kg = -1.0e4;
    s.model.reserve.chance = None;
    s.config.seed_durations_s = None;
    let seed = s.seed()?;
    let o = optimize(&s, &seed)?;
    let mut lc = chance.of_run(&o.run, &base.model.reserve)?;
    lc.margin_mean_kg = o.eol.margin_kg;
    let checkout: Vec<usize> = (0..o.plan.len())
        .filter(|&j| o.plan.slots[j].calibration)
        .collect();
    Ok(CalibrationRow {
        factor,
        checkout_durations_s: checkout
            .iter()
            .map(|&j| o.run.burns[j].duration_s)
            .collect(),
        checkout_delta_v_m_s: checkout
            .iter()
            .map(|&j| o.run.burns[j].delta_v_m_s)
            .collect(),
        status: super::status::status_name(&o.status).into(),
        fuel_kg: o.run.total_fuel_kg,
        margin_kg: o.eol.margin_kg,
        posterior_sigma_thrust_scale: lc.posterior_sigma_thrust_scale,
        final_perigee_sigma_km: lc.final_perigee_sigma_km,
        final_apogee_sigma_km: lc.final_apogee_sigma_km,
        margin_sigma_kg: lc.margin_sigma_kg,
        reserve_probability: lc.probability(base.model.reserve.reserve_kg),
    })
}

/// The sweep over `[optimizer] calibration_trade_factors`.
pub fn calibration_trade(base: &Setup) -> Result<CalibrationTrade> {
    let factors = base.config.calibration_trade_factors.clone();
    base.observer.emit(&super::progress::Event::TradePoints {
        count: factors.len(),
    });
    let mut rows = Vec::new();
    for (i, &f) in factors.iter().enumerate() {
        base.observer.emit(&super::progress::Event::Phase(format!(
            "calibration trade {}/{}: checkout burns at {f} x their template durations",
            i + 1,
            factors.len()
        )));
        rows.push(calibration_point(base, f)?);
    }
    let chance = base
        .model
        .reserve
        .chance
        .as_ref()
        .expect("checked by calibration_point");
    let p = chance.probability;
    let prior = chance.errors.sigma_thrust_scale;
    let reserve = base.model.reserve.reserve_kg;
    let halving = rows
        .iter()
        .find(|r| r.posterior_sigma_thrust_scale <= 0.5 * prior);
    let meets = rows.iter().find(|r| r.reserve_probability >= p);
    let describe = |r: &CalibrationRow| {
        r.checkout_durations_s
            .iter()
            .zip(&r.checkout_delta_v_m_s)
            .map(|(d, v)| format!("{d:.0} s ({v:.2} m/s)"))
            .collect::<Vec<_>>()
            .join(" + ")
    };
    let mut statement = match halving {
        Some(r) => format!(
            "The thrust-scale posterior first falls to half its prior ({:.4} of {prior}) with checkout burns of {} (x{} the template)",
            r.posterior_sigma_thrust_scale,
            describe(r),
            r.factor
        ),
        None => format!(
            "No checkout length of the sweep halves the thrust-scale prior {prior} (longest: {:.4})",
            rows.last().map_or(f64::NAN, |r| r.posterior_sigma_thrust_scale)
        ),
    };
    match meets {
        Some(r) => statement.push_str(&format!(
            "; the {reserve} kg reserve holds with probability {p} from checkout burns of {} on (x{}: P = {:.5}, fuel {:.3} kg)",
            describe(r),
            r.factor,
            r.reserve_probability,
            r.fuel_kg
        )),
        None => statement.push_str(&format!(
            "; no checkout length of the sweep keeps the {reserve} kg reserve with probability {p} (best P = {:.5})",
            rows.iter()
                .map(|r| r.reserve_probability)
                .fold(f64::NAN, f64::max)
        )),
    }
    Ok(CalibrationTrade {
        reserve_kg: reserve,
        probability: p,
        prior_sigma_thrust_scale: prior,
        rows,
        statement,
    })
}

/// `apsis optimize --calibration-trade FILE`: writes `calibration-trade.json` (the `.md` and
/// `.svg`: [`crate::report::optimize::write_calibration_trade`]).
pub fn run_calibration_trade_observed(
    problem: &Problem,
    out_dir: &Path,
    observer: super::progress::Observer,
) -> Result<CalibrationTrade> {
    let mut s = setup(problem)?;
    s.observer = observer;
    let t = calibration_trade(&s)?;
    std::fs::create_dir_all(out_dir).map_err(|e| ApsisError::io(out_dir, e))?;
    let json = super::output::to_json("calibration trade", &t)?;
    write_atomic_str(&out_dir.join("calibration-trade.json"), &json)?;
    Ok(t)
}
