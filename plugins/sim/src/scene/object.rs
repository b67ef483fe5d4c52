//! Objects of the world: classes, radar and LiDAR material properties, motion.
//!
//! The radar numbers come from `reference/radar-phenomenology.md` (§1 RCS table, §6
//! vegetation and materials, recommendations 5–8 and 12); the LiDAR numbers from §8
//! (reflectivity-dependent dropout after CARLA's public rule, pass-through of foliage gaps and
//! mesh fences).

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::path::Path;
use super::shape::Shape;

/// What an object (or one part of it) is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObjectClass {
    /// A building block (facade walls).
    Building,
    /// A free-standing wall.
    Wall,
    /// A kerb stone run (10–15 cm step).
    Kerb,
    /// A passenger car (parked or driving).
    Car,
    /// A bicycle with rider.
    Cyclist,
    /// A pedestrian.
    Pedestrian,
    /// A lamp post or sign pole.
    Pole,
    /// A W-beam guard rail (beam and posts).
    GuardRail,
    /// A mesh or lattice fence.
    Fence,
    /// A hedge.
    Hedge,
    /// A tree trunk (below 2.5 m).
    TreeTrunk,
    /// A tree crown (above 2.5 m).
    TreeCanopy,
}

impl ObjectClass {
    /// All classes, in a fixed order (for statistics).
    pub const ALL: [ObjectClass; 12] = [
        ObjectClass::Building,
        ObjectClass::Wall,
        ObjectClass::Kerb,
        ObjectClass::Car,
        ObjectClass::Cyclist,
        ObjectClass::Pedestrian,
        ObjectClass::Pole,
        ObjectClass::GuardRail,
        ObjectClass::Fence,
        ObjectClass::Hedge,
        ObjectClass::TreeTrunk,
        ObjectClass::TreeCanopy,
    ];

    /// Stable small integer id (index in [`ObjectClass::ALL`]).
    pub fn id(self) -> u8 {
        ObjectClass::ALL.iter().position(|&c| c == self).unwrap_or(0) as u8
    }

    /// Whether the class is vegetation (radar-transparent volume).
    pub fn is_vegetation(self) -> bool {
        matches!(self, ObjectClass::Hedge | ObjectClass::TreeCanopy)
    }

    /// Default material of the class.
    pub fn material(self) -> Material {
        use ObjectClass::*;
        // σ0 values in dB (m²/m²) for diffuse surface patches; see the module docs.
        match self {
            // Concrete/brick facade: σ0 −20…−10 dB off normal, mirror-like near normal [P2040].
            Building | Wall => Material {
                sigma0_db: -15.0,
                specular_db: 10.0,
                specular_width_deg: 3.0,
                attenuation_db_per_m: f64::INFINITY,
                reflector: Reflector::Concrete,
                reflectivity: 0.35,
                lidar_dropout: 0.02,
                lidar_pass: 0.0,
            },
            // Kerb: −20…−5 dBsm per cell at < 20 m (dihedral with the road) [Aliabadi24].
            Kerb => Material {
                sigma0_db: -3.0,
                specular_db: f64::NEG_INFINITY,
                specular_width_deg: 0.0,
                attenuation_db_per_m: f64::INFINITY,
                reflector: Reflector::None,
                reflectivity: 0.3,
                lidar_dropout: 0.02,
                lidar_pass: 0.0,
            },
            // Cars: the discrete centres carry the RCS (extract.rs); the shell is −10 dB.
            Car => Material {
                sigma0_db: -10.0,
                specular_db: f64::NEG_INFINITY,
                specular_width_deg: 0.0,
                attenuation_db_per_m: f64::INFINITY,
                reflector: Reflector::Metal,
                reflectivity: 0.25,
                lidar_dropout: 0.12,
                lidar_pass: 0.0,
            },
            Cyclist | Pedestrian => Material {
                sigma0_db: -20.0,
                specular_db: f64::NEG_INFINITY,
                specular_width_deg: 0.0,
                attenuation_db_per_m: f64::INFINITY,
                reflector: Reflector::None,
                reflectivity: 0.2,
                lidar_dropout: 0.1,
                lidar_pass: 0.0,
            },
            Pole => Material {
                sigma0_db: -5.0,
                specular_db: f64::NEG_INFINITY,
                specular_width_deg: 0.0,
                attenuation_db_per_m: f64::INFINITY,
                reflector: Reflector::Metal,
                reflectivity: 0.5,
                lidar_dropout: 0.0,
                lidar_pass: 0.0,
            },
            // W-beam: huge at normal incidence, narrow lobe [Chipengo20].
            GuardRail => Material {
                sigma0_db: -5.0,
                specular_db: 32.0,
                specular_width_deg: 2.0,
                attenuation_db_per_m: f64::INFINITY,
                reflector: Reflector::Metal,
                reflectivity: 0.6,
                lidar_dropout: 0.05,
                lidar_pass: 0.0,
            },
            // Mesh fence: weak, partly transparent to the LiDAR and the radar.
            Fence => Material {
                sigma0_db: -18.0,
                specular_db: f64::NEG_INFINITY,
                specular_width_deg: 0.0,
                attenuation_db_per_m: 20.0,
                reflector: Reflector::None,
                reflectivity: 0.3,
                lidar_dropout: 0.0,
                lidar_pass: 0.55,
            },
            // Vegetation: σ0 ≈ −12 dB and 3.1 dB/m two-way (Weissberger at 77 GHz) [§6].
            Hedge => Material {
                sigma0_db: -12.0,
                specular_db: f64::NEG_INFINITY,
                specular_width_deg: 0.0,
                attenuation_db_per_m: 3.1,
                reflector: Reflector::None,
                reflectivity: 0.3,
                lidar_dropout: 0.05,
                lidar_pass: 0.05,
            },
            TreeCanopy => Material {
                sigma0_db: -12.0,
                specular_db: f64::NEG_INFINITY,
                specular_width_deg: 0.0,
                attenuation_db_per_m: 3.1,
                reflector: Reflector::None,
                reflectivity: 0.3,
                lidar_dropout: 0.05,
                lidar_pass: 0.3,
            },
            // Trunks: cylinders, often the strongest part of a tree [§6].
            TreeTrunk => Material {
                sigma0_db: -8.0,
                specular_db: f64::NEG_INFINITY,
                specular_width_deg: 0.0,
                attenuation_db_per_m: f64::INFINITY,
                reflector: Reflector::None,
                reflectivity: 0.25,
                lidar_dropout: 0.02,
                lidar_pass: 0.0,
            },
        }
    }
}

/// Reflector kind for multipath ghosts (Fresnel |Γ| at 77 GHz, phenomenology §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Reflector {
    /// Not a mirror (rough, small or absorbing).
    None,
    /// Concrete/brick, ε = 5.24 − 0.32j (ITU-R P.2040).
    Concrete,
    /// Metal: |Γ| ≈ 1.
    Metal,
}

impl Reflector {
    /// |Γ|² (power) at incidence angle `incidence_rad` from the normal, TE polarisation
    /// (horizontal E-field, the automotive case for vertical walls).
    pub fn power_reflectance(self, incidence_rad: f64) -> f64 {
        match self {
            Reflector::None => 0.0,
            Reflector::Metal => 1.0,
            Reflector::Concrete => {
                let eps = num_complex::Complex64::new(5.24, -0.32);
                let (s, c) = incidence_rad.sin_cos();
                let root = (eps - s * s).sqrt();
                let gamma = (c - root) / (c + root);
                gamma.norm_sqr()
            }
        }
    }
}

/// Radar and LiDAR properties of a surface or volume.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Diffuse backscatter coefficient σ0, dB (m²/m²).
    pub sigma0_db: f64,
    /// Extra σ0 at exact normal incidence for specular surfaces, dB (−∞: none).
    pub specular_db: f64,
    /// 1-σ width of the specular lobe, degrees.
    pub specular_width_deg: f64,
    /// Two-way radar attenuation inside the volume, dB/m (∞: opaque).
    pub attenuation_db_per_m: f64,
    /// Mirror kind for ghosts.
    pub reflector: Reflector,
    /// LiDAR diffuse reflectivity, 0–1.
    pub reflectivity: f64,
    /// Extra LiDAR dropout probability on this surface (dark paint, glass), 0–1.
    pub lidar_dropout: f64,
    /// Probability that a LiDAR beam passes through (foliage gaps, mesh), 0–1.
    pub lidar_pass: f64,
}

/// One solid part of an object, in the object frame (x forward, y left, z up from the ground
/// under the object's origin).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Part {
    /// Shape in the object frame.
    pub shape: Shape,
    /// Class of the part (a tree has a trunk and a canopy).
    pub class: ObjectClass,
    /// Material.
    pub material: Material,
}

/// How an object moves.
#[derive(Clone, Debug, PartialEq)]
pub enum Motion {
    /// Fixed pose: (x, y) m, yaw rad.
    Static {
        /// Position, m.
        position: [f64; 2],
        /// Heading, rad.
        yaw: f64,
    },
    /// Along a path at constant speed: arc length `s0 + speed·t`, standing at the start while
    /// it is negative (a pedestrian waiting to cross) and at the end once past it.
    Path {
        /// The route.
        path: Arc<Path>,
        /// Arc length at t = 0, m (may be negative: starts moving later).
        s0: f64,
        /// Speed, m/s (> 0).
        speed: f64,
    },
}

/// The planar state of an object at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectState {
    /// Position (x, y), m.
    pub position: [f64; 2],
    /// Ground height under the origin, m.
    pub ground_z: f64,
    /// Heading, rad.
    pub yaw: f64,
    /// Velocity (x, y), m/s.
    pub velocity: [f64; 2],
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
}

/// An object of the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    /// Index in the scene's object list.
    pub id: u32,
    /// Main class.
    pub class: ObjectClass,
    /// Solid parts (object frame).
    pub parts: Vec<Part>,
    /// Motion.
    pub motion: Motion,
}

impl Object {
    /// Whether it moves.
    pub fn is_moving(&self) -> bool {
        matches!(self.motion, Motion::Path { .. })
    }

    /// Planar state at time `t`, s (ground height filled in by the caller's terrain).
    pub fn state_at(&self, t: f64, terrain: &super::terrain::Terrain) -> ObjectState {
        match &self.motion {
            Motion::Static { position, yaw } => ObjectState {
                position: *position,
                ground_z: terrain.height(position[0], position[1]),
                yaw: *yaw,
                velocity: [0.0, 0.0],
                yaw_rate: 0.0,
            },
            Motion::Path { path, s0, speed } => {
                let len = path.length();
                let s_raw = s0 + speed * t;
                let moving = s_raw > 0.0 && s_raw < len;
                let p = path.at(s_raw.clamp(0.0, len));
                let v = if moving { *speed } else { 0.0 };
                ObjectState {
                    position: p.position,
                    ground_z: terrain.height(p.position[0], p.position[1]),
                    yaw: p.heading,
                    velocity: [v * p.heading.cos(), v * p.heading.sin()],
                    yaw_rate: v * p.curvature,
                }
            }
        }
    }
}
