//! CCSDS Orbit Ephemeris Message (OEM), KVN form (CCSDS 502.0-B-3), writer and reader.
//!
//! The writer emits one segment in EME2000 with UTC time tags, position in km and
//! velocity in km/s, as the standard requires.

use std::fmt::Write as _;
use std::path::Path;

use hifitime::Epoch;
use nalgebra::Vector3;

use crate::time::{format_iso_utc, parse_epoch};
use crate::{ApsisError, Result, SpacecraftState};

/// Metadata of an OEM segment.
#[derive(Debug, Clone)]
pub struct OemMeta {
    /// `OBJECT_NAME`.
    pub object_name: String,
    /// `OBJECT_ID` (international designator).
    pub object_id: String,
}

impl Default for OemMeta {
    fn default() -> Self {
        Self {
            object_name: "FERMI".into(),
            object_id: "2008-029A".into(),
        }
    }
}

/// Render an OEM from ephemeris states (EME2000, UTC).
pub fn render_oem(meta: &OemMeta, states: &[SpacecraftState]) -> Result<String> {
    let (first, last) = match (states.first(), states.last()) {
        (Some(f), Some(l)) => (f, l),
        _ => {
            return Err(ApsisError::Numerical(
                "empty ephemeris: nothing to write".into(),
            ))
        }
    };
    let mut s = String::new();
    let now = Epoch::now()
        .map(format_iso_utc)
        .unwrap_or_else(|_| "2026-01-01T00:00:00.000".into());
    let _ = writeln!(s, "CCSDS_OEM_VERS = 2.0");
    let _ = writeln!(s, "CREATION_DATE = {now}");
    let _ = writeln!(s, "ORIGINATOR = apsis");
    let _ = writeln!(s);
    let _ = writeln!(s, "META_START");
    let _ = writeln!(s, "OBJECT_NAME = {}", meta.object_name);
    let _ = writeln!(s, "OBJECT_ID = {}", meta.object_id);
    let _ = writeln!(s, "CENTER_NAME = EARTH");
    let _ = writeln!(s, "REF_FRAME = EME2000");
    let _ = writeln!(s, "TIME_SYSTEM = UTC");
    let _ = writeln!(s, "START_TIME = {}", format_iso_utc(first.epoch));
    let _ = writeln!(s, "STOP_TIME = {}", format_iso_utc(last.epoch));
    let _ = writeln!(s, "META_STOP");
    let _ = writeln!(s);
    for st in states {
        let (r, v) = (st.position_km, st.velocity_kms);
        if !(r.iter().chain(v.iter()).all(|x| x.is_finite())) {
            return Err(ApsisError::Numerical(format!(
                "non-finite state at {} refused in OEM output",
                format_iso_utc(st.epoch)
            )));
        }
        let _ = writeln!(
            s,
            "{} {:.6} {:.6} {:.6} {:.9} {:.9} {:.9}",
            format_iso_utc(st.epoch),
            r.x,
            r.y,
            r.z,
            v.x,
            v.y,
            v.z
        );
    }
    Ok(s)
}

/// One ephemeris line read back from an OEM.
#[derive(Debug, Clone, Copy)]
pub struct OemRecord {
    /// Epoch (UTC in the file).
    pub epoch: Epoch,
    /// Position, km.
    pub position_km: Vector3<f64>,
    /// Velocity, km/s.
    pub velocity_kms: Vector3<f64>,
}

/// Read the data lines of an OEM in KVN form (EME2000, UTC only).
pub fn read_oem(path: &Path) -> Result<Vec<OemRecord>> {
    let text = std::fs::read_to_string(path).map_err(|e| ApsisError::io(path, e))?;
    parse_oem(&text, path)
}

/// Parse OEM text (see [`read_oem`]).
pub fn parse_oem(text: &str, path: &Path) -> Result<Vec<OemRecord>> {
    let mut out = Vec::new();
    let mut in_meta = false;
    let mut seen_version = false;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        let n = i + 1;
        if line.is_empty() || line.starts_with("COMMENT") {
            continue;
        }
        if line.starts_with("CCSDS_OEM_VERS") {
            seen_version = true;
            continue;
        }
        if line == "META_START" {
            in_meta = true;
            continue;
        }
        if line == "META_STOP" {
            in_meta = false;
            continue;
        }
        if in_meta {
            if let Some((k, v)) = line.split_once('=') {
                let (k, v) = (k.trim(), v.trim());
                if k == "REF_FRAME" && v != "EME2000" {
                    return Err(ApsisError::parse(
                        path,
                        n,
                        format!("REF_FRAME = {v}: only EME2000 is supported"),
                    ));
                }
                if k == "TIME_SYSTEM" && v != "UTC" {
                    return Err(ApsisError::parse(
                        path,
                        n,
                        format!("TIME_SYSTEM = {v}: only UTC is supported"),
                    ));
                }
            }
            continue;
        }
        if line.contains('=') {
            continue; // header keywords such as CREATION_DATE
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.len() != 7 && fields.len() != 10 {
            return Err(ApsisError::parse(
                path,
                n,
                format!(
                    "ephemeris line has {} fields, expected 7 (epoch x y z vx vy vz)",
                    fields.len()
                ),
            ));
        }
        let epoch = parse_epoch(fields[0])
            .map_err(|e| ApsisError::parse(path, n, format!("epoch `{}`: {e}", fields[0])))?;
        let mut x = [0.0; 6];
        for (k, f) in fields[1..7].iter().enumerate() {
            x[k] = f
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    ApsisError::parse(
                        path,
                        n,
                        format!("field {} `{f}` is not a finite number", k + 2),
                    )
                })?;
        }
        out.push(OemRecord {
            epoch,
            position_km: Vector3::new(x[0], x[1], x[2]),
            velocity_kms: Vector3::new(x[3], x[4], x[5]),
        });
    }
    if !seen_version {
        return Err(ApsisError::parse(
            path,
            1,
            "missing CCSDS_OEM_VERS: not an OEM",
        ));
    }
    Ok(out)
}
