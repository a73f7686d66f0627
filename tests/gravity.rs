//! Validation of the spherical-harmonic Earth gravity field (`apsis::dynamics::gravity`).
//!
//! - `val_*`: against Orekit 13.1.9 and satkit 0.24.1 (numbers copied from
//!   `reference/appendix_a_initial_epoch.txt`).
//! - `law_*`: against closed forms and physical laws (J2 formula, point mass, gradient of the
//!   potential, an independent Legendre-function evaluation of the potential).
//! - `reader_*`: file-format failures.

// Reference numbers are copied digit for digit from the tools' outputs.
#![allow(clippy::excessive_precision)]

use std::io::Write;
use std::path::{Path, PathBuf};

use apsis::dynamics::gravity::{
    CentralTerm, GravityCoefficients, SphericalHarmonicGravity, MAX_DEGREE,
};
use apsis::dynamics::{Environment, ForceModel};
use apsis::{ApsisError, SpacecraftState};
use hifitime::Epoch;
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};

fn egm96_70_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/gravity/EGM96_70.gfc")
}

fn egm96(degree: usize, order: usize, central: CentralTerm) -> SphericalHarmonicGravity {
    SphericalHarmonicGravity::from_file(egm96_70_path(), degree, order, central).unwrap()
}

/// Appendix A initial state, EME2000, km (reference/README.md "The case").
const R0_EME2000_KM: [f64; 3] = [-1368.95, -6097.89, 2910.01];

/// Orekit 13.1.9 EME2000 -> ITRF at 2022-08-07T04:36:09 UTC, `r_itrf = M r_eme2000`
/// (appendix_a_initial_epoch.txt, rows `M_row0..2` of the Orekit block).
const M_OREKIT: [[f64; 3]; 3] = [
    [0.910407214184322, 0.413708539552610, -0.001987124150404],
    [-0.413707614391570, 0.910409382456710, 0.000875288083062],
    [0.002171210625166, 0.000025219806454, 0.999997642601413],
];
/// Orekit EGM96 70x70 Holmes-Featherstone, EME2000, km/s^2 (`acc_total_kms2`, `acc_noncentral_kms2`).
const OREKIT_TOTAL_KMS2: [f64; 3] = [
    1.665561932849269e-03,
    7.419440076067840e-03,
    -3.550526927878102e-03,
];
const OREKIT_NONCENTRAL_KMS2: [f64; 3] = [
    1.473247063377642e-07,
    9.696535917066850e-07,
    -1.031496700150809e-05,
];

/// satkit 0.24.1 EME2000 -> ITRF at the same epoch (satkit block, `M_row0..2`).
const M_SATKIT: [[f64; 3]; 3] = [
    [0.910407215120446, 0.413708537482624, -0.001987126222087],
    [-0.413707612322582, 0.910409383397319, 0.000875287645090],
    [0.002171212330109, 0.000025221057328, 0.999997642597679],
];
/// satkit EGM96 70x70 (`satkit.gravity`), EME2000, km/s^2 (`acc_total_kms2`,
/// `acc_noncentral_kms2 (total - mu r/r^3)`).
const SATKIT_TOTAL_KMS2: [f64; 3] = [
    1.665561932847026e-03,
    7.419440076118003e-03,
    -3.550526927874341e-03,
];
const SATKIT_NONCENTRAL_KMS2: [f64; 3] = [
    1.473247040939540e-07,
    9.696536418681845e-07,
    -1.031496699774648e-05,
];

/// Agreement required with Orekit and satkit, per component, km/s^2 (the project's
/// requirement). The two tools agree with each other to 5e-14 km/s^2, so a correct
/// evaluation lands far inside it; the rotation matrices are given to 1e-15, which bounds the
/// non-central rotation error near 1e-5 * 1e-15.
///
/// Achieved (issue 24): 9.5e-18 (Orekit) and 1.1e-17 km/s^2 (satkit), a few ulp of the
/// 8e-3 km/s^2 total; the bound is 1e-16 (9x; the 1e-11 of issue 1 was 1e6x).
const TOOL_TOLERANCE_KMS2: f64 = 1e-16;
/// The non-central part, per tool. Orekit's is its own evaluation of the harmonics:
/// 4.5e-21 km/s^2 is achieved, a few ulp of the 1e-5 km/s^2 part (ulp 1.7e-21), so 4e-20
/// (9x). satkit's is its total less `mu r / r^3` (`acc_noncentral_kms2`), so it carries
/// the rounding of the 8e-3 km/s^2 total (ulp 1.7e-18): 8.0e-18 is achieved and the
/// total's bound holds (12x, set by the reference's own subtraction).
const OREKIT_NONCENTRAL_TOLERANCE_KMS2: f64 = 4e-20;

fn matrix(rows: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_row_slice(&rows.concat())
}

fn environment(eme2000_to_ecef: Matrix3<f64>) -> Environment {
    Environment {
        epoch: Epoch::from_gregorian_utc(2022, 8, 7, 4, 36, 9, 0),
        inputs_epoch: Epoch::from_gregorian_utc(2022, 8, 7, 4, 36, 9, 0),
        eme2000_to_ecef,
        earth_omega_eme2000_rad_s: Vector3::zeros(),
        sun_eme2000_km: Vector3::zeros(),
        moon_eme2000_km: Vector3::zeros(),
    }
}

fn initial_state() -> SpacecraftState {
    SpacecraftState {
        epoch: Epoch::from_gregorian_utc(2022, 8, 7, 4, 36, 9, 0),
        position_km: Vector3::from(R0_EME2000_KM),
        velocity_kms: Vector3::new(7.46047, -1.35143, 0.685633),
        mass_kg: 4356.0,
    }
}

fn max_abs_diff(a: &Vector3<f64>, b: &[f64; 3]) -> f64 {
    (a - Vector3::from(*b)).amax()
}

#[test]
fn val_egm96_70x70_against_orekit_and_satkit() {
    let state = initial_state();
    let total = egm96(70, 70, CentralTerm::Included);
    let noncentral = egm96(70, 70, CentralTerm::Excluded);
    for (tool, m, ref_total, ref_noncentral) in [
        (
            "Orekit",
            M_OREKIT,
            OREKIT_TOTAL_KMS2,
            OREKIT_NONCENTRAL_KMS2,
        ),
        (
            "satkit",
            M_SATKIT,
            SATKIT_TOTAL_KMS2,
            SATKIT_NONCENTRAL_KMS2,
        ),
    ] {
        let env = environment(matrix(&m));
        let a_total = total.acceleration_kms2(&env, &state).unwrap();
        let a_noncentral = noncentral.acceleration_kms2(&env, &state).unwrap();
        let d_total = max_abs_diff(&a_total, &ref_total);
        let d_noncentral = max_abs_diff(&a_noncentral, &ref_noncentral);
        println!(
            "{tool}: max |a - a_ref| per component: total {d_total:.3e}, non-central \
             {d_noncentral:.3e} km/s^2"
        );
        println!("  total {a_total:?}\n  non-central {a_noncentral:?}");
        assert!(d_total < TOOL_TOLERANCE_KMS2, "{tool} total: {d_total:e}");
        let noncentral_tolerance = if tool == "Orekit" {
            OREKIT_NONCENTRAL_TOLERANCE_KMS2
        } else {
            TOOL_TOLERANCE_KMS2
        };
        assert!(
            d_noncentral < noncentral_tolerance,
            "{tool} non-central: {d_noncentral:e}"
        );
    }
}

/// A point mass and the textbook J2 acceleration (Vallado, *Fundamentals of Astrodynamics and
/// Applications*, 4th ed., eq. 8-31; Montenbruck & Gill eq. 3.35 for J2 = -sqrt(5) Cbar20).
fn j2_closed_form_kms2(mu: f64, radius: f64, j2: f64, r: &Vector3<f64>) -> Vector3<f64> {
    let rn = r.norm();
    let z2 = (r.z / rn).powi(2);
    let k = -1.5 * j2 * mu * radius * radius / rn.powi(5);
    Vector3::new(
        k * r.x * (1.0 - 5.0 * z2),
        k * r.y * (1.0 - 5.0 * z2),
        k * r.z * (3.0 - 5.0 * z2),
    )
}

/// Positions (Earth-fixed, km) over the sphere: the Appendix A state's radius, the equator,
/// mid-latitudes, the poles and near them.
fn test_positions_km() -> Vec<Vector3<f64>> {
    let mut out = vec![Vector3::from(R0_EME2000_KM)];
    for (lat_deg, lon_deg, r_km) in [
        (0.0, 0.0, 6778.0),
        (0.0, 137.0, 7000.0),
        (33.0, -71.0, 6900.0),
        (-61.0, 10.0, 8000.0),
        (89.999, 45.0, 6878.0),
        (90.0, 0.0, 6878.0),
        (-90.0, 0.0, 42164.0),
    ] {
        out.push(spherical_km(lat_deg, lon_deg, r_km));
    }
    out
}

fn spherical_km(lat_deg: f64, lon_deg: f64, r_km: f64) -> Vector3<f64> {
    let (lat, lon) = (lat_deg.to_radians(), lon_deg.to_radians());
    r_km * Vector3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin())
}

/// Closed-form comparisons are limited by rounding only: a few ulps of |a| <= 1e-2 km/s^2
/// (ulp 1.7e-18) for the point mass and the total, and of the 1e-5 J2 part (ulp 1.7e-21)
/// for the non-central. Achieved (issue 24): 1.7e-18 (point mass), 2.6e-18 (J2 total) and
/// 8.5e-21 km/s^2 (J2 alone); bounds 2e-17, 2e-17 and 8e-20 (12x, 8x and 9x; the common
/// 1e-16 before was 58x, 38x and 1.2e4x).
const CLOSED_FORM_TOLERANCE_KMS2: [f64; 3] = [2e-17, 2e-17, 8e-20];

#[test]
fn law_point_mass_and_j2_closed_form() {
    let coefficients = GravityCoefficients::read_gfc(egm96_70_path(), 2, 0).unwrap();
    let (mu, radius) = (coefficients.mu_km3_s2(), coefficients.radius_km());
    // The file's units are converted: 0.3986004415E+15 m^3/s^2 and 0.6378136300E+07 m.
    assert_eq!(mu, 398600.4415);
    assert_eq!(radius, 6378.1363);
    let j2 = -5f64.sqrt() * coefficients.c(2, 0);
    let point_mass =
        SphericalHarmonicGravity::from_file(egm96_70_path(), 0, 0, CentralTerm::Included).unwrap();
    let j2_total = SphericalHarmonicGravity::new(&coefficients, CentralTerm::Included);
    let j2_only = SphericalHarmonicGravity::new(&coefficients, CentralTerm::Excluded);
    let mut worst = [0.0f64; 3];
    for r in test_positions_km() {
        let central = -mu * r / r.norm().powi(3);
        let j2_part = j2_closed_form_kms2(mu, radius, j2, &r);
        let d = [
            (point_mass.acceleration_ecef_kms2(&r).unwrap() - central).amax(),
            (j2_total.acceleration_ecef_kms2(&r).unwrap() - (central + j2_part)).amax(),
            (j2_only.acceleration_ecef_kms2(&r).unwrap() - j2_part).amax(),
        ];
        for (w, d) in worst.iter_mut().zip(d) {
            *w = w.max(d);
        }
    }
    println!(
        "point mass {:.2e}, J2 total {:.2e}, J2 only {:.2e} km/s^2",
        worst[0], worst[1], worst[2]
    );
    assert!(
        worst
            .iter()
            .zip(CLOSED_FORM_TOLERANCE_KMS2)
            .all(|(&d, tol)| d < tol),
        "{worst:?} against {CLOSED_FORM_TOLERANCE_KMS2:?}"
    );
}

/// Fully normalized associated Legendre function without the Condon-Shortley phase, from the
/// unnormalized textbook recursion (Heiskanen & Moritz 1967, eqs. 1-62 and 1-73):
/// `P_mm = (2m-1)!! cos^m`, `(n-m) P_nm = (2n-1) t P_{n-1,m} - (n+m-1) P_{n-2,m}`, then times
/// `sqrt((2-delta)(2n+1)(n-m)!/(n+m)!)`. Fine in f64 up to degree ~30.
fn legendre_normalized(n: usize, m: usize, sin_lat: f64) -> f64 {
    let cos_lat = (1.0 - sin_lat * sin_lat).sqrt();
    let double_factorial: f64 = (1..=m).map(|k| (2 * k - 1) as f64).product();
    let mut p_prev = 0.0;
    let mut p = double_factorial * cos_lat.powi(m as i32);
    for k in m + 1..=n {
        let next =
            ((2 * k - 1) as f64 * sin_lat * p - (k + m - 1) as f64 * p_prev) / (k - m) as f64;
        p_prev = p;
        p = next;
    }
    let ratio: f64 = (n - m + 1..=n + m).map(|k| k as f64).product();
    let delta = if m == 0 { 1.0 } else { 2.0 };
    p * (delta * (2 * n + 1) as f64 / ratio).sqrt()
}

/// The independent potential sum agrees to rounding: |U| ~ 60 km^2/s^2 (ulp 7e-15), 231 terms.
const POTENTIAL_TOLERANCE_KM2S2: f64 = 1e-13;

#[test]
fn law_potential_matches_spherical_legendre_sum() {
    const N: usize = 20;
    let coefficients = GravityCoefficients::read_gfc(egm96_70_path(), N, N).unwrap();
    let field = SphericalHarmonicGravity::new(&coefficients, CentralTerm::Included);
    let (mu, radius) = (coefficients.mu_km3_s2(), coefficients.radius_km());
    let mut worst = 0.0f64;
    for r in test_positions_km() {
        let rn = r.norm();
        let sin_lat = r.z / rn;
        let lon = r.y.atan2(r.x);
        let mut sum = 0.0;
        for n in 0..=N {
            let mut inner = 0.0;
            for m in 0..=n {
                let (s, c) = (m as f64 * lon).sin_cos();
                inner += legendre_normalized(n, m, sin_lat)
                    * (coefficients.c(n, m) * c + coefficients.s(n, m) * s);
            }
            sum += (radius / rn).powi(n as i32) * inner;
        }
        let expected = mu / rn * sum;
        worst = worst.max((field.potential_km2s2(&r).unwrap() - expected).abs());
    }
    println!("potential vs Legendre sum: {worst:.2e} km^2/s^2");
    assert!(worst < POTENTIAL_TOLERANCE_KM2S2);
}

/// Central difference of the potential, step `h_km` on each axis.
fn gradient_fd(field: &SphericalHarmonicGravity, r: &Vector3<f64>, h_km: f64) -> Vector3<f64> {
    let mut g = Vector3::zeros();
    for i in 0..3 {
        let mut e = Vector3::zeros();
        e[i] = h_km;
        let up = field.potential_km2s2(&(r + e)).unwrap();
        let down = field.potential_km2s2(&(r - e)).unwrap();
        g[i] = (up - down) / (2.0 * h_km);
    }
    g
}

/// Step of the finite differences, km. Truncation `h^2/6 |U'''|` is below 1e-17 km/s^2 for
/// these fields at this step; rounding is `eps |U_noncentral| / h` with |U_noncentral| ~ 0.07
/// km^2/s^2, about 1e-14 km/s^2.
const FD_STEP_KM: f64 = 1e-2;
/// Achieved 5.6e-15 km/s^2: the bound is 5e-14 (9x; 1e-13 was 18x, issue 24).
const FD_TOLERANCE_KMS2: f64 = 5e-14;

#[test]
fn law_acceleration_is_the_gradient_of_the_potential_70x70() {
    // Non-central only: the central potential GM/r ~ 60 km^2/s^2 would dominate the rounding.
    let field = egm96(70, 70, CentralTerm::Excluded);
    let mut worst = 0.0f64;
    for r in test_positions_km() {
        let a = field.acceleration_ecef_kms2(&r).unwrap();
        worst = worst.max((a - gradient_fd(&field, &r, FD_STEP_KM)).amax());
    }
    println!("70x70: |a - grad U (finite differences)| = {worst:.2e} km/s^2");
    assert!(worst < FD_TOLERANCE_KMS2);
}

/// A degree-360 field with Kaula-rule magnitudes `1e-5 / n^2`, random signs (fixed seed), and
/// EGM96's J2, so that every degree and order carries a realistic coefficient.
fn kaula_field_360(central: CentralTerm) -> SphericalHarmonicGravity {
    let mut coefficients =
        GravityCoefficients::new("Kaula360", 398600.4415, 6378.1363, MAX_DEGREE, MAX_DEGREE)
            .unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(360);
    for n in 2..=MAX_DEGREE {
        let sigma = 1e-5 / (n * n) as f64;
        for m in 0..=n {
            let c = sigma * rng.random_range(-1.0..1.0);
            let s = if m == 0 {
                0.0
            } else {
                sigma * rng.random_range(-1.0..1.0)
            };
            coefficients.set(n, m, c, s).unwrap();
        }
    }
    coefficients.set(2, 0, -0.484165371736e-03, 0.0).unwrap();
    SphericalHarmonicGravity::new(&coefficients, central)
}

/// On the reference sphere every degree contributes with weight 1, the hardest case for the
/// recursions. Truncation of the central difference grows like n^3 but stays below 1e-16 km/s^2
/// at this step for Kaula magnitudes; rounding is eps |U_nc| / h ~ 1e-14 km/s^2, as for 70x70.
const FD_TOLERANCE_360_KMS2: f64 = 1e-13;

#[test]
fn law_degree_360_is_finite_and_consistent_near_the_poles() {
    let field = kaula_field_360(CentralTerm::Excluded);
    let total = kaula_field_360(CentralTerm::Included);
    let mut worst = 0.0f64;
    for (lat_deg, lon_deg, r_km) in [
        (89.999, 30.0, 6378.1363),
        (-89.999, -150.0, 6378.1363),
        (89.999, 0.0, 6878.0),
        (90.0, 0.0, 6378.1363),
        (-90.0, 0.0, 6378.1363),
        (45.0, 45.0, 6378.1363),
    ] {
        let r = spherical_km(lat_deg, lon_deg, r_km);
        let a = field.acceleration_ecef_kms2(&r).unwrap();
        let a_total = total.acceleration_ecef_kms2(&r).unwrap();
        assert!(
            a.iter().chain(a_total.iter()).all(|x| x.is_finite()),
            "{lat_deg}: {a:?}"
        );
        // The harmonics perturb the point mass by much less than it: |a_nc| < 1% GM/r^2.
        let gm_r2 = field.mu_km3_s2() / (r_km * r_km);
        assert!(a.norm() < 1e-2 * gm_r2, "{lat_deg}: {a:?}");
        assert!(((a_total - a).norm() - gm_r2).abs() < 1e-15);
        let d = (a - gradient_fd(&field, &r, FD_STEP_KM)).amax();
        println!(
            "360x360 at lat {lat_deg} r {r_km}: |a| = {:.3e}, |a - grad U| = {d:.2e} km/s^2",
            a.norm()
        );
        worst = worst.max(d);
    }
    assert!(worst < FD_TOLERANCE_360_KMS2, "{worst:e}");
}

#[test]
fn law_rotation_round_trip_and_frame_handling() {
    // The force model's EME2000 output, rotated into Earth-fixed, is the Earth-fixed gradient.
    let field = egm96(70, 70, CentralTerm::Included);
    let m = matrix(&M_OREKIT);
    let state = initial_state();
    let a_eme = field.acceleration_kms2(&environment(m), &state).unwrap();
    let a_ecef = field
        .acceleration_ecef_kms2(&(m * state.position_km))
        .unwrap();
    // The reference matrix is orthogonal to ~1e-15 only, so M M^T = I to 1e-15: 1e-17 km/s^2.
    // 3.9e-18 km/s^2 is achieved: 4e-17 (10x; 1e-16 before issue 24 was 26x).
    let d = (m * a_eme - a_ecef).amax();
    eprintln!(
        "EME2000 force rotated to Earth-fixed against the Earth-fixed gradient: {d:.2e} km/s^2"
    );
    assert!(d < 4e-17, "{d:e}");
}

#[test]
fn model_refuses_bad_positions() {
    let field = egm96(70, 70, CentralTerm::Included);
    for r in [
        Vector3::new(f64::NAN, 0.0, 7000.0),
        Vector3::new(f64::INFINITY, 0.0, 0.0),
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(100.0, 0.0, 0.0),
    ] {
        assert!(matches!(
            field.acceleration_ecef_kms2(&r),
            Err(ApsisError::Model { .. })
        ));
        assert!(field.potential_km2s2(&r).is_err());
    }
}

// ---------------------------------------------------------------- readers

fn shipped_lines() -> Vec<String> {
    std::fs::read_to_string(egm96_70_path())
        .unwrap()
        .lines()
        .map(String::from)
        .collect()
}

/// Write lines to a temporary file with the given extension.
fn temp_file(lines: &[String], extension: &str) -> tempfile::TempPath {
    let mut file = tempfile::Builder::new()
        .suffix(&format!(".{extension}"))
        .tempfile()
        .unwrap();
    for l in lines {
        writeln!(file, "{l}").unwrap();
    }
    file.into_temp_path()
}

/// The parse error's path, line and message.
fn parse_error(result: apsis::Result<GravityCoefficients>) -> (PathBuf, usize, String) {
    match result {
        Err(ApsisError::Parse {
            path,
            line,
            message,
        }) => (path, line, message),
        other => panic!("expected a parse error, got {other:?}"),
    }
}

fn line_of(lines: &[String], prefix: &str) -> usize {
    lines.iter().position(|l| l.starts_with(prefix)).unwrap() + 1
}

#[test]
fn reader_shipped_file_contents() {
    let c = GravityCoefficients::read_gfc(egm96_70_path(), 70, 70).unwrap();
    assert_eq!(c.model_name(), "EGM96");
    assert_eq!(c.tide_system(), Some("tide_free"));
    // Values as printed in the file (EGM96, NASA/TP-1998-206861).
    assert_eq!(c.c(2, 0), -0.484165371736e-03);
    assert_eq!(c.s(2, 2), -0.140016683654e-05);
    assert_eq!(c.c(70, 70), -0.470375138826e-09);
    assert_eq!(c.c(1, 0), 0.0);
    assert_eq!(c.c(0, 0), 1.0);
    // Truncation to a lower order keeps nothing above it.
    let low = GravityCoefficients::read_gfc(egm96_70_path(), 10, 4).unwrap();
    assert_eq!(low.c(10, 4), c.c(10, 4));
    assert_eq!(low.c(10, 5), 0.0);
    assert_eq!(low.c(11, 0), 0.0);
}

#[test]
fn reader_truncated_gfc() {
    let lines = shipped_lines();
    let cut = line_of(&lines, "gfc    40  20");
    let path = temp_file(&lines[..cut], "gfc");
    // Even a low-degree request refuses a file that is incomplete.
    let (p, line, message) = parse_error(GravityCoefficients::read_gfc(&path, 10, 10));
    assert_eq!(p, path.to_path_buf());
    assert_eq!(line, cut);
    assert!(
        message.contains("missing coefficient row (40, 21)"),
        "{message}"
    );
}

#[test]
fn reader_malformed_and_nan_numbers() {
    let lines = shipped_lines();
    let target = line_of(&lines, "gfc     3   1");
    for bad in ["0.2029988821x4e-05", "NaN", "inf", "1.0e400"] {
        let mut edited = lines.clone();
        edited[target - 1] = format!("gfc     3   1  {bad}  0.248513158716e-06  0.1e-9  0.1e-9");
        let path = temp_file(&edited, "gfc");
        let (p, line, message) = parse_error(GravityCoefficients::read_gfc(&path, 70, 70));
        assert_eq!((p, line), (path.to_path_buf(), target), "{bad}: {message}");
        assert!(message.contains(bad), "{message}");
    }
    // A bad sigma is also a malformed file, and a bad degree.
    for bad_line in [
        "gfc     3   1  0.1e-5  0.2e-6  0.1e-9  abc",
        "gfc     3   x  0.1e-5  0.2e-6  0.1e-9  0.1e-9",
        "gfc     3   1  0.1e-5",
        "gfc     3   4  0.1e-5  0.2e-6",
    ] {
        let mut edited = lines.clone();
        edited[target - 1] = bad_line.to_string();
        let path = temp_file(&edited, "gfc");
        let (_, line, _) = parse_error(GravityCoefficients::read_gfc(&path, 70, 70));
        assert_eq!(line, target, "{bad_line}");
    }
}

#[test]
fn reader_repeated_row_and_missing_header() {
    let lines = shipped_lines();
    let target = line_of(&lines, "gfc     3   1");
    let mut repeated = lines.clone();
    repeated.insert(target, lines[target - 1].clone());
    let (_, line, message) = parse_error(GravityCoefficients::read_gfc(
        temp_file(&repeated, "gfc"),
        70,
        70,
    ));
    assert_eq!(line, target + 1);
    assert!(message.contains("repeated"), "{message}");

    let head = line_of(&lines, "end_of_head");
    let no_radius: Vec<String> = lines
        .iter()
        .filter(|l| !l.starts_with("radius"))
        .cloned()
        .collect();
    let (_, line, message) = parse_error(GravityCoefficients::read_gfc(
        temp_file(&no_radius, "gfc"),
        70,
        70,
    ));
    assert_eq!(line, head - 1);
    assert!(message.contains("radius"), "{message}");

    let no_end: Vec<String> = lines[..head - 1].to_vec();
    parse_error(GravityCoefficients::read_gfc(
        temp_file(&no_end, "gfc"),
        2,
        2,
    ));
}

#[test]
fn reader_request_beyond_the_file() {
    let lines = shipped_lines();
    let max_degree_line = line_of(&lines, "max_degree");
    let (p, line, message) = parse_error(GravityCoefficients::read_gfc(egm96_70_path(), 71, 0));
    assert_eq!((p, line), (egm96_70_path(), max_degree_line));
    assert!(message.contains("requested degree 71"), "{message}");
    // Beyond what the library supports, or order above degree: invalid requests.
    for (n, m) in [(361, 0), (10, 11)] {
        assert!(matches!(
            GravityCoefficients::read_gfc(egm96_70_path(), n, m),
            Err(ApsisError::InvalidInput { .. })
        ));
    }
    assert!(matches!(
        GravityCoefficients::read_gfc("/nonexistent/EGM96.gfc", 2, 2),
        Err(ApsisError::Io { .. })
    ));
}

/// EGM96 to degree 4 in GMAT's `.cof` layout, as in GMAT's `data/gravity/earth/EGM96.cof`
/// (POTFIELD header and RECOEF lines copied from that file, degree 360 header changed to 4).
fn gmat_cof_degree4() -> Vec<String> {
    [
        "COMMENT   5",
        "CCCCC  EGM96 degree 4 excerpt in GMAT layout                              CCCCC",
        "POTFIELD  4  4  1 3.98600441500000E+14 6.37813630000000E+06 1.00000000000000E+00",
        "RECOEF    2  0   -4.84165371736000E-04",
        "RECOEF    2  1   -1.86987635955000E-10 1.19528012031000E-09",
        "RECOEF    2  2    2.43914352398000E-06-1.40016683654000E-06",
        "RECOEF    3  0    9.57254173792000E-07",
        "RECOEF    3  1    2.02998882184000E-06 2.48513158716000E-07",
        "RECOEF    3  2    9.04627768605000E-07-6.19025944205000E-07",
        "RECOEF    3  3    7.21072657057000E-07 1.41435626958000E-06",
        "RECOEF    4  0    5.39873863789000E-07",
        "RECOEF    4  1   -5.36321616971000E-07-4.73440265853000E-07",
        "RECOEF    4  2    3.50694105785000E-07 6.62671572540000E-07",
        "RECOEF    4  3    9.90771803829000E-07-2.00928369177000E-07",
        "RECOEF    4  4   -1.88560802735000E-07 3.08853169333000E-07",
        "END ",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

#[test]
fn reader_gmat_cof_agrees_with_icgem_gfc() {
    let path = temp_file(&gmat_cof_degree4(), "cof");
    let cof = GravityCoefficients::read(&path, 4, 4).unwrap();
    let gfc = GravityCoefficients::read(egm96_70_path(), 4, 4).unwrap();
    assert_eq!(cof.mu_km3_s2(), gfc.mu_km3_s2());
    assert_eq!(cof.radius_km(), gfc.radius_km());
    for n in 0..=4 {
        for m in 0..=n {
            assert_eq!(
                (cof.c(n, m), cof.s(n, m)),
                (gfc.c(n, m), gfc.s(n, m)),
                "({n},{m})"
            );
        }
    }
}

#[test]
fn reader_gmat_cof_failures() {
    let good = gmat_cof_degree4();
    let path_of = |lines: &[String]| temp_file(lines, "cof");
    // Missing row (4, 2).
    let mut missing = good.clone();
    missing.remove(12);
    let (_, line, message) = parse_error(GravityCoefficients::read_cof(path_of(&missing), 4, 4));
    assert_eq!(line, missing.len());
    assert!(message.contains("(4, 2)"), "{message}");
    // Malformed C and NaN S, at their lines.
    for (i, bad) in [
        (
            7,
            "RECOEF    3  1    2.02998882184000E-0x 2.48513158716000E-07",
        ),
        (
            8,
            "RECOEF    3  2    9.04627768605000E-07                  NaN",
        ),
        (
            5,
            "RECOEF    2  x   -1.86987635955000E-10 1.19528012031000E-09",
        ),
    ] {
        let mut edited = good.clone();
        edited[i - 1] = bad.to_string();
        let (_, line, message) = parse_error(GravityCoefficients::read_cof(path_of(&edited), 4, 4));
        assert_eq!(line, i, "{message}");
    }
    // Degree beyond the file, at the POTFIELD line.
    let (_, line, _) = parse_error(GravityCoefficients::read_cof(path_of(&good), 5, 0));
    assert_eq!(line, 3);
    // Unnormalized flag refused.
    let mut unnormalized = good.clone();
    unnormalized[2] = "POTFIELD  4  4  1 3.98600441500000E+14 6.37813630000000E+06 0.0".into();
    let (_, line, _) = parse_error(GravityCoefficients::read_cof(path_of(&unnormalized), 4, 4));
    assert_eq!(line, 3);
}

/// Not a pass/fail test: prints the cost of one 70x70 evaluation (`cargo test --release
/// --test suite gravity::timing -- --nocapture`), the best of several batches because the machine is shared. The
/// full benchmark is `cargo bench --features bench --bench gravity`.
#[test]
fn timing_70x70_evaluation() {
    let field = egm96(70, 70, CentralTerm::Included);
    let env = environment(matrix(&M_OREKIT));
    let mut state = initial_state();
    let (batches, calls) = (20, 2_000);
    let mut best = std::time::Duration::MAX;
    let mut sum = Vector3::zeros();
    for _ in 0..batches {
        let start = std::time::Instant::now();
        for i in 0..calls {
            state.position_km.x = R0_EME2000_KM[0] + 1e-3 * i as f64;
            sum += field.acceleration_kms2(&env, &state).unwrap();
        }
        best = best.min(start.elapsed() / calls);
    }
    println!("EGM96 70x70 in EME2000: {best:?} per evaluation (best of {batches} x {calls})");
    assert!(sum.iter().all(|x| x.is_finite()));
}
