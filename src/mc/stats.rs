//! Statistics of Monte Carlo outcomes: scalar summaries, the sample-size rule of
//! section 3.2, and RIC dispersions about a nominal final state.
//!
//! # Sample size
//! To estimate a mean to within `E` with confidence `1 - alpha` when the outcome has
//! standard deviation `sigma`, `n = ceil((z sigma / E)^2)` with `z` the two-sided
//! normal quantile. The paper: `z = 2.807` (99.5 %), `sigma = 0.1207 km` (orbit
//! radius, from a 200-trial pilot), `E = 10 m`: `(2.807 * 0.1207 / 0.010)^2 = 1147.9`,
//! so 1148 trials; the paper rounded up to 1200.
//!
//! # Curvilinear RIC offsets
//! The nominal's axes are radial `R = r / |r|`, cross-track `C = (r x v) / |r x v|`,
//! in-track `I = C x R` (section 3.2). A straight-line difference `r_trial - r_nom`
//! projected on them is a poor measure of a dispersion that is mostly along the
//! orbit: a trial `s` km ahead on the same circular orbit of radius `a` sits
//! `a (1 - cos(s / a)) = s^2 / (2 a)` km *below* the nominal's tangent, so an in-track
//! spread of 2,500 km bends into a banana with a spurious radial spread of hundreds
//! of km, and the velocity, rotated by `s / a`, shows a spurious radial component.
//! The offsets here are curvilinear (cylindrical about the nominal orbit normal):
//!
//! ```text
//! dR = |r| - |r_nom|                                   (radius difference)
//! dI = |r_nom| atan2(r . I, r . R)                     (arc along the nominal orbit)
//! dC = |r_nom| asin(r . C / |r|)                       (arc out of the nominal plane)
//! ```
//!
//! and the velocity offset compares the trial's velocity in the axes carried to the
//! trial's own position, `R' = r / |r|`, `C'` = the nominal `C` made normal to `R'`,
//! `I' = C' x R'`, with the nominal velocity in the nominal axes:
//! `dv = (v . R', v . I', v . C') - (v_nom . R, v_nom . I, v_nom . C)`. A trial on the
//! nominal orbit, only ahead or behind, then has zero offsets but `dI`; for small
//! offsets the definitions agree with the rectilinear ones to first order.
//!
//! # "1-sigma position magnitude"
//! The paper's "0.528 km 1-sigma in position magnitude" can mean two things, both
//! given by [`RicDispersion`]:
//! - `rss_sigma_km`: the RSS of the three component standard deviations,
//!   `sqrt(sigma_R^2 + sigma_I^2 + sigma_C^2) = sqrt(trace Cov(dr))`, the RMS distance
//!   of a trial from the mean final position (the usual "1-sigma position" of a
//!   covariance);
//! - `magnitude_sigma_km`: the standard deviation of the scalar `|dr|` over the
//!   trials, which is smaller (for an isotropic 3-D normal about 0.67 of the
//!   per-component sigma against sqrt(3) for the RSS) and depends on the bias.
//!
//! The same pair is given for velocity.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::{ApsisError, Result};

/// Offsets `(dr_ric_km, dv_ric_kms)` of one final state from the nominal, RIC axes.
pub type RicOffset = (Vector3<f64>, Vector3<f64>);

/// Mean, sample standard deviation (n - 1) and percentiles of a scalar outcome.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Number of values.
    pub count: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (divisor n - 1; 0 for a single value).
    pub std_dev: f64,
    /// Smallest value.
    pub min: f64,
    /// 1st percentile (a tail a requirement is judged on).
    pub p01: f64,
    /// 5th percentile.
    pub p05: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest value.
    pub max: f64,
}

/// Arithmetic mean; `None` for an empty slice.
pub fn mean(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        None
    } else {
        Some(values.iter().sum::<f64>() / values.len() as f64)
    }
}

/// Sample standard deviation with the n - 1 divisor (two-pass); `None` if empty.
pub fn std_dev(values: &[f64]) -> Option<f64> {
    let m = mean(values)?;
    if values.len() < 2 {
        return Some(0.0);
    }
    let ss: f64 = values.iter().map(|v| (v - m).powi(2)).sum();
    Some((ss / (values.len() - 1) as f64).sqrt())
}

/// Percentile `p` (0 to 100) of sorted values, by linear interpolation between
/// closest ranks (Hyndman and Fan 1996 definition 7, NumPy's default):
/// Unbiased sample covariance `sum (x_i - m)(x_i - m)^T / (n - 1)` of six-vectors
/// about their sample mean `m`; `None` for fewer than two samples. Two passes (mean,
/// then deviations), so a dispersion of metres about a state of 7000 km keeps its
/// digits.
pub fn sample_covariance6(samples: &[Vector6<f64>]) -> Option<Matrix6<f64>> {
    if samples.len() < 2 {
        return None;
    }
    let n = samples.len() as f64;
    let mean = samples.iter().sum::<Vector6<f64>>() / n;
    let sum = samples.iter().fold(Matrix6::zeros(), |acc, x| {
        let d = x - mean;
        acc + d * d.transpose()
    });
    Some(sum / (n - 1.0))
}

/// rank `h = (n - 1) p / 100`, value `x[floor h] + (h - floor h) (x[floor h + 1] - x[floor h])`.
pub fn percentile_sorted(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() || !(0.0..=100.0).contains(&p) {
        return None;
    }
    let h = (sorted.len() - 1) as f64 * p / 100.0;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// Summarise a set of scalar outcomes. Fails on an empty set or a non-finite value
/// (naming its index), so no NaN reaches a report.
pub fn summarize(what: &str, values: &[f64]) -> Result<Summary> {
    if values.is_empty() {
        return Err(ApsisError::invalid(
            what,
            "values",
            "[]",
            "no values to summarise",
        ));
    }
    if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(ApsisError::invalid(
            what,
            format!("values[{i}]"),
            v,
            "must be finite",
        ));
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let pct = |p| percentile_sorted(&sorted, p).unwrap_or(f64::NAN);
    Ok(Summary {
        count: values.len(),
        mean: mean(values).unwrap_or(f64::NAN),
        std_dev: std_dev(values).unwrap_or(f64::NAN),
        min: sorted[0],
        p01: pct(1.0),
        p05: pct(5.0),
        p50: pct(50.0),
        p95: pct(95.0),
        max: sorted[sorted.len() - 1],
    })
}

/// The sample-size rule `n = ceil((z sigma / E)^2)`.
pub fn required_trials(z: f64, sigma_km: f64, precision_km: f64) -> Result<u64> {
    const CONTEXT: &str = "sample size rule";
    if !(z.is_finite() && z > 0.0) {
        return Err(ApsisError::invalid(
            CONTEXT,
            "z",
            z,
            "must be finite and > 0",
        ));
    }
    if !(sigma_km.is_finite() && sigma_km >= 0.0) {
        return Err(ApsisError::invalid(
            CONTEXT,
            "sigma_km",
            sigma_km,
            "must be finite and >= 0",
        ));
    }
    if !(precision_km.is_finite() && precision_km > 0.0) {
        return Err(ApsisError::invalid(
            CONTEXT,
            "precision_km",
            precision_km,
            "must be finite and > 0",
        ));
    }
    let n = (z * sigma_km / precision_km).powi(2).ceil();
    if n > 1e15 {
        return Err(ApsisError::invalid(
            CONTEXT,
            "sigma_km",
            sigma_km,
            "gives an absurd sample size",
        ));
    }
    Ok((n as u64).max(1))
}

/// Rotation from EME2000 to the RIC axes of the state `(r, v)`: rows are R, I, C.
/// Fails for a degenerate state (zero radius or rectilinear motion).
pub fn eme2000_to_ric(
    position_km: &Vector3<f64>,
    velocity_kms: &Vector3<f64>,
) -> Result<Matrix3<f64>> {
    // Rows R, I, C: the transpose of the column axes of `frames::local`.
    Ok(crate::frames::local::ric_axes(position_km, velocity_kms)?.transpose())
}

/// Curvilinear offsets `(dr_ric_km, dv_ric_kms)` of a final state from the nominal
/// one (module docs). Fails for a degenerate nominal state.
pub fn ric_offset(
    nominal_position_km: &Vector3<f64>,
    nominal_velocity_kms: &Vector3<f64>,
    position_km: &Vector3<f64>,
    velocity_kms: &Vector3<f64>,
) -> Result<RicOffset> {
    let m = eme2000_to_ric(nominal_position_km, nominal_velocity_kms)?;
    let (radius_nom, radius) = (nominal_position_km.norm(), position_km.norm());
    let local = m * position_km;
    let dr = Vector3::new(
        radius - radius_nom,
        radius_nom * local.y.atan2(local.x),
        radius_nom * (local.z / radius).clamp(-1.0, 1.0).asin(),
    );
    // The nominal's axes carried to the trial's position.
    let r_hat = position_km / radius;
    let c_nom: Vector3<f64> = m.row(2).transpose();
    let c_hat = (c_nom - r_hat * r_hat.dot(&c_nom)).normalize();
    let i_hat = c_hat.cross(&r_hat);
    let dv = Vector3::new(
        velocity_kms.dot(&r_hat),
        velocity_kms.dot(&i_hat),
        velocity_kms.dot(&c_hat),
    ) - m * nominal_velocity_kms;
    Ok((dr, dv))
}

/// Dispersion of RIC offsets over the trials.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RicDispersion {
    /// Mean position offset (R, I, C), km.
    pub mean_position_km: Vector3<f64>,
    /// 1-sigma of each position component (R, I, C), km.
    pub sigma_position_km: Vector3<f64>,
    /// RSS of the component sigmas, km.
    pub rss_sigma_position_km: f64,
    /// Standard deviation of |dr|, km.
    pub magnitude_sigma_position_km: f64,
    /// Mean velocity offset (R, I, C), km/s.
    pub mean_velocity_kms: Vector3<f64>,
    /// 1-sigma of each velocity component (R, I, C), km/s.
    pub sigma_velocity_kms: Vector3<f64>,
    /// RSS of the component sigmas, km/s.
    pub rss_sigma_velocity_kms: f64,
    /// Standard deviation of |dv|, km/s.
    pub magnitude_sigma_velocity_kms: f64,
}

/// Dispersion of a set of RIC offsets `(dr_ric_km, dv_ric_kms)`.
pub fn ric_dispersion(offsets: &[RicOffset]) -> Result<RicDispersion> {
    if offsets.len() < 2 {
        return Err(ApsisError::invalid(
            "RIC dispersion",
            "offsets",
            offsets.len(),
            "needs at least two trials",
        ));
    }
    let comp = |f: &dyn Fn(&RicOffset) -> f64| -> Result<Summary> {
        let v: Vec<f64> = offsets.iter().map(f).collect();
        summarize("RIC dispersion", &v)
    };
    let mut mean_p = Vector3::zeros();
    let mut sig_p = Vector3::zeros();
    let mut mean_v = Vector3::zeros();
    let mut sig_v = Vector3::zeros();
    for k in 0..3 {
        let sp = comp(&|o| o.0[k])?;
        let sv = comp(&|o| o.1[k])?;
        mean_p[k] = sp.mean;
        sig_p[k] = sp.std_dev;
        mean_v[k] = sv.mean;
        sig_v[k] = sv.std_dev;
    }
    Ok(RicDispersion {
        mean_position_km: mean_p,
        sigma_position_km: sig_p,
        rss_sigma_position_km: sig_p.norm(),
        magnitude_sigma_position_km: comp(&|o| o.0.norm())?.std_dev,
        mean_velocity_kms: mean_v,
        sigma_velocity_kms: sig_v,
        rss_sigma_velocity_kms: sig_v.norm(),
        magnitude_sigma_velocity_kms: comp(&|o| o.1.norm())?.std_dev,
    })
}

/// The sample-size rule of the `[montecarlo.sample_size]` table (the table itself is
/// schema, [`crate::schema::montecarlo`]; the rule is this module's).
impl crate::schema::montecarlo::SampleSizeSettings {
    /// Trials needed by the rule when a pilot sigma is given (`None` otherwise).
    pub fn required_trials(&self) -> Result<Option<u64>> {
        self.pilot_sigma_km
            .map(|sigma| required_trials(self.z, sigma, self.precision_km))
            .transpose()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_size_rule_on_the_papers_numbers() {
        // Section 3.2: z = 2.807, sigma = 0.1207 km, E = 10 m.
        let x = (2.807_f64 * 0.1207 / 0.010).powi(2);
        assert!((x - 1147.9).abs() < 0.05, "{x}");
        assert_eq!(required_trials(2.807, 0.1207, 0.010).unwrap(), 1148);
        // The paper ran 1200 >= 1148 trials.
        assert!(1200 >= required_trials(2.807, 0.1207, 0.010).unwrap());
        assert!(required_trials(2.807, 0.1207, 0.0).is_err());
    }

    #[test]
    fn percentiles_on_known_data() {
        // 0, 1, ..., 100: definition 7 gives percentile p = p exactly.
        let v: Vec<f64> = (0..=100).map(f64::from).collect();
        let s = summarize("t", &v).unwrap();
        assert_eq!((s.p05, s.p50, s.p95), (5.0, 50.0, 95.0));
        assert_eq!(s.mean, 50.0);
        // Sample sd of 0..=100: sqrt(n (n + 1) / 12) with n = 101 values -> sqrt(858.5).
        assert!((s.std_dev - 858.5_f64.sqrt()).abs() < 1e-12);
        // [1, 2, 3, 4] (NumPy percentile, linear): p5 = 1.15, p50 = 2.5, p95 = 3.85.
        let s = summarize("t", &[4.0, 1.0, 3.0, 2.0]).unwrap();
        assert!((s.p05 - 1.15).abs() < 1e-15);
        assert_eq!(s.p50, 2.5);
        assert!((s.p95 - 3.85).abs() < 1e-15);
        assert_eq!((s.min, s.max), (1.0, 4.0));
        assert!(summarize("t", &[1.0, f64::NAN])
            .unwrap_err()
            .to_string()
            .contains("values[1]"));
        assert!(summarize("t", &[]).is_err());
    }

    #[test]
    fn ric_axes_of_a_circular_equatorial_orbit() {
        let r = Vector3::new(7000.0, 0.0, 0.0);
        let v = Vector3::new(0.0, 7.5, 0.0);
        let m = eme2000_to_ric(&r, &v).unwrap();
        assert_eq!(m, Matrix3::identity());
        assert!(eme2000_to_ric(&r, &(r * 1e-3)).is_err());
    }

    /// A state on a circular orbit of radius `a` at argument of latitude `u`, plane
    /// tilted by `tilt` about the X axis.
    fn circular(a: f64, u: f64, tilt: f64) -> (Vector3<f64>, Vector3<f64>) {
        let speed = (crate::constants::MU_EARTH_KM3S2 / a).sqrt();
        let rot = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), tilt);
        (
            rot * Vector3::new(a * u.cos(), a * u.sin(), 0.0),
            rot * Vector3::new(-speed * u.sin(), speed * u.cos(), 0.0),
        )
    }

    #[test]
    fn curvilinear_offsets_of_closed_form_cases() {
        let a = 6941.0;
        let (rn, vn) = circular(a, 0.4, 0.45);
        // 1. Same orbit, 2,500 km ahead: the arc, nothing radial, no velocity offset
        //    (rectilinear: radial a (cos(s/a) - 1) = -445 km, radial velocity
        //    -v sin(s/a) = -2.7 km/s).
        let s_km = 2500.0;
        let (r, v) = circular(a, 0.4 + s_km / a, 0.45);
        let (dr, dv) = ric_offset(&rn, &vn, &r, &v).unwrap();
        assert!((dr - Vector3::new(0.0, s_km, 0.0)).norm() < 1e-9, "{dr}");
        assert!(dv.norm() < 1e-12, "{dv}");
        // 2. 1 km higher at the same place, 1 m/s faster along-track.
        let up = rn.normalize();
        let along = vn.normalize();
        let (dr, dv) = ric_offset(&rn, &vn, &(rn + up), &(vn + along * 1e-3)).unwrap();
        assert!((dr - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-9, "{dr}");
        assert!((dv - Vector3::new(0.0, 1e-3, 0.0)).norm() < 1e-12, "{dv}");
        // 3. Same radius and argument of latitude on a plane tilted by 1e-4 rad about
        //    the X axis, the nominal's in-track direction at u = 90 deg: a
        //    cross-track arc a * 1e-4.
        let (rn, vn) = circular(a, std::f64::consts::FRAC_PI_2, 0.45);
        let (r, v) = circular(a, std::f64::consts::FRAC_PI_2, 0.45 + 1e-4);
        let (dr, dv) = ric_offset(&rn, &vn, &r, &v).unwrap();
        assert!(
            (dr - Vector3::new(0.0, 0.0, a * 1e-4)).norm() < 1e-6,
            "{dr}"
        );
        // The velocities are parallel to the X axis there: no offset.
        assert!(dv.norm() < 1e-12, "{dv}");
    }

    #[test]
    fn ric_rotation_is_orthonormal_for_appendix_a_state() {
        let r = Vector3::new(-1368.95, -6097.89, 2910.01);
        let v = Vector3::new(7.46047, -1.35143, 0.685633);
        let m = eme2000_to_ric(&r, &v).unwrap();
        assert!((m * m.transpose() - Matrix3::identity()).norm() < 1e-15);
        assert!((m.determinant() - 1.0).abs() < 1e-15);
        // R is along r; v has no cross-track component.
        assert!(((m * r) - Vector3::new(r.norm(), 0.0, 0.0)).norm() < 1e-9);
        assert!((m * v)[2].abs() < 1e-12);
    }

    #[test]
    fn rss_versus_magnitude_sigma() {
        // Four offsets at +-1 km along R and +-1 km along I (zero mean):
        // component sd = sqrt(2/3) each on R and I, 0 on C, RSS = sqrt(4/3);
        // |dr| = 1 for every trial, so the magnitude sd is 0.
        let z = Vector3::zeros();
        let o = [
            (Vector3::new(1.0, 0.0, 0.0), z),
            (Vector3::new(-1.0, 0.0, 0.0), z),
            (Vector3::new(0.0, 1.0, 0.0), z),
            (Vector3::new(0.0, -1.0, 0.0), z),
        ];
        let d = ric_dispersion(&o).unwrap();
        assert!((d.rss_sigma_position_km - (4.0_f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!(d.magnitude_sigma_position_km.abs() < 1e-15);
        assert_eq!(d.sigma_position_km[2], 0.0);
        assert_eq!(d.rss_sigma_velocity_kms, 0.0);
    }

    /// Four samples at the corners of a square in (x0, x1), about a large offset: the
    /// closed form is variance 4/3 (sum of squares 4, over n - 1 = 3) and no covariance.
    #[test]
    fn sample_covariance_of_a_square_about_a_large_offset() {
        let base = Vector6::new(7000.0, -3000.0, 100.0, 7.5, -1.0, 0.5);
        let corners = [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)];
        let samples: Vec<Vector6<f64>> = corners
            .iter()
            .map(|&(a, b)| base + Vector6::new(a, b, 0.0, 0.0, 0.0, 0.0))
            .collect();
        let c = sample_covariance6(&samples).unwrap();
        assert!((c[(0, 0)] - 4.0 / 3.0).abs() < 1e-9);
        assert!((c[(1, 1)] - 4.0 / 3.0).abs() < 1e-9);
        assert!(c[(0, 1)].abs() < 1e-9 && c[(2, 2)].abs() < 1e-12);
        assert!(sample_covariance6(&samples[..1]).is_none());
    }
}
