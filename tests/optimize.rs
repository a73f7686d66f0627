//! Tests of the campaign optimizer (`apsis::optimize`, issue 5) on the paper's Table 2
//! problem: the same start (506 x 526 km mean), target (563 x 563 km), burn types and
//! calibration limits, with the full Table 1 force model (EGM96 70x70, Sun, Moon, SRP,
//! Jacchia-Roberts with CSSI space weather). The Table 2 campaign lasts about five hours
//! (burns at consecutive apsides), so each full-model optimization takes a few seconds and
//! no reduced model is needed.
//!
//! References used:
//! - the hand design: `apsis evaluate` of `problems/fermi-2022-table2.toml` (burn-by-burn
//!   targeting, the campaign module), re-run here;
//! - the impulsive two-impulse apsidal minimum from vis-viva (closed form, written out in
//!   this file), and the paper's Table 2 total finite-burn delta-V, 25.81 m/s
//!   (0.580 + 1.131 + 3.800 + 10.155 + 10.142, paper Table 2).

mod common;

use std::path::{Path, PathBuf};

use apsis::optimize::{self, output, seed};
use apsis::schema::problem::Problem;
use apsis::scp::ScpStatus;

fn problem_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(name)
}

fn table2_optimized() -> Problem {
    Problem::from_file(&problem_path("fermi-2022-optimized.toml"))
        .expect("the optimized Table 2 problem parses")
}

/// Must-show 1 to 3 on the Table 2 problem, run as the README runs it: through the
/// `apsis optimize` binary, whose exit code, JSON document and files are checked too
/// (one full-model run serves both, to keep the test time down; issue 13 item 1).
#[test]
fn table2_optimum_beats_hand_design_meets_bound_and_reverifies_from_files() {
    let tmp = tempfile::tempdir().unwrap();
    let problem = table2_optimized();
    let path = problem_path("fermi-2022-optimized.toml");
    let out = common::apsis(
        tmp.path(),
        &[
            "optimize",
            path.to_str().unwrap(),
            "--format",
            "json",
            "-o",
            "out",
            "-q",
        ],
    );
    assert_eq!(out.status.code(), Some(0), "{}", common::stderr(&out));
    let doc: serde_json::Value = serde_json::from_str(&common::stdout(&out))
        .unwrap_or_else(|e| panic!("stdout is not JSON ({e}): {}", common::stdout(&out)));
    // The product surface: the iteration log's columns and the plan's five burns.
    let it = doc["iterations"].as_array().expect("iteration log");
    assert!(!it.is_empty());
    for key in [
        "fuel_kg",
        "max_violation",
        "trust_radius",
        "accepted",
        "solver_status",
    ] {
        assert!(!it[0][key].is_null(), "iterations[0].{key} missing");
    }
    assert_eq!(doc["burns"].as_array().map(|b| b.len()), Some(5));
    let r: optimize::report::OptimizeReport =
        serde_json::from_value(doc).expect("stdout is the optimize report");
    let dir = tmp.path().join("out");
    let dir = dir.as_path();
    assert_eq!(r.status, "converged", "{}", r.statement);
    let fuel = r.evaluation.total_fuel_kg;

    // 1a. Against the hand design as `apsis evaluate` re-simulates it. The hand design
    // ends short of the target (its circularising burn 5 puts the far side at 563 km
    // but leaves the burn point below it: its status says `goals not met`, issue 23
    // item 4); like for like is the optimizer run to the hand design's own final
    // orbit, which must need no more fuel. (The raw fuel of the two plans is not
    // compared: they end at different orbits. Before the hand design aimed at its
    // goals, it overshot the target's semi-major axis by 30 m and the raw comparison
    // favoured the optimizer for that reason.)
    let base = r.baseline.as_ref().expect("Table 2 is a hand design");
    let equal = base
        .optimized_fuel_at_equal_orbit_kg
        .expect("like-for-like run");
    assert_eq!(base.equal_orbit_status.as_deref(), Some("converged"));
    assert!(
        equal <= base.total_fuel_kg,
        "optimized {equal} kg > hand {} kg at the same final orbit",
        base.total_fuel_kg
    );
    // Reaching the exact target costs the hand design's shortfall in semi-major axis at
    // about 1.1 kg/km (vis-viva, 0.55 m/s per km through the rocket equation); the
    // optimized plan must not cost more than the hand design plus that.
    let shortfall_km = 563.0 - 0.5 * (base.final_perigee_alt_km + base.final_apogee_alt_km);
    /// d(fuel)/d(a) near 563 km: m dv/da / c = 4356 * 0.55e-3 km^-1 * (m/s) / 2169 m/s.
    const KG_PER_KM: f64 = 1.1;
    assert!(
        fuel <= base.total_fuel_kg + KG_PER_KM * shortfall_km,
        "{fuel} vs hand {} + {shortfall_km} km",
        base.total_fuel_kg
    );

    // 1b. The two-body two-impulse figure between the measured start orbit and the target,
    // checked on a second code path: fly the bound's two impulses on Keplerian orbits
    // (elements to Cartesian and back, `apsis::elements::kepler`). The first, at the start
    // perigee, must put the apogee at 563 km; the second, there, must circularise.
    let re = 6378.1363;
    let s0 = r.lower_bound.start;
    assert!(
        (s0.perigee_alt_km - 506.0).abs() < 0.5 && (s0.apogee_alt_km - 526.0).abs() < 0.5,
        "measured start {s0:?} is not the problem's 506 x 526 km orbit"
    );
    {
        use apsis::elements::kepler::KeplerianElements;
        const MU: f64 = 398_600.441_5;
        let (rp, ra, r2) = (re + s0.perigee_alt_km, re + s0.apogee_alt_km, re + 563.0);
        let first = r.lower_bound.transfers[0].first_m_s * 1e-3;
        let second = r.lower_bound.transfers[0].second_m_s * 1e-3;
        let start = KeplerianElements {
            sma_km: 0.5 * (rp + ra),
            ecc: (ra - rp) / (ra + rp),
            inc_rad: 0.45,
            raan_rad: 1.0,
            argp_rad: 0.3,
            ta_rad: 0.0,
        };
        let (x, v) = start.to_cartesian(MU).unwrap();
        let v1 = v * (1.0 + first / v.norm());
        let t = KeplerianElements::from_cartesian(&x, &v1, MU).unwrap();
        assert!((t.apoapsis_radius_km() - r2).abs() < 1e-3, "{t:?}");
        let at_apogee = KeplerianElements {
            ta_rad: std::f64::consts::PI,
            ..t
        };
        let (x2, v2) = at_apogee.to_cartesian(MU).unwrap();
        let v2 = v2 * (1.0 + second / v2.norm());
        let fin = KeplerianElements::from_cartesian(&x2, &v2, MU).unwrap();
        assert!(fin.ecc < 1e-7 && (fin.sma_km - r2).abs() < 1e-3, "{fin:?}");
    }
    // The bound (issue 10, item 3): the Jacobi bound in the full model. The plan's
    // finite-burn delta-V and fuel must not beat it.
    let lb = &r.lower_bound;
    assert!(
        r.evaluation.total_delta_v_m_s >= lb.bound_delta_v_total_m_s,
        "{} m/s < bound {} m/s",
        r.evaluation.total_delta_v_m_s,
        lb.bound_delta_v_total_m_s
    );
    assert!(
        fuel >= r.lower_bound_fuel_kg,
        "{fuel} < bound {}",
        r.lower_bound_fuel_kg
    );
    // How far above it a near-optimal plan may lie is what the derivation leaves out
    // (bound.rs module docs), each term computed here from the run, none fitted to it:
    // (a) the eccentricity change an energy argument does not see: the two-body
    //     two-impulse minimum between the measured orbits less the two-body energy bound
    //     `dE / v_p0` (dE = mu/2 (1/a_0 - 1/a_1), v_p0 the start perigee speed, the largest
    //     speed a raise burns at);
    // (b) the spread of C over the states the measured final orbit admits, and
    // (c) the Sun, Moon and solar-pressure budget, both at the bound's rate V.
    // The plan's own excess over the two-body minimum (J2, the finite arcs: about 0.1 %) is
    // not in the sum, so a plan more than 0.1 % worse, or a bound looser than derived, fails.
    // (The 0.005 was never this derivation's figure: (b) alone is 0.7 %; going
    // below it needs a tighter target set, which the window argument does not give.)
    let (re, mu) = (
        apsis::constants::R_EARTH_KM,
        apsis::constants::MU_EARTH_KM3S2,
    );
    let (rp0, ra0) = (re + lb.start.perigee_alt_km, re + lb.start.apogee_alt_km);
    let (rp1, ra1) = (re + lb.target.perigee_alt_km, re + lb.target.apogee_alt_km);
    let energy_kms2 = 0.5 * mu * (2.0 / (rp0 + ra0) - 2.0 / (rp1 + ra1));
    let v_p0 = (mu * (2.0 / rp0 - 2.0 / (rp0 + ra0))).sqrt();
    let eccentricity_gap_m_s = lb.impulsive_delta_v_m_s - 1e3 * energy_kms2 / v_p0;
    let j = &lb.jacobi;
    let set_and_budget_m_s = 1e3
        * (j.target_jacobi_max_km2s2 - j.target_jacobi_min_km2s2 + j.perturbation_budget_km2s2)
        / j.max_relative_speed_kms;
    let allowed_m_s = lb.bound_delta_v_total_m_s + eccentricity_gap_m_s + set_and_budget_m_s;
    println!(
        "bound {:.4} m/s + eccentricity {eccentricity_gap_m_s:.4} + set and budget \
         {set_and_budget_m_s:.4} = {allowed_m_s:.4} m/s ({:.3} %); plan {:.4} m/s ({:.3} %)",
        lb.bound_delta_v_total_m_s,
        100.0 * (allowed_m_s / lb.bound_delta_v_total_m_s - 1.0),
        r.evaluation.total_delta_v_m_s,
        100.0 * (r.evaluation.total_delta_v_m_s / lb.bound_delta_v_total_m_s - 1.0)
    );
    assert!(eccentricity_gap_m_s > 0.0, "{eccentricity_gap_m_s}");
    assert!(
        r.evaluation.total_delta_v_m_s <= allowed_m_s,
        "{} m/s above the bound plus what its derivation leaves out, {allowed_m_s} m/s",
        r.evaluation.total_delta_v_m_s
    );
    // With both orbits measured (no cut-off can time itself against the short-period
    // swing), the plan does not beat the two-body two-impulse figure between them: under
    // J2 raising the mean semi-major axis costs slightly more than vis-viva (issue 10's
    // independent check, about +0.1 %). The burn-end point measure gave 25.733 m/s here,
    // 0.2 % below it.
    assert!(
        r.evaluation.total_delta_v_m_s >= r.lower_bound.impulsive_delta_v_m_s,
        "{} m/s beats the two-body {} m/s between the measured orbits",
        r.evaluation.total_delta_v_m_s,
        r.lower_bound.impulsive_delta_v_m_s
    );
    // The paper's Table 2 total finite-burn delta-V, 25.81 m/s, is the same physics: the
    // optimized plan is within 0.1 m/s of it (the paper's plan used a different tank model).
    const PAPER_TOTAL_DV_M_S: f64 = 0.580 + 1.131 + 3.800 + 10.155 + 10.142;
    assert!(
        (r.evaluation.total_delta_v_m_s - PAPER_TOTAL_DV_M_S).abs() < 0.1,
        "{}",
        r.evaluation.total_delta_v_m_s
    );

    // 2. The returned plan passed the independent verification (issue 24: a re-flight by
    // another integrator, the band along the trajectory, every burn re-designed to the
    // stated target), and every accepted iterate passed the iterate gate.
    assert!(!r.iterations.is_empty());
    let v = r.verification.as_ref().expect("the plan's verification");
    assert_eq!(r.verified, Some(v.passed));
    assert!(v.passed, "{:?}", v.failure);
    assert!(v.final_miss_km <= r.target.tolerance_km, "{v:?}");
    assert_eq!(v.burn_duration_differences_s.len(), r.plan.len());
    for it in r.iterations.iter().filter(|it| it.accepted) {
        let v = it
            .verification
            .as_ref()
            .unwrap_or_else(|| panic!("accepted iteration {} not verified", it.iteration));
        assert!(v.passed, "iteration {}: {:?}", it.iteration, v.failure);
        // The loop's chain (Störmer-Cowell 15 s coasts) and the re-flight (DOP853 at 1e-12,
        // 30 s): 6 cm at the optimum, 0.87 m at the largest iterate (iteration 3; why an
        // iterate shows more than the integrator budget's centimetres is not known yet).
        // The gate itself is the semi-major-axis effect against 0.6 of the tolerance.
        assert!(v.orbit_difference_km <= v.orbit_tolerance_km, "{v:?}");
        assert!(
            v.max_state_difference_m < 2.0,
            "iteration {}: {} m",
            it.iteration,
            v.max_state_difference_m
        );
    }
    let base_equal = r
        .baseline
        .as_ref()
        .and_then(|b| b.equal_orbit_verification.as_ref())
        .expect("the equal-orbit plan's verification");
    assert!(base_equal.passed, "{:?}", base_equal.failure);
    // A verification that fails rejects the step: no rejected iteration carries a passed
    // verification that was then thrown away.
    for it in r.iterations.iter().filter(|it| !it.accepted) {
        if let Some(v) = &it.verification {
            assert!(
                !v.passed,
                "iteration {} passed yet was rejected",
                it.iteration
            );
        }
    }
    // The log on disk is the same log.
    let logged: Vec<optimize::IterationLog> =
        serde_json::from_str(&std::fs::read_to_string(dir.join("iterations.json")).unwrap())
            .unwrap();
    assert_eq!(logged.len(), r.iterations.len());
    for f in [
        "optimize.json",
        "optimize.md",
        "iterations.md",
        "plan.json",
        "campaign.json",
        "altitude.svg",
        "convergence.svg",
        "burn5.thf",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }

    // 3. The final plan re-simulated from its own output files meets every constraint,
    // from plan.json and by replaying the thrust-history files.
    let check = output::verify_products(&problem, dir).unwrap();
    assert!(
        check.from_plan.violations.is_empty(),
        "{:?}",
        check.from_plan.violations
    );
    assert!(
        check.from_thrust_files.violations.is_empty(),
        "{:?}",
        check.from_thrust_files.violations
    );
    assert!(check.eol_margin_kg >= check.reserve_kg);
    // The thrust files sample the thrust every second and interpolate linearly: the
    // replay's fuel agrees with the model's to well under a gram per burn.
    assert!(
        (check.from_thrust_files.fuel_kg - fuel).abs() < 5e-3,
        "{} vs {fuel}",
        check.from_thrust_files.fuel_kg
    );
    println!(
        "optimized {fuel:.4} kg ({} iterations, {:.1} s), hand {:.4} kg (equal orbit {equal:.4} kg), bound {:.4} kg (two-body {:.4} kg)",
        r.iterations.len(),
        r.timing.wall_time_s,
        base.total_fuel_kg,
        r.lower_bound_fuel_kg,
        r.lower_bound.fuel_kg
    );
}

/// Must-show 2: from epochs a quarter orbit late and durations 30 % long (and, separately,
/// 30 % short), the optimizer reaches the same fuel as from the impulsive seed.
#[test]
fn poor_seeds_converge_to_the_same_optimum() {
    let mut problem = table2_optimized();
    let mut cfg = problem.optimizer.clone().unwrap_or_default();
    cfg.polish = false;
    cfg.verify_iterates = false;
    problem.optimizer = Some(cfg);
    let setup = optimize::setup(&problem).unwrap();
    let good = setup.seed().unwrap();
    let nominal = optimize::optimize(&setup, &good).unwrap();
    assert_eq!(
        nominal.status,
        ScpStatus::Converged,
        "{}",
        nominal.statement
    );
    /// The tolerance.
    const SAME_OPTIMUM_KG: f64 = 0.01;
    for factor in [1.3, 0.7] {
        let poor = seed::perturbed(&good, 0.25, factor);
        let o = optimize::optimize(&setup, &poor).unwrap();
        assert_eq!(
            o.status,
            ScpStatus::Converged,
            "factor {factor}: {}",
            o.statement
        );
        let d = o.run.total_fuel_kg - nominal.run.total_fuel_kg;
        assert!(
            d.abs() < SAME_OPTIMUM_KG,
            "factor {factor}: {} vs {} kg",
            o.run.total_fuel_kg,
            nominal.run.total_fuel_kg
        );
        println!(
            "poor seed x{factor}: {:.4} kg in {} iterations (nominal {:.4} kg)",
            o.run.total_fuel_kg,
            o.iterations.len(),
            nominal.run.total_fuel_kg
        );
    }
}

fn with_optimizer(edit: impl FnOnce(&mut apsis::schema::optimizer::OptimizerConfig)) -> Problem {
    let mut problem = table2_optimized();
    let mut cfg = problem.optimizer.clone().unwrap_or_default();
    cfg.polish = false;
    cfg.verify_iterates = false;
    cfg.compare_at_equal_orbit = false;
    edit(&mut cfg);
    problem.optimizer = Some(cfg);
    problem
}

/// Must-show 4a: a band whose top (560 km) is below the 563 km target cannot be met; the
/// run ends infeasible and says which constraint and by how much (3 km: the final apogee
/// must rise to 563 km, the band stops the post-burn apogee at 560 km).
#[test]
fn band_excluding_the_target_is_reported_infeasible() {
    let problem = with_optimizer(|c| {
        c.band = Some(apsis::schema::campaign::BandConfig {
            min_alt_km: 450.0,
            max_alt_km: 560.0,
        })
    });
    let setup = optimize::setup(&problem).unwrap();
    let o = optimize::optimize(&setup, &setup.seed().unwrap()).unwrap();
    assert!(
        matches!(o.status, ScpStatus::Infeasible { .. }),
        "{:?}: {}",
        o.status,
        o.statement
    );
    assert!(o.statement.starts_with("infeasible"), "{}", o.statement);
    // Whichever of the conflicting pair the l1 penalty leaves violated, the statement
    // names the band or the target, and the misses add up to the 3 km conflict.
    assert!(
        o.statement.contains("band maximum") || o.statement.contains("final mean"),
        "{}",
        o.statement
    );
    let eval = &o.outcome.evaluation;
    let total_km: f64 = eval.equalities.iter().map(|h| h.abs()).sum::<f64>() * 10.0
        + eval.inequalities.iter().map(|g| g.max(0.0)).sum::<f64>() * 10.0;
    // The conflict is 3 km of apogee; the l1 compromise splits it between the final
    // semi-major axis (half the apogee), the eccentricity and the band residual.
    assert!(
        total_km > 1.0 && total_km < 6.0,
        "{total_km} km: {}",
        o.statement
    );
    println!("{}", o.statement);
}

/// Must-show 4b: a 570 x 570 km target leaves less than the 9 kg reserve (the margin falls
/// by about 1.6 kg per km, from 10.4 kg at 563 km); the run says the target cannot be met
/// with the reserve binding.
#[test]
fn target_beyond_the_reserve_is_reported_infeasible() {
    let problem = with_optimizer(|c| {
        c.target_perigee_alt_km = Some(570.0);
        c.target_apogee_alt_km = Some(570.0);
    });
    let setup = optimize::setup(&problem).unwrap();
    let o = optimize::optimize(&setup, &setup.seed().unwrap()).unwrap();
    assert!(
        matches!(o.status, ScpStatus::Infeasible { .. }),
        "{:?}: {}",
        o.status,
        o.statement
    );
    assert!(o.statement.contains("reserve"), "{}", o.statement);
    println!("{}", o.statement);
}

/// A reserve that binds converges (issue 22): at 564.2153 km, the root of the Fermi trade,
/// the loop's deorbit surrogate, calibrated at the seed, held the reserve at +0.000 kg
/// while the full end-of-life model kept 9.201 kg, and the pass ran out of iterations
/// 0.119 km short of the target. A pass that ends short of convergence now re-calibrates
/// the surrogate and runs again. The full model's margin must then sit on the reserve (the
/// constraint binds: within 0.02 kg above 9 kg, where 1 km of altitude is 1.6 kg) and the
/// target be met.
#[test]
fn a_binding_reserve_converges_after_recalibration() {
    let target_km = 564.2153106396925;
    let problem = with_optimizer(|c| {
        c.target_perigee_alt_km = Some(target_km);
        c.target_apogee_alt_km = Some(target_km);
    });
    let setup = optimize::setup(&problem).unwrap();
    let o = optimize::optimize(&setup, &setup.seed().unwrap()).unwrap();
    assert!(
        matches!(o.status, ScpStatus::Converged),
        "{:?}: {}",
        o.status,
        o.statement
    );
    let margin_kg = o.eol.margin_kg;
    eprintln!(
        "{} passes, margin {margin_kg:.4} kg, fuel {:.4} kg",
        o.passes, o.run.total_fuel_kg
    );
    assert!(
        (9.0 - 1e-3..9.02).contains(&margin_kg),
        "margin {margin_kg} kg: the reserve should bind"
    );
}

/// The headline run and the trade study, into a temporary folder (the README's
/// `apsis optimize problems/fermi-2022-optimized.toml [--trade]` writes
/// `results/fermi-2022-optimized/`;
/// `cargo test --release --test suite -- --ignored optimize::write_results_and_trade_study`; minutes). The trade checks that
/// the margin falls monotonically with the target altitude and that the highest altitude
/// found keeps the reserve to within the root search tolerance.
#[test]
#[ignore]
fn write_results_and_trade_study() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    let problem = table2_optimized();
    let r = optimize::run_optimize(&problem, out).unwrap();
    assert_eq!(r.status, "converged", "{}", r.statement);
    let t = optimize::trade::run_trade(&problem, out).unwrap();
    for w in t.rows.windows(2) {
        assert!(
            w[1].margin_kg < w[0].margin_kg,
            "margin not falling: {:?}",
            t.rows
        );
    }
    if let Some(check) = &t.at_max {
        // The secant search stops within 0.02 kg of the reserve; the active-reserve run
        // then sits on it.
        assert!(
            (check.margin_kg - t.reserve_kg).abs() < 0.1,
            "{}",
            t.statement
        );
    }
    println!("{}\n{}", r.statement, t.statement);
}
