//! States and covariances between the frames an orbit-determination product comes in
//! and apsis' working frame, EME2000 (GMAT `EarthMJ2000Eq`).
//!
//! Every conversion here is linear in the Cartesian state `x = (r, v)` at a fixed epoch,
//! so it is one 6x6 matrix `J`: `x_eme2000 = J x_frame`, and a covariance transforms as
//! `P_eme2000 = J P_frame J^T` (first-order propagation of a Gaussian, exact for a linear map).
//!
//! - **GCRF / ICRF** (the ICRS axes, Earth-centred): `r_eme2000 = B r_gcrf` with the
//!   constant frame-bias matrix `B` of IERS Conventions 2010, section 5.4.4 (eq. 5.21):
//!   `B = R1(-eta0) R2(xi0) R3(d_alpha0)`, `d_alpha0 = -14.6 mas`,
//!   `xi0 = -16.617 mas`, `eta0 = -6.8192 mas` (about 23 mas in all, 0.8 m at 7000 km).
//!   Computed by `sofars::pnp::bp00` (SOFA `iauBp00`, the IAU 2000 bias). GCRF and ICRF
//!   axes are the same here (ICRF is the realisation of the ICRS axes; the origin is the
//!   Earth's centre in both uses).
//! - **ITRF / EarthFixed**: GMAT's `EarthFixed` axes, [`crate::frames::fk5`] (IAU-1976
//!   precession, IAU-1980 nutation, GMST 1982, polar motion, from the run's EOP):
//!   `r_eme2000 = M^T r_ecef`, `v_eme2000 = M^T v_ecef + w x r_eme2000` with `w` the
//!   Earth's angular velocity in EME2000. This realisation of the terrestrial frame
//!   differs from the IERS 2010 (CIO-based) ITRF by the IAU-1980 nutation model error
//!   (a few 1e-7 rad, a few metres at LEO; `fk5` tests against Orekit).
//! - **TEME** (true equator, mean equinox: the frame of SGP4/TLE states): Vallado,
//!   Crawford, Hujsak and Kelso, "Revisiting Spacetrack Report #3", AIAA 2006-6753,
//!   section "Coordinate frames" and their `teme2eci`: TEME differs from true-of-date
//!   by the equation of the equinoxes about the true pole,
//!   `r_tod = R3(-EqE) r_teme`, with the IAU-1982 form `EqE = dPsi cos(eps_mean)`
//!   (the 1994 kinematic terms are not part of TEME); then `r_eme2000 = (N P)^T r_tod`.
//!   The slow rotation of `N P` (1e-12 rad/s) is neglected in the velocity, as there
//!   (7e-9 km/s at 7000 km).
//!
//! Local frames (RTN/RIC) apply to covariances only: [`rtn_to_inertial_covariance`].
//! [`states_in_frame`] writes an EME2000 ephemeris (and its covariances) in another frame.

use hifitime::Epoch;
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use super::fk5::EarthAttitudeProvider;
#[cfg(test)]
use super::fk5::EarthOrientation;
use crate::{ApsisError, Result};

/// A frame a state (or a Cartesian covariance) can be given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum StateFrame {
    /// Mean equator and equinox of J2000 (GMAT `EarthMJ2000Eq`).
    Eme2000,
    /// Geocentric Celestial Reference Frame (ICRS axes).
    Gcrf,
    /// Earth-fixed (GMAT `EarthFixed`, FK5 chain with EOP).
    Itrf,
    /// True equator, mean equinox (SGP4).
    Teme,
}

/// The names [`StateFrame::parse`] accepts, for messages.
pub const FRAME_NAMES: &str = "EME2000 (or EarthMJ2000Eq, J2000), GCRF (or ICRF), \
     ITRF (or EarthFixed, ITRF93, ITRF2000, ITRF2005, ITRF2008, ITRF2014, ITRF2020) or TEME";

impl StateFrame {
    /// From a problem-file or CCSDS name (case-insensitive).
    pub fn parse(name: &str) -> Option<Self> {
        match name.trim().to_ascii_uppercase().as_str() {
            "EME2000" | "EARTHMJ2000EQ" | "J2000" => Some(Self::Eme2000),
            "GCRF" | "ICRF" => Some(Self::Gcrf),
            "ITRF" | "EARTHFIXED" | "ITRF93" | "ITRF97" | "ITRF2000" | "ITRF2005" | "ITRF2008"
            | "ITRF2014" | "ITRF2020" | "ITRF-93" | "ITRF-97" => Some(Self::Itrf),
            "TEME" => Some(Self::Teme),
            _ => None,
        }
    }

    /// The CCSDS `REF_FRAME` value.
    pub fn ccsds_name(self) -> &'static str {
        match self {
            Self::Eme2000 => "EME2000",
            Self::Gcrf => "GCRF",
            Self::Itrf => "ITRF",
            Self::Teme => "TEME",
        }
    }

    /// Whether the frame rotates with the Earth (needs the EOP).
    pub fn is_earth_fixed(self) -> bool {
        self == Self::Itrf
    }
}

impl std::fmt::Display for StateFrame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.ccsds_name())
    }
}

/// The frame of a covariance: Cartesian axes of a [`StateFrame`], or the state's local
/// RTN axes (CCSDS `RTN`, also `RSW`, `RIC`: radial, transverse, normal).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum CovarianceFrame {
    /// Axes of a state frame.
    Cartesian(StateFrame),
    /// Radial, transverse (in-track), normal (cross-track).
    Rtn,
}

impl CovarianceFrame {
    /// From a problem-file or CCSDS name (case-insensitive).
    pub fn parse(name: &str) -> Option<Self> {
        match name.trim().to_ascii_uppercase().as_str() {
            "RTN" | "RSW" | "RIC" => Some(Self::Rtn),
            other => StateFrame::parse(other).map(Self::Cartesian),
        }
    }

    /// The CCSDS `COV_REF_FRAME` value.
    pub fn ccsds_name(self) -> &'static str {
        match self {
            Self::Cartesian(f) => f.ccsds_name(),
            Self::Rtn => "RTN",
        }
    }
}

/// A covariance in `frame` about the EME2000 state `(r, v)` at `epoch`, in EME2000.
pub fn covariance_to_eme2000(
    frame: CovarianceFrame,
    epoch: Epoch,
    position_km: &Vector3<f64>,
    velocity_kms: &Vector3<f64>,
    covariance: &Matrix6<f64>,
    earth: Option<&dyn EarthAttitudeProvider>,
) -> Result<Matrix6<f64>> {
    match frame {
        CovarianceFrame::Rtn => rtn_to_inertial_covariance(position_km, velocity_kms, covariance),
        CovarianceFrame::Cartesian(f) => {
            let j = jacobian_to_eme2000(f, epoch, earth)?;
            Ok(j * covariance * j.transpose())
        }
    }
}

/// The frame-bias matrix `B`: `r_eme2000 = B r_gcrf` (IERS 2010 eq. 5.21 via SOFA `iauBp00`).
pub fn gcrf_to_eme2000() -> Matrix3<f64> {
    // The bias is constant; the date only selects precession, which is not used.
    let (rb, _, _) = sofars::pnp::bp00(2_451_545.0, 0.0);
    Matrix3::new(
        rb[0][0], rb[0][1], rb[0][2], rb[1][0], rb[1][1], rb[1][2], rb[2][0], rb[2][1], rb[2][2],
    )
}

/// TEME to EME2000 at `epoch` (module docs: `(N P)^T R3(-EqE)`).
pub fn teme_to_eme2000(epoch: Epoch) -> Matrix3<f64> {
    let (np, eqe_rad) = super::fk5::eme2000_to_tod_and_eqe82(epoch);
    // R3(-EqE) as a passive rotation: the TEME x axis (mean equinox) is EqE west of the
    // true equinox.
    let (s, c) = (-eqe_rad).sin_cos();
    let r3 = Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0);
    np.transpose() * r3
}

fn block_rotation(m: &Matrix3<f64>) -> Matrix6<f64> {
    let mut j = Matrix6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(m);
    j.fixed_view_mut::<3, 3>(3, 3).copy_from(m);
    j
}

/// `J` with `x_eme2000 = J x_frame` at `epoch`. `earth` is needed for ITRF only.
pub fn jacobian_to_eme2000(
    frame: StateFrame,
    epoch: Epoch,
    earth: Option<&dyn EarthAttitudeProvider>,
) -> Result<Matrix6<f64>> {
    Ok(match frame {
        StateFrame::Eme2000 => Matrix6::identity(),
        StateFrame::Gcrf => block_rotation(&gcrf_to_eme2000()),
        StateFrame::Teme => block_rotation(&teme_to_eme2000(epoch)),
        StateFrame::Itrf => {
            let earth = earth.ok_or_else(|| {
                ApsisError::invalid("frame", "ITRF", "no Earth orientation", "needs the EOP")
            })?;
            let att = earth.attitude(epoch)?;
            let mt = att.eme2000_to_ecef.transpose();
            let mut j = block_rotation(&mt);
            // v_eme2000 = M^T v_ecef + w x (M^T r_ecef).
            let w = att.earth_omega_eme2000_rad_s.cross_matrix();
            j.fixed_view_mut::<3, 3>(3, 0).copy_from(&(w * mt));
            j
        }
    })
}

/// `J` with `x_frame = J x_eme2000` at `epoch` (the inverse of [`jacobian_to_eme2000`],
/// written out: each block is a rotation).
pub fn jacobian_from_eme2000(
    frame: StateFrame,
    epoch: Epoch,
    earth: Option<&dyn EarthAttitudeProvider>,
) -> Result<Matrix6<f64>> {
    Ok(match frame {
        StateFrame::Eme2000 => Matrix6::identity(),
        StateFrame::Gcrf => block_rotation(&gcrf_to_eme2000().transpose()),
        StateFrame::Teme => block_rotation(&teme_to_eme2000(epoch).transpose()),
        StateFrame::Itrf => {
            let earth = earth.ok_or_else(|| {
                ApsisError::invalid("frame", "ITRF", "no Earth orientation", "needs the EOP")
            })?;
            let att = earth.attitude(epoch)?;
            let m = att.eme2000_to_ecef;
            let mut j = block_rotation(&m);
            // v_ecef = M (v - w x r).
            let w = att.earth_omega_eme2000_rad_s.cross_matrix();
            j.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-(m * w)));
            j
        }
    })
}

/// EME2000 states in `frame` (the output side of `--frame`), with each covariance
/// (EME2000, km and km/s) transformed alongside.
pub fn states_in_frame(
    states: &[crate::SpacecraftState],
    covariances: &[Matrix6<f64>],
    frame: StateFrame,
    earth: Option<&dyn EarthAttitudeProvider>,
) -> Result<(Vec<crate::SpacecraftState>, Vec<Matrix6<f64>>)> {
    let mut out = Vec::with_capacity(states.len());
    let mut covs = Vec::with_capacity(covariances.len());
    for (i, s) in states.iter().enumerate() {
        let j = jacobian_from_eme2000(frame, s.epoch, earth)?;
        let (r, v) = split(&(j * stack(&s.position_km, &s.velocity_kms)));
        out.push(crate::SpacecraftState {
            position_km: r,
            velocity_kms: v,
            ..*s
        });
        if let Some(p) = covariances.get(i) {
            covs.push(j * p * j.transpose());
        }
    }
    Ok((out, covs))
}

/// Stack a position and velocity.
pub fn stack(r: &Vector3<f64>, v: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(r.x, r.y, r.z, v.x, v.y, v.z)
}

/// Split a stacked state.
pub fn split(x: &Vector6<f64>) -> (Vector3<f64>, Vector3<f64>) {
    (x.fixed_rows::<3>(0).into(), x.fixed_rows::<3>(3).into())
}

/// A covariance given in the RTN (RIC, RSW: radial, transverse, normal) axes of the
/// inertial state `(r, v)`, in those inertial axes: `P = A6 P_rtn A6^T` with `A6` the
/// block diagonal of the RTN axes [`crate::frames::local::ric_axes`] (columns R, T, N).
/// This is the CCSDS convention for `COV_REF_FRAME = RTN`: the axes are frozen at the
/// epoch (the velocity rows are not corrected for the frame's rotation, which would
/// mix in `w x dr`, a 1e-3 relative change).
pub fn rtn_to_inertial_covariance(
    position_km: &Vector3<f64>,
    velocity_kms: &Vector3<f64>,
    rtn: &Matrix6<f64>,
) -> Result<Matrix6<f64>> {
    let a = block_rotation(&super::local::ric_axes(position_km, velocity_kms)?);
    Ok(a * rtn * a.transpose())
}

#[cfg(test)]
#[allow(clippy::excessive_precision)]
mod tests {
    use super::*;
    use crate::time::parse_epoch;

    /// Orekit 13.1.9 EME2000 -> GCRF, `r_gcrf = B r_eme2000`
    /// (/work/shared/reference/appendix_a_initial_epoch.txt, B_row0..2).
    const OREKIT_B: [[f64; 3]; 3] = [
        [0.999999999999994, 0.000000070782795, -0.000000080562174],
        [-0.000000070782797, 0.999999999999997, -0.000000033060409],
        [0.000000080562171, 0.000000033060415, 0.999999999999996],
    ];

    /// The bias matches Orekit's to the 15 printed decimals (both use the IERS 2003
    /// values of IERS 2010 eq. 5.21); the matrix is about 23 mas from the identity.
    #[test]
    fn frame_bias_matches_orekit() {
        let b = gcrf_to_eme2000().transpose();
        for i in 0..3 {
            for j in 0..3 {
                assert!((b[(i, j)] - OREKIT_B[i][j]).abs() < 2e-15, "{i}{j}");
            }
        }
        let angle_mas = (b - Matrix3::identity()).norm() / 2f64.sqrt() * 206_264_806.2;
        assert!((angle_mas - 23.0).abs() < 1.0, "{angle_mas} mas");
    }

    /// TEME and EME2000 differ by precession since 2000 (22.6 years: 0.31 deg) about
    /// the pole; the round trip with its inverse is the identity.
    #[test]
    fn teme_is_precession_from_eme2000_and_inverts() {
        let t = parse_epoch("2022-08-07T04:36:09").unwrap();
        let m = teme_to_eme2000(t);
        let angle_deg = ((m.trace() - 1.0) / 2.0).acos().to_degrees();
        // General precession 50.29"/yr over 22.6 yr = 0.316 deg, plus nutation in
        // obliquity (< 10") and the pole's tilt (precession in declination).
        assert!((angle_deg - 0.316).abs() < 0.01, "{angle_deg}");
        let j = jacobian_from_eme2000(StateFrame::Teme, t, None).unwrap()
            * jacobian_to_eme2000(StateFrame::Teme, t, None).unwrap();
        assert!((j - Matrix6::identity()).amax() < 1e-15);
    }

    /// The ITRF map and its written-out inverse compose to the identity, and an object
    /// at rest in ITRF moves with the Earth's rotation in EME2000.
    #[test]
    fn itrf_round_trip_and_rotation_velocity() {
        let t = parse_epoch("2022-08-07T04:36:09").unwrap();
        let earth = EarthOrientation::new(None);
        let to = jacobian_to_eme2000(StateFrame::Itrf, t, Some(&earth)).unwrap();
        let from = jacobian_from_eme2000(StateFrame::Itrf, t, Some(&earth)).unwrap();
        assert!((to * from - Matrix6::identity()).amax() < 1e-15);
        let x = to * Vector6::new(6378.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let speed = x.fixed_rows::<3>(3).norm();
        // w R = 7.292115e-5 rad/s x 6378 km = 0.4651 km/s.
        assert!((speed - 7.292_115e-5 * 6378.0).abs() < 1e-6, "{speed}");
    }

    /// An RTN covariance with only radial variance becomes the variance along r.
    #[test]
    fn rtn_radial_variance_lies_along_r() {
        let r = Vector3::new(-1368.95, -6097.89, 2910.01);
        let v = Vector3::new(7.46047, -1.35143, 0.685633);
        let mut rtn = Matrix6::zeros();
        rtn[(0, 0)] = 4.0;
        let p = rtn_to_inertial_covariance(&r, &v, &rtn).unwrap();
        let u = r.normalize();
        let along = (u.transpose() * p.fixed_view::<3, 3>(0, 0) * u)[0];
        assert!((along - 4.0).abs() < 1e-12);
        assert!((p.fixed_view::<3, 3>(0, 0).trace() - 4.0).abs() < 1e-12);
    }
}
