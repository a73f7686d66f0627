//! Initial state error drawn from a 6x6 covariance (Table 3 row 1, Appendix A).
//!
//! A draw is `dx = s L n` with `n ~ N(0, I_6)`, `P = L L^T` the Cholesky factor of the
//! (symmetrised) covariance and `s` the sigma scale, so `Cov(dx) = s^2 P`. The factor
//! is computed once with faer's dense `L L^T` and kept as a fixed-size nalgebra
//! matrix so that a draw allocates nothing.

use nalgebra::{Matrix6, Vector6};
use rand::Rng;
use rand_distr::StandardNormal;

use crate::{ApsisError, Result};

/// Largest accepted asymmetry, measured on the correlation scale:
/// `|P_ij - P_ji| / sqrt(P_ii P_jj)`. Appendix A's (1,5)/(5,1) pair differs by
/// 1e-17 km km/s, that is 3.7e-10 on this scale (a last-digit rounding of the print);
/// anything above 1e-6 is a typing error, not rounding.
pub const SYMMETRY_TOLERANCE: f64 = 1e-6;

/// Draws initial position/velocity offsets from a covariance.
#[derive(Debug, Clone, PartialEq)]
pub struct InitialStateSampler {
    /// The symmetrised covariance used, km and km/s.
    covariance: Matrix6<f64>,
    /// Its lower Cholesky factor times the sigma scale.
    scaled_factor: Matrix6<f64>,
}

impl InitialStateSampler {
    /// Check, symmetrise and factor `covariance` (rows and columns EME2000 X, Y, Z in
    /// km, Vx, Vy, Vz in km/s). Fails, naming the element or the leading minor, when
    /// the matrix is not finite, not symmetric within [`SYMMETRY_TOLERANCE`] or not
    /// positive definite.
    pub fn new(covariance: &[[f64; 6]; 6], sigma_scale: f64) -> Result<Self> {
        const CONTEXT: &str = "[montecarlo.initial_state]";
        if !(sigma_scale.is_finite() && sigma_scale >= 0.0) {
            return Err(ApsisError::invalid(
                CONTEXT,
                "sigma_scale",
                sigma_scale,
                "must be finite and >= 0",
            ));
        }
        let p = Matrix6::from_fn(|i, j| covariance[i][j]);
        for i in 0..6 {
            for j in 0..6 {
                if !p[(i, j)].is_finite() {
                    return Err(ApsisError::invalid(
                        CONTEXT,
                        format!("covariance_km_kms[{i}][{j}]"),
                        p[(i, j)],
                        "must be finite",
                    ));
                }
            }
        }
        for i in 0..6 {
            if p[(i, i)] <= 0.0 {
                return Err(ApsisError::invalid(
                    CONTEXT,
                    format!("covariance_km_kms[{i}][{i}]"),
                    p[(i, i)],
                    "a variance must be > 0 (the covariance is not positive definite)",
                ));
            }
            for j in (i + 1)..6 {
                let asym = (p[(i, j)] - p[(j, i)]).abs() / (p[(i, i)] * p[(j, j)]).sqrt();
                if asym > SYMMETRY_TOLERANCE {
                    return Err(ApsisError::invalid(
                        CONTEXT,
                        format!("covariance_km_kms[{i}][{j}]"),
                        format!("{} vs [{j}][{i}] = {}", p[(i, j)], p[(j, i)]),
                        format!(
                            "the covariance is not symmetric (relative difference {asym:.3e} \
                             > {SYMMETRY_TOLERANCE:e})"
                        ),
                    ));
                }
            }
        }
        let sym = (p + p.transpose()) * 0.5;
        let factor = cholesky_lower(&sym)?;
        Ok(Self {
            covariance: sym,
            scaled_factor: factor * sigma_scale,
        })
    }

    /// The symmetrised (unscaled) covariance.
    pub fn covariance(&self) -> &Matrix6<f64> {
        &self.covariance
    }

    /// The lower Cholesky factor of the covariance times the sigma scale.
    pub fn scaled_factor(&self) -> &Matrix6<f64> {
        &self.scaled_factor
    }

    /// One draw: position offset (km) in the first three components, velocity offset
    /// (km/s) in the last three, EME2000.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Vector6<f64> {
        let n = Vector6::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
        self.scaled_factor * n
    }
}

/// Lower Cholesky factor of a symmetric 6x6 matrix with faer; the error names the
/// first leading principal minor that is not positive.
pub fn cholesky_lower(sym: &Matrix6<f64>) -> Result<Matrix6<f64>> {
    let a = faer::Mat::<f64>::from_fn(6, 6, |i, j| sym[(i, j)]);
    match a.llt(faer::Side::Lower) {
        Ok(llt) => {
            let l = llt.L();
            let out = Matrix6::from_fn(|i, j| if j <= i { l[(i, j)] } else { 0.0 });
            if out.iter().all(|x| x.is_finite()) {
                Ok(out)
            } else {
                Err(ApsisError::Numerical(
                    "Cholesky factor of the covariance is not finite".into(),
                ))
            }
        }
        Err(faer::linalg::solvers::LltError::NonPositivePivot { index }) => {
            // faer reports the 0-based pivot that became <= 0; the leading principal
            // minor of order index + 1 is then not positive.
            let k = index + 1;
            Err(ApsisError::invalid(
                "[montecarlo.initial_state]",
                "covariance_km_kms",
                format!("leading minor {k}x{k}"),
                format!(
                    "the covariance is not positive definite: its leading principal minor \
                     of order {k} (rows/columns 1..={k}) is not positive"
                ),
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mc::rng::{trial_rng, RandomSource};
    use crate::schema::montecarlo::APPENDIX_A_COVARIANCE_KM_KMS;

    /// Draws used for the sampling statistics.
    const N_DRAWS: usize = 20_000;
    /// Allowed deviation in standard errors. For a sample mean the standard error is
    /// `sqrt(P_ii / n)`; for a sample covariance element the Wishart variance gives
    /// `sqrt((P_ij^2 + P_ii P_jj) / (n - 1))`. With 6 + 21 checked quantities, a
    /// 4.5-sigma bound is exceeded by chance with probability about 27 * 6.8e-6 = 2e-4.
    const K_SIGMA: f64 = 4.5;

    #[test]
    fn appendix_a_covariance_is_accepted_and_factor_reproduces_it() {
        let s = InitialStateSampler::new(&APPENDIX_A_COVARIANCE_KM_KMS, 1.0).unwrap();
        let l = s.scaled_factor();
        let back = l * l.transpose();
        for i in 0..6 {
            for j in 0..6 {
                let scale = (s.covariance()[(i, i)] * s.covariance()[(j, j)]).sqrt();
                // L L^T reproduces P to rounding (relative to the correlation scale).
                assert!(((back[(i, j)] - s.covariance()[(i, j)]) / scale).abs() < 1e-12);
            }
        }
        // The symmetrised (5,1) element (1-based) is the mean of the two printed values.
        assert_eq!(s.covariance()[(4, 0)], 0.5 * (7.65901e-12 + 7.65902e-12));
        assert_eq!(s.covariance()[(0, 4)], s.covariance()[(4, 0)]);
    }

    #[test]
    fn sample_mean_and_covariance_match_input() {
        let sigma_scale = 2.0;
        let s = InitialStateSampler::new(&APPENDIX_A_COVARIANCE_KM_KMS, sigma_scale).unwrap();
        let p = s.covariance() * (sigma_scale * sigma_scale);
        let mut rng = trial_rng(7, 0, RandomSource::InitialState);
        let draws: Vec<Vector6<f64>> = (0..N_DRAWS).map(|_| s.sample(&mut rng)).collect();
        let n = N_DRAWS as f64;
        let mean = draws.iter().sum::<Vector6<f64>>() / n;
        let mut cov = Matrix6::zeros();
        for d in &draws {
            let e = d - mean;
            cov += e * e.transpose();
        }
        cov /= n - 1.0;
        for i in 0..6 {
            let se = (p[(i, i)] / n).sqrt();
            assert!(mean[i].abs() < K_SIGMA * se, "mean[{i}] = {}", mean[i]);
            for j in 0..=i {
                let se = ((p[(i, j)].powi(2) + p[(i, i)] * p[(j, j)]) / (n - 1.0)).sqrt();
                assert!(
                    (cov[(i, j)] - p[(i, j)]).abs() < K_SIGMA * se,
                    "cov[{i}][{j}] = {} vs {}",
                    cov[(i, j)],
                    p[(i, j)]
                );
            }
        }
    }

    #[test]
    fn non_positive_definite_names_the_leading_minor() {
        // Leading 2x2 minor 1*1 - 2*2 < 0: the matrix is indefinite from order 2.
        let mut c = [[0.0; 6]; 6];
        for (i, row) in c.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        c[0][1] = 0.9;
        c[1][0] = 0.9;
        c[2][3] = 1.5;
        c[3][2] = 1.5;
        let e = InitialStateSampler::new(&c, 1.0).unwrap_err().to_string();
        // Minors of order 1..3 are positive (1, 0.19, 0.19); order 4 is 0.19 (1 - 2.25) < 0.
        assert!(e.contains("order 4"), "{e}");
    }

    #[test]
    fn asymmetric_and_nonpositive_variance_are_rejected() {
        let mut c = APPENDIX_A_COVARIANCE_KM_KMS;
        c[1][0] *= 1.01;
        let e = InitialStateSampler::new(&c, 1.0).unwrap_err().to_string();
        assert!(
            e.contains("covariance_km_kms[0][1]") && e.contains("not symmetric"),
            "{e}"
        );
        let mut c = APPENDIX_A_COVARIANCE_KM_KMS;
        c[5][5] = 0.0;
        let e = InitialStateSampler::new(&c, 1.0).unwrap_err().to_string();
        assert!(e.contains("covariance_km_kms[5][5]"), "{e}");
        let e = InitialStateSampler::new(&APPENDIX_A_COVARIANCE_KM_KMS, -1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("sigma_scale"), "{e}");
    }
}
