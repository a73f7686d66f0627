//! Criterion benchmark: a Monte Carlo batch of the paper's single-burn study (section
//! 3) on the full Table 1 force model: every Table 3 error source on, the cheap
//! linear retarget, the 35-minute coast to the burn, the burn and the 1.25-day arc
//! with two stochastic kicks. The nominal design and its sensitivities are built once
//! outside the timing, as a study does.
//!
//! The 1200-trial study should take under 2 minutes on 2 cores: 0.2 s of CPU per
//! trial at most. Measured here (release, load about 2): 68 ms for the error-free
//! trial, 165 ms for the batch of four on two threads (82 ms of CPU per trial); the
//! committed study in the test profile took 0.13-0.18 s per trial.

use std::path::Path;

use apsis::io::problem::Problem;
use apsis::mc::flow::montecarlo_settings;
use apsis::mc::single_burn::SingleBurnStudy;
use apsis::mc::{McModel, McSettings, Shard};
use criterion::{criterion_group, criterion_main, Criterion};

fn bench_montecarlo(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let problem = Problem::from_file(&root.join("problems/fermi-2022-appendix-a-mc.toml"))
        .expect("bundled Monte Carlo problem parses");
    let (settings, flow) = montecarlo_settings(&problem).expect("settings");
    let study = SingleBurnStudy::new(&problem, flow).expect("study builds");
    let model = McModel::new(McSettings {
        trials: 4,
        ..settings.clone()
    })
    .expect("model");
    let one = study.zero_plan();
    let mut group = c.benchmark_group("montecarlo");
    group.sample_size(10);
    group.bench_function("single_burn_trial_full_model", |b| {
        b.iter(|| study.trial(&settings, &one).expect("trial"))
    });
    group.bench_function("single_burn_batch_4_trials_full_model", |b| {
        b.iter(|| study.run(&model, Shard::WHOLE, true).expect("batch"))
    });
    group.finish();
}

criterion_group!(benches, bench_montecarlo);
criterion_main!(benches);
