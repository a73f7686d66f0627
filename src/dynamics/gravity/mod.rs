//! Earth gravity: a fully normalized spherical-harmonic field evaluated in the Earth-fixed frame.
//!
//! # The potential
//!
//! ```text
//! U(r) = GM/R * sum_{n=0}^{N} sum_{m=0}^{min(n,M)} ( Cbar_nm Vbar_nm(r) + Sbar_nm Wbar_nm(r) )
//! Vbar_nm + i Wbar_nm = Nbar_nm (R/r)^(n+1) P_nm(sin phi) e^{i m lambda}
//! ```
//!
//! with `Nbar_nm = sqrt((2 - delta_m0)(2n + 1)(n - m)!/(n + m)!)`, the factor that turns the
//! unnormalized Legendre functions `P_nm` into the fully normalized ones. The acceleration
//! `a = grad U` is computed without spherical coordinates, with Cunningham's recursions
//! (Cunningham 1970; Montenbruck & Gill, *Satellite Orbits*, 2000, eqs. 3.29-3.33) written for
//! the normalized `Vbar_nm, Wbar_nm`, so the evaluation has no singularity at the poles and no
//! factorial overflows. With `x~ = x R/r^2`, `y~`, `z~` likewise and `rho = R^2/r^2`:
//!
//! ```text
//! Vbar_00 = R/r, Wbar_00 = 0
//! sectoral: Vbar_mm = s_m (x~ Vbar_{m-1,m-1} - y~ Wbar_{m-1,m-1})
//!           Wbar_mm = s_m (x~ Wbar_{m-1,m-1} + y~ Vbar_{m-1,m-1})
//!           s_1 = sqrt(3), s_m = sqrt((2m + 1)/(2m)) for m >= 2
//! columns:  Vbar_nm = a_nm z~ Vbar_{n-1,m} - b_nm rho Vbar_{n-2,m}   (same for Wbar)
//!           a_nm = sqrt((2n + 1)(2n - 1)/((n - m)(n + m)))
//!           b_nm = sqrt((2n + 1)(n + m - 1)(n - m - 1)/((2n - 3)(n + m)(n - m)))
//! ```
//!
//! The column coefficients are the forward-column recursion of the fully normalized Legendre
//! functions (Holmes & Featherstone 2002, *J. Geodesy* 76, eqs. 11-12), stable to degrees well
//! beyond the 360 supported here; near the poles the sectoral terms decay like `cos^m phi` and
//! simply underflow to zero, which is harmless because they multiply a vanishing `cos^m phi` in
//! the field too.
//!
//! The acceleration of term (n, m) uses the degree n + 1 functions (Montenbruck & Gill eq. 3.33,
//! normalized by the ratio of `Nbar` factors):
//!
//! ```text
//! m = 0: ax = -GM/R^2 Cbar_n0 f+ Vbar_{n+1,1},  ay = -GM/R^2 Cbar_n0 f+ Wbar_{n+1,1}
//! m > 0: ax = GM/R^2 [ 1/2 f+ (-Cbar Vbar_{n+1,m+1} - Sbar Wbar_{n+1,m+1})
//!                    + 1/2 f- ( Cbar Vbar_{n+1,m-1} + Sbar Wbar_{n+1,m-1}) ]
//!        ay = GM/R^2 [ 1/2 f+ (-Cbar Wbar_{n+1,m+1} + Sbar Vbar_{n+1,m+1})
//!                    + 1/2 f- (-Cbar Wbar_{n+1,m-1} + Sbar Vbar_{n+1,m-1}) ]
//! all m: az = GM/R^2 fz (-Cbar Vbar_{n+1,m} - Sbar Wbar_{n+1,m})
//! f+ = Nbar_nm / Nbar_{n+1,m+1}             = sqrt((2 - delta_m0)/2 (2n+1)(n+m+1)(n+m+2)/(2n+3))
//! f- = (n-m+2)(n-m+1) Nbar_nm/Nbar_{n+1,m-1} = sqrt((2/(2 - delta_m1)) (2n+1)(n-m+1)(n-m+2)/(2n+3))
//! fz = (n-m+1) Nbar_nm / Nbar_{n+1,m}       = sqrt((2n+1)(n+m+1)(n-m+1)/(2n+3))
//! ```
//!
//! Every factor that depends only on (n, m) is folded in once, at construction. Collecting the
//! three formulas by the function they multiply, each `(Vbar, Wbar)_{n+1,j}` enters the sums
//! with six fixed weights, `ax += gx_v Vbar + gx_w Wbar` and likewise for y and z:
//!
//! ```text
//! gx_v = Km_{n,j+1} - Kp_{n,j-1}     gx_w = Lm_{n,j+1} - Lp_{n,j-1}
//! gy_v = Lm_{n,j+1} + Lp_{n,j-1}     gy_w = -Km_{n,j+1} - Kp_{n,j-1}
//! gz_v = -Cbar_nj fz_nj              gz_w = -Sbar_nj fz_nj
//! Kp = Cbar f+ (m = 0) or Cbar f+/2, Lp = Sbar f+/2, Km = Cbar f-/2, Lm = Sbar f-/2
//! ```
//!
//! (terms outside `0 <= m <= min(n, M)` are zero). An evaluation is then, degree by degree, one
//! vectorisable pass over the orders that computes `(Vbar, Wbar)_{n+1,m}` by the column
//! recursion and at once adds its six weighted products to per-order accumulators, with no
//! allocation: two rows and the accumulators live on the stack. The eight coefficients of a
//! pass (`a`, `b` and the six weights) are stored in blocks of four orders (four `a`, four
//! `b`, four of each weight), so that an evaluation streams one contiguous table through one
//! pointer and the loop works a block, one AVX2 register wide, at a time: against eight
//! separate coefficient streams this took the 70x70 evaluation from 4.2 to 3.5-4.1 us
//! (`cargo bench --features bench --bench gravity`; the same operations, the same bits).
//! The new row overwrites row n - 1 in place (each order of the recursion reads only its
//! own order of row n - 1). On x86-64 processors with
//! AVX2 and FMA the same pass is compiled a second time for them and chosen at construction
//! (4 doubles per instruction and fused multiply-adds instead of 2 and separate ones; the
//! sums then round differently, by about 1e-16 of the acceleration).
//!
//! # Frames
//!
//! The coefficients are Earth-fixed. [`ForceModel::acceleration_kms2`] rotates the EME2000
//! position with `Environment::eme2000_to_ecef`, evaluates the gradient there and rotates the
//! acceleration back with the transpose. No rotating-frame terms are needed: the gradient of a
//! potential is a vector, and it is the inertial acceleration once expressed in EME2000.

mod reader;

pub use reader::{GravityCoefficients, MAX_DEGREE};

use std::path::Path;

use nalgebra::Vector3;

use crate::dynamics::{Environment, ForceModel};
use crate::{ApsisError, Result, SpacecraftState};

/// Whether the field includes its central term `-GM r / r^3` (degree 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum CentralTerm {
    /// Degree 0 is part of the field: the model is the whole Earth gravity.
    #[default]
    Included,
    /// Degree 0 is left out, so that a separate point-mass model can carry it.
    Excluded,
}

/// Length of one row of `Vbar, Wbar`: orders 0 to `MAX_DEGREE + 1`.
const ROW_LEN: usize = MAX_DEGREE + 2;
/// Row length for fields of order up to 70 (EGM96 70x70, the paper's model): a smaller stack
/// frame to clear per evaluation than [`ROW_LEN`].
const ROW_LEN_SMALL: usize = 72;
/// Coefficients per order in one degree's pass: `a`, `b`, `gx_v`, `gx_w`, `gy_v`, `gy_w`,
/// `gz_v`, `gz_w`.
const PASS_WIDTH: usize = 8;
/// Orders per block of the pass table (one AVX2 register of doubles).
const LANES: usize = 4;
/// Doubles per block: the `PASS_WIDTH` coefficients of `LANES` orders.
const BLOCK: usize = PASS_WIDTH * LANES;

/// Positions closer to the centre than this fraction of the reference radius are refused: the
/// series diverges inside the Earth and such a state means the trajectory has already failed.
const MIN_RADIUS_FRACTION: f64 = 0.5;

/// Triangular tables stored degree by degree ("row-major"): row n holds orders
/// `0..=min(n, max_m)`, so that one degree is a contiguous run over m.
#[derive(Debug, Clone)]
struct RowLayout {
    start: Vec<usize>,
}

impl RowLayout {
    /// Rows 0..=max_n, orders up to `max_m` (clipped to n).
    fn new(max_n: usize, max_m: usize) -> Self {
        let mut start = Vec::with_capacity(max_n + 2);
        let mut k = 0;
        for n in 0..=max_n {
            start.push(k);
            k += n.min(max_m) + 1;
        }
        start.push(k);
        Self { start }
    }
    fn len(&self) -> usize {
        *self.start.last().unwrap_or(&0)
    }
    /// Index range of row n.
    fn row(&self, n: usize) -> std::ops::Range<usize> {
        self.start[n]..self.start[n + 1]
    }
}

/// A fully normalized spherical-harmonic gravity field of degree N and order M (N, M <= 360),
/// ready to evaluate. `Send + Sync`; evaluation does not allocate.
///
/// The work runs degree by degree: row n + 1 of `Vbar, Wbar` is computed from rows n and n - 1
/// (independent over m, so the loop vectorises and no long dependency chain forms), and in the
/// same loop the degree-n terms are added into per-order accumulators. Only two rows are alive
/// at a time, on the stack: row n + 1 overwrites row n - 1.
#[derive(Debug, Clone)]
pub struct SphericalHarmonicGravity {
    name: String,
    mu_km3_s2: f64,
    radius_km: f64,
    degree: usize,
    order: usize,
    central: CentralTerm,
    /// Sectoral factors `s_m`, m = 0..=order + 1 (`s_0` unused).
    sectoral: Vec<f64>,
    /// The passes, degree n = 0..=degree: `pass[pass_start[n]..]` holds, for the L =
    /// `pass_len[n]` orders 0..L of row n + 1, blocks of [`LANES`] orders, each block
    /// `a_{n+1,m}` of its orders, then `b_{n+1,m}`, then the six weights of degree n's
    /// terms in the order `[gx_v, gx_w, gy_v, gy_w, gz_v, gz_w]` (zero past L). `a` is zero
    /// on the diagonal (the sectoral step fills it), `b` zero where `n + 1 < m + 2`. The
    /// hot loop then reads one stream of coefficients instead of eight, which leaves the
    /// processor's registers to the rows and accumulators.
    pass: Vec<f64>,
    pass_start: Vec<usize>,
    pass_len: Vec<usize>,
    /// Whether the AVX2 + FMA compilation of the pass runs (detected at construction).
    use_fma: bool,
    /// Layout of the terms: rows 0..=degree, orders 0..=order.
    term_layout: RowLayout,
    /// Plain `Cbar`, `Sbar` for the potential.
    c: Vec<f64>,
    s: Vec<f64>,
}

/// The column-recursion coefficients `a_nm`, `b_nm` of rows n = 1..=degree + 1 (zero on
/// the diagonal, whose sectoral step is separate, and `b` zero where `n < m + 2`).
fn recursion_coefficients(degree: usize, step_layout: &RowLayout) -> (Vec<f64>, Vec<f64>) {
    let mut step_a = vec![0.0; step_layout.len()];
    let mut step_b = vec![0.0; step_layout.len()];
    for n in 1..=degree + 1 {
        let row = step_layout.row(n);
        for m in 0..row.len() {
            if m == n {
                continue; // Sectoral, its own recursion.
            }
            let (nf, mf) = (n as f64, m as f64);
            step_a[row.start + m] =
                ((2.0 * nf + 1.0) * (2.0 * nf - 1.0) / ((nf - mf) * (nf + mf))).sqrt();
            if n >= m + 2 {
                step_b[row.start + m] = ((2.0 * nf + 1.0) * (nf + mf - 1.0) * (nf - mf - 1.0)
                    / ((2.0 * nf - 3.0) * (nf + mf) * (nf - mf)))
                    .sqrt();
            }
        }
    }
    (step_a, step_b)
}

/// The plain `Cbar`, `Sbar` in `term_layout`, and the six weights of each degree-n term
/// stored on row n + 1 of `step_layout` (the row the pass computes beside them).
fn term_tables(
    coefficients: &GravityCoefficients,
    term_layout: &RowLayout,
    step_layout: &RowLayout,
) -> (Vec<f64>, Vec<f64>, Vec<[f64; 6]>) {
    let degree = coefficients.degree();
    let mut c = vec![0.0; term_layout.len()];
    let mut s = vec![0.0; term_layout.len()];
    let mut interleaved = vec![[0.0; 6]; step_layout.len()];
    for n in 0..=degree {
        let terms = term_layout.row(n);
        let out = &mut interleaved[step_layout.row(n + 1)];
        for m in 0..terms.len() {
            let (c_nm, s_nm) = (coefficients.c(n, m), coefficients.s(n, m));
            c[terms.start + m] = c_nm;
            s[terms.start + m] = s_nm;
            add_term_weights(out, n, m, c_nm, s_nm);
        }
    }
    (c, s, interleaved)
}

/// The passes of [`SphericalHarmonicGravity`] (its `pass` field's layout): for each
/// degree, blocks of [`LANES`] orders of `a`, `b` and the six weights; with each pass's
/// start and length.
fn pack_passes(
    degree: usize,
    step_layout: &RowLayout,
    step_a: &[f64],
    step_b: &[f64],
    interleaved: &[[f64; 6]],
) -> (Vec<f64>, Vec<usize>, Vec<usize>) {
    let mut pass = Vec::with_capacity(PASS_WIDTH * step_layout.len());
    let mut pass_start = Vec::with_capacity(degree + 1);
    let mut pass_len = Vec::with_capacity(degree + 1);
    for n in 0..=degree {
        let row = step_layout.row(n + 1);
        pass_start.push(pass.len());
        pass_len.push(row.len());
        // Blocks of LANES orders: the LANES values of `a`, then of `b`, then of each
        // weight; orders past the row's end are zero.
        let value = |k: usize, m: usize| match (k, m < row.len()) {
            (_, false) => 0.0,
            (0, true) => step_a[row.start + m],
            (1, true) => step_b[row.start + m],
            (k, true) => interleaved[row.start + m][k - 2],
        };
        for block in 0..row.len().div_ceil(LANES) {
            for k in 0..PASS_WIDTH {
                pass.extend((0..LANES).map(|i| value(k, block * LANES + i)));
            }
        }
    }
    (pass, pass_start, pass_len)
}

impl SphericalHarmonicGravity {
    /// Prepare a field from its coefficients (all of their degree and order).
    pub fn new(coefficients: &GravityCoefficients, central: CentralTerm) -> Self {
        let degree = coefficients.degree();
        let order = coefficients.order();
        debug_assert!(degree <= MAX_DEGREE && order <= degree);
        let name = format!("{} {}x{}", coefficients.model_name(), degree, order);

        let sectoral = (0..=order + 1)
            .map(|m| match m {
                0 => 0.0,
                1 => 3f64.sqrt(),
                _ => ((2 * m + 1) as f64 / (2 * m) as f64).sqrt(),
            })
            .collect();

        let step_layout = RowLayout::new(degree + 1, order + 1);
        let (step_a, step_b) = recursion_coefficients(degree, &step_layout);
        let term_layout = RowLayout::new(degree, order);
        let (c, s, interleaved) = term_tables(coefficients, &term_layout, &step_layout);
        let (pass, pass_start, pass_len) =
            pack_passes(degree, &step_layout, &step_a, &step_b, &interleaved);
        Self {
            name,
            mu_km3_s2: coefficients.mu_km3_s2(),
            radius_km: coefficients.radius_km(),
            degree,
            order,
            central,
            sectoral,
            pass,
            pass_start,
            pass_len,
            use_fma: fma_available(),
            term_layout,
            c,
            s,
        }
    }

    /// Read a `.gfc` or `.cof` file and prepare its field to `degree` and `order`.
    pub fn from_file(
        path: impl AsRef<Path>,
        degree: usize,
        order: usize,
        central: CentralTerm,
    ) -> Result<Self> {
        let coefficients = GravityCoefficients::read(path, degree, order)?;
        Ok(Self::new(&coefficients, central))
    }

    /// Gravitational parameter of the field, km^3/s^2.
    pub fn mu_km3_s2(&self) -> f64 {
        self.mu_km3_s2
    }
    /// Reference radius, km.
    pub fn radius_km(&self) -> f64 {
        self.radius_km
    }
    /// Degree N.
    pub fn degree(&self) -> usize {
        self.degree
    }
    /// Order M.
    pub fn order(&self) -> usize {
        self.order
    }
    /// Whether degree 0 is included.
    pub fn central_term(&self) -> CentralTerm {
        self.central
    }

    /// Gravity potential `U` (positive, `GM/r` for a point mass) at an Earth-fixed position,
    /// km^2/s^2. The acceleration is its gradient.
    pub fn potential_km2s2(&self, r_ecef_km: &Vector3<f64>) -> Result<f64> {
        let p = self.scaled_position(r_ecef_km)?;
        let mut rows = Rows::<ROW_LEN>::new(p.r_ratio);
        let mut unused = [[0.0; ROW_LEN]; 3];
        let mut sum = 0.0;
        for n in 0..=self.degree {
            if n > 0 {
                rows.advance::<false, false>(self, n - 1, &p, &mut unused);
            }
            if n == 0 && self.central == CentralTerm::Excluded {
                continue;
            }
            let t = self.term_layout.row(n);
            let (c, s) = (&self.c[t.clone()], &self.s[t.clone()]);
            let (v, w) = (&rows.v[rows.cur][..t.len()], &rows.w[rows.cur][..t.len()]);
            for m in 0..t.len() {
                sum += c[m] * v[m] + s[m] * w[m];
            }
        }
        Ok(self.mu_km3_s2 / self.radius_km * sum)
    }

    /// Acceleration `grad U` at an Earth-fixed position, in the same Earth-fixed frame, km/s^2.
    pub fn acceleration_ecef_kms2(&self, r_ecef_km: &Vector3<f64>) -> Result<Vector3<f64>> {
        let p = self.scaled_position(r_ecef_km)?;
        let scale = self.mu_km3_s2 / (self.radius_km * self.radius_km);
        #[cfg(target_arch = "x86_64")]
        if self.use_fma {
            // SAFETY: `use_fma` is true only when the running processor has AVX2 and FMA.
            return Ok(unsafe { self.gradient_sum_fma(&p) } * scale);
        }
        Ok(self.gradient_sum::<false>(&p) * scale)
    }

    /// [`Self::gradient_sum`] compiled for AVX2 and FMA.
    ///
    /// # Safety
    /// The processor must support AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn gradient_sum_fma(&self, p: &Scaled) -> Vector3<f64> {
        self.gradient_sum::<true>(p)
    }

    /// The three sums of the gradient (before the factor `GM/R^2`); `FMA` selects fused
    /// multiply-adds, which only an FMA compilation may use (elsewhere they are a slow
    /// library call).
    #[inline(always)]
    fn gradient_sum<const FMA: bool>(&self, p: &Scaled) -> Vector3<f64> {
        if self.order + 2 <= ROW_LEN_SMALL {
            self.gradient_sum_rows::<FMA, ROW_LEN_SMALL>(p)
        } else {
            self.gradient_sum_rows::<FMA, ROW_LEN>(p)
        }
    }

    #[inline(always)]
    fn gradient_sum_rows<const FMA: bool, const W: usize>(&self, p: &Scaled) -> Vector3<f64> {
        let mut rows = Rows::<W>::new(p.r_ratio);
        // One accumulator per order: no loop-carried dependency inside a degree.
        let mut acc = [[0.0; W]; 3];
        for n in 0..=self.degree {
            if n == 0 && self.central == CentralTerm::Excluded {
                rows.advance::<FMA, false>(self, n, p, &mut acc);
            } else {
                rows.advance::<FMA, true>(self, n, p, &mut acc);
            }
        }
        let width = self.order + 2;
        let sum = |a: &[f64]| a[..width].iter().sum::<f64>();
        Vector3::new(sum(&acc[0]), sum(&acc[1]), sum(&acc[2]))
    }

    /// Position checks, then `(x~, y~, z~, rho, R/r)`.
    fn scaled_position(&self, r_ecef_km: &Vector3<f64>) -> Result<Scaled> {
        let r2 = r_ecef_km.norm_squared();
        let r = r2.sqrt();
        if !r.is_finite() || r < MIN_RADIUS_FRACTION * self.radius_km {
            return Err(ApsisError::Model {
                model: self.name.clone(),
                reason: format!(
                    "position {:?} km (|r| = {r} km) is not finite or is below {} of the \
                     reference radius {} km",
                    r_ecef_km.as_slice(),
                    MIN_RADIUS_FRACTION,
                    self.radius_km
                ),
            });
        }
        let k = self.radius_km / r2;
        Ok(Scaled {
            x: r_ecef_km.x * k,
            y: r_ecef_km.y * k,
            z: r_ecef_km.z * k,
            rho: self.radius_km * k,
            r_ratio: self.radius_km / r,
        })
    }
}

/// Add the weights of term (n, m) to the functions of degree n + 1 it multiplies: orders
/// m + 1 (`f+`), m - 1 (`f-`) and m (`fz`); `out` is row n + 1 of the weights.
fn add_term_weights(out: &mut [[f64; 6]], n: usize, m: usize, c: f64, s: f64) {
    let (nf, mf) = (n as f64, m as f64);
    let ratio = (2.0 * nf + 1.0) / (2.0 * nf + 3.0);
    let f_z = (ratio * (nf + mf + 1.0) * (nf - mf + 1.0)).sqrt();
    out[m][4] -= c * f_z;
    out[m][5] -= s * f_z;
    // Partner (n + 1, m + 1): Kp, Lp.
    let (kp, lp) = if m == 0 {
        ((0.5 * ratio * (nf + 1.0) * (nf + 2.0)).sqrt() * c, 0.0)
    } else {
        let f_plus = (ratio * (nf + mf + 1.0) * (nf + mf + 2.0)).sqrt();
        (0.5 * c * f_plus, 0.5 * s * f_plus)
    };
    let hi = &mut out[m + 1];
    hi[0] -= kp;
    hi[1] -= lp;
    hi[2] += lp;
    hi[3] -= kp;
    // Partner (n + 1, m - 1): Km, Lm.
    if m > 0 {
        let delta = if m == 1 { 2.0 } else { 1.0 };
        let f_minus = (delta * ratio * (nf - mf + 1.0) * (nf - mf + 2.0)).sqrt();
        let (km, lm) = (0.5 * c * f_minus, 0.5 * s * f_minus);
        let lo = &mut out[m - 1];
        lo[0] += km;
        lo[1] += lm;
        lo[2] += lm;
        lo[3] -= km;
    }
}

/// Position scaled for the recursions.
#[derive(Debug, Clone, Copy)]
struct Scaled {
    x: f64,
    y: f64,
    z: f64,
    rho: f64,
    r_ratio: f64,
}

/// `a b + c`, fused when `FMA` (only in a compilation for a processor with FMA).
#[inline(always)]
fn madd<const FMA: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// One order of the column recursion: `a z V_{n,m} - b rho V_{n-1,m}` (`a_z = a z`,
/// `b_rho = b rho`), for `Vbar` and `Wbar` alike.
#[inline(always)]
fn column_step<const FMA: bool>(a_z: f64, b_rho: f64, current: f64, previous: f64) -> f64 {
    madd::<FMA>(a_z, current, -(b_rho * previous))
}

/// One component's accumulator plus the two weighted products of an order's `(Vbar, Wbar)`.
#[inline(always)]
fn add_term<const FMA: bool>(g_v: f64, g_w: f64, v: f64, w: f64, acc: f64) -> f64 {
    madd::<FMA>(g_v, v, madd::<FMA>(g_w, w, acc))
}

/// Whether this processor runs the AVX2 + FMA compilation of the pass.
fn fma_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Two consecutive rows (degrees n - 1 and n) of `Vbar` and `Wbar`, `W` orders wide (at
/// least `order + 2`). Every entry read has been written first; the zero fill only keeps the
/// code safe.
struct Rows<const W: usize> {
    v: [[f64; W]; 2],
    w: [[f64; W]; 2],
    /// Slot of the highest degree computed so far; the other slot holds the degree below.
    cur: usize,
}

impl<const W: usize> Rows<W> {
    /// Row 0: `Vbar_00 = R/r`, `Wbar_00 = 0`.
    fn new(r_ratio: f64) -> Self {
        let mut rows = Self {
            v: [[0.0; W]; 2],
            w: [[0.0; W]; 2],
            cur: 0,
        };
        rows.v[0][0] = r_ratio;
        rows
    }

    /// Compute row n + 1 from rows n (the newest) and n - 1, in the slot of row n - 1, and
    /// when `ACC` add degree n's terms (the new row times the pass weights) to `acc`.
    #[inline(always)]
    fn advance<const FMA: bool, const ACC: bool>(
        &mut self,
        field: &SphericalHarmonicGravity,
        n: usize,
        p: &Scaled,
        acc: &mut [[f64; W]; 3],
    ) {
        let len = field.pass_len[n];
        let top = len - 1; // highest order in row n + 1
        let start = field.pass_start[n];
        let pass = &field.pass[start..start + len.div_ceil(LANES) * BLOCK];
        // Coefficient k of order m.
        let coef = |k: usize, m: usize| pass[(m / LANES) * BLOCK + k * LANES + m % LANES];
        let [v0, v1] = &mut self.v;
        let [w0, w1] = &mut self.w;
        // `vn`, `wn` hold row n - 1 and receive row n + 1.
        let (vc, vn, wc, wn) = if self.cur == 0 {
            (&*v0, v1, &*w0, w1)
        } else {
            (&*v1, v0, &*w1, w0)
        };
        let [ax, ay, az] = acc;
        // Orders m <= n - 1: the full column recursion, independent over m; whole blocks
        // first (fixed-size arrays: no bounds checks, so the block vectorises), then the
        // orders left over.
        let general = if n == 0 { 0 } else { n.min(len) };
        let blocks = general / LANES;
        for block in 0..blocks {
            let t: &[f64; BLOCK] = pass[block * BLOCK..][..BLOCK].try_into().unwrap();
            let tk = |k: usize| -> &[f64; LANES] { t[k * LANES..][..LANES].try_into().unwrap() };
            let r = block * LANES..block * LANES + LANES;
            let vc: &[f64; LANES] = vc[r.clone()].try_into().unwrap();
            let wc: &[f64; LANES] = wc[r.clone()].try_into().unwrap();
            let vn: &mut [f64; LANES] = (&mut vn[r.clone()]).try_into().unwrap();
            let wn: &mut [f64; LANES] = (&mut wn[r.clone()]).try_into().unwrap();
            let (a, b) = (tk(0), tk(1));
            let mut v = [0.0; LANES];
            let mut w = [0.0; LANES];
            for i in 0..LANES {
                let (a_z, b_rho) = (a[i] * p.z, b[i] * p.rho);
                v[i] = column_step::<FMA>(a_z, b_rho, vc[i], vn[i]);
                w[i] = column_step::<FMA>(a_z, b_rho, wc[i], wn[i]);
            }
            *vn = v;
            *wn = w;
            if ACC {
                let ax: &mut [f64; LANES] = (&mut ax[r.clone()]).try_into().unwrap();
                let ay: &mut [f64; LANES] = (&mut ay[r.clone()]).try_into().unwrap();
                let az: &mut [f64; LANES] = (&mut az[r]).try_into().unwrap();
                let (g0, g1, g2, g3, g4, g5) = (tk(2), tk(3), tk(4), tk(5), tk(6), tk(7));
                for i in 0..LANES {
                    ax[i] = add_term::<FMA>(g0[i], g1[i], v[i], w[i], ax[i]);
                    ay[i] = add_term::<FMA>(g2[i], g3[i], v[i], w[i], ay[i]);
                    az[i] = add_term::<FMA>(g4[i], g5[i], v[i], w[i], az[i]);
                }
            }
        }
        for m in blocks * LANES..general {
            let (a_z, b_rho) = (coef(0, m) * p.z, coef(1, m) * p.rho);
            vn[m] = column_step::<FMA>(a_z, b_rho, vc[m], vn[m]);
            wn[m] = column_step::<FMA>(a_z, b_rho, wc[m], wn[m]);
        }
        // m = n: first step below the diagonal, b_{n+1,n} = 0.
        if n <= top {
            vn[n] = coef(0, n) * p.z * vc[n];
            wn[n] = coef(0, n) * p.z * wc[n];
        }
        // m = n + 1: the sectoral step from (n, n).
        if n < top {
            let s = field.sectoral[n + 1];
            vn[n + 1] = s * (p.x * vc[n] - p.y * wc[n]);
            wn[n + 1] = s * (p.x * wc[n] + p.y * vc[n]);
        }
        if ACC {
            // The orders the blocks did not reach: the leftover general orders and the one
            // or two just filled.
            for j in blocks * LANES..len {
                let (v, w) = (vn[j], wn[j]);
                ax[j] = add_term::<FMA>(coef(2, j), coef(3, j), v, w, ax[j]);
                ay[j] = add_term::<FMA>(coef(4, j), coef(5, j), v, w, ay[j]);
                az[j] = add_term::<FMA>(coef(6, j), coef(7, j), v, w, az[j]);
            }
        }
        self.cur = 1 - self.cur;
    }
}

impl ForceModel for SphericalHarmonicGravity {
    fn name(&self) -> &str {
        &self.name
    }

    /// Rotate to Earth-fixed, take the gradient there, rotate back to EME2000.
    fn acceleration_kms2(
        &self,
        env: &Environment,
        state: &SpacecraftState,
    ) -> Result<Vector3<f64>> {
        let r_ecef_km = env.eme2000_to_ecef * state.position_km;
        let a_ecef = self.acceleration_ecef_kms2(&r_ecef_km)?;
        Ok(env.eme2000_to_ecef.transpose() * a_ecef)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_layout_is_triangular_then_clipped() {
        let layout = RowLayout::new(5, 2);
        let lens: Vec<usize> = (0..=5).map(|n| layout.row(n).len()).collect();
        assert_eq!(lens, [1, 2, 3, 3, 3, 3]);
        assert_eq!(layout.len(), 15);
    }

    /// The portable compilation of the pass (the one a processor without AVX2 and FMA runs)
    /// gives the acceleration of the AVX2 + FMA one, which `tests/gravity.rs` checks against
    /// Orekit, satkit, closed forms and the potential, to rounding: the two differ only in
    /// fused against separate multiply-adds, about 1e-16 of each term.
    #[test]
    fn portable_pass_matches_the_fma_pass() {
        const REL_TOL: f64 = 1e-13;
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/gravity/EGM96_70.gfc");
        for (degree, central) in [(70, CentralTerm::Included), (20, CentralTerm::Excluded)] {
            let fast = SphericalHarmonicGravity::from_file(path, degree, degree, central).unwrap();
            let mut portable = fast.clone();
            portable.use_fma = false;
            for r in [
                Vector3::new(-1368.95, -6097.89, 2910.01),
                Vector3::new(0.1, 0.2, 7000.0),
                Vector3::new(6900.0, -10.0, -1200.0),
            ] {
                let a = fast.acceleration_ecef_kms2(&r).unwrap();
                let b = portable.acceleration_ecef_kms2(&r).unwrap();
                assert!(
                    (a - b).norm() <= REL_TOL * a.norm(),
                    "degree {degree}: {a:?} against {b:?}"
                );
            }
        }
    }

    #[test]
    fn is_send_and_sync() {
        fn check<T: Send + Sync>() {}
        check::<SphericalHarmonicGravity>();
    }
}
