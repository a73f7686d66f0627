//! The optimizer's lower bound (`apsis::optimize::bound`, the Jacobi bound) against
//! independent full-model measurements on the bundled Fermi problem (issue 10, item 3):
//!
//! - the Jacobi constant is conserved by the full-model coast up to what drag removes and
//!   the Sun, Moon and solar pressure can add (the integrator's acceleration and the gravity
//!   module's potential are separate computations; a coast of one orbit moves the
//!   potential term by ~0.1 km^2/s^2, so a 1e-5 agreement is a strong check);
//! - at 36 positions around the start orbit a small tangential impulse raises C by at most
//!   `V dv` (the bound's rate), and the post-impulse state's C is at or above the bound's
//!   minimum over the states sharing its Brouwer mean orbit (the bound's target set).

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

/// Diagnostic (prints only): where the spread of C over the target set comes from, with the
/// elements in J2000 axes (the node then tilts the orbit against the true equator) and in
/// the bound's pole-aligned axes.
#[test]
#[ignore = "diagnostic print; run with --ignored --nocapture"]
fn spread_of_the_target_set() {
    use apsis::elements::mean::{mean_to_osculating, BrouwerModel, MeanElements};
    let s = setup();
    let field = s.jacobi_field();
    let epoch = s.model.initial.epoch;
    let (lo, hi, _) =
        bound::jacobi_over_mean_orbit(&field, epoch, 6941.1363, 1e-4, 25.58_f64.to_radians())
            .unwrap();
    println!(
        "pole-aligned axes, 72 x 36 grid: spread of C {:.3e} km^2/s^2",
        hi - lo
    );
    for ecc in [1e-4, 1e-3, 3e-3] {
        for (label, vary_node) in [("anomaly", false), ("node", true)] {
            let mut lo = f64::INFINITY;
            let mut hi = f64::NEG_INFINITY;
            for k in 0..72 {
                let x = std::f64::consts::TAU * k as f64 / 72.0;
                let (raan, m) = if vary_node { (x, 0.0) } else { (0.0, x) };
                let mean = MeanElements::new(6941.1363, ecc, 25.58_f64.to_radians(), raan, 0.0, m);
                let (r, v) = mean_to_osculating(&BrouwerModel::earth(), &mean)
                    .unwrap()
                    .to_cartesian(apsis::constants::MU_EARTH_KM3S2)
                    .unwrap();
                let st = SpacecraftState {
                    epoch,
                    position_km: r,
                    velocity_kms: v,
                    mass_kg: 1.0,
                };
                let (c, _) = field.jacobi(&st).unwrap();
                lo = lo.min(c);
                hi = hi.max(c);
            }
            println!(
                "e = {ecc:e}, varying the {label}: spread of C {:.3e} km^2/s^2",
                hi - lo
            );
        }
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
