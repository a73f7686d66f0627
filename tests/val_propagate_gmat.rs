//! Validation of the propagator against GMAT R2026a, Orekit 13.1.9 and satkit 0.24.1 on
//! the paper's Appendix A state, propagated 1.25 days (108000 s) to 2022-08-08T10:36:09 UTC.
//!
//! Reference numbers are copied from `shared/reference/appendix_a_final_states.csv`
//! (tool, variant, x_km, y_km, z_km, vx, vy, vz). Variants: a point mass; b EGM96 70x70;
//! c + Sun and Moon; d + SRP (1370.052 W/m^2, conical shadow); e + Jacchia-Roberts at
//! constant F10.7 = 150, F10.7A = 150, Kp = 3 (GMAT only: Orekit and satkit use NRLMSISE-00).

use std::path::Path;

use apsis::scenario::Scenario;
use apsis::schema::problem::Problem;
use apsis::time::parse_epoch;
use nalgebra::Vector3;

/// GMAT's final states (appendix_a_final_states.csv, rows "GMAT R2026a").
const GMAT_A: [f64; 3] = [-5324.608128029, -3963.415609037, 1868.151212754];
const GMAT_B: [f64; 3] = [-4365.619085327, -4703.451847248, 2517.960050958];
const GMAT_C: [f64; 3] = [-4365.568117396, -4703.477626808, 2518.002249064];
const GMAT_D: [f64; 3] = [-4365.566109180, -4703.478143877, 2518.002191586];
const GMAT_E: [f64; 3] = [-4364.449756467, -4704.320836603, 2518.329184042];
/// Orekit's (rows "Orekit 13.1.9", end 108000 s).
const OREKIT_B: [f64; 3] = [-4365.619326, -4703.451721, 2517.959877];
const OREKIT_C: [f64; 3] = [-4365.568358, -4703.477500, 2518.002075];
const OREKIT_D: [f64; 3] = [-4365.566193, -4703.478136, 2518.002064];
/// satkit's (rows "satkit 0.24.1", end 108000 s).
const SATKIT_B: [f64; 3] = [-4365.619186, -4703.451826, 2517.959917];
const SATKIT_C: [f64; 3] = [-4365.568219, -4703.477605, 2518.002115];
const SATKIT_D: [f64; 3] = [-4365.566218, -4703.478119, 2518.002057];

fn problem(force_model: &str) -> Problem {
    let text = format!(
        r#"
[spacecraft]
total_mass_kg = 4356.0
cd = 2.1
drag_area_m2 = 14.18
cr = 0.75
srp_area_m2 = 14.18

[initial_state]
epoch = "07 Aug 2022 04:36:09.000"
position_km = [-1368.95, -6097.89, 2910.01]
velocity_kms = [7.46047, -1.35143, 0.685633]

[force_model]
{force_model}

[integrator]
rel_tol = 1e-12
abs_tol = 1e-12
max_step_s = 300.0
"#
    );
    Problem::from_str_with_path(&text, Path::new("validation.toml")).expect("valid problem")
}

fn final_position_km(force_model: &str) -> Vector3<f64> {
    let end = parse_epoch("2022-08-08T10:36:09.000").unwrap();
    let sc = Scenario::new(problem(force_model), end).expect("scenario builds");
    let prop = sc.propagator().expect("propagator builds");
    let out = prop
        .propagate(&sc.initial, end, &[], None)
        .expect("propagation runs");
    out.final_state.position_km
}

fn miss_m(ours: &Vector3<f64>, reference: [f64; 3]) -> f64 {
    (ours - Vector3::from(reference)).norm() * 1e3
}

/// Bound against Orekit and satkit, m: the spread of the references themselves (variant b).
const PEER_TOL_M: f64 = 1.0;

#[test]
fn val_variant_a_point_mass_matches_gmat() {
    // GMAT's resolution is about 2e-6 km (reference README); the integrator error at
    // rtol 1e-12 is 0.4 mm (integrate tests), and 0.4 mm is what is achieved: 4 mm, ten
    // times that (issue 24; the issue-1 bound was 1 cm).
    const TOL_M: f64 = 0.004;
    let r = final_position_km("gravity = { degree = 0, order = 0 }");
    let d = miss_m(&r, GMAT_A);
    eprintln!("variant a: {d:.4} m from GMAT");
    assert!(d < TOL_M, "variant a misses GMAT by {d} m");
}

#[test]
fn val_variant_b_egm96_matches_all_peers() {
    let r = final_position_km("gravity = { degree = 70, order = 70 }");
    // Against GMAT 0.9 mm is achieved: 9 mm. Orekit and satkit differ from GMAT itself by
    // 0.32 m and 0.17 m (and from each other by 0.24 m, reference README: their frame and
    // EOP conventions differ), so against them the bound is 1 m, the references' own spread
    // (0.32 m achieved, 3x).
    for (name, reference, tol_m) in [
        ("GMAT", GMAT_B, 0.009),
        ("Orekit", OREKIT_B, PEER_TOL_M),
        ("satkit", SATKIT_B, PEER_TOL_M),
    ] {
        let d = miss_m(&r, reference);
        eprintln!("variant b: {d:.4} m from {name}");
        assert!(d < tol_m, "variant b misses {name} by {d} m");
    }
}

#[test]
fn val_variant_c_sun_moon_matches_all_peers() {
    // GMAT: 0.5 mm achieved, 5 mm; the other peers as in variant b.
    let r = final_position_km(
        "gravity = { degree = 70, order = 70 }\nthird_bodies = [\"Sun\", \"Moon\"]",
    );
    for (name, reference, tol_m) in [
        ("GMAT", GMAT_C, 0.005),
        ("Orekit", OREKIT_C, PEER_TOL_M),
        ("satkit", SATKIT_C, PEER_TOL_M),
    ] {
        let d = miss_m(&r, reference);
        eprintln!("variant c: {d:.4} m from {name}");
        assert!(d < tol_m, "variant c misses {name} by {d} m");
    }
}

#[test]
fn val_variant_d_srp_matches_all_peers() {
    // GMAT: 10.8 mm achieved (the shadow model's edges), 0.1 m; the other peers as in
    // variant b.
    let r = final_position_km(
        "gravity = { degree = 70, order = 70 }\nthird_bodies = [\"Sun\", \"Moon\"]\nsrp = { flux_w_m2 = 1370.052 }",
    );
    for (name, reference, tol_m) in [
        ("GMAT", GMAT_D, 0.1),
        ("Orekit", OREKIT_D, PEER_TOL_M),
        ("satkit", SATKIT_D, PEER_TOL_M),
    ] {
        let d = miss_m(&r, reference);
        eprintln!("variant d: {d:.4} m from {name}");
        assert!(d < tol_m, "variant d misses {name} by {d} m");
    }
}

#[test]
fn val_variant_e_jacchia_roberts_matches_gmat() {
    // Drag moves the final position by about 1.4 km; 11.1 mm is achieved: 0.1 m (the
    // issue-1 bound was 10 m).
    const TOL_M: f64 = 0.1;
    let r = final_position_km(
        "gravity = { degree = 70, order = 70 }\nthird_bodies = [\"Sun\", \"Moon\"]\nsrp = { flux_w_m2 = 1370.052 }\ndrag = { model = \"jacchia-roberts\", space_weather = \"constant\", f107 = 150.0, f107a = 150.0, kp = 3.0 }",
    );
    let d = miss_m(&r, GMAT_E);
    eprintln!("variant e: {d:.4} m from GMAT");
    assert!(d < TOL_M, "variant e misses GMAT by {d} m");
}
