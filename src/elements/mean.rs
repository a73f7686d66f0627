//! Mean elements: the osculating elements with the short-period oscillations
//! caused by the Earth's oblateness removed.
//!
//! Under J2 the osculating semi-major axis of a LEO orbit oscillates by several km
//! twice per revolution, so it cannot say whether an orbit raise reached its target.
//! The mean elements of D. Brouwer's first-order theory do not oscillate.
//!
//! # Theory
//! - D. Brouwer, "Solution of the problem of artificial satellite theory without
//!   drag", *Astronomical Journal* 64 (1959) 378-397: short-period J2 terms of first
//!   order (eqs. in his section 8, with `gamma2 = J2/2 (Re/a)^2`).
//! - R. H. Lyddane, "Small eccentricities or inclinations in the Brouwer theory of
//!   the artificial satellite", *Astronomical Journal* 68 (1963) 555-558: the same
//!   corrections applied to the non-singular combinations `e cos l, e sin l`,
//!   `sin(i/2) cos h, sin(i/2) sin h` and `l + g + h`, so that small `e` and `i`
//!   cause no division by zero.
//! - GMAT R2020a+ `StateConversionUtil::BrouwerMeanShortToOsculatingElements` and
//!   `CartesianToBrouwerMeanShort` (from the GSFC FDF MATLAB `BROLYD_short`), whose
//!   mean-to-osculating map is the one written here, and whose inversion is the
//!   same fixed-point iteration in equinoctial variables (here in radians and with
//!   a convergence test on the elements rather than on the Cartesian state).
//!
//! Only J2 has short-period terms at first order in Brouwer's theory: J3, J4 and J5
//! enter only through long-period and secular terms (GMAT's `BrouwerMeanLong`), which
//! this module does not remove. For the semi-major axis this makes no difference
//! (Brouwer's `a` has no long-period terms); the mean eccentricity and argument of
//! perigee here keep the long-period J3 oscillation (frozen-orbit physics).
//!
//! # Osculating to mean
//! With `F` the mean-to-osculating map and `Y` the osculating equinoctial elements
//! `(a, e sin(w+W), e cos(w+W), sin(i/2) sin W, sin(i/2) cos W, M+w+W)`, iterate
//! `X_{k+1} = X_k + (Y - F(X_k))` from `X_0 = Y`. `F - identity` is of order J2, so
//! each iteration gains about three digits.
//!
//! # Retrograde orbits: the mirror `i -> pi - i`
//! Lyddane's `sin(i/2)` variables are singular at 180 degrees, where the node
//! is undefined and `sin(i/2) -> 1`. The theory has only zonal terms, and the zonal
//! field is symmetric under a reflection through any plane holding the pole; the
//! reflection `x -> -x` maps an orbit `(a, e, i, W, w, M)` onto
//! `(a, e, pi - i, pi - W, w, M)` (the angular momentum `(hx, hy, hz)` goes to
//! `(hx, -hy, -hz)`, the node and the perigee are reflected and the sense of motion
//! with them). So a retrograde orbit (`i > 90` deg) is converted as its prograde
//! mirror, where the variables are regular down to the equator, and mirrored back:
//! exact, not an approximation, and the same map both ways (GMAT flips such orbits
//! the same way). `tests/elements_mean.rs` checks it at 176-180 degrees against the
//! J2 dynamics: the mean SMA stays steady while the osculating one swings by km, and
//! agrees with the numerically averaged osculating SMA.
//!
//! # Limits
//! Elliptic orbits with periapsis radius above 3000 km (GMAT's bound), at any
//! inclination in [0, 180] degrees.

use std::f64::consts::PI;

use nalgebra::Vector3;

use super::kepler::{true_from_mean_anomaly, wrap_pi, wrap_two_pi, KeplerianElements};
use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
use crate::{ApsisError, Result};

/// Earth J2 used by GMAT's Brouwer-Lyddane conversions (unnormalised, EGM96-like).
pub const J2_EARTH_GMAT: f64 = 1.082_626_925_638_815e-3;

/// Smallest periapsis radius for which the theory is applied, km (GMAT's limit).
pub const MIN_PERIAPSIS_RADIUS_KM: f64 = 3000.0;
/// Above this inclination, rad (90 degrees), an orbit is converted as its prograde
/// mirror (module docs).
const MIRROR_ABOVE_RAD: f64 = 0.5 * PI;

/// The reflection `x -> -x` on elements: `i -> pi - i`, `W -> pi - W`, `w` and the
/// anomaly kept (module docs). Its own inverse.
fn mirror_angles(inc_rad: f64, raan_rad: f64) -> (f64, f64) {
    (PI - inc_rad, wrap_two_pi(PI - raan_rad))
}

/// Convergence of the osculating-to-mean iteration: relative change of `a` and
/// absolute change of the dimensionless equinoctial elements.
const MEAN_TOL: f64 = 1e-14;
/// Most iterations; about 6 are needed in LEO (J2 ~ 1e-3 gains 3 digits each).
const MEAN_MAX_ITERATIONS: usize = 50;

/// Central-body constants of the theory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrouwerModel {
    /// Gravitational parameter, km^3/s^2.
    pub mu_km3s2: f64,
    /// Equatorial radius, km.
    pub re_km: f64,
    /// Unnormalised J2.
    pub j2: f64,
}

impl BrouwerModel {
    /// The Earth as in GMAT: mu 398600.4415, Re 6378.1363 km, J2 1.082626925638815e-3.
    pub fn earth() -> Self {
        Self {
            mu_km3s2: MU_EARTH_KM3S2,
            re_km: R_EARTH_KM,
            j2: J2_EARTH_GMAT,
        }
    }
}

/// Brouwer-Lyddane mean elements (short-period J2 terms removed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeanElements {
    /// Mean semi-major axis, km.
    pub sma_km: f64,
    /// Mean eccentricity.
    pub ecc: f64,
    /// Mean inclination, rad.
    pub inc_rad: f64,
    /// Mean right ascension of the ascending node, rad, `[0, 2 pi)`.
    pub raan_rad: f64,
    /// Mean argument of perigee, rad, `[0, 2 pi)` (0 when `ecc` is 0).
    pub argp_rad: f64,
    /// Mean mean anomaly, rad, `[0, 2 pi)`.
    pub mean_anomaly_rad: f64,
    /// Equatorial radius the altitudes refer to, km.
    pub re_km: f64,
    /// Iterations the osculating-to-mean inversion took (0 when built directly).
    pub iterations: usize,
}

impl MeanElements {
    /// Mean perigee altitude `a (1 - e) - Re`, km.
    pub fn perigee_altitude_km(&self) -> f64 {
        self.sma_km * (1.0 - self.ecc) - self.re_km
    }

    /// Mean apogee altitude `a (1 + e) - Re`, km.
    pub fn apogee_altitude_km(&self) -> f64 {
        self.sma_km * (1.0 + self.ecc) - self.re_km
    }

    /// Mean argument of latitude `argp + true anomaly of the mean elements`, rad.
    pub fn arg_latitude_rad(&self) -> Result<f64> {
        let ta = true_from_mean_anomaly(self.mean_anomaly_rad, self.ecc)?;
        Ok(wrap_two_pi(self.argp_rad + ta))
    }

    /// Build from the six elements (Earth radius for the altitudes).
    pub fn new(
        sma_km: f64,
        ecc: f64,
        inc_rad: f64,
        raan_rad: f64,
        argp_rad: f64,
        mean_anomaly_rad: f64,
    ) -> Self {
        Self {
            sma_km,
            ecc,
            inc_rad,
            raan_rad,
            argp_rad,
            mean_anomaly_rad,
            re_km: R_EARTH_KM,
            iterations: 0,
        }
    }
}

/// Brouwer-Lyddane mean elements of an Earth-centred EME2000 state (GMAT's
/// `BrouwerMeanShort`): `r_km`, `v_kms` osculating.
pub fn mean_elements(r_km: &Vector3<f64>, v_kms: &Vector3<f64>) -> Result<MeanElements> {
    mean_elements_with(&BrouwerModel::earth(), r_km, v_kms)
}

/// [`mean_elements`] with other constants.
pub fn mean_elements_with(
    model: &BrouwerModel,
    r_km: &Vector3<f64>,
    v_kms: &Vector3<f64>,
) -> Result<MeanElements> {
    let osc = KeplerianElements::from_cartesian(r_km, v_kms, model.mu_km3s2)?;
    osculating_to_mean(model, &osc)
}

/// Osculating Keplerian elements to mean elements by fixed-point iteration of
/// [`mean_to_osculating`].
pub fn osculating_to_mean(model: &BrouwerModel, osc: &KeplerianElements) -> Result<MeanElements> {
    check_domain(osc.sma_km, osc.ecc, osc.inc_rad, "osculating elements")?;
    if osc.inc_rad > MIRROR_ABOVE_RAD {
        let (inc_rad, raan_rad) = mirror_angles(osc.inc_rad, osc.raan_rad);
        let mut m = osculating_to_mean(
            model,
            &KeplerianElements {
                inc_rad,
                raan_rad,
                ..*osc
            },
        )?;
        (m.inc_rad, m.raan_rad) = mirror_angles(m.inc_rad, m.raan_rad);
        return Ok(m);
    }
    let target = Equinoctial::from_kepler(
        osc.sma_km,
        osc.ecc,
        osc.inc_rad,
        osc.raan_rad,
        osc.argp_rad,
        osc.mean_anomaly_rad(),
    );
    let mut x = target;
    for iteration in 1..=MEAN_MAX_ITERATIONS {
        let mean = x.to_mean(model.re_km);
        check_domain(
            mean.sma_km,
            mean.ecc,
            mean.inc_rad,
            "mean elements (iteration)",
        )?;
        let y = Equinoctial::from_osculating_mean_anomaly(&mean_to_osculating_ma(model, &mean)?);
        let d = target.minus(&y);
        x = x.plus(&d);
        if d.size(target.a) < MEAN_TOL {
            let mut m = x.to_mean(model.re_km);
            check_domain(m.sma_km, m.ecc, m.inc_rad, "mean elements")?;
            m.iterations = iteration;
            return Ok(m);
        }
    }
    Err(ApsisError::Numerical(format!(
        "Brouwer-Lyddane osculating-to-mean iteration did not converge in \
         {MEAN_MAX_ITERATIONS} iterations (a = {} km, e = {}, i = {} rad)",
        osc.sma_km, osc.ecc, osc.inc_rad
    )))
}

/// Mean elements to osculating Keplerian elements (Brouwer 1959 short-period J2
/// terms in Lyddane's 1963 form).
pub fn mean_to_osculating(model: &BrouwerModel, mean: &MeanElements) -> Result<KeplerianElements> {
    let o = mean_to_osculating_ma(model, mean)?;
    KeplerianElements::from_mean_anomaly(
        o.sma_km,
        o.ecc,
        o.inc_rad,
        o.raan_rad,
        o.argp_rad,
        o.mean_anomaly_rad,
    )
}

/// Osculating elements with the mean anomaly, as the theory produces them.
#[derive(Debug, Clone, Copy)]
struct OscMa {
    sma_km: f64,
    ecc: f64,
    inc_rad: f64,
    raan_rad: f64,
    argp_rad: f64,
    mean_anomaly_rad: f64,
}

fn check_domain(sma_km: f64, ecc: f64, inc_rad: f64, what: &str) -> Result<()> {
    const CTX: &str = "Brouwer-Lyddane mean elements";
    if !(sma_km.is_finite() && ecc.is_finite() && inc_rad.is_finite()) {
        return Err(ApsisError::invalid(
            CTX,
            what,
            format!("a {sma_km}, e {ecc}, i {inc_rad}"),
            "not finite",
        ));
    }
    if !(0.0..1.0).contains(&ecc) || sma_km <= 0.0 {
        return Err(ApsisError::invalid(
            CTX,
            "ecc",
            ecc,
            format!("{what}: orbit must be elliptic"),
        ));
    }
    if sma_km * (1.0 - ecc) < MIN_PERIAPSIS_RADIUS_KM {
        return Err(ApsisError::invalid(
            CTX,
            "periapsis radius km",
            sma_km * (1.0 - ecc),
            format!("{what}: below {MIN_PERIAPSIS_RADIUS_KM} km"),
        ));
    }
    if !(0.0..=PI).contains(&inc_rad) {
        return Err(ApsisError::invalid(
            CTX,
            "inclination deg",
            inc_rad.to_degrees(),
            format!("{what}: outside [0, 180] deg"),
        ));
    }
    Ok(())
}

/// The mean-to-osculating map. Distances are in units of `Re` inside.
fn mean_to_osculating_ma(model: &BrouwerModel, mean: &MeanElements) -> Result<OscMa> {
    check_domain(mean.sma_km, mean.ecc, mean.inc_rad, "mean elements")?;
    if mean.inc_rad > MIRROR_ABOVE_RAD {
        let (inc_rad, raan_rad) = mirror_angles(mean.inc_rad, mean.raan_rad);
        let mut o = mean_to_osculating_ma(
            model,
            &MeanElements {
                inc_rad,
                raan_rad,
                ..*mean
            },
        )?;
        (o.inc_rad, o.raan_rad) = mirror_angles(o.inc_rad, o.raan_rad);
        return Ok(o);
    }
    let mean_re = MeanRe {
        a: mean.sma_km / model.re_km,
        e: mean.ecc,
        inc: mean.inc_rad,
        raan: mean.raan_rad,
        w: mean.argp_rad,
        m: wrap_two_pi(mean.mean_anomaly_rad),
    };
    let sp = short_period(model.j2, &mean_re)?;
    Ok(recombine(&mean_re, &sp, model.re_km))
}

/// The mean elements in the map's units: semi-major axis in `Re`, angles in rad, the
/// mean anomaly wrapped to [0, 2 pi).
#[derive(Debug, Clone, Copy)]
struct MeanRe {
    a: f64,
    e: f64,
    inc: f64,
    raan: f64,
    w: f64,
    m: f64,
}

/// Brouwer's first-order short-period terms at one mean state: the osculating
/// semi-major axis (`Re`), the corrections of e, i and the node, the osculating mean
/// longitude l + g + h, and e times the mean-anomaly correction (Lyddane's form).
#[derive(Debug, Clone, Copy)]
struct ShortPeriod {
    a_osc: f64,
    de: f64,
    di: f64,
    draan: f64,
    lgh: f64,
    e_dl: f64,
}

/// The short-period terms of J2 (`j2` unnormalised) at the mean state `mean`.
fn short_period(j2: f64, mean: &MeanRe) -> Result<ShortPeriod> {
    let (a, e, inc) = (mean.a, mean.e, mean.inc);
    let (raan, w, m) = (mean.raan, mean.w, mean.m);
    let eta = (1.0 - e * e).sqrt();
    let eta2 = eta * eta;
    let eta6 = eta2 * eta2 * eta2;
    let theta = inc.cos();
    let th2 = theta * theta;
    // Brouwer's gamma2 = k2 / a^2 with k2 = J2 Re^2 / 2, and gamma2' = gamma2 / eta^4.
    let g2 = 0.5 * j2 / (a * a);
    let g2p = g2 / (eta2 * eta2);

    let f = true_from_mean_anomaly(m, e)?;
    let (sf, cf) = f.sin_cos();
    let p = a * eta2;
    let adr = a / (p / (1.0 + e * cf)); // a / r
    let adr3 = adr * adr * adr;
    // Equation of the centre f - M, in (-pi, pi], as in Brouwer's (f - l).
    let f_minus_m = wrap_pi(f - m);

    let c2w2f = (2.0 * w + 2.0 * f).cos();
    let s2w2f = (2.0 * w + 2.0 * f).sin();
    let c2wf = (2.0 * w + f).cos();
    let s2wf = (2.0 * w + f).sin();
    let c2w3f = (2.0 * w + 3.0 * f).cos();
    let s2w3f = (2.0 * w + 3.0 * f).sin();

    // Semi-major axis.
    let a_osc = a + a
        * g2
        * ((adr3 - 1.0 / (eta2 * eta)) * (3.0 * th2 - 1.0) + 3.0 * (1.0 - th2) * adr3 * c2w2f);

    // Eccentricity correction delta-e.
    let ecube = 3.0 * e * cf * cf + 3.0 * cf + e * e * cf * cf * cf;
    let de = 0.5
        * eta2
        * (3.0 / eta6 * g2 * (1.0 - th2) * c2w2f * (ecube + e)
            - g2p * (1.0 - th2) * (3.0 * c2wf + c2w3f)
            + (3.0 * th2 - 1.0) * g2 / eta6 * (e * eta + e / (1.0 + eta) + ecube));

    // Inclination and node corrections.
    let di = 0.5 * g2p * theta * inc.sin() * (3.0 * c2w2f + 3.0 * e * c2wf + e * c2w3f);
    let draan = -0.5
        * g2p
        * theta
        * (6.0 * (f_minus_m + e * sf) - 3.0 * s2w2f - 3.0 * e * s2wf - e * s2w3f);

    // Mean longitude l + g + h.
    let q = adr * adr * eta2 + adr; // (a/r)^2 eta^2 + a/r
    let lgh = raan
        + w
        + m
        + 0.25
            * g2p
            * (6.0 * (-1.0 - 2.0 * theta + 5.0 * th2) * (f_minus_m + e * sf)
                + (3.0 + 2.0 * theta - 5.0 * th2) * (3.0 * s2w2f + 3.0 * e * s2wf + e * s2w3f))
        + 0.25 * g2p * eta2 / (eta + 1.0)
            * e
            * (3.0 * (1.0 - th2) * (s2w3f * (1.0 / 3.0 + q) + s2wf * (1.0 - q))
                + 2.0 * sf * (3.0 * th2 - 1.0) * (1.0 + q));

    // e times the mean-anomaly correction (Lyddane: finite as e -> 0).
    let e_dl = -0.25
        * eta2
        * eta
        * g2p
        * (2.0 * (3.0 * th2 - 1.0) * (q + 1.0) * sf
            + 3.0 * (1.0 - th2) * ((1.0 - q) * s2wf + (q + 1.0 / 3.0) * s2w3f));
    Ok(ShortPeriod {
        a_osc,
        de,
        di,
        draan,
        lgh,
        e_dl,
    })
}

/// The osculating elements from the mean state and its short-period terms, through
/// the non-singular variables (e cos l, e sin l) and (sin(i/2) sin h, sin(i/2) cos h)
/// so that small e and i stay finite; `re_km` scales the semi-major axis back to km.
fn recombine(mean: &MeanRe, sp: &ShortPeriod, re_km: f64) -> OscMa {
    let MeanRe {
        e, inc, raan, m, ..
    } = *mean;
    let ShortPeriod {
        a_osc,
        de,
        di,
        draan,
        lgh,
        e_dl,
    } = *sp;
    // Recombine the non-singular variables.
    let (sm, cm) = m.sin_cos();
    let ecosl = (e + de) * cm - e_dl * sm;
    let esinl = (e + de) * sm + e_dl * cm;
    let ecc_osc = ecosl.hypot(esinl);
    let m_osc = if ecc_osc == 0.0 {
        0.0
    } else {
        wrap_two_pi(esinl.atan2(ecosl))
    };

    let (si2, ci2) = (0.5 * inc).sin_cos();
    let (so, co) = raan.sin_cos();
    let s_half = si2 + ci2 * 0.5 * di;
    let p_sin = s_half * so + si2 * draan * co; // sin(i/2) sin(raan), osculating
    let p_cos = s_half * co - si2 * draan * so; // sin(i/2) cos(raan), osculating
    let sin_half_inc = p_sin.hypot(p_cos).min(1.0);
    let inc_osc = 2.0 * sin_half_inc.asin();
    let raan_osc = if sin_half_inc == 0.0 {
        0.0
    } else {
        wrap_two_pi(p_sin.atan2(p_cos))
    };
    let argp_osc = wrap_two_pi(lgh - m_osc - raan_osc);

    OscMa {
        sma_km: a_osc * re_km,
        ecc: ecc_osc,
        inc_rad: inc_osc,
        raan_rad: raan_osc,
        argp_rad: argp_osc,
        mean_anomaly_rad: m_osc,
    }
}

/// Equinoctial elements `(a, h, k, p, q, lambda)` with `h = e sin(w+W)`,
/// `k = e cos(w+W)`, `p = sin(i/2) sin W`, `q = sin(i/2) cos W`, `lambda = M+w+W`:
/// continuous through `e = 0` and `i = 0`, so the iteration can pass there.
#[derive(Debug, Clone, Copy)]
struct Equinoctial {
    a: f64,
    h: f64,
    k: f64,
    p: f64,
    q: f64,
    lambda: f64,
}

impl Equinoctial {
    fn from_kepler(a: f64, e: f64, i: f64, raan: f64, argp: f64, m: f64) -> Self {
        let lon_peri = raan + argp;
        let s = (0.5 * i).sin();
        Self {
            a,
            h: e * lon_peri.sin(),
            k: e * lon_peri.cos(),
            p: s * raan.sin(),
            q: s * raan.cos(),
            lambda: wrap_two_pi(lon_peri + m),
        }
    }

    fn from_osculating_mean_anomaly(o: &OscMa) -> Self {
        Self::from_kepler(
            o.sma_km,
            o.ecc,
            o.inc_rad,
            o.raan_rad,
            o.argp_rad,
            o.mean_anomaly_rad,
        )
    }

    fn to_mean(self, re_km: f64) -> MeanElements {
        let ecc = self.h.hypot(self.k);
        let s = self.p.hypot(self.q).min(1.0);
        let inc = 2.0 * s.asin();
        let raan = if s == 0.0 { 0.0 } else { self.p.atan2(self.q) };
        let lon_peri = if ecc == 0.0 {
            raan
        } else {
            self.h.atan2(self.k)
        };
        MeanElements {
            sma_km: self.a,
            ecc,
            inc_rad: inc,
            raan_rad: wrap_two_pi(raan),
            argp_rad: wrap_two_pi(lon_peri - raan),
            mean_anomaly_rad: wrap_two_pi(self.lambda - lon_peri),
            re_km,
            iterations: 0,
        }
    }

    fn minus(&self, o: &Self) -> Self {
        Self {
            a: self.a - o.a,
            h: self.h - o.h,
            k: self.k - o.k,
            p: self.p - o.p,
            q: self.q - o.q,
            lambda: wrap_pi(self.lambda - o.lambda),
        }
    }

    fn plus(&self, d: &Self) -> Self {
        Self {
            a: self.a + d.a,
            h: self.h + d.h,
            k: self.k + d.k,
            p: self.p + d.p,
            q: self.q + d.q,
            lambda: wrap_two_pi(self.lambda + d.lambda),
        }
    }

    /// Size of a correction: relative in `a`, absolute in the others.
    fn size(&self, a_ref: f64) -> f64 {
        (self.a / a_ref)
            .abs()
            .max(self.h.abs())
            .max(self.k.abs())
            .max(self.p.abs())
            .max(self.q.abs())
            .max(self.lambda.abs())
    }
}

/// Time averages of osculating elements over a span (one orbit, say), from samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AveragedElements {
    /// Average semi-major axis, km.
    pub sma_km: f64,
    /// Magnitude of the averaged eccentricity vector.
    pub ecc: f64,
    /// Inclination of the averaged `sin(i/2)` node vector, rad.
    pub inc_rad: f64,
    /// Node of the averaged node vector, rad.
    pub raan_rad: f64,
    /// Argument of perigee of the averaged eccentricity vector, rad.
    pub argp_rad: f64,
    /// Span covered by the samples, s.
    pub span_s: f64,
}

/// Numerical averaging, the alternative to Brouwer's theory: the trapezoidal time
/// average of osculating elements sampled at `(t_s, elements)` (increasing times).
///
/// Averaged over exactly one (anomalistic) period with dense enough samples, the
/// short-period terms cancel and the result agrees with Brouwer's mean elements to
/// second order in J2 (plus the drift of the secular and long-period terms over the
/// span). The eccentricity and node enter as the vectors `e (cos, sin)(w+W)` and
/// `sin(i/2) (cos, sin) W`, so circular and equatorial orbits average correctly.
pub fn average_osculating_elements(
    samples: &[(f64, KeplerianElements)],
) -> Result<AveragedElements> {
    const CTX: &str = "numerical averaging";
    if samples.len() < 3 {
        return Err(ApsisError::invalid(
            CTX,
            "samples",
            samples.len(),
            "need at least 3",
        ));
    }
    let mut acc = [0.0; 5];
    for (idx, pair) in samples.windows(2).enumerate() {
        let (t0, e0) = &pair[0];
        let (t1, e1) = &pair[1];
        let dt = t1 - t0;
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(ApsisError::invalid(
                CTX,
                format!("samples[{}].t_s", idx + 1),
                t1,
                "times must increase strictly",
            ));
        }
        let v0 = average_vector(e0);
        let v1 = average_vector(e1);
        for j in 0..5 {
            acc[j] += 0.5 * dt * (v0[j] + v1[j]);
        }
    }
    let span_s = samples[samples.len() - 1].0 - samples[0].0;
    let m: Vec<f64> = acc.iter().map(|s| s / span_s).collect();
    let ecc = m[1].hypot(m[2]);
    let s = m[3].hypot(m[4]).min(1.0);
    let raan = if s == 0.0 { 0.0 } else { m[4].atan2(m[3]) };
    let lon_peri = if ecc == 0.0 { raan } else { m[2].atan2(m[1]) };
    Ok(AveragedElements {
        sma_km: m[0],
        ecc,
        inc_rad: 2.0 * s.asin(),
        raan_rad: wrap_two_pi(raan),
        argp_rad: wrap_two_pi(lon_peri - raan),
        span_s,
    })
}

fn average_vector(el: &KeplerianElements) -> [f64; 5] {
    let lon_peri = el.raan_rad + el.argp_rad;
    let s = (0.5 * el.inc_rad).sin();
    [
        el.sma_km,
        el.ecc * lon_peri.cos(),
        el.ecc * lon_peri.sin(),
        s * el.raan_rad.cos(),
        s * el.raan_rad.sin(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A mean state of a LEO-like orbit in `Re` (a = 1.1 Re, e = 0.01).
    const MEAN: MeanRe = MeanRe {
        a: 1.1,
        e: 0.01,
        inc: 0.9,
        raan: 0.3,
        w: 1.2,
        m: 2.0,
    };

    #[test]
    fn without_j2_there_are_no_short_period_terms() {
        // Every term carries gamma2 = J2 / (2 a^2): at J2 = 0 the osculating
        // semi-major axis is the mean one and the mean longitude is raan + w + M.
        let sp = short_period(0.0, &MEAN).unwrap();
        assert_eq!(sp.a_osc, MEAN.a);
        assert_eq!((sp.de, sp.di, sp.draan, sp.e_dl), (0.0, 0.0, 0.0, 0.0));
        assert_eq!(sp.lgh, MEAN.raan + MEAN.w + MEAN.m);
    }

    #[test]
    fn recombining_no_corrections_gives_back_the_mean_elements() {
        let none = ShortPeriod {
            a_osc: MEAN.a,
            de: 0.0,
            di: 0.0,
            draan: 0.0,
            lgh: MEAN.raan + MEAN.w + MEAN.m,
            e_dl: 0.0,
        };
        let o = recombine(&MEAN, &none, 6378.0);
        assert!((o.sma_km - 1.1 * 6378.0).abs() < 1e-9);
        assert!((o.ecc - MEAN.e).abs() < 1e-15);
        assert!((o.inc_rad - MEAN.inc).abs() < 1e-14);
        assert!((o.raan_rad - MEAN.raan).abs() < 1e-14);
        assert!((o.argp_rad - MEAN.w).abs() < 1e-13);
        assert!((o.mean_anomaly_rad - MEAN.m).abs() < 1e-14);
    }
}
