//! Polar grids over a geometry: three-state, soft, and the validity mask.
//!
//! All grids are (R, A) arrays: range rows (near to far), azimuth columns (left to right,
//! column 0 = most positive azimuth).

use ndarray::Array2;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geometry::PolarGeometry;

/// The state of one cell. "Unfree" = occupied ∪ unknown.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[repr(u8)]
pub enum CellState {
    /// Observed free space (before the first return).
    Free = 0,
    /// The first return itself.
    Occupied = 1,
    /// Not observable (behind the first return) or no evidence.
    #[default]
    Unknown = 2,
}

impl CellState {
    /// Whether the cell is unfree (occupied or unknown).
    pub fn is_unfree(self) -> bool {
        self != CellState::Free
    }
}

/// A hard three-state polar grid, (R, A).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ThreeStateGrid {
    /// The cells, (R, A).
    pub cells: Array2<CellState>,
}

impl ThreeStateGrid {
    /// A grid of one state.
    pub fn filled(range_bins: usize, azimuth_bins: usize, state: CellState) -> Self {
        ThreeStateGrid { cells: Array2::from_elem((range_bins, azimuth_bins), state) }
    }
    /// (R, A).
    pub fn dim(&self) -> (usize, usize) {
        self.cells.dim()
    }
    /// State of a cell.
    pub fn get(&self, range_bin: usize, azimuth_bin: usize) -> Option<CellState> {
        self.cells.get((range_bin, azimuth_bin)).copied()
    }
}

/// A soft polar grid: per-cell probabilities of free, occupied and unknown, each (R, A),
/// summing to 1 per cell.
#[derive(Clone, Debug, PartialEq)]
pub struct SoftGrid {
    /// P(free), (R, A).
    pub free: Array2<f32>,
    /// P(occupied), (R, A).
    pub occupied: Array2<f32>,
    /// P(unknown), (R, A).
    pub unknown: Array2<f32>,
}

impl SoftGrid {
    /// All-zero grid (not a valid distribution; a buffer to fill).
    pub fn zeros(range_bins: usize, azimuth_bins: usize) -> Self {
        let z = Array2::zeros((range_bins, azimuth_bins));
        SoftGrid { free: z.clone(), occupied: z.clone(), unknown: z }
    }
    /// (R, A).
    pub fn dim(&self) -> (usize, usize) {
        self.free.dim()
    }
    /// P(unfree) = P(occupied) + P(unknown), (R, A).
    pub fn unfree(&self) -> Array2<f32> {
        &self.occupied + &self.unknown
    }
}

/// The validity mask M(r, θ): the physical (unpadded) region minus excluded sectors. Every loss
/// and metric is restricted to it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ValidMask {
    mask: Array2<bool>,
}

impl ValidMask {
    /// The geometry's mask: every cell valid except columns inside an excluded sector.
    pub fn from_geometry(geometry: &PolarGeometry) -> Self {
        let (r, a) = geometry.grid_shape();
        let cols = geometry.valid_columns();
        ValidMask { mask: Array2::from_shape_fn((r, a), |(_, j)| cols.get(j).copied().unwrap_or(false)) }
    }
    /// Wrap an explicit (R, A) mask.
    pub fn from_array(mask: Array2<bool>) -> Self {
        ValidMask { mask }
    }
    /// Read a uint8 (R, A) mask (`valid_mask.npy`): 0 invalid, 1 valid; anything else is an error.
    pub fn from_u8(values: &Array2<u8>) -> Result<Self> {
        if let Some(((r, a), v)) = values.indexed_iter().find(|(_, &v)| v > 1) {
            return Err(Error::shape(format!("valid mask cell ({r}, {a})"), "0 or 1", v));
        }
        Ok(ValidMask { mask: values.mapv(|v| v == 1) })
    }
    /// As uint8 (R, A).
    pub fn to_u8(&self) -> Array2<u8> {
        self.mask.mapv(u8::from)
    }
    /// (R, A).
    pub fn dim(&self) -> (usize, usize) {
        self.mask.dim()
    }
    /// The boolean array.
    pub fn as_array(&self) -> &Array2<bool> {
        &self.mask
    }
    /// Whether a cell is valid (false outside the grid).
    pub fn is_valid(&self, range_bin: usize, azimuth_bin: usize) -> bool {
        self.mask.get((range_bin, azimuth_bin)).copied().unwrap_or(false)
    }
    /// Number of valid cells.
    pub fn count(&self) -> usize {
        self.mask.iter().filter(|&&v| v).count()
    }
    /// A column is valid if any of its cells is.
    pub fn column_is_valid(&self, azimuth_bin: usize) -> bool {
        self.mask.column(azimuth_bin).iter().any(|&v| v)
    }
    /// Error unless the mask has shape (R, A).
    pub fn check_dim(&self, what: &str, dim: (usize, usize)) -> Result<()> {
        if self.dim() != dim {
            return Err(Error::shape(
                format!("valid mask for {what}"),
                format!("{dim:?}"),
                format!("{:?}", self.dim()),
            ));
        }
        Ok(())
    }
}
