//! Settings of the adaptive integrator, with the step-size control of
//! Hairer, Nørsett and Wanner, *Solving Ordinary Differential Equations I*,
//! 2nd ed., Springer 1993, section II.4 ("Automatic Step Size Control") and the
//! Fortran code `DOP853` (parameters `FAC1`, `FAC2`, `SAFE`, `BETA`).

use nalgebra::SVector;

use crate::{ApsisError, Result};

/// Options of [`super::dop853::Dop853`]. Every field has a default (see [`Default`]).
///
/// The local error of a step is measured per component against
/// `sk_i = atol_i + rtol * max(|x0_i|, |x1_i|)` and the step is accepted when the
/// root-mean-square of `err_i / sk_i` is at most one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntegratorOptions<const N: usize> {
    /// Relative tolerance. Default `1e-12` (GMAT's `Accuracy` of the reference runs).
    pub rtol: f64,
    /// Absolute tolerance, per component, in the unit of that component (km, km/s,
    /// kg for the apsis state). Default `1e-12` for every component.
    pub atol: SVector<f64, N>,
    /// First trial step, s. `None` (default) lets Hairer's `HINIT` estimate it.
    pub initial_step_s: Option<f64>,
    /// Smallest step magnitude allowed before the integration fails, s. A final step
    /// shortened to land on a requested time may be smaller. Default `1e-6`.
    pub min_step_s: f64,
    /// Largest step magnitude, s. Default `300` (GMAT `MaxStep` of the reference runs).
    pub max_step_s: f64,
    /// Largest number of step attempts (accepted + rejected) of one call. Default `1_000_000`.
    pub max_steps: usize,
    /// Safety factor on the optimal step (Hairer `SAFE`). Default `0.9`.
    pub safety: f64,
    /// Smallest ratio new step / old step (Hairer `FAC1`). Default `0.333`.
    pub min_factor: f64,
    /// Largest ratio new step / old step (Hairer `FAC2`). Default `6.0`.
    pub max_factor: f64,
    /// Exponent of the PI ("Lund") stabilisation of the controller (Hairer `BETA`);
    /// `0` is the classical controller. Default `0.0`, allowed `[0, 0.2]`.
    pub beta: f64,
}

impl<const N: usize> Default for IntegratorOptions<N> {
    fn default() -> Self {
        Self {
            rtol: 1e-12,
            atol: SVector::repeat(1e-12),
            initial_step_s: None,
            min_step_s: 1e-6,
            max_step_s: 300.0,
            max_steps: 1_000_000,
            safety: 0.9,
            min_factor: 0.333,
            max_factor: 6.0,
            beta: 0.0,
        }
    }
}

impl<const N: usize> IntegratorOptions<N> {
    /// Defaults with the given relative and (uniform) absolute tolerance.
    pub fn with_tolerances(rtol: f64, atol: f64) -> Self {
        Self {
            rtol,
            atol: SVector::repeat(atol),
            ..Self::default()
        }
    }

    /// Check every field; the error names the field and its value.
    pub fn validate(&self) -> Result<()> {
        const CTX: &str = "integrator options";
        let bad = |field: &str, value: f64, reason: &str| {
            Err(ApsisError::invalid(CTX, field, value, reason))
        };
        if !(self.rtol.is_finite() && self.rtol >= 0.0) {
            return bad("rtol", self.rtol, "must be finite and >= 0");
        }
        for (i, &a) in self.atol.iter().enumerate() {
            if !(a.is_finite() && a >= 0.0) {
                return bad(&format!("atol[{i}]"), a, "must be finite and >= 0");
            }
            if a == 0.0 && self.rtol == 0.0 {
                return bad(
                    &format!("atol[{i}]"),
                    a,
                    "atol and rtol cannot both be zero",
                );
            }
        }
        if let Some(h) = self.initial_step_s {
            if !(h.is_finite() && h > 0.0) {
                return bad("initial_step_s", h, "must be finite and > 0");
            }
        }
        if !(self.min_step_s.is_finite() && self.min_step_s > 0.0) {
            return bad("min_step_s", self.min_step_s, "must be finite and > 0");
        }
        if !(self.max_step_s.is_finite() && self.max_step_s >= self.min_step_s) {
            return bad(
                "max_step_s",
                self.max_step_s,
                "must be finite and >= min_step_s",
            );
        }
        if self.max_steps == 0 {
            return bad("max_steps", 0.0, "must be > 0");
        }
        if !(self.safety > 0.0 && self.safety < 1.0) {
            return bad("safety", self.safety, "must be in (0, 1)");
        }
        if !(self.min_factor > 0.0 && self.min_factor < 1.0) {
            return bad("min_factor", self.min_factor, "must be in (0, 1)");
        }
        if !(self.max_factor > 1.0 && self.max_factor.is_finite()) {
            return bad("max_factor", self.max_factor, "must be finite and > 1");
        }
        if !(0.0..=0.2).contains(&self.beta) {
            return bad("beta", self.beta, "must be in [0, 0.2]");
        }
        Ok(())
    }
}
