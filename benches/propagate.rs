//! Criterion benchmark: the full Table 1 force model (EGM96 70x70, Sun, Moon, SRP with
//! conical shadow, Jacchia-Roberts at constant flux) propagating the paper's Appendix A
//! state for 1.25 days, at the integrator defaults (Störmer-Cowell coasts at 15 s; the
//! bundled problem has no `[integrator]` table), and with DOP853 on the coasts too at its
//! own defaults (rel 1e-10, abs 1e-10, max step 60 s) for comparison.
//!
//! Peers on this machine class (reference README): satkit 0.39 s, Orekit 1.7 s,
//! GMAT 2.3 s. The accuracy of both settings against a tight DOP853 run (rel 1e-13, abs
//! 1e-13, max step 30 s, the reference of `tests/prop_convergence.rs` but one decade looser)
//! is printed once before timing.

use std::path::Path;

use apsis::scenario::Scenario;
use apsis::schema::problem::Problem;
use apsis::time::parse_epoch;
use criterion::{criterion_group, criterion_main, Criterion};

/// The bundled problem, at the integrator defaults or at the given (rel, abs, max step s).
fn scenario(tolerances: Option<(f64, f64, f64)>) -> Scenario {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut problem = Problem::from_file(&root.join("problems/fermi-2022-appendix-a.toml"))
        .expect("bundled problem parses");
    if let Some((rel_tol, abs_tol, max_step_s)) = tolerances {
        problem.integrator.rel_tol = rel_tol;
        problem.integrator.abs_tol = abs_tol;
        problem.integrator.max_step_s = max_step_s;
    }
    let end = parse_epoch("2022-08-08T10:36:09.000").unwrap();
    Scenario::new(problem, end).expect("scenario builds")
}

fn bench_propagate(c: &mut Criterion) {
    let end = parse_epoch("2022-08-08T10:36:09.000").unwrap();
    let default = scenario(None);
    let mut tight = scenario(Some((1e-13, 1e-13, 30.0)));
    tight.settings.coast_step_s = None;
    let mut dop853 = scenario(None);
    dop853.settings.coast_step_s = None;
    let p_default = default.propagator().unwrap();
    let p_tight = tight.propagator().unwrap();
    let p_dop853 = dop853.propagator().unwrap();
    let b = p_tight.propagate(&tight.initial, end, &[], None).unwrap();
    for (name, sc, p) in [
        ("defaults (Störmer-Cowell coasts)", &default, &p_default),
        ("DOP853 throughout", &dop853, &p_dop853),
    ] {
        let a = p.propagate(&sc.initial, end, &[], None).unwrap();
        eprintln!(
            "full model, 1.25 days, {name}: {} force evaluations; {:.4} m from the DOP853 rel 1e-13 / 30 s run ({} evaluations)",
            a.stats.rhs_evaluations,
            (a.final_state.position_km - b.final_state.position_km).norm() * 1e3,
            b.stats.rhs_evaluations
        );
    }
    let mut group = c.benchmark_group("propagate");
    group.sample_size(10);
    group.warm_up_time(std::time::Duration::from_secs(1));
    group.measurement_time(std::time::Duration::from_secs(5));
    group.bench_function("appendix_a_full_model_1.25d", |bch| {
        bch.iter(|| {
            p_default
                .propagate(&default.initial, end, &[], None)
                .unwrap()
        })
    });
    group.bench_function("appendix_a_full_model_1.25d_dop853", |bch| {
        bch.iter(|| p_dop853.propagate(&dop853.initial, end, &[], None).unwrap())
    });
    group.bench_function("appendix_a_full_model_1.25d_with_setup", |bch| {
        bch.iter(|| {
            let s = scenario(None);
            s.propagator()
                .unwrap()
                .propagate(&s.initial, end, &[], None)
                .unwrap()
        })
    });
    // The peers' speed table (shared/peers/speed) times variant b: EGM96 70x70 only.
    let mut b = scenario(None);
    b.problem.force_model.third_bodies.clear();
    b.problem.force_model.srp = None;
    b.problem.force_model.drag = None;
    let b = Scenario::new(b.problem, end).unwrap();
    let p_b = b.propagator().unwrap();
    group.bench_function("appendix_a_egm96_70x70_only_1.25d", |bch| {
        bch.iter(|| p_b.propagate(&b.initial, end, &[], None).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench_propagate);
criterion_main!(benches);
