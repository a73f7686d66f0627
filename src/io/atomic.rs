//! Atomic file output: write to a temporary file in the same folder, then rename,
//! so an interrupted run never leaves a half-written result behind.

use std::io::Write;
use std::path::Path;

use crate::{ApsisError, Result};

/// Write `contents` to `path` atomically, creating parent folders.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| ApsisError::io(dir, e))?;
        }
    }
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = path.with_file_name(format!(".{file_name}.{}.tmp", std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(ApsisError::io(path, e));
    }
    Ok(())
}

/// Write a string atomically.
///
/// A CCSDS message (OEM, OPM, OCM) whose only change from the file already at `path`
/// is its `CREATION_DATE` line is left as it was: the product is the same, so its
/// creation date stays, and re-running a command on the same inputs leaves its
/// results byte for byte unchanged (issue 13).
pub fn write_atomic_str(path: &Path, contents: &str) -> Result<()> {
    if let Ok(old) = std::fs::read_to_string(path) {
        if same_but_creation_date(&old, contents) {
            return Ok(());
        }
    }
    write_atomic(path, contents.as_bytes())
}

/// Whether two texts differ at most in their `CREATION_DATE` lines (and have one).
fn same_but_creation_date(old: &str, new: &str) -> bool {
    let is_date = |l: &str| l.trim_start().starts_with("CREATION_DATE");
    if !new.lines().any(is_date) {
        return false;
    }
    let (mut a, mut b) = (old.lines(), new.lines());
    loop {
        match (a.next(), b.next()) {
            (None, None) => return true,
            (Some(x), Some(y)) if x == y || (is_date(x) && is_date(y)) => {}
            _ => return false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_message_that_changed_only_its_creation_date_is_kept() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.oem");
        let v1 = "CCSDS_OEM_VERS = 2.0\nCREATION_DATE = 2026-01-01T00:00:00\nX = 1\n";
        let v2 = "CCSDS_OEM_VERS = 2.0\nCREATION_DATE = 2026-02-02T00:00:00\nX = 1\n";
        let v3 = "CCSDS_OEM_VERS = 2.0\nCREATION_DATE = 2026-03-03T00:00:00\nX = 2\n";
        write_atomic_str(&p, v1).unwrap();
        write_atomic_str(&p, v2).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), v1);
        write_atomic_str(&p, v3).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), v3);
        // A file without a creation date is always rewritten.
        let q = dir.path().join("b.txt");
        write_atomic_str(&q, "a\n").unwrap();
        write_atomic_str(&q, "b\n").unwrap();
        assert_eq!(std::fs::read_to_string(&q).unwrap(), "b\n");
    }
}
