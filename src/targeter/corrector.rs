//! A bounded Gauss-Newton differential corrector.
//!
//! Given raw residuals `r(x)` (goal minus target, in the goals' units) and weights
//! `w_i = 1 / tol_i`, it minimises `J(x) = sum_i (w_i r_i(x))^2` over the box
//! `lower <= x <= upper`. With scaled controls `z_j = x_j / s_j` and the weighted,
//! scaled Jacobian `A = W (dr/dx) S` the Gauss-Newton step solves the normal
//! equations of
//!
//! ```text
//! min_dz || A dz + W r ||^2       i.e.  (A^T A) dz = -A^T W r
//! ```
//!
//! in the least-squares sense (a QR factorisation with column pivoting, faer, for
//! anything larger than 1 x 1; a division otherwise). When there are as many
//! residuals as controls this is Newton-Raphson. Controls sitting on a bound with
//! the gradient pushing outwards are held fixed (projected Gauss-Newton). The step
//! is limited per control, projected on the box, and halved until the cost drops
//! (backtracking line search).
//!
//! The Jacobian is by forward finite differences (backward at an upper bound), the
//! perturbed evaluations running in parallel with rayon, at every iteration
//! (`newton`) or only at the first, then updated by Broyden's rank-one formula
//! (`broyden`, Dennis and Schnabel 1983, eq. 8.1.5):
//! `B+ = B + (dr - B dx) dx^T / (dx^T dx)`.

use rayon::prelude::*;

use super::TargetIteration;
/// The `[target.corrector]` settings live with the problem-file schema.
use crate::schema::target::CorrectorMethod;
use crate::{ApsisError, Result};

/// One control of the corrector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Control {
    /// Starting value.
    pub value: f64,
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// Scale (a typical change).
    pub scale: f64,
    /// Largest change per iteration.
    pub max_step: f64,
    /// Finite-difference step.
    pub fd_step: f64,
    /// Converged when the control moves less than this.
    pub tolerance: f64,
}

/// Why the corrector stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// The last step was below every control's tolerance (or the residuals vanished,
    /// or every control is held on a bound).
    Converged,
    /// The iteration limit.
    MaxIterations,
    /// No step length reduced the cost.
    Stalled,
}

/// Which bound holds a control at the solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActiveBound {
    /// At the lower bound, the cost would fall below it.
    Lower,
    /// At the upper bound, the cost would fall above it.
    Upper,
}

/// The corrector's answer: the best point reached.
#[derive(Debug, Clone)]
pub struct CorrectorOutcome {
    /// Controls.
    pub x: Vec<f64>,
    /// Raw residuals at `x`.
    pub residuals: Vec<f64>,
    /// Weighted cost at `x`.
    pub cost: f64,
    /// Why it stopped.
    pub termination: Termination,
    /// Per control: the bound holding it, if any.
    pub active: Vec<Option<ActiveBound>>,
    /// Raw Jacobian `dr/dx` (row-major, residuals x controls), the latest available.
    pub jacobian: Vec<Vec<f64>>,
    /// History.
    pub iterations: Vec<TargetIteration>,
    /// Residual evaluations used.
    pub evaluations: usize,
}

fn weighted_cost(r: &[f64], w: &[f64]) -> f64 {
    r.iter().zip(w).map(|(ri, wi)| (ri * wi).powi(2)).sum()
}

/// Minimise `sum (w_i r_i(x))^2` over the box (module docs). `initial_jacobian`
/// (raw, residuals x controls) replaces the first finite-difference Jacobian.
pub fn solve<F>(
    f: &F,
    controls: &[Control],
    weights: &[f64],
    method: CorrectorMethod,
    max_iterations: usize,
    halvings: usize,
    initial_jacobian: Option<Vec<Vec<f64>>>,
) -> Result<CorrectorOutcome>
where
    F: Fn(&[f64]) -> Result<Vec<f64>> + Sync,
{
    let n = controls.len();
    let Start {
        mut x,
        mut r,
        mut cost,
        mut jac,
        mut evaluations,
    } = start(f, controls, weights, initial_jacobian)?;
    let mut iterations = Vec::new();
    let mut termination = Termination::MaxIterations;
    let mut active = vec![None; n];
    for it in 0..max_iterations {
        if it > 0 && method == CorrectorMethod::Newton {
            jac = fd_jacobian(f, controls, &x, &r)?;
            evaluations += n;
        }
        let (step, held) = gauss_newton_step(&jac, &r, weights, controls, &x)?;
        active = held;
        if below_tolerance(&step, controls, 1.0) || cost == 0.0 {
            // The Gauss-Newton step is already below the tolerance: at the optimum
            // (taking it would only probe the cost's rounding noise).
            termination = Termination::Converged;
            break;
        }
        // Line search on the projected step.
        let (accepted, alpha) = line_search(
            f,
            &x,
            &step,
            controls,
            (weights, cost),
            halvings,
            &mut evaluations,
        )?;
        let Some((x_new, r_new, c_new)) = accepted else {
            // No decrease: converged if the steps tried went below the tolerance
            // (the cost's noise floor), stalled otherwise.
            termination = if below_tolerance(&step, controls, 2.0 * alpha) {
                Termination::Converged
            } else {
                Termination::Stalled
            };
            break;
        };
        let dx: Vec<f64> = x_new.iter().zip(&x).map(|(a, b)| a - b).collect();
        if method == CorrectorMethod::Broyden {
            broyden_update(&mut jac, &dx, &r, &r_new);
        }
        iterations.push(history_entry(&x_new, &r_new, c_new, &dx, weights));
        x = x_new;
        r = r_new;
        cost = c_new;
        if below_tolerance(&dx, controls, 1.0) {
            termination = Termination::Converged;
            break;
        }
    }
    let at = Start {
        x,
        r,
        cost,
        jac,
        evaluations,
    };
    finish(at, termination, active, iterations, weights, controls)
}

/// One iteration's history entry: the accepted controls `x_new`, their weighted
/// residuals (raw `r_new` times `weights`), the cost `c_new` and the step `dx` taken.
fn history_entry(
    x_new: &[f64],
    r_new: &[f64],
    c_new: f64,
    dx: &[f64],
    weights: &[f64],
) -> TargetIteration {
    TargetIteration {
        controls: x_new.to_vec(),
        residuals: r_new.iter().zip(weights).map(|(ri, wi)| ri * wi).collect(),
        cost: c_new,
        step: dx.to_vec(),
    }
}

/// The outcome at the final point `at`: the bounds that hold it are recomputed at
/// the final Jacobian estimate when the corrector converged, else `active` as the
/// last step left them.
fn finish(
    at: Start,
    termination: Termination,
    mut active: Vec<Option<ActiveBound>>,
    iterations: Vec<TargetIteration>,
    weights: &[f64],
    controls: &[Control],
) -> Result<CorrectorOutcome> {
    let Start {
        x,
        r,
        cost,
        jac,
        evaluations,
    } = at;
    // Bounds that hold the final point (recomputed at the final Jacobian estimate).
    if termination == Termination::Converged {
        active = gauss_newton_step(&jac, &r, weights, controls, &x)?.1;
    }
    Ok(CorrectorOutcome {
        x,
        residuals: r,
        cost,
        termination,
        active,
        jacobian: jac,
        iterations,
        evaluations,
    })
}

/// The corrector's first point: the controls clamped to their box, the residuals
/// there, the weighted cost, the Jacobian (`initial_jacobian` when its shape fits,
/// else finite differences) and the residual evaluations used.
struct Start {
    x: Vec<f64>,
    r: Vec<f64>,
    cost: f64,
    jac: Vec<Vec<f64>>,
    evaluations: usize,
}

fn start<F>(
    f: &F,
    controls: &[Control],
    weights: &[f64],
    initial_jacobian: Option<Vec<Vec<f64>>>,
) -> Result<Start>
where
    F: Fn(&[f64]) -> Result<Vec<f64>> + Sync,
{
    let n = controls.len();
    let x: Vec<f64> = controls
        .iter()
        .map(|c| c.value.clamp(c.lower, c.upper))
        .collect();
    let r = f(&x)?;
    let m = r.len();
    if weights.len() != m {
        return Err(ApsisError::Numerical(format!(
            "corrector: {} weights for {m} residuals",
            weights.len()
        )));
    }
    let mut evaluations = 1;
    let cost = weighted_cost(&r, weights);
    let jac = match initial_jacobian {
        Some(j) if j.len() == m && j.iter().all(|row| row.len() == n) => j,
        _ => {
            evaluations += n;
            fd_jacobian(f, controls, &x, &r)?
        }
    };
    Ok(Start {
        x,
        r,
        cost,
        jac,
        evaluations,
    })
}

/// Whether every control's step `scale * step` is below its tolerance.
fn below_tolerance(step: &[f64], controls: &[Control], scale: f64) -> bool {
    step.iter()
        .zip(controls)
        .all(|(s, c)| (s * scale).abs() < c.tolerance)
}

/// A point the line search accepted: controls, raw residuals, weighted cost.
type Accepted = (Vec<f64>, Vec<f64>, f64);

/// Backtracking line search on the projected step: the first of the step lengths
/// `1, 1/2, 1/4, ...` (at most `halvings` halvings) whose cost is finite and no more
/// than `cost`, projected on the box; with the step length reached (halved once more
/// after the last one tried when none is accepted).
fn line_search<F>(
    f: &F,
    x: &[f64],
    step: &[f64],
    controls: &[Control],
    (weights, cost): (&[f64], f64),
    halvings: usize,
    evaluations: &mut usize,
) -> Result<(Option<Accepted>, f64)>
where
    F: Fn(&[f64]) -> Result<Vec<f64>> + Sync,
{
    let mut alpha = 1.0;
    for _ in 0..=halvings {
        let trial: Vec<f64> = x
            .iter()
            .zip(step)
            .zip(controls)
            .map(|((xi, si), c)| (xi + alpha * si).clamp(c.lower, c.upper))
            .collect();
        let r_trial = f(&trial)?;
        *evaluations += 1;
        let c_trial = weighted_cost(&r_trial, weights);
        if c_trial.is_finite() && c_trial <= cost {
            return Ok((Some((trial, r_trial, c_trial)), alpha));
        }
        alpha *= 0.5;
    }
    Ok((None, alpha))
}

/// Forward differences (backward at the upper bound), in parallel.
fn fd_jacobian<F>(f: &F, controls: &[Control], x: &[f64], r0: &[f64]) -> Result<Vec<Vec<f64>>>
where
    F: Fn(&[f64]) -> Result<Vec<f64>> + Sync,
{
    let columns: Vec<Result<Vec<f64>>> = (0..controls.len())
        .into_par_iter()
        .map(|j| {
            let c = &controls[j];
            let h = if x[j] + c.fd_step <= c.upper {
                c.fd_step
            } else {
                -c.fd_step
            };
            let mut xp = x.to_vec();
            xp[j] += h;
            let rp = f(&xp)?;
            Ok(rp.iter().zip(r0).map(|(a, b)| (a - b) / h).collect())
        })
        .collect();
    let columns = columns.into_iter().collect::<Result<Vec<_>>>()?;
    let m = r0.len();
    Ok((0..m)
        .map(|i| columns.iter().map(|col| col[i]).collect())
        .collect())
}

fn broyden_update(jac: &mut [Vec<f64>], dx: &[f64], r_old: &[f64], r_new: &[f64]) {
    let dx2: f64 = dx.iter().map(|d| d * d).sum();
    if dx2 == 0.0 {
        return;
    }
    for (i, row) in jac.iter_mut().enumerate() {
        let predicted: f64 = row.iter().zip(dx).map(|(a, d)| a * d).sum();
        let err = (r_new[i] - r_old[i]) - predicted;
        for (a, d) in row.iter_mut().zip(dx) {
            *a += err * d / dx2;
        }
    }
}

/// The limited, projected Gauss-Newton step (control units) and the controls held
/// on a bound.
fn gauss_newton_step(
    jac: &[Vec<f64>],
    r: &[f64],
    w: &[f64],
    controls: &[Control],
    x: &[f64],
) -> Result<(Vec<f64>, Vec<Option<ActiveBound>>)> {
    let n = controls.len();
    let m = r.len();
    // A = W J S and b = -W r.
    let a = |i: usize, j: usize| w[i] * jac[i][j] * controls[j].scale;
    let b: Vec<f64> = r.iter().zip(w).map(|(ri, wi)| -ri * wi).collect();
    // Gradient of the half cost in scaled controls: -A^T b.
    let grad: Vec<f64> = (0..n)
        .map(|j| -(0..m).map(|i| a(i, j) * b[i]).sum::<f64>())
        .collect();
    let mut held = vec![None; n];
    for j in 0..n {
        let c = &controls[j];
        if x[j] <= c.lower && grad[j] > 0.0 {
            held[j] = Some(ActiveBound::Lower);
        } else if x[j] >= c.upper && grad[j] < 0.0 {
            held[j] = Some(ActiveBound::Upper);
        }
    }
    let free: Vec<usize> = (0..n).filter(|j| held[*j].is_none()).collect();
    let mut step = vec![0.0; n];
    if free.is_empty() {
        return Ok((step, held));
    }
    let dz = least_squares(m, &free, &a, &b)?;
    for (k, &j) in free.iter().enumerate() {
        step[j] = dz[k] * controls[j].scale;
    }
    // Step limits: shrink the whole step so that no control exceeds its limit,
    // keeping the Gauss-Newton direction.
    let ratio = free
        .iter()
        .map(|&j| step[j].abs() / controls[j].max_step)
        .fold(0.0_f64, f64::max);
    if ratio > 1.0 {
        for s in &mut step {
            *s /= ratio;
        }
    }
    Ok((step, held))
}

/// `min || A[:, free] dz - b ||`: a division for one residual and one control, a
/// column-pivoted QR (faer) otherwise.
fn least_squares(
    m: usize,
    free: &[usize],
    a: &dyn Fn(usize, usize) -> f64,
    b: &[f64],
) -> Result<Vec<f64>> {
    let k = free.len();
    let singular = || {
        ApsisError::Numerical(
            "corrector: the goals do not depend on the controls (zero Jacobian)".into(),
        )
    };
    if m == 1 && k == 1 {
        let a00 = a(0, free[0]);
        if a00 == 0.0 || !a00.is_finite() {
            return Err(singular());
        }
        return Ok(vec![b[0] / a00]);
    }
    use faer::linalg::solvers::SolveLstsqCore;
    let mat = faer::Mat::<f64>::from_fn(m, k, |i, j| a(i, free[j]));
    if mat.norm_max() == 0.0 || !mat.norm_max().is_finite() {
        return Err(singular());
    }
    let mut rhs = faer::Mat::<f64>::from_fn(m.max(k), 1, |i, _| if i < m { b[i] } else { 0.0 });
    if m >= k {
        mat.col_piv_qr()
            .solve_lstsq_in_place_with_conj(faer::Conj::No, rhs.as_mut());
    } else {
        // More controls than goals: the minimum-norm step from the normal equations
        // of the transpose, dz = A^T (A A^T)^-1 b.
        let aat = &mat * mat.transpose();
        let mut y = faer::Mat::<f64>::from_fn(m, 1, |i, _| b[i]);
        aat.col_piv_qr()
            .solve_lstsq_in_place_with_conj(faer::Conj::No, y.as_mut());
        let dz = mat.transpose() * &y;
        return Ok((0..k).map(|j| dz[(j, 0)]).collect());
    }
    let dz: Vec<f64> = (0..k).map(|j| rhs[(j, 0)]).collect();
    if dz.iter().all(|v| v.is_finite()) {
        Ok(dz)
    } else {
        Err(singular())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn control(value: f64, lower: f64, upper: f64) -> Control {
        Control {
            value,
            lower,
            upper,
            scale: 1.0,
            max_step: 10.0,
            fd_step: 1e-6,
            tolerance: 1e-10,
        }
    }

    #[test]
    fn history_entry_weights_the_residuals() {
        let e = history_entry(&[2.0, 3.0], &[0.5, -4.0], 7.0, &[0.25, -1.0], &[10.0, 0.5]);
        assert_eq!(e.controls, vec![2.0, 3.0]);
        assert_eq!(e.residuals, vec![5.0, -2.0]);
        assert_eq!(e.cost, 7.0);
        assert_eq!(e.step, vec![0.25, -1.0]);
    }

    #[test]
    fn one_control_two_goals_is_the_weighted_mean() {
        // r1 = x - 1, r2 = x - 3 with weights 1 and 2: the minimiser of
        // (x-1)^2 + 4 (x-3)^2 is x = (1 + 4*3) / 5 = 2.6 (closed form).
        let f = |x: &[f64]| Ok(vec![x[0] - 1.0, x[0] - 3.0]);
        let out = solve(
            &f,
            &[control(0.0, -10.0, 10.0)],
            &[1.0, 2.0],
            CorrectorMethod::Newton,
            20,
            8,
            None,
        )
        .unwrap();
        assert_eq!(out.termination, Termination::Converged);
        assert!((out.x[0] - 2.6).abs() < 1e-8, "{}", out.x[0]);
    }

    #[test]
    fn nonlinear_square_system_converges_with_newton_and_broyden() {
        // x^2 + y^2 = 4, x y = 1: root near (1.9319, 0.5176) = (2 cos 15 deg, 2 sin 15 deg).
        let f = |x: &[f64]| Ok(vec![x[0] * x[0] + x[1] * x[1] - 4.0, x[0] * x[1] - 1.0]);
        let exact = (
            2.0 * 15f64.to_radians().cos(),
            2.0 * 15f64.to_radians().sin(),
        );
        for method in [CorrectorMethod::Newton, CorrectorMethod::Broyden] {
            let cs = [control(2.0, -5.0, 5.0), control(0.3, -5.0, 5.0)];
            let out = solve(&f, &cs, &[1.0, 1.0], method, 50, 8, None).unwrap();
            assert_eq!(out.termination, Termination::Converged, "{method:?}");
            assert!((out.x[0] - exact.0).abs() < 1e-6 && (out.x[1] - exact.1).abs() < 1e-6);
        }
    }

    #[test]
    fn a_bound_holds_the_solution_and_is_reported() {
        // r = x + 5 wants x = -5, but x >= 0.
        let f = |x: &[f64]| Ok(vec![x[0] + 5.0]);
        let out = solve(
            &f,
            &[control(3.0, 0.0, 10.0)],
            &[1.0],
            CorrectorMethod::Newton,
            20,
            8,
            None,
        )
        .unwrap();
        assert_eq!(out.x[0], 0.0);
        assert_eq!(out.active[0], Some(ActiveBound::Lower));
        assert_eq!(out.termination, Termination::Converged);
    }

    #[test]
    fn iteration_limit_is_a_status() {
        let f = |x: &[f64]| Ok(vec![x[0].powi(3) - 1000.0]);
        let mut c = control(0.5, 0.0, 100.0);
        c.max_step = 0.1;
        let out = solve(&f, &[c], &[1.0], CorrectorMethod::Newton, 3, 8, None).unwrap();
        assert_eq!(out.termination, Termination::MaxIterations);
        assert_eq!(out.iterations.len(), 3);
    }
}
