//! The chance-constrained reserve (issue 22): the second-order cone of the SCvx
//! subproblems against a closed form, and the bad-input refusals of
//! `[optimizer] reserve_probability`.

use apsis::optimize::robust::{normal_cdf, normal_quantile};
use apsis::scp::{self, ConeTerm, Evaluation, ScpProblem, ScpSettings, ScpStatus};
use nalgebra::DMatrix;

/// A scalar Gaussian chance constraint: the margin is `N(x, a^2 x^2 + b^2)` (a mean the
/// design buys, with a spread that grows with it), the cost is `x`, and the requirement
/// `P(margin >= r) >= p`, i.e. `x - z_p sqrt(a^2 x^2 + b^2) >= r`. The optimum is the
/// root of `(x - r)^2 = z^2 (a^2 x^2 + b^2)` above `r`: a closed form the cone must reach.
struct ScalarChance {
    a: f64,
    b: f64,
    r: f64,
    z: f64,
}

impl ScalarChance {
    fn sigma(&self, x: f64) -> [f64; 2] {
        [self.a * x, self.b]
    }
    fn closed_form(&self) -> f64 {
        let (a, b, r, z) = (self.a, self.b, self.r, self.z);
        // (1 - z^2 a^2) x^2 - 2 r x + r^2 - z^2 b^2 = 0, larger root.
        let qa = 1.0 - z * z * a * a;
        let qb = -2.0 * r;
        let qc = r * r - z * z * b * b;
        (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa)
    }
}

impl ScpProblem for ScalarChance {
    fn n_vars(&self) -> usize {
        1
    }
    fn n_equalities(&self) -> usize {
        0
    }
    fn n_inequalities(&self) -> usize {
        1
    }
    fn evaluate(&self, p: &[f64]) -> apsis::Result<Evaluation> {
        let s = self.sigma(p[0]);
        let sd = (s[0] * s[0] + s[1] * s[1]).sqrt();
        Ok(Evaluation {
            objective: p[0],
            equalities: vec![],
            inequalities: vec![self.r - p[0] + self.z * sd],
        })
    }
    fn scales(&self) -> Vec<f64> {
        vec![1.0]
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0], vec![100.0])
    }
    fn cone_dimensions(&self) -> Vec<(usize, usize)> {
        vec![(0, 2)]
    }
    fn cone_terms(&self, p: &[f64], _v: &Evaluation) -> Option<apsis::Result<Vec<ConeTerm>>> {
        let s = self.sigma(p[0]);
        Some(Ok(vec![ConeTerm {
            inequality: 0,
            vector: vec![self.z * s[0], self.z * s[1]],
            jacobian: DMatrix::from_column_slice(2, 1, &[self.z * self.a, 0.0]),
        }]))
    }
}

/// The SCvx loop with the cone reaches the closed-form optimum, where the probability is
/// exactly `p`. Tolerance 1e-6 on `x` (about 10 units): the engine's feasibility
/// tolerance 1e-6 on the constraint, divided by its slope `1 - z a^2 x / sd` (0.8 here).
#[test]
fn the_cone_meets_the_closed_form_of_a_scalar_gaussian() {
    for (p, a) in [(0.99, 0.05), (0.999, 0.1), (0.9, 0.0)] {
        let z = normal_quantile(p);
        let problem = ScalarChance { a, b: 1.0, r: 9.0, z };
        let settings = ScpSettings {
            tol_feasibility: 1e-8,
            max_iterations: 100,
            ..ScpSettings::default()
        };
        let out = scp::solve(&problem, &[20.0], &settings).unwrap();
        assert_eq!(out.status, ScpStatus::Converged, "p {p}");
        let x = out.p[0];
        let exact = problem.closed_form();
        assert!((x - exact).abs() < 1e-6, "p {p}: {x} against {exact}");
        let sd = ((a * x).powi(2) + 1.0).sqrt();
        let reached = normal_cdf((x - 9.0) / sd);
        assert!((reached - p).abs() < 1e-6, "p {p}: reached {reached}");
    }
}

/// The cone's model is exact for this problem (the margin's mean and sd are linear and a
/// norm of a linear map in `x`), so from a start far off a single subproblem with a large
/// trust region lands on the optimum: the subproblem is a true SOCP, not a linearisation.
#[test]
fn one_subproblem_solves_an_exact_cone_model() {
    let z = normal_quantile(0.99);
    let problem = ScalarChance { a: 0.05, b: 1.0, r: 9.0, z };
    let settings = ScpSettings {
        tol_feasibility: 1e-8,
        trust_radius_initial: 50.0,
        trust_radius_max: 50.0,
        max_iterations: 100,
        ..ScpSettings::default()
    };
    let out = scp::solve(&problem, &[40.0], &settings).unwrap();
    assert_eq!(out.status, ScpStatus::Converged);
    let accepted = out.iterations.iter().filter(|r| r.accepted).count();
    assert!((out.p[0] - problem.closed_form()).abs() < 1e-6);
    // A linearised constraint would need several steps from 40 (the sd's slope changes
    // along the way); the cone gets there in one accepted step.
    assert_eq!(accepted, 1, "{:?}", out.iterations.len());
}
