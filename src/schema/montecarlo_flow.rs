//! The `[montecarlo.flow]` table of a problem file: how the single-burn study's
//! trials run ([`crate::mc::single_burn`]); the error models are
//! [`super::montecarlo`].

use serde::{Deserialize, Serialize};

use crate::propagate::{CoastMethod, PropagatorSettings, DEFAULT_COAST_STEP_S};
use crate::{ApsisError, Result};

/// How a trial retargets the burn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RetargetMethod {
    /// One Gauss-Newton step with the residual predicted from the nominal
    /// sensitivities (no extra propagation; module docs).
    #[default]
    Linear,
    /// `newton_steps` Gauss-Newton steps with the nominal Jacobian, each residual
    /// measured by a full propagation of the planned burn.
    Newton,
}

/// Which coefficients the planner (the targeter) uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PlannerCoefficients {
    /// The trial's Cd and Cr: everything applied at the DCO step is known to the
    /// targeter, as the paper's Figure 3 has it (the MP script targets and propagates
    /// the same perturbed spacecraft).
    #[default]
    Trial,
    /// The nominal Cd and Cr: the trial's coefficients are the truth the planner does
    /// not know; the planner coasts the perturbed DCO state with the nominal model.
    Nominal,
}

/// The `[montecarlo.flow]` table: how trials run (the error models themselves are
/// the rest of `[montecarlo]`, [`McSettings`](super::montecarlo::McSettings)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowSettings {
    /// Retargeting method (default `linear`).
    #[serde(default)]
    pub retarget: RetargetMethod,
    /// Gauss-Newton steps of the `newton` method, 1 or 2 (default 1).
    #[serde(default = "default_newton_steps")]
    pub newton_steps: u32,
    /// Coefficients the planner uses (default `trial`).
    #[serde(default)]
    pub planner_coefficients: PlannerCoefficients,
    /// Also run one study per error source with only that source on (default
    /// false: the report's shares come from a regression on the whole study,
    /// [`crate::mc::shares`]; the one-source studies cost `6 x share_trials` more trials
    /// and serve as a check; skipped for shard runs).
    #[serde(default)]
    pub source_shares: bool,
    /// Trials of each one-source study (default: the study's trial count).
    #[serde(default)]
    pub share_trials: Option<u64>,
    /// Trials of the pilot run of the sample-size rule: the first this many trials
    /// (default 200, the paper's pilot).
    #[serde(default = "default_pilot_trials")]
    pub pilot_trials: u64,
    /// Central-difference steps of the nominal sensitivities.
    #[serde(default)]
    pub sensitivity_steps: SensitivitySteps,
    /// Integrator of the trials (and of the nominal trial they are compared with);
    /// absent: the problem's `[integrator]`. The design and its sensitivities always
    /// use the problem's `[integrator]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integrator: Option<TrialIntegrator>,
}

/// The `[montecarlo.flow.integrator]` table: the trials' integrator, each key
/// defaulting to the problem's `[integrator]` value. `rel_tol`, `abs_tol` and
/// `max_step_s` set DOP853 (the burn, and coasts too short for a multistep grid);
/// `coast_method` and `coast_step_s` set the coasts, as in `[integrator]`. A
/// `coast_step_s` alone means Störmer-Cowell coasts at that step.
///
/// A trial needs its final SMA and eccentricity to a small fraction of their
/// spread, not the millimetre-per-day budget of the `[integrator]` defaults; what
/// a looser setting costs is measured per trial against the default in
/// `results/fermi-2022-appendix-a-mc/DISCUSSION.md` and checked by
/// `tests/mc_flow.rs` (`trial_integrator_agrees_with_the_default`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct TrialIntegrator {
    /// Relative tolerance (dimensionless).
    #[serde(default)]
    pub rel_tol: Option<f64>,
    /// Absolute tolerance on position (km) and velocity (km/s).
    #[serde(default)]
    pub abs_tol: Option<f64>,
    /// Largest step, s.
    #[serde(default)]
    pub max_step_s: Option<f64>,
    /// How the trials' coasts are integrated.
    // Left out of the serialised table when absent, so the config hash of a study that
    // does not set it is the one it had before the key existed (its shards still merge).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coast_method: Option<CoastMethod>,
    /// Step of the trials' Störmer-Cowell coasts, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coast_step_s: Option<f64>,
}

impl TrialIntegrator {
    /// `base` with this table's keys applied.
    pub fn apply(&self, base: PropagatorSettings) -> PropagatorSettings {
        // A step given here means a multistep grid, unless the method says otherwise.
        let method = self.coast_method.unwrap_or(
            if base.coast_step_s.is_some() || self.coast_step_s.is_some() {
                CoastMethod::StormerCowell
            } else {
                CoastMethod::Dop853
            },
        );
        let step_s = self
            .coast_step_s
            .or(base.coast_step_s)
            .unwrap_or(DEFAULT_COAST_STEP_S);
        let coast_step_s = method.coast_step_s(step_s);
        PropagatorSettings {
            rel_tol: self.rel_tol.unwrap_or(base.rel_tol),
            abs_tol: self.abs_tol.unwrap_or(base.abs_tol),
            max_step_s: self.max_step_s.unwrap_or(base.max_step_s),
            coast_step_s,
            ..base
        }
    }

    /// Range checks (keys named `integrator.*` in `ctx`).
    pub fn validate(&self, ctx: &str) -> Result<()> {
        use crate::check::limits;
        limits::REL_TOL.check_opt(ctx, "integrator.rel_tol", self.rel_tol)?;
        limits::ABS_TOL.check_opt(ctx, "integrator.abs_tol", self.abs_tol)?;
        limits::MAX_STEP_S.check_opt(ctx, "integrator.max_step_s", self.max_step_s)?;
        // The range of `[integrator] coast_step_s` without its "usual" warning above 20 s:
        // a trials' integrator exists to trade the millimetres of the defaults for speed,
        // and its agreement with the defaults is shown where a problem sets it.
        let trial_coast_step_s = crate::check::Limits {
            usual: None,
            ..limits::COAST_STEP_S
        };
        trial_coast_step_s.check_opt(ctx, "integrator.coast_step_s", self.coast_step_s)?;
        if let (Some(CoastMethod::Dop853), Some(step)) = (self.coast_method, self.coast_step_s) {
            return Err(ApsisError::invalid(
                ctx,
                "integrator.coast_step_s",
                step,
                "is a Störmer-Cowell step, and `integrator.coast_method` = \"dop853\" \
                 integrates the coasts with DOP853: drop one of the two",
            ));
        }
        Ok(())
    }
}

/// Central-difference steps of the nominal sensitivities.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensitivitySteps {
    /// Burn duration step, s (default 0.5, 0.4 % of the 2-minute burn).
    #[serde(default = "default_h_duration")]
    pub duration_s: f64,
    /// Position step, km (default 1e-3, about the 3 m DCO sigma).
    #[serde(default = "default_h_position")]
    pub position_km: f64,
    /// Velocity step, km/s (default 1e-5, about the 1.5 cm/s DCO sigma).
    #[serde(default = "default_h_velocity")]
    pub velocity_kms: f64,
    /// Cd and Cr step (default 0.05, a quarter of their sigmas).
    #[serde(default = "default_h_coefficient")]
    pub coefficient: f64,
}

fn default_newton_steps() -> u32 {
    1
}
fn default_pilot_trials() -> u64 {
    200
}
fn default_h_duration() -> f64 {
    0.5
}
fn default_h_position() -> f64 {
    1e-3
}
fn default_h_velocity() -> f64 {
    1e-5
}
fn default_h_coefficient() -> f64 {
    0.05
}

impl Default for SensitivitySteps {
    fn default() -> Self {
        Self {
            duration_s: default_h_duration(),
            position_km: default_h_position(),
            velocity_kms: default_h_velocity(),
            coefficient: default_h_coefficient(),
        }
    }
}

impl Default for FlowSettings {
    fn default() -> Self {
        Self {
            retarget: RetargetMethod::Linear,
            newton_steps: default_newton_steps(),
            planner_coefficients: PlannerCoefficients::Trial,
            source_shares: false,
            share_trials: None,
            pilot_trials: default_pilot_trials(),
            sensitivity_steps: SensitivitySteps::default(),
            integrator: None,
        }
    }
}

impl FlowSettings {
    /// Check every number; errors name the field and value.
    pub fn validate(&self) -> Result<()> {
        const CTX: &str = "[montecarlo.flow]";
        if !(1..=2).contains(&self.newton_steps) {
            return Err(ApsisError::invalid(
                CTX,
                "newton_steps",
                self.newton_steps,
                "must be 1 or 2",
            ));
        }
        if self.share_trials == Some(0) {
            return Err(ApsisError::invalid(CTX, "share_trials", 0, "must be >= 2"));
        }
        if let Some(i) = &self.integrator {
            i.validate(CTX)?;
        }
        let h = &self.sensitivity_steps;
        for (field, v) in [
            ("sensitivity_steps.duration_s", h.duration_s),
            ("sensitivity_steps.position_km", h.position_km),
            ("sensitivity_steps.velocity_kms", h.velocity_kms),
            ("sensitivity_steps.coefficient", h.coefficient),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ApsisError::invalid(CTX, field, v, "must be finite and > 0"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> TrialIntegrator {
        toml::from_str(text).unwrap()
    }

    /// Each key overrides only its own setting; a coast step alone means Störmer-Cowell
    /// coasts at that step, whatever the base integrates its coasts with.
    #[test]
    fn trial_keys_override_only_their_settings() {
        let base = PropagatorSettings::default();
        let dop853_base = PropagatorSettings {
            coast_step_s: None,
            ..base
        };
        let same = table("").apply(base);
        assert_eq!(
            (
                same.rel_tol,
                same.abs_tol,
                same.max_step_s,
                same.coast_step_s
            ),
            (
                base.rel_tol,
                base.abs_tol,
                base.max_step_s,
                base.coast_step_s
            )
        );
        let s = table("rel_tol = 1e-9").apply(base);
        assert_eq!((s.rel_tol, s.coast_step_s), (1e-9, base.coast_step_s));
        assert_eq!(
            table("coast_step_s = 20.0").apply(dop853_base).coast_step_s,
            Some(20.0)
        );
        assert_eq!(
            table("coast_method = \"dop853\"").apply(base).coast_step_s,
            None
        );
        assert_eq!(
            table("coast_method = \"stormer-cowell\"")
                .apply(dop853_base)
                .coast_step_s,
            Some(DEFAULT_COAST_STEP_S)
        );
        assert_eq!(table("").apply(dop853_base).coast_step_s, None);
    }

    /// A step outside the coast-step limits and a step beside `coast_method = "dop853"` are
    /// refused, naming the key and the value.
    #[test]
    fn contradictory_or_out_of_range_coast_keys_are_refused() {
        let ctx = "[montecarlo.flow]";
        for (text, names) in [
            ("coast_step_s = 90.0", "90"),
            ("coast_method = \"dop853\"\ncoast_step_s = 15.0", "dop853"),
        ] {
            let e = table(text).validate(ctx).unwrap_err().to_string();
            assert!(
                e.contains("integrator.coast_step_s") && e.contains(names),
                "{e}"
            );
        }
        assert!(table("coast_step_s = 20.0").validate(ctx).is_ok());
    }
}
