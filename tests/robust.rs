//! The chance-constrained reserve (issue 22): the second-order cone of the SCvx
//! subproblems against a closed form, and the bad-input refusals of
//! `[optimizer] reserve_probability`.

mod common;

use apsis::optimize::robust::{normal_cdf, normal_quantile};
use apsis::scp::{self, ConeTerm, Evaluation, ScpProblem, ScpSettings, ScpStatus};
use common::{apsis, problem, stderr, write_problem};
use nalgebra::DMatrix;

/// A scalar Gaussian chance constraint: the margin is `N(x, a^2 x^2 + b^2)` (a mean the
/// design buys, with a spread that grows with it), the cost is `x`, and the requirement
/// `P(margin >= r) >= p`, i.e. `x - z_p sqrt(a^2 x^2 + b^2) >= r`. The optimum is the
/// root of `(x - r)^2 = z^2 (a^2 x^2 + b^2)` above `r`: a closed form the cone must reach.
struct ScalarChance {
    a: f64,
    b: f64,
    r: f64,
    z: f64,
}

impl ScalarChance {
    fn sigma(&self, x: f64) -> [f64; 2] {
        [self.a * x, self.b]
    }
    fn closed_form(&self) -> f64 {
        let (a, b, r, z) = (self.a, self.b, self.r, self.z);
        // (1 - z^2 a^2) x^2 - 2 r x + r^2 - z^2 b^2 = 0, larger root.
        let qa = 1.0 - z * z * a * a;
        let qb = -2.0 * r;
        let qc = r * r - z * z * b * b;
        (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa)
    }
}

impl ScpProblem for ScalarChance {
    fn n_vars(&self) -> usize {
        1
    }
    fn n_equalities(&self) -> usize {
        0
    }
    fn n_inequalities(&self) -> usize {
        1
    }
    fn evaluate(&self, p: &[f64]) -> apsis::Result<Evaluation> {
        let s = self.sigma(p[0]);
        let sd = (s[0] * s[0] + s[1] * s[1]).sqrt();
        Ok(Evaluation {
            objective: p[0],
            equalities: vec![],
            inequalities: vec![self.r - p[0] + self.z * sd],
        })
    }
    fn scales(&self) -> Vec<f64> {
        vec![1.0]
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0], vec![100.0])
    }
    fn cone_dimensions(&self) -> Vec<(usize, usize)> {
        vec![(0, 2)]
    }
    fn cone_terms(&self, p: &[f64], _v: &Evaluation) -> Option<apsis::Result<Vec<ConeTerm>>> {
        let s = self.sigma(p[0]);
        Some(Ok(vec![ConeTerm {
            inequality: 0,
            vector: vec![self.z * s[0], self.z * s[1]],
            jacobian: DMatrix::from_column_slice(2, 1, &[self.z * self.a, 0.0]),
        }]))
    }
}

/// The SCvx loop with the cone reaches the closed-form optimum, where the probability is
/// exactly `p`. Tolerance 1e-6 on `x` (about 10 units): the engine's feasibility
/// tolerance 1e-6 on the constraint, divided by its slope `1 - z a^2 x / sd` (0.8 here).
#[test]
fn the_cone_meets_the_closed_form_of_a_scalar_gaussian() {
    for (p, a) in [(0.99, 0.05), (0.999, 0.1), (0.9, 0.0)] {
        let z = normal_quantile(p);
        let problem = ScalarChance {
            a,
            b: 1.0,
            r: 9.0,
            z,
        };
        let settings = ScpSettings {
            tol_feasibility: 1e-8,
            max_iterations: 100,
            ..ScpSettings::default()
        };
        let out = scp::solve(&problem, &[20.0], &settings).unwrap();
        assert_eq!(out.status, ScpStatus::Converged, "p {p}");
        let x = out.p[0];
        let exact = problem.closed_form();
        assert!((x - exact).abs() < 1e-6, "p {p}: {x} against {exact}");
        let sd = ((a * x).powi(2) + 1.0).sqrt();
        let reached = normal_cdf((x - 9.0) / sd);
        assert!((reached - p).abs() < 1e-6, "p {p}: reached {reached}");
    }
}

/// The cone's model is exact for this problem (the margin's mean and sd are linear and a
/// norm of a linear map in `x`), so from a start far off a single subproblem with a large
/// trust region lands on the optimum in its first accepted step: the subproblem is a true
/// SOCP, not a linearisation.
#[test]
fn one_subproblem_solves_an_exact_cone_model() {
    let z = normal_quantile(0.99);
    let problem = ScalarChance {
        a: 0.05,
        b: 1.0,
        r: 9.0,
        z,
    };
    let settings = ScpSettings {
        tol_feasibility: 1e-8,
        trust_radius_initial: 50.0,
        trust_radius_max: 50.0,
        max_iterations: 100,
        ..ScpSettings::default()
    };
    let out = scp::solve(&problem, &[40.0], &settings).unwrap();
    assert_eq!(out.status, ScpStatus::Converged);
    assert!((out.p[0] - problem.closed_form()).abs() < 1e-6);
    // A linearised constraint would need several steps from 40 (the sd's slope changes
    // along the way); the cone's first accepted step already lands on the optimum, to the
    // solver's tolerance (Clarabel's 1e-8 gap, scaled by x ~ 12: 1e-6 with margin).
    let first = out
        .iterations
        .iter()
        .find(|r| r.accepted)
        .expect("a step is accepted");
    assert!(
        (first.objective - problem.closed_form()).abs() < 1e-6,
        "first accepted step at {} against {}",
        first.objective,
        problem.closed_form()
    );
}

/// The bundled robust problem with `[optimizer] reserve_probability` replaced by `value`
/// (`None`: the key removed), and optionally without its `[montecarlo]` table.
fn robust_variant(value: Option<&str>, keep_montecarlo: bool) -> String {
    let text = std::fs::read_to_string(problem("fermi-2022-robust.toml")).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        if line.starts_with("# The campaign Monte Carlo.") && !keep_montecarlo {
            break;
        }
        if line.starts_with("reserve_probability") {
            if let Some(v) = value {
                out.push_str(&format!("reserve_probability = {v}\n"));
            }
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// p outside (0.5, 0.99999], or a chance constraint without a campaign error model, is
/// refused with exit 2 naming `optimizer.reserve_probability` (and the value), before any
/// optimization; the output folder gets nothing.
#[test]
fn a_bad_reserve_probability_is_refused_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    for (value, keep) in [("0.5", true), ("1.0", true), ("0.3", true), ("0.99", false)] {
        let file = write_problem(dir.path(), "bad.toml", &robust_variant(Some(value), keep));
        let out_dir = dir.path().join(format!("out-{value}-{keep}"));
        let out = apsis(
            dir.path(),
            &[
                "optimize",
                file.to_str().unwrap(),
                "--output",
                out_dir.to_str().unwrap(),
                "--quiet",
            ],
        );
        let err = stderr(&out);
        assert_eq!(
            out.status.code(),
            Some(2),
            "p = {value}, montecarlo {keep}: {err}"
        );
        assert!(err.contains("optimizer.reserve_probability"), "{err}");
        assert!(err.contains(value.trim_end_matches(".0")), "{err}");
        if !keep {
            assert!(err.contains("[montecarlo]"), "{err}");
        }
        assert!(!out_dir.join("optimize.json").exists());
    }
}

/// The linear-covariance model of a problem's hand design, and its campaign Monte Carlo
/// trials: for each trial, the margin's deviation from the nominal against the model's
/// `c . w` with the trial's own draws `w`. Returns (residual RMS, deviation RMS, model sd).
fn lincov_against_trials(name: &str, trials: u64) -> (f64, f64, f64) {
    use apsis::mc::campaign_mc::CampaignStudy;
    use apsis::optimize::problem::{DeorbitModel, ImpulsiveDeorbit};
    use apsis::optimize::robust::{lincov, mass_flow_exponent, BurnLine, ErrorModel};
    use apsis::orbit_measure::MeanApsides;
    use apsis::propulsion::thruster::PropulsionSystem;
    use apsis::schema::montecarlo_campaign::CampaignMcSettings;
    use std::sync::Arc;
    let p = apsis::schema::problem::Problem::from_file(&problem(name)).unwrap();
    let settings: CampaignMcSettings = p.montecarlo.clone().unwrap().try_into().unwrap();
    let study = CampaignStudy::new(&p, settings.clone()).unwrap();
    let campaign = p.campaign.clone().unwrap();
    let system = Arc::new(
        PropulsionSystem::new(&apsis::schema::problem::propulsion_config(&p).unwrap()).unwrap(),
    );
    let dry = p.dry_mass_kg().unwrap();
    let initial = apsis::scenario::initial_state(&p).unwrap();
    let beta = mass_flow_exponent(&system, initial.mass_kg - dry).unwrap();
    let errors = ErrorModel::from_settings(&settings, beta);
    let deorbit: Box<dyn DeorbitModel> = Box::new(ImpulsiveDeorbit {
        system: system.clone(),
        dry_mass_kg: dry,
        perigee_steps_km: p.eol.clone().unwrap().perigee_steps_km,
        bias_kg: 0.0,
    });
    let nominal = study.nominal().unwrap();
    // dD/dk of the full EOL model, as the optimizer's set-up takes it (from the seed).
    let d_k = {
        let mut q = p.clone();
        let mut cfg = q.optimizer.clone().unwrap_or_default();
        cfg.reserve_probability = Some(0.99);
        q.optimizer = Some(cfg);
        let s = apsis::optimize::setup(&q).unwrap();
        s.model
            .reserve
            .chance
            .as_ref()
            .unwrap()
            .deorbit_per_thrust_scale_kg
    };
    let mut before = MeanApsides::point(&initial).unwrap();
    let lines: Vec<BurnLine> = nominal
        .burns
        .iter()
        .zip(&campaign.burns)
        .map(|(b, spec)| {
            let line = BurnLine {
                burn_type: spec.burn_type,
                delta_v_m_s: b.executed_dv_m_s,
                fuel_kg: b.fuel_kg,
                fixed_duration: spec.duration_s.is_some(),
                before,
                // The hand design's goals are altitudes: at the circularisation kink
                // the semi-major axis goal follows the trial's burn point.
                goal_follows_burn_point: spec.duration_s.is_none(),
            };
            before = MeanApsides {
                perigee_alt_km: b.post_perigee_alt_km,
                apogee_alt_km: b.post_apogee_alt_km,
            };
            line
        })
        .collect();
    let final_orbit = MeanApsides {
        perigee_alt_km: nominal.final_perigee_alt_km,
        apogee_alt_km: nominal.final_apogee_alt_km,
    };
    let model = lincov(
        &errors,
        &lines,
        &final_orbit,
        dry + nominal.fuel_remaining_kg,
        nominal.margin_kg,
        deorbit.as_ref(),
        d_k,
    )
    .unwrap();
    let n = lines.len();
    if std::env::var("APSIS_DEBUG_LINCOV").is_ok() {
        eprintln!(
            "{name}: c = {:?} sd {} lines {lines:?}",
            model.contributions_kg, model.margin_sigma_kg
        );
    }
    let runs = study.run(trials, true).unwrap();
    let (mut res2, mut dev2) = (0.0, 0.0);
    for t in &runs {
        let d = settings.draws(t.trial, n);
        let mut w = vec![(d.thrust_scale - 1.0) / errors.sigma_thrust_scale];
        w.extend(d.burns.iter().map(|b| b.magnitude_z));
        w.extend(errors.calibration_burns.iter().map(|&j| d.measurement_z[j]));
        let predicted: f64 = model
            .contributions_kg
            .iter()
            .zip(&w)
            .map(|(c, w)| c * w)
            .sum();
        let actual = t.margin_kg - nominal.margin_kg;
        if std::env::var("APSIS_DEBUG_LINCOV").is_ok() {
            eprintln!(
                "{name} trial {}: actual {actual:+.4} predicted {predicted:+.4} w {w:?}",
                t.trial
            );
        }
        res2 += (actual - predicted).powi(2);
        dev2 += actual * actual;
    }
    let k = runs.len() as f64;
    ((res2 / k).sqrt(), (dev2 / k).sqrt(), model.margin_sigma_kg)
}

/// The linear model against the Monte Carlo, trial by trial (a second code path: the
/// closed loop flown by the full-fidelity trial, every burn re-designed by the targeter
/// and the deorbit by the full EOL model): with each trial's own draws the model's
/// prediction of the margin's deviation leaves a residual RMS below 25 % of the
/// deviations' RMS, i.e. it explains more than 94 % of the variance. The Monte Carlo's own
/// regression on the same draws explains 99.3 % (results/fermi-2022-table2-mc/DISCUSSION.md:
/// an 8 % residual); the model's impulsive geometry and the 1 deg direction error it
/// leaves out (first-order zero) take the rest. And the model's sd against the sample's
/// RMS deviation, within three standard errors of a sample sd (1/sqrt(2 n)).
#[test]
fn lincov_predicts_the_campaign_trials_of_the_hand_design() {
    const N: u64 = 16;
    let (res, dev, sd) = lincov_against_trials("fermi-2022-table2-mc.toml", N);
    assert!(
        res < 0.25 * dev,
        "residual {res:.4} kg against deviations {dev:.4} kg"
    );
    let se = 1.0 / (2.0 * N as f64).sqrt();
    assert!(
        (sd / dev - 1.0).abs() < 3.0 * se,
        "model sd {sd:.4} kg, sample {dev:.4} kg"
    );
}

/// The same check on the problem nobody tuned the model on (another mass, thruster,
/// scale-factor convention and epoch: problems/smallsat-2027-robust.toml).
#[test]
fn lincov_predicts_the_trials_of_an_untuned_problem() {
    const N: u64 = 16;
    let (res, dev, sd) = lincov_against_trials("smallsat-2027-robust.toml", N);
    assert!(
        res < 0.25 * dev,
        "residual {res:.4} kg against deviations {dev:.4} kg"
    );
    let se = 1.0 / (2.0 * N as f64).sqrt();
    assert!(
        (sd / dev - 1.0).abs() < 3.0 * se,
        "model sd {sd:.4} kg, sample {dev:.4} kg"
    );
}

/// What the linear model and the campaign Monte Carlo say about one written plan.
struct PlanCheck {
    /// The optimizer's full-EOL margin of the plan and the Monte Carlo's nominal, kg.
    optimizer_margin_kg: f64,
    mc_nominal_margin_kg: f64,
    /// The trials' mean margin, kg, and its standard error.
    mc_mean_kg: f64,
    mc_mean_se_kg: f64,
    /// Standard deviation (about their means) of the trials' margins less the nominal
    /// and `c . w`, of the trials' margins, and the model's sd, kg.
    residual_kg: f64,
    deviation_kg: f64,
    sd_kg: f64,
}

/// The plan `plan` (a `plan.json` under results/) on the bundled problem `name`: the
/// linear model as the optimizer computes it (`ChanceConstraint::of_run` of the loop's
/// simulation of the plan) against `trials` campaign Monte Carlo trials of the same plan,
/// each with its own draws.
fn lincov_against_plan_trials(name: &str, plan: &str, trials: u64) -> PlanCheck {
    use apsis::mc::campaign_mc::CampaignStudy;
    use apsis::optimize::flight_plan::{flight_plan, read_plan};
    use apsis::schema::montecarlo_campaign::CampaignMcSettings;
    let p = apsis::schema::problem::Problem::from_file(&problem(name)).unwrap();
    let settings: CampaignMcSettings = p.montecarlo.clone().unwrap().try_into().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let plan = read_plan(&root.join(plan), &p).unwrap();
    let setup = apsis::optimize::setup(&p).unwrap();
    let run = setup.model.simulate(&plan).unwrap();
    let end = run.burns.last().and_then(|b| b.end_state).unwrap();
    let eol = setup.full_eol(&end).unwrap();
    let chance = setup.model.reserve.chance.as_ref().unwrap();
    let model = chance.of_run(&run, &setup.model.reserve).unwrap();
    let study =
        CampaignStudy::with_plan(&p, settings.clone(), flight_plan(&plan, "plan", "test")).unwrap();
    let nominal = study.nominal().unwrap();
    let runs = study.run(trials, true).unwrap();
    let n = plan.slots.len();
    let sigma_k = settings.thrust_scale.sigma_fraction;
    let mut residuals = Vec::new();
    let margins: Vec<f64> = runs.iter().map(|t| t.margin_kg).collect();
    for t in &runs {
        let d = settings.draws(t.trial, n);
        let mut w = vec![(d.thrust_scale - 1.0) / sigma_k];
        w.extend(d.burns.iter().map(|b| b.magnitude_z));
        w.extend(
            chance
                .errors
                .calibration_burns
                .iter()
                .map(|&j| d.measurement_z[j]),
        );
        let predicted: f64 = model
            .contributions_kg
            .iter()
            .zip(&w)
            .map(|(c, w)| c * w)
            .sum();
        residuals.push(t.margin_kg - nominal.margin_kg - predicted);
    }
    let k = runs.len() as f64;
    let sd_about_mean = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / k;
        (
            m,
            (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (k - 1.0)).sqrt(),
        )
    };
    let (mean, sd) = sd_about_mean(&margins);
    let (_, residual_sd) = sd_about_mean(&residuals);
    if std::env::var("APSIS_DEBUG_LINCOV").is_ok() {
        eprintln!(
            "{plan:?}: c = {:?} sd {}",
            model.contributions_kg, model.margin_sigma_kg
        );
    }
    PlanCheck {
        optimizer_margin_kg: eol.margin_kg,
        mc_nominal_margin_kg: nominal.margin_kg,
        mc_mean_kg: mean,
        mc_mean_se_kg: sd / k.sqrt(),
        residual_kg: residual_sd,
        deviation_kg: sd,
        sd_kg: model.margin_sigma_kg,
    }
}

/// The deterministic optimum of Fermi (results/fermi-2022-optimized/plan.json) flown on
/// the robust problem (the same loop and error model). Its last burn circularises: the
/// far side ends 39 m above the burn point, where the model used to swap the apsides'
/// names and hold the opposite apsis, and put the margin sd 42 % above the Monte Carlo's
/// (module docs of `optimize::robust`, eq. 4). Against the campaign Monte Carlo of the
/// same plan (a second code path: every burn re-designed by the targeter, the deorbit
/// by the full EOL model):
/// - one end-of-life margin: the optimizer's full-EOL margin of the plan is the Monte
///   Carlo's nominal to 0.02 kg (the two fly the same plan through different
///   propagations; 0.002 kg apart when written);
/// - the model's sd is the trials' sd within three standard errors of a sample sd
///   (`1 / sqrt(2 n)`);
/// - its prediction with each trial's own draws leaves a residual (about its mean) below
///   75 % of the trials' sd: the full-EOL deorbit's scatter with its start phase on a
///   circular orbit is beyond any linear model (the best linear fit of 200 trials on
///   their draws leaves 0.29 kg of 0.77 kg, 37 %; the model 41 % on those 200, 64 % on
///   these 24);
/// - the mean: the nominal is not above the trials' mean by more than three standard
///   errors (the constraint's mean is not optimistic), and the trials' mean is not above
///   it by more than half a model sd (the second-order gain the linear model leaves out:
///   +0.28 +- 0.05 kg, 0.37 sd, in 200 trials).
#[test]
fn lincov_predicts_the_trials_of_the_deterministic_optimum() {
    const N: u64 = 24;
    let c = lincov_against_plan_trials(
        "fermi-2022-robust.toml",
        "results/fermi-2022-optimized/plan.json",
        N,
    );
    assert!(
        (c.optimizer_margin_kg - c.mc_nominal_margin_kg).abs() < 0.02,
        "optimizer {:.4} kg, Monte Carlo nominal {:.4} kg",
        c.optimizer_margin_kg,
        c.mc_nominal_margin_kg
    );
    let se = 1.0 / (2.0 * N as f64).sqrt();
    assert!(
        (c.sd_kg / c.deviation_kg - 1.0).abs() < 3.0 * se,
        "model sd {:.4} kg, sample {:.4} kg",
        c.sd_kg,
        c.deviation_kg
    );
    assert!(
        c.residual_kg < 0.75 * c.deviation_kg,
        "residual {:.4} kg against deviations {:.4} kg",
        c.residual_kg,
        c.deviation_kg
    );
    let gap = c.mc_mean_kg - c.optimizer_margin_kg;
    assert!(
        gap > -3.0 * c.mc_mean_se_kg && gap < 0.5 * c.sd_kg,
        "Monte Carlo mean {:.4} +- {:.4} kg against the model's {:.4} kg (sd {:.4} kg)",
        c.mc_mean_kg,
        c.mc_mean_se_kg,
        c.optimizer_margin_kg,
        c.sd_kg
    );
}

/// A plan of `problems/fermi-2022-robust.toml` on the circular target (`a e` within 2 mm
/// of 0, the semi-major axis 5 m short) with burn 2 at 10.117 s, 0.117 s above its 10 s
/// least duration: nearer than the loop's 0.195 s difference step, so the loop's
/// Jacobian takes burn 2's duration column one-sided (forward). The twentieth iterate
/// of the run that ended `max-iterations` before the fix (offsets in orbits, durations
/// in minutes).
const CIRCULAR_ITERATE: [f64; 10] = [
    -0.09448799413479651,
    0.46394712403422983,
    -0.1003392584996634,
    0.16861979209274447,
    0.07953401144540583,
    1.0106696065318546,
    -0.10231529511573657,
    3.148159167045252,
    -0.09526888263152819,
    3.6572132704918974,
];

/// Issue 22: the robust loop's plain steps had `rho` -0.31..-0.44 at every radius down to
/// 2e-4 (a linear model wrong to first order). The cause: the reserve row's deorbit fuel
/// depends on the final apsides `a (1 -+ |e|)`, a cone kink at `e = 0` where a circular
/// target keeps every iterate, so burn 2's one-sided duration column took one side of it
/// (0.452 against the central 0.731 per minute: a reserve gain no step keeping `e = 0`
/// collects). `CampaignModel::deorbit_orbit` costs a circular target's deorbit on `a`.
///
/// Two properties a differentiable model has, at that plan:
/// 1. the loop's one-sided column of the reserve row equals a central difference inside
///    the box (at a quarter of the step) to the truncation and noise level;
/// 2. the Taylor test: along the subproblem's step at radius 1e-3 (lambda 10), the
///    reserve row's true change over its linear prediction, and the ratio `rho` of the
///    merit's actual to predicted decrease, tend to 1 as the step shrinks (t = 1, 1/8).
///
/// About 30 full-model campaign evaluations (about 10 s of CPU, release).
#[test]
fn the_reserve_row_is_first_order_accurate_on_a_circular_final_orbit() {
    use apsis::optimize::{self, program::CampaignProblem, seed};
    use apsis::scp::subproblem::{SolverLimits, Subproblem, SubproblemData};
    let parsed =
        apsis::schema::problem::Problem::from_file(&problem("fermi-2022-robust.toml")).unwrap();
    let setup = optimize::setup(&parsed).unwrap();
    let start = seed::repair_spacing(
        &setup.model,
        &setup.seed().unwrap(),
        setup.config.max_offset_orbits,
    )
    .unwrap();
    let (model, _) = optimize::run::calibrated_model(&setup, &start).unwrap();
    let mut cp = CampaignProblem::new(
        model,
        start,
        setup.scp.trust_radius_max,
        setup.config.max_offset_step_orbits,
    );
    cp.max_offset_orbits = setup.config.max_offset_orbits;
    let p = CIRCULAR_ITERATE.to_vec();
    let value = cp.evaluate(&p).unwrap();
    // On the kink: the eccentricity rows within 2 mm (2e-7 of 10 km) of 0.
    assert!(
        value.equalities[1].abs() < 1e-6 && value.equalities[2].abs() < 1e-6,
        "{:?}",
        value.equalities
    );
    let (lower, upper) = cp.bounds();
    let h = cp.fd_steps();
    let col = 3; // burn 2's duration
    assert!(p[col] - h[col] < lower[col], "the column must be one-sided");
    let lin = scp::linearize::linearize(&cp, &p, value.clone(), true).unwrap();
    let reserve = cp.n_inequalities() - 1;
    let g_at = |d: f64| {
        let mut q = p.clone();
        q[col] += d;
        cp.evaluate(&q).unwrap().inequalities[reserve]
    };
    let hc = 0.25 * h[col];
    let central = (g_at(hc) - g_at(-hc)) / (2.0 * hc);
    let one_sided = lin.jac_inequalities[(reserve, col)];
    let rel = (one_sided - central).abs() / central.abs();
    println!("reserve row, burn 2 duration: one-sided {one_sided:.6}, central {central:.6}, rel {rel:.2e}");
    // Measured 2.2e-4 (0.38 before the fix).
    assert!(
        rel < 1e-3,
        "one-sided {one_sided} against central {central}"
    );

    // The Taylor test along the subproblem's step.
    let (radius, lambda) = (1e-3, 10.0);
    let scales = cp.scales();
    let mut sub = Subproblem::new(
        cp.n_vars(),
        cp.n_equalities(),
        cp.n_inequalities(),
        &scales,
        (&lower, &upper),
        &cp.linear_constraints(),
        SolverLimits {
            max_iterations: setup.scp.solver_max_iterations,
            time_limit_s: setup.scp.solver_time_limit_s,
            proximal_weight: setup.scp.proximal_weight,
        },
    )
    .unwrap()
    .with_cones(&cp.cone_dimensions())
    .unwrap();
    let data = SubproblemData {
        lin: &lin,
        p: &p,
        radius,
        penalty_weight: lambda,
        curvature: None,
    };
    let x = sub
        .solve(&data, setup.scp.almost_solved_max_residual)
        .unwrap()
        .step_scaled;
    let dp: Vec<f64> = x.iter().zip(&scales).map(|(a, s)| a * s).collect();
    let gd: f64 = (0..dp.len())
        .map(|c| lin.jac_inequalities[(reserve, c)] * dp[c])
        .sum();
    // The size of the row's first-order terms along the step: what its error is taken
    // against (the step slides along the active reserve, so `G d` itself is near 0).
    let g_size: f64 = (0..dp.len())
        .map(|c| (lin.jac_inequalities[(reserve, c)] * dp[c]).abs())
        .sum();
    let j_old = value.merit(lambda);
    for t in [1.0, 0.125] {
        let q: Vec<f64> = (0..p.len())
            .map(|i| (p[i] + t * dp[i]).clamp(lower[i], upper[i]))
            .collect();
        let e = cp.evaluate(&q).unwrap();
        let xt: Vec<f64> = x.iter().map(|v| v * t).collect();
        let rho = (j_old - e.merit(lambda)) / (j_old - sub.model_merit(&data, &xt));
        let miss = (e.inequalities[reserve] - value.inequalities[reserve] - t * gd) / (t * g_size);
        println!(
            "t = {t}: rho {rho:.5}, reserve row: g {:.3e}, miss of G d {miss:.2e} of its terms {:.3e}",
            value.inequalities[reserve],
            t * g_size
        );
        // Measured (the reserve active, g = -1.1e-8): rho 0.9836 and 0.9980, the reserve
        // row's miss 5.8e-5 and 1.8e-5 of its terms; before the fix rho -0.44 at every t
        // (a wrong first derivative).
        assert!((rho - 1.0).abs() < 0.05, "t = {t}: rho {rho}");
        assert!(miss.abs() < 5e-4, "t = {t}: reserve miss {miss}");
    }
}
