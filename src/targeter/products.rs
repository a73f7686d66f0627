//! Operations products of a designed burn (paper, Section 2.4: "once the target of
//! the finite burn is achieved, a thrust history file is generated for the
//! operations team"): the GMAT thrust history file and the predicted ephemeris as a
//! CCSDS OEM, and where the burn summary goes ([`ProductPaths`]; the JSON and
//! Markdown summaries are written by [`crate::report::target`]). Every file is
//! written atomically ([`crate::files::atomic`]).

use std::path::{Path, PathBuf};

use hifitime::Duration;

use crate::files::atomic::write_atomic_str;
use crate::formats::oem::{render_oem, OemMeta};
use crate::formats::thrust_history::{
    Interpolation, ThrustDataModel, ThrustHistory, ThrustSample, ThrustSegment,
};
use crate::propagate::BurnExecution;
use crate::{ApsisError, Result, SpacecraftState};

/// Name of the thrust segment in the file (the GMAT `ThrustSegment` resource).
pub const SEGMENT_NAME: &str = "ApsisBurn";

/// Where the products go, under one folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProductPaths {
    /// GMAT thrust history file (`.thf`).
    pub thrust_history: PathBuf,
    /// CCSDS OEM ephemeris (`.oem`).
    pub ephemeris: PathBuf,
    /// Burn summary, JSON.
    pub summary_json: PathBuf,
    /// Burn summary, Markdown.
    pub summary_markdown: PathBuf,
}

impl ProductPaths {
    /// `out_dir/burn.thf`, `ephemeris.oem` (the name `propagate` uses), `target.json`,
    /// `target.md`: the same names whatever the problem is called.
    pub fn new(out_dir: &Path) -> Self {
        Self {
            thrust_history: out_dir.join("burn.thf"),
            ephemeris: out_dir.join("ephemeris.oem"),
            summary_json: out_dir.join("target.json"),
            summary_markdown: out_dir.join("target.md"),
        }
    }
}

/// The thrust history of an executed burn: `ModelThrustAndMassRate` in
/// EarthMJ2000Eq, linear interpolation, start epoch in UTC, one record per thrust
/// sample of the propagation (the last at cut-off).
pub fn thrust_history(execution: &BurnExecution) -> Result<ThrustHistory> {
    if execution.thrust_samples.len() < 2 {
        return Err(ApsisError::invalid(
            "thrust history",
            "burn duration_s",
            execution.duration_s,
            "a burn of zero length has no thrust history",
        ));
    }
    let ignition = execution.start.epoch;
    let samples: Vec<ThrustSample> = execution
        .thrust_samples
        .iter()
        .map(|(t_s, f_n, mdot)| ThrustSample {
            epoch: ignition + Duration::from_seconds(*t_s),
            vector: *f_n,
            mass_flow_kg_s: *mdot,
        })
        .collect();
    let segment = ThrustSegment::from_samples(
        SEGMENT_NAME,
        ThrustDataModel::ThrustAndMassRate,
        Interpolation::Linear,
        &samples,
    )?;
    Ok(ThrustHistory {
        segments: vec![segment],
    })
}

/// Write the thrust history file.
pub fn write_thrust_history(path: &Path, execution: &BurnExecution) -> Result<()> {
    write_atomic_str(path, &thrust_history(execution)?.to_gmat_string()?)
}

/// Write the predicted ephemeris (in `meta.frame`, UTC) of the object `meta` names.
pub fn write_ephemeris(path: &Path, meta: &OemMeta, states: &[SpacecraftState]) -> Result<()> {
    write_atomic_str(path, &render_oem(meta, states)?)
}
