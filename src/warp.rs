//! Polar warping: resample a polar (R, A) grid given in the radar frame at one time into the
//! radar frame at another time.
//!
//! Multi-frame estimators (the CFAR inverse sensor model, temporal fusion of learned
//! estimators) keep per-frame evidence on the radar's own polar grid. Before evidence from
//! frame t−j can be combined with frame t it has to be expressed in frame t's grid; that is
//! what [`PolarWarper`] does (thesis eq. 3.63, the alignment L̃_{t−j→t}).
//!
//! # Method
//!
//! For every **target** cell centre (range r_i, azimuth θ_k) of the grid at time t:
//!
//! 1. The cell is placed in the radar's **horizontal plane z = 0**: p = (r_i cos θ_k,
//!    r_i sin θ_k, 0) in the target radar frame (x forward, y left, z up, metres). The polar grid
//!    is a 2-D map; slant range and horizontal range coincide on that plane.
//! 2. p is moved into the **source** radar frame: p' = T_{source←target} · p. The transform is
//!    `source_pose⁻¹ · target_pose` for radar poses (world ← radar), which is
//!    [`OdometryTrack::relative_radar_transform`](crate::OdometryTrack::relative_radar_transform)
//!    with `from = t` (target time) and `to = t − j` (source time).
//! 3. p' is projected back onto the source's horizontal plane (its z component is dropped:
//!    pitch, roll and height changes between the frames are ignored, as a 2-D map must) and
//!    converted to a fractional range index ρ = √(x'² + y'²) through
//!    [`PolarGeometry::fractional_range_bin`] and a fractional azimuth index through the
//!    arcsine mapping, [`PolarGeometry::fractional_azimuth_bin_of_sin`] of sin θ' = y'/ρ. Points
//!    behind the radar (x' ≤ 0) lie outside every field of view the geometry can describe.
//! 4. The source grid is sampled with **bilinear interpolation** in (range index, azimuth
//!    index). The azimuth grid is uniform in sin θ, so linear interpolation in the azimuth
//!    *index* is linear in sin θ, the grid's natural coordinate.
//!
//! The source field of view is the hull of the cell **centres**: fractional indices in
//! [0, R−1] × [0, A−1]. A target cell outside it receives the caller-given fill value (0 for
//! log-odds "no evidence", NaN to mark it, 0.5 for probabilities, …).
//!
//! # Precision
//!
//! The kernel works in f32 on **offsets from the target cell**: |p'| − r and sin θ' − sin θ_k
//! are computed from quantities that vanish with the motion (see `Offsets` in the source), so
//! the identity transform gives offsets of exactly 0 (every cell reproduces itself bit for bit)
//! and small motions keep f32's relative precision on the small offsets (≈1e-6 bins for the
//! motions between radar frames) instead of the ≈6e-5 bins that absolute f32 indices near
//! bin 500 would allow.
//!
//! # Cost
//!
//! Nothing per frame is precomputed beyond what is reused: the warper stores the range-bin
//! centres and cos θ_k, sin θ_k of the azimuth centres (built once). Per call a dozen transform
//! constants are derived once. Each row is processed in blocks of 64 cells in two passes: a
//! branch-free pass computing the offsets (one square root and two divisions per cell, which
//! the compiler vectorises), then the four-tap gathers. Rows run in parallel with rayon; output
//! goes into a caller-owned buffer and the scratch lives on the stack, so a call allocates
//! nothing.
#![allow(
    clippy::indexing_slicing,
    reason = "taps are clamped offsets from a target cell and `sample` checks them against (R, A) before reading; the per-row tables have one entry per bin"
)]

use nalgebra::Isometry3;
use ndarray::{ArrayView2, ArrayViewMut2};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geometry::PolarGeometry;

/// The planar part of a rigid transform: p' = M·p + t restricted to x, y with z = 0.
/// The per-call constants of a transform, in the small-offset form the kernel uses.
///
/// With M the planar (x, y) block of the rotation and t the planar translation, a target point
/// p = r·(c, s) maps to p' = M·p + t. Writing G = MᵀM − I, h = Mᵀt:
/// |p'|² − r² = r²·(c²G₀₀ + 2csG₀₁ + s²G₁₁) + 2r·(c·h₀ + s·h₁) + |t|², and
/// y' − s·|p'| = r·(M₁₀c + (M₁₁ − 1)s) + t_y − s·(|p'| − r). Both vanish for the identity, so the
/// index *offsets* from the target cell are computed from small quantities and are exactly 0
/// there, even in f32.
#[derive(Clone, Copy, Debug)]
struct Offsets {
    m00: f32,
    m01: f32,
    m10: f32,
    m11_minus_1: f32,
    tx: f32,
    ty: f32,
    g00: f32,
    g01x2: f32,
    g11: f32,
    h0x2: f32,
    h1x2: f32,
    tt: f32,
}

impl Offsets {
    fn of(t: &Isometry3<f64>) -> Self {
        let m = t.rotation.to_rotation_matrix();
        let m = m.matrix();
        let (m00, m01, m10, m11) = (m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
        let (tx, ty) = (t.translation.vector.x, t.translation.vector.y);
        Offsets {
            m00: m00 as f32,
            m01: m01 as f32,
            m10: m10 as f32,
            m11_minus_1: (m11 - 1.0) as f32,
            tx: tx as f32,
            ty: ty as f32,
            g00: (m00 * m00 + m10 * m10 - 1.0) as f32,
            g01x2: (2.0 * (m00 * m01 + m10 * m11)) as f32,
            g11: (m01 * m01 + m11 * m11 - 1.0) as f32,
            h0x2: (2.0 * (m00 * tx + m10 * ty)) as f32,
            h1x2: (2.0 * (m01 * tx + m11 * ty)) as f32,
            tt: (tx * tx + ty * ty) as f32,
        }
    }
}

/// Resamples polar (R, A) grids of f32 between radar frames (see the module docs).
///
/// Built once per geometry; [`warp_into`](Self::warp_into) and
/// [`warp_add_into`](Self::warp_add_into) are the per-frame calls.
#[derive(Clone, Debug)]
pub struct PolarWarper {
    geometry: PolarGeometry,
    /// Range-bin centres, m.
    ranges: Vec<f32>,
    /// cos θ_k of the azimuth-bin centres.
    cos_azimuth: Vec<f32>,
    /// sin θ_k of the azimuth-bin centres.
    sin_azimuth: Vec<f32>,
    /// Range bins per metre (the geometry's linear range index map).
    range_bins_per_m: f32,
    /// Azimuth bins per unit of sin θ (the index decreases as sin θ grows).
    azimuth_bins_per_sin: f32,
}

/// How the warped value is combined with the output cell.
#[derive(Clone, Copy)]
enum Combine {
    Overwrite,
    Add,
}

impl PolarWarper {
    /// A warper for grids over `geometry` (source and target share it).
    pub fn new(geometry: &PolarGeometry) -> Self {
        let ranges = geometry.range_centres().iter().map(|&r| r as f32).collect();
        let cos_azimuth = geometry.azimuth_centres().iter().map(|a| a.cos() as f32).collect();
        let sin_azimuth = geometry.azimuth_sines().iter().map(|&s| s as f32).collect();
        // Slopes of the geometry's own (linear) index maps.
        let range_bins_per_m = (geometry.fractional_range_bin(1.0) - geometry.fractional_range_bin(0.0)) as f32;
        let azimuth_bins_per_sin =
            (geometry.fractional_azimuth_bin_of_sin(0.0) - geometry.fractional_azimuth_bin_of_sin(1.0)) as f32;
        PolarWarper {
            geometry: geometry.clone(),
            ranges,
            cos_azimuth,
            sin_azimuth,
            range_bins_per_m,
            azimuth_bins_per_sin,
        }
    }

    /// The geometry of source and target grids.
    pub fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }

    /// The transform T_{source←target} (maps points in the target radar frame into the source
    /// radar frame) from two radar poses (world ← radar).
    pub fn source_from_target(source_pose: &Isometry3<f64>, target_pose: &Isometry3<f64>) -> Isometry3<f64> {
        source_pose.inverse() * target_pose
    }

    /// Warp `source` (R, A), given in the source radar frame, into the target radar frame and
    /// write it into `out` (R, A). `source_from_target` maps target-frame points into the source
    /// frame (see [`source_from_target`](Self::source_from_target)). Target cells whose centre
    /// falls outside the source field of view get `fill`.
    ///
    /// Errors on a shape mismatch, a non-standard-layout array, or a non-finite transform.
    pub fn warp_into(
        &self,
        source: ArrayView2<'_, f32>,
        source_from_target: &Isometry3<f64>,
        fill: f32,
        out: ArrayViewMut2<'_, f32>,
    ) -> Result<()> {
        self.run(source, source_from_target, fill, out, Combine::Overwrite, usize::MAX)
    }

    /// Like [`warp_into`](Self::warp_into) but **adds** the warped values to `out` (cells
    /// outside the field of view add `fill`). The multi-frame accumulator sums this way without
    /// a temporary grid.
    pub fn warp_add_into(
        &self,
        source: ArrayView2<'_, f32>,
        source_from_target: &Isometry3<f64>,
        fill: f32,
        out: ArrayViewMut2<'_, f32>,
    ) -> Result<()> {
        self.run(source, source_from_target, fill, out, Combine::Add, usize::MAX)
    }

    /// Like [`warp_add_into`](Self::warp_add_into) with fill 0, for a source whose rows beyond
    /// `last_nonzero_row` are all zero: target rows that provably sample only those rows (or
    /// nothing) are skipped, which adds exactly what warping them would add (0). `None` = the
    /// source is all zero (nothing to add). The multi-frame accumulator uses this: per-frame
    /// evidence is zero behind the first hits.
    pub fn warp_add_nonzero_rows_into(
        &self,
        source: ArrayView2<'_, f32>,
        source_from_target: &Isometry3<f64>,
        last_nonzero_row: Option<usize>,
        out: ArrayViewMut2<'_, f32>,
    ) -> Result<()> {
        let limit = match last_nonzero_row {
            None => 0,
            Some(row) => self.target_rows_reaching(source_from_target, row),
        };
        self.run(source, source_from_target, 0.0, out, Combine::Add, limit)
    }

    /// Number of leading target rows whose source positions can reach source rows
    /// 0..=`source_row` + 1 (the bilinear stencil's far tap); rows beyond it sample only source
    /// rows after `source_row`. Conservative: |p'| ≥ σ_min(M)·r − |t| for the planar block M and
    /// translation t, with one range bin of margin for f32 rounding in the kernel.
    fn target_rows_reaching(&self, t: &Isometry3<f64>, source_row: usize) -> usize {
        let m = t.rotation.to_rotation_matrix();
        let m = m.matrix();
        let block = nalgebra::Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
        let sigma_min = block.singular_values().min();
        let shift = t.translation.vector.xy().norm();
        let reach = self.geometry.range_of(source_row + 1) + self.geometry.range_bin_m();
        // Rows are sorted by range; the first row beyond reach and all after it are skipped.
        let ranges = self.geometry.range_centres();
        ranges.partition_point(|&r| sigma_min * r - shift < reach)
    }

    fn check(&self, what: &str, dim: (usize, usize)) -> Result<()> {
        let expected = self.geometry.grid_shape();
        if dim != expected {
            return Err(Error::shape(
                format!("{what} for geometry `{}`", self.geometry.name()),
                format!("{expected:?} (R, A)"),
                format!("{dim:?}"),
            ));
        }
        Ok(())
    }

    fn run(
        &self,
        source: ArrayView2<'_, f32>,
        source_from_target: &Isometry3<f64>,
        fill: f32,
        mut out: ArrayViewMut2<'_, f32>,
        combine: Combine,
        row_limit: usize,
    ) -> Result<()> {
        self.check("warp source grid", source.dim())?;
        self.check("warp output grid", out.dim())?;
        let t = source_from_target;
        let coords = t.translation.vector.iter().chain(t.rotation.coords.iter());
        if let Some(v) = coords.copied().find(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: "warp transform".into(),
                location: "source ← target".into(),
                value: v,
            });
        }
        let src = source
            .as_slice()
            .ok_or_else(|| Error::shape("warp source grid", "a standard-layout (row-major) array", "a strided view"))?;
        let dst = out
            .as_slice_mut()
            .ok_or_else(|| Error::shape("warp output grid", "a standard-layout (row-major) array", "a strided view"))?;
        let offsets = Offsets::of(t);
        let (range_bins, azimuth_bins) = self.geometry.grid_shape();
        let rows = row_limit.min(range_bins);
        dst[..rows * azimuth_bins].par_chunks_mut(azimuth_bins).enumerate().for_each(|(range_bin, row)| {
            let r = self.ranges[range_bin];
            let mut taps = Taps::default();
            for (chunk, cells) in row.chunks_mut(CHUNK).enumerate() {
                let start = chunk * CHUNK;
                let n = cells.len();
                self.source_offsets(
                    &offsets,
                    r,
                    &self.cos_azimuth[start..start + n],
                    &self.sin_azimuth[start..start + n],
                    &mut taps,
                );
                for (k, cell) in cells.iter_mut().enumerate() {
                    let tap = Tap {
                        range_step: taps.range_step[k],
                        range_weight: taps.range_weight[k],
                        azimuth_step: taps.azimuth_step[k],
                        azimuth_weight: taps.azimuth_weight[k],
                        ahead: taps.ahead[k] > 0.0,
                    };
                    let v = sample(src, range_bins, azimuth_bins, range_bin, start + k, &tap).unwrap_or(fill);
                    match combine {
                        Combine::Overwrite => *cell = v,
                        Combine::Add => *cell += v,
                    }
                }
            }
        });
        Ok(())
    }

    /// Source index offsets (integer part and fraction, relative to the target cell) of the
    /// target cells at range `r` (m) with column cos θ_k, sin θ_k, into structure-of-arrays
    /// scratch. Branch-free f32 so that the compiler vectorises it; a point behind the radar
    /// (x' ≤ 0) is marked by a non-positive `ahead`.
    #[inline]
    fn source_offsets(&self, o: &Offsets, r: f32, cos: &[f32], sin: &[f32], taps: &mut Taps) {
        let n = CHUNK.min(cos.len()).min(sin.len());
        for k in 0..n {
            let (c, s) = (cos[k], sin[k]);
            // |p'|² − r² and |p'| − r, from small quantities (see `Offsets`).
            let d = r * r * (c * c * o.g00 + c * s * o.g01x2 + s * s * o.g11) + r * (c * o.h0x2 + s * o.h1x2) + o.tt;
            let rho = (r * r + d).max(0.0).sqrt();
            let q = d / (rho + r);
            let dr = if d == 0.0 { 0.0 } else { q };
            // sin θ' − sin θ_k = (y' − s·|p'|) / |p'|.
            let num = r * (o.m10 * c + o.m11_minus_1 * s) + o.ty - s * dr;
            let u = num / rho;
            let ds = if num == 0.0 { 0.0 } else { u };
            taps.ahead[k] = r * (o.m00 * c + o.m01 * s) + o.tx;
            let range_offset = (dr * self.range_bins_per_m).clamp(-1.0e6, 1.0e6);
            let azimuth_offset = (-ds * self.azimuth_bins_per_sin).clamp(-1.0e6, 1.0e6);
            let (ri, rw) = floor_split(range_offset);
            let (ai, aw) = floor_split(azimuth_offset);
            taps.range_step[k] = ri;
            taps.range_weight[k] = rw;
            taps.azimuth_step[k] = ai;
            taps.azimuth_weight[k] = aw;
        }
    }
}

/// Structure-of-arrays scratch of one block's taps (on the stack).
struct Taps {
    range_step: [i32; CHUNK],
    range_weight: [f32; CHUNK],
    azimuth_step: [i32; CHUNK],
    azimuth_weight: [f32; CHUNK],
    /// x' of the source point (> 0: in front of the radar).
    ahead: [f32; CHUNK],
}

impl Default for Taps {
    fn default() -> Self {
        Taps {
            range_step: [0; CHUNK],
            range_weight: [0.0; CHUNK],
            azimuth_step: [0; CHUNK],
            azimuth_weight: [0.0; CHUNK],
            ahead: [0.0; CHUNK],
        }
    }
}

/// Columns per block of the two-pass row kernel (offsets, then gathers).
const CHUNK: usize = 64;

/// Where one target cell samples the source: integer steps from the target cell and the
/// bilinear weights of the next cell along range and azimuth.
#[derive(Clone, Copy, Debug)]
struct Tap {
    range_step: i32,
    range_weight: f32,
    azimuth_step: i32,
    azimuth_weight: f32,
    ahead: bool,
}

/// (⌊x⌋, x − ⌊x⌋) without a libm call (vectorisable on baseline x86-64); |x| ≤ 1e6 (the caller
/// clamps; NaN gives step 0 and a NaN weight, which the bounds check rejects).
#[inline]
fn floor_split(x: f32) -> (i32, f32) {
    let t = x as i32;
    let t = if (t as f32) > x { t - 1 } else { t };
    (t, x - t as f32)
}

/// Source index (and its weight) along one axis, or `None` outside [0, n−1].
#[inline]
fn axis(target: usize, step: i32, weight: f32, n: usize) -> Option<(usize, usize, f32)> {
    let lo = target as i64 + step as i64;
    if weight.is_nan() || weight < 0.0 || lo < 0 || lo >= n as i64 {
        return None;
    }
    let lo = lo as usize;
    if lo + 1 < n {
        Some((lo, lo + 1, weight))
    } else if weight == 0.0 {
        Some((lo, lo, 0.0))
    } else {
        None
    }
}

/// Bilinear sample of `src` for target cell (range_bin, azimuth_bin); `None` outside the field
/// of view.
#[inline]
fn sample(
    src: &[f32],
    range_bins: usize,
    azimuth_bins: usize,
    range_bin: usize,
    azimuth_bin: usize,
    tap: &Tap,
) -> Option<f32> {
    if !tap.ahead {
        return None;
    }
    let (r0, r1, wr) = axis(range_bin, tap.range_step, tap.range_weight, range_bins)?;
    let (a0, a1, wa) = axis(azimuth_bin, tap.azimuth_step, tap.azimuth_weight, azimuth_bins)?;
    let v00 = src[r0 * azimuth_bins + a0];
    // Skip taps with zero weight so that a NaN neighbour outside the stencil's support does
    // not leak into an exactly-on-centre sample.
    let near = if wa == 0.0 { v00 } else { v00 + wa * (src[r0 * azimuth_bins + a1] - v00) };
    if wr == 0.0 {
        return Some(near);
    }
    let v10 = src[r1 * azimuth_bins + a0];
    let far = if wa == 0.0 { v10 } else { v10 + wa * (src[r1 * azimuth_bins + a1] - v10) };
    Some(near + wr * (far - near))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    #[test]
    fn identity_is_identity_on_compact() {
        let g = PolarGeometry::compact();
        let w = PolarWarper::new(&g);
        let src = Array2::from_shape_fn(g.grid_shape(), |(r, a)| (r * 1000 + a) as f32);
        let mut out = Array2::zeros(g.grid_shape());
        w.warp_into(src.view(), &Isometry3::identity(), f32::NAN, out.view_mut()).unwrap();
        assert_eq!(src, out);
    }

    #[test]
    fn rejects_bad_shapes_and_transforms() {
        let g = PolarGeometry::compact();
        let w = PolarWarper::new(&g);
        let src = Array2::<f32>::zeros((3, 3));
        let mut out = Array2::zeros(g.grid_shape());
        assert!(matches!(
            w.warp_into(src.view(), &Isometry3::identity(), 0.0, out.view_mut()),
            Err(Error::Shape { .. })
        ));
        let src = Array2::<f32>::zeros(g.grid_shape());
        let bad = Isometry3::translation(f64::NAN, 0.0, 0.0);
        assert!(matches!(w.warp_into(src.view(), &bad, 0.0, out.view_mut()), Err(Error::NonFinite { .. })));
    }
}
