//! A small synthetic static scene for the estimator tests (the real simulator is another
//! crate): walls of point scatterers in the world plane, an ego vehicle driving straight, cubes
//! with a separable point-spread function, Swerling-2 (per-frame exponential) target power and
//! exponential noise power, and the exact first return of every column from ray–segment
//! intersection.

use nalgebra::{Isometry3, Point3, Vector3};
use ndarray::Array3;
use radar_ogm::{CellState, FirstReturn, PolarGeometry, RdaCube, ThreeStateGrid};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp1};

/// A wall segment in the world plane, metres.
#[derive(Clone, Copy)]
pub struct Segment {
    pub a: [f64; 2],
    pub b: [f64; 2],
}

pub struct Scene {
    pub geometry: PolarGeometry,
    pub segments: Vec<Segment>,
    pub scatterers: Vec<[f64; 2]>,
    /// Mean target power per scatterer at the PSF peak, in units of the mean noise power.
    pub mean_power: f64,
}

pub struct Frame {
    pub cube: RdaCube,
    pub timestamp: f64,
    /// True radar pose, world ← radar.
    pub pose: Isometry3<f64>,
    pub truth: FirstReturn,
}

impl Scene {
    /// A corridor: side walls at y = ±12 m from x = 0 to 45 m and an end wall at x = 45 m,
    /// scatterers every 0.25 m.
    pub fn corridor(geometry: PolarGeometry, mean_power: f64) -> Self {
        let segments = vec![
            Segment { a: [45.0, -12.0], b: [45.0, 12.0] },
            Segment { a: [0.0, 12.0], b: [45.0, 12.0] },
            Segment { a: [0.0, -12.0], b: [45.0, -12.0] },
        ];
        let mut scatterers = Vec::new();
        for s in &segments {
            let len = ((s.b[0] - s.a[0]).powi(2) + (s.b[1] - s.a[1]).powi(2)).sqrt();
            let n = (len / 0.25).round() as usize;
            for i in 0..=n {
                let u = i as f64 / n as f64;
                scatterers.push([s.a[0] + u * (s.b[0] - s.a[0]), s.a[1] + u * (s.b[1] - s.a[1])]);
            }
        }
        Scene { geometry, segments, scatterers, mean_power }
    }

    /// Frames of an ego radar driving along +x at `speed` m/s, `count` frames at 10 Hz.
    pub fn drive(&self, count: usize, speed: f64, seed: u64) -> Vec<Frame> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..count)
            .map(|i| {
                let t = i as f64 * 0.1;
                let pose = Isometry3::translation(2.0 + speed * t, 0.0, 0.0);
                let cube = self.cube(&pose, speed, &mut rng);
                Frame { cube, timestamp: t, pose, truth: self.truth(&pose) }
            })
            .collect()
    }

    fn cube(&self, pose: &Isometry3<f64>, speed: f64, rng: &mut ChaCha8Rng) -> RdaCube {
        let g = &self.geometry;
        let (nr, nd, na) = g.cube_shape();
        let mut power = Array3::<f64>::zeros((nr, nd, na));
        for v in power.iter_mut() {
            *v = Exp1.sample(rng);
        }
        let inv = pose.inverse();
        for s in &self.scatterers {
            let p = inv * Point3::new(s[0], s[1], 0.0);
            if p.x <= 0.0 {
                continue;
            }
            let rho = (p.x * p.x + p.y * p.y).sqrt();
            let fr = g.fractional_range_bin(rho);
            let fa = g.fractional_azimuth_bin_of_sin(p.y / rho);
            if fr < -2.0 || fa < -2.0 || fr > nr as f64 + 1.0 || fa > na as f64 + 1.0 {
                continue;
            }
            // Static scatterer seen from a radar moving forward: radial velocity −v·cos θ.
            let radial = -speed * p.x / rho;
            let d0 = g.folded_doppler_bin(radial);
            let fluctuation: f64 = Exp1.sample(rng);
            let amplitude = self.mean_power * fluctuation;
            let (r0, a0) = (fr.round() as i64, fa.round() as i64);
            for r in (r0 - 2)..=(r0 + 2) {
                for a in (a0 - 2)..=(a0 + 2) {
                    if r < 0 || a < 0 || r >= nr as i64 || a >= na as i64 {
                        continue;
                    }
                    let w = (-((r as f64 - fr).powi(2) + (a as f64 - fa).powi(2)) / (2.0 * 0.5 * 0.5)).exp();
                    for (dd, wd) in [(-1i64, 0.2), (0, 1.0), (1, 0.2)] {
                        let d = (d0 as i64 + dd).rem_euclid(nd as i64) as usize;
                        power[[r as usize, d, a as usize]] += amplitude * w * wd;
                    }
                }
            }
        }
        let magnitude = power.mapv(|p| p.sqrt() as f32);
        RdaCube::from_array(magnitude, g).expect("synthetic cube is finite")
    }

    /// Exact first return per column: nearest intersection of the column's centre ray with a
    /// wall, as a range bin (R = none).
    pub fn truth(&self, pose: &Isometry3<f64>) -> FirstReturn {
        let g = &self.geometry;
        let (nr, _, na) = g.cube_shape();
        let origin = pose * Point3::origin();
        let bins = (0..na)
            .map(|k| {
                let th = g.azimuth_centres()[k];
                let dir = pose.rotation * Vector3::new(th.cos(), th.sin(), 0.0);
                let mut best = f64::INFINITY;
                for s in &self.segments {
                    let (ex, ey) = (s.b[0] - s.a[0], s.b[1] - s.a[1]);
                    let den = dir.x * (-ey) - dir.y * (-ex);
                    if den.abs() < 1e-12 {
                        continue;
                    }
                    let (qx, qy) = (s.a[0] - origin.x, s.a[1] - origin.y);
                    let t = (qx * (-ey) - qy * (-ex)) / den;
                    let u = (dir.x * qy - dir.y * qx) / den;
                    if t > 0.0 && (0.0..=1.0).contains(&u) {
                        best = best.min(t);
                    }
                }
                g.nearest_range_bin(best).unwrap_or(nr)
            })
            .collect();
        FirstReturn::new(bins, nr).expect("bins ≤ R")
    }
}

/// Hard render of a truth first return (free before, occupied at, unknown behind, no-hit all
/// free) — the label convention.
pub fn render_truth(fr: &FirstReturn) -> ThreeStateGrid {
    radar_ogm::render::render_hard(fr)
}

/// (correct cells, unknown cells) of a prediction over the geometry's valid columns.
pub fn score(pred: &ThreeStateGrid, truth: &ThreeStateGrid, geometry: &PolarGeometry) -> (usize, usize) {
    let (mut correct, mut unknown) = (0, 0);
    for ((r, a), &s) in pred.cells.indexed_iter() {
        if !geometry.column_is_valid(a) {
            continue;
        }
        correct += usize::from(s == truth.cells[[r, a]]);
        unknown += usize::from(s == CellState::Unknown);
    }
    (correct, unknown)
}

/// Mean absolute first-return error over valid columns, bins.
pub fn first_return_mae(pred: &FirstReturn, truth: &FirstReturn, geometry: &PolarGeometry) -> f64 {
    let cols: Vec<usize> = (0..geometry.azimuth_bins()).filter(|&a| geometry.column_is_valid(a)).collect();
    cols.iter().map(|&a| pred.bins()[a].abs_diff(truth.bins()[a]) as f64).sum::<f64>() / cols.len() as f64
}
