//! The scatterers the radar sees in one frame (phenomenology §1, §5, §6 and recommendations
//! 4–12).
//!
//! - **Fixed scattering points per object**, generated once per scene in the object frame
//!   (recommendation 4: positions fixed on the object so speckle decorrelates with geometry):
//!   surface patches on walls, hedges, fences, kerbs and car shells (σ = σ0·A·cos α plus a
//!   Gaussian specular lobe for walls and rails); volume points inside vegetation; cylinder
//!   segments for poles and trunks (σ ≈ π·a·R in total, the near-field PO cylinder of §1);
//!   20 dominant centres per car (wheelhouses, bumper corners, plates, mirrors, pillars,
//!   underbody) sharing the 3GPP aspect RCS (sides 20.8, front 15.5, rear 14.6 dBsm, 7 dBsm
//!   floor, recommendation 5) by how squarely they face the radar, with log-normal σ = 3.41 dB
//!   per car and frame (recommendation 6); pedestrians as torso + 2 legs + 2 arms (−5 dBsm,
//!   Swerling 1 per frame, limb micro-Doppler at ≈ 1 Hz gait, recommendation 13); cyclists as
//!   frame + rider (−3 dBsm) plus rim points spanning 0…2v.
//! - **Occlusion** by casting a ray from the radar to every point: an opaque primitive or the
//!   terrain in between hides it; vegetation in between attenuates it by 3.1 dB/m two-way
//!   (Weissberger at 77 GHz, §6), so the radar sees cars and walls behind hedges and under
//!   canopies that the LiDAR does not.
//! - **Ground clutter**: patches on the height field on a polar grid around the radar, σ0 by
//!   grazing angle (−40 dB at 1°, −30 at 3°, −20 at 10°, −15 at 20°, recommendation 8) times
//!   the patch area, exponential power (Rayleigh speckle).
//! - **Multipath ghosts** by the image method behind every visible reflecting face
//!   (concrete facades with Fresnel TE |Γ| for ε = 5.24 − 0.32j, metal rails |Γ| = 1), emitted
//!   only when the specular point lies on the face and both legs are clear; type 2 at the
//!   mirror point with |Γ|⁴, type 1 at (R_d + R_m)/2 with 2|Γ|²(R_d/R_m)², each times a
//!   roughness/size factor uniform in [−10, 0] dB (recommendation 10).
//! - Every scatterer gets a uniform random phase (speckle) and its velocity relative to the
//!   radar in the radar frame (ego translation and yaw rate, actor motion, limb motion).
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

mod clutter;
mod multipath;
mod templates;

pub use clutter::road_sigma0;

use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::Exp1;
use serde::{Deserialize, Serialize};

use crate::ego::EgoState;
use crate::error::SimError;
use crate::lidar::{hash3, unit};
use crate::raycast::Caster;
use crate::scatterer::{Scatterer, ScattererKind};
use crate::scene::{ObjectClass, Ray, Scene, Snapshot};
use multipath::Reflective;
use templates::{Limb, TKind, Template, CYCLIST_RCS, PEDESTRIAN_RCS};

/// Extraction parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExtractParams {
    /// Scatterers farther than this are ignored, m.
    pub max_range_m: f64,
    /// Half field of view in azimuth, degrees.
    pub fov_half_deg: f64,
    /// Surface patch density on walls, hedges, fences and car shells, 1/m².
    pub surface_density_per_m2: f64,
    /// Walls are sampled up to this height above their base, m (the elevation pattern makes
    /// higher parts weak, and the cube has no elevation).
    pub wall_sample_height_m: f64,
    /// Add road clutter.
    pub ground_clutter: bool,
    /// Radial spacing of clutter patches, m.
    pub ground_range_step_m: f64,
    /// Azimuth spacing of clutter patches, degrees.
    pub ground_azimuth_step_deg: f64,
    /// Roughness of the ground surface: dB added to the dry dense-asphalt σ0(ψ) table of
    /// recommendation 8 ([`road_sigma0`]) for every diffuse ground patch, in [−20, 20]. Phen. §1
    /// gives +5 … +10 dB for rougher or porous asphalt; the default, 10 dB, is that range's rough
    /// end. It was chosen by measurement (issue 11; README "How hard the world is"): at 0 dB
    /// `cfar-ism`'s errors were 85–90 % early returns, at 10 dB its OS-CFAR thresholds rise
    /// with the clutter and it trades early false alarms for missed returns as the thesis'
    /// ISM does (IoU_free below IoU_unfree by less). The discrete strong road points are not
    /// scaled.
    pub ground_roughness_db: f64,
    /// Add multipath ghosts.
    pub ghosts: bool,
    /// Ghost sources farther than this are ignored, m.
    pub ghost_max_range_m: f64,
    /// Sources weaker than this make no ghosts, m².
    pub ghost_min_rcs_m2: f64,
}

impl Default for ExtractParams {
    fn default() -> Self {
        ExtractParams {
            max_range_m: 60.0,
            fov_half_deg: 80.0,
            surface_density_per_m2: 2.0,
            wall_sample_height_m: 5.0,
            ground_clutter: true,
            ground_range_step_m: 0.4,
            ground_azimuth_step_deg: 1.5,
            ground_roughness_db: 10.0,
            ghosts: true,
            ghost_max_range_m: 50.0,
            ghost_min_rcs_m2: 0.3,
        }
    }
}

impl ExtractParams {
    /// Check the values.
    pub fn validate(&self) -> Result<(), SimError> {
        let pos = |f: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(SimError::config(f, format!("must be finite and > 0, got {v}")))
            }
        };
        pos("extract.max_range_m", self.max_range_m)?;
        pos("extract.fov_half_deg", self.fov_half_deg)?;
        pos("extract.surface_density_per_m2", self.surface_density_per_m2)?;
        pos("extract.wall_sample_height_m", self.wall_sample_height_m)?;
        pos("extract.ground_range_step_m", self.ground_range_step_m)?;
        pos("extract.ground_azimuth_step_deg", self.ground_azimuth_step_deg)?;
        pos("extract.ghost_max_range_m", self.ghost_max_range_m)?;
        if !(self.ground_roughness_db.is_finite() && (-20.0..=20.0).contains(&self.ground_roughness_db)) {
            return Err(SimError::config(
                "extract.ground_roughness_db",
                format!("must be finite and in [-20, 20] dB, got {}", self.ground_roughness_db),
            ));
        }
        if self.fov_half_deg > 90.0 {
            return Err(SimError::config("extract.fov_half_deg", format!("must be ≤ 90, got {}", self.fov_half_deg)));
        }
        if self.surface_density_per_m2 > 100.0 {
            return Err(SimError::config("extract.surface_density_per_m2", "must be ≤ 100 /m²"));
        }
        if !(self.ghost_min_rcs_m2.is_finite() && self.ghost_min_rcs_m2 >= 0.0) {
            return Err(SimError::config("extract.ghost_min_rcs_m2", "must be ≥ 0"));
        }
        Ok(())
    }
}
/// The per-scene extractor: object templates and reflector faces (built once).
#[derive(Clone, Debug)]
pub struct Extractor {
    params: ExtractParams,
    templates: Vec<Vec<Template>>,
    radii: Vec<f64>,
    reflectors: Vec<Reflective>,
    scratch: Vec<u64>,
    /// The scene seed (fixed per-scatterer phases and clutter fields hash from it).
    seed: u64,
}

/// Per-frame statistics of an extraction.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExtractStats {
    /// Candidate points cast against the scene.
    pub candidates: usize,
    /// Hidden by an opaque primitive or the terrain.
    pub occluded: usize,
    /// Ghosts emitted.
    pub ghosts: usize,
}

impl Extractor {
    /// Build templates for every object of a scene (deterministic in the scene seed).
    pub fn new(scene: &Scene, params: ExtractParams) -> Result<Extractor, SimError> {
        params.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(scene.seed ^ 0x5CA7_7E25);
        let mut templates = Vec::with_capacity(scene.objects.len());
        let mut radii = Vec::with_capacity(scene.objects.len());
        for o in &scene.objects {
            let mut t = Vec::new();
            templates::object_templates(o, &params, &mut rng, &mut t);
            let r = o
                .parts
                .iter()
                .map(|p| {
                    let b = p.shape.aabb();
                    let dx = b.max[0].abs().max(b.min[0].abs());
                    let dy = b.max[1].abs().max(b.min[1].abs());
                    (dx * dx + dy * dy).sqrt()
                })
                .fold(0.0, f64::max);
            templates.push(t);
            radii.push(r);
        }
        let reflectors = multipath::reflecting_faces(scene);
        Ok(Extractor { params, templates, radii, reflectors, scratch: Vec::new(), seed: scene.seed })
    }

    /// Parameters.
    pub fn params(&self) -> &ExtractParams {
        &self.params
    }

    /// Total number of fixed scattering points over all objects.
    pub fn template_count(&self) -> usize {
        self.templates.iter().map(Vec::len).sum()
    }

    /// Scatterers of one frame in the radar frame. `radar_extrinsic` is vehicle ← radar.
    /// `out` is cleared and filled.
    pub fn extract(
        &mut self,
        scene: &Scene,
        snapshot: &Snapshot,
        ego: &EgoState,
        radar_extrinsic: &Isometry3<f64>,
        rng: &mut impl Rng,
        out: &mut Vec<Scatterer>,
    ) -> ExtractStats {
        out.clear();
        let mut stats = ExtractStats::default();
        let caster = snapshot.caster(&scene.terrain);
        let world_from_radar = ego.pose * radar_extrinsic;
        let radar_from_world = world_from_radar.inverse();
        let radar_pos = world_from_radar * Point3::origin();
        let radar_vel = ego.point_velocity(&radar_extrinsic.translation.vector);
        let p = &self.params;
        let cos_fov = p.fov_half_deg.to_radians().cos();
        let fwd = world_from_radar.rotation * Vector3::x();
        let t = snapshot.time;
        // Sources for ghosts: (world position, world velocity, rcs).
        let mut sources: Vec<(Vector3<f64>, Vector3<f64>, f64)> = Vec::new();
        let mut scratch = std::mem::take(&mut self.scratch);
        let push = |pos_w: Vector3<f64>,
                    vel_w: Vector3<f64>,
                    rcs: f64,
                    kind: ScattererKind,
                    out: &mut Vec<Scatterer>,
                    phase: f64| {
            if !(rcs > 0.0 && rcs.is_finite()) {
                return;
            }
            let pos_r = radar_from_world * Point3::from(pos_w);
            let vel_r = radar_from_world.rotation * (vel_w - radar_vel);
            out.push(Scatterer { position: pos_r.coords, velocity: vel_r, rcs_m2: rcs, phase_rad: phase, kind });
        };
        for (oi, obj) in scene.objects.iter().enumerate() {
            let st = snapshot.states[oi];
            let dx = st.position[0] - radar_pos.x;
            let dy = st.position[1] - radar_pos.y;
            let dist = (dx * dx + dy * dy).sqrt();
            if dist - self.radii[oi] > p.max_range_m {
                continue;
            }
            let moving = obj.is_moving();
            let kind_of = |class: ObjectClass| {
                if moving {
                    ScattererKind::Actor
                } else if class.is_vegetation() {
                    ScattererKind::Vegetation
                } else {
                    ScattererKind::Static
                }
            };
            let (sy, cy) = st.yaw.sin_cos();
            let to_world = |v: [f64; 3]| Vector3::new(cy * v[0] - sy * v[1], sy * v[0] + cy * v[1], v[2]);
            let obj_vel = Vector3::new(st.velocity[0], st.velocity[1], 0.0);
            let speed = (st.velocity[0].powi(2) + st.velocity[1].powi(2)).sqrt();
            let heading = to_world([1.0, 0.0, 0.0]);
            // Fluctuation: cars log-normal (3.41 dB) tied to the aspect (a 1° step redraws
            // it, a stopped scene keeps it: frozen speckle); pedestrians/cyclists Swerling 1.
            let fluct = match obj.class {
                ObjectClass::Car => {
                    let v = [radar_pos.x - st.position[0], radar_pos.y - st.position[1]];
                    let aspect = (v[1].atan2(v[0]) - st.yaw).to_degrees().rem_euclid(360.0).floor() as u64;
                    let g = gaussian(hash3(scene.seed ^ 0xF1C7, oi as u64, aspect));
                    10f64.powf(3.41 * g / 10.0)
                }
                ObjectClass::Pedestrian | ObjectClass::Cyclist => rng.sample::<f64, _>(Exp1),
                _ => 1.0,
            };
            // Car aspect: direction from the car to the radar in the car frame.
            let car_aspect = if obj.class == ObjectClass::Car {
                let v = Vector3::new(radar_pos.x - st.position[0], radar_pos.y - st.position[1], 0.0);
                let lx = cy * v.x + sy * v.y;
                let ly = -sy * v.x + cy * v.y;
                Some((ly.atan2(lx), Vector3::new(lx, ly, 0.0).normalize()))
            } else {
                None
            };
            let centre_weight_sum = car_aspect.map(|(_, view)| {
                self.templates[oi]
                    .iter()
                    .filter_map(|tp| match tp.kind {
                        TKind::CarCentre { normal, .. } => Some(centre_weight(&normal, &view)),
                        _ => None,
                    })
                    .sum::<f64>()
                    .max(1e-9)
            });
            let gait = 2.0 * std::f64::consts::PI * (speed / 1.4).max(0.3) * t;
            for (ti, tp) in self.templates[oi].iter().enumerate() {
                // Fixed per scatterer (frozen speckle): phases move only with geometry.
                let phase = std::f64::consts::TAU * unit(hash3(scene.seed ^ 0x9A5E, oi as u64, ti as u64));
                let mut pos_w = Vector3::new(st.position[0], st.position[1], st.ground_z) + to_world(tp.pos);
                let mut vel_w =
                    obj_vel + Vector3::new(0.0, 0.0, st.yaw_rate).cross(&to_world([tp.pos[0], tp.pos[1], 0.0]));
                let los = pos_w - radar_pos.coords;
                let range = los.norm();
                if range < 0.5 || range > p.max_range_m {
                    continue;
                }
                let u = los / range;
                if u.dot(&fwd) < cos_fov {
                    continue;
                }
                let rcs = match tp.kind {
                    TKind::Patch { normal, area } => {
                        let n = to_world(normal);
                        let cos_a = -u.dot(&n);
                        if cos_a <= 0.0 {
                            continue;
                        }
                        let m = tp.material;
                        let mut s0 = 10f64.powf(m.sigma0_db / 10.0) * cos_a;
                        if m.specular_db.is_finite() && m.specular_width_deg > 0.0 {
                            let a = cos_a.clamp(-1.0, 1.0).acos().to_degrees();
                            s0 += 10f64.powf(m.specular_db / 10.0) * (-0.5 * (a / m.specular_width_deg).powi(2)).exp();
                        }
                        s0 * area
                    }
                    TKind::Volume { volume } => 10f64.powf(tp.material.sigma0_db / 10.0) * volume,
                    TKind::Cylinder { radius, count } => {
                        // Move the point to the side of the cylinder that faces the radar.
                        let h = Vector3::new(u.x, u.y, 0.0);
                        if h.norm() > 1e-9 {
                            pos_w -= h.normalize() * radius;
                        }
                        std::f64::consts::PI * radius * range / count
                    }
                    TKind::CarCentre { normal, scale } => {
                        let (aspect, view) = car_aspect.unwrap_or((0.0, Vector3::x()));
                        let w = centre_weight(&normal, &view);
                        if w <= 0.0 {
                            continue;
                        }
                        car_aspect_rcs(aspect) * scale * w / centre_weight_sum.unwrap_or(1.0) * fluct
                    }
                    TKind::Body { fraction, limb } => {
                        let class_rcs = if tp.class == ObjectClass::Pedestrian { PEDESTRIAN_RCS } else { CYCLIST_RCS };
                        // Limb micro-Doppler about the body speed (legs 0…2v, arms ±0.5v).
                        let extra = match limb {
                            Limb::Torso => 0.0,
                            Limb::Leg(ph) => speed * (gait + ph).sin(),
                            Limb::Arm(ph) => 0.5 * speed * (gait + ph).sin(),
                        };
                        vel_w += heading * extra;
                        class_rcs * fraction * fluct
                    }
                    TKind::Rim { radius, angle0, fraction } => {
                        // Point on a wheel rolling at `speed`: angle from the contact point.
                        let ang = angle0 + speed * t / radius;
                        let off_fwd = -radius * ang.sin();
                        let off_up = -radius * ang.cos();
                        pos_w += heading * off_fwd + Vector3::new(0.0, 0.0, off_up);
                        // Rolling without slip: v·(1 − cos ψ) forward, v·sin ψ up (ψ from contact).
                        vel_w = heading * (speed * (1.0 - ang.cos())) + Vector3::new(0.0, 0.0, speed * ang.sin());
                        CYCLIST_RCS * fraction * fluct
                    }
                    TKind::Fixed { rcs } => rcs,
                    TKind::Centre { normal, rcs } => {
                        let cos_a = -u.dot(&to_world(normal));
                        if cos_a <= 0.0 {
                            continue;
                        }
                        rcs * cos_a
                    }
                };
                stats.candidates += 1;
                let Some(transmission) = transmission(&caster, &radar_pos, &pos_w, &mut scratch) else {
                    stats.occluded += 1;
                    // Occluded sources still light up ghosts via a reflector (NLOS).
                    if p.ghosts && rcs >= p.ghost_min_rcs_m2 && !tp.class.is_vegetation() {
                        sources.push((pos_w, vel_w, rcs));
                    }
                    continue;
                };
                let rcs_eff = rcs * transmission;
                if p.ghosts
                    && rcs >= p.ghost_min_rcs_m2
                    && !tp.class.is_vegetation()
                    && !matches!(tp.class, ObjectClass::Building | ObjectClass::Wall)
                {
                    sources.push((pos_w, vel_w, rcs));
                }
                push(pos_w, vel_w, rcs_eff, kind_of(tp.class), out, phase);
            }
        }
        if p.ground_clutter {
            self.ground_clutter(
                scene,
                &caster,
                &world_from_radar,
                &radar_pos,
                &radar_vel,
                out,
                &mut scratch,
                &mut stats,
            );
        }
        if p.ghosts {
            self.ghosts(&caster, &radar_pos, &radar_from_world, &radar_vel, &sources, out, &mut scratch, &mut stats);
        }
        self.scratch = scratch;
        stats
    }
}

/// The 3GPP car RCS lobes (dBsm) at aspect `aspect` (radians, 0 = radar ahead of the car's
/// nose, π/2 = radar on its left side), linear m².
pub fn car_aspect_rcs(aspect: f64) -> f64 {
    let a = aspect.to_degrees();
    let lobe = |peak: f64, centre: f64, width: f64| {
        let mut d = (a - centre).abs() % 360.0;
        if d > 180.0 {
            d = 360.0 - d;
        }
        peak - (12.0 * (d / width).powi(2)).min(30.0)
    };
    let db = lobe(15.5, 0.0, 40.5)
        .max(lobe(14.6, 180.0, 36.3))
        .max(lobe(20.8, 90.0, 26.9))
        .max(lobe(20.8, -90.0, 26.9))
        .max(7.0);
    10f64.powf(db / 10.0)
}

fn centre_weight(normal: &[f64; 3], view: &Vector3<f64>) -> f64 {
    let c = normal[0] * view.x + normal[1] * view.y;
    if c > 0.0 {
        c * c
    } else {
        0.0
    }
}
/// Two-way power transmission from `from` to `to`: `None` if an opaque primitive or the
/// terrain lies in between, else the vegetation loss (≤ 1).
pub(super) fn transmission(
    caster: &Caster<'_>,
    from: &Point3<f64>,
    to: &Vector3<f64>,
    scratch: &mut Vec<u64>,
) -> Option<f64> {
    let d = to - from.coords;
    let dist = d.norm();
    if dist < 1e-6 {
        return Some(1.0);
    }
    let ray = Ray { origin: *from, direction: d / dist };
    let eps = 0.06 + 2e-3 * dist;
    let t_end = dist - eps;
    if t_end <= 0.0 {
        return Some(1.0);
    }
    if caster.terrain.intersect(&ray, t_end).is_some() {
        return None;
    }
    let mut blocked = false;
    let mut loss_db = 0.0;
    caster.for_each_span(&ray, t_end, scratch, |prim, span| {
        if blocked {
            return;
        }
        let a = prim.material.attenuation_db_per_m;
        if a.is_finite() {
            let inside = span.t_out.min(t_end) - span.t_in.max(0.0);
            if inside > 0.0 {
                loss_db += a * inside;
            }
        } else if span.t_in < t_end {
            blocked = true;
        }
    });
    if blocked {
        None
    } else {
        Some(10f64.powf(-loss_db / 10.0))
    }
}

/// Standard normal from a 64-bit hash (Box–Muller on two 26-bit halves).
pub(crate) fn gaussian(h: u64) -> f64 {
    let u1 = ((h >> 38) as f64 + 0.5) / (1u64 << 26) as f64;
    let u2 = (((h >> 12) & ((1 << 26) - 1)) as f64 + 0.5) / (1u64 << 26) as f64;
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}
