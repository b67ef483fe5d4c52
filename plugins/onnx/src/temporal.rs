//! `temporal`: streaming three-frame temporal fusion (thesis §3.2.3) over the two exported
//! graphs of DESIGN.md §5, `encoder` and `fusion_head`.
//!
//! Per frame the encoder runs **once**, on the new cube; its features (C, R, A) are cached and
//! reused for the next two frames, so a frame costs one encoder run plus the fusion head (the
//! thesis' no-cache version re-encodes all three frames). The head sees the features of
//! t−2, t−1, t (oldest first).
//!
//! **Warm-up.** The model was trained only on frames with two predecessors. Until two frames
//! are cached, the missing older slots are filled with the oldest features available: the first
//! frame of a sequence runs the head on (t, t, t), the second on (t−1, t−1, t); from the third
//! frame on, the head sees the true (t−2, t−1, t).
//!
//! **History.** [`reset`](OccupancyEstimator::reset) clears the cache. A time step larger than
//! `max_gap_s`, or time going backwards, clears it too, with a `log::warn!`, and the frame
//! starts a new warm-up.
#![allow(
    clippy::indexing_slicing,
    reason = "model shapes were checked by `check_shape` at load (4 and 5 axes), and the head-input buffer holds FRAMES slots of the cached feature length"
)]

use std::collections::VecDeque;
use std::path::PathBuf;

use radar_ogm::render::polar::NoHit;
use radar_ogm::{Estimate, EstimatorInput, OccupancyEstimator, PolarGeometry};
use serde::{Deserialize, Serialize};

use crate::common::{check_input, check_model_path, cube_to_dra, logits_to_estimate};
use crate::error::{OnnxError, Result};
use crate::model::{ModelKind, OnnxModel};
use crate::runtime::{SessionParams, ThreadPool};

/// Registry name.
pub const TEMPORAL: &str = "temporal";
/// Frames the fusion head sees (t−2, t−1, t).
pub const FRAMES: usize = 3;

/// Parameters of [`TemporalEstimator`] (`{"kind": "temporal", "params": {...}}`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TemporalParams {
    /// The encoder graph (kind `temporal_encoder`).
    pub encoder: PathBuf,
    /// The fusion-head graph (kind `temporal_fusion_head`).
    pub fusion_head: PathBuf,
    /// Session options (both graphs). Default: ONNX Runtime's, except `thread_pool: shared`:
    /// the two sessions alternate, and with pools of their own one's spinning threads steal the
    /// other's cores (measured on 2 cores: 51.5 ms per frame with own spinning pools, 24.5 ms
    /// with spinning off, 23.9 ms shared; `plugins/onnx/scripts/bench_vs_python.py`).
    pub session: SessionParams,
    /// A time step larger than this (s) clears the feature cache (> 0; default 0.5 s).
    pub max_gap_s: f64,
    /// How a no-hit column is rendered (default free, eq. 3.36).
    pub no_hit: NoHit,
}

impl Default for TemporalParams {
    fn default() -> Self {
        TemporalParams {
            encoder: PathBuf::from("models/temporal_encoder.onnx"),
            fusion_head: PathBuf::from("models/temporal_fusion_head.onnx"),
            session: SessionParams { thread_pool: ThreadPool::Shared, ..SessionParams::default() },
            max_gap_s: 0.5,
            no_hit: NoHit::Free,
        }
    }
}

impl TemporalParams {
    /// Check the parameters.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        check_model_path(&format!("{prefix}.encoder"), &self.encoder)?;
        check_model_path(&format!("{prefix}.fusion_head"), &self.fusion_head)?;
        if !(self.max_gap_s > 0.0 && self.max_gap_s.is_finite()) {
            return Err(OnnxError::params(format!("{prefix}.max_gap_s"), format!("{} is not > 0", self.max_gap_s)));
        }
        self.session.validate(&format!("{prefix}.session"))
    }
}

/// The streaming temporal-fusion estimator (see the module docs).
#[derive(Debug)]
pub struct TemporalEstimator {
    geometry: PolarGeometry,
    encoder: OnnxModel,
    head: OnnxModel,
    cube_input: Vec<f32>,
    head_input: Vec<f32>,
    /// Cached features, oldest first, at most [`FRAMES`] (the current frame's included).
    cache: VecDeque<Vec<f32>>,
    spare: Vec<Vec<f32>>,
    last_timestamp: Option<f64>,
    params: TemporalParams,
    encoder_runs: usize,
}

impl TemporalEstimator {
    /// Validate the parameters, load and check both graphs for `geometry` (the head's feature
    /// channel count must equal the encoder's).
    pub fn new(params: &TemporalParams, geometry: &PolarGeometry) -> Result<Self> {
        params.validate(TEMPORAL)?;
        let encoder = OnnxModel::load(&params.encoder, ModelKind::TemporalEncoder, geometry, &params.session)?;
        let head = OnnxModel::load(&params.fusion_head, ModelKind::TemporalFusionHead, geometry, &params.session)?;
        let channels = encoder.output_shape()[1];
        if head.input_shape()[2] != channels {
            return Err(OnnxError::model(
                &params.fusion_head,
                format!(
                    "fusion head takes {} feature channels, encoder `{}` gives {channels}",
                    head.input_shape()[2],
                    params.encoder.display()
                ),
            ));
        }
        Ok(TemporalEstimator {
            geometry: geometry.clone(),
            cube_input: vec![0.0; encoder.input_len()],
            head_input: vec![0.0; head.input_len()],
            encoder,
            head,
            cache: VecDeque::with_capacity(FRAMES),
            spare: Vec::new(),
            last_timestamp: None,
            params: params.clone(),
            encoder_runs: 0,
        })
    }
    /// Frames currently cached (0 ..= 3; the last estimate's frame included).
    pub fn cached_frames(&self) -> usize {
        self.cache.len()
    }
    /// Encoder runs since construction (one per successful frame).
    pub fn encoder_runs(&self) -> usize {
        self.encoder_runs
    }
    /// The loaded encoder graph.
    pub fn encoder(&self) -> &OnnxModel {
        &self.encoder
    }
    /// The loaded fusion-head graph.
    pub fn fusion_head(&self) -> &OnnxModel {
        &self.head
    }

    fn clear(&mut self, why: std::fmt::Arguments<'_>) {
        if !self.cache.is_empty() {
            log::warn!("temporal: clearing {} cached frame(s): {why}", self.cache.len());
        }
        self.spare.extend(self.cache.drain(..));
        self.last_timestamp = None;
    }

    /// One frame's logits (A × (R+1)), updating the cache.
    fn step(&mut self, input: &EstimatorInput<'_>) -> Result<()> {
        check_input(TEMPORAL, input, &self.geometry)?;
        let t = input.timestamp;
        if let Some(previous) = self.last_timestamp {
            if t <= previous {
                self.clear(format_args!("time went back from {previous} s to {t} s"));
            } else if t - previous > self.params.max_gap_s {
                let gap = self.params.max_gap_s;
                self.clear(format_args!("gap of {:.3} s exceeds max_gap_s = {gap} s", t - previous));
            }
        }
        cube_to_dra(input.cube.as_slice(), input.cube.dim(), &mut self.cube_input);
        let features = self.encoder.run(&self.cube_input)?;
        let mut slot = self.spare.pop().unwrap_or_default();
        slot.clear();
        slot.extend_from_slice(features);
        self.encoder_runs += 1;
        if self.cache.len() == FRAMES {
            if let Some(old) = self.cache.pop_front() {
                self.spare.push(old);
            }
        }
        self.cache.push_back(slot);
        self.last_timestamp = Some(t);
        // Head input slots t−2, t−1, t: missing older slots repeat the oldest cached frame.
        let n = self.cache.len();
        let len = self.cache[0].len();
        for k in 0..FRAMES {
            let source = (k + n).saturating_sub(FRAMES);
            self.head_input[k * len..(k + 1) * len].copy_from_slice(&self.cache[source]);
        }
        Ok(())
    }
}

impl OccupancyEstimator for TemporalEstimator {
    fn name(&self) -> &str {
        TEMPORAL
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn estimate_into(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> radar_ogm::Result<()> {
        self.step(input)?;
        let logits = self.head.run(&self.head_input)?;
        logits_to_estimate(logits, &self.geometry, self.params.no_hit, out).map_err(Into::into)
    }
    fn reset(&mut self) {
        self.spare.extend(self.cache.drain(..));
        self.last_timestamp = None;
    }
}
