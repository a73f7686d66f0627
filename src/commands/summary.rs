//! The summary box at the top of each command's review report (issue 28): the status,
//! the fuel, the margin and the answer to the question the command was run for, so
//! that a reviewer reads the result before the detail. Values are inline Markdown
//! (see [`crate::report::document`]); every number is one the report's own tables carry.

use crate::campaign::report::CampaignReport;
use crate::eol::EolReport;

/// (label, value) pairs of a summary box.
pub type Summary = Vec<(&'static str, String)>;

/// "MET" or "NOT MET", in bold.
fn verdict(met: bool) -> &'static str {
    if met {
        "**MET**"
    } else {
        "**NOT MET**"
    }
}

/// The end-of-life lines: the margin against the reserve (the question of paper
/// section 2.3) and the deorbit that sets it.
fn eol_items(s: &mut Summary, eol: &EolReport) {
    s.push((
        "End-of-life margin",
        format!(
            "{:.2} kg against {} kg required: {}",
            eol.margin_kg,
            eol.required_reserve_kg,
            verdict(eol.reserve_met)
        ),
    ));
    s.push((
        "Deorbit",
        format!(
            "{:.2} kg in {} retrograde burns (largest {:.2} kg) from {:.1} x {:.1} km, with {:.2} kg available",
            eol.deorbit_fuel_kg,
            eol.deorbit_burns.len(),
            eol.largest_deorbit_burn_kg,
            eol.start_orbit.perigee_alt_km,
            eol.start_orbit.apogee_alt_km,
            eol.fuel_available_kg
        ),
    ));
}

/// The campaign lines shared by `evaluate` and `optimize`: fuel, final orbit, band,
/// end of life.
fn campaign_items(s: &mut Summary, r: &CampaignReport) {
    s.push((
        "Fuel",
        format!(
            "{:.3} kg in {} burns (finite-burn delta-V {:.3} m/s, {:.1} s of burning); {:.2} kg left",
            r.total_fuel_kg,
            r.burns.len(),
            r.total_delta_v_m_s,
            r.total_burn_duration_s,
            r.fuel_remaining_kg
        ),
    ));
    s.push((
        "Final orbit",
        format!(
            "{:.2} x {:.2} km mean at {} UTC",
            r.final_orbit.perigee_alt_km, r.final_orbit.apogee_alt_km, r.final_orbit.epoch_utc
        ),
    ));
    let violations = r.band_violations.len() + r.constraint_violations.len();
    s.push((
        "Constraints",
        if violations == 0 {
            format!(
                "band {}-{} km and every burn goal: no violations",
                r.band.min_alt_km, r.band.max_alt_km
            )
        } else {
            let first = r
                .constraint_violations
                .first()
                .map(|v| format!("{}: {}", v.burn_name, v.constraint))
                .or_else(|| {
                    r.band_violations
                        .first()
                        .map(|v| format!("{}: {}", v.phase, v.constraint))
                })
                .unwrap_or_default();
            format!("**{violations} violated** (first: {first})")
        },
    ));
    match &r.eol {
        Some(eol) => eol_items(s, eol),
        None => s.push((
            "End-of-life margin",
            "not computed (no `[eol]` table)".into(),
        )),
    }
}

/// `apsis evaluate`: does the campaign fly, and does it keep the reserve?
pub fn evaluate(r: &CampaignReport) -> Summary {
    let reserve = r.eol.as_ref().map(|e| e.reserve_met);
    let mut s = vec![(
        "Status",
        match (r.feasible(), reserve) {
            (true, Some(true)) | (true, None) => {
                "**goals met**: every burn, the band and the reserve".to_string()
            }
            (true, Some(false)) => "**reserve not met**".to_string(),
            (false, _) => "**goal not met**".to_string(),
        },
    )];
    campaign_items(&mut s, r);
    s
}

/// `apsis eol`: is the reserve kept after the controlled reentry?
pub fn eol(r: &EolReport) -> Summary {
    let mut s = vec![(
        "Status",
        if r.reserve_met {
            "**reserve met**".to_string()
        } else {
            "**reserve not met**".to_string()
        },
    )];
    eol_items(&mut s, r);
    s
}

/// `apsis target`: did the burn reach its goals, and what does it cost?
pub fn target(r: &crate::targeter::TargetReport) -> Summary {
    let b = &r.burn;
    vec![
        ("Status", {
            let word = if r.converged {
                "converged"
            } else {
                "not converged"
            };
            // The targeter's message often starts with the same word.
            let rest = r.message.strip_prefix(word).unwrap_or(&r.message);
            let rest = rest.trim_start_matches([';', ':', ' ']);
            format!("**{word}**: {rest}")
        }),
        (
            "Burn",
            format!(
                "{:.3} s from {} UTC, {:.4} kg, finite-burn delta-V {:.4} m/s",
                b.duration_s, b.start_utc, b.fuel_kg, b.delta_v_m_s
            ),
        ),
        (
            "Achieved orbit",
            format!(
                "{:.3} x {:.3} km mean at {} UTC; goal elements ({}): a = {:.3} km, e = {:.6}",
                r.achieved.mean.perigee_alt_km,
                r.achieved.mean.apogee_alt_km,
                r.achieved.epoch_utc,
                r.achieved.elements,
                r.achieved.sma_km,
                r.achieved.ecc
            ),
        ),
        (
            "Binding goal",
            r.binding_goal.clone().unwrap_or_else(|| "none".into()),
        ),
    ]
}

/// `apsis optimize`: the optimized fuel, how it compares, and the reserve.
pub fn optimize(r: &crate::optimize::report::OptimizeReport) -> Summary {
    let mut s = vec![("Status", format!("**{}**", r.status))];
    campaign_items(&mut s, &r.evaluation);
    if let (Some(b), Some(c)) = (&r.baseline, &r.comparison) {
        s.push((
            "Against the hand design",
            format!(
                "{:+.4} kg ({:.4} kg for the hand design)",
                c.fuel_difference_kg, b.total_fuel_kg
            ),
        ));
    }
    s.push((
        "Lower bound",
        format!(
            "{:.4} kg (Jacobi, full model): the plan is {:+.3} % above it",
            r.lower_bound_fuel_kg,
            100.0 * r.excess_over_bound
        ),
    ));
    s
}

/// `apsis optimize --trade`: the highest target altitude that keeps the reserve.
pub fn trade(r: &crate::optimize::trade::TradeReport) -> Summary {
    let mut s = vec![(
        "Highest altitude keeping the reserve",
        match (r.max_altitude_km, &r.at_max) {
            (Some(h), Some(row)) => format!(
                "**{h:.2} km** circular: fuel {:.3} kg, margin {:.3} kg against {} kg",
                row.fuel_kg, row.margin_kg, r.reserve_kg
            ),
            (Some(h), None) => format!("**{h:.2} km** circular"),
            (None, _) => "**none** of the altitudes tried keeps the reserve".into(),
        },
    )];
    s.push(("Altitudes tried", r.rows.len().to_string()));
    s.push(("Finding", r.statement.clone()));
    s
}

/// `apsis montecarlo` (and a merge): the dispersion at the target epoch and what
/// drives it.
pub fn montecarlo(r: &crate::mc::report::McReport) -> Summary {
    let mut s = Vec::new();
    // A failed nominal makes the study no result: say so first (issue 25 item 5).
    if r.status != "passed" {
        s.push(("Status", format!("**{}**", r.status)));
    }
    s.push((
        "Trials",
        format!(
            "{} (shard {}, study of {}), seed {}",
            r.trials, r.shard, r.trials_total, r.seed
        ),
    ));
    if let Some(n) = &r.nominal {
        s.push((
            "Nominal burn",
            format!(
                "{:.3} s, {:.4} m/s, {:.3} kg",
                n.duration_s, n.delta_v_m_s, n.fuel_kg
            ),
        ));
    }
    s.push((
        "SMA at the target epoch",
        format!(
            "mean {:.3} km, sigma {:.3} km (osculating); mean elements {:.3} km, sigma {:.3} km",
            r.sma_km.mean, r.sma_km.std, r.mean_elements.sma_km.mean, r.mean_elements.sma_km.std
        ),
    ));
    let shares = r.regression_shares.as_ref().map(|x| &x.sources);
    if let Some(top) = shares.and_then(|v| {
        v.iter().filter(|x| x.share_sma.is_some()).max_by(|a, b| {
            a.share_sma
                .partial_cmp(&b.share_sma)
                .unwrap_or(std::cmp::Ordering::Equal)
        })
    }) {
        s.push((
            "Largest share of the SMA variance",
            format!(
                "**{}**, {:.1} % (regression on the trials)",
                escape(&top.source),
                100.0 * top.share_sma.unwrap_or(0.0)
            ),
        ));
    }
    s
}

/// `apsis montecarlo --campaign`: the probability that the reserve holds.
pub fn campaign_montecarlo(r: &crate::mc::campaign_mc::CampaignMcReport) -> Summary {
    let p = &r.reserve_probability;
    vec![
        (
            "Reserve holds",
            format!(
                "in **{} of {}** trials, P = {:.3} (95 % Wilson {:.4}-{:.4})",
                p.successes, p.trials, p.estimate, p.wilson95_low, p.wilson95_high
            ),
        ),
        (
            "End-of-life margin",
            format!(
                "mean {:.2} kg, 1st percentile {:.2} kg, smallest {:.2} kg, against {} kg",
                r.margin_kg.mean, r.margin_kg.p01, r.margin_kg.min, r.required_reserve_kg
            ),
        ),
        (
            "Campaign fuel",
            format!(
                "mean {:.3} kg, sigma {:.3} kg",
                r.campaign_fuel_kg.mean, r.campaign_fuel_kg.std
            ),
        ),
    ]
}

fn escape(text: &str) -> String {
    crate::report::document::escape_inline(text)
}

/// `apsis montecarlo --campaign --compare`: P(reserve) of each plan, same draws.
pub fn campaign_comparison(c: &crate::commands::campaign_mc::Comparison) -> Summary {
    let mut s = vec![(
        "Plans compared",
        format!(
            "{} plans, {} trials each, the same draws (seed {})",
            c.plans.len(),
            c.trials,
            c.seed
        ),
    )];
    for p in &c.plans {
        let q = &p.reserve_probability;
        s.push((
            "Reserve holds",
            format!(
                "{}: **{} of {}**, P = {:.3} (95 % Wilson {:.4}-{:.4}), nominal fuel {:.3} kg",
                p.label,
                q.successes,
                q.trials,
                q.estimate,
                q.wilson95_low,
                q.wilson95_high,
                p.nominal_campaign_fuel_kg
            ),
        ));
    }
    s
}

/// `apsis optimize --calibration-trade`: how long the checkout burns must be.
pub fn calibration_trade(t: &crate::optimize::calibration::CalibrationTrade) -> Summary {
    vec![
        (
            "Question",
            format!(
                "checkout-burn length for P(margin >= {:.1} kg) >= {} (thrust-scale prior sigma {:.4})",
                t.reserve_kg, t.probability, t.prior_sigma_thrust_scale
            ),
        ),
        ("Answer", t.statement.clone()),
    ]
}
