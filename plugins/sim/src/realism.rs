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
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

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
    /// Share of label first returns (LiDAR truth, valid hit columns) with radar energy: some
    /// cell of the Doppler-max map within ±2 range bins above the noise's 99th percentile
    /// (of the Doppler-max map of a noise-only cube). The rest is invisible to radar.
    pub visible_first_return_share: f64,
    /// The sensor's imperfections as measured on its cubes.
    pub sensor: SensorChecks,
}

/// The sensor-level realism numbers, measured from simulated cubes of one radar model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorChecks {
    /// Lag-1 power correlation of noise between neighbouring (range, Doppler, azimuth) bins.
    pub noise_lag1_power_correlation: [f64; 3],
    /// 99th percentile of the Doppler-max magnitude of a noise-only cube (linear).
    pub noise_doppler_max_p99: f64,
    /// Azimuth floor under a strong return: median power over the columns ≥ 3 native
    /// azimuth bins from the peak, in the peak's (range, Doppler) slice, relative to the peak,
    /// dB (noise-free, a 10 m² scatterer at 15 m), with the sensor's channel errors.
    pub azimuth_floor_db: f64,
    /// The same for an ideal (error-free) sensor: the Hann window's own far sidelobes.
    pub azimuth_floor_ideal_db: f64,
    /// Strongest cell of the leakage + DC returns alone (noise-free), dB above the mean noise
    /// magnitude.
    pub leakage_peak_db_above_noise: f64,
    /// (range row, Doppler bin, azimuth column) of that cell.
    pub leakage_peak_bin: [usize; 3],
    /// Doppler bin of zero radial velocity.
    pub zero_doppler_bin: usize,
}

/// Doppler-max magnitude map (R × A, row-major) of a cube.
pub fn doppler_max(cube: &RdaCube) -> Vec<f32> {
    let (nr, nd, na) = cube.dim();
    let v = cube.as_slice();
    let mut m = vec![0f32; nr * na];
    for r in 0..nr {
        for d in 0..nd {
            for (o, &x) in m[r * na..(r + 1) * na].iter_mut().zip(&v[(r * nd + d) * na..(r * nd + d + 1) * na]) {
                *o = o.max(x);
            }
        }
    }
    m
}

/// Measure the sensor-level checks of a radar model's parameters on `sensor`.
pub fn sensor_checks(
    sensor: &radar_ogm::geometry::SensorConfig,
    params: &crate::radar::RadarModelParams,
) -> Result<SensorChecks, SimError> {
    use nalgebra::Vector3;
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5E75);
    let mut noisy = RadarModel::new(sensor.clone(), params.clone().ideal())?;
    let g = noisy.geometry().clone();
    let mut cube = RdaCube::zeros(&g);
    noisy.synthesize_cube(&[], &mut rng, &mut cube)?;
    let noise_lag1_power_correlation = [0, 1, 2].map(|ax| lag1_power_correlation(&cube, ax));
    let mut dm: Vec<f64> = doppler_max(&cube).iter().map(|&x| x as f64).collect();
    dm.sort_by(|a, b| a.total_cmp(b));
    let noise_doppler_max_p99 = quantile(&dm, 0.99);
    let noise_floor = noisy.noise_floor();
    // Azimuth floor of one strong scatterer, with and without channel errors.
    let az = 10f64.to_radians();
    let target = Scatterer {
        position: Vector3::new(15.0 * az.cos(), 15.0 * az.sin(), 0.0),
        velocity: Vector3::zeros(),
        rcs_m2: 10.0,
        phase_rad: 0.3,
        kind: crate::scatterer::ScattererKind::Static,
    };
    let mut floor = |mut p: crate::radar::RadarModelParams| -> Result<f64, SimError> {
        // Channel errors only: no leakage or DC in this measurement.
        p.errors.leakage_rcs_m2 = 0.0;
        p.errors.dc_offset_adc = 0.0;
        let mut m = RadarModel::new(sensor.clone(), p.noise_free())?;
        let mut c = RdaCube::zeros(&g);
        m.synthesize_cube(std::slice::from_ref(&target), &mut rng, &mut c)?;
        let (nr, nd, na) = c.dim();
        let v = c.as_slice();
        let (mut best, mut at) = (0f32, 0usize);
        for (i, &x) in v.iter().enumerate() {
            if x > best {
                best = x;
                at = i;
            }
        }
        let (r, d, a) = (at / (nd * na), (at / na) % nd, at % na);
        debug_assert!(r < nr);
        let guard = (3.0 * sensor.azimuth_fft_size as f64 / m.ula_channels().len() as f64).ceil() as usize;
        let mut far: Vec<f64> = (0..na)
            .filter(|&k| k.abs_diff(a) >= guard)
            .map(|k| (v[(r * nd + d) * na + k] as f64 / best as f64).powi(2))
            .collect();
        far.sort_by(|a, b| a.total_cmp(b));
        Ok(10.0 * quantile(&far, 0.5).max(1e-30).log10())
    };
    let azimuth_floor_db = floor(params.clone())?;
    let azimuth_floor_ideal_db = floor(params.clone().ideal())?;
    // Leakage and DC alone.
    let mut quiet = RadarModel::new(sensor.clone(), params.clone().noise_free())?;
    quiet.synthesize_cube(&[], &mut rng, &mut cube)?;
    let (_, nd, na) = cube.dim();
    let (mut best, mut at) = (0f32, 0usize);
    for (i, &x) in cube.as_slice().iter().enumerate() {
        if x > best {
            best = x;
            at = i;
        }
    }
    Ok(SensorChecks {
        noise_lag1_power_correlation,
        noise_doppler_max_p99,
        azimuth_floor_db,
        azimuth_floor_ideal_db,
        leakage_peak_db_above_noise: 20.0 * (best as f64 / noise_floor).max(1e-30).log10(),
        leakage_peak_bin: [at / (nd * na), (at / na) % nd, at % na],
        zero_doppler_bin: sensor.doppler_fft_size / 2,
    })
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
    let sensor = sensor_checks(src.sensor(), &config.radar)?;
    let p99 = sensor.noise_doppler_max_p99 as f32;
    let (mut visible, mut hits) = (0usize, 0usize);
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
            let dm = doppler_max(&cube);
            let (nr, na) = (geometry.range_bins(), geometry.azimuth_bins());
            for (a, &rb) in fr.iter().enumerate() {
                if !geometry.column_is_valid(a) {
                    continue;
                }
                if rb < nr {
                    hits += 1;
                    if (rb.saturating_sub(2)..(rb + 3).min(nr)).any(|r| dm[r * na + a] > p99) {
                        visible += 1;
                    }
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
        visible_first_return_share: if hits > 0 { visible as f64 / hits as f64 } else { f64::NAN },
        sensor,
    })
}

/// Lag-1 Pearson correlation of the power |x|² between neighbouring cells along one axis of a
/// cube (0 = range, 1 = Doppler, 2 = azimuth; Doppler pairs wrap around as the axis is
/// cyclic). On a noise-only cube this is |ρ|² of the complex noise correlation that the
/// chain's windows and zero-padding create between neighbouring bins.
pub fn lag1_power_correlation(cube: &RdaCube, axis: usize) -> f64 {
    let (nr, nd, na) = cube.dim();
    let v = cube.as_slice();
    let p = |r: usize, d: usize, a: usize| {
        let x = v[(r * nd + d) * na + a] as f64;
        x * x
    };
    let (mut n, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0f64, 0f64, 0f64, 0f64, 0f64, 0f64);
    let mut add = |x: f64, y: f64| {
        n += 1.0;
        sx += x;
        sy += y;
        sxx += x * x;
        syy += y * y;
        sxy += x * y;
    };
    for r in 0..nr {
        for d in 0..nd {
            for a in 0..na {
                let (x, y) = match axis {
                    0 if r + 1 < nr => (p(r, d, a), p(r + 1, d, a)),
                    1 => (p(r, d, a), p(r, (d + 1) % nd, a)),
                    2 if a + 1 < na => (p(r, d, a), p(r, d, a + 1)),
                    _ => continue,
                };
                add(x, y);
            }
        }
    }
    if n < 2.0 {
        return f64::NAN;
    }
    let cov = sxy / n - (sx / n) * (sy / n);
    let vx = sxx / n - (sx / n).powi(2);
    let vy = syy / n - (sy / n).powi(2);
    cov / (vx * vy).sqrt()
}
