//! Criterion benchmark: the whole optimization of the paper's Table 2 campaign
//! (`problems/fermi-2022-optimized.toml`, full Table 1 force model): setup (models, seed),
//! the SCvx run from each start (one by default) with every iterate verified, the targeter
//! polish and the full end-of-life check; not the equal-orbit re-run of the hand design or
//! the report that `apsis optimize` adds. Target (issue 10): the whole command under 30 s
//! on 2 cores.
//!
//! The robust optimization of `problems/fermi-2022-robust.toml` (the same campaign with the
//! chance-constrained reserve, issue 22: the second-order cone in every subproblem and the
//! linear covariance at every evaluation; target: at most twice the deterministic one) is
//! benchmarked beside it, without its Monte Carlo verification.
//!
//! One SCvx iteration alone is benchmarked too (one linearisation of the campaign by
//! parallel central differences through the segment cache, and one subproblem).

use std::path::Path;

use apsis::io::problem::Problem;
use apsis::optimize::{self, problem::CampaignProblem};
use apsis::scp::{self, ScpProblem};
use criterion::{criterion_group, criterion_main, Criterion};

fn problem() -> Problem {
    bundled("fermi-2022-optimized.toml")
}

fn bundled(name: &str) -> Problem {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    Problem::from_file(&root.join("problems").join(name)).expect("bundled problem parses")
}

fn bench_optimize(c: &mut Criterion) {
    let p = problem();
    let mut g = c.benchmark_group("optimize");
    g.sample_size(10);
    g.bench_function(
        "table2 whole optimization (setup, seed, starts, polish, EOL)",
        |b| {
            b.iter(|| {
                let setup = optimize::setup(&p).unwrap();
                let seed = setup.seed().unwrap();
                let (o, _) = optimize::optimize_multistart(&setup, &seed).unwrap();
                assert!(matches!(o.status, scp::ScpStatus::Converged));
                o.run.total_fuel_kg
            })
        },
    );
    let robust = bundled("fermi-2022-robust.toml");
    g.bench_function(
        "table2 robust optimization, reserve_probability 0.99 (setup, seed, starts, polish, EOL)",
        |b| {
            b.iter(|| {
                let setup = optimize::setup(&robust).unwrap();
                let seed = setup.seed().unwrap();
                let (o, _) = optimize::optimize_multistart(&setup, &seed).unwrap();
                o.run.total_fuel_kg
            })
        },
    );
    let setup = optimize::setup(&p).unwrap();
    let seed = setup.seed().unwrap();
    g.bench_function(
        "table2 one linearisation (10 variables, central differences)",
        |b| {
            b.iter(|| {
                // A fresh problem each time, so the segment cache starts empty as at a new iterate.
                let pr = CampaignProblem::new(setup.model.clone(), seed.clone(), 1.0, 0.125);
                let x = seed.to_vector();
                let v = pr.evaluate(&x).unwrap();
                scp::linearize::linearize(&pr, &x, v, true).unwrap()
            })
        },
    );
    g.finish();
}

criterion_group!(benches, bench_optimize);
criterion_main!(benches);
