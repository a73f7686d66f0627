//! Templates and the impulsive seed.
//!
//! ## Template
//! The number, order and types of the burns come from the problem's `[campaign]` burns
//! (a template like the paper's Table 2): a burn with a fixed `duration_s` is a
//! *calibration* burn, bounded by that duration; a burn with a goal altitude is free.
//! If the problem gives no burns, [`generated_template`] picks one and says which.
//!
//! ## Seed (Hohmann-like apsidal steps)
//! Each burn is placed on the first mean apsis of its type (apogee for PR/PL, perigee for
//! AR/AL) whose centred burn ignites after the previous cut-off plus the checkout time. Its
//! impulsive delta-V comes from vis-viva on the mean apsis radii at that apsis,
//!
//! ```text
//! v(r; r_other) = sqrt(mu (2/r - 2/(r + r_other)))     (speed at apsis r of the r x r_other orbit)
//! dV = | v(r; r_goal) - v(r; r_other) |
//! ```
//!
//! ([`crate::apsides::apsidal_delta_v_m_s`], beside the campaign's [`crate::apsides::impulsive_estimate`],
//! which takes the same step from mean elements and the rocket equation instead)
//! and its duration from [`crate::propulsion::burn_for_delta_v`] (the blow-down thrust
//! integrated until `int F/m dt = dV`). Each burn is then flown with the full propagator, so
//! the next burn starts from the real orbit.

use hifitime::Duration;
use serde::{Deserialize, Serialize};

use super::model::CampaignModel;
use super::plan::seconds_between;
use super::plan::{BurnSlot, Plan};
use crate::apsides::apsidal_delta_v_m_s;
use crate::orbit_measure::Apsis;
use crate::orbit_measure::MeanApsides;
use crate::propulsion::burn::{burn_for_delta_v, BurnType};
use crate::propulsion::thruster::PropulsionSystem;
use crate::schema::campaign::{burn_apsis, burn_type_code, controlled_apsis};
use crate::{ApsisError, Result};

/// One burn of a template.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TemplateBurn {
    /// Label.
    pub name: String,
    /// Burn type.
    pub burn_type: BurnType,
    /// A calibration burn's largest duration (its template duration), s.
    pub calibration_duration_s: Option<f64>,
    /// Goal on the altitude the burn controls (mean, km).
    pub goal_alt_km: Option<f64>,
    /// Least wait after its cut-off, s (default: the model's checkout interval).
    #[serde(default)]
    pub wait_after_s: Option<f64>,
    /// Revolutions passed over after the first one its least wait and the windows allow
    /// (the discrete revolution choice of [`super::schedule`]).
    #[serde(default)]
    pub extra_revolutions: u32,
}

/// The burns of a campaign, and where they came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Template {
    /// The burns, in order.
    pub burns: Vec<TemplateBurn>,
    /// Where the template came from (`problem file` or a description of the generated one).
    pub source: String,
}

/// Calibration burns of a generated template, s (as the paper's Table 2).
pub const GENERATED_CALIBRATION_S: [f64; 2] = [10.0, 20.0];

/// Largest apsis difference treated as "already there", km.
const ALREADY_THERE_KM: f64 = 0.05;

/// A template for a campaign given only its start and target orbits: two calibration PR
/// burns (10 s, 20 s, as in Table 2) if the perigee rises, then apsidal steps: if the target
/// perigee is above the start apogee, a PR burn circularising at the start apogee, an AR
/// burn to the target apogee and a PR burn to the target perigee (Table 2's structure);
/// otherwise an AR/AL burn to the target apogee and a PR/PL burn to the target perigee.
pub fn generated_template(start: &MeanApsides, target: &MeanApsides) -> Template {
    let mut burns = Vec::new();
    let mut push = |burn_type, calibration_duration_s, goal_alt_km| {
        let name = format!("burn {}", burns.len() + 1);
        burns.push(TemplateBurn {
            name,
            burn_type,
            calibration_duration_s,
            goal_alt_km,
            wait_after_s: None,
            extra_revolutions: 0,
        });
    };
    let raise_perigee = target.perigee_alt_km > start.perigee_alt_km + ALREADY_THERE_KM;
    if raise_perigee {
        for d in GENERATED_CALIBRATION_S {
            push(BurnType::PeriapsisRaise, Some(d), None);
        }
    }
    let mut description = String::from("generated: ");
    // A lowering: first at apogee lowering the perigee, then at the new perigee lowering
    // the apogee. From a circular orbit this is the only order whose labels hold: a
    // retrograde burn makes the point where it fires the apogee of the new orbit.
    let lower_apogee = target.apogee_alt_km < start.apogee_alt_km - ALREADY_THERE_KM;
    let lower_perigee = target.perigee_alt_km < start.perigee_alt_km - ALREADY_THERE_KM;
    if lower_apogee && lower_perigee {
        push(BurnType::PeriapsisLower, None, Some(target.perigee_alt_km));
        push(BurnType::ApoapsisLower, None, Some(target.apogee_alt_km));
        description.push_str(&format!(
            "PL to perigee {:.1} km, AL to apogee {:.1} km",
            target.perigee_alt_km, target.apogee_alt_km
        ));
        return Template {
            burns,
            source: description,
        };
    }
    if raise_perigee {
        description.push_str("2 calibration PR burns (10 s, 20 s), ");
    }
    if target.perigee_alt_km > start.apogee_alt_km + ALREADY_THERE_KM {
        push(BurnType::PeriapsisRaise, None, Some(start.apogee_alt_km));
        description.push_str(&format!(
            "PR to circularise at {:.1} km, ",
            start.apogee_alt_km
        ));
    }
    let da = target.apogee_alt_km - start.apogee_alt_km;
    if da.abs() > ALREADY_THERE_KM {
        let t = if da > 0.0 {
            BurnType::ApoapsisRaise
        } else {
            BurnType::ApoapsisLower
        };
        push(t, None, Some(target.apogee_alt_km));
        description.push_str(&format!(
            "{} to apogee {:.1} km, ",
            burn_type_code(t),
            target.apogee_alt_km
        ));
    }
    let t = if target.perigee_alt_km >= start.perigee_alt_km {
        BurnType::PeriapsisRaise
    } else {
        BurnType::PeriapsisLower
    };
    push(t, None, Some(target.perigee_alt_km));
    description.push_str(&format!(
        "{} to perigee {:.1} km",
        burn_type_code(t),
        target.perigee_alt_km
    ));
    Template {
        burns,
        source: description,
    }
}

/// Bounds on the durations of the seeded plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DurationLimits {
    /// A calibration burn lies in `[min fraction x template duration, max fraction x
    /// template duration]`.
    pub calibration_min_fraction: f64,
    /// See `calibration_min_fraction` (1: at most the template duration).
    pub calibration_max_fraction: f64,
    /// Largest duration of any other burn, s.
    pub max_burn_s: f64,
}

/// Duration of the finite burn that gives `delta_v_m_s` from `mass_kg`, s (0 for no dV).
fn duration_for(
    system: &PropulsionSystem,
    mass_kg: f64,
    dry_mass_kg: f64,
    delta_v_m_s: f64,
) -> Result<f64> {
    if delta_v_m_s <= 0.0 {
        return Ok(0.0);
    }
    Ok(burn_for_delta_v(system, mass_kg, dry_mass_kg, delta_v_m_s)?.duration_s)
}

/// Whether a burn of this type moves its controlled apsis up.
fn raises(burn_type: BurnType) -> bool {
    matches!(
        burn_type,
        BurnType::PeriapsisRaise | BurnType::ApoapsisRaise
    )
}

/// Where the seed puts a burn: the apsis state, its period, the duration, the window span
/// and the offset of the centre from the apsis.
type Placement = (
    crate::SpacecraftState,
    f64,
    f64,
    Option<super::plan::Span>,
    f64,
);

/// The seed's duration of template burn `burn` fired at the point mean orbit `orbit` from
/// `mass_kg`, s: a calibration burn's template duration, 0 for a goal already passed in
/// the burn's direction, else the finite burn of the vis-viva delta-V (module docs),
/// at most `limits.max_burn_s`.
fn seed_duration(
    model: &CampaignModel,
    burn: &TemplateBurn,
    limits: DurationLimits,
    orbit: &MeanApsides,
    mass_kg: f64,
) -> Result<f64> {
    if let Some(d) = burn.calibration_duration_s {
        return Ok(d);
    }
    let goal = burn.goal_alt_km.ok_or_else(|| {
        ApsisError::invalid(
            "optimizer template",
            format!("{} goal", burn.name),
            "missing",
            format!(
                "a {} burn needs a {} altitude goal or a fixed duration",
                burn_type_code(burn.burn_type),
                controlled_apsis(burn.burn_type).name()
            ),
        )
    })?;
    let current = match controlled_apsis(burn.burn_type) {
        Apsis::Perigee => orbit.perigee_alt_km,
        Apsis::Apogee => orbit.apogee_alt_km,
    };
    // A goal already passed in the burn's direction needs no burn.
    let wanted = if raises(burn.burn_type) {
        goal > current
    } else {
        goal < current
    };
    if !wanted {
        return Ok(0.0);
    }
    let dv = apsidal_delta_v_m_s(burn.burn_type, orbit, goal);
    Ok(duration_for(&model.system, mass_kg, model.dry_mass_kg, dv)?.min(limits.max_burn_s))
}

/// Where template burn `burn` goes, searched from `before` (the state coasted to the
/// `earliest` ignition): the first apsis of its type far enough ahead whose operational
/// windows can hold the burn, passing over `extra_revolutions` of them. With windows:
/// the first revolution that holds the burn within `near_apsis_orbits` of its apsis,
/// else, after `look_ahead_revolutions` that hold it at all, the one nearest its apsis
/// (an offset costs the cosine of its angle; a revolution of waiting costs one orbit of
/// drag).
fn place_burn(
    model: &CampaignModel,
    burn: &TemplateBurn,
    limits: DurationLimits,
    before: &crate::SpacecraftState,
    earliest: hifitime::Epoch,
) -> Result<Placement> {
    let prop = &model.propagator;
    let apsis = burn_apsis(burn.burn_type);
    let duration_of =
        |orbit: &MeanApsides, mass_kg: f64| seed_duration(model, burn, limits, orbit, mass_kg);
    let guess_s = duration_of(&MeanApsides::point(before)?, before.mass_kg)?;
    let mut search_from = crate::orbit_measure::coast(
        prop,
        before,
        earliest + Duration::from_seconds(0.5 * guess_s),
    )?;
    // A state at or before the half orbit ahead of the next apsis (window sampling).
    let mut track_from = *before;
    let mut to_pass = burn.extra_revolutions;
    let mut best_seen: Option<Placement> = None;
    let mut looked = 0;
    loop {
        let fix = crate::orbit_measure::next_measured_apsis(prop, &search_from, apsis)?;
        let (at, period_s) = (fix.state, fix.period_s);
        if at.epoch > model.window_end {
            if let Some(b) = best_seen {
                return Ok(b);
            }
            return Err(ApsisError::invalid(
                "optimizer schedule",
                format!("{} revolution", burn.name),
                crate::time::format_iso_utc(at.epoch),
                "no revolution before the campaign window closes lets the burn fire after its least wait and inside [optimizer.windows]",
            ));
        }
        let d = duration_of(&MeanApsides::point(&at)?, at.mass_kg)?;
        if seconds_between(earliest, at.epoch) >= 0.5 * d {
            let placed = window_fit(model, &track_from, earliest, &at, period_s, d)?;
            if let Some((window, phi)) = placed {
                if to_pass > 0 {
                    to_pass -= 1;
                } else {
                    let here = (at, period_s, d, window, phi);
                    if phi.abs() <= model.windows.near_apsis_orbits {
                        return Ok(here);
                    }
                    if best_seen.as_ref().is_none_or(|b| phi.abs() < b.4.abs()) {
                        best_seen = Some(here);
                    }
                    looked += 1;
                    if looked >= model.windows.look_ahead_revolutions {
                        if let Some(b) = best_seen {
                            return Ok(b);
                        }
                    }
                }
            }
        }
        track_from = at;
        search_from = crate::orbit_measure::coast(
            prop,
            &at,
            at.epoch + Duration::from_seconds(0.25 * period_s),
        )?;
    }
}

/// Whether the operational windows hold a burn of `d` s centred near the apsis `at`
/// (period `period_s`), sampled from `track_from` over the half orbits either side
/// (from `earliest` at the soonest): the window span and the centre's offset from the
/// apsis (orbits), `Some((None, 0.0))` without windows, `None` if no window holds it.
fn window_fit(
    model: &CampaignModel,
    track_from: &crate::SpacecraftState,
    earliest: hifitime::Epoch,
    at: &crate::SpacecraftState,
    period_s: f64,
    d: f64,
) -> Result<Option<(Option<super::plan::Span>, f64)>> {
    if model.windows.is_empty() {
        return Ok(Some((None, 0.0)));
    }
    let prop = &model.propagator;
    let from = earliest.max(at.epoch - Duration::from_seconds(0.5 * period_s));
    let to = at.epoch + Duration::from_seconds(0.5 * period_s);
    let start = crate::orbit_measure::coast(prop, track_from, from)?;
    let samples = prop
        .propagate(&start, to, &[], Some(super::windows::SEED_SAMPLE_STEP_S))?
        .samples;
    let intervals = model.windows.allowed_intervals(&samples, from, to)?;
    Ok(model
        .windows
        .burn_span(&intervals, at.epoch, period_s, d)
        .map(|(span, phi)| (Some(span), phi)))
}

/// The slot of template burn `burn` placed at `at_apsis` (anomalistic period
/// `period_s`, window `window`): its revolution counted from the campaign start, and its
/// duration bounds (a calibration burn's fractions of its template duration, else 0 to
/// `max_burn_s`).
fn seed_slot(
    model: &CampaignModel,
    burn: &TemplateBurn,
    limits: DurationLimits,
    at_apsis: &crate::SpacecraftState,
    period_s: f64,
    window: Option<super::plan::Span>,
) -> BurnSlot {
    let revolution = (seconds_between(model.initial.epoch, at_apsis.epoch) / period_s)
        .floor()
        .max(0.0) as u32;
    let (min_d, max_d) = match burn.calibration_duration_s {
        Some(d) => (
            limits.calibration_min_fraction * d,
            limits.calibration_max_fraction * d,
        ),
        None => (0.0, limits.max_burn_s),
    };
    BurnSlot {
        name: burn.name.clone(),
        burn_type: burn.burn_type,
        calibration: burn.calibration_duration_s.is_some(),
        revolution,
        reference_apsis: at_apsis.epoch,
        period_s,
        min_duration_s: min_d,
        max_duration_s: max_d,
        goal_alt_km: burn.goal_alt_km,
        wait_after_s: burn.wait_after_s.unwrap_or(model.checkout_s),
        window,
    }
}

/// The impulsive apsidal seed (module docs): slots and variables.
pub fn impulsive_seed(
    model: &CampaignModel,
    template: &Template,
    limits: DurationLimits,
) -> Result<Plan> {
    let prop = &model.propagator;
    let mut state = model.initial;
    let mut earliest = model.window_start.max(model.initial.epoch);
    let mut slots = Vec::new();
    let mut durations = Vec::new();
    let mut offsets = Vec::new();
    for burn in &template.burns {
        // Coast to the earliest ignition, then look for an apsis far enough ahead whose
        // operational windows can hold the burn.
        let mut before = crate::orbit_measure::coast(prop, &state, earliest)?;
        let (at_apsis, period_s, duration_s, window, phi0) =
            place_burn(model, burn, limits, &before, earliest)?;
        let slot = seed_slot(model, burn, limits, &at_apsis, period_s, window);
        let duration_s = duration_s.clamp(slot.min_duration_s, slot.max_duration_s);
        // Fly the burn with the full model from a state before its ignition.
        let one = Plan {
            slots: vec![slot.clone()],
            offsets_orbits: vec![phi0],
            durations_s: vec![duration_s],
        };
        if before.epoch > one.ignition(0) {
            before = state;
        }
        let burns = model.scheduled_burns(&one);
        state = prop
            .propagate(&before, one.cutoff(0), &burns, None)?
            .final_state;
        earliest = one.cutoff(0) + Duration::from_seconds(slot.wait_after_s);
        slots.push(slot);
        durations.push(duration_s);
        offsets.push(phi0);
    }
    Ok(Plan {
        offsets_orbits: offsets,
        slots,
        durations_s: durations,
    })
}

/// A deliberately poor start: every offset moved by `offset_orbits` and every duration
/// multiplied by `duration_factor` (clamped to the bounds).
pub fn perturbed(plan: &Plan, offset_orbits: f64, duration_factor: f64) -> Plan {
    let mut out = plan.clone();
    for k in 0..plan.len() {
        let s = &plan.slots[k];
        out.offsets_orbits[k] = (plan.offsets_orbits[k] + offset_orbits).clamp(-0.5, 0.5);
        out.durations_s[k] =
            (plan.durations_s[k] * duration_factor).clamp(s.min_duration_s, s.max_duration_s);
    }
    out
}

/// Moves later burns forward (larger offsets) where the plan violates the spacing or the
/// window start, so that the engine starts from a point that meets its exact linear
/// constraints. Errors if a burn would have to leave its revolution.
pub fn repair_spacing(model: &CampaignModel, plan: &Plan, max_offset_orbits: f64) -> Result<Plan> {
    let mut out = plan.clone();
    for phi in &mut out.offsets_orbits {
        *phi = phi.clamp(-max_offset_orbits, max_offset_orbits);
    }
    let mut earliest = model.window_start.max(model.initial.epoch);
    for k in 0..out.len() {
        // Inside the burn's operational window first (a start moved off the seed can
        // leave it), then no earlier than the spacing allows.
        if let Some(w) = out.slots[k].window {
            let early_s = seconds_between(out.ignition(k), w.start);
            let late_s = seconds_between(w.end, out.cutoff(k));
            let period_s = out.slots[k].period_s;
            if early_s > 0.0 {
                out.offsets_orbits[k] += (early_s + 1e-3) / period_s;
            } else if late_s > 0.0 {
                out.offsets_orbits[k] -= (late_s + 1e-3) / period_s;
            }
        }
        let s = &out.slots[k];
        let late_s = seconds_between(out.ignition(k), earliest);
        if late_s > 0.0 {
            // A little beyond the bound, so that rounding keeps it feasible.
            let phi = out.offsets_orbits[k] + (late_s + 1e-3) / s.period_s;
            if phi > max_offset_orbits {
                return Err(ApsisError::invalid(
                    "optimizer start",
                    format!("{} offset", s.name),
                    phi,
                    format!("the burn cannot meet the checkout spacing within {max_offset_orbits} orbit of its apsis"),
                ));
            }
            out.offsets_orbits[k] = phi;
        }
        earliest = out.cutoff(k) + Duration::from_seconds(out.slots[k].wait_after_s);
    }
    Ok(out)
}

/// The template's goals with the final target replaced (for trade studies): every goal
/// equal to the old target perigee (apogee) becomes the new one.
pub fn retarget(template: &Template, old: &MeanApsides, new: &MeanApsides) -> Template {
    let mut out = template.clone();
    for b in &mut out.burns {
        if let Some(g) = b.goal_alt_km.as_mut() {
            let is = |x: f64| (*g - x).abs() < 1e-9;
            match controlled_apsis(b.burn_type) {
                Apsis::Perigee if is(old.perigee_alt_km) => *g = new.perigee_alt_km,
                Apsis::Apogee if is(old.apogee_alt_km) => *g = new.apogee_alt_km,
                _ => {}
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Table 2 (paper): 506 x 526 km to 563 x 563 km. The generated template is Table 2's
    /// structure: 2 calibration PR, PR to 526, AR to 563, PR to 563.
    #[test]
    fn generated_template_is_table_2_structure() {
        let t = generated_template(
            &MeanApsides {
                perigee_alt_km: 506.0,
                apogee_alt_km: 526.0,
            },
            &MeanApsides {
                perigee_alt_km: 563.0,
                apogee_alt_km: 563.0,
            },
        );
        let types: Vec<_> = t
            .burns
            .iter()
            .map(|b| burn_type_code(b.burn_type))
            .collect();
        assert_eq!(types, ["PR", "PR", "PR", "AR", "PR"]);
        assert_eq!(t.burns[2].goal_alt_km, Some(526.0));
        assert_eq!(t.burns[3].goal_alt_km, Some(563.0));
        assert!(t.source.starts_with("generated"));
    }
}
