//! Reports, logs and output folders in batch use (issue 28 items 10-12), through the
//! real binary: the output folder's problem identity, `montecarlo-merge` keeping the
//! study's name, nominal burn and shares and writing its HTML report, the offline
//! `data update` exit code, and the options `init` and `data` no longer offer.

mod common;

use std::path::Path;

use common::{apsis, problem, stderr, stdout};

/// The Appendix A problem cut to two hours (the identity test needs runs, not days).
fn short_propagation(cd: f64) -> String {
    std::fs::read_to_string(problem("fermi-2022-appendix-a.toml"))
        .unwrap()
        .replace(
            "end_epoch = \"2022-08-08T10:36:09.000\"",
            "end_epoch = \"2022-08-07T06:36:09.000\"",
        )
        .replace("cd = 2.1 ", &format!("cd = {cd} "))
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Item 11: two problem files with the same `name` share a default folder; the
/// second is refused (exit 2, naming the first file and `--force`, nothing written)
/// unless `--force`, which warns. The same file edited is the same problem.
#[test]
fn a_folder_holding_another_problem_files_results_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("original.toml"), short_propagation(2.1)).unwrap();
    std::fs::write(dir.path().join("copy.toml"), short_propagation(2.2)).unwrap();
    let first = apsis(dir.path(), &["propagate", "original.toml", "-q"]);
    assert!(first.status.success(), "{}", stderr(&first));
    let out = dir.path().join("results/fermi-2022-appendix-a");
    let identity = std::fs::read_to_string(out.join("problem-identity.json")).unwrap();
    assert!(identity.contains("original.toml"), "{identity}");
    let oem = read(&out.join("ephemeris.oem"));

    let copy = apsis(dir.path(), &["propagate", "copy.toml", "-q"]);
    assert_eq!(copy.status.code(), Some(2), "{}", stderr(&copy));
    let msg = stderr(&copy);
    for what in ["copy.toml", "original.toml", "--force", "--output"] {
        assert!(msg.contains(what), "the refusal names {what}: {msg}");
    }
    assert_eq!(read(&out.join("ephemeris.oem")), oem, "nothing was written");

    let forced = apsis(dir.path(), &["propagate", "copy.toml", "-q", "--force"]);
    assert!(forced.status.success(), "{}", stderr(&forced));
    assert!(stderr(&forced).contains("warning"), "{}", stderr(&forced));
    assert_ne!(
        read(&out.join("ephemeris.oem")),
        oem,
        "cd 2.2 changes the ephemeris"
    );
    let identity = std::fs::read_to_string(out.join("problem-identity.json")).unwrap();
    assert!(identity.contains("copy.toml"), "{identity}");

    // The same file edited stays the same problem.
    std::fs::write(dir.path().join("copy.toml"), short_propagation(2.3)).unwrap();
    let edited = apsis(dir.path(), &["propagate", "copy.toml", "-q"]);
    assert!(edited.status.success(), "{}", stderr(&edited));
}

/// Item 11: shards run with `-o results/shardK` (as the README has it) merge into a
/// study that keeps the problem's name, the nominal burn and the variance shares
/// (found through the shards' recorded problem file), with its HTML report.
#[test]
fn montecarlo_merge_keeps_the_study_and_writes_its_report() {
    let dir = tempfile::tempdir().unwrap();
    let p = problem("fermi-2022-appendix-a-mc.toml");
    let p = p.to_str().unwrap();
    // 40 trials: enough for the regression of the shares (more trials than regressors).
    for (k, sub) in [(1, "results/shard1"), (2, "results/shard2")] {
        let shard = format!("{k}/2");
        let run = apsis(
            dir.path(),
            &[
                "montecarlo",
                p,
                "--trials",
                "40",
                "--shard",
                &shard,
                "-o",
                sub,
                "-q",
            ],
        );
        assert!(run.status.success(), "{}", stderr(&run));
    }
    let merge = apsis(
        dir.path(),
        &[
            "montecarlo-merge",
            "results/shard1/trials-shard-1-of-2.csv",
            "results/shard2/trials-shard-2-of-2.csv",
            "-o",
            "results/merged",
            "--format",
            "json",
        ],
    );
    assert!(merge.status.success(), "{}", stderr(&merge));
    let json: serde_json::Value = serde_json::from_str(&stdout(&merge)).unwrap();
    assert_eq!(json["problem"], "fermi-2022-appendix-a-mc");
    assert_eq!(json["trials"], 40);
    assert!(
        json["nominal"]["duration_s"].as_f64().unwrap() > 0.0,
        "{json}"
    );
    let sources = json["regression_shares"]["sources"].as_array().unwrap();
    let total: f64 = sources.iter().filter_map(|s| s["share_sma"].as_f64()).sum();
    // The shares are fractions of the summed parts: they add up to one.
    assert!((total - 1.0).abs() < 1e-9, "shares sum to {total}");
    let html = std::fs::read_to_string(
        dir.path()
            .join("results/merged/montecarlo-merge-report.html"),
    )
    .expect("the merge writes its HTML report");
    assert!(html.contains("fermi-2022-appendix-a-mc") && html.contains("Nominal burn"));
    // Nothing went to the working folder's root.
    assert!(!dir.path().join("shard1").exists() && !dir.path().join("merged").exists());
}

/// Item 12: offline, `data update` is a network failure (exit 4, "cannot download",
/// what to do), not bad input (exit 2).
#[test]
fn offline_data_update_is_a_network_failure() {
    let dir = tempfile::tempdir().unwrap();
    let mirror = format!("http://127.0.0.1:{}", common::closed_port());
    let out = apsis(
        dir.path(),
        &["data", "update", "--dir", "mydata", "--mirror", &mirror],
    );
    assert_eq!(out.status.code(), Some(4), "{}", stderr(&out));
    let msg = stderr(&out);
    assert!(
        msg.contains("cannot download") && msg.contains("--from DIR"),
        "{msg}"
    );
    assert!(!msg.contains("field `"), "not worded as bad input: {msg}");
    let help = stdout(&apsis(dir.path(), &["--help"]));
    assert!(help.contains("4 a download failed"), "{help}");
}

/// Item 12: `init` and `data` list no `--output`, and `init` no `--format`: options
/// they cannot honour are not offered (and are refused by the parser, exit 2).
#[test]
fn init_and_data_offer_only_options_they_use() {
    let dir = tempfile::tempdir().unwrap();
    for (args, absent) in [
        (
            &["init", "--help"][..],
            &["--output", "--format", "--verbose"][..],
        ),
        (&["data", "--help"][..], &["--output", "--verbose"][..]),
        (
            &["data", "status", "--help"][..],
            &["--output", "--verbose"][..],
        ),
        (
            &["data", "update", "--help"][..],
            &["--output", "--verbose"][..],
        ),
    ] {
        let out = apsis(dir.path(), args);
        assert!(out.status.success(), "{args:?}");
        let help = stdout(&out);
        for option in absent {
            assert!(!help.contains(option), "{args:?} lists {option}:\n{help}");
        }
    }
    let status_help = stdout(&apsis(dir.path(), &["data", "status", "--help"]));
    assert!(status_help.contains("--format"), "{status_help}");
    let evaluate_help = stdout(&apsis(dir.path(), &["evaluate", "--help"]));
    for option in ["--output", "--format", "--quiet", "--verbose", "--force"] {
        assert!(evaluate_help.contains(option), "evaluate lists {option}");
    }
    let refused = apsis(dir.path(), &["data", "status", "-o", "x"]);
    assert_eq!(refused.status.code(), Some(2));
    let json = apsis(dir.path(), &["data", "status", "--format", "json"]);
    assert!(json.status.success(), "{}", stderr(&json));
    serde_json::from_str::<serde_json::Value>(&stdout(&json)).expect("data status as JSON");
}
