//! One range check for every number a user writes, and one number formatter for
//! messages.
//!
//! Every numeric key of a problem file has a documented range (`docs/problem-file.md`):
//! a [`Limits`] value holds it, with the unit, an optional "usual" sub-range (a value
//! outside it but inside the limits is accepted with a warning on stderr) and an
//! optional unit-slip hint (a refused value that a factor of 1000 would bring inside
//! the limits was probably written in the wrong unit: "in km, not m?").
//!
//! [`readable`] prints numbers in messages at a readable precision, so that a value of
//! 1e308 is not spelt out in 309 digits.

pub mod limits;

use crate::{ApsisError, Result};

/// A likely unit slip: a refused value times `factor` inside the limits gets `hint`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slip {
    /// Factor from the mistaken unit to the key's unit (1e-3 for m written for km).
    pub factor: f64,
    /// The question printed with the refusal, e.g. `"in km, not m?"`.
    pub hint: &'static str,
}

/// km written in metres.
pub const METRES_FOR_KM: Slip = Slip {
    factor: 1e-3,
    hint: "in km, not m?",
};
/// km/s written in m/s.
pub const M_S_FOR_KM_S: Slip = Slip {
    factor: 1e-3,
    hint: "in km/s, not m/s?",
};

/// The allowed range of one key: `[min, max]`, or `(min, max]` when `open_min`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Smallest allowed value.
    pub min: f64,
    /// Whether `min` itself is refused (a strictly positive quantity).
    pub open_min: bool,
    /// Largest allowed value (inclusive).
    pub max: f64,
    /// Unit printed after the range (`""` for dimensionless).
    pub unit: &'static str,
    /// Values inside the limits but outside this range get a warning.
    pub usual: Option<(f64, f64)>,
    /// Unit-slip hint for refused values.
    pub slip: Option<Slip>,
}

impl Limits {
    /// `[min, max]` in `unit`.
    pub const fn closed(min: f64, max: f64, unit: &'static str) -> Self {
        Self {
            min,
            open_min: false,
            max,
            unit,
            usual: None,
            slip: None,
        }
    }

    /// `(min, max]` in `unit`: `min` itself is refused.
    pub const fn above(min: f64, max: f64, unit: &'static str) -> Self {
        Self {
            open_min: true,
            ..Self::closed(min, max, unit)
        }
    }

    /// Warn outside `[lo, hi]`.
    pub const fn usual(self, lo: f64, hi: f64) -> Self {
        Self {
            usual: Some((lo, hi)),
            ..self
        }
    }

    /// Add a unit-slip hint.
    pub const fn slip(self, slip: Slip) -> Self {
        Self {
            slip: Some(slip),
            ..self
        }
    }

    /// Whether `x` is inside the limits (false for NaN).
    pub fn contains(&self, x: f64) -> bool {
        let above_min = if self.open_min {
            x > self.min
        } else {
            x >= self.min
        };
        above_min && x <= self.max
    }

    /// The range as printed in messages and in `docs/problem-file.md`, e.g.
    /// `(0, 5000] m^2`.
    pub fn describe(&self) -> String {
        let open = if self.open_min { '(' } else { '[' };
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!(
            "{open}{}, {}]{unit}",
            readable_f64(self.min),
            readable_f64(self.max)
        )
    }

    /// Check `x` for key `key` of the file `ctx`: refuse it (with the range and any
    /// unit hint) outside the limits; warn on stderr outside the usual range.
    pub fn check(&self, ctx: &str, key: &str, x: f64) -> Result<()> {
        if !self.contains(x) {
            let mut reason = if x.is_finite() {
                format!("outside the allowed range {}", self.describe())
            } else {
                format!("must be a finite number in {}", self.describe())
            };
            if let Some(s) = self.slip {
                // Only a value on the side the slip makes it err (too large for
                // metres written as km) gets the hint.
                let wrong_side = if s.factor < 1.0 {
                    x > self.max
                } else {
                    x < self.min
                };
                if wrong_side && x.is_finite() && self.contains(x * s.factor) {
                    reason.push_str(&format!(" ({})", s.hint));
                }
            }
            return Err(ApsisError::invalid(ctx, key, x, reason));
        }
        if let Some((lo, hi)) = self.usual {
            if !(lo..=hi).contains(&x) {
                let hint = match self.slip {
                    Some(s)
                        if (s.factor < 1.0) == (x > hi) && (lo..=hi).contains(&(x * s.factor)) =>
                    {
                        format!(" ({})", s.hint)
                    }
                    _ => String::new(),
                };
                warn_once(format!(
                    "warning: {ctx}: `{key}` = {} is unusual (usually {} to {}{}){hint}; check it",
                    readable_f64(x),
                    readable_f64(lo),
                    readable_f64(hi),
                    if self.unit.is_empty() {
                        String::new()
                    } else {
                        format!(" {}", self.unit)
                    }
                ));
            }
        }
        Ok(())
    }

    /// [`Self::check`] on an optional key (absent is fine).
    pub fn check_opt(&self, ctx: &str, key: &str, x: Option<f64>) -> Result<()> {
        x.map_or(Ok(()), |x| self.check(ctx, key, x))
    }
}

/// A number for a message: at most 10 significant digits, exponent form outside
/// [1e-4, 1e7), no trailing zeros. `1e308` prints as `1e308`, not 309 digits.
pub fn readable_f64(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-4..1e7).contains(&a) {
        let s = format!("{x}");
        if s.len() <= 12 {
            return s;
        }
        // Ten significant digits, as a fixed-point number.
        let decimals = (9 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.decimals$}");
        return trim_fraction(&s).to_string();
    }
    let s = format!("{x:e}");
    if s.len() <= 12 {
        return s;
    }
    let s = format!("{x:.9e}");
    match s.split_once('e') {
        Some((mantissa, exponent)) => format!("{}e{exponent}", trim_fraction(mantissa)),
        None => s,
    }
}

fn trim_fraction(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// `text` with every long decimal number in it (more than 12 characters, such as
/// `100000...0` or `-0.00000000000016736612096224235`) printed by [`readable_f64`].
/// Words, epochs and short numbers are left as they are.
pub fn readable(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find(|c: char| c.is_ascii_digit() || c == '-') {
        out.push_str(&rest[..start]);
        let tail = &rest[start..];
        let end = tail
            .char_indices()
            .find(|&(i, c)| {
                !(c.is_ascii_digit() || c == '.' || (i == 0 && c == '-') || c == 'e' || c == 'E')
                    && !(matches!(c, '-' | '+')
                        && tail[..i].ends_with(|p: char| p == 'e' || p == 'E'))
            })
            .map_or(tail.len(), |(i, _)| i);
        let token = &tail[..end.max(1)];
        // Only a standalone number: not part of a word, an identifier like `x2`, an
        // epoch (`04:36:09.0000000001`) or a path.
        let after = &tail[token.len()..];
        // A number quoted in backticks (a parser's "`1000...0.0`") counts as standalone.
        let glued = !(out.is_empty() || out.ends_with([' ', '(', '[', '=', ',', '`']))
            || !(after.is_empty()
                || after.starts_with([' ', ')', ']', ',', ';', '`'])
                || (after.starts_with(':')
                    && !after[1..].starts_with(|c: char| c.is_ascii_digit())));
        match token.parse::<f64>() {
            Ok(x) if token.len() > 12 && !glued => out.push_str(&readable_f64(x)),
            _ => out.push_str(token),
        }
        rest = &tail[token.len()..];
    }
    out.push_str(rest);
    out
}

/// Print `message` on stderr unless this process printed it before: a table read
/// twice (the problem file's load-time check, then the command's own reading of it)
/// warns once.
fn warn_once(message: String) {
    use std::collections::HashSet;
    use std::sync::{Mutex, OnceLock};
    static PRINTED: OnceLock<Mutex<HashSet<String>>> = OnceLock::new();
    let printed = PRINTED.get_or_init(|| Mutex::new(HashSet::new()));
    // A poisoned lock (a panic elsewhere while it was held) still holds a usable set.
    let mut set = printed
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if set.insert(message.clone()) {
        eprintln!("{message}");
    }
}

/// Require a finite number.
pub fn finite(ctx: &str, field: &str, x: f64) -> Result<()> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(ApsisError::invalid(
            ctx,
            field,
            x,
            "must be a finite number",
        ))
    }
}

/// Require a finite, strictly positive number.
pub fn positive(ctx: &str, field: &str, x: f64) -> Result<()> {
    finite(ctx, field, x)?;
    if x > 0.0 {
        Ok(())
    } else {
        Err(ApsisError::invalid(ctx, field, x, "must be positive"))
    }
}

/// Require a finite, non-negative number.
pub fn non_negative(ctx: &str, field: &str, x: f64) -> Result<()> {
    finite(ctx, field, x)?;
    if x >= 0.0 {
        Ok(())
    } else {
        Err(ApsisError::invalid(ctx, field, x, "must not be negative"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huge_and_tiny_numbers_are_short() {
        assert_eq!(readable_f64(1e308), "1e308");
        assert_eq!(readable_f64(-1.6736612096224235e-16), "-1.67366121e-16");
        assert_eq!(readable_f64(0.1 + 0.2), "0.3");
        assert_eq!(readable_f64(563.0), "563");
        assert_eq!(readable_f64(4356.123456789012), "4356.123457");
        assert_eq!(readable_f64(f64::NAN), "NaN");
        let long = format!("field `x` = {}: must be below {}", 1e308, 0.1 + 0.2);
        assert_eq!(readable(&long), "field `x` = 1e308: must be below 0.3");
        // Epochs, identifiers and short numbers are left alone.
        let epoch = "2022-08-07T04:36:09.000 burns[0] x2 -5 1e-3 04:36:09.0000000001";
        assert_eq!(readable(epoch), epoch);
    }

    #[test]
    fn limits_refuse_with_range_and_hint() {
        let alt = Limits::closed(100.0, 1e5, "km").slip(METRES_FOR_KM);
        assert!(alt.check("f.toml", "a_km", 526.0).is_ok());
        let e = alt
            .check("f.toml", "a_km", 526000.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("a_km") && e.contains("526000"), "{e}");
        assert!(
            e.contains("[100, 100000] km") && e.contains("in km, not m?"),
            "{e}"
        );
        let e = alt.check("f.toml", "a_km", 1e308).unwrap_err().to_string();
        assert!(!e.contains("not m?") && e.contains("1e308"), "{e}");
        let e = alt
            .check("f.toml", "a_km", f64::NAN)
            .unwrap_err()
            .to_string();
        assert!(e.contains("finite"), "{e}");
        let positive = Limits::above(0.0, 1.0, "");
        assert!(positive.check("f", "k", 0.0).is_err());
        assert_eq!(positive.describe(), "(0, 1]");
    }
}
