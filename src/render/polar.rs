//! Polar rendering on the radar grid.

use crate::first_return::FirstReturn;
use crate::grid::{CellState, ThreeStateGrid};

/// Hard rendering (thesis eqs. 3.35–3.36): free before the first return, occupied at it,
/// unknown after; a no-hit column is entirely free. Output (R, A).
pub fn render_hard(first_return: &FirstReturn) -> ThreeStateGrid {
    let (r, a) = (first_return.range_bins(), first_return.azimuth_bins());
    let mut grid = ThreeStateGrid::filled(r, a, CellState::Free);
    for (col, &t) in first_return.bins().iter().enumerate() {
        if t < r {
            grid.cells[[t, col]] = CellState::Occupied;
            for row in t + 1..r {
                grid.cells[[row, col]] = CellState::Unknown;
            }
        }
    }
    grid
}
