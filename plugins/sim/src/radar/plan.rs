//! Per-frame buffers of the cube synthesis ([`CubePlan`]) and the prepared form of one
//! scatterer ([`Prepared`]). Owned by [`RadarModel`](super::RadarModel), filled by `cube.rs`.

use num_complex::{Complex32, Complex64};
use std::f64::consts::TAU;

use radar_ogm::geometry::PolarGeometry;

use super::noise::NoiseTables;
use super::projection::Projection;

/// One scatterer, ready to be splatted.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Prepared {
    /// Complex amplitude in the cube up to the three kernels: A·e^{jφ₀}·e^{−j2πd·p₀·u}/(N_r·N_d).
    pub(crate) amp: Complex32,
    /// |amp|·H_d(0)·H_a(0): the peak an on-grid range kernel value is multiplied by.
    pub(crate) peak_rest_rd: f32,
    /// |amp|·H_a(0).
    pub(crate) peak_rest_a: f32,
    /// Range window: first lattice position and length.
    pub(crate) r_lo: i64,
    pub(crate) r_len: u32,
    /// Doppler: nearest lattice bin and the stored half-width (kernel index 0 ↔ d_star − hd).
    pub(crate) d_star: i64,
    pub(crate) hd: u32,
    /// Azimuth: nearest lattice column and the stored half-width.
    pub(crate) a_star: i64,
    pub(crate) ha: u32,
}

/// Per-frame buffers of the cube synthesis (grown once, reused).
#[derive(Debug)]
pub(crate) struct CubePlan {
    pub(crate) projections: Vec<Projection>,
    pub(crate) prepared: Vec<Prepared>,
    pub(crate) range_k: Vec<Complex32>,
    pub(crate) doppler_k: Vec<Complex32>,
    pub(crate) azimuth_k: Vec<Complex32>,
    /// The azimuth kernels again as separate real and imaginary parts (the inner loop is a
    /// split-complex multiply-add that vectorises).
    pub(crate) azimuth_re: Vec<f32>,
    pub(crate) azimuth_im: Vec<f32>,
    pub(crate) row_start: Vec<u32>,
    pub(crate) row_fill: Vec<u32>,
    /// (scatterer, range-kernel index) per touched row, grouped by row.
    pub(crate) entries: Vec<(u32, u32)>,
    pub(crate) noise: NoiseTables,
    /// Azimuth in the array domain: when the ULA is short against the azimuth PSF window
    /// (compact: 10 elements, windows up to 64 columns), each scatterer adds its M windowed
    /// element phasors w[p]·e^{j2παp/N} to a per-(row, Doppler) array vector and one M-point
    /// DFT per touched (row, Doppler) cell gives every column exactly. Same sum as the
    /// closed-form kernel (W_a is that DFT), cheaper when M < the window, and untruncated.
    pub(crate) array_mode: bool,
    pub(crate) ula_len: usize,
    /// Hann window times each ULA element's fixed channel gain (`SensorErrors`).
    pub(crate) array_window: Vec<Complex64>,
    /// e^{−j2π·i·p/N} for column i (row-major, A × M), split into real and imaginary parts.
    pub(crate) twiddle_re: Vec<f32>,
    pub(crate) twiddle_im: Vec<f32>,
    /// Per-scatterer element phasors (M per scatterer in array mode, 1 otherwise).
    pub(crate) array_v: Vec<Complex32>,
    /// Weak-scatterer aggregation (array mode only): element-domain accumulators per
    /// (range row, Doppler bin) cell (R × D × M), the accumulator slot of each cell
    /// (`u32::MAX` = empty) and the occupied cells in order of first use.
    pub(crate) agg_sum: Vec<Complex64>,
    pub(crate) agg_slot: Vec<u32>,
    pub(crate) agg_cells: Vec<u32>,
}

impl CubePlan {
    /// Buffers for a geometry; `ula_len` elements, an `azimuth_fft_size`-point azimuth FFT and
    /// the widest azimuth PSF window `azimuth_window` (columns) choose the azimuth mode.
    pub(crate) fn new(
        geometry: &PolarGeometry,
        ula_len: usize,
        azimuth_fft_size: usize,
        azimuth_window: usize,
        ula_gains: &[Complex64],
    ) -> Self {
        let array_mode = 2 * ula_len < azimuth_window.min(geometry.azimuth_bins());
        let a = geometry.azimuth_bins();
        let (mut twiddle_re, mut twiddle_im) = (Vec::new(), Vec::new());
        if array_mode {
            for i in 0..a {
                for p in 0..ula_len {
                    let cycles = ((i * p) % azimuth_fft_size) as f64 / azimuth_fft_size as f64;
                    let (sn, cs) = (-TAU * cycles).sin_cos();
                    twiddle_re.push(cs as f32);
                    twiddle_im.push(sn as f32);
                }
            }
        }
        let m1 = ula_len as f64 - 1.0;
        let array_window = (0..ula_len)
            .map(|p| {
                ula_gains.get(p).copied().unwrap_or(Complex64::new(1.0, 0.0))
                    * (0.5 * (1.0 - (TAU * p as f64 / m1).cos()))
            })
            .collect();
        CubePlan {
            projections: Vec::new(),
            prepared: Vec::new(),
            range_k: Vec::new(),
            doppler_k: Vec::new(),
            azimuth_k: Vec::new(),
            azimuth_re: Vec::new(),
            azimuth_im: Vec::new(),
            row_start: vec![0; geometry.range_bins() + 1],
            row_fill: vec![0; geometry.range_bins()],
            entries: Vec::new(),
            noise: NoiseTables::new(),
            array_mode,
            ula_len,
            array_window,
            twiddle_re,
            twiddle_im,
            array_v: Vec::new(),
            agg_sum: if array_mode {
                vec![Complex64::default(); geometry.range_bins() * geometry.doppler_bins() * ula_len]
            } else {
                Vec::new()
            },
            agg_slot: if array_mode {
                vec![u32::MAX; geometry.range_bins() * geometry.doppler_bins()]
            } else {
                Vec::new()
            },
            agg_cells: Vec::new(),
        }
    }
}
