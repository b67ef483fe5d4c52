//! Errors of the simulator.

/// Everything that can go wrong while building or running a synthetic world.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// An error from the core (shapes, geometry, odometry, files).
    #[error(transparent)]
    Core(#[from] radar_ogm::Error),
    /// An error of the radar synthesis.
    #[error(transparent)]
    Radar(#[from] crate::radar::RadarError),
    /// An invalid world/scene/ego/LiDAR configuration value.
    #[error("invalid simulator configuration `{field}`: {reason}")]
    InvalidConfig {
        /// Dotted path of the field.
        field: String,
        /// Why it is invalid.
        reason: String,
    },
}

impl From<SimError> for radar_ogm::Error {
    fn from(e: SimError) -> Self {
        match e {
            SimError::Core(c) => c,
            other => radar_ogm::Error::plugin("radar-ogm-sim", other),
        }
    }
}
