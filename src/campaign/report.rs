//! What `apsis evaluate` reports: the paper's Table 2 columns per burn, totals, the
//! mean perigee/apogee history, constraint violations and the end-of-life margin;
//! and the writers of the JSON, Markdown, CSV, thrust-history and SVG products.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::apsides::ApsisSummary;
use crate::eol::EolReport;
use crate::files::atomic::write_atomic_str;
use crate::schema::campaign::{BandConfig, BurnReference};
use crate::{ApsisError, Result};

use crate::apsides::OrbitSummary;

/// One burn, with the columns of the paper's Table 2 and more.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BurnReport {
    /// 1-based index in the campaign.
    pub index: usize,
    /// Label.
    pub name: String,
    /// `"PR"`, `"PL"`, `"AR"` or `"AL"`.
    #[serde(rename = "type")]
    pub burn_type: String,
    /// Ignition, UTC.
    pub start_utc: String,
    /// Apsis the burn is centred on, UTC.
    pub centre_utc: String,
    /// The same, days since the campaign's initial epoch.
    pub centre_elapsed_days: f64,
    /// Cut-off, UTC.
    pub end_utc: String,
    /// Burn duration, s.
    pub duration_s: f64,
    /// Fuel used, kg.
    pub fuel_kg: f64,
    /// Finite-burn delta-V `int |F/m| dt`, m/s.
    pub delta_v_ms: f64,
    /// Time average of the raw thrust of one jet (before scale factor), N.
    pub mean_thrust_per_jet_n: f64,
    /// Post-burn mean perigee altitude, km.
    pub post_perigee_alt_km: f64,
    /// Post-burn mean apogee altitude, km.
    pub post_apogee_alt_km: f64,
    /// Pre-burn mean perigee altitude (at the apsis the burn is centred on), km.
    pub pre_perigee_alt_km: f64,
    /// Pre-burn mean apogee altitude, km.
    pub pre_apogee_alt_km: f64,
    /// `"perigee"` or `"apogee"`: the altitude the burn type controls; `"duration"`
    /// for a fixed-duration burn.
    pub controlled: String,
    /// Goal on the controlled altitude, km (None: fixed duration).
    pub goal_alt_km: Option<f64>,
    /// What the targeter was given: the controlled altitude, or the equivalent
    /// semi-major axis near circular (see [`super::targeter_goal`]).
    pub targeted: String,
    /// Expected value of the other altitude, km (reported, not controlled).
    pub expected_other_alt_km: Option<f64>,
    /// Tank pressure at ignition, kPa.
    pub tank_pressure_start_kpa: f64,
    /// Tank pressure at cut-off, kPa.
    pub tank_pressure_end_kpa: f64,
    /// Fuel left after the burn, kg.
    pub fuel_remaining_kg: f64,
    /// Total mass after the burn, kg.
    pub mass_after_kg: f64,
    /// Impulsive delta-V that seeded the design, m/s (None for fixed burns).
    pub impulsive_delta_v_ms: Option<f64>,
    /// `"fixed-duration"`, `"converged"`, or the targeter's status message.
    pub status: String,
    /// Targeter iterations (0 for fixed burns).
    pub iterations: usize,
    /// How the apsis was found (None for a burn at a fixed ignition epoch).
    pub apsis: Option<ApsisSummary>,
    /// Published values for comparison, when the problem file gives them.
    pub reference: Option<BurnReference>,
    /// Thrust history file written for this burn (relative to the output folder).
    pub thrust_history_file: Option<String>,
    /// The orbit at cut-off in full: state, osculating and mean elements.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub post_burn: Option<PostBurnOrbit>,
}

/// Six orbital elements, km and degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ElementsReport {
    /// Semi-major axis, km.
    pub sma_km: f64,
    /// Eccentricity.
    pub ecc: f64,
    /// Inclination, deg (EME2000).
    pub inc_deg: f64,
    /// Right ascension of the ascending node, deg.
    pub raan_deg: f64,
    /// Argument of perigee, deg.
    pub argp_deg: f64,
    /// True anomaly (osculating) or mean anomaly (mean elements), deg.
    pub anomaly_deg: f64,
}

/// The orbit at a burn's cut-off (issue 11 item 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PostBurnOrbit {
    /// Cut-off epoch, UTC, to the microsecond.
    pub epoch_utc: String,
    /// Position, EME2000, km.
    pub position_km: [f64; 3],
    /// Velocity, EME2000, km/s.
    pub velocity_kms: [f64; 3],
    /// Total mass, kg.
    pub mass_kg: f64,
    /// Osculating Keplerian elements (mu = 398600.4415 km^3/s^2), anomaly = true anomaly.
    pub osculating: ElementsReport,
    /// Brouwer-Lyddane mean elements (GMAT `BrouwerMeanShort`), anomaly = mean anomaly.
    pub mean: ElementsReport,
}

impl PostBurnOrbit {
    /// From the state at cut-off and its mean elements.
    pub fn new(
        state: &crate::SpacecraftState,
        mean: &crate::elements::mean::MeanElements,
    ) -> crate::Result<Self> {
        let osc = crate::elements::kepler::KeplerianElements::from_cartesian(
            &state.position_km,
            &state.velocity_kms,
            crate::constants::MU_EARTH_KM3S2,
        )?;
        let (r, v) = (state.position_km, state.velocity_kms);
        Ok(Self {
            epoch_utc: crate::time::format_iso_utc_us(state.epoch),
            position_km: [r.x, r.y, r.z],
            velocity_kms: [v.x, v.y, v.z],
            mass_kg: state.mass_kg,
            osculating: ElementsReport {
                sma_km: osc.sma_km,
                ecc: osc.ecc,
                inc_deg: osc.inc_rad.to_degrees(),
                raan_deg: osc.raan_rad.to_degrees(),
                argp_deg: osc.argp_rad.to_degrees(),
                anomaly_deg: osc.ta_rad.to_degrees(),
            },
            mean: ElementsReport {
                sma_km: mean.sma_km,
                ecc: mean.ecc,
                inc_deg: mean.inc_rad.to_degrees(),
                raan_deg: mean.raan_rad.to_degrees(),
                argp_deg: mean.argp_rad.to_degrees(),
                anomaly_deg: mean.mean_anomaly_rad.to_degrees(),
            },
        })
    }

    /// CSV header of [`Self::csv_fields`].
    pub const CSV_HEADER: &'static str = "end_epoch_utc_us,end_x_km,end_y_km,end_z_km,end_vx_kms,end_vy_kms,end_vz_kms,end_mass_kg,osc_sma_km,osc_ecc,osc_inc_deg,osc_raan_deg,osc_argp_deg,osc_ta_deg,mean_sma_km,mean_ecc,mean_inc_deg,mean_raan_deg,mean_argp_deg,mean_ma_deg";

    /// The fields as CSV (full double precision for the state).
    pub fn csv_fields(&self) -> String {
        let e = |x: &ElementsReport| {
            format!(
                "{:.6},{:.9},{:.6},{:.6},{:.6},{:.6}",
                x.sma_km, x.ecc, x.inc_deg, x.raan_deg, x.argp_deg, x.anomaly_deg
            )
        };
        let (r, v) = (self.position_km, self.velocity_kms);
        format!(
            "{},{:.9},{:.9},{:.9},{:.12},{:.12},{:.12},{:.6},{},{}",
            self.epoch_utc,
            r[0],
            r[1],
            r[2],
            v[0],
            v[1],
            v[2],
            self.mass_kg,
            e(&self.osculating),
            e(&self.mean)
        )
    }
}

/// A sample of the mean perigee/apogee history.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HistoryPoint {
    /// Days since the campaign's initial epoch.
    pub elapsed_days: f64,
    /// Mean perigee altitude, km.
    pub perigee_alt_km: f64,
    /// Mean apogee altitude, km.
    pub apogee_alt_km: f64,
    /// Burns completed before this sample.
    pub burns_done: usize,
}

/// An orbit outside the science band.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BandViolation {
    /// The burn whose post-burn orbit (or following coast) violates the band; None
    /// for the initial orbit and the coast before the first burn.
    pub burn: Option<usize>,
    /// Its name, or `"initial orbit"`.
    pub burn_name: String,
    /// `"band minimum"` (mean perigee below `min_alt_km`) or `"band maximum"` (mean
    /// apogee above `max_alt_km`).
    pub constraint: String,
    /// Where: `"post-burn orbit"` or `"coast"`.
    pub phase: String,
    /// First epoch of the violation, UTC.
    pub epoch_utc: String,
    /// Worst altitude reached, km.
    pub altitude_km: f64,
    /// The limit, km.
    pub limit_km: f64,
}

/// Any other constraint the campaign breaks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConstraintViolation {
    /// The burn responsible (None: the campaign as a whole).
    pub burn: Option<usize>,
    /// Its name.
    pub burn_name: String,
    /// `"end-of-life reserve"`, `"goal"`, `"checkout interval"`, ...
    pub constraint: String,
    /// What happened, with the numbers.
    pub message: String,
}

/// The whole campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignReport {
    /// Problem name.
    pub name: Option<String>,
    /// Problem file.
    pub problem_file: String,
    /// Force models of the propagation.
    pub force_models: Vec<String>,
    /// Propulsion summary (jets, scale factor and convention, Isp, g0, thruster model).
    pub propulsion: String,
    /// Modelling assumptions, one a line.
    pub assumptions: Vec<String>,
    /// Initial orbit.
    pub initial_orbit: OrbitSummary,
    /// One entry per burn, in order.
    pub burns: Vec<BurnReport>,
    /// Sum of the burns' fuel, kg.
    pub total_fuel_kg: f64,
    /// Sum of the burns' finite-burn delta-V, m/s.
    pub total_delta_v_ms: f64,
    /// Sum of burn durations, s.
    pub total_burn_duration_s: f64,
    /// Fuel left after the campaign, kg.
    pub fuel_remaining_kg: f64,
    /// Tank pressure after the campaign, kPa.
    pub tank_pressure_final_kpa: f64,
    /// Final orbit, after the final coast.
    pub final_orbit: OrbitSummary,
    /// Difference between the burn-by-burn design run and one continuous replay of
    /// the whole campaign at the final epoch, m.
    pub replay_difference_m: f64,
    /// Science band.
    pub band: BandConfig,
    /// Orbits outside the band.
    pub band_violations: Vec<BandViolation>,
    /// Other broken constraints (reserve, goals, checkout).
    pub constraint_violations: Vec<ConstraintViolation>,
    /// Warnings that are not violations.
    pub warnings: Vec<String>,
    /// End-of-life model from the final orbit.
    pub eol: Option<EolReport>,
    /// Mean perigee/apogee history.
    pub history: Vec<HistoryPoint>,
    /// Wall-clock time of the evaluation, s.
    // Timings are in the run log (`run.log`), not in the results: a re-run on the
    // same inputs leaves the results byte for byte unchanged.
    #[serde(skip_serializing, default)]
    pub wall_time_s: f64,
}

impl CampaignReport {
    /// True when no band, reserve or goal constraint is broken.
    pub fn feasible(&self) -> bool {
        self.band_violations.is_empty() && self.constraint_violations.is_empty()
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "--".to_string(), |x| format!("{x:.digits$}"))
}

/// The Markdown report.
pub fn markdown(r: &CampaignReport) -> String {
    let mut s = String::new();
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
            delta_v_ms: None,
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
            b.delta_v_ms,
            br(rf.delta_v_ms, 3),
            b.mean_thrust_per_jet_n,
            br(rf.mean_thrust_per_jet_n, 1),
            b.tank_pressure_start_kpa,
            b.tank_pressure_end_kpa,
            b.fuel_remaining_kg,
            b.status
        );
    }
    let _ = writeln!(
        s,
        "\nTotals: fuel {:.3} kg, finite-burn delta-V {:.3} m/s, burn time {:.1} s; fuel left {:.2} kg at {:.0} kPa.\n",
        r.total_fuel_kg, r.total_delta_v_ms, r.total_burn_duration_s, r.fuel_remaining_kg, r.tank_pressure_final_kpa
    );
    let _ = writeln!(
        s,
        "Final mean orbit: {:.2} x {:.2} km at {}. Continuous replay of the campaign differs from the burn-by-burn design by {:.3} m.\n",
        r.final_orbit.perigee_alt_km, r.final_orbit.apogee_alt_km, r.final_orbit.epoch_utc, r.replay_difference_m
    );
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
    if let Some(e) = &r.eol {
        let _ = writeln!(s, "\n{}", crate::eol::markdown(e));
    }
    let _ = writeln!(s, "\n## Assumptions\n");
    for a in &r.assumptions {
        let _ = writeln!(s, "- {a}");
    }
    let _ = writeln!(s, "\n![perigee and apogee](altitude.svg)");
    s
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
            b.delta_v_ms,
            b.mean_thrust_per_jet_n,
            b.post_perigee_alt_km,
            b.post_apogee_alt_km,
            b.tank_pressure_start_kpa,
            b.tank_pressure_end_kpa,
            b.fuel_remaining_kg,
            b.status.replace(',', ";"),
            opt(rf.and_then(|x| x.duration_s), 1),
            opt(rf.and_then(|x| x.fuel_kg), 3),
            opt(rf.and_then(|x| x.delta_v_ms), 3),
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
    let burns: Vec<crate::report::plot::BurnMark> = r
        .burns
        .iter()
        .enumerate()
        .map(|(i, b)| crate::report::plot::BurnMark {
            day: b.centre_elapsed_days,
            label: format!("{} {}", i + 1, b.burn_type),
        })
        .collect();
    crate::report::plot::campaign_altitude_svg(
        &format!(
            "Mean perigee and apogee altitude: {}",
            r.name.as_deref().unwrap_or("campaign")
        ),
        &days,
        &perigee,
        &apogee,
        Some(crate::report::plot::AltitudeBand {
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
        .map(crate::eol::deorbit_svg)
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
