//! Orbit-raise campaigns: an ordered list of burns, each designed in turn by the
//! single-burn targeter as the blow-down tank empties, proven by one continuous
//! full-model propagation, checked against the science band and the end-of-life
//! reserve (paper, Sections 2.3-2.6 and Table 2).
//!
//! ## Execution
//! For burn `k` with type `T_k` (paper Section 2.3):
//!
//! 1. The earliest ignition is the latest of its `not_before`, the previous cut-off
//!    plus that burn's checkout period (`wait_after_s`, else the checkout interval),
//!    and the campaign start.
//! 2. The burn is centred on the first apsis after that which its type requires:
//!    PR/PL on apogee, AR/AL on perigee. The apsis is the **mean** one (where the
//!    Brouwer-Lyddane mean anomaly is pi or 0), not the osculating `r . v = 0`
//!    point, which J2's short-period terms displace on a near-circular orbit
//!    ([`apsis`] explains and chooses).
//! 3. A fixed-duration burn is flown as given; a goal burn is designed by
//!    [`crate::targeter::design_burn`] on the single altitude its type controls
//!    (PR/PL: mean perigee altitude at cut-off, AR/AL: mean apogee altitude), with
//!    the duration as the only control and the burn kept centred on the apsis. The
//!    other altitude is reported, and compared with the value the file expects.
//! 4. The spacecraft mass (so the tank's fuel, pressure and thrust) carries over.
//!
//! After the last burn and a final coast, the designed burns are replayed in one
//! continuous propagation from the initial state; that run gives the mean
//! perigee/apogee history (sampled every `history_step_s`) and the band check, and
//! its final state is compared with the burn-by-burn one.

pub mod gmat_export;
pub mod gmat_fit;
pub mod report;

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use hifitime::{Duration, Epoch};

use crate::constants::R_EARTH_KM;
use crate::elements::mean::{mean_elements, MeanElements};
use crate::eol::{deorbit, eol_propagator, EolContext};
use crate::formats::thrust_history::{
    Interpolation, ThrustDataModel, ThrustHistory, ThrustSample, ThrustSegment,
};
use crate::propagate::{BurnExecution, Propagator, ScheduledBurn};
use crate::propulsion::burn::ThrustDirection;
use crate::propulsion::thruster::{
    PropulsionConfig, PropulsionSystem, ScaleConvention, ThrusterConfig,
};
use crate::scenario::Scenario;
use crate::schema::eol::EolConfig;
use crate::schema::problem::Problem;
use crate::schema::target::ElementKind;
use crate::schema::target::Goal;
use crate::schema::target::GoalEpoch;
use crate::schema::target::GoalSpec;
use crate::schema::target::Placement;
use crate::targeter::{design_burn, scheduled_burn, TargetRequest};
use crate::{ApsisError, Result, SpacecraftState};

use self::report::{BandViolation, BurnReport, CampaignReport, ConstraintViolation, HistoryPoint};
use crate::apsides::next_apsis;
use crate::orbit_measure::coast;
use crate::orbit_measure::Apsis;
use crate::schema::campaign::{
    burn_apsis, burn_type_code, controlled_apsis, BurnSpec, CampaignConfig,
};

use crate::schema::campaign::{ApsisDefinition, BandConfig};

// These helpers are shared with the end of life and the Monte Carlo, so they live
// on lower floors ([`crate::layers`]); used here from their homes.
use crate::apsides::{impulsive_estimate, orbit_summary};
use crate::schema::problem::propulsion_config;
use crate::targeter::goals_met;

/// A controlled altitude further than this from its goal after the burn is a
/// violation, km (the issue's 0.5 km).
pub const GOAL_CHECK_KM: f64 = 0.5;

/// How close (km) a goal may come to the altitude of the apsis the burn is fired
/// at before the goal is given to the targeter as a semi-major axis.
pub const CIRCULARISATION_BAND_KM: f64 = 2.0;

/// Whether a burn fired at altitude `h_burn_km` (the apsis opposite the `controlled`
/// one) toward the `controlled` altitude `goal_km` is at the circularisation kink of
/// [`targeter_goal`], where the goal is held as a semi-major axis.
pub fn circularising(controlled: Apsis, goal_km: f64, h_burn_km: f64) -> bool {
    match controlled {
        // The perigee cannot exceed the burn point (apogee) altitude.
        Apsis::Perigee => goal_km > h_burn_km - CIRCULARISATION_BAND_KM,
        // The apogee cannot drop below the burn point (perigee) altitude.
        Apsis::Apogee => goal_km < h_burn_km + CIRCULARISATION_BAND_KM,
    }
}

/// The goal handed to the targeter for a burn that controls `controlled` to
/// `goal_km`, fired at the opposite apsis of the pre-burn mean orbit `pre`.
///
/// Away from circular, the controlled altitude itself is the goal. But the
/// perigee altitude is `min(r_burn, r_far) - R`: once a periapsis raise at apogee
/// lifts the far side above the burn point (circularisation, the paper's burns 3
/// and 5), the burn point becomes the perigee and the goal is flat in the duration,
/// so a corrector can stop anywhere past it. Near that kink (goal within
/// [`CIRCULARISATION_BAND_KM`] of the burn apsis' altitude, or beyond it) the goal
/// is given as the equivalent mean semi-major axis `a* = R + (h* + h_burn) / 2`,
/// monotonic in the duration; an ideal tangential burn leaves `h_burn` unchanged,
/// so `a*` puts the far side at `h*`. A finite burn moves `h_burn` (its arc spans
/// 10-15 deg), so the campaign re-aims `a*` from the burn point's altitude after
/// the burn ([`reaim_circularisation`]). The tolerance on `a` is half the altitude
/// tolerance because `a` moves half as fast.
pub fn targeter_goal(
    controlled: Apsis,
    goal_km: f64,
    pre: &MeanElements,
    tolerance_km: f64,
) -> (Goal, f64) {
    let h_burn = match controlled {
        Apsis::Perigee => pre.apogee_altitude_km(),
        Apsis::Apogee => pre.perigee_altitude_km(),
    };
    if circularising(controlled, goal_km, h_burn) {
        (
            Goal::SmaKm(R_EARTH_KM + 0.5 * (goal_km + h_burn)),
            0.5 * tolerance_km,
        )
    } else {
        match controlled {
            Apsis::Perigee => (Goal::PerigeeAltKm(goal_km), tolerance_km),
            Apsis::Apogee => (Goal::ApogeeAltKm(goal_km), tolerance_km),
        }
    }
}

/// Everything a run needs.
struct Setup {
    /// The problem file, for messages.
    ctx: String,
    scenario: Scenario,
    propagator: Propagator,
    system: Arc<PropulsionSystem>,
    propulsion: PropulsionConfig,
    dry_mass_kg: f64,
    config: CampaignConfig,
    eol: EolConfig,
    end_bound: Epoch,
}

fn setup(problem: &Problem) -> Result<Setup> {
    let ctx = problem.source_path.display().to_string();
    let config = problem.campaign.clone().ok_or_else(|| {
        ApsisError::invalid(
            &ctx,
            "campaign",
            "missing",
            "`evaluate` needs a [campaign] table",
        )
    })?;
    config.validate(&ctx)?;
    let eol = problem.eol.clone().unwrap_or_default();
    eol.validate(&ctx)?;
    let propulsion = propulsion_config(problem)?;
    let system = Arc::new(PropulsionSystem::new(&propulsion)?);
    let dry_mass_kg = problem.dry_mass_kg()?;
    if dry_mass_kg.is_nan() || dry_mass_kg <= 0.0 {
        return Err(ApsisError::invalid(
            &ctx,
            "spacecraft.total_mass_kg",
            problem.spacecraft.total_mass_kg,
            format!(
                "must exceed the tank's fuel {} kg",
                propulsion.tank.fuel_mass_kg
            ),
        ));
    }
    let initial = crate::scenario::initial_state(problem)?;
    let m0 = mean_elements(&initial.position_km, &initial.velocity_kms)?;
    crate::apsides::check_burn_directions(
        &ctx,
        &config.burns,
        &m0,
        &system,
        dry_mass_kg,
        initial.mass_kg,
    )?;
    // The models must cover the whole run, whose length depends on the design.
    let end_bound = config.end_bound(&ctx, initial.epoch, eol.span_bound_s() + 86400.0)?;
    let scenario = Scenario::new(problem.clone(), end_bound)?;
    let mut propagator = scenario.propagator()?;
    propagator.thrust_sample_step_s = config.thrust_sample_step_s;
    Ok(Setup {
        ctx,
        scenario,
        propagator,
        system,
        propulsion,
        dry_mass_kg,
        config,
        eol,
        end_bound,
    })
}

/// One designed burn.
struct Flown {
    report: BurnReport,
    schedule: ScheduledBurn,
    execution: BurnExecution,
    end_state: SpacecraftState,
}

fn burn_label(i: usize, spec: &BurnSpec) -> String {
    spec.name
        .clone()
        .unwrap_or_else(|| format!("burn {}", i + 1))
}

/// A goal burn whose goal lies the other way of the orbit it starts from: refused
/// (exit 2) before it is flown, naming the burn's key, its goal and that orbit.
fn wrong_way_error(
    s: &Setup,
    i: usize,
    spec: &BurnSpec,
    goal_km: f64,
    why: &str,
    at: Epoch,
) -> ApsisError {
    let key = match controlled_apsis(spec.burn_type) {
        Apsis::Perigee => "perigee_alt_km",
        Apsis::Apogee => "apogee_alt_km",
    };
    ApsisError::invalid(
        &s.ctx,
        format!("campaign.burns[{i}].{key}"),
        goal_km,
        format!(
            "{why}; refused before this burn ({} apsis {}) was flown; nothing was written",
            burn_apsis(spec.burn_type).name(),
            crate::time::format_iso_utc(at)
        ),
    )
}

/// Fly burn `i` from `state`, not before `earliest` (module docs, Execution steps
/// 2-4): an operations-plan burn at its own epoch, else centred on the apsis its
/// type requires, flown as given or designed by the targeter; `t0` is the start.
fn fly_burn(
    s: &Setup,
    i: usize,
    spec: &BurnSpec,
    state: &SpacecraftState,
    earliest: Epoch,
    t0: Epoch,
) -> Result<Flown> {
    let prop = &s.propagator;
    if let Some(ignition) = &spec.ignition_epoch {
        return fly_fixed_epoch_burn(s, i, spec, state, ignition, t0);
    }
    let s_early = coast(prop, state, earliest)?;
    let est_duration_s = estimated_duration_s(s, spec, &s_early)?;
    // Leave room for the designed burn to grow beyond the estimate and still start
    // after the earliest epoch.
    let after = earliest + Duration::from_seconds(0.75 * est_duration_s + 30.0);
    let apsis = burn_apsis(spec.burn_type);
    let fix = next_apsis(prop, &s_early, apsis, after, s.config.apsis)?;
    let direction = spec.burn_type.direction();
    let designed = match spec.duration_s {
        Some(d) => {
            let start = fix.epoch - Duration::from_seconds(0.5 * d);
            let (ex, end, p0, p1) = fly_fixed(s, i, &s_early, direction, start, d)?;
            Designed {
                execution: ex,
                end_state: end,
                start,
                duration_s: d,
                status: "fixed-duration".to_string(),
                iterations: 0,
                impulsive: None,
                pressures_kpa: (p0, p1),
                targeted: "duration".to_string(),
                circularising: false,
            }
        }
        None => design_goal_burn(s, i, spec, s_early, &fix, direction)?,
    };
    let flight = Flight {
        execution: designed.execution,
        end_state: designed.end_state,
        start: designed.start,
        duration_s: designed.duration_s,
        status: designed.status,
        iterations: designed.iterations,
        impulsive: designed.impulsive,
        pressures_kpa: designed.pressures_kpa,
        centre: fix.epoch,
        pre: fix.mean,
        apsis: Some(crate::apsides::summary(&fix, s.config.apsis, apsis)),
        targeted: designed.targeted,
        direction,
        circularising: designed.circularising,
    };
    burn_flown(s, i, spec, flight, t0)
}

/// The duration a burn is expected to last from `state` (the earliest ignition), s,
/// for placing the apsis search: its fixed duration, else the impulsive estimate of
/// its controlled goal on the mean orbit there.
fn estimated_duration_s(s: &Setup, spec: &BurnSpec, state: &SpacecraftState) -> Result<f64> {
    let mean0 = mean_elements(&state.position_km, &state.velocity_kms)?;
    let controlled = controlled_apsis(spec.burn_type);
    Ok(match (spec.duration_s, spec.controlled_goal_km()) {
        (Some(d), _) => d,
        (None, Some(g)) => {
            impulsive_estimate(
                &s.system,
                s.dry_mass_kg,
                &mean0,
                controlled,
                g,
                state.mass_kg,
            )?
            .duration_s
        }
        (None, None) => unreachable!("validated: a burn has a duration or a goal"),
    })
}

/// A burn centred on its apsis, as flown, before it is written up: the part of a
/// [`Flight`] that differs between a fixed-duration burn and a designed one.
struct Designed {
    execution: BurnExecution,
    end_state: SpacecraftState,
    start: Epoch,
    duration_s: f64,
    status: String,
    iterations: usize,
    impulsive: Option<f64>,
    pressures_kpa: (f64, f64),
    targeted: String,
    circularising: bool,
}

/// Refuse a goal burn whose goal `goal_km` lies the other way of the mean orbit at
/// its apsis `fix` ([`wrong_way_error`]).
fn refuse_wrong_way(
    s: &Setup,
    i: usize,
    spec: &BurnSpec,
    goal_km: f64,
    fix: &crate::orbit_measure::ApsisFix,
) -> Result<()> {
    // The goal must lie the way the burn thrusts, on the orbit it really
    // starts from (the planned chain was checked in `setup`).
    if let Some(why) = crate::apsides::wrong_way(
        spec.burn_type,
        goal_km,
        fix.mean.perigee_altitude_km(),
        fix.mean.apogee_altitude_km(),
        GOAL_CHECK_KM,
        &format!(
            "at its {} apsis {}",
            burn_apsis(spec.burn_type).name(),
            crate::time::format_iso_utc(fix.epoch)
        ),
    ) {
        return Err(wrong_way_error(s, i, spec, goal_km, &why, fix.epoch));
    }
    Ok(())
}

/// A goal burn designed by the targeter from `s_early`, centred on the apsis `fix`
/// (module docs, Execution step 3): refused when its goal lies the other way, and
/// re-aimed when it circularises ([`reaim_circularisation`]).
fn design_goal_burn(
    s: &Setup,
    i: usize,
    spec: &BurnSpec,
    s_early: SpacecraftState,
    fix: &crate::orbit_measure::ApsisFix,
    direction: ThrustDirection,
) -> Result<Designed> {
    let controlled = controlled_apsis(spec.burn_type);
    let goal_km = spec.controlled_goal_km().unwrap_or_default();
    refuse_wrong_way(s, i, spec, goal_km, fix)?;
    let (goal, tolerance) = targeter_goal(
        controlled,
        goal_km,
        &fix.mean,
        s.config.altitude_tolerance_km,
    );
    let mut targeted = format!("{} {:.3}", goal.label(), goal.target());
    let circularising = matches!(goal, Goal::SmaKm(_));
    let mut request = TargetRequest {
        initial: s_early,
        placement: Placement::CentredOn(fix.epoch),
        direction,
        goals: vec![GoalSpec { goal, tolerance }],
        elements: s.config.goal_elements,
        goal_epoch: GoalEpoch::BurnEnd,
        vary_start: false,
        settings: s.config.targeter.unwrap_or_default(),
    };
    let mut r = design_burn(&s.propagator, s.system.clone(), s.dry_mass_kg, &request)?;
    if circularising {
        r = reaim_circularisation(
            s,
            &mut request,
            r,
            goal_km,
            tolerance,
            fix.mean.arg_latitude_rad()?,
        )?;
        targeted = format!(
            "{} {:.3}",
            request.goals[0].goal.label(),
            request.goals[0].goal.target()
        );
    }
    if r.duration_s <= 0.0 {
        // Even no burn overshoots the goal on the targeter's own measure:
        // the goal lies the other way. Nothing is flown backwards.
        let why = format!("even no burn leaves the goal behind ({})", r.message());
        return Err(wrong_way_error(s, i, spec, goal_km, &why, fix.epoch));
    }
    let status = if goals_met(&r) {
        "converged".to_string()
    } else {
        r.message()
    };
    Ok(Designed {
        execution: r.execution.clone(),
        end_state: r.final_state,
        start: r.start,
        duration_s: r.duration_s,
        status,
        iterations: r.iterations.len(),
        impulsive: Some(r.impulsive_seed.delta_v_m_s),
        pressures_kpa: (r.tank_pressure_start_kpa, r.tank_pressure_end_kpa),
        targeted,
        circularising,
    })
}

/// Most re-aims of a circularising burn; one or two suffice (the burn point's
/// altitude moves by under 0.2 km, and far less between re-aims).
const MAX_REAIMS: usize = 4;

/// Aim a circularising burn at its goal (issue 23 item 4). The first design aimed at
/// `a* = R + (h* + h_burn) / 2` with the pre-burn altitude of the burn point, but a
/// finite burn moves that point (Table 2's burn 5 lifts it 0.17 km), so the far side
/// ended that much off the goal while the status said `converged`. Re-aim from the
/// burn point's altitude after the burn until the far side, read as the campaign
/// reads orbits, is within tolerance of `h*`. The burn point then ends where one burn
/// leaves it; `stated_goals_status` says when that misses the other stated altitude.
fn reaim_circularisation(
    s: &Setup,
    request: &mut TargetRequest,
    mut r: crate::targeter::TargetResult,
    goal_km: f64,
    tolerance: f64,
    centre_arg_latitude_rad: f64,
) -> Result<crate::targeter::TargetResult> {
    for _ in 0..MAX_REAIMS {
        if !goals_met(&r) || r.duration_s <= 0.0 {
            break;
        }
        let post = read_orbit(s, &r.final_state)?;
        let (p, a) = (post.perigee_altitude_km(), post.apogee_altitude_km());
        // The burn point is the post-burn apsis on the burn's side of the orbit: the
        // perigee when the burn centre's argument of latitude lies within 90 deg of
        // the new argument of perigee. The far side is the other.
        let at_perigee = (centre_arg_latitude_rad - post.argp_rad).cos() > 0.0;
        let (far, burn_point) = if at_perigee { (a, p) } else { (p, a) };
        if (far - goal_km).abs() <= s.config.altitude_tolerance_km {
            break;
        }
        request.goals = vec![GoalSpec {
            goal: Goal::SmaKm(R_EARTH_KM + 0.5 * (goal_km + burn_point)),
            tolerance,
        }];
        r = design_burn(&s.propagator, s.system.clone(), s.dry_mass_kg, request)?;
    }
    Ok(r)
}

/// What flying one burn gave, before it is written up.
struct Flight {
    execution: crate::propagate::BurnExecution,
    end_state: SpacecraftState,
    start: Epoch,
    duration_s: f64,
    status: String,
    iterations: usize,
    impulsive: Option<f64>,
    pressures_kpa: (f64, f64),
    centre: Epoch,
    pre: MeanElements,
    apsis: Option<crate::apsides::ApsisSummary>,
    targeted: String,
    direction: ThrustDirection,
    /// A goal burn aimed at a semi-major axis ([`targeter_goal`]): both stated
    /// altitudes are its goals.
    circularising: bool,
}

/// A burn of fixed duration from `state` at `start`: the execution, the state at cut-off
/// and the tank pressures at ignition and cut-off.
fn fly_fixed(
    s: &Setup,
    i: usize,
    state: &SpacecraftState,
    direction: ThrustDirection,
    start: Epoch,
    duration_s: f64,
) -> Result<(crate::propagate::BurnExecution, SpacecraftState, f64, f64)> {
    let sb = scheduled_burn(
        s.system.clone(),
        s.dry_mass_kg,
        direction,
        start,
        duration_s,
    );
    let out = s.propagator.propagate(state, sb.end(), &[sb], None)?;
    let ex = out
        .burns
        .into_iter()
        .next()
        .ok_or_else(|| ApsisError::Model {
            model: "campaign".into(),
            reason: format!("burn {} was not executed", i + 1),
        })?;
    let p0 = s
        .system
        .performance(ex.start.mass_kg - s.dry_mass_kg)?
        .pressure_kpa;
    let p1 = s
        .system
        .performance(ex.end.mass_kg - s.dry_mass_kg)?
        .pressure_kpa;
    Ok((ex, out.final_state, p0, p1))
}

/// A burn from an operations plan: ignition at a given epoch, a given duration and
/// direction; no apsis search, no targeting.
fn fly_fixed_epoch_burn(
    s: &Setup,
    i: usize,
    spec: &BurnSpec,
    state: &SpacecraftState,
    ignition: &str,
    t0: Epoch,
) -> Result<Flown> {
    let field = format!("campaign.burns[{i}].ignition_epoch");
    let start = crate::time::parse_epoch(ignition)
        .map_err(|e| ApsisError::invalid("campaign", &field, ignition, e.to_string()))?;
    if start < state.epoch {
        return Err(ApsisError::invalid(
            "campaign",
            &field,
            ignition,
            format!(
                "precedes the end of the previous burn or the initial epoch, {}",
                crate::time::format_iso_utc_us(state.epoch)
            ),
        ));
    }
    let duration_s = spec.duration_s.ok_or_else(|| {
        ApsisError::invalid(
            "campaign",
            format!("campaign.burns[{i}].duration_s"),
            "missing",
            "required with ignition_epoch",
        )
    })?;
    let direction = spec.thrust_direction()?;
    let at_ignition = coast(&s.propagator, state, start)?;
    let pre = mean_elements(&at_ignition.position_km, &at_ignition.velocity_kms)?;
    let (execution, end_state, p0, p1) =
        fly_fixed(s, i, &at_ignition, direction, start, duration_s)?;
    let flight = Flight {
        execution,
        end_state,
        start,
        duration_s,
        status: "fixed-epoch".into(),
        iterations: 0,
        impulsive: None,
        pressures_kpa: (p0, p1),
        centre: start + Duration::from_seconds(0.5 * duration_s),
        pre,
        apsis: None,
        targeted: format!("ignition {}", crate::time::format_iso_utc_us(start)),
        direction,
        circularising: false,
    };
    burn_flown(s, i, spec, flight, t0)
}

/// The start of a goal burn's status when the targeter met its own goal but the
/// burn's stated goals are not all within tolerance (issue 23 item 4).
pub const GOALS_MISSED: &str = "goals not met";

/// Whether a goal burn met its stated goals on the post-burn orbit `post` within
/// `tolerance_km`: None when it did (the status stays "converged"), else a status
/// giving each miss. The controlled altitude is always a goal; a circularising burn
/// (aimed at a semi-major axis) has the other stated altitude as a goal too, and one
/// burn sets `a`, not the shape, so the status says which altitude ends where.
fn stated_goals_status(
    spec: &BurnSpec,
    post: &MeanElements,
    tolerance_km: f64,
    circularising: bool,
) -> Option<String> {
    let controlled = controlled_apsis(spec.burn_type);
    let altitude = |a: Apsis| match a {
        Apsis::Perigee => post.perigee_altitude_km(),
        Apsis::Apogee => post.apogee_altitude_km(),
    };
    let mut goals = vec![(controlled, spec.controlled_goal_km()?)];
    if circularising {
        if let Some(other) = spec.uncontrolled_goal_km() {
            goals.push((controlled.opposite(), other));
        }
    }
    goals.sort_by_key(|(a, _)| *a != Apsis::Perigee);
    if goals
        .iter()
        .all(|(a, g)| (altitude(*a) - g).abs() <= tolerance_km)
    {
        return None;
    }
    let misses = goals
        .iter()
        .map(|(a, g)| {
            format!(
                "{} {:.3} km (goal {g:.3}, miss {:+.3})",
                a.name(),
                altitude(*a),
                altitude(*a) - g
            )
        })
        .collect::<Vec<_>>()
        .join(", ");
    Some(if circularising && goals.len() == 2 {
        format!(
            "{GOALS_MISSED}: {misses}, tolerance {tolerance_km} km; one burn at the {} moves the far side; the burn point ends where the burn leaves it",
            burn_apsis(spec.burn_type).name()
        )
    } else {
        format!("{GOALS_MISSED}: {misses}, tolerance {tolerance_km} km")
    })
}

/// The report of a flown burn.
fn burn_flown(s: &Setup, i: usize, spec: &BurnSpec, f: Flight, t0: Epoch) -> Result<Flown> {
    let Flight {
        execution,
        end_state,
        start,
        duration_s,
        status,
        iterations,
        impulsive,
        pressures_kpa: (p_start, p_end),
        centre,
        pre,
        apsis,
        targeted,
        direction,
        circularising,
    } = f;
    let controlled = controlled_apsis(spec.burn_type);
    let post = read_orbit(s, &end_state)?;
    let status = if status == "converged" {
        stated_goals_status(spec, &post, s.config.altitude_tolerance_km, circularising)
            .unwrap_or(status)
    } else {
        status
    };
    let schedule = scheduled_burn(
        s.system.clone(),
        s.dry_mass_kg,
        direction,
        start,
        duration_s,
    );
    let days = |e: Epoch| (e - t0).to_seconds() / 86400.0;
    let report = BurnReport {
        index: i + 1,
        name: burn_label(i, spec),
        burn_type: burn_type_code(spec.burn_type).to_string(),
        start_utc: crate::time::format_iso_utc(start),
        centre_utc: crate::time::format_iso_utc(centre),
        centre_elapsed_days: days(centre),
        end_utc: crate::time::format_iso_utc(schedule.end()),
        duration_s,
        fuel_kg: execution.fuel_used_kg,
        delta_v_m_s: execution.delta_v_m_s,
        mean_thrust_per_jet_n: execution.mean_thrust_per_jet_n,
        post_perigee_alt_km: post.perigee_altitude_km(),
        post_apogee_alt_km: post.apogee_altitude_km(),
        pre_perigee_alt_km: pre.perigee_altitude_km(),
        pre_apogee_alt_km: pre.apogee_altitude_km(),
        controlled: if spec.duration_s.is_some() {
            "duration".into()
        } else {
            controlled.name().into()
        },
        goal_alt_km: spec.controlled_goal_km(),
        targeted,
        expected_other_alt_km: spec.uncontrolled_goal_km(),
        tank_pressure_start_kpa: p_start,
        tank_pressure_end_kpa: p_end,
        fuel_remaining_kg: end_state.mass_kg - s.dry_mass_kg,
        mass_after_kg: end_state.mass_kg,
        impulsive_delta_v_m_s: impulsive,
        status,
        iterations,
        apsis,
        reference: spec.reference,
        thrust_history_file: None,
        post_burn: Some(self::report::PostBurnOrbit::new(&end_state, &post)?),
    };
    Ok(Flown {
        report,
        schedule,
        execution,
        end_state,
    })
}

/// Evaluate a campaign without writing anything.
pub fn evaluate(problem: &Problem) -> Result<(CampaignReport, Vec<ThrustHistory>)> {
    let clock = Instant::now();
    let s = setup(problem)?;
    let initial = s.scenario.initial;
    let t0 = initial.epoch;
    let mut findings = Findings::default();
    let (mut flown, state, prev_end) = fly_burns(&s, &mut findings)?;
    let last_end = prev_end.unwrap_or(t0);
    let final_epoch = final_orbit_epoch(&s.config, last_end);
    let final_state = coast(&s.propagator, &state, final_epoch)?;
    let (replay_difference_m, history) = prove(&s, &flown, final_epoch, last_end, &final_state)?;

    let m_init = mean_elements(&initial.position_km, &initial.velocity_kms)?;
    let m_final = read_orbit(&s, &final_state)?;
    let band_violations = band_check(&s.config.band, &m_init, &flown, &history, t0);
    let fuel_remaining_kg = final_state.mass_kg - s.dry_mass_kg;
    let tank_pressure_final_kpa = s
        .system
        .performance(fuel_remaining_kg.max(0.0))?
        .pressure_kpa;
    let eol = end_of_life(&s, &final_state, &flown, &mut findings.violations)?;
    let segments = thrust_histories(&mut flown)?;
    let burns: Vec<BurnReport> = flown.into_iter().map(|f| f.report).collect();
    let report = CampaignReport {
        name: problem.name.clone(),
        problem_file: problem.source_path.display().to_string(),
        force_models: s.propagator.dynamics.names(),
        propulsion: propulsion_summary(&s.propulsion),
        assumptions: assumptions(&s),
        initial_orbit: orbit_summary(&initial, &m_init),
        total_fuel_kg: burns.iter().map(|b| b.fuel_kg).sum(),
        total_delta_v_m_s: burns.iter().map(|b| b.delta_v_m_s).sum(),
        total_burn_duration_s: burns.iter().map(|b| b.duration_s).sum(),
        burns,
        fuel_remaining_kg,
        tank_pressure_final_kpa,
        final_orbit: orbit_summary(&final_state, &m_final),
        replay_difference_m,
        band: s.config.band,
        band_violations,
        constraint_violations: findings.violations,
        warnings: findings.warnings,
        eol,
        history,
        wall_time_s: clock.elapsed().as_secs_f64(),
    };
    Ok((report, segments))
}

/// The warnings and constraint violations found while the campaign runs, each list
/// in the order found.
#[derive(Default)]
struct Findings {
    warnings: Vec<String>,
    violations: Vec<ConstraintViolation>,
}

/// Every burn flown in turn from the initial state (module docs, Execution), each
/// checked as it is flown: the burns, the state at the last cut-off, and that
/// cut-off (None with no burn flown).
fn fly_burns(
    s: &Setup,
    findings: &mut Findings,
) -> Result<(Vec<Flown>, SpacecraftState, Option<Epoch>)> {
    let t0 = s.scenario.initial.epoch;
    let mut state = s.scenario.initial;
    let mut prev_end: Option<Epoch> = None;
    let mut flown: Vec<Flown> = Vec::new();
    for (i, spec) in s.config.burns.iter().enumerate() {
        let earliest = earliest_ignition(&s.config, i, spec, state.epoch, prev_end)?;
        let f = fly_burn(s, i, spec, &state, earliest, t0)?;
        check_burn(i, spec, &f, earliest, findings);
        prev_end = Some(f.schedule.end());
        state = f.end_state;
        flown.push(f);
    }
    Ok((flown, state, prev_end))
}

/// The earliest ignition of burn `i` (module docs, Execution step 1): the latest of
/// `from` (the previous cut-off, or the campaign start), its `not_before`, and the
/// previous cut-off `prev_end` plus that burn's checkout period.
fn earliest_ignition(
    config: &CampaignConfig,
    i: usize,
    spec: &BurnSpec,
    from: Epoch,
    prev_end: Option<Epoch>,
) -> Result<Epoch> {
    let mut earliest = from;
    if let Some(nb) = &spec.not_before {
        earliest = earliest.max(crate::time::parse_epoch(nb)?);
    }
    if let Some(e) = prev_end {
        // The previous burn's checkout period (its wait_after_s, else the interval).
        earliest = earliest.max(e + Duration::from_seconds(config.wait_after_s(i - 1)));
    }
    Ok(earliest)
}

/// The checks on one flown burn `f`, in this order: its ignition against `earliest`,
/// its status, its controlled altitude against the goal (a violation beyond
/// [`GOAL_CHECK_KM`]) and its other altitude against the file's expectation (a
/// warning beyond 1 km).
fn check_burn(i: usize, spec: &BurnSpec, f: &Flown, earliest: Epoch, findings: &mut Findings) {
    let Findings {
        warnings,
        violations,
    } = findings;
    let name = f.report.name.clone();
    // An operations-plan burn keeps its own epoch: no checkout rule (docs), only
    // "not before the previous cut-off", checked where it is flown.
    if spec.ignition_epoch.is_none() && f.schedule.start < earliest {
        violations.push(ConstraintViolation {
            burn: Some(i + 1),
            burn_name: name.clone(),
            constraint: "checkout interval / not before".into(),
            message: format!(
                "ignition {} precedes the earliest allowed {}",
                f.report.start_utc,
                crate::time::format_iso_utc(earliest)
            ),
        });
    }
    // A burn with nothing to meet (a fixed duration, or an operations plan's
    // ignition epoch and duration) has no goal to miss.
    if f.report.status.starts_with(GOALS_MISSED) {
        // Said in the status with each miss; a violation only beyond
        // GOAL_CHECK_KM (below, on each stated goal of the burn).
        warnings.push(format!("{name}: {}", f.report.status));
    } else if !matches!(
        f.report.status.as_str(),
        "converged" | "fixed-duration" | "fixed-epoch"
    ) {
        violations.push(ConstraintViolation {
            burn: Some(i + 1),
            burn_name: name.clone(),
            constraint: "goal".into(),
            message: f.report.status.clone(),
        });
    }
    if let Some(goal) = f.report.goal_alt_km {
        let got = match controlled_apsis(spec.burn_type) {
            Apsis::Perigee => f.report.post_perigee_alt_km,
            Apsis::Apogee => f.report.post_apogee_alt_km,
        };
        if (got - goal).abs() > GOAL_CHECK_KM {
            violations.push(ConstraintViolation {
                burn: Some(i + 1),
                burn_name: name.clone(),
                constraint: "goal".into(),
                message: format!(
                    "post-burn {} altitude {got:.3} km misses the {goal:.3} km goal by more than {GOAL_CHECK_KM} km",
                    controlled_apsis(spec.burn_type).name()
                ),
            });
        }
    }
    if let Some(expected) = f.report.expected_other_alt_km {
        let got = match controlled_apsis(spec.burn_type) {
            Apsis::Perigee => f.report.post_apogee_alt_km,
            Apsis::Apogee => f.report.post_perigee_alt_km,
        };
        if (got - expected).abs() > 1.0 {
            warnings.push(format!(
                "{name}: the uncontrolled {} altitude is {got:.2} km, {:.2} km from the {expected:.1} km the file expects",
                controlled_apsis(spec.burn_type).opposite().name(),
                got - expected
            ));
        }
    }
}

/// When the final orbit is taken: the final coast after the last cut-off
/// `last_end` (`final_coast_s`, else the checkout interval).
fn final_orbit_epoch(config: &CampaignConfig, last_end: Epoch) -> Epoch {
    last_end + Duration::from_seconds(config.final_coast_s.unwrap_or(config.checkout_interval_s))
}

/// The proof (module docs): the designed burns replayed in one continuous
/// propagation from the initial state to `final_epoch`; its final position's
/// distance from the burn-by-burn `final_state`, m, and the mean apsides history.
fn prove(
    s: &Setup,
    flown: &[Flown],
    final_epoch: Epoch,
    last_end: Epoch,
    final_state: &SpacecraftState,
) -> Result<(f64, Vec<HistoryPoint>)> {
    let initial = s.scenario.initial;
    let t0 = initial.epoch;
    // Proof: one continuous propagation of the whole campaign.
    let schedules: Vec<ScheduledBurn> = flown.iter().map(|f| f.schedule.clone()).collect();
    let replay = s.propagator.propagate(
        &initial,
        final_epoch,
        &schedules,
        Some(s.config.history_step_s),
    )?;
    let replay_difference_m =
        (replay.final_state.position_km - final_state.position_km).norm() * 1e3;
    let ends: Vec<Epoch> = flown.iter().map(|f| f.schedule.end()).collect();
    let samples = history_samples(s, flown, &replay, final_epoch, last_end)?;
    let mut history = Vec::with_capacity(samples.len());
    for smp in &samples {
        let m = mean_elements(&smp.position_km, &smp.velocity_kms)?;
        history.push(history_point(&m, smp.epoch, t0, &ends));
    }
    Ok((replay_difference_m, history))
}

/// The states the history is drawn from, in time order without repeats: the
/// replay's samples, a tail to a day past the last cut-off, and each burn's cut-off.
fn history_samples(
    s: &Setup,
    flown: &[Flown],
    replay: &crate::propagate::Propagation,
    final_epoch: Epoch,
    last_end: Epoch,
) -> Result<Vec<SpacecraftState>> {
    // The history shows the orbit at least a day past the last cut-off, even when the
    // final orbit is taken earlier (checkout 0, no final coast): that coast is
    // propagated for the history only.
    let history_end = last_end + Duration::from_days(1.0);
    let tail = if history_end > final_epoch {
        s.propagator
            .propagate(
                &replay.final_state,
                history_end,
                &[],
                Some(s.config.history_step_s),
            )?
            .samples
    } else {
        Vec::new()
    };
    // Each burn's cut-off state is a sample too, so the steps in the mean apsides sit
    // at the burns rather than being drawn across a history step.
    let mut samples: Vec<SpacecraftState> = replay.samples.clone();
    samples.extend(tail.into_iter().skip(1));
    samples.extend(flown.iter().map(|f| f.end_state));
    samples.sort_by(|a, b| a.epoch.cmp(&b.epoch));
    samples.dedup_by(|a, b| a.epoch == b.epoch);
    Ok(samples)
}

/// One history point: the mean apsides `m` at `epoch`, days after the start `t0`,
/// and how many burns have cut off (of the cut-offs `ends`) by then.
fn history_point(m: &MeanElements, epoch: Epoch, t0: Epoch, ends: &[Epoch]) -> HistoryPoint {
    HistoryPoint {
        elapsed_days: (epoch - t0).to_seconds() / 86400.0,
        perigee_alt_km: m.perigee_altitude_km(),
        apogee_alt_km: m.apogee_altitude_km(),
        burns_done: ends.iter().filter(|e| **e <= epoch).count(),
    }
}

/// The end of life from the final orbit when the campaign includes it (None when it
/// does not); a broken reserve is pushed to `violations` ([`reserve_violation`]).
fn end_of_life(
    s: &Setup,
    final_state: &SpacecraftState,
    flown: &[Flown],
    violations: &mut Vec<ConstraintViolation>,
) -> Result<Option<crate::eol::EolReport>> {
    let eol = if s.config.include_eol {
        let ctx = EolContext {
            propagator: eol_propagator(&s.scenario, &s.eol, s.end_bound)?,
            system: s.system.clone(),
            dry_mass_kg: s.dry_mass_kg,
        };
        let e = deorbit(&ctx, final_state, &s.eol)?;
        if !e.reserve_met {
            violations.push(reserve_violation(&e, flown, s.dry_mass_kg));
        }
        Some(e)
    } else {
        None
    };
    Ok(eol)
}

/// One GMAT thrust history per burn that has at least two thrust samples, in burn
/// order; each such burn's report names its file, `burn<k>.thf`.
fn thrust_histories(flown: &mut [Flown]) -> Result<Vec<ThrustHistory>> {
    let mut segments = Vec::new();
    for f in flown.iter_mut() {
        let name = format!("Burn{}", f.report.index);
        let samples = thrust_samples(f.schedule.start, &f.execution.thrust_samples);
        if samples.len() >= 2 {
            let seg = ThrustSegment::from_samples(
                &name,
                ThrustDataModel::ThrustAndMassRate,
                Interpolation::Linear,
                &samples,
            )?;
            f.report.thrust_history_file = Some(format!("{}.thf", name.to_lowercase()));
            segments.push(ThrustHistory {
                segments: vec![seg],
            });
        }
    }
    Ok(segments)
}

/// A burn's thrust samples `(t, thrust vector, mass flow)`, `t` seconds after its
/// ignition `start`, as thrust-history samples at their epochs.
fn thrust_samples(
    start: Epoch,
    samples: &[(f64, nalgebra::Vector3<f64>, f64)],
) -> Vec<ThrustSample> {
    samples
        .iter()
        .map(|(t, v, mdot)| ThrustSample {
            epoch: start + Duration::from_seconds(*t),
            vector: *v,
            mass_flow_kg_s: *mdot,
        })
        .collect()
}

/// The reserve is broken: name the first burn after which the fuel left no longer
/// covers the deorbit, the residual and the reserve.
fn reserve_violation(
    e: &crate::eol::EolReport,
    flown: &[Flown],
    dry_mass_kg: f64,
) -> ConstraintViolation {
    let need = e.deorbit_fuel_kg + e.unusable_residual_kg + e.required_reserve_kg;
    let culprit = flown
        .iter()
        .find(|f| f.end_state.mass_kg - dry_mass_kg < need)
        .or(flown.last());
    ConstraintViolation {
        burn: culprit.map(|f| f.report.index),
        burn_name: culprit.map_or("campaign".into(), |f| f.report.name.clone()),
        constraint: "end-of-life reserve".into(),
        message: format!(
            "margin {:.2} kg after a {:.2} kg deorbit (residual {:.2} kg) is below the required {:.2} kg; the fuel left first falls below the {:.2} kg needed after this burn",
            e.margin_kg, e.deorbit_fuel_kg, e.unusable_residual_kg, e.required_reserve_kg, need
        ),
    }
}

/// The band check: the initial orbit, every post-burn orbit and every history point
/// against the science `band`, one entry per burn, phase and constraint.
fn band_check(
    band: &BandConfig,
    m_init: &MeanElements,
    flown: &[Flown],
    history: &[HistoryPoint],
    t0: Epoch,
) -> Vec<BandViolation> {
    let mut out = Vec::new();
    let label = |k: usize| -> (Option<usize>, String) {
        if k == 0 {
            (None, "initial orbit".to_string())
        } else {
            (Some(k), flown[k - 1].report.name.clone())
        }
    };
    let check = |k: usize,
                 phase: &str,
                 epoch: String,
                 perigee: f64,
                 apogee: f64,
                 out: &mut Vec<BandViolation>| {
        let (burn, burn_name) = label(k);
        let at = BandSample {
            burn,
            burn_name,
            phase,
            epoch,
            perigee_km: perigee,
            apogee_km: apogee,
        };
        record_band(band, &at, out);
    };
    check(
        0,
        "post-burn orbit",
        crate::time::format_iso_utc(t0),
        m_init.perigee_altitude_km(),
        m_init.apogee_altitude_km(),
        &mut out,
    );
    for (k, f) in flown.iter().enumerate() {
        check(
            k + 1,
            "post-burn orbit",
            f.report.end_utc.clone(),
            f.report.post_perigee_alt_km,
            f.report.post_apogee_alt_km,
            &mut out,
        );
    }
    for h in history {
        let epoch =
            crate::time::format_iso_utc(t0 + Duration::from_seconds(h.elapsed_days * 86400.0));
        check(
            h.burns_done,
            "coast",
            epoch,
            h.perigee_alt_km,
            h.apogee_alt_km,
            &mut out,
        );
    }
    out
}

/// One orbit the band is checked on: the burn it follows (None and "initial orbit"
/// before the first), the phase, when, and its perigee and apogee altitudes, km.
struct BandSample<'a> {
    burn: Option<usize>,
    burn_name: String,
    phase: &'a str,
    epoch: String,
    perigee_km: f64,
    apogee_km: f64,
}

/// Record the band violations of `at` in `out`: a perigee below the band's minimum,
/// an apogee above its maximum. A violation already recorded for the same burn,
/// phase and constraint keeps its first epoch and takes the worse altitude.
fn record_band(band: &BandConfig, at: &BandSample, out: &mut Vec<BandViolation>) {
    let (burn, perigee, apogee) = (at.burn, at.perigee_km, at.apogee_km);
    for (bad, constraint, alt, limit) in [
        (
            perigee < band.min_alt_km,
            "band minimum",
            perigee,
            band.min_alt_km,
        ),
        (
            apogee > band.max_alt_km,
            "band maximum",
            apogee,
            band.max_alt_km,
        ),
    ] {
        if !bad {
            continue;
        }
        // One entry per burn, phase and constraint, holding the worst altitude.
        if let Some(v) = out.iter_mut().find(|v: &&mut BandViolation| {
            v.burn == burn && v.phase == at.phase && v.constraint == constraint
        }) {
            v.altitude_km = if constraint == "band minimum" {
                v.altitude_km.min(alt)
            } else {
                v.altitude_km.max(alt)
            };
            continue;
        }
        out.push(BandViolation {
            burn,
            burn_name: at.burn_name.clone(),
            constraint: constraint.into(),
            phase: at.phase.into(),
            epoch_utc: at.epoch.clone(),
            altitude_km: alt,
            limit_km: limit,
        });
    }
}

/// One line describing the propulsion system, for a campaign report's header (the hand
/// design's and the optimizer's alike).
pub(crate) fn propulsion_summary(p: &PropulsionConfig) -> String {
    let thruster = match &p.thruster {
        ThrusterConfig::GmatPolynomial { thrust_coefficients, isp_coefficients } => format!(
            "GMAT polynomial thrust C = {thrust_coefficients:?} N, Isp K = {isp_coefficients:?} s"
        ),
        ThrusterConfig::Tabulated { fuel_used_kg, thrust_per_jet_n, isp_s, .. } => format!(
            "tabulated thrust per jet {:.2} N at 0 kg used to {:.2} N at {:.1} kg used ({} points), Isp {}",
            thrust_per_jet_n.first().copied().unwrap_or(0.0),
            thrust_per_jet_n.last().copied().unwrap_or(0.0),
            fuel_used_kg.last().copied().unwrap_or(0.0),
            fuel_used_kg.len(),
            isp_s.map_or("tabulated".to_string(), |i| format!("{i} s"))
        ),
    };
    format!(
        "{} jets, thrust scale factor {} ({}), duty cycle {}, g0 {} m/s^2; {thruster}; tank {} kg, {} kPa, {} m^3, {} kg/m^3, {:?}",
        p.jets_firing,
        p.thrust_scale_factor,
        match p.convention {
            ScaleConvention::Gmat => "GMAT: thrust only",
            ScaleConvention::ScaleBoth => "thrust and mass flow",
        },
        p.duty_cycle,
        p.g0_m_s2,
        p.tank.fuel_mass_kg,
        p.tank.pressure_kpa,
        p.tank.volume_m3,
        p.tank.fuel_density_kg_m3,
        p.tank.pressure_model
    )
}

/// A post-burn or final orbit as the campaign reads it (`campaign.goal_elements`).
fn read_orbit(s: &Setup, state: &SpacecraftState) -> Result<MeanElements> {
    match s.config.goal_elements {
        ElementKind::Mean => mean_elements(&state.position_km, &state.velocity_kms),
        _ => crate::orbit_measure::measured_mean_elements(&s.propagator, state),
    }
}

fn assumptions(s: &Setup) -> Vec<String> {
    vec![
        format!(
            "Burns centred on the {} apsis their type requires (PR/PL apogee, AR/AL perigee); checkout interval {:.0} s (a burn's own wait_after_s where it gives one). On an orbit whose measured eccentricity is below 1e-6 the apsis line is not defined: such a burn is centred where the mean longitude meets the measured eccentricity vector's direction (an arbitrary but reproducible phase), and its PR/AR label names only its direction and goal.",
            match s.config.apsis {
                ApsisDefinition::Mean => "measured-orbit (Brouwer mean elements averaged over two orbits)",
                ApsisDefinition::Osculating => "osculating (r.v = 0)",
            },
            s.config.checkout_interval_s
        ),
        format!(
            "Goal burns: the targeter varies the duration only, on the controlled altitude {}, tolerance {} km.",
            match s.config.goal_elements {
                ElementKind::Mean => "of the Brouwer-Lyddane mean elements at cut-off (`goal_elements = \"mean\"`, the paper's convention)",
                _ => "of the orbit measured over the two orbits after cut-off (`goal_elements = \"measured\"`)",
            },
            s.config.altitude_tolerance_km
        ),
        format!("Altitudes are those of the measured orbit (Brouwer-Lyddane mean elements, Hann-averaged over the two orbits after the epoch; the history plot shows point values), above the equatorial radius {R_EARTH_KM} km."),
        format!("Dry mass {:.2} kg = total mass - tank fuel.", s.dry_mass_kg),
        format!(
            "Band {:.0}-{:.0} km checked on every post-burn orbit and on the history every {} s.",
            s.config.band.min_alt_km, s.config.band.max_alt_km, s.config.history_step_s
        ),
    ]
}

/// `apsis evaluate FILE`: run the campaign (and its end of life) and write one GMAT
/// thrust-history file per burn into `out_dir`. The report's products
/// (`campaign.json`, `campaign.md`, `burns.csv`, `history.csv`, `altitude.svg`) are
/// [`crate::report::campaign::write_products`]'s.
pub fn run_evaluate(problem: &Problem, out_dir: &Path) -> Result<CampaignReport> {
    let (report, histories) = evaluate(problem)?;
    std::fs::create_dir_all(out_dir).map_err(|e| ApsisError::io(out_dir, e))?;
    for (h, b) in histories.iter().zip(
        report
            .burns
            .iter()
            .filter(|b| b.thrust_history_file.is_some()),
    ) {
        if let Some(f) = &b.thrust_history_file {
            h.write(&out_dir.join(f))?;
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(text: &str) -> CampaignConfig {
        toml::from_str(text).unwrap()
    }

    fn epoch(text: &str) -> Epoch {
        crate::time::parse_epoch(text).unwrap()
    }

    #[test]
    fn earliest_ignition_is_the_latest_of_start_not_before_and_checkout() {
        let c = config(
            r#"
            checkout_interval_s = 3600.0
            [[burns]]
            type = "PR"
            duration_s = 10.0
            wait_after_s = 100.0
            [[burns]]
            type = "AR"
            duration_s = 10.0
            [[burns]]
            type = "AR"
            duration_s = 10.0
            not_before = "2026-01-02T00:00:00"
            "#,
        );
        let t = epoch("2026-01-01T00:00:00");
        // The first burn: only the start.
        assert_eq!(earliest_ignition(&c, 0, &c.burns[0], t, None).unwrap(), t);
        // After the first burn: its own wait_after_s, 100 s, not the 3600 s interval.
        let cut = t + Duration::from_seconds(50.0);
        assert_eq!(
            earliest_ignition(&c, 1, &c.burns[1], cut, Some(cut)).unwrap(),
            t + Duration::from_seconds(150.0)
        );
        // After the second: the interval, unless the burn's not_before is later.
        assert_eq!(
            earliest_ignition(&c, 2, &c.burns[1], cut, Some(cut)).unwrap(),
            t + Duration::from_seconds(3650.0)
        );
        assert_eq!(
            earliest_ignition(&c, 2, &c.burns[2], cut, Some(cut)).unwrap(),
            epoch("2026-01-02T00:00:00")
        );
    }

    #[test]
    fn final_orbit_is_taken_after_the_final_coast_else_the_checkout() {
        let t = epoch("2026-01-01T00:00:00");
        let burns = "[[burns]]\ntype = \"PR\"\nduration_s = 10.0\n";
        let c = config(&format!("checkout_interval_s = 600.0\n{burns}"));
        assert_eq!(final_orbit_epoch(&c, t), t + Duration::from_seconds(600.0));
        let c = config(&format!(
            "checkout_interval_s = 600.0\nfinal_coast_s = 0.0\n{burns}"
        ));
        assert_eq!(final_orbit_epoch(&c, t), t);
    }

    #[test]
    fn band_violations_keep_one_entry_with_the_worst_altitude() {
        let band = BandConfig {
            min_alt_km: 450.0,
            max_alt_km: 575.0,
        };
        let mut out = Vec::new();
        let sample = |epoch: &str, perigee_km: f64, apogee_km: f64| BandSample {
            burn: Some(1),
            burn_name: "raise".into(),
            phase: "coast",
            epoch: epoch.into(),
            perigee_km,
            apogee_km,
        };
        // Inside the band: nothing.
        record_band(&band, &sample("e0", 500.0, 560.0), &mut out);
        assert!(out.is_empty());
        // Below the minimum twice: one entry, the first epoch, the lower perigee.
        record_band(&band, &sample("e1", 449.0, 560.0), &mut out);
        record_band(&band, &sample("e2", 447.5, 560.0), &mut out);
        record_band(&band, &sample("e3", 448.0, 560.0), &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].epoch_utc, "e1");
        assert_eq!(out[0].altitude_km, 447.5);
        assert_eq!(out[0].limit_km, 450.0);
        // Both limits broken at once: a second entry for the maximum.
        record_band(&band, &sample("e4", 449.5, 580.0), &mut out);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].altitude_km, 447.5);
        assert_eq!(out[1].constraint, "band maximum");
        assert_eq!(out[1].altitude_km, 580.0);
        assert_eq!(out[1].phase, "coast");
        assert_eq!(out[1].burn, Some(1));
    }

    #[test]
    fn history_point_counts_the_burns_cut_off_by_its_epoch() {
        let t0 = epoch("2026-01-01T00:00:00");
        // A circular orbit 7000 km from the centre, speed sqrt(mu / r).
        let r = 7000.0;
        let v = (crate::constants::MU_EARTH_KM3S2 / r).sqrt();
        let m = mean_elements(
            &nalgebra::Vector3::new(r, 0.0, 0.0),
            &nalgebra::Vector3::new(0.0, v, 0.0),
        )
        .unwrap();
        let ends = [t0 + Duration::from_days(1.0), t0 + Duration::from_days(2.0)];
        let p = history_point(&m, t0 + Duration::from_days(1.5), t0, &ends);
        assert!((p.elapsed_days - 1.5).abs() < 1e-12);
        assert_eq!(p.burns_done, 1);
        // A cut-off at the sample's own epoch counts as done.
        assert_eq!(history_point(&m, ends[1], t0, &ends).burns_done, 2);
        assert_eq!(history_point(&m, t0, t0, &ends).burns_done, 0);
        assert_eq!(p.perigee_alt_km, m.perigee_altitude_km());
        assert_eq!(p.apogee_alt_km, m.apogee_altitude_km());
    }

    #[test]
    fn thrust_samples_sit_at_their_offsets_from_ignition() {
        let start = epoch("2026-01-01T00:00:00");
        let v = nalgebra::Vector3::new(0.1, 0.0, 0.0);
        let out = thrust_samples(start, &[(0.0, v, 1e-4), (2.5, 2.0 * v, 2e-4)]);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].epoch, start);
        assert_eq!(out[1].epoch, start + Duration::from_seconds(2.5));
        assert_eq!(out[1].vector, 2.0 * v);
        assert_eq!(out[1].mass_flow_kg_s, 2e-4);
    }
}
