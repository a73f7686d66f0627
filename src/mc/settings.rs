//! The `[montecarlo]` error models. The schema lives in the config floor,
//! [`crate::io::config::montecarlo`] (see [`crate::layers`]); this path re-exports it.

pub use crate::io::config::montecarlo::*;
