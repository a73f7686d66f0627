//! Reference frames: EME2000 (EarthMJ2000Eq) inertial, Earth-fixed, local frames.

pub mod geodetic;
