//! The independent verification of a plan (`apsis::optimize::verify`, issue 24) on the
//! bundled Fermi problem, with the plan of `results/fermi-2022-optimized/plan.json` as
//! input (a plan to check, not an expected output).
//!
//! References: the problem's stated start orbit (506 x 526 km mean) and target
//! (563 x 563 km); the integrator error budget of `docs/problem-file.md#integrator`
//! (Störmer-Cowell 15 s coasts against DOP853 at 1e-14: centimetres over days); each burn's
//! measured change of its goal quantity in the re-flight (a second path to the rate the
//! tolerance is derived from).

use std::path::Path;
use std::time::Instant;

use apsis::optimize::{self, plan::Plan, verify};
use apsis::schema::problem::Problem;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn bundled_plan() -> Plan {
    let text =
        std::fs::read_to_string(root().join("results/fermi-2022-optimized/plan.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// One test, so the three verifications share the set-up and the surrogate calibration.
#[test]
fn a_sound_plan_passes_and_two_broken_ones_are_rejected() {
    let path = root().join("problems/fermi-2022-optimized.toml");
    let s = optimize::setup(&Problem::from_file(&path).unwrap()).unwrap();
    let plan = bundled_plan();
    let (model, _) = optimize::run::calibrated_model(&s, &plan).unwrap();
    let settings = optimize::run::verify_settings(&s);
    let clock = Instant::now();
    let v = verify::verify_plan(&model, &settings, &plan).unwrap();
    println!(
        "verify_plan: {:.1} s wall\n{}",
        clock.elapsed().as_secs_f64(),
        serde_json::to_string_pretty(&v).unwrap()
    );
    assert!(v.passed, "{:?}", v.failure);
    assert_eq!(v.level, "plan");
    // Check 1: Störmer-Cowell 15 s coasts and DOP853 1e-10 / 60 s burns against DOP853
    // 1e-12 / 30 s throughout agree to centimetres (the integrator budget: 2 cm over 3-day
    // arcs for the coasts); over the five-hour campaign with its burns 2.2 mm is seen on the
    // plan of the secant-update build, 5.7 cm on the plan before it (0.6 g cheaper): the
    // figure depends on where the burns fall against the coasts' steps, so the bound is
    // the budget, not one plan's figure.
    assert!(
        v.max_state_difference_m < 0.5,
        "{} m",
        v.max_state_difference_m
    );
    // The loop's error is phase: the along-track part is nearly all of the position
    // difference (two integrators that differ by da drift apart along the track by
    // 3/2 n da t; 95 % of it seen).
    assert!(
        v.max_along_track_difference_m <= v.max_state_difference_m * (1.0 + 1e-9)
            && v.max_along_track_difference_m > 0.8 * v.max_state_difference_m,
        "{v:?}"
    );
    // The orbits flown (|da| + a |de| at the cut-offs, blind to the phase) agree closer
    // still: 1.0 mm seen (3.7 cm on the earlier plan), against the 6 m the gate allows.
    assert!(v.orbit_difference_km < 3e-4, "{v:?}");
    assert!(v.orbit_difference_km < 0.05 * v.orbit_tolerance_km, "{v:?}");
    // Check 3: the least measured perigee is the start orbit's, the problem's stated
    // 506 km (105 m lower as measured; the initial state is set from Brouwer point elements),
    // before burn 1; the greatest measured apogee is the target's 563 km.
    let lo = v.min_alt_km.unwrap();
    let hi = v.max_alt_km.unwrap();
    assert!((lo - 506.0).abs() < 0.3, "least perigee {lo} km");
    let least_at: hifitime::Epoch = format!("{} UTC", v.min_alt_utc.as_deref().unwrap())
        .parse()
        .unwrap();
    assert!(
        least_at < plan.ignition(0),
        "least perigee at {least_at}, after burn 1's ignition {}",
        plan.ignition(0)
    );
    assert!((hi - 563.0).abs() < 0.01, "greatest apogee {hi} km");
    // The osculating apsides swing by the J2 short-period terms, about 7 km at 500 km
    // (3 J2 Re^2 / (2 a) with the sin^2 i factor, Kozai 1959), around the mean ones.
    assert!(
        v.osculating_min_alt_km < lo && lo - v.osculating_min_alt_km < 15.0,
        "{v:?}"
    );
    assert!(
        v.osculating_max_alt_km > hi && v.osculating_max_alt_km - hi < 15.0,
        "{v:?}"
    );
    // Check 4: the final orbit on the target within its 10 m tolerance (0.1 m seen).
    assert!(v.final_miss_km < 0.001, "{} km", v.final_miss_km);
    // Check 5: one re-design per burn; the corrector's durations agree with the plan's to
    // 0.8 ms, and each tolerance is the target tolerance over the burn's rate, which a
    // second path gives too: the re-flight's change of the goal quantity over the duration
    // (Gauss's tangential rate is exact for an impulse at the apsis; the finite arcs and
    // the J2 terms move it by a few per cent).
    assert_eq!(v.burns.len(), plan.len());
    assert_eq!(v.burn_duration_differences_s.len(), plan.len());
    for b in &v.burns {
        assert!(b.passed && b.difference_s.abs() < 2e-3, "{b:?}");
    }
    // Gauss's rate is an impulse's at the apsis; a burn centred off it (the optimum's sit
    // 0.12-0.15 orbit away) moves the apsis more slowly, so the derived tolerance is the
    // stricter of the two: 0.83 of the measured one for burn 1.
    for b in &v.burns {
        let tol_s = 0.01 * b.duration_s / b.measured_change_km.abs();
        let ratio = b.tolerance_s / tol_s;
        assert!(
            (0.6..=1.02).contains(&ratio),
            "{}: tolerance {} s against {tol_s} s from the re-flight's change",
            b.name,
            b.tolerance_s
        );
    }

    // A broken plan: the run reported for it had burn 4 fired 20 s late (a chain that is not
    // the plan). Check 1 sees the state difference at the cut-offs.
    let mut late = plan.clone();
    late.offsets_orbits[3] += 20.0 / late.slots[3].period_s;
    let wrong = model.simulate(&late).unwrap();
    let v_late = verify::verify_plan_against(&model, &settings, &plan, &wrong).unwrap();
    assert!(!v_late.passed);
    let why = v_late.failure.clone().unwrap();
    assert!(
        why.contains("chain and the independent re-flight fly orbits"),
        "{why}"
    );
    // The same shift in the plan itself: the final orbit misses the target.
    let v_shift = verify::verify_plan(&model, &settings, &late).unwrap();
    assert!(!v_shift.passed, "{v_shift:?}");
    println!("shifted plan: {:?}", v_shift.failure);

    // A band only the continuous check catches: 507 km minimum. Every post-burn perigee of
    // the plan is above it (the loop's band rows are met), but the start orbit, flown for
    // half an hour before burn 1, is at 505.9 km.
    let mut banded = model.clone();
    banded.band.min_alt_km = 507.0;
    let rows = banded.evaluation(&banded.simulate(&plan).unwrap());
    let band_rows = &rows.inequalities[..2 * plan.len()];
    assert!(band_rows.iter().all(|g| *g <= 0.0), "{band_rows:?}");
    let v_band = verify::verify_plan(&banded, &settings, &plan).unwrap();
    assert!(!v_band.passed);
    let why = v_band.failure.unwrap();
    assert!(
        why.contains("measured perigee along the re-flight"),
        "{why}"
    );
}

/// The issue 24 must-show table: the bundled problem and two nobody tuned the optimizer on
/// (`problems/fermi-2027-optimized.toml`, Fermi five years on with its own hand design;
/// `tests/fixtures/optimize/raise-e-0.003.toml`, a generated template from e = 0.003), each
/// optimized, with its equal-orbit plan where the template is a hand design and one trade
/// point (the circular target 5 km higher), every plan's independent verification printed.
/// Heavy (seven optimizations): run with
/// `cargo test --release --test suite -- --ignored optimize_verify::verification_table --nocapture`.
///
/// What can fail, against references outside the optimizer: every plan passes the
/// re-flight (orbits within `(1 - 0.4) tol` at every cut-off, residuals within the loop's
/// feasibility tolerance, final orbit on the target within `tol`, band along the
/// trajectory, every burn re-designed within `tol / (dq/dt)`); a raise's least measured
/// perigee along the trajectory is the start orbit's (raising burns never lower it) within
/// the drag decay before the first burn, and its greatest apogee is the target's within
/// `tol` (a near-optimal raise does not overshoot); the largest state difference stays
/// within the integrator budget (`docs/problem-file.md#integrator`: centimetres over a
/// day) for these campaigns of under a day.
#[test]
#[ignore = "seven full-model optimizations (minutes); run with --ignored --nocapture"]
fn verification_table() {
    use apsis::optimize::trade;
    use apsis::report::optimize::verification_markdown;
    let cases = [
        ("bundled", "problems/fermi-2022-optimized.toml"),
        ("fermi 2027", "problems/fermi-2027-optimized.toml"),
        (
            "raise e = 0.003",
            "tests/fixtures/optimize/raise-e-0.003.toml",
        ),
    ];
    let mut table = String::new();
    let mut failures = Vec::new();
    for (label, path) in cases {
        let problem = Problem::from_file(&root().join(path)).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let o = optimize::run_optimize(&problem, dir.path()).unwrap();
        let s = optimize::setup(&problem).unwrap();
        let tol = s.model.target.tolerance_km;
        let up = o.target.perigee_alt_km.max(o.target.apogee_alt_km) + 5.0;
        let point = trade::trade_point(&s, up, false).unwrap();
        let mut plans: Vec<(String, verify::Verification, f64, f64)> = Vec::new();
        let (p0, a1) = (
            o.evaluation.initial_orbit.perigee_alt_km,
            o.target.apogee_alt_km,
        );
        plans.push((
            format!("{label}: optimum"),
            o.verification.clone().unwrap(),
            p0,
            a1,
        ));
        if let Some(v) = o
            .baseline
            .as_ref()
            .and_then(|b| b.equal_orbit_verification.clone())
        {
            let a_hand = o.baseline.as_ref().unwrap().final_apogee_alt_km;
            plans.push((format!("{label}: equal-orbit"), v, p0, a_hand));
        }
        plans.push((
            format!("{label}: trade {up:.0} km"),
            point.verification.clone().unwrap(),
            p0,
            up,
        ));
        let named: Vec<(&str, &verify::Verification)> =
            plans.iter().map(|(n, v, _, _)| (n.as_str(), v)).collect();
        table.push_str(&verification_markdown(&named));
        for (name, v, start_perigee, target_apogee) in &plans {
            let lo = v.min_alt_km.unwrap();
            let hi = v.max_alt_km.unwrap();
            let checks = [
                (v.passed, format!("failed: {:?}", v.failure)),
                (
                    v.final_miss_km <= tol,
                    format!("final miss {} km", v.final_miss_km),
                ),
                // Drag over the hour before the first burn: metres; the measure's own
                // spread at one orbit: tens of metres.
                (
                    (lo - start_perigee).abs() < 0.2,
                    format!("least perigee {lo} km against the start's {start_perigee} km"),
                ),
                (
                    (hi - target_apogee).abs() <= tol,
                    format!("greatest apogee {hi} km against the target's {target_apogee} km"),
                ),
                (
                    v.max_state_difference_m < 1.0,
                    format!("state difference {} m", v.max_state_difference_m),
                ),
            ];
            for (ok, why) in checks {
                if !ok {
                    failures.push(format!("{name}: {why}"));
                }
            }
        }
    }
    println!("{table}");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
