//! The local ground plane z = ax + by + c (radar frame) with residual refinement, acceptance
//! tests and the fallback chain (thesis §3.1.2, eq. 3.1).
//!
//! 1. Least-squares fit of z on (x, y) to all ground points.
//! 2. Drop points whose absolute **normal** residual |z − (ax+by+c)| / √(1+a²+b²) exceeds
//!    `residual_threshold_m` (0.08 m).
//! 3. Fewer than `min_inliers` (20) inliers left → rejected; else refit on the inliers.
//! 4. Accept only if the RMSE of the refit's normal residuals over those inliers is ≤
//!    `max_rmse_m` (0.08 m) and their median ≤ `max_median_m` (0.05 m). The thesis does not
//!    say over which set the two statistics are taken; we take the inliers the refit used (the
//!    set whose fit they judge).
//! 5. Rejected → the last accepted plane of an earlier frame; none → z = −1.8223 m.
#![allow(
    clippy::indexing_slicing,
    reason = "fixed-size point arrays ([f32; 4], 3×3 matrices) indexed with constants below their length"
)]

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::params::GroundPlaneParams;

/// A plane z = a·x + b·y + c in the radar frame (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroundPlane {
    /// ∂z/∂x.
    pub a: f64,
    /// ∂z/∂y.
    pub b: f64,
    /// Height at the origin, m.
    pub c: f64,
}

impl GroundPlane {
    /// A horizontal plane at height `z` (m).
    pub fn constant(z: f64) -> Self {
        GroundPlane { a: 0.0, b: 0.0, c: z }
    }
    /// Ground height under (x, y), m.
    #[inline]
    pub fn z_at(&self, x: f64, y: f64) -> f64 {
        self.a * x + self.b * y + self.c
    }
    /// Height of a point above the plane, h = z − (ax + by + c), m (thesis eq. 3.2).
    #[inline]
    pub fn height_of(&self, p: &[f32; 3]) -> f64 {
        p[2] as f64 - self.z_at(p[0] as f64, p[1] as f64)
    }
    /// Absolute normal (orthogonal) residual, m.
    #[inline]
    pub fn normal_residual(&self, p: &[f32; 3]) -> f64 {
        self.height_of(p).abs() / (1.0 + self.a * self.a + self.b * self.b).sqrt()
    }
}

/// Why a fit was not accepted.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum PlaneRejection {
    /// Too few points to fit a plane at all (fewer than 3 or collinear in x–y).
    Degenerate {
        /// Points offered.
        points: usize,
    },
    /// Too few inliers after the residual filter.
    TooFewInliers {
        /// Inliers found.
        inliers: usize,
        /// Inliers needed.
        needed: usize,
    },
    /// RMSE of the refit's residuals above the limit.
    RmseTooLarge {
        /// RMSE, m.
        rmse_m: f64,
        /// Limit, m.
        limit_m: f64,
    },
    /// Median absolute residual above the limit.
    MedianTooLarge {
        /// Median, m.
        median_m: f64,
        /// Limit, m.
        limit_m: f64,
    },
}

/// An accepted fit and its statistics.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlaneFitStats {
    /// The refit plane.
    pub plane: GroundPlane,
    /// Inliers used by the refit.
    pub inliers: usize,
    /// RMSE of the normal residuals over the inliers, m.
    pub rmse_m: f64,
    /// Median absolute normal residual over the inliers, m.
    pub median_m: f64,
}

/// Least-squares z = ax + by + c over the points, or `None` if degenerate (< 3 points or the
/// x–y positions collinear). Coordinates are centred for conditioning.
pub fn least_squares_plane<'a>(points: impl Iterator<Item = &'a [f32; 3]> + Clone) -> Option<GroundPlane> {
    let (mut n, mut sx, mut sy, mut sz) = (0usize, 0.0, 0.0, 0.0);
    for p in points.clone() {
        n += 1;
        sx += p[0] as f64;
        sy += p[1] as f64;
        sz += p[2] as f64;
    }
    if n < 3 {
        return None;
    }
    let (mx, my, mz) = (sx / n as f64, sy / n as f64, sz / n as f64);
    let (mut xx, mut xy, mut yy, mut xz, mut yz) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for p in points {
        let (x, y, z) = (p[0] as f64 - mx, p[1] as f64 - my, p[2] as f64 - mz);
        xx += x * x;
        xy += x * y;
        yy += y * y;
        xz += x * z;
        yz += y * z;
    }
    let det = xx * yy - xy * xy;
    // Relative test: collinear (or coincident) x–y positions make the normal equations singular.
    if det.is_nan() || det <= 1e-12 * (xx * yy).max(f64::MIN_POSITIVE) {
        return None;
    }
    let m = Matrix3::new(xx, xy, 0.0, xy, yy, 0.0, 0.0, 0.0, 1.0);
    let sol = m.lu().solve(&Vector3::new(xz, yz, 0.0))?;
    let (a, b) = (sol[0], sol[1]);
    Some(GroundPlane { a, b, c: mz - a * mx - b * my })
}

/// The acceptance tests on a set of absolute residuals (m): RMSE ≤ `max_rmse_m`, then median
/// ≤ `max_median_m`. Reorders `residuals`. Returns (RMSE, median).
pub fn check_acceptance(residuals: &mut [f64], params: &GroundPlaneParams) -> Result<(f64, f64), PlaneRejection> {
    if residuals.is_empty() {
        return Err(PlaneRejection::Degenerate { points: 0 });
    }
    let n = residuals.len();
    let rmse = (residuals.iter().map(|r| r * r).sum::<f64>() / n as f64).sqrt();
    let median = median_in_place(residuals);
    if rmse.is_nan() || rmse > params.max_rmse_m {
        return Err(PlaneRejection::RmseTooLarge { rmse_m: rmse, limit_m: params.max_rmse_m });
    }
    if median.is_nan() || median > params.max_median_m {
        return Err(PlaneRejection::MedianTooLarge { median_m: median, limit_m: params.max_median_m });
    }
    Ok((rmse, median))
}

/// Median (mean of the two middle values for an even count). Reorders the slice.
fn median_in_place(v: &mut [f64]) -> f64 {
    let n = v.len();
    let (_, &mut hi, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    if n % 2 == 1 {
        hi
    } else {
        let lo = v[..n / 2].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lo + hi)
    }
}

/// Fit, refine and test a ground plane on radar-frame ground points (m). `scratch` is a
/// reusable buffer for the inliers.
pub fn fit_ground_plane(
    points: &[[f32; 3]],
    params: &GroundPlaneParams,
    scratch: &mut Vec<[f32; 3]>,
) -> Result<PlaneFitStats, PlaneRejection> {
    let first = least_squares_plane(points.iter()).ok_or(PlaneRejection::Degenerate { points: points.len() })?;
    scratch.clear();
    scratch.extend(points.iter().filter(|p| first.normal_residual(p) <= params.residual_threshold_m));
    if scratch.len() < params.min_inliers {
        return Err(PlaneRejection::TooFewInliers { inliers: scratch.len(), needed: params.min_inliers });
    }
    let plane = least_squares_plane(scratch.iter()).ok_or(PlaneRejection::Degenerate { points: scratch.len() })?;
    let mut residuals: Vec<f64> = scratch.iter().map(|p| plane.normal_residual(p)).collect();
    let (rmse_m, median_m) = check_acceptance(&mut residuals, params)?;
    Ok(PlaneFitStats { plane, inliers: scratch.len(), rmse_m, median_m })
}

/// Where the plane used for a frame came from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum PlaneSource {
    /// Fitted and accepted on this frame.
    Fitted(PlaneFitStats),
    /// This frame's fit was rejected; the last accepted plane, from frame `frame`, is reused.
    PreviousFrame {
        /// Frame index (0-based, in the labeller's count) of that plane.
        frame: usize,
        /// Why this frame's fit was rejected.
        rejection: PlaneRejection,
    },
    /// No plane was ever accepted: the constant fallback height.
    Constant {
        /// Why this frame's fit was rejected.
        rejection: PlaneRejection,
    },
}

/// The plane used for one frame and its provenance.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlaneEstimate {
    /// The plane.
    pub plane: GroundPlane,
    /// Which step of the fallback chain produced it.
    pub source: PlaneSource,
}

/// The fallback state across frames: the last accepted plane.
#[derive(Clone, Debug, Default)]
pub struct GroundPlaneTracker {
    last_accepted: Option<(GroundPlane, usize)>,
    scratch: Vec<[f32; 3]>,
}

impl GroundPlaneTracker {
    /// A tracker that has accepted nothing yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The last accepted plane and its frame.
    pub fn last_accepted(&self) -> Option<(GroundPlane, usize)> {
        self.last_accepted
    }

    /// Forget the accepted plane.
    pub fn reset(&mut self) {
        self.last_accepted = None;
    }

    /// Estimate the plane of frame `frame` from its radar-frame ground points.
    pub fn estimate(&mut self, points: &[[f32; 3]], frame: usize, params: &GroundPlaneParams) -> PlaneEstimate {
        match fit_ground_plane(points, params, &mut self.scratch) {
            Ok(stats) => {
                self.last_accepted = Some((stats.plane, frame));
                PlaneEstimate { plane: stats.plane, source: PlaneSource::Fitted(stats) }
            }
            Err(rejection) => match self.last_accepted {
                Some((plane, f)) => PlaneEstimate { plane, source: PlaneSource::PreviousFrame { frame: f, rejection } },
                None => PlaneEstimate {
                    plane: GroundPlane::constant(params.fallback_height_m),
                    source: PlaneSource::Constant { rejection },
                },
            },
        }
    }
}
