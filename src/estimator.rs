//! [`OccupancyEstimator`]: **the plugin trait**, and the registry that builds estimators by
//! name from a serde config.

use std::collections::BTreeMap;

use nalgebra::Isometry3;
use ndarray::Array2;
use serde::{Deserialize, Serialize};

use crate::cube::RdaCube;
use crate::error::{Error, Result};
use crate::first_return::{FirstReturn, FirstReturnDistribution};
use crate::geometry::PolarGeometry;
use crate::grid::{CellState, ThreeStateGrid};

/// What an estimator sees per frame.
#[derive(Clone, Copy, Debug)]
pub struct EstimatorInput<'a> {
    /// The radar cube (linear magnitude, (R, D, A)).
    pub cube: &'a RdaCube,
    /// Radar timestamp, s.
    pub timestamp: f64,
    /// Vehicle pose (world ← vehicle) at `timestamp`, if odometry is available.
    pub vehicle_pose: Option<Isometry3<f64>>,
    /// Radar extrinsic (vehicle ← radar).
    pub radar_extrinsic: Isometry3<f64>,
}

impl<'a> EstimatorInput<'a> {
    /// An input without odometry (identity extrinsic).
    pub fn new(cube: &'a RdaCube, timestamp: f64) -> Self {
        EstimatorInput { cube, timestamp, vehicle_pose: None, radar_extrinsic: Isometry3::identity() }
    }
    /// Attach a vehicle pose.
    pub fn with_pose(mut self, vehicle_pose: Isometry3<f64>) -> Self {
        self.vehicle_pose = Some(vehicle_pose);
        self
    }
    /// Attach a radar extrinsic (vehicle ← radar).
    pub fn with_extrinsic(mut self, radar_extrinsic: Isometry3<f64>) -> Self {
        self.radar_extrinsic = radar_extrinsic;
        self
    }
    /// Radar pose in the world (world ← radar), if the vehicle pose is known.
    pub fn radar_pose(&self) -> Option<Isometry3<f64>> {
        self.vehicle_pose.map(|p| p * self.radar_extrinsic)
    }
}

/// What an estimator claims about one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// First return per azimuth column (R = no-hit).
    pub first_return: FirstReturn,
    /// The three-state grid the method claims (R, A).
    pub grid: ThreeStateGrid,
    /// The first-return distribution, where the method has one.
    pub distribution: Option<FirstReturnDistribution>,
    /// Accumulated log-odds of occupancy (R, A), where the method has them.
    pub log_odds: Option<Array2<f32>>,
}

impl Estimate {
    /// A buffer for [`OccupancyEstimator::estimate_into`] on `geometry`: every column no-hit, the
    /// grid all unknown, no distribution, no log-odds. Allocates the (R, A) grid and the A
    /// first-return entries once; an estimator reuses them frame after frame.
    pub fn empty(geometry: &PolarGeometry) -> Self {
        let (r, a) = geometry.grid_shape();
        Estimate {
            first_return: FirstReturn::all_no_hit(a, r),
            grid: ThreeStateGrid::filled(r, a, CellState::Unknown),
            distribution: None,
            log_odds: None,
        }
    }

    /// Make the first return and the grid (R, A) for `geometry`, reusing their allocations
    /// when the shapes already match (contents are then unspecified: the caller overwrites
    /// them). Distribution and log-odds are left as they are. For implementers of
    /// [`OccupancyEstimator::estimate_into`].
    pub fn prepare(&mut self, geometry: &PolarGeometry) {
        let (r, a) = geometry.grid_shape();
        if (self.first_return.range_bins(), self.first_return.azimuth_bins()) != (r, a) {
            self.first_return = FirstReturn::all_no_hit(a, r);
        }
        if self.grid.dim() != (r, a) {
            self.grid = ThreeStateGrid::filled(r, a, CellState::Unknown);
        }
    }

    /// The log-odds buffer, (R, A): reused when present with that shape, otherwise replaced by
    /// zeros (contents unspecified on reuse: the caller overwrites them). For implementers of
    /// [`OccupancyEstimator::estimate_into`].
    pub fn log_odds_buffer(&mut self, range_bins: usize, azimuth_bins: usize) -> &mut Array2<f32> {
        let shape = (range_bins, azimuth_bins);
        if !matches!(&self.log_odds, Some(l) if l.dim() == shape) {
            self.log_odds = None;
        }
        self.log_odds.get_or_insert_with(|| Array2::zeros(shape))
    }
}

/// An occupancy estimator: radar cube (+ optional pose) → first return and three-state grid.
///
/// `&mut self` because estimators keep history (multi-frame ISM, temporal fusion). Object safe
/// and `Send`: hold a `Box<dyn OccupancyEstimator>`.
///
/// # The `estimate_into` contract
///
/// [`estimate_into`](Self::estimate_into) is the one required per-frame method; it writes into
/// a caller-owned [`Estimate`] so that a frame loop allocates nothing once warm (the
/// [`Pipeline`](crate::pipeline::Pipeline) keeps one buffer per run).
/// [`estimate`](Self::estimate) is provided: it calls `estimate_into` on a fresh
/// [`Estimate::empty`] and returns it, so both give the same result.
///
/// * `out` may hold anything on entry — an [`Estimate::empty`] of any geometry, the previous
///   frame's estimate, another estimator's. On `Ok(())` **every** field describes this frame:
///   first return and grid (R, A) of [`geometry`](Self::geometry), `distribution` and `log_odds`
///   `Some` where the method has them and `None` otherwise (a stale one must be cleared).
///   Buffers whose shape already fits are reused ([`Estimate::prepare`],
///   [`Estimate::log_odds_buffer`]).
/// * On `Err` the contents of `out` are unspecified; the estimator's history may have been
///   updated partly, so callers that continue the sequence should [`reset`](Self::reset) it.
/// * `radar_ogm::testkit::check_estimator` checks that `estimate_into` on a reused, dirty buffer
///   gives exactly what `estimate` gives.
pub trait OccupancyEstimator: Send {
    /// Registry name of the method (e.g. `"cfar-ism"`).
    fn name(&self) -> &str;
    /// The geometry the estimator works on; inputs must match it.
    fn geometry(&self) -> &PolarGeometry;
    /// Estimate one frame into a caller-owned buffer (see the trait docs for the contract).
    /// Frames must come in increasing time within a sequence; a cube that does not match
    /// [`geometry`](Self::geometry) is an error.
    fn estimate_into(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> Result<()>;
    /// Estimate one frame into a new [`Estimate`] (allocates; calls
    /// [`estimate_into`](Self::estimate_into)).
    fn estimate(&mut self, input: &EstimatorInput<'_>) -> Result<Estimate> {
        let mut out = Estimate::empty(self.geometry());
        self.estimate_into(input, &mut out)?;
        Ok(out)
    }
    /// Forget all history (start of a new sequence).
    fn reset(&mut self);
}

impl<T: OccupancyEstimator + ?Sized> OccupancyEstimator for Box<T> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn geometry(&self) -> &PolarGeometry {
        (**self).geometry()
    }
    fn estimate_into(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> Result<()> {
        (**self).estimate_into(input, out)
    }
    fn estimate(&mut self, input: &EstimatorInput<'_>) -> Result<Estimate> {
        (**self).estimate(input)
    }
    fn reset(&mut self) {
        (**self).reset()
    }
}

/// Serde config naming an estimator and its parameters:
/// `{"kind": "cfar-ism", "params": {...}}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorConfig {
    /// Registry name.
    pub kind: String,
    /// Method parameters (the plugin's own `…Params` type, as JSON); `null` = defaults.
    #[serde(default)]
    pub params: serde_json::Value,
}

/// A factory: (parameters as JSON, geometry) → estimator.
pub type EstimatorFactory =
    Box<dyn Fn(&serde_json::Value, &PolarGeometry) -> Result<Box<dyn OccupancyEstimator>> + Send + Sync>;

/// Builds estimators by name. The core registers nothing heavy; each plugin exposes a
/// `register(&mut EstimatorRegistry)` function.
#[derive(Default)]
pub struct EstimatorRegistry {
    factories: BTreeMap<String, EstimatorFactory>,
}

impl EstimatorRegistry {
    /// An empty registry.
    pub fn new() -> Self {
        Self::default()
    }
    /// Register (or replace) a factory under a name.
    pub fn register(&mut self, name: impl Into<String>, factory: EstimatorFactory) {
        self.factories.insert(name.into(), factory);
    }
    /// Registered names, sorted.
    pub fn names(&self) -> Vec<String> {
        self.factories.keys().cloned().collect()
    }
    /// Build an estimator from a config.
    pub fn build(&self, config: &EstimatorConfig, geometry: &PolarGeometry) -> Result<Box<dyn OccupancyEstimator>> {
        let factory = self
            .factories
            .get(&config.kind)
            .ok_or_else(|| Error::UnknownEstimator { name: config.kind.clone(), known: self.names() })?;
        factory(&config.params, geometry)
    }
    /// Build from a JSON string.
    pub fn build_from_json(&self, json: &str, geometry: &PolarGeometry) -> Result<Box<dyn OccupancyEstimator>> {
        let config: EstimatorConfig = crate::json::from_str(json, "estimator config")?;
        self.build(&config, geometry)
    }
}

/// Decode a plugin's parameters from JSON (`null` → `Default`).
pub fn params_from_json<P: serde::de::DeserializeOwned + Default>(what: &str, value: &serde_json::Value) -> Result<P> {
    if value.is_null() {
        return Ok(P::default());
    }
    crate::json::from_value(value.clone(), &format!("{what} parameters"))
}
