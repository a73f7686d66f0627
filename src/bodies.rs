//! Sun and Moon ephemerides: geocentric positions in EME2000, km.
//!
//! # Theories
//!
//! * **Sun.** The geocentric Sun is minus the heliocentric Earth of the simplified VSOP2000
//!   solution of Moisson & Bretagnon (2001), SOFA `iauEpv00` (crate `sofars`, `eph::epv00`).
//!   SOFA documents its heliocentric position error against JPL DE405 over 1900-2100 as
//!   3.7 km RMS, 11.2 km maximum, i.e. below 8e-8 rad in direction. The vector is
//!   *geometric*: Earth and Sun are taken at the same TDB instant, with no light time and no
//!   aberration, which is what GMAT's `Sun.GetState(epoch)` returns from DE405 and what the
//!   third-body and SRP models need. The time argument is TDB.
//! * **Moon.** SOFA `iauMoon98` (`eph::moon98`): Meeus' (1998, ch. 47) truncation of ELP-2000/82
//!   with the Simon et al. (1994) fundamental arguments; SOFA quotes 2.9 arcsec RMS in
//!   direction and 6.1 km RMS in position against ELP/MPP02 over 1950-2100 (30 km worst case).
//!   The mean longitude is Simon's, without Meeus' constant light-time term, so the position is
//!   geometric. The time argument is TT.
//!
//! # Frames
//!
//! `epv00` returns BCRS (ICRS) axes and `moon98` rotates its mean-ecliptic-of-date result into
//! the GCRS with the IAU 2006 Fukushima-Williams angles, so both come out on ICRS axes. EME2000
//! (the mean equator and equinox of J2000.0, GMAT's EarthMJ2000Eq) differs from the ICRS by the
//! constant IERS 2003 frame bias `B` (SOFA `iauBp00`, matrix `rb`):
//! `r_eme2000 = B r_icrs`, a rotation of about 23 mas (1.1e-7 rad). It is applied here so
//! that the vectors really are EME2000, as [`crate::dynamics::Environment`] promises and as
//! Orekit and satkit do.
//!
//! GMAT does *not* apply it: it reads DE405 and uses the ICRF-axis vector as EarthMJ2000Eq
//! directly (its DE405 Sun at 2022-08-07T04:36:09 UTC agrees with the DE440 GCRF Sun to
//! 0.9 km but differs from the DE440 EME2000 Sun by 8.9 km; see
//! `tests::gmat_sun_is_on_icrf_axes`). The rotation changes a third-body tidal acceleration by
//! at most 1.1e-7 of itself (about 3e-17 km/s^2 for the Sun at LEO, 0.2 mm over the 1.25-day
//! Appendix A arc), so following the frame definition costs nothing in agreement with GMAT.
//!
//! # Cost and the interpolator
//!
//! One direct evaluation (both theories, a few thousand trigonometric terms) costs tens of
//! microseconds, measured in `tests::direct_and_interpolated_cost`, while the propagator asks
//! for the bodies at every force evaluation. [`SunMoonEphemeris`] therefore fits a Chebyshev
//! series of degree `CHEB_COEFFS - 1` per coordinate on fixed `SEGMENT_S`-long segments of
//! TDB (aligned on J2000 so a given epoch always gets the same value whatever span was
//! requested) and evaluates it by Clenshaw's recurrence. Its difference from the direct theory
//! is measured in `tests::chebyshev_matches_direct_theory`: 0.4 mm for the Moon, and 1 cm for the
//! Sun, where that is the f64 noise floor of `epv00` itself (7e-14 of 1 AU); both are far below
//! the theories' own kilometre-level error. Epochs outside the fitted span fall back to
//! the direct theory.

use hifitime::{Duration, Epoch, Unit};
use nalgebra::{Matrix3, Vector3};

use crate::{ApsisError, Result};

/// Kilometres per astronomical unit used to scale `epv00` and `moon98` (SOFA's `DAU`, IAU 2012).
/// `moon98` divides its metres by exactly this value, so multiplying by it undoes that exactly.
const KM_PER_AU_SOFA: f64 = 149_597_870.7;

/// Julian Date of J2000.0 (2000-01-01T12:00:00), the first part of SOFA's two-part dates.
const JD_J2000: f64 = 2_451_545.0;

/// Number of Chebyshev coefficients per coordinate and segment (degree + 1).
const CHEB_COEFFS: usize = 14;

/// Length of one Chebyshev segment, TDB seconds (12 hours).
const SEGMENT_S: f64 = 43_200.0;

/// The IERS 2003 frame bias, rotating ICRS (GCRS) axes onto EME2000: `r_eme2000 = B r_icrs`.
///
/// SOFA `iauBp00` builds it as `R1(-deps_b) R2(dpsi_b sin(eps0)) R3(da0)`; it does not depend on
/// the date, so the date passed is irrelevant.
pub fn icrs_to_eme2000() -> Matrix3<f64> {
    let (rb, _, _) = sofars::pnp::bp00(JD_J2000, 0.0);
    Matrix3::from_fn(|i, j| rb[i][j])
}

/// Geocentric Sun and Moon positions in EME2000 at one epoch, km.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SunMoon {
    /// Geometric geocentric Sun, EME2000, km.
    pub sun_eme2000_km: Vector3<f64>,
    /// Geometric geocentric Moon, EME2000, km.
    pub moon_eme2000_km: Vector3<f64>,
}

/// Days since J2000.0 in TDB, the argument of `epv00`.
fn tdb_days_since_j2000(epoch: Epoch) -> f64 {
    epoch.to_tdb_duration().to_unit(Unit::Day)
}

/// Days since J2000.0 in TT, the argument of `moon98`.
fn tt_days_since_j2000(epoch: Epoch) -> f64 {
    epoch.to_tt_since_j2k().to_unit(Unit::Day)
}

/// Geocentric Sun on ICRS axes, km, from the heliocentric Earth of `epv00` at TDB days since J2000.
fn sun_icrs_km(tdb_days: f64, epoch: Epoch) -> Result<Vector3<f64>> {
    // `epv00` returns None outside 1900-2100, where SOFA flags its accuracy as degraded.
    let (earth_heliocentric, _barycentric) =
        sofars::eph::epv00(JD_J2000, tdb_days).ok_or_else(|| ApsisError::OutOfCoverage {
            what: "the VSOP2000 (epv00) Sun ephemeris".into(),
            epoch: epoch.to_string(),
            start: "1900-01-01 TDB".into(),
            end: "2100-01-01 TDB".into(),
        })?;
    let p = earth_heliocentric[0];
    Ok(-Vector3::new(p[0], p[1], p[2]) * KM_PER_AU_SOFA)
}

/// Geocentric Moon on GCRS (ICRS) axes, km, from `moon98` at TT days since J2000.
fn moon_icrs_km(tt_days: f64) -> Vector3<f64> {
    let pv = sofars::eph::moon98(JD_J2000, tt_days);
    Vector3::new(pv[0][0], pv[0][1], pv[0][2]) * KM_PER_AU_SOFA
}

/// Geometric geocentric Sun position in EME2000, km, by the analytic VSOP2000 theory.
///
/// Fails with [`ApsisError::OutOfCoverage`] outside 1900-2100.
pub fn sun_eme2000_km(epoch: Epoch) -> Result<Vector3<f64>> {
    Ok(icrs_to_eme2000() * sun_icrs_km(tdb_days_since_j2000(epoch), epoch)?)
}

/// Geometric geocentric Moon position in EME2000, km, by the analytic `moon98` theory.
pub fn moon_eme2000_km(epoch: Epoch) -> Vector3<f64> {
    icrs_to_eme2000() * moon_icrs_km(tt_days_since_j2000(epoch))
}

/// Sun and Moon together, by the direct analytic theories.
pub fn sun_moon_eme2000_km(epoch: Epoch) -> Result<SunMoon> {
    let bias = icrs_to_eme2000();
    Ok(SunMoon {
        sun_eme2000_km: bias * sun_icrs_km(tdb_days_since_j2000(epoch), epoch)?,
        moon_eme2000_km: bias * moon_icrs_km(tt_days_since_j2000(epoch)),
    })
}

/// Chebyshev coefficients of one segment: `[body][coordinate][k]`, body 0 = Sun, 1 = Moon.
#[derive(Debug, Clone)]
struct Segment {
    coeffs: [[[f64; CHEB_COEFFS]; 3]; 2],
}

/// Sun and Moon positions tabulated as Chebyshev series for cheap evaluation in the force loop.
///
/// Built once for a span of epochs (the allocation happens here, never at evaluation). Inside
/// the span an evaluation costs a Clenshaw recurrence (tens of nanoseconds plus the epoch's
/// conversion to TDB); outside it the direct theories are used.
#[derive(Debug, Clone)]
pub struct SunMoonEphemeris {
    /// TDB time since J2000 at the start of the first segment (a multiple of `SEGMENT_S`).
    first_start_tdb: Duration,
    segments: Vec<Segment>,
    bias: Matrix3<f64>,
}

impl SunMoonEphemeris {
    /// Fit the segments that cover `[start, end]` (either order).
    ///
    /// Fails if the span leaves 1900-2100 or is longer than 200 years.
    pub fn new(start: Epoch, end: Epoch) -> Result<Self> {
        let (a, b) = if start <= end {
            (start, end)
        } else {
            (end, start)
        };
        let a_s = a.to_tdb_seconds();
        let b_s = b.to_tdb_seconds();
        let first = (a_s / SEGMENT_S).floor();
        let last = (b_s / SEGMENT_S).floor();
        let count = last - first + 1.0;
        // 200 years of 12-hour segments; anything longer is a caller error, not a table.
        if !(1.0..=146_100.0).contains(&count) {
            return Err(ApsisError::invalid(
                "SunMoonEphemeris::new",
                "span",
                format!("{a} to {b}"),
                "must be a finite span of at most 200 years",
            ));
        }
        let bias = icrs_to_eme2000();
        let mut segments = Vec::with_capacity(count as usize);
        for i in 0..count as usize {
            let seg_start_s = (first + i as f64) * SEGMENT_S;
            segments.push(fit_segment(seg_start_s, &bias)?);
        }
        Ok(Self {
            first_start_tdb: Unit::Second * (first * SEGMENT_S),
            segments,
            bias,
        })
    }

    /// Sun and Moon in EME2000 at `epoch`, km.
    ///
    /// About 0.3 us, of which 0.23 us is hifitime's conversion of the epoch to TDB; a caller
    /// that already keeps TDB can use [`Self::at_tdb`].
    pub fn at(&self, epoch: Epoch) -> Result<SunMoon> {
        self.at_tdb(epoch.to_tdb_duration())
    }

    /// Sun and Moon in EME2000 at `tdb_since_j2000` (TDB time since J2000.0), km.
    pub fn at_tdb(&self, tdb_since_j2000: Duration) -> Result<SunMoon> {
        // The offset into the table is formed exactly in hifitime's integer nanoseconds, so
        // the interpolant sees no rounding of a large f64 time (1.2e-7 s near 7e8 s, 4 mm of
        // heliocentric Earth motion).
        let offset_s = (tdb_since_j2000 - self.first_start_tdb).to_seconds();
        match self.interpolate(offset_s) {
            Some(bodies) => Ok(bodies),
            None => {
                let epoch = Epoch::from_tdb_duration(tdb_since_j2000);
                Ok(SunMoon {
                    sun_eme2000_km: self.bias * sun_icrs_km(tdb_days_since_j2000(epoch), epoch)?,
                    moon_eme2000_km: self.bias * moon_icrs_km(tt_days_since_j2000(epoch)),
                })
            }
        }
    }

    /// The fitted span, as TDB seconds since J2000 (start, end).
    pub fn span_tdb_s(&self) -> (f64, f64) {
        let start_s = self.first_start_tdb.to_seconds();
        (start_s, start_s + self.segments.len() as f64 * SEGMENT_S)
    }

    /// Clenshaw evaluation at `offset` TDB seconds after the table start; `None` outside it.
    fn interpolate(&self, offset: f64) -> Option<SunMoon> {
        let index = (offset / SEGMENT_S).floor();
        if !(0.0..self.segments.len() as f64).contains(&index) {
            return None;
        }
        let seg = &self.segments[index as usize];
        // Map the segment onto [-1, 1].
        let x = 2.0 * (offset - index * SEGMENT_S) / SEGMENT_S - 1.0;
        let body = |b: usize| {
            Vector3::new(
                clenshaw(&seg.coeffs[b][0], x),
                clenshaw(&seg.coeffs[b][1], x),
                clenshaw(&seg.coeffs[b][2], x),
            )
        };
        Some(SunMoon {
            sun_eme2000_km: body(0),
            moon_eme2000_km: body(1),
        })
    }
}

/// Chebyshev interpolation at the `CHEB_COEFFS` first-kind nodes of one segment.
///
/// With nodes `x_j = cos(theta_j)`, `theta_j = pi (j + 1/2) / N`, the coefficients
/// `c_k = (2/N) sum_j f(x_j) cos(k theta_j)` (with `c_0` halved) give the interpolating
/// polynomial `sum_k c_k T_k(x)` (Press et al., Numerical Recipes, 5.8).
fn fit_segment(seg_start_s: f64, bias: &Matrix3<f64>) -> Result<Segment> {
    let n = CHEB_COEFFS as f64;
    let theta = |j: usize| std::f64::consts::PI * (j as f64 + 0.5) / n;
    // Body positions at the nodes: [body][node].
    let mut nodes = [[Vector3::zeros(); CHEB_COEFFS]; 2];
    let [sun_nodes, moon_nodes] = &mut nodes;
    for (j, (sun, moon)) in sun_nodes.iter_mut().zip(moon_nodes.iter_mut()).enumerate() {
        let node_offset_s = 0.5 * (theta(j).cos() + 1.0) * SEGMENT_S;
        let epoch =
            Epoch::from_tdb_duration(Unit::Second * seg_start_s + Unit::Second * node_offset_s);
        *sun = bias * sun_icrs_km(tdb_days_since_j2000(epoch), epoch)?;
        *moon = bias * moon_icrs_km(tt_days_since_j2000(epoch));
    }
    let mut coeffs = [[[0.0; CHEB_COEFFS]; 3]; 2];
    for (body_coeffs, body_nodes) in coeffs.iter_mut().zip(nodes.iter()) {
        for (axis, ck) in body_coeffs.iter_mut().enumerate() {
            for (k, c) in ck.iter_mut().enumerate() {
                let sum: f64 = body_nodes
                    .iter()
                    .enumerate()
                    .map(|(j, p)| p[axis] * (k as f64 * theta(j)).cos())
                    .sum();
                *c = 2.0 * sum / n;
            }
            ck[0] *= 0.5;
        }
    }
    Ok(Segment { coeffs })
}

/// Clenshaw's recurrence for `sum_k c_k T_k(x)`.
fn clenshaw(c: &[f64; CHEB_COEFFS], x: f64) -> f64 {
    let two_x = 2.0 * x;
    let (mut b1, mut b2) = (0.0, 0.0);
    for &ck in c.iter().skip(1).rev() {
        let b0 = two_x * b1 - b2 + ck;
        b2 = b1;
        b1 = b0;
    }
    x * b1 - b2 + c[0]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Appendix A initial epoch, 2022-08-07T04:36:09 UTC.
    fn t0() -> Epoch {
        Epoch::from_gregorian_utc_hms(2022, 8, 7, 4, 36, 9)
    }

    /// Angle between two vectors, degrees (atan2 form, accurate at small angles).
    fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        a.cross(b).norm().atan2(a.dot(b)).to_degrees()
    }

    // From /work/shared/reference/appendix_a_initial_epoch.txt, Orekit 13.1.9 block,
    // "Sun geometric position (DE440, no light time/aberration), EME2000, km" and the Moon line.
    const SUN_DE440_EME2000_KM: [f64; 3] =
        [-106_112_265.764233, 99_493_484.190992, 43_130_233.852417];
    const MOON_DE440_EME2000_KM: [f64; 3] = [-145_704.173674, -306_576.993636, -144_225.830159];
    // Same file, Orekit block, EME2000 -> GCRF frame bias B (r_gcrf = B r_eme2000).
    const B_OREKIT: [[f64; 3]; 3] = [
        [0.999999999999994, 0.000000070782795, -0.000000080562174],
        [-0.000000070782797, 0.999999999999997, -0.000000033060409],
        [0.000000080562171, 0.000000033060415, 0.999999999999996],
    ];
    // From /work/shared/reference/jacchia_roberts/jr_sun_positions.csv: GMAT R2026a
    // `Sun.GetState(a1)`, geometric DE405, Earth-centred EarthMJ2000Eq, km.
    const SUN_GMAT_2022_KM: [f64; 3] = [
        -106_112_262.67799866,
        99_493_490.03832746,
        43_130_227.88953412,
    ];
    const SUN_GMAT_2023_KM: [f64; 3] = [
        148_023_458.11369994,
        -13_515_743.139182923,
        -5_860_205.461166605,
    ];

    /// The brief's requirement on the Sun direction.
    const SUN_DIRECTION_TOL_DEG: f64 = 0.01;
    /// VSOP2000 vs DE405: 11.2 km worst case over 1900-2100 (SOFA), plus 9 km of frame bias
    /// against GMAT, which omits it; 30 km covers both with margin and is 2e-7 of 1 AU.
    const SUN_POSITION_TOL_KM: f64 = 30.0;
    /// moon98 vs ELP/MPP02: 30 km worst case over 1950-2100 (SOFA notes).
    const MOON_POSITION_TOL_KM: f64 = 30.0;
    /// 18 arcsec worst-case direction error of moon98 (SOFA notes).
    const MOON_DIRECTION_TOL_DEG: f64 = 18.0 / 3600.0;

    #[test]
    fn frame_bias_matches_orekit() {
        // Orekit's B maps EME2000 to GCRF, so it is the transpose of ours. The IERS 2003 bias
        // is the same model in both; agreement to 1e-14 is rounding of the printed digits.
        const BIAS_TOL: f64 = 1e-14;
        let ours = icrs_to_eme2000();
        for i in 0..3 {
            for j in 0..3 {
                let diff = (ours[(j, i)] - B_OREKIT[i][j]).abs();
                assert!(diff < BIAS_TOL, "B[{i}][{j}] differs by {diff:e}");
            }
        }
    }

    #[test]
    fn val_sun_against_de440_at_appendix_a_epoch() {
        let sun = sun_eme2000_km(t0()).unwrap();
        let de440 = Vector3::from(SUN_DE440_EME2000_KM);
        let angle = angle_deg(&sun, &de440);
        let dist_err_km = sun.norm() - de440.norm();
        let pos_err_km = (sun - de440).norm();
        println!(
            "Sun vs DE440: angle {angle:.3e} deg, distance error {dist_err_km:.3} km, \
             position error {pos_err_km:.3} km"
        );
        assert!(angle < SUN_DIRECTION_TOL_DEG);
        assert!(pos_err_km < SUN_POSITION_TOL_KM);
    }

    #[test]
    fn val_sun_against_gmat_de405() {
        let epochs = [
            (t0(), SUN_GMAT_2022_KM),
            (
                Epoch::from_gregorian_utc_hms(2023, 3, 15, 12, 0, 0),
                SUN_GMAT_2023_KM,
            ),
        ];
        for (epoch, gmat) in epochs {
            let sun = sun_eme2000_km(epoch).unwrap();
            let gmat = Vector3::from(gmat);
            let angle = angle_deg(&sun, &gmat);
            let pos_err_km = (sun - gmat).norm();
            // GMAT's vector is on ICRF axes; undo our bias to compare like with like.
            let sun_icrs = icrs_to_eme2000().transpose() * sun;
            let icrs_err_km = (sun_icrs - gmat).norm();
            println!(
                "Sun vs GMAT DE405 at {epoch}: angle {angle:.3e} deg, distance error {:.3} km, \
                 position error {pos_err_km:.3} km (on ICRF axes: {icrs_err_km:.3} km)",
                sun.norm() - gmat.norm()
            );
            assert!(angle < SUN_DIRECTION_TOL_DEG);
            assert!(pos_err_km < SUN_POSITION_TOL_KM);
            // Without the bias the only difference is VSOP2000 against DE405.
            assert!(icrs_err_km < 11.2 + 1.0);
        }
    }

    #[test]
    fn gmat_sun_is_on_icrf_axes() {
        // Reference data only: GMAT's DE405 "EarthMJ2000Eq" Sun is DE440's GCRF Sun to within
        // the DE405/DE440 difference (below 1 km), not DE440's EME2000 Sun (9 km away, the
        // frame bias). This is why GMAT omits the bias and why our tolerances allow for it.
        let b = Matrix3::from_fn(|i, j| B_OREKIT[i][j]);
        let de440_eme = Vector3::from(SUN_DE440_EME2000_KM);
        let gmat = Vector3::from(SUN_GMAT_2022_KM);
        let to_gcrf_km = (b * de440_eme - gmat).norm();
        let to_eme_km = (de440_eme - gmat).norm();
        println!("GMAT Sun vs DE440 GCRF {to_gcrf_km:.3} km, vs DE440 EME2000 {to_eme_km:.3} km");
        assert!(to_gcrf_km < 1.0);
        assert!(to_eme_km > 8.0);
    }

    #[test]
    fn val_moon_against_de440_at_appendix_a_epoch() {
        let moon = moon_eme2000_km(t0());
        let de440 = Vector3::from(MOON_DE440_EME2000_KM);
        let angle = angle_deg(&moon, &de440);
        let pos_err_km = (moon - de440).norm();
        println!(
            "Moon vs DE440: angle {:.3} arcsec, distance error {:.3} km, position error \
             {pos_err_km:.3} km",
            angle * 3600.0,
            moon.norm() - de440.norm()
        );
        assert!(angle < MOON_DIRECTION_TOL_DEG);
        assert!(pos_err_km < MOON_POSITION_TOL_KM);
    }

    #[test]
    fn time_arguments_are_tdb_and_tt() {
        // TDB - TT stays below 2 ms (Fairhead & Bretagnon annual amplitude 1.657 ms).
        let e = t0();
        let dt_s = (tdb_days_since_j2000(e) - tt_days_since_j2000(e)) * 86_400.0;
        assert!(dt_s.abs() < 2e-3, "TDB-TT = {dt_s} s");
        let days = tdb_days_since_j2000(e);
        // 2022-08-07T04:36:09 UTC is 16569 s + 37 s (TAI-UTC) + 32.184 s (TT-TAI) past
        // 2022-08-07T00:00 TT, and 2022-08-07T00:00 is 8253.5 days after J2000.0.
        let expected_days = 8_253.5 + (16_569.0 + 37.0 + 32.184) / 86_400.0;
        assert!(
            (days - expected_days).abs() < 2e-3 / 86_400.0,
            "days = {days}"
        );
    }

    /// Maximum difference between the Chebyshev table and the direct theory over 3 days.
    #[test]
    fn chebyshev_matches_direct_theory() {
        // The Moon interpolant of degree 13 on 12-hour arcs is good to under a millimetre;
        // 1e-5 km bounds it with margin. For the Sun the comparison is limited by the direct
        // theory itself: epv00 sums its series to about 1 AU in f64 and takes time as f64
        // Julian years, so its output jitters by about 1e-5 km from one second to the next
        // (second differences at 1 s spacing measured at 1.4e-5 km, against a true curvature
        // of 6e-9 km). 5e-5 km, 3e-13 of 1 AU, bounds that noise; the table is the smoother.
        const CHEB_MOON_TOL_KM: f64 = 1e-5;
        const CHEB_SUN_TOL_KM: f64 = 5e-5;
        let start = t0();
        let end = start + Unit::Day * 3;
        let table = SunMoonEphemeris::new(start, end).unwrap();
        let (mut max_sun_km, mut max_moon_km) = (0.0_f64, 0.0_f64);
        for i in 0..=2_000 {
            let e = start + Unit::Second * (i as f64 * 129.6);
            let fast = table.at(e).unwrap();
            let slow = sun_moon_eme2000_km(e).unwrap();
            max_sun_km = max_sun_km.max((fast.sun_eme2000_km - slow.sun_eme2000_km).norm());
            max_moon_km = max_moon_km.max((fast.moon_eme2000_km - slow.moon_eme2000_km).norm());
        }
        println!("Chebyshev vs direct: Sun {max_sun_km:.3e} km, Moon {max_moon_km:.3e} km");
        assert!(max_sun_km < CHEB_SUN_TOL_KM);
        assert!(max_moon_km < CHEB_MOON_TOL_KM);
    }

    #[test]
    fn outside_table_falls_back_to_direct() {
        let start = t0();
        let table = SunMoonEphemeris::new(start, start + Unit::Hour * 1).unwrap();
        let far = start + Unit::Day * 10;
        let fast = table.at(far).unwrap();
        let slow = sun_moon_eme2000_km(far).unwrap();
        assert_eq!(fast, slow);
    }

    #[test]
    fn out_of_range_is_an_error_not_a_panic() {
        let e = Epoch::from_gregorian_utc_hms(2150, 1, 1, 0, 0, 0);
        assert!(matches!(
            sun_eme2000_km(e),
            Err(ApsisError::OutOfCoverage { .. })
        ));
        assert!(SunMoonEphemeris::new(e, e).is_err());
    }

    #[test]
    fn direct_and_interpolated_cost() {
        // A measurement reported by the test, not a pass/fail criterion beyond a sanity bound
        // (debug-profile timing on a shared machine is noisy).
        let start = t0();
        let table = SunMoonEphemeris::new(start, start + Unit::Day * 2).unwrap();
        let n = 2_000;
        let t = std::time::Instant::now();
        let mut acc = 0.0;
        for i in 0..n {
            let e = start + Unit::Second * (i as f64 * 50.0);
            acc += sun_moon_eme2000_km(e).unwrap().moon_eme2000_km.x;
        }
        let direct_us = t.elapsed().as_secs_f64() * 1e6 / n as f64;
        let t = std::time::Instant::now();
        for i in 0..n {
            let e = start + Unit::Second * (i as f64 * 50.0);
            acc += table.at(e).unwrap().moon_eme2000_km.x;
        }
        let table_us = t.elapsed().as_secs_f64() * 1e6 / n as f64;
        // Of which the UTC -> TDB conversion of the epoch is:
        let t = std::time::Instant::now();
        for i in 0..n {
            let e = start + Unit::Second * (i as f64 * 50.0);
            acc += e.to_tdb_duration().to_seconds() * 1e-9;
        }
        let tdb_us = t.elapsed().as_secs_f64() * 1e6 / n as f64;
        println!(
            "direct {direct_us:.2} us, table {table_us:.3} us per epoch \
             (epoch to TDB alone {tdb_us:.3} us) ({acc:.1})"
        );
        assert!(table_us < direct_us);
    }
}
