//! The convex subproblem of SCvx, solved with Clarabel 0.11.
//!
//! Clarabel solves `minimise 1/2 z^T P z + q^T z  subject to  A z + s = b, s in K`. The
//! decision vector is `z = (x, nu+, nu-, t)`: the scaled step `x = S^-1 dp` (`n`), the
//! positive and negative virtual controls on the equalities (`m_e` each) and the buffers on
//! the inequalities (`m_i`). The rows of `A z + s = b` are, in order,
//!
//! ```text
//! zero cone (m_e):      H S x - nu+ + nu-            = -h       (linearised equalities)
//! nonnegative (m_i):    G S x - t                   <= -g       (linearised inequalities)
//! nonnegative (2n):     x_j <= min((ub_j - p_j)/s_j, r),  -x_j <= -max((lb_j - p_j)/s_j, -r)
//! nonnegative (m_l):    (a_l o s)^T x / |a_l o s|_inf <= (b_l - a_l^T p) / |a_l o s|_inf
//! nonnegative (2m_e+m_i): -nu+ <= 0, -nu- <= 0, -t <= 0
//! second-order (1+q_c):  t_j - m_j - M_j S x >= ||sigma_0 + Sigma S x||   (per cone term)
//! ```
//!
//! The last block is there only for the inequalities the problem gives a cone form
//! ([`super::ConeTerm`]: `g_j = m_j + ||sigma||`, e.g. a chance constraint whose standard
//! deviation is a norm). Their nonnegative rows stay, as the cone's tangent plane (implied
//! by the cone, since a norm lies above its linearisation), so the structure is the same
//! with or without cones.
//!
//! Box bounds and trust region share a row pair per variable, so every entry of `b` is
//! finite (an absent bound is replaced by the trust radius) and O(1) in scaled units.
//! `P` is the upper triangle of `B + w I` on the `x` block (`B` from [`super::curvature`]), stored dense with
//! explicit zeros; the `H` and `G` blocks are dense too, so the sparsity pattern never
//! changes and the solver, built once with presolve off and zero dropping off, is re-solved
//! with `update_P/q/A/b` (Clarabel `src/solver/implementations/default/data_updating.rs`).

use super::{LinearConstraint, Linearization};
use crate::{ApsisError, Result};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT,
    SecondOrderConeT, SolverStatus, SupportedConeT, ZeroConeT,
};
use nalgebra::DMatrix;
use std::time::Instant;

/// The data that changes from one subproblem to the next.
#[derive(Debug, Clone, Copy)]
pub struct SubproblemData<'a> {
    /// Linearisation at the current iterate.
    pub lin: &'a Linearization,
    /// Current iterate (unscaled).
    pub p: &'a [f64],
    /// Trust radius (scaled, infinity norm).
    pub radius: f64,
    /// Penalty weight `lambda` on the slacks.
    pub penalty_weight: f64,
    /// Curvature `B` of the model in scaled variables (positive semidefinite), if any.
    pub curvature: Option<&'a DMatrix<f64>>,
}

/// How the SCvx loop must treat a Clarabel status.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StatusClass {
    /// Full-accuracy solution: use the step.
    Solved,
    /// Reduced-accuracy solution: use the step only if its residual is small.
    AlmostSolved,
    /// Certificate of infeasibility or unboundedness: impossible with the slacks and the
    /// trust region, so the subproblem is mis-modelled.
    ModellingError,
    /// The solver gave up: reject the step, shrink the trust region and retry.
    Retry,
}

impl StatusClass {
    /// Classifies every Clarabel status by name.
    pub fn of(status: SolverStatus) -> Self {
        match status {
            SolverStatus::Solved => Self::Solved,
            SolverStatus::AlmostSolved => Self::AlmostSolved,
            SolverStatus::PrimalInfeasible
            | SolverStatus::DualInfeasible
            | SolverStatus::AlmostPrimalInfeasible
            | SolverStatus::AlmostDualInfeasible => Self::ModellingError,
            SolverStatus::MaxIterations
            | SolverStatus::MaxTime
            | SolverStatus::NumericalError
            | SolverStatus::InsufficientProgress
            | SolverStatus::CallbackTerminated
            | SolverStatus::Unsolved => Self::Retry,
        }
    }
}

/// Result of one subproblem solve.
#[derive(Debug, Clone)]
pub struct SubproblemSolution {
    /// Clarabel's status.
    pub status: SolverStatus,
    /// What the loop does with it (after the residual check of `AlmostSolved`).
    pub class: StatusClass,
    /// Scaled step `x` (zeros unless the class is `Solved` or `AlmostSolved`).
    pub step_scaled: Vec<f64>,
    /// Multipliers of the linearised equalities and inequalities (Clarabel's `z`, with the
    /// convention `P x + q + A^T z = 0`), zeros unless the step is usable.
    pub z_equalities: Vec<f64>,
    pub z_inequalities: Vec<f64>,
    /// Largest violation of the subproblem's own constraints by the returned `z`.
    pub residual: f64,
    /// Wall-clock time of `solve()`, seconds.
    pub solve_time_s: f64,
    /// Interior-point iterations.
    pub iterations: u32,
}

/// The subproblem: fixed structure, the Clarabel solver built on first use.
pub struct Subproblem {
    n: usize,
    m_e: usize,
    m_i: usize,
    scales: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Dense rows `(a_l o s) / norm_l` and right-hand sides `(b_l, a_l, norm_l)`.
    linear_rows: Vec<Vec<f64>>,
    linear: Vec<(Vec<f64>, f64, f64)>,
    proximal_weight: f64,
    /// Second-order cones: (inequality index, vector length), fixed for the run.
    cone_dims: Vec<(usize, usize)>,
    cones: Vec<SupportedConeT<f64>>,
    settings: DefaultSettings<f64>,
    solver: Option<DefaultSolver<f64>>,
}

/// Settings of the Clarabel solves.
#[derive(Debug, Clone, Copy)]
pub struct SolverLimits {
    /// Interior-point iteration limit.
    pub max_iterations: u32,
    /// Wall-clock limit, seconds.
    pub time_limit_s: f64,
    /// Weight of the proximal term `w/2 |x|^2`.
    pub proximal_weight: f64,
}

impl Subproblem {
    /// Fixes the structure for `n` variables, `m_e` equalities, `m_i` inequalities, the
    /// exact bounds and linear constraints (already validated by the caller).
    pub fn new(
        n: usize,
        m_e: usize,
        m_i: usize,
        scales: &[f64],
        (lower, upper): (&[f64], &[f64]),
        linear: &[LinearConstraint],
        limits: SolverLimits,
    ) -> Result<Self> {
        let mut linear_rows = Vec::with_capacity(linear.len());
        let mut linear_rhs = Vec::with_capacity(linear.len());
        for c in linear {
            let mut a = vec![0.0; n];
            for &(i, ai) in &c.coefficients {
                a[i] += ai;
            }
            let norm = a
                .iter()
                .zip(scales)
                .map(|(ai, s)| (ai * s).abs())
                .fold(0.0, f64::max);
            // A zero row is rejected by the caller's validation; guard anyway.
            let norm = if norm > 0.0 { norm } else { 1.0 };
            linear_rows.push(a.iter().zip(scales).map(|(ai, s)| ai * s / norm).collect());
            linear_rhs.push((a, c.upper, norm));
        }
        let n_nonneg = m_i + 2 * n + linear.len() + 2 * m_e + m_i;
        let mut cones = Vec::with_capacity(2);
        if m_e > 0 {
            cones.push(ZeroConeT(m_e));
        }
        cones.push(NonnegativeConeT(n_nonneg));
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(limits.max_iterations)
            .time_limit(limits.time_limit_s)
            .build()
            .map_err(|e| ApsisError::Numerical(format!("scp: Clarabel settings: {e}")))?;
        Ok(Self {
            n,
            m_e,
            m_i,
            scales: scales.to_vec(),
            lower: lower.to_vec(),
            upper: upper.to_vec(),
            linear_rows,
            linear: linear_rhs,
            proximal_weight: limits.proximal_weight,
            cone_dims: Vec::new(),
            cones,
            settings,
            solver: None,
        })
    }

    /// Adds a second-order cone for each `(inequality, q)` of `dims` (module table).
    pub fn with_cones(mut self, dims: &[(usize, usize)]) -> Result<Self> {
        for &(j, q) in dims {
            if j >= self.m_i || q == 0 {
                return Err(ApsisError::Numerical(format!(
                    "scp: a cone on inequality {j} of {} with a vector of {q}",
                    self.m_i
                )));
            }
            self.cones.push(SecondOrderConeT(1 + q));
        }
        self.cone_dims = dims.to_vec();
        self.solver = None;
        Ok(self)
    }

    /// The cone terms of `lin`, checked against the structure.
    fn cone_terms<'l>(&self, lin: &'l Linearization) -> Result<&'l [super::ConeTerm]> {
        let shape: Vec<(usize, usize)> = lin
            .cones
            .iter()
            .map(|c| (c.inequality, c.vector.len()))
            .collect();
        if shape != self.cone_dims {
            return Err(ApsisError::Numerical(format!(
                "scp: the linearisation has cones {shape:?}, the subproblem {:?}",
                self.cone_dims
            )));
        }
        Ok(&lin.cones)
    }

    /// Row of the first cone and, per cone, `M_j` (the mean part's gradient) and `m_j`.
    fn cone_rows(&self, lin: &Linearization) -> Vec<(Vec<f64>, f64)> {
        lin.cones
            .iter()
            .map(|c| {
                let ng = c.norm_gradient();
                let m: Vec<f64> = (0..self.n)
                    .map(|j| lin.jac_inequalities[(c.inequality, j)] - ng[j])
                    .collect();
                (m, lin.value.inequalities[c.inequality] - c.norm())
            })
            .collect()
    }

    /// Number of columns of `A`: step, two virtual controls per equality, one buffer per
    /// inequality.
    fn n_columns(&self) -> usize {
        self.n + 2 * self.m_e + self.m_i
    }

    /// Number of rows of `A` (see the module table).
    fn n_rows(&self) -> usize {
        self.m_e
            + self.m_i
            + 2 * self.n
            + self.linear.len()
            + 2 * self.m_e
            + self.m_i
            + self.cone_dims.iter().map(|(_, q)| 1 + q).sum::<usize>()
    }

    /// First row of the cone block.
    fn row_cones(&self) -> usize {
        self.m_e + self.m_i + 2 * self.n + self.linear.len() + 2 * self.m_e + self.m_i
    }

    /// Assembles `A` column by column. The pattern depends only on the dimensions, so every
    /// call gives the same `colptr` and `rowval`.
    fn assemble_a(&self, lin: &Linearization) -> CscMatrix<f64> {
        let (n, m_e, m_i) = (self.n, self.m_e, self.m_i);
        let row_box = m_e + m_i;
        let row_linear = row_box + 2 * n;
        let row_slack = row_linear + self.linear.len();
        let cone_rows = self.cone_rows(lin);
        // First row of each cone.
        let mut cone_start = Vec::with_capacity(lin.cones.len());
        let mut r0 = self.row_cones();
        for c in &lin.cones {
            cone_start.push(r0);
            r0 += 1 + c.vector.len();
        }
        let mut a = CscBuilder::default();
        for j in 0..n {
            a.start_column();
            let s = self.scales[j];
            for r in 0..m_e {
                a.push(r, lin.jac_equalities[(r, j)] * s);
            }
            for r in 0..m_i {
                a.push(m_e + r, lin.jac_inequalities[(r, j)] * s);
            }
            a.push(row_box + 2 * j, 1.0);
            a.push(row_box + 2 * j + 1, -1.0);
            for (l, row) in self.linear_rows.iter().enumerate() {
                a.push(row_linear + l, row[j]);
            }
            // s_0 = t - m - M S x,  s_i = sigma_0,i + (Sigma S x)_i.
            for (c, cone) in lin.cones.iter().enumerate() {
                a.push(cone_start[c], cone_rows[c].0[j] * s);
                for i in 0..cone.vector.len() {
                    a.push(cone_start[c] + 1 + i, -cone.jacobian[(i, j)] * s);
                }
            }
        }
        for i in 0..m_e {
            // nu+_i enters h + H S x = nu+ - nu- with a minus sign on the left.
            a.start_column();
            a.push(i, -1.0);
            a.push(row_slack + i, -1.0);
        }
        for i in 0..m_e {
            // nu-_i
            a.start_column();
            a.push(i, 1.0);
            a.push(row_slack + m_e + i, -1.0);
        }
        for r in 0..m_i {
            // t_r
            a.start_column();
            a.push(m_e + r, -1.0);
            a.push(row_slack + 2 * m_e + r, -1.0);
            for (c, cone) in lin.cones.iter().enumerate() {
                if cone.inequality == r {
                    a.push(cone_start[c], -1.0);
                }
            }
        }
        a.finish(self.n_rows(), self.n_columns())
    }

    /// Upper triangle of `B + w I` on the `x` block, dense with explicit zeros.
    fn assemble_p(&self, curvature: Option<&DMatrix<f64>>) -> CscMatrix<f64> {
        let mut p = CscBuilder::default();
        for j in 0..self.n_columns() {
            p.start_column();
            if j >= self.n {
                continue;
            }
            for i in 0..=j {
                let b = curvature.map_or(0.0, |b| 0.5 * (b[(i, j)] + b[(j, i)]));
                let diag = if i == j { self.proximal_weight } else { 0.0 };
                p.push(i, b + diag);
            }
        }
        p.finish(self.n_columns(), self.n_columns())
    }

    /// Linear cost: the scaled gradient on `x`, the penalty weight on every slack.
    fn assemble_q(&self, lin: &Linearization, penalty_weight: f64) -> Vec<f64> {
        let mut q = Vec::with_capacity(self.n_columns());
        q.extend((0..self.n).map(|j| lin.grad_objective[j] * self.scales[j]));
        q.resize(self.n_columns(), penalty_weight);
        q
    }

    /// Right-hand side (see the module table).
    fn assemble_b(&self, data: &SubproblemData) -> Vec<f64> {
        let lin = data.lin;
        let mut b = Vec::with_capacity(self.n_rows());
        b.extend(lin.value.equalities.iter().map(|h| -h));
        b.extend(lin.value.inequalities.iter().map(|g| -g));
        for j in 0..self.n {
            let s = self.scales[j];
            // min/max with the trust radius also replaces an infinite bound by a finite one.
            let up = ((self.upper[j] - data.p[j]) / s).min(data.radius);
            let lo = ((self.lower[j] - data.p[j]) / s).max(-data.radius);
            b.push(up);
            b.push(-lo);
        }
        for (a, upper, norm) in &self.linear {
            let ap: f64 = a.iter().zip(data.p).map(|(ai, pi)| ai * pi).sum();
            b.push((upper - ap) / norm);
        }
        b.resize(self.row_cones(), 0.0);
        for (cone, (_, m)) in lin.cones.iter().zip(self.cone_rows(lin)) {
            b.push(-m);
            b.extend(cone.vector.iter().copied());
        }
        debug_assert_eq!(b.len(), self.n_rows());
        b
    }

    /// Solves the subproblem for `data`.
    pub fn solve(
        &mut self,
        data: &SubproblemData,
        almost_solved_max_residual: f64,
    ) -> Result<SubproblemSolution> {
        self.cone_terms(data.lin)?;
        let a = self.assemble_a(data.lin);
        let p = self.assemble_p(data.curvature);
        let q = self.assemble_q(data.lin, data.penalty_weight);
        let b = self.assemble_b(data);
        self.load(&p, &q, &a, &b)?;
        let row_cones = self.row_cones();
        let solver = self.solver.as_mut().expect("loaded above");
        let start = Instant::now();
        solver.solve();
        let solve_time_s = start.elapsed().as_secs_f64();
        let solution = &solver.solution;
        let status = solution.status;
        let mut class = StatusClass::of(status);
        let usable = matches!(class, StatusClass::Solved | StatusClass::AlmostSolved);
        let residual = if usable {
            residual(&a, &b, &solution.x, self.m_e, row_cones, &self.cone_dims)
        } else {
            f64::INFINITY
        };
        // A reduced-accuracy answer is used only if it nearly satisfies the constraints;
        // a full answer with a non-finite or large residual is treated the same way.
        if usable && (residual.is_nan() || residual > almost_solved_max_residual) {
            class = StatusClass::Retry;
        }
        let (step_scaled, z_equalities, z_inequalities) =
            if matches!(class, StatusClass::Solved | StatusClass::AlmostSolved) {
                let (m_e, m_i) = (self.m_e, self.m_i);
                (
                    solution.x[..self.n].to_vec(),
                    solution.z[..m_e].to_vec(),
                    solution.z[m_e..m_e + m_i].to_vec(),
                )
            } else {
                (vec![0.0; self.n], vec![0.0; self.m_e], vec![0.0; self.m_i])
            };
        Ok(SubproblemSolution {
            status,
            class,
            step_scaled,
            z_equalities,
            z_inequalities,
            residual,
            solve_time_s,
            iterations: solution.iterations,
        })
    }

    /// Builds the solver on first use, afterwards overwrites its data in place.
    fn load(&mut self, p: &CscMatrix<f64>, q: &[f64], a: &CscMatrix<f64>, b: &[f64]) -> Result<()> {
        let fail = |e: &dyn std::fmt::Display| ApsisError::Numerical(format!("scp: Clarabel: {e}"));
        if let Some(solver) = self.solver.as_mut() {
            solver.update_P(&p.nzval).map_err(|e| fail(&e))?;
            solver.update_q(&q.to_vec()).map_err(|e| fail(&e))?;
            solver.update_A(&a.nzval).map_err(|e| fail(&e))?;
            solver.update_b(&b.to_vec()).map_err(|e| fail(&e))?;
        } else {
            let solver = DefaultSolver::new(p, q, a, b, &self.cones, self.settings.clone())
                .map_err(|e| fail(&e))?;
            self.solver = Some(solver);
        }
        Ok(())
    }

    /// Value of the convex model `L(x)` of the merit function at the scaled step `x`:
    /// `f + grad^T S x + 1/2 x^T P x + lambda (sum |h + H S x| + sum max(0, g + G S x))`.
    pub fn model_merit(&self, data: &SubproblemData, x: &[f64]) -> f64 {
        let lin = data.lin;
        let dp: Vec<f64> = x.iter().zip(&self.scales).map(|(xi, s)| xi * s).collect();
        let linear: f64 = lin.grad_objective.iter().zip(&dp).map(|(g, d)| g * d).sum();
        let p = self.assemble_p(data.curvature);
        let mut quad = 0.0;
        for j in 0..self.n {
            for k in p.colptr[j]..p.colptr[j + 1] {
                let i = p.rowval[k];
                // The upper triangle counts off-diagonal terms once for (i, j) and (j, i).
                let w = if i == j { 0.5 } else { 1.0 };
                quad += w * p.nzval[k] * x[i] * x[j];
            }
        }
        let eq: f64 = (0..self.m_e)
            .map(|r| (lin.value.equalities[r] + lin.jac_equalities.row(r).dot(&row(&dp))).abs())
            .sum();
        let cone_rows = self.cone_rows(lin);
        let ineq: f64 = (0..self.m_i)
            .map(|r| {
                let cone = lin.cones.iter().position(|c| c.inequality == r);
                let v = match cone {
                    // m + M dp + ||sigma_0 + Sigma dp||
                    Some(c) => {
                        let (mg, m) = &cone_rows[c];
                        let sigma = &lin.cones[c];
                        let md: f64 = mg.iter().zip(&dp).map(|(a, d)| a * d).sum();
                        let norm = (0..sigma.vector.len())
                            .map(|i| {
                                let v = sigma.vector[i]
                                    + (0..self.n)
                                        .map(|j| sigma.jacobian[(i, j)] * dp[j])
                                        .sum::<f64>();
                                v * v
                            })
                            .sum::<f64>()
                            .sqrt();
                        m + md + norm
                    }
                    None => lin.value.inequalities[r] + lin.jac_inequalities.row(r).dot(&row(&dp)),
                };
                v.max(0.0)
            })
            .sum();
        lin.value.objective + linear + quad + data.penalty_weight * (eq + ineq)
    }
}

/// `dp` as a row vector, to dot with a Jacobian row.
fn row(dp: &[f64]) -> nalgebra::RowDVector<f64> {
    nalgebra::RowDVector::from_row_slice(dp)
}

/// Largest violation of `A z + s = b`, `s` in (zero cone of `m_e` rows) x (nonnegative
/// cone) x (the second-order cones of `cone_dims` from row `row_cones`).
fn residual(
    a: &CscMatrix<f64>,
    b: &[f64],
    z: &[f64],
    m_e: usize,
    row_cones: usize,
    cone_dims: &[(usize, usize)],
) -> f64 {
    let mut az = vec![0.0; a.m];
    for (j, zj) in z.iter().enumerate().take(a.n) {
        for k in a.colptr[j]..a.colptr[j + 1] {
            az[a.rowval[k]] += a.nzval[k] * zj;
        }
    }
    let linear = az
        .iter()
        .zip(b)
        .enumerate()
        .take(row_cones)
        .map(|(r, (lhs, rhs))| {
            let excess = lhs - rhs;
            if r < m_e {
                excess.abs()
            } else {
                excess.max(0.0)
            }
        })
        .fold(0.0, f64::max);
    // s = b - A z must lie in each cone: s_0 >= ||s_1..q||.
    let mut r0 = row_cones;
    let mut cones = 0.0_f64;
    for &(_, q) in cone_dims {
        let s: Vec<f64> = (r0..r0 + 1 + q).map(|r| b[r] - az[r]).collect();
        let tail = s[1..].iter().map(|v| v * v).sum::<f64>().sqrt();
        cones = cones.max(tail - s[0]);
        r0 += 1 + q;
    }
    linear.max(cones)
}

/// Column-by-column CSC assembly.
#[derive(Default)]
struct CscBuilder {
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    nzval: Vec<f64>,
}

impl CscBuilder {
    fn start_column(&mut self) {
        self.colptr.push(self.nzval.len());
    }
    fn push(&mut self, row: usize, value: f64) {
        self.rowval.push(row);
        self.nzval.push(value);
    }
    fn finish(mut self, m: usize, n: usize) -> CscMatrix<f64> {
        self.colptr.push(self.nzval.len());
        debug_assert_eq!(self.colptr.len(), n + 1);
        CscMatrix::new(m, n, self.colptr, self.rowval, self.nzval)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scp::Evaluation;

    /// Every Clarabel status is classified as the design notes prescribe.
    #[test]
    fn every_status_is_classified() {
        use SolverStatus::*;
        let expected = [
            (Unsolved, StatusClass::Retry),
            (Solved, StatusClass::Solved),
            (PrimalInfeasible, StatusClass::ModellingError),
            (DualInfeasible, StatusClass::ModellingError),
            (AlmostSolved, StatusClass::AlmostSolved),
            (AlmostPrimalInfeasible, StatusClass::ModellingError),
            (AlmostDualInfeasible, StatusClass::ModellingError),
            (MaxIterations, StatusClass::Retry),
            (MaxTime, StatusClass::Retry),
            (NumericalError, StatusClass::Retry),
            (InsufficientProgress, StatusClass::Retry),
            (CallbackTerminated, StatusClass::Retry),
        ];
        for (status, class) in expected {
            assert_eq!(StatusClass::of(status), class, "{status:?}");
        }
    }

    fn one_var_lin(h: f64, dh: f64, df: f64) -> Linearization {
        Linearization {
            value: Evaluation {
                objective: 0.0,
                equalities: vec![h],
                inequalities: vec![],
            },
            grad_objective: vec![df],
            jac_equalities: DMatrix::from_element(1, 1, dh),
            jac_inequalities: DMatrix::zeros(0, 1),
            n_evaluations: 0,
            cones: Vec::new(),
        }
    }

    /// The LP `min x + lambda |h + x|` over `|x| <= r` has the closed-form solution
    /// `x = -h` when `lambda > 1` and `|h| <= r`; re-solving after `update_*` with new
    /// data must give the new closed-form answer (the structure is reused).
    #[test]
    fn reuse_after_update_matches_closed_form() {
        let limits = SolverLimits {
            max_iterations: 100,
            time_limit_s: 5.0,
            proximal_weight: 0.0,
        };
        let inf = f64::INFINITY;
        let mut sp = Subproblem::new(1, 1, 0, &[1.0], (&[-inf], &[inf]), &[], limits).unwrap();
        // Clarabel's default tolerances (tol_feas 1e-8, gap 1e-8) bound the error of x.
        const TOL: f64 = 1e-6;
        for (h, r) in [(0.3, 1.0), (-0.2, 0.5), (0.05, 0.1)] {
            let lin = one_var_lin(h, 1.0, 1.0);
            let data = SubproblemData {
                lin: &lin,
                p: &[0.0],
                radius: r,
                penalty_weight: 10.0,
                curvature: None,
            };
            let sol = sp.solve(&data, 1e-6).unwrap();
            assert_eq!(sol.status, SolverStatus::Solved);
            assert!(
                (sol.step_scaled[0] + h).abs() < TOL,
                "h {h}: {:?}",
                sol.step_scaled
            );
        }
        // A radius smaller than |h|: the step stops on the trust region, x = -r sign(h).
        let lin = one_var_lin(0.3, 1.0, 1.0);
        let data = SubproblemData {
            lin: &lin,
            p: &[0.0],
            radius: 0.1,
            penalty_weight: 10.0,
            curvature: None,
        };
        let sol = sp.solve(&data, 1e-6).unwrap();
        assert!((sol.step_scaled[0] + 0.1).abs() < TOL);
        // Model at the solution: 0 + (-0.1) + 10 * |0.3 - 0.1| = 1.9.
        assert!((sp.model_merit(&data, &sol.step_scaled) - 1.9).abs() < 1e-5);
    }

    const LIMITS: SolverLimits = SolverLimits {
        max_iterations: 100,
        time_limit_s: 5.0,
        proximal_weight: 0.0,
    };

    /// A linearisation with the given values and derivatives, no cones.
    fn lin_of(grad: &[f64], (h, jh): (&[f64], &[f64]), (g, jg): (&[f64], &[f64])) -> Linearization {
        let n = grad.len();
        Linearization {
            value: Evaluation {
                objective: 0.5,
                equalities: h.to_vec(),
                inequalities: g.to_vec(),
            },
            grad_objective: grad.to_vec(),
            jac_equalities: DMatrix::from_row_slice(h.len(), n, jh),
            jac_inequalities: DMatrix::from_row_slice(g.len(), n, jg),
            n_evaluations: 0,
            cones: Vec::new(),
        }
    }

    fn data<'a>(lin: &'a Linearization, p: &'a [f64], radius: f64) -> SubproblemData<'a> {
        SubproblemData {
            lin,
            p,
            radius,
            penalty_weight: 10.0,
            curvature: None,
        }
    }

    /// Clarabel's default tolerances (1e-8) bound the error of the step and multipliers.
    const TOL: f64 = 1e-6;

    /// `min -dp` with `g + G dp <= 0`, g = -0.5, G = 1, scale 2: `dp = 0.5`, x = 0.25, and
    /// the multiplier of the inequality is 1 (the objective's slope, scale-free); the model
    /// merit is `0.5 - 0.5`.
    #[test]
    fn inequality_step_multiplier_and_model() {
        let inf = f64::INFINITY;
        let mut sp = Subproblem::new(1, 0, 1, &[2.0], (&[-inf], &[inf]), &[], LIMITS).unwrap();
        let lin = lin_of(&[-1.0], (&[], &[]), (&[-0.5], &[1.0]));
        let d = data(&lin, &[0.0], 1.0);
        let sol = sp.solve(&d, 1e-6).unwrap();
        assert_eq!(sol.class, StatusClass::Solved);
        assert!(
            (sol.step_scaled[0] - 0.25).abs() < TOL,
            "{:?}",
            sol.step_scaled
        );
        assert!(
            (sol.z_inequalities[0] - 1.0).abs() < TOL,
            "{:?}",
            sol.z_inequalities
        );
        assert!(sol.z_equalities.is_empty());
        assert!(sol.residual < 1e-7, "{}", sol.residual);
        assert!(sol.iterations > 0);
        assert!((sp.model_merit(&d, &sol.step_scaled)).abs() < TOL);
        // Violated inequality model: g + G dp = 0.5 + 2 x, weighted by lambda.
        let m = sp.model_merit(&d, &[0.5]);
        assert!((m - (0.5 - 1.0 + 10.0 * 0.5)).abs() < 1e-12, "{m}");
    }

    /// `min dp + lambda |h + dp|`, h = 0.3: `dp = -0.3`, equality multiplier -1.
    #[test]
    fn equality_multiplier_sign() {
        let inf = f64::INFINITY;
        let mut sp = Subproblem::new(1, 1, 0, &[1.0], (&[-inf], &[inf]), &[], LIMITS).unwrap();
        let lin = lin_of(&[1.0], (&[0.3], &[1.0]), (&[], &[]));
        let sol = sp.solve(&data(&lin, &[0.0], 1.0), 1e-6).unwrap();
        assert!((sol.step_scaled[0] + 0.3).abs() < TOL);
        assert!(
            (sol.z_equalities[0] + 1.0).abs() < TOL,
            "{:?}",
            sol.z_equalities
        );
    }

    /// The box bounds in scaled units: from p = 1 with scale 2, lower 0.5 gives x >= -0.25
    /// and upper 1.5 gives x <= 0.25; without bounds the radius (0.75) limits.
    #[test]
    fn box_bounds_in_scaled_units() {
        let lin_down = lin_of(&[1.0], (&[], &[]), (&[], &[]));
        let lin_up = lin_of(&[-1.0], (&[], &[]), (&[], &[]));
        let mut sp = Subproblem::new(1, 0, 0, &[2.0], (&[0.5], &[1.5]), &[], LIMITS).unwrap();
        let x = sp
            .solve(&data(&lin_down, &[1.0], 0.75), 1e-6)
            .unwrap()
            .step_scaled[0];
        assert!((x + 0.25).abs() < TOL, "{x}");
        let x = sp
            .solve(&data(&lin_up, &[1.0], 0.75), 1e-6)
            .unwrap()
            .step_scaled[0];
        assert!((x - 0.25).abs() < TOL, "{x}");
        let inf = f64::INFINITY;
        let mut sp = Subproblem::new(1, 0, 0, &[2.0], (&[-inf], &[inf]), &[], LIMITS).unwrap();
        let x = sp
            .solve(&data(&lin_down, &[1.0], 0.75), 1e-6)
            .unwrap()
            .step_scaled[0];
        assert!((x + 0.75).abs() < TOL, "{x}");
        let x = sp
            .solve(&data(&lin_up, &[1.0], 0.75), 1e-6)
            .unwrap()
            .step_scaled[0];
        assert!((x - 0.75).abs() < TOL, "{x}");
    }

    /// A linear constraint `3 p0 + 4 p1 <= 10` (the 3 given as 1 + 2) at p = (1, 1), p1
    /// fixed by its bounds, scales (1, 2): `3 dp0 <= 3`, so `min -dp0` gives dp0 = 1.
    #[test]
    fn linear_constraint_rows() {
        let c = LinearConstraint {
            name: "c".into(),
            coefficients: vec![(0, 1.0), (1, 4.0), (0, 2.0)],
            upper: 10.0,
        };
        let inf = f64::INFINITY;
        let mut sp = Subproblem::new(
            2,
            0,
            0,
            &[1.0, 2.0],
            (&[-inf, 1.0], &[inf, 1.0]),
            &[c],
            LIMITS,
        )
        .unwrap();
        let lin = lin_of(&[-1.0, 0.0], (&[], &[]), (&[], &[]));
        let sol = sp.solve(&data(&lin, &[1.0, 1.0], 10.0), 1e-6).unwrap();
        assert!(
            (sol.step_scaled[0] - 1.0).abs() < TOL,
            "{:?}",
            sol.step_scaled
        );
        assert!(sol.step_scaled[1].abs() < TOL);
        // From p0 = 0 the room is 3 + 3: dp0 = 2 (and p1 = 1 still).
        let sol = sp.solve(&data(&lin, &[0.0, 1.0], 10.0), 1e-6).unwrap();
        assert!(
            (sol.step_scaled[0] - 2.0).abs() < TOL,
            "{:?}",
            sol.step_scaled
        );
    }

    /// The proximal term `w/2 x^2`: `min x + 2 x^2` gives x = -1/4; with the curvature
    /// `B = [[2, 1], [0, 1]]` (used as its symmetric part [[2, .5], [.5, 1]]) and q =
    /// (-1, -1), x = B^-1 (1, 1) = (0.5, 1.5) / 1.75, model `f - (x0 + x1) / 2`.
    #[test]
    fn proximal_and_curvature_terms() {
        let inf = f64::INFINITY;
        let limits = SolverLimits {
            proximal_weight: 4.0,
            ..LIMITS
        };
        let mut sp = Subproblem::new(1, 0, 0, &[1.0], (&[-inf], &[inf]), &[], limits).unwrap();
        let lin = lin_of(&[1.0], (&[], &[]), (&[], &[]));
        let d = data(&lin, &[0.0], 1.0);
        let sol = sp.solve(&d, 1e-6).unwrap();
        assert!(
            (sol.step_scaled[0] + 0.25).abs() < TOL,
            "{:?}",
            sol.step_scaled
        );
        assert!((sp.model_merit(&d, &sol.step_scaled) - (0.5 - 0.125)).abs() < TOL);

        let mut sp =
            Subproblem::new(2, 0, 0, &[1.0, 1.0], (&[-inf; 2], &[inf; 2]), &[], LIMITS).unwrap();
        let b = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 0.0, 1.0]);
        let lin = lin_of(&[-1.0, -1.0], (&[], &[]), (&[], &[]));
        let d = SubproblemData {
            curvature: Some(&b),
            ..data(&lin, &[0.0, 0.0], 1.0)
        };
        let sol = sp.solve(&d, 1e-6).unwrap();
        let want = [0.5 / 1.75, 1.5 / 1.75];
        for (x, w) in sol.step_scaled.iter().zip(want) {
            assert!((x - w).abs() < TOL, "{:?}", sol.step_scaled);
        }
        let m = sp.model_merit(&d, &want);
        assert!((m - (0.5 - 0.5 * (want[0] + want[1]))).abs() < 1e-12, "{m}");
    }

    /// A second-order cone keeps the norm: `g = -2 + ||(p, 1)||` at p = 0 has value -1 and
    /// zero gradient, so its linearisation allows any step, the cone only `p <= sqrt 3`.
    #[test]
    fn cone_keeps_the_norm() {
        let inf = f64::INFINITY;
        let mut sp = Subproblem::new(1, 0, 1, &[1.0], (&[-inf], &[inf]), &[], LIMITS)
            .unwrap()
            .with_cones(&[(0, 2)])
            .unwrap();
        let mut lin = lin_of(&[-1.0], (&[], &[]), (&[-1.0], &[0.0]));
        lin.cones = vec![crate::scp::ConeTerm {
            inequality: 0,
            vector: vec![0.0, 1.0],
            jacobian: DMatrix::from_row_slice(2, 1, &[1.0, 0.0]),
        }];
        let d = data(&lin, &[0.0], 5.0);
        let sol = sp.solve(&d, 1e-6).unwrap();
        assert_eq!(sol.class, StatusClass::Solved);
        assert!(
            (sol.step_scaled[0] - 3f64.sqrt()).abs() < TOL,
            "{:?}",
            sol.step_scaled
        );
        assert!(sol.residual < 1e-7);
        // Model: 0.5 - x + lambda max(0, -2 + sqrt(x^2 + 1)).
        let m = sp.model_merit(&d, &[2.0]);
        assert!(
            (m - (0.5 - 2.0 + 10.0 * (5f64.sqrt() - 2.0))).abs() < 1e-12,
            "{m}"
        );
        assert!((sp.model_merit(&d, &[1.0]) - (0.5 - 1.0)).abs() < 1e-12);
        // A linearisation without the declared cone is refused.
        let plain = lin_of(&[-1.0], (&[], &[]), (&[-1.0], &[0.0]));
        let msg = sp
            .solve(&data(&plain, &[0.0], 5.0), 1e-6)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("the linearisation has cones"), "{msg}");
    }

    /// Cones on an inequality that does not exist, or of no length, are refused.
    #[test]
    fn bad_cones_are_refused() {
        let inf = f64::INFINITY;
        let sp = || Subproblem::new(1, 0, 1, &[1.0], (&[-inf], &[inf]), &[], LIMITS).unwrap();
        assert!(sp().with_cones(&[(1, 2)]).is_err());
        assert!(sp().with_cones(&[(0, 0)]).is_err());
        assert!(sp().with_cones(&[(0, 1)]).is_ok());
    }

    /// An answer whose residual exceeds the limit is not used: class Retry, zero step and
    /// multipliers.
    #[test]
    fn large_residual_is_a_retry() {
        let inf = f64::INFINITY;
        let mut sp = Subproblem::new(1, 1, 1, &[1.0], (&[-inf], &[inf]), &[], LIMITS).unwrap();
        let lin = lin_of(&[1.0], (&[0.3], &[1.0]), (&[-0.5], &[1.0]));
        let sol = sp.solve(&data(&lin, &[0.0], 1.0), 0.0).unwrap();
        assert_eq!(sol.status, SolverStatus::Solved);
        assert!(
            sol.residual > 0.0 && sol.residual < 1e-7,
            "{}",
            sol.residual
        );
        assert_eq!(sol.class, StatusClass::Retry);
        assert_eq!(sol.step_scaled, [0.0]);
        assert_eq!(
            (sol.z_equalities, sol.z_inequalities),
            (vec![0.0], vec![0.0])
        );
        // A solver stopped after one iteration: Retry with an infinite residual.
        let limits = SolverLimits {
            max_iterations: 1,
            ..LIMITS
        };
        let mut sp = Subproblem::new(1, 1, 1, &[1.0], (&[-inf], &[inf]), &[], limits).unwrap();
        let sol = sp.solve(&data(&lin, &[0.0], 1.0), 1e-6).unwrap();
        assert_eq!(sol.class, StatusClass::Retry);
        assert_eq!(sol.residual, f64::INFINITY);
    }

    /// `residual`: |excess| on the zero-cone rows, the positive part on the nonnegative
    /// rows, `||s_1..|| - s_0` on a second-order cone.
    #[test]
    fn residual_by_cone() {
        // A = I (4x4), z given, so A z = z and s = b - z.
        let a = CscMatrix::new(4, 4, vec![0, 1, 2, 3, 4], vec![0, 1, 2, 3], vec![1.0; 4]);
        let b = [0.0, 0.0, 0.0, 0.0];
        // Row 0 equality: |-0.3 - 0|; row 1 nonnegative: max(0, 0.2).
        assert!((residual(&a, &b, &[-0.3, 0.2, 0.0, 0.0], 1, 4, &[]) - 0.3).abs() < 1e-15);
        assert!((residual(&a, &b, &[-0.1, 0.2, 0.0, 0.0], 1, 4, &[]) - 0.2).abs() < 1e-15);
        assert_eq!(residual(&a, &b, &[0.0, -0.5, 0.0, 0.0], 1, 4, &[]), 0.0);
        // Rows 1..4 a cone of 3: s = -z = (-1, 0, -2): ||(0, 2)|| - (-1) = 3.
        let r = residual(&a, &b, &[0.0, 1.0, 0.0, 2.0], 1, 1, &[(0, 2)]);
        assert!((r - 3.0).abs() < 1e-15, "{r}");
        // Inside the cone: s = (2, 1, 0) gives 1 - 2 < 0, so the linear rows decide (0).
        assert_eq!(
            residual(&a, &b, &[0.0, -2.0, -1.0, 0.0], 1, 1, &[(0, 2)]),
            0.0
        );
    }

    /// Every block at once, with indices that differ (n = 3, two of each constraint kind):
    /// `min -dp0` subject to `-1 + dp0 - dp1 = 0`, `0.5 + dp2 = 0`, `-2 + dp0 <= 0`,
    /// `-1 + dp1 + dp2 <= 0`, the exact `p0 <= 5` and `2 p1 <= 1.8`, `p2` in [-1, 1], from
    /// p = 0 with scales (1, 2, 0.5). The equalities give dp1 = dp0 - 1, dp2 = -0.5; the
    /// linear `dp1 <= 0.9` is the binding one, so dp = (1.9, 0.9, -0.5), x = dp / s, and
    /// the first equality's multiplier is 1 (the x0 column: -1 + z_e0 = 0), the rest 0.
    #[test]
    fn all_blocks_with_distinct_indices() {
        let linear = [
            LinearConstraint {
                name: "l0".into(),
                coefficients: vec![(0, 1.0)],
                upper: 5.0,
            },
            LinearConstraint {
                name: "l1".into(),
                coefficients: vec![(1, 2.0)],
                upper: 1.8,
            },
        ];
        let inf = f64::INFINITY;
        let mut sp = Subproblem::new(
            3,
            2,
            2,
            &[1.0, 2.0, 0.5],
            (&[-inf, -inf, -1.0], &[inf, inf, 1.0]),
            &linear,
            LIMITS,
        )
        .unwrap();
        let lin = lin_of(
            &[-1.0, 0.0, 0.0],
            (&[-1.0, 0.5], &[1.0, -1.0, 0.0, 0.0, 0.0, 1.0]),
            (&[-2.0, -1.0], &[1.0, 0.0, 0.0, 0.0, 1.0, 1.0]),
        );
        let d = data(&lin, &[0.0; 3], 10.0);
        let sol = sp.solve(&d, 1e-6).unwrap();
        assert_eq!(sol.class, StatusClass::Solved);
        let want = [1.9, 0.45, -1.0];
        for (x, w) in sol.step_scaled.iter().zip(want) {
            assert!((x - w).abs() < TOL, "{:?}", sol.step_scaled);
        }
        for (z, w) in sol.z_equalities.iter().zip([1.0, 0.0]) {
            assert!((z - w).abs() < TOL, "{:?}", sol.z_equalities);
        }
        assert!(sol.z_inequalities.iter().all(|z| z.abs() < TOL));
        assert!(sol.residual < 1e-7, "{}", sol.residual);
        // The model at the solution: 0.5 - 1.9, every constraint met.
        assert!((sp.model_merit(&d, &want) - (0.5 - 1.9)).abs() < 1e-12);
        // At x = (3, 0, 0), dp = (3, 0, 0): |h| = (2, 0.5), g = (1, 0): 0.5 - 3 + 10 * 3.5.
        let m = sp.model_merit(&d, &[3.0, 0.0, 0.0]);
        assert!((m - (0.5 - 3.0 + 35.0)).abs() < 1e-12, "{m}");
        // Re-solved from another point (the structure reused): p = (1, 0, 0) has 4 of room
        // on l0 and the same on l1, the same step.
        let sol = sp.solve(&data(&lin, &[1.0, 0.0, 0.0], 10.0), 1e-6).unwrap();
        for (x, w) in sol.step_scaled.iter().zip(want) {
            assert!((x - w).abs() < TOL, "{:?}", sol.step_scaled);
        }
    }

    /// A cone on the second of two inequalities: `g0 = -5 + dp` (slack) and `g1 = -2 +
    /// ||(dp, 1)||` give dp = sqrt 3, as with the cone alone; scale 2: x = sqrt 3 / 2.
    #[test]
    fn cone_on_the_second_inequality() {
        let inf = f64::INFINITY;
        let mut sp = Subproblem::new(1, 0, 2, &[2.0], (&[-inf], &[inf]), &[], LIMITS)
            .unwrap()
            .with_cones(&[(1, 2)])
            .unwrap();
        let mut lin = lin_of(&[-1.0], (&[], &[]), (&[-5.0, -1.0], &[1.0, 0.0]));
        lin.cones = vec![crate::scp::ConeTerm {
            inequality: 1,
            vector: vec![0.0, 1.0],
            jacobian: DMatrix::from_row_slice(2, 1, &[1.0, 0.0]),
        }];
        let d = data(&lin, &[0.0], 5.0);
        let sol = sp.solve(&d, 1e-6).unwrap();
        assert_eq!(sol.class, StatusClass::Solved);
        assert!(
            (sol.step_scaled[0] - 0.5 * 3f64.sqrt()).abs() < TOL,
            "{:?}",
            sol.step_scaled
        );
        // Model at x = 1 (dp = 2): g0 = -3 (met), g1 = -2 + sqrt 5.
        let m = sp.model_merit(&d, &[1.0]);
        assert!(
            (m - (0.5 - 2.0 + 10.0 * (5f64.sqrt() - 2.0))).abs() < 1e-12,
            "{m}"
        );
    }

    /// A cone whose inequality also has a linear part: `g = -2 + 0.5 dp + ||(1 + dp, 1)||`
    /// (so `M = G - sigma^T Sigma / ||sigma|| = 0.5`). `min -dp` ends where `(1 + d)^2 + 1
    /// = (2 - d / 2)^2`, i.e. `0.75 d^2 + 4 d - 2 = 0`, d = (sqrt 22 - 4) / 1.5.
    #[test]
    fn cone_with_a_linear_part() {
        let inf = f64::INFINITY;
        let mut sp = Subproblem::new(1, 0, 1, &[1.0], (&[-inf], &[inf]), &[], LIMITS)
            .unwrap()
            .with_cones(&[(0, 2)])
            .unwrap();
        let root2 = 2f64.sqrt();
        let mut lin = lin_of(&[-1.0], (&[], &[]), (&[-2.0 + root2], &[0.5 + 1.0 / root2]));
        lin.cones = vec![crate::scp::ConeTerm {
            inequality: 0,
            vector: vec![1.0, 1.0],
            jacobian: DMatrix::from_row_slice(2, 1, &[1.0, 0.0]),
        }];
        let d = data(&lin, &[0.0], 5.0);
        let sol = sp.solve(&d, 1e-6).unwrap();
        let want = (22f64.sqrt() - 4.0) / 1.5;
        assert!(
            (sol.step_scaled[0] - want).abs() < TOL,
            "{:?} vs {want}",
            sol.step_scaled
        );
        // Model at dp = 1: g = -1.5 + sqrt 5.
        let m = sp.model_merit(&d, &[1.0]);
        assert!(
            (m - (0.5 - 1.0 + 10.0 * (5f64.sqrt() - 1.5))).abs() < 1e-12,
            "{m}"
        );
    }
}
