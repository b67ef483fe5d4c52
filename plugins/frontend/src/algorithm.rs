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
//! 1. **Range** (parallel over loops): for loop l, gather the (N × C) slab, window (w_r/N_r,
//!    the 1/N_r scaling folded into the window), zero pad to N_r, C FFTs in one call, keep the
//!    range crop → `range_spectra[l][c][r]` (contiguous per loop, so each task owns a chunk).
//! 2. **Doppler, TDMA, azimuth** (parallel over tiles of a few range bins, fused so the
//!    range–Doppler data never round-trip through memory): gather
//!    `range_spectra[·][c][r0..r0+T]` (a cache line per loop and channel) into
//!    `tile[r][c][loop]`, window (w_d/N_d), Doppler FFTs, then per range bin the TDMA
//!    hypothesis test (vectorised over Doppler), the corrected and windowed ULA lines
//!    `az[d][element]`, D azimuth FFTs in one call, fftshift + crop + |·| straight into the
//!    caller's cube row `out[r][d][·]` and the Doppler-fold row `fold[r][·]`.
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

/// Range bins per stage-2 task: small enough that the tile's range–Doppler data
/// (T·C·D complex, ~480 KiB for RaDelft) stay in L2, large enough that the gather from
/// `range_spectra` reads whole cache lines.
const RANGE_TILE: usize = 4;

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
    /// One step of the majority vote for every Doppler bin of a row: `sums[b0]` is the
    /// cumulative overlap sum Σ_{p≤n} x_A·conj(x_B) at shifted bin b0; adds one vote to the
    /// nearest hypothesis (as [`nearest_hypothesis`](Self::nearest_hypothesis)) in
    /// `votes[b0·T + h]`. `arg` is scratch of length D. The first loop is branch-free and
    /// vectorises; the exact atan2 runs only within 1e-3 of a half-way point.
    #[inline(always)]
    pub fn vote(&self, sums: &[Complex32], votes: &mut [u16], arg: &mut [f32]) {
        let t = self.tx_slots;
        let scale = -(t as f32) / std::f32::consts::TAU;
        for ((a, s), base) in arg.iter_mut().zip(sums).zip(&self.vote_base) {
            *a = fast_atan2(s.im, s.re) * scale + base;
        }
        for (b0, (&a, s)) in arg.iter().zip(sums).enumerate() {
            let mut k = a as usize;
            let frac = a - k as f32;
            if !(1e-3..=1.0 - 1e-3).contains(&frac) {
                let exact = ((s.im as f64).atan2(s.re as f64) + self.base_phase[b0]) * (-(t as f64) / (2.0 * PI))
                    + t as f64
                    + 2.5;
                k = exact.floor().max(0.0) as usize;
            }
            let h = self.residue[k.min(self.residue.len() - 1)];
            votes[b0 * t + h] += 1;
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

/// A raw pointer shared by the range-stage tasks, each writing its own disjoint runs.
struct SharedMut(*mut Complex32);
// SAFETY: only used for writes to disjoint regions (see `range_stage`).
unsafe impl Sync for SharedMut {}
impl SharedMut {
    fn get(&self) -> *mut Complex32 {
        self.0
    }
}

/// Per-worker scratch of the range stage.
struct RangeScratch {
    lines: Vec<Complex32>,
    fft: Vec<Complex32>,
}

/// Per-worker scratch of the fused Doppler / TDMA / azimuth stage.
struct TileScratch {
    /// [r][c][d] range–Doppler spectra of the tile (Doppler already fftshifted).
    doppler: Vec<Complex32>,
    doppler_fft: Vec<Complex32>,
    /// [d][element] azimuth lines.
    azimuth: Vec<Complex32>,
    azimuth_fft: Vec<Complex32>,
    /// Cumulative overlap sums per (shifted) Doppler bin.
    overlap_sum: Vec<Complex32>,
    /// Votes [d][h].
    /// Per-bin rounding argument of the hypothesis search.
    hypothesis: Vec<f32>,
    votes: Vec<u16>,
    /// Phase correction [d][slot].
    correction: Vec<Complex32>,
}

/// The TI MMWCAS cascade chain (RaDelft devkit) as a [`RadarFrontend`].
///
/// Steps (radelft.md §3–§4): symmetric Hann and N_range-point range FFT scaled 1/N_range;
/// Hann and N_doppler-point Doppler FFT scaled 1/N_doppler, fftshift (zero Doppler at ⌊D/2⌋);
/// range crop; TDMA motion-induced phase correction (see [`TdmaPlan`]; one hypothesis per
/// range–Doppler cell chosen by a majority vote over the cumulative subsets of the overlap
/// pairs, tested on uncorrected data; TX slot t is multiplied by e^{−j·t·Δφ}); the azimuth-only
/// ULA in position order, Hann, N_az-point FFT (unscaled), fftshift, azimuth crop; magnitude.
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
    /// Range spectra (cropped, scaled), tile-major: [range tile][loop][c][row in tile], so
    /// that each stage-2 task reads one contiguous block.
    range_spectra: Vec<Complex32>,
    /// (R, D) devkit `dopplerFold` of the last frame.
    fold: Array2<i16>,
    range_pool: Vec<Mutex<RangeScratch>>,
    tile_pool: Vec<Mutex<TileScratch>>,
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

impl CascadeFrontend {
    /// Build the chain for a sensor: validates the config (crops within the FFT sizes, a
    /// gap-free azimuth ULA, …) and the parameters, plans the FFTs and allocates every buffer.
    pub fn new(sensor: SensorConfig, params: FrontendParams) -> Result<Self, FrontendError> {
        let geometry = sensor.geometry()?;
        params.check(&sensor)?;
        let array = &sensor.virtual_array;
        let ula_channels = array.azimuth_only_channels()?;
        if ula_channels.len() > sensor.azimuth_fft_size {
            return Err(FrontendError::config(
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

        let tdma = TdmaPlan::new(sensor.tx_slots(), sensor.doppler_fft_size, params.tdma_devkit_index_offset);
        let (r_bins, d_bins, _) = geometry.cube_shape();
        let c = used.len();
        let workers = rayon::current_num_threads().max(1);
        let zero = Complex32::new(0.0, 0.0);
        let range_pool = (0..workers)
            .map(|_| {
                Mutex::new(RangeScratch {
                    lines: vec![zero; c * sensor.range_fft_size],
                    fft: vec![zero; range_fft.get_inplace_scratch_len()],
                })
            })
            .collect();
        let tile_pool = (0..workers)
            .map(|_| {
                Mutex::new(TileScratch {
                    doppler: vec![zero; RANGE_TILE * c * sensor.doppler_fft_size],
                    doppler_fft: vec![zero; doppler_fft.get_inplace_scratch_len()],
                    azimuth: vec![zero; sensor.doppler_fft_size * sensor.azimuth_fft_size],
                    azimuth_fft: vec![zero; azimuth_fft.get_inplace_scratch_len()],
                    overlap_sum: vec![zero; sensor.doppler_fft_size],
                    votes: vec![0; sensor.doppler_fft_size * sensor.tx_slots()],
                    hypothesis: vec![0.0; sensor.doppler_fft_size],
                    correction: vec![Complex32::new(1.0, 0.0); sensor.doppler_fft_size * sensor.tx_slots()],
                })
            })
            .collect();
        Ok(CascadeFrontend {
            range_spectra: vec![zero; r_bins.div_ceil(RANGE_TILE) * RANGE_TILE * sensor.chirp_loops * c],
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
            range_pool,
            tile_pool,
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
        if !self.range_stage(samples) {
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
        self.tile_stage(out, fold.as_slice_mut().unwrap_or(&mut []));
        self.fold = fold;
        Ok(())
    }

    /// Stage 1: windowed, scaled range FFT of every used channel, cropped. Returns false if a
    /// non-finite sample was seen.
    fn range_stage(&mut self, samples: &[Complex32]) -> bool {
        let (n_samples, n_loops, n_channels) =
            (self.sensor.samples_per_chirp, self.sensor.chirp_loops, self.sensor.virtual_channels());
        let nr = self.sensor.range_fft_size;
        let crop = self.sensor.range_crop;
        let c_used = self.used.len();
        let (used, window, fft, pool) = (&self.used, &self.range_window, &self.range_fft, &self.range_pool);
        let n_tiles = crop.len.div_ceil(RANGE_TILE);
        debug_assert_eq!(self.range_spectra.len(), n_tiles * n_loops * c_used * RANGE_TILE);
        let spectra = SharedMut(self.range_spectra.as_mut_ptr());
        let spectra = &spectra;
        (0..n_loops)
            .into_par_iter()
            .map(|l| {
                let mut guard = lock(pool);
                let RangeScratch { lines, fft: fft_scratch } = &mut *guard;
                let mut finite = true;
                // Blocked transpose (N × C slab → C lines): a block of sample rows stays in L1
                // while each line receives a run of consecutive samples.
                const BLOCK: usize = 16;
                for n0 in (0..n_samples).step_by(BLOCK) {
                    let n1 = (n0 + BLOCK).min(n_samples);
                    for (c, &v) in used.iter().enumerate() {
                        let line = &mut lines[c * nr + n0..c * nr + n1];
                        for (k, y) in line.iter_mut().enumerate() {
                            let n = n0 + k;
                            let x = samples[(n * n_loops + l) * n_channels + v];
                            finite &= x.re.is_finite() & x.im.is_finite();
                            *y = x * window[n];
                        }
                    }
                }
                for c in 0..c_used {
                    lines[c * nr + n_samples..(c + 1) * nr].fill(Complex32::new(0.0, 0.0));
                }
                fft.process_with_scratch(lines, fft_scratch);
                // Scatter the cropped spectra into the tile-major layout: tile t, loop l is
                // one contiguous run of C·RANGE_TILE values.
                for t in 0..n_tiles {
                    let r0 = t * RANGE_TILE;
                    let rows = (crop.len - r0).min(RANGE_TILE);
                    let base = (t * n_loops + l) * c_used * RANGE_TILE;
                    // SAFETY: the runs for distinct (t, l) are disjoint and lie inside the
                    // buffer (len n_tiles·L·C·RANGE_TILE); loop l is handled by this task only,
                    // and the buffer outlives the parallel iterator.
                    let dst = unsafe { std::slice::from_raw_parts_mut(spectra.get().add(base), c_used * RANGE_TILE) };
                    for c in 0..c_used {
                        let src = &lines[c * nr + crop.start + r0..c * nr + crop.start + r0 + rows];
                        dst[c * RANGE_TILE..c * RANGE_TILE + rows].copy_from_slice(src);
                    }
                }
                finite
            })
            .reduce(|| true, |a, b| a & b)
    }

    /// Stage 2: Doppler FFT, TDMA correction, azimuth FFT, magnitude, per range tile.
    fn tile_stage(&self, out: &mut RdaCube, fold_slice: &mut [i16]) {
        let (_, d_bins, a_bins) = self.geometry.cube_shape();
        #[cfg(target_arch = "x86_64")]
        let avx2 = std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
        out.as_slice_mut()
            .par_chunks_mut(RANGE_TILE * d_bins * a_bins)
            .zip(fold_slice.par_chunks_mut(RANGE_TILE * d_bins))
            .enumerate()
            .for_each(|(tile, (out_tile, fold_tile))| {
                let mut guard = lock(&self.tile_pool);
                let sc = &mut *guard;
                #[cfg(target_arch = "x86_64")]
                if avx2 {
                    // SAFETY: the CPU supports AVX2 and FMA (checked above).
                    unsafe { self.tile_avx2(tile, out_tile, fold_tile, sc) };
                    return;
                }
                self.tile(tile, out_tile, fold_tile, sc);
            });
    }

    /// [`tile`](Self::tile) compiled with AVX2 + FMA: the crate is built for baseline x86-64,
    /// and this lets the gathers, the TDMA vote and the magnitudes use wider vectors (about
    /// 10 % less CPU per RaDelft frame). Same arithmetic up to FMA rounding.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn tile_avx2(&self, tile: usize, out_tile: &mut [f32], fold_tile: &mut [i16], sc: &mut TileScratch) {
        self.tile(tile, out_tile, fold_tile, sc)
    }

    /// Stage 2 for one range tile: Doppler FFT, TDMA, azimuth FFT, magnitude.
    #[inline(always)]
    fn tile(&self, tile: usize, out_tile: &mut [f32], fold_tile: &mut [i16], sc: &mut TileScratch) {
        let this = self;
        let s = &self.sensor;
        let (r_bins, d_bins, a_bins) = self.geometry.cube_shape();
        let (n_loops, nd, na) = (s.chirp_loops, s.doppler_fft_size, s.azimuth_fft_size);
        let t_slots = s.tx_slots();
        let c_used = self.used.len();
        let tdma_on = self.params.tdma_correction;
        let spectra = &self.range_spectra;
        let r0 = tile * RANGE_TILE;
        let rows = (r_bins - r0).min(RANGE_TILE);
        // Gather [r][c][loop] with the scaled Doppler window, zero padded to nd.
        let block = &spectra[tile * n_loops * c_used * RANGE_TILE..(tile + 1) * n_loops * c_used * RANGE_TILE];
        for l in 0..n_loops {
            let w = this.doppler_window[l];
            for c in 0..c_used {
                let src = &block[(l * c_used + c) * RANGE_TILE..(l * c_used + c) * RANGE_TILE + rows];
                for (ri, &x) in src.iter().enumerate() {
                    sc.doppler[(ri * c_used + c) * nd + l] = x * w;
                }
            }
        }
        let lines = &mut sc.doppler[..rows * c_used * nd];
        if n_loops < nd {
            for line in lines.chunks_exact_mut(nd) {
                line[n_loops..].fill(Complex32::new(0.0, 0.0));
            }
        }
        this.doppler_fft.process_with_scratch(lines, &mut sc.doppler_fft);

        for ri in 0..rows {
            let rd = &sc.doppler[ri * c_used * nd..(ri + 1) * c_used * nd];
            let fold_row = &mut fold_tile[ri * d_bins..(ri + 1) * d_bins];
            if tdma_on {
                this.tdma_row(rd, &mut sc.overlap_sum, &mut sc.votes, &mut sc.hypothesis, &mut sc.correction, fold_row);
            } else {
                for (b0, f) in fold_row.iter_mut().enumerate() {
                    *f = (b0 + 1) as i16;
                }
            }
            // Corrected, windowed ULA lines [d][e].
            let e_count = this.ula.len();
            for (e, (&c, &slot)) in this.ula.iter().zip(&this.ula_slot).enumerate() {
                let line = &rd[c * nd..(c + 1) * nd];
                let w = this.azimuth_window[e];
                if tdma_on {
                    for (b0, &x) in line.iter().enumerate() {
                        sc.azimuth[b0 * na + e] = x * (sc.correction[b0 * t_slots + slot] * w);
                    }
                } else {
                    for (b0, &x) in line.iter().enumerate() {
                        sc.azimuth[b0 * na + e] = x * w;
                    }
                }
            }
            if e_count < na {
                for line in sc.azimuth.chunks_exact_mut(na) {
                    line[e_count..].fill(Complex32::new(0.0, 0.0));
                }
            }
            this.azimuth_fft.process_with_scratch(&mut sc.azimuth, &mut sc.azimuth_fft);
            let out_row = &mut out_tile[ri * d_bins * a_bins..(ri + 1) * d_bins * a_bins];
            for b0 in 0..d_bins {
                let spectrum = &sc.azimuth[b0 * na..(b0 + 1) * na];
                let dst = &mut out_row[b0 * a_bins..(b0 + 1) * a_bins];
                // sqrt(re² + im²), not `norm()` (libm hypot is several times slower; the
                // magnitudes are far from f32 overflow).
                let start = this.sensor.azimuth_crop.start;
                for (o, x) in dst.iter_mut().zip(&spectrum[start..start + a_bins]) {
                    *o = (x.re * x.re + x.im * x.im).sqrt();
                }
            }
        }
    }

    /// TDMA hypothesis test and correction factors for one range row.
    ///
    /// `rd` is [c][Doppler FFT output]; writes `correction[b0][slot] = e^{−j·slot·Δφ(b0, h*)}`
    /// and the devkit Doppler fold per shifted bin.
    #[inline(always)]
    fn tdma_row(
        &self,
        rd: &[Complex32],
        overlap_sum: &mut [Complex32],
        votes: &mut [u16],
        hypothesis: &mut [f32],
        correction: &mut [Complex32],
        fold_row: &mut [i16],
    ) {
        let nd = self.sensor.doppler_fft_size;
        let t_slots = self.sensor.tx_slots();
        overlap_sum.fill(Complex32::new(0.0, 0.0));
        votes.fill(0);
        for &(a, b) in &self.pairs {
            let (la, lb) = (&rd[a * nd..(a + 1) * nd], &rd[b * nd..(b + 1) * nd]);
            for ((acc, x), y) in overlap_sum.iter_mut().zip(la).zip(lb) {
                *acc += x * y.conj();
            }
            self.tdma.vote(overlap_sum, votes, hypothesis);
        }
        for b0 in 0..nd {
            let v = &votes[b0 * t_slots..(b0 + 1) * t_slots];
            // Most votes; the first (smallest h) on ties, as MATLAB's `mode`.
            let mut best = 0;
            for h in 1..t_slots {
                if v[h] > v[best] {
                    best = h;
                }
            }
            fold_row[b0] = self.tdma.unfolded_index(b0, best) as i16;
            let step = self.tdma.phase_step(b0, best);
            let (sin, cos) = (-step).sin_cos();
            let rot = num_complex::Complex64::new(cos, sin);
            let mut acc = num_complex::Complex64::new(1.0, 0.0);
            for slot in 0..t_slots {
                correction[b0 * t_slots + slot] = Complex32::new(acc.re as f32, acc.im as f32);
                acc *= rot;
            }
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
