//! [`FrameSource`]: where sensor frames come from (the simulator, the RaDelft reader).

use nalgebra::Isometry3;

use crate::adc::AdcFrame;
use crate::cube::RdaCube;
use crate::error::{Error, Result};
use crate::geometry::{PolarGeometry, SensorConfig};
use crate::odometry::OdometryTrack;
use crate::pointcloud::PointCloud;

/// The radar part of a frame: raw ADC samples (run a [`RadarFrontend`](crate::RadarFrontend))
/// or a ready cube.
#[derive(Clone, Debug, PartialEq)]
pub enum RadarData {
    /// Raw ADC samples.
    Adc(AdcFrame),
    /// A processed cube.
    Cube(RdaCube),
}

impl RadarData {
    /// The cube buffer for `geometry`, for a source filling a caller's frame: the cube already
    /// held when it has the geometry's shape (contents unspecified — overwrite every value),
    /// otherwise a new zero cube replaces whatever was held (an ADC frame, a cube of another
    /// shape).
    pub fn reuse_cube(&mut self, geometry: &PolarGeometry) -> &mut RdaCube {
        if let RadarData::Adc(_) = self {
            *self = RadarData::Cube(RdaCube::default());
        }
        match self {
            RadarData::Cube(cube) => {
                if cube.dim() != geometry.cube_shape() {
                    *cube = RdaCube::zeros(geometry);
                }
                cube
            }
            // Replaced just above; the recursive call takes the first arm.
            RadarData::Adc(_) => self.reuse_cube(geometry),
        }
    }

    /// The ADC buffer for `sensor`, like [`reuse_cube`](Self::reuse_cube): the frame already held
    /// when it has the sensor's (samples, loops, channels) shape, otherwise a new zero frame.
    pub fn reuse_adc(&mut self, sensor: &SensorConfig) -> &mut AdcFrame {
        if let RadarData::Cube(_) = self {
            *self = RadarData::Adc(AdcFrame { data: ndarray::Array3::zeros((0, 0, 0)) });
        }
        match self {
            RadarData::Adc(frame) => {
                if frame.dim() != (sensor.samples_per_chirp, sensor.chirp_loops, sensor.virtual_channels()) {
                    *frame = AdcFrame::zeros(sensor);
                }
                frame
            }
            // Replaced just above; the recursive call takes the first arm.
            RadarData::Cube(_) => self.reuse_adc(sensor),
        }
    }

    /// `"cube"` or `"adc"`.
    pub fn kind(&self) -> &'static str {
        match self {
            RadarData::Adc(_) => "adc",
            RadarData::Cube(_) => "cube",
        }
    }
}

/// A LiDAR sweep with its own timestamp (not necessarily the radar's).
#[derive(Clone, Debug, PartialEq)]
pub struct LidarSweep {
    /// Sweep time, s.
    pub timestamp: f64,
    /// Points in the LiDAR frame.
    pub cloud: PointCloud,
}

/// One frame: the radar measurement at its timestamp and, optionally, the nearest LiDAR sweep.
#[derive(Clone, Debug, PartialEq)]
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

impl SensorFrame {
    /// An empty frame buffer for [`FrameSource::next_frame_into`]: index 0, NaN time, an empty
    /// (0 × 0 × 0) cube, no sweep. Allocates nothing; the source sizes the radar buffer on its
    /// first frame and reuses it after that.
    pub fn empty() -> Self {
        SensorFrame { index: 0, timestamp: f64::NAN, radar: RadarData::Cube(RdaCube::default()), lidar: None }
    }

    /// Store a LiDAR sweep in this frame, reusing the point buffer of the sweep already held.
    /// Errors (and stores no sweep) if a point has a NaN or infinite coordinate.
    pub fn set_lidar(&mut self, timestamp: f64, points: &[[f32; 4]]) -> Result<()> {
        if let Some((i, p)) = points.iter().enumerate().find(|(_, p)| !p.iter().all(|v| v.is_finite())) {
            self.lidar = None;
            return Err(Error::NonFinite {
                what: "LiDAR point".into(),
                location: format!("frame {}, point {i}", self.index),
                value: p.iter().copied().find(|v| !v.is_finite()).unwrap_or(f32::NAN) as f64,
            });
        }
        let sweep = self.lidar.get_or_insert_with(|| LidarSweep { timestamp, cloud: PointCloud::default() });
        sweep.timestamp = timestamp;
        sweep.cloud.points.clear();
        sweep.cloud.points.extend_from_slice(points);
        Ok(())
    }
}

impl Default for SensorFrame {
    fn default() -> Self {
        SensorFrame::empty()
    }
}

/// A time-ordered sequence of sensor frames with its odometry and extrinsics.
///
/// # The `next_frame_into` contract
///
/// [`next_frame_into`](Self::next_frame_into) is the one required per-frame method; it fills a
/// caller-owned [`SensorFrame`] so that a frame loop reuses one radar buffer (61 MB for a
/// RaDelft cube) instead of allocating one per frame. [`next_frame`](Self::next_frame) is
/// provided: it fills a fresh [`SensorFrame::empty`] and returns it.
///
/// * `Ok(true)`: **every** field of `frame` describes the next frame — index, timestamp, radar
///   data (written into the buffer already held when its variant and shape fit:
///   [`RadarData::reuse_cube`], [`RadarData::reuse_adc`]; replaced otherwise) and the LiDAR
///   sweep (`None` when the frame has none: a stale sweep must be cleared;
///   [`SensorFrame::set_lidar`] reuses the point buffer).
/// * `Ok(false)`: the sequence has ended; `frame` is left as it was. The end is sticky: every
///   later call returns `Ok(false)` again.
/// * `Err`: this frame could not be produced (a corrupt cube in a file, a failed synthesis); the
///   source has moved past it, so the next call yields the following frame (or the end), and a
///   caller may count the frame as lost and go on, as the [`Pipeline`](crate::pipeline::Pipeline)
///   does. `frame`'s contents are then unspecified.
/// * Frames come with indices 0, 1, 2, … (a lost frame leaves a gap) at strictly increasing
///   finite timestamps; a cube has the shape of [`geometry`](Self::geometry); the
///   [`odometry`](Self::odometry) covers every frame's timestamp; `len_hint`, when given, is the
///   number of frames the source will try to produce.
///
/// `radar_ogm::testkit::check_source` checks all of this, and `check_sources_agree` that
/// `next_frame_into` on a reused, dirty buffer gives exactly what `next_frame` gives.
pub trait FrameSource {
    /// Sequence (scene) name.
    fn name(&self) -> &str;
    /// The radar grid of the cubes this source yields (or that its ADC frames produce).
    fn geometry(&self) -> &PolarGeometry;
    /// Fill `frame` with the next frame; `Ok(false)` at the end (see the trait docs for the
    /// contract).
    fn next_frame_into(&mut self, frame: &mut SensorFrame) -> Result<bool>;
    /// The next frame in a new [`SensorFrame`], `Ok(None)` at the end (allocates; calls
    /// [`next_frame_into`](Self::next_frame_into)).
    fn next_frame(&mut self) -> Result<Option<SensorFrame>> {
        let mut frame = SensorFrame::empty();
        Ok(self.next_frame_into(&mut frame)?.then_some(frame))
    }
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

impl<T: FrameSource + ?Sized> FrameSource for Box<T> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn geometry(&self) -> &PolarGeometry {
        (**self).geometry()
    }
    fn next_frame_into(&mut self, frame: &mut SensorFrame) -> Result<bool> {
        (**self).next_frame_into(frame)
    }
    fn next_frame(&mut self) -> Result<Option<SensorFrame>> {
        (**self).next_frame()
    }
    fn odometry(&self) -> &OdometryTrack {
        (**self).odometry()
    }
    fn radar_extrinsic(&self) -> Isometry3<f64> {
        (**self).radar_extrinsic()
    }
    fn lidar_extrinsic(&self) -> Isometry3<f64> {
        (**self).lidar_extrinsic()
    }
    fn len_hint(&self) -> Option<usize> {
        (**self).len_hint()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffers_are_reused_when_they_fit_and_replaced_otherwise() {
        let g = PolarGeometry::compact();
        let mut radar = RadarData::Cube(RdaCube::default());
        radar.reuse_cube(&g).view_mut()[[1, 2, 3]] = 7.0;
        let ptr = radar.reuse_cube(&g).as_slice().as_ptr();
        assert_eq!(radar.reuse_cube(&g).view()[[1, 2, 3]], 7.0, "same buffer, kept");
        assert_eq!(radar.reuse_cube(&g).as_slice().as_ptr(), ptr);
        let sensor = SensorConfig::compact();
        assert_eq!(radar.reuse_adc(&sensor).dim(), (sensor.samples_per_chirp, sensor.chirp_loops, 12));
        assert_eq!(radar.kind(), "adc");
        assert_eq!(radar.reuse_cube(&g).dim(), g.cube_shape());

        let mut frame = SensorFrame::empty();
        frame.set_lidar(1.0, &[[1.0, 2.0, 3.0, 0.0]]).unwrap();
        frame.set_lidar(2.0, &[[4.0, 5.0, 6.0, 1.0]]).unwrap();
        let sweep = frame.lidar.as_ref().unwrap();
        assert_eq!((sweep.timestamp, sweep.cloud.points.clone()), (2.0, vec![[4.0, 5.0, 6.0, 1.0]]));
        assert!(frame.set_lidar(3.0, &[[f32::NAN, 0.0, 0.0, 0.0]]).is_err());
        assert!(frame.lidar.is_none(), "a rejected sweep is not kept");
    }
}
