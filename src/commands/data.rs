//! `apsis data`: the Earth orientation and space-weather files a run uses
//! ([`crate::data::store`]), and updating them ([`crate::data::update`]).

use std::path::PathBuf;

use super::{Common, Format, Outcome};
use crate::data::{store, update};

/// What `apsis data` was asked to do.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Action {
    /// `apsis data status`.
    Status,
    /// `apsis data update [--dir D] [--from F | --mirror URL]`.
    Update {
        /// `--dir`.
        dir: Option<PathBuf>,
        /// `--from`.
        from: Option<PathBuf>,
        /// `--mirror`.
        mirror: Option<String>,
    },
}

/// `apsis data status` and `apsis data update`.
pub fn run(common: &Common, action: &Action) -> crate::Result<Outcome> {
    let today = crate::time::utc_mjd(
        hifitime::Epoch::now()
            .map_err(|e| crate::ApsisError::Numerical(format!("system clock: {e}")))?,
    );
    match action {
        Action::Status => status(common, today)?,
        Action::Update { dir, from, mirror } => update_files(common, today, dir, from, mirror)?,
    }
    Ok(Outcome::Success)
}

/// `apsis data status`: a file a run would fail to read is bad input (exit 2).
fn status(common: &Common, today: f64) -> crate::Result<()> {
    let files = store::status(today);
    match common.format {
        Format::Json => println!(
            "{}",
            serde_json::to_string_pretty(&files)
                .map_err(|e| crate::ApsisError::Numerical(format!("JSON output: {e}")))?
        ),
        _ => print!("{}", store::status_text(&files)),
    }
    // A file a run would fail to read is bad input: say so in the exit code
    // too (issue 28 item 7; it exited 0).
    if let Some(f) = files.iter().find(|f| f.error.is_some()) {
        return Err(crate::ApsisError::invalid(
            "apsis data status",
            &f.what,
            &f.path,
            f.error.clone().unwrap_or_default(),
        ));
    }
    Ok(())
}

/// `apsis data update`.
fn update_files(
    common: &Common,
    today: f64,
    dir: &Option<PathBuf>,
    from: &Option<PathBuf>,
    mirror: &Option<String>,
) -> crate::Result<()> {
    let dir = dir.clone().or_else(store::user_data_dir).ok_or_else(|| {
        crate::ApsisError::invalid(
            "command line",
            "--dir",
            "missing",
            format!(
                "give --dir DIR or set {} (the folder runs read updated files from)",
                crate::files::paths::ENV_DATA_DIR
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
                    crate::files::paths::ENV_DATA_DIR,
                    dir.display()
                );
            }
        }
    }
    Ok(())
}
