//! The campaign as a nonlinear program for the SCvx engine ([`crate::scp`]): its terms.
//!
//! The files form a chain, lowest first, so that no two use each other: this file holds
//! what a run is measured against and what it records ([`Scaling`], [`TargetOrbit`],
//! [`Band`], the deorbit surrogate, [`BurnRecord`], [`CampaignRun`]);
//! [`super::robust`] the reserve ([`super::robust::ReserveSpec`], with its chance
//! constraint); [`super::model`] the [`super::model::CampaignModel`] that simulates a plan;
//! [`super::jacobian`] and [`super::verify`] its Jacobian and its re-flight; and
//! [`super::program`] the [`super::program::CampaignProblem`] the engine solves, which binds
//! them.
//!
//! ## Evaluation
//! A point `p` (burn offsets and durations, [`super::plan`]) is evaluated by simulating the
//! whole campaign with the full-fidelity propagator, burns at fixed epochs and durations (no
//! targeting inside the loop), as a chain of segments:
//!
//! ```text
//! x_0 = initial state,   x_k = propagate(x_{k-1} -> cut-off_k, burn k)   (k = 1..N)
//! ```
//!
//! and then computing, in O(1) units ([`Scaling`]: altitudes in `L`, 10 km for the default
//! 10 m tolerance; fuel in `F`, the fuel that raises the semi-major axis by `L`):
//!
//! | quantity | residual |
//! |---|---|
//! | objective: fuel used `m_0 - m_N` | `f = fuel / F` |
//! | final mean semi-major axis | `h = (a - a_T) / L` |
//! | final eccentricity, circular target | `h = a (e cos(w+W), e sin(w+W)) / L` |
//! | final eccentricity, elliptical target | `h = (a e - (a e)_T) / L` |
//! | each post-burn mean perigee >= band minimum | `g = (min - h_p,k) / L` |
//! | each post-burn mean apogee <= band maximum | `g = (h_a,k - max) / L` |
//! | reserve: usable fuel left - deorbit fuel >= reserve | `g = (reserve - margin) / F` |
//!
//! The burn spacing `ignition_{k+1} >= cut-off_k + checkout` and the campaign window are
//! affine in `p` and go to the engine as exact linear constraints (rows in hours).
//!
//! The target perigee and apogee altitudes enter as `a = R_e + (h_p + h_a)/2` and
//! `a e = (h_a - h_p)/2`: the apsis altitudes `a (1 -+ |e|)` have a kink at `e = 0`, right
//! where a circular target puts the solution, which would wreck the linearisation; the
//! equinoctial eccentricity vector is smooth there.
//!
//! Every orbit is the *measured* orbit of [`crate::orbit_measure`]: the Hann-weighted
//! average of the Brouwer-Lyddane mean elements over the two orbits of coast that follow
//! the state (`a (1 -+ e) - R_e` above the equatorial radius `R_e = 6378.1363 km`). A
//! burn's post-burn orbit is measured on the coast after its cut-off (the same
//! propagation that carries the state to the next burn, when the next ignition is at
//! least one window later; otherwise a separate window), and the final orbit on the two
//! orbits after the last cut-off. A point value at the cut-off would swing by hundreds of
//! metres with where it is read (the tesseral terms Brouwer's J2 theory keeps), and the
//! optimizer would time the last cut-off against the swing.
//!
//! ## Segment cache
//! Segment `k` depends only on `x_{k-1}` and burn `k`'s two variables, so its result is
//! cached under the exact bits of `p_1..p_k`. A finite difference in burn `k`'s variables
//! then re-propagates only from the end of burn `k - 1`. Because every evaluation is the same
//! chain of segment propagations (a cache hit returns the bits a recomputation would give),
//! evaluations stay deterministic whatever is in the cache and in whatever order rayon runs
//! them.

use std::fmt;
use std::sync::Arc;

use hifitime::Epoch;
use serde::{Deserialize, Serialize};

use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
use crate::propulsion::burn::fuel_for_delta_v_kg;
use crate::propulsion::thruster::PropulsionSystem;
use crate::{ApsisError, Result, SpacecraftState};

/// Fraction of the target tolerance that the SCvx feasibility tolerance stands for: the
/// final apsides are then met to the tolerance with the eccentricity vector split in two
/// components and the loop's own noise to spare.
pub const FEASIBILITY_FRACTION_OF_TOLERANCE: f64 = 0.4;

/// The units the residuals and the objective are scaled by, derived from the problem
/// (issue 10, item 7), so that the SCvx settings mean the same on any orbit, spacecraft
/// and tolerance:
///
/// - **altitude unit**: the feasibility tolerance `tol` of the loop (a scaled residual) is
///   [`FEASIBILITY_FRACTION_OF_TOLERANCE`] of the target tolerance,
///   `alt_unit = 0.4 tolerance / tol` (10 km for 10 m and the default 4e-4);
/// - **fuel unit**: the fuel of the tangential delta-V that raises the semi-major axis by
///   one altitude unit on the start orbit, `dv = v da / (2 a)` (Gauss's equation for a
///   near-circular orbit) through the rocket equation `m0 dv / c`. A kilometre of mean
///   semi-major axis then costs about one fuel unit per altitude unit, the multipliers of
///   the altitude rows are of order 1, and the default penalty weight (10) is exact with
///   margin whatever the spacecraft's mass (11.0 kg for Fermi's 4356 kg at 506 x 526 km).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Scaling {
    /// Altitude unit of the residuals (semi-major axis, `a e`, band), km.
    pub alt_unit_km: f64,
    /// Fuel unit of the objective and the reserve residual, kg.
    pub fuel_unit_kg: f64,
}

impl Scaling {
    /// The scaling of the module docs for a target `tolerance_km`, a loop feasibility
    /// tolerance `tol_feasibility`, the `initial` state and exhaust velocity `c_m_s`.
    pub fn derive(
        tolerance_km: f64,
        tol_feasibility: f64,
        initial: &SpacecraftState,
        c_m_s: f64,
    ) -> Result<Self> {
        let alt_unit_km = FEASIBILITY_FRACTION_OF_TOLERANCE * tolerance_km / tol_feasibility;
        let r = initial.position_km.norm();
        let v = initial.velocity_kms.norm();
        let a = 1.0 / (2.0 / r - v * v / MU_EARTH_KM3S2);
        let dv_m_s = 1e3 * v * alt_unit_km / (2.0 * a);
        let fuel_unit_kg = initial.mass_kg * dv_m_s / c_m_s;
        if !(alt_unit_km.is_finite()
            && alt_unit_km > 0.0
            && fuel_unit_kg.is_finite()
            && fuel_unit_kg > 0.0)
        {
            return Err(ApsisError::Numerical(format!(
                "optimizer scaling: altitude unit {alt_unit_km} km, fuel unit {fuel_unit_kg} kg \
                 (tolerance {tolerance_km} km, feasibility {tol_feasibility}, a = {a} km, c = {c_m_s} m/s)"
            )));
        }
        Ok(Self {
            alt_unit_km,
            fuel_unit_kg,
        })
    }
}

/// The target orbit: mean perigee and apogee altitudes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TargetOrbit {
    /// Mean perigee altitude, km.
    pub perigee_alt_km: f64,
    /// Mean apogee altitude, km.
    pub apogee_alt_km: f64,
    /// Accepted miss on each, km.
    pub tolerance_km: f64,
}

/// The science altitude band (paper, Section 2.3: 450-575 km).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Band {
    /// Lowest mean perigee altitude after any burn, km.
    pub min_alt_km: f64,
    /// Highest mean apogee altitude after any burn, km.
    pub max_alt_km: f64,
}

use crate::orbit_measure::{MeanApsides, MeanOrbit};

impl TargetOrbit {
    /// Target semi-major axis, km.
    pub fn sma_km(&self) -> f64 {
        R_EARTH_KM + 0.5 * (self.perigee_alt_km + self.apogee_alt_km)
    }

    /// Target `a e = (h_a - h_p) / 2`, km.
    pub fn ae_km(&self) -> f64 {
        0.5 * (self.apogee_alt_km - self.perigee_alt_km)
    }

    /// A circular target (within the tolerance) is reached by nulling the eccentricity
    /// vector; an elliptical one by matching `a e` (its apsis line is left free).
    pub fn is_circular(&self) -> bool {
        self.ae_km() <= self.tolerance_km
    }

    /// Terminal residuals in units of `unit_km`: `a - a_T`, then `a e_x, a e_y` (circular
    /// target) or `a e - (a e)_T` (elliptical).
    pub fn residuals(&self, orbit: &MeanOrbit, unit_km: f64) -> Vec<f64> {
        let a = orbit.sma_km;
        let mut r = vec![(a - self.sma_km()) / unit_km];
        if self.is_circular() {
            r.push(a * orbit.ex / unit_km);
            r.push(a * orbit.ey / unit_km);
        } else {
            r.push((a * orbit.ecc() - self.ae_km()) / unit_km);
        }
        r
    }

    /// Names of [`Self::residuals`].
    pub fn residual_names(&self) -> Vec<String> {
        let mut n = vec![format!(
            "final mean semi-major axis = {:.3} km ({} x {} km)",
            self.sma_km(),
            self.perigee_alt_km,
            self.apogee_alt_km
        )];
        if self.is_circular() {
            n.push("final mean a e cos(w + W) = 0 km (circular target)".into());
            n.push("final mean a e sin(w + W) = 0 km (circular target)".into());
        } else {
            n.push(format!("final mean a e = {:.3} km", self.ae_km()));
        }
        n
    }
}

/// The end-of-life deorbit fuel from the orbit left by the campaign.
pub trait DeorbitModel: Send + Sync + fmt::Debug {
    /// Short description for reports.
    fn name(&self) -> String;
    /// Fuel the deorbit needs from `orbit` with total mass `mass_kg`, kg.
    fn deorbit_fuel_kg(&self, orbit: &MeanApsides, mass_kg: f64) -> Result<f64>;
}

/// Cheap deorbit surrogate for the optimization loop: the EOL sequence's retrograde burns
/// at apogee, each lowering the perigee to the next of `perigee_steps_km`, as impulses
/// (vis-viva), their fuel from the rocket equation `m (1 - exp(-dV / c))` with the exhaust
/// velocity `c = thrust / mass flow` of the propulsion system at the fuel left (the
/// blow-down Isp and the problem's scale-factor convention), plus `bias_kg`: the difference
/// from the full EOL model (finite burns designed by the targeter) at the last point where
/// both were computed. The bias changes slowly with the final orbit (it is mostly the
/// finite-burn loss of the long deorbit burns), so the corrected surrogate matches the full
/// model and its slope closely near that point; the optimizer re-calibrates it and
/// re-verifies with the full model at the end.
#[derive(Debug, Clone)]
pub struct ImpulsiveDeorbit {
    /// The propulsion system.
    pub system: Arc<PropulsionSystem>,
    /// Dry mass, kg.
    pub dry_mass_kg: f64,
    /// Mean perigee altitude after each burn, km (the last is the reentry perigee).
    pub perigee_steps_km: Vec<f64>,
    /// Correction to the full EOL model, kg.
    pub bias_kg: f64,
}

impl ImpulsiveDeorbit {
    /// Impulses of the perigee steps, m/s (a step above the current perigee is skipped).
    pub fn delta_vs_m_s(&self, orbit: &MeanApsides) -> Vec<f64> {
        let ra = R_EARTH_KM + orbit.apogee_alt_km;
        let v_at_apogee = |rp_km: f64| (MU_EARTH_KM3S2 * (2.0 / ra - 2.0 / (ra + rp_km))).sqrt();
        let mut rp = R_EARTH_KM + orbit.perigee_alt_km;
        let mut out = Vec::new();
        for &h in &self.perigee_steps_km {
            let rp_next = R_EARTH_KM + h;
            if rp_next >= rp {
                continue;
            }
            out.push(1e3 * (v_at_apogee(rp) - v_at_apogee(rp_next)));
            rp = rp_next;
        }
        out
    }

    /// Deorbit fuel without the bias, kg.
    pub fn raw_fuel_kg(&self, orbit: &MeanApsides, mass_kg: f64) -> Result<f64> {
        let mut m = mass_kg;
        for dv in self.delta_vs_m_s(orbit) {
            let c = self
                .system
                .performance((m - self.dry_mass_kg).max(0.0))?
                .exhaust_velocity_m_s();
            m -= fuel_for_delta_v_kg(m, dv, c)?;
        }
        Ok(mass_kg - m)
    }
}

impl DeorbitModel for ImpulsiveDeorbit {
    fn name(&self) -> String {
        format!(
            "impulsive surrogate: apogee burns to perigees {:?} km, rocket equation, bias {:+.3} kg to the full EOL model",
            self.perigee_steps_km, self.bias_kg
        )
    }

    fn deorbit_fuel_kg(&self, orbit: &MeanApsides, mass_kg: f64) -> Result<f64> {
        Ok(self.raw_fuel_kg(orbit, mass_kg)? + self.bias_kg)
    }
}

/// One simulated burn.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BurnRecord {
    /// Label.
    pub name: String,
    /// Burn type.
    pub burn_type: crate::propulsion::burn::BurnType,
    /// Ignition.
    #[serde(with = "super::plan::epoch_iso")]
    pub ignition: Epoch,
    /// Cut-off.
    #[serde(with = "super::plan::epoch_iso")]
    pub cutoff: Epoch,
    /// Duration, s.
    pub duration_s: f64,
    /// Mass at ignition, kg.
    pub mass_start_kg: f64,
    /// Mass at cut-off, kg.
    pub mass_end_kg: f64,
    /// Fuel used, kg.
    pub fuel_used_kg: f64,
    /// Finite-burn delta-V `int |F/m| dt`, m/s.
    #[serde(rename = "delta_v_ms")]
    pub delta_v_m_s: f64,
    /// Time-mean thrust of one jet, N.
    pub mean_thrust_per_jet_n: f64,
    /// Post-burn measured mean perigee altitude, km.
    pub perigee_alt_km: f64,
    /// Post-burn measured mean apogee altitude, km.
    pub apogee_alt_km: f64,
    /// State at cut-off (EME2000).
    #[serde(skip)]
    pub end_state: Option<SpacecraftState>,
    /// The measured orbit left by the previous burn (segment `k` measures it on the
    /// coast it starts with); `None` for the first burn.
    #[serde(skip)]
    pub previous_orbit: Option<MeanOrbit>,
}

/// A simulated campaign.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CampaignRun {
    /// One record per burn.
    pub burns: Vec<BurnRecord>,
    /// Final measured mean orbit (the two orbits after the last cut-off).
    pub final_orbit: MeanApsides,
    /// The same as `a` and eccentricity vector.
    pub final_mean: MeanOrbit,
    /// Total fuel used, kg.
    pub total_fuel_kg: f64,
    /// Sum of the finite-burn delta-Vs, m/s.
    #[serde(rename = "total_delta_v_ms")]
    pub total_delta_v_m_s: f64,
    /// Mass after the last burn, kg.
    pub final_mass_kg: f64,
    /// Usable fuel after the campaign, kg.
    pub usable_fuel_after_kg: f64,
    /// Deorbit fuel from the final orbit (loop model), kg.
    pub deorbit_fuel_kg: f64,
    /// Usable fuel after the deorbit, kg (must be >= the reserve).
    pub fuel_after_deorbit_kg: f64,
    /// First ignition to last cut-off, s.
    pub campaign_length_s: f64,
}
