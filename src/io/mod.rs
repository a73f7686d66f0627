//! Input and output: problem files, ephemerides, reports.

pub mod atomic;
pub mod ccsds;
pub mod check;
pub mod config;
pub mod gmat_script;
pub mod limits;
pub mod ocm;
pub mod od_input;
pub mod oem;
pub mod opm;
pub mod paths;
pub mod plot;
pub mod problem;
pub mod report;
pub mod thrust_history;
