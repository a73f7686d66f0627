//! OPM maneuvers flown by `apsis propagate` (issue 25 item 1:
//! `initial_state.opm_maneuvers = "execute"`), checked in two-body against vis-viva
//! and the rocket equation, and refused by the commands that design their own burns.

use std::path::Path;

use apsis::commands::propagate::run_propagate;
use apsis::constants::MU_EARTH_KM3S2;
use apsis::formats::opm::{ManeuverFrame, Opm, OpmManeuver};
use apsis::schema::problem::Problem;
use apsis::SpacecraftState;
use hifitime::{Duration, Epoch};
use nalgebra::Vector3;

const MASS_KG: f64 = 4356.0;

fn initial() -> SpacecraftState {
    SpacecraftState {
        epoch: Epoch::from_gregorian_utc(2022, 8, 7, 4, 36, 9, 0),
        position_km: Vector3::new(-1368.95, -6097.89, 2910.01),
        velocity_kms: Vector3::new(7.46047, -1.35143, 0.685633),
        mass_kg: MASS_KG,
    }
}

/// A two-body propagate problem (two hours) on an OPM with `maneuvers`.
fn problem(dir: &Path, maneuvers: &[OpmManeuver], mode: Option<&str>) -> Problem {
    let mut opm = Opm::from_state("FERMI", "2008-029A", &initial());
    opm.maneuvers = maneuvers.to_vec();
    let opm_path = dir.join("od.opm");
    opm.write(&opm_path).unwrap();
    let text = format!(
        "name = \"opm-maneuvers\"\n\
         [spacecraft]\ntotal_mass_kg = {MASS_KG}\ncd = 2.1\ndrag_area_m2 = 14.18\ncr = 0.75\nsrp_area_m2 = 14.18\n\
         [initial_state]\nopm = \"{}\"\n{}\
         [force_model]\ngravity = {{ degree = 0, order = 0 }}\n\
         [propagate]\nduration_s = 7200.0\noutput_step_s = 600.0\n",
        opm_path.display(),
        mode.map(|m| format!("opm_maneuvers = \"{m}\"\n")).unwrap_or_default()
    );
    let path = dir.join("p.toml");
    std::fs::write(&path, &text).unwrap();
    Problem::from_file(&path).unwrap()
}

fn sma_km(s: &SpacecraftState) -> f64 {
    let r = s.position_km.norm();
    let v2 = s.velocity_kms.norm_squared();
    1.0 / (2.0 / r - v2 / MU_EARTH_KM3S2)
}

/// A 10 m/s posigrade maneuver (TNW +T) 30 minutes in, spending 5 kg.
fn raise(duration_s: f64) -> OpmManeuver {
    OpmManeuver {
        epoch_ignition: initial().epoch + Duration::from_seconds(1800.0),
        duration_s,
        delta_mass_kg: -5.0,
        ref_frame: ManeuverFrame::Tnw,
        dv_kms: Vector3::new(0.010, 0.0, 0.0),
    }
}

/// The state 30 minutes in without the maneuver (the maneuvers ignored).
fn pre_maneuver_state(dir: &Path) -> SpacecraftState {
    let p = problem(dir, &[raise(0.0)], Some("ignore"));
    let r = run_propagate(&p, &dir.join("ignored")).unwrap();
    // Samples every 600 s: the ephemeris CSV holds the state at 1800 s.
    let csv = std::fs::read_to_string(dir.join("ignored/ephemeris.csv")).unwrap();
    let row: Vec<f64> = csv
        .lines()
        .filter(|l| !l.starts_with('#'))
        .nth(4) // header, 0, 600, 1200, 1800 s
        .unwrap()
        .split(',')
        .skip(1)
        .take(6)
        .map(|x| x.parse().unwrap())
        .collect();
    assert!(r.maneuvers.is_empty(), "ignored maneuvers are not flown");
    SpacecraftState {
        epoch: initial().epoch + Duration::from_seconds(1800.0),
        position_km: Vector3::new(row[0], row[1], row[2]),
        velocity_kms: Vector3::new(row[3], row[4], row[5]),
        mass_kg: MASS_KG,
    }
}

/// Impulsive: the final osculating SMA is vis-viva's for the pre-maneuver state with
/// 10 m/s added along the velocity (two-body keeps it); tolerance 1 m, against the
/// ephemeris CSV's 1e-6 km printing of the pre-maneuver state and the integrator's
/// 1e-9-level energy drift. The mass drops by the OPM's 5 kg exactly.
#[test]
fn an_impulsive_opm_maneuver_follows_vis_viva() {
    let dir = tempfile::tempdir().unwrap();
    let pre = pre_maneuver_state(dir.path());
    let mut post = pre;
    post.velocity_kms += pre.velocity_kms.normalize() * 0.010;
    let expected_sma = sma_km(&post);
    let p = problem(dir.path(), &[raise(0.0)], Some("execute"));
    let r = run_propagate(&p, &dir.path().join("run")).unwrap();
    assert_eq!(r.maneuvers.len(), 1);
    let f = &r.final_;
    let final_state = SpacecraftState {
        epoch: initial().epoch,
        position_km: Vector3::from(f.position_km),
        velocity_kms: Vector3::from(f.velocity_kms),
        mass_kg: 0.0,
    };
    let got = sma_km(&final_state);
    assert!(
        (got - expected_sma).abs() < 1e-3,
        "SMA {got} km, vis-viva {expected_sma} km"
    );
    // The raise is worth about 2 a^2 v dv / mu = 18.6 km: the check sees it.
    assert!((expected_sma - sma_km(&pre)) > 15.0);
    assert!((r.maneuvers[0].mass_after_kg - (MASS_KG - 5.0)).abs() < 1e-12);
}

/// Finite (120 s): the integrated acceleration is the OPM's 10 m/s (the rocket equation
/// chose the thrust for it; the integrator's 1e-12 relative tolerance leaves 1e-9 m/s),
/// the mass after is the OPM's to 1e-9 kg, and the SMA raise is the impulsive one's to
/// 1e-3: a 120 s arc of a 95 min orbit (0.13 rad) changes a tangential burn's effect by
/// about (n T)^2 / 24 = 7e-4.
#[test]
fn a_finite_opm_maneuver_delivers_its_delta_v_and_mass() {
    let dir = tempfile::tempdir().unwrap();
    let pre = pre_maneuver_state(dir.path());
    let mut post = pre;
    post.velocity_kms += pre.velocity_kms.normalize() * 0.010;
    let impulsive_raise_km = sma_km(&post) - sma_km(&pre);
    let p = problem(dir.path(), &[raise(120.0)], Some("execute"));
    let r = run_propagate(&p, &dir.path().join("run")).unwrap();
    let m = &r.maneuvers[0];
    assert!(
        (m.executed_delta_v_m_s - 10.0).abs() < 1e-6,
        "{} m/s",
        m.executed_delta_v_m_s
    );
    assert!((m.mass_after_kg - (MASS_KG - 5.0)).abs() < 1e-9);
    let f = &r.final_;
    let final_state = SpacecraftState {
        epoch: initial().epoch,
        position_km: Vector3::from(f.position_km),
        velocity_kms: Vector3::from(f.velocity_kms),
        mass_kg: 0.0,
    };
    let raise_km = sma_km(&final_state) - sma_km(&pre);
    assert!(
        (raise_km / impulsive_raise_km - 1.0).abs() < 1e-3,
        "finite {raise_km} km, impulsive {impulsive_raise_km} km"
    );
    assert!((f.mass_kg - (MASS_KG - 5.0)).abs() < 1e-9);
}

#[test]
fn opm_maneuvers_need_a_decision_and_design_commands_refuse_them() {
    let dir = tempfile::tempdir().unwrap();
    let mut opm = Opm::from_state("FERMI", "2008-029A", &initial());
    opm.maneuvers = vec![raise(0.0)];
    let opm_path = dir.path().join("od.opm");
    opm.write(&opm_path).unwrap();
    // No decision: refused, naming the key to set.
    let text = format!(
        "name = \"x\"\n[spacecraft]\ntotal_mass_kg = {MASS_KG}\ncd = 2.1\ndrag_area_m2 = 14.18\ncr = 0.75\nsrp_area_m2 = 14.18\n\
         [initial_state]\nopm = \"{}\"\n[force_model]\ngravity = {{ degree = 0, order = 0 }}\n\
         [propagate]\nduration_s = 600.0\n",
        opm_path.display()
    );
    let path = dir.path().join("p.toml");
    std::fs::write(&path, &text).unwrap();
    let err = Problem::from_file(&path).unwrap_err().to_string();
    assert!(err.contains("opm_maneuvers"), "{err}");
    // A wrong value names itself.
    std::fs::write(
        &path,
        text.replace("[force_model]", "opm_maneuvers = \"fly\"\n[force_model]"),
    )
    .unwrap();
    let err = Problem::from_file(&path).unwrap_err().to_string();
    assert!(
        err.contains("initial_state.opm_maneuvers")
            && err.contains("fly")
            && err.contains("execute"),
        "{err}"
    );
    // "execute" loads, and every command but propagate refuses it.
    let p = problem(dir.path(), &[raise(0.0)], Some("execute"));
    let err = p.refuse_opm_maneuvers().unwrap_err().to_string();
    assert!(err.contains("ignore"), "{err}");
    // `apsis check` says so: the file runs propagate only.
    let checked = apsis::commands::check::check_file(&p.source_path).unwrap();
    assert_eq!(checked.runs, vec!["propagate".to_string()]);
    let p = problem(dir.path(), &[raise(0.0)], Some("ignore"));
    assert!(p.refuse_opm_maneuvers().is_ok());
    // A maneuver after the propagation end is refused, naming the maneuver.
    let mut late = raise(0.0);
    late.epoch_ignition = initial().epoch + Duration::from_seconds(9000.0);
    let p = problem(dir.path(), &[late], Some("execute"));
    let err = run_propagate(&p, &dir.path().join("late"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("maneuver 1"), "{err}");
}
