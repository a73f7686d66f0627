//! Cannonball drag acceleration: closed forms and error handling.

use apsis::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
use apsis::dynamics::drag::{CannonballDrag, ExponentialAtmosphere, JacchiaRoberts};
use apsis::dynamics::spaceweather::FluxSource;
use apsis::dynamics::{Environment, ForceModel};
use apsis::{ApsisError, SpacecraftState};
use hifitime::Epoch;
use nalgebra::{Matrix3, Vector3};

/// Closed-form checks: only rounding separates the two computations. Achieved 2.2e-16
/// (the equator) and 0 (twice the area): 2e-15, a few ulp (9x; 1e-12 before issue 24
/// was 4500x).
const RELATIVE_TOLERANCE: f64 = 2.0e-15;
/// Nominal Earth rotation rate (GMAT AtmosphereModel default angVel[2]), rad/s.
const OMEGA_EARTH_RAD_S: f64 = 7.292_115_855_30e-5;

fn environment() -> Environment {
    Environment {
        epoch: Epoch::from_gregorian_utc_hms(2022, 8, 7, 4, 36, 9),
        inputs_epoch: Epoch::from_gregorian_utc_hms(2022, 8, 7, 4, 36, 9),
        // EME2000 and Earth-fixed aligned at this instant: heights are then |r| - a on
        // the equator.
        eme2000_to_ecef: Matrix3::identity(),
        earth_omega_eme2000_rad_s: Vector3::new(0.0, 0.0, OMEGA_EARTH_RAD_S),
        sun_eme2000_km: Vector3::new(-106112262.67799866, 99493490.03832746, 43130227.88953412),
        moon_eme2000_km: Vector3::new(384_400.0, 0.0, 0.0),
    }
}

/// Equatorial circular orbit at `height_km`, moving east, `mass_kg`.
fn equatorial_circular(height_km: f64, mass_kg: f64) -> SpacecraftState {
    let r_km = R_EARTH_KM + height_km;
    let v_kms = (MU_EARTH_KM3S2 / r_km).sqrt();
    SpacecraftState {
        epoch: environment().epoch,
        position_km: Vector3::new(r_km, 0.0, 0.0),
        velocity_kms: Vector3::new(0.0, v_kms, 0.0),
        mass_kg,
    }
}

#[test]
fn val_cannonball_closed_form_on_the_equator() {
    // At 400 km on the equator the exponential model returns its tabulated 3.725e-12 kg/m^3
    // (Vallado Table 8-4). The co-rotating air moves east at omega r, so
    // v_rel = v_circ - omega r along +y and
    // |a| = 1/2 rho Cd A / m v_rel^2, in km/s^2 after the factor 1000 (kg/m^3 * m^2 / kg
    // * km^2/s^2 = 1000 km/s^2).
    let (cd, area_m2, mass_kg) = (2.2, 10.0, 1000.0);
    let drag = CannonballDrag::new(cd, area_m2, Box::new(ExponentialAtmosphere)).unwrap();
    let state = equatorial_circular(400.0, mass_kg);
    let a = drag.acceleration_kms2(&environment(), &state).unwrap();

    let r_km = R_EARTH_KM + 400.0;
    let v_rel_kms = (MU_EARTH_KM3S2 / r_km).sqrt() - OMEGA_EARTH_RAD_S * r_km;
    let expected = 0.5 * 3.725e-12 * cd * area_m2 / mass_kg * v_rel_kms * v_rel_kms * 1.0e3;
    eprintln!(
        "cannonball on the equator: |a_x|, |a_z| {:.1e}, {:.1e} km/s^2; a_y against the closed form {:.2e} relative",
        a.x.abs(),
        a.z.abs(),
        (-a.y) / expected - 1.0
    );
    assert!(a.x.abs() < 1e-25 && a.z.abs() < 1e-25);
    assert!(a.y < 0.0, "drag opposes the relative velocity");
    assert!(
        ((-a.y) / expected - 1.0).abs() < RELATIVE_TOLERANCE,
        "{} vs {expected}",
        -a.y
    );
}

#[test]
fn drag_scales_with_ballistic_coefficient_and_opposes_v_rel() {
    // a is linear in Cd A / m and anti-parallel to v - omega x r for any velocity.
    let env = environment();
    let mut state = equatorial_circular(450.0, 800.0);
    state.velocity_kms = Vector3::new(0.3, 7.5, 1.2);
    let one = CannonballDrag::new(2.0, 5.0, Box::new(ExponentialAtmosphere)).unwrap();
    let two = CannonballDrag::new(2.0, 10.0, Box::new(ExponentialAtmosphere)).unwrap();
    let a1 = one.acceleration_kms2(&env, &state).unwrap();
    let a2 = two.acceleration_kms2(&env, &state).unwrap();
    let v_rel = state.velocity_kms - env.earth_omega_eme2000_rad_s.cross(&state.position_km);
    let cos = a1.dot(&v_rel) / (a1.norm() * v_rel.norm());
    eprintln!(
        "twice the area: {:.2e} relative; cos(a, v_rel) + 1 = {:.2e}",
        (a2 - 2.0 * a1).norm() / a2.norm(),
        cos + 1.0
    );
    assert!((a2 - 2.0 * a1).norm() < RELATIVE_TOLERANCE * a2.norm());
    // 1.1e-16 is achieved (one ulp of 1): 1e-15 (9x; 1e-14 was 90x).
    assert!((cos + 1.0).abs() < 1e-15, "{cos}");
    // Zero area or Cd: no drag.
    let none = CannonballDrag::new(0.0, 5.0, Box::new(ExponentialAtmosphere)).unwrap();
    assert_eq!(
        none.acceleration_kms2(&env, &state).unwrap(),
        Vector3::zeros()
    );
}

#[test]
fn drag_errors() {
    let env = environment();
    assert!(CannonballDrag::new(-1.0, 5.0, Box::new(ExponentialAtmosphere)).is_err());
    assert!(CannonballDrag::new(2.2, f64::NAN, Box::new(ExponentialAtmosphere)).is_err());
    let drag = CannonballDrag::new(2.2, 10.0, Box::new(ExponentialAtmosphere)).unwrap();
    // Non-positive mass.
    assert!(matches!(
        drag.acceleration_kms2(&env, &equatorial_circular(400.0, 0.0)),
        Err(ApsisError::Model { .. })
    ));
    // JR below 100 km: the model's refusal reaches the caller.
    let jr = CannonballDrag::new(
        2.2,
        10.0,
        Box::new(JacchiaRoberts::new(FluxSource::gmat_defaults())),
    )
    .unwrap();
    let err = jr
        .acceleration_kms2(&env, &equatorial_circular(95.0, 1000.0))
        .unwrap_err();
    assert!(err.to_string().contains("100 km"), "{err}");
    assert!(jr
        .acceleration_kms2(&env, &equatorial_circular(400.0, 1000.0))
        .is_ok());
}
