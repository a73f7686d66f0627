//! `apsis check FILE`: validate a problem file without running it, listing every error
//! at once, and say which commands the file can run.
//!
//! The problem reader stops at the first error (each check names its file, key, value
//! and allowed range). To list them all, the check runs the reader repeatedly on the
//! parsed TOML: after each error, the offending key is set aside (replaced by the
//! value a bundled template gives that key, or removed when no template has it) and
//! the reader runs again, until the file passes or an error repeats. Every error is
//! reported with the line of its key in the original text.

use std::path::Path;

use serde::Serialize;

use super::output::print_out;
use super::{Common, Format, Outcome};
use crate::schema::problem::Problem;
use crate::{ApsisError, Result};

/// The bundled problem templates: where a set-aside key takes a valid value from.
const TEMPLATES: [&str; 5] = [
    include_str!("../../templates/propagate.toml"),
    include_str!("../../templates/target.toml"),
    include_str!("../../templates/evaluate.toml"),
    include_str!("../../templates/optimize.toml"),
    include_str!("../../templates/montecarlo.toml"),
];

/// At most this many rounds (each finds one error).
const MAX_ERRORS: usize = 100;

/// One error found in the file.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct CheckError {
    /// 1-based line of the key in the file (0 when unknown).
    pub line: usize,
    /// The key (`spacecraft.cd`), or `(file)` for a syntax error.
    pub key: String,
    /// The value as written (or as the reader saw it).
    pub value: String,
    /// Why it is refused, with the allowed range.
    pub reason: String,
}

/// What `apsis check` found.
#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    /// The file checked.
    pub file: String,
    /// Every error, in the order found.
    pub errors: Vec<CheckError>,
    /// The commands the file can run (when there are no errors).
    pub runs: Vec<String>,
    /// The commands it cannot run, each with why.
    pub cannot_run: Vec<(String, String)>,
}

impl CheckReport {
    /// The report as text: one line per error, `file:line: key = value: reason`.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        for e in &self.errors {
            s.push_str(&format!(
                "{}:{}: `{}` = {}: {}\n",
                self.file, e.line, e.key, e.value, e.reason
            ));
        }
        if self.errors.is_empty() {
            s.push_str(&format!("{}: no errors\n", self.file));
            s.push_str(&format!("runs: {}\n", self.runs.join(", ")));
        } else {
            s.push_str(&format!("{} error(s)\n", self.errors.len()));
        }
        for (c, why) in &self.cannot_run {
            s.push_str(&format!("cannot run `apsis {c}`: {why}\n"));
        }
        s
    }
}

/// Check the problem file at `path` (module docs).
pub fn check_file(path: &Path) -> Result<CheckReport> {
    let text = std::fs::read_to_string(path).map_err(|e| ApsisError::io(path, e))?;
    Ok(check_text(&text, path))
}

/// `apsis check FILE`: print the report (`--format json`, else text); a file with
/// errors is bad input (exit 2).
pub fn run(common: &Common, file: &Path) -> Result<Outcome> {
    let report = check_file(file)?;
    match common.format {
        Format::Json => print_out(&format!(
            "{}\n",
            serde_json::to_string_pretty(&report)
                .map_err(|e| crate::ApsisError::Numerical(format!("JSON output: {e}")))?
        )),
        _ => print_out(&report.to_text()),
    }
    if report.errors.is_empty() {
        Ok(Outcome::Success)
    } else {
        Err(crate::ApsisError::invalid(
            file.display().to_string(),
            "(problem file)",
            format!("{} error(s)", report.errors.len()),
            "listed above",
        ))
    }
}

/// Check problem text; `path` names it and anchors relative paths.
pub fn check_text(text: &str, path: &Path) -> CheckReport {
    let mut report = CheckReport {
        file: path.display().to_string(),
        errors: Vec::new(),
        runs: Vec::new(),
        cannot_run: Vec::new(),
    };
    let lines = key_lines(text);
    let mut value: toml::Value = match toml::from_str(text) {
        Ok(v) => v,
        Err(e) => {
            // A syntax error leaves nothing to read further.
            let err = crate::schema::problem::toml_error(path, text, &e);
            report.errors.push(to_check_error(&err, &lines));
            return report;
        }
    };
    let templates: Vec<toml::Value> = TEMPLATES
        .iter()
        .filter_map(|t| toml::from_str(&t.replace("@NAME@", "x").replace("@FILE@", "x.toml")).ok())
        .collect();
    let mut problem = None;
    let mut set_aside_keys: Vec<String> = Vec::new();
    for _ in 0..MAX_ERRORS {
        let attempt = toml::to_string(&value)
            .map_err(|e| {
                ApsisError::invalid(path.display().to_string(), "(file)", "", e.to_string())
            })
            .and_then(|t| Problem::from_str_with_path(&t, path));
        match attempt {
            Ok(p) => {
                problem = Some(p);
                break;
            }
            Err(e) => {
                let err = to_check_error(&e, &lines);
                let key = err.key.clone();
                // The same key again (the template's value did not suit the rest of
                // its table, e.g. an order above the file's degree): set its whole
                // table aside; a third time, stop.
                let times = set_aside_keys.iter().filter(|k| **k == key).count();
                if times >= 2 {
                    break;
                }
                if !report
                    .errors
                    .iter()
                    .any(|x| x.key == err.key && x.reason == err.reason)
                {
                    report.errors.push(err);
                }
                let changed = if times == 0 {
                    set_aside(&mut value, &key, &templates)
                } else {
                    let base = key.split([' ', '(', '[']).next().unwrap_or(&key).trim();
                    match base.rsplit_once('.') {
                        Some((table, _)) => set_aside(&mut value, table, &templates),
                        None => set_aside(&mut value, &key, &[]),
                    }
                };
                set_aside_keys.push(key);
                if !changed {
                    break;
                }
            }
        }
    }
    if let Some(p) = problem {
        commands_of(&p, &mut report);
    }
    report
}

/// Which commands `p` can run (the tables each one needs, and the Monte Carlo's covariance).
fn commands_of(p: &Problem, report: &mut CheckReport) {
    let mut can = |name: &str, why_not: Option<&str>| match why_not {
        None => report.runs.push(name.into()),
        Some(w) => report.cannot_run.push((name.into(), w.into())),
    };
    can(
        "propagate",
        p.propagate.is_none().then_some("no [propagate] table"),
    );
    let burn = match (&p.propulsion, &p.target) {
        (None, _) => Some("no [propulsion] table"),
        (_, None) => Some("no [target] table"),
        _ => None,
    };
    can("target", burn);
    let campaign = match (&p.propulsion, &p.campaign) {
        (None, _) => Some("no [propulsion] table"),
        (_, None) => Some("no [campaign] table"),
        _ => None,
    };
    can("evaluate", campaign);
    can(
        "eol",
        p.propulsion.is_none().then_some("no [propulsion] table"),
    );
    can("optimize", campaign);
    match (&p.montecarlo, burn, campaign) {
        (None, _, _) => can("montecarlo", Some("no [montecarlo] table")),
        (Some(_), None, _) => match crate::mc::flow::montecarlo_settings(p) {
            Ok(_) => can("montecarlo", None),
            Err(e) => {
                let why = e.to_string();
                report.errors.push(CheckError {
                    line: 0,
                    key: match &e {
                        ApsisError::InvalidInput { field, .. } => field.clone(),
                        _ => "montecarlo".into(),
                    },
                    value: match &e {
                        ApsisError::InvalidInput { value, .. } => value.clone(),
                        _ => String::new(),
                    },
                    reason: why,
                });
            }
        },
        (Some(_), Some(_), None) => can("montecarlo --campaign", None),
        (Some(_), Some(w), Some(_)) => can("montecarlo", Some(w)),
    }
    // OPM maneuvers to execute: only `propagate` flies them; the others refuse them.
    if p.refuse_opm_maneuvers().is_err() {
        let (keep, refused): (Vec<String>, Vec<String>) =
            report.runs.drain(..).partition(|c| c == "propagate");
        report.runs = keep;
        report.cannot_run.extend(refused.into_iter().map(|c| {
            (
                c,
                "initial_state.opm_maneuvers = \"execute\" (only propagate flies them)".into(),
            )
        }));
    }
}

/// An error as a [`CheckError`], its line found from its key when it has none.
fn to_check_error(e: &ApsisError, lines: &[(usize, String)]) -> CheckError {
    match e {
        ApsisError::InvalidInput {
            field,
            value,
            reason,
            ..
        } => CheckError {
            line: line_of(field, lines),
            key: field.clone(),
            value: value.clone(),
            reason: reason.clone(),
        },
        // The reader saw the re-written text: its line is found again from the key the
        // message quotes (`unknown field `wings``), in the original text.
        ApsisError::Parse { line, message, .. } => match key_in_message(message, lines) {
            Some(key) => CheckError {
                line: line_of(&key, lines),
                value: message
                    .split("(at `")
                    .nth(1)
                    .and_then(|l| l.split_once('='))
                    .map(|(_, v)| v.trim().trim_end_matches("`)").to_string())
                    .unwrap_or_default(),
                key,
                reason: message.clone(),
            },
            None => CheckError {
                line: *line,
                key: "(file)".into(),
                value: String::new(),
                reason: message.clone(),
            },
        },
        other => CheckError {
            line: 0,
            key: "(file)".into(),
            value: String::new(),
            reason: other.to_string(),
        },
    }
}

/// The dotted key of every `key = value` line (1-based), following `[table]` headers.
fn key_lines(text: &str) -> Vec<(usize, String)> {
    let mut table = String::new();
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if let Some(h) = line.strip_prefix('[') {
            table = h
                .trim_start_matches('[')
                .trim_end_matches(']')
                .trim()
                .to_string();
            out.push((i + 1, table.clone()));
        } else if let Some((k, _)) = line.split_once('=') {
            let k = k.trim().trim_matches('"');
            if !k.is_empty() && !k.contains(' ') {
                let key = if table.is_empty() {
                    k.to_string()
                } else {
                    format!("{table}.{k}")
                };
                out.push((i + 1, key));
            }
        }
    }
    out
}

/// The line of `key` (or of its longest written prefix: `force_model.gravity.degree`
/// inside an inline `gravity = { ... }`; `...position_km[1]` on its array's line).
fn line_of(key: &str, lines: &[(usize, String)]) -> usize {
    let key = key.split([' ', '[']).next().unwrap_or(key);
    let mut k = key.to_string();
    loop {
        if let Some((l, _)) = lines.iter().find(|(_, x)| *x == k) {
            return *l;
        }
        match k.rfind('.') {
            Some(i) => k.truncate(i),
            None => return 0,
        }
    }
}

/// The key a reader message names: "unknown field `trails`" inside a table whose line
/// the message gives.
fn key_in_message(message: &str, lines: &[(usize, String)]) -> Option<String> {
    let quoted = message.split('`').nth(1)?;
    // A quoted line (`cd = "abc"`) names its key before the `=`.
    let quoted = quoted.split('=').next().unwrap_or(quoted).trim();
    lines
        .iter()
        .map(|(_, k)| k)
        .find(|k| k.rsplit('.').next() == Some(quoted))
        .cloned()
}

/// Set the key aside: a template's value for it, else remove it. False when it is not
/// in the document (nothing can change).
fn set_aside(value: &mut toml::Value, key: &str, templates: &[toml::Value]) -> bool {
    let key = key.split([' ', '(']).next().unwrap_or(key).trim();
    let base = key.split('[').next().unwrap_or(key);
    let parts: Vec<&str> = base.split('.').collect();
    for depth in (1..=parts.len()).rev() {
        let path = &parts[..depth];
        let replacement = templates.iter().find_map(|t| lookup(t, path).cloned());
        if let Some(slot) = lookup_mut(value, path) {
            match replacement {
                Some(r) if Some(&r) != Some(&*slot) => *slot = r,
                _ => {
                    remove(value, path);
                }
            }
            return true;
        }
    }
    false
}

fn lookup<'a>(v: &'a toml::Value, path: &[&str]) -> Option<&'a toml::Value> {
    path.iter().try_fold(v, |v, k| v.get(k))
}

fn lookup_mut<'a>(v: &'a mut toml::Value, path: &[&str]) -> Option<&'a mut toml::Value> {
    path.iter().try_fold(v, |v, k| v.get_mut(k))
}

fn remove(v: &mut toml::Value, path: &[&str]) -> bool {
    let (last, parent) = match path.split_last() {
        Some(x) => x,
        None => return false,
    };
    lookup_mut(v, parent)
        .and_then(|t| t.as_table_mut())
        .is_some_and(|t| t.remove(*last).is_some())
}
