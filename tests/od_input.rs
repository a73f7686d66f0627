//! Issue 25: the initial state from an orbit-determination product, the frames out,
//! and the binary away from its checkout.
//!
//! References: tests/fixtures/orekit/, written by tests/interop/orekit_od_roundtrip.py
//! (Orekit 13.1.9, orekit-jpype, the set-up of /work/shared/peers/orekit/setup_offline.sh):
//! an OPM with covariance in GCRF written by Orekit's CCSDS writer (KVN and XML), Orekit's
//! one-day propagation of it, and Orekit's ITRF conversion of an apsis EME2000 ephemeris.

use std::path::{Path, PathBuf};

use apsis::frames::convert::{jacobian_from_eme2000, stack, StateFrame};
use apsis::frames::fk5::EarthOrientation;
use apsis::schema::problem::Problem;
use nalgebra::Vector6;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn fixture(name: &str) -> PathBuf {
    root().join("tests/fixtures/orekit").join(name)
}

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn num(s: &str) -> f64 {
    s.parse().unwrap()
}

/// A propagate problem on the Orekit OPM with gravity `degree` (0: two-body).
fn opm_problem(dir: &Path, opm: &Path, degree: usize) -> Problem {
    let text = format!(
        "name = \"orekit-roundtrip\"\n\
         [spacecraft]\ntotal_mass_kg = 4356.0\ncd = 2.1\ndrag_area_m2 = 14.18\ncr = 0.75\nsrp_area_m2 = 14.18\n\
         [initial_state]\nopm = \"{}\"\n\
         [force_model]\ngravity = {{ degree = {degree}, order = {degree} }}\n\
         [propagate]\nduration_s = 86400.0\noutput_step_s = 3600.0\n",
        opm.display()
    );
    let path = dir.join("p.toml");
    std::fs::write(&path, &text).unwrap();
    Problem::from_file(&path).unwrap()
}

/// Last state of an OEM written by `apsis propagate`.
fn last_oem_state(path: &Path) -> Vector6<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let (_, records) = apsis::formats::oem::parse_oem_segment(&text, path).unwrap();
    let r = records.last().unwrap();
    stack(&r.position_km, &r.velocity_kms)
}

/// Must-show 1a: Orekit's GCRF OPM (with covariance) read by apsis, propagated a day and
/// written in GCRF (`--frame GCRF`), against Orekit's own propagation of the same OPM.
///
/// Two-body: what is left is integration error; achieved 0.18 mm (`eprintln` below).
/// Tolerance 2 mm. Reading the GCRF state as if it were EME2000 (the ~23 mas frame bias
/// ignored on input, applied on output) is 0.68 m off: checked below, so the test sees
/// the bias.
/// EGM96 70x70: apsis rotates the field with FK5 + EOP (GMAT's EarthFixed), Orekit with
/// IERS 2010; the few 1e-7 rad between them move the field and the orbit by tens of
/// centimetres over a day. Achieved 0.24 m, 0.25 mm/s; tolerance 2 m.
#[test]
fn orekit_gcrf_opm_propagated_a_day() {
    let reference = csv_rows(&fixture("orekit_gcrf_1day.csv"));
    let dir = tempfile::tempdir().unwrap();
    for (model, degree, tol_km) in [("two_body", 0, 2e-6), ("egm96_70", 70, 2e-3)] {
        let row = reference.iter().find(|r| r[0] == model).unwrap();
        let orekit = Vector6::from_iterator(row[2..8].iter().map(|s| num(s)));
        let problem = opm_problem(dir.path(), &fixture("fermi_gcrf.opm"), degree);
        assert!(problem.initial_state.resolved_covariance.is_some());
        let out = dir.path().join(model);
        std::fs::create_dir_all(&out).unwrap();
        apsis::commands::propagate::run_propagate_in(&problem, &out, StateFrame::Gcrf).unwrap();
        let apsis = last_oem_state(&out.join("ephemeris.oem"));
        let dr = (apsis.fixed_rows::<3>(0) - orekit.fixed_rows::<3>(0)).norm();
        let dv = (apsis.fixed_rows::<3>(3) - orekit.fixed_rows::<3>(3)).norm();
        eprintln!(
            "{model}: |dr| = {:.3} mm, |dv| = {:.4} mm/s",
            dr * 1e6,
            dv * 1e6
        );
        assert!(dr < tol_km, "{model}: {dr} km");
        assert!(dv < tol_km * 2e-3, "{model}: {dv} km/s");
        if degree == 0 {
            // The same OPM read as EME2000 (frame bias ignored): the orbit rotated by 23 mas.
            let text = std::fs::read_to_string(fixture("fermi_gcrf.opm"))
                .unwrap()
                .replace("GCRF", "EME2000");
            let wrong = dir.path().join("as_eme2000.opm");
            std::fs::write(&wrong, text).unwrap();
            let p = opm_problem(dir.path(), &wrong, 0);
            let out = dir.path().join("wrong");
            std::fs::create_dir_all(&out).unwrap();
            apsis::commands::propagate::run_propagate_in(&p, &out, StateFrame::Gcrf).unwrap();
            let w = last_oem_state(&out.join("ephemeris.oem"));
            let miss = (w.fixed_rows::<3>(0) - orekit.fixed_rows::<3>(0)).norm();
            eprintln!("frame bias ignored: |dr| = {:.3} m", miss * 1e3);
            assert!(miss > 100.0 * tol_km, "{miss} km");
        }
    }
}

/// The XML OPM Orekit wrote holds the same state and covariance as its KVN OPM, and
/// the covariance, rotated back from GCRF to EME2000, is Appendix A's (the matrix Orekit
/// rotated) to 1e-12 of sqrt(P_ii P_jj): an exact rotation both ways, 17 printed digits.
#[test]
fn orekit_opm_xml_equals_kvn_and_covariance_returns_to_eme2000() {
    let dir = tempfile::tempdir().unwrap();
    let kvn = opm_problem(dir.path(), &fixture("fermi_gcrf.opm"), 0);
    let xml = opm_problem(dir.path(), &fixture("fermi_gcrf.opm.xml"), 0);
    assert_eq!(kvn.initial_state.position_km, xml.initial_state.position_km);
    assert_eq!(
        kvn.initial_state.velocity_kms,
        xml.initial_state.velocity_kms
    );
    assert_eq!(kvn.initial_state.epoch, xml.initial_state.epoch);
    let p = kvn.initial_state.resolved_covariance.unwrap();
    assert_eq!(Some(p), xml.initial_state.resolved_covariance);
    let a = apsis::formats::opm::Opm::read(&root().join("problems/fermi-2022-appendix-a.opm"))
        .unwrap()
        .covariance
        .unwrap();
    for i in 0..6 {
        for j in 0..6 {
            let scale = (a[(i, i)] * a[(j, j)]).sqrt();
            assert!(
                (p[i][j] - a[(i, j)]).abs() < 1e-12 * scale,
                "{i}{j}: {} vs {}",
                p[i][j],
                a[(i, j)]
            );
        }
    }
    // And the state returns to Appendix A's EME2000 numbers (to Orekit's 17 digits).
    let r = kvn.initial_state.position_km.unwrap();
    for (x, y) in r.iter().zip([-1368.95, -6097.89, 2910.01]) {
        assert!((x - y).abs() < 1e-9, "{x} vs {y}");
    }
}

/// Must-show 1b: apsis's EME2000 -> ITRF (FK5 + the bundled EOP, GMAT's EarthFixed) on
/// an apsis ephemeris against Orekit's conversion of the same states, hourly over a day.
/// IERS 2010 (CIO-based, IAU 2006/2000A with dX, dY): achieved 1.13 m, 1.25 mm/s; the
/// IAU-1980 nutation model error and frame bias (a few 1e-7 rad; frames::fk5 tests) allow
/// up to about 7 m, tolerance 2 m and 5 mm/s. IERS 1996 (Orekit's IAU-1980 chain,
/// which adds the EOP dPsi, dEps corrections apsis, like GMAT, leaves out): achieved
/// 1.13 m too, same tolerance. Then `apsis propagate --frame ITRF` writes what the
/// library conversion gives (interpolated Earth orientation: < 1e-10 rad, 1 mm).
#[test]
fn itrf_ephemeris_against_orekit() {
    let rows = csv_rows(&fixture("orekit_itrf.csv"));
    assert!(rows.len() >= 24);
    let (eop, _) = apsis::data::store::default_eop().unwrap();
    let earth = EarthOrientation::new(Some(eop));
    let mut worst = [0.0f64; 4];
    for row in &rows {
        let epoch = apsis::time::parse_epoch(&row[0]).unwrap();
        let eme = Vector6::from_iterator(row[1..7].iter().map(|s| num(s)));
        let j = jacobian_from_eme2000(StateFrame::Itrf, epoch, Some(&earth)).unwrap();
        let ours = j * eme;
        for (k, cols) in [(0, 7..13), (2, 13..19)] {
            let orekit = Vector6::from_iterator(row[cols].iter().map(|s| num(s)));
            worst[k] = worst[k].max((ours.fixed_rows::<3>(0) - orekit.fixed_rows::<3>(0)).norm());
            worst[k + 1] =
                worst[k + 1].max((ours.fixed_rows::<3>(3) - orekit.fixed_rows::<3>(3)).norm());
        }
    }
    eprintln!(
        "ITRF vs Orekit IERS 2010: {:.3} m, {:.3} mm/s; IERS 1996: {:.3} m, {:.3} mm/s",
        worst[0] * 1e3,
        worst[1] * 1e6,
        worst[2] * 1e3,
        worst[3] * 1e6
    );
    for k in [0, 2] {
        assert!(worst[k] < 2e-3, "{worst:?}");
        assert!(worst[k + 1] < 5e-6, "{worst:?}");
    }
    // The command's --frame ITRF OEM against the library conversion of its EME2000 OEM.
    let dir = tempfile::tempdir().unwrap();
    let problem = Problem::from_file(&root().join("problems/fermi-2022-appendix-a.toml")).unwrap();
    let mut short = problem.clone();
    short.propagate.as_mut().unwrap().end_epoch = Some("2022-08-07T08:36:09".into());
    let (a, b) = (dir.path().join("eme"), dir.path().join("itrf"));
    for d in [&a, &b] {
        std::fs::create_dir_all(d).unwrap();
    }
    apsis::commands::propagate::run_propagate_in(&short, &a, StateFrame::Eme2000).unwrap();
    apsis::commands::propagate::run_propagate_in(&short, &b, StateFrame::Itrf).unwrap();
    let read = |p: &Path| {
        let text = std::fs::read_to_string(p).unwrap();
        apsis::formats::oem::parse_oem_segment(&text, p).unwrap()
    };
    let (fa, ra) = read(&a.join("ephemeris.oem"));
    let (fb, rb) = read(&b.join("ephemeris.oem"));
    assert_eq!((fa, fb), (StateFrame::Eme2000, StateFrame::Itrf));
    for (x, y) in ra.iter().zip(&rb) {
        let j = jacobian_from_eme2000(StateFrame::Itrf, x.epoch, Some(&earth)).unwrap();
        let conv = j * stack(&x.position_km, &x.velocity_kms);
        // 1e-6 km: the OEM's 6 printed decimals and the interpolated orientation.
        assert!((conv.fixed_rows::<3>(0) - y.position_km).norm() < 2e-6);
    }
}

/// A Monte Carlo with no covariance anywhere is refused, naming the key and the ways
/// to give one (it used to draw from Fermi's Appendix A covariance silently).
#[test]
fn montecarlo_without_covariance_is_refused() {
    let text =
        std::fs::read_to_string(root().join("problems/fermi-2022-appendix-a-mc.toml")).unwrap();
    let start = text.find("[initial_state.covariance]").unwrap();
    let end = start + text[start..].find("],\n]\n").unwrap() + 5;
    let without = format!("{}{}", &text[..start], &text[end..]);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mc.toml");
    std::fs::write(&path, without).unwrap();
    let p = Problem::from_file(&path).unwrap();
    let e = apsis::mc::flow::montecarlo_settings(&p)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("montecarlo.initial_state.covariance_km_kms"),
        "{e}"
    );
    assert!(
        e.contains("initial_state.opm") && e.contains("[initial_state.covariance]"),
        "{e}"
    );
    assert_eq!(
        apsis::cli::exit_code_for(&apsis::mc::flow::montecarlo_settings(&p).unwrap_err()),
        2
    );
}

/// Must-show 2: the paper's Monte Carlo started from the OPM form of Appendix A
/// (`initial_state.opm = "fermi-2022-appendix-a.opm"`) matches the inline run trial for
/// trial. The states are the same digits (bit-identical); the covariances differ in one
/// element, the printed asymmetric pair (inline: the mean of 7.65902e-12 and 7.65901e-12;
/// OPM: its lower triangle 7.65901e-12), 6.5e-7 relative of that element, so the drawn
/// offsets and every trial's outcome agree far below that (achieved 7e-9 relative over
/// 4 trials; tolerance 5e-8).
#[test]
fn montecarlo_from_the_opm_matches_the_inline_run_trial_for_trial() {
    use apsis::mc::{McModel, Shard};
    use apsis::schema::montecarlo::McSettings;
    let inline =
        Problem::from_file(&root().join("problems/fermi-2022-appendix-a-mc.toml")).unwrap();
    let text =
        std::fs::read_to_string(root().join("problems/fermi-2022-appendix-a-mc.toml")).unwrap();
    let start = text.find("[initial_state]").unwrap();
    let end = start + text[start..].find("],\n]\n").unwrap() + 5;
    let opm_text = format!(
        "{}[initial_state]\nopm = \"{}\"\n{}",
        &text[..start],
        root().join("problems/fermi-2022-appendix-a.opm").display(),
        &text[end..]
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mc-opm.toml");
    std::fs::write(&path, opm_text).unwrap();
    let from_opm = Problem::from_file(&path).unwrap();
    assert_eq!(
        inline.initial_state.position_km,
        from_opm.initial_state.position_km
    );
    assert_eq!(
        inline.initial_state.velocity_kms,
        from_opm.initial_state.velocity_kms
    );
    assert_eq!(
        apsis::time::parse_epoch(&inline.initial_state.epoch).unwrap(),
        apsis::time::parse_epoch(&from_opm.initial_state.epoch).unwrap()
    );
    let (s_inline, flow) = apsis::mc::flow::montecarlo_settings(&inline).unwrap();
    let (s_opm, _) = apsis::mc::flow::montecarlo_settings(&from_opm).unwrap();
    let study = apsis::mc::single_burn::SingleBurnStudy::new(&inline, flow).unwrap();
    let run = |s: &McSettings| {
        let model = McModel::new(McSettings {
            trials: 4,
            ..s.clone()
        })
        .unwrap();
        study
            .run(&model, Shard::WHOLE, true)
            .unwrap()
            .to_csv_string()
            .unwrap()
    };
    let (a, b) = (run(&s_inline), run(&s_opm));
    let mut worst = 0.0f64;
    let mut compared = 0;
    // The header's configuration hash covers the covariance: it differs, as it must.
    let body = |t: &str| {
        t.lines()
            .filter(|l| !l.starts_with('#'))
            .map(str::to_string)
            .collect::<Vec<_>>()
    };
    let (a, b) = (body(&a), body(&b));
    assert_eq!(a.len(), b.len());
    for (la, lb) in a.iter().zip(&b) {
        for (x, y) in la.split(',').zip(lb.split(',')) {
            if let (Ok(x), Ok(y)) = (x.parse::<f64>(), y.parse::<f64>()) {
                worst = worst.max((x - y).abs() / x.abs().max(y.abs()).max(1e-300));
                compared += 1;
            } else {
                assert_eq!(x, y);
            }
        }
    }
    eprintln!("{compared} numbers, worst relative difference {worst:.2e}");
    assert!(compared > 40);
    assert!(worst < 5e-8, "{worst}");
}

/// Must-show 3: the binary copied into a temporary folder (what `cargo install` puts in
/// `~/.cargo/bin`) runs the README's propagate command from another folder, with the
/// problem file copied there and `APSIS_DATA_DIR` naming an empty folder: every default
/// data file is read from the copy embedded in the binary (the report names them
/// `data/...` with the bundled files' SHA-256), nothing from the checkout.
#[test]
fn installed_binary_runs_from_another_folder() {
    let install = tempfile::tempdir().unwrap();
    let bin = install.path().join("apsis");
    std::fs::copy(env!("CARGO_BIN_EXE_apsis"), &bin).unwrap();
    let work = tempfile::tempdir().unwrap();
    let empty = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("problems/fermi-2022-appendix-a.toml"))
        .unwrap()
        .replace(
            "end_epoch = \"2022-08-08T10:36:09.000\"",
            "duration_s = 3600.0",
        );
    std::fs::write(work.path().join("fermi.toml"), text).unwrap();
    let out = std::process::Command::new(&bin)
        .current_dir(work.path())
        .env("APSIS_DATA_DIR", empty.path())
        .args(["propagate", "fermi.toml", "--output", "out", "--quiet"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = std::fs::read_to_string(work.path().join("out/propagate-report.md")).unwrap();
    let sha = |rel: &str| {
        apsis::report::document::describe_data_file(&root().join("data").join(rel))
            .unwrap()
            .sha256
    };
    for rel in [
        "gravity/EGM96_70.gfc",
        "eop/eopc04_20.2019-12-01_to_end.txt",
    ] {
        assert!(report.contains(&sha(rel)), "{rel} not in the report");
    }
    assert!(work.path().join("out/ephemeris.oem").is_file());
}

/// Item 5: a Monte Carlo whose nominal burn does not converge is a failed study: exit 1,
/// the failure first in every report, and no paper comparison for a problem that is not
/// the paper's case. The case of the issue: the paper's burn goals from a 51.6 deg orbit
/// (the targeter's least-squares compromise misses e = 0 by 1.3 tolerances).
#[test]
fn montecarlo_on_a_failed_nominal_is_a_failed_study() {
    let text = std::fs::read_to_string(root().join("problems/fermi-2022-appendix-a-mc.toml"))
        .unwrap()
        .replace(
            "position_km = [-1368.95, -6097.89, 2910.01]\nvelocity_kms = [7.46047, -1.35143, 0.685633]\n",
            "apsides = { perigee_alt_km = 520.0, apogee_alt_km = 545.0, inc_deg = 51.6, mean = true }\n",
        )
        .replace("name = \"fermi-2022-appendix-a-mc\"", "name = \"inclined-mc\"");
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("mc.toml"), text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_apsis"))
        .current_dir(dir.path())
        .args([
            "montecarlo",
            "mc.toml",
            "--trials",
            "2",
            "--output",
            "out",
            "--quiet",
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for report in ["summary.md", "montecarlo-report.md"] {
        let md = std::fs::read_to_string(dir.path().join("out").join(report)).unwrap();
        let first = md.lines().filter(|l| !l.trim().is_empty()).nth(1).unwrap();
        assert!(
            first.contains("FAILED: the nominal burn did not converge"),
            "{report}: {first}"
        );
        assert!(!md.contains("Beside the paper"), "{report}");
    }
    let json = std::fs::read_to_string(dir.path().join("out/summary.json")).unwrap();
    assert!(json.contains("\"status\": \"FAILED"), "{json}");
}

/// Must-show 3, the README's main command: the installed copy of the binary runs
/// `apsis optimize` on the bundled Fermi problem from another folder, with the problem
/// file copied there and `APSIS_DATA_DIR` naming an empty folder, and the optimization
/// converges on the embedded data (ignored: the whole optimization, about 1.5 min):
/// `cargo test --release --test suite -- --ignored od_input::installed_binary_runs_the_main_job`.
#[test]
#[ignore = "the whole bundled optimization, about 1.5 min"]
fn installed_binary_runs_the_main_job_from_another_folder() {
    let install = tempfile::tempdir().unwrap();
    let bin = install.path().join("apsis");
    std::fs::copy(env!("CARGO_BIN_EXE_apsis"), &bin).unwrap();
    let work = tempfile::tempdir().unwrap();
    let empty = tempfile::tempdir().unwrap();
    std::fs::copy(
        root().join("problems/fermi-2022-optimized.toml"),
        work.path().join("fermi.toml"),
    )
    .unwrap();
    let out = std::process::Command::new(&bin)
        .current_dir(work.path())
        .env("APSIS_DATA_DIR", empty.path())
        .args(["optimize", "fermi.toml", "--output", "out", "--quiet"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(work.path().join("out/optimize.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(json["status"], "converged", "{}", json["status"]);
    let report = std::fs::read_to_string(work.path().join("out/optimize-report.md")).unwrap();
    let sha = |rel: &str| {
        apsis::report::document::describe_data_file(&root().join("data").join(rel))
            .unwrap()
            .sha256
    };
    for rel in [
        "gravity/EGM96_70.gfc",
        "eop/eopc04_20.2019-12-01_to_end.txt",
    ] {
        assert!(report.contains(&sha(rel)), "{rel} not in the report");
    }
}

/// Item 2: `apsis target --frame GCRF` writes the predicted ephemeris in GCRF. Against
/// the EME2000 run, every state has the same length (a rotation) and is turned by the
/// IERS 2010 frame bias, `sqrt(xi0^2 + eta0^2)` about the pole plus `d alpha0` about it
/// (xi0 = -16.617 mas, eta0 = -6.819 mas, d alpha0 = -14.6 mas): at most 26.7 mas for any
/// direction, at least the 0 of a vector along the rotation axis. Measured: 13-25 mas.
#[test]
fn target_writes_its_ephemeris_in_the_frame_asked() {
    let run = |frame: &str| {
        let out = tempfile::tempdir().unwrap();
        let st = std::process::Command::new(env!("CARGO_BIN_EXE_apsis"))
            .args(["target", "-q", "--frame", frame, "-o"])
            .arg(out.path())
            .arg(root().join("problems/fermi-2022-appendix-a-burn.toml"))
            .status()
            .unwrap();
        assert!(st.success());
        let text = std::fs::read_to_string(out.path().join("ephemeris.oem")).unwrap();
        assert!(text.contains(&format!("REF_FRAME = {frame}")), "{frame}");
        let (_, records) =
            apsis::formats::oem::parse_oem_segment(&text, &out.path().join("ephemeris.oem"))
                .unwrap();
        records
    };
    let (eme, gcrf) = (run("EME2000"), run("GCRF"));
    assert_eq!(eme.len(), gcrf.len());
    let mas = |a: &nalgebra::Vector3<f64>, b: &nalgebra::Vector3<f64>| {
        a.cross(b).norm().atan2(a.dot(b)).to_degrees() * 3.6e6
    };
    for (a, b) in eme.iter().zip(&gcrf) {
        assert_eq!(a.epoch, b.epoch);
        // Both printed to 1 mm of 7000 km: 1.4e-10.
        assert!((a.position_km.norm() / b.position_km.norm() - 1.0).abs() < 5e-10);
        let turned = mas(&a.position_km, &b.position_km);
        assert!(turned < 26.7 + 0.1, "{turned} mas");
    }
    let largest = eme
        .iter()
        .zip(&gcrf)
        .map(|(a, b)| mas(&a.position_km, &b.position_km))
        .fold(0.0, f64::max);
    assert!(largest > 10.0, "the bias is applied: {largest} mas");
}
