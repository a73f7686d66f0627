//! `apsis montecarlo FILE` and `apsis montecarlo-merge`: the single-burn study of the
//! paper's section 3 from a problem file, and its products.
//!
//! The `[montecarlo]` table holds the error models ([`McSettings`], Table 3) and a
//! `[montecarlo.flow]` sub-table with how trials run ([`FlowSettings`]). A run
//! 1. designs the nominal burn with the targeter and linearises it
//!    ([`SingleBurnStudy::new`]);
//! 2. runs the trials of the shard in parallel ([`SingleBurnStudy::run`]), each the
//!    Figure 3 flow of [`super::single_burn`];
//! 3. for a whole study, fits the variance shares by regression on the trials' own
//!    drawn inputs ([`super::shares`]), and, only with `source_shares = true`, also
//!    runs one study per error source with only that source on (common random
//!    numbers, so each source's draws are those of the full study);
//! 4. writes the per-trial CSV under `out_dir`, and the phases' wall times with their
//!    propagation and force-evaluation counts to `out_dir/run.log` (the one file with
//!    timings), and returns the summary with what its products are rendered from
//!    ([`McRun`]): the commands write the summary JSON and Markdown and the SVG plots
//!    ([`crate::report::montecarlo::write_products`]).
//!
//! 5. writes `dispersion.oem`: the nominal state at the data cut-off and at the goal
//!    epoch, each with the trials' sample covariance there ([`write_dispersion_oem`]).
//!
//! A shard run writes `trials-shard-K-of-N.csv` (and its own summary);
//! [`run_montecarlo_merge`] combines shard files into `trials.csv` and the summary of
//! the whole study. The merged CSV is byte-identical to an unsharded run's.

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::plan::McModel;
use super::plan::TrialPlan;
use super::report::{
    self, McReport, McRun, NominalReport, RegressionShareReport, ReportPaths, SourceShare,
    TableStats, TimingReport, PAPER,
};
use super::results::{ResultsTable, Shard};
use super::shares::{regression_shares, regression_shares_vector, SourceRegressors};
use super::single_burn::SingleBurnStudy;
use crate::schema::montecarlo::{KickForm, McSettings, SampleSizeSettings};
use crate::schema::montecarlo_flow::FlowSettings;
use crate::schema::problem::Problem;
use crate::{ApsisError, Result};

/// Command-line overrides of the `[montecarlo]` table.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct McOverrides {
    /// `--trials N`.
    pub trials: Option<u64>,
    /// `--seed S`.
    pub seed: Option<u64>,
    /// `--shard K/N` (default: the whole study).
    pub shard: Option<Shard>,
    /// Hide the progress bar.
    pub quiet: bool,
}

/// The `[montecarlo]` table split into the error models and the flow settings.
pub fn montecarlo_settings(problem: &Problem) -> Result<(McSettings, FlowSettings)> {
    let ctx = problem.source_path.display().to_string();
    let table = problem.montecarlo.as_ref().ok_or_else(|| {
        ApsisError::invalid(
            &ctx,
            "montecarlo",
            "missing",
            "`apsis montecarlo` needs a [montecarlo] table",
        )
    })?;
    let (mut settings, flow) = parse_montecarlo_table(&ctx, table)?;
    let in_table = table
        .get("initial_state")
        .and_then(|t| t.get("covariance_km_kms"))
        .is_some();
    let from_state = problem.initial_state.resolved_covariance;
    if settings.initial_state.enabled {
        match (in_table, from_state) {
            (true, None) => {}
            (false, Some(c)) => settings.initial_state.covariance_km_kms = c,
            (true, Some(_)) => {
                return Err(ApsisError::invalid(
                    &ctx,
                    "montecarlo.initial_state.covariance_km_kms",
                    "(given)",
                    "the initial state has its own covariance ([initial_state.covariance] or \
                     the OPM's): give one or the other",
                ))
            }
            // No covariance anywhere: the study would have to invent one.
            (false, None) => {
                return Err(ApsisError::invalid(
                    &ctx,
                    "montecarlo.initial_state.covariance_km_kms",
                    "missing",
                    "the Monte Carlo draws the initial state from a covariance and the problem \
                     gives none: give an OPM with a covariance (initial_state.opm = \"FILE\"), an \
                     [initial_state.covariance] table (frame, matrix_km_kms: EME2000, GCRF, \
                     ITRF, TEME or RTN), or montecarlo.initial_state.covariance_km_kms (EME2000); \
                     or set montecarlo.initial_state.enabled = false",
                ))
            }
        }
    }
    Ok((settings, flow))
}

/// The one reading of the `[montecarlo]` table lives with the problem-file schema (see
/// [`crate::layers`]).
use crate::schema::montecarlo::parse_montecarlo_table;

/// Run the single-burn Monte Carlo of `problem`, writing its trials (and
/// `dispersion.oem`, `run.log`) under `out_dir`; the summaries and plots are written
/// from the returned [`McRun`] by [`crate::report::montecarlo::write_products`]
/// (module docs).
pub fn run_montecarlo(problem: &Problem, out_dir: &Path, overrides: &McOverrides) -> Result<McRun> {
    let (mut settings, flow) = montecarlo_settings(problem)?;
    if let Some(n) = overrides.trials {
        settings.trials = n;
    }
    if let Some(s) = overrides.seed {
        settings.seed = s;
    }
    let shard = overrides.shard.unwrap_or(Shard::WHOLE);
    std::fs::create_dir_all(out_dir).map_err(|e| ApsisError::io(out_dir, e))?;
    let t_setup = Instant::now();
    let phase = super::driver::phase_spinner(
        "Designing the nominal burn and its 18 sensitivity propagations",
        overrides.quiet,
    );
    let study = SingleBurnStudy::new(problem, flow.clone())?;
    super::driver::finish_phase(&phase, "Nominal burn designed and linearised");
    let setup_wall_s = t_setup.elapsed().as_secs_f64();
    let model = McModel::new(settings.clone())?;
    let t_trials = Instant::now();
    let table = study.run(&model, shard, overrides.quiet)?;
    let trials_wall_s = t_trials.elapsed().as_secs_f64();
    let paths = ReportPaths::new(out_dir, shard);
    table.write(&paths.csv())?;
    let timing = log_phases(out_dir, &study, &table, setup_wall_s, trials_wall_s);
    if shard == Shard::WHOLE {
        write_dispersion_oem(problem, &study, &table, out_dir)?;
    }
    let t_rest = Instant::now();
    let regression = if shard == Shard::WHOLE {
        regression_share_report(&model, &study, &table)?
    } else {
        None
    };
    let shares = if shard == Shard::WHOLE && flow.source_shares {
        Some(source_shares(
            &study,
            &settings,
            &flow,
            out_dir,
            overrides.quiet,
        )?)
    } else {
        None
    };
    let nominal = nominal_report(&study)?;
    let paper = is_paper_case(problem).then_some(PAPER);
    let notes = study_notes(&settings, &study, &table, paper.is_some())?;
    let r = finish(
        table,
        paths,
        problem.name.clone(),
        paper,
        &settings.sample_size,
        flow.pilot_trials,
        Some(nominal),
        Some(timing),
        regression,
        shares,
        plot_targets(&study),
        notes,
    )?;
    report::append_run_log(
        out_dir,
        &format!(
            "montecarlo phases: shares{} and summary statistics {:.2} s wall (the plots and summaries \
             are written after this line)",
            if flow.source_shares {
                " (regression and one-source studies)"
            } else {
                " (regression)"
            },
            t_rest.elapsed().as_secs_f64()
        ),
    );
    Ok(r)
}

/// The file [`write_dispersion_oem`] writes.
pub const DISPERSION_OEM: &str = "dispersion.oem";

/// Write [`DISPERSION_OEM`] in `out_dir`: a CCSDS OEM (EME2000, UTC) of the nominal
/// state at the study's two epochs, the data cut-off and the goal epoch, each with the
/// unbiased sample covariance of the trials' states there (km, km/s). At the cut-off
/// the samples are the drawn state errors (their covariance estimates the input
/// covariance), at the goal epoch the trials' final states (about their own mean, which
/// sits off the nominal by the mean execution error). A team's conjunction screening
/// reads this as it reads an OD product's covariance. Two states hours apart are not an
/// ephemeris to interpolate, and the file says so.
pub fn write_dispersion_oem(
    problem: &Problem,
    study: &SingleBurnStudy,
    table: &ResultsTable,
    out_dir: &Path,
) -> Result<PathBuf> {
    use nalgebra::Vector6;
    let six = |r: &nalgebra::Vector3<f64>, v: &nalgebra::Vector3<f64>| {
        Vector6::new(r.x, r.y, r.z, v.x, v.y, v.z)
    };
    let initial: Vec<_> = table
        .rows
        .iter()
        .map(|t| {
            six(
                &t.inputs.initial_delta_position_km,
                &t.inputs.initial_delta_velocity_kms,
            )
        })
        .collect();
    let last: Vec<_> = table
        .rows
        .iter()
        .map(|t| six(&t.outcome.final_position_km, &t.outcome.final_velocity_kms))
        .collect();
    let too_few = || {
        ApsisError::invalid(
            problem.source_path.display().to_string(),
            "montecarlo.trials",
            table.rows.len(),
            "a sample covariance needs at least 2 trials",
        )
    };
    let c0 = super::stats::sample_covariance6(&initial).ok_or_else(too_few)?;
    let c1 = super::stats::sample_covariance6(&last).ok_or_else(too_few)?;
    let start = study.nominal().dco_state;
    let f = study.nominal().final_state6();
    let end = crate::SpacecraftState {
        epoch: study.nominal().goal_epoch,
        position_km: nalgebra::Vector3::new(f[0], f[1], f[2]),
        velocity_kms: nalgebra::Vector3::new(f[3], f[4], f[5]),
        mass_kg: start.mass_kg,
    };
    let meta =
        crate::formats::oem::OemMeta::eme2000(problem.spacecraft.object(problem.name.as_deref()));
    let text = crate::formats::oem::render_oem_with_covariance(&meta, &[start, end], &[c0, c1])?;
    // The comment opens the data section (CCSDS 502.0-B-3, 5.2.4).
    let comment = format!(
        "COMMENT apsis Monte Carlo of {} trials: nominal states at the data cut-off and the goal \
         epoch with the trials' sample covariance; not an ephemeris to interpolate\n",
        table.rows.len()
    );
    let text = text.replacen("META_STOP\n\n", &format!("META_STOP\n\n{comment}"), 1);
    let path = out_dir.join(DISPERSION_OEM);
    crate::files::atomic::write_atomic_str(&path, &text)?;
    Ok(path)
}

/// Whether the problem is the paper's case: Appendix A's state at its epoch (to 1 m
/// and 1 mm/s), so that the paper's figures are a comparison and not a decoration.
fn is_paper_case(problem: &Problem) -> bool {
    const R_KM: [f64; 3] = [-1368.95, -6097.89, 2910.01];
    const V_KMS: [f64; 3] = [7.46047, -1.35143, 0.685633];
    let st = &problem.initial_state;
    let close = |a: Option<[f64; 3]>, b: [f64; 3], tol: f64| {
        a.is_some_and(|a| a.iter().zip(b).all(|(x, y)| (x - y).abs() < tol))
    };
    let epoch_ok = crate::time::parse_epoch(&st.epoch)
        .ok()
        .zip(crate::time::parse_epoch("2022-08-07T04:36:09").ok())
        .is_some_and(|(a, b)| (a - b).abs().to_seconds() < 1e-3);
    epoch_ok && close(st.position_km, R_KM, 1e-3) && close(st.velocity_kms, V_KMS, 1e-6)
}

/// The notes of a study's summary: the stochastic model, the nominal, the drift.
fn study_notes(
    settings: &McSettings,
    study: &SingleBurnStudy,
    table: &ResultsTable,
    paper_case: bool,
) -> Result<Vec<String>> {
    let mut notes = stochastic_notes(settings);
    notes.extend(nominal_notes(study));
    // The drift note compares with the paper's figures: only for the paper's case.
    if paper_case {
        notes.push(drift_note(
            study,
            &report::table_stats(table)?,
            settings.stochastic_acceleration.interval_h * 3600.0,
        ));
    }
    Ok(notes)
}

/// The burn's SMA and eccentricity goals, for the histograms.
fn plot_targets(study: &SingleBurnStudy) -> report::PlotTargets {
    use crate::schema::target::Goal;
    let n = study.nominal();
    let kind = n.elements.name().to_string();
    let mut t = report::PlotTargets::default();
    for g in &n.goals {
        match g.goal {
            Goal::SmaKm(v) => t.sma_km = Some((v, kind.clone())),
            Goal::Ecc(v) => t.ecc = Some((v, kind.clone())),
            _ => {}
        }
    }
    t
}

/// Merge shard CSV files into `out_dir/trials.csv` and summarise the whole study
/// (its summaries and plots written from the returned [`McRun`] by
/// [`crate::report::montecarlo::write_products`]).
/// With the study's `problem` the summary is that of an unsharded run: its name, the
/// nominal burn (designed again: deterministic) and the variance shares by regression
/// on the merged trials' drawn inputs; the problem is first checked to be the
/// shards' own (every trial's drawn inputs redrawn from it and compared). Without it
/// the sample-size rule uses the paper's defaults (z = 2.807, E = 10 m, pilot sigma
/// 0.1207 km, 200 pilot trials): a results file does not carry the problem's settings.
pub fn run_montecarlo_merge(
    inputs: &[PathBuf],
    out_dir: &Path,
    problem: Option<&Problem>,
) -> Result<McRun> {
    if inputs.is_empty() {
        return Err(ApsisError::invalid(
            "montecarlo-merge",
            "inputs",
            "[]",
            "give at least one shard file",
        ));
    }
    let tables = inputs
        .iter()
        .map(|p| Ok((p.clone(), ResultsTable::read(p)?)))
        .collect::<Result<Vec<_>>>()?;
    let table = super::results::merge_shards(tables)?;
    let paths = ReportPaths::new(out_dir, Shard::WHOLE);
    let Some(problem) = problem else {
        std::fs::create_dir_all(out_dir).map_err(|e| ApsisError::io(out_dir, e))?;
        table.write(&paths.csv())?;
        let rule = SampleSizeSettings {
            pilot_sigma_km: Some(PAPER.pilot_radius_sigma_km),
            ..SampleSizeSettings::default()
        };
        return finish(
            table,
            paths,
            None,
            None,
            &rule,
            200,
            None,
            None,
            None,
            None,
            report::PlotTargets::default(),
            Vec::new(),
        );
    };
    let (mut settings, flow) = montecarlo_settings(problem)?;
    settings.seed = table.header.seed;
    settings.trials = table.header.trials_total;
    let study = SingleBurnStudy::new(problem, flow.clone())?;
    let model = McModel::new(settings.clone())?;
    shards_draw_as(problem, &model, &study, &table)?;
    std::fs::create_dir_all(out_dir).map_err(|e| ApsisError::io(out_dir, e))?;
    table.write(&paths.csv())?;
    write_dispersion_oem(problem, &study, &table, out_dir)?;
    let regression = regression_share_report(&model, &study, &table)?;
    let nominal = nominal_report(&study)?;
    let paper = is_paper_case(problem).then_some(PAPER);
    let notes = study_notes(&settings, &study, &table, paper.is_some())?;
    finish(
        table,
        paths,
        problem.name.clone(),
        paper,
        &settings.sample_size,
        flow.pilot_trials,
        Some(nominal),
        None,
        regression,
        None,
        plot_targets(&study),
        notes,
    )
}

/// The timing of a run's setup and trials, also written to `out_dir/run.log` with the
/// setup's profile and the trials' propagation and force-evaluation counts.
fn log_phases(
    out_dir: &Path,
    study: &SingleBurnStudy,
    table: &ResultsTable,
    setup_wall_s: f64,
    trials_wall_s: f64,
) -> TimingReport {
    let threads = rayon::current_num_threads();
    let n_rows = table.rows.len().max(1) as f64;
    let timing = TimingReport {
        trials_wall_s,
        setup_wall_s,
        threads,
        per_trial_cpu_s: trials_wall_s * threads as f64 / n_rows,
        per_trial_wall_s: trials_wall_s / n_rows,
    };
    report::append_run_log(out_dir, &timing.log_line(table.rows.len()));
    report::append_run_log(out_dir, &study.setup_profile().log_line());
    let (propagations, evaluations) = study.trial_counts();
    report::append_run_log(
        out_dir,
        &format!(
            "montecarlo trials: {propagations} propagations, {evaluations} force evaluations \
             ({:.0} per trial)",
            evaluations as f64 / n_rows
        ),
    );
    timing
}

/// Refuse merged shards that are not a study of `problem`: every trial's drawn inputs
/// are drawn again from it (the shards' seed) and compared.
fn shards_draw_as(
    problem: &Problem,
    model: &McModel,
    study: &SingleBurnStudy,
    table: &ResultsTable,
) -> Result<()> {
    let arc = study.post_burn_arc();
    for row in &table.rows {
        let drawn = super::results::TrialInputs::from(&model.plan(row.trial, arc)?);
        if drawn != row.inputs {
            return Err(ApsisError::invalid(
                problem.source_path.display().to_string(),
                "montecarlo",
                format!("trial {}", row.trial),
                format!(
                    "the shards' drawn inputs differ from those this problem file draws with seed \
                     {}: they are not a study of it; give the study's own file with --problem",
                    table.header.seed
                ),
            ));
        }
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn finish(
    table: ResultsTable,
    paths: ReportPaths,
    problem: Option<String>,
    paper: Option<report::PaperFigures>,
    rule: &SampleSizeSettings,
    pilot_trials: u64,
    nominal: Option<NominalReport>,
    timing: Option<TimingReport>,
    regression_shares: Option<RegressionShareReport>,
    shares: Option<Vec<SourceShare>>,
    targets: report::PlotTargets,
    notes: Vec<String>,
) -> Result<McRun> {
    let stats = report::table_stats(&table)?;
    let sample_size = report::sample_size(&table, &stats, rule, pilot_trials)?;
    let h = &table.header;
    let ric = &stats.ric;
    let status = match &nominal {
        Some(n) if !n.converged => format!(
            "FAILED: the nominal burn did not converge ({}); the trials disperse about a \
             design that misses its goals, so this study is not a result",
            n.design
        ),
        _ => "passed".to_string(),
    };
    let r = McReport {
        problem,
        status,
        trials: table.rows.len() as u64,
        trials_total: h.trials_total,
        shard: h.shard.to_string(),
        seed: h.seed,
        config_hash: format!("{:016x}", h.config_hash),
        sma_km: stats.sma_km,
        ecc: stats.ecc,
        mean_elements: stats.mean_elements,
        radius_km: stats.radius_km,
        ric_position_km_1sigma: ric.sigma_position_km.into(),
        ric_velocity_kms_1sigma: ric.sigma_velocity_kms.into(),
        ric_position_km_mean: ric.mean_position_km.into(),
        ric_velocity_kms_mean: ric.mean_velocity_kms.into(),
        position_km_1sigma_magnitude: ric.rss_sigma_position_km,
        velocity_kms_1sigma_magnitude: ric.rss_sigma_velocity_kms,
        position_km_magnitude_std: ric.magnitude_sigma_position_km,
        velocity_kms_magnitude_std: ric.magnitude_sigma_velocity_kms,
        burn: stats.burn,
        sample_size,
        nominal,
        timing,
        regression_shares,
        shares,
        paper,
        per_trial_csv: paths.csv().display().to_string(),
        summary_json: paths.json.display().to_string(),
        summary_markdown: paths.markdown.display().to_string(),
        plots: Vec::new(),
    };
    Ok(McRun {
        report: r,
        table,
        paths,
        targets,
        notes,
    })
}

fn nominal_report(study: &SingleBurnStudy) -> Result<NominalReport> {
    let n = study.nominal();
    let o = &n.outcome;
    Ok(NominalReport {
        design: n.design_status.clone(),
        converged: n.design_converged,
        duration_s: n.duration_s,
        delta_v_m_s: o.planned_dv_kms.unwrap_or(0.0) * 1e3,
        fuel_kg: o.fuel_used_kg.unwrap_or(0.0),
        elements: n.elements.name().to_string(),
        osc_sma_km: o.osc_sma_km,
        osc_ecc: o.osc_ecc,
        mean_sma_km: o.mean_sma_km.unwrap_or(f64::NAN),
        mean_ecc: o.mean_ecc.unwrap_or(f64::NAN),
        final_state_eme2000_km_kms: n.final_state6(),
        dresidual_dduration: n.jacobian.iter().map(|j| j[0]).collect(),
        retarget: format!("{:?}", study.flow().retarget).to_lowercase(),
        planner_coefficients: format!("{:?}", study.flow().planner_coefficients).to_lowercase(),
    })
}

/// The error sources, in the order of the shares table (`space_weather` only
/// when its factors are drawn).
pub const SOURCES: [&str; 7] = [
    "initial_state",
    "cd",
    "cr",
    "maneuver_magnitude",
    "maneuver_direction",
    "stochastic_acceleration",
    "space_weather",
];

/// `settings` with every source off but `source`.
pub fn only_source(settings: &McSettings, source: &str) -> McSettings {
    let mut s = settings.clone();
    s.initial_state.enabled &= source == "initial_state";
    s.cd.enabled &= source == "cd";
    s.cr.enabled &= source == "cr";
    s.maneuver_magnitude.enabled &= source == "maneuver_magnitude";
    s.maneuver_direction.enabled &= source == "maneuver_direction";
    s.stochastic_acceleration.enabled &= source == "stochastic_acceleration";
    s.space_weather.enabled &= source == "space_weather";
    s
}

/// One study per source (and a velocity-only stochastic diagnostic), with shares of
/// the summed variances.
fn source_shares(
    study: &SingleBurnStudy,
    settings: &McSettings,
    flow: &FlowSettings,
    out_dir: &Path,
    quiet: bool,
) -> Result<Vec<SourceShare>> {
    let trials = flow
        .share_trials
        .unwrap_or(settings.trials)
        .min(settings.trials)
        .max(2);
    let dir = out_dir.join("shares");
    std::fs::create_dir_all(&dir).map_err(|e| ApsisError::io(&dir, e))?;
    let runs = one_source_runs(settings);
    let mut rows = Vec::new();
    let mut vars = Vec::new();
    for (name, mut s, in_sum) in runs {
        s.trials = trials;
        let model = McModel::new(s)?;
        let table = study.run_labelled(&model, Shard::WHOLE, quiet, name)?;
        let file = dir.join(format!(
            "{}.csv",
            name.split(' ').next().unwrap_or("source")
        ));
        let file = if in_sum {
            file
        } else {
            dir.join("stochastic_acceleration_velocity_only.csv")
        };
        table.write(&file)?;
        let st: TableStats = report::table_stats(&table)?;
        let v = [
            st.sma_km.std.powi(2),
            st.ecc.std.powi(2),
            st.mean_elements.sma_km.std.powi(2),
            st.ric.rss_sigma_position_km.powi(2),
            st.ric.rss_sigma_velocity_kms.powi(2),
        ];
        if in_sum {
            vars.push(v);
        }
        rows.push((
            in_sum,
            v,
            SourceShare {
                source: name.to_string(),
                trials,
                sma_km_std: st.sma_km.std,
                ecc_std: st.ecc.std,
                mean_sma_km_std: st.mean_elements.sma_km.std,
                mean_ecc_std: st.mean_elements.ecc.std,
                position_km_1sigma: st.ric.rss_sigma_position_km,
                velocity_kms_1sigma: st.ric.rss_sigma_velocity_kms,
                share_sma: None,
                share_ecc: None,
                share_mean_sma: None,
                share_position: None,
                share_velocity: None,
                per_trial_csv: Some(file.display().to_string()),
            },
        ));
    }
    Ok(with_fractions(rows, &vars))
}

/// The one-source studies: each source of [`SOURCES`] alone (`space_weather` only when
/// its factors are drawn), in the sum; with equation-4 kicks also a diagnostic study of
/// velocity kicks only, outside it.
fn one_source_runs(settings: &McSettings) -> Vec<(&'static str, McSettings, bool)> {
    let mut runs: Vec<(&'static str, McSettings, bool)> = SOURCES
        .iter()
        .filter(|s| **s != "space_weather" || settings.space_weather.is_on())
        .map(|s| (*s, only_source(settings, s), true))
        .collect();
    if settings.stochastic_acceleration.enabled
        && settings.stochastic_acceleration.kicks == KickForm::Equation4
    {
        let mut s = only_source(settings, "stochastic_acceleration");
        s.stochastic_acceleration.kicks = KickForm::Velocity;
        runs.push(("stochastic_acceleration (velocity kicks only)", s, false));
    }
    runs
}

/// Each row's shares: its five variances (SMA, ecc, mean SMA, RIC position, RIC
/// velocity) over their sums across the studies in the sum, `vars` (none when a sum
/// is 0; none for a diagnostic row outside the sum).
fn with_fractions(rows: Vec<(bool, [f64; 5], SourceShare)>, vars: &[[f64; 5]]) -> Vec<SourceShare> {
    let total: Vec<f64> = (0..5).map(|k| vars.iter().map(|v| v[k]).sum()).collect();
    let frac = |v: f64, t: f64| if t > 0.0 { Some(v / t) } else { None };
    rows.into_iter()
        .map(|(in_sum, v, mut share)| {
            if in_sum {
                share.share_sma = frac(v[0], total[0]);
                share.share_ecc = frac(v[1], total[1]);
                share.share_mean_sma = frac(v[2], total[2]);
                share.share_position = frac(v[3], total[3]);
                share.share_velocity = frac(v[4], total[4]);
            }
            share
        })
        .collect()
}

/// The drawn inputs of `plans`, grouped by source in the order of [`SOURCES`]: the
/// regressors of [`super::shares`]. The direction error enters through its
/// components across the planned direction, `theta cos(phi)` and `theta sin(phi)`,
/// and through `theta^2` (the along-direction loss `1 - cos(theta)`).
pub fn source_regressors(plans: &[TrialPlan], settings: &McSettings) -> Vec<SourceRegressors> {
    let col = |f: &dyn Fn(&TrialPlan) -> f64| plans.iter().map(f).collect::<Vec<f64>>();
    let group = |name: &str, columns: Vec<Vec<f64>>| SourceRegressors {
        source: name.into(),
        columns,
    };
    let mut initial = Vec::new();
    for c in 0..3 {
        initial.push(col(&|p| p.initial_delta_position_km[c]));
    }
    for c in 0..3 {
        initial.push(col(&|p| p.initial_delta_velocity_kms[c]));
    }
    let kicks = plans.iter().map(|p| p.kicks.len()).max().unwrap_or(0);
    let mut stochastic = Vec::new();
    for j in 0..kicks {
        for c in 0..3 {
            stochastic.push(col(&|p| {
                p.kicks.get(j).map_or(0.0, |k| k.delta_velocity_kms[c])
            }));
            if settings.stochastic_acceleration.kicks.moves_position() {
                stochastic.push(col(&|p| {
                    p.kicks.get(j).map_or(0.0, |k| k.delta_position_km[c])
                }));
            }
        }
    }
    let th = |p: &TrialPlan| p.maneuver.elevation_rad;
    let az = |p: &TrialPlan| p.maneuver.azimuth_rad;
    let mut groups = vec![
        group("initial_state", initial),
        group("cd", vec![col(&|p| p.cd)]),
        group("cr", vec![col(&|p| p.cr)]),
        group("maneuver_magnitude", vec![col(&|p| p.maneuver.magnitude_z)]),
        group(
            "maneuver_direction",
            vec![
                col(&|p| th(p) * az(p).cos()),
                col(&|p| th(p) * az(p).sin()),
                col(&|p| th(p) * th(p)),
            ],
        ),
        group("stochastic_acceleration", stochastic),
    ];
    // The factors are lognormal: their logarithms are the normal inputs, and drag
    // is close to linear in them over the spread of a forecast error.
    if settings.space_weather.is_on() {
        groups.push(group(
            "space_weather",
            vec![
                col(&|p| p.flux_scale.f107.ln()),
                col(&|p| p.flux_scale.ap.ln()),
            ],
        ));
    }
    groups
}

/// Variance shares of the whole study by regression on its drawn inputs; none for
/// a study with fewer trials than regressors plus two (a fit needs them).
fn regression_share_report(
    model: &McModel,
    study: &SingleBurnStudy,
    table: &ResultsTable,
) -> Result<Option<RegressionShareReport>> {
    let arc = study.post_burn_arc();
    let plans = table
        .rows
        .iter()
        .map(|r| model.plan(r.trial, arc))
        .collect::<Result<Vec<_>>>()?;
    let sources = source_regressors(&plans, model.settings());
    let regressors: usize = sources.iter().map(|s| s.columns.len()).sum();
    if table.rows.len() < regressors + 2 {
        return Ok(None);
    }
    let col = |f: &dyn Fn(&super::results::TrialOutcome) -> f64| {
        table
            .rows
            .iter()
            .map(|r| f(&r.outcome))
            .collect::<Vec<f64>>()
    };
    let ric = table.ric_offsets()?;
    let part = |velocity: bool| -> Vec<Vec<f64>> {
        (0..3)
            .map(|c| {
                ric.iter()
                    .map(|(r, v)| if velocity { v[c] } else { r[c] })
                    .collect()
            })
            .collect()
    };
    let sma = regression_shares(&col(&|o| o.osc_sma_km), &sources)?;
    let ecc = regression_shares(&col(&|o| o.osc_ecc), &sources)?;
    let msma = regression_shares(&col(&|o| o.mean_sma_km.unwrap_or(o.osc_sma_km)), &sources)?;
    let mecc = regression_shares(&col(&|o| o.mean_ecc.unwrap_or(o.osc_ecc)), &sources)?;
    let pos = regression_shares_vector(&part(false), &sources)?;
    let vel = regression_shares_vector(&part(true), &sources)?;
    let (s_sma, s_ecc, s_msma, s_pos, s_vel) = (
        sma.shares(),
        ecc.shares(),
        msma.shares(),
        pos.shares(),
        vel.shares(),
    );
    let rows = sources
        .iter()
        .enumerate()
        .map(|(k, src)| SourceShare {
            source: src.source.clone(),
            trials: table.rows.len() as u64,
            sma_km_std: sma.variances[k].sqrt(),
            ecc_std: ecc.variances[k].sqrt(),
            mean_sma_km_std: msma.variances[k].sqrt(),
            mean_ecc_std: mecc.variances[k].sqrt(),
            position_km_1sigma: pos.variances[k].sqrt(),
            velocity_kms_1sigma: vel.variances[k].sqrt(),
            share_sma: Some(s_sma[k]),
            share_ecc: Some(s_ecc[k]),
            share_mean_sma: Some(s_msma[k]),
            share_position: Some(s_pos[k]),
            share_velocity: Some(s_vel[k]),
            per_trial_csv: None,
        })
        .collect();
    Ok(Some(RegressionShareReport {
        trials: table.rows.len() as u64,
        r_squared_sma: sma.r_squared,
        r_squared_ecc: ecc.r_squared,
        r_squared_mean_sma: msma.r_squared,
        r_squared_position: pos.r_squared,
        r_squared_velocity: vel.r_squared,
        sources: rows,
    }))
}

/// What the stochastic model means in kick sizes (module docs of
/// [`super::stochastic`]).
fn stochastic_notes(settings: &McSettings) -> Vec<String> {
    let st = &settings.stochastic_acceleration;
    if !st.enabled {
        return vec!["Stochastic accelerations are off.".into()];
    }
    let q = super::stochastic::spectral_density_km2_s3(st);
    let dt = st.interval_h * 3600.0;
    vec![format!(
        "Stochastic accelerations: {} km/s^2 RSS read in GMAT's SNC convention, q = sigma^2/3 = {:.3e} \
         km^2/s^3 per axis; every {} h a kick of per-axis sigma {:.3e} km/s in velocity{} \
         (equation 4).",
        st.intensity_rss_kms2,
        q,
        st.interval_h,
        (q * dt).sqrt(),
        if st.kicks.moves_position() {
            format!(
                " and {:.3} km in position (kicks = \"equation-4\", the full 6x6 factor)",
                (q * dt.powi(3) / 3.0).sqrt()
            )
        } else {
            " and none in position (kicks = \"velocity\", the paper's prose: \"instantaneous \
             changes in velocity\")"
                .into()
        }
    )]
}

fn nominal_notes(study: &SingleBurnStudy) -> Vec<String> {
    let n = study.nominal();
    let o = &n.outcome;
    vec![format!(
        "The nominal trial reaches osculating a = {:.3} km and mean a = {:.3} km at the target \
         epoch: the osculating-minus-mean difference there is {:.3} km (J2 short-period terms).",
        o.osc_sma_km,
        o.mean_sma_km.unwrap_or(f64::NAN),
        o.osc_sma_km - o.mean_sma_km.unwrap_or(f64::NAN)
    )]
}

/// The in-track spread that the SMA spread alone implies at the target epoch.
///
/// A change `da` of the semi-major axis at the burn changes the mean motion by
/// `dn = -3 n da / (2 a)`, so after `t` the in-track offset is
/// `dI = a dn t = -(3/2) n t da` (the secular term of the Clohessy-Wiltshire
/// solution; the periodic terms are of size `2 a de`, a few km here).
fn drift_note(study: &SingleBurnStudy, stats: &TableStats, kick_interval_s: f64) -> String {
    let n = study.nominal();
    let a = n.outcome.mean_sma_km.unwrap_or(n.outcome.osc_sma_km);
    let mean_motion = (crate::constants::MU_EARTH_KM3S2 / a.powi(3)).sqrt();
    let t = (n.goal_epoch - n.burn_epoch).to_seconds();
    let k = 1.5 * mean_motion * t;
    let sigma_a = stats.mean_elements.sma_km.std;
    // An SMA change made at the last kick (every `kick_interval_s` after ignition)
    // drifts for the remaining time only, the least any source of the study drifts.
    let last_kick_s = t - (t / kick_interval_s).floor() * kick_interval_s;
    let k_min = 1.5 * mean_motion * last_kick_s;
    format!(
        "In-track drift: an SMA change da made at ignition moves the spacecraft in-track by \
         (3/2) n t da = {k:.1} km per km of SMA at the target epoch ({t:.0} s later); made at the \
         last 12-hourly kick, {k_min:.1} km per km. This study: mean-SMA sigma {sigma_a:.3} km, \
         in-track sigma {:.1} km. The paper's SMA sigma of {} km implies {:.0} to {:.0} km in-track, \
         so its 0.528 km RIC position 1-sigma cannot be an epoch-to-epoch difference of states \
         with that SMA spread; it matches in size the components that do not drift (radial \
         position, in-track velocity).",
        stats.ric.sigma_position_km.y,
        PAPER.sma_std_km,
        k_min * PAPER.sma_std_km,
        k * PAPER.sma_std_km
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(source: &str) -> SourceShare {
        SourceShare {
            source: source.into(),
            trials: 2,
            sma_km_std: 0.0,
            ecc_std: 0.0,
            mean_sma_km_std: 0.0,
            mean_ecc_std: 0.0,
            position_km_1sigma: 0.0,
            velocity_kms_1sigma: 0.0,
            share_sma: None,
            share_ecc: None,
            share_mean_sma: None,
            share_position: None,
            share_velocity: None,
            per_trial_csv: None,
        }
    }

    /// Variances (1, 2, 3, 0, 4) and (3, 2, 1, 0, 0) in the sum: shares 1/4, 2/4, 3/4,
    /// none (a zero sum), 4/4 and 3/4, 2/4, 1/4, none, 0; a diagnostic row gets none.
    #[test]
    fn shares_are_variances_over_the_summed_variances() {
        let (a, b) = ([1.0, 2.0, 3.0, 0.0, 4.0], [3.0, 2.0, 1.0, 0.0, 0.0]);
        let rows = vec![
            (true, a, row("a")),
            (true, b, row("b")),
            (false, [9.0; 5], row("diagnostic")),
        ];
        let out = with_fractions(rows, &[a, b]);
        let got = |r: &SourceShare| {
            [
                r.share_sma,
                r.share_ecc,
                r.share_mean_sma,
                r.share_position,
                r.share_velocity,
            ]
        };
        assert_eq!(
            got(&out[0]),
            [Some(0.25), Some(0.5), Some(0.75), None, Some(1.0)]
        );
        assert_eq!(
            got(&out[1]),
            [Some(0.75), Some(0.5), Some(0.25), None, Some(0.0)]
        );
        assert_eq!(got(&out[2]), [None; 5]);
    }
}
