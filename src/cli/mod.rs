//! Command-line interface: raw arguments (clap derive) become validated settings,
//! the library does the work, and errors map to documented exit codes.
//!
//! Exit codes:
//! - `0`: success; every requested goal and constraint met.
//! - `1`: the run completed but a goal or constraint was not met (targeter did not
//!   converge, reserve breached, infeasible request); the report says which.
//! - `2`: bad input: the command line, a problem file or a data file was rejected.
//! - `3`: a numerical or internal failure (integration failed, solver failure).
//! - `4`: a download failed (`apsis data update` offline or the server down): not bad
//!   input, and nothing was changed.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

mod identity;
mod summary;

/// Output format of the document printed on stdout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum Format {
    /// Human-readable summary (default).
    #[default]
    Text,
    /// One JSON document.
    Json,
    /// A Markdown report.
    Markdown,
    /// CSV table.
    Csv,
}

/// Options of the commands that run a problem and write results (not `init` and
/// `data`, which have their own: an output folder or a format they cannot honour is
/// not offered).
#[derive(Debug, Clone, Args, Default)]
pub struct Common {
    /// Output folder (default `results/<problem name>/`).
    #[arg(long, short = 'o')]
    pub output: Option<PathBuf>,
    /// Format of what is printed on stdout.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    /// Print nothing but errors (and the requested document).
    #[arg(long, short = 'q')]
    pub quiet: bool,
    /// Print more detail (the optimizer's iteration log and its table).
    #[arg(long, short = 'v')]
    pub verbose: bool,
    /// Write into an output folder that holds the results of another problem file
    /// (recorded in its `problem-identity.json`); without it such a run is refused.
    #[arg(long)]
    pub force: bool,
}

/// A format `--export` writes a flown campaign in ([`crate::commands::export`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Export {
    /// CCSDS Orbit Comprehensive Message, `maneuvers.ocm`.
    Ocm,
    /// GMAT R2026a script, `gmat/campaign.script` and `gmat/apsis_expected.csv`.
    Gmat,
}

/// The library's export formats of `--export`.
fn formats(export: &[Export]) -> Vec<crate::commands::export::ExportFormat> {
    use crate::commands::export::ExportFormat;
    export
        .iter()
        .map(|e| match e {
            Export::Ocm => ExportFormat::Ocm,
            Export::Gmat => ExportFormat::Gmat,
        })
        .collect()
}

/// Options of `apsis data`.
#[derive(Debug, Clone, Args)]
pub struct DataOptions {
    /// Format of what is printed on stdout.
    #[arg(long, value_enum, default_value_t = DataFormat::Text, global = true)]
    pub format: DataFormat,
    /// Print nothing but errors (and the JSON document).
    #[arg(long, short = 'q', global = true)]
    pub quiet: bool,
}

/// What `apsis data` prints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum DataFormat {
    /// Human-readable lines (default).
    #[default]
    Text,
    /// One JSON document.
    Json,
}

/// apsis: design fuel-optimal orbit-raise campaigns and prove them with
/// high-fidelity simulation.
#[derive(Debug, Parser)]
#[command(name = "apsis", version, about, long_about = None,
    after_help = "Exit codes: 0 success; 1 goal or constraint not met; 2 bad input; 3 numerical failure; 4 a download failed (network).")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Propagate the initial state with the full force model and write an ephemeris.
    #[command(
        after_help = "Example:\n  apsis propagate problems/fermi-2022-appendix-a.toml --format json"
    )]
    Propagate {
        /// Problem file (TOML).
        file: PathBuf,
        /// Frame of `ephemeris.oem`: EME2000, GCRF or ITRF (also TEME); the CSV stays EME2000.
        #[arg(long, default_value = "EME2000", value_parser = parse_frame)]
        frame: crate::frames::convert::StateFrame,
        #[command(flatten)]
        common: Common,
    },
    /// Validate a problem file without running it: every error at once (file, line,
    /// key, value, allowed range), and the commands the file can run.
    #[command(after_help = "Example:\n  apsis check problems/fermi-2022-appendix-a-mc.toml")]
    Check {
        /// Problem file (TOML).
        file: PathBuf,
        #[command(flatten)]
        common: Common,
    },
    /// Design one finite burn with the differential corrector (paper section 2.4) and
    /// write the thrust history file, predicted ephemeris and burn summary.
    #[command(
        after_help = "Example:\n  apsis target problems/fermi-2022-appendix-a-burn.toml --format json"
    )]
    Target {
        /// Problem file (TOML) with `[propulsion]` and `[target]` tables.
        file: PathBuf,
        /// Frame of `ephemeris.oem`: EME2000, GCRF or ITRF (also TEME); the design stays EME2000.
        #[arg(long, default_value = "EME2000", value_parser = parse_frame)]
        frame: crate::frames::convert::StateFrame,
        #[command(flatten)]
        common: Common,
    },
    /// Run a whole multi-burn campaign in high fidelity (each burn designed by the
    /// targeter as the tank empties), check the altitude band and the end-of-life reserve.
    #[command(
        after_help = "Example:\n  apsis evaluate problems/fermi-2022-table2.toml --format json"
    )]
    Evaluate {
        /// Campaign problem file (TOML).
        file: PathBuf,
        /// Also write the plan for another tool: `ocm` (CCSDS OCM, `maneuvers.ocm`) or
        /// `gmat` (a GMAT script re-flying it, `gmat/campaign.script`); repeatable. The
        /// CCSDS OPM `maneuvers.opm` is always written.
        #[arg(long, value_enum, value_name = "FORMAT")]
        export: Vec<Export>,
        #[command(flatten)]
        common: Common,
    },
    /// End-of-life controlled-reentry budget from the problem's orbit and fuel.
    #[command(after_help = "Example:\n  apsis eol problems/fermi-2022-table2.toml --format json")]
    Eol {
        /// Problem file (TOML) with `[propulsion]` and optionally `[eol]`.
        file: PathBuf,
        #[command(flatten)]
        common: Common,
    },
    /// Optimize the whole campaign for minimum fuel (sequential convex programming with
    /// Clarabel), under the target orbit, the altitude band and the end-of-life reserve;
    /// every iterate is checked by the propagator.
    #[command(
        after_help = "Examples:\n  apsis optimize problems/fermi-2022-optimized.toml --format json\n  apsis optimize problems/fermi-2022-optimized.toml --trade"
    )]
    Optimize {
        /// Campaign problem file (TOML) with an `[optimizer]` table.
        file: PathBuf,
        /// Run the trade study instead: fuel and margin against the target altitude, and
        /// the highest circular altitude that keeps the reserve (with the probability of
        /// `[optimizer] reserve_probability`, when the problem sets one).
        #[arg(long, conflicts_with = "calibration_trade")]
        trade: bool,
        /// Run the calibration trade instead (needs `[optimizer] reserve_probability`):
        /// checkout-burn length against the thrust-scale posterior, the final-orbit spread,
        /// P(reserve) and fuel (`calibration-trade.{json,md,svg}`).
        #[arg(long)]
        calibration_trade: bool,
        /// Trials of the Monte Carlo verification of a chance-constrained optimum
        /// (`[optimizer] reserve_probability = p`). Default: twice the fewest with which a
        /// run without a failure verifies p, at least 1000 (1000 at p = 0.99, 7400 at
        /// p = 0.999); a count too small ever to verify p is refused.
        #[arg(long, value_name = "N")]
        verification_trials: Option<u64>,
        /// Also write the optimized plan for another tool: `ocm` (CCSDS OCM,
        /// `maneuvers.ocm`) or `gmat` (a GMAT script re-flying it, `gmat/campaign.script`);
        /// repeatable. The CCSDS OPM `maneuvers.opm` is always written.
        #[arg(long, value_enum, value_name = "FORMAT", conflicts_with_all = ["trade", "calibration_trade"])]
        export: Vec<Export>,
        #[command(flatten)]
        common: Common,
    },
    /// Monte Carlo of the single burn (paper section 3): perturb the state and Cd/Cr at
    /// the data cut-off, retarget, apply execution errors, propagate with stochastic
    /// accelerations. `--campaign` runs the whole campaign under execution errors instead.
    #[command(
        after_help = "Examples:\n  apsis montecarlo problems/fermi-2022-appendix-a-mc.toml --trials 200 --seed 7\n  apsis montecarlo problems/fermi-2022-appendix-a-mc.toml --shard 1/4 -o results/shard1\n  apsis montecarlo problems/fermi-2022-table2.toml --campaign --trials 50\n  apsis montecarlo problems/fermi-2022-table2-mc.toml --campaign --plan results/fermi-2022-optimized/plan.json\n  apsis montecarlo problems/fermi-2022-table2-mc.toml --campaign --compare --plan results/fermi-2022-optimized/plan.json"
    )]
    Montecarlo {
        /// Problem file (TOML) with a `[montecarlo]` table.
        file: PathBuf,
        /// Number of trials (overrides the file).
        #[arg(long)]
        trials: Option<u64>,
        /// Random seed (overrides the file).
        #[arg(long)]
        seed: Option<u64>,
        /// Run only shard K of N (disjoint trial ranges), e.g. `--shard 2/8`.
        #[arg(long, value_parser = parse_shard)]
        shard: Option<crate::mc::Shard>,
        /// Campaign Monte Carlo (execution errors and thrust-scale uncertainty on every
        /// burn, later burns retargeted from the dispersed state). Flies the problem's own
        /// plan: its deterministic optimum when it has an `[optimizer]`, else its
        /// `[campaign]`.
        #[arg(long)]
        campaign: bool,
        /// With `--campaign`: fly this written plan (the `plan.json` of `apsis optimize`)
        /// instead; repeat to fly several, side by side with the same draws.
        #[arg(long, value_name = "PLAN.json")]
        plan: Vec<PathBuf>,
        /// With `--campaign`: fly the problem's own plans (hand design, and the
        /// optimum with an `[optimizer]`) and every `--plan` with the same draws, in one
        /// table (`comparison.md`).
        #[arg(long)]
        compare: bool,
        #[command(flatten)]
        common: Common,
    },
    /// Merge the per-trial CSV files of `montecarlo --shard` runs into one study.
    #[command(
        name = "montecarlo-merge",
        after_help = "Example:\n  apsis montecarlo-merge results/shard1/trials-shard-1-of-2.csv results/shard2/trials-shard-2-of-2.csv -o results/merged"
    )]
    MontecarloMerge {
        /// Shard CSV files.
        files: Vec<PathBuf>,
        /// The study's problem file, for its name, the nominal burn and the variance
        /// shares (default: the one recorded in the shards' folders).
        #[arg(long)]
        problem: Option<PathBuf>,
        #[command(flatten)]
        common: Common,
    },
    /// Write a commented template problem file to start from.
    #[command(
        after_help = "Examples:\n  apsis init my-orbit.toml\n  apsis init my-campaign.toml --template evaluate\n  apsis init my-raise.toml --template optimize"
    )]
    Init {
        /// Where to write the template (refuses to overwrite unless --force).
        file: PathBuf,
        /// Which command the problem is for.
        #[arg(long, value_enum, default_value_t = Template::Propagate)]
        template: Template,
        /// Overwrite an existing file.
        #[arg(long)]
        force: bool,
        /// Print nothing but errors.
        #[arg(long, short = 'q')]
        quiet: bool,
    },
    /// Earth orientation and space-weather files: what is used, and updating them.
    #[command(
        after_help = "Examples:\n  apsis data status\n  APSIS_DATA_DIR=~/.local/share/apsis apsis data update\n  apsis data update --dir mydata --from ~/Downloads"
    )]
    Data {
        #[command(subcommand)]
        action: DataAction,
        #[command(flatten)]
        options: DataOptions,
    },
}

/// `apsis data` actions.
#[derive(Debug, Subcommand)]
pub enum DataAction {
    /// The files a run uses by default, their observed, predicted and monthly spans, and age.
    Status,
    /// Fetch finals2000A.all and SW-All.csv (with the system's `curl`), verify them, and
    /// replace the copies in the data folder atomically (the previous copy is kept as
    /// `<name>.old`).
    Update {
        /// Folder to update (default `$APSIS_DATA_DIR`; runs read it when that variable names it).
        #[arg(long)]
        dir: Option<PathBuf>,
        /// Take the files from this folder (brought by hand) instead of downloading them.
        #[arg(long, conflicts_with = "mirror")]
        from: Option<PathBuf>,
        /// Download `<URL>/finals2000A.all` and `<URL>/SW-All.csv` instead of the public sources.
        #[arg(long)]
        mirror: Option<String>,
    },
}

/// Problem templates offered by `apsis init`, one per command. Each has a short header
/// saying what to edit and how to run it, and takes its `name` from the file name, so a
/// run on it writes to `results/<file stem>/` and never over a shipped result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Template {
    /// A state propagated with the full force model, for `apsis propagate`.
    #[value(alias = "appendix-a")]
    Propagate,
    /// One finite burn to a goal orbit, for `apsis target`.
    #[value(alias = "burn")]
    Target,
    /// A five-burn orbit-raise campaign with its end-of-life reserve, for `apsis evaluate` and `apsis eol`.
    #[value(alias = "table2")]
    Evaluate,
    /// The same campaign with optimizer settings, for `apsis optimize` (and `--trade`).
    Optimize,
    /// Monte Carlo of one burn under navigation and execution errors, for `apsis montecarlo`.
    Montecarlo,
}

impl Template {
    /// The template text with `@NAME@` and `@FILE@` still to fill in.
    fn raw(self) -> &'static str {
        match self {
            Template::Propagate => include_str!("../../templates/propagate.toml"),
            Template::Target => include_str!("../../templates/target.toml"),
            Template::Evaluate => include_str!("../../templates/evaluate.toml"),
            Template::Optimize => include_str!("../../templates/optimize.toml"),
            Template::Montecarlo => include_str!("../../templates/montecarlo.toml"),
        }
    }

    /// The command the template is made for.
    pub fn command(self) -> &'static str {
        match self {
            Template::Propagate => "propagate",
            Template::Target => "target",
            Template::Evaluate => "evaluate",
            Template::Optimize => "optimize",
            Template::Montecarlo => "montecarlo",
        }
    }

    /// The template for `file`: named after the file's stem, which contains only
    /// characters a TOML string and a folder name can hold.
    pub fn text_for(self, file: &std::path::Path) -> String {
        let stem = file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let name: String = stem
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' {
                    c
                } else {
                    '-'
                }
            })
            .collect();
        let name = if name.is_empty() {
            "my-problem".into()
        } else {
            name
        };
        self.raw()
            .replace("@NAME@", &name)
            .replace("@FILE@", &file.display().to_string())
    }
}

/// What a finished command tells the shell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Everything requested was met.
    Success,
    /// The run completed but a goal or constraint was not met.
    GoalNotMet,
}

/// Exit code for an error: 2 for bad input, 3 for numerical failures, 4 for a
/// download that failed (offline, server down: the input was fine).
pub fn exit_code_for(e: &crate::ApsisError) -> i32 {
    use crate::ApsisError as E;
    match e {
        E::Io { .. } | E::Parse { .. } | E::InvalidInput { .. } | E::OutOfCoverage { .. } => 2,
        E::Reentry { .. } => 1,
        E::Integration { .. } | E::Model { .. } | E::Numerical(_) => 3,
        E::Network { .. } => 4,
    }
}

/// The output folder of a run: `--output`, else `results/<problem name>/`.
pub fn output_dir(common: &Common, problem: &crate::schema::problem::Problem) -> PathBuf {
    common.output.clone().unwrap_or_else(|| {
        let name = problem.name.clone().unwrap_or_else(|| {
            problem
                .source_path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "run".into())
        });
        PathBuf::from("results").join(name)
    })
}

/// [`output_dir`], checked writable before any work ([`crate::files::atomic::check_writable`]).
fn writable_output_dir(
    common: &Common,
    problem: &crate::schema::problem::Problem,
) -> crate::Result<PathBuf> {
    let out = output_dir(common, problem);
    crate::files::atomic::check_writable(&out)?;
    Ok(out)
}

/// Parse `--shard K/N` while the command line is read, so a bad value is refused
/// before any work (clap reports it with exit code 2).
fn parse_shard(text: &str) -> std::result::Result<crate::mc::Shard, String> {
    text.parse::<crate::mc::Shard>().map_err(|e| e.reason())
}

/// When a run started: its wall time goes to the run log.
#[derive(Debug, Clone, Copy)]
struct RunClock {
    clock: std::time::Instant,
}

impl RunClock {
    fn start() -> Self {
        Self {
            clock: std::time::Instant::now(),
        }
    }
}

/// `--frame NAME` (see [`crate::frames::convert::StateFrame::parse`]).
fn parse_frame(name: &str) -> std::result::Result<crate::frames::convert::StateFrame, String> {
    crate::frames::convert::StateFrame::parse(name).ok_or_else(|| {
        format!(
            "`{name}`: supported frames are {}",
            crate::frames::convert::FRAME_NAMES
        )
    })
}

impl Command {
    /// The run options of the command (`init` and `data` have none of their own
    /// beyond `--quiet` and the data format, which are carried over).
    pub fn common(&self) -> Common {
        match self {
            Command::Propagate { common, .. }
            | Command::Check { common, .. }
            | Command::Target { common, .. }
            | Command::Evaluate { common, .. }
            | Command::Eol { common, .. }
            | Command::Optimize { common, .. }
            | Command::Montecarlo { common, .. }
            | Command::MontecarloMerge { common, .. } => common.clone(),
            Command::Init { quiet, .. } => Common {
                quiet: *quiet,
                ..Common::default()
            },
            Command::Data { options, .. } => Common {
                quiet: options.quiet,
                format: match options.format {
                    DataFormat::Text => Format::Text,
                    DataFormat::Json => Format::Json,
                },
                ..Common::default()
            },
        }
    }
}

/// Load the problem file and claim its output folder (see [`identity`]).
fn load(
    common: &Common,
    file: &std::path::Path,
) -> crate::Result<(crate::schema::problem::Problem, PathBuf)> {
    let problem = crate::schema::problem::Problem::from_file(file)?;
    problem.refuse_opm_maneuvers()?;
    load_output(common, problem)
}

/// The output folder of a loaded problem, claimed for it.
fn load_output(
    common: &Common,
    problem: crate::schema::problem::Problem,
) -> crate::Result<(crate::schema::problem::Problem, PathBuf)> {
    let out = writable_output_dir(common, &problem)?;
    identity::claim(&out, &problem.source_path, common.force)?;
    Ok((problem, out))
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> crate::Result<Outcome> {
    let common = &cli.command.common();
    let clock = RunClock::start();
    match &cli.command {
        Command::Check { file, .. } => {
            let report = crate::commands::check::check_file(file)?;
            match common.format {
                Format::Json => print_out(&format!(
                    "{}\n",
                    serde_json::to_string_pretty(&report)
                        .map_err(|e| crate::ApsisError::Numerical(format!("JSON output: {e}")))?
                )),
                _ => print_out(&report.to_text()),
            }
            if report.errors.is_empty() {
                Ok(Outcome::Success)
            } else {
                Err(crate::ApsisError::invalid(
                    file.display().to_string(),
                    "(problem file)",
                    format!("{} error(s)", report.errors.len()),
                    "listed above",
                ))
            }
        }
        Command::Propagate { file, frame, .. } => {
            // The one command that flies an OPM's own maneuvers.
            let (problem, out) =
                load_output(common, crate::schema::problem::Problem::from_file(file)?)?;
            let spinner = Spinner::start(common, "propagating");
            let report = crate::commands::propagate::run_propagate_in(&problem, &out, *frame)?;
            spinner.finish();
            let csv_path = out.join("ephemeris.csv");
            let csv = std::fs::read_to_string(&csv_path)
                .map_err(|e| crate::ApsisError::io(&csv_path, e))?;
            match common.format {
                Format::Json => print_out(&format!(
                    "{}\n",
                    serde_json::to_string_pretty(&propagate_json(&report)?)
                        .map_err(|e| crate::ApsisError::Numerical(format!("JSON output: {e}")))?
                )),
                _ => emit(common, &report, &report.to_markdown(), &csv, &out)?,
            }
            log_run(&out, "propagate", &problem, clock);
            Ok(Outcome::Success)
        }
        Command::Target { file, frame, .. } => {
            let (problem, out) = load(common, file)?;
            let before = PlotSnapshot::of(&out);
            let spinner = Spinner::start(common, "designing the burn");
            let report = crate::targeter::run_target_in(&problem, &out, *frame)?;
            spinner.finish();
            let md = crate::targeter::products::render_markdown(&report);
            let review = RunReport::of(&problem, "target", &summary::target(&report));
            review.write(&md, &out, &before)?;
            let csv = crate::report::document::first_table_csv(&md).unwrap_or_default();
            emit(common, &report, &md, &csv, &out)?;
            log_run(&out, "target", &problem, clock);
            Ok(if report.converged {
                Outcome::Success
            } else {
                Outcome::GoalNotMet
            })
        }
        Command::Evaluate { file, export, .. } => {
            let (problem, out) = load(common, file)?;
            let before = PlotSnapshot::of(&out);
            let spinner = Spinner::start(common, "running the campaign");
            let report = crate::campaign::run_evaluate(&problem, &out)?;
            spinner.finish();
            let md = crate::campaign::report::markdown(&report);
            crate::commands::export::write_exports(&problem, &report, &out, &formats(export))?;
            let review = RunReport::of(&problem, "evaluate", &summary::evaluate(&report));
            review.write(&md, &out, &before)?;
            let csv = crate::campaign::report::burns_csv(&report);
            emit(common, &report, &md, &csv, &out)?;
            log_run(&out, "evaluate", &problem, clock);
            Ok(if report.feasible() {
                Outcome::Success
            } else {
                Outcome::GoalNotMet
            })
        }
        Command::Eol { file, .. } => {
            let (problem, out) = load(common, file)?;
            let before = PlotSnapshot::of(&out);
            let spinner = Spinner::start(common, "designing the reentry burns");
            let report = crate::commands::eol::run_eol(&problem, &out)?;
            spinner.finish();
            let md = crate::eol::markdown(&report);
            let review = RunReport::of(&problem, "eol", &summary::eol(&report));
            review.write(&md, &out, &before)?;
            let csv = crate::report::document::first_table_csv(&md).unwrap_or_default();
            emit(common, &report, &md, &csv, &out)?;
            log_run(&out, "eol", &problem, clock);
            Ok(if report.reserve_met {
                Outcome::Success
            } else {
                Outcome::GoalNotMet
            })
        }
        Command::Optimize {
            file,
            trade,
            calibration_trade,
            verification_trials,
            export,
            ..
        } => {
            let (problem, out) = load(common, file)?;
            // The verification's trial count is checked before any optimization runs.
            crate::commands::robust::check_trials_flag(&problem, *verification_trials)?;
            let before = PlotSnapshot::of(&out);
            let progress = OptimizeProgress::new(common);
            if *calibration_trade {
                let report = crate::optimize::calibration::run_calibration_trade_observed(
                    &problem,
                    &out,
                    progress.observer(),
                )?;
                progress.finish();
                let md = crate::optimize::calibration::markdown(&report);
                RunReport::of(
                    &problem,
                    "optimize --calibration-trade",
                    &summary::calibration_trade(&report),
                )
                .write(&md, &out, &before)?;
                let csv = crate::report::document::first_table_csv(&md).unwrap_or_default();
                emit(common, &report, &md, &csv, &out)?;
                log_run(&out, "optimize --calibration-trade", &problem, clock);
                return Ok(Outcome::Success);
            }
            if *trade {
                let report = crate::optimize::trade::run_trade_observed(
                    &problem,
                    &out,
                    progress.observer(),
                )?;
                progress.finish();
                let md = crate::optimize::trade::markdown(&report);
                let review = RunReport::of(&problem, "optimize --trade", &summary::trade(&report));
                review.write(&md, &out, &before)?;
                let csv = crate::report::document::first_table_csv(&md).unwrap_or_default();
                emit(common, &report, &md, &csv, &out)?;
                log_run(&out, "optimize --trade", &problem, clock);
                return Ok(Outcome::Success);
            }
            let report = optimize_verified(
                &problem,
                &out,
                progress.observer(),
                common.quiet,
                *verification_trials,
            )?;
            progress.finish();
            let md = crate::optimize::output::markdown(&report);
            crate::commands::export::write_exports(
                &problem,
                &report.evaluation,
                &out,
                &formats(export),
            )?;
            let review = RunReport::of(&problem, "optimize", &summary::optimize(&report));
            review.write(&md, &out, &before)?;
            let csv = crate::campaign::report::burns_csv(&report.evaluation);
            // The iteration table is for `--verbose` (it is in the report and
            // `iterations.md` in any case).
            let printed = if common.verbose {
                md
            } else {
                crate::optimize::output::without_iterations(&md)
            };
            emit(common, &report, &printed, &csv, &out)?;
            log_run(&out, "optimize", &problem, clock);
            // The report's own exit code: its status already accounts for every
            // constraint violation of the re-simulated plan.
            Ok(if report.exit_code == 0 {
                Outcome::Success
            } else {
                Outcome::GoalNotMet
            })
        }
        Command::Montecarlo {
            file,
            trials,
            seed,
            shard,
            campaign,
            plan,
            compare,
            ..
        } => {
            if !*campaign && (!plan.is_empty() || *compare) {
                return Err(crate::ApsisError::invalid(
                    "command line",
                    if *compare { "--compare" } else { "--plan" },
                    "given",
                    "only with --campaign (the single-burn study flies its [target] burn)",
                ));
            }
            let problem = crate::schema::problem::Problem::from_file(file)?;
            problem.refuse_opm_maneuvers()?;
            let out = writable_output_dir(common, &problem)?;
            let overrides = crate::mc::flow::McOverrides {
                trials: *trials,
                seed: *seed,
                shard: *shard,
                quiet: common.quiet || common.format != Format::Text,
            };
            if *campaign {
                let out = if common.output.is_some() {
                    out
                } else {
                    out.join("campaign-mc")
                };
                identity::claim(&out, &problem.source_path, common.force)?;
                let before = PlotSnapshot::of(&out);
                let outcome =
                    crate::commands::campaign_mc::run(&problem, plan, *compare, &out, &overrides)?;
                let (md, csv, boxed) = match &outcome {
                    crate::commands::campaign_mc::CampaignMcOutcome::One(r) => (
                        std::fs::read_to_string(&r.summary_markdown).unwrap_or_default(),
                        read_csv(&out.join("campaign_trials.csv"))?,
                        summary::campaign_montecarlo(r),
                    ),
                    crate::commands::campaign_mc::CampaignMcOutcome::Compared(c) => (
                        std::fs::read_to_string(&c.summary_markdown).unwrap_or_default(),
                        crate::commands::campaign_mc::comparison_csv(c),
                        summary::campaign_comparison(c),
                    ),
                };
                RunReport::of(&problem, "montecarlo --campaign", &boxed)
                    .write(&md, &out, &before)?;
                emit(common, &outcome, &md, &csv, &out)?;
                log_run(&out, "montecarlo --campaign", &problem, clock);
                return Ok(Outcome::Success);
            }
            identity::claim(&out, &problem.source_path, common.force)?;
            let before = PlotSnapshot::of(&out);
            let report = crate::mc::flow::run_montecarlo(&problem, &out, &overrides)?;
            let md = crate::mc::report::markdown(&report, &[]);
            let review = RunReport::of(&problem, "montecarlo", &summary::montecarlo(&report));
            review.write(&md, &out, &before)?;
            let trials_csv = match shard {
                Some(s) if *s != crate::mc::Shard::WHOLE => {
                    format!("trials-shard-{}-of-{}.csv", s.index, s.count)
                }
                _ => "trials.csv".to_string(),
            };
            let csv = read_csv(&out.join(trials_csv))?;
            emit(common, &report, &md, &csv, &out)?;
            log_run(&out, "montecarlo", &problem, clock);
            // A failed nominal design is a failed study (exit 1).
            if report.nominal.as_ref().is_some_and(|n| !n.converged) {
                eprintln!("{}", report.status);
                return Ok(Outcome::GoalNotMet);
            }
            Ok(Outcome::Success)
        }
        Command::MontecarloMerge { files, problem, .. } => {
            let out = common
                .output
                .clone()
                .unwrap_or_else(|| PathBuf::from("results/montecarlo-merged"));
            // The study's problem: given, or the one the shards' folders recorded.
            let problem_file = match problem {
                Some(p) => Some(p.clone()),
                None => identity::recorded_problem(files),
            };
            let problem = problem_file
                .as_deref()
                .map(crate::schema::problem::Problem::from_file)
                .transpose()?;
            if let Some(p) = &problem {
                identity::claim(&out, &p.source_path, common.force)?;
            }
            let before = PlotSnapshot::of(&out);
            let report = crate::mc::flow::run_montecarlo_merge(files, &out, problem.as_ref())?;
            let md = crate::mc::report::markdown(&report, &[]);
            let review = match &problem {
                Some(p) => RunReport::of(p, "montecarlo-merge", &summary::montecarlo(&report)),
                None => RunReport {
                    command: "montecarlo-merge",
                    title: format!(
                        "apsis montecarlo-merge: {}",
                        report.problem.as_deref().unwrap_or("merged shards")
                    ),
                    intro: "The shards' problem file was not found (give it with `--problem`): \
                            no nominal burn and no variance shares."
                        .into(),
                    summary: summary::montecarlo(&report),
                    problem: None,
                },
            };
            review.write(&md, &out, &before)?;
            let csv = read_csv(&out.join("trials.csv"))?;
            emit(common, &report, &md, &csv, &out)?;
            if let Some(p) = &problem {
                record_identity(&out, p);
            }
            Ok(Outcome::Success)
        }
        Command::Data { action, .. } => run_data(common, action),
        Command::Init {
            file,
            template,
            force,
            ..
        } => {
            if file.exists() && !force {
                return Err(crate::ApsisError::invalid(
                    "apsis init",
                    "FILE",
                    file.display(),
                    "already exists, and apsis init does not overwrite a file: choose another name, or add --force",
                ));
            }
            crate::files::atomic::write_atomic_str(file, &template.text_for(file))?;
            if !common.quiet {
                println!(
                    "Wrote {file} (template `{t}`). Edit it, then run: apsis {t} {file}",
                    file = file.display(),
                    t = template.command()
                );
            }
            Ok(Outcome::Success)
        }
    }
}

/// `apsis data status` and `apsis data update`.
fn run_data(common: &Common, action: &DataAction) -> crate::Result<Outcome> {
    use crate::data::{store, update};
    let today = crate::time::utc_mjd(
        hifitime::Epoch::now()
            .map_err(|e| crate::ApsisError::Numerical(format!("system clock: {e}")))?,
    );
    match action {
        DataAction::Status => {
            let files = store::status(today);
            match common.format {
                Format::Json => println!(
                    "{}",
                    serde_json::to_string_pretty(&files)
                        .map_err(|e| crate::ApsisError::Numerical(format!("JSON output: {e}")))?
                ),
                _ => print!("{}", store::status_text(&files)),
            }
            // A file a run would fail to read is bad input: say so in the exit code
            // too (issue 28 item 7; it exited 0).
            if let Some(f) = files.iter().find(|f| f.error.is_some()) {
                return Err(crate::ApsisError::invalid(
                    "apsis data status",
                    &f.what,
                    &f.path,
                    f.error.clone().unwrap_or_default(),
                ));
            }
        }
        DataAction::Update { dir, from, mirror } => {
            let dir = dir.clone().or_else(store::user_data_dir).ok_or_else(|| {
                crate::ApsisError::invalid(
                    "command line",
                    "--dir",
                    "missing",
                    format!(
                        "give --dir DIR or set {} (the folder runs read updated files from)",
                        crate::files::paths::ENV_DATA_DIR
                    ),
                )
            })?;
            let source = match (from, mirror) {
                (Some(f), _) => update::UpdateSource::Folder(f.clone()),
                (None, Some(m)) => update::UpdateSource::Mirror(m.clone()),
                (None, None) => update::UpdateSource::Public,
            };
            let done = update::update(&dir, &source, today)?;
            match common.format {
                Format::Json => println!(
                    "{}",
                    serde_json::to_string_pretty(&done)
                        .map_err(|e| crate::ApsisError::Numerical(format!("JSON output: {e}")))?
                ),
                _ if common.quiet => {}
                _ => {
                    for f in &done {
                        println!(
                            "updated {} from {} (covers to {}{})",
                            f.path,
                            f.from,
                            f.last_day,
                            f.previous
                                .as_ref()
                                .map(|p| format!("; previous copy kept as {p}"))
                                .unwrap_or_default()
                        );
                    }
                    if store::user_data_dir().as_deref() != Some(dir.as_path()) {
                        println!(
                            "Runs read these files when {}={} is set.",
                            crate::files::paths::ENV_DATA_DIR,
                            dir.display()
                        );
                    }
                }
            }
        }
    }
    Ok(Outcome::Success)
}

/// A CSV product of a run, for `--format csv`.
fn read_csv(path: &std::path::Path) -> crate::Result<String> {
    std::fs::read_to_string(path).map_err(|e| crate::ApsisError::io(path, e))
}

/// Append one line to `run.log` in the output folder: when, which apsis, which command
/// on which file, and the wall time. Timings and dates live here rather than in the
/// results, so that re-running a command on the same inputs leaves the results byte
/// for byte as they were (`run.log` is not tracked). A log that cannot be written is
/// not worth failing a finished run for.
fn log_run(
    out: &std::path::Path,
    command: &str,
    problem: &crate::schema::problem::Problem,
    clock: RunClock,
) {
    use std::io::Write as _;
    let now = hifitime::Epoch::now()
        .map(crate::time::format_iso_utc)
        .unwrap_or_else(|_| "unknown date".into());
    let line = format!(
        "{now} UTC  apsis {} {command} {}: {:.2} s wall\n",
        env!("CARGO_PKG_VERSION"),
        problem.source_path.display(),
        clock.clock.elapsed().as_secs_f64()
    );
    if let Ok(mut f) = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(out.join("run.log"))
    {
        let _ = f.write_all(line.as_bytes());
    }
    record_identity(out, problem);
}

/// Record, once a run's results are written, which problem file they are of
/// ([`identity`]); like the log, a record that cannot be written does not fail the run.
fn record_identity(out: &std::path::Path, problem: &crate::schema::problem::Problem) {
    if let Ok(id) = identity::Identity::of(&problem.source_path) {
        let _ = id.record(out);
    }
}

/// A progress bar (`len` steps) or spinner (`None`) on stderr drawn with `template`;
/// hidden under `--quiet`, with a machine-readable `--format`, and when stderr is not a
/// terminal (indicatif draws nothing then).
fn stderr_bar(common: &Common, len: Option<u64>, template: &str) -> indicatif::ProgressBar {
    if common.quiet || common.format != Format::Text {
        return indicatif::ProgressBar::hidden();
    }
    let bar =
        indicatif::ProgressBar::with_draw_target(len, indicatif::ProgressDrawTarget::stderr());
    // The templates are constants; if indicatif refused one, its default style stays.
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.enable_steady_tick(std::time::Duration::from_millis(150));
    bar
}

/// A spinner with the elapsed time while a long phase runs (see [`stderr_bar`]).
struct Spinner(indicatif::ProgressBar);

impl Spinner {
    fn start(common: &Common, what: &str) -> Self {
        let bar = stderr_bar(common, None, "{spinner} {msg} ({elapsed})");
        bar.set_message(what.to_string());
        Self(bar)
    }

    fn finish(self) {
        self.0.finish_and_clear();
    }
}

/// The optimizer's progress on stderr: a bar over the starts (or trade points) with
/// the current iteration as its message, and with `--verbose` one line per iteration.
struct OptimizeProgress {
    bar: indicatif::ProgressBar,
    verbose: bool,
    /// stderr is not a terminal (a batch job, a log file): the bar draws nothing
    /// there, so each start, trade point and phase is one plain line instead.
    plain: bool,
}

impl OptimizeProgress {
    fn new(common: &Common) -> Self {
        use std::io::IsTerminal as _;
        Self {
            bar: stderr_bar(
                common,
                Some(0),
                "{prefix} [{bar:25}] {pos}/{len} {msg} ({elapsed})",
            ),
            verbose: common.verbose && !common.quiet,
            plain: !common.quiet && !std::io::stderr().is_terminal(),
        }
    }

    /// The observer the optimizer calls.
    fn observer(&self) -> crate::optimize::progress::Observer {
        use crate::optimize::progress::Event;
        let bar = self.bar.clone();
        let verbose = self.verbose;
        let plain = self.plain;
        let clock = std::time::Instant::now();
        // Off a terminal, iterations are summarised at most every PLAIN_EVERY_S.
        let last_iteration_line = std::sync::Mutex::new(None::<std::time::Instant>);
        crate::optimize::progress::Observer::new(move |event: &Event| {
            if plain {
                let throttled = matches!(event, Event::Iteration { .. }) && {
                    let mut last = last_iteration_line
                        .lock()
                        .unwrap_or_else(|e| e.into_inner());
                    let due = last.is_none_or(|t| t.elapsed().as_secs_f64() >= PLAIN_EVERY_S);
                    if due {
                        *last = Some(std::time::Instant::now());
                    }
                    !due
                };
                if let Some(text) = plain_progress_line(event, bar.length().unwrap_or(0)) {
                    if !throttled
                        && !(verbose && matches!(event, Event::Iteration { .. } | Event::Phase(_)))
                    {
                        eprintln!("[{:>6.1} s] {text}", clock.elapsed().as_secs_f64());
                    }
                }
            }
            match event {
                Event::Starts { count } => {
                    bar.set_prefix("optimizing, start");
                    bar.set_length(*count as u64);
                }
                Event::Start {
                    index,
                    offset_orbits,
                } => {
                    bar.set_position(*index as u64);
                    bar.set_message(format!("(burns moved {offset_orbits:+.3} orbit)"));
                }
                Event::TradePoints { count } => {
                    bar.set_prefix("trade, altitude");
                    bar.set_length(*count as u64);
                }
                Event::TradePoint {
                    index,
                    target_alt_km,
                } => {
                    if *index as u64 >= bar.length().unwrap_or(0) {
                        bar.set_length(*index as u64 + 1);
                    }
                    bar.set_position(*index as u64);
                    bar.set_message(format!("{target_alt_km:.2} km"));
                }
                Event::Iteration {
                    pass,
                    record,
                    fuel_unit_kg,
                } => {
                    let line =
                        crate::optimize::progress::iteration_line(*pass, record, *fuel_unit_kg);
                    if verbose {
                        bar.suspend(|| eprintln!("{line}"));
                    }
                    bar.set_message(line);
                }
                Event::Phase(what) => {
                    bar.set_message(what.to_string());
                    if verbose {
                        bar.suspend(|| eprintln!("{what}"));
                    }
                }
            }
        })
    }

    fn finish(self) {
        self.bar.finish_and_clear();
    }
}

/// Off a terminal, the optimizer's iterations are summarised at most this often, s.
const PLAIN_EVERY_S: f64 = 10.0;

/// The plain stderr line of an optimizer event when stderr is not a terminal (a batch
/// job's log): every start, trade point and phase, and the iteration line (which the
/// caller throttles). `count` is the number of starts or trade points known so far.
fn plain_progress_line(event: &crate::optimize::progress::Event, count: u64) -> Option<String> {
    use crate::optimize::progress::Event;
    match event {
        Event::Starts { .. } => None,
        Event::Start {
            index,
            offset_orbits,
        } => Some(format!(
            "optimizing: start {} of {count} (burns moved {offset_orbits:+.3} orbit)",
            index + 1
        )),
        Event::TradePoints { count } => Some(format!(
            "trade: {count} target altitudes (more if the reserve is crossed)"
        )),
        Event::TradePoint {
            index,
            target_alt_km,
        } => Some(format!(
            "trade: altitude {} of {}, {target_alt_km:.2} km",
            index + 1,
            count.max(*index as u64 + 1)
        )),
        Event::Iteration {
            pass,
            record,
            fuel_unit_kg,
        } => Some(crate::optimize::progress::iteration_line(
            *pass,
            record,
            *fuel_unit_kg,
        )),
        Event::Phase(what) => Some(what.to_string()),
    }
}

use crate::commands::report_stem;

/// The self-contained review report of a run (`<command>-report.md` and
/// `<command>-report.html` in `out`, so that commands sharing a folder keep their own):
/// the summary box, the models in use, the command's Markdown summary, the SVG plots
/// this run wrote (embedded in the HTML), the data files used with their SHA-256, and
/// the problem file echoed.
struct RunReport<'a> {
    command: &'static str,
    title: String,
    intro: String,
    summary: summary::Summary,
    problem: Option<&'a crate::schema::problem::Problem>,
}

impl<'a> RunReport<'a> {
    fn of(
        problem: &'a crate::schema::problem::Problem,
        command: &'static str,
        summary: &summary::Summary,
    ) -> Self {
        let name = problem.name.clone().unwrap_or_else(|| "problem".into());
        Self {
            command,
            title: format!("apsis {command}: {name}"),
            intro: format!(
                "apsis {} {command} on {}.",
                env!("CARGO_PKG_VERSION"),
                code_span(&problem.source_path.display().to_string()),
            ),
            summary: summary.clone(),
            problem: Some(problem),
        }
    }

    fn write(
        &self,
        markdown: &str,
        out: &std::path::Path,
        before: &PlotSnapshot,
    ) -> crate::Result<()> {
        use crate::report::document::{describe_data_file, Report};
        let mut r = Report::new(&self.title);
        r.summary(&self.summary);
        r.paragraph(&format!(
            "{} Files in {}.",
            self.intro,
            code_span(&out.display().to_string())
        ));
        if let Some(problem) = self.problem {
            r.heading(2, "Models");
            r.list(&crate::scenario::models_in_use(problem));
        }
        r.markdown_section(markdown);
        let plots = before.written_since(out);
        if !plots.is_empty() {
            r.heading(2, "Plots");
        }
        for p in &plots {
            if let Ok(svg) = std::fs::read_to_string(p) {
                let file = p
                    .file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default();
                r.image(&file, &file, &svg);
            }
        }
        if let Some(problem) = self.problem {
            r.markdown_section(&crate::data::usage::section_markdown());
            let files: Vec<_> = crate::scenario::data_files_in_use(problem)
                .iter()
                .filter_map(|p| describe_data_file(p).ok())
                .collect();
            r.data_files(&files);
            let text = std::fs::read_to_string(&problem.source_path).unwrap_or_default();
            r.inputs_echoed(&problem.source_path.display().to_string(), &text);
        }
        r.write(out, &report_stem(self.command))
    }
}

use crate::report::document::code_span;

/// The SVG plots in a folder before a run, so that the run's report embeds the plots
/// this run wrote and not those of another command sharing the folder. Atomic writes
/// replace a file by a new one, so a plot the run rewrote has a new inode (Unix) or a
/// new modification time.
struct PlotSnapshot(std::collections::BTreeMap<PathBuf, (Option<std::time::SystemTime>, u64)>);

impl PlotSnapshot {
    fn of(out: &std::path::Path) -> Self {
        Self(svg_stamps(out))
    }

    /// The SVG files in `out` new or rewritten since the snapshot, in name order.
    fn written_since(&self, out: &std::path::Path) -> Vec<PathBuf> {
        svg_stamps(out)
            .into_iter()
            .filter(|(p, stamp)| self.0.get(p) != Some(stamp))
            .map(|(p, _)| p)
            .collect()
    }
}

/// Modification time and inode (0 off Unix) of every SVG file in `out`.
fn svg_stamps(
    out: &std::path::Path,
) -> std::collections::BTreeMap<PathBuf, (Option<std::time::SystemTime>, u64)> {
    let Ok(dir) = std::fs::read_dir(out) else {
        return Default::default();
    };
    dir.filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().map(|x| x == "svg").unwrap_or(false))
        .filter_map(|p| {
            let m = std::fs::metadata(&p).ok()?;
            #[cfg(unix)]
            let ino = std::os::unix::fs::MetadataExt::ino(&m);
            #[cfg(not(unix))]
            let ino = 0;
            Some((p, (m.modified().ok(), ino)))
        })
        .collect()
}

/// The document `--format json` prints for a command's report: the report with the
/// run's data-usage section. The Python package returns the same document.
pub fn report_json<T: serde::Serialize>(report: &T) -> crate::Result<serde_json::Value> {
    serde_json::to_value(report)
        .map(crate::data::usage::with_json)
        .map_err(|e| crate::ApsisError::Numerical(format!("JSON output: {e}")))
}

/// [`report_json`] of `apsis propagate` (whose report spells its final state `final`).
pub fn propagate_json(
    report: &crate::commands::propagate::PropagateReport,
) -> crate::Result<serde_json::Value> {
    report_json(&crate::commands::propagate::FinalKey(report))
}

/// `apsis optimize` without `--trade`: the optimization, then, for a chance-constrained
/// reserve, its campaign Monte Carlo verification (`commands::robust`), as the command
/// line and the Python package run it.
pub fn optimize_verified(
    problem: &crate::schema::problem::Problem,
    out: &std::path::Path,
    observer: crate::optimize::progress::Observer,
    quiet: bool,
    verification_trials: Option<u64>,
) -> crate::Result<crate::optimize::OptimizeReport> {
    let mut report = crate::optimize::run_optimize_observed(problem, out, observer)?;
    crate::commands::robust::verify(problem, &mut report, out, quiet, verification_trials)?;
    Ok(report)
}

/// Print a report in the chosen format: JSON, the Markdown summary, the command's
/// main table as CSV, or (text) the summary laid out for a terminal.
fn emit<T: serde::Serialize>(
    common: &Common,
    report: &T,
    markdown: &str,
    csv: &str,
    out: &std::path::Path,
) -> crate::Result<()> {
    match common.format {
        Format::Json => print_out(&format!(
            "{}\n",
            serde_json::to_string_pretty(&report_json(report)?)
                .map_err(|e| crate::ApsisError::Numerical(format!("JSON output: {e}")))?
        )),
        Format::Markdown => print_out(&format!(
            "{}\n",
            crate::data::usage::with_markdown(markdown)
        )),
        Format::Csv => print_out(csv),
        Format::Text => {
            if !common.quiet {
                print_out(&format!(
                    "{}\nWrote {}\n",
                    crate::report::document::text_from_markdown(
                        &crate::data::usage::with_markdown(markdown)
                    ),
                    out.display()
                ));
            }
        }
    }
    Ok(())
}

/// Write to stdout. A closed pipe (`apsis ... | head`) only means the reader has seen
/// enough: the results are already written, so it is not an error.
fn print_out(text: &str) {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes()).and_then(|_| out.flush());
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimize::progress::Event;

    /// Issue 28 item 12: off a terminal (a batch job), the trade's progress is plain
    /// lines: which altitude of how many, and the phases; `Starts` alone says nothing.
    #[test]
    fn plain_progress_lines_name_the_point_and_the_count() {
        assert_eq!(
            plain_progress_line(&Event::TradePoints { count: 8 }, 0).as_deref(),
            Some("trade: 8 target altitudes (more if the reserve is crossed)")
        );
        let point = Event::TradePoint {
            index: 2,
            target_alt_km: 550.0,
        };
        assert_eq!(
            plain_progress_line(&point, 8).as_deref(),
            Some("trade: altitude 3 of 8, 550.00 km")
        );
        // A point past the announced count (the bisection near the reserve) counts itself.
        let extra = Event::TradePoint {
            index: 9,
            target_alt_km: 564.2,
        };
        assert_eq!(
            plain_progress_line(&extra, 8).as_deref(),
            Some("trade: altitude 10 of 10, 564.20 km")
        );
        let start = Event::Start {
            index: 0,
            offset_orbits: 0.25,
        };
        assert_eq!(
            plain_progress_line(&start, 3).as_deref(),
            Some("optimizing: start 1 of 3 (burns moved +0.250 orbit)")
        );
        assert_eq!(plain_progress_line(&Event::Starts { count: 3 }, 0), None);
        assert_eq!(
            plain_progress_line(&Event::Phase("verifying".into()), 0).as_deref(),
            Some("verifying")
        );
    }
}
