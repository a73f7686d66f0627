//! Command-line interface: raw arguments (clap derive) become the plain options of a
//! runner in [`crate::commands`] (one per subcommand, [`run`] dispatches), and errors
//! map to documented exit codes.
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

use crate::commands::{self, Outcome};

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

impl Common {
    /// The runners' plain copy of these options.
    fn options(&self) -> commands::Common {
        commands::Common {
            output: self.output.clone(),
            format: match self.format {
                Format::Text => commands::Format::Text,
                Format::Json => commands::Format::Json,
                Format::Markdown => commands::Format::Markdown,
                Format::Csv => commands::Format::Csv,
            },
            quiet: self.quiet,
            verbose: self.verbose,
            force: self.force,
        }
    }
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

/// Parse `--shard K/N` while the command line is read, so a bad value is refused
/// before any work (clap reports it with exit code 2).
fn parse_shard(text: &str) -> std::result::Result<crate::mc::Shard, String> {
    text.parse::<crate::mc::Shard>().map_err(|e| e.reason())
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
    pub fn common(&self) -> commands::Common {
        match self {
            Command::Propagate { common, .. }
            | Command::Check { common, .. }
            | Command::Target { common, .. }
            | Command::Evaluate { common, .. }
            | Command::Eol { common, .. }
            | Command::Optimize { common, .. }
            | Command::Montecarlo { common, .. }
            | Command::MontecarloMerge { common, .. } => common.options(),
            Command::Init { quiet, .. } => commands::Common {
                quiet: *quiet,
                ..commands::Common::default()
            },
            Command::Data { options, .. } => commands::Common {
                quiet: options.quiet,
                format: match options.format {
                    DataFormat::Text => commands::Format::Text,
                    DataFormat::Json => commands::Format::Json,
                },
                ..commands::Common::default()
            },
        }
    }
}

/// Run a parsed command line: each subcommand is its runner in [`crate::commands`].
pub fn run(cli: Cli) -> crate::Result<Outcome> {
    let common = &cli.command.common();
    match &cli.command {
        Command::Check { file, .. } => commands::check::run(common, file),
        Command::Propagate { file, frame, .. } => commands::propagate::run(common, file, *frame),
        Command::Target { file, frame, .. } => commands::target::run(common, file, *frame),
        Command::Evaluate { file, export, .. } => {
            commands::evaluate::run(common, file, &formats(export))
        }
        Command::Eol { file, .. } => commands::eol::run(common, file),
        Command::Optimize {
            file,
            trade,
            calibration_trade,
            verification_trials,
            export,
            ..
        } => {
            let study = if *calibration_trade {
                commands::optimize::Study::CalibrationTrade
            } else if *trade {
                commands::optimize::Study::Trade
            } else {
                commands::optimize::Study::Optimum {
                    export: formats(export),
                }
            };
            commands::optimize::run(common, file, *verification_trials, &study)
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
            let options = commands::montecarlo::Options {
                trials: *trials,
                seed: *seed,
                shard: *shard,
                campaign: *campaign,
                plan: plan.clone(),
                compare: *compare,
            };
            commands::montecarlo::run(common, file, &options)
        }
        Command::MontecarloMerge { files, problem, .. } => {
            commands::montecarlo_merge::run(common, files, problem.as_deref())
        }
        Command::Data { action, .. } => {
            let action = match action {
                DataAction::Status => commands::data::Action::Status,
                DataAction::Update { dir, from, mirror } => commands::data::Action::Update {
                    dir: dir.clone(),
                    from: from.clone(),
                    mirror: mirror.clone(),
                },
            };
            commands::data::run(common, &action)
        }
        Command::Init {
            file,
            template,
            force,
            ..
        } => commands::init::run(
            common,
            file,
            &template.text_for(file),
            template.command(),
            *force,
        ),
    }
}
