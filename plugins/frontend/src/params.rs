//! [`FrontendParams`]: the serde-able knobs of the cascade chain.

use serde::{Deserialize, Serialize};

use crate::error::FrontendError;
use radar_ogm::SensorConfig;

/// A tapering window applied along one FFT axis (never normalised, as in the devkit).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Window {
    /// Symmetric Hann, w[n] = 0.5·(1 − cos(2πn/(N−1))), end samples exactly 0 (MATLAB
    /// `hann(N)`, `numpy.hanning(N)`); N = 1 gives [1].
    #[default]
    Hann,
    /// No taper (all ones).
    Rectangular,
}

impl Window {
    /// The N window coefficients.
    pub fn coefficients(self, n: usize) -> Vec<f64> {
        match self {
            Window::Rectangular => vec![1.0; n],
            Window::Hann if n <= 1 => vec![1.0; n],
            Window::Hann => {
                (0..n).map(|k| 0.5 * (1.0 - (2.0 * std::f64::consts::PI * k as f64 / (n - 1) as f64).cos())).collect()
            }
        }
    }
}

/// Parameters of [`CascadeFrontend`](crate::CascadeFrontend). The defaults reproduce the RaDelft
/// devkit chain (`generateRadarCubeFFTs.m` with `TDMAmotionCompensation = 1`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FrontendParams {
    /// Apply the TDMA motion-induced phase correction (Doppler-hypothesis test over the
    /// overlapping channel pairs) before the azimuth FFT. Default true.
    pub tdma_correction: bool,
    /// Reproduce the devkit's 1-based Doppler index in the TDMA phase step
    /// (Δφ uses the 1-based bin b, so zero Doppler gets a residual 2π/(N_tx·D) per slot).
    /// Default true (bit-compatible with RaDelft); false uses the exact 0-based step.
    pub tdma_devkit_index_offset: bool,
    /// Window along ADC samples before the range FFT. Default Hann.
    pub range_window: Window,
    /// Window along chirp loops before the Doppler FFT. Default Hann.
    pub doppler_window: Window,
    /// Window along the azimuth-only ULA before the azimuth FFT. Default Hann.
    pub azimuth_window: Window,
}

impl Default for FrontendParams {
    fn default() -> Self {
        FrontendParams {
            tdma_correction: true,
            tdma_devkit_index_offset: true,
            range_window: Window::Hann,
            doppler_window: Window::Hann,
            azimuth_window: Window::Hann,
        }
    }
}

impl FrontendParams {
    /// The devkit chain without the TDMA correction (`--no-tdma`).
    pub fn without_tdma() -> Self {
        FrontendParams { tdma_correction: false, ..Default::default() }
    }

    /// The devkit chain with the exact 0-based TDMA phase step (`tdma_devkit_index_offset`
    /// false): the chain the simulator's cube level models (`radar_ogm_sim`, "TDMA"), and the
    /// one `radar-ogm simulate --radar-level adc` runs on its ADC frames so that both levels
    /// give one world. On `compact` (N_tx·D = 96) the devkit's 1-based index puts a
    /// 2π/96-per-slot ramp across the ULA and shifts every azimuth by ≈ 0.2 padded columns;
    /// on `radelft` (N_tx·D = 1536) the difference is within 0.002 dB at the peaks.
    pub fn exact_tdma_index() -> Self {
        FrontendParams { tdma_devkit_index_offset: false, ..Default::default() }
    }

    /// Check the parameters against a sensor: the TDMA test needs at least one pair of
    /// overlapping virtual channels from consecutive TX slots, and the unfolded Doppler index
    /// (±N_tx·D/2 + D) must fit the int16 `dopplerFold` output.
    pub fn validate(&self, sensor: &SensorConfig) -> Result<(), FrontendError> {
        if self.tdma_correction {
            if sensor.virtual_array.overlap_pairs().is_empty() {
                return Err(FrontendError::params(
                    "params.tdma_correction",
                    format!(
                        "sensor `{}` has no overlapping channel pair between consecutive TX slots; \
                         the TDMA hypothesis test needs at least one (or disable the correction)",
                        sensor.name
                    ),
                ));
            }
            let span = sensor.tx_slots() * sensor.doppler_fft_size / 2 + sensor.doppler_fft_size;
            if span > i16::MAX as usize {
                return Err(FrontendError::params(
                    "params.tdma_correction",
                    format!("unfolded Doppler span ±{span} bins does not fit the int16 Doppler-fold output"),
                ));
            }
        }
        Ok(())
    }
}
