//! Command-line interface: raw arguments (clap derive) become validated settings,
//! the library does the work, and errors map to documented exit codes.
//!
//! Exit codes:
//! - `0`: success; every requested goal and constraint met.
//! - `1`: the run completed but a goal or constraint was not met (targeter did not
//!   converge, reserve breached, infeasible request); the report says which.
//! - `2`: bad input: the command line, a problem file or a data file was rejected.
//! - `3`: a numerical or internal failure (integration failed, solver failure).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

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

/// Options shared by all subcommands.
#[derive(Debug, Clone, Args)]
pub struct Common {
    /// Output folder (default `results/<problem name>/`).
    #[arg(long, short = 'o', global = true)]
    pub output: Option<PathBuf>,
    /// Format of what is printed on stdout.
    #[arg(long, value_enum, default_value_t = Format::Text, global = true)]
    pub format: Format,
    /// Print nothing but errors (and the requested document).
    #[arg(long, short = 'q', global = true)]
    pub quiet: bool,
    /// Print more detail (iteration logs, data files used).
    #[arg(long, short = 'v', global = true)]
    pub verbose: bool,
}

/// apsis: design fuel-optimal orbit-raise campaigns and prove them with
/// high-fidelity simulation.
#[derive(Debug, Parser)]
#[command(name = "apsis", version, about, long_about = None,
    after_help = "Exit codes: 0 success; 1 goal or constraint not met; 2 bad input; 3 numerical failure.")]
pub struct Cli {
    #[command(flatten)]
    pub common: Common,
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
    },
    /// Design one finite burn with the differential corrector (paper section 2.4) and
    /// write the thrust history file, predicted ephemeris and burn summary.
    #[command(
        after_help = "Example:\n  apsis target problems/fermi-2022-appendix-a-burn.toml --format json"
    )]
    Target {
        /// Problem file (TOML) with `[propulsion]` and `[target]` tables.
        file: PathBuf,
    },
    /// Run a whole multi-burn campaign in high fidelity (each burn designed by the
    /// targeter as the tank empties), check the altitude band and the end-of-life reserve.
    #[command(
        after_help = "Example:\n  apsis evaluate problems/fermi-2022-table2.toml --format json"
    )]
    Evaluate {
        /// Campaign problem file (TOML).
        file: PathBuf,
    },
    /// End-of-life controlled-reentry budget from the problem's orbit and fuel.
    #[command(after_help = "Example:\n  apsis eol problems/fermi-2022-table2.toml --format json")]
    Eol {
        /// Problem file (TOML) with `[propulsion]` and optionally `[eol]`.
        file: PathBuf,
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
        /// the highest circular altitude that keeps the reserve.
        #[arg(long)]
        trade: bool,
    },
    /// Monte Carlo of the single burn (paper section 3): perturb the state and Cd/Cr at
    /// the data cut-off, retarget, apply execution errors, propagate with stochastic
    /// accelerations. `--campaign` runs the whole campaign under execution errors instead.
    #[command(
        after_help = "Examples:\n  apsis montecarlo problems/fermi-2022-appendix-a-mc.toml --trials 200 --seed 7\n  apsis montecarlo problems/fermi-2022-appendix-a-mc.toml --shard 1/4 -o shard1\n  apsis montecarlo problems/fermi-2022-table2.toml --campaign --trials 50"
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
        #[arg(long)]
        shard: Option<String>,
        /// Campaign Monte Carlo (execution errors and thrust-scale uncertainty on every
        /// burn, later burns retargeted from the dispersed state).
        #[arg(long)]
        campaign: bool,
    },
    /// Merge the per-trial CSV files of `montecarlo --shard` runs into one study.
    #[command(
        name = "montecarlo-merge",
        after_help = "Example:\n  apsis montecarlo-merge shard1/trials-shard-1-of-2.csv shard2/trials-shard-2-of-2.csv -o merged"
    )]
    MontecarloMerge {
        /// Shard CSV files.
        files: Vec<PathBuf>,
    },
    /// Write a commented template problem file to start from.
    #[command(
        after_help = "Examples:\n  apsis init my-fermi.toml\n  apsis init my-campaign.toml --template table2"
    )]
    Init {
        /// Where to write the template (refuses to overwrite unless --force).
        file: PathBuf,
        /// Which bundled problem to start from.
        #[arg(long, value_enum, default_value_t = Template::AppendixA)]
        template: Template,
        /// Overwrite an existing file.
        #[arg(long)]
        force: bool,
    },
    /// Earth orientation and space-weather files: what is used, and updating them.
    #[command(
        after_help = "Examples:\n  apsis data status\n  APSIS_DATA_DIR=~/.local/share/apsis apsis data update\n  apsis data update --dir mydata --from ~/Downloads"
    )]
    Data {
        #[command(subcommand)]
        action: DataAction,
    },
}

/// `apsis data` actions.
#[derive(Debug, Subcommand)]
pub enum DataAction {
    /// The files a run uses by default, their observed, predicted and monthly spans, and age.
    Status,
    /// Fetch finals2000A.all and SW-All.csv, verify them, and replace the copies in the
    /// data folder atomically (the previous copy is kept as `<name>.old`).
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

/// Bundled problem files offered by `apsis init`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Template {
    /// Appendix A state, 1.25-day propagation with the full Table 1 force model.
    AppendixA,
    /// The paper's single burn (Appendix A), for `apsis target`.
    Burn,
    /// The paper's Table 2 five-burn campaign, for `apsis evaluate` and `apsis eol`.
    Table2,
}

impl Template {
    /// The template text (a bundled, commented problem file).
    pub fn text(self) -> &'static str {
        match self {
            Template::AppendixA => include_str!("../../problems/fermi-2022-appendix-a.toml"),
            Template::Burn => include_str!("../../problems/fermi-2022-appendix-a-burn.toml"),
            Template::Table2 => include_str!("../../problems/fermi-2022-table2.toml"),
        }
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

/// Exit code for an error: 2 for bad input, 3 for numerical failures.
pub fn exit_code_for(e: &crate::ApsisError) -> i32 {
    use crate::ApsisError as E;
    match e {
        E::Io { .. } | E::Parse { .. } | E::InvalidInput { .. } | E::OutOfCoverage { .. } => 2,
        E::Reentry { .. } => 1,
        E::Integration { .. } | E::Model { .. } | E::Numerical(_) => 3,
    }
}

/// The output folder of a run: `--output`, else `results/<problem name>/`.
pub fn output_dir(common: &Common, problem: &crate::io::problem::Problem) -> PathBuf {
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

/// Run a parsed command line.
pub fn run(cli: Cli) -> crate::Result<Outcome> {
    use crate::io::problem::Problem;
    let common = &cli.common;
    match &cli.command {
        Command::Propagate { file } => {
            let problem = Problem::from_file(file)?;
            let out = output_dir(common, &problem);
            let report = crate::commands::propagate::run_propagate(&problem, &out)?;
            match common.format {
                Format::Json => {
                    let value = serde_json::from_str(&report.to_json())
                        .map_err(|e| crate::ApsisError::Numerical(format!("JSON output: {e}")))?;
                    println!(
                        "{}",
                        serde_json::to_string_pretty(&crate::data::usage::with_json(value))
                            .map_err(|e| crate::ApsisError::Numerical(format!(
                                "JSON output: {e}"
                            )))?
                    )
                }
                Format::Markdown => println!(
                    "{}",
                    crate::data::usage::with_markdown(&report.to_markdown())
                ),
                Format::Csv => print!(
                    "{}",
                    std::fs::read_to_string(out.join("ephemeris.csv"))
                        .map_err(|e| crate::ApsisError::io(out.join("ephemeris.csv"), e))?
                ),
                Format::Text => {
                    if !common.quiet {
                        println!(
                            "{}",
                            crate::data::usage::with_markdown(&report.to_markdown())
                        );
                        println!("Wrote {}", out.display());
                    }
                }
            }
            Ok(Outcome::Success)
        }
        Command::Target { file } => {
            let problem = Problem::from_file(file)?;
            let out = output_dir(common, &problem);
            let report = crate::target::run_target(&problem, &out)?;
            let md = crate::target::products::render_markdown(&report);
            write_run_report(&problem, "target", &md, &out)?;
            emit(common, &report, &md, &out)?;
            Ok(if report.converged {
                Outcome::Success
            } else {
                Outcome::GoalNotMet
            })
        }
        Command::Evaluate { file } => {
            let problem = Problem::from_file(file)?;
            let out = output_dir(common, &problem);
            let report = crate::campaign::run_evaluate(&problem, &out)?;
            let md = crate::campaign::report::markdown(&report);
            write_campaign_opm(&problem, &report, &out)?;
            write_run_report(&problem, "evaluate", &md, &out)?;
            emit(common, &report, &md, &out)?;
            Ok(if report.feasible() {
                Outcome::Success
            } else {
                Outcome::GoalNotMet
            })
        }
        Command::Eol { file } => {
            let problem = Problem::from_file(file)?;
            let out = output_dir(common, &problem);
            let report = crate::eol::run_eol(&problem, &out)?;
            let md = crate::eol::markdown(&report);
            write_run_report(&problem, "eol", &md, &out)?;
            emit(common, &report, &md, &out)?;
            Ok(if report.reserve_met {
                Outcome::Success
            } else {
                Outcome::GoalNotMet
            })
        }
        Command::Optimize { file, trade } => {
            let problem = Problem::from_file(file)?;
            let out = output_dir(common, &problem);
            if *trade {
                let out = out.join("trade");
                let report = crate::optimize::trade::run_trade(&problem, &out)?;
                let md = crate::optimize::trade::markdown(&report);
                write_run_report(&problem, "optimize --trade", &md, &out)?;
                emit(common, &report, &md, &out)?;
                return Ok(Outcome::Success);
            }
            let report = crate::optimize::run_optimize(&problem, &out)?;
            let md = crate::optimize::output::markdown(&report);
            write_campaign_opm(&problem, &report.evaluation, &out)?;
            write_run_report(&problem, "optimize", &md, &out)?;
            emit(common, &report, &md, &out)?;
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
        } => {
            let problem = Problem::from_file(file)?;
            let out = output_dir(common, &problem);
            let shard = match shard {
                Some(text) => Some(text.parse::<crate::mc::Shard>().map_err(|e| {
                    crate::ApsisError::invalid("command line", "--shard", text, e.to_string())
                })?),
                None => None,
            };
            let overrides = crate::mc::flow::McOverrides {
                trials: *trials,
                seed: *seed,
                shard,
                quiet: common.quiet || common.format == Format::Json,
            };
            if *campaign {
                let out = if common.output.is_some() {
                    out
                } else {
                    out.join("campaign-mc")
                };
                let report =
                    crate::mc::campaign_mc::run_campaign_montecarlo(&problem, &out, &overrides)?;
                let md = std::fs::read_to_string(&report.summary_markdown).unwrap_or_default();
                write_run_report(&problem, "montecarlo --campaign", &md, &out)?;
                emit(common, &report, &md, &out)?;
                return Ok(Outcome::Success);
            }
            let report = crate::mc::flow::run_montecarlo(&problem, &out, &overrides)?;
            let md = crate::mc::report::markdown(&report, &[]);
            write_run_report(&problem, "montecarlo", &md, &out)?;
            emit(common, &report, &md, &out)?;
            Ok(Outcome::Success)
        }
        Command::MontecarloMerge { files } => {
            let out = common
                .output
                .clone()
                .unwrap_or_else(|| PathBuf::from("results/montecarlo-merged"));
            let report = crate::mc::flow::run_montecarlo_merge(files, &out)?;
            let md = crate::mc::report::markdown(&report, &[]);
            emit(common, &report, &md, &out)?;
            Ok(Outcome::Success)
        }
        Command::Data { action } => run_data(common, action),
        Command::Init {
            file,
            template,
            force,
        } => {
            if file.exists() && !force {
                return Err(crate::ApsisError::invalid(
                    file.display().to_string(),
                    "file",
                    "exists",
                    "refusing to overwrite (use --force)",
                ));
            }
            crate::io::atomic::write_atomic_str(file, template.text())?;
            if !common.quiet {
                println!(
                    "Wrote {} (template {:?}); edit it, then run a subcommand on it.",
                    file.display(),
                    template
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
        }
        DataAction::Update { dir, from, mirror } => {
            let dir = dir.clone().or_else(store::user_data_dir).ok_or_else(|| {
                crate::ApsisError::invalid(
                    "command line",
                    "--dir",
                    "missing",
                    format!(
                        "give --dir DIR or set {} (the folder runs read updated files from)",
                        store::ENV_DATA_DIR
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
                            store::ENV_DATA_DIR,
                            dir.display()
                        );
                    }
                }
            }
        }
    }
    Ok(Outcome::Success)
}

/// The self-contained review report of a run (`report.md` and `report.html` in `out`):
/// the command's Markdown summary, every SVG plot the run wrote (embedded in the HTML),
/// the data files used with their SHA-256, and the problem file echoed.
pub fn write_run_report(
    problem: &crate::io::problem::Problem,
    command: &str,
    markdown: &str,
    out: &std::path::Path,
) -> crate::Result<()> {
    use crate::io::report::{describe_data_file, Report};
    let name = problem.name.clone().unwrap_or_else(|| "problem".into());
    let mut r = Report::new(&format!("apsis {command}: {name}"));
    r.paragraph(&format!(
        "apsis {} run on `{}`; files in `{}`.",
        env!("CARGO_PKG_VERSION"),
        problem.source_path.display(),
        out.display()
    ));
    r.markdown_section(markdown);
    let mut svgs: Vec<std::path::PathBuf> = std::fs::read_dir(out)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    svgs.retain(|p| p.extension().map(|x| x == "svg").unwrap_or(false));
    svgs.sort();
    if !svgs.is_empty() {
        r.heading(2, "Plots");
    }
    for p in &svgs {
        if let Ok(svg) = std::fs::read_to_string(p) {
            let file = p
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default();
            r.image(&file, &file, &svg);
        }
    }
    use crate::data::store::DataKind;
    let mut data = vec![
        crate::io::problem::bundled_data(crate::scenario::BUNDLED_GRAVITY),
        crate::io::problem::bundled_data(crate::scenario::BUNDLED_EOP),
        DataKind::EopFinals.default_path(),
    ];
    if problem.force_model.drag.is_some() {
        data.push(DataKind::SpaceWeather.default_path());
    }
    r.markdown_section(&crate::data::usage::section_markdown());
    let files: Vec<_> = data
        .iter()
        .filter_map(|p| describe_data_file(p).ok())
        .collect();
    r.data_files(&files);
    let text = std::fs::read_to_string(&problem.source_path).unwrap_or_default();
    r.inputs_echoed(&problem.source_path.display().to_string(), &text);
    r.write(out, "report")
}

/// The planned burns of a campaign as a CCSDS OPM (initial state plus one maneuver
/// block per burn), `maneuvers.opm` in `out`.
pub fn write_campaign_opm(
    problem: &crate::io::problem::Problem,
    report: &crate::campaign::report::CampaignReport,
    out: &std::path::Path,
) -> crate::Result<std::path::PathBuf> {
    use crate::io::opm::{Opm, OpmManeuver};
    use crate::propulsion::burn::{BurnType, FiniteBurn};
    let initial = crate::scenario::initial_state(problem)?;
    let (object_name, object_id) = problem.spacecraft.object(problem.name.as_deref());
    let mut opm = Opm::from_state(&object_name, &object_id, &initial);
    for b in &report.burns {
        let kind: BurnType = serde_json::from_value(serde_json::Value::String(b.burn_type.clone()))
            .map_err(|e| {
                crate::ApsisError::invalid(
                    "campaign report",
                    "burn type",
                    &b.burn_type,
                    e.to_string(),
                )
            })?;
        let start = crate::time::parse_epoch(&b.start_utc)?;
        let burn = FiniteBurn::new(start, b.duration_s, kind.direction())?;
        opm.maneuvers.push(OpmManeuver::from_finite_burn(
            &burn,
            b.delta_v_ms,
            b.fuel_kg,
        )?);
    }
    let path = out.join("maneuvers.opm");
    opm.write(&path)?;
    Ok(path)
}

/// Print a report in the chosen format (CSV falls back to the Markdown tables).
fn emit<T: serde::Serialize>(
    common: &Common,
    report: &T,
    markdown: &str,
    out: &std::path::Path,
) -> crate::Result<()> {
    match common.format {
        Format::Json => println!(
            "{}",
            serde_json::to_value(report)
                .and_then(|v| serde_json::to_string_pretty(&crate::data::usage::with_json(v)))
                .map_err(|e| crate::ApsisError::Numerical(format!("JSON output: {e}")))?
        ),
        Format::Markdown | Format::Csv => {
            println!("{}", crate::data::usage::with_markdown(markdown))
        }
        Format::Text => {
            if !common.quiet {
                println!("{}", crate::data::usage::with_markdown(markdown));
                println!("Wrote {}", out.display());
            }
        }
    }
    Ok(())
}
