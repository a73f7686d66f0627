//! Reference frames: EME2000 (EarthMJ2000Eq) inertial, Earth-fixed, local frames.

pub mod convert;
pub mod eop;
pub mod fk5;
pub mod geodetic;
pub mod local;
