//! The `[campaign]` table of a problem file. The schema lives in the config floor,
//! [`crate::io::config::campaign`] (see [`crate::layers`]); this path re-exports it.

pub use crate::io::config::campaign::*;
