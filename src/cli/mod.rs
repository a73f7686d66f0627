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
    #[command(after_help = "Example:\n  apsis propagate problems/fermi-2022-appendix-a.toml --format json")]
    Propagate {
        /// Problem file (TOML).
        file: PathBuf,
    },
}
