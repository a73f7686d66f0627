//! A reserve that holds with a stated probability: the chance-constrained end-of-life
//! reserve of `[optimizer] reserve_probability = p` (issue 22), by a linear-covariance
//! model of the margin through the campaign's closed loop.
//!
//! ## The chance constraint
//! The deterministic optimizer asks `margin(p) >= reserve`. Under the campaign error model
//! of `[montecarlo]` (the one `apsis montecarlo --campaign` flies, [`crate::mc::campaign_mc`])
//! the margin is a random variable `M`, and the requirement becomes
//! `P(M >= reserve) >= p`. With `M` Gaussian, mean `mu` and standard deviation `sd`, this
//! is exactly (Blackmore & Ono 2009, "Convex chance constrained predictive control without
//! sampling", AIAA 2009-5876, eq. 12; Boyd & Vandenberghe 2004, section 4.4.2)
//!
//! ```text
//! mu - z_p sd >= reserve,        z_p = Phi^-1(p)                                   (1)
//! ```
//!
//! and since `sd = ||c||` for the vector `c` of the margin's sensitivities to independent
//! standard-normal sources (below), (1) is a second-order cone in `c`. The SCvx engine
//! keeps it as one in every Clarabel subproblem ([`crate::scp::ConeTerm`]):
//! `(reserve - mu(p) + z ||c(p)||) / F <= t` with `c(p + dp) = c_0 + C dp` linearised, a
//! real cone, not a constant back-off.
//!
//! ## The linear-covariance model (Geller 2006, "Linear covariance techniques for orbital
//! rendezvous analysis and autonomous onboard mission planning", JGCD 29(6))
//! The closed loop is the one the campaign Monte Carlo flies: the thrust scale is
//! `k = 1 + dk` (a bias common to every burn, `dk ~ N(0, s_k^2)`); each burn `j` has a
//! magnitude error `eps_j = w_j (s_flat + s_prop dv_j)` and a direction error; the
//! calibration burns fly their planned durations and their achieved delta-V is measured
//! with noise `s_y nu_j`; the planner's estimate `k_hat = 1 + dk + e` (prior `k_hat = 1`,
//! so `e = -dk` before any measurement) is updated by the scalar Kalman filter of
//! [`crate::mc::campaign_mc`]:
//!
//! ```text
//! 1/P = 1/s_k^2 + sum_c W_c,   W_c = dv_c^2 / R_c,   R_c = s_y^2 + (s_flat + s_prop dv_c)^2
//! e   = P ( -dk / s_k^2 + sum_c W_c (eps_c + s_y nu_c) / dv_c )                     (2)
//! ```
//!
//! and every other burn is re-targeted, with `k_hat`, to its planned post-burn value of
//! the apsis it controls (`Y`, the one opposite the burn's apsis `X`). The state of the
//! loop is the error of the two mean apsis radii `(dr_X, dr_Y)`; a burn of delta-V `v`
//! at apsis `r_X` of an orbit whose other apsis is `r_Y` leaves the other apsis at
//!
//! ```text
//! r_Y' = f(r_X, r_Y, v) = 2 / (2 / r_X - (v_X + s v)^2 / mu) - r_X,
//! v_X  = sqrt(2 mu r_Y / (r_X (r_X + r_Y)))          (vis-viva; s = +1 raise, -1 lower)
//! ```
//!
//! and, to first order, with the partials of `f` (`f_X`, `f_Y`, `f_v`):
//!
//! - a **re-targeted** burn plans `dv_plan = -(f_X dr_X + f_Y dr_Y) / (s f_v)` more, flies
//!   `(k / k_hat) v_plan + eps = v_plan (1 - e) + eps`, so its apsis lands at
//!   `dr_Y' = s f_v (-e v + eps_j)`, and burns `fuel_j (dv_plan / v - e - (1 - beta) dk)`
//!   more fuel (the duration is `v_plan / (k_hat a)`, the mass flow scales as `k^beta`:
//!   `beta = 1` for the `scale_both` convention, 0 for `gmat`);
//! - a **fixed-duration** (calibration) burn flies `v (1 + dk) + eps`:
//!   `dr_Y' = f_X dr_X + f_Y dr_Y + s f_v (v dk + eps_j)`, fuel `beta fuel_j dk` more.
//!
//! The final radii then move the deorbit fuel `D(h_p, h_a, m)` of the problem's loop model
//! (the surrogate calibrated on the full EOL model), and the margin is
//! `M = m_end - m_dry - unusable - D`, so
//!
//! ```text
//! dM = -(1 - D_m) sum_j dfuel_j - D_hp dh_p - D_ha dh_a = c . w                     (3)
//! ```
//!
//! linear in the standard normals `w = (dk / s_k, w_1..w_N, nu_c...)`, and `sd = ||c||`.
//!
//! **A plan's circularising burn.** Near the circularisation kink (the goal within
//! [`crate::campaign::CIRCULARISATION_BAND_KM`] of the burn point's altitude: Fermi's
//! final burn) the perigee of a raise is `min(r_burn, r_far) - R`, flat in the duration
//! past circular, so the campaign gives the goal as a semi-major axis
//! ([`crate::campaign::targeter_goal`]). A hand design's goal `R + (h* + h_burn) / 2`
//! follows the trial's burn point and puts the far side at `h*`: the opposite-apsis loop
//! above. A plan's re-targeted burn holds the semi-major axis its nominal reached (the
//! Monte Carlo resolves it so), a different loop: with `g = da/dv = 2 a^2 v_b / mu` at the
//! burn point (vis-viva, a tangential burn) and the pre-burn `da = (dr_X + dr_Y) / 2`,
//!
//! ```text
//! dv_plan = -da / (s g),   da' = s g (-e v + eps),
//! dr_X' = dr_X,   dr_Y' = 2 da' - dr_X                                             (4)
//! ```
//!
//! so the burn absorbs the previous burns' energy errors (an over-delivering burn 4 leaves
//! burn 5 less to do). The two sides keep their physical names (the burn point its
//! apsis'), since a plan's next burn and the deorbit fire at fixed points, even where the
//! far side ends a few metres above the burn point. On Fermi's deterministic optimum
//! (burn 5 leaves 563.000 km over a 562.961 km burn point) the opposite-apsis loop with a
//! name swap there charged burn 4's apogee error to the deorbit's steep perigee slope
//! `D_hp` and let burn 5 absorb none of it: a margin sd of 1.10 kg against the Monte
//! Carlo's 0.78 kg. With (4) it is 0.79 kg, and the per-source terms agree with a
//! 200-trial regression of the Monte Carlo's margin on its draws to 0.08 kg
//! (`tests/robust.rs`).
//!
//! The mean is the nominal margin (the plan flown without errors). Left out, and stated:
//! the direction error (first-order zero: a 1 deg cone loses `1 - cos` of the delta-V, a
//! few mm/s that the re-targeting absorbs); the shift of each burn's own apsis by its
//! finite arc. Kept: the deorbit's own dependence on the true thrust, `D_k` (the
//! finite-burn loss of the long deorbit burns), from two full EOL designs at `k = 1 +- 2 %`
//! from the seed's final state, `dM -= D_k dk`.
//! The model is validated against the campaign Monte Carlo of the same plan (issue 22; the
//! results' DISCUSSION states the difference).
//!
//! ## The plan's variables
//! `c` depends on the plan through each burn's delta-V and fuel (and the geometry). In the
//! subproblem its Jacobian `C = dc/dp` is taken on the durations: a burn's delta-V and
//! fuel scale with its duration (`dv_j / d_j`, the rocket equation over a short burn),
//! which is how lengthening a calibration burn buys information (`W_c` grows as `d_c^2`,
//! against a flat error that does not).

use serde::{Deserialize, Serialize};

use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
use crate::orbit_measure::{Apsis, MeanApsides};
use crate::propulsion::burn::BurnType;
use crate::schema::montecarlo_campaign::CampaignMcSettings;
use crate::{ApsisError, Result};

use super::plan::DURATION_UNIT_S;
use super::problem::{CampaignRun, DeorbitModel};
use crate::schema::campaign::burn_apsis;
use std::sync::Arc;

/// The standard normal CDF `Phi(x)`: the series `1/2 + phi(x) sum x^(2n+1) / (2n+1)!!`
/// (Abramowitz & Stegun 26.2.11, all terms positive, so no cancellation in the sum) for
/// `|x| <= 7`, the continued fraction of the Mills ratio (A&S 26.2.14) beyond.
pub fn normal_cdf(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    let pdf = (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt();
    if x.abs() <= 7.0 {
        let mut term = x;
        let mut sum = x;
        let mut n = 1.0;
        while term.abs() > 1e-17 * sum.abs() {
            n += 2.0;
            term *= x * x / n;
            sum += term;
        }
        return 0.5 + pdf * sum;
    }
    // Q(t) = phi(t) / (t + 1/(t + 2/(t + 3/(t + ...)))), t = |x|.
    let t = x.abs();
    let mut cf = t;
    for k in (1..=60).rev() {
        cf = t + k as f64 / cf;
    }
    let q = pdf / cf;
    if x > 0.0 {
        1.0 - q
    } else {
        q
    }
}

/// The standard normal quantile `z_p = Phi^-1(p)`, `0 < p < 1`: Acklam's rational
/// approximation (relative error 1.15e-9) refined by one Halley step on [`normal_cdf`].
pub fn normal_quantile(p: f64) -> f64 {
    if !(p > 0.0 && p < 1.0) {
        return f64::NAN;
    }
    const A: [f64; 6] = [
        -3.969683028665376e+01,
        2.209460984245205e+02,
        -2.759285104469687e+02,
        1.383577518672690e+02,
        -3.066479806614716e+01,
        2.506628277459239e+00,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e+01,
        1.615858368580409e+02,
        -1.556989798598866e+02,
        6.680131188771972e+01,
        -1.328068155288572e+01,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-03,
        -3.223964580411365e-01,
        -2.400758277161838e+00,
        -2.549732539343734e+00,
        4.374664141464968e+00,
        2.938163982698783e+00,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-03,
        3.224671290700398e-01,
        2.445134137142996e+00,
        3.754408661907416e+00,
    ];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    let x = if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    };
    // Halley: e = Phi(x) - p, u = e / phi(x), x - u / (1 + x u / 2).
    let e = normal_cdf(x) - p;
    let u = e * (2.0 * std::f64::consts::PI).sqrt() * (0.5 * x * x).exp();
    x - u / (1.0 + 0.5 * x * u)
}

/// The campaign error model the chance constraint is taken under: the numbers of the
/// problem's `[montecarlo]` table ([`CampaignMcSettings`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorModel {
    /// 1-sigma of the thrust scale over the file's, fraction (0 when off).
    pub sigma_thrust_scale: f64,
    /// Flat part of a burn's magnitude 1-sigma, m/s.
    pub sigma_flat_m_s: f64,
    /// Proportional part, fraction of the planned delta-V.
    pub sigma_fraction: f64,
    /// 1-sigma of an achieved delta-V measurement, m/s.
    pub sigma_measurement_m_s: f64,
    /// Burns (0-based) whose achieved delta-V is measured (empty when calibration is off).
    pub calibration_burns: Vec<usize>,
    /// `d ln(mass flow) / d ln(k)`: 1 when the scale factor is in thrust and mass flow
    /// (`scale_both`), 0 when in thrust only (`gmat`).
    pub mass_flow_exponent: f64,
}

impl ErrorModel {
    /// From the `[montecarlo]` campaign settings and the propulsion convention.
    pub fn from_settings(s: &CampaignMcSettings, mass_flow_exponent: f64) -> Self {
        let m = &s.maneuver_magnitude;
        Self {
            sigma_thrust_scale: if s.thrust_scale.enabled {
                s.thrust_scale.sigma_fraction
            } else {
                0.0
            },
            sigma_flat_m_s: if m.enabled {
                1e3 * m.sigma_flat_kms
            } else {
                0.0
            },
            sigma_fraction: if m.enabled {
                m.sigma_fraction_of_planned
            } else {
                0.0
            },
            sigma_measurement_m_s: s.calibration.delta_v_noise_m_s,
            calibration_burns: if s.calibration.enabled {
                s.calibration.burns.iter().map(|b| b - 1).collect()
            } else {
                Vec::new()
            },
            mass_flow_exponent,
        }
    }

    /// 1-sigma magnitude error of a burn of `dv_m_s`, m/s.
    pub fn magnitude_sigma_m_s(&self, dv_m_s: f64) -> f64 {
        self.sigma_flat_m_s + self.sigma_fraction * dv_m_s.abs()
    }

    /// The thrust scale's posterior 1-sigma after measuring burns of `dvs_m_s` (eq. 2).
    pub fn posterior_sigma(&self, dvs_m_s: &[f64]) -> f64 {
        let sk = self.sigma_thrust_scale;
        if sk <= 0.0 {
            return 0.0;
        }
        let info: f64 = 1.0 / (sk * sk)
            + dvs_m_s
                .iter()
                .map(|&v| {
                    let r =
                        self.sigma_measurement_m_s.powi(2) + self.magnitude_sigma_m_s(v).powi(2);
                    if r > 0.0 {
                        v * v / r
                    } else {
                        0.0
                    }
                })
                .sum::<f64>();
        info.sqrt().recip()
    }
}

/// One burn as the linear model sees it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BurnLine {
    /// Burn type.
    pub burn_type: BurnType,
    /// Finite-burn delta-V, m/s.
    pub delta_v_m_s: f64,
    /// Fuel, kg.
    pub fuel_kg: f64,
    /// Flown at its planned duration in the closed loop (a calibration burn); otherwise
    /// re-targeted to its planned post-burn apsis.
    pub fixed_duration: bool,
    /// Mean apsides before the burn, km.
    pub before: MeanApsides,
    /// A hand-designed burn's goal (a `[campaign]` altitude `h*`): at the
    /// circularisation kink its semi-major axis goal `R + (h* + h_burn) / 2` follows the
    /// burn point's altitude in each trial and puts the far side at `h*`
    /// (`campaign::targeter_goal`): the opposite-apsis loop. False for a plan's
    /// re-targeted burn, which holds the semi-major axis its nominal reaches (eq. 4).
    #[serde(default)]
    pub goal_follows_burn_point: bool,
}

/// What the linear model says about one plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinCov {
    /// Nominal margin (the plan without errors), kg.
    pub margin_mean_kg: f64,
    /// Standard deviation of the margin, kg (`||c||`).
    pub margin_sigma_kg: f64,
    /// Sensitivities `c` of the margin to the standard-normal sources, kg.
    pub contributions_kg: Vec<f64>,
    /// Names of the sources, in the order of `contributions_kg`.
    pub sources: Vec<String>,
    /// Thrust-scale posterior 1-sigma after the calibration burns.
    pub posterior_sigma_thrust_scale: f64,
    /// 1-sigma of the final mean perigee and apogee altitudes, km.
    pub final_perigee_sigma_km: f64,
    /// See `final_perigee_sigma_km`.
    pub final_apogee_sigma_km: f64,
    /// 1-sigma of the campaign fuel, kg.
    pub campaign_fuel_sigma_kg: f64,
}

impl LinCov {
    /// `P(margin >= reserve)` under the Gaussian of the model.
    pub fn probability(&self, reserve_kg: f64) -> f64 {
        if self.margin_sigma_kg > 0.0 {
            normal_cdf((self.margin_mean_kg - reserve_kg) / self.margin_sigma_kg)
        } else if self.margin_mean_kg >= reserve_kg {
            1.0
        } else {
            0.0
        }
    }

    /// Share of the margin's variance held by each source kind: thrust scale, magnitude
    /// errors, measurement noise.
    pub fn variance_shares(&self) -> (f64, f64, f64) {
        let v = self.margin_sigma_kg.powi(2);
        if v <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        let mut out = (0.0, 0.0, 0.0);
        for (c, s) in self.contributions_kg.iter().zip(&self.sources) {
            let share = c * c / v;
            if s.starts_with("thrust") {
                out.0 += share;
            } else if s.contains("magnitude") {
                out.1 += share;
            } else {
                out.2 += share;
            }
        }
        out
    }
}

/// Speed at apsis `r_x` of the orbit whose other apsis is `r_y`, km/s (vis-viva).
fn apsis_speed_kms(r_x: f64, r_y: f64) -> f64 {
    (2.0 * MU_EARTH_KM3S2 * r_y / (r_x * (r_x + r_y))).sqrt()
}

/// The other apsis after adding `dv_kms` (signed) at apsis `r_x`, km.
fn other_apsis_after_km(r_x: f64, r_y: f64, dv_kms: f64) -> f64 {
    let v = apsis_speed_kms(r_x, r_y) + dv_kms;
    2.0 / (2.0 / r_x - v * v / MU_EARTH_KM3S2) - r_x
}

/// `(f_X, f_Y, f_v)`: partials of [`other_apsis_after_km`] (km/km, km/km, km per m/s), by
/// central differences of the closed form (steps of 10 m and 1 mm/s: the truncation error
/// is below 1e-6 relative on a LEO orbit).
fn partials(r_x: f64, r_y: f64, dv_kms: f64) -> (f64, f64, f64) {
    const H_KM: f64 = 0.01;
    const H_KMS: f64 = 1e-6;
    let f = other_apsis_after_km;
    (
        (f(r_x + H_KM, r_y, dv_kms) - f(r_x - H_KM, r_y, dv_kms)) / (2.0 * H_KM),
        (f(r_x, r_y + H_KM, dv_kms) - f(r_x, r_y - H_KM, dv_kms)) / (2.0 * H_KM),
        1e-3 * (f(r_x, r_y, dv_kms + H_KMS) - f(r_x, r_y, dv_kms - H_KMS)) / (2.0 * H_KMS),
    )
}

/// The altitude of apsis `a` of `o`, km.
fn post_apsis_km(o: MeanApsides, a: Apsis) -> f64 {
    match a {
        Apsis::Perigee => o.perigee_alt_km,
        Apsis::Apogee => o.apogee_alt_km,
    }
}

/// Whether re-targeted burn `b`, fired at its apsis `x` and reaching `post`, is at the
/// circularisation kink where the campaign holds its goal as a semi-major axis
/// ([`crate::campaign::circularising`]).
fn circularising(b: &BurnLine, post: MeanApsides, x: Apsis) -> bool {
    crate::campaign::circularising(
        x.opposite(),
        post_apsis_km(post, x.opposite()),
        post_apsis_km(b.before, x),
    )
}

/// A linear functional of the sources.
type Row = Vec<f64>;

fn axpy(out: &mut Row, a: f64, x: &Row) {
    for (o, v) in out.iter_mut().zip(x) {
        *o += a * v;
    }
}

fn norm(x: &Row) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// The linear-covariance state as the burns go by (module docs, eqs. 2-6): each a row
/// over the sources (thrust scale, one magnitude error per burn, one measurement per
/// calibration).
struct LinState {
    /// Burns in the campaign.
    n: usize,
    /// The calibration burns that measure the thrust scale.
    cal: Vec<usize>,
    /// Thrust scale error `dk`.
    dk: Row,
    /// Estimate error `e = k_hat - k`.
    e: Row,
    /// Information of the calibration filter.
    info: f64,
    /// The sum in eq. 2 without the P factor.
    weighted: Row,
    /// Mean perigee and apogee radius errors, km.
    dr_p: Row,
    dr_a: Row,
    /// Campaign fuel error, kg.
    dfuel: Row,
}

impl LinState {
    /// The state before the first burn, and the names of the sources.
    fn new(errors: &ErrorModel, n: usize) -> (Self, Vec<String>) {
        let cal: Vec<usize> = errors
            .calibration_burns
            .iter()
            .copied()
            .filter(|&j| j < n && errors.sigma_thrust_scale > 0.0)
            .collect();
        // Sources: thrust scale, one magnitude error per burn, one measurement per calibration.
        let n_src = 1 + n + cal.len();
        let mut sources = vec!["thrust scale".to_string()];
        sources.extend((0..n).map(|j| format!("burn {} magnitude", j + 1)));
        sources.extend(cal.iter().map(|j| format!("burn {} measurement", j + 1)));
        let sk = errors.sigma_thrust_scale;
        let mut dk = vec![0.0; n_src];
        dk[0] = sk;
        // Estimate error e = k_hat - k, and the information of the filter.
        let e: Row = dk.iter().map(|v| -v).collect();
        let info = if sk > 0.0 { 1.0 / (sk * sk) } else { 0.0 };
        // The sum in eq. 2 without the P factor.
        let weighted: Row = dk.iter().map(|v| -v * info).collect();
        let state = Self {
            n,
            cal,
            dk,
            e,
            info,
            weighted,
            dr_p: vec![0.0; n_src],
            dr_a: vec![0.0; n_src],
            dfuel: vec![0.0; n_src],
        };
        (state, sources)
    }

    fn zero(&self) -> Row {
        vec![0.0; self.dk.len()]
    }

    /// The calibration filter's update after burn `j` (eq. 2): the measurement of k,
    /// `(eps + s_y nu) / v` with weight `v^2 / R`.
    fn measure(&mut self, errors: &ErrorModel, burns: &[BurnLine], j: usize, eps: &Row) {
        let Some(c) = self.cal.iter().position(|&c| c == j) else {
            return;
        };
        let v = burns[j].delta_v_m_s;
        let r = errors.sigma_measurement_m_s.powi(2) + errors.magnitude_sigma_m_s(v).powi(2);
        if r > 0.0 {
            let w = v * v / r;
            self.info += w;
            let mut meas = eps.clone();
            meas[1 + self.n + c] = errors.sigma_measurement_m_s;
            axpy(&mut self.weighted, w / v, &meas);
            self.e = self.weighted.iter().map(|x| x / self.info).collect();
        }
    }

    /// Burn `j` (`b`, nominally reaching `post`): its errors carried to the apsides and
    /// the fuel, then the filter's update if it is a calibration burn.
    fn burn(&mut self, errors: &ErrorModel, burns: &[BurnLine], j: usize, post: MeanApsides) {
        let b = &burns[j];
        let v = b.delta_v_m_s;
        let mut eps = self.zero();
        eps[1 + j] = errors.magnitude_sigma_m_s(v);
        let x_apsis = burn_apsis(b.burn_type);
        let (r_x0, r_y0) = match x_apsis {
            Apsis::Apogee => (b.before.apogee_alt_km, b.before.perigee_alt_km),
            Apsis::Perigee => (b.before.perigee_alt_km, b.before.apogee_alt_km),
        };
        let (r_x0, r_y0) = (R_EARTH_KM + r_x0, R_EARTH_KM + r_y0);
        let s = match b.burn_type {
            BurnType::PeriapsisRaise | BurnType::ApoapsisRaise => 1.0,
            BurnType::PeriapsisLower | BurnType::ApoapsisLower => -1.0,
        };
        let (f_x, f_y, f_v) = partials(r_x0, r_y0, s * 1e-3 * v);
        let (dx, dy) = match x_apsis {
            Apsis::Apogee => (self.dr_a.clone(), self.dr_p.clone()),
            Apsis::Perigee => (self.dr_p.clone(), self.dr_a.clone()),
        };
        let mut dy_after = self.zero();
        if v <= 0.0 {
            // A burn of zero duration does nothing.
            return;
        }
        let beta = errors.mass_flow_exponent;
        if b.fixed_duration {
            // dr_Y' = f_X dr_X + f_Y dr_Y + s f_v (v dk + eps)
            axpy(&mut dy_after, f_x, &dx);
            axpy(&mut dy_after, f_y, &dy);
            axpy(&mut dy_after, s * f_v * v, &self.dk);
            axpy(&mut dy_after, s * f_v, &eps);
            axpy(&mut self.dfuel, beta * b.fuel_kg, &self.dk);
        } else if !b.goal_follows_burn_point && circularising(b, post, x_apsis) {
            let geometry = BurnGeometry { x_apsis, r_x0, s };
            self.circularising_burn(b, post, geometry, (dx, dy), &eps, beta);
            self.measure(errors, burns, j, &eps);
            return;
        } else {
            // dv_plan = -(f_X dr_X + f_Y dr_Y) / (s f_v); dr_Y' = s f_v (-e v + eps)
            let mut dv_plan = self.zero();
            axpy(&mut dv_plan, -f_x / (s * f_v), &dx);
            axpy(&mut dv_plan, -f_y / (s * f_v), &dy);
            axpy(&mut dy_after, -s * f_v * v, &self.e);
            axpy(&mut dy_after, s * f_v, &eps);
            axpy(&mut self.dfuel, b.fuel_kg / v, &dv_plan);
            axpy(&mut self.dfuel, -b.fuel_kg, &self.e);
            axpy(&mut self.dfuel, -(1.0 - beta) * b.fuel_kg, &self.dk);
        }
        // The burn leaves its own apsis where it was and the other at r_Y'; when r_Y'
        // passes r_X (a perigee raised above the old apogee), the two swap names.
        let r_y_after = other_apsis_after_km(r_x0, r_y0, s * 1e-3 * v);
        let swapped = match x_apsis {
            Apsis::Apogee => r_y_after > r_x0,
            Apsis::Perigee => r_y_after < r_x0,
        };
        match (x_apsis, swapped) {
            (Apsis::Apogee, false) => self.dr_p = dy_after,
            (Apsis::Perigee, false) => self.dr_a = dy_after,
            (Apsis::Apogee, true) => {
                self.dr_p = dx;
                self.dr_a = dy_after;
            }
            (Apsis::Perigee, true) => {
                self.dr_a = dx;
                self.dr_p = dy_after;
            }
        }
        self.measure(errors, burns, j, &eps);
    }

    /// A burn re-targeted at the circularisation kink, where the goal is the semi-major
    /// axis (`campaign::targeter_goal`, as the Monte Carlo re-targets it): the burn
    /// moves `a` from its pre-burn error (energy is kept along the coast) to the goal's,
    /// `dv_plan = (da* - da) / (s g)` with `g = da/dv = 2 a^2 v_b / mu` at the burn
    /// point, and leaves `da' = da* + s g (-e v + eps)` (eq. 6). `(dx, dy)` are the
    /// pre-burn errors of the burn point and the far side.
    fn circularising_burn(
        &mut self,
        b: &BurnLine,
        post: MeanApsides,
        geometry: BurnGeometry,
        (dx, dy): (Row, Row),
        eps: &Row,
        beta: f64,
    ) {
        let BurnGeometry { x_apsis, r_x0, s } = geometry;
        let v = b.delta_v_m_s;
        let r_post_y = R_EARTH_KM + post_apsis_km(post, x_apsis.opposite());
        let a_post = 0.5 * (r_x0 + r_post_y);
        let v_b = (MU_EARTH_KM3S2 * (2.0 / r_x0 - 1.0 / a_post)).sqrt();
        let g = 1e-3 * 2.0 * a_post * a_post * v_b / MU_EARTH_KM3S2;
        let mut da = self.zero();
        axpy(&mut da, 0.5, &dx);
        axpy(&mut da, 0.5, &dy);
        let mut dv_plan = self.zero();
        axpy(&mut dv_plan, -1.0 / (s * g), &da);
        let mut da_after = self.zero();
        axpy(&mut da_after, -s * g * v, &self.e);
        axpy(&mut da_after, s * g, eps);
        axpy(&mut self.dfuel, b.fuel_kg / v, &dv_plan);
        axpy(&mut self.dfuel, -b.fuel_kg, &self.e);
        axpy(&mut self.dfuel, -(1.0 - beta) * b.fuel_kg, &self.dk);
        // The burn point keeps its altitude error `dr_X`; the far side takes
        // `2 da' - dr_X`. A plan's next burn and the deorbit fire at fixed points of
        // the orbit, so the sides keep their physical names, the burn point its
        // apsis' (eq. 4).
        let mut far = self.zero();
        axpy(&mut far, 2.0, &da_after);
        axpy(&mut far, -1.0, &dx);
        match x_apsis {
            Apsis::Apogee => {
                self.dr_a = dx;
                self.dr_p = far;
            }
            Apsis::Perigee => {
                self.dr_p = dx;
                self.dr_a = far;
            }
        }
    }
}

/// Where a burn fires: its apsis, that apsis' pre-burn radius (km), and the sign of
/// its impulse (+1 raise, -1 lower).
#[derive(Debug, Clone, Copy)]
struct BurnGeometry {
    x_apsis: Apsis,
    r_x0: f64,
    s: f64,
}

/// The deorbit's partials `(dD/dh_p, dD/dh_a, dD/dm)` at the final orbit and mass, by
/// central differences of the loop model (steps 0.05 km and 0.5 kg).
fn deorbit_partials(
    deorbit: &dyn DeorbitModel,
    final_orbit: &MeanApsides,
    end_mass_kg: f64,
) -> Result<(f64, f64, f64)> {
    const H_KM: f64 = 0.05;
    const H_KG: f64 = 0.5;
    let d = |hp: f64, ha: f64, m: f64| -> Result<f64> {
        deorbit.deorbit_fuel_kg(
            &MeanApsides {
                perigee_alt_km: hp,
                apogee_alt_km: ha,
            },
            m,
        )
    };
    let (hp, ha) = (final_orbit.perigee_alt_km, final_orbit.apogee_alt_km);
    let d_hp = (d(hp + H_KM, ha, end_mass_kg)? - d(hp - H_KM, ha, end_mass_kg)?) / (2.0 * H_KM);
    let d_ha = (d(hp, ha + H_KM, end_mass_kg)? - d(hp, ha - H_KM, end_mass_kg)?) / (2.0 * H_KM);
    let d_m = (d(hp, ha, end_mass_kg + H_KG)? - d(hp, ha, end_mass_kg - H_KG)?) / (2.0 * H_KG);
    Ok((d_hp, d_ha, d_m))
}

/// The linear-covariance margin of a campaign (module docs, eqs. 2-3): `burns` in order,
/// `final_orbit` and `end_mass_kg` after the campaign, `margin_kg` its nominal margin,
/// `deorbit` the loop's deorbit model (its partials in the final apsides and mass) and
/// `deorbit_per_thrust_scale_kg` the full EOL model's `dD/dk` (the deorbit is flown with
/// the true thrust; [`deorbit_thrust_sensitivity_kg`]).
pub fn lincov(
    errors: &ErrorModel,
    burns: &[BurnLine],
    final_orbit: &MeanApsides,
    end_mass_kg: f64,
    margin_kg: f64,
    deorbit: &dyn DeorbitModel,
    deorbit_per_thrust_scale_kg: f64,
) -> Result<LinCov> {
    let (mut st, sources) = LinState::new(errors, burns.len());
    // The nominal orbit after burn `j`: the next burn's `before`, or the final orbit.
    let post_of = |j: usize| -> MeanApsides { burns.get(j + 1).map_or(*final_orbit, |n| n.before) };
    for j in 0..burns.len() {
        st.burn(errors, burns, j, post_of(j));
    }
    // The deorbit's partials, by central differences of the loop model.
    let (d_hp, d_ha, d_m) = deorbit_partials(deorbit, final_orbit, end_mass_kg)?;
    let mut c = st.zero();
    axpy(&mut c, -(1.0 - d_m), &st.dfuel);
    axpy(&mut c, -d_hp, &st.dr_p);
    axpy(&mut c, -d_ha, &st.dr_a);
    // The deorbit flies with the true thrust: its finite-burn loss falls as k rises.
    axpy(&mut c, -deorbit_per_thrust_scale_kg, &st.dk);
    if c.iter().any(|v| !v.is_finite()) {
        return Err(ApsisError::Numerical(
            "linear covariance of the margin: a non-finite sensitivity".into(),
        ));
    }
    let sk = errors.sigma_thrust_scale;
    Ok(LinCov {
        margin_mean_kg: margin_kg,
        margin_sigma_kg: norm(&c),
        contributions_kg: c,
        sources,
        posterior_sigma_thrust_scale: if sk > 0.0 {
            st.info.sqrt().recip()
        } else {
            0.0
        },
        final_perigee_sigma_km: norm(&st.dr_p),
        final_apogee_sigma_km: norm(&st.dr_a),
        campaign_fuel_sigma_kg: norm(&st.dfuel),
    })
}

/// The end-of-life reserve requirement.
#[derive(Debug, Clone)]
pub struct ReserveSpec {
    /// Usable fuel that must remain after the deorbit, kg (paper: 9).
    pub reserve_kg: f64,
    /// Fuel that can never be used (residuals), kg.
    pub unusable_fuel_kg: f64,
    /// The deorbit fuel model used in the loop.
    pub deorbit: Arc<dyn DeorbitModel>,
    /// The reserve must hold with a probability (`[optimizer] reserve_probability`,
    /// [`ChanceConstraint`]); `None`: deterministic.
    pub chance: Option<Arc<ChanceConstraint>>,
}

impl ReserveSpec {
    /// The margin a run needs: the reserve, plus `z_p sd` of its linear-covariance
    /// margin under a chance constraint (module docs).
    pub fn required_margin_kg(&self, run: &CampaignRun) -> Result<f64> {
        Ok(self.reserve_kg + self.back_off_kg(run)?)
    }

    /// `z_p sd` of the run's margin (0 without a chance constraint), kg.
    pub fn back_off_kg(&self, run: &CampaignRun) -> Result<f64> {
        match &self.chance {
            Some(c) => Ok(c.z * c.of_run(run, self)?.margin_sigma_kg),
            None => Ok(0.0),
        }
    }
}

/// The chance constraint of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChanceConstraint {
    /// Required probability `p`.
    pub probability: f64,
    /// `z_p`.
    pub z: f64,
    /// The error model.
    pub errors: ErrorModel,
    /// Per burn: flown at its planned duration in the closed loop (a calibration burn).
    pub fixed_duration: Vec<bool>,
    /// The start orbit, measured as every other orbit.
    pub start_orbit: MeanApsides,
    /// `dD/dk` of the full EOL model at the seed, kg per unit of thrust scale
    /// ([`deorbit_thrust_sensitivity_kg`]).
    pub deorbit_per_thrust_scale_kg: f64,
}

impl ChanceConstraint {
    /// The chance constraint at probability `p` under `errors`.
    pub fn new(
        probability: f64,
        errors: ErrorModel,
        fixed_duration: Vec<bool>,
        start_orbit: MeanApsides,
    ) -> Self {
        Self {
            probability,
            z: normal_quantile(probability),
            errors,
            fixed_duration,
            start_orbit,
            deorbit_per_thrust_scale_kg: 0.0,
        }
    }

    /// Number of sources of a campaign of `n_burns` (the length of `c`).
    pub fn n_sources(&self, n_burns: usize) -> usize {
        let cal = if self.errors.sigma_thrust_scale > 0.0 {
            self.errors
                .calibration_burns
                .iter()
                .filter(|&&j| j < n_burns)
                .count()
        } else {
            0
        };
        1 + n_burns + cal
    }

    /// The model's lines of a simulated plan: the burns with their pre-burn orbits.
    pub fn lines(&self, run: &CampaignRun) -> Vec<BurnLine> {
        let mut before = self.start_orbit;
        run.burns
            .iter()
            .enumerate()
            .map(|(j, b)| {
                let line = BurnLine {
                    burn_type: b.burn_type,
                    delta_v_m_s: b.delta_v_m_s,
                    fuel_kg: b.fuel_used_kg,
                    fixed_duration: self.fixed_duration.get(j).copied().unwrap_or(false),
                    before,
                    goal_follows_burn_point: false,
                };
                before = MeanApsides {
                    perigee_alt_km: b.perigee_alt_km,
                    apogee_alt_km: b.apogee_alt_km,
                };
                line
            })
            .collect()
    }

    /// The linear model of a simulated plan (`deorbit`: the loop's model).
    pub fn of_run(&self, run: &CampaignRun, reserve: &ReserveSpec) -> Result<LinCov> {
        let lines = self.lines(run);
        lincov(
            &self.errors,
            &lines,
            &run.final_orbit,
            run.final_mass_kg,
            run.fuel_after_deorbit_kg,
            reserve.deorbit.as_ref(),
            self.deorbit_per_thrust_scale_kg,
        )
    }

    /// `dc / dp` (columns: the plan's variables, `(offset, duration)` per burn): each
    /// burn's delta-V and fuel scaled with its duration (module docs), by central
    /// differences of [`lincov`] with a 1 % step of the duration; the offsets' columns
    /// are zero.
    pub fn jacobian(
        &self,
        run: &CampaignRun,
        reserve: &ReserveSpec,
    ) -> Result<nalgebra::DMatrix<f64>> {
        let lines = self.lines(run);
        let n = lines.len();
        let n_src = self.n_sources(n);
        let mut jac = nalgebra::DMatrix::zeros(n_src, 2 * n);
        for j in 0..n {
            let d_s = run.burns[j].duration_s;
            if d_s <= 0.0 || lines[j].delta_v_m_s <= 0.0 {
                continue;
            }
            let h = 0.01;
            let at = |f: f64| -> Result<Vec<f64>> {
                let mut l = lines.clone();
                l[j].delta_v_m_s *= f;
                l[j].fuel_kg *= f;
                Ok(lincov(
                    &self.errors,
                    &l,
                    &run.final_orbit,
                    run.final_mass_kg,
                    run.fuel_after_deorbit_kg,
                    reserve.deorbit.as_ref(),
                    self.deorbit_per_thrust_scale_kg,
                )?
                .contributions_kg)
            };
            let (up, down) = (at(1.0 + h)?, at(1.0 - h)?);
            // A duration unit (one minute) is 60 / d_s of the duration.
            let per_unit = DURATION_UNIT_S / d_s;
            for i in 0..up.len() {
                jac[(i, 2 * j + 1)] = (up[i] - down[i]) / (2.0 * h) * per_unit;
            }
        }
        Ok(jac)
    }
}

/// `dD/dk` of the full end-of-life model ([`crate::eol::deorbit`], targeted finite burns)
/// from `final_state`: the deorbit is designed and flown with the true thrust scale, and
/// a stronger thrust shortens its long burns and their arc loss (a central difference of
/// +-2 % in `k`; the campaign Monte Carlo of Table 2 regresses -21 kg per unit of `k`).
pub fn deorbit_thrust_sensitivity_kg(
    context: &crate::eol::EolContext,
    final_state: &crate::SpacecraftState,
    eol: &crate::schema::eol::EolConfig,
) -> Result<f64> {
    const H: f64 = 0.02;
    let at = |k: f64| -> Result<f64> {
        let ctx = crate::eol::EolContext {
            propagator: context.propagator.clone(),
            system: std::sync::Arc::new(context.system.with_thrust_scale(k)?),
            dry_mass_kg: context.dry_mass_kg,
        };
        Ok(crate::eol::deorbit(&ctx, final_state, eol)?.deorbit_fuel_kg)
    };
    Ok((at(1.0 + H)? - at(1.0 - H)?) / (2.0 * H))
}

/// `d ln(mass flow) / d ln(k)` of a propulsion system: 1 when the scale factor enters the
/// mass flow (`scale_both`), 0 when only the thrust (`gmat`), measured on the system.
pub fn mass_flow_exponent(
    system: &crate::propulsion::thruster::PropulsionSystem,
    fuel_kg: f64,
) -> Result<f64> {
    const K: f64 = 1.01;
    let a = system.performance(fuel_kg)?.mass_flow_kg_s;
    let b = system
        .with_thrust_scale(K)?
        .performance(fuel_kg)?
        .mass_flow_kg_s;
    Ok((b / a).ln() / K.ln())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tabulated standard normal quantiles (Abramowitz & Stegun table 26.5, 10 digits).
    #[test]
    fn quantiles_match_the_tables() {
        for (p, z) in [
            (0.9, 1.2815515655),
            (0.975, 1.9599639845),
            (0.99, 2.3263478740),
            (0.999, 3.0902323062),
            (0.9999, 3.7190164855),
            (0.99999, 4.2648907939),
            (0.5, 0.0),
            (0.01, -2.3263478740),
        ] {
            let q = normal_quantile(p);
            assert!((q - z).abs() < 2e-9, "p {p}: {q} against {z}");
        }
        assert!(normal_quantile(1.0).is_nan() && normal_quantile(0.0).is_nan());
    }

    /// Phi at tabulated points (A&S table 26.1) and in the far tail (Q(8) = 6.22096e-16).
    #[test]
    fn cdf_matches_the_tables() {
        for (x, p) in [
            (0.0, 0.5),
            (1.0, 0.8413447461),
            (2.0, 0.9772498681),
            (-3.0, 0.0013498980),
            (4.5, 0.9999966023),
        ] {
            assert!((normal_cdf(x) - p).abs() < 1e-10, "{x}: {}", normal_cdf(x));
        }
        let q8 = normal_cdf(-8.0);
        assert!((q8 / 6.220960574e-16 - 1.0).abs() < 1e-6, "{q8}");
    }

    /// One fixed burn followed by one re-targeted burn of the same apsis: the second
    /// corrects the first, so the final apsis error is the second burn's execution error
    /// alone, `f_v (-e v2 + eps_2)`, with `e = -dk` (no calibration): a closed form.
    #[test]
    fn a_retargeted_burn_leaves_only_its_own_execution_error() {
        #[derive(Debug)]
        struct Flat;
        impl DeorbitModel for Flat {
            fn name(&self) -> String {
                "flat".into()
            }
            // The deorbit costs 0.5 kg per km of perigee.
            fn deorbit_fuel_kg(&self, o: &MeanApsides, _m: f64) -> Result<f64> {
                Ok(0.5 * o.perigee_alt_km)
            }
        }
        let errors = ErrorModel {
            sigma_thrust_scale: 0.02,
            sigma_flat_m_s: 0.1,
            sigma_fraction: 0.0,
            sigma_measurement_m_s: 0.0,
            calibration_burns: vec![],
            mass_flow_exponent: 1.0,
        };
        let before = MeanApsides {
            perigee_alt_km: 500.0,
            apogee_alt_km: 520.0,
        };
        let line = |fixed, v| BurnLine {
            burn_type: BurnType::PeriapsisRaise,
            delta_v_m_s: v,
            fuel_kg: 2.0 * v,
            fixed_duration: fixed,
            before,
            goal_follows_burn_point: false,
        };
        let out = lincov(
            &errors,
            &[line(true, 1.0), line(false, 5.0)],
            &before,
            4000.0,
            10.0,
            &Flat,
            0.0,
        )
        .unwrap();
        let (_, _, f_v) = partials(R_EARTH_KM + 520.0, R_EARTH_KM + 500.0, 5e-3);
        // Perigee error: dk v2 (e = -dk) and eps_2.
        let expected = f_v * ((0.02 * 5.0f64).powi(2) + 0.1f64.powi(2)).sqrt();
        assert!(
            (out.final_perigee_sigma_km / expected - 1.0).abs() < 1e-9,
            "{} against {expected}",
            out.final_perigee_sigma_km
        );
        // The first burn's magnitude error moves the margin only through the fuel the
        // second spends correcting it (the deorbit sees no final error from it):
        // dM = -(fuel_2 / v_2) dv_plan, dv_plan = -f_Y2 (f_v1 eps_1) / f_v2.
        let (_, _, f_v1) = partials(R_EARTH_KM + 520.0, R_EARTH_KM + 500.0, 1e-3);
        let (_, f_y2, _) = partials(R_EARTH_KM + 520.0, R_EARTH_KM + 500.0, 5e-3);
        let expected = 2.0 * f_y2 * f_v1 * 0.1 / f_v;
        assert!(
            (out.contributions_kg[1] / expected - 1.0).abs() < 1e-9,
            "{} against {expected}",
            out.contributions_kg[1]
        );
    }
}
