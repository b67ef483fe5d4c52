//! `column-prior`: per azimuth column the median first return of the training scenes' LiDAR
//! labels (no-hit counts as R), predicted on every frame. No radar: it scores what the scene
//! layout alone gives (roads run ahead, buildings stand at the sides).
//!
//! The fitted prior is a small JSON file ([`ColumnPrior`], default `models/column_prior.json`):
//!
//! ```json
//! {"format": "radar_ogm.column_prior", "version": 1, "geometry": "compact",
//!  "range_bins": 128, "azimuth_bins": 64, "first_return": [128, 97, …],
//!  "training": {"data": "data/sim", "train_scenes": [1, 3, 4, 5, 7], "frames": 2500}}
//! ```
//!
//! Loading checks the format tag, the version, the geometry name and the (R, A) shape against
//! the estimator's geometry, and every value ≤ R.

use std::path::{Path, PathBuf};

use radar_ogm::{Estimate, EstimatorInput, FirstReturn, OccupancyEstimator, PolarGeometry};
use serde::{Deserialize, Serialize};

use crate::error::{BaselinesError, Result};
use crate::no_hit::constant_estimate;

/// Registry name.
pub const COLUMN_PRIOR: &str = "column-prior";
/// The `format` tag of a column-prior file.
pub const FORMAT: &str = "radar_ogm.column_prior";
/// The file-format version this crate writes and reads.
pub const VERSION: u32 = 1;

/// Per-column lower median (no-hit = R) over a set of labels on `geometry`.
///
/// Errors when there is no label or a label does not have the geometry's (R, A).
pub fn fit_column_prior(labels: &[&FirstReturn], geometry: &PolarGeometry) -> Result<FirstReturn> {
    let (r, a) = geometry.grid_shape();
    if labels.is_empty() {
        return Err(BaselinesError::NoTrainingFrames);
    }
    if let Some((k, bad)) = labels.iter().enumerate().find(|(_, f)| (f.range_bins(), f.azimuth_bins()) != (r, a)) {
        return Err(radar_ogm::Error::shape(
            format!("column prior: training label {k}"),
            format!("R = {r}, A = {a}"),
            format!("R = {}, A = {}", bad.range_bins(), bad.azimuth_bins()),
        )
        .into());
    }
    let mut column = Vec::with_capacity(labels.len());
    let mut out = Vec::with_capacity(a);
    for azimuth_bin in 0..a {
        column.clear();
        // Every label has `a` columns (checked above); a column without labels is no-hit (r).
        column.extend(labels.iter().filter_map(|f| f.bins().get(azimuth_bin).copied()));
        column.sort_unstable();
        out.push(column.get(column.len().saturating_sub(1) / 2).copied().unwrap_or(r));
    }
    Ok(FirstReturn::new(out, r)?)
}

/// A fitted column prior and its file format (module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColumnPrior {
    /// Always [`FORMAT`].
    pub format: String,
    /// File-format version ([`VERSION`]).
    pub version: u32,
    /// Geometry name.
    pub geometry: String,
    /// R.
    pub range_bins: usize,
    /// A.
    pub azimuth_bins: usize,
    /// Per-column first return (range bin; R = no-hit), A entries, column 0 leftmost.
    pub first_return: Vec<usize>,
    /// Provenance: data, scenes, frame count, command (free-form JSON).
    #[serde(default)]
    pub training: serde_json::Value,
}

impl ColumnPrior {
    /// Fit on `labels` (see [`fit_column_prior`]) with provenance `training`.
    pub fn fit(labels: &[&FirstReturn], geometry: &PolarGeometry, training: serde_json::Value) -> Result<Self> {
        let first_return = fit_column_prior(labels, geometry)?;
        Ok(ColumnPrior {
            format: FORMAT.into(),
            version: VERSION,
            geometry: geometry.name().into(),
            range_bins: geometry.range_bins(),
            azimuth_bins: geometry.azimuth_bins(),
            first_return: first_return.bins().to_vec(),
            training,
        })
    }

    /// Read a prior file and check it against `geometry` (module docs).
    pub fn load(path: &Path, geometry: &PolarGeometry) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| radar_ogm::Error::Io { path: path.to_path_buf(), source })?;
        let prior: ColumnPrior = radar_ogm::json::from_str_field(&text).map_err(|(field, e)| {
            BaselinesError::model(
                path,
                format!("not a column-prior file: {}: {e}", radar_ogm::json::describe("JSON", &field)),
            )
        })?;
        prior.check(path, geometry)?;
        Ok(prior)
    }

    /// Check format, version, geometry name, shape and values against `geometry`; `path` names
    /// the file in errors.
    pub fn check(&self, path: &Path, geometry: &PolarGeometry) -> Result<()> {
        if self.format != FORMAT {
            return Err(BaselinesError::model(path, format!("format is `{}`, expected `{FORMAT}`", self.format)));
        }
        if self.version != VERSION {
            return Err(BaselinesError::model(path, format!("version {}, this crate reads {VERSION}", self.version)));
        }
        let (r, a) = geometry.grid_shape();
        if self.geometry != geometry.name() || (self.range_bins, self.azimuth_bins) != (r, a) {
            return Err(BaselinesError::model(
                path,
                format!(
                    "fitted for geometry `{}` (R {}, A {}), the estimator's is `{}` (R {r}, A {a})",
                    self.geometry,
                    self.range_bins,
                    self.azimuth_bins,
                    geometry.name()
                ),
            ));
        }
        if self.first_return.len() != a {
            return Err(BaselinesError::model(
                path,
                format!("first_return has {} entries, A = {a}", self.first_return.len()),
            ));
        }
        if let Some((i, v)) = self.first_return.iter().enumerate().find(|(_, &v)| v > r) {
            return Err(BaselinesError::model(path, format!("first_return[{i}] = {v} exceeds R = {r} (no-hit)")));
        }
        Ok(())
    }

    /// The prior as a [`FirstReturn`].
    pub fn to_first_return(&self) -> Result<FirstReturn> {
        Ok(FirstReturn::new(self.first_return.clone(), self.range_bins)?)
    }

    /// Write as pretty JSON.
    pub fn save(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|source| radar_ogm::Error::Json { what: "column prior".into(), source })?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| radar_ogm::Error::Io { path: dir.to_path_buf(), source })?;
        }
        std::fs::write(path, text + "\n")
            .map_err(|source| radar_ogm::Error::Io { path: path.to_path_buf(), source })?;
        Ok(())
    }
}

/// Parameters of [`ColumnPriorEstimator`] (`{"kind": "column-prior", "params": {...}}`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ColumnPriorParams {
    /// The fitted prior file (relative to the working directory or absolute).
    pub model: PathBuf,
}

impl Default for ColumnPriorParams {
    fn default() -> Self {
        ColumnPriorParams { model: PathBuf::from("models/column_prior.json") }
    }
}

/// The `column-prior` estimator: the same first return on every frame (module docs).
#[derive(Clone, Debug)]
pub struct ColumnPriorEstimator {
    geometry: PolarGeometry,
    prior: ColumnPrior,
    first_return: FirstReturn,
}

impl ColumnPriorEstimator {
    /// Load and check the prior file of `params` for `geometry`.
    pub fn new(params: &ColumnPriorParams, geometry: &PolarGeometry) -> Result<Self> {
        if params.model.as_os_str().is_empty() {
            return Err(BaselinesError::params(format!("{COLUMN_PRIOR}.model"), "path is empty"));
        }
        let prior = ColumnPrior::load(&params.model, geometry)?;
        Self::from_prior(prior, geometry)
    }
    /// From a prior in memory (checked against `geometry`).
    pub fn from_prior(prior: ColumnPrior, geometry: &PolarGeometry) -> Result<Self> {
        prior.check(Path::new("<in memory>"), geometry)?;
        let first_return = prior.to_first_return()?;
        Ok(ColumnPriorEstimator { geometry: geometry.clone(), prior, first_return })
    }
    /// The prior.
    pub fn prior(&self) -> &ColumnPrior {
        &self.prior
    }
}

impl OccupancyEstimator for ColumnPriorEstimator {
    fn name(&self) -> &str {
        COLUMN_PRIOR
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn estimate_into(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> radar_ogm::Result<()> {
        constant_estimate(&self.geometry, input, &self.first_return, out)
    }
    fn reset(&mut self) {}
}
