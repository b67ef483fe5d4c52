//! Scaling: the peak of a unit-amplitude on-grid static target.
//!
//! With the ADC model of DESIGN.md §2 and a target exactly at range FFT bin k, zero Doppler and
//! an azimuth FFT bin, every DFT sum is coherent, so
//! peak = (Σ w_r / N_r) · (Σ w_d / N_d) · Σ w_az
//! (range and Doppler FFTs scaled 1/N, the azimuth FFT unscaled, windows not normalised).

use radar_ogm::SensorConfig;
use radar_ogm_frontend::{FrontendParams, Window};

use crate::sim::{azimuth_of_column, range_of_row, simulate, Target};
use crate::{argmax3, run_fast};

fn window_sum(w: Window, n: usize) -> f64 {
    w.coefficients(n).iter().sum()
}

fn expected_peak(s: &SensorConfig) -> f64 {
    let ula = s.virtual_array.azimuth_only_channels().unwrap().len();
    window_sum(Window::Hann, s.samples_per_chirp) / s.range_fft_size as f64
        * (window_sum(Window::Hann, s.chirp_loops) / s.doppler_fft_size as f64)
        * window_sum(Window::Hann, ula)
}

fn check(s: &SensorConfig, row: usize, col: usize) {
    let adc = simulate(s, &[Target::new(range_of_row(s, row as f64), 0.0, azimuth_of_column(s, col as f64))], 0.0, 9);
    let expected = expected_peak(s);
    // Symmetric Hann of length N sums to (N − 1)/2.
    let ula = s.virtual_array.azimuth_only_channels().unwrap().len();
    let closed = (s.samples_per_chirp as f64 - 1.0) / 2.0 / s.range_fft_size as f64
        * ((s.chirp_loops as f64 - 1.0) / 2.0 / s.doppler_fft_size as f64)
        * ((ula as f64 - 1.0) / 2.0);
    assert!((expected - closed).abs() < 1e-9 * closed);
    for params in
        [FrontendParams::without_tdma(), FrontendParams { tdma_devkit_index_offset: false, ..Default::default() }]
    {
        let (cube, _) = run_fast(s, params.clone(), &adc);
        assert_eq!(argmax3(&cube), (row, s.doppler_fft_size / 2, col));
        let peak = cube.view()[[row, s.doppler_fft_size / 2, col]] as f64;
        assert!((peak - expected).abs() <= 1e-4 * expected, "{} {params:?}: peak {peak}, expected {expected}", s.name);
    }
    // The devkit's 1-based index leaves a residual step 2π/(N_tx·D) per slot at zero Doppler:
    // the peak drops a little, never rises.
    let (cube, _) = run_fast(s, FrontendParams::default(), &adc);
    let peak = cube.view()[[row, s.doppler_fft_size / 2, col]] as f64;
    let worst_phase =
        2.0 * std::f64::consts::PI * (s.tx_slots() - 1) as f64 / (s.tx_slots() * s.doppler_fft_size) as f64;
    assert!(peak <= expected * (1.0 + 1e-5) && peak >= expected * worst_phase.cos(), "{}: quirk peak {peak}", s.name);
}

#[test]
fn compact_on_grid_peak_follows_window_sums() {
    check(&SensorConfig::compact(), 40, 30);
}

#[test]
fn radelft_on_grid_peak_follows_window_sums() {
    check(&SensorConfig::radelft(), 200, 120);
}
