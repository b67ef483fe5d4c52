//! Evaluation metrics of thesis §3.2.4, restricted to the valid mask.
//!
//! Per frame n:
//!
//! * **IoU_free**, **IoU_unfree** (eq. 3.68): cells are binarised into free and unfree
//!   (= occupied ∪ unknown, eq. 3.67); for each class c, IoU_c = TP_c / (TP_c + FP_c + FN_c),
//!   counting only cells with M(r, θ) = 1.
//! * **mIoU** = (IoU_free + IoU_unfree) / 2 (eq. 3.69).
//! * **First-return MAE** (eqs. 3.70–3.71): e_θ = |t̂_θ − t_θ|·Δr in metres, averaged over the
//!   valid azimuth columns Θ_valid (columns with at least one valid cell). No-hit is index R,
//!   so a no-hit column predicted at bin k costs (R − k)·Δr and vice versa.
//!
//! Over a sequence of N frames: the mean of each per-frame quantity (eq. 3.72) and the
//! **population** variance (divide by N) of the per-frame MAE (eq. 3.73).
//!
//! ## Frames where a class is absent
//!
//! If no valid cell is of class c in the target *and* none in the prediction, eq. 3.68 is 0/0.
//! We define IoU_c = 1 for that frame: prediction and target agree exactly on the class (there
//! is nothing to get wrong), and a perfect prediction then scores IoU 1 on every frame. (If
//! only one of the two has the class, the union is non-empty and IoU_c = 0 as eq. 3.68 gives.)
//! Such frames are flagged ([`FrameMetrics::free_absent`], [`FrameMetrics::unfree_absent`]),
//! they count in the sequence means **with the value 1** like any other frame, and the summary
//! reports how many there were ([`MethodSummary::frames_without_free`],
//! [`MethodSummary::frames_without_unfree`]). No metric is ever NaN: an empty valid mask or a
//! sequence with no frames is an error instead.
#![allow(
    clippy::indexing_slicing,
    reason = "prediction and target are checked to have the same (R, A) shape, and valid columns are < A, before any index is taken"
)]

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::estimator::Estimate;
use crate::first_return::FirstReturn;
use crate::geometry::PolarGeometry;
use crate::grid::{CellState, ThreeStateGrid, ValidMask};
use crate::render::polar::hard_state;

/// Confusion counts of the free/unfree binarisation over the valid cells of one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct IouCounts {
    /// Valid cells free in both prediction and target (TP_free).
    pub free_free: u64,
    /// Valid cells predicted free, target unfree (FP_free = FN_unfree).
    pub free_unfree: u64,
    /// Valid cells predicted unfree, target free (FN_free = FP_unfree).
    pub unfree_free: u64,
    /// Valid cells unfree in both (TP_unfree).
    pub unfree_unfree: u64,
}

impl IouCounts {
    fn add(&mut self, predicted: CellState, target: CellState) {
        match (predicted.is_unfree(), target.is_unfree()) {
            (false, false) => self.free_free += 1,
            (false, true) => self.free_unfree += 1,
            (true, false) => self.unfree_free += 1,
            (true, true) => self.unfree_unfree += 1,
        }
    }
    /// Number of cells counted.
    pub fn total(&self) -> u64 {
        self.free_free + self.free_unfree + self.unfree_free + self.unfree_unfree
    }
    /// IoU_free = TP / (TP + FP + FN); 1 if the union is empty (see the module docs).
    pub fn iou_free(&self) -> f64 {
        ratio_or_one(self.free_free, self.free_free + self.free_unfree + self.unfree_free)
    }
    /// IoU_unfree = TP / (TP + FP + FN); 1 if the union is empty (see the module docs).
    pub fn iou_unfree(&self) -> f64 {
        ratio_or_one(self.unfree_unfree, self.unfree_unfree + self.free_unfree + self.unfree_free)
    }
    /// Whether no counted cell is free in either prediction or target.
    pub fn free_absent(&self) -> bool {
        self.free_free + self.free_unfree + self.unfree_free == 0
    }
    /// Whether no counted cell is unfree in either prediction or target.
    pub fn unfree_absent(&self) -> bool {
        self.unfree_unfree + self.free_unfree + self.unfree_free == 0
    }
}

fn ratio_or_one(numerator: u64, denominator: u64) -> f64 {
    if denominator == 0 {
        1.0
    } else {
        numerator as f64 / denominator as f64
    }
}

/// The metrics of one frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameMetrics {
    /// IoU of the free class over valid cells, in [0, 1].
    pub iou_free: f64,
    /// IoU of the unfree class (occupied ∪ unknown) over valid cells, in [0, 1].
    pub iou_unfree: f64,
    /// (IoU_free + IoU_unfree) / 2.
    pub miou: f64,
    /// First-return mean absolute error over valid columns, m (≥ 0).
    pub mae_m: f64,
    /// True if no valid cell is free in prediction or target (IoU_free set to 1).
    pub free_absent: bool,
    /// True if no valid cell is unfree in prediction or target (IoU_unfree set to 1).
    pub unfree_absent: bool,
    /// The confusion counts behind the IoUs.
    pub counts: IouCounts,
}

impl FrameMetrics {
    fn from_parts(counts: IouCounts, mae_m: f64) -> Self {
        let (iou_free, iou_unfree) = (counts.iou_free(), counts.iou_unfree());
        FrameMetrics {
            iou_free,
            iou_unfree,
            miou: 0.5 * (iou_free + iou_unfree),
            mae_m,
            free_absent: counts.free_absent(),
            unfree_absent: counts.unfree_absent(),
            counts,
        }
    }
}

/// Per-frame evaluation against a valid mask on one geometry. Validation (mask shape, a
/// non-empty mask) happens once in [`Evaluator::new`]; evaluating a frame does not allocate.
#[derive(Clone, Debug)]
pub struct Evaluator {
    mask: ValidMask,
    /// Indices of valid azimuth columns (Θ_valid).
    valid_columns: Vec<usize>,
    range_bin_m: f64,
    grid_shape: (usize, usize),
    geometry_name: String,
}

impl Evaluator {
    /// An evaluator for a geometry and its mask. Errors if the mask is not (R, A) or has no
    /// valid cell (the metrics would be undefined).
    pub fn new(geometry: &PolarGeometry, mask: ValidMask) -> Result<Self> {
        mask.check_dim(&format!("geometry `{}`", geometry.name()), geometry.grid_shape())?;
        let valid_columns: Vec<usize> = (0..geometry.azimuth_bins()).filter(|&a| mask.column_is_valid(a)).collect();
        if valid_columns.is_empty() {
            return Err(Error::params("valid_mask", "has no valid cell; metrics would be undefined"));
        }
        Ok(Evaluator {
            mask,
            valid_columns,
            range_bin_m: geometry.range_bin_m(),
            grid_shape: geometry.grid_shape(),
            geometry_name: geometry.name().to_owned(),
        })
    }
    /// The geometry's own mask ([`ValidMask::from_geometry`]).
    pub fn for_geometry(geometry: &PolarGeometry) -> Result<Self> {
        Self::new(geometry, ValidMask::from_geometry(geometry))
    }
    /// The mask.
    pub fn mask(&self) -> &ValidMask {
        &self.mask
    }
    /// Valid azimuth columns Θ_valid.
    pub fn valid_columns(&self) -> &[usize] {
        &self.valid_columns
    }

    fn check_grid(&self, what: &str, dim: (usize, usize)) -> Result<()> {
        if dim != self.grid_shape {
            return Err(Error::shape(
                format!("{what} for geometry `{}`", self.geometry_name),
                format!("{:?} (R, A)", self.grid_shape),
                format!("{dim:?}"),
            ));
        }
        Ok(())
    }
    fn check_first_return(&self, what: &str, fr: &FirstReturn) -> Result<()> {
        if (fr.range_bins(), fr.azimuth_bins()) != self.grid_shape {
            return Err(Error::shape(
                format!("{what} for geometry `{}`", self.geometry_name),
                format!("R = {}, A = {}", self.grid_shape.0, self.grid_shape.1),
                format!("R = {}, A = {}", fr.range_bins(), fr.azimuth_bins()),
            ));
        }
        Ok(())
    }

    fn count(
        &self,
        predicted: impl Fn(usize, usize) -> CellState,
        target: impl Fn(usize, usize) -> CellState,
    ) -> IouCounts {
        let mut counts = IouCounts::default();
        for ((r, a), &valid) in self.mask.as_array().indexed_iter() {
            if valid {
                counts.add(predicted(r, a), target(r, a));
            }
        }
        counts
    }

    /// Free/unfree confusion counts of two (R, A) grids over the valid cells.
    pub fn iou_counts(&self, predicted: &ThreeStateGrid, target: &ThreeStateGrid) -> Result<IouCounts> {
        self.check_grid("predicted grid", predicted.dim())?;
        self.check_grid("target grid", target.dim())?;
        Ok(self.count(|r, a| predicted.cells[[r, a]], |r, a| target.cells[[r, a]]))
    }

    /// First-return MAE (m) over the valid columns (eqs. 3.70–3.71), no-hit = index R.
    pub fn first_return_mae(&self, predicted: &FirstReturn, target: &FirstReturn) -> Result<f64> {
        self.check_first_return("predicted first return", predicted)?;
        self.check_first_return("target first return", target)?;
        let (p, t) = (predicted.bins(), target.bins());
        let sum: usize = self.valid_columns.iter().map(|&a| p[a].abs_diff(t[a])).sum();
        Ok(sum as f64 * self.range_bin_m / self.valid_columns.len() as f64)
    }

    /// Metrics of one frame from explicit predicted and target grids and first returns.
    pub fn frame_from_grids(
        &self,
        predicted_grid: &ThreeStateGrid,
        predicted_first_return: &FirstReturn,
        target_grid: &ThreeStateGrid,
        target_first_return: &FirstReturn,
    ) -> Result<FrameMetrics> {
        let counts = self.iou_counts(predicted_grid, target_grid)?;
        let mae = self.first_return_mae(predicted_first_return, target_first_return)?;
        Ok(FrameMetrics::from_parts(counts, mae))
    }

    /// Metrics of one frame against a LiDAR first-return target; the target grid is its hard
    /// rendering (computed on the fly, no allocation). The prediction's grid is used as the
    /// method claims it (it need not be the hard rendering of its first return).
    pub fn frame(
        &self,
        predicted_grid: &ThreeStateGrid,
        predicted_first_return: &FirstReturn,
        target: &FirstReturn,
    ) -> Result<FrameMetrics> {
        self.check_grid("predicted grid", predicted_grid.dim())?;
        self.check_first_return("target first return", target)?;
        let bins = target.bins();
        let counts = self.count(|r, a| predicted_grid.cells[[r, a]], |r, a| hard_state(r, bins[a]));
        let mae = self.first_return_mae(predicted_first_return, target)?;
        Ok(FrameMetrics::from_parts(counts, mae))
    }

    /// Metrics of one frame where both sides are first returns (both grids hard-rendered).
    pub fn frame_first_returns(&self, predicted: &FirstReturn, target: &FirstReturn) -> Result<FrameMetrics> {
        self.check_first_return("predicted first return", predicted)?;
        self.check_first_return("target first return", target)?;
        let (p, t) = (predicted.bins(), target.bins());
        let counts = self.count(|r, a| hard_state(r, p[a]), |r, a| hard_state(r, t[a]));
        let mae = self.first_return_mae(predicted, target)?;
        Ok(FrameMetrics::from_parts(counts, mae))
    }

    /// Metrics of an estimator's [`Estimate`] (its grid and first return) against a target.
    pub fn estimate(&self, estimate: &Estimate, target: &FirstReturn) -> Result<FrameMetrics> {
        self.frame(&estimate.grid, &estimate.first_return, target)
    }
}

/// Per-frame metrics of one method over a sequence, in frame order.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SequenceMetrics {
    /// Method name (a row label of the report).
    pub method: String,
    /// One entry per frame.
    pub frames: Vec<FrameMetrics>,
}

impl SequenceMetrics {
    /// An empty sequence for a method.
    pub fn new(method: impl Into<String>) -> Self {
        SequenceMetrics { method: method.into(), frames: Vec::new() }
    }
    /// Append a frame.
    pub fn push(&mut self, frame: FrameMetrics) {
        self.frames.push(frame);
    }
    /// Means over frames (eq. 3.72) and the population variance of frame MAE (eq. 3.73).
    /// Frames with an absent class count with IoU 1 (module docs). Errors on an empty sequence.
    pub fn summary(&self) -> Result<MethodSummary> {
        let n = self.frames.len();
        if n == 0 {
            return Err(Error::params(
                format!("metrics of `{}`", self.method),
                "no frames were evaluated; sequence means are undefined",
            ));
        }
        let mean = |f: fn(&FrameMetrics) -> f64| self.frames.iter().map(f).sum::<f64>() / n as f64;
        let mae_m = mean(|f| f.mae_m);
        // Two-pass population variance: no cancellation from E[x²] − E[x]².
        let mae_var_m2 = self.frames.iter().map(|f| (f.mae_m - mae_m).powi(2)).sum::<f64>() / n as f64;
        Ok(MethodSummary {
            method: self.method.clone(),
            frames: n,
            iou_free: mean(|f| f.iou_free),
            iou_unfree: mean(|f| f.iou_unfree),
            miou: mean(|f| f.miou),
            mae_m,
            mae_var_m2,
            frames_without_free: self.frames.iter().filter(|f| f.free_absent).count(),
            frames_without_unfree: self.frames.iter().filter(|f| f.unfree_absent).count(),
        })
    }
}

/// Sequence-level metrics of one method: one row of a [`MetricsReport`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MethodSummary {
    /// Method name.
    pub method: String,
    /// Number of frames N.
    pub frames: usize,
    /// Mean IoU_free over frames.
    pub iou_free: f64,
    /// Mean IoU_unfree over frames.
    pub iou_unfree: f64,
    /// Mean mIoU over frames.
    pub miou: f64,
    /// Mean first-return MAE over frames, m.
    pub mae_m: f64,
    /// Population variance of the per-frame MAE, m².
    pub mae_var_m2: f64,
    /// Frames where no valid cell was free in prediction or target (counted with IoU_free 1).
    pub frames_without_free: usize,
    /// Frames where no valid cell was unfree in prediction or target (counted with IoU_unfree 1).
    pub frames_without_unfree: usize,
}

/// A comparison table: one row per method. Serialises to JSON; `Display` prints an aligned
/// table in the layout of thesis Table 4.1.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MetricsReport {
    /// Geometry the metrics were computed on.
    pub geometry: String,
    /// One row per method, in insertion order.
    pub rows: Vec<MethodSummary>,
}

impl MetricsReport {
    /// An empty report for a geometry.
    pub fn new(geometry: impl Into<String>) -> Self {
        MetricsReport { geometry: geometry.into(), rows: Vec::new() }
    }
    /// Add a method's row.
    pub fn push(&mut self, row: MethodSummary) {
        self.rows.push(row);
    }
    /// Summarise a sequence and add it as a row.
    pub fn push_sequence(&mut self, sequence: &SequenceMetrics) -> Result<()> {
        self.rows.push(sequence.summary()?);
        Ok(())
    }
    /// Pretty JSON.
    pub fn to_json(&self) -> Result<String> {
        serde_json::to_string_pretty(self).map_err(|source| Error::Json { what: "metrics report".into(), source })
    }
}

impl fmt::Display for MetricsReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let width = self.rows.iter().map(|r| r.method.chars().count()).max().unwrap_or(0).max("method".len());
        writeln!(f, "metrics on geometry `{}` (valid mask only; thesis §3.2.4)", self.geometry)?;
        writeln!(
            f,
            "{:<width$}  {:>6}  {:>8}  {:>10}  {:>6}  {:>8}  {:>14}",
            "method", "frames", "IoU_free", "IoU_unfree", "mIoU", "MAE [m]", "Var(MAE) [m²]"
        )?;
        for r in &self.rows {
            writeln!(
                f,
                "{:<width$}  {:>6}  {:>8.4}  {:>10.4}  {:>6.4}  {:>8.3}  {:>14.3}",
                r.method, r.frames, r.iou_free, r.iou_unfree, r.miou, r.mae_m, r.mae_var_m2
            )?;
        }
        let degenerate: Vec<&MethodSummary> =
            self.rows.iter().filter(|r| r.frames_without_free + r.frames_without_unfree > 0).collect();
        for r in degenerate {
            writeln!(
                f,
                "note: `{}`: {} frame(s) without free and {} without unfree cells, counted with IoU 1",
                r.method, r.frames_without_free, r.frames_without_unfree
            )?;
        }
        Ok(())
    }
}
