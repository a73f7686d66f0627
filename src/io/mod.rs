//! Input and output: problem files, ephemerides, reports.

pub mod thrust_history;
