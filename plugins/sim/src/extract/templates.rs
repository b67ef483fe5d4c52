//! Fixed scattering points per object, built once per scene in the object frame
//! (recommendation 4: positions fixed on the object so speckle decorrelates with geometry).

use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::ExtractParams;
use crate::scene::{Material, Object, ObjectClass, Shape};

#[derive(Clone, Copy, Debug)]
pub(super) enum Limb {
    Torso,
    Leg(f64),
    Arm(f64),
}

#[derive(Clone, Copy, Debug)]
pub(super) enum TKind {
    /// Surface patch with outward normal (object frame) and area, m².
    Patch { normal: [f64; 3], area: f64 },
    /// Volume point inside vegetation, representing `volume` m³.
    Volume { volume: f64 },
    /// One of `count` segments of a vertical cylinder of `radius` (axis point in `pos`).
    Cylinder { radius: f64, count: f64 },
    /// A dominant vehicle centre with its facing direction (object frame); `scale` multiplies
    /// the sedan's 3GPP aspect RCS by the vehicle's side area relative to a 4.5 × 1.5 m sedan
    /// (small car ≈ 0.8, van ≈ 1.6, truck/bus ≈ 4–6: 20–28 dBsm broadside, phen. §1).
    CarCentre { normal: [f64; 3], scale: f64 },
    /// A body part of a pedestrian/cyclist carrying `fraction` of the class RCS.
    Body { fraction: f64, limb: Limb },
    /// A point on a rolling wheel (`pos` = hub), at angle `angle0` from the contact point.
    Rim { radius: f64, angle0: f64, fraction: f64 },
    /// A fixed RCS (rail and fence posts), m², isotropic.
    Fixed { rcs: f64 },
    /// A discrete facade scattering centre (window frame, pipe, corner, sill) of `rcs` m²,
    /// seen over the half space its face looks into (σ·cos α).
    Centre { normal: [f64; 3], rcs: f64 },
}

/// RCS uniform in dB over [lo, hi] dBsm, m².
fn rcs_db(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    10f64.powf(rng.gen_range(lo..hi) / 10.0)
}

#[derive(Clone, Copy, Debug)]
pub(super) struct Template {
    pub(super) pos: [f64; 3],
    pub(super) kind: TKind,
    pub(super) class: ObjectClass,
    pub(super) material: Material,
}

/// Mean RCS of a pedestrian, m² (−5 dBsm, §1).
pub(super) const PEDESTRIAN_RCS: f64 = 0.316;
/// Mean RCS of a cyclist (bike + rider), m² (−3 dBsm, §1).
pub(super) const CYCLIST_RCS: f64 = 0.5;

/// The fixed scattering points of one object (object frame), appended to `t`.
pub(super) fn object_templates(o: &Object, params: &ExtractParams, rng: &mut ChaCha8Rng, t: &mut Vec<Template>) {
    match o.class {
        ObjectClass::Car => car_templates(o, params, rng, t),
        ObjectClass::Pedestrian => {
            let m = ObjectClass::Pedestrian.material();
            let c = ObjectClass::Pedestrian;
            for (pos, fraction, limb) in [
                ([0.0, 0.0, 1.2], 0.5, Limb::Torso),
                ([0.0, 0.1, 0.5], 0.15, Limb::Leg(0.0)),
                ([0.0, -0.1, 0.5], 0.15, Limb::Leg(std::f64::consts::PI)),
                ([0.0, 0.25, 1.1], 0.1, Limb::Arm(std::f64::consts::PI)),
                ([0.0, -0.25, 1.1], 0.1, Limb::Arm(0.0)),
            ] {
                t.push(Template { pos, kind: TKind::Body { fraction, limb }, class: c, material: m });
            }
        }
        ObjectClass::Cyclist => {
            let m = ObjectClass::Cyclist.material();
            let c = ObjectClass::Cyclist;
            for (pos, fraction) in [([0.0, 0.0, 0.7], 0.3), ([-0.15, 0.0, 1.35], 0.4), ([0.2, 0.0, 0.95], 0.1)] {
                t.push(Template { pos, kind: TKind::Body { fraction, limb: Limb::Torso }, class: c, material: m });
            }
            for hub in [[0.55, 0.0, 0.35], [-0.55, 0.0, 0.35]] {
                for k in 0..4 {
                    let angle0 = k as f64 * std::f64::consts::FRAC_PI_2 + rng.gen_range(0.0..1.0);
                    t.push(Template {
                        pos: hub,
                        kind: TKind::Rim { radius: 0.34, angle0, fraction: 0.025 },
                        class: c,
                        material: m,
                    });
                }
            }
        }
        _ => {
            for part in &o.parts {
                part_templates(part.shape, part.class, part.material, params, rng, t);
            }
        }
    }
}

fn car_templates(o: &Object, params: &ExtractParams, rng: &mut ChaCha8Rng, out: &mut Vec<Template>) {
    let m = ObjectClass::Car.material();
    // Dimensions from the body part.
    let (hl, hw) = match o.parts.first().map(|p| p.shape) {
        Some(Shape::Box { half, .. }) => (half[0], half[1]),
        _ => (2.25, 0.9),
    };
    let top = o.parts.iter().map(|p| p.shape.aabb().max[2]).fold(1.5, f64::max);
    let scale = (2.0 * hl * top / (4.5 * 1.5)).clamp(0.5, 12.0);
    let d = std::f64::consts::FRAC_1_SQRT_2;
    let centres: [([f64; 3], [f64; 3]); 20] = [
        // wheelhouses
        ([hl * 0.62, hw, 0.4], [0.3, 1.0, 0.0]),
        ([-hl * 0.62, hw, 0.4], [-0.3, 1.0, 0.0]),
        ([hl * 0.62, -hw, 0.4], [0.3, -1.0, 0.0]),
        ([-hl * 0.62, -hw, 0.4], [-0.3, -1.0, 0.0]),
        // bumper corners
        ([hl, hw * 0.8, 0.5], [d, d, 0.0]),
        ([hl, -hw * 0.8, 0.5], [d, -d, 0.0]),
        ([-hl, hw * 0.8, 0.55], [-d, d, 0.0]),
        ([-hl, -hw * 0.8, 0.55], [-d, -d, 0.0]),
        // plates
        ([hl, 0.0, 0.45], [1.0, 0.0, 0.0]),
        ([-hl, 0.0, 0.6], [-1.0, 0.0, 0.0]),
        // mirrors
        ([hl * 0.3, hw + 0.1, 1.0], [0.2, 1.0, 0.0]),
        ([hl * 0.3, -hw - 0.1, 1.0], [0.2, -1.0, 0.0]),
        // A and C pillars
        ([hl * 0.2, hw * 0.85, 1.2], [d, d, 0.0]),
        ([hl * 0.2, -hw * 0.85, 1.2], [d, -d, 0.0]),
        ([-hl * 0.55, hw * 0.85, 1.2], [-d, d, 0.0]),
        ([-hl * 0.55, -hw * 0.85, 1.2], [-d, -d, 0.0]),
        // side doors (broadside flashes)
        ([0.0, hw, 0.7], [0.0, 1.0, 0.0]),
        ([0.0, -hw, 0.7], [0.0, -1.0, 0.0]),
        // underbody (front and rear axle lines)
        ([hl * 0.6, 0.0, 0.2], [1.0, 0.0, 0.0]),
        ([-hl * 0.6, 0.0, 0.2], [-1.0, 0.0, 0.0]),
    ];
    for (pos, n) in centres {
        let norm = (n[0] * n[0] + n[1] * n[1]).sqrt();
        out.push(Template {
            pos,
            kind: TKind::CarCentre { normal: [n[0] / norm, n[1] / norm, 0.0], scale },
            class: ObjectClass::Car,
            material: m,
        });
    }
    // Diffuse shell at σ0 = −10 dB on the lower body.
    if let Some(p) = o.parts.first() {
        part_templates(p.shape, ObjectClass::Car, m, params, rng, out);
    }
}

fn part_templates(
    shape: Shape,
    class: ObjectClass,
    m: Material,
    params: &ExtractParams,
    rng: &mut ChaCha8Rng,
    out: &mut Vec<Template>,
) {
    let density = params.surface_density_per_m2;
    match shape {
        Shape::Box { centre, half, yaw } => {
            if class == ObjectClass::GuardRail && half[0] <= 0.1 && half[1] <= 0.1 {
                // A rail post: 0–10 dBsm off normal (recommendation 7).
                out.push(Template {
                    pos: [centre[0], centre[1], 0.5],
                    kind: TKind::Fixed { rcs: rcs_db(rng, 0.0, 10.0) },
                    class,
                    material: m,
                });
                return;
            }
            let (s, c) = yaw.sin_cos();
            if class == ObjectClass::Fence {
                // Metal fence posts every 2–3 m along the panel, 0–10 dBsm each.
                let len = 2.0 * half[0].max(half[1]);
                let along_x = half[0] >= half[1];
                let mut a = rng.gen_range(0.0..1.5);
                while a < len {
                    let l = a - 0.5 * len;
                    let (px, py) = if along_x { (l, 0.0) } else { (0.0, l) };
                    out.push(Template {
                        pos: [centre[0] + c * px - s * py, centre[1] + s * px + c * py, rng.gen_range(0.4..1.2)],
                        kind: TKind::Fixed { rcs: rcs_db(rng, 0.0, 10.0) },
                        class,
                        material: m,
                    });
                    a += rng.gen_range(2.0..3.0);
                }
            }
            let z0 = (centre[2] - half[2]).max(0.0);
            let z1 = (centre[2] + half[2]).min(z0 + params.wall_sample_height_m);
            if z1 <= z0 {
                return;
            }
            let h = z1 - z0;
            // Rails: a line of points along the beam; other boxes: a jittered grid per face.
            let spacing = if class == ObjectClass::GuardRail { 0.5 } else { 1.0 / density.sqrt() };
            for (lx, ly, nx, ny, len) in [
                (half[0], 0.0, 1.0, 0.0, half[1]),
                (-half[0], 0.0, -1.0, 0.0, half[1]),
                (0.0, half[1], 0.0, 1.0, half[0]),
                (0.0, -half[1], 0.0, -1.0, half[0]),
            ] {
                let n_along = ((2.0 * len) / spacing).ceil().max(1.0) as usize;
                let n_up = if class == ObjectClass::GuardRail { 1 } else { (h / spacing).ceil().max(1.0) as usize };
                let area = (2.0 * len / n_along as f64) * (h / n_up as f64);
                for i in 0..n_along {
                    for j in 0..n_up {
                        let a = -len + (i as f64 + rng.gen_range(0.2..0.8)) * 2.0 * len / n_along as f64;
                        let z = z0 + (j as f64 + rng.gen_range(0.2..0.8)) * h / n_up as f64;
                        // Local point on the face, then into the object frame.
                        let (px, py) = if nx != 0.0 { (lx, a) } else { (a, ly) };
                        let wx = centre[0] + c * px - s * py;
                        let wy = centre[1] + s * px + c * py;
                        let n = [c * nx - s * ny, s * nx + c * ny, 0.0];
                        out.push(Template {
                            pos: [wx, wy, z],
                            kind: TKind::Patch { normal: n, area },
                            class,
                            material: m,
                        });
                    }
                }
            }
            if matches!(class, ObjectClass::Building | ObjectClass::Wall) {
                // Discrete scattering centres every 1–3 m along each face over the diffuse
                // part: 0–10 dBsm, 0.3–3 m above the base (what the radar sees of a facade).
                for (lx, ly, nx, ny, len) in [
                    (half[0], 0.0, 1.0, 0.0, half[1]),
                    (-half[0], 0.0, -1.0, 0.0, half[1]),
                    (0.0, half[1], 0.0, 1.0, half[0]),
                    (0.0, -half[1], 0.0, -1.0, half[0]),
                ] {
                    if len < 1.0 {
                        continue;
                    }
                    let mut a = -len + rng.gen_range(0.0..1.5);
                    while a < len {
                        let (px, py) = if nx != 0.0 { (lx, a) } else { (a, ly) };
                        let z = z0 + rng.gen_range(0.3..h.clamp(0.31, 3.0));
                        out.push(Template {
                            pos: [centre[0] + c * px - s * py, centre[1] + s * px + c * py, z],
                            kind: TKind::Centre {
                                normal: [c * nx - s * ny, s * nx + c * ny, 0.0],
                                rcs: rcs_db(rng, 0.0, 10.0),
                            },
                            class,
                            material: m,
                        });
                        a += rng.gen_range(1.0..3.0);
                    }
                }
            }
            if class.is_vegetation() {
                let vol = 8.0 * half[0] * half[1] * half[2];
                let n = (vol * 0.5).ceil() as usize;
                for _ in 0..n {
                    let px = rng.gen_range(-half[0]..half[0]);
                    let py = rng.gen_range(-half[1]..half[1]);
                    let z = rng.gen_range(z0..(centre[2] + half[2]).max(z0 + 0.01));
                    out.push(Template {
                        pos: [centre[0] + c * px - s * py, centre[1] + s * px + c * py, z],
                        kind: TKind::Volume { volume: vol / n as f64 },
                        class,
                        material: m,
                    });
                }
            }
        }
        Shape::Cylinder { centre, radius, z0, z1 } => {
            let lo = z0.max(0.2);
            let hi = z1.min(4.0);
            let n = ((hi - lo) / 0.5).ceil().max(1.0) as usize;
            for k in 0..n {
                let z = lo + (k as f64 + 0.5) * (hi - lo) / n as f64;
                out.push(Template {
                    pos: [centre[0], centre[1], z],
                    kind: TKind::Cylinder { radius, count: n as f64 },
                    class,
                    material: m,
                });
            }
        }
        Shape::Sphere { centre, radius } => {
            let area = 4.0 * std::f64::consts::PI * radius * radius;
            let n = (area * density * 0.5).ceil() as usize;
            for _ in 0..n {
                let zc: f64 = rng.gen_range(-1.0..1.0);
                let ph: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
                let rr = (1.0 - zc * zc).sqrt();
                let nrm = [rr * ph.cos(), rr * ph.sin(), zc];
                out.push(Template {
                    pos: [centre[0] + radius * nrm[0], centre[1] + radius * nrm[1], centre[2] + radius * nrm[2]],
                    kind: TKind::Patch { normal: nrm, area: area / n as f64 },
                    class,
                    material: m,
                });
            }
            let vol = 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
            let nv = (vol * 0.3).ceil() as usize;
            for _ in 0..nv {
                let v = Vector3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
                if v.norm() > 1.0 {
                    continue;
                }
                out.push(Template {
                    pos: [centre[0] + radius * v.x, centre[1] + radius * v.y, centre[2] + radius * v.z],
                    kind: TKind::Volume { volume: vol / nv as f64 },
                    class,
                    material: m,
                });
            }
        }
    }
}
