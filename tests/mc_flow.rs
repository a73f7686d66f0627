//! The single-burn Monte Carlo trial flow (paper section 3, Figure 3) on the full
//! Table 1 force model: reproducibility across thread counts and shards, the linear
//! law of a magnitude error, and the cheap retarget against the propagated one.
//!
//! The 1200-trial study itself is `full_study_1200_trials` (ignored: about two minutes
//! on two cores; into a temporary folder). The committed products under
//! `results/fermi-2022-appendix-a-mc/` come from the README's command.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use apsis::constants::MU_EARTH_KM3S2;
use apsis::elements::kepler::KeplerianElements;
use apsis::mc::flow::{
    montecarlo_settings, only_source, run_montecarlo, run_montecarlo_merge, McOverrides,
};
use apsis::mc::results::ResultsTable;
use apsis::mc::single_burn::SingleBurnStudy;
use apsis::mc::{McModel, Shard};
use apsis::propulsion::thruster::PropulsionSystem;
use apsis::report::montecarlo::write_products;
use apsis::schema::montecarlo::McSettings;
use apsis::schema::montecarlo_flow::FlowSettings;
use apsis::schema::montecarlo_flow::RetargetMethod;
use apsis::schema::problem::Problem;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn problem() -> Problem {
    Problem::from_file(&root().join("problems/fermi-2022-appendix-a-mc.toml"))
        .expect("the bundled Monte Carlo problem parses")
}

/// The study (nominal design and sensitivities) is built once for all tests.
fn study() -> &'static (SingleBurnStudy, McSettings) {
    static STUDY: OnceLock<(SingleBurnStudy, McSettings)> = OnceLock::new();
    STUDY.get_or_init(|| {
        let p = problem();
        let (settings, flow) = montecarlo_settings(&p).unwrap();
        (SingleBurnStudy::new(&p, flow).unwrap(), settings)
    })
}

fn run_in_pool(threads: usize, model: &McModel) -> ResultsTable {
    let (s, _) = study();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| s.run(model, Shard::WHOLE, true)).unwrap()
}

/// Must-show 2: the same seed gives byte-identical per-trial CSV with 1 and 2 threads,
/// every error source on, full force model.
#[test]
fn same_seed_one_and_two_threads_identical_csv() {
    let (_, settings) = study();
    let model = McModel::new(McSettings {
        trials: 8,
        ..settings.clone()
    })
    .unwrap();
    let one = run_in_pool(1, &model).to_csv_string().unwrap();
    let two = run_in_pool(2, &model).to_csv_string().unwrap();
    assert_eq!(
        one.lines().count(),
        6 + 1 + 8,
        "6 header lines, the column line, 8 rows"
    );
    assert_eq!(one, two);
}

/// Must-show 2: two shards written by `run_montecarlo` and merged by
/// `run_montecarlo_merge` equal one unsharded run, byte for byte; the summary JSON
/// has the keys.
#[test]
fn two_shards_merged_equal_one_unsharded_run() {
    let dir = tempfile::tempdir().unwrap();
    let mut p = problem();
    // Shares off: this test is about the trial files.
    if let Some(t) = p.montecarlo.as_mut().and_then(|v| v.as_table_mut()) {
        if let Some(f) = t.get_mut("flow").and_then(|f| f.as_table_mut()) {
            f.insert("source_shares".into(), toml::Value::Boolean(false));
        }
    }
    let run = |shard: Option<Shard>, sub: &str| {
        let out = dir.path().join(sub);
        let o = McOverrides {
            trials: Some(6),
            seed: Some(7),
            shard,
            quiet: true,
        };
        (
            write_products(run_montecarlo(&p, &out, &o).unwrap()).unwrap(),
            out,
        )
    };
    let (whole, whole_dir) = run(None, "whole");
    let (_, d1) = run(Some(Shard::new(1, 2).unwrap()), "s1");
    let (_, d2) = run(Some(Shard::new(2, 2).unwrap()), "s2");
    let shards = vec![
        d2.join("trials-shard-2-of-2.csv"),
        d1.join("trials-shard-1-of-2.csv"),
    ];
    let merged =
        write_products(run_montecarlo_merge(&shards, &dir.path().join("merged"), None).unwrap())
            .unwrap();
    let a = std::fs::read(whole_dir.join("trials.csv")).unwrap();
    let b = std::fs::read(&merged.per_trial_csv).unwrap();
    assert_eq!(a, b);
    assert_eq!(merged.trials, 6);
    assert_eq!(merged.sma_km.mean.to_bits(), whole.sma_km.mean.to_bits());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&whole.summary_json).unwrap()).unwrap();
    for key in [
        "trials",
        "seed",
        "sma_km",
        "ecc",
        "mean_elements",
        "ric_position_km_1sigma",
        "ric_velocity_kms_1sigma",
        "position_km_1sigma_magnitude",
        "velocity_kms_1sigma_magnitude",
        "per_trial_csv",
    ] {
        assert!(json.get(key).is_some(), "summary lacks {key}");
    }
    assert_eq!(json["trials"], 6);
    assert_eq!(json["seed"], 7);
    assert!(json["mean_elements"]["sma_km"]["std"].is_number());
    assert!(Path::new(&whole.plots[0]).exists());
    // Given the study's problem, the merge is the unsharded run's summary (issue 28
    // item 11): the problem's name, the nominal burn and the variance shares, from a
    // second code path (a fresh nominal design, the regression on the merged table).
    assert!(merged.problem.is_none() && merged.nominal.is_none());
    let full = write_products(
        run_montecarlo_merge(&shards, &dir.path().join("merged-full"), Some(&p)).unwrap(),
    )
    .unwrap();
    assert_eq!(full.problem, whole.problem);
    assert!(full.problem.is_some());
    let (a, b) = (
        full.nominal.as_ref().unwrap(),
        whole.nominal.as_ref().unwrap(),
    );
    assert_eq!(a.duration_s.to_bits(), b.duration_s.to_bits());
    assert_eq!(a.fuel_kg.to_bits(), b.fuel_kg.to_bits());
    let shares = |r: &apsis::mc::report::McReport| {
        r.regression_shares.as_ref().map(|s| {
            s.sources
                .iter()
                .map(|x| (x.source.clone(), x.share_sma))
                .collect::<Vec<_>>()
        })
    };
    assert_eq!(shares(&full), shares(&whole));
    let md = std::fs::read_to_string(&full.summary_markdown).unwrap();
    assert!(md.contains("Nominal burn"), "{md}");

    // The dispersion OEM (issue 25 item 2): the sample covariance of the trials at the
    // cut-off and the goal epoch, against a second computation from `trials.csv`; the
    // merge with the problem writes the same file.
    let oem = std::fs::read_to_string(whole_dir.join("dispersion.oem")).unwrap();
    let merged_oem =
        std::fs::read_to_string(dir.path().join("merged-full/dispersion.oem")).unwrap();
    let body = |t: &str| -> String {
        t.lines()
            .filter(|l| !l.starts_with("CREATION_DATE"))
            .collect()
    };
    assert_eq!(body(&oem), body(&merged_oem));
    let blocks = oem_covariances(&oem);
    assert_eq!(blocks.len(), 2, "one covariance per epoch");
    let csv = std::fs::read_to_string(whole_dir.join("trials.csv")).unwrap();
    for (k, (first_col, block)) in [("init_dx_km", &blocks[0]), ("final_x_km", &blocks[1])]
        .into_iter()
        .enumerate()
    {
        let expected = csv_covariance(&csv, first_col);
        for i in 0..6 {
            for j in 0..=i {
                let (a, b) = (block[i][j], expected[i][j]);
                // The file prints 8 significant digits.
                let scale = (expected[i][i] * expected[j][j]).sqrt();
                assert!(
                    (a - b).abs() <= 1e-7 * b.abs() + 1e-12 * scale,
                    "epoch {k}, element ({i},{j}): file {a:e}, trials.csv {b:e}"
                );
            }
        }
    }
}

/// The lower triangles of an OEM's covariance blocks.
fn oem_covariances(text: &str) -> Vec<[[f64; 6]; 6]> {
    let mut out = Vec::new();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut inside = false;
    for l in text.lines().map(str::trim) {
        match l {
            "COVARIANCE_START" => inside = true,
            "COVARIANCE_STOP" => inside = false,
            _ if !inside || l.contains('=') || l.is_empty() => {}
            _ => {
                rows.push(l.split_whitespace().map(|x| x.parse().unwrap()).collect());
                if rows.len() == 6 {
                    let mut m = [[0.0; 6]; 6];
                    for (i, r) in rows.drain(..).enumerate() {
                        assert_eq!(r.len(), i + 1, "lower triangle");
                        for (j, x) in r.into_iter().enumerate() {
                            m[i][j] = x;
                            m[j][i] = x;
                        }
                    }
                    out.push(m);
                }
            }
        }
    }
    out
}

/// Sample covariance (n - 1) of six consecutive CSV columns starting at `first`,
/// by the one-pass textbook sums in f64 about the first row (shifted data).
fn csv_covariance(csv: &str, first: &str) -> [[f64; 6]; 6] {
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let c0 = header.iter().position(|h| *h == first).unwrap();
    let data: Vec<[f64; 6]> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            std::array::from_fn(|i| f[c0 + i].parse().unwrap())
        })
        .collect();
    let n = data.len() as f64;
    let shift = data[0];
    let mut sum = [0.0; 6];
    let mut sum2 = [[0.0; 6]; 6];
    for row in &data {
        for i in 0..6 {
            let di = row[i] - shift[i];
            sum[i] += di;
            for j in 0..6 {
                sum2[i][j] += di * (row[j] - shift[j]);
            }
        }
    }
    std::array::from_fn(|i| std::array::from_fn(|j| (sum2[i][j] - sum[i] * sum[j] / n) / (n - 1.0)))
}

/// Relative tolerance on the slope of the mean SMA against the executed delta-V.
/// The law `da = 2 a^2 v dv / mu` is vis-viva to first order; what it leaves out is
/// (i) the second-order term, `dv / v` times a few, about 1e-4 here; (ii) the J2
/// short-period part of the osculating-to-mean map: its eccentricity term
/// `(J2 R^2 / a) (3 cos^2 i - 1) / 2 * 3 e cos M` moves with the burn's change of
/// `e cos M` (`2 dv / v`), by `6.4 km * 0.72 * 6 / v = 3.6 km per km/s`, 2e-3 of the
/// law; (iii) the spread of the extra impulse over the 46 s burn arc (3 deg of orbit,
/// where `v` changes by under 1e-3). 1 % is several times their sum.
const LINEAR_LAW_REL_TOL: f64 = 0.01;

/// Relative tolerance on the in-track drift per km of SMA. The secular law leaves out
/// the periodic in-track terms (size `2 a de`, with `de = 2 dv / v` here about 1 %
/// of the drift) and J2's change of the mean motion (1e-3); 3 % covers both.
const DRIFT_LAW_REL_TOL: f64 = 0.03;

/// A study with only the maneuver magnitude error on: the mean (Brouwer-Lyddane)
/// SMA at the target epoch moves with the executed delta-V as the linear law of
/// vis-viva predicts, `dSMA = 2 a^2 v / mu dv`, with `a` and `v` of the nominal orbit
/// at burn cut-off; and the in-track offset at the target epoch follows the drift
/// law `dI = -(3/2) n t dSMA`.
#[test]
fn magnitude_error_alone_follows_the_linear_sma_law() {
    let (s, settings) = study();
    let mut only = only_source(settings, "maneuver_magnitude");
    only.trials = 12;
    let table = run_in_pool(2, &McModel::new(only).unwrap());
    let n = s.nominal();
    let nom_dv = n.outcome.executed_dv_kms.unwrap();
    let nom_sma = n.outcome.mean_sma_km.unwrap();

    // a and v at the nominal burn's cut-off, from a propagation of the nominal burn.
    let p = problem();
    let system =
        std::sync::Arc::new(PropulsionSystem::new(p.propulsion.as_ref().unwrap()).unwrap());
    let burn = apsis::targeter::scheduled_burn(
        system,
        p.dry_mass_kg().unwrap(),
        n.direction,
        n.burn_epoch,
        n.duration_s,
    );
    let prop = s.scenario().propagator().unwrap();
    let end_epoch = burn.end();
    let cut = prop
        .propagate(&n.burn_state, end_epoch, &[burn], None)
        .unwrap()
        .final_state;
    let osc =
        KeplerianElements::from_cartesian(&cut.position_km, &cut.velocity_kms, MU_EARTH_KM3S2)
            .unwrap();
    let v = cut.velocity_kms.norm();
    let law = 2.0 * osc.sma_km.powi(2) * v / MU_EARTH_KM3S2; // km per km/s

    let (mut sxy, mut sxx) = (0.0, 0.0);
    for row in &table.rows {
        let o = &row.outcome;
        // No state error: the planner's burn is the nominal one.
        assert!((o.burn_duration_s.unwrap() - n.duration_s).abs() < 1e-9);
        let dv = o.executed_dv_kms.unwrap() - nom_dv;
        let da = o.mean_sma_km.unwrap() - nom_sma;
        sxy += dv * da;
        sxx += dv * dv;
    }
    // The in-track drift law: dI = -(3/2) n t da (secular Clohessy-Wiltshire term).
    let mean_motion = (MU_EARTH_KM3S2 / nom_sma.powi(3)).sqrt();
    let t_s = (n.goal_epoch - n.burn_epoch).to_seconds();
    let drift = -1.5 * mean_motion * t_s;
    let ric = table.ric_offsets().unwrap();
    let (mut sia, mut saa) = (0.0, 0.0);
    for (row, (dr, _)) in table.rows.iter().zip(&ric) {
        let da = row.outcome.mean_sma_km.unwrap() - nom_sma;
        sia += dr.y * da;
        saa += da * da;
    }
    let drift_slope = sia / saa;
    eprintln!("in-track per SMA {drift_slope:.3} km/km, law {drift:.3}");
    assert!(
        (drift_slope / drift - 1.0).abs() < DRIFT_LAW_REL_TOL,
        "in-track slope {drift_slope} against the law {drift}"
    );
    let slope = sxy / sxx;
    eprintln!(
        "mean-SMA slope {slope:.4} km/(km/s), law {law:.4}, ratio - 1 = {:.2e}",
        slope / law - 1.0
    );
    assert!(
        sxx.sqrt() > 1e-4,
        "the draws must move the delta-V: {}",
        sxx.sqrt()
    );
    assert!(
        (slope / law - 1.0).abs() < LINEAR_LAW_REL_TOL,
        "slope {slope} km/(km/s) against the law {law}"
    );
}

/// Tolerance on the duration of the linear retarget against two propagated
/// Gauss-Newton steps, s. The burn moves the mean SMA by 0.103 km per second, so
/// 0.01 s is 1 m of SMA: a tenth of the 10 m precision the paper's sample size is
/// built on (section 3.2), i.e. the cheap retarget is invisible in the statistics.
/// Achieved (issue 24): up to 0.29 ms over the six trials at three times the Table 3
/// sigmas (the propagated steps themselves agree to 1e-4 s, the targeter's cost noise
/// floor), so the bound is 3e-3 s (10x; 0.01 s was 35x): a tenth of what the statistics
/// could absorb, and a regression of the linear prediction shows.
const RETARGET_TOL_S: f64 = 3e-3;

/// The cheap retarget (one Gauss-Newton step on residuals predicted from the nominal
/// sensitivities) gives the duration that two Gauss-Newton steps on propagated
/// residuals give, for trials with state, Cd and Cr errors.
#[test]
fn linear_retarget_matches_newton() {
    let (linear, settings) = study();
    let p = problem();
    let (_, flow) = montecarlo_settings(&p).unwrap();
    let newton = SingleBurnStudy::new(
        &p,
        FlowSettings {
            retarget: RetargetMethod::Newton,
            newton_steps: 2,
            ..flow
        },
    )
    .unwrap();
    let mut s = settings.clone();
    s.trials = 6;
    s.maneuver_magnitude.enabled = false;
    s.maneuver_direction.enabled = false;
    s.stochastic_acceleration.enabled = false;
    // Three times the Table 3 sigmas, so the retarget has something to do.
    s.initial_state.sigma_scale = 3.0;
    s.cd.sigma *= 3.0;
    s.cr.sigma *= 3.0;
    let model = McModel::new(s.clone()).unwrap();
    let a = linear.run(&model, Shard::WHOLE, true).unwrap();
    let b = newton.run(&model, Shard::WHOLE, true).unwrap();
    let mut moved = 0.0_f64;
    for (x, y) in a.rows.iter().zip(&b.rows) {
        let dx = x.outcome.burn_duration_s.unwrap();
        let dy = y.outcome.burn_duration_s.unwrap();
        moved = moved.max((dy - linear.nominal().design_duration_s).abs());
        eprintln!("trial {}: linear {dx:.6} s, newton {dy:.6} s", x.trial);
        assert!(
            (dx - dy).abs() < RETARGET_TOL_S,
            "trial {}: {dx} vs {dy}",
            x.trial
        );
    }
    eprintln!("largest retarget {moved:.4} s");
    // The errors did move the burn by more than the tolerance.
    assert!(moved > 10.0 * RETARGET_TOL_S, "largest retarget {moved} s");
}

/// Bounds on a trial's final mean SMA and eccentricity between the trials'
/// integrator of the bundled file (`[montecarlo.flow.integrator]`) and the
/// `[integrator]` defaults. The Monte Carlo standard error of a sigma estimated from
/// `n` trials is `sigma / sqrt(2 (n - 1))`: with 1200 trials, 0.612 km / 49 = 12.5 m
/// for the SMA and 4.7e-5 / 49 = 9.5e-7 for the mean eccentricity; a per-trial
/// difference under a tenth of those (1.25e-3 km, 9.5e-8, the bounds before issue 24)
/// cannot move the statistics by a visible amount. Achieved: 3.2e-10 km and 5.9e-14
/// over four trials, because the two settings differ only in the step limit and the
/// absolute tolerance and both coast by the same Störmer-Cowell method. The bounds are
/// the reference's own accuracy, not ten times that agreement: the defaults stay within
/// 4-17 mm of a tight run over three days (`prop_convergence.rs`), so 2e-5 km of SMA
/// (2 cm) and 2e-5 / a = 3e-9 of eccentricity; a bound at 10x the agreement would ask
/// the two settings to give the same bits, which is no accuracy claim.
const TRIAL_INTEGRATOR_SMA_KM: f64 = 2e-5;
const TRIAL_INTEGRATOR_ECC: f64 = 3e-9;

/// The trials' looser integrator gives each trial the final mean SMA and
/// eccentricity that the error-budget defaults give, to a tenth of the Monte Carlo
/// standard error of their sigmas; every error source on.
#[test]
fn trial_integrator_agrees_with_the_default() {
    let (fast, settings) = study();
    assert!(
        fast.flow().integrator.is_some(),
        "the bundled file sets the trials' integrator"
    );
    let p = problem();
    let (_, flow) = montecarlo_settings(&p).unwrap();
    let reference = SingleBurnStudy::new(
        &p,
        FlowSettings {
            integrator: None,
            ..flow
        },
    )
    .unwrap();
    let model = McModel::new(McSettings {
        trials: 4,
        ..settings.clone()
    })
    .unwrap();
    let a = fast.run(&model, Shard::WHOLE, true).unwrap();
    let b = reference.run(&model, Shard::WHOLE, true).unwrap();
    for (x, y) in a.rows.iter().zip(&b.rows) {
        let (x, y) = (&x.outcome, &y.outcome);
        let da = x.mean_sma_km.unwrap() - y.mean_sma_km.unwrap();
        let de = x.mean_ecc.unwrap() - y.mean_ecc.unwrap();
        eprintln!("mean SMA {:.3e} km, mean e {de:.2e}", da);
        assert!(da.abs() < TRIAL_INTEGRATOR_SMA_KM, "SMA {da} km");
        assert!(de.abs() < TRIAL_INTEGRATOR_ECC, "e {de}");
    }
}

/// Share of the osculating SMA variance that the regression gives `source`.
fn sma_share(r: &apsis::mc::report::McReport, source: &str) -> f64 {
    r.regression_shares
        .as_ref()
        .expect("a whole study has regression shares")
        .sources
        .iter()
        .find(|s| s.source == source)
        .and_then(|s| s.share_sma)
        .unwrap_or(0.0)
}

/// The paper's 1200-trial study with its stated error models, in both readings of
/// the stochastic term, into a temporary folder (the README's command writes
/// `results/fermi-2022-appendix-a-mc/`). The paper's finding holds in the prose
/// reading: "The major contributor of total dispersion in this study was determined
/// to be maneuver execution magnitude and direction error." In the literal 6x6
/// reading each 12-hourly kick also moves the position by `sqrt(q dt^3 / 3)` = 3.0
/// km per axis, and by vis-viva a radial offset `dr` at fixed velocity changes the
/// SMA by `2 (a / r)^2 dr`, about 6 km per kick, against the 0.6 km that execution
/// errors give: there the stochastic term must dominate.
#[test]
#[ignore = "about 2 x 1 min of CPU on two cores"]
fn full_study_1200_trials() {
    let dir = tempfile::tempdir().unwrap();
    let r =
        write_products(run_montecarlo(&problem(), dir.path(), &McOverrides::default()).unwrap())
            .unwrap();
    assert_eq!(r.trials, 1200);
    // The cut-off covariance of the dispersion OEM estimates the input covariance: a
    // sample variance of n normal draws has relative sd sqrt(2 / (n - 1)), 4.1 % at
    // n = 1200, so each diagonal element is within 4 sd (16 %).
    let oem = std::fs::read_to_string(dir.path().join("dispersion.oem")).unwrap();
    let input = montecarlo_settings(&problem()).unwrap().0.initial_state;
    let scale2 = input.sigma_scale * input.sigma_scale;
    let c0 = oem_covariances(&oem)[0];
    for i in 0..6 {
        let want = scale2 * input.covariance_km_kms[i][i];
        let rel = c0[i][i] / want - 1.0;
        assert!(
            rel.abs() < 4.0 * (2.0f64 / 1199.0).sqrt(),
            "element {i}: {rel:+.3}"
        );
    }
    let execution = sma_share(&r, "maneuver_magnitude") + sma_share(&r, "maneuver_direction");
    eprintln!(
        "prose reading: SMA sigma {:.3} km, execution share {execution:.3}",
        r.sma_km.std
    );
    assert!(execution > 0.5, "execution share {execution}");
    // The literal reading of equation 4: the full 6x6 factor, position rows too; the
    // rest unchanged (same seed, so the same normals).
    let mut p = problem();
    p.montecarlo
        .as_mut()
        .and_then(|v| v.as_table_mut())
        .and_then(|mc| mc.get_mut("stochastic_acceleration"))
        .and_then(|t| t.as_table_mut())
        .unwrap()
        .insert("kicks".into(), toml::Value::String("equation-4".into()));
    let v = write_products(
        run_montecarlo(&p, &dir.path().join("equation-4"), &McOverrides::default()).unwrap(),
    )
    .unwrap();
    let stochastic = sma_share(&v, "stochastic_acceleration");
    eprintln!(
        "equation 4 literal: SMA sigma {:.3} km, ecc sigma {:.6}, stochastic share {stochastic:.3}",
        v.sma_km.std, v.ecc.std
    );
    assert!(stochastic > 0.9, "stochastic share {stochastic}");
}
