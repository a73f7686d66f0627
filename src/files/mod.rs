//! Files on disk, below every model: writes that never leave a half-written file
//! ([`atomic`]) and the resolution of paths a problem file names ([`paths`]).

pub mod atomic;
pub mod paths;
