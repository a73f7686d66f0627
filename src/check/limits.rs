//! The documented range of every numeric key of the core tables (the `allowed`
//! column of `docs/problem-file.md`). A value outside is refused at load with the
//! key, the value and the range; one outside the `usual` sub-range gets a warning.
//!
//! Foundation floor of [`crate::layers`]: every schema module checks against it;
//! re-exported as `schema::problem::limits`.

use crate::check::{Limits, Slip, METRES_FOR_KM, M_S_FOR_KM_S};

/// kg written in grams.
const GRAMS_FOR_KG: Slip = Slip {
    factor: 1e-3,
    hint: "in kg, not g?",
};

/// Spacecraft masses: a 1 kg CubeSat to ten ISSs.
pub const MASS_KG: Limits = Limits::above(0.0, 4e6, "kg").slip(GRAMS_FOR_KG);
/// Drag coefficient: free-molecular flow gives 2 to 2.5 for compact bodies, up to
/// about 4 for plates and long bodies.
pub const CD: Limits = Limits::closed(0.0, 10.0, "").usual(1.5, 4.0);
/// Cannonball radiation pressure coefficient: `1 + reflectivity` is 1 (absorbing)
/// to 2 (mirror), but estimated values spill outside (Fermi's Table 1 value is
/// 0.75, as an effective coefficient on the 14.18 m^2 area).
pub const CR: Limits = Limits::closed(0.0, 3.0, "").usual(0.5, 2.5);
/// Reference areas: the ISS with its arrays is about 2500 m^2.
pub const AREA_M2: Limits = Limits::closed(0.0, 5000.0, "m^2").usual(0.0, 1000.0);
/// Distance from the Earth's centre (the length of `position_km`, `sma_km`): the
/// equatorial radius to about the Moon's distance.
pub const RADIUS_KM: Limits = Limits::closed(crate::constants::R_EARTH_KM, 4.0e5, "km")
    .usual(crate::constants::R_EARTH_KM + 100.0, 5.0e4)
    .slip(METRES_FOR_KM);
/// Speed (the length of `velocity_kms`): below escape speed at the surface (11.2
/// km/s) for a bound orbit.
pub const SPEED_KMS: Limits = Limits::above(0.0, 12.0, "km/s").slip(M_S_FOR_KM_S);
/// Altitudes of apsides above the equatorial radius: 100 km (below it the orbit
/// re-enters within hours) to about the Moon's distance.
pub const ALTITUDE_KM: Limits = Limits::closed(100.0, 4.0e5, "km")
    .usual(150.0, 4.0e4)
    .slip(METRES_FOR_KM);
/// Eccentricity of a closed orbit that clears the Earth within [`RADIUS_KM`]
/// (1 - 6378 / 400000 = 0.984).
pub const ECC: Limits = Limits::closed(0.0, 0.99, "");
/// Inclination.
pub const INCLINATION_DEG: Limits = Limits::closed(0.0, 180.0, "deg");
/// Node, argument of perigee, anomaly: one turn either way.
pub const ANGLE_DEG: Limits = Limits::closed(-360.0, 360.0, "deg");
/// Spherical-harmonic degree (the bundled EGM96 has 70, EGM2008 files 360).
pub const GRAVITY_DEGREE: Limits = Limits::closed(0.0, 360.0, "");
/// Solar flux at 1 AU (total solar irradiance is 1361 +/- 1 W/m^2 over a cycle;
/// GMAT's default 1367, the paper's 1370.052).
pub const SOLAR_FLUX_W_M2: Limits = Limits::closed(1000.0, 1500.0, "W/m^2").usual(1300.0, 1400.0);
/// F10.7 daily and 81-day mean: the observed record (1947 on) runs from about 60
/// to about 460 sfu. Jacchia-Roberts is finite over the whole range (test
/// `density_is_finite_over_the_documented_flux_range`).
pub const F107_SFU: Limits = Limits::above(0.0, 500.0, "sfu").usual(60.0, 300.0);
/// Planetary geomagnetic index.
pub const KP: Limits = Limits::closed(0.0, 9.0, "");
/// Integrator relative tolerance: below 1e-14 DOP853 cannot deliver it in double
/// precision (the step underflows), above 1e-3 the orbit is not resolved.
pub const REL_TOL: Limits = Limits::closed(1e-14, 1e-3, "").usual(1e-13, 1e-8);
/// Integrator absolute tolerance (km, km/s components).
pub const ABS_TOL: Limits = Limits::closed(1e-15, 1.0, "").usual(1e-13, 1e-6);
/// Largest integrator step.
pub const MAX_STEP_S: Limits = Limits::above(0.0, 86400.0, "s");
/// Step of the Störmer-Cowell coasts: the 3-day full-model error at 400-700 km is under
/// 2 cm at 10-15 s and up to 0.13 m at 20 s (the 70x70 field's short wavelengths; the
/// table in `docs/problem-file.md#integrator`); above 30 s it grows past metres.
pub const COAST_STEP_S: Limits = Limits::closed(1.0, 30.0, "s").usual(1.0, 20.0);
/// Spans and output steps: up to 30 years.
pub const SPAN_S: Limits = Limits::above(0.0, 30.0 * 365.25 * 86400.0, "s");
