//! # radar-ogm-cfar
//!
//! The classical reference estimator of radar-ogm: **two-stage OS-CFAR** detection and an
//! **odometry-compensated multi-frame log-odds inverse sensor model** (thesis §3.2.2, the
//! "multi-frame ISM" row of its results table), registered as `cfar-ism`.
//!
//! ```text
//! RdaCube (R, D, A) ──► Σ_d |X|² ──► 2-D OS-CFAR ──► candidates ──► 1-D OS-CFAR along Doppler
//!                                                                      │ confirmed detections
//!                      first hit per column ◄───────────────────────────┘
//!                            │ ISM: free before, Gaussian occupied around, nothing behind
//!                            ▼
//!         LogOddsAccumulator (core): warp last K = 25 frames into the current radar frame, sum, clamp
//!                            │
//!                            ▼ P = σ(L) → free / occupied / unknown → nearest occupied = first return
//! ```
//!
//! * [`oscfar`] — the reusable detectors: [`OsCfar2d`] (range–azimuth), [`OsCfar1d`] (Doppler),
//!   [`TwoStageDetector`], the threshold factor α from P_FA, and slow sort-per-cell references.
//!   The fast detectors decide by *rank counting*, which is exactly equivalent to the
//!   order-statistic test (module docs).
//! * [`ism`] — the per-frame inverse sensor model.
//! * [`CfarIsm`] — the estimator; [`CfarIsmParams`] its serde parameters; [`CfarIsmError`]
//!   its error (wrapping [`radar_ogm::Error`]).
//! * [`register`] — adds `cfar-ism` to an [`EstimatorRegistry`].
//!
//! Frames: evidence lives on the radar's polar grid in the radar frame of its own timestamp;
//! poses are world ← radar (`EstimatorInput::radar_pose`, vehicle pose × extrinsic).
#![deny(missing_docs)]
// Library code returns typed errors instead of panicking (issue 16): an `unwrap`/`expect` or an
// index that could panic needs a targeted `allow` with the reason it cannot fail (numeric kernels
// carry a module-level `allow` stating the invariant that bounds their indices). Tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing))]

pub mod algorithm;
pub mod error;
pub mod ism;
pub mod oscfar;
pub mod params;

pub use algorithm::{CfarIsm, NAME};
pub use error::CfarIsmError;
pub use ism::InverseSensorModel;
pub use oscfar::{threshold_factor, OsCfar1d, OsCfar2d, TwoStageDetector};
pub use params::{
    CfarIsmParams, DopplerIntegration, EdgeMode, GridOutput, IsmParams, NoHitRendering, OsCfar1dParams, OsCfar2dParams,
};

use radar_ogm::estimator::params_from_json;
use radar_ogm::EstimatorRegistry;

/// Register `cfar-ism` (config `{"kind": "cfar-ism", "params": CfarIsmParams}`; `null` params =
/// defaults).
pub fn register(registry: &mut EstimatorRegistry) {
    registry.register(
        NAME,
        Box::new(|json, geometry| {
            let params: CfarIsmParams = params_from_json(NAME, json)?;
            let estimator = CfarIsm::new(params, geometry)?;
            Ok(Box::new(estimator) as Box<dyn radar_ogm::OccupancyEstimator>)
        }),
    );
}
