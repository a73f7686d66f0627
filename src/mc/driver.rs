//! The parallel Monte Carlo driver: draw each trial's plan, hand it to a trial
//! closure (the propagation), collect the outcomes in trial order.
//!
//! Every random input is drawn from the trial's own streams before the closure runs
//! ([`super::plan`]), so the results are bit-identical whatever the number of rayon
//! threads and whatever shard a trial falls in, provided the closure itself is
//! deterministic.

use std::ops::Range;

use hifitime::Duration;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use super::plan::{McModel, TrialPlan};
use super::results::{ResultsTable, Shard, StudyHeader, TrialInputs, TrialOutcome, TrialRecord};
use crate::schema::montecarlo::fnv1a_64;
use crate::{ApsisError, Result};

/// How to run a batch of trials.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// Length of the post-burn arc over which stochastic kicks are drawn.
    pub post_burn_arc: Duration,
    /// Hide the progress bar.
    pub quiet: bool,
    /// What the progress bar calls the batch (for example "trials" or the source
    /// of a one-source study).
    pub label: &'static str,
    /// Hash of everything else that defines the study (problem file, force model,
    /// targeter), folded into the results' `config_hash`; 0 if none.
    pub extra_config_hash: u64,
    /// Nominal final state (EME2000 km, km/s) for the RIC columns, if known.
    pub nominal_final: Option<[f64; 6]>,
}

/// Run the trials `trials` in parallel and return their records in trial order.
/// The first failing trial (lowest index among those that failed) aborts the batch
/// with an error naming it.
pub fn run_trials<F>(
    model: &McModel,
    trials: Range<u64>,
    options: &RunOptions,
    trial_fn: F,
) -> Result<Vec<TrialRecord>>
where
    F: Fn(&TrialPlan) -> Result<TrialOutcome> + Sync,
{
    let progress = progress_bar(
        trials.end.saturating_sub(trials.start),
        options.label,
        options.quiet,
    );
    // `panic_fuse`: a batch cancelled by its observer (which unwinds) stops starting
    // trials on every thread, instead of running one more per pending rayon split.
    let out = trials
        .into_par_iter()
        .panic_fuse()
        .map(|trial| {
            let plan = model.plan(trial, options.post_burn_arc)?;
            let outcome = trial_fn(&plan).map_err(|e| ApsisError::Model {
                model: format!("monte carlo trial {trial}"),
                reason: e.to_string(),
            })?;
            progress.inc(1);
            Ok(TrialRecord {
                trial,
                inputs: TrialInputs::from(&plan),
                outcome,
            })
        })
        .collect::<Vec<Result<TrialRecord>>>();
    progress.finish_and_clear();
    // Collecting every result first (instead of rayon's short-circuiting collect)
    // makes the reported failure the lowest failing index whatever the thread count.
    out.into_iter().collect()
}

/// Run shard `shard` of the study and return its results table.
pub fn run_shard<F>(
    model: &McModel,
    shard: Shard,
    options: &RunOptions,
    trial_fn: F,
) -> Result<ResultsTable>
where
    F: Fn(&TrialPlan) -> Result<TrialOutcome> + Sync,
{
    let s = model.settings();
    let rows = run_trials(model, shard.trials(s.trials), options, trial_fn)?;
    Ok(ResultsTable {
        header: StudyHeader {
            seed: s.seed,
            config_hash: study_hash(model, options),
            trials_total: s.trials,
            shard,
            nominal_final: options.nominal_final,
        },
        rows,
    })
}

/// The `config_hash` of a study: the settings' hash folded with the caller's.
pub fn study_hash(model: &McModel, options: &RunOptions) -> u64 {
    let mut bytes = [0u8; 16];
    bytes[..8].copy_from_slice(&model.settings().config_hash().to_le_bytes());
    bytes[8..].copy_from_slice(&options.extra_config_hash.to_le_bytes());
    fnv1a_64(&bytes)
}

/// A receiver of trial progress for a program that embeds the library (the Python
/// package's progress callback): called with the batch's label, the trials done and
/// the batch size after every trial, from the thread that ran it.
pub type TrialObserver = std::sync::Arc<dyn Fn(&str, u64, u64) + Send + Sync>;

/// The observer every [`progress_bar`] reports to (none by default; process-wide,
/// since the trial loops run deep inside the studies).
static TRIAL_OBSERVER: std::sync::RwLock<Option<TrialObserver>> = std::sync::RwLock::new(None);

/// Set (or with `None` clear) the process-wide [`TrialObserver`].
pub fn set_trial_observer(observer: Option<TrialObserver>) {
    *TRIAL_OBSERVER.write().unwrap_or_else(|p| p.into_inner()) = observer;
}

/// The progress of a batch of trials: a bar on stderr (hidden when `quiet`) and the
/// [`TrialObserver`], if one is set.
pub struct TrialBar {
    bar: ProgressBar,
    label: String,
    len: u64,
    done: std::sync::atomic::AtomicU64,
    observer: Option<TrialObserver>,
}

impl TrialBar {
    /// `n` more trials finished.
    pub fn inc(&self, n: u64) {
        self.bar.inc(n);
        let done = self.done.fetch_add(n, std::sync::atomic::Ordering::Relaxed) + n;
        if let Some(o) = &self.observer {
            o(&self.label, done, self.len);
        }
    }

    /// Remove the bar from the terminal.
    pub fn finish_and_clear(&self) {
        self.bar.finish_and_clear();
    }
}

/// A progress bar on stderr for `len` items called `label` (hidden when `quiet`).
pub fn progress_bar(len: u64, label: &str, quiet: bool) -> TrialBar {
    let observer = TRIAL_OBSERVER
        .read()
        .unwrap_or_else(|p| p.into_inner())
        .clone();
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
        // The template is a constant; if indicatif ever refused it, keep its default style.
        if let Ok(style) =
            ProgressStyle::with_template("{bar:40} {pos}/{len} {msg} [{elapsed_precise} < {eta}]")
        {
            bar.set_style(style);
        }
        bar.set_message(label.to_string());
        bar
    };
    TrialBar {
        bar,
        label: label.to_string(),
        len,
        done: std::sync::atomic::AtomicU64::new(0),
        observer,
    }
}

/// A spinner on stderr for a phase without a count (hidden when `quiet`); finish
/// it with [`finish_phase`] to leave one line saying how long the phase took.
pub fn phase_spinner(message: &str, quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template("{spinner} {msg} [{elapsed_precise}]") {
        bar.set_style(style);
    }
    bar.set_message(message.to_string());
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    bar
}

/// End a phase spinner with a line "`message` (N.N s)".
pub fn finish_phase(bar: &ProgressBar, message: &str) {
    if !bar.is_hidden() {
        let s = bar.elapsed().as_secs_f64();
        bar.finish_and_clear();
        eprintln!("{message} ({s:.1} s)");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mc::results::merge_shards;
    use crate::schema::montecarlo::McSettings;
    use nalgebra::Vector3;
    use std::path::PathBuf;

    /// A deterministic stand-in for the propagation: the Appendix A state offset by
    /// the drawn initial error, the executed delta-V and the kicks.
    fn toy_trial(plan: &TrialPlan) -> Result<TrialOutcome> {
        let r0 = Vector3::new(-1368.95, -6097.89, 2910.01);
        let v0 = Vector3::new(7.46047, -1.35143, 0.685633);
        let m = McSettings::default().maneuver_magnitude;
        let dv = plan
            .maneuver
            .apply_to_delta_v(&m, &(v0.normalize() * 0.0064));
        let mut r = r0 + plan.initial_delta_position_km;
        let mut v = v0 + plan.initial_delta_velocity_kms + dv * plan.cd / 2.1 * plan.cr / 0.75;
        for k in &plan.kicks {
            r += k.delta_position_km;
            v += k.delta_velocity_kms;
        }
        // Vis-viva SMA, a smooth non-linear function of the state.
        let mu = crate::constants::MU_EARTH_KM3S2;
        let sma = 1.0 / (2.0 / r.norm() - v.norm_squared() / mu);
        Ok(TrialOutcome {
            final_position_km: r,
            final_velocity_kms: v,
            osc_sma_km: sma,
            osc_ecc: 1.0 - r.norm() / sma,
            mean_sma_km: None,
            mean_ecc: None,
            planned_dv_kms: Some(0.0064),
            executed_dv_kms: Some(dv.norm()),
            burn_duration_s: None,
            fuel_used_kg: None,
        })
    }

    fn settings() -> McSettings {
        McSettings {
            trials: 200,
            ..McSettings::default()
        }
    }

    fn options() -> RunOptions {
        RunOptions {
            post_burn_arc: Duration::from_seconds(108_621.809),
            quiet: true,
            label: "trials",
            extra_config_hash: 42,
            nominal_final: Some([-1373.53, -6118.28, 2919.74, 7.43993, -1.34464, 0.68228]),
        }
    }

    fn run_with_threads(threads: usize) -> ResultsTable {
        let model = McModel::new(settings()).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| run_shard(&model, Shard::WHOLE, &options(), toy_trial))
            .unwrap()
    }

    #[test]
    fn bit_identical_with_one_and_two_threads() {
        let a = run_with_threads(1);
        let b = run_with_threads(2);
        assert_eq!(a.rows.len(), 200);
        assert!(a.rows.iter().enumerate().all(|(i, r)| r.trial == i as u64));
        // PartialEq on f64 would accept -0.0 == 0.0; compare the text, which holds
        // every bit in shortest round-trip form.
        assert_eq!(a.to_csv_string().unwrap(), b.to_csv_string().unwrap());
        assert_eq!(a, b);
    }

    #[test]
    fn merged_shards_equal_the_unsharded_run() {
        let dir = tempfile::tempdir().unwrap();
        let model = McModel::new(settings()).unwrap();
        let whole = run_shard(&model, Shard::WHOLE, &options(), toy_trial).unwrap();
        let whole_path = dir.path().join("whole.csv");
        whole.write(&whole_path).unwrap();
        // Shards written to files in a scrambled order, then merged.
        let mut paths: Vec<PathBuf> = Vec::new();
        for k in [3, 1, 2] {
            let t = run_shard(&model, Shard::new(k, 3).unwrap(), &options(), toy_trial).unwrap();
            let p = dir.path().join(format!("shard{k}.csv"));
            t.write(&p).unwrap();
            paths.push(p);
        }
        let merged_path = dir.path().join("merged.csv");
        let merged = crate::mc::results::merge_shard_files(&paths, &merged_path).unwrap();
        assert_eq!(merged, whole);
        assert_eq!(
            std::fs::read(&merged_path).unwrap(),
            std::fs::read(&whole_path).unwrap()
        );

        // A missing shard, a duplicated shard, and a shard of another study fail.
        let read = |p: &PathBuf| (p.clone(), ResultsTable::read(p).unwrap());
        let e = merge_shards(vec![read(&paths[0]), read(&paths[1])]).unwrap_err();
        assert!(e.to_string().contains("missing"), "{e}");
        let e = merge_shards(vec![
            read(&paths[0]),
            read(&paths[1]),
            read(&paths[2]),
            read(&paths[1]),
        ])
        .unwrap_err();
        // Named as the shard given twice (issue 27), before any trial-level check.
        assert!(
            e.to_string().contains("1/3") && e.to_string().contains("also given as"),
            "{e}"
        );
        let other = McModel::new(McSettings {
            seed: 1,
            ..settings()
        })
        .unwrap();
        let t = run_shard(&other, Shard::new(2, 3).unwrap(), &options(), toy_trial).unwrap();
        let e = merge_shards(vec![
            read(&paths[0]),
            (PathBuf::from("other.csv"), t),
            read(&paths[2]),
        ])
        .unwrap_err();
        assert!(
            e.to_string().contains("seed") && e.to_string().contains("other.csv"),
            "{e}"
        );
    }

    #[test]
    fn a_failing_trial_is_named() {
        let model = McModel::new(settings()).unwrap();
        let e = run_trials(&model, 0..50, &options(), |p| {
            if p.trial == 17 {
                Err(ApsisError::Numerical("diverged".into()))
            } else {
                toy_trial(p)
            }
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("trial 17") && e.contains("diverged"), "{e}");
    }
}
