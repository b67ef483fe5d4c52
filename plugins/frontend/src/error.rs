//! [`FrontendError`]: what can go wrong building or running the frontend and writing its output files.

use std::path::PathBuf;

/// Errors of `radar-ogm-frontend`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FrontendError {
    /// A sensor or parameter field is inconsistent with the chain.
    #[error("invalid {} parameter `{field}`: {reason}", crate::NAME)]
    InvalidParams {
        /// Dotted path of the field.
        field: String,
        /// Why it is invalid.
        reason: String,
    },
    /// An error of the core crate (invalid sensor config, ADC frame of the wrong shape,
    /// non-finite samples, output cube of the wrong shape).
    #[error(transparent)]
    Core(radar_ogm::Error),
    /// An I/O error on a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

impl FrontendError {
    /// Shorthand for [`FrontendError::InvalidParams`].
    pub fn params(field: impl Into<String>, reason: impl Into<String>) -> Self {
        FrontendError::InvalidParams { field: field.into(), reason: reason.into() }
    }
}

impl From<FrontendError> for radar_ogm::Error {
    fn from(e: FrontendError) -> Self {
        match e {
            FrontendError::Core(e) => e,
            FrontendError::InvalidParams { field, reason } => {
                radar_ogm::Error::params(format!("{}.{field}", crate::NAME), reason)
            }
            FrontendError::Io { path, source } => radar_ogm::Error::Io { path, source },
        }
    }
}

impl From<radar_ogm::Error> for FrontendError {
    /// A core parameter check ([`radar_ogm::check`]) becomes [`FrontendError::InvalidParams`], so
    /// every invalid parameter of this plugin is one variant; other core errors are wrapped.
    fn from(e: radar_ogm::Error) -> Self {
        match e {
            radar_ogm::Error::InvalidParams { field, reason } => FrontendError::InvalidParams { field, reason },
            other => FrontendError::Core(other),
        }
    }
}
