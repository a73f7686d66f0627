//! Problem files: TOML documents that describe a spacecraft, its force model, its
//! initial state and what to do with it.
//!
//! Every table denies unknown keys, so a typo is an error that names the key, and
//! every number is checked for range after parsing ([`Problem::validate`]). The
//! serde structs below *are* the file schema: each field's doc line gives its unit
//! and default.

use std::path::{Path, PathBuf};

use hifitime::Epoch;
use serde::{Deserialize, Serialize};

use crate::check::finite;
use crate::check::limits;
use crate::files::paths::resolve_data_path;
use crate::{ApsisError, Result};

/// A whole problem file. Which tables are required depends on the subcommand.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Problem {
    /// Free-form identification of the scenario; also the default output folder
    /// `results/<name>/`. Default: none (the file stem is used).
    #[serde(default)]
    pub name: Option<String>,
    /// Free-form description, echoed in reports. Default: none.
    #[serde(default)]
    pub description: Option<String>,
    /// Spacecraft physical properties. Required.
    pub spacecraft: SpacecraftConfig,
    /// Initial state. Required.
    pub initial_state: InitialStateConfig,
    /// Force model. Required.
    pub force_model: ForceModelConfig,
    /// Integrator settings (default: DOP853 with `rel_tol` 1e-10, `abs_tol` 1e-10,
    /// `max_step_s` 60).
    #[serde(default)]
    pub integrator: IntegratorConfig,
    /// Propagation span and output (for `apsis propagate`). Default: none.
    #[serde(default)]
    pub propagate: Option<PropagateConfig>,
    /// Propulsion system (for burns): tank, thruster model, jets, scale factors.
    /// Default: none. See [`crate::propulsion::thruster::PropulsionConfig`].
    #[serde(default)]
    pub propulsion: Option<crate::propulsion::thruster::PropulsionConfig>,
    /// Single burn design (for `apsis target`). Default: none. See
    /// [`crate::schema::target::TargetConfig`].
    #[serde(default)]
    pub target: Option<crate::schema::target::TargetConfig>,
    /// Campaign (for `apsis evaluate`, `apsis optimize`). Default: none. See
    /// [`crate::schema::campaign::CampaignConfig`].
    #[serde(default)]
    pub campaign: Option<crate::schema::campaign::CampaignConfig>,
    /// End-of-life deorbit model (for `apsis eol`, and `evaluate`). Default: none
    /// (the model's defaults). See [`crate::schema::eol::EolConfig`].
    #[serde(default)]
    pub eol: Option<crate::schema::eol::EolConfig>,
    /// Optimizer settings (for `apsis optimize`). Default: none. See
    /// [`crate::schema::optimizer::OptimizerConfig`].
    #[serde(default)]
    pub optimizer: Option<crate::schema::optimizer::OptimizerConfig>,
    /// Monte Carlo settings (for `apsis montecarlo`). Default: none. Kept untyped,
    /// but checked against [`crate::schema::montecarlo::McSettings`] by [`Problem::validate`].
    #[serde(default)]
    pub montecarlo: Option<toml::Value>,
    /// Where the file came from (not part of the schema).
    #[serde(skip)]
    pub source_path: PathBuf,
}

/// Spacecraft properties (paper Table 1).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SpacecraftConfig {
    /// Total (wet) mass at the initial epoch, kg, > 0. Required.
    pub total_mass_kg: f64,
    /// Drag coefficient Cd (dimensionless, >= 0). Required.
    pub cd: f64,
    /// Drag reference area, m^2, >= 0. Required.
    pub drag_area_m2: f64,
    /// Radiation pressure coefficient Cr (dimensionless, >= 0; 1 = absorbing,
    /// 2 = reflecting). Required.
    pub cr: f64,
    /// SRP reference area, m^2, >= 0. Required.
    pub srp_area_m2: f64,
    /// Dry mass, kg. Default: `total_mass_kg` minus the tank's `fuel_mass_kg`; when
    /// given with a `[propulsion]` table the two must agree to 1 g.
    #[serde(default)]
    pub dry_mass_kg: Option<f64>,
    /// CCSDS `OBJECT_NAME` of the spacecraft in written OPMs. Default: the problem's
    /// `name`, else `SPACECRAFT`.
    #[serde(default)]
    pub object_name: Option<String>,
    /// CCSDS `OBJECT_ID` (international designator, e.g. `2008-029A`). Default `UNKNOWN`.
    #[serde(default)]
    pub object_id: Option<String>,
}

impl SpacecraftConfig {
    /// The OPM `(OBJECT_NAME, OBJECT_ID)` of the spacecraft (see the fields).
    pub fn object(&self, problem_name: Option<&str>) -> (String, String) {
        (
            self.object_name
                .clone()
                .or_else(|| problem_name.map(str::to_string))
                .unwrap_or_else(|| "SPACECRAFT".into()),
            self.object_id.clone().unwrap_or_else(|| "UNKNOWN".into()),
        )
    }
}

/// Initial state: Cartesian, Keplerian, apsis altitudes, a CCSDS OPM or a state
/// interpolated from a CCSDS OEM ([`crate::schema::od_input`]). After loading, the state is
/// held here in EME2000 (`position_km`, `velocity_kms`, `frame = "EME2000"`) whatever
/// its source, with its covariance in [`Self::resolved_covariance`].
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct InitialStateConfig {
    /// Epoch: GMAT Gregorian `07 Aug 2022 04:36:09.000` (always UTC) or ISO 8601
    /// `2022-08-07T04:36:09.000` (UTC unless a scale suffix ` TAI`, ` TT` or ` TDB`
    /// is given). Required, except with `opm` (the OPM gives it).
    #[serde(default)]
    pub epoch: String,
    /// Frame of the inline state: `EME2000` (`EarthMJ2000Eq`), `GCRF` (`ICRF`),
    /// `ITRF` (`EarthFixed`) or `TEME` ([`crate::frames::convert`]). Default `EME2000`.
    #[serde(default = "default_frame")]
    pub frame: String,
    /// Cartesian position, km, in `frame`. Default: none (give this with
    /// `velocity_kms`, or one of the other forms).
    #[serde(default, deserialize_with = "position3")]
    pub position_km: Option<[f64; 3]>,
    /// Cartesian velocity, km/s, in `frame`. Default: none.
    #[serde(default, deserialize_with = "velocity3")]
    pub velocity_kms: Option<[f64; 3]>,
    /// CCSDS OPM file (KVN or XML): state, epoch, frame, covariance; its spacecraft
    /// parameters must agree with `[spacecraft]`. Relative to the problem file.
    /// Default: none.
    #[serde(default)]
    pub opm: Option<String>,
    /// What to do with the OPM's maneuvers: `"execute"` (`apsis propagate` flies them,
    /// [`crate::commands::propagate::opm_burns`]; the design commands refuse them) or
    /// `"ignore"` (the state only). Required when the OPM holds maneuvers. (Not
    /// serialised when absent: the Monte Carlo's configuration hash of every problem
    /// without it stays what it was.)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opm_maneuvers: Option<String>,
    /// The OPM maneuvers to execute (not part of the schema: set on loading).
    #[serde(skip)]
    pub resolved_maneuvers: Vec<crate::formats::opm::OpmManeuver>,
    /// CCSDS OEM file: the state is interpolated at `epoch` (Lagrange, degree 7), in
    /// the OEM's frame. Default: none.
    #[serde(default)]
    pub oem: Option<String>,
    /// Covariance of the state (`frame`, `matrix_km_kms`); also the Monte Carlo's
    /// initial-state covariance. Default: none (an OPM's own covariance is used).
    #[serde(default)]
    pub covariance: Option<crate::schema::od_input::StateCovarianceConfig>,
    /// The covariance in EME2000, km and km/s, from `covariance` or the OPM (not part
    /// of the schema: set on loading).
    #[serde(skip)]
    pub resolved_covariance: Option<[[f64; 6]; 6]>,
    /// Where the state came from, in words (not part of the schema).
    #[serde(skip)]
    pub source: Option<String>,
    /// Osculating Keplerian elements (alternative to the Cartesian state). Default: none.
    #[serde(default)]
    pub keplerian: Option<KeplerianConfig>,
    /// Perigee and apogee altitudes (alternative to the Cartesian state). Default: none.
    #[serde(default)]
    pub apsides: Option<ApsidesConfig>,
}

fn default_frame() -> String {
    "EME2000".into()
}

/// Osculating classical elements; angles in degrees.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct KeplerianConfig {
    /// Semi-major axis, km, > 0. Required.
    pub sma_km: f64,
    /// Eccentricity (dimensionless), in [0, 1). Required.
    pub ecc: f64,
    /// Inclination, deg. Required.
    pub inc_deg: f64,
    /// Right ascension of the ascending node, deg. Required.
    pub raan_deg: f64,
    /// Argument of perigee, deg. Required.
    pub argp_deg: f64,
    /// True anomaly, deg. Required.
    pub ta_deg: f64,
}

/// An orbit given by its perigee and apogee altitudes above the equatorial radius.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ApsidesConfig {
    /// Perigee altitude above the equatorial radius (6378.1363 km), km. Required.
    pub perigee_alt_km: f64,
    /// Apogee altitude above the equatorial radius, km, >= the perigee altitude.
    /// Required.
    pub apogee_alt_km: f64,
    /// Inclination, deg. Required.
    pub inc_deg: f64,
    /// RAAN, deg (default 0).
    #[serde(default)]
    pub raan_deg: f64,
    /// Argument of perigee, deg (default 0).
    #[serde(default)]
    pub argp_deg: f64,
    /// True anomaly, deg (default 0: at perigee).
    #[serde(default)]
    pub ta_deg: f64,
    /// Whether the altitudes are mean (Brouwer-Lyddane) rather than osculating (default true).
    #[serde(default = "yes")]
    pub mean: bool,
}

fn yes() -> bool {
    true
}

/// Force model selection.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ForceModelConfig {
    /// Earth gravity field. Required.
    pub gravity: GravityConfig,
    /// Third bodies: any of `"Sun"`, `"Moon"` (default none).
    #[serde(default)]
    pub third_bodies: Vec<String>,
    /// Solar radiation pressure (default off).
    #[serde(default)]
    pub srp: Option<SrpConfig>,
    /// Atmospheric drag (default off).
    #[serde(default)]
    pub drag: Option<DragConfig>,
    /// IERS EOP file (C04 or finals); default the bundled `data/eop/` file.
    /// `"none"` sets UT1-UTC and polar motion to zero.
    #[serde(default)]
    pub eop_file: Option<String>,
    /// Past the end of the EOP table, extend it by a fit to its last three years
    /// (`EopTable::extrapolated`; named in every report) instead of refusing the run
    /// (default false).
    #[serde(default)]
    pub allow_eop_extrapolation: bool,
}

/// Gravity field choice.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GravityConfig {
    /// Coefficient file (`.gfc` or `.cof`); default the bundled EGM96 70x70.
    /// Relative paths resolve against the problem file's folder, then the working directory.
    #[serde(default)]
    pub file: Option<String>,
    /// Degree (0 = point mass), <= 360 and <= the file's. Required.
    pub degree: usize,
    /// Order, <= degree. Required.
    pub order: usize,
}

/// Cannonball SRP.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SrpConfig {
    /// Solar flux at 1 AU, W/m^2 (default 1370.052, the paper's Table 1).
    #[serde(default = "default_flux")]
    pub flux_w_m2: f64,
    /// Conical Earth shadow with penumbra (default true).
    #[serde(default = "yes")]
    pub shadow: bool,
}

fn default_flux() -> f64 {
    1370.052
}

/// Atmosphere model choice.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum AtmosphereChoice {
    /// Jacchia-Roberts (Roberts 1971), as GMAT.
    JacchiaRoberts,
    /// Piecewise exponential (Vallado Table 8-4).
    Exponential,
}

/// Solar flux and geomagnetic source.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum SpaceWeatherChoice {
    /// Constant F10.7, F10.7A and Kp.
    Constant,
    /// CSSI space-weather file.
    Cssi,
}

/// Cannonball drag.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DragConfig {
    /// Atmosphere model, `jacchia-roberts` or `exponential`. Required.
    pub model: AtmosphereChoice,
    /// Flux source, `constant` or `cssi` (default `constant`).
    #[serde(default = "default_weather")]
    pub space_weather: SpaceWeatherChoice,
    /// Constant daily F10.7, sfu (default 150, GMAT).
    #[serde(default = "default_f107")]
    pub f107: f64,
    /// Constant 81-day average F10.7, sfu (default 150, GMAT).
    #[serde(default = "default_f107")]
    pub f107a: f64,
    /// Constant planetary index Kp, in [0, 9] (dimensionless; default 3, GMAT).
    #[serde(default = "default_kp")]
    pub kp: f64,
    /// CSSI file (used when `space_weather = "cssi"`); default the bundled
    /// `data/space_weather/` extract.
    #[serde(default)]
    pub space_weather_file: Option<String>,
    /// Fall back to the constants (with a warning) when the epoch is outside the
    /// CSSI file's coverage (default false: an error).
    #[serde(default)]
    pub allow_constant_fallback: bool,
    /// Kp on monthly-predicted days of a CSV space-weather file, in [0, 9] (default: the
    /// mean 3-hourly Kp of the file's last 365 daily rows).
    #[serde(default)]
    pub monthly_kp: Option<f64>,
}

fn default_weather() -> SpaceWeatherChoice {
    SpaceWeatherChoice::Constant
}
fn default_f107() -> f64 {
    150.0
}
fn default_kp() -> f64 {
    3.0
}

/// Integrator settings.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorConfig {
    /// Relative tolerance (dimensionless), in (0, 1) (default 1e-10).
    #[serde(default = "default_rtol")]
    pub rel_tol: f64,
    /// Absolute tolerance on position (km) and velocity (km/s) components (default 1e-10).
    #[serde(default = "default_atol")]
    pub abs_tol: f64,
    /// Largest step, s, > 0 (default 60).
    #[serde(default = "default_max_step")]
    pub max_step_s: f64,
    /// How coasts are integrated (default Störmer-Cowell; burns always use DOP853).
    #[serde(default)]
    pub coast_method: CoastMethod,
    /// Step of the Störmer-Cowell coasts, s (default 15).
    #[serde(default = "default_coast_step")]
    pub coast_step_s: f64,
}

/// The integrator of coasts (`integrator.coast_method`), defined with the propagator.
use crate::propagate::CoastMethod;

impl Default for IntegratorConfig {
    fn default() -> Self {
        Self {
            rel_tol: default_rtol(),
            abs_tol: default_atol(),
            max_step_s: default_max_step(),
            coast_method: CoastMethod::default(),
            coast_step_s: default_coast_step(),
        }
    }
}

impl IntegratorConfig {
    /// What integrates the coasts and the burns, with the settings, for reports.
    pub fn describe(&self) -> String {
        let dop853 = format!(
            "DOP853 (rel {:e}, abs {:e}, max step {} s)",
            self.rel_tol, self.abs_tol, self.max_step_s
        );
        match self.coast_method {
            CoastMethod::StormerCowell => format!(
                "Störmer-Cowell coasts at a {} s step; {dop853} for the burns and for coasts too short for the multistep start",
                self.coast_step_s
            ),
            CoastMethod::Dop853 => format!("{dop853} for coasts and burns"),
        }
    }
}

// One set of defaults: the propagator's (chosen by the error budget documented there).
fn default_rtol() -> f64 {
    crate::propagate::PropagatorSettings::default().rel_tol
}
fn default_atol() -> f64 {
    crate::propagate::PropagatorSettings::default().abs_tol
}
fn default_coast_step() -> f64 {
    crate::propagate::DEFAULT_COAST_STEP_S
}
fn default_max_step() -> f64 {
    crate::propagate::PropagatorSettings::default().max_step_s
}

/// What `apsis propagate` does.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PropagateConfig {
    /// End epoch (GMAT or ISO form, UTC unless suffixed), after the initial epoch;
    /// give this or `duration_s`. Default: none.
    #[serde(default)]
    pub end_epoch: Option<String>,
    /// Duration, s, > 0; give this or `end_epoch`. Default: none.
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Ephemeris output step, s, > 0, at most [`MAX_EPHEMERIS_SAMPLES`] samples over
    /// the span (default 60).
    #[serde(default = "default_output_step")]
    pub output_step_s: f64,
}

fn default_output_step() -> f64 {
    60.0
}

impl Problem {
    /// Read and validate a problem file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| ApsisError::io(path, e))?;
        let text = utf8_text(path, bytes)?;
        Self::from_str_with_path(&text, path)
    }

    /// Parse and validate problem text; `path` is used in messages and to resolve
    /// relative data paths.
    pub fn from_str_with_path(text: &str, path: &Path) -> Result<Self> {
        let mut problem: Problem = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;
        problem.source_path = path.to_path_buf();
        problem.resolve_initial_state()?;
        problem.validate()?;
        Ok(problem)
    }

    /// Read the initial state from its source (OPM, OEM, a frame other than EME2000)
    /// and hold it in the inline EME2000 form, with its covariance
    /// ([`crate::schema::od_input::resolve`]).
    pub fn resolve_initial_state(&mut self) -> Result<()> {
        let st = &self.initial_state;
        let src = crate::schema::od_input::StateSource {
            problem_file: &self.source_path,
            frame: &st.frame,
            epoch: &st.epoch,
            cartesian: st.position_km.zip(st.velocity_kms),
            elements: st.keplerian.is_some() || st.apsides.is_some(),
            opm: st.opm.as_deref(),
            oem: st.oem.as_deref(),
            covariance: st.covariance.as_ref(),
            eop_file: self.force_model.eop_file.as_deref(),
            opm_maneuvers: st.opm_maneuvers.as_deref(),
        };
        if st.position_km.is_some() != st.velocity_kms.is_some() {
            // Left to validate(), which names the missing half.
            return Ok(());
        }
        let source = &self.source_path;
        let resolved = crate::schema::od_input::resolve(&src, &|p| resolve_data_path(source, p))?;
        if let (Some(sc), Some(f)) = (&resolved.opm_spacecraft, &st.opm) {
            let s = &self.spacecraft;
            crate::schema::od_input::check_opm_spacecraft(
                &self.source_path.display().to_string(),
                f,
                sc,
                [
                    ("spacecraft.total_mass_kg", s.total_mass_kg),
                    ("spacecraft.drag_area_m2", s.drag_area_m2),
                    ("spacecraft.cd", s.cd),
                    ("spacecraft.srp_area_m2", s.srp_area_m2),
                    ("spacecraft.cr", s.cr),
                ],
            )?;
        }
        let st = &mut self.initial_state;
        st.epoch = crate::schema::od_input::format_epoch(resolved.epoch);
        if let Some((r, v)) = resolved.cartesian {
            st.position_km = Some(r);
            st.velocity_kms = Some(v);
            st.frame = "EME2000".into();
        }
        st.resolved_covariance = resolved.covariance;
        st.resolved_maneuvers = resolved.maneuvers;
        st.source = Some(resolved.description);
        Ok(())
    }

    /// Refuse a problem whose OPM maneuvers are to be executed, for the commands that
    /// design and fly their own burns (all but `propagate`): flying both would be
    /// neither the team's plan nor apsis's.
    pub fn refuse_opm_maneuvers(&self) -> Result<()> {
        match self.initial_state.resolved_maneuvers.first() {
            None => Ok(()),
            Some(m) => Err(ApsisError::invalid(
                self.source_path.display().to_string(),
                "initial_state.opm_maneuvers",
                "execute",
                format!(
                    "the OPM's {} maneuver(s) (first at {}) are flown by `apsis propagate` only; \
                     this command designs its own burns: set opm_maneuvers = \"ignore\"",
                    self.initial_state.resolved_maneuvers.len(),
                    crate::time::format_iso_utc(m.epoch_ignition)
                ),
            )),
        }
    }

    /// Range checks that serde cannot express.
    pub fn validate(&self) -> Result<()> {
        let ctx = self.source_path.display().to_string();
        self.check_sizes(&ctx)?;
        self.validate_spacecraft(&ctx)?;
        self.validate_state_form(&ctx)?;
        self.validate_state_vectors(&ctx)?;
        self.validate_state_elements(&ctx)?;
        self.validate_force_model(&ctx)?;
        self.validate_propulsion(&ctx)?;
        if let Some(t) = &self.target {
            t.plan(&ctx)?;
        }
        if let Some(c) = &self.campaign {
            c.validate(&ctx)?;
        }
        if let Some(e) = &self.eol {
            e.validate(&ctx)?;
        }
        if let Some(o) = &self.optimizer {
            o.validate(&ctx)?;
        }
        self.validate_integrator(&ctx)?;
        let st = &self.initial_state;
        let t0 = crate::time::parse_epoch(&st.epoch)?;
        if let Some(p) = &self.propagate {
            self.validate_propagate(&ctx, p, t0)?;
        }
        if let Some(t) = &self.target {
            // The targeter propagates forward from the initial state to the burn.
            let burn = crate::time::parse_epoch(&t.burn_epoch)?;
            if burn < t0 {
                return Err(ApsisError::invalid(
                    &ctx,
                    "target.burn_epoch",
                    &t.burn_epoch,
                    format!("precedes initial_state.epoch {}", st.epoch),
                ));
            }
        }
        if let Some(m) = &self.montecarlo {
            let burns = self.campaign.as_ref().map(|c| c.burns.len());
            validate_montecarlo(&ctx, m, burns)?;
        }
        Ok(())
    }

    /// The `[spacecraft]` table: mass, drag and SRP coefficients and areas in their
    /// plausible ranges.
    fn validate_spacecraft(&self, ctx: &str) -> Result<()> {
        let sc = &self.spacecraft;
        limits::MASS_KG.check(ctx, "spacecraft.total_mass_kg", sc.total_mass_kg)?;
        limits::CD.check(ctx, "spacecraft.cd", sc.cd)?;
        limits::AREA_M2.check(ctx, "spacecraft.drag_area_m2", sc.drag_area_m2)?;
        limits::CR.check(ctx, "spacecraft.cr", sc.cr)?;
        limits::AREA_M2.check(ctx, "spacecraft.srp_area_m2", sc.srp_area_m2)?;
        Ok(())
    }

    /// The `[initial_state]` table's frame (EME2000 once loaded), its epoch, and exactly
    /// one state form, a position going with a velocity.
    fn validate_state_form(&self, ctx: &str) -> Result<()> {
        let st = &self.initial_state;
        if crate::frames::convert::StateFrame::parse(&st.frame)
            != Some(crate::frames::convert::StateFrame::Eme2000)
        {
            // Problem::resolve_initial_state converts every other frame on loading.
            return Err(ApsisError::invalid(
                ctx,
                "initial_state.frame",
                &st.frame,
                "the state must be converted to EME2000 (Problem::resolve_initial_state) first",
            ));
        }
        crate::time::parse_epoch(&st.epoch)
            .map_err(|e| ApsisError::invalid(ctx, "initial_state.epoch", &st.epoch, e.reason()))?;
        let forms = st.position_km.is_some() as u8
            + st.keplerian.is_some() as u8
            + st.apsides.is_some() as u8;
        if forms != 1 {
            return Err(ApsisError::invalid(
                ctx,
                "initial_state",
                format!("{forms} state forms"),
                "give exactly one of position_km + velocity_kms, [initial_state.keplerian] or [initial_state.apsides]",
            ));
        }
        if st.position_km.is_some() != st.velocity_kms.is_some() {
            return Err(ApsisError::invalid(
                ctx,
                "initial_state.velocity_kms",
                "missing",
                "position_km and velocity_kms go together",
            ));
        }
        Ok(())
    }

    /// The Cartesian state's components finite and its vectors' lengths plausible (the
    /// length carries the unit).
    fn validate_state_vectors(&self, ctx: &str) -> Result<()> {
        let st = &self.initial_state;
        for (name, v, length) in [
            (
                "initial_state.position_km",
                st.position_km,
                limits::RADIUS_KM,
            ),
            (
                "initial_state.velocity_kms",
                st.velocity_kms,
                limits::SPEED_KMS,
            ),
        ] {
            if let Some(v) = v {
                for (i, x) in v.iter().enumerate() {
                    finite(ctx, &format!("{name}[{i}]"), *x)?;
                }
                // The vector's length carries the unit: a position in metres is a
                // thousand Earth radii.
                let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
                length.check(ctx, &format!("{name} (its length)"), norm)?;
            }
        }
        Ok(())
    }

    /// The Keplerian or apsides state form: sizes, eccentricity and angles in range, the
    /// apogee not below the perigee.
    fn validate_state_elements(&self, ctx: &str) -> Result<()> {
        let st = &self.initial_state;
        if let Some(k) = &st.keplerian {
            let key = |n: &str| format!("initial_state.keplerian.{n}");
            limits::RADIUS_KM.check(ctx, &key("sma_km"), k.sma_km)?;
            limits::ECC.check(ctx, &key("ecc"), k.ecc)?;
            check_angles(
                ctx,
                "initial_state.keplerian",
                k.inc_deg,
                [k.raan_deg, k.argp_deg, k.ta_deg],
            )?;
        }
        if let Some(a) = &st.apsides {
            let key = |n: &str| format!("initial_state.apsides.{n}");
            limits::ALTITUDE_KM.check(ctx, &key("perigee_alt_km"), a.perigee_alt_km)?;
            limits::ALTITUDE_KM.check(ctx, &key("apogee_alt_km"), a.apogee_alt_km)?;
            check_angles(
                ctx,
                "initial_state.apsides",
                a.inc_deg,
                [a.raan_deg, a.argp_deg, a.ta_deg],
            )?;
            if a.apogee_alt_km < a.perigee_alt_km {
                return Err(ApsisError::invalid(
                    ctx,
                    "initial_state.apsides.apogee_alt_km",
                    a.apogee_alt_km,
                    format!("below the perigee altitude {}", a.perigee_alt_km),
                ));
            }
        }
        Ok(())
    }

    /// The `[force_model]` table: the gravity field's degree and order, each third body
    /// known and listed once, the SRP flux and the drag's space weather in range.
    fn validate_force_model(&self, ctx: &str) -> Result<()> {
        let g = &self.force_model.gravity;
        limits::GRAVITY_DEGREE.check(ctx, "force_model.gravity.degree", g.degree as f64)?;
        if g.order > g.degree {
            return Err(ApsisError::invalid(
                ctx,
                "force_model.gravity.order",
                g.order,
                format!("must not exceed force_model.gravity.degree = {}", g.degree),
            ));
        }
        for (i, b) in self.force_model.third_bodies.iter().enumerate() {
            // A body listed twice would have its attraction added twice.
            if self.force_model.third_bodies[..i].contains(b) {
                return Err(ApsisError::invalid(
                    ctx,
                    "force_model.third_bodies",
                    b,
                    "listed twice",
                ));
            }
            if b != "Sun" && b != "Moon" {
                return Err(ApsisError::invalid(
                    ctx,
                    "force_model.third_bodies",
                    b,
                    "known bodies are \"Sun\" and \"Moon\"",
                ));
            }
        }
        if let Some(s) = &self.force_model.srp {
            limits::SOLAR_FLUX_W_M2.check(ctx, "force_model.srp.flux_w_m2", s.flux_w_m2)?;
        }
        if let Some(d) = &self.force_model.drag {
            limits::F107_SFU.check(ctx, "force_model.drag.f107", d.f107)?;
            limits::F107_SFU.check(ctx, "force_model.drag.f107a", d.f107a)?;
            limits::KP.check(ctx, "force_model.drag.kp", d.kp)?;
        }
        Ok(())
    }

    /// The `[integrator]` table's tolerances and step limits.
    fn validate_integrator(&self, ctx: &str) -> Result<()> {
        let i = &self.integrator;
        limits::REL_TOL.check(ctx, "integrator.rel_tol", i.rel_tol)?;
        limits::ABS_TOL.check(ctx, "integrator.abs_tol", i.abs_tol)?;
        limits::MAX_STEP_S.check(ctx, "integrator.max_step_s", i.max_step_s)?;
        limits::COAST_STEP_S.check(ctx, "integrator.coast_step_s", i.coast_step_s)?;
        Ok(())
    }

    fn validate_propagate(&self, ctx: &str, p: &PropagateConfig, t0: Epoch) -> Result<()> {
        let span_s = match (&p.end_epoch, p.duration_s) {
            (Some(_), Some(_)) | (None, None) => {
                return Err(ApsisError::invalid(
                    ctx,
                    "propagate",
                    "end_epoch/duration_s",
                    "give exactly one of end_epoch and duration_s",
                ))
            }
            (Some(e), None) => {
                let end = crate::time::parse_epoch(e).map_err(|err| {
                    ApsisError::invalid(ctx, "propagate.end_epoch", e, err.reason())
                })?;
                if end <= t0 {
                    return Err(ApsisError::invalid(
                        ctx,
                        "propagate.end_epoch",
                        e,
                        format!(
                            "must follow initial_state.epoch {}",
                            self.initial_state.epoch
                        ),
                    ));
                }
                (end - t0).to_seconds()
            }
            (None, Some(d)) => {
                limits::SPAN_S.check(ctx, "propagate.duration_s", d)?;
                d
            }
        };
        limits::SPAN_S.check(ctx, "propagate.output_step_s", p.output_step_s)?;
        // The ephemeris is held in memory: a microsecond step over a day would ask
        // for gigabytes instead of failing cleanly.
        let samples = span_s / p.output_step_s;
        if samples > MAX_EPHEMERIS_SAMPLES {
            return Err(ApsisError::invalid(
                ctx,
                "propagate.output_step_s",
                p.output_step_s,
                format!(
                    "gives {samples:.3e} ephemeris samples over {span_s} s; at most \
                     {MAX_EPHEMERIS_SAMPLES:e} are allowed"
                ),
            ));
        }
        Ok(())
    }

    fn validate_propulsion(&self, ctx: &str) -> Result<()> {
        let sc = &self.spacecraft;
        if let Some(d) = sc.dry_mass_kg {
            limits::MASS_KG.check(ctx, "spacecraft.dry_mass_kg", d)?;
            if d >= sc.total_mass_kg {
                return Err(ApsisError::invalid(
                    ctx,
                    "spacecraft.dry_mass_kg",
                    d,
                    format!("must be below total_mass_kg = {}", sc.total_mass_kg),
                ));
            }
        }
        let Some(p) = &self.propulsion else {
            return Ok(());
        };
        p.validate().map_err(|e| match e {
            ApsisError::InvalidInput {
                context,
                field,
                value,
                reason,
            } => {
                // The tank and thruster validators name their own fields; put them
                // back under the sub-table they come from.
                let table = match context.as_str() {
                    "propulsion tank" => "propulsion.tank",
                    "propulsion thruster" => "propulsion.thruster",
                    _ => "propulsion",
                };
                ApsisError::invalid(ctx, format!("{table}.{field}"), value, reason)
            }
            // The thruster gives no usable thrust at the initial tank state.
            other => ApsisError::invalid(
                ctx,
                "propulsion.thruster",
                "at the initial tank state",
                other.to_string(),
            ),
        })?;
        let fuel = p.tank.fuel_mass_kg;
        if fuel >= sc.total_mass_kg {
            return Err(ApsisError::invalid(
                ctx,
                "propulsion.tank.fuel_mass_kg",
                fuel,
                format!(
                    "must be below spacecraft.total_mass_kg = {}",
                    sc.total_mass_kg
                ),
            ));
        }
        if let Some(d) = sc.dry_mass_kg {
            // The propagator takes the fuel as total minus dry mass; the tank's
            // pressure law needs that to be the tank's fuel.
            if (sc.total_mass_kg - d - fuel).abs() > 1e-3 {
                return Err(ApsisError::invalid(
                    ctx,
                    "spacecraft.dry_mass_kg",
                    d,
                    format!(
                        "total_mass_kg - dry_mass_kg = {} kg differs from propulsion.tank.fuel_mass_kg = {fuel} kg",
                        sc.total_mass_kg - d
                    ),
                ));
            }
        }
        self.check_burns_fit_tank(ctx, p)?;
        Ok(())
    }

    /// Refuse, before anything else, sizes no user means (issue 28 item 5): a
    /// description that every report would copy, a campaign that would run for hours.
    fn check_sizes(&self, ctx: &str) -> Result<()> {
        if let Some(d) = &self.description {
            if d.chars().count() > MAX_DESCRIPTION_CHARS {
                return Err(ApsisError::invalid(
                    ctx,
                    "description",
                    format!("{} characters", d.chars().count()),
                    format!("at most {MAX_DESCRIPTION_CHARS} characters: it is echoed in every report; put long notes in a comment or a file beside the problem"),
                ));
            }
        }
        if let Some(c) = &self.campaign {
            if c.burns.len() > MAX_CAMPAIGN_BURNS {
                return Err(ApsisError::invalid(
                    ctx,
                    "campaign.burns",
                    format!("{} burns", c.burns.len()),
                    format!("at most {MAX_CAMPAIGN_BURNS}: each is designed and flown in turn (a Table 2 burn takes about a second)"),
                ));
            }
        }
        Ok(())
    }

    /// Refuse fixed-duration campaign burns that fire longer, together, than the tank
    /// can supply from full: the error names the burn's `duration_s` (not the negative
    /// fuel the propagation would meet) and how long the fuel lasts.
    fn check_burns_fit_tank(
        &self,
        ctx: &str,
        p: &crate::propulsion::thruster::PropulsionConfig,
    ) -> Result<()> {
        use crate::propulsion::burn::simulate_burn;
        let Some(c) = &self.campaign else {
            return Ok(());
        };
        let system = crate::propulsion::thruster::PropulsionSystem::new(p)?;
        let total_kg = self.spacecraft.total_mass_kg;
        let dry_kg = total_kg - p.tank.fuel_mass_kg;
        let fires = |s: f64| simulate_burn(&system, total_kg, dry_kg, s).is_ok();
        let mut fired_s = 0.0;
        for (i, b) in c.burns.iter().enumerate() {
            let Some(d) = b.duration_s else { continue };
            fired_s += d;
            if fires(fired_s) {
                continue;
            }
            // Bisect for the firing time the fuel supplies, to 0.1 %.
            let (mut lo, mut hi) = (0.0, fired_s);
            while hi - lo > 1e-3 * hi {
                let mid = 0.5 * (lo + hi);
                if fires(mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            // A tank that lasts under a second is the thruster's mass flow, not the
            // burn's duration (issue 28 item 6: `isp_s = 1e-308` was blamed on
            // `campaign.burns[0].duration_s`).
            let full = system.performance(p.tank.fuel_mass_kg)?;
            let lasts_s = p.tank.fuel_mass_kg / full.mass_flow_kg_s;
            if lasts_s.is_nan() || lasts_s < 1.0 {
                return Err(ApsisError::invalid(
                    ctx,
                    "propulsion.thruster (isp_s, isp_coefficients or isp_table_s)",
                    format!("Isp {} s", full.isp_s),
                    format!(
                        "gives a mass flow of {} kg/s at {} N, so propulsion.tank.fuel_mass_kg = {} kg lasts {lasts_s:.3} s of firing; hydrazine thrusters give 200-240 s",
                        full.mass_flow_kg_s, full.thrust_n, p.tank.fuel_mass_kg
                    ),
                ));
            }
            return Err(ApsisError::invalid(
                ctx,
                format!("campaign.burns[{i}].duration_s"),
                d,
                format!(
                    "the fixed-duration burns up to this one fire {fired_s} s, but \
                     propulsion.tank.fuel_mass_kg = {} kg lasts about {lo:.1} s of firing",
                    p.tank.fuel_mass_kg
                ),
            ));
        }
        self.check_goals_fit_tank(ctx, &system, c)
    }

    /// Refuse a campaign whose altitude goals need, by the impulsive (vis-viva)
    /// estimate from the goals before them, more than twice the tank's fuel: such a
    /// goal (an apogee of 563000 km for 563 km) cannot be met, and the targeter would
    /// otherwise fail on derived quantities the user never wrote. The factor 2 leaves
    /// room for what the estimate ignores (fixed-duration burns, finite-burn losses).
    fn check_goals_fit_tank(
        &self,
        ctx: &str,
        system: &crate::propulsion::thruster::PropulsionSystem,
        c: &crate::schema::campaign::CampaignConfig,
    ) -> Result<()> {
        use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
        use crate::orbit_measure::Apsis;
        use crate::schema::campaign::controlled_apsis;
        let Some((mut rp_km, mut ra_km)) = self.initial_apsides_km() else {
            return Ok(());
        };
        let fuel_kg = system.initial_fuel_kg();
        let c_m_s = system.performance(fuel_kg)?.exhaust_velocity_m_s();
        let mut mass_kg = self.spacecraft.total_mass_kg;
        for (i, b) in c.burns.iter().enumerate() {
            let Some(goal_km) = b.controlled_goal_km() else {
                continue;
            };
            let controlled = controlled_apsis(b.burn_type);
            let (r_burn, r_old) = match controlled {
                Apsis::Perigee => (ra_km, rp_km),
                Apsis::Apogee => (rp_km, ra_km),
            };
            let r_new = R_EARTH_KM + goal_km;
            // Vis-viva speed at the burn point before and after.
            let speed = |r_far: f64| {
                let a = 0.5 * (r_burn + r_far);
                (MU_EARTH_KM3S2 * (2.0 / r_burn - 1.0 / a)).max(0.0).sqrt()
            };
            let dv_m_s = (speed(r_new) - speed(r_old)).abs() * 1e3;
            mass_kg *= (-dv_m_s / c_m_s).exp();
            let used_kg = self.spacecraft.total_mass_kg - mass_kg;
            if used_kg > 2.0 * fuel_kg {
                let key = match controlled {
                    Apsis::Perigee => "perigee_alt_km",
                    Apsis::Apogee => "apogee_alt_km",
                };
                return Err(ApsisError::invalid(
                    ctx,
                    format!("campaign.burns[{i}].{key}"),
                    goal_km,
                    format!(
                        "unreachable: the goals up to this one need about {used_kg:.0} kg of \
                         fuel (impulsive estimate, {dv_m_s:.0} m/s for this burn), and \
                         propulsion.tank.fuel_mass_kg = {fuel_kg} kg"
                    ),
                ));
            }
            match controlled {
                Apsis::Perigee => rp_km = r_new,
                Apsis::Apogee => ra_km = r_new,
            }
            if rp_km > ra_km {
                std::mem::swap(&mut rp_km, &mut ra_km);
            }
        }
        Ok(())
    }

    /// Perigee and apogee radii of the initial state, km (osculating two-body, or the
    /// given mean apsides), when they can be formed.
    fn initial_apsides_km(&self) -> Option<(f64, f64)> {
        use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
        let st = &self.initial_state;
        let (sma_km, ecc) = if let Some(a) = &st.apsides {
            return Some((R_EARTH_KM + a.perigee_alt_km, R_EARTH_KM + a.apogee_alt_km));
        } else if let Some(k) = &st.keplerian {
            (k.sma_km, k.ecc)
        } else {
            let (r, v) = (st.position_km?, st.velocity_kms?);
            let k = crate::elements::kepler::KeplerianElements::from_cartesian(
                &nalgebra::Vector3::from(r),
                &nalgebra::Vector3::from(v),
                MU_EARTH_KM3S2,
            )
            .ok()?;
            (k.sma_km, k.ecc)
        };
        (ecc < 1.0 && sma_km > 0.0).then(|| (sma_km * (1.0 - ecc), sma_km * (1.0 + ecc)))
    }

    /// Dry mass, kg: `spacecraft.dry_mass_kg`, or the total mass minus the tank's
    /// fuel. Errors without either.
    pub fn dry_mass_kg(&self) -> Result<f64> {
        let ctx = self.source_path.display().to_string();
        match (self.spacecraft.dry_mass_kg, &self.propulsion) {
            (Some(d), _) => Ok(d),
            (None, Some(p)) => Ok(self.spacecraft.total_mass_kg - p.tank.fuel_mass_kg),
            (None, None) => Err(ApsisError::invalid(
                ctx,
                "spacecraft.dry_mass_kg",
                "missing",
                "give spacecraft.dry_mass_kg or a [propulsion] table with the tank's fuel",
            )),
        }
    }

    /// Resolve a data path given in the problem file: absolute paths as they are,
    /// relative ones against the problem file's folder first, then the working
    /// directory, then the crate's own folder (so bundled `data/` is always found).
    pub fn resolve_path(&self, p: &str) -> PathBuf {
        resolve_data_path(&self.source_path, p)
    }
}

/// Inclination in [0, 180] deg, the other angles within a turn either way: an angle
/// of 1e308 deg is finite but has no digits left after reduction.
fn check_angles(ctx: &str, table: &str, inc_deg: f64, [raan, argp, ta]: [f64; 3]) -> Result<()> {
    limits::INCLINATION_DEG.check(ctx, &format!("{table}.inc_deg"), inc_deg)?;
    for (n, x) in [("raan_deg", raan), ("argp_deg", argp), ("ta_deg", ta)] {
        limits::ANGLE_DEG.check(ctx, &format!("{table}.{n}"), x)?;
    }
    Ok(())
}

/// Exactly three numbers for `key`: serde's fixed-size arrays would silently drop a
/// fourth.
fn exact3<'de, D: serde::Deserializer<'de>>(
    d: D,
    key: &str,
) -> std::result::Result<Option<[f64; 3]>, D::Error> {
    let v: Option<Vec<f64>> = Option::deserialize(d)?;
    v.map(|v| {
        <[f64; 3]>::try_from(v.as_slice()).map_err(|_| {
            serde::de::Error::custom(format!(
                "`{key}` must be an array of exactly 3 numbers [x, y, z], found {}",
                v.len()
            ))
        })
    })
    .transpose()
}

fn position3<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Option<[f64; 3]>, D::Error> {
    exact3(d, "initial_state.position_km")
}

fn velocity3<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Option<[f64; 3]>, D::Error> {
    exact3(d, "initial_state.velocity_kms")
}

/// Largest number of ephemeris samples `apsis propagate` will write (a million: 1.9
/// years at the default 60 s step, 11.6 days at 1 s; about 300 MB of OEM and CSV).
/// At 10 million a 1 ms step over an hour wrote 1.1 GB (issue 28 item 5).
pub const MAX_EPHEMERIS_SAMPLES: f64 = 1e6;

/// Longest `description`, characters (it is copied into every report).
pub const MAX_DESCRIPTION_CHARS: usize = 10_000;

/// Most `[[campaign.burns]]`.
pub const MAX_CAMPAIGN_BURNS: usize = 1000;

/// Keys only the campaign study's `[montecarlo]` table has
/// ([`crate::schema::montecarlo_campaign::CampaignMcSettings`], `apsis montecarlo --campaign`).
const CAMPAIGN_MC_KEYS: [&str; 5] = [
    "thrust_scale",
    "calibration",
    "eol",
    "orbit_tolerance_km",
    "integrator",
];

/// Check the `[montecarlo]` table (kept untyped in [`Problem`] because two studies
/// read it): unknown keys and ranges, and, for the single-burn study, a symmetric
/// positive-definite covariance. A table with a campaign-only key is checked as
/// the campaign study's ([`crate::schema::montecarlo_campaign::CampaignMcSettings`]), any other
/// as the single-burn study's ([`crate::schema::montecarlo::McSettings`] plus its
/// `[montecarlo.flow]`); a table with only the keys both share may be either.
fn validate_montecarlo(
    ctx: &str,
    value: &toml::Value,
    campaign_burns: Option<usize>,
) -> Result<()> {
    let is_campaign = value
        .as_table()
        .is_some_and(|t| CAMPAIGN_MC_KEYS.iter().any(|k| t.contains_key(*k)));
    if is_campaign {
        return validate_campaign_montecarlo(ctx, value, campaign_burns);
    }
    let single = validate_single_burn_montecarlo(ctx, value);
    if single.is_err() && validate_campaign_montecarlo(ctx, value, campaign_burns).is_ok() {
        return Ok(());
    }
    single
}

fn validate_single_burn_montecarlo(ctx: &str, value: &toml::Value) -> Result<()> {
    crate::schema::montecarlo::parse_montecarlo_table(ctx, value).map(|_| ())
}

fn validate_campaign_montecarlo(
    ctx: &str,
    value: &toml::Value,
    campaign_burns: Option<usize>,
) -> Result<()> {
    let settings: crate::schema::montecarlo_campaign::CampaignMcSettings =
        value.clone().try_into().map_err(|e: toml::de::Error| {
            ApsisError::invalid(ctx, "montecarlo", "(table)", e.to_string())
        })?;
    // The calibration burns are numbered within the campaign; without one, only
    // the other ranges can be checked (the campaign study refuses such a file).
    settings
        .validate(campaign_burns.unwrap_or(usize::MAX))
        .map_err(|e| crate::schema::montecarlo::rename_settings_error(ctx, e))?;
    Ok(())
}

/// The `[propulsion]` table of a problem, typed.
pub fn propulsion_config(
    problem: &Problem,
) -> Result<crate::propulsion::thruster::PropulsionConfig> {
    let ctx = problem.source_path.display().to_string();
    let config = problem.propulsion.clone().ok_or_else(|| {
        ApsisError::invalid(
            &ctx,
            "propulsion",
            "missing",
            "a campaign needs a [propulsion] table",
        )
    })?;
    config.validate()?;
    Ok(config)
}

/// Turn a TOML error into one that names the file, line and key.
pub fn toml_error(path: &Path, text: &str, e: &toml::de::Error) -> ApsisError {
    let line = e
        .span()
        .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
        .unwrap_or(0);
    // The key path of a value the schema refused (issue 28 item 6: "expected usize"
    // named neither `force_model.gravity.degree` nor its range).
    let key = e
        .span()
        .filter(|s| s.start < text.len() && e.message().starts_with("invalid"))
        .and_then(|s| key_path_at(text, s.start));
    let key_note = key
        .as_deref()
        .map(|k| {
            let range = key_range(k)
                .map(|r| format!(", allowed {r}"))
                .unwrap_or_default();
            format!("`{k}`{range}: ")
        })
        .unwrap_or_default();
    // A type error ("invalid type: floating point `NaN`, expected usize") does not
    // say which key: quote the line, which does.
    let quoted = match text.lines().nth(line.wrapping_sub(1)).map(str::trim) {
        Some(l) if !l.is_empty() && !e.message().contains(l) => {
            let l: String = l.chars().take(120).collect();
            format!(" (at `{l}`)")
        }
        _ => String::new(),
    };
    // Numbers at a readable precision: 1e308 is not spelt out in 309 digits.
    ApsisError::parse(
        path,
        line,
        crate::error::readable(&format!("{key_note}{}{quoted}", e.message())),
    )
}

/// A text file's bytes as UTF-8, or an error giving the line and byte offset of the
/// first invalid byte (issue 28 item 6: "stream did not contain valid UTF-8" said
/// neither).
pub fn utf8_text(path: &Path, bytes: Vec<u8>) -> Result<String> {
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let line = bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        let column = at - bytes[..at].iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1) + 1;
        ApsisError::parse(
            path,
            line,
            format!(
                "not UTF-8: byte 0x{:02x} at byte offset {at} (line {line}, column {column}); save the file as UTF-8",
                bytes[at]
            ),
        )
    })
}

/// The documented range of a key whose value failed to deserialise, where the
/// schema's type alone does not say it.
fn key_range(key: &str) -> Option<String> {
    let last = key.rsplit('.').next()?;
    let last = last.split('[').next()?;
    match last {
        "degree" | "order" => Some(limits::GRAVITY_DEGREE.describe()),
        "jets_firing" => Some("an integer >= 1".into()),
        "trials" => Some("an integer >= 1".into()),
        "duration_s" => Some("a finite number of seconds > 0".into()),
        _ => None,
    }
}

/// The dotted key path (`force_model.gravity.degree`, `campaign.burns[2].duration_s`,
/// `initial_state.velocity_kms[2]`) of the value that starts at byte `pos` of a TOML
/// document: the last table header before it (an array-of-tables header counted to
/// its index), then the keys, inline tables and array positions of its own line. A
/// small scan, not a parser: strings and comments are skipped; None when unsure.
pub fn key_path_at(text: &str, pos: usize) -> Option<String> {
    let line_start = text[..pos].rfind('\n').map_or(0, |i| i + 1);
    let mut header = String::new();
    let mut counts: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    for l in text[..line_start].lines() {
        let t = l.trim();
        if let Some(name) = t.strip_prefix("[[").and_then(|r| r.split("]]").next()) {
            let name = name.trim().to_string();
            let n = counts.entry(name.clone()).or_insert(0);
            header = format!("{name}[{n}]");
            *n += 1;
        } else if let Some(name) = t.strip_prefix('[').and_then(|r| r.split(']').next()) {
            header = name.trim().to_string();
        }
    }
    enum Part {
        Key(String),
        Array(String, usize),
    }
    let mut stack: Vec<Part> = Vec::new();
    let mut word = String::new();
    let mut key: Option<String> = None;
    let mut chars = text[line_start..pos].chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' | '\'' => {
                for d in chars.by_ref() {
                    if d == c {
                        break;
                    }
                }
            }
            '#' => return None,
            '=' => {
                key = Some(std::mem::take(&mut word));
            }
            '{' => stack.push(Part::Key(key.take()?)),
            '[' => stack.push(Part::Array(key.take().unwrap_or_default(), 0)),
            '}' | ']' => {
                stack.pop();
            }
            ',' => {
                if let Some(Part::Array(_, n)) = stack.last_mut() {
                    *n += 1;
                }
                word.clear();
            }
            c if c.is_alphanumeric() || c == '_' || c == '-' || c == '.' => word.push(c),
            _ => {
                if !word.is_empty() && !c.is_whitespace() {
                    word.clear();
                }
            }
        }
    }
    let mut parts: Vec<String> = Vec::new();
    if !header.is_empty() {
        parts.push(header);
    }
    for p in &stack {
        match p {
            Part::Key(k) => parts.push(k.clone()),
            Part::Array(k, n) if k.is_empty() => {
                let last = parts.pop()?;
                parts.push(format!("{last}[{n}]"));
            }
            Part::Array(k, n) => parts.push(format!("{k}[{n}]")),
        }
    }
    if !matches!(stack.last(), Some(Part::Array(..))) {
        parts.push(key?);
    }
    let path = parts.join(".");
    (!path.is_empty()).then_some(path)
}
