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
//! # RIC frame
//! Radial `R = r / |r|`, cross-track `C = (r x v) / |r x v|`, in-track `I = C x R`
//! (section 3.2). Offsets of a trial's final state from the nominal final state are
//! `dr = r_trial - r_nom`, `dv = v_trial - v_nom` (EME2000), projected on the
//! nominal's RIC axes. The velocity offset is the inertial velocity difference
//! expressed in RIC axes, without the `omega x dr` term of a rotating-frame
//! velocity.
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

use nalgebra::{Matrix3, Vector3};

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

/// Offsets of a final state from the nominal one in the nominal's RIC axes:
/// `(dr_ric_km, dv_ric_kms)`.
pub fn ric_offset(
    nominal_position_km: &Vector3<f64>,
    nominal_velocity_kms: &Vector3<f64>,
    position_km: &Vector3<f64>,
    velocity_kms: &Vector3<f64>,
) -> Result<RicOffset> {
    let m = eme2000_to_ric(nominal_position_km, nominal_velocity_kms)?;
    Ok((
        m * (position_km - nominal_position_km),
        m * (velocity_kms - nominal_velocity_kms),
    ))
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
        let (dr, dv) = ric_offset(
            &r,
            &v,
            &(r + Vector3::new(0.0, 1.0, 2.0)),
            &(v + Vector3::new(0.1, 0.0, 0.0)),
        )
        .unwrap();
        assert_eq!(dr, Vector3::new(0.0, 1.0, 2.0));
        assert_eq!(dv, Vector3::new(0.1, 0.0, 0.0));
        assert!(eme2000_to_ric(&r, &(r * 1e-3)).is_err());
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
}
