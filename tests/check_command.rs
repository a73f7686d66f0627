//! `apsis check` (issue 25 item 3): ten broken problem files, each with several errors,
//! every one listed at once with its line, key, value and allowed range; and a good
//! file's runnable commands. The reference is the file itself: each expected error is
//! the line the test broke on purpose.

use std::path::Path;

use apsis::commands::check::check_text;

const BASE: &str = r#"name = "check-base"
[spacecraft]
total_mass_kg = 4356.0
cd = 2.1
drag_area_m2 = 14.18
cr = 0.75
srp_area_m2 = 14.18

[initial_state]
epoch = "07 Aug 2022 04:36:09.000"
frame = "EME2000"
position_km = [-1368.95, -6097.89, 2910.01]
velocity_kms = [7.46047, -1.35143, 0.685633]

[force_model]
gravity = { degree = 70, order = 70 }
third_bodies = ["Sun", "Moon"]
srp = { flux_w_m2 = 1370.052, shadow = true }
drag = { model = "jacchia-roberts", space_weather = "constant", f107 = 150.0, f107a = 150.0, kp = 3.0 }

[integrator]
rel_tol = 1e-10
max_step_s = 60.0

[propagate]
duration_s = 3600.0
output_step_s = 60.0
"#;

/// The base with each `(from, to)` replaced; the expected errors are the lines of the
/// `to` texts, with the key each one breaks.
fn broken(edits: &[(&str, &str, &str)]) -> (String, Vec<(usize, String)>) {
    let mut text = BASE.to_string();
    for (from, to, _) in edits {
        assert!(text.contains(from), "{from}");
        text = text.replacen(from, to, 1);
    }
    let expected = edits
        .iter()
        .map(|(_, to, key)| {
            let first = to.lines().last().unwrap();
            let line = text.lines().position(|l| l.contains(first)).unwrap() + 1;
            (line, key.to_string())
        })
        .collect();
    (text, expected)
}

#[test]
fn ten_broken_files_every_error_at_once() {
    let files: [&[(&str, &str, &str)]; 10] = [
        &[
            ("cd = 2.1", "cd = -2.1", "spacecraft.cd"),
            ("cr = 0.75", "cr = 75.0", "spacecraft.cr"),
            (
                "duration_s = 3600.0",
                "duration_s = -1.0",
                "propagate.duration_s",
            ),
        ],
        &[
            (
                "srp_area_m2 = 14.18",
                "srp_area_m2 = 14.18\nwings = 2",
                "spacecraft.wings",
            ),
            ("kp = 3.0 }", "kp = 12.0 }", "force_model.drag.kp"),
        ],
        &[
            (
                "degree = 70, order = 70",
                "degree = 700, order = 70",
                "force_model.gravity.degree",
            ),
            (
                "[\"Sun\", \"Moon\"]",
                "[\"Sun\", \"Pluto\"]",
                "force_model.third_bodies",
            ),
            ("rel_tol = 1e-10", "rel_tol = 2.0", "integrator.rel_tol"),
        ],
        &[
            (
                "frame = \"EME2000\"",
                "frame = \"MOD\"",
                "initial_state.frame",
            ),
            (
                "max_step_s = 60.0",
                "max_step_s = -60.0",
                "integrator.max_step_s",
            ),
        ],
        &[
            (
                "total_mass_kg = 4356.0",
                "total_mass_kg = 0.0",
                "spacecraft.total_mass_kg",
            ),
            (
                "drag_area_m2 = 14.18",
                "drag_area_m2 = -1.0",
                "spacecraft.drag_area_m2",
            ),
            (
                "output_step_s = 60.0",
                "output_step_s = 0.0",
                "propagate.output_step_s",
            ),
        ],
        &[
            (
                "flux_w_m2 = 1370.052",
                "flux_w_m2 = -5.0",
                "force_model.srp.flux_w_m2",
            ),
            ("f107 = 150.0,", "f107 = 1e6,", "force_model.drag.f107"),
            (
                "[integrator]",
                "[integrator]\nrel_tolerance = 1e-9",
                "integrator.rel_tolerance",
            ),
        ],
        &[
            (
                "epoch = \"07 Aug 2022 04:36:09.000\"",
                "epoch = \"31 Feb 2022 04:36:09.000\"",
                "initial_state.epoch",
            ),
            ("cr = 0.75", "cr = -0.75", "spacecraft.cr"),
        ],
        &[
            (
                "degree = 70, order = 70",
                "degree = 10, order = 20",
                "force_model.gravity.order",
            ),
            ("cd = 2.1", "cd = 210.0", "spacecraft.cd"),
            (
                "duration_s = 3600.0",
                "duration_s = 3600.0\nstep_s = 1.0",
                "propagate.step_s",
            ),
        ],
        &[
            (
                "name = \"check-base\"",
                "name = \"check-base\"\ncolour = \"red\"",
                "colour",
            ),
            (
                "srp_area_m2 = 14.18",
                "srp_area_m2 = -14.18",
                "spacecraft.srp_area_m2",
            ),
            (
                "f107a = 150.0,",
                "f107a = -150.0,",
                "force_model.drag.f107a",
            ),
        ],
        &[
            (
                "position_km = [-1368.95, -6097.89, 2910.01]",
                "position_km = [-1368950.0, -6097890.0, 2910010.0]",
                "initial_state.position_km",
            ),
            ("kp = 3.0 }", "kp = -3.0 }", "force_model.drag.kp"),
        ],
    ];
    for (i, edits) in files.iter().enumerate() {
        let (text, expected) = broken(edits);
        let report = check_text(&text, Path::new("broken.toml"));
        let found: Vec<(usize, String)> = report
            .errors
            .iter()
            .map(|e| (e.line, e.key.split([' ', '[']).next().unwrap().to_string()))
            .collect();
        eprintln!("file {i}:\n{}", report.to_text());
        assert_eq!(report.errors.len(), expected.len(), "file {i}: {found:?}");
        for want in &expected {
            assert!(found.contains(want), "file {i}: {want:?} not in {found:?}");
        }
        for e in &report.errors {
            assert!(!e.reason.is_empty());
        }
    }
}

/// A good file: no errors, and the commands it can run (propagate only here).
#[test]
fn good_file_lists_what_it_can_run() {
    let report = check_text(BASE, Path::new("good.toml"));
    assert!(report.errors.is_empty(), "{:?}", report.errors);
    assert_eq!(report.runs, vec!["propagate".to_string()]);
    assert!(report
        .cannot_run
        .iter()
        .any(|(c, why)| c == "target" && why.contains("[propulsion]")));
}
