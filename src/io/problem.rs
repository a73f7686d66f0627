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
    /// Integrator settings (default: DOP853 with `rel_tol` 1e-11, `abs_tol` 1e-9,
    /// `max_step_s` 300).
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
    /// [`crate::target::config::TargetConfig`].
    #[serde(default)]
    pub target: Option<crate::target::config::TargetConfig>,
    /// Campaign (for `apsis evaluate`, `apsis optimize`). Default: none. See
    /// [`crate::campaign::config::CampaignConfig`].
    #[serde(default)]
    pub campaign: Option<crate::campaign::config::CampaignConfig>,
    /// End-of-life deorbit model (for `apsis eol`, and `evaluate`). Default: none
    /// (the model's defaults). See [`crate::eol::EolConfig`].
    #[serde(default)]
    pub eol: Option<crate::eol::EolConfig>,
    /// Optimizer settings (for `apsis optimize`). Default: none. See
    /// [`crate::optimize::config::OptimizerConfig`].
    #[serde(default)]
    pub optimizer: Option<crate::optimize::config::OptimizerConfig>,
    /// Monte Carlo settings (for `apsis montecarlo`). Default: none. Kept untyped,
    /// but checked against [`crate::mc::settings::McSettings`] by [`Problem::validate`].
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
}

/// Initial state: Cartesian, Keplerian, or apsis altitudes.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct InitialStateConfig {
    /// Epoch: GMAT Gregorian `07 Aug 2022 04:36:09.000` (always UTC) or ISO 8601
    /// `2022-08-07T04:36:09.000` (UTC unless a scale suffix ` TAI`, ` TT` or ` TDB`
    /// is given). Required.
    pub epoch: String,
    /// Frame of the state; only `EME2000` (or its GMAT name `EarthMJ2000Eq`) is
    /// accepted. Default `EME2000`.
    #[serde(default = "default_frame")]
    pub frame: String,
    /// Cartesian position, km, EME2000. Default: none (give this with
    /// `velocity_kms`, or one of the element tables).
    #[serde(default)]
    pub position_km: Option<[f64; 3]>,
    /// Cartesian velocity, km/s, EME2000. Default: none.
    #[serde(default)]
    pub velocity_kms: Option<[f64; 3]>,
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
    /// Relative tolerance (dimensionless), in (0, 1) (default 1e-11).
    #[serde(default = "default_rtol")]
    pub rel_tol: f64,
    /// Absolute tolerance on position (km) and velocity (km/s) components (default 1e-9).
    #[serde(default = "default_atol")]
    pub abs_tol: f64,
    /// Largest step, s, > 0 (default 300).
    #[serde(default = "default_max_step")]
    pub max_step_s: f64,
}

impl Default for IntegratorConfig {
    fn default() -> Self {
        Self {
            rel_tol: default_rtol(),
            abs_tol: default_atol(),
            max_step_s: default_max_step(),
        }
    }
}

fn default_rtol() -> f64 {
    1e-11
}
fn default_atol() -> f64 {
    1e-9
}
fn default_max_step() -> f64 {
    300.0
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
        let text = std::fs::read_to_string(path).map_err(|e| ApsisError::io(path, e))?;
        Self::from_str_with_path(&text, path)
    }

    /// Parse and validate problem text; `path` is used in messages and to resolve
    /// relative data paths.
    pub fn from_str_with_path(text: &str, path: &Path) -> Result<Self> {
        let mut problem: Problem = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;
        problem.source_path = path.to_path_buf();
        problem.validate()?;
        Ok(problem)
    }

    /// Range checks that serde cannot express.
    pub fn validate(&self) -> Result<()> {
        let ctx = self.source_path.display().to_string();
        let sc = &self.spacecraft;
        positive(&ctx, "spacecraft.total_mass_kg", sc.total_mass_kg)?;
        non_negative(&ctx, "spacecraft.cd", sc.cd)?;
        non_negative(&ctx, "spacecraft.drag_area_m2", sc.drag_area_m2)?;
        non_negative(&ctx, "spacecraft.cr", sc.cr)?;
        non_negative(&ctx, "spacecraft.srp_area_m2", sc.srp_area_m2)?;
        let st = &self.initial_state;
        if st.frame != "EME2000" && st.frame != "EarthMJ2000Eq" {
            return Err(ApsisError::invalid(
                &ctx,
                "initial_state.frame",
                &st.frame,
                "only EME2000 (EarthMJ2000Eq) is supported",
            ));
        }
        crate::time::parse_epoch(&st.epoch)
            .map_err(|e| ApsisError::invalid(&ctx, "initial_state.epoch", &st.epoch, e.reason()))?;
        let forms = st.position_km.is_some() as u8
            + st.keplerian.is_some() as u8
            + st.apsides.is_some() as u8;
        if forms != 1 {
            return Err(ApsisError::invalid(
                &ctx,
                "initial_state",
                format!("{forms} state forms"),
                "give exactly one of position_km + velocity_kms, [initial_state.keplerian] or [initial_state.apsides]",
            ));
        }
        if st.position_km.is_some() != st.velocity_kms.is_some() {
            return Err(ApsisError::invalid(
                &ctx,
                "initial_state.velocity_kms",
                "missing",
                "position_km and velocity_kms go together",
            ));
        }
        for (name, v) in [
            ("initial_state.position_km", st.position_km),
            ("initial_state.velocity_kms", st.velocity_kms),
        ] {
            if let Some(v) = v {
                for (i, x) in v.iter().enumerate() {
                    finite(&ctx, &format!("{name}[{i}]"), *x)?;
                }
                // Finite components can still overflow the norm (1e308 km): every
                // element conversion needs |r| and |v|.
                let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
                if !(norm.is_finite() && norm > 0.0) {
                    return Err(ApsisError::invalid(
                        &ctx,
                        name,
                        format!("[{:e}, {:e}, {:e}]", v[0], v[1], v[2]),
                        "its length must be finite and non-zero",
                    ));
                }
            }
        }
        if let Some(k) = &st.keplerian {
            positive(&ctx, "initial_state.keplerian.sma_km", k.sma_km)?;
            if !(0.0..1.0).contains(&k.ecc) {
                return Err(ApsisError::invalid(
                    &ctx,
                    "initial_state.keplerian.ecc",
                    k.ecc,
                    "must be in [0, 1) for a closed orbit",
                ));
            }
            for (n, x) in [
                ("inc_deg", k.inc_deg),
                ("raan_deg", k.raan_deg),
                ("argp_deg", k.argp_deg),
                ("ta_deg", k.ta_deg),
            ] {
                finite(&ctx, &format!("initial_state.keplerian.{n}"), x)?;
            }
        }
        if let Some(a) = &st.apsides {
            finite(
                &ctx,
                "initial_state.apsides.perigee_alt_km",
                a.perigee_alt_km,
            )?;
            finite(&ctx, "initial_state.apsides.apogee_alt_km", a.apogee_alt_km)?;
            for (n, x) in [
                ("inc_deg", a.inc_deg),
                ("raan_deg", a.raan_deg),
                ("argp_deg", a.argp_deg),
                ("ta_deg", a.ta_deg),
            ] {
                finite(&ctx, &format!("initial_state.apsides.{n}"), x)?;
            }
            if a.apogee_alt_km < a.perigee_alt_km {
                return Err(ApsisError::invalid(
                    &ctx,
                    "initial_state.apsides.apogee_alt_km",
                    a.apogee_alt_km,
                    format!("below the perigee altitude {}", a.perigee_alt_km),
                ));
            }
        }
        let g = &self.force_model.gravity;
        if g.order > g.degree || g.degree > 360 {
            return Err(ApsisError::invalid(
                &ctx,
                "force_model.gravity.order",
                format!("{}x{}", g.degree, g.order),
                "need order <= degree <= 360",
            ));
        }
        for (i, b) in self.force_model.third_bodies.iter().enumerate() {
            // A body listed twice would have its attraction added twice.
            if self.force_model.third_bodies[..i].contains(b) {
                return Err(ApsisError::invalid(
                    &ctx,
                    "force_model.third_bodies",
                    b,
                    "listed twice",
                ));
            }
            if b != "Sun" && b != "Moon" {
                return Err(ApsisError::invalid(
                    &ctx,
                    "force_model.third_bodies",
                    b,
                    "known bodies are \"Sun\" and \"Moon\"",
                ));
            }
        }
        if let Some(s) = &self.force_model.srp {
            positive(&ctx, "force_model.srp.flux_w_m2", s.flux_w_m2)?;
        }
        if let Some(d) = &self.force_model.drag {
            positive(&ctx, "force_model.drag.f107", d.f107)?;
            positive(&ctx, "force_model.drag.f107a", d.f107a)?;
            if !(0.0..=9.0).contains(&d.kp) {
                return Err(ApsisError::invalid(
                    &ctx,
                    "force_model.drag.kp",
                    d.kp,
                    "Kp is in [0, 9]",
                ));
            }
        }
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
        let i = &self.integrator;
        positive(&ctx, "integrator.rel_tol", i.rel_tol)?;
        if i.rel_tol >= 1.0 {
            return Err(ApsisError::invalid(
                &ctx,
                "integrator.rel_tol",
                i.rel_tol,
                "must be below 1 (a relative tolerance of 100 % or more accepts any step)",
            ));
        }
        positive(&ctx, "integrator.abs_tol", i.abs_tol)?;
        positive(&ctx, "integrator.max_step_s", i.max_step_s)?;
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
                positive(ctx, "propagate.duration_s", d)?;
                d
            }
        };
        positive(ctx, "propagate.output_step_s", p.output_step_s)?;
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
            positive(ctx, "spacecraft.dry_mass_kg", d)?;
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
            other => ApsisError::invalid(ctx, "propulsion", "settings", other.to_string()),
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
        Ok(())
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

/// Largest number of ephemeris samples `apsis propagate` will hold in memory
/// (10 million: 19 years at the default 60 s step).
pub const MAX_EPHEMERIS_SAMPLES: f64 = 1e7;

/// Keys only the campaign study's `[montecarlo]` table has
/// ([`crate::mc::campaign_mc::CampaignMcSettings`], `apsis montecarlo --campaign`).
const CAMPAIGN_MC_KEYS: [&str; 3] = ["thrust_scale", "calibration", "eol"];

/// Check the `[montecarlo]` table (kept untyped in [`Problem`] because two studies
/// read it): unknown keys and ranges, and, for the single-burn study, a symmetric
/// positive-definite covariance. A table with a campaign-only key is checked as
/// the campaign study's ([`crate::mc::campaign_mc::CampaignMcSettings`]), any other
/// as the single-burn study's ([`crate::mc::settings::McSettings`] plus its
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
    let mut models = value.clone();
    let flow = models.as_table_mut().and_then(|t| t.remove("flow"));
    if let Some(flow) = flow {
        let f: crate::mc::single_burn::FlowSettings =
            flow.try_into().map_err(|e: toml::de::Error| {
                ApsisError::invalid(ctx, "montecarlo.flow", "(table)", e.to_string())
            })?;
        f.validate()
            .map_err(|e| ApsisError::invalid(ctx, "montecarlo.flow", "settings", e.to_string()))?;
    }
    let settings = crate::mc::settings::McSettings::from_toml_value(&models)
        .map_err(|e| rename_montecarlo_error(ctx, e))?;
    let s = &settings.initial_state;
    if s.enabled {
        crate::mc::covariance::InitialStateSampler::new(&s.covariance_km_kms, s.sigma_scale)
            .map_err(|e| rename_montecarlo_error(ctx, e))?;
    }
    Ok(())
}

fn validate_campaign_montecarlo(
    ctx: &str,
    value: &toml::Value,
    campaign_burns: Option<usize>,
) -> Result<()> {
    let settings: crate::mc::campaign_mc::CampaignMcSettings =
        value.clone().try_into().map_err(|e: toml::de::Error| {
            ApsisError::invalid(ctx, "montecarlo", "(table)", e.to_string())
        })?;
    // The calibration burns are numbered within the campaign; without one, only
    // the other ranges can be checked (the campaign study refuses such a file).
    settings
        .validate(campaign_burns.unwrap_or(usize::MAX))
        .map_err(|e| rename_montecarlo_error(ctx, e))?;
    Ok(())
}

/// Name the problem file and the full `montecarlo.` key path in a settings error.
fn rename_montecarlo_error(ctx: &str, e: ApsisError) -> ApsisError {
    match e {
        ApsisError::InvalidInput {
            context,
            field,
            value,
            reason,
        } => {
            let table = if context.contains("initial_state") {
                "montecarlo.initial_state"
            } else {
                "montecarlo"
            };
            if field == "(table)" {
                // A serde error (unknown key, wrong type): the reason names the key.
                return ApsisError::invalid(ctx, table, "(table)", reason);
            }
            ApsisError::invalid(ctx, format!("{table}.{field}"), value, reason)
        }
        other => ApsisError::invalid(ctx, "montecarlo", "settings", other.to_string()),
    }
}

/// See [`Problem::resolve_path`].
pub fn resolve_data_path(problem_file: &Path, p: &str) -> PathBuf {
    let path = PathBuf::from(p);
    if path.is_absolute() {
        return path;
    }
    let candidates = [
        problem_file.parent().map(|d| d.join(&path)),
        Some(path.clone()),
        Some(Path::new(env!("CARGO_MANIFEST_DIR")).join(&path)),
    ];
    candidates
        .into_iter()
        .flatten()
        .find(|c| c.exists())
        .unwrap_or(path)
}

/// A file inside the bundled `data/` folder (`relative` to it), found as
/// [`resolve_data_path`] finds any data path.
pub fn bundled_data(relative: &str) -> PathBuf {
    resolve_data_path(Path::new("."), &format!("data/{relative}"))
}

/// Turn a TOML error into one that names the file, line and key.
pub fn toml_error(path: &Path, text: &str, e: &toml::de::Error) -> ApsisError {
    let line = e
        .span()
        .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
        .unwrap_or(0);
    ApsisError::parse(path, line, e.message().to_string())
}

/// Require a finite number.
pub fn finite(ctx: &str, field: &str, x: f64) -> Result<()> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(ApsisError::invalid(
            ctx,
            field,
            x,
            "must be a finite number",
        ))
    }
}

/// Require a finite, strictly positive number.
pub fn positive(ctx: &str, field: &str, x: f64) -> Result<()> {
    finite(ctx, field, x)?;
    if x > 0.0 {
        Ok(())
    } else {
        Err(ApsisError::invalid(ctx, field, x, "must be positive"))
    }
}

/// Require a finite, non-negative number.
pub fn non_negative(ctx: &str, field: &str, x: f64) -> Result<()> {
    finite(ctx, field, x)?;
    if x >= 0.0 {
        Ok(())
    } else {
        Err(ApsisError::invalid(ctx, field, x, "must not be negative"))
    }
}
