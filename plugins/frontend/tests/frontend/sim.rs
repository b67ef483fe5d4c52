//! A small ideal ADC simulator (test code only): point targets per DESIGN.md §2,
//! phase 2π·[S·(2R/c)·n/f_s + (2v/λ)·(N_tx·l + s)·T_c − d·p·sin θ].

use ndarray::Array3;
use num_complex::{Complex32, Complex64};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use radar_ogm::geometry::SPEED_OF_LIGHT;
use radar_ogm::{AdcFrame, SensorConfig};

/// A point scatterer.
#[derive(Clone, Copy, Debug)]
pub struct Target {
    /// Range, m.
    pub range_m: f64,
    /// Radial velocity, m/s (> 0 receding).
    pub velocity_mps: f64,
    /// Azimuth, rad (positive left).
    pub azimuth_rad: f64,
    /// Complex amplitude.
    pub amplitude: Complex64,
}

impl Target {
    pub fn new(range_m: f64, velocity_mps: f64, azimuth_rad: f64) -> Self {
        Target { range_m, velocity_mps, azimuth_rad, amplitude: Complex64::new(1.0, 0.0) }
    }
}

fn cis(phase_cycles: f64) -> Complex64 {
    let p = 2.0 * std::f64::consts::PI * phase_cycles;
    Complex64::new(p.cos(), p.sin())
}

/// The ideal ADC frame of a set of targets plus (optionally) complex white noise of standard
/// deviation `noise_std` per component.
pub fn simulate(sensor: &SensorConfig, targets: &[Target], noise_std: f64, seed: u64) -> AdcFrame {
    let (n_s, n_l, n_v) = (sensor.samples_per_chirp, sensor.chirp_loops, sensor.virtual_channels());
    let n_tx = sensor.tx_slots();
    let lambda = sensor.wavelength_m();
    let mut acc = Array3::<Complex64>::zeros((n_s, n_l, n_v));
    for t in targets {
        let beat = sensor.chirp_slope_hz_per_s * 2.0 * t.range_m / SPEED_OF_LIGHT / sensor.sample_rate_hz;
        let per_sample: Vec<Complex64> = (0..n_s).map(|n| cis(beat * n as f64)).collect();
        let doppler = 2.0 * t.velocity_mps / lambda * sensor.chirp_interval_s;
        let per_channel: Vec<Complex64> = (0..n_v)
            .map(|v| {
                let (p, _) = sensor.virtual_array.position(v);
                cis(-sensor.element_spacing_wavelengths * p as f64 * t.azimuth_rad.sin())
            })
            .collect();
        for n in 0..n_s {
            for l in 0..n_l {
                for v in 0..n_v {
                    let s = sensor.virtual_array.tx_slot_of(v);
                    let chirp = (n_tx * l + s) as f64;
                    acc[[n, l, v]] += t.amplitude * per_sample[n] * cis(doppler * chirp) * per_channel[v];
                }
            }
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, noise_std.max(1e-300)).expect("valid std");
    let data = acc.mapv(|x| {
        let (nr, ni) = if noise_std > 0.0 { (normal.sample(&mut rng), normal.sample(&mut rng)) } else { (0.0, 0.0) };
        Complex32::new((x.re + nr) as f32, (x.im + ni) as f32)
    });
    AdcFrame { data }
}

/// Range (m) of a fractional range row of the cube (row r ↔ FFT bin r + crop_start).
pub fn range_of_row(sensor: &SensorConfig, row: f64) -> f64 {
    (row + sensor.range_crop.start as f64) * sensor.range_bin_m()
}

/// Azimuth (rad) of a fractional cube column: sin θ = (⌊N/2⌋ − crop_start − i)/(N·d).
pub fn azimuth_of_column(sensor: &SensorConfig, column: f64) -> f64 {
    let n = sensor.azimuth_fft_size as f64;
    let half = (sensor.azimuth_fft_size / 2) as f64;
    ((half - sensor.azimuth_crop.start as f64 - column) / (n * sensor.element_spacing_wavelengths)).asin()
}
