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
        Scene { preset, seed, terrain, objects, roads, ego_route, ego_cruise_mps, layout, static_set }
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
