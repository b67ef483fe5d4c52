//! The ground: a smooth height field z = h(x, y) (grade, cross-fall, a long hill wave and
//! speed humps), so that the road is not one plane.
//!
//! Intersection is a Lipschitz march: with |∇h| ≤ G, the function f(t) = z(t) − h(xy(t)) can
//! change at most L = |d_z| + G·|d_xy| per metre of ray, so a step of f/L can never jump over the
//! surface; near the surface a minimum step takes over and a sign change is refined by
//! bisection. The march starts where the ray enters the slab that bounds the residual around
//! the mean plane, so steep rays cost a handful of evaluations.
//! Precision of a hit: 1 mm (bisection).

use serde::{Deserialize, Serialize};

use super::shape::Ray;

/// A raised-cosine speed hump across a road: height `height_m` on the line through `point`
/// with direction `along` (unit), falling to 0 at ±`half_width_m` across the line, limited to
/// ±`half_length_m` along it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hump {
    /// A point on the crest line, m.
    pub point: [f64; 2],
    /// Unit direction of the crest line.
    pub along: [f64; 2],
    /// Crest height, m.
    pub height_m: f64,
    /// Half width across the crest, m.
    pub half_width_m: f64,
    /// Half length along the crest, m (the road's half width).
    pub half_length_m: f64,
}

impl Hump {
    fn eval(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        let (dx, dy) = (x - self.point[0], y - self.point[1]);
        let along = dx * self.along[0] + dy * self.along[1];
        let across = -dx * self.along[1] + dy * self.along[0];
        if along.abs() > self.half_length_m || across.abs() >= self.half_width_m {
            return (0.0, [0.0, 0.0]);
        }
        let u = std::f64::consts::PI * across / self.half_width_m;
        let h = 0.5 * self.height_m * (1.0 + u.cos());
        let dh_dacross = -0.5 * self.height_m * u.sin() * std::f64::consts::PI / self.half_width_m;
        (h, [-self.along[1] * dh_dacross, self.along[0] * dh_dacross])
    }
    fn max_slope(&self) -> f64 {
        0.5 * self.height_m * std::f64::consts::PI / self.half_width_m
    }
}

/// The height field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Terrain {
    /// Height at the origin, m.
    pub base_m: f64,
    /// Plane gradient (∂h/∂x, ∂h/∂y).
    pub grade: [f64; 2],
    /// Amplitude of the long wave, m.
    pub wave_amplitude_m: f64,
    /// Wave vector of the long wave (rad/m in x and y).
    pub wave_vector: [f64; 2],
    /// Phase of the long wave, rad.
    pub wave_phase: f64,
    /// Speed humps.
    pub humps: Vec<Hump>,
    max_gradient: f64,
    residual_bound: f64,
}

impl Terrain {
    /// Build a terrain and precompute its gradient and residual bounds.
    pub fn new(
        base_m: f64,
        grade: [f64; 2],
        wave_amplitude_m: f64,
        wave_vector: [f64; 2],
        wave_phase: f64,
        humps: Vec<Hump>,
    ) -> Self {
        let wave_k = (wave_vector[0].powi(2) + wave_vector[1].powi(2)).sqrt();
        let hump_slope = humps.iter().map(Hump::max_slope).fold(0.0, f64::max);
        let hump_height = humps.iter().map(|h| h.height_m.abs()).fold(0.0, f64::max);
        let max_gradient = (grade[0].powi(2) + grade[1].powi(2)).sqrt() + wave_amplitude_m.abs() * wave_k + hump_slope;
        // Humps do not overlap in the presets (they are spaced along the road), so one hump
        // height bounds their sum.
        let residual_bound = wave_amplitude_m.abs() + hump_height;
        Terrain { base_m, grade, wave_amplitude_m, wave_vector, wave_phase, humps, max_gradient, residual_bound }
    }

    /// A flat plane at height `z`.
    pub fn flat(z: f64) -> Self {
        Terrain::new(z, [0.0, 0.0], 0.0, [0.0, 0.0], 0.0, Vec::new())
    }

    /// Height h(x, y), m.
    pub fn height(&self, x: f64, y: f64) -> f64 {
        self.height_and_gradient(x, y).0
    }

    /// Height and gradient (∂h/∂x, ∂h/∂y).
    pub fn height_and_gradient(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        let phase = self.wave_vector[0] * x + self.wave_vector[1] * y + self.wave_phase;
        let (s, c) = phase.sin_cos();
        let mut h = self.base_m + self.grade[0] * x + self.grade[1] * y + self.wave_amplitude_m * s;
        let mut g = [
            self.grade[0] + self.wave_amplitude_m * c * self.wave_vector[0],
            self.grade[1] + self.wave_amplitude_m * c * self.wave_vector[1],
        ];
        for hump in &self.humps {
            let (hh, hg) = hump.eval(x, y);
            h += hh;
            g[0] += hg[0];
            g[1] += hg[1];
        }
        (h, g)
    }

    /// Upward unit normal at (x, y).
    pub fn normal(&self, x: f64, y: f64) -> nalgebra::Vector3<f64> {
        let (_, g) = self.height_and_gradient(x, y);
        nalgebra::Vector3::new(-g[0], -g[1], 1.0).normalize()
    }

    /// Upper bound of |∇h|.
    pub fn max_gradient(&self) -> f64 {
        self.max_gradient
    }

    /// Ray parameter beyond which the ray is below the lowest possible surface (so nothing on
    /// or above the ground can be hit any more), if it descends relative to the mean plane.
    pub fn below_all_after(&self, ray: &Ray) -> Option<f64> {
        let o = ray.origin;
        let d = ray.direction;
        let g0 = o.z - (self.base_m + self.grade[0] * o.x + self.grade[1] * o.y);
        let g1 = d.z - (self.grade[0] * d.x + self.grade[1] * d.y);
        if g1 < 0.0 {
            Some(((g0 + self.residual_bound + 1e-9) / -g1).max(0.0))
        } else {
            None
        }
    }

    /// First intersection of a ray (unit direction) with the surface at `t ∈ [0, t_max]`, m.
    /// A ray starting below the surface reports `t = 0`.
    pub fn intersect(&self, ray: &Ray, t_max: f64) -> Option<f64> {
        let o = ray.origin;
        let d = ray.direction;
        let f = |t: f64| o.z + t * d.z - self.height(o.x + t * d.x, o.y + t * d.y);
        // g(t) = z(t) − plane(t), linear in t; the surface lies within ±residual of the plane.
        let g0 = o.z - (self.base_m + self.grade[0] * o.x + self.grade[1] * o.y);
        let g1 = d.z - (self.grade[0] * d.x + self.grade[1] * d.y);
        let bound = self.residual_bound + 1e-9;
        let mut t_start = 0.0;
        if g0 > bound {
            if g1 >= 0.0 {
                return None;
            }
            t_start = (g0 - bound) / -g1;
        }
        // Past this the ray is below the lowest possible surface, so the hit is before it.
        let t_end = if g1 < 0.0 { ((g0 + bound) / -g1).min(t_max) } else { t_max };
        if t_start > t_end {
            return None;
        }
        let lipschitz = d.z.abs() + self.max_gradient * (d.x * d.x + d.y * d.y).sqrt() + 1e-12;
        let mut t = t_start;
        let mut ft = f(t);
        if ft <= 0.0 {
            return if t == 0.0 { Some(0.0) } else { Some(t) };
        }
        loop {
            // A floor on the step that grows with distance (2 cm + 0.5 % of t) keeps grazing
            // rays from crawling along the surface; it can only miss a dip narrower than the
            // step, and the terrain's features (humps ≥ 3.6 m, waves ≥ 90 m) are wider.
            let step = (ft / lipschitz).max(0.02 + 0.005 * t);
            let t_next = (t + step).min(t_end);
            let f_next = f(t_next);
            if f_next <= 0.0 {
                // Bracketed: bisect to ~1 mm.
                let (mut a, mut b) = (t, t_next);
                for _ in 0..24 {
                    if b - a < 1e-3 {
                        break;
                    }
                    let m = 0.5 * (a + b);
                    if f(m) > 0.0 {
                        a = m;
                    } else {
                        b = m;
                    }
                }
                return Some(0.5 * (a + b));
            }
            if t_next >= t_end {
                return None;
            }
            t = t_next;
            ft = f_next;
        }
    }
}
