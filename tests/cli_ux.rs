//! A new user's first hour (issue 13), through the real binary in a temporary folder:
//! `apsis init` templates, each command's own report files, every `--format` a command
//! accepts, byte-reproducible results and messages that name what is wrong.

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use common::{apsis, problem, stderr, stdout};

/// Every template is a valid problem named after its file, with no paper reference
/// blocks, for the command its header names.
#[test]
fn every_template_is_a_valid_problem_named_after_its_file() {
    let dir = tempfile::tempdir().unwrap();
    for (template, command) in [
        ("propagate", "propagate"),
        ("target", "target"),
        ("evaluate", "evaluate"),
        ("optimize", "optimize"),
        ("montecarlo", "montecarlo"),
        // The old names still work.
        ("table2", "evaluate"),
        ("appendix-a", "propagate"),
        ("burn", "target"),
    ] {
        let file = format!("my-{template}.toml");
        let out = apsis(dir.path(), &["init", &file, "--template", template]);
        assert!(out.status.success(), "{template}: {}", stderr(&out));
        assert!(
            stdout(&out).contains(&format!("apsis {command} {file}")),
            "{template}: says how to run it: {}",
            stdout(&out)
        );
        let text = std::fs::read_to_string(dir.path().join(&file)).unwrap();
        assert!(
            !text.contains("reference"),
            "{template}: no paper reference blocks"
        );
        assert!(!text.contains('@'), "{template}: every placeholder filled");
        let header: Vec<&str> = text.lines().take_while(|l| l.starts_with('#')).collect();
        assert!(
            header.len() <= 16,
            "{template}: short header ({} lines)",
            header.len()
        );
        assert!(
            header.iter().any(|l| l.contains("Edit")),
            "{template}: says what to edit"
        );
        let p = apsis::schema::problem::Problem::from_file(&dir.path().join(&file))
            .unwrap_or_else(|e| panic!("{template}: {e}"));
        assert_eq!(p.name.as_deref(), Some(format!("my-{template}").as_str()));
    }
}

/// The campaign templates state the target once: one apogee goal, one perigee goal.
#[test]
fn campaign_templates_state_the_target_once() {
    let dir = tempfile::tempdir().unwrap();
    for template in ["evaluate", "optimize"] {
        let file = format!("{template}.toml");
        assert!(apsis(dir.path(), &["init", &file, "--template", template])
            .status
            .success());
        let text = std::fs::read_to_string(dir.path().join(&file)).unwrap();
        let keys: Vec<&str> = text
            .lines()
            .filter(|l| !l.trim_start().starts_with('#') && l.contains("563"))
            .collect();
        assert_eq!(keys.len(), 2, "{template}: {keys:?}");
        assert!(keys[0].starts_with("apogee_alt_km") && keys[1].starts_with("perigee_alt_km"));
    }
}

/// Options `init` cannot honour are refused, not ignored.
#[test]
fn init_refuses_format_and_output() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        &["init", "a.toml", "--format", "json"][..],
        &["init", "a.toml", "--output", "elsewhere"][..],
    ] {
        let out = apsis(dir.path(), args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(stderr(&out).contains(args[3]) || stderr(&out).contains(args[2]));
        assert!(
            !dir.path().join("a.toml").exists(),
            "{args:?} wrote nothing"
        );
    }
    assert!(apsis(dir.path(), &["init", "a.toml"]).status.success());
    let again = apsis(dir.path(), &["init", "a.toml"]);
    assert_eq!(again.status.code(), Some(2));
    assert!(stderr(&again).contains("--force"), "{}", stderr(&again));
}

/// A bad `--shard` is refused before the problem is even read.
#[test]
fn a_bad_shard_is_refused_at_once_in_plain_words() {
    let dir = tempfile::tempdir().unwrap();
    let out = apsis(
        dir.path(),
        &["montecarlo", "missing.toml", "--shard", "3/2"],
    );
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(err.contains("3/2") && err.contains("1 <= K <= N"), "{err}");
    assert!(!err.contains("field `K/N`"), "{err}");
}

/// An impossible date says which day does not exist, not a library's error name.
#[test]
fn an_impossible_date_says_why() {
    let dir = tempfile::tempdir().unwrap();
    assert!(apsis(dir.path(), &["init", "p.toml"]).status.success());
    let p = dir.path().join("p.toml");
    let text = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, text.replace("07 Aug 2022", "31 Feb 2022")).unwrap();
    let out = apsis(dir.path(), &["propagate", "p.toml"]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(err.contains("Feb 2022 has days 1 to 28, not 31"), "{err}");
    assert!(!err.contains("Gregorian"), "{err}");
    assert_eq!(
        err.matches("31 Feb 2022").count(),
        1,
        "value named once: {err}"
    );
}

fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

/// `evaluate` and `eol` share a folder without overwriting each other's report, each
/// report embeds only its own plots, and a re-run leaves every result byte for byte
/// as it was (timings and dates go to `run.log`).
#[test]
fn evaluate_and_eol_keep_their_own_reports_and_rerun_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let p = problem("fermi-2022-table2.toml");
    let p = p.to_str().unwrap();
    for cmd in ["evaluate", "eol"] {
        let out = apsis(dir.path(), &[cmd, p, "-o", "out", "-q"]);
        assert!(out.status.success(), "{cmd}: {}", stderr(&out));
    }
    let out = dir.path().join("out");
    let first = files(&out);
    for f in [
        "evaluate-report.html",
        "evaluate-report.md",
        "eol-report.html",
        "eol-report.md",
    ] {
        assert!(first.contains_key(f), "{f} written: {:?}", first.keys());
    }
    assert!(!first.contains_key("report.html"));
    let eval_html = String::from_utf8_lossy(&first["evaluate-report.html"]).into_owned();
    let eol_html = String::from_utf8_lossy(&first["eol-report.html"]).into_owned();
    assert!(eval_html.contains("apsis evaluate") && eval_html.contains("<svg"));
    // Each report embeds the plots its own command wrote: eol its deorbit only,
    // evaluate its altitude history and the deorbit that sets its margin.
    assert!(eol_html.contains("apsis eol"));
    assert_eq!(eol_html.matches("<svg").count(), 1, "eol embeds one plot");
    assert!(
        eol_html.contains("Deorbit:") && !eol_html.contains("Mean perigee and apogee altitude")
    );
    assert_eq!(
        eval_html.matches("<svg").count(),
        2,
        "evaluate embeds two plots"
    );
    // The models are named in every report.
    for html in [&eval_html, &eol_html] {
        assert!(html.contains("Jacchia-Roberts") && html.contains("CSSI space weather"));
        assert!(html.contains("Earth orientation") && html.contains("IERS EOP"));
    }
    for cmd in ["evaluate", "eol"] {
        let again = apsis(dir.path(), &[cmd, p, "-o", "out", "-q"]);
        assert!(again.status.success(), "{cmd}: {}", stderr(&again));
    }
    let second = files(&out);
    assert_eq!(
        first.keys().collect::<Vec<_>>(),
        second.keys().collect::<Vec<_>>()
    );
    for (name, bytes) in &first {
        if name != "run.log" {
            assert!(second[name] == *bytes, "{name} changed on a re-run");
        }
    }
    let log = String::from_utf8_lossy(&second["run.log"]).into_owned();
    assert_eq!(log.lines().count(), 4, "one run-log line per run: {log}");
}

/// Every format a command accepts gives that format: CSV is a rectangular table,
/// text is laid out for a terminal (no Markdown pipes or emphasis), Markdown is Markdown.
#[test]
fn every_format_gives_what_it_names() {
    let dir = tempfile::tempdir().unwrap();
    let p = problem("fermi-2022-table2.toml");
    let p = p.to_str().unwrap();
    for cmd in ["evaluate", "eol"] {
        let run = |format: &str| {
            let out = apsis(dir.path(), &[cmd, p, "-o", "out", "--format", format]);
            assert!(out.status.success(), "{cmd} {format}: {}", stderr(&out));
            stdout(&out)
        };
        let csv = run("csv");
        let widths: Vec<usize> = csv.lines().map(|l| l.split(',').count()).collect();
        assert!(widths.len() >= 2, "{cmd}: a header and rows: {csv}");
        assert!(
            widths.iter().all(|w| *w == widths[0] && *w > 3),
            "{cmd}: {csv}"
        );
        let md = run("markdown");
        assert!(md.contains("|---|"), "{cmd}: Markdown table");
        let text = run("text");
        assert_ne!(text, md);
        assert!(
            !text.contains("|---") && !text.contains("**"),
            "{cmd}: {text}"
        );
        let json = run("json");
        serde_json::from_str::<serde_json::Value>(&json).expect("JSON");
    }
}
