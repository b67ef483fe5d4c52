//! [`GroundSegmenter`]: LiDAR point cloud → ground and non-ground sets.

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::pointcloud::PointCloud;

/// Per-point ground labels of one sweep, in input order.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct GroundLabels {
    /// `true` where the point is ground.
    pub is_ground: Vec<bool>,
}

impl GroundLabels {
    /// Indices of ground points.
    pub fn ground_indices(&self) -> Vec<usize> {
        self.is_ground.iter().enumerate().filter(|(_, &g)| g).map(|(i, _)| i).collect()
    }
    /// Indices of non-ground points.
    pub fn nonground_indices(&self) -> Vec<usize> {
        self.is_ground.iter().enumerate().filter(|(_, &g)| !g).map(|(i, _)| i).collect()
    }
}

/// Splits a LiDAR sweep (sensor frame, z up, sensor at the origin) into ground and non-ground.
///
/// Segmenters may keep adaptive state across sweeps of one sequence; [`reset`](Self::reset)
/// returns them to their initial state.
pub trait GroundSegmenter: Send {
    /// Label every point of a sweep.
    fn segment(&mut self, cloud: &PointCloud) -> Result<GroundLabels>;
    /// Forget adaptive state.
    fn reset(&mut self);
}

/// Whether a stateful segmenter's adaptive state carries over between the sweeps of a
/// sequence. The [`Labeler`](crate::labels::Labeler) honours it by calling
/// [`GroundSegmenter::reset`] before every sweep in [`PerSweep`](Self::PerSweep) mode; a
/// segmenter may also take it at construction (the Patchwork++ plugin does).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SegmenterMode {
    /// Every sweep is segmented by a segmenter in its initial state (`reset()` before each).
    #[default]
    PerSweep,
    /// Adaptive state (e.g. Patchwork++'s A-GLE thresholds and sensor-height estimate) persists
    /// across sweeps of a sequence.
    Sequential,
}
