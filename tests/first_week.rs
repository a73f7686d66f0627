//! Issue 28, items 1-7: the bugs a new user met in the first week, each re-run
//! here with its command, exit code and message, through the real binary in a
//! temporary folder.

mod common;

use std::path::Path;

use common::{apsis, stderr, write_problem};

/// Table 2's problem with another name and the start orbit moved to `start_km`
/// (mean perigee = apogee), the burns unchanged: from 563 x 563 km, burn 3 is a PR
/// to 526 km, below the orbit it starts from.
fn table2_from(start_km: f64, name: &str) -> String {
    let text = std::fs::read_to_string(common::problem("fermi-2022-table2.toml")).unwrap();
    let text = text
        .replace(
            "name = \"fermi-2022-table2\"",
            &format!("name = \"{name}\""),
        )
        .replace(
            "perigee_alt_km = 506.0\napogee_alt_km = 526.0",
            &format!("perigee_alt_km = {start_km}\napogee_alt_km = {start_km}"),
        );
    assert!(text.contains(&format!("perigee_alt_km = {start_km}")));
    text
}

fn files_in(dir: &Path) -> usize {
    std::fs::read_dir(dir).map(|d| d.count()).unwrap_or(0)
}

/// Item 1: a burn whose goal lies the other way is refused before any burn is
/// flown, the same in evaluate, eol, optimize and the campaign Monte Carlo: exit 2,
/// naming `campaign.burns[2]`, its goal and the orbit it would start from, and
/// nothing written. On main, evaluate flew burn 3 for 1363 s the wrong way and
/// exited 2 naming no key after writing 8 files, eol exited 1, optimize exited 2
/// after 31 s leaving 13 files.
#[test]
fn a_wrong_way_burn_is_refused_alike_by_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_problem(
        dir.path(),
        "wrong-way.toml",
        &table2_from(563.0, "wrong-way"),
    );
    for cmd in [
        &["evaluate"][..],
        &["eol"],
        &["optimize"],
        &["montecarlo", "--campaign"],
    ] {
        let out = dir.path().join(format!("out-{}", cmd[0]));
        let mut args: Vec<&str> = cmd.to_vec();
        args.extend([file.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let o = apsis(dir.path(), &args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{cmd:?}: {err}");
        for want in [
            "wrong-way.toml",
            "campaign.burns[2].perigee_alt_km",
            "= 526",
            "PR",
            "cannot lower the perigee",
            "x 5",
            "nothing was flown",
        ] {
            assert!(err.contains(want), "{cmd:?}: `{want}` missing from: {err}");
        }
        assert_eq!(files_in(&out), 0, "{cmd:?} wrote into {}", out.display());
    }
}

/// A one-burn operations plan from the Appendix A state (8x8 field, no drag): an AR
/// burn of 10 s at `ignition`.
fn late_plan(ignition: &str) -> String {
    format!(
        r#"{spacecraft}
dry_mass_kg = 4002.5

[initial_state]
epoch = "07 Aug 2022 04:36:09.000"
position_km = [-1368.95, -6097.89, 2910.01]
velocity_kms = [7.46047, -1.35143, 0.685633]

[force_model]
gravity = {{ degree = 8, order = 8 }}

[propulsion]
jets_firing = 10
[propulsion.tank]
fuel_mass_kg = 353.5
pressure_kpa = 2005.0
volume_m3 = 0.75
fuel_density_kg_m3 = 1004.0
[propulsion.thruster]
model = "gmat_polynomial"
thrust_coefficients = [26.4]
isp_coefficients = [221.11]

[campaign]
include_eol = false
band = {{ min_alt_km = 400.0, max_alt_km = 700.0 }}

[[campaign.burns]]
type = "AR"
ignition_epoch = "{ignition}"
duration_s = 10.0
"#,
        spacecraft = common::FERMI_SPACECRAFT_TOML
    )
}

/// Item 3: a fixed-epoch burn after the end of the Earth-orientation data is refused
/// (exit 2) before any coast, naming the data's end; on main the run coasted for over
/// 550 s with no message.
#[test]
fn a_fixed_epoch_burn_past_the_data_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    for (i, ignition) in ["2028-01-01T00:00:00 UTC", "2042-06-01T00:00:00 UTC"]
        .iter()
        .enumerate()
    {
        let text = late_plan(ignition);
        let file = write_problem(dir.path(), &format!("late{i}.toml"), &text);
        let out = dir.path().join(format!("late{i}"));
        let o = apsis(
            dir.path(),
            &[
                "evaluate",
                file.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
            ],
        );
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{ignition}: {err}");
        assert!(err.contains(&format!("late{i}.toml")), "{err}");
        assert!(
            err.contains("EOP") && err.contains("outside the coverage"),
            "{ignition}: the data's end is not named: {err}"
        );
        assert!(
            err.contains("campaign.burns[0].ignition_epoch"),
            "{ignition}: the key is not named: {err}"
        );
        assert_eq!(files_in(&out), 0);
    }
}

/// Item 2: two well-formed operations-plan burns (`ignition_epoch`, 1 h 49 min apart,
/// inside the default one-day checkout) are no failure: exit 0 and no violation. On
/// main: exit 1, "VIOLATION burn 1: goal: fixed-epoch" and a checkout violation the
/// docs exempt such burns from.
#[test]
fn a_fixed_epoch_plan_is_not_a_failure() {
    let dir = tempfile::tempdir().unwrap();
    let text = late_plan("2022-08-07T05:11:09 UTC")
        + "\n[[campaign.burns]]\ntype = \"AR\"\nignition_epoch = \"2022-08-07T07:00:00 UTC\"\nduration_s = 20.0\n";
    let file = write_problem(dir.path(), "plan.toml", &text);
    let o = apsis(
        dir.path(),
        &["evaluate", file.to_str().unwrap(), "-o", "plan-out"],
    );
    let out = common::stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{out}{}", stderr(&o));
    assert!(!out.contains("VIOLATION"), "{out}");
    assert_eq!(out.matches("fixed-epoch").count(), 2, "{out}");
}

/// The Appendix A propagation problem with `edit` applied to its text.
fn appendix_a_with(edit: impl Fn(String) -> String) -> String {
    let text = std::fs::read_to_string(common::problem("fermi-2022-appendix-a.toml")).unwrap();
    let edited = edit(text.clone());
    assert_ne!(edited, text, "the edit must change the problem");
    edited
}

fn run_propagate(dir: &Path, name: &str, text: &[u8]) -> (Option<i32>, String, std::path::PathBuf) {
    let file = dir.join(name);
    std::fs::write(&file, text).unwrap();
    let out = dir.join(format!("{name}.out"));
    let o = apsis(
        dir,
        &[
            "propagate",
            file.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ],
    );
    (o.status.code(), stderr(&o), out)
}

/// Item 5: sizes no user means are refused before any work, naming the key and the
/// cap (a 50 MB description copied into every report, 1.16 million burns, a 1 ms
/// step over an hour: 1.1 GB on main).
#[test]
fn absurd_sizes_are_refused_with_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let long = "x".repeat(20_000);
    let text =
        appendix_a_with(|t| t.replacen("description = \"", &format!("description = \"{long}"), 1));
    let (code, err, out) = run_propagate(dir.path(), "long.toml", text.as_bytes());
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("`description`") && err.contains("10000"),
        "{err}"
    );
    assert_eq!(files_in(&out), 0);
    let text = appendix_a_with(|t| t.replace("output_step_s = 60.0", "output_step_s = 0.001"));
    let (code, err, _) = run_propagate(dir.path(), "step.toml", text.as_bytes());
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("propagate.output_step_s") && err.contains("1e6"),
        "{err}"
    );
    let mut burns = table2_from(506.0, "many-burns");
    for _ in 0..1001 {
        burns.push_str("\n[[campaign.burns]]\ntype = \"PR\"\nduration_s = 0.1\n");
    }
    let file = write_problem(dir.path(), "many.toml", &burns);
    let o = apsis(
        dir.path(),
        &["evaluate", file.to_str().unwrap(), "-o", "many-out"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("campaign.burns") && stderr(&o).contains("1000"),
        "{}",
        stderr(&o)
    );
}

/// Item 5: a plot draws at most `MAX_PLOT_POINTS` (4000) points per series however
/// fine the ephemeris: a 1 s step over 3 h (10801 samples) gives two mean-altitude
/// lines of at most 4001 points each. On main every sample was drawn (a 54 MB SVG for
/// a 1 ms step over an hour).
#[test]
fn plots_are_thinned() {
    let dir = tempfile::tempdir().unwrap();
    let text = appendix_a_with(|t| {
        t.replace("output_step_s = 60.0", "output_step_s = 1.0")
            .replace(
                "end_epoch = \"2022-08-08T10:36:09.000\"",
                "end_epoch = \"2022-08-07T07:36:09.000\"",
            )
            .replace(
                "gravity = { degree = 70, order = 70 }",
                "gravity = { degree = 4, order = 4 }",
            )
    });
    let (code, err, out) = run_propagate(dir.path(), "fine.toml", text.as_bytes());
    assert_eq!(code, Some(0), "{err}");
    let csv = std::fs::read_to_string(out.join("ephemeris.csv")).unwrap();
    assert!(
        csv.lines().count() > 10_000,
        "the ephemeris keeps every sample"
    );
    let svg = std::fs::read_to_string(out.join("altitude.svg")).unwrap();
    let points: usize = svg
        .split("points=\"")
        .skip(1)
        .map(|p| p.split('"').next().unwrap_or("").split_whitespace().count())
        .sum();
    assert!(points <= 2 * 4001 + 100, "{points} points drawn");
}

/// Item 6: messages name the user's key, path and range.
#[test]
fn messages_name_the_key_the_user_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let degree = |v: &str| {
        appendix_a_with(|t| {
            t.replace(
                "degree = 70, order = 70",
                &format!("degree = {v}, order = 70"),
            )
        })
    };
    // A type error: the key path and the range ("expected usize" said neither).
    let (code, err, _) = run_propagate(dir.path(), "inf.toml", degree("inf").as_bytes());
    assert_eq!(code, Some(2));
    assert!(
        err.contains("force_model.gravity.degree") && err.contains("[0, 360]"),
        "{err}"
    );
    // 1e308 is not spelt out in 309 digits.
    let (code, err, _) = run_propagate(dir.path(), "huge.toml", degree("1e308").as_bytes());
    assert_eq!(code, Some(2));
    assert!(
        err.contains("1e308") && !err.contains("0000000000"),
        "{err}"
    );
    // A burn's duration of the wrong type names the burn.
    let t2 = std::fs::read_to_string(common::problem("fermi-2022-table2.toml")).unwrap();
    let file = write_problem(
        dir.path(),
        "dur.toml",
        &t2.replace("duration_s = 20.0", "duration_s = \"20\""),
    );
    let o = apsis(
        dir.path(),
        &["evaluate", file.to_str().unwrap(), "-o", "dur-out"],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("campaign.burns[1].duration_s"),
        "{}",
        stderr(&o)
    );
    // A state whose orbit dips below the ground names the input it came from.
    let text = appendix_a_with(|t| {
        t.replace(
            "velocity_kms = [7.46047, -1.35143, 0.685633]",
            "velocity_kms = [1.46047, -1.35143, -0.685633]",
        )
    });
    let (code, err, _) = run_propagate(dir.path(), "low.toml", text.as_bytes());
    assert_eq!(code, Some(2));
    assert!(err.contains("initial_state.velocity_kms"), "{err}");
    // A thruster whose Isp empties the tank in no time is blamed, not the burn.
    let file = write_problem(
        dir.path(),
        "isp.toml",
        &t2.replace("isp_s = 221.11 ", "isp_s = 1e-308 "),
    );
    let o = apsis(
        dir.path(),
        &["evaluate", file.to_str().unwrap(), "-o", "isp-out"],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("propulsion.thruster") && !stderr(&o).contains("burns[0].duration_s"),
        "{}",
        stderr(&o)
    );
    // Not UTF-8: the line and byte offset of the bad byte.
    let mut bytes = b"name = \"caf".to_vec();
    bytes.extend([0xe9, b'"', b'\n']);
    let text = std::fs::read_to_string(common::problem("fermi-2022-appendix-a.toml")).unwrap();
    bytes.extend(
        text.lines()
            .skip(1)
            .collect::<Vec<_>>()
            .join("\n")
            .as_bytes(),
    );
    let (code, err, _) = run_propagate(dir.path(), "latin1.toml", &bytes);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("latin1.toml:1") && err.contains("byte offset 11"),
        "{err}"
    );
    // A space-weather file that fails names the problem file and its key.
    std::fs::write(dir.path().join("sw.txt"), "garbage\n").unwrap();
    let text = appendix_a_with(|t| {
        t.replace(
            "space_weather = \"constant\", f107 = 150.0, f107a = 150.0, kp = 3.0",
            "space_weather = \"cssi\", space_weather_file = \"sw.txt\"",
        )
    });
    let (code, err, _) = run_propagate(dir.path(), "sw.toml", text.as_bytes());
    assert_eq!(code, Some(2));
    assert!(
        err.contains("sw.toml") && err.contains("force_model.drag.space_weather_file"),
        "{err}"
    );
}

/// Item 7: an output folder that cannot be written is found before the computation
/// (here before the models load: the run would be refused for its data span, and on
/// main that was the message, the folder being found only after a whole run), and
/// `data status` exits non-zero on a broken file (it exited 0).
#[test]
fn small_ones_output_folder_and_data_status() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("plain"), "a file, not a folder").unwrap();
    let text = appendix_a_with(|t| {
        t.replace(
            "end_epoch = \"2022-08-08T10:36:09.000\"",
            "end_epoch = \"2029-08-08T10:36:09.000\"",
        )
        .replace("output_step_s = 60.0", "output_step_s = 3600.0")
    });
    let file = write_problem(dir.path(), "late.toml", &text);
    let o = apsis(
        dir.path(),
        &["propagate", file.to_str().unwrap(), "-o", "plain/out"],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("plain/out") && !stderr(&o).contains("coverage"),
        "{}",
        stderr(&o)
    );
    let data = dir.path().join("data");
    std::fs::create_dir(&data).unwrap();
    std::fs::write(data.join("SW-All.csv"), "not a space-weather file\n").unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_apsis"))
        .args(["data", "status"])
        .env("APSIS_DATA_DIR", &data)
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("SW-All.csv"), "{}", stderr(&o));
}
