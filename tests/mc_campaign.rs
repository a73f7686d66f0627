//! The campaign Monte Carlo (the paper's future work): reproducibility, the
//! calibration filter against the true thrust factor, and the executed checkout burn
//! against the rocket equation. Any plan through it (issue 22): an optimizer plan's
//! nominal flight against the plan file, common random numbers across plans, the
//! warm-started 30 s trials against the cold 15 s ones, and written plans that do not
//! match the problem refused by name. The 1000-trial study is `campaign_study_1000_trials`
//! (ignored; into a temporary folder: the README's command writes the results).

mod common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use apsis::mc::campaign_mc::{fly_plan, run_campaign_montecarlo, CampaignStudy, Quantiles};
use apsis::mc::campaign_plan::BurnLength;
use apsis::mc::flow::McOverrides;
use apsis::optimize::flight_plan::{flight_plan, read_plan};
use apsis::report::montecarlo_campaign::write_products;
use apsis::schema::montecarlo_campaign::CampaignMcSettings;
use apsis::schema::problem::Problem;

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
                    .flat_map(|b| [b.duration_s, b.executed_dv_m_s, b.fuel_kg])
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
/// (2.5 %) against a 1e-6 m/s measurement, 1e-12. Achieved 4.0e-7 and 4.7e-7 (trials 0
/// and 1): 5e-6, five times the first and 11x the achieved (issue 24; 1e-5 was 21x).
const CALIBRATION_TOL: f64 = 5e-6;
/// Tolerance on burn 1's delta-V ratio against k: the rocket equation at constant
/// exhaust velocity gives `k (1 + (k - 1) dm / (2 m0))`, 4e-6 for `k - 1 = 3 %`,
/// `dm = 1.14 kg`, `m0 = 4356 kg`; the thrust curve is flat (26.60 to 26.59 N) over
/// the first 2.27 kg. Achieved 1.5e-6 (k - 1 = 3.3 %) and 3.7e-7 (k - 1 = -0.8 %):
/// 1.5e-5, four times the closed form's term and 10x the achieved (issue 24; 1e-4 was 65x).
const RATIO_TOL: f64 = 1.5e-5;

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
    s.calibration.delta_v_noise_m_s = 1e-6;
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
        let ratio = r.burns[0].executed_dv_m_s / nom.burns[0].executed_dv_m_s;
        eprintln!(
            "trial {t}: k {:.6}, k_hat / k - 1 = {:.2e}, dv ratio / k - 1 = {:.2e}",
            r.thrust_scale,
            r.thrust_estimate / r.thrust_scale - 1.0,
            ratio / r.thrust_scale - 1.0
        );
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
    let out = dir.path().join("campaign-mc");
    let (mut r, trials) = run_campaign_montecarlo(&problem(), &out, &thousand).unwrap();
    write_products(&mut r, &trials, &out).unwrap();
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
        let out = dir.path().join(name);
        let (mut r, trials) = run_campaign_montecarlo(&p, &out, &variant).unwrap();
        write_products(&mut r, &trials, &out).unwrap();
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

/// The optimized plan `apsis optimize problems/fermi-2022-optimized.toml` wrote.
fn plan_file() -> PathBuf {
    root().join("results/fermi-2022-optimized/plan.json")
}

/// A re-targeted burn's duration in the error-free trial against the plan file's. The
/// nominal flight first fires the plan's durations to read the goals, then re-designs
/// every non-calibration burn to them from its impulsive seed: the corrector stops when a
/// step is below its 1e-3 s tolerance, so the design lands within about that of the
/// plan (achieved: 1.2e-4 s, burn 3). The bound is the corrector's tolerance, 1e-3 s (8.5x;
/// the 1e-2 s before issue 24 was 85x).
const PLAN_DURATION_TOL_S: f64 = 1e-3;

/// The error-free trial of an optimizer plan flies the plan: each burn centred on the
/// plan's epoch, the calibration burns for their planned durations, the others
/// re-targeted to the plan's own post-burn orbit, landing on the plan's durations.
#[test]
fn nominal_trial_of_an_optimizer_plan_flies_the_plan() {
    let p = problem();
    let plan = read_plan(&plan_file(), &p).unwrap();
    let fp = flight_plan(&plan, "optimum", "test");
    assert_eq!(fp.calibration_burns, Some(vec![1, 2]));
    assert!(matches!(fp.burns[0].length, BurnLength::Fixed(_)));
    assert!(matches!(fp.burns[2].length, BurnLength::PlanGoal(_)));
    let s = CampaignMcSettings {
        eol: false,
        ..settings()
    };
    let study = CampaignStudy::with_plan(&p, s, fp).unwrap();
    let nominal = study.nominal().unwrap();
    for (k, b) in nominal.burns.iter().enumerate() {
        eprintln!(
            "burn {}: flown - planned {:.2e} s",
            k + 1,
            b.duration_s - plan.durations_s[k]
        );
        assert!(
            (b.duration_s - plan.durations_s[k]).abs() < PLAN_DURATION_TOL_S,
            "burn {}: {} s flown against {} s planned",
            k + 1,
            b.duration_s,
            plan.durations_s[k]
        );
    }
}

/// Common random numbers: trial i draws the same errors whatever the plan. The thrust
/// scale of trial i is the same for the hand design and the optimized plan, and the
/// first checkout burn (10 s in both plans, from the same initial mass) executes the
/// same delta-V to the plans' duration difference (the optimizer's 9.9996 s: 4e-5
/// relative, 2.6e-5 m/s; 1e-4 m/s bounds it); a plan flown twice gives identical trials.
#[test]
fn common_random_numbers_across_plans() {
    let p = problem();
    let s = CampaignMcSettings {
        eol: false,
        ..settings()
    };
    let plan = read_plan(&plan_file(), &p).unwrap();
    let hand = CampaignStudy::new(&p, s.clone()).unwrap();
    let a = hand.trial(5).unwrap();
    let fly = || {
        fly_plan(
            &p,
            flight_plan(&plan, "optimum", "test"),
            &s,
            2,
            s.seed,
            true,
        )
    };
    let (opt, again) = (fly().unwrap(), fly().unwrap());
    assert_eq!(opt.trials, again.trials, "the same plan twice");
    // Trial 5 of the optimized plan, from a 6-trial run's stream: the study's own call.
    let study =
        CampaignStudy::with_plan(&p, s.clone(), flight_plan(&plan, "optimum", "test")).unwrap();
    let b = study.trial(5).unwrap();
    assert_eq!(a.thrust_scale.to_bits(), b.thrust_scale.to_bits());
    assert_ne!(a.thrust_scale, 1.0);
    assert!(
        (a.burns[0].executed_dv_m_s - b.burns[0].executed_dv_m_s).abs() < 1e-4,
        "{} against {}",
        a.burns[0].executed_dv_m_s,
        b.burns[0].executed_dv_m_s
    );
    // Trials 0 and 1 are the same whether a run has 2 trials or is asked for one.
    assert_eq!(opt.trials[1], study.trial(1).unwrap());
}

/// Tolerances of the warm-started 30 s trials against cold-started designs on the
/// `[integrator]` default 15 s coasts: achieved over trials 0-2, 7e-5 kg on the margin
/// and 6e-5 km on the final mean perigee and apogee (the designs' 1e-3 s step
/// tolerance; the 30 s coasts' metres are below it). Ten times those. (Issue 24, trials
/// 0-1 as the test runs them: 9.9e-5 kg, 8.2e-5 km on the perigee and 1.1e-5 km on the
/// apogee: 7x, 7x and, the apogee on its own bound, 1e-4 km, 9x.)
const WARM_MARGIN_TOL_KG: f64 = 7e-4;
const WARM_ORBIT_TOL_KM: f64 = 6e-4;
const WARM_APOGEE_TOL_KM: f64 = 1e-4;

/// The speed settings change no result beyond the stated tolerances: trials with every
/// design warm-started from the nominal and 30 s coasts (the bundled problem) against
/// the same trials designed cold on the default integrator, deorbit included.
#[test]
fn warm_trials_at_30_s_agree_with_the_default() {
    let p = problem();
    let fast = CampaignStudy::new(&p, settings()).unwrap();
    let reference = CampaignStudy::new(
        &p,
        CampaignMcSettings {
            integrator: None,
            ..settings()
        },
    )
    .unwrap();
    for t in 0..2 {
        let a = fast.trial(t).unwrap();
        let b = reference.trial_cold(t).unwrap();
        eprintln!(
            "trial {t}: margin {:.6} / {:.6} kg, perigee {:.6} / {:.6} km, apogee {:.6} / {:.6} km",
            a.margin_kg,
            b.margin_kg,
            a.final_perigee_alt_km,
            b.final_perigee_alt_km,
            a.final_apogee_alt_km,
            b.final_apogee_alt_km
        );
        assert!((a.margin_kg - b.margin_kg).abs() < WARM_MARGIN_TOL_KG);
        assert!((a.final_perigee_alt_km - b.final_perigee_alt_km).abs() < WARM_ORBIT_TOL_KM);
        assert!((a.final_apogee_alt_km - b.final_apogee_alt_km).abs() < WARM_APOGEE_TOL_KM);
        assert_eq!(a.reserve_met, b.reserve_met);
    }
}

/// Writes `plan.json` edited by `edit` into `dir`.
fn edited_plan(dir: &Path, edit: impl Fn(&mut serde_json::Value)) -> PathBuf {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(plan_file()).unwrap()).unwrap();
    edit(&mut v);
    let p = dir.join("plan.json");
    std::fs::write(&p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    p
}

/// A plan that does not match the problem is refused, naming the file and the field:
/// burn count, burn type, an ignition before the initial epoch, a cut-off past the
/// campaign's span, a duration out of range; the command exits 2 before any trial.
#[test]
fn mismatched_plans_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let p = problem();
    let cases: Vec<(&str, Box<dyn Fn(&mut serde_json::Value)>)> = vec![
        (
            "slots",
            Box::new(|v| {
                for k in ["slots", "offsets_orbits", "durations_s"] {
                    v[k].as_array_mut().unwrap().pop();
                }
            }),
        ),
        (
            "slots[3].burn_type",
            Box::new(|v| v["slots"][3]["burn_type"] = "PR".into()),
        ),
        (
            "offsets_orbits[0]",
            Box::new(|v| v["slots"][0]["reference_apsis"] = "2022-08-07T03:00:00.000".into()),
        ),
        (
            "offsets_orbits[4]",
            Box::new(|v| v["slots"][4]["reference_apsis"] = "2022-08-20T03:00:00.000".into()),
        ),
        (
            "durations_s[2]",
            Box::new(|v| v["durations_s"][2] = (-5.0).into()),
        ),
        (
            "durations_s",
            Box::new(|v| {
                v["durations_s"].as_array_mut().unwrap().pop();
            }),
        ),
    ];
    for (field, edit) in cases {
        let path = edited_plan(dir.path(), edit);
        let e = read_plan(&path, &p).unwrap_err().to_string();
        assert!(
            e.contains(&path.display().to_string()) && e.contains(&format!("`{field}`")),
            "{field}: {e}"
        );
    }
    // The command: exit 2, the file and field named, nothing written.
    let path = edited_plan(dir.path(), |v| v["slots"][3]["burn_type"] = "PR".into());
    let out = dir.path().join("out");
    let o = common::apsis(
        dir.path(),
        &[
            "montecarlo",
            &problem().source_path.display().to_string(),
            "--campaign",
            "--plan",
            &path.display().to_string(),
            "-o",
            &out.display().to_string(),
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    let err = common::stderr(&o);
    assert!(
        err.contains("slots[3].burn_type") && err.contains("plan.json"),
        "{err}"
    );
    assert!(!out.join("campaign_trials.csv").exists());
}

/// The margin quantiles against closed forms: for 0, 1, ..., 100 the p-th percentile of
/// the order statistics is p itself.
#[test]
fn quantiles_of_a_uniform_ladder() {
    let v: Vec<f64> = (0..=100).rev().map(f64::from).collect();
    let q = Quantiles::of("ladder", &v).unwrap();
    for (got, want) in [
        (q.min, 0.0),
        (q.p01, 1.0),
        (q.p05, 5.0),
        (q.p50, 50.0),
        (q.p95, 95.0),
        (q.p99, 99.0),
        (q.max, 100.0),
    ] {
        assert!((got - want).abs() < 1e-12, "{got} against {want}");
    }
}
