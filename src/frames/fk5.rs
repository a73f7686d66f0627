//! EME2000 to Earth-fixed rotation in the FK5 / IAU-1976/1980 chain, as GMAT computes
//! its `EarthFixed` (BodyFixed, origin Earth) axes.
//!
//! A position transforms as
//!
//! ```text
//! r_ecef = W(t) R3(GAST) N(t) P(t) r_eme2000
//! ```
//!
//! with, in GMAT's order (`BodyFixedAxes::CalculateRotationMatrix`, which forms
//! `PM * ST * NUT * PREC`, GMAT R2020a `src/base/coordsystem/BodyFixedAxes.cpp`, with the
//! pieces in `AxisSystem.cpp`):
//!
//! - `P`: IAU-1976 precession `R3(-z) R2(theta) R3(-zeta)` (Lieske 1977; Vallado eq. 3-57),
//!   argument TT Julian centuries since J2000 (GMAT uses TT for TDB, noted in its source).
//!   Computed by `sofars::pnp::pmat76`, the same polynomials as GMAT's
//!   `ComputePrecessionMatrix`.
//! - `N`: IAU-1980 nutation `R1(-(eps + dEps)) R3(-dPsi) R1(eps)` with the full 106-term
//!   series (GMAT `ItrfCoefficientsFile::MAX_1980_NUT_TERMS = 106`, read from
//!   `NUTATION.DAT`, "1980 IAU" section, multiplier 1e-4 arcsec) and the IAU-1980 mean
//!   obliquity `eps = 84381.448" - 46.8150" T - 0.00059" T^2 + 0.001813" T^3`.
//!   `sofars::pnp::nut80` holds the same 106 terms and fundamental arguments (GMAT's
//!   GMT-4295 update of the Delaunay arguments to the Astronomical Almanac values).
//!   **No EOP nutation corrections**: GMAT's `EopFile` reads x, y, UT1-UTC and LOD only
//!   ("ignore dPsi, dEpsilon (or dX, dY)"), and `ComputeNutationMatrix` uses the series
//!   alone, so dPsi/dEps from the EOP table are not applied here either.
//! - `GAST = GMST1982(UT1) + EqE`, with GMST from the IAU-1982 polynomial
//!   (`sofars::erst::gmst82`, the same as GMAT's `ComputeSiderealTimeRotation`) and the
//!   equation of the equinoxes in the IAU-1994 form
//!   `EqE = dPsi cos(eps) + 0.00264" sin(Omega) + 0.000063" sin(2 Omega)`, the two kinematic
//!   terms applied only after JD(TT) 2450449.5 (1997-01-01), exactly GMAT's test
//!   `jdTT > JD_OF_JANUARY_1_1997`. Omega is the Moon's mean ascending node (IAU 1980).
//! - `W`: polar motion `W = R2(-x_p) R1(-y_p)` written out as GMAT's
//!   `ComputePolarMotionRotation` does (no TIO locator s'), with x_p, y_p interpolated
//!   linearly from the EOP table.
//!
//! UT1 = UTC + (UT1 - UTC) from the EOP table. Without a table all EOP are zero (UT1 = UTC,
//! no polar motion): a degraded but usable frame (UT1-UTC < 0.9 s is < 6.6e-5 rad of
//! rotation, 420 m at the surface).
//!
//! GMAT differences deliberately not reproduced:
//! - GMAT recomputes the nutation only when the epoch moved more than
//!   `Earth.NutationUpdateInterval` (default 60 s, `Planet.cpp`) since the last update,
//!   holding dPsi and N in between; here nutation is evaluated at every epoch (or
//!   interpolated, [`InterpolatedEarthOrientation`]). The hold changes the frame by less
//!   than 3e-10 rad.
//!
//! Angular velocity: GMAT's derivative matrix is `PM * STderiv * NUT * PREC` with
//! `STderiv` the derivative of `R3(GAST)` at the rate `omega_E (1 - LOD/86400)`,
//! `omega_E = 7.29211514670698e-5 rad/s` (`AxisSystem::ComputeSiderealTimeDotRotation`);
//! precession, nutation and polar-motion rates are neglected. The angular velocity of the
//! Earth-fixed frame relative to EME2000 is therefore
//! `omega = omega_E (1 - LOD/86400) (N P)^T e_z`: the true-of-date pole, expressed in
//! EME2000. GMAT's drag model uses exactly this vector (`AtmosphereModel::BuildAngularVelocity`).

use std::sync::Arc;

use hifitime::{Duration, Epoch};
use nalgebra::{Matrix3, Vector3};

use super::eop::{EopTable, EopValues};
use crate::constants::EARTH_ROTATION_RAD_S;
use crate::{ApsisError, Result};

/// Radians per arcsecond.
const RAD_PER_ARCSEC: f64 = std::f64::consts::PI / 648_000.0;
/// J2000.0 as a Julian Date (TT).
const JD_J2000: f64 = 2_451_545.0;
/// Days per Julian century.
const DAYS_PER_CENTURY: f64 = 36_525.0;
/// After this JD(TT), 1997-01-01, GMAT adds the two kinematic terms of the IAU-1994
/// equation of the equinoxes (`AxisSystem::JD_OF_JANUARY_1_1997`).
const JD_TT_KINEMATIC_EQE_START: f64 = 2_450_449.5;
/// MJD to JD.
const MJD_TO_JD: f64 = 2_400_000.5;

/// The orientation of the Earth-fixed frame at one epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EarthAttitude {
    /// Rotation taking EME2000 coordinates to Earth-fixed coordinates: `r_ecef = M r_eme2000`.
    pub eme2000_to_ecef: Matrix3<f64>,
    /// Angular velocity of the Earth-fixed frame relative to EME2000, in EME2000, rad/s.
    pub earth_omega_eme2000_rad_s: Vector3<f64>,
}

impl EarthAttitude {
    /// The time derivative of [`Self::eme2000_to_ecef`], `dM/dt = -M [omega]x` (1/s).
    pub fn eme2000_to_ecef_rate(&self) -> Matrix3<f64> {
        -self.eme2000_to_ecef * self.earth_omega_eme2000_rad_s.cross_matrix()
    }
}

/// Anything that can give the Earth's attitude at an epoch.
pub trait EarthAttitudeProvider: Send + Sync + std::fmt::Debug {
    /// The Earth-fixed frame's orientation and angular velocity at `epoch`.
    fn attitude(&self, epoch: Epoch) -> Result<EarthAttitude>;
}

/// The FK5 / IAU-1976/1980 Earth orientation model of GMAT's `EarthFixed` axes.
#[derive(Debug, Clone, Default)]
pub struct EarthOrientation {
    eop: Option<Arc<EopTable>>,
}

/// The slowly varying part of the rotation at one epoch: precession-nutation and the
/// equation of the equinoxes.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PrecessionNutation {
    /// `N P`: EME2000 to true of date.
    eme2000_to_tod: Matrix3<f64>,
    /// Equation of the equinoxes, rad.
    equation_of_equinoxes_rad: f64,
}

/// The time arguments of one evaluation.
#[derive(Debug, Clone, Copy)]
struct TimeArguments {
    /// TT Julian centuries since J2000.0.
    tt_centuries: f64,
    /// UTC MJD, whole day.
    utc_mjd_day: i64,
    /// UTC seconds in the day.
    utc_seconds_of_day: f64,
}

impl TimeArguments {
    fn of(epoch: Epoch) -> Self {
        let (utc_mjd_day, utc_seconds_of_day) = crate::time::utc_mjd_day_and_seconds(epoch);
        Self {
            tt_centuries: crate::time::tt_julian_centuries_j2000(epoch),
            utc_mjd_day,
            utc_seconds_of_day,
        }
    }

    fn utc_mjd(&self) -> f64 {
        self.utc_mjd_day as f64 + self.utc_seconds_of_day / 86_400.0
    }
}

impl EarthOrientation {
    /// The model with an EOP table (`None`: all EOP zero, UT1 = UTC).
    pub fn new(eop: Option<EopTable>) -> Self {
        Self {
            eop: eop.map(Arc::new),
        }
    }

    /// The model sharing an EOP table.
    pub fn with_shared_eop(eop: Arc<EopTable>) -> Self {
        Self { eop: Some(eop) }
    }

    /// The EOP table in use, if any.
    pub fn eop(&self) -> Option<&EopTable> {
        self.eop.as_deref()
    }

    /// The EOP at `epoch` (zero without a table).
    pub fn eop_at(&self, epoch: Epoch) -> Result<EopValues> {
        self.eop_at_args(&TimeArguments::of(epoch))
    }

    fn eop_at_args(&self, args: &TimeArguments) -> Result<EopValues> {
        match &self.eop {
            Some(table) => table.at_utc_mjd(args.utc_mjd()),
            None => Ok(EopValues::default()),
        }
    }

    /// The Earth-fixed frame's orientation and angular velocity at `epoch`, evaluating the
    /// whole chain (about 3 us; see [`Self::interpolated`] for the fast variant).
    pub fn attitude(&self, epoch: Epoch) -> Result<EarthAttitude> {
        let args = TimeArguments::of(epoch);
        let eop = self.eop_at_args(&args)?;
        let pn = precession_nutation(args.tt_centuries);
        Ok(assemble(&args, &eop, &pn))
    }

    /// A fast variant over `[start, end]`: precession-nutation and the equation of the
    /// equinoxes are computed at nodes every `node_step` and interpolated linearly; GMST,
    /// UT1 and polar motion stay exact. Epochs outside the span use the exact chain.
    ///
    /// With a 1-hour step the interpolated frame differs from the exact one by less than
    /// 1e-10 rad (the second derivative of the nutation is dominated by the 13.66-day term,
    /// 0.23" amplitude: error <= h^2/8 * 0.23" * (2 pi / 13.66 d)^2 = 5e-11 rad).
    pub fn interpolated(
        &self,
        start: Epoch,
        end: Epoch,
        node_step: Duration,
    ) -> Result<InterpolatedEarthOrientation> {
        let step_s = node_step.to_seconds();
        if !(step_s.is_finite() && step_s > 0.0) {
            return Err(ApsisError::invalid(
                "interpolated Earth orientation",
                "node_step",
                node_step,
                "must be positive",
            ));
        }
        let span_s = (end.to_tai_duration() - start.to_tai_duration()).to_seconds();
        if !(span_s.is_finite() && span_s >= 0.0) {
            return Err(ApsisError::invalid(
                "interpolated Earth orientation",
                "end",
                end,
                "must not precede the start",
            ));
        }
        let intervals = (span_s / step_s).ceil().max(1.0) as usize;
        // One EOP check at each end so that an uncovered span fails now, not mid-run.
        self.eop_at(start)?;
        self.eop_at(start + node_step * intervals as f64)
            .or_else(|_| self.eop_at(end))?;
        let t0 = crate::time::tt_julian_centuries_j2000(start);
        let dt_centuries = step_s / 86_400.0 / DAYS_PER_CENTURY;
        let nodes = (0..=intervals)
            .map(|k| precession_nutation(t0 + k as f64 * dt_centuries))
            .collect();
        Ok(InterpolatedEarthOrientation {
            exact: self.clone(),
            start,
            start_tt_centuries: t0,
            step_tt_centuries: dt_centuries,
            nodes,
        })
    }
}

impl EarthAttitudeProvider for EarthOrientation {
    fn attitude(&self, epoch: Epoch) -> Result<EarthAttitude> {
        EarthOrientation::attitude(self, epoch)
    }
}

/// [`EarthOrientation`] with precession-nutation tabulated over a time span
/// (built by [`EarthOrientation::interpolated`]).
#[derive(Debug, Clone)]
pub struct InterpolatedEarthOrientation {
    exact: EarthOrientation,
    start: Epoch,
    start_tt_centuries: f64,
    step_tt_centuries: f64,
    nodes: Vec<PrecessionNutation>,
}

impl InterpolatedEarthOrientation {
    /// The Earth-fixed frame's orientation and angular velocity at `epoch`.
    pub fn attitude(&self, epoch: Epoch) -> Result<EarthAttitude> {
        let args = TimeArguments::of(epoch);
        let u = (args.tt_centuries - self.start_tt_centuries) / self.step_tt_centuries;
        let last = self.nodes.len() - 1;
        if !(u >= 0.0 && u <= last as f64) {
            return self.exact.attitude(epoch);
        }
        let i = (u.floor() as usize).min(last - 1);
        let f = u - i as f64;
        let (a, b) = (&self.nodes[i], &self.nodes[i + 1]);
        let pn = PrecessionNutation {
            eme2000_to_tod: a.eme2000_to_tod + (b.eme2000_to_tod - a.eme2000_to_tod) * f,
            equation_of_equinoxes_rad: a.equation_of_equinoxes_rad
                + f * (b.equation_of_equinoxes_rad - a.equation_of_equinoxes_rad),
        };
        let eop = self.exact.eop_at_args(&args)?;
        Ok(assemble(&args, &eop, &pn))
    }

    /// The first epoch of the tabulated span.
    pub fn start(&self) -> Epoch {
        self.start
    }
}

impl EarthAttitudeProvider for InterpolatedEarthOrientation {
    fn attitude(&self, epoch: Epoch) -> Result<EarthAttitude> {
        InterpolatedEarthOrientation::attitude(self, epoch)
    }
}

/// EME2000 to true-of-date (`N P`, IAU-1976/1980 as in [`EarthOrientation`]) and the
/// IAU-1982 equation of the equinoxes `dPsi cos(eps)` without the 1994 kinematic terms, at
/// `epoch`: what TEME, the frame of SGP4 states, needs ([`crate::frames::convert`]).
pub fn eme2000_to_tod_and_eqe82(epoch: Epoch) -> (Matrix3<f64>, f64) {
    let t = TimeArguments::of(epoch).tt_centuries;
    let pn = precession_nutation(t);
    let days = t * DAYS_PER_CENTURY;
    let (dpsi_rad, _) = sofars::pnp::nut80(JD_J2000, days);
    let eps_mean_rad = sofars::pnp::obl80(JD_J2000, days);
    (pn.eme2000_to_tod, dpsi_rad * eps_mean_rad.cos())
}

/// `N P` and the equation of the equinoxes at `t` TT centuries since J2000.
fn precession_nutation(tt_centuries: f64) -> PrecessionNutation {
    // sofars takes two-part Julian Dates; J2000 + days keeps full precision.
    let days = tt_centuries * DAYS_PER_CENTURY;
    let prec = to_matrix(&sofars::pnp::pmat76(JD_J2000, days));
    let (dpsi_rad, deps_rad) = sofars::pnp::nut80(JD_J2000, days);
    let eps_mean_rad = sofars::pnp::obl80(JD_J2000, days);
    let nut = to_matrix(&sofars::pnp::numat(eps_mean_rad, dpsi_rad, deps_rad));
    PrecessionNutation {
        eme2000_to_tod: nut * prec,
        equation_of_equinoxes_rad: equation_of_equinoxes_rad(tt_centuries, dpsi_rad, eps_mean_rad),
    }
}

/// IAU-1994 equation of the equinoxes with GMAT's 1997 switch for the kinematic terms.
fn equation_of_equinoxes_rad(tt_centuries: f64, dpsi_rad: f64, eps_mean_rad: f64) -> f64 {
    let t = tt_centuries;
    // Mean longitude of the Moon's ascending node, IAU 1980 (GMAT `longAscNodeLunar`).
    let omega_rad = 125.044_522_22_f64.to_radians()
        + (-6_962_890.539 * t + 7.455 * t * t + 0.008 * t * t * t) * RAD_PER_ARCSEC;
    let jd_tt = JD_J2000 + t * DAYS_PER_CENTURY;
    let kinematic_rad = if jd_tt > JD_TT_KINEMATIC_EQE_START {
        (0.002_64 * omega_rad.sin() + 0.000_063 * (2.0 * omega_rad).sin()) * RAD_PER_ARCSEC
    } else {
        0.0
    };
    dpsi_rad * eps_mean_rad.cos() + kinematic_rad
}

/// `W R3(GAST) (N P)` and the angular velocity.
fn assemble(args: &TimeArguments, eop: &EopValues, pn: &PrecessionNutation) -> EarthAttitude {
    // UT1 as a two-part Julian Date: whole UTC day + UT1 fraction (may leave [0, 1)).
    let ut1_day_fraction = (args.utc_seconds_of_day + eop.ut1_minus_utc_s) / 86_400.0;
    let gmst_rad = sofars::erst::gmst82(MJD_TO_JD + args.utc_mjd_day as f64, ut1_day_fraction);
    let gast_rad = gmst_rad + pn.equation_of_equinoxes_rad;
    let (s, c) = gast_rad.sin_cos();
    let sidereal = Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0);
    let tod_to_ecef = polar_motion(eop.x_pole_arcsec, eop.y_pole_arcsec) * sidereal;
    let omega_rad_s = EARTH_ROTATION_RAD_S * (1.0 - eop.lod_s / 86_400.0);
    // The true-of-date pole in EME2000 is the third row of N P.
    let pole_eme2000 = pn.eme2000_to_tod.row(2).transpose();
    EarthAttitude {
        eme2000_to_ecef: tod_to_ecef * pn.eme2000_to_tod,
        earth_omega_eme2000_rad_s: pole_eme2000 * omega_rad_s,
    }
}

/// Pseudo-Earth-fixed to Earth-fixed, `R2(-x_p) R1(-y_p)` as GMAT writes it
/// (`AxisSystem::ComputePolarMotionRotation`; Vallado eq. 3-77).
fn polar_motion(x_arcsec: f64, y_arcsec: f64) -> Matrix3<f64> {
    let (sx, cx) = (-x_arcsec * RAD_PER_ARCSEC).sin_cos();
    let (sy, cy) = (-y_arcsec * RAD_PER_ARCSEC).sin_cos();
    Matrix3::new(cx, sx * sy, -sx * cy, 0.0, cy, sy, sx, -cx * sy, cx * cy)
}

fn to_matrix(m: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::new(
        m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2],
    )
}

#[cfg(test)]
// Reference values are copied verbatim from the tools' outputs.
#[allow(clippy::excessive_precision)]
mod tests {
    use super::*;
    use crate::time::parse_epoch;

    fn eop_table() -> EopTable {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/data/eop/eopc04_20.2019-12-01_to_end.txt"
        );
        EopTable::from_c04_file(path).unwrap()
    }

    fn max_abs_diff(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
        (a - b).abs().max()
    }

    /// GMAT R2026a (gmatpy 0.2.1) `CoordinateConverter::Convert` EarthMJ2000Eq -> EarthFixed of
    /// the states (e_i, 0) with forced recomputation, bundled `eopc04_08.62-now`; generated
    /// by tests/fixtures/gmat_earthfixed.py. Rows: epoch, M (r_fixed = M r_j2k), Mdot.
    struct GmatCase {
        epoch: &'static str,
        /// Tolerance on Mdot, 1/s.
        rate_tol: f64,
        m: [[f64; 3]; 3],
        m_dot: [[f64; 3]; 3],
    }

    const GMAT_CASES: [GmatCase; 5] = [
        GmatCase {
            epoch: "07 Aug 2022 04:36:09.000",
            rate_tol: GMAT_RATE_TOL_PER_S,
            m: [
                [0.910407243366106, 0.413708474662128, -0.001987264265814],
                [-0.413707549396659, 0.910409411943912, 0.000875337735059],
                [0.002171358730802, 0.000025232415024, 0.999997642279514],
            ],
            m_dot: [
                [
                    -3.016803088190194e-05,
                    6.638810331003449e-05,
                    6.396891063767627e-08,
                ],
                [
                    -6.638794494740010e-05,
                    -3.016809865096768e-05,
                    1.450167393941247e-07,
                ],
                [
                    -8.321669148498043e-11,
                    -1.511047130809853e-10,
                    1.845064614516424e-13,
                ],
            ],
        },
        GmatCase {
            epoch: "08 Aug 2022 10:36:09.000",
            rate_tol: GMAT_RATE_TOL_PER_S,
            m: [
                [-0.433186713210034, 0.901303734737417, 0.000921545805927],
                [-0.901301586324727, -0.433187692884864, 0.001968050207539],
                [0.002173013303763, 0.000021942504083, 0.999997638763066],
            ],
            m_dot: [
                [
                    -6.572394998640091e-05,
                    -3.158854574340846e-05,
                    1.436495801424753e-07,
                ],
                [
                    3.158847453230947e-05,
                    -6.572410694676044e-05,
                    -6.709668072947254e-08,
                ],
                [
                    1.526723747611558e-10,
                    -7.872541788285701e-11,
                    -3.300324479545561e-13,
                ],
            ],
        },
        GmatCase {
            epoch: "15 Mar 2023 12:00:00.000",
            rate_tol: GMAT_RATE_TOL_PER_S,
            m: [
                [0.991531154144688, -0.129850195628895, -0.002212929199096],
                [0.129849795800080, 0.991533623002434, -0.000324015963620],
                [0.002236267242491, 0.000033923517746, 0.999997498975880],
            ],
            m_dot: [
                [
                    9.468796904933222e-06,
                    7.230377345186682e-05,
                    -2.350003882257944e-08,
                ],
                [
                    -7.230359344701504e-05,
                    9.468825775134075e-06,
                    1.613552925051364e-07,
                ],
                [
                    -1.246734524855344e-10,
                    3.049984457328617e-11,
                    2.777691904904158e-13,
                ],
            ],
        },
        GmatCase {
            epoch: "01 Jan 2020 00:00:00.000",
            rate_tol: GMAT_RATE_AT_NODE_TOL_PER_S,
            m: [
                [-0.171324161399481, 0.985214654798064, 0.000340135114682],
                [-0.985212861891898, -0.171324498540065, 0.001879617719224],
                [0.001910100400356, -0.000013081560268, 0.999998175671003],
            ],
            m_dot: [
                [
                    -7.184285584849886e-05,
                    -1.249317965890299e-05,
                    1.371636928535702e-07,
                ],
                [
                    1.249315512465394e-05,
                    -7.184298678027264e-05,
                    -2.477595868722660e-08,
                ],
                [
                    4.378400199424545e-11,
                    -9.368912535388403e-11,
                    -8.485759448634688e-14,
                ],
            ],
        },
        GmatCase {
            epoch: "07 Aug 2022 04:37:09.000",
            rate_tol: GMAT_RATE_TOL_PER_S,
            m: [
                [0.908588453349600, 0.417687788347927, -0.001983407371101],
                [-0.417686853589169, 0.908590617841063, 0.000884030528397],
                [0.002171354084977, 0.000025223253711, 0.999997642289833],
            ],
            m_dot: [
                [
                    -3.045820632863675e-05,
                    6.625547474841115e-05,
                    6.460279850502403e-08,
                ],
                [
                    -6.625531668375891e-05,
                    -3.045827478996294e-05,
                    1.447354903793997e-07,
                ],
                [
                    -8.255411433830431e-11,
                    -1.514672693309146e-10,
                    1.830751424015022e-13,
                ],
            ],
        },
    ];

    #[test]
    fn val_gmat_earthfixed_matrices() {
        let model = EarthOrientation::new(Some(eop_table()));
        for case in &GMAT_CASES {
            let att = model.attitude(parse_epoch(case.epoch).unwrap()).unwrap();
            let m = to_matrix(&case.m);
            let m_dot = to_matrix(&case.m_dot);
            let dm = max_abs_diff(&att.eme2000_to_ecef, &m);
            let dmd = max_abs_diff(&att.eme2000_to_ecef_rate(), &m_dot);
            eprintln!(
                "{}: max |M - M_gmat| = {dm:.3e}, max |Mdot - Mdot_gmat| = {dmd:.3e}",
                case.epoch
            );
            assert!(dm < GMAT_MATRIX_TOL, "{}: {dm}", case.epoch);
            assert!(dmd < case.rate_tol, "{}: {dmd}", case.epoch);
        }
    }

    /// Same EOP values and algorithm as GMAT; what is left is GMAT's time arithmetic
    /// (A.1 ModJulian doubles, ~0.3 us of time = 2e-11 rad) and rounding.
    const GMAT_MATRIX_TOL: f64 = 5e-11;
    /// Mdot elements are ~7e-5 /s; 5e-11 relative.
    const GMAT_RATE_TOL_PER_S: f64 = 4e-15;
    /// Exactly at a table day (0h UTC) GMAT's `EopFile::GetPolarMotionAndLod` may take the
    /// LOD of the previous day through its cached index; the LOD step of 2019-12-31 to
    /// 2020-01-01 is 9e-5 s, 1e-9 of the rate.
    const GMAT_RATE_AT_NODE_TOL_PER_S: f64 = 1e-13;

    /// Orekit 13.1.9 and satkit 0.24.1 EME2000 -> ITRF at 2022-08-07T04:36:09 UTC, IERS 2010
    /// conventions (/work/shared/reference/appendix_a_initial_epoch.txt, M_row0..2).
    const OREKIT_M: [[f64; 3]; 3] = [
        [0.910407214184322, 0.413708539552610, -0.001987124150404],
        [-0.413707614391570, 0.910409382456710, 0.000875288083062],
        [0.002171210625166, 0.000025219806454, 0.999997642601413],
    ];
    const SATKIT_M: [[f64; 3]; 3] = [
        [0.910407215120446, 0.413708537482624, -0.001987126222087],
        [-0.413707612322582, 0.910409383397319, 0.000875287645090],
        [0.002171212330109, 0.000025221057328, 0.999997642597679],
    ];
    /// FK5/IAU-1980 without celestial pole offsets against IERS 2010 (IAU 2006/2000A, CIO):
    /// the IAU-1980 nutation model error and the frame bias reach a few 1e-7 rad.
    const IERS2010_VS_FK5_TOL: f64 = 1e-6;

    #[test]
    fn val_orekit_satkit_itrf_within_model_difference() {
        let model = EarthOrientation::new(Some(eop_table()));
        let att = model
            .attitude(parse_epoch("2022-08-07T04:36:09.000").unwrap())
            .unwrap();
        let d_orekit = max_abs_diff(&att.eme2000_to_ecef, &to_matrix(&OREKIT_M));
        let d_satkit = max_abs_diff(&att.eme2000_to_ecef, &to_matrix(&SATKIT_M));
        eprintln!("max element difference: Orekit {d_orekit:.3e}, satkit {d_satkit:.3e}");
        assert!(d_orekit < IERS2010_VS_FK5_TOL);
        assert!(d_satkit < IERS2010_VS_FK5_TOL);
    }

    /// A product of exact rotations is orthogonal to the rounding of ~20 flops.
    const ORTHOGONALITY_TOL: f64 = 1e-15;

    #[test]
    fn rotation_is_proper_orthogonal() {
        let model = EarthOrientation::new(Some(eop_table()));
        for text in [
            "2020-01-01T00:00:00",
            "2022-08-07T04:36:09",
            "2026-06-30T18:00:00",
        ] {
            let m = model
                .attitude(parse_epoch(text).unwrap())
                .unwrap()
                .eme2000_to_ecef;
            let err = max_abs_diff(&(m * m.transpose()), &Matrix3::identity());
            assert!(err < ORTHOGONALITY_TOL, "{text}: {err}");
            assert!((m.determinant() - 1.0).abs() < ORTHOGONALITY_TOL);
        }
    }

    /// GMAT's angular velocity neglects the precession-nutation rates of the pole: the IAU-1976
    /// precession moves it by 20.04"/yr (3.1e-12 rad/s), the nutation terms add up to about
    /// 3e-12 rad/s (the 13.66-day term alone 2.4e-12). The finite-difference step error
    /// (h^2/6 omega^3 = 6.5e-14 rad/s for h = 1 s) is far below.
    const OMEGA_FD_TOL_RAD_S: f64 = 1e-11;

    #[test]
    fn angular_velocity_matches_the_finite_difference_derivative() {
        let model = EarthOrientation::new(Some(eop_table()));
        let h = Duration::from_seconds(1.0);
        for text in ["2022-08-07T04:36:09", "2023-03-15T12:00:00"] {
            let t = parse_epoch(text).unwrap();
            let att = model.attitude(t).unwrap();
            let m_plus = model.attitude(t + h).unwrap().eme2000_to_ecef;
            let m_minus = model.attitude(t - h).unwrap().eme2000_to_ecef;
            let m_dot = (m_plus - m_minus) / (2.0 * h.to_seconds());
            // M^T Mdot = -[omega]x in EME2000.
            let w = -(att.eme2000_to_ecef.transpose() * m_dot);
            let w = (w - w.transpose()) * 0.5;
            let omega_fd = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
            let err = (omega_fd - att.earth_omega_eme2000_rad_s).norm();
            eprintln!("{text}: |omega_fd - omega| = {err:.3e} rad/s");
            assert!(err < OMEGA_FD_TOL_RAD_S, "{text}: {err}");
            // The magnitude is the nominal rate corrected by LOD (|LOD| < 2 ms here).
            let n = att.earth_omega_eme2000_rad_s.norm();
            assert!((n / EARTH_ROTATION_RAD_S - 1.0).abs() < 2e-3 / 86_400.0);
        }
    }

    /// Linear interpolation of N P over 1 h: h^2/8 * |N''|, with |N''| from the 13.66-day
    /// 0.23" term: 5e-11 rad; allow twice that.
    const INTERPOLATION_TOL: f64 = 1e-10;

    #[test]
    fn interpolated_variant_matches_the_exact_chain() {
        let model = EarthOrientation::new(Some(eop_table()));
        let start = parse_epoch("2022-08-07T04:36:09").unwrap();
        let end = parse_epoch("2022-08-08T11:21:30.809").unwrap();
        let fast = model
            .interpolated(start, end, Duration::from_seconds(3_600.0))
            .unwrap();
        let mut worst = 0.0_f64;
        let mut worst_omega = 0.0_f64;
        for k in 0..=1_000 {
            let t = start + Duration::from_seconds(110_721.809 * k as f64 / 1_000.0);
            let a = model.attitude(t).unwrap();
            let b = fast.attitude(t).unwrap();
            worst = worst.max(max_abs_diff(&a.eme2000_to_ecef, &b.eme2000_to_ecef));
            worst_omega =
                worst_omega.max((a.earth_omega_eme2000_rad_s - b.earth_omega_eme2000_rad_s).norm());
        }
        eprintln!("interpolated (1 h nodes) vs exact: max element {worst:.3e}, omega {worst_omega:.3e} rad/s");
        assert!(worst < INTERPOLATION_TOL);
        assert!(worst_omega < INTERPOLATION_TOL * EARTH_ROTATION_RAD_S);
        // Outside the span it falls back to the exact chain.
        let later = end + Duration::from_seconds(86_400.0);
        assert_eq!(
            fast.attitude(later).unwrap(),
            model.attitude(later).unwrap()
        );
    }

    #[test]
    fn without_eop_ut1_is_utc_and_the_pole_is_fixed() {
        // UT1 - UTC = -0.0339 s and a 0.49" pole offset at the Appendix A epoch: dropping the
        // EOP turns the frame by about omega * 0.034 s = 2.5e-6 rad plus 2.4e-6 rad of pole.
        let t = parse_epoch("2022-08-07T04:36:09").unwrap();
        let with = EarthOrientation::new(Some(eop_table()))
            .attitude(t)
            .unwrap();
        let without = EarthOrientation::default().attitude(t).unwrap();
        let d = max_abs_diff(&with.eme2000_to_ecef, &without.eme2000_to_ecef);
        assert!(d > 1e-6 && d < 6e-6, "{d}");
        // Without LOD the rate is the nominal one.
        let n = without.earth_omega_eme2000_rad_s.norm();
        assert!((n - EARTH_ROTATION_RAD_S).abs() < 1e-20);
    }

    #[test]
    fn epochs_outside_the_eop_table_are_errors() {
        let model = EarthOrientation::new(Some(eop_table()));
        let err = model
            .attitude(parse_epoch("2019-06-01T00:00:00").unwrap())
            .unwrap_err();
        assert!(matches!(err, ApsisError::OutOfCoverage { .. }), "{err}");
        let start = parse_epoch("2026-10-01T00:00:00").unwrap();
        let end = parse_epoch("2026-12-01T00:00:00").unwrap();
        assert!(model
            .interpolated(start, end, Duration::from_seconds(3_600.0))
            .is_err());
    }

    /// Prints the cost per call (run with `--ignored --nocapture`; opt-level 2 test build).
    #[test]
    #[ignore]
    fn timing_exact_and_interpolated() {
        let model = EarthOrientation::new(Some(eop_table()));
        let start = parse_epoch("2022-08-07T04:36:09").unwrap();
        let end = start + Duration::from_seconds(108_000.0);
        let fast = model
            .interpolated(start, end, Duration::from_seconds(3_600.0))
            .unwrap();
        let n = 22_000;
        let step = Duration::from_seconds(108_000.0 / n as f64);
        let mut sink = 0.0;
        let t0 = std::time::Instant::now();
        for k in 0..n {
            sink += model
                .attitude(start + step * k as f64)
                .unwrap()
                .eme2000_to_ecef[(0, 0)];
        }
        let exact_ns = t0.elapsed().as_nanos() as f64 / n as f64;
        let t0 = std::time::Instant::now();
        for k in 0..n {
            sink += fast
                .attitude(start + step * k as f64)
                .unwrap()
                .eme2000_to_ecef[(0, 0)];
        }
        let fast_ns = t0.elapsed().as_nanos() as f64 / n as f64;
        let t0 = std::time::Instant::now();
        for k in 0..n {
            let args = TimeArguments::of(start + step * k as f64);
            sink += args.tt_centuries;
        }
        let time_ns = t0.elapsed().as_nanos() as f64 / n as f64;
        eprintln!("exact {exact_ns:.0} ns, interpolated {fast_ns:.0} ns, time arguments {time_ns:.0} ns per call ({sink})");
    }
}
