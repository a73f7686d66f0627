//! Variational equations: the state transition matrix of a coast or a burn, integrated
//! beside the trajectory (issue 23, item 5).
//!
//! ## The equations
//! For the state `y = (r, v, m)` (EME2000 km, km/s; kg) with
//!
//! ```text
//! r' = v
//! v' = g(r) + s (F(m) / m) v / |v|          (s = 1 while burning, 0 on a coast)
//! m' = - s q(m)                             (q = mass flow, F = thrust, both of the fuel left)
//! ```
//!
//! the transition matrix `Phi(t, t0) = dy(t) / dy(t0)` obeys `Phi' = A Phi`, `Phi(t0) = I`,
//! with `A = df/dy` (Battin 1999, §9.7; Montenbruck & Gill 2000, §7.1). The blocks of `A`:
//!
//! - `dv'/dr = G`, the gravity gradient, analytic for the point mass and the zonal `J2`
//!   term (the potential `U = mu/r (1 - J2 (Re/r)^2 P2(sin phi))`, [`gravity_and_gradient`]);
//! - `dv'/dv = s (F/m) (I - u u^T) / |v|` (the thrust follows the velocity, `u = v/|v|`,
//!   VNB `+-V`: every burn type of the paper);
//! - `dv'/dm = s u (F'(m)/m - F/m^2)` and `dm'/dm = -s q'(m)`: the blow-down law. `F` and
//!   `q` are functions of the fuel left through the tank pressure and the thrust curve;
//!   their slopes are central differences of that closed-form law over 1 g of fuel (exact
//!   for the piecewise-linear tabulated curve away from its knots, and the law has no
//!   noise: it is not a propagation).
//!
//! A burn's ignition and cut-off epochs enter through the jump conditions (Bryson & Ho
//! 1975, §3.5): moving the ignition by `dt` changes the state at a later fixed epoch by
//! `Phi(t, t_ign) (f_coast - f_burn)(t_ign) dt`, moving the cut-off by
//! `Phi(t, t_cut) (f_burn - f_coast)(t_cut) dt` ([`Segment::thrust_rate`]).
//!
//! ## The full field: a truncated gradient
//! The campaign is flown in the 70x70 field with drag, Sun, Moon and solar pressure; the
//! gradient used here keeps the point mass and `J2` only (the choice the issue allows,
//! "a truncated-degree gradient, with the error stated"), about the pole of date. The
//! terms left out are `1e-6` of the central term (the rest of the field), `1e-7` (Sun and
//! Moon tides) and less (drag, pressure), against `1e-3` for `J2`. The reference
//! trajectory is re-started from the full-model state at every node the caller has (each
//! burn's start and cut-off), so it drifts only over one segment. What the truncation
//! costs in the campaign Jacobian is measured against central differences of the full
//! model in `tests/optimize_linearity.rs` and quoted in `optimize::jacobian`.
//!
//! ## Integration
//! Classical fourth-order Runge-Kutta on `(y, Phi)` with a fixed step (at most
//! [`MAX_STEP_S`]; the segment split into equal steps). At 10 s the step is `n h = 0.011`
//! rad of a low orbit, and the global error of RK4 over a few orbits is about
//! `(n h)^4 n t ~ 1e-9` of the state, far below the truncation of the field.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use std::sync::Arc;

use crate::propulsion::burn::ThrustDirection;
use crate::propulsion::thruster::PropulsionSystem;
use crate::{ApsisError, Result};

/// State `(r, v, m)`.
pub type State7 = SVector<f64, 7>;
/// Transition matrix of [`State7`].
pub type Stm7 = SMatrix<f64, 7, 7>;

/// Largest integration step of a coast, s (module docs).
pub const MAX_STEP_S: f64 = 10.0;
/// Largest integration step of a burn, s: the tabulated thrust curve has kinks in the
/// fuel used, which a fixed step integrates to first order in the step.
pub const MAX_BURN_STEP_S: f64 = 1.0;
/// Fuel step of the blow-down slopes, kg (module docs).
const FUEL_STEP_KG: f64 = 1e-3;

/// The gravity of the variational model: point mass and `J2` about `pole`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZonalGravity {
    /// Gravitational parameter, km^3/s^2.
    pub mu_km3s2: f64,
    /// Reference radius, km.
    pub radius_km: f64,
    /// Unnormalised `J2` (0 for the point mass).
    pub j2: f64,
    /// Unit vector of the Earth's rotation axis in EME2000.
    pub pole: Vector3<f64>,
}

/// Acceleration (km/s^2) and its gradient `d a / d r` (1/s^2) of [`ZonalGravity`] at `r`.
///
/// With `z = r . k` (`k` the pole), `k2 = 3/2 J2 mu Re^2`:
/// `a = -mu r / |r|^3 - k2 / |r|^5 [(1 - 5 z^2/|r|^2) r + 2 z k]`.
pub fn gravity_and_gradient(g: &ZonalGravity, r: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let r2 = r.norm_squared();
    let rn = r2.sqrt();
    let r3 = r2 * rn;
    let r5 = r3 * r2;
    let eye = Matrix3::identity();
    // Point mass: a = -mu r / r^3, G = -mu (I - 3 r r^T / r^2) / r^3.
    let mut a = -g.mu_km3s2 * r / r3;
    let mut grad = -g.mu_km3s2 / r3 * (eye - 3.0 * r * r.transpose() / r2);
    if g.j2 != 0.0 {
        let k = &g.pole;
        let z = r.dot(k);
        let k2 = 1.5 * g.j2 * g.mu_km3s2 * g.radius_km * g.radius_km;
        let s = 1.0 - 5.0 * z * z / r2;
        // a_J2 = -k2 r^-5 (s r + 2 z k); the derivative term by term:
        //   d(r^-5)/dr = -5 r^-7 r^T,  ds/dr = -10 z k^T / r^2 + 10 z^2 r^T / r^4,
        //   dz/dr = k^T.
        let w = s * r + 2.0 * z * k;
        a -= k2 / r5 * w;
        let ds = -10.0 * z / r2 * k.transpose() + 10.0 * z * z / (r2 * r2) * r.transpose();
        let dw = s * eye + r * ds + 2.0 * k * k.transpose();
        grad -= k2 * (dw / r5 - 5.0 / (r5 * r2) * w * r.transpose());
    }
    (a, grad)
}

/// The thrust of a burn along `+-V` with the blow-down law of `system`.
#[derive(Debug, Clone)]
pub struct ThrustLaw {
    /// The propulsion system (tank and thrusters).
    pub system: Arc<PropulsionSystem>,
    /// `+1` along the velocity, `-1` against it.
    pub sign: f64,
    /// Dry mass (fuel = mass - dry mass), kg.
    pub dry_mass_kg: f64,
}

impl ThrustLaw {
    /// The law of a burn in `direction`; only `+-V` of VNB (every burn type of the
    /// paper) has the analytic partials of the module docs.
    pub fn new(
        system: Arc<PropulsionSystem>,
        direction: &ThrustDirection,
        dry_mass_kg: f64,
    ) -> Result<Self> {
        use crate::propulsion::burn::LocalFrame;
        let u = direction.unit();
        let along = direction.frame() == LocalFrame::Vnb && (u.x.abs() - 1.0).abs() < 1e-12;
        if !along {
            return Err(ApsisError::Numerical(format!(
                "variational equations: thrust direction {:?} {:?} is not +-V of VNB",
                direction.frame(),
                u
            )));
        }
        Ok(Self {
            system,
            sign: u.x.signum(),
            dry_mass_kg,
        })
    }

    /// Thrust (N) and mass flow (kg/s) with `mass_kg` on board.
    fn law(&self, mass_kg: f64) -> Result<(f64, f64)> {
        let p = self.system.performance(mass_kg - self.dry_mass_kg)?;
        Ok((p.thrust_n, p.mass_flow_kg_s))
    }

    /// `(dF/dm, dq/dm)` at `mass_kg`, where the law is `at`: central differences, or
    /// one-sided at a full or an empty tank (module docs).
    fn slopes(&self, mass_kg: f64, at: (f64, f64)) -> Result<(f64, f64)> {
        let h = FUEL_STEP_KG;
        let slope =
            |a: (f64, f64), b: (f64, f64), span: f64| ((b.0 - a.0) / span, (b.1 - a.1) / span);
        match (self.law(mass_kg - h), self.law(mass_kg + h)) {
            (Ok(lo), Ok(hi)) => Ok(slope(lo, hi, 2.0 * h)),
            (Ok(lo), Err(_)) => Ok(slope(lo, at, h)),
            (Err(_), Ok(hi)) => Ok(slope(at, hi, h)),
            (Err(e), Err(_)) => Err(e),
        }
    }

    /// `f_burn - f_coast` at `y` (the thrust's share of the derivative): the jump of the
    /// derivative at ignition (with a minus sign) and cut-off.
    pub fn rate(&self, y: &State7) -> Result<State7> {
        let v = Vector3::new(y[3], y[4], y[5]);
        let (f_n, q) = self.law(y[6])?;
        // N/kg to km/s^2: 1e-3.
        let a = self.sign * 1e-3 * f_n / y[6] * v / v.norm();
        Ok(State7::from_column_slice(&[
            0.0, 0.0, 0.0, a.x, a.y, a.z, -q,
        ]))
    }
}

/// The right-hand side `f(y)` and `A = df/dy`.
fn rhs(g: &ZonalGravity, thrust: Option<&ThrustLaw>, y: &State7) -> Result<(State7, Stm7)> {
    let r = Vector3::new(y[0], y[1], y[2]);
    let v = Vector3::new(y[3], y[4], y[5]);
    let (acc, grad) = gravity_and_gradient(g, &r);
    let mut f = State7::zeros();
    let mut a = Stm7::zeros();
    for i in 0..3 {
        f[i] = v[i];
        a[(i, 3 + i)] = 1.0;
        f[3 + i] = acc[i];
        for j in 0..3 {
            a[(3 + i, j)] = grad[(i, j)];
        }
    }
    if let Some(t) = thrust {
        let m = y[6];
        let (f_n, q) = t.law(m)?;
        let (df, dq) = t.slopes(m, (f_n, q))?;
        let vn = v.norm();
        let u = v / vn;
        // N/kg to km/s^2: 1e-3.
        let acc_t = t.sign * 1e-3 * f_n / m;
        let dv = acc_t * (Matrix3::identity() - u * u.transpose()) / vn;
        let dm = t.sign * 1e-3 * (df / m - f_n / (m * m)) * u;
        for i in 0..3 {
            f[3 + i] += acc_t * u[i];
            for j in 0..3 {
                a[(3 + i, 3 + j)] += dv[(i, j)];
            }
            a[(3 + i, 6)] = dm[i];
        }
        f[6] = -q;
        a[(6, 6)] = -dq;
    }
    Ok((f, a))
}

/// A state and its transition matrix from the start of a [`Segment`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time from the segment start, s.
    pub t_s: f64,
    /// Reference state.
    pub state: State7,
    /// `Phi(t, t0)`.
    pub stm: Stm7,
}

/// One arc (a coast, or a burn) of the variational model.
#[derive(Debug, Clone)]
pub struct Segment {
    /// Gravity.
    pub gravity: ZonalGravity,
    /// Thrust on the arc (`None`: a coast).
    pub thrust: Option<ThrustLaw>,
}

impl Segment {
    /// A coast.
    pub fn coast(gravity: ZonalGravity) -> Self {
        Self {
            gravity,
            thrust: None,
        }
    }

    /// `f_burn - f_coast` at `y` (zero on a coast).
    pub fn thrust_rate(&self, y: &State7) -> Result<State7> {
        match &self.thrust {
            Some(t) => t.rate(y),
            None => Ok(State7::zeros()),
        }
    }

    /// The derivative `f(y)` on this arc.
    pub fn derivative(&self, y: &State7) -> Result<State7> {
        Ok(rhs(&self.gravity, self.thrust.as_ref(), y)?.0)
    }

    /// Integrates `(y, Phi)` from `y0` over `duration_s` and returns the samples at the
    /// times `at_s` (sorted, within `[0, duration_s]`) and the end as the last element.
    pub fn propagate(&self, y0: &State7, duration_s: f64, at_s: &[f64]) -> Result<Vec<Sample>> {
        if !(duration_s.is_finite() && duration_s >= 0.0) {
            return Err(ApsisError::Numerical(format!(
                "variational equations: duration {duration_s} s"
            )));
        }
        let mut out = Vec::with_capacity(at_s.len() + 1);
        let mut y = *y0;
        let mut phi = Stm7::identity();
        let mut t = 0.0;
        let mut stops: Vec<f64> = at_s
            .iter()
            .copied()
            .filter(|&s| s >= 0.0 && s <= duration_s)
            .collect();
        stops.push(duration_s);
        for stop in stops {
            let gap = stop - t;
            if gap > 0.0 {
                let max_step = if self.thrust.is_some() {
                    MAX_BURN_STEP_S
                } else {
                    MAX_STEP_S
                };
                let n = (gap / max_step).ceil().max(1.0) as usize;
                let h = gap / n as f64;
                for _ in 0..n {
                    (y, phi) = self.rk4(&y, &phi, h)?;
                }
                t = stop;
            }
            out.push(Sample {
                t_s: stop,
                state: y,
                stm: phi,
            });
        }
        // The mass obeys the scalar autonomous m' = -q(m), whose transition is exactly
        // q(m(t)) / q(m(t0)) (differentiate the flow along itself); that replaces the
        // integrated entry, which the kinks of a tabulated curve spoil (first order in the
        // step at a knot).
        if let Some(th) = &self.thrust {
            let q0 = th.law(y0[6])?.1;
            if q0 > 0.0 {
                for s in &mut out {
                    s.stm[(6, 6)] = th.law(s.state[6])?.1 / q0;
                }
            }
        }
        Ok(out)
    }

    /// One RK4 step of `(y, Phi)`.
    fn rk4(&self, y: &State7, phi: &Stm7, h: f64) -> Result<(State7, Stm7)> {
        let th = self.thrust.as_ref();
        let (k1, a1) = rhs(&self.gravity, th, y)?;
        let y2 = y + 0.5 * h * k1;
        let p1 = a1 * phi;
        let (k2, a2) = rhs(&self.gravity, th, &y2)?;
        let p2 = a2 * (phi + 0.5 * h * p1);
        let y3 = y + 0.5 * h * k2;
        let (k3, a3) = rhs(&self.gravity, th, &y3)?;
        let p3 = a3 * (phi + 0.5 * h * p2);
        let y4 = y + h * k3;
        let (k4, a4) = rhs(&self.gravity, th, &y4)?;
        let p4 = a4 * (phi + h * p3);
        Ok((
            y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4),
            phi + h / 6.0 * (p1 + 2.0 * p2 + 2.0 * p3 + p4),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};

    fn earth_j2() -> ZonalGravity {
        // A pole tilted off EME2000 z, so every term of the gradient is exercised.
        ZonalGravity {
            mu_km3s2: MU_EARTH_KM3S2,
            radius_km: R_EARTH_KM,
            j2: crate::elements::mean::J2_EARTH_GMAT,
            pole: Vector3::new(0.1, -0.2, 1.0).normalize(),
        }
    }

    /// The analytic gradient against central differences of the acceleration (a second
    /// code path). Step 1 m: truncation `h^2 a''' / 6 ~ 1e-6 h^2 / r^2` relative, rounding
    /// `eps |a| / h ~ 1e-12`; both far below the 5e-9 asked (measured 4e-10).
    #[test]
    fn gravity_gradient_matches_differences_of_the_acceleration() {
        let g = earth_j2();
        let r = Vector3::new(4500.0, -3800.0, 3100.0);
        let (_, grad) = gravity_and_gradient(&g, &r);
        let h = 1e-3;
        let mut worst = 0.0_f64;
        for j in 0..3 {
            let mut e = Vector3::zeros();
            e[j] = h;
            let fd = (gravity_and_gradient(&g, &(r + e)).0 - gravity_and_gradient(&g, &(r - e)).0)
                / (2.0 * h);
            for i in 0..3 {
                let err = (fd[i] - grad[(i, j)]).abs() / grad.abs().max();
                worst = worst.max(err);
            }
        }
        eprintln!("gradient: largest relative difference {worst:.2e}");
        // Measured 4e-10.
        assert!(worst < 5e-9, "{worst:e}");
        // And the J2 acceleration itself against the textbook form about z.
        let gz = ZonalGravity {
            pole: Vector3::z(),
            ..g
        };
        let (a, _) = gravity_and_gradient(&gz, &r);
        let rn = r.norm();
        let k = -1.5 * gz.j2 * gz.mu_km3s2 * gz.radius_km.powi(2) / rn.powi(5);
        let q = 5.0 * r.z * r.z / (rn * rn);
        let a_ref = -gz.mu_km3s2 * r / rn.powi(3)
            + k * Vector3::new(r.x * (1.0 - q), r.y * (1.0 - q), r.z * (3.0 - q));
        assert!((a - a_ref).norm() < 1e-15, "{:e}", (a - a_ref).norm());
    }

    /// The Keplerian STM of a circular orbit in closed form: the Clohessy-Wiltshire
    /// solution in the rotating radial/along-track/cross-track frame, rotated to inertial
    /// axes (Vallado 2013, §6.8). The linearised two-body motion about a circular orbit is
    /// exactly CW, so the only error is RK4's, about 1e-9 of the state (module docs); the
    /// bound 1e-8 relative to the largest entry is ten times that.
    #[test]
    fn two_body_stm_is_clohessy_wiltshire() {
        let mu = MU_EARTH_KM3S2;
        let rc: f64 = 6941.0;
        let n = (mu / rc.powi(3)).sqrt();
        let g = ZonalGravity {
            mu_km3s2: mu,
            radius_km: R_EARTH_KM,
            j2: 0.0,
            pole: Vector3::z(),
        };
        let y0 = State7::from_column_slice(&[rc, 0.0, 0.0, 0.0, rc * n, 0.0, 1000.0]);
        let t = 4000.0;
        let seg = Segment::coast(g);
        let end = *seg.propagate(&y0, t, &[]).unwrap().last().unwrap();
        // CW STM in (x radial, y along, z cross), states (rho, rho_dot) in the rotating frame.
        let (s, c) = ((n * t).sin(), (n * t).cos());
        #[rustfmt::skip]
        let cw = SMatrix::<f64, 6, 6>::from_row_slice(&[
            4.0 - 3.0 * c, 0.0, 0.0, s / n, 2.0 * (1.0 - c) / n, 0.0,
            6.0 * (s - n * t), 1.0, 0.0, -2.0 * (1.0 - c) / n, (4.0 * s - 3.0 * n * t) / n, 0.0,
            0.0, 0.0, c, 0.0, 0.0, s / n,
            3.0 * n * s, 0.0, 0.0, c, 2.0 * s, 0.0,
            -6.0 * n * (1.0 - c), 0.0, 0.0, -2.0 * s, 4.0 * c - 3.0, 0.0,
            0.0, 0.0, -n * s, 0.0, 0.0, c,
        ]);
        // Inertial (dr, dv) to rotating (rho, rho_dot): rho = R^T dr,
        // rho_dot = R^T dv - w x rho, with w = n z and R the rotating axes at that time.
        let to_rot = |theta: f64| {
            let (st, ct) = (theta.sin(), theta.cos());
            let rt = Matrix3::new(ct, st, 0.0, -st, ct, 0.0, 0.0, 0.0, 1.0); // R^T
            let wx = Matrix3::new(0.0, -n, 0.0, n, 0.0, 0.0, 0.0, 0.0, 0.0);
            let mut m = SMatrix::<f64, 6, 6>::zeros();
            m.fixed_view_mut::<3, 3>(0, 0).copy_from(&rt);
            m.fixed_view_mut::<3, 3>(3, 3).copy_from(&rt);
            m.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-wx * rt));
            m
        };
        let t0 = to_rot(0.0);
        let t1 = to_rot(n * t);
        let expected = t1.try_inverse().unwrap() * cw * t0;
        let got = end.stm.fixed_view::<6, 6>(0, 0).into_owned();
        let scale = expected.abs().max();
        let err = (got - expected).abs().max() / scale;
        eprintln!("CW: largest relative STM error {err:.2e}");
        assert!(err < 1e-8, "relative error {err:e}");
        // A coast leaves the mass alone: its row and column are those of the identity.
        assert_eq!(end.stm[(6, 6)], 1.0);
        assert!((0..6).all(|i| end.stm[(6, i)] == 0.0 && end.stm[(i, 6)] == 0.0));
    }
}
