//! A RoboSense-Ruby-Plus-like rotating 128-beam LiDAR (phenomenology §8 and recommendation 15).
//!
//! - 128 beams from −25° to +15°, non-uniform: 0.1° spacing from +1.9° to −5°, coarser towards
//!   both ends ([`BeamModel::ruby_plus`]); each laser has its own horizontal offset (the Ruby
//!   manual lists offsets of a few degrees, e.g. +5.94°, +2.39°, +1.17°).
//! - 1800 firings per turn at 10 Hz (0.2° steps); a sweep is cast at one instant (the world is
//!   frozen over the 100 ms turn, i.e. the sweep is motion-compensated).
//! - Range noise σ = 1.5 cm (Gaussian), blind zone 0.4 m, maximum range 200 m.
//! - Dropouts after CARLA's public rule: intensity I = ρ·|cos i|·e^(−0.004 d) and a drop
//!   probability 0.4·(1 − I/0.8) below I = 0.8, plus a per-material dropout (glass, dark paint);
//!   foliage gaps and mesh fences let a share of beams through (`lidar_pass`).
//! - Mounted on the roof; the rig's own body and a radar mount bracket are in the scene, so
//!   low beams in the front-right sector return points on the ego vehicle (as on the RaDelft
//!   car, whose excluded radar sector −63°…−37° comes from this occlusion).
//!
//! Randomness is a hash of (sweep seed, column, beam), so a sweep is the same whatever the
//! thread count.
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::raycast::{Caster, HitTarget, PlacedPrim};
use crate::scene::{ObjectClass, Ray, Shape};

/// Number of beams.
pub const BEAMS: usize = 128;

/// What a LiDAR point hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HitKind {
    /// The road/terrain surface.
    Ground,
    /// A scene object.
    Object,
    /// The ego vehicle itself (body, radar mount).
    EgoBody,
}

/// Ground truth of one LiDAR point (same order as the sweep's points).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointTruth {
    /// What it hit.
    pub kind: HitKind,
    /// Object id (index in `Scene::objects`), `u32::MAX` for ground and ego body.
    pub object_id: u32,
    /// Class of the part hit (`None` for ground and ego body).
    pub class: Option<ObjectClass>,
    /// Height of the true hit point above the true road surface under it, m.
    pub height_above_road_m: f32,
    /// Beam index 0..127 (0 = highest elevation).
    pub beam: u8,
    /// Firing column 0..columns−1.
    pub column: u16,
}

/// Vertical angles and horizontal offsets of the beams.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeamModel {
    /// Elevation per beam, degrees, descending.
    pub elevations_deg: Vec<f64>,
    /// Horizontal offset per beam, degrees.
    pub azimuth_offsets_deg: Vec<f64>,
}

impl BeamModel {
    /// The Ruby-Plus-like table (see the module docs).
    pub fn ruby_plus() -> BeamModel {
        let mut e = Vec::with_capacity(BEAMS);
        let mut run = |from: f64, step: f64, n: usize| {
            for k in 0..n {
                e.push(((from - step * k as f64) * 100.0).round() / 100.0);
            }
        };
        run(15.0, 1.0, 13); // 15 … 3
        run(2.5, 0.5, 2); // 2.5, 2.0
        run(1.9, 0.1, 70); // 1.9 … −5.0
        run(-5.25, 0.25, 22); // −5.25 … −10.5
        run(-11.0, 0.5, 12); // −11 … −16.5
        run(-17.0, 1.0, 9); // −17 … −25
        let pattern = [5.94, 2.39, 1.17, -1.17, -2.39, -5.94];
        let offsets = (0..e.len()).map(|k| pattern[k % pattern.len()]).collect();
        BeamModel { elevations_deg: e, azimuth_offsets_deg: offsets }
    }
}

/// LiDAR parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LidarParams {
    /// Produce LiDAR sweeps at all.
    pub enabled: bool,
    /// Firings per turn (1800 = 0.2° at 10 Hz).
    pub columns: usize,
    /// Range noise σ, m.
    pub range_noise_m: f64,
    /// Blind zone, m.
    pub min_range_m: f64,
    /// Maximum range, m.
    pub max_range_m: f64,
    /// Apply reflectivity/incidence/material dropouts.
    pub dropouts: bool,
    /// LiDAR sweep time minus radar frame time, s (the two are not synchronised).
    pub time_offset_s: f64,
}

impl Default for LidarParams {
    fn default() -> Self {
        LidarParams {
            enabled: true,
            columns: 1800,
            range_noise_m: 0.015,
            min_range_m: 0.4,
            max_range_m: 200.0,
            dropouts: true,
            time_offset_s: 0.023,
        }
    }
}

impl LidarParams {
    /// Check the values.
    pub fn validate(&self) -> Result<(), SimError> {
        if !(16..=10_000).contains(&self.columns) {
            return Err(SimError::config("lidar.columns", format!("must be in 16..10000, got {}", self.columns)));
        }
        if !(self.range_noise_m.is_finite() && self.range_noise_m >= 0.0 && self.range_noise_m < 1.0) {
            return Err(SimError::config(
                "lidar.range_noise_m",
                format!("must be in 0..1 m, got {}", self.range_noise_m),
            ));
        }
        if !(self.min_range_m.is_finite() && self.min_range_m >= 0.0) {
            return Err(SimError::config("lidar.min_range_m", format!("must be ≥ 0, got {}", self.min_range_m)));
        }
        if !(self.max_range_m.is_finite() && self.max_range_m > self.min_range_m && self.max_range_m <= 1000.0) {
            return Err(SimError::config(
                "lidar.max_range_m",
                format!("must be in (min_range_m, 1000] m, got {}", self.max_range_m),
            ));
        }
        if !(self.time_offset_s.is_finite() && self.time_offset_s.abs() < 0.1) {
            return Err(SimError::config(
                "lidar.time_offset_s",
                format!("must be within ±0.1 s, got {}", self.time_offset_s),
            ));
        }
        Ok(())
    }
}

/// Ego-vehicle geometry in the vehicle frame (origin on the ground under the rear axle).
#[derive(Clone, Debug, PartialEq)]
pub struct EgoBody {
    /// Solid parts, vehicle frame.
    pub shapes: Vec<Shape>,
}

impl EgoBody {
    /// A 4.7 m × 1.84 m car body shaped like the scene's cars ([`car_parts`]): a lower body
    /// (bonnet and boot) up to 0.95 m from bumper to bumper and a 2.6 m cabin with its roof at
    /// 1.45 m, plus the radar mount bracket: a plate 0.55 m from a LiDAR at `lidar_position`,
    /// spanning vehicle azimuths −63°…−37° and rising to 5 cm below the LiDAR, so that beams
    /// below ≈ −5° in that sector end on it. (The bonnet is lower than the roof, as on a real
    /// car: a body that is roof-high to the bumper would hide the road up to ≈ 11 m ahead.)
    ///
    /// [`car_parts`]: crate::scene::presets::car_parts
    pub fn rig(lidar_position: &Vector3<f64>) -> EgoBody {
        let (length, width, centre_x) = (4.7, 1.84, 1.4);
        let lower = Shape::Box { centre: [centre_x, 0.0, 0.6], half: [0.5 * length, 0.5 * width, 0.35], yaw: 0.0 };
        let cabin = Shape::Box {
            centre: [centre_x - 0.08 * length, 0.0, 1.2],
            half: [0.5 * 0.55 * length, 0.5 * (width - 0.15), 0.25],
            yaw: 0.0,
        };
        let dir = (-50.0f64).to_radians();
        let dist = 0.55;
        let half_w = dist * 13.0f64.to_radians().tan();
        let top = lidar_position.z - 0.05;
        let bottom = 1.45;
        let bracket = Shape::Box {
            centre: [lidar_position.x + dist * dir.cos(), lidar_position.y + dist * dir.sin(), 0.5 * (top + bottom)],
            half: [0.02, half_w, 0.5 * (top - bottom)],
            yaw: dir,
        };
        let pedestal = Shape::Cylinder {
            centre: [lidar_position.x, lidar_position.y],
            radius: 0.12,
            z0: 1.4,
            z1: lidar_position.z - 0.08,
        };
        EgoBody { shapes: vec![lower, cabin, bracket, pedestal] }
    }
}

/// The LiDAR model: beams, parameters, ego body and the sweep buffers (allocated once).
#[derive(Clone, Debug)]
pub struct Lidar {
    params: LidarParams,
    beams: BeamModel,
    /// Unit directions per (column, beam) in the LiDAR frame.
    directions: Vec<Vector3<f64>>,
    body: EgoBody,
    slots: Vec<Option<([f32; 4], PointTruth)>>,
    points: Vec<[f32; 4]>,
    truth: Vec<PointTruth>,
}

/// Terrain LiDAR reflectivity (dry asphalt).
pub const ROAD_REFLECTIVITY: f64 = 0.18;

impl Lidar {
    /// Build the model.
    pub fn new(params: LidarParams, beams: BeamModel, body: EgoBody) -> Result<Lidar, SimError> {
        params.validate()?;
        if beams.elevations_deg.len() != beams.azimuth_offsets_deg.len()
            || beams.elevations_deg.is_empty()
            || beams.elevations_deg.len() > 256
        {
            return Err(SimError::config("lidar.beams", "elevations and offsets must have the same length, 1..256"));
        }
        let nb = beams.elevations_deg.len();
        let mut directions = Vec::with_capacity(params.columns * nb);
        for c in 0..params.columns {
            for b in 0..nb {
                let az = (c as f64 * 360.0 / params.columns as f64 + beams.azimuth_offsets_deg[b]).to_radians();
                let el = beams.elevations_deg[b].to_radians();
                directions.push(Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin()));
            }
        }
        let slots = vec![None; params.columns * nb];
        Ok(Lidar { params, beams, directions, body, slots, points: Vec::new(), truth: Vec::new() })
    }

    /// Parameters.
    pub fn params(&self) -> &LidarParams {
        &self.params
    }

    /// Beam table.
    pub fn beams(&self) -> &BeamModel {
        &self.beams
    }

    /// Rays per sweep.
    pub fn rays_per_sweep(&self) -> usize {
        self.directions.len()
    }

    /// Cast one sweep. `vehicle_pose` is world ← vehicle, `extrinsic` vehicle ← LiDAR.
    /// Results (LiDAR frame points and their truth, same order) are in [`Lidar::points`] and
    /// [`Lidar::truth`].
    pub fn sweep(&mut self, caster: &Caster<'_>, vehicle_pose: &Isometry3<f64>, extrinsic: &Isometry3<f64>, seed: u64) {
        let nb = self.beams.elevations_deg.len();
        let world_from_lidar = vehicle_pose * extrinsic;
        let origin_w = world_from_lidar * Point3::origin();
        let origin_v = extrinsic * Point3::origin();
        let params = &self.params;
        let body = &self.body;
        let directions = &self.directions;
        self.slots.par_chunks_mut(nb).enumerate().for_each(|(column, slots)| {
            for (beam, slot) in slots.iter_mut().enumerate() {
                let d_l = directions[column * nb + beam];
                let key = hash3(seed, column as u64, beam as u64);
                *slot = cast_one(
                    caster,
                    body,
                    params,
                    &world_from_lidar,
                    extrinsic,
                    origin_w,
                    origin_v,
                    d_l,
                    key,
                    beam,
                    column,
                );
            }
        });
        self.points.clear();
        self.truth.clear();
        for (p, t) in self.slots.iter().flatten() {
            self.points.push(*p);
            self.truth.push(*t);
        }
    }

    /// Points of the last sweep, LiDAR frame: (x, y, z, intensity 0–100 diffuse scale).
    pub fn points(&self) -> &[[f32; 4]] {
        &self.points
    }

    /// Truth of the last sweep's points.
    pub fn truth(&self) -> &[PointTruth] {
        &self.truth
    }
}

#[allow(clippy::too_many_arguments)]
fn cast_one(
    caster: &Caster<'_>,
    body: &EgoBody,
    params: &LidarParams,
    world_from_lidar: &Isometry3<f64>,
    extrinsic: &Isometry3<f64>,
    origin_w: Point3<f64>,
    origin_v: Point3<f64>,
    d_l: Vector3<f64>,
    key: u64,
    beam: usize,
    column: usize,
) -> Option<([f32; 4], PointTruth)> {
    // The ego body first (vehicle frame).
    let ray_v = Ray { origin: origin_v, direction: extrinsic.rotation * d_l };
    let mut body_t = f64::INFINITY;
    let mut body_n = Vector3::z();
    for s in &body.shapes {
        if let Some(span) = s.intersect(&ray_v) {
            if let Some(t) = span.first_at_or_after(1e-6) {
                if t < body_t {
                    body_t = t;
                    body_n = span.normal;
                }
            }
        }
    }
    let ray = Ray { origin: origin_w, direction: world_from_lidar.rotation * d_l };
    let t_max = params.max_range_m.min(body_t);
    let pass = |p: &PlacedPrim, _t: f64| {
        p.material.lidar_pass <= 0.0 || unit(hash3(key, p.object as u64, p.class.id() as u64)) >= p.material.lidar_pass
    };
    let hit = caster.cast(&ray, t_max, pass);
    let (t, normal_w, reflectivity, extra_drop, kind, object_id, class) = match hit {
        Some(h) => match h.target {
            HitTarget::Ground => (h.t, h.normal, ROAD_REFLECTIVITY, 0.0, HitKind::Ground, u32::MAX, None),
            HitTarget::Prim { set, index } => {
                let p = caster.prim(set, index);
                (
                    h.t,
                    h.normal,
                    p.material.reflectivity,
                    p.material.lidar_dropout,
                    HitKind::Object,
                    p.object,
                    Some(p.class),
                )
            }
        },
        None if body_t.is_finite() && body_t <= params.max_range_m => (
            body_t,
            world_from_lidar.rotation * (extrinsic.rotation.inverse() * body_n),
            0.3,
            0.0,
            HitKind::EgoBody,
            u32::MAX,
            None,
        ),
        None => return None,
    };
    if t < params.min_range_m {
        return None;
    }
    let cos_inc = normal_w.dot(&ray.direction).abs().clamp(0.0, 1.0);
    let intensity = reflectivity * cos_inc * (-0.004 * t).exp();
    if params.dropouts {
        let p_drop = (0.4 * (1.0 - intensity / 0.8).max(0.0) + extra_drop).min(1.0);
        if unit(hash3(key, 0xD209, 1)) < p_drop {
            return None;
        }
    }
    let noise = params.range_noise_m * gaussian(hash3(key, 0xA11CE, 2), hash3(key, 0xB0B, 3));
    let t_meas = (t + noise).max(0.0);
    let p = d_l * t_meas;
    let true_w = ray.at(t);
    let height = true_w.z - caster.terrain.height(true_w.x, true_w.y);
    Some((
        [p.x as f32, p.y as f32, p.z as f32, (100.0 * reflectivity * cos_inc) as f32],
        PointTruth {
            kind,
            object_id,
            class,
            height_above_road_m: height as f32,
            beam: beam as u8,
            column: column as u16,
        },
    ))
}

/// SplitMix64-style hash of three words.
pub fn hash3(a: u64, b: u64, c: u64) -> u64 {
    let mut z = a ^ b.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ c.wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform in [0, 1) from a hash.
pub fn unit(h: u64) -> f64 {
    (h >> 11) as f64 / (1u64 << 53) as f64
}

fn gaussian(h1: u64, h2: u64) -> f64 {
    let u1 = unit(h1).max(1e-300);
    let u2 = unit(h2);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}
