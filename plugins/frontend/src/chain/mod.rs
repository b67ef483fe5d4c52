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
//!
//! # Files
//!
//! This module plans the chain (channel lists, FFT plans, windows, buffers) and holds its
//! public API; `stages.rs` runs the two stages. The TDMA hypothesis plan, vote and correction
//! table are in `tdma.rs`, the magnitude and atan2 kernels (scalar and AVX2) in `simd.rs`, and
//! the fftshift-folding windows in `window.rs`.

mod stages;

use std::sync::{Arc, Mutex};

use ndarray::{Array2, ArrayView2};
use num_complex::Complex32;
use rustfft::{Fft, FftPlanner};

use radar_ogm::{AdcFrame, Error, PolarGeometry, RadarFrontend, RdaCube, SensorConfig};

use crate::error::FrontendError;
use crate::params::FrontendParams;
use crate::tdma::TdmaPlan;
use crate::window::shifting_window;

/// Samples per stage-1 task: one cache line of each (d, c) run of `doppler_spectra`.
const SAMPLE_BLOCK: usize = 8;
/// Range rows per azimuth batch in stage 2: the batch's lines (8 × N_az complex) stay in L1,
/// and each ULA element's read during the transpose is one cache line.
const AZ_ROWS: usize = 8;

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
/// (The two first FFTs commute; they run Doppler first, see the data-flow notes in
/// `src/chain/mod.rs`.)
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
            // Locate the first offender among the used channels for the message (slow path, only
            // on bad input); unused channels are never read, so they cannot be at fault.
            if let Some((at, x)) = adc
                .data
                .indexed_iter()
                .find(|((_, _, v), x)| self.used.contains(v) && !radar_ogm::adc::sample_in_range(**x))
            {
                return Err(radar_ogm::adc::sample_error(*x, at).into());
            }
        }
        let mut fold = std::mem::take(&mut self.fold);
        self.range_stage(out, fold.as_slice_mut().unwrap_or(&mut []));
        self.fold = fold;
        Ok(())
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
