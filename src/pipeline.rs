//! The frame path: the one place that carries frames from a [`FrameSource`] through an optional
//! [`RadarFrontend`], an [`OccupancyEstimator`] and the [`Evaluator`], frame by frame.
//!
//! ```text
//!  FrameSource::next_frame_into ──► one reused SensorFrame ─┬─ Cube ──────────────────────┐
//!   (sim, scene folder, RaDelft)                             └─ Adc ─► RadarFrontend ──► one reused RdaCube
//!                                                                                          │ shape + values checked
//!  OdometryTrack::pose_at(t) ─► vehicle pose ─────────────────────────────────────────────►│
//!                                                                                          ▼
//!                                            OccupancyEstimator::estimate_into ──► one reused Estimate
//!  LabelSource (LiDAR Labeler / scene first_return.npy) ──► target first return            │
//!                                                                                          ▼
//!                                 Evaluator (valid mask) ──► FrameMetrics + StageTimes ─► PipelineReport
//!  every frame that stops on the way ─► SkippedFrame { index, reason } ───────────────────► PipelineReport
//! ```
//!
//! A frame either reaches the metrics ([`FrameRecord`]) or is counted as skipped with a typed
//! [`SkipReason`] ([`SkippedFrame`]); there is no silent `continue`. After a skipped frame the next
//! frame is processed normally. A [`FrameEvent`] callback ([`Pipeline::run_with`]) sees every
//! frame as it finishes (the CLI puts a progress bar on it; a comparison can keep the
//! estimates).
//!
//! # Buffers
//!
//! The pipeline owns one [`SensorFrame`] (the source fills its cube or ADC buffer), one
//! [`RdaCube`] for the frontend, one [`Estimate`] and one target [`FirstReturn`], reused frame
//! after frame and run after run.
//!
//! # Estimator history at a skipped frame
//!
//! The estimator is [`reset`](OccupancyEstimator::reset) once at the start of every run. By
//! default ([`ResetPolicy::AfterEstimatorError`]) a skipped frame does **not** reset it:
//!
//! * a frame skipped *before* estimation (source error, non-increasing time, ADC without a
//!   frontend, frontend error, bad cube, pose outside the odometry) is simply absent: the
//!   estimator sees a time gap and applies its own rule (`cfar-ism` warps its history across the
//!   gap with the odometry and drops it when the gap exceeds its `max_gap_s`). Resetting here
//!   would throw away up to K frames of good evidence because of one bad frame;
//! * a frame skipped *after* estimation (no LiDAR sweep, no label, label or evaluation error) was
//!   estimated normally and is only not scored ([`SkippedFrame::estimated`] is true), so the
//!   history is the one a deployed estimator would have;
//! * after an estimator **error** the estimator is reset, because its history may have been
//!   updated halfway (see the `estimate_into` contract).
//!
//! [`ResetPolicy::Never`] and [`ResetPolicy::AfterEverySkip`] are the other choices.

use std::collections::BTreeMap;
use std::fmt;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::cube::RdaCube;
use crate::dataset::SceneReader;
use crate::error::{Error, Result};
use crate::estimator::{Estimate, EstimatorInput, OccupancyEstimator};
use crate::first_return::FirstReturn;
use crate::frontend::RadarFrontend;
use crate::geometry::PolarGeometry;
use crate::grid::ValidMask;
use crate::labels::Labeler;
use crate::metrics::{Evaluator, FrameMetrics, MethodSummary, SequenceMetrics};
use crate::source::{FrameSource, RadarData, SensorFrame};

/// Where the pipeline gets each frame's target first return and the valid mask.
///
/// Two ship: a LiDAR [`Labeler`] (labels each frame's sweep) and [`SceneLabels`] (a scene
/// folder's `first_return.npy` and `valid_mask.npy`).
pub trait LabelSource {
    /// Short name for reports (e.g. `"lidar"`, `"scene"`).
    fn name(&self) -> &str;
    /// The mask every metric is restricted to, (R, A).
    fn valid_mask(&self) -> Result<ValidMask>;
    /// Called once at the start of a run, before the first frame: check the source against the
    /// labels and start a new sequence. An error aborts the run.
    fn begin(&mut self, source: &dyn FrameSource) -> Result<()> {
        let _ = source;
        Ok(())
    }
    /// Write the target first return of `frame` into `out`, or say why this frame has none
    /// (the frame is then counted as skipped with that reason).
    fn label_into(&mut self, frame: &SensorFrame, out: &mut FirstReturn) -> std::result::Result<(), SkipReason>;
}

/// LiDAR supervision: each frame's sweep through the label pipeline. At
/// [`begin`](LabelSource::begin) the labeller checks the source's geometry, takes the source's
/// extrinsics when its parameters ask for it (`extrinsic_from_source`) and resets its sequential
/// state.
impl LabelSource for Labeler {
    fn name(&self) -> &str {
        "lidar"
    }
    fn valid_mask(&self) -> Result<ValidMask> {
        Ok(Labeler::valid_mask(self))
    }
    fn begin(&mut self, source: &dyn FrameSource) -> Result<()> {
        self.geometry().check_same(&format!("LiDAR labels for source `{}`", source.name()), source.geometry())?;
        if self.params().extrinsic_from_source {
            self.set_radar_from_lidar(source.radar_extrinsic().inverse() * source.lidar_extrinsic());
        }
        self.reset();
        Ok(())
    }
    fn label_into(&mut self, frame: &SensorFrame, out: &mut FirstReturn) -> std::result::Result<(), SkipReason> {
        let Some(sweep) = frame.lidar.as_ref() else { return Err(SkipReason::NoLidarSweep) };
        match self.label_sweep(&sweep.cloud) {
            Ok(label) => {
                *out = label.first_return;
                Ok(())
            }
            Err(e) => Err(SkipReason::LabelFailed { message: e.to_string() }),
        }
    }
}

/// Precomputed labels: one first return per frame index (a scene's `first_return.npy`) and the
/// valid mask. A frame whose index has no row is skipped with [`SkipReason::NoLabel`].
#[derive(Clone, Debug)]
pub struct SceneLabels {
    first_returns: Vec<FirstReturn>,
    mask: ValidMask,
}

impl SceneLabels {
    /// Labels from per-frame first returns (index = frame index) and a mask.
    pub fn new(first_returns: Vec<FirstReturn>, mask: ValidMask) -> Self {
        SceneLabels { first_returns, mask }
    }
    /// A scene folder's `first_return.npy` and `valid_mask.npy` (typed errors naming the file).
    pub fn from_scene(scene: &SceneReader) -> Result<Self> {
        Ok(SceneLabels { first_returns: scene.first_returns()?, mask: scene.valid_mask()? })
    }
    /// Number of labelled frames.
    pub fn len(&self) -> usize {
        self.first_returns.len()
    }
    /// Whether there is no label.
    pub fn is_empty(&self) -> bool {
        self.first_returns.is_empty()
    }
}

impl LabelSource for SceneLabels {
    fn name(&self) -> &str {
        "scene"
    }
    fn valid_mask(&self) -> Result<ValidMask> {
        Ok(self.mask.clone())
    }
    fn begin(&mut self, source: &dyn FrameSource) -> Result<()> {
        let (r, a) = source.geometry().grid_shape();
        self.mask.check_dim(&format!("scene labels' valid mask for source `{}`", source.name()), (r, a))?;
        if let Some((t, fr)) =
            self.first_returns.iter().enumerate().find(|(_, fr)| (fr.range_bins(), fr.azimuth_bins()) != (r, a))
        {
            return Err(Error::shape(
                format!("scene label of frame {t} for source `{}`", source.name()),
                format!("R = {r}, A = {a}"),
                format!("R = {}, A = {}", fr.range_bins(), fr.azimuth_bins()),
            ));
        }
        Ok(())
    }
    fn label_into(&mut self, frame: &SensorFrame, out: &mut FirstReturn) -> std::result::Result<(), SkipReason> {
        let Some(label) = self.first_returns.get(frame.index) else {
            return Err(SkipReason::NoLabel { labels: self.first_returns.len() });
        };
        out.reset_no_hit(label.azimuth_bins(), label.range_bins());
        for (azimuth_bin, &bin) in label.bins().iter().enumerate() {
            // In range by construction (same A, bin ≤ R).
            let _ = out.set(azimuth_bin, bin);
        }
        Ok(())
    }
}

/// Why a frame did not reach the metrics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reason", rename_all = "kebab-case")]
#[non_exhaustive]
pub enum SkipReason {
    /// The source could not produce the frame (a corrupt cube in a file, a failed synthesis);
    /// the source has moved past it.
    SourceFailed {
        /// The source's error.
        message: String,
    },
    /// The frame's timestamp is not finite or not after the previous frame's.
    TimeNotIncreasing {
        /// The previous frame's timestamp, s (NaN for the first frame).
        #[serde(with = "any_f64")]
        previous: f64,
        /// This frame's timestamp, s.
        #[serde(with = "any_f64")]
        timestamp: f64,
    },
    /// The frame carries ADC samples and the pipeline has no frontend.
    AdcWithoutFrontend,
    /// The frontend failed on the frame's ADC samples.
    FrontendFailed {
        /// The frontend's error.
        message: String,
    },
    /// The cube does not have the estimator's (R, D, A) shape.
    CubeShape {
        /// The estimator's shape.
        expected: String,
        /// The cube's shape.
        found: String,
    },
    /// A cube value is NaN, infinite or negative (cubes are linear magnitudes).
    InvalidCubeValue {
        /// The first offending cell, `(range r, doppler d, azimuth a)`.
        location: String,
        /// Its value.
        #[serde(with = "any_f64")]
        value: f64,
    },
    /// No vehicle pose: the frame's time lies outside the source's odometry track (only with
    /// [`PipelineOptions::require_pose`]).
    PoseOutsideOdometry {
        /// The frame's timestamp, s.
        #[serde(with = "any_f64")]
        timestamp: f64,
        /// First pose time, s.
        #[serde(with = "any_f64")]
        start: f64,
        /// Last pose time, s.
        #[serde(with = "any_f64")]
        end: f64,
    },
    /// The estimator returned an error.
    EstimatorFailed {
        /// The estimator's error.
        message: String,
    },
    /// LiDAR labels were asked for and the frame has no sweep.
    NoLidarSweep,
    /// The label source has no target for this frame index.
    NoLabel {
        /// How many frames the label source covers.
        labels: usize,
    },
    /// The label pipeline failed on the frame's sweep.
    LabelFailed {
        /// The label pipeline's error.
        message: String,
    },
    /// The metrics could not be computed (the estimate or target does not fit the mask).
    EvaluationFailed {
        /// The evaluator's error.
        message: String,
    },
}

/// The kind of a [`SkipReason`], without its details: the key of the skip counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum SkipKind {
    /// [`SkipReason::SourceFailed`].
    SourceFailed,
    /// [`SkipReason::TimeNotIncreasing`].
    TimeNotIncreasing,
    /// [`SkipReason::AdcWithoutFrontend`].
    AdcWithoutFrontend,
    /// [`SkipReason::FrontendFailed`].
    FrontendFailed,
    /// [`SkipReason::CubeShape`].
    CubeShape,
    /// [`SkipReason::InvalidCubeValue`].
    InvalidCubeValue,
    /// [`SkipReason::PoseOutsideOdometry`].
    PoseOutsideOdometry,
    /// [`SkipReason::EstimatorFailed`].
    EstimatorFailed,
    /// [`SkipReason::NoLidarSweep`].
    NoLidarSweep,
    /// [`SkipReason::NoLabel`].
    NoLabel,
    /// [`SkipReason::LabelFailed`].
    LabelFailed,
    /// [`SkipReason::EvaluationFailed`].
    EvaluationFailed,
}

impl SkipKind {
    /// The kebab-case name (as in the JSON report).
    pub fn as_str(self) -> &'static str {
        match self {
            SkipKind::SourceFailed => "source-failed",
            SkipKind::TimeNotIncreasing => "time-not-increasing",
            SkipKind::AdcWithoutFrontend => "adc-without-frontend",
            SkipKind::FrontendFailed => "frontend-failed",
            SkipKind::CubeShape => "cube-shape",
            SkipKind::InvalidCubeValue => "invalid-cube-value",
            SkipKind::PoseOutsideOdometry => "pose-outside-odometry",
            SkipKind::EstimatorFailed => "estimator-failed",
            SkipKind::NoLidarSweep => "no-lidar-sweep",
            SkipKind::NoLabel => "no-label",
            SkipKind::LabelFailed => "label-failed",
            SkipKind::EvaluationFailed => "evaluation-failed",
        }
    }
}

impl fmt::Display for SkipKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl SkipReason {
    /// The kind, for counting.
    pub fn kind(&self) -> SkipKind {
        match self {
            SkipReason::SourceFailed { .. } => SkipKind::SourceFailed,
            SkipReason::TimeNotIncreasing { .. } => SkipKind::TimeNotIncreasing,
            SkipReason::AdcWithoutFrontend => SkipKind::AdcWithoutFrontend,
            SkipReason::FrontendFailed { .. } => SkipKind::FrontendFailed,
            SkipReason::CubeShape { .. } => SkipKind::CubeShape,
            SkipReason::InvalidCubeValue { .. } => SkipKind::InvalidCubeValue,
            SkipReason::PoseOutsideOdometry { .. } => SkipKind::PoseOutsideOdometry,
            SkipReason::EstimatorFailed { .. } => SkipKind::EstimatorFailed,
            SkipReason::NoLidarSweep => SkipKind::NoLidarSweep,
            SkipReason::NoLabel { .. } => SkipKind::NoLabel,
            SkipReason::LabelFailed { .. } => SkipKind::LabelFailed,
            SkipReason::EvaluationFailed { .. } => SkipKind::EvaluationFailed,
        }
    }
}

impl fmt::Display for SkipReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SkipReason::SourceFailed { message } => write!(f, "source failed: {message}"),
            SkipReason::TimeNotIncreasing { previous, timestamp } => {
                write!(f, "timestamp {timestamp} s is not finite or not after {previous} s")
            }
            SkipReason::AdcWithoutFrontend => f.write_str("ADC frame but no frontend to turn it into a cube"),
            SkipReason::FrontendFailed { message } => write!(f, "frontend failed: {message}"),
            SkipReason::CubeShape { expected, found } => {
                write!(f, "cube shape {found}, the estimator needs {expected}")
            }
            SkipReason::InvalidCubeValue { location, value } => {
                write!(f, "cube value {value} at {location} (must be finite and ≥ 0)")
            }
            SkipReason::PoseOutsideOdometry { timestamp, start, end } => {
                write!(f, "no pose: {timestamp} s is outside the odometry track [{start} s, {end} s]")
            }
            SkipReason::EstimatorFailed { message } => write!(f, "estimator failed: {message}"),
            SkipReason::NoLidarSweep => f.write_str("no LiDAR sweep to label"),
            SkipReason::NoLabel { labels } => write!(f, "no label for this frame (labels cover {labels} frames)"),
            SkipReason::LabelFailed { message } => write!(f, "labelling failed: {message}"),
            SkipReason::EvaluationFailed { message } => write!(f, "evaluation failed: {message}"),
        }
    }
}

/// When the pipeline resets the estimator's history besides the start of a run (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ResetPolicy {
    /// Never: the estimator handles gaps and its own errors.
    Never,
    /// After an estimator error only (its history may be half-updated). The default.
    #[default]
    AfterEstimatorError,
    /// After every skipped frame, whatever the reason.
    AfterEverySkip,
}

/// Options of a [`Pipeline`] run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PipelineOptions {
    /// Skip frames whose time the odometry does not cover ([`SkipReason::PoseOutsideOdometry`]);
    /// with `false` they are estimated without a pose. Default true.
    pub require_pose: bool,
    /// When to reset the estimator besides the start of a run.
    pub reset: ResetPolicy,
    /// Stop at this many frames from the source (processed or skipped); `None` = all.
    pub max_frames: Option<usize>,
    /// Abort the run (with the last error) when the source fails this many frames in a row:
    /// a source whose errors do not advance it would otherwise never end. Default 8.
    pub max_consecutive_source_errors: usize,
}

impl Default for PipelineOptions {
    fn default() -> Self {
        PipelineOptions {
            require_pose: true,
            reset: ResetPolicy::AfterEstimatorError,
            max_frames: None,
            max_consecutive_source_errors: 8,
        }
    }
}

/// Wall time of each stage of one frame, ms.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimes {
    /// `next_frame_into` (reading or synthesising the frame).
    pub source_ms: f64,
    /// The frontend (0 for cube frames).
    pub frontend_ms: f64,
    /// The cube check (shape, finite, ≥ 0) and the pose look-up.
    pub check_ms: f64,
    /// `estimate_into`.
    pub estimate_ms: f64,
    /// The label source.
    pub label_ms: f64,
    /// The metrics.
    pub evaluate_ms: f64,
}

impl StageTimes {
    /// Sum of the stages, ms.
    pub fn total_ms(&self) -> f64 {
        self.source_ms + self.frontend_ms + self.check_ms + self.estimate_ms + self.label_ms + self.evaluate_ms
    }
    fn add(&mut self, other: &StageTimes) {
        self.source_ms += other.source_ms;
        self.frontend_ms += other.frontend_ms;
        self.check_ms += other.check_ms;
        self.estimate_ms += other.estimate_ms;
        self.label_ms += other.label_ms;
        self.evaluate_ms += other.evaluate_ms;
    }
    fn scaled(&self, factor: f64) -> StageTimes {
        StageTimes {
            source_ms: self.source_ms * factor,
            frontend_ms: self.frontend_ms * factor,
            check_ms: self.check_ms * factor,
            estimate_ms: self.estimate_ms * factor,
            label_ms: self.label_ms * factor,
            evaluate_ms: self.evaluate_ms * factor,
        }
    }
}

impl fmt::Display for StageTimes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "source {:.2} ms, frontend {:.2} ms, checks {:.2} ms, estimate {:.2} ms, labels {:.2} ms, metrics {:.2} ms \
             (total {:.2} ms)",
            self.source_ms,
            self.frontend_ms,
            self.check_ms,
            self.estimate_ms,
            self.label_ms,
            self.evaluate_ms,
            self.total_ms()
        )
    }
}

/// A frame that reached the metrics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    /// Frame index (the source's).
    pub index: usize,
    /// Radar timestamp, s.
    pub timestamp: f64,
    /// The frame's metrics.
    pub metrics: FrameMetrics,
    /// Time per stage.
    pub times: StageTimes,
}

/// A frame that did not reach the metrics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SkippedFrame {
    /// Frame index (for a source failure: the index the frame would have had, previous + 1).
    pub index: usize,
    /// Radar timestamp, s (NaN when the source failed before giving one).
    #[serde(with = "any_f64")]
    pub timestamp: f64,
    /// Whether the frame was given to the estimator (skipped at or after estimation: estimator
    /// error, labels, metrics).
    pub estimated: bool,
    /// Why.
    pub reason: SkipReason,
}

/// What a [`Pipeline`] run produced: per-frame metrics and times, and every skipped frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PipelineReport {
    /// The source's name.
    pub source: String,
    /// The estimator's name.
    pub estimator: String,
    /// The label source's name.
    pub labels: String,
    /// The geometry's name.
    pub geometry: String,
    /// Frames that reached the metrics, in order.
    pub frames: Vec<FrameRecord>,
    /// Frames that did not, in order.
    pub skipped: Vec<SkippedFrame>,
}

impl PipelineReport {
    /// Frames handled: processed plus skipped.
    pub fn frames_seen(&self) -> usize {
        self.frames.len() + self.skipped.len()
    }
    /// The processed frames' metrics as a sequence named after the estimator.
    pub fn sequence(&self) -> SequenceMetrics {
        SequenceMetrics { method: self.estimator.clone(), frames: self.frames.iter().map(|f| f.metrics).collect() }
    }
    /// Sequence means (thesis eqs. 3.72–3.73) over the processed frames; an error when no frame
    /// was processed.
    pub fn summary(&self) -> Result<MethodSummary> {
        self.sequence().summary()
    }
    /// Skipped frames per kind.
    pub fn skip_counts(&self) -> BTreeMap<SkipKind, usize> {
        let mut counts = BTreeMap::new();
        for s in &self.skipped {
            *counts.entry(s.reason.kind()).or_insert(0) += 1;
        }
        counts
    }
    /// Mean time per stage over the processed frames (zeros when none).
    pub fn mean_times(&self) -> StageTimes {
        let mut sum = StageTimes::default();
        for f in &self.frames {
            sum.add(&f.times);
        }
        sum.scaled(1.0 / self.frames.len().max(1) as f64)
    }
    /// Pretty JSON of the whole report.
    pub fn to_json(&self) -> Result<String> {
        serde_json::to_string_pretty(self).map_err(|source| Error::Json { what: "pipeline report".into(), source })
    }
    /// A printable account of the skipped frames: counts per kind and the first frame of each.
    pub fn skip_summary(&self) -> SkipSummary<'_> {
        SkipSummary(self)
    }
}

/// [`PipelineReport::skip_summary`]'s `Display`.
pub struct SkipSummary<'a>(&'a PipelineReport);

impl fmt::Display for SkipSummary<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let report = self.0;
        writeln!(
            f,
            "{} frame(s) seen: {} evaluated, {} skipped",
            report.frames_seen(),
            report.frames.len(),
            report.skipped.len()
        )?;
        for (kind, count) in report.skip_counts() {
            let first = report.skipped.iter().find(|s| s.reason.kind() == kind);
            match first {
                Some(s) => writeln!(f, "  {kind}: {count} (first: frame {}: {})", s.index, s.reason)?,
                None => writeln!(f, "  {kind}: {count}")?,
            }
        }
        Ok(())
    }
}

/// How one frame ended, as the [`FrameEvent`] callback sees it.
#[derive(Debug)]
pub enum FrameOutcome<'e> {
    /// The frame reached the metrics.
    Processed {
        /// Its metrics.
        metrics: &'e FrameMetrics,
        /// Its stage times.
        times: &'e StageTimes,
        /// The estimate (valid until the next frame).
        estimate: &'e Estimate,
        /// The target first return.
        target: &'e FirstReturn,
    },
    /// The frame was skipped.
    Skipped {
        /// Why.
        reason: &'e SkipReason,
        /// Whether the estimator saw it.
        estimated: bool,
    },
}

/// One finished frame, passed to the callback of [`Pipeline::run_with`].
#[derive(Debug)]
pub struct FrameEvent<'e> {
    /// Frames handled so far in this run, this one included.
    pub done: usize,
    /// Frames the run expects (the source's `len_hint`, capped by `max_frames`), if known.
    pub total: Option<usize>,
    /// The frame's index.
    pub index: usize,
    /// The frame's timestamp, s (NaN when the source failed before giving one).
    pub timestamp: f64,
    /// How it ended.
    pub outcome: FrameOutcome<'e>,
}

/// Drives frames from a source through an optional frontend, an estimator and the metrics
/// (module docs).
///
/// ```no_run
/// # use radar_ogm::prelude::*;
/// # use radar_ogm::pipeline::{Pipeline, SceneLabels};
/// # fn demo(source: &mut dyn FrameSource, estimator: &mut dyn OccupancyEstimator,
/// #         labels: &mut SceneLabels) -> radar_ogm::Result<()> {
/// let report = Pipeline::new(estimator, labels)
///     .run_with(source, |event| eprintln!("{}/{:?}", event.done, event.total))?;
/// println!("{}", report.skip_summary());
/// # Ok(()) }
/// ```
pub struct Pipeline<'a> {
    estimator: &'a mut dyn OccupancyEstimator,
    labels: &'a mut dyn LabelSource,
    frontend: Option<&'a mut dyn RadarFrontend>,
    options: PipelineOptions,
    frame: SensorFrame,
    cube: RdaCube,
    estimate: Estimate,
    target: FirstReturn,
}

impl<'a> Pipeline<'a> {
    /// A pipeline for cube frames (no frontend) with default options.
    pub fn new(estimator: &'a mut dyn OccupancyEstimator, labels: &'a mut dyn LabelSource) -> Self {
        let estimate = Estimate::empty(estimator.geometry());
        let (r, a) = estimator.geometry().grid_shape();
        Pipeline {
            estimator,
            labels,
            frontend: None,
            options: PipelineOptions::default(),
            frame: SensorFrame::empty(),
            cube: RdaCube::default(),
            estimate,
            target: FirstReturn::all_no_hit(a, r),
        }
    }
    /// Turn ADC frames into cubes with this frontend (without one, ADC frames are skipped with
    /// [`SkipReason::AdcWithoutFrontend`]). A plain `&mut` rather than an `Option` so that a
    /// frontend of any borrow coerces; with an `Option`, call it under `if let Some(f)`.
    pub fn frontend(mut self, frontend: &'a mut dyn RadarFrontend) -> Self {
        self.frontend = Some(frontend);
        self
    }
    /// Set the options.
    pub fn options(mut self, options: PipelineOptions) -> Self {
        self.options = options;
        self
    }

    fn check_geometries(&self, source: &dyn FrameSource) -> Result<()> {
        let expected = self.estimator.geometry();
        let check = |what: String, found: &PolarGeometry| -> Result<()> {
            if expected.same_grid(found) {
                Ok(())
            } else {
                Err(Error::GeometryMismatch { what, expected: expected.describe(), found: found.describe() })
            }
        };
        check(format!("source `{}` for estimator `{}`", source.name(), self.estimator.name()), source.geometry())?;
        if let Some(frontend) = self.frontend.as_deref() {
            check(format!("frontend for estimator `{}`", self.estimator.name()), frontend.geometry())?;
        }
        Ok(())
    }

    /// Run the whole source (or `max_frames` of it). Errors only for what stops the run before
    /// or beyond a single frame: mismatched geometries, a label source that refuses the source,
    /// an empty valid mask, or a source failing `max_consecutive_source_errors` frames in a row.
    pub fn run(&mut self, source: &mut dyn FrameSource) -> Result<PipelineReport> {
        self.run_with(source, |_| {})
    }

    /// [`run`](Self::run), calling `on_frame` after every frame, processed or skipped (a
    /// progress bar; keeping estimates, which are valid only during the call).
    pub fn run_with(
        &mut self,
        source: &mut dyn FrameSource,
        mut on_frame: impl FnMut(&FrameEvent<'_>),
    ) -> Result<PipelineReport> {
        self.check_geometries(source)?;
        self.labels.begin(source)?;
        let evaluator = Evaluator::new(self.estimator.geometry(), self.labels.valid_mask()?)?;
        self.estimator.reset();
        let total = match (source.len_hint(), self.options.max_frames) {
            (Some(n), Some(m)) => Some(n.min(m)),
            (n, None) => n,
            (None, Some(_)) => None,
        };
        let mut report = PipelineReport {
            source: source.name().to_owned(),
            estimator: self.estimator.name().to_owned(),
            labels: self.labels.name().to_owned(),
            geometry: self.estimator.geometry().name().to_owned(),
            frames: Vec::with_capacity(total.unwrap_or(0)),
            skipped: Vec::new(),
        };
        let radar_extrinsic = source.radar_extrinsic();
        let mut previous_time = f64::NAN;
        let mut next_index = 0usize;
        let mut consecutive_source_errors = 0usize;
        let Pipeline { estimator, labels, frontend, options, frame, cube, estimate, target } = self;
        let mut notify = |report: &PipelineReport, index: usize, timestamp: f64, outcome: FrameOutcome<'_>| {
            on_frame(&FrameEvent { done: report.frames_seen(), total, index, timestamp, outcome });
        };
        loop {
            if options.max_frames.is_some_and(|m| report.frames_seen() >= m) {
                break;
            }
            let mut times = StageTimes::default();
            let clock = Instant::now();
            match source.next_frame_into(frame) {
                Ok(false) => break,
                Ok(true) => consecutive_source_errors = 0,
                Err(e) => {
                    consecutive_source_errors += 1;
                    if consecutive_source_errors >= options.max_consecutive_source_errors.max(1) {
                        return Err(Error::plugin(
                            format!(
                                "pipeline: source `{}` failed {consecutive_source_errors} frames in a row (frames {}…)",
                                source.name(),
                                next_index + 1 - consecutive_source_errors
                            ),
                            e,
                        ));
                    }
                    let skipped = SkippedFrame {
                        index: next_index,
                        timestamp: f64::NAN,
                        estimated: false,
                        reason: SkipReason::SourceFailed { message: e.to_string() },
                    };
                    next_index += 1;
                    report.skipped.push(skipped);
                    if let Some(s) = report.skipped.last() {
                        notify(
                            &report,
                            s.index,
                            s.timestamp,
                            FrameOutcome::Skipped { reason: &s.reason, estimated: false },
                        );
                    }
                    if options.reset == ResetPolicy::AfterEverySkip {
                        estimator.reset();
                    }
                    continue;
                }
            }
            times.source_ms = ms_since(clock);
            let (index, timestamp) = (frame.index, frame.timestamp);
            next_index = index + 1;
            let outcome = process_frame(
                FrameStages {
                    estimator: &mut **estimator,
                    labels: &mut **labels,
                    frontend: frontend.as_deref_mut(),
                    evaluator: &evaluator,
                    options,
                    odometry_source: &*source,
                    radar_extrinsic,
                    previous_time,
                },
                frame,
                cube,
                estimate,
                target,
                &mut times,
            );
            match outcome {
                Ok(metrics) => {
                    previous_time = timestamp;
                    report.frames.push(FrameRecord { index, timestamp, metrics, times });
                    if let Some(record) = report.frames.last() {
                        notify(
                            &report,
                            index,
                            timestamp,
                            FrameOutcome::Processed {
                                metrics: &record.metrics,
                                times: &record.times,
                                estimate,
                                target,
                            },
                        );
                    }
                }
                Err((reason, estimated)) => {
                    // A frame the estimator saw advances the time line whatever happened after.
                    if estimated {
                        previous_time = timestamp;
                    }
                    let reset = match options.reset {
                        ResetPolicy::Never => false,
                        ResetPolicy::AfterEstimatorError => reason.kind() == SkipKind::EstimatorFailed,
                        ResetPolicy::AfterEverySkip => true,
                    };
                    if reset {
                        estimator.reset();
                    }
                    report.skipped.push(SkippedFrame { index, timestamp, estimated, reason });
                    if let Some(s) = report.skipped.last() {
                        notify(&report, index, timestamp, FrameOutcome::Skipped { reason: &s.reason, estimated });
                    }
                }
            }
        }
        Ok(report)
    }
}

/// Serde for an f64 that may be NaN or infinite (a NaN cube value, an unknown timestamp): a JSON
/// number when finite, else the string `"NaN"`, `"inf"` or `"-inf"` — plain serde_json would
/// write `null` and then refuse to read it back.
mod any_f64 {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(value: &f64, serializer: S) -> Result<S::Ok, S::Error> {
        if value.is_finite() {
            serializer.serialize_f64(*value)
        } else if value.is_nan() {
            serializer.serialize_str("NaN")
        } else if *value > 0.0 {
            serializer.serialize_str("inf")
        } else {
            serializer.serialize_str("-inf")
        }
    }

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Repr {
        Number(f64),
        Text(String),
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
        match Repr::deserialize(deserializer)? {
            Repr::Number(v) => Ok(v),
            Repr::Text(t) => match t.as_str() {
                "NaN" => Ok(f64::NAN),
                "inf" => Ok(f64::INFINITY),
                "-inf" => Ok(f64::NEG_INFINITY),
                other => Err(serde::de::Error::custom(format!(
                    "expected a number, \"NaN\", \"inf\" or \"-inf\", got {other:?}"
                ))),
            },
        }
    }
}

fn ms_since(clock: Instant) -> f64 {
    clock.elapsed().as_secs_f64() * 1e3
}

/// The per-frame collaborators of [`process_frame`].
struct FrameStages<'s, 'o> {
    estimator: &'s mut (dyn OccupancyEstimator + 'o),
    labels: &'s mut (dyn LabelSource + 'o),
    frontend: Option<&'s mut (dyn RadarFrontend + 'o)>,
    evaluator: &'s Evaluator,
    options: &'s PipelineOptions,
    odometry_source: &'s dyn FrameSource,
    radar_extrinsic: nalgebra::Isometry3<f64>,
    previous_time: f64,
}

/// One frame after the source: frontend, checks, pose, estimate, label, metrics. `Err` carries
/// the skip reason and whether the estimator saw the frame.
fn process_frame(
    stages: FrameStages<'_, '_>,
    frame: &SensorFrame,
    cube_buffer: &mut RdaCube,
    estimate: &mut Estimate,
    target: &mut FirstReturn,
    times: &mut StageTimes,
) -> std::result::Result<FrameMetrics, (SkipReason, bool)> {
    let FrameStages {
        estimator,
        labels,
        frontend,
        evaluator,
        options,
        odometry_source,
        radar_extrinsic,
        previous_time,
    } = stages;
    let timestamp = frame.timestamp;
    if !(timestamp.is_finite() && (previous_time.is_nan() || timestamp > previous_time)) {
        return Err((SkipReason::TimeNotIncreasing { previous: previous_time, timestamp }, false));
    }
    let geometry = estimator.geometry();
    let cube: &RdaCube = match &frame.radar {
        RadarData::Cube(cube) => cube,
        RadarData::Adc(adc) => {
            let Some(frontend) = frontend else { return Err((SkipReason::AdcWithoutFrontend, false)) };
            let clock = Instant::now();
            if cube_buffer.dim() != frontend.geometry().cube_shape() {
                *cube_buffer = RdaCube::zeros(frontend.geometry());
            }
            let result = frontend.process(adc, cube_buffer);
            times.frontend_ms = ms_since(clock);
            if let Err(e) = result {
                return Err((SkipReason::FrontendFailed { message: e.to_string() }, false));
            }
            cube_buffer
        }
    };
    let clock = Instant::now();
    let expected = geometry.cube_shape();
    if cube.dim() != expected {
        return Err((
            SkipReason::CubeShape { expected: format!("{expected:?} (R, D, A)"), found: format!("{:?}", cube.dim()) },
            false,
        ));
    }
    if let Some((i, &v)) = cube.as_slice().iter().enumerate().find(|(_, v)| !(v.is_finite() && **v >= 0.0)) {
        let (_, d, a) = expected;
        return Err((
            SkipReason::InvalidCubeValue {
                location: format!("(range {}, doppler {}, azimuth {})", i / (d * a), (i / a) % d, i % a),
                value: v as f64,
            },
            false,
        ));
    }
    let odometry = odometry_source.odometry();
    let vehicle_pose = match odometry.pose_at(timestamp) {
        Ok(pose) => Some(pose),
        Err(_) if options.require_pose => {
            let (start, end) = if odometry.is_empty() { (f64::NAN, f64::NAN) } else { odometry.span() };
            return Err((SkipReason::PoseOutsideOdometry { timestamp, start, end }, false));
        }
        Err(_) => None,
    };
    times.check_ms = ms_since(clock);

    let clock = Instant::now();
    let input = EstimatorInput { cube, timestamp, vehicle_pose, radar_extrinsic };
    let result = estimator.estimate_into(&input, estimate);
    times.estimate_ms = ms_since(clock);
    if let Err(e) = result {
        return Err((SkipReason::EstimatorFailed { message: e.to_string() }, true));
    }

    let clock = Instant::now();
    let labelled = labels.label_into(frame, target);
    times.label_ms = ms_since(clock);
    labelled.map_err(|reason| (reason, true))?;

    let clock = Instant::now();
    let metrics = evaluator.estimate(estimate, target);
    times.evaluate_ms = ms_since(clock);
    metrics.map_err(|e| (SkipReason::EvaluationFailed { message: e.to_string() }, true))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reports_round_trip_through_json_with_non_finite_values() {
        let report = PipelineReport {
            source: "s".into(),
            estimator: "e".into(),
            labels: "scene".into(),
            geometry: "compact".into(),
            frames: vec![],
            skipped: vec![
                SkippedFrame {
                    index: 0,
                    timestamp: f64::NAN,
                    estimated: false,
                    reason: SkipReason::SourceFailed { message: "gone".into() },
                },
                SkippedFrame {
                    index: 1,
                    timestamp: 0.1,
                    estimated: false,
                    reason: SkipReason::InvalidCubeValue {
                        location: "(range 1, doppler 2, azimuth 3)".into(),
                        value: f64::NEG_INFINITY,
                    },
                },
                SkippedFrame {
                    index: 2,
                    timestamp: 0.2,
                    estimated: false,
                    reason: SkipReason::TimeNotIncreasing { previous: f64::NAN, timestamp: f64::INFINITY },
                },
            ],
        };
        let json = report.to_json().unwrap();
        assert!(json.contains("\"reason\": \"invalid-cube-value\"") && json.contains("\"-inf\""), "{json}");
        let back: PipelineReport = serde_json::from_str(&json).unwrap();
        assert!(back.skipped[0].timestamp.is_nan());
        assert_eq!(back.skipped[1], report.skipped[1]);
        assert!(matches!(back.skipped[2].reason, SkipReason::TimeNotIncreasing { previous, timestamp }
            if previous.is_nan() && timestamp == f64::INFINITY));
        assert_eq!(back.skip_counts().len(), 3);
        let text = back.skip_summary().to_string();
        assert!(
            text.contains("3 frame(s) seen: 0 evaluated, 3 skipped") && text.contains("source-failed: 1"),
            "{text}"
        );
        assert!(back.summary().is_err(), "no processed frame: no sequence means");
    }
}
