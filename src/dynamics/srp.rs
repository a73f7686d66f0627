//! Cannonball solar radiation pressure with a conical Earth shadow, as GMAT's
//! `SolarRadiationPressure` (`SRPModel = Spherical`) and `ShadowState::FindShadowState`.
//!
//! # Acceleration
//!
//! Montenbruck & Gill, *Satellite Orbits* (2000), eq. 3.75, in GMAT's form:
//!
//! ```text
//! a = nu * P * Cr * (A / m) * (AU / |d|)^2 * d / |d|,      d = r - r_sun,   P = flux / c
//! ```
//!
//! `d` points from the Sun to the spacecraft, so the push is away from the Sun. `P` is the
//! radiation pressure at the reference distance: GMAT divides its `Flux` (W/m^2) by the speed
//! of light and scales by the square of `Nominal_Sun / |d|`, with `Nominal_Sun` =
//! 149,597,870.691 km (the IAU 1976 AU of DE405, not the IAU 2012 value); Fermi's flux is
//! 1370.052 W/m^2, GMAT's default 1367. `Cr`, the area `A` (m^2) and the total mass `m` (kg)
//! give m/s^2; the factor 1e-3 converts to km/s^2.
//!
//! # Shadow function
//!
//! `nu` in [0, 1] is the fraction of the solar disc visible from the spacecraft (Montenbruck
//! & Gill sec. 3.4.2, eqs. 3.85-3.94), with the Earth as a sphere of GMAT's
//! `Earth.EquatorialRadius` 6378.1363 km (no atmosphere added) and the Sun of
//! `Sun.EquatorialRadius` 695,990 km. From the spacecraft the Sun has apparent radius
//! `a = asin(R_sun / |r_sun - r|)`, the Earth `b = asin(R_earth / |r|)`, and their centres are
//! `c` apart. Then
//!
//! ```text
//! c >= a + b          full sun            nu = 1
//! c <= b - a          umbra               nu = 0
//! |a - b| < c < a + b penumbra            nu = 1 - A_overlap / (pi a^2),
//!                     x = (c^2 + a^2 - b^2) / (2c),  y = sqrt(a^2 - x^2),
//!                     A_overlap = a^2 acos(x/a) + b^2 acos((c - x)/b) - c y
//! c <= a - b          annulus (antumbra)  nu = 1 - b^2/a^2
//! ```
//!
//! and, as in GMAT, a spacecraft on the sunlit side of the Earth (`r . r_sun > 0`) is taken as
//! fully lit. GMAT's antumbra branch reads `1 - b*b/a*a`, which by precedence is `1 - b^2`;
//! here it is the intended `1 - b^2/a^2`. Below about 1.4 million km the Earth's umbra cone has
//! not closed, so that branch is never reached by an Earth orbiter.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::constants::{C_LIGHT_M_S, R_EARTH_KM, R_SUN_KM};
use crate::dynamics::{Environment, ForceModel};
use crate::{ApsisError, Result, SpacecraftState};

/// GMAT's `SolarRadiationPressure` reference distance `Nominal_Sun`, km (IAU 1976 AU).
pub const GMAT_NOMINAL_SUN_KM: f64 = 149_597_870.691;

/// Solar flux at 1 AU used for Fermi in the paper, W/m^2.
pub const FERMI_SOLAR_FLUX_W_M2: f64 = 1_370.052;

/// Metres per second squared to kilometres per second squared.
const KMS2_PER_MS2: f64 = 1e-3;

/// Which shadow the Earth casts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ShadowModel {
    /// No eclipses: always full sun.
    None,
    /// Conical umbra and penumbra (GMAT's `DualCone`).
    #[default]
    Conical,
}

/// Settings of the cannonball SRP model; this is also the problem-file schema.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SrpSettings {
    /// Reflectivity coefficient `Cr` (GMAT `Cr`; 1 absorbs, 2 reflects specularly).
    /// Fermi: 0.75.
    pub cr: f64,
    /// Cross-section facing the Sun, m^2 (GMAT `SRPArea`). Fermi: 14.18.
    pub area_m2: f64,
    /// Solar flux at 1 AU, W/m^2 (GMAT `Flux`). Default 1370.052 (the paper's value).
    #[serde(default = "default_flux_w_m2")]
    pub flux_w_m2: f64,
    /// Earth shadow model. Default `conical`.
    #[serde(default)]
    pub shadow: ShadowModel,
}

fn default_flux_w_m2() -> f64 {
    FERMI_SOLAR_FLUX_W_M2
}

impl SrpSettings {
    /// Fermi's values from the paper's Appendix A: Cr 0.75, 14.18 m^2, 1370.052 W/m^2, conical.
    pub fn fermi() -> Self {
        Self {
            cr: 0.75,
            area_m2: 14.18,
            flux_w_m2: FERMI_SOLAR_FLUX_W_M2,
            shadow: ShadowModel::Conical,
        }
    }

    /// Check every field; the error names the field and its value.
    pub fn validate(&self) -> Result<()> {
        let check = |field: &str, value: f64, ok: bool, reason: &str| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(ApsisError::invalid("SRP settings", field, value, reason))
            }
        };
        check(
            "cr",
            self.cr,
            self.cr >= 0.0,
            "must be finite and non-negative",
        )?;
        check(
            "area_m2",
            self.area_m2,
            self.area_m2 >= 0.0,
            "must be finite and non-negative",
        )?;
        check(
            "flux_w_m2",
            self.flux_w_m2,
            self.flux_w_m2 > 0.0,
            "must be finite and positive",
        )
    }
}

/// Cannonball solar radiation pressure force model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolarRadiationPressure {
    settings: SrpSettings,
    /// `P Cr A AU^2 * 1e-3`: the acceleration times mass times squared distance, in
    /// kg km^3 / s^2 (N/m^2 * m^2 = N, and N/kg = m/s^2, then 1e-3 to km/s^2; AU in km).
    strength_kg_km3_s2: f64,
}

impl SolarRadiationPressure {
    /// Build from validated settings.
    pub fn new(settings: SrpSettings) -> Result<Self> {
        settings.validate()?;
        let pressure_n_m2 = settings.flux_w_m2 / C_LIGHT_M_S;
        let strength_kg_km3_s2 = pressure_n_m2
            * settings.cr
            * settings.area_m2
            * KMS2_PER_MS2
            * GMAT_NOMINAL_SUN_KM
            * GMAT_NOMINAL_SUN_KM;
        Ok(Self {
            settings,
            strength_kg_km3_s2,
        })
    }

    /// The settings this model was built from.
    pub fn settings(&self) -> &SrpSettings {
        &self.settings
    }

    /// Fraction of the solar disc seen from `r_km` (geocentric EME2000), given the geocentric
    /// Sun `sun_km`, under this model's shadow setting.
    pub fn sunlit_fraction(&self, r_km: &Vector3<f64>, sun_km: &Vector3<f64>) -> f64 {
        match self.settings.shadow {
            ShadowModel::None => 1.0,
            ShadowModel::Conical => conical_shadow_fraction(r_km, sun_km, R_SUN_KM, R_EARTH_KM),
        }
    }

    /// SRP acceleration in km/s^2 for a spacecraft of `mass_kg` at `r_km`, Sun at `sun_km`.
    pub fn acceleration_at_kms2(
        &self,
        r_km: &Vector3<f64>,
        sun_km: &Vector3<f64>,
        mass_kg: f64,
    ) -> Result<Vector3<f64>> {
        if !(mass_kg.is_finite() && mass_kg > 0.0) {
            return Err(ApsisError::invalid(
                "solar radiation pressure",
                "mass_kg",
                mass_kg,
                "must be finite and positive",
            ));
        }
        let d_km = r_km - sun_km;
        let d2 = d_km.norm_squared();
        if !(d2.is_finite() && d2 > 0.0) {
            return Err(ApsisError::Model {
                model: "solar radiation pressure".into(),
                reason: format!(
                    "spacecraft-Sun distance^2 {d2} km^2 (r = {:?} km, Sun = {:?} km)",
                    r_km.as_slice(),
                    sun_km.as_slice()
                ),
            });
        }
        let nu = self.sunlit_fraction(r_km, sun_km);
        // nu * strength / (m |d|^2) * d/|d|
        Ok(d_km * (nu * self.strength_kg_km3_s2 / (mass_kg * d2 * d2.sqrt())))
    }
}

impl ForceModel for SolarRadiationPressure {
    fn name(&self) -> &str {
        "solar radiation pressure"
    }

    fn acceleration_kms2(
        &self,
        env: &Environment,
        state: &SpacecraftState,
    ) -> Result<Vector3<f64>> {
        self.acceleration_at_kms2(&state.position_km, &env.sun_eme2000_km, state.mass_kg)
    }

    fn switching_function_count(&self) -> usize {
        match self.settings.shadow {
            ShadowModel::None => 0,
            ShadowModel::Conical => 2,
        }
    }

    /// The conical shadow's fraction of the solar disc is continuous across the penumbra's
    /// outer and inner edges: only its rate jumps there.
    fn switches_are_jumps(&self) -> bool {
        false
    }

    /// The shadow edges need the Sun (and the state), not the Earth's rotation.
    fn switch_inputs(&self) -> crate::dynamics::SwitchInputs {
        crate::dynamics::SwitchInputs::SunMoon
    }

    fn switching_functions(&self, env: &Environment, state: &SpacecraftState, out: &mut Vec<f64>) {
        if self.settings.shadow == ShadowModel::Conical {
            out.extend(conical_shadow_switches_rad(
                &state.position_km,
                &env.sun_eme2000_km,
                R_SUN_KM,
                R_EARTH_KM,
            ));
        }
    }
}

/// Angle between two vectors, rad, accurate at every angle (atan2 of |u x v| and u . v).
#[inline]
fn angle_between_rad(u: &Vector3<f64>, v: &Vector3<f64>) -> f64 {
    u.cross(v).norm().atan2(u.dot(v))
}

/// Conical shadow function `nu` (module docs): the visible fraction of the solar disc from a
/// spacecraft at geocentric `r_km`, the Sun at geocentric `sun_km`, with Sun radius
/// `sun_radius_km` and occulting (Earth) radius `body_radius_km`.
///
/// Follows GMAT's `ShadowState::FindShadowState` branch for branch; inside the occulting body
/// it returns 0, inside the Sun 1.
pub fn conical_shadow_fraction(
    r_km: &Vector3<f64>,
    sun_km: &Vector3<f64>,
    sun_radius_km: f64,
    body_radius_km: f64,
) -> f64 {
    // The hemisphere facing the Sun is always lit.
    if r_km.dot(sun_km) > 0.0 {
        return 1.0;
    }
    let to_sun_km = sun_km - r_km;
    let sun_dist_km = to_sun_km.norm();
    if sun_radius_km >= sun_dist_km {
        return 1.0;
    }
    if body_radius_km >= r_km.norm() {
        return 0.0;
    }
    let ShadowGeometry { a, b, c } =
        ShadowGeometry::new(r_km, sun_km, sun_radius_km, body_radius_km);
    if c >= a + b {
        1.0
    } else if c <= b - a {
        0.0
    } else if c > (a - b).abs() {
        1.0 - disc_overlap_area(a, b, c) / (std::f64::consts::PI * a * a)
    } else {
        // Annular eclipse: the whole occulting disc lies inside the solar disc.
        1.0 - (b * b) / (a * a)
    }
}

/// Apparent radii and separation of the Sun and the occulting body seen from the spacecraft
/// (Montenbruck & Gill sec. 3.4.2), rad.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ShadowGeometry {
    /// Apparent radius of the Sun, `asin(R_sun / |r_sun - r|)`.
    a: f64,
    /// Apparent radius of the occulting body, `asin(R_body / |r|)`.
    b: f64,
    /// Angle between the centres of the two discs.
    c: f64,
}

impl ShadowGeometry {
    /// Outside both bodies; the ratios are clamped so a state inside one still gives finite
    /// angles (the callers treat those cases first).
    fn new(
        r_km: &Vector3<f64>,
        sun_km: &Vector3<f64>,
        sun_radius_km: f64,
        body_radius_km: f64,
    ) -> Self {
        let to_sun_km = sun_km - r_km;
        let a = (sun_radius_km / to_sun_km.norm()).min(1.0).asin();
        let b = (body_radius_km / r_km.norm()).min(1.0).asin();
        // Apparent separation between the centres of the Earth (direction -r) and the Sun.
        let c = angle_between_rad(&(-r_km), &to_sun_km);
        Self { a, b, c }
    }
}

/// The two switching functions of the conical shadow, rad: `c - (a + b)` (zero at the
/// penumbra boundary, first and last contact) and `c - (b - a)` (zero at the umbra boundary,
/// second and third contact). `nu` is 1 where the first is positive, 0 where the second is
/// negative, and smooth in between; it is not smooth across either zero (the overlap area
/// grows as the 3/2 power of the depth), so the propagator ends its steps there.
///
/// GMAT's sunlit-hemisphere shortcut (`r . r_sun > 0` is full sun) agrees with the cone test
/// whenever `a + b < 90 deg`, i.e. everywhere above the surface, so it adds no switch.
pub fn conical_shadow_switches_rad(
    r_km: &Vector3<f64>,
    sun_km: &Vector3<f64>,
    sun_radius_km: f64,
    body_radius_km: f64,
) -> [f64; 2] {
    let ShadowGeometry { a, b, c } =
        ShadowGeometry::new(r_km, sun_km, sun_radius_km, body_radius_km);
    [c - (a + b), c - (b - a)]
}

/// Area common to two discs of radii `a` and `b` whose centres are `c` apart, for
/// `|a - b| < c < a + b` (Montenbruck & Gill eqs. 3.92-3.93).
fn disc_overlap_area(a: f64, b: f64, c: f64) -> f64 {
    let x = (c * c + a * a - b * b) / (2.0 * c);
    // Rounding can push a^2 - x^2 and the cosines a hair outside their ranges at the edges.
    let y = (a * a - x * x).max(0.0).sqrt();
    let cos_a = (x / a).clamp(-1.0, 1.0);
    let cos_b = ((c - x) / b).clamp(-1.0, 1.0);
    a * a * cos_a.acos() + b * b * cos_b.acos() - c * y
}

#[cfg(test)]
mod tests {
    use super::*;
    use hifitime::Epoch;
    use nalgebra::Matrix3;

    // DE440 Sun at the Appendix A epoch, EME2000, km
    // (/work/shared/reference/appendix_a_initial_epoch.txt, Orekit block).
    const SUN_KM: [f64; 3] = [-106_112_265.764233, 99_493_484.190992, 43_130_233.852417];
    // Appendix A: total mass 4356 kg (paper; /work/shared/reference/README.md).
    const FERMI_MASS_KG: f64 = 4_356.0;

    fn model(shadow: ShadowModel) -> SolarRadiationPressure {
        SolarRadiationPressure::new(SrpSettings {
            shadow,
            ..SrpSettings::fermi()
        })
        .unwrap()
    }

    /// An orthonormal pair (sun_hat, perp) to place spacecraft relative to the Sun line.
    fn sun_frame() -> (Vector3<f64>, Vector3<f64>) {
        let s = Vector3::from(SUN_KM).normalize();
        let perp = s.cross(&Vector3::z()).normalize();
        (s, perp)
    }

    #[test]
    fn magnitude_at_one_au_matches_closed_form() {
        // At |d| = 1 AU in full sun: |a| = Cr (flux/c) A / m, in m/s^2. The flux pressure is
        // 1370.052 / 299792458 = 4.5700e-6 N/m^2; for Fermi |a| = 1.1158e-8 m/s^2.
        const REL_TOL: f64 = 1e-14;
        let srp = model(ShadowModel::Conical);
        // Spacecraft on the sunward side at exactly 1 AU (GMAT's) from the Sun.
        let sun = Vector3::from(SUN_KM);
        let r = sun - sun.normalize() * GMAT_NOMINAL_SUN_KM;
        assert!(r.dot(&sun) > 0.0);
        let a = srp.acceleration_at_kms2(&r, &sun, FERMI_MASS_KG).unwrap();
        let pressure_n_m2: f64 = 1_370.052 / 299_792_458.0;
        assert!((pressure_n_m2 - 4.5700e-6).abs() < 5e-11);
        let expected_kms2 = 0.75 * pressure_n_m2 * 14.18 / FERMI_MASS_KG / 1_000.0;
        assert!((expected_kms2 - 1.1158e-11).abs() < 1e-15);
        assert!((a.norm() - expected_kms2).abs() / expected_kms2 < REL_TOL);
        // Pushed away from the Sun.
        let away = (r - sun).normalize();
        assert!((a.normalize() - away).norm() < 1e-15);
    }

    #[test]
    fn inverse_square_in_distance() {
        // Doubling the Sun distance divides the acceleration by four (exactly, up to rounding).
        let srp = model(ShadowModel::None);
        let sun = Vector3::from(SUN_KM);
        let a1 = srp
            .acceleration_at_kms2(&Vector3::zeros(), &sun, FERMI_MASS_KG)
            .unwrap();
        let a2 = srp
            .acceleration_at_kms2(&Vector3::zeros(), &(2.0 * sun), FERMI_MASS_KG)
            .unwrap();
        assert!((a1.norm() / a2.norm() - 4.0).abs() < 1e-13);
    }

    #[test]
    fn full_sun_and_umbra() {
        let (s, perp) = sun_frame();
        let sun = Vector3::from(SUN_KM);
        let srp = model(ShadowModel::Conical);
        // Sunward side, terminator and just beyond the shadow's penumbra: full sun.
        for r in [s * 7_000.0, perp * 7_000.0, -s * 7_000.0 + perp * 6_500.0] {
            assert_eq!(srp.sunlit_fraction(&r, &sun), 1.0, "r = {r:?}");
        }
        // Straight behind the Earth at LEO and GEO radii: umbra, and zero acceleration.
        for dist in [6_678.0, 7_000.0, 42_164.0] {
            let r = -s * dist;
            assert_eq!(srp.sunlit_fraction(&r, &sun), 0.0);
            let a = srp.acceleration_at_kms2(&r, &sun, FERMI_MASS_KG).unwrap();
            assert_eq!(a, Vector3::zeros());
        }
        // Shadow switched off: behind the Earth is lit.
        assert_eq!(
            model(ShadowModel::None).sunlit_fraction(&(-s * 7_000.0), &sun),
            1.0
        );
    }

    /// Planar overlap of two discs by midpoint quadrature of the chord overlap, independent
    /// of the lens formula: discs of radii a (centre 0) and b (centre c on the x axis).
    fn overlap_by_quadrature(a: f64, b: f64, c: f64) -> f64 {
        let n = 400_000;
        let h = 2.0 * a / n as f64;
        (0..n)
            .map(|i| {
                let x = -a + (i as f64 + 0.5) * h;
                let half_sun = (a * a - x * x).max(0.0).sqrt();
                let dx = x - c;
                let half_body = if dx.abs() < b {
                    (b * b - dx * dx).sqrt()
                } else {
                    0.0
                };
                2.0 * half_sun.min(half_body) * h
            })
            .sum()
    }

    #[test]
    fn penumbra_against_quadrature_and_monotone_along_a_path() {
        // Walk at fixed geocentric distance 7000 km on the night side across the shadow edge,
        // from the Sun line outward, and check nu against an independent quadrature of the
        // visible disc (the formula is the planar small-angle lens, so is the quadrature).
        // Midpoint quadrature with 4e5 panels is good to ~1e-8 of the disc area; 1e-6 is safe.
        const NU_QUADRATURE_TOL: f64 = 1e-6;
        // At 7000 km the shadow edge lies near theta = asin(R_earth / r) = 1.1445 rad from the
        // anti-Sun direction, and the penumbra spans 2a = 0.0093 rad of theta, 65 km of arc.
        // A straight edge covering a disc moves nu by at most 4/(pi * 65 km) per km, 1e-4 per
        // 5 m step; 5e-4 allows for the curvature of the Earth's limb.
        const MAX_STEP_JUMP: f64 = 5e-4;
        const STEP_KM: f64 = 5e-3;
        let (s, perp) = sun_frame();
        let sun = Vector3::from(SUN_KM);
        let r_km = 7_000.0;
        let mut prev = 0.0;
        let mut saw_penumbra = 0;
        let steps = ((1.17 - 1.12) * r_km / STEP_KM) as usize;
        for i in 0..=steps {
            let theta = 1.12 + i as f64 * STEP_KM / r_km;
            let r = (-s * theta.cos() + perp * theta.sin()) * r_km;
            let nu = conical_shadow_fraction(&r, &sun, R_SUN_KM, R_EARTH_KM);
            assert!((0.0..=1.0).contains(&nu));
            assert!(
                nu >= prev - 1e-15,
                "nu decreased at step {i}: {prev} -> {nu}"
            );
            assert!(nu - prev <= MAX_STEP_JUMP, "jump {} at step {i}", nu - prev);
            if nu > 0.0 && nu < 1.0 {
                saw_penumbra += 1;
                if saw_penumbra % 500 == 1 {
                    let to_sun = sun - r;
                    let a = (R_SUN_KM / to_sun.norm()).asin();
                    let b = (R_EARTH_KM / r.norm()).asin();
                    let c = angle_between_rad(&(-r), &to_sun);
                    let nu_q =
                        1.0 - overlap_by_quadrature(a, b, c) / (std::f64::consts::PI * a * a);
                    assert!(
                        (nu - nu_q).abs() < NU_QUADRATURE_TOL,
                        "nu {nu} vs quadrature {nu_q}"
                    );
                }
            }
            prev = nu;
        }
        assert_eq!(prev, 1.0, "the path must end in full sun");
        // About 65 km of penumbra at 5 m steps: some 13,000 samples.
        assert!(
            saw_penumbra > 10_000,
            "only {saw_penumbra} penumbra samples"
        );
    }

    #[test]
    fn antumbra_fraction() {
        // Far beyond the end of the umbra cone (1.38e6 km) the Earth's disc is inside the
        // Sun's: nu = 1 - (b/a)^2, the visible annulus.
        let (s, _) = sun_frame();
        let sun = Vector3::from(SUN_KM);
        let r = -s * 3.0e6;
        let a = (R_SUN_KM / (sun - r).norm()).asin();
        let b = (R_EARTH_KM / r.norm()).asin();
        assert!(b < a);
        let nu = conical_shadow_fraction(&r, &sun, R_SUN_KM, R_EARTH_KM);
        assert!((nu - (1.0 - (b / a).powi(2))).abs() < 1e-15);
    }

    #[test]
    fn settings_validation_and_schema() {
        for bad in [
            SrpSettings {
                cr: f64::NAN,
                ..SrpSettings::fermi()
            },
            SrpSettings {
                cr: -0.1,
                ..SrpSettings::fermi()
            },
            SrpSettings {
                area_m2: -1.0,
                ..SrpSettings::fermi()
            },
            SrpSettings {
                flux_w_m2: 0.0,
                ..SrpSettings::fermi()
            },
        ] {
            let err = SolarRadiationPressure::new(bad).unwrap_err();
            assert!(matches!(err, ApsisError::InvalidInput { .. }), "{err}");
        }
        let parsed: SrpSettings = toml::from_str("cr = 0.75\narea_m2 = 14.18\n").unwrap();
        assert_eq!(parsed, SrpSettings::fermi());
        assert!(toml::from_str::<SrpSettings>("cr = 0.75\narea_m2 = 14.18\nflux = 1\n").is_err());
        let srp = model(ShadowModel::Conical);
        let sun = Vector3::from(SUN_KM);
        assert!(srp
            .acceleration_at_kms2(&Vector3::zeros(), &sun, 0.0)
            .is_err());
        assert!(srp.acceleration_at_kms2(&sun, &sun, FERMI_MASS_KG).is_err());
    }

    #[test]
    fn force_model_reads_environment_and_mass() {
        let env = Environment {
            epoch: Epoch::from_gregorian_utc_hms(2022, 8, 7, 4, 36, 9),
            inputs_epoch: Epoch::from_gregorian_utc_hms(2022, 8, 7, 4, 36, 9),
            eme2000_to_ecef: Matrix3::identity(),
            earth_omega_eme2000_rad_s: Vector3::zeros(),
            sun_eme2000_km: Vector3::from(SUN_KM),
            moon_eme2000_km: Vector3::zeros(),
        };
        // Appendix A initial position (paper), km; on the sunlit side at this epoch.
        let state = SpacecraftState {
            epoch: env.epoch,
            position_km: Vector3::new(-1368.95, -6097.89, 2910.01),
            velocity_kms: Vector3::zeros(),
            mass_kg: FERMI_MASS_KG,
        };
        let srp = model(ShadowModel::Conical);
        let a = srp.acceleration_kms2(&env, &state).unwrap();
        // Halving the mass doubles the acceleration.
        let light = SpacecraftState {
            mass_kg: FERMI_MASS_KG / 2.0,
            ..state
        };
        let a_light = srp.acceleration_kms2(&env, &light).unwrap();
        assert!((a_light - 2.0 * a).norm() < 1e-15 * a.norm());
        // About 1.1e-11 km/s^2 near 1 AU (Sun distance ~1.0135 AU in August).
        assert!(a.norm() > 1.0e-11 && a.norm() < 1.2e-11, "{:e}", a.norm());
    }
}
