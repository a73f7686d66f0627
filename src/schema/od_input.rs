//! The initial state from an orbit-determination product: a CCSDS OPM (KVN or XML,
//! with its covariance and spacecraft parameters), a state interpolated from a CCSDS
//! OEM, or the inline forms of `[initial_state]` in any supported frame
//! ([`crate::frames::convert::StateFrame`]), with a covariance in any of those frames
//! or in RTN (`[initial_state.covariance]`).
//!
//! Whatever the source, [`resolve`] returns the state and its covariance in EME2000
//! (apsis' working frame), so every command and the Monte Carlo read the same numbers
//! ([`crate::schema::problem::Problem::from_str_with_path`] writes them back into the
//! problem's inline EME2000 form before the range checks). Frames and their
//! conventions: [`crate::frames::convert`]. OEM interpolation: Lagrange polynomials of
//! degree 7 on the 8 records nearest the epoch, position and velocity each
//! (CCSDS 502.0-B-3 section 5.2.2's `INTERPOLATION = LAGRANGE`, the usual choice;
//! over 60 s records of a LEO orbit the error is below a micrometre).

use std::path::{Path, PathBuf};

use hifitime::Epoch;
use nalgebra::{Matrix6, Vector3};
use serde::{Deserialize, Serialize};

use crate::formats::opm::{Opm, OpmSpacecraft};
use crate::frames::convert::{
    covariance_to_eme2000, jacobian_to_eme2000, split, stack, CovarianceFrame, StateFrame,
    FRAME_NAMES,
};
use crate::frames::eop::EopTable;
use crate::frames::fk5::EarthOrientation;
use crate::{ApsisError, Result};

/// `[initial_state.covariance]`: the covariance of the initial state.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StateCovarianceConfig {
    /// Frame of the matrix: a state frame (see `initial_state.frame`) or `RTN` (also
    /// `RSW`, `RIC`). Default: the state's frame.
    #[serde(default)]
    pub frame: Option<String>,
    /// The 6x6 covariance of (x, y, z) km and (vx, vy, vz) km/s, row by row;
    /// symmetric (to 1e-6 relative) and positive definite. Required.
    pub matrix_km_kms: [[f64; 6]; 6],
}

/// What [`resolve`] reads: the `[initial_state]` keys that choose the source.
#[derive(Debug, Clone, Copy)]
pub struct StateSource<'a> {
    /// The problem file (for messages and relative paths).
    pub problem_file: &'a Path,
    /// `initial_state.frame`.
    pub frame: &'a str,
    /// `initial_state.epoch` ("" when not given).
    pub epoch: &'a str,
    /// `initial_state.position_km`, `velocity_kms`.
    pub cartesian: Option<([f64; 3], [f64; 3])>,
    /// Whether an element form (`keplerian`, `apsides`) is given.
    pub elements: bool,
    /// `initial_state.opm`.
    pub opm: Option<&'a str>,
    /// `initial_state.oem`.
    pub oem: Option<&'a str>,
    /// `[initial_state.covariance]`.
    pub covariance: Option<&'a StateCovarianceConfig>,
    /// `force_model.eop_file` (the ITRF conversion uses the run's EOP).
    pub eop_file: Option<&'a str>,
    /// `initial_state.opm_maneuvers`: `"execute"` or `"ignore"` (required when the OPM
    /// holds maneuvers).
    pub opm_maneuvers: Option<&'a str>,
}

/// The state in EME2000, from whatever source.
#[derive(Debug, Clone)]
pub struct ResolvedState {
    /// Epoch (UTC).
    pub epoch: Epoch,
    /// Position, km, EME2000 (none for the element forms, converted later).
    pub cartesian: Option<([f64; 3], [f64; 3])>,
    /// Covariance, EME2000, km and km/s.
    pub covariance: Option<[[f64; 6]; 6]>,
    /// The OPM's spacecraft parameters, if the state came from an OPM.
    pub opm_spacecraft: Option<OpmSpacecraft>,
    /// The OPM's maneuvers to execute (`opm_maneuvers = "execute"`), in time order.
    pub maneuvers: Vec<crate::formats::opm::OpmManeuver>,
    /// Where the state came from, in words (for reports).
    pub description: String,
}

fn invalid(
    ctx: &str,
    key: &str,
    value: impl std::fmt::Display,
    why: impl Into<String>,
) -> ApsisError {
    ApsisError::invalid(ctx, key, value.to_string(), why.into())
}

/// The state frame named by `initial_state.frame`.
pub fn state_frame(ctx: &str, name: &str) -> Result<StateFrame> {
    StateFrame::parse(name).ok_or_else(|| {
        invalid(
            ctx,
            "initial_state.frame",
            name,
            format!("supported frames are {FRAME_NAMES}"),
        )
    })
}

/// A state located in its own frame, before the conversion to EME2000.
struct FramedState {
    epoch: Epoch,
    frame: StateFrame,
    r: Vector3<f64>,
    v: Vector3<f64>,
    covariance: Option<(CovarianceFrame, Matrix6<f64>)>,
    opm_spacecraft: Option<OpmSpacecraft>,
    description: String,
}

/// Resolve the initial state (module docs). `resolve_path` finds a file the problem names.
pub fn resolve(
    src: &StateSource<'_>,
    resolve_path: &dyn Fn(&str) -> PathBuf,
) -> Result<ResolvedState> {
    let ctx = src.problem_file.display().to_string();
    check_one_form(src, &ctx)?;
    if src.opm_maneuvers.is_some() && src.opm.is_none() {
        return Err(invalid(
            &ctx,
            "initial_state.opm_maneuvers",
            src.opm_maneuvers.unwrap_or_default(),
            "applies to an OPM initial state (initial_state.opm) only",
        ));
    }
    let mut maneuvers = Vec::new();
    let state = if let Some(f) = src.opm {
        let (state, m) = from_opm(src, &ctx, f, resolve_path)?;
        maneuvers = m;
        state
    } else {
        match from_inline(src, &ctx, resolve_path)? {
            Ok(state) => state,
            Err(elements) => return Ok(elements),
        }
    };
    if src.opm.is_some() && src.covariance.is_some() {
        return Err(invalid(
            &ctx,
            "initial_state.covariance",
            "(table)",
            "the OPM's own covariance is used: give one or the other",
        ));
    }
    to_eme2000(src, resolve_path, state, maneuvers)
}

/// Exactly one state form is given.
fn check_one_form(src: &StateSource<'_>, ctx: &str) -> Result<()> {
    let given = [
        src.cartesian.is_some(),
        src.elements,
        src.opm.is_some(),
        src.oem.is_some(),
    ]
    .iter()
    .filter(|b| **b)
    .count();
    if given != 1 {
        return Err(invalid(
            ctx,
            "initial_state",
            format!("{given} state forms"),
            "give exactly one of position_km + velocity_kms, [initial_state.keplerian], \
             [initial_state.apsides], opm = \"FILE\" or oem = \"FILE\" (with epoch)",
        ));
    }
    Ok(())
}

/// The state, covariance and spacecraft of the OPM `f`, and the maneuvers to execute.
fn from_opm(
    src: &StateSource<'_>,
    ctx: &str,
    f: &str,
    resolve_path: &dyn Fn(&str) -> PathBuf,
) -> Result<(FramedState, Vec<crate::formats::opm::OpmManeuver>)> {
    if !src.epoch.is_empty() {
        return Err(invalid(
            ctx,
            "initial_state.epoch",
            src.epoch,
            "the OPM gives the epoch: leave initial_state.epoch out",
        ));
    }
    let path = resolve_path(f);
    let opm = Opm::read(&path).map_err(|e| invalid(ctx, "initial_state.opm", f, e.to_string()))?;
    let maneuvers = opm_maneuvers(src, ctx, f, &opm)?;
    let cov = opm.covariance.map(|c| (opm.cov_ref_frame, c));
    let description = format!(
        "CCSDS OPM `{}` ({} {}, REF_FRAME {}{})",
        path.display(),
        opm.object_name,
        opm.object_id,
        opm.ref_frame,
        match &cov {
            Some((fr, _)) => format!(", covariance in {}", fr.ccsds_name()),
            None => ", no covariance".into(),
        }
    );
    let state = FramedState {
        epoch: opm.epoch,
        frame: opm.ref_frame,
        r: opm.position_km,
        v: opm.velocity_kms,
        covariance: cov,
        opm_spacecraft: Some(opm.spacecraft),
        description,
    };
    Ok((state, maneuvers))
}

/// What `initial_state.opm_maneuvers` makes of the OPM's maneuvers: all of them in time
/// order (`"execute"`), none (`"ignore"`), or an error when the OPM holds some and the
/// key is not given.
fn opm_maneuvers(
    src: &StateSource<'_>,
    ctx: &str,
    f: &str,
    opm: &Opm,
) -> Result<Vec<crate::formats::opm::OpmManeuver>> {
    Ok(match (src.opm_maneuvers, opm.maneuvers.first()) {
        (Some("execute"), _) => {
            let mut m = opm.maneuvers.clone();
            m.sort_by(|a, b| a.epoch_ignition.cmp(&b.epoch_ignition));
            m
        }
        (Some("ignore"), _) => Vec::new(),
        (Some(other), _) => {
            return Err(invalid(
                ctx,
                "initial_state.opm_maneuvers",
                other,
                "must be \"execute\" (propagate flies the OPM's maneuvers) or \"ignore\"",
            ))
        }
        (None, Some(m)) => {
            return Err(invalid(
                ctx,
                "initial_state.opm",
                f,
                format!(
                    "the OPM holds {} maneuver(s) (first at {}): say what to do with them, \
                     initial_state.opm_maneuvers = \"execute\" (`apsis propagate` flies them) \
                     or \"ignore\" (the state only; apsis designs its own burns)",
                    opm.maneuvers.len(),
                    crate::time::format_iso_utc(m.epoch_ignition)
                ),
            ));
        }
        (None, None) => Vec::new(),
    })
}

/// The inline forms and the OEM: `Ok(Ok(state))` for a Cartesian state (inline or
/// interpolated from the OEM), `Ok(Err(resolved))` for the element forms, which are
/// EME2000 and converted to Cartesian later.
fn from_inline(
    src: &StateSource<'_>,
    ctx: &str,
    resolve_path: &dyn Fn(&str) -> PathBuf,
) -> Result<std::result::Result<FramedState, ResolvedState>> {
    if src.epoch.is_empty() {
        return Err(invalid(
            ctx,
            "initial_state.epoch",
            "missing",
            "missing field `epoch`: give the epoch of the state (an OPM gives its own)",
        ));
    }
    let epoch = crate::time::parse_epoch(src.epoch)
        .map_err(|e| invalid(ctx, "initial_state.epoch", src.epoch, e.reason()))?;
    let frame = state_frame(ctx, src.frame)?;
    let (r, v, frame, description) = if let Some(f) = src.oem {
        let path = resolve_path(f);
        let (oem_frame, r, v) = interpolate_oem(&path, epoch)
            .map_err(|e| invalid(ctx, "initial_state.oem", f, e.to_string()))?;
        if oem_frame != frame && src.frame != "EME2000" {
            return Err(invalid(
                ctx,
                "initial_state.frame",
                src.frame,
                format!("the OEM's REF_FRAME is {oem_frame}: leave initial_state.frame out"),
            ));
        }
        let d = format!(
            "CCSDS OEM `{}` (REF_FRAME {oem_frame}) interpolated at {} UTC",
            path.display(),
            crate::time::format_iso_utc(epoch)
        );
        (r, v, oem_frame, d)
    } else if let Some((r, v)) = src.cartesian {
        (
            Vector3::from(r),
            Vector3::from(v),
            frame,
            format!("inline Cartesian state, {frame}"),
        )
    } else {
        return from_elements(src, ctx, epoch, frame).map(Err);
    };
    let cov = src
        .covariance
        .map(|c| inline_covariance(ctx, c, frame))
        .transpose()?;
    Ok(Ok(FramedState {
        epoch,
        frame,
        r,
        v,
        covariance: cov,
        opm_spacecraft: None,
        description,
    }))
}

/// The element forms (keplerian, apsides): EME2000 only, covariance not in RTN.
fn from_elements(
    src: &StateSource<'_>,
    ctx: &str,
    epoch: Epoch,
    frame: StateFrame,
) -> Result<ResolvedState> {
    if frame != StateFrame::Eme2000 {
        return Err(invalid(
            ctx,
            "initial_state.frame",
            src.frame,
            "the element forms (keplerian, apsides) are EME2000: give a Cartesian state \
             in another frame",
        ));
    }
    let covariance = src
        .covariance
        .map(|c| inline_covariance(ctx, c, frame))
        .transpose()?;
    if matches!(covariance, Some((CovarianceFrame::Rtn, _))) {
        // The RTN axes of an element state are known only after conversion:
        // resolved in the caller's Cartesian step is not worth a second path.
        return Err(invalid(
            ctx,
            "initial_state.covariance.frame",
            "RTN",
            "an RTN covariance needs a Cartesian state (position_km, velocity_kms, opm or oem)",
        ));
    }
    Ok(ResolvedState {
        epoch,
        cartesian: None,
        covariance: covariance.map(|(_, c)| to_array(&c)),
        opm_spacecraft: None,
        maneuvers: Vec::new(),
        description: "inline elements, EME2000".into(),
    })
}

/// The located state and its covariance converted to EME2000 (the Earth's orientation
/// read from the run's EOP when the state or covariance frame is Earth-fixed).
fn to_eme2000(
    src: &StateSource<'_>,
    resolve_path: &dyn Fn(&str) -> PathBuf,
    state: FramedState,
    maneuvers: Vec<crate::formats::opm::OpmManeuver>,
) -> Result<ResolvedState> {
    let FramedState {
        epoch,
        frame,
        r,
        v,
        covariance,
        opm_spacecraft,
        description,
    } = state;
    let needs_earth = frame.is_earth_fixed()
        || matches!(covariance, Some((CovarianceFrame::Cartesian(f), _)) if f.is_earth_fixed());
    let earth = if needs_earth {
        Some(EarthOrientation::new(eop_table(src, resolve_path)?))
    } else {
        None
    };
    let earth_ref = earth
        .as_ref()
        .map(|e| e as &dyn crate::frames::fk5::EarthAttitudeProvider);
    // EME2000 stays as written (a product with the identity would spread one NaN over
    // all six components and move the range checks' message off the key written).
    let (r, v) = if frame == StateFrame::Eme2000 {
        (r, v)
    } else {
        split(&(jacobian_to_eme2000(frame, epoch, earth_ref)? * stack(&r, &v)))
    };
    let covariance = match covariance {
        Some((cf, c)) => Some(to_array(&covariance_to_eme2000(
            cf, epoch, &r, &v, &c, earth_ref,
        )?)),
        None => None,
    };
    Ok(ResolvedState {
        epoch,
        cartesian: Some((r.into(), v.into())),
        covariance,
        opm_spacecraft,
        maneuvers,
        description: if frame == StateFrame::Eme2000 {
            description
        } else {
            format!("{description}, converted to EME2000")
        },
    })
}

/// An epoch as ISO 8601 UTC with nanoseconds (what [`crate::time::parse_epoch`] reads
/// back exactly).
pub fn format_epoch(e: Epoch) -> String {
    let (y, mo, d, h, mi, s, ns) = e.to_gregorian_utc();
    format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}.{ns:09}")
}

fn to_array(m: &Matrix6<f64>) -> [[f64; 6]; 6] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

/// `[initial_state.covariance]` checked (finite, symmetric, positive definite).
fn inline_covariance(
    ctx: &str,
    c: &StateCovarianceConfig,
    state_frame: StateFrame,
) -> Result<(CovarianceFrame, Matrix6<f64>)> {
    let frame = match &c.frame {
        None => CovarianceFrame::Cartesian(state_frame),
        Some(name) => CovarianceFrame::parse(name).ok_or_else(|| {
            invalid(
                ctx,
                "initial_state.covariance.frame",
                name,
                format!("supported frames are {FRAME_NAMES}, or RTN (RSW, RIC)"),
            )
        })?,
    };
    crate::covariance::InitialStateSampler::new(&c.matrix_km_kms, 1.0).map_err(|e| match e {
        ApsisError::InvalidInput {
            field,
            value,
            reason,
            ..
        } => invalid(
            ctx,
            &format!(
                "initial_state.covariance.{}",
                field.replace("covariance_km_kms", "matrix_km_kms")
            ),
            value,
            reason,
        ),
        other => other,
    })?;
    let m = Matrix6::from_fn(|i, j| 0.5 * (c.matrix_km_kms[i][j] + c.matrix_km_kms[j][i]));
    Ok((frame, m))
}

/// The EOP table the problem's runs use (`force_model.eop_file`, else the default).
fn eop_table(
    src: &StateSource<'_>,
    resolve_path: &dyn Fn(&str) -> PathBuf,
) -> Result<Option<EopTable>> {
    let ctx = src.problem_file.display().to_string();
    match src.eop_file {
        Some("none") => Ok(None),
        Some(f) => EopTable::from_file(resolve_path(f))
            .map(Some)
            .map_err(|e| invalid(&ctx, "force_model.eop_file", f, e.to_string())),
        None => Ok(Some(crate::data::store::default_eop()?.0)),
    }
}

/// The state of an OEM at `epoch` (module docs), in the OEM's frame.
pub fn interpolate_oem(
    path: &Path,
    epoch: Epoch,
) -> Result<(StateFrame, Vector3<f64>, Vector3<f64>)> {
    let text = crate::files::paths::read_text(path).map_err(|e| ApsisError::io(path, e))?;
    let (frame, records) = crate::formats::oem::parse_oem_segment(&text, path)?;
    let (first, last) = match (records.first(), records.last()) {
        (Some(f), Some(l)) => (f.epoch, l.epoch),
        _ => return Err(ApsisError::parse(path, 1, "no ephemeris lines")),
    };
    if epoch < first || epoch > last {
        return Err(ApsisError::parse(
            path,
            1,
            format!(
                "epoch {} UTC is outside the ephemeris {} to {} UTC",
                crate::time::format_iso_utc(epoch),
                crate::time::format_iso_utc(first),
                crate::time::format_iso_utc(last)
            ),
        ));
    }
    for w in records.windows(2) {
        if w[1].epoch <= w[0].epoch {
            return Err(ApsisError::parse(
                path,
                1,
                format!(
                    "epochs not increasing at {} UTC",
                    crate::time::format_iso_utc(w[1].epoch)
                ),
            ));
        }
    }
    const POINTS: usize = 8;
    let n = records.len().min(POINTS);
    let at = records.partition_point(|r| r.epoch < epoch);
    let start = at.saturating_sub(n / 2).min(records.len() - n);
    let nodes = &records[start..start + n];
    let t = |e: Epoch| (e - epoch).to_seconds();
    let mut r = Vector3::zeros();
    let mut v = Vector3::zeros();
    for (i, ni) in nodes.iter().enumerate() {
        let mut w = 1.0;
        for (j, nj) in nodes.iter().enumerate() {
            if i != j {
                // Lagrange basis at t = 0 (the epoch): prod (0 - t_j) / (t_i - t_j).
                w *= -t(nj.epoch) / (t(ni.epoch) - t(nj.epoch));
            }
        }
        r += ni.position_km * w;
        v += ni.velocity_kms * w;
    }
    Ok((frame, r, v))
}

/// Refuse an OPM's spacecraft parameter that disagrees with `[spacecraft]` (the problem
/// file's table is what the models use; a silent choice between two masses would be a
/// trap). Relative agreement to 1e-9 (the numbers are copies, not computations).
pub fn check_opm_spacecraft(
    ctx: &str,
    opm_file: &str,
    sc: &OpmSpacecraft,
    problem: [(&str, f64); 5],
) -> Result<()> {
    let opm = [
        ("MASS", sc.mass_kg),
        ("DRAG_AREA", sc.drag_area_m2),
        ("DRAG_COEFF", sc.drag_coeff),
        ("SOLAR_RAD_AREA", sc.solar_rad_area_m2),
        ("SOLAR_RAD_COEFF", sc.solar_rad_coeff),
    ];
    for ((keyword, o), (key, p)) in opm.iter().zip(problem) {
        if let Some(o) = o {
            if (o - p).abs() > 1e-9 * o.abs().max(p.abs()) {
                return Err(invalid(
                    ctx,
                    key,
                    p,
                    format!("the OPM `{opm_file}` gives {keyword} = {o}: make them agree"),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lagrange interpolation of a two-body OEM at mid-step reproduces the
    /// analytical state (Kepler) to below a millimetre: the degree-7 polynomial error
    /// over 60 s steps of a 95-minute orbit is (n h)^8 / 8! ~ 1e-12 relative.
    #[test]
    fn oem_interpolation_matches_two_body() {
        use crate::elements::kepler::KeplerianElements;
        let mu = crate::constants::MU_EARTH_KM3S2;
        let t0 = crate::time::parse_epoch("2022-08-07T04:36:09").unwrap();
        let k = KeplerianElements {
            sma_km: 6900.0,
            ecc: 0.001,
            inc_rad: 0.5,
            raan_rad: 1.0,
            argp_rad: 0.3,
            ta_rad: 0.0,
        };
        let state_at = |dt_s: f64| {
            let n = (mu / k.sma_km.powi(3)).sqrt();
            let m = n * dt_s;
            let ta = crate::elements::kepler::true_from_mean_anomaly(m, k.ecc).unwrap();
            KeplerianElements { ta_rad: ta, ..k }
                .to_cartesian(mu)
                .unwrap()
        };
        let mut text = String::from(
            "CCSDS_OEM_VERS = 2.0\nMETA_START\nOBJECT_NAME = X\nOBJECT_ID = X\nCENTER_NAME = EARTH\nREF_FRAME = GCRF\nTIME_SYSTEM = UTC\nMETA_STOP\n",
        );
        for i in 0..20 {
            let (r, v) = state_at(60.0 * i as f64);
            let e = t0 + hifitime::Duration::from_seconds(60.0 * i as f64);
            text.push_str(&format!(
                "{} {:.9} {:.9} {:.9} {:.12} {:.12} {:.12}\n",
                crate::time::format_iso_utc(e),
                r.x,
                r.y,
                r.z,
                v.x,
                v.y,
                v.z
            ));
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("e.oem");
        std::fs::write(&path, text).unwrap();
        let at = t0 + hifitime::Duration::from_seconds(630.0);
        let (frame, r, v) = interpolate_oem(&path, at).unwrap();
        assert_eq!(frame, StateFrame::Gcrf);
        let (r_ref, v_ref) = state_at(630.0);
        assert!((r - r_ref).norm() < 1e-6, "{} km", (r - r_ref).norm());
        assert!((v - v_ref).norm() < 1e-9, "{} km/s", (v - v_ref).norm());
        let late = t0 + hifitime::Duration::from_seconds(60.0 * 25.0);
        assert!(interpolate_oem(&path, late).is_err());
    }
}
