//! Chemical thrusters and the propulsion system (tank + identical jets).
//!
//! ## GMAT's thrust and Isp polynomials
//! GMAT's `ChemicalThruster` (`src/base/hardware/ChemicalThruster.cpp`,
//! `CalculateThrustAndIsp`) gives the thrust of one thruster, N, and its specific
//! impulse, s, as functions of the tank pressure `P` (kPa) and the temperature ratio
//! `T_r = T / T_ref`:
//!
//! ```text
//! F(P, T_r) = C1 + C2 P + { C3 + C4 P + C5 P^2 + C6 P^C7 + C8 P^C9 + C10 P^C11
//!                           + C12 C13^(C14 P) } T_r^(1 + C15 + C16 P)
//! Isp(P, T_r) = the same form with K1..K16
//! ```
//!
//! GMAT builds `T_r` from the tank's Celsius values (`Temperature / RefTemperature`);
//! see [`super::tank::Tank::temperature_ratio`]. Terms whose leading coefficient is
//! zero are skipped, as GMAT does, so that `0 * 0^(negative)` cannot make a NaN.
//!
//! ## Tabulated blow-down curve
//! The paper (Fig. 1) gives Fermi's thrust per jet against the fuel used. That is
//! modelled as a piecewise-linear table of thrust per jet (N) against fuel used (kg,
//! counted from the tank's initial fuel), with a constant or tabulated Isp.
//!
//! ## Scale factors
//! With `n` jets firing, thrust scale factor `TSF`, duty cycle `DC` and
//! `g0` (GMAT `GravitationalAccel`, 9.81 m/s^2):
//!
//! ```text
//! applied thrust  = n TSF DC F
//! mass flow, Gmat = n DC F / (g0 Isp)          (TSF does not change the fuel use)
//! mass flow, ScaleBoth = n TSF DC F / (g0 Isp)
//! ```
//!
//! The `Gmat` line is GMAT's own: `appliedThrustMag = thrustScaleFactor * dutyCycle *
//! thrust` and `mDot = -thrust / (gravityAccel * impulse) * dutyCycle` in
//! `ChemicalThruster.cpp` (the older `thrust / thrustScaleFactor` form is commented
//! out there); the GMAT finite-burn reference in `tests/val_propulsion_gmat.rs`
//! confirms it.

use serde::{Deserialize, Serialize};

use super::tank::{Tank, TankConfig};
use crate::check::Limits;
use crate::constants::G0_GMAT_MS2;
use crate::{ApsisError, Result};

/// Number of coefficients in each GMAT polynomial (C1..C16, K1..K16).
pub const COEFFICIENT_COUNT: usize = 16;

const CONTEXT: &str = "propulsion thruster";
const SYSTEM_CONTEXT: &str = "propulsion system";

/// Thruster model settings; the `[propulsion.thruster]` table, chosen by `model`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum ThrusterConfig {
    /// GMAT `ChemicalThruster` polynomials in tank pressure and temperature ratio.
    GmatPolynomial {
        /// C1..C16 in GMAT's order, units making each term N (C1 in N, C2 in N/kPa,
        /// ...); 1 to 16 finite entries, missing trailing entries are 0. Required.
        /// Fermi: `[26.4]`.
        thrust_coefficients: Vec<f64>,
        /// K1..K16 in GMAT's order, units making each term s; 1 to 16 entries,
        /// missing trailing entries are 0. Required. Fermi: `[221.11]`.
        isp_coefficients: Vec<f64>,
    },
    /// Thrust per jet tabulated against fuel used (piecewise linear).
    Tabulated {
        /// Fuel used since the tank's initial fuel mass, kg; strictly increasing,
        /// at least 2 points, the first <= 0 so the start of the burn is covered.
        /// Required.
        fuel_used_kg: Vec<f64>,
        /// Thrust of one jet at each `fuel_used_kg`, N (> 0). Required.
        thrust_per_jet_n: Vec<f64>,
        /// Constant specific impulse, s, > 0. Give this or `isp_table_s`. Default: none.
        #[serde(default)]
        isp_s: Option<f64>,
        /// Specific impulse at each `fuel_used_kg`, s, > 0. Give this or `isp_s`.
        /// Default: none.
        #[serde(default)]
        isp_table_s: Option<Vec<f64>>,
    },
}

impl ThrusterConfig {
    /// Constant thrust and Isp in GMAT polynomial form (`C1 = thrust`, `K1 = isp`).
    pub fn constant(thrust_per_jet_n: f64, isp_s: f64) -> Self {
        Self::GmatPolynomial {
            thrust_coefficients: vec![thrust_per_jet_n],
            isp_coefficients: vec![isp_s],
        }
    }
}

/// How the thrust scale factor and duty cycle enter thrust and mass flow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ScaleConvention {
    /// GMAT: thrust = TSF DC F, mass flow = DC F / (g0 Isp).
    #[default]
    Gmat,
    /// Both scaled: thrust = TSF DC F, mass flow = TSF DC F / (g0 Isp).
    ScaleBoth,
}

/// Propulsion settings; the `[propulsion]` table of a problem file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PropulsionConfig {
    /// The propellant tank. Required.
    pub tank: TankConfig,
    /// The model of one jet (all firing jets are identical). Required.
    pub thruster: ThrusterConfig,
    /// Number of jets firing together, >= 1. Required. Fermi: 10 (of 12).
    pub jets_firing: u32,
    /// Thrust scale factor (dimensionless), > 0 (GMAT `ThrustScaleFactor`). Default 1.
    /// Fermi: 0.928.
    #[serde(default = "one")]
    pub thrust_scale_factor: f64,
    /// Duty cycle (dimensionless), in (0, 1] (GMAT `DutyCycle`). Default 1.
    #[serde(default = "one")]
    pub duty_cycle: f64,
    /// Standard gravity for the Isp to exhaust-velocity conversion, m/s^2 (GMAT
    /// `GravitationalAccel`), > 0. Default 9.81.
    #[serde(default = "default_g0")]
    pub g0_m_s2: f64,
    /// How `thrust_scale_factor` and `duty_cycle` enter thrust and mass flow:
    /// `gmat` or `scale_both`. Default `gmat`.
    #[serde(default)]
    pub convention: ScaleConvention,
}

fn one() -> f64 {
    1.0
}

fn default_g0() -> f64 {
    G0_GMAT_MS2
}

impl PropulsionConfig {
    /// The GMAT reference case of `/work/shared/reference` (`burn_10jets_dry4002.5`):
    /// Fermi's tank, ten 26.4 N jets of 221.11 s, TSF 0.928, DC 1, g0 9.81, with the
    /// given fuel density, kg/m^3 (the reference used GMAT's 1260).
    pub fn fermi_gmat_reference(fuel_density_kg_m3: f64) -> Self {
        Self {
            tank: TankConfig::fermi(fuel_density_kg_m3),
            thruster: ThrusterConfig::constant(26.4, 221.11),
            jets_firing: 10,
            thrust_scale_factor: 0.928,
            duty_cycle: 1.0,
            g0_m_s2: G0_GMAT_MS2,
            convention: ScaleConvention::Gmat,
        }
    }

    /// Check every field (and that the thruster works at the initial tank state);
    /// the error names the field and its value.
    pub fn validate(&self) -> Result<()> {
        PropulsionSystem::new(self).map(|_| ())
    }
}

/// Thrust and Isp of one jet, compiled from a [`ThrusterConfig`].
#[derive(Debug, Clone, PartialEq)]
enum ThrusterModel {
    Polynomial {
        c: [f64; COEFFICIENT_COUNT],
        k: [f64; COEFFICIENT_COUNT],
    },
    Table {
        fuel_used_kg: Vec<f64>,
        thrust_per_jet_n: Vec<f64>,
        isp: IspCurve,
    },
}

#[derive(Debug, Clone, PartialEq)]
enum IspCurve {
    Constant(f64),
    Table(Vec<f64>),
}

impl ThrusterModel {
    fn new(config: &ThrusterConfig) -> Result<Self> {
        match config {
            ThrusterConfig::GmatPolynomial {
                thrust_coefficients,
                isp_coefficients,
            } => Ok(Self::Polynomial {
                c: coefficients("thrust_coefficients", thrust_coefficients)?,
                k: coefficients("isp_coefficients", isp_coefficients)?,
            }),
            ThrusterConfig::Tabulated {
                fuel_used_kg,
                thrust_per_jet_n,
                isp_s,
                isp_table_s,
            } => {
                check_table_abscissae(fuel_used_kg)?;
                check_table_values("thrust_per_jet_n", thrust_per_jet_n, fuel_used_kg.len())?;
                let isp = match (isp_s, isp_table_s) {
                    (Some(isp), None) => {
                        ISP_S.check(CONTEXT, "isp_s", *isp)?;
                        IspCurve::Constant(*isp)
                    }
                    (None, Some(table)) => {
                        check_table_values("isp_table_s", table, fuel_used_kg.len())?;
                        IspCurve::Table(table.clone())
                    }
                    _ => {
                        return Err(ApsisError::invalid(
                            CONTEXT,
                            "isp_s",
                            format!("{isp_s:?} with isp_table_s {isp_table_s:?}"),
                            "give exactly one of `isp_s` and `isp_table_s`",
                        ))
                    }
                };
                Ok(Self::Table {
                    fuel_used_kg: fuel_used_kg.clone(),
                    thrust_per_jet_n: thrust_per_jet_n.clone(),
                    isp,
                })
            }
        }
    }

    /// (thrust of one jet N, Isp s), not yet checked for sign.
    fn thrust_and_isp(
        &self,
        pressure_kpa: f64,
        temperature_ratio: f64,
        fuel_used_kg: f64,
    ) -> Result<(f64, f64)> {
        match self {
            Self::Polynomial { c, k } => Ok((
                gmat_polynomial(c, pressure_kpa, temperature_ratio),
                gmat_polynomial(k, pressure_kpa, temperature_ratio),
            )),
            Self::Table {
                fuel_used_kg: xs,
                thrust_per_jet_n,
                isp,
            } => {
                let (i, w) = locate(xs, fuel_used_kg)?;
                let thrust = lerp(thrust_per_jet_n, i, w);
                let isp = match isp {
                    IspCurve::Constant(v) => *v,
                    IspCurve::Table(ys) => lerp(ys, i, w),
                };
                Ok((thrust, isp))
            }
        }
    }
}

/// GMAT's thrust/Isp polynomial (module docs), coefficients 0-based: `a[0]` is C1.
fn gmat_polynomial(a: &[f64; COEFFICIENT_COUNT], p_kpa: f64, temperature_ratio: f64) -> f64 {
    let mut inner = a[2] + p_kpa * (a[3] + p_kpa * a[4]);
    // Power and exponential terms, skipped when their factor is zero (GMAT's
    // "simple expressions" shortcut) so that 0 * inf cannot appear.
    for (factor, exponent) in [(a[5], a[6]), (a[7], a[8]), (a[9], a[10])] {
        if factor != 0.0 {
            inner += factor * p_kpa.powf(exponent);
        }
    }
    if a[11] != 0.0 {
        inner += a[11] * a[12].powf(a[13] * p_kpa);
    }
    let temperature_factor = temperature_ratio.powf(1.0 + a[14] + a[15] * p_kpa);
    a[0] + a[1] * p_kpa + inner * temperature_factor
}

fn coefficients(field: &str, values: &[f64]) -> Result<[f64; COEFFICIENT_COUNT]> {
    if values.is_empty() || values.len() > COEFFICIENT_COUNT {
        return Err(ApsisError::invalid(
            CONTEXT,
            field,
            format!("{} entries", values.len()),
            "needs 1 to 16 coefficients (GMAT's C1..C16 / K1..K16)",
        ));
    }
    // Wide: the terms' units differ (N, N/kPa, exponents), but no real thruster
    // has a coefficient of a billion.
    const COEFFICIENT: Limits = Limits::closed(-1e9, 1e9, "");
    let mut out = [0.0; COEFFICIENT_COUNT];
    for (i, &v) in values.iter().enumerate() {
        COEFFICIENT.check(CONTEXT, &format!("{field}[{i}]"), v)?;
        out[i] = v;
    }
    Ok(out)
}

fn check_table_abscissae(xs: &[f64]) -> Result<()> {
    if xs.len() < 2 {
        return Err(ApsisError::invalid(
            CONTEXT,
            "fuel_used_kg",
            format!("{} points", xs.len()),
            "a table needs at least 2 points",
        ));
    }
    for (i, &x) in xs.iter().enumerate() {
        if !x.is_finite() || (i > 0 && x <= xs[i - 1]) {
            return Err(ApsisError::invalid(
                CONTEXT,
                format!("fuel_used_kg[{i}]"),
                x,
                "must be finite and strictly increasing",
            ));
        }
        // The same bound as a spacecraft's total mass (`spacecraft.total_mass_kg`).
        if x.abs() > 4e6 {
            return Err(ApsisError::invalid(
                CONTEXT,
                format!("fuel_used_kg[{i}]"),
                crate::error::readable_f64(x),
                "must be within [-4e6, 4e6] kg (the range of a spacecraft's mass)",
            ));
        }
    }
    if xs[0] > 0.0 {
        return Err(ApsisError::invalid(
            CONTEXT,
            "fuel_used_kg[0]",
            xs[0],
            "must be <= 0 so that the table covers the full tank",
        ));
    }
    Ok(())
}

fn check_table_values(field: &str, ys: &[f64], expected_len: usize) -> Result<()> {
    if ys.len() != expected_len {
        return Err(ApsisError::invalid(
            CONTEXT,
            field,
            format!("{} entries", ys.len()),
            format!("must have one entry per fuel_used_kg point ({expected_len})"),
        ));
    }
    // Thrust of one jet: a 1 mN thruster to a 10 MN first-stage engine.
    const THRUST_N: Limits = Limits::above(0.0, 1e7, "N");
    let range = if field == "isp_table_s" {
        ISP_S
    } else {
        THRUST_N
    };
    for (i, &y) in ys.iter().enumerate() {
        range.check(CONTEXT, &format!("{field}[{i}]"), y)?;
    }
    Ok(())
}

/// Rounding of a difference of spacecraft masses, kg: a few ulps of the largest mass
/// a problem file allows (4e6 kg, ulp 4.7e-10 kg). A microgram of fuel.
const MASS_ROUNDING_KG: f64 = 1e-9;

/// Specific impulse: cold gas (about 60 s) to gridded ion engines (about 10000 s).
const ISP_S: Limits = Limits::above(0.0, 20000.0, "s");

/// Interval index and weight of `x` in the strictly increasing `xs`.
///
/// Fuel used is `initial fuel - fuel left`, and the fuel left comes from a mass
/// difference (`total - dry`): at the table's ends it is off by the rounding of the
/// spacecraft's mass, e.g. -1.7e-13 kg at the start of a burn from a nearly empty
/// tank of a 4356 kg spacecraft. An `x` within [`MASS_ROUNDING_KG`] outside the
/// table is taken at the end it rounds away from.
fn locate(xs: &[f64], x: f64) -> Result<(usize, f64)> {
    let last = xs.len() - 1;
    let rounding = MASS_ROUNDING_KG;
    let x = if (xs[0] - rounding..xs[0]).contains(&x) {
        xs[0]
    } else if (xs[last]..=xs[last] + rounding).contains(&x) {
        xs[last]
    } else {
        x
    };
    if !(x >= xs[0] && x <= xs[last]) {
        return Err(ApsisError::Model {
            model: "tabulated thruster".into(),
            reason: format!(
                "fuel used {x} kg is outside the table ({} to {} kg)",
                xs[0], xs[last]
            ),
        });
    }
    // partition_point: first index with xs[i] > x; the interval starts one before.
    let i = xs.partition_point(|&v| v <= x).clamp(1, last) - 1;
    Ok((i, (x - xs[i]) / (xs[i + 1] - xs[i])))
}

fn lerp(ys: &[f64], i: usize, w: f64) -> f64 {
    ys[i] + w * (ys[i + 1] - ys[i])
}

/// Propulsion performance at one tank state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Performance {
    /// Total applied thrust of all firing jets, N: `n TSF DC F`.
    pub thrust_n: f64,
    /// Total propellant mass flow, kg/s (positive: the tank empties).
    pub mass_flow_kg_s: f64,
    /// Model thrust of one jet before scale factor and duty cycle, `F`, N.
    pub thrust_per_jet_n: f64,
    /// Specific impulse of one jet, s.
    pub isp_s: f64,
    /// Tank pressure, kPa.
    pub pressure_kpa: f64,
}

impl Performance {
    /// Effective exhaust velocity `thrust / mass flow`, m/s. Under the `Gmat`
    /// convention this is `TSF g0 Isp`, under `ScaleBoth` it is `g0 Isp`.
    pub fn exhaust_velocity_m_s(&self) -> f64 {
        self.thrust_n / self.mass_flow_kg_s
    }
}

/// A validated tank feeding `n` identical jets.
#[derive(Debug, Clone, PartialEq)]
pub struct PropulsionSystem {
    tank: Tank,
    thruster: ThrusterModel,
    jets_firing: f64,
    thrust_scale_factor: f64,
    duty_cycle: f64,
    g0_m_s2: f64,
    convention: ScaleConvention,
}

impl PropulsionSystem {
    /// Validate the settings and build the model. Also checks that thrust and Isp
    /// are positive at the initial tank state.
    pub fn new(config: &PropulsionConfig) -> Result<Self> {
        let tank = Tank::new(&config.tank)?;
        let thruster = ThrusterModel::new(&config.thruster)?;
        if config.jets_firing == 0 {
            return Err(ApsisError::invalid(
                SYSTEM_CONTEXT,
                "jets_firing",
                config.jets_firing,
                "at least one jet must fire",
            ));
        }
        // Standard gravity is a convention (9.80665 or GMAT's 9.81), not a free
        // parameter: anything far from it is a unit slip.
        const G0_M_S2: Limits = Limits::closed(9.7, 9.9, "m/s^2");
        const THRUST_SCALE: Limits = Limits::above(0.0, 2.0, "").usual(0.5, 1.1);
        const JETS: Limits = Limits::closed(1.0, 1000.0, "");
        JETS.check(SYSTEM_CONTEXT, "jets_firing", f64::from(config.jets_firing))?;
        THRUST_SCALE.check(
            SYSTEM_CONTEXT,
            "thrust_scale_factor",
            config.thrust_scale_factor,
        )?;
        G0_M_S2.check(SYSTEM_CONTEXT, "g0_m_s2", config.g0_m_s2)?;
        if !(config.duty_cycle.is_finite() && config.duty_cycle > 0.0 && config.duty_cycle <= 1.0) {
            return Err(ApsisError::invalid(
                SYSTEM_CONTEXT,
                "duty_cycle",
                config.duty_cycle,
                "must be in (0, 1]",
            ));
        }
        let system = Self {
            tank,
            thruster,
            jets_firing: f64::from(config.jets_firing),
            thrust_scale_factor: config.thrust_scale_factor,
            duty_cycle: config.duty_cycle,
            g0_m_s2: config.g0_m_s2,
            convention: config.convention,
        };
        system.performance(system.tank.initial_fuel_kg())?;
        Ok(system)
    }

    /// This system with its thrust scale factor multiplied by `k` (a Monte Carlo
    /// trial's hardware draw or a planner's estimate). The factor was range-checked
    /// when the system was built from the user's file; the product is only refused
    /// outside the hard limits, never warned about, so per-trial copies print
    /// nothing.
    pub fn with_thrust_scale(&self, k: f64) -> Result<Self> {
        let tsf = self.thrust_scale_factor * k;
        if !(k.is_finite() && k > 0.0 && tsf <= 2.0) {
            return Err(ApsisError::invalid(
                SYSTEM_CONTEXT,
                "thrust_scale_factor (scaled)",
                tsf,
                format!("a factor {k} on {} leaves (0, 2]", self.thrust_scale_factor),
            ));
        }
        let mut out = self.clone();
        out.thrust_scale_factor = tsf;
        out.performance(out.tank.initial_fuel_kg())?;
        Ok(out)
    }

    /// The tank.
    pub fn tank(&self) -> &Tank {
        &self.tank
    }

    /// Fuel in the tank at the start, kg.
    pub fn initial_fuel_kg(&self) -> f64 {
        self.tank.initial_fuel_kg()
    }

    /// Standard gravity of the Isp conversion, m/s^2.
    pub fn g0_m_s2(&self) -> f64 {
        self.g0_m_s2
    }

    /// Applied thrust over the model thrust of one jet: jets x duty cycle x thrust
    /// scale factor (the same in both conventions; they differ in the mass flow only).
    pub fn applied_thrust_per_jet_factor(&self) -> f64 {
        self.thrust_scale_factor * (self.jets_firing * self.duty_cycle)
    }

    /// Thrust, mass flow, per-jet thrust, Isp and tank pressure when `fuel_kg` of
    /// fuel is left. No allocation on success.
    pub fn performance(&self, fuel_kg: f64) -> Result<Performance> {
        let pressure_kpa = self.tank.pressure_kpa(fuel_kg)?;
        let fuel_used_kg = self.tank.initial_fuel_kg() - fuel_kg;
        let (thrust_per_jet_n, isp_s) = self.thruster.thrust_and_isp(
            pressure_kpa,
            self.tank.temperature_ratio(),
            fuel_used_kg,
        )?;
        let usable = thrust_per_jet_n.is_finite()
            && thrust_per_jet_n >= 0.0
            && isp_s.is_finite()
            && isp_s > 0.0;
        if !usable {
            return Err(ApsisError::Model {
                model: "chemical thruster".into(),
                reason: format!(
                    "thrust {thrust_per_jet_n} N and Isp {isp_s} s at {pressure_kpa} kPa \
                     ({fuel_kg} kg of fuel left): need thrust >= 0 and Isp > 0"
                ),
            });
        }
        let duty_thrust_n = self.jets_firing * self.duty_cycle * thrust_per_jet_n;
        let flow_scale = match self.convention {
            ScaleConvention::Gmat => 1.0,
            ScaleConvention::ScaleBoth => self.thrust_scale_factor,
        };
        Ok(Performance {
            thrust_n: self.thrust_scale_factor * duty_thrust_n,
            mass_flow_kg_s: flow_scale * duty_thrust_n / (self.g0_m_s2 * isp_s),
            thrust_per_jet_n,
            isp_s,
            pressure_kpa,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Arithmetic on O(1..1e3) values: a few ulps.
    const TIGHT: f64 = 1e-12;

    fn poly(c: &[f64]) -> [f64; COEFFICIENT_COUNT] {
        coefficients("c", c).unwrap()
    }

    #[test]
    fn polynomial_terms_match_hand_evaluation() {
        // Each term on its own at P = 1500 kPa, T_r = 1.1 (hand-evaluated forms of
        // the GMAT formula in the module docs).
        let p = 1500.0_f64;
        let tr = 1.1_f64;
        let cases: [(Vec<f64>, f64); 6] = [
            (vec![2.0, 0.01], 2.0 + 0.01 * p),
            (vec![0.0, 0.0, 3.0], 3.0 * tr),
            (
                vec![0.0, 0.0, 0.0, 1e-3, 1e-7],
                (1e-3 * p + 1e-7 * p * p) * tr,
            ),
            (vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.5], 0.5 * p.sqrt() * tr),
            (
                vec![0.0; 11].into_iter().chain([2.0, 1.001, 0.5]).collect(),
                2.0 * 1.001_f64.powf(0.5 * p) * tr,
            ),
            (
                vec![0.0, 0.0, 4.0]
                    .into_iter()
                    .chain([0.0; 11])
                    .chain([0.2, 1e-4])
                    .collect(),
                4.0 * tr.powf(1.2 + 1e-4 * p),
            ),
        ];
        for (c, expected) in cases {
            let got = gmat_polynomial(&poly(&c), p, tr);
            assert!(
                (got - expected).abs() < TIGHT * expected.abs().max(1.0),
                "{c:?}: {got} vs {expected}"
            );
        }
    }

    #[test]
    fn zero_factor_terms_cannot_make_nan() {
        // C13 = 0 with C14 P < 0 would be 0^(-x) = inf; C12 = 0 switches it off.
        let c = poly(&[
            10.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0,
        ]);
        assert_eq!(gmat_polynomial(&c, 0.0, 1.0), 10.0);
    }

    #[test]
    fn thrust_scale_on_a_built_system_equals_building_with_the_scaled_factor() {
        let config = PropulsionConfig::fermi_gmat_reference(1260.0);
        let system = PropulsionSystem::new(&config).unwrap();
        // 1.25 x 0.928 = 1.16 is outside the usual 0.5-1.1 (a warning when read from a
        // file), inside the hard limit of 2.
        let scaled = system.with_thrust_scale(1.25).unwrap();
        let direct = PropulsionSystem::new(&PropulsionConfig {
            thrust_scale_factor: 0.928 * 1.25,
            ..config
        })
        .unwrap();
        assert_eq!(scaled, direct);
        for k in [0.0, -1.0, f64::NAN, 3.0] {
            assert!(system.with_thrust_scale(k).is_err(), "factor {k}");
        }
    }

    #[test]
    fn conventions_scale_thrust_and_flow_as_documented() {
        let config = PropulsionConfig::fermi_gmat_reference(1260.0);
        let gmat = PropulsionSystem::new(&config).unwrap();
        let both = PropulsionSystem::new(&PropulsionConfig {
            convention: ScaleConvention::ScaleBoth,
            ..config.clone()
        })
        .unwrap();
        let a = gmat.performance(353.5).unwrap();
        let b = both.performance(353.5).unwrap();
        // Closed forms: thrust = 10 * 0.928 * 26.4, flow = 10 * 26.4 / (9.81 * 221.11).
        assert!((a.thrust_n - 10.0 * 0.928 * 26.4).abs() < TIGHT * 1e3);
        assert!((a.mass_flow_kg_s - 264.0 / (9.81 * 221.11)).abs() < TIGHT);
        assert_eq!(a.thrust_n, b.thrust_n);
        assert!((b.mass_flow_kg_s - 0.928 * a.mass_flow_kg_s).abs() < TIGHT);
        assert!((a.exhaust_velocity_m_s() - 0.928 * 9.81 * 221.11).abs() < 1e-9);
        assert!((b.exhaust_velocity_m_s() - 9.81 * 221.11).abs() < 1e-9);
        assert_eq!(a.pressure_kpa, 2005.0);
    }

    #[test]
    fn tabulated_curve_is_piecewise_linear_in_fuel_used() {
        let config = PropulsionConfig {
            thruster: ThrusterConfig::Tabulated {
                fuel_used_kg: vec![0.0, 100.0, 353.5],
                thrust_per_jet_n: vec![26.6, 24.0, 20.0],
                isp_s: None,
                isp_table_s: Some(vec![228.0, 224.0, 220.0]),
            },
            ..PropulsionConfig::fermi_gmat_reference(1260.0)
        };
        let system = PropulsionSystem::new(&config).unwrap();
        // 25 kg used: a quarter of the way along the first segment.
        let perf = system.performance(353.5 - 25.0).unwrap();
        assert!((perf.thrust_per_jet_n - (26.6 - 0.25 * 2.6)).abs() < TIGHT);
        assert!((perf.isp_s - 227.0).abs() < TIGHT);
        // Exactly on a breakpoint and at the last point.
        assert!((system.performance(253.5).unwrap().thrust_per_jet_n - 24.0).abs() < TIGHT);
        assert!((system.performance(0.0).unwrap().thrust_per_jet_n - 20.0).abs() < TIGHT);
    }

    #[test]
    fn tabulated_curve_takes_a_rounding_error_at_its_ends() {
        // A nearly empty tank (issue 14): the fuel left is a mass difference,
        // total - dry = 4356 - (4356 - 0.3535), which is 1.7e-13 kg above the tank's
        // 0.3535 kg, so the fuel used is -1.7e-13 kg: the start of the table.
        let mut config = PropulsionConfig {
            thruster: ThrusterConfig::Tabulated {
                fuel_used_kg: vec![0.0, 0.3535],
                thrust_per_jet_n: vec![26.6, 26.0],
                isp_s: Some(221.11),
                isp_table_s: None,
            },
            ..PropulsionConfig::fermi_gmat_reference(1004.0)
        };
        config.tank.fuel_mass_kg = 0.3535;
        let system = PropulsionSystem::new(&config).unwrap();
        let fuel_left_kg = 4356.0 - (4356.0 - 0.3535);
        assert!(
            fuel_left_kg > 0.3535,
            "the case needs the rounding: {fuel_left_kg}"
        );
        let perf = system.performance(fuel_left_kg).unwrap();
        assert_eq!(perf.thrust_per_jet_n, 26.6);
        // A real excursion outside the table is still an error.
        assert!(system.performance(0.3535 + 1e-6).is_err());
    }

    #[test]
    fn bad_settings_name_their_field() {
        let field_of = |c: &PropulsionConfig| match c.validate() {
            Err(ApsisError::InvalidInput { field, .. }) => field,
            other => panic!("expected InvalidInput, got {other:?}"),
        };
        let base = PropulsionConfig::fermi_gmat_reference(1260.0);
        let with = |f: &dyn Fn(&mut PropulsionConfig)| {
            let mut c = base.clone();
            f(&mut c);
            c
        };
        assert_eq!(field_of(&with(&|c| c.jets_firing = 0)), "jets_firing");
        assert_eq!(field_of(&with(&|c| c.duty_cycle = 1.5)), "duty_cycle");
        assert_eq!(
            field_of(&with(&|c| c.thrust_scale_factor = -0.9)),
            "thrust_scale_factor"
        );
        assert_eq!(field_of(&with(&|c| c.g0_m_s2 = f64::NAN)), "g0_m_s2");
        assert_eq!(
            field_of(&with(&|c| c.thruster = ThrusterConfig::GmatPolynomial {
                thrust_coefficients: vec![],
                isp_coefficients: vec![300.0],
            })),
            "thrust_coefficients"
        );
        assert_eq!(
            field_of(&with(&|c| c.thruster = ThrusterConfig::Tabulated {
                fuel_used_kg: vec![0.0, 100.0, 50.0],
                thrust_per_jet_n: vec![1.0, 1.0, 1.0],
                isp_s: Some(200.0),
                isp_table_s: None,
            })),
            "fuel_used_kg[2]"
        );
        // Isp of zero at the initial state is a model error, not a panic.
        assert!(with(&|c| c.thruster = ThrusterConfig::constant(26.4, 0.0))
            .validate()
            .is_err());
    }

    #[test]
    fn config_parses_from_toml_and_rejects_typos() {
        let text = r#"
            jets_firing = 10
            thrust_scale_factor = 0.928
            [tank]
            fuel_mass_kg = 353.5
            pressure_kpa = 2005
            volume_m3 = 0.75
            fuel_density_kg_m3 = 1260
            [thruster]
            model = "gmat_polynomial"
            thrust_coefficients = [26.4]
            isp_coefficients = [221.11]
        "#;
        let config: PropulsionConfig = toml::from_str(text).unwrap();
        assert_eq!(config, PropulsionConfig::fermi_gmat_reference(1260.0));
        let typo = text.replace("isp_coefficients", "isp_coeficients");
        assert!(toml::from_str::<PropulsionConfig>(&typo).is_err());
        let typo = text.replace("jets_firing", "jets");
        assert!(toml::from_str::<PropulsionConfig>(&typo).is_err());
    }
}
