//! `first-return`: the single-frame first-return model (thesis §3.2.3), any encoder variant
//! (DSE, Doppler-max, …: the variant lives inside the graph; the input is always the cube).

use std::path::PathBuf;

use radar_ogm::render::polar::{render_soft, NoHit};
use radar_ogm::{Estimate, EstimatorInput, OccupancyEstimator, PolarGeometry, SoftGrid};
use serde::{Deserialize, Serialize};

use crate::common::{check_input, check_model_path, cube_to_dra, logits_to_estimate};
use crate::error::Result;
use crate::model::{ModelKind, OnnxModel};
use crate::runtime::SessionParams;

/// Registry name.
pub const FIRST_RETURN: &str = "first-return";

/// Parameters of [`FirstReturnEstimator`] (`{"kind": "first-return", "params": {...}}`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FirstReturnParams {
    /// The ONNX model (kind `first_return`), relative to the working directory or absolute.
    pub model: PathBuf,
    /// Session options.
    pub session: SessionParams,
    /// How a no-hit column (argmax = R) is rendered: free (eq. 3.36, default) or unknown.
    pub no_hit: NoHit,
}

impl Default for FirstReturnParams {
    fn default() -> Self {
        FirstReturnParams {
            model: PathBuf::from("models/first_return.onnx"),
            session: SessionParams::default(),
            no_hit: NoHit::Free,
        }
    }
}

impl FirstReturnParams {
    /// Check the parameters (field names prefixed with `prefix`).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        check_model_path(&format!("{prefix}.model"), &self.model)?;
        self.session.validate(&format!("{prefix}.session"))
    }
}

/// Cube → (D, R, A) tensor (a reused buffer) → logits → [`radar_ogm::FirstReturnDistribution`]
/// → hard first return (argmax) → three-state grid (the core's hard renderer). The estimate
/// carries the distribution; [`soft_grid`](Self::soft_grid) renders it soft on request. No
/// history: every frame is independent.
#[derive(Debug)]
pub struct FirstReturnEstimator {
    geometry: PolarGeometry,
    model: OnnxModel,
    input: Vec<f32>,
    no_hit: NoHit,
}

impl FirstReturnEstimator {
    /// Validate the parameters, load and check the model for `geometry`.
    pub fn new(params: &FirstReturnParams, geometry: &PolarGeometry) -> Result<Self> {
        params.validate(FIRST_RETURN)?;
        let model = OnnxModel::load(&params.model, ModelKind::FirstReturn, geometry, &params.session)?;
        let input = vec![0.0; model.input_len()];
        Ok(FirstReturnEstimator { geometry: geometry.clone(), model, input, no_hit: params.no_hit })
    }
    /// The loaded model.
    pub fn model(&self) -> &OnnxModel {
        &self.model
    }
    /// The soft rendering (thesis eqs. 3.29–3.34) of an estimate's distribution, if it has one.
    pub fn soft_grid(estimate: &Estimate) -> Option<SoftGrid> {
        estimate.distribution.as_ref().map(render_soft)
    }
    /// The model's raw logits on one cube (A × (R+1), row-major), for parity checks.
    pub fn logits(&mut self, input: &EstimatorInput<'_>) -> Result<&[f32]> {
        check_input(FIRST_RETURN, input, &self.geometry)?;
        cube_to_dra(input.cube.as_slice(), input.cube.dim(), &mut self.input);
        self.model.run(&self.input)
    }
}

impl OccupancyEstimator for FirstReturnEstimator {
    fn name(&self) -> &str {
        FIRST_RETURN
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn estimate_into(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> radar_ogm::Result<()> {
        check_input(FIRST_RETURN, input, &self.geometry)?;
        cube_to_dra(input.cube.as_slice(), input.cube.dim(), &mut self.input);
        let logits = self.model.run(&self.input)?;
        logits_to_estimate(logits, &self.geometry, self.no_hit, out).map_err(Into::into)
    }
    fn reset(&mut self) {}
}
