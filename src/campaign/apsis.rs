//! Where to burn. Moved below the campaign and the end of life, to
//! [`crate::apsides`] (see [`crate::layers`]); this path re-exports it.

pub use crate::apsides::*;
