//! Validation of the Jacchia-Roberts density against NASA GMAT R2026a.
//!
//! Reference: `tests/fixtures/jr_density_grid.csv`, a verbatim copy of
//! `/work/shared/reference/jacchia_roberts/jr_density_grid.csv` (1080 points: 2 epochs x
//! 3 flux sets x 6 local solar times x 3 latitudes x 10 altitudes from 110 to 1500 km),
//! computed by GMAT's own `JacchiaRobertsAtmosphere::Density` through gmatpy 0.2.1.
//!
//! Two tests:
//! - `val_jr_density_model_with_gmat_geodetics`: the density model alone, fed with GMAT's
//!   own JR height (`gmat_jr_height_km`) and geodetic latitude (`gmat_geodetic_lat_deg`),
//!   the EME2000 position and GMAT's Sun vector;
//! - `val_jr_density_full_chain`: EME2000 position -> Earth-fixed -> apsis geodetic
//!   conversion -> density, through the `AtmosphereModel` trait.

use std::path::Path;

use apsis::dynamics::drag::jacchia_roberts::{jr_utc_mjd_gmat_days, JacchiaRobertsPoint};
use apsis::dynamics::drag::{AtmosphereInput, AtmosphereModel, JacchiaRoberts};
use apsis::dynamics::spaceweather::{FluxIndices, FluxSource};
use apsis::frames::geodetic::{ecef_to_geodetic, geodetic_to_ecef, Geodetic, GMAT_EARTH};
use hifitime::Epoch;
use nalgebra::{Matrix3, Vector3};

/// Required agreement with GMAT at every point: 8.4e-7 is achieved (both chains), so
/// 5e-6 (issue 24: within 10x; the issue-2 acceptance criterion was 5e-3).
const MAX_RELATIVE_ERROR: f64 = 5.0e-6;

/// One row of the GMAT grid.
#[derive(Debug, Clone)]
struct GridPoint {
    epoch_utc: String,
    position_eme2000_km: Vector3<f64>,
    gmat_lat_deg: f64,
    gmat_lon_deg: f64,
    gmat_alt_km: f64,
    gmat_jr_height_km: f64,
    f107: f64,
    f107a: f64,
    kp: f64,
    density_kg_m3: f64,
}

fn load_grid() -> Vec<GridPoint> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/jr_density_grid.csv");
    let text = std::fs::read_to_string(&path).expect("fixture present");
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (c_epoch, c_x, c_y, c_z) = (col("epoch_utc"), col("x_km"), col("y_km"), col("z_km"));
    let (c_lat, c_lon, c_alt) = (
        col("gmat_geodetic_lat_deg"),
        col("gmat_geodetic_lon_deg"),
        col("gmat_geodetic_alt_km"),
    );
    let c_h = col("gmat_jr_height_km");
    // `kp` is the requested Kp. For the Kp = 0 rows GMAT was given 1e-300
    // (`kp_given_to_gmat`), identical to 0 in the formulas (README, "Caveats").
    let (c_f, c_fa, c_kp) = (col("f107"), col("f107a"), col("kp"));
    let c_rho = col("density_kg_m3");
    lines
        .map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            let num = |i: usize| f[i].parse::<f64>().unwrap();
            GridPoint {
                epoch_utc: f[c_epoch].to_string(),
                position_eme2000_km: Vector3::new(num(c_x), num(c_y), num(c_z)),
                gmat_lat_deg: num(c_lat),
                gmat_lon_deg: num(c_lon),
                gmat_alt_km: num(c_alt),
                gmat_jr_height_km: num(c_h),
                f107: num(c_f),
                f107a: num(c_fa),
                kp: num(c_kp),
                density_kg_m3: num(c_rho),
            }
        })
        .collect()
}

/// Epoch and GMAT's Sun vector (EarthMJ2000Eq, km) from
/// `/work/shared/reference/jacchia_roberts/jr_sun_positions.csv` (also in its README).
fn epoch_and_sun(epoch_utc: &str) -> (Epoch, Vector3<f64>) {
    match epoch_utc {
        "2022-08-07T04:36:09.000Z" => (
            Epoch::from_gregorian_utc_hms(2022, 8, 7, 4, 36, 9),
            Vector3::new(-106112262.67799866, 99493490.03832746, 43130227.88953412),
        ),
        "2023-03-15T12:00:00.000Z" => (
            Epoch::from_gregorian_utc_hms(2023, 3, 15, 12, 0, 0),
            Vector3::new(148023458.11369994, -13515743.139182923, -5860205.461166605),
        ),
        other => panic!("unexpected epoch {other}"),
    }
}

fn flux(p: &GridPoint) -> FluxIndices {
    FluxIndices {
        f107_sfu: p.f107,
        f107a_sfu: p.f107a,
        kp: p.kp,
    }
}

/// Max and RMS of relative errors.
fn summarise(errors: &[f64]) -> (f64, f64) {
    let max = errors.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    (max, rms)
}

#[test]
fn val_jr_density_model_with_gmat_geodetics() {
    let grid = load_grid();
    assert_eq!(grid.len(), 1080);
    let jr = JacchiaRoberts::new(FluxSource::gmat_defaults());
    let mut errors = Vec::with_capacity(grid.len());
    for p in &grid {
        let (epoch, sun) = epoch_and_sun(&p.epoch_utc);
        let point = JacchiaRobertsPoint {
            height_km: p.gmat_jr_height_km,
            latitude_rad: p.gmat_lat_deg.to_radians(),
            position_eme2000_km: p.position_eme2000_km,
            sun_eme2000_km: sun,
            utc_mjd_gmat_days: jr_utc_mjd_gmat_days(epoch),
        };
        let rho = jr.density_at(&point, &flux(p)).unwrap();
        let e = rho / p.density_kg_m3 - 1.0;
        assert!(
            e.abs() < MAX_RELATIVE_ERROR,
            "{p:?}: apsis {rho:e} vs GMAT {:e} ({e:e})",
            p.density_kg_m3
        );
        errors.push(e);
    }
    let (max, rms) = summarise(&errors);
    println!(
        "JR with GMAT geodetics: max relative error {max:.3e}, RMS {rms:.3e} over {} points",
        errors.len()
    );
    // The same formulas, so agreement is far inside the 0.5 % requirement; this tighter
    // bound guards against a formula slip that 0.5 % would let through. What is left is
    // rounding in GMAT: it forms T_inf - T by subtraction, and at 1200 km with F10.7 = 70
    // (T_inf ~ 700 K) T_inf - T is ~6e-8 K, so GMAT's value carries a relative error of
    // ~1e-16 * 700 / 6e-8 ~ 1e-6, raised to the helium exponent gamma ~ 0.27: up to
    // ~5e-7 in density. apsis keeps the exponential factor itself (no cancellation);
    // everywhere else the two agree to ~1e-9 (GMAT's JR latitude is iterated only to
    // 1e-7 rad while the latitude column is converged).
    const FORMULA_IDENTITY_TOLERANCE: f64 = 1.0e-6;
    assert!(max < FORMULA_IDENTITY_TOLERANCE, "max {max:e}");
}

/// Heights at which GMAT's JR switches formula with a density step, km.
const BRANCH_SWITCH_HEIGHTS_KM: [f64; 2] = [200.0, 500.0];
/// Half-width of the band around a switch where the side is ambiguous: GMAT's JR height
/// differs from the converged height by up to 1.3e-6 km (README); 2e-6 km covers it and
/// moves the density by at most 2e-6 km / 20 km = 1e-7 relative.
const SWITCH_AMBIGUITY_KM: f64 = 2.0e-6;

/// Least-squares rotation `R` with `b_i ~ R a_i` (Kabsch / Wahba, via SVD).
fn fit_rotation(pairs: &[(Vector3<f64>, Vector3<f64>)]) -> Matrix3<f64> {
    let mut h = Matrix3::zeros();
    for (a, b) in pairs {
        h += b * a.transpose();
    }
    let svd = h.svd(true, true);
    let (u, v_t) = (svd.u.unwrap(), svd.v_t.unwrap());
    let d = (u * v_t).determinant().signum();
    u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * v_t
}

/// The full chain needs GMAT's EarthMJ2000Eq -> EarthFixed rotation (FK5/IAU-1980 with
/// IERS C04 EOP) at each epoch. apsis's own FK5 chain (`frames::fk5`) is written in
/// parallel, so this test derives GMAT's rotation from the fixture itself: at each epoch
/// the 540 grid points are known both in EME2000 (`x,y,z`) and in EarthFixed (GMAT's
/// geodetic lat/lon/alt mapped to Cartesian with `geodetic_to_ecef`), and the rotation
/// is the least-squares fit between the two sets.
///
/// A rotation about z alone, from GMAT's geodetic longitude minus the inertial right
/// ascension, is not enough: it ignores the ~0.13 deg tilt of the Earth's pole between
/// J2000 and 2022-2023 (precession), which moves the latitude by up to 0.128 deg and the
/// geodetic height by up to 41 m on this grid, i.e. up to ~0.7 % in density at 110 km
/// (scale height ~6 km). The full fitted rotation removes that.
///
/// GMAT's JR changes formula discontinuously at 200 km (the `T_inf` coefficients and the
/// geomagnetic correction switch: density steps of up to 4 % on this grid) and at 500 km
/// (hydrogen is added: up to 6 %). The grid has rows designed exactly at 200 and 500 km,
/// where GMAT's own JR height sits up to 1.3e-6 km below the switch (loose iteration) and
/// the converged height within 1e-12 km of it on either side: which formula applies there
/// is decided by the 13th digit. At those points the test takes the density just below and
/// just above the switch (+-[`SWITCH_AMBIGUITY_KM`]) and keeps the one on GMAT's side. The
/// 125 km switch is continuous and the grid has no 125 km rows.
#[test]
fn val_jr_density_full_chain() {
    let grid = load_grid();
    let mut errors = Vec::with_capacity(grid.len());
    let mut max_height_error_km = 0.0f64;
    let mut max_fit_residual_km = 0.0f64;
    let mut switch_points = 0usize;
    for epoch_utc in ["2022-08-07T04:36:09.000Z", "2023-03-15T12:00:00.000Z"] {
        let points: Vec<&GridPoint> = grid.iter().filter(|p| p.epoch_utc == epoch_utc).collect();
        assert_eq!(points.len(), 540);
        let pairs: Vec<(Vector3<f64>, Vector3<f64>)> = points
            .iter()
            .map(|p| {
                let fixed = geodetic_to_ecef(
                    &Geodetic {
                        latitude_rad: p.gmat_lat_deg.to_radians(),
                        longitude_rad: p.gmat_lon_deg.to_radians(),
                        height_km: p.gmat_alt_km,
                    },
                    &GMAT_EARTH,
                );
                (p.position_eme2000_km, fixed)
            })
            .collect();
        let eme2000_to_ecef = fit_rotation(&pairs);
        for (a, b) in &pairs {
            max_fit_residual_km = max_fit_residual_km.max((eme2000_to_ecef * a - b).norm());
        }

        let (epoch, sun) = epoch_and_sun(epoch_utc);
        for p in points {
            let geodetic =
                ecef_to_geodetic(&(eme2000_to_ecef * p.position_eme2000_km), &GMAT_EARTH);
            max_height_error_km =
                max_height_error_km.max((geodetic.height_km - p.gmat_alt_km).abs());
            let jr = JacchiaRoberts::new(FluxSource::Constant(flux(p)));
            let density_at_height = |height_km: f64| {
                let input = AtmosphereInput {
                    epoch,
                    inputs_epoch: epoch,
                    position_eme2000_km: p.position_eme2000_km,
                    geodetic: Geodetic {
                        height_km,
                        ..geodetic
                    },
                    sun_eme2000_km: sun,
                };
                jr.density_kg_m3(&input).unwrap() / p.density_kg_m3 - 1.0
            };
            let on_switch = BRANCH_SWITCH_HEIGHTS_KM
                .iter()
                .any(|h| (geodetic.height_km - h).abs() < SWITCH_AMBIGUITY_KM);
            let e = if on_switch {
                // Take GMAT's side of the switch: the better of just below and just above.
                switch_points += 1;
                let below = density_at_height(geodetic.height_km - SWITCH_AMBIGUITY_KM);
                let above = density_at_height(geodetic.height_km + SWITCH_AMBIGUITY_KM);
                if below.abs() < above.abs() {
                    below
                } else {
                    above
                }
            } else {
                density_at_height(geodetic.height_km)
            };
            assert!(e.abs() < MAX_RELATIVE_ERROR, "{p:?}: {e:e}");
            errors.push(e);
        }
    }
    let (max, rms) = summarise(&errors);
    println!(
        "JR full chain: max relative error {max:.3e}, RMS {rms:.3e} over {} points \
         ({switch_points} on a branch switch); max |h - h_GMAT| = {max_height_error_km:.3e} km; \
         rotation fit residual {max_fit_residual_km:.3e} km",
        errors.len()
    );
    // The 200 km and 500 km grid rows: 2 epochs x 3 flux sets x 6 LST x 3 latitudes each.
    assert_eq!(switch_points, 2 * 108);
    // What remains: GMAT's rounding of T_inf - T at 1200 km and low flux (up to ~5e-7,
    // see the test above) and GMAT's JR geometry iterated only to 1e-7 rad (its height up
    // to 1.3e-6 km off the converged one, README: dh/H <= 1.3e-6 km / 6 km ~ 2e-7 at 110 km).
    const LOOSE_GMAT_GEODETICS_TOLERANCE: f64 = 1.0e-6;
    assert!(max < LOOSE_GMAT_GEODETICS_TOLERANCE, "max {max:e}");
    // apsis's converged geodetic height reproduces GMAT's converged
    // (`CartesianToSphericalEllipsoid`) column: 4.5e-12 km is achieved, a few ulp of the
    // 7000 km radius (ulp 9e-13 km); 4e-11 km (9x; the 1e-9 km before issue 24 was 220x).
    const HEIGHT_TOLERANCE_KM: f64 = 4.0e-11;
    assert!(
        max_height_error_km < HEIGHT_TOLERANCE_KM,
        "{max_height_error_km:e} km"
    );
    // The fit must be exact to GMAT's printed precision (a rigid rotation explains all
    // 540 points of each epoch): 5.5e-12 km is achieved, a few ulp of the radius; 5e-11 km
    // (9x; the 1e-6 km before issue 24 was 1.8e5x).
    const ROTATION_FIT_RESIDUAL_KM: f64 = 5.0e-11;
    assert!(
        max_fit_residual_km < ROTATION_FIT_RESIDUAL_KM,
        "{max_fit_residual_km:e} km"
    );
}

/// A mid-latitude point at the 2022 epoch for the physical-law checks below.
fn point_at(height_km: f64) -> JacchiaRobertsPoint {
    let (epoch, sun) = epoch_and_sun("2022-08-07T04:36:09.000Z");
    let latitude_rad = 30f64.to_radians();
    // Place the point 40 deg east of the Sun's meridian in the EME2000 x-y plane
    // (afternoon side, near the diurnal maximum).
    let sun_ra = sun.y.atan2(sun.x) + 40f64.to_radians();
    let r = GMAT_EARTH.equatorial_radius_km + height_km;
    JacchiaRobertsPoint {
        height_km,
        latitude_rad,
        position_eme2000_km: Vector3::new(
            r * latitude_rad.cos() * sun_ra.cos(),
            r * latitude_rad.cos() * sun_ra.sin(),
            r * latitude_rad.sin(),
        ),
        sun_eme2000_km: sun,
        utc_mjd_gmat_days: jr_utc_mjd_gmat_days(epoch),
    }
}

#[test]
fn jr_refuses_100_km_and_below() {
    let jr = JacchiaRoberts::new(FluxSource::gmat_defaults());
    for h in [100.0, 99.0, 50.0, -10.0] {
        let err = jr
            .density_at(&point_at(h), &FluxIndices::GMAT_DEFAULTS)
            .unwrap_err();
        let message = err.to_string();
        assert!(
            message.contains("Jacchia-Roberts") && message.contains("100 km"),
            "{message}"
        );
    }
    assert!(jr
        .density_at(&point_at(100.001), &FluxIndices::GMAT_DEFAULTS)
        .is_ok());
}

#[test]
fn jr_zero_above_2500_km() {
    // GMAT returns 0 above 2500 km.
    let jr = JacchiaRoberts::new(FluxSource::gmat_defaults());
    assert_eq!(
        jr.density_at(&point_at(2500.5), &FluxIndices::GMAT_DEFAULTS)
            .unwrap(),
        0.0
    );
    assert!(
        jr.density_at(&point_at(2499.5), &FluxIndices::GMAT_DEFAULTS)
            .unwrap()
            > 0.0
    );
}

#[test]
fn jr_density_decreases_with_altitude() {
    // Hydrostatic equilibrium: density falls monotonically with height, across the
    // 125 km and 200 km (T_inf formula) and 500 km (hydrogen) branch points too.
    let jr = JacchiaRoberts::new(FluxSource::gmat_defaults());
    let mut previous = f64::INFINITY;
    let mut h = 100.5;
    while h <= 2500.0 {
        let rho = jr
            .density_at(&point_at(h), &FluxIndices::GMAT_DEFAULTS)
            .unwrap();
        assert!(
            rho > 0.0 && rho < previous,
            "not decreasing at {h} km: {rho:e} >= {previous:e}"
        );
        previous = rho;
        h += 0.5;
    }
}

#[test]
fn jr_sensitivity_directions() {
    // More EUV (F10.7, F10.7A) and more geomagnetic heating (Kp) raise the exospheric
    // temperature, hence the density at a fixed height in the thermosphere.
    let jr = JacchiaRoberts::new(FluxSource::gmat_defaults());
    let base = FluxIndices {
        f107_sfu: 120.0,
        f107a_sfu: 120.0,
        kp: 2.0,
    };
    for h in [150.0, 400.0, 800.0] {
        let p = point_at(h);
        let rho = |f: FluxIndices| jr.density_at(&p, &f).unwrap();
        let rho0 = rho(base);
        assert!(
            rho(FluxIndices {
                f107_sfu: 180.0,
                ..base
            }) > rho0,
            "F10.7 at {h} km"
        );
        assert!(
            rho(FluxIndices {
                f107a_sfu: 180.0,
                ..base
            }) > rho0,
            "F10.7A at {h} km"
        );
        assert!(rho(FluxIndices { kp: 6.0, ..base }) > rho0, "Kp at {h} km");
        assert!(
            rho(FluxIndices { kp: 0.0, ..base }) < rho0,
            "Kp = 0 at {h} km"
        );
    }
}

#[test]
fn jr_rejects_bad_flux() {
    let jr = JacchiaRoberts::new(FluxSource::gmat_defaults());
    let p = point_at(400.0);
    for bad in [
        FluxIndices {
            f107_sfu: 0.0,
            ..FluxIndices::GMAT_DEFAULTS
        },
        FluxIndices {
            f107a_sfu: f64::NAN,
            ..FluxIndices::GMAT_DEFAULTS
        },
        FluxIndices {
            kp: 9.5,
            ..FluxIndices::GMAT_DEFAULTS
        },
        FluxIndices {
            kp: -0.1,
            ..FluxIndices::GMAT_DEFAULTS
        },
    ] {
        assert!(jr.density_at(&p, &bad).is_err(), "{bad:?}");
    }
    assert!(FluxSource::constant(150.0, 150.0, 10.0).is_err());
}
