//! Finite and impulsive burns.
//!
//! ## Finite burn, right-hand side
//! During a burn the equations of motion gain (the propagator adds these to gravity,
//! drag, ...):
//!
//! ```text
//! dv/dt += 1e-3 * T(m_f) / m * u_EME2000      (km/s^2; T in N, m in kg)
//! dm/dt  = -mdot(m_f)                          (kg/s)
//! ```
//!
//! where `m_f = m - m_dry` is the fuel left, `T` and `mdot` come from
//! [`PropulsionSystem::performance`] and `u` is the burn direction, a unit vector in
//! a local frame rotated into EME2000 with the current position and velocity:
//!
//! * VNB (GMAT `Axes = VNB`): `V = v/|v|`, `N = (r x v)/|r x v|`, `B = V x N`.
//!   The paper's AR and PR burns are `+V` (posigrade), AL and PL are `-V`.
//! * RIC: `R = r/|r|`, `C = (r x v)/|r x v|`, `I = C x R`.
//! * Inertial: the vector is already in EME2000.
//!
//! ## Burn summary
//! Since thrust and mass flow depend only on the fuel left, a burn's fuel use,
//! delta-V `integral T/m dt`, and mean thrust follow from the mass equation alone;
//! [`simulate_burn`] integrates them with classical RK4 steps of at most 1 s.
//! With constant thrust and Isp the results reduce to `fuel = mdot t` and the
//! rocket equation `dV = c ln(m0/m1)` with `c = T/mdot` (`TSF g0 Isp` in GMAT's
//! convention); the tests check both.

use hifitime::{Duration, Epoch};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::thruster::{Performance, PropulsionSystem};
use crate::{ApsisError, Result, SpacecraftState};

const CONTEXT: &str = "finite burn";

/// Longest RK4 step of the burn-summary integrators, s. The mass flow changes by
/// well under 1e-3 of itself per second on Fermi, so RK4's error at 1 s is far
/// below a microgram.
const MAX_SUMMARY_STEP_S: f64 = 1.0;

/// Frame in which a burn direction is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LocalFrame {
    /// Velocity, orbit Normal, Binormal (GMAT `VNB`).
    Vnb,
    /// Radial, In-track, Cross-track.
    Ric,
    /// EME2000 (EarthMJ2000Eq) axes.
    Inertial,
}

/// Raw serde form of a [`ThrustDirection`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDirection {
    /// Frame of `vector`.
    frame: LocalFrame,
    /// Direction components in `frame` (normalised on reading; must not be zero).
    vector: [f64; 3],
}

/// A thrust direction: a unit vector in a local frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawDirection", into = "RawDirection")]
pub struct ThrustDirection {
    frame: LocalFrame,
    unit: Vector3<f64>,
}

impl TryFrom<RawDirection> for ThrustDirection {
    type Error = ApsisError;
    fn try_from(raw: RawDirection) -> Result<Self> {
        Self::new(raw.frame, Vector3::from(raw.vector))
    }
}

impl From<ThrustDirection> for RawDirection {
    fn from(d: ThrustDirection) -> Self {
        Self {
            frame: d.frame,
            vector: [d.unit.x, d.unit.y, d.unit.z],
        }
    }
}

impl ThrustDirection {
    /// A direction along `vector` (any non-zero length) in `frame`.
    pub fn new(frame: LocalFrame, vector: Vector3<f64>) -> Result<Self> {
        let norm = vector.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return Err(ApsisError::invalid(
                CONTEXT,
                "direction.vector",
                format!("[{}, {}, {}]", vector.x, vector.y, vector.z),
                "must be finite and non-zero",
            ));
        }
        Ok(Self {
            frame,
            unit: vector / norm,
        })
    }

    /// Along the velocity, VNB `+V` (the paper's AR and PR burns).
    pub fn posigrade() -> Self {
        Self {
            frame: LocalFrame::Vnb,
            unit: Vector3::x(),
        }
    }

    /// Against the velocity, VNB `-V` (the paper's AL and PL burns).
    pub fn retrograde() -> Self {
        Self {
            frame: LocalFrame::Vnb,
            unit: -Vector3::x(),
        }
    }

    /// The frame of the direction.
    pub fn frame(&self) -> LocalFrame {
        self.frame
    }

    /// The unit vector in [`Self::frame`].
    pub fn unit(&self) -> Vector3<f64> {
        self.unit
    }

    /// The unit vector in EME2000 for a spacecraft at `position_km`, `velocity_kms`
    /// (EME2000, relative to the Earth).
    pub fn to_eme2000(
        &self,
        position_km: &Vector3<f64>,
        velocity_kms: &Vector3<f64>,
    ) -> Result<Vector3<f64>> {
        Ok(match self.frame {
            LocalFrame::Inertial => self.unit,
            frame => local_axes_eme2000(frame, position_km, velocity_kms)? * self.unit,
        })
    }
}

/// The paper's four burn types (Section 2.3): all purely posigrade or retrograde.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BurnType {
    /// Apoapsis raise: posigrade (near periapsis).
    #[serde(rename = "AR")]
    ApoapsisRaise,
    /// Apoapsis lowering: retrograde.
    #[serde(rename = "AL")]
    ApoapsisLower,
    /// Periapsis raise: posigrade (near apoapsis).
    #[serde(rename = "PR")]
    PeriapsisRaise,
    /// Periapsis lowering: retrograde.
    #[serde(rename = "PL")]
    PeriapsisLower,
}

impl BurnType {
    /// VNB `+V` for raises, `-V` for lowerings.
    pub fn direction(self) -> ThrustDirection {
        match self {
            Self::ApoapsisRaise | Self::PeriapsisRaise => ThrustDirection::posigrade(),
            Self::ApoapsisLower | Self::PeriapsisLower => ThrustDirection::retrograde(),
        }
    }
}

/// Columns of the local axes (VNB or RIC) expressed in EME2000: multiply a local
/// vector by this matrix to get it in EME2000.
fn local_axes_eme2000(
    frame: LocalFrame,
    position_km: &Vector3<f64>,
    velocity_kms: &Vector3<f64>,
) -> Result<Matrix3<f64>> {
    // The axes come from `frames::local`, which also refuses a state without an
    // orbit plane (zero, non-finite or rectilinear), for every frame alike.
    use crate::frames::local as axes;
    Ok(match frame {
        LocalFrame::Vnb => axes::vnb_axes(position_km, velocity_kms)?,
        LocalFrame::Ric => axes::ric_axes(position_km, velocity_kms)?,
        LocalFrame::Inertial => {
            axes::vnb_axes(position_km, velocity_kms)?;
            Matrix3::identity()
        }
    })
}

/// A finite burn: all jets fire from `start` for `duration_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FiniteBurn {
    /// Ignition epoch.
    pub start: Epoch,
    /// Burn duration, s (> 0).
    pub duration_s: f64,
    /// Thrust direction.
    pub direction: ThrustDirection,
}

impl FiniteBurn {
    /// A validated burn.
    pub fn new(start: Epoch, duration_s: f64, direction: ThrustDirection) -> Result<Self> {
        let burn = Self {
            start,
            duration_s,
            direction,
        };
        burn.validate()?;
        Ok(burn)
    }

    /// Check the duration.
    pub fn validate(&self) -> Result<()> {
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return Err(ApsisError::invalid(
                CONTEXT,
                "duration_s",
                self.duration_s,
                "must be finite and > 0",
            ));
        }
        Ok(())
    }

    /// Cut-off epoch.
    pub fn end(&self) -> Epoch {
        self.start + Duration::from_seconds(self.duration_s)
    }

    /// Whether the jets fire at `epoch` (start included, end excluded).
    pub fn is_active(&self, epoch: Epoch) -> bool {
        epoch >= self.start && epoch < self.end()
    }

    /// The burn's contribution to the equations of motion at `state`.
    pub fn contribution(
        &self,
        system: &PropulsionSystem,
        state: &SpacecraftState,
        dry_mass_kg: f64,
    ) -> Result<ThrustContribution> {
        thrust_contribution(
            system,
            &self.direction,
            &state.position_km,
            &state.velocity_kms,
            state.mass_kg,
            dry_mass_kg,
        )
    }
}

/// What a firing burn adds to the state derivative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustContribution {
    /// Thrust acceleration in EME2000, km/s^2.
    pub acceleration_kms2: Vector3<f64>,
    /// Time derivative of the total mass, kg/s (negative while firing).
    pub mass_rate_kg_s: f64,
    /// Unit thrust direction in EME2000.
    pub direction_eme2000: Vector3<f64>,
    /// Thrust, mass flow, Isp and tank pressure at this state.
    pub performance: Performance,
}

/// Thrust acceleration (EME2000, km/s^2) and `dm/dt` for a spacecraft of total mass
/// `mass_kg` and dry mass `dry_mass_kg` (the fuel left is the difference) at
/// `position_km`, `velocity_kms` (EME2000). No allocation on success.
pub fn thrust_contribution(
    system: &PropulsionSystem,
    direction: &ThrustDirection,
    position_km: &Vector3<f64>,
    velocity_kms: &Vector3<f64>,
    mass_kg: f64,
    dry_mass_kg: f64,
) -> Result<ThrustContribution> {
    if !(mass_kg.is_finite() && mass_kg > 0.0) {
        return Err(ApsisError::invalid(
            CONTEXT,
            "mass_kg",
            mass_kg,
            "must be finite and > 0",
        ));
    }
    let performance = system.performance(mass_kg - dry_mass_kg)?;
    let u = direction.to_eme2000(position_km, velocity_kms)?;
    // N / kg = m/s^2; the 1e-3 converts m/s^2 to km/s^2.
    let acceleration_kms2 = u * (performance.thrust_n / mass_kg * 1e-3);
    Ok(ThrustContribution {
        acceleration_kms2,
        mass_rate_kg_s: -performance.mass_flow_kg_s,
        direction_eme2000: u,
        performance,
    })
}

impl ThrustContribution {
    /// Applied thrust vector in EME2000, N (what a GMAT thrust history file with
    /// `ModelThrustAndMassRate` records).
    pub fn thrust_eme2000_n(&self) -> Vector3<f64> {
        self.direction_eme2000 * self.performance.thrust_n
    }
}

/// Rocket equation: fuel, kg, for an impulsive `delta_v_m_s` from a spacecraft of
/// `mass_initial_kg` with effective exhaust velocity `exhaust_velocity_m_s`:
/// `m0 (1 - exp(-dV / c))`.
pub fn fuel_for_delta_v_kg(
    mass_initial_kg: f64,
    delta_v_m_s: f64,
    exhaust_velocity_m_s: f64,
) -> Result<f64> {
    check_rocket("mass_initial_kg", mass_initial_kg, true)?;
    check_rocket("delta_v_m_s", delta_v_m_s, false)?;
    check_rocket("exhaust_velocity_m_s", exhaust_velocity_m_s, true)?;
    // exp_m1 keeps full precision for small dV / c.
    Ok(-mass_initial_kg * (-delta_v_m_s / exhaust_velocity_m_s).exp_m1())
}

/// Rocket equation: impulsive delta-V, m/s, from burning `fuel_kg` out of
/// `mass_initial_kg`: `c ln(m0 / (m0 - fuel))`.
pub fn delta_v_for_fuel_m_s(
    mass_initial_kg: f64,
    fuel_kg: f64,
    exhaust_velocity_m_s: f64,
) -> Result<f64> {
    check_rocket("mass_initial_kg", mass_initial_kg, true)?;
    check_rocket("fuel_kg", fuel_kg, false)?;
    check_rocket("exhaust_velocity_m_s", exhaust_velocity_m_s, true)?;
    if fuel_kg >= mass_initial_kg {
        return Err(ApsisError::invalid(
            "rocket equation",
            "fuel_kg",
            fuel_kg,
            format!("must be less than the initial mass {mass_initial_kg} kg"),
        ));
    }
    // ln_1p keeps full precision for small fuel / m0.
    Ok(-exhaust_velocity_m_s * (-fuel_kg / mass_initial_kg).ln_1p())
}

fn check_rocket(field: &str, value: f64, strictly_positive: bool) -> Result<()> {
    let ok = value.is_finite() && (value > 0.0 || (!strictly_positive && value == 0.0));
    if ok {
        Ok(())
    } else {
        Err(ApsisError::invalid(
            "rocket equation",
            field,
            value,
            if strictly_positive {
                "must be finite and > 0"
            } else {
                "must be finite and >= 0"
            },
        ))
    }
}

/// Summary of one finite burn (the columns of the paper's Table 2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BurnSummary {
    /// Burn duration, s.
    pub duration_s: f64,
    /// Total mass at ignition, kg.
    pub mass_initial_kg: f64,
    /// Total mass at cut-off, kg.
    pub mass_final_kg: f64,
    /// Fuel used, kg.
    pub fuel_used_kg: f64,
    /// Finite-burn delta-V `integral T/m dt`, m/s.
    pub delta_v_m_s: f64,
    /// Time-mean model thrust of one jet `F` (before scale factor and duty cycle), N.
    pub mean_thrust_per_jet_n: f64,
    /// Time-mean total applied thrust, N.
    pub mean_thrust_n: f64,
    /// Tank pressure at ignition, kPa.
    pub pressure_initial_kpa: f64,
    /// Tank pressure at cut-off, kPa.
    pub pressure_final_kpa: f64,
}

/// Integrated quantities along a burn: mass kg, delta-V m/s, impulse of one jet
/// N s, total applied impulse N s.
type BurnState = [f64; 4];

fn burn_rate(system: &PropulsionSystem, dry_mass_kg: f64, y: &BurnState) -> Result<BurnState> {
    let mass_kg = y[0];
    let p = system.performance(mass_kg - dry_mass_kg)?;
    Ok([
        -p.mass_flow_kg_s,
        p.thrust_n / mass_kg,
        p.thrust_per_jet_n,
        p.thrust_n,
    ])
}

fn rk4_step(
    system: &PropulsionSystem,
    dry_mass_kg: f64,
    y: &BurnState,
    h_s: f64,
) -> Result<BurnState> {
    let add = |a: &BurnState, k: &BurnState, s: f64| -> BurnState {
        [
            a[0] + s * k[0],
            a[1] + s * k[1],
            a[2] + s * k[2],
            a[3] + s * k[3],
        ]
    };
    let k1 = burn_rate(system, dry_mass_kg, y)?;
    let k2 = burn_rate(system, dry_mass_kg, &add(y, &k1, 0.5 * h_s))?;
    let k3 = burn_rate(system, dry_mass_kg, &add(y, &k2, 0.5 * h_s))?;
    let k4 = burn_rate(system, dry_mass_kg, &add(y, &k3, h_s))?;
    let mut out = *y;
    for i in 0..4 {
        out[i] += h_s / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    Ok(out)
}

fn check_masses(system: &PropulsionSystem, mass_initial_kg: f64, dry_mass_kg: f64) -> Result<()> {
    if !(dry_mass_kg.is_finite() && dry_mass_kg > 0.0) {
        return Err(ApsisError::invalid(
            CONTEXT,
            "dry_mass_kg",
            dry_mass_kg,
            "must be finite and > 0",
        ));
    }
    if !(mass_initial_kg.is_finite() && mass_initial_kg > dry_mass_kg) {
        return Err(ApsisError::invalid(
            CONTEXT,
            "mass_initial_kg",
            mass_initial_kg,
            format!("must exceed the dry mass {dry_mass_kg} kg"),
        ));
    }
    // The pressure check rejects a fuel load the tank cannot hold.
    system
        .performance(mass_initial_kg - dry_mass_kg)
        .map(|_| ())
}

fn summary(
    system: &PropulsionSystem,
    dry_mass_kg: f64,
    y0: &BurnState,
    y1: &BurnState,
    duration_s: f64,
) -> Result<BurnSummary> {
    Ok(BurnSummary {
        duration_s,
        mass_initial_kg: y0[0],
        mass_final_kg: y1[0],
        fuel_used_kg: y0[0] - y1[0],
        delta_v_m_s: y1[1],
        mean_thrust_per_jet_n: y1[2] / duration_s,
        mean_thrust_n: y1[3] / duration_s,
        pressure_initial_kpa: system.tank().pressure_kpa(y0[0] - dry_mass_kg)?,
        pressure_final_kpa: system.tank().pressure_kpa(y1[0] - dry_mass_kg)?,
    })
}

fn exhausted(err: ApsisError, elapsed_s: f64) -> ApsisError {
    ApsisError::Model {
        model: "finite burn".into(),
        reason: format!("propulsion failed {elapsed_s} s into the burn: {err}"),
    }
}

/// Fuel, delta-V, mean thrust and tank pressures of a burn of `duration_s` from a
/// spacecraft of total mass `mass_initial_kg` and dry mass `dry_mass_kg`.
/// Errors if the tank runs dry.
pub fn simulate_burn(
    system: &PropulsionSystem,
    mass_initial_kg: f64,
    dry_mass_kg: f64,
    duration_s: f64,
) -> Result<BurnSummary> {
    check_masses(system, mass_initial_kg, dry_mass_kg)?;
    if !(duration_s.is_finite() && duration_s > 0.0) {
        return Err(ApsisError::invalid(
            CONTEXT,
            "duration_s",
            duration_s,
            "must be finite and > 0",
        ));
    }
    let steps = (duration_s / MAX_SUMMARY_STEP_S).ceil().max(1.0);
    let h_s = duration_s / steps;
    let y0: BurnState = [mass_initial_kg, 0.0, 0.0, 0.0];
    let mut y = y0;
    for i in 0..steps as usize {
        y = rk4_step(system, dry_mass_kg, &y, h_s).map_err(|e| exhausted(e, i as f64 * h_s))?;
    }
    summary(system, dry_mass_kg, &y0, &y, duration_s)
}

/// The finite burn that gives `delta_v_m_s` (`integral T/m dt`) with the blow-down
/// thrust, from total mass `mass_initial_kg` and dry mass `dry_mass_kg`: its
/// duration, fuel, pressures. Errors if the tank runs dry first.
pub fn burn_for_delta_v(
    system: &PropulsionSystem,
    mass_initial_kg: f64,
    dry_mass_kg: f64,
    delta_v_m_s: f64,
) -> Result<BurnSummary> {
    check_masses(system, mass_initial_kg, dry_mass_kg)?;
    if !(delta_v_m_s.is_finite() && delta_v_m_s > 0.0) {
        return Err(ApsisError::invalid(
            CONTEXT,
            "delta_v_m_s",
            delta_v_m_s,
            "must be finite and > 0",
        ));
    }
    let y0: BurnState = [mass_initial_kg, 0.0, 0.0, 0.0];
    let mut y = y0;
    let mut t_s = 0.0;
    loop {
        let next =
            rk4_step(system, dry_mass_kg, &y, MAX_SUMMARY_STEP_S).map_err(|e| exhausted(e, t_s))?;
        if next[1] < delta_v_m_s {
            y = next;
            t_s += MAX_SUMMARY_STEP_S;
            continue;
        }
        // The target lies inside this step: bisect the step length (delta-V grows
        // monotonically with it) down to the resolution of f64.
        let (mut lo, mut hi) = (0.0_f64, MAX_SUMMARY_STEP_S);
        let mut y_hi = next;
        while hi - lo > 1e-12 {
            let mid = 0.5 * (lo + hi);
            let y_mid = rk4_step(system, dry_mass_kg, &y, mid)?;
            if y_mid[1] < delta_v_m_s {
                lo = mid;
            } else {
                hi = mid;
                y_hi = y_mid;
            }
        }
        return summary(system, dry_mass_kg, &y0, &y_hi, t_s + hi);
    }
}

#[cfg(test)]
mod tests {
    use super::super::thruster::{PropulsionConfig, ScaleConvention};
    use super::*;

    /// Rotations of unit vectors: a few ulps.
    const UNIT_TOL: f64 = 1e-14;
    /// Closed-form arithmetic on O(1e3) values.
    const KG_TOL: f64 = 1e-9;
    /// RK4 on a smooth, slowly varying flow with 1 s steps, compared with the
    /// rocket equation: the quadrature error is far below this.
    const DV_TOL_M_S: f64 = 1e-9;

    fn fermi() -> PropulsionSystem {
        PropulsionSystem::new(&PropulsionConfig::fermi_gmat_reference(1260.0)).unwrap()
    }

    #[test]
    fn local_frames_on_a_circular_equatorial_orbit() {
        // r along +x, v along +y: V = +y, N = +z, B = V x N = +x;
        // R = +x, I = +y, C = +z.
        let r = Vector3::new(7000.0, 0.0, 0.0);
        let v = Vector3::new(0.0, 7.5, 0.0);
        let vnb = |x, y, z| {
            ThrustDirection::new(LocalFrame::Vnb, Vector3::new(x, y, z))
                .unwrap()
                .to_eme2000(&r, &v)
                .unwrap()
        };
        let ric = |x, y, z| {
            ThrustDirection::new(LocalFrame::Ric, Vector3::new(x, y, z))
                .unwrap()
                .to_eme2000(&r, &v)
                .unwrap()
        };
        assert!((vnb(1.0, 0.0, 0.0) - Vector3::y()).norm() < UNIT_TOL);
        assert!((vnb(0.0, 1.0, 0.0) - Vector3::z()).norm() < UNIT_TOL);
        assert!((vnb(0.0, 0.0, 1.0) - Vector3::x()).norm() < UNIT_TOL);
        assert!((ric(1.0, 0.0, 0.0) - Vector3::x()).norm() < UNIT_TOL);
        assert!((ric(0.0, 1.0, 0.0) - Vector3::y()).norm() < UNIT_TOL);
        assert!((ric(0.0, 0.0, 1.0) - Vector3::z()).norm() < UNIT_TOL);
        assert!(ThrustDirection::new(LocalFrame::Vnb, Vector3::zeros()).is_err());
        // Rectilinear motion has no orbit normal.
        assert!(ThrustDirection::posigrade()
            .to_eme2000(&r, &Vector3::new(1.0, 0.0, 0.0))
            .is_err());
    }

    #[test]
    fn local_axes_are_orthonormal_and_right_handed() {
        let r = Vector3::new(-1368.95, -6097.89, 2910.01);
        let v = Vector3::new(7.46047, -1.35143, 0.685633);
        for frame in [LocalFrame::Vnb, LocalFrame::Ric] {
            let m = local_axes_eme2000(frame, &r, &v).unwrap();
            assert!((m.transpose() * m - Matrix3::identity()).norm() < 1e-14);
            assert!((m.determinant() - 1.0).abs() < 1e-14);
        }
    }

    #[test]
    fn posigrade_contribution_is_thrust_over_mass_along_velocity() {
        let system = fermi();
        let r = Vector3::new(-1368.95, -6097.89, 2910.01);
        let v = Vector3::new(7.46047, -1.35143, 0.685633);
        let c = thrust_contribution(
            &system,
            &BurnType::PeriapsisRaise.direction(),
            &r,
            &v,
            4356.0,
            4002.5,
        )
        .unwrap();
        // 10 * 0.928 * 26.4 N on 4356 kg, in km/s^2, along v/|v|.
        let expected = v.normalize() * (10.0 * 0.928 * 26.4 / 4356.0 * 1e-3);
        assert!((c.acceleration_kms2 - expected).norm() < 1e-18);
        assert!((c.mass_rate_kg_s + 264.0 / (9.81 * 221.11)).abs() < 1e-15);
        // F = m a: the thrust vector is the acceleration times the mass (km to m).
        assert!((c.thrust_eme2000_n() - c.acceleration_kms2 * 4356.0 * 1e3).norm() < 1e-10);
        let retro = thrust_contribution(
            &system,
            &BurnType::ApoapsisLower.direction(),
            &r,
            &v,
            4356.0,
            4002.5,
        )
        .unwrap();
        assert!((retro.acceleration_kms2 + expected).norm() < 1e-18);
    }

    #[test]
    fn rocket_equation_round_trip() {
        // c ln 2 halves the mass exactly.
        let fuel = fuel_for_delta_v_kg(1000.0, 3000.0 * 2f64.ln(), 3000.0).unwrap();
        assert!((fuel - 500.0).abs() < KG_TOL);
        for dv in [0.01, 6.4, 10.155, 500.0] {
            let fuel = fuel_for_delta_v_kg(4356.0, dv, 2169.0891).unwrap();
            let back = delta_v_for_fuel_m_s(4356.0, fuel, 2169.0891).unwrap();
            assert!((back - dv).abs() < 1e-12 * dv.max(1.0), "{dv}: {back}");
        }
        assert!(delta_v_for_fuel_m_s(100.0, 100.0, 2000.0).is_err());
        assert!(fuel_for_delta_v_kg(100.0, -1.0, 2000.0).is_err());
    }

    #[test]
    fn constant_thrust_burn_matches_the_closed_form() {
        let system = fermi();
        let s = simulate_burn(&system, 4356.0, 4002.5, 197.4).unwrap();
        let mdot = 264.0 / (9.81 * 221.11);
        assert!((s.fuel_used_kg - mdot * 197.4).abs() < KG_TOL);
        let c = 0.928 * 9.81 * 221.11;
        let dv = c * (4356.0 / (4356.0 - mdot * 197.4)).ln();
        assert!((s.delta_v_m_s - dv).abs() < DV_TOL_M_S);
        assert!((s.mean_thrust_per_jet_n - 26.4).abs() < 1e-12);
        assert!((s.mean_thrust_n - 10.0 * 0.928 * 26.4).abs() < 1e-10);
        assert_eq!(s.pressure_initial_kpa, 2005.0);
    }

    #[test]
    fn scale_both_reduces_fuel_by_exactly_the_scale_factor() {
        let config = PropulsionConfig::fermi_gmat_reference(1260.0);
        let both = PropulsionSystem::new(&PropulsionConfig {
            convention: ScaleConvention::ScaleBoth,
            ..config.clone()
        })
        .unwrap();
        let a = simulate_burn(&fermi(), 4356.0, 4002.5, 197.4).unwrap();
        let b = simulate_burn(&both, 4356.0, 4002.5, 197.4).unwrap();
        assert!((b.fuel_used_kg - 0.928 * a.fuel_used_kg).abs() < KG_TOL);
    }

    #[test]
    fn burn_for_delta_v_inverts_simulate_burn() {
        let system = fermi();
        let target = 10.155;
        let s = burn_for_delta_v(&system, 4356.0, 4002.5, target).unwrap();
        assert!((s.delta_v_m_s - target).abs() < 1e-9);
        // Closed form for constant thrust: t = m0 (1 - exp(-dV/c)) / mdot.
        let mdot = 264.0 / (9.81 * 221.11);
        let c = 0.928 * 9.81 * 221.11;
        let t = fuel_for_delta_v_kg(4356.0, target, c).unwrap() / mdot;
        assert!((s.duration_s - t).abs() < 1e-8, "{} vs {t}", s.duration_s);
        let again = simulate_burn(&system, 4356.0, 4002.5, s.duration_s).unwrap();
        assert!((again.fuel_used_kg - s.fuel_used_kg).abs() < KG_TOL);
    }

    #[test]
    fn a_dry_tank_is_an_error_not_a_panic() {
        let system = fermi();
        // 353.5 kg at 0.1217 kg/s lasts about 2904 s.
        assert!(simulate_burn(&system, 4356.0, 4002.5, 4000.0).is_err());
        assert!(burn_for_delta_v(&system, 4356.0, 4002.5, 1e4).is_err());
        assert!(simulate_burn(&system, 4000.0, 4002.5, 10.0).is_err());
        assert!(FiniteBurn::new(
            Epoch::from_gregorian_utc_at_midnight(2022, 8, 7),
            -1.0,
            ThrustDirection::posigrade()
        )
        .is_err());
    }

    #[test]
    fn direction_config_is_normalised_and_strict() {
        let d: ThrustDirection =
            toml::from_str("frame = \"vnb\"\nvector = [2.0, 0.0, 0.0]").unwrap();
        assert_eq!(d, ThrustDirection::posigrade());
        assert!(toml::from_str::<ThrustDirection>("frame = \"vnb\"\nvector = [0, 0, 0]").is_err());
        assert!(toml::from_str::<ThrustDirection>(
            "frame = \"vnb\"\nvector = [1, 0, 0]\nextra = 1"
        )
        .is_err());
    }
}
