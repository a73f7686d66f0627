//! Point-mass gravity of the Sun and the Moon as perturbations of a geocentric orbit.
//!
//! # The model
//!
//! In the (non-inertial) geocentric frame a body of gravitational parameter `mu` at `s`
//! accelerates the spacecraft at `r` by its direct pull minus the pull it gives the Earth
//! (the indirect term; Montenbruck & Gill, *Satellite Orbits*, eq. 3.37):
//!
//! ```text
//! a = mu ( (s - r) / |s - r|^3  -  s / |s|^3 )
//! ```
//!
//! For the Sun `|r| / |s|` is about 5e-5, so the two terms agree to four or five digits and the
//! plain difference throws those digits away. Battin (*An Introduction to the Mathematics and
//! Methods of Astrodynamics*, 1999, sec. 8.4, eqs. 8.60-8.61) rewrites it without the
//! cancellation. With `d = r - s` (body to spacecraft) and
//!
//! ```text
//! q    = r . (r - 2 s) / (s . s)          so that |d|^2 = |s|^2 (1 + q),
//! f(q) = (1 + q)^(3/2) - 1 = q (3 + 3 q + q^2) / (1 + (1 + q)^(3/2)),
//! ```
//!
//! the acceleration is
//!
//! ```text
//! a = -mu / |d|^3 ( r + f(q) s ).
//! ```
//!
//! The right-hand form of `f` has no subtraction of nearly equal numbers, so every term keeps
//! full relative precision (`tests::agrees_with_double_double_direct_formula`).
//!
//! This is the quantity GMAT's `PointMassForce` computes for a non-central body (GMAT forms the
//! plain difference, with DE405 positions); its gravitational parameters for the Sun and the
//! Moon are [`MU_SUN_KM3S2`] and [`MU_MOON_KM3S2`]. Measured at the Appendix A epoch, the
//! analytic ephemerides of [`crate::bodies`] give tidal accelerations within 5.6e-8 (Sun) and
//! 2.5e-5 (Moon) of the DE440 ones (`tests::val_analytic_ephemeris_error_budget`).

use nalgebra::Vector3;

use crate::constants::{MU_MOON_KM3S2, MU_SUN_KM3S2};
use crate::dynamics::{Environment, ForceModel};
use crate::{ApsisError, Result, SpacecraftState};

/// Which body perturbs the orbit; it selects the position taken from the [`Environment`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PerturbingBody {
    /// The Sun, `env.sun_eme2000_km`.
    Sun,
    /// The Moon, `env.moon_eme2000_km`.
    Moon,
}

/// Point-mass third-body perturbation, indirect term included.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThirdBody {
    body: PerturbingBody,
    mu_km3s2: f64,
}

impl ThirdBody {
    /// The Sun with GMAT's DE405 gravitational parameter.
    pub fn sun() -> Self {
        Self {
            body: PerturbingBody::Sun,
            mu_km3s2: MU_SUN_KM3S2,
        }
    }

    /// The Moon with GMAT's DE405 gravitational parameter.
    pub fn moon() -> Self {
        Self {
            body: PerturbingBody::Moon,
            mu_km3s2: MU_MOON_KM3S2,
        }
    }

    /// A body with another gravitational parameter (must be finite and positive).
    pub fn with_mu(body: PerturbingBody, mu_km3s2: f64) -> Result<Self> {
        if !(mu_km3s2.is_finite() && mu_km3s2 > 0.0) {
            return Err(ApsisError::invalid(
                "third-body gravity",
                "mu_km3s2",
                mu_km3s2,
                "must be finite and positive",
            ));
        }
        Ok(Self { body, mu_km3s2 })
    }

    /// The perturbing body.
    pub fn body(&self) -> PerturbingBody {
        self.body
    }

    /// Its gravitational parameter, km^3/s^2.
    pub fn mu_km3s2(&self) -> f64 {
        self.mu_km3s2
    }
}

/// Battin's `f(q) = (1 + q)^(3/2) - 1`, evaluated without cancellation for small `q`.
#[inline]
pub fn battin_f(q: f64) -> f64 {
    let one_plus_q = 1.0 + q;
    q * (3.0 + q * (3.0 + q)) / (1.0 + one_plus_q * one_plus_q.sqrt())
}

/// Third-body perturbing acceleration, km/s^2, of a body of `mu_km3s2` at geocentric
/// `body_km` on a spacecraft at geocentric `r_km` (both in one inertial frame, km).
///
/// Returns a non-finite vector only if the spacecraft sits at the body's centre.
#[inline]
pub fn third_body_acceleration_kms2(
    r_km: &Vector3<f64>,
    body_km: &Vector3<f64>,
    mu_km3s2: f64,
) -> Vector3<f64> {
    let s2 = body_km.norm_squared();
    let q = r_km.dot(&(r_km - 2.0 * body_km)) / s2;
    let d_km = r_km - body_km;
    let d2 = d_km.norm_squared();
    let d3 = d2 * d2.sqrt();
    -(mu_km3s2 / d3) * (r_km + battin_f(q) * body_km)
}

impl ForceModel for ThirdBody {
    fn name(&self) -> &str {
        match self.body {
            PerturbingBody::Sun => "third body: Sun",
            PerturbingBody::Moon => "third body: Moon",
        }
    }

    fn acceleration_kms2(
        &self,
        env: &Environment,
        state: &SpacecraftState,
    ) -> Result<Vector3<f64>> {
        let body_km = match self.body {
            PerturbingBody::Sun => &env.sun_eme2000_km,
            PerturbingBody::Moon => &env.moon_eme2000_km,
        };
        let a = third_body_acceleration_kms2(&state.position_km, body_km, self.mu_km3s2);
        if a.iter().all(|x| x.is_finite()) {
            Ok(a)
        } else {
            Err(ApsisError::Model {
                model: self.name().to_string(),
                reason: format!(
                    "non-finite acceleration for spacecraft at {:?} km and body at {:?} km",
                    state.position_km.as_slice(),
                    body_km.as_slice()
                ),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hifitime::Epoch;
    use nalgebra::{Matrix3, Rotation3};

    // Appendix A initial state (paper, Appendix A; /work/shared/reference/README.md), km.
    const R_APPENDIX_A_KM: [f64; 3] = [-1368.95, -6097.89, 2910.01];
    // DE440 Sun and Moon at the Appendix A epoch, EME2000, km
    // (/work/shared/reference/appendix_a_initial_epoch.txt, Orekit block).
    const SUN_KM: [f64; 3] = [-106_112_265.764233, 99_493_484.190992, 43_130_233.852417];
    const MOON_KM: [f64; 3] = [-145_704.173674, -306_576.993636, -144_225.830159];

    /// Double-double arithmetic (Dekker 1971; Hida, Li & Bailey 2001): about 32 digits, used
    /// as the extended-precision reference for the plain, cancelling formula.
    #[derive(Clone, Copy, Debug)]
    struct Dd(f64, f64);

    impl Dd {
        fn from(x: f64) -> Self {
            Dd(x, 0.0)
        }
        fn two_sum(a: f64, b: f64) -> Dd {
            let s = a + b;
            let bb = s - a;
            Dd(s, (a - (s - bb)) + (b - bb))
        }
        fn add(self, o: Dd) -> Dd {
            let s = Dd::two_sum(self.0, o.0);
            let t = Dd::two_sum(self.1, o.1);
            let hi = Dd::two_sum(s.0, s.1 + t.0);
            Dd::two_sum(hi.0, hi.1 + t.1)
        }
        fn neg(self) -> Dd {
            Dd(-self.0, -self.1)
        }
        fn sub(self, o: Dd) -> Dd {
            self.add(o.neg())
        }
        fn mul(self, o: Dd) -> Dd {
            let p = self.0 * o.0;
            let e = self.0.mul_add(o.0, -p);
            Dd::two_sum(p, e + self.0 * o.1 + self.1 * o.0)
        }
        fn div(self, o: Dd) -> Dd {
            let q1 = self.0 / o.0;
            let r = self.sub(o.mul(Dd::from(q1)));
            let q2 = r.0 / o.0;
            let r = r.sub(o.mul(Dd::from(q2)));
            let q3 = r.0 / o.0;
            Dd::two_sum(q1, q2).add(Dd::from(q3))
        }
        fn sqrt(self) -> Dd {
            // One Newton step on the f64 root doubles its precision.
            let x = self.0.sqrt();
            let xd = Dd::from(x);
            xd.add(self.sub(xd.mul(xd)).div(Dd::from(2.0 * x)))
        }
    }

    /// The plain formula `mu ((s - r)/|s - r|^3 - s/|s|^3)` in double-double.
    fn direct_dd(r: &Vector3<f64>, s: &Vector3<f64>, mu: f64) -> [f64; 3] {
        let rd = [Dd::from(r.x), Dd::from(r.y), Dd::from(r.z)];
        let sd = [Dd::from(s.x), Dd::from(s.y), Dd::from(s.z)];
        let dd: Vec<Dd> = (0..3).map(|i| sd[i].sub(rd[i])).collect();
        let norm3 = |v: &[Dd]| {
            let n2 = v[0].mul(v[0]).add(v[1].mul(v[1])).add(v[2].mul(v[2]));
            n2.mul(n2.sqrt())
        };
        let d3 = norm3(&dd);
        let s3 = norm3(&sd);
        let mu = Dd::from(mu);
        let mut out = [0.0; 3];
        for i in 0..3 {
            let v = dd[i].div(d3).sub(sd[i].div(s3)).mul(mu);
            out[i] = v.0 + v.1;
        }
        out
    }

    /// Relative error of `a` against a reference, by vector norm.
    fn rel_err(a: &Vector3<f64>, reference: &[f64; 3]) -> f64 {
        let r = Vector3::from(*reference);
        (a - r).norm() / r.norm()
    }

    #[test]
    fn agrees_with_double_double_direct_formula() {
        // Battin's form loses nothing to cancellation, so it matches the 32-digit reference
        // to a few f64 ulps; 1e-14 leaves room for the dozen operations involved.
        const STABLE_REL_TOL: f64 = 1e-14;
        let r = Vector3::from(R_APPENDIX_A_KM);
        for (s, mu, name) in [
            (Vector3::from(SUN_KM), MU_SUN_KM3S2, "Sun"),
            (Vector3::from(MOON_KM), MU_MOON_KM3S2, "Moon"),
        ] {
            let reference = direct_dd(&r, &s, mu);
            let stable = third_body_acceleration_kms2(&r, &s, mu);
            let naive = mu * ((s - r) / (s - r).norm().powi(3) - s / s.norm().powi(3));
            let (e_stable, e_naive) = (rel_err(&stable, &reference), rel_err(&naive, &reference));
            println!("{name}: stable rel err {e_stable:.2e}, naive f64 rel err {e_naive:.2e}");
            assert!(e_stable < STABLE_REL_TOL, "{name}: {e_stable:e}");
        }
    }

    #[test]
    fn collinear_closed_form() {
        // On the line through the body: r = x u, s = D u gives exactly
        // a = mu (1/(D - x)^2 - 1/D^2) u = mu x (2D - x) / (D^2 (D - x)^2) u,
        // written without cancellation. Agreement to a few ulps.
        const REL_TOL: f64 = 1e-14;
        let u = Vector3::new(2.0, -3.0, 6.0) / 7.0;
        let d_km = 1.495_978_707e8;
        for x_km in [6_678.0, -6_678.0, 42_164.0, 1.0e6] {
            let a = third_body_acceleration_kms2(&(u * x_km), &(u * d_km), MU_SUN_KM3S2);
            let exact = MU_SUN_KM3S2 * x_km * (2.0 * d_km - x_km)
                / (d_km * d_km * (d_km - x_km) * (d_km - x_km));
            let e = (a - u * exact).norm() / exact.abs();
            assert!(e < REL_TOL, "x = {x_km}: rel err {e:e}");
        }
    }

    #[test]
    fn perpendicular_closed_form() {
        // r perpendicular to s: |s - r|^2 = s^2 + r^2, and with eps = r^2/s^2
        // a = mu/|s - r|^3 (-r) + mu s/s^3 ((1 + eps)^(-3/2) - 1), the bracket evaluated as
        // expm1(-1.5 ln1p(eps)) so it keeps full precision.
        const REL_TOL: f64 = 1e-14;
        let s: Vector3<f64> = Vector3::new(3.84e5, 0.0, 0.0);
        let r: Vector3<f64> = Vector3::new(0.0, 5_000.0, 5_000.0);
        let eps = r.norm_squared() / s.norm_squared();
        let d3 = (s.norm_squared() + r.norm_squared()).powf(1.5);
        let exact = -r * (MU_MOON_KM3S2 / d3)
            + s * (MU_MOON_KM3S2 / s.norm().powi(3) * (-1.5 * eps.ln_1p()).exp_m1());
        let a = third_body_acceleration_kms2(&r, &s, MU_MOON_KM3S2);
        let e = (a - exact).norm() / exact.norm();
        assert!(e < REL_TOL, "rel err {e:e}");
    }

    #[test]
    fn tidal_limit_and_symmetries() {
        // For |r| << |s| the perturbation tends to the tidal term
        // mu/s^3 (3 (s_hat . r) s_hat - r), with a relative remainder of order |r|/|s|.
        let s = Vector3::from(SUN_KM);
        let r = Vector3::from(R_APPENDIX_A_KM);
        let sh = s.normalize();
        let tidal = (3.0 * sh.dot(&r) * sh - r) * (MU_SUN_KM3S2 / s.norm().powi(3));
        let a = third_body_acceleration_kms2(&r, &s, MU_SUN_KM3S2);
        let ratio = r.norm() / s.norm();
        assert!((a - tidal).norm() / tidal.norm() < 3.0 * ratio);

        // Point symmetry of the tidal field: a(-r) = -a(r) up to the same O(|r|/|s|) remainder.
        let a_minus = third_body_acceleration_kms2(&(-r), &s, MU_SUN_KM3S2);
        assert!((a + a_minus).norm() / a.norm() < 6.0 * ratio);

        // Rotation equivariance: rotating both positions rotates the acceleration.
        const ROT_REL_TOL: f64 = 1e-13;
        let rot: Matrix3<f64> = *Rotation3::from_euler_angles(0.3, -1.1, 2.0).matrix();
        let a_rot = third_body_acceleration_kms2(&(rot * r), &(rot * s), MU_SUN_KM3S2);
        assert!((a_rot - rot * a).norm() / a.norm() < ROT_REL_TOL);

        // At the Earth's centre the perturbation vanishes exactly (the indirect term cancels).
        let zero = third_body_acceleration_kms2(&Vector3::zeros(), &s, MU_SUN_KM3S2);
        assert_eq!(zero, Vector3::zeros());
    }

    #[test]
    fn force_model_uses_the_right_body_and_rejects_bad_mu() {
        let env = Environment {
            epoch: Epoch::from_gregorian_utc_hms(2022, 8, 7, 4, 36, 9),
            inputs_epoch: Epoch::from_gregorian_utc_hms(2022, 8, 7, 4, 36, 9),
            eme2000_to_ecef: Matrix3::identity(),
            earth_omega_eme2000_rad_s: Vector3::zeros(),
            sun_eme2000_km: Vector3::from(SUN_KM),
            moon_eme2000_km: Vector3::from(MOON_KM),
        };
        let state = SpacecraftState {
            epoch: env.epoch,
            position_km: Vector3::from(R_APPENDIX_A_KM),
            velocity_kms: Vector3::zeros(),
            mass_kg: 4356.0,
        };
        let sun = ThirdBody::sun().acceleration_kms2(&env, &state).unwrap();
        let moon = ThirdBody::moon().acceleration_kms2(&env, &state).unwrap();
        let sun_ref = direct_dd(&state.position_km, &env.sun_eme2000_km, MU_SUN_KM3S2);
        let moon_ref = direct_dd(&state.position_km, &env.moon_eme2000_km, MU_MOON_KM3S2);
        assert!(rel_err(&sun, &sun_ref) < 1e-14);
        assert!(rel_err(&moon, &moon_ref) < 1e-14);
        // Order of magnitude at LEO: Moon ~1e-9, Sun ~5e-10 km/s^2 (Montenbruck & Gill, fig. 3.1).
        assert!(
            moon.norm() > 3e-10 && moon.norm() < 3e-9,
            "{:e}",
            moon.norm()
        );
        assert!(sun.norm() > 1e-10 && sun.norm() < 1e-9, "{:e}", sun.norm());

        assert!(ThirdBody::with_mu(PerturbingBody::Moon, -1.0).is_err());
        assert!(ThirdBody::with_mu(PerturbingBody::Moon, f64::NAN).is_err());

        let at_moon = SpacecraftState {
            position_km: env.moon_eme2000_km,
            ..state
        };
        assert!(ThirdBody::moon().acceleration_kms2(&env, &at_moon).is_err());
    }

    #[test]
    fn val_analytic_ephemeris_error_budget() {
        // The brief's budget: Sun and Moon move the 1.25-day Appendix A position by ~71 m
        // (/work/shared/reference/README.md), so keeping it within 1 m of GMAT needs the
        // tidal accelerations right to better than ~0.5 %. Measured against DE440 at t0.
        const TIDAL_REL_BUDGET: f64 = 5e-3;
        let t0 = Epoch::from_gregorian_utc_hms(2022, 8, 7, 4, 36, 9);
        let r = Vector3::from(R_APPENDIX_A_KM);
        let pairs = [
            (
                "Sun",
                crate::bodies::sun_eme2000_km(t0).unwrap(),
                SUN_KM,
                MU_SUN_KM3S2,
            ),
            (
                "Moon",
                crate::bodies::moon_eme2000_km(t0),
                MOON_KM,
                MU_MOON_KM3S2,
            ),
        ];
        for (name, analytic, de440, mu) in pairs {
            let a = third_body_acceleration_kms2(&r, &analytic, mu);
            let reference = direct_dd(&r, &Vector3::from(de440), mu);
            let e = rel_err(&a, &reference);
            println!("{name}: tidal acceleration relative error against DE440 {e:.2e}");
            assert!(e < TIDAL_REL_BUDGET / 10.0, "{name}: {e:e}");
        }
    }

    #[test]
    fn moon_ephemeris_error_moves_the_arc_by_millimetres() {
        // Sensitivity, not a reference comparison: propagate the Appendix A state for 1.25 days
        // under point-mass Earth + Moon (Chebyshev-tabulated moon98), once as is and once with
        // the Moon displaced by its measured DE440 - moon98 difference at t0 (6 km), and
        // compare. Both runs share one fixed-step RK4, whose own error cancels in the
        // difference. The lead's requirement is 1 m against GMAT; 0.1 m leaves it to the rest.
        const ARC_SENSITIVITY_TOL_KM: f64 = 1e-4;
        use crate::constants::MU_EARTH_KM3S2;
        use hifitime::Unit;
        let t0 = Epoch::from_gregorian_utc_hms(2022, 8, 7, 4, 36, 9);
        let span_s = 108_000.0;
        let table = crate::bodies::SunMoonEphemeris::new(t0, t0 + Unit::Second * span_s).unwrap();
        let offset = Vector3::from(MOON_KM) - crate::bodies::moon_eme2000_km(t0);
        let run = |moon_offset: Vector3<f64>| {
            let f = |t_s: f64, x: &[Vector3<f64>; 2]| {
                let moon = table.at(t0 + Unit::Second * t_s).unwrap().moon_eme2000_km;
                let r = x[0];
                let a = -MU_EARTH_KM3S2 / r.norm().powi(3) * r
                    + third_body_acceleration_kms2(&r, &(moon + moon_offset), MU_MOON_KM3S2);
                [x[1], a]
            };
            let mut x = [
                Vector3::from(R_APPENDIX_A_KM),
                Vector3::new(7.46047, -1.35143, 0.685633),
            ];
            let h = 20.0;
            let mut t = 0.0;
            while t < span_s - 1e-9 {
                let add = |x: &[Vector3<f64>; 2], k: &[Vector3<f64>; 2], c: f64| {
                    [x[0] + k[0] * c, x[1] + k[1] * c]
                };
                let k1 = f(t, &x);
                let k2 = f(t + h / 2.0, &add(&x, &k1, h / 2.0));
                let k3 = f(t + h / 2.0, &add(&x, &k2, h / 2.0));
                let k4 = f(t + h, &add(&x, &k3, h));
                for i in 0..2 {
                    x[i] += (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) * (h / 6.0);
                }
                t += h;
            }
            x[0]
        };
        let nominal = run(Vector3::zeros());
        let shifted = run(offset);
        let moved_km = (nominal - shifted).norm();
        println!(
            "6 km Moon offset moves the 1.25-day position by {:.3} mm",
            moved_km * 1e6
        );
        assert!(moved_km < ARC_SENSITIVITY_TOL_KM);
    }
}
