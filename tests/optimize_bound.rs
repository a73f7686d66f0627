//! The optimizer's lower bound (`apsis::optimize::bound`, the Jacobi bound) against
//! independent full-model measurements on the bundled Fermi problem (issue 10, item 3):
//!
//! - the Jacobi constant is conserved by the full-model coast up to what drag removes and
//!   the Sun, Moon and solar pressure can add (the integrator's acceleration and the gravity
//!   module's potential are separate computations; a coast of one orbit moves the
//!   potential term by ~0.1 km^2/s^2, so a 1e-5 agreement is a strong check);
//! - at 36 positions around the start orbit a small tangential impulse raises C by at most
//!   `V dv` (the bound's rate), and the post-impulse state's C is at or above the bound's
//!   minimum over the states sharing its Brouwer mean orbit (the bound's target set);
//! - the spread of C over that target set agrees with a second code path (C less its
//!   Keplerian part along a one-day full-model coast) and with the closed forms of its
//!   semi-major-axis, pole-tilt and eccentricity terms (`spread_of_the_target_set`).

use std::path::Path;

use apsis::optimize::{self, bound};
use apsis::schema::problem::Problem;
use apsis::SpacecraftState;
use hifitime::Duration;

fn setup() -> optimize::Setup {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/fermi-2022-optimized.toml");
    optimize::setup(&Problem::from_file(&path).unwrap()).unwrap()
}

#[test]
fn jacobi_constant_is_conserved_on_a_full_model_coast() {
    let s = setup();
    let field = s.jacobi_field();
    let prop = &s.model.propagator;
    let x0 = s.model.initial;
    let period_s = 5700.0;
    let run = prop
        .propagate(
            &x0,
            x0.epoch + Duration::from_seconds(period_s),
            &[],
            Some(60.0),
        )
        .unwrap();
    let (c0, _) = field.jacobi(&x0).unwrap();
    let jb = bound::jacobi_bound(&s.model, &field, &s.surface_forces(), 2169.0).unwrap();
    let mut kinetic_swing: f64 = 0.0;
    for x in &run.samples {
        let (c, _) = field.jacobi(x).unwrap();
        // Drag only lowers C; the third bodies and solar pressure can add at most the
        // bound's budget (computed for the whole window, longer than this orbit).
        assert!(c <= c0 + jb.perturbation_budget_km2s2, "{c} vs {c0}");
        // Conservation to 1e-5 km^2/s^2 over an orbit: drag at 516 km takes ~6e-6 per orbit
        // (20 m/day of semi-major axis at dC/da = mu / 2a^2), the Moon's tide ~1e-5.
        assert!((c - c0).abs() < 2e-5, "C drifted by {:e}", c - c0);
        kinetic_swing = kinetic_swing.max(
            (0.5 * x.velocity_kms.norm_squared() - 0.5 * x0.velocity_kms.norm_squared()).abs(),
        );
    }
    // The check is not empty: the kinetic energy alone swings by far more.
    assert!(kinetic_swing > 1e-2, "{kinetic_swing}");
}

/// A tangential impulse of `dv_kms` (km/s).
fn kick(x: &SpacecraftState, dv_kms: f64) -> SpacecraftState {
    SpacecraftState {
        velocity_kms: x.velocity_kms + x.velocity_kms.normalize() * dv_kms,
        ..*x
    }
}

#[test]
fn impulses_at_36_positions_respect_the_bound() {
    let s = setup();
    let field = s.jacobi_field();
    let prop = &s.model.propagator;
    let x0 = s.model.initial;
    let jb = bound::jacobi_bound(&s.model, &field, &s.surface_forces(), 2169.0).unwrap();
    let period_s = 5690.0;
    let dv_kms = 1e-3; // 1 m/s
    let mut x = x0;
    let mut worst_rate = 0.0_f64;
    let mut least_margin = f64::INFINITY;
    for k in 0..36 {
        let t = x0.epoch + Duration::from_seconds(period_s * k as f64 / 36.0);
        x = prop.propagate(&x, t, &[], None).unwrap().final_state;
        let after = kick(&x, dv_kms);
        let (c_before, _) = field.jacobi(&x).unwrap();
        let (c_after, _) = field.jacobi(&after).unwrap();
        // The bound's rate: dC <= V dv (plus dv^2 / 2 for an impulse, 5e-7 here).
        let rate = (c_after - c_before) / dv_kms;
        worst_rate = worst_rate.max(rate);
        assert!(
            c_after - c_before <= jb.max_relative_speed_kms * dv_kms + 0.5 * dv_kms * dv_kms,
            "position {k}: dC/dv = {rate} > V = {}",
            jb.max_relative_speed_kms
        );
        // The bound's target set: the post-impulse state is one of the states with its own
        // Brouwer mean (a, e, i); its C must not lie below the set's sampled minimum less
        // the grid margin.
        let m =
            apsis::elements::mean::mean_elements(&after.position_km, &after.velocity_kms).unwrap();
        let (lo, hi, _) =
            bound::jacobi_over_mean_orbit(&field, after.epoch, m.sma_km, m.ecc, m.inc_rad).unwrap();
        let floor = lo - bound::GRID_MARGIN * (hi - lo);
        least_margin = least_margin.min(c_after - floor);
        assert!(
            c_after >= floor,
            "position {k}: C {c_after} below the set minimum {floor}"
        );
    }
    println!(
        "worst dC/dv {worst_rate:.6} km/s against V {:.6}; least margin over the set minimum {least_margin:.3e} km^2/s^2",
        jb.max_relative_speed_kms
    );
}

/// The spread of C over the target set against independent references (issue 24 item 4;
/// module docs of `optimize::bound`, "Jacobi bound"). Runs in under a second.
///
/// - **A second code path, the dynamics.** Write `C = C_K(a, e, i) + f`, with
///   `C_K = -mu / 2a - w sqrt(mu a (1 - e^2)) cos i` the two-body Jacobi constant of the
///   point Brouwer mean elements (pole-aligned axes) and `f` what the 70 x 70 field and the
///   terms Brouwer's first-order theory leaves out add. On the target set the mean elements
///   are fixed, so its spread of C is the spread of `f` over the phases (anomaly, node
///   against the Earth). A day of full-model coast from a state on the target orbit runs
///   over those phases through the integrator and the forward (osculating-to-mean) Brouwer
///   map, where the grid uses the inverse map and no integration: `f` along it must spread
///   as much. Achieved: 1.2020e-3 against the grid's 1.2029e-3 km^2/s^2 (8.0e-4 relative;
///   bound 8e-3). The docs' reading, the point mean semi-major axis swinging (306 m) at
///   constant C, gives 1.190e-3 at `dC/da = n a (n - w cos i) / 2` (1.1 % low: the point
///   mean inclination swings too; bound 10 %).
/// - **A closed form, the pole's tilt.** In J2000 axes a node grid tilts the orbit against
///   the true equator by the pole's offset `delta` (precession and nutation since 2000, from
///   the frame's rotation: 2.17e-3 rad), so the true inclination runs over `i +- delta` and
///   C over `2 w sqrt(mu a (1 - e^2)) sin i delta` (7.19e-3 km^2/s^2) besides `f`: the J2000
///   spread lies within the pole-aligned spread of that (triangle inequality). Achieved:
///   8.16e-3, 0.97e-3 from the closed form against the bound 1.20e-3 (the docs' "six times
///   wider").
/// - **A closed form, the eccentricity.** With the mean `a`, `i` fixed, C depends on the
///   mean eccentricity through `-w h` (`h = sqrt(mu a (1 - e^2)) cos i`, the Delaunay
///   momentum the J2 transformation leaves unchanged) and the secular J2 energy
///   `-(mu / a) J2 (R / a)^2 (1/2 - 3/4 sin^2 i) (1 - e^2)^(-3/2)` (the orbit average of the
///   J2 potential): the grid's mean C at `e` lies
///   `[w sqrt(mu a) cos i / 2 - 3/2 (mu / a) J2 (R / a)^2 (1/2 - 3/4 sin^2 i)] (e^2 - e_0^2)`
///   above its mean at `e_0 = 1e-4` (the docs' "below 2e-6 km^2/s^2 for e < 1e-3").
///   Achieved: 1.9e-4 relative at e = 1e-3 and 3e-3 (the J2 term is 1.6 % of it); bound 2e-3.
#[test]
fn spread_of_the_target_set() {
    use apsis::constants::{EARTH_ROTATION_RAD_S, MU_EARTH_KM3S2, R_EARTH_KM};
    use apsis::elements::mean::{mean_to_osculating, BrouwerModel, MeanElements};
    let s = setup();
    let field = s.jacobi_field();
    let epoch = s.model.initial.epoch;
    let (mu, w) = (MU_EARTH_KM3S2, EARTH_ROTATION_RAD_S);
    let (a, inc) = (6941.1363, 25.58_f64.to_radians());
    let c_k = |m: &MeanElements| {
        -mu / (2.0 * m.sma_km)
            - w * (mu * m.sma_km * (1.0 - m.ecc * m.ecc)).sqrt() * m.inc_rad.cos()
    };
    // The grid of `jacobi_over_mean_orbit` (72 anomalies x 36 nodes), in the pole-aligned
    // axes or the J2000 ones: (min, max, mean) of C.
    let att = field.earth.attitude(epoch).unwrap();
    let grid = |ecc: f64, pole_axes: bool| {
        let to_eme2000 = if pole_axes {
            att.eme2000_to_ecef.transpose()
        } else {
            nalgebra::Matrix3::identity()
        };
        let (mut lo, mut hi, mut sum, mut n) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0.0);
        for j in 0..36 {
            for k in 0..72 {
                let raan = std::f64::consts::TAU * j as f64 / 36.0;
                let m = std::f64::consts::TAU * k as f64 / 72.0;
                let mean = MeanElements::new(a, ecc, inc, raan, 0.0, m);
                let (r, v) = mean_to_osculating(&BrouwerModel::earth(), &mean)
                    .unwrap()
                    .to_cartesian(mu)
                    .unwrap();
                let st = SpacecraftState {
                    epoch,
                    position_km: to_eme2000 * r,
                    velocity_kms: to_eme2000 * v,
                    mass_kg: 1.0,
                };
                let (c, _) = field.jacobi(&st).unwrap();
                (lo, hi, sum, n) = (lo.min(c), hi.max(c), sum + c, n + 1.0);
            }
        }
        (lo, hi, sum / n)
    };
    let (lo, hi, mean_c) = grid(1e-4, true);
    let spread = hi - lo;
    // The library's grid is this one.
    let (lib_lo, lib_hi, _) = bound::jacobi_over_mean_orbit(&field, epoch, a, 1e-4, inc).unwrap();
    assert!(
        (lib_lo - lo).abs() < 1e-12 && (lib_hi - hi).abs() < 1e-12,
        "library grid ({lib_lo}, {lib_hi}) against ({lo}, {hi})"
    );

    // 1. The dynamics: f along a day of full-model coast from the target orbit.
    let x0 = optimize::screen::target_state(&s.model, s.model.initial.mass_kg).unwrap();
    let run = s
        .model
        .propagator
        .propagate(&x0, x0.epoch + Duration::from_days(1.0), &[], Some(30.0))
        .unwrap();
    let (mut f_lo, mut f_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut a_lo, mut a_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in &run.samples {
        let m = field.mean_in_pole_axes(x).unwrap();
        let f = field.jacobi(x).unwrap().0 - c_k(&m);
        (f_lo, f_hi) = (f_lo.min(f), f_hi.max(f));
        (a_lo, a_hi) = (a_lo.min(m.sma_km), a_hi.max(m.sma_km));
    }
    let n = (mu / a.powi(3)).sqrt();
    let dc_da = 0.5 * n * a * (n - w * inc.cos());
    let coast = f_hi - f_lo;
    let swing = dc_da * (a_hi - a_lo);
    eprintln!(
        "pole-aligned grid: spread of C {spread:.4e} km^2/s^2; a day of coast: f spreads {coast:.4e} ({:.1e} relative), the point mean a swings {:.1} m ({swing:.4e} km^2/s^2 at dC/da, {:.1e} relative)",
        coast / spread - 1.0,
        1e3 * (a_hi - a_lo),
        swing / spread - 1.0
    );
    assert!(
        (coast / spread - 1.0).abs() < 8e-3,
        "coast {coast:e} against grid {spread:e}"
    );
    assert!(
        (swing / spread - 1.0).abs() < 0.1,
        "swing {swing:e} against grid {spread:e}"
    );

    // 2. The pole's tilt: J2000 axes against pole-aligned ones.
    let pole = att.eme2000_to_ecef.transpose() * nalgebra::Vector3::z();
    let delta = pole.z.clamp(-1.0, 1.0).acos();
    let (jlo, jhi, _) = grid(1e-4, false);
    let tilt = 2.0 * w * (mu * a).sqrt() * inc.sin() * delta;
    eprintln!(
        "J2000 axes: spread of C {:.4e} km^2/s^2; pole offset {delta:.4e} rad, closed form 2 w h sin i delta {tilt:.4e}, difference {:.3e} against the pole-aligned spread {spread:.3e}",
        jhi - jlo,
        (jhi - jlo - tilt).abs()
    );
    // The pole has moved by 0.1-0.2 deg since 2000 (precession 20"/yr in declination).
    assert!((1e-3..4e-3).contains(&delta), "pole offset {delta} rad");
    assert!(
        (jhi - jlo - tilt).abs() <= spread,
        "J2000 spread {} against {tilt} +- {spread}",
        jhi - jlo
    );

    // 3. The eccentricity.
    let j2_energy = mu / a
        * BrouwerModel::earth().j2
        * (R_EARTH_KM / a).powi(2)
        * (0.5 - 0.75 * inc.sin().powi(2));
    let per_e2 = 0.5 * w * (mu * a).sqrt() * inc.cos() - 1.5 * j2_energy;
    for ecc in [1e-3, 3e-3] {
        let (_, _, mean_e) = grid(ecc, true);
        let closed = per_e2 * (ecc * ecc - 1e-8);
        let rel = (mean_e - mean_c) / closed - 1.0;
        eprintln!(
            "e = {ecc:e}: grid mean C moves by {:.4e} km^2/s^2, closed form {closed:.4e} ({rel:.1e} relative)",
            mean_e - mean_c
        );
        assert!(
            rel.abs() < 2e-3,
            "e = {ecc}: {} against {closed}",
            mean_e - mean_c
        );
    }
}

/// The target set covers point mean inclinations within `bound::INC_SWING_RAD` of the
/// start's (module docs of `optimize::bound`): over 1.5 days of full-model coast, from the
/// start orbit and from the 563 km target, the point Brouwer inclination (in Earth-fixed
/// axes) stays that close to its first value.
#[test]
fn point_mean_inclination_stays_within_the_target_sets_range() {
    let s = setup();
    let field = s.jacobi_field();
    let prop = &s.model.propagator;
    let on_target = optimize::screen::target_state(&s.model, s.model.initial.mass_kg).unwrap();
    for (label, x0) in [("start", s.model.initial), ("563 km", on_target)] {
        let run = prop
            .propagate(&x0, x0.epoch + Duration::from_days(1.5), &[], Some(120.0))
            .unwrap();
        let i0 = field.mean_in_pole_axes(&x0).unwrap().inc_rad;
        let worst = run
            .samples
            .iter()
            .map(|x| (field.mean_in_pole_axes(x).unwrap().inc_rad - i0).abs())
            .fold(0.0_f64, f64::max);
        eprintln!(
            "{label}: point mean inclination within {worst:.2e} rad of its start over 1.5 days"
        );
        assert!(worst < bound::INC_SWING_RAD, "{label}: {worst:.3e} rad");
    }
}

/// Issue 23 item 6: the Jacobi bound of a lowering (`problems/fermi-2022-lowering.toml`,
/// 563 x 563 -> 540 x 540 km) is positive, lies at or below the optimized plan and the
/// two-impulse transfer flown in the full model (both feasible plans: the law a bound
/// obeys), and agrees with the closed form of the module docs ("Lowerings").
#[test]
fn lowering_bound_is_positive_below_feasible_plans_and_near_the_closed_form() {
    use apsis::constants::{EARTH_ROTATION_RAD_S, MU_EARTH_KM3S2, R_EARTH_KM};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/fermi-2022-lowering.toml");
    let problem = Problem::from_file(&path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let o = optimize::run_optimize(&problem, dir.path()).unwrap();
    assert_eq!(o.exit_code, 0, "{}", o.status);
    let lb = &o.lower_bound;
    let jb = &lb.jacobi;
    let drag = jb.drag.as_ref().expect("the problem has drag");
    assert!(lb.bound_delta_v_total_m_s > 0.0 && lb.bound_fuel_kg > 0.0);
    assert!(lb.bound_delta_v_total_m_s <= o.evaluation.total_delta_v_m_s);
    assert!(lb.bound_fuel_kg <= o.evaluation.total_fuel_kg);
    assert!(lb.bound_delta_v_total_m_s <= lb.full_model_impulsive_delta_v_m_s);

    // Closed form: circular two-body orbits at the target's semi-major axis plus its
    // tolerance and the start's, Fermi's inclination; the same drag and perturbation terms.
    let s = optimize::setup(&problem).unwrap();
    let t = &s.model.target;
    let (a0, a1) = (R_EARTH_KM + 563.0, t.sma_km() + t.tolerance_km);
    let (mu, w, cos_i) = (
        MU_EARTH_KM3S2,
        EARTH_ROTATION_RAD_S,
        25.58_f64.to_radians().cos(),
    );
    let c = |a: f64| -mu / (2.0 * a) - w * (mu * a).sqrt() * cos_i;
    let v1 = (mu / a1).sqrt();
    let v_rel = (v1 * v1 - 2.0 * w * v1 * a1 * cos_i + w * w * a1 * a1).sqrt();
    let closed_m_s = 1e3 * (c(a0) - c(a1) - drag.work_km2s2 - jb.perturbation_budget_km2s2) / v_rel;
    // The full-model bound differs from it by the spread of C over each end's set of
    // states (the J2 and tesseral terms the two-body C leaves out: 1.2e-3 km^2/s^2 at
    // 563 km, module docs), twice over V = 7.15 km/s: 0.34 m/s.
    const SET_SPREAD_M_S: f64 = 2.0 * 1.2e-3 / 7.15 * 1e3;
    println!(
        "bound {:.4} m/s ({:.4} kg), closed form {closed_m_s:.4} m/s, drag work {:.3e} km^2/s^2 (envelope {:.3e} kg/m^3 at {} km), optimized {:.4} m/s ({:.4} kg), full-model two-impulse {:.4} m/s, two-body {:.4} m/s",
        lb.bound_delta_v_total_m_s,
        lb.bound_fuel_kg,
        drag.work_km2s2,
        drag.density_envelope_kg_m3,
        drag.min_height_km,
        o.evaluation.total_delta_v_m_s,
        o.evaluation.total_fuel_kg,
        lb.full_model_impulsive_delta_v_m_s,
        lb.impulsive_delta_v_m_s,
    );
    assert!(
        (lb.bound_delta_v_total_m_s - closed_m_s).abs() < SET_SPREAD_M_S,
        "bound {} vs closed form {closed_m_s}",
        lb.bound_delta_v_total_m_s
    );
    // Without drag the closed form is the Hohmann figure to first order (module docs):
    // the energy argument loses only what drag could do.
    let no_drag_m_s = 1e3 * (c(a0) - c(a1)) / v_rel;
    assert!((no_drag_m_s - lb.impulsive_delta_v_m_s).abs() < 0.01 * lb.impulsive_delta_v_m_s);
}
