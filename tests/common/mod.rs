//! Shared helpers for the integration tests: run the real `apsis` binary in a
//! temporary folder (after ripgrep's `tests/util.rs`).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The crate root, where `problems/` and `data/` live.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A bundled problem file.
pub fn problem(name: &str) -> PathBuf {
    root().join("problems").join(name)
}

/// Run `apsis` with `args` in `dir`; returns the process output.
pub fn apsis(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_apsis"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the apsis binary runs")
}

/// Stdout as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Write a problem file into `dir` and return its path.
pub fn write_problem(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write test problem");
    p
}

/// Fermi's `[spacecraft]` table (paper Table 1 and Appendix A), for problems written in tests.
pub const FERMI_SPACECRAFT_TOML: &str = r#"
[spacecraft]
total_mass_kg = 4356.0
cd = 2.1
drag_area_m2 = 14.18
cr = 0.75
srp_area_m2 = 14.18
"#;

/// A local port with nothing listening (bound, read, released): a server that is not
/// there, as offline.
pub fn closed_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free local port")
        .port()
}
