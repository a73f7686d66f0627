//! Validation of the DOP853 integrator on the two-body problem: against GMAT's
//! point-mass run of the paper's Appendix A state, against the closed-form Kepler
//! solution, against conservation laws and against the analytic time of periapsis.

use std::cell::Cell;

use apsis::constants::MU_EARTH_KM3S2;
use apsis::elements::kepler::{propagate_two_body, wrap_pi, KeplerianElements};
use apsis::integrate::dop853::Dop853;
use apsis::integrate::events::{Crossing, Event, StopReason};
use apsis::integrate::options::IntegratorOptions;
use apsis::Result;
use nalgebra::{SVector, Vector3, Vector6};

type State = SVector<f64, 6>;

/// Appendix A of the paper: EME2000 position (km) and velocity (km/s) at
/// 07 Aug 2022 04:36:09.000 UTC.
fn appendix_a() -> State {
    Vector6::new(-1368.95, -6097.89, 2910.01, 7.46047, -1.35143, 0.685633)
}

fn two_body(_t: f64, x: &State) -> Result<State> {
    let r = Vector3::new(x[0], x[1], x[2]);
    let r3 = r.norm().powi(3);
    let a = -r * (MU_EARTH_KM3S2 / r3);
    Ok(Vector6::new(x[3], x[4], x[5], a.x, a.y, a.z))
}

fn split(x: &State) -> (Vector3<f64>, Vector3<f64>) {
    (
        Vector3::new(x[0], x[1], x[2]),
        Vector3::new(x[3], x[4], x[5]),
    )
}

/// 1.25 days, the paper's post-burn arc.
const SPAN_S: f64 = 108_000.0;

fn propagate(rtol: f64, atol: f64) -> (State, u64) {
    propagate_with(IntegratorOptions::with_tolerances(rtol, atol))
}

fn propagate_with(opts: IntegratorOptions<6>) -> (State, u64) {
    let mut rhs = two_body;
    let mut integ = Dop853::new(&mut rhs, 0.0, appendix_a(), opts).unwrap();
    let x = integ.integrate_to(&mut rhs, SPAN_S).unwrap();
    assert_eq!(integ.t_s(), SPAN_S, "must land exactly on the final time");
    (x, integ.stats().rhs_evaluations)
}

/// GMAT's resolution on this case is about 2e-6 km (reference README: integrator
/// and step changes move its final state that much); 0.42 mm is achieved: twice GMAT's
/// resolution, 4 mm (9.5x; the brief's 0.01 m was 24x, issue 24). In velocity GMAT's
/// resolution is n times that, 2e-9 km/s; 4.6e-10 km/s is achieved: 4e-9 km/s (8.7x; the
/// 1e-8 km/s before was 22x).
const GMAT_POS_TOL_KM: f64 = 4e-6;
const GMAT_VEL_TOL_KMS: f64 = 4e-9;
/// The closed form is exact to rounding; rtol 1e-12 over 19 revolutions must
/// stay within a millimetre.
const KEPLER_POS_TOL_KM: f64 = 1e-6;

#[test]
fn val_two_body_vs_gmat_and_kepler() {
    let (x, evals) = propagate(1e-12, 1e-12);
    let (r, v) = split(&x);
    // /work/shared/reference/appendix_a_final_states.csv, row `GMAT R2026a,a,point mass`.
    let r_gmat = Vector3::new(-5324.608128029, -3963.415609037, 1868.151212754);
    let v_gmat = Vector3::new(4.842690030014, -5.286693701254, 2.554509556465);
    let dr_gmat = (r - r_gmat).norm();
    let dv_gmat = (v - v_gmat).norm();
    let (r0, v0) = split(&appendix_a());
    let (r_kep, v_kep) = propagate_two_body(&r0, &v0, SPAN_S, MU_EARTH_KM3S2).unwrap();
    let dr_kep = (r - r_kep).norm();
    let dv_kep = (v - v_kep).norm();
    println!(
        "rtol 1e-12: {evals} RHS evaluations; |dr| GMAT {:.3e} m, Kepler {:.3e} m; |dv| GMAT {:.3e} m/s, Kepler {:.3e} m/s",
        dr_gmat * 1e3,
        dr_kep * 1e3,
        dv_gmat * 1e3,
        dv_kep * 1e3
    );
    assert!(
        dr_gmat < GMAT_POS_TOL_KM,
        "GMAT position error {dr_gmat} km"
    );
    assert!(
        dv_gmat < GMAT_VEL_TOL_KMS,
        "GMAT velocity error {dv_gmat} km/s"
    );
    // Against the closed form 0.061 mm and 6.3e-8 m/s are achieved over the 19
    // revolutions: 0.6 mm and 6e-7 m/s (the millimetre of the shared constants was 16x).
    assert!(dr_kep < 6e-7, "Kepler position error {dr_kep} km");
    assert!(dv_kep < 6e-10, "Kepler velocity error {dv_kep} km/s");
}

/// The looser tolerance that still gives under 1 cm against the closed form.
const CM_KM: f64 = 1e-5;

#[test]
fn val_loose_tolerance_still_under_a_centimetre() {
    let (r0, v0) = split(&appendix_a());
    let (r_kep, _) = propagate_two_body(&r0, &v0, SPAN_S, MU_EARTH_KM3S2).unwrap();
    let mut report = Vec::new();
    for rtol in [1e-9, 1e-10, 1e-11, 1e-12, 1e-13] {
        let (x, evals) = propagate(rtol, rtol);
        let (r, _) = split(&x);
        report.push((rtol, evals, (r - r_kep).norm()));
    }
    for (rtol, evals, dr) in &report {
        println!(
            "rtol {rtol:.0e}: {evals:6} RHS evaluations, |dr| vs Kepler {:.3e} m",
            dr * 1e3
        );
    }
    // Measured: rtol = atol = 1e-10 (6362 evaluations) is the loosest decade
    // under 1 cm (8.6 mm); 1e-9 gives 22 cm.
    let (_, _, dr10) = report[1];
    assert!(dr10 < CM_KM, "rtol 1e-10 error {dr10} km");
}

#[test]
fn val_error_scales_with_tolerance() {
    // DOP853 sizes its steps from the blended estimate err5^2 / sqrt(err5^2 +
    // 0.01 err3^2) (Hairer et al., p. 255), which behaves like h^8 while the
    // 3rd-order part dominates and like h^6 while the 5th-order part does. The
    // 8th-order solution's global error (~h^8) therefore scales as tol^s with s
    // between 1 and 8/6. Single decades are erratic (step errors partly cancel),
    // so s is fitted in log-log over four decades above the round-off floor and
    // must lie in 1.0..1.5. The 300 s step cap is lifted, otherwise it, not the
    // tolerance, sets the error of the loose runs.
    let (r0, v0) = split(&appendix_a());
    let (r_kep, _) = propagate_two_body(&r0, &v0, SPAN_S, MU_EARTH_KM3S2).unwrap();
    let tols = [1e-6, 1e-7, 1e-8, 1e-9, 1e-10];
    let pts: Vec<(f64, f64)> = tols
        .iter()
        .map(|&tol| {
            let (x, _) = propagate_with(IntegratorOptions {
                max_step_s: 1e6,
                ..IntegratorOptions::with_tolerances(tol, tol)
            });
            (tol.log10(), (split(&x).0 - r_kep).norm().log10())
        })
        .collect();
    let n = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mx, my) = (sx / n, sy / n);
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let slope = sxy / sxx;
    println!("log10 (tol, error km): {pts:.2?}; fitted slope {slope:.3}");
    const SLOPE_RANGE: std::ops::Range<f64> = 1.0..1.5;
    assert!(SLOPE_RANGE.contains(&slope), "slope {slope}");
}

#[test]
fn val_fixed_step_convergence_order_8() {
    // With a fixed step (min = max = initial step), the global error of an
    // order-8 method falls by 2^8 = 256 when the step is halved. Accept 180..360.
    let (r0, v0) = split(&appendix_a());
    let span = 6000.0;
    let (r_kep, _) = propagate_two_body(&r0, &v0, span, MU_EARTH_KM3S2).unwrap();
    let err = |h: f64| {
        let opts = IntegratorOptions::<6> {
            rtol: 1.0,
            atol: SVector::repeat(1e3),
            initial_step_s: Some(h),
            min_step_s: h,
            max_step_s: h,
            min_factor: 0.999,
            max_factor: 1.001,
            ..IntegratorOptions::default()
        };
        let mut rhs = two_body;
        let mut integ = Dop853::new(&mut rhs, 0.0, appendix_a(), opts).unwrap();
        let x = integ.integrate_to(&mut rhs, span).unwrap();
        assert_eq!(integ.stats().rejected_steps, 0);
        (split(&x).0 - r_kep).norm()
    };
    let (e1, e2) = (err(200.0), err(100.0));
    let ratio = e1 / e2;
    println!("fixed step 200 s: {e1:.3e} km, 100 s: {e2:.3e} km, ratio {ratio:.1}");
    assert!((180.0..360.0).contains(&ratio), "ratio {ratio}");
}

/// Conservation: relative drift of energy and angular momentum (the integrator is not
/// symplectic, its drift follows the local tolerance): 3.4e-13 achieved, bound 3e-12 (9x;
/// 1e-11 was 29x, issue 24).
const CONSERVATION_TOL: f64 = 3e-12;

#[test]
fn val_energy_and_angular_momentum_conserved() {
    let energy = |x: &State| {
        let (r, v) = split(x);
        0.5 * v.norm_squared() - MU_EARTH_KM3S2 / r.norm()
    };
    let momentum = |x: &State| {
        let (r, v) = split(x);
        r.cross(&v)
    };
    let x0 = appendix_a();
    let (e0, h0) = (energy(&x0), momentum(&x0));
    let mut rhs = two_body;
    let mut integ = Dop853::new(&mut rhs, 0.0, x0, IntegratorOptions::default()).unwrap();
    let mut worst = (0.0f64, 0.0f64);
    for step in integ.steps(&mut rhs, SPAN_S) {
        step.unwrap();
    }
    // Check along the way too, on a second run, every step.
    let mut integ2 = Dop853::new(&mut rhs, 0.0, x0, IntegratorOptions::default()).unwrap();
    while integ2.t_s() < SPAN_S {
        integ2.step(&mut rhs, SPAN_S).unwrap();
        let x = integ2.state();
        worst.0 = worst.0.max(((energy(x) - e0) / e0).abs());
        worst.1 = worst.1.max((momentum(x) - h0).norm() / h0.norm());
    }
    println!(
        "max relative drift: energy {:.2e}, angular momentum {:.2e}",
        worst.0, worst.1
    );
    assert!(worst.0 < CONSERVATION_TOL && worst.1 < CONSERVATION_TOL);
    assert_eq!(
        integ.state(),
        integ2.state(),
        "iterator and step loop are the same"
    );
}

/// The order-7 interpolant's error is bounded by the local error the controller
/// allows, `rtol |x|` = 1e-12 x 7000 km = 7e-9 km (and 7.5e-12 km/s) per step.
const DENSE_POS_TOL_KM: f64 = 2e-8;
const DENSE_VEL_TOL_KMS: f64 = 1e-11;

#[test]
fn val_dense_output_matches_closed_form() {
    // Inside each step the interpolant is compared with the Kepler solution from
    // the step's own start state, so that only the interpolation error is measured
    // (not the global error accumulated before the step).
    let x0 = appendix_a();
    let mut rhs = two_body;
    let mut integ = Dop853::new(&mut rhs, 0.0, x0, IntegratorOptions::default()).unwrap();
    let mut worst = (0.0f64, 0.0f64);
    for _ in 0..40 {
        let report = integ.step(&mut rhs, 20_000.0).unwrap();
        let end_state = *integ.state();
        let dense = *integ.dense_output(&mut rhs).unwrap();
        // The interpolant passes through both ends of the step exactly.
        assert!((dense.eval(report.t_end_s) - end_state).norm() < 1e-12);
        let (rs, vs) = split(&dense.eval(report.t_start_s));
        for j in 1..10 {
            let dt = (report.t_end_s - report.t_start_s) * j as f64 / 10.0;
            let t = report.t_start_s + dt;
            let (r, v) = propagate_two_body(&rs, &vs, dt, MU_EARTH_KM3S2).unwrap();
            let (rd, vd) = split(&dense.eval(t));
            worst.0 = worst.0.max((rd - r).norm());
            worst.1 = worst.1.max((vd - v).norm());
        }
    }
    println!(
        "dense output vs Kepler: {:.2e} km, {:.2e} km/s",
        worst.0, worst.1
    );
    assert!(worst.0 < DENSE_POS_TOL_KM && worst.1 < DENSE_VEL_TOL_KMS);
}

/// Event time accuracy asked of the root finder (1e-6 s by default), plus the
/// integrator's own error in the along-track timing (~1e-7 s at rtol 1e-12).
const EVENT_TIME_TOL_S: f64 = 2e-6;
/// `r . v` at an apsis event, km^2/s: 2.2e-8 is achieved (it moves at
/// `d(r . v)/dt = v^2 - mu / r`, under 0.3 km^2/s^2 here, so even an event at the time
/// tolerance stays under 6e-7 x 0.3); 2e-7 (9x; 1e-6 before issue 24 was 46x).
const APSIS_RV_TOL_KM2_S: f64 = 2e-7;
/// Position at a terminal event and after a restart against Kepler, km: 1.4e-8 and
/// 3.4e-8 km are achieved; 3e-7 km (9x of the worst; the 1e-6 km of the 1.25-day run was
/// 72x and 30x).
const SHORT_ARC_KEPLER_TOL_KM: f64 = 3e-7;

#[test]
fn val_apsis_events_at_analytic_times() {
    let x0 = appendix_a();
    let (r0, v0) = split(&x0);
    let el = KeplerianElements::from_cartesian(&r0, &v0, MU_EARTH_KM3S2).unwrap();
    let n = el.mean_motion_rad_s(MU_EARTH_KM3S2);
    let m0 = el.mean_anomaly_rad();
    // Kepler: periapsis when M = 0 (mod 2 pi), apoapsis when M = pi.
    let t_peri0 = (std::f64::consts::TAU - m0) / n;
    let t_apo0 = wrap_pi(std::f64::consts::PI - m0).rem_euclid(std::f64::consts::TAU) / n;
    let period = el.period_s(MU_EARTH_KM3S2).unwrap();

    let mut rhs = two_body;
    let mut integ = Dop853::new(&mut rhs, 0.0, x0, IntegratorOptions::default()).unwrap();
    let mut events = vec![Event::apsis(false).unwrap()];
    let sol = integ
        .integrate_with_events(&mut rhs, SPAN_S, &mut events)
        .unwrap();
    assert_eq!(sol.stop, StopReason::ReachedEnd);
    let mut worst = 0.0f64;
    let mut worst_rv = 0.0f64;
    let (mut n_peri, mut n_apo) = (0, 0);
    for occ in &sol.events {
        let (t_first, k) = if occ.rising {
            n_peri += 1;
            (t_peri0, n_peri - 1)
        } else {
            n_apo += 1;
            (t_apo0, n_apo - 1)
        };
        let t_expected = t_first + k as f64 * period;
        worst = worst.max((occ.t_s - t_expected).abs());
        // At an apsis r . v vanishes (to the interpolant's accuracy).
        let (r, v) = split(&occ.state);
        worst_rv = worst_rv.max(r.dot(&v).abs());
        assert!(r.dot(&v).abs() < APSIS_RV_TOL_KM2_S, "r.v = {}", r.dot(&v));
    }
    println!("{n_peri} perigees, {n_apo} apogees; worst time error {worst:.2e} s, worst |r.v| {worst_rv:.2e} km^2/s");
    assert_eq!(n_peri + n_apo, sol.events.len());
    assert!(
        n_peri >= 18 && n_apo >= 18,
        "expected about 19 of each in 1.25 days"
    );
    assert!(worst < EVENT_TIME_TOL_S, "worst {worst} s");
}

#[test]
fn val_terminal_periapsis_stop_and_resume() {
    let x0 = appendix_a();
    let (r0, v0) = split(&x0);
    let el = KeplerianElements::from_cartesian(&r0, &v0, MU_EARTH_KM3S2).unwrap();
    let n = el.mean_motion_rad_s(MU_EARTH_KM3S2);
    let t_peri0 = (std::f64::consts::TAU - el.mean_anomaly_rad()) / n;
    let period = el.period_s(MU_EARTH_KM3S2).unwrap();

    let mut rhs = two_body;
    let mut integ = Dop853::new(&mut rhs, 0.0, x0, IntegratorOptions::default()).unwrap();
    let mut events = vec![Event::periapsis(true).unwrap()];
    let first = integ
        .integrate_with_events(&mut rhs, SPAN_S, &mut events)
        .unwrap();
    assert_eq!(first.stop, StopReason::Terminal { event_index: 0 });
    assert!((first.t_s - t_peri0).abs() < EVENT_TIME_TOL_S);
    // The terminal state is a full step landing on the event: compare with Kepler.
    let (r, _) = propagate_two_body(&r0, &v0, first.t_s, MU_EARTH_KM3S2).unwrap();
    let d = (split(&first.state).0 - r).norm();
    println!(
        "terminal periapsis: {:.2e} s from Kepler's time, {d:.2e} km from Kepler's state",
        first.t_s - t_peri0
    );
    assert!(d < SHORT_ARC_KEPLER_TOL_KM);
    // Resuming must find the next periapsis, not the same one again.
    let second = integ
        .integrate_with_events(&mut rhs, SPAN_S, &mut events)
        .unwrap();
    assert!((second.t_s - (t_peri0 + period)).abs() < EVENT_TIME_TOL_S);
}

#[test]
fn val_altitude_and_epoch_events() {
    // Altitude crossing of a circular-ish orbit: 530 km lies between the perigee
    // (515.5 km) and apogee (548.6 km) altitudes, so it is crossed twice per orbit;
    // at the root |r| - Re - h must be zero to the interpolant's accuracy.
    let x0 = appendix_a();
    let mut rhs = two_body;
    let mut integ = Dop853::new(&mut rhs, 0.0, x0, IntegratorOptions::default()).unwrap();
    let mut events = vec![
        Event::altitude_km(530.0, Crossing::Rising, false).unwrap(),
        Event::epoch(12_345.678).unwrap(),
    ];
    let sol = integ
        .integrate_with_events(&mut rhs, SPAN_S, &mut events)
        .unwrap();
    assert_eq!(sol.stop, StopReason::Terminal { event_index: 1 });
    // Epochs are found by root finding on g = t - t0 (linear), hence exactly (0 is
    // achieved; the ulp of 12345 s is 1.8e-12 s; the bound was 1e-6 s before issue 24).
    assert!((sol.t_s - 12_345.678).abs() < 1e-9);
    let crossings: Vec<_> = sol.events.iter().filter(|o| o.event_index == 0).collect();
    assert!(crossings.len() >= 2, "{} crossings", crossings.len());
    let worst_alt = crossings
        .iter()
        .map(|o| (split(&o.state).0.norm() - apsis::constants::R_EARTH_KM - 530.0).abs())
        .fold(0.0, f64::max);
    println!(
        "epoch event {:.2e} s off; {} altitude crossings, worst {worst_alt:.2e} km off",
        sol.t_s - 12_345.678,
        crossings.len()
    );
    for occ in crossings {
        let (r, v) = split(&occ.state);
        let alt = r.norm() - apsis::constants::R_EARTH_KM;
        // The root finder promises the event time to EVENT_TIME_TOL_S, so the altitude
        // to that times the radial speed (4e-8 km here); 3.7e-11 km is achieved because
        // it converges past its stop, which is not a promise (the bound was 1e-6 km).
        let radial_kms = r.dot(&v) / r.norm();
        assert!(
            (alt - 530.0).abs() < EVENT_TIME_TOL_S * radial_kms.abs(),
            "altitude {alt}"
        );
        assert!(r.dot(&v) > 0.0, "rising means climbing");
    }
}

#[test]
fn val_backward_integration_returns_to_start() {
    // Integrating forward then backward must recover the initial state to the
    // accumulated tolerance (two 1.25-day runs: ~2x the Kepler tolerance).
    let x0 = appendix_a();
    let mut rhs = two_body;
    let mut integ = Dop853::new(&mut rhs, 0.0, x0, IntegratorOptions::default()).unwrap();
    integ.integrate_to(&mut rhs, SPAN_S).unwrap();
    let back = integ.integrate_to(&mut rhs, 0.0).unwrap();
    assert_eq!(integ.t_s(), 0.0);
    let d = (split(&back).0 - split(&x0).0).norm();
    println!("forward and back: {d:.2e} km from the start");
    assert!(d < 2.0 * KEPLER_POS_TOL_KM);
}

#[test]
fn rhs_errors_propagate_and_bad_options_are_refused() {
    let calls = Cell::new(0u32);
    let mut failing = |t: f64, x: &State| {
        calls.set(calls.get() + 1);
        if t > 1000.0 {
            Err(apsis::ApsisError::Model {
                model: "test".into(),
                reason: "below validity".into(),
            })
        } else {
            two_body(t, x)
        }
    };
    let mut integ = Dop853::new(
        &mut failing,
        0.0,
        appendix_a(),
        IntegratorOptions::default(),
    )
    .unwrap();
    let err = integ.integrate_to(&mut failing, 5000.0).unwrap_err();
    assert!(matches!(err, apsis::ApsisError::Model { .. }), "{err}");
    assert_eq!(integ.stats().rhs_evaluations, calls.get() as u64);

    let mut rhs = two_body;
    let bad = IntegratorOptions::<6> {
        rtol: -1.0,
        ..IntegratorOptions::default()
    };
    assert!(Dop853::new(&mut rhs, 0.0, appendix_a(), bad).is_err());
    let mut nan_state = appendix_a();
    nan_state[2] = f64::NAN;
    assert!(Dop853::new(&mut rhs, 0.0, nan_state, IntegratorOptions::default()).is_err());
    let mut integ = Dop853::new(&mut rhs, 0.0, appendix_a(), IntegratorOptions::default()).unwrap();
    assert!(integ.step(&mut rhs, f64::NAN).is_err());
    assert!(integ.dense_output(&mut rhs).is_err());
}

#[test]
fn restart_after_discontinuity() {
    // A velocity impulse at t = 3000 s: integrate to it, change the state, restart,
    // and compare with the closed form from the post-impulse state.
    let x0 = appendix_a();
    let mut rhs = two_body;
    let mut integ = Dop853::new(&mut rhs, 0.0, x0, IntegratorOptions::default()).unwrap();
    let mut x = integ.integrate_to(&mut rhs, 3000.0).unwrap();
    let (_, v) = split(&x);
    let dv = v.normalize() * 0.0064; // the paper's 6.4 m/s along velocity
    x[3] += dv.x;
    x[4] += dv.y;
    x[5] += dv.z;
    integ.restart(&mut rhs, 3000.0, x).unwrap();
    let xf = integ.integrate_to(&mut rhs, 20_000.0).unwrap();
    let (r1, v1) = split(&x);
    let (r_kep, _) = propagate_two_body(&r1, &v1, 17_000.0, MU_EARTH_KM3S2).unwrap();
    let d = (split(&xf).0 - r_kep).norm();
    println!("after the restart: {d:.2e} km from Kepler");
    assert!(d < SHORT_ARC_KEPLER_TOL_KM);
}
