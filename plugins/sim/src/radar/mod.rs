//! Radar synthesis from point scatterers: ADC level (exact beat signals) and cube level
//! (point-spread functions placed directly in the cube).

/// Errors of the radar synthesis.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RadarError {
    /// An error from the core.
    #[error(transparent)]
    Core(#[from] radar_ogm::Error),
    /// An invalid radar-model parameter.
    #[error("invalid radar model parameter `{field}`: {reason}")]
    InvalidParam {
        /// Field name.
        field: String,
        /// Why it is invalid.
        reason: String,
    },
}
