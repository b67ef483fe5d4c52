//! LiDAR point clouds.

use crate::error::{Error, Result};

/// A LiDAR sweep: points (x, y, z, intensity) in the frame named by the producer (the LiDAR
/// frame for raw sweeps, x forward, y left, z up, metres). Intensity is the sensor's own
/// scale (KITTI: reflectance 0–1); 0 when the source has none.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PointCloud {
    /// The points, `[x, y, z, intensity]`.
    pub points: Vec<[f32; 4]>,
}

impl PointCloud {
    /// Wrap points, rejecting NaN or infinite coordinates (the index of the first offender is
    /// reported).
    pub fn new(points: Vec<[f32; 4]>) -> Result<Self> {
        if let Some((i, p)) = points.iter().enumerate().find(|(_, p)| !p.iter().all(|v| v.is_finite())) {
            return Err(Error::NonFinite {
                what: "LiDAR point".into(),
                location: format!("point {i}"),
                value: p.iter().copied().find(|v| !v.is_finite()).unwrap_or(f32::NAN) as f64,
            });
        }
        Ok(PointCloud { points })
    }
    /// Build from xyz only (intensity 0).
    pub fn from_xyz(xyz: &[[f32; 3]]) -> Result<Self> {
        Self::new(xyz.iter().map(|p| [p[0], p[1], p[2], 0.0]).collect())
    }
    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }
    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
    /// Apply a rigid transform to every point (intensity kept).
    pub fn transformed(&self, t: &nalgebra::Isometry3<f64>) -> PointCloud {
        PointCloud {
            points: self
                .points
                .iter()
                .map(|p| {
                    let q = t * nalgebra::Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                    [q.x as f32, q.y as f32, q.z as f32, p[3]]
                })
                .collect(),
        }
    }
}
