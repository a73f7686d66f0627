//! Where the files a problem names are found (no dependencies: foundation floor of
//! [`crate::layers`], so the data store and the problem schema can both use it).

use std::path::{Path, PathBuf};

/// Where a data path written in a problem file is found: an absolute path as it is,
/// a relative one beside the problem file, then in the working folder, then in the
/// crate folder (the first that exists; else the path as written). See
/// [`crate::io::problem::Problem::resolve_path`].
pub fn resolve_data_path(problem_file: &Path, p: &str) -> PathBuf {
    let path = PathBuf::from(p);
    if path.is_absolute() {
        return path;
    }
    let candidates = [
        problem_file.parent().map(|d| d.join(&path)),
        Some(path.clone()),
        Some(Path::new(env!("CARGO_MANIFEST_DIR")).join(&path)),
    ];
    candidates
        .into_iter()
        .flatten()
        .find(|c| c.exists())
        .unwrap_or(path)
}

/// A file inside the bundled `data/` folder (`relative` to it), found as
/// [`resolve_data_path`] finds any data path.
pub fn bundled_data(relative: &str) -> PathBuf {
    resolve_data_path(Path::new("."), &format!("data/{relative}"))
}
