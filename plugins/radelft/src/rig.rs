//! The RaDelft rig: sensor configuration and extrinsics, each number with its source.
//!
//! * Sensor and grid: the core's [`SensorConfig::radelft`] / [`PolarGeometry::radelft`] (TI
//!   MMWCAS cascade, 500 × 128 × 240; radelft.md §0, DESIGN.md §2) — reused, not redefined.
//! * Radar ← LiDAR: a pure yaw, p_radar = Rz(−7°)·p_lidar, no translation (the devkit's
//!   `azimuth_offset = 7`, `x_offset = y_offset = 0` applied by `transform_point_cloud`'s row
//!   vector right-multiplication; radelft.md §8.4). The devkit applies no height offset between
//!   the two, so the LiDAR is taken at the radar's height.
//! * Radar mounting height: 1.8223 m above the road — the constant fallback ground plane
//!   z = −1.8223 m in the radar frame of the thesis' label pipeline (thesis §3.1.2,
//!   `reference/thesis-summary.md`; `radar_ogm::labels::GroundPlaneParams::fallback_height_m`).
//!   The devkit itself states no mounting height.
//! * Vehicle frame: origin on the road under the radar, axes of the radar frame (x forward,
//!   y left, z up), so vehicle ← radar is a translation by the mounting height.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};

use radar_ogm::{PolarGeometry, SensorConfig};

/// Yaw of radar ← LiDAR, degrees (radelft.md §8.4).
pub const RADAR_FROM_LIDAR_YAW_DEG: f64 = -7.0;
/// Radar mounting height above the road, m (thesis §3.1.2 fallback plane).
pub const RADAR_HEIGHT_M: f64 = 1.8223;
/// LiDAR height above the road, m: the radar's (radelft.md §8.4 has no vertical offset).
pub const LIDAR_HEIGHT_M: f64 = RADAR_HEIGHT_M;

/// The RaDelft sensor (the core preset).
pub fn sensor() -> SensorConfig {
    SensorConfig::radelft()
}

/// The RaDelft polar grid (the core preset).
pub fn geometry() -> PolarGeometry {
    PolarGeometry::radelft()
}

/// Radar ← LiDAR: Rz(−7°).
pub fn radar_from_lidar() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_euler_angles(0.0, 0.0, RADAR_FROM_LIDAR_YAW_DEG.to_radians()),
    )
}

/// Vehicle ← radar: the mounting height.
pub fn radar_extrinsic() -> Isometry3<f64> {
    Isometry3::translation(0.0, 0.0, RADAR_HEIGHT_M)
}

/// Vehicle ← LiDAR = (vehicle ← radar)·(radar ← LiDAR).
pub fn lidar_extrinsic() -> Isometry3<f64> {
    radar_extrinsic() * radar_from_lidar()
}
