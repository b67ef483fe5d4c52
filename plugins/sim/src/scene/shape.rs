//! Geometric primitives of the world and their ray intersections.
//!
//! Every primitive is either upright (a box that may only turn about the vertical axis, a
//! vertical cylinder) or a sphere, which is what roadside geometry needs and keeps each
//! intersection a few slab or quadratic tests. World frame: x east, y north, z up, metres.
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

/// A ray `origin + t·direction`, `t ≥ 0`; `direction` need not be unit (then `t` is in units of
/// its length), but all callers in this crate pass unit directions so `t` is metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Start point, world frame, m.
    pub origin: Point3<f64>,
    /// Direction (unit), world frame.
    pub direction: Vector3<f64>,
}

impl Ray {
    /// Point at parameter `t`.
    pub fn at(&self, t: f64) -> Point3<f64> {
        self.origin + self.direction * t
    }
}

/// Entry and exit of a ray through a closed primitive: `t_in ≤ t_out`; `t_in` may be negative
/// (origin inside). `normal` is the outward unit normal at the entry point (at the exit point
/// when the origin is inside).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Span {
    /// Entry parameter, m.
    pub t_in: f64,
    /// Exit parameter, m.
    pub t_out: f64,
    /// Outward unit normal at the first surface crossing with t ≥ 0.
    pub normal: Vector3<f64>,
}

impl Span {
    /// The first surface crossing at `t ≥ t_min`, if any.
    pub fn first_at_or_after(&self, t_min: f64) -> Option<f64> {
        if self.t_in >= t_min {
            Some(self.t_in)
        } else if self.t_out >= t_min {
            Some(self.t_out)
        } else {
            None
        }
    }
}

/// A primitive solid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// A box turned by `yaw` (radians, about +z) around its centre.
    Box {
        /// Centre, m.
        centre: [f64; 3],
        /// Half extents along its own x, y, z, m (all > 0).
        half: [f64; 3],
        /// Heading of its own x axis, radians from world +x towards +y.
        yaw: f64,
    },
    /// A vertical cylinder from `z0` to `z1`.
    Cylinder {
        /// Axis position (x, y), m.
        centre: [f64; 2],
        /// Radius, m.
        radius: f64,
        /// Bottom height, m.
        z0: f64,
        /// Top height, m.
        z1: f64,
    },
    /// A sphere.
    Sphere {
        /// Centre, m.
        centre: [f64; 3],
        /// Radius, m.
        radius: f64,
    },
}

/// Axis-aligned bounds (x, y, z) min and max.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lower corner, m.
    pub min: [f64; 3],
    /// Upper corner, m.
    pub max: [f64; 3],
}

impl Shape {
    /// Axis-aligned bounds.
    pub fn aabb(&self) -> Aabb {
        match *self {
            Shape::Box { centre, half, yaw } => {
                let (s, c) = yaw.sin_cos();
                let ex = (c * half[0]).abs() + (s * half[1]).abs();
                let ey = (s * half[0]).abs() + (c * half[1]).abs();
                Aabb {
                    min: [centre[0] - ex, centre[1] - ey, centre[2] - half[2]],
                    max: [centre[0] + ex, centre[1] + ey, centre[2] + half[2]],
                }
            }
            Shape::Cylinder { centre, radius, z0, z1 } => Aabb {
                min: [centre[0] - radius, centre[1] - radius, z0],
                max: [centre[0] + radius, centre[1] + radius, z1],
            },
            Shape::Sphere { centre, radius } => Aabb {
                min: [centre[0] - radius, centre[1] - radius, centre[2] - radius],
                max: [centre[0] + radius, centre[1] + radius, centre[2] + radius],
            },
        }
    }

    /// Whether all sizes are positive and finite.
    pub fn is_valid(&self) -> bool {
        let fin = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match *self {
            Shape::Box { centre, half, yaw } => {
                fin(&centre) && fin(&half) && yaw.is_finite() && half.iter().all(|&h| h > 0.0)
            }
            Shape::Cylinder { centre, radius, z0, z1 } => {
                fin(&centre) && radius > 0.0 && radius.is_finite() && z1 > z0 && z0.is_finite() && z1.is_finite()
            }
            Shape::Sphere { centre, radius } => fin(&centre) && radius > 0.0 && radius.is_finite(),
        }
    }

    /// Move the shape by a planar rigid motion: rotate by `yaw` about the origin, then translate
    /// by `(dx, dy, dz)`. Used to place object-frame shapes in the world.
    pub fn placed(&self, dx: f64, dy: f64, dz: f64, yaw: f64) -> Shape {
        let (s, c) = yaw.sin_cos();
        let rot = |x: f64, y: f64| (c * x - s * y + dx, s * x + c * y + dy);
        match *self {
            Shape::Box { centre, half, yaw: y0 } => {
                let (x, y) = rot(centre[0], centre[1]);
                Shape::Box { centre: [x, y, centre[2] + dz], half, yaw: y0 + yaw }
            }
            Shape::Cylinder { centre, radius, z0, z1 } => {
                let (x, y) = rot(centre[0], centre[1]);
                Shape::Cylinder { centre: [x, y], radius, z0: z0 + dz, z1: z1 + dz }
            }
            Shape::Sphere { centre, radius } => {
                let (x, y) = rot(centre[0], centre[1]);
                Shape::Sphere { centre: [x, y, centre[2] + dz], radius }
            }
        }
    }

    /// Ray intersection span, if the infinite line meets the solid with `t_out ≥ 0`.
    pub fn intersect(&self, ray: &Ray) -> Option<Span> {
        match *self {
            Shape::Box { centre, half, yaw } => intersect_box(ray, centre, half, yaw),
            Shape::Cylinder { centre, radius, z0, z1 } => intersect_cylinder(ray, centre, radius, z0, z1),
            Shape::Sphere { centre, radius } => intersect_sphere(ray, centre, radius),
        }
    }

    /// Whether a point lies inside (bounds included).
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        match *self {
            Shape::Box { centre, half, yaw } => {
                let (s, c) = yaw.sin_cos();
                let (dx, dy) = (p.x - centre[0], p.y - centre[1]);
                let lx = c * dx + s * dy;
                let ly = -s * dx + c * dy;
                lx.abs() <= half[0] && ly.abs() <= half[1] && (p.z - centre[2]).abs() <= half[2]
            }
            Shape::Cylinder { centre, radius, z0, z1 } => {
                let (dx, dy) = (p.x - centre[0], p.y - centre[1]);
                dx * dx + dy * dy <= radius * radius && p.z >= z0 && p.z <= z1
            }
            Shape::Sphere { centre, radius } => (p - Point3::from(centre)).norm_squared() <= radius * radius,
        }
    }
}

fn intersect_box(ray: &Ray, centre: [f64; 3], half: [f64; 3], yaw: f64) -> Option<Span> {
    let (s, c) = yaw.sin_cos();
    let (ox, oy, oz) = (ray.origin.x - centre[0], ray.origin.y - centre[1], ray.origin.z - centre[2]);
    // Ray in box coordinates (rotate by −yaw).
    let o = [c * ox + s * oy, -s * ox + c * oy, oz];
    let d = [c * ray.direction.x + s * ray.direction.y, -s * ray.direction.x + c * ray.direction.y, ray.direction.z];
    let mut t_in = f64::NEG_INFINITY;
    let mut t_out = f64::INFINITY;
    let mut axis_in = 0usize;
    let mut sign_in = 0.0;
    let mut axis_out = 0usize;
    let mut sign_out = 0.0;
    for k in 0..3 {
        if d[k].abs() < 1e-15 {
            if o[k].abs() > half[k] {
                return None;
            }
            continue;
        }
        let inv = 1.0 / d[k];
        let mut t0 = (-half[k] - o[k]) * inv;
        let mut t1 = (half[k] - o[k]) * inv;
        // Entering through the face whose outward normal opposes the direction.
        let mut s0 = -1.0;
        let mut s1 = 1.0;
        if t0 > t1 {
            std::mem::swap(&mut t0, &mut t1);
            std::mem::swap(&mut s0, &mut s1);
        }
        if t0 > t_in {
            t_in = t0;
            axis_in = k;
            sign_in = s0;
        }
        if t1 < t_out {
            t_out = t1;
            axis_out = k;
            sign_out = s1;
        }
        if t_in > t_out {
            return None;
        }
    }
    if t_out < 0.0 {
        return None;
    }
    let (axis, sign) = if t_in >= 0.0 { (axis_in, sign_in) } else { (axis_out, sign_out) };
    let local = match axis {
        0 => [sign, 0.0, 0.0],
        1 => [0.0, sign, 0.0],
        _ => [0.0, 0.0, sign],
    };
    let normal = Vector3::new(c * local[0] - s * local[1], s * local[0] + c * local[1], local[2]);
    Some(Span { t_in, t_out, normal })
}

fn intersect_cylinder(ray: &Ray, centre: [f64; 2], radius: f64, z0: f64, z1: f64) -> Option<Span> {
    let (ox, oy) = (ray.origin.x - centre[0], ray.origin.y - centre[1]);
    let (dx, dy) = (ray.direction.x, ray.direction.y);
    let a = dx * dx + dy * dy;
    // Side wall interval.
    let (mut t_in, mut t_out, mut n_in, mut n_out);
    if a < 1e-18 {
        if ox * ox + oy * oy > radius * radius {
            return None;
        }
        t_in = f64::NEG_INFINITY;
        t_out = f64::INFINITY;
        n_in = Vector3::zeros();
        n_out = Vector3::zeros();
    } else {
        let b = ox * dx + oy * dy;
        let cc = ox * ox + oy * oy - radius * radius;
        let disc = b * b - a * cc;
        if disc < 0.0 {
            return None;
        }
        let sq = disc.sqrt();
        t_in = (-b - sq) / a;
        t_out = (-b + sq) / a;
        let side_normal = |t: f64| Vector3::new((ox + t * dx) / radius, (oy + t * dy) / radius, 0.0);
        n_in = side_normal(t_in);
        n_out = side_normal(t_out);
    }
    // Cap slab.
    let dz = ray.direction.z;
    let oz = ray.origin.z;
    if dz.abs() < 1e-15 {
        if oz < z0 || oz > z1 {
            return None;
        }
    } else {
        let mut ta = (z0 - oz) / dz;
        let mut tb = (z1 - oz) / dz;
        let mut na = Vector3::new(0.0, 0.0, -1.0);
        let mut nb = Vector3::new(0.0, 0.0, 1.0);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
            std::mem::swap(&mut na, &mut nb);
        }
        if ta > t_in {
            t_in = ta;
            n_in = na;
        }
        if tb < t_out {
            t_out = tb;
            n_out = nb;
        }
    }
    if t_in > t_out || t_out < 0.0 {
        return None;
    }
    let normal = if t_in >= 0.0 { n_in } else { n_out };
    Some(Span { t_in, t_out, normal })
}

fn intersect_sphere(ray: &Ray, centre: [f64; 3], radius: f64) -> Option<Span> {
    let oc = ray.origin - Point3::from(centre);
    let a = ray.direction.norm_squared();
    let b = oc.dot(&ray.direction);
    let c = oc.norm_squared() - radius * radius;
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let t_in = (-b - sq) / a;
    let t_out = (-b + sq) / a;
    if t_out < 0.0 {
        return None;
    }
    let t = if t_in >= 0.0 { t_in } else { t_out };
    let normal = (oc + ray.direction * t) / radius;
    Some(Span { t_in, t_out, normal })
}
