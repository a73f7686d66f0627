//! The schedule search (issue 23, items 1 and 2): how many burns, of which types, in which
//! revolutions.
//!
//! The SCvx engine ([`super::run::optimize`]) moves each burn continuously within its own
//! revolution: fuel is periodic in a burn's epoch with a minimum near every apsis, so a
//! gradient step must never jump revolutions (design notes, "Epochs"). The discrete
//! choices sit outside it, as a small enumeration with the SCvx run inside each:
//!
//! 1. **Templates** ([`alternatives`]). The problem's template comes first. With
//!    `[optimizer.schedule]` burn limits (`min_burns`, `max_burns`, `burn_types`), every
//!    sequence of the allowed types after the template's calibration burns, of every
//!    allowed length, whose apsidal goals can reach the target is added. Goals split each
//!    apsis' change equally over the burns that move it, a perigee raise going at most to
//!    the current apogee (beyond it the burn's label would no longer hold); the goals only
//!    seed the run, whose target is the final orbit. The least waits: calibration burns
//!    keep their template waits; the first goal burn of a sequence with more than one
//!    waits `intermediate_wait_s` (the intermediate orbit where the team evaluates
//!    progress); the others the checkout interval.
//! 2. **Revolutions.** Each burn is placed by the seed ([`super::seed::impulsive_seed`]) at
//!    the first apsis of its type at least its predecessor's least wait after that cut-off
//!    and inside its operational windows ([`super::windows`]): the least-wait revolution.
//!    With `revolution_search = R` the best template is then searched coordinate-wise:
//!    for each burn in turn, `1..=R` further revolutions are tried (later burns moving
//!    with it as their waits require), each with a whole SCvx run, and a change is kept
//!    when it lowers the fuel of a converged run.
//!
//! A run counts when it converged; among those the least fuel wins (the ranking of
//! [`super::multistart`]). Every alternative tried is reported with its fuel, margin and
//! campaign length ([`Alternative`]).

use serde::{Deserialize, Serialize};

use super::multistart::{optimize_multistart, StartSummary};
use super::run::Optimized;
use super::seed::{Template, TemplateBurn};
use super::status::status_name;
use super::Setup;
use crate::orbit_measure::Apsis;
use crate::orbit_measure::MeanApsides;
use crate::propulsion::burn::BurnType;
use crate::schema::campaign::{burn_type_code, controlled_apsis};
use crate::scp::ScpStatus;
use crate::{ApsisError, Result};

/// Most alternatives an enumeration may produce (each is a whole optimization).
pub const MAX_ALTERNATIVES: usize = 12;
/// An apsis change below this is no change, km.
const NO_CHANGE_KM: f64 = 0.05;

/// One alternative tried.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Alternative {
    /// What it is (`template`, `4 burns`, `revolution +1 for burn 3`).
    pub label: String,
    /// The burn types in order, e.g. `PR PR AR PR`.
    pub types: String,
    /// Number of burns.
    pub burns: usize,
    /// Revolutions passed over per burn, beyond the least-wait one.
    pub extra_revolutions: Vec<u32>,
    /// How the run ended (`converged`, ... or `failed`).
    pub status: String,
    /// Fuel, kg.
    pub fuel_kg: Option<f64>,
    /// End-of-life margin (full model), kg.
    pub margin_kg: Option<f64>,
    /// First ignition to last cut-off, days.
    pub campaign_length_days: Option<f64>,
    /// The alternative kept.
    pub chosen: bool,
    /// Why it failed, if it did.
    pub note: Option<String>,
}

/// The result of the search: the chosen setup (template) and run, and every alternative.
pub struct Searched {
    /// The setup of the chosen alternative.
    pub setup: Setup,
    /// Its optimization.
    pub opt: Optimized,
    /// Its starts.
    pub starts: Vec<StartSummary>,
    /// Every alternative tried, in order.
    pub alternatives: Vec<Alternative>,
}

/// The schedule part of the optimize report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScheduleSummary {
    /// Every alternative tried (one row, the template, without a search).
    pub alternatives: Vec<Alternative>,
    /// The rules the plan was checked against, in words.
    pub rules: Vec<String>,
    /// Each burn of the final plan against every rule, as flown ([`super::windows::check_plan`]).
    pub compliance: Vec<super::windows::BurnCompliance>,
    /// Every burn complies.
    pub compliant: bool,
}

/// The rules of a setup, in words.
pub fn rule_lines(setup: &Setup) -> Vec<String> {
    let m = &setup.model;
    let mut out = vec![format!(
        "campaign window: first ignition at or after {}, last cut-off at or before {}",
        crate::time::format_iso_utc(m.window_start),
        crate::time::format_iso_utc(m.window_end)
    )];
    let waits: Vec<String> = setup
        .template
        .burns
        .iter()
        .map(|b| format!("{} {:.0} s", b.name, b.wait_after_s.unwrap_or(m.checkout_s)))
        .collect();
    out.push(format!(
        "least wait after each burn of the template: {}",
        waits.join(", ")
    ));
    let w = &m.windows;
    match w.lighting {
        crate::schema::optimizer::Lighting::Any => {}
        crate::schema::optimizer::Lighting::Sunlit => out.push(
            "lighting: every instant of every burn in full sunlight (shadow function 1)".into(),
        ),
        crate::schema::optimizer::Lighting::Eclipse => out
            .push("lighting: every instant of every burn in the umbra (shadow function 0)".into()),
    }
    for f in &w.forbidden {
        out.push(format!(
            "no burn from {} to {} ({})",
            crate::time::format_iso_utc(f.start),
            crate::time::format_iso_utc(f.end),
            f.label
        ));
    }
    if !w.is_empty() {
        out.push(format!(
            "the optimizer keeps {} s from every window edge; the check below uses none",
            w.margin_s
        ));
    }
    out
}

/// The independent check of `plan` ([`super::windows::check_plan`]) under the rules of `setup`.
pub fn check(
    setup: &Setup,
    plan: &super::plan::Plan,
) -> Result<Vec<super::windows::BurnCompliance>> {
    let m = &setup.model;
    let burns: Vec<(String, crate::propagate::ScheduledBurn, f64)> = (0..plan.len())
        .filter(|&k| plan.durations_s[k] > 0.0)
        .map(|k| {
            (
                plan.slots[k].name.clone(),
                crate::propagate::ScheduledBurn {
                    start: plan.ignition(k),
                    duration_s: plan.duration_exact_s(k),
                    source: m.source(&plan.slots[k]),
                },
                plan.slots[k].wait_after_s,
            )
        })
        .collect();
    super::windows::check_plan(
        &m.propagator,
        &m.initial,
        &burns,
        super::windows::ScheduleRules {
            rules: &m.windows,
            campaign: (m.window_start, m.window_end),
        },
    )
}

/// The schedule section of the report, Markdown.
pub fn summary_markdown(s: &ScheduleSummary) -> String {
    let mut out = String::from("## Schedule\n\n");
    if s.alternatives.len() > 1 {
        out.push_str("Alternatives tried (each a whole optimization; the least fuel of the converged ones is kept):\n\n");
        out.push_str(&alternatives_markdown(&s.alternatives));
        out.push('\n');
    }
    out.push_str("Rules:\n\n");
    for r in &s.rules {
        out.push_str(&format!("- {r}\n"));
    }
    out.push_str(&format!(
        "\nEach burn as flown (re-propagated from the initial state, shadow function every {} s along the burn; not the optimizer's rows): {}.\n\n",
        super::windows::CHECK_SAMPLE_STEP_S,
        if s.compliant { "every burn complies" } else { "**a burn breaks a rule**" }
    ));
    out.push_str(&super::windows::compliance_markdown(&s.compliance));
    out
}

/// Whether `[optimizer.schedule]` asks for more than the template.
pub fn searches(setup: &Setup) -> bool {
    let s = &setup.config.schedule;
    s.revolution_search > 0
        || s.min_burns.is_some()
        || s.max_burns.is_some()
        || s.burn_types.is_some()
}

fn raises(t: BurnType) -> bool {
    matches!(t, BurnType::PeriapsisRaise | BurnType::ApoapsisRaise)
}

/// The goals of a goal-burn sequence from `start` to `target` (module docs, step 1), or
/// `None` if the sequence cannot reach the target with every burn doing what its type
/// says.
pub fn sequence_goals(
    types: &[BurnType],
    start: &MeanApsides,
    target: &MeanApsides,
) -> Option<Vec<f64>> {
    let (mut p, mut a) = (start.perigee_alt_km, start.apogee_alt_km);
    let count = |apsis: Apsis, from: usize| {
        types[from..]
            .iter()
            .filter(|t| controlled_apsis(**t) == apsis)
            .count()
    };
    let mut goals = Vec::with_capacity(types.len());
    for (i, &t) in types.iter().enumerate() {
        let apsis = controlled_apsis(t);
        let left = count(apsis, i) as f64;
        let (now, want) = match apsis {
            Apsis::Perigee => (p, target.perigee_alt_km),
            Apsis::Apogee => (a, target.apogee_alt_km),
        };
        let mut goal = now + (want - now) / left;
        if apsis == Apsis::Perigee && raises(t) {
            goal = goal.min(a);
        }
        if apsis == Apsis::Apogee && !raises(t) {
            goal = goal.max(p);
        }
        let moved = goal - now;
        let right_way = if raises(t) {
            moved > NO_CHANGE_KM
        } else {
            moved < -NO_CHANGE_KM
        };
        if !right_way {
            return None;
        }
        match apsis {
            Apsis::Perigee => p = goal,
            Apsis::Apogee => a = goal,
        }
        if p > a + NO_CHANGE_KM {
            return None;
        }
        goals.push(goal);
    }
    let reached = (p - target.perigee_alt_km).abs() <= NO_CHANGE_KM
        && (a - target.apogee_alt_km).abs() <= NO_CHANGE_KM;
    reached.then_some(goals)
}

/// The burn types the search combines: `[optimizer.schedule] burn_types`, else the
/// template's goal burns' types, each once in the order first met.
fn candidate_types(burn_types: Option<&[BurnType]>, goal_burns: &[&TemplateBurn]) -> Vec<BurnType> {
    let mut types: Vec<BurnType> = match burn_types {
        Some(t) => t.to_vec(),
        None => goal_burns.iter().map(|b| b.burn_type).collect(),
    };
    types.dedup();
    let mut unique = Vec::new();
    for t in types {
        if !unique.contains(&t) {
            unique.push(t);
        }
    }
    unique
}

/// What makes two templates the same search candidate: each burn's type code and goal
/// (to 0.01 km).
fn template_key(t: &Template) -> Vec<(String, Option<i64>)> {
    t.burns
        .iter()
        .map(|b| {
            (
                burn_type_code(b.burn_type).to_string(),
                b.goal_alt_km.map(|g| (g * 100.0).round() as i64),
            )
        })
        .collect()
}

/// Sequence number `code` of the `n_goal` burn types drawn from `unique`: the digits of
/// `code` in base `|unique|`, least significant first.
fn nth_sequence(code: usize, n_goal: usize, unique: &[BurnType]) -> Vec<BurnType> {
    let mut c = code;
    (0..n_goal)
        .map(|_| {
            let t = unique[c % unique.len()];
            c /= unique.len();
            t
        })
        .collect()
}

/// The alternative template of the goal-burn sequence `seq` with goals `goals` after
/// the template's calibration burns: burns named `burn 1...` in order, the first goal
/// burn of several waiting `intermediate_wait_s`.
fn alternative_template(
    calibration: &[&TemplateBurn],
    seq: &[BurnType],
    goals: &[f64],
    intermediate_wait_s: Option<f64>,
) -> Template {
    let n_goal = seq.len();
    let mut burns: Vec<TemplateBurn> = calibration.iter().map(|b| (*b).clone()).collect();
    for (i, (&t, &g)) in seq.iter().zip(goals).enumerate() {
        burns.push(TemplateBurn {
            name: String::new(),
            burn_type: t,
            calibration_duration_s: None,
            goal_alt_km: Some(g),
            wait_after_s: if i == 0 && n_goal > 1 {
                intermediate_wait_s
            } else {
                None
            },
            extra_revolutions: 0,
        });
    }
    for (i, b) in burns.iter_mut().enumerate() {
        b.name = format!("burn {}", i + 1);
    }
    Template {
        source: format!(
            "alternative: {} calibration + {}",
            calibration.len(),
            seq.iter()
                .zip(goals)
                .map(|(t, g)| format!("{} to {g:.1} km", burn_type_code(*t)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        burns,
    }
}

/// The templates of step 1 of the module docs: the problem's template first, then every
/// other valid sequence. `checkout_s` is the default wait; `ctx` names the file.
pub fn alternatives(setup: &Setup, start: &MeanApsides, ctx: &str) -> Result<Vec<Template>> {
    let template = &setup.template;
    let sched = &setup.config.schedule;
    let mut out = vec![template.clone()];
    if sched.min_burns.is_none() && sched.max_burns.is_none() && sched.burn_types.is_none() {
        return Ok(out);
    }
    let calibration: Vec<&TemplateBurn> = template
        .burns
        .iter()
        .filter(|b| b.calibration_duration_s.is_some())
        .collect();
    let goal_burns: Vec<&TemplateBurn> = template
        .burns
        .iter()
        .filter(|b| b.calibration_duration_s.is_none())
        .collect();
    let unique = candidate_types(sched.burn_types.as_deref(), &goal_burns);
    let n_template = template.burns.len();
    let lo = sched.min_burns.unwrap_or(n_template);
    let hi = sched.max_burns.unwrap_or(n_template);
    let target = MeanApsides {
        perigee_alt_km: setup.model.target.perigee_alt_km,
        apogee_alt_km: setup.model.target.apogee_alt_km,
    };
    let intermediate_wait_s = sched.intermediate_wait_s.or_else(|| {
        goal_burns
            .first()
            .filter(|_| goal_burns.len() > 1)
            .and_then(|b| b.wait_after_s)
    });
    let key = template_key;
    let mut seen = vec![key(template)];
    for n in lo.max(calibration.len() + 1)..=hi {
        let n_goal = n - calibration.len();
        // Every sequence of n_goal types: a number in base |types|.
        let combos = unique
            .len()
            .checked_pow(n_goal as u32)
            .unwrap_or(usize::MAX);
        if combos > 1 << 16 {
            return Err(ApsisError::invalid(
                ctx,
                "optimizer.schedule.max_burns",
                hi,
                "too many burn sequences to enumerate: narrow burn_types or max_burns",
            ));
        }
        for code in 0..combos {
            let seq = nth_sequence(code, n_goal, &unique);
            let Some(goals) = sequence_goals(&seq, start, &target) else {
                continue;
            };
            let t = alternative_template(&calibration, &seq, &goals, intermediate_wait_s);
            let k = key(&t);
            if !seen.contains(&k) {
                seen.push(k);
                out.push(t);
            }
        }
    }
    if out.len() > MAX_ALTERNATIVES {
        return Err(ApsisError::invalid(
            ctx,
            "optimizer.schedule.max_burns",
            hi,
            format!(
                "{} burn sequences, more than the {MAX_ALTERNATIVES} the search runs: narrow burn_types, min_burns or max_burns",
                out.len()
            ),
        ));
    }
    Ok(out)
}

fn types_of(t: &Template) -> String {
    t.burns
        .iter()
        .map(|b| burn_type_code(b.burn_type))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Rank of a run, least first: converged before not, then fuel.
fn rank(o: &Optimized) -> (bool, f64) {
    super::multistart::rank(
        matches!(o.status, ScpStatus::Converged),
        o.run.total_fuel_kg,
        o.outcome.max_violation,
    )
}

/// A setup with its optimization and starts.
type Run = (Setup, Optimized, Vec<StartSummary>);

/// One optimization of `template`, recorded as an alternative.
fn try_one(
    setup: &Setup,
    template: &Template,
    label: String,
) -> Result<(Alternative, Option<Run>)> {
    let mut s = setup.clone();
    s.template = template.clone();
    let record = |status: String, note: Option<String>| Alternative {
        label: label.clone(),
        types: types_of(template),
        burns: template.burns.len(),
        extra_revolutions: template.burns.iter().map(|b| b.extra_revolutions).collect(),
        status,
        fuel_kg: None,
        margin_kg: None,
        campaign_length_days: None,
        chosen: false,
        note,
    };
    setup.observer.emit(&super::progress::Event::Phase(format!(
        "schedule: {label}: {}",
        types_of(template)
    )));
    let run = s.seed().and_then(|seed| optimize_multistart(&s, &seed));
    match run {
        Ok((opt, starts)) => {
            let mut a = record(status_name(&opt.status).to_string(), None);
            a.fuel_kg = Some(opt.run.total_fuel_kg);
            a.margin_kg = Some(opt.eol.margin_kg);
            a.campaign_length_days = Some(opt.run.campaign_length_s / 86400.0);
            Ok((a, Some((s, opt, starts))))
        }
        // A sequence that cannot be placed (no window, no revolution) is an alternative
        // that failed, not a failed search; bad input stays an error.
        Err(e @ ApsisError::InvalidInput { .. }) if template != &setup.template => {
            Ok((record("failed".into(), Some(e.to_string())), None))
        }
        Err(e) => Err(e),
    }
}

/// The search of the module docs.
pub fn search(setup: &Setup) -> Result<Searched> {
    let ctx = setup.problem.source_path.display().to_string();
    let start = MeanApsides::point(&setup.model.initial)?;
    let templates = alternatives(setup, &start, &ctx)?;
    let mut tried = Vec::new();
    let mut best: Option<(usize, Template, Run)> = None;
    for (i, t) in templates.iter().enumerate() {
        let label = if i == 0 {
            "template".to_string()
        } else {
            format!("{} burns", t.burns.len())
        };
        let (a, run) = try_one(setup, t, label)?;
        tried.push(a);
        if let Some(r) = run {
            if best
                .as_ref()
                .is_none_or(|(_, _, b)| rank(&r.1) < rank(&b.1))
            {
                best = Some((tried.len() - 1, t.clone(), r));
            }
        }
    }
    let (mut index, mut template, mut chosen) = best.ok_or_else(|| {
        ApsisError::Numerical("schedule search: no alternative could be optimized".into())
    })?;
    // Revolutions, coordinate-wise, on the best template.
    let r_max = setup.config.schedule.revolution_search;
    if r_max > 0 {
        for k in 0..template.burns.len() {
            for j in 1..=r_max {
                let mut t = template.clone();
                t.burns[k].extra_revolutions += j;
                let label = format!("{}: revolution +{j}", t.burns[k].name);
                let (a, run) = try_one(setup, &t, label)?;
                tried.push(a);
                if let Some(r) = run {
                    if rank(&r.1) < rank(&chosen.1) {
                        index = tried.len() - 1;
                        chosen = r;
                        template = t;
                        break;
                    }
                }
            }
        }
    }
    tried[index].chosen = true;
    let (setup, opt, starts) = chosen;
    Ok(Searched {
        setup,
        opt,
        starts,
        alternatives: tried,
    })
}

/// The alternatives table, Markdown.
pub fn alternatives_markdown(rows: &[Alternative]) -> String {
    let mut s = String::from(
        "| alternative | burns | types | extra revolutions | status | fuel (kg) | EOL margin (kg) | campaign (days) | kept |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    let num = |x: Option<f64>, d: usize| x.map_or("-".to_string(), |v| format!("{v:.d$}"));
    for a in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {:?} | {}{} | {} | {} | {} | {} |\n",
            a.label,
            a.burns,
            a.types,
            a.extra_revolutions,
            a.status,
            a.note
                .as_deref()
                .map_or(String::new(), |n| format!(": {n}")),
            num(a.fuel_kg, 4),
            num(a.margin_kg, 3),
            num(a.campaign_length_days, 3),
            if a.chosen { "**yes**" } else { "" },
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn orbit(p: f64, a: f64) -> MeanApsides {
        MeanApsides {
            perigee_alt_km: p,
            apogee_alt_km: a,
        }
    }

    /// Every sequence once: with 2 types and 3 burns the 8 codes are the binary digits of
    /// 0..8, least significant first; the types are deduplicated in order.
    #[test]
    fn sequences_enumerate_the_digits_of_their_code() {
        use BurnType::{ApoapsisRaise as AR, PeriapsisLower as PL, PeriapsisRaise as PR};
        assert_eq!(nth_sequence(0, 3, &[PR, AR]), [PR, PR, PR]);
        assert_eq!(nth_sequence(1, 3, &[PR, AR]), [AR, PR, PR]);
        assert_eq!(nth_sequence(6, 3, &[PR, AR]), [PR, AR, AR]);
        assert_eq!(nth_sequence(5, 2, &[PR, AR, PL]), [PL, AR]);
        let all: std::collections::BTreeSet<String> = (0..8)
            .map(|c| format!("{:?}", nth_sequence(c, 3, &[PR, AR])))
            .collect();
        assert_eq!(all.len(), 8);
        assert_eq!(
            candidate_types(Some(&[PR, PR, AR, PR, PL]), &[]),
            [PR, AR, PL]
        );
    }

    /// Goals worked by hand for Table 2's start and target (506 x 526 to 563 x 563 km):
    /// AR then PR goes straight there; PR first can only circularise at 526 km; AR, PR, PR
    /// splits the perigee's 57 km in two (534.5 km).
    #[test]
    fn sequence_goals_follow_the_apsis_rules() {
        use BurnType::{ApoapsisRaise as AR, PeriapsisRaise as PR};
        let (s, t) = (orbit(506.0, 526.0), orbit(563.0, 563.0));
        assert_eq!(sequence_goals(&[AR, PR], &s, &t), Some(vec![563.0, 563.0]));
        assert_eq!(sequence_goals(&[PR, AR], &s, &t), None);
        assert_eq!(
            sequence_goals(&[PR, AR, PR], &s, &t),
            Some(vec![526.0, 563.0, 563.0])
        );
        assert_eq!(
            sequence_goals(&[AR, PR, PR], &s, &t),
            Some(vec![563.0, 534.5, 563.0])
        );
        assert_eq!(sequence_goals(&[AR, PR, AR], &s, &t), None);
        assert_eq!(sequence_goals(&[PR, PR], &s, &t), None);
    }
}
