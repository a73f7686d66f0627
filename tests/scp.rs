//! Tests of the SCvx engine (`apsis::scp`) on small nonlinear programs whose optima are known
//! in closed form or from their KKT conditions solved independently here.

use apsis::scp::{
    self, linearize, Curvature, Evaluation, LinearConstraint, ScpOutcome, ScpProblem, ScpSettings,
    ScpStatus,
};
use apsis::{ApsisError, Result};
use nalgebra::DMatrix;
use std::f64::consts::PI;

// ---------------------------------------------------------------------------------------------
// Problem 1: minimise p0 + p1 subject to p0 p1 = 1. By AM-GM, p0 + p1 >= 2 sqrt(p0 p1) = 2
// with equality at p0 = p1 = 1.
// ---------------------------------------------------------------------------------------------

struct Hyperbola {
    /// Evaluations fail inside this disc (centre, radius), standing in for a propagator that
    /// cannot reach a point.
    hole: Option<([f64; 2], f64)>,
}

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
    fn evaluate(&self, p: &[f64]) -> Result<Evaluation> {
        if let Some((c, r)) = self.hole {
            if (p[0] - c[0]).hypot(p[1] - c[1]) < r {
                return Err(ApsisError::Numerical("propagation failed".into()));
            }
        }
        Ok(Evaluation {
            objective: p[0] + p[1],
            equalities: vec![p[0] * p[1] - 1.0],
            inequalities: vec![],
        })
    }
    fn scales(&self) -> Vec<f64> {
        vec![1.0, 1.0]
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.1, 0.1], vec![10.0, 10.0])
    }
    fn equality_names(&self) -> Vec<String> {
        vec!["product = 1".into()]
    }
}

/// Distance to the optimum allowed at convergence. Near the optimum the linear model errs by
/// the curvature term |dp|^2 / 2; the run stops when the predicted decrease is below
/// tol_predicted_decrease (1e-9 relative), i.e. once the iterate is within ~sqrt(1e-9) of
/// stationarity along the curve. 1e-4 bounds that with margin.
const TOL_OPTIMUM: f64 = 1e-4;

#[test]
fn hyperbola_reaches_one_one() {
    let problem = Hyperbola { hole: None };
    let mut hook_calls = 0;
    let outcome = scp::solve_with_hook(
        &problem,
        &[3.0, 0.5],
        &ScpSettings::default(),
        &mut |view| {
            hook_calls += 1;
            // A caller's verification: re-evaluate the iterate independently.
            Some(format!("p0 p1 = {:.9}", view.p[0] * view.p[1]))
        },
    )
    .unwrap();
    assert_eq!(outcome.status, ScpStatus::Converged, "{}", log(&outcome));
    assert!((outcome.p[0] - 1.0).abs() < TOL_OPTIMUM, "{:?}", outcome.p);
    assert!((outcome.p[1] - 1.0).abs() < TOL_OPTIMUM, "{:?}", outcome.p);
    assert!((outcome.evaluation.objective - 2.0).abs() < TOL_OPTIMUM);
    assert!(outcome.max_violation <= ScpSettings::default().tol_feasibility);
    // One hook call and one verification note per logged iteration.
    assert_eq!(hook_calls, outcome.iterations.len());
    assert!(outcome.iterations.iter().all(|r| r.verification.is_some()));
    // Each evaluated candidate (first and second-order corrected) costs 1 evaluation, the
    // derivatives at an accepted point 2n = 4; a stationary iteration costs none.
    for r in &outcome.iterations {
        let candidates = usize::from(r.rho.is_some()) + usize::from(r.rho_corrected.is_some());
        assert_eq!(
            r.n_evaluations,
            candidates + 4 * usize::from(r.accepted),
            "{r:?}"
        );
    }
    let total: usize = outcome.iterations.iter().map(|r| r.n_evaluations).sum();
    // Plus the start point and its derivatives.
    assert_eq!(outcome.n_evaluations, total + 5);
    println!("hyperbola: {} iterations", outcome.iterations.len());
}

#[test]
fn failed_evaluation_rejects_and_shrinks() {
    // Find the first candidate of an undisturbed run, then make the propagator fail there.
    let free = scp::solve(
        &Hyperbola { hole: None },
        &[3.0, 0.5],
        &ScpSettings {
            max_iterations: 1,
            ..ScpSettings::default()
        },
    )
    .unwrap();
    assert!(free.iterations[0].accepted);
    let first = [free.p[0], free.p[1]];
    let problem = Hyperbola {
        hole: Some((first, 1e-3)),
    };
    let outcome = scp::solve(&problem, &[3.0, 0.5], &ScpSettings::default()).unwrap();
    let r0 = &outcome.iterations[0];
    assert!(!r0.accepted);
    assert!(r0
        .event
        .as_deref()
        .unwrap()
        .contains("candidate evaluation failed"));
    assert_eq!(r0.n_evaluations, 1);
    // The radius is halved after the failure (rule of the design notes).
    assert_eq!(outcome.iterations[1].trust_radius, 0.5 * r0.trust_radius);
    assert_eq!(outcome.status, ScpStatus::Converged, "{}", log(&outcome));
    assert!((outcome.p[0] - 1.0).abs() < TOL_OPTIMUM && (outcome.p[1] - 1.0).abs() < TOL_OPTIMUM);
}

// ---------------------------------------------------------------------------------------------
// Problem 2: minimise (p0 - 2)^2 + (p1 - 2)^2 subject to p0^2 + p1^2 <= 2 and the box bound
// p0 <= 0.5. Both constraints are active at p* = (0.5, sqrt(1.75)); KKT: -grad f = (3, 2 -
// sqrt 1.75) = mu_box (1, 0) + mu_disc (1, 2 sqrt 1.75) with mu_disc = 0.256, mu_box = 2.744,
// both positive, and f is strictly convex on the convex feasible set, so p* is the optimum.
// ---------------------------------------------------------------------------------------------

struct DiscAndBox {
    with_hessian: bool,
}

impl ScpProblem for DiscAndBox {
    fn n_vars(&self) -> usize {
        2
    }
    fn n_equalities(&self) -> usize {
        0
    }
    fn n_inequalities(&self) -> usize {
        1
    }
    fn evaluate(&self, p: &[f64]) -> Result<Evaluation> {
        Ok(Evaluation {
            objective: (p[0] - 2.0).powi(2) + (p[1] - 2.0).powi(2),
            equalities: vec![],
            inequalities: vec![p[0] * p[0] + p[1] * p[1] - 2.0],
        })
    }
    fn scales(&self) -> Vec<f64> {
        vec![0.5, 0.5]
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-3.0, -3.0], vec![0.5, 3.0])
    }
    fn inequality_names(&self) -> Vec<String> {
        vec!["disc".into()]
    }
    fn objective_hessian(&self, _p: &[f64]) -> Option<DMatrix<f64>> {
        self.with_hessian
            .then(|| DMatrix::from_diagonal_element(2, 2, 2.0))
    }
}

#[test]
fn disc_and_box_active() {
    let expected = [0.5, 1.75_f64.sqrt()];
    for curvature in [
        Curvature::ObjectiveHessian,
        Curvature::DampedBfgs,
        Curvature::Linear,
    ] {
        let with_hessian = curvature == Curvature::ObjectiveHessian;
        let outcome = scp::solve(
            &DiscAndBox { with_hessian },
            &[-2.0, -1.0],
            &ScpSettings {
                curvature,
                ..ScpSettings::default()
            },
        )
        .unwrap();
        assert_eq!(outcome.status, ScpStatus::Converged, "{}", log(&outcome));
        // The box bound is exact: the iterate never leaves it.
        assert!(outcome.p[0] <= 0.5);
        for (got, want) in outcome.p.iter().zip(expected) {
            assert!(
                (got - want).abs() < TOL_OPTIMUM,
                "{curvature:?}: {:?}",
                outcome.p
            );
        }
        println!(
            "disc ({curvature:?}): {} iterations",
            outcome.iterations.len()
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Problem 3, shaped like a campaign: three burns with epochs e_k (revolutions from the
// campaign start) and durations d_k (minutes).
// - fuel F = mdot0 tau (1 - exp(-D / tau)), D = sum d_k: increasing and concave (blow-down);
// - each burn's effect is w(phi_k) g(d_k) with the burn-centre phase phi_k = e_k + d_k / (2T),
//   efficiency w(phi) = 1 - beta sin^2(pi phi) (best at the apsis, phi integer) and finite-burn
//   gain g(d) = d - gamma d^2; the terminal equality is sum_k w(phi_k) g(d_k) = A;
// - exact bounds e_k >= 0, d_k in [0.5, 30]; spacing e_{k+1} >= e_k + d_k / T + c;
//   deadline e_3 + d_3 / T <= E.
// ---------------------------------------------------------------------------------------------

const PERIOD_MIN: f64 = 95.0;
const BETA: f64 = 0.3;
const GAMMA_PER_MIN: f64 = 0.01;
const TARGET_MIN: f64 = 27.0;
const CHECKOUT_REV: f64 = 0.5;
const DEADLINE_REV: f64 = 1.9;
const MDOT0_KG_PER_MIN: f64 = 0.1;
const TAU_MIN: f64 = 60.0;

struct Campaign;

fn efficiency(phi_rev: f64) -> f64 {
    1.0 - BETA * (PI * phi_rev).sin().powi(2)
}
fn gain_min(d_min: f64) -> f64 {
    d_min - GAMMA_PER_MIN * d_min * d_min
}
fn fuel_kg(total_min: f64) -> f64 {
    MDOT0_KG_PER_MIN * TAU_MIN * (1.0 - (-total_min / TAU_MIN).exp())
}

impl ScpProblem for Campaign {
    fn n_vars(&self) -> usize {
        6
    }
    fn n_equalities(&self) -> usize {
        1
    }
    fn n_inequalities(&self) -> usize {
        0
    }
    fn evaluate(&self, p: &[f64]) -> Result<Evaluation> {
        let (e, d) = p.split_at(3);
        let effect: f64 = (0..3)
            .map(|k| efficiency(e[k] + d[k] / (2.0 * PERIOD_MIN)) * gain_min(d[k]))
            .sum();
        Ok(Evaluation {
            objective: fuel_kg(d.iter().sum()),
            // In units of 10 gain-minutes, so that the residual is O(1).
            equalities: vec![(effect - TARGET_MIN) / 10.0],
            inequalities: vec![],
        })
    }
    fn scales(&self) -> Vec<f64> {
        // An eighth of an orbit in epoch, five minutes in duration.
        vec![0.125, 0.125, 0.125, 5.0, 5.0, 5.0]
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (
            vec![0.0, 0.0, 0.0, 0.5, 0.5, 0.5],
            vec![3.0, 3.0, 3.0, 30.0, 30.0, 30.0],
        )
    }
    fn linear_constraints(&self) -> Vec<LinearConstraint> {
        let mut c: Vec<LinearConstraint> = (0..2)
            .map(|k| LinearConstraint {
                name: format!("spacing burn {} after burn {}", k + 2, k + 1),
                coefficients: vec![(k, 1.0), (3 + k, 1.0 / PERIOD_MIN), (k + 1, -1.0)],
                upper: -CHECKOUT_REV,
            })
            .collect();
        c.push(LinearConstraint {
            name: "deadline".into(),
            coefficients: vec![(2, 1.0), (5, 1.0 / PERIOD_MIN)],
            upper: DEADLINE_REV,
        });
        c
    }
    fn variable_names(&self) -> Vec<String> {
        ["e1_rev", "e2_rev", "e3_rev", "d1_min", "d2_min", "d3_min"]
            .map(String::from)
            .to_vec()
    }
    fn equality_names(&self) -> Vec<String> {
        vec!["terminal effect".into()]
    }
}

/// Reference optimum from the KKT conditions, solved here by nested bisection.
///
/// Near the start used below, burn 1 is held at the campaign start (e1 = 0: w decreases with
/// phase on (0, 1/2), so it would move earlier), burn 2 sits on the apsis (phi2 = 1, w = 1)
/// and burn 3 is pushed against the deadline (w increases with phase on (3/2, 2)), so
/// phi3 = E - d3 / (2T). Spacing is then slack. Since F is increasing in D, minimising F is
/// minimising D, and with W_k(d) the effect of burn k along its active constraints the
/// Lagrange conditions are W_k'(d_k) = nu for all k and sum W_k(d_k) = A.
fn campaign_reference() -> [f64; 6] {
    let w1 = |d: f64| efficiency(d / (2.0 * PERIOD_MIN)) * gain_min(d);
    let w2 = gain_min;
    let w3 = |d: f64| efficiency(DEADLINE_REV - d / (2.0 * PERIOD_MIN)) * gain_min(d);
    let deriv = |f: &dyn Fn(f64) -> f64, d: f64| {
        // Central difference with h = 1e-4 min: error h^2 f'''/6 ~ 1e-10, far below the
        // tolerance of the comparison.
        let h = 1e-4;
        (f(d + h) - f(d - h)) / (2.0 * h)
    };
    // Each W_k' is decreasing on [0.5, 30]: invert it by bisection.
    let invert = |f: &dyn Fn(f64) -> f64, nu: f64| {
        let (mut lo, mut hi) = (0.5, 30.0);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if deriv(f, mid) > nu {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let durations = |nu: f64| [invert(&w1, nu), invert(&w2, nu), invert(&w3, nu)];
    let (mut lo, mut hi) = (0.45, 0.95);
    for _ in 0..100 {
        let nu = 0.5 * (lo + hi);
        let d = durations(nu);
        // A larger nu means shorter burns and less effect.
        if w1(d[0]) + w2(d[1]) + w3(d[2]) > TARGET_MIN {
            lo = nu;
        } else {
            hi = nu;
        }
    }
    let d = durations(0.5 * (lo + hi));
    [
        0.0,
        1.0 - d[1] / (2.0 * PERIOD_MIN),
        DEADLINE_REV - d[2] / PERIOD_MIN,
        d[0],
        d[1],
        d[2],
    ]
}

/// Poor start: epochs a fifth of an orbit from the optimum, durations a third of it.
const CAMPAIGN_START: [f64; 6] = [0.2, 1.2, 1.75, 3.0, 3.0, 3.0];

#[test]
fn campaign_shaped_problem_converges_from_a_poor_start() {
    let reference = campaign_reference();
    let outcome = scp::solve(&Campaign, &CAMPAIGN_START, &ScpSettings::default()).unwrap();
    assert_eq!(outcome.status, ScpStatus::Converged, "{}", log(&outcome));
    // Epochs to 1e-4 revolution (0.6 s of a 95 min orbit) and durations to 1e-3 min: the
    // stopping rule leaves an error of order sqrt(tol_predicted_decrease) in scaled units.
    const TOL_EPOCH_REV: f64 = 1e-4;
    const TOL_DURATION_MIN: f64 = 1e-3;
    for k in 0..3 {
        assert!(
            (outcome.p[k] - reference[k]).abs() < TOL_EPOCH_REV,
            "epoch {k}: {} vs {}\n{}",
            outcome.p[k],
            reference[k],
            log(&outcome)
        );
        assert!(
            (outcome.p[3 + k] - reference[3 + k]).abs() < TOL_DURATION_MIN,
            "duration {k}: {} vs {}",
            outcome.p[3 + k],
            reference[3 + k]
        );
    }
    // The exact constraints hold exactly (to the interior-point tolerance).
    for c in Campaign.linear_constraints() {
        assert!(c.value(&outcome.p) <= c.upper + 1e-8, "{}", c.name);
    }
    let fuel_ref = fuel_kg(reference[3..].iter().sum());
    assert!((outcome.evaluation.objective - fuel_ref).abs() < 1e-4);
    println!(
        "campaign: {} iterations, {} evaluations, p = {:?}, reference {:?}",
        outcome.iterations.len(),
        outcome.n_evaluations,
        outcome.p,
        reference
    );
}

#[test]
fn parallel_and_serial_runs_are_bit_identical() {
    let run = |parallel| {
        scp::solve(
            &Campaign,
            &CAMPAIGN_START,
            &ScpSettings {
                parallel,
                ..ScpSettings::default()
            },
        )
        .unwrap()
    };
    let (a, b) = (run(true), run(false));
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.p), bits(&b.p));
    assert_eq!(a.evaluation, b.evaluation);
    assert_eq!(a.iterations.len(), b.iterations.len());
    for (ra, rb) in a.iterations.iter().zip(&b.iterations) {
        // Everything but the measured solve time.
        let mut rb = rb.clone();
        rb.solve_time_s = ra.solve_time_s;
        assert_eq!(ra, &rb);
    }
}

// ---------------------------------------------------------------------------------------------
// Problem 4, infeasible: p in [0, 1]^2 and p0^2 + p1^2 = 5. The residual |p0^2 + p1^2 - 5| is
// smallest at the corner (1, 1), where it is 3: the run must end there naming the constraint.
// ---------------------------------------------------------------------------------------------

struct OutOfReach;

impl ScpProblem for OutOfReach {
    fn n_vars(&self) -> usize {
        2
    }
    fn n_equalities(&self) -> usize {
        1
    }
    fn n_inequalities(&self) -> usize {
        0
    }
    fn evaluate(&self, p: &[f64]) -> Result<Evaluation> {
        Ok(Evaluation {
            objective: p[0] + p[1],
            equalities: vec![p[0] * p[0] + p[1] * p[1] - 5.0],
            inequalities: vec![],
        })
    }
    fn scales(&self) -> Vec<f64> {
        vec![0.25, 0.25]
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0, 0.0], vec![1.0, 1.0])
    }
    fn equality_names(&self) -> Vec<String> {
        vec!["radius squared = 5".into()]
    }
}

#[test]
fn infeasible_problem_names_the_constraint() {
    let outcome = scp::solve(&OutOfReach, &[0.2, 0.3], &ScpSettings::default()).unwrap();
    match &outcome.status {
        ScpStatus::Infeasible {
            constraint,
            violation,
        } => {
            assert_eq!(constraint, "radius squared = 5");
            // The corner is a vertex of the box: reached exactly up to the IPM tolerance.
            assert!((violation - 3.0).abs() < 1e-6, "{violation}");
        }
        other => panic!("expected Infeasible, got {other:?}\n{}", log(&outcome)),
    }
    assert!((outcome.p[0] - 1.0).abs() < 1e-6 && (outcome.p[1] - 1.0).abs() < 1e-6);
    assert_eq!(outcome.penalty_weight, ScpSettings::default().penalty_max);
    // The outcome serialises for the JSON report, status included.
    let json = serde_json::to_string(&outcome).unwrap();
    assert!(json.contains("\"status\":\"Infeasible\""), "{json}");
    let back: ScpOutcome = serde_json::from_str(&json).unwrap();
    assert_eq!(back.status, outcome.status);
}

// ---------------------------------------------------------------------------------------------
// Jacobians by finite differences against analytic derivatives of the campaign problem.
// ---------------------------------------------------------------------------------------------

#[test]
fn finite_difference_jacobian_matches_analytic() {
    // e1 sits on its lower bound, so its column uses the one-sided second-order stencil.
    let p = [0.0, 1.2, 1.75, 3.0, 7.0, 12.0];
    let value = Campaign.evaluate(&p).unwrap();
    let lin = linearize::finite_differences(&Campaign, &p, value, true).unwrap();
    assert_eq!(lin.n_evaluations, 12);
    let total: f64 = p[3..].iter().sum();
    let dfuel = MDOT0_KG_PER_MIN * (-total / TAU_MIN).exp();
    for k in 0..3 {
        let (e, d) = (p[k], p[3 + k]);
        let phi = e + d / (2.0 * PERIOD_MIN);
        let w = efficiency(phi);
        let dw_dphi = -BETA * PI * (2.0 * PI * phi).sin();
        let g = gain_min(d);
        let dg = 1.0 - 2.0 * GAMMA_PER_MIN * d;
        let dh_de = dw_dphi * g / 10.0;
        let dh_dd = (dw_dphi / (2.0 * PERIOD_MIN) * g + w * dg) / 10.0;
        // Truncation h^2 f'''/6 with h = 1e-5 scale is ~1e-10; rounding eps |h| / step is
        // ~2e-16 * 2 / 1.25e-6 = 4e-10 on the epochs. 1e-8 covers both with margin.
        const TOL: f64 = 1e-8;
        assert!((lin.jac_equalities[(0, k)] - dh_de).abs() < TOL, "dh/de{k}");
        assert!(
            (lin.jac_equalities[(0, 3 + k)] - dh_dd).abs() < TOL,
            "dh/dd{k}"
        );
        assert!(lin.grad_objective[k].abs() < TOL, "df/de{k}");
        assert!((lin.grad_objective[3 + k] - dfuel).abs() < TOL, "df/dd{k}");
    }
}

#[test]
fn start_violating_a_linear_constraint_is_an_error() {
    // Burn 2 before burn 1 has finished and checked out.
    let start = [0.5, 0.6, 1.75, 3.0, 3.0, 3.0];
    let err = scp::solve(&Campaign, &start, &ScpSettings::default()).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("spacing burn 2 after burn 1"), "{msg}");
}

/// The iteration log, for failure messages.
fn log(outcome: &ScpOutcome) -> String {
    outcome
        .iterations
        .iter()
        .map(|r| {
            format!(
                "{:3} J {:.9} f {:.9} viol {:.2e} r {:.2e} acc {} rho {:?} pred {:?} {} {:?}",
                r.iteration,
                r.merit,
                r.objective,
                r.max_violation,
                r.trust_radius,
                r.accepted,
                r.rho,
                r.predicted_decrease,
                r.solver_status,
                r.event
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The hyperbola with an independent "verification" that refuses every point with
/// `p0 < P0_MIN` (standing in for a high-fidelity re-simulation that disagrees there). The
/// constrained optimum of `p0 + p1` on `p0 p1 = 1` with `p0 >= P0_MIN > 1` is
/// `(P0_MIN, 1 / P0_MIN)` (the objective grows with p0 beyond 1 along the curve).
struct VerifiedHyperbola;

const P0_MIN: f64 = 1.5;

impl ScpProblem for VerifiedHyperbola {
    fn n_vars(&self) -> usize {
        2
    }
    fn n_equalities(&self) -> usize {
        1
    }
    fn n_inequalities(&self) -> usize {
        0
    }
    fn evaluate(&self, p: &[f64]) -> Result<Evaluation> {
        Hyperbola { hole: None }.evaluate(p)
    }
    fn scales(&self) -> Vec<f64> {
        vec![1.0, 1.0]
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.1, 0.1], vec![10.0, 10.0])
    }
    fn verify(&self, p: &[f64], _value: &Evaluation) -> Option<Result<scp::Verdict>> {
        let passed = p[0] >= P0_MIN;
        Some(Ok(scp::Verdict {
            passed,
            failure: (!passed).then(|| format!("p0 = {} < {P0_MIN}", p[0])),
            record: format!("p0 = {}", p[0]),
        }))
    }
}

/// A candidate that fails verification is never accepted: it is rejected and the trust
/// region shrinks (issue 10, item 4). Every accepted point, and the one returned, passed.
#[test]
fn failed_verification_rejects_the_step() {
    let outcome = scp::solve(&VerifiedHyperbola, &[3.0, 0.5], &ScpSettings::default()).unwrap();
    assert_eq!(outcome.verified, Some(true));
    assert!(outcome.start_verification.as_ref().unwrap().passed);
    let mut rejected_by_verification = 0;
    for r in &outcome.iterations {
        if let Some(v) = &r.candidate_verification {
            assert_eq!(r.accepted, v.passed, "{r:?}");
            if !v.passed {
                rejected_by_verification += 1;
                assert_eq!(r.decision, Some(scp::TrustDecision::RejectShrink));
            }
        }
    }
    // The unverified optimum (1, 1) lies beyond the verified region, so the run must have
    // met the verification at least once.
    assert!(rejected_by_verification > 0, "{}", log(&outcome));
    assert!(outcome.p[0] >= P0_MIN, "{:?}", outcome.p);
    // It ends near the verified region's best point (P0_MIN, 1/P0_MIN), approached from
    // above as the trust region shrinks.
    assert!(
        outcome.p[0] - P0_MIN < 0.1,
        "{:?} {}",
        outcome.p,
        log(&outcome)
    );
}

/// `verified` is the verdict of a check that ran on the returned point (issue 24): from a
/// start the verification refuses, the run's answer is verified only if it moved into the
/// region the verification accepts, and the start's own verdict stays a failure.
#[test]
fn verified_is_the_verdict_on_the_returned_point() {
    let outcome = scp::solve(
        &VerifiedHyperbola,
        &[1.2, 1.0 / 1.2],
        &ScpSettings::default(),
    )
    .unwrap();
    assert!(!outcome.start_verification.as_ref().unwrap().passed);
    assert_eq!(
        outcome.verified,
        Some(outcome.p[0] >= P0_MIN),
        "{}",
        log(&outcome)
    );
    // A problem with no verification: no check ran, so nothing is claimed.
    let plain = scp::solve(
        &Hyperbola { hole: None },
        &[3.0, 0.5],
        &ScpSettings::default(),
    )
    .unwrap();
    assert_eq!(plain.verified, None);
}
