//! The targeter polish (module docs of [`super`], step 4): each goal burn re-designed by
//! the single-burn differential corrector from the state the burns before it leave.

use serde::{Deserialize, Serialize};

use super::model::CampaignModel;
use super::plan::Plan;
use super::problem::CampaignRun;
use super::*;
use crate::orbit_measure::Apsis;
use crate::schema::campaign::controlled_apsis;
use crate::{Result, SpacecraftState};

/// The single-burn corrector settings of the problem (`[campaign.targeter]`, else the
/// defaults): the polish and the verification of iterates use the same.
pub(crate) fn corrector_settings(setup: &Setup) -> crate::schema::target::CorrectorSettings {
    setup
        .campaign
        .as_ref()
        .and_then(|c| c.targeter)
        .unwrap_or_default()
}

/// One polished burn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolishRecord {
    /// Burn label.
    pub name: String,
    /// What the targeter was given (e.g. `perigee_alt_km 563.000`), or why it was skipped.
    pub goal: String,
    /// Duration before, s.
    pub duration_before_s: f64,
    /// Duration after, s.
    pub duration_after_s: f64,
    /// Targeter status.
    pub status: String,
}

/// Polishes each goal burn with the single-burn targeter, in order, each from the state
/// the polished burns before it leave (module docs, step 4).
pub(crate) fn polish_plan(
    setup: &Setup,
    model: &CampaignModel,
    plan: &Plan,
    run: &CampaignRun,
) -> Result<(Vec<PolishRecord>, Option<Plan>)> {
    let mut out = plan.clone();
    let mut records = Vec::new();
    let mut state = model.initial;
    let settings = corrector_settings(setup);
    for k in 0..plan.len() {
        let slot = &plan.slots[k];
        let before_s = out.durations_s[k];
        if slot.calibration || before_s <= 0.0 {
            records.push(skipped(slot, before_s));
            let one = model.simulate_from(&out, k, &state)?;
            state = one;
            continue;
        }
        let record = polish_burn(model, settings, &out, k, &state, run)?;
        out.durations_s[k] = record.duration_after_s;
        records.push(record);
        state = model.simulate_from(&out, k, &state)?;
    }
    Ok((records, Some(out)))
}

/// The record of a burn the polish leaves as it is: a calibration burn or no burn.
fn skipped(slot: &super::plan::BurnSlot, before_s: f64) -> PolishRecord {
    PolishRecord {
        name: slot.name.clone(),
        goal: if slot.calibration {
            "calibration burn: duration kept".into()
        } else {
            "no burn".into()
        },
        duration_before_s: before_s,
        duration_after_s: before_s,
        status: "skipped".into(),
    }
}

/// Burn `k` of `plan` re-designed by the single-burn corrector from `state` (the state
/// the polished burns before it leave), aiming at the goal [`goal_of`] poses; its record,
/// with the new duration clamped to the slot's limits.
fn polish_burn(
    model: &CampaignModel,
    settings: crate::schema::target::CorrectorSettings,
    plan: &Plan,
    k: usize,
    state: &SpacecraftState,
    run: &CampaignRun,
) -> Result<PolishRecord> {
    use crate::schema::target::ElementKind;
    use crate::schema::target::GoalEpoch;
    use crate::schema::target::GoalSpec;
    use crate::schema::target::Placement;
    use crate::targeter::{design_burn, TargetRequest};
    let slot = &plan.slots[k];
    let before_s = plan.durations_s[k];
    let apsis = controlled_apsis(slot.burn_type);
    let achieved = match apsis {
        Apsis::Perigee => run.burns[k].perigee_alt_km,
        Apsis::Apogee => run.burns[k].apogee_alt_km,
    };
    let centre = plan.centre(k);
    // The pre-burn mean orbit at the burn centre decides how the goal is posed: away
    // from circular, the controlled altitude; near the circularisation kink (where
    // that altitude stops moving with the duration, see
    // `crate::campaign::targeter_goal`) the post-burn mean semi-major axis instead,
    // taken from the optimized run rather than from the on-apsis formula, because an
    // optimized burn may sit off its apsis.
    let pre_state = crate::orbit_measure::coast(&model.propagator, state, centre)?;
    let pre =
        crate::elements::mean::mean_elements(&pre_state.position_km, &pre_state.velocity_kms)?;
    let b = &run.burns[k];
    let sma_after = crate::constants::R_EARTH_KM + 0.5 * (b.perigee_alt_km + b.apogee_alt_km);
    let h_burn = match apsis {
        Apsis::Perigee => pre.apogee_altitude_km(),
        Apsis::Apogee => pre.perigee_altitude_km(),
    };
    // Every burn aims at the post-burn mean apsis altitude the optimized plan gives it; the
    // last one at the target's value of the apsis it controls.
    let last = k == plan.len().saturating_sub(1);
    let (goal, tolerance) = goal_of(&model.target, last, apsis, achieved, h_burn, sma_after);
    let request = TargetRequest {
        initial: *state,
        placement: Placement::CentredOn(centre),
        direction: slot.burn_type.direction(),
        goals: vec![GoalSpec { goal, tolerance }],
        elements: ElementKind::Measured,
        goal_epoch: GoalEpoch::BurnEnd,
        vary_start: false,
        settings,
    };
    let r = design_burn(
        &model.propagator,
        model.system.clone(),
        model.dry_mass_kg,
        &request,
    )?;
    let status = if r.converged() {
        "converged".to_string()
    } else {
        r.message()
    };
    let after_s = r.duration_s.clamp(slot.min_duration_s, slot.max_duration_s);
    Ok(PolishRecord {
        name: slot.name.clone(),
        goal: format!("{} {:.3}", goal.label(), goal.target()),
        duration_before_s: before_s,
        duration_after_s: after_s,
        status,
    })
}

/// How the polish poses a burn's goal, with its tolerance: the last burn (`last`) of a
/// circular target aims at the target's semi-major axis (half the tolerance); otherwise
/// the burn aims at the altitude of the apsis it controls (`achieved` by the optimized
/// plan, the target's for the last burn), unless that lies within
/// [`crate::campaign::CIRCULARISATION_BAND_KM`] of the burn-point altitude `h_burn`, where
/// a burn other than the last aims at the optimized post-burn semi-major axis `sma_after`.
fn goal_of(
    target: &super::problem::TargetOrbit,
    last: bool,
    apsis: Apsis,
    achieved: f64,
    h_burn: f64,
    sma_after: f64,
) -> (crate::schema::target::Goal, f64) {
    use crate::schema::target::Goal;
    let tol = target.tolerance_km;
    if last && target.is_circular() {
        (Goal::SmaKm(target.sma_km()), 0.5 * tol)
    } else {
        let goal_km = match (last, apsis) {
            (true, Apsis::Perigee) => target.perigee_alt_km,
            (true, Apsis::Apogee) => target.apogee_alt_km,
            (false, _) => achieved,
        };
        if (goal_km - h_burn).abs() < crate::campaign::CIRCULARISATION_BAND_KM && !last {
            (Goal::SmaKm(sma_after), 0.5 * tol)
        } else {
            match apsis {
                Apsis::Perigee => (Goal::PerigeeAltKm(goal_km), tol),
                Apsis::Apogee => (Goal::ApogeeAltKm(goal_km), tol),
            }
        }
    }
}

impl CampaignModel {
    /// The state after burn `k` of `plan`, flown from `from` (the state after burn `k - 1`).
    pub fn simulate_from(
        &self,
        plan: &Plan,
        k: usize,
        from: &SpacecraftState,
    ) -> Result<SpacecraftState> {
        let one = Plan {
            slots: vec![plan.slots[k].clone()],
            offsets_orbits: vec![plan.offsets_orbits[k]],
            durations_s: vec![plan.durations_s[k]],
        };
        let burns = self.scheduled_burns(&one);
        let end = one.cutoff(0);
        Ok(self
            .propagator
            .propagate(from, end, &burns, None)?
            .final_state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::target::Goal;

    /// The goals by hand: a circular 550 km target (tolerance 0.01 km) gives the last burn
    /// a = 6378.1363 + 550 km at 0.005 km; an intermediate burn 1 km from the burn-point
    /// altitude (inside the 2 km band) its post-burn a; one 20 km away its achieved
    /// altitude at the full tolerance; the last burn of a 500 x 560 km target the target's
    /// apogee.
    #[test]
    fn the_goal_is_posed_by_the_apsis_and_the_circularisation_band() {
        let circular = super::super::problem::TargetOrbit {
            perigee_alt_km: 550.0,
            apogee_alt_km: 550.0,
            tolerance_km: 0.01,
        };
        assert_eq!(
            goal_of(&circular, true, Apsis::Apogee, 549.0, 540.0, 6900.0),
            (Goal::SmaKm(6378.1363 + 550.0), 0.005)
        );
        assert_eq!(
            goal_of(&circular, false, Apsis::Perigee, 541.0, 540.0, 6920.0),
            (Goal::SmaKm(6920.0), 0.005)
        );
        assert_eq!(
            goal_of(&circular, false, Apsis::Perigee, 520.0, 540.0, 6920.0),
            (Goal::PerigeeAltKm(520.0), 0.01)
        );
        let elliptic = super::super::problem::TargetOrbit {
            perigee_alt_km: 500.0,
            apogee_alt_km: 560.0,
            tolerance_km: 0.01,
        };
        assert_eq!(
            goal_of(&elliptic, true, Apsis::Apogee, 558.0, 559.0, 6900.0),
            (Goal::ApogeeAltKm(560.0), 0.01)
        );
    }
}
