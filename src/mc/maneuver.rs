//! Maneuver execution errors: magnitude (equations 1-2) and direction (Figure 2).
//!
//! **Magnitude.** The executed delta-V magnitude is `|dv| + eps`, with
//! `eps ~ N(0, sigma_mag)` and, from equations 1-2 and Table 3,
//! `sigma_mag = eps_flat + 0.025 |dv_planned|`, `eps_flat = 1.33e-4 km/s`
//! (2.93e-4 km/s for the paper's 6.4 m/s burn). Because the planned delta-V is
//! only known after targeting, a trial stores the standard normal deviate `z`
//! and the error is `eps = z sigma_mag(|dv_planned|)`. A realised magnitude below
//! zero (possible only for burns of a few `eps_flat`, `z < -|dv| / sigma_mag`) is
//! clamped to zero: a thruster cannot deliver a negative impulse along its axis.
//!
//! **Direction.** The executed direction is the planned unit vector `u` turned by the
//! cone ("elevation") angle `theta` towards the azimuth `phi` measured in the plane
//! normal to `u`:
//! `u' = cos(theta) u + sin(theta) (cos(phi) e1 + sin(phi) e2)`, with `(e1, e2, u)` a
//! right-handed orthonormal triad. The paper gives the elevation a 1.0 deg 1-sigma
//! normal distribution and the azimuth a uniform one on `[0, 2 pi)`; read literally
//! (the default, [`ConeAngleModel::Normal`]) the signed elevation is `N(0, sigma)`,
//! and since `(-theta, phi)` and `(theta, phi + pi)` are the same direction, the cone
//! angle is half-normal with `E[theta^2] = sigma^2`. The alternative
//! [`ConeAngleModel::Rayleigh`] treats 1 deg as the per-axis pointing sigma, giving
//! `E[theta^2] = 2 sigma^2`.
//!
//! **Finite burns.** For a finite burn the same error is returned as a factor on the
//! delta-V magnitude, to be applied to the burn duration (a short burn's delta-V is
//! proportional to its duration; for the paper's 6.4 m/s on 4356 kg the rocket
//! equation's curvature is 1e-3 of the error itself) or to the thrust scale factor,
//! and a rotated thrust direction.

use nalgebra::Vector3;

use crate::schema::montecarlo::{ConeAngleModel, DirectionErrorSettings, MagnitudeErrorSettings};

/// The random part of one maneuver's execution error, drawn before targeting.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ManeuverErrorDraw {
    /// Standard normal deviate of the magnitude error (0 when the error is off).
    pub magnitude_z: f64,
    /// Signed elevation (cone) angle, rad (0 when the error is off).
    pub elevation_rad: f64,
    /// Azimuth of the tilt about the planned direction, rad, in `[0, 2 pi)`.
    pub azimuth_rad: f64,
}

/// The error of a finite burn, ready to apply.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FiniteBurnError {
    /// Executed over planned delta-V magnitude, >= 0.
    pub magnitude_scale: f64,
    /// Executed thrust direction (unit vector, same frame as the planned one).
    pub thrust_direction: Vector3<f64>,
}

/// 1-sigma of the magnitude error for a planned delta-V, km/s (equations 1-2).
pub fn magnitude_sigma_kms(model: &MagnitudeErrorSettings, planned_dv_kms: f64) -> f64 {
    if !model.enabled {
        return 0.0;
    }
    model.sigma_flat_kms + model.sigma_fraction_of_planned * planned_dv_kms.abs()
}

/// Draw the elevation angle (rad) from a standard normal and a second, independent
/// one (used by the Rayleigh model only).
pub fn elevation_from_normals(model: &DirectionErrorSettings, n1: f64, n2: f64) -> f64 {
    if !model.enabled {
        return 0.0;
    }
    let sigma_rad = model.sigma_elevation_deg.to_radians();
    match model.cone_model {
        ConeAngleModel::Normal => sigma_rad * n1,
        // The length of a 2-D normal vector of per-axis sigma is Rayleigh(sigma).
        ConeAngleModel::Rayleigh => sigma_rad * n1.hypot(n2),
    }
}

/// A right-handed orthonormal pair `(e1, e2)` normal to the unit vector `u`, chosen
/// deterministically: `e1` is along `u x Z` (EME2000 Z), or `u x X` when `u` is
/// within 1e-3 rad of Z.
pub fn normal_basis(u: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let z = Vector3::z();
    let helper = if u.cross(&z).norm() > 1e-3 {
        z
    } else {
        Vector3::x()
    };
    let e1 = u.cross(&helper).normalize();
    let e2 = u.cross(&e1);
    (e1, e2)
}

/// Turn the unit vector `u` by `elevation_rad` towards `azimuth_rad`.
pub fn tilt(u: &Vector3<f64>, elevation_rad: f64, azimuth_rad: f64) -> Vector3<f64> {
    let (e1, e2) = normal_basis(u);
    let (s, c) = elevation_rad.sin_cos();
    let (sa, ca) = azimuth_rad.sin_cos();
    c * u + s * (ca * e1 + sa * e2)
}

impl ManeuverErrorDraw {
    /// Executed delta-V magnitude for a planned one, km/s, clamped at zero.
    pub fn executed_magnitude_kms(&self, model: &MagnitudeErrorSettings, planned_kms: f64) -> f64 {
        (planned_kms + self.magnitude_z * magnitude_sigma_kms(model, planned_kms)).max(0.0)
    }

    /// Apply both errors to an impulsive delta-V vector (any frame), km/s.
    /// A zero planned vector is returned unchanged (it has no direction to tilt).
    pub fn apply_to_delta_v(
        &self,
        magnitude: &MagnitudeErrorSettings,
        planned_dv_kms: &Vector3<f64>,
    ) -> Vector3<f64> {
        let norm = planned_dv_kms.norm();
        if norm == 0.0 {
            return *planned_dv_kms;
        }
        let u = planned_dv_kms / norm;
        tilt(&u, self.elevation_rad, self.azimuth_rad)
            * self.executed_magnitude_kms(magnitude, norm)
    }

    /// The same errors for a finite burn of planned delta-V `planned_dv_kms` along the
    /// unit thrust direction `thrust_direction`.
    pub fn for_finite_burn(
        &self,
        magnitude: &MagnitudeErrorSettings,
        planned_dv_kms: f64,
        thrust_direction: &Vector3<f64>,
    ) -> FiniteBurnError {
        let magnitude_scale = if planned_dv_kms > 0.0 {
            self.executed_magnitude_kms(magnitude, planned_dv_kms) / planned_dv_kms
        } else {
            1.0
        };
        let u = thrust_direction.normalize();
        FiniteBurnError {
            magnitude_scale,
            thrust_direction: tilt(&u, self.elevation_rad, self.azimuth_rad),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mc::plan::draw_maneuver_error;
    use crate::schema::montecarlo::McSettings;
    use std::f64::consts::{FRAC_2_PI, PI};

    /// Number of draws for the statistics.
    const N: u64 = 20_000;
    /// Bound in standard errors of each checked sample statistic (4.5 sigma: a chance
    /// failure has probability below 1e-5 per check; the seed is fixed anyway).
    const K_SIGMA: f64 = 4.5;

    fn draws(settings: &McSettings) -> Vec<ManeuverErrorDraw> {
        (0..N)
            .map(|i| draw_maneuver_error(settings, 11, i))
            .collect()
    }

    #[test]
    fn magnitude_sigma_is_equation_1_2() {
        let m = MagnitudeErrorSettings::default();
        // Table 3: 1.33e-4 km/s + 2.5 % of the planned 0.0064 km/s = 2.93e-4 km/s.
        assert!((magnitude_sigma_kms(&m, 0.0064) - 2.93e-4).abs() < 1e-15);
    }

    #[test]
    fn magnitude_error_statistics() {
        let s = McSettings::default();
        let planned = Vector3::new(0.0064, 0.0, 0.0);
        let sigma = magnitude_sigma_kms(&s.maneuver_magnitude, 0.0064);
        let err: Vec<f64> = draws(&s)
            .iter()
            .map(|d| d.apply_to_delta_v(&s.maneuver_magnitude, &planned).norm() - 0.0064)
            .collect();
        let n = N as f64;
        let mean = err.iter().sum::<f64>() / n;
        let sd = (err.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        // Standard error of a sample mean sigma/sqrt(n); of a sample sd sigma/sqrt(2n).
        assert!(mean.abs() < K_SIGMA * sigma / n.sqrt(), "mean {mean}");
        assert!(
            (sd - sigma).abs() < K_SIGMA * sigma / (2.0 * n).sqrt(),
            "sd {sd}"
        );
    }

    fn cone_stats(s: &McSettings) -> (f64, f64, f64, f64) {
        let u = Vector3::new(0.3, -0.5, 0.8).normalize();
        let (e1, e2) = normal_basis(&u);
        let mut sum_t2 = 0.0;
        let mut sum_t = 0.0;
        let mut sum_cos = 0.0;
        let mut sum_sin = 0.0;
        for d in draws(s) {
            let f = d.for_finite_burn(&s.maneuver_magnitude, 0.0064, &u);
            let w = f.thrust_direction;
            assert!((w.norm() - 1.0).abs() < 1e-14);
            // atan2 keeps full precision for small angles (acos does not).
            let theta = w.cross(&u).norm().atan2(w.dot(&u));
            // The geometric angle to the planned direction is |elevation|.
            assert!((theta - d.elevation_rad.abs()).abs() < 1e-14);
            sum_t2 += theta * theta;
            sum_t += theta;
            // Azimuth of the tilt, as seen in the normal plane.
            if theta > 1e-9 {
                let p = (w - w.dot(&u) * u).normalize();
                sum_cos += p.dot(&e1);
                sum_sin += p.dot(&e2);
            }
        }
        let n = N as f64;
        (sum_t2 / n, sum_t / n, sum_cos / n, sum_sin / n)
    }

    #[test]
    fn direction_error_normal_model_statistics() {
        let s = McSettings::default();
        let sigma = 1f64.to_radians();
        let n = N as f64;
        let (m_t2, m_t, m_cos, m_sin) = cone_stats(&s);
        // theta = |N(0, sigma)|: E theta^2 = sigma^2, Var theta^2 = 2 sigma^4;
        // E theta = sigma sqrt(2/pi), Var theta = sigma^2 (1 - 2/pi).
        assert!((m_t2 - sigma * sigma).abs() < K_SIGMA * sigma * sigma * (2.0 / n).sqrt());
        let se_t = sigma * ((1.0 - FRAC_2_PI) / n).sqrt();
        assert!((m_t - sigma * FRAC_2_PI.sqrt()).abs() < K_SIGMA * se_t);
        // A uniform azimuth: E cos = E sin = 0, Var = 1/2.
        assert!(m_cos.abs() < K_SIGMA * (0.5 / n).sqrt());
        assert!(m_sin.abs() < K_SIGMA * (0.5 / n).sqrt());
    }

    #[test]
    fn direction_error_rayleigh_model_statistics() {
        let mut s = McSettings::default();
        s.maneuver_direction.cone_model = ConeAngleModel::Rayleigh;
        let sigma = 1f64.to_radians();
        let n = N as f64;
        let (m_t2, m_t, _, _) = cone_stats(&s);
        // Rayleigh(sigma): theta^2 / sigma^2 ~ chi^2_2, so E theta^2 = 2 sigma^2 and
        // Var theta^2 = 4 sigma^4; E theta = sigma sqrt(pi/2), Var = (4 - pi)/2 sigma^2.
        assert!((m_t2 - 2.0 * sigma * sigma).abs() < K_SIGMA * 2.0 * sigma * sigma / n.sqrt());
        let se_t = sigma * ((4.0 - PI) / 2.0 / n).sqrt();
        assert!((m_t - sigma * (PI / 2.0).sqrt()).abs() < K_SIGMA * se_t);
    }

    #[test]
    fn disabled_errors_leave_the_burn_unchanged_and_magnitude_clamps() {
        let mut s = McSettings::default();
        s.maneuver_magnitude.enabled = false;
        s.maneuver_direction.enabled = false;
        let planned = Vector3::new(1e-3, 2e-3, -3e-3);
        for d in draws(&s).iter().take(10) {
            assert_eq!(d.apply_to_delta_v(&s.maneuver_magnitude, &planned), planned);
        }
        let d = ManeuverErrorDraw {
            magnitude_z: -5.0,
            ..Default::default()
        };
        let m = MagnitudeErrorSettings::default();
        // 1e-4 km/s planned, sigma = 1.355e-4: -5 sigma would be negative; clamped.
        assert_eq!(d.executed_magnitude_kms(&m, 1e-4), 0.0);
    }

    #[test]
    fn basis_is_orthonormal_and_right_handed() {
        for u in [
            Vector3::z(),
            Vector3::new(1.0, 2.0, 3.0).normalize(),
            -Vector3::x(),
        ] {
            let (e1, e2) = normal_basis(&u);
            assert!(e1.dot(&u).abs() < 1e-15 && e2.dot(&u).abs() < 1e-15);
            assert!((e1.norm() - 1.0).abs() < 1e-15 && (e2.norm() - 1.0).abs() < 1e-15);
            assert!((e1.cross(&e2) - u).norm() < 1e-15);
        }
    }
}
