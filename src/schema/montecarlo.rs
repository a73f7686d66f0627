//! Monte Carlo settings: the `[montecarlo]` table of a problem file.
//!
//! Every default is the paper's Table 3 or Appendix A value; every error source can
//! be switched off (`enabled = false`) or rescaled (its sigma fields). The structs
//! deny unknown keys, so a typo is an error that names the key, and
//! [`McSettings::validate`] names the field and the value it refuses.

use serde::{Deserialize, Serialize};

use crate::{ApsisError, Result};

/// Context string used in validation errors.
const CONTEXT: &str = "[montecarlo]";

/// Appendix A, item 5: the orbit-determination covariance at the data cutoff epoch,
/// EME2000 (MJ2000) X, Y, Z in km and Vx, Vy, Vz in km/s, row by row as printed.
///
/// The printed matrix is not exactly symmetric: element (5,1) (1-based) is
/// 7.65901e-12 while (1,5) is 7.65902e-12, a rounding of the last printed digit.
/// [`crate::covariance::InitialStateSampler::new`] accepts asymmetries that small
/// (see [`crate::covariance::SYMMETRY_TOLERANCE`]) and uses the symmetric part
/// `(P + P^T) / 2`.
pub const APPENDIX_A_COVARIANCE_KM_KMS: [[f64; 6]; 6] = [
    [
        1.08099e-05,
        8.52541e-08,
        2.34973e-08,
        8.24577e-13,
        7.65902e-12,
        1.75767e-10,
    ],
    [
        8.52541e-08,
        9.96553e-07,
        1.16061e-07,
        6.07633e-13,
        1.52655e-14,
        7.96717e-15,
    ],
    [
        2.34973e-08,
        1.16061e-07,
        1.42827e-06,
        2.84978e-13,
        1.25831e-14,
        3.57621e-16,
    ],
    [
        8.24577e-13,
        6.07633e-13,
        2.84978e-13,
        2.15295e-10,
        3.12933e-13,
        1.17640e-13,
    ],
    [
        7.65901e-12,
        1.52655e-14,
        1.25831e-14,
        3.12933e-13,
        6.63691e-11,
        8.06399e-13,
    ],
    [
        1.75767e-10,
        7.96717e-15,
        3.57621e-16,
        1.17640e-13,
        8.06399e-13,
        9.21040e-13,
    ],
];

/// The whole Monte Carlo study.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct McSettings {
    /// Study seed; with the trial index it fixes every random draw (default 20220807).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Number of trials, >= 1 (default 1200, Appendix A item 1).
    #[serde(default = "default_trials")]
    pub trials: u64,
    /// Initial position/velocity error (Table 3 row 1, Appendix A).
    #[serde(default)]
    pub initial_state: InitialStateErrorSettings,
    /// Drag coefficient bias (Table 3: 2.1, 1-sigma 0.21).
    #[serde(default = "default_cd")]
    pub cd: CoefficientErrorSettings,
    /// Radiation pressure coefficient bias (Table 3: 0.75, 1-sigma 0.1).
    #[serde(default = "default_cr")]
    pub cr: CoefficientErrorSettings,
    /// Maneuver magnitude error (Table 3, equations 1-2).
    #[serde(default)]
    pub maneuver_magnitude: MagnitudeErrorSettings,
    /// Maneuver direction error (Table 3, Figure 2).
    #[serde(default)]
    pub maneuver_direction: DirectionErrorSettings,
    /// Stochastic accelerations after the burn (Table 3, equations 3-4).
    #[serde(default)]
    pub stochastic_acceleration: StochasticAccelerationSettings,
    /// Sample-size rule of section 3.2.
    #[serde(default)]
    pub sample_size: SampleSizeSettings,
    /// F10.7 / Ap scale uncertainty (issue 12; off by default). Left out of the
    /// serialised settings while off, so the `config_hash` of a study without it is
    /// the one it had before the option existed.
    #[serde(default, skip_serializing_if = "SpaceWeatherErrorSettings::is_off")]
    pub space_weather: SpaceWeatherErrorSettings,
}

/// An uncertain level of the space-weather inputs: each trial multiplies F10.7 and
/// F10.7A by one factor and ap by another, both fixed for the whole trial
/// ([`crate::dynamics::spaceweather::FluxScale`]).
///
/// The factors are lognormal with median 1: `k = exp(sigma n)`, `n ~ N(0, 1)`. A
/// scale factor must stay positive, and forecast errors of F10.7 are relative
/// (a forecast "20 % high" and "20 % low" are equally likely in ratio, not in
/// difference), which a normal in `ln k` says directly. A normal clipped at 0 would
/// need a clip rule that either piles probability at the bound or biases the mean,
/// and at `sigma = 0.3` the clip would already act (3.3 sigma). For small sigma the
/// lognormal is the normal `1 + sigma n` to first order; its mean is
/// `exp(sigma^2 / 2)` (1.02 at 0.2), its median exactly 1.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SpaceWeatherErrorSettings {
    /// Draw the factors at all (default true, but both sigmas default to 0, so
    /// the source is off unless a sigma is given).
    #[serde(default = "default_true")]
    pub enabled: bool,
    /// Standard deviation of `ln` of the F10.7 (and F10.7A) factor (default 0).
    #[serde(default)]
    pub f107_scale_sigma: f64,
    /// Standard deviation of `ln` of the ap factor (default 0).
    #[serde(default)]
    pub ap_scale_sigma: f64,
}

impl Default for SpaceWeatherErrorSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            f107_scale_sigma: 0.0,
            ap_scale_sigma: 0.0,
        }
    }
}

impl SpaceWeatherErrorSettings {
    /// Whether the factors are drawn: enabled with a non-zero sigma.
    pub fn is_on(&self) -> bool {
        self.enabled && (self.f107_scale_sigma > 0.0 || self.ap_scale_sigma > 0.0)
    }

    /// Not drawn (every trial runs with the nominal indices).
    pub fn is_off(&self) -> bool {
        !self.is_on()
    }

    /// A trial's factors from its own stream `rng`: F10.7's normal first, then
    /// ap's, both always drawn, so changing one sigma leaves the other factor
    /// unchanged; nominal when the source is off.
    pub fn draw<R: rand::Rng>(&self, rng: &mut R) -> crate::dynamics::spaceweather::FluxScale {
        use rand_distr::StandardNormal;
        if self.is_off() {
            return crate::dynamics::spaceweather::FluxScale::NOMINAL;
        }
        let n_f107: f64 = rng.sample(StandardNormal);
        let n_ap: f64 = rng.sample(StandardNormal);
        crate::dynamics::spaceweather::FluxScale {
            f107: (self.f107_scale_sigma * n_f107).exp(),
            ap: (self.ap_scale_sigma * n_ap).exp(),
        }
    }

    /// Check the sigmas; errors name the field and value.
    pub fn validate(&self) -> Result<()> {
        // ln-sigma above 1 is a factor of e per sigma: no forecast is that poor.
        for (field, v) in [
            ("space_weather.f107_scale_sigma", self.f107_scale_sigma),
            ("space_weather.ap_scale_sigma", self.ap_scale_sigma),
        ] {
            crate::check::Limits::closed(0.0, 1.0, "").check(CONTEXT, field, v)?;
        }
        Ok(())
    }
}

fn default_seed() -> u64 {
    20_220_807
}
fn default_trials() -> u64 {
    1200
}
fn default_true() -> bool {
    true
}
fn default_one() -> f64 {
    1.0
}
fn default_cd() -> CoefficientErrorSettings {
    CoefficientErrorSettings {
        enabled: true,
        nominal: 2.1,
        mean_bias: 0.0,
        sigma: 0.21,
        min: 0.0,
        max: None,
    }
}
fn default_cr() -> CoefficientErrorSettings {
    CoefficientErrorSettings {
        enabled: true,
        nominal: 0.75,
        mean_bias: 0.0,
        sigma: 0.1,
        min: 0.0,
        // GMAT accepts 0 <= Cr <= 2 (a perfectly reflecting flat plate doubles the force).
        max: Some(2.0),
    }
}

impl Default for McSettings {
    fn default() -> Self {
        Self {
            seed: default_seed(),
            trials: default_trials(),
            initial_state: InitialStateErrorSettings::default(),
            cd: default_cd(),
            cr: default_cr(),
            maneuver_magnitude: MagnitudeErrorSettings::default(),
            maneuver_direction: DirectionErrorSettings::default(),
            stochastic_acceleration: StochasticAccelerationSettings::default(),
            sample_size: SampleSizeSettings::default(),
            space_weather: SpaceWeatherErrorSettings::default(),
        }
    }
}

/// Initial state error drawn from a 6x6 covariance.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct InitialStateErrorSettings {
    /// Draw this error at all (default true).
    #[serde(default = "default_true")]
    pub enabled: bool,
    /// Factor on every standard deviation; the covariance is multiplied by its square
    /// (default 1).
    #[serde(default = "default_one")]
    pub sigma_scale: f64,
    /// Covariance, EME2000 X, Y, Z (km) and Vx, Vy, Vz (km/s), row by row
    /// (default Appendix A item 5, [`APPENDIX_A_COVARIANCE_KM_KMS`]).
    #[serde(default = "default_covariance")]
    pub covariance_km_kms: [[f64; 6]; 6],
}

fn default_covariance() -> [[f64; 6]; 6] {
    APPENDIX_A_COVARIANCE_KM_KMS
}

impl Default for InitialStateErrorSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            sigma_scale: 1.0,
            covariance_km_kms: APPENDIX_A_COVARIANCE_KM_KMS,
        }
    }
}

/// A force-model coefficient realised as a normally distributed bias off its nominal
/// value, `c = nominal + N(mean_bias, sigma)`, truncated to `[min, max]` by
/// redrawing (see [`crate::mc::plan`]).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CoefficientErrorSettings {
    /// Draw this error at all (default true); when false the nominal value is used.
    #[serde(default = "default_true")]
    pub enabled: bool,
    /// Nominal value, dimensionless (Cd 2.1, Cr 0.75). Required in a user-given table.
    pub nominal: f64,
    /// Mean of the bias (default 0).
    #[serde(default)]
    pub mean_bias: f64,
    /// 1-sigma of the bias, dimensionless, >= 0 (Cd 0.21, Cr 0.1). Required in a
    /// user-given table.
    pub sigma: f64,
    /// Smallest physical value; draws below are redrawn (default 0).
    #[serde(default)]
    pub min: f64,
    /// Largest physical value, if any; draws above are redrawn (Cd none, Cr 2).
    #[serde(default)]
    pub max: Option<f64>,
}

/// Maneuver magnitude error, equations 1-2:
/// `sigma = sigma_flat_kms + fraction_of_planned * |dv_planned|`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MagnitudeErrorSettings {
    /// Draw this error at all (default true).
    #[serde(default = "default_true")]
    pub enabled: bool,
    /// Constant part `eps_flat` of the 1-sigma, km/s (default 1.33e-4).
    #[serde(default = "default_flat")]
    pub sigma_flat_kms: f64,
    /// Proportional part of the 1-sigma, as a fraction of the planned delta-V
    /// (default 0.025, equation 2).
    #[serde(default = "default_fraction")]
    pub sigma_fraction_of_planned: f64,
}

fn default_flat() -> f64 {
    1.33e-4
}
fn default_fraction() -> f64 {
    0.025
}

impl Default for MagnitudeErrorSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            sigma_flat_kms: default_flat(),
            sigma_fraction_of_planned: default_fraction(),
        }
    }
}

/// How the 1-sigma "elevation angle" of Table 3 becomes a cone angle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ConeAngleModel {
    /// The paper read literally: elevation `theta ~ N(0, sigma)` (signed) with the
    /// azimuth uniform on `[0, 2 pi)`. A negative elevation at azimuth `phi` is the
    /// same direction as `|theta|` at `phi + pi`, so the cone angle is half-normal:
    /// `E[theta^2] = sigma^2`, `E|theta| = sigma sqrt(2/pi)`.
    Normal,
    /// Two independent per-axis normal pointing errors of 1-sigma `sigma` each; the
    /// cone angle is then Rayleigh: `E[theta^2] = 2 sigma^2`, `E theta = sigma sqrt(pi/2)`.
    Rayleigh,
}

/// Maneuver direction error: a cone about the planned thrust direction.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DirectionErrorSettings {
    /// Draw this error at all (default true).
    #[serde(default = "default_true")]
    pub enabled: bool,
    /// 1-sigma of the elevation (cone) angle, degrees (default 1.0).
    #[serde(default = "default_one")]
    pub sigma_elevation_deg: f64,
    /// Distribution of the cone angle (default `normal`, the literal reading).
    #[serde(default = "default_cone_model")]
    pub cone_model: ConeAngleModel,
}

fn default_cone_model() -> ConeAngleModel {
    ConeAngleModel::Normal
}

impl Default for DirectionErrorSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            sigma_elevation_deg: 1.0,
            cone_model: ConeAngleModel::Normal,
        }
    }
}

/// Stochastic (unmodelled) accelerations: the random walk of equations 3-4.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StochasticAccelerationSettings {
    /// Draw this error at all (default true).
    #[serde(default = "default_true")]
    pub enabled: bool,
    /// RSS over the three EME2000 axes of the acceleration noise intensity, km/s^2
    /// (default 1e-6). The per-axis spectral density is `q = intensity^2 / 3`
    /// km^2/s^3 (see the module documentation of [`crate::mc::stochastic`]).
    #[serde(default = "default_intensity")]
    pub intensity_rss_kms2: f64,
    /// Time between kicks, hours (default 12).
    #[serde(default = "default_interval")]
    pub interval_h: f64,
    /// Also apply a last kick covering the partial interval before the end of the
    /// arc (default false: the paper applies kicks every 12 h only).
    #[serde(default)]
    pub final_partial_kick: bool,
    /// Which part of each random-walk kick is applied (default
    /// [`KickForm::Velocity`], the paper's prose).
    #[serde(default)]
    pub kicks: KickForm,
}

/// How a kick of equation 4 is applied to the state.
///
/// The paper's prose calls the process "an array of instantaneous changes in
/// velocity applied every dt = 12 hours"; its equation 4 is the full 6x6 Cholesky
/// factor of the random-walk covariance, with position rows. The two readings draw
/// the same normals (common random numbers), so they differ only in the position
/// part.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
pub enum KickForm {
    /// Velocity changes only, `dv = sqrt(q) (S_vr n_r + S_vv n_v)`, per-axis sigma
    /// `sqrt(q dt)` (the prose reading; the default).
    #[default]
    #[serde(rename = "velocity")]
    Velocity,
    /// Position and velocity changes from the full 6x6 factor of equation 4 (the
    /// literal reading; per-axis position sigma `sqrt(q dt^3 / 3)`).
    #[serde(rename = "equation-4")]
    Equation4,
}

impl KickForm {
    /// Whether the kick moves the position too.
    pub fn moves_position(self) -> bool {
        self == KickForm::Equation4
    }

    /// The key's value in a problem file.
    pub fn name(self) -> &'static str {
        match self {
            KickForm::Velocity => "velocity",
            KickForm::Equation4 => "equation-4",
        }
    }
}

fn default_intensity() -> f64 {
    1e-6
}
fn default_interval() -> f64 {
    12.0
}

impl Default for StochasticAccelerationSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            intensity_rss_kms2: default_intensity(),
            interval_h: default_interval(),
            final_partial_kick: false,
            kicks: KickForm::Velocity,
        }
    }
}

/// The sample-size rule `n = ceil((z sigma / E)^2)` of section 3.2.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SampleSizeSettings {
    /// Standard normal quantile (default 2.807, two-sided 99.5 percent).
    #[serde(default = "default_z")]
    pub z: f64,
    /// Wanted precision of the mean, km (default 0.010).
    #[serde(default = "default_precision")]
    pub precision_km: f64,
    /// Standard deviation of the outcome from a pilot run, km (the paper's 0.1207 km
    /// orbit-radius sigma from 200 trials; default none).
    #[serde(default)]
    pub pilot_sigma_km: Option<f64>,
}

fn default_z() -> f64 {
    2.807
}
fn default_precision() -> f64 {
    0.010
}

impl Default for SampleSizeSettings {
    fn default() -> Self {
        Self {
            z: default_z(),
            precision_km: default_precision(),
            pilot_sigma_km: None,
        }
    }
}

fn check(ok: bool, field: &str, value: impl std::fmt::Display, reason: &str) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(ApsisError::invalid(CONTEXT, field, value, reason))
    }
}

fn finite_nonneg(field: &str, v: f64) -> Result<()> {
    check(
        v.is_finite() && v >= 0.0,
        field,
        v,
        "must be finite and >= 0",
    )
}

impl McSettings {
    /// Parse the `[montecarlo]` table of a problem file and validate it.
    pub fn from_toml_value(value: &toml::Value) -> Result<Self> {
        let settings: Self = value.clone().try_into().map_err(|e: toml::de::Error| {
            ApsisError::invalid(CONTEXT, "(table)", "", e.to_string())
        })?;
        settings.validate()?;
        Ok(settings)
    }

    /// Check every number for range; the error names the field and the value.
    /// The covariance itself is checked (symmetry, positive definiteness) when the
    /// sampler is built.
    pub fn validate(&self) -> Result<()> {
        check(self.trials >= 1, "trials", self.trials, "must be >= 1")?;
        use crate::check::Limits;
        Limits::closed(0.0, 100.0, "").check(
            CONTEXT,
            "initial_state.sigma_scale",
            self.initial_state.sigma_scale,
        )?;
        for (i, row) in self.initial_state.covariance_km_kms.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                check(
                    v.is_finite(),
                    &format!("initial_state.covariance_km_kms[{i}][{j}]"),
                    v,
                    "must be finite",
                )?;
            }
        }
        self.cd.validate("cd", crate::check::limits::CD)?;
        self.cr.validate("cr", crate::check::limits::CR)?;
        let m = &self.maneuver_magnitude;
        // Execution errors: up to 1 km/s flat and 100 % of the planned burn.
        Limits::closed(0.0, 1.0, "km/s").check(
            CONTEXT,
            "maneuver_magnitude.sigma_flat_kms",
            m.sigma_flat_kms,
        )?;
        Limits::closed(0.0, 1.0, "").check(
            CONTEXT,
            "maneuver_magnitude.sigma_fraction_of_planned",
            m.sigma_fraction_of_planned,
        )?;
        let d = &self.maneuver_direction;
        check(
            d.sigma_elevation_deg.is_finite() && (0.0..=30.0).contains(&d.sigma_elevation_deg),
            "maneuver_direction.sigma_elevation_deg",
            d.sigma_elevation_deg,
            "must be in [0, 30] deg (a small-angle pointing error)",
        )?;
        let s = &self.stochastic_acceleration;
        // Up to 1e-3 km/s^2 (1 m/s^2, far above any unmodelled force on a spacecraft
        // in orbit; the paper's value is 1e-6).
        Limits::closed(0.0, 1e-3, "km/s^2").check(
            CONTEXT,
            "stochastic_acceleration.intensity_rss_kms2",
            s.intensity_rss_kms2,
        )?;
        Limits::above(0.0, 8760.0, "h").check(
            CONTEXT,
            "stochastic_acceleration.interval_h",
            s.interval_h,
        )?;
        let n = &self.sample_size;
        Limits::above(0.0, 10.0, "").check(CONTEXT, "sample_size.z", n.z)?;
        Limits::above(0.0, 1e5, "km").check(CONTEXT, "sample_size.precision_km", n.precision_km)?;
        Limits::closed(0.0, 1e5, "km").check_opt(
            CONTEXT,
            "sample_size.pilot_sigma_km",
            n.pilot_sigma_km,
        )?;
        self.space_weather.validate()?;
        Ok(())
    }

    /// A stable 64-bit hash of these settings (FNV-1a over their JSON form), written
    /// in result files so that shards of different studies are never merged.
    pub fn config_hash(&self) -> u64 {
        // serde_json writes fields in declaration order and floats in shortest
        // round-trip form, so the bytes (and the hash) depend only on the values.
        let json = serde_json::to_vec(self).unwrap_or_default();
        fnv1a_64(&json)
    }
}

impl CoefficientErrorSettings {
    /// `physical`: the coefficient's range in `[spacecraft]`; the nominal value, the
    /// biased mean and the spread must stay inside it.
    fn validate(&self, name: &str, physical: crate::check::Limits) -> Result<()> {
        let f = |field: &str| format!("{name}.{field}");
        physical.check(CONTEXT, &f("nominal"), self.nominal)?;
        physical.check(
            CONTEXT,
            &f("nominal + mean_bias"),
            self.nominal + self.mean_bias,
        )?;
        crate::check::Limits::closed(0.0, physical.max - physical.min, "").check(
            CONTEXT,
            &f("sigma"),
            self.sigma,
        )?;
        check(
            self.nominal.is_finite(),
            &f("nominal"),
            self.nominal,
            "must be finite",
        )?;
        check(
            self.mean_bias.is_finite(),
            &f("mean_bias"),
            self.mean_bias,
            "must be finite",
        )?;
        finite_nonneg(&f("sigma"), self.sigma)?;
        check(self.min.is_finite(), &f("min"), self.min, "must be finite")?;
        let max = self.max.unwrap_or(f64::INFINITY);
        check(
            !max.is_nan() && max > self.min,
            &f("max"),
            max,
            "must be greater than min",
        )?;
        let mean = self.nominal + self.mean_bias;
        // With the mean inside the interval at least half of the mass of the normal
        // lies on one side inside it, so redrawing terminates quickly.
        check(
            mean >= self.min && mean <= max,
            &f("nominal"),
            mean,
            "nominal + mean_bias must lie inside [min, max]",
        )
    }
}

/// FNV-1a, 64 bit: a simple, stable, documented hash (not cryptographic).
pub fn fnv1a_64(bytes: &[u8]) -> u64 {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    bytes
        .iter()
        .fold(OFFSET, |h, &b| (h ^ u64::from(b)).wrapping_mul(PRIME))
}

/// The one reading of a single-burn `[montecarlo]` table (file `ctx`): the
/// `[montecarlo.flow]` sub-table as [`super::montecarlo_flow::FlowSettings`], the rest as [`McSettings`],
/// every range checked and the covariance factored. The problem file's load-time
/// check and the command both call it; errors name the file and the full key.
pub fn parse_montecarlo_table(
    ctx: &str,
    table: &toml::Value,
) -> Result<(McSettings, super::montecarlo_flow::FlowSettings)> {
    let mut models = table.clone();
    let flow = match models.as_table_mut().and_then(|t| t.remove("flow")) {
        Some(v) => {
            let f: super::montecarlo_flow::FlowSettings =
                v.try_into().map_err(|e: toml::de::Error| {
                    ApsisError::invalid(ctx, "montecarlo.flow", "(table)", e.to_string())
                })?;
            // The flow's own errors name their key inside the table: name it in full.
            f.validate()
                .map_err(|e| e.in_table(ctx, "montecarlo.flow"))?;
            f
        }
        None => super::montecarlo_flow::FlowSettings::default(),
    };
    let settings =
        McSettings::from_toml_value(&models).map_err(|e| rename_settings_error(ctx, e))?;
    let s = &settings.initial_state;
    if s.enabled {
        crate::covariance::InitialStateSampler::new(&s.covariance_km_kms, s.sigma_scale)
            .map_err(|e| rename_settings_error(ctx, e))?;
    }
    Ok((settings, flow))
}

/// Name the problem file and the full `montecarlo.` key path in a settings error.
pub fn rename_settings_error(ctx: &str, e: ApsisError) -> ApsisError {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_table_3() {
        let s = McSettings::default();
        s.validate().unwrap();
        assert_eq!(s.trials, 1200);
        assert_eq!(s.cd.nominal, 2.1);
        assert_eq!(s.cd.sigma, 0.21);
        assert_eq!(s.cr.nominal, 0.75);
        assert_eq!(s.cr.sigma, 0.1);
        assert_eq!(s.maneuver_magnitude.sigma_flat_kms, 1.33e-4);
        assert_eq!(s.maneuver_magnitude.sigma_fraction_of_planned, 0.025);
        assert_eq!(s.maneuver_direction.sigma_elevation_deg, 1.0);
        assert_eq!(s.stochastic_acceleration.intensity_rss_kms2, 1e-6);
        assert_eq!(s.stochastic_acceleration.interval_h, 12.0);
    }

    #[test]
    fn empty_table_gives_defaults_and_typo_is_an_error() {
        let v: toml::Value = toml::from_str("").unwrap();
        assert_eq!(
            McSettings::from_toml_value(&v).unwrap(),
            McSettings::default()
        );
        let v: toml::Value = toml::from_str("[cd]\nnominal = 2.1\nsigmaa = 0.2\n").unwrap();
        let e = McSettings::from_toml_value(&v).unwrap_err().to_string();
        assert!(e.contains("sigmaa"), "{e}");
    }

    #[test]
    fn validate_names_field_and_value() {
        let mut s = McSettings::default();
        s.maneuver_magnitude.sigma_flat_kms = -1.0;
        let e = s.validate().unwrap_err().to_string();
        assert!(
            e.contains("maneuver_magnitude.sigma_flat_kms") && e.contains("-1"),
            "{e}"
        );
        let mut s = McSettings::default();
        s.cr.nominal = 2.5;
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("cr.nominal") && e.contains("2.5"), "{e}");
        let mut s = McSettings::default();
        s.initial_state.covariance_km_kms[2][3] = f64::NAN;
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("covariance_km_kms[2][3]"), "{e}");
    }

    #[test]
    fn sample_size_from_settings() {
        // Section 3.2: pilot sigma 0.1207 km, z 2.807, E 10 m -> 1147.9 -> 1148.
        let mut n = SampleSizeSettings::default();
        assert_eq!(n.required_trials().unwrap(), None);
        n.pilot_sigma_km = Some(0.1207);
        assert_eq!(n.required_trials().unwrap(), Some(1148));
    }

    #[test]
    fn config_hash_changes_with_any_value() {
        let a = McSettings::default();
        let mut b = a.clone();
        b.cd.sigma = 0.22;
        assert_eq!(a.config_hash(), McSettings::default().config_hash());
        assert_ne!(a.config_hash(), b.config_hash());
    }

    #[test]
    fn fnv1a_reference_vectors() {
        // Published FNV-1a 64 test vectors (Fowler/Noll/Vo reference page): "" and "a".
        assert_eq!(fnv1a_64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a_64(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
