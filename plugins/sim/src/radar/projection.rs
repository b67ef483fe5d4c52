//! [`Projection`]: one scatterer as the radar sees it, shared by both synthesis levels.

/// One scatterer as the radar sees it (everything both synthesis levels need).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Projection {
    /// ADC amplitude (radar equation and element pattern applied).
    pub amplitude: f64,
    /// Initial phase φ₀, rad.
    pub phase: f64,
    /// Slant range, m.
    pub range_m: f64,
    /// Direction cosine along the array (y/R).
    pub dir_y: f64,
    /// Direction cosine vertical (z/R).
    pub dir_z: f64,
    /// Radial velocity, m/s (> 0 receding).
    pub radial_velocity: f64,
}
