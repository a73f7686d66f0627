//! The single-burn Monte Carlo's products rendered from the data the study returns
//! ([`crate::mc::report::McRun`]): the SVG plots of its results table
//! ([`super::montecarlo_plot`]), the JSON and Markdown summaries beside the paper's
//! figures (section 3.3, Appendix B), written by the commands that run the study.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::montecarlo_plot as plot;
use crate::files::atomic::write_atomic_str;
use crate::mc::report::{
    column, McReport, McRun, PaperFigures, PlotTargets, ReportPaths, SourceShare, Stat,
};
use crate::mc::results::ResultsTable;
use crate::{ApsisError, Result};

/// Write the study's products: its SVG plots (their paths recorded in the summary),
/// then its JSON and Markdown summaries; returns the summary.
pub fn write_products(run: McRun) -> Result<McReport> {
    let McRun {
        mut report,
        table,
        paths,
        targets,
        notes,
    } = run;
    let plots = write_plots(&table, &paths, &targets)?;
    report.plots = plots.iter().map(|p| p.display().to_string()).collect();
    write_summaries(&report, &notes)?;
    Ok(report)
}

/// Write the SVG plots of `table`; returns their paths.
pub fn write_plots(
    table: &ResultsTable,
    paths: &ReportPaths,
    targets: &PlotTargets,
) -> Result<Vec<PathBuf>> {
    let sfx = &paths.suffix;
    let p = |name: &str| paths.dir.join(format!("{name}{sfx}.svg"));
    let sma = column(table, "osc_sma_km", |o| Some(o.osc_sma_km))?;
    let ecc = column(table, "osc_ecc", |o| Some(o.osc_ecc))?;
    let msma = column(table, "mean_sma_km", |o| o.mean_sma_km)?;
    let mecc = column(table, "mean_ecc", |o| o.mean_ecc)?;
    let bins = histogram_bins(table.rows.len());
    let (sma_label, ecc_label) = goal_markers(targets);
    fn marker(t: &Option<(f64, String)>) -> Option<plot::Marker<'_>> {
        t.as_ref().map(|(value, label)| plot::Marker {
            value: *value,
            label: label.as_str(),
        })
    }
    let out = vec![
        (
            p("hist_osc_sma"),
            "Osculating SMA at the target epoch",
            "SMA (km)",
            sma.clone(),
            marker(&sma_label),
        ),
        (
            p("hist_osc_ecc"),
            "Osculating eccentricity at the target epoch",
            "eccentricity",
            ecc.clone(),
            marker(&ecc_label),
        ),
        (
            p("hist_mean_sma"),
            "Brouwer-Lyddane mean SMA at the target epoch",
            "mean SMA (km)",
            msma.clone(),
            marker(&sma_label),
        ),
        (
            p("hist_mean_ecc"),
            "Brouwer-Lyddane mean eccentricity",
            "mean eccentricity",
            mecc.clone(),
            marker(&ecc_label),
        ),
    ];
    let mut written = Vec::new();
    for (path, title, label, values, m) in out {
        plot::histogram_svg(&path, title, label, &values, bins, m)?;
        written.push(path);
    }
    let s = p("scatter_osc_sma_ecc");
    plot::sma_ecc_scatter_svg(
        &s,
        "Osculating SMA against eccentricity (paper Fig. 4)",
        &sma,
        &ecc,
    )?;
    written.push(s);
    let s = p("scatter_mean_sma_ecc");
    plot::sma_ecc_scatter_svg(&s, "Mean SMA against eccentricity", &msma, &mecc)?;
    written.push(s);
    let s = p("scatter_ric");
    plot::ric_scatter_svg(
        &s,
        "Curvilinear RIC offsets from the nominal trial at the target epoch (paper Fig. 5): \
         radial = radius difference, in-track and cross-track = arcs",
        &table.ric_offsets()?,
    )?;
    written.push(s);
    Ok(written)
}

/// The histograms' bin count for `n` trials: about the square root, 5 to 50.
fn histogram_bins(n: usize) -> usize {
    ((n as f64).sqrt().round() as usize).clamp(5, 50)
}

/// The histograms' goal markers: the SMA goal (km) and the eccentricity goal, each with
/// its legend text naming the elements' kind.
fn goal_markers(targets: &PlotTargets) -> (Option<(f64, String)>, Option<(f64, String)>) {
    let sma_label = targets
        .sma_km
        .as_ref()
        .map(|(v, kind)| (*v, format!("target a = {v} km ({kind} elements)")));
    let ecc_label = targets
        .ecc
        .as_ref()
        .map(|(v, kind)| (*v, format!("target e = {v} ({kind} elements)")));
    (sma_label, ecc_label)
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

/// The Markdown summary.
pub fn markdown(r: &McReport, notes: &[String]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Monte Carlo: {}\n",
        r.problem.as_deref().unwrap_or("single burn")
    );
    if r.status != "passed" {
        let _ = writeln!(s, "**{}**\n", r.status);
    }
    let _ = writeln!(
        s,
        "{} trials (shard {}, study of {}), seed {}, config hash {}.\n",
        r.trials, r.shard, r.trials_total, r.seed, r.config_hash
    );
    if let Some(n) = &r.nominal {
        let _ = writeln!(
            s,
            "Nominal burn: {:.3} s, {:.4} m/s, {:.3} kg; at the target epoch osculating \
             a = {:.3} km, e = {:.6}; mean a = {:.3} km, e = {:.6} (goals on {} elements). \
             Retargeting: {}, planner coefficients: {}.\n",
            n.duration_s,
            n.delta_v_m_s,
            n.fuel_kg,
            n.osc_sma_km,
            n.osc_ecc,
            n.mean_sma_km,
            n.mean_ecc,
            n.elements,
            n.retarget,
            n.planner_coefficients
        );
    }
    if let Some(p) = &r.paper {
        beside_the_paper(&mut s, r, p);
    }
    rest_of_markdown(s, r, notes)
}

/// The side-by-side table with the paper's figures (the paper's case only).
fn beside_the_paper(s: &mut String, r: &McReport, p: &PaperFigures) {
    let _ = writeln!(s, "## Beside the paper (section 3.3, Appendix B)\n");
    let _ = writeln!(
        s,
        "| quantity | paper | apsis osculating | apsis mean (Brouwer-Lyddane) |"
    );
    let _ = writeln!(s, "|---|---|---|---|");
    let _ = writeln!(
        s,
        "| SMA mean (km) | {:.2} | {:.3} | {:.3} |",
        p.sma_mean_km, r.sma_km.mean, r.mean_elements.sma_km.mean
    );
    let _ = writeln!(
        s,
        "| SMA bias from 6917 km (km) | {:.2} | {:.3} | {:.3} |",
        p.sma_mean_km - p.target_sma_km,
        r.sma_km.mean - p.target_sma_km,
        r.mean_elements.sma_km.mean - p.target_sma_km
    );
    let _ = writeln!(
        s,
        "| SMA sigma (km) | {:.3} | {:.3} | {:.3} |",
        p.sma_std_km, r.sma_km.std, r.mean_elements.sma_km.std
    );
    let _ = writeln!(
        s,
        "| ecc mean | {:.4} | {:.6} | {:.6} |",
        p.ecc_mean, r.ecc.mean, r.mean_elements.ecc.mean
    );
    let _ = writeln!(
        s,
        "| ecc sigma | {:.6} | {:.6} | {:.6} |",
        p.ecc_std, r.ecc.std, r.mean_elements.ecc.std
    );
    let _ = writeln!(
        s,
        "| RIC position 1-sigma (km), RSS of components | {:.3} | {:.3} | |",
        p.position_1sigma_km, r.position_km_1sigma_magnitude
    );
    let _ = writeln!(
        s,
        "| RIC position, sigma of the magnitude (km) | {:.3} | {:.3} | |",
        p.position_1sigma_km, r.position_km_magnitude_std
    );
    let _ = writeln!(
        s,
        "| RIC velocity 1-sigma (km/s), RSS | {:.6} | {:.6} | |",
        p.velocity_1sigma_kms, r.velocity_kms_1sigma_magnitude
    );
    let _ = writeln!(
        s,
        "| RIC velocity, sigma of the magnitude (km/s) | {:.6} | {:.6} | |",
        p.velocity_1sigma_kms, r.velocity_kms_magnitude_std
    );
    let _ = writeln!(
        s,
        "| orbit radius sigma (km) | {:.4} (200-trial pilot) | {:.4} | |\n",
        p.pilot_radius_sigma_km, r.radius_km.std
    );
}

/// The sections after the comparison with the paper: percentiles, RIC offsets,
/// sample size, variance shares, notes and files.
fn rest_of_markdown(mut s: String, r: &McReport, notes: &[String]) -> String {
    percentiles(&mut s, r);
    ric_offsets(&mut s, r);
    sample_size(&mut s, r);
    variance_shares(&mut s, r);
    notes_and_files(&mut s, r, notes);
    s
}

/// The outcomes' mean, spread and percentiles (the burn's when there is one).
fn percentiles(s: &mut String, r: &McReport) {
    let _ = writeln!(s, "## Percentiles\n");
    let _ = writeln!(s, "| outcome | mean | std | min | p05 | p50 | p95 | max |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    let row = |s: &mut String, name: &str, st: &Stat, prec: usize| {
        let _ = writeln!(
            s,
            "| {name} | {:.p$} | {:.p$} | {:.p$} | {:.p$} | {:.p$} | {:.p$} | {:.p$} |",
            st.mean,
            st.std,
            st.min,
            st.p05,
            st.p50,
            st.p95,
            st.max,
            p = prec
        );
    };
    row(s, "osculating SMA (km)", &r.sma_km, 3);
    row(s, "osculating ecc", &r.ecc, 6);
    row(s, "mean SMA (km)", &r.mean_elements.sma_km, 3);
    row(s, "mean ecc", &r.mean_elements.ecc, 6);
    row(s, "radius (km)", &r.radius_km, 3);
    if let Some(b) = &r.burn {
        row(s, "planned delta-V (m/s)", &b.planned_dv_m_s, 4);
        row(s, "executed delta-V (m/s)", &b.executed_dv_m_s, 4);
        row(s, "duration (s)", &b.duration_s, 3);
        row(s, "fuel (kg)", &b.fuel_kg, 4);
    }
    let _ = writeln!(s);
}

/// The RIC offsets from the nominal trial: 1-sigma and mean, position and velocity.
fn ric_offsets(s: &mut String, r: &McReport) {
    let _ = writeln!(
        s,
        "## RIC offsets from the nominal trial at the target epoch\n"
    );
    let _ = writeln!(s, "| | radial | in-track | cross-track |");
    let _ = writeln!(s, "|---|---|---|---|");
    let v3 =
        |a: &[f64; 3], prec: usize| format!("{:.p$} | {:.p$} | {:.p$}", a[0], a[1], a[2], p = prec);
    let _ = writeln!(
        s,
        "| position 1-sigma (km) | {} |",
        v3(&r.ric_position_km_1sigma, 4)
    );
    let _ = writeln!(
        s,
        "| position mean (km) | {} |",
        v3(&r.ric_position_km_mean, 4)
    );
    let _ = writeln!(
        s,
        "| velocity 1-sigma (km/s) | {} |",
        v3(&r.ric_velocity_kms_1sigma, 7)
    );
    let _ = writeln!(
        s,
        "| velocity mean (km/s) | {} |\n",
        v3(&r.ric_velocity_kms_mean, 7)
    );
}

/// The trials the sample-size rule asks for, from the pilot and the whole study.
fn sample_size(s: &mut String, r: &McReport) {
    let n = &r.sample_size;
    let _ = writeln!(s, "## Sample size, n = (z sigma / E)^2\n");
    let _ = writeln!(
        s,
        "z = {}, E = {} km. Paper: {} (it ran 1200). \
         This study: pilot of {} trials, radius sigma {:.4} km gives {} trials; the whole \
         study's radius sigma {:.4} km gives {}; its osculating SMA sigma {:.4} km gives {}.\n",
        n.z,
        n.precision_km,
        match (n.paper_pilot_sigma_km, n.paper_required_trials) {
            (Some(sigma_km), Some(trials)) =>
                format!("pilot sigma {sigma_km} km gives {trials} trials"),
            _ => "no pilot sigma given".to_string(),
        },
        n.pilot_trials,
        n.pilot_radius_sigma_km,
        n.pilot_required_trials,
        n.radius_sigma_km,
        n.required_trials,
        n.sma_sigma_km,
        n.sma_required_trials
    );
}

/// The variance shares by regression and, when run, one source at a time.
fn variance_shares(s: &mut String, r: &McReport) {
    if let Some(g) = &r.regression_shares {
        let _ = writeln!(
            s,
            "## Variance shares (regression on the {} trials)\n",
            g.trials
        );
        let _ = writeln!(
            s,
            "Each outcome is fitted by least squares on the drawn inputs of every trial, grouped \
             by source; a source's sigma is that of its fitted part, its share that part's \
             variance over the summed parts (first-order, linear; no extra trials). R^2 is the \
             fraction of the variance the fit explains: SMA {:.4}, ecc {:.4}, mean SMA {:.4}, \
             RIC position {:.4}, RIC velocity {:.4}.\n",
            g.r_squared_sma,
            g.r_squared_ecc,
            g.r_squared_mean_sma,
            g.r_squared_position,
            g.r_squared_velocity
        );
        share_table(s, &g.sources);
    }
    if let Some(shares) = &r.shares {
        let _ = writeln!(s, "## One source at a time\n");
        let _ = writeln!(
            s,
            "Each row is a study with only that source on (common random numbers: the \
             source's draws are those of the full study). Shares are fractions of the summed \
             one-source variances; rows without a share are diagnostics outside the sum.\n"
        );
        share_table(s, shares);
    }
}

/// The study's notes and the files it wrote.
fn notes_and_files(s: &mut String, r: &McReport, notes: &[String]) {
    if !notes.is_empty() {
        let _ = writeln!(s, "## Notes\n");
        for n in notes {
            let _ = writeln!(s, "- {n}");
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s, "## Files\n");
    let _ = writeln!(s, "- per-trial results: `{}`", r.per_trial_csv);
    for p in &r.plots {
        let _ = writeln!(s, "- plot: `{p}`");
    }
}

fn share_table(s: &mut String, rows: &[SourceShare]) {
    let _ = writeln!(
        s,
        "| source | trials | osc SMA sigma (km) | share | osc ecc sigma | share | mean SMA sigma (km) | share | RIC pos (km) | share | RIC vel (km/s) | share |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    let sh = |x: Option<f64>| x.map(pct).unwrap_or_else(|| "-".into());
    for x in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {:.4} | {} | {:.7} | {} | {:.4} | {} | {:.4} | {} | {:.7} | {} |",
            x.source,
            x.trials,
            x.sma_km_std,
            sh(x.share_sma),
            x.ecc_std,
            sh(x.share_ecc),
            x.mean_sma_km_std,
            sh(x.share_mean_sma),
            x.position_km_1sigma,
            sh(x.share_position),
            x.velocity_kms_1sigma,
            sh(x.share_velocity)
        );
    }
    let _ = writeln!(s);
}

/// Write the JSON and Markdown summaries.
pub fn write_summaries(r: &McReport, notes: &[String]) -> Result<()> {
    let json = serde_json::to_string_pretty(r).map_err(|e| ApsisError::Model {
        model: "monte carlo report".into(),
        reason: e.to_string(),
    })?;
    write_atomic_str(Path::new(&r.summary_json), &(json + "\n"))?;
    write_atomic_str(Path::new(&r.summary_markdown), &markdown(r, notes))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// sqrt(1200) = 34.6 rounds to 35; sqrt(4) = 2 is raised to 5; sqrt(10^4) = 100 is
    /// capped at 50.
    #[test]
    fn histogram_bins_by_hand() {
        assert_eq!(histogram_bins(1200), 35);
        assert_eq!(histogram_bins(4), 5);
        assert_eq!(histogram_bins(10_000), 50);
    }

    #[test]
    fn goal_markers_name_the_elements() {
        let t = PlotTargets {
            sma_km: Some((6917.0, "mean".into())),
            ecc: None,
        };
        assert_eq!(
            goal_markers(&t),
            (
                Some((6917.0, "target a = 6917 km (mean elements)".to_string())),
                None
            )
        );
    }
}
