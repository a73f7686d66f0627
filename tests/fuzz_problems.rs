//! Mutation fuzz of the bundled problem files (issue 14): every `problems/*.toml` is
//! mutated one change at a time with a fixed seed, and each mutant is run through the
//! real `apsis` binary. Asserted for every mutant:
//!
//! - no panic, and an exit code of 0, 1 or 2: never 3 (numerical failure) on any input
//!   the loader accepts, never a signal;
//! - a non-finite or absurd value (`nan`, `inf`, `-inf`, `1e308`, `-1e308`) is refused
//!   with exit 2, naming the file and the key;
//! - every refusal (exit 2) names the file and writes nothing (its wall time is
//!   printed, not asserted: timings belong in `benches/`, and a loaded machine made a
//!   3 s limit fail on correct refusals);
//! - no `NaN` or `inf` in any output file or on stdout of an accepted run.
//!
//! Mutants are run as `apsis propagate` with the `[propagate]` table replaced by a
//! 20-minute span: the whole file is validated at load whatever the subcommand, and the
//! short run exercises the spacecraft, state and force-model values end to end within
//! the suite's time budget. The `[propagate]` table itself is mutated only with
//! refused values.
//!
//! The suite runs [`SUITE_MUTANTS_PER_PROBLEM`] mutants of each bundled problem (about
//! 560 in all, some 30 s on an idle 2-core machine). A larger run, with the counts by
//! outcome printed:
//!
//! ```text
//! FUZZ_MUTANTS=300 cargo test --release --test suite -- --ignored fuzz_problems:: --nocapture
//! ```

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use toml::Value;

/// Mutants per bundled problem in the default suite.
const SUITE_MUTANTS_PER_PROBLEM: usize = 80;
/// The generator's seed: the same mutants on every run.
const SEED: u64 = 14;

/// Values no key accepts: every number must be finite, and every range in
/// `docs/problem-file.md` ends below 1e9.
const REFUSED_VALUES: [f64; 5] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e308, -1e308];

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Class {
    /// Must be refused with exit 2 naming the key.
    Refused,
    /// Anything but a panic or an exit 3.
    Other,
}

struct Mutant {
    problem: String,
    what: String,
    /// The key the change is made to (its last path segment, without indices).
    key: String,
    class: Class,
    text: String,
}

/// A path to a value inside the document.
#[derive(Debug, Clone)]
enum Seg {
    Key(String),
    Index(usize),
}

fn path_name(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) if s.is_empty() => s.push_str(k),
            Seg::Key(k) => {
                s.push('.');
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

fn leaf_key(path: &[Seg]) -> String {
    path.iter()
        .rev()
        .find_map(|s| match s {
            Seg::Key(k) => Some(k.clone()),
            Seg::Index(_) => None,
        })
        .unwrap_or_default()
}

/// Every value's path, depth first.
fn walk(v: &Value, path: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    if !path.is_empty() {
        out.push(path.clone());
    }
    match v {
        Value::Table(t) => {
            for (k, child) in t {
                path.push(Seg::Key(k.clone()));
                walk(child, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                path.push(Seg::Index(i));
                walk(child, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn get_mut<'a>(v: &'a mut Value, path: &[Seg]) -> &'a mut Value {
    path.iter().fold(v, |v, seg| match seg {
        Seg::Key(k) => v.get_mut(k.as_str()).expect("path exists"),
        Seg::Index(i) => v.get_mut(*i).expect("path exists"),
    })
}

/// The document with the `[propagate]` table replaced by a short span.
fn with_short_run(mut doc: Value) -> Value {
    let mut span = toml::map::Map::new();
    span.insert("duration_s".into(), Value::Float(1200.0));
    span.insert("output_step_s".into(), Value::Float(600.0));
    doc.as_table_mut()
        .expect("a problem file is a table")
        .insert("propagate".into(), Value::Table(span));
    doc
}

fn in_propagate(path: &[Seg]) -> bool {
    matches!(path.first(), Some(Seg::Key(k)) if k == "propagate")
}

/// One mutant of `doc` (already given its short `[propagate]`).
fn mutate(rng: &mut ChaCha8Rng, problem: &str, doc: &Value, text: &str) -> Mutant {
    let mut paths = Vec::new();
    walk(doc, &mut Vec::new(), &mut paths);
    let numbers: Vec<&Vec<Seg>> = paths
        .iter()
        .filter(|p| {
            let mut d = doc.clone();
            matches!(get_mut(&mut d, p), Value::Float(_) | Value::Integer(_))
        })
        .collect();
    let editable: Vec<&Vec<Seg>> = numbers
        .iter()
        .copied()
        .filter(|p| !in_propagate(p))
        .collect();
    let mut d = doc.clone();
    let finish = |d: Value, what: String, path: &[Seg], class| Mutant {
        problem: problem.into(),
        what,
        key: leaf_key(path),
        class,
        text: toml::to_string(&d).expect("a mutated document serialises"),
    };
    let op = rng.random_range(0..100);
    if op < 45 {
        // A value no key accepts, on any number (floats and integers alike).
        let p = numbers[rng.random_range(0..numbers.len())];
        let x = REFUSED_VALUES[rng.random_range(0..REFUSED_VALUES.len())];
        *get_mut(&mut d, p) = Value::Float(x);
        let what = format!("{} = {x:e}", path_name(p));
        return finish(d, what, p, Class::Refused);
    }
    if op < 80 {
        // A plausible change or a unit slip: x (1 +- 1 %), x 1000, x 0.001, 0, -1.
        let p = editable[rng.random_range(0..editable.len())];
        let factor = [1.01, 0.99, 1000.0, 0.001, 0.0, -1.0][rng.random_range(0..6)];
        let v = get_mut(&mut d, p);
        let new = match v {
            Value::Float(x) if factor == -1.0 => Value::Float(-1.0 + 0.0 * *x),
            Value::Float(x) => Value::Float(*x * factor),
            Value::Integer(i) if factor == -1.0 => Value::Integer(-1 + 0 * *i),
            Value::Integer(i) => Value::Integer(((*i as f64) * factor).round() as i64),
            _ => unreachable!("numbers only"),
        };
        let what = format!("{} = {new} (was {v})", path_name(p));
        *v = new;
        return finish(d, what, p, Class::Other);
    }
    // Structural changes on any value outside [propagate].
    let any: Vec<&Vec<Seg>> = paths.iter().filter(|p| !in_propagate(p)).collect();
    let p = any[rng.random_range(0..any.len())];
    match rng.random_range(0..5) {
        0 => {
            // Delete the key or array element.
            let (last, parent) = p.split_last().expect("non-empty path");
            let parent_v = get_mut(&mut d, parent);
            match (last, parent_v) {
                (Seg::Key(k), Value::Table(t)) => {
                    t.remove(k);
                }
                (Seg::Index(i), Value::Array(a)) => {
                    a.remove(*i);
                }
                _ => unreachable!("paths follow the document"),
            }
            finish(d, format!("{} deleted", path_name(p)), p, Class::Other)
        }
        1 => {
            *get_mut(&mut d, p) = Value::String("twelve".into());
            finish(d, format!("{} = \"twelve\"", path_name(p)), p, Class::Other)
        }
        2 => {
            // Lengthen or shorten the innermost array holding the value, if any.
            let at = p.iter().rposition(|s| matches!(s, Seg::Index(_)));
            if let Some(at) = at {
                let arr = get_mut(&mut d, &p[..at]);
                if let Value::Array(a) = arr {
                    if rng.random_bool(0.5) {
                        let last = a.last().cloned().expect("non-empty");
                        a.push(last);
                    } else {
                        a.pop();
                    }
                }
                let what = format!("{} resized", path_name(&p[..at]));
                return finish(d, what, &p[..at], Class::Other);
            }
            let v = get_mut(&mut d, p);
            *v = Value::Array(vec![v.clone(), v.clone()]);
            finish(
                d,
                format!("{} made an array", path_name(p)),
                p,
                Class::Other,
            )
        }
        3 => {
            // Garble or move an epoch (any string with a year in it).
            let epochs: Vec<&Vec<Seg>> = paths
                .iter()
                .filter(|p| {
                    let mut dd = doc.clone();
                    matches!(get_mut(&mut dd, p), Value::String(s) if s.contains("20"))
                })
                .collect();
            let p = epochs[rng.random_range(0..epochs.len())];
            let v = get_mut(&mut d, p);
            let s = v.as_str().expect("a string").to_string();
            let new = match rng.random_range(0..4) {
                0 => s.replacen("20", "19", 1),
                1 => s.replacen("20", "21", 1),
                2 => s.replacen(':', "", 1),
                _ => s.replacen("Aug", "Agu", 1).replacen("-08-", "-13-", 1),
            };
            let what = format!("{} = {new:?}", path_name(p));
            *v = Value::String(new);
            finish(d, what, p, Class::Other)
        }
        _ => {
            // Duplicate a `key = value` line of the text (a TOML error).
            let lines: Vec<&str> = text.lines().collect();
            let candidates: Vec<usize> = (0..lines.len())
                .filter(|&i| {
                    let l = lines[i];
                    l.contains(" = ") && !l.starts_with('#') && !l.starts_with('[')
                })
                .collect();
            let i = candidates[rng.random_range(0..candidates.len())];
            let mut out: Vec<&str> = lines.clone();
            out.insert(i + 1, lines[i]);
            Mutant {
                problem: problem.into(),
                what: format!("line {} duplicated", i + 1),
                key: String::new(),
                class: Class::Other,
                text: out.join("\n") + "\n",
            }
        }
    }
}

fn bundled_problems() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(common::root().join("problems"))
        .expect("problems/ exists")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

/// A non-finite number printed as a token (not inside a word like "information").
fn non_finite_token(text: &str) -> Option<String> {
    text.split(|c: char| !(c.is_alphanumeric() || c == '.' || c == '-' || c == '+'))
        .map(|t| t.trim_start_matches(['-', '+']))
        .find(|t| {
            let l = t.to_ascii_lowercase();
            l == "nan" || l == "inf" || l == "infinity"
        })
        .map(str::to_string)
}

fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(files_under(&p));
            } else {
                out.push(p);
            }
        }
    }
    out
}

#[derive(Default)]
struct Tally {
    by_outcome: BTreeMap<String, usize>,
    refusal_times: Vec<Duration>,
    failures: Vec<String>,
}

fn run_mutant(m: &Mutant, n: usize, tally: &mut Tally) {
    let dir = tempfile::tempdir().expect("temporary folder");
    let file = format!("mutant{n}.toml");
    std::fs::write(dir.path().join(&file), &m.text).expect("write the mutant");
    let start = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_apsis"))
        .args(["propagate", &file, "--output", "out"])
        .current_dir(dir.path())
        .output()
        .expect("the apsis binary runs");
    let elapsed = start.elapsed();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let code = out.status.code();
    let label = format!("{} [{}]: {}", m.problem, n, m.what);
    let mut fail = |why: String| {
        tally
            .failures
            .push(format!("{label}: {why}\n  stderr: {stderr}"))
    };
    *tally
        .by_outcome
        .entry(format!(
            "{:?} exit {}",
            m.class,
            code.map_or("signal".into(), |c| c.to_string())
        ))
        .or_default() += 1;
    if stderr.contains("panicked") {
        fail("panic".into());
    }
    // Everything the run left in its folder besides the mutant itself.
    let written: Vec<PathBuf> = files_under(dir.path())
        .into_iter()
        .filter(|p| p.file_name().is_some_and(|f| f != file.as_str()))
        .collect();
    match code {
        Some(2) => {
            tally.refusal_times.push(elapsed);
            if !stderr.contains(&file) {
                fail("the refusal does not name the file".into());
            }
            if !written.is_empty() {
                fail(format!("wrote {written:?} on exit 2"));
            }
        }
        Some(0) | Some(1) => {
            if m.class == Class::Refused {
                fail(format!("accepted (exit {code:?}) a value no key allows"));
            }
            for p in &written {
                let text = std::fs::read_to_string(p).unwrap_or_default();
                if let Some(t) = non_finite_token(&text) {
                    fail(format!("{t} in {}", p.display()));
                }
            }
            if let Some(t) = non_finite_token(&stdout) {
                fail(format!("{t} on stdout"));
            }
        }
        Some(3) => fail("exit 3 (numerical failure)".into()),
        other => fail(format!("exit {other:?}")),
    }
    if m.class == Class::Refused && code == Some(2) && !stderr.contains(&m.key) {
        fail(format!("the refusal does not name the key `{}`", m.key));
    }
}

fn fuzz(per_problem: usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let mut tally = Tally::default();
    let mut n = 0;
    for path in bundled_problems() {
        let text = std::fs::read_to_string(&path).expect("read a bundled problem");
        let doc: Value = toml::from_str(&text).expect("a bundled problem parses");
        let doc = with_short_run(doc);
        let short_text = toml::to_string(&doc).expect("serialises");
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        for _ in 0..per_problem {
            let m = mutate(&mut rng, &name, &doc, &short_text);
            run_mutant(&m, n, &mut tally);
            n += 1;
        }
    }
    let mut times = tally.refusal_times.clone();
    times.sort();
    println!(
        "{n} mutants of {} problems; by outcome:",
        bundled_problems().len()
    );
    for (k, v) in &tally.by_outcome {
        println!("  {k}: {v}");
    }
    if !times.is_empty() {
        println!(
            "refusals: {}, median {:?}, 95th percentile {:?}, max {:?}",
            times.len(),
            times[times.len() / 2],
            times[times.len() * 95 / 100],
            times[times.len() - 1]
        );
    }
    assert!(
        tally.failures.is_empty(),
        "{} of {n} mutants failed:\n{}",
        tally.failures.len(),
        tally.failures.join("\n")
    );
}

#[test]
fn mutants_of_the_bundled_problems() {
    fuzz(SUITE_MUTANTS_PER_PROBLEM);
}

/// The larger run: `FUZZ_MUTANTS` per problem (default 300).
#[test]
#[ignore = "minutes: FUZZ_MUTANTS=300 cargo test --release --test suite -- --ignored fuzz_problems:: --nocapture"]
fn many_mutants_of_the_bundled_problems() {
    let per_problem = std::env::var("FUZZ_MUTANTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(300);
    fuzz(per_problem);
}
