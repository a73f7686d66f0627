//! Force models. Each physical model lives in its own module behind [`ForceModel`].
//!
//! All accelerations are in the EME2000 frame in km/s^2. The per-evaluation
//! quantities that several models share (Earth attitude, Sun and Moon positions)
//! are computed once by the propagator and handed over in an [`Environment`].

pub mod srp;
pub mod third_body;

use hifitime::Epoch;
use nalgebra::{Matrix3, Vector3};

use crate::{Result, SpacecraftState};

pub mod gravity;

/// Quantities shared by all force models at one evaluation epoch.
#[derive(Debug, Clone, Copy)]
pub struct Environment {
    /// Evaluation epoch.
    pub epoch: Epoch,
    /// Epoch at which inputs that step in time (the space-weather indices) are read:
    /// `epoch`, except when a multistep coast re-evaluates its history just past a step of
    /// those inputs (the accelerations its past points would have had with the new
    /// indices; `Propagator::coast_multistep`).
    pub inputs_epoch: Epoch,
    /// Rotation from EME2000 to Earth-fixed (ITRF-like, FK5 chain with EOP):
    /// `r_ecef = eme2000_to_ecef * r_eme2000`.
    pub eme2000_to_ecef: Matrix3<f64>,
    /// Angular velocity of the Earth-fixed frame with respect to EME2000,
    /// expressed in EME2000, rad/s. Used for the co-rotating atmosphere.
    pub earth_omega_eme2000_rad_s: Vector3<f64>,
    /// Geocentric Sun position in EME2000, km.
    pub sun_eme2000_km: Vector3<f64>,
    /// Geocentric Moon position in EME2000, km.
    pub moon_eme2000_km: Vector3<f64>,
}

impl Environment {
    /// An environment that holds only the epochs (`inputs_epoch = epoch`): the rotation,
    /// the Earth rate and the Sun and Moon are NaN, so that a model reading them by mistake
    /// gives NaN, not a plausible number. For switching functions that read nothing else
    /// ([`SwitchInputs::Epochs`]).
    pub fn epochs_only(epoch: Epoch) -> Self {
        let nan3 = Vector3::repeat(f64::NAN);
        Self {
            epoch,
            inputs_epoch: epoch,
            eme2000_to_ecef: Matrix3::repeat(f64::NAN),
            earth_omega_eme2000_rad_s: nan3,
            sun_eme2000_km: nan3,
            moon_eme2000_km: nan3,
        }
    }
}

/// What a model's [`ForceModel::switching_functions`] read of the [`Environment`]: the
/// propagator computes no more of it than the models whose switches it needs ask for (the
/// Earth rotation and the ephemeris are most of an environment's cost).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum SwitchInputs {
    /// Only `epoch` and `inputs_epoch` (an input that steps in time).
    Epochs,
    /// The epochs and the Sun and Moon positions (a shadow edge).
    SunMoon,
    /// Anything (the safe default).
    All,
}

/// A conservative or non-conservative acceleration acting on the spacecraft.
pub trait ForceModel: Send + Sync + std::fmt::Debug {
    /// Short name for logs and reports.
    fn name(&self) -> &str;

    /// Acceleration in EME2000, km/s^2.
    fn acceleration_kms2(&self, env: &Environment, state: &SpacecraftState)
        -> Result<Vector3<f64>>;

    /// Number of switching functions this model pushes in [`Self::switching_functions`]
    /// (the same at every state). Default 0.
    fn switching_function_count(&self) -> usize {
        0
    }

    /// Switching functions: continuous scalars whose zeros are the places where this
    /// model's acceleration stops being smooth in time (the edges of the Earth's
    /// shadow, a step in an input). The propagator ends an integration step exactly on
    /// each zero, as Orekit's force models hand their discontinuities to the integrator
    /// as event detectors, so no step straddles a kink and the high-order error
    /// estimate stays valid. Appends exactly [`Self::switching_function_count`] values.
    fn switching_functions(
        &self,
        _env: &Environment,
        _state: &SpacecraftState,
        _out: &mut Vec<f64>,
    ) {
    }

    /// Whether the acceleration itself jumps at this model's switches (an input that
    /// steps) rather than only its rate (a kink, as at the edges of a penumbra, across
    /// which the acceleration is continuous). A fixed-step multistep coast must restart at
    /// a jump; a kink costs it far less than its error. Default `true`, the safe answer.
    fn switches_are_jumps(&self) -> bool {
        true
    }

    /// What [`Self::switching_functions`] reads of the environment. Default
    /// [`SwitchInputs::All`], the safe answer; a model that answers less is given NaN for
    /// the rest.
    fn switch_inputs(&self) -> SwitchInputs {
        SwitchInputs::All
    }
}

pub mod drag;
pub mod spaceweather;
