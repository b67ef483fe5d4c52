//! Errors of the simulator.

/// Everything that can go wrong while building or running a synthetic world.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// An error from the core (shapes, geometry, odometry, files).
    #[error(transparent)]
    Core(radar_ogm::Error),
    /// An error of the radar synthesis.
    #[error(transparent)]
    Radar(#[from] crate::radar::RadarError),
    /// An invalid world/scene/ego/LiDAR configuration value.
    #[error("invalid {} parameter `{field}`: {reason}", crate::NAME)]
    InvalidParams {
        /// Dotted path of the field.
        field: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A scene came out with no objects at all (e.g. every density set to zero).
    #[error("scene `{preset}` has no objects: raise scene.object_density or scene.actor_density")]
    EmptyScene {
        /// Preset name.
        preset: String,
    },
    /// A speed beyond what the radar model handles for the chosen sensor.
    #[error("`{field}` = {speed_mps} m/s exceeds the {limit_mps:.2} m/s the `{sensor}` radar model allows ({why})")]
    SpeedBeyondDoppler {
        /// The offending field.
        field: String,
        /// Its value, m/s.
        speed_mps: f64,
        /// The limit, m/s.
        limit_mps: f64,
        /// Sensor name.
        sensor: String,
        /// What sets the limit.
        why: String,
    },
}

impl SimError {
    /// An [`SimError::InvalidParams`] for `field`.
    pub fn config(field: impl Into<String>, reason: impl Into<String>) -> Self {
        SimError::InvalidParams { field: field.into(), reason: reason.into() }
    }
}

impl From<SimError> for radar_ogm::Error {
    fn from(e: SimError) -> Self {
        match e {
            SimError::Core(c) => c,
            SimError::InvalidParams { field, reason } => {
                radar_ogm::Error::params(format!("{}.{field}", crate::NAME), reason)
            }
            other => radar_ogm::Error::plugin(crate::NAME, other),
        }
    }
}

impl From<radar_ogm::Error> for SimError {
    /// A core parameter check ([`radar_ogm::check`]) becomes [`SimError::InvalidParams`], so
    /// every invalid parameter of this plugin is one variant; other core errors are wrapped.
    fn from(e: radar_ogm::Error) -> Self {
        match e {
            radar_ogm::Error::InvalidParams { field, reason } => SimError::InvalidParams { field, reason },
            other => SimError::Core(other),
        }
    }
}
