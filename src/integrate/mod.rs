//! Adaptive explicit Runge-Kutta integrators with dense output and event location.
