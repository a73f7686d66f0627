//! The campaign's Jacobian from the variational equations ([`crate::variational`]) instead
//! of finite differences (issue 23, item 5).
//!
//! ## Why the plain linear steps were rejected (measured first)
//! `tests/optimize_linearity.rs` takes the bundled problem at its seed and, for every
//! variable, compares the central-difference Jacobian at the loop's step `h` and at `4 h`,
//! and the linear model's miss over one first-iteration trust step (1/16 orbit of offset,
//! 30 s of duration) with the symmetric second difference (the quadratic term):
//!
//! - the Jacobian does not depend on the step: `J(h)` and `J(4h)` agree to 1e-5 .. 4e-3
//!   relative on every entry above 1 % of its row (1 m of altitude over a trust step at
//!   the worst), so noise of the orbit measure, the integrators or the event timing is
//!   not what spoils the steps;
//! - the miss is the curvature: over 1/16 orbit of burn 4's or burn 5's offset the
//!   eccentricity-vector residuals miss their linear prediction by 0.05-0.13 (0.5-1.3 km),
//!   and the quadratic term accounts for 69-95 % of every miss above 0.02. The eccentricity vector a burn
//!   adds points along where the burn fires, `de = (2 dv / v) (cos L, sin L)`, so moving
//!   a burn by `dL` rotates an 18 km (burn 5) contribution: second order
//!   `18 km dL^2 / 2 = 1.4 km` at `dL = 2 pi / 16`. With the penalty weight 10 that is
//!   about 2 merit units against a predicted decrease of 0.38: rho = -5.4 at the first
//!   iteration. The durations are nearly linear (misses of 1e-3 at 30 s).
//!
//! Near the optimum the same holds at every radius, and the reason is the merit function:
//! in the bundled run (`results/fermi-2022-optimized/iterations.md`) the plain step at
//! radius 0.0156 (iteration 16) has rho = -15.2 and its second-order correction, over the
//! same predicted decrease, rho = 0.87. The merit is evaluated accurately (the corrected
//! candidate's actual decrease matches the model), so the plain candidate's loss is its
//! second-order constraint violation times the penalty weight, which no radius removes:
//! as the point nears the constraint manifold the predicted decrease (the reduced gradient
//! times the step) falls faster than the curvature term `lambda kappa |d|^2`. That is the
//! Maratos effect of the nonsmooth l1 exact penalty (Nocedal & Wright, *Numerical
//! Optimization*, 2nd ed., section 15.5), which the second-order correction is the textbook
//! remedy for. On the untuned lowering (`results/fermi-2022-lowering/iterations.md`)
//! plain steps are accepted away from the manifold (5 of 15 steps) and the corrections
//! near it (5 of 15). A merit without the effect (an augmented Lagrangian, a filter) is
//! what would let plain steps pass there; the engine does not have one.
//!
//! So exact derivatives alone do not make the plain steps acceptable: the linear model is
//! exact to first order and the offsets' trust steps are long for the curvature. What
//! exact derivatives do change is the cost: one integration of the variational equations
//! beside the trajectory replaces the 20 campaign simulations of the central differences.
//!
//! ## The chain
//! Variations are taken at fixed epochs. With `D_k = d x(t_cut,k+) / dp` (7 x n):
//!
//! ```text
//! D_k = Phi_k D_{k-1} - Phi(t_cut,k, t_ign,k) j(t_ign,k) dt_ign,k/dp + j(t_cut,k) dt_cut,k/dp
//! ```
//!
//! with `Phi_k` the transition matrix of segment `k` (coast to ignition, burn) and
//! `j = f_burn - f_coast` the jump of the derivative. `t_ign = c - d/2`, `t_cut = c + d/2`,
//! `c = t_ref + phi T` ([`super::plan`]). Each segment starts from the full-model state
//! the run recorded at the previous cut-off, so the J2 reference drifts over one segment
//! only.
//!
//! The orbit measure ([`crate::orbit_measure`]) of the state at `t0` (a cut-off, or the
//! end of the final coast) is `q = sum_i w_i q_B(x(t0 + s + i W / 72)) / sum w_i` with
//! `q_B` the Brouwer mean `(a, e_x, e_y)`, `s` the coast before the window and `W` two
//! anomalistic periods of the window's first state. Its variation (the chain rule):
//!
//! ```text
//! dq = sum_i w_i Q_i [Phi(t_i, t0) dx(t0) + f(t_i) (dt0 + (i/72) dW)] / sum w_i,
//! dW = W_x [Phi(t0 + s, t0) dx(t0) + f(t0 + s) dt0]
//! ```
//!
//! where `dt0` is the shift of the cut-off the window follows, `Q_i = d q_B / dx` and
//! `W_x = dW / dx` are central differences of the closed-form Brouwer transformation
//! (steps 1 m and 1 mm/s: no propagation, no noise). The residuals of
//! [`super::problem`] are closed-form functions of the measured orbits, the final mass
//! and the deorbit surrogate: the targets' and the band's derivatives are analytic, the
//! surrogate's a central difference of its closed form.
//!
//! ## What the truncated gradient costs (measured, `tests/optimize_linearity.rs`)
//! Rows compared entry by entry, each column scaled by its trust step, relative to the
//! row's largest entry, at the bundled seed:
//!
//! - in a point mass + J2 field (the variational model is then the flown one): at most
//!   3.0e-3 on the fuel and the target rows, the level of the differences' own error
//!   (their `J(h)` and `J(4h)` differ by up to 3.5e-3);
//! - in the full Table 1 field: at most 2.0e-2 (the semi-major axis row against burn 1's
//!   duration: the variational value falls from 0.5216 for burn 5 to 0.5144 per minute for
//!   burn 1, the differences stay at 0.522-0.525), 2.3e-3 and 9.5e-3 on the eccentricity
//!   rows, 5.6e-3 on the fuel;
//! - the fuel row is the physics exactly: with a tank whose state is the fuel used, the
//!   fuel is a function of the total burn time, so its derivative is the same for every
//!   duration (`q(m_N)`) and zero for every offset, which the differences reproduce only
//!   to 0.6 % and 6e-3 per orbit;
//! - the band rows of the early burns (inactive on the bundled problem) differ by up to
//!   100 % of their small entries: not used to judge, not asserted.
//!
//! On the bundled problem the loop then converges (15 iterations, every plain step still
//! rejected, see above) at 51.4589 kg against 51.4536 kg with differences: 5 g, within
//! the optimizer's 10 g same-optimum tolerance, on a valley flat to grams; the CPU time
//! of the whole command falls from 24.5 s to 9.9 s.

use nalgebra::{DMatrix, SMatrix, Vector3};

use super::model::CampaignModel;
use super::plan::DURATION_UNIT_S;
use super::problem::CampaignRun;
use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
use crate::orbit_measure::MeanApsides;
use crate::orbit_measure::MeanOrbit;
use crate::orbit_measure::{SAMPLES_PER_ORBIT, WINDOW_ORBITS};
use crate::scp::Jacobian;
use crate::variational::{Segment, State7, ThrustLaw, ZonalGravity};
use crate::{ApsisError, Result, SpacecraftState};

/// Row sensitivity of a measured orbit `(a, e_x, e_y)`: 7 state columns, then the epoch.
type MeasureRows = SMatrix<f64, 3, 8>;

fn state7(s: &SpacecraftState) -> State7 {
    let (r, v) = (s.position_km, s.velocity_kms);
    State7::from_column_slice(&[r.x, r.y, r.z, v.x, v.y, v.z, s.mass_kg])
}

fn spacecraft(y: &State7, like: &SpacecraftState) -> SpacecraftState {
    SpacecraftState {
        epoch: like.epoch,
        position_km: Vector3::new(y[0], y[1], y[2]),
        velocity_kms: Vector3::new(y[3], y[4], y[5]),
        mass_kg: y[6],
    }
}

/// The measured quantities of one point Brouwer state.
fn q_brouwer(y: &State7, like: &SpacecraftState) -> Result<[f64; 3]> {
    let m = MeanOrbit::point(&spacecraft(y, like))?;
    Ok([m.sma_km, m.ex, m.ey])
}

/// `d q_B / d x` (3 x 7, mass column zero) by central differences of the Brouwer
/// transformation (module docs).
fn q_partials(y: &State7, like: &SpacecraftState) -> Result<SMatrix<f64, 3, 7>> {
    let mut out = SMatrix::<f64, 3, 7>::zeros();
    for j in 0..6 {
        let h = if j < 3 { 1e-3 } else { 1e-6 };
        let (mut p, mut m) = (*y, *y);
        p[j] += h;
        m[j] -= h;
        let (qp, qm) = (q_brouwer(&p, like)?, q_brouwer(&m, like)?);
        for i in 0..3 {
            out[(i, j)] = (qp[i] - qm[i]) / (2.0 * h);
        }
    }
    Ok(out)
}

/// `dW / dx` of the window length (1 x 7).
fn window_partials(y: &State7, like: &SpacecraftState) -> Result<SMatrix<f64, 1, 7>> {
    let mut out = SMatrix::<f64, 1, 7>::zeros();
    for j in 0..6 {
        let h = if j < 3 { 1e-3 } else { 1e-6 };
        let (mut p, mut m) = (*y, *y);
        p[j] += h;
        m[j] -= h;
        let wp = crate::orbit_measure::window_s(&spacecraft(&p, like))?;
        let wm = crate::orbit_measure::window_s(&spacecraft(&m, like))?;
        out[(0, j)] = (wp - wm) / (2.0 * h);
    }
    Ok(out)
}

/// The measure's sensitivity to the state at `x0` and to the epoch its window follows,
/// the window starting `coast_s` after `x0` (module docs).
fn measure_rows(gravity: ZonalGravity, x0: &SpacecraftState, coast_s: f64) -> Result<MeasureRows> {
    let seg = Segment::coast(gravity);
    let y0 = state7(x0);
    // Where the window starts: the J2 reference, as the full model would be followed.
    let start = *seg
        .propagate(&y0, coast_s, &[])?
        .last()
        .expect("propagate returns the end");
    let w_s = crate::orbit_measure::window_s(&spacecraft(&start.state, x0))?;
    let n = (WINDOW_ORBITS * SAMPLES_PER_ORBIT as f64).round() as usize;
    let times: Vec<f64> = (0..=n)
        .map(|i| coast_s + w_s * i as f64 / n as f64)
        .collect();
    let samples = seg.propagate(&y0, coast_s + w_s, &times)?;
    let w_x = window_partials(&start.state, x0)?;
    let f_start = seg.derivative(&start.state)?;
    // dW = W_x Phi_s dx + W_x f_s dt0.
    let dw_dx = w_x * start.stm;
    let dw_dt = (w_x * f_start)[(0, 0)];
    let mut rows = MeasureRows::zeros();
    let mut wsum = 0.0;
    for (i, s) in samples.iter().take(n + 1).enumerate() {
        let w = (std::f64::consts::PI * i as f64 / n as f64).sin().powi(2);
        if w <= 0.0 {
            continue;
        }
        let q = q_partials(&s.state, x0)?;
        let f = seg.derivative(&s.state)?;
        let qf = q * f;
        let frac = i as f64 / n as f64;
        let dx = q * s.stm + qf * frac * dw_dx;
        for r in 0..3 {
            for c in 0..7 {
                rows[(r, c)] += w * dx[(r, c)];
            }
            rows[(r, 7)] += w * (qf[r] * (1.0 + frac * dw_dt));
        }
        wsum += w;
    }
    Ok(rows / wsum)
}

/// The derivatives of the closed-form apsis altitudes of `(a, e_x, e_y)` (2 x 3).
fn apsides_partials(o: &MeanOrbit) -> SMatrix<f64, 2, 3> {
    let e = o.ecc();
    // At e = 0 the altitudes have a kink; central differences there give the mean slope 0.
    let (ux, uy) = if e > 1e-12 {
        (o.ex / e, o.ey / e)
    } else {
        (0.0, 0.0)
    };
    let a = o.sma_km;
    SMatrix::<f64, 2, 3>::new(1.0 - e, -a * ux, -a * uy, 1.0 + e, a * ux, a * uy)
}

/// The state sensitivities along the chain: `D = dx/dp` (7 x n) at the final cut-off,
/// `E = dt_cut/dp` (1 x n) of that cut-off, and the measured orbit's `dq/dp` (3 x n)
/// after each burn (the last one after the final coast).
struct ChainSensitivities {
    d: DMatrix<f64>,
    post_burn: Vec<DMatrix<f64>>,
    final_q: DMatrix<f64>,
}

/// Burn `k` of the chain flown in the variational model from `from` (the previous
/// cut-off state of the run): `D` carried through the coast to ignition and the burn,
/// plus the columns of burn `k`'s own offset and duration (`t_ign = c - d/2`,
/// `t_cut = c + d/2`, `dc/dphi = T`, `d` in minutes). Returns the new `D`, its `E`
/// and the run's cut-off state.
fn burn_sensitivity(
    model: &CampaignModel,
    plan: &super::plan::Plan,
    run: &CampaignRun,
    (gravity, k): (ZonalGravity, usize),
    from: &SpacecraftState,
    d: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DMatrix<f64>, SpacecraftState)> {
    let n = d.ncols();
    let half = 0.5 * DURATION_UNIT_S;
    let b = &run.burns[k];
    let coast_s = seconds(from.epoch, b.ignition).max(0.0);
    let coast = Segment::coast(gravity);
    let at_ign = *coast
        .propagate(&state7(from), coast_s, &[])?
        .last()
        .expect("end");
    let slot = &plan.slots[k];
    let burn = Segment {
        gravity,
        thrust: Some(ThrustLaw::new(
            model.system.clone(),
            &slot.burn_type.direction(),
            model.dry_mass_kg,
        )?),
    };
    let at_cut = *burn
        .propagate(&at_ign.state, b.duration_s.max(0.0), &[])?
        .last()
        .expect("end");
    let end = b
        .end_state
        .ok_or_else(|| ApsisError::Numerical(format!("{}: no cut-off state in the run", b.name)))?;
    let j_cut = burn.thrust_rate(&at_cut.state)?;
    // Phi_burn j_ign through the flow's own identity Phi_burn f_burn(t_ign) =
    // f_burn(t_cut): Phi_burn j_ign = f_burn(t_cut) - Phi_burn f_coast(t_ign). The
    // mass column of Phi_burn, which the kinks of a tabulated thrust curve spoil
    // (the thrust slope jumps 80-fold at a knot), then does not enter.
    let phi_burn_j =
        burn.derivative(&at_cut.state)? - at_cut.stm * coast.derivative(&at_ign.state)?;
    let phi = at_cut.stm * at_ign.stm;
    let mut d_new = DMatrix::<f64>::zeros(7, n);
    let phi_d = to_dmatrix(&phi) * d;
    d_new.copy_from(&phi_d);
    // t_ign = c - d/2, t_cut = c + d/2; dc/dphi = T, d in minutes.
    let (c_phi, c_dur) = (2 * k, 2 * k + 1);
    let t = slot.period_s;
    for r in 0..7 {
        d_new[(r, c_phi)] += -phi_burn_j[r] * t + j_cut[r] * t;
        d_new[(r, c_dur)] += phi_burn_j[r] * half + j_cut[r] * half;
    }
    let mut e_cut = DMatrix::zeros(1, n);
    e_cut[(0, c_phi)] = t;
    e_cut[(0, c_dur)] = half;
    Ok((d_new, e_cut, end))
}

/// The sensitivities of the whole chain (module docs): burn after burn from the
/// initial state, the measured orbit before each later burn and after the final coast.
fn chain_sensitivities(
    model: &CampaignModel,
    plan: &super::plan::Plan,
    run: &CampaignRun,
    gravity: ZonalGravity,
) -> Result<ChainSensitivities> {
    let nb = plan.len();
    let n = 2 * nb;
    let mut d = DMatrix::<f64>::zeros(7, n);
    // d t_cut / dp of the last cut-off (the epoch the next window follows).
    let mut e_cut = DMatrix::<f64>::zeros(1, n);
    let mut post_burn: Vec<DMatrix<f64>> = Vec::with_capacity(nb);
    let mut from = model.initial;
    for k in 0..nb {
        if k > 0 {
            let rows = measure_rows(gravity, &from, 0.0)?;
            post_burn.push(measured(&rows, &d, &e_cut));
        }
        (d, e_cut, from) = burn_sensitivity(model, plan, run, (gravity, k), &from, &d)?;
    }
    let final_rows = measure_rows(gravity, &from, model.final_coast_s)?;
    let final_q = measured(&final_rows, &d, &e_cut);
    post_burn.push(final_q.clone());
    Ok(ChainSensitivities {
        d,
        post_burn,
        final_q,
    })
}

/// The terminal equality rows (`problem::TargetOrbit::residuals`) in the measured
/// final orbit `o`, carried to the plan by `final_q`: the semi-major axis, and the
/// eccentricity vector for a circular target or its magnitude otherwise, per `l` km.
fn terminal_rows(model: &CampaignModel, o: &MeanOrbit, final_q: &DMatrix<f64>) -> DMatrix<f64> {
    let l = model.scaling.alt_unit_km;
    let mut eq_rows: Vec<[f64; 3]> = vec![[1.0 / l, 0.0, 0.0]];
    if model.target.is_circular() {
        eq_rows.push([o.ex / l, o.sma_km / l, 0.0]);
        eq_rows.push([o.ey / l, 0.0, o.sma_km / l]);
    } else {
        let e = o.ecc().max(1e-300);
        eq_rows.push([e / l, o.sma_km * o.ex / e / l, o.sma_km * o.ey / e / l]);
    }
    DMatrix::from_fn(eq_rows.len(), final_q.ncols(), |r, c| {
        (0..3).map(|i| eq_rows[r][i] * final_q[(i, c)]).sum()
    })
}

/// The reserve row `g = (reserve - (m_N - dry - unusable - deorbit(orbit, m_N))) / F`, the
/// orbit [`CampaignModel::deorbit_orbit`]'s:
/// the deorbit model's partials in the final apsides and mass by central differences
/// (steps 1 m and 1 g), with the final orbit's and mass' sensitivities `final_q`, `dm`.
fn reserve_row(
    model: &CampaignModel,
    run: &CampaignRun,
    final_q: &DMatrix<f64>,
    dm: &[f64],
) -> Result<Vec<f64>> {
    let fu = model.scaling.fuel_unit_kg;
    let deorbit = &model.reserve.deorbit;
    let fa = model.deorbit_orbit(&run.final_mean);
    let dd = |dp_km: f64, da_km: f64, dmass: f64| -> Result<f64> {
        let orbit = MeanApsides {
            perigee_alt_km: fa.perigee_alt_km + dp_km,
            apogee_alt_km: fa.apogee_alt_km + da_km,
        };
        deorbit.deorbit_fuel_kg(&orbit, run.final_mass_kg + dmass)
    };
    let (hk, hm) = (1e-3, 1e-3);
    let dd_dp = (dd(hk, 0.0, 0.0)? - dd(-hk, 0.0, 0.0)?) / (2.0 * hk);
    let dd_da = (dd(0.0, hk, 0.0)? - dd(0.0, -hk, 0.0)?) / (2.0 * hk);
    let dd_dm = (dd(0.0, 0.0, hm)? - dd(0.0, 0.0, -hm)?) / (2.0 * hm);
    // The deorbit's orbit: a circular target's depends on `a` alone
    // (`CampaignModel::deorbit_orbit`).
    let apf = if model.deorbit_on_sma_alone() {
        SMatrix::<f64, 2, 3>::new(1.0, 0.0, 0.0, 1.0, 0.0, 0.0)
    } else {
        apsides_partials(&run.final_mean)
    };
    Ok((0..dm.len())
        .map(|c| {
            let dper: f64 = (0..3).map(|i| apf[(0, i)] * final_q[(i, c)]).sum();
            let dapo: f64 = (0..3).map(|i| apf[(1, i)] * final_q[(i, c)]).sum();
            let ddeorbit = dd_dp * dper + dd_da * dapo + dd_dm * dm[c];
            (-dm[c] + ddeorbit) / fu
        })
        .collect())
}

/// The Jacobian of the campaign's residuals ([`super::problem`], module table) at the run
/// `run` of the plan `plan` (module docs).
pub fn variational_jacobian(
    model: &CampaignModel,
    plan: &super::plan::Plan,
    run: &CampaignRun,
) -> Result<Jacobian> {
    let nb = plan.len();
    let n = 2 * nb;
    let env = model.propagator.dynamics.environment(model.initial.epoch)?;
    let pole = env.eme2000_to_ecef.row(2).transpose();
    let gravity = ZonalGravity {
        mu_km3s2: MU_EARTH_KM3S2,
        radius_km: R_EARTH_KM,
        j2: crate::elements::mean::J2_EARTH_GMAT,
        pole,
    };
    let ChainSensitivities {
        d,
        post_burn,
        final_q,
    } = chain_sensitivities(model, plan, run, gravity)?;

    let s = model.scaling;
    let (l, fu) = (s.alt_unit_km, s.fuel_unit_kg);
    // Objective: fuel / F = (m0 - m_N) / F.
    let dm = d.row(6).into_owned();
    let objective: Vec<f64> = dm.iter().map(|v| -v / fu).collect();
    // Terminal residuals (problem::TargetOrbit::residuals).
    let o = run.final_mean;
    let equalities = terminal_rows(model, &o, &final_q);
    // Band rows per burn, then the reserve.
    let mut inequalities = DMatrix::<f64>::zeros(2 * nb + 1, n);
    for k in 0..nb {
        let orbit = if k + 1 < nb {
            run.burns[k + 1].previous_orbit.unwrap_or(o)
        } else {
            o
        };
        let ap = apsides_partials(&orbit);
        for c in 0..n {
            let dp: f64 = (0..3).map(|i| ap[(0, i)] * post_burn[k][(i, c)]).sum();
            let da: f64 = (0..3).map(|i| ap[(1, i)] * post_burn[k][(i, c)]).sum();
            inequalities[(2 * k, c)] = -dp / l;
            inequalities[(2 * k + 1, c)] = da / l;
        }
    }
    // Reserve: g = (reserve - (m_N - dry - unusable - deorbit(apsides, m_N))) / F.
    let dm: Vec<f64> = dm.iter().copied().collect();
    for (c, g) in reserve_row(model, run, &final_q, &dm)?
        .into_iter()
        .enumerate()
    {
        inequalities[(2 * nb, c)] = g;
    }
    Ok(Jacobian {
        objective,
        equalities,
        inequalities,
    })
}

/// `dq/dp = R_x D + R_t E` (3 x n) for a measure with rows `R`.
fn measured(rows: &MeasureRows, d: &DMatrix<f64>, e: &DMatrix<f64>) -> DMatrix<f64> {
    let n = d.ncols();
    DMatrix::from_fn(3, n, |r, c| {
        (0..7).map(|i| rows[(r, i)] * d[(i, c)]).sum::<f64>() + rows[(r, 7)] * e[(0, c)]
    })
}

fn to_dmatrix(m: &SMatrix<f64, 7, 7>) -> DMatrix<f64> {
    DMatrix::from_fn(7, 7, |r, c| m[(r, c)])
}

fn seconds(a: hifitime::Epoch, b: hifitime::Epoch) -> f64 {
    super::plan::seconds_between(a, b)
}
