//! Ray casting against the world: a uniform 2-D grid over the primitives plus the terrain
//! height field.
//!
//! Roadside worlds are flat and wide: almost everything stands on the ground within a few
//! metres of height, so a uniform grid in (x, y) with 2 m cells (each with the z range of its
//! contents) is as good as a BVH and far simpler. A ray walks the cells it crosses (2-D DDA,
//! Amanatides & Woo), skips cells whose z range it passes above or below, tests the
//! primitives listed in a cell and stops as soon as the nearest hit lies inside the cells
//! already visited. The terrain is intersected afterwards, up to the nearest object hit
//! ([`Terrain::intersect`]). Static primitives are indexed once per scene, moving actors once
//! per time step on the same cell layout, and a ray visits both lists in one walk.
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

use nalgebra::Vector3;

use crate::scene::object::{Material, ObjectClass};
use crate::scene::shape::{Aabb, Ray, Shape, Span};
use crate::scene::terrain::Terrain;

/// A primitive placed in the world with its owner.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlacedPrim {
    /// World-frame shape.
    pub shape: Shape,
    /// Its bounds.
    pub aabb: Aabb,
    /// Owning object id.
    pub object: u32,
    /// Part class.
    pub class: ObjectClass,
    /// Part material.
    pub material: Material,
}

/// Cell layout of a uniform grid over (x, y).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridLayout {
    /// Lower-left corner, m.
    pub origin: [f64; 2],
    /// Cell edge, m.
    pub cell_m: f64,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
}

impl GridLayout {
    /// A layout covering `[min, max]` with cells of about `cell_m` (enlarged so that the grid
    /// has at most `max_cells` cells).
    pub fn covering(min: [f64; 2], max: [f64; 2], cell_m: f64, max_cells: usize) -> GridLayout {
        let w = (max[0] - min[0]).max(cell_m);
        let h = (max[1] - min[1]).max(cell_m);
        let mut cell = cell_m;
        while (w / cell).ceil() * (h / cell).ceil() > max_cells as f64 {
            cell *= 1.25;
        }
        GridLayout { origin: min, cell_m: cell, nx: (w / cell).ceil() as usize, ny: (h / cell).ceil() as usize }
    }

    fn cell_range(&self, aabb: &Aabb) -> Option<(usize, usize, usize, usize)> {
        let fx0 = ((aabb.min[0] - self.origin[0]) / self.cell_m).floor();
        let fy0 = ((aabb.min[1] - self.origin[1]) / self.cell_m).floor();
        let fx1 = ((aabb.max[0] - self.origin[0]) / self.cell_m).floor();
        let fy1 = ((aabb.max[1] - self.origin[1]) / self.cell_m).floor();
        if fx1 < 0.0 || fy1 < 0.0 || fx0 >= self.nx as f64 || fy0 >= self.ny as f64 {
            return None;
        }
        let c = |v: f64, n: usize| v.clamp(0.0, (n - 1) as f64) as usize;
        Some((c(fx0, self.nx), c(fy0, self.ny), c(fx1, self.nx), c(fy1, self.ny)))
    }
}

/// Primitives indexed on a grid layout (CSR lists per cell plus per-cell z bounds).
#[derive(Clone, Debug)]
pub struct PrimSet {
    prims: Vec<PlacedPrim>,
    layout: GridLayout,
    start: Vec<u32>,
    items: Vec<u32>,
    zmin: Vec<f32>,
    zmax: Vec<f32>,
    /// Highest point of all primitives, m.
    zmax_all: f64,
    /// Primitives outside the layout, tested on every ray (normally none).
    outside: Vec<u32>,
}

impl PrimSet {
    /// Index primitives on a layout.
    pub fn build(prims: Vec<PlacedPrim>, layout: GridLayout) -> PrimSet {
        let ncell = layout.nx * layout.ny;
        let mut count = vec![0u32; ncell + 1];
        let mut outside = Vec::new();
        let mut zmin = vec![f32::INFINITY; ncell];
        let mut zmax = vec![f32::NEG_INFINITY; ncell];
        for (i, p) in prims.iter().enumerate() {
            match layout.cell_range(&p.aabb) {
                Some((x0, y0, x1, y1)) => {
                    for iy in y0..=y1 {
                        for ix in x0..=x1 {
                            let c = iy * layout.nx + ix;
                            count[c + 1] += 1;
                            zmin[c] = zmin[c].min(p.aabb.min[2] as f32);
                            zmax[c] = zmax[c].max(p.aabb.max[2] as f32);
                        }
                    }
                }
                None => outside.push(i as u32),
            }
        }
        for c in 0..ncell {
            count[c + 1] += count[c];
        }
        let start = count.clone();
        let mut fill = count;
        let mut items = vec![0u32; start[ncell] as usize];
        for (i, p) in prims.iter().enumerate() {
            if let Some((x0, y0, x1, y1)) = layout.cell_range(&p.aabb) {
                for iy in y0..=y1 {
                    for ix in x0..=x1 {
                        let c = iy * layout.nx + ix;
                        items[fill[c] as usize] = i as u32;
                        fill[c] += 1;
                    }
                }
            }
        }
        let zmax_all = prims.iter().map(|p| p.aabb.max[2]).fold(f64::NEG_INFINITY, f64::max);
        PrimSet { prims, layout, start, items, zmin, zmax, zmax_all, outside }
    }

    /// The primitives.
    pub fn prims(&self) -> &[PlacedPrim] {
        &self.prims
    }

    /// The layout.
    pub fn layout(&self) -> &GridLayout {
        &self.layout
    }

    fn cell(&self, c: usize) -> &[u32] {
        &self.items[self.start[c] as usize..self.start[c + 1] as usize]
    }
}

/// What a ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HitTarget {
    /// The terrain.
    Ground,
    /// A primitive: which set (0 static, 1 dynamic) and index.
    Prim {
        /// Set index.
        set: u8,
        /// Index in the set.
        index: u32,
    },
}

/// A ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter (distance for unit directions), m.
    pub t: f64,
    /// Outward unit normal at the hit.
    pub normal: Vector3<f64>,
    /// What was hit.
    pub target: HitTarget,
}

/// A ray caster over a terrain and up to two primitive sets sharing one layout.
#[derive(Clone, Copy, Debug)]
pub struct Caster<'a> {
    /// The ground.
    pub terrain: &'a Terrain,
    /// Static and dynamic primitive sets (same layout).
    pub sets: [&'a PrimSet; 2],
}

impl<'a> Caster<'a> {
    /// The primitive a hit refers to.
    pub fn prim(&self, set: u8, index: u32) -> &'a PlacedPrim {
        &self.sets[set as usize].prims[index as usize]
    }

    /// Nearest hit in `[0, t_max]` among primitives for which `accept(prim, t)` holds, and the
    /// terrain.
    pub fn cast(&self, ray: &Ray, t_max: f64, accept: impl Fn(&PlacedPrim, f64) -> bool) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut best_t = t_max;
        // Objects stand on the ground: once the ray is below the lowest possible surface, or
        // above the highest primitive while climbing, no object can be hit any more.
        let t_objects = self.terrain.below_all_after(ray).map_or(t_max, |t| t.min(t_max));
        let zmax_all = self.sets[0].zmax_all.max(self.sets[1].zmax_all);
        let test = |set: u8, idx: u32, best_t: &mut f64, best: &mut Option<Hit>| {
            let p = &self.sets[set as usize].prims[idx as usize];
            if let Some(span) = p.shape.intersect(ray) {
                if let Some(t) = span.first_at_or_after(0.0) {
                    if t < *best_t && accept(p, t) {
                        *best_t = t;
                        *best = Some(Hit { t, normal: span.normal, target: HitTarget::Prim { set, index: idx } });
                    }
                }
            }
        };
        for (s, set) in self.sets.iter().enumerate() {
            for &i in &set.outside {
                test(s as u8, i, &mut best_t, &mut best);
            }
        }
        self.walk(ray, t_objects, |cell, t0, t1| {
            let z0 = ray.origin.z + ray.direction.z * t0;
            let z1 = ray.origin.z + ray.direction.z * t1;
            if ray.direction.z > 0.0 && z0 > zmax_all {
                return false;
            }
            let (zlo, zhi) = if z0 < z1 { (z0, z1) } else { (z1, z0) };
            for (s, set) in self.sets.iter().enumerate() {
                if set.start[cell] == set.start[cell + 1] {
                    continue;
                }
                if zlo > set.zmax[cell] as f64 || zhi < set.zmin[cell] as f64 {
                    continue;
                }
                for &i in set.cell(cell) {
                    test(s as u8, i, &mut best_t, &mut best);
                }
            }
            // Stop once the nearest hit lies within the cells already walked.
            best_t > t1
        });
        if let Some(t) = self.terrain.intersect(ray, best_t) {
            if t <= best_t {
                let p = ray.at(t);
                return Some(Hit { t, normal: self.terrain.normal(p.x, p.y), target: HitTarget::Ground });
            }
        }
        best
    }

    /// The same answer as [`Caster::cast`] by testing every primitive (the reference).
    pub fn cast_brute_force(&self, ray: &Ray, t_max: f64, accept: impl Fn(&PlacedPrim, f64) -> bool) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut best_t = t_max;
        for (s, set) in self.sets.iter().enumerate() {
            for (i, p) in set.prims.iter().enumerate() {
                if let Some(span) = p.shape.intersect(ray) {
                    if let Some(t) = span.first_at_or_after(0.0) {
                        if t < best_t && accept(p, t) {
                            best_t = t;
                            best = Some(Hit {
                                t,
                                normal: span.normal,
                                target: HitTarget::Prim { set: s as u8, index: i as u32 },
                            });
                        }
                    }
                }
            }
        }
        if let Some(t) = self.terrain.intersect(ray, best_t) {
            if t <= best_t {
                let p = ray.at(t);
                return Some(Hit { t, normal: self.terrain.normal(p.x, p.y), target: HitTarget::Ground });
            }
        }
        best
    }

    /// Visit every primitive whose span overlaps `[0, t_max]` along the ray, once each, with
    /// its span. `scratch` holds visited ids (cleared here; kept by the caller to avoid
    /// allocating per ray).
    pub fn for_each_span(&self, ray: &Ray, t_max: f64, scratch: &mut Vec<u64>, mut f: impl FnMut(&PlacedPrim, Span)) {
        scratch.clear();
        let mut visit = |set: usize, idx: u32, scratch: &mut Vec<u64>| {
            let key = ((set as u64) << 32) | idx as u64;
            if scratch.contains(&key) {
                return;
            }
            scratch.push(key);
            let p = &self.sets[set].prims[idx as usize];
            if let Some(span) = p.shape.intersect(ray) {
                if span.t_in <= t_max && span.t_out >= 0.0 {
                    f(p, span);
                }
            }
        };
        for (s, set) in self.sets.iter().enumerate() {
            for &i in &set.outside {
                visit(s, i, scratch);
            }
        }
        self.walk(ray, t_max, |cell, t0, t1| {
            let z0 = ray.origin.z + ray.direction.z * t0;
            let z1 = ray.origin.z + ray.direction.z * t1;
            let (zlo, zhi) = if z0 < z1 { (z0, z1) } else { (z1, z0) };
            for (s, set) in self.sets.iter().enumerate() {
                if set.start[cell] == set.start[cell + 1] || zlo > set.zmax[cell] as f64 || zhi < set.zmin[cell] as f64
                {
                    continue;
                }
                for &i in set.cell(cell) {
                    visit(s, i, scratch);
                }
            }
            true
        });
    }

    /// 2-D DDA over the cells the ray's (x, y) projection crosses within `[0, t_max]`, calling
    /// `visit(cell, t_enter, t_exit)` until it returns false.
    fn walk(&self, ray: &Ray, t_max: f64, mut visit: impl FnMut(usize, f64, f64) -> bool) {
        let l = self.sets[0].layout;
        let (ox, oy) = (ray.origin.x - l.origin[0], ray.origin.y - l.origin[1]);
        let (dx, dy) = (ray.direction.x, ray.direction.y);
        let (w, h) = (l.nx as f64 * l.cell_m, l.ny as f64 * l.cell_m);
        // Clip to the grid rectangle.
        let mut t0 = 0.0f64;
        let mut t1 = t_max;
        for (o, d, size) in [(ox, dx, w), (oy, dy, h)] {
            if d.abs() < 1e-12 {
                if o < 0.0 || o >= size {
                    return;
                }
            } else {
                let (a, b) = ((0.0 - o) / d, (size - o) / d);
                let (a, b) = if a < b { (a, b) } else { (b, a) };
                t0 = t0.max(a);
                t1 = t1.min(b);
            }
        }
        if t0 > t1 {
            return;
        }
        let px = ox + dx * t0;
        let py = oy + dy * t0;
        let mut ix = ((px / l.cell_m).floor() as isize).clamp(0, l.nx as isize - 1);
        let mut iy = ((py / l.cell_m).floor() as isize).clamp(0, l.ny as isize - 1);
        let step_x: isize = if dx > 0.0 { 1 } else { -1 };
        let step_y: isize = if dy > 0.0 { 1 } else { -1 };
        let inf = f64::INFINITY;
        let t_delta_x = if dx.abs() > 1e-12 { l.cell_m / dx.abs() } else { inf };
        let t_delta_y = if dy.abs() > 1e-12 { l.cell_m / dy.abs() } else { inf };
        let mut t_next_x = if dx.abs() > 1e-12 {
            let bx = if dx > 0.0 { (ix + 1) as f64 * l.cell_m } else { ix as f64 * l.cell_m };
            (bx - ox) / dx
        } else {
            inf
        };
        let mut t_next_y = if dy.abs() > 1e-12 {
            let by = if dy > 0.0 { (iy + 1) as f64 * l.cell_m } else { iy as f64 * l.cell_m };
            (by - oy) / dy
        } else {
            inf
        };
        let mut t_cur = t0;
        loop {
            let t_exit = t_next_x.min(t_next_y).min(t1);
            let cell = iy as usize * l.nx + ix as usize;
            if !visit(cell, t_cur, t_exit) || t_exit >= t1 {
                return;
            }
            t_cur = t_exit;
            if t_next_x < t_next_y {
                ix += step_x;
                t_next_x += t_delta_x;
                if ix < 0 || ix >= l.nx as isize {
                    return;
                }
            } else {
                iy += step_y;
                t_next_y += t_delta_y;
                if iy < 0 || iy >= l.ny as isize {
                    return;
                }
            }
        }
    }
}
