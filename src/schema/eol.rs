//! The `[eol]` table of a problem file: the end-of-life deorbit sequence and its
//! fuel reserve (the model is [`crate::eol`]).

use serde::{Deserialize, Serialize};

use crate::check::Limits;
use crate::schema::campaign::ApsisDefinition;
use crate::schema::target::CorrectorSettings;
use crate::{ApsisError, Result};

/// The `[eol]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EolConfig {
    /// Mean perigee altitude after each retrograde burn, km, strictly decreasing;
    /// the last is the reentry perigee. Default `[350, 250, 150, 50]`.
    #[serde(default = "default_steps")]
    pub perigee_steps_km: Vec<f64>,
    /// Coast between burns, orbits, >= 0 (default 3).
    #[serde(default = "default_orbits")]
    pub orbits_between_burns: f64,
    /// Usable fuel the campaign must leave after the deorbit, kg (default 9, the
    /// paper's Section 2.3 requirement).
    #[serde(default = "default_reserve")]
    pub required_reserve_kg: f64,
    /// Fuel that cannot be expelled (trapped in lines and tank), kg (default 0).
    #[serde(default)]
    pub unusable_residual_kg: f64,
    /// Tolerance on each perigee goal, km, > 0 (default 0.1).
    #[serde(default = "default_tol")]
    pub altitude_tolerance_km: f64,
    /// Gravity degree and order for the deorbit propagation (default: the problem's
    /// force model unchanged); <= 360 and <= the gravity file's.
    #[serde(default)]
    pub gravity_degree: Option<usize>,
    /// Fuel at the start of a stand-alone `apsis eol` run, kg (default the tank's
    /// initial fuel). A campaign uses what it leaves.
    #[serde(default)]
    pub fuel_kg: Option<f64>,
    /// How the apogee is found, `mean` or `osculating` (default `mean`).
    #[serde(default)]
    pub apsis: ApsisDefinition,
    /// Targeter settings (default: the targeter's defaults).
    #[serde(default)]
    pub targeter: Option<CorrectorSettings>,
}

fn default_steps() -> Vec<f64> {
    vec![350.0, 250.0, 150.0, 50.0]
}
fn default_orbits() -> f64 {
    3.0
}
fn default_reserve() -> f64 {
    9.0
}
fn default_tol() -> f64 {
    0.1
}

impl Default for EolConfig {
    fn default() -> Self {
        Self {
            perigee_steps_km: default_steps(),
            orbits_between_burns: default_orbits(),
            required_reserve_kg: default_reserve(),
            unusable_residual_kg: 0.0,
            altitude_tolerance_km: default_tol(),
            gravity_degree: None,
            fuel_kg: None,
            apsis: ApsisDefinition::Mean,
            targeter: None,
        }
    }
}

impl EolConfig {
    /// Range checks; `ctx` names the file.
    pub fn validate(&self, ctx: &str) -> Result<()> {
        // A deorbit lowers a LEO perigee: steps above 2000 km are not one (a step
        // list written in metres would ask for a perigee raise to 350000 km).
        const PERIGEE_STEP_KM: Limits =
            Limits::closed(0.0, 2000.0, "km").slip(crate::check::METRES_FOR_KM);
        const ORBITS_BETWEEN_BURNS: Limits = Limits::closed(0.0, 1000.0, "orbits");
        if self.perigee_steps_km.is_empty() {
            return Err(ApsisError::invalid(
                ctx,
                "eol.perigee_steps_km",
                "[]",
                "give at least one step",
            ));
        }
        for (i, &h) in self.perigee_steps_km.iter().enumerate() {
            let f = format!("eol.perigee_steps_km[{i}]");
            PERIGEE_STEP_KM.check(ctx, &f, h)?;
            if i > 0 && h >= self.perigee_steps_km[i - 1] {
                return Err(ApsisError::invalid(
                    ctx,
                    f,
                    h,
                    "steps must be >= 0 and strictly decreasing",
                ));
            }
        }
        ORBITS_BETWEEN_BURNS.check(ctx, "eol.orbits_between_burns", self.orbits_between_burns)?;
        const FUEL_KG: Limits = Limits::closed(0.0, 1e6, "kg");
        FUEL_KG.check(ctx, "eol.required_reserve_kg", self.required_reserve_kg)?;
        FUEL_KG.check(ctx, "eol.unusable_residual_kg", self.unusable_residual_kg)?;
        Limits::above(0.0, 100.0, "km").check(
            ctx,
            "eol.altitude_tolerance_km",
            self.altitude_tolerance_km,
        )?;
        FUEL_KG.check_opt(ctx, "eol.fuel_kg", self.fuel_kg)?;
        if let Some(d) = self.gravity_degree {
            if d > 360 {
                return Err(ApsisError::invalid(
                    ctx,
                    "eol.gravity_degree",
                    d,
                    "must be <= 360",
                ));
            }
        }
        if let Some(s) = &self.targeter {
            s.validate_at(ctx, "eol.targeter")?;
        }
        Ok(())
    }

    /// Upper bound of the time the sequence takes from its first apogee, s.
    pub fn span_bound_s(&self) -> f64 {
        // 6000 s bounds a LEO period; each step waits for its apogee, then coasts.
        (self.perigee_steps_km.len() as f64) * (self.orbits_between_burns + 2.0) * 6000.0
    }
}
