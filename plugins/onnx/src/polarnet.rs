//! `polarnet`: the PolarNet-style open-space model (thesis §3.2.2): Doppler-max map →
//! open-space probability → first return = nearest non-open valid cell per column (all open →
//! no-hit) → three-state grid.

use std::path::PathBuf;

use ndarray::Array2;
use radar_ogm::convert::open_grid_to_first_return;
use radar_ogm::render::polar::{render_hard_into_with, NoHit};
use radar_ogm::{Estimate, EstimatorInput, OccupancyEstimator, PolarGeometry, ValidMask};
use serde::{Deserialize, Serialize};

use crate::common::{check_input, check_model_path, doppler_max};
use crate::error::{OnnxError, Result};
use crate::model::{ModelKind, OnnxModel};
use crate::runtime::SessionParams;

/// Registry name.
pub const POLARNET: &str = "polarnet";

/// Parameters of [`PolarNetEstimator`] (`{"kind": "polarnet", "params": {...}}`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PolarNetParams {
    /// The ONNX model (kind `polarnet`).
    pub model: PathBuf,
    /// Session options.
    pub session: SessionParams,
    /// A cell is open when σ(open_logit) > this probability (in (0, 1); default 0.5).
    pub open_threshold: f64,
}

impl Default for PolarNetParams {
    fn default() -> Self {
        PolarNetParams {
            model: PathBuf::from("models/polarnet.onnx"),
            session: SessionParams::default(),
            open_threshold: 0.5,
        }
    }
}

impl PolarNetParams {
    /// Check the parameters.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        check_model_path(&format!("{prefix}.model"), &self.model)?;
        if !(self.open_threshold > 0.0 && self.open_threshold < 1.0) {
            return Err(OnnxError::params(
                format!("{prefix}.open_threshold"),
                format!("{} is not in (0, 1)", self.open_threshold),
            ));
        }
        self.session.validate(&format!("{prefix}.session"))
    }
}

/// The PolarNet-style estimator. The estimate has no distribution and no log-odds; its grid is
/// the hard render of the first return (no-hit columns free).
#[derive(Debug)]
pub struct PolarNetEstimator {
    geometry: PolarGeometry,
    model: OnnxModel,
    input: Vec<f32>,
    open: Array2<bool>,
    mask: ValidMask,
    logit_threshold: f32,
}

impl PolarNetEstimator {
    /// Validate the parameters, load and check the model for `geometry`.
    pub fn new(params: &PolarNetParams, geometry: &PolarGeometry) -> Result<Self> {
        params.validate(POLARNET)?;
        let model = OnnxModel::load(&params.model, ModelKind::PolarNet, geometry, &params.session)?;
        let input = vec![0.0; model.input_len()];
        let p = params.open_threshold;
        Ok(PolarNetEstimator {
            geometry: geometry.clone(),
            model,
            input,
            open: Array2::from_elem(geometry.grid_shape(), false),
            mask: ValidMask::from_geometry(geometry),
            logit_threshold: (p / (1.0 - p)).ln() as f32,
        })
    }
    /// The open-space grid (R, A) of the last frame (true = open).
    pub fn last_open(&self) -> &Array2<bool> {
        &self.open
    }
    /// The model's raw open-space logits on one cube ((R, A), row-major), for parity checks.
    pub fn logits(&mut self, input: &EstimatorInput<'_>) -> Result<&[f32]> {
        check_input(POLARNET, input, &self.geometry)?;
        doppler_max(input.cube.as_slice(), input.cube.dim(), &mut self.input);
        self.model.run(&self.input)
    }
}

impl OccupancyEstimator for PolarNetEstimator {
    fn name(&self) -> &str {
        POLARNET
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn estimate_into(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> radar_ogm::Result<()> {
        let threshold = self.logit_threshold;
        check_input(POLARNET, input, &self.geometry)?;
        doppler_max(input.cube.as_slice(), input.cube.dim(), &mut self.input);
        let logits = self.model.run(&self.input)?;
        for (o, &l) in self.open.iter_mut().zip(logits) {
            *o = l > threshold;
        }
        out.prepare(&self.geometry);
        out.first_return = open_grid_to_first_return(&self.open, &self.mask)?;
        render_hard_into_with(&out.first_return, NoHit::Free, &mut out.grid)?;
        out.distribution = None;
        out.log_odds = None;
        Ok(())
    }
    fn reset(&mut self) {}
}
