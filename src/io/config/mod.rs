//! The problem-file schema of the commands' own tables: plain serde structs with
//! `deny_unknown_fields` and their range checks (`validate`). This is the config
//! floor of [`crate::layers`]: it uses only the floors below it (foundation and
//! physics: constants, time, propulsion, propagator settings, orbit measure), so
//! every model can read its settings from here without importing the others.
//!
//! `[campaign]`, `[target]` (with the targeter's goal vocabulary), `[eol]` and `[montecarlo]`
//! (error models, `[montecarlo.flow]`, the campaign study's table) live here; the core tables
//! (`[spacecraft]`, `[initial_state]`, `[force_model]`, ...) and [`Problem`] itself in
//! [`crate::io::problem`]; `[optimizer]` in [`crate::optimize::config`] (counted on
//! this floor). The old paths (`campaign::config`, `target::config`, `eol::EolConfig`,
//! `mc::settings`, ...) re-export these types.
//!
//! [`Problem`]: crate::io::problem::Problem

pub mod campaign;
pub mod eol;
pub mod montecarlo;
pub mod montecarlo_campaign;
pub mod montecarlo_flow;
pub mod target;
