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
//! ADC: white circular complex Gaussian, std σ per quadrature on every sample. Cube
//! ([`NoiseModel::Chain`], the default): the same white noise drawn on (samples × loops ×
//! azimuth-only ULA elements) and passed through the chain's symmetric Hann windows and
//! zero-padded FFTs with its scaling (`chain_noise.rs`), so each cell is complex Gaussian with
//! per-quadrature std σ_c = σ·√(Σw_r²)/N_r·√(Σw_d²)/N_d·√(Σw_az²) (Σw² = 3(M−1)/8; Rayleigh
//! magnitude with mean σ_c·√(π/2), [`RadarModel::noise_floor`]) **and** neighbouring bins
//! correlate as after the frontend. The windows alone give a lag-1 power correlation
//! |Σw²e^{j2πn/N}|²/(Σw²)² of 0.82 / 0.47 / 0.99 (range / Doppler / azimuth) on `compact`;
//! the frontend's output of white ADC noise measures 0.68 / 0.34 / 0.99 (`radelft`: 0.30 /
//! 0.09 / 0.92), lower in range and Doppler because its per-cell TDMA fold test puts an
//! arbitrary per-slot phase on noise cells. The model draws such picks per frame
//! (`chain_noise::tdma_pick_model`): a share of cells gets a uniformly random fold
//! hypothesis, the others the zero fold, and along range a cell repeats its nearer
//! neighbour's pick with a persistence (the frontend's vote runs on overlap sums that the
//! range window correlates). Fitted per sensor against the ADC → frontend path
//! (`tests/sim_frontend_agreement.rs`, every axis asserted within 0.05): `compact` share
//! 0.26, no persistence (model 0.66 / 0.37 / 0.99 vs frontend 0.68 / 0.34 / 0.99);
//! `radelft` share 0.72, persistence 0.22 (model 0.30 / 0.09 / 0.92 vs frontend 0.30 / 0.09 /
//! 0.92). The noise is added to the coherent signal **before**
//! the magnitude (never magnitudes added). [`NoiseModel::White`] keeps the older independent
//! per-cell noise (same marginals).
//!
//! # Sensor non-idealities (phen. §3, recommendation 14; [`SensorErrors`])
//! Fixed per sensor, applied identically at both levels: a complex gain per virtual channel
//! (phase 6° rms, amplitude 0.6 dB rms) — far azimuth sidelobe floor ≈ (δa² + δφ²)/(η·N):
//! measured −29.7 dB on `compact` (10 elements; −50 dB without errors), −35 dB for
//! `radelft`'s 86-element array factor; an ego-attached leakage return at 0.3 m (zero Doppler,
//! boresight) and an ADC DC offset (zero range, Doppler and angle), whose range sidelobes fall
//! in the first kept rows (compact: 25 dB above the mean noise in row 0 at zero Doppler).
//! `compact` (array-domain azimuth) has the channel errors exactly in its element phasors. On
//! `radelft` at cube level (closed-form azimuth kernel) they enter as an element-domain error
//! term per (range, Doppler) cell with signal (`model.rs`, `AzimuthError`): the kernel row's
//! inverse FFT gives the windowed element values, (g − 1) times them, forward FFT, added to
//! the row — measured on one strong scatterer: far floor −37.7 dB at cube level and −37.7 dB
//! through ADC → frontend, per-column difference p90 0.01 dB.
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
//! the right hypothesis**: the per-slot phase (2v/λ)·s·T_c is removed exactly, so the azimuth
//! PSF is centred on the true azimuth. The chain corrects with the Doppler-bin centre rather
//! than the exact velocity, and by default with RaDelft's 1-based Δφ index (radelft.md §3: an
//! extra 2π/(N_tx·N_d) rad per slot even at zero Doppler). Those residuals are not modelled.
//! Measured in `tests/sim_frontend_agreement.rs` (noise-free, same scatterers, ADC level
//! through `CascadeFrontend`): RaDelft peaks agree in cell exactly and within 0.002 dB (cells
//! within 20 dB of the strongest peak within 0.4 dB); compact with the exact 0-based step
//! within 0.004 dB (0.73 dB on main-lobe cells); compact with the devkit index (N_tx·N_d is
//! only 96 there, so the offset is a 2π/96-per-slot ramp across the 10-element ULA) shifts
//! the frontend's azimuth by ≈ 0.2 padded columns: 2 of 10 off-grid peaks land one column
//! over, magnitudes within 0.03 dB. The test prints each figure and holds it at ≈ 2.5× (the
//! count of shifted peaks exactly). Wrong hypotheses at low SNR are not modelled.
//! So `radar-ogm simulate --radar-level adc` runs the frontend with the exact index
//! (`FrontendParams::exact_tdma_index`), and `tests/pipeline.rs` compares the two levels through
//! it: with the devkit index the 0.2-column shift alone moved `cfar-ism`'s mIoU on compact by
//! 0.011 on a 6-frame sequence, beyond the noise envelope (0.003 with the exact index).
//!
//! **Truncation.** A scatterer's PSF is evaluated only where it matters: per axis at most
//! `psf_max_half_width_bins` native bins (default 16: the left-out level, reported by
//! [`RadarModel::psf_truncation_db`], is −82.9 dB on every RaDelft axis and on compact's range
//! axis; compact's Doppler and azimuth windows then span the whole FFT, nothing is left out —
//! `tests/radar.rs` holds both, the level within 6 dB),
//! and narrower where the envelope falls below
//! `psf_noise_cutoff` × the cube noise std (default 0.1, i.e. 20 dB below the noise): the
//! Doppler window is chosen per range row and the azimuth window per (row, Doppler) pair from
//! the exact local amplitude, so the evaluated region is the "+"-shaped support of the
//! product PSF (phen. §3), not its bounding box. Cost scales with scatterers and their
//! strength, not with the cube. Where the azimuth-only ULA is short against the azimuth PSF
//! window (compact: 10 elements against windows of up to 64 columns) the azimuth axis is
//! synthesised in the array domain instead: each scatterer adds its windowed element phasors
//! w\[p\]·e^{j2παp/N} to the (row, Doppler) cell, and one M-point DFT per touched cell gives all
//! columns — the same sum the closed-form kernel evaluates, exact and untruncated.
//!
//! **Weak-scatterer aggregation** (`RadarModelParams::weak_aggregation_threshold`, default 1.0;
//! array-domain azimuth only, i.e. `compact`; `radelft` paints every scatterer exactly). Road
//! clutter is most of a frame's scatterers (80–98 %) and each one is individually below the
//! noise. A scatterer whose on-grid cube peak is below threshold × σ_c (σ_c the cube noise std
//! per quadrature; 1.0 ≈ 2 dB below the mean noise magnitude) is not painted alone: its complex
//! amplitude — phase φ₀, the array-origin phase, and the kernels' linear phase
//! e^{jπ(c − c\*)(M − 1)/N} of its sub-bin range and Doppler offsets c − c\* — times its exact
//! element phasors w\[p\]·e^{j2παp/N} is added, in list order, to the element-domain
//! accumulator of its nearest (range row, Doppler bin) cell c\*; each occupied accumulator is
//! then painted once, with the range and Doppler PSFs centred on its cell, through the same
//! array-domain path. Exact: azimuth, the coherent phases, and the energy per axis (Parseval:
//! Σ_k |W(k − c)|² does not depend on c for N ≥ M). Approximate: the envelope of the range and
//! Doppler PSF is that of the cell centre, i.e. a position snapped by ≤ ½ FFT bin. From the
//! Hann PSF, a half-bin snap moves the peak cell of one such scatterer by at most 0.35 dB on
//! compact's range axis (½ FFT bin = ¼ native bin) and 1.33 dB on its Doppler axis (½ native
//! bin); on the main-lobe flank the level of one cell can move by up to 2.9 dB (range) and
//! 12.9 dB (Doppler, at ±1.5 bins) — all of it on a contribution below the noise. Strong
//! scatterers (cars, poles, walls, kerbs, near road patches: anything above the threshold) are
//! painted exactly, and noise-free models (σ_c = 0) never aggregate. Measured
//! (`tests/radar_aggregation.rs`, compact, 6 000 scatterers of which 90 % road clutter, same
//! noise): over the 27 038 cells above 3× the noise floor the mean |dB difference| to the exact
//! synthesis is 0.039 dB, 41 of them (0.15 %) differ by more than 1 dB, the worst by 2.1 dB
//! (none by more than 3 dB), and the cube's median and mean move by < 0.01 % (0.005 %, 0.008 %);
//! the test holds ≈ 2.5× each (mean 0.1 dB, 0.4 %, 0.025 %) and the 3 dB as stated.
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
//! not per sample) combined by outer products, plus complex Gaussian noise (ChaCha8 streams per
//! sample index). Through a direct-DFT chain with the ideal TDMA correction it equals the
//! cube-level complex cube to < 1e-4 of the peak (`plugins/sim/tests/radar_psf.rs`); through
//! the frontend, see "TDMA" above. Its noise through the frontend has the cube model's floor
//! within 0.2 % (both sensors, `tests/sim_frontend_agreement.rs`, held at 0.5 %).
//!
//! # Cost (criterion `benches/radar.rs`, release, 2 cores shared with other builds)
//! Criterion medians under a machine load of ≈ 3–9 on the 2 cores (numbers vary by tens of %
//! with it, so sequential criterion cases compare poorly; the interleaved frames/s line is the
//! fairer ratio). Default (weak-scatterer aggregation) and, same run, every scatterer painted
//! exactly (`*_exact`). **Simulator frames** (`SimSource`, default preset, frames 10/20/30:
//! 6 322, 5 193 and 5 839 scatterers, ≈ 80 % ground): compact interleaved 143 frames/s
//! (exact 127; an earlier world version: 138 vs 113), criterion 5.6–8.1 ms/frame either way;
//! radelft (no aggregation there) 25 frames/s interleaved, 56–80 ms/frame. **Street-scene-like
//! synthetic sets** (road clutter, facades, parked cars, poles, two moving cars; ego 10 m/s):
//! compact 500 scatterers 2.8 ms, 2 000 6.1 ms, 10 000 13.6–16.2 ms ≈ 60–70 frames/s (exact
//! 19.7–20.2 ms; 6 206 painted + 1 010 aggregates), noise alone 0.83 ms; radelft 2 000
//! scatterers 66 ms, 10 000 151 ms (6.6 frames/s), noise alone 46 ms. Earlier runs under a
//! load of 7–13 gave two to three times these times (compact 10 000 ≈ 60 ms, radelft 10 000
//! ≈ 292 ms).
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
//!
//! The frontend (`radar-ogm-frontend`) processes ADC frames of either sensor from the same
//! `SensorConfig`, so `synthesize_adc` output for `compact` goes through
//! `CascadeFrontend::new(SensorConfig::compact(), …)` unchanged (its TDMA test has the two
//! overlapping pairs of TX slots 0/1 and 1/2 at positions 3 and 6).

mod adc;
mod chain_noise;
mod cube;
mod kernel;
mod model;
mod noise;
mod params;
mod plan;
mod projection;

pub use model::RadarModel;
pub use params::{NoiseModel, RadarModelParams, SensorErrors};

/// Errors of the radar synthesis.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RadarError {
    /// An error from the core.
    #[error(transparent)]
    Core(#[from] radar_ogm::Error),
    /// An invalid radar-model parameter.
    #[error("invalid radar model parameter `{field}`: {reason}")]
    InvalidParams {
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
        RadarError::InvalidParams { field: field.into(), reason: reason.into() }
    }
}
