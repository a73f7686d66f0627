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
    use crate::schema::target::ElementKind;
    use crate::schema::target::Goal;
    use crate::schema::target::GoalEpoch;
    use crate::schema::target::GoalSpec;
    use crate::schema::target::Placement;
    use crate::targeter::{design_burn, TargetRequest};
    let mut out = plan.clone();
    let mut records = Vec::new();
    let mut state = model.initial;
    let tol = model.target.tolerance_km;
    // Every burn aims at the post-burn mean apsis altitude the optimized plan gives it; the
    // last one at the target's value of the apsis it controls.
    let last = plan.len().saturating_sub(1);
    let settings = corrector_settings(setup);
    for k in 0..plan.len() {
        let slot = &plan.slots[k];
        let before_s = out.durations_s[k];
        if slot.calibration || before_s <= 0.0 {
            records.push(PolishRecord {
                name: slot.name.clone(),
                goal: if slot.calibration {
                    "calibration burn: duration kept".into()
                } else {
                    "no burn".into()
                },
                duration_before_s: before_s,
                duration_after_s: before_s,
                status: "skipped".into(),
            });
            let one = model.simulate_from(&out, k, &state)?;
            state = one;
            continue;
        }
        let apsis = controlled_apsis(slot.burn_type);
        let achieved = match apsis {
            Apsis::Perigee => run.burns[k].perigee_alt_km,
            Apsis::Apogee => run.burns[k].apogee_alt_km,
        };
        let centre = out.centre(k);
        // The pre-burn mean orbit at the burn centre decides how the goal is posed: away
        // from circular, the controlled altitude; near the circularisation kink (where
        // that altitude stops moving with the duration, see
        // `crate::campaign::targeter_goal`) the post-burn mean semi-major axis instead,
        // taken from the optimized run rather than from the on-apsis formula, because an
        // optimized burn may sit off its apsis.
        let pre_state = crate::orbit_measure::coast(&model.propagator, &state, centre)?;
        let pre =
            crate::elements::mean::mean_elements(&pre_state.position_km, &pre_state.velocity_kms)?;
        let b = &run.burns[k];
        let sma_after = crate::constants::R_EARTH_KM + 0.5 * (b.perigee_alt_km + b.apogee_alt_km);
        let h_burn = match apsis {
            Apsis::Perigee => pre.apogee_altitude_km(),
            Apsis::Apogee => pre.perigee_altitude_km(),
        };
        let (goal, tolerance) = if k == last && model.target.is_circular() {
            (Goal::SmaKm(model.target.sma_km()), 0.5 * tol)
        } else {
            let goal_km = match (k == last, apsis) {
                (true, Apsis::Perigee) => model.target.perigee_alt_km,
                (true, Apsis::Apogee) => model.target.apogee_alt_km,
                (false, _) => achieved,
            };
            if (goal_km - h_burn).abs() < crate::campaign::CIRCULARISATION_BAND_KM && k != last {
                (Goal::SmaKm(sma_after), 0.5 * tol)
            } else {
                match apsis {
                    Apsis::Perigee => (Goal::PerigeeAltKm(goal_km), tol),
                    Apsis::Apogee => (Goal::ApogeeAltKm(goal_km), tol),
                }
            }
        };
        let request = TargetRequest {
            initial: state,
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
        records.push(PolishRecord {
            name: slot.name.clone(),
            goal: format!("{} {:.3}", goal.label(), goal.target()),
            duration_before_s: before_s,
            duration_after_s: after_s,
            status,
        });
        out.durations_s[k] = after_s;
        state = model.simulate_from(&out, k, &state)?;
    }
    Ok((records, Some(out)))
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
