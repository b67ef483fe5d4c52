//! The cube-level PSF against a direct DFT chain run on the model's own ADC signal.
//!
//! The reference chain here is the obvious one (radelft.md §3–§4): symmetric Hann windows,
//! direct DFTs (range N_r-point /N_r, Doppler N_d-point /N_d with fftshift, azimuth over the
//! azimuth-only ULA, unscaled, fftshift, crops) and the TDMA correction with the right fold.
//! It is evaluated only on the range rows of interest to stay fast.

use nalgebra::Vector3;
use num_complex::Complex64;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

use radar_ogm::adc::AdcFrame;
use radar_ogm::cube::RdaCube;
use radar_ogm::geometry::SensorConfig;
use radar_ogm_sim::radar::{RadarModel, RadarModelParams};
use radar_ogm_sim::scatterer::{Scatterer, ScattererKind};

fn hann(m: usize) -> Vec<f64> {
    (0..m).map(|n| 0.5 * (1.0 - (TAU * n as f64 / (m as f64 - 1.0)).cos())).collect()
}

/// A scatterer at (range, azimuth, elevation) with radial velocity `v` (> 0 receding).
fn point(range: f64, az_deg: f64, el_deg: f64, v: f64, rcs: f64, phase: f64) -> Scatterer {
    let (az, el) = (az_deg.to_radians(), el_deg.to_radians());
    let dir = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
    Scatterer { position: dir * range, velocity: dir * v, rcs_m2: rcs, phase_rad: phase, kind: ScattererKind::Static }
}

/// How the reference chain's TDMA step corrects the per-slot phase.
#[derive(Clone, Copy)]
enum Tdma<'a> {
    /// As the devkit: bin-centre velocity of each Doppler bin with fold m from the closure
    /// (unwrapped index b − N_d/2 + m·N_d).
    BinCentre(&'a dyn Fn(usize, usize) -> i64),
    /// With one exact (fractional) unwrapped Doppler index for the whole frame: the ideal
    /// correction for a single scatterer.
    Exact(f64),
}

/// Reference chain on rows `rows` (output range rows). Returns [row][b][a].
fn reference_chain(sensor: &SensorConfig, adc: &AdcFrame, rows: &[usize], tdma: Tdma) -> Vec<Vec<Vec<Complex64>>> {
    let (ns, nl, _) = adc.dim();
    let (nr, nd, na) = (sensor.range_fft_size, sensor.doppler_fft_size, sensor.azimuth_fft_size);
    let ula = sensor.virtual_array.azimuth_only_channels().unwrap();
    let (wr, wd, wa) = (hann(ns), hann(nl), hann(ula.len()));
    let ntx = sensor.tx_slots() as f64;
    // Doppler and azimuth twiddles with the windows folded in.
    let dop_tw: Vec<Vec<Complex64>> = (0..nd)
        .map(|b| {
            let q = (b as i64 - (nd / 2) as i64).rem_euclid(nd as i64) as usize;
            (0..nl).map(|l| Complex64::from_polar(wd[l], -TAU * ((q * l) % nd) as f64 / nd as f64)).collect()
        })
        .collect();
    let az_tw: Vec<Vec<Complex64>> = (0..sensor.azimuth_crop.len)
        .map(|i| {
            let qa = (i as i64 + sensor.azimuth_crop.start as i64 - (na / 2) as i64).rem_euclid(na as i64) as usize;
            (0..ula.len()).map(|p| Complex64::from_polar(wa[p], -TAU * ((qa * p) % na) as f64 / na as f64)).collect()
        })
        .collect();
    let mut out = Vec::new();
    for &row in rows {
        let k = row + sensor.range_crop.start;
        // Range DFT of every loop and ULA channel at FFT bin k.
        let tw: Vec<Complex64> =
            (0..ns).map(|n| Complex64::from_polar(wr[n], -TAU * ((k * n) % nr) as f64 / nr as f64)).collect();
        let mut x = vec![vec![Complex64::default(); ula.len()]; nl];
        for (p, &c) in ula.iter().enumerate() {
            for (l, xl) in x.iter_mut().enumerate() {
                let mut acc = Complex64::default();
                for (n, t) in tw.iter().enumerate() {
                    let s = adc.data[[n, l, c]];
                    acc += t * Complex64::new(s.re as f64, s.im as f64);
                }
                xl[p] = acc / nr as f64;
            }
        }
        let mut cube_row = Vec::with_capacity(nd);
        for (b, dtw) in dop_tw.iter().enumerate() {
            let unwrapped = match tdma {
                Tdma::BinCentre(fold) => b as f64 - (nd / 2) as f64 + fold(row, b) as f64 * nd as f64,
                Tdma::Exact(mu) => mu,
            };
            let y: Vec<Complex64> = (0..ula.len())
                .map(|p| {
                    let mut acc = Complex64::default();
                    for (xl, t) in x.iter().zip(dtw) {
                        acc += xl[p] * t;
                    }
                    let slot = sensor.virtual_array.tx_slot_of(ula[p]) as f64;
                    acc / nd as f64 * Complex64::from_polar(1.0, -TAU * slot * unwrapped / (ntx * nd as f64))
                })
                .collect();
            let az: Vec<Complex64> = az_tw.iter().map(|tw| y.iter().zip(tw).map(|(v, t)| v * t).sum()).collect();
            cube_row.push(az);
        }
        out.push(cube_row);
    }
    out
}

fn db(x: f64) -> f64 {
    20.0 * x.log10()
}

/// Compare the model's complex cube with a reference on `rows`: returns (max complex error
/// relative to the largest reference magnitude, model values on the rows, reference).
fn compare(
    model: &RadarModel,
    scatterers: &[Scatterer],
    reference: Vec<Vec<Vec<Complex64>>>,
    rows: &[usize],
) -> (f64, Vec<Complex64>, Vec<Vec<Vec<Complex64>>>) {
    let (_, nd, na) = model.geometry().cube_shape();
    let fast = model.synthesize_complex_cube(scatterers).unwrap();
    let mut max_ref: f64 = 0.0;
    let mut max_err: f64 = 0.0;
    let mut model_rows = Vec::new();
    for (ri, &row) in rows.iter().enumerate() {
        for b in 0..nd {
            for a in 0..na {
                let m = fast[(row * nd + b) * na + a];
                let m = Complex64::new(m.re as f64, m.im as f64);
                max_ref = max_ref.max(reference[ri][b][a].norm());
                max_err = max_err.max((m - reference[ri][b][a]).norm());
                model_rows.push(m);
            }
        }
    }
    (max_err / max_ref, model_rows, reference)
}

/// Σ over scatterers of (its noise-free ADC frame through the chain with its exact TDMA
/// correction).
fn exact_reference(model: &RadarModel, scatterers: &[Scatterer], rows: &[usize]) -> Vec<Vec<Vec<Complex64>>> {
    let sensor = model.sensor();
    let g = model.geometry();
    let mut total: Option<Vec<Vec<Vec<Complex64>>>> = None;
    for s in scatterers {
        let mut adc = AdcFrame::zeros(sensor);
        model.synthesize_adc(std::slice::from_ref(s), &mut ChaCha8Rng::seed_from_u64(0), &mut adc).unwrap();
        let mu = s.radial_velocity_mps() / g.doppler_bin_mps();
        let one = reference_chain(sensor, &adc, rows, Tdma::Exact(mu));
        total = Some(match total {
            None => one,
            Some(mut t) => {
                for (tr, or) in t.iter_mut().zip(&one) {
                    for (tb, ob) in tr.iter_mut().zip(or) {
                        for (ta, oa) in tb.iter_mut().zip(ob) {
                            *ta += oa;
                        }
                    }
                }
                t
            }
        });
    }
    total.unwrap()
}

#[test]
fn compact_psf_matches_direct_dft_chain() {
    let sensor = SensorConfig::compact();
    let model = RadarModel::new(sensor.clone(), RadarModelParams::default().ideal().noise_free()).unwrap();
    let g = model.geometry().clone();
    // On-grid (range bin centre, Doppler bin centre, azimuth column centre) and off-grid
    // targets, all inside the unambiguous Doppler band (fold 0 everywhere), plus an
    // elevated one and one close pair that interferes coherently.
    let on_grid_az = g.azimuth_centres()[20].to_degrees();
    let scatterers = vec![
        point(g.range_of(30), on_grid_az, 0.0, g.doppler_velocities()[20], 1.0, 0.3),
        point(23.37, -17.3, 0.0, -3.21, 4.0, 1.1),
        point(40.11, 41.7, 8.0, 5.55, 10.0, -2.0),
        point(12.05, 3.0, 0.0, 0.0, 0.5, 0.0),
        point(12.45, 5.0, 0.0, 0.2, 0.5, 2.5),
    ];
    let rows: Vec<usize> = (0..g.range_bins()).collect();
    // (a) The PSF itself: each scatterer's ADC signal through the chain with the ideal TDMA
    // correction (its exact velocity), summed by linearity, equals the model's complex cube.
    let exact = exact_reference(&model, &scatterers, &rows);
    let (rel_err, _, _) = compare(&model, &scatterers, exact, &rows);
    println!("ideal-TDMA max complex error {rel_err:.2e} of the peak");
    assert!(rel_err < 1e-4, "ideal-TDMA complex error {rel_err:.2e} of the peak");
    // (b) The devkit's bin-centre TDMA correction on the summed ADC frame: off-peak cells of
    // the Doppler main lobe differ (residual 2π·s·δ/(N_tx·N_d) per slot s at δ bins from the
    // target: compact has N_tx·N_d = 96 only), the peaks must not.
    let mut adc = AdcFrame::zeros(&sensor);
    model.synthesize_adc(&scatterers, &mut ChaCha8Rng::seed_from_u64(1), &mut adc).unwrap();
    let reference = reference_chain(&sensor, &adc, &rows, Tdma::BinCentre(&|_, _| 0));
    let (rel_err, m, reference) = compare(&model, &scatterers, reference, &rows);
    println!("bin-centre TDMA max complex error {rel_err:.2e} of the peak");
    assert!(rel_err < 5e-2, "bin-centre TDMA complex error {rel_err:.2e} of the peak");
    // Peaks: for each scatterer, the reference argmax near it equals the model argmax, and
    // magnitudes agree within 0.05 dB there.
    let (_, nd, na) = g.cube_shape();
    for s in &scatterers[..3] {
        let r = g.nearest_range_bin(s.range_m()).unwrap();
        let best = |f: &dyn Fn(usize, usize, usize) -> f64| {
            let mut bestv = (0.0, 0, 0, 0);
            for row in r.saturating_sub(2)..(r + 3).min(g.range_bins()) {
                for b in 0..nd {
                    for a in 0..na {
                        let v = f(row, b, a);
                        if v > bestv.0 {
                            bestv = (v, row, b, a);
                        }
                    }
                }
            }
            bestv
        };
        let (mv, mr, mb, ma) = best(&|row, b, a| m[(row * nd + b) * na + a].norm());
        let (rv, rr, rb, ra) = best(&|row, b, a| reference[row][b][a].norm());
        assert_eq!((mr, mb, ma), (rr, rb, ra), "peak of scatterer at {:.2} m", s.range_m());
        // 0.2 dB: the bin-centre TDMA residual reaches 2π·2·0.5/96 = 0.065 rad on slot 2 at the
        // peak of an off-grid target (measured ≤ 0.1 dB here).
        println!("compact peak {:.2} m: model {:.3} dB, chain {:.3} dB", s.range_m(), db(mv), db(rv));
        assert!((db(mv) - db(rv)).abs() < 0.2, "{} vs {} dB", db(mv), db(rv));
    }
}

#[test]
fn radelft_psf_matches_direct_dft_chain_including_folding() {
    let sensor = SensorConfig::radelft();
    let model = RadarModel::new(sensor.clone(), RadarModelParams::default().ideal().noise_free()).unwrap();
    let g = model.geometry().clone();
    // A folded fast mover (−7.3 m/s → +1.546 m/s, fold −1 in the lower part of the band
    // where it lands) and an off-grid static one at the same range row window.
    let v_fast = -7.3;
    let scatterers = vec![point(20.03, 12.4, 0.0, v_fast, 3.0, 0.7), point(20.31, -30.2, 3.0, 0.81, 1.0, -1.0)];
    let mut adc = AdcFrame::zeros(&sensor);
    model.synthesize_adc(&scatterers, &mut ChaCha8Rng::seed_from_u64(2), &mut adc).unwrap();
    let centre_rows: Vec<usize> = {
        let c = g.nearest_range_bin(20.03).unwrap();
        (c - 2..=c + 4).collect()
    };
    let exact = exact_reference(&model, &scatterers, &centre_rows);
    let (rel_err, _, _) = compare(&model, &scatterers, exact, &centre_rows);
    println!("ideal-TDMA max complex error {rel_err:.2e} of the peak");
    assert!(rel_err < 1e-4, "ideal-TDMA complex error {rel_err:.2e} of the peak");
    let centre = g.nearest_range_bin(20.03).unwrap();
    let rows: Vec<usize> = (centre - 2..=centre + 4).collect();
    let folded_bin = g.folded_doppler_bin(v_fast);
    // The fast mover's cells get its fold; the rest fold 0. v/Δv ≈ −158.4 lands in bin
    // 64 − 158 + 128 = 34, so its TDMA fold is m = −1.
    let unwrapped = (v_fast / g.doppler_bin_mps()).round() as i64;
    let m_fast = (unwrapped - (folded_bin as i64 - 64)) / 128;
    assert_eq!(m_fast, -1);
    let fold = |_: usize, b: usize| if (b as i64 - folded_bin as i64).abs() <= 8 { m_fast } else { 0 };
    let reference = reference_chain(&sensor, &adc, &rows, Tdma::BinCentre(&fold));
    let (_, m, reference) = compare(&model, &scatterers, reference, &rows);
    let (_, nd, na) = g.cube_shape();
    for (s, expect_doppler) in scatterers.iter().zip([folded_bin, g.folded_doppler_bin(0.81)]) {
        let mut best = (0.0, 0, 0, 0);
        let mut best_ref = (0.0, 0, 0, 0);
        for (ri, &row) in rows.iter().enumerate() {
            for b in 0..nd {
                // Restrict to this scatterer's azimuth half of the cube.
                for a in 0..na {
                    if (g.azimuth_centres()[a] - s.azimuth_rad()).abs() > 10f64.to_radians() {
                        continue;
                    }
                    let v = m[(ri * nd + b) * na + a].norm();
                    if v > best.0 {
                        best = (v, row, b, a);
                    }
                    let v = reference[ri][b][a].norm();
                    if v > best_ref.0 {
                        best_ref = (v, row, b, a);
                    }
                }
            }
        }
        assert_eq!((best.1, best.2, best.3), (best_ref.1, best_ref.2, best_ref.3));
        assert_eq!(best.2, expect_doppler, "Doppler bin of the scatterer at {:.2} m", s.range_m());
        let expect_column = g.fractional_azimuth_bin_of_sin(s.position.y / s.range_m()).round() as usize;
        assert_eq!(best.3, expect_column, "azimuth column of the scatterer at {:.2} m", s.range_m());
        println!("radelft peak {:.2} m: model {:.3} dB, chain {:.3} dB", s.range_m(), db(best.0), db(best_ref.0));
        assert!((db(best.0) - db(best_ref.0)).abs() < 0.05, "{} vs {}", db(best.0), db(best_ref.0));
    }
}

#[test]
fn fast_path_matches_full_psf_without_noise() {
    // The adaptive truncation must not change a noise-free cube beyond the cap level.
    for sensor in [SensorConfig::compact(), SensorConfig::radelft()] {
        let mut model = RadarModel::new(sensor.clone(), RadarModelParams::default().ideal().noise_free()).unwrap();
        let scatterers = vec![
            point(9.7, 10.0, 0.0, 1.0, 10.0, 0.0),
            point(30.2, -40.0, 5.0, -0.4, 0.1, 1.0),
            point(15.0, 60.0, 0.0, 30.0, 2.0, 2.0),
        ];
        let full = model.synthesize_complex_cube(&scatterers).unwrap();
        let mut cube = RdaCube::zeros(model.geometry());
        model.synthesize_cube(&scatterers, &mut ChaCha8Rng::seed_from_u64(3), &mut cube).unwrap();
        let peak = full.iter().map(|z| z.norm()).fold(0.0f32, f32::max);
        let worst = full.iter().zip(cube.as_slice()).map(|(z, &m)| (z.norm() - m).abs()).fold(0.0f32, f32::max);
        assert!(worst <= 1e-5 * peak, "{}: worst {} of peak {}", sensor.name, worst, peak);
    }
}

#[test]
fn adc_noise_through_the_chain_matches_the_cube_noise_model() {
    // σ_c = σ·√Σw_r²/N_r·√Σw_d²/N_d·√Σw_az²: pure ADC noise through the reference chain has
    // Rayleigh magnitudes with mean σ_c·√(π/2) = noise_floor().
    let sensor = SensorConfig::compact();
    let model = RadarModel::new(sensor.clone(), RadarModelParams::default().ideal()).unwrap();
    let mut adc = AdcFrame::zeros(&sensor);
    model.synthesize_adc(&[], &mut ChaCha8Rng::seed_from_u64(21), &mut adc).unwrap();
    let rows: Vec<usize> = (0..model.geometry().range_bins()).step_by(2).collect();
    let reference = reference_chain(&sensor, &adc, &rows, Tdma::BinCentre(&|_, _| 0));
    let mags: Vec<f64> = reference.iter().flatten().flatten().map(|z| z.norm()).collect();
    let mean = mags.iter().sum::<f64>() / mags.len() as f64;
    let power = mags.iter().map(|m| m * m).sum::<f64>() / mags.len() as f64;
    println!("chain noise mean {mean:.4}, model floor {:.4}", model.noise_floor());
    assert!((mean / model.noise_floor() - 1.0).abs() < 0.02, "{mean} vs {}", model.noise_floor());
    assert!((power / (2.0 * model.cube_noise_std().powi(2)) - 1.0).abs() < 0.04);
}
