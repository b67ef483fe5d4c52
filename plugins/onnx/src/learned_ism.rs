//! `learned-ism`: a learned inverse sensor model. Any estimator whose estimate carries a
//! first-return distribution (here `first-return` or `temporal`) gives per-frame evidence from
//! its **soft** rendering; the core's odometry-warped K-frame log-odds accumulator
//! ([`radar_ogm::accumulate::LogOddsAccumulator`]) fuses the last K frames into a multi-frame map.
//!
//! Per cell, with the soft rendering (P_free, P_occ, P_unknown) of the frame (thesis eqs.
//! 3.29–3.34), the evidence is
//!
//! ```text
//! e = clamp( ln( (P_occ + ½·P_unknown) / (P_free + ½·P_unknown) ), −e_max, +e_max )
//! ```
//!
//! i.e. the log-odds of "occupied" when the unknown mass is split evenly (a cell the model
//! calls unknown contributes nothing). The accumulated log-odds L (clamped to `bounds`) are
//! thresholded into free / occupied / unknown; the first return is the nearest occupied cell
//! per column and the grid its hard rendering. The estimate carries L (`log_odds`) and no
//! distribution. Poses: the input's radar pose (vehicle pose × extrinsic); a frame without a
//! pose is accumulated alone (history cleared, with a warning), as are frames after a time gap
//! larger than `max_gap_s` or a step back in time.

use ndarray::Array2;
use radar_ogm::accumulate::{LogOddsAccumulator, LogOddsBounds};
use radar_ogm::convert::{log_odds_to_states_into, nearest_occupied_into, StateThresholds};
use radar_ogm::render::polar::{render_hard_into_with, render_soft_into, NoHit};
use radar_ogm::{Estimate, EstimatorInput, OccupancyEstimator, PolarGeometry, SoftGrid, ThreeStateGrid};
use serde::{Deserialize, Serialize};

use crate::error::{OnnxError, Result};
use crate::first_return::{FirstReturnEstimator, FirstReturnParams};
use crate::temporal::{TemporalEstimator, TemporalParams};

/// Registry name.
pub const LEARNED_ISM: &str = "learned-ism";
/// Largest K accepted.
pub const MAX_FRAMES: usize = 1000;

/// The distribution-yielding estimator inside `learned-ism`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", content = "params", rename_all = "kebab-case", deny_unknown_fields)]
pub enum InnerEstimator {
    /// `first-return`.
    FirstReturn(FirstReturnParams),
    /// `temporal`.
    Temporal(TemporalParams),
}

impl Default for InnerEstimator {
    fn default() -> Self {
        InnerEstimator::FirstReturn(FirstReturnParams::default())
    }
}

/// Parameters of [`LearnedIsm`] (`{"kind": "learned-ism", "params": {...}}`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LearnedIsmParams {
    /// The inner estimator (`{"kind": "first-return" | "temporal", "params": {...}}`).
    pub inner: InnerEstimator,
    /// K, frames accumulated (the newest included; default 25, the thesis' multi-frame ISM).
    pub frames: usize,
    /// A time step larger than this (s) clears the history (default 0.5).
    pub max_gap_s: f64,
    /// Per-frame evidence bound e_max (log-odds, > 0; default 2.0, P 0.12 … 0.88).
    pub max_evidence: f32,
    /// Clamping bounds of the accumulated log-odds.
    pub bounds: LogOddsBounds,
    /// Probability thresholds into free / occupied / unknown.
    pub thresholds: StateThresholds,
    /// Rendering of columns without an occupied cell (default unknown: no evidence of free).
    pub no_hit: NoHit,
}

impl Default for LearnedIsmParams {
    fn default() -> Self {
        LearnedIsmParams {
            inner: InnerEstimator::default(),
            frames: 25,
            max_gap_s: 0.5,
            max_evidence: 2.0,
            bounds: LogOddsBounds::default(),
            thresholds: StateThresholds::default(),
            no_hit: NoHit::Unknown,
        }
    }
}

impl LearnedIsmParams {
    /// Check the accumulation parameters (the inner estimator checks its own).
    pub fn validate(&self) -> Result<()> {
        let p = LEARNED_ISM;
        if !(1..=MAX_FRAMES).contains(&self.frames) {
            return Err(OnnxError::params(
                format!("{p}.frames"),
                format!("{} is not in 1..={MAX_FRAMES}", self.frames),
            ));
        }
        if !(self.max_gap_s > 0.0 && self.max_gap_s.is_finite()) {
            return Err(OnnxError::params(format!("{p}.max_gap_s"), format!("{} is not > 0", self.max_gap_s)));
        }
        if !(self.max_evidence > 0.0 && self.max_evidence.is_finite()) {
            return Err(OnnxError::params(format!("{p}.max_evidence"), format!("{} is not > 0", self.max_evidence)));
        }
        self.bounds.validate().map_err(|e| prefixed(p, e))?;
        self.thresholds.validate().map_err(|e| prefixed(p, e))?;
        Ok(())
    }
}

fn prefixed(prefix: &str, e: radar_ogm::Error) -> OnnxError {
    match e {
        radar_ogm::Error::InvalidParams { field, reason } => OnnxError::params(format!("{prefix}.{field}"), reason),
        other => other.into(),
    }
}

/// The learned inverse sensor model (see the module docs).
pub struct LearnedIsm {
    inner: Box<dyn OccupancyEstimator>,
    geometry: PolarGeometry,
    params: LearnedIsmParams,
    accumulator: LogOddsAccumulator,
    inner_estimate: Estimate,
    soft: SoftGrid,
    evidence: Array2<f32>,
    states: ThreeStateGrid,
    poseless_history: bool,
}

impl std::fmt::Debug for LearnedIsm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LearnedIsm")
            .field("inner", &self.inner.name())
            .field("params", &self.params)
            .field("frames_stored", &self.accumulator.len())
            .finish()
    }
}

impl LearnedIsm {
    /// Build the inner estimator from the parameters, then the accumulator.
    pub fn new(params: &LearnedIsmParams, geometry: &PolarGeometry) -> Result<Self> {
        params.validate()?;
        let inner: Box<dyn OccupancyEstimator> = match &params.inner {
            InnerEstimator::FirstReturn(p) => Box::new(FirstReturnEstimator::new(p, geometry)?),
            InnerEstimator::Temporal(p) => Box::new(TemporalEstimator::new(p, geometry)?),
        };
        Self::with_inner(inner, params)
    }

    /// Wrap any estimator whose estimates carry a first-return distribution (checked per
    /// frame: one without is [`OnnxError::NoDistribution`]). `params.inner` is ignored.
    pub fn with_inner(inner: Box<dyn OccupancyEstimator>, params: &LearnedIsmParams) -> Result<Self> {
        params.validate()?;
        let geometry = inner.geometry().clone();
        let (r, a) = geometry.grid_shape();
        Ok(LearnedIsm {
            accumulator: LogOddsAccumulator::new(&geometry, params.frames, params.bounds)?,
            inner_estimate: Estimate::empty(&geometry),
            soft: SoftGrid::zeros(r, a),
            evidence: Array2::zeros((r, a)),
            states: ThreeStateGrid::filled(r, a, radar_ogm::CellState::Unknown),
            inner,
            geometry,
            params: params.clone(),
            poseless_history: false,
        })
    }

    /// The per-frame evidence (log-odds, (R, A)) of the last frame.
    pub fn last_evidence(&self) -> &Array2<f32> {
        &self.evidence
    }
    /// The inner estimator's estimate of the last frame.
    pub fn last_inner_estimate(&self) -> &Estimate {
        &self.inner_estimate
    }
    /// Frames in the history (≤ K).
    pub fn frames_stored(&self) -> usize {
        self.accumulator.len()
    }

    fn drop_history(&mut self, why: std::fmt::Arguments<'_>) {
        if !self.accumulator.is_empty() {
            log::warn!("learned-ism: resetting history of {} frame(s): {why}", self.accumulator.len());
        }
        self.accumulator.reset();
    }

    fn step(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> Result<()> {
        let t = input.timestamp;
        self.inner.estimate_into(input, &mut self.inner_estimate)?;
        let distribution = self
            .inner_estimate
            .distribution
            .as_ref()
            .ok_or_else(|| OnnxError::NoDistribution { name: self.inner.name().to_string() })?;
        render_soft_into(distribution, &mut self.soft)?;
        let e_max = self.params.max_evidence;
        for (((e, &free), &occ), &unk) in
            self.evidence.iter_mut().zip(&self.soft.free).zip(&self.soft.occupied).zip(&self.soft.unknown)
        {
            let num = (occ + 0.5 * unk).max(f32::MIN_POSITIVE);
            let den = (free + 0.5 * unk).max(f32::MIN_POSITIVE);
            *e = (num / den).ln().clamp(-e_max, e_max);
        }
        let pose = match input.radar_pose() {
            Some(p) => {
                if self.poseless_history {
                    self.drop_history(format_args!("frame at {t} s has a pose, the history has none"));
                    self.poseless_history = false;
                }
                p
            }
            None => {
                self.drop_history(format_args!("no pose at {t} s"));
                self.poseless_history = true;
                nalgebra::Isometry3::identity()
            }
        };
        if let Some(previous) = self.accumulator.latest_timestamp() {
            if t <= previous {
                self.drop_history(format_args!("time went back from {previous} s to {t} s"));
            } else if t - previous > self.params.max_gap_s {
                let gap = self.params.max_gap_s;
                self.drop_history(format_args!("gap of {:.3} s exceeds max_gap_s = {gap} s", t - previous));
            }
        }
        self.accumulator.push(self.evidence.view(), &pose, t)?;
        let (r, a) = self.geometry.grid_shape();
        out.prepare(&self.geometry);
        out.distribution = None;
        self.accumulator.accumulate_into(out.log_odds_buffer(r, a).view_mut())?;
        let accumulated = match out.log_odds.as_ref() {
            Some(l) => l.view(),
            None => {
                return Err(radar_ogm::Error::shape("learned-ism log-odds buffer", format!("({r}, {a})"), "none").into())
            }
        };
        log_odds_to_states_into(accumulated, &self.params.thresholds, &mut self.states)?;
        nearest_occupied_into(&self.states, &mut out.first_return);
        render_hard_into_with(&out.first_return, self.params.no_hit, &mut out.grid)?;
        Ok(())
    }
}

impl OccupancyEstimator for LearnedIsm {
    fn name(&self) -> &str {
        LEARNED_ISM
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn estimate_into(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> radar_ogm::Result<()> {
        self.step(input, out).map_err(Into::into)
    }
    fn reset(&mut self) {
        self.inner.reset();
        self.accumulator.reset();
        self.poseless_history = false;
    }
}
