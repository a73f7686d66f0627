//! Every subcommand run through the built binary on the bundled problems, from a clean
//! temporary folder, checking the files each writes (issue 7, must-show 1). The numbers
//! themselves are validated elsewhere (val_* tests); here the product surface is checked:
//! exit codes, JSON keys, files present and parseable.

mod common;

use std::path::Path;

use common::{apsis, problem, stderr, stdout};

fn json(out: &std::process::Output) -> serde_json::Value {
    serde_json::from_str(&stdout(out))
        .unwrap_or_else(|e| panic!("stdout is not JSON ({e}): {}", stdout(out)))
}

fn run_ok(dir: &Path, args: &[&str]) -> serde_json::Value {
    let out = apsis(dir, args);
    assert!(out.status.success(), "{args:?} failed: {}", stderr(&out));
    json(&out)
}

#[test]
fn target_writes_thrust_history_ephemeris_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let p = problem("fermi-2022-appendix-a-burn.toml");
    let doc = run_ok(
        dir.path(),
        &[
            "target",
            p.to_str().unwrap(),
            "--format",
            "json",
            "-o",
            "out",
        ],
    );
    for key in [
        "start_utc",
        "duration_s",
        "fuel_kg",
        "delta_v_ms",
        "mean_thrust_per_jet_n",
        "tank_pressure_start_kpa",
        "tank_pressure_end_kpa",
    ] {
        assert!(
            doc["burn"][key].is_number() || doc["burn"][key].is_string(),
            "burn.{key} missing: {doc}"
        );
    }
    assert!(doc["achieved"]["sma_km"].is_number());
    assert!(doc["converged"].is_boolean());
    let thf = Path::new(doc["thrust_history_file"].as_str().unwrap());
    let thf = if thf.is_absolute() {
        thf.to_path_buf()
    } else {
        dir.path().join(thf)
    };
    let history =
        apsis::formats::thrust_history::ThrustHistory::read(&thf).expect("thrust history parses");
    assert!(!history.segments.is_empty());
    let files: Vec<_> = std::fs::read_dir(dir.path().join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert!(
        files.iter().any(|f| f.ends_with(".oem")),
        "an OEM is written: {files:?}"
    );
    assert!(
        files.iter().any(|f| f.ends_with(".json")),
        "a JSON summary is written: {files:?}"
    );
    assert!(
        files.iter().any(|f| f.ends_with(".md")),
        "a Markdown summary is written: {files:?}"
    );
}

#[test]
fn evaluate_writes_table2_products() {
    let dir = tempfile::tempdir().unwrap();
    let p = problem("fermi-2022-table2.toml");
    let doc = run_ok(
        dir.path(),
        &[
            "evaluate",
            p.to_str().unwrap(),
            "--format",
            "json",
            "-o",
            "out",
        ],
    );
    let burns = doc["burns"].as_array().expect("burns array");
    assert_eq!(burns.len(), 5);
    for b in burns {
        for key in [
            "type",
            "start_utc",
            "duration_s",
            "fuel_kg",
            "delta_v_ms",
            "mean_thrust_per_jet_n",
            "post_perigee_alt_km",
            "post_apogee_alt_km",
        ] {
            assert!(!b[key].is_null(), "burn key {key} missing");
        }
    }
    for key in ["total_fuel_kg", "total_delta_v_ms", "fuel_remaining_kg"] {
        assert!(doc[key].is_number(), "{key} missing");
    }
    for key in [
        "deorbit_fuel_kg",
        "largest_deorbit_burn_kg",
        "margin_kg",
        "required_reserve_kg",
        "reserve_met",
    ] {
        assert!(!doc["eol"][key].is_null(), "eol.{key} missing");
    }
    assert!(doc["band_violations"].is_array());
    let out = dir.path().join("out");
    for n in 1..=5 {
        let thf = out.join(format!("burn{n}.thf"));
        apsis::formats::thrust_history::ThrustHistory::read(&thf)
            .unwrap_or_else(|e| panic!("{}: {e}", thf.display()));
    }
    let svg = std::fs::read_to_string(out.join("altitude.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.trim_end().ends_with("</svg>"));
    // The review report: one HTML file with the plot inline and no external assets.
    let html = std::fs::read_to_string(out.join("evaluate-report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("<table") && !html.contains("src="));
    assert!(html.contains("Inputs echoed") && html.contains("Data files used"));
    assert!(out.join("evaluate-report.md").exists());
    // The planned burns as CCSDS OPM maneuver blocks, read back by apsis's own OPM reader.
    let opm =
        apsis::formats::opm::Opm::read(&out.join("maneuvers.opm")).expect("maneuvers.opm parses");
    assert_eq!(opm.maneuvers.len(), 5);
    let fuel: f64 = burns.iter().map(|b| b["fuel_kg"].as_f64().unwrap()).sum();
    let opm_fuel: f64 = opm.maneuvers.iter().map(|m| -m.delta_mass_kg).sum();
    assert!(
        (fuel - opm_fuel).abs() < 1e-3,
        "OPM delta masses add up to the campaign fuel"
    );
}

#[test]
fn eol_prints_the_eol_object() {
    let dir = tempfile::tempdir().unwrap();
    let p = problem("fermi-2022-table2.toml");
    let out = apsis(
        dir.path(),
        &["eol", p.to_str().unwrap(), "--format", "json", "-o", "out"],
    );
    assert!(
        out.status.code() == Some(0) || out.status.code() == Some(1),
        "{}",
        stderr(&out)
    );
    let doc = json(&out);
    assert!(doc["deorbit_burns"]
        .as_array()
        .map(|a| !a.is_empty())
        .unwrap_or(false));
    assert!(doc["margin_kg"].is_number());
    assert_eq!(doc["required_reserve_kg"].as_f64(), Some(9.0));
    // Exit code 1 exactly when the reserve is not met.
    assert_eq!(
        out.status.code() == Some(0),
        doc["reserve_met"].as_bool().unwrap()
    );
}

#[test]
fn init_writes_a_template_that_propagates() {
    let dir = tempfile::tempdir().unwrap();
    let out = apsis(dir.path(), &["init", "mine.toml"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let again = apsis(dir.path(), &["init", "mine.toml"]);
    assert_eq!(again.status.code(), Some(2), "init refuses to overwrite");
    let text = std::fs::read_to_string(dir.path().join("mine.toml")).unwrap();
    assert!(text.contains("[force_model]"));
    apsis::schema::problem::Problem::from_file(&dir.path().join("mine.toml"))
        .expect("the template is a valid problem");
}

#[test]
fn help_lists_every_subcommand_with_examples() {
    let dir = tempfile::tempdir().unwrap();
    let out = apsis(dir.path(), &["--help"]);
    assert!(out.status.success());
    let help = stdout(&out);
    for cmd in [
        "propagate",
        "target",
        "evaluate",
        "eol",
        "optimize",
        "montecarlo",
        "montecarlo-merge",
        "init",
    ] {
        assert!(help.contains(cmd), "--help lists {cmd}");
        let sub = apsis(dir.path(), &[cmd, "--help"]);
        assert!(sub.status.success());
        assert!(
            stdout(&sub).contains("Example"),
            "{cmd} --help has an example"
        );
    }
    assert!(help.contains("Exit codes"));
}

// `apsis optimize` on the bundled problem is run through this binary, and its exit code,
// JSON keys and files checked, by `optimize::table2_optimum_beats_hand_design_...`, which
// validates the same run's numbers: one full-model optimization instead of two.

#[test]
fn montecarlo_shards_merge_to_the_whole_study() {
    let dir = tempfile::tempdir().unwrap();
    let p = problem("fermi-2022-appendix-a-mc.toml");
    let p = p.to_str().unwrap();
    let whole = run_ok(
        dir.path(),
        &[
            "montecarlo",
            p,
            "--trials",
            "4",
            "--format",
            "json",
            "-o",
            "whole",
        ],
    );
    assert_eq!(whole["trials"].as_u64(), Some(4));
    for key in ["sma_km", "ecc"] {
        assert!(whole[key]["mean"].is_number() && whole[key]["std"].is_number());
    }
    assert!(whole["mean_elements"]["sma_km"]["mean"].is_number());
    assert_eq!(
        whole["ric_position_km_1sigma"].as_array().map(|a| a.len()),
        Some(3)
    );
    assert!(whole["position_km_1sigma_magnitude"].is_number());
    run_ok(
        dir.path(),
        &[
            "montecarlo",
            p,
            "--trials",
            "4",
            "--shard",
            "1/2",
            "--format",
            "json",
            "-o",
            "s1",
        ],
    );
    run_ok(
        dir.path(),
        &[
            "montecarlo",
            p,
            "--trials",
            "4",
            "--shard",
            "2/2",
            "--format",
            "json",
            "-o",
            "s2",
        ],
    );
    let csv = |d: &str| -> std::path::PathBuf {
        let entries = std::fs::read_dir(dir.path().join(d)).unwrap();
        entries
            .map(|e| e.unwrap().path())
            .find(|p| {
                p.file_name()
                    .unwrap()
                    .to_string_lossy()
                    .starts_with("trials")
                    && p.extension().map(|x| x == "csv").unwrap_or(false)
            })
            .expect("per-trial CSV written")
    };
    let (c1, c2) = (csv("s1"), csv("s2"));
    let merged = run_ok(
        dir.path(),
        &[
            "montecarlo-merge",
            c1.to_str().unwrap(),
            c2.to_str().unwrap(),
            "--format",
            "json",
            "-o",
            "merged",
        ],
    );
    assert_eq!(merged["trials"], whole["trials"]);
    assert_eq!(
        merged["sma_km"], whole["sma_km"],
        "merged shards give the unsharded statistics"
    );
    assert_eq!(merged["ecc"], whole["ecc"]);
}
