//! One range check for every number a user writes, and one number formatter for
//! messages.
//!
//! Every numeric key of a problem file has a documented range (`docs/problem-file.md`):
//! a [`Limits`] value holds it, with the unit, an optional "usual" sub-range (a value
//! outside it but inside the limits is accepted with a warning on stderr) and an
//! optional unit-slip hint (a refused value that a factor of 1000 would bring inside
//! the limits was probably written in the wrong unit: "in km, not m?").
//!
//! [`crate::error::readable`] prints numbers in messages at a readable precision, so that a value of
//! 1e308 is not spelt out in 309 digits.

pub mod limits;

use crate::error::readable_f64;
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
