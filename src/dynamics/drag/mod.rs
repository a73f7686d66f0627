//! Atmospheric drag on a cannonball (spherical) spacecraft.
//!
//! The acceleration, in EME2000, is
//!
//! ```text
//! a_drag = -1/2 rho (Cd A / m) |v_rel| v_rel,      v_rel = v - omega x r,
//! ```
//!
//! where `r`, `v` are the EME2000 position and velocity, `rho` the density of the
//! [`AtmosphereModel`] at the spacecraft, and `omega` the angular velocity of the
//! Earth-fixed frame with respect to EME2000, expressed in EME2000: the atmosphere
//! co-rotates with the Earth. This is GMAT's `DragForce::GetDerivatives` (`src/base/
//! forcemodel/DragForce.cpp`): `vRelative = v - angVel x r`, where `angVel` comes from
//! `AtmosphereModel::BuildAngularVelocity`, i.e. `omega` of the full EarthFixed rotation
//! (FK5 with EOP, from `R^T dR/dt`) rotated into MJ2000Eq. apsis takes it from
//! [`Environment::earth_omega_eme2000_rad_s`].
//!
//! The geodetic height and latitude that the density models need come from the
//! Earth-fixed position `Environment::eme2000_to_ecef * r` on GMAT's Earth ellipsoid
//! ([`crate::frames::geodetic`]), as in GMAT's `AtmosphereModel::CalculateGeodetics`.
//!
//! ## Units
//! `rho` is in kg/m^3, `A` in m^2, `m` in kg, velocities in km/s. Then
//! `rho A / m` is in 1/m and `rho A / m |v| v` in km^2/(m s^2) = 1000 km/s^2: the
//! acceleration is multiplied by 1000 to come out in km/s^2 (GMAT folds the same factor
//! into its prefactor `-500 Cd A / m`).

pub mod exponential;
pub mod jacchia_roberts;

use hifitime::Epoch;
use nalgebra::Vector3;

use crate::dynamics::{Environment, ForceModel};
use crate::frames::geodetic::{ecef_to_geodetic, Geodetic, GMAT_EARTH};
use crate::{ApsisError, Result, SpacecraftState};

pub use exponential::ExponentialAtmosphere;
pub use jacchia_roberts::JacchiaRoberts;

/// Where and when a density is wanted.
#[derive(Debug, Clone, Copy)]
pub struct AtmosphereInput {
    /// Evaluation epoch.
    pub epoch: Epoch,
    /// Epoch at which the stepwise inputs (space-weather indices) are read
    /// ([`crate::dynamics::Environment::inputs_epoch`]).
    pub inputs_epoch: Epoch,
    /// Spacecraft position in EME2000, km.
    pub position_eme2000_km: Vector3<f64>,
    /// Geodetic coordinates of the spacecraft on GMAT's Earth ellipsoid.
    pub geodetic: Geodetic,
    /// Geocentric Sun position in EME2000, km.
    pub sun_eme2000_km: Vector3<f64>,
}

/// A neutral-density model.
pub trait AtmosphereModel: Send + Sync + std::fmt::Debug {
    /// Short name for logs and errors.
    fn name(&self) -> &str;

    /// Mass density at the point, kg/m^3. Errors when the point or epoch is outside the
    /// model's validity (for example below 100 km for Jacchia-Roberts).
    fn density_kg_m3(&self, input: &AtmosphereInput) -> Result<f64>;

    /// An upper envelope of the density at every geodetic height of `min_height_km` or
    /// more, at any epoch, position and Sun direction, kg/m^3 (the Jacobi bound's drag
    /// work for a lowering, `optimize::bound`). Errors where the model has none.
    fn upper_envelope_kg_m3(&self, min_height_km: f64) -> Result<f64>;

    /// Number of switching functions (steps of the model's inputs in time). Default 0.
    fn switching_function_count(&self) -> usize {
        0
    }

    /// Appends the switching functions at `epoch` (see `ForceModel::switching_functions`).
    fn switching_functions(&self, _epoch: Epoch, _out: &mut Vec<f64>) {}
}

/// Converts `rho [kg/m^3] * A [m^2] / m [kg] * v^2 [km^2/s^2]` (= km^2/(m s^2)) to km/s^2.
const KM2_PER_M_S2_TO_KM_S2: f64 = 1.0e3;

/// Cannonball drag: constant drag coefficient and cross-section.
#[derive(Debug)]
pub struct CannonballDrag {
    /// Drag coefficient `Cd`, dimensionless.
    drag_coefficient: f64,
    /// Cross-sectional area, m^2.
    area_m2: f64,
    atmosphere: Box<dyn AtmosphereModel>,
}

impl CannonballDrag {
    /// Drag with coefficient `cd`, area `area_m2` and an atmosphere model.
    pub fn new(
        drag_coefficient: f64,
        area_m2: f64,
        atmosphere: Box<dyn AtmosphereModel>,
    ) -> Result<Self> {
        if !drag_coefficient.is_finite() || drag_coefficient < 0.0 {
            return Err(ApsisError::invalid(
                "drag",
                "drag_coefficient",
                drag_coefficient,
                "must be finite and >= 0",
            ));
        }
        if !area_m2.is_finite() || area_m2 < 0.0 {
            return Err(ApsisError::invalid(
                "drag",
                "area_m2",
                area_m2,
                "must be finite and >= 0 m^2",
            ));
        }
        Ok(Self {
            drag_coefficient,
            area_m2,
            atmosphere,
        })
    }

    /// Drag coefficient.
    pub fn drag_coefficient(&self) -> f64 {
        self.drag_coefficient
    }

    /// Cross-sectional area, m^2.
    pub fn area_m2(&self) -> f64 {
        self.area_m2
    }

    /// The density model.
    pub fn atmosphere(&self) -> &dyn AtmosphereModel {
        self.atmosphere.as_ref()
    }

    /// Density at the spacecraft, kg/m^3 (geodetic coordinates from `env`).
    pub fn density_kg_m3(&self, env: &Environment, state: &SpacecraftState) -> Result<f64> {
        let r_ecef_km = env.eme2000_to_ecef * state.position_km;
        let input = AtmosphereInput {
            epoch: env.epoch,
            inputs_epoch: env.inputs_epoch,
            position_eme2000_km: state.position_km,
            geodetic: ecef_to_geodetic(&r_ecef_km, &GMAT_EARTH),
            sun_eme2000_km: env.sun_eme2000_km,
        };
        // An orbit that decays to 100 km re-enters: that is what happened to the
        // spacecraft, not a failure of the atmosphere model (Jacchia-Roberts, like
        // GMAT's, has no densities below it).
        let height_km = input.geodetic.height_km;
        if height_km <= REENTRY_ALTITUDE_KM {
            return Err(ApsisError::Reentry {
                epoch_utc: crate::time::format_iso_utc(env.epoch),
                altitude_km: height_km,
            });
        }
        self.atmosphere.density_kg_m3(&input)
    }
}

/// Geodetic altitude at which a decaying orbit is taken to have re-entered, km (the
/// floor of Jacchia-Roberts, [`jacchia_roberts::MIN_HEIGHT_KM`]).
pub const REENTRY_ALTITUDE_KM: f64 = jacchia_roberts::MIN_HEIGHT_KM;

impl ForceModel for CannonballDrag {
    fn name(&self) -> &str {
        "cannonball drag"
    }

    fn switching_function_count(&self) -> usize {
        self.atmosphere.switching_function_count()
    }

    fn switching_functions(&self, env: &Environment, _state: &SpacecraftState, out: &mut Vec<f64>) {
        self.atmosphere.switching_functions(env.inputs_epoch, out);
    }

    /// The atmosphere's switches are steps of its inputs in time: `inputs_epoch` only.
    fn switch_inputs(&self) -> crate::dynamics::SwitchInputs {
        crate::dynamics::SwitchInputs::Epochs
    }

    fn acceleration_kms2(
        &self,
        env: &Environment,
        state: &SpacecraftState,
    ) -> Result<Vector3<f64>> {
        let mass_kg = state.mass_kg;
        if !mass_kg.is_finite() || mass_kg <= 0.0 {
            return Err(ApsisError::Model {
                model: "cannonball drag".into(),
                reason: format!("spacecraft mass {mass_kg} kg is not positive"),
            });
        }
        let rho_kg_m3 = self.density_kg_m3(env, state)?;
        // Velocity relative to the co-rotating atmosphere, km/s.
        let v_rel_kms =
            state.velocity_kms - env.earth_omega_eme2000_rad_s.cross(&state.position_km);
        let ballistic_m2_kg = self.drag_coefficient * self.area_m2 / mass_kg;
        let acceleration = -0.5
            * rho_kg_m3
            * ballistic_m2_kg
            * KM2_PER_M_S2_TO_KM_S2
            * v_rel_kms.norm()
            * v_rel_kms;
        if acceleration.iter().all(|a| a.is_finite()) {
            Ok(acceleration)
        } else {
            Err(ApsisError::Model {
                model: "cannonball drag".into(),
                reason: format!("non-finite acceleration at r = {:?} km", state.position_km),
            })
        }
    }
}
