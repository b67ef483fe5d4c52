//! The synthetic world: terrain, objects and routes, and its time snapshots for ray casting.
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

pub mod object;
pub mod path;
pub mod presets;
pub mod shape;
pub mod terrain;

use std::sync::Arc;

pub use object::{Material, Motion, Object, ObjectClass, ObjectState, Part, Reflector};
pub use path::{Path, Segment};
pub use presets::Preset;
pub use shape::{Ray, Shape, Span};
pub use terrain::{Hump, Terrain};

use crate::raycast::{Caster, GridLayout, PlacedPrim, PrimSet};

/// A road polygon for pictures and placement: a centreline and a half width.
#[derive(Clone, Debug, PartialEq)]
pub struct Road {
    /// Centreline.
    pub centreline: Arc<Path>,
    /// Half width of the carriageway, m.
    pub half_width_m: f64,
}

/// A generated scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Preset it came from.
    pub preset: Preset,
    /// Seed it was generated from.
    pub seed: u64,
    /// Ground.
    pub terrain: Terrain,
    /// Objects (index = id).
    pub objects: Vec<Object>,
    /// Roads (the first one carries the ego route).
    pub roads: Vec<Road>,
    /// The ego vehicle's route (centre of its lane).
    pub ego_route: Arc<Path>,
    /// Target cruise speed of the ego vehicle, m/s.
    pub ego_cruise_mps: f64,
    /// Where the ego vehicle stops and for how long: stop lines before junctions, as
    /// (arc length along `ego_route` of the stop line, m; wait, s). The ego's front bumper
    /// halts at the line ([`EgoTrajectory::simulate_with_stops`](crate::ego::EgoTrajectory::simulate_with_stops)).
    pub ego_stops: Vec<(f64, f64)>,
    layout: GridLayout,
    static_set: Arc<PrimSet>,
}

/// The world at one instant: the static index plus the moving actors placed at that time.
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// Time, s.
    pub time: f64,
    static_set: Arc<PrimSet>,
    dynamic_set: PrimSet,
    /// State of every object at this time (static ones included).
    pub states: Vec<ObjectState>,
}

impl Scene {
    /// Assemble a scene and index its static primitives.
    pub(crate) fn assemble(
        preset: Preset,
        seed: u64,
        terrain: Terrain,
        objects: Vec<Object>,
        roads: Vec<Road>,
        ego_route: Arc<Path>,
        ego_cruise_mps: f64,
    ) -> Scene {
        // Layout: everything the routes and objects cover plus a margin for actors.
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        let mut grow = |x: f64, y: f64| {
            lo = [lo[0].min(x), lo[1].min(y)];
            hi = [hi[0].max(x), hi[1].max(y)];
        };
        for r in &roads {
            for p in r.centreline.points() {
                grow(p[0], p[1]);
            }
        }
        for o in &objects {
            for part in &o.parts {
                let placed = place_part(part, &o.state_at(0.0, &terrain));
                let b = placed.aabb();
                grow(b.min[0], b.min[1]);
                grow(b.max[0], b.max[1]);
            }
        }
        let margin = 20.0;
        let layout =
            GridLayout::covering([lo[0] - margin, lo[1] - margin], [hi[0] + margin, hi[1] + margin], 2.0, 4_000_000);
        let mut prims = Vec::new();
        for o in objects.iter().filter(|o| !o.is_moving()) {
            push_prims(&mut prims, o, &o.state_at(0.0, &terrain));
        }
        let static_set = Arc::new(PrimSet::build(prims, layout));
        Scene {
            preset,
            seed,
            terrain,
            objects,
            roads,
            ego_route,
            ego_cruise_mps,
            ego_stops: Vec::new(),
            layout,
            static_set,
        }
    }

    /// The world at time `t`, s.
    pub fn snapshot(&self, t: f64) -> Snapshot {
        let states: Vec<ObjectState> = self.objects.iter().map(|o| o.state_at(t, &self.terrain)).collect();
        let mut prims = Vec::new();
        for o in self.objects.iter().filter(|o| o.is_moving()) {
            push_prims(&mut prims, o, &states[o.id as usize]);
        }
        Snapshot {
            time: t,
            static_set: self.static_set.clone(),
            dynamic_set: PrimSet::build(prims, self.layout),
            states,
        }
    }

    /// Move road users off collision courses with the ego vehicle: a moving object whose
    /// footprint comes within `margin_m` (longitudinal, lateral) of the ego's body box at any
    /// of the `(time, world ← vehicle pose)` samples gets its start offset `s0` shifted along
    /// its path by ±12, ±24, … ±120 m, the first shift that is clear; one with no clear shift
    /// keeps its course. Constant-speed actors know nothing of the ego, so without this a
    /// crossing car can drive through the ego's bonnet at a junction (a frame whose LiDAR
    /// sweep shows a car 1 m ahead across the whole field of view). `body` is the ego's box in
    /// the vehicle frame, x (min, max) and y (min, max), m. Returns how many were shifted and
    /// how many could not be cleared.
    pub fn keep_clear_of_ego(
        &mut self,
        samples: &[(f64, nalgebra::Isometry3<f64>)],
        body: ([f64; 2], [f64; 2]),
        margin_m: (f64, f64),
    ) -> (usize, usize) {
        let (bx, by) =
            ([body.0[0] - margin_m.0, body.0[1] + margin_m.0], [body.1[0] - margin_m.1, body.1[1] + margin_m.1]);
        // Inverse ego poses once: vehicle ← world, planar.
        let inv: Vec<(f64, [f64; 2], f64, f64)> = samples
            .iter()
            .map(|(t, pose)| {
                let (_, _, yaw) = pose.rotation.euler_angles();
                (*t, [pose.translation.x, pose.translation.y], yaw.cos(), yaw.sin())
            })
            .collect();
        let (mut shifted, mut stuck) = (0, 0);
        for i in 0..self.objects.len() {
            let Motion::Path { s0, .. } = self.objects[i].motion else { continue };
            let outline = footprint(&self.objects[i].parts);
            let hits = |o: &Object| {
                inv.iter().any(|&(t, origin, c, sn)| {
                    let st = o.state_at(t, &self.terrain);
                    let (oc, os) = (st.yaw.cos(), st.yaw.sin());
                    outline.iter().any(|q| {
                        let w = [
                            st.position[0] + oc * q[0] - os * q[1] - origin[0],
                            st.position[1] + os * q[0] + oc * q[1] - origin[1],
                        ];
                        let v = [c * w[0] + sn * w[1], -sn * w[0] + c * w[1]];
                        v[0] >= bx[0] && v[0] <= bx[1] && v[1] >= by[0] && v[1] <= by[1]
                    })
                })
            };
            if !hits(&self.objects[i]) {
                continue;
            }
            let mut cleared = false;
            for k in 1..=10 {
                for sign in [1.0, -1.0] {
                    let mut trial = self.objects[i].clone();
                    if let Motion::Path { s0: ref mut start, .. } = trial.motion {
                        *start = s0 + sign * 12.0 * k as f64;
                    }
                    if !hits(&trial) {
                        self.objects[i] = trial;
                        cleared = true;
                        break;
                    }
                }
                if cleared {
                    break;
                }
            }
            if cleared {
                shifted += 1;
            } else {
                stuck += 1;
            }
        }
        (shifted, stuck)
    }

    /// Number of primitives of static objects.
    pub fn static_primitive_count(&self) -> usize {
        self.static_set.prims().len()
    }
}

impl Snapshot {
    /// A ray caster over this snapshot and the scene's terrain.
    pub fn caster<'a>(&'a self, terrain: &'a Terrain) -> Caster<'a> {
        Caster { terrain, sets: [&self.static_set, &self.dynamic_set] }
    }
}

/// World-frame shape of a part given its object's state.
pub fn place_part(part: &Part, state: &ObjectState) -> Shape {
    part.shape.placed(state.position[0], state.position[1], state.ground_z, state.yaw)
}

fn push_prims(out: &mut Vec<PlacedPrim>, o: &Object, state: &ObjectState) {
    for part in &o.parts {
        let shape = place_part(part, state);
        out.push(PlacedPrim { shape, aabb: shape.aabb(), object: o.id, class: part.class, material: part.material });
    }
}

/// Points on an object's planar outline (object frame): box corners and edge midpoints,
/// cylinder and sphere rims at four headings.
fn footprint(parts: &[Part]) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    for p in parts {
        match p.shape {
            Shape::Box { centre, half, yaw } => {
                let (sn, c) = yaw.sin_cos();
                for (u, v) in [
                    (-1.0, -1.0),
                    (-1.0, 0.0),
                    (-1.0, 1.0),
                    (0.0, 1.0),
                    (1.0, 1.0),
                    (1.0, 0.0),
                    (1.0, -1.0),
                    (0.0, -1.0),
                ] {
                    let (x, y) = (u * half[0], v * half[1]);
                    out.push([centre[0] + c * x - sn * y, centre[1] + sn * x + c * y]);
                }
            }
            Shape::Cylinder { centre, radius, .. } => {
                out.extend(
                    [[radius, 0.0], [0.0, radius], [-radius, 0.0], [0.0, -radius]]
                        .map(|d| [centre[0] + d[0], centre[1] + d[1]]),
                );
            }
            Shape::Sphere { centre, radius } => {
                out.extend(
                    [[radius, 0.0], [0.0, radius], [-radius, 0.0], [0.0, -radius]]
                        .map(|d| [centre[0] + d[0], centre[1] + d[1]]),
                );
            }
        }
    }
    out
}
