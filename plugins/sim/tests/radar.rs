//! Radar synthesis: bins, amplitudes, Doppler under ego motion, noise statistics,
//! determinism and errors.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use radar_ogm::adc::AdcFrame;
use radar_ogm::cube::RdaCube;
use radar_ogm::geometry::{PolarGeometry, SensorConfig};
use radar_ogm_sim::radar::{RadarError, RadarModel, RadarModelParams};
use radar_ogm_sim::scatterer::{Scatterer, ScattererKind};

/// A scatterer at (range, azimuth°, elevation°) with velocity `velocity` relative to the radar.
fn at(range: f64, az_deg: f64, el_deg: f64, velocity: Vector3<f64>, rcs: f64) -> Scatterer {
    let (az, el) = (az_deg.to_radians(), el_deg.to_radians());
    let dir = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
    Scatterer { position: dir * range, velocity, rcs_m2: rcs, phase_rad: 0.4, kind: ScattererKind::Static }
}

fn cube_of(model: &mut RadarModel, scatterers: &[Scatterer], seed: u64) -> RdaCube {
    let mut cube = RdaCube::zeros(model.geometry());
    model.synthesize_cube(scatterers, &mut ChaCha8Rng::seed_from_u64(seed), &mut cube).unwrap();
    cube
}

/// Argmax (value, range, Doppler, azimuth) over the whole cube.
fn argmax(cube: &RdaCube) -> (f32, usize, usize, usize) {
    let v = cube.view();
    let mut best = (f32::MIN, 0, 0, 0);
    for ((r, d, a), &x) in v.indexed_iter() {
        if x > best.0 {
            best = (x, r, d, a);
        }
    }
    best
}

/// Argmax over Doppler at one (range, azimuth) cell.
fn doppler_argmax(cube: &RdaCube, r: usize, a: usize) -> usize {
    let v = cube.view();
    (0..v.dim().1).max_by(|&x, &y| v[[r, x, a]].total_cmp(&v[[r, y, a]])).unwrap()
}

fn expected_column(g: &PolarGeometry, s: &Scatterer) -> usize {
    g.fractional_azimuth_bin_of_sin(s.position.y / s.range_m()).round() as usize
}

#[test]
fn lone_corner_reflector_lands_in_its_bins() {
    for sensor in [SensorConfig::compact(), SensorConfig::radelft()] {
        // Noise-free, off-grid: the peak is the nearest bin in range and in sin θ.
        let mut model = RadarModel::new(sensor.clone(), RadarModelParams::default().ideal().noise_free()).unwrap();
        let g = model.geometry().clone();
        for (range, az) in [(8.3, 15.0), (31.7, -24.0), (45.2, 50.0), (3.1, -66.0)] {
            let s = at(range, az, 0.0, Vector3::zeros(), 10.0);
            let (_, r, d, a) = argmax(&cube_of(&mut model, &[s], 7));
            assert_eq!(r, g.nearest_range_bin(range).unwrap(), "{} range bin of {range} m", g.name());
            assert_eq!(d, g.doppler_bins() / 2, "{} Doppler bin of a static target", g.name());
            assert_eq!(a, expected_column(&g, &s), "{} azimuth column of {az}°", g.name());
            assert_eq!(Some(a), g.nearest_azimuth_bin(az.to_radians()), "{}: {az}°", g.name());
        }
        // With thermal noise, at bin centres. Compact's azimuth has 6.8 padded bins per
        // resolution cell, so neighbouring columns of the flat main-lobe top differ by ≈ 1 %:
        // even at its ≈ 40–60 dB SNR here the noise may move the argmax by one column there.
        let mut model = RadarModel::new(sensor, RadarModelParams::default()).unwrap();
        let az_tolerance = if g.name() == "compact" { 1 } else { 0 };
        for (row, col) in [
            (20usize, 10usize),
            (g.range_bins() / 2, g.azimuth_bins() / 2 + 3),
            (g.range_bins() - 5, g.azimuth_bins() - 8),
        ] {
            // A 30 dBsm calibration trihedral (σ = 4πa⁴/(3λ²), edge a ≈ 0.18 m at 77 GHz).
            let s = at(g.range_of(row), g.azimuth_centres()[col].to_degrees(), 0.0, Vector3::zeros(), 1000.0);
            let (peak, r, d, a) = argmax(&cube_of(&mut model, &[s], 7));
            assert_eq!((r, d), (row, g.doppler_bins() / 2), "{} with noise", g.name());
            assert!(a.abs_diff(col) <= az_tolerance, "{} with noise: column {a} for {col}", g.name());
            assert!(
                peak as f64 > 5.0 * model.noise_floor(),
                "{}: peak {peak} vs floor {}",
                g.name(),
                model.noise_floor()
            );
        }
    }
}

#[test]
fn peak_amplitude_follows_inverse_square_range_and_the_calibration() {
    let mut model = RadarModel::new(SensorConfig::radelft(), RadarModelParams::default().ideal().noise_free()).unwrap();
    let g = model.geometry().clone();
    // On-grid range, Doppler and azimuth: the peak is exactly a·√σ·(10/R)²·chain gain.
    let mut peaks = vec![];
    for row in [40usize, 90, 190, 390] {
        let range = g.range_of(row);
        let cube = cube_of(&mut model, &[at(range, 0.0, 0.0, Vector3::zeros(), 1.0)], 1);
        let (peak, r, _, _) = argmax(&cube);
        assert_eq!(r, row);
        let expected = model.on_grid_peak(1.0, range);
        assert!((peak as f64 / expected - 1.0).abs() < 1e-4, "{peak} vs {expected}");
        peaks.push((range, peak as f64));
    }
    for w in peaks.windows(2) {
        let ratio = w[0].1 / w[1].1;
        let expected = (w[1].0 / w[0].0).powi(2);
        assert!((ratio / expected - 1.0).abs() < 1e-4, "amplitude ratio {ratio} vs (R2/R1)² {expected}");
    }
    // The RaDelft calibration: a 20 dBsm reflector at 5 m near the devkit's data max 8998.6,
    // 1 m² at 10 m 56 dB above the mean noise power.
    let strong = model.on_grid_peak(100.0, 5.0);
    assert!((strong / 8998.5576 - 1.0).abs() < 0.05, "20 dBsm at 5 m peaks at {strong}");
    let noisy = RadarModel::new(SensorConfig::radelft(), RadarModelParams::default()).unwrap();
    let snr_db = 10.0 * (noisy.on_grid_peak(1.0, 10.0).powi(2) / (2.0 * noisy.cube_noise_std().powi(2))).log10();
    assert!((snr_db - 56.0).abs() < 0.5, "SNR of 1 m² at 10 m: {snr_db} dB");
    // Off boresight the element pattern lowers the peak: one-way power cos θ (q = 1 for the
    // 60° half width), two-way amplitude factor cos θ = ½ → −6.02 dB at 60°.
    let cube = cube_of(&mut model, &[at(g.range_of(90), 60.0, 0.0, Vector3::zeros(), 1.0)], 1);
    let (p60, _, _, _) = argmax(&cube);
    let p0 = model.on_grid_peak(1.0, g.range_of(90));
    // Off-grid in azimuth too, so allow the Hann scalloping loss (≤ 1.42 dB).
    let ratio_db = 20.0 * (p60 as f64 / p0).log10();
    assert!(ratio_db < -6.02 + 0.01 && ratio_db > -6.02 - 1.5, "60° off boresight: {ratio_db} dB");
}

#[test]
fn static_world_under_ego_motion_folds_minus_v_cos_theta() {
    for (sensor, v_ego) in [(SensorConfig::compact(), 13.0), (SensorConfig::radelft(), 10.0)] {
        let mut model = RadarModel::new(sensor, RadarModelParams::default()).unwrap();
        let g = model.geometry().clone();
        // Static points seen from an ego moving forward: velocity relative to the radar is −v_ego·x̂.
        let rel = Vector3::new(-v_ego, 0.0, 0.0);
        let scatterers: Vec<Scatterer> =
            [(-60.0, 0.0), (-25.0, 0.0), (0.0, 0.0), (20.0, 5.0), (45.0, 0.0), (65.0, 0.0)]
                .iter()
                .enumerate()
                .map(|(i, &(az, el))| at(6.0 + 7.0 * i as f64, az, el, rel, 5.0))
                .collect();
        let cube = cube_of(&mut model, &scatterers, 11);
        let mut folded_count = 0;
        for s in &scatterers {
            let (az, el) = (s.azimuth_rad(), s.elevation_rad());
            let v_r = -v_ego * az.cos() * el.cos();
            let r = g.nearest_range_bin(s.range_m()).unwrap();
            let a = expected_column(&g, s);
            let d = doppler_argmax(&cube, r, a);
            // Folded into the unambiguous band: ((v + v_amb) mod 2v_amb) − v_amb.
            let v_amb = g.doppler_bin_mps() * (g.doppler_bins() / 2) as f64;
            let folded = (v_r + v_amb).rem_euclid(2.0 * v_amb) - v_amb;
            folded_count += usize::from(v_r.abs() > v_amb);
            // Within 0.1 bin of half-way between two Doppler bins (radelft at 45°: 38.54) the
            // two neighbours' Hann responses differ by < 0.1 dB and the noise decides the
            // argmax; there either neighbour is right.
            let exact = folded / g.doppler_bin_mps() + (g.doppler_bins() / 2) as f64;
            let near_half = (exact - exact.round()).abs() > 0.4;
            if near_half {
                let (lo, hi) = (exact.floor() as usize % g.doppler_bins(), exact.ceil() as usize % g.doppler_bins());
                assert!(d == lo || d == hi, "{}: az {:.0}°: bin {d}, exact {exact:.2}", g.name(), az.to_degrees());
            } else {
                assert_eq!(d, g.folded_doppler_bin(v_r), "{}: az {:.0}°", g.name(), az.to_degrees());
                assert!((g.doppler_velocities()[d] - folded).abs() <= 0.5 * g.doppler_bin_mps() + 1e-9);
            }
        }
        assert!(folded_count >= 3, "{}: only {folded_count} scatterers fold", g.name());
    }
}

#[test]
fn moving_actor_has_its_relative_doppler() {
    let mut model = RadarModel::new(SensorConfig::radelft(), RadarModelParams::default()).unwrap();
    let g = model.geometry().clone();
    let ego = Vector3::new(10.0, 0.0, 0.0);
    // A car ahead driving 8 m/s forward (closing at 2 m/s), and a cyclist crossing to the left
    // at 4 m/s at 30°: both velocities relative to the radar = v_actor − v_ego.
    let lead = at(18.0, 0.0, 0.0, Vector3::new(8.0, 0.0, 0.0) - ego, 10.0);
    let cyclist = at(12.0, 30.0, 0.0, Vector3::new(0.0, 4.0, 0.0) - ego, 1.0);
    let cube = cube_of(&mut model, &[lead, cyclist], 5);
    let lead_bin = doppler_argmax(&cube, g.nearest_range_bin(18.0).unwrap(), expected_column(&g, &lead));
    assert_eq!(lead_bin, g.folded_doppler_bin(-2.0));
    assert_eq!(lead_bin, 64 - 43);
    let v_cyc = -10.0 * 30f64.to_radians().cos() + 4.0 * 30f64.to_radians().sin();
    assert!((cyclist.radial_velocity_mps() - v_cyc).abs() < 1e-12);
    let cyc_bin = doppler_argmax(&cube, g.nearest_range_bin(12.0).unwrap(), expected_column(&g, &cyclist));
    assert_eq!(cyc_bin, g.folded_doppler_bin(v_cyc));
}

#[test]
fn cube_noise_is_rayleigh_with_the_stated_floor() {
    for sensor in [SensorConfig::compact(), SensorConfig::radelft()] {
        let mut model = RadarModel::new(sensor, RadarModelParams::default()).unwrap();
        let cube = cube_of(&mut model, &[], 99);
        let x: Vec<f64> = cube.as_slice().iter().map(|&v| v as f64).collect();
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        let std = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
        let sigma = model.cube_noise_std();
        // Rayleigh: mean σ√(π/2), std 0.655σ, median 1.177σ, P(|z| < σ) = 1 − e^{−1/2}.
        assert!((mean / model.noise_floor() - 1.0).abs() < 0.01, "mean {mean} vs {}", model.noise_floor());
        assert!((mean / (sigma * (std::f64::consts::PI / 2.0).sqrt()) - 1.0).abs() < 0.01);
        assert!((std / (0.6551 * sigma) - 1.0).abs() < 0.02, "std {std} vs {}", 0.6551 * sigma);
        let below = x.iter().filter(|&&v| v < sigma).count() as f64 / n;
        assert!((below - (1.0 - (-0.5f64).exp())).abs() < 0.01, "P(<σ) = {below}");
        let below_median = x.iter().filter(|&&v| v < 1.1774 * sigma).count() as f64 / n;
        assert!((below_median - 0.5).abs() < 0.01);
    }
}

#[test]
fn adc_noise_has_the_stated_std() {
    let sensor = SensorConfig::compact();
    let model = RadarModel::new(sensor.clone(), RadarModelParams::default().ideal()).unwrap();
    let mut adc = AdcFrame::zeros(&sensor);
    model.synthesize_adc(&[], &mut ChaCha8Rng::seed_from_u64(4), &mut adc).unwrap();
    let n = adc.data.len() as f64;
    let var_re = adc.data.iter().map(|z| (z.re as f64).powi(2)).sum::<f64>() / n;
    let var_im = adc.data.iter().map(|z| (z.im as f64).powi(2)).sum::<f64>() / n;
    let mean_re = adc.data.iter().map(|z| z.re as f64).sum::<f64>() / n;
    let s2 = model.params().noise_std_adc.powi(2);
    assert!((var_re / s2 - 1.0).abs() < 0.02 && (var_im / s2 - 1.0).abs() < 0.02, "{var_re} {var_im} vs {s2}");
    assert!(mean_re.abs() < 0.02 * model.params().noise_std_adc);
}

#[test]
fn same_seed_same_bytes_whatever_the_thread_count() {
    for sensor in [SensorConfig::compact(), SensorConfig::radelft()] {
        let mut model = RadarModel::new(sensor.clone(), RadarModelParams::default().ideal()).unwrap();
        let scatterers: Vec<Scatterer> = (0..50)
            .map(|i| {
                at(3.0 + i as f64 * 0.9, -60.0 + i as f64 * 2.5, (i % 7) as f64, Vector3::new(-5.0, 0.3, 0.0), 0.5)
            })
            .collect();
        let a = cube_of(&mut model, &scatterers, 42);
        let b = cube_of(&mut model, &scatterers, 42);
        assert_eq!(a.as_slice(), b.as_slice());
        let single = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let c = single.install(|| cube_of(&mut model, &scatterers, 42));
        assert_eq!(a.as_slice(), c.as_slice(), "{}: thread count changed the bytes", sensor.name);
        let d = cube_of(&mut model, &scatterers, 43);
        assert_ne!(a.as_slice(), d.as_slice());
        if sensor.name == "compact" {
            let mut x = AdcFrame::zeros(&sensor);
            let mut y = AdcFrame::zeros(&sensor);
            model.synthesize_adc(&scatterers, &mut ChaCha8Rng::seed_from_u64(9), &mut x).unwrap();
            single.install(|| model.synthesize_adc(&scatterers, &mut ChaCha8Rng::seed_from_u64(9), &mut y)).unwrap();
            assert_eq!(x, y);
        }
    }
}

#[test]
fn bad_params_and_inputs_are_typed_errors() {
    let field_of = |p: RadarModelParams| match RadarModel::new(SensorConfig::compact(), p) {
        Err(RadarError::InvalidParams { field, .. }) => field,
        other => panic!("expected InvalidParam, got {other:?}"),
    };
    let d = RadarModelParams::default;
    assert_eq!(field_of(RadarModelParams { reference_amplitude_adc: 0.0, ..d() }), "reference_amplitude_adc");
    assert_eq!(field_of(RadarModelParams { reference_amplitude_adc: f64::NAN, ..d() }), "reference_amplitude_adc");
    assert_eq!(field_of(RadarModelParams { reference_range_m: -1.0, ..d() }), "reference_range_m");
    assert_eq!(field_of(RadarModelParams { noise_std_adc: -0.1, ..d() }), "noise_std_adc");
    assert_eq!(field_of(RadarModelParams { noise_std_adc: f64::INFINITY, ..d() }), "noise_std_adc");
    assert_eq!(field_of(RadarModelParams { azimuth_half_width_deg: 0.0, ..d() }), "azimuth_half_width_deg");
    assert_eq!(field_of(RadarModelParams { elevation_half_width_deg: 95.0, ..d() }), "elevation_half_width_deg");
    assert_eq!(field_of(RadarModelParams { psf_max_half_width_bins: 0, ..d() }), "psf_max_half_width_bins");
    assert_eq!(field_of(RadarModelParams { psf_noise_cutoff: -1.0, ..d() }), "psf_noise_cutoff");
    // Unknown JSON fields are refused; missing ones take defaults.
    assert!(serde_json::from_str::<RadarModelParams>(r#"{"noise_std": 1.0}"#).is_err());
    let p: RadarModelParams = serde_json::from_str(r#"{"noise_std_adc": 1.5}"#).unwrap();
    assert_eq!(p, RadarModelParams { noise_std_adc: 1.5, ..d() });
    // A sensor whose chain cannot carry a Hann window.
    let mut tiny = SensorConfig::compact();
    tiny.chirp_loops = 2;
    tiny.doppler_fft_size = 2;
    assert!(matches!(RadarModel::new(tiny, d()), Err(RadarError::Core(_))));
    let mut bad = SensorConfig::compact();
    bad.range_crop.len = 1000;
    assert!(matches!(RadarModel::new(bad, d()), Err(RadarError::Core(_))));

    let mut model = RadarModel::new(SensorConfig::compact(), d()).unwrap();
    let good = at(10.0, 0.0, 0.0, Vector3::zeros(), 1.0);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut cube = RdaCube::zeros(model.geometry());
    for (bad, what) in [
        (Scatterer { rcs_m2: -1.0, ..good }, "rcs"),
        (Scatterer { rcs_m2: f64::NAN, ..good }, "rcs"),
        (Scatterer { position: Vector3::new(f64::NAN, 0.0, 0.0), ..good }, "position"),
        (Scatterer { velocity: Vector3::new(0.0, f64::INFINITY, 0.0), ..good }, "velocity"),
        (Scatterer { phase_rad: f64::NAN, ..good }, "phase"),
        (Scatterer { position: Vector3::zeros(), ..good }, "origin"),
    ] {
        let list = [good, good, bad];
        match model.synthesize_cube(&list, &mut rng, &mut cube) {
            Err(RadarError::InvalidScatterer { index, reason }) => {
                assert_eq!(index, 2);
                assert!(reason.contains(what), "{reason}");
            }
            other => panic!("expected InvalidScatterer, got {other:?}"),
        }
        let mut adc = AdcFrame::zeros(model.sensor());
        assert!(matches!(
            model.synthesize_adc(&list, &mut rng, &mut adc),
            Err(RadarError::InvalidScatterer { index: 2, .. })
        ));
    }
    // The model still works after an error, and wrong buffers are refused.
    model.synthesize_cube(&[good], &mut rng, &mut cube).unwrap();
    let mut wrong = RdaCube::zeros(&PolarGeometry::radelft());
    assert!(model.synthesize_cube(&[good], &mut rng, &mut wrong).is_err());
    let mut wrong_adc = AdcFrame::zeros(&SensorConfig::radelft());
    assert!(matches!(model.synthesize_adc(&[good], &mut rng, &mut wrong_adc), Err(RadarError::Shape { .. })));
}

#[test]
fn invisible_scatterers_contribute_nothing() {
    let mut model = RadarModel::new(SensorConfig::compact(), RadarModelParams::default().ideal().noise_free()).unwrap();
    // Behind the array, beyond the ADC's unambiguous range, zero RCS.
    let max_range = model.sensor().range_bin_m() * model.sensor().range_fft_size as f64;
    let list = [
        at(10.0, 120.0, 0.0, Vector3::zeros(), 100.0),
        at(max_range + 1.0, 0.0, 0.0, Vector3::zeros(), 100.0),
        at(10.0, 0.0, 0.0, Vector3::zeros(), 0.0),
    ];
    let cube = cube_of(&mut model, &list, 0);
    assert!(cube.as_slice().iter().all(|&v| v == 0.0));
    // Out of the elevation beam a scatterer is weaker: at the 20° one-way half width the
    // two-way amplitude factor is ½ (−6.02 dB).
    let flat = argmax(&cube_of(&mut model, &[at(10.0, 0.0, 0.0, Vector3::zeros(), 1.0)], 0)).0;
    let up = argmax(&cube_of(&mut model, &[at(10.0, 0.0, 20.0, Vector3::zeros(), 1.0)], 0)).0;
    assert!((20.0 * (up / flat).log10() + 6.02).abs() < 0.05, "{} dB at the half width", 20.0 * (up / flat).log10());
}

/// The crate docs (`radar/mod.rs`, "Truncation") state the measured left-out level: −82.9 dB on
/// every RaDelft axis and on compact's range axis; compact's Doppler and azimuth windows span the
/// whole FFT (−∞). Held within 6 dB (2× in amplitude) of the figure, and the −∞ exactly.
#[test]
fn psf_truncation_level_is_reported_and_low() {
    const MEASURED_DB: f64 = -82.9;
    const BOUND_DB: f64 = MEASURED_DB + 6.0;
    for sensor in [SensorConfig::compact(), SensorConfig::radelft()] {
        let model = RadarModel::new(sensor.clone(), RadarModelParams::default().ideal()).unwrap();
        let levels = model.psf_truncation_db();
        println!("{}: truncation (range, Doppler, azimuth) {levels:.2?} dB", sensor.name);
        for (axis, level) in ["range", "Doppler", "azimuth"].iter().zip(levels) {
            let whole_fft = sensor.name == "compact" && *axis != "range";
            if whole_fft {
                assert_eq!(level, f64::NEG_INFINITY, "{}: {axis} window should span the whole FFT", sensor.name);
            } else {
                assert!(level < BOUND_DB, "{}: {axis} truncation at {level:.2} dB ≥ {BOUND_DB} dB", sensor.name);
            }
        }
    }
}

#[test]
fn model_can_live_in_a_frame_source() {
    // The world's FrameSource holds a RadarModel and may be sent across threads.
    fn send_sync<T: Send + Sync>() {}
    send_sync::<RadarModel>();
    send_sync::<RadarModelParams>();
    // The model is reusable across frames and across scatterer counts without reallocation
    // errors: a large frame after a small one and back.
    let mut model = RadarModel::new(SensorConfig::compact(), RadarModelParams::default()).unwrap();
    let many: Vec<Scatterer> = (0..300)
        .map(|i| at(2.0 + 0.15 * i as f64, -65.0 + 0.43 * i as f64, 0.0, Vector3::new(-3.0, 0.0, 0.0), 1.0))
        .collect();
    let a = cube_of(&mut model, &many[..3], 1);
    let _ = cube_of(&mut model, &many, 1);
    let b = cube_of(&mut model, &many[..3], 1);
    assert_eq!(a.as_slice(), b.as_slice());
}
