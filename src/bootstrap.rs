//! Confidence intervals for sequence metrics: the circular block bootstrap.
//!
//! A sequence metric (eq. 3.72) is a mean over the frames of one or a few drives. Neighbouring
//! frames of a drive see nearly the same scene, so their per-frame metrics are strongly
//! correlated, and the i.i.d. bootstrap (or σ/√N) understates how much the mean would move on
//! another stretch of the same kind of driving. The **circular block bootstrap** (Politis &
//! Romano 1992) resamples whole blocks of `block` consecutive frames instead: each resample of a
//! sequence of n frames concatenates ⌈n / block⌉ blocks that start at uniformly drawn frames and
//! wrap around the end, truncated to n frames. Dependence shorter than a block is kept; with
//! `block = 1` it is the ordinary bootstrap.
//!
//! Sequences made of several scenes are resampled **per scene** (`groups`: the scenes' frame
//! counts, in order), so no block spans two drives and every resample keeps each scene's weight.
//!
//! Intervals are percentile intervals at `level` (e.g. 0.95): the (1 − level)/2 and
//! (1 + level)/2 quantiles (linear interpolation between order statistics) of the statistic
//! over `resamples` resamples; [`Interval::estimate`] is the statistic on the original frames.
//! The draws come from ChaCha8 seeded with `seed`, so an interval is reproducible bit for bit.
//!
//! **Paired** statistics ([`BlockBootstrap::ratio_of_means`],
//! [`BlockBootstrap::difference_of_means`]) apply the *same* resampled frames to both methods,
//! so what two methods share (a hard stretch of the drive) cancels: this is the interval to quote
//! for a margin such as "MAE ≤ 0.38 × the classical estimator's".
//!
//! What the interval covers: how much the figure depends on *which frames* of this kind of drive
//! were scored. It does not cover another training seed or another layout of the world; for
//! those, train or simulate again.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{check_finite_f64, Error, Result};

/// A statistic with its bootstrap percentile interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// The statistic on the original frames.
    pub estimate: f64,
    /// Lower end of the interval.
    pub lo: f64,
    /// Upper end of the interval.
    pub hi: f64,
}

impl Interval {
    /// True if `x` lies in [lo, hi].
    pub fn contains(&self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }
}

/// Circular block bootstrap settings (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BlockBootstrap {
    /// Frames per block (clamped to a scene's length).
    pub block: usize,
    /// Number of resamples.
    pub resamples: usize,
    /// Coverage of the interval, in (0, 1).
    pub level: f64,
    /// Seed of the draws.
    pub seed: u64,
}

impl Default for BlockBootstrap {
    /// 20-frame blocks (2 s at 10 Hz, the length of a stop at a junction in the simulated
    /// drives), 2000 resamples, 95 %, seed 0.
    fn default() -> Self {
        BlockBootstrap { block: 20, resamples: 2000, level: 0.95, seed: 0 }
    }
}

impl BlockBootstrap {
    /// Checked settings: `block` ≥ 1, `resamples` ≥ 100 (fewer leave the 2.5 % tail to a
    /// couple of draws), `level` in (0, 1).
    pub fn new(block: usize, resamples: usize, level: f64, seed: u64) -> Result<Self> {
        let b = BlockBootstrap { block, resamples, level, seed };
        b.validate()?;
        Ok(b)
    }

    /// Check the settings (as [`BlockBootstrap::new`]).
    pub fn validate(&self) -> Result<()> {
        if self.block == 0 {
            return Err(Error::params("bootstrap.block", "must be at least 1 frame"));
        }
        if self.resamples < 100 {
            return Err(Error::params(
                "bootstrap.resamples",
                format!("{} resamples are too few for a percentile interval; use at least 100", self.resamples),
            ));
        }
        if !(self.level > 0.0 && self.level < 1.0) {
            return Err(Error::params("bootstrap.level", format!("{} is not in (0, 1)", self.level)));
        }
        Ok(())
    }

    /// One resample: frame indices into the concatenated `groups` (scene lengths), each scene
    /// resampled with circular blocks of its own frames (module docs). Same length as the input.
    pub fn resample_indices(&self, groups: &[usize], rng: &mut impl Rng) -> Vec<usize> {
        let total: usize = groups.iter().sum();
        let mut out = Vec::with_capacity(total);
        let mut offset = 0;
        for &n in groups {
            if n > 0 {
                let b = self.block.min(n);
                let mut taken = 0;
                while taken < n {
                    let start = rng.gen_range(0..n);
                    for j in 0..b.min(n - taken) {
                        out.push(offset + (start + j) % n);
                    }
                    taken += b;
                }
            }
            offset += n;
        }
        out
    }

    /// The interval of any statistic of the frames: `stat` gets the frame indices of the
    /// original sequence (0..n) and of each resample, and returns `None` where it is undefined.
    /// Errors if it is undefined on the original frames or on any resample.
    pub fn interval<F>(&self, what: &str, groups: &[usize], mut stat: F) -> Result<Interval>
    where
        F: FnMut(&[usize]) -> Option<f64>,
    {
        self.validate()?;
        let total: usize = groups.iter().sum();
        if total == 0 {
            return Err(Error::params(what, "no frames to resample"));
        }
        let all: Vec<usize> = (0..total).collect();
        let estimate = stat(&all)
            .filter(|v| v.is_finite())
            .ok_or_else(|| Error::params(what, "the statistic is undefined on the original frames"))?;
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut values = Vec::with_capacity(self.resamples);
        let mut undefined = 0usize;
        for _ in 0..self.resamples {
            let idx = self.resample_indices(groups, &mut rng);
            match stat(&idx).filter(|v| v.is_finite()) {
                Some(v) => values.push(v),
                None => undefined += 1,
            }
        }
        if undefined > 0 {
            return Err(Error::params(
                what,
                format!("the statistic is undefined on {undefined} of {} resamples", self.resamples),
            ));
        }
        values.sort_by(f64::total_cmp);
        let tail = 0.5 * (1.0 - self.level);
        Ok(Interval { estimate, lo: quantile(&values, tail), hi: quantile(&values, 1.0 - tail) })
    }

    /// Interval of the mean of `x` (one value per frame, scenes in the order of `groups`).
    pub fn mean(&self, what: &str, groups: &[usize], x: &[f64]) -> Result<Interval> {
        check_inputs(what, groups, &[x])?;
        self.interval(what, groups, |idx| Some(mean_at(x, idx)))
    }

    /// Interval of mean(a) / mean(b) over the same resampled frames (paired). `a`, `b`: one
    /// value per frame of two methods on the same frames. Errors where a mean of `b` is 0.
    pub fn ratio_of_means(&self, what: &str, groups: &[usize], a: &[f64], b: &[f64]) -> Result<Interval> {
        check_inputs(what, groups, &[a, b])?;
        self.interval(what, groups, |idx| {
            let den = mean_at(b, idx);
            (den != 0.0).then(|| mean_at(a, idx) / den)
        })
    }

    /// Interval of mean(a) − mean(b) over the same resampled frames (paired).
    pub fn difference_of_means(&self, what: &str, groups: &[usize], a: &[f64], b: &[f64]) -> Result<Interval> {
        check_inputs(what, groups, &[a, b])?;
        self.interval(what, groups, |idx| Some(mean_at(a, idx) - mean_at(b, idx)))
    }
}

fn check_inputs(what: &str, groups: &[usize], series: &[&[f64]]) -> Result<()> {
    let total: usize = groups.iter().sum();
    for (i, s) in series.iter().enumerate() {
        if s.len() != total {
            return Err(Error::shape(
                format!("{what}: series {i}"),
                format!("{total} frames (the scenes' {groups:?})"),
                format!("{} values", s.len()),
            ));
        }
        check_finite_f64(&format!("{what}: series {i}"), s)?;
    }
    Ok(())
}

#[allow(clippy::indexing_slicing, reason = "indices come from resample_indices over the checked series length")]
fn mean_at(x: &[f64], idx: &[usize]) -> f64 {
    idx.iter().map(|&i| x[i]).sum::<f64>() / idx.len() as f64
}

/// Quantile q of sorted values, linear interpolation between order statistics (Hyndman & Fan
/// type 7). `sorted` is non-empty.
#[allow(clippy::indexing_slicing, reason = "h is clamped to [0, n − 1] and sorted is non-empty")]
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let n = sorted.len();
    let h = (q * (n - 1) as f64).clamp(0.0, (n - 1) as f64);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn quantile_interpolates_order_statistics() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), 5.0);
        assert_eq!(quantile(&v, 0.5), 3.0);
        assert!((quantile(&v, 0.1) - 1.4).abs() < 1e-12);
        assert_eq!(quantile(&[7.0], 0.3), 7.0);
    }

    #[test]
    fn resample_keeps_blocks_inside_their_scene_and_wraps() {
        let bs = BlockBootstrap::new(4, 100, 0.95, 1).unwrap();
        let groups = [10, 3, 0, 7];
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..200 {
            let idx = bs.resample_indices(&groups, &mut rng);
            assert_eq!(idx.len(), 20);
            // Scene k's slots hold only scene k's frames.
            assert!(idx[..10].iter().all(|&i| i < 10));
            assert!(idx[10..13].iter().all(|&i| (10..13).contains(&i)));
            assert!(idx[13..].iter().all(|&i| (13..20).contains(&i)));
            // Inside a block, frames are consecutive modulo the scene length.
            for (start, n, b) in [(0usize, 10usize, 4usize), (13, 7, 4)] {
                for blk in (0..n).step_by(b) {
                    for j in 1..b.min(n - blk) {
                        let (p, q) = (idx[start + blk + j - 1] - start, idx[start + blk + j] - start);
                        assert_eq!(q, (p + 1) % n, "block at {blk} of the scene at {start}: {idx:?}");
                    }
                }
            }
        }
    }

    /// Gaussian draws from a seeded generator (Box–Muller), for the coverage checks below.
    fn normals(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let (u, v): (f64, f64) = (rng.gen_range(f64::EPSILON..1.0), rng.gen());
                (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
            })
            .collect()
    }

    #[test]
    fn iid_interval_matches_the_normal_theory_width() {
        // σ = 1, n = 400: the 95 % interval of the mean is ±1.96/√400 = ±0.098.
        let x: Vec<f64> = normals(400, 3).iter().map(|v| 5.0 + v).collect();
        let iv = BlockBootstrap::new(1, 4000, 0.95, 0).unwrap().mean("x", &[400], &x).unwrap();
        let sd = (x.iter().map(|v| (v - iv.estimate).powi(2)).sum::<f64>() / 400.0).sqrt();
        let half = 0.5 * (iv.hi - iv.lo);
        let theory = 1.96 * sd / 20.0;
        assert!((half / theory - 1.0).abs() < 0.1, "half width {half} against {theory}");
        assert!(iv.contains(iv.estimate));
    }

    #[test]
    fn blocks_recover_the_long_run_variance_of_correlated_frames() {
        // AR(1) with ρ = 0.9: the variance of the mean is σ²(1 + ρ)/(1 − ρ)/n, √19 ≈ 4.36 times
        // the i.i.d. width. One-frame blocks miss it; 100-frame blocks find it.
        let (n, rho) = (20_000usize, 0.9f64);
        let e = normals(n, 11);
        let mut x = Vec::with_capacity(n);
        let mut prev = 0.0;
        for v in &e {
            prev = rho * prev + v * (1.0 - rho * rho).sqrt();
            x.push(prev);
        }
        let half = |block| {
            let iv = BlockBootstrap::new(block, 1000, 0.95, 2).unwrap().mean("ar1", &[n], &x).unwrap();
            0.5 * (iv.hi - iv.lo)
        };
        let theory_iid = 1.96 / (n as f64).sqrt();
        let theory = theory_iid * ((1.0 + rho) / (1.0 - rho)).sqrt();
        let (h1, h100) = (half(1), half(100));
        assert!((h1 / theory_iid - 1.0).abs() < 0.15, "block 1: {h1} against the i.i.d. {theory_iid}");
        assert!((h100 / theory - 1.0).abs() < 0.2, "block 100: {h100} against {theory}");
    }

    #[test]
    fn paired_statistics_cancel_what_methods_share() {
        // b: a hard and an easy stretch; a = 0.4 b + small noise. The ratio is ≈ 0.4 with a tight
        // interval although each mean alone moves a lot with the stretch drawn.
        let noise = normals(300, 7);
        let b: Vec<f64> = (0..300).map(|i| if (i / 50) % 2 == 0 { 20.0 } else { 5.0 }).collect();
        let a: Vec<f64> = b.iter().zip(&noise).map(|(v, e)| 0.4 * v + 0.05 * e).collect();
        let bs = BlockBootstrap::new(25, 2000, 0.95, 0).unwrap();
        let ratio = bs.ratio_of_means("a/b", &[300], &a, &b).unwrap();
        let alone = bs.mean("a", &[300], &a).unwrap();
        assert!(ratio.contains(0.4) && ratio.hi - ratio.lo < 0.01, "{ratio:?}");
        assert!(alone.hi - alone.lo > 0.5, "{alone:?}");
        let same = bs.difference_of_means("a−a", &[300], &a, &a).unwrap();
        assert_eq!((same.estimate, same.lo, same.hi), (0.0, 0.0, 0.0));
        let one = bs.ratio_of_means("a/a", &[300], &a, &a).unwrap();
        assert!((one.lo - 1.0).abs() < 1e-12 && (one.hi - 1.0).abs() < 1e-12);
    }

    #[test]
    fn same_seed_same_interval_and_scenes_keep_their_weight() {
        let x: Vec<f64> = normals(120, 1);
        let bs = BlockBootstrap::default();
        assert_eq!(bs.mean("x", &[60, 60], &x).unwrap(), bs.mean("x", &[60, 60], &x).unwrap());
        let other = BlockBootstrap { seed: 1, ..bs };
        assert_ne!(bs.mean("x", &[60, 60], &x).unwrap(), other.mean("x", &[60, 60], &x).unwrap());
        // Two scenes with constant values 0 and 1: per-scene resampling keeps each scene's 60
        // frames, so every resample's mean is exactly 0.5; pooled resampling would not.
        let step: Vec<f64> = (0..120).map(|i| if i < 60 { 0.0 } else { 1.0 }).collect();
        let iv = bs.mean("step", &[60, 60], &step).unwrap();
        assert_eq!((iv.lo, iv.hi), (0.5, 0.5));
        let pooled = bs.mean("step", &[120], &step).unwrap();
        assert!(pooled.hi - pooled.lo > 0.1, "{pooled:?}");
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        assert!(matches!(BlockBootstrap::new(0, 1000, 0.95, 0), Err(Error::InvalidParams { .. })));
        assert!(matches!(BlockBootstrap::new(5, 10, 0.95, 0), Err(Error::InvalidParams { .. })));
        assert!(matches!(BlockBootstrap::new(5, 1000, 1.0, 0), Err(Error::InvalidParams { .. })));
        assert!(matches!(BlockBootstrap::new(5, 1000, f64::NAN, 0), Err(Error::InvalidParams { .. })));
        let bs = BlockBootstrap::default();
        assert!(matches!(bs.mean("x", &[3], &[1.0, 2.0]), Err(Error::Shape { .. })));
        let e = bs.mean("x", &[2], &[1.0, f64::NAN]).unwrap_err().to_string();
        assert!(e.contains("x: series 0") && e.contains("NaN"), "{e}");
        assert!(bs.mean("x", &[0], &[]).is_err());
        // A zero denominator on the original frames, and on some resamples only.
        let e = bs.ratio_of_means("r", &[3], &[1.0, 1.0, 1.0], &[0.0, 0.0, 0.0]).unwrap_err().to_string();
        assert!(e.contains("original frames"), "{e}");
        let mut b = vec![0.0; 40];
        b[0] = 1.0;
        let e = BlockBootstrap { block: 1, ..bs }.ratio_of_means("r", &[40], &[1.0; 40], &b).unwrap_err().to_string();
        assert!(e.contains("resamples"), "{e}");
    }
}
