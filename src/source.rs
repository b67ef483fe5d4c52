//! [`FrameSource`]: where sensor frames come from (the simulator, the RaDelft reader).

use nalgebra::Isometry3;

use crate::adc::AdcFrame;
use crate::cube::RdaCube;
use crate::error::Result;
use crate::geometry::PolarGeometry;
use crate::odometry::OdometryTrack;
use crate::pointcloud::PointCloud;

/// The radar part of a frame: raw ADC samples (run a [`RadarFrontend`](crate::RadarFrontend))
/// or a ready cube.
#[derive(Clone, Debug)]
pub enum RadarData {
    /// Raw ADC samples.
    Adc(AdcFrame),
    /// A processed cube.
    Cube(RdaCube),
}

/// A LiDAR sweep with its own timestamp (not necessarily the radar's).
#[derive(Clone, Debug)]
pub struct LidarSweep {
    /// Sweep time, s.
    pub timestamp: f64,
    /// Points in the LiDAR frame.
    pub cloud: PointCloud,
}

/// One frame: the radar measurement at its timestamp and, optionally, the nearest LiDAR sweep.
#[derive(Clone, Debug)]
pub struct SensorFrame {
    /// Frame index within the sequence, 0-based.
    pub index: usize,
    /// Radar timestamp, s.
    pub timestamp: f64,
    /// Radar data.
    pub radar: RadarData,
    /// The LiDAR sweep matched to this frame, if any.
    pub lidar: Option<LidarSweep>,
}

/// A time-ordered sequence of sensor frames with its odometry and extrinsics.
pub trait FrameSource {
    /// Sequence (scene) name.
    fn name(&self) -> &str;
    /// The radar grid of the cubes this source yields (or that its ADC frames produce).
    fn geometry(&self) -> &PolarGeometry;
    /// The next frame, `Ok(None)` at the end. Frames come in strictly increasing time.
    fn next_frame(&mut self) -> Result<Option<SensorFrame>>;
    /// The odometry track (vehicle poses in a world frame) covering the frames.
    fn odometry(&self) -> &OdometryTrack;
    /// Radar extrinsic: vehicle ← radar.
    fn radar_extrinsic(&self) -> Isometry3<f64>;
    /// LiDAR extrinsic: vehicle ← LiDAR.
    fn lidar_extrinsic(&self) -> Isometry3<f64>;
    /// Number of frames, if known.
    fn len_hint(&self) -> Option<usize> {
        None
    }
}
