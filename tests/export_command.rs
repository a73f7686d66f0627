//! `--export ocm` and `--export gmat` from the command line (issue 25 item 2): the
//! Table 2 campaign handed to another tool, read back here by a parser of our own and
//! checked against the campaign report and the rocket equation.

use std::path::Path;
use std::process::Command;

fn problem() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/fermi-2022-table2.toml")
}

/// One OCM maneuver data line: start, duration s, delta mass kg, thrust N (VNC), Isp s.
struct Line {
    start: String,
    duration_s: f64,
    delta_mass_kg: f64,
    thrust_n: [f64; 3],
    isp_s: f64,
}

/// The data lines of every `MAN_START` .. `MAN_STOP` block, and the keys of each block.
fn maneuvers(text: &str) -> Vec<(Vec<(String, String)>, Vec<Line>)> {
    let mut out = Vec::new();
    let mut block: Option<(Vec<(String, String)>, Vec<Line>)> = None;
    for l in text.lines().map(str::trim) {
        match l {
            "MAN_START" => block = Some((Vec::new(), Vec::new())),
            "MAN_STOP" => out.push(block.take().expect("MAN_STOP without MAN_START")),
            _ => {
                let Some((keys, lines)) = block.as_mut() else {
                    continue;
                };
                if let Some((k, v)) = l.split_once(" = ") {
                    keys.push((k.trim().into(), v.trim().into()));
                } else {
                    let t: Vec<&str> = l.split_whitespace().collect();
                    assert_eq!(t.len(), 9, "thrust composition has 9 columns: {l}");
                    let f = |i: usize| t[i].parse::<f64>().unwrap();
                    assert_eq!(t[7], "OFF");
                    lines.push(Line {
                        start: t[0].into(),
                        duration_s: f(1),
                        delta_mass_kg: f(2),
                        thrust_n: [f(3), f(4), f(5)],
                        isp_s: f(8),
                    });
                }
            }
        }
    }
    out
}

/// Rocket equation against the report's finite-burn delta-V: Table 2's tabulated
/// thruster has a constant Isp (221.11 s, `scale_both`), so `dv = g0 Isp ln(m0/m1)`
/// holds exactly for the exact integral; the two integrations of the burn agree to
/// 1e-5 of the delta-V (the knot crossing of burn 2), so 1e-4 is the bound.
const ROCKET_REL_TOL: f64 = 1e-4;

#[test]
fn table2_exports_ocm_and_gmat_script_matching_the_report() {
    let out = tempfile::tempdir().unwrap();
    let st = Command::new(env!("CARGO_BIN_EXE_apsis"))
        .args([
            "evaluate", "-q", "--export", "ocm", "--export", "gmat", "-o",
        ])
        .arg(out.path())
        .arg(problem())
        .status()
        .unwrap();
    assert!(st.success(), "{st:?}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("campaign.json")).unwrap())
            .unwrap();
    let burns = report["burns"].as_array().unwrap();
    let ocm = std::fs::read_to_string(out.path().join("maneuvers.ocm")).unwrap();
    assert!(ocm.starts_with("CCSDS_OCM_VERS = 3.0"));
    assert!(ocm.contains("OBJECT_NAME = FERMI"));
    let man = maneuvers(&ocm);
    assert_eq!(man.len(), burns.len(), "one maneuver block per burn");

    let g0 = 9.81;
    let mut mass_kg = 4356.0;
    for ((keys, lines), b) in man.iter().zip(burns) {
        assert_eq!(lines.len(), 1);
        let l = &lines[0];
        let key = |k: &str| keys.iter().find(|(a, _)| a == k).map(|(_, v)| v.as_str());
        assert_eq!(key("MAN_REF_FRAME"), Some("VNC_ROTATING"));
        assert_eq!(key("MAN_BASIS"), Some("PLANNED"));
        assert!(b["start_utc"].as_str().unwrap().starts_with(&l.start[..19]));
        assert!((l.duration_s - b["duration_s"].as_f64().unwrap()).abs() < 1e-9);
        let fuel = b["fuel_kg"].as_f64().unwrap();
        assert!(
            (l.delta_mass_kg + fuel).abs() < 1e-12,
            "DELTA_MASS is the plan's fuel"
        );
        // Posigrade raises: thrust along +V only.
        assert!(l.thrust_n[0] > 0.0 && l.thrust_n[1] == 0.0 && l.thrust_n[2] == 0.0);
        // Applied thrust = jets x TSF x mean thrust per jet (Table 1: 10 jets, 0.928).
        let per_jet = b["mean_thrust_per_jet_n"].as_f64().unwrap();
        let applied = 10.0 * 0.928 * per_jet;
        assert!(
            (l.thrust_n[0] / applied - 1.0).abs() < 1e-6,
            "burn {}: {} N against {applied} N",
            b["index"],
            l.thrust_n[0]
        );
        // The columns integrate to the plan's fuel: F t = g0 Isp |dm|.
        let fuel_from_columns = l.thrust_n[0] * l.duration_s / (g0 * l.isp_s);
        assert!((fuel_from_columns / fuel - 1.0).abs() < 1e-12);
        // And to its delta-V, by the rocket equation.
        let dv = g0 * l.isp_s * (mass_kg / (mass_kg - fuel)).ln();
        let dv_report = b["delta_v_ms"].as_f64().unwrap();
        assert!(
            (dv / dv_report - 1.0).abs() < ROCKET_REL_TOL,
            "burn {}: rocket equation {dv} m/s, report {dv_report} m/s",
            b["index"]
        );
        mass_kg -= fuel;
    }

    // The GMAT script: one finite burn per campaign burn, at the report's durations.
    let script = std::fs::read_to_string(out.path().join("gmat/campaign.script")).unwrap();
    assert_eq!(
        script.matches("BeginFiniteBurn").count(),
        burns.len(),
        "one BeginFiniteBurn per burn"
    );
    assert!(out.path().join("gmat/apsis_expected.csv").is_file());
    assert!(script.contains("Sat.Epoch = '07 Aug 2022 04:36:09.000'"));
}

#[test]
fn an_unknown_export_format_is_refused_before_the_run() {
    let out = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_apsis"))
        .args(["evaluate", "--export", "stk", "-o"])
        .arg(out.path())
        .arg(problem())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("stk") && err.contains("ocm") && err.contains("gmat"),
        "{err}"
    );
    assert!(
        !out.path().join("campaign.json").exists(),
        "nothing written before the arguments are valid"
    );
}
