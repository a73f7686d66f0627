//! The propagator: force models + the integrators (fixed-step Störmer-Cowell on coasts,
//! DOP853 on burns) + finite burns + events.
//!
//! The equations of motion in EME2000 are
//!
//! ```text
//! dr/dt = v
//! dv/dt = sum_k a_k(t, r, v, m) + (F(t)/m) u(t)
//! dm/dt = -mdot(t)
//! ```
//!
//! with two bookkeeping integrals carried along during burns so that every burn
//! report is exact to the integrator's accuracy rather than reconstructed:
//! the finite-burn delta-V `dV = int |F/m| dt` (km/s) and the time integral of the
//! thrust per jet `int F_jet dt` (N s), from which the mean thrust per jet follows.
//! The integrated vector is therefore `(r, v, m, dV, int F_jet dt)`, nine components.
//!
//! Burns are discontinuities of the right-hand side, so the integrator is stopped
//! exactly at every ignition and cut-off and restarted there. Burns (and coasts too short
//! for a multistep start) use DOP853; coasts use the Störmer-Cowell grid of
//! [`Propagator::coast_multistep`] unless `coast_step_s` is `None`.

use std::sync::Arc;

use hifitime::{Duration, Epoch, TimeScale};
use nalgebra::{SVector, Vector3};

use crate::bodies::SunMoonEphemeris;
use crate::dynamics::{Environment, ForceModel, SwitchInputs};
use crate::frames::fk5::EarthAttitudeProvider;
use crate::integrate::dop853::{Dop853, IntegratorStats};
use crate::integrate::events::{Crossing, Event};
use crate::integrate::options::IntegratorOptions;
use crate::integrate::stormer::{
    hermite, GridPoint, JumpCorrection, StepCorrection, StormerCowell, StormerWeights,
};
use crate::{ApsisError, Result, SpacecraftState};

/// Dimension of the integrated vector: r (3), v (3), m, dV, int F_jet dt.
pub const N_PROP: usize = 9;
/// The integrated vector.
pub type PropVector = SVector<f64, N_PROP>;

/// What a thrust source gives at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustSample {
    /// Thrust acceleration in EME2000, km/s^2.
    pub acceleration_kms2: Vector3<f64>,
    /// Mass flow out of the tank, kg/s (positive while burning).
    pub mass_flow_kg_s: f64,
    /// Raw thrust of one jet before scale factor and duty cycle, N (0 when unknown).
    pub thrust_per_jet_n: f64,
}

/// Anything that pushes the spacecraft during a burn: a propulsion system firing
/// along a local direction, or a replayed thrust-history file.
pub trait ThrustSource: Send + Sync + std::fmt::Debug {
    /// Thrust at `epoch` for the state `(r, v, m)` in EME2000.
    fn thrust(&self, epoch: Epoch, state: &SpacecraftState) -> Result<ThrustSample>;
}

/// A finite burn along a local direction, powered by a propulsion system.
#[derive(Debug, Clone)]
pub struct PropulsiveBurn {
    /// The propulsion system (tank + thrusters).
    pub system: Arc<crate::propulsion::thruster::PropulsionSystem>,
    /// Thrust direction (local frame).
    pub direction: crate::propulsion::burn::ThrustDirection,
    /// Dry mass: fuel = mass - dry mass, kg.
    pub dry_mass_kg: f64,
}

impl ThrustSource for PropulsiveBurn {
    fn thrust(&self, _epoch: Epoch, s: &SpacecraftState) -> Result<ThrustSample> {
        let c = crate::propulsion::burn::thrust_contribution(
            &self.system,
            &self.direction,
            &s.position_km,
            &s.velocity_kms,
            s.mass_kg,
            self.dry_mass_kg,
        )?;
        Ok(ThrustSample {
            acceleration_kms2: c.acceleration_kms2,
            mass_flow_kg_s: -c.mass_rate_kg_s,
            thrust_per_jet_n: c.performance.thrust_per_jet_n,
        })
    }
}

/// A burn on the schedule: an interval of time and what thrusts during it.
#[derive(Debug, Clone)]
pub struct ScheduledBurn {
    /// Ignition epoch.
    pub start: Epoch,
    /// Duration, s.
    pub duration_s: f64,
    /// Thrust model.
    pub source: Arc<dyn ThrustSource>,
}

impl ScheduledBurn {
    /// Cut-off epoch.
    pub fn end(&self) -> Epoch {
        self.start + Duration::from_seconds(self.duration_s)
    }
}

/// The environment and the list of force models.
#[derive(Debug, Clone)]
pub struct Dynamics {
    /// Force models (gravity, drag, SRP, third bodies).
    pub forces: Vec<Arc<dyn ForceModel>>,
    /// Earth orientation provider.
    pub earth: Arc<dyn EarthAttitudeProvider>,
    /// Sun and Moon ephemeris (Chebyshev cache over the scenario span).
    pub ephemeris: Arc<SunMoonEphemeris>,
}

impl Dynamics {
    /// The shared quantities at `epoch`.
    pub fn environment(&self, epoch: Epoch) -> Result<Environment> {
        self.environment_with_inputs_at(epoch, epoch)
    }

    /// The shared quantities at `epoch`, with the stepwise inputs read at `inputs_epoch`
    /// ([`Environment::inputs_epoch`]).
    pub fn environment_with_inputs_at(
        &self,
        epoch: Epoch,
        inputs_epoch: Epoch,
    ) -> Result<Environment> {
        let att = self.earth.attitude(epoch)?;
        let sm = self.ephemeris.at(epoch)?;
        Ok(Environment {
            epoch,
            inputs_epoch,
            eme2000_to_ecef: att.eme2000_to_ecef,
            earth_omega_eme2000_rad_s: att.earth_omega_eme2000_rad_s,
            sun_eme2000_km: sm.sun_eme2000_km,
            moon_eme2000_km: sm.moon_eme2000_km,
        })
    }

    /// Sum of the natural (non-thrust) accelerations, km/s^2.
    pub fn acceleration_kms2(
        &self,
        env: &Environment,
        state: &SpacecraftState,
    ) -> Result<Vector3<f64>> {
        let mut a = Vector3::zeros();
        for f in &self.forces {
            a += f.acceleration_kms2(env, state)?;
        }
        Ok(a)
    }

    /// Number of switching functions of all force models (see
    /// [`ForceModel::switching_functions`]).
    pub fn switching_function_count(&self) -> usize {
        self.forces
            .iter()
            .map(|f| f.switching_function_count())
            .sum()
    }

    /// The switching functions of all force models at `state`, in model order.
    ///
    /// The environment holds only what the models read ([`ForceModel::switch_inputs`]):
    /// with Jacchia-Roberts and a conical shadow, the Sun and Moon and not the Earth's
    /// rotation. The values are those of the full environment, bit for bit.
    pub fn switching_functions(&self, state: &SpacecraftState, out: &mut Vec<f64>) -> Result<()> {
        out.clear();
        let need = self.switch_need(|_| true);
        let env = self.switch_environment(state.epoch, need)?;
        for f in &self.forces {
            f.switching_functions(&env, state, out);
        }
        Ok(())
    }

    /// [`Self::switching_functions`] with every switch at which the acceleration does not
    /// jump ([`ForceModel::switches_are_jumps`] false) replaced by 1 (never a zero): what a
    /// multistep coast watches. Only the jump models' inputs are computed: for
    /// Jacchia-Roberts' space-weather steps, the epochs alone, where the full environment
    /// (Earth rotation, Sun and Moon) cost as much again as the switches.
    pub fn jump_switching_functions(
        &self,
        state: &SpacecraftState,
        out: &mut Vec<f64>,
    ) -> Result<()> {
        out.clear();
        let need = self.switch_need(|f| f.switches_are_jumps());
        let env = self.switch_environment(state.epoch, need)?;
        for f in &self.forces {
            if f.switches_are_jumps() {
                f.switching_functions(&env, state, out);
            } else {
                out.extend(std::iter::repeat_n(1.0, f.switching_function_count()));
            }
        }
        Ok(())
    }

    /// The most any model with switches that `watched` selects reads of the environment.
    fn switch_need(&self, watched: impl Fn(&dyn ForceModel) -> bool) -> SwitchInputs {
        self.forces
            .iter()
            .filter(|f| f.switching_function_count() > 0 && watched(f.as_ref()))
            .map(|f| f.switch_inputs())
            .max()
            .unwrap_or(SwitchInputs::Epochs)
    }

    /// The environment at `epoch` with what `need` asks for (the rest NaN,
    /// [`Environment::epochs_only`]).
    fn switch_environment(&self, epoch: Epoch, need: SwitchInputs) -> Result<Environment> {
        Ok(match need {
            SwitchInputs::Epochs => Environment::epochs_only(epoch),
            SwitchInputs::SunMoon => {
                let sm = self.ephemeris.at(epoch)?;
                Environment {
                    sun_eme2000_km: sm.sun_eme2000_km,
                    moon_eme2000_km: sm.moon_eme2000_km,
                    ..Environment::epochs_only(epoch)
                }
            }
            SwitchInputs::All => self.environment(epoch)?,
        })
    }

    /// For each switching function (in the order of [`Self::switching_functions`]), whether
    /// the acceleration jumps there ([`ForceModel::switches_are_jumps`]).
    pub fn switch_jumps(&self) -> Vec<bool> {
        self.forces
            .iter()
            .flat_map(|f| std::iter::repeat_n(f.switches_are_jumps(), f.switching_function_count()))
            .collect()
    }

    /// Names of the force models, for reports.
    pub fn names(&self) -> Vec<String> {
        self.forces.iter().map(|f| f.name().to_string()).collect()
    }
}

/// Step of the Störmer-Cowell coasts by default, s: on four 3-day full-model arcs at
/// 400-700 km (CSSI weather, shadow) the error against a rel 1e-14 / 30 s DOP853 run is
/// 4-17 mm, for a third of the force evaluations of DOP853 at its 60 s limit
/// (`tests/prop_convergence.rs`, `docs/problem-file.md#integrator`).
pub const DEFAULT_COAST_STEP_S: f64 = 15.0;

/// The integrator of coasts (`integrator.coast_method`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CoastMethod {
    /// Fixed-step Störmer-Cowell predictor-corrector (`src/integrate/stormer.rs`), one
    /// force evaluation a step.
    #[default]
    StormerCowell,
    /// DOP853 with the `rel_tol`, `abs_tol` and `max_step_s` of the table, as burns.
    Dop853,
}

impl CoastMethod {
    /// [`PropagatorSettings::coast_step_s`] for this method at a step of `step_s`.
    pub fn coast_step_s(self, step_s: f64) -> Option<f64> {
        match self {
            Self::StormerCowell => Some(step_s),
            Self::Dop853 => None,
        }
    }
}

/// Integrator settings of a propagation.
///
/// The defaults come from an error budget, not from one case (issue 11; the sweep is
/// `tests/prop_convergence.rs`, the budget table `docs/problem-file.md#integrator`): with
/// the full Table 1 model, 3-day arcs at 400, 420, 650 and 700 km (e = 0.01) land within
/// 2 cm of a DOP853 rel 1e-14 / 30 s run with Störmer-Cowell coasts at 15 s, and within
/// 2.2 cm with DOP853 throughout at the tolerances below. For DOP853 the step limit, not the
/// tolerance, sets that accuracy: with the 70x70 field its error estimate misjudges steps
/// much longer than a minute (at 90-300 s the 3-day error is 0.1-50 m whatever the
/// tolerance), while at 60 s every tolerance from 1e-10 to 1e-13 gives millimetres.
#[derive(Debug, Clone, Copy)]
pub struct PropagatorSettings {
    /// Relative tolerance (dimensionless; default 1e-10).
    pub rel_tol: f64,
    /// Absolute tolerance on position (km) and velocity (km/s) (default 1e-10).
    pub abs_tol: f64,
    /// Largest step, s (default 60).
    pub max_step_s: f64,
    /// Whether steps end on the force models' switching functions (shadow entry and
    /// exit; default `true`). `false` only to measure what the switches buy.
    pub stop_at_switches: bool,
    /// Coasts of at least a few steps are integrated by the fixed-step Störmer-Cowell
    /// method with this step, s (`None`: DOP853 throughout).
    pub coast_step_s: Option<f64>,
}

impl Default for PropagatorSettings {
    fn default() -> Self {
        Self {
            rel_tol: 1e-10,
            abs_tol: 1e-10,
            max_step_s: 60.0,
            stop_at_switches: true,
            coast_step_s: Some(DEFAULT_COAST_STEP_S),
        }
    }
}

impl PropagatorSettings {
    fn options(&self) -> IntegratorOptions<N_PROP> {
        let mut o = IntegratorOptions::<N_PROP>::with_tolerances(self.rel_tol, self.abs_tol);
        // Mass in kg and the bookkeeping integrals do not drive the dynamics: a
        // looser absolute tolerance keeps them from shortening the steps.
        o.atol[6] = 1e-6;
        o.atol[7] = 1e-9;
        o.atol[8] = 1e-3;
        o.max_step_s = self.max_step_s;
        o
    }
}

/// What one executed burn did, measured by the integration itself.
#[derive(Debug, Clone)]
pub struct BurnExecution {
    /// State at ignition.
    pub start: SpacecraftState,
    /// State at cut-off.
    pub end: SpacecraftState,
    /// Duration, s.
    pub duration_s: f64,
    /// Fuel used, kg.
    pub fuel_used_kg: f64,
    /// Finite-burn delta-V, `int |F/m| dt`, m/s.
    pub delta_v_m_s: f64,
    /// Time average of the raw thrust of one jet, N.
    pub mean_thrust_per_jet_n: f64,
    /// Thrust samples for a thrust-history file: (seconds from ignition, thrust vector
    /// in EME2000 N, mass flow kg/s).
    pub thrust_samples: Vec<(f64, Vector3<f64>, f64)>,
}

/// Result of a propagation.
#[derive(Debug, Clone)]
pub struct Propagation {
    /// State at the final epoch.
    pub final_state: SpacecraftState,
    /// Output samples (empty unless requested).
    pub samples: Vec<SpacecraftState>,
    /// One report per executed burn.
    pub burns: Vec<BurnExecution>,
    /// Integrator work.
    pub stats: IntegratorStats,
}

/// The propagator.
#[derive(Debug, Clone)]
pub struct Propagator {
    /// Forces and environment.
    pub dynamics: Arc<Dynamics>,
    /// Integrator settings.
    pub settings: PropagatorSettings,
    /// Spacing of thrust-history samples, s.
    pub thrust_sample_step_s: f64,
}

fn to_prop(s: &SpacecraftState) -> PropVector {
    let (r, v) = (s.position_km, s.velocity_kms);
    PropVector::from_column_slice(&[r.x, r.y, r.z, v.x, v.y, v.z, s.mass_kg, 0.0, 0.0])
}

fn to_state(epoch: Epoch, x: &PropVector) -> SpacecraftState {
    SpacecraftState {
        epoch,
        position_km: Vector3::new(x[0], x[1], x[2]),
        velocity_kms: Vector3::new(x[3], x[4], x[5]),
        mass_kg: x[6],
    }
}

/// The force models' switching functions along one segment: steps end exactly on their
/// zeros (shadow entry and exit), as Orekit's force-model event detectors make them.
///
/// After each accepted step the functions are compared at its two ends; on a sign change
/// the zero is found on the step's dense output (Brent, no force evaluations), the step is
/// undone and redone to end on it. A step of at most `max_step_s` sees one zero of each
/// function (the penumbra lasts about 10 s in LEO, but the umbra about 35 min).
struct Switches<'p> {
    propagator: &'p Propagator,
    t0: Epoch,
    /// Values at the current time of the integrator.
    g: Vec<f64>,
    scratch: Vec<f64>,
    /// A zero found inside the last step.
    pending: Option<PendingSwitch>,
}

/// Accuracy of a located switch time, s: the state moves 8 mm in that time and the
/// shadow function by far less than the integrator's tolerance.
const SWITCH_TOLERANCE_S: f64 = 1e-6;

/// How far before a located switch a step ends, and after it the next step's derivative is
/// taken, s: ten times the location accuracy. The next step starts from the state at
/// `t* - SWITCH_SIDE_S` with the right-hand side at `t* + SWITCH_SIDE_S`; over 2e-5 s the
/// explicit time dependence of the force models (Earth rotation, Sun and Moon motion)
/// changes the acceleration by less than 1e-13 of itself, and the shadow function is
/// continuous across its edges.
const SWITCH_SIDE_S: f64 = 10.0 * SWITCH_TOLERANCE_S;

impl<'p> Switches<'p> {
    fn new(propagator: &'p Propagator, t0: Epoch, t_s: f64, x: &PropVector) -> Result<Self> {
        let mut me = Self {
            propagator,
            t0,
            g: Vec::with_capacity(propagator.dynamics.switching_function_count()),
            scratch: Vec::new(),
            pending: None,
        };
        let mut g = Vec::new();
        me.values(t_s, x, &mut g)?;
        me.g = g;
        Ok(me)
    }

    fn values(&self, t_s: f64, x: &PropVector, out: &mut Vec<f64>) -> Result<()> {
        let state = to_state(self.t0 + Duration::from_seconds(t_s), x);
        self.propagator.dynamics.switching_functions(&state, out)?;
        if let Some(bad) = out.iter().find(|g| !g.is_finite()) {
            return Err(ApsisError::Integration {
                t_s,
                reason: format!("force-model switching function is {bad}"),
            });
        }
        Ok(())
    }

    /// One accepted step towards `t_limit_s` that ends just before the first switch inside
    /// it; the step after a switch starts from the derivative just past it.
    ///
    /// The zero `t*` of a switching function is known to about [`SWITCH_TOLERANCE_S`] (its
    /// sign right at `t*` is rounding noise), so the step is made to end at
    /// `t* - SWITCH_SIDE_S`, surely before the switch, and the next one starts with the
    /// right-hand side evaluated at `t* + SWITCH_SIDE_S`, surely after it. No stage of
    /// any step then sees the other side of a jump (an index step of the atmosphere) or
    /// of a kink (a shadow edge).
    fn step<F>(
        &mut self,
        integ: &mut Dop853<N_PROP>,
        rhs: &mut F,
        t_limit_s: f64,
    ) -> Result<crate::integrate::dop853::StepReport>
    where
        F: FnMut(f64, &PropVector) -> Result<PropVector>,
    {
        if self.g.is_empty() || !self.propagator.settings.stop_at_switches {
            return integ.step(rhs, t_limit_s);
        }
        loop {
            let limit = self
                .pending
                .map_or(t_limit_s, |p| p.t_land_s.min(t_limit_s));
            let report = integ.step(rhs, limit)?;
            let mut g_new = std::mem::take(&mut self.scratch);
            self.values(report.t_end_s, integ.state(), &mut g_new)?;
            // Landed just before the pending switch: cross it.
            let landed = match self.pending {
                Some(p) if report.t_end_s == p.t_land_s => {
                    self.pending = None;
                    g_new[p.index] = p.sign_after * f64::MIN_POSITIVE;
                    integ.reevaluate_derivative(rhs, p.t_after_s)?;
                    Some(p.index)
                }
                _ => None,
            };
            let mut earliest: Option<PendingSwitch> = None;
            for i in 0..g_new.len() {
                let (g0, g1) = (self.g[i], g_new[i]);
                if Some(i) == landed || g0 == 0.0 || (g0 < 0.0) == (g1 < 0.0) {
                    continue;
                }
                let dense = *integ.dense_output(rhs)?;
                let mut buf = Vec::new();
                let t_root = crate::integrate::events::locate_root(
                    |t| {
                        self.values(t, &dense.eval(t), &mut buf)?;
                        Ok(buf[i])
                    },
                    report.t_start_s,
                    g0,
                    report.t_end_s,
                    g1,
                    SWITCH_TOLERANCE_S,
                )?;
                if earliest.is_none_or(|e| t_root - SWITCH_SIDE_S < e.t_land_s) {
                    earliest = Some(PendingSwitch {
                        t_land_s: t_root - SWITCH_SIDE_S,
                        t_after_s: t_root + SWITCH_SIDE_S,
                        index: i,
                        sign_after: g1.signum(),
                    });
                }
            }
            let Some(p) = earliest else {
                self.scratch = std::mem::replace(&mut self.g, g_new);
                return Ok(report);
            };
            integ.undo_step()?;
            self.scratch = g_new;
            if p.t_land_s <= report.t_start_s {
                // The switch is at the start of the step (the previous one ended within
                // rounding of it): cross it there and redo the step.
                self.g[p.index] = p.sign_after * f64::MIN_POSITIVE;
                integ.reevaluate_derivative(rhs, p.t_after_s)?;
            } else {
                self.pending = Some(p);
            }
        }
    }
}

/// A switch found inside a step, to be landed on.
#[derive(Debug, Clone, Copy)]
struct PendingSwitch {
    /// Where the redone step ends, just before the switch, s.
    t_land_s: f64,
    /// Where the derivative that starts the next step is taken, just after it, s.
    t_after_s: f64,
    /// Which switching function.
    index: usize,
    /// Its sign after the switch.
    sign_after: f64,
}

/// Backward differences in the Störmer predictor of a coast. Measured with the 70x70 field
/// alone on three 3-day arcs at 420-700 km: at a 15 s step 6, 8 and 10 differences all land
/// within 1 cm of the tight run; at 20 s, 8 is the best of the three on the 420 km arc
/// (4.5 cm against 7.5 and 15.8 cm); 12 is worse at long steps (its larger weights amplify
/// the field's short-wavelength terms). One evaluation a step (PEC): the second of PECE
/// doubles the cost for no gain at these steps.
const COAST_DIFFERENCES: usize = 8;

/// A segment of constant right-hand side: coast, or one burn.
struct Segment<'a> {
    end_s: f64,
    burn: Option<&'a ScheduledBurn>,
}

/// A coast's Störmer-Cowell grid ([`Propagator::coast_multistep`]): the propagator, the
/// epoch of `t = 0`, the step, the state the coast starts from (its mass and burn
/// integrals carried along), and whether it watches for jumps
/// ([`Dynamics::jump_switching_functions`]).
struct CoastGrid<'p> {
    prop: &'p Propagator,
    t0: Epoch,
    h_s: f64,
    x0: PropVector,
    watch: bool,
}

/// Where a coast's samples go: every `output_step_s` from `next_sample` up to the
/// coast's end `t_end_s` and before the span's `span_s`.
struct CoastSamples<'s> {
    output_step_s: Option<f64>,
    next_sample: &'s mut f64,
    span_s: f64,
    t_end_s: f64,
    samples: &'s mut Vec<SpacecraftState>,
}

impl CoastSamples<'_> {
    /// The samples between the grid points `p0` and `p1`, by Hermite interpolation.
    fn emit(&mut self, grid: &CoastGrid, p0: &GridPoint, p1: &GridPoint) {
        let next_sample = &mut *self.next_sample;
        if let Some(hs) = self.output_step_s {
            while *next_sample <= p1.t_s.min(self.t_end_s) && *next_sample < self.span_s {
                let (r, v) = hermite(p0, p1, *next_sample);
                self.samples.push(to_state(
                    grid.t0 + Duration::from_seconds(*next_sample),
                    &grid.with(&r, &v),
                ));
                *next_sample += hs;
            }
        }
    }
}

/// The grid point at `t_s` of the state `x` with derivative `f`.
fn grid_point(t_s: f64, x: &PropVector, f: &PropVector) -> GridPoint {
    GridPoint {
        t_s,
        r: Vector3::new(x[0], x[1], x[2]),
        v: Vector3::new(x[3], x[4], x[5]),
        a: Vector3::new(f[3], f[4], f[5]),
    }
}

impl CoastGrid<'_> {
    /// The coast's state vector with position `r` and velocity `v`.
    fn with(&self, r: &Vector3<f64>, v: &Vector3<f64>) -> PropVector {
        let mut xs = self.x0;
        xs.fixed_rows_mut::<3>(0).copy_from(r);
        xs.fixed_rows_mut::<3>(3).copy_from(v);
        xs
    }

    /// The acceleration at `(t_s, r, v)` with the inputs (space weather) read at
    /// `inputs_t_s`.
    fn accel_inputs_at(
        &self,
        t_s: f64,
        r: &Vector3<f64>,
        v: &Vector3<f64>,
        inputs_t_s: f64,
    ) -> Result<Vector3<f64>> {
        let f = self
            .prop
            .rhs_with_inputs_at(self.t0, None, t_s, &self.with(r, v), inputs_t_s)?;
        Ok::<_, ApsisError>(Vector3::new(f[3], f[4], f[5]))
    }

    /// The jump switches at time `t_s` on the path extrapolated from `p`: the inputs that
    /// step are read by time, so the state only has to be near the orbit.
    fn jump_values(&self, p: &GridPoint, t_s: f64, out: &mut Vec<f64>) -> Result<()> {
        let dt = t_s - p.t_s;
        let r = p.r + p.v * dt + p.a * (0.5 * dt * dt);
        let v = p.v + p.a * dt;
        let st = to_state(self.t0 + Duration::from_seconds(t_s), &self.with(&r, &v));
        self.prop.dynamics.jump_switching_functions(&st, out)
    }

    /// The first zero of a jump switch in `(p.t, p.t + h]`, if any.
    fn find_jump(&self, p: &GridPoint, g0: &[f64], g1: &[f64]) -> Result<Option<f64>> {
        let mut first: Option<f64> = None;
        for i in 0..g0.len() {
            if g0[i] == 0.0 || (g0[i] < 0.0) == (g1[i] < 0.0) {
                continue;
            }
            let mut buf = Vec::new();
            let t_root = crate::integrate::events::locate_root(
                |ts| {
                    self.jump_values(p, ts, &mut buf)?;
                    Ok(buf[i])
                },
                p.t_s,
                g0[i],
                p.t_s + self.h_s,
                g1[i],
                SWITCH_TOLERANCE_S,
            )?;
            first = Some(first.map_or(t_root, |f: f64| f.min(t_root)));
        }
        Ok(first)
    }

    /// The accelerations of the grid points under the inputs read at `t_after`, in place.
    fn reread(&self, points: &mut [GridPoint], t_after: f64) -> Result<u64> {
        for p in points.iter_mut() {
            p.a = self.accel_inputs_at(p.t_s, &p.r, &p.v, t_after)?;
        }
        Ok(points.len() as u64)
    }

    /// The start of the grid from `t_start_s`: `k` steps of DOP853 at a tight tolerance,
    /// ending on every switch. Returns the window of its `k + 1` points, the correction
    /// the first multistep step owes a jump in the start's last interval, and the jump
    /// switches at the window's end.
    fn start(
        &self,
        t_start_s: f64,
        stats: &mut IntegratorStats,
    ) -> Result<(Vec<GridPoint>, StepCorrection, Vec<f64>)> {
        let (t0, h_s, x0) = (self.t0, self.h_s, self.x0);
        let k = COAST_DIFFERENCES;
        // The start: k steps of DOP853, tight, ending on every switch. The first step
        // tried is the grid step itself, not Hairer's HINIT estimate: at 1e-13 DOP853
        // accepts a 15-30 s step of a LEO coast at once (none of the starts of 30
        // campaign Monte Carlo trials rejected one), where HINIT's few-second first
        // guess took about 13 steps instead of 9 to reach the k grid points (162
        // evaluations a start instead of 108). Every step still meets the 1e-13
        // tolerance, so the start's error stays far below the multistep's own.
        let mut opts = self.prop.settings.options();
        opts.rtol = 1e-13;
        opts.atol.fixed_rows_mut::<6>(0).fill(1e-13);
        opts.max_step_s = h_s;
        opts.initial_step_s = Some(h_s);
        let mut rhs = |ts: f64, xs: &PropVector| self.prop.rhs(t0, None, ts, xs);
        let mut integ = Dop853::new(&mut rhs, t_start_s, x0, opts)?;
        let mut switches = Switches::new(self.prop, t0, t_start_s, &x0)?;
        let mut window: Vec<GridPoint> = vec![grid_point(t_start_s, &x0, integ.derivative())];
        // The correction the next multistep step owes a jump behind it.
        let mut pending = StepCorrection::default();
        let (mut g_prev, mut g_new) = (Vec::new(), Vec::new());
        if self.watch {
            self.jump_values(&window[0], t_start_s, &mut g_prev)?;
        }
        for j in 1..=k {
            let tj = t_start_s + j as f64 * h_s;
            while integ.t_s() < tj {
                switches.step(&mut integ, &mut rhs, tj)?;
            }
            let pj = grid_point(tj, integ.state(), integ.derivative());
            if self.watch {
                self.jump_values(&pj, tj, &mut g_new)?;
                let before = window[j - 1];
                if let Some(t_jump) = self.find_jump(&before, &g_prev, &g_new)? {
                    // Every point before the jump under the new inputs.
                    stats.rhs_evaluations += self.reread(&mut window, t_jump + SWITCH_SIDE_S)?;
                    // In the last interval of the start, the first multistep step's
                    // second difference reaches back before the jump.
                    if j == k {
                        pending = JumpCorrection::new(
                            window[j - 1].a - before.a,
                            t_jump - before.t_s,
                            h_s,
                        )
                        .second;
                    }
                }
                std::mem::swap(&mut g_prev, &mut g_new);
            }
            window.push(pj);
        }
        stats.add(&integ.stats());
        Ok((window, pending, g_prev))
    }

    /// The multistep steps from the start's `window` (its `pending` correction and jump
    /// switches `g_prev`) to the coast's end, where the state is interpolated.
    fn multistep(
        &self,
        mut window: Vec<GridPoint>,
        mut pending: StepCorrection,
        mut g_prev: Vec<f64>,
        t_start_s: f64,
        out: &mut CoastSamples,
        stats: &mut IntegratorStats,
    ) -> Result<PropVector> {
        let (h_s, k) = (self.h_s, COAST_DIFFERENCES);
        let mut accel =
            |t_s: f64, r: &Vector3<f64>, v: &Vector3<f64>| self.accel_inputs_at(t_s, r, v, t_s);
        let mut g_new = Vec::new();
        let mut sc = StormerCowell::new(StormerWeights::new(k), h_s, &window, false);
        // The last k + 1 grid points, newest last.
        let mut j = k;
        loop {
            let last = window[k];
            let t_next = t_start_s + (j + 1) as f64 * h_s;
            let mut correction = std::mem::take(&mut pending);
            if self.watch {
                self.jump_values(&last, t_next, &mut g_new)?;
                if let Some(t_jump) = self.find_jump(&last, &g_prev, &g_new)? {
                    stats.rhs_evaluations += self.reread(&mut window, t_jump + SWITCH_SIDE_S)?;
                    let history: Vec<Vector3<f64>> = window.iter().rev().map(|p| p.a).collect();
                    sc.replace_history(&history);
                    let jc = JumpCorrection::new(window[k].a - last.a, t_jump - last.t_s, h_s);
                    correction.d_km += jc.first.d_km;
                    correction.v_kms += jc.first.v_kms;
                    pending = jc.second;
                }
                std::mem::swap(&mut g_prev, &mut g_new);
            }
            let p = sc.step_corrected(&mut accel, t_next, &correction)?;
            stats.rhs_evaluations += 1;
            stats.accepted_steps += 1;
            out.emit(self, &window[k], &p);
            window.rotate_left(1);
            window[k] = p;
            j += 1;
            if p.t_s >= out.t_end_s {
                let (r, v) = hermite(&window[k - 1], &window[k], out.t_end_s);
                return Ok(self.with(&r, &v));
            }
        }
    }
}

impl Propagator {
    /// A propagator over `dynamics` with the given integrator settings, sampling
    /// thrust histories every 1 s.
    pub fn new(dynamics: Arc<Dynamics>, settings: PropagatorSettings) -> Self {
        Self {
            dynamics,
            settings,
            thrust_sample_step_s: 1.0,
        }
    }

    /// The right-hand side at `t_s` seconds after `t0`.
    fn rhs(
        &self,
        t0: Epoch,
        burn: Option<&ScheduledBurn>,
        t_s: f64,
        x: &PropVector,
    ) -> Result<PropVector> {
        self.rhs_with_inputs_at(t0, burn, t_s, x, t_s)
    }

    /// [`Self::rhs`] with the stepwise inputs read at `inputs_t_s`
    /// ([`Environment::inputs_epoch`]).
    fn rhs_with_inputs_at(
        &self,
        t0: Epoch,
        burn: Option<&ScheduledBurn>,
        t_s: f64,
        x: &PropVector,
        inputs_t_s: f64,
    ) -> Result<PropVector> {
        let epoch = t0 + Duration::from_seconds(t_s);
        let state = to_state(epoch, x);
        if !x.iter().all(|c| c.is_finite()) || x[6] <= 0.0 {
            return Err(ApsisError::Integration {
                t_s,
                reason: "non-finite state or non-positive mass".into(),
            });
        }
        let env = if inputs_t_s == t_s {
            self.dynamics.environment(epoch)?
        } else {
            self.dynamics
                .environment_with_inputs_at(epoch, t0 + Duration::from_seconds(inputs_t_s))?
        };
        let mut a = self.dynamics.acceleration_kms2(&env, &state)?;
        let mut dx = PropVector::zeros();
        if let Some(b) = burn {
            let th = b.source.thrust(epoch, &state)?;
            a += th.acceleration_kms2;
            dx[6] = -th.mass_flow_kg_s;
            dx[7] = th.acceleration_kms2.norm();
            dx[8] = th.thrust_per_jet_n;
        }
        dx[0] = x[3];
        dx[1] = x[4];
        dx[2] = x[5];
        dx[3] = a.x;
        dx[4] = a.y;
        dx[5] = a.z;
        Ok(dx)
    }

    /// Propagate `initial` to `end`, executing `burns` (in time order, not
    /// overlapping, inside the span), and sampling the trajectory every
    /// `output_step_s` seconds when given (the final state is always the last
    /// sample).
    pub fn propagate(
        &self,
        initial: &SpacecraftState,
        end: Epoch,
        burns: &[ScheduledBurn],
        output_step_s: Option<f64>,
    ) -> Result<Propagation> {
        // Elapsed time counts in TAI so that sums and differences are exact
        // (hifitime differences of UTC epochs ignore leap seconds).
        let t0 = initial.epoch.to_time_scale(TimeScale::TAI);
        let span_s = (end.to_tai_duration() - t0.to_tai_duration()).to_seconds();
        if !span_s.is_finite() || span_s < 0.0 {
            return Err(ApsisError::invalid(
                "propagation",
                "end epoch",
                end,
                format!("must not precede the initial epoch {t0}"),
            ));
        }
        let segments = self.segments(t0, span_s, burns)?;
        let mut x = to_prop(initial);
        let mut t = 0.0;
        let mut samples = Vec::new();
        let mut next_sample = 0.0;
        let step = output_step_s.filter(|s| *s > 0.0);
        if step.is_some() {
            samples.push(*initial);
            next_sample = step.unwrap_or(0.0);
        }
        let mut burns_out = Vec::new();
        let mut stats = IntegratorStats::default();
        for seg in &segments {
            if seg.end_s <= t {
                continue;
            }
            if let (None, Some(h)) = (seg.burn, self.settings.coast_step_s) {
                if let Some(x_end) = self.coast_multistep(
                    t0,
                    h,
                    t,
                    seg.end_s,
                    x,
                    step,
                    &mut next_sample,
                    span_s,
                    &mut samples,
                    &mut stats,
                )? {
                    x = x_end;
                    t = seg.end_s;
                    continue;
                }
            }
            let (t_end, x_end, burn) = self.dop853_segment(
                t0,
                seg,
                (t, x),
                step,
                &mut next_sample,
                span_s,
                &mut samples,
                &mut stats,
            )?;
            x = x_end;
            burns_out.extend(burn);
            t = t_end;
        }
        let final_state = to_state(end.to_time_scale(initial.epoch.time_scale), &x);
        if step.is_some() {
            samples.push(final_state);
        }
        Ok(Propagation {
            final_state,
            samples,
            burns: burns_out,
            stats,
        })
    }

    /// The DOP853 options of a segment (a burn when `burn`).
    ///
    /// A coast (too short for a grid, or the stretch of one after a switch) tries the
    /// step limit first, not Hairer's HINIT: at these tolerances HINIT's
    /// `(0.01 / |f / sk|)^(1/8)` is about 0.08 s for a LEO state (|f| / sk near 1e7),
    /// and growing by at most 6x a step took five steps to reach the limit (a 37 s
    /// coast cost 4.9 steps, 61 evaluations). A coast's right-hand side is smooth
    /// between the switches every step ends on, and a first step too long for the
    /// tolerance is rejected and shortened like any other. Burns keep HINIT: their
    /// thrust has kinks (a tabulated thrust curve's knots, a replayed history's
    /// records) that a first step over the whole burn would straddle unseen (tried:
    /// the 10 s and 20 s calibration burns' delta-V then moved by 6e-5 of itself, six
    /// times the calibration test's tolerance). Campaign Monte Carlo, 100 trials:
    /// 11.95 -> 9.78 s of CPU; each trial's margin moves by at most 5.4e-5 kg (rms
    /// 5.7e-6 kg, against a spread of 1.15 kg), its final mean apsides by at most 5 cm.
    fn segment_options(&self, burn: bool) -> IntegratorOptions<N_PROP> {
        let mut opts = self.settings.options();
        if !burn {
            opts.initial_step_s = Some(opts.max_step_s);
        }
        opts
    }

    /// One segment by DOP853 from `(t, x)` to its end, sampling every `step` (from
    /// `next_sample`, before `span_s`) and, in a burn, the thrust every
    /// `thrust_sample_step_s`. Returns the end time and state, and the burn's execution
    /// when the segment is a burn.
    #[allow(clippy::too_many_arguments)]
    fn dop853_segment(
        &self,
        t0: Epoch,
        seg: &Segment,
        (t, mut x): (f64, PropVector),
        step: Option<f64>,
        next_sample: &mut f64,
        span_s: f64,
        samples: &mut Vec<SpacecraftState>,
        stats: &mut IntegratorStats,
    ) -> Result<(f64, PropVector, Option<BurnExecution>)> {
        let opts = self.segment_options(seg.burn.is_some());
        let mut rhs = |ts: f64, xs: &PropVector| self.rhs(t0, seg.burn, ts, xs);
        let mut burn = None;
        let mut integ = Dop853::new(&mut rhs, t, x, opts)?;
        let start_state = to_state(t0 + Duration::from_seconds(t), &x);
        let mut thrust_samples = Vec::new();
        let mut next_thrust = t;
        if seg.burn.is_some() {
            x[7] = 0.0;
            x[8] = 0.0;
            integ.restart(&mut rhs, t, x)?;
        }
        let mut switches = Switches::new(self, t0, t, &x)?;
        while integ.t_s() < seg.end_s {
            let report = switches.step(&mut integ, &mut rhs, seg.end_s)?;
            let need_sample = step.is_some() && *next_sample <= report.t_end_s;
            let need_thrust = seg.burn.is_some() && next_thrust <= report.t_end_s;
            if need_sample || need_thrust {
                let dense = *integ.dense_output(&mut rhs)?;
                if let Some(h) = step {
                    while *next_sample <= report.t_end_s && *next_sample < span_s {
                        let xs = dense.eval(*next_sample);
                        samples.push(to_state(t0 + Duration::from_seconds(*next_sample), &xs));
                        *next_sample += h;
                    }
                }
                if let Some(b) = seg.burn {
                    while next_thrust <= report.t_end_s && next_thrust <= seg.end_s {
                        let xs = dense.eval(next_thrust);
                        let ep = t0 + Duration::from_seconds(next_thrust);
                        let th = b.source.thrust(ep, &to_state(ep, &xs))?;
                        let f_n = th.acceleration_kms2 * (xs[6] * 1e3);
                        thrust_samples.push((next_thrust - t, f_n, th.mass_flow_kg_s));
                        next_thrust += self.thrust_sample_step_s;
                    }
                }
            }
        }
        stats.add(&integ.stats());
        let t_end = integ.t_s();
        x = *integ.state();
        if let Some(b) = seg.burn {
            let end_state = to_state(t0 + Duration::from_seconds(t_end), &x);
            // The last thrust sample sits exactly at cut-off so a replay covers the burn.
            let last = thrust_samples.last().map(|s| s.0).unwrap_or(-1.0);
            if (b.duration_s - last).abs() > 1e-9 {
                let th = b.source.thrust(end_state.epoch, &end_state)?;
                thrust_samples.push((
                    b.duration_s,
                    th.acceleration_kms2 * (x[6] * 1e3),
                    th.mass_flow_kg_s,
                ));
            }
            burn = Some(BurnExecution {
                start: start_state,
                end: end_state,
                duration_s: b.duration_s,
                fuel_used_kg: start_state.mass_kg - end_state.mass_kg,
                delta_v_m_s: x[7] * 1e3,
                mean_thrust_per_jet_n: if b.duration_s > 0.0 {
                    x[8] / b.duration_s
                } else {
                    0.0
                },
                thrust_samples,
            });
        }
        Ok((t_end, x, burn))
    }

    /// A coast on a fixed Störmer-Cowell grid from `t_start_s` to `t_end_s`
    /// ([`crate::integrate::stormer`]). The grid starts with `k` steps of DOP853 at a tight
    /// tolerance (ending on every switch, as any DOP853 step does) and then costs one force
    /// evaluation a step. Kinks of the acceleration (shadow edges) are integrated through.
    /// At a jump (a space-weather step at `t*`) the grid carries on: the history is
    /// re-evaluated with the inputs just past `t*` and the two steps that reach back
    /// before `t*` are corrected ([`JumpCorrection`]). A fresh start there instead would
    /// kick the orbit: an exact start differs from the method's own solution by its error
    /// on the 70x70 field's short wavelengths (measured: 0.3 m in 3 days at 420 km with
    /// restarts every 3 hours, against 1 cm without). Returns the state at `t_end_s`, or
    /// `None` when the coast is too short for a grid.
    #[allow(clippy::too_many_arguments)]
    fn coast_multistep(
        &self,
        t0: Epoch,
        h_s: f64,
        t_start_s: f64,
        t_end_s: f64,
        x0: PropVector,
        output_step_s: Option<f64>,
        next_sample: &mut f64,
        span_s: f64,
        samples: &mut Vec<SpacecraftState>,
        stats: &mut IntegratorStats,
    ) -> Result<Option<PropVector>> {
        let k = COAST_DIFFERENCES;
        if ((t_end_s - t_start_s) / h_s).ceil() < (3 * k) as f64 {
            return Ok(None);
        }
        let watch = self.settings.stop_at_switches && self.dynamics.switch_jumps().contains(&true);
        let grid = CoastGrid {
            prop: self,
            t0,
            h_s,
            x0,
            watch,
        };
        let mut out = CoastSamples {
            output_step_s,
            next_sample,
            span_s,
            t_end_s,
            samples,
        };
        let (window, pending, g_prev) = grid.start(t_start_s, stats)?;
        for w in window.windows(2) {
            out.emit(&grid, &w[0], &w[1]);
        }
        grid.multistep(window, pending, g_prev, t_start_s, &mut out, stats)
            .map(Some)
    }

    fn segments<'a>(
        &self,
        t0: Epoch,
        span_s: f64,
        burns: &'a [ScheduledBurn],
    ) -> Result<Vec<Segment<'a>>> {
        let mut segs = Vec::new();
        let mut last_end = 0.0;
        for (i, b) in burns.iter().enumerate() {
            if !(b.duration_s.is_finite() && b.duration_s >= 0.0) {
                return Err(ApsisError::invalid(
                    "burn schedule",
                    format!("burn {} duration_s", i + 1),
                    b.duration_s,
                    "must be finite and not negative",
                ));
            }
            let start_s = (b.start.to_tai_duration() - t0.to_tai_duration()).to_seconds();
            let end_s = start_s + b.duration_s;
            if start_s < last_end - 1e-9 || end_s > span_s + 1e-9 {
                return Err(ApsisError::invalid(
                    "burn schedule",
                    format!("burn {} start", i + 1),
                    b.start,
                    "burns must be in time order, not overlap, and lie inside the propagation span",
                ));
            }
            if b.duration_s == 0.0 {
                continue;
            }
            segs.push(Segment {
                end_s: start_s,
                burn: None,
            });
            segs.push(Segment {
                end_s,
                burn: Some(b),
            });
            last_end = end_s;
        }
        segs.push(Segment {
            end_s: span_s,
            burn: None,
        });
        Ok(segs)
    }

    /// The first occurrence after `initial` (within `search_s` seconds, coasting) of
    /// the apsis of the osculating orbit: `Crossing::Falling` of `r.v` for apoapsis,
    /// `Crossing::Rising` for periapsis. Returns the state there.
    pub fn next_apsis(
        &self,
        initial: &SpacecraftState,
        apoapsis: bool,
        search_s: f64,
    ) -> Result<Option<SpacecraftState>> {
        let t0 = initial.epoch.to_time_scale(TimeScale::TAI);
        let mut rhs = |ts: f64, xs: &PropVector| self.rhs(t0, None, ts, xs);
        let mut integ = Dop853::new(&mut rhs, 0.0, to_prop(initial), self.settings.options())?;
        let dir = if apoapsis {
            Crossing::Falling
        } else {
            Crossing::Rising
        };
        let mut events = [Event::new("apsis", dir, true, |_t, x: &PropVector| {
            x[0] * x[3] + x[1] * x[4] + x[2] * x[5]
        })];
        let sol = integ.integrate_with_events(&mut rhs, search_s, &mut events)?;
        Ok(sol
            .events
            .first()
            .map(|e| to_state(t0 + Duration::from_seconds(e.t_s), &e.state)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The switching functions computed from the reduced environments
    /// ([`Dynamics::switching_functions`], [`Dynamics::jump_switching_functions`]) equal,
    /// bit for bit, the ones every model gives from the full environment (the direct
    /// computation), on the paper's full force model (70x70, Jacchia-Roberts with CSSI
    /// weather, conical shadow, Sun and Moon) at states over a day that cross the shadow
    /// and several space-weather steps.
    #[test]
    fn reduced_switch_environments_give_the_full_ones() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/problems/fermi-2022-table2-mc.toml"
        );
        let problem = crate::schema::problem::Problem::from_file(std::path::Path::new(path))
            .expect("problem");
        let initial = crate::scenario::initial_state(&problem).expect("initial state");
        let end = initial.epoch + Duration::from_days(1.0);
        let scenario = crate::scenario::Scenario::new(problem, end).expect("scenario");
        let prop = scenario.propagator().expect("propagator");
        let dynamics = &prop.dynamics;
        let samples = prop
            .propagate(&scenario.initial, end, &[], Some(97.0))
            .expect("propagation")
            .samples;
        let jumps = dynamics.switch_jumps();
        // Drag's space-weather steps (jumps) and the two shadow edges (not jumps).
        assert!(jumps.contains(&true) && jumps.contains(&false), "{jumps:?}");
        let (mut got, mut got_jumps) = (Vec::new(), Vec::new());
        let (mut shadow_signs, mut weather_values) = (Vec::new(), Vec::new());
        for s in &samples {
            let env = dynamics.environment(s.epoch).expect("environment");
            let mut direct = Vec::new();
            for f in &dynamics.forces {
                f.switching_functions(&env, s, &mut direct);
            }
            dynamics.switching_functions(s, &mut got).expect("switches");
            dynamics
                .jump_switching_functions(s, &mut got_jumps)
                .expect("jump switches");
            let bits = |v: &[f64]| v.iter().map(|g| g.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&direct), "at {}", s.epoch);
            let direct_jumps: Vec<f64> = direct
                .iter()
                .zip(&jumps)
                .map(|(g, j)| if *j { *g } else { 1.0 })
                .collect();
            assert_eq!(bits(&got_jumps), bits(&direct_jumps), "at {}", s.epoch);
            for (g, j) in direct.iter().zip(&jumps) {
                if *j {
                    weather_values.push(*g);
                } else {
                    shadow_signs.push(*g < 0.0);
                }
            }
        }
        // The samples do see both sides of a shadow edge and more than one weather value.
        assert!(shadow_signs.contains(&true) && shadow_signs.contains(&false));
        weather_values.dedup();
        assert!(weather_values.len() > 2, "{weather_values:?}");
    }

    /// A DOP853 coast too short for a grid starts at its step limit
    /// ([`Propagator::dop853_segment`]): a 110 s coast at the defaults (rel 1e-10, 60 s)
    /// from the Table 2 initial state, which crosses the two shadow edges at 57.2 s and
    /// 67.4 s, takes three steps (0-57.2-67.4-110 s; five accepted, two of them undone
    /// to land on the edges) and 69 evaluations, and ends 3.3e-11 km from a run at rel
    /// 1e-13 with 5 s steps. (From HINIT's 0.08 s first guess, growing at most 6x a step,
    /// the campaign Monte Carlo's 37 s coasts took 4.9 steps.)
    #[test]
    fn short_coast_starts_at_the_step_limit_and_keeps_its_accuracy() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/problems/fermi-2022-table2-mc.toml"
        );
        let problem = crate::schema::problem::Problem::from_file(std::path::Path::new(path))
            .expect("problem");
        let initial = crate::scenario::initial_state(&problem).expect("initial state");
        let end = initial.epoch + Duration::from_seconds(110.0);
        let scenario = crate::scenario::Scenario::new(problem, end).expect("scenario");
        let mut prop = scenario.propagator().expect("propagator");
        prop.settings = PropagatorSettings::default();
        let run = prop
            .propagate(&scenario.initial, end, &[], None)
            .expect("coast");
        let mut tight = prop.clone();
        tight.settings.rel_tol = 1e-13;
        tight.settings.abs_tol = 1e-13;
        tight.settings.max_step_s = 5.0;
        let reference = tight
            .propagate(&scenario.initial, end, &[], None)
            .expect("reference");
        let miss_km = (run.final_state.position_km - reference.final_state.position_km).norm();
        eprintln!(
            "110 s coast: {} steps, {} rejected, {} evaluations; {miss_km:e} km from the tight run",
            run.stats.accepted_steps, run.stats.rejected_steps, run.stats.rhs_evaluations
        );
        assert!(run.stats.accepted_steps <= 5, "{:?}", run.stats);
        // 3.3e-11 km achieved.
        assert!(miss_km < 3e-10, "{miss_km} km");
    }

    /// A model that read what its [`ForceModel::switch_inputs`] leaves out would get NaN:
    /// the shadow switches from an epochs-only environment are not finite.
    #[test]
    fn epochs_only_environment_poisons_the_geometry() {
        let epoch = crate::time::parse_epoch("07 Aug 2022 04:36:09.000").expect("epoch");
        let env = Environment::epochs_only(epoch);
        assert!(env.sun_eme2000_km.iter().all(|c| c.is_nan()));
        assert!(env.eme2000_to_ecef.iter().all(|c| c.is_nan()));
        assert!(env.earth_omega_eme2000_rad_s.iter().all(|c| c.is_nan()));
        assert_eq!(env.inputs_epoch, epoch);
        let g = crate::dynamics::srp::conical_shadow_switches_rad(
            &Vector3::new(7000.0, 0.0, 0.0),
            &env.sun_eme2000_km,
            crate::constants::R_SUN_KM,
            crate::constants::R_EARTH_KM,
        );
        assert!(g.iter().all(|x| x.is_nan()), "{g:?}");
    }
}
