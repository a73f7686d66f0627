//! End-to-end tests of `apsis propagate` through the built binary, and its refusal
//! of bad problem files (issue 2, must-show 4).

mod common;

use common::{apsis, problem, stderr, stdout, write_problem};

const GOOD: &str = r#"
name = "t"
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
gravity = { degree = 8, order = 8 }

[propagate]
duration_s = 600.0
"#;

#[test]
fn propagate_bundled_problem_writes_oem_csv_and_json() {
    let dir = tempfile::tempdir().unwrap();
    let p = problem("fermi-2022-appendix-a.toml");
    let out = apsis(
        dir.path(),
        &[
            "propagate",
            p.to_str().unwrap(),
            "--format",
            "json",
            "--output",
            "out",
        ],
    );
    assert!(out.status.success(), "stderr: {}", stderr(&out));
    let doc: serde_json::Value =
        serde_json::from_str(&stdout(&out)).expect("stdout is one JSON document");
    let fin = &doc["final"];
    assert_eq!(fin["epoch_utc"], "2022-08-08T10:36:09.000");
    assert_eq!(fin["frame"], "EME2000");
    // GMAT R2026a variant e (appendix_a_final_states.csv): the bundled problem is that
    // case at the default tolerances; 10 m is the issue's bound for variant e.
    let gmat = [-4364.449756467, -4704.320836603, 2518.329184042];
    let miss_km: f64 = (0..3)
        .map(|k| (fin["position_km"][k].as_f64().unwrap() - gmat[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(miss_km < 0.010, "final position {miss_km} km from GMAT");
    assert!(fin["osculating"]["sma_km"].as_f64().unwrap() > 6900.0);
    assert!(fin["mean"]["ecc"].as_f64().unwrap() < 0.01);
    let oem = std::fs::read_to_string(dir.path().join("out/ephemeris.oem")).unwrap();
    assert!(oem.starts_with("CCSDS_OEM_VERS = 2.0"));
    assert!(oem.contains("REF_FRAME = EME2000"));
    let records =
        apsis::formats::oem::parse_oem(&oem, std::path::Path::new("ephemeris.oem")).unwrap();
    // 1.25 days at 60 s: 1801 samples, first and last at the span ends.
    assert_eq!(records.len(), 1801);
    let csv = std::fs::read_to_string(dir.path().join("out/ephemeris.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1802);
    assert!(dir.path().join("out/summary.json").exists());
}

fn rejected(text: &str, expect: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let p = write_problem(dir.path(), "bad.toml", text);
    let out = apsis(
        dir.path(),
        &["propagate", p.to_str().unwrap(), "--output", "out"],
    );
    assert_eq!(
        out.status.code(),
        Some(2),
        "bad input must exit 2; stderr: {}",
        stderr(&out)
    );
    let err = stderr(&out);
    assert!(err.contains("bad.toml"), "error names the file: {err}");
    for e in expect {
        assert!(err.contains(e), "error `{err}` should mention `{e}`");
    }
    assert!(!dir.path().join("out").exists(), "no output on bad input");
}

#[test]
fn unknown_key_is_named() {
    rejected(
        &GOOD.replace("cd = 2.1", "cd = 2.1\ncdd = 2.0"),
        &["unknown field `cdd`", "bad.toml:6:"],
    );
}

#[test]
fn negative_mass_is_refused() {
    rejected(
        &GOOD.replace("total_mass_kg = 4356.0", "total_mass_kg = -5.0"),
        &["spacecraft.total_mass_kg", "-5", "allowed range"],
    );
}

#[test]
fn orbit_below_the_surface_is_refused() {
    rejected(
        &GOOD.replace(
            "[-1368.95, -6097.89, 2910.01]",
            "[-1000.0, -5000.0, 2000.0]",
        ),
        &[
            "initial_state.position_km",
            "allowed range [6378.1363, 400000] km",
        ],
    );
}

#[test]
fn missing_epoch_is_named() {
    rejected(
        &GOOD.replace("epoch = \"07 Aug 2022 04:36:09.000\"\n", ""),
        &["missing field `epoch`"],
    );
}

#[test]
fn malformed_epoch_is_named() {
    rejected(
        &GOOD.replace("07 Aug 2022", "32 Aug 2022"),
        &["initial_state.epoch", "32 Aug 2022"],
    );
}

#[test]
fn nan_is_refused() {
    rejected(
        &GOOD.replace("cr = 0.75", "cr = nan"),
        &["spacecraft.cr", "finite"],
    );
}

#[test]
fn missing_file_is_an_input_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = apsis(dir.path(), &["propagate", "nope.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("nope.toml"));
}
