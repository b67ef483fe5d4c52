//! [`FrontendError`]: what can go wrong building or running the frontend and reading ADC files.

use std::path::PathBuf;

/// Errors of `radar-ogm-frontend`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FrontendError {
    /// A sensor or parameter field is inconsistent with the chain.
    #[error("invalid frontend configuration `{field}`: {reason}")]
    Config {
        /// Dotted path of the field.
        field: String,
        /// Why it is invalid.
        reason: String,
    },
    /// An error of the core crate (invalid sensor config, ADC frame of the wrong shape,
    /// non-finite samples, output cube of the wrong shape).
    #[error(transparent)]
    Core(#[from] radar_ogm::Error),
    /// An I/O error on a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not an npy file or its header cannot be parsed.
    #[error("{path}: bad npy file: {reason}")]
    BadHeader {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The file's element type is not the one required.
    #[error("{path}: wrong dtype `{found}` (expected {expected})")]
    WrongDtype {
        /// The file.
        path: PathBuf,
        /// Expected element type.
        expected: String,
        /// The numpy descr found.
        found: String,
    },
    /// The file's array shape does not fit the sensor.
    #[error("{path}: wrong shape {found} (expected {expected})")]
    WrongShape {
        /// The file.
        path: PathBuf,
        /// Expected shape, with axis names.
        expected: String,
        /// Shape found.
        found: String,
    },
    /// The file holds fewer (or more) bytes than its header or the sensor config require.
    #[error("{path}: {found_bytes} data bytes, expected {expected_bytes} ({what})")]
    WrongLength {
        /// The file.
        path: PathBuf,
        /// What the expectation was based on.
        what: String,
        /// Expected number of data bytes.
        expected_bytes: u64,
        /// Number of data bytes present.
        found_bytes: u64,
    },
    /// A sample in a file is NaN or infinite.
    #[error("{path}: non-finite ADC sample {value} at {location}")]
    NonFiniteSample {
        /// The file.
        path: PathBuf,
        /// (sample, loop, channel) of the first offender.
        location: String,
        /// The offending value.
        value: f32,
    },
}

impl FrontendError {
    /// Shorthand for [`FrontendError::Config`].
    pub fn config(field: impl Into<String>, reason: impl Into<String>) -> Self {
        FrontendError::Config { field: field.into(), reason: reason.into() }
    }
}

impl From<FrontendError> for radar_ogm::Error {
    fn from(e: FrontendError) -> Self {
        match e {
            FrontendError::Core(e) => e,
            FrontendError::Config { field, reason } => radar_ogm::Error::config(field, reason),
            FrontendError::Io { path, source } => radar_ogm::Error::Io { path, source },
            other => radar_ogm::Error::plugin("radar-ogm-frontend", other),
        }
    }
}
