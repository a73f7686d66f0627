//! The campaign Monte Carlo's products rendered from the data the study returns
//! ([`crate::mc::campaign_mc::run_plan_montecarlo`]: the summary and the trials):
//! SVG histograms of the end-of-life margin and the final apsides, the final SMA
//! against eccentricity ([`super::montecarlo_plot`]), and the JSON and Markdown
//! summaries, written by the commands that run the study.

use std::fmt::Write as _;
use std::path::Path;

use super::montecarlo_plot as plot;
use crate::files::atomic::write_atomic_str;
use crate::mc::campaign_mc::{CampaignMcReport, CampaignShares, CampaignTrial};
use crate::mc::report::Stat;
use crate::{ApsisError, Result};

/// Write the study's products under `out_dir`: its SVG plots (their paths recorded in
/// `report.plots`), then `campaign_summary.json` and `campaign_summary.md`.
pub fn write_products(
    report: &mut CampaignMcReport,
    trials: &[CampaignTrial],
    out_dir: &Path,
) -> Result<()> {
    report.plots = write_plots(report, trials, out_dir)?;
    let json = serde_json::to_string_pretty(&*report).map_err(|e| ApsisError::Model {
        model: "campaign Monte Carlo report".into(),
        reason: e.to_string(),
    })?;
    write_atomic_str(Path::new(&report.summary_json), &(json + "\n"))?;
    write_atomic_str(Path::new(&report.summary_markdown), &markdown(report))
}

/// Write the histograms of the margin (marked at the required reserve) and of the
/// final mean apsides, and the final SMA-eccentricity scatter; returns their paths.
fn write_plots(
    report: &CampaignMcReport,
    trials: &[CampaignTrial],
    out_dir: &Path,
) -> Result<Vec<String>> {
    let col = |f: &dyn Fn(&CampaignTrial) -> f64| trials.iter().map(f).collect::<Vec<f64>>();
    let plot = |name: &str| out_dir.join(format!("campaign_{name}.svg"));
    let bins = ((trials.len() as f64).sqrt().round() as usize).clamp(5, 40);
    let margin = col(&|t| t.margin_kg);
    let perigee = col(&|t| t.final_perigee_alt_km);
    let apogee = col(&|t| t.final_apogee_alt_km);
    let mut plots = Vec::new();
    let reserve_label = format!("required reserve {} kg", report.required_reserve_kg);
    let reserve = plot::Marker {
        value: report.required_reserve_kg,
        label: &reserve_label,
    };
    for (name, title, label, values, marker) in [
        (
            "hist_margin",
            "End-of-life margin over the residual",
            "margin (kg)",
            &margin,
            Some(reserve),
        ),
        (
            "hist_final_perigee",
            "Final mean perigee altitude",
            "perigee altitude (km)",
            &perigee,
            None,
        ),
        (
            "hist_final_apogee",
            "Final mean apogee altitude",
            "apogee altitude (km)",
            &apogee,
            None,
        ),
    ] {
        let p = plot(name);
        plot::histogram_svg(&p, title, label, values, bins, marker)?;
        plots.push(p.display().to_string());
    }
    let p = plot("scatter_final_sma_ecc");
    plot::sma_ecc_scatter_svg(
        &p,
        "Final mean SMA against eccentricity",
        &col(&|t| t.final_sma_km),
        &col(&|t| t.final_ecc),
    )?;
    plots.push(p.display().to_string());
    Ok(plots)
}

fn share_table(s: &mut String, sh: &CampaignShares) {
    let _ = writeln!(
        s,
        "\n## Variance shares (regression on the drawn inputs)\n\n\
         Each source's first-order share of the outcome's variance, from a linear fit on \
         the trials' own draws (`src/mc/shares.rs`); R^2 says how much of the variance that \
         linear, additive picture explains.\n"
    );
    let _ = writeln!(
        s,
        "| source | margin | final mean SMA | campaign fuel |\n|---|---|---|---|"
    );
    for r in &sh.sources {
        let _ = writeln!(
            s,
            "| {} | {:.2} % | {:.2} % | {:.2} % |",
            r.source,
            100.0 * r.share_margin,
            100.0 * r.share_final_sma,
            100.0 * r.share_campaign_fuel
        );
    }
    let _ = writeln!(
        s,
        "| R^2 | {:.4} | {:.4} | {:.4} |",
        sh.r_squared_margin, sh.r_squared_final_sma, sh.r_squared_campaign_fuel
    );
}

/// The Markdown summary, section by section.
pub fn markdown(r: &CampaignMcReport) -> String {
    let mut s = String::new();
    header(&mut s, r);
    probabilities(&mut s, r);
    outcome_table(&mut s, r);
    if let Some(sh) = &r.regression_shares {
        share_table(&mut s, sh);
    }
    burn_table(&mut s, r);
    files(&mut s, r);
    s
}

/// The title, the plan flown and the error models of the study.
fn header(s: &mut String, r: &CampaignMcReport) {
    let st = &r.settings;
    let _ = writeln!(
        s,
        "# Campaign Monte Carlo: {}\n",
        r.problem.as_deref().unwrap_or("campaign")
    );
    let _ = writeln!(
        s,
        "Plan flown: **{}**, {}. Calibration burns: {:?}.\n",
        r.plan.label, r.plan.source, r.calibration_burns
    );
    let _ = writeln!(
        s,
        "{} trials (each trial designs every burn and the deorbit), seed {}. \
         Errors: true thrust scale factor 1-sigma {:.1} % (systematic, per trial){}; per-burn \
         flat magnitude error 1-sigma {:.3} m/s plus {:.1} % of planned; direction cone 1-sigma \
         {} deg. Calibration: {} on burns {:?} of the error model, achieved delta-V measured with 1-sigma {} m/s.\n",
        r.trials,
        r.seed,
        100.0 * st.thrust_scale.sigma_fraction,
        if st.thrust_scale.enabled {
            ""
        } else {
            " (off)"
        },
        st.maneuver_magnitude.sigma_flat_kms * 1e3,
        100.0 * st.maneuver_magnitude.sigma_fraction_of_planned,
        st.maneuver_direction.sigma_elevation_deg,
        if st.calibration.enabled { "on" } else { "off" },
        st.calibration.burns,
        st.calibration.delta_v_noise_m_s
    );
}

/// The reserve and final-orbit probabilities with their intervals, the margin
/// quantiles and the thrust estimate's error.
fn probabilities(s: &mut String, r: &CampaignMcReport) {
    let st = &r.settings;
    let p = &r.reserve_probability;
    let _ = writeln!(
        s,
        "**Probability that the {} kg reserve holds: {:.4}** ({} of {} trials; 95 % Wilson \
         interval {:.4} to {:.4}; 95 % Clopper-Pearson (exact) interval {:.4} to {:.4}). \
         End-of-life margin: mean {:.3} kg, 1st percentile {:.3} kg, smallest {:.3} kg.\n",
        r.required_reserve_kg,
        p.estimate,
        p.successes,
        p.trials,
        p.wilson95_low,
        p.wilson95_high,
        p.clopper_pearson95_low,
        p.clopper_pearson95_high,
        r.margin_kg.mean,
        r.margin_kg.p01,
        r.margin_kg.min
    );
    let o = &r.plan.orbit;
    let _ = writeln!(
        s,
        "**Probability that the final mean orbit is within {} km of {:.1} x {:.1} km ({}), \
         perigee and apogee: {:.4}** ({} of {}; 95 % Wilson {:.4} to {:.4}; Clopper-Pearson \
         {:.4} to {:.4}).\n",
        o.tolerance_km,
        o.target_perigee_alt_km,
        o.target_apogee_alt_km,
        o.target_source,
        o.probability.estimate,
        o.probability.successes,
        o.probability.trials,
        o.probability.wilson95_low,
        o.probability.wilson95_high,
        o.probability.clopper_pearson95_low,
        o.probability.clopper_pearson95_high
    );
    let q = &r.plan.margin_quantiles_kg;
    let _ = writeln!(
        s,
        "| margin quantile (kg) | min | 1 % | 5 % | 50 % | 95 % | 99 % | max |\n|---|---|---|---|---|---|---|---|\n\
         | end-of-life margin | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |\n",
        q.min, q.p01, q.p05, q.p50, q.p95, q.p99, q.max
    );
    let _ = writeln!(
        s,
        "Thrust estimate: posterior 1-sigma {:.4} (prior {:.4}); realised error k_hat - k: mean \
         {:+.4}, std {:.4}.\n",
        r.thrust_estimate_sigma,
        st.thrust_scale.sigma_fraction,
        r.thrust_estimate_error.mean,
        r.thrust_estimate_error.std
    );
}

/// The final outcomes against the nominal trial: mean, spread and quantiles.
fn outcome_table(s: &mut String, r: &CampaignMcReport) {
    let _ = writeln!(
        s,
        "| outcome | nominal | mean | std | p01 | p05 | p50 | p95 | min | max |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    let n = &r.nominal;
    let row = |s: &mut String, name: &str, nom: f64, x: &Stat, p: usize| {
        let _ =
            writeln!(
            s,
            "| {name} | {nom:.p$} | {:.p$} | {:.p$} | {:.p$} | {:.p$} | {:.p$} | {:.p$} | {:.p$} | {:.p$} |",
            x.mean, x.std, x.p01, x.p05, x.p50, x.p95, x.min, x.max, p = p
        );
    };
    row(
        s,
        "final mean perigee altitude (km)",
        n.final_perigee_alt_km,
        &r.final_perigee_alt_km,
        3,
    );
    row(
        s,
        "final mean apogee altitude (km)",
        n.final_apogee_alt_km,
        &r.final_apogee_alt_km,
        3,
    );
    row(s, "final mean SMA (km)", n.final_sma_km, &r.final_sma_km, 3);
    row(s, "final mean eccentricity", n.final_ecc, &r.final_ecc, 6);
    row(
        s,
        "campaign fuel (kg)",
        n.campaign_fuel_kg,
        &r.campaign_fuel_kg,
        3,
    );
    row(
        s,
        "fuel left (kg)",
        n.fuel_remaining_kg,
        &r.fuel_remaining_kg,
        3,
    );
    row(
        s,
        "deorbit fuel (kg)",
        n.deorbit_fuel_kg,
        &r.deorbit_fuel_kg,
        3,
    );
    row(s, "end-of-life margin (kg)", n.margin_kg, &r.margin_kg, 3);
}

/// Each burn's dispersion: mean and standard deviation of what it did.
fn burn_table(s: &mut String, r: &CampaignMcReport) {
    let _ = writeln!(s, "\n## Burns\n");
    let _ = writeln!(
        s,
        "| burn | duration (s) mean / std | executed dV (m/s) mean / std | fuel (kg) mean / std | post perigee (km) mean / std | post apogee (km) mean / std | k_hat used mean / std |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for b in &r.burns {
        let _ = writeln!(
            s,
            "| {} | {:.2} / {:.2} | {:.3} / {:.3} | {:.3} / {:.3} | {:.3} / {:.3} | {:.3} / {:.3} | {:.4} / {:.4} |",
            b.burn,
            b.duration_s.mean,
            b.duration_s.std,
            b.executed_dv_m_s.mean,
            b.executed_dv_m_s.std,
            b.fuel_kg.mean,
            b.fuel_kg.std,
            b.post_perigee_alt_km.mean,
            b.post_perigee_alt_km.std,
            b.post_apogee_alt_km.mean,
            b.post_apogee_alt_km.std,
            b.thrust_estimate.mean,
            b.thrust_estimate.std
        );
    }
}

/// The files the study wrote.
fn files(s: &mut String, r: &CampaignMcReport) {
    s.push('\n');
    let _ = writeln!(s, "## Files\n\n- per-trial results: `{}`", r.per_trial_csv);
    for p in &r.plots {
        let _ = writeln!(s, "- plot: `{p}`");
    }
}
