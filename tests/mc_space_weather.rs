//! The F10.7 / ap scale uncertainty of the Monte Carlo (issue 12 item 5):
//! `[montecarlo.space_weather] f107_scale_sigma, ap_scale_sigma`.
//!
//! Physics first: a higher solar flux heats the thermosphere and raises the density
//! at a fixed altitude, so over a multi-day coast the semi-major axis decays more
//! (King-Hele, *Satellite Orbits in an Atmosphere*, 1987, ch. 3:
//! `da/dt = -rho (Cd A / m) sqrt(mu a)` for a near-circular orbit); the same holds
//! for the geomagnetic index ap. Then the Monte Carlo: the factors move the final
//! SMA the way that law says, and their regression share is reported beside the
//! other sources.

use std::path::PathBuf;

use apsis::dynamics::spaceweather::FluxScale;
use apsis::elements::mean::mean_elements;
use apsis::mc::flow::{montecarlo_settings, only_source, source_regressors};
use apsis::mc::shares::regression_shares;
use apsis::mc::single_burn::SingleBurnStudy;
use apsis::mc::{McModel, Shard};
use apsis::propagate::Propagator;
use apsis::scenario::Scenario;
use apsis::schema::problem::Problem;
use hifitime::Duration;

fn problem() -> Problem {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    Problem::from_file(&root.join("problems/fermi-2022-appendix-a-mc.toml"))
        .expect("the bundled Monte Carlo problem parses")
}

/// Coast length of the decay check, s: three days, as a campaign's checkout wait.
const COAST_S: f64 = 3.0 * 86_400.0;

/// Mean SMA after a three-day coast of the Appendix A state (no burn) with the
/// space-weather factors `scale`, km.
fn mean_sma_after_coast(scenario: &Scenario, scale: FluxScale) -> f64 {
    let library = scenario.library.with_flux_scale(scale).unwrap();
    let prop = Propagator::new(
        std::sync::Arc::new(library.dynamics(scenario.coefficients).unwrap()),
        scenario.settings,
    );
    let end = scenario.initial.epoch + Duration::from_seconds(COAST_S);
    let fin = prop
        .propagate(&scenario.initial, end, &[], None)
        .unwrap()
        .final_state;
    mean_elements(&fin.position_km, &fin.velocity_kms)
        .unwrap()
        .sma_km
}

/// Scale 1.3 on F10.7 decays the orbit more than 1.0, and 1.0 more than 0.7; a
/// doubled ap decays it more than the nominal ap. The three coasts differ only in
/// the drag inputs, so the Brouwer short-period residue (the same along all of
/// them to well below a metre) cancels in the differences.
#[test]
fn higher_flux_decays_the_orbit_more() {
    let p = problem();
    let epoch = apsis::scenario::initial_state(&p).unwrap().epoch;
    let scenario = Scenario::new(p, epoch + Duration::from_seconds(COAST_S)).unwrap();
    let f = |f107: f64, ap: f64| mean_sma_after_coast(&scenario, FluxScale { f107, ap });
    let (low, nominal, high, storm) = (f(0.7, 1.0), f(1.0, 1.0), f(1.3, 1.0), f(1.0, 2.0));
    // Without drag the mean SMA over three days stays within metres; the decay with
    // drag is measured against the no-drag coast.
    let no_drag = {
        let mut q = problem();
        q.force_model.drag = None;
        let s = Scenario::new(q, epoch + Duration::from_seconds(COAST_S)).unwrap();
        mean_sma_after_coast(&s, FluxScale::NOMINAL)
    };
    let decay_m = |a: f64| (no_drag - a) * 1e3;
    eprintln!(
        "3-day drag decay of the mean SMA: F10.7 x0.7 {:.1} m, x1.0 {:.1} m, x1.3 {:.1} m; \
         ap x2 {:.1} m",
        decay_m(low),
        decay_m(nominal),
        decay_m(high),
        decay_m(storm)
    );
    assert!(decay_m(low) > 0.0, "drag lowers the orbit");
    assert!(decay_m(nominal) > decay_m(low), "F10.7 x1.0 against x0.7");
    assert!(decay_m(high) > decay_m(nominal), "F10.7 x1.3 against x1.0");
    assert!(decay_m(storm) > decay_m(nominal), "ap x2 against x1");
}

/// With only the space-weather factors drawn, every trial's final mean SMA falls
/// as its F10.7 factor rises (ap held nominal): the correlation is close to -1. With
/// every source on, the factors' regression share of the SMA variance is positive and
/// their first-order variance is that of the same draws with the space weather alone.
#[test]
fn space_weather_factors_disperse_the_sma_with_the_physical_sign() {
    let p = problem();
    let (settings, flow) = montecarlo_settings(&p).unwrap();
    let study = SingleBurnStudy::new(&p, flow).unwrap();
    let arc = study.post_burn_arc();

    let mut alone = only_source(&settings, "space_weather");
    alone.space_weather.f107_scale_sigma = 0.3;
    alone.space_weather.ap_scale_sigma = 0.0;
    alone.trials = 8;
    let model = McModel::new(alone).unwrap();
    let table = study.run(&model, Shard::WHOLE, true).unwrap();
    let x: Vec<f64> = (0..table.rows.len() as u64)
        .map(|i| model.plan(i, arc).unwrap().flux_scale.f107.ln())
        .collect();
    let y: Vec<f64> = table
        .rows
        .iter()
        .map(|r| r.outcome.mean_sma_km.unwrap())
        .collect();
    let corr = correlation(&x, &y);
    let spread_m = (y.iter().cloned().fold(f64::MIN, f64::max)
        - y.iter().cloned().fold(f64::MAX, f64::min))
        * 1e3;
    eprintln!("F10.7 alone: corr(ln k, mean SMA) = {corr:.4}, SMA range {spread_m:.2} m");
    assert!(
        corr < -0.9,
        "higher F10.7 must mean a lower final SMA: {corr}"
    );

    let mut with = settings.clone();
    with.space_weather.f107_scale_sigma = 0.2;
    with.space_weather.ap_scale_sigma = 0.3;
    with.trials = 30;
    let model = McModel::new(with.clone()).unwrap();
    let table = study.run(&model, Shard::WHOLE, true).unwrap();
    let plans: Vec<_> = (0..30).map(|i| model.plan(i, arc).unwrap()).collect();
    let sources = source_regressors(&plans, &with);
    let k = sources
        .iter()
        .position(|s| s.source == "space_weather")
        .expect("a space_weather group when the factors are drawn");
    let y: Vec<f64> = table
        .rows
        .iter()
        .map(|r| r.outcome.mean_sma_km.unwrap())
        .collect();
    let shares = regression_shares(&y, &sources).unwrap();
    let share = shares.shares()[k];
    // A second path to the same figure: the same 30 trials with the space weather alone
    // (each source draws from its own stream, so the factors are the same draws) give
    // the variance the factors cause by themselves, which the regression's first-order
    // variance of the group must match. Not closely: the response is not linear in the
    // factors (a linear fit of the alone run explains 88 % of its variance) and a 1e-4
    // share is estimated beside sources that carry the rest; 3.5e-5 against 4.7e-5 km^2
    // is achieved (-25 %), and a factor 2 either way is the bound (issue 24: the check was
    // only `share > 0`).
    let mut sw_only = only_source(&with, "space_weather");
    sw_only.trials = 30;
    let model = McModel::new(sw_only).unwrap();
    let alone: Vec<f64> = study
        .run(&model, Shard::WHOLE, true)
        .unwrap()
        .rows
        .iter()
        .map(|r| r.outcome.mean_sma_km.unwrap())
        .collect();
    let n = alone.len() as f64;
    let m = alone.iter().sum::<f64>() / n;
    let v_alone = alone.iter().map(|a| (a - m).powi(2)).sum::<f64>() / (n - 1.0);
    eprintln!(
        "every source on, 30 trials: space-weather share of the mean-SMA variance {:.2e} \
         (R^2 {:.4}); its first-order variance {:.3e} km^2 against {v_alone:.3e} km^2 with the \
         space weather alone ({:+.1e} relative)",
        share,
        shares.r_squared,
        shares.variances[k],
        shares.variances[k] / v_alone - 1.0
    );
    assert!(share > 0.0, "share {share}");
    let ratio = shares.variances[k] / v_alone;
    assert!(
        (0.5..2.0).contains(&ratio),
        "space-weather variance {} km^2 against {v_alone} km^2 alone",
        shares.variances[k]
    );
}

fn correlation(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    sxy / (sxx * syy).sqrt()
}
