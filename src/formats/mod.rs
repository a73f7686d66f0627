//! The file formats apsis reads and writes, each in its own module with the
//! standard it follows: CCSDS ODM 502.0-B-3 keyword files ([`ccsds`]) with the
//! OPM ([`opm`]), OEM ([`oem`]) and OCM ([`ocm`]); the thrust-history file
//! operations replay ([`thrust_history`]); the GMAT script ([`gmat_script`]).
//!
//! A format knows its syntax and the physics it carries (states, frames, burns);
//! it knows nothing of the problem file, whose schema ([`crate::schema`]) sits on
//! the floor above and reads the initial state through these modules.

pub mod ccsds;
pub mod gmat_script;
pub mod ocm;
pub mod oem;
pub mod opm;
pub mod thrust_history;
