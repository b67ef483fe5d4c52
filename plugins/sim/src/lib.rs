//! `radar-ogm-sim`: a synthetic driving world — scenes, ego motion, odometry, a 128-beam LiDAR
//! and radar cubes (or ADC frames) — behind the core's [`radar_ogm::FrameSource`].
//!
//! # Pipeline of one frame
//! [`scene`] (a seeded preset: terrain, objects, routes) → [`Scene::snapshot`](scene::Scene::snapshot)
//! at the frame time (moving actors placed) → [`extract`] (the scatterers the radar sees, in the
//! radar frame) → [`radar`] (cube- or ADC-level synthesis, the radar side's module) and, at the
//! LiDAR's own timestamp, [`lidar`] (a sweep with per-point truth). [`SimSource`] ties them
//! together; [`realism`] and [`picture`] check how the result looks.
//!
//! # Modelling choices and their sources
//! `reference/radar-phenomenology.md` is cited as "phen.".
//! - **Ground** ([`scene::terrain`]): z = h(x, y) = grade and cross-fall (≤ 2 % / 0.5 %), a long
//!   wave (0.1–0.6 m amplitude, 90–160 m wavelength) and raised-cosine speed humps
//!   (5–9 cm, 3.6–5 m long) across the road; the vehicle's pitch and roll come from the heights
//!   under its four wheels ([`ego::pose_on_route`]).
//! - **Objects** ([`scene::object`], [`scene::presets`]): boxes turned about z, vertical
//!   cylinders and spheres. Buildings/walls, kerbs (12 cm), parked and moving cars (body +
//!   glazed cabin), cyclists, pedestrians, poles, W-beam guard rails on posts, mesh fences,
//!   hedges and trees (trunk below, crown entirely above 2.5 m, so the LiDAR label ignores
//!   crowns and the radar sees under them). Radar material: σ0, a Gaussian specular lobe,
//!   two-way attenuation for vegetation (3.1 dB/m, Weissberger at 77 GHz, phen. §6), mirror kind
//!   for ghosts (concrete ε = 5.24 − 0.32j from ITU-R P.2040, metal). LiDAR material:
//!   reflectivity, extra dropout (glass, phen. §6/§8), pass-through share (foliage gaps, mesh).
//! - **Layout diversity** (issue 11, [`scene::presets`]): per 100 m segment of road, from the
//!   scene seed, a half-width per side (2.5–7 m by preset), building setbacks (0–20 m) with
//!   ±2 m recesses, gaps and whole empty sides, a height scale (×0.6–1.4) and parking per side;
//!   bends of 15–300 m radius turning either way; 1–10 roadside objects per 100 m (bins,
//!   bollards, signs, poles, parked bicycles, hedge pieces, small trees); vehicles drawn as
//!   small car, sedan, van, truck or bus (vehicle RCS scaled by side area); pedestrians
//!   standing, walking at 0.6–1.8 m/s or crossing diagonally; open road and mixed scenes get
//!   sparse far structure (tree lines, field hedges, farm buildings; rails at 1.5–8 m that
//!   come and go); the urban canyon has cross streets every ≈ 130 m, the first anywhere in
//!   its first block; campus and parking-lot fences are present per segment and side with
//!   probability ¾, at the preset's offset ±40 % (the campus' lawns: its fence 16 m from the
//!   kerb, trees every 20 m).
//! - **Radar-side structure**: facades as discrete 0–10 dBsm centres every 1–3 m over the
//!   diffuse σ0; fence and rail posts 0–10 dBsm; road clutter at the rough end of phen. §1
//!   (the dense-asphalt σ0 table + 10 dB, [`extract::ExtractParams::ground_roughness_db`]),
//!   modulated by a world-fixed log-normal field (≈ 4 dB rms) plus 0–10 dBsm strong road points; every phase and
//!   fluctuation tied to the scatterer and the geometry (frozen speckle: a stopped radar in a
//!   static scene gets identical noise-free cubes; car fluctuation redraws per degree of
//!   aspect), pedestrians and cyclists Swerling 1 per frame.
//! - **Presets**: seven, numbered like RaDelft's scenes with its split (train 1, 3, 4, 5, 7;
//!   validation 2; test 6) — see [`scene::presets`] for the table. Same seed and config → the
//!   same bytes; the route length follows the frame count.
//! - **Ego** ([`ego`]): cruise speed per preset (4–13.5 m/s, cap 15 m/s), ±10 % slow modulation,
//!   v ≤ √(a_lat/κ) with a_lat = 2 m/s² looking 25 m ahead, acceleration ≤ 1.5 and braking
//!   ≤ 2.5 m/s²; true poses at 100 Hz; odometry = true pose plus a random walk in x, y and yaw.
//!   Radar frames at 10 Hz from t = 0.05 s; LiDAR sweeps 23 ms after each radar frame. At a
//!   junction the ego stops with probability ½ (bumper 1.5 m before the cross road's
//!   sidewalk, 1.5–4 s, then on; [`ego::EgoTrajectory::simulate_with_stops`]), and road users
//!   yield to it: a constant-speed actor whose course would cross the ego's body (±1.5 m ahead
//!   and behind, ±0.3 m to the sides) is shifted along its path
//!   ([`scene::Scene::keep_clear_of_ego`]).
//! - **Mounts**: radar on the front bumper (3.7 m ahead of the rear axle, 0.8 m high — the
//!   height phen. §5 uses), LiDAR on the roof at 1.85 m yawed by 7° like RaDelft's.
//! - **LiDAR** ([`lidar`]): RoboSense Ruby Plus after phen. §8 and recommendation 15 — 128 beams
//!   −25°…+15° with 0.1° spacing near the horizon, per-laser horizontal offsets, 1800 columns,
//!   σ = 1.5 cm, blind zone 0.4 m, CARLA's reflectivity/incidence dropout rule; the rig body
//!   and a radar-mount bracket occlude low beams in the front-right sector (the origin of the
//!   excluded radar sector −63°…−37°). Truth per point: [`lidar::PointTruth`] through
//!   [`SimSource::last_lidar_truth`].
//! - **Ray casting** ([`raycast`]): uniform 2-D grid (2 m cells with z bounds) walked by a 2-D
//!   DDA, checked against brute force in the tests; the height field by a Lipschitz march
//!   ([`scene::Terrain::intersect`]).
//! - **Scatterers** ([`extract`]): fixed points per object (recommendation 4); cars as 20
//!   centres sharing the 3GPP aspect RCS (sides 20.8, front 15.5, rear 14.6, floor 7 dBsm; phen.
//!   §1, recommendation 5) with log-normal 3.41 dB fluctuation; pedestrians −5 dBsm and cyclists
//!   −3 dBsm, Swerling 1, with limb and wheel micro-Doppler (phen. §7, recommendations 6 and
//!   13); poles and trunks π·a·R (phen. §1); rails with a 32 dB specular lobe at normal and
//!   2 m² posts (recommendation 7); walls σ0 = −15 dB plus a specular lobe; road clutter σ0 by
//!   grazing angle (recommendation 8) on polar patches, exponential power; occlusion by ray
//!   casting from the radar, vegetation attenuating instead of blocking (recommendation 12);
//!   ghosts by the image method, types 1 and 2, Fresnel |Γ|, roughness factor in [−10, 0] dB
//!   (phen. §5, recommendation 10); random phases (speckle). The element pattern and R⁻⁴ are
//!   the radar model's.
//! - **Limits** ([`config::SimConfig::validate`]): ego speed ≤ 25 m/s and ≤ the speed at which
//!   range migration over one CPI reaches 5 range resolution cells (the radar model freezes
//!   positions during a frame) → [`SimError::SpeedBeyondDoppler`].
//!
//! # Not modelled (simplifications)
//! Motion during a LiDAR turn (sweeps are instantaneous), dual LiDAR returns and beam
//! divergence, the road two-ray lobing (recommendation 11), double-bounce (2R) ghosts, wet
//! roads, weather. Near-range leakage, DC, channel errors and chain-correlated noise are the
//! radar model's ([`radar`] module docs).
#![deny(missing_docs)]
// Library code returns typed errors instead of panicking (issue 16): an `unwrap`/`expect` or an
// index that could panic needs a targeted `allow` with the reason it cannot fail (numeric kernels
// carry a module-level `allow` stating the invariant that bounds their indices). Tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing))]

pub mod config;
pub mod ego;
pub mod error;
pub mod extract;
pub mod lidar;
pub mod picture;
pub mod radar;
pub mod raycast;
pub mod realism;
pub mod scatterer;
pub mod scene;
pub mod source;

pub use config::{RadarLevel, SimConfig};
pub use error::SimError;

/// The plugin's name, used as the label of its errors (`sim.<field>`).
pub const NAME: &str = "sim";
pub use source::SimSource;
