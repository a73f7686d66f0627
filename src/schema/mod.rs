//! The problem file's schema: plain serde structs with `deny_unknown_fields` and
//! their plausibility checks (`validate`), one module per table. This floor of
//! [`crate::layers`] sits under every pipeline and uses only the floors below it
//! (foundation, physics, file formats), so every model reads its settings from here
//! without importing another model.
//!
//! - [`problem`]: [`Problem`] itself and the core tables (`[spacecraft]`,
//!   `[initial_state]`, `[force_model]`, `[propagator]`, ...);
//! - [`od_input`]: the initial state from an OPM, an OEM or any frame;
//! - [`campaign`], [`target`] (with the targeter's goal vocabulary), [`eol`],
//!   [`optimizer`], [`montecarlo`] (error models), [`montecarlo_flow`] and
//!   [`montecarlo_campaign`]: the commands' own tables.
//!
//! [`Problem`]: crate::schema::problem::Problem

pub mod campaign;
pub mod eol;
pub mod montecarlo;
pub mod montecarlo_campaign;
pub mod montecarlo_flow;
pub mod od_input;
pub mod optimizer;
pub mod problem;
pub mod target;
