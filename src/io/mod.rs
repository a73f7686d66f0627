//! Input and output: problem files, ephemerides, reports.

pub mod atomic;
pub mod oem;
pub mod problem;
pub mod thrust_history;
