//! The campaign model: everything fixed about a campaign except the plan's variables
//! ([`CampaignModel`]), and its simulation of a plan as the chain of segments of
//! [`super::problem`] (module docs: the evaluation, the residual table and the linear rows).

use std::sync::Arc;

use hifitime::{Duration, Epoch};

use super::plan::{seconds_between, BurnSlot, Plan, DURATION_UNIT_S};
use super::problem::{Band, BurnRecord, CampaignRun, Scaling, TargetOrbit};
use super::robust::ReserveSpec;
use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
use crate::orbit_measure::{MeanApsides, MeanOrbit};
use crate::propagate::{Propagator, PropulsiveBurn, ScheduledBurn};
use crate::propulsion::thruster::PropulsionSystem;
use crate::scp::{Evaluation, LinearConstraint};
use crate::{ApsisError, Result, SpacecraftState};

/// Time unit of the linear constraint rows, s.
const TIME_UNIT_S: f64 = 3600.0;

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
    pub(super) fn segment(
        &self,
        plan: &Plan,
        k: usize,
        from: &SpacecraftState,
    ) -> Result<BurnRecord> {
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
                b.delta_v_m_s,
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
            delta_v_m_s: dv,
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

    /// The orbit the reserve row costs the deorbit on, from the final measured orbit:
    /// for a circular target its semi-major axis alone (perigee = apogee = `a - R_e`),
    /// else its apsides.
    ///
    /// Why: the deorbit fires at the apogee, so its fuel depends on the two apsides
    /// separately (on Fermi `dD/dh_p - dD/dh_a = 0.52 kg/km` at 563 km), and the apsides
    /// `a (1 -+ |e|)` have a cone-shaped kink at `e = 0`: the margin is
    /// `smooth(p) + 0.52 kg/km x a |e(p)|`. A circular target's equality rows put every
    /// iterate within millimetres of `e = 0`, on the kink. Central differences there
    /// average its two sides (the `|e|` term drops out), but a one-sided difference (a
    /// variable next to its bound, e.g. a checkout burn near its least duration) picks
    /// up one side and promises a reserve gain of `0.52 kg/km x a |de|` that a step
    /// keeping `e = 0` never collects: measured on `problems/fermi-2022-robust.toml`
    /// (burn 2 at 10.12 s over its 10 s bound, the chance-constrained reserve active),
    /// the reserve column of burn 2's duration 0.452 against the 0.731 of a central
    /// difference, and every plain step's ratio `rho` -0.44 at any radius down to 1/64
    /// of 1e-3 (`tests/robust.rs`). At `e = 0` the two agree; elsewhere the
    /// circularised orbit costs at most `0.52 kg/km x a |e|` more (the apogee of an
    /// eccentric orbit is the cheaper burn point), 3 g at the loop's feasibility
    /// tolerance on `a e` (4 m per component): conservative. The surrogate's bias is
    /// still calibrated on the actual apsides ([`super::run`]): the surrogate and the
    /// full end-of-life model both fire at the apogee, so their difference (the
    /// finite-burn loss) is smooth, and at `e = 0` the row is the full model's. An
    /// elliptical target keeps `e` far from 0, where the apsides are smooth.
    pub fn deorbit_orbit(&self, final_mean: &MeanOrbit) -> MeanApsides {
        if self.deorbit_on_sma_alone() {
            let h = final_mean.sma_km - R_EARTH_KM;
            MeanApsides {
                perigee_alt_km: h,
                apogee_alt_km: h,
            }
        } else {
            final_mean.apsides()
        }
    }

    /// Whether [`Self::deorbit_orbit`] takes the semi-major axis alone (a circular
    /// target), so that its derivatives do too (`optimize::jacobian`'s reserve row).
    pub fn deorbit_on_sma_alone(&self) -> bool {
        self.target.is_circular()
    }

    /// Assembles a run from its burn records.
    pub(super) fn finish(&self, plan: &Plan, mut burns: Vec<BurnRecord>) -> Result<CampaignRun> {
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
            .deorbit_fuel_kg(&self.deorbit_orbit(&final_mean), end.mass_kg)?;
        let campaign_length_s = if plan.is_empty() {
            0.0
        } else {
            seconds_between(burns[0].ignition, burns[burns.len() - 1].cutoff)
        };
        Ok(CampaignRun {
            total_delta_v_m_s: burns.iter().map(|b| b.delta_v_m_s).sum(),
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
