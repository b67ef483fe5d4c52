//! The plugin's error type, wrapping the core's.

/// Everything that can go wrong in `radar-ogm-cfar`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CfarIsmError {
    /// An error of the core (shapes, non-finite values, time order, configuration).
    #[error(transparent)]
    Core(#[from] radar_ogm::Error),
    /// A parameter is invalid.
    #[error("invalid cfar-ism parameter `{field}`: {reason}")]
    InvalidParams {
        /// Dotted path of the field (e.g. `"cfar2d.rank"`).
        field: String,
        /// Why it is invalid.
        reason: String,
    },
    /// The input is too small for the detector's window (checked per call, since the detector
    /// is not tied to one grid size).
    #[error("{what}: {reason}")]
    InputTooSmall {
        /// Which input (e.g. `"2-D power map"`).
        what: String,
        /// What the window needs.
        reason: String,
    },
}

impl CfarIsmError {
    /// Shorthand for [`CfarIsmError::InvalidParams`].
    pub fn params(field: impl Into<String>, reason: impl Into<String>) -> Self {
        CfarIsmError::InvalidParams { field: field.into(), reason: reason.into() }
    }
}

impl From<CfarIsmError> for radar_ogm::Error {
    /// Core errors pass through unchanged; the plugin's own become [`radar_ogm::Error::Plugin`]
    /// (or `InvalidConfig` for parameters), so callers of the trait see one error type.
    fn from(e: CfarIsmError) -> Self {
        match e {
            CfarIsmError::Core(core) => core,
            CfarIsmError::InvalidParams { field, reason } => {
                radar_ogm::Error::config(format!("cfar-ism.{field}"), reason)
            }
            other => radar_ogm::Error::plugin("cfar-ism", other),
        }
    }
}
