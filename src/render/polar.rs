//! Polar rendering on the radar grid (thesis eqs. 3.29–3.36).
//!
//! Both renderers work column by column: column θ of the output depends only on column θ of
//! the input. Outputs are (R, A), range rows near to far, azimuth columns left to right.
#![allow(
    clippy::indexing_slicing,
    reason = "distributions and grids are shape-checked against each other on entry; the 16-column blocks are cut from that shape"
)]

use crate::error::{Error, Result};
use crate::first_return::{FirstReturn, FirstReturnDistribution};
use crate::geometry::PolarGeometry;
use crate::grid::{CellState, SoftGrid, ThreeStateGrid};
use crate::grid_renderer::GridRenderer;

/// The state of range bin `range_bin` in a column whose first return is `first_return`
/// (R = no-hit): free before, occupied at, unknown after (eq. 3.35). A no-hit column has
/// `first_return = R > range_bin` for every row, so it is free everywhere (eq. 3.36).
#[inline]
pub fn hard_state(range_bin: usize, first_return: usize) -> CellState {
    // Branch-free: (r ≥ t) + (r > t) is 0, 1 or 2 = free, occupied, unknown.
    const STATES: [CellState; 3] = [CellState::Free, CellState::Occupied, CellState::Unknown];
    STATES[usize::from(range_bin >= first_return) + usize::from(range_bin > first_return)]
}

/// What a **no-hit** column (first return = R) becomes in a hard rendering.
///
/// The thesis' hard rendering (eq. 3.36) makes it free everywhere ([`NoHit::Free`], the
/// default): no return means nothing was there. A detector-based method such as `cfar-ism`
/// evaluates with [`NoHit::Unknown`] instead: a column without a detection is not evidence of
/// free space (thesis §3.2.2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoHit {
    /// The whole column free (eq. 3.36).
    #[default]
    Free,
    /// The whole column unknown.
    Unknown,
}

impl NoHit {
    /// The state every cell of a no-hit column gets.
    pub fn state(self) -> CellState {
        match self {
            NoHit::Free => CellState::Free,
            NoHit::Unknown => CellState::Unknown,
        }
    }
}

/// Hard rendering (thesis eqs. 3.35–3.36): free before the first return, occupied at it,
/// unknown after; a no-hit column is entirely free. Output (R, A).
pub fn render_hard(first_return: &FirstReturn) -> ThreeStateGrid {
    render_hard_with(first_return, NoHit::Free)
}

/// Hard rendering with a choice for no-hit columns ([`NoHit`]); hit columns as in
/// [`render_hard`]. Output (R, A).
pub fn render_hard_with(first_return: &FirstReturn, no_hit: NoHit) -> ThreeStateGrid {
    let mut grid = ThreeStateGrid::filled(first_return.range_bins(), first_return.azimuth_bins(), CellState::Free);
    fill_hard(first_return, no_hit, &mut grid);
    grid
}

/// [`render_hard`] into a caller-owned (R, A) grid; no allocation. Errors if the grid's shape is
/// not (R, A) of the first return.
pub fn render_hard_into(first_return: &FirstReturn, out: &mut ThreeStateGrid) -> Result<()> {
    render_hard_into_with(first_return, NoHit::Free, out)
}

/// [`render_hard_with`] into a caller-owned (R, A) grid; no allocation. Errors if the grid's
/// shape is not (R, A) of the first return.
pub fn render_hard_into_with(first_return: &FirstReturn, no_hit: NoHit, out: &mut ThreeStateGrid) -> Result<()> {
    let expected = (first_return.range_bins(), first_return.azimuth_bins());
    if out.dim() != expected {
        return Err(Error::shape(
            "hard render output grid",
            format!("{expected:?} (R, A)"),
            format!("{:?}", out.dim()),
        ));
    }
    fill_hard(first_return, no_hit, out);
    Ok(())
}

fn fill_hard(first_return: &FirstReturn, no_hit: NoHit, out: &mut ThreeStateGrid) {
    let bins = first_return.bins();
    // Row-major traversal: the output is written contiguously (A fastest). `hard_state` already
    // makes a no-hit column free.
    for (range_bin, mut row) in out.cells.outer_iter_mut().enumerate() {
        for (cell, &t) in row.iter_mut().zip(bins) {
            *cell = hard_state(range_bin, t);
        }
    }
    if no_hit == NoHit::Free {
        return;
    }
    let range_bins = first_return.range_bins();
    let state = no_hit.state();
    for (azimuth_bin, _) in bins.iter().enumerate().filter(|(_, &t)| t >= range_bins) {
        out.cells.column_mut(azimuth_bin).fill(state);
    }
}

/// Soft rendering (thesis eqs. 3.29–3.34) of an A × (R+1) first-return distribution into an
/// (R, A) [`SoftGrid`]:
///
/// * P_occ(r) = p_r,
/// * P_unknown(r) = Σ_{k<r} p_k,
/// * P_free(r) = 1 − Σ_{k≤r} p_k = p_nohit + Σ_{k>r} p_k (no-hit mass is free everywhere).
///
/// The free probability is computed as the suffix sum (no cancellation), all sums in f64, and
/// each cell is normalised by its own three-way sum before the cast to f32, so every cell's
/// three values are non-negative and sum to 1 within 1e-6.
pub fn render_soft(distribution: &FirstReturnDistribution) -> SoftGrid {
    let mut grid = SoftGrid::zeros(distribution.range_bins(), distribution.azimuth_bins());
    fill_soft(distribution, &mut grid);
    grid
}

/// [`render_soft`] into a caller-owned (R, A) [`SoftGrid`]; no allocation. Errors if any of the
/// three arrays is not (R, A) of the distribution.
pub fn render_soft_into(distribution: &FirstReturnDistribution, out: &mut SoftGrid) -> Result<()> {
    let expected = (distribution.range_bins(), distribution.azimuth_bins());
    for (name, dim) in [("free", out.free.dim()), ("occupied", out.occupied.dim()), ("unknown", out.unknown.dim())] {
        if dim != expected {
            return Err(Error::shape(
                format!("soft render output `{name}` array"),
                format!("{expected:?} (R, A)"),
                format!("{dim:?}"),
            ));
        }
    }
    fill_soft(distribution, out);
    Ok(())
}

/// Columns rendered together: 16 f32 = one 64-byte cache line of each output row, so every
/// output line is written whole in one visit instead of once per column.
const SOFT_BLOCK: usize = 16;

fn fill_soft(distribution: &FirstReturnDistribution, out: &mut SoftGrid) {
    let range_bins = distribution.range_bins();
    let azimuth_bins = distribution.azimuth_bins();
    let probs = distribution.probabilities();
    let mut block_start = 0;
    while block_start < azimuth_bins {
        let width = SOFT_BLOCK.min(azimuth_bins - block_start);
        // Per column of the block, in f64: the free suffix sum (starts as the no-hit mass, free
        // at every range) and the unknown prefix sum Σ_{k<r} p_k (starts as Σ_{k<R} p_k).
        let mut suffix = [0.0f64; SOFT_BLOCK];
        let mut prefix = [0.0f64; SOFT_BLOCK];
        for j in 0..width {
            let column = probs.row(block_start + j);
            suffix[j] = column[range_bins];
            prefix[j] = column.iter().take(range_bins).sum();
        }
        // One backward pass, far to near: before row r the prefix loses p_r, after it the
        // suffix gains p_r.
        for range_bin in (0..range_bins).rev() {
            for j in 0..width {
                let azimuth_bin = block_start + j;
                let occupied = probs[[azimuth_bin, range_bin]];
                prefix[j] -= occupied;
                // The running subtraction can undershoot zero by rounding.
                let unknown = prefix[j].max(0.0);
                let free = suffix[j];
                let sum = free + occupied + unknown;
                // sum > 0 always for a normalised row; the guard only avoids 0/0.
                let inv = if sum > 0.0 { 1.0 / sum } else { 0.0 };
                out.free[[range_bin, azimuth_bin]] = (free * inv) as f32;
                out.occupied[[range_bin, azimuth_bin]] = (occupied * inv) as f32;
                out.unknown[[range_bin, azimuth_bin]] = (unknown * inv) as f32;
                suffix[j] += occupied;
            }
        }
        block_start += width;
    }
}

/// The polar renderer: the identity output space (the radar's own (R, A) grid) for one
/// geometry. Renders a [`FirstReturn`] hard into a [`ThreeStateGrid`] and a
/// [`FirstReturnDistribution`] soft into a [`SoftGrid`]; inputs must match the geometry.
#[derive(Clone, Debug)]
pub struct PolarRenderer {
    geometry: PolarGeometry,
    no_hit: NoHit,
}

impl PolarRenderer {
    /// A renderer for one geometry; no-hit columns render free (eq. 3.36).
    pub fn new(geometry: &PolarGeometry) -> Self {
        PolarRenderer { geometry: geometry.clone(), no_hit: NoHit::Free }
    }
    /// The same renderer with another choice for no-hit columns in the hard rendering.
    pub fn with_no_hit(mut self, no_hit: NoHit) -> Self {
        self.no_hit = no_hit;
        self
    }
    /// The geometry.
    pub fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    /// What a no-hit column becomes in the hard rendering.
    pub fn no_hit(&self) -> NoHit {
        self.no_hit
    }
    fn check_input(&self, what: &str, range_bins: usize, azimuth_bins: usize) -> Result<()> {
        let expected = self.geometry.grid_shape();
        if (range_bins, azimuth_bins) != expected {
            return Err(Error::shape(
                format!("{what} for geometry `{}`", self.geometry.name()),
                format!("R = {}, A = {}", expected.0, expected.1),
                format!("R = {range_bins}, A = {azimuth_bins}"),
            ));
        }
        Ok(())
    }
}

impl GridRenderer<FirstReturn> for PolarRenderer {
    type Output = ThreeStateGrid;
    fn name(&self) -> &str {
        "polar-hard"
    }
    fn allocate(&self) -> ThreeStateGrid {
        let (r, a) = self.geometry.grid_shape();
        ThreeStateGrid::filled(r, a, CellState::Unknown)
    }
    fn render_into(&self, input: &FirstReturn, out: &mut ThreeStateGrid) -> Result<()> {
        self.check_input("first return", input.range_bins(), input.azimuth_bins())?;
        render_hard_into_with(input, self.no_hit, out)
    }
}

impl GridRenderer<FirstReturnDistribution> for PolarRenderer {
    type Output = SoftGrid;
    fn name(&self) -> &str {
        "polar-soft"
    }
    fn allocate(&self) -> SoftGrid {
        let (r, a) = self.geometry.grid_shape();
        SoftGrid::zeros(r, a)
    }
    fn render_into(&self, input: &FirstReturnDistribution, out: &mut SoftGrid) -> Result<()> {
        self.check_input("first-return distribution", input.range_bins(), input.azimuth_bins())?;
        render_soft_into(input, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn no_hit_choice_only_changes_no_hit_columns() {
        let fr = FirstReturn::new(vec![1, 3, 0], 3).unwrap();
        let free = render_hard(&fr);
        let unknown = render_hard_with(&fr, NoHit::Unknown);
        for r in 0..3 {
            assert_eq!(free.cells[[r, 1]], CellState::Free);
            assert_eq!(unknown.cells[[r, 1]], CellState::Unknown);
            for a in [0, 2] {
                assert_eq!(free.cells[[r, a]], unknown.cells[[r, a]]);
                assert_eq!(free.cells[[r, a]], hard_state(r, fr.bins()[a]));
            }
        }
        let mut out = ThreeStateGrid::filled(3, 3, CellState::Occupied);
        render_hard_into_with(&fr, NoHit::Unknown, &mut out).unwrap();
        assert_eq!(out, unknown);
        assert!(render_hard_into_with(&fr, NoHit::Unknown, &mut ThreeStateGrid::filled(2, 3, CellState::Free)).is_err());
    }

    #[test]
    fn soft_column_matches_equations() {
        // One column, R = 3: p = [0.1, 0.2, 0.3 | no-hit 0.4].
        let d = FirstReturnDistribution::from_probabilities(array![[0.1, 0.2, 0.3, 0.4]], 1e-9).unwrap();
        let g = render_soft(&d);
        let occ = [0.1, 0.2, 0.3];
        let unk = [0.0, 0.1, 0.3];
        let free = [0.9, 0.7, 0.4];
        for r in 0..3 {
            assert!((g.occupied[[r, 0]] as f64 - occ[r]).abs() < 1e-7);
            assert!((g.unknown[[r, 0]] as f64 - unk[r]).abs() < 1e-7);
            assert!((g.free[[r, 0]] as f64 - free[r]).abs() < 1e-7);
        }
    }
}
