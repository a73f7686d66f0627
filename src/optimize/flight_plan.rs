//! An optimizer [`Plan`] as the campaign Monte Carlo flies it ([`crate::mc::campaign_plan`]),
//! and `plan.json` read back and checked against the problem it is flown on.
//!
//! Each slot becomes a burn centred on the plan's epoch (`reference_apsis + offset x
//! period`, [`Plan::centre`]). A calibration slot fires its duration as planned and is
//! one of the calibration burns the trials measure; every other burn is re-targeted in
//! each trial to the controlled altitude the plan reaches without errors. A slot the
//! optimizer switched off (duration 0) stays off.

use std::path::Path;

use super::plan::{seconds_between, Plan};
use crate::mc::campaign_plan::{BurnLength, BurnTiming, FlightPlan, PlannedBurn};
use crate::schema::campaign::BURN_DURATION_S;
use crate::schema::problem::Problem;
use crate::{ApsisError, Result};

/// The flight plan of `plan`, labelled `label`, from `source` (for reports).
pub fn flight_plan(plan: &Plan, label: &str, source: &str) -> FlightPlan {
    let burns = plan
        .slots
        .iter()
        .enumerate()
        .map(|(k, slot)| {
            let d = plan.durations_s[k];
            PlannedBurn {
                name: slot.name.clone(),
                burn_type: slot.burn_type,
                direction: slot.burn_type.direction(),
                timing: BurnTiming::CentredAt(plan.centre(k)),
                not_before: None,
                length: if slot.calibration || d <= 0.0 {
                    BurnLength::Fixed(d.max(0.0))
                } else {
                    BurnLength::PlanGoal(d)
                },
            }
        })
        .collect();
    let calibration: Vec<usize> = plan
        .slots
        .iter()
        .enumerate()
        .filter(|(_, s)| s.calibration)
        .map(|(k, _)| k + 1)
        .collect();
    FlightPlan {
        label: label.into(),
        source: source.into(),
        burns,
        calibration_burns: (!calibration.is_empty()).then_some(calibration),
    }
}

/// Read a `plan.json` written by `apsis optimize` and check it against `problem`: as many
/// burns as its `[campaign]`, of the same types, every duration in range, every burn
/// after the initial epoch and the previous cut-off, the last cut-off inside the span
/// the hand campaign's trials cover. A mismatch is refused naming the file and field.
pub fn read_plan(path: &Path, problem: &Problem) -> Result<Plan> {
    let ctx = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ApsisError::io(path, e))?;
    let plan: Plan = serde_json::from_str(&text)
        .map_err(|e| ApsisError::parse(path, e.line(), e.to_string()))?;
    check_lengths(&plan, &ctx)?;
    let n = plan.slots.len();
    let config = problem.campaign.as_ref().ok_or_else(|| {
        ApsisError::invalid(
            problem.source_path.display().to_string(),
            "campaign",
            "missing",
            "a plan is flown with the problem's [campaign] settings",
        )
    })?;
    if config.burns.len() != n {
        return Err(ApsisError::invalid(
            &ctx,
            "slots",
            format!("{n} burns"),
            format!(
                "the problem {} has {} burns in [campaign]",
                problem.source_path.display(),
                config.burns.len()
            ),
        ));
    }
    check_slots(&plan, &config.burns, &ctx)?;
    let t0 = crate::scenario::initial_state(problem)?.epoch;
    check_ignition_order(&plan, t0, &ctx)?;
    let iso = crate::time::format_iso_utc;
    let hand = FlightPlan::from_campaign(config, &[], &ctx)?;
    let span_end = crate::mc::campaign_mc::plan_span_end(&hand, config, t0);
    let last = plan.cutoff(n - 1);
    if last > span_end {
        return Err(ApsisError::invalid(
            &ctx,
            format!("offsets_orbits[{}]", n - 1),
            plan.offsets_orbits[n - 1],
            format!(
                "the last cut-off, {}, is after the problem's campaign span ({} to {})",
                iso(last),
                iso(t0),
                iso(span_end)
            ),
        ));
    }
    Ok(plan)
}

/// A plan's shape: at least one slot, and one offset and one duration per slot.
fn check_lengths(plan: &Plan, ctx: &str) -> Result<()> {
    let n = plan.slots.len();
    if n == 0 {
        return Err(ApsisError::invalid(ctx, "slots", 0, "a plan needs a burn"));
    }
    for (field, len) in [
        ("offsets_orbits", plan.offsets_orbits.len()),
        ("durations_s", plan.durations_s.len()),
    ] {
        if len != n {
            return Err(ApsisError::invalid(
                ctx,
                field,
                format!("{len} values"),
                format!("one per slot: {n}"),
            ));
        }
    }
    Ok(())
}

/// Each slot against the problem's burn of the same index: the same type, a finite
/// positive period, a finite offset and a duration in `[0, BURN_DURATION_S.max]`.
fn check_slots(plan: &Plan, specs: &[crate::schema::campaign::BurnSpec], ctx: &str) -> Result<()> {
    for (k, (slot, spec)) in plan.slots.iter().zip(specs).enumerate() {
        let code = crate::schema::campaign::burn_type_code;
        if slot.burn_type != spec.burn_type {
            return Err(ApsisError::invalid(
                ctx,
                format!("slots[{k}].burn_type"),
                code(slot.burn_type),
                format!("the problem's burn {} is {}", k + 1, code(spec.burn_type)),
            ));
        }
        if !(slot.period_s.is_finite() && slot.period_s > 0.0) {
            return Err(ApsisError::invalid(
                ctx,
                format!("slots[{k}].period_s"),
                slot.period_s,
                "must be finite and > 0",
            ));
        }
        if !plan.offsets_orbits[k].is_finite() {
            return Err(ApsisError::invalid(
                ctx,
                format!("offsets_orbits[{k}]"),
                plan.offsets_orbits[k],
                "must be finite",
            ));
        }
        let d = plan.durations_s[k];
        if !(d.is_finite() && d >= 0.0 && d <= BURN_DURATION_S.max) {
            return Err(ApsisError::invalid(
                ctx,
                format!("durations_s[{k}]"),
                d,
                format!("must be in [0, {}] s", BURN_DURATION_S.max),
            ));
        }
    }
    Ok(())
}

/// Every burn ignites after the previous cut-off, the first after the problem's
/// initial epoch `t0` (to 1 ms).
fn check_ignition_order(plan: &Plan, t0: hifitime::Epoch, ctx: &str) -> Result<()> {
    let n = plan.slots.len();
    let iso = crate::time::format_iso_utc;
    for k in 0..n {
        let (ignition, before, what) = if k == 0 {
            (
                plan.ignition(0),
                t0,
                "the problem's initial epoch".to_string(),
            )
        } else {
            (
                plan.ignition(k),
                plan.cutoff(k - 1),
                format!("the cut-off of {}", plan.slots[k - 1].name),
            )
        };
        if seconds_between(before, ignition) < -1e-3 {
            return Err(ApsisError::invalid(
                ctx,
                format!("offsets_orbits[{k}]"),
                plan.offsets_orbits[k],
                format!(
                    "{} would ignite at {}, before {what} ({})",
                    plan.slots[k].name,
                    iso(ignition),
                    iso(before)
                ),
            ));
        }
    }
    Ok(())
}
