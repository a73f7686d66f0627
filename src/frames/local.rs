//! Local orbital frames built from the inertial position and velocity.
//!
//! Each function returns the 3x3 matrix whose columns are the local unit axes expressed
//! in the inertial frame (EME2000 here), so that
//!
//! ```text
//! a_inertial = A a_local,     a_local = A^T a_inertial.
//! ```
//!
//! - **VNB** (velocity, normal, binormal), GMAT's `VNB` axes of a `Local` thruster
//!   coordinate system (`ObjectReferencedAxes` with X = V, Y = N):
//!   `V = v/|v|`, `N = (r x v)/|r x v|`, `B = V x N`.
//!   For a circular orbit B points radially outward.
//! - **RIC** (radial, in-track, cross-track; also called RSW or LVLH-like "RTN"):
//!   `R = r/|r|`, `C = (r x v)/|r x v|`, `I = C x R`.
//!   For a circular orbit I is along the velocity.
//!
//! Both frames are undefined when r and v are parallel (rectilinear motion) or zero; the
//! builders then return an error instead of NaN.

use nalgebra::{Matrix3, Vector3};

use crate::{ApsisError, Result};

/// Smallest |r x v| / (|r| |v|) accepted: below it the orbit plane is numerically undefined
/// (the angle between r and v is under 2e-7 rad).
const MIN_SIN_FLIGHT_ANGLE: f64 = 1e-12;

/// Which local orbital frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LocalFrame {
    /// Velocity, normal (orbit angular momentum), binormal.
    Vnb,
    /// Radial, in-track, cross-track.
    Ric,
}

impl LocalFrame {
    /// The local axes as columns in inertial coordinates (see [`vnb_axes`], [`ric_axes`]).
    pub fn axes(
        self,
        position_km: &Vector3<f64>,
        velocity_kms: &Vector3<f64>,
    ) -> Result<Matrix3<f64>> {
        match self {
            Self::Vnb => vnb_axes(position_km, velocity_kms),
            Self::Ric => ric_axes(position_km, velocity_kms),
        }
    }
}

/// The unit orbit normal `(r x v)/|r x v|`, checked.
fn orbit_normal(position_km: &Vector3<f64>, velocity_kms: &Vector3<f64>) -> Result<Vector3<f64>> {
    let h = position_km.cross(velocity_kms);
    let scale = position_km.norm() * velocity_kms.norm();
    let h_norm = h.norm();
    if !(h_norm.is_finite() && scale.is_finite() && h_norm > MIN_SIN_FLIGHT_ANGLE * scale) {
        return Err(ApsisError::invalid(
            "local orbital frame",
            "position_km, velocity_kms",
            format!(
                "r = [{}, {}, {}], v = [{}, {}, {}]",
                position_km.x,
                position_km.y,
                position_km.z,
                velocity_kms.x,
                velocity_kms.y,
                velocity_kms.z
            ),
            "position and velocity must be finite, non-zero and not parallel",
        ));
    }
    Ok(h / h_norm)
}

/// VNB axes as columns `[V N B]` in inertial coordinates.
pub fn vnb_axes(position_km: &Vector3<f64>, velocity_kms: &Vector3<f64>) -> Result<Matrix3<f64>> {
    let n = orbit_normal(position_km, velocity_kms)?;
    let v = velocity_kms.normalize();
    let b = v.cross(&n);
    Ok(Matrix3::from_columns(&[v, n, b]))
}

/// RIC axes as columns `[R I C]` in inertial coordinates.
pub fn ric_axes(position_km: &Vector3<f64>, velocity_kms: &Vector3<f64>) -> Result<Matrix3<f64>> {
    let c = orbit_normal(position_km, velocity_kms)?;
    let r = position_km.normalize();
    let i = c.cross(&r);
    Ok(Matrix3::from_columns(&[r, i, c]))
}

/// A vector given in local components, expressed in the inertial frame: `A a_local`.
pub fn local_to_inertial(axes: &Matrix3<f64>, local: &Vector3<f64>) -> Vector3<f64> {
    axes * local
}

/// An inertial vector's local components: `A^T a_inertial`.
pub fn inertial_to_local(axes: &Matrix3<f64>, inertial: &Vector3<f64>) -> Vector3<f64> {
    axes.tr_mul(inertial)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Unit vectors built from a normalised cross product are orthonormal to a few ulp.
    const ORTHONORMAL_TOL: f64 = 1e-14;

    fn assert_proper_orthonormal(a: &Matrix3<f64>) {
        let err = (a.transpose() * a - Matrix3::identity()).abs().max();
        assert!(err < ORTHONORMAL_TOL, "A^T A - I = {err}");
        assert!(
            (a.determinant() - 1.0).abs() < ORTHONORMAL_TOL,
            "det = {}",
            a.determinant()
        );
    }

    fn close(a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
        (a - b).norm() < ORTHONORMAL_TOL
    }

    #[test]
    fn circular_equatorial_orbit_has_the_textbook_axes() {
        // r along x, v along y: the orbit normal is +z.
        let r = Vector3::new(7_000.0, 0.0, 0.0);
        let v = Vector3::new(0.0, 7.5, 0.0);
        let vnb = vnb_axes(&r, &v).unwrap();
        assert!(close(&vnb.column(0).into(), &Vector3::y()));
        assert!(close(&vnb.column(1).into(), &Vector3::z()));
        assert!(close(&vnb.column(2).into(), &Vector3::x())); // B = V x N is radial outward
        let ric = ric_axes(&r, &v).unwrap();
        assert!(close(&ric.column(0).into(), &Vector3::x()));
        assert!(close(&ric.column(1).into(), &Vector3::y()));
        assert!(close(&ric.column(2).into(), &Vector3::z()));
    }

    #[test]
    fn appendix_a_state_axes_are_right_handed_and_point_where_they_should() {
        // Paper Appendix A initial state (EME2000).
        let r = Vector3::new(-1368.95, -6097.89, 2910.01);
        let v = Vector3::new(7.46047, -1.35143, 0.685633);
        for kind in [LocalFrame::Vnb, LocalFrame::Ric] {
            let a = kind.axes(&r, &v).unwrap();
            assert_proper_orthonormal(&a);
            let (x, y, z) = (a.column(0), a.column(1), a.column(2));
            assert!(close(&x.cross(&y), &z.into()));
        }
        let vnb = vnb_axes(&r, &v).unwrap();
        // +V thrust in local components is the velocity direction inertially.
        let thrust = local_to_inertial(&vnb, &Vector3::x());
        assert!(close(&thrust, &v.normalize()));
        // The velocity has no N or B component; the position has no N component.
        let v_local = inertial_to_local(&vnb, &v);
        assert!((v_local - Vector3::new(v.norm(), 0.0, 0.0)).norm() < 1e-12);
        assert!(inertial_to_local(&vnb, &r).y.abs() < 1e-9);
        // RIC: r is purely radial.
        let ric = ric_axes(&r, &v).unwrap();
        let r_local = inertial_to_local(&ric, &r);
        assert!((r_local - Vector3::new(r.norm(), 0.0, 0.0)).norm() < 1e-9);
    }

    #[test]
    fn degenerate_states_are_errors() {
        let r = Vector3::new(7_000.0, 0.0, 0.0);
        assert!(vnb_axes(&r, &Vector3::new(1.0, 0.0, 0.0)).is_err());
        assert!(ric_axes(&r, &Vector3::zeros()).is_err());
        assert!(vnb_axes(&Vector3::zeros(), &Vector3::y()).is_err());
        assert!(ric_axes(&r, &Vector3::new(f64::NAN, 1.0, 0.0)).is_err());
    }

    proptest! {
        #[test]
        fn frames_are_orthonormal_and_round_trip(
            rx in -1e4..1e4f64, ry in -1e4..1e4f64, rz in -1e4..1e4f64,
            vx in -10.0..10.0f64, vy in -10.0..10.0f64, vz in -10.0..10.0f64,
            ax in -1.0..1.0f64, ay in -1.0..1.0f64, az in -1.0..1.0f64,
        ) {
            let r = Vector3::new(rx, ry, rz);
            let v = Vector3::new(vx, vy, vz);
            prop_assume!(r.cross(&v).norm() > 1e-3 * r.norm() * v.norm());
            for kind in [LocalFrame::Vnb, LocalFrame::Ric] {
                let a = kind.axes(&r, &v).unwrap();
                assert_proper_orthonormal(&a);
                let local = Vector3::new(ax, ay, az);
                let back = inertial_to_local(&a, &local_to_inertial(&a, &local));
                prop_assert!((back - local).norm() < ORTHONORMAL_TOL);
            }
        }
    }
}
