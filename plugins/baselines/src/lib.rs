//! # radar-ogm-baselines
//!
//! Reference estimators that use **no radar at all** (and one that cheats on purpose). They are
//! the floor and the ceiling of the comparison table (`radar-ogm compare`): a radar method that
//! does not beat `column-prior` has learned the scene layout, not the radar.
//!
//! | registry name | what | estimate |
//! |---|---|---|
//! | `always-no-hit` | every column no-hit (the whole valid region free) | first return, hard grid |
//! | `column-prior` | per azimuth column the median LiDAR first return of the training scenes' labels (no-hit = R), predicted on every frame | first return, hard grid |
//! | `oracle` | **test / diagnostic only**: the label itself, looked up by timestamp in a scene folder's `first_return.npy` | first return, hard grid |
//!
//! * [`always_no_hit`] and [`fit_column_prior`] are the plain functions (also used by
//!   `radar-ogm baselines`); [`ColumnPrior`] is the fitted model and its JSON file format
//!   (`models/column_prior.json`), checked against the estimator's geometry on load.
//! * [`AlwaysNoHit`], [`ColumnPriorEstimator`], [`Oracle`] are the estimators; [`register`] adds
//!   the first two to an [`EstimatorRegistry`], [`register_diagnostics`] adds `oracle`.
//!
//! ## Why the oracle is an estimator fed by a label file
//!
//! An [`OccupancyEstimator`] sees only the cube, the timestamp and the pose. The oracle is built
//! from a scene folder (its `first_return.npy` and `timestamps.npy`) and answers each frame with
//! the label of the frame whose timestamp equals the input's. It runs through exactly the same
//! path as every other row (pipeline, renderer, evaluator), so a score of mIoU 1 / MAE 0 proves
//! the evaluation is wired correctly; anything else is a bug in that path. It is not registered
//! by [`register`] so that it can never appear in a table by accident.
//!
//! Errors: [`BaselinesError`], wrapping the core's.
#![deny(missing_docs)]
// Library code returns typed errors instead of panicking (issue 16): an `unwrap`/`expect` or an
// index that could panic needs a targeted `allow` with the reason it cannot fail (numeric kernels
// carry a module-level `allow` stating the invariant that bounds their indices). Tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing))]

pub mod column_prior;
pub mod error;
pub mod no_hit;
pub mod oracle;

pub use column_prior::{fit_column_prior, ColumnPrior, ColumnPriorEstimator, ColumnPriorParams, COLUMN_PRIOR};
pub use error::BaselinesError;
pub use no_hit::{always_no_hit, AlwaysNoHit, ALWAYS_NO_HIT};
pub use oracle::{Oracle, OracleParams, ORACLE};

use radar_ogm::estimator::params_from_json;
use radar_ogm::{EstimatorRegistry, OccupancyEstimator};

/// Register `always-no-hit` (no parameters) and `column-prior` (`{"model": PATH}`, default
/// `models/column_prior.json`).
pub fn register(registry: &mut EstimatorRegistry) {
    registry.register(
        ALWAYS_NO_HIT,
        Box::new(|json, geometry| {
            if !(json.is_null() || json.as_object().is_some_and(|o| o.is_empty())) {
                return Err(radar_ogm::Error::params(ALWAYS_NO_HIT, format!("takes no parameters, got {json}")));
            }
            Ok(Box::new(AlwaysNoHit::new(geometry)) as Box<dyn OccupancyEstimator>)
        }),
    );
    registry.register(
        COLUMN_PRIOR,
        Box::new(|json, geometry| {
            let params: ColumnPriorParams = params_from_json(COLUMN_PRIOR, json)?;
            Ok(Box::new(ColumnPriorEstimator::new(&params, geometry)?) as Box<dyn OccupancyEstimator>)
        }),
    );
}

/// Register the test / diagnostic `oracle` (`{"scene": DIR}`): see the crate docs. Never part
/// of a default table.
pub fn register_diagnostics(registry: &mut EstimatorRegistry) {
    registry.register(
        ORACLE,
        Box::new(|json, geometry| {
            let params: OracleParams = params_from_json(ORACLE, json)?;
            Ok(Box::new(Oracle::from_params(&params, geometry)?) as Box<dyn OccupancyEstimator>)
        }),
    );
}
