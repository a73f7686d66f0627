//! Geodetic coordinates on an oblate ellipsoid of revolution.
//!
//! An Earth-fixed Cartesian position `r = (x, y, z)` and the geodetic latitude `phi`,
//! longitude `lambda` and height `h` above the ellipsoid (equatorial radius `a`,
//! flattening `f`, first eccentricity squared `e^2 = f (2 - f)`) are related by
//!
//! ```text
//! N(phi) = a / sqrt(1 - e^2 sin^2 phi)          (prime-vertical radius of curvature)
//! x = (N + h) cos phi cos lambda
//! y = (N + h) cos phi sin lambda
//! z = (N (1 - e^2) + h) sin phi
//! ```
//!
//! The forward map is closed form ([`geodetic_to_ecef`]). The inverse
//! ([`ecef_to_geodetic`]) uses Bowring's (1976) iteration on the parametric
//! (reduced) latitude `beta`, `tan beta = (1 - f) tan phi`:
//!
//! ```text
//! tan phi = (z + e'^2 b sin^3 beta) / (p - e^2 a cos^3 beta),   p = sqrt(x^2 + y^2),
//! ```
//!
//! with `b = a (1 - f)` and `e'^2 = e^2 / (1 - e^2)`. From the geocentric start one
//! step is already better than 0.1 mm for any point from the surface to GEO; the loop
//! runs until the latitude changes by less than 1e-15 rad (two or three steps).
//! The height is taken from the projection onto the ellipsoid normal,
//!
//! ```text
//! h = p cos phi + z sin phi - a sqrt(1 - e^2 sin^2 phi),
//! ```
//!
//! which, unlike `p / cos phi - N` (GMAT's `AtmosphereModel::CalculateGeodetics`,
//! Vallado algorithm 12), stays accurate at the poles.
//!
//! GMAT iterates Vallado's algorithm 12 only to 1e-7 rad, so GMAT's own JR height can
//! differ from the converged height computed here by about 1e-6 km. See
//! `/work/shared/reference/jacchia_roberts/README.md` and the tests.
//!
//! References: B. R. Bowring, "Transformation from spatial to geographical coordinates",
//! Survey Review 23(181), 1976; D. A. Vallado, *Fundamentals of Astrodynamics and
//! Applications*, 4th ed., section 3.2 and algorithm 12.

use nalgebra::Vector3;

use crate::constants::{EARTH_FLATTENING, R_EARTH_KM};

/// An oblate ellipsoid of revolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid {
    /// Equatorial radius `a`, km.
    pub equatorial_radius_km: f64,
    /// Flattening `f = (a - b) / a`, dimensionless.
    pub flattening: f64,
}

/// GMAT's Earth: `Earth.EquatorialRadius = 6378.1363` km, `Earth.Flattening = 0.0033527`.
pub const GMAT_EARTH: Ellipsoid = Ellipsoid {
    equatorial_radius_km: R_EARTH_KM,
    flattening: EARTH_FLATTENING,
};

/// The WGS-84 ellipsoid (a = 6378.137 km, 1/f = 298.257223563), used by Vallado's examples.
pub const WGS84: Ellipsoid = Ellipsoid {
    equatorial_radius_km: 6_378.137,
    flattening: 1.0 / 298.257_223_563,
};

impl Ellipsoid {
    /// Polar radius `b = a (1 - f)`, km. For [`GMAT_EARTH`] this is GMAT's
    /// `Earth.GetPolarRadius()` = 6356.75232242699 km.
    pub fn polar_radius_km(&self) -> f64 {
        self.equatorial_radius_km * (1.0 - self.flattening)
    }

    /// First eccentricity squared `e^2 = f (2 - f)`.
    pub fn eccentricity_squared(&self) -> f64 {
        self.flattening * (2.0 - self.flattening)
    }
}

/// Geodetic coordinates of a point with respect to an [`Ellipsoid`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodetic {
    /// Geodetic latitude, rad, in [-pi/2, pi/2].
    pub latitude_rad: f64,
    /// East longitude, rad, in (-pi, pi].
    pub longitude_rad: f64,
    /// Height above the ellipsoid along its normal, km.
    pub height_km: f64,
}

/// Earth-fixed Cartesian position (km) to geodetic latitude, longitude and height.
///
/// Converged to 1e-15 rad in latitude (well below 1 mm); see the module docs.
/// At the centre of the ellipsoid (a degenerate point) it returns latitude 0 and
/// height `-a`; it never returns NaN for finite input.
pub fn ecef_to_geodetic(r_ecef_km: &Vector3<f64>, ellipsoid: &Ellipsoid) -> Geodetic {
    let (x, y, z) = (r_ecef_km.x, r_ecef_km.y, r_ecef_km.z);
    let a = ellipsoid.equatorial_radius_km;
    let b = ellipsoid.polar_radius_km();
    let e2 = ellipsoid.eccentricity_squared();
    let ep2 = e2 / (1.0 - e2);
    let p = x.hypot(y);
    let longitude_rad = y.atan2(x);

    // Start from the reduced latitude of the geocentric direction; Bowring's step
    // then converges about three orders of magnitude per iteration.
    let mut beta = (a * z).atan2(b * p);
    let mut latitude_rad = z.atan2(p);
    const MAX_ITERATIONS: usize = 8;
    const LATITUDE_TOLERANCE_RAD: f64 = 1.0e-15;
    for _ in 0..MAX_ITERATIONS {
        let (sin_beta, cos_beta) = beta.sin_cos();
        let next = (z + ep2 * b * sin_beta.powi(3)).atan2(p - e2 * a * cos_beta.powi(3));
        let change = (next - latitude_rad).abs();
        latitude_rad = next;
        if change < LATITUDE_TOLERANCE_RAD {
            break;
        }
        beta = ((1.0 - ellipsoid.flattening) * latitude_rad.sin()).atan2(latitude_rad.cos());
    }

    let (sin_lat, cos_lat) = latitude_rad.sin_cos();
    let height_km = p * cos_lat + z * sin_lat - a * (1.0 - e2 * sin_lat * sin_lat).sqrt();
    Geodetic {
        latitude_rad,
        longitude_rad,
        height_km,
    }
}

/// Geodetic latitude, longitude and height to Earth-fixed Cartesian position, km.
pub fn geodetic_to_ecef(geodetic: &Geodetic, ellipsoid: &Ellipsoid) -> Vector3<f64> {
    let a = ellipsoid.equatorial_radius_km;
    let e2 = ellipsoid.eccentricity_squared();
    let (sin_lat, cos_lat) = geodetic.latitude_rad.sin_cos();
    let (sin_lon, cos_lon) = geodetic.longitude_rad.sin_cos();
    let n_km = a / (1.0 - e2 * sin_lat * sin_lat).sqrt();
    let h = geodetic.height_km;
    Vector3::new(
        (n_km + h) * cos_lat * cos_lon,
        (n_km + h) * cos_lat * sin_lon,
        (n_km * (1.0 - e2) + h) * sin_lat,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Round trip and closed forms must hold to well under 1 mm.
    const POSITION_TOLERANCE_KM: f64 = 1.0e-9;

    #[test]
    fn polar_radius_matches_gmat() {
        // GMAT Earth.GetPolarRadius() quoted in
        // /work/shared/reference/jacchia_roberts/README.md ("6356.75232242699 km").
        assert!((GMAT_EARTH.polar_radius_km() - 6_356.752_322_426_99).abs() < 1.0e-9);
    }

    #[test]
    fn equator_and_pole_closed_forms() {
        // On the equator h = |r| - a; on the pole h = |z| - b (exact geometry).
        let a = GMAT_EARTH.equatorial_radius_km;
        let b = GMAT_EARTH.polar_radius_km();
        let g = ecef_to_geodetic(&Vector3::new(0.0, a + 400.0, 0.0), &GMAT_EARTH);
        assert!(g.latitude_rad.abs() < 1e-15);
        assert!((g.longitude_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!((g.height_km - 400.0).abs() < POSITION_TOLERANCE_KM);
        for sign in [1.0, -1.0] {
            let g = ecef_to_geodetic(&Vector3::new(0.0, 0.0, sign * (b + 550.0)), &GMAT_EARTH);
            assert!((g.latitude_rad - sign * std::f64::consts::FRAC_PI_2).abs() < 1e-15);
            assert!((g.height_km - 550.0).abs() < POSITION_TOLERANCE_KM);
        }
    }

    #[test]
    fn vallado_example_3_3() {
        // Vallado, Fundamentals of Astrodynamics and Applications, 4th ed., Example 3-3
        // (WGS-84): r_ITRF = (6524.834, 6862.875, 6448.296) km gives
        // phi_gd = 34.352496 deg, lambda = 46.4464 deg, h_ellp = 5085.22 km.
        let g = ecef_to_geodetic(&Vector3::new(6524.834, 6862.875, 6448.296), &WGS84);
        // The book prints 6, 4 and 2 decimals. Its latitude comes from algorithm 12 stopped
        // at a loose tolerance; the converged value, 34.3524952 deg, is one unit of the
        // sixth decimal away (1e-6 deg is 11 cm on the ground).
        const BOOK_LATITUDE_TOLERANCE_DEG: f64 = 1.0e-6;
        assert!((g.latitude_rad.to_degrees() - 34.352496).abs() < BOOK_LATITUDE_TOLERANCE_DEG);
        assert!((g.longitude_rad.to_degrees() - 46.4464).abs() < 5e-5);
        assert!((g.height_km - 5085.22).abs() < 5e-3);
    }

    #[test]
    fn degenerate_centre_is_finite() {
        let g = ecef_to_geodetic(&Vector3::zeros(), &GMAT_EARTH);
        assert!(g.latitude_rad.is_finite() && g.height_km.is_finite());
    }

    proptest! {
        #[test]
        fn round_trip_below_a_millimetre(
            lat_deg in -90.0f64..=90.0,
            lon_deg in -179.999f64..=180.0,
            height_km in -50.0f64..40_000.0,
        ) {
            let g = Geodetic {
                latitude_rad: lat_deg.to_radians(),
                longitude_rad: lon_deg.to_radians(),
                height_km,
            };
            let r = geodetic_to_ecef(&g, &GMAT_EARTH);
            let back = ecef_to_geodetic(&r, &GMAT_EARTH);
            let r_back = geodetic_to_ecef(&back, &GMAT_EARTH);
            prop_assert!((r - r_back).norm() < POSITION_TOLERANCE_KM);
            prop_assert!((back.height_km - height_km).abs() < POSITION_TOLERANCE_KM);
        }
    }
}
