//! Conversions between occupancy representations: binary open-space grids and log-odds grids
//! to first returns and three-state grids.

use ndarray::{Array2, ArrayView2};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::first_return::FirstReturn;
use crate::grid::{CellState, ThreeStateGrid, ValidMask};

/// First return from a binary open-space grid (R, A) (PolarNet-style output, thesis §3.2.2):
/// per column the nearest **non-open valid** cell; a column whose valid cells are all open is
/// no-hit (index R).
pub fn open_grid_to_first_return(open: &Array2<bool>, mask: &ValidMask) -> Result<FirstReturn> {
    mask.check_dim("open-space grid", open.dim())?;
    let (r, a) = open.dim();
    let bins =
        (0..a).map(|col| (0..r).find(|&row| mask.is_valid(row, col) && !open[[row, col]]).unwrap_or(r)).collect();
    FirstReturn::new(bins, r)
}

/// Probability thresholds that turn an occupancy probability into three states:
/// p < `free_below` → free, p > `occupied_above` → occupied, otherwise unknown.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateThresholds {
    /// Free when P(occupied) is below this.
    pub free_below: f64,
    /// Occupied when P(occupied) is above this.
    pub occupied_above: f64,
}

impl Default for StateThresholds {
    /// 0.4 / 0.6: a cell needs net evidence of about ±0.4 log-odds to leave "unknown".
    fn default() -> Self {
        StateThresholds { free_below: 0.4, occupied_above: 0.6 }
    }
}

impl StateThresholds {
    /// Error unless 0 ≤ free_below ≤ occupied_above ≤ 1.
    pub fn validate(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.free_below)
            || !(0.0..=1.0).contains(&self.occupied_above)
            || self.free_below > self.occupied_above
        {
            return Err(Error::params(
                "thresholds",
                format!("need 0 ≤ free_below ≤ occupied_above ≤ 1, got {} / {}", self.free_below, self.occupied_above),
            ));
        }
        Ok(())
    }
}

/// Probability of occupancy from log-odds: 1 / (1 + e^{−L}).
pub fn log_odds_to_probability(log_odds: f32) -> f32 {
    1.0 / (1.0 + (-log_odds).exp())
}

/// Log-odds of a probability: ln(p / (1 − p)).
pub fn probability_to_log_odds(p: f32) -> f32 {
    (p / (1.0 - p)).ln()
}

/// Three states from a log-odds grid (R, A) with user thresholds. NaN log-odds are an error.
pub fn log_odds_to_states(log_odds: &Array2<f32>, thresholds: &StateThresholds) -> Result<ThreeStateGrid> {
    let (r, a) = log_odds.dim();
    let mut grid = ThreeStateGrid::filled(r, a, CellState::Unknown);
    log_odds_to_states_into(log_odds.view(), thresholds, &mut grid)?;
    Ok(grid)
}

/// [`log_odds_to_states`] into a caller-owned grid of the same (R, A) shape; no allocation.
/// Errors on a shape mismatch, invalid thresholds or a NaN log-odds value (then `out` is
/// unchanged).
pub fn log_odds_to_states_into(
    log_odds: ArrayView2<'_, f32>,
    thresholds: &StateThresholds,
    out: &mut ThreeStateGrid,
) -> Result<()> {
    thresholds.validate()?;
    if out.dim() != log_odds.dim() {
        return Err(Error::shape(
            "three-state grid for the log-odds",
            format!("{:?} (R, A)", log_odds.dim()),
            format!("{:?}", out.dim()),
        ));
    }
    if let Some(((r, a), v)) = log_odds.indexed_iter().find(|(_, v)| v.is_nan()) {
        return Err(Error::NonFinite {
            what: "log-odds grid".into(),
            location: format!("(range {r}, azimuth {a})"),
            value: *v as f64,
        });
    }
    out.cells.zip_mut_with(&log_odds, |cell, &l| {
        let p = log_odds_to_probability(l) as f64;
        *cell = if p < thresholds.free_below {
            CellState::Free
        } else if p > thresholds.occupied_above {
            CellState::Occupied
        } else {
            CellState::Unknown
        };
    });
    Ok(())
}

/// The nearest occupied cell per column of a three-state grid; columns without one are no-hit.
pub fn nearest_occupied(grid: &ThreeStateGrid) -> FirstReturn {
    let (r, a) = grid.dim();
    let mut out = FirstReturn::all_no_hit(a, r);
    nearest_occupied_into(grid, &mut out);
    out
}

/// [`nearest_occupied`] into a caller-owned first return (reshaped to the grid's (R, A) without
/// allocating when A does not grow).
pub fn nearest_occupied_into(grid: &ThreeStateGrid, out: &mut FirstReturn) {
    let (r, a) = grid.dim();
    out.reset_no_hit(a, r);
    for (col, column) in grid.cells.columns().into_iter().enumerate() {
        if let Some(row) = column.iter().position(|&s| s == CellState::Occupied) {
            // row < R ≤ no-hit and col < A: `set` cannot fail.
            let _ = out.set(col, row);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn open_grid_hand_case() {
        // 4 ranges × 3 columns; column 0 closed at row 2, column 1 all open, column 2 closed at
        // row 0 but row 0 invalid so the first valid closed cell is row 3.
        let open = array![[true, true, false], [true, true, true], [false, true, true], [true, true, false]];
        let mut m = Array2::from_elem((4, 3), true);
        m[[0, 2]] = false;
        let fr = open_grid_to_first_return(&open, &ValidMask::from_array(m)).unwrap();
        assert_eq!(fr.bins(), &[2, 4, 3]);
    }

    #[test]
    fn log_odds_thresholds() {
        let l = array![[-2.0f32, 0.0, 2.0]];
        let g = log_odds_to_states(&l, &StateThresholds::default()).unwrap();
        assert_eq!(g.cells.row(0).to_vec(), vec![CellState::Free, CellState::Unknown, CellState::Occupied]);
        assert_eq!(nearest_occupied(&g).bins(), &[1, 1, 0]);
        assert!(log_odds_to_states(&array![[f32::NAN]], &StateThresholds::default()).is_err());
    }
}
