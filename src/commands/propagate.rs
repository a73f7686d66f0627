//! `apsis propagate`: propagate the initial state with the full force model.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::output::{emit, load_output, log_run, print_out, RunClock};
use super::progress::Spinner;
use super::{Common, Format, Outcome};
use crate::constants::MU_EARTH_KM3S2;
use crate::elements::kepler::KeplerianElements;
use crate::elements::mean::mean_elements;
use crate::files::atomic::write_atomic_str;
use crate::formats::oem::{render_oem, OemMeta};
use crate::formats::opm::{ManeuverFrame, OpmManeuver};
use crate::propagate::{ScheduledBurn, ThrustSample, ThrustSource};
use crate::propulsion::burn::{LocalFrame, ThrustDirection};
use crate::scenario::Scenario;
use crate::schema::problem::Problem;
use crate::time::{format_iso_utc, parse_epoch};
use crate::{ApsisError, Result, SpacecraftState};
use nalgebra::Vector3;
use std::sync::Arc;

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
    pub delta_v_ms: f64,
    /// Delta-V the propagator integrated (`int |F/m| dt`; the OPM's for an impulse), m/s.
    pub executed_delta_v_ms: f64,
    /// Mass at ignition and after, kg.
    pub mass_before_kg: f64,
    /// Mass after, kg.
    pub mass_after_kg: f64,
}

impl ManeuverReport {
    /// The report of `m`, flown with `executed_delta_v_ms` from `before_kg` to `after_kg`.
    fn of(m: &OpmManeuver, executed_delta_v_ms: f64, before_kg: f64, after_kg: f64) -> Self {
        Self {
            ignition_utc: format_iso_utc(m.epoch_ignition),
            duration_s: m.duration_s,
            delta_v_ms: m.dv_kms.norm() * 1e3,
            executed_delta_v_ms,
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

    /// A Markdown summary.
    pub fn to_markdown(&self) -> String {
        let mut s = format!("# Propagation: {}\n\n", self.problem);
        s.push_str("| | initial | final |\n|---|---|---|\n");
        let (i, f) = (&self.initial, &self.final_);
        let row = |name: &str, a: String, b: String| format!("| {name} | {a} | {b} |\n");
        s.push_str(&row(
            "epoch (UTC)",
            i.epoch_utc.clone(),
            f.epoch_utc.clone(),
        ));
        for k in 0..3 {
            s.push_str(&row(
                &format!("r{} (km, EME2000)", ["x", "y", "z"][k]),
                format!("{:.6}", i.position_km[k]),
                format!("{:.6}", f.position_km[k]),
            ));
        }
        for k in 0..3 {
            s.push_str(&row(
                &format!("v{} (km/s)", ["x", "y", "z"][k]),
                format!("{:.9}", i.velocity_kms[k]),
                format!("{:.9}", f.velocity_kms[k]),
            ));
        }
        s.push_str(&row(
            "osculating SMA (km)",
            format!("{:.6}", i.osculating.sma_km),
            format!("{:.6}", f.osculating.sma_km),
        ));
        s.push_str(&row(
            "osculating ECC",
            format!("{:.7}", i.osculating.ecc),
            format!("{:.7}", f.osculating.ecc),
        ));
        s.push_str(&row(
            "osculating INC (deg)",
            format!("{:.6}", i.osculating.inc_deg),
            format!("{:.6}", f.osculating.inc_deg),
        ));
        s.push_str(&row(
            "mean SMA (km)",
            format!("{:.6}", i.mean.sma_km),
            format!("{:.6}", f.mean.sma_km),
        ));
        s.push_str(&row(
            "mean ECC",
            format!("{:.7}", i.mean.ecc),
            format!("{:.7}", f.mean.ecc),
        ));
        s.push_str(&row(
            "mean perigee x apogee (km)",
            format!("{:.3} x {:.3}", i.mean.perigee_alt_km, i.mean.apogee_alt_km),
            format!("{:.3} x {:.3}", f.mean.perigee_alt_km, f.mean.apogee_alt_km),
        ));
        if !self.maneuvers.is_empty() {
            s.push_str("\nOPM maneuvers flown:\n\n| ignition (UTC) | duration (s) | OPM delta-V (m/s) | integrated (m/s) | mass before / after (kg) |\n|---|---|---|---|---|\n");
            for m in &self.maneuvers {
                s.push_str(&format!(
                    "| {} | {:.3} | {:.6} | {:.6} | {:.3} / {:.3} |\n",
                    m.ignition_utc,
                    m.duration_s,
                    m.delta_v_ms,
                    m.executed_delta_v_ms,
                    m.mass_before_kg,
                    m.mass_after_kg
                ));
            }
        }
        s.push_str("\nModels:\n\n");
        for m in &self.models {
            s.push_str(&format!("- {m}\n"));
        }
        s.push_str(&format!(
            "\n{} force evaluations, {} integrator steps.\n",
            self.force_evaluations, self.steps
        ));
        s
    }
}

/// `apsis propagate FILE [--frame F]`: the ephemeris, the summaries and the review
/// report into the output folder; prints the summary (`--format json`: the report with
/// its final state spelled `final`).
pub fn run(
    common: &Common,
    file: &Path,
    frame: crate::frames::convert::StateFrame,
) -> Result<Outcome> {
    let clock = RunClock::start();
    // The one command that flies an OPM's own maneuvers.
    let (problem, out) = load_output(common, crate::schema::problem::Problem::from_file(file)?)?;
    let spinner = Spinner::start(common, "propagating");
    let report = run_propagate_in(&problem, &out, frame)?;
    spinner.finish();
    let csv_path = out.join("ephemeris.csv");
    let csv =
        std::fs::read_to_string(&csv_path).map_err(|e| crate::ApsisError::io(&csv_path, e))?;
    match common.format {
        Format::Json => print_out(&format!(
            "{}\n",
            serde_json::to_string_pretty(&propagate_json(&report)?)
                .map_err(|e| crate::ApsisError::Numerical(format!("JSON output: {e}")))?
        )),
        _ => emit(common, &report, &report.to_markdown(), &csv, &out)?,
    }
    log_run(&out, "propagate", &problem, clock);
    Ok(Outcome::Success)
}

/// [`super::report_json`] of `apsis propagate` (whose report spells its final state `final`).
pub fn propagate_json(report: &PropagateReport) -> Result<serde_json::Value> {
    super::report_json(&FinalKey(report))
}

/// Run `apsis propagate` on a problem, writing an OEM and a CSV ephemeris to `out_dir`.
pub fn run_propagate(problem: &Problem, out_dir: &Path) -> Result<PropagateReport> {
    run_propagate_in(
        problem,
        out_dir,
        crate::frames::convert::StateFrame::Eme2000,
    )
}

/// [`run_propagate`] with the OEM in `frame` (`apsis propagate --frame`; the CSV stays
/// EME2000, the frame of its osculating and mean elements).
pub fn run_propagate_in(
    problem: &Problem,
    out_dir: &Path,
    frame: crate::frames::convert::StateFrame,
) -> Result<PropagateReport> {
    propagate_with_samples(problem, out_dir, frame).map(|(report, _)| report)
}

/// [`run_propagate_in`], also returning the ephemeris samples (EME2000, every
/// `output_step_s`) at full precision, for callers that want them as numbers rather
/// than as the CSV (the Python package's `propagate`).
pub fn propagate_with_samples(
    problem: &Problem,
    out_dir: &Path,
    frame: crate::frames::convert::StateFrame,
) -> Result<(PropagateReport, Vec<SpacecraftState>)> {
    let ctx = problem.source_path.display().to_string();
    let cfg = problem.propagate.as_ref().ok_or_else(|| {
        ApsisError::invalid(
            &ctx,
            "propagate",
            "missing",
            "`apsis propagate` needs a [propagate] table with end_epoch or duration_s",
        )
    })?;
    let t0 = crate::time::parse_epoch(&problem.initial_state.epoch)?;
    let end = match (&cfg.end_epoch, cfg.duration_s) {
        (Some(e), _) => parse_epoch(e)?,
        (None, Some(d)) => t0 + hifitime::Duration::from_seconds(d),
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
    let scenario = Scenario::new(problem.clone(), end)?;
    let prop = scenario.propagator()?;
    let clock = std::time::Instant::now();
    let (out, maneuvers) = propagate_with_opm_maneuvers(
        &ctx,
        &prop,
        &scenario.initial,
        end,
        &problem.initial_state.resolved_maneuvers,
        cfg.output_step_s,
    )?;
    let run_time_s = clock.elapsed().as_secs_f64();
    let oem_path = out_dir.join("ephemeris.oem");
    let csv_path = out_dir.join("ephemeris.csv");
    let json_path = out_dir.join("summary.json");
    let md_path = out_dir.join("summary.md");
    let (oem_states, _) = crate::frames::convert::states_in_frame(
        &out.samples,
        &[],
        frame,
        Some(scenario.library.earth()),
    )?;
    let meta = OemMeta {
        frame,
        ..OemMeta::eme2000(problem.spacecraft.object(problem.name.as_deref()))
    };
    write_atomic_str(&oem_path, &render_oem(&meta, &oem_states)?)?;
    write_atomic_str(&csv_path, &ephemeris_csv(&out.samples)?)?;
    let report = PropagateReport {
        problem: problem.name.clone().unwrap_or_else(|| "problem".into()),
        initial: StateReport::of(&scenario.initial)?,
        final_: StateReport::of(&out.final_state)?,
        force_models: prop.dynamics.names(),
        force_evaluations: out.stats.rhs_evaluations,
        steps: out.stats.accepted_steps,
        run_time_s,
        models: crate::scenario::models_in_use(problem),
        files: vec![oem_path, csv_path, json_path.clone(), md_path.clone()],
        data_files: scenario.library.data_files.clone(),
        maneuvers,
    };
    write_atomic_str(&json_path, &report.to_json())?;
    write_atomic_str(&md_path, &report.to_markdown())?;
    write_review_report(problem, &report, &out.samples, out_dir)?;
    let mut report = report;
    report
        .files
        .push(out_dir.join(format!("{}.html", super::report_stem("propagate"))));
    Ok((report, out.samples))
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
    fn thrust(&self, _epoch: hifitime::Epoch, state: &SpacecraftState) -> Result<ThrustSample> {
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

/// Propagate from `initial` to `end` flying the OPM's maneuvers: finite ones as
/// [`OpmManeuverThrust`] burns, impulsive ones (`MAN_DURATION = 0`) as a jump of the
/// velocity and mass at their epoch, between which the propagation restarts (the
/// ephemeris then holds the post-maneuver state at that epoch, and its grid restarts
/// there). Maneuvers must lie inside the span and must not overlap.
fn propagate_with_opm_maneuvers(
    ctx: &str,
    prop: &crate::propagate::Propagator,
    initial: &SpacecraftState,
    end: hifitime::Epoch,
    maneuvers: &[OpmManeuver],
    output_step_s: f64,
) -> Result<(crate::propagate::Propagation, Vec<ManeuverReport>)> {
    if maneuvers.is_empty() {
        return Ok((
            prop.propagate(initial, end, &[], Some(output_step_s))?,
            Vec::new(),
        ));
    }
    let key = |k: usize| format!("initial_state.opm: maneuver {} MAN_EPOCH_IGNITION", k + 1);
    // Check the span and order, and fix each maneuver's ignition mass.
    let mut mass_kg = initial.mass_kg;
    let mut previous_end = initial.epoch;
    let mut plan = Vec::with_capacity(maneuvers.len());
    for (k, m) in maneuvers.iter().enumerate() {
        let stop = m.epoch_ignition + hifitime::Duration::from_seconds(m.duration_s);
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
            let spent_kg = -m.delta_mass_kg;
            let (force_n, acceleration_kms2, mass_flow_kg_s) = if spent_kg > 0.0 {
                let c_m_s = m.dv_kms.norm() * 1e3 / (before / after).ln();
                let flow = spent_kg / m.duration_s;
                (Some(c_m_s * flow), 0.0, flow)
            } else {
                (None, m.dv_kms.norm() / m.duration_s, 0.0)
            };
            pending.push(ScheduledBurn {
                start: m.epoch_ignition,
                duration_s: m.duration_s,
                source: Arc::new(OpmManeuverThrust {
                    direction,
                    force_n,
                    acceleration_kms2,
                    mass_flow_kg_s,
                }),
            });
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
            let u = direction.to_eme2000(&state.position_km, &state.velocity_kms)?;
            state.velocity_kms += u * m.dv_kms.norm();
            state.mass_kg = after;
            // The post-maneuver state replaces the pre-maneuver sample at this epoch.
            if let Some(last) = legs.samples.last_mut() {
                *last = state;
            }
            legs.reports.push((
                k,
                ManeuverReport::of(m, m.dv_kms.norm() * 1e3, before, after),
            ));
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
        crate::propagate::Propagation {
            final_state: state,
            samples: legs.samples,
            burns: Vec::new(),
            stats: legs.stats,
        },
        reports,
    ))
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
        prop: &crate::propagate::Propagator,
        to: hifitime::Epoch,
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
                .push((k, ManeuverReport::of(m, b.delta_v_ms, before, after)));
        }
        pending.clear();
        *state = leg.final_state;
        Ok(())
    }
}

/// The self-contained review report (Markdown + single-file HTML with the plot inline).
fn write_review_report(
    problem: &Problem,
    report: &PropagateReport,
    samples: &[SpacecraftState],
    out_dir: &Path,
) -> Result<()> {
    use crate::report::document::{describe_data_file, Report};
    let t0 = samples
        .first()
        .map(|s| s.epoch)
        .unwrap_or(hifitime::Epoch::from_tai_seconds(0.0));
    let mut days = Vec::with_capacity(samples.len());
    let mut perigee = Vec::with_capacity(samples.len());
    let mut apogee = Vec::with_capacity(samples.len());
    // Only the samples the plot draws need their mean elements.
    for s in crate::report::plot::plot_indices(samples.len())
        .into_iter()
        .map(|i| &samples[i])
    {
        let m = mean_elements(&s.position_km, &s.velocity_kms)?;
        days.push((s.epoch.to_tai_duration() - t0.to_tai_duration()).to_seconds() / 86_400.0);
        perigee.push(m.perigee_altitude_km());
        apogee.push(m.apogee_altitude_km());
    }
    let svg = crate::report::plot::altitude_history_svg(
        &format!("{}: mean perigee and apogee altitude", report.problem),
        &days,
        &perigee,
        &apogee,
        None,
        &[],
    )?;
    let mut r = Report::new(&format!("apsis propagate: {}", report.problem));
    let (i, f) = (&report.initial.mean, &report.final_.mean);
    let span_d = days.last().copied().unwrap_or(0.0);
    r.summary(&[
        (
            "Status",
            format!("**propagated** {span_d:.3} days, {} samples", samples.len()),
        ),
        (
            "Final mean orbit",
            format!(
                "{:.3} x {:.3} km at {} UTC",
                f.perigee_alt_km, f.apogee_alt_km, report.final_.epoch_utc
            ),
        ),
        (
            "Mean SMA change",
            format!(
                "{:+.4} km ({:.6} to {:.6} km)",
                f.sma_km - i.sma_km,
                i.sma_km,
                f.sma_km
            ),
        ),
    ]);
    r.paragraph(&format!(
        "Propagation from {} to {} UTC in EME2000.",
        report.initial.epoch_utc, report.final_.epoch_utc,
    ));
    r.heading(2, "Models");
    r.list(&report.models);
    let rows: Vec<Vec<String>> = [
        (
            "osculating SMA (km)",
            report.initial.osculating.sma_km,
            report.final_.osculating.sma_km,
            6,
        ),
        (
            "osculating ECC",
            report.initial.osculating.ecc,
            report.final_.osculating.ecc,
            7,
        ),
        (
            "mean SMA (km)",
            report.initial.mean.sma_km,
            report.final_.mean.sma_km,
            6,
        ),
        (
            "mean ECC",
            report.initial.mean.ecc,
            report.final_.mean.ecc,
            7,
        ),
        (
            "mean inclination (deg)",
            report.initial.mean.inc_deg,
            report.final_.mean.inc_deg,
            6,
        ),
        (
            "mean perigee altitude (km)",
            report.initial.mean.perigee_alt_km,
            report.final_.mean.perigee_alt_km,
            3,
        ),
        (
            "mean apogee altitude (km)",
            report.initial.mean.apogee_alt_km,
            report.final_.mean.apogee_alt_km,
            3,
        ),
    ]
    .iter()
    .map(|(n, a, b, d)| vec![n.to_string(), format!("{a:.*}", d), format!("{b:.*}", d)])
    .collect();
    r.table(&["quantity", "initial", "final"], &rows)?;
    let state_rows: Vec<Vec<String>> = (0..3)
        .map(|k| {
            vec![
                ["x", "y", "z"][k].to_string(),
                format!("{:.6}", report.final_.position_km[k]),
                format!("{:.9}", report.final_.velocity_kms[k]),
            ]
        })
        .collect();
    r.heading(2, "Final state (EME2000)");
    r.table(&["axis", "position (km)", "velocity (km/s)"], &state_rows)?;
    r.image("Mean perigee and apogee altitude", "altitude.svg", &svg);
    r.assumptions(&[
        "Altitudes are above the equatorial radius 6378.1363 km; mean elements are Brouwer-Lyddane (J2 short-period terms removed, GMAT BrouwerMeanShort).",
        "Earth orientation: FK5 / IAU-1976/1980 with IERS C04 EOP (GMAT EarthFixed); Sun and Moon: analytic VSOP2000/ELP (moon98) in EME2000.",
        format!("Integrator: {}.", problem.integrator.describe()).as_str(),
    ]);
    let files: Vec<_> = report
        .data_files
        .iter()
        .filter_map(|p| describe_data_file(p).ok())
        .collect();
    r.markdown_section(&crate::data::usage::section_markdown());
    r.data_files(&files);
    let text = std::fs::read_to_string(&problem.source_path).unwrap_or_default();
    r.inputs_echoed(&problem.source_path.display().to_string(), &text);
    r.write(out_dir, &super::report_stem("propagate"))
}

fn unreachable_config<T>(ctx: &str) -> Result<T> {
    Err(ApsisError::invalid(
        ctx,
        "propagate",
        "end",
        "give end_epoch or duration_s",
    ))
}

/// The ephemeris as CSV: UTC epoch, EME2000 state, osculating and mean SMA/ECC.
pub fn ephemeris_csv(samples: &[SpacecraftState]) -> Result<String> {
    let mut s = String::from("epoch_utc,x_km,y_km,z_km,vx_kms,vy_kms,vz_kms,mass_kg,osc_sma_km,osc_ecc,mean_sma_km,mean_ecc,mean_perigee_alt_km,mean_apogee_alt_km\n");
    for st in samples {
        let r = StateReport::of(st)?;
        s.push_str(&format!(
            "{},{:.6},{:.6},{:.6},{:.9},{:.9},{:.9},{:.6},{:.6},{:.8},{:.6},{:.8},{:.4},{:.4}\n",
            r.epoch_utc,
            r.position_km[0],
            r.position_km[1],
            r.position_km[2],
            r.velocity_kms[0],
            r.velocity_kms[1],
            r.velocity_kms[2],
            r.mass_kg,
            r.osculating.sma_km,
            r.osculating.ecc,
            r.mean.sma_km,
            r.mean.ecc,
            r.mean.perigee_alt_km,
            r.mean.apogee_alt_km
        ));
    }
    Ok(s)
}
