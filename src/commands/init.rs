//! `apsis init`: write a commented template problem file to start from.

use std::path::Path;

use super::{Common, Outcome};
use crate::Result;

/// `apsis init FILE`: write `text`, the template of `command` filled in for `file`;
/// an existing file is refused (exit 2) unless `force`.
pub fn run(
    common: &Common,
    file: &Path,
    text: &str,
    command: &str,
    force: bool,
) -> Result<Outcome> {
    if file.exists() && !force {
        return Err(crate::ApsisError::invalid(
            "apsis init",
            "FILE",
            file.display(),
            "already exists, and apsis init does not overwrite a file: choose another name, or add --force",
        ));
    }
    crate::files::atomic::write_atomic_str(file, text)?;
    if !common.quiet {
        println!(
            "Wrote {file} (template `{t}`). Edit it, then run: apsis {t} {file}",
            file = file.display(),
            t = command
        );
    }
    Ok(Outcome::Success)
}
