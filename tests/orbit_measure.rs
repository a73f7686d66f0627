//! The orbit measure does not swing with where it is read (issue 10, item 1).
//!
//! A day-long full-model coast (70x70, Jacchia-Roberts, SRP, Sun and Moon: the bundled
//! problem's force model) of a 563 km circular orbit at 25.6 deg. Drag makes the mean
//! semi-major axis fall smoothly; after a quadratic trend is removed, what is left is the
//! measure's noise. The reference is physical: with no thrust, nothing but drag (and the
//! resonant tesseral terms, whose periods are days) changes the orbit's energy
//! secularly, so a mean semi-major axis that does not depend on where it is read must be
//! flat to within a few m over a day.
//!
//! Run with `cargo test --release --test suite orbit_measure:: -- --nocapture` to see the figures.

use std::path::Path;

use apsis::orbit_measure::{measure, MeanOrbit};
use apsis::scenario::{initial_state, Scenario};
use apsis::schema::problem::Problem;
use hifitime::Duration;

/// Bound on the measure's detrended peak to peak, m (issue 10: "within 10 m").
const MEASURE_P2P_MAX_M: f64 = 10.0;
/// The point Brouwer value must show the swing the measure removes (issue 10 saw about
/// 320 m): at least 100 m, or the test coasts an orbit that does not exercise it.
const POINT_P2P_MIN_M: f64 = 100.0;

fn problem_563_circular(epoch: &str) -> Problem {
    let mut p = Problem::from_file(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/fermi-2022-optimized.toml"),
    )
    .expect("the bundled problem parses");
    p.initial_state.epoch = epoch.into();
    let a = p.initial_state.apsides.as_mut().expect("apsides start");
    a.perigee_alt_km = 563.0;
    a.apogee_alt_km = 563.0;
    p
}

/// Peak to peak of `y(t)` after removing a least-squares quadratic in `t`.
fn detrended_p2p(t: &[f64], y: &[f64]) -> f64 {
    let n = t.len() as f64;
    let tm = t.iter().sum::<f64>() / n;
    let x: Vec<f64> = t.iter().map(|v| (v - tm) / 86400.0).collect();
    // Normal equations of y = c0 + c1 x + c2 x^2.
    let mut ata = [[0.0; 3]; 3];
    let mut aty = [0.0; 3];
    for (xi, yi) in x.iter().zip(y) {
        let row = [1.0, *xi, xi * xi];
        for r in 0..3 {
            aty[r] += row[r] * yi;
            for c in 0..3 {
                ata[r][c] += row[r] * row[c];
            }
        }
    }
    let m = nalgebra::Matrix3::from_fn(|r, c| ata[r][c]);
    let c = m
        .lu()
        .solve(&nalgebra::Vector3::from(aty))
        .expect("regular normal equations");
    let res: Vec<f64> = x
        .iter()
        .zip(y)
        .map(|(xi, yi)| yi - (c[0] + c[1] * xi + c[2] * xi * xi))
        .collect();
    res.iter().cloned().fold(f64::MIN, f64::max) - res.iter().cloned().fold(f64::MAX, f64::min)
}

/// Point Brouwer value and the measure over a day, every `step_s`; returns both
/// detrended peak-to-peak figures, m.
fn drift_p2p_m(epoch: &str, step_s: f64) -> (f64, f64) {
    let p = problem_563_circular(epoch);
    let start = initial_state(&p).expect("initial state").epoch;
    let sc = Scenario::new(p, start + Duration::from_days(1.2)).expect("scenario");
    let prop = sc.propagator().unwrap();
    let day = prop
        .propagate(
            &sc.initial,
            start + Duration::from_days(1.0),
            &[],
            Some(step_s),
        )
        .unwrap();
    let (mut t, mut point, mut avg) = (Vec::new(), Vec::new(), Vec::new());
    for s in &day.samples {
        t.push((s.epoch - start).to_seconds());
        point.push(MeanOrbit::point(s).unwrap().sma_km * 1e3);
        avg.push(measure(&prop, s).unwrap().orbit.sma_km * 1e3);
    }
    let before = detrended_p2p(&t, &point);
    let after = detrended_p2p(&t, &avg);
    eprintln!(
        "563 km circular from {epoch}: detrended mean SMA peak to peak over a day, point Brouwer {before:.1} m, orbit measure {after:.2} m ({} readings)",
        t.len()
    );
    (before, after)
}

#[test]
fn mean_sma_is_flat_over_a_day_at_563_km() {
    let (before, after) = drift_p2p_m("07 Aug 2022 04:36:09.000", 900.0);
    assert!(before > POINT_P2P_MIN_M, "point Brouwer swing {before} m");
    assert!(after < MEASURE_P2P_MAX_M, "orbit measure swing {after} m");
}

/// The same on another epoch (another Sun/Moon geometry, Earth orientation and space
/// weather): the window was not tuned on it.
#[test]
fn mean_sma_is_flat_at_another_epoch() {
    let (before, after) = drift_p2p_m("15 Mar 2023 12:00:00.000", 1200.0);
    assert!(before > POINT_P2P_MIN_M, "point Brouwer swing {before} m");
    assert!(after < MEASURE_P2P_MAX_M, "orbit measure swing {after} m");
}
