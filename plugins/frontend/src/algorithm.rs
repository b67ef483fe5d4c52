//! [`CascadeFrontend`]: the TI MMWCAS cascade chain of the RaDelft devkit
//! (`generateRadarCubeFFTs.m`), ADC frame → range–Doppler–azimuth magnitude cube.
//!
//! # Data flow and layouts
//!
//! The ADC frame is (samples N, loops L, channels V), channel fastest. Only the channels the
//! output depends on go through the range and Doppler FFTs: the azimuth-only ULA and (with the
//! TDMA correction) the second channel of each overlap pair — 118 of 192 for RaDelft. Their
//! list, in processing order, is `used`; `c` below indexes it.
//!
//! The range and Doppler transforms are separable (each window multiplies along one axis), so
//! the Doppler FFT runs first: the intermediate is then N·D·C values rather than the
//! zero-padded, cropped R·L·C (half the size for RaDelft), and the frame is read in its own
//! order.
//!
//! 1. **Doppler** (parallel over blocks of 8 samples): per sample n the (L × V) slab is
//!    contiguous in the frame; window (w_r[n]/N_r · w_d[l]/N_d, the scalings folded in), a
//!    blocked transpose into C lines, zero pad to N_d, C FFTs in one call. The block's spectra
//!    go to `doppler_spectra[d][block][c][k]` (n = 8·block + k): per Doppler bin, one
//!    contiguous run of C·8 values per block.
//! 2. **Range, TDMA, azimuth** (parallel over Doppler bins, fused so the data never round-trip
//!    through memory): the (C × N) block of bin d is contiguous; zero pad to N_r, C range FFTs,
//!    then over the cropped range rows (vectorised along range) the TDMA hypothesis test and
//!    the corrected, windowed ULA lines, transposed a few rows at a time into
//!    `az[r][element]`; azimuth FFTs; fftshift + crop + |·| straight into the caller's cube
//!    `out[r][d][·]` and the Doppler-fold column `fold[·][d]`.
//!
//! Scratch buffers live in per-worker pools built at construction (index = rayon worker id), so
//! a frame allocates nothing; FFT plans are built once.

use std::f64::consts::PI;
use std::sync::{Arc, Mutex};

use ndarray::{Array2, ArrayView2};
use num_complex::Complex32;
use rayon::prelude::*;
use rustfft::{Fft, FftPlanner};

use radar_ogm::{AdcFrame, Error, PolarGeometry, RadarFrontend, RdaCube, SensorConfig};

use crate::error::FrontendError;
use crate::params::FrontendParams;

/// Window coefficients w[k] / scale, modulated by e^{j2π⌊N/2⌋k/N}: the N-point DFT of the
/// modulated input is the fftshifted DFT of the plain one (X[b − ⌊N/2⌋] at b), for any N, so
/// the spectra come out in shifted order and no shift or index table is needed afterwards.
fn shifting_window(window: &[f64], n: usize, scale: f64) -> Vec<Complex32> {
    let half = (n / 2) as u64;
    window
        .iter()
        .enumerate()
        .map(|(k, &w)| {
            // Reduce the phase index exactly in integers before the trig call.
            let phase = 2.0 * PI * ((half * k as u64) % n as u64) as f64 / n as f64;
            Complex32::new((w * phase.cos() / scale) as f32, (w * phase.sin() / scale) as f32)
        })
        .collect()
}

/// Ceiling of a / b for b > 0.
fn ceil_div(a: i64, b: i64) -> i64 {
    a.div_euclid(b) + i64::from(a.rem_euclid(b) != 0)
}

/// The TDMA Doppler-hypothesis plan for one sensor.
///
/// Per (fftshifted, 0-based) Doppler bin b0 with x = b0 − ⌊D/2⌋, the hypotheses are the N_tx
/// consecutive folds m = m_min(b0) + h, h = 0..N_tx−1, with m_min the smallest m for which
/// x + D·m ≥ −N_tx·D/2: the unfolded index then spans [−N_tx·D/2, N_tx·D/2) bins around zero
/// Doppler. For N_tx = 12, D = 128 this is exactly the devkit's m = h − 7 (b > 64) and
/// m = h − 6 (b ≤ 64) with its 1-based h; for even N_tx in general m = h − (N_tx/2 + 1) /
/// h − N_tx/2; for odd N_tx, m = h − (N_tx + 1)/2 in both halves (symmetric ±(N_tx·D)/2).
/// The per-slot phase step of hypothesis h is Δφ = 2π·(x + q + D·m)/(N_tx·D), where q = 1
/// reproduces the devkit's 1-based b (its `(u − 64)` with u = b + 128·m) and q = 0 is exact.
#[derive(Clone, Debug)]
pub struct TdmaPlan {
    tx_slots: usize,
    doppler_bins: usize,
    /// m_min per shifted Doppler bin.
    fold_min: Vec<i64>,
    /// Δφ of hypothesis 0 per shifted Doppler bin, radians.
    base_phase: Vec<f64>,
    /// x + q per shifted Doppler bin (the numerator offset of Δφ).
    offset: Vec<f64>,
    /// base_phase·(−T/2π) + T + 2.5 per bin, f32: the rounding argument's constant part,
    /// offset so that it is positive and a truncating cast is a floor.
    vote_base: Vec<f32>,
    /// (k − T − 2) mod T for k = 0..3T+6.
    residue: Vec<usize>,
}

impl TdmaPlan {
    /// Build the plan for `tx_slots` TX slots and a `doppler_bins`-point Doppler FFT.
    pub fn new(tx_slots: usize, doppler_bins: usize, devkit_index_offset: bool) -> Self {
        let (t, d) = (tx_slots as i64, doppler_bins as i64);
        let q = if devkit_index_offset { 1.0 } else { 0.0 };
        let mut fold_min = Vec::with_capacity(doppler_bins);
        let mut base_phase = Vec::with_capacity(doppler_bins);
        let mut offset = Vec::with_capacity(doppler_bins);
        for b0 in 0..d {
            let x = b0 - d / 2;
            // smallest m with x + D·m ≥ −T·D/2  ⇔  m ≥ (−T·D − 2x) / (2D)
            let m_min = ceil_div(-t * d - 2 * x, 2 * d);
            fold_min.push(m_min);
            offset.push(x as f64 + q);
            base_phase.push(2.0 * PI * (x as f64 + q + (d * m_min) as f64) / (t * d) as f64);
        }
        let scale = -(tx_slots as f64) / (2.0 * PI);
        let vote_base = base_phase.iter().map(|b| (b * scale + t as f64 + 2.5) as f32).collect();
        let residue = (0..3 * t + 6).map(|k| (k - t - 2).rem_euclid(t) as usize).collect();
        TdmaPlan { tx_slots, doppler_bins, fold_min, base_phase, offset, vote_base, residue }
    }

    /// Number of hypotheses (= TX slots).
    pub fn hypotheses(&self) -> usize {
        self.tx_slots
    }

    /// Fold m of hypothesis `h` (0-based) at shifted Doppler bin `b0`.
    pub fn fold(&self, b0: usize, h: usize) -> i64 {
        self.fold_min[b0] + h as i64
    }

    /// Per-slot phase step Δφ of hypothesis `h` at shifted Doppler bin `b0`, radians.
    pub fn phase_step(&self, b0: usize, h: usize) -> f64 {
        let (t, d) = (self.tx_slots as f64, self.doppler_bins as f64);
        2.0 * PI * (self.offset[b0] + d * self.fold(b0, h) as f64) / (t * d)
    }

    /// The devkit's `dopplerFold` value: the 1-based unfolded Doppler index u = b0 + 1 + D·m.
    /// Its velocity is (u − 1 − ⌊D/2⌋)·Δv.
    pub fn unfolded_index(&self, b0: usize, h: usize) -> i64 {
        b0 as i64 + 1 + self.doppler_bins as i64 * self.fold(b0, h)
    }

    /// The hypothesis (0-based) whose corrected overlap phase arg(C·e^{jΔφ_h}) is closest to 0,
    /// for a cumulative overlap sum C = Σ x_A·conj(x_B) at shifted bin `b0`.
    ///
    /// The Δφ_h are equally spaced by 2π/N_tx, so the minimiser is a rounding of the angle
    /// (one atan2 instead of N_tx of them); exact ties, a measure-zero event, may resolve
    /// differently from the devkit's "first minimum".
    #[inline]
    pub fn nearest_hypothesis(&self, sum: Complex32, b0: usize) -> usize {
        let t = self.tx_slots as i64;
        let scale = -(self.tx_slots as f64) / (2.0 * PI);
        // Fast path: a polynomial atan2 (|error| < 2e-5 rad); if the rounding is within a
        // safe margin of a half-integer, redo it with the exact atan2 so the choice is the
        // exact one. f lies in about [−T − 1, T + 1], so the offset makes the truncating cast
        // a floor (no libm round/floor calls).
        const OFFSET: f64 = 1024.0;
        let f = (fast_atan2(sum.im, sum.re) as f64 + self.base_phase[b0]) * scale;
        let shifted = f + OFFSET + 0.5;
        let mut k = shifted as i64;
        let frac = shifted - k as f64; // 0 or 1 ↔ f exactly halfway between two hypotheses
        if !(1e-3..=1.0 - 1e-3).contains(&frac) {
            let exact = (((sum.im as f64).atan2(sum.re as f64) + self.base_phase[b0]) * scale) + OFFSET + 0.5;
            k = exact.floor() as i64;
        }
        let mut h = k - OFFSET as i64;
        while h < 0 {
            h += t;
        }
        while h >= t {
            h -= t;
        }
        h as usize
    }
}

impl TdmaPlan {
    /// One step of the majority vote for many cells of one shifted Doppler bin `b0`: `sums[i]`
    /// is the cumulative overlap sum Σ_{p≤n} x_A·conj(x_B) of cell i; adds one vote to its
    /// nearest hypothesis (as [`nearest_hypothesis`](Self::nearest_hypothesis)) in
    /// `votes[i·T + h]`. `arg` is scratch of at least `sums.len()`. The first loop is
    /// branch-free and vectorises; the exact atan2 runs only within 1e-3 of a half-way point.
    #[inline(always)]
    pub fn vote(&self, b0: usize, sums: &[Complex32], votes: &mut [u16], arg: &mut [f32]) {
        let t = self.tx_slots;
        let scale = -(t as f32) / std::f32::consts::TAU;
        let base = self.vote_base[b0];
        for (a, s) in arg.iter_mut().zip(sums) {
            *a = fast_atan2(s.im, s.re) * scale + base;
        }
        for (i, (&a, s)) in arg.iter().zip(sums).enumerate() {
            let mut k = a as usize;
            let frac = a - k as f32;
            if !(1e-3..=1.0 - 1e-3).contains(&frac) {
                let exact = ((s.im as f64).atan2(s.re as f64) + self.base_phase[b0]) * (-(t as f64) / (2.0 * PI))
                    + t as f64
                    + 2.5;
                k = exact.floor().max(0.0) as usize;
            }
            let h = self.residue[k.min(self.residue.len() - 1)];
            votes[i * t + h] += 1;
        }
    }
}

/// atan2 to about 1e-5 rad (octant reduction and an odd polynomial on [0, 1]); returns 0 for
/// (0, 0) like the exact function with +0.
#[inline(always)]
fn fast_atan2(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, PI};
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = (ax.min(ay), ax.max(ay));
    // Written with selects only, so that loops over it vectorise.
    let a = if hi > 0.0 { lo / hi } else { 0.0 };
    let s = a * a;
    // Abramowitz & Stegun 4.4.49 on [0, 1] (|error| ≤ 1e-5 rad).
    let r = ((((0.0208351 * s - 0.085133) * s + 0.180141) * s - 0.3302995) * s + 0.999866) * a;
    let r = if ay > ax { FRAC_PI_2 - r } else { r };
    let r = if x < 0.0 { PI - r } else { r };
    if y < 0.0 {
        -r
    } else {
        r
    }
}

/// |x| for each x: sqrt(re² + im²), not `norm()` (libm hypot is several times slower; the
/// magnitudes are far from f32 overflow).
#[inline(always)]
fn magnitudes(dst: &mut [f32], src: &[Complex32]) {
    for (o, x) in dst.iter_mut().zip(src) {
        *o = (x.re * x.re + x.im * x.im).sqrt();
    }
}

/// [`magnitudes`] with AVX2, 8 values per step (the correctly rounded square root, so the
/// result is bit-identical to the scalar loop whatever the alignment).
///
/// The output goes out with non-temporal stores from the first 32-byte boundary of `dst` on
/// (the cube is written once and is far larger than the caches, so this saves reading each
/// line in before overwriting it); the caller must `_mm_sfence` before other threads read it.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn magnitudes_avx2(dst: &mut [f32], src: &[Complex32]) {
    use std::arch::x86_64::*;
    let n = dst.len().min(src.len());
    // Elements before the first 32-byte boundary (f32 pointers are 4-aligned).
    let head = ((32 - dst.as_ptr() as usize % 32) % 32 / 4).min(n);
    magnitudes(&mut dst[..head], &src[..head]);
    let full = head + (n - head) / 8 * 8;
    let mut k = head;
    while k < full {
        // SAFETY: k + 8 ≤ n, so the 16 floats read from src (Complex32 is two f32, repr(C))
        // and the 8 written to dst are in bounds; dst + k is 32-byte aligned.
        let p = src.as_ptr().add(k) as *const f32;
        let (a, b) = (_mm256_loadu_ps(p), _mm256_loadu_ps(p.add(8)));
        // hadd of the squares gives the powers in complex order 0 1 4 5 | 2 3 6 7.
        let h = _mm256_hadd_ps(_mm256_mul_ps(a, a), _mm256_mul_ps(b, b));
        let power = _mm256_castpd_ps(_mm256_permute4x64_pd(_mm256_castps_pd(h), 0b11_01_10_00));
        _mm256_stream_ps(dst.as_mut_ptr().add(k), _mm256_sqrt_ps(power));
        k += 8;
    }
    magnitudes(&mut dst[full..n], &src[full..n]);
}

/// Samples per stage-1 task: one cache line of each (d, c) run of `doppler_spectra`.
const SAMPLE_BLOCK: usize = 8;
/// Range rows per azimuth batch in stage 2: the batch's lines (8 × N_az complex) stay in L1,
/// and each ULA element's read during the transpose is one cache line.
const AZ_ROWS: usize = 8;

/// A raw pointer shared by the tasks of one stage, each writing its own disjoint cells.
struct SharedMut<T>(*mut T);
// SAFETY: only used for writes to disjoint regions (see the stages' safety comments); the
// pointee types are plain numbers.
unsafe impl<T: Send> Sync for SharedMut<T> {}
impl<T> SharedMut<T> {
    fn get(&self) -> *mut T {
        self.0
    }
}

/// Per-worker scratch of the Doppler stage.
struct DopplerScratch {
    /// [c][k][loop] lines of the block's samples (k = n − n0), zero padded to N_d,
    /// transformed in place.
    lines: Vec<Complex32>,
    fft: Vec<Complex32>,
    /// w_r[n]·w_d[l] of the sample being processed.
    window: Vec<Complex32>,
}

/// Per-worker scratch of the fused range / TDMA / azimuth stage.
struct RangeScratch {
    /// [c][range FFT bin] of one Doppler bin, transformed in place.
    lines: Vec<Complex32>,
    fft: Vec<Complex32>,
    /// Cumulative overlap sums per range row.
    overlap_sum: Vec<Complex32>,
    /// Per-row rounding argument of the hypothesis search.
    arg: Vec<f32>,
    /// Votes [r][h].
    votes: Vec<u16>,
    /// e^{−j·slot·Δφ_h} of the Doppler bin being processed, [h][slot].
    table: Vec<Complex32>,
    /// The selected correction per row, [slot][r].
    correction: Vec<Complex32>,
    /// [row in batch][element] azimuth lines.
    azimuth: Vec<Complex32>,
    azimuth_fft: Vec<Complex32>,
}

/// The TI MMWCAS cascade chain (RaDelft devkit) as a [`RadarFrontend`].
///
/// Steps (radelft.md §3–§4): symmetric Hann and N_range-point range FFT scaled 1/N_range;
/// Hann and N_doppler-point Doppler FFT scaled 1/N_doppler, fftshift (zero Doppler at ⌊D/2⌋);
/// range crop; TDMA motion-induced phase correction (see [`TdmaPlan`]; one hypothesis per
/// range–Doppler cell chosen by a majority vote over the cumulative subsets of the overlap
/// pairs, tested on uncorrected data; TX slot t is multiplied by e^{−j·t·Δφ}); the azimuth-only
/// ULA in position order, Hann, N_az-point FFT (unscaled), fftshift, azimuth crop; magnitude.
/// (The two first FFTs commute; they run Doppler first, see the module docs.)
///
/// With the DESIGN.md §2 ADC model a target at range R, radial velocity v and azimuth θ lands at
/// range row R/Δr − crop_start, Doppler bin ⌊D/2⌋ + v/Δv (folded into 0..D) and azimuth column
/// ⌊N_az/2⌋ − crop_start − N_az·d·sin θ (120 − 256·d·sin θ for RaDelft).
pub struct CascadeFrontend {
    sensor: SensorConfig,
    params: FrontendParams,
    geometry: PolarGeometry,
    range_fft: Arc<dyn Fft<f32>>,
    doppler_fft: Arc<dyn Fft<f32>>,
    azimuth_fft: Arc<dyn Fft<f32>>,
    /// w_r[n] / N_range, length samples_per_chirp.
    range_window: Vec<f32>,
    /// w_d[l] / N_doppler · e^{j2π⌊D/2⌋l/D}, length chirp_loops (see `shifting_window`).
    doppler_window: Vec<Complex32>,
    /// w_az[e] · e^{j2π⌊N_az/2⌋e/N_az}, length ULA.
    azimuth_window: Vec<Complex32>,
    /// Channel ids that go through the range and Doppler FFTs.
    used: Vec<usize>,
    /// ULA element e → index into `used`, in position order.
    ula: Vec<usize>,
    /// ULA element e → its TX slot.
    ula_slot: Vec<usize>,
    /// Overlap pairs (slot k, slot k+1) as indices into `used`.
    pairs: Vec<(usize, usize)>,
    tdma: TdmaPlan,
    /// Doppler spectra (windowed, scaled, fftshifted), [d][block][c][k] with sample
    /// n = 8·block + k: each stage-2 task reads one contiguous block.
    doppler_spectra: Vec<Complex32>,
    /// (R, D) devkit `dopplerFold` of the last frame.
    fold: Array2<i16>,
    doppler_pool: Vec<Mutex<DopplerScratch>>,
    range_pool: Vec<Mutex<RangeScratch>>,
}

impl std::fmt::Debug for CascadeFrontend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CascadeFrontend")
            .field("sensor", &self.sensor.name)
            .field("params", &self.params)
            .field("cube_shape", &self.geometry.cube_shape())
            .field("processed_channels", &self.used.len())
            .finish()
    }
}

fn lock<T>(pool: &[Mutex<T>]) -> std::sync::MutexGuard<'_, T> {
    let k = rayon::current_thread_index().unwrap_or(0) % pool.len();
    // A poisoned lock only means another task panicked mid-frame; the scratch content is
    // overwritten before use, so it is safe to keep going.
    pool[k].lock().unwrap_or_else(|e| e.into_inner())
}

/// Whether the AVX2 + FMA kernels can run on this CPU.
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

impl CascadeFrontend {
    /// Build the chain for a sensor: validates the config (crops within the FFT sizes, a
    /// gap-free azimuth ULA, …) and the parameters, plans the FFTs and allocates every buffer.
    pub fn new(sensor: SensorConfig, params: FrontendParams) -> Result<Self, FrontendError> {
        let geometry = sensor.geometry()?;
        params.validate(&sensor)?;
        let array = &sensor.virtual_array;
        let ula_channels = array.azimuth_only_channels()?;
        if ula_channels.len() > sensor.azimuth_fft_size {
            return Err(FrontendError::params(
                "azimuth_fft_size",
                format!("{} is smaller than the {}-element ULA", sensor.azimuth_fft_size, ula_channels.len()),
            ));
        }
        let overlap = if params.tdma_correction { array.overlap_pairs() } else { Vec::new() };
        let mut used: Vec<usize> = ula_channels.clone();
        for &(a, b) in &overlap {
            for v in [a, b] {
                if !used.contains(&v) {
                    used.push(v);
                }
            }
        }
        let index_of = |v: usize| used.iter().position(|&u| u == v).unwrap_or(0);
        let ula: Vec<usize> = ula_channels.iter().map(|&v| index_of(v)).collect();
        let ula_slot: Vec<usize> = ula_channels.iter().map(|&v| array.tx_slot_of(v)).collect();
        let pairs: Vec<(usize, usize)> = overlap.iter().map(|&(a, b)| (index_of(a), index_of(b))).collect();

        let mut planner = FftPlanner::<f32>::new();
        let range_fft = planner.plan_fft_forward(sensor.range_fft_size);
        let doppler_fft = planner.plan_fft_forward(sensor.doppler_fft_size);
        let azimuth_fft = planner.plan_fft_forward(sensor.azimuth_fft_size);

        let nr = sensor.range_fft_size as f64;
        let nd = sensor.doppler_fft_size as f64;
        let range_window =
            params.range_window.coefficients(sensor.samples_per_chirp).iter().map(|w| (w / nr) as f32).collect();
        let doppler_window =
            shifting_window(&params.doppler_window.coefficients(sensor.chirp_loops), sensor.doppler_fft_size, nd);
        let azimuth_window =
            shifting_window(&params.azimuth_window.coefficients(ula.len()), sensor.azimuth_fft_size, 1.0);

        let t_slots = sensor.tx_slots();
        let tdma = TdmaPlan::new(t_slots, sensor.doppler_fft_size, params.tdma_devkit_index_offset);
        let (r_bins, d_bins, _) = geometry.cube_shape();
        let c = used.len();
        let workers = rayon::current_num_threads().max(1);
        let zero = Complex32::new(0.0, 0.0);
        let doppler_pool = (0..workers)
            .map(|_| {
                Mutex::new(DopplerScratch {
                    lines: vec![zero; c * SAMPLE_BLOCK * sensor.doppler_fft_size],
                    fft: vec![zero; doppler_fft.get_inplace_scratch_len()],
                    window: vec![zero; sensor.chirp_loops],
                })
            })
            .collect();
        let range_pool = (0..workers)
            .map(|_| {
                Mutex::new(RangeScratch {
                    lines: vec![zero; c * sensor.range_fft_size],
                    fft: vec![zero; range_fft.get_inplace_scratch_len()],
                    overlap_sum: vec![zero; r_bins],
                    arg: vec![0.0; r_bins],
                    votes: vec![0; r_bins * t_slots],
                    table: vec![zero; t_slots * t_slots],
                    correction: vec![zero; t_slots * r_bins],
                    azimuth: vec![zero; AZ_ROWS * sensor.azimuth_fft_size],
                    azimuth_fft: vec![zero; azimuth_fft.get_inplace_scratch_len()],
                })
            })
            .collect();
        Ok(CascadeFrontend {
            doppler_spectra: vec![zero; d_bins * sensor.samples_per_chirp.div_ceil(SAMPLE_BLOCK) * c * SAMPLE_BLOCK],
            fold: Array2::zeros((r_bins, d_bins)),
            sensor,
            params,
            geometry,
            range_fft,
            doppler_fft,
            azimuth_fft,
            range_window,
            doppler_window,
            azimuth_window,
            used,
            ula,
            ula_slot,
            pairs,
            tdma,
            doppler_pool,
            range_pool,
        })
    }

    /// The sensor this chain was built for.
    pub fn sensor(&self) -> &SensorConfig {
        &self.sensor
    }
    /// The parameters.
    pub fn params(&self) -> &FrontendParams {
        &self.params
    }
    /// The TDMA hypothesis plan.
    pub fn tdma_plan(&self) -> &TdmaPlan {
        &self.tdma
    }
    /// Virtual channels that go through the range and Doppler FFTs (ULA first, in position
    /// order, then the overlap-pair channels outside it). Other channels do not affect the cube.
    pub fn processed_channels(&self) -> &[usize] {
        &self.used
    }

    /// The devkit's `dopplerFold` of the last processed frame, (R, D) int16: the 1-based
    /// unfolded Doppler index u = b + 1 + D·m selected by the TDMA test for range row r and
    /// shifted Doppler bin b (velocity (u − 1 − ⌊D/2⌋)·Δv, m/s, v > 0 receding). Without the
    /// TDMA correction u = b + 1.
    pub fn doppler_fold(&self) -> ArrayView2<'_, i16> {
        self.fold.view()
    }

    /// Process one frame into `out` and copy the Doppler fold into `fold_out` ((R, D)).
    pub fn process_with_fold(
        &mut self,
        adc: &AdcFrame,
        out: &mut RdaCube,
        fold_out: &mut Array2<i16>,
    ) -> Result<(), FrontendError> {
        if fold_out.dim() != self.fold.dim() {
            return Err(Error::shape(
                "Doppler-fold output (R, D)",
                format!("{:?}", self.fold.dim()),
                format!("{:?}", fold_out.dim()),
            )
            .into());
        }
        self.run(adc, out)?;
        fold_out.assign(&self.fold);
        Ok(())
    }

    /// Process one frame into `out` (the cube must have the geometry's shape).
    pub fn run(&mut self, adc: &AdcFrame, out: &mut RdaCube) -> Result<(), FrontendError> {
        adc.check_shape(&self.sensor)?;
        out.check_geometry(&self.geometry)?;
        let standard;
        let samples: &[Complex32] = match adc.data.as_slice() {
            Some(x) => x,
            None => {
                // Not C-contiguous (a transposed view the caller built): one copy, off the
                // normal path.
                standard = adc.data.as_standard_layout();
                standard.as_slice().unwrap_or(&[])
            }
        };
        if !self.doppler_stage(samples) {
            // Locate the first offender for the message (slow path, only on bad input).
            if let Some(((n, l, v), x)) = adc.data.indexed_iter().find(|(_, x)| !(x.re.is_finite() && x.im.is_finite()))
            {
                return Err(Error::NonFinite {
                    what: "ADC sample".into(),
                    location: format!("(sample {n}, loop {l}, channel {v})"),
                    value: if x.re.is_finite() { x.im as f64 } else { x.re as f64 },
                }
                .into());
            }
        }
        let mut fold = std::mem::take(&mut self.fold);
        self.range_stage(out, fold.as_slice_mut().unwrap_or(&mut []));
        self.fold = fold;
        Ok(())
    }

    /// Stage 1: windowed, scaled Doppler FFT of every used channel and sample. Returns false if
    /// a non-finite sample was seen.
    fn doppler_stage(&mut self, samples: &[Complex32]) -> bool {
        let n_samples = self.sensor.samples_per_chirp;
        debug_assert_eq!(
            self.doppler_spectra.len(),
            self.sensor.doppler_fft_size * n_samples.div_ceil(SAMPLE_BLOCK) * self.used.len() * SAMPLE_BLOCK
        );
        let spectra = SharedMut(self.doppler_spectra.as_mut_ptr());
        let this = &*self;
        let avx2 = has_avx2();
        (0..n_samples.div_ceil(SAMPLE_BLOCK))
            .into_par_iter()
            .map(|block| {
                let mut guard = lock(&this.doppler_pool);
                let sc = &mut *guard;
                #[cfg(target_arch = "x86_64")]
                if avx2 {
                    // SAFETY: the CPU supports AVX2 and FMA (checked above); `spectra` points to
                    // `doppler_spectra`, which outlives the iterator, and each block is handled
                    // by one task only.
                    return unsafe { this.doppler_block_avx2(block, samples, sc, &spectra) };
                }
                let _ = avx2;
                // SAFETY: as above.
                unsafe { this.doppler_block(block, samples, sc, &spectra) }
            })
            .reduce(|| true, |a, b| a & b)
    }

    /// [`doppler_block`](Self::doppler_block) compiled with AVX2 + FMA: the crate is built for
    /// baseline x86-64, and this lets the windowing and the transposes use wider vectors.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA; `spectra` as in `doppler_block`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn doppler_block_avx2(
        &self,
        block: usize,
        samples: &[Complex32],
        sc: &mut DopplerScratch,
        spectra: &SharedMut<Complex32>,
    ) -> bool {
        self.doppler_block(block, samples, sc, spectra)
    }

    /// Stage 1 for samples `block·8 .. block·8 + 8`: returns false if a non-finite sample was
    /// seen.
    ///
    /// # Safety
    /// `spectra` points to `doppler_spectra` (length D·⌈N/8⌉·C·8), which outlives the call;
    /// only the runs of this block's samples are written, and no other task handles this block.
    #[inline(always)]
    unsafe fn doppler_block(
        &self,
        block: usize,
        samples: &[Complex32],
        sc: &mut DopplerScratch,
        spectra: &SharedMut<Complex32>,
    ) -> bool {
        let (n_samples, n_loops, n_channels) =
            (self.sensor.samples_per_chirp, self.sensor.chirp_loops, self.sensor.virtual_channels());
        let nd = self.sensor.doppler_fft_size;
        let c_used = self.used.len();
        let n0 = block * SAMPLE_BLOCK;
        let n1 = (n0 + SAMPLE_BLOCK).min(n_samples);
        let DopplerScratch { lines, fft, window } = sc;
        let runs = n1 - n0;
        let mut finite = true;
        for n in n0..n1 {
            let k = n - n0;
            let slab = &samples[n * n_loops * n_channels..(n + 1) * n_loops * n_channels];
            let wr = self.range_window[n];
            for (w, &wd) in window.iter_mut().zip(&self.doppler_window) {
                *w = wd * wr;
            }
            // Blocked transpose (L × V slab → C lines): 8 loop rows stay in L1 while each line
            // receives a cache line of consecutive loops.
            const LB: usize = 8;
            for l0 in (0..n_loops).step_by(LB) {
                let l1 = (l0 + LB).min(n_loops);
                for (c, &v) in self.used.iter().enumerate() {
                    let line = (c * SAMPLE_BLOCK + k) * nd;
                    for (j, y) in lines[line + l0..line + l1].iter_mut().enumerate() {
                        let x = slab[(l0 + j) * n_channels + v];
                        finite &= x.re.is_finite() & x.im.is_finite();
                        *y = x * window[l0 + j];
                    }
                }
            }
            if n_loops < nd {
                for c in 0..c_used {
                    let line = (c * SAMPLE_BLOCK + k) * nd;
                    lines[line + n_loops..line + nd].fill(Complex32::new(0.0, 0.0));
                }
            }
        }
        // Lines are [c][k][l]: each channel's `runs` lines are contiguous.
        for c in 0..c_used {
            let first = c * SAMPLE_BLOCK * nd;
            self.doppler_fft.process_with_scratch(&mut lines[first..first + runs * nd], fft);
        }
        // Transpose [c][k][d] → [d][block][c][k]: per Doppler bin one contiguous run of C·8
        // values, a few bins at a time so that the lines' cache lines are reused from L1.
        let n_blocks = n_samples.div_ceil(SAMPLE_BLOCK);
        const DB: usize = 8;
        for d0 in (0..nd).step_by(DB) {
            for d in d0..(d0 + DB).min(nd) {
                let base = (d * n_blocks + block) * c_used * SAMPLE_BLOCK;
                // SAFETY: base + C·8 ≤ D·B·C·8, and the runs of distinct (d, block) are
                // disjoint (caller's contract: one task per block).
                let dst = unsafe { std::slice::from_raw_parts_mut(spectra.get().add(base), c_used * SAMPLE_BLOCK) };
                for (c, run) in dst.chunks_exact_mut(SAMPLE_BLOCK).enumerate() {
                    let first = c * SAMPLE_BLOCK * nd + d;
                    for (k, y) in run[..runs].iter_mut().enumerate() {
                        *y = lines[first + k * nd];
                    }
                }
            }
        }
        finite
    }

    /// Stage 2: range FFT, TDMA correction, azimuth FFT, magnitude, per Doppler bin.
    fn range_stage(&self, out: &mut RdaCube, fold: &mut [i16]) {
        let (r_bins, d_bins, a_bins) = self.geometry.cube_shape();
        debug_assert_eq!(out.as_slice().len(), r_bins * d_bins * a_bins);
        debug_assert_eq!(fold.len(), r_bins * d_bins);
        let out = SharedMut(out.as_slice_mut().as_mut_ptr());
        let fold = SharedMut(fold.as_mut_ptr());
        let avx2 = has_avx2();
        (0..d_bins).into_par_iter().for_each(|b0| {
            let mut guard = lock(&self.range_pool);
            let sc = &mut *guard;
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                // SAFETY: the CPU supports AVX2 and FMA (checked above); `out` and `fold` point
                // to buffers of the geometry's shape that outlive the iterator, and each
                // Doppler bin is handled by one task only.
                unsafe { self.range_bin_avx2(b0, sc, &out, &fold) };
                return;
            }
            let _ = avx2;
            // SAFETY: as above.
            unsafe { self.range_bin::<false>(b0, sc, &out, &fold) };
        });
    }

    /// [`range_bin`](Self::range_bin) compiled with AVX2 + FMA, with the intrinsic magnitude
    /// kernel and its non-temporal stores (same arithmetic up to FMA rounding).
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA; `out` and `fold` as in `range_bin`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn range_bin_avx2(&self, b0: usize, sc: &mut RangeScratch, out: &SharedMut<f32>, fold: &SharedMut<i16>) {
        self.range_bin::<true>(b0, sc, out, fold)
    }

    /// Stage 2 for shifted Doppler bin `b0`: range FFT, TDMA, azimuth FFT, magnitude. `AVX2`
    /// selects the intrinsic magnitude kernel (only `range_bin_avx2` sets it).
    ///
    /// # Safety
    /// `out` points to the (R, D, A) cube and `fold` to the (R, D) fold, both outliving the
    /// call; only the cells of Doppler bin `b0` are written, and no other task handles `b0`.
    #[inline(always)]
    unsafe fn range_bin<const AVX2: bool>(
        &self,
        b0: usize,
        sc: &mut RangeScratch,
        out: &SharedMut<f32>,
        fold: &SharedMut<i16>,
    ) {
        let s = &self.sensor;
        let (r_bins, d_bins, a_bins) = self.geometry.cube_shape();
        let (n_samples, nr, na) = (s.samples_per_chirp, s.range_fft_size, s.azimuth_fft_size);
        let (r_start, a_start) = (s.range_crop.start, s.azimuth_crop.start);
        let t_slots = s.tx_slots();
        let c_used = self.used.len();
        let tdma_on = self.params.tdma_correction;
        let RangeScratch { lines, fft, overlap_sum, arg, votes, table, correction, azimuth, azimuth_fft } = sc;

        // Range FFTs of the bin's C lines, zero padded to N_r.
        let n_blocks = n_samples.div_ceil(SAMPLE_BLOCK);
        let run = c_used * SAMPLE_BLOCK;
        let block = &self.doppler_spectra[b0 * n_blocks * run..(b0 + 1) * n_blocks * run];
        let lines = &mut lines[..c_used * nr];
        for (c, line) in lines.chunks_exact_mut(nr).enumerate() {
            for (nb, dst) in line[..n_samples].chunks_mut(SAMPLE_BLOCK).enumerate() {
                let src = &block[nb * run + c * SAMPLE_BLOCK..nb * run + c * SAMPLE_BLOCK + dst.len()];
                dst.copy_from_slice(src);
            }
            line[n_samples..].fill(Complex32::new(0.0, 0.0));
        }
        self.range_fft.process_with_scratch(lines, fft);
        let row = |c: usize| c * nr + r_start..c * nr + r_start + r_bins;

        // TDMA: majority vote per range row, then the chosen correction per (slot, row).
        let fold_at = |r: usize| {
            // SAFETY: r < R, so r·D + b0 is inside the (R, D) fold; cell (r, b0) belongs to
            // this task (caller's contract).
            unsafe { &mut *fold.get().add(r * d_bins + b0) }
        };
        if tdma_on {
            let (overlap_sum, arg, votes) =
                (&mut overlap_sum[..r_bins], &mut arg[..r_bins], &mut votes[..r_bins * t_slots]);
            overlap_sum.fill(Complex32::new(0.0, 0.0));
            votes.fill(0);
            for &(a, b) in &self.pairs {
                for ((acc, x), y) in overlap_sum.iter_mut().zip(&lines[row(a)]).zip(&lines[row(b)]) {
                    *acc += x * y.conj();
                }
                self.tdma.vote(b0, overlap_sum, votes, arg);
            }
            for h in 0..t_slots {
                let step = self.tdma.phase_step(b0, h);
                let (sin, cos) = (-step).sin_cos();
                let rot = num_complex::Complex64::new(cos, sin);
                let mut acc = num_complex::Complex64::new(1.0, 0.0);
                for slot in 0..t_slots {
                    table[h * t_slots + slot] = Complex32::new(acc.re as f32, acc.im as f32);
                    acc *= rot;
                }
            }
            for r in 0..r_bins {
                let v = &votes[r * t_slots..(r + 1) * t_slots];
                // Most votes; the first (smallest h) on ties, as MATLAB's `mode`.
                let mut best = 0;
                for h in 1..t_slots {
                    if v[h] > v[best] {
                        best = h;
                    }
                }
                *fold_at(r) = self.tdma.unfolded_index(b0, best) as i16;
                for slot in 0..t_slots {
                    correction[slot * r_bins + r] = table[best * t_slots + slot];
                }
            }
        } else {
            for r in 0..r_bins {
                *fold_at(r) = (b0 + 1) as i16;
            }
        }

        // Correct and window the ULA lines in place, along range (contiguous, so it
        // vectorises; the overlap-pair test above has already read the raw data).
        for (e, (&c, &slot)) in self.ula.iter().zip(&self.ula_slot).enumerate() {
            let w = self.azimuth_window[e];
            let line = &mut lines[row(c)];
            if tdma_on {
                for (x, &k) in line.iter_mut().zip(&correction[slot * r_bins..(slot + 1) * r_bins]) {
                    *x = *x * k * w;
                }
            } else {
                for x in line.iter_mut() {
                    *x *= w;
                }
            }
        }

        // Azimuth FFTs, a batch of range rows at a time: transpose into [row][element] (each
        // element's read is one cache line), zero pad, FFT, |·| of the crop into the cube.
        let e_count = self.ula.len();
        for r0 in (0..r_bins).step_by(AZ_ROWS) {
            let rows = (r_bins - r0).min(AZ_ROWS);
            let az = &mut azimuth[..rows * na];
            for (e, &c) in self.ula.iter().enumerate() {
                let start = c * nr + r_start + r0;
                for (k, &x) in lines[start..start + rows].iter().enumerate() {
                    az[k * na + e] = x;
                }
            }
            if e_count < na {
                for line in az.chunks_exact_mut(na) {
                    line[e_count..].fill(Complex32::new(0.0, 0.0));
                }
            }
            self.azimuth_fft.process_with_scratch(az, azimuth_fft);
            for (k, spectrum) in az.chunks_exact(na).enumerate() {
                let src = &spectrum[a_start..a_start + a_bins];
                // SAFETY: ((r0 + k)·D + b0)·A + A ≤ R·D·A, and the cells of (r, b0) belong to
                // this task (caller's contract).
                let dst =
                    unsafe { std::slice::from_raw_parts_mut(out.get().add(((r0 + k) * d_bins + b0) * a_bins), a_bins) };
                #[cfg(target_arch = "x86_64")]
                if AVX2 {
                    // SAFETY: AVX2 is only set by `range_bin_avx2`, which requires the feature.
                    unsafe { magnitudes_avx2(dst, src) };
                    continue;
                }
                magnitudes(dst, src);
            }
        }
        // Order the non-temporal stores of `magnitudes_avx2` before the task ends.
        #[cfg(target_arch = "x86_64")]
        if AVX2 {
            // SAFETY: SSE is part of x86-64.
            unsafe { std::arch::x86_64::_mm_sfence() };
        }
    }
}

impl RadarFrontend for CascadeFrontend {
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn process(&mut self, adc: &AdcFrame, out: &mut RdaCube) -> radar_ogm::Result<()> {
        self.run(adc, out).map_err(Into::into)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_atan2_is_accurate_everywhere() {
        let mut worst = 0.0f64;
        for k in 0..100_000 {
            let a = k as f64 * 2.0 * PI / 100_000.0 - PI;
            for r in [1e-20f64, 1e-3, 1.0, 1e6] {
                let (y, x) = ((r * a.sin()) as f32, (r * a.cos()) as f32);
                let exact = (y as f64).atan2(x as f64);
                let mut d = (fast_atan2(y, x) as f64 - exact).abs();
                d = d.min((d - 2.0 * PI).abs());
                worst = worst.max(d);
            }
        }
        assert!(worst < 2e-5, "worst error {worst:e}");
        assert_eq!(fast_atan2(0.0, 0.0), 0.0);
    }
}
