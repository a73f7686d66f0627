//! Jacchia-Roberts thermospheric density, as implemented in NASA GMAT.
//!
//! Jacchia's 1970 model (L. G. Jacchia, *New static models of the thermosphere and
//! exosphere with empirical temperature profiles*, SAO Special Report 313, 1970) gives
//! density from an empirical temperature profile that rises from `T0 = 183 K` at 90 km to
//! an exospheric temperature `T_inf`. C. E. Roberts (*An analytic model for upper
//! atmosphere densities based upon Jacchia's 1970 models*, Celestial Mechanics 4, 1971)
//! integrated the diffusion equation in closed form, which is what is coded here,
//! following GMAT's `src/base/solarsys/JacchiaRobertsAtmosphere.cpp` (R2026a, derived from
//! the GTDS/Swingby code) and Vallado, *Fundamentals of Astrodynamics and Applications*,
//! 3rd ed., section 8.6.3.
//!
//! ## Steps (all as in GMAT)
//! 1. Nightly minimum global exospheric temperature from the solar flux:
//!    `Tc = 379 + 3.24 F10.7A + 1.3 (F10.7 - F10.7A)` K.
//! 2. Diurnal variation (Jacchia 1970 eq. 16-17): with the Sun declination `delta`, the
//!    geodetic latitude `phi` and the hour angle `H` of the spacecraft from the Sun,
//!    `theta = |phi + delta|/2`, `eta = |phi - delta|/2`,
//!    `tau = H - 37 deg + 6 deg sin(H + 43 deg)` (wrapped to [-pi, pi]),
//!    `T1 = Tc (1 + 0.3 (sin^2.2 theta + cos^3(tau/2) (cos^2.2 eta - sin^2.2 theta)))`.
//! 3. Geomagnetic heating: `T_inf = T1 + 28 Kp + 0.03 exp(Kp)` at and above 200 km,
//!    `T_inf = T1 + 14 Kp + 0.02 exp(Kp)` below 200 km.
//! 4. Inflection temperature at 125 km:
//!    `Tx = 371.6678 + 0.0518806 T_inf - 294.3505 exp(-0.00216222 T_inf)`.
//! 5. Local temperature (Roberts eqs. 4 and 6): a quartic in height below 125 km, an
//!    exponential approach to `T_inf` above, with the polar radius `Rp` in the geometry.
//! 6. Density: `rho_125` (100-125 km, Roberts eqs. 11-13: partial fractions over the four
//!    roots of the temperature quartic) or `rho_high` (125-2500 km, Roberts eqs. 20-23:
//!    a sum over N2, Ar, He, O2, O, plus H above 500 km; helium gets the seasonal-latitudinal
//!    factor and the thermal-diffusion exponent -0.38).
//! 7. Corrections `10^(geomagnetic + semiannual + seasonal-latitudinal)` (Jacchia 1970/71):
//!    geomagnetic `0.012 Kp + 1.2e-5 exp(Kp)` below 200 km only; semiannual and
//!    seasonal-latitudinal driven by the UTC day count `d = (MJD_GMAT - 6204.5)/365.2422`,
//!    where `MJD_GMAT = JD_UTC - 2430000` (GMAT's ModJulian, with GMAT's UTC: see below).
//!
//! ## Inputs exactly as GMAT forms them (see `/work/shared/reference/jacchia_roberts/README.md`)
//! - geodetic height and latitude on GMAT's Earth ellipsoid (6378.1363 km, f = 0.0033527) of
//!   the Earth-fixed position;
//! - polar radius `Rp = 6356.75232242699` km inside the formulas (`Earth.GetPolarRadius()`,
//!   set by `SetCentralBody`, not the 6356.766 km constructor default);
//! - the Sun vector in EarthMJ2000Eq: the declination is `atan2(z, hypot(x, y))` of it and
//!   the hour angle is measured between the EarthMJ2000Eq x-y projections of the spacecraft
//!   and the Sun (the GMAT code says "TOD", but GMAT passes MJ2000Eq);
//! - branches: height <= 100 km is refused (GMAT throws "not available for altitudes below
//!   100 km"), (100, 125] km uses `rho_125`, (125, 2500] km uses `rho_high`, above 2500 km
//!   the density is 0;
//! - time: GMAT converts its A.1 epoch to "UTC" with `A1Mjd::ToUtcMjd`, whose analytic
//!   leap-second fit lags true UTC by 11 s in 2022-2023 and 12 s from late 2023; that day
//!   count drives the corrections and the space-weather lookup. apsis reproduces it
//!   ([`jr_utc_mjd_gmat_days`]); the effect is below 1e-6 in density.
//!
//! Deviations from GMAT's arithmetic (validated in `tests/jacchia_roberts_gmat.rs`):
//! - `(T_inf - T)/(T_inf - Tx)` is kept as the exponential factor of Roberts eq. 6 instead
//!   of being re-formed by subtraction; GMAT's subtraction loses digits where the profile is
//!   nearly isothermal (~5e-7 relative in density at 1200 km with F10.7 = 70; near 2500 km
//!   the subtraction form makes the density rise by 4e-5 over a 0.5 km climb at 2495 km);
//! - the hour angle uses `atan2(cross, dot)` instead of `sign(cross) acos(dot)`, so the
//!   configurations where GMAT throws "denominator is too close to 0.0" (spacecraft exactly
//!   in the Sun's meridian plane or over the pole) get a continuous value;
//! - the helium factor uses `signum(delta) = 0` at `delta = 0`, where GMAT computes 0/0;
//! - the complex root pair of the deflated quadratic is taken in closed form (GMAT iterates
//!   Newton on it).
//!
//! Note that GMAT's model is discontinuous at 200 km (the `T_inf` coefficients and the
//! geomagnetic correction switch; density steps of a few percent) and at 500 km (hydrogen
//! is added; up to ~6 %); apsis keeps those branches exactly as GMAT has them.
//!
//! Densities inside the formulas are g/cm^3 (GTDS heritage); the public output is kg/m^3
//! (1 g/cm^3 = 1000 kg/m^3, GMAT's `1.0e3 *` in `Density`).

use std::f64::consts::PI;

use hifitime::Epoch;
use nalgebra::Vector3;

use super::{AtmosphereInput, AtmosphereModel};
use crate::dynamics::spaceweather::{FluxIndices, FluxSource};
use crate::frames::geodetic::GMAT_EARTH;
use crate::{ApsisError, Result};

const MODEL: &str = "Jacchia-Roberts";

/// Temperature at 90 km, K (`TZERO`).
const T0_K: f64 = 183.0;
/// Gravity at the surface as used by the GTDS/GMAT model, m/s^2 (`G_ZERO`).
const G0_MS2: f64 = 9.80665;
/// Gas constant, J/(K mol), GTDS value (`GAS_CON`).
const GAS_CONSTANT: f64 = 8.31432;
/// Avogadro's number, GTDS value (`AVOGADRO`).
const AVOGADRO: f64 = 6.022045e23;

/// Temperature quartic below 125 km, coefficients of h^0..h^4 (`CON_C`), Roberts eq. 4.
const CON_C: [f64; 5] = [-89_284_375.0, 3_542_400.0, -52_687.5, 340.5, -0.8];
/// Normalisation of the quartic, `(125 - 90)^4 = 1500625` km^4.
const QUARTIC_SCALE: f64 = 1_500_625.0;
/// Polynomial in T_inf of the temperature-gradient term above 125 km (`CON_L`).
const CON_L: [f64; 5] = [
    0.103_144_5e5,
    0.234_123_0e1,
    0.157_920_2e-2,
    -0.125_248_7e-5,
    0.246_270_8e-9,
];
/// `T(100 km) = Tx + OMEGA (Tx - T0)` (`OMEGA`).
const OMEGA: f64 = -0.945_855_89;
/// Density at 100 km, polynomial in T_inf (`ZETA_CON`), g/cm^3.
const ZETA_CON: [f64; 7] = [
    0.198_554_9e-10,
    -0.183_349_0e-14,
    0.171_173_5e-17,
    -0.102_147_4e-20,
    0.372_789_4e-24,
    -0.773_411_0e-28,
    0.702_694_2e-32,
];
/// Molecular masses, g/mol: N2, Ar, He, O2, O, H (`MOL_MASS`).
const MOL_MASS: [f64; 6] = [28.0134, 39.948, 4.0026, 31.9988, 15.9994, 1.00797];
/// Sea-level volume fractions of N2, Ar, He, O2, O used at 100 km (`NUM_DENS`).
const NUM_DENS: [f64; 5] = [0.78110, 0.93432e-2, 0.61471e-5, 0.161778, 0.95544e-1];
/// log10 of the number density (cm^-3) at 125 km of N2, Ar, He, O2, O as polynomials in
/// T_inf (`CON_DEN`), Roberts eq. 22.
const CON_DEN: [[f64; 7]; 5] = [
    [
        0.109_315_5e2,
        0.118_678_3e-2,
        -0.167_734_1e-5,
        0.142_022_8e-8,
        -0.713_978_5e-12,
        0.196_971_5e-15,
        -0.229_618_2e-19,
    ],
    [
        0.804_940_5e1,
        0.238_282_2e-2,
        -0.339_136_6e-5,
        0.290_971_4e-8,
        -0.148_170_2e-11,
        0.412_760_0e-15,
        -0.483_746_1e-19,
    ],
    [
        0.764_688_6e1,
        -0.438_348_6e-3,
        0.469_431_9e-6,
        -0.289_488_6e-9,
        0.945_198_9e-13,
        -0.127_083_8e-16,
        0.0,
    ],
    [
        0.992_423_7e1,
        0.160_031_1e-2,
        -0.227_476_1e-5,
        0.193_845_4e-8,
        -0.978_218_3e-12,
        0.269_845_0e-15,
        -0.313_180_8e-19,
    ],
    [
        0.109_708_3e2,
        0.611_874_2e-4,
        -0.116_500_3e-6,
        0.923_935_4e-10,
        -0.349_073_9e-13,
        0.511_629_8e-17,
        0.0,
    ],
];
const HELIUM: usize = 2;
const HYDROGEN: usize = 5;

/// Lowest height accepted, km (GMAT throws at or below it).
pub const MIN_HEIGHT_KM: f64 = 100.0;
/// Boundary between the `rho_125` and `rho_high` branches, km.
const MID_HEIGHT_KM: f64 = 125.0;
/// Above this the model returns 0, km.
pub const MAX_HEIGHT_KM: f64 = 2500.0;
/// MJD minus GMAT's ModJulian, days: (JD - 2400000.5) - (JD - 2430000). Applied to the
/// MJD directly (never through a JD, whose f64 resolution is only 40 microseconds).
const MJD_MINUS_GMAT_MJD_DAYS: f64 = 29_999.5;

/// Evaluates a polynomial with coefficients of increasing power (Horner).
fn horner(coefficients: &[f64], x: f64) -> f64 {
    coefficients.iter().rev().fold(0.0, |acc, c| acc * x + c)
}

/// Everything the density formulas need at one point, in GMAT's units.
#[derive(Debug, Clone, Copy)]
pub struct JacchiaRobertsPoint {
    /// Geodetic height on GMAT's Earth ellipsoid, km.
    pub height_km: f64,
    /// Geodetic latitude, rad.
    pub latitude_rad: f64,
    /// Spacecraft position in EarthMJ2000Eq, km (only its x-y projection is used).
    pub position_eme2000_km: Vector3<f64>,
    /// Sun position in EarthMJ2000Eq, km (direction only).
    pub sun_eme2000_km: Vector3<f64>,
    /// The UTC day count of the semiannual and seasonal-latitudinal corrections, as
    /// GMAT's ModJulian (JD - 2430000), days. GMAT uses [`jr_utc_mjd_gmat_days`].
    pub utc_mjd_gmat_days: f64,
}

/// GMAT's A.1 - TAI offset, s (`GmatTimeConstants::A1_TAI_OFFSET`).
const A1_MINUS_TAI_S: f64 = 0.0343817;
/// TAI - A.1 constant inside GMAT's analytic A.1 - UTC fit, s (`GetA1UtcDiffAnalytic`).
const A1_UTC_FIT_TAI_MINUS_A1_S: f64 = 0.034_378_051_757_811_2;
const SECONDS_PER_DAY: f64 = 86_400.0;

/// True UTC as GMAT's ModJulian (JD - 2430000), days.
pub fn utc_mjd_gmat_days(epoch: Epoch) -> f64 {
    epoch.to_mjd_utc_days() - MJD_MINUS_GMAT_MJD_DAYS
}

/// GMAT's A.1 ModJulian (JD_A1 - 2430000), days: A.1 = TAI + 0.0343817 s.
pub fn a1_mjd_gmat_days(epoch: Epoch) -> f64 {
    epoch.to_mjd_tai_days() - MJD_MINUS_GMAT_MJD_DAYS + A1_MINUS_TAI_S / SECONDS_PER_DAY
}

/// GMAT's `A1Mjd::GetA1UtcDiffAnalytic`: A.1 - UTC in seconds from a straight-line fit
/// of the leap seconds (Swingby heritage), `floor(-9.24696 + 0.001925 round(mjd)) +
/// 0.0343780517578112`, with `mjd` GMAT's ModJulian.
fn gmat_a1_minus_utc_analytic_s(mjd_gmat_days: f64) -> f64 {
    (-9.24696 + 0.001925 * (mjd_gmat_days + 0.5).floor()).floor() + A1_UTC_FIT_TAI_MINUS_A1_S
}

/// The "UTC" ModJulian that GMAT's JR actually uses, days (JD - 2430000).
///
/// `JacchiaRobertsAtmosphere::Density` converts its A.1 epoch with `A1Mjd::ToUtcMjd`,
/// which does not read the leap-second file: it uses the analytic fit
/// `GetA1UtcDiffAnalytic`. That fit gives A.1 - UTC = 48.034 s in 2022-2023
/// (true: 37.034 s) and 49.034 s from GMAT ModJulian 30258.5 (2023-11-10 0h), so GMAT's JR
/// runs its semiannual and seasonal-latitudinal terms, and its space-weather lookup, 11 s
/// (12 s from late 2023) behind true UTC. The effect on density is below 1e-6 relative;
/// it is reproduced here so that apsis matches GMAT to rounding. `ToUtcMjd` re-evaluates
/// the offset at the shifted time up to twice, as here.
pub fn jr_utc_mjd_gmat_days(epoch: Epoch) -> f64 {
    let a1 = a1_mjd_gmat_days(epoch);
    let d1 = gmat_a1_minus_utc_analytic_s(a1);
    let mut utc = a1 - d1 / SECONDS_PER_DAY;
    let d2 = gmat_a1_minus_utc_analytic_s(utc);
    if d2 != d1 {
        utc = a1 - d2 / SECONDS_PER_DAY;
        let d3 = gmat_a1_minus_utc_analytic_s(utc);
        if d3 != d2 {
            utc = a1 - d3 / SECONDS_PER_DAY;
        }
    }
    utc
}

/// The temperature profile at one height: `T_inf`, `Tx`, the local temperature and the
/// `CON_L` polynomial (GMAT's members `t_infinity`, `tx`, `sum`).
#[derive(Debug, Clone, Copy)]
struct Profile {
    t_inf_k: f64,
    tx_k: f64,
    local_k: f64,
    con_l_sum: f64,
    /// `(T_inf - T) / (T_inf - Tx)` above 125 km (1 at and below). GMAT forms it by
    /// subtracting `T` from `T_inf`, which loses up to half the digits near 2500 km where
    /// `T_inf - T` is ~1e-8 K; keeping the exponential factor itself is the same quantity
    /// without that cancellation.
    excess_ratio: f64,
}

/// Sun- and position-dependent part of the temperature, computed once per call.
#[derive(Debug, Clone, Copy)]
struct Diurnal {
    /// `T1`, K.
    t1_k: f64,
    kp: f64,
}

impl Diurnal {
    fn new(point: &JacchiaRobertsPoint, sun_dec_rad: f64, flux: &FluxIndices) -> Self {
        let tc_k = 379.0 + 3.24 * flux.f107a_sfu + 1.3 * (flux.f107_sfu - flux.f107a_sfu);
        let r = &point.position_eme2000_km;
        let s = &point.sun_eme2000_km;
        // Hour angle: signed angle from the Sun's to the spacecraft's projection on the
        // EarthMJ2000Eq equator, positive east of the Sun (GMAT's sign(cross) acos(dot)).
        let hour_angle = (s.x * r.y - s.y * r.x).atan2(s.x * r.x + s.y * r.y);
        let theta = 0.5 * (point.latitude_rad + sun_dec_rad).abs();
        let eta = 0.5 * (point.latitude_rad - sun_dec_rad).abs();
        let mut tau = hour_angle - 0.645_771_823_25
            + 0.104_719_755_12 * (hour_angle + 0.750_491_578_36).sin();
        if tau < -PI {
            tau += 2.0 * PI;
        } else if tau > PI {
            tau -= 2.0 * PI;
        }
        let th22 = theta.sin().powf(2.2);
        let t1_k =
            tc_k * (1.0 + 0.3 * (th22 + (0.5 * tau).cos().powi(3) * (eta.cos().powf(2.2) - th22)));
        Self { t1_k, kp: flux.kp }
    }

    /// GMAT's `exotherm`: temperature profile evaluated at `height_km`.
    fn profile(&self, height_km: f64, polar_radius_km: f64) -> Profile {
        let exp_kp = self.kp.exp();
        let t_inf_k = if height_km < 200.0 {
            self.t1_k + 14.0 * self.kp + 0.02 * exp_kp
        } else {
            self.t1_k + 28.0 * self.kp + 0.03 * exp_kp
        };
        let tx_k = 371.6678 + 0.0518806 * t_inf_k - 294.3505 * (-0.00216222 * t_inf_k).exp();
        let con_l_sum = horner(&CON_L, t_inf_k);
        let (local_k, excess_ratio) = if height_km < MID_HEIGHT_KM {
            (
                tx_k + (tx_k - T0_K) * horner(&CON_C, height_km) / QUARTIC_SCALE,
                1.0,
            )
        } else if height_km > MID_HEIGHT_KM {
            // Roberts eq. 6: T = T_inf - (T_inf - Tx) exp(...).
            let ratio = (-(tx_k - T0_K) / (t_inf_k - tx_k) * (height_km - MID_HEIGHT_KM) / 35.0
                * con_l_sum
                / (polar_radius_km + height_km))
                .exp();
            (t_inf_k - (t_inf_k - tx_k) * ratio, ratio)
        } else {
            (tx_k, 1.0)
        };
        Profile {
            t_inf_k,
            tx_k,
            local_k,
            con_l_sum,
            excess_ratio,
        }
    }
}

/// Roots of the temperature quartic `c*(z) = CON_C(z) + 1500625 Tx/(Tx - T0)`: two real
/// roots near 125 and 200 km and a complex pair `x +- i y`.
#[derive(Debug, Clone, Copy)]
struct QuarticRoots {
    root1: f64,
    root2: f64,
    x: f64,
    y: f64,
}

/// Newton's method on a real polynomial (increasing powers), as GMAT's `roots` does for
/// a real start: relative step below 1e-14.
fn newton_real_root(coefficients: &[f64], start: f64) -> Result<f64> {
    const MAX_ITERATIONS: usize = 100;
    let mut z = start;
    for _ in 0..MAX_ITERATIONS {
        let (mut p, mut dp) = (0.0, 0.0);
        for c in coefficients.iter().rev() {
            dp = dp * z + p;
            p = p * z + c;
        }
        let next = z - p / dp;
        let converged = ((next - z) / z).abs() <= 1.0e-14;
        z = next;
        if !z.is_finite() {
            break;
        }
        if converged {
            return Ok(z);
        }
    }
    Err(ApsisError::Model {
        model: MODEL.into(),
        reason: format!(
            "Newton iteration on the temperature quartic did not converge from {start} km"
        ),
    })
}

/// Synthetic division by `(z - root)`: returns the quotient (one degree lower).
fn deflate<const N: usize, const M: usize>(c: &[f64; N], root: f64) -> [f64; M] {
    let mut q = [0.0; M];
    let mut carry = c[N - 1];
    for i in (0..M).rev() {
        q[i] = carry;
        carry = c[i] + carry * root;
    }
    q
}

impl QuarticRoots {
    fn new(tx_k: f64) -> Result<Self> {
        let mut c_star = CON_C;
        c_star[0] += QUARTIC_SCALE * tx_k / (tx_k - T0_K);
        let root1 = newton_real_root(&c_star, 125.0)?;
        let cubic: [f64; 4] = deflate(&c_star, root1);
        let root2 = newton_real_root(&cubic, 200.0)?;
        let quadratic: [f64; 3] = deflate(&cubic, root2);
        let [c0, c1, c2] = quadratic;
        let discriminant = 4.0 * c0 * c2 - c1 * c1;
        if discriminant <= 0.0 {
            return Err(ApsisError::Model {
                model: MODEL.into(),
                reason: format!("temperature quartic has no complex root pair (Tx = {tx_k} K)"),
            });
        }
        Ok(Self {
            root1,
            root2,
            x: -c1 / (2.0 * c2),
            y: discriminant.sqrt() / (2.0 * c2.abs()),
        })
    }
}

/// Density between 100 and 125 km, g/cm^3 (GMAT `rho_125`, Roberts eqs. 11-13).
fn rho_125(height_km: f64, profile: &Profile, rp: f64) -> Result<f64> {
    let roots = QuarticRoots::new(profile.tx_k)?;
    let (r1, r2, x, y) = (roots.root1, roots.root2, roots.x, roots.y);
    let rp2 = rp * rp;
    let rho_prime = horner(&ZETA_CON, profile.t_inf_k);
    let t_100 = profile.tx_k + OMEGA * (profile.tx_k - T0_K);

    let roots_2 = x * x + y * y;
    let x_star = -2.0 * r1 * r2 * rp * (rp2 + 2.0 * rp * x + roots_2);
    let v = (rp + r1) * (rp + r2) * (rp2 + 2.0 * rp * x + roots_2);
    let u1 = (r1 - r2) * (r1 + rp) * (r1 + rp) * (r1 * r1 - 2.0 * r1 * x + roots_2);
    let u2 = (r1 - r2) * (r2 + rp) * (r2 + rp) * (r2 * r2 - 2.0 * r2 * x + roots_2);
    let w1 = r1 * r2 * rp * (rp + r1) * (rp + roots_2 / r1);
    let w2 = r1 * r2 * rp * (rp + r2) * (rp + roots_2 / r2);

    // Partial-fraction powers of the f3 function and factors of f4.
    let q2 = 1.0 / u1;
    let q3 = -1.0 / u2;
    let q5 = 1.0 / v;
    let q4 = (1.0 + w1 * q2 + w2 * q3 + r1 * r2 * (rp2 - roots_2) * q5) / x_star;
    let q1 = -2.0 * q4 - q3 - q2;
    let q6 = -q5 - 2.0 * (x + rp) * q4 - (r2 + rp) * q3 - (r1 + rp) * q2;

    let h = height_km;
    let log_f3 = q1 * ((h + rp) / (100.0 + rp)).ln()
        + q2 * ((h - r1) / (100.0 - r1)).ln()
        + q3 * ((h - r2) / (100.0 - r2)).ln()
        + q4 * ((h * h - 2.0 * x * h + roots_2) / (1.0e4 - 200.0 * x + roots_2)).ln();
    let f4 = (h - 100.0) * q5 / ((h + rp) * (100.0 + rp))
        + q6 * (y * (h - 100.0) / (y * y + (h - x) * (100.0 - x))).atan() / y;

    let factor_k =
        -QUARTIC_SCALE * G0_MS2 * rp2 / (GAS_CONSTANT * CON_C[4] * (profile.tx_k - T0_K));
    let mut rho_sum = 0.0;
    for i in 0..5 {
        let mut rho_i = MOL_MASS[i] * NUM_DENS[i] * (MOL_MASS[i] * factor_k * (f4 + log_f3)).exp();
        if i == HELIUM {
            rho_i *= (t_100 / profile.local_k).powf(-0.38);
        }
        rho_sum += rho_i;
    }
    Ok(rho_sum * rho_prime * t_100 / profile.local_k)
}

/// The seasonal-latitudinal factor of the helium number density (Jacchia 1970), `10^(4.9914
/// |delta| (sin^3(pi/4 - phi sign(delta)/2) - 0.35355) / pi)` with the Sun declination
/// `delta` and the geodetic latitude `phi`.
fn helium_bulge(sun_dec_rad: f64, lat_rad: f64) -> f64 {
    let sign_dec = if sun_dec_rad == 0.0 {
        0.0
    } else {
        sun_dec_rad.signum()
    };
    let bulge = 4.9914
        * sun_dec_rad.abs()
        * ((0.25 * PI - 0.5 * lat_rad * sign_dec).sin().powi(3) - 0.35355)
        / PI;
    10f64.powf(bulge)
}

/// Density between 125 and 2500 km, g/cm^3 (GMAT `rho_high`, Roberts eqs. 20-23), with
/// the helium term multiplied by `helium_factor` ([`helium_bulge`]).
fn rho_high(
    height_km: f64,
    profile: &Profile,
    profile_500: &Profile,
    helium_factor: f64,
    rp: f64,
) -> f64 {
    let (t_inf, tx, t) = (profile.t_inf_k, profile.tx_k, profile.local_k);
    let t_500_k = profile_500.local_k;
    let polar_125 = rp + MID_HEIGHT_KM;
    // Common part of the diffusion exponent gamma_i = M_i * gamma_per_mass.
    let gamma_per_mass = 35.0 * G0_MS2 * rp * rp * (t_inf - tx)
        / (GAS_CONSTANT * profile.con_l_sum * t_inf * (tx - T0_K) * polar_125);
    let mut rho = 0.0;
    for i in 0..5 {
        let d_i = 10f64.powf(horner(&CON_DEN[i], t_inf)) / AVOGADRO;
        let gamma = MOL_MASS[i] * gamma_per_mass;
        let mut exponent = 1.0 + gamma;
        let mut f = 1.0;
        if i == HELIUM {
            // Thermal diffusion of helium and its seasonal-latitudinal bulge (Jacchia 1970).
            exponent -= 0.38;
            f = helium_factor;
        }
        rho += f * MOL_MASS[i] * d_i * (tx / t).powf(exponent) * profile.excess_ratio.powf(gamma);
    }
    if height_km > 500.0 {
        let gamma = MOL_MASS[HYDROGEN] * gamma_per_mass;
        let log_t500 = t_500_k.log10();
        rho += MOL_MASS[HYDROGEN]
            * 10f64.powf(73.13 - (39.4 - 5.5 * log_t500) * log_t500)
            * (t_500_k / t).powf(1.0 + gamma)
            // (T_inf - T) / (T_inf - T_500); both profiles share T_inf and Tx above 500 km.
            * (profile.excess_ratio / profile_500.excess_ratio).powf(gamma)
            / AVOGADRO;
    }
    rho
}

/// `10^(geomagnetic + semiannual + seasonal-latitudinal)` (GMAT `rho_cor`).
fn correction_factor(height_km: f64, utc_mjd_gmat_days: f64, lat_rad: f64, kp: f64) -> f64 {
    let h = height_km;
    let geomagnetic = if h < 200.0 {
        0.012 * kp + 0.000012 * kp.exp()
    } else {
        0.0
    };
    // Semiannual variation.
    let f = semiannual_amplitude(h);
    let day_58 = (utc_mjd_gmat_days - 6204.5) / 365.2422;
    let tau_sa =
        day_58 + 0.09544 * ((0.5 * (1.0 + (2.0 * PI * day_58 + 6.035).sin())).powf(1.65) - 0.5);
    let alpha = (4.0 * PI * tau_sa + 4.259).sin();
    let g = 0.02835 + (0.3817 + 0.17829 * (2.0 * PI * tau_sa + 4.137).sin()) * alpha;
    let semiannual = f * g;
    // Seasonal-latitudinal variation of the lower thermosphere.
    let sin_lat = lat_rad.sin();
    let eta_lat = (2.0 * PI * day_58 + 1.72).sin() * sin_lat * sin_lat.abs();
    let seasonal = seasonal_amplitude(h) * eta_lat;
    10f64.powf(geomagnetic + semiannual + seasonal)
}

/// Height factor `F(h) = (5.876e-7 h^2.331 + 0.06328) exp(-0.002868 h)` of the semiannual
/// variation `log10 rho += F(h) G(t)` (positive).
fn semiannual_amplitude(height_km: f64) -> f64 {
    (5.876e-7 * height_km.powf(2.331) + 0.06328) * (-0.002868 * height_km).exp()
}

/// Height factor `0.014 (h - 90) exp(-0.0013 (h - 90)^2)` of the seasonal-latitudinal
/// variation, which multiplies `sin(2 pi d + 1.72) sin(phi) |sin(phi)|` (in [-1, 1]).
fn seasonal_amplitude(height_km: f64) -> f64 {
    let dh = height_km - 90.0;
    0.014 * dh * (-0.0013 * dh * dh).exp()
}

/// Largest semiannual `G(t) = 0.02835 + (0.3817 + 0.17829 sin(2 pi tau + 4.137)) sin(4 pi
/// tau + 4.259)`: each sine at most 1 in magnitude.
const SEMIANNUAL_G_MAX: f64 = 0.02835 + 0.3817 + 0.17829;
/// Least exospheric temperature of the model, K (`Tc` at vanishing fluxes, diurnal bracket 0,
/// Kp 0), where the envelope's temperature range starts.
const ENVELOPE_T_MIN_K: f64 = 379.0;
/// Temperature step of the envelope's grid, K.
const ENVELOPE_T_STEP_K: f64 = 2.0;
/// Largest absolute Sun declination, rad (the obliquity, 23.44 deg, rounded up).
const SUN_DECLINATION_MAX_RAD: f64 = 23.5 * PI / 180.0;

/// The Jacchia-Roberts atmosphere with its flux source.
#[derive(Debug, Clone)]
pub struct JacchiaRoberts {
    /// Where F10.7, F10.7A and Kp come from.
    pub flux: FluxSource,
    /// Polar radius used inside the formulas, km (GMAT: `Earth.GetPolarRadius()`).
    pub polar_radius_km: f64,
}

impl JacchiaRoberts {
    /// JR with GMAT's Earth polar radius, 6356.75232242699 km.
    pub fn new(flux: FluxSource) -> Self {
        Self {
            flux,
            polar_radius_km: GMAT_EARTH.polar_radius_km(),
        }
    }

    /// An upper envelope of the density, kg/m^3: at least the density at any point of
    /// geodetic height `height_km` (at least 200 km) at any epoch, Sun position and
    /// latitude, with the flux source's indices anywhere at or below
    /// [`FluxSource::upper_envelope_indices`]. Each step of the model (module docs) is
    /// taken at its largest:
    /// 1. `Tc = 379 + 1.94 F10.7A + 1.3 F10.7` rises with both fluxes: each at its maximum;
    /// 2. the diurnal bracket `sin^2.2 theta + c (cos^2.2 eta - sin^2.2 theta)` with
    ///    `c = cos^3(tau/2)` in [0, 1] (`|tau| <= pi`) is a convex combination of two
    ///    numbers at most 1: `T1 <= 1.3 Tc`;
    /// 3. the geomagnetic heating rises with Kp: at the largest Kp;
    /// 4. `T_inf` lies between 379 K (`Tc` with fluxes near 0 and a bracket of 0) and that
    ///    largest value; the density at a fixed height is not monotone in `T_inf` (the
    ///    hottest profiles cross near 300 km, hydrogen thins as the exosphere warms), so
    ///    its maximum over that range is taken on a grid of [`ENVELOPE_T_STEP_K`] and
    ///    raised by the largest ratio of neighbouring grid values (how far a smooth
    ///    function can climb within one step);
    /// 5. the helium bulge is at most `10^(4.9914 delta_max (1 - 0.35355) / pi)` (the
    ///    sine cubed at most 1, `|delta| <= 23.5 deg`), applied to helium only;
    /// 6. the corrections: semiannual at most `F(h) G_max`, seasonal-latitudinal at most
    ///    its height factor.
    ///
    /// The envelope falls with height on each side of 500 km, where the model adds its
    /// hydrogen term (tests), so its larger value at `height_km` and just above 500 km
    /// (when `height_km` is below) bounds the density at every height above `height_km`.
    pub fn upper_envelope_kg_m3(&self, height_km: f64) -> Result<f64> {
        let at = self.envelope_at_height_kg_m3(height_km)?;
        if height_km <= 500.0 {
            Ok(at.max(self.envelope_at_height_kg_m3(500.0 + 1e-9)?))
        } else {
            Ok(at)
        }
    }

    /// The envelope at one height (steps 1-6 of [`Self::upper_envelope_kg_m3`]), kg/m^3.
    fn envelope_at_height_kg_m3(&self, height_km: f64) -> Result<f64> {
        let flux = self.flux.upper_envelope_indices();
        flux.validate(MODEL)?;
        let h = height_km;
        if !(h.is_finite() && h >= 200.0) {
            return Err(ApsisError::Model {
                model: MODEL.into(),
                reason: format!(
                    "the density envelope is derived for heights of 200 km and more, not {h} km"
                ),
            });
        }
        if h > MAX_HEIGHT_KM {
            return Ok(0.0);
        }
        // Tc = 379 + 3.24 F107A + 1.3 (F107 - F107A), non-decreasing in each flux.
        let tc_k = 379.0 + (3.24 - 1.3) * flux.f107a_sfu + 1.3 * flux.f107_sfu;
        let exp_kp = flux.kp.exp();
        let t_inf_max_k = 1.3 * tc_k + 28.0 * flux.kp + 0.03 * exp_kp;
        let rp = self.polar_radius_km;
        let helium_max = 10f64.powf(4.9914 * SUN_DECLINATION_MAX_RAD * (1.0 - 0.35355) / PI);
        // The density at T_inf: a Diurnal of T1 = T_inf and Kp = 0 has exactly that T_inf.
        let rho_at = |t_inf_k: f64| {
            let d = Diurnal {
                t1_k: t_inf_k - 0.03,
                kp: 0.0,
            };
            rho_high(h, &d.profile(h, rp), &d.profile(500.0, rp), helium_max, rp)
        };
        let steps = ((t_inf_max_k - ENVELOPE_T_MIN_K) / ENVELOPE_T_STEP_K)
            .ceil()
            .max(1.0) as usize;
        let (mut best, mut climb, mut previous) = (0.0_f64, 1.0_f64, f64::NAN);
        for k in 0..=steps {
            let t = ENVELOPE_T_MIN_K + (t_inf_max_k - ENVELOPE_T_MIN_K) * k as f64 / steps as f64;
            let rho = rho_at(t);
            best = best.max(rho);
            if previous > 0.0 {
                climb = climb.max(rho / previous).max(previous / rho);
            }
            previous = rho;
        }
        let rho_g_cm3 = best * climb;
        let corrections =
            10f64.powf(semiannual_amplitude(h) * SEMIANNUAL_G_MAX + seasonal_amplitude(h));
        Ok(1.0e3 * rho_g_cm3 * corrections)
    }

    /// Density at a fully specified point with given flux indices, kg/m^3.
    ///
    /// Errors: height at or below 100 km, invalid flux indices or non-finite inputs.
    pub fn density_at(&self, point: &JacchiaRobertsPoint, flux: &FluxIndices) -> Result<f64> {
        flux.validate(MODEL)?;
        let h = point.height_km;
        if !h.is_finite() || !point.latitude_rad.is_finite() || !point.utc_mjd_gmat_days.is_finite()
        {
            return Err(ApsisError::Model {
                model: MODEL.into(),
                reason: format!(
                    "non-finite input: height {h} km, latitude {} rad, UTC ModJulian {}",
                    point.latitude_rad, point.utc_mjd_gmat_days
                ),
            });
        }
        if h <= MIN_HEIGHT_KM {
            return Err(ApsisError::Model {
                model: MODEL.into(),
                reason: format!(
                    "geodetic height {h:.6} km is at or below {MIN_HEIGHT_KM} km, where the model \
                     (as in GMAT) is not available"
                ),
            });
        }
        if h > MAX_HEIGHT_KM {
            return Ok(0.0);
        }
        let s = &point.sun_eme2000_km;
        let sun_dec_rad = s.z.atan2(s.x.hypot(s.y));
        let diurnal = Diurnal::new(point, sun_dec_rad, flux);
        let rp = self.polar_radius_km;
        let profile = diurnal.profile(h, rp);
        let rho_g_cm3 = if h <= MID_HEIGHT_KM {
            rho_125(h, &profile, rp)?
        } else {
            let profile_500 = diurnal.profile(500.0, rp);
            rho_high(
                h,
                &profile,
                &profile_500,
                helium_bulge(sun_dec_rad, point.latitude_rad),
                rp,
            )
        };
        let rho_g_cm3 =
            rho_g_cm3 * correction_factor(h, point.utc_mjd_gmat_days, point.latitude_rad, flux.kp);
        // g/cm^3 -> kg/m^3.
        let rho_kg_m3 = 1.0e3 * rho_g_cm3;
        if rho_kg_m3.is_finite() && rho_kg_m3 >= 0.0 {
            Ok(rho_kg_m3)
        } else {
            Err(ApsisError::Model {
                model: MODEL.into(),
                reason: format!(
                    "density {rho_kg_m3} at height {h} km is not a finite non-negative number"
                ),
            })
        }
    }
}

impl AtmosphereModel for JacchiaRoberts {
    fn name(&self) -> &str {
        MODEL
    }

    fn upper_envelope_kg_m3(&self, min_height_km: f64) -> Result<f64> {
        JacchiaRoberts::upper_envelope_kg_m3(self, min_height_km)
    }

    fn switching_function_count(&self) -> usize {
        self.flux.switching_function_count()
    }

    fn switching_functions(&self, epoch: Epoch, out: &mut Vec<f64>) {
        // The same time scale as the lookup in `density_kg_m3`.
        let t_mjd_utc = jr_utc_mjd_gmat_days(epoch) + MJD_MINUS_GMAT_MJD_DAYS;
        self.flux.switching_functions(t_mjd_utc, out);
    }

    fn density_kg_m3(&self, input: &AtmosphereInput) -> Result<f64> {
        // GMAT's JR time (A.1 minus the analytic A.1 - UTC), used for the corrections
        // and, as in GMAT's `SolarFluxReader::GetInputs`, for the space-weather lookup.
        let jr_utc_mjd_gmat = jr_utc_mjd_gmat_days(input.epoch);
        let jr_inputs_mjd_gmat = if input.inputs_epoch == input.epoch {
            jr_utc_mjd_gmat
        } else {
            jr_utc_mjd_gmat_days(input.inputs_epoch)
        };
        let flux = self.flux.jacchia_roberts_indices_at_mjd_utc(
            jr_inputs_mjd_gmat + MJD_MINUS_GMAT_MJD_DAYS,
            input.inputs_epoch,
        )?;
        let point = JacchiaRobertsPoint {
            height_km: input.geodetic.height_km,
            latitude_rad: input.geodetic.latitude_rad,
            position_eme2000_km: input.position_eme2000_km,
            sun_eme2000_km: input.sun_eme2000_km,
            utc_mjd_gmat_days: jr_utc_mjd_gmat,
        };
        self.density_at(&point, &flux)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn horner_order() {
        // 1 + 2x + 3x^2 at x = 2 is 17.
        assert_eq!(horner(&[1.0, 2.0, 3.0], 2.0), 17.0);
    }

    #[test]
    fn quartic_roots_are_roots() {
        // The four roots must reproduce the quartic: c*(z) = -0.8 (z-r1)(z-r2)((z-x)^2+y^2).
        let tx = 370.0;
        let r = QuarticRoots::new(tx).unwrap();
        let mut c_star = CON_C;
        c_star[0] += QUARTIC_SCALE * tx / (tx - T0_K);
        for z in [90.0, 110.0, 125.0, 150.0] {
            let direct = horner(&c_star, z);
            let product =
                CON_C[4] * (z - r.root1) * (z - r.root2) * ((z - r.x).powi(2) + r.y * r.y);
            assert!(
                ((direct - product) / direct).abs() < 1e-9,
                "{z}: {direct} vs {product}"
            );
        }
    }

    /// f64 resolution of an MJD near 60000 days is 7e-12 day (0.6 microsecond); allow a
    /// few ulps through hifitime's conversion and the offsets.
    const DAY_COUNT_TOLERANCE_DAYS: f64 = 3.0e-11;

    #[test]
    fn gmat_day_counts_match_reference() {
        // /work/shared/reference/jacchia_roberts/jr_sun_positions.csv, 2022-08-07T04:36:09Z:
        // epoch_a1_modjulian_gmat 29798.692199472010543, epoch_utc_modjulian_gmat
        // 29798.691770833334886.
        let epoch = Epoch::from_gregorian_utc_hms(2022, 8, 7, 4, 36, 9);
        assert!(
            (utc_mjd_gmat_days(epoch) - 29_798.691_770_833_335).abs() < DAY_COUNT_TOLERANCE_DAYS
        );
        assert!((a1_mjd_gmat_days(epoch) - 29_798.692_199_472_01).abs() < DAY_COUNT_TOLERANCE_DAYS);
    }

    #[test]
    fn gmat_analytic_a1_utc_offset() {
        // GMAT A1Mjd::GetA1UtcDiffAnalytic by hand: round(29798.69) = 29799,
        // -9.24696 + 0.001925 * 29799 = 48.11611 -> 48 s, + 0.0343780517578112 s.
        assert_eq!(
            gmat_a1_minus_utc_analytic_s(29_798.69),
            48.0 + A1_UTC_FIT_TAI_MINUS_A1_S
        );
        // JR time = A.1 - 48.034378 s, i.e. true UTC - 10.99999... s (A.1 - UTC = 37.0343817 s).
        let epoch = Epoch::from_gregorian_utc_hms(2022, 8, 7, 4, 36, 9);
        let lag_s = (utc_mjd_gmat_days(epoch) - jr_utc_mjd_gmat_days(epoch)) * SECONDS_PER_DAY;
        let expected_s = 48.0 + A1_UTC_FIT_TAI_MINUS_A1_S - 37.0 - A1_MINUS_TAI_S;
        assert!(
            (lag_s - expected_s).abs() < 3.0e-11 * SECONDS_PER_DAY,
            "{lag_s}"
        );
    }

    /// The upper envelope against the model itself: with the source's indices (each below
    /// its maximum), 20,000 points drawn over latitude, Sun declination (within the
    /// obliquity), hour angle, a 4-year span of the day count and heights of 200-1200 km
    /// never exceed the envelope at their height, and the envelope is at most 2.5x the
    /// largest point value at 400 km (it is not a loose figure: the point draw reaches
    /// the hot bulge, the semiannual maximum and the helium peak only separately).
    #[test]
    fn upper_envelope_holds_and_is_close() {
        use rand::{Rng, SeedableRng};
        let maxima = FluxIndices {
            f107_sfu: 350.0,
            f107a_sfu: 250.0,
            kp: 9.0,
        };
        let model = JacchiaRoberts::new(FluxSource::Constant(maxima));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
        let mut largest_400 = 0.0_f64;
        // The envelope above each whole kilometre (it bounds every height above it).
        let envelopes: Vec<f64> = (0..=1200)
            .map(|h| model.upper_envelope_kg_m3(f64::from(h).max(200.0)).unwrap())
            .collect();
        for i in 0..20_000 {
            let height_km = if i % 4 == 0 {
                400.0
            } else {
                rng.random_range(200.0..1200.0)
            };
            let lat = rng.random_range(-0.5 * PI..0.5 * PI);
            let h = rng.random_range(-PI..PI);
            let dec = rng.random_range(-1.0..1.0) * 23.44_f64.to_radians();
            let point = JacchiaRobertsPoint {
                height_km,
                latitude_rad: lat,
                position_eme2000_km: Vector3::new(h.cos(), h.sin(), 0.0) * 7000.0,
                sun_eme2000_km: Vector3::new(dec.cos(), 0.0, dec.sin()) * 1.5e8,
                utc_mjd_gmat_days: 29_000.0 + rng.random_range(0.0..1461.0),
            };
            let flux = FluxIndices {
                f107_sfu: maxima.f107_sfu * rng.random_range(0.2..1.0_f64).sqrt(),
                f107a_sfu: maxima.f107a_sfu * rng.random_range(0.2..1.0_f64).sqrt(),
                kp: maxima.kp * rng.random_range(0.0..1.0_f64).sqrt(),
            };
            let rho = model.density_at(&point, &flux).unwrap();
            let envelope = envelopes[height_km.floor() as usize];
            assert!(rho <= envelope, "{height_km} km: {rho} > {envelope}");
            if height_km == 400.0 {
                largest_400 = largest_400.max(rho);
            }
        }
        let envelope_400 = model.upper_envelope_kg_m3(400.0).unwrap();
        assert!(
            envelope_400 < 2.5 * largest_400,
            "{envelope_400} vs {largest_400}"
        );
    }

    /// The envelope at one height falls with height from 200 to 500 km and from just
    /// above 500 km (the hydrogen term starts there) to 2500 km, at the
    /// documented flux extremes and the bundled file's order of magnitude (5 km steps): what
    /// `upper_envelope_kg_m3` rests on.
    #[test]
    fn upper_envelope_falls_with_height() {
        for (f, fa, kp) in [
            (500.0, 500.0, 9.0),
            (350.0, 250.0, 9.0),
            (70.0, 70.0, 0.0),
            (1e-3, 1e-3, 0.0),
        ] {
            let model = JacchiaRoberts::new(FluxSource::constant(f, fa, kp).unwrap());
            for heights in [
                (40..=100).map(|k| f64::from(5 * k)).collect::<Vec<_>>(),
                std::iter::once(500.0 + 1e-9)
                    .chain((101..=500).map(|k| f64::from(5 * k)))
                    .collect(),
            ] {
                let mut previous = f64::INFINITY;
                for h in heights {
                    let rho = model.envelope_at_height_kg_m3(h).unwrap();
                    assert!(rho < previous, "F10.7 {f}: {h} km {rho} >= {previous}");
                    previous = rho;
                }
            }
        }
    }

    /// Density over the documented F10.7 (0, 500] sfu and Kp [0, 9] ranges of the problem
    /// file: always finite and positive, and (a physical law of the model: a hotter
    /// thermosphere is denser aloft) increasing with F10.7 over the observed 60-500 sfu
    /// at 500 and 1000 km. Lower down the profiles of different exospheric temperatures
    /// converge and, for the hottest, cross (at 300 km the density at F10.7 = 500 is 2 %
    /// below that at 460); for a cold exosphere (F10.7 near 0) hydrogen, which thins as
    /// the exosphere warms, dominates at 1000 km.
    #[test]
    fn density_is_finite_over_the_documented_flux_range() {
        let f107 = crate::check::limits::F107_SFU;
        let kp = crate::check::limits::KP;
        let model = JacchiaRoberts::new(FluxSource::Constant(FluxIndices::GMAT_DEFAULTS));
        let mjd = utc_mjd_gmat_days(Epoch::from_gregorian_utc_hms(2022, 8, 7, 4, 36, 9));
        let fluxes = [1e-6, 1.0, 60.0, 150.0, 300.0, 460.0, f107.max];
        for height_km in [
            100.001, 110.0, 125.0, 150.0, 199.9, 200.0, 300.0, 500.0, 1000.0, 2499.0,
        ] {
            for lat_deg in [-89.9_f64, -30.0, 0.0, 45.0, 89.9] {
                for hour_angle_deg in [0.0_f64, 90.0, 180.0, 270.0] {
                    let h = hour_angle_deg.to_radians();
                    let lat = lat_deg.to_radians();
                    let point = JacchiaRobertsPoint {
                        height_km,
                        latitude_rad: lat,
                        position_eme2000_km: Vector3::new(h.cos(), h.sin(), lat.tan()) * 7000.0,
                        sun_eme2000_km: Vector3::new(1.0, 0.0, 0.4) * 1.5e8,
                        utc_mjd_gmat_days: mjd,
                    };
                    for k in [kp.min, 3.0, kp.max] {
                        let mut previous = 0.0;
                        for &f in &fluxes {
                            for fa in [f, 0.5 * f, (2.0 * f).min(f107.max)] {
                                let flux = FluxIndices {
                                    f107_sfu: f,
                                    f107a_sfu: fa,
                                    kp: k,
                                };
                                let rho = model.density_at(&point, &flux).unwrap();
                                assert!(
                                    rho.is_finite() && rho > 0.0,
                                    "{height_km} km, F10.7 {f}/{fa}, Kp {k}: {rho}"
                                );
                            }
                            let flux = FluxIndices {
                                f107_sfu: f,
                                f107a_sfu: f,
                                kp: k,
                            };
                            let rho = model.density_at(&point, &flux).unwrap();
                            if f < 60.0 {
                                continue;
                            }
                            if height_km == 500.0 || height_km == 1000.0 {
                                assert!(
                                    rho > previous,
                                    "{height_km} km, F10.7 {f}: {rho} <= {previous}"
                                );
                            }
                            previous = rho;
                        }
                    }
                }
            }
        }
    }
}
