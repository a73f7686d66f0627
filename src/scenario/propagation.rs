//! The `apsis propagate` flight: the problem's initial state flown to the end of its
//! `[propagate]` span with the OPM's own maneuvers (`initial_state.opm_maneuvers =
//! "execute"`), and the data the command reports ([`PropagateReport`]; its Markdown,
//! CSV and review report are rendered in [`crate::report::propagate`]).

use std::path::PathBuf;
use std::sync::Arc;

use hifitime::{Duration, Epoch};
use nalgebra::Vector3;
use serde::Serialize;

use crate::constants::MU_EARTH_KM3S2;
use crate::elements::kepler::KeplerianElements;
use crate::elements::mean::mean_elements;
use crate::formats::opm::{ManeuverFrame, OpmManeuver};
use crate::propagate::{Propagation, Propagator, ScheduledBurn, ThrustSample, ThrustSource};
use crate::propulsion::burn::{LocalFrame, ThrustDirection};
use crate::schema::problem::{Problem, PropagateConfig};
use crate::time::{format_iso_utc, parse_epoch};
use crate::{ApsisError, Result, SpacecraftState};

/// Semi-major axis and eccentricity, with perigee and apogee altitudes.
#[derive(Debug, Clone, Serialize)]
pub struct ElementSummary {
    /// Semi-major axis, km.
    pub sma_km: f64,
    /// Eccentricity.
    pub ecc: f64,
    /// Inclination, deg.
    pub inc_deg: f64,
    /// Perigee altitude above the equatorial radius, km.
    pub perigee_alt_km: f64,
    /// Apogee altitude above the equatorial radius, km.
    pub apogee_alt_km: f64,
}

/// A state with its osculating and Brouwer-Lyddane mean elements.
#[derive(Debug, Clone, Serialize)]
pub struct StateReport {
    /// Epoch, UTC ISO 8601.
    pub epoch_utc: String,
    /// Position in EME2000, km.
    pub position_km: [f64; 3],
    /// Velocity in EME2000, km/s.
    pub velocity_kms: [f64; 3],
    /// Frame of the state.
    pub frame: &'static str,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Osculating elements.
    pub osculating: ElementSummary,
    /// Brouwer-Lyddane mean elements (J2 short-period terms removed).
    pub mean: ElementSummary,
}

impl StateReport {
    /// Elements of a state.
    pub fn of(s: &SpacecraftState) -> Result<Self> {
        let k = KeplerianElements::from_cartesian(&s.position_km, &s.velocity_kms, MU_EARTH_KM3S2)?;
        let m = mean_elements(&s.position_km, &s.velocity_kms)?;
        Ok(Self {
            epoch_utc: format_iso_utc(s.epoch),
            position_km: s.position_km.into(),
            velocity_kms: s.velocity_kms.into(),
            frame: "EME2000",
            mass_kg: s.mass_kg,
            osculating: ElementSummary {
                sma_km: k.sma_km,
                ecc: k.ecc,
                inc_deg: k.inc_rad.to_degrees(),
                perigee_alt_km: k.perigee_altitude_km(),
                apogee_alt_km: k.apogee_altitude_km(),
            },
            mean: ElementSummary {
                sma_km: m.sma_km,
                ecc: m.ecc,
                inc_deg: m.inc_rad.to_degrees(),
                perigee_alt_km: m.perigee_altitude_km(),
                apogee_alt_km: m.apogee_altitude_km(),
            },
        })
    }
}

/// What `apsis propagate` reports.
#[derive(Debug, Clone, Serialize)]
pub struct PropagateReport {
    /// Problem name.
    pub problem: String,
    /// Initial state.
    pub initial: StateReport,
    /// Final state.
    pub final_: StateReport,
    /// Force models used.
    pub force_models: Vec<String>,
    /// Right-hand-side evaluations.
    pub force_evaluations: u64,
    /// Integrator steps (accepted).
    pub steps: u64,
    /// Wall-clock time of the propagation, s (in the run log, not in the results:
    /// they stay byte for byte the same when re-run).
    pub run_time_s: f64,
    /// The models in words ([`crate::scenario::models_in_use`]).
    pub models: Vec<String>,
    /// Files written.
    pub files: Vec<PathBuf>,
    /// Data files read.
    pub data_files: Vec<PathBuf>,
    /// The OPM maneuvers flown (`initial_state.opm_maneuvers = "execute"`).
    pub maneuvers: Vec<ManeuverReport>,
}

/// One OPM maneuver as flown.
#[derive(Debug, Clone, Serialize)]
pub struct ManeuverReport {
    /// Ignition, UTC.
    pub ignition_utc: String,
    /// Duration, s (0: impulsive).
    pub duration_s: f64,
    /// The OPM's delta-V magnitude, m/s.
    #[serde(rename = "delta_v_ms")]
    pub delta_v_m_s: f64,
    /// Delta-V the propagator integrated (`int |F/m| dt`; the OPM's for an impulse), m/s.
    #[serde(rename = "executed_delta_v_ms")]
    pub executed_delta_v_m_s: f64,
    /// Mass at ignition and after, kg.
    pub mass_before_kg: f64,
    /// Mass after, kg.
    pub mass_after_kg: f64,
}

impl ManeuverReport {
    /// The report of `m`, flown with `executed_delta_v_m_s` from `before_kg` to `after_kg`.
    pub(crate) fn of(
        m: &OpmManeuver,
        executed_delta_v_m_s: f64,
        before_kg: f64,
        after_kg: f64,
    ) -> Self {
        Self {
            ignition_utc: format_iso_utc(m.epoch_ignition),
            duration_s: m.duration_s,
            delta_v_m_s: m.dv_kms.norm() * 1e3,
            executed_delta_v_m_s,
            mass_before_kg: before_kg,
            mass_after_kg: after_kg,
        }
    }
}

impl Serialize for FinalKey<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let r = self.0;
        let mut m = s.serialize_map(None)?;
        m.serialize_entry("problem", &r.problem)?;
        m.serialize_entry("initial", &r.initial)?;
        m.serialize_entry("final", &r.final_)?;
        m.serialize_entry("force_models", &r.force_models)?;
        m.serialize_entry("force_evaluations", &r.force_evaluations)?;
        m.serialize_entry("steps", &r.steps)?;
        m.serialize_entry("files", &r.files)?;
        m.serialize_entry("data_files", &r.data_files)?;
        if !r.maneuvers.is_empty() {
            m.serialize_entry("maneuvers", &r.maneuvers)?;
        }
        m.end()
    }
}

/// JSON view of a [`PropagateReport`] with the key `final` (a Rust keyword).
pub struct FinalKey<'a>(pub &'a PropagateReport);

impl PropagateReport {
    /// The JSON document printed by `--format json`.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(&FinalKey(self))
            .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }
}

/// An OPM maneuver of finite duration flown as a burn (CCSDS 502.0-B-3, 3.2.4):
/// a fixed direction of its frame (`RSW` and `TNW` rotate with the orbit along the
/// burn, as GMAT flies a VNB burn), constant mass flow `|dm| / T`, and constant
/// thrust `F = c |dm| / T` with the exhaust speed `c = |dv| / ln(m0 / m1)` from the
/// rocket equation, so the burn delivers exactly the OPM's `|dv|` of acceleration
/// integral and spends its `MAN_DELTA_MASS`. With no mass given (`MAN_DELTA_MASS =
/// 0`) the acceleration is the constant `|dv| / T`.
#[derive(Debug)]
struct OpmManeuverThrust {
    direction: ThrustDirection,
    /// Constant thrust, N (a mass is spent), else none.
    force_n: Option<f64>,
    /// Constant acceleration, km/s^2 (no mass spent).
    acceleration_kms2: f64,
    mass_flow_kg_s: f64,
}

impl ThrustSource for OpmManeuverThrust {
    fn thrust(&self, _epoch: Epoch, state: &SpacecraftState) -> Result<ThrustSample> {
        let u = self
            .direction
            .to_eme2000(&state.position_km, &state.velocity_kms)?;
        // N / kg is m/s^2; km/s^2 is 1e-3 of it.
        let a_kms2 = match self.force_n {
            Some(f) => f / state.mass_kg * 1e-3,
            None => self.acceleration_kms2,
        };
        Ok(ThrustSample {
            acceleration_kms2: u * a_kms2,
            mass_flow_kg_s: self.mass_flow_kg_s,
            thrust_per_jet_n: 0.0,
        })
    }
}

/// The OPM maneuver's delta-V as a direction of apsis' local frames: `TNW`
/// `(T, N, W)` is VNB `(T, W, -N)`, `RSW` is RIC, `EME2000` inertial.
fn maneuver_direction(m: &OpmManeuver) -> Result<ThrustDirection> {
    let d = m.dv_kms;
    match m.ref_frame {
        ManeuverFrame::Tnw => ThrustDirection::new(LocalFrame::Vnb, Vector3::new(d.x, d.z, -d.y)),
        ManeuverFrame::Rsw => ThrustDirection::new(LocalFrame::Ric, d),
        ManeuverFrame::Eme2000 => ThrustDirection::new(LocalFrame::Inertial, d),
    }
}

/// The end of the problem's `[propagate]` span (`end_epoch`, or `duration_s` after the
/// initial epoch), with the table; refused when the table is missing or the end
/// precedes the initial epoch.
pub fn propagate_span(problem: &Problem) -> Result<(&PropagateConfig, Epoch)> {
    let ctx = problem.source_path.display().to_string();
    let cfg = problem.propagate.as_ref().ok_or_else(|| {
        ApsisError::invalid(
            &ctx,
            "propagate",
            "missing",
            "`apsis propagate` needs a [propagate] table with end_epoch or duration_s",
        )
    })?;
    let t0 = parse_epoch(&problem.initial_state.epoch)?;
    let end = match (&cfg.end_epoch, cfg.duration_s) {
        (Some(e), _) => parse_epoch(e)?,
        (None, Some(d)) => t0 + Duration::from_seconds(d),
        (None, None) => unreachable_config(&ctx)?,
    };
    if end < t0 {
        return Err(ApsisError::invalid(
            &ctx,
            "propagate.end_epoch",
            format_iso_utc(end),
            "precedes the initial epoch",
        ));
    }
    Ok((cfg, end))
}

fn unreachable_config<T>(ctx: &str) -> Result<T> {
    Err(ApsisError::invalid(
        ctx,
        "propagate",
        "end",
        "give end_epoch or duration_s",
    ))
}

/// Propagate from `initial` to `end` flying the OPM's maneuvers: finite ones as
/// [`OpmManeuverThrust`] burns, impulsive ones (`MAN_DURATION = 0`) as a jump of the
/// velocity and mass at their epoch, between which the propagation restarts (the
/// ephemeris then holds the post-maneuver state at that epoch, and its grid restarts
/// there). Maneuvers must lie inside the span and must not overlap. `ctx` names the
/// problem file in errors.
pub fn propagate_with_opm_maneuvers(
    ctx: &str,
    prop: &Propagator,
    initial: &SpacecraftState,
    end: Epoch,
    maneuvers: &[OpmManeuver],
    output_step_s: f64,
) -> Result<(Propagation, Vec<ManeuverReport>)> {
    if maneuvers.is_empty() {
        return Ok((
            prop.propagate(initial, end, &[], Some(output_step_s))?,
            Vec::new(),
        ));
    }
    let plan = maneuver_plan(ctx, initial, end, maneuvers)?;
    // Legs between impulsive maneuvers, each with its finite burns.
    let mut state = *initial;
    let mut legs = Legs {
        samples: Vec::new(),
        stats: Default::default(),
        reports: Vec::new(),
    };
    let mut reports = Vec::with_capacity(plan.len());
    let mut pending: Vec<ScheduledBurn> = Vec::new();
    let mut finite_reports: Vec<(usize, &OpmManeuver, f64, f64)> = Vec::new();
    for (k, (m, before, after)) in plan.into_iter().enumerate() {
        let direction = maneuver_direction(m)?;
        if m.duration_s > 0.0 {
            pending.push(finite_burn(m, direction, before, after));
            finite_reports.push((k, m, before, after));
        } else {
            legs.fly(
                prop,
                m.epoch_ignition,
                output_step_s,
                &mut state,
                &mut pending,
                &mut finite_reports,
            )?;
            legs.impulse(k, m, &direction, before, after, &mut state)?;
        }
    }
    legs.fly(
        prop,
        end,
        output_step_s,
        &mut state,
        &mut pending,
        &mut finite_reports,
    )?;
    legs.reports.sort_by_key(|(k, _)| *k);
    reports.extend(legs.reports.into_iter().map(|(_, r)| r));
    Ok((
        Propagation {
            final_state: state,
            samples: legs.samples,
            burns: Vec::new(),
            stats: legs.stats,
        },
        reports,
    ))
}

/// Check the span and order of the maneuvers, and fix each one's ignition mass: each
/// maneuver with its mass before and after, kg. A maneuver must start at or after the
/// state epoch (or the previous maneuver's end), end by `end`, and leave a positive mass.
fn maneuver_plan<'a>(
    ctx: &str,
    initial: &SpacecraftState,
    end: Epoch,
    maneuvers: &'a [OpmManeuver],
) -> Result<Vec<(&'a OpmManeuver, f64, f64)>> {
    let key = |k: usize| format!("initial_state.opm: maneuver {} MAN_EPOCH_IGNITION", k + 1);
    let mut mass_kg = initial.mass_kg;
    let mut previous_end = initial.epoch;
    let mut plan = Vec::with_capacity(maneuvers.len());
    for (k, m) in maneuvers.iter().enumerate() {
        let stop = m.epoch_ignition + Duration::from_seconds(m.duration_s);
        if m.epoch_ignition < previous_end || stop > end {
            return Err(ApsisError::invalid(
                ctx,
                key(k),
                format_iso_utc(m.epoch_ignition),
                format!(
                    "the maneuver ({} s) must lie between {} (the state epoch or the previous \
                     maneuver's end) and the propagation end {}",
                    m.duration_s,
                    format_iso_utc(previous_end),
                    format_iso_utc(end)
                ),
            ));
        }
        let after_kg = mass_kg + m.delta_mass_kg;
        if !(after_kg > 0.0) {
            return Err(ApsisError::invalid(
                ctx,
                format!("initial_state.opm: maneuver {} MAN_DELTA_MASS", k + 1),
                m.delta_mass_kg,
                format!("spends more than the {mass_kg} kg left"),
            ));
        }
        plan.push((m, mass_kg, after_kg));
        mass_kg = after_kg;
        previous_end = stop;
    }
    Ok(plan)
}

/// The finite maneuver `m` as a scheduled burn along `direction` from `before` to
/// `after` kg: constant thrust `c |dm| / T` with `c = |dv| / ln(m0 / m1)` when it spends
/// mass, else the constant acceleration `|dv| / T` ([`OpmManeuverThrust`]).
fn finite_burn(
    m: &OpmManeuver,
    direction: ThrustDirection,
    before: f64,
    after: f64,
) -> ScheduledBurn {
    let spent_kg = -m.delta_mass_kg;
    let (force_n, acceleration_kms2, mass_flow_kg_s) = if spent_kg > 0.0 {
        let c_m_s = m.dv_kms.norm() * 1e3 / (before / after).ln();
        let flow = spent_kg / m.duration_s;
        (Some(c_m_s * flow), 0.0, flow)
    } else {
        (None, m.dv_kms.norm() / m.duration_s, 0.0)
    };
    ScheduledBurn {
        start: m.epoch_ignition,
        duration_s: m.duration_s,
        source: Arc::new(OpmManeuverThrust {
            direction,
            force_n,
            acceleration_kms2,
            mass_flow_kg_s,
        }),
    }
}

/// What the legs of [`propagate_with_opm_maneuvers`] have flown so far.
struct Legs {
    samples: Vec<SpacecraftState>,
    stats: crate::integrate::dop853::IntegratorStats,
    /// Maneuver reports with their index in the OPM's order.
    reports: Vec<(usize, ManeuverReport)>,
}

impl Legs {
    /// Fly from `state` to `to` with the pending finite burns.
    fn fly(
        &mut self,
        prop: &Propagator,
        to: Epoch,
        output_step_s: f64,
        state: &mut SpacecraftState,
        pending: &mut Vec<ScheduledBurn>,
        finite: &mut Vec<(usize, &OpmManeuver, f64, f64)>,
    ) -> Result<()> {
        let leg = prop.propagate(state, to, pending, Some(output_step_s))?;
        self.stats.add(&leg.stats);
        // The leg's first sample is the state it started from, already held.
        let skip = usize::from(!self.samples.is_empty());
        self.samples.extend(leg.samples.iter().skip(skip));
        for ((k, m, before, after), b) in finite.drain(..).zip(&leg.burns) {
            self.reports
                .push((k, ManeuverReport::of(m, b.delta_v_m_s, before, after)));
        }
        pending.clear();
        *state = leg.final_state;
        Ok(())
    }

    /// The impulsive maneuver `m` (`k` in the OPM's order) at `state`: its velocity
    /// jumps by `|dv|` along `direction` and its mass becomes `after`; the
    /// post-maneuver state replaces the pre-maneuver sample at this epoch.
    fn impulse(
        &mut self,
        k: usize,
        m: &OpmManeuver,
        direction: &ThrustDirection,
        before: f64,
        after: f64,
        state: &mut SpacecraftState,
    ) -> Result<()> {
        let u = direction.to_eme2000(&state.position_km, &state.velocity_kms)?;
        state.velocity_kms += u * m.dv_kms.norm();
        state.mass_kg = after;
        // The post-maneuver state replaces the pre-maneuver sample at this epoch.
        if let Some(last) = self.samples.last_mut() {
            *last = *state;
        }
        self.reports.push((
            k,
            ManeuverReport::of(m, m.dv_kms.norm() * 1e3, before, after),
        ));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn maneuver(duration_s: f64, delta_mass_kg: f64, dv_m_s: f64) -> OpmManeuver {
        OpmManeuver {
            epoch_ignition: Epoch::from_gregorian_utc_at_midnight(2022, 1, 1),
            duration_s,
            delta_mass_kg,
            ref_frame: ManeuverFrame::Eme2000,
            dv_kms: Vector3::new(0.0, dv_m_s * 1e-3, 0.0),
        }
    }

    fn state(mass_kg: f64) -> SpacecraftState {
        SpacecraftState {
            epoch: Epoch::from_gregorian_utc_at_midnight(2022, 1, 1),
            position_km: Vector3::new(6878.0, 0.0, 0.0),
            velocity_kms: Vector3::new(0.0, 7.6, 0.0),
            mass_kg,
        }
    }

    /// A finite burn that spends mass integrates its thrust acceleration to the OPM's
    /// `|dv|`: `int F / (m0 - q t) dt = (F / q) ln(m0 / m1) = c ln(m0 / m1) = |dv|`,
    /// here by Simpson's rule over the burn with the mass falling linearly.
    #[test]
    fn a_finite_burn_delivers_the_opm_delta_v() {
        let (m0, m1, t, dv_m_s) = (1000.0, 990.0, 100.0, 20.0);
        let m = maneuver(t, m1 - m0, dv_m_s);
        let burn = finite_burn(&m, maneuver_direction(&m).unwrap(), m0, m1);
        let n = 200;
        let h = t / n as f64;
        let mut integral_kms = 0.0;
        for i in 0..=n {
            let ti = i as f64 * h;
            let s = state(m0 - (m0 - m1) * ti / t);
            let sample = burn.source.thrust(m.epoch_ignition, &s).unwrap();
            assert!((sample.mass_flow_kg_s - 0.1).abs() < 1e-15);
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            integral_kms += w * sample.acceleration_kms2.norm();
        }
        integral_kms *= h / 3.0;
        assert!((integral_kms * 1e3 - dv_m_s).abs() < 1e-9, "{integral_kms}");
    }

    /// Without a mass the acceleration is the constant `|dv| / T` along the OPM's axis.
    #[test]
    fn a_massless_burn_accelerates_at_dv_over_t() {
        let m = maneuver(50.0, 0.0, 10.0);
        let burn = finite_burn(&m, maneuver_direction(&m).unwrap(), 500.0, 500.0);
        let a = burn.source.thrust(m.epoch_ignition, &state(500.0)).unwrap();
        assert_eq!(a.mass_flow_kg_s, 0.0);
        assert!((a.acceleration_kms2 - Vector3::new(0.0, 10e-3 / 50.0, 0.0)).norm() < 1e-18);
    }

    /// The plan carries the mass from maneuver to maneuver and refuses an overlap.
    #[test]
    fn the_plan_chains_the_masses_and_refuses_overlaps() {
        let s = state(1000.0);
        let end = s.epoch + Duration::from_seconds(3600.0);
        let mut second = maneuver(10.0, -2.0, 1.0);
        second.epoch_ignition = s.epoch + Duration::from_seconds(200.0);
        let millis = [maneuver(100.0, -5.0, 3.0), second];
        let plan = maneuver_plan("t", &s, end, &millis).unwrap();
        assert_eq!((plan[0].1, plan[0].2), (1000.0, 995.0));
        assert_eq!((plan[1].1, plan[1].2), (995.0, 993.0));
        let overlap = [maneuver(100.0, -5.0, 3.0), maneuver(10.0, -2.0, 1.0)];
        assert!(maneuver_plan("t", &s, end, &overlap).is_err());
    }
}
