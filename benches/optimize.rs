//! Criterion benchmark: one SCvx iteration's linearisation of the paper's Table 2
//! campaign (`problems/fermi-2022-optimized.toml`, full Table 1 force model): one
//! linearisation by parallel central differences through the segment cache, and one
//! subproblem.
//!
//! The whole optimizations (the bundled one, goal 10 s for the whole command, and the
//! robust one of `problems/fermi-2022-robust.toml`, goal at most twice the deterministic)
//! are timed once each in `benches/commands.rs`: criterion's ten samples of them would
//! take several minutes alone.

use std::path::Path;

use apsis::optimize::{self, program::CampaignProblem};
use apsis::schema::problem::Problem;
use apsis::scp::{self, ScpProblem};
use criterion::{criterion_group, criterion_main, Criterion};

fn problem() -> Problem {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    Problem::from_file(&root.join("problems/fermi-2022-optimized.toml"))
        .expect("bundled problem parses")
}

fn bench_optimize(c: &mut Criterion) {
    let p = problem();
    let mut g = c.benchmark_group("optimize");
    g.sample_size(10);
    g.measurement_time(std::time::Duration::from_secs(5));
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
