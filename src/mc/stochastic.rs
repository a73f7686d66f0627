//! Stochastic accelerations: the random-walk process of the paper's equations 3-4,
//! after Carpenter and D'Souza (Navigation Filter Best Practices, NASA/TP-2018-219822).
//!
//! # The process
//! An unmodelled acceleration `a(t)` is white noise with per-axis power spectral
//! density `q` (km^2/s^3): `E[a_i(t) a_j(s)] = q delta_ij delta(t - s)`. Integrated
//! twice it moves the state error `x = (dr, dv)` as a double integrator,
//! `dx/dt = A x + B a` with `A = [[0, I], [0, 0]]`, `B = [0, I]^T`, whose transition
//! matrix is `Phi(dt) = [[I, dt I], [0, I]]`. Over one interval the error therefore
//! evolves as equation 3,
//!
//! ```text
//! x(t + dt) = Phi(dt) x(t) + w,   w = integral_0^dt Phi(dt - s) B a(t + s) ds,
//! Cov(w) = q integral_0^dt [[tau^2, tau], [tau, 1]] d tau (x) I_3
//!        = q [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]].
//! ```
//!
//! Its lower Cholesky factor is equation 4 times `sqrt(q)`:
//! `S(dt) = [[sqrt(3 dt^3)/3 I, 0], [sqrt(3 dt)/2 I, sqrt(dt)/2 I]]`
//! (check: `(sqrt(3 dt^3)/3)^2 = dt^3/3`, `sqrt(3 dt)/2 * sqrt(3 dt^3)/3 = dt^2/2`,
//! `3 dt/4 + dt/4 = dt`). A kick is `w = sqrt(q) S(dt) n` with `n ~ N(0, I_6)`,
//! applied instantaneously to position and velocity at the end of each interval, in
//! EME2000 axes.
//!
//! # The intensity
//! Table 3 quotes the intensity as "1e-06 km/s^2 RSS". An acceleration sigma becomes
//! a spectral density only with a reference time. GMAT, the paper's tool, makes the
//! same step in its `StateNoiseCompensation` process noise (`SNCProcessNoise::
//! GetProcessNoise`: `Q = sigma^2 [[dt^3/3, dt^2/2], [dt^2/2, dt]]` per axis with
//! `AccelNoiseSigma` in km/s^2 and `dt` in seconds), that is `q = sigma^2 * 1 s`: the
//! sigma is that of the acceleration averaged over one second (white noise averaged
//! over `T` has variance `q / T`). "RSS" spreads the intensity equally over the three
//! axes, `sigma_RSS^2 = 3 sigma_axis^2`, hence
//!
//! ```text
//! q = sigma_RSS^2 / 3 * (1 s) = (1e-6)^2 / 3 km^2/s^3 = 3.33e-13 km^2/s^3 per axis.
//! ```
//!
//! With `dt = 12 h = 43200 s` one kick has per-axis sigmas `sqrt(q dt) = 1.20e-4 km/s`
//! and `sqrt(q dt^3 / 3) = 2.99 km`. These are large next to the other error
//! sources (the maneuver magnitude sigma is 2.93e-4 km/s), so the scaling is kept a
//! setting (`intensity_rss_kms2`) and the position part can be switched off
//! (`kicks = "velocity"`, the default: velocity changes only, as the paper's prose puts
//! it; `kicks = "equation-4"` applies the full factor).

use hifitime::Duration;
use nalgebra::{Matrix6, Vector3, Vector6};
use rand::Rng;
use rand_distr::StandardNormal;

use crate::schema::montecarlo::StochasticAccelerationSettings;

/// One instantaneous change of the state, EME2000.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StochasticKick {
    /// When to apply it, counted from the start of the post-burn arc.
    pub offset: Duration,
    /// Length of the interval whose noise it carries.
    pub interval: Duration,
    /// Position change, km.
    pub delta_position_km: Vector3<f64>,
    /// Velocity change, km/s.
    pub delta_velocity_kms: Vector3<f64>,
}

/// Per-axis spectral density `q = sigma_RSS^2 / 3` (km^2/s^3, reference time 1 s).
pub fn spectral_density_km2_s3(settings: &StochasticAccelerationSettings) -> f64 {
    settings.intensity_rss_kms2.powi(2) / 3.0
}

/// Equation 4: the lower Cholesky factor `S(dt)` of the unit-intensity random-walk
/// covariance over `dt_s` seconds.
pub fn random_walk_factor(dt_s: f64) -> Matrix6<f64> {
    let p = (3.0 * dt_s.powi(3)).sqrt() / 3.0;
    let c = (3.0 * dt_s).sqrt() / 2.0;
    let v = dt_s.sqrt() / 2.0;
    let mut s = Matrix6::zeros();
    for i in 0..3 {
        s[(i, i)] = p;
        s[(i + 3, i)] = c;
        s[(i + 3, i + 3)] = v;
    }
    s
}

/// The closed-form covariance `q [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]]`.
pub fn random_walk_covariance(q_km2_s3: f64, dt_s: f64) -> Matrix6<f64> {
    let mut c = Matrix6::zeros();
    for i in 0..3 {
        c[(i, i)] = q_km2_s3 * dt_s.powi(3) / 3.0;
        c[(i, i + 3)] = q_km2_s3 * dt_s.powi(2) / 2.0;
        c[(i + 3, i)] = q_km2_s3 * dt_s.powi(2) / 2.0;
        c[(i + 3, i + 3)] = q_km2_s3 * dt_s;
    }
    c
}

/// Draw one kick `w = sqrt(q) S(dt) n` (position km, velocity km/s).
pub fn sample_kick<R: Rng + ?Sized>(rng: &mut R, q_km2_s3: f64, dt_s: f64) -> Vector6<f64> {
    let n = Vector6::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
    random_walk_factor(dt_s) * n * q_km2_s3.sqrt()
}

/// The kick epochs over an arc: every `interval_h` after the arc start while inside
/// the arc, plus (optionally) a last kick at the arc end for the partial interval.
/// Returns `(offset, interval)` pairs.
pub fn kick_schedule(
    settings: &StochasticAccelerationSettings,
    arc: Duration,
) -> Vec<(Duration, Duration)> {
    let arc_s = arc.to_seconds();
    let dt_s = settings.interval_h * 3600.0;
    if !settings.enabled || arc_s <= 0.0 || dt_s <= 0.0 {
        return Vec::new();
    }
    // A microsecond of slack so that an arc of exactly k intervals gets k kicks.
    let full = ((arc_s + 1e-6) / dt_s).floor() as u64;
    let mut out: Vec<(Duration, Duration)> = (1..=full)
        .map(|k| {
            (
                Duration::from_seconds(k as f64 * dt_s),
                Duration::from_seconds(dt_s),
            )
        })
        .collect();
    let rest_s = arc_s - full as f64 * dt_s;
    if settings.final_partial_kick && rest_s > 1e-6 {
        out.push((arc, Duration::from_seconds(rest_s)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mc::rng::{trial_rng, RandomSource};

    const N: usize = 20_000;
    /// Standard errors allowed per element (see covariance.rs for the Wishart bound).
    const K_SIGMA: f64 = 4.5;
    const DT_S: f64 = 43_200.0;

    #[test]
    fn factor_reproduces_closed_form_covariance() {
        let s = random_walk_factor(DT_S);
        let c = random_walk_covariance(1.0, DT_S);
        let d = s * s.transpose() - c;
        for i in 0..6 {
            for j in 0..6 {
                let scale = (c[(i, i)] * c[(j, j)]).sqrt();
                assert!((d[(i, j)] / scale).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn default_scaling_numbers_in_the_docs() {
        let q = spectral_density_km2_s3(&StochasticAccelerationSettings::default());
        assert!((q - 1e-12 / 3.0).abs() < 1e-27);
        assert!(((q * DT_S).sqrt() - 1.2e-4).abs() < 1e-9);
        assert!(((q * DT_S.powi(3) / 3.0).sqrt() - 2.993).abs() < 1e-3);
    }

    fn sample_cov(draws: &[Vector6<f64>]) -> Matrix6<f64> {
        let n = draws.len() as f64;
        let mean = draws.iter().sum::<Vector6<f64>>() / n;
        let mut c = Matrix6::zeros();
        for d in draws {
            c += (d - mean) * (d - mean).transpose();
        }
        c / (n - 1.0)
    }

    fn assert_cov_close(sample: &Matrix6<f64>, exact: &Matrix6<f64>, n: usize) {
        let n = n as f64;
        for i in 0..6 {
            for j in 0..=i {
                let se =
                    ((exact[(i, j)].powi(2) + exact[(i, i)] * exact[(j, j)]) / (n - 1.0)).sqrt();
                assert!(
                    (sample[(i, j)] - exact[(i, j)]).abs() < K_SIGMA * se,
                    "[{i}][{j}] {} vs {}",
                    sample[(i, j)],
                    exact[(i, j)]
                );
            }
        }
    }

    #[test]
    fn one_kick_has_the_random_walk_covariance() {
        let q = 1e-12 / 3.0;
        let mut rng = trial_rng(3, 0, RandomSource::StochasticAcceleration);
        let draws: Vec<_> = (0..N).map(|_| sample_kick(&mut rng, q, DT_S)).collect();
        assert_cov_close(&sample_cov(&draws), &random_walk_covariance(q, DT_S), N);
    }

    #[test]
    fn two_kicks_propagated_by_phi_equal_one_walk_over_twice_the_time() {
        // Equation 3 with x(0) = 0: x(2 dt) = Phi(dt) w1 + w2 must have the covariance
        // of a single walk over 2 dt (white noise has independent increments).
        let q = 1e-12 / 3.0;
        let mut phi = Matrix6::identity();
        for i in 0..3 {
            phi[(i, i + 3)] = DT_S;
        }
        let mut rng = trial_rng(4, 0, RandomSource::StochasticAcceleration);
        let draws: Vec<_> = (0..N)
            .map(|_| {
                let w1 = sample_kick(&mut rng, q, DT_S);
                let w2 = sample_kick(&mut rng, q, DT_S);
                phi * w1 + w2
            })
            .collect();
        assert_cov_close(
            &sample_cov(&draws),
            &random_walk_covariance(q, 2.0 * DT_S),
            N,
        );
    }

    #[test]
    fn schedule_every_12_h() {
        let mut s = StochasticAccelerationSettings::default();
        // The paper's post-burn arc: 07 Aug 2022 05:11:09 to 08 Aug 2022 11:21:30.809 UTC.
        let arc = Duration::from_seconds(108_621.809);
        let k = kick_schedule(&s, arc);
        assert_eq!(k.len(), 2);
        assert_eq!(k[0].0, Duration::from_seconds(43_200.0));
        assert_eq!(k[1].0, Duration::from_seconds(86_400.0));
        s.final_partial_kick = true;
        let k = kick_schedule(&s, arc);
        assert_eq!(k.len(), 3);
        assert_eq!(k[2].0, arc);
        assert!((k[2].1.to_seconds() - 22_221.809).abs() < 1e-6);
        // Exactly two intervals: two kicks, the last one at the arc end.
        assert_eq!(kick_schedule(&s, Duration::from_seconds(86_400.0)).len(), 2);
        s.enabled = false;
        assert!(kick_schedule(&s, arc).is_empty());
    }
}
