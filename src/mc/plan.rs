//! The random inputs of one trial, all drawn up front ([`TrialPlan`]).
//!
//! Each error source draws from its own stream ([`super::rng::trial_rng`]), so a
//! plan depends only on (settings, seed, trial index, post-burn arc length).
//!
//! Cd and Cr are normal biases off their nominal values (Table 3). A draw outside
//! the physical interval `[min, max]` (Cd >= 0; 0 <= Cr <= 2) is redrawn, which
//! samples the normal truncated to that interval, rather than clamped, which would
//! put a spike of probability at the bound. With Table 3's values the bounds lie
//! 7.5 (Cr at 0) to 12.5 sigma away, so the redraw never happens in practice and the
//! distribution is the paper's normal.

use hifitime::Duration;
use nalgebra::{Vector3, Vector6};
use rand::Rng;
use rand_distr::StandardNormal;

use super::maneuver::{elevation_from_normals, ManeuverErrorDraw};
use super::rng::{trial_rng, RandomSource};
use super::stochastic::{kick_schedule, sample_kick, spectral_density_km2_s3, StochasticKick};
use crate::covariance::InitialStateSampler;
use crate::dynamics::spaceweather::FluxScale;
use crate::schema::montecarlo::{CoefficientErrorSettings, McSettings, SpaceWeatherErrorSettings};
use crate::{ApsisError, Result};

/// Redraws allowed for a truncated coefficient. With the mean inside the interval
/// each draw is accepted with probability >= 1/2 for a one-sided bound, and
/// `validate` keeps the mean inside, so 1000 failures mean a nearly empty interval.
const MAX_REDRAWS: usize = 1000;

/// Everything random about one trial.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialPlan {
    /// Study seed.
    pub seed: u64,
    /// Trial index, 0-based.
    pub trial: u64,
    /// Offset to add to the orbit-determination position at the data cutoff, EME2000, km.
    pub initial_delta_position_km: Vector3<f64>,
    /// Offset to add to the orbit-determination velocity, EME2000, km/s.
    pub initial_delta_velocity_kms: Vector3<f64>,
    /// Drag coefficient for this trial.
    pub cd: f64,
    /// Radiation pressure coefficient for this trial.
    pub cr: f64,
    /// Maneuver execution error (applied after targeting).
    pub maneuver: ManeuverErrorDraw,
    /// Stochastic kicks along the post-burn arc, in time order.
    pub kicks: Vec<StochasticKick>,
    /// Factors on F10.7 and ap for the whole trial (nominal when the source is off).
    pub flux_scale: FluxScale,
}

/// The error models of a study, checked and ready to draw plans.
#[derive(Debug, Clone)]
pub struct McModel {
    settings: McSettings,
    initial_state: Option<InitialStateSampler>,
}

impl McModel {
    /// Validate the settings and factor the covariance.
    pub fn new(settings: McSettings) -> Result<Self> {
        settings.validate()?;
        let is = &settings.initial_state;
        let initial_state = if is.enabled {
            Some(InitialStateSampler::new(
                &is.covariance_km_kms,
                is.sigma_scale,
            )?)
        } else {
            None
        };
        Ok(Self {
            settings,
            initial_state,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &McSettings {
        &self.settings
    }

    /// Draw the plan of trial `trial` for a post-burn arc of length `post_burn_arc`.
    pub fn plan(&self, trial: u64, post_burn_arc: Duration) -> Result<TrialPlan> {
        let s = &self.settings;
        let seed = s.seed;
        let dx = match &self.initial_state {
            Some(sampler) => {
                sampler.sample(&mut trial_rng(seed, trial, RandomSource::InitialState))
            }
            None => Vector6::zeros(),
        };
        let cd = draw_coefficient(&s.cd, "cd", seed, trial, RandomSource::DragCoefficient)?;
        let cr = draw_coefficient(&s.cr, "cr", seed, trial, RandomSource::RadiationCoefficient)?;
        Ok(TrialPlan {
            seed,
            trial,
            initial_delta_position_km: dx.fixed_rows::<3>(0).into(),
            initial_delta_velocity_kms: dx.fixed_rows::<3>(3).into(),
            cd,
            cr,
            maneuver: draw_maneuver_error(s, seed, trial),
            kicks: draw_kicks(s, seed, trial, post_burn_arc),
            flux_scale: draw_flux_scale(&s.space_weather, seed, trial),
        })
    }
}

/// Draw a truncated-normal coefficient (see the module documentation).
fn draw_coefficient(
    c: &CoefficientErrorSettings,
    name: &str,
    seed: u64,
    trial: u64,
    source: RandomSource,
) -> Result<f64> {
    if !c.enabled {
        return Ok(c.nominal);
    }
    let mut rng = trial_rng(seed, trial, source);
    let max = c.max.unwrap_or(f64::INFINITY);
    for _ in 0..MAX_REDRAWS {
        let n: f64 = rng.sample(StandardNormal);
        let v = c.nominal + c.mean_bias + c.sigma * n;
        if v >= c.min && v <= max {
            return Ok(v);
        }
    }
    Err(ApsisError::invalid(
        format!("[montecarlo.{name}] trial {trial}"),
        "sigma",
        c.sigma,
        format!("{MAX_REDRAWS} draws all fell outside [{}, {max}]", c.min),
    ))
}

/// Draw the maneuver execution error of a trial.
pub fn draw_maneuver_error(s: &McSettings, seed: u64, trial: u64) -> ManeuverErrorDraw {
    let magnitude_z = if s.maneuver_magnitude.enabled {
        trial_rng(seed, trial, RandomSource::ManeuverMagnitude).sample(StandardNormal)
    } else {
        0.0
    };
    if !s.maneuver_direction.enabled {
        return ManeuverErrorDraw {
            magnitude_z,
            ..Default::default()
        };
    }
    let mut rng = trial_rng(seed, trial, RandomSource::ManeuverDirection);
    let n1: f64 = rng.sample(StandardNormal);
    let n2: f64 = rng.sample(StandardNormal);
    // The azimuth is drawn after both normals whatever the cone model, so switching
    // the model does not change it.
    let azimuth_rad = std::f64::consts::TAU * rng.random::<f64>();
    ManeuverErrorDraw {
        magnitude_z,
        elevation_rad: elevation_from_normals(&s.maneuver_direction, n1, n2),
        azimuth_rad,
    }
}

/// Draw the space-weather factors of a trial: lognormal with median 1
/// ([`SpaceWeatherErrorSettings`]), from the trial's own stream.
pub fn draw_flux_scale(s: &SpaceWeatherErrorSettings, seed: u64, trial: u64) -> FluxScale {
    if s.is_off() {
        return FluxScale::NOMINAL;
    }
    s.draw(&mut trial_rng(seed, trial, RandomSource::SpaceWeather))
}

fn draw_kicks(s: &McSettings, seed: u64, trial: u64, arc: Duration) -> Vec<StochasticKick> {
    let st = &s.stochastic_acceleration;
    let schedule = kick_schedule(st, arc);
    if schedule.is_empty() {
        return Vec::new();
    }
    let q = spectral_density_km2_s3(st);
    let mut rng = trial_rng(seed, trial, RandomSource::StochasticAcceleration);
    schedule
        .into_iter()
        .map(|(offset, interval)| {
            let w = sample_kick(&mut rng, q, interval.to_seconds());
            let dr: Vector3<f64> = w.fixed_rows::<3>(0).into();
            StochasticKick {
                offset,
                interval,
                delta_position_km: if st.kicks.moves_position() {
                    dr
                } else {
                    Vector3::zeros()
                },
                delta_velocity_kms: w.fixed_rows::<3>(3).into(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const N: u64 = 20_000;
    const K_SIGMA: f64 = 4.5;

    fn arc() -> Duration {
        Duration::from_seconds(108_621.809)
    }

    #[test]
    fn cd_cr_statistics_are_table_3() {
        let model = McModel::new(McSettings::default()).unwrap();
        let plans: Vec<_> = (0..N).map(|i| model.plan(i, arc()).unwrap()).collect();
        let n = N as f64;
        for (values, mean0, sd0) in [
            (plans.iter().map(|p| p.cd).collect::<Vec<_>>(), 2.1, 0.21),
            (plans.iter().map(|p| p.cr).collect::<Vec<_>>(), 0.75, 0.1),
        ] {
            let mean = values.iter().sum::<f64>() / n;
            let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            assert!(
                (mean - mean0).abs() < K_SIGMA * sd0 / n.sqrt(),
                "mean {mean}"
            );
            assert!(
                (sd - sd0).abs() < K_SIGMA * sd0 / (2.0 * n).sqrt(),
                "sd {sd}"
            );
        }
    }

    #[test]
    fn truncation_keeps_draws_physical() {
        let mut s = McSettings::default();
        s.cr.sigma = 1.0;
        let model = McModel::new(s).unwrap();
        for i in 0..2000 {
            let p = model.plan(i, arc()).unwrap();
            assert!((0.0..=2.0).contains(&p.cr));
        }
    }

    #[test]
    fn switching_one_source_off_leaves_the_others_unchanged() {
        let full = McModel::new(McSettings::default()).unwrap();
        let mut s = McSettings::default();
        s.cd.enabled = false;
        s.initial_state.enabled = false;
        let part = McModel::new(s).unwrap();
        for i in 0..20 {
            let a = full.plan(i, arc()).unwrap();
            let b = part.plan(i, arc()).unwrap();
            assert_eq!(b.cd, 2.1);
            assert_eq!(b.initial_delta_position_km, Vector3::zeros());
            assert_eq!(a.cr, b.cr);
            assert_eq!(a.maneuver, b.maneuver);
            assert_eq!(a.kicks, b.kicks);
        }
    }

    #[test]
    fn flux_scale_is_lognormal_with_the_given_sigma() {
        let mut s = McSettings::default();
        assert_eq!(
            McModel::new(s.clone())
                .unwrap()
                .plan(3, arc())
                .unwrap()
                .flux_scale,
            FluxScale::NOMINAL
        );
        s.space_weather.f107_scale_sigma = 0.2;
        s.space_weather.ap_scale_sigma = 0.3;
        let model = McModel::new(s).unwrap();
        let n = N as f64;
        let plans: Vec<_> = (0..N).map(|i| model.plan(i, arc()).unwrap()).collect();
        for (logs, sd0) in [
            (
                plans
                    .iter()
                    .map(|p| p.flux_scale.f107.ln())
                    .collect::<Vec<_>>(),
                0.2,
            ),
            (
                plans
                    .iter()
                    .map(|p| p.flux_scale.ap.ln())
                    .collect::<Vec<_>>(),
                0.3,
            ),
        ] {
            let mean = logs.iter().sum::<f64>() / n;
            let sd = (logs.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            assert!(mean.abs() < K_SIGMA * sd0 / n.sqrt(), "mean of ln {mean}");
            assert!(
                (sd - sd0).abs() < K_SIGMA * sd0 / (2.0 * n).sqrt(),
                "sd of ln {sd}"
            );
        }
        // The other sources' draws do not move when the factors are switched on.
        let plain = McModel::new(McSettings::default()).unwrap();
        let a = plain.plan(11, arc()).unwrap();
        let b = model.plan(11, arc()).unwrap();
        assert_eq!(
            (a.cd, a.cr, &a.maneuver, &a.kicks),
            (b.cd, b.cr, &b.maneuver, &b.kicks)
        );
    }

    #[test]
    fn plan_is_a_function_of_seed_and_trial_only() {
        let model = McModel::new(McSettings::default()).unwrap();
        let a = model.plan(17, arc()).unwrap();
        // Drawing other trials first does not change trial 17.
        for i in 0..5 {
            model.plan(i, arc()).unwrap();
        }
        assert_eq!(model.plan(17, arc()).unwrap(), a);
        assert_eq!(a.kicks.len(), 2);
        assert_ne!(model.plan(18, arc()).unwrap(), a);
    }
}
