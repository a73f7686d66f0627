//! The propagator's defaults against a GMAT R2026a reference made for issue 11 on an orbit and
//! epoch the defaults were not tuned on: 650 km sun-synchronous (97.99 deg, 22:30 ascending
//! node, eclipsed every revolution), 2024-06-21 12:00 UTC, 3 days, full Table 1 model with
//! Jacchia-Roberts at GMAT's constant 150/150/Kp 3 (gmatpy has no CSSI reader).
//!
//! Provenance: `tests/fixtures/gmat_sso650/final_states.csv`, written by
//! `tests/fixtures/gmat_sso650/make_case.py` (GMAT R2026a engine of gmatpy 0.2.1,
//! PrinceDormand78 at Accuracy 1e-12 with MaxStep 300 s and 60 s; the GMAT scripts it ran are
//! in `scripts/`). GMAT's two step limits agree to 4 mm, so the reference is good to well
//! under the 1 m bound.

mod common;

use std::path::Path;

use apsis::scenario::Scenario;
use apsis::schema::problem::Problem;
use apsis::time::parse_epoch;
use hifitime::Duration;
use nalgebra::Vector3;

/// The initial state of `make_case.py` (its `repr()` output, so both tools start from the
/// same bits).
const R0_KM: [f64; 3] = [-2538.2017038307577, -4323.9387874544445, 4917.916839722265];
const V0_KMS: [f64; 3] = [1.3530332407930217, 5.203484956343182, 5.2809394995122245];
const EPOCH: &str = "21 Jun 2024 12:00:00.000";
const SPAN_S: f64 = 3.0 * 86_400.0;

/// GMAT's final position of `case`, km.
fn gmat_final_km(case: &str) -> Vector3<f64> {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/gmat_sso650/final_states.csv");
    let text = std::fs::read_to_string(&path).expect("fixture readable");
    let row = text
        .lines()
        .find(|l| l.starts_with(&format!("{case},")))
        .unwrap_or_else(|| panic!("case {case} in {}", path.display()));
    let f: Vec<f64> = row
        .split(',')
        .skip(3)
        .take(3)
        .map(|x| x.parse().unwrap())
        .collect();
    Vector3::new(f[0], f[1], f[2])
}

fn final_km(force_model: &str) -> Vector3<f64> {
    let spacecraft = common::FERMI_SPACECRAFT_TOML;
    let text = format!(
        r#"{spacecraft}
[initial_state]
epoch = "{EPOCH}"
position_km = {R0_KM:?}
velocity_kms = {V0_KMS:?}

[force_model]
{force_model}
"#
    );
    let problem = Problem::from_str_with_path(&text, Path::new("sso650.toml")).unwrap();
    let end = parse_epoch(EPOCH).unwrap() + Duration::from_seconds(SPAN_S);
    let sc = Scenario::new(problem, end).expect("scenario builds");
    let out = sc
        .propagator()
        .unwrap()
        .propagate(&sc.initial, end, &[], None)
        .expect("propagation runs");
    out.final_state.position_km
}

const FULL_NO_DRAG: &str = "gravity = { degree = 70, order = 70 }\nthird_bodies = [\"Sun\", \"Moon\"]\nsrp = { flux_w_m2 = 1370.052, shadow = true }";

#[test]
fn val_defaults_match_gmat_sso650_full_model_over_three_days() {
    // Issue 11 item 2 asked for 1 m over 3 days; 2.4 cm is achieved (the integrator budget,
    // docs/problem-file.md#integrator: 3.9 mm at 650 km SSO, plus GMAT's own integrator and
    // Jacchia-Roberts conventions). 0.1 m (4x) fails a tenfold regression (issue 24).
    const BOUND_M: f64 = 0.1;
    let r = final_km(&format!(
        "{FULL_NO_DRAG}\ndrag = {{ model = \"jacchia-roberts\", space_weather = \"constant\", f107 = 150.0, f107a = 150.0, kp = 3.0 }}"
    ));
    let d_m = (r - gmat_final_km("sso650_e_full_jr")).norm() * 1e3;
    eprintln!("sso650 full model (JR): {d_m:.4} m from GMAT");
    assert!(d_m < BOUND_M, "{d_m} m from GMAT");
}

#[test]
fn val_defaults_match_gmat_sso650_without_drag_over_three_days() {
    // 1.5 cm achieved; 0.1 m (7x), as with drag.
    const BOUND_M: f64 = 0.1;
    let r = final_km(FULL_NO_DRAG);
    let d_m = (r - gmat_final_km("sso650_d_srp")).norm() * 1e3;
    eprintln!("sso650 gravity + Sun/Moon + SRP: {d_m:.4} m from GMAT");
    assert!(d_m < BOUND_M, "{d_m} m from GMAT");
}
