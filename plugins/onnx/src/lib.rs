//! # radar-ogm-onnx
//!
//! The learned estimators of radar-ogm, run through ONNX Runtime (`ort` 2.0.0-rc.15,
//! `load-dynamic`: the shared library is found at run time, DESIGN.md §6) on the models that
//! `training/` exports (DESIGN.md §5):
//!
//! | registry name | what | estimate |
//! |---|---|---|
//! | `first-return` | single-frame first-return model (any encoder variant, Doppler-max included) | distribution, hard first return, hard grid |
//! | `polarnet` | PolarNet-style open-space model on the Doppler-max map | first return (nearest non-open valid cell), hard grid |
//! | `temporal` | streaming 3-frame temporal fusion (encoder once per frame, cached features) | distribution, hard first return, hard grid |
//! | `learned-ism` | a distribution-yielding estimator's soft rendering as per-frame evidence in the core's K-frame log-odds accumulator | log-odds, first return, grid |
//!
//! * [`runtime`] — library discovery and loading, session options ([`SessionParams`]).
//! * [`model`] — one checked model ([`OnnxModel`]): metadata, names, shapes, geometry.
//! * [`FirstReturnEstimator`], [`PolarNetEstimator`], [`TemporalEstimator`], [`LearnedIsm`].
//! * [`register`] adds all four to an [`EstimatorRegistry`].
//!
//! Errors: [`OnnxError`]; a missing runtime is [`OnnxError::RuntimeUnavailable`], naming
//! `./scripts/setup-python.sh`. No call into `ort` can panic through this crate.
#![deny(missing_docs)]
// Library code returns typed errors instead of panicking (issue 16): an `unwrap`/`expect` or an
// index that could panic needs a targeted `allow` with the reason it cannot fail (numeric kernels
// carry a module-level `allow` stating the invariant that bounds their indices). Tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing))]

mod common;
pub mod error;
pub mod first_return;
pub mod learned_ism;
pub mod model;
pub mod polarnet;
pub mod runtime;
pub mod temporal;

pub use error::{OnnxError, SETUP_COMMAND};
pub use first_return::{FirstReturnEstimator, FirstReturnParams, FIRST_RETURN};
pub use learned_ism::{InnerEstimator, LearnedIsm, LearnedIsmParams, LEARNED_ISM};
pub use model::{ModelKind, OnnxModel};
pub use polarnet::{PolarNetEstimator, PolarNetParams, POLARNET};
pub use runtime::{ExecutionProvider, OptimizationLevel, SessionParams, ThreadPool, SHARED_THREADS_ENV};
pub use temporal::{TemporalEstimator, TemporalParams, TEMPORAL};

use radar_ogm::estimator::params_from_json;
use radar_ogm::{EstimatorRegistry, OccupancyEstimator};

/// Register `first-return`, `polarnet`, `temporal` and `learned-ism` (configs
/// `{"kind": NAME, "params": …Params}`; `null` params = defaults, which name the shipped models
/// under `models/`).
pub fn register(registry: &mut EstimatorRegistry) {
    registry.register(
        FIRST_RETURN,
        Box::new(|json, geometry| {
            let params: FirstReturnParams = params_from_json(FIRST_RETURN, json)?;
            Ok(Box::new(FirstReturnEstimator::new(&params, geometry)?) as Box<dyn OccupancyEstimator>)
        }),
    );
    registry.register(
        POLARNET,
        Box::new(|json, geometry| {
            let params: PolarNetParams = params_from_json(POLARNET, json)?;
            Ok(Box::new(PolarNetEstimator::new(&params, geometry)?) as Box<dyn OccupancyEstimator>)
        }),
    );
    registry.register(
        TEMPORAL,
        Box::new(|json, geometry| {
            let params: TemporalParams = params_from_json(TEMPORAL, json)?;
            Ok(Box::new(TemporalEstimator::new(&params, geometry)?) as Box<dyn OccupancyEstimator>)
        }),
    );
    registry.register(
        LEARNED_ISM,
        Box::new(|json, geometry| {
            let params: LearnedIsmParams = params_from_json(LEARNED_ISM, json)?;
            Ok(Box::new(LearnedIsm::new(&params, geometry)?) as Box<dyn OccupancyEstimator>)
        }),
    );
}
