//! CCSDS Orbit Comprehensive Message (OCM) writer, Key-Value Notation
//! (CCSDS 502.0-B-3, section 6), for planned maneuver campaigns.
//!
//! The message has the header (`CCSDS_OCM_VERS = 3.0`, `CREATION_DATE`,
//! `ORIGINATOR`), the metadata block (`META_START` .. `META_STOP`, with the
//! mandatory `TIME_SYSTEM` and `EPOCH_TZERO`), optionally one trajectory block
//! (`TRAJ_START` .. `TRAJ_STOP`, `CARTPV` in EME2000) and one physical
//! description block (`PHYS_START` .. `PHYS_STOP`), then one maneuver block
//! (`MAN_START` .. `MAN_STOP`) per maneuver. A maneuver block names its
//! `MAN_ID`, `MAN_DEVICE_ID` (both mandatory), `MAN_BASIS = PLANNED`,
//! `MAN_REF_FRAME`, `DC_TYPE = CONTINUOUS`, the `MAN_COMPOSITION` of its data
//! lines and their `MAN_UNITS` (one unit per non-time column), then the lines.
//!
//! Two compositions are written:
//! - thrust: `TIME_ABSOLUTE,MAN_DURA,DELTA_MASS,THR_X,THR_Y,THR_Z,THR_EFFIC,THR_INTERP,THR_ISP`,
//!   each line a constant-thrust piece of `MAN_DURA` seconds;
//! - delta-V: `TIME_ABSOLUTE,MAN_DURA,DELTA_MASS,DV_X,DV_Y,DV_Z`.
//!
//! Frames: a thrust along GMAT's VNB axes is written in `VNC_ROTATING`
//! (Velocity, Normal = orbit normal, Co-normal = V x N: the same axes as VNB,
//! re-evaluated along the burn as GMAT does); RIC is `RSW_ROTATING`; inertial
//! directions are `EME2000`.
//!
//! Thrust convention: `THR_*` is the applied thrust (all jets, after GMAT's
//! thrust scale factor and duty cycle), `THR_EFFIC = 1`, and `THR_ISP` is the
//! effective specific impulse that makes `thrust * duration / (g0 * Isp)` equal the
//! written `DELTA_MASS`, so a reader that integrates the columns spends the same
//! fuel as the plan. With GMAT's convention (thrust scaled by TSF, mass flow
//! not) that Isp is `TSF * Isp_gmat`.

use std::fmt::Write as _;
use std::path::Path;

use hifitime::Epoch;
use nalgebra::Vector3;

use super::ccsds::{format_ccsds_utc, format_number};
use crate::propulsion::{BurnSummary, FiniteBurn, LocalFrame};
use crate::{ApsisError, Result, SpacecraftState};

const CONTEXT: &str = "OCM writer";

/// What each maneuver data line carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OcmComposition {
    /// Thrust vector, N, with efficiency, interpolation flag and Isp.
    Thrust,
    /// Delta-V vector, km/s.
    DeltaV,
}

impl OcmComposition {
    /// The `MAN_COMPOSITION` value.
    pub fn keyword(self) -> &'static str {
        match self {
            Self::Thrust => {
                "TIME_ABSOLUTE,MAN_DURA,DELTA_MASS,THR_X,THR_Y,THR_Z,THR_EFFIC,THR_INTERP,THR_ISP"
            }
            Self::DeltaV => "TIME_ABSOLUTE,MAN_DURA,DELTA_MASS,DV_X,DV_Y,DV_Z",
        }
    }

    /// The `MAN_UNITS` value: one unit per column except the time tag.
    pub fn units(self) -> &'static str {
        match self {
            Self::Thrust => "[s,kg,N,N,N,n/a,n/a,s]",
            Self::DeltaV => "[s,kg,km/s,km/s,km/s]",
        }
    }
}

/// One constant piece of a maneuver (one data line).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OcmManeuverLine {
    /// Start of the piece (UTC in the file).
    pub start: Epoch,
    /// Duration, s (> 0 for thrust; >= 0 for delta-V, 0 = impulsive).
    pub duration_s: f64,
    /// Mass change, kg (<= 0).
    pub delta_mass_kg: f64,
    /// Applied thrust in the maneuver frame, N (thrust composition).
    pub thrust_n: Vector3<f64>,
    /// Effective specific impulse, s (thrust composition, > 0).
    pub isp_s: f64,
    /// Delta-V in the maneuver frame, km/s (delta-V composition).
    pub delta_v_kms: Vector3<f64>,
}

/// One maneuver: one `MAN_START` .. `MAN_STOP` block.
#[derive(Debug, Clone, PartialEq)]
pub struct OcmManeuver {
    /// `MAN_ID` (no spaces).
    pub id: String,
    /// `MAN_DEVICE_ID` (no spaces), e.g. `THR_10JETS`.
    pub device_id: String,
    /// `MAN_PURPOSE` (free text, optional), e.g. `PERIGEE_RAISE`.
    pub purpose: Option<String>,
    /// Frame of the vectors of every line.
    pub frame: LocalFrame,
    /// The data lines, in time order.
    pub lines: Vec<OcmManeuverLine>,
}

impl OcmManeuver {
    /// A one-line maneuver for a planned finite burn and its simulated summary,
    /// with `g0_m_s2` the standard gravity of the Isp (GMAT: 9.81).
    pub fn from_finite_burn(
        id: &str,
        device_id: &str,
        burn: &FiniteBurn,
        summary: &BurnSummary,
        g0_m_s2: f64,
    ) -> Result<Self> {
        burn.validate()?;
        let positive = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(ApsisError::invalid(
                    CONTEXT,
                    field,
                    v,
                    "must be finite and > 0",
                ))
            }
        };
        let thrust_n = positive("summary.mean_thrust_n", summary.mean_thrust_n)?;
        let fuel_kg = positive("summary.fuel_used_kg", summary.fuel_used_kg)?;
        let dv_m_s = positive("summary.delta_v_m_s", summary.delta_v_m_s)?;
        let g0 = positive("g0_m_s2", g0_m_s2)?;
        let u = burn.direction.unit();
        Ok(Self {
            id: id.into(),
            device_id: device_id.into(),
            purpose: None,
            frame: burn.direction.frame(),
            lines: vec![OcmManeuverLine {
                start: burn.start,
                duration_s: burn.duration_s,
                delta_mass_kg: -fuel_kg,
                thrust_n: u * thrust_n,
                // Effective Isp: thrust * t = g0 * Isp * fuel.
                isp_s: thrust_n * burn.duration_s / (g0 * fuel_kg),
                // m/s to km/s.
                delta_v_kms: u * (dv_m_s * 1e-3),
            }],
        })
    }
}

/// Spacecraft physical description (`PHYS` block); every field is optional.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OcmPhysical {
    /// `WET_MASS`, kg.
    pub wet_mass_kg: Option<f64>,
    /// `DRY_MASS`, kg.
    pub dry_mass_kg: Option<f64>,
    /// `DRAG_CONST_AREA`, m^2.
    pub drag_area_m2: Option<f64>,
    /// `DRAG_COEFF_NOM`.
    pub drag_coeff: Option<f64>,
    /// `SRP_CONST_AREA`, m^2.
    pub srp_area_m2: Option<f64>,
    /// `SOLAR_RAD_COEFF`.
    pub solar_rad_coeff: Option<f64>,
    /// `MAX_THRUST`, N.
    pub max_thrust_n: Option<f64>,
}

/// A whole OCM: metadata, optional initial state and physical description, maneuvers.
#[derive(Debug, Clone, PartialEq)]
pub struct OcmPlan {
    /// `OBJECT_NAME`.
    pub object_name: String,
    /// `INTERNATIONAL_DESIGNATOR`, e.g. `2008-029A`.
    pub international_designator: String,
    /// `ORIGINATOR`.
    pub originator: String,
    /// `EPOCH_TZERO` (UTC).
    pub epoch_tzero: Epoch,
    /// Free-text `COMMENT` lines for the header.
    pub comments: Vec<String>,
    /// Initial state (EME2000) for the `TRAJ` block, if any.
    pub initial_state: Option<SpacecraftState>,
    /// `PHYS` block, if any field is set.
    pub physical: OcmPhysical,
    /// What the maneuver lines carry.
    pub composition: OcmComposition,
    /// The maneuvers, one block each, in time order.
    pub maneuvers: Vec<OcmManeuver>,
}

impl OcmPlan {
    /// Render as KVN.
    pub fn render(&self) -> Result<String> {
        render(self)
    }

    /// Write atomically (see [`crate::files::atomic`]).
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::files::atomic::write_atomic_str(path, &self.render()?)
    }
}

fn frame_keyword(frame: LocalFrame) -> &'static str {
    match frame {
        LocalFrame::Vnb => "VNC_ROTATING",
        LocalFrame::Ric => "RSW_ROTATING",
        LocalFrame::Inertial => "EME2000",
    }
}

fn finite(field: &str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ApsisError::invalid(CONTEXT, field, v, "must be finite"))
    }
}

/// A KVN value that is one token (identifiers) or one line (names, comments).
fn text(field: &str, v: &str, single_token: bool) -> Result<()> {
    let bad = v.is_empty()
        || v.contains(['\n', '\r'])
        || (single_token && v.contains(char::is_whitespace));
    if bad {
        let want = if single_token {
            "one non-empty token"
        } else {
            "one non-empty line"
        };
        return Err(ApsisError::invalid(
            CONTEXT,
            field,
            format!("{v:?}"),
            format!("must be {want}"),
        ));
    }
    Ok(())
}

fn render(plan: &OcmPlan) -> Result<String> {
    text("OBJECT_NAME", &plan.object_name, false)?;
    text(
        "INTERNATIONAL_DESIGNATOR",
        &plan.international_designator,
        true,
    )?;
    text("ORIGINATOR", &plan.originator, false)?;
    let mut s = String::new();
    let now = Epoch::now()
        .map(format_ccsds_utc)
        .unwrap_or_else(|_| "2026-01-01T00:00:00.000".into());
    let _ = writeln!(s, "CCSDS_OCM_VERS = 3.0");
    for c in &plan.comments {
        text("COMMENT", c, false)?;
        let _ = writeln!(s, "COMMENT {c}");
    }
    let _ = writeln!(s, "CREATION_DATE = {now}");
    let _ = writeln!(s, "ORIGINATOR = {}", plan.originator);
    let _ = writeln!(s);
    render_metadata(&mut s, plan);
    if let Some(state) = &plan.initial_state {
        render_trajectory(&mut s, state)?;
    }
    render_physical(&mut s, &plan.physical)?;
    for (i, m) in plan.maneuvers.iter().enumerate() {
        let prev = i.checked_sub(1).map(|j| plan.maneuvers[j].id.as_str());
        let next = plan.maneuvers.get(i + 1).map(|n| n.id.as_str());
        render_maneuver(&mut s, plan.composition, m, prev, next)?;
    }
    Ok(s)
}

fn render_metadata(s: &mut String, plan: &OcmPlan) {
    let _ = writeln!(s, "META_START");
    let _ = writeln!(s, "OBJECT_NAME = {}", plan.object_name);
    let _ = writeln!(
        s,
        "INTERNATIONAL_DESIGNATOR = {}",
        plan.international_designator
    );
    let _ = writeln!(s, "TIME_SYSTEM = UTC");
    let _ = writeln!(s, "EPOCH_TZERO = {}", format_ccsds_utc(plan.epoch_tzero));
    let starts = plan
        .maneuvers
        .iter()
        .flat_map(|m| m.lines.first().map(|l| l.start));
    let ends = plan.maneuvers.iter().flat_map(|m| {
        m.lines
            .last()
            .map(|l| l.start + hifitime::Duration::from_seconds(l.duration_s))
    });
    if let (Some(start), Some(stop)) = (starts.min(), ends.max()) {
        let start = plan.initial_state.map_or(start, |st| st.epoch.min(start));
        let _ = writeln!(s, "START_TIME = {}", format_ccsds_utc(start));
        let _ = writeln!(s, "STOP_TIME = {}", format_ccsds_utc(stop));
    }
    let _ = writeln!(s, "META_STOP");
    let _ = writeln!(s);
}

fn render_trajectory(s: &mut String, state: &SpacecraftState) -> Result<()> {
    let _ = writeln!(s, "TRAJ_START");
    let _ = writeln!(s, "TRAJ_BASIS = DETERMINED");
    let _ = writeln!(s, "CENTER_NAME = EARTH");
    let _ = writeln!(s, "TRAJ_REF_FRAME = EME2000");
    let _ = writeln!(s, "TRAJ_TYPE = CARTPV");
    let _ = writeln!(s, "TRAJ_UNITS = [km,km,km,km/s,km/s,km/s]");
    let mut line = format_ccsds_utc(state.epoch);
    for v in state.position_km.iter().chain(state.velocity_kms.iter()) {
        let _ = write!(line, " {}", format_number(finite("initial_state", *v)?));
    }
    let _ = writeln!(s, "{line}");
    let _ = writeln!(s, "TRAJ_STOP");
    let _ = writeln!(s);
    Ok(())
}

fn render_physical(s: &mut String, p: &OcmPhysical) -> Result<()> {
    let rows = [
        ("WET_MASS", p.wet_mass_kg, " [kg]"),
        ("DRY_MASS", p.dry_mass_kg, " [kg]"),
        ("DRAG_CONST_AREA", p.drag_area_m2, " [m**2]"),
        ("DRAG_COEFF_NOM", p.drag_coeff, ""),
        ("SRP_CONST_AREA", p.srp_area_m2, " [m**2]"),
        ("SOLAR_RAD_COEFF", p.solar_rad_coeff, ""),
        ("MAX_THRUST", p.max_thrust_n, " [N]"),
    ];
    if rows.iter().all(|(_, v, _)| v.is_none()) {
        return Ok(());
    }
    let _ = writeln!(s, "PHYS_START");
    for (keyword, value, unit) in rows {
        if let Some(v) = value {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ApsisError::invalid(
                    CONTEXT,
                    keyword,
                    v,
                    "must be finite and >= 0",
                ));
            }
            let _ = writeln!(s, "{keyword} = {}{unit}", format_number(v));
        }
    }
    let _ = writeln!(s, "PHYS_STOP");
    let _ = writeln!(s);
    Ok(())
}

fn render_maneuver(
    s: &mut String,
    composition: OcmComposition,
    m: &OcmManeuver,
    prev: Option<&str>,
    next: Option<&str>,
) -> Result<()> {
    text("MAN_ID", &m.id, true)?;
    text("MAN_DEVICE_ID", &m.device_id, true)?;
    if m.lines.is_empty() {
        return Err(ApsisError::invalid(
            CONTEXT,
            "maneuver.lines",
            &m.id,
            "a maneuver needs at least one line",
        ));
    }
    let _ = writeln!(s, "MAN_START");
    let _ = writeln!(s, "MAN_ID = {}", m.id);
    if let Some(p) = prev {
        let _ = writeln!(s, "MAN_PREV_ID = {p}");
    }
    if let Some(n) = next {
        let _ = writeln!(s, "MAN_NEXT_ID = {n}");
    }
    let _ = writeln!(s, "MAN_BASIS = PLANNED");
    let _ = writeln!(s, "MAN_DEVICE_ID = {}", m.device_id);
    if let Some(purpose) = &m.purpose {
        text("MAN_PURPOSE", purpose, false)?;
        let _ = writeln!(s, "MAN_PURPOSE = {purpose}");
    }
    let _ = writeln!(s, "MAN_REF_FRAME = {}", frame_keyword(m.frame));
    let _ = writeln!(s, "DC_TYPE = CONTINUOUS");
    let _ = writeln!(s, "MAN_COMPOSITION = {}", composition.keyword());
    let _ = writeln!(s, "MAN_UNITS = {}", composition.units());
    let mut previous_end: Option<Epoch> = None;
    for line in &m.lines {
        if previous_end.is_some_and(|end| line.start < end) {
            return Err(ApsisError::invalid(
                CONTEXT,
                "maneuver.lines.start",
                format_ccsds_utc(line.start),
                format!("lines of {} overlap or are out of time order", m.id),
            ));
        }
        previous_end = Some(line.start + hifitime::Duration::from_seconds(line.duration_s));
        let _ = writeln!(s, "{}", data_line(composition, line)?);
    }
    let _ = writeln!(s, "MAN_STOP");
    let _ = writeln!(s);
    Ok(())
}

fn data_line(composition: OcmComposition, line: &OcmManeuverLine) -> Result<String> {
    let duration = finite("MAN_DURA", line.duration_s)?;
    let delta_mass = finite("DELTA_MASS", line.delta_mass_kg)?;
    let impulsive_ok = composition == OcmComposition::DeltaV;
    if duration < 0.0 || (duration == 0.0 && !impulsive_ok) || delta_mass > 0.0 {
        return Err(ApsisError::invalid(
            CONTEXT,
            "maneuver line",
            format!("MAN_DURA {duration} s, DELTA_MASS {delta_mass} kg"),
            "the duration must be > 0 (>= 0 for delta-V) and the mass change <= 0",
        ));
    }
    let mut out = format!(
        "{} {} {}",
        format_ccsds_utc(line.start),
        format_number(duration),
        format_number(delta_mass)
    );
    match composition {
        OcmComposition::Thrust => {
            for v in line.thrust_n.iter() {
                let _ = write!(out, " {}", format_number(finite("THR", *v)?));
            }
            let isp = finite("THR_ISP", line.isp_s)?;
            if isp <= 0.0 {
                return Err(ApsisError::invalid(CONTEXT, "THR_ISP", isp, "must be > 0"));
            }
            // Constant thrust over the piece: no interpolation between lines.
            let _ = write!(out, " 1.0 OFF {}", format_number(isp));
        }
        OcmComposition::DeltaV => {
            for v in line.delta_v_kms.iter() {
                let _ = write!(out, " {}", format_number(finite("DV", *v)?));
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::ccsds::{parse_ccsds_utc, parse_number, split_kvn, KvnLine};
    use crate::propulsion::{simulate_burn, PropulsionConfig, PropulsionSystem, ThrustDirection};

    /// GMAT R2026a finite burn (/work/shared/reference/gmat_appendix_a_finite_burn.csv,
    /// rows burn_start and burn_end): fuel 353.5 -> 329.474430958 kg over 197.4 s.
    const GMAT_FUEL_USED_KG: f64 = 353.5 - 329.474430958;
    /// GMAT's burn-end stop lands within about 3e-7 s of 197.4 s (peers/gmat/README.md:
    /// one ULP of its A1-MJD epoch); at 0.1217 kg/s that is 4e-8 kg. (The closed form
    /// 10 * 26.4 / (9.81 * 221.11) * 197.4 = 24.0255690741 kg; GMAT 24.0255690420 kg.)
    const FUEL_TOLERANCE_KG: f64 = 5e-8;
    /// Closed form of GMAT's convention: effective Isp = TSF * K1 = 0.928 * 221.11 s.
    const GMAT_EFFECTIVE_ISP_S: f64 = 0.928 * 221.11;
    /// Relative tolerance of the effective Isp: the burn simulator sums 198 RK4 steps
    /// of the mass flow, whose rounding reaches about 1e-12 of the fuel.
    const ISP_RELATIVE_TOLERANCE: f64 = 1e-10;

    fn gmat_reference_burns() -> (Vec<OcmManeuver>, BurnSummary) {
        let system =
            PropulsionSystem::new(&PropulsionConfig::fermi_gmat_reference(1260.0)).unwrap();
        let summary = simulate_burn(&system, 4356.0, 4002.5, 197.4).unwrap();
        let start = Epoch::from_gregorian_utc(2022, 8, 7, 5, 11, 9, 0);
        let pr = FiniteBurn::new(start, 197.4, ThrustDirection::posigrade()).unwrap();
        let later = Epoch::from_gregorian_utc(2022, 8, 7, 6, 0, 0, 500_000_000);
        let al = FiniteBurn::new(later, 197.4, ThrustDirection::retrograde()).unwrap();
        let mut first =
            OcmManeuver::from_finite_burn("BURN_1", "THR_10JETS", &pr, &summary, 9.81).unwrap();
        first.purpose = Some("PERIGEE_RAISE".into());
        let second =
            OcmManeuver::from_finite_burn("BURN_2", "THR_10JETS", &al, &summary, 9.81).unwrap();
        (vec![first, second], summary)
    }

    fn plan(composition: OcmComposition) -> OcmPlan {
        let (maneuvers, _) = gmat_reference_burns();
        OcmPlan {
            object_name: "FERMI".into(),
            international_designator: "2008-029A".into(),
            originator: "apsis".into(),
            epoch_tzero: Epoch::from_gregorian_utc(2022, 8, 7, 4, 36, 9, 0),
            comments: vec!["Appendix A finite burn".into()],
            initial_state: Some(SpacecraftState {
                epoch: Epoch::from_gregorian_utc(2022, 8, 7, 4, 36, 9, 0),
                position_km: Vector3::new(-1368.95, -6097.89, 2910.01),
                velocity_kms: Vector3::new(7.46047, -1.35143, 0.685633),
                mass_kg: 4356.0,
            }),
            physical: OcmPhysical {
                wet_mass_kg: Some(4356.0),
                dry_mass_kg: Some(4002.5),
                drag_area_m2: Some(14.18),
                drag_coeff: Some(2.1),
                srp_area_m2: Some(14.18),
                solar_rad_coeff: Some(0.75),
                max_thrust_n: Some(264.0),
            },
            composition,
            maneuvers,
        }
    }

    /// The keywords 502.0-B-3 defines for the blocks written here (Tables 6-3,
    /// 6-4, 6-6 and 6-8), and the maneuver composition column names (Table 6-8).
    const HEADER_KEYS: &[&str] = &["CCSDS_OCM_VERS", "CREATION_DATE", "ORIGINATOR"];
    const META_KEYS: &[&str] = &[
        "OBJECT_NAME",
        "INTERNATIONAL_DESIGNATOR",
        "TIME_SYSTEM",
        "EPOCH_TZERO",
        "START_TIME",
        "STOP_TIME",
    ];
    const TRAJ_KEYS: &[&str] = &[
        "TRAJ_BASIS",
        "CENTER_NAME",
        "TRAJ_REF_FRAME",
        "TRAJ_TYPE",
        "TRAJ_UNITS",
    ];
    const PHYS_KEYS: &[&str] = &[
        "WET_MASS",
        "DRY_MASS",
        "DRAG_CONST_AREA",
        "DRAG_COEFF_NOM",
        "SRP_CONST_AREA",
        "SOLAR_RAD_COEFF",
        "MAX_THRUST",
    ];
    const MAN_KEYS: &[&str] = &[
        "MAN_ID",
        "MAN_PREV_ID",
        "MAN_NEXT_ID",
        "MAN_BASIS",
        "MAN_DEVICE_ID",
        "MAN_PURPOSE",
        "MAN_REF_FRAME",
        "DC_TYPE",
        "MAN_COMPOSITION",
        "MAN_UNITS",
    ];
    const COMPOSITION_COLUMNS: &[&str] = &[
        "TIME_ABSOLUTE",
        "TIME_RELATIVE",
        "MAN_DURA",
        "DELTA_MASS",
        "ACC_X",
        "ACC_Y",
        "ACC_Z",
        "ACC_INTERP",
        "ACC_MAG_SIGMA",
        "ACC_DIR_SIGMA",
        "DV_X",
        "DV_Y",
        "DV_Z",
        "DV_MAG_SIGMA",
        "DV_DIR_SIGMA",
        "THR_X",
        "THR_Y",
        "THR_Z",
        "THR_EFFIC",
        "THR_INTERP",
        "THR_ISP",
        "THR_MAG_SIGMA",
        "THR_DIR_SIGMA",
    ];

    /// One maneuver block read back by an independent little KVN checker.
    #[derive(Debug, Default)]
    struct ReadManeuver {
        keys: std::collections::HashMap<String, String>,
        rows: Vec<Vec<String>>,
    }

    /// Check the block structure and keyword sets of an OCM and return its
    /// maneuver blocks.
    fn check_structure(text: &str) -> Vec<ReadManeuver> {
        let mut block: Option<&str> = None;
        let mut seen_blocks = Vec::new();
        let mut maneuvers = Vec::new();
        let mut meta = std::collections::HashMap::new();
        for (i, raw) in text.lines().enumerate() {
            let line = raw.trim();
            if line.is_empty() {
                continue;
            }
            if i == 0 {
                assert_eq!(line, "CCSDS_OCM_VERS = 3.0");
            }
            if let Some(name) = line.strip_suffix("_START") {
                assert!(block.is_none(), "nested block at line {}", i + 1);
                let name = ["META", "TRAJ", "PHYS", "MAN"]
                    .into_iter()
                    .find(|b| *b == name)
                    .expect("known block");
                block = Some(name);
                seen_blocks.push(name);
                if name == "MAN" {
                    maneuvers.push(ReadManeuver::default());
                }
                continue;
            }
            if let Some(name) = line.strip_suffix("_STOP") {
                assert_eq!(
                    block,
                    Some(name),
                    "unbalanced {name}_STOP at line {}",
                    i + 1
                );
                block = None;
                continue;
            }
            match split_kvn(line) {
                KvnLine::Comment(_) => assert!(block.is_none() || block == Some("MAN")),
                KvnLine::Pair {
                    keyword,
                    value,
                    units,
                } => {
                    let allowed = match block {
                        None => HEADER_KEYS,
                        Some("META") => META_KEYS,
                        Some("TRAJ") => TRAJ_KEYS,
                        Some("PHYS") => PHYS_KEYS,
                        _ => MAN_KEYS,
                    };
                    assert!(
                        allowed.contains(&keyword),
                        "{keyword} not allowed in {block:?}"
                    );
                    if block == Some("MAN") {
                        let value = match (keyword, units) {
                            ("MAN_UNITS", Some(u)) if value.is_empty() => u.to_string(),
                            _ => value.to_string(),
                        };
                        maneuvers
                            .last_mut()
                            .unwrap()
                            .keys
                            .insert(keyword.into(), value);
                    } else if block == Some("META") {
                        meta.insert(keyword.to_string(), value.to_string());
                    }
                }
                KvnLine::Bare(row) => {
                    assert!(
                        matches!(block, Some("TRAJ") | Some("MAN")),
                        "data line outside TRAJ/MAN"
                    );
                    if block == Some("MAN") {
                        let fields = row.split_whitespace().map(String::from).collect();
                        maneuvers.last_mut().unwrap().rows.push(fields);
                    }
                }
            }
        }
        assert!(block.is_none(), "unterminated block");
        assert_eq!(seen_blocks[0], "META");
        for key in ["TIME_SYSTEM", "EPOCH_TZERO"] {
            assert!(meta.contains_key(key), "mandatory {key} missing");
        }
        maneuvers
    }

    fn check_maneuver_columns(m: &ReadManeuver) -> Vec<String> {
        for key in ["MAN_ID", "MAN_DEVICE_ID", "MAN_COMPOSITION"] {
            assert!(m.keys.contains_key(key), "mandatory {key} missing");
        }
        let columns: Vec<String> = m.keys["MAN_COMPOSITION"]
            .split(',')
            .map(String::from)
            .collect();
        for c in &columns {
            assert!(
                COMPOSITION_COLUMNS.contains(&c.as_str()),
                "unknown column {c}"
            );
        }
        let units: Vec<&str> = m.keys["MAN_UNITS"].split(',').collect();
        let time_columns = columns.iter().filter(|c| c.starts_with("TIME_")).count();
        assert_eq!(time_columns, 1);
        assert_eq!(
            units.len(),
            columns.len() - time_columns,
            "one unit per non-time column"
        );
        for row in &m.rows {
            assert_eq!(row.len(), columns.len(), "row {row:?}");
        }
        columns
    }

    #[test]
    fn thrust_plan_is_well_formed_and_carries_the_gmat_burn() {
        let (_, summary) = gmat_reference_burns();
        let text = plan(OcmComposition::Thrust).render().unwrap();
        let maneuvers = check_structure(&text);
        assert_eq!(maneuvers.len(), 2);
        assert_eq!(maneuvers[0].keys["MAN_NEXT_ID"], "BURN_2");
        assert_eq!(maneuvers[1].keys["MAN_PREV_ID"], "BURN_1");
        assert_eq!(maneuvers[0].keys["MAN_REF_FRAME"], "VNC_ROTATING");
        let columns = check_maneuver_columns(&maneuvers[0]);
        let col = |name: &str| columns.iter().position(|c| c == name).unwrap();
        let row = &maneuvers[0].rows[0];
        assert_eq!(
            parse_ccsds_utc(&row[col("TIME_ABSOLUTE")]).unwrap(),
            Epoch::from_gregorian_utc(2022, 8, 7, 5, 11, 9, 0)
        );
        assert_eq!(parse_number(&row[col("MAN_DURA")]).unwrap(), 197.4);
        let dm = parse_number(&row[col("DELTA_MASS")]).unwrap();
        assert!((dm + GMAT_FUEL_USED_KG).abs() < FUEL_TOLERANCE_KG, "{dm}");
        // Ten 26.4 N jets at TSF 0.928: 244.992 N along +V.
        assert_eq!(
            parse_number(&row[col("THR_X")]).unwrap(),
            summary.mean_thrust_n
        );
        assert!((summary.mean_thrust_n - 10.0 * 26.4 * 0.928).abs() < 1e-9);
        let isp = parse_number(&row[col("THR_ISP")]).unwrap();
        assert!(
            (isp / GMAT_EFFECTIVE_ISP_S - 1.0).abs() < ISP_RELATIVE_TOLERANCE,
            "{isp}"
        );
        // The retrograde burn thrusts along -V.
        let retro = &maneuvers[1].rows[0];
        assert!(parse_number(&retro[col("THR_X")]).unwrap() < 0.0);
    }

    #[test]
    fn delta_v_plan_is_well_formed() {
        let (_, summary) = gmat_reference_burns();
        let text = plan(OcmComposition::DeltaV).render().unwrap();
        let maneuvers = check_structure(&text);
        let columns = check_maneuver_columns(&maneuvers[0]);
        assert_eq!(
            columns,
            [
                "TIME_ABSOLUTE",
                "MAN_DURA",
                "DELTA_MASS",
                "DV_X",
                "DV_Y",
                "DV_Z"
            ]
        );
        let dv = parse_number(&maneuvers[0].rows[0][3]).unwrap();
        assert_eq!(dv, summary.delta_v_m_s * 1e-3);
    }

    #[test]
    fn writer_refuses_bad_input() {
        let mut p = plan(OcmComposition::Thrust);
        p.maneuvers[0].id = "BURN 1".into();
        assert!(p.render().is_err(), "space in MAN_ID");
        let mut p = plan(OcmComposition::Thrust);
        p.maneuvers[0].lines[0].thrust_n.x = f64::NAN;
        assert!(p.render().is_err(), "NaN thrust");
        let mut p = plan(OcmComposition::Thrust);
        p.maneuvers[0].lines[0].delta_mass_kg = 1.0;
        assert!(p.render().is_err(), "mass gain");
        let mut p = plan(OcmComposition::Thrust);
        let first = p.maneuvers[0].lines[0];
        p.maneuvers[0].lines.push(first);
        assert!(p.render().is_err(), "overlapping lines");
        let mut p = plan(OcmComposition::Thrust);
        p.maneuvers[0].lines.clear();
        assert!(p.render().is_err(), "empty maneuver");
    }
}
