//! Per-trial results as CSV, sharding and the merge of shard files.
//!
//! # File format
//! ```text
//! # apsis monte carlo results v1
//! # seed = 20220807
//! # config_hash = 0123456789abcdef
//! # trials_total = 1200
//! # shard = 1/1
//! # nominal_final_eme2000_km_kms = x,y,z,vx,vy,vz      (or: none)
//! trial,init_dx_km,...,ric_vc_kms
//! 0,...
//! ```
//! One row per trial, in trial order: the drawn inputs ([`TrialInputs`]), the outcome
//! ([`TrialOutcome`]), and the RIC offsets from the nominal final state when the
//! header gives one (derived columns, recomputed when written). Optional outcomes are
//! empty cells. Floats are written in Rust's shortest round-trip form, so reading a
//! file and writing it again gives the same bytes; this is what makes the merge of
//! shards byte-identical to an unsharded run. The stochastic kicks are not written
//! (their number is): they are a function of (seed, trial) and can be redrawn.
//!
//! # Shards
//! `--shard K/N` (1-based `K`) runs the contiguous block of trials
//! `[floor((K-1) T / N), floor(K T / N))`; the blocks of `K = 1..=N` are disjoint and
//! cover `0..T`. A shard file records `shard = K/N`; the merge checks that all files
//! come from the same study (seed, config hash, trial count, nominal), that each shard
//! `1..=N` is given once (a missing one is named `K/N`, a repeated one with both
//! files), that no trial appears twice and none is missing, and writes `shard = 1/1`
//! with the rows sorted.

use std::fmt::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use nalgebra::Vector3;

use super::plan::TrialPlan;
use super::stats::{ric_offset, RicOffset};
use crate::files::atomic::write_atomic_str;
use crate::{ApsisError, Result};

/// First line of every results file.
const MAGIC: &str = "# apsis monte carlo results v1";

/// What a trial closure returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialOutcome {
    /// Final position, EME2000, km.
    pub final_position_km: Vector3<f64>,
    /// Final velocity, EME2000, km/s.
    pub final_velocity_kms: Vector3<f64>,
    /// Osculating semi-major axis at the final epoch, km.
    pub osc_sma_km: f64,
    /// Osculating eccentricity at the final epoch.
    pub osc_ecc: f64,
    /// Mean semi-major axis, km, if computed.
    pub mean_sma_km: Option<f64>,
    /// Mean eccentricity, if computed.
    pub mean_ecc: Option<f64>,
    /// Planned (targeted) delta-V magnitude, km/s, if any.
    pub planned_dv_kms: Option<f64>,
    /// Executed delta-V magnitude, km/s, if any.
    pub executed_dv_kms: Option<f64>,
    /// Executed burn duration, s, if any.
    pub burn_duration_s: Option<f64>,
    /// Fuel used, kg, if any.
    pub fuel_used_kg: Option<f64>,
}

/// The drawn inputs of a trial as written to the CSV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialInputs {
    /// Initial position offset, EME2000, km.
    pub initial_delta_position_km: Vector3<f64>,
    /// Initial velocity offset, EME2000, km/s.
    pub initial_delta_velocity_kms: Vector3<f64>,
    /// Drag coefficient.
    pub cd: f64,
    /// Radiation pressure coefficient.
    pub cr: f64,
    /// Standard normal deviate of the magnitude error.
    pub magnitude_z: f64,
    /// Signed elevation (cone) angle of the direction error, rad.
    pub elevation_rad: f64,
    /// Azimuth of the direction error, rad.
    pub azimuth_rad: f64,
    /// Number of stochastic kicks.
    pub kick_count: u64,
}

impl From<&TrialPlan> for TrialInputs {
    fn from(p: &TrialPlan) -> Self {
        Self {
            initial_delta_position_km: p.initial_delta_position_km,
            initial_delta_velocity_kms: p.initial_delta_velocity_kms,
            cd: p.cd,
            cr: p.cr,
            magnitude_z: p.maneuver.magnitude_z,
            elevation_rad: p.maneuver.elevation_rad,
            azimuth_rad: p.maneuver.azimuth_rad,
            kick_count: p.kicks.len() as u64,
        }
    }
}

/// One row: trial index, inputs, outcome.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialRecord {
    /// Trial index, 0-based.
    pub trial: u64,
    /// Drawn inputs.
    pub inputs: TrialInputs,
    /// Outcome.
    pub outcome: TrialOutcome,
}

/// Which shard of a study a run covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1-based shard number `K`.
    pub index: u64,
    /// Number of shards `N`.
    pub count: u64,
}

impl Shard {
    /// The whole study in one run.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Build a shard, checking `1 <= K <= N`.
    pub fn new(index: u64, count: u64) -> Result<Self> {
        if count == 0 || index == 0 || index > count {
            return Err(ApsisError::invalid(
                "--shard",
                "K/N",
                format!("{index}/{count}"),
                "shard K of N needs 1 <= K <= N",
            ));
        }
        Ok(Self { index, count })
    }

    /// The trial indices of this shard out of `total` (a contiguous block).
    pub fn trials(&self, total: u64) -> Range<u64> {
        let bound = |k: u64| ((u128::from(k) * u128::from(total)) / u128::from(self.count)) as u64;
        bound(self.index - 1)..bound(self.index)
    }
}

impl FromStr for Shard {
    type Err = ApsisError;
    fn from_str(s: &str) -> Result<Self> {
        let bad =
            || ApsisError::invalid("--shard", "K/N", s, "expected two integers K/N, e.g. 2/4");
        let (k, n) = s.trim().split_once('/').ok_or_else(bad)?;
        let k = k.trim().parse::<u64>().map_err(|_| bad())?;
        let n = n.trim().parse::<u64>().map_err(|_| bad())?;
        Shard::new(k, n)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Identification of a study, written in the header of every results file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StudyHeader {
    /// Study seed.
    pub seed: u64,
    /// Hash of the study configuration (see [`crate::schema::montecarlo::McSettings::config_hash`]).
    pub config_hash: u64,
    /// Number of trials in the whole study.
    pub trials_total: u64,
    /// Which shard this file holds.
    pub shard: Shard,
    /// Nominal final state (EME2000 km, km/s) for the RIC columns, if known.
    pub nominal_final: Option<[f64; 6]>,
}

/// A results file in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct ResultsTable {
    /// Header.
    pub header: StudyHeader,
    /// Rows, in trial order.
    pub rows: Vec<TrialRecord>,
}

/// The column names, in order.
pub const COLUMNS: [&str; 33] = [
    "trial",
    "init_dx_km",
    "init_dy_km",
    "init_dz_km",
    "init_dvx_kms",
    "init_dvy_kms",
    "init_dvz_kms",
    "cd",
    "cr",
    "mag_err_z",
    "dir_elevation_rad",
    "dir_azimuth_rad",
    "kick_count",
    "final_x_km",
    "final_y_km",
    "final_z_km",
    "final_vx_kms",
    "final_vy_kms",
    "final_vz_kms",
    "osc_sma_km",
    "osc_ecc",
    "mean_sma_km",
    "mean_ecc",
    "planned_dv_kms",
    "executed_dv_kms",
    "burn_duration_s",
    "fuel_used_kg",
    "ric_r_km",
    "ric_i_km",
    "ric_c_km",
    "ric_vr_kms",
    "ric_vi_kms",
    "ric_vc_kms",
];

impl TrialOutcome {
    fn required(&self) -> [f64; 8] {
        let r = &self.final_position_km;
        let v = &self.final_velocity_kms;
        [r.x, r.y, r.z, v.x, v.y, v.z, self.osc_sma_km, self.osc_ecc]
    }
    fn optional(&self) -> [Option<f64>; 6] {
        [
            self.mean_sma_km,
            self.mean_ecc,
            self.planned_dv_kms,
            self.executed_dv_kms,
            self.burn_duration_s,
            self.fuel_used_kg,
        ]
    }
}

impl TrialInputs {
    fn floats(&self) -> [f64; 11] {
        let r = &self.initial_delta_position_km;
        let v = &self.initial_delta_velocity_kms;
        [
            r.x,
            r.y,
            r.z,
            v.x,
            v.y,
            v.z,
            self.cd,
            self.cr,
            self.magnitude_z,
            self.elevation_rad,
            self.azimuth_rad,
        ]
    }
}

impl ResultsTable {
    /// RIC offsets `(dr_km, dv_kms)` of every row from the nominal final state.
    pub fn ric_offsets(&self) -> Result<Vec<RicOffset>> {
        let n = self.header.nominal_final.ok_or_else(|| {
            ApsisError::invalid("results", "nominal_final", "none", "no nominal final state")
        })?;
        let (rn, vn) = split6(&n);
        self.rows
            .iter()
            .map(|row| {
                ric_offset(
                    &rn,
                    &vn,
                    &row.outcome.final_position_km,
                    &row.outcome.final_velocity_kms,
                )
            })
            .collect()
    }

    /// The CSV text. Fails if a value is not finite (naming trial and column).
    pub fn to_csv_string(&self) -> Result<String> {
        let h = &self.header;
        let mut s = String::new();
        let _ = writeln!(s, "{MAGIC}");
        let _ = writeln!(s, "# seed = {}", h.seed);
        let _ = writeln!(s, "# config_hash = {:016x}", h.config_hash);
        let _ = writeln!(s, "# trials_total = {}", h.trials_total);
        let _ = writeln!(s, "# shard = {}", h.shard);
        match &h.nominal_final {
            Some(n) => {
                let parts: Vec<String> = n.iter().map(|x| format!("{x}")).collect();
                let _ = writeln!(s, "# nominal_final_eme2000_km_kms = {}", parts.join(","));
            }
            None => {
                let _ = writeln!(s, "# nominal_final_eme2000_km_kms = none");
            }
        }
        let _ = writeln!(s, "{}", COLUMNS.join(","));
        for row in &self.rows {
            write_row(&mut s, row, h.nominal_final.as_ref())?;
        }
        Ok(s)
    }

    /// Write atomically to `path`.
    pub fn write(&self, path: &Path) -> Result<()> {
        write_atomic_str(path, &self.to_csv_string()?)
    }

    /// Read a results file.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| ApsisError::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parse results text; `path` is used in error messages.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let mut lines = text.lines().enumerate();
        let perr = |line: usize, msg: String| ApsisError::parse(path, line + 1, msg);
        match lines.next() {
            Some((_, l)) if l == MAGIC => {}
            _ => return Err(perr(0, format!("first line must be `{MAGIC}`"))),
        }
        let mut header_value = |key: &str| -> Result<(usize, String)> {
            let (i, l) = lines
                .next()
                .ok_or_else(|| perr(0, format!("missing header `# {key} = ...`")))?;
            let v = l
                .strip_prefix("# ")
                .and_then(|r| r.strip_prefix(key))
                .and_then(|r| r.strip_prefix(" = "))
                .ok_or_else(|| perr(i, format!("expected `# {key} = ...`, found `{l}`")))?;
            Ok((i, v.to_string()))
        };
        let (i, v) = header_value("seed")?;
        let seed = v
            .parse::<u64>()
            .map_err(|e| perr(i, format!("seed `{v}`: {e}")))?;
        let (i, v) = header_value("config_hash")?;
        let config_hash =
            u64::from_str_radix(&v, 16).map_err(|e| perr(i, format!("config_hash `{v}`: {e}")))?;
        let (i, v) = header_value("trials_total")?;
        let trials_total = v
            .parse::<u64>()
            .map_err(|e| perr(i, format!("trials_total `{v}`: {e}")))?;
        let (i, v) = header_value("shard")?;
        let shard = v.parse::<Shard>().map_err(|e| perr(i, e.to_string()))?;
        let (i, v) = header_value("nominal_final_eme2000_km_kms")?;
        let nominal_final = if v == "none" {
            None
        } else {
            let vals: Vec<f64> = v
                .split(',')
                .map(|x| parse_finite(x, "nominal_final_eme2000_km_kms"))
                .collect::<std::result::Result<_, _>>()
                .map_err(|m| perr(i, m))?;
            let arr: [f64; 6] = vals
                .try_into()
                .map_err(|_| perr(i, "nominal_final_eme2000_km_kms needs 6 values".into()))?;
            Some(arr)
        };
        let expected = COLUMNS.join(",");
        match lines.next() {
            Some((_, l)) if l == expected => {}
            Some((i, l)) => {
                return Err(perr(i, format!("column header `{l}` is not `{expected}`")))
            }
            None => return Err(perr(0, "missing column header".into())),
        }
        let mut rows = Vec::new();
        for (i, l) in lines {
            if l.is_empty() {
                continue;
            }
            rows.push(parse_row(l).map_err(|m| perr(i, m))?);
        }
        Ok(Self {
            header: StudyHeader {
                seed,
                config_hash,
                trials_total,
                shard,
                nominal_final,
            },
            rows,
        })
    }
}

/// Number of columns.
const DATA_COLUMNS: usize = COLUMNS.len();

fn split6(n: &[f64; 6]) -> (Vector3<f64>, Vector3<f64>) {
    (
        Vector3::new(n[0], n[1], n[2]),
        Vector3::new(n[3], n[4], n[5]),
    )
}

fn push_float(s: &mut String, trial: u64, col: usize, v: f64) -> Result<()> {
    if !v.is_finite() {
        return Err(ApsisError::invalid(
            format!("results trial {trial}"),
            COLUMNS[col],
            v,
            "must be finite",
        ));
    }
    let _ = write!(s, ",{v}");
    Ok(())
}

fn write_row(s: &mut String, row: &TrialRecord, nominal: Option<&[f64; 6]>) -> Result<()> {
    let t = row.trial;
    let _ = write!(s, "{t}");
    let mut col = 1;
    for v in row.inputs.floats() {
        push_float(s, t, col, v)?;
        col += 1;
    }
    let _ = write!(s, ",{}", row.inputs.kick_count);
    col += 1;
    for v in row.outcome.required() {
        push_float(s, t, col, v)?;
        col += 1;
    }
    for v in row.outcome.optional() {
        match v {
            Some(v) => push_float(s, t, col, v)?,
            None => s.push(','),
        }
        col += 1;
    }
    match nominal {
        Some(n) => {
            let (rn, vn) = split6(n);
            let (dr, dv) = ric_offset(
                &rn,
                &vn,
                &row.outcome.final_position_km,
                &row.outcome.final_velocity_kms,
            )?;
            for v in dr.iter().chain(dv.iter()) {
                push_float(s, t, col, *v)?;
                col += 1;
            }
        }
        None => s.push_str(",,,,,,"),
    }
    s.push('\n');
    Ok(())
}

fn parse_finite(x: &str, what: &str) -> std::result::Result<f64, String> {
    let v: f64 = x.trim().parse().map_err(|e| format!("{what} `{x}`: {e}"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{what} `{x}` is not finite"))
    }
}

fn parse_row(l: &str) -> std::result::Result<TrialRecord, String> {
    let cells: Vec<&str> = l.split(',').collect();
    if cells.len() != DATA_COLUMNS {
        return Err(format!("{} cells, expected {DATA_COLUMNS}", cells.len()));
    }
    let f = |k: usize| parse_finite(cells[k], COLUMNS[k]);
    let opt = |k: usize| -> std::result::Result<Option<f64>, String> {
        if cells[k].is_empty() {
            Ok(None)
        } else {
            f(k).map(Some)
        }
    };
    let int = |k: usize| {
        cells[k]
            .parse::<u64>()
            .map_err(|e| format!("{} `{}`: {e}", COLUMNS[k], cells[k]))
    };
    // The RIC columns are derived from the final state and the header's nominal:
    // check they parse, then recompute them when writing.
    for k in 27..DATA_COLUMNS {
        opt(k)?;
    }
    Ok(TrialRecord {
        trial: int(0)?,
        inputs: TrialInputs {
            initial_delta_position_km: Vector3::new(f(1)?, f(2)?, f(3)?),
            initial_delta_velocity_kms: Vector3::new(f(4)?, f(5)?, f(6)?),
            cd: f(7)?,
            cr: f(8)?,
            magnitude_z: f(9)?,
            elevation_rad: f(10)?,
            azimuth_rad: f(11)?,
            kick_count: int(12)?,
        },
        outcome: TrialOutcome {
            final_position_km: Vector3::new(f(13)?, f(14)?, f(15)?),
            final_velocity_kms: Vector3::new(f(16)?, f(17)?, f(18)?),
            osc_sma_km: f(19)?,
            osc_ecc: f(20)?,
            mean_sma_km: opt(21)?,
            mean_ecc: opt(22)?,
            planned_dv_kms: opt(23)?,
            executed_dv_kms: opt(24)?,
            burn_duration_s: opt(25)?,
            fuel_used_kg: opt(26)?,
        },
    })
}

/// The files of a merge must be shards `1..=count` of one split, each once: a shard
/// given twice names both files, a missing one is named `K/N` (before the trial-level
/// check, which would only name its first trial).
fn check_shard_set(tables: &[(PathBuf, ResultsTable)], count: u64) -> Result<()> {
    let mut seen: std::collections::BTreeMap<u64, &Path> = std::collections::BTreeMap::new();
    for (path, t) in tables {
        let k = t.header.shard.index;
        if let Some(earlier) = seen.insert(k, path) {
            return Err(ApsisError::invalid(
                format!("merge {}", path.display()),
                "shard",
                format!("{k}/{count}"),
                format!("is also given as {}", earlier.display()),
            ));
        }
    }
    // Shard numbers are 1..=count (`Shard::new`), so with no duplicate the set is
    // complete exactly when it has `count` members; list at most ten missing ones.
    if seen.len() as u64 != count {
        let missing: Vec<String> = (1..=count)
            .filter(|k| !seen.contains_key(k))
            .take(10)
            .map(|k| format!("{k}/{count}"))
            .collect();
        return Err(ApsisError::invalid(
            "merge",
            "shard",
            missing.join(", "),
            format!(
                "is missing: the {} files given hold {} of the {count} shards",
                tables.len(),
                seen.len()
            ),
        ));
    }
    Ok(())
}

/// Refuse shards that are not of one study: every header's seed, configuration hash,
/// trial count, shard count and nominal final state must be those of the first file's,
/// `h0` (read from `first_path`).
fn headers_agree(
    tables: &[(PathBuf, ResultsTable)],
    first_path: &Path,
    h0: &StudyHeader,
) -> Result<()> {
    for (path, t) in tables {
        let h = &t.header;
        let mismatch = |field: &str, a: String, b: String| {
            Err(ApsisError::invalid(
                format!("merge {}", path.display()),
                field,
                a,
                format!("differs from {} in {}", b, first_path.display()),
            ))
        };
        if h.seed != h0.seed {
            return mismatch("seed", h.seed.to_string(), h0.seed.to_string());
        }
        if h.config_hash != h0.config_hash {
            return mismatch(
                "config_hash",
                format!("{:016x}", h.config_hash),
                format!("{:016x}", h0.config_hash),
            );
        }
        if h.trials_total != h0.trials_total {
            return mismatch(
                "trials_total",
                h.trials_total.to_string(),
                h0.trials_total.to_string(),
            );
        }
        if h.shard.count != h0.shard.count {
            return mismatch("shard", h.shard.to_string(), h0.shard.to_string());
        }
        let bits = |n: &Option<[f64; 6]>| n.map(|a| a.map(f64::to_bits));
        if bits(&h.nominal_final) != bits(&h0.nominal_final) {
            return mismatch(
                "nominal_final_eme2000_km_kms",
                format!("{:?}", h.nominal_final),
                format!("{:?}", h0.nominal_final),
            );
        }
    }
    Ok(())
}

/// Merge shard tables into the table of the whole study (see the module docs).
pub fn merge_shards(tables: Vec<(PathBuf, ResultsTable)>) -> Result<ResultsTable> {
    let Some((first_path, first)) = tables.first() else {
        return Err(ApsisError::invalid(
            "merge",
            "files",
            "[]",
            "no shard files given",
        ));
    };
    let h0 = first.header;
    headers_agree(&tables, first_path, &h0)?;
    check_shard_set(&tables, h0.shard.count)?;
    let mut rows: Vec<TrialRecord> = tables.into_iter().flat_map(|(_, t)| t.rows).collect();
    rows.sort_by_key(|r| r.trial);
    for (expected, r) in (0u64..).zip(&rows) {
        if r.trial != expected {
            let (field_reason, value) = if r.trial < expected {
                ("appears in more than one row", r.trial)
            } else {
                ("is missing", expected)
            };
            return Err(ApsisError::invalid("merge", "trial", value, field_reason));
        }
    }
    if rows.len() as u64 != h0.trials_total {
        return Err(ApsisError::invalid(
            "merge",
            "trial",
            rows.len(),
            format!(
                "rows for trials 0..{} found but the study has {} trials",
                rows.len(),
                h0.trials_total
            ),
        ));
    }
    Ok(ResultsTable {
        header: StudyHeader {
            shard: Shard::WHOLE,
            ..h0
        },
        rows,
    })
}

/// Read shard files, merge them and write the result atomically to `out`.
pub fn merge_shard_files(inputs: &[PathBuf], out: &Path) -> Result<ResultsTable> {
    let tables = inputs
        .iter()
        .map(|p| Ok((p.clone(), ResultsTable::read(p)?)))
        .collect::<Result<Vec<_>>>()?;
    let merged = merge_shards(tables)?;
    merged.write(out)?;
    Ok(merged)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_are_disjoint_and_cover() {
        for total in [0u64, 1, 7, 1200, 1201] {
            for count in 1..=9 {
                let mut next = 0;
                for k in 1..=count {
                    let r = Shard::new(k, count).unwrap().trials(total);
                    assert_eq!(r.start, next);
                    next = r.end;
                }
                assert_eq!(next, total);
            }
        }
        assert_eq!(Shard::from_str("2/4").unwrap().trials(1200), 300..600);
        for bad in ["0/4", "5/4", "1/0", "a/b", "3", ""] {
            assert!(Shard::from_str(bad).is_err(), "{bad}");
        }
    }

    fn sample_row(trial: u64) -> TrialRecord {
        TrialRecord {
            trial,
            inputs: TrialInputs {
                initial_delta_position_km: Vector3::new(1e-3, -2.5e-4, 1.0 / 3.0),
                initial_delta_velocity_kms: Vector3::new(1e-7, 0.0, -3e-9),
                cd: 2.1,
                cr: 0.75,
                magnitude_z: -0.1,
                elevation_rad: 0.01,
                azimuth_rad: 6.0,
                kick_count: 2,
            },
            outcome: TrialOutcome {
                final_position_km: Vector3::new(-1373.53, -6118.28, 2919.74 + trial as f64),
                final_velocity_kms: Vector3::new(7.43993, -1.34464, 0.68228),
                osc_sma_km: 6917.0,
                osc_ecc: 1.3e-3,
                mean_sma_km: None,
                mean_ecc: Some(1.2e-3),
                planned_dv_kms: Some(0.0064),
                executed_dv_kms: None,
                burn_duration_s: Some(197.4),
                fuel_used_kg: None,
            },
        }
    }

    #[test]
    fn csv_round_trip_is_exact() {
        let t = ResultsTable {
            header: StudyHeader {
                seed: 5,
                config_hash: 0xdead_beef,
                trials_total: 3,
                shard: Shard::WHOLE,
                nominal_final: Some([-1373.53, -6118.28, 2919.74, 7.43993, -1.34464, 0.68228]),
            },
            rows: (0..3).map(sample_row).collect(),
        };
        let text = t.to_csv_string().unwrap();
        let back = ResultsTable::parse(&text, Path::new("x.csv")).unwrap();
        assert_eq!(back, t);
        assert_eq!(back.to_csv_string().unwrap(), text);
        // Row 0 has the nominal final state: its RIC offsets are zero; row 2 is 2 km
        // along EME2000 Z from it (curvilinear offsets: 2 km to second order,
        // 2^2 / (2 r) = 3e-4 km).
        let ric = back.ric_offsets().unwrap();
        assert!(ric[0].0.norm() < 1e-9 && ric[0].1.norm() < 1e-12);
        assert!((ric[2].0.norm() - 2.0).abs() < 1e-3);
    }

    #[test]
    fn reader_names_line_and_column() {
        let t = ResultsTable {
            header: StudyHeader {
                seed: 5,
                config_hash: 1,
                trials_total: 1,
                shard: Shard::WHOLE,
                nominal_final: None,
            },
            rows: vec![sample_row(0)],
        };
        let text = t.to_csv_string().unwrap().replace(",2.1,", ",2.x,");
        let e = ResultsTable::parse(&text, Path::new("r.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("r.csv:8:") && e.contains("cd"), "{e}");
        let mut bad = sample_row(0);
        bad.outcome.osc_ecc = f64::NAN;
        let t = ResultsTable {
            rows: vec![bad],
            ..t
        };
        let e = t.to_csv_string().unwrap_err().to_string();
        assert!(e.contains("osc_ecc") && e.contains("trial 0"), "{e}");
    }

    /// Issue 27: a shard set with a gap is refused naming the missing shard, one with
    /// a shard given twice naming both files; the complete set merges to the whole.
    #[test]
    fn merge_names_missing_and_duplicate_shards() {
        let total = 7;
        let shard = |k: u64| {
            let s = Shard::new(k, 3).unwrap();
            let t = ResultsTable {
                header: StudyHeader {
                    seed: 5,
                    config_hash: 1,
                    trials_total: total,
                    shard: s,
                    nominal_final: None,
                },
                rows: s.trials(total).map(sample_row).collect(),
            };
            (PathBuf::from(format!("s{k}.csv")), t)
        };
        let e = merge_shards(vec![shard(1), shard(3)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("2/3") && e.contains("missing"), "{e}");
        let e = merge_shards(vec![shard(1), shard(2), shard(2), shard(3)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("2/3") && e.contains("s2.csv"), "{e}");
        let whole = merge_shards(vec![shard(3), shard(1), shard(2)]).unwrap();
        assert_eq!(whole.header.shard, Shard::WHOLE);
        assert_eq!(
            whole.rows.iter().map(|r| r.trial).collect::<Vec<_>>(),
            (0..total).collect::<Vec<_>>()
        );
    }
}
