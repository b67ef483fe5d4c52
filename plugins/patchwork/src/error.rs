//! The plugin's error type, wrapping the core's.

/// Everything that can go wrong in `radar-ogm-patchwork`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PatchworkError {
    /// An error of the core (non-finite points, sizes).
    #[error(transparent)]
    Core(radar_ogm::Error),
    /// A parameter is invalid.
    #[error("invalid {} parameter `{field}`: {reason}", crate::NAME)]
    InvalidParams {
        /// Name of the field, dotted for nested ones (e.g. `"num_sectors_each_zone[1]"`).
        field: String,
        /// Why it is invalid.
        reason: String,
    },
}

impl PatchworkError {
    /// Shorthand for [`PatchworkError::InvalidParams`].
    pub fn params(field: impl Into<String>, reason: impl Into<String>) -> Self {
        PatchworkError::InvalidParams { field: field.into(), reason: reason.into() }
    }
}

impl From<PatchworkError> for radar_ogm::Error {
    /// Core errors pass through unchanged; an invalid parameter becomes the core's
    /// `InvalidParams` with the field prefixed by the plugin's name (`patchwork.th_dist`), so
    /// callers of [`GroundSegmenter`](radar_ogm::GroundSegmenter) see one error type.
    fn from(e: PatchworkError) -> Self {
        match e {
            PatchworkError::Core(core) => core,
            PatchworkError::InvalidParams { field, reason } => {
                radar_ogm::Error::params(format!("{}.{field}", crate::NAME), reason)
            }
        }
    }
}

impl From<radar_ogm::Error> for PatchworkError {
    /// A core parameter check ([`radar_ogm::check`]) becomes [`PatchworkError::InvalidParams`],
    /// so every invalid parameter of this plugin is one variant; other core errors are wrapped.
    fn from(e: radar_ogm::Error) -> Self {
        match e {
            radar_ogm::Error::InvalidParams { field, reason } => PatchworkError::InvalidParams { field, reason },
            other => PatchworkError::Core(other),
        }
    }
}
