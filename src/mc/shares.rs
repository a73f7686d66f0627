//! Variance shares of the error sources from the full study itself, by linear
//! regression on the drawn inputs (no extra propagation).
//!
//! # Method
//! Each trial's inputs are known (its [`super::plan::TrialPlan`] is redrawn from
//! the seed). Group them by error source, `x_k` (for example the three EME2000
//! components of each stochastic velocity kick), and fit the outcome `y` (SMA,
//! eccentricity, a RIC component) by ordinary least squares over all trials,
//!
//! ```text
//! y_i = b_0 + sum_k x_{k,i} . b_k + e_i .
//! ```
//!
//! The first-order contribution of source `k` is the sample variance of its fitted
//! part, `V_k = var_i(x_{k,i} . b_k)`, and its share is `V_k / sum_j V_j`. The
//! sources are independent by construction, so for an outcome that is linear and
//! additive in the inputs `V_k` is the variance a study with only source `k` on
//! would give, and the share is the one-source share of [`super::flow`]
//! (Saltelli et al., *Global Sensitivity Analysis: The Primer*, Wiley 2008,
//! section 1.2.5: squared standardised regression coefficients, which sum to `R^2`).
//! `R^2 = 1 - SS_res / SS_tot` says how much of the variance that linear, additive
//! picture explains; the rest (non-linearity, interactions) is reported, not
//! shared out.
//!
//! With `n` trials and `p` regressors the fitted variances carry a sampling error
//! of about `sqrt(2 / n)` relative, plus `p / n` of fitted noise; 1200 trials and
//! about 20 regressors give shares to a few tenths of a percentage point for the
//! large sources, far better than one-source studies of a few hundred trials.

use nalgebra::{DMatrix, DVector};

use crate::{ApsisError, Result};

/// The regressors of one error source: one column per input, one value per trial.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceRegressors {
    /// Source name.
    pub source: String,
    /// Columns, each of length `n` (trials).
    pub columns: Vec<Vec<f64>>,
}

/// The decomposition of one outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct RegressionShares {
    /// Sample variance of the outcome.
    pub total_variance: f64,
    /// Fraction of the variance the linear, additive fit explains.
    pub r_squared: f64,
    /// Per source, in the order given: first-order variance `V_k`.
    pub variances: Vec<f64>,
}

impl RegressionShares {
    /// Shares `V_k / sum_j V_j` (all zero if the outcome does not vary).
    pub fn shares(&self) -> Vec<f64> {
        let sum: f64 = self.variances.iter().sum();
        self.variances
            .iter()
            .map(|v| if sum > 0.0 { v / sum } else { 0.0 })
            .collect()
    }
}

/// The context named in the shares' errors.
const CTX: &str = "regression variance shares";

fn sample_variance(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)
}

/// The sources' varying columns, each standardised to mean 0 and sample standard
/// deviation 1, with the index of its source; every column must hold `n` finite
/// values.
fn standardised_columns(sources: &[SourceRegressors], n: usize) -> Result<Vec<(usize, Vec<f64>)>> {
    // Keep the varying columns, standardised (the inputs range from 1e-7 km/s to
    // 1e-3 km: scaling keeps the least-squares problem well conditioned).
    let mut kept: Vec<(usize, Vec<f64>)> = Vec::new();
    for (k, s) in sources.iter().enumerate() {
        for (c, col) in s.columns.iter().enumerate() {
            if col.len() != n {
                return Err(ApsisError::invalid(
                    CTX,
                    format!("{}[{c}]", s.source),
                    col.len(),
                    format!("needs one value per trial ({n})"),
                ));
            }
            if let Some(v) = col.iter().find(|v| !v.is_finite()) {
                return Err(ApsisError::invalid(
                    CTX,
                    format!("{}[{c}]", s.source),
                    v,
                    "must be finite",
                ));
            }
            let sd = sample_variance(col).sqrt();
            if n >= 2 && sd > 0.0 {
                let m = col.iter().sum::<f64>() / n as f64;
                kept.push((k, col.iter().map(|x| (x - m) / sd).collect()));
            }
        }
    }
    Ok(kept)
}

/// Fit `y` on the sources' regressors (module docs). Constant columns (a source
/// switched off) are dropped and give that source `V_k = 0`. Fails if the columns
/// are not all of `y`'s length, a value is not finite, or there are fewer trials
/// than regressors plus two.
pub fn regression_shares(y: &[f64], sources: &[SourceRegressors]) -> Result<RegressionShares> {
    let n = y.len();
    let kept = standardised_columns(sources, n)?;
    if let Some(v) = y.iter().find(|v| !v.is_finite()) {
        return Err(ApsisError::invalid(CTX, "outcome", v, "must be finite"));
    }
    let p = kept.len();
    if n < p + 2 {
        return Err(ApsisError::invalid(
            CTX,
            "trials",
            n,
            format!("needs at least {} trials for {p} regressors", p + 2),
        ));
    }
    let y_mean = y.iter().sum::<f64>() / n as f64;
    let total_variance = sample_variance(y);
    let mut variances = vec![0.0; sources.len()];
    if p == 0 || total_variance == 0.0 {
        return Ok(RegressionShares {
            total_variance,
            r_squared: if total_variance == 0.0 { 1.0 } else { 0.0 },
            variances,
        });
    }
    // Centred columns and outcome: the intercept drops out.
    let x = DMatrix::from_fn(n, p, |i, j| kept[j].1[i]);
    let yc = DVector::from_iterator(n, y.iter().map(|v| v - y_mean));
    let svd = x.clone().svd(true, true);
    let b = svd.solve(&yc, 1e-12).map_err(|e| ApsisError::Model {
        model: CTX.into(),
        reason: e.to_string(),
    })?;
    let fitted = &x * &b;
    let ss_res: f64 = (&yc - &fitted).norm_squared();
    let ss_tot: f64 = yc.norm_squared();
    for (k, v) in variances.iter_mut().enumerate() {
        let part: Vec<f64> = (0..n)
            .map(|i| {
                kept.iter()
                    .enumerate()
                    .filter(|(_, (src, _))| *src == k)
                    .map(|(j, (_, col))| col[i] * b[j])
                    .sum()
            })
            .collect();
        *v = sample_variance(&part);
    }
    Ok(RegressionShares {
        total_variance,
        r_squared: 1.0 - ss_res / ss_tot,
        variances,
    })
}

/// Decompose a vector outcome (for example the three RIC position components) as
/// one: the variances of each component are summed per source (the trace of the
/// covariance), and `R^2` is that of the summed variances.
pub fn regression_shares_vector(
    components: &[Vec<f64>],
    sources: &[SourceRegressors],
) -> Result<RegressionShares> {
    let mut total = RegressionShares {
        total_variance: 0.0,
        r_squared: 0.0,
        variances: vec![0.0; sources.len()],
    };
    let mut explained = 0.0;
    for y in components {
        let r = regression_shares(y, sources)?;
        total.total_variance += r.total_variance;
        explained += r.r_squared * r.total_variance;
        for (t, v) in total.variances.iter_mut().zip(&r.variances) {
            *t += v;
        }
    }
    total.r_squared = if total.total_variance > 0.0 {
        explained / total.total_variance
    } else {
        1.0
    };
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The column (1, 2, 3) has mean 2 and sample sd 1, so it standardises to
    /// (-1, 0, 1); a constant column carries no information and is dropped.
    #[test]
    fn columns_standardise_by_hand() {
        let sources = vec![SourceRegressors {
            source: "a".into(),
            columns: vec![vec![1.0, 2.0, 3.0], vec![5.0, 5.0, 5.0]],
        }];
        let kept = standardised_columns(&sources, 3).unwrap();
        assert_eq!(kept.len(), 1);
        assert_eq!(kept[0].0, 0);
        for (got, want) in kept[0].1.iter().zip([-1.0, 0.0, 1.0]) {
            assert!((got - want).abs() < 1e-15, "{got} against {want}");
        }
        assert!(standardised_columns(&sources, 4).is_err());
    }
    use rand::SeedableRng;
    use rand_chacha::ChaCha20Rng;
    use rand_distr::{Distribution, StandardNormal};

    fn normals(rng: &mut ChaCha20Rng, n: usize) -> Vec<f64> {
        (0..n).map(|_| StandardNormal.sample(rng)).collect()
    }

    #[test]
    fn exact_for_a_noise_free_linear_model() {
        // y = 3 a + b1 - 2 b2 + 0 c: V_a = 9 var(a), V_b = var(b1 - 2 b2) (sample),
        // R^2 = 1, and a source without effect gets nothing.
        let mut rng = ChaCha20Rng::seed_from_u64(1);
        let n = 400;
        let a = normals(&mut rng, n);
        let b1 = normals(&mut rng, n);
        let b2 = normals(&mut rng, n);
        let c = normals(&mut rng, n);
        let y: Vec<f64> = (0..n)
            .map(|i| 5.0 + 3.0 * a[i] + b1[i] - 2.0 * b2[i])
            .collect();
        let src = vec![
            SourceRegressors {
                source: "a".into(),
                columns: vec![a.clone()],
            },
            SourceRegressors {
                source: "b".into(),
                columns: vec![b1.clone(), b2.clone()],
            },
            SourceRegressors {
                source: "c".into(),
                columns: vec![c, vec![0.0; n]],
            },
        ];
        let r = regression_shares(&y, &src).unwrap();
        assert!((r.r_squared - 1.0).abs() < 1e-12, "{}", r.r_squared);
        let va = 9.0 * sample_variance(&a);
        let vb = sample_variance(&(0..n).map(|i| b1[i] - 2.0 * b2[i]).collect::<Vec<_>>());
        assert!((r.variances[0] - va).abs() < 1e-9 * va);
        assert!((r.variances[1] - vb).abs() < 1e-9 * vb);
        assert!(r.variances[2] < 1e-20);
    }

    #[test]
    fn shares_of_independent_sources_match_the_closed_form() {
        // y = 2 a + b + 0.5 (c1 + c2) + noise(0.3): population variances 4, 1, 0.5
        // and 0.09, so shares 4/5.5, 1/5.5, 0.5/5.5 and R^2 = 5.5/5.59. With 20,000
        // trials the sampling error of each share is about 0.004 (4.5 sigma bound 0.02).
        let mut rng = ChaCha20Rng::seed_from_u64(7);
        let n = 20_000;
        let a = normals(&mut rng, n);
        let b = normals(&mut rng, n);
        let c1 = normals(&mut rng, n);
        let c2 = normals(&mut rng, n);
        let e = normals(&mut rng, n);
        let y: Vec<f64> = (0..n)
            .map(|i| 2.0 * a[i] + b[i] + 0.5 * (c1[i] + c2[i]) + 0.3 * e[i])
            .collect();
        let src = vec![
            SourceRegressors {
                source: "a".into(),
                columns: vec![a],
            },
            SourceRegressors {
                source: "b".into(),
                columns: vec![b],
            },
            SourceRegressors {
                source: "c".into(),
                columns: vec![c1, c2],
            },
        ];
        let r = regression_shares(&y, &src).unwrap();
        let s = r.shares();
        for (got, want) in s.iter().zip([4.0 / 5.5, 1.0 / 5.5, 0.5 / 5.5]) {
            assert!((got - want).abs() < 0.02, "{s:?}");
        }
        assert!((r.r_squared - 5.5 / 5.59).abs() < 0.005, "{}", r.r_squared);
        // A vector outcome of two copies has the same shares.
        let v = regression_shares_vector(&[y.clone(), y], &src).unwrap();
        for (a, b) in v.shares().iter().zip(&s) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn a_quadratic_response_shows_in_r_squared() {
        // y = a^2: no linear part at all, R^2 near 0, so the shares are not claimed
        // to explain the variance.
        let mut rng = ChaCha20Rng::seed_from_u64(3);
        let a = normals(&mut rng, 5000);
        let y: Vec<f64> = a.iter().map(|x| x * x).collect();
        let src = vec![SourceRegressors {
            source: "a".into(),
            columns: vec![a],
        }];
        let r = regression_shares(&y, &src).unwrap();
        assert!(r.r_squared < 0.01, "{}", r.r_squared);
    }

    #[test]
    fn bad_input_is_named() {
        let src = vec![SourceRegressors {
            source: "kick".into(),
            columns: vec![vec![1.0, 2.0]],
        }];
        let e = regression_shares(&[1.0, 2.0, 3.0], &src)
            .unwrap_err()
            .to_string();
        assert!(e.contains("kick[0]"), "{e}");
        let e = regression_shares(&[1.0, f64::NAN], &src)
            .unwrap_err()
            .to_string();
        assert!(e.contains("outcome"), "{e}");
    }
}
