//! CCSDS Orbit Parameter Message (OPM), Key-Value Notation, reader and writer
//! (CCSDS 502.0-B-2 "OPM 2.0" and 502.0-B-3 "OPM 3.0", section 3).
//!
//! An OPM carries one state vector at one epoch, optionally with osculating
//! Keplerian elements, spacecraft parameters, a 6x6 position/velocity covariance
//! (the lower triangle, `CX_X` to `CZ_DOT_Z_DOT`, km^2, km^2/s and km^2/s^2) and
//! any number of maneuvers (`MAN_EPOCH_IGNITION`, `MAN_DURATION`,
//! `MAN_DELTA_MASS`, `MAN_REF_FRAME`, `MAN_DV_1..3`).
//!
//! The reader accepts `CENTER_NAME = EARTH`, `TIME_SYSTEM = UTC`, and the state in
//! any frame of [`crate::frames::convert::StateFrame`] (`REF_FRAME` EME2000, GCRF/ICRF,
//! ITRF/EarthFixed, TEME) with a covariance in one of those or in RTN
//! (`COV_REF_FRAME`, default the state's frame); the values stay in their frames here
//! and [`crate::schema::od_input`] converts them to EME2000. Anything else is refused with
//! the file, the line and the keyword: a state in an unknown frame or time scale read
//! as if it were EME2000/UTC would be wrong by kilometres without any visible symptom.
//! XML OPMs (CCSDS 505.0-B, the NDM/XML schema) are read by [`Opm::parse`] too: their
//! elements are the KVN keywords, in the same order ([`xml_to_kvn`]). Units in brackets are optional, but if
//! present they must be the standard's (`[km]`, `[km/s]`, `[kg]`, `[m**2]`...).
//!
//! The writer emits OPM 3.0 and is used for planned burns: [`OpmManeuver::from_finite_burn`]
//! turns a [`FiniteBurn`] along VNB +/-V into a `TNW` maneuver block.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use hifitime::Epoch;
use nalgebra::{Matrix6, Vector3};

use super::ccsds::{
    format_ccsds_utc, format_number, parse_ccsds_utc, parse_number, split_kvn, KvnLine,
};
use crate::frames::convert::{CovarianceFrame, StateFrame, FRAME_NAMES};
use crate::propulsion::{FiniteBurn, LocalFrame};
use crate::{ApsisError, Result, SpacecraftState};

/// Covariance keywords in the standard's order: row by row of the lower triangle
/// of the 6x6 matrix over (X, Y, Z, X_DOT, Y_DOT, Z_DOT).
pub const COVARIANCE_KEYWORDS: [&str; 21] = [
    "CX_X",
    "CY_X",
    "CY_Y",
    "CZ_X",
    "CZ_Y",
    "CZ_Z",
    "CX_DOT_X",
    "CX_DOT_Y",
    "CX_DOT_Z",
    "CX_DOT_X_DOT",
    "CY_DOT_X",
    "CY_DOT_Y",
    "CY_DOT_Z",
    "CY_DOT_X_DOT",
    "CY_DOT_Y_DOT",
    "CZ_DOT_X",
    "CZ_DOT_Y",
    "CZ_DOT_Z",
    "CZ_DOT_X_DOT",
    "CZ_DOT_Y_DOT",
    "CZ_DOT_Z_DOT",
];

/// State-vector keywords and their units.
const STATE_KEYWORDS: [(&str, &str); 6] = [
    ("X", "km"),
    ("Y", "km"),
    ("Z", "km"),
    ("X_DOT", "km/s"),
    ("Y_DOT", "km/s"),
    ("Z_DOT", "km/s"),
];

/// Frame of a maneuver's delta-V (`MAN_REF_FRAME`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ManeuverFrame {
    /// EME2000 axes.
    Eme2000,
    /// Radial, along-track (transverse), cross-track (normal): `RSW`, also
    /// written `RTN`. Equal to apsis' RIC.
    Rsw,
    /// Tangential (along the velocity), normal (in plane), cross-track (along
    /// the angular momentum): `TNW`. GMAT's VNB `(V, N, B)` is `(T, W, -N)`.
    Tnw,
}

impl ManeuverFrame {
    /// The KVN value.
    pub fn keyword(self) -> &'static str {
        match self {
            Self::Eme2000 => "EME2000",
            Self::Rsw => "RSW",
            Self::Tnw => "TNW",
        }
    }

    fn parse(text: &str) -> Option<Self> {
        match text {
            "EME2000" => Some(Self::Eme2000),
            "RSW" | "RTN" => Some(Self::Rsw),
            "TNW" => Some(Self::Tnw),
            _ => None,
        }
    }
}

/// Osculating Keplerian elements of an OPM (optional block).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpmKeplerian {
    /// `SEMI_MAJOR_AXIS`, km.
    pub semi_major_axis_km: f64,
    /// `ECCENTRICITY`.
    pub eccentricity: f64,
    /// `INCLINATION`, degrees.
    pub inclination_deg: f64,
    /// `RA_OF_ASC_NODE`, degrees.
    pub raan_deg: f64,
    /// `ARG_OF_PERICENTER`, degrees.
    pub arg_of_pericenter_deg: f64,
    /// `TRUE_ANOMALY` or `MEAN_ANOMALY`, degrees.
    pub anomaly_deg: f64,
    /// Whether [`Self::anomaly_deg`] is the mean (true) or true (false) anomaly.
    pub anomaly_is_mean: bool,
    /// `GM`, km^3/s^2.
    pub gm_km3_s2: f64,
}

/// Spacecraft parameters of an OPM; each keyword is optional in the standard.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OpmSpacecraft {
    /// `MASS`, kg (> 0).
    pub mass_kg: Option<f64>,
    /// `SOLAR_RAD_AREA`, m^2 (>= 0).
    pub solar_rad_area_m2: Option<f64>,
    /// `SOLAR_RAD_COEFF` (>= 0).
    pub solar_rad_coeff: Option<f64>,
    /// `DRAG_AREA`, m^2 (>= 0).
    pub drag_area_m2: Option<f64>,
    /// `DRAG_COEFF` (>= 0).
    pub drag_coeff: Option<f64>,
}

/// One OPM maneuver block.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpmManeuver {
    /// `MAN_EPOCH_IGNITION` (UTC).
    pub epoch_ignition: Epoch,
    /// `MAN_DURATION`, s (>= 0; 0 for impulsive).
    pub duration_s: f64,
    /// `MAN_DELTA_MASS`, kg (<= 0: mass is spent).
    pub delta_mass_kg: f64,
    /// `MAN_REF_FRAME`.
    pub ref_frame: ManeuverFrame,
    /// `MAN_DV_1..3`, km/s, in [`Self::ref_frame`].
    pub dv_kms: Vector3<f64>,
}

impl OpmManeuver {
    /// The OPM maneuver of a planned finite burn that spends `fuel_used_kg` and
    /// gives `delta_v_m_s` (both from a burn simulation, e.g.
    /// [`crate::propulsion::simulate_burn`]). The delta-V is put along the burn's
    /// direction: a VNB direction becomes `TNW` (`T = V`, `N = -B`, `W = N_vnb`),
    /// RIC becomes `RSW`, inertial becomes `EME2000`.
    pub fn from_finite_burn(
        burn: &FiniteBurn,
        delta_v_m_s: f64,
        fuel_used_kg: f64,
    ) -> Result<Self> {
        burn.validate()?;
        for (field, value) in [("delta_v_m_s", delta_v_m_s), ("fuel_used_kg", fuel_used_kg)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ApsisError::invalid(
                    "OPM maneuver",
                    field,
                    value,
                    "must be finite and >= 0",
                ));
            }
        }
        let u = burn.direction.unit();
        let (ref_frame, unit) = match burn.direction.frame() {
            LocalFrame::Vnb => (ManeuverFrame::Tnw, Vector3::new(u.x, -u.z, u.y)),
            LocalFrame::Ric => (ManeuverFrame::Rsw, u),
            LocalFrame::Inertial => (ManeuverFrame::Eme2000, u),
        };
        Ok(Self {
            epoch_ignition: burn.start,
            duration_s: burn.duration_s,
            // A zero fuel use is written as 0, never as -0.
            delta_mass_kg: if fuel_used_kg == 0.0 {
                0.0
            } else {
                -fuel_used_kg
            },
            ref_frame,
            // m/s to km/s.
            dv_kms: unit * (delta_v_m_s * 1e-3),
        })
    }
}

/// A whole OPM (EME2000, UTC, Earth-centred).
#[derive(Debug, Clone, PartialEq)]
pub struct Opm {
    /// `CCSDS_OPM_VERS`: "2.0" or "3.0" (the writer always writes 3.0).
    pub version: String,
    /// `CREATION_DATE` as written (CCSDS time code).
    pub creation_date: String,
    /// `ORIGINATOR`.
    pub originator: String,
    /// `MESSAGE_ID` (OPM 3.0, optional).
    pub message_id: Option<String>,
    /// `OBJECT_NAME`.
    pub object_name: String,
    /// `OBJECT_ID` (international designator, e.g. `2008-029A`).
    pub object_id: String,
    /// `COMMENT` lines, in order, wherever they were.
    pub comments: Vec<String>,
    /// `EPOCH` of the state (UTC).
    pub epoch: Epoch,
    /// `REF_FRAME` of the state vector.
    pub ref_frame: StateFrame,
    /// `X, Y, Z`, km, in [`Self::ref_frame`].
    pub position_km: Vector3<f64>,
    /// `X_DOT, Y_DOT, Z_DOT`, km/s, in [`Self::ref_frame`].
    pub velocity_kms: Vector3<f64>,
    /// Osculating elements, if given.
    pub keplerian: Option<OpmKeplerian>,
    /// Spacecraft parameters.
    pub spacecraft: OpmSpacecraft,
    /// Position/velocity covariance, km and km/s, in [`Self::cov_ref_frame`]
    /// (symmetric: built from the lower triangle in the file).
    pub covariance: Option<Matrix6<f64>>,
    /// `COV_REF_FRAME` (default: [`Self::ref_frame`], as the standard says).
    pub cov_ref_frame: CovarianceFrame,
    /// Maneuvers in file order.
    pub maneuvers: Vec<OpmManeuver>,
    /// `USER_DEFINED_*` parameters (keyword without the prefix, value).
    pub user_defined: Vec<(String, String)>,
}

impl Opm {
    /// A minimal OPM for a spacecraft state, with `MASS` from the state.
    pub fn from_state(object_name: &str, object_id: &str, state: &SpacecraftState) -> Self {
        Self {
            version: "3.0".into(),
            creation_date: creation_date_now(),
            originator: "apsis".into(),
            message_id: None,
            object_name: object_name.into(),
            object_id: object_id.into(),
            comments: Vec::new(),
            epoch: state.epoch,
            ref_frame: StateFrame::Eme2000,
            position_km: state.position_km,
            velocity_kms: state.velocity_kms,
            keplerian: None,
            spacecraft: OpmSpacecraft {
                mass_kg: Some(state.mass_kg),
                ..OpmSpacecraft::default()
            },
            covariance: None,
            cov_ref_frame: CovarianceFrame::Cartesian(StateFrame::Eme2000),
            maneuvers: Vec::new(),
            user_defined: Vec::new(),
        }
    }

    /// The state as an apsis state; needs `MASS`.
    pub fn spacecraft_state(&self) -> Result<SpacecraftState> {
        let mass_kg = self.spacecraft.mass_kg.ok_or_else(|| {
            ApsisError::invalid(
                "OPM",
                "MASS",
                "missing",
                "the spacecraft mass is needed for a state",
            )
        })?;
        Ok(SpacecraftState {
            epoch: self.epoch,
            position_km: self.position_km,
            velocity_kms: self.velocity_kms,
            mass_kg,
        })
    }

    /// Read an OPM file.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| ApsisError::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parse OPM text, KVN or XML; `path` names the source in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        if text.trim_start().starts_with('<') {
            return Self::parse(&xml_to_kvn(text, path)?, path);
        }
        let mut parser = Parser::new(path);
        let mut last = 0;
        for (index, raw) in text.lines().enumerate() {
            last = index + 1;
            let line = raw.trim();
            if !line.is_empty() {
                parser.line(last, line)?;
            }
        }
        parser.finish(last.max(1))
    }

    /// Render as OPM 3.0 KVN.
    pub fn render(&self) -> Result<String> {
        render(self)
    }

    /// Write atomically (see [`crate::files::atomic`]).
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::files::atomic::write_atomic_str(path, &self.render()?)
    }
}

fn creation_date_now() -> String {
    Epoch::now()
        .map(format_ccsds_utc)
        .unwrap_or_else(|_| "2026-01-01T00:00:00.000".into())
}

// ---------------------------------------------------------------------------
// Reader
// ---------------------------------------------------------------------------

/// A maneuver being read: each field is set once, by its own line.
#[derive(Debug, Default)]
struct OpenManeuver {
    line: usize,
    epoch: Option<Epoch>,
    duration_s: Option<f64>,
    delta_mass_kg: Option<f64>,
    ref_frame: Option<ManeuverFrame>,
    dv: [Option<f64>; 3],
}

struct Parser {
    path: PathBuf,
    seen: std::collections::HashMap<String, usize>,
    first_keyword_seen: bool,
    version: Option<String>,
    creation_date: Option<String>,
    originator: Option<String>,
    message_id: Option<String>,
    object_name: Option<String>,
    object_id: Option<String>,
    center_ok: bool,
    ref_frame: Option<StateFrame>,
    cov_frame: Option<CovarianceFrame>,
    time_ok: bool,
    comments: Vec<String>,
    epoch: Option<Epoch>,
    state: [Option<f64>; 6],
    keplerian: [Option<f64>; 7],
    anomaly_is_mean: bool,
    keplerian_line: usize,
    spacecraft: OpmSpacecraft,
    covariance: [Option<f64>; 21],
    covariance_line: usize,
    maneuvers: Vec<OpmManeuver>,
    open: Option<OpenManeuver>,
    user_defined: Vec<(String, String)>,
}

/// Keplerian keywords with their units (the anomaly is either true or mean).
const KEPLERIAN_KEYWORDS: [(&str, &str); 7] = [
    ("SEMI_MAJOR_AXIS", "km"),
    ("ECCENTRICITY", ""),
    ("INCLINATION", "deg"),
    ("RA_OF_ASC_NODE", "deg"),
    ("ARG_OF_PERICENTER", "deg"),
    ("TRUE_ANOMALY", "deg"),
    ("GM", "km**3/s**2"),
];

impl Parser {
    fn new(path: &Path) -> Self {
        Self {
            path: path.to_path_buf(),
            seen: Default::default(),
            first_keyword_seen: false,
            version: None,
            creation_date: None,
            originator: None,
            message_id: None,
            object_name: None,
            object_id: None,
            center_ok: false,
            ref_frame: None,
            cov_frame: None,
            time_ok: false,
            comments: Vec::new(),
            epoch: None,
            state: [None; 6],
            keplerian: [None; 7],
            anomaly_is_mean: false,
            keplerian_line: 0,
            spacecraft: OpmSpacecraft::default(),
            covariance: [None; 21],
            covariance_line: 0,
            maneuvers: Vec::new(),
            open: None,
            user_defined: Vec::new(),
        }
    }

    fn error(&self, line: usize, keyword: &str, message: impl std::fmt::Display) -> ApsisError {
        ApsisError::parse(&self.path, line, format!("{keyword}: {message}"))
    }

    fn line(&mut self, n: usize, line: &str) -> Result<()> {
        let (keyword, value, units) = match split_kvn(line) {
            KvnLine::Comment(text) => {
                self.comments.push(text.to_string());
                return Ok(());
            }
            KvnLine::Bare(text) => {
                let word = text.split_whitespace().next().unwrap_or(text);
                return Err(self.error(n, word, "line is not `KEYWORD = value`"));
            }
            KvnLine::Pair {
                keyword,
                value,
                units,
            } => (keyword, value, units),
        };
        if !self.first_keyword_seen {
            self.first_keyword_seen = true;
            if keyword != "CCSDS_OPM_VERS" {
                return Err(self.error(n, keyword, "an OPM must start with CCSDS_OPM_VERS"));
            }
        }
        if value.is_empty() {
            return Err(self.error(n, keyword, "no value"));
        }
        if keyword.starts_with("MAN_") {
            return self.maneuver(n, keyword, value, units);
        }
        if let Some(name) = keyword.strip_prefix("USER_DEFINED_") {
            self.user_defined
                .push((name.to_string(), value.to_string()));
            return Ok(());
        }
        if let Some(first) = self.seen.insert(keyword.to_string(), n) {
            return Err(self.error(n, keyword, format!("repeated (first on line {first})")));
        }
        self.keyword(n, keyword, value, units)
    }

    /// One keyword that is not a maneuver's or user-defined: metadata and frame
    /// keywords take no units; the spacecraft, state vector, Keplerian and covariance
    /// keywords check theirs.
    fn keyword(&mut self, n: usize, keyword: &str, value: &str, units: Option<&str>) -> Result<()> {
        if !self.metadata_keyword(n, keyword, value)? && !self.frame_keyword(n, keyword, value)? {
            return self.spacecraft_keyword(n, keyword, value, units);
        }
        if units.is_some() {
            return Err(self.error(n, keyword, "takes no units"));
        }
        Ok(())
    }

    /// The header and object keywords (version, creation date, originator, message,
    /// object, centre); false when `keyword` is none of them.
    fn metadata_keyword(&mut self, n: usize, keyword: &str, value: &str) -> Result<bool> {
        match keyword {
            "CCSDS_OPM_VERS" => {
                if value != "2.0" && value != "3.0" {
                    return Err(self.error(
                        n,
                        keyword,
                        format!("version `{value}`: only 2.0 and 3.0 are supported"),
                    ));
                }
                self.version = Some(value.into());
            }
            "CREATION_DATE" => {
                parse_ccsds_utc(value)
                    .map_err(|e| self.error(n, keyword, format!("`{value}`: {e}")))?;
                self.creation_date = Some(value.into());
            }
            "ORIGINATOR" => self.originator = Some(value.into()),
            "MESSAGE_ID" => self.message_id = Some(value.into()),
            "OBJECT_NAME" => self.object_name = Some(value.into()),
            "OBJECT_ID" => self.object_id = Some(value.into()),
            "CENTER_NAME" => {
                if value != "EARTH" {
                    return Err(self.error(
                        n,
                        keyword,
                        format!("`{value}`: only EARTH is supported"),
                    ));
                }
                self.center_ok = true;
            }
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// The frame and time keywords (reference frame, time system, epoch, covariance
    /// frame); false when `keyword` is none of them.
    fn frame_keyword(&mut self, n: usize, keyword: &str, value: &str) -> Result<bool> {
        match keyword {
            "REF_FRAME" => {
                let frame = StateFrame::parse(value).ok_or_else(|| {
                    self.error(
                        n,
                        keyword,
                        format!("`{value}`: supported frames are {FRAME_NAMES}"),
                    )
                })?;
                self.ref_frame = Some(frame);
            }
            "REF_FRAME_EPOCH" => {
                return Err(self.error(
                    n,
                    keyword,
                    "not used: the supported frames' epochs are intrinsic (TEME and ITRF are of the state's epoch)",
                ));
            }
            "TIME_SYSTEM" => {
                if value != "UTC" {
                    return Err(self.error(
                        n,
                        keyword,
                        format!("`{value}`: only UTC is supported"),
                    ));
                }
                self.time_ok = true;
            }
            "EPOCH" => {
                let epoch = parse_ccsds_utc(value)
                    .map_err(|e| self.error(n, keyword, format!("`{value}`: {e}")))?;
                self.epoch = Some(epoch);
            }
            "COV_REF_FRAME" => {
                let frame = CovarianceFrame::parse(value).ok_or_else(|| {
                    self.error(
                        n,
                        keyword,
                        format!("`{value}`: supported frames are {FRAME_NAMES}, or RTN (RSW, RIC)"),
                    )
                })?;
                self.cov_frame = Some(frame);
            }
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// The spacecraft parameters, each with its unit; any other keyword goes on to
    /// [`Self::indexed_keyword`].
    fn spacecraft_keyword(
        &mut self,
        n: usize,
        keyword: &str,
        value: &str,
        units: Option<&str>,
    ) -> Result<()> {
        match keyword {
            "MASS" => {
                self.spacecraft.mass_kg = Some(self.positive(n, keyword, value, units, "kg")?)
            }
            "SOLAR_RAD_AREA" => {
                self.spacecraft.solar_rad_area_m2 =
                    Some(self.non_negative(n, keyword, value, units, "m**2")?)
            }
            "SOLAR_RAD_COEFF" => {
                self.spacecraft.solar_rad_coeff =
                    Some(self.non_negative(n, keyword, value, units, "")?)
            }
            "DRAG_AREA" => {
                self.spacecraft.drag_area_m2 =
                    Some(self.non_negative(n, keyword, value, units, "m**2")?)
            }
            "DRAG_COEFF" => {
                self.spacecraft.drag_coeff = Some(self.non_negative(n, keyword, value, units, "")?)
            }
            _ => return self.indexed_keyword(n, keyword, value, units),
        }
        Ok(())
    }

    /// State vector, Keplerian and covariance keywords (found by table).
    fn indexed_keyword(
        &mut self,
        n: usize,
        keyword: &str,
        value: &str,
        units: Option<&str>,
    ) -> Result<()> {
        if let Some(i) = STATE_KEYWORDS.iter().position(|(k, _)| *k == keyword) {
            self.state[i] = Some(self.number(n, keyword, value, units, STATE_KEYWORDS[i].1)?);
            return Ok(());
        }
        let kepler_key = if keyword == "MEAN_ANOMALY" {
            "TRUE_ANOMALY"
        } else {
            keyword
        };
        if let Some(i) = KEPLERIAN_KEYWORDS
            .iter()
            .position(|(k, _)| *k == kepler_key)
        {
            if i == 5 && self.keplerian[5].is_some() {
                return Err(self.error(n, keyword, "give TRUE_ANOMALY or MEAN_ANOMALY, not both"));
            }
            self.anomaly_is_mean |= keyword == "MEAN_ANOMALY";
            if self.keplerian_line == 0 {
                self.keplerian_line = n;
            }
            self.keplerian[i] =
                Some(self.number(n, keyword, value, units, KEPLERIAN_KEYWORDS[i].1)?);
            return Ok(());
        }
        if let Some(i) = COVARIANCE_KEYWORDS.iter().position(|k| *k == keyword) {
            let dots = keyword.matches("DOT").count();
            let unit = ["km**2", "km**2/s", "km**2/s**2"][dots];
            let v = self.number(n, keyword, value, units, unit)?;
            // Variances (the diagonal) of a positive-definite covariance are > 0.
            if matches!(i, 0 | 2 | 5 | 9 | 14 | 20) {
                if v < 0.0 {
                    return Err(self.error(n, keyword, format!("variance {v} < 0")));
                }
                if v == 0.0 || v.is_nan() {
                    return Err(self.error(
                        n,
                        keyword,
                        format!(
                            "variance {v} must be > 0 (the covariance is not positive definite)"
                        ),
                    ));
                }
            }
            if self.covariance_line == 0 {
                self.covariance_line = n;
            }
            self.covariance[i] = Some(v);
            return Ok(());
        }
        Err(self.error(n, keyword, "unknown OPM keyword"))
    }

    fn number(
        &self,
        n: usize,
        keyword: &str,
        value: &str,
        units: Option<&str>,
        expected: &str,
    ) -> Result<f64> {
        if let Some(u) = units {
            let normal = |s: &str| s.to_ascii_lowercase().replace(' ', "");
            if expected.is_empty() || normal(u) != normal(expected) {
                let want = if expected.is_empty() {
                    "none".to_string()
                } else {
                    format!("[{expected}]")
                };
                return Err(self.error(n, keyword, format!("units [{u}], expected {want}")));
            }
        }
        parse_number(value).map_err(|e| self.error(n, keyword, e))
    }

    fn non_negative(
        &self,
        n: usize,
        keyword: &str,
        value: &str,
        units: Option<&str>,
        unit: &str,
    ) -> Result<f64> {
        let v = self.number(n, keyword, value, units, unit)?;
        if v < 0.0 {
            return Err(self.error(n, keyword, format!("{v} < 0")));
        }
        Ok(v)
    }

    fn positive(
        &self,
        n: usize,
        keyword: &str,
        value: &str,
        units: Option<&str>,
        unit: &str,
    ) -> Result<f64> {
        let v = self.number(n, keyword, value, units, unit)?;
        if v <= 0.0 {
            return Err(self.error(n, keyword, format!("{v} must be > 0")));
        }
        Ok(v)
    }

    fn maneuver(
        &mut self,
        n: usize,
        keyword: &str,
        value: &str,
        units: Option<&str>,
    ) -> Result<()> {
        if keyword == "MAN_EPOCH_IGNITION" {
            self.close_maneuver()?;
            if units.is_some() {
                return Err(self.error(n, keyword, "takes no units"));
            }
            let epoch = parse_ccsds_utc(value)
                .map_err(|e| self.error(n, keyword, format!("`{value}`: {e}")))?;
            self.open = Some(OpenManeuver {
                line: n,
                epoch: Some(epoch),
                ..OpenManeuver::default()
            });
            return Ok(());
        }
        let Some(mut open) = self.open.take() else {
            return Err(self.error(n, keyword, "maneuver keyword before MAN_EPOCH_IGNITION"));
        };
        let repeated = |this: &Self| {
            this.error(
                n,
                keyword,
                format!("repeated in the maneuver that starts on line {}", open.line),
            )
        };
        match keyword {
            "MAN_DURATION" => {
                if open.duration_s.is_some() {
                    return Err(repeated(self));
                }
                open.duration_s = Some(self.non_negative(n, keyword, value, units, "s")?);
            }
            "MAN_DELTA_MASS" => {
                if open.delta_mass_kg.is_some() {
                    return Err(repeated(self));
                }
                let v = self.number(n, keyword, value, units, "kg")?;
                if v > 0.0 {
                    return Err(self.error(n, keyword, format!("{v} > 0: a maneuver spends mass")));
                }
                open.delta_mass_kg = Some(v);
            }
            "MAN_REF_FRAME" => {
                if open.ref_frame.is_some() {
                    return Err(repeated(self));
                }
                if units.is_some() {
                    return Err(self.error(n, keyword, "takes no units"));
                }
                open.ref_frame = Some(ManeuverFrame::parse(value).ok_or_else(|| {
                    self.error(
                        n,
                        keyword,
                        format!("`{value}`: supported frames are EME2000, RSW, RTN and TNW"),
                    )
                })?);
            }
            "MAN_DV_1" | "MAN_DV_2" | "MAN_DV_3" => {
                let i = usize::from(keyword.as_bytes()[7] - b'1');
                if open.dv[i].is_some() {
                    return Err(repeated(self));
                }
                open.dv[i] = Some(self.number(n, keyword, value, units, "km/s")?);
            }
            _ => return Err(self.error(n, keyword, "unknown OPM maneuver keyword")),
        }
        self.open = Some(open);
        Ok(())
    }

    fn close_maneuver(&mut self) -> Result<()> {
        let Some(open) = self.open.take() else {
            return Ok(());
        };
        let missing = |keyword: &str| {
            self.error(
                open.line,
                keyword,
                "missing from the maneuver that starts on this line",
            )
        };
        let maneuver = OpmManeuver {
            epoch_ignition: open.epoch.ok_or_else(|| missing("MAN_EPOCH_IGNITION"))?,
            duration_s: open.duration_s.ok_or_else(|| missing("MAN_DURATION"))?,
            delta_mass_kg: open
                .delta_mass_kg
                .ok_or_else(|| missing("MAN_DELTA_MASS"))?,
            ref_frame: open.ref_frame.ok_or_else(|| missing("MAN_REF_FRAME"))?,
            dv_kms: Vector3::new(
                open.dv[0].ok_or_else(|| missing("MAN_DV_1"))?,
                open.dv[1].ok_or_else(|| missing("MAN_DV_2"))?,
                open.dv[2].ok_or_else(|| missing("MAN_DV_3"))?,
            ),
        };
        self.maneuvers.push(maneuver);
        Ok(())
    }

    fn finish(mut self, last_line: usize) -> Result<Opm> {
        self.close_maneuver()?;
        let missing = |this: &Self, keyword: &str| {
            this.error(last_line, keyword, "mandatory keyword missing")
        };
        let version = self
            .version
            .clone()
            .ok_or_else(|| missing(&self, "CCSDS_OPM_VERS"))?;
        let creation_date = self
            .creation_date
            .clone()
            .ok_or_else(|| missing(&self, "CREATION_DATE"))?;
        let originator = self
            .originator
            .clone()
            .ok_or_else(|| missing(&self, "ORIGINATOR"))?;
        let object_name = self
            .object_name
            .clone()
            .ok_or_else(|| missing(&self, "OBJECT_NAME"))?;
        let object_id = self
            .object_id
            .clone()
            .ok_or_else(|| missing(&self, "OBJECT_ID"))?;
        let ref_frame = self.ref_frame.ok_or_else(|| missing(&self, "REF_FRAME"))?;
        for (ok, keyword) in [
            (self.center_ok, "CENTER_NAME"),
            (self.time_ok, "TIME_SYSTEM"),
        ] {
            if !ok {
                return Err(missing(&self, keyword));
            }
        }
        let epoch = self.epoch.ok_or_else(|| missing(&self, "EPOCH"))?;
        let mut x = [0.0; 6];
        for (i, (keyword, _)) in STATE_KEYWORDS.iter().enumerate() {
            x[i] = self.state[i].ok_or_else(|| missing(&self, keyword))?;
        }
        let keplerian = self.keplerian_block()?;
        let covariance = self.covariance_block()?;
        Ok(Opm {
            version,
            creation_date,
            originator,
            message_id: self.message_id,
            object_name,
            object_id,
            comments: self.comments,
            epoch,
            ref_frame,
            position_km: Vector3::new(x[0], x[1], x[2]),
            velocity_kms: Vector3::new(x[3], x[4], x[5]),
            keplerian,
            spacecraft: self.spacecraft,
            covariance,
            cov_ref_frame: self
                .cov_frame
                .unwrap_or(CovarianceFrame::Cartesian(ref_frame)),
            maneuvers: self.maneuvers,
            user_defined: self.user_defined,
        })
    }

    /// All seven Keplerian keywords or none.
    fn keplerian_block(&self) -> Result<Option<OpmKeplerian>> {
        if self.keplerian_line == 0 {
            return Ok(None);
        }
        let mut k = [0.0; 7];
        for (i, (keyword, _)) in KEPLERIAN_KEYWORDS.iter().enumerate() {
            k[i] = self.keplerian[i].ok_or_else(|| {
                let keyword = if i == 5 {
                    "TRUE_ANOMALY or MEAN_ANOMALY"
                } else {
                    keyword
                };
                self.error(
                    self.keplerian_line,
                    keyword,
                    "missing from the Keplerian elements that start on this line",
                )
            })?;
        }
        Ok(Some(OpmKeplerian {
            semi_major_axis_km: k[0],
            eccentricity: k[1],
            inclination_deg: k[2],
            raan_deg: k[3],
            arg_of_pericenter_deg: k[4],
            anomaly_deg: k[5],
            anomaly_is_mean: self.anomaly_is_mean,
            gm_km3_s2: k[6],
        }))
    }

    /// All 21 covariance keywords or none; the matrix is made symmetric from the
    /// lower triangle.
    fn covariance_block(&self) -> Result<Option<Matrix6<f64>>> {
        if self.covariance_line == 0 {
            return Ok(None);
        }
        let mut c = Matrix6::zeros();
        let mut index = 0;
        for row in 0..6 {
            for col in 0..=row {
                let v = self.covariance[index].ok_or_else(|| {
                    self.error(
                        self.covariance_line,
                        COVARIANCE_KEYWORDS[index],
                        "missing from the covariance that starts on this line",
                    )
                })?;
                c[(row, col)] = v;
                c[(col, row)] = v;
                index += 1;
            }
        }
        // With every variance > 0 (checked per keyword), the matrix is positive
        // definite when every leading principal minor is > 0 (Sylvester's
        // criterion), which is when the Cholesky factorisation succeeds.
        if let Err(e) = crate::covariance::cholesky_lower(&c) {
            let detail = match e {
                ApsisError::InvalidInput { value, .. } => value,
                other => other.to_string(),
            };
            return Err(self.error(
                self.covariance_line,
                "COVARIANCE",
                format!("not positive definite ({detail} is not positive)"),
            ));
        }
        Ok(Some(c))
    }
}

// ---------------------------------------------------------------------------
// Writer
// ---------------------------------------------------------------------------

/// An OPM: the header, the state vector, then each optional section in the order the
/// standard gives (Keplerian elements, spacecraft parameters, covariance, maneuvers,
/// user-defined parameters).
fn render(opm: &Opm) -> Result<String> {
    let mut s = String::new();
    render_header(&mut s, opm)?;
    render_state(&mut s, opm)?;
    if let Some(k) = &opm.keplerian {
        render_keplerian(&mut s, k)?;
    }
    render_spacecraft(&mut s, &opm.spacecraft)?;
    if let Some(c) = &opm.covariance {
        render_covariance(&mut s, opm, c)?;
    }
    for m in &opm.maneuvers {
        render_maneuver(&mut s, m)?;
    }
    if !opm.user_defined.is_empty() {
        let _ = writeln!(s);
    }
    for (k, v) in &opm.user_defined {
        one_line("USER_DEFINED", v)?;
        let _ = writeln!(s, "USER_DEFINED_{k} = {v}");
    }
    Ok(s)
}

/// Refuse a value the OPM cannot carry: a number must be finite.
fn finite(what: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ApsisError::invalid("OPM writer", what, v, "must be finite"))
    }
}

/// Refuse a text value that is not one non-empty line (a keyword's value ends at the
/// line's end).
fn one_line(what: &str, v: &str) -> Result<()> {
    if v.is_empty() || v.contains('\n') || v.contains('\r') {
        Err(ApsisError::invalid(
            "OPM writer",
            what,
            format!("{v:?}"),
            "must be one non-empty line",
        ))
    } else {
        Ok(())
    }
}

/// The header and the metadata: version, comments, creation, originator, message id,
/// then the object, its centre, frame and time system.
fn render_header(s: &mut String, opm: &Opm) -> Result<()> {
    one_line("ORIGINATOR", &opm.originator)?;
    one_line("OBJECT_NAME", &opm.object_name)?;
    one_line("OBJECT_ID", &opm.object_id)?;
    let _ = writeln!(s, "CCSDS_OPM_VERS = 3.0");
    for c in &opm.comments {
        one_line("COMMENT", if c.is_empty() { " " } else { c })?;
        let _ = writeln!(s, "COMMENT {c}");
    }
    let _ = writeln!(s, "CREATION_DATE = {}", opm.creation_date);
    let _ = writeln!(s, "ORIGINATOR = {}", opm.originator);
    if let Some(id) = &opm.message_id {
        one_line("MESSAGE_ID", id)?;
        let _ = writeln!(s, "MESSAGE_ID = {id}");
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "OBJECT_NAME = {}", opm.object_name);
    let _ = writeln!(s, "OBJECT_ID = {}", opm.object_id);
    let _ = writeln!(s, "CENTER_NAME = EARTH");
    let _ = writeln!(s, "REF_FRAME = {}", opm.ref_frame.ccsds_name());
    let _ = writeln!(s, "TIME_SYSTEM = UTC");
    let _ = writeln!(s);
    Ok(())
}

/// The state vector: its epoch, the position (km) and the velocity (km/s).
fn render_state(s: &mut String, opm: &Opm) -> Result<()> {
    let _ = writeln!(s, "EPOCH = {}", format_ccsds_utc(opm.epoch));
    let values = opm.position_km.iter().chain(opm.velocity_kms.iter());
    for ((keyword, unit), v) in STATE_KEYWORDS.iter().zip(values) {
        finite(keyword, *v)?;
        let _ = writeln!(s, "{keyword} = {} [{unit}]", format_number(*v));
    }
    Ok(())
}

/// The osculating Keplerian elements, with the mean or the true anomaly as given.
fn render_keplerian(s: &mut String, k: &OpmKeplerian) -> Result<()> {
    let _ = writeln!(s);
    let anomaly = if k.anomaly_is_mean {
        "MEAN_ANOMALY"
    } else {
        "TRUE_ANOMALY"
    };
    let rows = [
        ("SEMI_MAJOR_AXIS", k.semi_major_axis_km, " [km]"),
        ("ECCENTRICITY", k.eccentricity, ""),
        ("INCLINATION", k.inclination_deg, " [deg]"),
        ("RA_OF_ASC_NODE", k.raan_deg, " [deg]"),
        ("ARG_OF_PERICENTER", k.arg_of_pericenter_deg, " [deg]"),
        (anomaly, k.anomaly_deg, " [deg]"),
        ("GM", k.gm_km3_s2, " [km**3/s**2]"),
    ];
    for (keyword, v, unit) in rows {
        finite(keyword, v)?;
        let _ = writeln!(s, "{keyword} = {}{unit}", format_number(v));
    }
    Ok(())
}

/// The spacecraft parameters that are given (the section is left out when none is).
fn render_spacecraft(s: &mut String, sc: &OpmSpacecraft) -> Result<()> {
    let sc_rows = [
        ("MASS", sc.mass_kg, " [kg]"),
        ("SOLAR_RAD_AREA", sc.solar_rad_area_m2, " [m**2]"),
        ("SOLAR_RAD_COEFF", sc.solar_rad_coeff, ""),
        ("DRAG_AREA", sc.drag_area_m2, " [m**2]"),
        ("DRAG_COEFF", sc.drag_coeff, ""),
    ];
    if sc_rows.iter().any(|(_, v, _)| v.is_some()) {
        let _ = writeln!(s);
    }
    for (keyword, v, unit) in sc_rows {
        if let Some(v) = v {
            finite(keyword, v)?;
            let _ = writeln!(s, "{keyword} = {}{unit}", format_number(v));
        }
    }
    Ok(())
}

/// The covariance's frame and its lower triangle, row by row, each entry in the unit
/// its keyword's `DOT` count gives.
fn render_covariance(s: &mut String, opm: &Opm, c: &Matrix6<f64>) -> Result<()> {
    let _ = writeln!(s);
    let _ = writeln!(s, "COV_REF_FRAME = {}", opm.cov_ref_frame.ccsds_name());
    let mut index = 0;
    for row in 0..6 {
        for col in 0..=row {
            let keyword = COVARIANCE_KEYWORDS[index];
            finite(keyword, c[(row, col)])?;
            let unit = ["km**2", "km**2/s", "km**2/s**2"][keyword.matches("DOT").count()];
            let _ = writeln!(s, "{keyword} = {} [{unit}]", format_number(c[(row, col)]));
            index += 1;
        }
    }
    Ok(())
}

/// One maneuver: ignition, duration, mass change (never a gain), frame and delta-V.
fn render_maneuver(s: &mut String, m: &OpmManeuver) -> Result<()> {
    finite("MAN_DURATION", m.duration_s)?;
    finite("MAN_DELTA_MASS", m.delta_mass_kg)?;
    if m.duration_s < 0.0 || m.delta_mass_kg > 0.0 {
        return Err(ApsisError::invalid(
            "OPM writer",
            "maneuver",
            format!(
                "duration {} s, delta mass {} kg",
                m.duration_s, m.delta_mass_kg
            ),
            "duration must be >= 0 and delta mass <= 0",
        ));
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "MAN_EPOCH_IGNITION = {}",
        format_ccsds_utc(m.epoch_ignition)
    );
    let _ = writeln!(s, "MAN_DURATION = {} [s]", format_number(m.duration_s));
    let _ = writeln!(
        s,
        "MAN_DELTA_MASS = {} [kg]",
        format_number(m.delta_mass_kg)
    );
    let _ = writeln!(s, "MAN_REF_FRAME = {}", m.ref_frame.keyword());
    for (i, v) in m.dv_kms.iter().enumerate() {
        finite("MAN_DV", *v)?;
        let _ = writeln!(s, "MAN_DV_{} = {} [km/s]", i + 1, format_number(*v));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::propulsion::ThrustDirection;

    /// The shipped Appendix A file (project data, not /work/shared).
    const APPENDIX_A: &str = include_str!("../../problems/fermi-2022-appendix-a.opm");

    /// Appendix A of the paper (/work/shared/seed/000_8a8619d57601a00c.txt,
    /// items 2 to 5): epoch, position (km), velocity (km/s) and the covariance
    /// rows exactly as printed (km, km/s).
    const PAPER_POSITION_KM: [f64; 3] = [-1368.95, -6097.89, 2910.01];
    const PAPER_VELOCITY_KMS: [f64; 3] = [7.46047, -1.35143, 0.685633];
    /// The paper's printed matrix, kept once in the Monte Carlo settings (its
    /// defaults are Appendix A's covariance, copied there from the paper).
    const PAPER_COVARIANCE: [[f64; 6]; 6] = crate::schema::montecarlo::APPENDIX_A_COVARIANCE_KM_KMS;
    /// The paper prints the matrix with one asymmetric pair (row 1 col 5
    /// 7.65902e-12, row 5 col 1 7.65901e-12): the OPM keeps the lower triangle,
    /// so the upper triangle read back may differ from the print by this much.
    const PAPER_ASYMMETRY_KM2_S: f64 = 1.1e-17;

    fn parse(text: &str) -> Result<Opm> {
        Opm::parse(text, Path::new("test.opm"))
    }

    #[test]
    fn appendix_a_file_reads_back_to_the_papers_numbers() {
        let opm = parse(APPENDIX_A).unwrap();
        assert_eq!(
            opm.epoch,
            Epoch::from_gregorian_utc(2022, 8, 7, 4, 36, 9, 0)
        );
        assert_eq!(opm.object_id, "2008-029A");
        for i in 0..3 {
            // Decimal text to f64 is exact for the same text: compare exactly.
            assert_eq!(opm.position_km[i], PAPER_POSITION_KM[i]);
            assert_eq!(opm.velocity_kms[i], PAPER_VELOCITY_KMS[i]);
        }
        let c = opm.covariance.expect("Appendix A covariance");
        for row in 0..6 {
            for col in 0..=row {
                assert_eq!(
                    c[(row, col)],
                    PAPER_COVARIANCE[row][col],
                    "lower ({row},{col})"
                );
                assert!(
                    (c[(col, row)] - PAPER_COVARIANCE[col][row]).abs() <= PAPER_ASYMMETRY_KM2_S
                );
            }
        }
        // Table 1 spacecraft: 4356 kg, 14.18 m^2, Cr 0.75, Cd 2.1.
        let sc = opm.spacecraft;
        assert_eq!(sc.mass_kg, Some(4356.0));
        assert_eq!(sc.solar_rad_area_m2, Some(14.18));
        assert_eq!(sc.solar_rad_coeff, Some(0.75));
        assert_eq!(sc.drag_area_m2, Some(14.18));
        assert_eq!(sc.drag_coeff, Some(2.1));
        assert_eq!(opm.spacecraft_state().unwrap().mass_kg, 4356.0);
    }

    #[test]
    fn write_read_round_trip_is_exact() {
        let mut opm = parse(APPENDIX_A).unwrap();
        opm.message_id = Some("APSIS-1".into());
        opm.keplerian = Some(OpmKeplerian {
            semi_major_axis_km: 6910.212163517,
            eccentricity: 0.002395069408,
            inclination_deg: 25.58,
            raan_deg: 12.5,
            arg_of_pericenter_deg: 100.25,
            anomaly_deg: 359.5,
            anomaly_is_mean: true,
            gm_km3_s2: 398600.4415,
        });
        let burn = FiniteBurn::new(
            Epoch::from_gregorian_utc(2022, 8, 7, 5, 11, 9, 0),
            197.4,
            ThrustDirection::posigrade(),
        )
        .unwrap();
        opm.maneuvers
            .push(OpmManeuver::from_finite_burn(&burn, 11.132985, 24.025569).unwrap());
        let retro = FiniteBurn::new(burn.end(), 10.0, ThrustDirection::retrograde()).unwrap();
        opm.maneuvers
            .push(OpmManeuver::from_finite_burn(&retro, 0.5, 1.2).unwrap());
        opm.user_defined.push(("JETS".into(), "10".into()));
        let text = opm.render().unwrap();
        let back = parse(&text).unwrap();
        assert_eq!(back.version, "3.0");
        let mut expected = opm.clone();
        expected.version = "3.0".into();
        assert_eq!(back, expected);
    }

    #[test]
    fn round_trip_through_a_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("plan").join("fermi.opm");
        let opm = parse(APPENDIX_A).unwrap();
        opm.write(&path).unwrap();
        let back = Opm::read(&path).unwrap();
        assert_eq!(back.covariance, opm.covariance);
        assert_eq!(back.position_km, opm.position_km);
        match Opm::read(&dir.path().join("missing.opm")) {
            Err(ApsisError::Io { path, .. }) => assert!(path.ends_with("missing.opm")),
            other => panic!("expected an I/O error, got {other:?}"),
        }
    }

    #[test]
    fn vnb_burns_become_tnw_maneuvers() {
        // VNB (V, N, B) = TNW (T, W, -N): +V is +T, +N (orbit normal) is +W.
        let start = Epoch::from_gregorian_utc(2022, 8, 7, 5, 11, 9, 0);
        let along = FiniteBurn::new(start, 1.0, ThrustDirection::posigrade()).unwrap();
        let m = OpmManeuver::from_finite_burn(&along, 6.4, 1.0).unwrap();
        assert_eq!(m.ref_frame, ManeuverFrame::Tnw);
        assert_eq!(m.dv_kms, Vector3::new(0.0064, 0.0, 0.0));
        assert_eq!(m.delta_mass_kg, -1.0);
        let normal = ThrustDirection::new(LocalFrame::Vnb, Vector3::y()).unwrap();
        let m =
            OpmManeuver::from_finite_burn(&FiniteBurn::new(start, 1.0, normal).unwrap(), 1.0, 0.1)
                .unwrap();
        assert_eq!(m.dv_kms, Vector3::new(0.0, 0.0, 0.001));
        let binormal = ThrustDirection::new(LocalFrame::Vnb, Vector3::z()).unwrap();
        let m = OpmManeuver::from_finite_burn(
            &FiniteBurn::new(start, 1.0, binormal).unwrap(),
            1.0,
            0.1,
        )
        .unwrap();
        assert_eq!(m.dv_kms, Vector3::new(0.0, -0.001, 0.0));
    }

    /// A minimal valid OPM, one keyword per line, to break line by line.
    const MINIMAL: &str = "CCSDS_OPM_VERS = 2.0
CREATION_DATE = 2022-08-07T05:00:00
ORIGINATOR = TEST
OBJECT_NAME = FERMI
OBJECT_ID = 2008-029A
CENTER_NAME = EARTH
REF_FRAME = EME2000
TIME_SYSTEM = UTC
EPOCH = 2022-08-07T04:36:09.000
X = -1368.95 [km]
Y = -6097.89
Z = 2910.01
X_DOT = 7.46047 [km/s]
Y_DOT = -1.35143
Z_DOT = 0.685633
MASS = 4356 [kg]
MAN_EPOCH_IGNITION = 2022-08-07T05:11:09
MAN_DURATION = 197.4 [s]
MAN_DELTA_MASS = -24.025569 [kg]
MAN_REF_FRAME = TNW
MAN_DV_1 = 0.011 [km/s]
MAN_DV_2 = 0
MAN_DV_3 = 0
";

    fn replace_line(keyword: &str, new: &str) -> String {
        MINIMAL
            .lines()
            .map(|l| {
                if l.split('=').next().unwrap().trim() == keyword {
                    new.to_string()
                } else {
                    l.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    fn error_of(text: &str) -> (usize, String) {
        match parse(text) {
            Err(ApsisError::Parse {
                path,
                line,
                message,
            }) => {
                assert_eq!(path, Path::new("test.opm"));
                (line, message)
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
    }

    #[test]
    fn minimal_opm_parses() {
        let opm = parse(MINIMAL).unwrap();
        assert_eq!(opm.maneuvers.len(), 1);
        assert_eq!(opm.maneuvers[0].duration_s, 197.4);
        assert!(opm.covariance.is_none());
    }

    #[test]
    fn malformed_opm_lines_name_file_line_and_keyword() {
        let with_cov = |extra: &str| {
            let mut t = MINIMAL.to_string();
            for k in COVARIANCE_KEYWORDS.iter().take(20) {
                t.push_str(&format!("{k} = 1e-6\n"));
            }
            t.push_str(extra);
            t
        };
        let cases: Vec<(String, usize, &str)> = vec![
            (
                replace_line("X", "X 1368.95"),
                10,
                "X: line is not `KEYWORD = value`",
            ),
            (replace_line("X", "XX = 1"), 10, "XX: unknown OPM keyword"),
            (
                replace_line("Y", "Y = -6097.8q"),
                11,
                "Y: `-6097.8q` is not a number",
            ),
            (
                replace_line("X", "X = -1368950 [m]"),
                10,
                "X: units [m], expected [km]",
            ),
            (
                replace_line("REF_FRAME", "REF_FRAME = MOD"),
                7,
                "REF_FRAME: `MOD`: supported frames are EME2000",
            ),
            (
                replace_line("TIME_SYSTEM", "TIME_SYSTEM = TAI"),
                8,
                "TIME_SYSTEM: `TAI`: only UTC is supported",
            ),
            (
                replace_line("EPOCH", "EPOCH = 07 Aug 2022 04:36:09"),
                9,
                "EPOCH: `07 Aug 2022 04:36:09`: no `T`",
            ),
            (
                replace_line("Z_DOT", "Y_DOT = 1"),
                15,
                "Y_DOT: repeated (first on line 14)",
            ),
            (
                replace_line("Z_DOT", ""),
                23,
                "Z_DOT: mandatory keyword missing",
            ),
            (
                with_cov(""),
                24,
                "CZ_DOT_Z_DOT: missing from the covariance",
            ),
            (
                with_cov("CZ_DOT_Z_DOT = -1\n"),
                44,
                "CZ_DOT_Z_DOT: variance -1 < 0",
            ),
            (
                replace_line("MAN_EPOCH_IGNITION", "COMMENT moved"),
                18,
                "MAN_DURATION: maneuver keyword before MAN_EPOCH_IGNITION",
            ),
            (
                replace_line("MAN_DV_3", ""),
                17,
                "MAN_DV_3: missing from the maneuver that starts on this line",
            ),
            (
                replace_line("MAN_DELTA_MASS", "MAN_DELTA_MASS = 24"),
                19,
                "MAN_DELTA_MASS: 24 > 0",
            ),
            (
                replace_line("MAN_REF_FRAME", "MAN_REF_FRAME = VNB"),
                20,
                "MAN_REF_FRAME: `VNB`: supported frames",
            ),
            (
                replace_line("MASS", "MASS = -4356"),
                16,
                "MASS: -4356 must be > 0",
            ),
            (replace_line("Z", "Z = NaN"), 12, "Z: `NaN` is not finite"),
            (replace_line("Z", "Z ="), 12, "Z: no value"),
            (
                replace_line("CENTER_NAME", "CENTER_NAME = MOON"),
                6,
                "CENTER_NAME: `MOON`: only EARTH",
            ),
            (
                replace_line("CCSDS_OPM_VERS", "CCSDS_OPM_VERS = 1.0"),
                1,
                "CCSDS_OPM_VERS: version `1.0`",
            ),
            (
                format!("ORIGINATOR = X\n{MINIMAL}"),
                1,
                "ORIGINATOR: an OPM must start with CCSDS_OPM_VERS",
            ),
            (
                replace_line("MAN_DV_2", "MAN_DV_1 = 0"),
                22,
                "MAN_DV_1: repeated in the maneuver that starts on line 17",
            ),
            (
                replace_line("MASS", "MASS = 4356 [g]"),
                16,
                "MASS: units [g], expected [kg]",
            ),
        ];
        assert!(cases.len() >= 10);
        for (text, line, message) in cases {
            let (got_line, got) = error_of(&text);
            assert_eq!(got_line, line, "{message}: got `{got}`");
            assert!(
                got.starts_with(message),
                "expected `{message}`, got `{got}`"
            );
        }
    }

    #[test]
    fn parser_never_panics_on_truncations() {
        // Every prefix of a valid file is either valid or an error, never a panic.
        for cut in 0..APPENDIX_A.len() {
            if APPENDIX_A.is_char_boundary(cut) {
                let _ = parse(&APPENDIX_A[..cut]);
            }
        }
    }

    #[test]
    fn writer_refuses_non_finite_values() {
        let mut opm = parse(MINIMAL).unwrap();
        opm.position_km.x = f64::NAN;
        assert!(opm.render().is_err());
    }
}

/// An XML OPM (CCSDS 505.0-B-2/3) as KVN text: every leaf element `<KEY>value</KEY>`
/// becomes `KEY = value` in document order, `<COMMENT>` a `COMMENT` line, and the root's
/// `version` attribute the `CCSDS_OPM_VERS` line. Units are carried by `units`
/// attributes in XML and are dropped (the KVN reader then takes the standard's units).
/// Line numbers in later errors are those of the KVN lines, one per element.
pub fn xml_to_kvn(text: &str, path: &Path) -> Result<String> {
    let mut out = String::new();
    let bad = |line: usize, what: &str| ApsisError::parse(path, line, format!("XML OPM: {what}"));
    let line_of = |at: usize| text[..at].matches('\n').count() + 1;
    let mut version = None;
    let mut rest = text;
    let mut offset = 0;
    while let Some(open) = rest.find('<') {
        let after = &rest[open + 1..];
        let close = after
            .find('>')
            .ok_or_else(|| bad(line_of(offset + open), "unclosed `<`"))?;
        let tag = &after[..close];
        let consumed = open + 1 + close + 1;
        let body = &rest[consumed..];
        let (base_offset, tag_owned) = (offset, tag.to_string());
        rest = body;
        offset = base_offset + consumed;
        if tag_owned.starts_with('?') || tag_owned.starts_with('!') || tag_owned.starts_with('/') {
            continue;
        }
        let name = tag_owned
            .split_whitespace()
            .next()
            .unwrap_or("")
            .trim_end_matches('/');
        if name.eq_ignore_ascii_case("opm") {
            version = tag_owned
                .split("version=")
                .nth(1)
                .and_then(|v| v.trim_start().get(1..))
                .and_then(|v| v.split(['"', '\'']).next())
                .map(str::to_string);
            continue;
        }
        // A leaf: text up to `</name>` with no element inside.
        let end_tag = format!("</{name}>");
        match body.find(&end_tag) {
            Some(end) if !body[..end].contains('<') => {
                let value = body[..end].trim();
                if name == "COMMENT" {
                    out.push_str(&format!("COMMENT {value}\n"));
                } else {
                    out.push_str(&format!("{name} = {value}\n"));
                }
                rest = &body[end + end_tag.len()..];
                offset += end + end_tag.len();
            }
            _ => {}
        }
    }
    let version = version.ok_or_else(|| bad(1, "no <opm version=\"...\"> root element"))?;
    Ok(format!("CCSDS_OPM_VERS = {version}\n{out}"))
}
