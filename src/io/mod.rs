//! Input and output: problem files, ephemerides, reports.
