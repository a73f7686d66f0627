//! Physical constants, with their source. Units are in the names.

/// Earth gravitational parameter of EGM96 and GMAT's Earth, km^3/s^2.
pub const MU_EARTH_KM3S2: f64 = 398_600.441_5;
/// Earth equatorial radius of EGM96 and GMAT, km.
pub const R_EARTH_KM: f64 = 6_378.136_3;
/// Earth flattening used by GMAT (`Earth.Flattening`).
pub const EARTH_FLATTENING: f64 = 0.003_352_7;
/// Nominal Earth rotation rate, rad/s (IERS; GMAT's `Earth.AngularVelocity` default).
pub const EARTH_ROTATION_RAD_S: f64 = 7.292_115_146_706_979e-5;
/// Sun gravitational parameter (DE405, GMAT), km^3/s^2.
pub const MU_SUN_KM3S2: f64 = 132_712_440_017.99;
/// Moon gravitational parameter (DE405, GMAT), km^3/s^2.
pub const MU_MOON_KM3S2: f64 = 4_902.800_582_147_8;
/// Astronomical unit, km (IAU 2012).
pub const AU_KM: f64 = 149_597_870.7;
/// Sun radius, km (GMAT's `Sun.EquatorialRadius`).
pub const R_SUN_KM: f64 = 695_990.0;
/// Speed of light, m/s.
pub const C_LIGHT_M_S: f64 = 299_792_458.0;
/// Standard gravity used by GMAT's thruster model (`GravitationalAccel`), m/s^2.
pub const G0_GMAT_MS2: f64 = 9.81;
/// Standard gravity (CGPM 1901), m/s^2.
pub const G0_STANDARD_MS2: f64 = 9.806_65;
/// Seconds per day.
pub const SECONDS_PER_DAY: f64 = 86_400.0;
