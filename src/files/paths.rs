//! Where the files a problem names are found (no dependencies: foundation floor of
//! [`crate::layers`], so the data store and the problem schema can both use it).
//!
//! The default data files (`data/` in the source tree: EGM96 70x70, the EOP and space
//! weather extracts) are **embedded in the binary** ([`EMBEDDED`], `include_bytes!`,
//! 1.9 MB), so an installed `apsis` runs from any folder with the source tree gone.
//! A default file is named by its bundled path `data/<relative>` ([`bundled_data`]) and
//! read through [`read_text`], which serves those names from the embedded copy; the
//! folder named by `APSIS_DATA_DIR` overrides any of them (a file at
//! `$APSIS_DATA_DIR/<relative>`, or, for the two files `apsis data update` keeps, at
//! `$APSIS_DATA_DIR/<standard name>`: [`crate::data::store`]). `apsis data install`
//! writes the embedded files out to a folder.

use std::path::{Path, PathBuf};

/// The embedded default data files: (path relative to `data/`, contents).
pub const EMBEDDED: &[(&str, &[u8])] = &[
    (
        "gravity/EGM96_70.gfc",
        include_bytes!("../../data/gravity/EGM96_70.gfc"),
    ),
    (
        "eop/eopc04_20.2019-12-01_to_end.txt",
        include_bytes!("../../data/eop/eopc04_20.2019-12-01_to_end.txt"),
    ),
    (
        "eop/finals2000A.2019-12-01_to_end.all",
        include_bytes!("../../data/eop/finals2000A.2019-12-01_to_end.all"),
    ),
    (
        "space_weather/SW-All.2019-12-01_to_end.csv",
        include_bytes!("../../data/space_weather/SW-All.2019-12-01_to_end.csv"),
    ),
    (
        "space_weather/SW-2019-2026.txt",
        include_bytes!("../../data/space_weather/SW-2019-2026.txt"),
    ),
];

/// The environment variable naming a folder that overrides the default data.
pub const ENV_DATA_DIR: &str = "APSIS_DATA_DIR";

/// The embedded contents of a bundled path (`data/<relative>`, as [`bundled_data`]
/// names it), if it is one.
pub fn embedded(path: &Path) -> Option<&'static [u8]> {
    let relative = path.strip_prefix("data").ok()?;
    EMBEDDED
        .iter()
        .find(|(name, _)| Path::new(name) == relative)
        .map(|(_, bytes)| *bytes)
}

/// The bytes of a data file: the embedded copy for a bundled path, else the file.
pub fn read_bytes(path: &Path) -> std::io::Result<Vec<u8>> {
    match embedded(path) {
        Some(bytes) => Ok(bytes.to_vec()),
        None => std::fs::read(path),
    }
}

/// The text of a data file (see [`read_bytes`]).
pub fn read_text(path: &Path) -> std::io::Result<String> {
    match embedded(path) {
        Some(bytes) => String::from_utf8(bytes.to_vec())
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e)),
        None => std::fs::read_to_string(path),
    }
}

/// Where a data path written in a problem file is found: an absolute path as it is,
/// a relative one beside the problem file, then in the working folder (the first that
/// exists); else a bundled path `data/...` as it is (served embedded), else the path
/// as written. See [`crate::schema::problem::Problem::resolve_path`].
pub fn resolve_data_path(problem_file: &Path, p: &str) -> PathBuf {
    let path = PathBuf::from(p);
    if path.is_absolute() {
        return path;
    }
    let candidates = [
        problem_file.parent().map(|d| d.join(&path)),
        Some(path.clone()),
    ];
    candidates
        .into_iter()
        .flatten()
        .find(|c| c.exists() && embedded(c).is_none())
        .unwrap_or(path)
}

/// A default data file (`relative` to `data/`): `$APSIS_DATA_DIR/<relative>` if that
/// file exists, else the bundled path `data/<relative>`, read embedded ([`read_text`]).
pub fn bundled_data(relative: &str) -> PathBuf {
    if let Some(dir) = std::env::var_os(ENV_DATA_DIR).filter(|v| !v.is_empty()) {
        let p = PathBuf::from(dir).join(relative);
        if p.is_file() {
            return p;
        }
    }
    Path::new("data").join(relative)
}
