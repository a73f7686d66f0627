//! CCSDS Orbit Ephemeris Message (OEM), KVN form (CCSDS 502.0-B-3), writer and reader.
//!
//! The writer emits one segment with UTC time tags, position in km and velocity in
//! km/s, as the standard requires, in the frame the states are in ([`OemMeta::frame`]:
//! the caller converts, [`crate::frames::convert::states_in_frame`]), and optionally one
//! covariance per state (`COVARIANCE_START` ... `COVARIANCE_STOP`, lower triangle,
//! section 5.2.5 of CCSDS 502.0-B-3, `COV_REF_FRAME` the segment's frame). The reader
//! takes a segment in any supported frame ([`parse_oem_segment`]) and skips covariance
//! blocks.

use std::fmt::Write as _;
use std::path::Path;

use hifitime::Epoch;
use nalgebra::Vector3;

use crate::frames::convert::{StateFrame, FRAME_NAMES};
use crate::time::{format_iso_utc, parse_epoch};
use crate::{ApsisError, Result, SpacecraftState};

/// Metadata of an OEM segment.
#[derive(Debug, Clone)]
pub struct OemMeta {
    /// `OBJECT_NAME`.
    pub object_name: String,
    /// `OBJECT_ID` (international designator).
    pub object_id: String,
    /// `REF_FRAME` of the states given to the writer.
    pub frame: StateFrame,
}

impl OemMeta {
    /// EME2000 metadata for an object (`(OBJECT_NAME, OBJECT_ID)`, as
    /// `SpacecraftConfig::object` gives them).
    pub fn eme2000((object_name, object_id): (String, String)) -> Self {
        Self {
            object_name,
            object_id,
            frame: StateFrame::Eme2000,
        }
    }
}

/// Render an OEM from ephemeris states (in `meta.frame`, UTC).
pub fn render_oem(meta: &OemMeta, states: &[SpacecraftState]) -> Result<String> {
    render_oem_with_covariance(meta, states, &[])
}

/// Render an OEM with a covariance (in `meta.frame`, km and km/s) for each of the
/// first `covariances.len()` states (module docs).
pub fn render_oem_with_covariance(
    meta: &OemMeta,
    states: &[SpacecraftState],
    covariances: &[nalgebra::Matrix6<f64>],
) -> Result<String> {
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
    let _ = writeln!(s, "REF_FRAME = {}", meta.frame.ccsds_name());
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
    if !covariances.is_empty() {
        let _ = writeln!(s);
        let _ = writeln!(s, "COVARIANCE_START");
        for (st, c) in states.iter().zip(covariances) {
            if !c.iter().all(|x| x.is_finite()) {
                return Err(ApsisError::Numerical(format!(
                    "non-finite covariance at {} refused in OEM output",
                    format_iso_utc(st.epoch)
                )));
            }
            let _ = writeln!(s, "EPOCH = {}", format_iso_utc(st.epoch));
            let _ = writeln!(s, "COV_REF_FRAME = {}", meta.frame.ccsds_name());
            for row in 0..6 {
                let line: Vec<String> = (0..=row)
                    .map(|col| format!("{:.7e}", c[(row, col)]))
                    .collect();
                let _ = writeln!(s, "{}", line.join(" "));
            }
        }
        let _ = writeln!(s, "COVARIANCE_STOP");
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

/// Parse OEM text in EME2000 (see [`read_oem`]; other frames: [`parse_oem_segment`]).
pub fn parse_oem(text: &str, path: &Path) -> Result<Vec<OemRecord>> {
    let (frame, records) = parse_oem_segment(text, path)?;
    if frame != StateFrame::Eme2000 {
        return Err(ApsisError::parse(
            path,
            1,
            format!("REF_FRAME = {frame}: only EME2000 is supported here"),
        ));
    }
    Ok(records)
}

/// Parse OEM text (one segment, UTC, in any supported frame): the frame and the
/// ephemeris lines; covariance blocks are skipped.
pub fn parse_oem_segment(text: &str, path: &Path) -> Result<(StateFrame, Vec<OemRecord>)> {
    let mut out = Vec::new();
    let mut frame = None;
    let mut in_covariance = false;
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
        if line == "COVARIANCE_START" {
            in_covariance = true;
            continue;
        }
        if line == "COVARIANCE_STOP" {
            in_covariance = false;
            continue;
        }
        if in_covariance {
            continue;
        }
        if line == "META_START" {
            if frame.is_some() {
                return Err(ApsisError::parse(
                    path,
                    n,
                    "a second segment: only one-segment OEMs are read",
                ));
            }
            in_meta = true;
            continue;
        }
        if line == "META_STOP" {
            in_meta = false;
            continue;
        }
        if in_meta {
            meta_line(line, path, n, &mut frame)?;
            continue;
        }
        if line.contains('=') {
            continue; // header keywords such as CREATION_DATE
        }
        out.push(ephemeris_line(line, path, n)?);
    }
    if !seen_version {
        return Err(ApsisError::parse(
            path,
            1,
            "missing CCSDS_OEM_VERS: not an OEM",
        ));
    }
    let frame = frame.ok_or_else(|| ApsisError::parse(path, 1, "no REF_FRAME in the metadata"))?;
    Ok((frame, out))
}

/// One metadata line (line `n`): the segment's frame from REF_FRAME, and a refusal of
/// any time system but UTC; other keywords are not needed.
fn meta_line(line: &str, path: &Path, n: usize, frame: &mut Option<StateFrame>) -> Result<()> {
    if let Some((k, v)) = line.split_once('=') {
        let (k, v) = (k.trim(), v.trim());
        if k == "REF_FRAME" {
            *frame = Some(StateFrame::parse(v).ok_or_else(|| {
                ApsisError::parse(
                    path,
                    n,
                    format!("REF_FRAME = {v}: supported frames are {FRAME_NAMES}"),
                )
            })?);
        }
        if k == "TIME_SYSTEM" && v != "UTC" {
            return Err(ApsisError::parse(
                path,
                n,
                format!("TIME_SYSTEM = {v}: only UTC is supported"),
            ));
        }
    }
    Ok(())
}

/// One ephemeris line (line `n`): the epoch, the position (km) and the velocity (km/s);
/// the three acceleration fields a 10-field line may carry are not read.
fn ephemeris_line(line: &str, path: &Path, n: usize) -> Result<OemRecord> {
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
    Ok(OemRecord {
        epoch,
        position_km: Vector3::new(x[0], x[1], x[2]),
        velocity_kms: Vector3::new(x[3], x[4], x[5]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_ephemeris_line_is_epoch_position_velocity() {
        let path = Path::new("test.oem");
        let r = ephemeris_line(
            "2022-08-07T00:00:00.000 -1368.95 -6097.89 2910.01 7.46047 -1.35143 0.685633",
            path,
            12,
        )
        .unwrap();
        assert_eq!(r.epoch, Epoch::from_gregorian_utc_hms(2022, 8, 7, 0, 0, 0));
        assert_eq!(r.position_km, Vector3::new(-1368.95, -6097.89, 2910.01));
        assert_eq!(r.velocity_kms, Vector3::new(7.46047, -1.35143, 0.685633));
        // Ten fields (with accelerations) are read, the accelerations left out.
        let ten = "2022-08-07T00:00:00.000 1 2 3 4 5 6 7 8 9";
        let r = ephemeris_line(ten, path, 12).unwrap();
        assert_eq!(r.velocity_kms, Vector3::new(4.0, 5.0, 6.0));
        // Eight fields, or a number that is not finite, name the line.
        let e = ephemeris_line("2022-08-07T00:00:00 1 2 3 4 5 6 7", path, 12).unwrap_err();
        assert!(e.to_string().contains("12"), "{e}");
        assert!(ephemeris_line("2022-08-07T00:00:00 1 2 NaN 4 5 6", path, 12).is_err());
    }

    #[test]
    fn metadata_gives_the_frame_and_refuses_other_time_systems() {
        let path = Path::new("test.oem");
        let mut frame = None;
        meta_line("OBJECT_NAME = SAT", path, 3, &mut frame).unwrap();
        assert_eq!(frame, None);
        meta_line("REF_FRAME = EME2000", path, 4, &mut frame).unwrap();
        assert_eq!(frame, Some(StateFrame::Eme2000));
        assert!(meta_line("TIME_SYSTEM = TAI", path, 5, &mut frame).is_err());
        assert!(meta_line("REF_FRAME = NOPE", path, 6, &mut frame).is_err());
    }
}
