//! # apsis
//!
//! Fuel-optimal orbit-raise campaigns for a spacecraft in low Earth orbit, designed
//! and proven with high-fidelity simulation.
//!
//! The physical problem: a spacecraft with state
//! `x = (r, v, m)` in the EarthMJ2000Eq (EME2000) inertial frame obeys
//!
//! ```text
//! dr/dt = v
//! dv/dt = a_grav(r, t) + a_drag(r, v, t) + a_srp(r, t) + a_3b(r, t) + T(t) u(t) / m
//! dm/dt = -mdot(t)
//! ```
//!
//! where the thrust `T` and mass flow `mdot` come from a blow-down tank whose pressure
//! falls as fuel is used. A campaign is a sequence of finite burns (epochs and
//! durations) chosen to minimise total fuel subject to reaching a target orbit,
//! staying inside an altitude band and keeping an end-of-life reserve.
//!
//! Module map (see `ARCHITECTURE.md`):
//! - [`time`]: epochs, time scales, GMAT and ISO 8601 parsing.
//! - [`frames`]: EME2000 to Earth-fixed (IAU-1976/1980, GMST 1982, EOP), local frames.
//! - [`bodies`]: Sun and Moon ephemerides.
//! - [`dynamics`]: force models behind [`dynamics::ForceModel`].
//! - [`integrate`]: adaptive Runge-Kutta integrators with dense output and events.
//! - [`elements`]: Keplerian and mean elements.
//! - [`propagate`]: the propagator that joins dynamics, integrator and events.
//! - [`propulsion`]: tank, thrusters, finite burns.
//! - [`schema`]: the problem file; [`formats`]: CCSDS, thrust history, GMAT script; [`report`]: Markdown, HTML, plots.

pub mod apsides;
pub mod bodies;
pub mod campaign;
pub mod check;
pub mod cli;
pub mod commands;
pub mod constants;
pub mod covariance;
pub mod data;
pub mod dynamics;
pub mod elements;
pub mod eol;
pub mod error;
pub mod files;
pub mod formats;
pub mod frames;
pub mod integrate;
pub mod layers;
pub mod mc;
pub mod optimize;
pub mod orbit_measure;
pub mod propagate;
pub mod propulsion;
pub mod report;
pub mod scenario;
pub mod schema;
pub mod scp;
pub mod state;
pub mod targeter;
pub mod time;
pub mod variational;

pub use error::{ApsisError, Result};
pub use state::SpacecraftState;
