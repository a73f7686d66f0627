//! The products of `apsis evaluate` people read, rendered from the campaign's data
//! ([`crate::campaign::report::CampaignReport`]): the Markdown report (the paper's
//! Table 2 columns beside its published values), the per-burn and history CSVs, the
//! mean perigee/apogee plot, and the writer of all of them with the JSON.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::campaign::report::{CampaignReport, PostBurnOrbit};
use crate::files::atomic::write_atomic_str;
use crate::report::plot::{campaign_altitude_svg, AltitudeBand, BurnMark};
use crate::schema::campaign::BurnReference;
use crate::{ApsisError, Result};

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "--".to_string(), |x| format!("{x:.digits$}"))
}

/// The Markdown report.
pub fn markdown(r: &CampaignReport) -> String {
    let mut s = String::new();
    header(&mut s, r);
    burns_table(&mut s, r);
    totals(&mut s, r);
    constraints(&mut s, r);
    if let Some(e) = &r.eol {
        let _ = writeln!(s, "\n{}", crate::report::eol::markdown(e));
    }
    let _ = writeln!(s, "\n## Assumptions\n");
    for a in &r.assumptions {
        let _ = writeln!(s, "- {a}");
    }
    let _ = writeln!(s, "\n![perigee and apogee](altitude.svg)");
    s
}

/// Title, problem file, models and the initial orbit.
fn header(s: &mut String, r: &CampaignReport) {
    let _ = writeln!(
        s,
        "# Campaign {}\n",
        r.name.as_deref().unwrap_or("(unnamed)")
    );
    let _ = writeln!(s, "Problem file: `{}`\n", r.problem_file);
    let _ = writeln!(s, "Force model: {}\n", r.force_models.join(", "));
    let _ = writeln!(s, "Propulsion: {}\n", r.propulsion);
    let _ = writeln!(
        s,
        "Initial mean orbit: {:.1} x {:.1} km at {}\n",
        r.initial_orbit.perigee_alt_km, r.initial_orbit.apogee_alt_km, r.initial_orbit.epoch_utc
    );
}

/// The burns table: the paper's Table 2 columns, its value in brackets where given.
fn burns_table(s: &mut String, r: &CampaignReport) {
    let _ = writeln!(
        s,
        "## Burns (paper Table 2 columns; paper's value in brackets where given)\n"
    );
    let _ = writeln!(
        s,
        "| # | Type | Start (UTC) | Post perigee (km) | Post apogee (km) | Duration (s) | Fuel (kg) | Finite dV (m/s) | Mean thrust/jet (N) | Tank (kPa) | Fuel left (kg) | Status |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for b in &r.burns {
        let rf = b.reference.unwrap_or(BurnReference {
            duration_s: None,
            fuel_kg: None,
            delta_v_m_s: None,
            mean_thrust_per_jet_n: None,
            post_perigee_alt_km: None,
            post_apogee_alt_km: None,
        });
        let br = |v: Option<f64>, d: usize| v.map_or(String::new(), |x| format!(" [{x:.d$}]"));
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.2}{} | {:.2}{} | {:.1}{} | {:.3}{} | {:.3}{} | {:.2}{} | {:.0} -> {:.0} | {:.2} | {} |",
            b.index,
            b.burn_type,
            b.start_utc,
            b.post_perigee_alt_km,
            br(rf.post_perigee_alt_km, 1),
            b.post_apogee_alt_km,
            br(rf.post_apogee_alt_km, 1),
            b.duration_s,
            br(rf.duration_s, 1),
            b.fuel_kg,
            br(rf.fuel_kg, 3),
            b.delta_v_m_s,
            br(rf.delta_v_m_s, 3),
            b.mean_thrust_per_jet_n,
            br(rf.mean_thrust_per_jet_n, 1),
            b.tank_pressure_start_kpa,
            b.tank_pressure_end_kpa,
            b.fuel_remaining_kg,
            b.status
        );
    }
}

/// The campaign's totals and its final orbit.
fn totals(s: &mut String, r: &CampaignReport) {
    let _ = writeln!(
        s,
        "\nTotals: fuel {:.3} kg, finite-burn delta-V {:.3} m/s, burn time {:.1} s; fuel left {:.2} kg at {:.0} kPa.\n",
        r.total_fuel_kg, r.total_delta_v_m_s, r.total_burn_duration_s, r.fuel_remaining_kg, r.tank_pressure_final_kpa
    );
    let _ = writeln!(
        s,
        "Final mean orbit: {:.2} x {:.2} km at {}. Continuous replay of the campaign differs from the burn-by-burn design by {:.3} m.\n",
        r.final_orbit.perigee_alt_km, r.final_orbit.apogee_alt_km, r.final_orbit.epoch_utc, r.replay_difference_m
    );
}

/// The band, every violation and the warnings.
fn constraints(s: &mut String, r: &CampaignReport) {
    let _ = writeln!(s, "## Constraints\n");
    let _ = writeln!(
        s,
        "Science band {:.0}-{:.0} km (mean perigee and apogee).\n",
        r.band.min_alt_km, r.band.max_alt_km
    );
    if r.band_violations.is_empty() && r.constraint_violations.is_empty() {
        let _ = writeln!(s, "No violations.\n");
    }
    for v in &r.band_violations {
        let _ = writeln!(
            s,
            "- VIOLATION {} ({}): {} {} at {}: {:.2} km against {:.0} km",
            v.burn_name,
            v.phase,
            v.constraint,
            if v.constraint.contains("min") {
                "(perigee)"
            } else {
                "(apogee)"
            },
            v.epoch_utc,
            v.altitude_km,
            v.limit_km
        );
    }
    for v in &r.constraint_violations {
        let _ = writeln!(
            s,
            "- VIOLATION {}: {}: {}",
            v.burn_name, v.constraint, v.message
        );
    }
    for w in &r.warnings {
        let _ = writeln!(s, "- warning: {w}");
    }
}

/// The per-burn CSV.
pub fn burns_csv(r: &CampaignReport) -> String {
    let mut s = String::from(
        "index,type,start_utc,centre_utc,end_utc,duration_s,fuel_kg,delta_v_ms,mean_thrust_per_jet_n,post_perigee_alt_km,post_apogee_alt_km,tank_pressure_start_kpa,tank_pressure_end_kpa,fuel_remaining_kg,status,ref_duration_s,ref_fuel_kg,ref_delta_v_ms,ref_mean_thrust_per_jet_n,",
    );
    s.push_str(PostBurnOrbit::CSV_HEADER);
    s.push('\n');
    let empty_post = ",".repeat(PostBurnOrbit::CSV_HEADER.matches(',').count());
    for b in &r.burns {
        let rf = b.reference;
        let _ = writeln!(
            s,
            "{},{},{},{},{},{:.3},{:.5},{:.5},{:.4},{:.4},{:.4},{:.2},{:.2},{:.4},{},{},{},{},{},{}",
            b.index,
            b.burn_type,
            b.start_utc,
            b.centre_utc,
            b.end_utc,
            b.duration_s,
            b.fuel_kg,
            b.delta_v_m_s,
            b.mean_thrust_per_jet_n,
            b.post_perigee_alt_km,
            b.post_apogee_alt_km,
            b.tank_pressure_start_kpa,
            b.tank_pressure_end_kpa,
            b.fuel_remaining_kg,
            b.status.replace(',', ";"),
            opt(rf.and_then(|x| x.duration_s), 1),
            opt(rf.and_then(|x| x.fuel_kg), 3),
            opt(rf.and_then(|x| x.delta_v_m_s), 3),
            opt(rf.and_then(|x| x.mean_thrust_per_jet_n), 1),
            b.post_burn
                .as_ref()
                .map_or(empty_post.clone(), PostBurnOrbit::csv_fields),
        );
    }
    s
}

/// The history CSV.
pub fn history_csv(r: &CampaignReport) -> String {
    let mut s = String::from("elapsed_days,mean_perigee_alt_km,mean_apogee_alt_km,burns_done\n");
    for h in &r.history {
        let _ = writeln!(
            s,
            "{:.6},{:.4},{:.4},{}",
            h.elapsed_days, h.perigee_alt_km, h.apogee_alt_km, h.burns_done
        );
    }
    s
}

/// SVG plot of mean perigee and apogee altitude against time, with the band and
/// the burns marked.
pub fn altitude_svg(r: &CampaignReport) -> Result<String> {
    let days: Vec<f64> = r.history.iter().map(|h| h.elapsed_days).collect();
    let perigee: Vec<f64> = r.history.iter().map(|h| h.perigee_alt_km).collect();
    let apogee: Vec<f64> = r.history.iter().map(|h| h.apogee_alt_km).collect();
    let burns: Vec<BurnMark> = r
        .burns
        .iter()
        .enumerate()
        .map(|(i, b)| BurnMark {
            day: b.centre_elapsed_days,
            label: format!("{} {}", i + 1, b.burn_type),
        })
        .collect();
    campaign_altitude_svg(
        &format!(
            "Mean perigee and apogee altitude: {}",
            r.name.as_deref().unwrap_or("campaign")
        ),
        &days,
        &perigee,
        &apogee,
        Some(AltitudeBand {
            low_km: r.band.min_alt_km,
            high_km: r.band.max_alt_km,
        }),
        &burns,
    )
}

/// Write `campaign.json`, `campaign.md`, `burns.csv`, `history.csv` and
/// `altitude.svg` into `out_dir` (created if missing). Returns the paths.
pub fn write_products(r: &CampaignReport, out_dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out_dir).map_err(|e| ApsisError::io(out_dir, e))?;
    let json = serde_json::to_string_pretty(r).map_err(|e| ApsisError::Model {
        model: "campaign report".into(),
        reason: e.to_string(),
    })?;
    let files = [
        ("campaign.json", json),
        ("campaign.md", markdown(r)),
        ("burns.csv", burns_csv(r)),
        ("history.csv", history_csv(r)),
        ("altitude.svg", altitude_svg(r)?),
    ];
    // The deorbit that sets the end-of-life margin, when there is one.
    let deorbit = r
        .eol
        .as_ref()
        .map(crate::report::eol::deorbit_svg)
        .transpose()?
        .map(|svg| ("deorbit.svg", svg));
    let files = files.into_iter().chain(deorbit);
    let mut out = Vec::new();
    for (name, text) in files {
        let p = out_dir.join(name);
        write_atomic_str(&p, &text)?;
        out.push(p);
    }
    Ok(out)
}
