//! Road clutter: patches on the height field on a polar grid around the radar, σ0 by grazing
//! angle (recommendation 8) times the patch area, exponential power (Rayleigh speckle).

use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;
use rand_distr::Exp1;

use super::{transmission, ExtractStats, Extractor};
use crate::raycast::Caster;
use crate::scatterer::{Scatterer, ScattererKind};
use crate::scene::Scene;

impl Extractor {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn ground_clutter(
        &self,
        scene: &Scene,
        caster: &Caster<'_>,
        world_from_radar: &Isometry3<f64>,
        radar_pos: &Point3<f64>,
        radar_vel: &Vector3<f64>,
        rng: &mut impl Rng,
        out: &mut Vec<Scatterer>,
        scratch: &mut Vec<u64>,
        stats: &mut ExtractStats,
    ) {
        let p = &self.params;
        let radar_from_world = world_from_radar.inverse();
        let (_, _, yaw) = world_from_radar.rotation.euler_angles();
        let dth = p.ground_azimuth_step_deg.to_radians();
        let n_az = (2.0 * p.fov_half_deg / p.ground_azimuth_step_deg).floor() as usize;
        let mut rho = 1.0;
        while rho < p.max_range_m {
            for k in 0..n_az {
                let th = -p.fov_half_deg.to_radians() + (k as f64 + rng.gen_range(0.0..1.0)) * dth;
                let r = rho + rng.gen_range(0.0..p.ground_range_step_m);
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
                let rcs = road_sigma0(sin_graze.asin().to_degrees()) * area * rng.sample::<f64, _>(Exp1);
                stats.candidates += 1;
                let Some(tr) = transmission(caster, radar_pos, &pos, scratch) else {
                    stats.occluded += 1;
                    continue;
                };
                let pr = radar_from_world * Point3::from(pos);
                out.push(Scatterer {
                    position: pr.coords,
                    velocity: radar_from_world.rotation * (-radar_vel),
                    rcs_m2: rcs * tr,
                    phase_rad: rng.gen_range(0.0..std::f64::consts::TAU),
                    kind: ScattererKind::Ground,
                });
            }
            rho += p.ground_range_step_m;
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
