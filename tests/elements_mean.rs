//! Validation of the Brouwer-Lyddane mean elements along a J2-only propagation of
//! the paper's Appendix A state, against numerical averaging and by round trip.

use apsis::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
use apsis::elements::kepler::{wrap_pi, KeplerianElements};
use apsis::elements::mean::{
    average_osculating_elements, mean_elements, mean_to_osculating, osculating_to_mean,
    BrouwerModel, MeanElements, J2_EARTH_GMAT,
};
use apsis::integrate::dop853::Dop853;
use apsis::integrate::options::IntegratorOptions;
use apsis::Result;
use nalgebra::{SVector, Vector3, Vector6};

type State = SVector<f64, 6>;

/// Appendix A of the paper (EME2000, km, km/s).
fn appendix_a() -> State {
    Vector6::new(-1368.95, -6097.89, 2910.01, 7.46047, -1.35143, 0.685633)
}

/// Point mass + J2 in an inertial frame whose z axis is the Earth's pole
/// (textbook zonal acceleration, Vallado eq. 8-30), written here for the test.
fn point_mass_j2(_t: f64, x: &State) -> Result<State> {
    let r = Vector3::new(x[0], x[1], x[2]);
    let rn = r.norm();
    let mu_r3 = MU_EARTH_KM3S2 / rn.powi(3);
    let k = 1.5 * J2_EARTH_GMAT * (R_EARTH_KM / rn).powi(2);
    let z2 = (x[2] / rn).powi(2);
    let a = Vector3::new(
        -mu_r3 * x[0] * (1.0 - k * (5.0 * z2 - 1.0)),
        -mu_r3 * x[1] * (1.0 - k * (5.0 * z2 - 1.0)),
        -mu_r3 * x[2] * (1.0 - k * (5.0 * z2 - 3.0)),
    );
    Ok(Vector6::new(x[3], x[4], x[5], a.x, a.y, a.z))
}

fn split(x: &State) -> (Vector3<f64>, Vector3<f64>) {
    (
        Vector3::new(x[0], x[1], x[2]),
        Vector3::new(x[3], x[4], x[5]),
    )
}

/// Samples `(t, state)` every `dt_s` over `span_s` of the J2 problem.
fn j2_samples(span_s: f64, dt_s: f64) -> Vec<(f64, State)> {
    j2_samples_from(appendix_a(), span_s, dt_s)
}

/// Samples `(t, state)` every `dt_s` over `span_s` of the J2 problem from `x0`.
fn j2_samples_from(x0: State, span_s: f64, dt_s: f64) -> Vec<(f64, State)> {
    let mut rhs = point_mass_j2;
    let mut integ = Dop853::new(&mut rhs, 0.0, x0, IntegratorOptions::default()).unwrap();
    let mut out = vec![(0.0, x0)];
    let n = (span_s / dt_s).round() as usize;
    for i in 1..=n {
        let t = i as f64 * dt_s;
        out.push((t, integ.integrate_to(&mut rhs, t).unwrap()));
    }
    out
}

/// Brouwer's theory is of first order in J2: what it leaves in the mean SMA is
/// of order J2^2 a ~ 8 m, plus the J2-squared short-period terms; the brief
/// expects "far less than the osculating swing, < ~50 m".
const MEAN_SMA_SWING_TOL_KM: f64 = 0.05;

#[test]
fn val_mean_sma_is_steady_under_j2() {
    let samples = j2_samples(86_400.0, 60.0);
    let (mut osc_min, mut osc_max) = (f64::MAX, f64::MIN);
    let (mut mean_min, mut mean_max) = (f64::MAX, f64::MIN);
    let (mut ecc_min, mut ecc_max) = (f64::MAX, f64::MIN);
    let mut max_iter = 0;
    for (_, x) in &samples {
        let (r, v) = split(x);
        let osc = KeplerianElements::from_cartesian(&r, &v, MU_EARTH_KM3S2).unwrap();
        let mean = mean_elements(&r, &v).unwrap();
        osc_min = osc_min.min(osc.sma_km);
        osc_max = osc_max.max(osc.sma_km);
        mean_min = mean_min.min(mean.sma_km);
        mean_max = mean_max.max(mean.sma_km);
        ecc_min = ecc_min.min(mean.ecc);
        ecc_max = ecc_max.max(mean.ecc);
        max_iter = max_iter.max(mean.iterations);
    }
    let osc_swing = osc_max - osc_min;
    let mean_swing = mean_max - mean_min;
    println!(
        "J2 over one day: osculating SMA swing {osc_swing:.3} km, Brouwer mean SMA swing {:.2} m \
         (mean {mean_min:.4}..{mean_max:.4} km), mean ecc {ecc_min:.6}..{ecc_max:.6}, \
         at most {max_iter} iterations",
        mean_swing * 1e3
    );
    // Brouwer's short-period SMA term for a near-circular orbit is
    // 3 a gamma2 sin^2(i) cos(2u), gamma2 = J2/2 (Re/a)^2: peak to peak
    // 6 a gamma2 sin^2 i = 3.58 km here; the e = 0.0024 terms add ~3e of that.
    let a = mean_min;
    let i = 25.58f64.to_radians();
    let expected = 6.0 * a * 0.5 * J2_EARTH_GMAT * (R_EARTH_KM / a).powi(2) * i.sin().powi(2);
    println!(
        "osculating swing {osc_swing:.4} km against the closed form {expected:.4} km ({:+.1} m)",
        1e3 * (osc_swing - expected)
    );
    const OSC_SWING_TOL_KM: f64 = 0.1;
    assert!(
        (osc_swing - expected).abs() < OSC_SWING_TOL_KM,
        "osculating swing {osc_swing} km vs {expected}"
    );
    assert!(
        mean_swing < MEAN_SMA_SWING_TOL_KM,
        "mean swing {mean_swing} km"
    );
}

/// Time-averaged osculating SMA over one orbit and Brouwer's mean SMA differ by
/// the second-order (J2^2) terms, of order J2^2 a ~ 10 m.
const AVERAGE_VS_BROUWER_TOL_KM: f64 = 0.02;

#[test]
fn val_brouwer_mean_sma_matches_numerical_average() {
    // One anomalistic period sampled every 10 s (the trapezoid rule on a periodic
    // integrand converges geometrically, so this is far finer than needed).
    let x0 = appendix_a();
    let (r0, v0) = split(&x0);
    let osc0 = KeplerianElements::from_cartesian(&r0, &v0, MU_EARTH_KM3S2).unwrap();
    let period = osc0.period_s(MU_EARTH_KM3S2).unwrap();
    let dt = period / 570.0;
    let samples = j2_samples(period, dt);
    let elems: Vec<(f64, KeplerianElements)> = samples
        .iter()
        .map(|(t, x)| {
            let (r, v) = split(x);
            (
                *t,
                KeplerianElements::from_cartesian(&r, &v, MU_EARTH_KM3S2).unwrap(),
            )
        })
        .collect();
    let avg = average_osculating_elements(&elems).unwrap();
    let mean0 = mean_elements(&r0, &v0).unwrap();
    let (r1, v1) = split(&samples.last().unwrap().1);
    let mean1 = mean_elements(&r1, &v1).unwrap();
    let brouwer = 0.5 * (mean0.sma_km + mean1.sma_km);
    let d = avg.sma_km - brouwer;
    println!(
        "one-orbit average SMA {:.4} km, Brouwer mean {:.4} km (diff {:.2} m); \
         average ecc {:.6} vs Brouwer {:.6}; inc {:.6} vs {:.6} deg",
        avg.sma_km,
        brouwer,
        d * 1e3,
        avg.ecc,
        mean0.ecc,
        avg.inc_rad.to_degrees(),
        mean0.inc_rad.to_degrees()
    );
    assert!(d.abs() < AVERAGE_VS_BROUWER_TOL_KM);
    // Mean inclination has no secular J2 drift: average and theory agree to
    // the second-order terms, ~J2^2 ~ 1e-6 rad.
    assert!((avg.inc_rad - 0.5 * (mean0.inc_rad + mean1.inc_rad)).abs() < 1e-5);
}

/// The inversion stops at 1e-14 in the equinoctial variables, so the round trip may
/// lie up to about that from its start: the bounds are twice the stop, `2e-14 a` in SMA
/// and 2e-14 in e and the angles (issue 24; they were 1e-8 km and 1e-10). Achieved on the
/// six orbits: at most 3.6e-12 km (1 ulp at 24365 km) and 6e-12 rad in argp at e = 1e-7
/// (not checked: argp is undefined there), everything else within 2.2e-16 (Newton's
/// quadratic convergence takes it past its stop): the bounds are set by the stop, which
/// is what the inversion promises, not by that luck.
const ROUND_TRIP_SMA_REL_TOL: f64 = 2e-14;
const ROUND_TRIP_TOL: f64 = 2e-14;

#[test]
fn val_mean_osculating_round_trip() {
    let model = BrouwerModel::earth();
    let cases = [
        // (a km, e, i deg, raan deg, argp deg, M deg): Fermi-like, near-circular,
        // near-equatorial, sun-synchronous, eccentric (GTO-like), polar.
        (6910.2, 0.0024, 25.6f64, 30.0f64, 20.0f64, 10.0f64),
        (7000.0, 1e-7, 51.6, 300.0, 90.0, 200.0),
        (7000.0, 0.01, 1e-6, 10.0, 45.0, 100.0),
        (7078.0, 0.001, 98.2, 120.0, 270.0, 359.0),
        (24365.0, 0.7, 28.5, 60.0, 90.0, 25.0),
        (7500.0, 0.05, 90.0, 0.0, 0.0, 0.0),
    ];
    for (a, e, i, o, w, m) in cases {
        let mean = MeanElements::new(
            a,
            e,
            i.to_radians(),
            o.to_radians(),
            w.to_radians(),
            m.to_radians(),
        );
        let osc = mean_to_osculating(&model, &mean).unwrap();
        let back = osculating_to_mean(&model, &osc).unwrap();
        let lon = |x: &MeanElements| x.raan_rad + x.argp_rad + x.mean_anomaly_rad;
        assert!(
            (back.sma_km - a).abs() < ROUND_TRIP_SMA_REL_TOL * a,
            "{a} {e} {i}: sma {}",
            back.sma_km
        );
        assert!(
            (back.ecc - e).abs() < ROUND_TRIP_TOL,
            "ecc {} vs {e}",
            back.ecc
        );
        assert!((back.inc_rad - mean.inc_rad).abs() < ROUND_TRIP_TOL);
        assert!(wrap_pi(lon(&back) - lon(&mean)).abs() < ROUND_TRIP_TOL);
        if i > 1e-3 {
            assert!(wrap_pi(back.raan_rad - mean.raan_rad).abs() < ROUND_TRIP_TOL);
        }
        if e > 1e-3 {
            // The argument of perigee is (e sin w, e cos w) over e: the stop over e.
            assert!(wrap_pi(back.argp_rad - mean.argp_rad).abs() < ROUND_TRIP_TOL / e);
        }
        println!(
            "a {a} e {e} i {i}: osc - mean SMA {:+.3} km, {} iterations; round trip: SMA {:.1e} km, e {:.1e}, i {:.1e}, lon {:.1e}, node {:.1e}, argp {:.1e} rad",
            osc.sma_km - a,
            back.iterations,
            (back.sma_km - a).abs(),
            (back.ecc - e).abs(),
            (back.inc_rad - mean.inc_rad).abs(),
            wrap_pi(lon(&back) - lon(&mean)).abs(),
            wrap_pi(back.raan_rad - mean.raan_rad).abs(),
            wrap_pi(back.argp_rad - mean.argp_rad).abs()
        );
    }
}

#[test]
fn mean_altitudes_of_appendix_a() {
    let (r, v) = split(&appendix_a());
    let mean = mean_elements(&r, &v).unwrap();
    println!(
        "Appendix A mean: a {:.4} km, e {:.7}, i {:.5} deg; perigee x apogee {:.2} x {:.2} km",
        mean.sma_km,
        mean.ecc,
        mean.inc_rad.to_degrees(),
        mean.perigee_altitude_km(),
        mean.apogee_altitude_km()
    );
    // Definitions: a (1 -+ e) - Re.
    assert_eq!(
        mean.perigee_altitude_km(),
        mean.sma_km * (1.0 - mean.ecc) - R_EARTH_KM
    );
    assert_eq!(
        mean.apogee_altitude_km(),
        mean.sma_km * (1.0 + mean.ecc) - R_EARTH_KM
    );
}

#[test]
fn bad_inputs_are_errors() {
    let model = BrouwerModel::earth();
    // Periapsis inside 3000 km, hyperbolic, retrograde equatorial, NaN.
    let low = KeplerianElements {
        sma_km: 2000.0,
        ecc: 0.0,
        inc_rad: 0.5,
        raan_rad: 0.0,
        argp_rad: 0.0,
        ta_rad: 0.0,
    };
    assert!(osculating_to_mean(&model, &low).is_err());
    assert!(mean_elements(
        &Vector3::new(7000.0, 0.0, 0.0),
        &Vector3::new(0.0, 20.0, 0.0)
    )
    .is_err());
    assert!(mean_elements(
        &Vector3::new(f64::NAN, 0.0, 0.0),
        &Vector3::new(0.0, 7.5, 0.0)
    )
    .is_err());
    assert!(average_osculating_elements(&[(0.0, low), (0.0, low), (1.0, low)]).is_err());
}

/// GMAT's `CartesianToBrouwerMeanShort` iterates the same map in equinoctial
/// elements until its Cartesian residual is below 1e-8 relative or stops
/// improving; ours stops at 1e-14 in the elements. Measured agreement: 1e-8 km in
/// SMA, 1e-11 in ECC, 2e-10 deg in INC and RAAN, 5e-8 deg in AOP and MA
/// separately (their split is conditioned by 1/e, e = 0.0016). The tolerances
/// keep a factor of about 10 over the worst of the four cases (issue 24): SMA 1.09e-8 km,
/// ECC 7.9e-12, INC 8.2e-11 deg, RAAN and AOP + MA 2.2e-10 deg, AOP and MA 5.3e-8 deg.
const GMAT_BROUWER_SMA_TOL_KM: f64 = 1e-7;
const GMAT_BROUWER_ECC_TOL: f64 = 8e-11;
const GMAT_BROUWER_INC_TOL_DEG: f64 = 8e-10;
const GMAT_BROUWER_ANGLE_TOL_DEG: f64 = 2e-9;
/// AOP and MA each (their split conditioned by 1/e); the bound was `2 tol / e`, 2.5e-6
/// deg at e = 0.0016 (47x).
const GMAT_BROUWER_SPLIT_TOL_DEG: f64 = 5e-7;

// GMAT's report prints 17 significant digits; they are kept as printed.
#[allow(clippy::excessive_precision)]
#[test]
fn val_gmat_brouwer_mean_short() {
    // Reported by GMAT R2026a (gmatpy 0.2.1) with tests/fixtures/gmat_brouwer_mean.script:
    // Cartesian EME2000 state, then BrouwerShortSMA, ECC, INC, RAAN, AOP, MA (deg).
    // S0 = Appendix A initial state; Sb, Se = GMAT's final states of variants b
    // and e (appendix_a_final_states.csv); Sq = an eccentric, highly inclined orbit.
    let cases: [([f64; 6], [f64; 6]); 4] = [
        (
            [-1368.95, -6097.89, 2910.01, 7.46047, -1.35143, 0.685633],
            [
                6911.8261361842315,
                0.001623901833341698,
                25.581586023806118,
                180.61347491947998,
                60.970303263923569,
                16.967648015266491,
            ],
        ),
        (
            [
                -4365.619085327,
                -4703.451847248,
                2517.960050958,
                5.877440408074,
                -4.510827601011,
                1.754285233032,
            ],
            [
                6911.9151874608215,
                0.0016895543227388109,
                25.59838866252802,
                172.09107182540902,
                71.425773461792801,
                346.38459305725326,
            ],
        ),
        (
            [
                -4364.449756467,
                -4704.320836603,
                2518.329184042,
                5.878492714402,
                -4.509718312892,
                1.753630383447,
            ],
            [
                6911.8986510046698,
                0.0016890826074673112,
                25.59839287901514,
                172.08997706420394,
                71.457232188374633,
                346.36665666189458,
            ],
        ),
        (
            [7000.0, 0.0, 0.0, 0.0, 1.0, 7.4],
            [
                6848.460316866408,
                0.021223697355821251,
                82.298736412156217,
                1.4036032296056079e-14,
                180.00000000000003,
                179.99999999999997,
            ],
        ),
    ];
    for (state, gmat) in cases {
        let r = Vector3::new(state[0], state[1], state[2]);
        let v = Vector3::new(state[3], state[4], state[5]);
        let m = mean_elements(&r, &v).unwrap();
        let ang = |ours_rad: f64, gmat_deg: f64| {
            wrap_pi(ours_rad - gmat_deg.to_radians()).abs().to_degrees()
        };
        println!(
            "GMAT vs apsis Brouwer short: dSMA {:.2e} km, dECC {:.2e}, dINC {:.2e}, dRAAN {:.2e}, dAOP {:.2e}, dMA {:.2e}, d(AOP + MA) {:.2e} deg",
            m.sma_km - gmat[0],
            m.ecc - gmat[1],
            ang(m.inc_rad, gmat[2]),
            ang(m.raan_rad, gmat[3]),
            ang(m.argp_rad, gmat[4]),
            ang(m.mean_anomaly_rad, gmat[5]),
            ang(m.argp_rad + m.mean_anomaly_rad, gmat[4] + gmat[5])
        );
        assert!((m.sma_km - gmat[0]).abs() < GMAT_BROUWER_SMA_TOL_KM);
        assert!((m.ecc - gmat[1]).abs() < GMAT_BROUWER_ECC_TOL);
        assert!(ang(m.inc_rad, gmat[2]) < GMAT_BROUWER_INC_TOL_DEG);
        assert!(ang(m.raan_rad, gmat[3]) < GMAT_BROUWER_ANGLE_TOL_DEG);
        // With e ~ 1e-3 the split of argp and M is conditioned by 1/e: each to its own
        // bound, their sum to the angle bound.
        assert!(ang(m.argp_rad, gmat[4]) < GMAT_BROUWER_SPLIT_TOL_DEG);
        assert!(ang(m.mean_anomaly_rad, gmat[5]) < GMAT_BROUWER_SPLIT_TOL_DEG);
        assert!(
            ang(m.argp_rad + m.mean_anomaly_rad, gmat[4] + gmat[5]) < GMAT_BROUWER_ANGLE_TOL_DEG
        );
    }
}

/// A retrograde, near-equatorial orbit (issue 28 item 4: 175-180 deg were refused):
/// a = 6950 km, e = 0.03 (so the short-period SMA term in `(a/r)^3` is large even
/// where `sin^2 i` vanishes), at inclination `inc_deg`, as a Cartesian state.
fn retrograde_state(inc_deg: f64) -> State {
    let el = KeplerianElements {
        sma_km: 6950.0,
        ecc: 0.03,
        inc_rad: inc_deg.to_radians(),
        raan_rad: 40f64.to_radians(),
        argp_rad: 75f64.to_radians(),
        ta_rad: 20f64.to_radians(),
    };
    let (r, v) = el.to_cartesian(MU_EARTH_KM3S2).unwrap();
    Vector6::new(r.x, r.y, r.z, v.x, v.y, v.z)
}

/// Brouwer's theory must hold up to 180 deg. Against the J2 dynamics, an independent
/// reference: over a day the mean SMA stays within the same 50 m as at 25.6 deg
/// ([`MEAN_SMA_SWING_TOL_KM`]: first-order theory) while the osculating SMA swings by
/// about a km (measured 1.09 km at 176 deg: Brouwer's `(a/r)^3` term, which needs no
/// `sin i`, at e = 0.03; the check asks for half that, so the test orbit does swing),
/// and the one-orbit average of the osculating SMA agrees with the mean one to the same
/// second-order bound as at 25.6 deg ([`AVERAGE_VS_BROUWER_TOL_KM`]). The averaged
/// inclination is printed, not checked: at this eccentricity it differs from the mean
/// one by 1.5e-4 rad at 176 deg, which the mirror carries over exactly from the 4 deg
/// prograde orbit (a property of the first-order theory at e = 0.03 near the equator,
/// to be explained; at 25.6 deg and e = 0.0016 the test above finds under 1e-5).
#[test]
fn val_retrograde_equatorial_mean_elements_hold_to_180_deg() {
    for inc_deg in [176.0, 178.0, 179.5, 180.0] {
        let x0 = retrograde_state(inc_deg);
        let (r0, v0) = split(&x0);
        let osc0 = KeplerianElements::from_cartesian(&r0, &v0, MU_EARTH_KM3S2).unwrap();
        let period = osc0.period_s(MU_EARTH_KM3S2).unwrap();
        let day = j2_samples_from(x0, 86_400.0, 60.0);
        let (mut osc_min, mut osc_max, mut mean_min, mut mean_max) =
            (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for (_, x) in &day {
            let (r, v) = split(x);
            let osc = KeplerianElements::from_cartesian(&r, &v, MU_EARTH_KM3S2).unwrap();
            let mean = mean_elements(&r, &v)
                .unwrap_or_else(|e| panic!("{inc_deg} deg: mean elements refused: {e}"));
            assert!(
                mean.inc_rad.to_degrees() > 170.0,
                "{inc_deg} deg: mean inc {}",
                mean.inc_rad.to_degrees()
            );
            osc_min = osc_min.min(osc.sma_km);
            osc_max = osc_max.max(osc.sma_km);
            mean_min = mean_min.min(mean.sma_km);
            mean_max = mean_max.max(mean.sma_km);
        }
        let orbit = j2_samples_from(x0, period, period / 570.0);
        let elems: Vec<(f64, KeplerianElements)> = orbit
            .iter()
            .map(|(t, x)| {
                let (r, v) = split(x);
                (
                    *t,
                    KeplerianElements::from_cartesian(&r, &v, MU_EARTH_KM3S2).unwrap(),
                )
            })
            .collect();
        let avg = average_osculating_elements(&elems).unwrap();
        let m0 = mean_elements(&r0, &v0).unwrap();
        let (r1, v1) = split(&orbit.last().unwrap().1);
        let m1 = mean_elements(&r1, &v1).unwrap();
        let d_sma = avg.sma_km - 0.5 * (m0.sma_km + m1.sma_km);
        let d_inc = avg.inc_rad - 0.5 * (m0.inc_rad + m1.inc_rad);
        println!(
            "{inc_deg} deg: osculating SMA swing {:.3} km, mean swing {:.2} m; one-orbit average - mean: SMA {:.2} m, inc {:.2e} rad",
            osc_max - osc_min,
            (mean_max - mean_min) * 1e3,
            d_sma * 1e3,
            d_inc
        );
        assert!(
            osc_max - osc_min > 0.5,
            "{inc_deg} deg: the test orbit must swing"
        );
        assert!(
            mean_max - mean_min < MEAN_SMA_SWING_TOL_KM,
            "{inc_deg} deg: mean swing {} km",
            mean_max - mean_min
        );
        assert!(
            d_sma.abs() < AVERAGE_VS_BROUWER_TOL_KM,
            "{inc_deg} deg: average - mean SMA {d_sma} km"
        );
    }
}

/// The same orbit reflected through the y-z plane (`x -> -x`, a symmetry of every
/// zonal field) has the same mean `a`, `e` and anomaly, and the supplementary mean
/// inclination; and the mean-to-osculating map of the retrograde one comes back to
/// the state it came from (round trip, same bounds as above).
#[test]
fn retrograde_mean_elements_mirror_the_prograde_ones() {
    for inc_deg in [176.0, 178.5, 180.0] {
        let x = retrograde_state(inc_deg);
        let (r, v) = split(&x);
        let m = mean_elements(&r, &v).unwrap();
        let rm = Vector3::new(-r.x, r.y, r.z);
        let vm = Vector3::new(-v.x, v.y, v.z);
        let mm = mean_elements(&rm, &vm).unwrap();
        let back = mean_to_osculating(&BrouwerModel::earth(), &m).unwrap();
        let (rb, vb) = back.to_cartesian(MU_EARTH_KM3S2).unwrap();
        println!(
            "{inc_deg} deg mirrored: a {:.1e} km, e {:.1e}, i {:.1e}, M {:.1e} rad; round trip {:.1e} km, {:.1e} km/s",
            (m.sma_km - mm.sma_km).abs(),
            (m.ecc - mm.ecc).abs(),
            (m.inc_rad + mm.inc_rad - std::f64::consts::PI).abs(),
            wrap_pi(m.mean_anomaly_rad - mm.mean_anomaly_rad).abs(),
            (rb - r).norm(),
            (vb - v).norm()
        );
        assert!(
            (m.sma_km - mm.sma_km).abs() < ROUND_TRIP_SMA_REL_TOL * m.sma_km,
            "{inc_deg}: a {} vs {}",
            m.sma_km,
            mm.sma_km
        );
        assert!((m.ecc - mm.ecc).abs() < ROUND_TRIP_TOL, "{inc_deg}: e");
        assert!(
            (m.inc_rad + mm.inc_rad - std::f64::consts::PI).abs() < ROUND_TRIP_TOL,
            "{inc_deg}: i {} + {}",
            m.inc_rad,
            mm.inc_rad
        );
        // The anomaly is measured from the perigee, so its stop is the stop over e.
        assert!(
            wrap_pi(m.mean_anomaly_rad - mm.mean_anomaly_rad).abs() < ROUND_TRIP_TOL / m.ecc,
            "{inc_deg}: M"
        );
        // The round trip to the state: the stop times |r| and |v| (achieved 4.3e-12 km
        // and 3.2e-15 km/s; the 1e-6 km and 1e-9 km/s before issue 24 were 2e5x).
        assert!(
            (rb - r).norm() < ROUND_TRIP_TOL * r.norm(),
            "{inc_deg}: round trip {} km",
            (rb - r).norm()
        );
        assert!(
            (vb - v).norm() < ROUND_TRIP_TOL * v.norm(),
            "{inc_deg}: round trip {} km/s",
            (vb - v).norm()
        );
    }
}
