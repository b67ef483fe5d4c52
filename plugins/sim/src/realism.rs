//! Realism statistics of the synthetic world, per preset: how the LiDAR label and the radar
//! cube look, to compare with RaDelft's scenes (open road vs urban) and the phenomenology
//! numbers.
//!
//! The first return is computed from the LiDAR **truth** with the thesis' label rule
//! (thesis-summary.md, DESIGN.md §2): points on objects (not ground, not the ego vehicle) with a
//! height 0.1–2.5 m above the true road surface, moved into the radar frame, projected to the
//! nearest (range, azimuth) bin; per valid azimuth column the nearest such bin, or no-hit = R.
//! **Kerbs count as ground surface**, not obstacles: a 12 cm kerb and the pavement behind it are
//! part of the surface the thesis' pipeline segments as ground (Patchwork++ accepts such steps
//! as ground, and the 0.1 m lower band exists to drop "very low structures", thesis §3.1.2), so
//! the truth rule treats them the same way.

use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

use radar_ogm::cube::RdaCube;
use radar_ogm::geometry::PolarGeometry;
use radar_ogm::source::FrameSource;

use crate::config::SimConfig;
use crate::error::SimError;
use crate::lidar::{HitKind, PointTruth};
use crate::radar::RadarModel;
use crate::scatterer::{Scatterer, ScattererKind};
use crate::scene::ObjectClass;
use crate::source::SimSource;

/// Label height band above the road, m (thesis eqs. 3.3–3.4).
pub const LABEL_HEIGHT_M: (f32, f32) = (0.1, 2.5);

/// First return per azimuth column (range bin, or R = no-hit) from one LiDAR sweep and its
/// truth. `lidar_to_radar` maps LiDAR-frame points into the radar frame; points behind the
/// radar (x ≤ 0) are dropped.
pub fn first_return_from_truth(
    points: &[[f32; 4]],
    truth: &[PointTruth],
    lidar_to_radar: &Isometry3<f64>,
    geometry: &PolarGeometry,
    out: &mut Vec<usize>,
) {
    first_return_from_truth_where(points, truth, lidar_to_radar, geometry, |q| q[0] > 0.0, out);
}

/// [`first_return_from_truth`] with the label pipeline's own spatial crop: only points whose
/// radar-frame position (x, y, z, m, rounded to `f32` as the pipeline stores it) passes `keep`
/// count. Pass the pipeline's field-of-view and ego-box test here so that the truth and the
/// pipeline differ only in ground segmentation and the plane fit.
pub fn first_return_from_truth_where(
    points: &[[f32; 4]],
    truth: &[PointTruth],
    lidar_to_radar: &Isometry3<f64>,
    geometry: &PolarGeometry,
    keep: impl Fn(&[f32; 3]) -> bool,
    out: &mut Vec<usize>,
) {
    let r = geometry.range_bins();
    out.clear();
    out.resize(geometry.azimuth_bins(), r);
    for (p, t) in points.iter().zip(truth) {
        if t.kind != HitKind::Object
            || t.class == Some(ObjectClass::Kerb)
            || t.height_above_road_m < LABEL_HEIGHT_M.0
            || t.height_above_road_m > LABEL_HEIGHT_M.1
        {
            continue;
        }
        let q = lidar_to_radar * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        let q = [q.x as f32, q.y as f32, q.z as f32];
        if !keep(&q) {
            continue;
        }
        if let Some((rb, ab)) = geometry.nearest_bin_of_point(q[0] as f64, q[1] as f64, q[2] as f64) {
            if rb < out[ab] {
                out[ab] = rb;
            }
        }
    }
}

/// Realism numbers of one preset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PresetRealism {
    /// Preset name.
    pub preset: String,
    /// Scene number 1..7.
    pub scene_number: usize,
    /// Frames evaluated.
    pub frames: usize,
    /// Share of valid azimuth columns whose LiDAR first return is no-hit.
    pub no_hit_share: f64,
    /// Quartiles (25, 50, 75 %) of the first-return range over hit columns, m.
    pub first_return_quartiles_m: [f64; 3],
    /// Mean cube magnitude of noise alone (linear).
    pub noise_floor: f64,
    /// SNR (peak over mean noise power, dB) of a 10 dBsm car on boresight at 10, 30 and 50 m.
    pub car_snr_db: [f64; 3],
    /// 3-D local maxima of the cube above noise floor + 15 dB, per frame.
    pub peaks_per_frame: f64,
    /// Share of the noise-free cube energy from static structure, vegetation, ground, actors
    /// and ghosts (synthesised separately, so the shares sum to about 1).
    pub energy_share: EnergyShare,
    /// Ghost scatterers per frame.
    pub ghosts_per_frame: f64,
    /// Scatterers per frame.
    pub scatterers_per_frame: f64,
    /// LiDAR points per sweep.
    pub lidar_points_per_frame: f64,
}

/// Energy shares by scatterer kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyShare {
    /// Static structure.
    pub static_structure: f64,
    /// Vegetation.
    pub vegetation: f64,
    /// Road clutter.
    pub ground: f64,
    /// Moving actors.
    pub actors: f64,
    /// Ghosts.
    pub ghosts: f64,
}

/// Count 3-D local maxima (26-neighbourhood, ties count once at the first) above `threshold`.
pub fn count_peaks(cube: &RdaCube, threshold: f32) -> usize {
    let (nr, nd, na) = cube.dim();
    let v = cube.as_slice();
    let idx = |r: usize, d: usize, a: usize| (r * nd + d) * na + a;
    let mut n = 0;
    for r in 0..nr {
        for d in 0..nd {
            for a in 0..na {
                let x = v[idx(r, d, a)];
                if x <= threshold {
                    continue;
                }
                let mut is_max = true;
                'nb: for dr in -1i64..=1 {
                    for dd in -1i64..=1 {
                        for da in -1i64..=1 {
                            if dr == 0 && dd == 0 && da == 0 {
                                continue;
                            }
                            let rr = r as i64 + dr;
                            let aa = a as i64 + da;
                            if rr < 0 || rr >= nr as i64 || aa < 0 || aa >= na as i64 {
                                continue;
                            }
                            // Doppler is cyclic.
                            let ddd = (d as i64 + dd).rem_euclid(nd as i64) as usize;
                            let y = v[idx(rr as usize, ddd, aa as usize)];
                            if y > x {
                                is_max = false;
                                break 'nb;
                            }
                        }
                    }
                }
                if is_max {
                    n += 1;
                }
            }
        }
    }
    n
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q * (sorted.len() - 1) as f64;
    let (i, f) = (pos.floor() as usize, pos.fract());
    if i + 1 < sorted.len() {
        sorted[i] * (1.0 - f) + sorted[i + 1] * f
    } else {
        sorted[i]
    }
}

/// Evaluate one configuration (its preset) over its frames.
pub fn evaluate(config: SimConfig) -> Result<PresetRealism, SimError> {
    let mut src = SimSource::new(config.clone())?;
    let geometry = src.geometry().clone();
    let mut quiet = RadarModel::new(src.sensor().clone(), config.radar.clone().noise_free())?;
    let noise_floor = src.radar_model().noise_floor();
    let to_db = |peak: f64| 20.0 * (peak / noise_floor).log10();
    let car_snr_db = [10.0, 30.0, 50.0].map(|r| to_db(src.radar_model().on_grid_peak(10.0, r)));
    let lidar_to_radar = src.radar_extrinsic().inverse() * src.lidar_extrinsic();
    let mut cube = RdaCube::zeros(&geometry);
    let mut part = RdaCube::zeros(&geometry);
    let mut fr = Vec::new();
    let (mut hit_ranges, mut no_hit, mut valid_cols) = (Vec::new(), 0usize, 0usize);
    let (mut peaks, mut ghosts, mut scat, mut lidar_pts) = (0usize, 0usize, 0usize, 0usize);
    let mut energy = [0.0f64; 5];
    let threshold = (noise_floor * 10f64.powf(15.0 / 20.0)) as f32;
    let mut group: Vec<Scatterer> = Vec::new();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(config.seed ^ 0xEE);
    for k in 0..config.frames {
        src.render_frame(k, Some(&mut cube), None)?;
        peaks += count_peaks(&cube, threshold);
        let sc = src.last_scatterers().to_vec();
        scat += sc.len();
        ghosts += sc.iter().filter(|s| s.kind == ScattererKind::Ghost).count();
        for (gi, kinds) in [
            &[ScattererKind::Static][..],
            &[ScattererKind::Vegetation],
            &[ScattererKind::Ground],
            &[ScattererKind::Actor],
            &[ScattererKind::Ghost],
        ]
        .iter()
        .enumerate()
        {
            group.clear();
            group.extend(sc.iter().filter(|s| kinds.contains(&s.kind)));
            if group.is_empty() {
                continue;
            }
            quiet.synthesize_cube(&group, &mut rng, &mut part)?;
            energy[gi] += part.as_slice().iter().map(|&x| (x as f64) * (x as f64)).sum::<f64>();
        }
        if let (Some(points), Some(truth)) = (src.last_lidar_points(), src.last_lidar_truth()) {
            lidar_pts += points.len();
            first_return_from_truth(points, truth, &lidar_to_radar, &geometry, &mut fr);
            for (a, &rb) in fr.iter().enumerate() {
                if !geometry.column_is_valid(a) {
                    continue;
                }
                valid_cols += 1;
                if rb >= geometry.range_bins() {
                    no_hit += 1;
                } else {
                    hit_ranges.push(geometry.range_of(rb));
                }
            }
        }
    }
    hit_ranges.sort_by(|a, b| a.total_cmp(b));
    let total_e: f64 = energy.iter().sum::<f64>().max(1e-300);
    let n = config.frames as f64;
    Ok(PresetRealism {
        preset: config.preset.name().into(),
        scene_number: config.preset.scene_number(),
        frames: config.frames,
        no_hit_share: if valid_cols > 0 { no_hit as f64 / valid_cols as f64 } else { f64::NAN },
        first_return_quartiles_m: [
            quantile(&hit_ranges, 0.25),
            quantile(&hit_ranges, 0.5),
            quantile(&hit_ranges, 0.75),
        ],
        noise_floor,
        car_snr_db,
        peaks_per_frame: peaks as f64 / n,
        energy_share: EnergyShare {
            static_structure: energy[0] / total_e,
            vegetation: energy[1] / total_e,
            ground: energy[2] / total_e,
            actors: energy[3] / total_e,
            ghosts: energy[4] / total_e,
        },
        ghosts_per_frame: ghosts as f64 / n,
        scatterers_per_frame: scat as f64 / n,
        lidar_points_per_frame: lidar_pts as f64 / n,
    })
}
