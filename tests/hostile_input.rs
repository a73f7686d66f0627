//! Hostile input (issue 7): malformed problem and data files run through the built
//! `apsis` binary. Every case must be refused with exit code 2 (bad input, see
//! `src/cli/mod.rs`), an error on stderr that names what is wrong (the problem or
//! data file, the field and the value), no panic, and no output folder.
//!
//! Each malformed file is a small edit of a known-good base document. The edit
//! helper fails the test if the text it replaces is absent, so a case can never
//! silently run the unmodified base. The base documents themselves are run once
//! (`bases_are_accepted`) so that every refusal below is due to its edit alone.
//!
//! The accepted cases are kept fast: 8x8 gravity, a 10-minute span, a burn four
//! minutes after the initial epoch.

mod common;

use std::path::Path;

use common::{apsis, root, stderr, write_problem};

/// A 10-minute propagation of the Appendix A state with 8x8 gravity.
const PROPAGATE: &str = r#"name = "hostile"
[spacecraft]
total_mass_kg = 4356.0
cd = 2.1
drag_area_m2 = 14.18
cr = 0.75
srp_area_m2 = 14.18

[initial_state]
epoch = "07 Aug 2022 04:36:09.000"
position_km = [-1368.95, -6097.89, 2910.01]
velocity_kms = [7.46047, -1.35143, 0.685633]

[force_model]
gravity = { degree = 8, order = 8 }

[propagate]
duration_s = 600.0
"#;

/// The Cartesian initial state of [`PROPAGATE`].
const CARTESIAN: &str =
    "position_km = [-1368.95, -6097.89, 2910.01]\nvelocity_kms = [7.46047, -1.35143, 0.685633]\n";

/// The spacecraft, state and force model of [`PROPAGATE`] with the Table 1
/// propulsion system, for `apsis target` (appended after the base without its
/// `[propagate]` table).
const PROPULSION: &str = r#"
[propulsion]
jets_firing = 10
thrust_scale_factor = 0.928

[propulsion.tank]
fuel_mass_kg = 353.5
pressure_kpa = 2005.0
volume_m3 = 0.75
fuel_density_kg_m3 = 1260.0

[propulsion.thruster]
model = "gmat_polynomial"
thrust_coefficients = [26.4]
isp_coefficients = [221.11]
"#;

const TARGET: &str = r#"
[target]
burn_epoch = "07 Aug 2022 04:40:09.000"
burn_type = "PR"
goal_epoch = "burn-end"
goals = [ { sma_km = 6917.0, tolerance = 5.0 } ]
"#;

const CAMPAIGN: &str = r#"
[campaign]
checkout_interval_s = 0.0
[[campaign.burns]]
type = "PR"
duration_s = 10.0
[[campaign.burns]]
type = "AR"
apogee_alt_km = 563.0

[eol]
perigee_steps_km = [350.0, 250.0, 150.0, 50.0]
orbits_between_burns = 3.0
"#;

fn propagate_base() -> String {
    PROPAGATE.to_string()
}

fn without_propagate() -> String {
    let cut = PROPAGATE.find("[propagate]").expect("base has [propagate]");
    PROPAGATE[..cut].to_string()
}

fn target_base() -> String {
    format!("{}{PROPULSION}{TARGET}", without_propagate())
}

fn campaign_base() -> String {
    format!("{}{PROPULSION}{CAMPAIGN}", without_propagate())
}

/// `base` with `from` replaced by `to`; panics if `from` is not in `base`.
fn edit(base: &str, from: &str, to: &str) -> String {
    assert!(
        base.contains(from),
        "test bug: `{from}` not in the base text"
    );
    base.replacen(from, to, 1)
}

/// A malformed input, the subcommand it is given to and what the error must say.
struct Case {
    name: &'static str,
    subcommand: &'static str,
    text: String,
    /// Fragments that must all appear on stderr.
    expect: Vec<&'static str>,
}

fn case(
    name: &'static str,
    subcommand: &'static str,
    text: String,
    expect: &[&'static str],
) -> Case {
    Case {
        name,
        subcommand,
        text,
        expect: expect.to_vec(),
    }
}

/// Run one case in a fresh folder (where `files` are written first); returns a
/// description of what went wrong, if anything.
fn check(c: &Case, files: &[(&str, &[u8])]) -> Option<String> {
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes) in files {
        std::fs::write(dir.path().join(name), bytes).unwrap();
    }
    let p = write_problem(dir.path(), "bad.toml", &c.text);
    let out = apsis(
        dir.path(),
        &[c.subcommand, p.to_str().unwrap(), "--output", "out"],
    );
    let err = stderr(&out);
    let mut problems = Vec::new();
    if out.status.code() != Some(2) {
        problems.push(format!("exit code {:?}, expected 2", out.status.code()));
    }
    if err.contains("panicked") {
        problems.push("panicked".into());
    }
    if !err.starts_with("error: ") {
        problems.push("stderr does not start with `error: `".into());
    }
    for e in &c.expect {
        if !err.contains(e) {
            problems.push(format!("missing `{e}`"));
        }
    }
    if dir.path().join("out").exists() {
        problems.push("wrote an output folder".into());
    }
    (!problems.is_empty()).then(|| format!("{}: {} -- stderr: {err}", c.name, problems.join("; ")))
}

/// Run every case and fail once, listing every case that was not refused properly.
fn refuse_all(cases: &[Case]) {
    refuse_all_with_files(cases, &[]);
}

fn refuse_all_with_files(cases: &[Case], files: &[(&str, &[u8])]) {
    let failures: Vec<String> = cases.iter().filter_map(|c| check(c, files)).collect();
    assert!(
        failures.is_empty(),
        "{} of {} cases not refused as expected:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]
fn bases_are_accepted() {
    for (subcommand, text) in [("propagate", propagate_base()), ("target", target_base())] {
        let dir = tempfile::tempdir().unwrap();
        let p = write_problem(dir.path(), "good.toml", &text);
        let out = apsis(
            dir.path(),
            &[
                subcommand,
                p.to_str().unwrap(),
                "--output",
                "out",
                "--quiet",
            ],
        );
        assert_eq!(
            out.status.code(),
            Some(0),
            "{subcommand} base refused: {}",
            stderr(&out)
        );
    }
    // The campaign base is only parsed here (a campaign run takes minutes): adding
    // its tables to the propagation base must not make the file invalid.
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "{}{}",
        campaign_base(),
        "\n[propagate]\nduration_s = 60.0\n"
    );
    let p = write_problem(dir.path(), "good.toml", &text);
    let out = apsis(
        dir.path(),
        &[
            "propagate",
            p.to_str().unwrap(),
            "--output",
            "out",
            "--quiet",
        ],
    );
    assert_eq!(
        out.status.code(),
        Some(0),
        "campaign base: {}",
        stderr(&out)
    );
}

#[test]
fn bundled_problems_pass_validation() {
    // Every check added for hostile input must still accept the shipped problems.
    let dir = root().join("problems");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            apsis::schema::problem::Problem::from_file(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            n += 1;
        }
    }
    assert!(n >= 5, "only {n} bundled problems found");
}

#[test]
fn wrong_types_and_syntax() {
    let b = propagate_base();
    refuse_all(&[
        case(
            "string for a number",
            "propagate",
            edit(&b, "total_mass_kg = 4356.0", "total_mass_kg = \"4356\""),
            &["bad.toml:3:", "invalid type: string \"4356\", expected f64"],
        ),
        case(
            "position of length 2",
            "propagate",
            edit(&b, "[-1368.95, -6097.89, 2910.01]", "[-1368.95, -6097.89]"),
            &["bad.toml:11:", "must be an array of exactly 3 numbers"],
        ),
        case(
            "negative integer degree",
            "propagate",
            edit(&b, "degree = 8,", "degree = -8,"),
            &["bad.toml:15:", "expected usize"],
        ),
        case(
            "epoch given as a TOML date-time, not a string",
            "propagate",
            edit(
                &b,
                "epoch = \"07 Aug 2022 04:36:09.000\"",
                "epoch = 2022-08-07T04:36:09",
            ),
            &["bad.toml:10:", "expected a string"],
        ),
        case(
            "unclosed inline table",
            "propagate",
            edit(&b, "order = 8 }", "order = 8"),
            &["bad.toml:15:", "invalid inline table"],
        ),
        case(
            "duplicate key",
            "propagate",
            edit(&b, "cd = 2.1", "cd = 2.1\ncd = 2.2"),
            &["bad.toml:5:", "duplicate key `cd`"],
        ),
        case(
            "empty file",
            "propagate",
            String::new(),
            &["bad.toml:1:", "missing field `spacecraft`"],
        ),
    ]);
}

#[test]
fn non_utf8_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    std::fs::write(&p, b"name = \"\xff\xfe\"\n").unwrap();
    let out = apsis(dir.path(), &["propagate", p.to_str().unwrap(), "-o", "out"]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(err.contains("bad.toml") && err.contains("UTF-8"), "{err}");
    assert!(!dir.path().join("out").exists());
}

#[test]
fn unknown_keys_in_every_table() {
    let p = propagate_base();
    let t = target_base();
    let c = campaign_base();
    refuse_all(&[
        case(
            "top level",
            "propagate",
            edit(&p, "name = \"hostile\"", "name = \"hostile\"\nnmae = \"x\""),
            &["bad.toml:2:", "unknown field `nmae`"],
        ),
        case(
            "spacecraft",
            "propagate",
            edit(&p, "cd = 2.1", "cd = 2.1\nmass = 3.0"),
            &["bad.toml:5:", "unknown field `mass`"],
        ),
        case(
            "initial_state",
            "propagate",
            edit(&p, "position_km =", "epoc = 1\nposition_km ="),
            &["bad.toml:11:", "unknown field `epoc`"],
        ),
        case(
            "force_model",
            "propagate",
            edit(&p, "[propagate]", "third_body = [\"Sun\"]\n[propagate]"),
            &["unknown field `third_body`"],
        ),
        case(
            "force_model.gravity",
            "propagate",
            edit(&p, "order = 8 }", "order = 8, model = \"EGM96\" }"),
            &["bad.toml:15:", "unknown field `model`"],
        ),
        case(
            "force_model.drag",
            "propagate",
            edit(
                &p,
                "[propagate]",
                "drag = { model = \"jacchia-roberts\", f10 = 100.0 }\n[propagate]",
            ),
            &["unknown field `f10`"],
        ),
        case(
            "force_model.srp",
            "propagate",
            edit(&p, "[propagate]", "srp = { flux = 1370.0 }\n[propagate]"),
            &["unknown field `flux`"],
        ),
        case(
            "integrator",
            "propagate",
            edit(&p, "[propagate]", "[integrator]\nrtol = 1e-10\n[propagate]"),
            &["unknown field `rtol`"],
        ),
        case(
            "propagate",
            "propagate",
            edit(
                &p,
                "duration_s = 600.0",
                "duration_s = 600.0\nstep_s = 60.0",
            ),
            &["bad.toml:19:", "unknown field `step_s`"],
        ),
        case(
            "propulsion",
            "target",
            edit(&t, "jets_firing = 10", "jets_firing = 10\njets = 12"),
            &["unknown field `jets`"],
        ),
        case(
            "propulsion.tank",
            "target",
            edit(&t, "volume_m3 = 0.75", "volume_m3 = 0.75\nvolume = 1.0"),
            &["unknown field `volume`"],
        ),
        case(
            "propulsion.thruster",
            "target",
            edit(
                &t,
                "isp_coefficients = [221.11]",
                "isp_coefficients = [221.11]\nisp_s = 220.0",
            ),
            &["unknown field `isp_s`"],
        ),
        case(
            "target",
            "target",
            edit(
                &t,
                "burn_type = \"PR\"",
                "burn_type = \"PR\"\nburn_typ = \"PR\"",
            ),
            &["unknown field `burn_typ`"],
        ),
        case(
            "target.goals[0]",
            "target",
            edit(&t, "{ sma_km = 6917.0,", "{ sma = 6917.0,"),
            &["unknown field `sma`"],
        ),
        case(
            "target.corrector",
            "target",
            format!("{t}[target.corrector]\nmax_iter = 3\n"),
            &["unknown field `max_iter`"],
        ),
        case(
            "campaign",
            "evaluate",
            edit(
                &c,
                "checkout_interval_s = 0.0",
                "checkout_interval_s = 0.0\ncheckout_s = 1.0",
            ),
            &["unknown field `checkout_s`"],
        ),
        case(
            "campaign.burns[0]",
            "evaluate",
            edit(&c, "duration_s = 10.0", "duration_s = 10.0\nthrottle = 0.5"),
            &["unknown field `throttle`"],
        ),
        case(
            "campaign.band",
            "evaluate",
            edit(
                &c,
                "checkout_interval_s = 0.0",
                "checkout_interval_s = 0.0\nband = { min = 400.0 }",
            ),
            &["unknown field `min`"],
        ),
        case(
            "eol",
            "eol",
            edit(
                &c,
                "orbits_between_burns = 3.0",
                "orbits_between_burns = 3.0\nreserve_kg = 9.0",
            ),
            &["unknown field `reserve_kg`"],
        ),
        case(
            "montecarlo",
            "propagate",
            format!("{p}[montecarlo]\ntrails = 100\n"),
            &["bad.toml", "montecarlo", "unknown field `trails`"],
        ),
    ]);
}

#[test]
fn missing_required_fields() {
    let p = propagate_base();
    let t = target_base();
    refuse_all(&[
        case(
            "spacecraft.cd",
            "propagate",
            edit(&p, "cd = 2.1\n", ""),
            &["bad.toml:2:", "missing field `cd`"],
        ),
        case(
            "force_model.gravity",
            "propagate",
            edit(&p, "gravity = { degree = 8, order = 8 }\n", ""),
            &["missing field `gravity`"],
        ),
        case(
            "initial_state velocity without position",
            "propagate",
            edit(&p, "position_km = [-1368.95, -6097.89, 2910.01]\n", ""),
            &["bad.toml", "initial_state", "0 state forms"],
        ),
        case(
            "[propagate] with neither end_epoch nor duration_s",
            "propagate",
            edit(&p, "duration_s = 600.0", "output_step_s = 60.0"),
            &["bad.toml", "give exactly one of end_epoch and duration_s"],
        ),
        case(
            "propulsion.tank.volume_m3",
            "target",
            edit(&t, "volume_m3 = 0.75\n", ""),
            &["missing field `volume_m3`"],
        ),
        case(
            "target.goals",
            "target",
            edit(&t, "goals = [ { sma_km = 6917.0, tolerance = 5.0 } ]\n", ""),
            &["missing field `goals`"],
        ),
        case(
            "[propulsion] for apsis target",
            "target",
            edit(&t, PROPULSION, ""),
            &["bad.toml", "`propulsion`", "needs a [propulsion] table"],
        ),
        case(
            "a campaign burn with neither goal nor duration",
            "evaluate",
            edit(&campaign_base(), "apogee_alt_km = 563.0\n", ""),
            &[
                "bad.toml",
                "campaign.burns[1].apogee_alt_km",
                "give apogee_alt_km or duration_s",
            ],
        ),
        case(
            "a campaign without burns",
            "evaluate",
            format!(
                "{}{PROPULSION}[campaign]\nburns = []\n",
                without_propagate()
            ),
            &["bad.toml", "campaign.burns", "give at least one burn"],
        ),
    ]);
}

#[test]
fn nan_and_infinite_numbers() {
    let p = propagate_base();
    let t = target_base();
    let c = campaign_base();
    refuse_all(&[
        case(
            "spacecraft.cd = inf",
            "propagate",
            edit(&p, "cd = 2.1", "cd = inf"),
            &["bad.toml", "spacecraft.cd", "inf", "finite"],
        ),
        case(
            "initial_state.velocity_kms[0] = nan",
            "propagate",
            edit(&p, "7.46047", "nan"),
            &["bad.toml", "initial_state.velocity_kms[0]", "NaN", "finite"],
        ),
        case(
            "position whose length overflows",
            "propagate",
            edit(&p, "[-1368.95, -6097.89, 2910.01]", "[1e308, 1e308, 0.0]"),
            &["bad.toml", "initial_state.position_km", "finite number in"],
        ),
        case(
            "integrator.max_step_s = nan",
            "propagate",
            edit(
                &p,
                "[propagate]",
                "[integrator]\nmax_step_s = nan\n[propagate]",
            ),
            &["bad.toml", "integrator.max_step_s", "NaN"],
        ),
        case(
            "force_model.drag.f107a = nan",
            "propagate",
            edit(
                &p,
                "[propagate]",
                "drag = { model = \"jacchia-roberts\", f107a = nan }\n[propagate]",
            ),
            &["bad.toml", "force_model.drag.f107a", "NaN"],
        ),
        case(
            "force_model.srp.flux_w_m2 = -inf",
            "propagate",
            edit(&p, "[propagate]", "srp = { flux_w_m2 = -inf }\n[propagate]"),
            &["bad.toml", "force_model.srp.flux_w_m2", "-inf"],
        ),
        case(
            "propulsion.thrust_scale_factor = nan",
            "target",
            edit(
                &t,
                "thrust_scale_factor = 0.928",
                "thrust_scale_factor = nan",
            ),
            &["bad.toml", "propulsion.thrust_scale_factor", "NaN"],
        ),
        case(
            "propulsion.tank.volume_m3 = inf",
            "target",
            edit(&t, "volume_m3 = 0.75", "volume_m3 = inf"),
            &["bad.toml", "propulsion.tank.volume_m3", "inf"],
        ),
        case(
            "target goal = nan",
            "target",
            edit(&t, "sma_km = 6917.0", "sma_km = nan"),
            &["bad.toml", "target.goals[0].sma_km", "NaN"],
        ),
        case(
            "campaign goal = nan",
            "evaluate",
            edit(&c, "apogee_alt_km = 563.0", "apogee_alt_km = nan"),
            &["bad.toml", "campaign.burns[1].apogee_alt_km", "NaN"],
        ),
        case(
            "eol.fuel_kg = inf",
            "eol",
            edit(
                &c,
                "orbits_between_burns = 3.0",
                "orbits_between_burns = 3.0\nfuel_kg = inf",
            ),
            &["bad.toml", "eol.fuel_kg", "inf"],
        ),
        case(
            "eol.targeter.fd_step_s = nan",
            "eol",
            edit(
                &c,
                "orbits_between_burns = 3.0",
                "orbits_between_burns = 3.0\ntargeter = { fd_step_s = nan }",
            ),
            &["bad.toml", "eol.targeter.fd_step_s", "NaN"],
        ),
    ]);
}

#[test]
fn negative_and_zero_quantities() {
    let p = propagate_base();
    let t = target_base();
    let c = campaign_base();
    refuse_all(&[
        case(
            "negative total mass",
            "propagate",
            edit(&p, "total_mass_kg = 4356.0", "total_mass_kg = -5.0"),
            &[
                "bad.toml",
                "spacecraft.total_mass_kg",
                "-5",
                "allowed range (0, 4000000] kg",
            ],
        ),
        case(
            "negative drag area",
            "propagate",
            edit(&p, "drag_area_m2 = 14.18", "drag_area_m2 = -1.0"),
            &[
                "bad.toml",
                "spacecraft.drag_area_m2",
                "-1",
                "allowed range [0, 5000] m^2",
            ],
        ),
        case(
            "negative duration",
            "propagate",
            edit(&p, "duration_s = 600.0", "duration_s = -600.0"),
            &[
                "bad.toml",
                "propagate.duration_s",
                "-600",
                "allowed range (0,",
            ],
        ),
        case(
            "negative relative tolerance",
            "propagate",
            edit(
                &p,
                "[propagate]",
                "[integrator]\nrel_tol = -1e-10\n[propagate]",
            ),
            &[
                "bad.toml",
                "integrator.rel_tol",
                "allowed range [1e-14, 0.001]",
            ],
        ),
        case(
            "zero absolute tolerance",
            "propagate",
            edit(
                &p,
                "[propagate]",
                "[integrator]\nabs_tol = 0.0\n[propagate]",
            ),
            &["bad.toml", "integrator.abs_tol", "allowed range [1e-15, 1]"],
        ),
        case(
            "relative tolerance of 10",
            "propagate",
            edit(
                &p,
                "[propagate]",
                "[integrator]\nrel_tol = 10.0\n[propagate]",
            ),
            &[
                "bad.toml",
                "integrator.rel_tol",
                "allowed range [1e-14, 0.001]",
            ],
        ),
        case(
            "output step that would need 8.6e10 samples",
            "propagate",
            edit(
                &p,
                "duration_s = 600.0",
                "duration_s = 86400.0\noutput_step_s = 1e-6",
            ),
            &["bad.toml", "propagate.output_step_s", "ephemeris samples"],
        ),
        case(
            "Kp above 9",
            "propagate",
            edit(
                &p,
                "[propagate]",
                "drag = { model = \"jacchia-roberts\", kp = 12.0 }\n[propagate]",
            ),
            &["bad.toml", "force_model.drag.kp", "12"],
        ),
        case(
            "negative fuel",
            "target",
            edit(&t, "fuel_mass_kg = 353.5", "fuel_mass_kg = -1.0"),
            &["bad.toml", "propulsion.tank.fuel_mass_kg", "-1"],
        ),
        case(
            "zero fuel density",
            "target",
            edit(
                &t,
                "fuel_density_kg_m3 = 1260.0",
                "fuel_density_kg_m3 = 0.0",
            ),
            &["bad.toml", "propulsion.tank.fuel_density_kg_m3", "0"],
        ),
        case(
            "no jets firing",
            "target",
            edit(&t, "jets_firing = 10", "jets_firing = 0"),
            &["bad.toml", "propulsion.jets_firing", "at least one jet"],
        ),
        case(
            "duty cycle above 1",
            "target",
            edit(&t, "jets_firing = 10", "jets_firing = 10\nduty_cycle = 1.5"),
            &["bad.toml", "propulsion.duty_cycle", "1.5", "(0, 1]"],
        ),
        case(
            "zero Isp",
            "target",
            edit(
                &t,
                "isp_coefficients = [221.11]",
                "isp_coefficients = [0.0]",
            ),
            &["bad.toml", "Isp 0 s"],
        ),
        case(
            "17 thrust coefficients",
            "target",
            edit(
                &t,
                "thrust_coefficients = [26.4]",
                "thrust_coefficients = [26.4, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]",
            ),
            &[
                "bad.toml",
                "propulsion.thruster.thrust_coefficients",
                "17 entries",
            ],
        ),
        case(
            "goal tolerance of zero",
            "target",
            edit(&t, "tolerance = 5.0", "tolerance = 0.0"),
            &[
                "bad.toml",
                "target.goals[0].tolerance",
                "allowed range (0, 1000] km",
            ],
        ),
        case(
            "negative corrector finite-difference step",
            "target",
            format!("{t}[target.corrector]\nfd_step_s = -0.1\n"),
            &["bad.toml", "target.corrector.fd_step_s", "-0.1"],
        ),
        case(
            "negative campaign burn duration",
            "evaluate",
            edit(&c, "duration_s = 10.0", "duration_s = -10.0"),
            &["bad.toml", "campaign.burns[0].duration_s", "-10"],
        ),
        case(
            "negative checkout interval",
            "evaluate",
            edit(
                &c,
                "checkout_interval_s = 0.0",
                "checkout_interval_s = -1.0",
            ),
            &["bad.toml", "campaign.checkout_interval_s", "-1"],
        ),
        case(
            "zero iteration limit of the campaign targeter",
            "evaluate",
            edit(
                &c,
                "checkout_interval_s = 0.0",
                "checkout_interval_s = 0.0\ntargeter = { max_iterations = 0 }",
            ),
            &["bad.toml", "campaign.targeter.max_iterations", "0"],
        ),
        case(
            "negative EOL reserve",
            "eol",
            edit(
                &c,
                "orbits_between_burns = 3.0",
                "orbits_between_burns = 3.0\nrequired_reserve_kg = -9.0",
            ),
            &["bad.toml", "eol.required_reserve_kg", "-9"],
        ),
        case(
            "EOL perigee steps increasing",
            "eol",
            edit(&c, "[350.0, 250.0, 150.0, 50.0]", "[350.0, 450.0]"),
            &[
                "bad.toml",
                "eol.perigee_steps_km[1]",
                "450",
                "strictly decreasing",
            ],
        ),
    ]);
}

#[test]
fn inconsistent_masses_and_orbits() {
    let p = propagate_base();
    let t = target_base();
    let kepler = |ecc: &str| {
        edit(
            &p,
            CARTESIAN,
            &format!(
                "[initial_state.keplerian]\nsma_km = 6900.0\necc = {ecc}\ninc_deg = 25.58\n\
                 raan_deg = 0.0\nargp_deg = 0.0\nta_deg = 0.0\n"
            ),
        )
    };
    refuse_all(&[
        case(
            "dry mass above total",
            "target",
            edit(&t, "cr = 0.75", "cr = 0.75\ndry_mass_kg = 5000.0"),
            &["bad.toml", "spacecraft.dry_mass_kg", "5000", "below total_mass_kg"],
        ),
        case(
            "dry mass disagreeing with the tank",
            "target",
            edit(&t, "cr = 0.75", "cr = 0.75\ndry_mass_kg = 4000.0"),
            &["bad.toml", "spacecraft.dry_mass_kg", "differs from propulsion.tank.fuel_mass_kg"],
        ),
        case(
            "fuel above the total mass",
            "target",
            edit(&t, "total_mass_kg = 4356.0", "total_mass_kg = 300.0"),
            &["bad.toml", "propulsion.tank.fuel_mass_kg", "below spacecraft.total_mass_kg"],
        ),
        case(
            // 1000 kg of 1260 kg/m^3 fuel is 0.794 m^3 in a 0.75 m^3 tank.
            "fuel exceeding the tank volume",
            "target",
            edit(&t, "fuel_mass_kg = 353.5", "fuel_mass_kg = 1000.0"),
            &["bad.toml", "propulsion.tank.fuel_mass_kg", "1000", "fills the 0.75 m^3 tank"],
        ),
        case(
            "reference temperature of 0 C",
            "target",
            edit(&t, "volume_m3 = 0.75", "volume_m3 = 0.75\nref_temperature_c = 0.0"),
            &["bad.toml", "propulsion.tank.ref_temperature_c"],
        ),
        case(
            "hyperbolic eccentricity",
            "propagate",
            kepler("1.2"),
            &["bad.toml", "initial_state.keplerian.ecc", "1.2"],
        ),
        case(
            "hyperbolic Cartesian state",
            "propagate",
            edit(&p, "[7.46047, -1.35143, 0.685633]", "[10.5, -3.5, 0.685633]"),
            &["bad.toml", "initial_state", "not a bound orbit"],
        ),
        case(
            "speed above escape at any altitude",
            "propagate",
            edit(&p, "7.46047", "12.0"),
            &["bad.toml", "initial_state.velocity_kms", "allowed range (0, 12] km/s"],
        ),
        case(
            "velocity in m/s",
            "propagate",
            edit(&p, "[7.46047, -1.35143, 0.685633]", "[7460.47, -1351.43, 685.633]"),
            &["bad.toml", "initial_state.velocity_kms", "in km/s, not m/s?"],
        ),
        case(
            "position in metres",
            "propagate",
            edit(&p, "[-1368.95, -6097.89, 2910.01]", "[-1368950.0, -6097890.0, 2910010.0]"),
            &["bad.toml", "initial_state.position_km", "in km, not m?"],
        ),
        case(
            "perigee below the surface",
            "propagate",
            kepler("0.2"),
            &["bad.toml", "initial_state", "below the Earth's surface"],
        ),
        case(
            "apogee below perigee",
            "propagate",
            edit(
                &p,
                CARTESIAN,
                "[initial_state.apsides]\nperigee_alt_km = 600.0\napogee_alt_km = 520.0\ninc_deg = 25.58\n",
            ),
            &["bad.toml", "initial_state.apsides.apogee_alt_km", "520"],
        ),
        case(
            "two state forms",
            "propagate",
            edit(
                &p,
                "[force_model]",
                "[initial_state.apsides]\nperigee_alt_km = 500.0\napogee_alt_km = 520.0\ninc_deg = 25.58\n[force_model]",
            ),
            &["bad.toml", "2 state forms"],
        ),
        case(
            // EME2000, GCRF, ITRF and TEME are read since issue 25; an ecliptic
            // frame is not, and the refusal names the ones that are.
            "frame apsis does not read",
            "propagate",
            edit(&p, "position_km =", "frame = \"MJ2000Ec\"\nposition_km ="),
            &["bad.toml", "initial_state.frame", "MJ2000Ec", "GCRF"],
        ),
        case(
            "third body listed twice",
            "propagate",
            edit(&p, "[propagate]", "third_bodies = [\"Sun\", \"Moon\", \"Sun\"]\n[propagate]"),
            &["bad.toml", "force_model.third_bodies", "listed twice"],
        ),
        case(
            "NaN inclination of an apsides state",
            "propagate",
            edit(
                &p,
                CARTESIAN,
                "[initial_state.apsides]\nperigee_alt_km = 500.0\napogee_alt_km = 520.0\ninc_deg = nan\n",
            ),
            &["bad.toml", "initial_state.apsides.inc_deg", "NaN"],
        ),
        case(
            "unknown third body",
            "propagate",
            edit(&p, "[propagate]", "third_bodies = [\"Jupiter\"]\n[propagate]"),
            &["bad.toml", "force_model.third_bodies", "Jupiter"],
        ),
        case(
            "campaign band upside down",
            "evaluate",
            edit(
                &campaign_base(),
                "checkout_interval_s = 0.0",
                "checkout_interval_s = 0.0\nband = { min_alt_km = 600.0, max_alt_km = 500.0 }",
            ),
            &["bad.toml", "campaign.band.max_alt_km", "500"],
        ),
    ]);
}

#[test]
fn bad_epochs() {
    let p = propagate_base();
    let t = target_base();
    refuse_all(&[
        case(
            "epoch that is not a date",
            "propagate",
            edit(&p, "07 Aug 2022 04:36:09.000", "yesterday"),
            &["bad.toml", "initial_state.epoch", "yesterday"],
        ),
        case(
            "30 February",
            "propagate",
            edit(&p, "07 Aug 2022 04:36:09.000", "2022-02-30T00:00:00"),
            &[
                "bad.toml",
                "initial_state.epoch",
                "not a valid calendar date",
            ],
        ),
        case(
            "unknown time scale suffix",
            "propagate",
            edit(&p, "04:36:09.000\"", "04:36:09.000 GPS2\""),
            &["bad.toml", "initial_state.epoch", "GPS2"],
        ),
        case(
            "end epoch before the start",
            "propagate",
            edit(
                &p,
                "duration_s = 600.0",
                "end_epoch = \"2022-08-06T00:00:00\"",
            ),
            &[
                "bad.toml",
                "propagate.end_epoch",
                "must follow initial_state.epoch",
            ],
        ),
        case(
            "both end epoch and duration",
            "propagate",
            edit(
                &p,
                "duration_s = 600.0",
                "duration_s = 600.0\nend_epoch = \"2022-08-08T00:00:00\"",
            ),
            &["bad.toml", "give exactly one of end_epoch and duration_s"],
        ),
        case(
            // The bundled IERS C04 extract covers 2019-12-01 to 2026-10-09.
            "epoch outside the EOP coverage (2030)",
            "propagate",
            edit(&p, "07 Aug 2022", "07 Aug 2030"),
            &[
                "bad.toml",
                "initial_state.epoch",
                "outside the coverage of EOP table",
                "2027-11-12",
            ],
        ),
        case(
            "epoch before the EOP coverage (1990)",
            "propagate",
            edit(&p, "07 Aug 2022", "07 Aug 1990"),
            &[
                "bad.toml",
                "initial_state.epoch",
                "outside the coverage of EOP table",
                "2019-12-01",
            ],
        ),
        case(
            "burn epoch before the initial state",
            "target",
            edit(&t, "07 Aug 2022 04:40:09.000", "2022-08-01T00:00:00"),
            &[
                "bad.toml",
                "target.burn_epoch",
                "precedes initial_state.epoch",
            ],
        ),
        case(
            "goal epoch before the burn",
            "target",
            edit(
                &t,
                "goal_epoch = \"burn-end\"",
                "goal_epoch = \"07 Aug 2022 04:30:00.000\"",
            ),
            &[
                "bad.toml",
                "target.goal_epoch",
                "must follow the burn epoch",
            ],
        ),
        case(
            "campaign not_before that is not a date",
            "evaluate",
            edit(
                &campaign_base(),
                "apogee_alt_km = 563.0",
                "apogee_alt_km = 563.0\nnot_before = \"soon\"",
            ),
            &["bad.toml", "campaign.burns[1].not_before", "soon"],
        ),
    ]);
}

#[test]
fn bad_directions_and_choices() {
    let t = target_base();
    refuse_all(&[
        case(
            "thrust direction of zero length",
            "target",
            edit(
                &t,
                "burn_type = \"PR\"",
                "direction = { frame = \"vnb\", vector = [0.0, 0.0, 0.0] }",
            ),
            &["bad.toml", "direction.vector", "[0, 0, 0]", "non-zero"],
        ),
        case(
            "thrust direction with a NaN",
            "target",
            edit(
                &t,
                "burn_type = \"PR\"",
                "direction = { frame = \"vnb\", vector = [nan, 1.0, 0.0] }",
            ),
            &["bad.toml", "direction.vector", "NaN"],
        ),
        case(
            "unknown direction frame",
            "target",
            edit(
                &t,
                "burn_type = \"PR\"",
                "direction = { frame = \"lvlh\", vector = [1.0, 0.0, 0.0] }",
            ),
            &["bad.toml", "unknown variant `lvlh`"],
        ),
        case(
            "both burn type and direction",
            "target",
            edit(
                &t,
                "burn_type = \"PR\"",
                "burn_type = \"PR\"\ndirection = { frame = \"vnb\", vector = [1.0, 0.0, 0.0] }",
            ),
            &["bad.toml", "target.direction", "not both"],
        ),
        case(
            "unknown burn type",
            "target",
            edit(&t, "burn_type = \"PR\"", "burn_type = \"XX\""),
            &["bad.toml", "unknown variant `XX`"],
        ),
        case(
            "goal with two element keys",
            "target",
            edit(&t, "{ sma_km = 6917.0,", "{ sma_km = 6917.0, ecc = 0.0,"),
            &["bad.toml", "target.goals[0]", "2 element keys"],
        ),
        case(
            "unknown atmosphere model",
            "propagate",
            edit(
                &propagate_base(),
                "[propagate]",
                "drag = { model = \"msis\" }\n[propagate]",
            ),
            &["bad.toml", "unknown variant `msis`"],
        ),
        case(
            "unknown thruster model",
            "target",
            edit(&t, "model = \"gmat_polynomial\"", "model = \"ion\""),
            &["bad.toml", "unknown variant `ion`"],
        ),
    ]);
}

#[test]
fn montecarlo_table_is_checked_at_parse_time() {
    let p = propagate_base();
    // Leading 2x2 minor 1 * 1 - 2 * 2 = -3 < 0: symmetric, positive diagonal, not
    // positive definite.
    let indefinite = "[[1.0, 2.0, 0, 0, 0, 0], [2.0, 1.0, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0], \
                      [0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1]]";
    refuse_all(&[
        case(
            "covariance not positive definite",
            "propagate",
            format!("{p}[montecarlo.initial_state]\ncovariance_km_kms = {indefinite}\n"),
            &[
                "bad.toml",
                "montecarlo.initial_state.covariance_km_kms",
                "not positive definite",
                "order 2",
            ],
        ),
        case(
            "covariance with 1 row",
            "propagate",
            format!("{p}[montecarlo.initial_state]\ncovariance_km_kms = [[1.0, 0, 0, 0, 0, 0]]\n"),
            &["bad.toml", "montecarlo", "invalid length 1"],
        ),
        case(
            "single-burn flow with 3 Newton steps",
            "propagate",
            format!("{p}[montecarlo.flow]\nretarget = \"newton\"\nnewton_steps = 3\n"),
            &["bad.toml", "montecarlo.flow", "newton_steps", "must be 1 or 2"],
        ),
        case(
            "campaign study thrust-scale sigma of 70 %",
            "propagate",
            format!("{}{CAMPAIGN}[propagate]\nduration_s = 60.0\n[montecarlo.thrust_scale]\nsigma_fraction = 0.7\n", without_propagate() + PROPULSION),
            &["bad.toml", "montecarlo.thrust_scale.sigma_fraction", "0.7"],
        ),
        case(
            "campaign study calibrating a burn that does not exist",
            "propagate",
            format!("{}{CAMPAIGN}[propagate]\nduration_s = 60.0\n[montecarlo.calibration]\nburns = [1, 5]\n", without_propagate() + PROPULSION),
            &["bad.toml", "montecarlo.calibration.burns[1]", "5"],
        ),
        case(
            "campaign study with a typo",
            "propagate",
            format!("{}{CAMPAIGN}[propagate]\nduration_s = 60.0\n[montecarlo]\neol = true\ntrails = 10\n", without_propagate() + PROPULSION),
            &["bad.toml", "montecarlo", "unknown field `trails`"],
        ),
        case(
            "pointing error of 45 deg",
            "propagate",
            format!("{p}[montecarlo.maneuver_direction]\nsigma_elevation_deg = 45.0\n"),
            &[
                "bad.toml",
                "montecarlo.maneuver_direction.sigma_elevation_deg",
                "45",
            ],
        ),
    ]);
}

/// The first `lines` lines of a bundled data file.
fn head_of(relative: &str, lines: usize) -> Vec<u8> {
    let text = std::fs::read_to_string(root().join("data").join(relative)).unwrap();
    let mut out: String = text.lines().take(lines).collect::<Vec<_>>().join("\n");
    out.push('\n');
    out.into_bytes()
}

#[test]
fn bad_data_files() {
    let p = propagate_base();
    let gravity = |file: &str| {
        edit(
            &p,
            "gravity = { degree = 8, order = 8 }",
            &format!("gravity = {{ file = \"{file}\", degree = 8, order = 8 }}"),
        )
    };
    let extra_force = |line: &str| edit(&p, "[propagate]", &format!("{line}\n[propagate]"));
    // The bundled EGM96 file with its coefficient rows cut after (5, 4).
    let truncated_gfc = head_of("gravity/EGM96_70.gfc", 40);
    let bad_number_gfc = edit(
        &std::fs::read_to_string(root().join("data/gravity/EGM96_70.gfc")).unwrap(),
        "0.202998882184e-05",
        "0.2029988x2184e-05",
    );
    let truncated_eop = {
        let mut t = head_of("eop/eopc04_20.2019-12-01_to_end.txt", 40);
        t.truncate(t.len() - 60); // cut the last row in the middle
        t
    };
    let truncated_cssi = head_of("space_weather/SW-2019-2026.txt", 100);
    let files: [(&str, &[u8]); 5] = [
        ("truncated.gfc", &truncated_gfc),
        ("bad_number.gfc", bad_number_gfc.as_bytes()),
        ("junk.gfc", b"this is not a gravity field\n"),
        ("truncated_eop.txt", &truncated_eop),
        ("truncated_sw.txt", &truncated_cssi),
    ];
    refuse_all_with_files(
        &[
            case(
                "gravity file truncated",
                "propagate",
                gravity("truncated.gfc"),
                &[
                    "truncated.gfc:40:",
                    "missing coefficient row (5, 5)",
                    "truncated",
                ],
            ),
            case(
                "gravity file with a malformed number",
                "propagate",
                gravity("bad_number.gfc"),
                &[
                    "bad_number.gfc:28:",
                    "0.2029988x2184e-05",
                    "not a finite number",
                ],
            ),
            case(
                "gravity file that is not a gravity file",
                "propagate",
                gravity("junk.gfc"),
                &["junk.gfc:1:", "end_of_head"],
            ),
            case(
                "gravity degree 500",
                "propagate",
                edit(&p, "degree = 8, order = 8", "degree = 500, order = 500"),
                &["bad.toml", "force_model.gravity.degree", "500", "[0, 360]"],
            ),
            case(
                "gravity degree above the file's",
                "propagate",
                edit(&p, "degree = 8, order = 8", "degree = 80, order = 80"),
                &["EGM96_70.gfc", "requested degree 80", "only degree 70"],
            ),
            case(
                "gravity order above degree",
                "propagate",
                edit(&p, "degree = 8, order = 8", "degree = 8, order = 9"),
                &[
                    "bad.toml",
                    "force_model.gravity.order",
                    "9",
                    "must not exceed",
                ],
            ),
            case(
                "missing gravity file",
                "propagate",
                gravity("nope.gfc"),
                &["nope.gfc", "No such file"],
            ),
            case(
                "missing EOP file",
                "propagate",
                extra_force("eop_file = \"nope_eop.txt\""),
                &["nope_eop.txt", "No such file"],
            ),
            case(
                "EOP file truncated mid-row",
                "propagate",
                extra_force("eop_file = \"truncated_eop.txt\""),
                &["truncated_eop.txt:40:", "C04 row"],
            ),
            case(
                "missing space-weather file",
                "propagate",
                extra_force(
                    "drag = { model = \"jacchia-roberts\", space_weather = \"cssi\", \
                     space_weather_file = \"nope_sw.txt\" }",
                ),
                &["nope_sw.txt", "No such file"],
            ),
            case(
                "space-weather file truncated",
                "propagate",
                extra_force(
                    "drag = { model = \"jacchia-roberts\", space_weather = \"cssi\", \
                     space_weather_file = \"truncated_sw.txt\" }",
                ),
                &["truncated_sw.txt:24:", "NUM_OBSERVED_POINTS = 2297"],
            ),
        ],
        &files,
    );
}

/// 1 July 2026: inside the bundled EOP (to 2027-11-12) but after the last record of
/// the bundled CSSI text file `SW-2019-2026.txt` (2026-04-29 predicted), named here
/// because the default `SW-All.csv` runs to 2041.
fn after_cssi_coverage(fallback: bool) -> String {
    let drag = format!(
        "drag = {{ model = \"jacchia-roberts\", space_weather = \"cssi\", \
         space_weather_file = \"data/space_weather/SW-2019-2026.txt\", \
         allow_constant_fallback = {fallback} }}"
    );
    edit(
        &edit(
            &propagate_base(),
            "07 Aug 2022 04:36:09.000",
            "01 Jul 2026 00:00:00.000",
        ),
        "[propagate]",
        &format!("{drag}\n[propagate]"),
    )
}

#[test]
fn space_weather_outside_coverage_without_fallback_is_refused() {
    refuse_all(&[case(
        "CSSI epoch outside coverage",
        "propagate",
        after_cssi_coverage(false),
        &[
            "bad.toml",
            "initial_state.epoch",
            "outside the coverage of space-weather file",
            "allow_constant_fallback = true",
        ],
    )]);
}

/// Final EME2000 position of a `apsis propagate --format json` run, km.
fn final_position_km(dir: &Path, name: &str, text: &str) -> (Vec<f64>, String) {
    let p = write_problem(dir, &format!("{name}.toml"), text);
    let out = apsis(
        dir,
        &[
            "propagate",
            p.to_str().unwrap(),
            "--format",
            "json",
            "--output",
            name,
        ],
    );
    assert_eq!(out.status.code(), Some(0), "{name}: {}", stderr(&out));
    assert!(dir.join(name).join("ephemeris.oem").exists());
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let r = (0..3)
        .map(|k| doc["final"]["position_km"][k].as_f64().unwrap())
        .collect();
    (r, stderr(&out))
}

#[test]
fn space_weather_outside_coverage_with_fallback_warns_and_uses_the_constants() {
    let dir = tempfile::tempdir().unwrap();
    let (fallback_km, warning) =
        final_position_km(dir.path(), "fallback", &after_cssi_coverage(true));
    assert!(
        warning.contains("warning:") && warning.contains("does not cover"),
        "the fallback must be announced: {warning}"
    );
    assert!(warning.contains("F10.7 150"), "{warning}");
    // The documented fallback is the constant model with the table's f107, f107a and
    // kp (defaults 150, 150, 3): the same run with `space_weather = "constant"` must
    // give the same trajectory, bit for bit (same model, same arithmetic).
    let constant = after_cssi_coverage(true).replace(
        "space_weather = \"cssi\", space_weather_file = \"data/space_weather/SW-2019-2026.txt\", \
         allow_constant_fallback = true",
        "space_weather = \"constant\"",
    );
    assert_ne!(constant, after_cssi_coverage(true));
    let (constant_km, quiet) = final_position_km(dir.path(), "constant", &constant);
    assert!(!quiet.contains("warning"), "{quiet}");
    assert_eq!(fallback_km, constant_km);
}

#[test]
fn opm_covariance_must_be_positive_definite() {
    use apsis::formats::opm::Opm;
    let path = root().join("problems/fermi-2022-appendix-a.opm");
    let good = std::fs::read_to_string(&path).unwrap();
    Opm::parse(&good, &path).expect("the bundled Appendix A OPM is valid");
    let error_of = |text: &str| match Opm::parse(text, Path::new("bad.opm")) {
        Ok(_) => panic!("accepted a bad covariance"),
        Err(e) => e.to_string(),
    };
    // CY_X = 1e-3 km^2 with CX_X = 1.08e-5 and CY_Y = 9.97e-7 km^2 gives a 2x2 minor
    // 1.08e-11 - 1e-6 < 0: the correlation would be far above 1.
    let indefinite = edit(&good, "CY_X = 8.52541e-08", "CY_X = 1.0e-03");
    let e = error_of(&indefinite);
    assert!(
        e.starts_with("bad.opm:") && e.contains("not positive definite") && e.contains("2x2"),
        "{e}"
    );
    let negative = edit(&good, "CZ_Z = 1.42827e-06", "CZ_Z = -1.42827e-06");
    let e = error_of(&negative);
    assert!(
        e.starts_with("bad.opm:") && e.contains("CZ_Z") && e.contains("variance"),
        "{e}"
    );
    let zero = edit(&good, "CZ_DOT_Z_DOT = 9.21040e-13", "CZ_DOT_Z_DOT = 0.0");
    let e = error_of(&zero);
    assert!(e.contains("CZ_DOT_Z_DOT") && e.contains("> 0"), "{e}");
}

/// Regression: the Earth-orientation table used to be required a day beyond the
/// run on both sides (an interpolation margin), so a run inside the last day of the
/// EOP file was refused although every epoch it needs is covered. The margin is now
/// clipped to the table.
#[test]
fn regress_run_in_the_last_day_of_the_eop_table_is_accepted() {
    let dir = tempfile::tempdir().unwrap();
    // The bundled C04 extract ends at 2026-10-09T00:00 UTC; this run ends 50 min
    // before that.
    let text = edit(
        &propagate_base(),
        "07 Aug 2022 04:36:09.000",
        "08 Oct 2026 23:00:00.000",
    );
    let p = write_problem(dir.path(), "late.toml", &text);
    let out = apsis(
        dir.path(),
        &[
            "propagate",
            p.to_str().unwrap(),
            "--output",
            "out",
            "--quiet",
        ],
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(dir.path().join("out/ephemeris.oem").exists());
}
