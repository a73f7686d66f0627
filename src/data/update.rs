//! `apsis data update`: bring the EOP and space-weather files up to date.
//!
//! For each file ([`DataKind`]): fetch it (HTTPS from its public source, from a
//! mirror URL, or from a folder of files brought by hand), write it next to its
//! destination under a temporary name, parse it with the reader a run uses, check
//! that it covers `today`, then keep the current copy as `<name>.old` and rename the
//! new one into place (a rename within one folder is atomic: a run sees the old file
//! or the new one, never half of one). A file that fails any check is deleted and the
//! current one is left untouched.

use std::path::{Path, PathBuf};

use crate::data::store::{iso_date, DataKind};
use crate::dynamics::spaceweather::CssiSpaceWeather;
use crate::frames::eop::EopTable;
use crate::{ApsisError, Result};

/// Where `apsis data update` takes the files from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum UpdateSource {
    /// The public HTTPS sources ([`DataKind::url`]).
    Public,
    /// `<base>/<file name>` for each file (a mirror; the tests' local server).
    Mirror(String),
    /// Files brought by hand: `<dir>/<file name>`.
    Folder(PathBuf),
}

/// What happened to one file.
#[derive(Debug, Clone, serde::Serialize)]
pub struct UpdatedFile {
    /// The file's standard name.
    pub name: String,
    /// Where it was taken from.
    pub from: String,
    /// Where it now is.
    pub path: String,
    /// The previous copy, kept (None when there was none).
    pub previous: Option<String>,
    /// Last day the new file covers.
    pub last_day: String,
}

/// Largest download accepted, bytes (the full files are 3-4 MB).
const MAX_DOWNLOAD_BYTES: u64 = 64 * 1024 * 1024;

/// Update every [`DataKind`] in `dir` (created if missing) from `source`; `today_mjd_utc`
/// is the day the files must cover. Stops at the first failure, which leaves that
/// file and every later one as they were.
pub fn update(dir: &Path, source: &UpdateSource, today_mjd_utc: f64) -> Result<Vec<UpdatedFile>> {
    std::fs::create_dir_all(dir).map_err(|e| ApsisError::io(dir, e))?;
    DataKind::ALL
        .iter()
        .map(|&kind| update_one(dir, kind, source, today_mjd_utc))
        .collect()
}

fn update_one(
    dir: &Path,
    kind: DataKind,
    source: &UpdateSource,
    today_mjd_utc: f64,
) -> Result<UpdatedFile> {
    let (from, bytes) = fetch(kind, source)?;
    let dest = dir.join(kind.file_name());
    // The temporary name keeps the standard name first: the readers tell finals2000A
    // from finals by it.
    let temp = dir.join(format!("{}.download", kind.file_name()));
    std::fs::write(&temp, &bytes).map_err(|e| ApsisError::io(&temp, e))?;
    let checked = verify(kind, &temp, &from, today_mjd_utc);
    let last_day = match checked {
        Ok(last) => last,
        Err(e) => {
            let _ = std::fs::remove_file(&temp);
            return Err(e);
        }
    };
    let previous = if dest.is_file() {
        let old = dir.join(format!("{}.old", kind.file_name()));
        std::fs::copy(&dest, &old).map_err(|e| ApsisError::io(&old, e))?;
        Some(old.display().to_string())
    } else {
        None
    };
    std::fs::rename(&temp, &dest).map_err(|e| ApsisError::io(&dest, e))?;
    Ok(UpdatedFile {
        name: kind.file_name().into(),
        from,
        path: dest.display().to_string(),
        previous,
        last_day: iso_date(last_day),
    })
}

/// Parse with the run's reader and require coverage of `today`; the last day covered.
fn verify(kind: DataKind, path: &Path, from: &str, today_mjd_utc: f64) -> Result<f64> {
    let refused = |why: String| {
        ApsisError::invalid(
            from,
            kind.file_name(),
            "download",
            format!("refused, the current file is kept: {why}"),
        )
    };
    let last = match kind {
        DataKind::EopFinals => {
            EopTable::from_file(path)
                .map_err(|e| refused(e.to_string()))?
                .coverage_utc_mjd()
                .1
        }
        DataKind::SpaceWeather => {
            CssiSpaceWeather::from_file(path)
                .map_err(|e| refused(e.to_string()))?
                .last_day()
                .mjd_utc as f64
        }
    };
    if last < today_mjd_utc.floor() {
        return Err(refused(format!(
            "it ends {}, before today {}",
            iso_date(last),
            iso_date(today_mjd_utc)
        )));
    }
    Ok(last)
}

fn fetch(kind: DataKind, source: &UpdateSource) -> Result<(String, Vec<u8>)> {
    let url = match source {
        UpdateSource::Folder(dir) => {
            let p = dir.join(kind.file_name());
            let bytes = std::fs::read(&p).map_err(|e| ApsisError::io(&p, e))?;
            return Ok((p.display().to_string(), bytes));
        }
        UpdateSource::Public => kind.url().to_string(),
        UpdateSource::Mirror(base) => {
            format!("{}/{}", base.trim_end_matches('/'), kind.file_name())
        }
    };
    download(kind, &url).map(|bytes| (url, bytes))
}

/// Fetch `url` with the system's `curl`: HTTPS needs a TLS stack, and linking one into
/// apsis would add a minute to every fresh build for a command most runs never use
/// (issue 13 item 1). curl writes the body to its standard output, then a newline and
/// the HTTP status (`--write-out`), so the status is the text after the last newline.
fn download(kind: DataKind, url: &str) -> Result<Vec<u8>> {
    // Not reaching the server is not bad input: its own error (exit 4).
    let refuse = |why: String| ApsisError::Network {
        url: url.to_string(),
        reason: format!("{} not updated: {why}", kind.file_name()),
    };
    const BY_HAND: &str = "the files by hand and run `apsis data update --from DIR`. Nothing \
                           was changed";
    let output = std::process::Command::new("curl")
        .args(["--silent", "--show-error", "--location"])
        .args(["--connect-timeout", "20", "--max-time", "300"])
        .args(["--max-filesize", &MAX_DOWNLOAD_BYTES.to_string()])
        .args(["--user-agent", concat!("apsis/", env!("CARGO_PKG_VERSION"))])
        .args(["--output", "-", "--write-out", "\n%{http_code}", url])
        .output()
        .map_err(|e| {
            refuse(format!(
                "cannot run `curl`, which apsis downloads with ({e}): install it (Debian: \
                 `apt-get install curl`), or bring {BY_HAND}"
            ))
        })?;
    if !output.status.success() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        return Err(refuse(format!(
            "cannot reach the server ({}); offline? Bring {BY_HAND}",
            stderr.trim()
        )));
    }
    let mut body = output.stdout;
    let split = body.iter().rposition(|&b| b == b'\n').unwrap_or(0);
    let status = String::from_utf8_lossy(&body[split..]).trim().to_string();
    body.truncate(split);
    if status != "200" {
        return Err(refuse(format!(
            "the server answered with HTTP status {status}; bring {BY_HAND}"
        )));
    }
    Ok(body)
}
