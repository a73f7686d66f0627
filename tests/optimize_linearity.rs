//! Why the SCvx loop's plain linear steps were rejected (issue 23, item 5, first step):
//! Jacobian error, or true curvature of the residuals over the trust region?
//!
//! On the bundled problem (`problems/fermi-2022-optimized.toml`, full Table 1 model) at the
//! seed plan, for every variable `p_i`:
//!
//! 1. the central-difference Jacobian at the loop's step `h` and at `4 h`: their difference
//!    is the Jacobian's own error (noise of the orbit measure, the integrators and the
//!    event timing fall as `1/h`, truncation grows as `h^2`);
//! 2. one step `delta` of the loop's first trust radius (0.5 scaled: 1/16 orbit of offset,
//!    30 s of duration) each way: the misprediction of the linear model
//!    `h(p + delta) - h(p) - J delta` against the symmetric second difference
//!    `(h(p + delta) + h(p - delta) - 2 h(p)) / 2`, the quadratic term. If the two agree,
//!    the misprediction is curvature, not a wrong Jacobian.
//!
//! The numbers are printed (they are the measurement the module docs of
//! `apsis::optimize::variational` quote); the assertions are the two physical facts the
//! finding rests on, each with its tolerance. Heavy (about 100 full-model campaign
//! evaluations): `cargo test --release --test suite -- --ignored optimize_linearity::`.

use std::path::Path;

use apsis::optimize::{self, program::CampaignProblem, seed};
use apsis::schema::problem::Problem;
use apsis::scp::ScpProblem;
use rayon::prelude::*;

#[test]
#[ignore]
fn plain_steps_fail_on_curvature_not_on_jacobian_error() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/fermi-2022-optimized.toml");
    let problem = Problem::from_file(&path).unwrap();
    let setup = optimize::setup(&problem).unwrap();
    let start = seed::repair_spacing(
        &setup.model,
        &setup.seed().unwrap(),
        setup.config.max_offset_orbits,
    )
    .unwrap();
    let cp = CampaignProblem::new(
        setup.model.clone(),
        start.clone(),
        setup.scp.trust_radius_max,
        setup.config.max_offset_step_orbits,
    );
    let p0 = start.to_vector();
    let n = cp.n_vars();
    let h = cp.fd_steps();
    let scales = cp.scales();
    let radius = setup.scp.trust_radius_initial;
    let f0 = cp.evaluate(&p0).unwrap();
    let eval = |i: usize, d: f64| {
        let mut q = p0.clone();
        q[i] += d;
        let e = cp.evaluate(&q).unwrap();
        e.equalities
    };
    // For each variable: -4h, -h, +h, +4h, -delta, +delta.
    let rows: Vec<[Vec<f64>; 6]> = (0..n)
        .into_par_iter()
        .map(|i| {
            let delta = radius * scales[i];
            [
                eval(i, -4.0 * h[i]),
                eval(i, -h[i]),
                eval(i, h[i]),
                eval(i, 4.0 * h[i]),
                eval(i, -delta),
                eval(i, delta),
            ]
        })
        .collect();
    let names = cp.variable_names();
    let m = f0.equalities.len();
    let mut worst_jac_rel = 0.0_f64;
    let mut worst_unexplained = 0.0_f64;
    println!("variable | residual | J(h) | J(4h) | rel diff | linear miss at delta | quadratic term | miss - quadratic");
    for i in 0..n {
        let delta = radius * scales[i];
        let r = &rows[i];
        for k in 0..m {
            let j_h = (r[2][k] - r[1][k]) / (2.0 * h[i]);
            let j_4h = (r[3][k] - r[0][k]) / (8.0 * h[i]);
            let miss = r[5][k] - f0.equalities[k] - j_h * delta;
            let quad = 0.5 * (r[5][k] + r[4][k] - 2.0 * f0.equalities[k]);
            let scale = j_h.abs().max(j_4h.abs());
            // Entries far below the row's largest carry no information on their own.
            let row_max = (0..n)
                .map(|jj| ((rows[jj][2][k] - rows[jj][1][k]) / (2.0 * h[jj]) * scales[jj]).abs())
                .fold(0.0, f64::max);
            let rel = (j_h - j_4h).abs() / scale.max(1e-300);
            if scale * scales[i] > 1e-2 * row_max {
                worst_jac_rel = worst_jac_rel.max(rel);
            }
            // The misses that spoil a step: 0.02 is 0.2 merit units at the penalty weight 10,
            // half the first iteration's predicted decrease.
            if miss.abs() > 2e-2 {
                worst_unexplained = worst_unexplained.max((miss - quad).abs() / miss.abs());
            }
            println!(
                "{} | h[{k}] | {j_h:+.6e} | {j_4h:+.6e} | {rel:.2e} | {miss:+.3e} | {quad:+.3e} | {:+.3e}",
                names[i],
                miss - quad
            );
        }
    }
    println!("worst relative Jacobian difference h vs 4h (entries above 1 % of their row): {worst_jac_rel:.2e}");
    println!("worst share of a linear miss above 2e-2 not explained by the quadratic term: {worst_unexplained:.2e}");
    // The Jacobian is step-independent to 1e-2 (measured 3.5e-3 at the worst, burn 2's
    // offset; 1e-5 .. 1e-3 elsewhere): it is not what spoils the steps.
    assert!(worst_jac_rel < 1e-2, "{worst_jac_rel}");
    // The misprediction of a trust-radius step is its quadratic term: what is left (the
    // cubic term, odd in the step) is at most 40 % of it (measured 31 %, burns 4 and 5).
    assert!(worst_unexplained < 0.4, "{worst_unexplained}");
}

/// Largest difference between two Jacobians, each entry scaled by its variable's trust
/// scale and taken relative to the largest scaled entry of its row (rows of a different
/// size, e.g. the fuel and the a e residuals, weigh alike). Rows whose scaled entries are
/// all below `floor` (in residual units per trust step) carry no information and are skipped.
fn row_relative_difference(
    a: &nalgebra::DMatrix<f64>,
    b: &nalgebra::DMatrix<f64>,
    scales: &[f64],
    floor: f64,
) -> Vec<f64> {
    (0..a.nrows())
        .map(|r| {
            let row_max = (0..a.ncols())
                .map(|c| (b[(r, c)] * scales[c]).abs())
                .fold(0.0, f64::max);
            if row_max < floor {
                return 0.0;
            }
            (0..a.ncols())
                .map(|c| ((a[(r, c)] - b[(r, c)]) * scales[c]).abs() / row_max)
                .fold(0.0, f64::max)
        })
        .collect()
}

/// The variational Jacobian against central differences of the campaign simulation (a
/// second code path: the full-model propagator, the orbit measure on its samples), at the
/// bundled seed, for the point mass + J2 field (where the variational model is the flown
/// model) and for the full Table 1 model (where the gradient is truncated to J2).
fn compare_with_differences(mutate: impl FnOnce(&mut Problem)) -> (Vec<f64>, Vec<f64>, f64) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/fermi-2022-optimized.toml");
    let mut problem = Problem::from_file(&path).unwrap();
    mutate(&mut problem);
    let setup = optimize::setup(&problem).unwrap();
    let start = seed::repair_spacing(
        &setup.model,
        &setup.seed().unwrap(),
        setup.config.max_offset_orbits,
    )
    .unwrap();
    let mut cp = CampaignProblem::new(
        setup.model.clone(),
        start.clone(),
        setup.scp.trust_radius_max,
        setup.config.max_offset_step_orbits,
    );
    let p0 = start.to_vector();
    let value = cp.evaluate(&p0).unwrap();
    cp.jacobian = apsis::schema::optimizer::JacobianMethod::FiniteDifferences;
    let fd = apsis::scp::linearize::finite_differences(&cp, &p0, value.clone(), true).unwrap();
    cp.jacobian = apsis::schema::optimizer::JacobianMethod::Variational;
    let stm = cp.jacobian(&p0, &value).unwrap().unwrap();
    let scales = cp.scales();
    let eq = row_relative_difference(&stm.equalities, &fd.jac_equalities, &scales, 1e-6);
    let ineq = row_relative_difference(&stm.inequalities, &fd.jac_inequalities, &scales, 1e-6);
    let obj = {
        let a = nalgebra::DMatrix::from_row_slice(1, stm.objective.len(), &stm.objective);
        let b = nalgebra::DMatrix::from_row_slice(1, fd.grad_objective.len(), &fd.grad_objective);
        row_relative_difference(&a, &b, &scales, 0.0)[0]
    };
    for (r, name) in cp.equality_names().iter().enumerate() {
        println!(
            "{name}: STM {:?}",
            stm.equalities
                .row(r)
                .iter()
                .map(|v| format!("{v:+.5e}"))
                .collect::<Vec<_>>()
        );
        println!(
            "{name}: FD  {:?}",
            fd.jac_equalities
                .row(r)
                .iter()
                .map(|v| format!("{v:+.5e}"))
                .collect::<Vec<_>>()
        );
    }
    println!(
        "objective STM {:?}\nobjective FD  {:?}",
        stm.objective, fd.grad_objective
    );
    println!(
        "row differences: equalities {:?}, inequalities {:?}, objective {obj:.2e}",
        eq.iter().map(|v| format!("{v:.2e}")).collect::<Vec<_>>(),
        ineq.iter().map(|v| format!("{v:.2e}")).collect::<Vec<_>>()
    );
    (eq, ineq, obj)
}

#[test]
fn variational_jacobian_matches_differences_in_the_j2_field() {
    let (eq, ineq, obj) = compare_with_differences(|p| {
        p.force_model.gravity.degree = 2;
        p.force_model.gravity.order = 0;
        p.force_model.third_bodies.clear();
        p.force_model.srp = None;
        p.force_model.drag = None;
    });
    let worst = eq.iter().fold(obj, |m, v| m.max(*v));
    println!(
        "J2 field: worst row-relative difference of the objective and the targets {worst:.2e}"
    );
    // Here the variational model is the flown model: what is left is the differences' own
    // error, which `plain_steps_fail_on_curvature_not_on_jacobian_error` measures at up
    // to 3.5e-3 (J(h) against J(4h)). Measured 3.0e-3; bound 1e-2.
    assert!(worst < 1e-2, "{worst:e}");
    let _ = ineq;
}

#[test]
fn variational_jacobian_against_differences_in_the_full_field() {
    let (eq, ineq, obj) = compare_with_differences(|_| {});
    let worst = eq.iter().fold(obj, |m, v| m.max(*v));
    println!(
        "full field: worst row-relative difference of the objective and the targets {worst:.2e}"
    );
    // The cost of the J2-truncated gradient (module docs of `optimize::jacobian`):
    // measured 2.0e-2 (the semi-major axis row, burn 1's duration); bound 5e-2.
    assert!(worst < 5e-2, "{worst:e}");
    let _ = ineq;
}

fn env_or(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// The diagnosis of issue 22 (the robust run's plain steps at `rho` -0.31..-0.44 at every
/// radius), kept to be re-run on any problem and iterate: the SCvx loop of
/// `APSIS_TAYLOR_FILE` (default `problems/fermi-2022-robust.toml`) run for
/// `APSIS_TAYLOR_ITER` iterations (default 20) with the command's model and gate, then at
/// its last iterate
///
/// 1. the Taylor test: the subproblem's step at radius `APSIS_TAYLOR_RADIUS` (default
///    1e-3) and the loop's penalty weight, taken at t = 1, 1/2, ..., 1/64 of its length:
///    the merit's actual against predicted decrease (`rho`, which must tend to 1) and each
///    residual's true change against `J d`;
/// 2. with `APSIS_TAYLOR_COLUMNS` set, each Jacobian column against central differences
///    at 1/4, 1, 4 and 16 times the loop's step, the reserve row split into the margin
///    and the chance constraint's back-off.
///
/// Before the fix this printed, at iteration 21 (radius 1e-3): `rho` -0.439 .. -0.408 for
/// t = 1 .. 1/64, every row's change within 0.1 % of `J d` except the reserve's (4790
/// times it), and burn 2's duration column of the reserve row 0.452 (forward, the burn
/// 0.117 s above its bound) against 0.731 centrally.
///
/// On the bundled deterministic problem (`APSIS_TAYLOR_FILE=problems/fermi-2022-optimized.toml`,
/// issue 23 item 5) it prints, at an early iterate (`APSIS_TAYLOR_ITER=2`, radius 0.25, the
/// loop's), `rho` -0.99, 0.18, 0.59, 0.79, 0.90, 0.95, 0.97 for t = 1 .. 1/64: it tends to 1,
/// and the `a e sin` row's misprediction (true change -1.66e-2 against `J d` +7.6e-3 at
/// t = 1) falls by 4 at each halving. At a late one (`APSIS_TAYLOR_ITER=13`, radius 0.0625,
/// violation 1.6e-5) `rho` is -148, -72, -31, -5.7, 5.9, 5.6, 3.1: the predicted decrease
/// (2.8e-4 at t = 1) is small against the `a e cos` row's growth, 3.36e-3 at t = 1 and exactly
/// a quarter of it at each halving (9.3e-7 at 1/64, where `J d` is 1.5e-7), so `rho` reaches
/// 1 only below t ~ 1/500. Both are the curvature of the final eccentricity vector in the
/// burn phases (a burn's change of `a e`, about 18 km for burns 4 and 5, turns with its
/// phase: half of it times the phase step squared, 2e-3 units for 1/128 orbit), the Maratos
/// effect the second-order correction is for, not a wrong derivative. Prints only; the property is
/// asserted by `robust::the_reserve_row_is_first_order_accurate_on_a_circular_final_orbit`.
/// Heavy (the loop's iterations, 20-60 s release):
/// `cargo test --release --test suite -- --ignored --nocapture optimize_linearity::taylor`.
#[test]
#[ignore]
fn taylor_test_of_the_subproblem_step() {
    use apsis::scp::linearize::linearize;
    use apsis::scp::subproblem::{SolverLimits, Subproblem, SubproblemData};
    let file = std::env::var("APSIS_TAYLOR_FILE")
        .unwrap_or_else(|_| "problems/fermi-2022-robust.toml".into());
    let problem = Problem::from_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join(file)).unwrap();
    let setup = optimize::setup(&problem).unwrap();
    let start = seed::repair_spacing(
        &setup.model,
        &setup.seed().unwrap(),
        setup.config.max_offset_orbits,
    )
    .unwrap();
    let (model, _) = optimize::run::calibrated_model(&setup, &start).unwrap();
    let mut cp = CampaignProblem::new(
        model,
        start.clone(),
        setup.scp.trust_radius_max,
        setup.config.max_offset_step_orbits,
    );
    cp.max_offset_orbits = setup.config.max_offset_orbits;
    cp.jacobian = setup.config.jacobian;
    cp.verification = Some(optimize::run::verify_settings(&setup));
    let mut settings = setup.scp.clone();
    settings.max_iterations = env_or("APSIS_TAYLOR_ITER", 20.0) as usize;
    let mut hook = |v: &apsis::scp::IterateView| {
        let r = v.record;
        println!(
            "it {} accepted {} rho {:?} corrected {:?} radius {} violation {:.3e}",
            r.iteration, r.accepted, r.rho, r.rho_corrected, r.trust_radius, r.max_violation
        );
        None
    };
    let out = apsis::scp::solve_with_hook(&cp, &start.to_vector(), &settings, &mut hook).unwrap();
    cp.verification = None;
    let (p, lambda) = (out.p.clone(), out.penalty_weight);
    let radius = env_or("APSIS_TAYLOR_RADIUS", 1e-3);
    let value = cp.evaluate(&p).unwrap();
    let lin = linearize(&cp, &p, value.clone(), true).unwrap();
    let (scales, (lo, up), n) = (cp.scales(), cp.bounds(), cp.n_vars());
    println!("p = {p:?}\nvalue = {value:?}\nlambda {lambda}, radius {radius}");
    let mut sub = Subproblem::new(
        n,
        cp.n_equalities(),
        cp.n_inequalities(),
        &scales,
        (&lo, &up),
        &cp.linear_constraints(),
        SolverLimits {
            max_iterations: setup.scp.solver_max_iterations,
            time_limit_s: setup.scp.solver_time_limit_s,
            proximal_weight: setup.scp.proximal_weight,
        },
    )
    .unwrap()
    .with_cones(&cp.cone_dimensions())
    .unwrap();
    let data = SubproblemData {
        lin: &lin,
        p: &p,
        radius,
        penalty_weight: lambda,
        curvature: None,
    };
    let x = sub
        .solve(&data, setup.scp.almost_solved_max_residual)
        .unwrap()
        .step_scaled;
    println!("x (scaled) = {x:?}");
    let dp: Vec<f64> = x.iter().zip(&scales).map(|(a, s)| a * s).collect();
    let dot = |row: &[f64]| -> f64 { row.iter().zip(&dp).map(|(a, b)| a * b).sum() };
    let row =
        |m: &nalgebra::DMatrix<f64>, r: usize| -> Vec<f64> { m.row(r).iter().copied().collect() };
    let j_old = value.merit(lambda);
    let names = (cp.equality_names(), cp.inequality_names());
    for k in 0..=6 {
        let t = 0.5f64.powi(k);
        let q: Vec<f64> = (0..n)
            .map(|i| (p[i] + t * dp[i]).clamp(lo[i], up[i]))
            .collect();
        let e = cp.evaluate(&q).unwrap();
        let xt: Vec<f64> = x.iter().map(|v| v * t).collect();
        let (act, pred) = (j_old - e.merit(lambda), j_old - sub.model_merit(&data, &xt));
        println!(
            "t = 1/{}: merit actual {act:+.4e} predicted {pred:+.4e} rho {:.4}",
            1 << k,
            act / pred
        );
        let jd = t * dot(&lin.grad_objective);
        let d = e.objective - value.objective;
        println!("  objective: true {d:+.4e} J d {jd:+.4e}");
        for r in 0..cp.n_equalities() {
            let (d, jd) = (
                e.equalities[r] - value.equalities[r],
                t * dot(&row(&lin.jac_equalities, r)),
            );
            println!(
                "  {}: h {:+.4e} true {d:+.4e} J d {jd:+.4e}",
                names.0[r], value.equalities[r]
            );
        }
        for r in 0..cp.n_inequalities() {
            let (d, jd) = (
                e.inequalities[r] - value.inequalities[r],
                t * dot(&row(&lin.jac_inequalities, r)),
            );
            println!(
                "  {}: g {:+.4e} true {d:+.4e} J d {jd:+.4e}",
                names.1[r], value.inequalities[r]
            );
        }
    }
    if std::env::var("APSIS_TAYLOR_COLUMNS").is_err() {
        return;
    }
    let h = cp.fd_steps();
    let reserve = cp.n_inequalities() - 1;
    for (i, name) in cp.variable_names().iter().enumerate() {
        println!("column {i} ({name}), step {:e}", h[i]);
        for m in [0.25, 1.0, 4.0, 16.0] {
            let (mut a, mut b) = (p.clone(), p.clone());
            a[i] += m * h[i];
            b[i] -= m * h[i];
            if a[i] > up[i] || b[i] < lo[i] {
                println!("  x{m}: outside the box");
                continue;
            }
            let (ea, eb) = (cp.evaluate(&a).unwrap(), cp.evaluate(&b).unwrap());
            let (ra, rb) = (cp.run(&a).unwrap(), cp.run(&b).unwrap());
            let c = |x: f64, y: f64| (x - y) / (2.0 * m * h[i]);
            let back_off = |r: &apsis::optimize::problem::CampaignRun| {
                cp.model.reserve.back_off_kg(r).unwrap()
            };
            println!(
                "  x{m}: f {:+.5e} h {:?} reserve {:+.5e} (margin {:+.5e} kg, back-off {:+.5e} kg)",
                c(ea.objective, eb.objective),
                (0..cp.n_equalities())
                    .map(|r| format!("{:+.5e}", c(ea.equalities[r], eb.equalities[r])))
                    .collect::<Vec<_>>(),
                c(ea.inequalities[reserve], eb.inequalities[reserve]),
                c(ra.fuel_after_deorbit_kg, rb.fuel_after_deorbit_kg),
                c(back_off(&ra), back_off(&rb)),
            );
        }
        println!(
            "  loop: f {:+.5e} h {:?} reserve {:+.5e}",
            lin.grad_objective[i],
            (0..cp.n_equalities())
                .map(|r| format!("{:+.5e}", lin.jac_equalities[(r, i)]))
                .collect::<Vec<_>>(),
            lin.jac_inequalities[(reserve, i)]
        );
    }
}

/// min p0 + p1 subject to p0 p1 = 1 in the box [0.1, 10]^2: the optimum is (1, 1), where
/// the constraint curves like the campaign's eccentricity rows do in the burn phases.
struct Hyperbola;

impl ScpProblem for Hyperbola {
    fn n_vars(&self) -> usize {
        2
    }
    fn n_equalities(&self) -> usize {
        1
    }
    fn n_inequalities(&self) -> usize {
        0
    }
    fn evaluate(&self, p: &[f64]) -> apsis::Result<apsis::scp::Evaluation> {
        Ok(apsis::scp::Evaluation {
            objective: p[0] + p[1],
            equalities: vec![p[0] * p[1] - 1.0],
            inequalities: vec![],
        })
    }
    fn scales(&self) -> Vec<f64> {
        vec![1.0, 0.5]
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.1, 0.1], vec![10.0, 10.0])
    }
}

/// The secant update (`scp::linearize::secant_update`, Broyden's "good" update in the
/// trust-scaled metric) against its two defining properties, on the hyperbola's exact
/// values: the updated Jacobian maps the step onto the change of the values exactly (the
/// secant condition), and it is unchanged along a direction W-orthogonal to the step
/// (W = S^-2). Both hold to rounding (measured 0 and 2e-16); bound 1e-12.
#[test]
fn the_secant_update_meets_the_secant_condition_and_nothing_else() {
    use apsis::scp::linearize::{finite_differences, secant_update};
    let problem = Hyperbola;
    let (p, q) = ([3.0, 0.5], [2.2, 0.9]);
    let old = finite_differences(&problem, &p, problem.evaluate(&p).unwrap(), false).unwrap();
    let value = problem.evaluate(&q).unwrap();
    let scales = problem.scales();
    let new = secant_update(&problem, &old, (&p, &q), value.clone(), &scales)
        .expect("a non-zero step")
        .unwrap();
    assert_eq!(new.n_evaluations, 0);
    let s = [q[0] - p[0], q[1] - p[1]];
    let row = |m: &nalgebra::DMatrix<f64>| [m[(0, 0)], m[(0, 1)]];
    let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
    let y_h = value.equalities[0] - old.value.equalities[0];
    let y_f = value.objective - old.value.objective;
    let secant_miss = (dot(row(&new.jac_equalities), s) - y_h)
        .abs()
        .max((dot([new.grad_objective[0], new.grad_objective[1]], s) - y_f).abs());
    // v with s^T W v = 0: v = (s1 / w1, -s0 / w0) scaled back, W = diag(1/scale^2).
    let w = [1.0 / (scales[0] * scales[0]), 1.0 / (scales[1] * scales[1])];
    let v = [s[1] / w[0], -s[0] / w[1]];
    let unchanged_miss =
        (dot(row(&new.jac_equalities), v) - dot(row(&old.jac_equalities), v)).abs();
    println!(
        "secant miss {secant_miss:e}, change along a W-orthogonal direction {unchanged_miss:e}"
    );
    assert!(secant_miss < 1e-12, "{secant_miss:e}");
    assert!(unchanged_miss < 1e-12, "{unchanged_miss:e}");
    // The constraint's true gradient at q is (q1, q0) = (0.9, 2.2); the update moves the
    // row from p's (0.5, 3.0) towards it along the step: closer than before.
    let err = |r: [f64; 2]| (r[0] - 0.9).hypot(r[1] - 2.2);
    assert!(err(row(&new.jac_equalities)) < err(row(&old.jac_equalities)));
}

/// With secant updates (`jacobian_updates = 3`) the engine reaches the same optimum as with
/// a computed Jacobian at every iterate (the closed form (1, 1)), under the engine's
/// defaults (damped BFGS curvature) and the optimizer's (the plain linear subproblem), and
/// declares convergence only on a computed Jacobian: between the last computed Jacobian
/// (an iteration that spent at least 2n = 4 evaluations on derivatives, or the start) and
/// the `converged` record, no step is accepted. The evaluation counts are printed, not
/// asserted: on two variables a computed Jacobian costs 4 evaluations and the updates
/// need not pay (measured 92 against 133 under the engine's defaults).
#[test]
fn secant_updates_converge_to_the_same_optimum_on_a_computed_jacobian() {
    use apsis::scp::{ScpSettings, ScpStatus};
    let optimizer = apsis::schema::optimizer::default_scp_settings();
    for (name, base) in [("engine", ScpSettings::default()), ("optimizer", optimizer)] {
        let with = |updates: usize| {
            let settings = ScpSettings {
                jacobian_updates: updates,
                ..base.clone()
            };
            apsis::scp::solve(&Hyperbola, &[3.0, 0.5], &settings).unwrap()
        };
        let (without, with) = (with(0), with(3));
        for (o, updates) in [(&without, 0), (&with, 3)] {
            println!(
                "{name} settings, jacobian_updates {updates}: {:?} at {:?} after {} iterations, {} evaluations",
                o.status,
                o.p,
                o.iterations.len(),
                o.n_evaluations
            );
            assert_eq!(o.status, ScpStatus::Converged, "{name}, {updates}");
            // The stopping rule's distance to the optimum: tests/scp.rs TOL_OPTIMUM, 1e-4
            // (the optimizer's looser stopping rule, 2e-5 of the merit: 1e-2).
            let tol = if name == "engine" { 1e-4 } else { 1e-2 };
            let miss = (o.p[0] - 1.0).abs().max((o.p[1] - 1.0).abs());
            assert!(miss < tol, "{name}, {updates}: {:?}", o.p);
        }
        let last = with.iterations.len() - 1;
        assert_eq!(with.iterations[last].event.as_deref(), Some("converged"));
        let computed = with.iterations[..last]
            .iter()
            .rposition(|r| r.n_evaluations >= 4)
            .map_or(0, |k| k + 1);
        assert!(
            with.iterations[computed..last].iter().all(|r| !r.accepted),
            "{name}: a step accepted after the last computed Jacobian"
        );
        // The updates were used: some accepted iteration spent no derivative evaluation.
        assert!(with
            .iterations
            .iter()
            .any(|r| r.accepted && r.n_evaluations < 4));
    }
}
