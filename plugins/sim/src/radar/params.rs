//! Parameters of the radar model: calibration, noise, antenna pattern and PSF truncation.

use serde::{Deserialize, Serialize};

use super::RadarError;

/// Radar-model parameters (serde; checked by [`RadarModelParams::validate`], which
/// [`RadarModel::new`](super::RadarModel::new) calls).
///
/// Amplitudes are in **ADC units** (the complex baseband sample scale of the frontend's input);
/// the cube follows through the chain's fixed scalings, so a sensor with fewer samples, chirps
/// or channels gets smaller cube values and less processing gain, as it physically should.
///
/// `Default` is a RaDelft-like calibration (see the module docs for the derivation): a 1 m²
/// point target at 10 m on boresight has ADC amplitude 43.0, which the RaDelft chain turns into
/// a cube peak of ≈ 226 (gain (Σw_r/512)(Σw_d/128)Σw_az = 5.25, phenomenology §2), so a 20 dBsm
/// reflector at 5 m reaches ≈ 9 000 ≈ the devkit's data maximum 8998.5576 (radelft.md §8.6);
/// the noise std 43.0 per quadrature puts that 1 m² target 56 dB above the mean noise power of
/// the cube (the thermal budget of phenomenology §2: a 10 dBsm car at 20 m ≈ 54 dB, at 50 m
/// ≈ 38 dB).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RadarModelParams {
    /// Complex amplitude |x| (ADC units, per sample and virtual channel) of a 1 m² point target
    /// at `reference_range_m` on boresight (θ = φ = 0). Encodes P_t·G_t·G_r·λ²/(4π)³ and the
    /// receiver gain: amplitude = reference · √(σ/1 m²) · (R_ref/R)² · G(θ, φ). Must be > 0.
    pub reference_amplitude_adc: f64,
    /// Range of the calibration, m (> 0).
    pub reference_range_m: f64,
    /// Thermal-noise standard deviation **per quadrature** (I and Q each), ADC units, of the
    /// white circular complex Gaussian noise on every ADC sample. 0 = noise-free (for tests).
    pub noise_std_adc: f64,
    /// One-way −3 dB **half** width of the element power pattern in azimuth, degrees, (0, 90].
    /// The pattern is cos^q(θ) with q = ln ½ / ln cos(half width); the default 60° gives
    /// q = 1 (a patch-like element, typical: the MMWCAS element pattern is not published).
    pub azimuth_half_width_deg: f64,
    /// One-way −3 dB half width of the element power pattern in elevation, degrees, (0, 90].
    /// Default 20° (phenomenology recommendation 3: cos^n with ≈ ±20° 6 dB two-way width).
    pub elevation_half_width_deg: f64,
    /// Largest PSF half-width per axis, in **native** resolution bins (M/N of the zero-padded
    /// FFT bins), ≥ 1. Default 16: the Hann sidelobes there are < −80 dB (phenomenology §3
    /// and recommendation 1). The model reports the exact level left out
    /// ([`RadarModel::psf_truncation_db`](super::RadarModel::psf_truncation_db)).
    pub psf_max_half_width_bins: usize,
    /// Contributions whose PSF envelope is below this fraction of the cube noise std (per
    /// quadrature) are not evaluated, so that weak scatterers cost only their main lobe.
    /// ≥ 0; 0 = always use the full `psf_max_half_width_bins` window. Default 0.1 (−20 dB
    /// below the noise std: the dropped power is ≤ 1 % of the noise power in those cells).
    pub psf_noise_cutoff: f64,
    /// Weak-scatterer aggregation threshold, in units of the cube noise std σ_c (per
    /// quadrature), ≥ 0; 0 = every scatterer painted exactly. On sensors whose azimuth is
    /// synthesised in the array domain (short ULAs: `compact`), a scatterer whose on-grid cube
    /// peak a·H_r(0)·H_d(0)·H_a(0) is below this × σ_c is not painted alone: its complex
    /// amplitude, with its phase and the linear-phase term of its sub-bin range and Doppler
    /// offset, is added coherently (element phasors with the **exact** azimuth) into the
    /// accumulator of its nearest (range row, Doppler bin), and each occupied accumulator is
    /// painted once with the range and Doppler PSFs centred on that cell. Error: the range and
    /// Doppler position of such a scatterer snap by ≤ ½ FFT bin (azimuth, phase and total
    /// energy per axis are exact; see the module docs for the per-cell level). Default 1.0:
    /// individually 2 dB below the mean noise magnitude, so anything distinguishable from the
    /// noise (cars, poles, walls, kerbs, near road patches) is painted exactly; noise-free
    /// models (σ_c = 0) never aggregate.
    pub weak_aggregation_threshold: f64,
    /// How cube-level thermal noise is generated (default [`NoiseModel::Chain`]).
    pub noise_model: NoiseModel,
    /// Sensor non-idealities, fixed per sensor (default: a calibrated cascade's residuals).
    pub errors: SensorErrors,
}

/// Cube-level thermal-noise model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseModel {
    /// White complex ADC noise through the chain's windows and zero-padded FFTs (the azimuth-
    /// only ULA), so neighbouring cube bins correlate as they do after the frontend.
    #[default]
    Chain,
    /// Independent complex Gaussian noise per cube cell (same marginals, no correlation).
    White,
}

/// Sensor non-idealities (phen. §3 and recommendation 14), applied identically at ADC and cube
/// level. All are fixed per sensor (drawn once from `seed`), not per frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorErrors {
    /// RMS phase error of each virtual channel after calibration, degrees (≥ 0). Default 6.
    pub channel_phase_deg_rms: f64,
    /// RMS amplitude error of each virtual channel, dB (≥ 0). Default 0.6 (RaDelft calibrates
    /// phase only, so amplitude mismatch remains). The mean far sidelobe floor is
    /// ≈ (δa² + δφ²)/(η·N) with η ≈ 0.67 for Hann [Mailloux]: −35.6 dB for RaDelft's 86-element
    /// ULA, −26.3 dB for compact's 10 elements.
    pub channel_amplitude_db_rms: f64,
    /// Seed of the channel errors.
    pub seed: u64,
    /// Range of the ego-attached leakage return (TX→RX coupling, bumper/radome), m, ≥ 0.
    pub leakage_range_m: f64,
    /// Equivalent RCS of the leakage return at `leakage_range_m`, m² (≥ 0; 0 = none). It has
    /// zero Doppler whatever the ego speed and sits on boresight; the crop removes its peak and
    /// keeps its range sidelobes in the first rows.
    pub leakage_rcs_m2: f64,
    /// ADC DC offset, complex amplitude per sample (ADC units, ≥ 0; 0 = none): a return at
    /// zero range, zero Doppler and boresight whose range sidelobes leak into the first rows.
    pub dc_offset_adc: f64,
}

impl Default for SensorErrors {
    fn default() -> Self {
        SensorErrors {
            channel_phase_deg_rms: 6.0,
            channel_amplitude_db_rms: 0.6,
            seed: 0x0CA1_1B4A,
            leakage_range_m: 0.3,
            leakage_rcs_m2: 5e-8,
            dc_offset_adc: 2.0,
        }
    }
}

impl SensorErrors {
    /// No non-idealities (an ideal, perfectly calibrated sensor).
    pub fn none() -> Self {
        SensorErrors {
            channel_phase_deg_rms: 0.0,
            channel_amplitude_db_rms: 0.0,
            leakage_rcs_m2: 0.0,
            dc_offset_adc: 0.0,
            ..SensorErrors::default()
        }
    }

    fn validate(&self) -> Result<(), RadarError> {
        for (field, v) in [
            ("errors.channel_phase_deg_rms", self.channel_phase_deg_rms),
            ("errors.channel_amplitude_db_rms", self.channel_amplitude_db_rms),
            ("errors.leakage_range_m", self.leakage_range_m),
            ("errors.leakage_rcs_m2", self.leakage_rcs_m2),
            ("errors.dc_offset_adc", self.dc_offset_adc),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(RadarError::param(field, format!("must be finite and ≥ 0, got {v}")));
            }
        }
        if self.channel_phase_deg_rms > 45.0 || self.channel_amplitude_db_rms > 6.0 {
            return Err(RadarError::param(
                "errors.channel_phase_deg_rms",
                "channel errors beyond 45° / 6 dB rms are not a calibrated sensor",
            ));
        }
        if self.leakage_rcs_m2 > 0.0 && self.leakage_range_m <= 0.0 {
            return Err(RadarError::param("errors.leakage_range_m", "must be > 0 when leakage_rcs_m2 > 0"));
        }
        Ok(())
    }
}

impl Default for RadarModelParams {
    fn default() -> Self {
        RadarModelParams {
            reference_amplitude_adc: 43.0,
            reference_range_m: 10.0,
            noise_std_adc: 43.0,
            azimuth_half_width_deg: 60.0,
            elevation_half_width_deg: 20.0,
            psf_max_half_width_bins: 16,
            psf_noise_cutoff: 0.1,
            weak_aggregation_threshold: 1.0,
            noise_model: NoiseModel::Chain,
            errors: SensorErrors::default(),
        }
    }
}

impl RadarModelParams {
    /// The same parameters without thermal noise (exact, deterministic cubes for tests).
    pub fn noise_free(mut self) -> Self {
        self.noise_std_adc = 0.0;
        self
    }

    /// The same parameters for an ideal sensor: no channel errors, leakage or DC (thermal
    /// noise unchanged; combine with [`noise_free`](Self::noise_free) for exact PSFs).
    pub fn ideal(mut self) -> Self {
        self.errors = SensorErrors::none();
        self
    }

    /// Check every field; the error names the field and the value.
    pub fn validate(&self) -> Result<(), RadarError> {
        self.errors.validate()?;
        let positive =
            [("reference_amplitude_adc", self.reference_amplitude_adc), ("reference_range_m", self.reference_range_m)];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(RadarError::param(field, format!("must be finite and > 0, got {v}")));
            }
        }
        let non_negative = [
            ("noise_std_adc", self.noise_std_adc),
            ("psf_noise_cutoff", self.psf_noise_cutoff),
            ("weak_aggregation_threshold", self.weak_aggregation_threshold),
        ];
        for (field, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(RadarError::param(field, format!("must be finite and ≥ 0, got {v}")));
            }
        }
        for (field, v) in [
            ("azimuth_half_width_deg", self.azimuth_half_width_deg),
            ("elevation_half_width_deg", self.elevation_half_width_deg),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 90.0) {
                return Err(RadarError::param(field, format!("must lie in (0, 90] degrees, got {v}")));
            }
        }
        if self.psf_max_half_width_bins == 0 || self.psf_max_half_width_bins > 256 {
            return Err(RadarError::param(
                "psf_max_half_width_bins",
                format!("must lie in 1..=256, got {}", self.psf_max_half_width_bins),
            ));
        }
        Ok(())
    }

    /// Exponent q of the cos^q element power pattern with a one-way −3 dB half width
    /// `half_width_deg`: q = ln ½ / ln cos(half width); 90° is taken as isotropic (q = 0).
    pub(crate) fn cos_exponent(half_width_deg: f64) -> f64 {
        let c = half_width_deg.to_radians().cos();
        if c <= 1e-12 {
            0.0
        } else {
            0.5f64.ln() / c.ln()
        }
    }
}
