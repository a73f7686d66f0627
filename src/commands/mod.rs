//! Subcommand runners: each takes a validated problem and an output folder, runs the
//! library, writes its files atomically and returns a serialisable report. The CLI
//! (`crate::cli`) only parses arguments and prints.

pub mod campaign_mc;
pub mod check;
pub mod eol;
pub mod export;
pub mod propagate;
pub mod robust;

/// The file stem of a command's review report: `evaluate-report`, `optimize-trade-report`.
pub fn report_stem(command: &str) -> String {
    format!("{}-report", command.replace(" --", "-").replace(' ', "-"))
}
