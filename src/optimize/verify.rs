//! Independent verification of a campaign plan (issues 10 and 24).
//!
//! The SCvx loop evaluates a plan as a chain of segments ([`super::problem`]): the
//! Störmer-Cowell coasts and DOP853 burns of the problem's `[integrator]`, a segment cache,
//! and each post-burn orbit measured on the coast after the cut-off. A plan is trusted
//! when something other than that chain flew it. This module re-flies it.
//!
//! ## The re-flight
//! From the problem's initial state, with every burn at the plan's epochs and durations
//! (an ignition that overlaps the previous cut-off by solver round-off starts at that
//! cut-off, as the plan's chain defines it), by a different integrator: DOP853 for coasts
//! and burns alike at [`REL_TOL`] / [`ABS_TOL`] with steps of at most [`MAX_STEP_S`]
//! (the loop: Störmer-Cowell coasts at 15 s, DOP853 burns at 1e-10 and 60 s), no segment
//! cache, sampled every [`SAMPLE_STEP_S`]. The propagator starts a new integration at every
//! ignition and cut-off whether it is given one span or several, so the re-flight is flown
//! burn to burn from its own states. Every orbit it reports is measured again, on coasts of
//! the same independent propagator ([`crate::orbit_measure::measure`]): one burn-free coast
//! from each cut-off (and, for plans, from the initial state), flown beside the re-flight
//! as soon as its state is known.
//!
//! **Its own error.** The step limit, not the tolerance, sets DOP853's accuracy in the 70x70
//! field (`docs/problem-file.md#integrator`: past 60 s its error estimate misjudges the
//! field's short wavelengths). Against DOP853 at 1e-13 / 15 s, the plan of the bundled problem
//! (5.3 h) flown at 1e-12 / 60 s ends 1.1 mm away (0.1 mm of semi-major axis), at 1e-12 /
//! 30 s 3.8 mm; the checkout-days plan (148 h, multi-day coasts) 3.8 cm and 25 cm, nearly
//! all of it along the track (less than 0.1 mm of semi-major axis). 60 s is both the
//! cheaper and the more accurate: half the steps, each at the same tolerance. The loop's
//! chain, against the same reference: 5.4 cm and 1.8 m, again along the track (26 mm and
//! 3.2 mm of semi-major axis). The re-flight's error is thus below a thousandth of the
//! tolerance below; what check 1 sees is the loop's.
//!
//! ## What is checked, and the tolerances (`tol` = the target tolerance, 10 m bundled)
//! 1. **The loop's chain flies the orbits the re-flight flies.** At every cut-off, the
//!    two-body osculating semi-major axis and eccentricity vector of the chain's state and
//!    of the re-flight's give `d = |a_c - a_r| + a |e_c - e_r|`, a bound on the difference
//!    of either apsis radius `a (1 -+ e)` that also counts a turn of the line of apsides;
//!    `d` must stay below `(1 - 0.4) tol`: the loop calls a point feasible at 0.4 `tol`
//!    ([`super::problem::FEASIBILITY_FRACTION_OF_TOLERANCE`]), so a chain that far from the
//!    re-flight still meets `tol` in the re-flight. *Why the orbits and not the states:*
//!    every promise of a plan (the target, the band, the reserve) is a property of the orbit,
//!    and none of the spacecraft's phase along it. Two integrators that differ by a
//!    semi-major axis `da` drift apart along the track by `3/2 n da t`, so after days of
//!    coast a harmless 3 mm of `da` is metres of position; the vis-viva differential of
//!    the state difference's magnitudes (`2 (a/r)^2 |dr| + 2 a^2 v |dv| / mu`, this check
//!    before issue 24's second round) treats that phase as a change of the orbit and failed
//!    the checkout-days plan at 9.6 m where the orbits agree to millimetres. A phase error
//!    that did matter would move a later burn on its orbit, and so the orbit after it,
//!    which this check and check 2 compare at every later cut-off. The state difference and
//!    its along-track part are reported (`max_state_difference_m`,
//!    `max_along_track_difference_m`), not gated.
//! 2. **The residuals.** The objective and every constraint row recomputed from the
//!    re-flight (its fuel, its measured post-burn and final orbits, the reserve from its
//!    final mass) agree with the chain's to the loop's feasibility tolerance
//!    `tol_feasibility` (scaled units): a smaller disagreement cannot change whether the
//!    point counts as feasible.
//! 3. **The band, continuously** (plans only). Along the whole re-flight, from the initial
//!    state to the epoch of the final orbit (after the final coast): the measured mean
//!    perigee and apogee at every sample of each burn-free coast (the measure's own
//!    [`orbit_measure::SAMPLES_PER_ORBIT`] per orbit: about every 160 s at 563 km), each measured over
//!    the two orbits that follow on the burn-free coast of the independent propagator from the
//!    cut-off before it (the orbit the spacecraft is on at that instant; the same state the
//!    re-flight reaches there, flown on without the next burn), at every cut-off and at the
//!    end; the least perigee and the greatest apogee, with their epochs, must lie in the band
//!    within `tol` (the band's altitudes are stated with the target's tolerance). The
//!    osculating extremes `a (1 -+ e) - R_e` over every sample and cut-off are reported
//!    beside them (the band is a mean-orbit constraint, so they do not gate).
//! 4. **The stated goals** (plans only). The re-flight's measured final orbit meets the
//!    target within `tol` on each apsis, and its reserve (the problem's deorbit model on the
//!    re-flight's final orbit and mass) within `tol_feasibility` fuel units.
//! 5. **Every burn re-designed by the single-burn corrector** ([`crate::targeter`], the tool a
//!    flight dynamics team would design it with on the day) from the re-flight's state
//!    before it, centred where the plan centres it, aimed at the problem's stated target
//!    carried back through the rest of the plan as re-flown: for the quantity `q` the burn
//!    controls (the altitude of the apsis it moves more in the re-flight, whatever its slot's type says; the mean semi-major axis near the circularisation kink
//!    and for the last burn to a circular target, as the campaign targeter poses it,
//!    [`crate::campaign::CIRCULARISATION_BAND_KM`]),
//!    `goal = q_after,k + (q_target - q_final)` from the re-flight's measured orbits: the
//!    value burn `k` must leave so that, with the later burns as planned, the final orbit
//!    lands on the target. The corrector starts from its own impulsive seed, not from the
//!    plan's duration, with a goal tolerance of `tol / 10`. Its duration must match the
//!    plan's within `tol_s = tol / (dq/dt)`, the time the burn takes to move `q` by `tol`,
//!    with the rate from Gauss's equations for a tangential thrust (never zero for a burn
//!    that fires): `da/dt = 2 a^2 v (F/m) / mu` for the semi-major axis, twice that for the
//!    opposite apsis. An iterate that misses the target by `m` fails it by `m / (dq/dt)`:
//!    this check is for plans that claim the target.
//!
//! ## Iterates and plans
//! [`verify_iterate`] (checks 1 and 2) gates every candidate the SCvx engine would accept
//! ([`crate::scp::ScpProblem::verify`]; the engine asks only after the candidate passed its
//! ratio test, so no rejected candidate is re-flown): an iterate is not yet feasible, so its
//! band rows, target miss and reserve are the penalty's business, and a re-design to the
//! stated goal would fail by the miss. It flies the campaign and the final coast, and one
//! measurement window after every cut-off and after the final coast. [`verify_plan`] (all
//! five) checks every plan returned: the optimum (before and after polish), the equal-orbit
//! plan and every trade point (and the robust plans); its measurement coasts run on to the
//! next ignition, and the re-designs run in parallel. CPU time on the bundled problem
//! (`/proc` user + system, the machine loaded): 0.15 s for the iterate gate and 0.73 s for
//! the plan check, against 0.32 and 1.77 s with 30 s steps, a state-difference check and a
//! fresh two-orbit coast for every grid point of the band; one loop evaluation (the chain,
//! Störmer-Cowell) 0.05 s.

use hifitime::{Duration, Epoch};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::model::CampaignModel;
use super::plan::Plan;
use super::problem::{CampaignRun, FEASIBILITY_FRACTION_OF_TOLERANCE};
use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
use crate::orbit_measure::Apsis;
use crate::orbit_measure::{self, MeanOrbit};
use crate::propagate::{Propagator, PropagatorSettings, ScheduledBurn};
use crate::schema::campaign::controlled_apsis;
use crate::schema::target::CorrectorSettings;
use crate::schema::target::ElementKind;
use crate::schema::target::Goal;
use crate::schema::target::GoalEpoch;
use crate::schema::target::GoalSpec;
use crate::schema::target::Placement;
use crate::scp::{Evaluation, Verdict};
use crate::targeter::TargetRequest;
use crate::{ApsisError, Result, SpacecraftState};

/// Relative tolerance of the re-flight's DOP853.
pub const REL_TOL: f64 = 1e-12;
/// Absolute tolerance of the re-flight's DOP853 (km, km/s).
pub const ABS_TOL: f64 = 1e-12;
/// Longest step of the re-flight, s.
pub const MAX_STEP_S: f64 = 60.0;
/// Spacing of the re-flight's samples (the band check), s.
pub const SAMPLE_STEP_S: f64 = 30.0;

/// What the verification needs besides the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerifySettings {
    /// The engine's feasibility tolerance, scaled units ([`super::problem::Scaling`]).
    pub tol_feasibility: f64,
    /// Corrector settings of the re-design (the campaign's `[campaign.targeter]`).
    pub corrector: CorrectorSettings,
}

/// The propagator of the re-flight: the loop's forces, DOP853 throughout (module docs).
pub fn independent_propagator(loop_propagator: &Propagator) -> Propagator {
    Propagator {
        dynamics: loop_propagator.dynamics.clone(),
        settings: PropagatorSettings {
            rel_tol: REL_TOL,
            abs_tol: ABS_TOL,
            max_step_s: MAX_STEP_S,
            stop_at_switches: true,
            coast_step_s: None,
        },
        thrust_sample_step_s: loop_propagator.thrust_sample_step_s,
    }
}

/// One burn re-designed by the single-burn corrector (module docs, check 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BurnCheck {
    /// Burn label.
    pub name: String,
    /// The goal given to the corrector (e.g. `perigee altitude (km) 526.1234`).
    pub goal: String,
    /// The plan's duration, s.
    pub duration_s: f64,
    /// The corrector's duration, s.
    pub redesigned_duration_s: f64,
    /// `redesigned - plan`, s.
    pub difference_s: f64,
    /// Largest accepted `|difference|`, s: the target tolerance over the burn's rate.
    pub tolerance_s: f64,
    /// The re-flight's measured change of the goal quantity across the burn, km (the
    /// rate's second path: `tolerance_s` is close to `tol duration / change`).
    pub measured_change_km: f64,
    /// Corrector status.
    pub status: String,
    /// Whether the check passed.
    pub passed: bool,
}

/// The verification of one plan or iterate (module docs). Every figure is the
/// re-flight's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verification {
    /// `plan` (checks 1-5) or `iterate` (checks 1-2).
    pub level: String,
    /// Largest position difference between the loop's chain and the re-flight at a
    /// cut-off, m.
    pub max_state_difference_m: f64,
    /// Largest velocity difference there, m/s.
    pub max_velocity_difference_m_s: f64,
    /// Largest along-track part of the position difference, m: the phase, which no goal
    /// depends on (module docs, check 1; reported, not gated).
    pub max_along_track_difference_m: f64,
    /// Largest difference of the orbits flown, `|da| + a |de|` of the osculating elements at a
    /// cut-off, km (check 1).
    pub orbit_difference_km: f64,
    /// Its tolerance, km: `(1 - 0.4)` of the target tolerance.
    pub orbit_tolerance_km: f64,
    /// Largest difference between a re-flown and a chained residual or objective
    /// (scaled units; check 2).
    pub largest_residual_difference: f64,
    /// Least measured mean perigee altitude along the trajectory, km (`None` for iterates).
    pub min_alt_km: Option<f64>,
    /// Its epoch, UTC.
    pub min_alt_utc: Option<String>,
    /// Greatest measured mean apogee altitude along the trajectory, km.
    pub max_alt_km: Option<f64>,
    /// Its epoch, UTC.
    pub max_alt_utc: Option<String>,
    /// Least osculating perigee altitude `a (1 - e) - R_e` over the samples, km.
    pub osculating_min_alt_km: f64,
    /// Its epoch, UTC.
    pub osculating_min_alt_utc: String,
    /// Greatest osculating apogee altitude over the samples, km.
    pub osculating_max_alt_km: f64,
    /// Its epoch, UTC.
    pub osculating_max_alt_utc: String,
    /// Fuel of the re-flight, kg.
    pub fuel_kg: f64,
    /// Its measured final mean perigee altitude, km.
    pub final_perigee_alt_km: f64,
    /// Its measured final mean apogee altitude, km.
    pub final_apogee_alt_km: f64,
    /// Largest miss of a final apsis altitude against the target, km.
    pub final_miss_km: f64,
    /// Usable fuel after the deorbit (the problem's deorbit model) less the reserve, kg.
    pub reserve_excess_kg: f64,
    /// `redesigned - plan` duration of every burn that fires, s (plans only).
    pub burn_duration_differences_s: Vec<f64>,
    /// The re-designs (plans only).
    pub burns: Vec<BurnCheck>,
    /// Whether every check passed.
    pub passed: bool,
    /// The first failed check, in words.
    pub failure: Option<String>,
}

impl Verification {
    /// As the engine's [`Verdict`].
    pub fn verdict(&self) -> Verdict {
        Verdict {
            passed: self.passed,
            failure: self.failure.clone(),
            record: serde_json::to_string(self).unwrap_or_default(),
        }
    }
}

/// One burn as re-flown.
struct Flown {
    /// State before the burn: the initial state or the previous cut-off.
    before: SpacecraftState,
    /// State at cut-off.
    end: SpacecraftState,
    duration_s: f64,
    /// Finite-burn delta-V, m/s.
    delta_v_m_s: f64,
    /// Its post-burn orbit, measured on the independent propagator.
    after: MeanOrbit,
}

/// The whole re-flight.
struct Reflight {
    burns: Vec<Flown>,
    /// Measured orbit of the initial state (plans only: the iterate checks do not read it).
    start: Option<MeanOrbit>,
    /// Measured final orbit (after the final coast).
    final_mean: MeanOrbit,
    /// State at the last cut-off.
    end: SpacecraftState,
    /// Samples from the initial state to the epoch of the final orbit (plans only).
    samples: Vec<SpacecraftState>,
    /// The measured orbit along the trajectory (plans only, module docs, check 3): at every
    /// sample of every burn-free coast, the start, every cut-off and the final orbit.
    band: Vec<(MeanOrbit, Epoch)>,
}

/// How much of the re-flight a check needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Level {
    /// Checks 1 and 2: the cut-off states and the orbits measured after them.
    Iterate,
    /// All five: also the samples and the measured orbit along every coast.
    Plan,
}

/// The measured orbit of `from` and, for `until` after its epoch, at every sample of the
/// burn-free coast from `from` before `until` (module docs, check 3): one coast of the
/// independent propagator, sampled at the measure's own step
/// ([`orbit_measure::SAMPLES_PER_ORBIT`]) and flown one window past `until`, each sample
/// converted to its point value once. At `from` this is [`orbit_measure::measure`]: the
/// same coast, the same samples.
fn measurement_coast(
    prop: &Propagator,
    from: &SpacecraftState,
    until: Epoch,
) -> Result<Vec<(MeanOrbit, Epoch)>> {
    let w_s = orbit_measure::window_s(from)?;
    let step_s = w_s / (orbit_measure::WINDOW_ORBITS * orbit_measure::SAMPLES_PER_ORBIT as f64);
    let gap_s = (until - from.epoch).to_seconds().max(0.0);
    // A point's own window (its osculating period) may exceed the first one by the J2
    // swing of the period, a few parts in a thousand: one per cent of margin.
    let margin_s = if gap_s > 0.0 { 0.01 * w_s } else { 0.0 };
    let run = prop.propagate(
        from,
        from.epoch + Duration::from_seconds(gap_s + w_s + margin_s),
        &[],
        Some(step_s),
    )?;
    let t0 = from.epoch.to_time_scale(hifitime::TimeScale::TAI);
    let points = run
        .samples
        .iter()
        .map(|x| {
            Ok((
                (x.epoch.to_time_scale(hifitime::TimeScale::TAI) - t0).to_seconds(),
                MeanOrbit::point(x)?,
            ))
        })
        .collect::<Result<Vec<_>>>()?;
    let first = orbit_measure::measure_points(&points, w_s)?;
    let mut out = vec![(first, from.epoch)];
    for (j, x) in run.samples.iter().enumerate().skip(1) {
        if x.epoch >= until {
            break;
        }
        let w = orbit_measure::window_s(x)?;
        out.push((orbit_measure::measure_points(&points[j..], w)?, x.epoch));
    }
    Ok(out)
}

/// Re-flies `plan` (module docs). The flight from burn to burn is sequential; each
/// measurement coast starts as soon as its state is flown, beside the flight.
fn reflight(model: &CampaignModel, plan: &Plan, level: Level) -> Result<Reflight> {
    let prop = independent_propagator(&model.propagator);
    let sampled = level == Level::Plan;
    let step = sampled.then_some(SAMPLE_STEP_S);
    let n = plan.len();
    // Slots 0..n: after burn k; n: the final orbit; n + 1: the start.
    let coasts: Vec<std::sync::Mutex<Option<Result<Vec<(MeanOrbit, Epoch)>>>>> =
        (0..n + 2).map(|_| std::sync::Mutex::new(None)).collect();
    let flight = rayon::scope(|scope| -> Result<_> {
        let measure = |slot: usize, from: SpacecraftState, until: Epoch| {
            let (prop, cell) = (&prop, &coasts[slot]);
            scope.spawn(move |_| {
                let r = measurement_coast(prop, &from, until);
                if let Ok(mut c) = cell.lock() {
                    *c = Some(r);
                }
            });
        };
        if sampled {
            measure(n + 1, model.initial, plan.ignition(0));
        }
        let mut state = model.initial;
        let mut samples = Vec::new();
        let mut flown = Vec::with_capacity(n);
        for k in 0..n {
            let (run, duration_s) = fly_burn(model, &prop, plan, k, &state, step)?;
            samples.extend(run.samples);
            let delta_v_m_s = run.burns.first().map_or(0.0, |b| b.delta_v_m_s);
            let end = run.final_state;
            let until = if !sampled {
                end.epoch
            } else if k + 1 < n {
                plan.ignition(k + 1).max(end.epoch)
            } else {
                end.epoch + Duration::from_seconds(model.final_coast_s)
            };
            measure(k, end, until);
            flown.push((state, end, duration_s, delta_v_m_s));
            state = end;
        }
        // The final orbit: the final coast, then its window.
        let at = prop.propagate(
            &state,
            state.epoch + Duration::from_seconds(model.final_coast_s),
            &[],
            step,
        )?;
        samples.extend(at.samples);
        measure(n, at.final_state, at.final_state.epoch);
        Ok((flown, state, samples))
    });
    let (flown, end, samples) = flight?;
    let measured = coasts
        .into_iter()
        .map(|c| {
            c.into_inner()
                .ok()
                .flatten()
                .unwrap_or_else(|| Ok(Vec::new()))
        })
        .collect::<Result<Vec<_>>>()?;
    assemble_reflight(measured, flown, (end, samples), sampled)
}

/// Burn `k` of `plan` flown from `state` (ignition no earlier than the state's epoch) to
/// its cut-off on `prop`, sampled every `step` s if given: the run, and the duration
/// flown, s (the cut-off minus the ignition as epochs; no burn if it is not positive).
fn fly_burn(
    model: &CampaignModel,
    prop: &Propagator,
    plan: &Plan,
    k: usize,
    state: &SpacecraftState,
    step: Option<f64>,
) -> Result<(crate::propagate::Propagation, f64)> {
    let ignition = plan.ignition(k).max(state.epoch);
    let cutoff = ignition + Duration::from_seconds(plan.durations_s[k]);
    let duration_s = (cutoff - ignition).to_seconds();
    let burns: Vec<ScheduledBurn> = if duration_s > 0.0 {
        vec![ScheduledBurn {
            start: ignition,
            duration_s,
            source: model.source(&plan.slots[k]),
        }]
    } else {
        Vec::new()
    };
    Ok((prop.propagate(state, cutoff, &burns, step)?, duration_s))
}

/// The re-flight from its flown burns `(before, end, duration, dV)`, the last cut-off
/// state and the samples, and the measurement coasts `measured` (slots 0..n after each
/// burn, n the final orbit, n + 1 the start): each orbit the first measurement of its
/// coast, and with `sampled` the band of every measurement.
fn assemble_reflight(
    mut measured: Vec<Vec<(MeanOrbit, Epoch)>>,
    flown: Vec<(SpacecraftState, SpacecraftState, f64, f64)>,
    (end, samples): (SpacecraftState, Vec<SpacecraftState>),
    sampled: bool,
) -> Result<Reflight> {
    let n = flown.len();
    let first = |m: &[(MeanOrbit, Epoch)]| {
        m.first()
            .map(|p| p.0)
            .ok_or_else(|| ApsisError::Numerical("verification: an orbit was not measured".into()))
    };
    let start = if sampled {
        Some(first(&measured[n + 1])?)
    } else {
        None
    };
    let final_mean = first(&measured[n])?;
    let mut burns = Vec::with_capacity(n);
    for (k, (before, end, duration_s, delta_v_m_s)) in flown.into_iter().enumerate() {
        burns.push(Flown {
            before,
            end,
            duration_s,
            delta_v_m_s,
            after: first(&measured[k])?,
        });
    }
    let band = if sampled {
        measured.drain(..).flatten().collect()
    } else {
        Vec::new()
    };
    Ok(Reflight {
        burns,
        start,
        final_mean,
        end,
        samples,
        band,
    })
}

/// Two-body osculating semi-major axis, km, and eccentricity vector of a state.
fn osculating_orbit(s: &SpacecraftState) -> (f64, Vector3<f64>) {
    let (r, v) = (s.position_km, s.velocity_kms);
    let rn = r.norm();
    let a = 1.0 / (2.0 / rn - v.norm_squared() / MU_EARTH_KM3S2);
    let e = ((v.norm_squared() - MU_EARTH_KM3S2 / rn) * r - r.dot(&v) * v) / MU_EARTH_KM3S2;
    (a, e)
}

/// How far apart the orbits of two states are (module docs, check 1), km:
/// `|a_1 - a_2| + a |e_1 - e_2|` of their osculating elements, a bound on the difference of
/// either apsis radius `a (1 -+ e)` that also counts a turn of the line of apsides. A
/// state moved along its own orbit (a phase difference) keeps `a` and `e`.
fn orbit_difference_km(x: &SpacecraftState, y: &SpacecraftState) -> f64 {
    let (a1, e1) = osculating_orbit(x);
    let (a2, e2) = osculating_orbit(y);
    (a1 - a2).abs() + 0.5 * (a1 + a2) * (e1 - e2).norm()
}

/// The component of `y - x` along the track of `x` (`h x r` direction), km.
fn along_track_km(x: &SpacecraftState, y: &SpacecraftState) -> f64 {
    let r = x.position_km;
    let h = r.cross(&x.velocity_kms);
    let t = h.cross(&r).normalize();
    (y.position_km - x.position_km).dot(&t)
}

/// Osculating perigee and apogee altitudes `a (1 -+ e) - R_e` of a state, km.
fn osculating_apsides_km(s: &SpacecraftState) -> (f64, f64) {
    let (a, e) = osculating_orbit(s);
    let e = e.norm();
    (a * (1.0 - e) - R_EARTH_KM, a * (1.0 + e) - R_EARTH_KM)
}

/// The re-flight as the loop's [`CampaignRun`], from the chain's records with every figure
/// replaced by the re-flight's.
fn as_run(model: &CampaignModel, chained: &CampaignRun, f: &Reflight) -> Result<CampaignRun> {
    let mut run = chained.clone();
    for (b, r) in run.burns.iter_mut().zip(&f.burns) {
        // The chain's rows read every burn's orbit, the last one's too, measured from its
        // cut-off (`CampaignModel::finish`; the target row reads the final orbit after the
        // final coast, `run.final_mean` below): the re-flight's are read the same way.
        let a = r.after.apsides();
        b.perigee_alt_km = a.perigee_alt_km;
        b.apogee_alt_km = a.apogee_alt_km;
        b.end_state = Some(r.end);
    }
    run.final_mean = f.final_mean;
    run.final_orbit = f.final_mean.apsides();
    run.final_mass_kg = f.end.mass_kg;
    run.total_fuel_kg = model.initial.mass_kg - f.end.mass_kg;
    let usable = f.end.mass_kg - model.dry_mass_kg - model.reserve.unusable_fuel_kg;
    run.usable_fuel_after_kg = usable;
    run.deorbit_fuel_kg = model
        .reserve
        .deorbit
        .deorbit_fuel_kg(&model.deorbit_orbit(&f.final_mean), f.end.mass_kg)?;
    run.fuel_after_deorbit_kg = usable - run.deorbit_fuel_kg;
    Ok(run)
}

/// Largest absolute difference between two evaluations (objective and every residual).
fn largest_difference(a: &Evaluation, b: &Evaluation) -> f64 {
    let pairs = a
        .equalities
        .iter()
        .zip(&b.equalities)
        .chain(a.inequalities.iter().zip(&b.inequalities));
    pairs.fold((a.objective - b.objective).abs(), |m, (x, y)| {
        m.max((x - y).abs())
    })
}

/// An altitude, km, and its epoch.
type Extreme = (f64, Epoch);

/// The band along the trajectory (module docs, check 3): the least measured perigee and
/// the greatest measured apogee of the re-flight's measured points, with their epochs.
fn band_extremes(model: &CampaignModel, f: &Reflight) -> (Extreme, Extreme) {
    let first = (f64::INFINITY, model.initial.epoch);
    let (mut lo, mut hi) = (first, (f64::NEG_INFINITY, model.initial.epoch));
    for (o, t) in &f.band {
        let a = o.apsides();
        if a.perigee_alt_km < lo.0 {
            lo = (a.perigee_alt_km, *t);
        }
        if a.apogee_alt_km > hi.0 {
            hi = (a.apogee_alt_km, *t);
        }
    }
    (lo, hi)
}

/// Burn `k`'s goal: the stated target carried back through the re-flight (module docs,
/// check 5), the factor on `da/dt` of its rate (1 for the semi-major axis, 2 for an
/// apsis altitude) and the re-flight's change of the goal quantity across the burn, km.
fn stated_goal(
    model: &CampaignModel,
    plan: &Plan,
    f: &Reflight,
    k: usize,
) -> Result<(Goal, f64, f64)> {
    let t = &model.target;
    let b = &f.burns[k];
    let before_orbit = if k == 0 {
        f.start.ok_or_else(|| {
            ApsisError::Numerical("verification: the start orbit was not measured".into())
        })?
    } else {
        f.burns[k - 1].after
    };
    let before = before_orbit.apsides();
    let after = b.after.apsides();
    let fin = f.final_mean.apsides();
    // The apsis the burn controls is the one it moves: a tangential burn at one apsis
    // moves the other twice as fast as the semi-major axis and its own hardly at all. The
    // burn type says which apsis the plan's slot was centred on when it was set up; after
    // days of coast the line of apsides may have turned under it (the checkout-days plan
    // fires its `AR` burn 4 at the apogee of the orbit it meets, raising the perigee).
    let moved_perigee = (after.perigee_alt_km - before.perigee_alt_km).abs();
    let moved_apogee = (after.apogee_alt_km - before.apogee_alt_km).abs();
    let apsis = if b.duration_s > 0.0 && moved_perigee != moved_apogee {
        if moved_perigee > moved_apogee {
            Apsis::Perigee
        } else {
            Apsis::Apogee
        }
    } else {
        controlled_apsis(plan.slots[k].burn_type)
    };
    let (q_before, q_after, h_burn, q_final, q_target) = match apsis {
        Apsis::Perigee => (
            before.perigee_alt_km,
            after.perigee_alt_km,
            before.apogee_alt_km,
            fin.perigee_alt_km,
            t.perigee_alt_km,
        ),
        Apsis::Apogee => (
            before.apogee_alt_km,
            after.apogee_alt_km,
            before.perigee_alt_km,
            fin.apogee_alt_km,
            t.apogee_alt_km,
        ),
    };
    let last = k + 1 == f.burns.len();
    let near_kink = (q_after - h_burn).abs() < crate::campaign::CIRCULARISATION_BAND_KM;
    if near_kink || (last && t.is_circular()) {
        let goal = b.after.sma_km + (t.sma_km() - f.final_mean.sma_km);
        Ok((Goal::SmaKm(goal), 1.0, b.after.sma_km - before_orbit.sma_km))
    } else {
        let goal = q_after + (q_target - q_final);
        let g = match apsis {
            Apsis::Perigee => Goal::PerigeeAltKm(goal),
            Apsis::Apogee => Goal::ApogeeAltKm(goal),
        };
        Ok((g, 2.0, q_after - q_before))
    }
}

/// The duration tolerance of a re-designed burn `b` (module docs, check 5), s: the time
/// the burn takes to move its goal quantity by `tol_km`, with Gauss's tangential rate
/// `da/dt = 2 a^2 v (F/m) / mu` at the mean thrust acceleration of the burn, `factor`
/// times that for the quantity ([`stated_goal`]).
fn duration_tolerance_s(b: &Flown, factor: f64, tol_km: f64) -> f64 {
    // Gauss: da/dt = 2 a^2 v (F/m) / mu at the mean thrust acceleration of the burn.
    let s = &b.before;
    let r = s.position_km.norm();
    let v = s.velocity_kms.norm();
    let a = 1.0 / (2.0 / r - v * v / MU_EARTH_KM3S2);
    let accel_kms2 = 1e-3 * b.delta_v_m_s / b.duration_s;
    let rate_km_s = factor * 2.0 * a * a * v * accel_kms2 / MU_EARTH_KM3S2;
    tol_km / rate_km_s
}

/// Re-designs burn `k` (module docs, check 5).
fn redesign(
    model: &CampaignModel,
    settings: &VerifySettings,
    plan: &Plan,
    f: &Reflight,
    k: usize,
) -> Result<BurnCheck> {
    let b = &f.burns[k];
    let tol_km = model.target.tolerance_km;
    let (goal, factor, measured_change_km) = stated_goal(model, plan, f, k)?;
    let tolerance_s = duration_tolerance_s(b, factor, tol_km);
    let request = TargetRequest {
        initial: b.before,
        placement: Placement::CentredOn(plan.centre(k)),
        direction: plan.slots[k].burn_type.direction(),
        goals: vec![GoalSpec {
            goal,
            tolerance: 0.1 * tol_km,
        }],
        elements: ElementKind::Measured,
        goal_epoch: GoalEpoch::BurnEnd,
        vary_start: false,
        settings: settings.corrector,
    };
    // The corrector's own design from its impulsive seed, knowing nothing of the plan's
    // duration.
    let r = crate::targeter::design_burn(
        &model.propagator,
        model.system.clone(),
        model.dry_mass_kg,
        &request,
    )?;
    let difference_s = r.duration_s - b.duration_s;
    let converged = r.converged();
    Ok(BurnCheck {
        name: plan.slots[k].name.clone(),
        goal: format!("{} {:.4}", goal.label(), goal.target()),
        duration_s: b.duration_s,
        redesigned_duration_s: r.duration_s,
        difference_s,
        tolerance_s,
        measured_change_km,
        status: if converged {
            "converged".into()
        } else {
            r.message()
        },
        passed: converged && difference_s.abs() <= tolerance_s,
    })
}

/// The largest differences at a cut-off between the loop's chain and the re-flight `f`:
/// position (km), velocity (km/s), along-track (km) and orbit (`|da| + a |de|`, km).
fn cutoff_differences(chained: &CampaignRun, f: &Reflight) -> Result<(f64, f64, f64, f64)> {
    let (mut dr_km, mut dv_kms, mut dt_km, mut da_km) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    for (c, r) in chained.burns.iter().zip(&f.burns) {
        let c = c.end_state.ok_or_else(|| {
            ApsisError::Numerical("verification: a chained burn has no end state".into())
        })?;
        dr_km = dr_km.max((c.position_km - r.end.position_km).norm());
        dv_kms = dv_kms.max((c.velocity_kms - r.end.velocity_kms).norm());
        dt_km = dt_km.max(along_track_km(&r.end, &c).abs());
        da_km = da_km.max(orbit_difference_km(&c, &r.end));
    }
    Ok((dr_km, dv_kms, dt_km, da_km))
}

/// The lowest osculating perigee and highest osculating apogee altitudes (km) of the
/// re-flight (its samples, its cut-offs and the initial state), with their epochs (the
/// first where equal).
fn osculating_extremes(model: &CampaignModel, f: &Reflight) -> ((f64, Epoch), (f64, Epoch)) {
    f.samples
        .iter()
        .chain(f.burns.iter().map(|b| &b.end))
        .chain(std::iter::once(&model.initial))
        .fold(
            (
                (f64::INFINITY, model.initial.epoch),
                (f64::NEG_INFINITY, model.initial.epoch),
            ),
            |(lo, hi), x| {
                let (p, a) = osculating_apsides_km(x);
                (
                    if p < lo.0 { (p, x.epoch) } else { lo },
                    if a > hi.0 { (a, x.epoch) } else { hi },
                )
            },
        )
}

/// Checks 1 and 2 (module docs) of the re-flight `f` against the loop's chain.
fn against_chain(
    model: &CampaignModel,
    settings: &VerifySettings,
    chained: &CampaignRun,
    f: &Reflight,
) -> Result<(Verification, CampaignRun)> {
    let (dr_km, dv_kms, dt_km, da_km) = cutoff_differences(chained, f)?;
    let reflown = as_run(model, chained, f)?;
    let diff = largest_difference(&model.evaluation(chained), &model.evaluation(&reflown));
    let t = &model.target;
    let fin = reflown.final_orbit;
    let final_miss_km = (fin.perigee_alt_km - t.perigee_alt_km)
        .abs()
        .max((fin.apogee_alt_km - t.apogee_alt_km).abs());
    let orbit_tolerance_km = (1.0 - FEASIBILITY_FRACTION_OF_TOLERANCE) * t.tolerance_km;
    let (olo, ohi) = osculating_extremes(model, f);
    let mut failure = None;
    if da_km > orbit_tolerance_km {
        failure = Some(format!(
            "the loop's chain and the independent re-flight fly orbits {:.4} km apart at a \
             cut-off (|da| + a |de|; states {:.3} m / {:.3e} m/s apart), more than the {:.4} \
             km tolerance",
            da_km,
            1e3 * dr_km,
            1e3 * dv_kms,
            orbit_tolerance_km
        ));
    } else if diff > settings.tol_feasibility {
        failure = Some(format!(
            "the re-flight's residuals differ from the chain's by {diff:.3e} (scaled units), \
             more than the feasibility tolerance {:.1e}",
            settings.tol_feasibility
        ));
    }
    let v = Verification {
        level: "iterate".into(),
        max_state_difference_m: 1e3 * dr_km,
        max_velocity_difference_m_s: 1e3 * dv_kms,
        max_along_track_difference_m: 1e3 * dt_km,
        orbit_difference_km: da_km,
        orbit_tolerance_km,
        largest_residual_difference: diff,
        min_alt_km: None,
        min_alt_utc: None,
        max_alt_km: None,
        max_alt_utc: None,
        osculating_min_alt_km: olo.0,
        osculating_min_alt_utc: crate::time::format_iso_utc(olo.1),
        osculating_max_alt_km: ohi.0,
        osculating_max_alt_utc: crate::time::format_iso_utc(ohi.1),
        fuel_kg: reflown.total_fuel_kg,
        final_perigee_alt_km: fin.perigee_alt_km,
        final_apogee_alt_km: fin.apogee_alt_km,
        final_miss_km,
        reserve_excess_kg: reflown.fuel_after_deorbit_kg - model.reserve.reserve_kg,
        burn_duration_differences_s: Vec::new(),
        burns: Vec::new(),
        passed: failure.is_none(),
        failure,
    };
    Ok((v, reflown))
}

/// The gate on a candidate iterate `p` of `problem`: checks 1 and 2 (module docs).
///
/// `plan` is the candidate's plan and `chain` the loop's simulation of it (the engine's
/// [`super::program::CampaignProblem::run`], with its segment cache); the re-flight runs
/// beside it.
pub fn verify_iterate(
    model: &CampaignModel,
    settings: &VerifySettings,
    plan: &Plan,
    chain: impl FnOnce() -> Result<CampaignRun> + Send,
) -> Result<Verification> {
    let (chained, f) = rayon::join(chain, || reflight(model, plan, Level::Iterate));
    Ok(against_chain(model, settings, &chained?, &f?)?.0)
}

/// The whole verification of a plan that claims the stated goals: checks 1 to 5 (module
/// docs), the loop's chain simulated without the cache.
pub fn verify_plan(
    model: &CampaignModel,
    settings: &VerifySettings,
    plan: &Plan,
) -> Result<Verification> {
    let (chained, f) = rayon::join(
        || model.simulate(plan),
        || reflight(model, plan, Level::Plan),
    );
    verified_against(model, settings, plan, &chained?, f?)
}

/// [`verify_plan`] of `plan` against a run someone reported for it (`chained`, e.g. read
/// back from a product file, or a run with a fault injected): check 1 then compares that
/// run's cut-off orbits with the re-flight of `plan`.
pub fn verify_plan_against(
    model: &CampaignModel,
    settings: &VerifySettings,
    plan: &Plan,
    chained: &CampaignRun,
) -> Result<Verification> {
    verified_against(
        model,
        settings,
        plan,
        chained,
        reflight(model, plan, Level::Plan)?,
    )
}

/// The first failed plan check after checks 1 and 2 (module docs, checks 3 to 5): the
/// band extremes `(lo, hi)` within the band widened by the target tolerance, the final
/// orbit on the target within it, the reserve within `tol_feasibility` fuel units, then
/// every re-designed burn.
fn plan_failure(
    model: &CampaignModel,
    settings: &VerifySettings,
    v: &Verification,
    (lo, hi): (Extreme, Extreme),
    burns: &[BurnCheck],
) -> Option<String> {
    let tol = model.target.tolerance_km;
    let band_ = &model.band;
    let reserve_tol_kg = settings.tol_feasibility * model.scaling.fuel_unit_kg;
    if lo.0 < band_.min_alt_km - tol {
        Some(format!(
            "the measured perigee along the re-flight falls to {:.3} km at {}, below the \
             band's {:.3} km",
            lo.0,
            crate::time::format_iso_utc(lo.1),
            band_.min_alt_km
        ))
    } else if hi.0 > band_.max_alt_km + tol {
        Some(format!(
            "the measured apogee along the re-flight reaches {:.3} km at {}, above the \
             band's {:.3} km",
            hi.0,
            crate::time::format_iso_utc(hi.1),
            band_.max_alt_km
        ))
    } else if v.final_miss_km > tol {
        Some(format!(
            "the re-flight ends at {:.4} x {:.4} km, {:.4} km from the target \
             (tolerance {tol} km)",
            v.final_perigee_alt_km, v.final_apogee_alt_km, v.final_miss_km
        ))
    } else if v.reserve_excess_kg < -reserve_tol_kg {
        Some(format!(
            "the re-flight keeps {:.4} kg less than the reserve after the deorbit",
            -v.reserve_excess_kg
        ))
    } else {
        burns.iter().find(|b| !b.passed).map(|b| {
            format!(
                "{}: the single-burn corrector aimed at {} needs {:.4} s, the plan fires \
                 {:.4} s (difference {:+.4} s, tolerance {:.4} s; corrector {})",
                b.name,
                b.goal,
                b.redesigned_duration_s,
                b.duration_s,
                b.difference_s,
                b.tolerance_s,
                b.status
            )
        })
    }
}

fn verified_against(
    model: &CampaignModel,
    settings: &VerifySettings,
    plan: &Plan,
    chained: &CampaignRun,
    f: Reflight,
) -> Result<Verification> {
    let (mut v, _) = against_chain(model, settings, chained, &f)?;
    v.level = "plan".into();
    let firing: Vec<usize> = (0..plan.len())
        .filter(|&k| f.burns[k].duration_s > 0.0)
        .collect();
    let (lo, hi) = band_extremes(model, &f);
    let burns = firing
        .par_iter()
        .map(|&k| redesign(model, settings, plan, &f, k))
        .collect::<Result<Vec<_>>>()?;
    v.min_alt_km = Some(lo.0);
    v.min_alt_utc = Some(crate::time::format_iso_utc(lo.1));
    v.max_alt_km = Some(hi.0);
    v.max_alt_utc = Some(crate::time::format_iso_utc(hi.1));
    v.burn_duration_differences_s = burns.iter().map(|b| b.difference_s).collect();
    if v.failure.is_none() {
        v.failure = plan_failure(model, settings, &v, (lo, hi), &burns);
    }
    v.burns = burns;
    v.passed = v.failure.is_none();
    Ok(v)
}

#[cfg(test)]
mod tests {
    //! Closed forms and hand computations for the helpers (the two-body orbit of a state
    //! built from its elements, Vallado 2013 eq. 2-84 / algorithm 10), and the checks on
    //! the bundled problem's model and plan (`results/fermi-2022-optimized/plan.json`, an
    //! input: a plan to check, not an expected output).
    use super::*;
    use crate::optimize::plan::BurnSlot;
    use crate::propulsion::burn::BurnType;
    use nalgebra::Rotation3;
    use std::sync::OnceLock;

    fn t0() -> Epoch {
        Epoch::from_gregorian_utc_hms(2022, 8, 7, 5, 0, 0)
    }

    /// A rotation that mixes every axis, so no component of the formulas is spared.
    fn tilt() -> Rotation3<f64> {
        Rotation3::from_euler_angles(0.3, 0.5, 1.1)
    }

    /// The state at true anomaly `nu` (rad) of the two-body orbit `(a, e)` whose perigee
    /// lies `argp` (rad) from the tilted frame's first axis (perifocal position
    /// `p / (1 + e cos nu) (cos u, sin u)`, velocity `sqrt(mu / p) (-sin u - e sin w,
    /// cos u + e cos w)`, `u = w + nu`), and the eccentricity vector `e (cos w, sin w, 0)`.
    fn kepler(a: f64, e: f64, argp: f64, nu: f64, epoch: Epoch) -> (SpacecraftState, Vector3<f64>) {
        let p = a * (1.0 - e * e);
        let r = p / (1.0 + e * nu.cos());
        let u = argp + nu;
        let k = (MU_EARTH_KM3S2 / p).sqrt();
        let q = tilt();
        let s = SpacecraftState {
            epoch,
            position_km: q * Vector3::new(r * u.cos(), r * u.sin(), 0.0),
            velocity_kms: q * Vector3::new(
                -k * (u.sin() + e * argp.sin()),
                k * (u.cos() + e * argp.cos()),
                0.0,
            ),
            mass_kg: 4000.0,
        };
        (s, q * Vector3::new(e * argp.cos(), e * argp.sin(), 0.0))
    }

    #[test]
    fn osculating_elements_are_those_the_state_was_built_from() {
        for (a, e, w, nu) in [
            (7000.0, 0.02, 0.4, 1.0),
            (6900.0, 0.001, 2.0, 2.5),
            (8000.0, 0.3, -1.0, 4.0),
        ] {
            let (s, e_vec) = kepler(a, e, w, nu, t0());
            let (a_got, e_got) = osculating_orbit(&s);
            // Rounding of the elements-to-state conversion: 1e-9 km seen at most.
            assert!((a_got - a).abs() < 1e-8, "{a_got} against {a}");
            assert!((e_got - e_vec).norm() < 1e-12, "{e_got} against {e_vec}");
            let (hp, ha) = osculating_apsides_km(&s);
            assert!((hp - (a * (1.0 - e) - R_EARTH_KM)).abs() < 1e-8, "{hp}");
            assert!((ha - (a * (1.0 + e) - R_EARTH_KM)).abs() < 1e-8, "{ha}");
        }
    }

    /// `|a_1 - a_2| + (a_1 + a_2) / 2 |e_1 - e_2|` by hand, and blind to the phase.
    #[test]
    fn orbit_difference_counts_the_orbit_and_not_the_phase() {
        let (x, _) = kepler(7000.0, 0.02, 0.0, 1.0, t0());
        let (y, _) = kepler(7000.5, 0.021, 0.01, 2.0, t0());
        let de = (Vector3::new(0.021 * 0.01_f64.cos(), 0.021 * 0.01_f64.sin(), 0.0)
            - Vector3::new(0.02, 0.0, 0.0))
        .norm();
        let expected = 0.5 + 0.5 * (7000.0 + 7000.5) * de;
        let got = orbit_difference_km(&x, &y);
        assert!((got - expected).abs() < 1e-8, "{got} against {expected}");
        assert!((orbit_difference_km(&y, &x) - expected).abs() < 1e-8);
        // The same orbit a third of a turn on: no difference but rounding (1e-11 km seen).
        let (z, _) = kepler(7000.0, 0.02, 0.0, 3.0, t0());
        assert!(
            orbit_difference_km(&x, &z) < 1e-9,
            "{}",
            orbit_difference_km(&x, &z)
        );
    }

    #[test]
    fn along_track_is_the_component_along_the_motion() {
        let (x, _) = kepler(7000.0, 0.0, 0.0, 0.7, t0());
        let q = tilt();
        // Perifocal radial, along-track (motion) and normal unit vectors at u = 0.7.
        let radial = q * Vector3::new(0.7_f64.cos(), 0.7_f64.sin(), 0.0);
        let along = q * Vector3::new(-0.7_f64.sin(), 0.7_f64.cos(), 0.0);
        let normal = q * Vector3::new(0.0, 0.0, 1.0);
        let mut y = x;
        y.position_km += 0.3 * along + 0.7 * radial - 0.2 * normal;
        let got = along_track_km(&x, &y);
        assert!((got - 0.3).abs() < 1e-9, "{got}");
        y.position_km = x.position_km - 2.5 * along;
        assert!((along_track_km(&x, &y) + 2.5).abs() < 1e-9);
    }

    fn evaluation(objective: f64, eq: &[f64], ineq: &[f64]) -> Evaluation {
        Evaluation {
            objective,
            equalities: eq.to_vec(),
            inequalities: ineq.to_vec(),
        }
    }

    /// Each of the objective, an equality and an inequality in turn the largest.
    #[test]
    fn largest_difference_is_the_largest_of_every_row() {
        let a = evaluation(2.0, &[0.5, -0.2], &[0.1, 0.3, -4.0]);
        let cases = [
            (evaluation(2.7, &[0.4, -0.2], &[0.1, 0.3, -4.1]), 0.7),
            (evaluation(2.1, &[0.5, 0.4], &[0.1, 0.3, -4.0]), 0.6),
            (evaluation(2.0, &[0.5, -0.2], &[0.1, 0.3, -3.5]), 0.5),
            (evaluation(2.0, &[0.5, -0.2], &[-0.2, 0.3, -4.0]), 0.3),
        ];
        for (b, expected) in cases {
            let got = largest_difference(&a, &b);
            assert!((got - expected).abs() < 1e-12, "{got} against {expected}");
            assert!((largest_difference(&b, &a) - expected).abs() < 1e-12);
        }
        assert_eq!(largest_difference(&a, &a), 0.0);
    }

    /// The bundled problem's set-up, its plan and the loop's chain of it, built once (set-up
    /// and one chain: about 0.1 s).
    struct Bundled {
        setup: crate::optimize::Setup,
        plan: Plan,
        run: CampaignRun,
    }

    fn bundled() -> &'static Bundled {
        static B: OnceLock<Bundled> = OnceLock::new();
        B.get_or_init(|| {
            let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
            let problem = crate::schema::problem::Problem::from_file(
                &root.join("problems/fermi-2022-optimized.toml"),
            )
            .unwrap();
            let setup = crate::optimize::setup(&problem).unwrap();
            let text = std::fs::read_to_string(root.join("results/fermi-2022-optimized/plan.json"))
                .unwrap();
            let plan: Plan = serde_json::from_str(&text).unwrap();
            let run = setup.model.simulate(&plan).unwrap();
            Bundled { setup, plan, run }
        })
    }

    /// A mean orbit of apsis altitudes `hp` x `ha` km, its perigee along the first axis.
    fn mean(hp: f64, ha: f64) -> MeanOrbit {
        let a = R_EARTH_KM + 0.5 * (hp + ha);
        MeanOrbit {
            sma_km: a,
            ex: 0.5 * (ha - hp) / a,
            ey: 0.0,
        }
    }

    fn at(s: f64) -> Epoch {
        t0() + Duration::from_seconds(s)
    }

    /// A re-flight of the given burns `(after, duration)` with every state the model's
    /// initial one.
    fn reflight_of(model: &CampaignModel, burns: &[(MeanOrbit, f64)], fin: MeanOrbit) -> Reflight {
        Reflight {
            burns: burns
                .iter()
                .map(|&(after, duration_s)| Flown {
                    before: model.initial,
                    end: model.initial,
                    duration_s,
                    delta_v_m_s: 1.0,
                    after,
                })
                .collect(),
            start: Some(mean(500.0, 520.0)),
            final_mean: fin,
            end: model.initial,
            samples: Vec::new(),
            band: Vec::new(),
        }
    }

    /// The least perigee and greatest apogee of the measured points, the first where equal.
    #[test]
    fn band_extremes_are_the_first_least_perigee_and_greatest_apogee() {
        let model = &bundled().setup.model;
        let mut f = reflight_of(model, &[], mean(560.0, 566.0));
        f.band = vec![
            (mean(510.0, 530.0), at(10.0)),
            (mean(505.0, 540.0), at(20.0)),
            (mean(507.0, 545.0), at(30.0)),
            (mean(505.0, 540.0), at(40.0)),
            (mean(507.0, 545.0), at(50.0)),
        ];
        let (lo, hi) = band_extremes(model, &f);
        assert!((lo.0 - 505.0).abs() < 1e-9 && lo.1 == at(20.0), "{lo:?}");
        assert!((hi.0 - 545.0).abs() < 1e-9 && hi.1 == at(30.0), "{hi:?}");
    }

    /// Over the samples, the cut-offs and the initial state, the first where equal.
    #[test]
    fn osculating_extremes_cover_samples_cutoffs_and_the_start() {
        let model = &bundled().setup.model;
        let (h0p, h0a) = osculating_apsides_km(&model.initial);
        let orbit = |hp: f64, ha: f64, nu: f64, s: f64| {
            let a = R_EARTH_KM + 0.5 * (hp + ha);
            kepler(a, 0.5 * (ha - hp) / a, 0.3, nu, at(s)).0
        };
        let low = orbit(h0p - 12.0, h0a, 1.0, 60.0);
        let mut low_again = low;
        low_again.epoch = at(120.0);
        let high = orbit(h0p + 1.0, h0a + 30.0, 2.0, 200.0);
        let mut high_again = high;
        high_again.epoch = at(300.0);
        let mut f = reflight_of(
            model,
            &[(mean(0.0, 0.0), 1.0), (mean(0.0, 0.0), 1.0)],
            mean(0.0, 0.0),
        );
        f.samples = vec![orbit(h0p + 2.0, h0a - 2.0, 0.5, 30.0), low, low_again];
        f.burns[0].end = high;
        f.burns[1].end = high_again;
        let (lo, hi) = osculating_extremes(model, &f);
        assert!(
            (lo.0 - (h0p - 12.0)).abs() < 1e-8 && lo.1 == at(60.0),
            "{lo:?}"
        );
        assert!(
            (hi.0 - (h0a + 30.0)).abs() < 1e-8 && hi.1 == at(200.0),
            "{hi:?}"
        );
        // Nothing below or above the initial state: its apsides, at its epoch.
        f.samples.clear();
        f.burns[0].end = orbit(h0p + 1.0, h0a - 1.0, 2.0, 200.0);
        f.burns[1].end = f.burns[0].end;
        let (lo, hi) = osculating_extremes(model, &f);
        assert!(lo == (h0p, model.initial.epoch) && hi == (h0a, model.initial.epoch));
    }

    fn plan_of(types: &[BurnType]) -> Plan {
        let slot = |k: usize, burn_type| BurnSlot {
            name: format!("burn {}", k + 1),
            burn_type,
            calibration: false,
            revolution: k as u32,
            reference_apsis: at(5700.0 * k as f64),
            period_s: 5700.0,
            min_duration_s: 0.0,
            max_duration_s: 600.0,
            goal_alt_km: None,
            wait_after_s: 0.0,
            window: None,
        };
        Plan {
            slots: types.iter().enumerate().map(|(k, &t)| slot(k, t)).collect(),
            offsets_orbits: vec![0.0; types.len()],
            durations_s: vec![100.0; types.len()],
        }
    }

    fn assert_goal(got: (Goal, f64, f64), goal: Goal, factor: f64, change_km: f64) {
        let (g, f, c) = got;
        assert_eq!(
            std::mem::discriminant(&g),
            std::mem::discriminant(&goal),
            "{g:?}"
        );
        assert!(
            (g.target() - goal.target()).abs() < 1e-9,
            "{g:?} against {goal:?}"
        );
        assert_eq!(f, factor);
        assert!((c - change_km).abs() < 1e-9, "{c} against {change_km}");
    }

    /// Check 5's goal, by hand: `q_after + (q_target - q_final)` of the apsis the burn
    /// moves (the slot's when it does not fire or moves both alike), the semi-major axis
    /// `a_after + (a_target - a_final)` near the circularisation kink (2 km) and for the last
    /// burn to a circular target.
    #[test]
    fn the_stated_goal_is_the_target_carried_back_through_the_reflight() {
        use BurnType::{ApoapsisRaise as Ar, PeriapsisRaise as Pr};
        let circular = &bundled().setup.model;
        let mut elliptical = circular.clone();
        elliptical.target = super::super::problem::TargetOrbit {
            perigee_alt_km: 540.0,
            apogee_alt_km: 563.0,
            tolerance_km: 0.01,
        };
        let fin = mean(539.9, 562.7);
        let start = mean(500.0, 520.0);
        // Burn 1 raises the apogee (its slot says perigee): 540 + (563 - 562.7).
        let f = reflight_of(
            &elliptical,
            &[(mean(500.5, 540.0), 100.0), (mean(530.0, 541.0), 100.0)],
            fin,
        );
        let plan = plan_of(&[Pr, Pr]);
        assert_goal(
            stated_goal(&elliptical, &plan, &f, 0).unwrap(),
            Goal::ApogeeAltKm(540.3),
            2.0,
            20.0,
        );
        // Burn 2, the last, raises the perigee 10 km short of the apogee: 530 + (540 - 539.9).
        let plan_ar = plan_of(&[Ar, Ar]);
        assert_goal(
            stated_goal(&elliptical, &plan_ar, &f, 1).unwrap(),
            Goal::PerigeeAltKm(530.1),
            2.0,
            29.5,
        );
        // To the circular target the last burn aims at the semi-major axis; burn 1 does not.
        let a_goal = f.burns[1].after.sma_km + (circular.target.sma_km() - fin.sma_km);
        let da = f.burns[1].after.sma_km - f.burns[0].after.sma_km;
        assert_goal(
            stated_goal(circular, &plan, &f, 1).unwrap(),
            Goal::SmaKm(a_goal),
            1.0,
            da,
        );
        assert_goal(
            stated_goal(circular, &plan, &f, 0).unwrap(),
            Goal::ApogeeAltKm(540.0 + 563.0 - 562.7),
            2.0,
            20.0,
        );
        // Within 2 km of the apogee it burns at (540 km): the semi-major axis.
        let f = reflight_of(
            &elliptical,
            &[(mean(500.5, 540.0), 100.0), (mean(538.5, 541.0), 100.0)],
            fin,
        );
        let a_goal = f.burns[1].after.sma_km + (elliptical.target.sma_km() - fin.sma_km);
        let da = f.burns[1].after.sma_km - f.burns[0].after.sma_km;
        assert_goal(
            stated_goal(&elliptical, &plan, &f, 1).unwrap(),
            Goal::SmaKm(a_goal),
            1.0,
            da,
        );
        // A burn that does not fire, or moves neither apsis, is its slot's.
        let f = reflight_of(
            &elliptical,
            &[(mean(505.0, 521.0), 0.0), (start, 100.0), (fin, 100.0)],
            fin,
        );
        assert_goal(
            stated_goal(&elliptical, &plan_ar, &f, 0).unwrap(),
            Goal::ApogeeAltKm(521.3),
            2.0,
            1.0,
        );
        let f = reflight_of(&elliptical, &[(start, 100.0), (fin, 100.0)], fin);
        assert_goal(
            stated_goal(&elliptical, &plan, &f, 0).unwrap(),
            Goal::PerigeeAltKm(500.1),
            2.0,
            0.0,
        );
        // Exactly 2 km from the apsis it burns at is outside the kink: circular orbits 2 km
        // apart, whose altitudes `a - R_e` and their difference are exact (Sterbenz).
        let round = |a: f64| MeanOrbit {
            sma_km: a,
            ex: 0.0,
            ey: 0.0,
        };
        let f = reflight_of(
            &elliptical,
            &[(round(6878.5), 100.0), (round(6880.5), 100.0), (fin, 100.0)],
            fin,
        );
        let (q_after, h_burn) = (6880.5 - R_EARTH_KM, 6878.5 - R_EARTH_KM);
        assert_eq!(q_after - h_burn, crate::campaign::CIRCULARISATION_BAND_KM);
        assert_goal(
            stated_goal(&elliptical, &plan, &f, 1).unwrap(),
            Goal::PerigeeAltKm(q_after + 0.1),
            2.0,
            2.0,
        );
        // Without the measured start orbit there is no goal for burn 1.
        let mut f = f;
        f.start = None;
        assert!(stated_goal(&elliptical, &plan, &f, 0).is_err());
    }

    /// Position, velocity, along-track and orbit differences, each the largest over the
    /// cut-offs: a 0.3 km higher circular orbit at one, the same orbit 1e-4 rad on at the other.
    #[test]
    fn cutoff_differences_are_the_largest_of_each_kind() {
        let b = bundled();
        let mut chained = b.run.clone();
        chained.burns.truncate(2);
        let mut f = reflight_of(&b.setup.model, &[(mean(0.0, 0.0), 1.0); 2], mean(0.0, 0.0));
        f.burns[0].end = kepler(7000.0, 0.0, 0.0, 0.2, t0()).0;
        chained.burns[0].end_state = Some(kepler(7000.3, 0.0, 0.0, 0.2, t0()).0);
        f.burns[1].end = kepler(7000.0, 0.0, 0.0, 1.0, t0()).0;
        chained.burns[1].end_state = Some(kepler(7000.0, 0.0, 0.0, 1.0 + 1e-4, t0()).0);
        let (dr, dv, dt, da) = cutoff_differences(&chained, &f).unwrap();
        let v = (MU_EARTH_KM3S2 / 7000.0).sqrt();
        let chord = 2.0 * 5e-5_f64.sin();
        assert!((dr - 7000.0 * chord).abs() < 1e-9, "{dr}");
        assert!((dv - v * chord).abs() < 1e-12, "{dv}");
        assert!((dt - 7000.0 * 1e-4_f64.sin()).abs() < 1e-9, "{dt}");
        assert!((da - 0.3).abs() < 1e-9, "{da}");
        chained.burns[1].end_state = None;
        assert!(cutoff_differences(&chained, &f).is_err());
    }

    /// The re-flight that flies the chain's own states and orbits: the chain's run again,
    /// and a check that passes with nothing between them.
    fn mirror(b: &Bundled) -> Reflight {
        let r = &b.run;
        let burns = r
            .burns
            .iter()
            .map(|c| (mean(c.perigee_alt_km, c.apogee_alt_km), c.duration_s))
            .collect::<Vec<_>>();
        let mut f = reflight_of(&b.setup.model, &burns, r.final_mean);
        for (x, c) in f.burns.iter_mut().zip(&r.burns) {
            x.end = c.end_state.unwrap();
        }
        f.end = r.burns.last().unwrap().end_state.unwrap();
        f
    }

    #[test]
    fn the_reflown_run_carries_the_reflights_figures() {
        let b = bundled();
        let model = &b.setup.model;
        let mut f = mirror(b);
        f.end.mass_kg -= 0.25;
        let run = as_run(model, &b.run, &f).unwrap();
        for (x, c) in run.burns.iter().zip(&b.run.burns) {
            assert!((x.perigee_alt_km - c.perigee_alt_km).abs() < 1e-9);
            assert!((x.apogee_alt_km - c.apogee_alt_km).abs() < 1e-9);
        }
        // A quarter kilogram more fuel: every mass figure moves by it, the deorbit by the
        // model's own rule at the new mass.
        assert!((run.total_fuel_kg - (b.run.total_fuel_kg + 0.25)).abs() < 1e-9);
        assert!((run.final_mass_kg - (b.run.final_mass_kg - 0.25)).abs() < 1e-9);
        assert!((run.usable_fuel_after_kg - (b.run.usable_fuel_after_kg - 0.25)).abs() < 1e-9);
        let deorbit = model
            .reserve
            .deorbit
            .deorbit_fuel_kg(&model.deorbit_orbit(&b.run.final_mean), f.end.mass_kg)
            .unwrap();
        assert!((run.deorbit_fuel_kg - deorbit).abs() < 1e-12);
        assert!((run.fuel_after_deorbit_kg - (run.usable_fuel_after_kg - deorbit)).abs() < 1e-12);
        // The bundled problem has no unusable residual; with 2.5 kg of it, the usable fuel
        // is the mass less the dry mass and the residual.
        let mut residual = model.clone();
        residual.reserve.unusable_fuel_kg = 2.5;
        let run = as_run(&residual, &b.run, &f).unwrap();
        let usable_kg = f.end.mass_kg - model.dry_mass_kg - 2.5;
        assert!(
            (run.usable_fuel_after_kg - usable_kg).abs() < 1e-9,
            "{}",
            run.usable_fuel_after_kg
        );
    }

    /// Checks 1 and 2 on the mirror, then with an orbit 10 m off at a cut-off (the gate
    /// allows `(1 - 0.4) tol` = 6 m) and with a final semi-major axis 5 m off (the
    /// feasibility tolerance is `0.4 tol` = 4 m of it).
    #[test]
    fn the_chain_check_gates_at_the_derived_tolerances() {
        let b = bundled();
        let model = &b.setup.model;
        let settings = crate::optimize::run::verify_settings(&b.setup);
        let tol = model.target.tolerance_km;
        let (v, _) = against_chain(model, &settings, &b.run, &mirror(b)).unwrap();
        assert!(v.passed && v.failure.is_none(), "{v:?}");
        assert_eq!(v.level, "iterate");
        assert_eq!(v.orbit_tolerance_km, 0.6 * tol);
        assert_eq!(
            (v.orbit_difference_km, v.max_state_difference_m),
            (0.0, 0.0)
        );
        assert!(v.largest_residual_difference < 1e-9, "{v:?}");
        let fin = b.run.final_orbit;
        let t = &model.target;
        let miss = (fin.perigee_alt_km - t.perigee_alt_km)
            .abs()
            .max((fin.apogee_alt_km - t.apogee_alt_km).abs());
        assert!((v.final_miss_km - miss).abs() < 1e-12, "{v:?}");
        assert!((v.fuel_kg - b.run.total_fuel_kg).abs() < 1e-12);
        let excess = b.run.fuel_after_deorbit_kg - model.reserve.reserve_kg;
        assert!((v.reserve_excess_kg - excess).abs() < 1e-9, "{v:?}");
        let verdict = v.verdict();
        assert!(verdict.passed && verdict.failure.is_none());
        let back: Verification = serde_json::from_str(&verdict.record).unwrap();
        assert_eq!(back, v);

        // Cut-off 3's state faster along its velocity by dv: the semi-major axis grows by
        // da = 2 a^2 v dv / mu and the eccentricity vector by about 2 dv / v, so
        // `|da| + a |de|` lies between da and 3 da (2.0 da seen): 7.3 m at 2 mm/s fails the
        // 6 m gate, 3.6 m at 1 mm/s passes it.
        for (dv_kms, passes) in [(2e-6, false), (1e-6, true)] {
            let mut f = mirror(b);
            let s = &mut f.burns[2].end;
            s.velocity_kms += dv_kms * s.velocity_kms.normalize();
            let s = f.burns[2].end;
            let (v1, _) = against_chain(model, &settings, &b.run, &f).unwrap();
            let r = s.position_km.norm();
            let a = 1.0 / (2.0 / r - s.velocity_kms.norm_squared() / MU_EARTH_KM3S2);
            let da = 2.0 * a * a * s.velocity_kms.norm() * dv_kms / MU_EARTH_KM3S2;
            let d = v1.orbit_difference_km;
            assert!(d > da && d < 3.0 * da, "{d} km against da = {da} km");
            assert!(
                (v1.max_velocity_difference_m_s - 1e3 * dv_kms).abs() < 1e-9,
                "{v1:?}"
            );
            assert_eq!((v1.passed, v1.verdict().passed), (passes, passes), "{v1:?}");
            if !passes {
                let why = v1.failure.clone().unwrap();
                assert!(why.contains("fly orbits"), "{why}");
                assert_eq!(v1.verdict().failure, Some(why));
            }
        }

        // The final semi-major axis: its residual row moves by da / alt_unit.
        let unit = model.scaling.alt_unit_km;
        for (da_km, passes) in [(0.005, false), (0.003, true)] {
            let mut f = mirror(b);
            f.final_mean.sma_km += da_km;
            let (v, _) = against_chain(model, &settings, &b.run, &f).unwrap();
            let d = v.largest_residual_difference;
            assert!(
                (d / (da_km / unit) - 1.0).abs() < 0.02,
                "{d} against {}",
                da_km / unit
            );
            assert_eq!(v.passed, passes, "{v:?}");
            assert_eq!(d > settings.tol_feasibility, !passes);
            if !passes {
                assert!(v.failure.unwrap().contains("residuals differ"));
            }
        }
    }

    /// Gauss's tangential rate on a circular orbit is `2 a^2 v F/m / mu = (2 / n) F/m`:
    /// the tolerance is `tol n / (2 factor F/m)`.
    #[test]
    fn the_duration_tolerance_is_the_time_to_move_the_goal_by_the_tolerance() {
        let a = 6935.0_f64;
        let (before, _) = kepler(a, 0.0, 0.0, 0.9, t0());
        let b = Flown {
            before,
            end: before,
            duration_s: 200.0,
            delta_v_m_s: 5.0,
            after: mean(0.0, 0.0),
        };
        let n = (MU_EARTH_KM3S2 / a.powi(3)).sqrt();
        let accel_kms2 = 5e-3 / 200.0;
        for factor in [1.0, 2.0] {
            let expected = 0.01 * n / (2.0 * factor * accel_kms2);
            let got = duration_tolerance_s(&b, factor, 0.01);
            assert!(
                (got / expected - 1.0).abs() < 1e-10,
                "{got} against {expected}"
            );
        }
    }

    /// Checks 3 to 5 on their thresholds: each met exactly passes, each missed by 1e-9
    /// fails with its own message, in the order of the module docs.
    #[test]
    fn the_plan_checks_fail_on_their_thresholds() {
        let b = bundled();
        let model = &b.setup.model;
        let settings = crate::optimize::run::verify_settings(&b.setup);
        let (v, _) = against_chain(model, &settings, &b.run, &mirror(b)).unwrap();
        let tol = model.target.tolerance_km;
        let (min_km, max_km) = (model.band.min_alt_km, model.band.max_alt_km);
        assert_eq!((min_km, max_km), (450.0, 575.0));
        let reserve_tol_kg = settings.tol_feasibility * model.scaling.fuel_unit_kg;
        let passed = BurnCheck {
            name: "burn 2".into(),
            goal: "SMA (km) 6941.1".into(),
            duration_s: 100.0,
            redesigned_duration_s: 100.0,
            difference_s: 0.0,
            tolerance_s: 0.1,
            measured_change_km: 1.0,
            status: "converged".into(),
            passed: true,
        };
        let failed = BurnCheck {
            name: "burn 3".into(),
            passed: false,
            ..passed.clone()
        };
        let band = ((500.0, at(0.0)), (563.0, at(10.0)));
        let check = |v: &Verification, lo: f64, hi: f64, burns: &[BurnCheck]| {
            plan_failure(
                model,
                &settings,
                v,
                ((lo, band.0 .1), (hi, band.1 .1)),
                burns,
            )
        };
        let ok = [passed.clone(), passed.clone()];
        assert_eq!(check(&v, 500.0, 563.0, &ok), None);
        assert_eq!(check(&v, min_km - tol, max_km + tol, &ok), None);
        let why = check(&v, min_km - tol - 1e-9, 563.0, &ok).unwrap();
        assert!(
            why.contains("measured perigee along the re-flight falls"),
            "{why}"
        );
        let why = check(&v, 500.0, max_km + tol + 1e-9, &ok).unwrap();
        assert!(
            why.contains("measured apogee along the re-flight reaches"),
            "{why}"
        );
        let mut w = v.clone();
        w.final_miss_km = tol;
        w.reserve_excess_kg = -reserve_tol_kg;
        assert_eq!(check(&w, 500.0, 563.0, &ok), None);
        w.final_miss_km = tol + 1e-9;
        let why = check(&w, 500.0, 563.0, &ok).unwrap();
        assert!(why.contains("from the target"), "{why}");
        // The band is checked before the target.
        let why = check(&w, min_km - 1.0, 563.0, &ok).unwrap();
        assert!(why.contains("measured perigee"), "{why}");
        w.final_miss_km = tol;
        w.reserve_excess_kg = -reserve_tol_kg - 1e-9;
        let why = check(&w, 500.0, 563.0, &ok).unwrap();
        assert!(why.contains("less than the reserve"), "{why}");
        let why = check(&v, 500.0, 563.0, &[passed.clone(), failed.clone()]).unwrap();
        assert!(
            why.starts_with("burn 3: the single-burn corrector"),
            "{why}"
        );
    }

    /// The bundled plan re-flown on the bundled model (not calibrated, so its reserve is
    /// the model's surrogate's, not the loop's), against the problem's statements: the
    /// start orbit 506 x 526 km (the least measured perigee, 105 m lower as measured, before
    /// burn 1) and the 563 km target (the greatest apogee); every burn re-designed within
    /// 2 ms of the plan (0.8 ms seen); the iterate gate on the same plan.
    #[test]
    fn the_bundled_plan_passes_every_check_and_the_iterate_gate() {
        let b = bundled();
        let model = &b.setup.model;
        let settings = crate::optimize::run::verify_settings(&b.setup);
        let v = verify_plan(model, &settings, &b.plan).unwrap();
        assert!(v.passed, "{:?}", v.failure);
        assert_eq!(v.level, "plan");
        // Check 1: the integrator budget (docs/problem-file.md#integrator) gives centimetres
        // over the five-hour campaign; 2.2 mm seen on this build's plan (5.7 cm on the
        // earlier one), most of it along the track.
        assert!(v.max_state_difference_m < 0.5, "{v:?}");
        assert!(
            v.max_along_track_difference_m > 0.8 * v.max_state_difference_m,
            "{v:?}"
        );
        assert!(v.orbit_difference_km < 3e-4, "{v:?}");
        // Check 3 against the problem's start orbit and target.
        let lo = v.min_alt_km.unwrap();
        let hi = v.max_alt_km.unwrap();
        assert!((lo - 506.0).abs() < 0.3, "least perigee {lo} km");
        // Before burn 1 fires.
        let least_at: Epoch = format!("{} UTC", v.min_alt_utc.as_deref().unwrap())
            .parse()
            .unwrap();
        assert!(least_at < b.plan.ignition(0), "{v:?}");
        assert!((hi - 563.0).abs() < 0.01, "greatest apogee {hi} km");
        assert!(
            v.max_alt_utc.as_deref().unwrap() > "2022-08-07T05:08:57",
            "{v:?}"
        );
        // The osculating apsides swing about the mean ones by the J2 short-period terms,
        // about 7 km at 500 km (3 J2 Re^2 / (2 a) with the sin^2 i factor, Kozai 1959).
        assert!(v.osculating_min_alt_km < lo && lo - v.osculating_min_alt_km < 15.0);
        assert!(v.osculating_max_alt_km > hi && v.osculating_max_alt_km - hi < 15.0);
        // Check 4: on the target within its 10 m (0.1 m seen).
        assert!(v.final_miss_km < 0.001, "{v:?}");
        // Check 5: one re-design per burn, each within 2 ms, and each tolerance within the
        // second path's (the target tolerance over the re-flight's measured change of the
        // goal quantity per second of burn): 0.6 to 1.02 of it (Gauss's rate is an
        // impulse's at the apsis, the burns sit 0.12-0.15 orbit off it).
        assert_eq!(v.burns.len(), b.plan.len());
        let differences: Vec<f64> = v.burns.iter().map(|c| c.difference_s).collect();
        assert_eq!(v.burn_duration_differences_s, differences);
        for (c, d) in v.burns.iter().zip(&b.plan.durations_s) {
            assert!(c.passed && c.difference_s.abs() < 2e-3, "{c:?}");
            assert!(
                c.status == "converged" && (c.duration_s - d).abs() < 1e-6,
                "{c:?}"
            );
            let tol_s = 0.01 * c.duration_s / c.measured_change_km.abs();
            assert!(
                (0.6..=1.02).contains(&(c.tolerance_s / tol_s)),
                "{c:?} against {tol_s} s"
            );
        }
        // The iterate gate: checks 1 and 2 alone, the same figures.
        let it = verify_iterate(model, &settings, &b.plan, || model.simulate(&b.plan)).unwrap();
        assert!(
            it.passed && it.level == "iterate" && it.burns.is_empty(),
            "{it:?}"
        );
        assert!(it.min_alt_km.is_none() && it.max_alt_km.is_none());
        assert!(
            (it.max_state_difference_m - v.max_state_difference_m).abs() < 1e-6,
            "{it:?}"
        );
        assert!((it.final_miss_km - v.final_miss_km).abs() < 1e-9, "{it:?}");
        // A run reported for the plan with burn 4 fired 20 s late: check 1 rejects it.
        let mut late = b.plan.clone();
        late.offsets_orbits[3] += 20.0 / late.slots[3].period_s;
        let wrong = model.simulate(&late).unwrap();
        let w = verify_plan_against(model, &settings, &b.plan, &wrong).unwrap();
        assert!(!w.passed && w.failure.unwrap().contains("fly orbits"));
    }

    /// A burn that does not fire is not re-designed, and the plan without it misses the
    /// target (burn 5 adds 0.7 km).
    #[test]
    fn a_burn_that_does_not_fire_is_not_redesigned() {
        let b = bundled();
        let model = &b.setup.model;
        let settings = crate::optimize::run::verify_settings(&b.setup);
        let mut plan = b.plan.clone();
        let last = plan.len() - 1;
        plan.durations_s[last] = 0.0;
        let v = verify_plan(model, &settings, &plan).unwrap();
        assert_eq!(v.burns.len(), plan.len() - 1, "{v:?}");
        assert!(!v.passed && v.final_miss_km > 0.1, "{v:?}");
        assert!(v.failure.unwrap().contains("from the target"));
    }
}
