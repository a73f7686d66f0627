//! Monte Carlo analysis of a single burn (paper section 3, Table 3, equations 1-4,
//! Appendix A).
//!
//! A study of `n` trials perturbs the operational chain where the paper does:
//!
//! 1. the orbit-determination state at the data cutoff gets an offset drawn from
//!    the Appendix A covariance ([`covariance`]), and Cd and Cr get normal biases
//!    ([`plan`]);
//! 2. the burn is targeted from that perturbed state (by the caller);
//! 3. the targeted burn is executed with a magnitude error of 1-sigma
//!    `1.33e-4 km/s + 2.5 % |dv|` (equations 1-2) and a pointing cone error of
//!    1 deg 1-sigma with uniform azimuth ([`maneuver`]);
//! 4. the post-burn arc receives random-walk kicks every 12 h (equations 3-4,
//!    [`stochastic`]);
//! 5. the final states are summarised ([`stats`]) and written per trial ([`results`]);
//!    the report layer plots them ([`crate::report::montecarlo_plot`]).
//!
//! Every random input of a trial is drawn up front into a [`plan::TrialPlan`] from
//! ChaCha20 streams keyed by (study seed, error source) and selected by the trial
//! index ([`rng`]), so results do not depend on thread count or sharding. The
//! [`driver`] runs any trial closure `Fn(&TrialPlan) -> Result<TrialOutcome>` in
//! parallel with rayon.
//!
//! ```
//! use apsis::mc::{driver, plan::McModel, results::Shard};
//! use apsis::schema::montecarlo::McSettings;
//! use hifitime::Duration;
//! # fn main() -> apsis::Result<()> {
//! let model = McModel::new(McSettings { trials: 8, ..McSettings::default() })?;
//! let options = driver::RunOptions {
//!     post_burn_arc: Duration::from_seconds(108_621.809),
//!     quiet: true,
//!     label: "trials",
//!     extra_config_hash: 0,
//!     nominal_final: None,
//! };
//! // A stand-in trial: the perturbed initial state, unpropagated.
//! let table = driver::run_shard(&model, Shard::WHOLE, &options, |plan| {
//!     let r = nalgebra::Vector3::new(-1368.95, -6097.89, 2910.01) + plan.initial_delta_position_km;
//!     let v = nalgebra::Vector3::new(7.46047, -1.35143, 0.685633) + plan.initial_delta_velocity_kms;
//!     Ok(apsis::mc::results::TrialOutcome {
//!         final_position_km: r, final_velocity_kms: v, osc_sma_km: 6917.0, osc_ecc: 0.0,
//!         mean_sma_km: None, mean_ecc: None, planned_dv_kms: None, executed_dv_kms: None,
//!         burn_duration_s: None, fuel_used_kg: None,
//!     })
//! })?;
//! assert_eq!(table.rows.len(), 8);
//! # Ok(())
//! # }
//! ```

pub mod campaign_mc;
pub mod campaign_plan;
pub mod driver;
pub mod flow;
pub mod maneuver;
pub mod plan;
pub mod report;
pub mod results;
pub mod rng;
pub mod shares;
pub mod single_burn;
pub mod stats;
pub mod stochastic;

pub use driver::{run_shard, run_trials, RunOptions};
pub use plan::{McModel, TrialPlan};
pub use results::{ResultsTable, Shard, TrialOutcome, TrialRecord};
