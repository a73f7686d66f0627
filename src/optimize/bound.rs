//! An independent lower bound on the campaign fuel.
//!
//! ## Impulsive minimum
//! Between two coplanar coaxial orbits, the least total delta-V of any impulsive transfer
//! whose radius ratio is below 11.94 is that of the two-impulse Hohmann-type transfer with
//! both impulses at apsides (Hohmann 1925; for coaxial ellipses, Marec 1979, *Optimal Space
//! Trajectories*, ch. 6, and Lawden's primer-vector conditions): no number of burns and no
//! placement can beat it, which is what makes it a bound. With mean apsis radii
//! `(r_p0, r_a0)` at the start and `(r_p1, r_a1)` at the target, and
//! `v(r; r') = sqrt(mu (2/r - 2/(r + r')))` the speed at apsis `r` of the `r x r'` orbit
//! ([`crate::apsides::apsis_speed_kms`]),
//! the candidates are the four apsidal sequences: from the start perigee or apogee to a
//! transfer orbit whose far apsis is the target perigee or apogee, then a second impulse
//! there. [`impulsive_minimum_m_s`] evaluates all four and takes the least. For 506 x 526 km to
//! 563 x 563 km it gives 25.791 m/s (the design notes' 25.79 m/s); Table 2's own path
//! (circularise at 526 km, then Hohmann to 563 km) needs 25.791 m/s as well, to 0.1 mm/s.
//!
//! ## Fuel
//! The rocket equation `m_f = m_0 (1 - exp(-dV / c))` with the largest effective exhaust
//! velocity `c = thrust / mass flow` the propulsion system reaches over the fuel range of
//! the campaign (the blow-down Isp and the problem's scale-factor convention): a larger `c`
//! can only lower the fuel, so the bound stays a bound when the Isp varies.
//!
//! ## Finite-burn loss
//! A tangential burn of duration `d` centred on an apsis spans the arc `2 phi` with
//! `phi = n d / 2`. Gauss's equations for a near-circular orbit give its changes
//! `da = 2 a dV / v` (independent of where it fires) and `|de| = (2 dV / v) sin(phi)/phi`:
//! the arc loses the fraction `1 - sin(phi)/phi ~ phi^2 / 6` of the eccentricity change,
//! and that part of the raise goes into the burn's own apsis instead of the opposite one.
//! In a campaign that only raises (every Table 2 burn), the leaked raise is needed anyway
//! and later burns are shortened by as much, so the first-order cosine loss costs no fuel.
//! What remains is of second order in `e`: the speed at the burn point is `v_c (1 +- e)`, so
//! an arc around perigee (apogee) loses (gains) the fraction `e (1 - sin(phi)/phi)` of the
//! energy it would have given at the apsis. [`finite_burn_loss_m_s`] sums that signed term;
//! it is added to the bound only when positive, so the bound never exceeds the true minimum
//! through it. The naive cosine loss `sum dV (phi / sin(phi) - 1)` is also reported, as the
//! upper estimate if none of the leaked raise were used.
//!
//! ## Why the two-body minimum is not a bound here
//! The target is a *mean* orbit and the dynamics are not two-body. The Hohmann figure is
//! the minimum between Keplerian orbits; in the 70 x 70 field the mean semi-major axis an
//! impulse buys depends on where it fires, and a mean-element measure read at the last
//! cut-off (`burn-end`) swings by hundreds of metres around the orbit, so a plan can land
//! below the vis-viva figure without beating physics. It is reported
//! ([`LowerBound::impulsive_delta_v_m_s`]) as the textbook reference, not as the bound.
//! Neither is [`full_model_impulsive`] (two impulses at the mean apsides in the full model):
//! it is one feasible impulsive plan, an upper estimate of the impulsive optimum.
//!
//! ## Jacobi bound (the bound)
//! In the frame rotating with the Earth at `w`, the gravity field (zonal and tesseral, any
//! degree) is static, and the Jacobi constant
//!
//! ```text
//! C = |v|^2 / 2 - U(r) - w . (r x v)            (inertial r, v; U the full field potential)
//! ```
//!
//! is conserved by gravity alone. Differentiating, with `a` the non-gravitational
//! acceleration, `dC/dt = (v - w x r) . a = v_rel . a` (the `U` and `w . (r x grad U)` terms
//! cancel because `dU/dt = grad U . v_rel`). Hence:
//!
//! - **thrust** `F/m` raises C at most at `|v_rel| |F/m|`, so over a campaign
//!   `C gain <= V dV`, where `dV = int |F/m| dt` is the total finite-burn delta-V and `V`
//!   the largest `|v_rel|` during a burn;
//! - **drag** against an atmosphere that co-rotates (the drag model's) is `-k |v_rel| v_rel`:
//!   `dC/dt = -k |v_rel|^3 <= 0`, it only lowers C;
//! - **Sun and Moon**: their perturbing acceleration is the gradient of a potential `R`
//!   (slowly varying in time), so `int v_rel . grad R dt = [R] - int dR/dt dt - int (w x r) .
//!   grad R dt`, bounded by `2 R_max + 5 n_b R_max T + w r a_max T` with
//!   `R_max = mu_b r^2 / (d - r)^3` (closest approach `d`, lunar perigee 356,000 km,
//!   perihelion), `a_max = 2 mu_b r / (d - r)^3`, `n_b` the body's mean motion and `T` the
//!   campaign window;
//! - **solar pressure** (non-conservative, with shadow): at most `V a_srp T` with `a_srp`
//!   at the perihelion flux on the dry mass.
//!
//! So every plan that ends with Jacobi constant `C_f` needs
//! `dV >= (C_f - C_0 - budget) / V`. The final orbit is the *measured* orbit
//! ([`crate::orbit_measure`]): a weighted average of the point Brouwer mean elements over
//! the two orbits after the final coast. A weighted average never exceeds the largest
//! value averaged, so some instant `t*` of that window has a point mean semi-major axis at
//! or above the measured one, hence above the target's less its tolerance. After the last
//! cut-off drag only lowers C and the Sun, Moon and solar pressure are in the budget (whose
//! window runs to the end of the measuring window), so `C_f >= C(t*) - budget`, and
//! `C(t*)` is at least the least C over the states whose point mean elements are that
//! semi-major axis, the target eccentricity, an inclination within [`INC_SWING_RAD`] of the
//! start's (the point value's swing, which tangential burns do not change), any node,
//! perigee and anomaly. [`jacobi_over_mean_orbit`] samples that set on a grid (72
//! anomalies x 36 nodes: the node stands for the Earth's rotation under the orbit, the
//! anomaly for the phase) at both ends of the inclination range, less [`GRID_MARGIN`] of
//! the sampled spread for what falls between grid points. The elements are taken in axes
//! aligned with the Earth-fixed frame, so that the inclination is the one to the true
//! equator that the field conserves: in J2000 axes a node grid would tilt the orbit
//! against the true equator by the pole's motion since 2000 and spread C about seven times
//! wider (8.2e-3 instead of 1.2e-3 km^2/s^2 at 563 km, of which the pole's tilt alone,
//! `2 w h sin i delta`, is 7.2e-3; `tests/optimize_bound.rs`, `spread_of_the_target_set`). The eccentricity
//! enters C only through `w . h ~ w sqrt(mu a (1 - e^2)) cos i`, below 2e-6 km^2/s^2 for
//! `e < 1e-3`, and is taken at the target's. `V` is the largest `|v_rel|` of the initial
//! state and of the grids of the start and target mean orbits. The fuel follows from the
//! rocket equation (above). The derivation assumes what [`JacobiBound::assumptions`] lists. On Fermi's
//! 506 x 526 to 563 x 563 km raise the bound lies about 0.25 m/s below the two-body
//! 25.79 m/s: an energy argument does not see the eccentricity change, and the target set
//! spreads C by 1.2e-3 km^2/s^2 (the ~290 m swing of the point Brouwer mean semi-major axis
//! in the 70 x 70 field, which any instant of the window may show).
//!
//! ## Lowerings
//! A lowering must take C down, and drag helps, so the bound needs a ceiling on what drag
//! can do. By the argument above with the inequalities reversed: the measured semi-major
//! axis is at most the target's plus its tolerance, so some instant `t*` of the measuring
//! window has a point mean semi-major axis at or below that, and `C(t*)` is at most the
//! largest C of the target set taken there (`C` rises with `a`: `dC/da = n a (n - w cos
//! i) / 2 > 0`), plus [`GRID_MARGIN`] of its spread. Then
//!
//! ```text
//! C_0 - C(t*) = -int v_rel . a_thrust dt + int k |v_rel|^3 dt - int v_rel . a_perturbation dt
//!            <= V dV + D + budget,
//! D = 0.5 rho_max Cd A / m_dry  V_d^3  T.
//! ```
//!
//! `rho_max` is the density model's upper envelope
//! ([`crate::dynamics::drag::AtmosphereModel::upper_envelope_kg_m3`]: for Jacchia-Roberts
//! every input at its largest, the fluxes at the space-weather file's maxima, the diurnal
//! and semiannual factors at theirs) at the lowest height a plan may reach: the band
//! minimum (every post-burn mean perigee is held above it) less [`OSCULATING_DIP_KM`].
//! `V_d` is the largest `|v_rel|` of a bound orbit in the band: in Earth-fixed axes
//! `|v_rel|^2 = v^2 - 2 w h cos i + w^2 (x^2 + y^2)`, with `v^2 = mu (2/r - 1/a)` at the
//! lowest radius and the largest semi-major axis, `h = sqrt(mu p) >= sqrt(mu r_min)` and
//! `i` the start's inclination plus [`INC_DRIFT_RAD`] (tangential burns keep the plane);
//! the least mass is the dry mass and `T` the window of the perturbation budget. So
//! `dV >= (C_0 - C_max(a_t + tol) - D - budget) / V`.
//!
//! **Closed form.** Between circular orbits of radii `a_0 > a_1` at inclination `i` in the
//! two-body field, `C = -mu / (2a) - w sqrt(mu a) cos i` and the largest relative speed on
//! the lower orbit is `V = sqrt(v_1^2 - 2 w v_1 a_1 cos i + w^2 a_1^2)`, so
//!
//! ```text
//! dV >= [ mu/2 (1/a_1 - 1/a_0) - w cos i sqrt(mu) (sqrt(a_0) - sqrt(a_1)) - D - budget ] / V.
//! ```
//!
//! To first order in `da = a_0 - a_1` the bracket is `(da / 2a) v (v - w a cos i)` and
//! `V ~ v - w a cos i`, so without drag the bound is the Hohmann figure `v da / 2a`: the
//! energy argument loses nothing on a circular-to-circular change. For 563 -> 540 km the
//! full-model bound lies within the target sets' spread of this closed form
//! (`tests/optimize_bound.rs`). The drag term is small at these heights: D is a few
//! 1e-3 km^2/s^2 over a few days, against 0.09 km^2/s^2 of C to lose.
//!
//! Checked against the full model in `tests/optimize_bound.rs`: C is conserved on a coast
//! to 2e-5 km^2/s^2 while its terms swing by 1e-2, and 1 m/s tangential impulses at 36
//! positions raise it at most at the bound's rate (7.1703 against V = 7.1741 km/s) and
//! land no lower than the set minimum (least margin 4e-5 km^2/s^2).

use serde::{Deserialize, Serialize};

use super::plan::seconds_between;
use super::problem::BurnRecord;
use crate::apsides::apsis_speed_kms;
use crate::constants::{
    AU_KM, C_LIGHT_M_S, EARTH_ROTATION_RAD_S, MU_EARTH_KM3S2, MU_MOON_KM3S2, MU_SUN_KM3S2,
    R_EARTH_KM,
};
use crate::dynamics::drag::AtmosphereModel;
use crate::orbit_measure::Apsis;
use crate::orbit_measure::MeanApsides;
use crate::propulsion::burn::fuel_for_delta_v_kg;
use crate::propulsion::thruster::PropulsionSystem;
use crate::schema::campaign::burn_apsis;
use crate::{Result, SpacecraftState};

/// One candidate two-impulse apsidal transfer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ApsidalTransfer {
    /// Where the first impulse fires (`"start perigee"`, ...).
    pub first_at: String,
    /// Where the second impulse fires.
    pub second_at: String,
    /// First impulse, m/s.
    pub first_m_s: f64,
    /// Second impulse, m/s.
    pub second_m_s: f64,
    /// Total, m/s.
    pub total_m_s: f64,
}

/// The four two-impulse apsidal transfers from `start` to `target` (mean apsis altitudes),
/// least total first.
pub fn apsidal_transfers(start: &MeanApsides, target: &MeanApsides) -> Vec<ApsidalTransfer> {
    let r = |h: f64| R_EARTH_KM + h;
    let (rp0, ra0) = (r(start.perigee_alt_km), r(start.apogee_alt_km));
    let (rp1, ra1) = (r(target.perigee_alt_km), r(target.apogee_alt_km));
    let mut out = Vec::new();
    for (r_first, r_first_other, first_name) in
        [(rp0, ra0, "start perigee"), (ra0, rp0, "start apogee")]
    {
        for (r_second, r_second_other, second_name) in
            [(rp1, ra1, "target perigee"), (ra1, rp1, "target apogee")]
        {
            // Transfer orbit r_first x r_second; the first impulse changes the speed at
            // r_first from the start orbit's to the transfer orbit's, the second from the
            // transfer orbit's at r_second to the target orbit's.
            let first = (apsis_speed_kms(r_first, r_second)
                - apsis_speed_kms(r_first, r_first_other))
            .abs();
            let second = (apsis_speed_kms(r_second, r_second_other)
                - apsis_speed_kms(r_second, r_first))
            .abs();
            out.push(ApsidalTransfer {
                first_at: first_name.into(),
                second_at: second_name.into(),
                first_m_s: 1e3 * first,
                second_m_s: 1e3 * second,
                total_m_s: 1e3 * (first + second),
            });
        }
    }
    out.sort_by(|a, b| a.total_m_s.total_cmp(&b.total_m_s));
    out
}

/// The impulsive minimum delta-V from `start` to `target`, m/s (module docs).
pub fn impulsive_minimum_m_s(start: &MeanApsides, target: &MeanApsides) -> f64 {
    apsidal_transfers(start, target)[0].total_m_s
}

/// Delta-V of a path through apsidal intermediate orbits: each step keeps one apsis and
/// moves the other (as the template's goals do), m/s.
pub fn apsidal_path_m_s(start: &MeanApsides, steps: &[MeanApsides]) -> f64 {
    let r = |h: f64| R_EARTH_KM + h;
    let mut now = *start;
    let mut total = 0.0;
    for next in steps {
        // The apsis that stays is where the burn fires.
        let (here, from_other, to_other) = if (next.apogee_alt_km - now.apogee_alt_km).abs()
            <= (next.perigee_alt_km - now.perigee_alt_km).abs()
        {
            (now.apogee_alt_km, now.perigee_alt_km, next.perigee_alt_km)
        } else {
            (now.perigee_alt_km, now.apogee_alt_km, next.apogee_alt_km)
        };
        total +=
            (apsis_speed_kms(r(here), r(to_other)) - apsis_speed_kms(r(here), r(from_other))).abs();
        now = *next;
    }
    1e3 * total
}

/// Finite-burn loss terms of flown burns, m/s: `(second order, naive cosine)` (module docs).
pub fn finite_burn_loss_m_s(burns: &[BurnRecord]) -> (f64, f64) {
    let mut second = 0.0;
    let mut naive = 0.0;
    for b in burns {
        if b.duration_s <= 0.0 {
            continue;
        }
        let a_km = R_EARTH_KM + 0.5 * (b.perigee_alt_km + b.apogee_alt_km);
        let e = 0.5 * (b.apogee_alt_km - b.perigee_alt_km) / a_km;
        let n = (MU_EARTH_KM3S2 / a_km.powi(3)).sqrt();
        let phi = 0.5 * n * b.duration_s;
        let sinc = phi.sin() / phi;
        let sign = match burn_apsis(b.burn_type) {
            Apsis::Perigee => 1.0,
            Apsis::Apogee => -1.0,
        };
        second += sign * b.delta_v_m_s * e * (1.0 - sinc);
        naive += b.delta_v_m_s * (1.0 / sinc - 1.0);
    }
    (second, naive)
}

/// The lower bound and its parts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LowerBound {
    /// Start orbit (mean), km.
    pub start: MeanApsides,
    /// Target orbit (mean), km.
    pub target: MeanApsides,
    /// The four apsidal two-impulse transfers, least first.
    pub transfers: Vec<ApsidalTransfer>,
    /// Their minimum, m/s.
    pub impulsive_delta_v_m_s: f64,
    /// Delta-V of the template's own apsidal path, when it has goals, m/s.
    pub template_path_delta_v_m_s: Option<f64>,
    /// Second-order finite-burn loss of the burns given (signed), m/s.
    pub finite_burn_loss_second_order_m_s: f64,
    /// Naive cosine loss if no leaked raise were used (upper estimate, not in the bound), m/s.
    pub cosine_loss_upper_estimate_m_s: f64,
    /// Two-body figure: impulsive minimum plus the positive part of the second-order loss
    /// (not a bound in the full model, module docs), m/s.
    pub bound_delta_v_m_s: f64,
    /// Largest exhaust velocity over the campaign's fuel range, m/s.
    pub exhaust_velocity_m_s: f64,
    /// Initial mass, kg.
    pub initial_mass_kg: f64,
    /// The two-body figure's fuel, kg (not a bound in the full model).
    pub fuel_kg: f64,
    /// The two-impulse transfers flown in the full model (least first).
    pub full_model_transfers: Vec<FullModelTransfer>,
    /// Their least total, m/s.
    pub full_model_impulsive_delta_v_m_s: f64,
    /// Its fuel by the rocket equation, kg.
    pub full_model_fuel_kg: f64,
    /// The Jacobi bound (module docs): the bound.
    pub jacobi: JacobiBound,
    /// The bound's delta-V, m/s (`jacobi.delta_v_m_s`).
    pub bound_delta_v_total_m_s: f64,
    /// The bound's fuel, kg (`jacobi.fuel_kg`).
    pub bound_fuel_kg: f64,
    /// How the bound was made, in words.
    pub explanation: String,
}

/// Samples of the exhaust velocity over the fuel range.
const EXHAUST_SAMPLES: usize = 64;

/// Largest `thrust / mass flow` of `system` with the fuel left between `fuel_low_kg` and
/// `fuel_high_kg`, m/s (sampled; exact for a constant Isp under either convention).
pub fn max_exhaust_velocity_m_s(
    system: &PropulsionSystem,
    fuel_low_kg: f64,
    fuel_high_kg: f64,
) -> Result<f64> {
    let mut best: f64 = 0.0;
    for i in 0..=EXHAUST_SAMPLES {
        let f = fuel_low_kg + (fuel_high_kg - fuel_low_kg) * i as f64 / EXHAUST_SAMPLES as f64;
        best = best.max(system.performance(f)?.exhaust_velocity_m_s());
    }
    Ok(best)
}

/// The explanation's account of the Jacobi constant `C`: from its start value to the
/// target's (falling or rising), with the drag, third-body and pressure budgets and the
/// largest relative speed that bound what thrust can do to it.
fn jacobi_change_words(jacobi: &JacobiBound) -> String {
    let lowering = jacobi.lowering_target_jacobi_max_km2s2 < jacobi.start_jacobi_km2s2;
    if lowering {
        format!(
            "C falls from {:.6} km^2/s^2 at the start to at most {:.6} on the target mean orbit (largest over the states the measure admits); drag can take at most {:.2e} over the window (density envelope {:.3e} kg/m^3 at {:.0} km, relative speed at most {:.4} km/s), Sun, Moon and solar pressure at most {:.2e} over the {:.0} s window; thrust lowers C at most at the largest speed relative to the rotating Earth, {:.5} km/s",
            jacobi.start_jacobi_km2s2,
            jacobi.lowering_target_jacobi_max_km2s2,
            jacobi.drag.as_ref().map_or(0.0, |d| d.work_km2s2),
            jacobi.drag.as_ref().map_or(0.0, |d| d.density_envelope_kg_m3),
            jacobi.drag.as_ref().map_or(0.0, |d| d.min_height_km),
            jacobi.drag.as_ref().map_or(0.0, |d| d.max_relative_speed_kms),
            jacobi.perturbation_budget_km2s2,
            jacobi.window_s,
            jacobi.max_relative_speed_kms,
        )
    } else {
        format!(
            "C rises from {:.6} km^2/s^2 at the start to at least {:.6} on the target mean orbit (least over the states the measure admits; their spread is {:.2e}); Sun, Moon and solar pressure can supply at most {:.2e} over the {:.0} s window; thrust raises C at most at the largest speed relative to the rotating Earth, {:.5} km/s",
            jacobi.start_jacobi_km2s2,
            jacobi.target_jacobi_min_km2s2,
            jacobi.target_jacobi_max_km2s2 - jacobi.target_jacobi_min_km2s2,
            jacobi.perturbation_budget_km2s2,
            jacobi.window_s,
            jacobi.max_relative_speed_kms,
        )
    }
}

/// The bound for a campaign of `model` from `start` to `target`; `burns` (if any) give the durations for the finite-burn term and
/// `template_steps` the template's intermediate orbits.
pub fn lower_bound(
    model: &super::model::CampaignModel,
    start: &MeanApsides,
    target: &MeanApsides,
    burns: &[BurnRecord],
    template_steps: Option<&[MeanApsides]>,
    full_model_transfers: Vec<FullModelTransfer>,
    field: &JacobiField,
    surface: &SurfaceForces,
) -> Result<LowerBound> {
    let system = &model.system;
    let initial_mass_kg = model.initial.mass_kg;
    let initial_fuel_kg = model.initial.mass_kg - model.dry_mass_kg;
    let transfers = apsidal_transfers(start, target);
    let impulsive = transfers[0].total_m_s;
    let (second, naive) = finite_burn_loss_m_s(burns);
    let bound_dv = impulsive + second.max(0.0);
    // The fuel range of the campaign: from full to what the impulsive transfer leaves at
    // the least exhaust velocity, with margin.
    let used_hi = (0.2 * initial_fuel_kg).max(fuel_for_delta_v_kg(
        initial_mass_kg,
        2.0 * bound_dv,
        1000.0,
    )?);
    let c = max_exhaust_velocity_m_s(
        system,
        (initial_fuel_kg - used_hi).max(0.0),
        initial_fuel_kg,
    )?;
    let fuel_kg = fuel_for_delta_v_kg(initial_mass_kg, bound_dv, c)?;
    let template_path = template_steps.map(|s| apsidal_path_m_s(start, s));
    let full_dv = full_model_transfers
        .first()
        .map_or(impulsive, |t| t.total_m_s);
    let full_fuel = fuel_for_delta_v_kg(initial_mass_kg, full_dv, c)?;
    let jacobi = jacobi_bound(model, field, surface, c)?;
    let change = jacobi_change_words(&jacobi);
    let explanation = format!(
        "Jacobi bound (rotating-frame energy, module docs of optimize::bound): {change}: total finite-burn delta-V >= {:.4} m/s, fuel >= {:.4} kg (rocket equation at the largest exhaust velocity {:.2} m/s from {:.1} kg). For reference, not bounds: the two-body two-impulse minimum from {:.3} x {:.3} km to {:.3} x {:.3} km is {:.4} m/s ({:.4} kg; first impulse at the {}, second at the {}), and the same transfer flown in the full model between mean apsides {:.4} m/s ({:.4} kg).",
        jacobi.delta_v_m_s,
        jacobi.fuel_kg,
        c,
        initial_mass_kg,
        start.perigee_alt_km,
        start.apogee_alt_km,
        target.perigee_alt_km,
        target.apogee_alt_km,
        impulsive,
        fuel_kg,
        transfers[0].first_at,
        transfers[0].second_at,
        full_dv,
        full_fuel,
    );
    Ok(LowerBound {
        start: *start,
        target: *target,
        transfers,
        impulsive_delta_v_m_s: impulsive,
        template_path_delta_v_m_s: template_path,
        finite_burn_loss_second_order_m_s: second,
        cosine_loss_upper_estimate_m_s: naive,
        bound_delta_v_m_s: bound_dv,
        exhaust_velocity_m_s: c,
        initial_mass_kg,
        fuel_kg,
        full_model_transfers,
        full_model_impulsive_delta_v_m_s: full_dv,
        full_model_fuel_kg: full_fuel,
        bound_delta_v_total_m_s: jacobi.delta_v_m_s,
        bound_fuel_kg: jacobi.fuel_kg,
        jacobi,
        explanation,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A linear residual `r = J (x - x*)` is solved in one Gauss-Newton step: with
    /// `J = [1 0; 0 2; 1 1]` and `x - x* = (1, -0.5)`, the step is `(-1, 0.5)` (by hand:
    /// `J^T J = [2 1; 1 5]`, `J^T r = (1.5, -1.5)`); with two residuals only the first two
    /// rows count, and a zero Jacobian is singular.
    #[test]
    fn gauss_newton_step_solves_a_linear_residual() {
        let jac = [[1.0, 0.0], [0.0, 2.0], [1.0, 1.0]];
        let dx = gauss_newton_step(&jac, &[1.0, -1.0, 0.5]).unwrap();
        assert!(
            (dx[0] + 1.0).abs() < 1e-15 && (dx[1] - 0.5).abs() < 1e-15,
            "{dx:?}"
        );
        let dx = gauss_newton_step(&jac, &[1.0, -1.0]).unwrap();
        assert!(
            (dx[0] + 1.0).abs() < 1e-15 && (dx[1] - 0.5).abs() < 1e-15,
            "{dx:?}"
        );
        assert!(gauss_newton_step(&[[0.0; 2]; 3], &[1.0, 1.0, 1.0]).is_none());
    }

    fn orbit(p: f64, a: f64) -> MeanApsides {
        MeanApsides {
            perigee_alt_km: p,
            apogee_alt_km: a,
        }
    }

    /// The design notes (/work/shared/design/scp.md, "Checks worth having"): the impulsive
    /// apsidal minimum from 506 x 526 km to 563 x 563 km is about 25.79 m/s.
    #[test]
    fn table_2_impulsive_minimum_is_25_79() {
        /// The notes quote two decimals.
        const NOTES_TOL_M_S: f64 = 0.005;
        let dv = impulsive_minimum_m_s(&orbit(506.0, 526.0), &orbit(563.0, 563.0));
        assert!((dv - 25.79).abs() < NOTES_TOL_M_S, "{dv}");
    }

    /// Between circular orbits the bound is the classical Hohmann transfer,
    /// `dV = sqrt(mu/r1) (sqrt(2 r2/(r1+r2)) - 1) + sqrt(mu/r2) (1 - sqrt(2 r1/(r1+r2)))`
    /// (Vallado 2013, eq. 6-2 and 6-3).
    #[test]
    fn circular_to_circular_is_hohmann() {
        const ROUNDING_M_S: f64 = 1e-9;
        let (h1, h2) = (500.0, 600.0);
        let (r1, r2) = (R_EARTH_KM + h1, R_EARTH_KM + h2);
        let hohmann = 1e3
            * ((MU_EARTH_KM3S2 / r1).sqrt() * ((2.0 * r2 / (r1 + r2)).sqrt() - 1.0)
                + (MU_EARTH_KM3S2 / r2).sqrt() * (1.0 - (2.0 * r1 / (r1 + r2)).sqrt()));
        let dv = impulsive_minimum_m_s(&orbit(h1, h1), &orbit(h2, h2));
        assert!((dv - hohmann).abs() < ROUNDING_M_S, "{dv} vs {hohmann}");
    }

    /// Table 2's own path (circularise at 526, apogee to 563, perigee to 563) costs the same
    /// as the two-impulse minimum to a fraction of a mm/s, and never less.
    #[test]
    fn template_path_is_no_better_than_the_minimum() {
        let start = orbit(506.0, 526.0);
        let target = orbit(563.0, 563.0);
        let path = apsidal_path_m_s(&start, &[orbit(526.0, 526.0), orbit(526.0, 563.0), target]);
        let min = impulsive_minimum_m_s(&start, &target);
        assert!(path >= min - 1e-12, "{path} < {min}");
        assert!(path - min < 1e-3, "{path} vs {min}");
    }

    /// A burn record with what [`finite_burn_loss_m_s`] reads.
    fn burn(
        burn_type: crate::propulsion::burn::BurnType,
        duration_s: f64,
        delta_v_m_s: f64,
    ) -> BurnRecord {
        let t0 = hifitime::Epoch::from_gregorian_utc_hms(2022, 8, 7, 0, 0, 0);
        // a = 7000 km, e = 10 / 7000: the apsides 7000 -+ 10 km less 6378.1363 km.
        BurnRecord {
            name: "test".into(),
            burn_type,
            ignition: t0,
            cutoff: t0 + hifitime::Duration::from_seconds(duration_s.max(0.0)),
            duration_s,
            mass_start_kg: 1000.0,
            mass_end_kg: 999.0,
            fuel_used_kg: 1.0,
            delta_v_m_s,
            mean_thrust_per_jet_n: 1.0,
            perigee_alt_km: 611.8637,
            apogee_alt_km: 631.8637,
            end_state: None,
            previous_orbit: None,
        }
    }

    /// The finite-burn terms against the Taylor series of the arc's sinc: a burn of
    /// duration `d` on a 7000 km orbit (Kepler period 5828.516639879 s, by hand) spans
    /// `phi = pi d / T`; with `d = 0.2 T / pi`, `phi = 0.2` and
    /// `1 - sin(phi)/phi = phi^2/6 - phi^4/120 + phi^6/5040 - phi^8/362880 + ...`,
    /// `phi/sin(phi) - 1 = phi^2/6 + 7 phi^4/360 + 31 phi^6/15120 + 127 phi^8/604800 + ...`
    /// (both cut after the phi^10 term, below 1e-13 relative). The second-order term is
    /// `+dV e (1 - sinc)` for an apoapsis raise (centred on perigee) and `-dV e (1 - sinc)`
    /// for a periapsis raise (on apogee), with `e = 10 / 7000`; the naive loss does not
    /// depend on the apsis; burns of zero or negative duration add nothing.
    #[test]
    fn finite_burn_loss_matches_the_sinc_series() {
        use crate::propulsion::burn::BurnType;
        let period_s = 5828.516_639_879_384;
        let d_s = 0.2 * period_s / std::f64::consts::PI;
        let phi: f64 = 0.2;
        let p2 = phi * phi;
        let one_minus_sinc = p2 / 6.0 - p2.powi(2) / 120.0 + p2.powi(3) / 5040.0
            - p2.powi(4) / 362_880.0
            + p2.powi(5) / 39_916_800.0;
        let inv_sinc_minus_one = p2 / 6.0
            + 7.0 * p2.powi(2) / 360.0
            + 31.0 * p2.powi(3) / 15_120.0
            + 127.0 * p2.powi(4) / 604_800.0
            + 73.0 * p2.powi(5) / 3_421_440.0;
        let e = 10.0 / 7000.0;
        let burns = [
            burn(BurnType::ApoapsisRaise, d_s, 5.0),
            burn(BurnType::PeriapsisRaise, d_s, 3.0),
            burn(BurnType::ApoapsisRaise, 0.0, 7.0),
            burn(BurnType::PeriapsisRaise, -d_s, 7.0),
        ];
        let (second, naive) = finite_burn_loss_m_s(&burns);
        let second_ref = (5.0 - 3.0) * e * one_minus_sinc;
        let naive_ref = (5.0 + 3.0) * inv_sinc_minus_one;
        assert!(
            (second / second_ref - 1.0).abs() < 1e-9,
            "{second} vs {second_ref}"
        );
        assert!(
            (naive / naive_ref - 1.0).abs() < 1e-9,
            "{naive} vs {naive_ref}"
        );
        let (second_pr, _) = finite_burn_loss_m_s(&burns[1..2]);
        assert!((second_pr / (-3.0 * e * one_minus_sinc) - 1.0).abs() < 1e-9);
    }
}

/// A two-impulse transfer flown with the full force model (see [`full_model_impulsive`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FullModelTransfer {
    /// Where the first impulse fires (`"start perigee"` or `"start apogee"`).
    pub first_at: String,
    /// First impulse, m/s.
    pub first_m_s: f64,
    /// Second impulse (half an orbit later, at the transfer orbit's opposite mean apsis), m/s.
    pub second_m_s: f64,
    /// Total, m/s.
    pub total_m_s: f64,
    /// Final mean apsides reached, km.
    pub final_orbit: MeanApsides,
    /// Gauss-Newton iterations.
    pub iterations: usize,
}

/// Gauss-Newton iterations of the full-model impulsive transfer.
const IMPULSIVE_MAX_ITERATIONS: usize = 12;
/// Finite-difference step of an impulse, m/s.
const IMPULSIVE_FD_M_S: f64 = 1e-3;
/// Convergence of the impulses, m/s.
const IMPULSIVE_TOL_M_S: f64 = 1e-6;

/// Applies a tangential impulse of `dv_m_s` (posigrade if positive) to `s`, with the mass
/// of the rocket equation at exhaust velocity `c_m_s`.
fn kick(s: &SpacecraftState, dv_m_s: f64, c_m_s: f64) -> SpacecraftState {
    let u = s.velocity_kms.normalize();
    SpacecraftState {
        velocity_kms: s.velocity_kms + u * (1e-3 * dv_m_s),
        mass_kg: s.mass_kg * (-dv_m_s.abs() / c_m_s).exp(),
        ..*s
    }
}

/// The two-impulse apsidal transfer of the module docs flown in the problem's own dynamics:
/// tangential impulses at the first mean apsis of the start orbit and at the following
/// opposite mean apsis, sized by Gauss-Newton on the terminal residuals of `target` (mean
/// semi-major axis and eccentricity vector, as the optimizer's). It carries the J2
/// bookkeeping of Brouwer mean elements and the drag of half an orbit, which the vis-viva
/// bound does not: the mean semi-major axis a tangential impulse buys differs from its
/// two-body value by terms of order `J2 (Re/a)^2`, and on this campaign that is a few
/// hundredths of a m/s. It is one feasible impulsive plan (impulses at the mean apsides),
/// not the impulsive optimum, and so not a bound (module docs); it is reported for reference.
pub fn full_model_impulsive(
    model: &super::model::CampaignModel,
    target: &super::problem::TargetOrbit,
) -> Result<Vec<FullModelTransfer>> {
    use crate::orbit_measure::next_measured_apsis;
    use crate::orbit_measure::MeanOrbit;
    let prop = &model.propagator;
    let c = model
        .system
        .performance(model.initial.mass_kg - model.dry_mass_kg)?
        .exhaust_velocity_m_s();
    let start = crate::orbit_measure::measure(prop, &model.initial)?
        .orbit
        .apsides();
    let mut out = Vec::new();
    for first in [Apsis::Perigee, Apsis::Apogee] {
        let s1 = next_measured_apsis(prop, &model.initial, first)?.state;
        // Vis-viva seed: to a transfer orbit whose far apsis is the target's mean radius.
        let r = |h: f64| R_EARTH_KM + h;
        let (r_here, r_other) = match first {
            Apsis::Perigee => (r(start.perigee_alt_km), r(start.apogee_alt_km)),
            Apsis::Apogee => (r(start.apogee_alt_km), r(start.perigee_alt_km)),
        };
        let r_far = r(0.5 * (target.perigee_alt_km + target.apogee_alt_km));
        let x = [
            1e3 * (apsis_speed_kms(r_here, r_far) - apsis_speed_kms(r_here, r_other)),
            1e3 * (apsis_speed_kms(r_far, r_far) - apsis_speed_kms(r_far, r_here)),
        ];
        let residuals = |x: &[f64; 2]| -> Result<(Vec<f64>, MeanApsides)> {
            let a = kick(&s1, x[0], c);
            // The burn point is an apsis of the transfer orbit too (its perigee if the
            // impulse lifted the far side above it); the second impulse fires at the other
            // one, half an orbit on.
            let m = crate::elements::mean::mean_elements(&a.position_km, &a.velocity_kms)?;
            let at_perigee = m.mean_anomaly_rad.cos() > 0.0;
            let second = if at_perigee {
                Apsis::Apogee
            } else {
                Apsis::Perigee
            };
            let s2 = next_measured_apsis(prop, &a, second)?.state;
            let b = kick(&s2, x[1], c);
            let m = MeanOrbit::point(&b)?;
            Ok((target.residuals(&m, 1.0), m.apsides()))
        };
        let (x, fin, iterations) = two_impulse_newton(residuals, x)?;
        out.push(FullModelTransfer {
            first_at: format!("start {}", first.name()),
            first_m_s: x[0],
            second_m_s: x[1],
            total_m_s: x[0].abs() + x[1].abs(),
            final_orbit: fin,
            iterations,
        });
    }
    out.sort_by(|a, b| a.total_m_s.total_cmp(&b.total_m_s));
    Ok(out)
}

/// Gauss-Newton on the two impulses `x` (m/s) from the seed `x`: the Jacobian of
/// `residuals` by forward differences of `IMPULSIVE_FD_M_S`, at most
/// `IMPULSIVE_MAX_ITERATIONS` steps, stopping when a step is below `IMPULSIVE_TOL_M_S`
/// or the normal equations are singular. Returns the impulses, the final orbit of the
/// last evaluation and the steps taken.
fn two_impulse_newton(
    residuals: impl Fn(&[f64; 2]) -> Result<(Vec<f64>, MeanApsides)>,
    x: [f64; 2],
) -> Result<([f64; 2], MeanApsides, usize)> {
    let mut x = x;
    let mut iterations = 0;
    let (mut res, mut fin) = residuals(&x)?;
    for it in 1..=IMPULSIVE_MAX_ITERATIONS {
        iterations = it;
        // Jacobian by forward differences, then the 2 x 2 normal equations.
        let mut jac = [[0.0; 2]; 3];
        for j in 0..2 {
            let mut xp = x;
            xp[j] += IMPULSIVE_FD_M_S;
            let (rp, _) = residuals(&xp)?;
            for i in 0..res.len() {
                jac[i][j] = (rp[i] - res[i]) / IMPULSIVE_FD_M_S;
            }
        }
        let Some(dx) = gauss_newton_step(&jac, &res) else {
            break;
        };
        x = [x[0] + dx[0], x[1] + dx[1]];
        (res, fin) = residuals(&x)?;
        if dx[0].abs().max(dx[1].abs()) < IMPULSIVE_TOL_M_S {
            break;
        }
    }
    Ok((x, fin, iterations))
}

/// The Gauss-Newton step `dx = -(J^T J)^-1 J^T r` of two unknowns from the first
/// `res.len()` rows of `jac`, by Cramer's rule on the 2 x 2 normal equations; `None`
/// when they are singular (or not finite).
fn gauss_newton_step(jac: &[[f64; 2]; 3], res: &[f64]) -> Option<[f64; 2]> {
    let (mut n00, mut n01, mut n11, mut g0, mut g1) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..res.len() {
        n00 += jac[i][0] * jac[i][0];
        n01 += jac[i][0] * jac[i][1];
        n11 += jac[i][1] * jac[i][1];
        g0 += jac[i][0] * res[i];
        g1 += jac[i][1] * res[i];
    }
    let det = n00 * n11 - n01 * n01;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    Some([-(n11 * g0 - n01 * g1) / det, -(n00 * g1 - n01 * g0) / det])
}

// ---------------------------------------------------------------------------------------------
// The Jacobi (rotating-frame energy) bound: a sound lower bound in the full force model.
// ---------------------------------------------------------------------------------------------

/// The Earth's gravity field and orientation: what the Jacobi constant needs.
#[derive(Debug, Clone)]
pub struct JacobiField {
    /// The full gravity field of the problem (e.g. EGM96 70 x 70), Earth-fixed.
    pub gravity: std::sync::Arc<crate::dynamics::gravity::SphericalHarmonicGravity>,
    /// The Earth-fixed frame's orientation and angular velocity.
    pub earth: std::sync::Arc<dyn crate::frames::fk5::EarthAttitudeProvider>,
}

impl JacobiField {
    /// Jacobi constant `C = |v|^2 / 2 - U(r) - w . (r x v)` of an EME2000 state and the
    /// speed relative to the rotating Earth `|v - w x r|`: `(C km^2/s^2, v_rel km/s)`.
    pub fn jacobi(&self, state: &SpacecraftState) -> Result<(f64, f64)> {
        use crate::dynamics::gravity::CentralTerm;
        let att = self.earth.attitude(state.epoch)?;
        let w = att.earth_omega_eme2000_rad_s;
        let (r, v) = (state.position_km, state.velocity_kms);
        let mut u = self.gravity.potential_km2s2(&(att.eme2000_to_ecef * r))?;
        if self.gravity.central_term() == CentralTerm::Excluded {
            u += MU_EARTH_KM3S2 / r.norm();
        }
        let c = 0.5 * v.norm_squared() - u - w.dot(&r.cross(&v));
        Ok((c, (v - w.cross(&r)).norm()))
    }

    /// Brouwer mean elements of an EME2000 state in axes aligned with the Earth-fixed frame
    /// at its epoch (the inertial velocity, without `w x r`): the inclination is then the
    /// one to the true equator, which the field conserves, not the one to the J2000 equator
    /// (they differ by up to the ~0.1-0.3 deg the pole has moved since 2000).
    pub fn mean_in_pole_axes(
        &self,
        state: &SpacecraftState,
    ) -> Result<crate::elements::mean::MeanElements> {
        let m = self.earth.attitude(state.epoch)?.eme2000_to_ecef;
        crate::elements::mean::mean_elements(&(m * state.position_km), &(m * state.velocity_kms))
    }
}

/// Grid of the set of states that share a mean orbit (module docs, "Jacobi bound").
const GRID_ANOMALIES: usize = 72;
/// Nodes of that grid (the longitude of the node against the Earth-fixed field).
const GRID_NODES: usize = 36;
/// Smallest eccentricity the mean-to-osculating map is given (it is singular at 0; the
/// Jacobi constant depends on e only through the J2 coupling, below 1e-9 relative here).
const GRID_MIN_ECC: f64 = 1e-4;
/// Half-width of the point Brouwer mean inclination range the target set covers, rad: the
/// point value swings by 7.9e-5 rad peak to peak over a day of full-model coast at 563 km
/// (tesseral and luni-solar terms the J2 theory leaves in), checked in
/// `tests/optimize_bound.rs`.
pub const INC_SWING_RAD: f64 = 1e-4;
/// Fraction of the sampled spread of C taken off its sampled minimum: `1 - cos(2 pi / 36)`
/// (module docs, "Jacobi bound").
pub const GRID_MARGIN: f64 = 0.030;
/// Closest approach of the Moon to the Earth's centre, km (lunar perigee, lower envelope).
const MOON_MIN_DISTANCE_KM: f64 = 356_000.0;
/// Closest approach of the Sun, km (perihelion, 0.983 AU, lower envelope).
const SUN_MIN_DISTANCE_KM: f64 = 0.983 * AU_KM;
/// Mean motion of the Moon about the Earth, rad/s (27.32 days).
const MOON_RATE_RAD_S: f64 = std::f64::consts::TAU / (27.32 * 86400.0);
/// Mean motion of the Earth about the Sun, rad/s.
const SUN_RATE_RAD_S: f64 = std::f64::consts::TAU / (365.25 * 86400.0);
/// Solar flux at 0.983 AU, W/m^2 (1361 W/m^2 at 1 AU over 0.983^2), an upper envelope.
const SOLAR_FLUX_MAX_W_M2: f64 = 1361.0 / (0.983 * 0.983);

/// The Jacobi constant over the states whose Brouwer mean orbit is `(a, e, i)` at `epoch`,
/// with the elements taken in axes aligned with the Earth-fixed frame
/// ([`JacobiField::mean_in_pole_axes`]): `(min C, max C, max v_rel)` over the grid of mean
/// anomalies and nodes (the node about the true pole stands for the Earth's rotation under
/// the orbit).
pub fn jacobi_over_mean_orbit(
    field: &JacobiField,
    epoch: hifitime::Epoch,
    sma_km: f64,
    ecc: f64,
    inc_rad: f64,
) -> Result<(f64, f64, f64)> {
    use crate::elements::mean::{mean_to_osculating, BrouwerModel, MeanElements};
    let tau = std::f64::consts::TAU;
    let to_eme2000 = field.earth.attitude(epoch)?.eme2000_to_ecef.transpose();
    let mut out = (f64::INFINITY, f64::NEG_INFINITY, 0.0_f64);
    for j in 0..GRID_NODES {
        let raan = tau * j as f64 / GRID_NODES as f64;
        for k in 0..GRID_ANOMALIES {
            let m = tau * k as f64 / GRID_ANOMALIES as f64;
            let mean = MeanElements::new(sma_km, ecc.max(GRID_MIN_ECC), inc_rad, raan, 0.0, m);
            let (r, v) =
                mean_to_osculating(&BrouwerModel::earth(), &mean)?.to_cartesian(MU_EARTH_KM3S2)?;
            let s = SpacecraftState {
                epoch,
                position_km: to_eme2000 * r,
                velocity_kms: to_eme2000 * v,
                mass_kg: 1.0,
            };
            let (c, v_rel) = field.jacobi(&s)?;
            out = (out.0.min(c), out.1.max(c), out.2.max(v_rel));
        }
    }
    Ok(out)
}

/// How far the osculating radius can dip below the mean perigee radius, km: three times
/// the J2 short-period amplitude `J2 R^2 / a` (6.4 km at 400 km, less higher up).
pub const OSCULATING_DIP_KM: f64 = 20.0;
/// How far the inclination may drift from the start's over a campaign, rad, for the drag
/// speed bound: 0.01 rad, a hundred times the point mean swing of [`INC_SWING_RAD`] (the
/// luni-solar drift over weeks is below 1e-4 rad).
pub const INC_DRIFT_RAD: f64 = 0.01;

/// The forces other than gravity that the bound accounts for, from the problem's force model.
#[derive(Debug, Default)]
pub struct SurfaceForces {
    /// `(Cr, area m^2)` when the force model has solar radiation pressure.
    pub srp: Option<(f64, f64)>,
    /// The drag model, when the force model has drag.
    pub drag: Option<DragModel>,
}

/// Cannonball drag as the bound sees it.
#[derive(Debug)]
pub struct DragModel {
    /// Drag coefficient.
    pub cd: f64,
    /// Reference area, m^2.
    pub area_m2: f64,
    /// The atmosphere (its [`AtmosphereModel::upper_envelope_kg_m3`] is used).
    pub atmosphere: Box<dyn AtmosphereModel>,
}

/// The bound on the drag work over the window (module docs, "Lowerings").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DragWork {
    /// Lowest geodetic height any admissible plan reaches, km.
    pub min_height_km: f64,
    /// The density model's upper envelope there, kg/m^3.
    pub density_envelope_kg_m3: f64,
    /// Largest drag deceleration per unit `|v_rel|^2`, 1/km (`0.5 rho Cd A / m_dry`).
    pub coefficient_per_km: f64,
    /// Largest speed relative to the rotating atmosphere, km/s.
    pub max_relative_speed_kms: f64,
    /// The window, s.
    pub window_s: f64,
    /// The most C drag can take over the window, km^2/s^2.
    pub work_km2s2: f64,
}

impl DragModel {
    /// The bound on what drag takes from C over `window_s`: `0.5 rho_max Cd A / m_dry
    /// V^3 T`, with `V` the largest `|v_rel|` of a bound orbit through the band at an
    /// inclination near `start_inc_rad` (the start's, to the true equator; below).
    pub fn work_bound(
        &self,
        model: &super::model::CampaignModel,
        start_inc_rad: f64,
        window_s: f64,
    ) -> Result<DragWork> {
        let min_height_km = model.band.min_alt_km - OSCULATING_DIP_KM;
        let rho = self.atmosphere.upper_envelope_kg_m3(min_height_km)?;
        // rho [kg/m^3] A [m^2] / m [kg] is 1/m; 1e3 m per km.
        let k = 1e3 * 0.5 * rho * self.cd * self.area_m2 / model.dry_mass_kg;
        // |v_rel|^2 = v^2 - 2 w h cos i + w^2 (x^2 + y^2) (Earth-fixed axes). The speed of
        // a bound orbit at radius r is below sqrt(mu (2/r - 1/a)), r at least the lowest
        // radius, a at most the band maximum (with the dip allowance both ways); the
        // angular momentum h = sqrt(mu p) with p >= r_p >= r_min; the inclination stays
        // within INC_DRIFT_RAD of the start's (tangential thrust keeps the plane).
        let r_min = R_EARTH_KM + min_height_km;
        let r_max = R_EARTH_KM + model.band.max_alt_km + OSCULATING_DIP_KM;
        let v2 = MU_EARTH_KM3S2 * (2.0 / r_min - 1.0 / r_max);
        let h_min = (MU_EARTH_KM3S2 * r_min).sqrt();
        let cos_i = (start_inc_rad.abs() + INC_DRIFT_RAD).cos().max(0.0);
        let w = EARTH_ROTATION_RAD_S;
        let v = (v2 - 2.0 * w * h_min * cos_i + w * w * r_max * r_max).sqrt();
        Ok(DragWork {
            min_height_km,
            density_envelope_kg_m3: rho,
            coefficient_per_km: k,
            max_relative_speed_kms: v,
            window_s,
            work_km2s2: k * v.powi(3) * window_s,
        })
    }
}

/// The Jacobi bound and its parts (module docs, "Jacobi bound").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JacobiBound {
    /// Jacobi constant of the initial state, km^2/s^2.
    pub start_jacobi_km2s2: f64,
    /// Least Jacobi constant of a state on the target mean orbit (less its tolerance on
    /// the semi-major axis), less the grid margin, km^2/s^2.
    pub target_jacobi_min_km2s2: f64,
    /// Largest one, km^2/s^2 (the spread is what the mean-orbit measure leaves free).
    pub target_jacobi_max_km2s2: f64,
    /// For a lowering: the largest Jacobi constant of a state on the target mean orbit
    /// (its semi-major axis plus the tolerance), plus the grid margin, km^2/s^2.
    pub lowering_target_jacobi_max_km2s2: f64,
    /// What drag can take from C over the window (module docs, "Lowerings"), when the
    /// force model has drag.
    pub drag: Option<DragWork>,
    /// Largest gain of C the Sun, Moon and solar pressure can give over the campaign
    /// window, km^2/s^2.
    pub perturbation_budget_km2s2: f64,
    /// Largest speed relative to the rotating Earth on the start and target orbits, km/s.
    pub max_relative_speed_kms: f64,
    /// The campaign window the budget covers, s.
    pub window_s: f64,
    /// The bound on the total finite-burn delta-V `int |F/m| dt`, m/s.
    pub delta_v_m_s: f64,
    /// The bound on the fuel, kg (rocket equation at the largest exhaust velocity).
    pub fuel_kg: f64,
    /// What it assumes.
    pub assumptions: Vec<String>,
}

/// The Jacobi constant over the target set (module docs): `(min, max)` at the lowest
/// semi-major axis the tolerance admits (a raise), `(min, max)` at the highest (a
/// lowering), each at both ends of the inclination range about the start's mean
/// inclination `m0`, and the largest relative speed met, km/s.
fn target_jacobi_range(
    model: &super::model::CampaignModel,
    field: &JacobiField,
    m0: &crate::elements::mean::MeanElements,
) -> Result<(f64, f64, f64, f64, f64)> {
    let t = &model.target;
    // The target set: the mean semi-major axis anywhere within the tolerance, the target
    // eccentricity, the start's mean inclination (tangential burns keep the plane).
    // The final orbit is *measured* (orbit_measure: a weighted average of the point mean
    // elements over the two orbits after the final coast), so some instant of that window
    // has a point mean semi-major axis at or above the measured one, and its inclination
    // within the point-mean swing of the start's (module docs): the set is taken at the
    // lowest such semi-major axis and at both ends of the inclination range.
    // A lowering is bounded the other way (module docs, "Lowerings"): some instant has a
    // point mean semi-major axis at or below the measured one, so the set is taken at the
    // highest semi-major axis the tolerance admits, and its largest C is what counts.
    let e_t = t.ae_km() / t.sma_km();
    let (mut ct_min, mut ct_max, mut vt) = (f64::INFINITY, f64::NEG_INFINITY, 0.0_f64);
    let (mut cl_min, mut cl_max) = (f64::INFINITY, f64::NEG_INFINITY);
    for inc in [m0.inc_rad - INC_SWING_RAD, m0.inc_rad + INC_SWING_RAD] {
        let a_t = t.sma_km() - t.tolerance_km;
        let (lo, hi, v) = jacobi_over_mean_orbit(field, model.window_start, a_t, e_t, inc)?;
        (ct_min, ct_max, vt) = (ct_min.min(lo), ct_max.max(hi), vt.max(v));
        let a_t = t.sma_km() + t.tolerance_km;
        let (lo, hi, v) = jacobi_over_mean_orbit(field, model.window_start, a_t, e_t, inc)?;
        (cl_min, cl_max, vt) = (cl_min.min(lo), cl_max.max(hi), vt.max(v));
    }
    Ok((ct_min, ct_max, cl_min, cl_max, vt))
}

/// The window the perturbation budget covers, s: from the initial state or the campaign
/// window's start (the earlier) to the window's end, plus the final coast and the two
/// orbits (and a half) the measure averages over.
fn jacobi_window_s(model: &super::model::CampaignModel) -> f64 {
    let t = &model.target;
    let target_period_s = std::f64::consts::TAU * (t.sma_km().powi(3) / MU_EARTH_KM3S2).sqrt();
    // The window runs from the initial state (drag and the third bodies act from there,
    // also before a campaign window that opens later).
    let first = if model.initial.epoch < model.window_start {
        model.initial.epoch
    } else {
        model.window_start
    };
    let window_s = seconds_between(first, model.window_end).max(0.0)
        + model.final_coast_s
        + 2.5 * target_period_s;
    window_s
}

/// The perturbation budget over `window_s` (module docs): for the Moon and the Sun,
/// twice the largest perturbing potential, its time variation and the rotating-frame
/// term; plus solar pressure at the largest relative speed `v_max`.
fn perturbation_budget(
    model: &super::model::CampaignModel,
    surface: &SurfaceForces,
    window_s: f64,
    v_max: f64,
) -> f64 {
    let t = &model.target;
    let r_max = R_EARTH_KM + model.band.max_alt_km.max(t.apogee_alt_km) + 50.0;
    let mut budget = 0.0;
    for (mu, d, rate) in [
        (MU_MOON_KM3S2, MOON_MIN_DISTANCE_KM, MOON_RATE_RAD_S),
        (MU_SUN_KM3S2, SUN_MIN_DISTANCE_KM, SUN_RATE_RAD_S),
    ] {
        let potential = mu * r_max * r_max / (d - r_max).powi(3);
        let accel = 2.0 * mu * r_max / (d - r_max).powi(3);
        budget += 2.0 * potential
            + 5.0 * rate * potential * window_s
            + EARTH_ROTATION_RAD_S * r_max * accel * window_s;
    }
    if let Some((cr, area_m2)) = surface.srp {
        // a = Cr A Phi / (c m) with the dry mass as the least mass; N/kg to km/s^2: 1e-3.
        let a_srp = 1e-3 * cr * area_m2 * SOLAR_FLUX_MAX_W_M2 / (C_LIGHT_M_S * model.dry_mass_kg);
        budget += v_max * a_srp * window_s;
    }
    budget
}

/// What the Jacobi bound assumes, in words.
fn jacobi_assumptions(model: &super::model::CampaignModel) -> Vec<String> {
    vec![
            "the atmosphere co-rotates with the Earth (as the drag model has it), so drag only lowers C".into(),
            "the Earth-fixed frame rotates uniformly: precession, nutation and polar motion change C by less than 1e-9 of it over a campaign".into(),
            "during a burn the speed relative to the rotating Earth does not exceed the largest it has on the start or the target orbit (true when every orbit of the campaign lies between them, as in a raise or a lowering)".into(),
            format!(
                "the final orbit is the measured one (orbit_measure): some instant of its measuring window has a point Brouwer mean semi-major axis at or above the target's less its tolerance, and a point mean inclination within {INC_SWING_RAD:.0e} rad of the start's (the swing over a day at 563 km is 7.9e-5 rad peak to peak, tests/optimize_bound.rs); the target set is sampled on {GRID_ANOMALIES} x {GRID_NODES} mean anomalies x nodes at both ends of that inclination range"
            ),
            format!(
                "a lowering: drag takes C at most at 0.5 rho_max Cd A / m_dry |v_rel|^3, with rho_max the density model's upper envelope at {:.0} km (the band minimum less {OSCULATING_DIP_KM} km for the osculating dip below the mean perigee) and |v_rel| at most that of a bound orbit in the band at the start's inclination (within {INC_DRIFT_RAD} rad), the density model's inputs at their file-wide maxima; without drag in the force model it takes none",
                model.band.min_alt_km - OSCULATING_DIP_KM
            ),
    ]
}

/// The Jacobi bound of a campaign of `model` (module docs, "Jacobi bound"), with
/// `exhaust_velocity_m_s` the largest exhaust velocity over the campaign's fuel range.
pub fn jacobi_bound(
    model: &super::model::CampaignModel,
    field: &JacobiField,
    surface: &SurfaceForces,
    exhaust_velocity_m_s: f64,
) -> Result<JacobiBound> {
    let initial = &model.initial;
    let (c0, v0) = field.jacobi(initial)?;
    let m0 = field.mean_in_pole_axes(initial)?;
    let (ct_min, ct_max, cl_min, cl_max, vt) = target_jacobi_range(model, field, &m0)?;
    let (_, _, vs) =
        jacobi_over_mean_orbit(field, model.window_start, m0.sma_km, m0.ecc, m0.inc_rad)?;
    let v_max = v0.max(vt).max(vs);
    // The perturbation budget over the window (module docs): for each body, twice the
    // largest perturbing potential, its time variation, and the rotating-frame term; plus
    // solar pressure as a non-conservative force.
    // From the first ignition to the end of the final orbit's measuring window: the
    // campaign window, the final coast and the two orbits the measure averages over.
    let window_s = jacobi_window_s(model);
    let budget = perturbation_budget(model, surface, window_s, v_max);
    // The grid's least value lies above the set's infimum by at most the spread times
    // 1 - cos(pi m / N) for a harmonic m of the grid's N points; GRID_MARGIN covers the
    // twice-per-revolution and m <= 2 tesseral terms that dominate the spread.
    let ct_min = ct_min - GRID_MARGIN * (ct_max - ct_min);
    let cl_max = cl_max + GRID_MARGIN * (cl_max - cl_min);
    // The most C that drag can take over the window (module docs, "Lowerings").
    let drag = match &surface.drag {
        Some(d) => Some(d.work_bound(model, m0.inc_rad, window_s)?),
        None => None,
    };
    let drag_work = drag.as_ref().map_or(0.0, |d| d.work_km2s2);
    let raise_needed = ct_min - c0 - budget;
    let lower_needed = c0 - cl_max - budget - drag_work;
    let needed = raise_needed.max(lower_needed);
    let delta_v_m_s = 1e3 * (needed / v_max).max(0.0);
    let fuel_kg = fuel_for_delta_v_kg(initial.mass_kg, delta_v_m_s, exhaust_velocity_m_s)?;
    Ok(JacobiBound {
        start_jacobi_km2s2: c0,
        target_jacobi_min_km2s2: ct_min,
        target_jacobi_max_km2s2: ct_max,
        lowering_target_jacobi_max_km2s2: cl_max,
        drag,
        perturbation_budget_km2s2: budget,
        max_relative_speed_kms: v_max,
        window_s,
        delta_v_m_s,
        fuel_kg,
        assumptions: jacobi_assumptions(model),
    })
}
