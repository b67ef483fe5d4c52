//! Closed-form cases: point targets land where DESIGN.md §2 says.

use radar_ogm::SensorConfig;
use radar_ogm_frontend::FrontendParams;

use crate::sim::{azimuth_of_column, range_of_row, simulate, Target};
use crate::{argmax3, run_fast};

/// Folded Doppler bin ⌊D/2⌋ + v/Δv (mod D), rounded.
fn folded_bin(sensor: &SensorConfig, v: f64) -> usize {
    let d = sensor.doppler_fft_size as i64;
    ((d / 2) as f64 + v / sensor.doppler_bin_mps()).round().rem_euclid(d as f64) as usize
}

fn near(a: usize, b: usize, tol: usize) -> bool {
    a.abs_diff(b) <= tol
}

#[test]
fn radelft_static_target_lands_in_its_bins() {
    let s = SensorConfig::radelft();
    let (row, col) = (173.3, 61.6);
    let adc = simulate(&s, &[Target::new(range_of_row(&s, row), 0.0, azimuth_of_column(&s, col))], 0.0, 1);
    let (cube, fold) = run_fast(&s, FrontendParams::default(), &adc);
    let (r, d, a) = argmax3(&cube);
    assert!(near(r, 173, 1), "range row {r}, expected 173.3");
    assert_eq!(d, 64, "zero Doppler is bin 64");
    assert!(near(a, 62, 1), "azimuth column {a}, expected 61.6");
    // The devkit's dopplerFold at zero Doppler is the 1-based bin 65 (no unfolding).
    assert_eq!(fold[[r, 64]], 65);
}

#[test]
fn radelft_slow_mover_lands_in_its_doppler_bin() {
    let s = SensorConfig::radelft();
    let v = 1.37; // m/s, within the native ±2.95 m/s
    let adc = simulate(&s, &[Target::new(range_of_row(&s, 300.0), v, azimuth_of_column(&s, 150.0))], 0.0, 2);
    let (cube, _) = run_fast(&s, FrontendParams::default(), &adc);
    let (r, d, a) = argmax3(&cube);
    assert_eq!(r, 300);
    assert_eq!(d, folded_bin(&s, v), "v = {v} m/s: 64 + v/Δv = {:.2}", 64.0 + v / s.doppler_bin_mps());
    assert!(d > 64, "receding → above bin 64");
    assert!(near(a, 150, 1));
}

/// A fast mover (≈ 10.3 m/s, folded 2 times): TDMA on puts it at its azimuth and reports the
/// true unfolded Doppler; TDMA off mis-places it.
#[test]
fn radelft_fast_mover_needs_tdma_correction() {
    let s = SensorConfig::radelft();
    let dv = s.doppler_bin_mps();
    let v = 223.0 * dv;
    let col = 90.0;
    let adc = simulate(&s, &[Target::new(range_of_row(&s, 250.0), v, azimuth_of_column(&s, col))], 0.0, 3);
    let expected_d = folded_bin(&s, v);
    assert_eq!(expected_d, 31);

    let (on, fold) = run_fast(&s, FrontendParams::default(), &adc);
    let (r, d, a) = argmax3(&on);
    assert_eq!((r, d), (250, expected_d));
    assert!(near(a, 90, 1), "TDMA on: azimuth column {a}, expected 90");
    let u = fold[[r, d]] as f64;
    assert_eq!(fold[[r, d]], 288, "1-based unfolded index 31 + 1 + 2·128");
    assert!(((u - 1.0 - 64.0) * dv - v).abs() < dv, "unfolded velocity");

    let (off, _) = run_fast(&s, FrontendParams::without_tdma(), &adc);
    let (r_off, d_off, a_off) = argmax3(&off);
    assert_eq!((r_off, d_off), (250, expected_d), "range and Doppler do not depend on the correction");
    let peak_on = on.view()[[r, d, 90]];
    let at_true_off = off.view()[[r, d, 90]];
    // Without the correction the per-slot phase ramp 2π·288/1536 rad scrambles the ULA: the
    // beam leaves the true column or loses most of its gain there.
    assert!(
        !near(a_off, 90, 1) || at_true_off < 0.5 * peak_on,
        "TDMA off: peak at column {a_off}, {at_true_off} at the true column vs {peak_on} with TDMA on"
    );
    eprintln!("fast mover: TDMA off peak column {a_off} (true 90), gain at true column {:.3}", at_true_off / peak_on);
}

#[test]
fn compact_fast_mover_tdma_on_and_off() {
    let s = SensorConfig::compact();
    let dv = s.doppler_bin_mps();
    let v = 12.0; // m/s, beyond the native ±8.2 m/s
    let col = 20.0;
    let adc = simulate(&s, &[Target::new(range_of_row(&s, 60.0), v, azimuth_of_column(&s, col))], 0.0, 4);
    let (on, fold) = run_fast(&s, FrontendParams::default(), &adc);
    let (r, d, a) = argmax3(&on);
    assert_eq!(r, 60);
    assert!(near(d, folded_bin(&s, v), 1));
    assert!(near(a, 20, 1), "TDMA on: column {a}");
    let u = fold[[r, d]] as f64;
    assert!(((u - 1.0 - 16.0) * dv - v).abs() <= 1.5 * dv, "unfolded velocity {} vs {v}", (u - 17.0) * dv);
    let (off, _) = run_fast(&s, FrontendParams::without_tdma(), &adc);
    let (_, _, a_off) = argmax3(&off);
    assert!(!near(a_off, 20, 1), "TDMA off should misplace the azimuth (column {a_off})");
}

#[test]
fn radelft_two_targets_at_equal_range_are_resolved() {
    let s = SensorConfig::radelft();
    let (row, c1, c2) = (120.0, 100.0, 108.0);
    let r = range_of_row(&s, row);
    let adc = simulate(
        &s,
        &[Target::new(r, 0.0, azimuth_of_column(&s, c1)), Target::new(r, 0.0, azimuth_of_column(&s, c2))],
        0.0,
        5,
    );
    let (cube, _) = run_fast(&s, FrontendParams::default(), &adc);
    let view = cube.view();
    let line: Vec<f32> = (0..240).map(|a| view[[120, 64, a]]).collect();
    let peaks: Vec<usize> = (1..239).filter(|&a| line[a] > line[a - 1] && line[a] >= line[a + 1]).collect();
    let strong: Vec<usize> = peaks.iter().copied().filter(|&a| line[a] > 0.5 * line[100]).collect();
    assert_eq!(strong.len(), 2, "strong peaks {strong:?}");
    assert!(near(strong[0], 100, 1) && near(strong[1], 108, 1), "{strong:?}");
    let dip = line[104];
    assert!(dip < 0.7 * line[100].min(line[108]), "no dip between the targets: {dip} vs {}", line[100]);
}
