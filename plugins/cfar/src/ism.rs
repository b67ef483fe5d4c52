//! The per-frame inverse sensor model (ISM): first hits per azimuth column → log-odds evidence
//! on the polar grid (thesis §3.2.2, eqs. 3.61–3.62).
//!
//! Per column with first hit h (the nearest detection):
//!
//! * r < h: l_free·(1 − g(r − h)) + l_occ·g(r − h) — free space, blending into the occupied
//!   Gaussian near the hit;
//! * r ≥ h: l_occ·g(r − h) — the occupied Gaussian's far half;
//! * g(d) = exp(−d² / (2σ²)) for |d| ≤ ⌈3σ⌉, else 0: nothing behind the hit beyond the
//!   Gaussian's support (those cells are not observable).
//!
//! A column without a detection (h = R) gets no evidence at all (log-odds 0 everywhere), so
//! missed detections never accumulate into free space.
#![allow(clippy::indexing_slicing, reason = "grids are shape-checked on entry; column indices are < A")]

use ndarray::{ArrayView2, ArrayViewMut2};
use rayon::prelude::*;

use crate::error::CfarIsmError;
use crate::params::IsmParams;

/// The ISM plan: validated parameters and the Gaussian kernel, built once.
#[derive(Clone, Debug)]
pub struct InverseSensorModel {
    params: IsmParams,
    /// g(d) for d = 0..=half_width.
    kernel: Vec<f32>,
}

impl InverseSensorModel {
    /// Validate and build the kernel.
    pub fn new(params: IsmParams) -> Result<Self, CfarIsmError> {
        params.validate()?;
        let sigma = params.occupied_sigma_bins;
        let half = (3.0 * sigma).ceil() as usize;
        let kernel = (0..=half).map(|d| (-((d * d) as f32) / (2.0 * sigma * sigma)).exp()).collect();
        Ok(InverseSensorModel { params, kernel })
    }
    /// The parameters.
    pub fn params(&self) -> &IsmParams {
        &self.params
    }
    /// Support half-width ⌈3σ⌉ of the occupied Gaussian, range bins.
    pub fn half_width(&self) -> usize {
        self.kernel.len() - 1
    }

    /// Evidence (log-odds) of one cell at range bin `range_bin` in a column whose first hit is
    /// `hit` (`hit ≥ range_bins` = no detection).
    #[inline]
    pub fn cell(&self, range_bin: usize, hit: usize, range_bins: usize) -> f32 {
        if hit >= range_bins {
            return 0.0;
        }
        let g = self.kernel.get(range_bin.abs_diff(hit)).copied().unwrap_or(0.0);
        let occ = self.params.occupied_log_odds * g;
        if range_bin < hit {
            self.params.free_log_odds * (1.0 - g) + occ
        } else {
            occ
        }
    }

    /// Evidence grid (R, A) from first hits per column (R = no detection) into a caller-owned
    /// grid. Errors on a length or shape mismatch.
    pub fn evidence_into(&self, first_hits: &[usize], mut out: ArrayViewMut2<'_, f32>) -> Result<(), CfarIsmError> {
        let (r, a) = out.dim();
        if first_hits.len() != a {
            return Err(radar_ogm::Error::shape("ISM first hits (one per azimuth column)", a, first_hits.len()).into());
        }
        if let Some(col) = first_hits.iter().position(|&h| h > r) {
            return Err(radar_ogm::Error::shape(
                format!("ISM first hit of column {col}"),
                format!("≤ {r} (R = none)"),
                first_hits[col],
            )
            .into());
        }
        let dst = out
            .as_slice_mut()
            .ok_or_else(|| radar_ogm::Error::shape("ISM evidence grid", "a standard-layout array", "a strided view"))?;
        dst.par_chunks_mut(a).enumerate().for_each(|(range_bin, row)| {
            for (cell, &hit) in row.iter_mut().zip(first_hits) {
                *cell = self.cell(range_bin, hit, r);
            }
        });
        Ok(())
    }

    /// Evidence from a detection mask D_t (R, A): first hits = nearest detection per column.
    pub fn evidence_from_mask_into(
        &self,
        detections: ArrayView2<'_, bool>,
        first_hits: &mut [usize],
        out: ArrayViewMut2<'_, f32>,
    ) -> Result<(), CfarIsmError> {
        if detections.dim() != out.dim() {
            return Err(radar_ogm::Error::shape(
                "ISM detection mask",
                format!("{:?}", out.dim()),
                format!("{:?}", detections.dim()),
            )
            .into());
        }
        first_hits_of_mask(detections, first_hits)?;
        self.evidence_into(first_hits, out)
    }
}

/// Nearest detected range bin per column of a detection mask (R = none), eq. 3.62.
pub fn first_hits_of_mask(detections: ArrayView2<'_, bool>, first_hits: &mut [usize]) -> Result<(), CfarIsmError> {
    let (r, a) = detections.dim();
    if first_hits.len() != a {
        return Err(radar_ogm::Error::shape("first-hit buffer", a, first_hits.len()).into());
    }
    for (col, hit) in first_hits.iter_mut().enumerate() {
        *hit = (0..r).find(|&row| detections[[row, col]]).unwrap_or(r);
    }
    Ok(())
}
