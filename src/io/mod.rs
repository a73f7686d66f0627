//! Input and output: problem files, ephemerides, reports.

pub mod thrust_history;
pub mod atomic;
pub mod ccsds;
pub mod opm;
pub mod ocm;
pub mod gmat_script;
pub mod report;
pub mod plot;
