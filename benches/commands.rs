//! Whole-command timings (issues 22 item 5 and 23 item 5): the figures the issues set
//! goals for, each measured once per run on the built `apsis` executable, start-up,
//! models, reports and plots included, as a user runs it:
//!
//! | case | command | goal |
//! |---|---|---|
//! | campaign Monte Carlo | `apsis montecarlo problems/fermi-2022-table2-mc.toml --campaign --trials 1000` | <= 60 s |
//! | bundled optimization | `apsis optimize problems/fermi-2022-optimized.toml` | <= 10 s |
//! | robust optimization | `apsis optimize problems/fermi-2022-robust.toml` (with its Monte Carlo verification) | - |
//!
//! and the two optimizations alone, in this process (setup, seed, SCvx from each start,
//! polish and end-of-life check, as `benches/optimize.rs` had them; the robust one without
//! its verification), whose ratio the issue bounds: robust <= 2x deterministic.
//!
//! Criterion is not used here: it needs ten samples at least, and ten 1000-trial Monte
//! Carlos are a quarter of an hour of the 2-core machine. Each case runs
//! `APSIS_BENCH_RUNS` times (default 1) and prints wall and CPU time (user + system; a
//! child's from `/proc/self/stat`, in the kernel's fixed 100 Hz user ticks, on Linux only).
//! `APSIS_BENCH_TRIALS` changes the Monte Carlo's 1000 trials, `APSIS_BENCH_ONLY` (a
//! substring of a case name) runs one case.
//!
//! Run: `cargo bench --features bench --bench commands` (README, "Benchmarks").

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use apsis::optimize;
use apsis::schema::problem::Problem;

/// User + system CPU time of this process and of its waited-for children, s (Linux).
fn cpu_times_s() -> Option<(f64, f64)> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name in parentheses: 14-17 are utime, stime, cutime, cstime.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<f64> = rest
        .split_whitespace()
        .map(|x| x.parse().unwrap_or(0.0))
        .collect();
    // `rest` starts at field 3 (state), so field k is f[k - 3].
    const TICK_S: f64 = 0.01;
    Some(((f[11] + f[12]) * TICK_S, (f[13] + f[14]) * TICK_S))
}

struct Timing {
    name: String,
    wall_s: f64,
    cpu_s: Option<f64>,
    goal: &'static str,
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Runs `apsis args...` into a fresh temporary folder and times it.
fn time_command(name: &str, args: &[&str], goal: &'static str) -> Timing {
    let dir = tempfile::tempdir().expect("temporary folder");
    let out: PathBuf = dir.path().join("out");
    let before = cpu_times_s();
    let clock = Instant::now();
    let status = Command::new(env!("CARGO_BIN_EXE_apsis"))
        .current_dir(root())
        .args(args)
        .arg("-o")
        .arg(&out)
        .arg("--quiet")
        .status()
        .expect("apsis runs");
    let wall_s = clock.elapsed().as_secs_f64();
    let after = cpu_times_s();
    // Exit 1 is a goal not met (a report was written); anything else is a failure here.
    assert!(
        matches!(status.code(), Some(0) | Some(1)),
        "{name}: apsis {args:?} exited with {status}"
    );
    Timing {
        name: name.into(),
        wall_s,
        cpu_s: before.zip(after).map(|(b, a)| a.1 - b.1),
        goal,
    }
}

/// Times the optimization alone (no verification, no report) of a bundled problem.
fn time_optimization(name: &str, file: &str, goal: &'static str) -> Timing {
    let p = Problem::from_file(&root().join("problems").join(file)).expect("problem parses");
    let before = cpu_times_s();
    let clock = Instant::now();
    let setup = optimize::setup(&p).expect("setup");
    let seed = setup.seed().expect("seed");
    let (o, _) = optimize::optimize_multistart(&setup, &seed).expect("optimization");
    let wall_s = clock.elapsed().as_secs_f64();
    let after = cpu_times_s();
    eprintln!("{name}: {:?}, {:.4} kg", o.status, o.run.total_fuel_kg);
    Timing {
        name: name.into(),
        wall_s,
        cpu_s: before.zip(after).map(|(b, a)| a.0 - b.0),
        goal,
    }
}

fn main() {
    // `cargo bench` passes `--bench`; a name filter may follow.
    let only = std::env::var("APSIS_BENCH_ONLY").ok();
    let runs: usize = std::env::var("APSIS_BENCH_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let trials = std::env::var("APSIS_BENCH_TRIALS").unwrap_or_else(|_| "1000".into());
    let mc_name = format!("campaign Monte Carlo, {trials} trials (whole command)");
    let wanted = |name: &str| only.as_deref().is_none_or(|o| name.contains(o));
    let mut rows = Vec::new();
    for _ in 0..runs {
        if wanted(&mc_name) {
            rows.push(time_command(
                &mc_name,
                &[
                    "montecarlo",
                    "problems/fermi-2022-table2-mc.toml",
                    "--campaign",
                    "--trials",
                    &trials,
                ],
                "<= 60 s (1000 trials)",
            ));
        }
        let det = "bundled optimization, fermi-2022-optimized (whole command)";
        if wanted(det) {
            rows.push(time_command(
                det,
                &["optimize", "problems/fermi-2022-optimized.toml"],
                "<= 10 s",
            ));
        }
        let rob = "robust optimization, fermi-2022-robust (whole command, with its verification)";
        if wanted(rob) {
            rows.push(time_command(
                rob,
                &["optimize", "problems/fermi-2022-robust.toml"],
                "-",
            ));
        }
        let det_alone = "deterministic optimization alone, fermi-2022-optimized (in process)";
        if wanted(det_alone) {
            rows.push(time_optimization(
                det_alone,
                "fermi-2022-optimized.toml",
                "-",
            ));
        }
        let rob_alone =
            "robust optimization alone, fermi-2022-robust (in process, no verification)";
        if wanted(rob_alone) {
            rows.push(time_optimization(
                rob_alone,
                "fermi-2022-robust.toml",
                "<= 2x the deterministic",
            ));
        }
    }
    println!("\n| case | wall (s) | CPU (s) | goal |\n|---|---|---|---|");
    for r in &rows {
        println!(
            "| {} | {:.1} | {} | {} |",
            r.name,
            r.wall_s,
            r.cpu_s.map_or("-".into(), |c| format!("{c:.1}")),
            r.goal
        );
    }
    let find = |prefix: &str| rows.iter().find(|r| r.name.starts_with(prefix));
    if let (Some(d), Some(r)) = (
        find("deterministic optimization alone"),
        find("robust optimization alone"),
    ) {
        println!(
            "\nrobust / deterministic optimization (alone): {:.2}x wall (goal <= 2x)",
            r.wall_s / d.wall_s
        );
    }
}
