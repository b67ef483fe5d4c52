//! Relative-height filtering, polar projection, the binary obstacle map and the first return
//! (thesis eqs. 3.2–3.9).
#![allow(
    clippy::indexing_slicing,
    reason = "bins come from the geometry's clamped look-ups, so they index its (R, A) buffers"
)]

use ndarray::Array2;

use super::ground_plane::GroundPlane;
use super::params::HeightBand;
use crate::error::Result;
use crate::first_return::FirstReturn;
use crate::geometry::PolarGeometry;

/// Keep the radar-frame points whose height above `plane` lies in the band (inclusive),
/// appending them to `out`. Returns the number kept.
pub fn relative_height_filter(
    points: &[[f32; 3]],
    plane: &GroundPlane,
    band: &HeightBand,
    out: &mut Vec<[f32; 3]>,
) -> usize {
    let before = out.len();
    out.extend(points.iter().filter(|p| {
        let h = plane.height_of(p);
        h >= band.min_m && h <= band.max_m
    }));
    out.len() - before
}

/// The polar cell (range bin, azimuth bin) of a radar-frame point: nearest range-bin centre
/// to r = √(x²+y²+z²) and nearest azimuth-bin centre (in angle, non-uniform grid) to
/// atan2(y, x). `None` outside the grid (beyond the last range bin, outside the azimuth field
/// of view).
#[inline]
pub fn project_point(geometry: &PolarGeometry, p: &[f32; 3]) -> Option<(usize, usize)> {
    geometry.nearest_bin_of_point(p[0] as f64, p[1] as f64, p[2] as f64)
}

/// Fill the binary obstacle map O(r, θ) (shape (R, A), cleared first) from radar-frame
/// obstacle points. Returns how many points landed on the grid.
pub fn obstacle_map(geometry: &PolarGeometry, points: &[[f32; 3]], map: &mut Array2<bool>) -> usize {
    let shape = geometry.grid_shape();
    if map.dim() != shape {
        *map = Array2::from_elem(shape, false);
    } else {
        map.fill(false);
    }
    let mut landed = 0;
    for p in points {
        if let Some((r, a)) = project_point(geometry, p) {
            map[(r, a)] = true;
            landed += 1;
        }
    }
    landed
}

/// First return per column: the smallest range bin with O = 1, or no-hit (= R) for a column
/// without obstacle evidence (thesis eq. 3.8). Every index is ≤ R by construction, so this
/// never fails; the `Result` is `FirstReturn::new`'s.
pub fn first_return_of_map(map: &Array2<bool>) -> Result<FirstReturn> {
    let (r, a) = map.dim();
    let mut bins = vec![r; a];
    // Row-major (R, A): scan rows near to far and fill each column once.
    let mut open = a;
    for (range_bin, row) in map.outer_iter().enumerate() {
        for (az, &hit) in row.iter().enumerate() {
            if hit && bins[az] == r {
                bins[az] = range_bin;
                open -= 1;
            }
        }
        if open == 0 {
            break;
        }
    }
    FirstReturn::new(bins, r)
}
