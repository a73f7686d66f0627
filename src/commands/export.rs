//! A flown campaign handed to the team's own tools: the planned burns as a CCSDS OPM
//! (always written), as a CCSDS OCM (`--export ocm`) and as a GMAT R2026a script
//! (`--export gmat`), for `apsis evaluate` and `apsis optimize`.
//!
//! Every file describes the same burns as the campaign report: the ignition epochs,
//! durations, fuel and finite-burn delta-V are the report's own, so a reader that
//! integrates the OCM's columns or re-flies the GMAT script spends the plan's fuel.
//! The OCM's applied thrust is the report's mean thrust of one jet times the jets,
//! duty cycle and thrust scale factor ([`PropulsionSystem::applied_thrust_per_jet_factor`]),
//! and its Isp the effective one that makes the columns integrate to the plan's fuel.

use std::path::{Path, PathBuf};

use crate::campaign::gmat_export::{gmat_export, GmatExportOptions};
use crate::campaign::report::{BurnReport, CampaignReport};
use crate::formats::ocm::{OcmComposition, OcmManeuver, OcmPhysical, OcmPlan};
use crate::formats::opm::{Opm, OpmManeuver};
use crate::formats::thrust_history::ThrustHistory;
use crate::propulsion::burn::{BurnSummary, BurnType, FiniteBurn};
use crate::propulsion::PropulsionSystem;
use crate::schema::problem::{propulsion_config, Problem};
use crate::{ApsisError, Result};

/// The OCM of a campaign, `maneuvers.ocm`.
pub const OCM_FILE: &str = "maneuvers.ocm";
/// The OPM of a campaign, `maneuvers.opm`.
pub const OPM_FILE: &str = "maneuvers.opm";
/// The folder of the GMAT export (`campaign.script`, `apsis_expected.csv`).
pub const GMAT_DIR: &str = "gmat";

/// A file format a campaign can be exported to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    /// CCSDS Orbit Comprehensive Message (502.0-B-3), thrust composition.
    Ocm,
    /// GMAT R2026a script re-flying the plan with GMAT's own thrusters.
    Gmat,
}

/// The burn type of a report row.
fn burn_type(b: &BurnReport) -> Result<BurnType> {
    serde_json::from_value(serde_json::Value::String(b.burn_type.clone())).map_err(|e| {
        ApsisError::invalid(
            "campaign report",
            format!("burns[{}].type", b.index - 1),
            &b.burn_type,
            e.to_string(),
        )
    })
}

/// The report's burns that fired (a burn the optimizer switched off has duration 0),
/// as finite burns.
fn fired(report: &CampaignReport) -> Result<Vec<(&BurnReport, FiniteBurn)>> {
    report
        .burns
        .iter()
        .filter(|b| b.duration_s > 0.0)
        .map(|b| {
            let start = crate::time::parse_epoch(&b.start_utc)?;
            Ok((
                b,
                FiniteBurn::new(start, b.duration_s, burn_type(b)?.direction())?,
            ))
        })
        .collect()
}

/// The planned burns of a campaign as a CCSDS OPM (initial state plus one maneuver
/// block per burn), [`OPM_FILE`] in `out`.
pub fn write_campaign_opm(
    problem: &Problem,
    report: &CampaignReport,
    out: &Path,
) -> Result<PathBuf> {
    let initial = crate::scenario::initial_state(problem)?;
    let (object_name, object_id) = problem.spacecraft.object(problem.name.as_deref());
    let mut opm = Opm::from_state(&object_name, &object_id, &initial);
    for (b, burn) in fired(report)? {
        opm.maneuvers.push(OpmManeuver::from_finite_burn(
            &burn,
            b.delta_v_m_s,
            b.fuel_kg,
        )?);
    }
    let path = out.join(OPM_FILE);
    opm.write(&path)?;
    Ok(path)
}

/// The OCM plan of a campaign: the initial state, the spacecraft's physical
/// description and one thrust maneuver per burn that fired.
pub fn campaign_ocm(problem: &Problem, report: &CampaignReport) -> Result<OcmPlan> {
    let initial = crate::scenario::initial_state(problem)?;
    let propulsion = propulsion_config(problem)?;
    let system = PropulsionSystem::new(&propulsion)?;
    let dry_mass_kg = problem.dry_mass_kg()?;
    let (object_name, object_id) = problem.spacecraft.object(problem.name.as_deref());
    let factor = system.applied_thrust_per_jet_factor();
    let mut maneuvers = Vec::new();
    for (b, burn) in fired(report)? {
        let summary = BurnSummary {
            duration_s: b.duration_s,
            mass_initial_kg: b.mass_after_kg + b.fuel_kg,
            mass_final_kg: b.mass_after_kg,
            fuel_used_kg: b.fuel_kg,
            delta_v_m_s: b.delta_v_m_s,
            mean_thrust_per_jet_n: b.mean_thrust_per_jet_n,
            mean_thrust_n: factor * b.mean_thrust_per_jet_n,
            pressure_initial_kpa: b.tank_pressure_start_kpa,
            pressure_final_kpa: b.tank_pressure_end_kpa,
        };
        let mut m = OcmManeuver::from_finite_burn(
            &format!("BURN_{}", b.index),
            "THRUSTERS",
            &burn,
            &summary,
            propulsion.g0_m_s2,
        )?;
        m.purpose = Some(b.name.replace(char::is_whitespace, "_"));
        maneuvers.push(m);
    }
    let sc = &problem.spacecraft;
    Ok(OcmPlan {
        object_name,
        international_designator: object_id,
        originator: "apsis".into(),
        epoch_tzero: initial.epoch,
        comments: vec![format!(
            "apsis {} campaign of {}",
            env!("CARGO_PKG_VERSION"),
            problem.source_path.display()
        )],
        initial_state: Some(initial),
        physical: OcmPhysical {
            wet_mass_kg: Some(initial.mass_kg),
            dry_mass_kg: Some(dry_mass_kg),
            drag_area_m2: Some(sc.drag_area_m2),
            drag_coeff: Some(sc.cd),
            srp_area_m2: Some(sc.srp_area_m2),
            solar_rad_coeff: Some(sc.cr),
            max_thrust_n: None,
        },
        composition: OcmComposition::Thrust,
        maneuvers,
    })
}

/// Write [`campaign_ocm`] as [`OCM_FILE`] in `out`.
pub fn write_campaign_ocm(
    problem: &Problem,
    report: &CampaignReport,
    out: &Path,
) -> Result<PathBuf> {
    let path = out.join(OCM_FILE);
    campaign_ocm(problem, report)?.write(&path)?;
    Ok(path)
}

/// Write the GMAT script of a campaign into [`GMAT_DIR`] under `out`, from the thrust
/// history files the run wrote there (one per burn of the report).
pub fn write_campaign_gmat(
    problem: &Problem,
    report: &CampaignReport,
    out: &Path,
) -> Result<PathBuf> {
    let histories = report
        .burns
        .iter()
        .map(|b| {
            let file = b.thrust_history_file.as_ref().ok_or_else(|| {
                ApsisError::invalid(
                    "campaign report",
                    format!("burns[{}].thrust_history_file", b.index - 1),
                    "none",
                    "the GMAT export needs every burn's thrust history",
                )
            })?;
            ThrustHistory::read(&out.join(file))
        })
        .collect::<Result<Vec<_>>>()?;
    // The problem as the plan flew it: the burn types of the report.
    gmat_export(
        problem,
        report,
        &histories,
        &out.join(GMAT_DIR),
        &GmatExportOptions::default(),
    )
}

/// Write every requested export of a flown campaign; the paths written.
pub fn write_exports(
    problem: &Problem,
    report: &CampaignReport,
    out: &Path,
    formats: &[ExportFormat],
) -> Result<Vec<PathBuf>> {
    let mut written = vec![write_campaign_opm(problem, report, out)?];
    for f in formats {
        written.push(match f {
            ExportFormat::Ocm => write_campaign_ocm(problem, report, out)?,
            ExportFormat::Gmat => write_campaign_gmat(problem, report, out)?,
        });
    }
    Ok(written)
}
