//! The GMAT script export of the Table 2 campaign (issue 7, must-show 3).
//!
//! The normal suite checks that the script is well formed and says what apsis
//! planned: every key resource line, the burns in order at apsis's epochs and
//! durations, the scale-convention mapping, and the thrust fit's accuracy. Running
//! it in GMAT is `tests/interop/gmat_run_campaign.py` (see `tests/interop/README.md`);
//! `write_table2_gmat_script` (ignored) regenerates the committed script.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use apsis::campaign::gmat_export::{gmat_campaign, gmat_export, GmatExportOptions};
use apsis::campaign::{evaluate, report::CampaignReport};
use apsis::formats::thrust_history::ThrustHistory;
use apsis::schema::problem::Problem;

fn problem_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/fermi-2022-table2.toml")
}

fn evaluated() -> (Problem, CampaignReport, Vec<ThrustHistory>) {
    let mut problem = Problem::from_file(&problem_path()).expect("Table 2 problem parses");
    // The end of life is not part of the exported plan.
    if let Some(c) = problem.campaign.as_mut() {
        c.include_eol = false;
    }
    let (report, histories) = evaluate(&problem).expect("campaign evaluates");
    (problem, report, histories)
}

/// The relative CSSI path used in the committed script (GMAT runs from the
/// repository root).
const CSSI_RELATIVE: &str = "data/space_weather/SW-2019-2026.txt";

fn options() -> GmatExportOptions {
    GmatExportOptions {
        space_weather_file: Some(CSSI_RELATIVE.into()),
        ..GmatExportOptions::default()
    }
}

fn assignments(script: &str) -> HashMap<String, String> {
    script
        .lines()
        .filter_map(|l| l.strip_suffix(';'))
        .filter_map(|l| l.split_once(" = "))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .collect()
}

/// The fit must reproduce each burn's fuel for its duration to this (relative):
/// 1e-6 of 20 kg is 20 mg, 10 um/s of delta-V.
const BURN_TIME_REL_TOL: f64 = 1e-6;
/// Thrust error of the fit anywhere in the used range, N: the table's knots
/// (flat to 2.27 kg, then a 0.34 N/kg drop) cannot be followed exactly by GMAT's
/// smooth polynomial; 0.3 N is 1.1 % of 26.6 N, and the burn conditions above keep
/// each burn's impulse regardless.
const FIT_MAX_ERROR_N: f64 = 0.3;
/// Epoch rounding of the script's elapsed-seconds legs against the campaign, s
/// (the legs are printed to round trip).
const EPOCH_TOL_S: f64 = 1e-6;

#[test]
fn table2_script_is_well_formed_and_flies_apsis_plan() {
    let (problem, report, histories) = evaluated();
    let c = gmat_campaign(&problem, &report, &histories, &options()).expect("export");
    let text = c.scenario.render().expect("renders");
    let a = assignments(&text);

    // Spacecraft: Table 1 masses and areas, initial epoch of the problem.
    assert_eq!(a["Sat.Epoch"], "'07 Aug 2022 04:36:09.000'");
    assert_eq!(a["Sat.CoordinateSystem"], "EarthMJ2000Eq");
    assert_eq!(a["Sat.DryMass"].parse::<f64>().unwrap(), 4356.0 - 353.5);
    assert_eq!(a["FuelTank1.FuelMass"], "353.5");
    assert_eq!(a["FuelTank1.Pressure"], "2005");
    assert_eq!(a["FuelTank1.FuelDensity"], "1004");
    assert_eq!(a["FuelTank1.PressureModel"], "BlowDown");
    for (k, v) in [
        ("Sat.Cd", "2.1"),
        ("Sat.Cr", "0.75"),
        ("Sat.DragArea", "14.18"),
        ("Sat.SRPArea", "14.18"),
    ] {
        assert_eq!(a[k], v, "{k}");
    }
    // scale_both with TSF 0.928, DC 1 is GMAT's DutyCycle 0.928 with TSF 1:
    // applied thrust = 1 x 0.928 x F and mass flow = 0.928 x F / (g0 Isp), both as
    // apsis's scale_both (GMAT ChemicalThruster.cpp, see src/propulsion/thruster.rs).
    assert_eq!(a["T1.DutyCycle"], "0.928");
    assert_eq!(a["T1.ThrustScaleFactor"], "1");
    assert_eq!(a["T10.K1"], "221.11");
    assert_eq!(a["T1.GravitationalAccel"], "9.81");
    assert!(!a.contains_key("T11.C1"), "10 jets fire (Section 2.3)");
    // Force model of Table 1.
    assert_eq!(a["FM.GravityField.Earth.Degree"], "70");
    assert_eq!(a["FM.GravityField.Earth.Order"], "70");
    assert_eq!(a["FM.GravityField.Earth.PotentialFile"], "'EGM96.cof'");
    assert_eq!(a["FM.PointMasses"], "{Sun, Luna}");
    assert_eq!(a["FM.SRP.Flux"], "1370.052");
    assert_eq!(a["FM.Drag.AtmosphereModel"], "JacchiaRoberts");
    assert_eq!(a["FM.Drag.HistoricWeatherSource"], "'CSSISpaceWeatherFile'");
    assert_eq!(
        a["FM.Drag.CSSISpaceWeatherFile"],
        format!("'{CSSI_RELATIVE}'")
    );
    // Brouwer mean elements in the report.
    assert!(a["RF.Add"].contains("Sat.BrouwerShortSMA, Sat.BrouwerShortECC"));

    // Mission sequence: burns in order, each BeginFiniteBurn / Propagate for the
    // campaign's duration / EndFiniteBurn, and the legs' elapsed seconds add up to
    // the campaign's epochs.
    let t0 = apsis::time::parse_epoch("2022-08-07T04:36:09Z").unwrap();
    let mission: Vec<&str> = text
        .lines()
        .skip_while(|l| *l != "BeginMissionSequence;")
        .filter(|l| !l.starts_with('%') && !l.starts_with("Report "))
        .collect();
    let mut elapsed_s = 0.0;
    let mut burning = false;
    let mut burn = 0;
    for l in &mission {
        if *l == "BeginFiniteBurn FB(Sat);" {
            let start = apsis::time::parse_epoch(&report.burns[burn].start_utc).unwrap();
            // The report prints milliseconds; the script has the exact epoch.
            assert!(
                ((start - t0).to_seconds() - elapsed_s).abs() < 1e-3,
                "burn {} start",
                burn + 1
            );
            burning = true;
        } else if *l == "EndFiniteBurn FB(Sat);" {
            assert!(burning);
            burning = false;
            burn += 1;
        } else if let Some(v) = l.strip_prefix("Propagate Prop(Sat) {Sat.ElapsedSecs = ") {
            let dt: f64 = v.trim_end_matches("};").parse().unwrap();
            if burning {
                assert_eq!(
                    dt,
                    report.burns[burn].duration_s,
                    "burn {} duration",
                    burn + 1
                );
            }
            elapsed_s += dt;
        }
    }
    assert_eq!(burn, 5, "five burns, all posigrade (PR/AR)");
    let end = apsis::time::parse_epoch(&report.final_orbit.epoch_utc).unwrap();
    assert!(((end - t0).to_seconds() - elapsed_s).abs() < 1e-3);
    // One report row per leg end: start, 5 x (ignition, cut-off), end.
    assert_eq!(text.matches("\nReport RF ").count(), 12);
    assert_eq!(c.expected.len(), 12);
    for (row, label) in c
        .expected
        .iter()
        .zip(["start", "burn 1 start", "burn 1 end"])
    {
        assert_eq!(row.label, label);
    }
    let last = c.expected.last().unwrap();
    assert!(((last.state.epoch - t0).to_seconds() - elapsed_s).abs() < EPOCH_TOL_S);

    // The fit keeps every burn's fuel for its duration and stays close to the table.
    let fit = c.fit.as_ref().expect("tabulated thruster is fitted");
    eprintln!("fit: {fit:?}");
    assert!(fit
        .burn_time_rel_error
        .iter()
        .all(|e| e.abs() < BURN_TIME_REL_TOL));
    assert!(
        fit.max_error_n < FIT_MAX_ERROR_N,
        "max error {} N",
        fit.max_error_n
    );
    assert!(fit.fuel_used_max_kg > report.total_fuel_kg);
    // apsis's leg-by-leg replay ends where the campaign's own evaluation did:
    // mean altitudes to 10 m (restarting the integrator at the report rows moves
    // the state by ~1 m, the campaign's own replay difference).
    let m = apsis::elements::mean::mean_elements(&last.state.position_km, &last.state.velocity_kms)
        .unwrap();
    assert!((m.perigee_altitude_km() - report.final_orbit.perigee_alt_km).abs() < 0.01);
    assert!((m.apogee_altitude_km() - report.final_orbit.apogee_alt_km).abs() < 0.01);
    assert!((last.state.mass_kg - report.final_orbit.mass_kg).abs() < 1e-6);
}

#[test]
fn unsupported_campaigns_are_refused() {
    let (problem, report, histories) = evaluated();
    // One thrust history missing.
    let err = gmat_campaign(&problem, &report, &histories[..4], &options()).unwrap_err();
    assert!(err.to_string().contains("thrust_histories"), "{err}");
    // A duty cycle GMAT cannot take: scale_both with TSF x DC > 1.
    let mut p = problem.clone();
    if let Some(prop) = p.propulsion.as_mut() {
        prop.thrust_scale_factor = 1.2;
    }
    let err = gmat_campaign(&p, &report, &histories, &options()).unwrap_err();
    assert!(err.to_string().contains("DutyCycle"), "{err}");
}

/// Writes the Table 2 GMAT script (campaign.script, apsis_expected.csv) into the folder
/// `APSIS_GMAT_OUT` names, else a temporary one, and prints where: copy it over
/// `results/fermi-2022-table2/gmat/` to refresh that folder (tests never write into
/// `results/` themselves):
/// `cargo test --release --test suite -- --ignored campaign_gmat_export::write_table2_gmat_script --nocapture`.
#[test]
#[ignore]
fn write_table2_gmat_script() {
    let (problem, report, histories) = evaluated();
    let tmp = tempfile::tempdir().unwrap();
    let out = std::env::var_os("APSIS_GMAT_OUT")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| tmp.keep());
    let script = gmat_export(&problem, &report, &histories, &out, &options()).unwrap();
    eprintln!("wrote {}", script.display());
}
