//! Radar-frame alignment and spatial filtering: extrinsic transform, field-of-view crop,
//! ego-vehicle box removal. The same operations apply to the ground and the non-ground set.
#![allow(
    clippy::indexing_slicing,
    reason = "the spatial hash's cell index is computed from clamped coordinates over the grid it allocated"
)]

use nalgebra::{Isometry3, Point3};

use super::params::{EgoBox, FovParams};
use crate::geometry::PolarGeometry;

/// Transform the points of `indices` (rows of a LiDAR sweep, LiDAR frame) into the radar frame
/// with `radar_from_lidar`, appending (x, y, z) in metres to `out`.
pub fn to_radar_frame(
    points: &[[f32; 4]],
    indices: impl IntoIterator<Item = usize>,
    radar_from_lidar: &Isometry3<f64>,
    out: &mut Vec<[f32; 3]>,
) {
    // The rotation as a matrix once: a quaternion rotation per point costs twice as much.
    let m = radar_from_lidar.rotation.to_rotation_matrix().into_inner();
    let t = radar_from_lidar.translation.vector;
    for i in indices {
        let p = points[i];
        let q = m * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64).coords + t;
        out.push([q.x as f32, q.y as f32, q.z as f32]);
    }
}

/// The radar field of view: slant range in [0, max], azimuth atan2(y, x) within the
/// geometry's limits, optionally |elevation| ≤ max.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldOfView {
    /// Maximum slant range, m.
    pub max_range_m: f64,
    /// Azimuth limits [min, max], rad.
    pub azimuth_limits_rad: (f64, f64),
    /// Maximum |elevation|, rad (π/2 = none).
    pub max_elevation_rad: f64,
    /// tan of the azimuth limits (both inside (−π/2, π/2)), for an atan2-free test.
    tan_limits: Option<(f64, f64)>,
}

impl FieldOfView {
    /// The field of view of a geometry: the outer edge of the last range bin (unless
    /// `params.max_range_m` narrows it) and the grid's azimuth limits.
    pub fn new(geometry: &PolarGeometry, params: &FovParams) -> Self {
        let r = geometry.range_centres();
        let last_edge = match r.len() {
            0 => 0.0,
            1 => r[0] + 0.5 * geometry.range_bin_m(),
            n => r[n - 1] + 0.5 * (r[n - 1] - r[n - 2]),
        };
        let limits = geometry.azimuth_limits();
        let half = std::f64::consts::FRAC_PI_2;
        let tan_limits = (limits.0 > -half && limits.1 < half).then(|| (limits.0.tan(), limits.1.tan()));
        FieldOfView {
            max_range_m: params.max_range_m.map_or(last_edge, |m| m.min(last_edge)),
            azimuth_limits_rad: limits,
            tan_limits,
            max_elevation_rad: params.max_elevation_deg.map_or(std::f64::consts::FRAC_PI_2, f64::to_radians),
        }
    }

    /// Whether a radar-frame point (m) is inside.
    #[inline]
    pub fn contains(&self, p: &[f32; 3]) -> bool {
        let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
        let r = (x * x + y * y + z * z).sqrt();
        if r.is_nan() || r > self.max_range_m {
            return false;
        }
        // Inside (−π/2, π/2), min ≤ atan2(y, x) ≤ max ⇔ x > 0 and x·tan(min) ≤ y ≤ x·tan(max)
        // (up to rounding at the very edge; projection re-checks in angle).
        let inside = match self.tan_limits {
            Some((lo, hi)) => x > 0.0 && y >= x * lo && y <= x * hi,
            None => {
                let az = y.atan2(x);
                az >= self.azimuth_limits_rad.0 && az <= self.azimuth_limits_rad.1
            }
        };
        if !inside {
            return false;
        }
        self.max_elevation_rad >= std::f64::consts::FRAC_PI_2
            || (r > 0.0 && (z / r).asin().abs() <= self.max_elevation_rad)
    }
}

/// Keep the points inside the field of view and outside the ego box (in place, order kept).
/// Returns the number of points dropped.
pub fn crop(points: &mut Vec<[f32; 3]>, fov: &FieldOfView, ego: &EgoBox) -> usize {
    let before = points.len();
    points.retain(|p| fov.contains(p) && !ego.contains(p));
    before - points.len()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::labels::params::ExtrinsicParams;

    #[test]
    fn transform_applies_the_yaw() {
        let iso = ExtrinsicParams::default().isometry();
        let mut out = Vec::new();
        to_radar_frame(&[[10.0, 0.0, -1.0, 0.0], [0.0, 0.0, 0.0, 0.0]], [0usize], &iso, &mut out);
        let a = (-7f64).to_radians();
        assert!((out[0][0] as f64 - 10.0 * a.cos()).abs() < 1e-5);
        assert!((out[0][1] as f64 - 10.0 * a.sin()).abs() < 1e-5);
        assert_eq!(out[0][2], -1.0);
        assert_eq!(out.len(), 1);
    }

    #[test]
    fn crop_drops_outside_fov_and_ego() {
        let g = PolarGeometry::radelft();
        let fov = FieldOfView::new(&g, &FovParams::default());
        assert!((fov.max_range_m - 509.5 * 0.100438).abs() < 1e-3, "{}", fov.max_range_m);
        let mut pts = vec![
            [10.0, 0.0, 0.0],  // kept
            [-10.0, 0.0, 0.0], // behind
            [1.0, 10.0, 0.0],  // azimuth 84° > 70.5°
            [60.0, 0.0, 0.0],  // beyond the last bin
            [0.5, 0.1, 0.0],   // ego box
            [20.0, -5.0, 1.0], // kept
        ];
        assert_eq!(crop(&mut pts, &fov, &EgoBox::default()), 4);
        assert_eq!(pts, vec![[10.0, 0.0, 0.0], [20.0, -5.0, 1.0]]);
        let fov = FieldOfView::new(&g, &FovParams { max_range_m: None, max_elevation_deg: Some(15.0) });
        assert!(!fov.contains(&[10.0, 0.0, 5.0]));
        assert!(fov.contains(&[10.0, 0.0, 2.0]));
    }
}
