//! The products of `apsis propagate` people read, rendered from its data
//! ([`crate::scenario::propagation::PropagateReport`]): the Markdown summary, the
//! ephemeris CSV, and the review report (Markdown + single-file HTML with the mean
//! perigee/apogee plot inline).

use std::path::Path;

use crate::elements::mean::mean_elements;
use crate::report::document::{describe_data_file, Report};
use crate::scenario::propagation::{PropagateReport, StateReport};
use crate::schema::problem::Problem;
use crate::{Result, SpacecraftState};

/// The Markdown summary (`summary.md`, and what `apsis propagate` prints): the
/// initial and final states, the OPM maneuvers flown, the models.
pub fn summary_markdown(r: &PropagateReport) -> String {
    let mut s = format!("# Propagation: {}\n\n", r.problem);
    state_table(&mut s, r);
    maneuvers_table(&mut s, r);
    models(&mut s, r);
    s
}

/// The initial and final states with their osculating and mean elements.
fn state_table(s: &mut String, r: &PropagateReport) {
    s.push_str("| | initial | final |\n|---|---|---|\n");
    let (i, f) = (&r.initial, &r.final_);
    let row = |name: &str, a: String, b: String| format!("| {name} | {a} | {b} |\n");
    s.push_str(&row(
        "epoch (UTC)",
        i.epoch_utc.clone(),
        f.epoch_utc.clone(),
    ));
    for k in 0..3 {
        s.push_str(&row(
            &format!("r{} (km, EME2000)", ["x", "y", "z"][k]),
            format!("{:.6}", i.position_km[k]),
            format!("{:.6}", f.position_km[k]),
        ));
    }
    for k in 0..3 {
        s.push_str(&row(
            &format!("v{} (km/s)", ["x", "y", "z"][k]),
            format!("{:.9}", i.velocity_kms[k]),
            format!("{:.9}", f.velocity_kms[k]),
        ));
    }
    s.push_str(&row(
        "osculating SMA (km)",
        format!("{:.6}", i.osculating.sma_km),
        format!("{:.6}", f.osculating.sma_km),
    ));
    s.push_str(&row(
        "osculating ECC",
        format!("{:.7}", i.osculating.ecc),
        format!("{:.7}", f.osculating.ecc),
    ));
    s.push_str(&row(
        "osculating INC (deg)",
        format!("{:.6}", i.osculating.inc_deg),
        format!("{:.6}", f.osculating.inc_deg),
    ));
    s.push_str(&row(
        "mean SMA (km)",
        format!("{:.6}", i.mean.sma_km),
        format!("{:.6}", f.mean.sma_km),
    ));
    s.push_str(&row(
        "mean ECC",
        format!("{:.7}", i.mean.ecc),
        format!("{:.7}", f.mean.ecc),
    ));
    s.push_str(&row(
        "mean perigee x apogee (km)",
        format!("{:.3} x {:.3}", i.mean.perigee_alt_km, i.mean.apogee_alt_km),
        format!("{:.3} x {:.3}", f.mean.perigee_alt_km, f.mean.apogee_alt_km),
    ));
}

/// The OPM maneuvers flown, when there are any.
fn maneuvers_table(s: &mut String, r: &PropagateReport) {
    if !r.maneuvers.is_empty() {
        s.push_str("\nOPM maneuvers flown:\n\n| ignition (UTC) | duration (s) | OPM delta-V (m/s) | integrated (m/s) | mass before / after (kg) |\n|---|---|---|---|---|\n");
        for m in &r.maneuvers {
            s.push_str(&format!(
                "| {} | {:.3} | {:.6} | {:.6} | {:.3} / {:.3} |\n",
                m.ignition_utc,
                m.duration_s,
                m.delta_v_m_s,
                m.executed_delta_v_m_s,
                m.mass_before_kg,
                m.mass_after_kg
            ));
        }
    }
}

/// The models and the integrator's counts.
fn models(s: &mut String, r: &PropagateReport) {
    s.push_str("\nModels:\n\n");
    for m in &r.models {
        s.push_str(&format!("- {m}\n"));
    }
    s.push_str(&format!(
        "\n{} force evaluations, {} integrator steps.\n",
        r.force_evaluations, r.steps
    ));
}

/// The ephemeris as CSV: UTC epoch, EME2000 state, osculating and mean SMA/ECC.
pub fn ephemeris_csv(samples: &[SpacecraftState]) -> Result<String> {
    let mut s = String::from("epoch_utc,x_km,y_km,z_km,vx_kms,vy_kms,vz_kms,mass_kg,osc_sma_km,osc_ecc,mean_sma_km,mean_ecc,mean_perigee_alt_km,mean_apogee_alt_km\n");
    for st in samples {
        let r = StateReport::of(st)?;
        s.push_str(&format!(
            "{},{:.6},{:.6},{:.6},{:.9},{:.9},{:.9},{:.6},{:.6},{:.8},{:.6},{:.8},{:.4},{:.4}\n",
            r.epoch_utc,
            r.position_km[0],
            r.position_km[1],
            r.position_km[2],
            r.velocity_kms[0],
            r.velocity_kms[1],
            r.velocity_kms[2],
            r.mass_kg,
            r.osculating.sma_km,
            r.osculating.ecc,
            r.mean.sma_km,
            r.mean.ecc,
            r.mean.perigee_alt_km,
            r.mean.apogee_alt_km
        ));
    }
    Ok(s)
}

/// Mean perigee and apogee altitudes of the samples the plot draws, km, against days
/// from the first sample.
struct AltitudeSeries {
    days: Vec<f64>,
    perigee: Vec<f64>,
    apogee: Vec<f64>,
}

impl AltitudeSeries {
    /// The series of `samples` (only the samples the plot draws need their mean elements).
    fn of(samples: &[SpacecraftState]) -> Result<Self> {
        let t0 = samples
            .first()
            .map(|s| s.epoch)
            .unwrap_or(hifitime::Epoch::from_tai_seconds(0.0));
        let mut days = Vec::with_capacity(samples.len());
        let mut perigee = Vec::with_capacity(samples.len());
        let mut apogee = Vec::with_capacity(samples.len());
        // Only the samples the plot draws need their mean elements.
        for s in crate::report::plot::plot_indices(samples.len())
            .into_iter()
            .map(|i| &samples[i])
        {
            let m = mean_elements(&s.position_km, &s.velocity_kms)?;
            days.push((s.epoch.to_tai_duration() - t0.to_tai_duration()).to_seconds() / 86_400.0);
            perigee.push(m.perigee_altitude_km());
            apogee.push(m.apogee_altitude_km());
        }
        Ok(Self {
            days,
            perigee,
            apogee,
        })
    }
}

/// The self-contained review report (Markdown + single-file HTML with the plot
/// inline), written as `<stem>.md` and `<stem>.html` into `out_dir`.
pub fn write_review_report(
    problem: &Problem,
    report: &PropagateReport,
    samples: &[SpacecraftState],
    out_dir: &Path,
    stem: &str,
) -> Result<()> {
    let AltitudeSeries {
        days,
        perigee,
        apogee,
    } = AltitudeSeries::of(samples)?;
    let svg = crate::report::plot::altitude_history_svg(
        &format!("{}: mean perigee and apogee altitude", report.problem),
        &days,
        &perigee,
        &apogee,
        None,
        &[],
    )?;
    let mut r = Report::new(&format!("apsis propagate: {}", report.problem));
    summary(&mut r, report, &days, samples.len());
    r.heading(2, "Models");
    r.list(&report.models);
    element_table(&mut r, report)?;
    final_state_table(&mut r, report)?;
    r.image("Mean perigee and apogee altitude", "altitude.svg", &svg);
    assumptions(&mut r, problem);
    data_and_inputs(&mut r, problem, report);
    r.write(out_dir, stem)
}

/// The summary lines (span, final mean orbit, mean SMA change) and the span in words.
fn summary(r: &mut Report, report: &PropagateReport, days: &[f64], sample_count: usize) {
    let (i, f) = (&report.initial.mean, &report.final_.mean);
    let span_d = days.last().copied().unwrap_or(0.0);
    r.summary(&[
        (
            "Status",
            format!("**propagated** {span_d:.3} days, {} samples", sample_count),
        ),
        (
            "Final mean orbit",
            format!(
                "{:.3} x {:.3} km at {} UTC",
                f.perigee_alt_km, f.apogee_alt_km, report.final_.epoch_utc
            ),
        ),
        (
            "Mean SMA change",
            format!(
                "{:+.4} km ({:.6} to {:.6} km)",
                f.sma_km - i.sma_km,
                i.sma_km,
                f.sma_km
            ),
        ),
    ]);
    r.paragraph(&format!(
        "Propagation from {} to {} UTC in EME2000.",
        report.initial.epoch_utc, report.final_.epoch_utc,
    ));
}

/// Osculating and mean elements, initial against final.
fn element_table(r: &mut Report, report: &PropagateReport) -> Result<()> {
    let rows: Vec<Vec<String>> = [
        (
            "osculating SMA (km)",
            report.initial.osculating.sma_km,
            report.final_.osculating.sma_km,
            6,
        ),
        (
            "osculating ECC",
            report.initial.osculating.ecc,
            report.final_.osculating.ecc,
            7,
        ),
        (
            "mean SMA (km)",
            report.initial.mean.sma_km,
            report.final_.mean.sma_km,
            6,
        ),
        (
            "mean ECC",
            report.initial.mean.ecc,
            report.final_.mean.ecc,
            7,
        ),
        (
            "mean inclination (deg)",
            report.initial.mean.inc_deg,
            report.final_.mean.inc_deg,
            6,
        ),
        (
            "mean perigee altitude (km)",
            report.initial.mean.perigee_alt_km,
            report.final_.mean.perigee_alt_km,
            3,
        ),
        (
            "mean apogee altitude (km)",
            report.initial.mean.apogee_alt_km,
            report.final_.mean.apogee_alt_km,
            3,
        ),
    ]
    .iter()
    .map(|(n, a, b, d)| vec![n.to_string(), format!("{a:.*}", d), format!("{b:.*}", d)])
    .collect();
    r.table(&["quantity", "initial", "final"], &rows)?;
    Ok(())
}

/// The final EME2000 position and velocity.
fn final_state_table(r: &mut Report, report: &PropagateReport) -> Result<()> {
    let state_rows: Vec<Vec<String>> = (0..3)
        .map(|k| {
            vec![
                ["x", "y", "z"][k].to_string(),
                format!("{:.6}", report.final_.position_km[k]),
                format!("{:.9}", report.final_.velocity_kms[k]),
            ]
        })
        .collect();
    r.heading(2, "Final state (EME2000)");
    r.table(&["axis", "position (km)", "velocity (km/s)"], &state_rows)?;
    Ok(())
}

/// The altitude convention, the Earth orientation and ephemeris, and the integrator.
fn assumptions(r: &mut Report, problem: &Problem) {
    r.assumptions(&[
        "Altitudes are above the equatorial radius 6378.1363 km; mean elements are Brouwer-Lyddane (J2 short-period terms removed, GMAT BrouwerMeanShort).",
        "Earth orientation: FK5 / IAU-1976/1980 with IERS C04 EOP (GMAT EarthFixed); Sun and Moon: analytic VSOP2000/ELP (moon98) in EME2000.",
        format!("Integrator: {}.", problem.integrator.describe()).as_str(),
    ]);
}

/// The data files read, their usage, and the problem file echoed.
fn data_and_inputs(r: &mut Report, problem: &Problem, report: &PropagateReport) {
    let files: Vec<_> = report
        .data_files
        .iter()
        .filter_map(|p| describe_data_file(p).ok())
        .collect();
    r.markdown_section(&crate::data::usage::section_markdown());
    r.data_files(&files);
    let text = std::fs::read_to_string(&problem.source_path).unwrap_or_default();
    r.inputs_echoed(&problem.source_path.display().to_string(), &text);
}

#[cfg(test)]
mod tests {
    use super::*;
    use hifitime::{Duration, Epoch};
    use nalgebra::Vector3;

    /// The plot's time axis is days from the first sample: samples 12 h apart fall at
    /// 0 and 0.5 days; a circular 500 km orbit's mean perigee and apogee stay within a
    /// few km of 500 km (J2 short-period terms removed).
    #[test]
    fn the_altitude_series_counts_days_from_the_first_sample() {
        let t0 = Epoch::from_gregorian_utc_at_midnight(2022, 1, 1);
        let r = crate::constants::R_EARTH_KM + 500.0;
        let v = (crate::constants::MU_EARTH_KM3S2 / r).sqrt();
        let s = |t: Epoch| SpacecraftState {
            epoch: t,
            position_km: Vector3::new(r, 0.0, 0.0),
            velocity_kms: Vector3::new(0.0, v * 0.5f64.sqrt(), v * 0.5f64.sqrt()),
            mass_kg: 100.0,
        };
        let series =
            AltitudeSeries::of(&[s(t0), s(t0 + Duration::from_seconds(43_200.0))]).unwrap();
        assert_eq!(series.days, vec![0.0, 0.5]);
        for (p, a) in series.perigee.iter().zip(&series.apogee) {
            assert!(
                p <= a && (p - 500.0).abs() < 20.0 && (a - 500.0).abs() < 20.0,
                "{p} {a}"
            );
        }
    }
}
