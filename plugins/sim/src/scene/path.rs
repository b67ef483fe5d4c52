//! Planar paths (road centrelines, lanes, actor routes) as arc-length-parametrised polylines.
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

use serde::{Deserialize, Serialize};

/// A piece of a route: a straight or a circular arc (positive angle = turn left).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Segment {
    /// Straight, length m.
    Straight(f64),
    /// Arc of radius m through a signed angle, radians (positive = left).
    Arc {
        /// Radius, m.
        radius: f64,
        /// Signed turn angle, rad.
        angle: f64,
    },
}

/// A sampled planar path with cumulative arc length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Path {
    points: Vec<[f64; 2]>,
    headings: Vec<f64>,
    curvatures: Vec<f64>,
    cum: Vec<f64>,
}

/// Position, heading (rad) and curvature (1/m, positive = left) at an arc length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPoint {
    /// Position, m.
    pub position: [f64; 2],
    /// Heading, rad.
    pub heading: f64,
    /// Curvature, 1/m.
    pub curvature: f64,
}

impl Path {
    /// Build from a start pose and segments, sampled every `step` metres.
    pub fn from_segments(start: [f64; 2], heading: f64, segments: &[Segment], step: f64) -> Path {
        let mut points = vec![start];
        let mut headings = vec![heading];
        let mut curvatures = vec![0.0];
        let (mut p, mut h) = (start, heading);
        for seg in segments {
            let (len, kappa) = match *seg {
                Segment::Straight(l) => (l, 0.0),
                Segment::Arc { radius, angle } => (radius * angle.abs(), angle.signum() / radius),
            };
            let n = (len / step).ceil().max(1.0) as usize;
            let ds = len / n as f64;
            for _ in 0..n {
                // Exact arc/straight step.
                if kappa == 0.0 {
                    p = [p[0] + ds * h.cos(), p[1] + ds * h.sin()];
                } else {
                    let h1 = h + kappa * ds;
                    p = [p[0] + (h1.sin() - h.sin()) / kappa, p[1] - (h1.cos() - h.cos()) / kappa];
                    h = h1;
                }
                points.push(p);
                headings.push(h);
                curvatures.push(kappa);
            }
        }
        Path::from_parts(points, headings, curvatures)
    }

    /// A straight path between two points.
    pub fn line(a: [f64; 2], b: [f64; 2]) -> Path {
        let h = (b[1] - a[1]).atan2(b[0] - a[0]);
        Path::from_parts(vec![a, b], vec![h, h], vec![0.0, 0.0])
    }

    fn from_parts(points: Vec<[f64; 2]>, headings: Vec<f64>, curvatures: Vec<f64>) -> Path {
        let mut cum = vec![0.0; points.len()];
        for i in 1..points.len() {
            let (a, b) = (points[i - 1], points[i]);
            cum[i] = cum[i - 1] + ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        }
        Path { points, headings, curvatures, cum }
    }

    /// Total length, m.
    pub fn length(&self) -> f64 {
        *self.cum.last().unwrap_or(&0.0)
    }

    /// The sample points, m.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// Point at arc length `s` (clamped to the path).
    pub fn at(&self, s: f64) -> PathPoint {
        let n = self.points.len();
        if n == 1 {
            return PathPoint { position: self.points[0], heading: self.headings[0], curvature: 0.0 };
        }
        let s = s.clamp(0.0, self.length());
        let i = self.cum.partition_point(|&c| c <= s).clamp(1, n - 1);
        let (s0, s1) = (self.cum[i - 1], self.cum[i]);
        let u = if s1 > s0 { (s - s0) / (s1 - s0) } else { 0.0 };
        let (a, b) = (self.points[i - 1], self.points[i]);
        let (h0, h1) = (self.headings[i - 1], self.headings[i]);
        PathPoint {
            position: [a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1])],
            heading: h0 + u * wrap_angle(h1 - h0),
            curvature: self.curvatures[i],
        }
    }

    /// Lateral offset copy (positive = left of the direction of travel).
    pub fn offset(&self, lateral: f64) -> Path {
        let points = self
            .points
            .iter()
            .zip(&self.headings)
            .map(|(p, h)| [p[0] - lateral * h.sin(), p[1] + lateral * h.cos()])
            .collect();
        let curv = self.curvatures.iter().map(|k| if *k == 0.0 { 0.0 } else { 1.0 / (1.0 / k - lateral) }).collect();
        Path::from_parts(points, self.headings.clone(), curv)
    }

    /// The same path driven the other way.
    pub fn reversed(&self) -> Path {
        let points = self.points.iter().rev().copied().collect();
        let headings = self.headings.iter().rev().map(|h| wrap_angle(h + std::f64::consts::PI)).collect();
        let curv = self.curvatures.iter().rev().map(|k| -k).collect();
        Path::from_parts(points, headings, curv)
    }

    /// Squared distance from a point to the nearest sample point (coarse, for placement).
    pub fn distance_to(&self, p: [f64; 2]) -> f64 {
        self.points.iter().map(|q| (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).fold(f64::INFINITY, f64::min).sqrt()
    }
}

/// Wrap an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut x = (a + std::f64::consts::PI) % two_pi;
    if x < 0.0 {
        x += two_pi;
    }
    x - std::f64::consts::PI
}
