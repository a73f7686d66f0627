//! The spacecraft state: epoch, Cartesian position and velocity in EME2000, and mass.

use hifitime::Epoch;
use nalgebra::{SVector, Vector3};

/// Integrated state vector: position (km), velocity (km/s), mass (kg).
pub type StateVector = SVector<f64, 7>;

/// A spacecraft state in the EarthMJ2000Eq (EME2000) inertial frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpacecraftState {
    /// Epoch of the state (any scale; hifitime keeps it exact).
    pub epoch: Epoch,
    /// Position in EME2000, km.
    pub position_km: Vector3<f64>,
    /// Velocity in EME2000, km/s.
    pub velocity_kms: Vector3<f64>,
    /// Total mass, kg.
    pub mass_kg: f64,
}

impl SpacecraftState {
    /// Build from a 7-vector (r, v, m).
    pub fn from_vector(epoch: Epoch, x: &StateVector) -> Self {
        Self {
            epoch,
            position_km: Vector3::new(x[0], x[1], x[2]),
            velocity_kms: Vector3::new(x[3], x[4], x[5]),
            mass_kg: x[6],
        }
    }

    /// The 7-vector (r, v, m).
    pub fn to_vector(&self) -> StateVector {
        let r = &self.position_km;
        let v = &self.velocity_kms;
        StateVector::from_column_slice(&[r.x, r.y, r.z, v.x, v.y, v.z, self.mass_kg])
    }
}
