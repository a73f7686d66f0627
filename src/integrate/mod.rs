//! Adaptive explicit Runge-Kutta integrators with dense output and event location.

pub mod dop853;
pub mod events;
pub mod options;
pub mod tableau;
