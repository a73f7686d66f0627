//! Runs on future dates: which inputs are predictions, and the policy past the end of
//! the data (refuse by default; opt-in fallbacks named in the report).
//!
//! The bundled files (data/README.md): C04 observed to 2026-10-09, finals2000A observed
//! to 2026-11-05 and predicted to 2027-11-12; SW-All.csv observed to 2026-02-23,
//! daily-predicted to 2026-04-09, monthly-predicted to 2041-10-01.

use apsis::scenario::ModelLibrary;
use apsis::schema::problem::Problem;
use apsis::ApsisError;
use hifitime::Duration;

/// The bundled 2027 Table 2 problem with its epoch and force-model lines replaced.
fn problem(epoch: &str, extra_force_model: &str) -> (tempfile::TempDir, Problem) {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/fermi-2027-table2.toml"
    ))
    .unwrap();
    let text = text.replace("01 Mar 2027 04:36:09.000", epoch).replace(
        "[force_model]\n",
        &format!("[force_model]\n{extra_force_model}"),
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.toml");
    std::fs::write(&path, text).unwrap();
    let p = Problem::from_file(&path).unwrap();
    (dir, p)
}

fn load(p: &Problem, days: f64) -> apsis::Result<ModelLibrary> {
    let start = apsis::time::parse_epoch(&p.initial_state.epoch).unwrap();
    ModelLibrary::load(p, start, start + Duration::from_days(days))
}

#[test]
fn the_2022_campaign_rests_on_observations_only() {
    let (_d, p) = problem("07 Aug 2022 04:36:09.000", "");
    let u = load(&p, 4.0).unwrap().data_usage;
    assert!(!u.rests_on_predictions(), "{u:?}");
    assert_eq!(u.eop.unwrap().used, vec!["observed"]);
    assert_eq!(u.space_weather.unwrap().used, vec!["observed"]);
}

#[test]
fn march_2027_uses_predicted_eop_and_monthly_space_weather() {
    let (_d, p) = problem("01 Mar 2027 04:36:09.000", "");
    let u = load(&p, 4.0).unwrap().data_usage;
    assert!(
        u.predicted_eop && u.monthly_predicted_space_weather,
        "{u:?}"
    );
    assert!(!u.extrapolated_eop && !u.daily_predicted_space_weather);
    assert!(u.warnings.is_empty());
    let md = u.markdown();
    assert!(
        md.contains("predicted EOP: yes") && md.contains("monthly-predicted F10.7/Ap: yes"),
        "{md}"
    );
}

#[test]
fn a_run_across_the_observed_end_uses_both_kinds() {
    // 2026-11-04 to 2026-11-08: finals observed to 11-05, predicted from 11-06.
    let (_d, p) = problem("04 Nov 2026 00:00:00.000", "");
    let u = load(&p, 4.0).unwrap().data_usage;
    assert_eq!(u.eop.unwrap().used, vec!["observed", "predicted"]);
    // 2026-04-08 to 04-12: daily-predicted then monthly-predicted space weather.
    let (_d, p) = problem("08 Apr 2026 12:00:00.000", "");
    let u = load(&p, 4.0).unwrap().data_usage;
    assert!(
        u.daily_predicted_space_weather && u.monthly_predicted_space_weather,
        "{u:?}"
    );
}

#[test]
fn past_the_eop_table_refused_by_default_extrapolated_on_request() {
    // The table ends 2027-11-12: a run from 2027-11-10 for 10 days passes it.
    let (_d, p) = problem("10 Nov 2027 00:00:00.000", "");
    let err = load(&p, 10.0).unwrap_err();
    assert!(matches!(err, ApsisError::InvalidInput { .. }), "{err}");
    assert_eq!(apsis::cli::exit_code_for(&err), 2);
    let msg = err.to_string();
    assert!(
        msg.contains("allow_eop_extrapolation") && msg.contains("apsis data update"),
        "{msg}"
    );

    let (_d, p) = problem(
        "10 Nov 2027 00:00:00.000",
        "allow_eop_extrapolation = true\n",
    );
    let u = load(&p, 10.0).unwrap().data_usage;
    assert!(u.extrapolated_eop && u.predicted_eop, "{u:?}");
    assert_eq!(u.warnings.len(), 1);
    assert!(u.markdown().contains("**Warning:**"));
}

#[test]
fn past_the_space_weather_refused_by_default_constant_on_request() {
    // SW-All.csv ends 2041-10-01; EOP 'none' so only space weather limits the run.
    let (_d, p) = problem("30 Sep 2041 00:00:00.000", "eop_file = \"none\"\n");
    let err = load(&p, 4.0).unwrap_err();
    assert_eq!(apsis::cli::exit_code_for(&err), 2, "{err}");
    let text = std::fs::read_to_string(&p.source_path).unwrap().replace(
        "space_weather = \"cssi\" }",
        "space_weather = \"cssi\", allow_constant_fallback = true, f107 = 120.0 }",
    );
    std::fs::write(&p.source_path, text).unwrap();
    let p = Problem::from_file(&p.source_path).unwrap();
    let u = load(&p, 4.0).unwrap().data_usage;
    assert_eq!(u.warnings.len(), 1, "{u:?}");
    assert!(u
        .space_weather
        .unwrap()
        .source
        .contains("constant F10.7 120"));
}

#[test]
fn a_user_given_monthly_kp_is_used_and_named() {
    let (_d, p) = problem("01 Mar 2027 04:36:09.000", "");
    let text = std::fs::read_to_string(&p.source_path).unwrap().replace(
        "space_weather = \"cssi\" }",
        "space_weather = \"cssi\", monthly_kp = 4.0 }",
    );
    std::fs::write(&p.source_path, text).unwrap();
    let p = Problem::from_file(&p.source_path).unwrap();
    let u = load(&p, 2.0).unwrap().data_usage;
    let note = u.space_weather.unwrap().note.unwrap();
    assert!(
        note.contains("Kp 4.00") && note.contains("monthly_kp"),
        "{note}"
    );
}
