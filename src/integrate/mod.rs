//! Adaptive explicit Runge-Kutta integrators with dense output and event location, and a
//! fixed-step Störmer-Cowell predictor-corrector for coasts.

pub mod dop853;
pub mod events;
pub mod options;
pub mod stormer;
pub mod tableau;
