//! The simulator's cube-level synthesis against its ADC-level synthesis run through the real
//! frontend (`radar-ogm-frontend`'s `CascadeFrontend`, TDMA correction on), on the same
//! scatterer sets, for both shipped sensors.
//!
//! What is compared (noise-free unless stated): for every scatterer, the argmax of the cube in
//! a window around it (must be the same cell in both), the magnitude there, and every cell
//! within 20 dB of the strongest peak, each case held at ≈ 2.5× the figure the crate docs
//! state for it (`Limits`), and the number of peaks one column off exactly as stated. The cube level models the frontend's TDMA correction as ideal; the
//! frontend corrects with the Doppler-bin centre and, by default, with the devkit's 1-based
//! index offset (a residual 2π/(N_tx·N_d) rad per slot even at zero Doppler), which is what
//! the tolerances absorb. Noise: ADC noise through the frontend has the cube model's floor.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use radar_ogm::adc::AdcFrame;
use radar_ogm::cube::RdaCube;
use radar_ogm::frontend::RadarFrontend;
use radar_ogm::geometry::{PolarGeometry, SensorConfig};
use radar_ogm_frontend::{CascadeFrontend, FrontendParams};
use radar_ogm_sim::radar::{RadarModel, RadarModelParams};
use radar_ogm_sim::scatterer::{Scatterer, ScattererKind};

/// What a case must hold: the worst peak-magnitude difference and the worst difference on cells
/// within 20 dB of the strongest peak (dB), and how many peaks may sit one column over. Each
/// case's figures are stated in `radar_ogm_sim::radar` ("TDMA"); the bounds are ≈ 2.5× them.
struct Limits {
    peak_db: f64,
    lobe_db: f64,
    shifted: usize,
}

impl Outcome {
    fn check(&self, case: &str, limits: &Limits) {
        println!(
            "{case}: worst peak {:.4} dB (bound {}), worst cell within 20 dB {:.3} dB (bound {}), {} peaks one column off (claimed {})",
            self.worst_peak_db, limits.peak_db, self.worst_lobe_db, limits.lobe_db, self.shifted, limits.shifted
        );
        assert!(self.worst_peak_db < limits.peak_db, "{case}: worst peak {:.4} dB", self.worst_peak_db);
        assert!(self.worst_lobe_db < limits.lobe_db, "{case}: worst main-lobe cell {:.3} dB", self.worst_lobe_db);
        assert_eq!(self.shifted, limits.shifted, "{case}: peaks one column off");
    }
}

fn at(range: f64, az_deg: f64, el_deg: f64, v_radial: f64, rcs: f64, phase: f64) -> Scatterer {
    let (az, el) = (az_deg.to_radians(), el_deg.to_radians());
    let dir = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
    Scatterer {
        position: dir * range,
        velocity: dir * v_radial,
        rcs_m2: rcs,
        phase_rad: phase,
        kind: ScattererKind::Static,
    }
}

/// Scenes per sensor: on-grid, off-grid, elevated, folded movers and static clutter seen from
/// a moving ego, separated enough that each range–Doppler cell has one dominant scatterer
/// (the TDMA hypothesis test picks one fold per cell).
fn scenes(g: &PolarGeometry) -> Vec<(&'static str, Vec<Scatterer>)> {
    let v_amb = g.doppler_bin_mps() * (g.doppler_bins() / 2) as f64;
    let on_grid = at(
        g.range_of(g.range_bins() / 4),
        g.azimuth_centres()[g.azimuth_bins() / 3].to_degrees(),
        0.0,
        g.doppler_velocities()[g.doppler_bins() / 2 + 3],
        1.0,
        0.2,
    );
    let off_grid = vec![
        at(7.37, 21.3, 0.0, 0.37 * v_amb, 3.0, 1.0),
        at(18.91, -33.7, 4.0, -0.61 * v_amb, 10.0, -0.4),
        at(33.3, 52.1, -6.0, 0.11 * v_amb, 20.0, 2.2),
    ];
    // Ego at 10 m/s past static points (v_r = −10·cos θ·cos φ, folded) and a fast oncoming car.
    let ego: Vec<Scatterer> = [(-55.0, 5.2), (-12.0, 11.4), (8.0, 16.9), (38.0, 24.3), (63.0, 30.8)]
        .iter()
        .map(|&(az, r): &(f64, f64)| at(r, az, 0.0, -10.0 * az.to_radians().cos(), 5.0, r))
        .chain(std::iter::once(at(41.7, -4.0, 0.0, -19.3, 10.0, 0.0)))
        .collect();
    vec![("on-grid", vec![on_grid]), ("off-grid", off_grid), ("ego-motion", ego)]
}

struct Outcome {
    worst_peak_db: f64,
    worst_lobe_db: f64,
    /// Scatterers whose frontend peak column differs from the model's (by ≤ the tolerance).
    shifted: usize,
}

fn compare(sensor: SensorConfig, frontend_params: FrontendParams, az_tolerance: usize) -> Outcome {
    compare_with(sensor, RadarModelParams::default().ideal(), frontend_params, az_tolerance)
}

fn compare_with(
    sensor: SensorConfig,
    model_params: RadarModelParams,
    frontend_params: FrontendParams,
    az_tolerance: usize,
) -> Outcome {
    let mut model = RadarModel::new(sensor.clone(), model_params.noise_free()).unwrap();
    let mut frontend = CascadeFrontend::new(sensor.clone(), frontend_params).unwrap();
    let g = model.geometry().clone();
    let (_, nd, na) = g.cube_shape();
    let mut worst_peak_db: f64 = 0.0;
    let mut worst_lobe_db: f64 = 0.0;
    let mut shifted = 0;
    for (name, scene) in scenes(&g) {
        let mut cube = RdaCube::zeros(&g);
        model.synthesize_cube(&scene, &mut ChaCha8Rng::seed_from_u64(1), &mut cube).unwrap();
        let mut adc = AdcFrame::zeros(&sensor);
        model.synthesize_adc(&scene, &mut ChaCha8Rng::seed_from_u64(1), &mut adc).unwrap();
        let mut chain = RdaCube::zeros(frontend.geometry());
        frontend.process(&adc, &mut chain).unwrap();
        let (c, f) = (cube.view(), chain.view());
        for s in &scene {
            // Window: ±3 range rows, the scatterer's folded Doppler ±3, ±6 columns.
            let r0 = g.nearest_range_bin(s.range_m()).unwrap();
            let d0 = g.folded_doppler_bin(s.radial_velocity_mps());
            let a0 = g.fractional_azimuth_bin_of_sin(s.position.y / s.range_m()).round() as usize;
            let mut best_c = (0.0f32, 0, 0, 0);
            let mut best_f = (0.0f32, 0, 0, 0);
            for r in r0.saturating_sub(3)..(r0 + 4).min(g.range_bins()) {
                for dd in 0..7 {
                    let d = (d0 + nd + dd - 3) % nd;
                    for a in a0.saturating_sub(6)..(a0 + 7).min(na) {
                        if c[[r, d, a]] > best_c.0 {
                            best_c = (c[[r, d, a]], r, d, a);
                        }
                        if f[[r, d, a]] > best_f.0 {
                            best_f = (f[[r, d, a]], r, d, a);
                        }
                    }
                }
            }
            assert_eq!(
                (best_c.1, best_c.2),
                (best_f.1, best_f.2),
                "{} {name}: peak cell of the scatterer at {:.2} m, {:.1}°",
                g.name(),
                s.range_m(),
                s.azimuth_rad().to_degrees()
            );
            assert!(
                best_c.3.abs_diff(best_f.3) <= az_tolerance,
                "{} {name}: peak column {} vs frontend {} for the scatterer at {:.2} m, {:.1}°",
                g.name(),
                best_c.3,
                best_f.3,
                s.range_m(),
                s.azimuth_rad().to_degrees()
            );
            if best_c.3 != best_f.3 {
                shifted += 1;
            }
            assert_eq!((best_c.1, best_c.2, best_c.3), (r0, d0, a0), "{} {name}: expected bins", g.name());
            // Magnitudes compared at the model's peak cell.
            let diff = 20.0 * (best_c.0 as f64 / f[[best_c.1, best_c.2, best_c.3]] as f64).log10();
            worst_peak_db = worst_peak_db.max(diff.abs());
        }
        let strongest = f.iter().cloned().fold(0.0f32, f32::max);
        for (x, y) in c.iter().zip(f.iter()) {
            if *y > 0.1 * strongest {
                let diff = 20.0 * (*x as f64 / *y as f64).log10();
                worst_lobe_db = worst_lobe_db.max(diff.abs());
            }
        }
    }
    Outcome { worst_peak_db, worst_lobe_db, shifted }
}

#[test]
fn cube_level_matches_adc_through_frontend_compact() {
    // With the exact (0-based) TDMA step the peaks agree exactly. The devkit's 1-based step adds
    // 2π/(N_tx·N_d) = 2π/96 rad per TX slot on compact: a slot-wise phase ramp across the
    // 10-element ULA that biases the frontend's azimuth by ≈ 0.2 padded columns (0.03 native
    // bins), enough to move an off-grid peak to the neighbouring column. The cube level
    // models the exact correction, so there one column is tolerated.
    // Stated: 0-based within 0.004 dB (0.73 dB on main-lobe cells); devkit 2 of 10 off-grid
    // peaks one column over, magnitudes within 0.03 dB (main-lobe cells measured 1.42 dB: the
    // earlier 1.5 dB bound is kept, tighter than 2.5×).
    let exact = FrontendParams { tdma_devkit_index_offset: false, ..FrontendParams::default() };
    compare(SensorConfig::compact(), exact, 0)
        .check("compact, 0-based TDMA index", &Limits { peak_db: 0.01, lobe_db: 1.5, shifted: 0 });
    compare(SensorConfig::compact(), FrontendParams::default(), 1)
        .check("compact, devkit TDMA index", &Limits { peak_db: 0.075, lobe_db: 1.5, shifted: 2 });
}

/// The default sensor errors (per-channel gains, leakage, DC) enter both levels identically on
/// compact (array-domain azimuth): the same tolerances hold with them.
#[test]
fn cube_level_matches_adc_through_frontend_compact_with_sensor_errors() {
    let params = FrontendParams { tdma_devkit_index_offset: false, ..FrontendParams::default() };
    compare_with(SensorConfig::compact(), RadarModelParams::default(), params, 0).check(
        "compact with channel errors, leakage and DC, 0-based TDMA index",
        &Limits { peak_db: 0.01, lobe_db: 1.5, shifted: 0 },
    );
}

/// Stated: RaDelft peaks in the same cell and within 0.002 dB, cells within 20 dB of the
/// strongest peak within 0.4 dB (devkit index, measured 0.0022 / 0.394 dB); the exact 0-based
/// index measured 0.0005 / 0.189 dB.
fn radelft_case(label: &str, params: FrontendParams, limits: &Limits) {
    compare(SensorConfig::radelft(), params, 0).check(&format!("radelft, {label}"), limits);
}

#[test]
fn cube_level_matches_adc_through_frontend_radelft_devkit_tdma() {
    radelft_case("devkit TDMA index", FrontendParams::default(), &Limits { peak_db: 0.005, lobe_db: 1.0, shifted: 0 });
}

#[test]
fn cube_level_matches_adc_through_frontend_radelft_exact_tdma() {
    let params = FrontendParams { tdma_devkit_index_offset: false, ..FrontendParams::default() };
    radelft_case("0-based TDMA index", params, &Limits { peak_db: 0.0015, lobe_db: 0.5, shifted: 0 });
}

/// RaDelft with the default channel errors: at cube level its azimuth is the closed-form kernel
/// plus the element-domain error term (`radar/model.rs`, `AzimuthError`), at ADC level the
/// errors are on every channel's samples. Near the peaks the same tolerances as without errors
/// hold but for the peak level (measured 0.0016 dB, bound 0.005 dB as for the devkit index;
/// the error-free exact case measures 0.0005 dB); far from it (≥ 3 native bins), the azimuth floor of one strong scatterer agrees
/// within 1 dB (median over the far columns of its cell's row), cell by cell within 3 dB
/// (90th percentile of the per-column difference).
#[test]
fn cube_level_matches_adc_through_frontend_radelft_with_sensor_errors() {
    let params = FrontendParams { tdma_devkit_index_offset: false, ..FrontendParams::default() };
    let mut errors_only = RadarModelParams::default();
    errors_only.errors.leakage_rcs_m2 = 0.0;
    errors_only.errors.dc_offset_adc = 0.0;
    compare_with(SensorConfig::radelft(), errors_only.clone(), params.clone(), 0)
        .check("radelft with channel errors, 0-based TDMA index", &Limits { peak_db: 0.005, lobe_db: 0.5, shifted: 0 });
    let sensor = SensorConfig::radelft();
    let mut model = RadarModel::new(sensor.clone(), errors_only.noise_free()).unwrap();
    let mut frontend = CascadeFrontend::new(sensor.clone(), params).unwrap();
    let g = model.geometry().clone();
    let target = vec![at(15.0, 10.0, 0.0, 0.0, 10.0, 0.3)];
    let mut cube = RdaCube::zeros(&g);
    model.synthesize_cube(&target, &mut ChaCha8Rng::seed_from_u64(1), &mut cube).unwrap();
    let mut adc = AdcFrame::zeros(&sensor);
    model.synthesize_adc(&target, &mut ChaCha8Rng::seed_from_u64(1), &mut adc).unwrap();
    let mut chain = RdaCube::zeros(frontend.geometry());
    frontend.process(&adc, &mut chain).unwrap();
    let (_, nd, na) = g.cube_shape();
    let peak_of = |v: &[f32]| v.iter().enumerate().fold((0usize, 0f32), |b, (i, &x)| if x > b.1 { (i, x) } else { b });
    let (at_c, pc) = peak_of(cube.as_slice());
    let (at_f, pf) = peak_of(chain.as_slice());
    assert_eq!(at_c, at_f, "peak cell");
    let (r, d, a) = (at_c / (nd * na), (at_c / na) % nd, at_c % na);
    let guard = (3.0 * sensor.azimuth_fft_size as f64 / model.ula_channels().len() as f64).ceil() as usize;
    let row = |v: &[f32], p: f32| -> Vec<f64> {
        (0..na)
            .filter(|&k| k.abs_diff(a) >= guard)
            .map(|k| 20.0 * (v[(r * nd + d) * na + k] / p).max(1e-15).log10() as f64)
            .collect()
    };
    let (fc, ff) = (row(cube.as_slice(), pc), row(chain.as_slice(), pf));
    let median = |x: &[f64]| {
        let mut y = x.to_vec();
        y.sort_by(f64::total_cmp);
        y[y.len() / 2]
    };
    let mut diff: Vec<f64> = fc.iter().zip(&ff).map(|(a, b)| (a - b).abs()).collect();
    diff.sort_by(f64::total_cmp);
    let p90 = diff[diff.len() * 9 / 10];
    println!(
        "radelft far azimuth floor: cube {:.1} dB, frontend {:.1} dB; per-column |difference| p90 {p90:.2} dB",
        median(&fc),
        median(&ff)
    );
    assert!((-40.0..=-30.0).contains(&median(&ff)), "frontend floor {:.1} dB", median(&ff));
    assert!((median(&fc) - median(&ff)).abs() < 1.0, "floors {:.1} vs {:.1} dB", median(&fc), median(&ff));
    assert!(p90 < 3.0, "per-column difference p90 {p90:.2} dB");
}

#[test]
fn adc_noise_through_frontend_has_the_cube_noise_floor() {
    for sensor in [SensorConfig::compact(), SensorConfig::radelft()] {
        let model = RadarModel::new(sensor.clone(), RadarModelParams::default()).unwrap();
        let mut frontend = CascadeFrontend::new(sensor.clone(), FrontendParams::default()).unwrap();
        let mut adc = AdcFrame::zeros(&sensor);
        model.synthesize_adc(&[], &mut ChaCha8Rng::seed_from_u64(5), &mut adc).unwrap();
        let mut chain = RdaCube::zeros(frontend.geometry());
        frontend.process(&adc, &mut chain).unwrap();
        let x = chain.as_slice();
        let mean = x.iter().map(|&v| v as f64).sum::<f64>() / x.len() as f64;
        // Stated (radar/mod.rs, "ADC level"): within 0.2 % on both sensors; held at 0.5 %.
        let off = (mean / model.noise_floor() - 1.0).abs();
        println!(
            "{}: frontend noise mean {mean:.5}, model floor {:.5}: {:.3} % off (bound 0.5 %)",
            sensor.name,
            model.noise_floor(),
            100.0 * off
        );
        assert!(off < 0.005, "{}: {mean} vs {} ({:.3} %)", sensor.name, model.noise_floor(), 100.0 * off);
    }
}

/// Lag-1 power correlation of noise between neighbouring (range, Doppler, azimuth) bins: ADC
/// noise through the frontend against the cube-level noise model, both sensors.
#[test]
fn noise_correlation_matches_the_frontend() {
    use radar_ogm_sim::realism::lag1_power_correlation;
    for sensor in [SensorConfig::compact(), SensorConfig::radelft()] {
        // Noise only: no leakage or DC cells to dominate the power correlation.
        let mut model = RadarModel::new(sensor.clone(), RadarModelParams::default().ideal()).unwrap();
        let mut frontend = CascadeFrontend::new(sensor.clone(), FrontendParams::default()).unwrap();
        let mut adc = AdcFrame::zeros(&sensor);
        model.synthesize_adc(&[], &mut ChaCha8Rng::seed_from_u64(5), &mut adc).unwrap();
        let mut chain = RdaCube::zeros(frontend.geometry());
        frontend.process(&adc, &mut chain).unwrap();
        let mut cube = RdaCube::zeros(model.geometry());
        model.synthesize_cube(&[], &mut ChaCha8Rng::seed_from_u64(6), &mut cube).unwrap();
        let f = [0, 1, 2].map(|ax| lag1_power_correlation(&chain, ax));
        let c = [0, 1, 2].map(|ax| lag1_power_correlation(&cube, ax));
        println!("{}: frontend {f:.3?}, cube model {c:.3?}", sensor.name);
        // The cube model's TDMA-pick model is fitted per sensor (radar/chain_noise.rs,
        // `tdma_pick_model`): every axis is asserted on both.
        for ax in 0..3 {
            assert!(
                (f[ax] - c[ax]).abs() < 0.05,
                "{} axis {ax}: frontend {:.3} vs cube {:.3}",
                sensor.name,
                f[ax],
                c[ax]
            );
        }
    }
}
