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

/// Index of the unshifted FFT bin that `fftshift` moves to position `j` (numpy's convention,
/// zero frequency at ⌊n/2⌋).
#[inline]
fn unshift(j: usize, n: usize) -> usize {
    (j + n - n / 2) % n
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
        TdmaPlan { tx_slots, doppler_bins, fold_min, base_phase, offset }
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
        let t = self.tx_slots as f64;
        let angle = (sum.im as f64).atan2(sum.re as f64) + self.base_phase[b0];
        let k = (-angle * t / (2.0 * PI)).round() as i64;
        k.rem_euclid(self.tx_slots as i64) as usize
    }
}

/// Per-worker scratch of the range stage.
struct RangeScratch {
    lines: Vec<Complex32>,
    fft: Vec<Complex32>,
}

/// Per-worker scratch of the fused Doppler / TDMA / azimuth stage.
struct TileScratch {
    /// [r][c][d] range–Doppler spectra of the tile (Doppler unshifted).
    doppler: Vec<Complex32>,
    doppler_fft: Vec<Complex32>,
    /// [d][element] azimuth lines.
    azimuth: Vec<Complex32>,
    azimuth_fft: Vec<Complex32>,
    /// Cumulative overlap sums per (shifted) Doppler bin.
    overlap_sum: Vec<Complex32>,
    /// Votes [d][h].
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
    /// w_d[l] / N_doppler, length chirp_loops.
    doppler_window: Vec<f32>,
    /// w_az[e], length ULA.
    azimuth_window: Vec<f32>,
    /// Channel ids that go through the range and Doppler FFTs.
    used: Vec<usize>,
    /// ULA element e → index into `used`, in position order.
    ula: Vec<usize>,
    /// ULA element e → its TX slot.
    ula_slot: Vec<usize>,
    /// Overlap pairs (slot k, slot k+1) as indices into `used`.
    pairs: Vec<(usize, usize)>,
    tdma: TdmaPlan,
    /// [loop][c][range row] range spectra (cropped, scaled).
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
            params.doppler_window.coefficients(sensor.chirp_loops).iter().map(|w| (w / nd) as f32).collect();
        let azimuth_window = params.azimuth_window.coefficients(ula.len()).iter().map(|&w| w as f32).collect();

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
                    correction: vec![Complex32::new(1.0, 0.0); sensor.doppler_fft_size * sensor.tx_slots()],
                })
            })
            .collect();
        Ok(CascadeFrontend {
            range_spectra: vec![zero; sensor.chirp_loops * c * r_bins],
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
        let s = &self.sensor;
        let expected = (s.samples_per_chirp, s.chirp_loops, s.virtual_channels());
        if adc.dim() != expected {
            let (n, l, v) = adc.dim();
            let axis = if n != expected.0 {
                "sample count"
            } else if l != expected.1 {
                "chirp-loop count"
            } else {
                "virtual-channel count"
            };
            return Err(Error::shape(
                format!("ADC frame for sensor `{}` ({axis})", s.name),
                format!("{expected:?} (samples, loops, channels)"),
                format!("({n}, {l}, {v})"),
            )
            .into());
        }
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
        self.range_spectra
            .par_chunks_mut(c_used * crop.len)
            .enumerate()
            .map(|(l, dst)| {
                let mut guard = lock(pool);
                let RangeScratch { lines, fft: fft_scratch } = &mut *guard;
                let mut finite = true;
                for n in 0..n_samples {
                    let row = &samples[(n * n_loops + l) * n_channels..(n * n_loops + l + 1) * n_channels];
                    let w = window[n];
                    for (c, &v) in used.iter().enumerate() {
                        let x = row[v];
                        finite &= x.re.is_finite() & x.im.is_finite();
                        lines[c * nr + n] = x * w;
                    }
                }
                for c in 0..c_used {
                    lines[c * nr + n_samples..(c + 1) * nr].fill(Complex32::new(0.0, 0.0));
                }
                fft.process_with_scratch(lines, fft_scratch);
                for c in 0..c_used {
                    dst[c * crop.len..(c + 1) * crop.len]
                        .copy_from_slice(&lines[c * nr + crop.start..c * nr + crop.start + crop.len]);
                }
                finite
            })
            .reduce(|| true, |a, b| a & b)
    }

    /// Stage 2: Doppler FFT, TDMA correction, azimuth FFT, magnitude, per range tile.
    fn tile_stage(&self, out: &mut RdaCube, fold_slice: &mut [i16]) {
        let s = &self.sensor;
        let (r_bins, d_bins, a_bins) = self.geometry.cube_shape();
        let (n_loops, nd, na) = (s.chirp_loops, s.doppler_fft_size, s.azimuth_fft_size);
        let t_slots = s.tx_slots();
        let az_crop = s.azimuth_crop;
        let c_used = self.used.len();
        let tdma_on = self.params.tdma_correction;
        let this = self;
        let spectra = &this.range_spectra;
        let out_slice = out.as_slice_mut();
        out_slice
            .par_chunks_mut(RANGE_TILE * d_bins * a_bins)
            .zip(fold_slice.par_chunks_mut(RANGE_TILE * d_bins))
            .enumerate()
            .for_each(|(tile, (out_tile, fold_tile))| {
                let r0 = tile * RANGE_TILE;
                let rows = (r_bins - r0).min(RANGE_TILE);
                let mut guard = lock(&this.tile_pool);
                let sc = &mut *guard;
                // Gather [r][c][loop] with the scaled Doppler window, zero padded to nd.
                for l in 0..n_loops {
                    let w = this.doppler_window[l];
                    for c in 0..c_used {
                        let src = &spectra[(l * c_used + c) * r_bins + r0..(l * c_used + c) * r_bins + r0 + rows];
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
                        this.tdma_row(rd, &mut sc.overlap_sum, &mut sc.votes, &mut sc.correction, fold_row);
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
                            for b0 in 0..nd {
                                sc.azimuth[b0 * na + e] =
                                    line[unshift(b0, nd)] * (sc.correction[b0 * t_slots + slot] * w);
                            }
                        } else {
                            for b0 in 0..nd {
                                sc.azimuth[b0 * na + e] = line[unshift(b0, nd)] * w;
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
                        for (a, o) in dst.iter_mut().enumerate() {
                            *o = spectrum[unshift(a + az_crop.start, na)].norm();
                        }
                    }
                }
            });
    }

    /// TDMA hypothesis test and correction factors for one range row.
    ///
    /// `rd` is [c][unshifted Doppler]; writes `correction[b0][slot] = e^{−j·slot·Δφ(b0, h*)}`
    /// and the devkit Doppler fold per shifted bin.
    fn tdma_row(
        &self,
        rd: &[Complex32],
        overlap_sum: &mut [Complex32],
        votes: &mut [u16],
        correction: &mut [Complex32],
        fold_row: &mut [i16],
    ) {
        let nd = self.sensor.doppler_fft_size;
        let t_slots = self.sensor.tx_slots();
        overlap_sum.fill(Complex32::new(0.0, 0.0));
        votes.fill(0);
        for &(a, b) in &self.pairs {
            let (la, lb) = (&rd[a * nd..(a + 1) * nd], &rd[b * nd..(b + 1) * nd]);
            for b0 in 0..nd {
                let k = unshift(b0, nd);
                overlap_sum[b0] += la[k] * lb[k].conj();
                let h = self.tdma.nearest_hypothesis(overlap_sum[b0], b0);
                votes[b0 * t_slots + h] += 1;
            }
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
