//! Why the SCvx loop's plain linear steps were rejected (issue 23, item 5, first step):
//! Jacobian error, or true curvature of the residuals over the trust region?
//!
//! On the bundled problem (`problems/fermi-2022-optimized.toml`, full Table 1 model) at the
//! seed plan, for every variable `p_i`:
//!
//! 1. the central-difference Jacobian at the loop's step `h` and at `4 h`: their difference
//!    is the Jacobian's own error (noise of the orbit measure, the integrators and the
//!    event timing fall as `1/h`, truncation grows as `h^2`);
//! 2. one step `delta` of the loop's first trust radius (0.5 scaled: 1/16 orbit of offset,
//!    30 s of duration) each way: the misprediction of the linear model
//!    `h(p + delta) - h(p) - J delta` against the symmetric second difference
//!    `(h(p + delta) + h(p - delta) - 2 h(p)) / 2`, the quadratic term. If the two agree,
//!    the misprediction is curvature, not a wrong Jacobian.
//!
//! The numbers are printed (they are the measurement the module docs of
//! `apsis::optimize::variational` quote); the assertions are the two physical facts the
//! finding rests on, each with its tolerance. Heavy (about 100 full-model campaign
//! evaluations): `cargo test --release --test suite -- --ignored optimize_linearity::`.

use std::path::Path;

use apsis::io::problem::Problem;
use apsis::optimize::{self, problem::CampaignProblem, seed};
use apsis::scp::ScpProblem;
use rayon::prelude::*;

#[test]
#[ignore]
fn plain_steps_fail_on_curvature_not_on_jacobian_error() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/fermi-2022-optimized.toml");
    let problem = Problem::from_file(&path).unwrap();
    let setup = optimize::setup(&problem).unwrap();
    let start = seed::repair_spacing(
        &setup.model,
        &setup.seed().unwrap(),
        setup.config.max_offset_orbits,
    )
    .unwrap();
    let cp = CampaignProblem::new(
        setup.model.clone(),
        start.clone(),
        setup.scp.trust_radius_max,
        setup.config.max_offset_step_orbits,
    );
    let p0 = start.to_vector();
    let n = cp.n_vars();
    let h = cp.fd_steps();
    let scales = cp.scales();
    let radius = setup.scp.trust_radius_initial;
    let f0 = cp.evaluate(&p0).unwrap();
    let eval = |i: usize, d: f64| {
        let mut q = p0.clone();
        q[i] += d;
        let e = cp.evaluate(&q).unwrap();
        e.equalities
    };
    // For each variable: -4h, -h, +h, +4h, -delta, +delta.
    let rows: Vec<[Vec<f64>; 6]> = (0..n)
        .into_par_iter()
        .map(|i| {
            let delta = radius * scales[i];
            [
                eval(i, -4.0 * h[i]),
                eval(i, -h[i]),
                eval(i, h[i]),
                eval(i, 4.0 * h[i]),
                eval(i, -delta),
                eval(i, delta),
            ]
        })
        .collect();
    let names = cp.variable_names();
    let m = f0.equalities.len();
    let mut worst_jac_rel = 0.0_f64;
    let mut worst_unexplained = 0.0_f64;
    println!("variable | residual | J(h) | J(4h) | rel diff | linear miss at delta | quadratic term | miss - quadratic");
    for i in 0..n {
        let delta = radius * scales[i];
        let r = &rows[i];
        for k in 0..m {
            let j_h = (r[2][k] - r[1][k]) / (2.0 * h[i]);
            let j_4h = (r[3][k] - r[0][k]) / (8.0 * h[i]);
            let miss = r[5][k] - f0.equalities[k] - j_h * delta;
            let quad = 0.5 * (r[5][k] + r[4][k] - 2.0 * f0.equalities[k]);
            let scale = j_h.abs().max(j_4h.abs());
            // Entries far below the row's largest carry no information on their own.
            let row_max = (0..n)
                .map(|jj| ((rows[jj][2][k] - rows[jj][1][k]) / (2.0 * h[jj]) * scales[jj]).abs())
                .fold(0.0, f64::max);
            let rel = (j_h - j_4h).abs() / scale.max(1e-300);
            if scale * scales[i] > 1e-2 * row_max {
                worst_jac_rel = worst_jac_rel.max(rel);
            }
            if miss.abs() > 1e-3 {
                worst_unexplained = worst_unexplained.max((miss - quad).abs() / miss.abs());
            }
            println!(
                "{} | h[{k}] | {j_h:+.6e} | {j_4h:+.6e} | {rel:.2e} | {miss:+.3e} | {quad:+.3e} | {:+.3e}",
                names[i],
                miss - quad
            );
        }
    }
    println!("worst relative Jacobian difference h vs 4h (entries above 1 % of their row): {worst_jac_rel:.2e}");
    println!("worst share of a linear miss above 1e-3 not explained by the quadratic term: {worst_unexplained:.2e}");
    // The Jacobian is step-independent to 1e-3 (measured 1e-5 to 1e-4, see the printout):
    // it is not what spoils the steps.
    assert!(worst_jac_rel < 1e-3, "{worst_jac_rel}");
    // The misprediction of a trust-radius step is its quadratic term (the odd cubic term
    // is what is left, measured below 30 %).
    assert!(worst_unexplained < 0.3, "{worst_unexplained}");
}
