//! The campaign Monte Carlo (the paper's future work): reproducibility, the
//! calibration filter against the true thrust factor, and the executed checkout burn
//! against the rocket equation. The 1000-trial study is `campaign_study_1000_trials`
//! (ignored; into a temporary folder: the README's command writes the results).

use std::path::PathBuf;
use std::sync::OnceLock;

use apsis::io::problem::Problem;
use apsis::mc::campaign_mc::{run_campaign_montecarlo, CampaignMcSettings, CampaignStudy};
use apsis::mc::flow::McOverrides;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn problem() -> Problem {
    Problem::from_file(&root().join("problems/fermi-2022-table2-mc.toml"))
        .expect("the bundled campaign Monte Carlo problem parses")
}

fn settings() -> CampaignMcSettings {
    problem().montecarlo.unwrap().try_into().unwrap()
}

fn nominal() -> &'static apsis::mc::campaign_mc::CampaignTrial {
    static N: OnceLock<apsis::mc::campaign_mc::CampaignTrial> = OnceLock::new();
    N.get_or_init(|| {
        let s = CampaignMcSettings {
            eol: false,
            ..settings()
        };
        CampaignStudy::new(&problem(), s)
            .unwrap()
            .nominal()
            .unwrap()
    })
}

/// Same seed, 1 and 2 threads: identical trials (every error on, deorbit off).
#[test]
fn campaign_trials_identical_with_one_and_two_threads() {
    let s = CampaignMcSettings {
        eol: false,
        ..settings()
    };
    let study = CampaignStudy::new(&problem(), s).unwrap();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| study.run(3, true))
            .unwrap()
    };
    let (a, b) = (run(1), run(2));
    let bits = |v: &[apsis::mc::campaign_mc::CampaignTrial]| {
        v.iter()
            .flat_map(|t| {
                t.burns
                    .iter()
                    .flat_map(|b| [b.duration_s, b.executed_dv_ms, b.fuel_kg])
                    .chain([t.final_sma_km, t.final_ecc, t.thrust_estimate])
                    .map(f64::to_bits)
                    .collect::<Vec<_>>()
            })
            .collect::<Vec<u64>>()
    };
    assert_eq!(bits(&a), bits(&b));
}

/// Tolerance on the recovered thrust factor. With an exact measurement the filter
/// inverts its burn model for the factor; what remains is the propagator's delta-V
/// (DOP853 on the full dynamics) against the burn-summary integrator (RK4 at 1 s),
/// 1e-6 relative at k = 1 (the nominal trial's estimate is 1 + 1e-7), and the prior
/// (2.5 %) against a 1e-6 m/s measurement, 1e-12. 1e-5 is ten times the first.
const CALIBRATION_TOL: f64 = 1e-5;
/// Tolerance on burn 1's delta-V ratio against k: the rocket equation at constant
/// exhaust velocity gives `k (1 + (k - 1) dm / (2 m0))`, 4e-6 for `k - 1 = 3 %`,
/// `dm = 1.14 kg`, `m0 = 4356 kg`; the thrust curve is flat (26.60 to 26.59 N) over
/// the first 2.27 kg. 1e-4 is twenty times that.
const RATIO_TOL: f64 = 1e-4;

/// With only the thrust-factor error on and an exact delta-V measurement, the
/// calibration recovers the true factor, and the checkout burn's delta-V is the
/// nominal one times the factor (scale_both convention: thrust and mass flow scale
/// together, so the rocket equation's exhaust velocity is unchanged).
#[test]
fn calibration_recovers_the_true_thrust_factor() {
    let mut s = settings();
    s.eol = false;
    s.maneuver_magnitude.enabled = false;
    s.maneuver_direction.enabled = false;
    s.calibration.delta_v_noise_ms = 1e-6;
    let study = CampaignStudy::new(&problem(), s).unwrap();
    let nom = nominal();
    for t in 0..2 {
        let r = study.trial(t).unwrap();
        assert!(
            (r.thrust_scale - 1.0).abs() > 1e-3,
            "draw {}",
            r.thrust_scale
        );
        assert!(
            (r.thrust_estimate / r.thrust_scale - 1.0).abs() < CALIBRATION_TOL,
            "k_hat {} against k {}",
            r.thrust_estimate,
            r.thrust_scale
        );
        // Burn 1 is a fixed 10 s burn from the same mass.
        let ratio = r.burns[0].executed_dv_ms / nom.burns[0].executed_dv_ms;
        assert!(
            (ratio / r.thrust_scale - 1.0).abs() < RATIO_TOL,
            "dv ratio {ratio} against k {}",
            r.thrust_scale
        );
    }
}

/// With only the F10.7 factor drawn (everything else off, no deorbit), a trial
/// whose factor is higher ends the campaign lower: its coasts decay faster under
/// the same plan (the planner designs with the nominal forecast). The final mean
/// SMA falls monotonically with the factor across trials and the nominal campaign.
#[test]
fn campaign_space_weather_factor_lowers_the_final_orbit() {
    let mut s = settings();
    s.eol = false;
    s.thrust_scale.enabled = false;
    s.maneuver_magnitude.enabled = false;
    s.maneuver_direction.enabled = false;
    s.calibration.enabled = false;
    s.space_weather.f107_scale_sigma = 0.3;
    let study = CampaignStudy::new(&problem(), s.clone()).unwrap();
    let n_burns = nominal().burns.len();
    let mut points: Vec<(f64, f64)> = (0..2)
        .map(|t| {
            let k = s.draws(t, n_burns).flux_scale.f107;
            (k, study.trial(t).unwrap().final_sma_km)
        })
        .collect();
    points.push((1.0, nominal().final_sma_km));
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    eprintln!("(F10.7 factor, final mean SMA km): {points:?}");
    assert!(
        points.iter().any(|p| (p.0 - 1.0).abs() > 0.05),
        "the draws must move the flux: {points:?}"
    );
    for w in points.windows(2) {
        assert!(w[1].1 < w[0].1, "higher F10.7 must end lower: {points:?}");
    }
}

/// The campaign Monte Carlo on Table 2 with 1000 trials and two variants of 100
/// trials (no calibration; a small attitude-control error), into a temporary folder
/// (the README's command `apsis montecarlo problems/fermi-2022-table2-mc.toml
/// --campaign --trials 1000` writes `results/fermi-2022-table2-mc/campaign-mc/`).
/// Without calibration the planner's thrust estimate stays at 1, so its error
/// `k_hat - k` has the prior's spread (within the 1-sigma sampling error of a
/// 100-trial sigma, 7 %, times three); with it, the estimate error is smaller.
#[test]
#[ignore = "about 20 s of wall time per 100 trials on two free cores"]
fn campaign_study_1000_trials() {
    let dir = tempfile::tempdir().unwrap();
    let thousand = McOverrides {
        trials: Some(1000),
        ..McOverrides::default()
    };
    let r =
        run_campaign_montecarlo(&problem(), &dir.path().join("campaign-mc"), &thousand).unwrap();
    eprintln!(
        "reserve holds in {:.3} ({}/{}), margin {:.3} +- {:.3} kg, {:.2} s CPU per trial",
        r.reserve_probability.estimate,
        r.reserve_probability.successes,
        r.reserve_probability.trials,
        r.margin_kg.mean,
        r.margin_kg.std,
        r.per_trial_cpu_s
    );
    let prior = settings().thrust_scale.sigma_fraction;
    let e = r.thrust_estimate_error.std;
    assert!(e < prior, "estimate error sigma {e} against prior {prior}");
    for (name, edit) in [
        ("no-calibration", "calibration.enabled = false"),
        (
            "small-acs-error",
            "maneuver_magnitude.sigma_flat_kms = 1.33e-5",
        ),
    ] {
        let mut p = problem();
        let (table, key) = edit.split_once('.').unwrap();
        let (key, value) = key.split_once(" = ").unwrap();
        let v: toml::Value = toml::from_str(&format!("x = {value}")).unwrap();
        p.montecarlo
            .as_mut()
            .and_then(|m| m.get_mut(table))
            .and_then(|t| t.as_table_mut())
            .unwrap()
            .insert(key.into(), v["x"].clone());
        let variant = McOverrides {
            trials: Some(100),
            ..McOverrides::default()
        };
        let r = run_campaign_montecarlo(&p, &dir.path().join(name), &variant).unwrap();
        eprintln!(
            "{name}: reserve {:.3}, final apogee sigma {:.3} km, k_hat error sigma {:.4}",
            r.reserve_probability.estimate, r.final_apogee_alt_km.std, r.thrust_estimate_error.std
        );
        if name == "no-calibration" {
            let e = r.thrust_estimate_error.std;
            assert!((e / prior - 1.0).abs() < 0.21, "{e} against prior {prior}");
        }
    }
}
