//! Readers for fully normalized spherical-harmonic coefficient files.
//!
//! Two formats are read:
//!
//! - **ICGEM `.gfc`** (Barthelmes & Förste, *The ICGEM-format*, GFZ Potsdam, 2011): free-form
//!   header lines `keyword value` up to a line starting with `end_of_head`, then one
//!   `gfc L M C S [sigma_C sigma_S]` line per coefficient pair. The header gives
//!   `earth_gravity_constant` (m^3/s^2), `radius` (m), `max_degree` and optionally `norm`
//!   (`fully_normalized`, the default, or `unnormalized`). Degrees 0 and 1 may be omitted;
//!   they then take their geocentric values C00 = 1, C10 = C11 = S11 = 0.
//! - **GMAT `.cof`** (as read by GMAT's `HarmonicGravityCof::Load`): lines starting with `C`
//!   are comments; `POTFIELD` carries the degree (columns 9-11), the order (12-14), then
//!   whitespace-separated body flag, GM (m^3/s^2), reference radius (m) and normalisation flag
//!   (1 = normalized); each `RECOEF` line carries n (columns 9-11), m (12-14), C (18-38) and S
//!   (39-59, blank for m = 0); `END` (or `99999`) ends the data, as does the end of the file.
//!
//! Both readers validate the whole file: every coefficient row from degree 2 to the file's
//! maximum degree (and order) must be present exactly once, and every number must be finite.
//! A truncated or malformed file is an [`ApsisError::Parse`] naming the file and the line.
//! Units are converted here, once: GM to km^3/s^2 and the radius to km.

use std::path::{Path, PathBuf};

use crate::{ApsisError, Result};

/// Highest degree the library supports (EGM96's full degree).
pub const MAX_DEGREE: usize = 360;

/// Fully normalized Stokes coefficients of a gravity field, truncated to a degree and order.
///
/// `C(n, m)` and `S(n, m)` are the 4-pi fully normalized coefficients of
/// `U = GM/r * sum_n (R/r)^n sum_m Pbar_nm(sin phi) (C_nm cos m lambda + S_nm sin m lambda)`.
#[derive(Debug, Clone, PartialEq)]
pub struct GravityCoefficients {
    model_name: String,
    mu_km3_s2: f64,
    radius_km: f64,
    degree: usize,
    order: usize,
    tide_system: Option<String>,
    /// Triangular storage, index `n (n + 1) / 2 + m`; zero above `order`.
    c: Vec<f64>,
    s: Vec<f64>,
}

/// Index of (n, m) in triangular storage.
#[inline]
fn tri(n: usize, m: usize) -> usize {
    n * (n + 1) / 2 + m
}

impl GravityCoefficients {
    /// A point-mass field (C00 = 1, every other coefficient zero) of the given degree and
    /// order, to be filled with [`GravityCoefficients::set`].
    pub fn new(
        model_name: impl Into<String>,
        mu_km3_s2: f64,
        radius_km: f64,
        degree: usize,
        order: usize,
    ) -> Result<Self> {
        let model_name = model_name.into();
        check_positive(&model_name, "mu_km3_s2", mu_km3_s2)?;
        check_positive(&model_name, "radius_km", radius_km)?;
        check_request(&model_name, degree, order)?;
        let len = tri(degree, degree) + 1;
        let mut c = vec![0.0; len];
        c[0] = 1.0;
        Ok(Self {
            model_name,
            mu_km3_s2,
            radius_km,
            degree,
            order,
            tide_system: None,
            c,
            s: vec![0.0; len],
        })
    }

    /// Set the fully normalized pair (C_nm, S_nm). `S_n0` must be zero.
    pub fn set(&mut self, n: usize, m: usize, c_nm: f64, s_nm: f64) -> Result<()> {
        if n > self.degree || m > n.min(self.order) {
            return Err(ApsisError::invalid(
                &self.model_name,
                "(n, m)",
                format!("({n}, {m})"),
                format!(
                    "outside the field's degree {} and order {}",
                    self.degree, self.order
                ),
            ));
        }
        if !c_nm.is_finite() || !s_nm.is_finite() || (m == 0 && s_nm != 0.0) {
            return Err(ApsisError::invalid(
                &self.model_name,
                format!("C/S({n},{m})"),
                format!("{c_nm}, {s_nm}"),
                "coefficients must be finite and S_n0 zero",
            ));
        }
        self.c[tri(n, m)] = c_nm;
        self.s[tri(n, m)] = s_nm;
        Ok(())
    }

    /// Read a coefficient file, choosing the format by extension (`.gfc` or `.cof`).
    pub fn read(path: impl AsRef<Path>, degree: usize, order: usize) -> Result<Self> {
        let path = path.as_ref();
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("gfc") => Self::read_gfc(path, degree, order),
            Some(e) if e.eq_ignore_ascii_case("cof") => Self::read_cof(path, degree, order),
            _ => Err(ApsisError::invalid(
                "gravity file",
                "path",
                path.display(),
                "unknown format: expected a .gfc (ICGEM) or .cof (GMAT) extension",
            )),
        }
    }

    /// Read an ICGEM `.gfc` file and keep the coefficients up to `degree` and `order`.
    pub fn read_gfc(path: impl AsRef<Path>, degree: usize, order: usize) -> Result<Self> {
        let path = path.as_ref();
        let text = crate::files::paths::read_text(path).map_err(|e| ApsisError::io(path, e))?;
        parse_gfc(path, &text, degree, order)
    }

    /// Read a GMAT `.cof` file and keep the coefficients up to `degree` and `order`.
    pub fn read_cof(path: impl AsRef<Path>, degree: usize, order: usize) -> Result<Self> {
        let path = path.as_ref();
        let text = crate::files::paths::read_text(path).map_err(|e| ApsisError::io(path, e))?;
        parse_cof(path, &text, degree, order)
    }

    /// Model name (from the file's `modelname`, or the file name).
    pub fn model_name(&self) -> &str {
        &self.model_name
    }
    /// Gravitational parameter GM, km^3/s^2.
    pub fn mu_km3_s2(&self) -> f64 {
        self.mu_km3_s2
    }
    /// Reference radius R of the expansion, km.
    pub fn radius_km(&self) -> f64 {
        self.radius_km
    }
    /// Degree kept.
    pub fn degree(&self) -> usize {
        self.degree
    }
    /// Order kept.
    pub fn order(&self) -> usize {
        self.order
    }
    /// Tide system named in the file header, if any.
    pub fn tide_system(&self) -> Option<&str> {
        self.tide_system.as_deref()
    }
    /// Fully normalized C_nm (zero outside the kept degree and order).
    pub fn c(&self, n: usize, m: usize) -> f64 {
        self.get(&self.c, n, m)
    }
    /// Fully normalized S_nm (zero outside the kept degree and order).
    pub fn s(&self, n: usize, m: usize) -> f64 {
        self.get(&self.s, n, m)
    }

    fn get(&self, table: &[f64], n: usize, m: usize) -> f64 {
        if n <= self.degree && m <= n.min(self.order) {
            table[tri(n, m)]
        } else {
            0.0
        }
    }
}

fn check_positive(context: &str, field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ApsisError::invalid(
            context,
            field,
            value,
            "must be finite and positive",
        ))
    }
}

/// The request itself, independently of any file.
fn check_request(context: &str, degree: usize, order: usize) -> Result<()> {
    if degree > MAX_DEGREE {
        return Err(ApsisError::invalid(
            context,
            "degree",
            degree,
            format!("apsis evaluates gravity fields up to degree {MAX_DEGREE}"),
        ));
    }
    if order > degree {
        return Err(ApsisError::invalid(
            context,
            "order",
            order,
            format!("the order cannot exceed the degree {degree}"),
        ));
    }
    Ok(())
}

/// Parse a finite real number, accepting the Fortran `D` exponent.
fn parse_real(token: &str) -> Option<f64> {
    let value: f64 = if token.contains(['D', 'd']) {
        token.replace(['D', 'd'], "E").parse().ok()?
    } else {
        token.parse().ok()?
    };
    value.is_finite().then_some(value)
}

/// Collects coefficient rows and checks that none is missing or repeated.
struct RowTable {
    path: PathBuf,
    file_degree: usize,
    file_order: usize,
    /// Line of each row seen (0 = not seen), triangular up to `file_degree`.
    seen_line: Vec<usize>,
    coefficients: GravityCoefficients,
}

impl RowTable {
    fn new(
        path: &Path,
        file_degree: usize,
        file_order: usize,
        coefficients: GravityCoefficients,
    ) -> Self {
        Self {
            path: path.to_path_buf(),
            file_degree,
            file_order,
            seen_line: vec![0; tri(file_degree, file_degree) + 1],
            coefficients,
        }
    }

    fn insert(&mut self, line: usize, n: usize, m: usize, c: f64, s: f64) -> Result<()> {
        let err = |msg: String| Err(ApsisError::parse(&self.path, line, msg));
        if m > n {
            return err(format!("order M = {m} exceeds degree L = {n}"));
        }
        if n > self.file_degree || m > self.file_order {
            return err(format!(
                "coefficient ({n}, {m}) beyond the header's degree {} and order {}",
                self.file_degree, self.file_order
            ));
        }
        let k = tri(n, m);
        if self.seen_line[k] != 0 {
            return err(format!(
                "coefficient ({n}, {m}) repeated (first on line {})",
                self.seen_line[k]
            ));
        }
        self.seen_line[k] = line;
        let kept = &mut self.coefficients;
        if n <= kept.degree && m <= kept.order {
            kept.c[tri(n, m)] = c;
            // S_n0 multiplies sin(0) and is meaningless; files carry 0 there.
            kept.s[tri(n, m)] = if m == 0 { 0.0 } else { s };
        }
        Ok(())
    }

    /// Every row of degree 2 and above must be present; `last_line` is where the data ended.
    fn finish(self, last_line: usize) -> Result<GravityCoefficients> {
        for n in 2..=self.file_degree {
            for m in 0..=n.min(self.file_order) {
                if self.seen_line[tri(n, m)] == 0 {
                    return Err(ApsisError::parse(
                        &self.path,
                        last_line,
                        format!(
                            "missing coefficient row ({n}, {m}): file truncated or incomplete \
                             (header degree {}, order {})",
                            self.file_degree, self.file_order
                        ),
                    ));
                }
            }
        }
        Ok(self.coefficients)
    }
}

/// Degree and order the header declares, against the request.
fn check_against_file(
    path: &Path,
    header_line: usize,
    degree: usize,
    order: usize,
    file_degree: usize,
    file_order: usize,
) -> Result<()> {
    if degree > file_degree || order > file_order {
        return Err(ApsisError::parse(
            path,
            header_line,
            format!(
                "requested degree {degree} and order {order}, but the file provides only degree \
                 {file_degree} and order {file_order}"
            ),
        ));
    }
    if file_degree > MAX_DEGREE {
        return Err(ApsisError::parse(
            path,
            header_line,
            format!("max degree {file_degree} exceeds the supported {MAX_DEGREE}"),
        ));
    }
    Ok(())
}

fn file_stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "gravity field".to_string())
}

/// Header of a `.gfc` file.
#[derive(Default)]
struct GfcHeader {
    model_name: Option<String>,
    mu_m3_s2: Option<(f64, usize)>,
    radius_m: Option<(f64, usize)>,
    max_degree: Option<(usize, usize)>,
    tide_system: Option<String>,
}

fn parse_gfc(path: &Path, text: &str, degree: usize, order: usize) -> Result<GravityCoefficients> {
    check_request(&path.display().to_string(), degree, order)?;
    let perr = |line: usize, msg: String| ApsisError::parse(path, line, msg);
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let (header, end_of_head) = gfc_header(path, &mut lines)?;
    let head_line = end_of_head.ok_or_else(|| {
        perr(
            text.lines().count(),
            "no `end_of_head` line: not an ICGEM .gfc file, or truncated header".into(),
        )
    })?;
    let missing = |what: &str| perr(head_line, format!("header has no `{what}`"));
    let (mu_m3_s2, _) = header
        .mu_m3_s2
        .ok_or_else(|| missing("earth_gravity_constant"))?;
    let (radius_m, _) = header.radius_m.ok_or_else(|| missing("radius"))?;
    let (file_degree, degree_line) = header.max_degree.ok_or_else(|| missing("max_degree"))?;
    check_against_file(path, degree_line, degree, order, file_degree, file_degree)?;

    let name = header.model_name.unwrap_or_else(|| file_stem(path));
    // ICGEM gives SI units; apsis works in km: GM m^3/s^2 -> km^3/s^2, R m -> km.
    let mut kept = GravityCoefficients::new(name, mu_m3_s2 * 1e-9, radius_m * 1e-3, degree, order)
        .map_err(|e| perr(head_line, e.to_string()))?;
    kept.tide_system = header.tide_system;
    let mut table = RowTable::new(path, file_degree, file_degree, kept);

    let mut last_line = head_line;
    for (no, line) in lines {
        last_line = no;
        if let Some((n, m, c, s)) = gfc_record(path, no, line)? {
            table.insert(no, n, m, c, s)?;
        }
    }
    table.finish(last_line)
}

/// Reads a `.gfc` header up to and including its `end_of_head` line (the line number
/// returned; `None` when the text ends first).
fn gfc_header<'a>(
    path: &Path,
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
) -> Result<(GfcHeader, Option<usize>)> {
    let perr = |line: usize, msg: String| ApsisError::parse(path, line, msg);
    let mut header = GfcHeader::default();
    let mut end_of_head = None;
    for (no, line) in lines {
        let mut tokens = line.split_whitespace();
        let Some(key) = tokens.next() else { continue };
        let value = tokens.next();
        let need = |what: &str| value.ok_or_else(|| perr(no, format!("`{what}` has no value")));
        match key {
            "end_of_head" => {
                end_of_head = Some(no);
                break;
            }
            "modelname" => header.model_name = Some(need(key)?.to_string()),
            "tide_system" => header.tide_system = Some(need(key)?.to_string()),
            "earth_gravity_constant" | "radius" => {
                let v = need(key)?;
                let x = parse_real(v)
                    .filter(|x| *x > 0.0)
                    .ok_or_else(|| perr(no, format!("`{key}` = `{v}` is not a positive number")))?;
                if key == "radius" {
                    header.radius_m = Some((x, no));
                } else {
                    header.mu_m3_s2 = Some((x, no));
                }
            }
            "max_degree" => {
                let v = need(key)?;
                let n = v
                    .parse::<usize>()
                    .map_err(|_| perr(no, format!("`max_degree` = `{v}` is not an integer")))?;
                header.max_degree = Some((n, no));
            }
            "norm" => {
                let v = need(key)?;
                if v != "fully_normalized" {
                    return Err(perr(
                        no,
                        format!("`norm` = `{v}`: apsis reads fully_normalized coefficients only"),
                    ));
                }
            }
            _ => {} // Free-form header text (references, comments, other keywords).
        }
    }
    Ok((header, end_of_head))
}

/// One `.gfc` data line: `gfc L M C S [sigma_C sigma_S]` as `(L, M, C, S)`, `None`
/// for a blank line.
fn gfc_record(path: &Path, no: usize, line: &str) -> Result<Option<(usize, usize, f64, f64)>> {
    let perr = |line: usize, msg: String| ApsisError::parse(path, line, msg);
    let tokens: Vec<&str> = line.split_whitespace().collect();
    let Some(&key) = tokens.first() else {
        return Ok(None);
    };
    match key {
        "gfc" => {}
        "gfct" | "trnd" | "dot" | "acos" | "asin" => {
            return Err(perr(
                no,
                format!("`{key}`: time-variable coefficients are not supported"),
            ))
        }
        _ => return Err(perr(no, format!("unknown record `{key}` (expected `gfc`)"))),
    }
    if tokens.len() < 5 {
        return Err(perr(
            no,
            format!(
                "`gfc` line has {} fields, expected at least `gfc L M C S`",
                tokens.len()
            ),
        ));
    }
    let int = |i: usize, what: &str| {
        tokens[i]
            .parse::<usize>()
            .map_err(|_| perr(no, format!("{what} = `{}` is not an integer", tokens[i])))
    };
    let n = int(1, "degree L")?;
    let m = int(2, "order M")?;
    let mut values = [0.0; 2];
    for (i, token) in tokens.iter().enumerate().skip(3) {
        let x = parse_real(token).ok_or_else(|| {
            perr(
                no,
                format!("field {} = `{token}` is not a finite number", i + 1),
            )
        })?;
        if i < 5 {
            values[i - 3] = x;
        }
    }
    Ok(Some((n, m, values[0], values[1])))
}

/// Fixed columns of GMAT's `.cof` records (0-based byte ranges).
const COF_N: std::ops::Range<usize> = 8..11;
const COF_M: std::ops::Range<usize> = 11..14;
const COF_C: std::ops::Range<usize> = 17..38;
const COF_S: std::ops::Range<usize> = 38..59;

/// A fixed-width field of a line, trimmed; `None` past the end of the line.
fn column(line: &str, range: std::ops::Range<usize>) -> Option<&str> {
    let end = range.end.min(line.len());
    if range.start >= end {
        return None;
    }
    line.get(range.start..end).map(str::trim)
}

fn parse_cof(path: &Path, text: &str, degree: usize, order: usize) -> Result<GravityCoefficients> {
    check_request(&path.display().to_string(), degree, order)?;
    let perr = |line: usize, msg: String| ApsisError::parse(path, line, msg);
    let mut table: Option<RowTable> = None;
    let mut last_line = 0;
    for (i, line) in text.lines().enumerate() {
        let no = i + 1;
        last_line = no;
        // GMAT's rule: any line starting with `C` is a comment.
        if line.starts_with('C') || line.trim().is_empty() {
            continue;
        }
        let key = column(line, 0..8).unwrap_or(line.trim());
        match key {
            // GMAT stops at either end marker; without one it reads to the end of the file.
            "END" | "99999" => break,
            "POTFIELD" => {
                if table.is_some() {
                    return Err(perr(no, "second `POTFIELD` record".into()));
                }
                table = Some(cof_potfield(path, no, line, degree, order)?);
            }
            "RECOEF" => {
                let Some(rows) = table.as_mut() else {
                    return Err(perr(no, "`RECOEF` before the `POTFIELD` header".into()));
                };
                let (n, m, c, s) = cof_recoef(path, no, line)?;
                rows.insert(no, n, m, c, s)?;
            }
            other => return Err(perr(no, format!("unknown record `{other}`"))),
        }
    }
    let table = table.ok_or_else(|| perr(last_line, "no `POTFIELD` header record".into()))?;
    table.finish(last_line)
}

/// The integer in a fixed `.cof` column.
fn cof_int(
    path: &Path,
    no: usize,
    line: &str,
    range: std::ops::Range<usize>,
    what: &str,
) -> Result<usize> {
    let field = column(line, range.clone()).unwrap_or("");
    field.parse::<usize>().map_err(|_| {
        ApsisError::parse(
            path,
            no,
            format!(
                "{what} (columns {}-{}) = `{field}` is not an integer",
                range.start + 1,
                range.end
            ),
        )
    })
}

/// The `.cof` `POTFIELD` header record: degree, order, GM and radius of the file,
/// checked against the request; the table that will hold the requested coefficients.
fn cof_potfield(
    path: &Path,
    no: usize,
    line: &str,
    degree: usize,
    order: usize,
) -> Result<RowTable> {
    let perr = |line: usize, msg: String| ApsisError::parse(path, line, msg);
    let file_degree = cof_int(path, no, line, COF_N, "degree")?;
    let file_order = cof_int(path, no, line, COF_M, "order")?;
    let rest: Vec<&str> = line.get(14..).unwrap_or("").split_whitespace().collect();
    if rest.len() < 3 {
        return Err(perr(
            no,
            "`POTFIELD` needs body flag, GM (m^3/s^2) and radius (m) after the \
             degree and order"
                .into(),
        ));
    }
    let positive = |token: &str, what: &str| {
        parse_real(token)
            .filter(|x| *x > 0.0)
            .ok_or_else(|| perr(no, format!("{what} = `{token}` is not a positive number")))
    };
    let mu_m3_s2 = positive(rest[1], "GM")?;
    let radius_m = positive(rest[2], "radius")?;
    if let Some(flag) = rest.get(3) {
        let f = parse_real(flag)
            .ok_or_else(|| perr(no, format!("normalisation flag = `{flag}` is not a number")))?;
        if f < 0.5 {
            return Err(perr(
                no,
                format!(
                    "normalisation flag = `{flag}` marks unnormalized coefficients; \
                     apsis reads fully normalized ones only"
                ),
            ));
        }
    }
    if file_order > file_degree {
        return Err(perr(
            no,
            format!("order {file_order} exceeds degree {file_degree}"),
        ));
    }
    check_against_file(path, no, degree, order, file_degree, file_order)?;
    // GMAT files give SI units; apsis works in km.
    let kept = GravityCoefficients::new(
        file_stem(path),
        mu_m3_s2 * 1e-9,
        radius_m * 1e-3,
        degree,
        order,
    )
    .map_err(|e| perr(no, e.to_string()))?;
    Ok(RowTable::new(path, file_degree, file_order, kept))
}

/// One `.cof` `RECOEF` record as `(n, m, C, S)` (S blank reads as 0, as GMAT's do).
fn cof_recoef(path: &Path, no: usize, line: &str) -> Result<(usize, usize, f64, f64)> {
    let n = cof_int(path, no, line, COF_N, "degree")?;
    let m = cof_int(path, no, line, COF_M, "order")?;
    let real = |range: std::ops::Range<usize>, what: &str, optional: bool| {
        let field = column(line, range.clone()).unwrap_or("");
        if optional && field.is_empty() {
            return Ok(0.0);
        }
        parse_real(field).ok_or_else(|| {
            ApsisError::parse(
                path,
                no,
                format!(
                    "{what} (columns {}-{}) = `{field}` is not a finite number",
                    range.start + 1,
                    range.end
                ),
            )
        })
    };
    let c = real(COF_C, "C", false)?;
    let s = real(COF_S, "S", true)?;
    Ok((n, m, c, s))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fortran_exponents_and_non_finite_numbers() {
        assert_eq!(parse_real("0.5D-03"), Some(0.5e-3));
        assert_eq!(parse_real("-1.25E+02"), Some(-125.0));
        assert_eq!(parse_real("NaN"), None);
        assert_eq!(parse_real("inf"), None);
        assert_eq!(parse_real("1.0e-3x"), None);
    }
}
