//! [`SimSource`]: the synthetic world as a [`FrameSource`].
//!
//! Timing: odometry at `odometry.rate_hz` (100 Hz) from t = 0; radar frame k at
//! `radar_time_offset_s + k / frame_rate_hz`; the LiDAR sweep matched to it at that time plus
//! `lidar.time_offset_s` (not identical: as on a real rig the two sensors are not
//! synchronised). Each frame draws its randomness from its own stream (seed, frame index), so
//! frame k is the same whatever was asked before it.
//!
//! Truth for tests and labels: [`SimSource::last_lidar_truth`] (per LiDAR point: ground,
//! object or ego body; object id and class; height above the true road surface),
//! [`SimSource::last_scatterers`] (the radar frame's scatterer list),
//! [`SimSource::true_vehicle_pose`] (noise-free poses; the odometry track is noisy).

use nalgebra::Isometry3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use radar_ogm::adc::AdcFrame;
use radar_ogm::cube::RdaCube;
use radar_ogm::geometry::{PolarGeometry, SensorConfig};
use radar_ogm::odometry::OdometryTrack;
use radar_ogm::source::{FrameSource, SensorFrame};

use crate::config::{RadarLevel, SimConfig};
use crate::ego::{EgoState, EgoTrajectory};
use crate::error::SimError;
use crate::extract::{ExtractStats, Extractor};
use crate::lidar::{hash3, BeamModel, EgoBody, Lidar, PointTruth};
use crate::radar::RadarModel;
use crate::scatterer::Scatterer;
use crate::scene::presets::{generate, SceneParams};
use crate::scene::Scene;

/// The simulator.
#[derive(Debug)]
pub struct SimSource {
    config: SimConfig,
    name: String,
    sensor: SensorConfig,
    geometry: PolarGeometry,
    scene: Scene,
    trajectory: EgoTrajectory,
    odometry: OdometryTrack,
    radar: RadarModel,
    lidar: Option<Lidar>,
    extractor: Extractor,
    radar_extrinsic: Isometry3<f64>,
    lidar_extrinsic: Isometry3<f64>,
    next: usize,
    scatterers: Vec<Scatterer>,
    stats: ExtractStats,
    lidar_valid: bool,
}

impl SimSource {
    /// Validate the configuration, generate the scene, drive the route and build the sensor
    /// models.
    pub fn new(config: SimConfig) -> Result<SimSource, SimError> {
        config.validate()?;
        let sensor = config.sensor()?;
        let radar = RadarModel::new(sensor.clone(), config.radar.clone())?;
        let geometry = radar.geometry().clone();
        let last_frame_t = config.radar_time_offset_s + (config.frames - 1) as f64 / config.frame_rate_hz;
        let duration = last_frame_t + config.lidar.time_offset_s.abs() + 0.2;
        // The route must outlast the drive plus the sensors' look-ahead.
        let preset_cruise = 15.0f64;
        let v_max = config.ego.max_speed_mps.min(config.ego.cruise_mps.unwrap_or(preset_cruise) * 1.2);
        let route_length = (config.ego.start_s_m + v_max * duration * 1.1 + 160.0).max(config.scene.route_length_m);
        let scene_params = SceneParams { route_length_m: route_length.min(20_000.0), ..config.scene.clone() };
        let scene = generate(config.preset, config.seed, &scene_params)?;
        let phase = (config.seed % 1000) as f64 * 0.0063;
        let trajectory = EgoTrajectory::simulate_with_stops(
            &scene.ego_route,
            &scene.terrain,
            scene.ego_cruise_mps,
            &config.ego,
            config.odometry.rate_hz,
            duration,
            phase,
            &scene.ego_stops,
            config.radar_mount.position_m[0] + 0.05,
        )?;
        // Road users yield to the ego: none drives through its body (1.5 m ahead and behind,
        // 0.3 m to the sides of the box from 1 m behind the rear axle to the front bumper).
        let mut scene = scene;
        let step = (trajectory.times().len() / 400).max(1);
        let samples: Vec<_> =
            trajectory.times().iter().zip(trajectory.poses()).step_by(step).map(|(t, p)| (*t, *p)).collect();
        let bumper = config.radar_mount.position_m[0] + 0.05;
        scene.keep_clear_of_ego(&samples, ([-1.0, bumper], [-0.95, 0.95]), (1.5, 0.3));
        let mut odo_rng = ChaCha8Rng::seed_from_u64(hash3(config.seed, 0x0D0, 0));
        let odometry = trajectory.odometry(&config.odometry, &mut odo_rng)?;
        let radar_extrinsic = config.radar_mount.isometry();
        let lidar_extrinsic = config.lidar_mount.isometry();
        let lidar = if config.lidar.enabled {
            let body = EgoBody::rig(&lidar_extrinsic.translation.vector);
            Some(Lidar::new(config.lidar.clone(), BeamModel::ruby_plus(), body)?)
        } else {
            None
        };
        let mut extract = config.extract.clone();
        // Look a little past the last range bin so sidelobes of farther targets enter.
        let max_range = geometry.range_centres().last().copied().unwrap_or(50.0);
        extract.max_range_m = extract.max_range_m.min(max_range + 10.0);
        let extractor = Extractor::new(&scene, extract)?;
        let name = format!("sim-{}-{}-seed{}", config.preset.name(), sensor.name, config.seed);
        Ok(SimSource {
            config,
            name,
            sensor,
            geometry,
            scene,
            trajectory,
            odometry,
            radar,
            lidar,
            extractor,
            radar_extrinsic,
            lidar_extrinsic,
            next: 0,
            scatterers: Vec::new(),
            stats: ExtractStats::default(),
            lidar_valid: false,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }
    /// The sensor.
    pub fn sensor(&self) -> &SensorConfig {
        &self.sensor
    }
    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    /// The true ego trajectory.
    pub fn trajectory(&self) -> &EgoTrajectory {
        &self.trajectory
    }
    /// The radar model.
    pub fn radar_model(&self) -> &RadarModel {
        &self.radar
    }
    /// The scatterer extractor.
    pub fn extractor(&self) -> &Extractor {
        &self.extractor
    }
    /// Radar time of frame `k`, s.
    pub fn frame_time(&self, k: usize) -> f64 {
        self.config.radar_time_offset_s + k as f64 / self.config.frame_rate_hz
    }
    /// LiDAR time of frame `k`, s.
    pub fn lidar_time(&self, k: usize) -> f64 {
        self.frame_time(k) + self.config.lidar.time_offset_s
    }
    /// True vehicle state at time `t`.
    pub fn true_state(&self, t: f64) -> EgoState {
        self.trajectory.state_at(t)
    }
    /// True vehicle pose (world ← vehicle) at time `t`.
    pub fn true_vehicle_pose(&self, t: f64) -> Isometry3<f64> {
        self.trajectory.state_at(t).pose
    }
    /// Scatterers of the last frame (radar frame).
    pub fn last_scatterers(&self) -> &[Scatterer] {
        &self.scatterers
    }
    /// Extraction statistics of the last frame.
    pub fn last_extract_stats(&self) -> ExtractStats {
        self.stats
    }
    /// Truth of the last LiDAR sweep's points (same order as the sweep's points), if the last
    /// frame had a sweep.
    pub fn last_lidar_truth(&self) -> Option<&[PointTruth]> {
        match (&self.lidar, self.lidar_valid) {
            (Some(l), true) => Some(l.truth()),
            _ => None,
        }
    }
    /// Points of the last LiDAR sweep (LiDAR frame), if any.
    pub fn last_lidar_points(&self) -> Option<&[[f32; 4]]> {
        match (&self.lidar, self.lidar_valid) {
            (Some(l), true) => Some(l.points()),
            _ => None,
        }
    }

    /// Frame `k`'s scatterers only (no radar synthesis, no LiDAR); for statistics and tests.
    pub fn scatterers_at(&mut self, k: usize) -> &[Scatterer] {
        let t = self.frame_time(k);
        let mut rng = ChaCha8Rng::seed_from_u64(hash3(self.config.seed, k as u64, 0x5CA7));
        let snap = self.scene.snapshot(t);
        let ego = self.trajectory.state_at(t);
        self.stats =
            self.extractor.extract(&self.scene, &snap, &ego, &self.radar_extrinsic, &mut rng, &mut self.scatterers);
        &self.scatterers
    }

    /// Frame `k`'s LiDAR sweep only (points and truth in [`SimSource::last_lidar_points`] /
    /// [`SimSource::last_lidar_truth`]). `None` when the LiDAR is disabled.
    pub fn lidar_at(&mut self, k: usize) -> Option<(&[[f32; 4]], &[PointTruth])> {
        let t = self.lidar_time(k);
        let seed = hash3(self.config.seed, k as u64, 0x11DA);
        let lidar = self.lidar.as_mut()?;
        let snap = self.scene.snapshot(t);
        let pose = self.trajectory.state_at(t).pose;
        lidar.sweep(&snap.caster(&self.scene.terrain), &pose, &self.lidar_extrinsic, seed);
        self.lidar_valid = true;
        Some((lidar.points(), lidar.truth()))
    }

    /// Synthesize frame `k` into caller-owned buffers: the cube (or ADC frame) and, when the
    /// LiDAR is enabled, the sweep (see [`SimSource::last_lidar_points`]).
    pub fn render_frame(
        &mut self,
        k: usize,
        cube: Option<&mut RdaCube>,
        adc: Option<&mut AdcFrame>,
    ) -> Result<(), SimError> {
        self.scatterers_at(k);
        let noise_seed = self.config.noise_seed.unwrap_or(self.config.seed);
        let mut rng = ChaCha8Rng::seed_from_u64(hash3(noise_seed, k as u64, 0x4ADA));
        if let Some(c) = cube {
            self.radar.synthesize_cube(&self.scatterers, &mut rng, c)?;
        }
        if let Some(a) = adc {
            self.radar.synthesize_adc(&self.scatterers, &mut rng, a)?;
        }
        self.lidar_valid = false;
        if self.lidar.is_some() {
            self.lidar_at(k);
        }
        Ok(())
    }
}

impl FrameSource for SimSource {
    fn name(&self) -> &str {
        &self.name
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn next_frame_into(&mut self, frame: &mut SensorFrame) -> radar_ogm::Result<bool> {
        if self.next >= self.config.frames {
            return Ok(false);
        }
        let k = self.next;
        // Advance first: a frame whose synthesis fails is lost, the next call yields k + 1.
        self.next += 1;
        frame.index = k;
        frame.timestamp = self.frame_time(k);
        match self.config.radar_level {
            RadarLevel::Cube => {
                let cube = frame.radar.reuse_cube(&self.geometry);
                self.render_frame(k, Some(cube), None)?;
            }
            RadarLevel::Adc => {
                let adc = frame.radar.reuse_adc(&self.sensor);
                self.render_frame(k, None, Some(adc))?;
            }
        }
        let lidar_time = self.lidar_time(k);
        match self.last_lidar_points() {
            Some(points) => frame.set_lidar(lidar_time, points)?,
            None => frame.lidar = None,
        }
        Ok(true)
    }
    fn odometry(&self) -> &OdometryTrack {
        &self.odometry
    }
    fn radar_extrinsic(&self) -> Isometry3<f64> {
        self.radar_extrinsic
    }
    fn lidar_extrinsic(&self) -> Isometry3<f64> {
        self.lidar_extrinsic
    }
    fn len_hint(&self) -> Option<usize> {
        Some(self.config.frames)
    }
}
