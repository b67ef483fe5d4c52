//! Per-patch plane fitting: lowest-point-representative seeds and the PCA plane.
//!
//! The plane fit mirrors pypatchworkpp 1.4.1: raw moments accumulated in double, the
//! covariance (divisor n − 1) cast to float, the 3×3 symmetric eigenproblem solved
//! (nalgebra's `SymmetricEigen`), eigenvalues clamped to ≥ 0 and sorted descending, the normal
//! the eigenvector of the smallest one flipped to n_z ≥ 0, mean and normal kept in float.
#![allow(
    clippy::indexing_slicing,
    reason = "fixed-size vectors and 3×3 covariance matrices indexed with constants; point indices come from the bin's own list"
)]

use nalgebra::{Matrix3, SymmetricEigen};

/// A point of a patch: float coordinates (LiDAR frame, m) and its row in the input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatchPoint {
    /// x, m.
    pub x: f32,
    /// y, m.
    pub y: f32,
    /// z, m.
    pub z: f32,
    /// Row index in the input sweep.
    pub index: u32,
}

/// Raw first and second moments of a point set, in double.
#[derive(Clone, Copy, Debug, Default)]
pub struct Moments {
    n: usize,
    s: [f64; 3],
    ss: [f64; 6], // xx, xy, xz, yy, yz, zz
}

impl Moments {
    /// Add one point.
    #[inline]
    pub fn add(&mut self, p: &PatchPoint) {
        let (x, y, z) = (p.x as f64, p.y as f64, p.z as f64);
        self.n += 1;
        self.s[0] += x;
        self.s[1] += y;
        self.s[2] += z;
        self.ss[0] += x * x;
        self.ss[1] += x * y;
        self.ss[2] += x * z;
        self.ss[3] += y * y;
        self.ss[4] += y * z;
        self.ss[5] += z * z;
    }

    /// Moments of a slice.
    pub fn of(points: &[PatchPoint]) -> Self {
        let mut m = Moments::default();
        for p in points {
            m.add(p);
        }
        m
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether no point was added.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }
}

/// A fitted patch plane (LiDAR frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneFit {
    /// Mean of the fitted points, m.
    pub mean: [f32; 3],
    /// Unit normal, n_z ≥ 0.
    pub normal: [f32; 3],
    /// Covariance eigenvalues, descending (s₀ ≥ s₁ ≥ s₂ ≥ 0), m².
    pub singular_values: [f32; 3],
    /// Offset d = −n·μ, m: the signed distance of p is n·p + d.
    pub d: f32,
}

impl Default for PlaneFit {
    /// The state of a fresh segmenter before its first fit: everything zero.
    fn default() -> Self {
        PlaneFit { mean: [0.0; 3], normal: [0.0; 3], singular_values: [0.0; 3], d: 0.0 }
    }
}

impl PlaneFit {
    /// n·p in float, in the order x, y, z (as a float matrix–vector product does).
    #[inline]
    pub fn dot(&self, p: &PatchPoint) -> f32 {
        p.x * self.normal[0] + p.y * self.normal[1] + p.z * self.normal[2]
    }

    /// Signed distance n·p + d, float, m.
    #[inline]
    pub fn signed_distance(&self, p: &PatchPoint) -> f32 {
        self.dot(p) + self.d
    }

    /// Whether a point is a ground inlier: n·p < th − d (one-sided: every point below counts).
    #[inline]
    pub fn is_inlier(&self, p: &PatchPoint, th_dist: f64) -> bool {
        (self.dot(p) as f64) < th_dist - self.d as f64
    }
}

/// Fit a plane to the moments. `None` when there are no points (upstream then keeps the
/// previous fit; the caller does the same).
pub fn fit_plane(m: &Moments) -> Option<PlaneFit> {
    if m.n == 0 {
        return None;
    }
    let n = m.n as f64;
    let mu = [m.s[0] / n, m.s[1] / n, m.s[2] / n];
    // One point: the n − 1 divisor is 0 → the covariance is NaN/0 upstream; a single point
    // has no spread, so use 1 to get the zero matrix rather than NaN.
    let denom = if m.n > 1 { n - 1.0 } else { 1.0 };
    let c = |k: usize, i: usize, j: usize| ((m.ss[k] - n * mu[i] * mu[j]) / denom) as f32;
    let (cxx, cxy, cxz, cyy, cyz, czz) = (c(0, 0, 0), c(1, 0, 1), c(2, 0, 2), c(3, 1, 1), c(4, 1, 2), c(5, 2, 2));
    let cov = Matrix3::new(cxx, cxy, cxz, cxy, cyy, cyz, cxz, cyz, czz).cast::<f64>();
    let eig = SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let sv = order.map(|k| eig.eigenvalues[k].max(0.0) as f32);
    let v = eig.eigenvectors.column(order[2]);
    let norm = v.norm();
    let mut normal =
        if norm > 0.0 { [v[0] / norm, v[1] / norm, v[2] / norm] } else { [0.0, 0.0, 1.0] }.map(|x| x as f32);
    if normal[2] < 0.0 {
        normal = normal.map(|x| -x);
    }
    let mean = mu.map(|x| x as f32);
    let d = -(normal[0] * mean[0] + normal[1] * mean[1] + normal[2] * mean[2]);
    Some(PlaneFit { mean, normal, singular_values: sv, d })
}

/// Lowest-point-representative seed selection on a z-sorted patch.
///
/// Returns the number of leading points that are seeds: all points with z < h + margin, where
/// h is the mean z of up to `num_lpr` points after the skipped run (zone 0 only: the leading
/// points with z < `skip_below`); h = 0 if there are none. Because the input is sorted by z,
/// the seeds are exactly a prefix.
pub fn seed_prefix(sorted: &[PatchPoint], skip_below: Option<f64>, num_lpr: usize, margin: f64) -> usize {
    let start = match skip_below {
        Some(limit) => sorted.iter().take_while(|p| (p.z as f64) < limit).count(),
        None => 0,
    };
    let mut sum = 0.0f64;
    let mut cnt = 0usize;
    for p in sorted[start..].iter().take(num_lpr) {
        sum += p.z as f64;
        cnt += 1;
    }
    let lpr = if cnt != 0 { sum / cnt as f64 } else { 0.0 };
    let limit = lpr + margin;
    sorted.partition_point(|p| (p.z as f64) < limit)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(x: f32, y: f32, z: f32) -> PatchPoint {
        PatchPoint { x, y, z, index: 0 }
    }

    #[test]
    fn fit_recovers_a_tilted_plane() {
        // z = 0.1 x − 0.05 y − 1.7 on a grid.
        let mut pts = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                let (x, y) = (i as f32 * 0.5, j as f32 * 0.5);
                pts.push(pt(x, y, 0.1 * x - 0.05 * y - 1.7));
            }
        }
        let fit = fit_plane(&Moments::of(&pts)).unwrap();
        let n = nalgebra::Vector3::new(-0.1f32, 0.05, 1.0).normalize();
        for k in 0..3 {
            assert!((fit.normal[k] - n[k]).abs() < 1e-4, "{:?} vs {:?}", fit.normal, n);
        }
        assert!(fit.singular_values[2] < 1e-5 && fit.singular_values[0] >= fit.singular_values[1]);
        for p in &pts {
            assert!(fit.signed_distance(p).abs() < 1e-4);
        }
    }

    #[test]
    fn seeds_are_the_low_prefix_and_zone0_skips_very_low_points() {
        let mut pts: Vec<_> = (0..30).map(|i| pt(0.0, 0.0, -1.7 + 0.01 * i as f32)).collect();
        pts.insert(0, pt(0.0, 0.0, -3.0));
        // No skip: the −3 m point drags the LPR mean down.
        let n0 = seed_prefix(&pts, None, 20, 0.125);
        let n1 = seed_prefix(&pts, Some(-2.0676), 20, 0.123);
        assert!(n1 > n0);
        // With the skip the LPR is the mean of z = −1.70 … −1.51 → −1.605; seeds z < −1.482.
        assert_eq!(n1, 1 + 22);
        assert_eq!(seed_prefix(&[], None, 20, 0.1), 0);
    }

    #[test]
    fn empty_fit_is_none() {
        assert!(fit_plane(&Moments::default()).is_none());
    }
}
