//! The simulator configuration (serde), validated once by [`SimConfig::validate`].

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use radar_ogm::geometry::SensorConfig;

use crate::ego::{EgoParams, OdometryNoise};
use crate::error::SimError;
use crate::extract::ExtractParams;
use crate::lidar::LidarParams;
use crate::radar::RadarModelParams;
use crate::scene::presets::SceneParams;
use crate::scene::Preset;

/// Which radar data the source yields.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RadarLevel {
    /// Cube-level synthesis (`RadarData::Cube`), the default.
    #[default]
    Cube,
    /// ADC samples (`RadarData::Adc`), for short sequences through a frontend.
    Adc,
}

/// A sensor mounting on the vehicle (vehicle frame: origin on the ground under the rear axle,
/// x forward, y left, z up).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mount {
    /// Position, m.
    pub position_m: [f64; 3],
    /// Yaw about +z, degrees.
    pub yaw_deg: f64,
}

impl Mount {
    /// Vehicle ← sensor.
    pub fn isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.position_m[0], self.position_m[1], self.position_m[2]),
            UnitQuaternion::from_euler_angles(0.0, 0.0, self.yaw_deg.to_radians()),
        )
    }
}

/// Everything the simulator needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Radar sensor / geometry name: `radelft` or `compact` (`SensorConfig::by_name`).
    pub geometry: String,
    /// Scene preset.
    pub preset: Preset,
    /// Seed of scene generation and all per-frame randomness.
    pub seed: u64,
    /// Seed of the radar's thermal noise only (cube or ADC samples); `None` = derived from
    /// `seed`. Two configs that differ only here give the same world, scatterers and LiDAR and
    /// independent noise realisations: the way to measure how much a result owes to the noise.
    pub noise_seed: Option<u64>,
    /// Number of radar frames.
    pub frames: usize,
    /// Cube or ADC output.
    pub radar_level: RadarLevel,
    /// Radar (and LiDAR) frame rate, Hz.
    pub frame_rate_hz: f64,
    /// Time of radar frame 0, s (odometry starts at 0).
    pub radar_time_offset_s: f64,
    /// Radar mount: front bumper.
    pub radar_mount: Mount,
    /// LiDAR mount: roof, yawed like RaDelft's (7°).
    pub lidar_mount: Mount,
    /// Scene generation.
    pub scene: SceneParams,
    /// Ego motion.
    pub ego: EgoParams,
    /// Odometry noise and rate.
    pub odometry: OdometryNoise,
    /// LiDAR.
    pub lidar: LidarParams,
    /// Scatterer extraction.
    pub extract: ExtractParams,
    /// Radar synthesis.
    pub radar: RadarModelParams,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            geometry: "compact".into(),
            preset: Preset::UrbanCanyon,
            seed: 0,
            noise_seed: None,
            frames: 50,
            radar_level: RadarLevel::Cube,
            frame_rate_hz: 10.0,
            radar_time_offset_s: 0.05,
            radar_mount: Mount { position_m: [3.7, 0.0, 0.8], yaw_deg: 0.0 },
            lidar_mount: Mount { position_m: [1.3, 0.0, 1.85], yaw_deg: 7.0 },
            scene: SceneParams::default(),
            ego: EgoParams::default(),
            odometry: OdometryNoise::default(),
            lidar: LidarParams::default(),
            extract: ExtractParams::default(),
            radar: RadarModelParams::default(),
        }
    }
}

/// Largest range migration over one CPI the frozen-position scatterer model is used for, in
/// range resolution cells (c / 2B). Beyond it a point scatterer smears over so many cells that
/// freezing positions during the frame (as the radar model does) stops being an approximation.
pub const MAX_MIGRATION_CELLS: f64 = 5.0;
/// Design envelope of the ego speed, m/s (urban driving; RaDelft drives ≤ 15 m/s).
pub const MAX_EGO_SPEED_MPS: f64 = 25.0;

impl SimConfig {
    /// The radar sensor.
    pub fn sensor(&self) -> Result<SensorConfig, SimError> {
        SensorConfig::by_name(&self.geometry).map_err(|_| {
            SimError::config("geometry", format!("unknown geometry `{}` (known: radelft, compact)", self.geometry))
        })
    }

    /// The largest ego speed the radar model allows for this sensor, m/s, and why.
    pub fn speed_limit(sensor: &SensorConfig) -> (f64, String) {
        let resolution = radar_ogm::geometry::SPEED_OF_LIGHT
            / (2.0 * sensor.chirp_slope_hz_per_s * sensor.samples_per_chirp as f64 / sensor.sample_rate_hz);
        let cpi = sensor.frame_duration_s();
        let migration = MAX_MIGRATION_CELLS * resolution / cpi;
        if migration < MAX_EGO_SPEED_MPS {
            (
                migration,
                format!(
                    "range migration over the {:.1} ms CPI must stay below {MAX_MIGRATION_CELLS} resolution cells of {:.3} m",
                    cpi * 1e3,
                    resolution
                ),
            )
        } else {
            (MAX_EGO_SPEED_MPS, "design envelope of the ego motion model".into())
        }
    }

    /// Check every field; errors name the field.
    pub fn validate(&self) -> Result<(), SimError> {
        let sensor = self.sensor()?;
        if self.frames == 0 || self.frames > 100_000 {
            return Err(SimError::config("frames", format!("must be in 1..100000, got {}", self.frames)));
        }
        if !(self.frame_rate_hz.is_finite() && self.frame_rate_hz >= 1.0 && self.frame_rate_hz <= 50.0) {
            return Err(SimError::config("frame_rate_hz", format!("must be in 1..50 Hz, got {}", self.frame_rate_hz)));
        }
        if !(self.radar_time_offset_s.is_finite() && self.radar_time_offset_s >= 0.0 && self.radar_time_offset_s < 1.0)
        {
            return Err(SimError::config(
                "radar_time_offset_s",
                format!("must be in [0, 1) s, got {}", self.radar_time_offset_s),
            ));
        }
        if self.radar_time_offset_s + self.lidar.time_offset_s < 0.0 {
            return Err(SimError::config(
                "lidar.time_offset_s",
                "the first LiDAR sweep would precede the odometry (t < 0)",
            ));
        }
        for (f, m) in [("radar_mount", &self.radar_mount), ("lidar_mount", &self.lidar_mount)] {
            if !(m.position_m.iter().all(|v| v.is_finite()) && m.yaw_deg.is_finite()) {
                return Err(SimError::config(f, "position and yaw must be finite"));
            }
            if m.position_m[2] <= 0.0 {
                return Err(SimError::config(format!("{f}.position_m"), "the sensor must be above the ground (z > 0)"));
            }
        }
        self.scene.validate()?;
        self.ego.validate()?;
        self.odometry.validate()?;
        self.lidar.validate()?;
        self.extract.validate()?;
        self.radar.validate()?;
        let (limit, why) = Self::speed_limit(&sensor);
        for (field, v) in [("ego.max_speed_mps", Some(self.ego.max_speed_mps)), ("ego.cruise_mps", self.ego.cruise_mps)]
        {
            if let Some(v) = v {
                if v > limit {
                    return Err(SimError::SpeedBeyondDoppler {
                        field: field.into(),
                        speed_mps: v,
                        limit_mps: limit,
                        sensor: sensor.name.clone(),
                        why: why.clone(),
                    });
                }
            }
        }
        Ok(())
    }
}
