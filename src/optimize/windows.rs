//! Operational windows (issue 23, item 3): when a burn may fire.
//!
//! ## Rules
//! The `[optimizer.windows]` table ([`crate::schema::optimizer::WindowsConfig`]) gives
//!
//! - a lighting rule: every instant of a burn in full sunlight (shadow function `nu = 1`,
//!   outside the penumbra) or every instant in the umbra (`nu = 0`), with `nu` the conical
//!   shadow function of [`crate::dynamics::srp::conical_shadow_fraction`] (Montenbruck &
//!   Gill sec. 3.4.2, GMAT's `ShadowState`) and the Sun of [`crate::bodies`];
//! - no-burn intervals `[start, end]` (a conjunction screening, an instrument campaign);
//! - quiet periods: no burn in the `hours` before a listed epoch, the interval
//!   `[epoch - hours, epoch]`.
//!
//! ## In the optimizer
//! The burn epochs are affine in the plan's variables ([`super::plan`]): with the burn's
//! reference apsis `t_a`, period `T`, offset `phi` and duration `d`, ignition is
//! `t_a + phi T - d/2` and cut-off `t_a + phi T + d/2`. When the seed places a burn it
//! samples the full-model trajectory over the half orbit either side of the apsis, finds
//! the allowed intervals there ([`Rules::allowed_intervals`]: the lit or dark arcs, edges
//! where the shadow's switching function crosses zero, minus the no-burn intervals) and
//! keeps the one that holds the burn nearest its apsis ([`Rules::burn_span`]); it takes
//! the first revolution where that is within `near_apsis_orbits` of the apsis, else,
//! after `look_ahead_revolutions` revolutions, the one where it is nearest (an offset
//! `phi` costs about `1 - cos(2 pi phi)` of the burn's delta-V; a revolution of waiting,
//! one orbit of drag). The span,
//! shrunk by `margin_s` at both ends, becomes two exact linear rows
//! `ignition >= start`, `cut-off <= end` ([`super::problem::CampaignModel::linear_constraints`]).
//! An apsis with no such interval is passed over: the burn moves to the next revolution,
//! a discrete choice the gradient steps never make.
//!
//! The margin absorbs what the optimizer's changes to earlier burns do to the shadow
//! edges (a few seconds per km of orbit change).
//!
//! ## Independent check
//! [`check_plan`] does not read those rows: it re-propagates the plan continuously from
//! the initial state, takes each burn's ignition and cut-off epochs as flown, evaluates
//! the shadow function at every second of every burn (and at both ends), and compares the
//! epochs with every interval, the least waits and the campaign window.

use hifitime::{Duration, Epoch};
use serde::{Deserialize, Serialize};

use super::plan::{seconds_between, Span};
use crate::constants::{R_EARTH_KM, R_SUN_KM};
use crate::dynamics::srp::{conical_shadow_fraction, conical_shadow_switches_rad};
use crate::propagate::{Propagator, ScheduledBurn};
use crate::schema::optimizer::{Forbidden, Lighting, WindowsConfig};
use crate::{Result, SpacecraftState};

/// Sampling step of the trajectory around an apsis when the seed looks for its window, s.
pub const SEED_SAMPLE_STEP_S: f64 = 10.0;
/// Sampling step of the shadow function along a flown burn in [`check_plan`], s.
pub const CHECK_SAMPLE_STEP_S: f64 = 1.0;

/// The rules of a problem, parsed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Rules {
    /// Lighting rule.
    pub lighting: Lighting,
    /// Margin of the optimizer's rows from every edge, s.
    pub margin_s: f64,
    /// No-burn intervals.
    pub forbidden: Vec<Forbidden>,
    /// Largest offset of a burn centre from its apsis, orbits (the optimizer's bound).
    pub max_offset_orbits: f64,
    /// The seed takes the first revolution that holds the burn this near its apsis, orbits.
    pub near_apsis_orbits: f64,
    /// Else, after this many revolutions that hold it at all, the nearest of them.
    pub look_ahead_revolutions: usize,
}

/// The shadow function `nu` at a geocentric EME2000 position and epoch.
pub fn shadow_fraction(epoch: Epoch, r_km: &nalgebra::Vector3<f64>) -> Result<f64> {
    let sun = crate::bodies::sun_eme2000_km(epoch)?;
    Ok(conical_shadow_fraction(r_km, &sun, R_SUN_KM, R_EARTH_KM))
}

impl Rules {
    /// The rules of `[optimizer.windows]`; `ctx` names the file.
    pub fn from_config(cfg: &WindowsConfig, max_offset_orbits: f64, ctx: &str) -> Result<Self> {
        Ok(Self {
            lighting: cfg.lighting,
            margin_s: cfg.margin_s,
            forbidden: cfg.forbidden(ctx)?,
            max_offset_orbits,
            near_apsis_orbits: cfg.near_apsis_orbits,
            look_ahead_revolutions: cfg.look_ahead_revolutions,
        })
    }

    /// True when no rule is set.
    pub fn is_empty(&self) -> bool {
        self.lighting == Lighting::Any && self.forbidden.is_empty()
    }

    /// The lighting rule's switching value at a state: positive where the rule allows a
    /// burn, negative where it forbids one, zero on the edge (the penumbra boundary
    /// `c - (a + b)` for `sunlit`, minus the umbra boundary `c - (b - a)` for `eclipse`).
    fn lighting_switch(&self, s: &SpacecraftState) -> Result<f64> {
        let sun = crate::bodies::sun_eme2000_km(s.epoch)?;
        let [penumbra, umbra] =
            conical_shadow_switches_rad(&s.position_km, &sun, R_SUN_KM, R_EARTH_KM);
        // The sunlit hemisphere is lit whatever the cone says (GMAT's shortcut agrees).
        let day_side = s.position_km.dot(&sun) > 0.0;
        Ok(match self.lighting {
            Lighting::Any => 1.0,
            Lighting::Sunlit if day_side => 1.0,
            Lighting::Sunlit => penumbra,
            Lighting::Eclipse if day_side => -1.0,
            Lighting::Eclipse => -umbra,
        })
    }

    /// The intervals of `[from, to]` in which the rules allow a burn, from `samples` of
    /// the trajectory covering it (time-ordered). Lighting edges lie where the switching
    /// function, interpolated linearly between samples, crosses zero.
    pub fn allowed_intervals(
        &self,
        samples: &[SpacecraftState],
        from: Epoch,
        to: Epoch,
    ) -> Result<Vec<Span>> {
        let mut lit: Vec<Span> = Vec::new();
        if self.lighting == Lighting::Any || samples.is_empty() {
            lit.push(Span {
                start: from,
                end: to,
            });
        } else {
            let values: Vec<f64> = samples
                .iter()
                .map(|s| self.lighting_switch(s))
                .collect::<Result<_>>()?;
            let mut open: Option<Epoch> = (values[0] > 0.0).then_some(samples[0].epoch);
            for i in 1..samples.len() {
                let (v0, v1) = (values[i - 1], values[i]);
                if (v0 > 0.0) == (v1 > 0.0) {
                    continue;
                }
                let dt = seconds_between(samples[i - 1].epoch, samples[i].epoch);
                let edge = samples[i - 1].epoch + Duration::from_seconds(dt * v0 / (v0 - v1));
                match open.take() {
                    Some(start) => lit.push(Span { start, end: edge }),
                    None => open = Some(edge),
                }
            }
            if let (Some(start), Some(last)) = (open, samples.last()) {
                lit.push(Span {
                    start,
                    end: last.epoch,
                });
            }
            for s in &mut lit {
                s.start = s.start.max(from);
                s.end = s.end.min(to);
            }
            lit.retain(|s| s.end > s.start);
        }
        Ok(subtract(&lit, &self.forbidden))
    }

    /// The span a burn of `duration_s` centred near the apsis at `apsis` (period
    /// `period_s`) must lie in: of the `intervals`, shrunk by the margin at both ends, the
    /// one that holds the burn with its centre nearest the apsis and within
    /// `max_offset_orbits` of it. Returns the shrunk span and that centre's offset,
    /// orbits; `None` when no interval can hold the burn.
    pub fn burn_span(
        &self,
        intervals: &[Span],
        apsis: Epoch,
        period_s: f64,
        duration_s: f64,
    ) -> Option<(Span, f64)> {
        let reach_s = self.max_offset_orbits * period_s;
        let mut best: Option<(f64, Span, f64)> = None;
        for iv in intervals {
            let span = Span {
                start: iv.start + Duration::from_seconds(self.margin_s),
                end: iv.end - Duration::from_seconds(self.margin_s),
            };
            // Centres that keep the burn inside the span, from the apsis, s.
            let lo = seconds_between(apsis, span.start) + 0.5 * duration_s;
            let hi = seconds_between(apsis, span.end) - 0.5 * duration_s;
            let (lo, hi) = (lo.max(-reach_s), hi.min(reach_s));
            if lo > hi {
                continue;
            }
            let centre_s = 0.0_f64.clamp(lo, hi);
            if best.as_ref().is_none_or(|(d, _, _)| centre_s.abs() < *d) {
                best = Some((centre_s.abs(), span, centre_s / period_s));
            }
        }
        best.map(|(_, span, phi)| (span, phi))
    }
}

/// `intervals` minus every forbidden interval (both sorted results).
pub fn subtract(intervals: &[Span], forbidden: &[Forbidden]) -> Vec<Span> {
    let mut out: Vec<Span> = intervals.to_vec();
    for f in forbidden {
        let mut next = Vec::with_capacity(out.len() + 1);
        for s in out {
            if f.end <= s.start || f.start >= s.end {
                next.push(s);
                continue;
            }
            if f.start > s.start {
                next.push(Span {
                    start: s.start,
                    end: f.start,
                });
            }
            if f.end < s.end {
                next.push(Span {
                    start: f.end,
                    end: s.end,
                });
            }
        }
        out = next;
    }
    out.sort_by_key(|s| s.start);
    out
}

/// Seconds by which the burn `[ignition, cutoff]` clears the interval `f` (negative: the
/// length of their overlap).
pub fn clearance_s(ignition: Epoch, cutoff: Epoch, f: &Forbidden) -> f64 {
    let before = seconds_between(cutoff, f.start);
    let after = seconds_between(f.end, ignition);
    if before >= 0.0 || after >= 0.0 {
        before.max(after)
    } else {
        // Overlap: minus its length.
        -seconds_between(ignition.max(f.start), cutoff.min(f.end))
    }
}

/// One burn of a plan against every rule, as flown.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BurnCompliance {
    /// Label.
    pub name: String,
    /// Ignition, UTC.
    pub ignition_utc: String,
    /// Cut-off, UTC.
    pub cutoff_utc: String,
    /// Smallest shadow function along the burn (1 = full sun).
    pub min_shadow_fraction: f64,
    /// Largest shadow function along the burn (0 = umbra).
    pub max_shadow_fraction: f64,
    /// Whether the lighting rule holds (`None`: no rule).
    pub lighting_ok: Option<bool>,
    /// Least clearance from the no-burn intervals, s (negative: overlap; `None`: none).
    pub interval_clearance_s: Option<f64>,
    /// Time since the previous cut-off, s (`None` for the first burn).
    pub wait_before_s: Option<f64>,
    /// The least wait the previous burn requires, s.
    pub wait_required_s: f64,
    /// Ignition at or after the campaign's earliest, cut-off at or before its latest.
    pub campaign_window_ok: bool,
    /// Every rule holds.
    pub compliant: bool,
}

/// What a plan is checked against besides the window rules.
#[derive(Debug, Clone, Copy)]
pub struct ScheduleRules<'a> {
    /// The window rules.
    pub rules: &'a Rules,
    /// Earliest ignition and latest cut-off.
    pub campaign: (Epoch, Epoch),
}

/// The independent check of the module docs: `burns` (as scheduled for flight, with their
/// labels and least waits after) flown from `initial` with `propagator`, every burn
/// sampled every [`CHECK_SAMPLE_STEP_S`].
pub fn check_plan(
    propagator: &Propagator,
    initial: &SpacecraftState,
    burns: &[(String, ScheduledBurn, f64)],
    rules: ScheduleRules<'_>,
) -> Result<Vec<BurnCompliance>> {
    let mut state = *initial;
    let mut out = Vec::with_capacity(burns.len());
    let mut prev: Option<(Epoch, f64)> = None;
    for (name, burn, wait_after_s) in burns {
        let ignition = burn.start;
        let cutoff = burn.start + Duration::from_seconds(burn.duration_s);
        let at_ignition = crate::orbit_measure::coast(propagator, &state, ignition)?;
        let run = propagator.propagate(
            &at_ignition,
            cutoff,
            std::slice::from_ref(burn),
            Some(CHECK_SAMPLE_STEP_S),
        )?;
        let mut nu_min = f64::INFINITY;
        let mut nu_max = f64::NEG_INFINITY;
        for s in &run.samples {
            let nu = shadow_fraction(s.epoch, &s.position_km)?;
            nu_min = nu_min.min(nu);
            nu_max = nu_max.max(nu);
        }
        let lighting_ok = match rules.rules.lighting {
            Lighting::Any => None,
            Lighting::Sunlit => Some(nu_min >= 1.0),
            Lighting::Eclipse => Some(nu_max <= 0.0),
        };
        let interval_clearance_s = rules
            .rules
            .forbidden
            .iter()
            .map(|f| clearance_s(ignition, cutoff, f))
            .reduce(f64::min);
        let (wait_before_s, wait_required_s) = match prev {
            Some((end, w)) => (Some(seconds_between(end, ignition)), w),
            None => (None, 0.0),
        };
        // A nanosecond of rounding in the epochs is not a breach.
        let tol_s = 1e-6;
        let campaign_window_ok = seconds_between(rules.campaign.0, ignition) >= -tol_s
            && seconds_between(cutoff, rules.campaign.1) >= -tol_s;
        let compliant = lighting_ok != Some(false)
            && interval_clearance_s.is_none_or(|c| c >= 0.0)
            && wait_before_s.is_none_or(|w| w >= wait_required_s - tol_s)
            && campaign_window_ok;
        out.push(BurnCompliance {
            name: name.clone(),
            ignition_utc: crate::time::format_iso_utc(ignition),
            cutoff_utc: crate::time::format_iso_utc(cutoff),
            min_shadow_fraction: nu_min,
            max_shadow_fraction: nu_max,
            lighting_ok,
            interval_clearance_s,
            wait_before_s,
            wait_required_s,
            campaign_window_ok,
            compliant,
        });
        prev = Some((cutoff, *wait_after_s));
        state = run.final_state;
    }
    Ok(out)
}

/// The compliance table, Markdown.
pub fn compliance_markdown(rows: &[BurnCompliance]) -> String {
    let mut s = String::from(
        "| burn | ignition (UTC) | cut-off (UTC) | shadow function min / max | lighting | no-burn clearance (s) | wait before / least (h) | campaign window | compliant |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    let yes_no = |b: bool| if b { "yes" } else { "**no**" };
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {:.4} / {:.4} | {} | {} | {} | {} | {} |\n",
            r.name,
            r.ignition_utc,
            r.cutoff_utc,
            r.min_shadow_fraction,
            r.max_shadow_fraction,
            r.lighting_ok.map_or("no rule", yes_no),
            r.interval_clearance_s
                .map_or("no interval".into(), |c| format!("{c:.1}")),
            r.wait_before_s.map_or("first burn".into(), |w| format!(
                "{:.3} / {:.3}",
                w / 3600.0,
                r.wait_required_s / 3600.0
            )),
            yes_no(r.campaign_window_ok),
            yes_no(r.compliant),
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(h: f64) -> Epoch {
        Epoch::from_gregorian_utc_hms(2022, 8, 7, 0, 0, 0) + Duration::from_seconds(3600.0 * h)
    }

    fn forbid(a: f64, b: f64) -> Forbidden {
        Forbidden {
            start: t(a),
            end: t(b),
            label: "test".into(),
        }
    }

    /// Interval algebra against epochs worked by hand: [0, 10] h minus [2, 3] h and
    /// [9, 12] h is [0, 2] and [3, 9] h.
    #[test]
    fn subtracting_no_burn_intervals_leaves_the_hand_computed_spans() {
        let out = subtract(
            &[Span {
                start: t(0.0),
                end: t(10.0),
            }],
            &[forbid(9.0, 12.0), forbid(2.0, 3.0)],
        );
        assert_eq!(
            out,
            vec![
                Span {
                    start: t(0.0),
                    end: t(2.0)
                },
                Span {
                    start: t(3.0),
                    end: t(9.0)
                }
            ]
        );
        // An interval covering everything leaves nothing.
        assert!(subtract(&out, &[forbid(-1.0, 11.0)]).is_empty());
    }

    /// Clearance by hand: a burn 1:00-1:30 clears [2, 3] h by 30 min, overlaps
    /// [1.25, 3] h by 15 min, and clears [0, 0.5] h by 30 min.
    #[test]
    fn clearance_is_the_gap_or_minus_the_overlap() {
        let (ig, co) = (t(1.0), t(1.5));
        assert!((clearance_s(ig, co, &forbid(2.0, 3.0)) - 1800.0).abs() < 1e-6);
        assert!((clearance_s(ig, co, &forbid(1.25, 3.0)) + 900.0).abs() < 1e-6);
        assert!((clearance_s(ig, co, &forbid(0.0, 0.5)) - 1800.0).abs() < 1e-6);
    }

    /// The span choice: a 100 s burn, apsis at 5 h, period 1.6 h, margin 30 s. With the
    /// apsis inside an allowed [4.5, 6] h the burn stays on the apsis; with the apsis in a
    /// no-burn gap up to 5.1 h the centre moves to 5.1 h + 30 s + 50 s; a gap wider than
    /// the quarter-orbit reach leaves no span.
    #[test]
    fn the_burn_moves_the_least_off_its_apsis() {
        let rules = Rules {
            margin_s: 30.0,
            max_offset_orbits: 0.25,
            ..Rules::default()
        };
        let period_s = 1.6 * 3600.0;
        let iv = [Span {
            start: t(4.5),
            end: t(6.0),
        }];
        let (span, phi) = rules.burn_span(&iv, t(5.0), period_s, 100.0).unwrap();
        assert_eq!(phi, 0.0);
        assert_eq!(span.start, t(4.5) + Duration::from_seconds(30.0));
        let iv = [
            Span {
                start: t(4.0),
                end: t(4.9),
            },
            Span {
                start: t(5.1),
                end: t(6.0),
            },
        ];
        let (_, phi) = rules.burn_span(&iv, t(5.0), period_s, 100.0).unwrap();
        let want = (0.1 * 3600.0 + 30.0 + 50.0) / period_s;
        // Both intervals hold the burn 0.1 h + 80 s from the apsis; the earlier is kept.
        assert!((phi.abs() - want).abs() < 1e-9, "{phi} vs {want}");
        let iv = [Span {
            start: t(5.5),
            end: t(7.0),
        }];
        assert!(rules.burn_span(&iv, t(5.0), period_s, 100.0).is_none());
    }
}
