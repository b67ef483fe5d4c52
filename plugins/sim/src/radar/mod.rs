//! Radar synthesis from point scatterers: ADC level (exact beat signals) and cube level
//! (point-spread functions placed directly in the cube).
//!
//! Input: the world's [`Scatterer`](crate::scatterer::Scatterer) list for one frame, in the
//! radar frame, with occlusion, ghosts, vegetation loss and aspect already in `rcs_m2`. This
//! module adds the radar-side physics. Every modelling choice and its source (the project's
//! `reference/radar-phenomenology.md`, "phen." below, and `reference/radelft.md`):
//!
//! # Signal model (DESIGN.md §2)
//! A scatterer at slant range R, radial velocity v (> 0 receding), direction cosines
//! u = y/R (horizontal) and w = z/R (vertical) gives virtual channel (TX slot s, RX k) at
//! horizontal position p and vertical position q (element spacings d), chirp loop l and
//! sample n the complex baseband sample
//!
//! x = A·exp(j·[φ₀ + 2π·(S·(2R/c)·n/f_s + (2v/λ)·(N_tx·l + s)·T_c − d·p·u − d·q·w)]),
//!
//! the DESIGN.md §2 phase with the scatterer's `phase_rad` φ₀ (for in-plane scatterers u = sin θ;
//! out of the plane u = cos φ·sin θ, the physical direction cosine along the array, so
//! elevated scatterers appear where a real ULA puts them; the vertical term only touches the
//! elevated channels, which the azimuth cube does not use). Range migration during the frame
//! and the FMCW range–Doppler coupling are ignored (positions are those at the frame's
//! reference time; phen. §4 quantifies both: 0.42 m smear at 10 m/s over RaDelft's 42 ms CPI,
//! 2 cm coupling). Scatterers beyond the ADC's unambiguous range c·f_s/(2S) are dropped (an
//! ideal anti-alias filter) and scatterers behind the array plane (x ≤ 0) get zero gain.
//!
//! # Amplitude: radar equation and element pattern (phen. §2, recommendation 3)
//! A = a_ref · √(σ / 1 m²) · (R_ref / R)² · G(θ) · G(φ): amplitude ∝ √σ/R² (power ∝ R⁻⁴),
//! with a_ref the ADC amplitude of 1 m² at R_ref on boresight (the P_t, G_t, G_r, λ² and
//! receiver-gain budget folded into one calibration). G is the one-way element **power**
//! pattern (TX and RX elements alike, so the two-way amplitude factor is √(G·G) = G), cos^q in
//! azimuth θ = atan2(y, x) and in elevation φ = asin(z/R), each q set from a one-way −3 dB half
//! width ([`RadarModelParams`]). Only the el = 0 row forms the cube, so the elevation pattern
//! alone sets how strongly out-of-plane scatterers (ground, overhead structure) project.
//!
//! # Default calibration (RaDelft scale)
//! The RaDelft chain multiplies an on-grid point amplitude by
//! (Σw_r/512)(Σw_d/128)(Σw_az) = (127.5/512)(63.5/128)(42.5) = 5.25 (phen. §2). With
//! a_ref = 43 ADC units at 10 m a 1 m² target peaks at ≈ 226 in the cube, a 10 dBsm car centre
//! at 10 m at ≈ 714 and a 20 dBsm reflector at 5 m at ≈ 9 030 — the devkit's data maximum is
//! 8998.5576 (radelft.md §8.6). The noise std 43 ADC units per quadrature gives a cube noise
//! std of 0.25 per quadrature (mean magnitude 0.31): a 1 m² target at 10 m is 56 dB above the
//! mean noise power, a 10 dBsm car 54 dB at 20 m and 38 dB at 50 m — the derived thermal budget
//! of phen. §2 (12 dBm, 10 dBi, NF 14 dB; "car at 50 m ≈ 38 dB"), and a cube dynamic range of
//! ≈ 85 dB against phen. §2's "≈ 80 dB". Phen. recommendation 2 says to refit the level on
//! real far-range empty cells; no RaDelft cube is available here, so it is a prior.
//! The same ADC-unit parameters on the `compact` sensor give 18.4 dB less processing gain
//! (128·32·10 instead of 256·128·86 samples) and cube values ≈ 10× smaller.
//!
//! # Thermal noise (phen. §2, recommendation 2)
//! ADC: white circular complex Gaussian, std σ per quadrature on every sample. Cube: the chain
//! is linear, so each cell is complex Gaussian with per-quadrature std
//! σ_c = σ·√(Σw_r²)/N_r·√(Σw_d²)/N_d·√(Σw_az²) (Σw² = 3(M−1)/8 for the symmetric Hann); its
//! magnitude is Rayleigh with mean σ_c·√(π/2) ([`RadarModel::noise_floor`]). The cube-level
//! model adds this complex noise to the coherent signal **before** taking the magnitude (never
//! magnitudes added). Simplification: the cube noise is white, while the chain correlates
//! neighbouring bins (2/3 for adjacent native Hann bins, ≈ 0.9 for 2× padded bins, phen. §2);
//! marginal statistics match exactly, the neighbour correlation does not.
//!
//! # Cube level: the chain's PSF (phen. §3, recommendation 1)
//! Each scatterer is placed directly in the complex cube as the exact response of the chain
//! the frontend runs (radelft.md §3–§4): symmetric Hann windows on all three axes (MATLAB
//! `hann`, no window normalisation), range FFT zero-padded to N_r and divided by N_r, Doppler
//! FFT divided by N_d and fftshifted, the azimuth FFT over the azimuth-only ULA **unscaled**,
//! fftshifted, and the crops. The PSF is separable and in closed form (Dirichlet kernels of the
//! Hann window, `kernel.rs`), evaluated at the exact fractional bin of the scatterer, including
//! its phase, so scatterers sum **coherently** (complex) before the magnitude. Doppler is
//! cyclic over the N_d bins: the native TDM ambiguity ±λ/(4·N_tx·T_c) (±2.95 m/s RaDelft,
//! ±8.2 m/s compact) folds fast movers and the static-clutter ridge −v_ego·cos θ (phen. §4).
//! Range and azimuth are cyclic over their FFT sizes before the crop, as the DFT is.
//!
//! **TDMA.** The cube modelled is the one the frontend produces **with TDMA correction on and
//! the right hypothesis**: the per-slot phase (2v/λ)·s·T_c is removed, so the azimuth PSF is
//! centred on the true azimuth. The chain corrects with the Doppler-bin centre rather than
//! the exact velocity (and RaDelft's 1-based Δφ quirk, radelft.md §3); that residual,
//! ≤ 2π·1.5·s/(N_tx·N_d) rad per slot, is ignored (≤ 0.05 rad on RaDelft's ULA slots, far below
//! 0.1 dB on the peak). Wrong hypotheses at low SNR are not modelled.
//!
//! **Truncation.** A scatterer's PSF is evaluated only where it matters: per axis at most
//! `psf_max_half_width_bins` native bins (default 16: left-out level ≤ −80 dB, reported by
//! [`RadarModel::psf_truncation_db`]), and narrower where the envelope falls below
//! `psf_noise_cutoff` × the cube noise std (default 0.1, i.e. 20 dB below the noise): the
//! Doppler window is chosen per range row and the azimuth window per (row, Doppler) pair from
//! the exact local amplitude, so the evaluated region is the "+"-shaped support of the
//! product PSF (phen. §3), not its bounding box. Cost scales with scatterers and their
//! strength, not with the cube.
//!
//! **Parallelism and determinism.** Range rows are processed in parallel (rayon); each row
//! sums its scatterers in list order and draws its noise from its own xoshiro256++ stream
//! (seed from one draw of the caller's RNG, stream = row), so a seed gives identical bytes
//! whatever the thread count. The noise is drawn as Rayleigh magnitude × uniform phase (an
//! exact representation of circular complex Gaussian noise) from tables (`noise.rs`), one
//! 64-bit draw per cell: the noise of 15 M RaDelft cells is the bulk of a frame's cost.
//!
//! # ADC level
//! [`RadarModel::synthesize_adc`] writes the exact beat signal above for every TX slot, RX,
//! loop and sample: separable per-axis phasors (one `exp` per sample index, loop and channel,
//! not per sample) combined by outer products, plus complex Gaussian noise. Run through the
//! frontend it gives the cube-level output to the precision stated in
//! `tests/sim_frontend_agreement.rs` and `plugins/sim/tests/radar_psf.rs`.
//!
//! # Sensors
//! Both shipped sensors work unchanged (the model reads everything from the
//! [`SensorConfig`](radar_ogm::geometry::SensorConfig)):
//! - `radelft`: 12 TX × 16 RX TDM, 256 samples at 12 Msps, S = 35.003 MHz/µs, 128 loops,
//!   T_c ≈ 27.5 µs, f_c = 76.37 GHz; FFTs 512/128/256, range rows = FFT bins 10..509
//!   (0.100438 m), 128 Doppler bins of 0.04607 m/s (±2.95 m/s), 240 azimuth columns over the
//!   86-element ULA (d = 0.4972 λ, ±70.5°). Cube 500 × 128 × 240.
//! - `compact` (core `SensorConfig::compact`): 3 TX × 4 RX TDM, 128 samples at 10 Msps,
//!   S = 14.648 MHz/µs (B = 187.5 MHz, 0.8 m resolution), 256-point range FFT (0.4 m bins),
//!   FFT bins 3..130 kept (1.2–52 m); 32 loops at T_c = 40 µs, 32 Doppler bins of ≈ 0.51 m/s
//!   (±8.2 m/s); TX at 0, 3, 6 and RX at 0..3 (d = 0.5 λ): a 10-element ULA, 68-point azimuth
//!   FFT, columns 2..65 (+70.2° … −65.7°). Cube 128 × 32 × 64.

mod adc;
mod cube;
mod kernel;
mod model;
mod noise;
mod params;

pub use model::RadarModel;
pub use params::RadarModelParams;

/// Errors of the radar synthesis.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RadarError {
    /// An error from the core.
    #[error(transparent)]
    Core(#[from] radar_ogm::Error),
    /// An invalid radar-model parameter.
    #[error("invalid radar model parameter `{field}`: {reason}")]
    InvalidParam {
        /// Field name.
        field: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A scatterer the model cannot use (non-finite value, negative RCS, at the origin).
    #[error("invalid scatterer {index}: {reason}")]
    InvalidScatterer {
        /// Index in the scatterer list.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// A buffer whose shape does not fit the sensor.
    #[error("{what}: expected shape {expected}, found {found}")]
    Shape {
        /// Which buffer.
        what: String,
        /// Expected shape.
        expected: String,
        /// Found shape.
        found: String,
    },
}

impl RadarError {
    pub(crate) fn param(field: &str, reason: impl Into<String>) -> Self {
        RadarError::InvalidParam { field: field.into(), reason: reason.into() }
    }
}
