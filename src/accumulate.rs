//! Multi-frame log-odds accumulation on the polar grid (thesis eq. 3.63).
//!
//! [`LogOddsAccumulator`] keeps the last K per-frame evidence grids (log-odds of occupancy,
//! (R, A), each in the radar frame of its own time) together with their radar poses and
//! timestamps. [`accumulate_into`](LogOddsAccumulator::accumulate_into) warps every stored grid
//! into the radar frame of the **newest** one with a [`PolarWarper`], sums them, and clamps the
//! sum:
//!
//! L_acc(r, θ) = clamp( Σ_{j=0}^{K−1} L̃_{t−j→t}(r, θ), l_min, l_max ).
//!
//! Cells of the newest frame that an older frame did not see (outside its field of view after
//! the motion) receive no evidence (log-odds 0) from that frame.
//!
//! Evidence is typically zero behind the first hits; each stored frame remembers its last
//! non-zero range row, and target rows that provably sample only zero rows are skipped (which
//! adds exactly the 0 they would add — see [`PolarWarper::warp_add_nonzero_rows_into`]).
//!
//! The accumulator is agnostic to where the evidence comes from: the CFAR inverse sensor model
//! and learned estimators both hand it grids. Storage is a ring buffer of K grids allocated as
//! the buffer first fills; after that warm-up, pushing and accumulating allocate nothing.
//!
//! # Clamping
//!
//! The default bounds are OctoMap's clamping thresholds, P = 0.12 and P = 0.97, i.e. log-odds
//! ln(0.12/0.88) ≈ −1.992 and ln(0.97/0.03) ≈ +3.476. OctoMap clamps after each recursive
//! update; here the K-frame window is re-summed every frame and the clamp is applied to the sum,
//! so that one frame's outlier evidence cannot be locked in beyond the bound.
#![allow(
    clippy::indexing_slicing,
    reason = "the log-odds buffers are allocated with the geometry's grid shape at construction, and every grid passed in is shape-checked first"
)]

use nalgebra::Isometry3;
use ndarray::{Array2, ArrayView2, ArrayViewMut2};
use serde::{Deserialize, Serialize};

use crate::convert::probability_to_log_odds;
use crate::error::{check_finite_f32, Error, Result};
use crate::geometry::PolarGeometry;
use crate::warp::PolarWarper;

/// Bounds applied to accumulated log-odds (dimensionless, natural log).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogOddsBounds {
    /// Lower bound (most free), log-odds.
    pub min: f32,
    /// Upper bound (most occupied), log-odds.
    pub max: f32,
}

impl Default for LogOddsBounds {
    /// OctoMap's clamping thresholds: P 0.12 / 0.97 → log-odds ≈ −1.992 / +3.476.
    fn default() -> Self {
        LogOddsBounds::from_probabilities(0.12, 0.97)
    }
}

impl LogOddsBounds {
    /// Bounds from probabilities of occupancy (0 < p_min < p_max < 1 for finite bounds).
    pub fn from_probabilities(p_min: f32, p_max: f32) -> Self {
        LogOddsBounds { min: probability_to_log_odds(p_min), max: probability_to_log_odds(p_max) }
    }

    /// Error unless both are finite and min ≤ max.
    pub fn validate(&self) -> Result<()> {
        crate::check::ordered("log_odds_bounds", self.min, self.max, false)?;
        Ok(())
    }
}

/// One stored frame.
#[derive(Clone, Debug)]
struct Slot {
    evidence: Array2<f32>,
    /// Last range row holding a non-zero value (`None`: all zero). Evidence is zero behind the
    /// first hits, so warping can skip target rows that only reach beyond it.
    last_nonzero_row: Option<usize>,
    radar_pose: Isometry3<f64>,
    timestamp: f64,
}

/// Keeps the last K per-frame log-odds evidence grids and sums them in the newest frame
/// (see the module docs).
#[derive(Clone, Debug)]
pub struct LogOddsAccumulator {
    warper: PolarWarper,
    capacity: usize,
    bounds: LogOddsBounds,
    /// Ring buffer; grows to `capacity` slots, then reused.
    slots: Vec<Slot>,
    /// Index of the oldest stored slot.
    head: usize,
    /// Number of stored frames (≤ capacity).
    len: usize,
}

impl LogOddsAccumulator {
    /// An accumulator of the last `frames` (K ≥ 1) grids over `geometry`, clamped to `bounds`.
    pub fn new(geometry: &PolarGeometry, frames: usize, bounds: LogOddsBounds) -> Result<Self> {
        if frames == 0 {
            return Err(Error::params("frames", "the accumulator needs at least one frame"));
        }
        bounds.validate()?;
        Ok(LogOddsAccumulator {
            warper: PolarWarper::new(geometry),
            capacity: frames,
            bounds,
            slots: Vec::with_capacity(frames),
            head: 0,
            len: 0,
        })
    }

    /// The geometry of the grids.
    pub fn geometry(&self) -> &PolarGeometry {
        self.warper.geometry()
    }
    /// K, the number of frames kept.
    pub fn capacity(&self) -> usize {
        self.capacity
    }
    /// Number of frames currently stored.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether no frame is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// The clamping bounds.
    pub fn bounds(&self) -> LogOddsBounds {
        self.bounds
    }
    /// Timestamp (s) of the newest stored frame.
    pub fn latest_timestamp(&self) -> Option<f64> {
        self.newest().map(|s| s.timestamp)
    }
    /// Radar pose (world ← radar) of the newest stored frame.
    pub fn latest_pose(&self) -> Option<Isometry3<f64>> {
        self.newest().map(|s| s.radar_pose)
    }

    fn newest(&self) -> Option<&Slot> {
        (self.len > 0).then(|| &self.slots[(self.head + self.len - 1) % self.capacity])
    }

    /// Forget all stored frames (the buffers are kept for reuse).
    pub fn reset(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    /// Store one frame's evidence (log-odds, (R, A), in the radar frame at `timestamp`) with its
    /// radar pose (world ← radar) and timestamp (s). The oldest frame is dropped once K are
    /// stored. Errors on a wrong shape, non-finite evidence, pose or timestamp, or a timestamp
    /// not after the newest stored one (call [`reset`](Self::reset) first to start over).
    pub fn push(&mut self, evidence: ArrayView2<'_, f32>, radar_pose: &Isometry3<f64>, timestamp: f64) -> Result<()> {
        let expected = self.geometry().grid_shape();
        if evidence.dim() != expected {
            return Err(Error::shape(
                "accumulator evidence grid",
                format!("{expected:?} (R, A)"),
                format!("{:?}", evidence.dim()),
            ));
        }
        if let Some(((r, a), v)) = evidence.indexed_iter().find(|(_, v)| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: "accumulator evidence (log-odds)".into(),
                location: format!("(range {r}, azimuth {a})"),
                value: *v as f64,
            });
        }
        if !timestamp.is_finite() {
            return Err(Error::NonFinite {
                what: "accumulator timestamp".into(),
                location: "push".into(),
                value: timestamp,
            });
        }
        let p = radar_pose;
        if let Some(v) = p.translation.vector.iter().chain(p.rotation.coords.iter()).copied().find(|v| !v.is_finite()) {
            return Err(Error::NonFinite { what: "accumulator radar pose".into(), location: "push".into(), value: v });
        }
        if let Some(previous) = self.latest_timestamp() {
            if timestamp <= previous {
                return Err(Error::NonMonotonicTime {
                    what: "log-odds accumulator".into(),
                    index: self.len,
                    previous,
                    next: timestamp,
                });
            }
        }
        let slot_index = if self.len < self.capacity {
            let i = (self.head + self.len) % self.capacity;
            self.len += 1;
            i
        } else {
            let i = self.head;
            self.head = (self.head + 1) % self.capacity;
            i
        };
        let last_nonzero_row = (0..expected.0).rev().find(|&r| evidence.row(r).iter().any(|&v| v != 0.0));
        if slot_index < self.slots.len() {
            let slot = &mut self.slots[slot_index];
            slot.evidence.assign(&evidence);
            slot.last_nonzero_row = last_nonzero_row;
            slot.radar_pose = *radar_pose;
            slot.timestamp = timestamp;
        } else {
            // Warm-up: the ring is filled in index order, so the new slot is the next one.
            self.slots.push(Slot {
                evidence: evidence.to_owned(),
                last_nonzero_row,
                radar_pose: *radar_pose,
                timestamp,
            });
        }
        Ok(())
    }

    /// Warp every stored frame into the radar frame of the newest one, sum, clamp, and write
    /// the result (log-odds, (R, A)) into `out`. With no frame stored, `out` is all zeros (no
    /// evidence).
    pub fn accumulate_into(&self, mut out: ArrayViewMut2<'_, f32>) -> Result<()> {
        let expected = self.geometry().grid_shape();
        if out.dim() != expected {
            return Err(Error::shape(
                "accumulator output grid",
                format!("{expected:?} (R, A)"),
                format!("{:?}", out.dim()),
            ));
        }
        out.fill(0.0);
        let Some(newest) = self.newest() else {
            return Ok(());
        };
        let target_pose = newest.radar_pose;
        for j in 0..self.len {
            let slot = &self.slots[(self.head + j) % self.capacity];
            if j + 1 == self.len {
                // The newest frame is already in the target frame.
                out.zip_mut_with(&slot.evidence, |o, &e| *o += e);
            } else {
                let t = PolarWarper::source_from_target(&slot.radar_pose, &target_pose);
                self.warper.warp_add_nonzero_rows_into(
                    slot.evidence.view(),
                    &t,
                    slot.last_nonzero_row,
                    out.view_mut(),
                )?;
            }
        }
        let LogOddsBounds { min, max } = self.bounds;
        out.mapv_inplace(|v| v.clamp(min, max));
        if let Some(s) = out.as_slice() {
            check_finite_f32("accumulated log-odds", s)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_bounds_are_octomap() {
        let b = LogOddsBounds::default();
        assert!((b.min - (-1.9924)).abs() < 1e-3, "{}", b.min);
        assert!((b.max - 3.4761).abs() < 1e-3, "{}", b.max);
    }

    #[test]
    fn ring_keeps_last_k_and_rejects_time_going_back() {
        let g = PolarGeometry::compact();
        let mut acc = LogOddsAccumulator::new(&g, 2, LogOddsBounds { min: -100.0, max: 100.0 }).unwrap();
        let id = Isometry3::identity();
        for (i, v) in [1.0f32, 2.0, 4.0].into_iter().enumerate() {
            acc.push(Array2::from_elem(g.grid_shape(), v).view(), &id, i as f64).unwrap();
        }
        assert_eq!(acc.len(), 2);
        let mut out = Array2::zeros(g.grid_shape());
        acc.accumulate_into(out.view_mut()).unwrap();
        assert!(out.iter().all(|&v| (v - 6.0).abs() < 1e-4));
        let z = Array2::zeros(g.grid_shape());
        assert!(matches!(acc.push(z.view(), &id, 1.5), Err(Error::NonMonotonicTime { .. })));
        acc.reset();
        assert!(acc.is_empty());
        acc.push(z.view(), &id, 1.5).unwrap();
        assert_eq!(acc.len(), 1);
    }
}
