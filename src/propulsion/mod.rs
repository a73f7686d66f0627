//! Propulsion: blow-down tank, chemical thrusters, finite burns.
//!
//! The model follows GMAT's `ChemicalTank` and `ChemicalThruster`, which the Fermi
//! orbit-raise paper used:
//!
//! - [`tank`]: tank pressure from the fuel left (isothermal ideal-gas blow-down, or
//!   regulated).
//! - [`thruster`]: thrust and Isp of one jet (GMAT's C1..C16 / K1..K16 polynomials in
//!   pressure and temperature ratio, or a tabulated thrust-against-fuel-used curve
//!   like the paper's Fig. 1), and the [`thruster::PropulsionSystem`] that scales
//!   them by the number of jets, thrust scale factor and duty cycle.
//! - [`burn`]: finite-burn right-hand side for the propagator, the rocket equation,
//!   and burn summaries (fuel, delta-V, mean thrust, pressures).

pub mod burn;
pub mod tank;
pub mod thruster;

pub use burn::{
    burn_for_delta_v, delta_v_for_fuel_m_s, fuel_for_delta_v_kg, simulate_burn,
    thrust_contribution, BurnSummary, BurnType, FiniteBurn, LocalFrame, ThrustContribution,
    ThrustDirection,
};
pub use tank::{PressureModel, Tank, TankConfig};
pub use thruster::{
    Performance, PropulsionConfig, PropulsionSystem, ScaleConvention, ThrusterConfig,
};
