//! Classical (osculating) Keplerian elements, Kepler's equation and the closed-form
//! two-body propagation.
//!
//! Equations: D. A. Vallado, *Fundamentals of Astrodynamics and Applications*,
//! 4th ed., 2013: algorithm 9 (`RV2COE`), algorithm 10 (`COE2RV`), algorithm 2
//! (`KepEqtnE`) and the f and g functions of section 2.3 written with the change of
//! eccentric anomaly (R. H. Battin, *An Introduction to the Mathematics and Methods of
//! Astrodynamics*, AIAA 1999, eq. 4.86).
//!
//! # Conventions (same as GMAT's `StateConversionUtil`)
//! - Angles in radians, `raan`, `argp` and `ta` in `[0, 2 pi)`, `inc` in `[0, pi]`.
//! - The frame is the one of the Cartesian state (EME2000 for apsis); the reference
//!   direction of the node is its x axis and the pole its z axis.
//! - **Near-equatorial** (`sin i < EQUATORIAL_TOL`): the node is undefined, `raan = 0`
//!   and the node line is taken along +x, so `argp` is the longitude of periapsis and
//!   the argument of latitude is the true longitude, both measured from +x in the
//!   direction of motion.
//! - **Near-circular** (`e < CIRCULAR_TOL`): periapsis is undefined, `argp = 0` and
//!   `ta` is the argument of latitude (or the true longitude when also equatorial).
//! - Either way `argp + ta` (the argument of latitude, [`KeplerianElements::arg_latitude_rad`])
//!   stays well defined and continuous, and the conversion back to Cartesian is exact.
//! - Hyperbolic orbits have `sma_km < 0` and `ecc > 1`; parabolic and rectilinear
//!   orbits are refused.

use std::f64::consts::{PI, TAU};

use nalgebra::Vector3;

use crate::constants::R_EARTH_KM;
use crate::{ApsisError, Result};

/// Eccentricity below which the orbit is treated as circular (GMAT uses 1e-11 too).
pub const CIRCULAR_TOL: f64 = 1e-11;
/// `sin(inc)` below which the orbit is treated as equatorial.
pub const EQUATORIAL_TOL: f64 = 1e-11;
/// Distance of the eccentricity from 1 below which the orbit counts as parabolic.
pub const PARABOLIC_TOL: f64 = 1e-10;

/// Osculating classical elements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeplerianElements {
    /// Semi-major axis, km (negative for a hyperbola).
    pub sma_km: f64,
    /// Eccentricity.
    pub ecc: f64,
    /// Inclination, rad, `[0, pi]`.
    pub inc_rad: f64,
    /// Right ascension of the ascending node, rad, `[0, 2 pi)`.
    pub raan_rad: f64,
    /// Argument of periapsis, rad, `[0, 2 pi)`.
    pub argp_rad: f64,
    /// True anomaly, rad, `[0, 2 pi)`.
    pub ta_rad: f64,
}

/// Wrap an angle into `[0, 2 pi)`.
pub fn wrap_two_pi(angle_rad: f64) -> f64 {
    let a = angle_rad.rem_euclid(TAU);
    // rem_euclid can return exactly TAU for tiny negative inputs.
    if a >= TAU {
        0.0
    } else {
        a
    }
}

/// Wrap an angle into `[-pi, pi)`.
pub fn wrap_pi(angle_rad: f64) -> f64 {
    wrap_two_pi(angle_rad + PI) - PI
}

fn check_mu(mu_km3s2: f64) -> Result<()> {
    if !(mu_km3s2.is_finite() && mu_km3s2 > 0.0) {
        return Err(ApsisError::invalid(
            "Keplerian elements",
            "mu_km3s2",
            mu_km3s2,
            "must be finite and > 0",
        ));
    }
    Ok(())
}

fn check_vector(context: &str, field: &str, v: &Vector3<f64>) -> Result<()> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(ApsisError::invalid(
            context,
            field,
            format!("{:?}", v.as_slice()),
            "must be finite",
        ))
    }
}

impl KeplerianElements {
    /// Elements of the Cartesian state `(r_km, v_kms)` about a body of parameter `mu`.
    pub fn from_cartesian(
        r_km: &Vector3<f64>,
        v_kms: &Vector3<f64>,
        mu_km3s2: f64,
    ) -> Result<Self> {
        const CTX: &str = "Cartesian to Keplerian";
        check_mu(mu_km3s2)?;
        check_vector(CTX, "position_km", r_km)?;
        check_vector(CTX, "velocity_kms", v_kms)?;
        let r = r_km.norm();
        if r == 0.0 {
            return Err(ApsisError::invalid(CTX, "position_km", 0.0, "zero radius"));
        }
        let v2 = v_kms.norm_squared();
        let h = r_km.cross(v_kms);
        let hn = h.norm();
        if hn <= 1e-12 * r * v2.sqrt() {
            return Err(ApsisError::invalid(
                CTX,
                "angular momentum",
                hn,
                "rectilinear orbit: elements undefined",
            ));
        }
        let rv = r_km.dot(v_kms);
        let e_vec = (r_km * (v2 - mu_km3s2 / r) - v_kms * rv) / mu_km3s2;
        let ecc = e_vec.norm();
        if (ecc - 1.0).abs() < PARABOLIC_TOL {
            return Err(ApsisError::invalid(
                CTX,
                "eccentricity",
                ecc,
                "parabolic orbit: sma undefined",
            ));
        }
        // Vis-viva: a = 1 / (2/r - v^2/mu).
        let sma_km = 1.0 / (2.0 / r - v2 / mu_km3s2);

        let inc_rad = h.x.hypot(h.y).atan2(h.z);
        let h_hat = h / hn;
        let node = Vector3::new(-h.y, h.x, 0.0);
        let node_norm = node.norm();
        let (raan_rad, n_hat) = if node_norm <= EQUATORIAL_TOL * hn {
            (0.0, Vector3::x())
        } else {
            (wrap_two_pi(h.x.atan2(-h.y)), node / node_norm)
        };
        // In-plane unit vector 90 degrees ahead of the node.
        let m_hat = h_hat.cross(&n_hat);
        let u = r_km.dot(&m_hat).atan2(r_km.dot(&n_hat));
        let (argp_rad, ta_rad) = if ecc < CIRCULAR_TOL {
            (0.0, wrap_two_pi(u))
        } else {
            let argp = e_vec.dot(&m_hat).atan2(e_vec.dot(&n_hat));
            let ta = h_hat.dot(&e_vec.cross(r_km)).atan2(e_vec.dot(r_km));
            (wrap_two_pi(argp), wrap_two_pi(ta))
        };
        Ok(Self {
            sma_km,
            ecc,
            inc_rad,
            raan_rad,
            argp_rad,
            ta_rad,
        })
    }

    /// Elements from the mean anomaly instead of the true anomaly.
    pub fn from_mean_anomaly(
        sma_km: f64,
        ecc: f64,
        inc_rad: f64,
        raan_rad: f64,
        argp_rad: f64,
        mean_anomaly_rad: f64,
    ) -> Result<Self> {
        let ta_rad = true_from_mean_anomaly(mean_anomaly_rad, ecc)?;
        let el = Self {
            sma_km,
            ecc,
            inc_rad,
            raan_rad,
            argp_rad,
            ta_rad,
        };
        el.validate()?;
        Ok(el)
    }

    /// Check that the elements describe an orbit (finite, consistent sign of `a`
    /// and `e`, true anomaly inside the asymptotes for a hyperbola).
    pub fn validate(&self) -> Result<()> {
        const CTX: &str = "Keplerian elements";
        let fields = [
            ("sma_km", self.sma_km),
            ("ecc", self.ecc),
            ("inc_rad", self.inc_rad),
            ("raan_rad", self.raan_rad),
            ("argp_rad", self.argp_rad),
            ("ta_rad", self.ta_rad),
        ];
        for (name, v) in fields {
            if !v.is_finite() {
                return Err(ApsisError::invalid(CTX, name, v, "must be finite"));
            }
        }
        if self.ecc < 0.0 || (self.ecc - 1.0).abs() < PARABOLIC_TOL {
            return Err(ApsisError::invalid(
                CTX,
                "ecc",
                self.ecc,
                "must be >= 0 and not 1",
            ));
        }
        if self.sma_km == 0.0 || (self.sma_km > 0.0) != (self.ecc < 1.0) {
            return Err(ApsisError::invalid(
                CTX,
                "sma_km",
                self.sma_km,
                "must be > 0 for an ellipse and < 0 for a hyperbola",
            ));
        }
        if !(0.0..=PI).contains(&self.inc_rad) {
            return Err(ApsisError::invalid(
                CTX,
                "inc_rad",
                self.inc_rad,
                "must be in [0, pi]",
            ));
        }
        if 1.0 + self.ecc * self.ta_rad.cos() <= 0.0 {
            return Err(ApsisError::invalid(
                CTX,
                "ta_rad",
                self.ta_rad,
                "beyond the asymptote of the hyperbola",
            ));
        }
        Ok(())
    }

    /// Cartesian position (km) and velocity (km/s), Vallado algorithm 10.
    pub fn to_cartesian(&self, mu_km3s2: f64) -> Result<(Vector3<f64>, Vector3<f64>)> {
        check_mu(mu_km3s2)?;
        self.validate()?;
        let e = self.ecc;
        let p = self.semi_latus_rectum_km();
        let u = self.argp_rad + self.ta_rad;
        let r = p / (1.0 + e * self.ta_rad.cos());
        let (so, co) = self.raan_rad.sin_cos();
        let (si, ci) = self.inc_rad.sin_cos();
        let (su, cu) = u.sin_cos();
        let (sw, cw) = self.argp_rad.sin_cos();
        let pos = Vector3::new(co * cu - so * su * ci, so * cu + co * su * ci, su * si) * r;
        let k = (mu_km3s2 / p).sqrt();
        let (a, b) = (su + e * sw, cu + e * cw);
        let vel = Vector3::new(-co * a - so * b * ci, -so * a + co * b * ci, b * si) * k;
        Ok((pos, vel))
    }

    /// Semi-latus rectum `p = a (1 - e^2)`, km.
    pub fn semi_latus_rectum_km(&self) -> f64 {
        self.sma_km * (1.0 - self.ecc * self.ecc)
    }

    /// Argument of latitude `argp + ta` (true longitude when equatorial), rad, `[0, 2 pi)`.
    pub fn arg_latitude_rad(&self) -> f64 {
        wrap_two_pi(self.argp_rad + self.ta_rad)
    }

    /// Eccentric anomaly (elliptic) or hyperbolic anomaly `H`, rad.
    pub fn eccentric_anomaly_rad(&self) -> f64 {
        eccentric_from_true_anomaly(self.ta_rad, self.ecc)
    }

    /// Mean anomaly, rad: `E - e sin E` in `[0, 2 pi)` for an ellipse,
    /// `e sinh H - H` for a hyperbola.
    pub fn mean_anomaly_rad(&self) -> f64 {
        mean_from_true_anomaly(self.ta_rad, self.ecc)
    }

    /// Mean motion `sqrt(mu / |a|^3)`, rad/s.
    pub fn mean_motion_rad_s(&self, mu_km3s2: f64) -> f64 {
        (mu_km3s2 / self.sma_km.abs().powi(3)).sqrt()
    }

    /// Orbital period `2 pi sqrt(a^3 / mu)`, s (elliptic orbits only).
    pub fn period_s(&self, mu_km3s2: f64) -> Result<f64> {
        check_mu(mu_km3s2)?;
        if !(self.ecc < 1.0 && self.sma_km > 0.0) {
            return Err(ApsisError::invalid(
                "orbital period",
                "ecc",
                self.ecc,
                "orbit is not elliptic",
            ));
        }
        Ok(TAU / self.mean_motion_rad_s(mu_km3s2))
    }

    /// Periapsis radius `a (1 - e)`, km.
    pub fn periapsis_radius_km(&self) -> f64 {
        self.sma_km * (1.0 - self.ecc)
    }

    /// Apoapsis radius `a (1 + e)`, km (negative, meaningless, for a hyperbola).
    pub fn apoapsis_radius_km(&self) -> f64 {
        self.sma_km * (1.0 + self.ecc)
    }

    /// Perigee altitude above the equatorial radius, `a (1 - e) - R_EARTH_KM`, km.
    pub fn perigee_altitude_km(&self) -> f64 {
        self.periapsis_radius_km() - R_EARTH_KM
    }

    /// Apogee altitude above the equatorial radius, `a (1 + e) - R_EARTH_KM`, km.
    pub fn apogee_altitude_km(&self) -> f64 {
        self.apoapsis_radius_km() - R_EARTH_KM
    }
}

/// Eccentric (or hyperbolic) anomaly from the true anomaly.
pub fn eccentric_from_true_anomaly(ta_rad: f64, ecc: f64) -> f64 {
    if ecc < 1.0 {
        let (s, c) = ta_rad.sin_cos();
        let e_anom = ((1.0 - ecc * ecc).sqrt() * s).atan2(ecc + c);
        // Keep the revolution count of the input.
        ta_rad - wrap_pi(ta_rad - e_anom)
    } else {
        2.0 * (((ecc - 1.0) / (ecc + 1.0)).sqrt() * (0.5 * ta_rad).tan()).atanh()
    }
}

/// Mean anomaly from the true anomaly (in `[0, 2 pi)` for an ellipse).
pub fn mean_from_true_anomaly(ta_rad: f64, ecc: f64) -> f64 {
    let e_anom = eccentric_from_true_anomaly(ta_rad, ecc);
    if ecc < 1.0 {
        wrap_two_pi(e_anom - ecc * e_anom.sin())
    } else {
        ecc * e_anom.sinh() - e_anom
    }
}

/// Most Newton iterations for Kepler's equation; from the starting guesses used
/// here convergence takes under 10 for every `e < 1`.
const KEPLER_MAX_ITERATIONS: usize = 50;

/// Solve Kepler's equation `M = E - e sin E` (ellipse) or `M = e sinh H - H`
/// (hyperbola) by Newton's method (Vallado algorithms 2 and 4).
pub fn solve_kepler(mean_anomaly_rad: f64, ecc: f64) -> Result<f64> {
    if !(mean_anomaly_rad.is_finite() && ecc.is_finite() && ecc >= 0.0) {
        return Err(ApsisError::invalid(
            "Kepler's equation",
            "mean anomaly / eccentricity",
            format!("{mean_anomaly_rad} / {ecc}"),
            "must be finite, ecc >= 0",
        ));
    }
    if (ecc - 1.0).abs() < PARABOLIC_TOL {
        return Err(ApsisError::invalid(
            "Kepler's equation",
            "ecc",
            ecc,
            "parabolic",
        ));
    }
    if ecc < 1.0 {
        let m = wrap_pi(mean_anomaly_rad);
        let mut e_anom = if ecc < 0.8 { m } else { PI.copysign(m) };
        for _ in 0..KEPLER_MAX_ITERATIONS {
            let f = e_anom - ecc * e_anom.sin() - m;
            let step = f / (1.0 - ecc * e_anom.cos());
            e_anom -= step;
            if step.abs() <= 4.0 * f64::EPSILON * e_anom.abs().max(1.0) {
                return Ok(e_anom + (mean_anomaly_rad - m));
            }
        }
    } else {
        let m = mean_anomaly_rad;
        let mut h = (m / ecc).asinh();
        for _ in 0..KEPLER_MAX_ITERATIONS {
            let f = ecc * h.sinh() - h - m;
            let step = f / (ecc * h.cosh() - 1.0);
            h -= step;
            if step.abs() <= 4.0 * f64::EPSILON * h.abs().max(1.0) {
                return Ok(h);
            }
        }
    }
    Err(ApsisError::Numerical(format!(
        "Kepler's equation did not converge for M = {mean_anomaly_rad}, e = {ecc}"
    )))
}

/// True anomaly from the mean anomaly, in `[0, 2 pi)` for an ellipse.
pub fn true_from_mean_anomaly(mean_anomaly_rad: f64, ecc: f64) -> Result<f64> {
    let e_anom = solve_kepler(mean_anomaly_rad, ecc)?;
    Ok(if ecc < 1.0 {
        let (s, c) = e_anom.sin_cos();
        wrap_two_pi(((1.0 - ecc * ecc).sqrt() * s).atan2(c - ecc))
    } else {
        2.0 * (((ecc + 1.0) / (ecc - 1.0)).sqrt() * (0.5 * e_anom).tanh()).atan()
    })
}

/// Closed-form two-body propagation of an elliptic orbit over `dt_s` (either sign)
/// with Lagrange's f and g functions of the change of eccentric anomaly `dE`:
///
/// ```text
/// n dt = dE + (sigma0 / sqrt(a)) (1 - cos dE) - (1 - r0/a) sin dE,   sigma0 = r0.v0 / sqrt(mu)
/// f = 1 - (a/r0)(1 - cos dE)          g = dt - (dE - sin dE) / n
/// fdot = -sqrt(mu a) sin dE / (r r0)  gdot = 1 - (a/r)(1 - cos dE)
/// ```
///
/// Whole revolutions are removed from `n dt` first so that long spans keep their
/// precision. No element singularity is involved (circular and equatorial orbits
/// are fine).
pub fn propagate_two_body(
    r0_km: &Vector3<f64>,
    v0_kms: &Vector3<f64>,
    dt_s: f64,
    mu_km3s2: f64,
) -> Result<(Vector3<f64>, Vector3<f64>)> {
    const CTX: &str = "two-body propagation";
    check_mu(mu_km3s2)?;
    check_vector(CTX, "position_km", r0_km)?;
    check_vector(CTX, "velocity_kms", v0_kms)?;
    if !dt_s.is_finite() {
        return Err(ApsisError::invalid(CTX, "dt_s", dt_s, "must be finite"));
    }
    let r0 = r0_km.norm();
    let a = 1.0 / (2.0 / r0 - v0_kms.norm_squared() / mu_km3s2);
    if !(a > 0.0 && a.is_finite()) {
        return Err(ApsisError::invalid(
            CTX,
            "sma_km",
            a,
            "orbit is not elliptic",
        ));
    }
    let n = (mu_km3s2 / (a * a * a)).sqrt();
    let sigma0 = r0_km.dot(v0_kms) / mu_km3s2.sqrt();
    let revs = (n * dt_s / TAU).round();
    let dt_red = dt_s - revs * TAU / n;
    let m = n * dt_red;
    let (c1, c2) = (sigma0 / a.sqrt(), 1.0 - r0 / a);
    let mut de = m;
    let mut converged = false;
    for _ in 0..KEPLER_MAX_ITERATIONS {
        let (s, c) = de.sin_cos();
        let f = de + c1 * (1.0 - c) - c2 * s - m;
        let step = f / (1.0 + c1 * s - c2 * c);
        de -= step;
        if step.abs() <= 4.0 * f64::EPSILON * de.abs().max(1.0) {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(ApsisError::Numerical(format!(
            "two-body Kepler equation did not converge for dt = {dt_s} s"
        )));
    }
    let (s, c) = de.sin_cos();
    let f = 1.0 - a / r0 * (1.0 - c);
    let g = dt_red - (de - s) / n;
    let r_vec = r0_km * f + v0_kms * g;
    let r = a + (r0 - a) * c + sigma0 * a.sqrt() * s;
    let fdot = -(mu_km3s2 * a).sqrt() * s / (r * r0);
    let gdot = 1.0 - a / r * (1.0 - c);
    Ok((r_vec, r0_km * fdot + v0_kms * gdot))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constants::MU_EARTH_KM3S2;
    use proptest::prelude::*;

    /// Appendix A initial state of the paper (EME2000, km and km/s).
    fn appendix_a() -> (Vector3<f64>, Vector3<f64>) {
        (
            Vector3::new(-1368.95, -6097.89, 2910.01),
            Vector3::new(7.46047, -1.35143, 0.685633),
        )
    }

    /// GMAT prints osculating SMA to 1e-9 km and ECC to 1e-12; our conversion of
    /// the same state in double precision agrees to the last printed digit.
    const GMAT_SMA_TOL_KM: f64 = 2e-9;
    const GMAT_ECC_TOL: f64 = 2e-12;

    #[test]
    #[allow(clippy::excessive_precision)] // GMAT values kept as printed (17 digits)
    fn val_gmat_osculating_sma_ecc() {
        // /work/shared/reference/appendix_a_final_states.csv, GMAT R2026a rows:
        // (x, y, z, vx, vy, vz, osc_sma_km, osc_ecc), each converted from its own state.
        let rows = [
            // a, point mass, final state
            [
                -5324.608128029,
                -3963.415609037,
                1868.151212754,
                4.842690030014,
                -5.286693701254,
                2.554509556465,
                6910.212163512,
                0.002395069408,
            ],
            // b, EGM96 70x70
            [
                -4365.619085327,
                -4703.451847248,
                2517.960050958,
                5.877440408074,
                -4.510827601011,
                1.754285233032,
                6911.165087624,
                0.002590999085,
            ],
            // e, full model
            [
                -4364.449756467,
                -4704.320836603,
                2518.329184042,
                5.878492714402,
                -4.509718312892,
                1.753630383447,
                6911.147781398,
                0.002590409919,
            ],
        ];
        for row in rows {
            let r = Vector3::new(row[0], row[1], row[2]);
            let v = Vector3::new(row[3], row[4], row[5]);
            let el = KeplerianElements::from_cartesian(&r, &v, MU_EARTH_KM3S2).unwrap();
            assert!(
                (el.sma_km - row[6]).abs() < GMAT_SMA_TOL_KM,
                "sma {} vs {}",
                el.sma_km,
                row[6]
            );
            assert!(
                (el.ecc - row[7]).abs() < GMAT_ECC_TOL,
                "ecc {} vs {}",
                el.ecc,
                row[7]
            );
        }
        let (r, v) = appendix_a();
        let el = KeplerianElements::from_cartesian(&r, &v, MU_EARTH_KM3S2).unwrap();
        // The initial state itself, GMAT R2026a report `S0.Earth.SMA`, `S0.Earth.ECC`
        // of tests/fixtures/gmat_brouwer_mean.script (the final-state row above
        // differs from it by GMAT's integration error, 5e-9 km).
        // Printed to 17 digits: the two double-precision conversions agree to
        // rounding (1e-12 relative would already be 7e-9 km; we see ~1e-11 km).
        const GMAT_FULL_SMA_TOL_KM: f64 = 1e-10;
        const GMAT_FULL_ECC_TOL: f64 = 1e-14;
        assert!((el.sma_km - 6910.2121635173444).abs() < GMAT_FULL_SMA_TOL_KM);
        assert!((el.ecc - 0.0023950694077525089).abs() < GMAT_FULL_ECC_TOL);
        // The paper: "around a 515.7 x 548.8 km orbit" (perigee x apogee altitude).
        // It does not say which altitude definition it rounds; the osculating
        // a(1 -+ e) - Re gives 515.53 x 548.63 km, within 0.2 km.
        const PAPER_ALT_TOL_KM: f64 = 0.2;
        assert!((el.perigee_altitude_km() - 515.7).abs() < PAPER_ALT_TOL_KM);
        assert!((el.apogee_altitude_km() - 548.8).abs() < PAPER_ALT_TOL_KM);
    }

    /// Two-body closed form against GMAT's point-mass propagation (PrinceDormand78,
    /// accuracy 1e-12): GMAT's resolution is about 2e-6 km (reference README).
    const GMAT_TWO_BODY_TOL_KM: f64 = 1e-5;
    const GMAT_TWO_BODY_TOL_KMS: f64 = 1e-8;

    #[test]
    fn val_two_body_closed_form_vs_gmat() {
        let (r0, v0) = appendix_a();
        let (r, v) = propagate_two_body(&r0, &v0, 108_000.0, MU_EARTH_KM3S2).unwrap();
        // appendix_a_final_states.csv, row `GMAT R2026a,a,point mass`.
        let r_gmat = Vector3::new(-5324.608128029, -3963.415609037, 1868.151212754);
        let v_gmat = Vector3::new(4.842690030014, -5.286693701254, 2.554509556465);
        assert!(
            (r - r_gmat).norm() < GMAT_TWO_BODY_TOL_KM,
            "dr = {} km",
            (r - r_gmat).norm()
        );
        assert!((v - v_gmat).norm() < GMAT_TWO_BODY_TOL_KMS);
        // And to the paper's target epoch, Orekit row `a` at 110721.809 s
        // (printed to 1e-6 km / 1e-6 km/s).
        let (r, v) = propagate_two_body(&r0, &v0, 110_721.809, MU_EARTH_KM3S2).unwrap();
        let r_ore = Vector3::new(5925.373944, 3242.440471, -1520.091680);
        let v_ore = Vector3::new(-3.911373, 5.849550, -2.818893);
        const OREKIT_PRINT_TOL: f64 = 2e-6;
        assert!((r - r_ore).amax() < OREKIT_PRINT_TOL);
        assert!((v - v_ore).amax() < OREKIT_PRINT_TOL);
    }

    #[test]
    fn kepler_equation_residual() {
        // M = E - e sin E must hold to rounding for every e < 1.
        const KEPLER_RESIDUAL_TOL: f64 = 1e-14;
        for &e in &[0.0, 1e-6, 0.1, 0.5, 0.9, 0.99, 0.999] {
            for k in 0..40 {
                let m = -7.0 + 0.37 * k as f64;
                let ea = solve_kepler(m, e).unwrap();
                assert!(
                    (ea - e * ea.sin() - m).abs() < KEPLER_RESIDUAL_TOL * 10.0,
                    "e {e} m {m}"
                );
            }
        }
        let h = solve_kepler(3.0, 1.5).unwrap();
        assert!((1.5 * h.sinh() - h - 3.0).abs() < KEPLER_RESIDUAL_TOL * 10.0);
    }

    #[test]
    fn circular_equatorial_conventions() {
        // Circular equatorial prograde orbit: raan = argp = 0, ta = true longitude.
        let mu = MU_EARTH_KM3S2;
        let a = 7000.0;
        let vc = (mu / a).sqrt();
        let lon = 1.0_f64;
        let r = Vector3::new(lon.cos(), lon.sin(), 0.0) * a;
        let v = Vector3::new(-lon.sin(), lon.cos(), 0.0) * vc;
        let el = KeplerianElements::from_cartesian(&r, &v, mu).unwrap();
        const ANGLE_TOL_RAD: f64 = 1e-12;
        assert_eq!(el.raan_rad, 0.0);
        assert_eq!(el.argp_rad, 0.0);
        assert!((el.ta_rad - lon).abs() < ANGLE_TOL_RAD);
        assert!(el.ecc < 1e-14 && el.inc_rad < 1e-15);
        // Retrograde equatorial: inc = pi, true longitude measured along the motion.
        let v = -v;
        let el = KeplerianElements::from_cartesian(&r, &v, mu).unwrap();
        assert!((el.inc_rad - PI).abs() < ANGLE_TOL_RAD);
        let (r2, v2) = el.to_cartesian(mu).unwrap();
        assert!((r2 - r).norm() < 1e-8 && (v2 - v).norm() < 1e-11);
    }

    #[test]
    fn bad_input_is_an_error() {
        let r = Vector3::new(7000.0, 0.0, 0.0);
        assert!(KeplerianElements::from_cartesian(
            &r,
            &Vector3::new(1.0, 0.0, 0.0),
            MU_EARTH_KM3S2
        )
        .is_err());
        assert!(KeplerianElements::from_cartesian(
            &r,
            &Vector3::new(0.0, f64::NAN, 0.0),
            MU_EARTH_KM3S2
        )
        .is_err());
        assert!(KeplerianElements::from_cartesian(&Vector3::zeros(), &r, MU_EARTH_KM3S2).is_err());
        assert!(KeplerianElements::from_cartesian(&r, &Vector3::new(0.0, 7.5, 0.0), -1.0).is_err());
        let hyper = KeplerianElements {
            sma_km: 7000.0,
            ecc: 1.5,
            inc_rad: 0.1,
            raan_rad: 0.0,
            argp_rad: 0.0,
            ta_rad: 0.0,
        };
        assert!(hyper.to_cartesian(MU_EARTH_KM3S2).is_err());
    }

    #[test]
    fn period_matches_kepler_third_law() {
        let (r, v) = appendix_a();
        let el = KeplerianElements::from_cartesian(&r, &v, MU_EARTH_KM3S2).unwrap();
        let t = el.period_s(MU_EARTH_KM3S2).unwrap();
        // After one period the closed form returns to the start (rounding only).
        let (r1, v1) = propagate_two_body(&r, &v, t, MU_EARTH_KM3S2).unwrap();
        assert!((r1 - r).norm() < 1e-8 && (v1 - v).norm() < 1e-11);
    }

    /// Round trip: position to 1e-8 km (10 micrometres) and velocity to 1e-11 km/s,
    /// about 1e-12 relative, the conditioning of the conversion in double precision.
    const ROUND_TRIP_TOL_KM: f64 = 1e-8;
    const ROUND_TRIP_TOL_KMS: f64 = 1e-11;

    proptest! {
        #[test]
        fn prop_elements_cartesian_round_trip(
            sma in 6600.0f64..50_000.0,
            ecc in prop_oneof![Just(0.0), 0.0f64..0.9],
            inc in prop_oneof![Just(0.0), Just(PI), 0.0f64..PI],
            raan in 0.0f64..TAU,
            argp in 0.0f64..TAU,
            ta in 0.0f64..TAU,
        ) {
            let el = KeplerianElements { sma_km: sma, ecc, inc_rad: inc, raan_rad: raan, argp_rad: argp, ta_rad: ta };
            let (r, v) = el.to_cartesian(MU_EARTH_KM3S2).unwrap();
            let back = KeplerianElements::from_cartesian(&r, &v, MU_EARTH_KM3S2).unwrap();
            let (r2, v2) = back.to_cartesian(MU_EARTH_KM3S2).unwrap();
            let scale = r.norm() / 7000.0;
            prop_assert!((r2 - r).norm() < ROUND_TRIP_TOL_KM * scale.max(1.0));
            prop_assert!((v2 - v).norm() < ROUND_TRIP_TOL_KMS);
            prop_assert!((back.sma_km - sma).abs() < 1e-9 * sma);
            // The argument of latitude is defined even when e or i vanish.
            if ecc > 1e-6 && inc.sin() > 1e-6 {
                prop_assert!(wrap_pi(back.arg_latitude_rad() - el.arg_latitude_rad()).abs() < 1e-9);
                prop_assert!(wrap_pi(back.mean_anomaly_rad() - el.mean_anomaly_rad()).abs() < 1e-8 / ecc);
            }
        }

        #[test]
        fn prop_mean_true_anomaly_round_trip(m in -10.0f64..10.0, ecc in 0.0f64..0.95) {
            let ta = true_from_mean_anomaly(m, ecc).unwrap();
            let m2 = mean_from_true_anomaly(ta, ecc);
            prop_assert!(wrap_pi(m2 - m).abs() < 1e-11);
        }
    }
}
