//! The subcommands, one thin file each: `apsis <name>` is `commands::<name>::run`
//! (`montecarlo-merge` is [`montecarlo_merge`]). A runner takes the run options
//! ([`Common`], plain data the command line fills in) and the command's own
//! arguments, loads the problem, calls the library, has the report floor render the
//! result, writes the files atomically and prints the requested document. The
//! command line (`crate::cli`) only parses arguments and maps the [`Outcome`] or the
//! error to the exit code; nothing here parses anything physical.
//!
//! Shared by the runners: [`output`] (the output folder, the review report, printing,
//! the run log), [`progress`] (stderr bars and spinners), [`identity`] (which problem
//! an output folder holds) and [`summary`] (the review report's summary box).

use std::path::PathBuf;

pub mod campaign_mc;
pub mod check;
pub mod data;
pub mod eol;
pub mod evaluate;
pub mod export;
pub mod identity;
pub mod init;
pub mod montecarlo;
pub mod montecarlo_merge;
pub mod optimize;
pub mod output;
pub mod progress;
pub mod propagate;
pub mod robust;
pub mod summary;
pub mod target;

/// What a finished command tells the shell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Everything requested was met.
    Success,
    /// The run completed but a goal or constraint was not met.
    GoalNotMet,
}

/// Format of the document printed on stdout (`--format`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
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

/// The run options of a command, as the command line gave them.
#[derive(Debug, Clone, Default)]
pub struct Common {
    /// Output folder (default `results/<problem name>/`).
    pub output: Option<PathBuf>,
    /// Format of what is printed on stdout.
    pub format: Format,
    /// Print nothing but errors (and the requested document).
    pub quiet: bool,
    /// Print more detail (the optimizer's iteration log and its table).
    pub verbose: bool,
    /// Write into an output folder that holds the results of another problem file.
    pub force: bool,
}

/// The file stem of a command's review report: `evaluate-report`, `optimize-trade-report`.
pub fn report_stem(command: &str) -> String {
    format!("{}-report", command.replace(" --", "-").replace(' ', "-"))
}

/// The document `--format json` prints for a command's report: the report with the
/// run's data-usage section. The Python package returns the same document.
pub fn report_json<T: serde::Serialize>(report: &T) -> crate::Result<serde_json::Value> {
    serde_json::to_value(report)
        .map(crate::data::usage::with_json)
        .map_err(|e| crate::ApsisError::Numerical(format!("JSON output: {e}")))
}
