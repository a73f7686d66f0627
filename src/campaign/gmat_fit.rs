//! A tabulated thrust-per-jet curve (thrust against fuel used) turned into GMAT's
//! `ChemicalThruster` pressure polynomial, so that GMAT integrates the blow-down
//! itself when it re-flies an apsis campaign.
//!
//! ## Why a fit is possible
//! In a blow-down tank (isothermal ideal gas, GMAT `ChemicalTank`,
//! `PressureModel = BlowDown`) the pressure after using `u` kg of fuel is
//! `P(u) = P0 V0 / (V0 + u / rho)`, with `V0` the initial ullage. So the fuel used
//! is a function of the pressure, `u = rho V0 (P0 / P - 1)`, and a curve `F(u)` is a
//! curve `F(P)`. GMAT's thrust (`ChemicalThruster::CalculateThrustAndIsp`, see
//! [`crate::propulsion::thruster`]) at `T = T_ref` is
//!
//! ```text
//! F(P) = C1 + C2 P + C5 P^2 + C6 P^C7 + C8 P^C9 + C10 P^C11 + C12 C13^(C14 P)
//! ```
//!
//! (C3, C4 duplicate C1, C2 and are left 0). With the exponents `C7, C9, C11` and
//! `C14` fixed, `F` is linear in the other coefficients.
//!
//! ## The fit
//! The coefficients minimise the squared thrust error on a uniform grid of fuel
//! used over `[0, u_max]` (the part of the tank the campaign uses), subject to one
//! condition per burn: the burn's time integral
//! `int du / F(u)` over the fuel it used is the table's. A fixed-duration burn of
//! duration `T` uses the fuel `Δu` with `T = (g0 Isp / (n DC)) int du / F(u)`
//! (mass flow `n DC F / (g0 Isp)`), so with those integrals equal GMAT burns the same
//! fuel in every burn, and delivers the same impulse (`g0 Isp Δu` at constant Isp):
//! the fit's error only moves impulse *within* a burn. The conditions are nonlinear
//! in the coefficients; they are linearised about the current fit
//! (`int (F_new - F_old) / F_old^2 du = int 1/F_old - int 1/F_table`) and iterated,
//! each step a least-squares problem with the conditions as heavily weighted rows,
//! solved by SVD on scaled columns. The exponents are chosen from a small set by the
//! smallest residual.
//!
//! ## Scale convention
//! GMAT applies `ThrustScaleFactor` to the thrust only and `DutyCycle` to both
//! thrust and mass flow (`appliedThrust = TSF DC F`, `mDot = DC F / (g0 Isp)`). The
//! apsis `scale_both` convention (`thrust = TSF DC F`, mass flow `TSF DC F / (g0
//! Isp)`) is therefore GMAT's with `DutyCycle = TSF DC` and `ThrustScaleFactor = 1`,
//! exactly ([`gmat_propulsion`]).

use nalgebra::{DMatrix, DVector};

use crate::propulsion::thruster::{
    PropulsionConfig, PropulsionSystem, ScaleConvention, ThrusterConfig, COEFFICIENT_COUNT,
};
use crate::propulsion::PressureModel;
use crate::{ApsisError, Result};

const CONTEXT: &str = "GMAT thrust polynomial fit";

/// Grid points of the least-squares thrust error.
const FIT_POINTS: usize = 401;
/// Quadrature points per burn for the burn-time conditions (Simpson, odd).
const BURN_POINTS: usize = 201;
/// Weight of a burn-time condition row against a thrust row: enough that the
/// conditions hold to ~1e-9 relative, not so large that the SVD loses the rest.
const CONDITION_WEIGHT: f64 = 1e6;
/// Newton steps on the linearised burn-time conditions.
const NEWTON_STEPS: usize = 4;

/// Candidate exponents for the three power terms `P^C7, P^C9, P^C11`.
const POWER_EXPONENTS: [f64; 11] = [
    -1.0, -2.0, -3.0, -4.0, -6.0, 3.0, 4.0, 6.0, 20.0, 50.0, 80.0,
];
/// Candidate rates `k` of the exponential term `exp(k P / P0)` (0: no term).
const EXP_RATES: [f64; 12] = [
    0.0, 30.0, 60.0, 100.0, 150.0, 200.0, 300.0, 400.0, 600.0, -30.0, -100.0, -300.0,
];

/// A fitted GMAT thrust polynomial and how well it reproduces the table.
#[derive(Debug, Clone, PartialEq)]
pub struct ThrustFit {
    /// GMAT `C1..C16` of one jet, N (terms as in the module docs).
    pub thrust_coefficients: Vec<f64>,
    /// Fuel used over which the fit holds, kg (from 0).
    pub fuel_used_max_kg: f64,
    /// Tank pressure range of the fit, kPa (high, low).
    pub pressure_range_kpa: (f64, f64),
    /// Largest `|F_fit - F_table|` on a fine grid over the range, N.
    pub max_error_n: f64,
    /// Fuel used where that largest error occurs, kg.
    pub max_error_at_fuel_used_kg: f64,
    /// Root-mean-square error over the range, N.
    pub rms_error_n: f64,
    /// Relative error of each burn's `int du / F` (its duration for its fuel).
    pub burn_time_rel_error: Vec<f64>,
}

/// The GMAT form of a propulsion configuration: a GMAT polynomial thruster and the
/// GMAT scale convention. `scale_both` becomes `DutyCycle = TSF DC`,
/// `ThrustScaleFactor = 1` (module docs); a tabulated thrust becomes `fit`'s
/// polynomial (a constant Isp is required).
pub fn gmat_propulsion(p: &PropulsionConfig, fit: Option<&ThrustFit>) -> Result<PropulsionConfig> {
    let mut out = p.clone();
    if p.convention == ScaleConvention::ScaleBoth {
        let dc = p.thrust_scale_factor * p.duty_cycle;
        if !(dc > 0.0 && dc <= 1.0) {
            return Err(ApsisError::invalid(
                CONTEXT,
                "propulsion.thrust_scale_factor",
                p.thrust_scale_factor,
                format!(
                    "scale_both maps to GMAT DutyCycle = TSF x DC = {dc}, which must be in (0, 1]"
                ),
            ));
        }
        out.duty_cycle = dc;
        out.thrust_scale_factor = 1.0;
        out.convention = ScaleConvention::Gmat;
    }
    if let ThrusterConfig::Tabulated { .. } = &p.thruster {
        let isp = constant_isp(p)?;
        let fit = fit.ok_or_else(|| {
            ApsisError::invalid(
                CONTEXT,
                "propulsion.thruster.model",
                "tabulated",
                "a tabulated thruster needs a fitted GMAT polynomial",
            )
        })?;
        out.thruster = ThrusterConfig::GmatPolynomial {
            thrust_coefficients: fit.thrust_coefficients.clone(),
            isp_coefficients: vec![isp],
        };
    }
    Ok(out)
}

fn constant_isp(p: &PropulsionConfig) -> Result<f64> {
    match &p.thruster {
        ThrusterConfig::Tabulated {
            isp_s: Some(isp),
            isp_table_s: None,
            ..
        } => Ok(*isp),
        ThrusterConfig::Tabulated { .. } => Err(ApsisError::invalid(
            CONTEXT,
            "propulsion.thruster.isp_table_s",
            "table",
            "only a constant Isp (isp_s) is exported to GMAT",
        )),
        ThrusterConfig::GmatPolynomial { .. } => Err(ApsisError::invalid(
            CONTEXT,
            "propulsion.thruster.model",
            "gmat_polynomial",
            "nothing to fit",
        )),
    }
}

/// Fit GMAT's thrust polynomial to the tabulated thrust of `p` over the fuel used
/// `[0, fuel_used_max_kg]`, keeping each burn's `int du / F` (the burns given as
/// fuel-used intervals `(u_start, u_end)`, kg) equal to the table's (module docs).
pub fn fit_thrust_polynomial(
    p: &PropulsionConfig,
    fuel_used_max_kg: f64,
    burns_fuel_used_kg: &[(f64, f64)],
) -> Result<ThrustFit> {
    constant_isp(p)?;
    let system = fit_system(p)?;
    let fuel0 = system.initial_fuel_kg();
    check_fit_range(fuel0, fuel_used_max_kg, burns_fuel_used_kg)?;
    let tank = system.tank();
    let p0 = tank.pressure_kpa(fuel0)?;
    let table = |u: f64| table_point(&system, fuel0, u);
    // Thrust rows.
    let mut grid = Vec::with_capacity(FIT_POINTS);
    for i in 0..FIT_POINTS {
        let u = fuel_used_max_kg * i as f64 / (FIT_POINTS - 1) as f64;
        let (pk, f) = table(u)?;
        grid.push((pk / p0, f));
    }
    // Burn quadratures: x = P / P0 at the Simpson nodes, weights in kg, and the
    // table's integral of 1/F.
    let mut burns = Vec::with_capacity(burns_fuel_used_kg.len());
    for &(a, b) in burns_fuel_used_kg {
        let h = (b - a) / (BURN_POINTS - 1) as f64;
        let mut nodes = Vec::with_capacity(BURN_POINTS);
        let mut target = 0.0;
        for j in 0..BURN_POINTS {
            let w = simpson_weight(h, j);
            let (pk, f) = table(a + h * j as f64)?;
            nodes.push((pk / p0, w));
            target += w / f;
        }
        burns.push((nodes, target));
    }
    let (basis, c) = best_basis(&grid, &burns)?;
    let thrust_coefficients = basis.gmat_coefficients(&c, p0);

    // Check with apsis's own GMAT polynomial (the code GMAT's is validated against).
    let mut fitted = p.clone();
    fitted.thruster = ThrusterConfig::GmatPolynomial {
        thrust_coefficients: thrust_coefficients.clone(),
        isp_coefficients: vec![constant_isp(p)?],
    };
    let fitted = PropulsionSystem::new(&fitted)?;
    let check_points = 4 * FIT_POINTS;
    let (max_err, max_at, sum_sq) =
        thrust_errors(&fitted, fuel0, fuel_used_max_kg, check_points, &table)?;
    let burn_time_rel_error = burn_time_errors(&fitted, fuel0, burns_fuel_used_kg, &burns)?;
    Ok(ThrustFit {
        thrust_coefficients,
        fuel_used_max_kg,
        pressure_range_kpa: (p0, tank.pressure_kpa(fuel0 - fuel_used_max_kg)?),
        max_error_n: max_err,
        max_error_at_fuel_used_kg: max_at,
        rms_error_n: (sum_sq / check_points as f64).sqrt(),
        burn_time_rel_error,
    })
}

/// The propulsion system of a fit: GMAT's thrust depends on the tank pressure only,
/// so the tank must blow down.
fn fit_system(p: &PropulsionConfig) -> Result<PropulsionSystem> {
    if p.tank.pressure_model != PressureModel::BlowDown {
        return Err(ApsisError::invalid(
            CONTEXT,
            "propulsion.tank.pressure_model",
            "pressure_regulated",
            "GMAT's thrust depends on the tank pressure only: a tabulated curve needs a blow-down tank",
        ));
    }
    PropulsionSystem::new(p)
}

/// The fit range lies inside the tank's fuel `fuel0_kg`, and each burn inside it.
fn check_fit_range(
    fuel0_kg: f64,
    fuel_used_max_kg: f64,
    burns_fuel_used_kg: &[(f64, f64)],
) -> Result<()> {
    if !(fuel_used_max_kg.is_finite() && fuel_used_max_kg > 0.0 && fuel_used_max_kg <= fuel0_kg) {
        return Err(ApsisError::invalid(
            CONTEXT,
            "fuel_used_max_kg",
            fuel_used_max_kg,
            format!("must be in (0, {fuel0_kg}] kg"),
        ));
    }
    for (i, &(a, b)) in burns_fuel_used_kg.iter().enumerate() {
        if !(a >= 0.0 && b > a && b <= fuel_used_max_kg) {
            return Err(ApsisError::invalid(
                CONTEXT,
                format!("burns_fuel_used_kg[{i}]"),
                format!("({a}, {b})"),
                "must be increasing and inside the fit range",
            ));
        }
    }
    Ok(())
}

/// The table at fuel used `u_kg`: tank pressure (kPa) and thrust of one jet (N).
fn table_point(system: &PropulsionSystem, fuel0_kg: f64, u_kg: f64) -> Result<(f64, f64)> {
    let perf = system.performance(fuel0_kg - u_kg)?;
    Ok((perf.pressure_kpa, perf.thrust_per_jet_n))
}

/// Composite Simpson weight of node `j` of [`BURN_POINTS`] nodes `h` apart:
/// `h/3 (1, 4, 2, 4, ..., 2, 4, 1)`.
fn simpson_weight(h: f64, j: usize) -> f64 {
    h / 3.0
        * if j == 0 || j == BURN_POINTS - 1 {
            1.0
        } else if j % 2 == 1 {
            4.0
        } else {
            2.0
        }
}

/// The candidate basis with the least thrust residual, and its coefficients.
fn best_basis(grid: &[(f64, f64)], burns: &[BurnQuadrature]) -> Result<(Basis, DVector<f64>)> {
    let mut best: Option<(f64, Basis, DVector<f64>)> = None;
    for (i, &e1) in POWER_EXPONENTS.iter().enumerate() {
        for (j, &e2) in POWER_EXPONENTS.iter().enumerate().skip(i + 1) {
            for &e3 in POWER_EXPONENTS.iter().skip(j + 1) {
                for &k in &EXP_RATES {
                    let basis = Basis {
                        powers: [e1, e2, e3],
                        exp_rate: k,
                    };
                    if let Some((cost, c)) = fit_basis(&basis, grid, burns) {
                        if best.as_ref().is_none_or(|b| cost < b.0) {
                            best = Some((cost, basis, c));
                        }
                    }
                }
            }
        }
    }
    let (_, basis, c) = best.ok_or_else(|| ApsisError::Model {
        model: CONTEXT.into(),
        reason: "no candidate basis gave a finite fit".into(),
    })?;
    Ok((basis, c))
}

/// The fitted thrust against the table on `check_points` points over the range:
/// the largest error (N), the fuel used where it occurs (kg), the sum of squares.
fn thrust_errors(
    fitted: &PropulsionSystem,
    fuel0_kg: f64,
    fuel_used_max_kg: f64,
    check_points: usize,
    table: &dyn Fn(f64) -> Result<(f64, f64)>,
) -> Result<(f64, f64, f64)> {
    let (mut max_err, mut max_at, mut sum_sq) = (0.0_f64, 0.0, 0.0);
    for i in 0..check_points {
        let u = fuel_used_max_kg * i as f64 / (check_points - 1) as f64;
        let err = fitted.performance(fuel0_kg - u)?.thrust_per_jet_n - table(u)?.1;
        if !err.is_finite() {
            return Err(ApsisError::Model {
                model: CONTEXT.into(),
                reason: format!("fitted thrust not finite at {u} kg used"),
            });
        }
        sum_sq += err * err;
        if err.abs() > max_err {
            max_err = err.abs();
            max_at = u;
        }
    }
    Ok((max_err, max_at, sum_sq))
}

/// Each burn's `int du / F` with the fitted thrust, relative to the table's.
fn burn_time_errors(
    fitted: &PropulsionSystem,
    fuel0_kg: f64,
    burns_fuel_used_kg: &[(f64, f64)],
    burns: &[BurnQuadrature],
) -> Result<Vec<f64>> {
    let mut burn_time_rel_error = Vec::with_capacity(burns.len());
    for (&(a, b), (_, target)) in burns_fuel_used_kg.iter().zip(burns) {
        let h = (b - a) / (BURN_POINTS - 1) as f64;
        let mut got = 0.0;
        for j in 0..BURN_POINTS {
            let w = simpson_weight(h, j);
            got += w / fitted
                .performance(fuel0_kg - a - h * j as f64)?
                .thrust_per_jet_n;
        }
        burn_time_rel_error.push(got / target - 1.0);
    }
    Ok(burn_time_rel_error)
}

/// Basis functions of `x = P / P0`: `1, x, x^2, x^a, x^b, x^c` and, when
/// `exp_rate != 0`, `exp(k x)`.
#[derive(Debug, Clone, Copy)]
struct Basis {
    powers: [f64; 3],
    exp_rate: f64,
}

impl Basis {
    fn len(&self) -> usize {
        if self.exp_rate == 0.0 {
            6
        } else {
            7
        }
    }

    fn eval(&self, x: f64, out: &mut [f64]) {
        out[0] = 1.0;
        out[1] = x;
        out[2] = x * x;
        for (o, e) in out[3..6].iter_mut().zip(self.powers) {
            *o = x.powf(e);
        }
        if self.exp_rate != 0.0 {
            // Shifted to x = 1 so the column is O(1); the shift goes into C12.
            out[6] = (self.exp_rate * (x - 1.0)).exp();
        }
    }

    fn value(&self, c: &DVector<f64>, x: f64) -> f64 {
        let mut phi = [0.0; 7];
        self.eval(x, &mut phi);
        c.iter().zip(&phi).map(|(a, b)| a * b).sum()
    }

    /// `c_j x^e = (c_j / P0^e) P^e`; `c exp(k (x - 1)) = c e^-k e^((k / P0) P)`.
    fn gmat_coefficients(&self, c: &DVector<f64>, p0: f64) -> Vec<f64> {
        let mut g = vec![0.0; COEFFICIENT_COUNT];
        g[0] = c[0];
        g[1] = c[1] / p0;
        g[4] = c[2] / (p0 * p0);
        for (m, e) in self.powers.iter().enumerate() {
            g[5 + 2 * m] = c[3 + m] / p0.powf(*e);
            g[6 + 2 * m] = *e;
        }
        if self.exp_rate != 0.0 {
            g[11] = c[6] * (-self.exp_rate).exp();
            g[12] = std::f64::consts::E;
            g[13] = self.exp_rate / p0;
        }
        g
    }
}

type BurnQuadrature = (Vec<(f64, f64)>, f64);

/// Least squares on one basis with the burn-time conditions; returns the thrust
/// residual sum of squares and the coefficients.
fn fit_basis(
    basis: &Basis,
    grid: &[(f64, f64)],
    burns: &[BurnQuadrature],
) -> Option<(f64, DVector<f64>)> {
    let n = basis.len();
    let rows = grid.len() + burns.len();
    let mut a = DMatrix::<f64>::zeros(rows, n);
    let mut rhs = DVector::<f64>::zeros(rows);
    let mut phi = [0.0; 7];
    for (i, &(x, f)) in grid.iter().enumerate() {
        basis.eval(x, &mut phi);
        for j in 0..n {
            a[(i, j)] = phi[j];
        }
        rhs[i] = f;
    }
    // Plain least squares first, then Newton steps on the conditions.
    let mut c = solve(
        &a.rows(0, grid.len()).into_owned(),
        &rhs.rows(0, grid.len()).into_owned(),
    )?;
    for _ in 0..NEWTON_STEPS {
        for (k, (nodes, target)) in burns.iter().enumerate() {
            let r = grid.len() + k;
            // 1/F_new ~ 2/F_old - F_new/F_old^2, so the condition int 1/F_new =
            // target reads int F_new/F_old^2 = 2 int 1/F_old - target; the row is
            // divided by the target so that all conditions are relative.
            let mut row = vec![0.0; n];
            let mut inv_old = 0.0;
            for &(x, w) in nodes {
                let f_old = basis.value(&c, x);
                if !(f_old.is_finite() && f_old > 0.0) {
                    return None;
                }
                basis.eval(x, &mut phi);
                for j in 0..n {
                    row[j] += w * phi[j] / (f_old * f_old);
                }
                inv_old += w / f_old;
            }
            let scale = CONDITION_WEIGHT / target;
            for j in 0..n {
                a[(r, j)] = row[j] * scale;
            }
            rhs[r] = (2.0 * inv_old - target) * scale;
        }
        c = solve(&a, &rhs)?;
    }
    let mut cost = 0.0;
    for &(x, f) in grid {
        let e = basis.value(&c, x) - f;
        cost += e * e;
    }
    cost.is_finite().then_some((cost, c))
}

/// Least squares by SVD on columns scaled to unit norm.
fn solve(a: &DMatrix<f64>, b: &DVector<f64>) -> Option<DVector<f64>> {
    let mut scaled = a.clone();
    let mut norms = Vec::with_capacity(a.ncols());
    for mut col in scaled.column_iter_mut() {
        let norm = col.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        col /= norm;
        norms.push(norm);
    }
    let svd = scaled.svd(true, true);
    let y = svd.solve(b, 1e-13).ok()?;
    let x = DVector::from_iterator(y.len(), y.iter().zip(&norms).map(|(v, n)| v / n));
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::propulsion::TankConfig;

    fn tabulated(fuel_used_kg: Vec<f64>, thrust_per_jet_n: Vec<f64>) -> PropulsionConfig {
        PropulsionConfig {
            tank: TankConfig::fermi(1004.0),
            thruster: ThrusterConfig::Tabulated {
                fuel_used_kg,
                thrust_per_jet_n,
                isp_s: Some(221.11),
                isp_table_s: None,
            },
            jets_firing: 10,
            thrust_scale_factor: 0.928,
            duty_cycle: 1.0,
            g0_m_s2: 9.81,
            convention: ScaleConvention::ScaleBoth,
        }
    }

    /// Thrust linear in the fuel used is exactly GMAT-representable: with
    /// `u = rho V0 (P0 / P - 1)`, `F = a + b u` is `C1 + C6 P^-1`. The fit must
    /// find it to rounding (1e-9 N on 26 N).
    const EXACT_FIT_TOL_N: f64 = 1e-9;

    #[test]
    fn simpson_weights_integrate_a_cubic_exactly() {
        // Composite Simpson is exact for cubics: int_0^2 x^3 dx = 4.
        let h = 2.0 / (BURN_POINTS - 1) as f64;
        let got: f64 = (0..BURN_POINTS)
            .map(|j| simpson_weight(h, j) * (h * j as f64).powi(3))
            .sum();
        assert!((got - 4.0).abs() < 1e-12, "{got}");
    }

    #[test]
    fn thrust_linear_in_fuel_used_is_fitted_exactly() {
        let p = tabulated(vec![0.0, 353.5], vec![26.6, 13.2]);
        let fit = fit_thrust_polynomial(&p, 100.0, &[(0.0, 10.0), (10.0, 40.0)]).unwrap();
        assert!(fit.max_error_n < EXACT_FIT_TOL_N, "{fit:?}");
        assert!(fit.burn_time_rel_error.iter().all(|e| e.abs() < 1e-12));
    }

    /// GMAT (`ChemicalThruster.cpp`): thrust `TSF DC F`, mass flow `DC F / (g0 Isp)`.
    /// apsis scale_both: thrust `TSF DC F`, mass flow `TSF DC F / (g0 Isp)`. With
    /// GMAT `DC' = TSF DC`, `TSF' = 1` the two are the same expressions, so thrust and
    /// mass flow must agree to rounding.
    #[test]
    fn scale_both_maps_to_gmat_duty_cycle() {
        let mut p = tabulated(vec![0.0, 353.5], vec![26.6, 13.2]);
        p.thruster = ThrusterConfig::constant(26.4, 221.11);
        let g = gmat_propulsion(&p, None).unwrap();
        assert_eq!(g.convention, ScaleConvention::Gmat);
        assert_eq!((g.duty_cycle, g.thrust_scale_factor), (0.928, 1.0));
        let (a, b) = (
            PropulsionSystem::new(&p).unwrap(),
            PropulsionSystem::new(&g).unwrap(),
        );
        for fuel in [353.5, 300.0, 10.0] {
            let (x, y) = (a.performance(fuel).unwrap(), b.performance(fuel).unwrap());
            assert!((x.thrust_n - y.thrust_n).abs() < 1e-12 * x.thrust_n);
            assert!((x.mass_flow_kg_s - y.mass_flow_kg_s).abs() < 1e-12 * x.mass_flow_kg_s);
        }
    }

    #[test]
    fn fits_gmat_cannot_use_are_refused() {
        let mut p = tabulated(vec![0.0, 353.5], vec![26.6, 13.2]);
        p.tank.pressure_model = PressureModel::PressureRegulated;
        let e = fit_thrust_polynomial(&p, 50.0, &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("blow-down"), "{e}");
        let p = tabulated(vec![0.0, 353.5], vec![26.6, 13.2]);
        let e = fit_thrust_polynomial(&p, 400.0, &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("fuel_used_max_kg"), "{e}");
        let e = fit_thrust_polynomial(&p, 50.0, &[(10.0, 5.0)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("burns_fuel_used_kg[0]"), "{e}");
        let e = gmat_propulsion(&p, None).unwrap_err().to_string();
        assert!(e.contains("fitted"), "{e}");
    }
}
