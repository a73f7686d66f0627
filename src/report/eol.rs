//! The end-of-life products people read, rendered from the deorbit budget
//! ([`crate::eol::EolReport`]): the Markdown section (also part of `apsis evaluate`'s
//! report), the deorbit plot, and the writer of them with the JSON.

use std::fmt::Write as _;
use std::path::Path;

use crate::eol::EolReport;
use crate::files::atomic::write_atomic_str;
use crate::{ApsisError, Result};

/// Write `eol.json` and `eol.md`.
pub fn write_products(r: &EolReport, out_dir: &Path) -> Result<()> {
    std::fs::create_dir_all(out_dir).map_err(|e| ApsisError::io(out_dir, e))?;
    let json = serde_json::to_string_pretty(r).map_err(|e| ApsisError::Model {
        model: "eol report".into(),
        reason: e.to_string(),
    })?;
    write_atomic_str(&out_dir.join("eol.json"), &json)?;
    write_atomic_str(&out_dir.join("deorbit.svg"), &deorbit_svg(r)?)?;
    write_atomic_str(&out_dir.join("eol.md"), &markdown(r))
}

/// The deorbit plot (`deorbit.svg`): mean perigee and apogee from the start orbit
/// and across each designed burn, against hours from the start orbit's epoch, with
/// each burn's goal perigee.
pub fn deorbit_svg(r: &EolReport) -> Result<String> {
    let t0 = crate::time::parse_epoch(&r.start_orbit.epoch_utc)?;
    let steps = r
        .deorbit_burns
        .iter()
        .filter(|b| !b.start_utc.is_empty())
        .map(|b| {
            let start = crate::time::parse_epoch(&b.start_utc)?;
            let ignition_h = (start.to_tai_duration() - t0.to_tai_duration()).to_seconds() / 3600.0;
            Ok(crate::report::plot::DeorbitStep {
                ignition_h,
                cutoff_h: ignition_h + b.duration_s / 3600.0,
                perigee_km: b.post_perigee_alt_km,
                apogee_km: b.post_apogee_alt_km,
                goal_perigee_km: b.goal_perigee_alt_km,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    crate::report::plot::deorbit_svg(
        &format!(
            "Deorbit: {:.2} kg, margin {:.2} kg against {} kg",
            r.deorbit_fuel_kg, r.margin_kg, r.required_reserve_kg
        ),
        (r.start_orbit.perigee_alt_km, r.start_orbit.apogee_alt_km),
        &steps,
    )
}

/// The Markdown section.
pub fn markdown(r: &EolReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "## End of life (controlled reentry)\n");
    let _ = writeln!(
        s,
        "From {:.1} x {:.1} km at {} with {:.2} kg of fuel at {:.0} kPa.\n",
        r.start_orbit.perigee_alt_km,
        r.start_orbit.apogee_alt_km,
        r.start_orbit.epoch_utc,
        r.fuel_available_kg,
        r.tank_pressure_start_kpa
    );
    let _ = writeln!(s, "| Step | Goal perigee (km) | Start (UTC) | Duration (s) | Fuel (kg) | dV (m/s) | Mean thrust/jet (N) | Tank (kPa) | Post perigee x apogee (km) | Status |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for b in &r.deorbit_burns {
        let _ = writeln!(
            s,
            "| {} | {:.0} | {} | {:.1} | {:.2} | {:.2} | {:.2} | {:.0} -> {:.0} | {:.1} x {:.1} | {} |",
            b.step,
            b.goal_perigee_alt_km,
            b.start_utc,
            b.duration_s,
            b.fuel_kg,
            b.delta_v_m_s,
            b.mean_thrust_per_jet_n,
            b.tank_pressure_start_kpa,
            b.tank_pressure_end_kpa,
            b.post_perigee_alt_km,
            b.post_apogee_alt_km,
            b.status
        );
    }
    let _ = writeln!(
        s,
        "\nDeorbit fuel {:.2} kg (largest burn {:.2} kg; the {:.1} kg reserve is {:.1} % of it), residual {:.2} kg: margin {:.2} kg against {:.1} kg required: {}.\n",
        r.deorbit_fuel_kg,
        r.largest_deorbit_burn_kg,
        r.required_reserve_kg,
        100.0 * r.reserve_fraction_of_largest,
        r.unusable_residual_kg,
        r.margin_kg,
        r.required_reserve_kg,
        if r.reserve_met { "MET" } else { "NOT MET" }
    );
    for a in &r.assumptions {
        let _ = writeln!(s, "- {a}");
    }
    s
}
