//! The integration test suite, built as one test binary.
//!
//! Every `tests/<name>.rs` is one module of this crate, its file and doc comment
//! unchanged, so `cargo test --release` compiles and links the library's tests once
//! rather than once per file (issue 13 item 1: 34 separate binaries each linked the
//! whole library and its dependencies). Cargo's automatic test discovery is off
//! (`autotests = false` in `Cargo.toml`), so a new test file must be added below;
//! `every_test_file_is_in_the_suite` fails until it is.
//!
//! Run one file's tests by its module path, e.g.
//! `cargo test --release --test suite optimize::` (the trailing `::` keeps
//! `optimize_bound::` and `optimize_table::` out), and the ignored heavy studies with
//! `cargo test --release --test suite -- --ignored NAME`.
//!
//! Each module keeps its own `mod common;` (`tests/common/mod.rs`): a `#[path]`
//! module resolves its own child modules beside its file, as before.

#[path = "browser_report.rs"]
mod browser_report;
#[path = "campaign_eol.rs"]
mod campaign_eol;
#[path = "campaign_fixed_epoch.rs"]
mod campaign_fixed_epoch;
#[path = "campaign_gmat_export.rs"]
mod campaign_gmat_export;
#[path = "campaign_table2.rs"]
mod campaign_table2;
#[path = "check_command.rs"]
mod check_command;
#[path = "cli_propagate.rs"]
mod cli_propagate;
#[path = "cli_reports.rs"]
mod cli_reports;
#[path = "cli_subcommands.rs"]
mod cli_subcommands;
#[path = "cli_ux.rs"]
mod cli_ux;
#[path = "data_predictions.rs"]
mod data_predictions;
#[path = "data_update.rs"]
mod data_update;
#[path = "drag_force.rs"]
mod drag_force;
#[path = "elements_mean.rs"]
mod elements_mean;
#[path = "export_command.rs"]
mod export_command;
#[path = "first_week.rs"]
mod first_week;
#[path = "fuzz_problems.rs"]
mod fuzz_problems;
#[path = "gravity.rs"]
mod gravity;
#[path = "hostile_input.rs"]
mod hostile_input;
#[path = "input_table.rs"]
mod input_table;
#[path = "integrate_dop853.rs"]
mod integrate_dop853;
#[path = "jacchia_roberts_gmat.rs"]
mod jacchia_roberts_gmat;
#[path = "mc_campaign.rs"]
mod mc_campaign;
#[path = "mc_flow.rs"]
mod mc_flow;
#[path = "mc_space_weather.rs"]
mod mc_space_weather;
#[path = "od_input.rs"]
mod od_input;
#[path = "opm_maneuvers.rs"]
mod opm_maneuvers;
#[path = "optimize.rs"]
mod optimize;
#[path = "optimize_bound.rs"]
mod optimize_bound;
#[path = "optimize_linearity.rs"]
mod optimize_linearity;
#[path = "optimize_table.rs"]
mod optimize_table;
#[path = "optimize_verify.rs"]
mod optimize_verify;
#[path = "orbit_measure.rs"]
mod orbit_measure;
#[path = "prop_convergence.rs"]
mod prop_convergence;
#[path = "prop_problem_parser.rs"]
mod prop_problem_parser;
#[path = "prop_propulsion.rs"]
mod prop_propulsion;
#[path = "robust.rs"]
mod robust;
#[path = "schedule.rs"]
mod schedule;
#[path = "scp.rs"]
mod scp;
#[path = "spaceweather_cssi.rs"]
mod spaceweather_cssi;
#[path = "val_gmat_sso650.rs"]
mod val_gmat_sso650;
#[path = "val_propagate_gmat.rs"]
mod val_propagate_gmat;
#[path = "val_propulsion_gmat.rs"]
mod val_propulsion_gmat;
#[path = "val_target.rs"]
mod val_target;

/// Every `tests/*.rs` file is a module of this suite: with test discovery off, a file
/// that is not listed above would never be compiled or run.
#[test]
fn every_test_file_is_in_the_suite() {
    let tests_dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests");
    let suite = std::fs::read_to_string(tests_dir.join("suite.rs")).expect("read tests/suite.rs");
    let mut missing = Vec::new();
    for entry in std::fs::read_dir(&tests_dir).expect("list tests/") {
        let name = entry
            .expect("tests/ entry")
            .file_name()
            .into_string()
            .expect("UTF-8 name");
        if name == "suite.rs" || !name.ends_with(".rs") {
            continue;
        }
        let module = name.trim_end_matches(".rs");
        let declared = format!("#[path = \"{name}\"]\nmod {module};");
        if !suite.contains(&declared) {
            missing.push(name);
        }
    }
    assert!(
        missing.is_empty(),
        "tests/suite.rs does not declare {missing:?}: add `#[path = \"NAME.rs\"] mod NAME;` for each"
    );
}
