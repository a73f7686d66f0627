//! Piecewise exponential atmosphere (Vallado Table 8-4), for fast studies.
//!
//! In each band `[h0_i, h0_{i+1})` the density is
//!
//! ```text
//! rho(h) = rho0_i exp(-(h - h0_i) / H_i)
//! ```
//!
//! with the base height `h0_i`, base density `rho0_i` and scale height `H_i` of
//! D. A. Vallado, *Fundamentals of Astrodynamics and Applications*, Table 8-4 ("Exponential
//! atmospheric model", values identical to Wertz, *Spacecraft Attitude Determination and
//! Control*, p. 820). The height is the geodetic height on GMAT's Earth ellipsoid. Above
//! 1000 km the last band continues, as in Vallado and in GMAT's `ExponentialAtmosphere`
//! (`src/base/solarsys/ExponentialAtmosphere.cpp`, `FindBand`). The table ignores solar
//! and geomagnetic activity and the diurnal bulge: it is a mean-activity profile.
//!
//! The 350 km base density is 9.518e-12 kg/m^3, the value GMAT uses (its source notes
//! it "was corrected from Vallado's value of 9.158e-12").

use super::{AtmosphereInput, AtmosphereModel};
use crate::{ApsisError, Result};

const MODEL: &str = "Exponential (Vallado Table 8-4)";

/// One row of Vallado Table 8-4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExponentialBand {
    /// Base height, km.
    pub base_height_km: f64,
    /// Density at the base height, kg/m^3.
    pub base_density_kg_m3: f64,
    /// Scale height, km.
    pub scale_height_km: f64,
}

const fn band(
    base_height_km: f64,
    base_density_kg_m3: f64,
    scale_height_km: f64,
) -> ExponentialBand {
    ExponentialBand {
        base_height_km,
        base_density_kg_m3,
        scale_height_km,
    }
}

/// Vallado Table 8-4 (h0 km, rho0 kg/m^3, H km).
pub const VALLADO_TABLE_8_4: [ExponentialBand; 28] = [
    band(0.0, 1.225, 7.249),
    band(25.0, 3.899e-2, 6.349),
    band(30.0, 1.774e-2, 6.682),
    band(40.0, 3.972e-3, 7.554),
    band(50.0, 1.057e-3, 8.382),
    band(60.0, 3.206e-4, 7.714),
    band(70.0, 8.770e-5, 6.549),
    band(80.0, 1.905e-5, 5.799),
    band(90.0, 3.396e-6, 5.382),
    band(100.0, 5.297e-7, 5.877),
    band(110.0, 9.661e-8, 7.263),
    band(120.0, 2.438e-8, 9.473),
    band(130.0, 8.484e-9, 12.636),
    band(140.0, 3.845e-9, 16.149),
    band(150.0, 2.070e-9, 22.523),
    band(180.0, 5.464e-10, 29.740),
    band(200.0, 2.789e-10, 37.105),
    band(250.0, 7.248e-11, 45.546),
    band(300.0, 2.418e-11, 53.628),
    band(350.0, 9.518e-12, 53.298),
    band(400.0, 3.725e-12, 58.515),
    band(450.0, 1.585e-12, 60.828),
    band(500.0, 6.967e-13, 63.822),
    band(600.0, 1.454e-13, 71.835),
    band(700.0, 3.614e-14, 88.667),
    band(800.0, 1.170e-14, 124.64),
    band(900.0, 5.245e-15, 181.05),
    band(1000.0, 3.019e-15, 268.00),
];

/// The piecewise exponential atmosphere of Vallado Table 8-4.
#[derive(Debug, Clone, Copy, Default)]
pub struct ExponentialAtmosphere;

impl ExponentialAtmosphere {
    /// Density at a geodetic height, kg/m^3. Negative or non-finite heights are refused.
    pub fn density_at_height_kg_m3(&self, height_km: f64) -> Result<f64> {
        if !height_km.is_finite() || height_km < 0.0 {
            return Err(ApsisError::Model {
                model: MODEL.into(),
                reason: format!(
                    "geodetic height {height_km} km is below the surface or not finite"
                ),
            });
        }
        // Last band whose base is at or below the height (the table is sorted).
        let index = VALLADO_TABLE_8_4
            .partition_point(|b| b.base_height_km <= height_km)
            .saturating_sub(1);
        let b = &VALLADO_TABLE_8_4[index];
        Ok(b.base_density_kg_m3 * (-(height_km - b.base_height_km) / b.scale_height_km).exp())
    }
}

impl AtmosphereModel for ExponentialAtmosphere {
    fn name(&self) -> &str {
        MODEL
    }

    fn density_kg_m3(&self, input: &AtmosphereInput) -> Result<f64> {
        self.density_at_height_kg_m3(input.geodetic.height_km)
    }

    /// The density falls within each band, so its supremum above `min_height_km` is the
    /// larger of the value there and the base densities of the bands above.
    fn upper_envelope_kg_m3(&self, min_height_km: f64) -> Result<f64> {
        let at = self.density_at_height_kg_m3(min_height_km)?;
        Ok(VALLADO_TABLE_8_4
            .iter()
            .filter(|b| b.base_height_km > min_height_km)
            .fold(at, |m, b| m.max(b.base_density_kg_m3)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base_rows_reproduce_the_table() {
        // At each base height the formula returns the tabulated rho0 (exp(0) = 1).
        for b in VALLADO_TABLE_8_4 {
            let rho = ExponentialAtmosphere
                .density_at_height_kg_m3(b.base_height_km)
                .unwrap();
            assert!((rho - b.base_density_kg_m3).abs() <= 1e-15 * b.base_density_kg_m3);
        }
    }

    #[test]
    fn one_scale_height_divides_by_e() {
        // Closed form inside the 400-450 km band: rho(400 + H) = rho0 / e with H = 58.515 km
        // (400 + 58.5 km lies in the next band, so use a fraction): rho(400 + H/2) = rho0 e^-1/2.
        let rho = ExponentialAtmosphere
            .density_at_height_kg_m3(400.0 + 58.515 / 2.0)
            .unwrap();
        assert!((rho - 3.725e-12 * (-0.5f64).exp()).abs() < 1e-12 * 3.725e-12);
    }

    #[test]
    fn nearly_continuous_and_decreasing() {
        // Each scale height of the table follows from two consecutive base densities,
        // H_i = (h0_{i+1} - h0_i) / ln(rho0_i / rho0_{i+1}), printed to 4-5 digits, so the
        // profile is continuous at the band edges to that rounding (largest, 0.14 %, at
        // 25 km). This also confirms GMAT's corrected 350 km density: Vallado's printed
        // 9.158e-12 would leave a 4 % step there.
        const EDGE_MISMATCH: f64 = 2.0e-3;
        for pair in VALLADO_TABLE_8_4.windows(2) {
            let (lo, hi) = (pair[0], pair[1]);
            let extrapolated = lo.base_density_kg_m3
                * (-(hi.base_height_km - lo.base_height_km) / lo.scale_height_km).exp();
            let mismatch = (extrapolated / hi.base_density_kg_m3 - 1.0).abs();
            assert!(
                mismatch < EDGE_MISMATCH,
                "edge {} km: {mismatch}",
                hi.base_height_km
            );
        }
        let mut previous = f64::INFINITY;
        for h in (0..1500).map(|h| h as f64) {
            let rho = ExponentialAtmosphere.density_at_height_kg_m3(h).unwrap();
            assert!(rho < previous, "not decreasing at {h} km");
            previous = rho;
        }
    }

    #[test]
    fn below_surface_refused() {
        assert!(ExponentialAtmosphere.density_at_height_kg_m3(-1.0).is_err());
        assert!(ExponentialAtmosphere
            .density_at_height_kg_m3(f64::NAN)
            .is_err());
    }
}
