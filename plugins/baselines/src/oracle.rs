//! `oracle`: **test / diagnostic only.** Answers each frame with its own label, looked up by
//! timestamp, so that it runs through exactly the path every estimator takes (crate docs).
#![allow(
    clippy::indexing_slicing,
    reason = "labels and timestamps are checked to have equal lengths at construction; indices are from searches over them"
)]

use std::path::{Path, PathBuf};

use radar_ogm::dataset::SceneReader;
use radar_ogm::{Estimate, EstimatorInput, FirstReturn, OccupancyEstimator, PolarGeometry};
use serde::{Deserialize, Serialize};

use crate::error::{BaselinesError, Result};
use crate::no_hit::constant_estimate;

/// Registry name.
pub const ORACLE: &str = "oracle";

/// Parameters of [`Oracle`] (`{"kind": "oracle", "params": {"scene": DIR}}`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OracleParams {
    /// The scene folder whose `first_return.npy` and `timestamps.npy` the oracle answers with.
    pub scene: PathBuf,
    /// Largest |Δt| (s) between an input timestamp and a label's for them to match (default
    /// 1 µs: the same frame).
    pub tolerance_s: Option<f64>,
}

/// The label oracle (module docs). Frames whose timestamp has no label are an error
/// ([`BaselinesError::NoLabel`]), never a guess.
#[derive(Clone, Debug)]
pub struct Oracle {
    geometry: PolarGeometry,
    scene: PathBuf,
    timestamps: Vec<f64>,
    labels: Vec<FirstReturn>,
    tolerance_s: f64,
}

impl Oracle {
    /// From timestamps (strictly increasing, s) and one label per timestamp; `scene` names the
    /// source in errors.
    pub fn new(
        geometry: &PolarGeometry,
        scene: impl Into<PathBuf>,
        timestamps: Vec<f64>,
        labels: Vec<FirstReturn>,
        tolerance_s: f64,
    ) -> Result<Self> {
        let scene = scene.into();
        if timestamps.len() != labels.len() {
            return Err(radar_ogm::Error::shape(
                format!("oracle labels of `{}`", scene.display()),
                format!("{} (one per timestamp)", timestamps.len()),
                labels.len(),
            )
            .into());
        }
        if let Some(i) = (1..timestamps.len())
            .find(|&i| timestamps[i].partial_cmp(&timestamps[i - 1]) != Some(std::cmp::Ordering::Greater))
        {
            return Err(radar_ogm::Error::NonMonotonicTime {
                what: format!("oracle timestamps of `{}`", scene.display()),
                index: i,
                previous: timestamps[i - 1],
                next: timestamps[i],
            }
            .into());
        }
        let (r, a) = geometry.grid_shape();
        if let Some((k, bad)) = labels.iter().enumerate().find(|(_, f)| (f.range_bins(), f.azimuth_bins()) != (r, a)) {
            return Err(radar_ogm::Error::shape(
                format!("oracle label {k} of `{}`", scene.display()),
                format!("R = {r}, A = {a}"),
                format!("R = {}, A = {}", bad.range_bins(), bad.azimuth_bins()),
            )
            .into());
        }
        if !(tolerance_s >= 0.0 && tolerance_s.is_finite()) {
            return Err(BaselinesError::params(format!("{ORACLE}.tolerance_s"), format!("{tolerance_s} is not ≥ 0")));
        }
        Ok(Oracle { geometry: geometry.clone(), scene, timestamps, labels, tolerance_s })
    }

    /// From [`OracleParams`]: the scene folder's labels and timestamps.
    pub fn from_params(params: &OracleParams, geometry: &PolarGeometry) -> Result<Self> {
        if params.scene.as_os_str().is_empty() {
            return Err(BaselinesError::params(format!("{ORACLE}.scene"), "no scene folder given"));
        }
        Self::from_scene(&params.scene, geometry, params.tolerance_s.unwrap_or(1e-6))
    }

    /// From a scene folder.
    pub fn from_scene(dir: &Path, geometry: &PolarGeometry, tolerance_s: f64) -> Result<Self> {
        let reader = SceneReader::open(dir)?;
        geometry.check_same(&format!("oracle scene `{}`", dir.display()), &reader.meta().geometry)?;
        let labels = reader.first_returns()?;
        Self::new(geometry, dir, reader.timestamps().to_vec(), labels, tolerance_s)
    }

    fn label_at(&self, timestamp: f64) -> Result<&FirstReturn> {
        let i = self.timestamps.partition_point(|&t| t < timestamp);
        let best =
            [i.checked_sub(1), Some(i)].into_iter().flatten().filter(|&k| k < self.timestamps.len()).min_by(
                |&x, &y| (self.timestamps[x] - timestamp).abs().total_cmp(&(self.timestamps[y] - timestamp).abs()),
            );
        match best {
            Some(k) if (self.timestamps[k] - timestamp).abs() <= self.tolerance_s => Ok(&self.labels[k]),
            _ => Err(BaselinesError::NoLabel { scene: self.scene.clone(), timestamp, frames: self.labels.len() }),
        }
    }
}

impl OccupancyEstimator for Oracle {
    fn name(&self) -> &str {
        ORACLE
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn estimate_into(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> radar_ogm::Result<()> {
        let label = self.label_at(input.timestamp)?;
        constant_estimate(&self.geometry, input, label, out)
    }
    fn reset(&mut self) {}
}
