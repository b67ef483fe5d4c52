//! ADC-level synthesis: exact beat signals of point scatterers plus thermal noise.
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

use num_complex::{Complex32, Complex64};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use std::f64::consts::TAU;

use radar_ogm::adc::AdcFrame;

use super::model::RadarModel;
use super::RadarError;
use crate::scatterer::Scatterer;

/// exp(j·2π·f·i) for i = 0..len, each element computed exactly (one `sin_cos` per element;
/// no error accumulates as it would in a long recurrence).
fn phasors(freq_cycles: f64, len: usize, out: &mut Vec<Complex64>) {
    out.clear();
    out.extend((0..len).map(|i| {
        // Reduce the phase to one turn in f64 before the trigonometry.
        let cycles = (freq_cycles * i as f64).rem_euclid(1.0);
        Complex64::from_polar(1.0, TAU * cycles)
    }));
}

impl RadarModel {
    /// Write the ADC frame of a scatterer list: the exact beat signal of every scatterer for
    /// every TX slot, RX, chirp loop and sample (module docs, "Signal model"), times each
    /// channel's fixed gain error, plus the sensor's own leakage and DC returns, plus white
    /// circular complex Gaussian noise of `noise_std_adc` per quadrature (none when it is 0).
    ///
    /// `adc` must have shape (samples, loops, channels) of the sensor; it is overwritten. The
    /// noise comes from per-sample-index ChaCha8 streams seeded by one draw from `rng`, so the
    /// output is deterministic for a seed. Cost ∝ scatterers × samples × loops × channels
    /// (≈ 6.3 M complex multiply-adds per scatterer on RaDelft): meant for validation and for
    /// feeding a frontend, not for bulk data.
    pub fn synthesize_adc(
        &self,
        scatterers: &[Scatterer],
        rng: &mut impl Rng,
        adc: &mut AdcFrame,
    ) -> Result<(), RadarError> {
        let (ns, nl, nc) = (self.sensor.samples_per_chirp, self.sensor.chirp_loops, self.sensor.virtual_channels());
        if adc.dim() != (ns, nl, nc) {
            return Err(RadarError::Shape {
                what: format!("ADC frame for sensor `{}`", self.sensor.name),
                expected: format!("({ns}, {nl}, {nc})"),
                found: format!("{:?}", adc.dim()),
            });
        }
        let seed: u64 = rng.gen();
        let projections =
            scatterers.iter().enumerate().map(|(i, s)| self.project(i, s)).collect::<Result<Vec<_>, _>>()?;
        let Some(data) = adc.data.as_slice_mut() else {
            return Err(RadarError::Shape {
                what: "ADC frame".into(),
                expected: "standard (row-major, contiguous) layout".into(),
                found: "a non-contiguous array".into(),
            });
        };
        let slab = nl * nc;
        // Noise first (or zeros), then the signals are added on top.
        let sigma = self.params.noise_std_adc as f32;
        data.par_chunks_mut(slab).enumerate().for_each(|(n, chunk)| {
            if sigma > 0.0 {
                let mut r = ChaCha8Rng::from_seed(expand_seed(seed));
                r.set_stream(n as u64);
                for x in chunk.iter_mut() {
                    let re: f32 = r.sample(StandardNormal);
                    let im: f32 = r.sample(StandardNormal);
                    *x = Complex32::new(sigma * re, sigma * im);
                }
            } else {
                chunk.fill(Complex32::new(0.0, 0.0));
            }
        });
        let mut range_ph = Vec::with_capacity(ns);
        let mut loop_ph = Vec::with_capacity(nl);
        let mut loop_channel = vec![Complex32::new(0.0, 0.0); slab];
        let tx = self.sensor.tx_slots() as f64;
        let d = self.sensor.element_spacing_wavelengths;
        let own = self.sensor_projections();
        for pr in projections.iter().flatten().chain(own.iter()) {
            let per_chirp = self.doppler_cycles_per_chirp(pr);
            phasors(self.range_cycles_per_sample(pr), ns, &mut range_ph);
            phasors(per_chirp * tx, nl, &mut loop_ph);
            let a0 = Complex64::from_polar(pr.amplitude, pr.phase);
            let channel: Vec<Complex64> = (0..nc)
                .map(|c| {
                    let cycles = per_chirp * self.channel_slot[c] as f64
                        - d * (self.channel_h[c] * pr.dir_y + self.channel_v[c] * pr.dir_z);
                    a0 * self.channel_gain[c] * Complex64::from_polar(1.0, TAU * cycles.rem_euclid(1.0))
                })
                .collect();
            for (l, lp) in loop_ph.iter().enumerate() {
                for (c, ch) in channel.iter().enumerate() {
                    let z = lp * ch;
                    loop_channel[l * nc + c] = Complex32::new(z.re as f32, z.im as f32);
                }
            }
            let lc = &loop_channel;
            data.par_chunks_mut(slab).zip(range_ph.par_iter()).for_each(|(chunk, rp)| {
                let rp = Complex32::new(rp.re as f32, rp.im as f32);
                for (x, z) in chunk.iter_mut().zip(lc.iter()) {
                    *x += rp * z;
                }
            });
        }
        Ok(())
    }
}

/// A 32-byte ChaCha seed from a 64-bit one (SplitMix64 expansion).
pub(crate) fn expand_seed(seed: u64) -> [u8; 32] {
    let mut state = seed;
    let mut out = [0u8; 32];
    for chunk in out.chunks_mut(8) {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        chunk.copy_from_slice(&z.to_le_bytes());
    }
    out
}
