//! A campaign burn given as an operations plan writes it (ignition epoch, duration, VNB
//! direction), replayed by `evaluate`, against GMAT R2026a's finite burn of the Appendix A
//! reference (`shared/reference/gmat_appendix_a_finite_burn.csv`, case
//! burn_10jets_dry4002.5: ten 26.4 N / 221.11 s jets at TSF 0.928 on a blow-down tank,
//! ignition 07 Aug 2022 05:11:09 UTC for 197.4 s along +V, full Table 1 model, JR at
//! constant 150/150/3). The same bounds as `tests/val_target.rs`, which flies the same burn
//! through the targeter's propagator: fuel to 1e-6 kg, pressure to 0.01 kPa, burn-end and
//! final position to 10 m. Here the propagator runs at its defaults.

mod common;

use std::path::Path;

use apsis::campaign::evaluate;
use apsis::scenario::Scenario;
use apsis::schema::problem::Problem;
use apsis::time::parse_epoch;
use nalgebra::Vector3;

const GMAT_BURN_END_KM: [f64; 3] = [5019.229522546, 4299.074785365, -2038.591333510];
const GMAT_FINAL_KM: [f64; 3] = [6746.313470746, 1148.125253075, -996.013775564];
const GMAT_FUEL_USED_KG: f64 = 353.5 - 329.474430958;
const GMAT_PRESSURE_END_KPA: f64 = 1926.739618381;
/// GMAT's final epoch: cut-off 05:14:26.400 plus 1 d 6 h 7 min 4.409 s.
const GMAT_FINAL_EPOCH: &str = "08 Aug 2022 11:21:30.809";

fn problem() -> Problem {
    let text = format!(
        r#"{spacecraft}
dry_mass_kg = 4002.5

[initial_state]
epoch = "07 Aug 2022 04:36:09.000"
position_km = [-1368.95, -6097.89, 2910.01]
velocity_kms = [7.46047, -1.35143, 0.685633]

[force_model]
gravity = {{ degree = 70, order = 70 }}
third_bodies = ["Sun", "Moon"]
srp = {{ flux_w_m2 = 1370.052 }}
drag = {{ model = "jacchia-roberts", space_weather = "constant", f107 = 150.0, f107a = 150.0, kp = 3.0 }}

[propulsion]
jets_firing = 10
thrust_scale_factor = 0.928
[propulsion.tank]
fuel_mass_kg = 353.5
pressure_kpa = 2005.0
volume_m3 = 0.75
fuel_density_kg_m3 = 1260.0
[propulsion.thruster]
model = "gmat_polynomial"
thrust_coefficients = [26.4]
isp_coefficients = [221.11]

[campaign]
include_eol = false
final_coast_s = 3600.0
band = {{ min_alt_km = 400.0, max_alt_km = 700.0 }}

[[campaign.burns]]
name = "ops plan burn"
type = "AR"
ignition_epoch = "07 Aug 2022 05:11:09.000"
duration_s = 197.4
direction_vnb = [1.0, 0.0, 0.0]
"#,
        spacecraft = common::FERMI_SPACECRAFT_TOML
    );
    Problem::from_str_with_path(&text, Path::new("fixed_epoch.toml")).expect("valid problem")
}

fn miss_m(a: &Vector3<f64>, b: [f64; 3]) -> f64 {
    (a - Vector3::from(b)).norm() * 1e3
}

#[test]
fn fixed_epoch_burn_replays_the_gmat_finite_burn() {
    const FUEL_TOL_KG: f64 = 1e-6;
    const PRESSURE_TOL_KPA: f64 = 0.01;
    const POSITION_TOL_M: f64 = 10.0;
    let (report, _) = evaluate(&problem()).expect("campaign evaluates");
    let b = &report.burns[0];
    assert_eq!(b.start_utc, "2022-08-07T05:11:09.000");
    assert_eq!(b.status, "fixed-epoch");
    assert!(b.apsis.is_none());
    // An operations plan has no goal to miss (issue 28 item 2: it was reported as
    // "VIOLATION burn 1: goal: fixed-epoch" and the run exited 1).
    assert!(
        report.constraint_violations.is_empty() && report.feasible(),
        "a well-formed fixed-epoch plan is flagged: {:?}",
        report.constraint_violations
    );
    let post = b.post_burn.as_ref().expect("post-burn orbit reported");
    assert_eq!(post.epoch_utc, "2022-08-07T05:14:26.400000");
    let end = Vector3::from(post.position_km);
    let d_end = miss_m(&end, GMAT_BURN_END_KM);
    // Coast the reported cut-off state to GMAT's final epoch with the same models.
    let final_epoch = parse_epoch(GMAT_FINAL_EPOCH).unwrap();
    let sc = Scenario::new(problem(), final_epoch).unwrap();
    let cut_off = apsis::SpacecraftState {
        epoch: parse_epoch(&post.epoch_utc).unwrap(),
        position_km: end,
        velocity_kms: Vector3::from(post.velocity_kms),
        mass_kg: post.mass_kg,
    };
    let fin = sc
        .propagator()
        .unwrap()
        .propagate(&cut_off, final_epoch, &[], None)
        .unwrap()
        .final_state;
    let d_final = miss_m(&fin.position_km, GMAT_FINAL_KM);
    eprintln!(
        "fixed-epoch replay: fuel {:.9} kg (GMAT {:.9}), pressure {:.6} kPa (GMAT {:.6}), burn end {d_end:.3} m, final {d_final:.3} m from GMAT",
        b.fuel_kg, GMAT_FUEL_USED_KG, b.tank_pressure_end_kpa, GMAT_PRESSURE_END_KPA
    );
    assert!(
        (b.fuel_kg - GMAT_FUEL_USED_KG).abs() < FUEL_TOL_KG,
        "fuel {}",
        b.fuel_kg
    );
    assert!(
        (b.tank_pressure_end_kpa - GMAT_PRESSURE_END_KPA).abs() < PRESSURE_TOL_KPA,
        "pressure {}",
        b.tank_pressure_end_kpa
    );
    assert!(d_end < POSITION_TOL_M, "burn end {d_end} m from GMAT");
    assert!(d_final < POSITION_TOL_M, "final {d_final} m from GMAT");
    // The osculating and mean elements describe the same orbit (a posigrade burn near
    // perigee of a near-circular orbit: semi-major axes within the J2 short-period range).
    assert!((post.osculating.sma_km - post.mean.sma_km).abs() < 15.0);
}
