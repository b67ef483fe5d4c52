//! Parameters of the detectors, the inverse sensor model and the estimator (serde, validated
//! once when the plan is built).
//!
//! Every struct deserialises with defaults for missing fields (`#[serde(default)]`) and rejects
//! unknown fields, so a config `{"kind": "cfar-ism", "params": {"frames": 10}}` changes only K.

use radar_ogm::accumulate::LogOddsBounds;
use radar_ogm::check;
use radar_ogm::convert::StateThresholds;
use serde::{Deserialize, Serialize};

use crate::error::CfarIsmError;

/// How the detector treats cells whose training window leaves the data.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EdgeMode {
    /// Mirror the data including the edge sample (MATLAB `padarray(…, 'symmetric')`, NumPy
    /// `np.pad(…, mode="symmetric")`): index −1 ↦ 0, −2 ↦ 1, n ↦ n−1. The RaDelft devkit's 2-D
    /// stage. Every cell is a cell under test; near an edge the training set contains mirrored
    /// copies of nearby cells (and at the very edge of the CUT itself), so the false-alarm rate
    /// there is not the design value.
    Symmetric,
    /// Wrap around (index −1 ↦ n−1): right for a periodic axis such as a Doppler spectrum, where
    /// bin 0 and bin D−1 are neighbours.
    Circular,
}

/// How the cube is integrated over Doppler into the 2-D stage's range–azimuth power map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DopplerIntegration {
    /// Σ_d |X(r, d, a)|², the Doppler-summed power (the definition; default).
    PowerSum,
    /// (Σ_d |X(r, d, a)|)², the square of the summed magnitude: what the RaDelft devkit's
    /// `detOSOSOS2.m` feeds its 2-D stage (radelft.md §7).
    SquaredMagnitudeSum,
}

/// Ordered-statistic CFAR on the range–azimuth plane (power map, square law).
///
/// The training region of a cell under test (CUT) is the (2(T_r+G_r)+1) × (2(T_a+G_a)+1) window
/// around it minus the (2G_r+1) × (2G_a+1) guard block (which contains the CUT), so
/// N = (2(T_r+G_r)+1)(2(T_a+G_a)+1) − (2G_r+1)(2G_a+1) cells. A CUT is a detection when
/// CUT > α · X_(k), X_(k) the k-th smallest training value (1-based) and α solved from the
/// desired false-alarm probability for exponential (square-law) noise.
/// Defaults are the RaDelft devkit's: 10 × 10 training cells per side, no guard, k = 300 of
/// N = 440, P_FA = 1e-2 (α ≈ 4.065), symmetric edge padding.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OsCfar2dParams {
    /// Training cells on each side along range, T_r (bins).
    pub train_range: usize,
    /// Training cells on each side along azimuth, T_a (bins).
    pub train_azimuth: usize,
    /// Guard cells on each side along range, G_r (bins).
    pub guard_range: usize,
    /// Guard cells on each side along azimuth, G_a (bins).
    pub guard_azimuth: usize,
    /// Rank k (1-based) of the order statistic among the N training cells.
    pub rank: usize,
    /// Desired false-alarm probability per cell under i.i.d. exponential noise.
    pub pfa: f64,
    /// Edge handling.
    pub edge: EdgeMode,
}

impl Default for OsCfar2dParams {
    fn default() -> Self {
        OsCfar2dParams {
            train_range: 10,
            train_azimuth: 10,
            guard_range: 0,
            guard_azimuth: 0,
            rank: 300,
            pfa: 1e-2,
            edge: EdgeMode::Symmetric,
        }
    }
}

impl OsCfar2dParams {
    /// Window half-size along range, T_r + G_r (bins).
    pub fn half_range(&self) -> usize {
        self.train_range + self.guard_range
    }
    /// Window half-size along azimuth, T_a + G_a (bins).
    pub fn half_azimuth(&self) -> usize {
        self.train_azimuth + self.guard_azimuth
    }
    /// Number of training cells N.
    pub fn training_cells(&self) -> usize {
        (2 * self.half_range() + 1) * (2 * self.half_azimuth() + 1)
            - (2 * self.guard_range + 1) * (2 * self.guard_azimuth + 1)
    }

    /// Check the parameters (window sizes without overflow and at most [`MAX_WINDOW_CELLS`]
    /// cells, N ≥ 1, 1 ≤ k ≤ N, 0 < P_FA < 1). The size accessors above are meaningful only
    /// on validated parameters.
    pub fn validate(&self) -> Result<(), CfarIsmError> {
        let half_range =
            check::checked_add("cfar2d.train_range + cfar2d.guard_range", self.train_range, self.guard_range)?;
        let half_azimuth =
            check::checked_add("cfar2d.train_azimuth + cfar2d.guard_azimuth", self.train_azimuth, self.guard_azimuth)?;
        let window = check::checked_mul(
            "cfar2d window (2(T_r+G_r)+1)(2(T_a+G_a)+1)",
            check::window_len("cfar2d.train_range + cfar2d.guard_range", half_range)?,
            check::window_len("cfar2d.train_azimuth + cfar2d.guard_azimuth", half_azimuth)?,
        )?;
        check::at_most("cfar2d window (2(T_r+G_r)+1)(2(T_a+G_a)+1)", window, MAX_WINDOW_CELLS, "cells")?;
        validate_rank_pfa("cfar2d", self.training_cells(), self.rank, self.pfa)
    }
}

/// Ordered-statistic CFAR along a 1-D profile (a Doppler power spectrum |X(r, ·, a)|²).
///
/// Training cells are T on each side beyond G guard cells on each side, N = 2T. Defaults are
/// the RaDelft devkit's Doppler stage: T = 8 (16 training cells), G = 0, k = 12, P_FA = 1e-2
/// (α ≈ 4.425). The devkit's edge handling along Doppler is not documented in radelft.md; the
/// default here is circular because the Doppler spectrum is periodic.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OsCfar1dParams {
    /// Training cells on each side, T (bins).
    pub train_each_side: usize,
    /// Guard cells on each side, G (bins).
    pub guard_each_side: usize,
    /// Rank k (1-based) among the N = 2T training cells.
    pub rank: usize,
    /// Desired false-alarm probability per cell under i.i.d. exponential noise.
    pub pfa: f64,
    /// Edge handling.
    pub edge: EdgeMode,
}

impl Default for OsCfar1dParams {
    fn default() -> Self {
        OsCfar1dParams { train_each_side: 8, guard_each_side: 0, rank: 12, pfa: 1e-2, edge: EdgeMode::Circular }
    }
}

impl OsCfar1dParams {
    /// Window half-size T + G (bins).
    pub fn half_window(&self) -> usize {
        self.train_each_side + self.guard_each_side
    }
    /// Number of training cells N = 2T.
    pub fn training_cells(&self) -> usize {
        2 * self.train_each_side
    }
    /// Check the parameters (window size without overflow and at most [`MAX_WINDOW_CELLS`]
    /// cells, N ≥ 1, 1 ≤ k ≤ N, 0 < P_FA < 1). The size accessors above are meaningful only
    /// on validated parameters.
    pub fn validate(&self) -> Result<(), CfarIsmError> {
        let half = check::checked_add(
            "doppler.train_each_side + doppler.guard_each_side",
            self.train_each_side,
            self.guard_each_side,
        )?;
        let window = check::window_len("doppler.train_each_side + doppler.guard_each_side", half)?;
        check::at_most("doppler window 2(T+G)+1", window, MAX_WINDOW_CELLS, "cells")?;
        validate_rank_pfa("doppler", self.training_cells(), self.rank, self.pfa)
    }
}

/// Largest CFAR window (training + guard + CUT cells) the detectors accept: 2^20 cells, far
/// beyond any useful window (the devkit's is 21 × 21), small enough that a window's buffers and
/// per-cell work stay bounded.
pub const MAX_WINDOW_CELLS: usize = 1 << 20;

fn validate_rank_pfa(prefix: &str, n: usize, rank: usize, pfa: f64) -> Result<(), CfarIsmError> {
    if n == 0 {
        return Err(CfarIsmError::params(format!("{prefix}.train_*"), "needs at least one training cell"));
    }
    check::int_in_range(&format!("{prefix}.rank"), rank, 1, n)?;
    check::in_open_range(&format!("{prefix}.pfa"), pfa, 0.0, 1.0)?;
    Ok(())
}

/// Per-frame inverse sensor model in log-odds (natural log, dimensionless).
///
/// Per azimuth column with first hit h: cells r < h get
/// l_free·(1 − g(r − h)) + l_occ·g(r − h), cells r ≥ h get l_occ·g(r − h), where
/// g(d) = exp(−d²/(2σ²)) for |d| ≤ ⌈3σ⌉ and 0 beyond (so nothing behind the hit beyond the
/// Gaussian's support). A column without a detection gets 0 everywhere.
/// Defaults: l_occ = +0.85 (P 0.70), l_free = −0.4 (P 0.40), OctoMap's hit / miss updates;
/// σ = 2 range bins.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IsmParams {
    /// Log-odds added at the hit's centre (> 0).
    pub occupied_log_odds: f32,
    /// Log-odds added to free cells before the hit (< 0).
    pub free_log_odds: f32,
    /// Standard deviation of the occupied Gaussian, range bins (> 0).
    pub occupied_sigma_bins: f32,
}

impl Default for IsmParams {
    fn default() -> Self {
        IsmParams { occupied_log_odds: 0.85, free_log_odds: -0.4, occupied_sigma_bins: 2.0 }
    }
}

impl IsmParams {
    /// Check signs and finiteness.
    pub fn validate(&self) -> Result<(), CfarIsmError> {
        check::positive("ism.occupied_log_odds", self.occupied_log_odds)?;
        check::negative("ism.free_log_odds", self.free_log_odds)?;
        check::in_left_open_range("ism.occupied_sigma_bins", self.occupied_sigma_bins, 0.0, 1e4)?;
        Ok(())
    }
}

/// How a column without an occupied cell (no-hit) is rendered in the output grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoHitRendering {
    /// Whole column unknown (the thesis' reference configuration).
    Unknown,
    /// Whole column free (the first-return convention of DESIGN.md §2).
    Free,
}

/// Which grid the estimate reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GridOutput {
    /// The rendered first return: free before the nearest occupied cell, occupied at it,
    /// unknown behind; no-hit columns per [`NoHitRendering`] (the thesis' evaluation).
    FirstReturn,
    /// The thresholded accumulated log-odds as they are (free / occupied / unknown per cell).
    Thresholded,
}

/// Largest K (frames accumulated) accepted: each kept frame holds an (R, A) log-odds map.
pub const MAX_FRAMES: usize = 1000;

/// Parameters of the [`CfarIsm`](crate::CfarIsm) estimator (registry name `cfar-ism`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CfarIsmParams {
    /// First stage: 2-D OS-CFAR on the Doppler-integrated power map.
    pub cfar2d: OsCfar2dParams,
    /// Second stage: 1-D OS-CFAR along each candidate's Doppler power spectrum.
    pub doppler: OsCfar1dParams,
    /// Doppler integration feeding the first stage.
    pub integration: DopplerIntegration,
    /// Per-frame inverse sensor model.
    pub ism: IsmParams,
    /// K, the number of frames accumulated (the newest included). Thesis: 25.
    pub frames: usize,
    /// A time step larger than this (s) resets the history.
    pub max_gap_s: f64,
    /// Clamping bounds of the accumulated log-odds (default OctoMap's, P 0.12 / 0.97).
    pub bounds: LogOddsBounds,
    /// Probability thresholds into free / occupied / unknown.
    pub thresholds: StateThresholds,
    /// Rendering of no-hit columns.
    pub no_hit: NoHitRendering,
    /// Which grid the estimate carries.
    pub grid: GridOutput,
}

impl Default for CfarIsmParams {
    fn default() -> Self {
        CfarIsmParams {
            cfar2d: OsCfar2dParams::default(),
            doppler: OsCfar1dParams::default(),
            integration: DopplerIntegration::PowerSum,
            ism: IsmParams::default(),
            frames: 25,
            max_gap_s: 0.5,
            bounds: LogOddsBounds::default(),
            thresholds: StateThresholds::default(),
            no_hit: NoHitRendering::Unknown,
            grid: GridOutput::FirstReturn,
        }
    }
}

impl CfarIsmParams {
    /// Check every part.
    pub fn validate(&self) -> Result<(), CfarIsmError> {
        self.cfar2d.validate()?;
        self.doppler.validate()?;
        self.ism.validate()?;
        check::int_in_range("frames", self.frames, 1, MAX_FRAMES)?;
        check::positive("max_gap_s", self.max_gap_s)?;
        self.bounds.validate()?;
        self.thresholds.validate()?;
        Ok(())
    }
}
