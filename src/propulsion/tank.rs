//! Propellant tank: pressure as a function of the fuel left.
//!
//! Two pressure models, as in GMAT's `ChemicalTank` (`PressureModel = BlowDown` or
//! `PressureRegulated`, `src/base/hardware/ChemicalTank.cpp`, `UpdateTank`):
//!
//! * **Blow-down.** The pressurant (ullage) is an ideal gas held at constant
//!   temperature, so `P V_g = n R T` is constant as the fuel drains:
//!
//!   ```text
//!   V_g(m_f) = V_tank - m_f / rho          (gas volume, m^3)
//!   P(m_f)   = P0 V_g(m_f0) / V_g(m_f)     (kPa)
//!   ```
//!
//!   GMAT fixes the product `P0 V_g0` when the tank is initialised and never
//!   changes the tank temperature during a burn (the isothermal law above), which
//!   is what this module does too.
//! * **Pressure-regulated.** The pressure stays at its initial value.
//!
//! Fermi's tank (paper Table 1): 353.5 kg of hydrazine, 2005 kPa, 20 C, 0.75 m^3.
//! The fuel density is an input: GMAT's default is 1260 kg/m^3 (a hydrazine/H2O2
//! mixture, per the GMAT source), pure hydrazine near 20 C is closer to
//! 1004 kg/m^3. The density sets the ullage volume and so the whole blow-down curve.

use serde::{Deserialize, Serialize};

use crate::check::{Limits, Slip};
use crate::{ApsisError, Result};

/// Context used in error messages about the tank.
const CONTEXT: &str = "propulsion tank";

/// Absolute zero in degrees Celsius (GMAT `ABSOLUTE_ZERO_C`).
const ABSOLUTE_ZERO_C: f64 = -273.15;

/// GMAT refuses reference temperatures this close to 0 C, because the thrust and
/// Isp polynomials use the ratio `T / T_ref` of Celsius values
/// (`ZERO_REFERENCE_TEMPERATURE_THRESHOLD` in `ChemicalTank.cpp`).
const ZERO_REFERENCE_TEMPERATURE_THRESHOLD_C: f64 = 0.01;

/// How the tank pressure evolves as fuel is used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PressureModel {
    /// Isothermal ideal-gas blow-down: `P V_g` constant (GMAT `BlowDown`).
    #[default]
    BlowDown,
    /// Constant pressure (GMAT `PressureRegulated`, GMAT's default).
    PressureRegulated,
}

/// Tank settings; also the `[propulsion.tank]` table of a problem file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TankConfig {
    /// Initial fuel mass, kg, >= 0, below the spacecraft's total mass and fitting
    /// the tank (GMAT `FuelMass`). Required. Fermi: 353.5.
    pub fuel_mass_kg: f64,
    /// Initial tank pressure, kPa, >= 0 (GMAT `Pressure`). Required. Fermi: 2005.
    pub pressure_kpa: f64,
    /// Tank temperature, degrees Celsius (GMAT `Temperature`); constant during
    /// burns. Default 20.
    #[serde(default = "default_temperature_c")]
    pub temperature_c: f64,
    /// Reference temperature of the thruster polynomials, degrees Celsius (GMAT
    /// `RefTemperature`); must not be within 0.01 of 0. Default 20.
    #[serde(default = "default_temperature_c")]
    pub ref_temperature_c: f64,
    /// Internal tank volume, m^3, > 0 (GMAT `Volume`). Required. Fermi: 0.75.
    pub volume_m3: f64,
    /// Fuel density, kg/m^3, > 0 (GMAT `FuelDensity`). Required: GMAT's default is
    /// 1260, hydrazine near 20 C is about 1004.
    pub fuel_density_kg_m3: f64,
    /// Pressure model, `blow_down` or `pressure_regulated`. Default `blow_down`.
    #[serde(default)]
    pub pressure_model: PressureModel,
}

fn default_temperature_c() -> f64 {
    20.0
}

impl TankConfig {
    /// Fermi's tank from the paper's Table 1 (353.5 kg, 2005 kPa, 20 C, 0.75 m^3,
    /// blow-down) with the given fuel density, kg/m^3.
    pub fn fermi(fuel_density_kg_m3: f64) -> Self {
        Self {
            fuel_mass_kg: 353.5,
            pressure_kpa: 2005.0,
            temperature_c: 20.0,
            ref_temperature_c: 20.0,
            volume_m3: 0.75,
            fuel_density_kg_m3,
            pressure_model: PressureModel::BlowDown,
        }
    }

    /// Check every field; the error names the field and its value.
    pub fn validate(&self) -> Result<()> {
        // Physical bounds (docs/problem-file.md): below them a value is a typo or a
        // unit slip, never a tank.
        const FUEL_KG: Limits = Limits::closed(0.0, 1e6, "kg");
        const PRESSURE_KPA: Limits = Limits::closed(0.0, 1e5, "kPa").slip(Slip {
            factor: 1e-3,
            hint: "in kPa, not Pa?",
        });
        const TEMPERATURE_C: Limits = Limits::closed(-150.0, 200.0, "C");
        const VOLUME_M3: Limits = Limits::above(0.0, 1000.0, "m^3");
        const DENSITY_KG_M3: Limits = Limits::above(0.0, 3000.0, "kg/m^3").usual(500.0, 2000.0);
        FUEL_KG.check(CONTEXT, "fuel_mass_kg", self.fuel_mass_kg)?;
        PRESSURE_KPA.check(CONTEXT, "pressure_kpa", self.pressure_kpa)?;
        TEMPERATURE_C.check(CONTEXT, "temperature_c", self.temperature_c)?;
        TEMPERATURE_C.check(CONTEXT, "ref_temperature_c", self.ref_temperature_c)?;
        VOLUME_M3.check(CONTEXT, "volume_m3", self.volume_m3)?;
        DENSITY_KG_M3.check(CONTEXT, "fuel_density_kg_m3", self.fuel_density_kg_m3)?;
        if !self.temperature_c.is_finite() || self.temperature_c <= ABSOLUTE_ZERO_C {
            return Err(ApsisError::invalid(
                CONTEXT,
                "temperature_c",
                self.temperature_c,
                "must be a finite temperature above absolute zero (-273.15 C)",
            ));
        }
        if !self.ref_temperature_c.is_finite()
            || self.ref_temperature_c <= ABSOLUTE_ZERO_C
            || self.ref_temperature_c.abs() <= ZERO_REFERENCE_TEMPERATURE_THRESHOLD_C
        {
            return Err(ApsisError::invalid(
                CONTEXT,
                "ref_temperature_c",
                self.ref_temperature_c,
                "must be above -273.15 C and not within 0.01 of 0 C \
                 (the thruster polynomials divide by it)",
            ));
        }
        if !(self.volume_m3.is_finite() && self.volume_m3 > 0.0) {
            return Err(ApsisError::invalid(
                CONTEXT,
                "volume_m3",
                self.volume_m3,
                "must be a finite volume > 0",
            ));
        }
        if !(self.fuel_density_kg_m3.is_finite() && self.fuel_density_kg_m3 > 0.0) {
            return Err(ApsisError::invalid(
                CONTEXT,
                "fuel_density_kg_m3",
                self.fuel_density_kg_m3,
                "must be a finite density > 0",
            ));
        }
        let fuel_volume_m3 = self.fuel_mass_kg / self.fuel_density_kg_m3;
        if self.pressure_model == PressureModel::BlowDown && fuel_volume_m3 >= self.volume_m3 {
            return Err(ApsisError::invalid(
                CONTEXT,
                "fuel_mass_kg",
                self.fuel_mass_kg,
                format!(
                    "fuel volume {fuel_volume_m3} m^3 (at {} kg/m^3) fills the {} m^3 tank: \
                     a blow-down tank needs a gas volume > 0",
                    self.fuel_density_kg_m3, self.volume_m3
                ),
            ));
        }
        if fuel_volume_m3 > self.volume_m3 {
            return Err(ApsisError::invalid(
                CONTEXT,
                "fuel_mass_kg",
                self.fuel_mass_kg,
                format!(
                    "fuel volume {fuel_volume_m3} m^3 exceeds the {} m^3 tank",
                    self.volume_m3
                ),
            ));
        }
        Ok(())
    }
}

/// A validated tank: evaluates the pressure for any fuel mass.
#[derive(Debug, Clone, PartialEq)]
pub struct Tank {
    config: TankConfig,
    /// `P0 * V_g0`, kPa m^3: the conserved product of the isothermal blow-down.
    pv_kpa_m3: f64,
}

impl Tank {
    /// Validate the settings and fix the blow-down constant `P0 V_g0`.
    pub fn new(config: &TankConfig) -> Result<Self> {
        config.validate()?;
        let gas_volume_m3 = config.volume_m3 - config.fuel_mass_kg / config.fuel_density_kg_m3;
        Ok(Self {
            config: config.clone(),
            pv_kpa_m3: config.pressure_kpa * gas_volume_m3,
        })
    }

    /// The settings this tank was built from.
    pub fn config(&self) -> &TankConfig {
        &self.config
    }

    /// Fuel mass at the start (the reference of "fuel used"), kg.
    pub fn initial_fuel_kg(&self) -> f64 {
        self.config.fuel_mass_kg
    }

    /// Ullage (pressurant) volume for a fuel mass, m^3: `V_tank - m_f / rho`.
    pub fn gas_volume_m3(&self, fuel_kg: f64) -> f64 {
        self.config.volume_m3 - fuel_kg / self.config.fuel_density_kg_m3
    }

    /// Temperature ratio used by the thruster polynomials. Like GMAT
    /// (`ChemicalThruster::CalculateThrustAndIsp`) it is the ratio of the Celsius
    /// values `Temperature / RefTemperature`; the temperature does not change during
    /// a burn.
    pub fn temperature_ratio(&self) -> f64 {
        self.config.temperature_c / self.config.ref_temperature_c
    }

    /// Tank pressure, kPa, when `fuel_kg` of fuel is left.
    ///
    /// Errors when the fuel mass is negative, not finite, or (blow-down) would
    /// leave no gas volume.
    pub fn pressure_kpa(&self, fuel_kg: f64) -> Result<f64> {
        if !(fuel_kg.is_finite() && fuel_kg >= 0.0) {
            return Err(ApsisError::invalid(
                CONTEXT,
                "fuel_mass_kg",
                fuel_kg,
                "the fuel left must be finite and >= 0 (tank exhausted?)",
            ));
        }
        match self.config.pressure_model {
            PressureModel::PressureRegulated => Ok(self.config.pressure_kpa),
            PressureModel::BlowDown => {
                let gas_volume_m3 = self.gas_volume_m3(fuel_kg);
                if gas_volume_m3 <= 0.0 {
                    return Err(ApsisError::invalid(
                        CONTEXT,
                        "fuel_mass_kg",
                        fuel_kg,
                        format!("fuel volume exceeds the {} m^3 tank", self.config.volume_m3),
                    ));
                }
                Ok(self.pv_kpa_m3 / gas_volume_m3)
            }
        }
    }

    /// Inverse of the blow-down law: the fuel left, kg, at which the tank pressure
    /// is `pressure_kpa` (for a regulated tank, an error: the pressure does not
    /// depend on the fuel).
    pub fn fuel_at_pressure_kg(&self, pressure_kpa: f64) -> Result<f64> {
        if self.config.pressure_model == PressureModel::PressureRegulated {
            return Err(ApsisError::invalid(
                CONTEXT,
                "pressure_model",
                "pressure_regulated",
                "a regulated tank's pressure does not depend on the fuel mass",
            ));
        }
        if !(pressure_kpa.is_finite() && pressure_kpa > 0.0) {
            return Err(ApsisError::invalid(
                CONTEXT,
                "pressure_kpa",
                pressure_kpa,
                "must be finite and > 0",
            ));
        }
        // V_g = PV / P, m_f = rho (V_tank - V_g).
        let fuel_kg = self.config.fuel_density_kg_m3
            * (self.config.volume_m3 - self.pv_kpa_m3 / pressure_kpa);
        if fuel_kg < 0.0 {
            return Err(ApsisError::invalid(
                CONTEXT,
                "pressure_kpa",
                pressure_kpa,
                "is below the pressure of the empty tank",
            ));
        }
        Ok(fuel_kg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closed-form arithmetic on O(1e3) numbers: a few ulps.
    const PRESSURE_TOL_KPA: f64 = 1e-9;

    #[test]
    fn blow_down_follows_the_isothermal_ideal_gas_law() {
        let tank = Tank::new(&TankConfig::fermi(1260.0)).unwrap();
        // Hand computation: V_g0 = 0.75 - 353.5/1260, V_g1 = 0.75 - 300/1260.
        let vg0_m3 = 0.75 - 353.5 / 1260.0;
        let vg1_m3 = 0.75 - 300.0 / 1260.0;
        let expected_kpa = 2005.0 * vg0_m3 / vg1_m3;
        let got_kpa = tank.pressure_kpa(300.0).unwrap();
        assert!((got_kpa - expected_kpa).abs() < PRESSURE_TOL_KPA);
        // Boyle: P V_g is the same at both fuel levels.
        let pv0 = tank.pressure_kpa(353.5).unwrap() * tank.gas_volume_m3(353.5);
        let pv1 = got_kpa * tank.gas_volume_m3(300.0);
        assert!((pv0 - pv1).abs() < PRESSURE_TOL_KPA);
        // Pressure at the initial fuel is the initial pressure.
        assert!((tank.pressure_kpa(353.5).unwrap() - 2005.0).abs() < PRESSURE_TOL_KPA);
        // Inverse law returns the fuel mass.
        let fuel_kg = tank.fuel_at_pressure_kg(got_kpa).unwrap();
        assert!((fuel_kg - 300.0).abs() < 1e-9);
    }

    #[test]
    fn regulated_tank_keeps_its_pressure() {
        let mut config = TankConfig::fermi(1004.0);
        config.pressure_model = PressureModel::PressureRegulated;
        let tank = Tank::new(&config).unwrap();
        assert_eq!(tank.pressure_kpa(10.0).unwrap(), 2005.0);
        assert!(tank.fuel_at_pressure_kg(1000.0).is_err());
    }

    #[test]
    fn bad_inputs_name_their_field() {
        let field_of = |c: &TankConfig| match c.validate() {
            Err(ApsisError::InvalidInput { field, .. }) => field,
            other => panic!("expected InvalidInput, got {other:?}"),
        };
        let mut c = TankConfig::fermi(1260.0);
        c.fuel_mass_kg = -1.0;
        assert_eq!(field_of(&c), "fuel_mass_kg");
        let mut c = TankConfig::fermi(1260.0);
        c.fuel_mass_kg = 1000.0; // 0.79 m^3 of fuel in a 0.75 m^3 tank
        assert_eq!(field_of(&c), "fuel_mass_kg");
        let mut c = TankConfig::fermi(0.0);
        c.fuel_mass_kg = 1.0;
        assert_eq!(field_of(&c), "fuel_density_kg_m3");
        let mut c = TankConfig::fermi(1260.0);
        c.ref_temperature_c = 0.0;
        assert_eq!(field_of(&c), "ref_temperature_c");
        let mut c = TankConfig::fermi(1260.0);
        c.volume_m3 = f64::NAN;
        assert_eq!(field_of(&c), "volume_m3");
        let tank = Tank::new(&TankConfig::fermi(1260.0)).unwrap();
        assert!(tank.pressure_kpa(-0.1).is_err());
        assert!(tank.pressure_kpa(f64::NAN).is_err());
        assert!(tank.pressure_kpa(0.75 * 1260.0).is_err());
    }

    #[test]
    fn config_rejects_unknown_fields() {
        let text = "fuel_mass_kg = 353.5\npressure_kpa = 2005\nvolume_m3 = 0.75\n\
                    fuel_density_kg_m3 = 1260\npresure_model = \"blow_down\"\n";
        assert!(toml::from_str::<TankConfig>(text).is_err());
        let ok = text.replace("presure_model", "pressure_model");
        let c: TankConfig = toml::from_str(&ok).unwrap();
        assert_eq!(c, TankConfig::fermi(1260.0));
    }
}
