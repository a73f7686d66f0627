//! The issue 10 "must show" table: `apsis optimize` on at least eight problems nobody tuned
//! it for (`tests/fixtures/optimize/*.toml`, each header says what it varies), with status,
//! exit code, total finite-burn delta-V, the two-body two-impulse minimum, the Jacobi
//! lower bound, fuel, final mean orbit against the target, end-of-life margin and run time.
//!
//! The full table takes minutes in release (eight optimizations in the 70 x 70 field), so
//! it is `#[ignore]`d; run it with
//!
//! ```text
//! cargo test --release --test suite -- --ignored optimize_table:: --nocapture
//! ```
//!
//! Its checks: each case ends with the exit its header implies (1 naming the reserve for the
//! unaffordable target and the short fuel load, 0 for every other, with status `converged`);
//! every converged plan passes the independent verification on its target, lies above its
//! Jacobi bound and within 1 % plus the cosine loss of the two-body two-impulse minimum; and
//! the poor seed lands within 0.01 kg of the bundled problem's optimum. The near-circular cases need burns
//! at any eccentricity and the new mean-orbit measure (issue 10, items 1-2).

use std::path::{Path, PathBuf};
use std::time::Instant;

use apsis::optimize::{self, OptimizeReport};
use apsis::schema::problem::Problem;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(name)
}

/// The table's problems: (label, path).
const CASES: [(&str, &str); 11] = [
    ("bundled", "problems/fermi-2022-optimized.toml"),
    (
        "raise, other size and epoch",
        "tests/fixtures/optimize/raise-other-epoch.toml",
    ),
    (
        "other mass and fuel",
        "tests/fixtures/optimize/mass-fuel.toml",
    ),
    (
        "lowering from circular",
        "tests/fixtures/optimize/lower-from-circular.toml",
    ),
    (
        "start e < 1e-4",
        "tests/fixtures/optimize/near-circular-start.toml",
    ),
    ("binding band", "tests/fixtures/optimize/binding-band.toml"),
    (
        "unaffordable target",
        "tests/fixtures/optimize/unaffordable.toml",
    ),
    ("poor seed", "tests/fixtures/optimize/poor-seed.toml"),
    (
        "short of fuel",
        "tests/fixtures/optimize/short-of-fuel.toml",
    ),
    (
        "raise from e = 0.003, third epoch",
        "tests/fixtures/optimize/raise-e-0.003.toml",
    ),
    (
        "lowering from e = 0.003, fourth epoch",
        "tests/fixtures/optimize/lower-e-0.003.toml",
    ),
];

/// One row: the report, or the error and its exit code.
struct Row {
    label: &'static str,
    outcome: std::result::Result<OptimizeReport, (i32, String)>,
    seconds: f64,
}

fn run(label: &'static str, path: &str) -> Row {
    let dir = tempfile::tempdir().unwrap();
    let clock = Instant::now();
    let outcome = Problem::from_file(&fixture(path))
        .and_then(|p| optimize::run_optimize(&p, dir.path()))
        .map_err(|e| (apsis::cli::exit_code_for(&e), e.to_string()));
    Row {
        label,
        outcome,
        seconds: clock.elapsed().as_secs_f64(),
    }
}

fn markdown(rows: &[Row]) -> String {
    let mut s = String::from(
        "| problem | status | exit | dV (m/s) | two-body min (m/s) | bound (m/s) | fuel (kg) | bound (kg) | final mean orbit (km) | target (km) | EOL margin (kg) | time (s) |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        match &r.outcome {
            Ok(o) => {
                let e = &o.evaluation;
                s.push_str(&format!(
                    "| {} | {} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.3} x {:.3} | {:.3} x {:.3} | {} | {:.1} |\n",
                    r.label,
                    o.status,
                    o.exit_code,
                    e.total_delta_v_m_s,
                    o.lower_bound.impulsive_delta_v_m_s,
                    o.lower_bound.bound_delta_v_total_m_s,
                    e.total_fuel_kg,
                    o.lower_bound_fuel_kg,
                    e.final_orbit.perigee_alt_km,
                    e.final_orbit.apogee_alt_km,
                    o.target.perigee_alt_km,
                    o.target.apogee_alt_km,
                    e.eol.as_ref().map_or("--".into(), |x| format!("{:.3}", x.margin_kg)),
                    r.seconds
                ));
            }
            Err((code, msg)) => s.push_str(&format!(
                "| {} | error: {} | {code} | -- | -- | -- | -- | -- | -- | -- | -- | {:.1} |\n",
                r.label,
                msg.replace('|', "/"),
                r.seconds
            )),
        }
    }
    s
}

/// What is wrong with one row, against the exit its case's header implies: two cannot
/// keep the reserve (exit 1 naming it), every other one is a feasible campaign that must
/// converge (exit 0), pass the independent verification on its target, lie above its Jacobi
/// bound and within 1 % plus the cosine loss of the two-body two-impulse minimum.
fn row_failures(r: &Row) -> Vec<String> {
    let mut failures = Vec::new();
    let expected_exit = match r.label {
        "unaffordable target" | "short of fuel" => 1,
        _ => 0,
    };
    let o = match &r.outcome {
        Ok(o) => o,
        Err((code, msg)) => {
            failures.push(format!("{}: error exit {code}: {msg}", r.label));
            return failures;
        }
    };
    if o.exit_code != expected_exit {
        failures.push(format!(
            "{}: exit {} ({}), expected {expected_exit}",
            r.label, o.exit_code, o.statement
        ));
        return failures;
    }
    if r.label == "unaffordable target" && !o.statement.contains("reserve") {
        failures.push(format!(
            "unaffordable: exit 1 without the reserve: {}",
            o.statement
        ));
    }
    if expected_exit == 1 {
        return failures;
    }
    let e = &o.evaluation;
    let lb = &o.lower_bound;
    let tol = o.target.tolerance_km;
    let v = o.verification.as_ref();
    let checks = [
        (o.status == "converged", format!("status {}", o.status)),
        // The independent re-flight passed and lands on the target.
        (
            v.is_some_and(|v| v.passed && v.final_miss_km <= tol),
            format!(
                "verification {:?}",
                v.map(|v| (&v.failure, v.final_miss_km))
            ),
        ),
        // No plan beats its Jacobi bound.
        (
            e.total_delta_v_m_s >= lb.bound_delta_v_total_m_s,
            format!(
                "{} m/s below its bound {}",
                e.total_delta_v_m_s, lb.bound_delta_v_total_m_s
            ),
        ),
        // Nor is it far above the two-body two-impulse minimum: the finite arcs cost at
        // most the naive cosine loss, J2 and the field about 0.1 % (bundled: +0.10 %;
        // every converged row of the table +0.09 to +0.11 %, issue 24); 1 % of the
        // impulsive figure covers the field for any of these raises.
        (
            e.total_delta_v_m_s
                <= 1.01 * lb.impulsive_delta_v_m_s + lb.cosine_loss_upper_estimate_m_s,
            format!(
                "{} m/s against two-body {} + cosine loss {}",
                e.total_delta_v_m_s, lb.impulsive_delta_v_m_s, lb.cosine_loss_upper_estimate_m_s
            ),
        ),
    ];
    for (ok, why) in checks {
        if !ok {
            failures.push(format!("{}: {why}", r.label));
        }
    }
    failures
}

#[test]
#[ignore = "eight full-model optimizations (minutes); run with --ignored --nocapture"]
fn must_show_table() {
    let rows: Vec<Row> = CASES.iter().map(|(l, p)| run(l, p)).collect();
    println!("{}", markdown(&rows));
    let mut failures: Vec<String> = rows.iter().flat_map(row_failures).collect();
    let fuel = |label: &str| {
        rows.iter()
            .find(|r| r.label == label)
            .and_then(|r| r.outcome.as_ref().ok())
            .map(|o| o.evaluation.total_fuel_kg)
    };
    // The poor seed lands on the bundled optimum within the optimizer's own fuel
    // tolerance (a polished plan is kept at up to 0.01 kg more); 5e-4 kg is achieved.
    match (fuel("bundled"), fuel("poor seed")) {
        (Some(a), Some(b)) if (a - b).abs() <= 0.01 => {}
        (a, b) => failures.push(format!("poor seed {b:?} kg vs bundled {a:?} kg")),
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The table's two cheap rows (seconds each, so they run in the suite): the unaffordable
/// target (refused by the feasibility screen, exit 1 naming the reserve) and the lowering
/// from a circular orbit (converged, verified, above its bound, within 1 % of two-body).
#[test]
fn cheap_rows_of_the_table_meet_their_headers() {
    let rows: Vec<Row> = CASES
        .iter()
        .filter(|(l, _)| matches!(*l, "unaffordable target" | "lowering from circular"))
        .map(|(l, p)| run(l, p))
        .collect();
    assert_eq!(rows.len(), 2);
    println!("{}", markdown(&rows));
    let failures: Vec<String> = rows.iter().flat_map(row_failures).collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A problem whose reserve cannot be met (Fermi 33.5 kg short of fuel) ends in exit 1 with
/// a statement naming the reserve and the miss, and the baseline (hand design) reported
/// beside it, never exit 3 (issue 10, item 6). The feasibility screen refuses it in seconds.
#[test]
fn short_of_fuel_is_exit_1_naming_the_reserve() {
    // One start and no like-for-like re-run, to keep the test to one optimization.
    let mut problem =
        Problem::from_file(&fixture("tests/fixtures/optimize/short-of-fuel.toml")).unwrap();
    let mut cfg = problem.optimizer.clone().unwrap_or_default();
    cfg.multi_start_offsets_orbits = vec![0.0];
    cfg.compare_at_equal_orbit = false;
    problem.optimizer = Some(cfg);
    let dir = tempfile::tempdir().unwrap();
    let o = optimize::run_optimize(&problem, dir.path())
        .unwrap_or_else(|e| panic!("exit {}: {e}", apsis::cli::exit_code_for(&e)));
    assert_eq!(o.exit_code, 1, "{}", o.statement);
    assert_ne!(o.status, "converged");
    assert!(o.statement.contains("reserve"), "{}", o.statement);
    assert!(o.statement.contains("missed by"), "{}", o.statement);
    // The statement, the exit code and the report's violations agree.
    assert!(!o.evaluation.feasible());
    // The hand design (the template) is evaluated beside it and cannot keep the reserve
    // either: the fuel load is 33.5 kg short of it whatever the plan (fixture header), so its
    // margin lies well below the 9 kg.
    let hand = o
        .baseline
        .as_ref()
        .unwrap_or_else(|| panic!("{:?}", o.baseline_error));
    let margin = hand.margin_kg.expect("the hand design's margin");
    assert!(margin < 9.0 - 20.0, "hand design margin {margin} kg");
}

/// Every fixture parses and validates (fast): a typo in a fixture fails here, not after
/// minutes of optimization.
#[test]
fn fixtures_are_valid_problems() {
    for (label, path) in CASES {
        let p = Problem::from_file(&fixture(path)).unwrap_or_else(|e| panic!("{label}: {e}"));
        let cfg = p.optimizer.clone().unwrap_or_default();
        cfg.validate(path)
            .unwrap_or_else(|e| panic!("{label}: {e}"));
    }
}
