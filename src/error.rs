//! The core error type.
//!
//! One enum for the whole core; plugins wrap it in their own error enums with `#[from]`.
//! Every variant says *what* was wrong and *where* (field, frame, file, row), so a user can
//! fix the input without reading our source.

use std::path::PathBuf;

/// Result alias used throughout the core.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in the core.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An array or buffer has the wrong shape.
    #[error("{what}: expected shape {expected}, found {found}")]
    Shape {
        /// Which array (e.g. `"RdaCube"`, `"first-return logits"`).
        what: String,
        /// The expected shape, human readable.
        expected: String,
        /// The shape that was given.
        found: String,
    },
    /// A value is NaN or infinite where a finite number is required.
    #[error("{what}: non-finite value {value} at {location}")]
    NonFinite {
        /// Which quantity.
        what: String,
        /// Where (index, row/column, frame).
        location: String,
        /// The offending value.
        value: f64,
    },
    /// A finite value breaks a requirement (a negative magnitude, a zero quaternion).
    #[error("{what}: value {value} at {location} is invalid ({requirement})")]
    InvalidValue {
        /// Which quantity.
        what: String,
        /// Where (index, row/column, frame).
        location: String,
        /// The offending value.
        value: f64,
        /// What the value must satisfy, e.g. `"must be ≥ 0"`.
        requirement: String,
    },
    /// A probability row does not sum to one.
    #[error("{what}: row {row} sums to {sum} (off by {:.3e}, tolerance {tolerance:.1e})", (sum - 1.0).abs())]
    NotNormalised {
        /// Which distribution.
        what: String,
        /// Row (azimuth column) index.
        row: usize,
        /// The sum that was found.
        sum: f64,
        /// The tolerance that was applied.
        tolerance: f64,
    },
    /// A probability is negative or above one.
    #[error("{what}: probability {value} out of [0, 1] at {location}")]
    ProbabilityOutOfRange {
        /// Which distribution.
        what: String,
        /// Where.
        location: String,
        /// The offending value.
        value: f64,
    },
    /// A parameter or configuration field is invalid (checked once, at construction; see
    /// [`crate::check`]).
    #[error("invalid parameter `{field}`: {reason}")]
    InvalidParams {
        /// Dotted path of the field (e.g. `"sensor.range_crop.len"`).
        field: String,
        /// Why it is invalid.
        reason: String,
    },
    /// Two objects that must share a geometry do not.
    #[error("geometry mismatch: {what} (expected `{expected}`, found `{found}`)")]
    GeometryMismatch {
        /// What was compared.
        what: String,
        /// The expected geometry name or dimensions.
        expected: String,
        /// What was found.
        found: String,
    },
    /// An odometry track has no poses.
    #[error("odometry track is empty")]
    EmptyTrack,
    /// Timestamps are not strictly increasing.
    #[error("{what}: timestamps not strictly increasing at index {index} ({previous} s then {next} s)")]
    NonMonotonicTime {
        /// Which sequence of timestamps.
        what: String,
        /// Index of the first offending entry.
        index: usize,
        /// The previous timestamp, seconds.
        previous: f64,
        /// The offending timestamp, seconds.
        next: f64,
    },
    /// A time lies outside the span of an odometry track.
    #[error("time {time} s is outside the odometry track [{start} s, {end} s]")]
    TimeOutOfRange {
        /// The requested time, seconds.
        time: f64,
        /// First pose time, seconds.
        start: f64,
        /// Last pose time, seconds.
        end: f64,
    },
    /// No estimator of this name is registered.
    #[error("unknown estimator `{name}` (registered: {})", known.join(", "))]
    UnknownEstimator {
        /// The requested name.
        name: String,
        /// The names that are registered.
        known: Vec<String>,
    },
    /// An I/O error on a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A file exists but its content is not what the format requires.
    #[error("{path}: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A JSON (de)serialisation error.
    #[error("{what}: {source}")]
    Json {
        /// What was being read or written.
        what: String,
        /// The underlying error.
        #[source]
        source: serde_json::Error,
    },
    /// An error raised inside a plugin (estimator, source, frontend), boxed.
    #[error("{context}: {source}")]
    Plugin {
        /// Which plugin and what it was doing.
        context: String,
        /// The plugin's own error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
}

impl Error {
    /// Shorthand for [`Error::InvalidParams`].
    pub fn params(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidParams { field: field.into(), reason: reason.into() }
    }

    /// Shorthand for [`Error::Shape`].
    pub fn shape(what: impl Into<String>, expected: impl std::fmt::Display, found: impl std::fmt::Display) -> Self {
        Error::Shape { what: what.into(), expected: expected.to_string(), found: found.to_string() }
    }

    /// Wrap a plugin error with context.
    pub fn plugin(context: impl Into<String>, source: impl std::error::Error + Send + Sync + 'static) -> Self {
        Error::Plugin { context: context.into(), source: Box::new(source) }
    }
}

/// Check that every value of a slice is finite; report the first offender.
pub fn check_finite_f32(what: &str, values: &[f32]) -> Result<()> {
    match values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        None => Ok(()),
        Some((i, &v)) => {
            Err(Error::NonFinite { what: what.into(), location: format!("flat index {i}"), value: v as f64 })
        }
    }
}

/// Check that every value of a slice is finite; report the first offender.
pub fn check_finite_f64(what: &str, values: &[f64]) -> Result<()> {
    match values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        None => Ok(()),
        Some((i, &value)) => Err(Error::NonFinite { what: what.into(), location: format!("flat index {i}"), value }),
    }
}
