//! Which problem file an output folder holds the results of (issue 28 item 11).
//!
//! The default folder comes from the problem's `name`, so a copied problem file that
//! keeps the name would silently overwrite the results of the original. Every run
//! records its problem file in `problem-identity.json` in the folder (the path as
//! given and the SHA-256 of its contents; no date, so a re-run leaves it unchanged),
//! and a later run into the same folder is refused (exit 2, nothing written) when the
//! folder holds the results of another problem file: another path with other
//! contents. The same file edited, or the same contents under another path (a fresh
//! clone), is the same problem. `--force` writes anyway, with a warning.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::{ApsisError, Result};

/// The record's file name in an output folder.
pub const FILE_NAME: &str = "problem-identity.json";

/// What the folder records.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Identity {
    /// The problem file, as given on the command line.
    pub problem_file: String,
    /// SHA-256 of its contents.
    pub sha256: String,
}

impl Identity {
    /// The identity of the problem file at `path`.
    pub fn of(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| ApsisError::io(path, e))?;
        Ok(Self {
            problem_file: path.display().to_string(),
            sha256: crate::report::document::sha256_hex(&bytes),
        })
    }

    /// The identity recorded in `dir`, if any (an unreadable record counts as none:
    /// the folder predates the record).
    pub fn recorded(dir: &Path) -> Option<Self> {
        let text = std::fs::read_to_string(dir.join(FILE_NAME)).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// Whether `self` (recorded) and `other` (this run) are the same problem file.
    fn same_problem(&self, other: &Self) -> bool {
        if self.sha256 == other.sha256 {
            return true;
        }
        match (
            Path::new(&self.problem_file).canonicalize(),
            Path::new(&other.problem_file).canonicalize(),
        ) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        }
    }

    /// Write the record into `dir` (atomically; unchanged bytes when nothing changed).
    pub fn record(&self, dir: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| ApsisError::Numerical(format!("problem identity: {e}")))?;
        crate::files::atomic::write_atomic_str(&dir.join(FILE_NAME), &format!("{text}\n"))
    }
}

/// Check, before any work, that a run of the problem file `problem` may write into
/// `out`: refused (exit 2) when `out` holds the results of another problem file,
/// unless `force`, which warns on stderr instead.
pub fn claim(out: &Path, problem: &Path, force: bool) -> Result<()> {
    let Some(recorded) = Identity::recorded(out) else {
        return Ok(());
    };
    let this = Identity::of(problem)?;
    if recorded.same_problem(&this) {
        return Ok(());
    }
    if force {
        eprintln!(
            "warning: {} holds the results of `{}`; --force: writing the results of `{}` over them",
            out.display(),
            recorded.problem_file,
            this.problem_file
        );
        return Ok(());
    }
    Err(ApsisError::invalid(
        &this.problem_file,
        "--output",
        out.display(),
        format!(
            "this folder holds the results of another problem file, `{}` (recorded in {FILE_NAME}): \
             give this run its own folder (`--output DIR`, or another `name` in the file), or add \
             --force to overwrite them",
            recorded.problem_file
        ),
    ))
}

/// The problem file recorded beside the first of `files` (shard CSVs) that has one
/// and whose recorded file still exists.
pub fn recorded_problem(files: &[PathBuf]) -> Option<PathBuf> {
    files.iter().find_map(|f| {
        let dir = f
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        Identity::recorded(dir)
            .map(|id| PathBuf::from(id.problem_file))
            .filter(|p| p.is_file())
    })
}
