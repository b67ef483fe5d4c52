//! # radar-ogm
//!
//! Radar-only **first-return occupancy grid mapping** on the radar's own polar range–azimuth
//! grid, supervised offline by LiDAR (the system of the thesis "LiDAR-Supervised First-Return
//! Occupancy Grid Mapping for Automotive Radar on the RaDelft Dataset").
//!
//! Per azimuth column the world is summarised by its **first return**: free space up to the
//! nearest obstacle, the obstacle, unknown behind it — or *no-hit* (the whole column free).
//!
//! ## The pipeline
//!
//! ```text
//! FrameSource ──► RadarFrontend ──► OccupancyEstimator ──► GridRenderer ──► metrics
//! (sim, RaDelft)  (ADC → RdaCube)   (CFAR-ISM, ONNX, …)    (polar, BEV, ROS)  (IoU, MAE)
//!       │
//!       └─ LiDAR sweep ──► GroundSegmenter ──► labels (first-return target, valid mask)
//! ```
//!
//! * A [`FrameSource`] yields [`SensorFrame`]s in time order: radar data (an [`AdcFrame`] or an
//!   [`RdaCube`]), an optional LiDAR sweep, and access to the [`OdometryTrack`].
//! * A [`RadarFrontend`] turns ADC samples into an [`RdaCube`] (linear magnitude, (R, D, A)) on
//!   a [`PolarGeometry`] derived from a [`SensorConfig`].
//! * An [`OccupancyEstimator`] — the plugin trait — turns a cube (and optionally the vehicle
//!   pose) into an [`Estimate`]: a [`FirstReturn`] per column, a [`ThreeStateGrid`] and, where
//!   the method has them, a [`FirstReturnDistribution`] or log-odds. Estimators are built by
//!   name from serde configs through an [`EstimatorRegistry`].
//! * A [`GridRenderer`] turns first returns into grids: [`PolarRenderer`] (soft and hard,
//!   thesis eqs. 3.29–3.36), [`BevRenderer`] (Cartesian bird's-eye view in the radar frame) and
//!   [`RosExporter`] (ROS `nav_msgs/OccupancyGrid`); see [`render`].
//! * [`metrics`] (thesis §3.2.4): an [`Evaluator`] compares a prediction with the LiDAR-derived
//!   target over the [`ValidMask`] only (IoU_free, IoU_unfree, mIoU, first-return MAE);
//!   [`SequenceMetrics`] and [`MetricsReport`] give sequence means and a comparison table.
//! * [`bootstrap`]: block-bootstrap confidence intervals of sequence metrics and of paired
//!   margins between two methods (a ratio of MAEs, a difference of mIoUs) over the same frames.
//! * [`pipeline`]: the one frame path — [`Pipeline`](pipeline::Pipeline) drives a source through
//!   an optional frontend, an estimator and the [`Evaluator`] frame by frame, with the labels of a
//!   [`LabelSource`](pipeline::LabelSource) (LiDAR [`Labeler`](labels::Labeler) or a scene's
//!   `first_return.npy`), reusing one buffer per stage, and reports per-frame metrics, time per
//!   stage and every skipped frame with its typed [`SkipReason`](pipeline::SkipReason).
//! * `testkit` (feature `testkit`): proptest strategies, fixtures, and the conformance suites
//!   every plugin runs: `check_estimator` (including `estimate_into` = `estimate`),
//!   `check_source` and `check_sources_agree` (including `next_frame_into` = `next_frame`).
//!
//! The two per-frame trait methods write into caller-owned buffers:
//! [`OccupancyEstimator::estimate_into`] (into an [`Estimate`]) and
//! [`FrameSource::next_frame_into`] (into a [`SensorFrame`]); `estimate` and `next_frame` are
//! provided on top of them.
//!
//! ## Conventions
//!
//! Radar frame x forward, y left, z up, metres, right-handed; azimuth θ = atan2(y, x) positive
//! to the left; range is slant range. Grids are (R, A): range rows, azimuth columns, column 0
//! the leftmost. Cube values are linear magnitude. Time is f64 seconds; poses are
//! `nalgebra::Isometry3<f64>` (world ← vehicle), extrinsics vehicle ← sensor. The no-hit
//! index of a column is R. See `DESIGN.md` for the full contract.
#![deny(missing_docs)]
// Library code returns typed errors instead of panicking (issue 16): an `unwrap`/`expect` or an
// index that could panic needs a targeted `allow` with the reason it cannot fail (numeric kernels
// carry a module-level `allow` stating the invariant that bounds their indices). Tests may unwrap.
#![cfg_attr(not(test), warn(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing))]

pub mod accumulate;
pub mod adc;
pub mod atomic;
pub mod bootstrap;
pub mod check;
pub mod convert;
pub mod cube;
pub mod dataset;
pub mod error;
pub mod estimator;
pub mod first_return;
pub mod frontend;
pub mod geometry;
pub mod grid;
pub mod grid_renderer;
pub mod ground;
pub mod json;
pub mod labels;
pub mod metrics;
pub mod npy;
pub mod odometry;
pub mod pipeline;
pub mod pointcloud;
pub mod render;
pub mod source;
#[cfg(feature = "testkit")]
pub mod testkit;
pub mod warp;

pub use adc::AdcFrame;
pub use cube::RdaCube;
pub use error::{Error, Result};
pub use estimator::{Estimate, EstimatorConfig, EstimatorInput, EstimatorRegistry, OccupancyEstimator};
pub use first_return::{FirstReturn, FirstReturnDistribution};
pub use frontend::RadarFrontend;
pub use geometry::{PolarGeometry, SensorConfig};
pub use grid::{CellState, SoftGrid, ThreeStateGrid, ValidMask};
pub use grid_renderer::GridRenderer;
pub use ground::{GroundLabels, GroundSegmenter, SegmenterMode};
pub use metrics::{Evaluator, FrameMetrics, MethodSummary, MetricsReport, SequenceMetrics};
pub use odometry::OdometryTrack;
pub use pointcloud::PointCloud;
pub use render::{BevRenderer, BevSpec, PolarRenderer, RosExporter};
pub use source::{FrameSource, LidarSweep, RadarData, SensorFrame};

/// The names most programs need.
pub mod prelude {
    pub use crate::{
        AdcFrame, CellState, Error, Estimate, EstimatorConfig, EstimatorInput, EstimatorRegistry, FirstReturn,
        FirstReturnDistribution, FrameSource, GridRenderer, GroundSegmenter, OccupancyEstimator, OdometryTrack,
        PointCloud, PolarGeometry, RadarData, RadarFrontend, RdaCube, Result, SensorConfig, SensorFrame, SoftGrid,
        ThreeStateGrid, ValidMask,
    };
}
