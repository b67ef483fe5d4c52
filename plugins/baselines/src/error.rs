//! The plugin's error type, wrapping the core's.

use std::path::PathBuf;

/// Everything that can go wrong in `radar-ogm-baselines`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BaselinesError {
    /// An error of the core (shapes, files, JSON, geometry).
    #[error(transparent)]
    Core(radar_ogm::Error),
    /// A parameter is invalid.
    #[error("invalid baselines parameter `{field}`: {reason}")]
    InvalidParams {
        /// Dotted path of the field (e.g. `"column-prior.model"`).
        field: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A column-prior model file does not fit the estimator (format, geometry, shape, values).
    #[error("column-prior model `{path}`: {reason}")]
    Model {
        /// The model file.
        path: PathBuf,
        /// What does not fit.
        reason: String,
    },
    /// Fitting needs at least one label.
    #[error("column prior: no training frames to fit on")]
    NoTrainingFrames,
    /// The oracle was asked for a frame its labels do not cover.
    #[error("oracle: no label at timestamp {timestamp} s in `{scene}` ({frames} labelled frames)")]
    NoLabel {
        /// The scene folder.
        scene: PathBuf,
        /// The input's timestamp, s.
        timestamp: f64,
        /// How many frames the oracle holds.
        frames: usize,
    },
}

impl BaselinesError {
    /// Shorthand for [`BaselinesError::InvalidParams`].
    pub fn params(field: impl Into<String>, reason: impl Into<String>) -> Self {
        BaselinesError::InvalidParams { field: field.into(), reason: reason.into() }
    }
    /// Shorthand for [`BaselinesError::Model`].
    pub fn model(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        BaselinesError::Model { path: path.into(), reason: reason.into() }
    }
}

impl From<BaselinesError> for radar_ogm::Error {
    /// Core errors pass through; parameter errors become the core's `InvalidParams`; the rest
    /// become [`radar_ogm::Error::Plugin`] labelled `radar-ogm-baselines`.
    fn from(e: BaselinesError) -> Self {
        match e {
            BaselinesError::Core(core) => core,
            BaselinesError::InvalidParams { field, reason } => radar_ogm::Error::params(field, reason),
            other => radar_ogm::Error::plugin("radar-ogm-baselines", other),
        }
    }
}

impl From<radar_ogm::Error> for BaselinesError {
    fn from(e: radar_ogm::Error) -> Self {
        match e {
            radar_ogm::Error::InvalidParams { field, reason } => BaselinesError::InvalidParams { field, reason },
            other => BaselinesError::Core(other),
        }
    }
}

/// Result alias of this crate.
pub type Result<T, E = BaselinesError> = std::result::Result<T, E>;
