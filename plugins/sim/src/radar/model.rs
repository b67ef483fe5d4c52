//! [`RadarModel`]: a sensor, its chain constants and the plans of both synthesis levels.
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

use num_complex::{Complex32, Complex64};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use radar_ogm::geometry::{PolarGeometry, SensorConfig, SPEED_OF_LIGHT};

use super::chain_noise::ChainNoise;

use super::kernel::AxisKernel;
use super::params::RadarModelParams;
use super::plan::CubePlan;
use super::projection::Projection;
use super::RadarError;
use crate::scatterer::Scatterer;

/// The radar model of one sensor: synthesises ADC frames and RDA cubes from scatterers.
///
/// Built once per sensor ([`RadarModel::new`] validates everything and plans the PSF
/// kernels); [`synthesize_cube`](Self::synthesize_cube) reuses its buffers frame after frame.
/// See the [module docs](super) for the physics and its sources.
#[derive(Debug)]
pub struct RadarModel {
    pub(crate) sensor: SensorConfig,
    pub(crate) geometry: PolarGeometry,
    pub(crate) params: RadarModelParams,
    pub(crate) wavelength_m: f64,
    /// Range of one range-FFT bin, m.
    pub(crate) range_fft_bin_m: f64,
    pub(crate) q_azimuth: f64,
    pub(crate) q_elevation: f64,
    /// Horizontal / vertical position (element spacings) and TX slot of every virtual channel.
    pub(crate) channel_h: Vec<f64>,
    pub(crate) channel_v: Vec<f64>,
    pub(crate) channel_slot: Vec<usize>,
    /// Horizontal position of the first azimuth-only ULA element.
    pub(crate) ula_origin: f64,
    pub(crate) range_kernel: AxisKernel,
    pub(crate) doppler_kernel: AxisKernel,
    pub(crate) azimuth_kernel: AxisKernel,
    /// Per-quadrature noise std in the cube.
    pub(crate) cube_noise_std: f64,
    pub(crate) plan: CubePlan,
    /// Fixed complex gain of every virtual channel (`SensorErrors`; 1 for an ideal sensor).
    pub(crate) channel_gain: Vec<Complex64>,
    /// Virtual channels of the azimuth-only ULA, in array order.
    pub(crate) ula_channels: Vec<usize>,
    /// Chain-filtered cube noise (`NoiseModel::Chain`).
    pub(crate) chain_noise: ChainNoise,
    /// Channel errors on the closed-form azimuth path (long ULAs: `radelft`): (g_p − 1)/N per
    /// ULA element, with inverse and forward N-point azimuth FFTs; empty for an ideal sensor
    /// or in array mode (where the errors are in the element phasors already).
    pub(crate) azimuth_error: Option<AzimuthError>,
}

/// The channel-error term of the closed-form azimuth path. The ideal kernel row of one
/// (range, Doppler) cell is X(k) = Σ_p u_p·e^{−j2πkp/N} over the N azimuth-FFT bins (output
/// column = bin, element 0 as phase reference, as `AxisKernel` defines W), with u_p the
/// windowed element values; with channel gains g_p the chain computes Σ_p g_p·u_p·e^{−j2πkp/N}.
/// The difference E = DFT((g − 1)·u), with u = IDFT(X) restricted to the M elements, is added
/// to the row. Exact but for the bins the crop drops (N − A of them, at end-fire, where the
/// element pattern is low; they enter u as missing samples) and the kernel truncation; both
/// only perturb the error term, which sits ≈ 35 dB under the peak.
pub(crate) struct AzimuthError {
    /// (g_p − 1)/N for the M ULA elements.
    pub(crate) weight: Vec<Complex32>,
    /// Error level relative to the row peak: √(Σ|g_p − 1|²w_p²)/Σw_p. Rows whose peak times
    /// this is below the PSF noise cutoff are skipped.
    pub(crate) level: f64,
    pub(crate) inverse: std::sync::Arc<dyn rustfft::Fft<f32>>,
    pub(crate) forward: std::sync::Arc<dyn rustfft::Fft<f32>>,
}

impl std::fmt::Debug for AzimuthError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AzimuthError").field("elements", &self.weight.len()).field("level", &self.level).finish()
    }
}

/// Fixed complex channel gains: amplitude 10^(δa/20) and phase δφ, each Gaussian with the given
/// rms (dB, degrees), from one seeded stream.
fn channel_gains(n: usize, amp_db_rms: f64, phase_deg_rms: f64, seed: u64) -> Vec<Complex64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let a: f64 = rand::Rng::sample(&mut rng, StandardNormal);
            let p: f64 = rand::Rng::sample(&mut rng, StandardNormal);
            Complex64::from_polar(10f64.powf(amp_db_rms * a / 20.0), (phase_deg_rms * p).to_radians())
        })
        .collect()
}

fn hann_sums(m: usize) -> (f64, f64) {
    let m1 = m as f64 - 1.0;
    (0.5 * m1, 3.0 * m1 / 8.0)
}

impl RadarModel {
    /// Build the model for a sensor. Errors: invalid parameters or sensor config, or a chain
    /// too short for a Hann window (fewer than 3 samples, loops or ULA elements).
    pub fn new(sensor: SensorConfig, params: RadarModelParams) -> Result<Self, RadarError> {
        params.validate()?;
        let geometry = sensor.geometry()?;
        let ula = sensor.virtual_array.azimuth_only_channels()?;
        for (what, m) in [
            ("samples_per_chirp", sensor.samples_per_chirp),
            ("chirp_loops", sensor.chirp_loops),
            ("azimuth-only ULA length", ula.len()),
        ] {
            if m < 3 {
                return Err(RadarError::Core(radar_ogm::Error::params(
                    what,
                    format!("the Hann-windowed chain needs at least 3, got {m}"),
                )));
            }
        }
        let channels = sensor.virtual_channels();
        let va = &sensor.virtual_array;
        let channel_h = (0..channels).map(|c| va.position(c).0 as f64).collect();
        let channel_v = (0..channels).map(|c| va.position(c).1 as f64).collect();
        let channel_slot = (0..channels).map(|c| va.tx_slot_of(c)).collect();
        let ula_origin = va.position(ula[0]).0 as f64;
        let cap = params.psf_max_half_width_bins;
        let range_kernel = AxisKernel::new(sensor.samples_per_chirp, sensor.range_fft_size, cap);
        let doppler_kernel = AxisKernel::new(sensor.chirp_loops, sensor.doppler_fft_size, cap);
        let azimuth_kernel = AxisKernel::new(ula.len(), sensor.azimuth_fft_size, cap);
        let (_, r2) = hann_sums(sensor.samples_per_chirp);
        let (_, d2) = hann_sums(sensor.chirp_loops);
        let (_, a2) = hann_sums(ula.len());
        let cube_noise_std = params.noise_std_adc * r2.sqrt() / sensor.range_fft_size as f64 * d2.sqrt()
            / sensor.doppler_fft_size as f64
            * a2.sqrt();
        let e = &params.errors;
        let channel_gain = channel_gains(channels, e.channel_amplitude_db_rms, e.channel_phase_deg_rms, e.seed);
        let ula_gains: Vec<Complex64> = ula.iter().map(|&c| channel_gain[c]).collect();
        let plan = CubePlan::new(
            &geometry,
            ula.len(),
            sensor.azimuth_fft_size,
            azimuth_kernel.win_len(azimuth_kernel.h_cap()),
            &ula_gains,
        );
        let azimuth_error = if !plan.array_mode
            && ula_gains.iter().any(|g| (g - Complex64::new(1.0, 0.0)).norm() > 1e-12)
        {
            let n = sensor.azimuth_fft_size;
            let wa = {
                let m1 = ula.len() as f64 - 1.0;
                (0..ula.len())
                    .map(|p| if m1 > 0.0 { 0.5 * (1.0 - (std::f64::consts::TAU * p as f64 / m1).cos()) } else { 1.0 })
                    .collect::<Vec<f64>>()
            };
            let num: f64 =
                ula_gains.iter().zip(&wa).map(|(g, w)| (g - Complex64::new(1.0, 0.0)).norm_sqr() * w * w).sum();
            let den: f64 = wa.iter().sum();
            let mut planner = rustfft::FftPlanner::<f32>::new();
            Some(AzimuthError {
                weight: ula_gains
                    .iter()
                    .map(|g| {
                        let e = (g - Complex64::new(1.0, 0.0)) / n as f64;
                        Complex32::new(e.re as f32, e.im as f32)
                    })
                    .collect(),
                level: num.sqrt() / den.max(1e-300),
                inverse: planner.plan_fft_inverse(n),
                forward: planner.plan_fft_forward(n),
            })
        } else {
            None
        };
        let (nr_out, nd_out, na_out) = geometry.cube_shape();
        let chain_noise = ChainNoise::new(
            (sensor.samples_per_chirp, sensor.chirp_loops),
            ula.iter().map(|&c| va.tx_slot_of(c)).collect(),
            sensor.tx_slots(),
            (sensor.range_fft_size, sensor.doppler_fft_size, sensor.azimuth_fft_size),
            (nr_out, nd_out, na_out),
            sensor.range_crop.start,
        );
        Ok(RadarModel {
            wavelength_m: sensor.wavelength_m(),
            range_fft_bin_m: sensor.range_bin_m(),
            q_azimuth: RadarModelParams::cos_exponent(params.azimuth_half_width_deg),
            q_elevation: RadarModelParams::cos_exponent(params.elevation_half_width_deg),
            channel_h,
            channel_v,
            channel_slot,
            ula_origin,
            range_kernel,
            doppler_kernel,
            azimuth_kernel,
            cube_noise_std,
            plan,
            channel_gain,
            ula_channels: ula,
            chain_noise,
            azimuth_error,
            sensor,
            geometry,
            params,
        })
    }

    /// The cube grid this model fills.
    pub fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }

    /// The sensor.
    pub fn sensor(&self) -> &SensorConfig {
        &self.sensor
    }

    /// The parameters.
    pub fn params(&self) -> &RadarModelParams {
        &self.params
    }

    /// Fixed complex gain of every virtual channel (the `SensorErrors` channel errors).
    pub fn channel_gains(&self) -> &[Complex64] {
        &self.channel_gain
    }

    /// Virtual channels of the azimuth-only ULA, in array order (the cube's azimuth axis).
    pub fn ula_channels(&self) -> &[usize] {
        &self.ula_channels
    }

    /// The sensor's own returns (`SensorErrors`): the leakage scatterer (ego-attached, zero
    /// Doppler, boresight) and the ADC DC offset (zero range, Doppler and angle; no radar
    /// equation). Both synthesis levels add them to every frame.
    pub(crate) fn sensor_projections(&self) -> Vec<Projection> {
        let e = &self.params.errors;
        let mut out = Vec::new();
        if e.leakage_rcs_m2 > 0.0 {
            out.push(Projection {
                amplitude: self.adc_amplitude(e.leakage_rcs_m2, e.leakage_range_m, 1.0),
                phase: 0.0,
                range_m: e.leakage_range_m,
                dir_y: 0.0,
                dir_z: 0.0,
                radial_velocity: 0.0,
            });
        }
        if e.dc_offset_adc > 0.0 {
            out.push(Projection {
                amplitude: e.dc_offset_adc,
                phase: 0.0,
                range_m: 0.0,
                dir_y: 0.0,
                dir_z: 0.0,
                radial_velocity: 0.0,
            });
        }
        out
    }

    /// Expected cube magnitude of noise alone (Rayleigh mean σ_c·√(π/2)), linear cube units.
    pub fn noise_floor(&self) -> f64 {
        self.cube_noise_std * (std::f64::consts::PI / 2.0).sqrt()
    }

    /// Per-quadrature standard deviation σ_c of the complex noise in each cube cell.
    pub fn cube_noise_std(&self) -> f64 {
        self.cube_noise_std
    }

    /// Cube magnitude of an isolated, on-grid point target of `rcs_m2` at `range_m` on
    /// boresight (no noise): a_ref·√σ·(R_ref/R)²·(Σw_r/N_r)(Σw_d/N_d)(Σw_az).
    pub fn on_grid_peak(&self, rcs_m2: f64, range_m: f64) -> f64 {
        self.adc_amplitude(rcs_m2, range_m, 1.0) * self.chain_gain()
    }

    /// The chain's gain for an on-grid tone: (Σw_r/N_r)(Σw_d/N_d)(Σw_az).
    pub fn chain_gain(&self) -> f64 {
        self.range_kernel.peak() / self.sensor.range_fft_size as f64 * self.doppler_kernel.peak()
            / self.sensor.doppler_fft_size as f64
            * self.azimuth_kernel.peak()
    }

    /// The largest PSF value left out by the truncation cap, relative to the peak, in dB, for
    /// the (range, Doppler, azimuth) axes; −∞ where the window spans the whole FFT period.
    pub fn psf_truncation_db(&self) -> [f64; 3] {
        [&self.range_kernel, &self.doppler_kernel, &self.azimuth_kernel].map(|k| 20.0 * k.cap_level().log10())
    }

    fn adc_amplitude(&self, rcs_m2: f64, range_m: f64, gain: f64) -> f64 {
        let r = self.params.reference_range_m / range_m;
        self.params.reference_amplitude_adc * rcs_m2.sqrt() * r * r * gain
    }

    /// Element power pattern G(θ)·G(φ) for direction cosines; 0 behind the array plane.
    fn pattern(&self, x: f64, y: f64, range: f64) -> f64 {
        if x <= 0.0 {
            return 0.0;
        }
        let horizontal = (x * x + y * y).sqrt();
        let cos_az = x / horizontal;
        let cos_el = horizontal / range;
        cos_az.powf(self.q_azimuth) * cos_el.powf(self.q_elevation)
    }

    /// Validate a scatterer and project it; `None` when it cannot contribute (zero RCS, behind
    /// the array, beyond the ADC's unambiguous range).
    pub(crate) fn project(&self, index: usize, s: &Scatterer) -> Result<Option<Projection>, RadarError> {
        let bad = |reason: String| RadarError::InvalidScatterer { index, reason };
        let p = &s.position;
        let v = &s.velocity;
        if !(p.iter().all(|c| c.is_finite())) {
            return Err(bad(format!("non-finite position {:?}", [p.x, p.y, p.z])));
        }
        if !(v.iter().all(|c| c.is_finite())) {
            return Err(bad(format!("non-finite velocity {:?}", [v.x, v.y, v.z])));
        }
        if !(s.rcs_m2.is_finite() && s.rcs_m2 >= 0.0) {
            return Err(bad(format!("rcs_m2 must be finite and ≥ 0, got {}", s.rcs_m2)));
        }
        if !s.phase_rad.is_finite() {
            return Err(bad(format!("non-finite phase_rad {}", s.phase_rad)));
        }
        let range = p.norm();
        if range <= 1e-6 {
            return Err(bad(format!("at the radar origin (range {range} m)")));
        }
        if s.rcs_m2 == 0.0 {
            return Ok(None);
        }
        // Beyond c·f_s/(2S) the beat frequency exceeds the complex sample rate: an ideal
        // anti-alias filter removes it (it would otherwise alias into near bins).
        let max_range = self.range_fft_bin_m * self.sensor.range_fft_size as f64;
        if range >= max_range {
            return Ok(None);
        }
        let gain = self.pattern(p.x, p.y, range);
        if gain <= 0.0 {
            return Ok(None);
        }
        Ok(Some(Projection {
            amplitude: self.adc_amplitude(s.rcs_m2, range, gain),
            phase: s.phase_rad,
            range_m: range,
            dir_y: p.y / range,
            dir_z: p.z / range,
            radial_velocity: v.dot(p) / range,
        }))
    }

    /// Fractional lattice coordinates (range row, Doppler bin, azimuth column) of a projection
    /// in the cube, before folding (Doppler) or cropping.
    pub(crate) fn lattice(&self, pr: &Projection) -> (f64, f64, f64) {
        let rho = pr.range_m / self.range_fft_bin_m - self.sensor.range_crop.start as f64;
        let beta = (self.sensor.doppler_fft_size / 2) as f64 + pr.radial_velocity / self.sensor.doppler_bin_mps();
        let alpha = self.geometry.fractional_azimuth_bin_of_sin(pr.dir_y);
        (rho, beta, alpha)
    }

    /// Phase of one TX slot's TDM delay, per unit of (2v/λ)·T_c.
    pub(crate) fn doppler_cycles_per_chirp(&self, pr: &Projection) -> f64 {
        2.0 * pr.radial_velocity / self.wavelength_m * self.sensor.chirp_interval_s
    }

    /// Beat frequency in cycles per sample.
    pub(crate) fn range_cycles_per_sample(&self, pr: &Projection) -> f64 {
        self.sensor.chirp_slope_hz_per_s * 2.0 * pr.range_m / SPEED_OF_LIGHT / self.sensor.sample_rate_hz
    }
}
