//! Fuel-optimal campaign optimizer (work in progress).

pub mod plan;
pub mod problem;
pub mod seed;
