//! Road clutter (recommendation 8 and issue 11): patches on the height field on a polar grid
//! around the radar, σ0 by grazing angle (the dry dense-asphalt table [`road_sigma0`] plus
//! [`ExtractParams::ground_roughness_db`](super::ExtractParams::ground_roughness_db), default
//! +10 dB: rough or porous surface, phen. §1) times the patch area, times
//! - a **log-normal spatial modulation** fixed in the world: a value-noise field in dB with
//!   nodes every [`MODULATION_CELL_M`] m, node values N(0, 6 dB) bilinearly interpolated
//!   (≈ 4 dB rms over the road: the interpolation averages E[Σw²] = 4/9 of the node variance);
//! - exponential power (Rayleigh speckle) and a phase drawn from a hash of the patch's world
//!   position (1 cm), so a stopped radar sees the same clutter every frame (frozen speckle);
//! - plus **discrete strong points** (manhole covers, drains, road studs; 0–10 dBsm uniform in
//!   dB) on a world lattice of [`STRONG_CELL_M`] m cells, one with probability
//!   [`STRONG_PROBABILITY`] per cell, kept where it lies on a road surface.
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

use nalgebra::{Isometry3, Point3, Vector3};

use super::{transmission, ExtractStats, Extractor};
use crate::lidar::{hash3, unit};
use crate::raycast::Caster;
use crate::scatterer::{Scatterer, ScattererKind};
use crate::scene::Scene;

/// Node spacing of the clutter's log-normal modulation field, m.
pub const MODULATION_CELL_M: f64 = 3.0;
/// Standard deviation of the modulation field at its nodes, dB.
pub const MODULATION_NODE_DB: f64 = 6.0;
/// World lattice of the discrete strong road points, m.
pub const STRONG_CELL_M: f64 = 14.0;
/// Probability of a strong point per lattice cell (kept only on a road).
pub const STRONG_PROBABILITY: f64 = 0.15;

fn q(v: f64, step: f64) -> u64 {
    (v / step).round() as i64 as u64
}

impl Extractor {
    /// The clutter modulation in dB at world (x, y).
    pub fn clutter_modulation_db(&self, x: f64, y: f64) -> f64 {
        let (gx, gy) = (x / MODULATION_CELL_M, y / MODULATION_CELL_M);
        let (ix, iy) = (gx.floor(), gy.floor());
        let (fx, fy) = (gx - ix, gy - iy);
        let node = |a: f64, b: f64| {
            super::gaussian(hash3(self.seed ^ 0xC1A7, a as i64 as u64, b as i64 as u64)) * MODULATION_NODE_DB
        };
        let (v00, v10, v01, v11) = (node(ix, iy), node(ix + 1.0, iy), node(ix, iy + 1.0), node(ix + 1.0, iy + 1.0));
        (1.0 - fy) * ((1.0 - fx) * v00 + fx * v10) + fy * ((1.0 - fx) * v01 + fx * v11)
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn ground_clutter(
        &self,
        scene: &Scene,
        caster: &Caster<'_>,
        world_from_radar: &Isometry3<f64>,
        radar_pos: &Point3<f64>,
        radar_vel: &Vector3<f64>,
        out: &mut Vec<Scatterer>,
        scratch: &mut Vec<u64>,
        stats: &mut ExtractStats,
    ) {
        let p = &self.params;
        let radar_from_world = world_from_radar.inverse();
        let (_, _, yaw) = world_from_radar.rotation.euler_angles();
        let dth = p.ground_azimuth_step_deg.to_radians();
        let n_az = (2.0 * p.fov_half_deg / p.ground_azimuth_step_deg).floor() as usize;
        let vel = radar_from_world.rotation * (-radar_vel);
        let roughness = 10f64.powf(p.ground_roughness_db / 10.0);
        let mut emit = |pos: Vector3<f64>, rcs: f64, phase: f64, stats: &mut ExtractStats, out: &mut Vec<Scatterer>| {
            stats.candidates += 1;
            let Some(tr) = transmission(caster, radar_pos, &pos, scratch) else {
                stats.occluded += 1;
                return;
            };
            let pr = radar_from_world * Point3::from(pos);
            out.push(Scatterer {
                position: pr.coords,
                velocity: vel,
                rcs_m2: rcs * tr,
                phase_rad: phase,
                kind: ScattererKind::Ground,
            });
        };
        let mut rho = 1.0;
        while rho < p.max_range_m {
            for k in 0..n_az {
                // The grid point's world position keys the jitter, speckle and phase.
                let th0 = -p.fov_half_deg.to_radians() + k as f64 * dth;
                let x0 = radar_pos.x + rho * (yaw + th0).cos();
                let y0 = radar_pos.y + rho * (yaw + th0).sin();
                let key = hash3(hash3(self.seed ^ 0x6A0D, q(x0, 0.01), q(y0, 0.01)), k as u64, 0);
                let th = th0 + unit(hash3(key, 1, 0)) * dth;
                let r = rho + unit(hash3(key, 2, 0)) * p.ground_range_step_m;
                let x = radar_pos.x + r * (yaw + th).cos();
                let y = radar_pos.y + r * (yaw + th).sin();
                let z = scene.terrain.height(x, y);
                let pos = Vector3::new(x, y, z);
                let los = pos - radar_pos.coords;
                let range = los.norm();
                let u = los / range;
                let n = scene.terrain.normal(x, y);
                let sin_graze = -u.dot(&n);
                if sin_graze <= 0.0 {
                    continue;
                }
                let area = r * dth * p.ground_range_step_m;
                let speckle = -(1.0 - unit(hash3(key, 3, 0))).ln();
                let modulation = 10f64.powf(self.clutter_modulation_db(x, y) / 10.0);
                let rcs = road_sigma0(sin_graze.asin().to_degrees()) * roughness * area * speckle * modulation;
                emit(pos, rcs, std::f64::consts::TAU * unit(hash3(key, 4, 0)), stats, out);
            }
            rho += p.ground_range_step_m;
        }
        // Discrete strong points on the world lattice around the radar.
        let reach = p.max_range_m;
        let cos_fov = p.fov_half_deg.to_radians().cos();
        let fwd = world_from_radar.rotation * Vector3::x();
        let (c0x, c1x) = (
            ((radar_pos.x - reach) / STRONG_CELL_M).floor() as i64,
            ((radar_pos.x + reach) / STRONG_CELL_M).ceil() as i64,
        );
        let (c0y, c1y) = (
            ((radar_pos.y - reach) / STRONG_CELL_M).floor() as i64,
            ((radar_pos.y + reach) / STRONG_CELL_M).ceil() as i64,
        );
        for cx in c0x..c1x {
            for cy in c0y..c1y {
                let key = hash3(self.seed ^ 0x3A9B, cx as u64, cy as u64);
                if unit(key) >= STRONG_PROBABILITY {
                    continue;
                }
                let x = (cx as f64 + unit(hash3(key, 1, 0))) * STRONG_CELL_M;
                let y = (cy as f64 + unit(hash3(key, 2, 0))) * STRONG_CELL_M;
                let z = scene.terrain.height(x, y) + 0.01;
                let pos = Vector3::new(x, y, z);
                let los = pos - radar_pos.coords;
                let range = los.norm();
                if range < 1.0 || range > reach || (los / range).dot(&fwd) < cos_fov {
                    continue;
                }
                if !scene.roads.iter().any(|rd| rd.centreline.distance_to([x, y]) <= rd.half_width_m) {
                    continue;
                }
                let rcs = 10f64.powf(10.0 * unit(hash3(key, 3, 0)) / 10.0);
                emit(pos, rcs, std::f64::consts::TAU * unit(hash3(key, 4, 0)), stats, out);
            }
        }
    }
}

/// σ0 of dry asphalt by grazing angle (recommendation 8), linear.
pub fn road_sigma0(grazing_deg: f64) -> f64 {
    let table = [(0.0, -50.0), (1.0, -40.0), (3.0, -30.0), (10.0, -20.0), (20.0, -15.0), (90.0, -10.0)];
    let g = grazing_deg.clamp(0.0, 90.0);
    let mut db = -10.0;
    for w in table.windows(2) {
        let ((a, da), (b, dbb)) = (w[0], w[1]);
        if g >= a && g <= b {
            db = da + (dbb - da) * (g - a) / (b - a);
            break;
        }
    }
    10f64.powf(db / 10.0)
}
