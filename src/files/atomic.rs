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
    if let Some(dir) = path.parent() {
        remove_stale_temporaries(dir, &file_name);
    }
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

/// Remove the temporaries `.{file_name}.{pid}.tmp` that a killed run left in `dir`
/// (SIGKILL skips every clean-up: issue 28 item 7). One is stale when its process is
/// gone: on Linux `/proc/{pid}` is absent; elsewhere, when it is over an hour old
/// (no write of a result takes that long). A temporary of a live run is left alone.
fn remove_stale_temporaries(dir: &Path, file_name: &str) {
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let prefix = format!(".{file_name}.");
    let proc_fs = Path::new("/proc/self").exists();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = name
            .strip_prefix(&prefix)
            .and_then(|r| r.strip_suffix(".tmp"))
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        if pid == std::process::id() {
            continue;
        }
        let stale = if proc_fs {
            !Path::new(&format!("/proc/{pid}")).exists()
        } else {
            entry
                .metadata()
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|age| age.as_secs() > 3600)
        };
        if stale {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Check, before any work, that results can be written under `dir`: the folder, or
/// the nearest ancestor that exists, takes a probe file (created and removed at
/// once), so a read-only or misnamed output folder is found before the computation
/// rather than after it (issue 28 item 7). Nothing is left behind.
pub fn check_writable(dir: &Path) -> Result<()> {
    let mut at = dir;
    while !at.exists() {
        match at.parent() {
            Some(p) if !p.as_os_str().is_empty() => at = p,
            _ => {
                at = Path::new(".");
                break;
            }
        }
    }
    if !at.is_dir() {
        return Err(ApsisError::io(
            dir,
            std::io::Error::other(format!(
                "cannot hold the output folder: {} is not a folder",
                at.display()
            )),
        ));
    }
    let probe = at.join(format!(".apsis-write-probe.{}", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(ApsisError::io(
            dir,
            std::io::Error::new(
                e.kind(),
                format!("output folder not writable ({} refuses a file: {e}); give another with --output", at.display()),
            ),
        )),
    }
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

    /// A temporary a killed run left beside the results is removed by the next write
    /// into that folder; a live run's is kept (issue 28 item 7).
    #[test]
    fn a_killed_runs_temporary_is_cleaned_up() {
        let dir = tempfile::tempdir().unwrap();
        // PIDs above the kernel's pid_max (at most 2^22) never run.
        let stale = dir.path().join(".campaign.json.4999999.tmp");
        std::fs::write(&stale, "half").unwrap();
        // The parent of this test process is alive: its temporary stays.
        let parent = std::os::unix::process::parent_id();
        let live = dir.path().join(format!(".campaign.json.{parent}.tmp"));
        std::fs::write(&live, "in progress").unwrap();
        write_atomic_str(&dir.path().join("campaign.json"), "{}").unwrap();
        assert!(!stale.exists(), "the stale temporary is still there");
        assert!(live.exists(), "a live run's temporary was removed");
        assert_eq!(
            std::fs::read_to_string(dir.path().join("campaign.json")).unwrap(),
            "{}"
        );
    }

    #[test]
    fn an_output_folder_under_a_file_is_refused_and_nothing_is_left() {
        let dir = tempfile::tempdir().unwrap();
        assert!(check_writable(&dir.path().join("new/deeper")).is_ok());
        let file = dir.path().join("plain");
        std::fs::write(&file, "x").unwrap();
        assert!(check_writable(&file.join("out")).is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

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
