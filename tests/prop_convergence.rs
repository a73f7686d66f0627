//! Self-convergence of the full force model off the tuned case (issue 11).
//!
//! Three 3-day arcs that are not Appendix A, at epochs covered by the bundled EOP and CSSI
//! space-weather files, with the whole Table 1 model (EGM96 70x70, Sun and Moon, SRP with
//! the conical shadow, Jacchia-Roberts on CSSI indices):
//!
//! | arc | orbit | epoch (UTC) |
//! |---|---|---|
//! | `iss_420` | 420 km circular, 51.6 deg | 2023-03-15T00:00 |
//! | `sso_650` | 650 km circular, 97.99 deg sun-synchronous, 10:30 node | 2024-06-21T12:00 |
//! | `ecc_700` | a = R + 700 km, e = 0.01, 28 deg | 2025-01-10T06:00 |
//! | `leo_400` | 400 km, e = 0.001, 45 deg | 2024-10-10T00:00 |
//!
//! The physical law checked is that the numerical solution converges to the exact one as
//! the tolerance tightens: the tightest run (rel 1e-14, max step 30 s) stands for the
//! exact solution, and every looser setting must approach it monotonically. With the
//! shadow edges as integrator events the error is the integrator's own; without them it
//! stalls at the shadow kinks (issue 11: 0.1-0.7 m whatever the tolerance).
//!
//! The fast tests check the defaults (within 1 m of the tight run over 3 days) and the
//! monotone convergence to 1 cm on all three arcs. The whole table of the issue's
//! "must show" is `cargo test --release --test suite -- --ignored prop_convergence:: --nocapture`.

mod common;

use std::path::Path;

use apsis::propagate::PropagatorSettings;
use apsis::scenario::Scenario;
use apsis::schema::problem::Problem;
use apsis::time::parse_epoch;
use hifitime::Duration;
use nalgebra::Vector3;

/// One check arc.
struct Arc {
    name: &'static str,
    epoch: &'static str,
    sma_km: f64,
    ecc: f64,
    inc_deg: f64,
    raan_deg: f64,
    argp_deg: f64,
    ta_deg: f64,
}

const R_EARTH_KM: f64 = 6378.1363;

const ARCS: [Arc; 4] = [
    Arc {
        name: "iss_420",
        epoch: "2023-03-15T00:00:00",
        sma_km: R_EARTH_KM + 420.0,
        ecc: 0.0005,
        inc_deg: 51.6,
        raan_deg: 30.0,
        argp_deg: 90.0,
        ta_deg: 0.0,
    },
    Arc {
        name: "sso_650",
        epoch: "2024-06-21T12:00:00",
        sma_km: R_EARTH_KM + 650.0,
        ecc: 0.001,
        inc_deg: 97.99,
        // Sun right ascension ~90 deg at the solstice; a 10:30 descending node is
        // 22.5 deg west of it on the ascending side (22:30), which puts the orbit into
        // the Earth's shadow every revolution.
        raan_deg: 247.5,
        argp_deg: 0.0,
        ta_deg: 45.0,
    },
    Arc {
        name: "ecc_700",
        epoch: "2025-01-10T06:00:00",
        sma_km: R_EARTH_KM + 700.0,
        ecc: 0.01,
        inc_deg: 28.0,
        raan_deg: 160.0,
        argp_deg: 40.0,
        ta_deg: 200.0,
    },
    Arc {
        name: "leo_400",
        epoch: "2024-10-10T00:00:00",
        sma_km: R_EARTH_KM + 400.0,
        ecc: 0.001,
        inc_deg: 45.0,
        raan_deg: 100.0,
        argp_deg: 10.0,
        ta_deg: 30.0,
    },
];

/// Arc length, s (3 days).
const SPAN_S: f64 = 3.0 * 86_400.0;

/// The reference setting: the tightest the integrator holds without rounding taking over.
const TIGHT: (f64, f64, f64) = (1e-14, 1e-14, 30.0);

fn problem(arc: &Arc, shadow: bool) -> Problem {
    let text = format!(
        r#"{spacecraft}
[initial_state]
epoch = "{epoch}"
[initial_state.keplerian]
sma_km = {sma}
ecc = {ecc}
inc_deg = {inc}
raan_deg = {raan}
argp_deg = {argp}
ta_deg = {ta}

[force_model]
gravity = {{ degree = 70, order = 70 }}
third_bodies = ["Sun", "Moon"]
srp = {{ flux_w_m2 = 1370.052, shadow = {shadow} }}
drag = {{ model = "jacchia-roberts", space_weather = "cssi" }}
"#,
        spacecraft = common::FERMI_SPACECRAFT_TOML,
        epoch = arc.epoch,
        sma = arc.sma_km,
        ecc = arc.ecc,
        inc = arc.inc_deg,
        raan = arc.raan_deg,
        argp = arc.argp_deg,
        ta = arc.ta_deg,
    );
    Problem::from_str_with_path(&text, Path::new("convergence.toml")).expect("valid problem")
}

/// Final position after `SPAN_S` and the number of force evaluations.
fn run(arc: &Arc, shadow: bool, settings: PropagatorSettings) -> (Vector3<f64>, u64) {
    let start = parse_epoch(arc.epoch).unwrap();
    let end = start + Duration::from_seconds(SPAN_S);
    let mut sc = Scenario::new(problem(arc, shadow), end).expect("scenario builds");
    sc.settings = settings;
    let out = sc
        .propagator()
        .expect("propagator builds")
        .propagate(&sc.initial, end, &[], None)
        .expect("propagation runs");
    (out.final_state.position_km, out.stats.rhs_evaluations)
}

/// DOP853 throughout (coasts too) at the given tolerances and step limit.
fn settings(rel_tol: f64, abs_tol: f64, max_step_s: f64) -> PropagatorSettings {
    PropagatorSettings {
        rel_tol,
        abs_tol,
        max_step_s,
        coast_step_s: None,
        ..PropagatorSettings::default()
    }
}

/// DOP853 at its default tolerances and step limit, coasts included.
fn dop853_defaults() -> PropagatorSettings {
    PropagatorSettings {
        coast_step_s: None,
        ..PropagatorSettings::default()
    }
}

fn tight() -> PropagatorSettings {
    settings(TIGHT.0, TIGHT.1, TIGHT.2)
}

/// The defaults keep a 3-day full-model arc within 1 m of the tight run (issue 11 item 2).
/// The bound is that requirement, 59x the 4-17 mm achieved (issue 24); the next test holds
/// the same figure to a tenth of it (0.1 m, 6x), which is the regression check.
#[test]
fn defaults_within_one_metre_over_three_days_on_four_arcs() {
    const BOUND_M: f64 = 1.0;
    for arc in &ARCS {
        let (r_ref, _) = run(arc, true, tight());
        let (r, n) = run(arc, true, PropagatorSettings::default());
        let err_m = (r - r_ref).norm() * 1e3;
        eprintln!(
            "{}: defaults {err_m:.4} m from the tight run, {n} evaluations",
            arc.name
        );
        assert!(err_m < BOUND_M, "{}: defaults {err_m} m off", arc.name);
    }
}

/// The default Störmer-Cowell coasts (15 s) cost at most 40 % of the force evaluations of
/// DOP853 at its own defaults (measured 31 %), and stay within a tenth of the 1 m budget
/// of the previous test (measured 4-17 mm). The bound is set by the budget, not by the
/// measurement.
#[test]
fn stormer_cowell_coasts_cost_a_third_of_dop853_within_a_tenth_of_the_budget() {
    const BOUND_M: f64 = 0.1;
    const WORK_RATIO: f64 = 0.4;
    for arc in &ARCS {
        let (r_ref, _) = run(arc, true, tight());
        let (_, n_dop) = run(arc, true, dop853_defaults());
        let (r, n) = run(arc, true, PropagatorSettings::default());
        let err_m = (r - r_ref).norm() * 1e3;
        eprintln!(
            "{}: Störmer-Cowell coasts {err_m:.4} m from the tight run, {n} evaluations ({n_dop} for DOP853)",
            arc.name
        );
        assert!(err_m < BOUND_M, "{}: {err_m} m off", arc.name);
        assert!(
            (n as f64) < WORK_RATIO * n_dop as f64,
            "{}: {n} evaluations against {n_dop}",
            arc.name
        );
    }
}

/// With the shadow on, the error falls monotonically as the settings tighten and ends
/// within 1 cm of the tightest run (issue 11 item 1). The sequence first tightens the
/// tolerance at a 300 s step limit (where the tolerance sets the error), then the step
/// limit to 60 s. It starts at rel 1e-12: at rel 1e-11 and 300 s the 3-day error is not
/// controlled (0.4 m on `ecc_700`, 36 m on `iss_420`; the sweep table shows it), which is
/// why the defaults limit the step instead. Without the switching events the last setting stalls far above 1 cm on
/// at least one arc (issue 11: 0.1-0.7 m whatever the tolerance), which is what the
/// events buy.
#[test]
fn full_model_converges_monotonically_with_shadow() {
    const FINAL_BOUND_M: f64 = 0.01;
    const STALL_M: f64 = 0.1;
    let sequence = [
        settings(1e-12, 1e-12, 300.0),
        settings(1e-13, 1e-13, 300.0),
        settings(1e-13, 1e-13, 60.0),
    ];
    let mut worst_without_events_m: f64 = 0.0;
    for arc in &ARCS {
        let (r_ref, _) = run(arc, true, tight());
        let mut last = f64::INFINITY;
        for s in sequence {
            let (r, _) = run(arc, true, s);
            let err_m = (r - r_ref).norm() * 1e3;
            eprintln!(
                "{}: rel {:e}, {} s: {err_m:.5} m",
                arc.name, s.rel_tol, s.max_step_s
            );
            assert!(
                err_m < last,
                "{}: error {err_m} m at {s:?} is not below {last} m",
                arc.name
            );
            last = err_m;
        }
        assert!(
            last < FINAL_BOUND_M,
            "{}: {last} m at the last setting",
            arc.name
        );
        let no_events = PropagatorSettings {
            stop_at_switches: false,
            ..sequence[2]
        };
        let (r, _) = run(arc, true, no_events);
        let err_m = (r - r_ref).norm() * 1e3;
        eprintln!("{}: same without switching events: {err_m:.5} m", arc.name);
        worst_without_events_m = worst_without_events_m.max(err_m);
    }
    assert!(
        worst_without_events_m > STALL_M,
        "without switching events the worst arc is {worst_without_events_m} m off: \
         the check no longer shows what the events do"
    );
}

/// The table of the issue: per arc, tolerance against final-position error, with the
/// shadow on and off, with and without the switching events. Run with
/// `cargo test --release --test suite -- --ignored prop_convergence:: --nocapture`.
#[test]
#[ignore = "tolerance sweep, about a minute: run with --ignored --nocapture"]
fn tolerance_sweep_table() {
    let rows: Vec<(f64, f64, f64)> = vec![
        (1e-11, 1e-9, 300.0),
        (1e-12, 1e-12, 300.0),
        (1e-13, 1e-13, 300.0),
        (1e-11, 1e-11, 180.0),
        (1e-12, 1e-12, 180.0),
        (1e-13, 1e-13, 180.0),
        (1e-10, 1e-10, 120.0),
        (1e-11, 1e-11, 120.0),
        (1e-12, 1e-12, 120.0),
        (1e-10, 1e-10, 90.0),
        (1e-11, 1e-11, 90.0),
        (1e-12, 1e-12, 90.0),
        (1e-10, 1e-10, 60.0),
        (1e-12, 1e-12, 60.0),
        (1e-13, 1e-13, 60.0),
        (1e-14, 1e-14, 300.0),
    ];
    let d = PropagatorSettings::default();
    println!(
        "default: Störmer-Cowell coasts at {:?} s; DOP853 (burns, and coasts with coast_method = \"dop853\") rel {:e} abs {:e} max_step {} s",
        d.coast_step_s, d.rel_tol, d.abs_tol, d.max_step_s
    );
    for arc in &ARCS {
        println!("\n### {} ({}, 3 days)\n", arc.name, arc.epoch);
        println!("| integrator | rel_tol | abs_tol | step s | shadow, events: err m (evals) | shadow, no events: err m | no shadow: err m |");
        println!("|---|---|---|---|---|---|---|");
        let (ref_on, _) = run(arc, true, tight());
        let (ref_off, _) = run(arc, false, tight());
        let mut all: Vec<(&str, PropagatorSettings)> = rows
            .iter()
            .map(|&(rel, abs, h)| ("DOP853", settings(rel, abs, h)))
            .collect();
        all.push(("DOP853 (its defaults)", dop853_defaults()));
        for h in [10.0, 15.0, 20.0, 30.0] {
            let s = PropagatorSettings {
                coast_step_s: Some(h),
                ..PropagatorSettings::default()
            };
            let name = if s.coast_step_s == d.coast_step_s {
                "Störmer-Cowell (default)"
            } else {
                "Störmer-Cowell"
            };
            all.push((name, s));
        }
        for (name, s) in all {
            let (on, n) = run(arc, true, s);
            let no_events = PropagatorSettings {
                stop_at_switches: false,
                ..s
            };
            let (on_ne, _) = run(arc, true, no_events);
            let (off, _) = run(arc, false, s);
            let step = s.coast_step_s.unwrap_or(s.max_step_s);
            println!(
                "| {name} | {:e} | {:e} | {step} | {:.4} ({n}) | {:.4} | {:.4} |",
                s.rel_tol,
                s.abs_tol,
                (on - ref_on).norm() * 1e3,
                (on_ne - ref_on).norm() * 1e3,
                (off - ref_off).norm() * 1e3,
            );
        }
    }
}
