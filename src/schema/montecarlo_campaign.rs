//! The campaign study's `[montecarlo]` table (`apsis montecarlo --campaign`,
//! [`crate::mc::campaign_mc`]): thrust-scale uncertainty, calibration filter and the
//! error models it shares with the single-burn study ([`super::montecarlo`]).

use serde::{Deserialize, Serialize};

use super::montecarlo::{
    ConeAngleModel, DirectionErrorSettings, MagnitudeErrorSettings, SpaceWeatherErrorSettings,
};
use crate::{ApsisError, Result};

/// Context string used in validation errors.
pub const CONTEXT: &str = "[montecarlo] (campaign)";

/// The thrust scale factor's uncertainty.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrustScaleErrorSettings {
    /// Draw it (default true).
    #[serde(default = "yes")]
    pub enabled: bool,
    /// 1-sigma of the true factor over the file's, as a fraction (default 0.025).
    #[serde(default = "default_tsf_sigma")]
    pub sigma_fraction: f64,
}

impl Default for ThrustScaleErrorSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            sigma_fraction: default_tsf_sigma(),
        }
    }
}

/// How the first burns calibrate the thrust estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationSettings {
    /// Calibrate at all (default true); false keeps `k_hat = 1` for every burn.
    #[serde(default = "yes")]
    pub enabled: bool,
    /// Burns (1-based) whose achieved delta-V is measured (default `[1, 2]`).
    #[serde(default = "default_calibration_burns")]
    pub burns: Vec<usize>,
    /// 1-sigma of the measured achieved delta-V, m/s (default 0.005).
    #[serde(default = "default_dv_noise")]
    #[serde(rename = "delta_v_noise_ms")]
    pub delta_v_noise_m_s: f64,
}

impl Default for CalibrationSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            burns: default_calibration_burns(),
            delta_v_noise_m_s: default_dv_noise(),
        }
    }
}

/// The `[montecarlo]` table of a campaign problem.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignMcSettings {
    /// Study seed (default 20220807).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Trials (default 100: each trial designs five burns and a four-burn deorbit,
    /// about two seconds of CPU).
    #[serde(default = "default_trials")]
    pub trials: u64,
    /// Thrust scale factor uncertainty (systematic, per trial).
    #[serde(default)]
    pub thrust_scale: ThrustScaleErrorSettings,
    /// Per-burn random magnitude error (default: flat 1.33e-4 km/s, no proportional
    /// part: the proportional part is the thrust scale factor).
    #[serde(default = "default_magnitude")]
    pub maneuver_magnitude: MagnitudeErrorSettings,
    /// Per-burn direction error (default Table 3: 1 deg, normal elevation).
    #[serde(default)]
    pub maneuver_direction: DirectionErrorSettings,
    /// Calibration of the thrust estimate.
    #[serde(default)]
    pub calibration: CalibrationSettings,
    /// Design the end-of-life deorbit of every trial (default true).
    #[serde(default = "yes")]
    pub eol: bool,
    /// F10.7 / ap scale uncertainty over the campaign (off by default; the
    /// single-burn table's model, [`SpaceWeatherErrorSettings`]). The trial's truth
    /// flies with the scaled indices; the planner designs each burn with the nominal
    /// forecast, and the end-of-life deorbit, years later, keeps the nominal level.
    #[serde(default, skip_serializing_if = "SpaceWeatherErrorSettings::is_off")]
    pub space_weather: SpaceWeatherErrorSettings,
    /// Tolerance of the final-orbit probability, km (default 2): a trial reaches its
    /// orbit when its final mean perigee and apogee altitudes are both within this of the
    /// target (the last burn's goals). Two km is what a flight dynamics team can trim
    /// with one small burn and well inside Fermi's 450-575 km band; the campaign's own
    /// per-burn tolerance (0.01 km) is a targeter setting, not an orbit requirement.
    #[serde(default = "default_orbit_tolerance")]
    pub orbit_tolerance_km: f64,
    /// The study's integrator (`[montecarlo.integrator]`, the single-burn study's
    /// `[montecarlo.flow.integrator]` keys): every propagation of the study, the nominal
    /// and the trials, the deorbit too. Default: the problem's `[integrator]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integrator: Option<super::montecarlo_flow::TrialIntegrator>,
}

fn yes() -> bool {
    true
}
fn default_seed() -> u64 {
    20_220_807
}
fn default_trials() -> u64 {
    100
}
fn default_tsf_sigma() -> f64 {
    0.025
}
fn default_calibration_burns() -> Vec<usize> {
    vec![1, 2]
}
fn default_orbit_tolerance() -> f64 {
    2.0
}
fn default_dv_noise() -> f64 {
    0.005
}
fn default_magnitude() -> MagnitudeErrorSettings {
    MagnitudeErrorSettings {
        enabled: true,
        sigma_flat_kms: 1.33e-4,
        sigma_fraction_of_planned: 0.0,
    }
}

impl Default for CampaignMcSettings {
    fn default() -> Self {
        Self {
            seed: default_seed(),
            trials: default_trials(),
            thrust_scale: ThrustScaleErrorSettings::default(),
            maneuver_magnitude: default_magnitude(),
            maneuver_direction: DirectionErrorSettings {
                enabled: true,
                sigma_elevation_deg: 1.0,
                cone_model: ConeAngleModel::Normal,
            },
            calibration: CalibrationSettings::default(),
            eol: true,
            space_weather: SpaceWeatherErrorSettings::default(),
            orbit_tolerance_km: default_orbit_tolerance(),
            integrator: None,
        }
    }
}

impl CampaignMcSettings {
    /// Check every number against the campaign of `burns` burns.
    pub fn validate(&self, burns: usize) -> Result<()> {
        let bad =
            |field: &str, v: String, why: &str| Err(ApsisError::invalid(CONTEXT, field, v, why));
        if self.trials < 2 {
            return bad("trials", self.trials.to_string(), "must be >= 2");
        }
        let t = &self.thrust_scale;
        if !(t.sigma_fraction.is_finite() && (0.0..0.5).contains(&t.sigma_fraction)) {
            return bad(
                "thrust_scale.sigma_fraction",
                t.sigma_fraction.to_string(),
                "must be in [0, 0.5)",
            );
        }
        let m = &self.maneuver_magnitude;
        // The single-burn study's ranges (docs/problem-file.md); a measurement noise of
        // 100 m/s is already twenty times the campaign's largest burn.
        for (f, v, max, range) in [
            (
                "maneuver_magnitude.sigma_flat_kms",
                m.sigma_flat_kms,
                1.0,
                "[0, 1] km/s",
            ),
            (
                "maneuver_magnitude.sigma_fraction_of_planned",
                m.sigma_fraction_of_planned,
                1.0,
                "[0, 1]",
            ),
            (
                "calibration.delta_v_noise_ms",
                self.calibration.delta_v_noise_m_s,
                100.0,
                "[0, 100] m/s",
            ),
        ] {
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                return bad(f, v.to_string(), &format!("must be in {range}"));
            }
        }
        let t = self.orbit_tolerance_km;
        if !(t.is_finite() && t > 0.0 && t <= 1000.0) {
            return bad(
                "orbit_tolerance_km",
                t.to_string(),
                "must be in (0, 1000] km",
            );
        }
        if let Some(i) = &self.integrator {
            i.validate(CONTEXT)?;
        }
        let d = self.maneuver_direction.sigma_elevation_deg;
        if !(d.is_finite() && (0.0..=30.0).contains(&d)) {
            return bad(
                "maneuver_direction.sigma_elevation_deg",
                d.to_string(),
                "must be in [0, 30] deg",
            );
        }
        self.space_weather.validate().map_err(|e| {
            ApsisError::invalid(CONTEXT, "space_weather", "settings", e.to_string())
        })?;
        for (i, &b) in self.calibration.burns.iter().enumerate() {
            if b == 0 || b > burns {
                return bad(
                    &format!("calibration.burns[{i}]"),
                    b.to_string(),
                    &format!("must be a burn number 1..={burns}"),
                );
            }
        }
        Ok(())
    }
}
