//! First-order model of an [`ScpProblem`] at a point: finite-difference Jacobians.
//!
//! Central differences `f'(p) = (f(p + h e_i) - f(p - h e_i)) / (2h) + O(h^2)` need `2n`
//! evaluations, all independent, so they run in parallel with rayon. Where `p_i +- h` would
//! leave the box bounds the second-order one-sided formula is used instead,
//! `f'(p) = (-3 f(p) + 4 f(p + h) - f(p + 2h)) / (2h) + O(h^2)` (or its mirror image), which
//! also costs two evaluations (Fornberg 1988 coefficients). The perturbed points are built
//! and reduced in a fixed order, so a parallel run gives the same bits as a serial one.

use super::{ConeTerm, Evaluation, Jacobian, ScpProblem};
use crate::{ApsisError, Result};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Values and first derivatives at a point, in unscaled units.
#[derive(Debug, Clone, PartialEq)]
pub struct Linearization {
    /// Values at the point.
    pub value: Evaluation,
    /// Objective gradient `df/dp`.
    pub grad_objective: Vec<f64>,
    /// Equality Jacobian `dh/dp` (`n_equalities x n_vars`).
    pub jac_equalities: DMatrix<f64>,
    /// Inequality Jacobian `dg/dp` (`n_inequalities x n_vars`).
    pub jac_inequalities: DMatrix<f64>,
    /// Evaluations spent on the derivatives.
    pub n_evaluations: usize,
    /// Second-order-cone forms of inequalities ([`ScpProblem::cone_terms`]), if any.
    pub cones: Vec<ConeTerm>,
}

/// Which difference formula a variable uses.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Stencil {
    /// `p - h`, `p + h`.
    Central,
    /// `p + h`, `p + 2h` (lower bound too close).
    Forward,
    /// `p - h`, `p - 2h` (upper bound too close).
    Backward,
}

/// Linearises `problem` at `p`, where `value = problem.evaluate(p)`: the problem's own
/// Jacobian if it supplies one, else finite differences (in parallel if `parallel`), with
/// the problem's cone terms.
pub fn linearize(
    problem: &dyn ScpProblem,
    p: &[f64],
    value: Evaluation,
    parallel: bool,
) -> Result<Linearization> {
    let mut lin = linearize_functions(problem, p, value, parallel)?;
    if let Some(cones) = problem.cone_terms(p, &lin.value) {
        lin.cones = cones?;
        check_cones(problem, &lin.cones)?;
    }
    Ok(lin)
}

/// The cone terms must match [`ScpProblem::cone_dimensions`] and be finite.
fn check_cones(problem: &dyn ScpProblem, cones: &[ConeTerm]) -> Result<()> {
    let dims = problem.cone_dimensions();
    let shape: Vec<(usize, usize)> = cones
        .iter()
        .map(|c| (c.inequality, c.vector.len()))
        .collect();
    if shape != dims {
        return Err(ApsisError::Numerical(format!(
            "scp: cone terms {shape:?} do not match the declared cones {dims:?}"
        )));
    }
    for c in cones {
        let finite =
            c.vector.iter().all(|v| v.is_finite()) && c.jacobian.iter().all(|v| v.is_finite());
        if !finite || c.jacobian.nrows() != c.vector.len() || c.jacobian.ncols() != problem.n_vars()
        {
            return Err(ApsisError::Numerical(format!(
                "scp: cone term of inequality {} is not finite or has a {}x{} Jacobian",
                c.inequality,
                c.jacobian.nrows(),
                c.jacobian.ncols()
            )));
        }
    }
    Ok(())
}

fn linearize_functions(
    problem: &dyn ScpProblem,
    p: &[f64],
    value: Evaluation,
    parallel: bool,
) -> Result<Linearization> {
    if let Some(jacobian) = problem.jacobian(p, &value) {
        let jac = jacobian?;
        check_jacobian(problem, &jac)?;
        return Ok(Linearization {
            value,
            grad_objective: jac.objective,
            jac_equalities: jac.equalities,
            jac_inequalities: jac.inequalities,
            n_evaluations: 0,
            cones: Vec::new(),
        });
    }
    finite_differences(problem, p, value, parallel)
}

/// Central (or one-sided second-order) finite differences of `problem` at `p`.
pub fn finite_differences(
    problem: &dyn ScpProblem,
    p: &[f64],
    value: Evaluation,
    parallel: bool,
) -> Result<Linearization> {
    let n = problem.n_vars();
    let steps = problem.fd_steps();
    let (lb, ub) = problem.bounds();
    let stencils: Vec<Stencil> = (0..n)
        .map(|i| stencil(p[i], steps[i], lb[i], ub[i]))
        .collect();

    // Job 2i and 2i+1 are the two perturbed points of variable i.
    let job = |k: usize| -> Result<Evaluation> {
        let i = k / 2;
        let offset = match (stencils[i], k % 2) {
            (Stencil::Central, 0) => -steps[i],
            (Stencil::Central, _) => steps[i],
            (Stencil::Forward, 0) => steps[i],
            (Stencil::Forward, _) => 2.0 * steps[i],
            (Stencil::Backward, 0) => -steps[i],
            (Stencil::Backward, _) => -2.0 * steps[i],
        };
        let mut q = p.to_vec();
        q[i] += offset;
        let e = problem.evaluate(&q).map_err(|err| {
            ApsisError::Numerical(format!(
                "scp: finite difference of `{}` at {} failed: {err}",
                problem.variable_names().get(i).map_or("?", |s| s.as_str()),
                q[i]
            ))
        })?;
        e.check(problem)?;
        Ok(e)
    };
    let evaluations: Vec<Result<Evaluation>> = if parallel {
        (0..2 * n).into_par_iter().map(job).collect()
    } else {
        (0..2 * n).map(job).collect()
    };
    let evaluations = evaluations.into_iter().collect::<Result<Vec<_>>>()?;

    let m_e = problem.n_equalities();
    let m_i = problem.n_inequalities();
    let mut grad = vec![0.0; n];
    let mut jac_e = DMatrix::zeros(m_e, n);
    let mut jac_i = DMatrix::zeros(m_i, n);
    for i in 0..n {
        let (a, b) = (&evaluations[2 * i], &evaluations[2 * i + 1]);
        let d = |f0: f64, fa: f64, fb: f64| derivative(stencils[i], steps[i], f0, fa, fb);
        grad[i] = d(value.objective, a.objective, b.objective);
        for r in 0..m_e {
            jac_e[(r, i)] = d(value.equalities[r], a.equalities[r], b.equalities[r]);
        }
        for r in 0..m_i {
            jac_i[(r, i)] = d(value.inequalities[r], a.inequalities[r], b.inequalities[r]);
        }
    }
    Ok(Linearization {
        value,
        grad_objective: grad,
        jac_equalities: jac_e,
        jac_inequalities: jac_i,
        n_evaluations: 2 * n,
        cones: Vec::new(),
    })
}

/// Picks a stencil that keeps the perturbed points inside `[lb, ub]` where possible.
fn stencil(p: f64, h: f64, lb: f64, ub: f64) -> Stencil {
    let low_ok = p - h >= lb;
    let high_ok = p + h <= ub;
    match (low_ok, high_ok) {
        (false, true) if p + 2.0 * h <= ub => Stencil::Forward,
        (true, false) if p - 2.0 * h >= lb => Stencil::Backward,
        // Interior, or a box narrower than the stencil: central differences regardless.
        _ => Stencil::Central,
    }
}

/// The derivative from the values at the centre `f0` and the two stencil points `fa`, `fb`
/// (ordered as the jobs above).
fn derivative(stencil: Stencil, h: f64, f0: f64, fa: f64, fb: f64) -> f64 {
    match stencil {
        Stencil::Central => (fb - fa) / (2.0 * h),
        Stencil::Forward => (-3.0 * f0 + 4.0 * fa - fb) / (2.0 * h),
        Stencil::Backward => (3.0 * f0 - 4.0 * fa + fb) / (2.0 * h),
    }
}

fn check_jacobian(problem: &dyn ScpProblem, jac: &Jacobian) -> Result<()> {
    let n = problem.n_vars();
    let dims_ok = jac.objective.len() == n
        && jac.equalities.shape() == (problem.n_equalities(), n)
        && jac.inequalities.shape() == (problem.n_inequalities(), n);
    if !dims_ok {
        return Err(ApsisError::Numerical(
            "scp: supplied Jacobian has the wrong dimensions".into(),
        ));
    }
    let finite = jac.objective.iter().all(|v| v.is_finite())
        && jac.equalities.iter().all(|v| v.is_finite())
        && jac.inequalities.iter().all(|v| v.is_finite());
    if !finite {
        return Err(ApsisError::Numerical(
            "scp: supplied Jacobian has a non-finite entry".into(),
        ));
    }
    Ok(())
}

/// A step `s`, its weighted form `W s` and `s^T W s`, for [`secant_update`].
struct Secant<'a> {
    s: &'a [f64],
    ws: &'a [f64],
    sws: f64,
}

impl Secant<'_> {
    /// One row's gradient `row` updated so that `row . s = dy`.
    fn row(&self, row: &mut [f64], dy: f64) {
        let js: f64 = row.iter().zip(self.s).map(|(a, b)| a * b).sum();
        let c = (dy - js) / self.sws;
        for (v, w) in row.iter_mut().zip(self.ws) {
            *v += c * w;
        }
    }
}

/// The linearisation at `p_new` (where the problem's values are `value`) from the one at
/// `p_old`, `old`, by Broyden's (1965) "good" rank-one secant update, no evaluation spent:
/// every row `r` of the Jacobian (and the objective gradient) becomes
/// `J_r + (y_r - J_r s) (W s)^T / (s^T W s)` with `s = p_new - p_old`, `y` the change of
/// the values and `W = S^-2` the inverse squared trust scales (so that each variable's
/// share of the step is measured in trust steps). The updated Jacobian meets the secant
/// condition `J s = y` exactly: it carries the curvature seen along the step, and is left
/// unchanged in every direction `W`-orthogonal to it (Dennis & Schnabel 1996, section 8.1).
/// The cone terms are the problem's own at `p_new`. `None` for a zero step.
pub fn secant_update(
    problem: &dyn ScpProblem,
    old: &Linearization,
    (p_old, p_new): (&[f64], &[f64]),
    value: Evaluation,
    scales: &[f64],
) -> Option<Result<Linearization>> {
    let n = p_old.len();
    let s: Vec<f64> = (0..n).map(|j| p_new[j] - p_old[j]).collect();
    let ws: Vec<f64> = (0..n).map(|j| s[j] / (scales[j] * scales[j])).collect();
    let sws: f64 = s.iter().zip(&ws).map(|(a, b)| a * b).sum();
    if !(sws.is_finite() && sws > 0.0) {
        return None;
    }
    let step = Secant {
        s: &s,
        ws: &ws,
        sws,
    };
    let mut lin = Linearization {
        value,
        n_evaluations: 0,
        cones: Vec::new(),
        ..old.clone()
    };
    step.row(
        &mut lin.grad_objective,
        lin.value.objective - old.value.objective,
    );
    for (jac, new, was) in [
        (
            &mut lin.jac_equalities,
            &lin.value.equalities,
            &old.value.equalities,
        ),
        (
            &mut lin.jac_inequalities,
            &lin.value.inequalities,
            &old.value.inequalities,
        ),
    ] {
        for r in 0..jac.nrows() {
            let mut row: Vec<f64> = jac.row(r).iter().copied().collect();
            step.row(&mut row, new[r] - was[r]);
            for (j, v) in row.into_iter().enumerate() {
                jac[(r, j)] = v;
            }
        }
    }
    Some((|| {
        if let Some(cones) = problem.cone_terms(p_new, &lin.value) {
            lin.cones = cones?;
            check_cones(problem, &lin.cones)?;
        }
        Ok(lin)
    })())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The one-sided formulas are exact for quadratics (their error term is h^2 f'''/3).
    #[test]
    fn one_sided_stencils_are_exact_on_quadratics() {
        let f = |x: f64| 3.0 * x * x - 2.0 * x + 1.0;
        let (x, h) = (0.7_f64, 1e-3_f64);
        let exact = 6.0 * x - 2.0;
        let fwd = derivative(Stencil::Forward, h, f(x), f(x + h), f(x + 2.0 * h));
        let bwd = derivative(Stencil::Backward, h, f(x), f(x - h), f(x - 2.0 * h));
        // Rounding: 4 |f| eps / (2h) with |f| ~ 1, eps = 2.2e-16, h = 1e-3 gives ~5e-13.
        const TOL: f64 = 1e-11;
        assert!((fwd - exact).abs() < TOL, "{fwd} vs {exact}");
        assert!((bwd - exact).abs() < TOL, "{bwd} vs {exact}");
    }

    #[test]
    fn stencil_respects_bounds() {
        assert_eq!(stencil(0.0, 0.1, 0.0, 1.0), Stencil::Forward);
        assert_eq!(stencil(1.0, 0.1, 0.0, 1.0), Stencil::Backward);
        assert_eq!(stencil(0.5, 0.1, 0.0, 1.0), Stencil::Central);
        assert_eq!(
            stencil(0.5, 0.1, f64::NEG_INFINITY, f64::INFINITY),
            Stencil::Central
        );
    }

    /// The exact boundaries of the stencil choice: a point exactly one step (two steps)
    /// inside a bound may use it.
    #[test]
    fn stencil_at_the_exact_boundaries() {
        // p - h = lb exactly: central.
        assert_eq!(stencil(0.5, 0.5, 0.0, 10.0), Stencil::Central);
        assert_eq!(stencil(9.5, 0.5, 0.0, 10.0), Stencil::Central);
        // p + 2h = ub exactly (and p - h < lb): forward; the mirror image: backward.
        assert_eq!(stencil(0.0, 0.5, 0.0, 1.0), Stencil::Forward);
        assert_eq!(stencil(1.0, 0.5, 0.0, 1.0), Stencil::Backward);
        // A box narrower than two steps: central regardless.
        assert_eq!(stencil(0.0, 0.6, 0.0, 1.0), Stencil::Central);
        assert_eq!(stencil(1.0, 0.6, 0.0, 1.0), Stencil::Central);
    }

    /// `f = sin x0 + x0 x1^2`, `h = exp x1`, `g = x0^3 - x1`, optionally with a cone term
    /// and a supplied Jacobian; the points evaluated are recorded.
    struct Smooth {
        lower: Vec<f64>,
        upper: Vec<f64>,
        seen: std::sync::Mutex<Vec<Vec<f64>>>,
        fail_above: Option<f64>,
        jacobian: Option<Jacobian>,
        cones: Option<(
            Vec<(usize, usize)>,
            std::result::Result<Vec<ConeTerm>, String>,
        )>,
        short: bool,
    }

    impl Smooth {
        fn new() -> Self {
            Self {
                lower: vec![f64::NEG_INFINITY; 2],
                upper: vec![f64::INFINITY; 2],
                seen: std::sync::Mutex::new(Vec::new()),
                fail_above: None,
                jacobian: None,
                cones: None,
                short: false,
            }
        }
    }

    impl ScpProblem for Smooth {
        fn n_vars(&self) -> usize {
            2
        }
        fn n_equalities(&self) -> usize {
            1
        }
        fn n_inequalities(&self) -> usize {
            1
        }
        fn evaluate(&self, p: &[f64]) -> Result<Evaluation> {
            self.seen.lock().unwrap().push(p.to_vec());
            if self.fail_above.is_some_and(|x| p[1] > x) {
                return Err(ApsisError::Numerical("no propagation".into()));
            }
            Ok(Evaluation {
                objective: p[0].sin() + p[0] * p[1] * p[1],
                equalities: vec![p[1].exp()],
                inequalities: if self.short && p[1] > 0.7 {
                    vec![]
                } else {
                    vec![p[0].powi(3) - p[1]]
                },
            })
        }
        fn scales(&self) -> Vec<f64> {
            vec![1.0, 1.0]
        }
        fn fd_steps(&self) -> Vec<f64> {
            vec![1e-5, 2e-5]
        }
        fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (self.lower.clone(), self.upper.clone())
        }
        fn jacobian(&self, _p: &[f64], _e: &Evaluation) -> Option<Result<Jacobian>> {
            self.jacobian.clone().map(Ok)
        }
        fn cone_dimensions(&self) -> Vec<(usize, usize)> {
            self.cones.as_ref().map_or(Vec::new(), |c| c.0.clone())
        }
        fn cone_terms(&self, _p: &[f64], _e: &Evaluation) -> Option<Result<Vec<ConeTerm>>> {
            self.cones
                .as_ref()
                .map(|c| c.1.clone().map_err(ApsisError::Numerical))
        }
    }

    /// Analytic derivatives of [`Smooth`] at `p`: rows objective, equality, inequality.
    fn exact(p: &[f64]) -> [[f64; 2]; 3] {
        [
            [p[0].cos() + p[1] * p[1], 2.0 * p[0] * p[1]],
            [0.0, p[1].exp()],
            [3.0 * p[0] * p[0], -1.0],
        ]
    }

    fn assert_matches_exact(lin: &Linearization, p: &[f64], tol: f64) {
        let want = exact(p);
        let got = [
            [lin.grad_objective[0], lin.grad_objective[1]],
            [lin.jac_equalities[(0, 0)], lin.jac_equalities[(0, 1)]],
            [lin.jac_inequalities[(0, 0)], lin.jac_inequalities[(0, 1)]],
        ];
        for r in 0..3 {
            for c in 0..2 {
                assert!(
                    (got[r][c] - want[r][c]).abs() < tol,
                    "row {r} col {c}: {} vs {}",
                    got[r][c],
                    want[r][c]
                );
            }
        }
    }

    /// Central differences against the analytic derivatives: truncation h^2 f''' / 6 ~ 1e-10
    /// and rounding eps / h ~ 1e-11 at h = 1e-5, 2e-5; 1e-9 allowed. Two evaluations per
    /// variable at p -+ h_i, and the parallel run gives the same bits.
    #[test]
    fn central_differences_match_the_analytic_jacobian() {
        let problem = Smooth::new();
        let p = [0.3, 0.7];
        let value = problem.evaluate(&p).unwrap();
        problem.seen.lock().unwrap().clear();
        let lin = linearize(&problem, &p, value.clone(), false).unwrap();
        assert_eq!(lin.value, value);
        assert_eq!(lin.n_evaluations, 4);
        assert!(lin.cones.is_empty());
        assert_matches_exact(&lin, &p, 1e-9);
        let seen = problem.seen.lock().unwrap().clone();
        assert_eq!(
            seen,
            [
                vec![0.3 - 1e-5, 0.7],
                vec![0.3 + 1e-5, 0.7],
                vec![0.3, 0.7 - 2e-5],
                vec![0.3, 0.7 + 2e-5]
            ]
        );
        let par = linearize(&problem, &p, value, true).unwrap();
        assert_eq!(par, lin);
    }

    /// At the bounds the one-sided formulas are used and no point leaves the box;
    /// truncation h^2 f''' / 3 ~ 1e-10: 1e-8 allowed.
    #[test]
    fn one_sided_differences_at_the_bounds() {
        let mut problem = Smooth::new();
        problem.lower = vec![0.3, 0.0];
        problem.upper = vec![1.0, 0.7];
        let p = [0.3, 0.7];
        let value = problem.evaluate(&p).unwrap();
        problem.seen.lock().unwrap().clear();
        let lin = linearize(&problem, &p, value, false).unwrap();
        assert_matches_exact(&lin, &p, 1e-8);
        for q in problem.seen.lock().unwrap().iter() {
            assert!(q[0] >= 0.3 && q[1] <= 0.7, "{q:?}");
        }
    }

    /// A failed evaluation names the variable and the point; a wrong size is an error.
    #[test]
    fn failed_difference_is_an_error() {
        let mut problem = Smooth::new();
        problem.fail_above = Some(0.7);
        let p = [0.3, 0.7];
        let value = problem.evaluate(&p).unwrap();
        let msg = linearize(&problem, &p, value.clone(), false)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("finite difference of `p[1]` at 0.70002")
                && msg.contains("no propagation"),
            "{msg}"
        );
        let mut problem = Smooth::new();
        problem.short = true;
        let msg = linearize(&problem, &p, value, true)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("the problem declares"), "{msg}");
    }

    /// A supplied Jacobian is used as given, at no evaluation; a wrong shape or a
    /// non-finite entry is an error.
    #[test]
    fn supplied_jacobian() {
        let p = [0.3, 0.7];
        let e = exact(&p);
        let good = Jacobian {
            objective: e[0].to_vec(),
            equalities: DMatrix::from_row_slice(1, 2, &e[1]),
            inequalities: DMatrix::from_row_slice(1, 2, &e[2]),
        };
        let mut problem = Smooth::new();
        problem.jacobian = Some(good.clone());
        let value = problem.evaluate(&p).unwrap();
        problem.seen.lock().unwrap().clear();
        let lin = linearize(&problem, &p, value.clone(), false).unwrap();
        assert_eq!(lin.n_evaluations, 0);
        assert!(problem.seen.lock().unwrap().is_empty());
        assert_eq!(lin.grad_objective, good.objective);
        assert_eq!(lin.jac_equalities, good.equalities);
        assert_eq!(lin.jac_inequalities, good.inequalities);
        let bad = [
            Jacobian {
                objective: vec![1.0],
                ..good.clone()
            },
            Jacobian {
                equalities: DMatrix::zeros(2, 2),
                ..good.clone()
            },
            Jacobian {
                inequalities: DMatrix::zeros(1, 3),
                ..good.clone()
            },
        ];
        for j in bad {
            problem.jacobian = Some(j);
            let msg = linearize(&problem, &p, value.clone(), false)
                .unwrap_err()
                .to_string();
            assert!(msg.contains("wrong dimensions"), "{msg}");
        }
        let mut nan = [good.clone(), good.clone(), good];
        nan[0].objective[1] = f64::NAN;
        nan[1].equalities[(0, 0)] = f64::INFINITY;
        nan[2].inequalities[(0, 1)] = f64::NAN;
        for j in nan {
            problem.jacobian = Some(j);
            let msg = linearize(&problem, &p, value.clone(), false)
                .unwrap_err()
                .to_string();
            assert!(msg.contains("non-finite"), "{msg}");
        }
    }

    /// Cone terms are attached when they match the declared cones, else an error.
    #[test]
    fn cone_terms_are_checked() {
        let p = [0.3, 0.7];
        let term = ConeTerm {
            inequality: 0,
            vector: vec![1.0, 2.0],
            jacobian: DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1.0]),
        };
        let run = |dims: Vec<(usize, usize)>, terms: std::result::Result<Vec<ConeTerm>, String>| {
            let mut problem = Smooth::new();
            problem.cones = Some((dims, terms));
            let value = problem.evaluate(&p).unwrap();
            linearize(&problem, &p, value, false)
        };
        let lin = run(vec![(0, 2)], Ok(vec![term.clone()])).unwrap();
        assert_eq!(lin.cones, [term.clone()]);
        assert_matches_exact(&lin, &p, 1e-9);
        let msg = run(vec![(0, 3)], Ok(vec![term.clone()]))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("do not match the declared cones"), "{msg}");
        let msg = run(vec![(0, 2)], Err("sd".into())).unwrap_err().to_string();
        assert!(msg.contains("sd"), "{msg}");
        let bad = [
            ConeTerm {
                vector: vec![1.0, f64::NAN],
                ..term.clone()
            },
            ConeTerm {
                jacobian: DMatrix::from_row_slice(2, 2, &[1.0, f64::INFINITY, 0.0, 1.0]),
                ..term.clone()
            },
            ConeTerm {
                jacobian: DMatrix::zeros(3, 2),
                ..term.clone()
            },
            ConeTerm {
                jacobian: DMatrix::zeros(2, 3),
                ..term.clone()
            },
        ];
        for t in bad {
            let msg = run(vec![(0, 2)], Ok(vec![t])).unwrap_err().to_string();
            assert!(msg.contains("cone term of inequality 0"), "{msg}");
        }
    }

    /// Three variables, in parallel and serially: 2n = 6 evaluations, the same bits, and
    /// each derivative of `f = x0 + 2 x1 + 3 x2` (exact for central differences up to
    /// rounding, 1e-10 allowed).
    #[test]
    fn three_variables_in_parallel() {
        struct Linear3;
        impl ScpProblem for Linear3 {
            fn n_vars(&self) -> usize {
                3
            }
            fn n_equalities(&self) -> usize {
                0
            }
            fn n_inequalities(&self) -> usize {
                0
            }
            fn evaluate(&self, p: &[f64]) -> Result<Evaluation> {
                Ok(Evaluation {
                    objective: p[0] + 2.0 * p[1] + 3.0 * p[2],
                    equalities: vec![],
                    inequalities: vec![],
                })
            }
            fn scales(&self) -> Vec<f64> {
                vec![1.0; 3]
            }
        }
        let p = [0.1, 0.2, 0.3];
        let value = Linear3.evaluate(&p).unwrap();
        let serial = linearize(&Linear3, &p, value.clone(), false).unwrap();
        let parallel = linearize(&Linear3, &p, value, true).unwrap();
        assert_eq!(serial, parallel);
        assert_eq!(serial.n_evaluations, 6);
        for (g, w) in serial.grad_objective.iter().zip([1.0, 2.0, 3.0]) {
            assert!((g - w).abs() < 1e-10, "{:?}", serial.grad_objective);
        }
    }
}
