//! The plugin's error type, wrapping the core's.

/// Everything that can go wrong in `radar-ogm-cfar`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CfarIsmError {
    /// An error of the core (shapes, non-finite values, time order, configuration).
    #[error(transparent)]
    Core(radar_ogm::Error),
    /// A parameter is invalid.
    #[error("invalid {} parameter `{field}`: {reason}", crate::NAME)]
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
    /// labelled with the registry name (or `InvalidParams` with the field prefixed by it), so
    /// callers of the trait see one error type.
    fn from(e: CfarIsmError) -> Self {
        match e {
            CfarIsmError::Core(core) => core,
            CfarIsmError::InvalidParams { field, reason } => {
                radar_ogm::Error::params(format!("{}.{field}", crate::NAME), reason)
            }
            other => radar_ogm::Error::plugin(crate::NAME, other),
        }
    }
}

impl From<radar_ogm::Error> for CfarIsmError {
    /// A core parameter check ([`radar_ogm::check`]) becomes [`CfarIsmError::InvalidParams`], so
    /// every invalid parameter of this plugin is one variant; other core errors are wrapped.
    fn from(e: radar_ogm::Error) -> Self {
        match e {
            radar_ogm::Error::InvalidParams { field, reason } => CfarIsmError::InvalidParams { field, reason },
            other => CfarIsmError::Core(other),
        }
    }
}
