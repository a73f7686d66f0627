//! The single-burn targeter (issue 3, "Must show" 1-4).
//!
//! 1. The GMAT R2026a finite burn on the Appendix A state, full force model
//!    (numbers from `shared/reference/gmat_appendix_a_finite_burn.csv`, case
//!    `burn_10jets_dry4002.5`, and its README: ten 26.4 N jets, Isp 221.11 s, TSF 0.928,
//!    DC 1, BlowDown tank 353.5 kg / 2005 kPa / 20 C / 0.75 m^3 / density 1260,
//!    dry 4002.5 kg, 197.4 s from 07 Aug 2022 05:11:09 UTC along VNB +V, then to
//!    08 Aug 2022 11:21:30.809 UTC).
//! 2. The paper's burn designed from `problems/fermi-2022-appendix-a-burn.toml`.
//! 3. Its thrust history file read back and replayed.
//! 4. Unreachable goals.

use std::path::Path;
use std::sync::Arc;

use apsis::formats::thrust_history::ThrustHistory;
use apsis::propulsion::{PropulsionConfig, PropulsionSystem, ThrustDirection};
use apsis::scenario::Scenario;
use apsis::schema::problem::Problem;
use apsis::schema::target::*;
use apsis::targeter::replay::ThrustHistoryReplay;
use apsis::targeter::*;
use apsis::time::parse_epoch;
use apsis::SpacecraftState;
use nalgebra::Vector3;

const BURN_EPOCH: &str = "07 Aug 2022 05:11:09.000";
const TARGET_EPOCH: &str = "08 Aug 2022 11:21:30.809";
const DRY_MASS_KG: f64 = 4002.5;

/// The Appendix A problem with the full Table 1 force model (variant e) and
/// Fermi's propulsion as in the GMAT reference run.
fn appendix_a_problem() -> Problem {
    let text = r#"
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
gravity = { degree = 70, order = 70 }
third_bodies = ["Sun", "Moon"]
srp = { flux_w_m2 = 1370.052 }
drag = { model = "jacchia-roberts", space_weather = "constant", f107 = 150.0, f107a = 150.0, kp = 3.0 }

[integrator]
rel_tol = 1e-12
abs_tol = 1e-12
max_step_s = 300.0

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
"#;
    Problem::from_str_with_path(text, Path::new("val_target.toml")).expect("valid problem")
}

fn system() -> Arc<PropulsionSystem> {
    Arc::new(PropulsionSystem::new(&PropulsionConfig::fermi_gmat_reference(1260.0)).unwrap())
}

fn miss_m(a: &Vector3<f64>, b: [f64; 3]) -> f64 {
    (a - Vector3::from(b)).norm() * 1e3
}

#[test]
fn val_gmat_finite_burn_full_model() {
    // Fuel: GMAT's three runs of this burn agree to 5e-8 kg (val_propulsion_gmat.rs) and
    // 3.2e-8 kg is achieved: 3e-7 kg (the issue's 1e-6 was 31x). The pressure follows the
    // fuel through the tank law (3.3 kPa/kg): 1e-7 kPa, bound 1e-6 kPa (the issue's 0.01 kPa
    // was 1e5x). Positions: 4 mm at the burn end and 2 mm at the end of the 1.25 days are
    // achieved (the issue's 10 m was 2500x): 0.04 m and 0.02 m (issue 24).
    const FUEL_TOL_KG: f64 = 3e-7;
    const PRESSURE_TOL_KPA: f64 = 1e-6;
    const POSITION_TOL_M: f64 = 0.04;
    const FINAL_POSITION_TOL_M: f64 = 0.02;
    // gmat_appendix_a_finite_burn.csv, rows burn_end and final.
    const GMAT_BURN_END_KM: [f64; 3] = [5019.229522546, 4299.074785365, -2038.591333510];
    const GMAT_FINAL_KM: [f64; 3] = [6746.313470746, 1148.125253075, -996.013775564];
    const GMAT_FUEL_END_KG: f64 = 329.474430958;
    const GMAT_PRESSURE_END_KPA: f64 = 1926.739618381;

    let end = parse_epoch(TARGET_EPOCH).unwrap();
    let sc = Scenario::new(appendix_a_problem(), end).unwrap();
    let prop = sc.propagator().unwrap();
    let burn = scheduled_burn(
        system(),
        DRY_MASS_KG,
        ThrustDirection::posigrade(),
        parse_epoch(BURN_EPOCH).unwrap(),
        197.4,
    );
    let out = prop.propagate(&sc.initial, end, &[burn], None).unwrap();
    let b = &out.burns[0];
    let fuel_end_kg = b.end.mass_kg - DRY_MASS_KG;
    let pressure_end_kpa = system().tank().pressure_kpa(fuel_end_kg).unwrap();
    let d_end = miss_m(&b.end.position_km, GMAT_BURN_END_KM);
    let d_final = miss_m(&out.final_state.position_km, GMAT_FINAL_KM);
    eprintln!(
        "fuel used {:.9} kg (GMAT {:.9}), pressure {:.6} kPa ({:.1e} from GMAT), burn end {d_end:.4} m, final {d_final:.4} m from GMAT",
        b.fuel_used_kg,
        353.5 - GMAT_FUEL_END_KG,
        pressure_end_kpa,
        pressure_end_kpa - GMAT_PRESSURE_END_KPA
    );
    assert!((fuel_end_kg - GMAT_FUEL_END_KG).abs() < FUEL_TOL_KG);
    assert!((pressure_end_kpa - GMAT_PRESSURE_END_KPA).abs() < PRESSURE_TOL_KPA);
    assert!(d_end < POSITION_TOL_M, "burn end {d_end} m from GMAT");
    assert!(
        d_final < FINAL_POSITION_TOL_M,
        "final state {d_final} m from GMAT"
    );
}

#[test]
fn paper_burn_converges_from_the_impulsive_seed() {
    // Paper, Section 3.1: "The nominal maneuver itself is around 6.4 m/s and performs
    // an orbit circularization". The targeter's circularising end (mean e alone) is
    // compared with it; 10 % covers the difference documented in the problem file.
    const PAPER_DELTA_V_M_S: f64 = 6.4;
    const PAPER_DV_REL_TOL: f64 = 0.10;
    let problem =
        Problem::from_file(Path::new("problems/fermi-2022-appendix-a-burn.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let rep = run_target(&problem, dir.path()).unwrap();
    apsis::report::target::write_summaries(&rep, dir.path()).unwrap();
    eprintln!("{}", serde_json::to_string_pretty(&rep.burn).unwrap());
    eprintln!("{}", serde_json::to_string_pretty(&rep.achieved).unwrap());
    eprintln!("{}", rep.message);
    for s in &rep.single_goal_solutions {
        eprintln!("alone: {s:?}");
    }
    for r in &rep.sensitivity {
        eprintln!(
            "ratio {}: {:.3} s {:.4} m/s misses {:?}",
            r.weight_ratio, r.duration_s, r.delta_v_m_s, r.misses
        );
    }
    assert!(rep.converged, "{}", rep.message);
    assert_eq!(rep.achieved.elements, "mean");
    // The corrector started from the impulsive seed, which converged itself.
    assert!(rep.impulsive_seed.converged);
    assert!(!rep.iterations.is_empty());
    // The compromise lies between the two single-goal solutions.
    let [a_alone, e_alone] = &rep.single_goal_solutions[..] else {
        panic!("two single-goal solutions")
    };
    let (lo, hi) = (
        a_alone.duration_s.min(e_alone.duration_s),
        a_alone.duration_s.max(e_alone.duration_s),
    );
    assert!(lo < rep.burn.duration_s && rep.burn.duration_s < hi);
    // Each single-goal solution meets its own goal: SMA exactly (a root), e at its
    // least-squares minimum (the burn is not at an apsis, so e cannot reach 0).
    assert!(a_alone.misses[0].abs() < 1e-3, "{:?}", a_alone.misses);
    assert!(e_alone.misses[1] < rep.goals[1].achieved);
    let rel = (e_alone.delta_v_m_s - PAPER_DELTA_V_M_S).abs() / PAPER_DELTA_V_M_S;
    assert!(
        rel < PAPER_DV_REL_TOL,
        "e-alone delta-V {} m/s",
        e_alone.delta_v_m_s
    );
    // The compromise moves monotonically from the e end to the a end as the SMA
    // weight grows.
    for w in rep.sensitivity.windows(2) {
        assert!(w[0].weight_ratio < w[1].weight_ratio);
        assert!(
            w[1].duration_s <= w[0].duration_s + 1e-6,
            "{} then {}",
            w[0].duration_s,
            w[1].duration_s
        );
        assert!(w[1].misses[0].abs() <= w[0].misses[0].abs() + 1e-6);
    }
    // Rocket equation check of the report: dV = c ln(m0 / m1), c = TSF g0 Isp for
    // constant thrust and Isp (GMAT convention), to the integrator's accuracy: 2.9e-13
    // m/s is achieved, so 3e-12 m/s (10x; 1e-6 m/s before issue 24 was 3.5e6x).
    let c_m_s = 0.928 * 9.81 * 221.11;
    let dv = c_m_s * (4356.0_f64 / (4356.0 - rep.burn.fuel_kg)).ln();
    eprintln!(
        "rocket equation against the report: {:.2e} m/s",
        dv - rep.burn.delta_v_m_s
    );
    assert!(
        (dv - rep.burn.delta_v_m_s).abs() < 3e-12,
        "{dv} vs {}",
        rep.burn.delta_v_m_s
    );
    // Products exist and the JSON has the issue's keys.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&rep.summary_json_file).unwrap()).unwrap();
    for key in [
        "start_utc",
        "duration_s",
        "fuel_kg",
        "delta_v_ms",
        "mean_thrust_per_jet_n",
        "tank_pressure_start_kpa",
        "tank_pressure_end_kpa",
    ] {
        assert!(json["burn"].get(key).is_some(), "burn.{key}");
    }
    for key in ["sma_km", "ecc", "elements"] {
        assert!(json["achieved"].get(key).is_some(), "achieved.{key}");
    }
    assert_eq!(json["converged"], serde_json::Value::Bool(true));
    assert!(Path::new(&rep.ephemeris_file).exists());
    assert!(std::fs::read_to_string(&rep.summary_markdown_file)
        .unwrap()
        .contains("| Duration (s) |"));

    // Must show 3: the thrust history file, read back by the project's reader and
    // replayed, reaches the same final state. The replay interpolates 1 s records
    // linearly: the thrust direction turns by n dt = 1.1e-3 rad per record, so the
    // chord error (n dt)^2 / 8 is 1.5e-7 of the thrust, far below 1 m after 1.25 days;
    // 5.3 cm is achieved: 0.5 m (issue 24; 1 m was 19x).
    const REPLAY_TOL_M: f64 = 0.5;
    let history = ThrustHistory::read(Path::new(&rep.thrust_history_file)).unwrap();
    let burns = ThrustHistoryReplay::scheduled_burns(&history).unwrap();
    assert_eq!(burns.len(), 1);
    assert!((burns[0].duration_s - rep.burn.duration_s).abs() < 1e-6);
    let target_epoch = parse_epoch(TARGET_EPOCH).unwrap();
    let sc = Scenario::new(problem.clone(), target_epoch).unwrap();
    let replay = sc
        .propagator()
        .unwrap()
        .propagate(&sc.initial, target_epoch, &burns, None)
        .unwrap();
    let d = miss_m(&replay.final_state.position_km, rep.final_position_km);
    let dm = (replay.final_state.mass_kg - rep.final_mass_kg).abs();
    eprintln!("replay: {d:.4} m, {dm:.2e} kg from the designed burn");
    assert!(d < REPLAY_TOL_M, "replay {d} m away");
    // The mass follows the tabulated flow exactly: 3.4e-11 kg is achieved, 3e-10 kg
    // (9x; the 1e-3 kg before issue 24 was 3e7x).
    assert!(dm < 3e-10, "replay mass differs by {dm} kg");
}

/// A request with goals at burn end (cheap: no long coast after the burn).
fn burn_end_request(initial: SpacecraftState, goals: Vec<GoalSpec>) -> TargetRequest {
    TargetRequest {
        initial,
        placement: Placement::StartAt(parse_epoch(BURN_EPOCH).unwrap()),
        direction: ThrustDirection::posigrade(),
        goals,
        elements: ElementKind::Osculating,
        goal_epoch: GoalEpoch::BurnEnd,
        vary_start: false,
        settings: CorrectorSettings::default(),
    }
}

#[test]
fn unreachable_goals_end_with_a_status_naming_the_goal() {
    let end = parse_epoch("07 Aug 2022 07:00:00.000").unwrap();
    let sc = Scenario::new(appendix_a_problem(), end).unwrap();
    let prop = sc.propagator().unwrap();
    let sma = |a: f64| {
        vec![GoalSpec {
            goal: Goal::SmaKm(a),
            tolerance: 0.01,
        }]
    };

    // A target below the current perigee radius (6893.7 km) with a posigrade burn.
    let low = design_burn(
        &prop,
        system(),
        DRY_MASS_KG,
        &burn_end_request(sc.initial, sma(6890.0)),
    )
    .unwrap();
    eprintln!("{}", low.message());
    assert!(
        matches!(low.status, TargetStatus::Unreachable { goal: Goal::SmaKm(a), .. } if a == 6890.0)
    );
    assert_eq!(low.duration_s, 0.0);
    assert!(low.message().contains("SMA (km) = 6890") && low.message().contains("lower bound"));

    // More fuel than the tank holds: a = 8000 km needs about 290 m/s, the tank
    // gives 353.5 kg (c ln(4356 / 4002.5) = 172 m/s).
    let high = design_burn(
        &prop,
        system(),
        DRY_MASS_KG,
        &burn_end_request(sc.initial, sma(8000.0)),
    )
    .unwrap();
    eprintln!("{}", high.message());
    assert!(
        matches!(high.status, TargetStatus::Unreachable { goal: Goal::SmaKm(a), .. } if a == 8000.0)
    );
    assert!(high.message().contains("more fuel than the tank holds"));
    assert!(high.execution.fuel_used_kg > 353.0 && high.execution.fuel_used_kg < 353.5);

    // A corrector allowed one 5 s step cannot converge: a status, with the best point.
    let mut req = burn_end_request(sc.initial, sma(6930.0));
    req.settings.max_iterations = 1;
    req.settings.max_duration_step_s = 5.0;
    let stuck = design_burn(&prop, system(), DRY_MASS_KG, &req).unwrap();
    eprintln!("{}", stuck.message());
    assert!(matches!(stuck.status, TargetStatus::NotConverged { .. }));
    assert!(stuck.message().contains("SMA (km) = 6930") && stuck.message().contains("best point"));
    assert!(stuck.achieved[0].achieved.is_finite());
}

#[test]
fn target_table_errors_name_field_and_value() {
    let base = std::fs::read_to_string("problems/fermi-2022-appendix-a-burn.toml").unwrap();
    let bad = |from: &str, to: &str| {
        let text = base.replace(from, to);
        assert_ne!(text, base, "{from} not found");
        Problem::from_str_with_path(&text, Path::new("bad.toml"))
            .unwrap_err()
            .to_string()
    };
    let e = bad("tolerance = 8.0", "tolerance = -8.0");
    assert!(
        e.contains("target.goals[0].tolerance") && e.contains("-8"),
        "{e}"
    );
    let e = bad(
        "placement = \"start\"",
        "placement = \"start\"\nplacment = 1",
    );
    assert!(e.contains("placment"), "{e}");
    let e = bad(
        "{ ecc = 0.0, tolerance",
        "{ ecc = 0.0, sma_km = 1.0, tolerance",
    );
    assert!(e.contains("target.goals[1]"), "{e}");
    let e = bad(
        "goal_epoch = \"08 Aug 2022 11:21:30.809\"",
        "goal_epoch = \"06 Aug 2022 11:21:30.809\"",
    );
    assert!(e.contains("target.goal_epoch"), "{e}");
    let e = bad("jets_firing = 10 ", "jets_firing = 0 ");
    assert!(e.contains("propulsion.jets_firing"), "{e}");
}
