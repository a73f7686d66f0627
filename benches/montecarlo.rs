//! Criterion benchmark: a Monte Carlo batch of the paper's single-burn study (section
//! 3) on the full Table 1 force model: every Table 3 error source on, the cheap
//! linear retarget, the 35-minute coast to the burn, the burn and the 1.25-day arc
//! with two stochastic kicks. The nominal design and its sensitivities are built once
//! outside the timing, as a study does.
//!
//! `montecarlo_whole_flow_24_trials` times the whole `apsis montecarlo` flow as the
//! command runs it (`run_montecarlo`, then `write_products`): nominal design and its 18 sensitivity
//! propagations, the nominal trial, 24 trials (the fewest the regression shares
//! accept), regression shares, summaries and plots, into a temporary folder. The
//! 1200-trial command itself is timed from outside, start-up included, with
//! `/usr/bin/time -v apsis montecarlo problems/fermi-2022-appendix-a-mc.toml --quiet`, three runs
//! (README, timing table; `run.log` splits each run by phase with its propagation
//! and force-evaluation counts); this bench splits that figure into its fixed part
//! and its per-trial part.
//!
//! The campaign Monte Carlo (issue 22): `campaign_trial_table2_warm` is one trial of
//! `problems/fermi-2022-table2-mc.toml` as the study flies it (every design and the
//! four-burn deorbit warm-started from the nominal's, 30 s coasts), and
//! `campaign_trial_table2_cold_15s` the same trial the old way (every design from its
//! impulsive seed, the `[integrator]` default 15 s coasts). The whole 1000-trial command
//! is timed by `benches/commands.rs` (`cargo bench --features bench --bench commands`).

use std::path::Path;

use apsis::mc::campaign_mc::CampaignStudy;
use apsis::mc::flow::{montecarlo_settings, run_montecarlo, McOverrides};
use apsis::mc::single_burn::SingleBurnStudy;
use apsis::mc::{McModel, Shard};
use apsis::report::montecarlo::write_products;
use apsis::schema::montecarlo::McSettings;
use apsis::schema::montecarlo_campaign::CampaignMcSettings;
use apsis::schema::problem::Problem;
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
    // Ten samples of a few seconds each at most: the whole set runs in minutes.
    group.sample_size(10);
    group.sampling_mode(criterion::SamplingMode::Flat);
    group.warm_up_time(std::time::Duration::from_secs(1));
    group.measurement_time(std::time::Duration::from_secs(5));
    group.bench_function("single_burn_trial_full_model", |b| {
        b.iter(|| study.trial(&settings, &one).expect("trial"))
    });
    group.bench_function("single_burn_batch_4_trials_full_model", |b| {
        b.iter(|| study.run(&model, Shard::WHOLE, true).expect("batch"))
    });
    let dir = tempfile::tempdir().expect("temporary folder");
    group.bench_function("montecarlo_whole_flow_24_trials", |b| {
        b.iter(|| {
            let overrides = McOverrides {
                trials: Some(24),
                quiet: true,
                ..McOverrides::default()
            };
            write_products(run_montecarlo(&problem, dir.path(), &overrides).expect("whole flow"))
                .expect("products written")
        })
    });
    let table2 = Problem::from_file(&root.join("problems/fermi-2022-table2-mc.toml"))
        .expect("bundled campaign Monte Carlo problem parses");
    let campaign: CampaignMcSettings = table2
        .montecarlo
        .clone()
        .expect("[montecarlo]")
        .try_into()
        .expect("campaign settings");
    let fast = CampaignStudy::new(&table2, campaign.clone()).expect("study builds");
    let slow = CampaignStudy::new(
        &table2,
        CampaignMcSettings {
            integrator: None,
            ..campaign
        },
    )
    .expect("study builds");
    group.bench_function("campaign_trial_table2_warm", |b| {
        b.iter(|| fast.trial(3).expect("trial"))
    });
    group.bench_function("campaign_trial_table2_cold_15s", |b| {
        b.iter(|| slow.trial_cold(3).expect("trial"))
    });
    group.finish();
}

criterion_group!(benches, bench_montecarlo);
criterion_main!(benches);
