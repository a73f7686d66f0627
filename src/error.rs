//! Error type of the library. Every reader names the file, the field and the value.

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
        let readable = crate::check::readable;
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
