//! Thermal noise at cube level with the chain's correlation between neighbouring bins.
//!
//! The chain is linear, so the cube's noise is white ADC noise passed through it. This module
//! does exactly that for the azimuth-only ULA channels: white circular complex Gaussian
//! samples (σ per quadrature) on (samples × loops × ULA elements), the symmetric Hann window
//! and the zero-padded FFT with the chain's scaling on each axis (range ÷ N_r, Doppler ÷ N_d,
//! azimuth unscaled), then the crop. Marginals are those of white cube noise (the per-cell std
//! is `RadarModel::cube_noise_std`), and neighbouring bins correlate as the windows make them:
//! |ρ|² = |Σw²·e^{j2πn/N}|² / (Σw²)² per axis (2/3 complex for adjacent native Hann bins,
//! ≈ 0.9 for 2× padded bins; phen. §2). Doppler and azimuth are cut out of the FFT period as
//! one contiguous block of bins, which for white input is statistically the same block as the
//! chain's fftshift-and-crop (the noise is stationary along every cyclic FFT axis).
//!
//! Cost: range and Doppler FFTs once per frame into `doppler_lines` (per kept range row and
//! ULA element, the N_d-point Doppler spectrum), then the azimuth FFT per (row, Doppler bin)
//! inside the row loop of the cube synthesis ([`ChainNoise::row_into`]), with a random TDMA fold
//! hypothesis per (range, Doppler) cell as the frontend's per-cell test picks one on noise.
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

use num_complex::Complex32;
use rayon::prelude::*;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

use super::noise::{NoiseTables, Xoshiro256pp};

fn hann(m: usize) -> Vec<f32> {
    if m <= 1 {
        return vec![1.0; m];
    }
    (0..m).map(|n| (0.5 * (1.0 - (std::f64::consts::TAU * n as f64 / (m - 1) as f64).cos())) as f32).collect()
}

/// How the frontend's TDMA fold picks on noise cells are modelled for a sensor with `n_tx` TX
/// slots: (random share, range persistence). A cell's pick is arbitrary (uniform over the N_tx
/// hypotheses) with probability `random share`, else the zero-fold hypothesis; with probability
/// `range persistence` a cell instead repeats the pick of the cell one range bin nearer (same
/// Doppler bin). The frontend's majority vote runs on cumulative overlap sums of noise that the
/// range window correlates between neighbouring range bins, so its picks are not independent
/// along range; along Doppler they nearly are. The two numbers are fitted per shipped sensor so
/// that the lag-1 noise power correlation matches the ADC → frontend path (issue 11):
///
/// | sensor | N_tx | share | persistence | frontend (range / Doppler) | this model |
/// |---|---:|---:|---:|---|---|
/// | `compact` | 3 | 0.26 | 0 | 0.69 / 0.36 | 0.66 / 0.38 |
/// | `radelft` | 12 | 0.72 | 0.22 | 0.30 / 0.09 | 0.31 / 0.09 |
///
/// A fully random independent pick (share 1, persistence 0) gives 0.46 / 0.26 on `compact` and
/// 0.10 / 0.06 on `radelft`.
pub(crate) fn tdma_pick_model(n_tx: usize) -> (f64, f64) {
    // Between the two fitted sensors (4–7 TX slots, none shipped) the nearer fit is used.
    if n_tx >= 8 {
        (0.72, 0.22)
    } else {
        (0.26, 0.0)
    }
}

/// Plans and buffers of the chain-filtered noise (built once per model).
pub(crate) struct ChainNoise {
    ns: usize,
    nl: usize,
    m: usize,
    nr_fft: usize,
    nd_fft: usize,
    na_fft: usize,
    nr_out: usize,
    nd_out: usize,
    na_out: usize,
    r0: usize,
    wr: Vec<f32>,
    wd: Vec<f32>,
    fft_r: Arc<dyn Fft<f32>>,
    fft_d: Arc<dyn Fft<f32>>,
    pub(crate) fft_a: Arc<dyn Fft<f32>>,
    range_lines: Vec<Complex32>,
    /// (kept range row, ULA element) → N_d Doppler bins, scaled by 1/(N_r·N_d).
    doppler_lines: Vec<Complex32>,
    /// TX slot of each ULA element and the number of slots (TDMA hypotheses).
    n_tx: usize,
    /// w[p]·e^{−j2π·slot(p)·h/N_tx} for every hypothesis h (row-major, N_tx × M).
    tdma_window: Vec<Complex32>,
    /// Share of random picks and their range persistence ([`tdma_pick_model`]).
    pick_model: (f64, f64),
    /// This frame's fold hypothesis per (kept range row, Doppler bin).
    picks: Vec<u16>,
    seed: u64,
}

impl std::fmt::Debug for ChainNoise {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ChainNoise")
            .field("adc", &(self.ns, self.nl, self.m))
            .field("fft", &(self.nr_fft, self.nd_fft, self.na_fft))
            .field("out", &(self.nr_out, self.nd_out, self.na_out))
            .finish()
    }
}

impl ChainNoise {
    /// Plans for `ns` samples, `nl` loops and an `m`-element ULA through FFTs of the given
    /// sizes, keeping `nr_out` range bins from `r0`, `nd_out` Doppler bins and `na_out`
    /// azimuth bins.
    pub(crate) fn new(
        (ns, nl): (usize, usize),
        slots: Vec<usize>,
        n_tx: usize,
        fft: (usize, usize, usize),
        out: (usize, usize, usize),
        r0: usize,
    ) -> Self {
        let m = slots.len();
        let mut planner = FftPlanner::<f32>::new();
        ChainNoise {
            ns,
            nl,
            m,
            nr_fft: fft.0,
            nd_fft: fft.1,
            na_fft: fft.2,
            nr_out: out.0,
            nd_out: out.1.min(fft.1),
            na_out: out.2.min(fft.2),
            r0: r0.min(fft.0.saturating_sub(out.0)),
            wr: hann(ns),
            wd: hann(nl),
            fft_r: planner.plan_fft_forward(fft.0),
            fft_d: planner.plan_fft_forward(fft.1),
            fft_a: planner.plan_fft_forward(fft.2),
            range_lines: Vec::new(),
            doppler_lines: Vec::new(),
            n_tx: n_tx.max(1),
            tdma_window: (0..n_tx.max(1))
                .flat_map(|h| {
                    let wa = hann(m);
                    let slots = slots.clone();
                    (0..m).map(move |p| {
                        let ph = -std::f64::consts::TAU * (slots[p] as f64 * h as f64 / n_tx.max(1) as f64);
                        Complex32::new((wa[p] as f64 * ph.cos()) as f32, (wa[p] as f64 * ph.sin()) as f32)
                    })
                })
                .collect(),
            pick_model: tdma_pick_model(n_tx.max(1)),
            picks: Vec::new(),
            seed: 0,
        }
    }

    /// Draw one frame of ADC noise (σ per quadrature; streams from `seed`) and run the range
    /// and Doppler stages.
    pub(crate) fn prepare(&mut self, seed: u64, sigma: f32, tables: &NoiseTables) {
        self.seed = seed;
        let (ns, nl, m, nr_fft, nd_fft) = (self.ns, self.nl, self.m, self.nr_fft, self.nd_fft);
        self.range_lines.resize(nl * m * nr_fft, Complex32::default());
        let (wr, fft_r) = (&self.wr, &self.fft_r);
        let scratch_len = fft_r.get_inplace_scratch_len();
        self.range_lines.par_chunks_mut(nr_fft).enumerate().for_each_init(
            || vec![Complex32::default(); scratch_len],
            |scratch, (line, x)| {
                let mut r = Xoshiro256pp::new(seed, line as u64);
                for (n, v) in x.iter_mut().enumerate() {
                    *v = if n < ns {
                        let bits = r.next_u64();
                        let rho = sigma * wr[n] * tables.rayleigh((bits >> 32) as u32);
                        let (c, s) = tables.phase(bits as u32);
                        Complex32::new(rho * c, rho * s)
                    } else {
                        Complex32::default()
                    };
                }
                fft_r.process_with_scratch(x, scratch);
            },
        );
        let (nr_out, r0) = (self.nr_out, self.r0);
        self.doppler_lines.resize(nr_out * m * nd_fft, Complex32::default());
        let (wd, fft_d, range_lines) = (&self.wd, &self.fft_d, &self.range_lines);
        let scale = 1.0 / (nr_fft as f32 * nd_fft as f32);
        let scratch_len = fft_d.get_inplace_scratch_len();
        self.doppler_lines.par_chunks_mut(m * nd_fft).enumerate().for_each_init(
            || vec![Complex32::default(); scratch_len],
            |scratch, (row, lines)| {
                for (p, x) in lines.chunks_mut(nd_fft).enumerate() {
                    for (l, v) in x.iter_mut().enumerate() {
                        *v = if l < nl {
                            range_lines[(l * m + p) * nr_fft + r0 + row] * (wd[l] * scale)
                        } else {
                            Complex32::default()
                        };
                    }
                    fft_d.process_with_scratch(x, scratch);
                }
            },
        );
        // The frontend's fold pick per cell on noise: arbitrary with the model's share, else
        // zero-fold; along range a pick repeats its nearer neighbour's with the persistence.
        let (share, persist) = self.pick_model;
        let nd_out = self.nd_out;
        let n_tx = self.n_tx as u64;
        self.picks.resize(nr_out * nd_out, 0);
        let unit = |bits: u64| (bits >> 40) as f64 / (1u64 << 24) as f64;
        for d in 0..nd_out {
            let mut r = Xoshiro256pp::new(seed ^ 0x7D3A, d as u64);
            let mut prev = 0u16;
            for row in 0..nr_out {
                let (a, b) = (r.next_u64(), r.next_u64());
                let pick = if row > 0 && unit(a) < persist {
                    prev
                } else if unit(b) < share {
                    ((b & 0xFFFF) % n_tx) as u16
                } else {
                    0
                };
                self.picks[row * nd_out + d] = pick;
                prev = pick;
            }
        }
    }

    /// The noise of one kept range row, (Doppler, azimuth) row-major, into `out`
    /// (`nd_out × na_out`); `line` and `scratch` are caller-owned buffers (resized here).
    pub(crate) fn row_into(
        &self,
        row: usize,
        out: &mut [Complex32],
        line: &mut Vec<Complex32>,
        scratch: &mut Vec<Complex32>,
    ) {
        let (m, nd_fft, na_fft, na_out) = (self.m, self.nd_fft, self.na_fft, self.na_out);
        line.resize(na_fft, Complex32::default());
        scratch.resize(self.fft_a.get_inplace_scratch_len(), Complex32::default());
        let lines = &self.doppler_lines[row * m * nd_fft..(row + 1) * m * nd_fft];
        let a0 = (na_fft - na_out) / 2;
        for d in 0..self.nd_out {
            // The frontend's TDMA correction picks a fold hypothesis per (range, Doppler) cell
            // (this frame's `picks`): a per-slot phase e^{−j2π·s·h/N_tx} on its elements (this,
            // not the windows, decorrelates noise between neighbouring range and Doppler bins
            // after the frontend).
            let h = usize::from(self.picks[row * self.nd_out + d]);
            let w = &self.tdma_window[h * m..(h + 1) * m];
            for (p, v) in line.iter_mut().enumerate() {
                *v = if p < m { lines[p * nd_fft + d] * w[p] } else { Complex32::default() };
            }
            self.fft_a.process_with_scratch(line, scratch);
            out[d * na_out..(d + 1) * na_out].copy_from_slice(&line[a0..a0 + na_out]);
        }
    }
}
