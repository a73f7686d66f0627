//! Subcommand runners: each takes a validated problem and an output folder, runs the
//! library, writes its files atomically and returns a serialisable report. The CLI
//! (`crate::cli`) only parses arguments and prints.

pub mod propagate;
