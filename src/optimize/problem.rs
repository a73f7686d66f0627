//! The campaign as a nonlinear program for the SCvx engine ([`crate::scp`]).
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

use std::collections::HashMap;
use std::fmt;
use std::sync::{Arc, Mutex};

use hifitime::{Duration, Epoch};
use serde::{Deserialize, Serialize};

use super::plan::{seconds_between, BurnSlot, Plan, DURATION_UNIT_S};
use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
use crate::propagate::{Propagator, PropulsiveBurn, ScheduledBurn};
use crate::propulsion::burn::fuel_for_delta_v_kg;
use crate::propulsion::thruster::PropulsionSystem;
use crate::scp::{Evaluation, LinearConstraint, ScpProblem};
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
/// Time unit of the linear constraint rows, s.
const TIME_UNIT_S: f64 = 3600.0;
/// Entries kept in the segment cache before it is cleared.
const CACHE_CAPACITY: usize = 4096;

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
    /// [`super::robust`]); `None`: deterministic.
    pub chance: Option<Arc<super::robust::ChanceConstraint>>,
}

impl ReserveSpec {
    /// The margin a run needs: the reserve, plus `z_p sd` of its linear-covariance
    /// margin under a chance constraint (module docs of [`super::robust`]).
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

/// Everything fixed about a campaign except the plan's variables.
#[derive(Debug, Clone)]
pub struct CampaignModel {
    /// Full-fidelity propagator (thrust sampling off for speed).
    pub propagator: Propagator,
    /// The propulsion system.
    pub system: Arc<PropulsionSystem>,
    /// Dry mass, kg.
    pub dry_mass_kg: f64,
    /// Initial state.
    pub initial: SpacecraftState,
    /// Target orbit.
    pub target: TargetOrbit,
    /// Altitude band.
    pub band: Band,
    /// Reserve.
    pub reserve: ReserveSpec,
    /// Least time from a cut-off to the next ignition, s, for a burn that gives no
    /// `wait_after_s` of its own (each slot carries its own, [`BurnSlot::wait_after_s`]).
    pub checkout_s: f64,
    /// Coast after the last cut-off before the final orbit is measured, s (the
    /// campaign's `final_coast_s`, default the checkout interval, as `apsis evaluate`).
    pub final_coast_s: f64,
    /// Earliest first ignition.
    pub window_start: Epoch,
    /// Latest last cut-off.
    pub window_end: Epoch,
    /// Units of the residuals and the objective.
    pub scaling: Scaling,
    /// Operational windows ([`super::windows`]).
    pub windows: Arc<super::windows::Rules>,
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
    pub delta_v_ms: f64,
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
    pub total_delta_v_ms: f64,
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

impl CampaignModel {
    /// The thrust source of a burn type.
    pub(crate) fn source(&self, slot: &BurnSlot) -> Arc<PropulsiveBurn> {
        Arc::new(PropulsiveBurn {
            system: self.system.clone(),
            direction: slot.burn_type.direction(),
            dry_mass_kg: self.dry_mass_kg,
        })
    }

    /// The scheduled burns of a plan (for a continuous propagation or output files).
    pub fn scheduled_burns(&self, plan: &Plan) -> Vec<ScheduledBurn> {
        (0..plan.len())
            .filter(|&k| plan.durations_s[k] > 0.0)
            .map(|k| ScheduledBurn {
                start: plan.ignition(k),
                duration_s: plan.duration_exact_s(k),
                source: self.source(&plan.slots[k]),
            })
            .collect()
    }

    /// Segment `k`: from `from` (the state after burn `k - 1`) through burn `k`.
    fn segment(&self, plan: &Plan, k: usize, from: &SpacecraftState) -> Result<BurnRecord> {
        let slot = &plan.slots[k];
        // A candidate that violates the spacing by solver round-off (or a finite-difference
        // point next to an active spacing) would otherwise start the burn before the
        // previous one ended.
        let ignition = plan.ignition(k).max(from.epoch);
        let cutoff = ignition + Duration::from_seconds(plan.durations_s[k]);
        // The duration as the epochs hold it (whole nanoseconds), so that the propagator's
        // ignition + duration lands exactly on the cut-off.
        let duration_s = (cutoff - ignition).to_seconds();
        // The orbit the previous burn left, measured on the coast that follows it; when
        // the next ignition is a window or more away that coast is the one flown.
        let (previous_orbit, from) = if k > 0 {
            let m = crate::orbit_measure::measure(&self.propagator, from)?;
            let cont = if m.end_state.epoch <= ignition {
                m.end_state
            } else {
                *from
            };
            (Some(m.orbit), cont)
        } else {
            (None, *from)
        };
        let from = &from;
        let (end, fuel, dv, thrust) = if duration_s > 0.0 {
            let burn = ScheduledBurn {
                start: ignition,
                duration_s,
                source: self.source(slot),
            };
            let run = self.propagator.propagate(from, cutoff, &[burn], None)?;
            let b = run.burns.first().ok_or_else(|| {
                ApsisError::Numerical(format!("{}: the propagator did not execute it", slot.name))
            })?;
            (
                run.final_state,
                b.fuel_used_kg,
                b.delta_v_ms,
                b.mean_thrust_per_jet_n,
            )
        } else {
            let end = self
                .propagator
                .propagate(from, cutoff, &[], None)?
                .final_state;
            (end, 0.0, 0.0, 0.0)
        };
        // Filled from the next segment's (or the final) measurement in `finish`.
        let mean = MeanApsides::point(&end)?;
        Ok(BurnRecord {
            name: slot.name.clone(),
            burn_type: slot.burn_type,
            ignition,
            cutoff,
            duration_s,
            mass_start_kg: from.mass_kg,
            mass_end_kg: end.mass_kg,
            fuel_used_kg: fuel,
            delta_v_ms: dv,
            mean_thrust_per_jet_n: thrust,
            perigee_alt_km: mean.perigee_alt_km,
            apogee_alt_km: mean.apogee_alt_km,
            end_state: Some(end),
            previous_orbit,
        })
    }

    /// The end of the campaign after the last cut-off state `end`: `end` coasted over the
    /// final coast (`final_coast_s`). The final orbit is measured from here and the end of
    /// life starts here, in the loop as in `apsis evaluate` and the campaign Monte Carlo
    /// (both coast `last cut-off + final_coast_s` before the deorbit): one end-of-life
    /// margin per plan.
    pub fn campaign_end(&self, end: &SpacecraftState) -> Result<SpacecraftState> {
        crate::orbit_measure::coast(
            &self.propagator,
            end,
            end.epoch + Duration::from_seconds(self.final_coast_s),
        )
    }

    /// Final measured orbit after the last cut-off state `end`: the two orbits that follow
    /// the final coast ([`Self::campaign_end`]), as `apsis evaluate` takes it.
    pub fn final_orbit_after(&self, end: &SpacecraftState) -> Result<MeanOrbit> {
        let at = self.campaign_end(end)?;
        Ok(crate::orbit_measure::measure(&self.propagator, &at)?.orbit)
    }

    /// Assembles a run from its burn records.
    fn finish(&self, plan: &Plan, mut burns: Vec<BurnRecord>) -> Result<CampaignRun> {
        let end = burns
            .last()
            .and_then(|b| b.end_state)
            .unwrap_or(self.initial);
        let final_mean = self.final_orbit_after(&end)?;
        let final_orbit = final_mean.apsides();
        // Each burn's post-burn orbit as the next segment measured it, from its cut-off;
        // the last burn's from its cut-off too (as the independent re-flight measures it,
        // `verify`): after a final coast of days the final orbit has drifted from it (J3,
        // drag: 0.6 km of apsis after the checkout schedule's day), so it only stands in
        // when there is no final coast.
        let last_after = if self.final_coast_s > 0.0 && !burns.is_empty() {
            crate::orbit_measure::measure(&self.propagator, &end)?.orbit
        } else {
            final_mean
        };
        let measured: Vec<MeanOrbit> = burns
            .iter()
            .skip(1)
            .map(|b| b.previous_orbit.unwrap_or(final_mean))
            .chain(std::iter::once(last_after))
            .collect();
        for (b, m) in burns.iter_mut().zip(measured) {
            let a = m.apsides();
            b.perigee_alt_km = a.perigee_alt_km;
            b.apogee_alt_km = a.apogee_alt_km;
        }
        let total_fuel_kg = self.initial.mass_kg - end.mass_kg;
        let fuel_left = end.mass_kg - self.dry_mass_kg;
        let usable = fuel_left - self.reserve.unusable_fuel_kg;
        let deorbit = self
            .reserve
            .deorbit
            .deorbit_fuel_kg(&final_orbit, end.mass_kg)?;
        let campaign_length_s = if plan.is_empty() {
            0.0
        } else {
            seconds_between(burns[0].ignition, burns[burns.len() - 1].cutoff)
        };
        Ok(CampaignRun {
            total_delta_v_ms: burns.iter().map(|b| b.delta_v_ms).sum(),
            burns,
            final_orbit,
            final_mean,
            total_fuel_kg,
            final_mass_kg: end.mass_kg,
            usable_fuel_after_kg: usable,
            deorbit_fuel_kg: deorbit,
            fuel_after_deorbit_kg: usable - deorbit,
            campaign_length_s,
        })
    }

    /// Simulates a plan without the cache.
    pub fn simulate(&self, plan: &Plan) -> Result<CampaignRun> {
        let mut burns: Vec<BurnRecord> = Vec::with_capacity(plan.len());
        for k in 0..plan.len() {
            let from = burns
                .last()
                .and_then(|b| b.end_state)
                .unwrap_or(self.initial);
            burns.push(self.segment(plan, k, &from)?);
        }
        self.finish(plan, burns)
    }

    /// The residuals of a run (module table).
    pub fn evaluation(&self, run: &CampaignRun) -> Evaluation {
        let t = &self.target;
        let mut inequalities = Vec::with_capacity(2 * run.burns.len() + 1);
        let Scaling {
            alt_unit_km,
            fuel_unit_kg,
        } = self.scaling;
        for b in &run.burns {
            inequalities.push((self.band.min_alt_km - b.perigee_alt_km) / alt_unit_km);
            inequalities.push((b.apogee_alt_km - self.band.max_alt_km) / alt_unit_km);
        }
        // A run the linear model cannot take has no finite standard deviation: the
        // residual is then non-finite and the engine rejects the point.
        let back_off = self.reserve.back_off_kg(run).unwrap_or(f64::NAN);
        inequalities
            .push((self.reserve.reserve_kg + back_off - run.fuel_after_deorbit_kg) / fuel_unit_kg);
        Evaluation {
            objective: run.total_fuel_kg / fuel_unit_kg,
            equalities: t.residuals(&run.final_mean, alt_unit_km),
            inequalities,
        }
    }

    /// Names of the equalities and inequalities, in the order of [`Self::evaluation`].
    pub fn constraint_names(&self, slots: &[BurnSlot]) -> (Vec<String>, Vec<String>) {
        let eq = self.target.residual_names();
        let mut ineq = Vec::new();
        for s in slots {
            ineq.push(format!(
                "{}: post-burn mean perigee altitude >= band minimum {} km",
                s.name, self.band.min_alt_km
            ));
            ineq.push(format!(
                "{}: post-burn mean apogee altitude <= band maximum {} km",
                s.name, self.band.max_alt_km
            ));
        }
        ineq.push(match &self.reserve.chance {
            Some(c) => format!(
                "end-of-life reserve: P(usable fuel after the deorbit >= {} kg) >= {} \
                 (linear covariance: mean - {:.3} sd)",
                self.reserve.reserve_kg, c.probability, c.z
            ),
            None => format!(
                "end-of-life reserve: usable fuel after the deorbit >= {} kg",
                self.reserve.reserve_kg
            ),
        });
        (eq, ineq)
    }

    /// The exact linear constraints of the plan's variables: spacing and window (rows in
    /// hours; see the module docs).
    pub fn linear_constraints(&self, slots: &[BurnSlot]) -> Vec<LinearConstraint> {
        // d(epoch)/d(phi) = T; a duration unit moves ignition by -30 s and cut-off by +30 s.
        let half = 0.5 * DURATION_UNIT_S / TIME_UNIT_S;
        let mut out = Vec::new();
        for k in 0..slots.len().saturating_sub(1) {
            let (a, b) = (&slots[k], &slots[k + 1]);
            // cut-off_k + wait_k <= ignition_{k+1}
            out.push(LinearConstraint {
                name: format!(
                    "spacing: {} ignites >= {} s after {} cuts off",
                    b.name, a.wait_after_s, a.name
                ),
                coefficients: vec![
                    (2 * k, a.period_s / TIME_UNIT_S),
                    (2 * k + 1, half),
                    (2 * k + 2, -b.period_s / TIME_UNIT_S),
                    (2 * k + 3, half),
                ],
                upper: (seconds_between(a.reference_apsis, b.reference_apsis) - a.wait_after_s)
                    / TIME_UNIT_S,
            });
        }
        // ignition_k >= t and cut-off_k <= t, the rows of the windows below.
        let ignites_after = |k: usize, s: &BurnSlot, t: Epoch, what: &str| LinearConstraint {
            name: format!(
                "{what}: {} ignites at or after {}",
                s.name,
                crate::time::format_iso_utc(t)
            ),
            coefficients: vec![(2 * k, -s.period_s / TIME_UNIT_S), (2 * k + 1, half)],
            upper: seconds_between(t, s.reference_apsis) / TIME_UNIT_S,
        };
        let cuts_off_before = |k: usize, s: &BurnSlot, t: Epoch, what: &str| LinearConstraint {
            name: format!(
                "{what}: {} cuts off at or before {}",
                s.name,
                crate::time::format_iso_utc(t)
            ),
            coefficients: vec![(2 * k, s.period_s / TIME_UNIT_S), (2 * k + 1, half)],
            upper: seconds_between(s.reference_apsis, t) / TIME_UNIT_S,
        };
        // Operational windows: each burn inside its span.
        for (k, s) in slots.iter().enumerate() {
            if let Some(w) = s.window {
                out.push(ignites_after(k, s, w.start, "operational window"));
                out.push(cuts_off_before(k, s, w.end, "operational window"));
            }
        }
        // The campaign window.
        if let (Some(first), Some(last)) = (slots.first(), slots.last()) {
            out.push(ignites_after(0, first, self.window_start, "window"));
            out.push(cuts_off_before(
                slots.len() - 1,
                last,
                self.window_end,
                "window",
            ));
        }
        out
    }
}

/// Finite-difference step of an offset, orbits (about 1.1 s of epoch): large enough that
/// the integrator's adaptive-step noise (~1e-9 relative) stays far below the change it
/// measures, small enough that the truncation error of central differences (exact for the
/// quadratic dependence near an apsis) is negligible.
pub const FD_STEP_OFFSET_ORBITS: f64 = 2e-4;
/// Change of the opposite apsis altitude a finite-difference step of a duration makes, km
/// (40 m: far above the integrator's noise of ~1e-9 relative, i.e. millimetres, and small
/// against the curvature of the residuals in the duration, which is that of the rocket
/// equation over minutes of burn).
pub const FD_STEP_APSIS_KM: f64 = 0.04;

/// Finite-difference step of a duration, minutes: the burn time that moves the opposite
/// apsis by [`FD_STEP_APSIS_KM`]. A tangential delta-V `dv` moves it by about
/// `4 a dv / v` (Gauss, near circular), and `dv = (F / m) dt`, so
/// `dt = FD_STEP_APSIS_KM v / (4 a F/m)`; with the initial thrust and mass of the problem
/// (0.19 s on Fermi, 10 jets of 26.6 N x 0.928 on 4356 kg).
pub fn fd_step_duration_min(model: &CampaignModel) -> Result<f64> {
    let x = &model.initial;
    let perf = model.system.performance(x.mass_kg - model.dry_mass_kg)?;
    // N/kg to km/s^2: 1e-3.
    let accel_kms2 = 1e-3 * perf.thrust_n / x.mass_kg;
    let r = x.position_km.norm();
    let v = x.velocity_kms.norm();
    let a = 1.0 / (2.0 / r - v * v / MU_EARTH_KM3S2);
    if !(accel_kms2 > 0.0 && a > 0.0) {
        return Err(ApsisError::Numerical(format!(
            "finite-difference step: no thrust ({} N) or no bound orbit (a = {a} km)",
            perf.thrust_n
        )));
    }
    Ok(FD_STEP_APSIS_KM * v / (4.0 * a * accel_kms2) / DURATION_UNIT_S)
}

use crate::schema::optimizer::JacobianMethod;

/// A cached segment result.
type Cache = Mutex<HashMap<Vec<u64>, Arc<BurnRecord>>>;

/// The campaign as an [`ScpProblem`]: the variables of a [`Plan`] with fixed slots.
#[derive(Debug)]
pub struct CampaignProblem {
    /// The model.
    pub model: CampaignModel,
    /// The plan whose slots are fixed (its variables are the start point).
    pub plan: Plan,
    /// Largest trust radius of the engine: sets the offset scale so that one trust step
    /// is at most `max_offset_step_orbits`.
    pub trust_radius_max: f64,
    /// Largest offset step, orbits (default 1/8).
    pub max_offset_step_orbits: f64,
    /// Bound on the offsets, orbits (default 1/4).
    pub max_offset_orbits: f64,
    /// Finite-difference step of the durations, minutes ([`fd_step_duration_min`]).
    pub fd_step_duration_min: f64,
    /// How candidates are verified before the engine accepts them ([`super::verify`]);
    /// `None`: not verified.
    pub verification: Option<super::verify::VerifySettings>,
    /// How the loop's Jacobians are computed ([`super::jacobian`]).
    pub jacobian: JacobianMethod,
    cache: Cache,
    /// Segment propagations done (cache misses).
    pub segments_propagated: std::sync::atomic::AtomicUsize,
    /// Segment results reused.
    pub segments_reused: std::sync::atomic::AtomicUsize,
}

impl CampaignProblem {
    /// A problem over `plan`'s variables.
    pub fn new(
        model: CampaignModel,
        plan: Plan,
        trust_radius_max: f64,
        max_offset_step_orbits: f64,
    ) -> Self {
        // The problem's own thrust-to-mass; 0.2 s of burn if it cannot be computed (the
        // evaluation will then report why).
        let fd_step = fd_step_duration_min(&model).unwrap_or(0.2 / DURATION_UNIT_S);
        Self {
            model,
            plan,
            trust_radius_max,
            max_offset_step_orbits,
            max_offset_orbits: 0.25,
            fd_step_duration_min: fd_step,
            verification: None,
            jacobian: JacobianMethod::default(),
            cache: Mutex::new(HashMap::new()),
            segments_propagated: Default::default(),
            segments_reused: Default::default(),
        }
    }

    /// Simulates `p`, reusing cached segments.
    pub fn run(&self, p: &[f64]) -> Result<CampaignRun> {
        use std::sync::atomic::Ordering::Relaxed;
        let plan = self.plan.with_vector(p);
        let key_bits: Vec<u64> = p.iter().map(|v| v.to_bits()).collect();
        let mut burns: Vec<BurnRecord> = Vec::with_capacity(plan.len());
        for k in 0..plan.len() {
            let key = &key_bits[..2 * k + 2];
            let hit = self.cache.lock().ok().and_then(|c| c.get(key).cloned());
            let record = match hit {
                Some(r) => {
                    self.segments_reused.fetch_add(1, Relaxed);
                    (*r).clone()
                }
                None => {
                    let from = burns
                        .last()
                        .and_then(|b| b.end_state)
                        .unwrap_or(self.model.initial);
                    let r = self.model.segment(&plan, k, &from)?;
                    self.segments_propagated.fetch_add(1, Relaxed);
                    if let Ok(mut c) = self.cache.lock() {
                        if c.len() >= CACHE_CAPACITY {
                            c.clear();
                        }
                        c.insert(key.to_vec(), Arc::new(r.clone()));
                    }
                    r
                }
            };
            burns.push(record);
        }
        self.model.finish(&plan, burns)
    }
}

impl ScpProblem for CampaignProblem {
    fn n_vars(&self) -> usize {
        2 * self.plan.len()
    }
    fn n_equalities(&self) -> usize {
        if self.model.target.is_circular() {
            3
        } else {
            2
        }
    }
    fn n_inequalities(&self) -> usize {
        2 * self.plan.len() + 1
    }
    fn evaluate(&self, p: &[f64]) -> Result<Evaluation> {
        let run = self.run(p)?;
        Ok(self.model.evaluation(&run))
    }
    fn jacobian(&self, p: &[f64], _value: &Evaluation) -> Option<Result<crate::scp::Jacobian>> {
        match self.jacobian {
            JacobianMethod::FiniteDifferences => None,
            JacobianMethod::Variational => Some(self.run(p).and_then(|run| {
                super::jacobian::variational_jacobian(&self.model, &self.plan.with_vector(p), &run)
            })),
        }
    }
    fn verify(&self, p: &[f64], _value: &Evaluation) -> Option<Result<crate::scp::Verdict>> {
        let settings = self.verification.as_ref()?;
        Some(super::verify::verify_iterate(self, settings, p).map(|v| v.verdict()))
    }
    fn scales(&self) -> Vec<f64> {
        let offset_scale = self.max_offset_step_orbits / self.trust_radius_max;
        (0..self.plan.len())
            .flat_map(|_| [offset_scale, 1.0])
            .collect()
    }
    fn fd_steps(&self) -> Vec<f64> {
        (0..self.plan.len())
            .flat_map(|_| [FD_STEP_OFFSET_ORBITS, self.fd_step_duration_min])
            .collect()
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let lower = self
            .plan
            .slots
            .iter()
            .flat_map(|s| [-self.max_offset_orbits, s.min_duration_s / DURATION_UNIT_S])
            .collect();
        let upper = self
            .plan
            .slots
            .iter()
            .flat_map(|s| [self.max_offset_orbits, s.max_duration_s / DURATION_UNIT_S])
            .collect();
        (lower, upper)
    }
    fn linear_constraints(&self) -> Vec<LinearConstraint> {
        self.model.linear_constraints(&self.plan.slots)
    }
    fn variable_names(&self) -> Vec<String> {
        self.plan
            .slots
            .iter()
            .flat_map(|s| {
                [
                    format!(
                        "{} offset from the {} (orbits)",
                        s.name,
                        super::plan::burn_apsis(s.burn_type).name()
                    ),
                    format!("{} duration (min)", s.name),
                ]
            })
            .collect()
    }
    fn equality_names(&self) -> Vec<String> {
        self.model.constraint_names(&self.plan.slots).0
    }
    fn inequality_names(&self) -> Vec<String> {
        self.model.constraint_names(&self.plan.slots).1
    }
    fn cone_dimensions(&self) -> Vec<(usize, usize)> {
        match &self.model.reserve.chance {
            Some(c) => vec![(2 * self.plan.len(), c.n_sources(self.plan.len()))],
            None => Vec::new(),
        }
    }
    /// The reserve row's cone: `g = (reserve - mean + z ||c||) / F`, so the vector is
    /// `z c / F` and its Jacobian `z (dc/dp) / F` ([`super::robust`]).
    fn cone_terms(
        &self,
        p: &[f64],
        _value: &Evaluation,
    ) -> Option<Result<Vec<crate::scp::ConeTerm>>> {
        let chance = self.model.reserve.chance.as_ref()?;
        let f = chance.z / self.model.scaling.fuel_unit_kg;
        Some((|| {
            let run = self.run(p)?;
            let lc = chance.of_run(&run, &self.model.reserve)?;
            let jac = chance.jacobian(&run, &self.model.reserve)?;
            Ok(vec![crate::scp::ConeTerm {
                inequality: 2 * self.plan.len(),
                vector: lc.contributions_kg.iter().map(|c| f * c).collect(),
                jacobian: jac * f,
            }])
        })())
    }
}
