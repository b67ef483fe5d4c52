//! Multipath ghosts by the image method (phen. §5, recommendation 10): planar reflecting
//! faces collected once per scene, and per frame type-2 (mirror point, |Γ|⁴) and type-1
//! (three-bounce, (R_d + R_m)/2, 2|Γ|²(R_d/R_m)²) ghosts of every source whose specular point
//! lies on a face with both legs clear.

use nalgebra::{Isometry3, Point3, Vector3};
use std::f64::consts::TAU;

use super::{transmission, ExtractStats, Extractor};
use crate::lidar::{hash3, unit};
use crate::raycast::Caster;
use crate::scatterer::{Scatterer, ScattererKind};
use crate::scene::{ObjectClass, Reflector, Scene, Shape};

/// A planar reflecting face (world frame) for ghosts.
#[derive(Clone, Copy, Debug)]
pub(super) struct Reflective {
    pub(super) centre: Vector3<f64>,
    pub(super) normal: Vector3<f64>,
    pub(super) tangent: Vector3<f64>,
    pub(super) half_len: f64,
    z0: f64,
    z1: f64,
    pub(super) reflector: Reflector,
}

/// Reflecting faces: vertical faces of static boxes with a reflector material.
pub(super) fn reflecting_faces(scene: &Scene) -> Vec<Reflective> {
    let mut reflectors = Vec::new();
    for o in scene.objects.iter().filter(|o| !o.is_moving()) {
        let st = o.state_at(0.0, &scene.terrain);
        for part in &o.parts {
            if part.material.reflector == Reflector::None || o.class == ObjectClass::Car {
                continue;
            }
            if let Shape::Box { centre, half, yaw } = crate::scene::place_part(part, &st) {
                let (s, c) = yaw.sin_cos();
                let ax = Vector3::new(c, s, 0.0);
                let ay = Vector3::new(-s, c, 0.0);
                for (n, tng, hn, ht) in [
                    (ax, ay, half[0], half[1]),
                    (-ax, ay, half[0], half[1]),
                    (ay, ax, half[1], half[0]),
                    (-ay, ax, half[1], half[0]),
                ] {
                    if 2.0 * ht * (2.0 * half[2]).min(3.0) < 1.0 {
                        continue;
                    }
                    reflectors.push(Reflective {
                        centre: Vector3::new(centre[0], centre[1], centre[2]) + n * hn,
                        normal: n,
                        tangent: tng,
                        half_len: ht,
                        z0: centre[2] - half[2],
                        z1: centre[2] + half[2],
                        reflector: part.material.reflector,
                    });
                }
            }
        }
    }
    reflectors
}

impl Extractor {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn ghosts(
        &self,
        caster: &Caster<'_>,
        radar_pos: &Point3<f64>,
        radar_from_world: &Isometry3<f64>,
        radar_vel: &Vector3<f64>,
        sources: &[(Vector3<f64>, Vector3<f64>, f64)],
        out: &mut Vec<Scatterer>,
        scratch: &mut Vec<u64>,
        stats: &mut ExtractStats,
    ) {
        let p = &self.params;
        let rp = radar_pos.coords;
        for (ri, refl) in self.reflectors.iter().enumerate() {
            let d_r = (rp - refl.centre).dot(&refl.normal);
            if d_r <= 0.1 {
                continue;
            }
            let along_r = (rp - refl.centre).dot(&refl.tangent);
            if along_r.abs() > refl.half_len + p.ghost_max_range_m {
                continue;
            }
            for &(x, v, rcs) in sources {
                let d_x = (x - refl.centre).dot(&refl.normal);
                if d_x <= 0.1 {
                    continue;
                }
                let r_d = (x - rp).norm();
                if r_d > p.ghost_max_range_m {
                    continue;
                }
                let mirror = x - refl.normal * (2.0 * d_x);
                // Specular point: where the radar→mirror line crosses the face plane.
                let tau = d_r / (d_r + d_x);
                let q = rp + (mirror - rp) * tau;
                let along = (q - refl.centre).dot(&refl.tangent);
                if along.abs() > refl.half_len || q.z < refl.z0 || q.z > refl.z1 {
                    continue;
                }
                let r_m = (mirror - rp).norm();
                let u_m = (mirror - rp) / r_m;
                let cos_i = u_m.dot(&refl.normal).abs().clamp(0.0, 1.0);
                let g2 = refl.reflector.power_reflectance(cos_i.acos());
                if g2 <= 0.0 {
                    continue;
                }
                // Both legs clear (a point just off the face, so the face itself does not block).
                let q_off = q + refl.normal * 0.05;
                if transmission(caster, radar_pos, &q_off, scratch).is_none()
                    || transmission(caster, &Point3::from(x), &q_off, scratch).is_none()
                {
                    continue;
                }
                // Roughness factor and phases fixed per (face, source position to 5 cm): a
                // stopped scene keeps its ghosts (frozen speckle).
                let key = hash3(
                    hash3(self.seed ^ 0x6057, ri as u64, (x.x * 20.0).round() as i64 as u64),
                    (x.y * 20.0).round() as i64 as u64,
                    (x.z * 20.0).round() as i64 as u64,
                );
                let rough = 10f64.powf(-10.0 * unit(key) / 10.0);
                let (ph2, ph1) = (TAU * unit(hash3(key, 2, 0)), TAU * unit(hash3(key, 1, 0)));
                let v_m = v - refl.normal * (2.0 * v.dot(&refl.normal));
                // Type 2: radar → face → target → face → radar, at the mirror point.
                let pr = radar_from_world * Point3::from(mirror);
                out.push(Scatterer {
                    position: pr.coords,
                    velocity: radar_from_world.rotation * (v_m - radar_vel),
                    rcs_m2: rcs * g2 * g2 * rough,
                    phase_rad: ph2,
                    kind: ScattererKind::Ghost,
                });
                // Type 1 (three-bounce, both reciprocal paths): mean range and Doppler.
                let u_d = (x - rp) / r_d;
                let r1 = 0.5 * (r_d + r_m);
                let dir = (u_d + u_m).normalize();
                let vr_d = (v - radar_vel).dot(&u_d);
                let vr_m = (v_m - radar_vel).dot(&u_m);
                let vr = 0.5 * (vr_d + vr_m);
                let pos1 = rp + dir * r1;
                let pr1 = radar_from_world * Point3::from(pos1);
                let rcs1 = 2.0 * rcs * g2 * rough * (r_d / r_m).powi(2) * (r1 / r_d).powi(4);
                out.push(Scatterer {
                    position: pr1.coords,
                    velocity: radar_from_world.rotation * (dir * vr),
                    rcs_m2: rcs1,
                    phase_rad: ph1,
                    kind: ScattererKind::Ghost,
                });
                stats.ghosts += 2;
            }
        }
    }
}
