//! The interface between the world and the radar synthesis: a list of point scatterers seen by
//! the radar in one frame.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// What produced a scatterer (for realism statistics and debugging; the radar model treats all
/// kinds alike apart from what is already folded into `rcs_m2`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ScattererKind {
    /// Static structure (walls, kerbs, poles, parked cars, guard rails, fences, trunks).
    Static,
    /// Vegetation (hedges, canopies): attenuating volume scatterers.
    Vegetation,
    /// Road-surface clutter.
    Ground,
    /// A moving actor (car, cyclist, pedestrian).
    Actor,
    /// A multipath ghost (mirror image behind a reflective surface).
    Ghost,
}

/// One point scatterer in the **radar frame** (x forward, y left, z up, metres) at the frame's
/// reference time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scatterer {
    /// Position in the radar frame, m.
    pub position: Vector3<f64>,
    /// Velocity of the scatterer **relative to the radar**, expressed in the radar frame, m/s.
    /// The radial velocity is `velocity · position / |position|` (> 0 receding).
    pub velocity: Vector3<f64>,
    /// Effective radar cross-section, m², with aspect, material, foliage attenuation and (for
    /// ghosts) the reflection loss already applied. Two-way path loss is the radar's job.
    pub rcs_m2: f64,
    /// Initial phase, radians (random per scatterer and frame: speckle).
    pub phase_rad: f64,
    /// What produced it.
    pub kind: ScattererKind,
}

impl Scatterer {
    /// Slant range, m.
    pub fn range_m(&self) -> f64 {
        self.position.norm()
    }
    /// Azimuth atan2(y, x), radians, positive left.
    pub fn azimuth_rad(&self) -> f64 {
        self.position.y.atan2(self.position.x)
    }
    /// Elevation asin(z / r), radians.
    pub fn elevation_rad(&self) -> f64 {
        let r = self.range_m();
        if r > 0.0 {
            (self.position.z / r).asin()
        } else {
            0.0
        }
    }
    /// Radial velocity, m/s (> 0: range increasing).
    pub fn radial_velocity_mps(&self) -> f64 {
        let r = self.range_m();
        if r > 0.0 {
            self.velocity.dot(&self.position) / r
        } else {
            0.0
        }
    }
}
