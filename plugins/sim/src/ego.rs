//! Ego motion: a speed profile along the route, the true 6-DoF pose (pitch and roll from the
//! road surface under the wheels) sampled at 100 Hz, and a noisy odometry track.
//!
//! Speed: the driver aims for the preset's cruise speed, modulated slowly (±10 % over ~150 m),
//! capped by the lateral acceleration allowed in the curve ahead (v ≤ √(a_lat/κ), looking
//! 25 m ahead) and by `max_speed_mps`; acceleration and braking are limited. Odometry noise is
//! a random walk in position and yaw (σ·√dt per step), the error model of wheel/IMU dead
//! reckoning; set both σ to zero for exact odometry.
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use radar_ogm::odometry::{interpolate, OdometryTrack};

use crate::error::SimError;
use crate::scene::{Path, Terrain};

/// Wheelbase used for pitch, m.
pub const WHEELBASE_M: f64 = 2.8;
/// Track width used for roll, m.
pub const TRACK_M: f64 = 1.6;

/// Ego-motion parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EgoParams {
    /// Cruise speed, m/s; `None` = the preset's.
    pub cruise_mps: Option<f64>,
    /// Hard speed cap, m/s (0 < v ≤ 15 in the presets' spirit; the radar limit is checked by
    /// the source).
    pub max_speed_mps: f64,
    /// Maximum acceleration, m/s².
    pub max_accel_mps2: f64,
    /// Maximum braking deceleration, m/s².
    pub max_decel_mps2: f64,
    /// Maximum lateral acceleration in curves, m/s².
    pub max_lateral_accel_mps2: f64,
    /// Initial speed as a fraction of the cruise speed, 0–1.
    pub initial_speed_fraction: f64,
    /// Arc length along the route where the ego starts, m.
    pub start_s_m: f64,
}

impl Default for EgoParams {
    fn default() -> Self {
        EgoParams {
            cruise_mps: None,
            max_speed_mps: 15.0,
            max_accel_mps2: 1.5,
            max_decel_mps2: 2.5,
            max_lateral_accel_mps2: 2.0,
            initial_speed_fraction: 0.6,
            start_s_m: 10.0,
        }
    }
}

impl EgoParams {
    /// Check the values.
    pub fn validate(&self) -> Result<(), SimError> {
        let pos = |field: &str, v: f64| radar_ogm::check::positive(field, v).map(drop);
        pos("ego.max_speed_mps", self.max_speed_mps)?;
        pos("ego.max_accel_mps2", self.max_accel_mps2)?;
        pos("ego.max_decel_mps2", self.max_decel_mps2)?;
        pos("ego.max_lateral_accel_mps2", self.max_lateral_accel_mps2)?;
        if let Some(c) = self.cruise_mps {
            pos("ego.cruise_mps", c)?;
        }
        if !(0.0..=1.0).contains(&self.initial_speed_fraction) {
            return Err(SimError::config(
                "ego.initial_speed_fraction",
                format!("must be in 0..1, got {}", self.initial_speed_fraction),
            ));
        }
        radar_ogm::check::non_negative("ego.start_s_m", self.start_s_m)?;
        Ok(())
    }
}

/// Odometry noise (random walk per √s) and rate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OdometryNoise {
    /// Odometry rate, Hz.
    pub rate_hz: f64,
    /// Position random walk, m/√s (each horizontal axis).
    pub position_sigma_m_per_sqrt_s: f64,
    /// Yaw random walk, rad/√s.
    pub yaw_sigma_rad_per_sqrt_s: f64,
}

impl Default for OdometryNoise {
    fn default() -> Self {
        OdometryNoise { rate_hz: 100.0, position_sigma_m_per_sqrt_s: 0.01, yaw_sigma_rad_per_sqrt_s: 0.001 }
    }
}

impl OdometryNoise {
    /// Check the values.
    pub fn validate(&self) -> Result<(), SimError> {
        if !(self.rate_hz.is_finite() && self.rate_hz >= 10.0 && self.rate_hz <= 1000.0) {
            return Err(SimError::config("odometry.rate_hz", format!("must be in 10..1000 Hz, got {}", self.rate_hz)));
        }
        for (f, v) in [
            ("odometry.position_sigma_m_per_sqrt_s", self.position_sigma_m_per_sqrt_s),
            ("odometry.yaw_sigma_rad_per_sqrt_s", self.yaw_sigma_rad_per_sqrt_s),
        ] {
            radar_ogm::check::non_negative(f, v)?;
        }
        Ok(())
    }
}

/// The ego vehicle's true kinematic state at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EgoState {
    /// World ← vehicle (origin on the ground under the rear axle, x forward, y left, z up).
    pub pose: Isometry3<f64>,
    /// Velocity of the vehicle origin, world frame, m/s.
    pub velocity: Vector3<f64>,
    /// Yaw rate, rad/s (positive = turning left).
    pub yaw_rate: f64,
    /// Speed, m/s.
    pub speed: f64,
}

impl EgoState {
    /// World velocity of a point fixed to the vehicle at `offset` (vehicle frame), m/s:
    /// v + ω × r with ω about the world vertical.
    pub fn point_velocity(&self, offset: &Vector3<f64>) -> Vector3<f64> {
        let r = self.pose.rotation * offset;
        self.velocity + Vector3::new(0.0, 0.0, self.yaw_rate).cross(&r)
    }
}

/// The ego trajectory sampled at the odometry rate.
#[derive(Clone, Debug)]
pub struct EgoTrajectory {
    times: Vec<f64>,
    arc: Vec<f64>,
    speeds: Vec<f64>,
    yaw_rates: Vec<f64>,
    poses: Vec<Isometry3<f64>>,
}

/// Comfortable braking for stop lines, m/s².
const STOP_DECEL_MPS2: f64 = 2.0;

impl EgoTrajectory {
    /// Drive the route for `duration_s` seconds.
    pub fn simulate(
        route: &Path,
        terrain: &Terrain,
        cruise_mps: f64,
        params: &EgoParams,
        rate_hz: f64,
        duration_s: f64,
        phase: f64,
    ) -> Result<EgoTrajectory, SimError> {
        Self::simulate_with_stops(route, terrain, cruise_mps, params, rate_hz, duration_s, phase, &[], 0.0)
    }

    /// As [`simulate`](Self::simulate), halting at stop lines: `stops` are (arc length of the
    /// line along `route`, m; wait, s), in any order, and `front_m` is how far the front
    /// bumper is ahead of the vehicle origin, m. The ego brakes (at most `max_decel_mps2`) so
    /// that its bumper halts at the line, waits, then drives on. A line it cannot stop for
    /// any more (already within braking distance at `max_decel_mps2`, or behind it) is passed.
    #[allow(clippy::too_many_arguments)]
    pub fn simulate_with_stops(
        route: &Path,
        terrain: &Terrain,
        cruise_mps: f64,
        params: &EgoParams,
        rate_hz: f64,
        duration_s: f64,
        phase: f64,
        stops: &[(f64, f64)],
        front_m: f64,
    ) -> Result<EgoTrajectory, SimError> {
        let mut stops: Vec<(f64, f64)> = stops.iter().map(|&(s, w)| (s - front_m, w)).collect();
        stops.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut next_stop = 0usize;
        let mut waited = 0.0f64;
        params.validate()?;
        let cruise = params.cruise_mps.unwrap_or(cruise_mps).min(params.max_speed_mps);
        let dt = 1.0 / rate_hz;
        let n = (duration_s * rate_hz).ceil() as usize + 2;
        let mut s = params.start_s_m;
        let mut v = cruise * params.initial_speed_fraction;
        let (mut times, mut arc, mut speeds, mut yaw_rates, mut poses) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for i in 0..n {
            let t = i as f64 * dt;
            let p = route.at(s);
            times.push(t);
            arc.push(s);
            speeds.push(v);
            yaw_rates.push(v * p.curvature);
            poses.push(pose_on_route(route, terrain, s));
            // Target speed: slow modulation, curve limit looking ahead.
            let mut target = cruise * (1.0 + 0.1 * (2.0 * std::f64::consts::PI * s / 150.0 + phase).sin());
            let mut k = 0.0f64;
            let mut ahead = 0.0;
            while ahead <= 25.0 {
                k = k.max(route.at(s + ahead).curvature.abs());
                ahead += 2.5;
            }
            if k > 1e-6 {
                target = target.min((params.max_lateral_accel_mps2 / k).sqrt());
            }
            target = target.min(params.max_speed_mps);
            let mut a = ((target - v) / 1.5).clamp(-params.max_decel_mps2, params.max_accel_mps2);
            let mut hold = false;
            while let Some(&(line, wait)) = stops.get(next_stop) {
                let dist = line - s;
                if dist < -0.5 || (dist > 0.3 && v * v / (2.0 * dist) > params.max_decel_mps2 && waited == 0.0) {
                    // Behind us, or too close to stop for: drive on.
                    next_stop += 1;
                    continue;
                }
                if dist <= 0.3 && v < 0.5 {
                    // At the line: stand still for the wait.
                    waited += dt;
                    hold = true;
                    if waited >= wait {
                        next_stop += 1;
                        waited = 0.0;
                        hold = false;
                    }
                } else if dist > 0.0 {
                    // Brake so as to halt at the line once a comfortable 2 m/s² would not wait.
                    let need = v * v / (2.0 * (dist - 0.2).max(0.05));
                    if need > 0.8 * STOP_DECEL_MPS2.min(params.max_decel_mps2) {
                        a = -need.min(params.max_decel_mps2);
                    }
                }
                break;
            }
            if hold {
                v = 0.0;
            } else {
                v = (v + a * dt).max(0.0);
                if v == 0.0 && stops.get(next_stop).is_some_and(|&(line, _)| line - s > 0.3) {
                    // Braked to a halt short of the line: creep on to it.
                    v = 0.5;
                }
            }
            s += v * dt;
            if s > route.length() - 1.0 {
                return Err(SimError::config(
                    "scene.route_length_m",
                    format!("the route ({:.0} m) ends before {duration_s:.1} s of driving", route.length()),
                ));
            }
        }
        Ok(EgoTrajectory { times, arc, speeds, yaw_rates, poses })
    }

    /// Sample times, s.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// True poses at the sample times.
    pub fn poses(&self) -> &[Isometry3<f64>] {
        &self.poses
    }

    /// Arc lengths along the route at the sample times, m.
    pub fn arc_lengths(&self) -> &[f64] {
        &self.arc
    }

    /// (first, last) sample time.
    pub fn span(&self) -> (f64, f64) {
        (self.times[0], self.times[self.times.len() - 1])
    }

    /// True state at time `t` (interpolated; clamped to the span).
    pub fn state_at(&self, t: f64) -> EgoState {
        let (t0, t1) = self.span();
        let t = t.clamp(t0, t1);
        let dt = self.times[1] - self.times[0];
        let i = (((t - t0) / dt).floor() as usize).min(self.times.len() - 2);
        let u = ((t - self.times[i]) / dt).clamp(0.0, 1.0);
        let pose = interpolate(&self.poses[i], &self.poses[i + 1], u);
        let speed = self.speeds[i] + u * (self.speeds[i + 1] - self.speeds[i]);
        let yaw_rate = self.yaw_rates[i] + u * (self.yaw_rates[i + 1] - self.yaw_rates[i]);
        let velocity = pose.rotation * Vector3::new(speed, 0.0, 0.0);
        EgoState { pose, velocity, yaw_rate, speed }
    }

    /// Odometry track with a random-walk error in (x, y, yaw).
    pub fn odometry(&self, noise: &OdometryNoise, rng: &mut impl Rng) -> Result<OdometryTrack, SimError> {
        let dt = self.times[1] - self.times[0];
        let sp = noise.position_sigma_m_per_sqrt_s * dt.sqrt();
        let sy = noise.yaw_sigma_rad_per_sqrt_s * dt.sqrt();
        let np = Normal::new(0.0, sp.max(1e-300)).map_err(|e| SimError::config("odometry", e.to_string()))?;
        let ny = Normal::new(0.0, sy.max(1e-300)).map_err(|e| SimError::config("odometry", e.to_string()))?;
        let (mut ex, mut ey, mut eyaw) = (0.0, 0.0, 0.0);
        let mut poses = Vec::with_capacity(self.poses.len());
        for p in &self.poses {
            let t = p.translation.vector + Vector3::new(ex, ey, 0.0);
            let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), eyaw) * p.rotation;
            poses.push(Isometry3::from_parts(Translation3::from(t), r));
            if sp > 0.0 {
                ex += np.sample(rng);
                ey += np.sample(rng);
            }
            if sy > 0.0 {
                eyaw += ny.sample(rng);
            }
        }
        Ok(OdometryTrack::new(self.times.clone(), poses)?)
    }
}

/// True pose of a vehicle whose rear axle is at arc length `s`: yaw from the route, pitch and
/// roll from the terrain under the four wheels.
pub fn pose_on_route(route: &Path, terrain: &Terrain, s: f64) -> Isometry3<f64> {
    let p = route.at(s);
    let (sn, cs) = p.heading.sin_cos();
    let at = |fwd: f64, left: f64| {
        let x = p.position[0] + fwd * cs - left * sn;
        let y = p.position[1] + fwd * sn + left * cs;
        terrain.height(x, y)
    };
    let (rl, rr) = (at(0.0, 0.5 * TRACK_M), at(0.0, -0.5 * TRACK_M));
    let (fl, fr) = (at(WHEELBASE_M, 0.5 * TRACK_M), at(WHEELBASE_M, -0.5 * TRACK_M));
    let pitch = -(((fl + fr) - (rl + rr)) * 0.5 / WHEELBASE_M).atan();
    let roll = (((fl + rl) - (fr + rr)) * 0.5 / TRACK_M).atan();
    let rot = UnitQuaternion::from_euler_angles(roll, pitch, p.heading);
    Isometry3::from_parts(Translation3::new(p.position[0], p.position[1], 0.5 * (rl + rr)), rot)
}
