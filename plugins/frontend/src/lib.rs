//! # radar-ogm-frontend
//!
//! The TI MMWCAS cascade radar chain of the RaDelft devkit (`generateRadarCubeFFTs.m`) as a
//! [`radar_ogm::RadarFrontend`]: a complex baseband ADC frame (samples, chirp loops, virtual
//! channels) becomes a range–Doppler–azimuth cube of linear magnitude (R, D, A) on the sensor's
//! [`radar_ogm::PolarGeometry`], plus the unfolded Doppler index chosen by the TDMA correction
//! (the devkit's `dopplerFold`).
//!
//! ```text
//! ADC (N, L, V) ─► Hann·range FFT/N_r ─► crop ─► Hann·Doppler FFT/N_d, fftshift
//!               ─► TDMA hypothesis test + phase correction ─► ULA, Hann, azimuth FFT, fftshift
//!               ─► crop ─► |·| ─► RdaCube (R, D, A)
//! ```
//!
//! The same implementation serves every [`radar_ogm::SensorConfig`]: `radelft` (12 TX, 16 RX,
//! 86-element ULA, 500×128×240) and `compact` (3 TX, 4 RX, 10-element ULA, 128×32×64).
//! The crate is signal processing only: ADC frames come from the caller. TI MMWCAS raw captures
//! (the RaDelft `RawData` folders) and ADC frame files are read by the `radar-ogm-radelft`
//! plugin (`radar_ogm_radelft::ti::TiCapture`, `radar_ogm_radelft::adc_file`) into the same
//! [`radar_ogm::AdcFrame`] order; the CLI and the root examples combine the two.
//! Doppler-compressed range–azimuth maps come straight from the output with
//! [`radar_ogm::RdaCube::doppler_mean`] / [`radar_ogm::RdaCube::doppler_max`].
//!
//! ```no_run
//! use radar_ogm::{RadarFrontend, RdaCube, SensorConfig};
//! use radar_ogm::AdcFrame;
//! use radar_ogm_frontend::{CascadeFrontend, FrontendParams};
//!
//! let sensor = SensorConfig::radelft();
//! let adc = AdcFrame::zeros(&sensor); // from a reader, the simulator, …
//! let mut frontend = CascadeFrontend::new(sensor, FrontendParams::default())?;
//! let mut cube = RdaCube::zeros(frontend.geometry());
//! frontend.process(&adc, &mut cube)?; // no allocation per frame
//! let ra_max = cube.doppler_max(); // (R, A)
//! let fold = frontend.doppler_fold(); // (R, D) int16, devkit dopplerFold
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]
// Library code returns typed errors instead of panicking (issue 16): an `unwrap`/`expect` or an
// index that could panic needs a targeted `allow` with the reason it cannot fail (numeric kernels
// carry a module-level `allow` stating the invariant that bounds their indices). Tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing))]

mod chain;
pub mod error;
pub mod io;
pub mod params;
mod simd;
mod tdma;
mod window;

pub use chain::CascadeFrontend;
pub use error::FrontendError;
pub use tdma::TdmaPlan;

/// The plugin's name, used as the label of its errors (`frontend.<field>`).
pub const NAME: &str = "frontend";
pub use params::{FrontendParams, Window};
