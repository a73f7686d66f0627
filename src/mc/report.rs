//! The Monte Carlo report's data: statistics of a results table beside the paper's
//! figures (section 3.3, Appendix B) as [`McReport`] (the JSON summary), and
//! [`McRun`], what a finished study hands the report layer
//! ([`crate::report::montecarlo`] renders the Markdown and the SVG plots).

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::results::ResultsTable;
use super::stats::{required_trials, ric_dispersion, summarize, Summary};
use crate::schema::montecarlo::SampleSizeSettings;
use crate::{ApsisError, Result};

/// The paper's results (section 3.2-3.3), for the side-by-side tables.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PaperFigures {
    /// Trials (Appendix A item 1).
    pub trials: u64,
    /// Target semi-major axis, km (section 3.3).
    pub target_sma_km: f64,
    /// Target eccentricity.
    pub target_ecc: f64,
    /// Mean semi-major axis of the dispersion, km.
    pub sma_mean_km: f64,
    /// Its standard deviation, km.
    pub sma_std_km: f64,
    /// Mean eccentricity.
    pub ecc_mean: f64,
    /// Its standard deviation.
    pub ecc_std: f64,
    /// RIC 1-sigma "in position magnitude", km.
    pub position_1sigma_km: f64,
    /// RIC 1-sigma "in velocity magnitude", km/s.
    pub velocity_1sigma_kms: f64,
    /// Orbit-radius sigma of the 200-trial pilot, km (section 3.2).
    pub pilot_radius_sigma_km: f64,
}

/// Section 3.2-3.3 and Appendix A.
pub const PAPER: PaperFigures = PaperFigures {
    trials: 1200,
    target_sma_km: 6917.0,
    target_ecc: 0.0,
    sma_mean_km: 6920.53,
    sma_std_km: 1.379,
    ecc_mean: 0.0013,
    ecc_std: 0.000122,
    position_1sigma_km: 0.528,
    velocity_1sigma_kms: 0.000470,
    pilot_radius_sigma_km: 0.1207,
};

/// Mean, standard deviation and percentiles of one outcome.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Stat {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n - 1).
    pub std: f64,
    /// Smallest value.
    pub min: f64,
    /// 1st percentile.
    pub p01: f64,
    /// 5th percentile.
    pub p05: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest value.
    pub max: f64,
}

impl From<Summary> for Stat {
    fn from(s: Summary) -> Self {
        Self {
            mean: s.mean,
            std: s.std_dev,
            min: s.min,
            p01: s.p01,
            p05: s.p05,
            p50: s.p50,
            p95: s.p95,
            max: s.max,
        }
    }
}

/// Mean (Brouwer-Lyddane) elements.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MeanElementStats {
    /// Mean semi-major axis, km.
    pub sma_km: Stat,
    /// Mean eccentricity.
    pub ecc: Stat,
}

/// The burn over the trials.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct BurnStats {
    /// Planned (retargeted) finite-burn delta-V, m/s.
    #[serde(rename = "planned_dv_ms")]
    pub planned_dv_m_s: Stat,
    /// Executed finite-burn delta-V, m/s.
    #[serde(rename = "executed_dv_ms")]
    pub executed_dv_m_s: Stat,
    /// Retargeted duration, s.
    pub duration_s: Stat,
    /// Fuel used, kg.
    pub fuel_kg: Stat,
}

/// The sample-size rule `n = ceil((z sigma / E)^2)` of section 3.2.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SampleSizeReport {
    /// Normal quantile.
    pub z: f64,
    /// Wanted precision of the mean, km.
    pub precision_km: f64,
    /// The paper's pilot sigma (orbit radius), km, if given.
    pub paper_pilot_sigma_km: Option<f64>,
    /// Trials the rule gives with the paper's pilot sigma.
    pub paper_required_trials: Option<u64>,
    /// Trials of this study's pilot (the first ones).
    pub pilot_trials: u64,
    /// Orbit-radius sigma at the target epoch over this study's pilot, km.
    pub pilot_radius_sigma_km: f64,
    /// Trials the rule gives with it.
    pub pilot_required_trials: u64,
    /// Orbit-radius sigma over the whole study, km.
    pub radius_sigma_km: f64,
    /// Trials the rule gives with it.
    pub required_trials: u64,
    /// Semi-major-axis sigma over the whole study, km, and the rule with it.
    pub sma_sigma_km: f64,
    /// Trials the rule gives for the osculating SMA.
    pub sma_required_trials: u64,
}

/// Timing of a run (for `run.log`, never for the summaries).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TimingReport {
    /// Wall-clock time of the trials (nominal design and linearisation excluded), s.
    pub trials_wall_s: f64,
    /// Wall-clock time of the nominal design and linearisation, s.
    pub setup_wall_s: f64,
    /// Rayon threads.
    pub threads: usize,
    /// CPU time per trial, `wall * threads / trials`, s.
    pub per_trial_cpu_s: f64,
    /// Wall-clock time per trial, s.
    pub per_trial_wall_s: f64,
}

impl TimingReport {
    /// One `run.log` line.
    pub fn log_line(&self, trials: usize) -> String {
        format!(
            "montecarlo phases: setup (nominal design, sensitivities, nominal trial) {:.2} s \
             wall; {trials} trials {:.2} s wall on {} threads ({:.4} s CPU per trial)",
            self.setup_wall_s, self.trials_wall_s, self.threads, self.per_trial_cpu_s
        )
    }
}

/// Append `line` (with a UTC time stamp) to `out_dir/run.log`, the one file of a run
/// that carries timings. Best effort: a log that cannot be written does not fail
/// the run.
pub fn append_run_log(out_dir: &Path, line: &str) {
    use std::io::Write as _;
    let now = hifitime::Epoch::now()
        .map(crate::time::format_iso_utc)
        .unwrap_or_else(|_| "unknown date".into());
    if let Ok(mut f) = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(out_dir.join("run.log"))
    {
        let _ = writeln!(f, "{now} UTC  {line}");
    }
}

/// One error source alone.
#[derive(Debug, Clone, Serialize)]
pub struct SourceShare {
    /// Source name (the `[montecarlo]` sub-table).
    pub source: String,
    /// Trials of the one-source study.
    pub trials: u64,
    /// Osculating SMA sigma, km.
    pub sma_km_std: f64,
    /// Osculating eccentricity sigma.
    pub ecc_std: f64,
    /// Mean SMA sigma, km.
    pub mean_sma_km_std: f64,
    /// Mean eccentricity sigma.
    pub mean_ecc_std: f64,
    /// RSS of the RIC position sigmas, km.
    pub position_km_1sigma: f64,
    /// RSS of the RIC velocity sigmas, km/s.
    pub velocity_kms_1sigma: f64,
    /// Fraction of the summed one-source variances (osculating SMA); `None` for a
    /// diagnostic run outside the sum.
    pub share_sma: Option<f64>,
    /// Same for the osculating eccentricity.
    pub share_ecc: Option<f64>,
    /// Same for the mean SMA.
    pub share_mean_sma: Option<f64>,
    /// Same for the RIC position (trace of the covariance).
    pub share_position: Option<f64>,
    /// Same for the RIC velocity.
    pub share_velocity: Option<f64>,
    /// Per-trial CSV of the one-source study (none for a regression row).
    pub per_trial_csv: Option<String>,
}

/// The variance shares from the full study by regression on its drawn inputs
/// ([`super::shares`]): no extra trials.
#[derive(Debug, Clone, Serialize)]
pub struct RegressionShareReport {
    /// Trials of the fit (the whole study).
    pub trials: u64,
    /// `R^2` of the linear, additive fit: osculating SMA.
    pub r_squared_sma: f64,
    /// Osculating eccentricity.
    pub r_squared_ecc: f64,
    /// Mean SMA.
    pub r_squared_mean_sma: f64,
    /// RIC position (trace).
    pub r_squared_position: f64,
    /// RIC velocity (trace).
    pub r_squared_velocity: f64,
    /// Per source: the 1-sigma of its fitted contribution and its share.
    pub sources: Vec<SourceShare>,
}

/// The nominal design.
#[derive(Debug, Clone, Serialize)]
pub struct NominalReport {
    /// Targeter's status message.
    pub design: String,
    /// Whether the nominal design met its goals; when not, the study has failed
    /// (`apsis montecarlo` exits 1 and every report says so first).
    pub converged: bool,
    /// Designed duration, s.
    pub duration_s: f64,
    /// Planned delta-V, m/s.
    #[serde(rename = "delta_v_ms")]
    pub delta_v_m_s: f64,
    /// Fuel, kg.
    pub fuel_kg: f64,
    /// Element kind of the goals.
    pub elements: String,
    /// Osculating SMA at the target epoch, km.
    pub osc_sma_km: f64,
    /// Osculating eccentricity.
    pub osc_ecc: f64,
    /// Mean SMA, km.
    pub mean_sma_km: f64,
    /// Mean eccentricity.
    pub mean_ecc: f64,
    /// Final state, EME2000 km and km/s.
    pub final_state_eme2000_km_kms: [f64; 6],
    /// Sensitivity of the residuals to the duration (per s): SMA km, e_x, e_y, e_z.
    pub dresidual_dduration: Vec<f64>,
    /// Retargeting method.
    pub retarget: String,
    /// Coefficients the planner used.
    pub planner_coefficients: String,
}

/// What `apsis montecarlo` reports.
#[derive(Debug, Clone, Serialize)]
pub struct McReport {
    /// Problem name.
    pub problem: Option<String>,
    /// `passed` or `FAILED: ...` (a nominal design that did not converge).
    pub status: String,
    /// Trials in this report.
    pub trials: u64,
    /// Trials in the whole study.
    pub trials_total: u64,
    /// Shard `K/N`.
    pub shard: String,
    /// Study seed.
    pub seed: u64,
    /// Configuration hash of the results file.
    pub config_hash: String,
    /// Osculating semi-major axis at the target epoch, km.
    pub sma_km: Stat,
    /// Osculating eccentricity.
    pub ecc: Stat,
    /// Brouwer-Lyddane mean elements.
    pub mean_elements: MeanElementStats,
    /// Orbit radius at the target epoch, km.
    pub radius_km: Stat,
    /// 1-sigma of the RIC position offsets from the nominal trial (R, I, C), km.
    pub ric_position_km_1sigma: [f64; 3],
    /// 1-sigma of the RIC velocity offsets (R, I, C), km/s.
    pub ric_velocity_kms_1sigma: [f64; 3],
    /// Mean RIC position offset, km.
    pub ric_position_km_mean: [f64; 3],
    /// Mean RIC velocity offset, km/s.
    pub ric_velocity_kms_mean: [f64; 3],
    /// RSS of the RIC position sigmas, km.
    pub position_km_1sigma_magnitude: f64,
    /// RSS of the RIC velocity sigmas, km/s.
    pub velocity_kms_1sigma_magnitude: f64,
    /// Standard deviation of |dr|, km (the other reading of "1-sigma magnitude").
    pub position_km_magnitude_std: f64,
    /// Standard deviation of |dv|, km/s.
    pub velocity_kms_magnitude_std: f64,
    /// The burn over the trials.
    pub burn: Option<BurnStats>,
    /// Sample-size rule.
    pub sample_size: SampleSizeReport,
    /// The nominal design (absent for a merge).
    pub nominal: Option<NominalReport>,
    /// Timing (absent for a merge). Not serialised: results carry no timings (a
    /// re-run leaves them byte for byte unchanged); the run appends it to `run.log`.
    #[serde(skip)]
    pub timing: Option<TimingReport>,
    /// Variance shares by regression on the whole study's inputs (absent for
    /// shards and merges).
    pub regression_shares: Option<RegressionShareReport>,
    /// One-source-at-a-time studies (opt-in, `[montecarlo.flow] source_shares`;
    /// absent for shards and merges).
    pub shares: Option<Vec<SourceShare>>,
    /// The paper's figures, for the paper's case only (Appendix A's state and epoch;
    /// none for another problem and for merges).
    pub paper: Option<PaperFigures>,
    /// Per-trial results.
    pub per_trial_csv: String,
    /// This report as JSON.
    pub summary_json: String,
    /// This report as Markdown.
    pub summary_markdown: String,
    /// SVG plots.
    pub plots: Vec<String>,
}

/// Statistics of a table, everything but the run-specific parts.
#[derive(Debug, Clone)]
pub struct TableStats {
    /// Osculating SMA.
    pub sma_km: Stat,
    /// Osculating eccentricity.
    pub ecc: Stat,
    /// Mean elements.
    pub mean_elements: MeanElementStats,
    /// Radius.
    pub radius_km: Stat,
    /// RIC dispersion.
    pub ric: super::stats::RicDispersion,
    /// The burn.
    pub burn: Option<BurnStats>,
}

/// The values of one outcome column of `table` (`what` names it in the error when a
/// row lacks it).
pub fn column(
    table: &ResultsTable,
    what: &str,
    f: impl Fn(&super::results::TrialOutcome) -> Option<f64>,
) -> Result<Vec<f64>> {
    table
        .rows
        .iter()
        .map(|r| {
            f(&r.outcome).ok_or_else(|| {
                ApsisError::invalid(
                    "monte carlo report",
                    what,
                    format!("trial {}", r.trial),
                    "missing in the results",
                )
            })
        })
        .collect()
}

/// Statistics of every outcome of `table`.
pub fn table_stats(table: &ResultsTable) -> Result<TableStats> {
    let sum = |what: &str, v: &[f64]| summarize(what, v).map(Stat::from);
    let sma = column(table, "osc_sma_km", |o| Some(o.osc_sma_km))?;
    let ecc = column(table, "osc_ecc", |o| Some(o.osc_ecc))?;
    let msma = column(table, "mean_sma_km", |o| o.mean_sma_km)?;
    let mecc = column(table, "mean_ecc", |o| o.mean_ecc)?;
    let radius = column(table, "radius", |o| Some(o.final_position_km.norm()))?;
    let ric = ric_dispersion(&table.ric_offsets()?)?;
    let burn = match (
        column(table, "planned_dv_kms", |o| {
            o.planned_dv_kms.map(|v| v * 1e3)
        }),
        column(table, "executed_dv_kms", |o| {
            o.executed_dv_kms.map(|v| v * 1e3)
        }),
        column(table, "burn_duration_s", |o| o.burn_duration_s),
        column(table, "fuel_used_kg", |o| o.fuel_used_kg),
    ) {
        (Ok(p), Ok(e), Ok(d), Ok(f)) => Some(BurnStats {
            planned_dv_m_s: sum("planned_dv_ms", &p)?,
            executed_dv_m_s: sum("executed_dv_ms", &e)?,
            duration_s: sum("burn_duration_s", &d)?,
            fuel_kg: sum("fuel_used_kg", &f)?,
        }),
        _ => None,
    };
    Ok(TableStats {
        sma_km: sum("osc_sma_km", &sma)?,
        ecc: sum("osc_ecc", &ecc)?,
        mean_elements: MeanElementStats {
            sma_km: sum("mean_sma_km", &msma)?,
            ecc: sum("mean_ecc", &mecc)?,
        },
        radius_km: sum("radius", &radius)?,
        ric,
        burn,
    })
}

/// The sample-size rule with this study's numbers.
pub fn sample_size(
    table: &ResultsTable,
    stats: &TableStats,
    rule: &SampleSizeSettings,
    pilot_trials: u64,
) -> Result<SampleSizeReport> {
    let pilot: Vec<f64> = table
        .rows
        .iter()
        .filter(|r| r.trial < pilot_trials)
        .map(|r| r.outcome.final_position_km.norm())
        .collect();
    let pilot_sigma = if pilot.len() >= 2 {
        summarize("pilot radius", &pilot)?.std_dev
    } else {
        stats.radius_km.std
    };
    Ok(SampleSizeReport {
        z: rule.z,
        precision_km: rule.precision_km,
        paper_pilot_sigma_km: rule.pilot_sigma_km,
        paper_required_trials: rule.required_trials()?,
        pilot_trials: pilot.len() as u64,
        pilot_radius_sigma_km: pilot_sigma,
        pilot_required_trials: required_trials(rule.z, pilot_sigma, rule.precision_km)?,
        radius_sigma_km: stats.radius_km.std,
        required_trials: required_trials(rule.z, stats.radius_km.std, rule.precision_km)?,
        sma_sigma_km: stats.sma_km.std,
        sma_required_trials: required_trials(rule.z, stats.sma_km.std, rule.precision_km)?,
    })
}

/// Output paths of a report under `out_dir`.
#[derive(Debug, Clone)]
pub struct ReportPaths {
    /// Summary JSON.
    pub json: PathBuf,
    /// Summary Markdown.
    pub markdown: PathBuf,
    /// Plot folder (the same as `out_dir`).
    pub dir: PathBuf,
    /// File-name suffix for shard runs (`""` for a whole study).
    pub suffix: String,
}

impl ReportPaths {
    /// The paths for a run of shard `shard` (suffix `-shard-K-of-N` unless whole).
    pub fn new(out_dir: &Path, shard: super::results::Shard) -> Self {
        let suffix = if shard.count == 1 {
            String::new()
        } else {
            format!("-shard-{}-of-{}", shard.index, shard.count)
        };
        Self {
            json: out_dir.join(format!("summary{suffix}.json")),
            markdown: out_dir.join(format!("summary{suffix}.md")),
            dir: out_dir.to_path_buf(),
            suffix,
        }
    }

    /// The per-trial CSV.
    pub fn csv(&self) -> PathBuf {
        self.dir.join(format!("trials{}.csv", self.suffix))
    }
}

/// Goal values marked on the histograms: `(value, element kind)` of the SMA (km)
/// and eccentricity goals, if the study has them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlotTargets {
    /// SMA goal, km.
    pub sma_km: Option<(f64, String)>,
    /// Eccentricity goal.
    pub ecc: Option<(f64, String)>,
}

/// A finished single-burn study before its report files are written: the summary
/// (its `plots` still empty) and what [`crate::report::montecarlo::write_products`]
/// renders the plots and the Markdown from.
#[derive(Debug, Clone)]
pub struct McRun {
    /// The summary; `plots` is filled when the plots are written.
    pub report: McReport,
    /// The study's (or shard's) results table.
    pub table: ResultsTable,
    /// Where the products go.
    pub paths: ReportPaths,
    /// Goal values marked on the histograms.
    pub targets: PlotTargets,
    /// Notes for the Markdown summary.
    pub notes: Vec<String>,
}
