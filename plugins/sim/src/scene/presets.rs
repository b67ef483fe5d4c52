//! Seven named scene presets in the spirit of the RaDelft recordings, each generated from a
//! seed (same seed and parameters → the same scene, bit for bit).
//!
//! Scene numbers (RaDelft split convention: train 1, 3, 4, 5, 7; validation 2; test 6):
//!
//! | # | preset | split | character |
//! |---|---|---|---|
//! | 1 | `open-road` | train | rural road, guard rail, sparse poles: long views, many no-hit columns |
//! | 2 | `suburban-trees` | validation | curves, tree rows, hedges, detached houses set back |
//! | 3 | `urban-canyon` | train | continuous facades, parked cars both sides, pedestrians, cross streets every ~130 m |
//! | 4 | `campus-cyclists` | train | many cyclists and pedestrians, open lawns: sparse trees, fences far back that come and go, low buildings |
//! | 5 | `parking-lot` | train | rows of parked cars, lamp posts, slow ego |
//! | 6 | `junction-traffic` | test | junctions every ~90 m with cross traffic, dense traffic (cars ahead at about the ego's speed, many oncoming), detached buildings set back 6–26 m with frequent gaps, corners that follow the street's layout |
//! | 7 | `mixed` | train | all of the above in turn |
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

use std::collections::HashMap;
use std::f64::consts::{FRAC_PI_2, PI};
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::object::{Motion, Object, ObjectClass, Part};
use super::path::{Path, Segment};
use super::shape::Shape;
use super::terrain::{Hump, Terrain};
use super::{Road, Scene};
use crate::error::SimError;

/// A named scene preset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// Scene 1: open road.
    OpenRoad,
    /// Scene 2: suburban with trees.
    SuburbanTrees,
    /// Scene 3: urban canyon.
    UrbanCanyon,
    /// Scene 4: campus with cyclists.
    CampusCyclists,
    /// Scene 5: parking lot.
    ParkingLot,
    /// Scene 6: junctions with traffic.
    JunctionTraffic,
    /// Scene 7: mixed.
    Mixed,
}

/// Dataset split of a scene number.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Split {
    /// Training.
    Train,
    /// Validation.
    Validation,
    /// Test.
    Test,
}

impl Preset {
    /// All presets in scene-number order (index + 1 = scene number).
    pub const ALL: [Preset; 7] = [
        Preset::OpenRoad,
        Preset::SuburbanTrees,
        Preset::UrbanCanyon,
        Preset::CampusCyclists,
        Preset::ParkingLot,
        Preset::JunctionTraffic,
        Preset::Mixed,
    ];

    /// Scene number 1..7.
    pub fn scene_number(self) -> usize {
        Preset::ALL.iter().position(|&p| p == self).map(|i| i + 1).unwrap_or(0)
    }

    /// Preset of a scene number 1..7.
    pub fn from_scene_number(n: usize) -> Result<Preset, SimError> {
        if (1..=7).contains(&n) {
            Ok(Preset::ALL[n - 1])
        } else {
            Err(SimError::config("scene", format!("scene number {n} is outside 1..7")))
        }
    }

    /// Kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            Preset::OpenRoad => "open-road",
            Preset::SuburbanTrees => "suburban-trees",
            Preset::UrbanCanyon => "urban-canyon",
            Preset::CampusCyclists => "campus-cyclists",
            Preset::ParkingLot => "parking-lot",
            Preset::JunctionTraffic => "junction-traffic",
            Preset::Mixed => "mixed",
        }
    }

    /// Look a preset up by its name.
    pub fn from_name(name: &str) -> Result<Preset, SimError> {
        Preset::ALL.iter().copied().find(|p| p.name() == name).ok_or_else(|| {
            SimError::config(
                "preset",
                format!(
                    "unknown preset `{name}` (known: {})",
                    Preset::ALL.iter().map(|p| p.name()).collect::<Vec<_>>().join(", ")
                ),
            )
        })
    }

    /// RaDelft-style split: train 1, 3, 4, 5, 7; validation 2; test 6.
    pub fn split(self) -> Split {
        match self.scene_number() {
            2 => Split::Validation,
            6 => Split::Test,
            _ => Split::Train,
        }
    }
}

/// Scene generation parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneParams {
    /// Multiplier of static object densities (1 = the preset's own), ≥ 0.
    pub object_density: f64,
    /// Multiplier of moving-actor densities (cars ahead and oncoming, cross traffic,
    /// pedestrians, cyclists), ≥ 0; 1 = the presets' own base rates. Default 3 (the world the
    /// shipped models were trained on, `training/sim_data.json`): a road user is in front of
    /// the radar in most urban frames.
    pub actor_density: f64,
    /// Length of the ego route, m (> 0); the source sizes it from the frame count when it
    /// builds the scene.
    pub route_length_m: f64,
    /// Start the route at a random point of its first straight instead of its beginning
    /// (default true). Seeds then differ far more: mean per-column first-return profile
    /// correlation between seeds 0 and 1 of the compact 7 × 100 set 0.68 without, 0.17 with
    /// (`radar-ogm baselines --compare`). Without it every recording starts at the beginning
    /// of a long straight. Road users yield to the ego
    /// ([`Scene::keep_clear_of_ego`](super::Scene::keep_clear_of_ego)); before they did, a
    /// crossing car could drive through the ego's bonnet at a random-phase junction, and
    /// junction-traffic's labels fell to 96.8 % agreement with the simulator truth.
    pub random_start_phase: bool,
}

impl Default for SceneParams {
    fn default() -> Self {
        SceneParams { object_density: 1.0, actor_density: 3.0, route_length_m: 400.0, random_start_phase: true }
    }
}

impl SceneParams {
    /// Check the values.
    pub fn validate(&self) -> Result<(), SimError> {
        for (field, v) in [("scene.object_density", self.object_density), ("scene.actor_density", self.actor_density)] {
            radar_ogm::check::non_negative(field, v)?;
        }
        if !(self.route_length_m.is_finite() && self.route_length_m >= 50.0 && self.route_length_m <= 20_000.0) {
            return Err(SimError::config(
                "scene.route_length_m",
                format!("must be in 50..20000 m, got {}", self.route_length_m),
            ));
        }
        Ok(())
    }
}

/// Setback from the kerb, length range, depth, height range, probability of a gap (m).
type BuildingRow = (f64, [f64; 2], f64, [f64; 2], f64);

/// What a preset puts along its roads (densities per 100 m of road and side).
#[derive(Clone, Debug)]
struct Spec {
    half_width: f64,
    kerbs: bool,
    sidewalk: f64,
    /// (setback from the kerb, length range, depth, height range, probability of a gap).
    buildings: Option<BuildingRow>,
    parked_per_100m: f64,
    /// Parked perpendicular in rows (parking lot) rather than along the kerb.
    parking_rows: bool,
    tree_spacing: Option<f64>,
    tree_offset: f64,
    hedge_prob: f64,
    hedge_offset: f64,
    pole_spacing: Option<f64>,
    guard_rail: bool,
    fence_offset: Option<f64>,
    peds_per_100m: f64,
    cyclists_per_100m: f64,
    cars_ahead_per_100m: f64,
    cars_oncoming_per_100m: f64,
    /// Speed range of the cars ahead as a fraction of the cruise speed (plus 0.5 m/s).
    ahead_speed: [f64; 2],
    junction_spacing: Option<f64>,
    /// Range of the first junction's arc length along the route, m.
    first_junction_m: [f64; 2],
    cross_traffic: usize,
    cruise: f64,
    grade: f64,
    wave: f64,
    humps_per_100m: f64,
    /// Per-100 m-segment road half-width range per side, m.
    hw_range: [f64; 2],
    /// Per-segment building setback range from the sidewalk, m.
    setback_range: [f64; 2],
    /// Probability that a segment side has no buildings at all (a gap, a park, a field).
    empty_side_prob: f64,
    /// Roadside objects (bins, bollards, signs, poles, parked bicycles, hedges, trees) per 100 m.
    roadside_per_100m: [f64; 2],
    /// Sparse far structure (tree lines, hedges, farm buildings, rails that come and go).
    far_structure: bool,
    /// Corner buildings along a junction's cross road follow the main road's segment layout on
    /// their side (built or not, its setback) instead of standing on every corner at the
    /// preset's own setback.
    corners_follow_layout: bool,
}

fn spec(p: Preset) -> Spec {
    let base = Spec {
        half_width: 3.5,
        kerbs: true,
        sidewalk: 2.5,
        buildings: None,
        parked_per_100m: 0.0,
        parking_rows: false,
        tree_spacing: None,
        tree_offset: 4.5,
        hedge_prob: 0.0,
        hedge_offset: 6.0,
        pole_spacing: Some(35.0),
        guard_rail: false,
        fence_offset: None,
        peds_per_100m: 0.0,
        cyclists_per_100m: 0.0,
        cars_ahead_per_100m: 0.3,
        cars_oncoming_per_100m: 0.8,
        ahead_speed: [1.05, 1.3],
        junction_spacing: None,
        first_junction_m: [40.0, 70.0],
        cross_traffic: 0,
        cruise: 9.0,
        grade: 0.01,
        wave: 0.3,
        humps_per_100m: 0.0,
        hw_range: [2.5, 6.0],
        setback_range: [0.0, 12.0],
        empty_side_prob: 0.2,
        roadside_per_100m: [2.0, 10.0],
        far_structure: false,
        corners_follow_layout: false,
    };
    match p {
        Preset::OpenRoad => Spec {
            half_width: 3.75,
            kerbs: false,
            sidewalk: 0.0,
            pole_spacing: Some(60.0),
            guard_rail: true,
            cars_ahead_per_100m: 0.15,
            cars_oncoming_per_100m: 0.4,
            cruise: 13.5,
            grade: 0.02,
            wave: 0.6,
            hw_range: [3.0, 5.5],
            roadside_per_100m: [1.0, 4.0],
            far_structure: true,
            ..base
        },
        Preset::SuburbanTrees => Spec {
            buildings: Some((9.0, [9.0, 14.0], 10.0, [5.0, 8.0], 0.35)),
            parked_per_100m: 4.0,
            tree_spacing: Some(11.0),
            hedge_prob: 0.7,
            hedge_offset: 5.5,
            peds_per_100m: 1.0,
            cyclists_per_100m: 0.5,
            cruise: 9.0,
            humps_per_100m: 0.4,
            hw_range: [2.5, 5.0],
            setback_range: [2.0, 16.0],
            empty_side_prob: 0.25,
            ..base
        },
        Preset::UrbanCanyon => Spec {
            half_width: 3.25,
            sidewalk: 3.0,
            buildings: Some((3.0, [12.0, 30.0], 12.0, [10.0, 22.0], 0.1)),
            parked_per_100m: 13.0,
            pole_spacing: Some(22.0),
            peds_per_100m: 4.0,
            cyclists_per_100m: 1.0,
            cars_ahead_per_100m: 0.5,
            cars_oncoming_per_100m: 1.5,
            cruise: 7.5,
            grade: 0.015,
            wave: 0.2,
            humps_per_100m: 0.3,
            hw_range: [2.5, 4.5],
            setback_range: [0.0, 4.0],
            empty_side_prob: 0.1,
            // Cross streets of a city block grid (no cross traffic of their own), the first
            // anywhere in the first block.
            junction_spacing: Some(130.0),
            first_junction_m: [40.0, 170.0],
            ..base
        },
        // Open lawns between the road and the buildings: the fence stands 16 m from the kerb
        // and trees every 20 m, so long side columns are common (the thesis' scene 4 is its
        // second hardest held-out scene, 6.50 m).
        Preset::CampusCyclists => Spec {
            buildings: Some((14.0, [20.0, 40.0], 15.0, [6.0, 12.0], 0.3)),
            tree_spacing: Some(20.0),
            tree_offset: 5.0,
            fence_offset: Some(16.0),
            pole_spacing: Some(25.0),
            peds_per_100m: 5.0,
            cyclists_per_100m: 6.0,
            cars_ahead_per_100m: 0.1,
            cars_oncoming_per_100m: 0.3,
            cruise: 5.5,
            humps_per_100m: 0.5,
            hw_range: [2.5, 5.0],
            setback_range: [3.0, 20.0],
            empty_side_prob: 0.3,
            ..base
        },
        Preset::ParkingLot => Spec {
            half_width: 3.0,
            kerbs: false,
            sidewalk: 0.0,
            parked_per_100m: 32.0,
            parking_rows: true,
            pole_spacing: Some(20.0),
            fence_offset: Some(22.0),
            hedge_prob: 0.5,
            hedge_offset: 24.0,
            peds_per_100m: 3.0,
            cars_ahead_per_100m: 0.2,
            cars_oncoming_per_100m: 0.5,
            cruise: 4.0,
            grade: 0.005,
            wave: 0.1,
            hw_range: [3.0, 7.0],
            ..base
        },
        // A busy street of junctions: 2.8 cars ahead (at about the ego's speed, so they stay in
        // view) and 4.8 oncoming per 100 m before the actor-density factor (urban canyon: 0.5
        // and 1.5); detached buildings set back 6–26 m from the sidewalk with a gap after 55 %
        // of them, on every segment side, also at the corners of the cross roads
        // (`corners_follow_layout`); few parked cars (2 per 100 m). Traffic rather than facades
        // makes many first returns, which a per-column prior cannot know.
        //
        // Issue 11, measured on 7 × 100 frames over seeds 0–15 (`radar-ogm baselines`, test scene
        // 6; the README's "Why the junction-traffic preset changed"): with half the sides unbuilt
        // per segment, 1.4 / 2.4 cars and every corner built at 3.5 m, one 100 m segment decided
        // a scene, and the no-radar prior was no better than `cfar-ism` on both MAE and mIoU on 6
        // of the 16 seeds; with this layout on 13.
        Preset::JunctionTraffic => Spec {
            buildings: Some((3.5, [14.0, 26.0], 12.0, [8.0, 16.0], 0.55)),
            parked_per_100m: 2.0,
            pole_spacing: Some(25.0),
            peds_per_100m: 2.0,
            cyclists_per_100m: 1.0,
            cars_ahead_per_100m: 2.8,
            cars_oncoming_per_100m: 4.8,
            ahead_speed: [0.9, 1.15],
            junction_spacing: Some(90.0),
            cross_traffic: 3,
            cruise: 8.0,
            hw_range: [3.0, 7.0],
            setback_range: [6.0, 26.0],
            empty_side_prob: 0.0,
            corners_follow_layout: true,
            ..base
        },
        Preset::Mixed => Spec {
            buildings: Some((6.0, [10.0, 24.0], 10.0, [6.0, 14.0], 0.3)),
            parked_per_100m: 5.0,
            tree_spacing: Some(16.0),
            hedge_prob: 0.3,
            peds_per_100m: 2.0,
            cyclists_per_100m: 2.0,
            cars_oncoming_per_100m: 1.0,
            junction_spacing: Some(150.0),
            cross_traffic: 2,
            cruise: 9.0,
            humps_per_100m: 0.3,
            hw_range: [2.5, 7.0],
            setback_range: [0.0, 20.0],
            empty_side_prob: 0.3,
            far_structure: true,
            ..base
        },
    }
}

fn route_segments(p: Preset, length: f64, random_start_phase: bool, rng: &mut ChaCha8Rng) -> Vec<Segment> {
    let mut segs = Vec::new();
    let mut left = length;
    let mut sign: f64;
    while left > 0.0 {
        let (straight, radius, angle): (f64, f64, f64) = match p {
            Preset::OpenRoad => (rng.gen_range(60.0..250.0), rng.gen_range(60.0..300.0), rng.gen_range(0.15..0.6)),
            Preset::SuburbanTrees => (rng.gen_range(30.0..110.0), rng.gen_range(15.0..90.0), rng.gen_range(0.4..1.4)),
            Preset::UrbanCanyon => (rng.gen_range(40.0..200.0), rng.gen_range(15.0..150.0), rng.gen_range(0.1..1.5)),
            Preset::CampusCyclists => (rng.gen_range(30.0..100.0), rng.gen_range(25.0..50.0), rng.gen_range(0.5..1.2)),
            Preset::ParkingLot => (rng.gen_range(40.0..160.0), rng.gen_range(15.0..40.0), rng.gen_range(0.3..1.5)),
            Preset::JunctionTraffic => {
                (rng.gen_range(60.0..220.0), rng.gen_range(20.0..100.0), rng.gen_range(0.2..1.2))
            }
            Preset::Mixed => (rng.gen_range(30.0..150.0), rng.gen_range(15.0..300.0), rng.gen_range(0.2..1.4)),
        };
        // Turn direction: random (not alternating), so routes of two seeds differ in shape.
        sign = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        // With `random_start_phase`, a recording starts anywhere in the road's pattern, not
        // always at the start of a long straight: the first straight is a random fraction of
        // its drawn length, so the first bend often falls inside a short (100-frame) scene.
        let straight =
            if segs.is_empty() && random_start_phase { straight * rng.gen_range(0.0..1.0) } else { straight };
        segs.push(Segment::Straight(straight.min(left)));
        left -= straight;
        if left <= 0.0 {
            break;
        }
        segs.push(Segment::Arc { radius, angle: sign * angle });
        left -= radius * angle;
    }
    segs
}

/// Probability that the ego stops at a junction (stop line, then 2–8 s of cross traffic).
const STOP_PROBABILITY: f64 = 0.5;

/// Length of one layout segment, m.
const SEGMENT_M: f64 = 100.0;
/// Blend length at the start of a segment, m.
const BLEND_M: f64 = 15.0;

/// What one 100 m segment of road looks like (index 0 = left side, 1 = right).
struct SegmentLayout {
    hw: [f64; 2],
    setback: [f64; 2],
    built: [bool; 2],
    height: f64,
    parking: [bool; 2],
}

/// Vehicle (length, width, height), m: small car, sedan, van, truck or bus; `heavy` is the
/// share of trucks and buses together.
fn vehicle_dims(rng: &mut ChaCha8Rng, heavy: f64) -> (f64, f64, f64) {
    let u: f64 = rng.gen_range(0.0..1.0);
    let light = 1.0 - heavy;
    if u < 0.3 * light {
        (rng.gen_range(3.4..3.9), rng.gen_range(1.55..1.7), rng.gen_range(1.4..1.55))
    } else if u < 0.8 * light {
        (rng.gen_range(4.3..4.9), rng.gen_range(1.75..1.9), rng.gen_range(1.4..1.6))
    } else if u < light {
        (rng.gen_range(4.9..5.6), rng.gen_range(1.9..2.05), rng.gen_range(1.9..2.5))
    } else if u < light + 0.6 * heavy {
        (rng.gen_range(7.0..10.0), rng.gen_range(2.3..2.55), rng.gen_range(2.8..3.6))
    } else {
        (rng.gen_range(11.0..13.0), rng.gen_range(2.5..2.6), rng.gen_range(2.9..3.3))
    }
}

/// One roadside object at `p` with heading `h`: a bin, bollard, sign, pole, parked bicycle,
/// hedge piece or small tree.
fn roadside_object(b: &mut Builder, rng: &mut ChaCha8Rng, p: [f64; 2], h: f64) {
    match rng.gen_range(0..7) {
        0 => {
            let (w, d, z) = (rng.gen_range(0.5..1.2), rng.gen_range(0.5..0.9), rng.gen_range(0.9..1.4));
            b.add_static(ObjectClass::Wall, vec![block(ObjectClass::Wall, 0.0, 0.0, 0.0, z, w, d)], p, h);
        }
        1 => {
            b.add_static(ObjectClass::Pole, pole_parts(rng.gen_range(0.06..0.12), rng.gen_range(0.8..1.1)), p, 0.0);
        }
        2 => {
            // Sign: a post and a plate facing along the road.
            let z = rng.gen_range(2.0..2.6);
            let mut parts = pole_parts(0.04, z);
            parts.push(block(ObjectClass::Pole, 0.0, 0.0, z - 0.7, z, 0.05, rng.gen_range(0.5..0.9)));
            b.add_static(ObjectClass::Pole, parts, p, h);
        }
        3 => {
            b.add_static(ObjectClass::Pole, pole_parts(rng.gen_range(0.05..0.12), rng.gen_range(3.0..8.0)), p, 0.0);
        }
        4 => {
            b.add_static(ObjectClass::Cyclist, vec![block(ObjectClass::Cyclist, 0.0, 0.0, 0.05, 1.0, 1.75, 0.4)], p, h);
        }
        5 => {
            let len = rng.gen_range(2.0..8.0);
            b.add_static(
                ObjectClass::Hedge,
                vec![block(ObjectClass::Hedge, 0.0, 0.0, -0.2, rng.gen_range(0.8..1.8), len, rng.gen_range(0.6..1.2))],
                p,
                h,
            );
        }
        _ => {
            b.add_static(
                ObjectClass::TreeTrunk,
                tree_parts(rng.gen_range(0.08..0.25), rng.gen_range(1.2..2.8)),
                p,
                0.0,
            );
        }
    }
}

/// A centreline sample: point, arc length, heading.
type CentreSample = ([f64; 2], f64, f64);

/// The road centreline's sample points in square cells, to find the nearest one fast.
struct RoadGuard {
    /// (cell x, cell y) → the samples in that cell.
    cells: HashMap<(i64, i64), Vec<CentreSample>>,
}

/// Cell size of [`RoadGuard`], m: at least the widest half-width a segment draws.
const GUARD_CELL_M: f64 = 8.0;
/// How far a static object may reach onto the carriageway's edge, m (a parked van's nose).
const GUARD_TOLERANCE_M: f64 = 0.5;
/// Parts whose bottom is above this height (tree crowns, sign plates) may overhang the road, m.
const GUARD_CLEARANCE_M: f64 = 2.5;

impl RoadGuard {
    fn new(centre: &Path) -> RoadGuard {
        let mut cells: HashMap<(i64, i64), Vec<CentreSample>> = HashMap::new();
        let len = centre.length();
        let mut s = 0.0;
        while s <= len {
            let p = centre.at(s);
            cells.entry(Self::key(p.position)).or_default().push((p.position, s, p.heading));
            s += 0.5;
        }
        RoadGuard { cells }
    }

    fn key(p: [f64; 2]) -> (i64, i64) {
        ((p[0] / GUARD_CELL_M).floor() as i64, (p[1] / GUARD_CELL_M).floor() as i64)
    }

    /// Whether world point `q` lies on the carriageway, more than [`GUARD_TOLERANCE_M`] inside
    /// that side's half-width at the nearest centreline point (parked cars may touch the edge).
    fn on_road(&self, q: [f64; 2], hw_at: &dyn Fn(f64, f64) -> f64) -> bool {
        let (kx, ky) = Self::key(q);
        let mut best: Option<(f64, f64, f64, [f64; 2])> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for &(p, s, h) in self.cells.get(&(kx + dx, ky + dy)).map(Vec::as_slice).unwrap_or(&[]) {
                    let d = (q[0] - p[0]).hypot(q[1] - p[1]);
                    if best.is_none_or(|b| d < b.0) {
                        best = Some((d, s, h, p));
                    }
                }
            }
        }
        let Some((d, s, h, p)) = best else { return false };
        // Left of the direction of travel is side +1.
        let side = if h.cos() * (q[1] - p[1]) - h.sin() * (q[0] - p[0]) >= 0.0 { 1.0 } else { -1.0 };
        d < hw_at(s, side) - GUARD_TOLERANCE_M
    }

    /// Whether a static object's low parts (their outline sampled every ≤ 1 m) reach onto the
    /// carriageway.
    fn intrudes(&self, parts: &[Part], position: [f64; 2], yaw: f64, hw_at: &dyn Fn(f64, f64) -> f64) -> bool {
        let (sy, cy) = yaw.sin_cos();
        let world = |x: f64, y: f64| [position[0] + cy * x - sy * y, position[1] + sy * x + cy * y];
        parts.iter().any(|part| match part.shape {
            Shape::Box { centre, half, yaw: py } => {
                if centre[2] - half[2] > GUARD_CLEARANCE_M {
                    return false;
                }
                let (sp, cp) = py.sin_cos();
                let n = |l: f64| (2.0 * l).ceil().max(1.0) as usize;
                let (nx, ny) = (n(half[0]), n(half[1]));
                let mut pts = Vec::with_capacity(2 * (nx + ny) + 1);
                pts.push((0.0, 0.0));
                for i in 0..=nx {
                    let u = -half[0] + 2.0 * half[0] * i as f64 / nx as f64;
                    pts.push((u, -half[1]));
                    pts.push((u, half[1]));
                }
                for j in 0..=ny {
                    let v = -half[1] + 2.0 * half[1] * j as f64 / ny as f64;
                    pts.push((-half[0], v));
                    pts.push((half[0], v));
                }
                pts.iter()
                    .any(|&(u, v)| self.on_road(world(centre[0] + cp * u - sp * v, centre[1] + sp * u + cp * v), hw_at))
            }
            Shape::Cylinder { centre, radius, z0, .. } => {
                z0 <= GUARD_CLEARANCE_M
                    && [[0.0, 0.0], [radius, 0.0], [0.0, radius], [-radius, 0.0], [0.0, -radius]]
                        .iter()
                        .any(|d| self.on_road(world(centre[0] + d[0], centre[1] + d[1]), hw_at))
            }
            Shape::Sphere { centre, radius } => {
                centre[2] - radius <= GUARD_CLEARANCE_M
                    && [[0.0, 0.0], [radius, 0.0], [0.0, radius], [-radius, 0.0], [0.0, -radius]]
                        .iter()
                        .any(|d| self.on_road(world(centre[0] + d[0], centre[1] + d[1]), hw_at))
            }
        })
    }
}

struct Builder {
    objects: Vec<Object>,
}

impl Builder {
    fn add(&mut self, class: ObjectClass, parts: Vec<Part>, motion: Motion) -> u32 {
        let id = self.objects.len() as u32;
        self.objects.push(Object { id, class, parts, motion });
        id
    }
    fn add_static(&mut self, class: ObjectClass, parts: Vec<Part>, position: [f64; 2], yaw: f64) -> u32 {
        self.add(class, parts, Motion::Static { position, yaw })
    }
}

fn part(shape: Shape, class: ObjectClass) -> Part {
    Part { shape, class, material: class.material() }
}

fn block(class: ObjectClass, cx: f64, cy: f64, z0: f64, z1: f64, lx: f64, ly: f64) -> Part {
    part(Shape::Box { centre: [cx, cy, 0.5 * (z0 + z1)], half: [0.5 * lx, 0.5 * ly, 0.5 * (z1 - z0)], yaw: 0.0 }, class)
}

/// A car: lower body and a glazed cabin (the LiDAR drops out on glass, §6/§8).
pub fn car_parts(length: f64, width: f64, height: f64) -> Vec<Part> {
    let mut cabin = block(ObjectClass::Car, -0.08 * length, 0.0, 0.95, height, 0.55 * length, width - 0.15);
    cabin.material.lidar_dropout = 0.45;
    vec![block(ObjectClass::Car, 0.0, 0.0, 0.22, 0.95, length, width), cabin]
}

/// A pedestrian: one 1.75 m cylinder.
pub fn pedestrian_parts() -> Vec<Part> {
    vec![part(Shape::Cylinder { centre: [0.0, 0.0], radius: 0.22, z0: 0.0, z1: 1.75 }, ObjectClass::Pedestrian)]
}

/// A cyclist: the bicycle and the rider above it.
pub fn cyclist_parts() -> Vec<Part> {
    vec![
        block(ObjectClass::Cyclist, 0.0, 0.0, 0.05, 1.0, 1.75, 0.4),
        part(Shape::Cylinder { centre: [-0.15, 0.0], radius: 0.22, z0: 1.0, z1: 1.8 }, ObjectClass::Cyclist),
    ]
}

/// A tree: trunk below 2.5 m (up into the crown) and a crown entirely above 2.5 m.
pub fn tree_parts(trunk_radius: f64, crown_radius: f64) -> Vec<Part> {
    let crown_centre = 2.6 + crown_radius;
    vec![
        part(
            Shape::Cylinder { centre: [0.0, 0.0], radius: trunk_radius, z0: -0.3, z1: crown_centre },
            ObjectClass::TreeTrunk,
        ),
        part(Shape::Sphere { centre: [0.0, 0.0, crown_centre], radius: crown_radius }, ObjectClass::TreeCanopy),
    ]
}

/// A pole of radius `radius` and height `height`.
pub fn pole_parts(radius: f64, height: f64) -> Vec<Part> {
    vec![part(Shape::Cylinder { centre: [0.0, 0.0], radius, z0: -0.3, z1: height }, ObjectClass::Pole)]
}

fn along(path: &Path, s: f64, lateral: f64) -> ([f64; 2], f64) {
    let p = path.at(s);
    let (sn, cs) = p.heading.sin_cos();
    ([p.position[0] - lateral * sn, p.position[1] + lateral * cs], p.heading)
}

/// Generate a preset's scene.
pub fn generate(preset: Preset, seed: u64, params: &SceneParams) -> Result<Scene, SimError> {
    params.validate()?;
    // One stream per preset so scenes of one seed differ between presets.
    let mut rng =
        ChaCha8Rng::seed_from_u64(seed ^ (0x9E37_79B9_7F4A_7C15u64.wrapping_mul(preset.scene_number() as u64 + 1)));
    let sp = spec(preset);
    let length = params.route_length_m;
    let start_heading = rng.gen_range(-PI..PI);
    let centre = Arc::new(Path::from_segments(
        [0.0, 0.0],
        start_heading,
        &route_segments(preset, length, params.random_start_phase, &mut rng),
        0.5,
    ));
    let hw = sp.half_width;
    // Cars parked along the kerb get their own 2.2 m lane outside the driving lanes.
    let parking_lane = if sp.parked_per_100m > 0.0 && !sp.parking_rows { 2.2 } else { 0.0 };
    let edge = hw + parking_lane;
    let ego_route = Arc::new(centre.offset(-0.5 * hw));
    let od = params.object_density;
    let ad = params.actor_density;
    let mut b = Builder { objects: Vec::new() };
    let total = centre.length();

    // Per-100 m segment layout (issue 11), from its own stream: half-width per side, building
    // setback per side, whether the side is built up, a height scale. Values blend linearly
    // over the first `BLEND_M` of a segment, so kerbs and facades step smoothly.
    let mut lay_rng = ChaCha8Rng::seed_from_u64(rng.gen());
    let hw_min = sp.hw_range[0].max(0.5 * hw + 1.2);
    let hw_max = sp.hw_range[1].max(hw_min + 0.1);
    let n_seg = (total / SEGMENT_M).ceil() as usize + 2;
    let layout: Vec<SegmentLayout> = (0..n_seg)
        .map(|_| SegmentLayout {
            hw: [lay_rng.gen_range(hw_min..hw_max), lay_rng.gen_range(hw_min..hw_max)],
            setback: [
                lay_rng.gen_range(sp.setback_range[0]..sp.setback_range[1].max(sp.setback_range[0] + 0.1)),
                lay_rng.gen_range(sp.setback_range[0]..sp.setback_range[1].max(sp.setback_range[0] + 0.1)),
            ],
            built: [!lay_rng.gen_bool(sp.empty_side_prob), !lay_rng.gen_bool(sp.empty_side_prob)],
            height: lay_rng.gen_range(0.6..1.4),
            parking: [lay_rng.gen_bool(0.55), lay_rng.gen_bool(0.55)],
        })
        .collect();
    let seg_of = |s: f64| ((s.max(0.0) / SEGMENT_M) as usize).min(n_seg - 1);
    let side_ix = |side: f64| if side > 0.0 { 0 } else { 1 };
    let blend = |s: f64, f: &dyn Fn(&SegmentLayout) -> f64| {
        let k = seg_of(s);
        let into = s.max(0.0) - k as f64 * SEGMENT_M;
        let cur = f(&layout[k]);
        if k == 0 || into >= BLEND_M {
            cur
        } else {
            let prev = f(&layout[k - 1]);
            prev + (cur - prev) * into / BLEND_M
        }
    };
    let hw_at = |s: f64, side: f64| blend(s, &|l: &SegmentLayout| l.hw[side_ix(side)]);
    let edge_at = |s: f64, side: f64| hw_at(s, side) + parking_lane;

    // Junction positions along the route (cross roads perpendicular to it).
    let mut junctions = Vec::new();
    if let Some(spacing) = sp.junction_spacing {
        let mut s = rng.gen_range(sp.first_junction_m[0]..sp.first_junction_m[1]);
        while s < total - 30.0 {
            junctions.push(s);
            s += spacing * rng.gen_range(0.8..1.2);
        }
    }
    let cross_half = 3.5;
    let clear = |s: f64, margin: f64| junctions.iter().all(|j| (s - j).abs() > cross_half + margin);
    // An interval [a, b] of the route stays clear of every junction by `margin`.
    let clear_span = |a: f64, b: f64, margin: f64| {
        junctions.iter().all(|j| *j < a - cross_half - margin || *j > b + cross_half + margin)
    };
    let mut roads = vec![Road { centreline: centre.clone(), half_width_m: edge }];

    // Terrain: grade along the start heading, a long wave and speed humps across the road.
    let (gs, gc) = start_heading.sin_cos();
    let grade = sp.grade * rng.gen_range(-1.0..1.0);
    let cross_fall = 0.005 * rng.gen_range(-1.0..1.0);
    let wave_len = rng.gen_range(90.0..160.0);
    let wave_dir = start_heading + rng.gen_range(-0.3..0.3);
    let k = 2.0 * PI / wave_len;
    let mut humps = Vec::new();
    let n_humps = (sp.humps_per_100m * total / 100.0).round() as usize;
    let mut last_hump = f64::NEG_INFINITY;
    for _ in 0..n_humps {
        let s = rng.gen_range(30.0..total.max(31.0));
        if (s - last_hump).abs() < 20.0 {
            continue;
        }
        last_hump = s;
        let p = centre.at(s);
        humps.push(Hump {
            point: p.position,
            along: [-p.heading.sin(), p.heading.cos()],
            height_m: rng.gen_range(0.05..0.09),
            half_width_m: rng.gen_range(1.8..2.5),
            half_length_m: edge,
        });
    }
    let terrain = Terrain::new(
        0.0,
        [grade * gc - cross_fall * gs, grade * gs + cross_fall * gc],
        sp.wave,
        [k * wave_dir.cos(), k * wave_dir.sin()],
        rng.gen_range(0.0..2.0 * PI),
        humps,
    );

    for side in [1.0f64, -1.0] {
        // Kerbs, 1 m pieces so that they follow curves and slopes.
        if sp.kerbs && od > 0.0 {
            let mut s = 0.0;
            while s < total {
                if clear(s, 1.0) {
                    let (p, h) = along(&centre, s + 0.5, side * (edge_at(s + 0.5, side) + 0.1));
                    b.add_static(
                        ObjectClass::Kerb,
                        vec![block(ObjectClass::Kerb, 0.0, 0.0, -0.2, 0.12, 1.0, 0.2)],
                        p,
                        h,
                    );
                }
                s += 1.0;
            }
        }
        // Buildings.
        if let Some((setback, len_r, depth, h_r, gap)) = sp.buildings {
            let mut s = rng.gen_range(0.0..10.0);
            while s < total {
                let len = rng.gen_range(len_r[0]..len_r[1]);
                let mid = s + 0.5 * len;
                let seg = &layout[seg_of(mid)];
                let built = seg.built[side_ix(side)];
                if built
                    && rng.gen_bool(1.0 - gap.clamp(0.0, 1.0))
                    && rng.gen_bool(od.min(1.0))
                    && clear_span(s, s + len, 8.0)
                {
                    // The preset's own setback plus the segment's, with a ±2 m recess per building.
                    let sb = (0.3 * setback + seg.setback[side_ix(side)] + rng.gen_range(-2.0..2.0)).max(0.0);
                    let off = edge_at(mid, side) + sp.sidewalk + sb + 0.5 * depth;
                    let (p, h) = along(&centre, mid, side * off);
                    let height = (rng.gen_range(h_r[0]..h_r[1]) * seg.height).max(2.5);
                    b.add_static(
                        ObjectClass::Building,
                        vec![block(ObjectClass::Building, 0.0, 0.0, -0.5, height, len, depth)],
                        p,
                        h,
                    );
                    // Front hedges of houses (suburban).
                    if sp.hedge_prob > 0.0 && rng.gen_bool(sp.hedge_prob) {
                        let (hp, hh) = along(
                            &centre,
                            mid,
                            side * (edge_at(mid, side) + sp.hedge_offset.min(sp.sidewalk + sb + 0.5)),
                        );
                        let hheight = rng.gen_range(1.0..1.9);
                        b.add_static(
                            ObjectClass::Hedge,
                            vec![block(
                                ObjectClass::Hedge,
                                0.0,
                                0.0,
                                -0.2,
                                hheight,
                                len * 0.8,
                                rng.gen_range(0.8..1.6),
                            )],
                            hp,
                            hh,
                        );
                    }
                }
                s += len + rng.gen_range(0.5..6.0);
            }
        } else if sp.hedge_prob > 0.0 {
            let mut s = rng.gen_range(0.0..20.0);
            while s < total {
                let len = rng.gen_range(8.0..25.0);
                if rng.gen_bool(sp.hedge_prob * od.min(1.0)) {
                    let (hp, hh) = along(&centre, s + 0.5 * len, side * (edge_at(s, side) + sp.hedge_offset));
                    b.add_static(
                        ObjectClass::Hedge,
                        vec![block(ObjectClass::Hedge, 0.0, 0.0, -0.2, 1.6, len, 1.2)],
                        hp,
                        hh,
                    );
                }
                s += len + rng.gen_range(2.0..15.0);
            }
        }
        // Parked cars.
        let n_parked = (sp.parked_per_100m * od * total / 100.0).round() as usize;
        if sp.parking_rows {
            // Perpendicular bays 2.6 m wide, two rows per side (nose to nose), some bays empty.
            let mut s = 2.0;
            while s < total {
                for row in 0..2 {
                    // Occupancy varies per segment (a full row, a half-empty one, an empty area).
                    let occupancy = if layout[seg_of(s)].parking[side_ix(side)] { 1.0 } else { 0.25 };
                    if rng.gen_bool((occupancy * sp.parked_per_100m * od / 80.0).clamp(0.0, 0.95)) {
                        let off = hw_at(s, side) + 2.6 + row as f64 * 5.2;
                        let (p, h) = along(&centre, s, side * off);
                        let yaw = h + FRAC_PI_2 + if rng.gen_bool(0.5) { 0.0 } else { PI } + rng.gen_range(-0.06..0.06);
                        let (l, w, h) = vehicle_dims(&mut rng, 0.15);
                        b.add_static(ObjectClass::Car, car_parts(l, w, h), p, yaw);
                    }
                }
                s += 2.6;
            }
        } else {
            for _ in 0..n_parked {
                let s = rng.gen_range(0.0..total);
                if !clear(s, 6.0) || !layout[seg_of(s)].parking[side_ix(side)] {
                    continue;
                }
                let (p, h) = along(&centre, s, side * (hw_at(s, side) + 0.5 * parking_lane + rng.gen_range(-0.1..0.1)));
                let yaw = h + if side > 0.0 { PI } else { 0.0 } + rng.gen_range(-0.04..0.04);
                if b.objects.iter().rev().take(40).any(|o| {
                    o.class == ObjectClass::Car
                        && matches!(o.motion, Motion::Static{position, ..} if (position[0]-p[0]).hypot(position[1]-p[1]) < 5.2)
                }) {
                    continue;
                }
                let (l, w, h) = vehicle_dims(&mut rng, 0.2);
                b.add_static(ObjectClass::Car, car_parts(l, w, h), p, yaw);
            }
        }
        // Trees.
        if let Some(spacing) = sp.tree_spacing {
            let mut s = rng.gen_range(0.0..spacing);
            while s < total {
                if clear(s, 3.0) && rng.gen_bool((0.85 * od).min(1.0)) {
                    let off = edge_at(s, side) + sp.tree_offset + rng.gen_range(-0.5..0.5);
                    let (p, _) = along(&centre, s, side * off);
                    b.add_static(
                        ObjectClass::TreeTrunk,
                        tree_parts(rng.gen_range(0.12..0.3), rng.gen_range(1.8..3.2)),
                        p,
                        0.0,
                    );
                }
                s += spacing * rng.gen_range(0.7..1.3);
            }
        }
        // Poles (lamp posts), alternating sides.
        if let Some(spacing) = sp.pole_spacing {
            let mut s = rng.gen_range(0.0..spacing) + if side > 0.0 { 0.0 } else { 0.5 * spacing };
            while s < total {
                if clear(s, 1.0) && rng.gen_bool(od.min(1.0)) {
                    let off = edge_at(s, side) + sp.sidewalk.min(1.0) + 0.5;
                    let (p, _) = along(&centre, s, side * off);
                    b.add_static(
                        ObjectClass::Pole,
                        pole_parts(rng.gen_range(0.06..0.1), rng.gen_range(5.0..8.0)),
                        p,
                        0.0,
                    );
                }
                s += spacing * rng.gen_range(0.8..1.2);
            }
        }
        // Guard rail on the right-hand side: 4 m beams on posts every 4 m.
        if sp.guard_rail && side < 0.0 && od > 0.0 {
            // Intermittent runs (embankments, bridges) beyond a 7 m shoulder, ditch and verge.
            let mut s = 0.0;
            let mut run_end = 0.0;
            let mut present = rng.gen_bool(0.5);
            let mut rail_off = 7.0;
            while s < total {
                if s >= run_end {
                    present = !present;
                    run_end = s + if present { rng.gen_range(30.0..90.0) } else { rng.gen_range(60.0..200.0) };
                    rail_off = rng.gen_range(1.5..8.0);
                }
                if !present {
                    s += 4.0;
                    continue;
                }
                let (p, h) = along(&centre, s + 2.0, side * (hw_at(s, side) + rail_off));
                let parts = vec![
                    block(ObjectClass::GuardRail, 0.0, 0.0, 0.45, 0.78, 4.0, 0.12),
                    block(ObjectClass::GuardRail, -1.9, 0.08, -0.2, 0.75, 0.12, 0.12),
                ];
                b.add_static(ObjectClass::GuardRail, parts, p, h);
                s += 4.0;
            }
        }
        // Fences (5 m panels), per 100 m segment: present on a side with probability 0.75, at the preset's
        // offset ±40 % (a campus fence at 9.6–22.4 m, not always at 16 m), with 20 % of panels
        // missing (gates, gaps).
        if let Some(off) = sp.fence_offset {
            let runs: Vec<(bool, f64)> =
                (0..n_seg).map(|_| (rng.gen_bool(0.75), off * rng.gen_range(0.6..1.4))).collect();
            let mut s = 0.0;
            while s < total {
                let (present, off) = runs[seg_of(s)];
                if present && clear(s, 2.0) && rng.gen_bool((0.8 * od).min(1.0)) {
                    let (p, h) = along(&centre, s + 2.5, side * (edge_at(s, side) + off));
                    b.add_static(
                        ObjectClass::Fence,
                        vec![block(ObjectClass::Fence, 0.0, 0.0, 0.0, 1.8, 5.0, 0.05)],
                        p,
                        h,
                    );
                }
                s += 5.0;
            }
        }
        // Roadside objects, per 100 m segment: bins, bollards, signs, poles, parked bicycles,
        // hedge pieces and trees on the verge or sidewalk.
        if od > 0.0 {
            for k in 0..n_seg {
                let s0 = k as f64 * SEGMENT_M;
                if s0 >= total {
                    break;
                }
                let n = (0.5
                    * rng
                        .gen_range(sp.roadside_per_100m[0]..sp.roadside_per_100m[1].max(sp.roadside_per_100m[0] + 0.1))
                    * od)
                    .round() as usize;
                for _ in 0..n {
                    let s = s0 + rng.gen_range(0.0..SEGMENT_M);
                    if s >= total || !clear(s, 2.0) {
                        continue;
                    }
                    let lat = edge_at(s, side) + rng.gen_range(0.3..(sp.sidewalk + 1.5).max(0.8));
                    let (p, h) = along(&centre, s, side * lat);
                    roadside_object(&mut b, &mut rng, p, h);
                }
            }
        }
        // Sparse far structure (open country): tree lines, hedges and farm buildings that come
        // and go per segment, at 6–40 m from the road.
        if sp.far_structure && od > 0.0 {
            for k in 0..n_seg {
                let s0 = k as f64 * SEGMENT_M;
                if s0 >= total {
                    break;
                }
                if rng.gen_bool(0.45) {
                    // A tree line (trunks every 5–11 m).
                    let off = edge_at(s0, side) + rng.gen_range(4.0..30.0);
                    let (a, l) = (s0 + rng.gen_range(0.0..50.0), rng.gen_range(30.0..100.0));
                    let mut s = a;
                    while s < (a + l).min(total) {
                        let (p, _) = along(&centre, s, side * (off + rng.gen_range(-0.8..0.8)));
                        b.add_static(
                            ObjectClass::TreeTrunk,
                            tree_parts(rng.gen_range(0.12..0.35), rng.gen_range(1.8..3.5)),
                            p,
                            0.0,
                        );
                        s += rng.gen_range(5.0..11.0);
                    }
                }
                if rng.gen_bool(0.4) {
                    // A field hedge.
                    let off = edge_at(s0, side) + rng.gen_range(3.0..25.0);
                    let len = rng.gen_range(15.0..70.0);
                    let mid = s0 + rng.gen_range(0.0..60.0) + 0.5 * len;
                    if mid < total {
                        let (p, h) = along(&centre, mid, side * off);
                        let height = rng.gen_range(1.0..2.2);
                        b.add_static(
                            ObjectClass::Hedge,
                            vec![block(ObjectClass::Hedge, 0.0, 0.0, -0.2, height, len, rng.gen_range(0.8..2.0))],
                            p,
                            h,
                        );
                    }
                }
                if rng.gen_bool(0.2) {
                    // A farm building or barn.
                    let off = edge_at(s0, side) + rng.gen_range(10.0..38.0);
                    let mid = s0 + rng.gen_range(0.0..SEGMENT_M);
                    if mid < total {
                        let (p, h) = along(&centre, mid, side * off);
                        let (l, d, height) =
                            (rng.gen_range(8.0..25.0), rng.gen_range(6.0..15.0), rng.gen_range(3.5..8.0));
                        b.add_static(
                            ObjectClass::Building,
                            vec![block(ObjectClass::Building, 0.0, 0.0, -0.5, height, l, d)],
                            p,
                            h + rng.gen_range(-0.4..0.4),
                        );
                    }
                }
            }
        }
    }

    // Cross roads at junctions: corner buildings and cross traffic.
    for &sj in &junctions {
        let jp = centre.at(sj);
        let n = [-jp.heading.sin(), jp.heading.cos()];
        let a = [jp.position[0] - 70.0 * n[0], jp.position[1] - 70.0 * n[1]];
        let bpt = [jp.position[0] + 70.0 * n[0], jp.position[1] + 70.0 * n[1]];
        let cross = Arc::new(Path::line(a, bpt));
        roads.push(Road { centreline: cross.clone(), half_width_m: cross_half });
        if let (Some((setback, len_r, depth, h_r, _)), true) = (sp.buildings, od > 0.0) {
            for side in [1.0f64, -1.0] {
                for half in [1.0f64, -1.0] {
                    // `half` > 0: the cross road's part left of the main road (layout side 0).
                    let seg = &layout[seg_of(sj)];
                    let (corner_built, mut d) = if sp.corners_follow_layout {
                        let sb = 0.3 * setback + seg.setback[side_ix(half)];
                        (seg.built[side_ix(half)], edge_at(sj, half) + sp.sidewalk + sb + 1.0)
                    } else {
                        (true, edge + sp.sidewalk + setback + 1.0)
                    };
                    while corner_built && d < 60.0 {
                        let len = rng.gen_range(len_r[0]..len_r[1]).min(20.0);
                        let mid = 70.0 + half * (d + 0.5 * len);
                        let off = cross_half + sp.sidewalk + setback + 0.5 * depth;
                        let (p, h) = along(&cross, mid, side * off);
                        b.add_static(
                            ObjectClass::Building,
                            vec![block(
                                ObjectClass::Building,
                                0.0,
                                0.0,
                                -0.5,
                                rng.gen_range(h_r[0]..h_r[1]),
                                len,
                                depth,
                            )],
                            p,
                            h,
                        );
                        d += len + rng.gen_range(1.0..5.0);
                    }
                }
            }
        }
        for k in 0..((sp.cross_traffic as f64 * ad).round() as usize) {
            let lane = if k % 2 == 0 { cross.offset(-1.75) } else { cross.reversed().offset(-1.75) };
            let speed = rng.gen_range(5.0..10.0);
            let (l, w, h) = vehicle_dims(&mut rng, 0.25);
            b.add(
                ObjectClass::Car,
                car_parts(l, w, h),
                Motion::Path { path: Arc::new(lane), s0: rng.gen_range(-40.0..60.0), speed },
            );
        }
    }

    // Moving actors along the main road.
    let per = |d: f64| ((d * ad * total / 100.0).round()) as usize;
    let same = Arc::new(centre.offset(-0.5 * hw));
    let oncoming = Arc::new(centre.reversed().offset(-0.5 * hw));
    // The first actor of each kind starts in view ahead of the ego (which starts near s = 10 m),
    // the rest anywhere along the route.
    let n_ahead = per(sp.cars_ahead_per_100m);
    for k in 0..n_ahead {
        let speed = sp.cruise * rng.gen_range(sp.ahead_speed[0]..sp.ahead_speed[1]) + 0.5;
        let s0 = if k == 0 { rng.gen_range(25.0..45.0) } else { rng.gen_range(25.0..total) };
        let (l, w, h) = vehicle_dims(&mut rng, 0.25);
        b.add(ObjectClass::Car, car_parts(l, w, h), Motion::Path { path: same.clone(), s0, speed });
    }
    for k in 0..per(sp.cars_oncoming_per_100m) {
        let s0 = if k == 0 { total - rng.gen_range(40.0..90.0) } else { rng.gen_range(0.0..total) };
        let (l, w, h) = vehicle_dims(&mut rng, 0.25);
        b.add(
            ObjectClass::Car,
            car_parts(l, w, h),
            Motion::Path { path: oncoming.clone(), s0, speed: rng.gen_range(5.0..12.0) },
        );
    }
    for k in 0..per(sp.cyclists_per_100m) {
        let dir_same = k == 0 || rng.gen_bool(0.5);
        let off = -(hw - rng.gen_range(0.3..0.9));
        let path = if dir_same { centre.offset(off) } else { centre.reversed().offset(off) };
        let s0 = if k == 0 { rng.gen_range(25.0..50.0) } else { rng.gen_range(0.0..total) };
        b.add(
            ObjectClass::Cyclist,
            cyclist_parts(),
            Motion::Path { path: Arc::new(path), s0, speed: rng.gen_range(3.0..6.0) },
        );
    }
    for _ in 0..per(sp.peds_per_100m) {
        let s = rng.gen_range(0.0..total);
        // Some stand (waiting, chatting), the rest walk at 0.6–1.8 m/s.
        let speed = if rng.gen_bool(0.15) { 0.0 } else { rng.gen_range(0.6..1.8) };
        if rng.gen_bool(0.3) {
            // Crossing the road, straight or diagonally, starting after a wait.
            let side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
            let (a, _) = along(&centre, s, side * (edge_at(s, side) + 1.5));
            let (c, _) = along(&centre, s + rng.gen_range(-8.0..8.0), -side * (edge_at(s, -side) + 1.5));
            b.add(
                ObjectClass::Pedestrian,
                pedestrian_parts(),
                Motion::Path { path: Arc::new(Path::line(a, c)), s0: rng.gen_range(-40.0..0.0), speed },
            );
        } else {
            let side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
            let walk = centre.offset(side * (edge + rng.gen_range(0.3..1.0) * (0.5 + sp.sidewalk.max(1.5))));
            let path = if rng.gen_bool(0.5) { walk } else { walk.reversed() };
            b.add(ObjectClass::Pedestrian, pedestrian_parts(), Motion::Path { path: Arc::new(path), s0: s, speed });
        }
    }

    // Nothing static stands on the carriageway: an object placed by lateral offset on the
    // inside of a bend sharper than its offset would otherwise land across the road.
    let guard = RoadGuard::new(&centre);
    let before = b.objects.len();
    b.objects.retain(|o| match o.motion {
        Motion::Static { position, yaw } => !guard.intrudes(&o.parts, position, yaw, &hw_at),
        _ => true,
    });
    if b.objects.len() != before {
        for (i, o) in b.objects.iter_mut().enumerate() {
            o.id = i as u32;
        }
    }

    if b.objects.is_empty() {
        return Err(SimError::EmptyScene { preset: preset.name().to_string() });
    }
    // Stop lines: at a junction the ego waits for the cross traffic with probability
    // `STOP_PROBABILITY`, 2–8 s, its bumper 1.5 m before the cross road's sidewalk. A separate
    // stream, so that the stops leave every other draw of the scene as it was.
    let mut stop_rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5709_5709);
    let mut ego_stops = Vec::new();
    for &sj in &junctions {
        if !stop_rng.gen_bool(STOP_PROBABILITY) {
            continue;
        }
        let wait = stop_rng.gen_range(1.5..4.0);
        // The junction's arc length along the ego's lane (offset paths differ in bends).
        let jp = centre.at(sj).position;
        let (mut best, mut best_d) = (sj, f64::INFINITY);
        let mut s = (sj - 40.0).max(0.0);
        while s <= (sj + 40.0).min(ego_route.length()) {
            let q = ego_route.at(s).position;
            let d = (q[0] - jp[0]).hypot(q[1] - jp[1]);
            if d < best_d {
                (best, best_d) = (s, d);
            }
            s += 0.25;
        }
        ego_stops.push((best - cross_half - sp.sidewalk - 1.5, wait));
    }
    let mut scene = Scene::assemble(preset, seed, terrain, b.objects, roads, ego_route, sp.cruise);
    scene.ego_stops = ego_stops;
    Ok(scene)
}
