//! The table of issue 14 (and issue 13 item 4), one regression per row: each mutation
//! of a bundled problem runs through the real binary and must end as the issue asks,
//! a refusal (exit 2) naming the file, the key the user wrote and the range, with
//! nothing written; or, for the decaying orbit, a named reentry with exit 1.

mod common;

use common::{apsis, problem, stderr, write_problem};

/// `base` (a bundled problem) with `from` replaced by `to`; fails if `from` is absent.
fn edited(base: &str, from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(problem(base)).expect("bundled problem");
    assert!(text.contains(from), "{base} has no `{from}`");
    text.replacen(from, to, 1)
}

/// Run `command` on `text`; assert the exit code, that stderr has every `needle`,
/// and that no output folder was made. Returns stderr.
fn outcome(command: &str, text: &str, code: i32, needles: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    write_problem(dir.path(), "mutant.toml", text);
    let start = std::time::Instant::now();
    let out = apsis(dir.path(), &[command, "mutant.toml", "--output", "out"]);
    let elapsed = start.elapsed();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(code), "{err}");
    for n in needles {
        assert!(err.contains(n), "missing `{n}` in: {err}");
    }
    assert!(!dir.path().join("out").exists(), "output written: {err}");
    // No number spelt out in hundreds of digits.
    assert!(
        !err.split(|c: char| !c.is_ascii_digit())
            .any(|d| d.len() > 20),
        "{err}"
    );
    if code == 2 {
        // A refusal is a load-time check: milliseconds (generous limit, see
        // tests/fuzz_problems.rs).
        assert!(elapsed < std::time::Duration::from_secs(3), "{elapsed:?}");
    }
    err
}

const A: &str = "fermi-2022-appendix-a.toml";
const T2: &str = "fermi-2022-table2.toml";

#[test]
fn angles_out_of_range_are_refused() {
    let inc = edited(T2, "inc_deg = 25.58", "inc_deg = -1e308");
    outcome(
        "evaluate",
        &inc,
        2,
        &[
            "mutant.toml",
            "initial_state.apsides.inc_deg",
            "-1e308",
            "[0, 180] deg",
        ],
    );
    let ta = edited(T2, "ta_deg = 10.596", "ta_deg = 1e308");
    outcome(
        "evaluate",
        &ta,
        2,
        &["initial_state.apsides.ta_deg", "[-360, 360] deg"],
    );
}

#[test]
fn a_fourth_component_is_refused() {
    let p = edited(A, "2910.01]", "2910.01, 5.0]");
    outcome(
        "propagate",
        &p,
        2,
        &[
            "mutant.toml",
            "initial_state.position_km",
            "exactly 3",
            "found 4",
        ],
    );
    let v = edited(A, "0.685633]", "0.685633, 0.0]");
    outcome(
        "propagate",
        &v,
        2,
        &["initial_state.velocity_kms", "exactly 3"],
    );
}

#[test]
fn non_finite_reference_values_are_refused() {
    for bad in ["nan", "inf"] {
        let t = edited(T2, "delta_v_ms = 0.580", &format!("delta_v_ms = {bad}"));
        outcome(
            "evaluate",
            &t,
            2,
            &["campaign.burns[0].reference.delta_v_ms", "finite"],
        );
    }
}

#[test]
fn implausible_spacecraft_and_propulsion_values_are_refused() {
    for (from, to, key, range) in [
        ("cr = 0.75", "cr = 750", "spacecraft.cr", "[0, 3]"),
        (
            "drag_area_m2 = 14.18",
            "drag_area_m2 = 14180",
            "spacecraft.drag_area_m2",
            "[0, 5000] m^2",
        ),
        (
            "g0_m_s2 = 9.81",
            "g0_m_s2 = 9810",
            "propulsion.g0_m_s2",
            "[9.7, 9.9] m/s^2",
        ),
    ] {
        outcome(
            "evaluate",
            &edited(T2, from, to),
            2,
            &["mutant.toml", key, range],
        );
    }
}

#[test]
fn flux_and_srp_out_of_range_are_refused_by_key() {
    for (from, to, key) in [
        ("f107 = 150.0", "f107 = 150000", "force_model.drag.f107"),
        ("f107 = 150.0", "f107 = 1e308", "force_model.drag.f107"),
        ("cr = 0.75", "cr = 1e308", "spacecraft.cr"),
        (
            "flux_w_m2 = 1370.052",
            "flux_w_m2 = 1e308",
            "force_model.srp.flux_w_m2",
        ),
    ] {
        outcome(
            "propagate",
            &edited(A, from, to),
            2,
            &["mutant.toml", key, "allowed range"],
        );
    }
}

#[test]
fn apsides_and_positions_in_metres_get_a_unit_hint() {
    let apogee = edited(T2, "apogee_alt_km = 526.0", "apogee_alt_km = 526000");
    outcome(
        "evaluate",
        &apogee,
        2,
        &["initial_state.apsides.apogee_alt_km", "in km, not m?"],
    );
    let both = edited(T2, "perigee_alt_km = 506.0", "perigee_alt_km = 506000").replacen(
        "apogee_alt_km = 526.0",
        "apogee_alt_km = 526000",
        1,
    );
    outcome(
        "evaluate",
        &both,
        2,
        &["initial_state.apsides.perigee_alt_km", "in km, not m?"],
    );
    let r = edited(
        A,
        "[-1368.95, -6097.89, 2910.01]",
        "[-1368950.0, -6097890.0, 2910010.0]",
    );
    outcome(
        "propagate",
        &r,
        2,
        &["initial_state.position_km", "in km, not m?"],
    );
}

#[test]
fn derived_quantities_are_traced_to_the_key() {
    // An unreachable AR goal names the goal, not an internal delta-V.
    for goal in ["563000.0", "30000.0"] {
        let t = edited(
            T2,
            "apogee_alt_km = 563.0",
            &format!("apogee_alt_km = {goal}"),
        );
        let err = outcome(
            "evaluate",
            &t,
            2,
            &["mutant.toml", "campaign.burns[3].apogee_alt_km"],
        );
        assert!(!err.contains("delta_v_m_s"), "{err}");
    }
    // A burn longer than the tank supplies names its duration, not a negative fuel.
    let t = edited(T2, "duration_s = 10.0\n", "duration_s = 10000.0\n");
    let err = outcome(
        "evaluate",
        &t,
        2,
        &[
            "campaign.burns[0].duration_s",
            "propulsion.tank.fuel_mass_kg = 353.5 kg lasts about",
        ],
    );
    assert!(!err.contains("-0."), "{err}");
    let t = edited(T2, "degree = 70, order = 70", "degree = 70000, order = 70");
    outcome("evaluate", &t, 2, &["force_model.gravity.degree", "70000"]);
    let t = edited(
        T2,
        "checkout_interval_s = 0.0 ",
        "checkout_interval_s = 1e308 ",
    );
    let err = outcome(
        "evaluate",
        &t,
        2,
        &["campaign.checkout_interval_s", "1e308"],
    );
    assert!(!err.contains("end of the run"), "{err}");
    let t = edited(
        T2,
        "perigee_steps_km = [350.0, 250.0, 150.0, 50.0]",
        "perigee_steps_km = [350000.0, 250000.0, 150000.0, 50000.0]",
    );
    outcome(
        "evaluate",
        &t,
        2,
        &["eol.perigee_steps_km[0]", "in km, not m?"],
    );
}

#[test]
fn a_decaying_orbit_is_a_reentry_with_exit_1() {
    // 130 x 160 km: Jacchia-Roberts drag brings it down within hours.
    let apsides = "[initial_state.apsides]\nperigee_alt_km = 130.0\napogee_alt_km = 160.0\n\
                   inc_deg = 25.58\nmean = false\n\n[force_model]";
    let t = edited(A, "[force_model]", apsides)
        .replacen("position_km = [-1368.95, -6097.89, 2910.01]\n", "", 1)
        .replacen("velocity_kms = [7.46047, -1.35143, 0.685633]\n", "", 1)
        .replacen("degree = 70, order = 70", "degree = 8, order = 8", 1);
    let err = outcome("propagate", &t, 1, &["reentry", "100 km", "2022-08-07T"]);
    assert!(!err.contains("Jacchia-Roberts"), "{err}");
}
