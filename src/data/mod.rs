//! The Earth-orientation and space-weather files a run reads, where they live, and
//! what a run rests on.
//!
//! - [`store`]: which files are used by default (the bundled `data/` folder, or the
//!   newer copies `apsis data update` put in the folder named by `APSIS_DATA_DIR`),
//!   and their observed / predicted spans (`apsis data status`).
//! - [`update`]: `apsis data update`: fetch, verify, replace atomically, keep the old copy.
//! - [`usage`]: what one run used (spans, predicted or extrapolated inputs, fallbacks),
//!   for every report.

pub mod store;
pub mod update;
pub mod usage;
