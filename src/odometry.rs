//! Timestamped vehicle poses and interpolation.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};

use crate::error::{Error, Result};

/// A track of timestamped vehicle poses (world ← vehicle), strictly increasing in time.
///
/// Times are f64 seconds. Interpolation: lerp for translation, slerp for rotation.
#[derive(Clone, Debug, PartialEq)]
pub struct OdometryTrack {
    times: Vec<f64>,
    poses: Vec<Isometry3<f64>>,
}

#[allow(
    clippy::indexing_slicing,
    reason = "the constructor is the only way to build a track and guarantees ≥ 1 pose and one \
              time per pose (private fields), so times[0], times[len − 1] and the bracket \
              [i − 1, i] with 1 ≤ i < len are in bounds"
)]
impl OdometryTrack {
    /// Build a track; errors on an empty track, unequal lengths, non-finite values or
    /// timestamps that are not strictly increasing.
    pub fn new(times: Vec<f64>, poses: Vec<Isometry3<f64>>) -> Result<Self> {
        if times.is_empty() {
            return Err(Error::EmptyTrack);
        }
        if times.len() != poses.len() {
            return Err(Error::shape(
                "odometry track",
                format!("{} poses (one per timestamp)", times.len()),
                poses.len(),
            ));
        }
        for (i, p) in poses.iter().enumerate() {
            let v = p.translation.vector;
            let q = p.rotation.coords;
            if !(v.iter().chain(q.iter()).all(|x| x.is_finite())) {
                return Err(Error::NonFinite {
                    what: "odometry pose".into(),
                    location: format!("pose {i}"),
                    value: f64::NAN,
                });
            }
        }
        if let Some(i) = times.iter().position(|t| !t.is_finite()) {
            return Err(Error::NonFinite {
                what: "odometry timestamp".into(),
                location: format!("index {i}"),
                value: times[i],
            });
        }
        for i in 1..times.len() {
            if times[i] <= times[i - 1] {
                return Err(Error::NonMonotonicTime {
                    what: "odometry track".into(),
                    index: i,
                    previous: times[i - 1],
                    next: times[i],
                });
            }
        }
        Ok(OdometryTrack { times, poses })
    }

    /// Number of poses.
    pub fn len(&self) -> usize {
        self.times.len()
    }
    /// Never true (an empty track cannot be built); present for API symmetry.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }
    /// Timestamps, s.
    pub fn times(&self) -> &[f64] {
        &self.times
    }
    /// Poses (world ← vehicle).
    pub fn poses(&self) -> &[Isometry3<f64>] {
        &self.poses
    }
    /// (first, last) time, s.
    pub fn span(&self) -> (f64, f64) {
        (self.times[0], self.times[self.times.len() - 1])
    }
    /// Whether `t` lies inside the track (bounds included).
    pub fn contains(&self, t: f64) -> bool {
        let (a, b) = self.span();
        t >= a && t <= b
    }

    /// Vehicle pose (world ← vehicle) at time `t`, interpolated between the bracketing poses.
    /// A typed error outside the track.
    pub fn pose_at(&self, t: f64) -> Result<Isometry3<f64>> {
        let (start, end) = self.span();
        if !(t >= start && t <= end) {
            return Err(Error::TimeOutOfRange { time: t, start, end });
        }
        // First index with time > t; the bracket is [i-1, i].
        let i = self.times.partition_point(|&x| x <= t);
        if i == 0 {
            return Ok(self.poses[0]);
        }
        if i >= self.times.len() {
            return Ok(self.poses[self.times.len() - 1]);
        }
        let (t0, t1) = (self.times[i - 1], self.times[i]);
        let s = (t - t0) / (t1 - t0);
        Ok(interpolate(&self.poses[i - 1], &self.poses[i], s))
    }

    /// Transform mapping points expressed in the **radar frame at `from`** into the **radar
    /// frame at `to`**, given the radar extrinsic (vehicle ← radar):
    /// T = (P(to)·E)⁻¹ · (P(from)·E).
    pub fn relative_radar_transform(
        &self,
        from: f64,
        to: f64,
        radar_extrinsic: &Isometry3<f64>,
    ) -> Result<Isometry3<f64>> {
        let world_from = self.pose_at(from)? * radar_extrinsic;
        let world_to = self.pose_at(to)? * radar_extrinsic;
        Ok(world_to.inverse() * world_from)
    }

    /// The largest time gap between consecutive poses, s (0 for a one-pose track).
    pub fn max_gap(&self) -> f64 {
        self.times.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max)
    }
}

/// Interpolate between two poses: lerp of translation, slerp of rotation, s ∈ [0, 1].
pub fn interpolate(a: &Isometry3<f64>, b: &Isometry3<f64>, s: f64) -> Isometry3<f64> {
    let t = a.translation.vector.lerp(&b.translation.vector, s);
    let r: UnitQuaternion<f64> = a.rotation.try_slerp(&b.rotation, s, 1e-12).unwrap_or(a.rotation);
    Isometry3::from_parts(Translation3::from(t), r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn yaw(x: f64, y: f64, yaw: f64) -> Isometry3<f64> {
        Isometry3::new(Vector3::new(x, y, 0.0), Vector3::new(0.0, 0.0, yaw))
    }

    #[test]
    fn interpolates_and_rejects_outside() {
        let tr = OdometryTrack::new(vec![0.0, 1.0], vec![yaw(0.0, 0.0, 0.0), yaw(2.0, 0.0, 0.4)]).unwrap();
        let p = tr.pose_at(0.5).unwrap();
        assert!((p.translation.x - 1.0).abs() < 1e-12);
        assert!((p.rotation.angle() - 0.2).abs() < 1e-12);
        assert!(matches!(tr.pose_at(1.5), Err(Error::TimeOutOfRange { .. })));
        assert!(matches!(OdometryTrack::new(vec![], vec![]), Err(Error::EmptyTrack)));
        assert!(matches!(
            OdometryTrack::new(vec![0.0, 0.0], vec![yaw(0.0, 0.0, 0.0); 2]),
            Err(Error::NonMonotonicTime { index: 1, .. })
        ));
    }

    #[test]
    fn relative_transform_moves_static_points_backwards() {
        // Vehicle drives 1 m forward; a static point 10 m ahead at `from` is 9 m ahead at `to`.
        let tr = OdometryTrack::new(vec![0.0, 1.0], vec![yaw(0.0, 0.0, 0.0), yaw(1.0, 0.0, 0.0)]).unwrap();
        let ext = Isometry3::translation(3.0, 0.0, 0.5);
        let t = tr.relative_radar_transform(0.0, 1.0, &ext).unwrap();
        let p = t * nalgebra::Point3::new(10.0, 0.0, 0.0);
        assert!((p.x - 9.0).abs() < 1e-12 && p.y.abs() < 1e-12);
    }
}
