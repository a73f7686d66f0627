//! Error type of the library. Every reader names the file, the field and the value,
//! and every number in a message is printed at a readable precision ([`readable`]).

use std::path::PathBuf;

/// Result alias for the library.
pub type Result<T> = std::result::Result<T, ApsisError>;

/// Everything that can go wrong, by domain.
#[derive(Debug, thiserror::Error)]
pub enum ApsisError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A data or problem file is malformed.
    #[error("{path}:{line}: {message}")]
    Parse {
        path: PathBuf,
        /// 1-based line number, 0 when unknown.
        line: usize,
        message: String,
    },
    /// A value in an input is out of its physical or allowed range.
    #[error("{context}: field `{field}` = {value}: {reason}")]
    InvalidInput {
        context: String,
        field: String,
        value: String,
        reason: String,
    },
    /// An epoch is outside the coverage of a data file.
    #[error("epoch {epoch} is outside the coverage of {what} ({start} to {end})")]
    OutOfCoverage {
        what: String,
        epoch: String,
        start: String,
        end: String,
    },
    /// The numerical integration failed (step size underflow, non-finite state...).
    #[error("integration failed at t = {t_s} s: {reason}")]
    Integration { t_s: f64, reason: String },
    /// A physical model refused the state (for example an altitude below its validity).
    #[error("{model}: {reason}")]
    Model { model: String, reason: String },
    /// The orbit decayed to the reentry altitude during the run: an outcome of the
    /// input (exit 1, like a goal not met), not a model failure.
    #[error(
        "reentry: the orbit decayed to {altitude_km:.1} km geodetic altitude at {epoch_utc} UTC \
         (the run stops there; the atmosphere models end at 100 km)"
    )]
    Reentry { epoch_utc: String, altitude_km: f64 },
    /// A numerical method did not reach its goal.
    #[error("{0}")]
    Numerical(String),
    /// A download failed: no network, the server down or refusing (exit 4). Not bad
    /// input: the same command works once the network does.
    #[error("cannot download {url}: {reason}")]
    Network { url: String, reason: String },
}

impl ApsisError {
    /// What is wrong, without the context, field and value of an invalid-input error:
    /// for wrapping an error under a more precise field name without repeating it.
    pub fn reason(&self) -> String {
        match self {
            Self::InvalidInput { reason, .. } => reason.clone(),
            other => other.to_string(),
        }
    }

    /// Shorthand for an invalid-input error.
    pub fn invalid(
        context: impl Into<String>,
        field: impl Into<String>,
        value: impl std::fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        // Numbers at a readable precision: 1e308 is not spelt out in 309 digits.
        Self::InvalidInput {
            context: context.into(),
            field: field.into(),
            value: readable(&value.to_string()),
            reason: readable(&reason.into()),
        }
    }

    /// An invalid-input error of a sub-table, re-homed in its file: the field becomes
    /// `<table>.<field>` and the context `context` (the file). Other errors pass unchanged.
    pub fn in_table(self, context: &str, table: &str) -> Self {
        match self {
            Self::InvalidInput {
                field,
                value,
                reason,
                ..
            } => Self::InvalidInput {
                context: context.into(),
                field: format!("{table}.{field}"),
                value,
                reason,
            },
            other => other,
        }
    }

    /// Shorthand for a parse error.
    pub fn parse(path: impl Into<PathBuf>, line: usize, message: impl Into<String>) -> Self {
        Self::Parse {
            path: path.into(),
            line,
            message: message.into(),
        }
    }

    /// Shorthand for an I/O error on a path.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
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
}
