//! Orbital elements: Keplerian (osculating) and mean.

pub mod kepler;
pub mod mean;
