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
//! [0, R−1] × [0, A−1] (with a 1e-9 bin tolerance so that the identity transform reproduces
//! the edge cells exactly). A target cell outside it receives the caller-given fill value
//! (0 for log-odds "no evidence", NaN to mark it, 0.5 for probabilities, …).
//!
//! # Cost
//!
//! Nothing per frame is precomputed beyond what is reused: the warper stores the range-bin
//! centres and cos θ_k, sin θ_k of the azimuth centres (built once). Per call the transform's
//! planar part is read once; per cell the work is two multiply-adds, one square root, one
//! division and a four-tap interpolation. Rows are processed in parallel with rayon; output goes
//! into a caller-owned buffer, so a call allocates nothing.

use nalgebra::Isometry3;
use ndarray::{ArrayView2, ArrayViewMut2};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geometry::PolarGeometry;

/// Tolerance, in bins, by which a fractional index may leave [0, n−1] and still be clamped onto
/// the edge (rounding in the identity transform).
const EDGE_TOLERANCE_BINS: f64 = 1e-9;

/// The planar part of a rigid transform: p' = M·p + t restricted to x, y with z = 0.
#[derive(Clone, Copy, Debug)]
struct Planar {
    m00: f64,
    m01: f64,
    m10: f64,
    m11: f64,
    tx: f64,
    ty: f64,
}

impl Planar {
    fn of(t: &Isometry3<f64>) -> Self {
        let m = t.rotation.to_rotation_matrix();
        let m = m.matrix();
        Planar {
            m00: m[(0, 0)],
            m01: m[(0, 1)],
            m10: m[(1, 0)],
            m11: m[(1, 1)],
            tx: t.translation.vector.x,
            ty: t.translation.vector.y,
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
    ranges: Vec<f64>,
    /// cos θ_k of the azimuth-bin centres.
    cos_azimuth: Vec<f64>,
    /// sin θ_k of the azimuth-bin centres.
    sin_azimuth: Vec<f64>,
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
        let ranges = geometry.range_centres().to_vec();
        let cos_azimuth = geometry.azimuth_centres().iter().map(|a| a.cos()).collect();
        let sin_azimuth = geometry.azimuth_sines().to_vec();
        PolarWarper { geometry: geometry.clone(), ranges, cos_azimuth, sin_azimuth }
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
        self.run(source, source_from_target, fill, out, Combine::Overwrite)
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
        self.run(source, source_from_target, fill, out, Combine::Add)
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
        let planar = Planar::of(t);
        let (range_bins, azimuth_bins) = self.geometry.grid_shape();
        dst.par_chunks_mut(azimuth_bins).enumerate().for_each(|(range_bin, row)| {
            let r = self.ranges[range_bin];
            for (azimuth_bin, cell) in row.iter_mut().enumerate() {
                let x = r * self.cos_azimuth[azimuth_bin];
                let y = r * self.sin_azimuth[azimuth_bin];
                let xs = planar.m00 * x + planar.m01 * y + planar.tx;
                let ys = planar.m10 * x + planar.m11 * y + planar.ty;
                let v = self.sample(src, range_bins, azimuth_bins, xs, ys).unwrap_or(fill);
                match combine {
                    Combine::Overwrite => *cell = v,
                    Combine::Add => *cell += v,
                }
            }
        });
        Ok(())
    }

    /// Bilinear sample of `src` at the source-frame planar point (x, y); `None` outside the
    /// field of view.
    #[inline]
    fn sample(&self, src: &[f32], range_bins: usize, azimuth_bins: usize, x: f64, y: f64) -> Option<f32> {
        if x <= 0.0 {
            return None;
        }
        let rho = (x * x + y * y).sqrt();
        let fr = edge_clamp(self.geometry.fractional_range_bin(rho), range_bins)?;
        let fa = edge_clamp(self.geometry.fractional_azimuth_bin_of_sin(y / rho), azimuth_bins)?;
        let (r0, wr) = split(fr, range_bins);
        let (a0, wa) = split(fa, azimuth_bins);
        let r1 = (r0 + 1).min(range_bins - 1);
        let a1 = (a0 + 1).min(azimuth_bins - 1);
        let (wr, wa) = (wr as f32, wa as f32);
        let v00 = src[r0 * azimuth_bins + a0];
        let v01 = src[r0 * azimuth_bins + a1];
        let v10 = src[r1 * azimuth_bins + a0];
        let v11 = src[r1 * azimuth_bins + a1];
        // Skip taps with zero weight so that a NaN neighbour outside the stencil's support does
        // not leak into an exactly-on-centre sample.
        let near = if wa == 0.0 { v00 } else { v00 + wa * (v01 - v00) };
        if wr == 0.0 {
            return Some(near);
        }
        let far = if wa == 0.0 { v10 } else { v10 + wa * (v11 - v10) };
        Some(near + wr * (far - near))
    }
}

/// A fractional index clamped onto [0, n−1] if it lies within the edge tolerance; `None` outside.
#[inline]
fn edge_clamp(f: f64, n: usize) -> Option<f64> {
    let max = (n - 1) as f64;
    if f >= -EDGE_TOLERANCE_BINS && f <= max + EDGE_TOLERANCE_BINS {
        Some(f.clamp(0.0, max))
    } else {
        None
    }
}

/// Lower index and weight of the upper neighbour of a fractional index in [0, n−1].
#[inline]
fn split(f: f64, n: usize) -> (usize, f64) {
    let lo = (f.floor() as usize).min(n.saturating_sub(2));
    (lo, f - lo as f64)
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
        for (a, b) in src.iter().zip(out.iter()) {
            assert!((a - b).abs() <= 1e-3 * a.abs().max(1.0), "{a} vs {b}");
        }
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
