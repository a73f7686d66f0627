//! Export of an evaluated campaign as a GMAT R2026a script, so a reviewer can re-fly
//! the plan in GMAT (issue 7, must-show 3).
//!
//! ## What is exported
//! - `Spacecraft`: the campaign's initial state (EME2000 Cartesian, UTC Gregorian
//!   epoch), dry mass, `Cd`, `Cr`, drag and SRP areas; one blow-down `ChemicalTank`
//!   with the problem's fuel, pressure, temperature, volume and density.
//! - The force model of the problem: spherical-harmonic gravity of the same degree
//!   and order from a GMAT `.cof` file (default GMAT's own `EGM96.cof`), Sun and Moon
//!   point masses, spherical SRP with the problem's flux, Jacchia-Roberts drag with
//!   the CSSI file apsis used (or constant flux).
//! - The burns apsis designed, as `ChemicalThruster` finite burns with apsis's
//!   ignition epochs and durations, and a `ReportFile` row at the start, at every
//!   burn start and end and at the end: UTC epoch, EME2000 state, osculating SMA and
//!   ECC, masses, tank pressure, and GMAT's Brouwer-Lyddane short-period mean SMA and
//!   ECC (`BrouwerShortSMA`, `BrouwerShortECC`).
//!
//! ## Why ChemicalThrusters and not a thrust-history replay
//! GMAT can also replay apsis's thrust history files (`ThrustHistoryFile`). That
//! would check the orbit propagation only: GMAT would apply apsis's thrust
//! samples. With `ChemicalThruster`s GMAT computes the thrust from its own tank
//! pressure as the tank blows down, and its own mass flow, so the re-run is an
//! independent check of the propulsion model too. GMAT's thrusters take a pressure
//! polynomial, so a tabulated thrust curve is fitted ([`super::gmat_fit`]) with each
//! burn's fuel preserved, and the `scale_both` convention maps exactly to GMAT's
//! `DutyCycle = TSF DC`, `ThrustScaleFactor = 1`.
//!
//! ## What apsis expects
//! [`gmat_campaign`] also replays the exported plan in apsis leg by leg, as the
//! script's `Propagate` commands do (coast to ignition, burn, coast), and keeps the
//! state at every report row: [`write_expected_csv`] writes them beside the script
//! for the comparison (`tests/interop/gmat_run_campaign.py`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use hifitime::{Duration, Epoch};

use super::gmat_fit::{fit_thrust_polynomial, gmat_propulsion, ThrustFit};
use super::report::CampaignReport;
use crate::constants::MU_EARTH_KM3S2;
use crate::elements::kepler::KeplerianElements;
use crate::elements::mean::mean_elements;
use crate::files::atomic::write_atomic_str;
use crate::formats::gmat_script::{
    BurnSign, GmatAtmosphere, GmatBurn, GmatDrag, GmatForceModel, GmatPropagator, GmatScenario,
    GmatSpacecraft,
};
use crate::formats::thrust_history::{format_gmat_utc, ThrustHistory};
use crate::propulsion::thruster::{PropulsionSystem, ThrusterConfig};
use crate::scenario::{Scenario, BUNDLED_SPACE_WEATHER};
use crate::schema::problem::{AtmosphereChoice, Problem, SpaceWeatherChoice};
use crate::targeter::scheduled_burn;
use crate::{ApsisError, Result, SpacecraftState};

const CONTEXT: &str = "campaign GMAT export";

/// Name of the script [`gmat_export`] writes.
pub const SCRIPT_FILE: &str = "campaign.script";
/// Name of the apsis states [`gmat_export`] writes beside it.
pub const EXPECTED_FILE: &str = "apsis_expected.csv";

/// The burn epochs of the report are printed to the millisecond; the exact ones
/// (from the thrust histories) must agree with them to this, s.
const EPOCH_CHECK_S: f64 = 1e-3;
/// The fit covers the fuel the campaign uses plus this fraction.
const FIT_MARGIN: f64 = 0.02;

/// Paths and integrator written into the script.
#[derive(Debug, Clone, PartialEq)]
pub struct GmatExportOptions {
    /// `PotentialFile` of the gravity field. Default `EGM96.cof`: a bare name is
    /// looked up in GMAT's own gravity data folder.
    pub potential_file: String,
    /// CSSI space-weather file for GMAT; `None`: the file apsis used, as apsis
    /// resolved its path. GMAT resolves relative paths against its working folder.
    pub space_weather_file: Option<String>,
    /// `ReportFile` path. Default `./campaign_report.txt`: GMAT writes a `./` path
    /// beside the script.
    pub report_file: String,
    /// GMAT integrator settings (default: the reference runs' PrinceDormand78).
    pub propagator: GmatPropagator,
}

impl Default for GmatExportOptions {
    fn default() -> Self {
        Self {
            potential_file: "EGM96.cof".into(),
            space_weather_file: None,
            report_file: "./campaign_report.txt".into(),
            propagator: GmatPropagator::default(),
        }
    }
}

/// One report row as apsis computes it.
#[derive(Debug, Clone, PartialEq)]
pub struct ExpectedRow {
    /// What the row marks: `start`, `burn 1 start`, `burn 1 end`, ..., `end`.
    pub label: String,
    /// State (EME2000, epoch UTC), mass.
    pub state: SpacecraftState,
    /// Osculating semi-major axis (mu 398600.4415), km.
    pub sma_km: f64,
    /// Osculating eccentricity.
    pub ecc: f64,
    /// Brouwer-Lyddane short-period mean semi-major axis, km.
    pub mean_sma_km: f64,
    /// Brouwer-Lyddane mean eccentricity.
    pub mean_ecc: f64,
    /// Fuel in the tank, kg.
    pub fuel_kg: f64,
    /// Tank pressure, kPa.
    pub pressure_kpa: f64,
}

/// A campaign in GMAT form, with apsis's states at the report rows.
#[derive(Debug, Clone)]
pub struct GmatCampaign {
    /// The script's content.
    pub scenario: GmatScenario,
    /// The thrust fit, when the thruster is tabulated.
    pub fit: Option<ThrustFit>,
    /// apsis's states at the script's report rows, in order.
    pub expected: Vec<ExpectedRow>,
}

/// The exact ignition epochs of an evaluated campaign: the first thrust sample of
/// each burn's history, checked against the report's millisecond epochs.
fn burn_starts(report: &CampaignReport, histories: &[ThrustHistory]) -> Result<Vec<Epoch>> {
    if histories.len() != report.burns.len() {
        return Err(ApsisError::invalid(
            CONTEXT,
            "thrust_histories",
            histories.len(),
            format!("expected one per burn ({})", report.burns.len()),
        ));
    }
    let mut starts = Vec::with_capacity(histories.len());
    for (i, (h, b)) in histories.iter().zip(&report.burns).enumerate() {
        let seg = h.segments.first().ok_or_else(|| {
            ApsisError::invalid(CONTEXT, format!("thrust_histories[{i}]"), 0, "no segment")
        })?;
        let first_s = seg.points.first().map_or(0.0, |p| p.time_s);
        let start = seg.start_epoch + Duration::from_seconds(first_s);
        let printed = crate::time::parse_epoch(&b.start_utc)?;
        if (start - printed).to_seconds().abs() > EPOCH_CHECK_S {
            return Err(ApsisError::invalid(
                CONTEXT,
                format!("burns[{i}].start_utc"),
                &b.start_utc,
                format!(
                    "differs from its thrust history's first sample {}",
                    format_gmat_utc(start)
                ),
            ));
        }
        starts.push(start);
    }
    Ok(starts)
}

/// Build the GMAT scenario of an evaluated campaign and apsis's expected states.
pub fn gmat_campaign(
    problem: &Problem,
    report: &CampaignReport,
    histories: &[ThrustHistory],
    options: &GmatExportOptions,
) -> Result<GmatCampaign> {
    let ctx = problem.source_path.display().to_string();
    let config = problem
        .campaign
        .as_ref()
        .ok_or_else(|| ApsisError::invalid(&ctx, "campaign", "missing", "not a campaign"))?;
    if config.burns.len() != report.burns.len() {
        return Err(ApsisError::invalid(
            CONTEXT,
            "report.burns",
            report.burns.len(),
            format!("the problem has {} burns", config.burns.len()),
        ));
    }
    let propulsion = super::propulsion_config(problem)?;
    let dry_mass_kg = problem.dry_mass_kg()?;
    let initial = crate::scenario::initial_state(problem)?;

    // Burns: exact epochs, apsis's durations, the sign of each type.
    let starts = burn_starts(report, histories)?;
    let burns = gmat_burns(report, &config.burns, &starts)?;
    let last_end = burns.last().map_or(initial.epoch, |b| {
        b.start + Duration::from_seconds(b.duration_s)
    });
    let end_epoch = last_end
        + Duration::from_seconds(config.final_coast_s.unwrap_or(config.checkout_interval_s));

    // Propulsion in GMAT form.
    let fit = thrust_fit(&propulsion, report)?;
    let gmat_prop = gmat_propulsion(&propulsion, fit.as_ref())?;

    let force_model = gmat_force_model(problem, options)?;
    let sc = &problem.spacecraft;
    let scenario = GmatScenario {
        spacecraft: GmatSpacecraft {
            epoch: initial.epoch,
            position_km: initial.position_km,
            velocity_kms: initial.velocity_kms,
            dry_mass_kg,
            cd: sc.cd,
            cr: sc.cr,
            drag_area_m2: sc.drag_area_m2,
            srp_area_m2: sc.srp_area_m2,
        },
        propulsion: gmat_prop,
        force_model,
        propagator: options.propagator,
        burns,
        end_epoch,
        report_file: options.report_file.clone(),
        extra_report_columns: vec![
            "Sat.BrouwerShortSMA".into(),
            "Sat.BrouwerShortECC".into(),
            "Sat.Earth.RadPer".into(),
            "Sat.Earth.RadApo".into(),
        ],
        comments: Vec::new(),
    };
    let mut campaign = GmatCampaign {
        scenario,
        fit,
        expected: Vec::new(),
    };
    campaign.scenario.comments = comments(problem, report, &campaign, &propulsion);
    campaign.scenario.validate()?;
    campaign.expected = expected_rows(problem, &campaign.scenario, &propulsion, dry_mass_kg)?;
    Ok(campaign)
}

/// The script's burns: the exact ignition epochs `starts`, the report's durations and
/// the sign of each burn type (the report's type must be the problem's).
fn gmat_burns(
    report: &CampaignReport,
    specs: &[crate::schema::campaign::BurnSpec],
    starts: &[Epoch],
) -> Result<Vec<GmatBurn>> {
    let mut burns = Vec::with_capacity(starts.len());
    for ((start, b), spec) in starts.iter().zip(&report.burns).zip(specs) {
        if b.burn_type != crate::schema::campaign::burn_type_code(spec.burn_type) {
            return Err(ApsisError::invalid(
                CONTEXT,
                format!("burns[{}].type", b.index - 1),
                &b.burn_type,
                "does not match the problem's burn type",
            ));
        }
        burns.push(GmatBurn {
            start: *start,
            duration_s: b.duration_s,
            sign: BurnSign::from(spec.burn_type),
        });
    }
    Ok(burns)
}

/// The GMAT polynomial fitted to a tabulated thrust over the fuel the campaign uses
/// (plus [`FIT_MARGIN`]), each burn's fuel-used interval kept; None for a GMAT
/// polynomial thruster.
fn thrust_fit(
    propulsion: &crate::propulsion::thruster::PropulsionConfig,
    report: &CampaignReport,
) -> Result<Option<ThrustFit>> {
    Ok(match &propulsion.thruster {
        ThrusterConfig::Tabulated { .. } => {
            let mut u = 0.0;
            let mut intervals = Vec::with_capacity(report.burns.len());
            for b in &report.burns {
                intervals.push((u, u + b.fuel_kg));
                u += b.fuel_kg;
            }
            let u_max = (u * (1.0 + FIT_MARGIN)).min(propulsion.tank.fuel_mass_kg);
            Some(fit_thrust_polynomial(propulsion, u_max, &intervals)?)
        }
        ThrusterConfig::GmatPolynomial { .. } => None,
    })
}

fn gmat_force_model(problem: &Problem, options: &GmatExportOptions) -> Result<GmatForceModel> {
    let fm = &problem.force_model;
    let ctx = problem.source_path.display().to_string();
    for body in &fm.third_bodies {
        if body != "Sun" && body != "Moon" {
            return Err(ApsisError::invalid(
                &ctx,
                "force_model.third_bodies",
                body,
                "GMAT export knows Sun and Moon",
            ));
        }
    }
    let drag = match &fm.drag {
        None => None,
        Some(d) => {
            if d.model != AtmosphereChoice::JacchiaRoberts {
                return Err(ApsisError::invalid(
                    &ctx,
                    "force_model.drag.model",
                    "exponential",
                    "apsis's exponential table is not GMAT's: only jacchia-roberts is exported",
                ));
            }
            let cssi_file = match d.space_weather {
                SpaceWeatherChoice::Constant => None,
                SpaceWeatherChoice::Cssi => Some(match &options.space_weather_file {
                    Some(f) => f.clone(),
                    None => match &d.space_weather_file {
                        Some(f) => problem.resolve_path(f),
                        None => crate::files::paths::bundled_data(BUNDLED_SPACE_WEATHER),
                    }
                    .display()
                    .to_string(),
                }),
            };
            Some(GmatDrag {
                atmosphere: GmatAtmosphere::JacchiaRoberts,
                cssi_file,
                f107: d.f107,
                f107a: d.f107a,
                kp: d.kp,
            })
        }
    };
    Ok(GmatForceModel {
        potential_file: options.potential_file.clone(),
        degree: fm.gravity.degree as u32,
        order: fm.gravity.order as u32,
        sun: fm.third_bodies.iter().any(|b| b == "Sun"),
        moon: fm.third_bodies.iter().any(|b| b == "Moon"),
        srp_flux_w_m2: fm.srp.as_ref().map(|s| s.flux_w_m2),
        drag,
    })
}

fn comments(
    problem: &Problem,
    report: &CampaignReport,
    c: &GmatCampaign,
    original: &crate::propulsion::thruster::PropulsionConfig,
) -> Vec<String> {
    let mut out = vec![
        format!(
            "Campaign `{}` as evaluated by apsis {} from {}.",
            report.name.as_deref().unwrap_or("unnamed"),
            env!("CARGO_PKG_VERSION"),
            problem
                .source_path
                .file_name()
                .map_or("?".into(), |f| f.to_string_lossy().to_string())
        ),
        format!(
            "apsis: total fuel {:.6} kg, final mean orbit {:.6} x {:.6} km at {} UTC.",
            report.total_fuel_kg,
            report.final_orbit.perigee_alt_km,
            report.final_orbit.apogee_alt_km,
            report.final_orbit.epoch_utc
        ),
        "Burn epochs and durations are apsis's designs; GMAT computes thrust, mass flow and".into(),
        "tank pressure itself (ChemicalThruster on a BlowDown ChemicalTank).".into(),
    ];
    if original.convention == crate::propulsion::thruster::ScaleConvention::ScaleBoth {
        out.push(format!(
            "apsis scale_both (thrust and mass flow x TSF {} x DC {}) = GMAT DutyCycle {}, ThrustScaleFactor 1.",
            original.thrust_scale_factor, original.duty_cycle, c.scenario.propulsion.duty_cycle
        ));
    }
    if let Some(f) = &c.fit {
        out.push(format!(
            "Thrust per jet C1..C16: GMAT pressure polynomial fitted to the tabulated curve over {:.3} kg used ({:.1} to {:.1} kPa):",
            f.fuel_used_max_kg, f.pressure_range_kpa.0, f.pressure_range_kpa.1
        ));
        out.push(format!(
            "max error {:.4} N (at {:.2} kg used), rms {:.4} N; each burn's fuel for its duration kept (worst {:.1e} relative).",
            f.max_error_n,
            f.max_error_at_fuel_used_kg,
            f.rms_error_n,
            f.burn_time_rel_error
                .iter()
                .fold(0.0_f64, |m, e| m.max(e.abs()))
        ));
    }
    if let Some(d) = &c.scenario.force_model.drag {
        if let Some(f) = &d.cssi_file {
            if !Path::new(f).is_absolute() {
                out.push(format!(
                    "The CSSI file path `{f}` is relative to GMAT's working folder: run from the apsis repository root."
                ));
            }
        }
    }
    out.push("GMAT uses its own EOP file and planetary ephemeris (apsis: IERS C04 and its analytic Sun/Moon).".into());
    out
}

/// apsis's states at the script's report rows: the same legs as the script's
/// `Propagate` commands.
fn expected_rows(
    problem: &Problem,
    sc: &GmatScenario,
    propulsion: &crate::propulsion::thruster::PropulsionConfig,
    dry_mass_kg: f64,
) -> Result<Vec<ExpectedRow>> {
    let scenario = Scenario::new(problem.clone(), sc.end_epoch + Duration::from_days(1.0))?;
    let prop = scenario.propagator()?;
    let system = Arc::new(PropulsionSystem::new(propulsion)?);
    let row = |label: String, s: &SpacecraftState| -> Result<ExpectedRow> {
        let k = KeplerianElements::from_cartesian(&s.position_km, &s.velocity_kms, MU_EARTH_KM3S2)?;
        let m = mean_elements(&s.position_km, &s.velocity_kms)?;
        let fuel_kg = s.mass_kg - dry_mass_kg;
        Ok(ExpectedRow {
            label,
            state: *s,
            sma_km: k.sma_km,
            ecc: k.ecc,
            mean_sma_km: m.sma_km,
            mean_ecc: m.ecc,
            fuel_kg,
            pressure_kpa: system.performance(fuel_kg.max(0.0))?.pressure_kpa,
        })
    };
    let mut state = scenario.initial;
    let mut rows = vec![row("start".into(), &state)?];
    for (i, b) in sc.burns.iter().enumerate() {
        if b.start > state.epoch {
            state = prop.propagate(&state, b.start, &[], None)?.final_state;
            rows.push(row(format!("burn {} start", i + 1), &state)?);
        }
        let sign = match b.sign {
            BurnSign::Posigrade => crate::propulsion::burn::ThrustDirection::posigrade(),
            BurnSign::Retrograde => crate::propulsion::burn::ThrustDirection::retrograde(),
        };
        let sb = scheduled_burn(system.clone(), dry_mass_kg, sign, b.start, b.duration_s);
        let end = sb.end();
        state = prop.propagate(&state, end, &[sb], None)?.final_state;
        rows.push(row(format!("burn {} end", i + 1), &state)?);
    }
    if sc.end_epoch > state.epoch {
        state = prop.propagate(&state, sc.end_epoch, &[], None)?.final_state;
        rows.push(row("end".into(), &state)?);
    }
    Ok(rows)
}

/// The expected rows as CSV: label, UTC (ISO and GMAT Gregorian), seconds from the
/// start, EME2000 state (km, km/s), osculating and mean SMA (km) and ECC, total
/// mass, fuel (kg), tank pressure (kPa).
pub fn expected_csv(rows: &[ExpectedRow]) -> String {
    let mut s = String::from(
        "label,utc_iso,utc_gmat,elapsed_s,x_km,y_km,z_km,vx_kms,vy_kms,vz_kms,sma_km,ecc,brouwer_short_sma_km,brouwer_short_ecc,total_mass_kg,fuel_kg,pressure_kpa\n",
    );
    let t0 = rows.first().map(|r| r.state.epoch);
    for r in rows {
        let st = &r.state;
        let _ = writeln!(
            s,
            "{},{},{},{:.9},{:.12},{:.12},{:.12},{:.15},{:.15},{:.15},{:.12},{:.15e},{:.12},{:.15e},{:.12},{:.12},{:.9}",
            r.label,
            crate::time::format_iso_utc(st.epoch),
            format_gmat_utc(st.epoch),
            t0.map_or(0.0, |t| (st.epoch - t).to_seconds()),
            st.position_km.x,
            st.position_km.y,
            st.position_km.z,
            st.velocity_kms.x,
            st.velocity_kms.y,
            st.velocity_kms.z,
            r.sma_km,
            r.ecc,
            r.mean_sma_km,
            r.mean_ecc,
            st.mass_kg,
            r.fuel_kg,
            r.pressure_kpa
        );
    }
    s
}

/// Write the expected rows (atomically).
pub fn write_expected_csv(rows: &[ExpectedRow], path: &Path) -> Result<()> {
    write_atomic_str(path, &expected_csv(rows))
}

/// Export an evaluated campaign: `out_dir/campaign.script` and apsis's states at
/// its report rows, `out_dir/apsis_expected.csv`. Returns the script's path.
pub fn gmat_export(
    problem: &Problem,
    report: &CampaignReport,
    histories: &[ThrustHistory],
    out_dir: &Path,
    options: &GmatExportOptions,
) -> Result<PathBuf> {
    let c = gmat_campaign(problem, report, histories, options)?;
    std::fs::create_dir_all(out_dir).map_err(|e| ApsisError::io(out_dir, e))?;
    let script = out_dir.join(SCRIPT_FILE);
    c.scenario.write(&script)?;
    write_expected_csv(&c.expected, &out_dir.join(EXPECTED_FILE))?;
    Ok(script)
}
