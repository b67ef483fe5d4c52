//! First return per azimuth column, and its probability distribution.
#![allow(
    clippy::indexing_slicing,
    reason = "columns and bins are bounded by the (A, R) the distribution or label was built with; `set` checks its arguments before writing"
)]

use ndarray::{Array2, ArrayView1, ArrayView2};

use crate::error::{Error, Result};

/// First return per azimuth column: a range bin 0..R−1, or **no-hit = R**.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FirstReturn {
    bins: Vec<usize>,
    range_bins: usize,
}

impl FirstReturn {
    /// Build from per-column indices (each in 0..=R, R = no-hit).
    pub fn new(bins: Vec<usize>, range_bins: usize) -> Result<Self> {
        if let Some((a, &b)) = bins.iter().enumerate().find(|(_, &b)| b > range_bins) {
            return Err(Error::InvalidValue {
                what: "first return".into(),
                location: format!("azimuth column {a}"),
                value: b as f64,
                requirement: format!("a range bin in 0..={range_bins}, {range_bins} = no-hit"),
            });
        }
        Ok(FirstReturn { bins, range_bins })
    }
    /// Every column no-hit.
    pub fn all_no_hit(azimuth_bins: usize, range_bins: usize) -> Self {
        FirstReturn { bins: vec![range_bins; azimuth_bins], range_bins }
    }
    /// Build from int16 values (DESIGN.md §4 `first_return.npy` rows).
    pub fn from_i16(values: &[i16], range_bins: usize) -> Result<Self> {
        let mut bins = Vec::with_capacity(values.len());
        for (a, &v) in values.iter().enumerate() {
            if v < 0 {
                return Err(Error::InvalidValue {
                    what: "first return".into(),
                    location: format!("azimuth column {a}"),
                    value: v as f64,
                    requirement: format!("a range bin in 0..={range_bins}, {range_bins} = no-hit"),
                });
            }
            bins.push(v as usize);
        }
        Self::new(bins, range_bins)
    }
    /// As int16 (for `first_return.npy`).
    pub fn to_i16(&self) -> Vec<i16> {
        self.bins.iter().map(|&b| b as i16).collect()
    }
    /// Number of range bins R (the no-hit index).
    pub fn range_bins(&self) -> usize {
        self.range_bins
    }
    /// Number of azimuth columns A.
    pub fn azimuth_bins(&self) -> usize {
        self.bins.len()
    }
    /// Raw indices (R = no-hit).
    pub fn bins(&self) -> &[usize] {
        &self.bins
    }
    /// The first-return range bin of a column, `None` for no-hit.
    pub fn get(&self, azimuth_bin: usize) -> Option<usize> {
        self.bins.get(azimuth_bin).copied().filter(|&b| b < self.range_bins)
    }
    /// Whether a column is no-hit.
    pub fn is_no_hit(&self, azimuth_bin: usize) -> bool {
        self.bins.get(azimuth_bin).is_some_and(|&b| b == self.range_bins)
    }
    /// Make this every column no-hit for A = `azimuth_bins`, R = `range_bins`, reusing the
    /// allocation (no allocation when A does not grow): the buffer form of
    /// [`all_no_hit`](Self::all_no_hit).
    pub fn reset_no_hit(&mut self, azimuth_bins: usize, range_bins: usize) {
        self.bins.clear();
        self.bins.resize(azimuth_bins, range_bins);
        self.range_bins = range_bins;
    }
    /// Set a column (R = no-hit).
    pub fn set(&mut self, azimuth_bin: usize, bin: usize) -> Result<()> {
        if bin > self.range_bins || azimuth_bin >= self.bins.len() {
            return Err(Error::shape(
                "FirstReturn::set",
                format!("column < {}, bin ≤ {}", self.bins.len(), self.range_bins),
                format!("column {azimuth_bin}, bin {bin}"),
            ));
        }
        self.bins[azimuth_bin] = bin;
        Ok(())
    }
}

/// Per-column distribution over the first return: A × (R+1) probabilities (last entry =
/// no-hit), each row summing to 1. Stored in f64 so cumulative sums over 500 bins stay exact
/// to well below 1e-6.
#[derive(Clone, Debug, PartialEq)]
pub struct FirstReturnDistribution {
    probs: Array2<f64>,
}

/// Default tolerance on row sums when a distribution is built from probabilities.
pub const ROW_SUM_TOLERANCE: f64 = 1e-4;

impl FirstReturnDistribution {
    /// Stable softmax of A × (R+1) logits (max subtracted per row). Rejects NaN/inf.
    pub fn from_logits(logits: ArrayView2<'_, f32>) -> Result<Self> {
        let (a, n) = logits.dim();
        if n < 2 {
            return Err(Error::shape("first-return logits", "A × (R+1) with R ≥ 1", format!("{a} × {n}")));
        }
        let mut probs = Array2::<f64>::zeros((a, n));
        for (col, (row, mut out)) in logits.outer_iter().zip(probs.outer_iter_mut()).enumerate() {
            let mut max = f64::NEG_INFINITY;
            for (k, &v) in row.iter().enumerate() {
                if !v.is_finite() {
                    return Err(Error::NonFinite {
                        what: "first-return logits".into(),
                        location: format!("azimuth {col}, bin {k}"),
                        value: v as f64,
                    });
                }
                max = max.max(v as f64);
            }
            let mut sum = 0.0;
            for (o, &v) in out.iter_mut().zip(row.iter()) {
                *o = (v as f64 - max).exp();
                sum += *o;
            }
            out.mapv_inplace(|p| p / sum);
        }
        Ok(FirstReturnDistribution { probs })
    }

    /// Wrap A × (R+1) probabilities: each must be finite and in [0, 1], each row must sum to 1
    /// within `tolerance`; rows are then renormalised exactly.
    pub fn from_probabilities(mut probs: Array2<f64>, tolerance: f64) -> Result<Self> {
        let (_, n) = probs.dim();
        if n < 2 {
            return Err(Error::shape(
                "first-return distribution",
                "A × (R+1) with R ≥ 1",
                format!("{:?}", probs.dim()),
            ));
        }
        for (col, mut row) in probs.outer_iter_mut().enumerate() {
            let mut sum = 0.0;
            for (k, &p) in row.iter().enumerate() {
                if !p.is_finite() {
                    return Err(Error::NonFinite {
                        what: "first-return distribution".into(),
                        location: format!("azimuth {col}, bin {k}"),
                        value: p,
                    });
                }
                if !(0.0..=1.0 + tolerance).contains(&p) {
                    return Err(Error::ProbabilityOutOfRange {
                        what: "first-return distribution".into(),
                        location: format!("azimuth {col}, bin {k}"),
                        value: p,
                    });
                }
                sum += p;
            }
            if (sum - 1.0).abs() > tolerance {
                return Err(Error::NotNormalised {
                    what: "first-return distribution".into(),
                    row: col,
                    sum,
                    tolerance,
                });
            }
            row.mapv_inplace(|p| p.min(1.0) / sum);
        }
        Ok(FirstReturnDistribution { probs })
    }

    /// The one-hot distribution of a first return.
    pub fn one_hot(first_return: &FirstReturn) -> Self {
        let n = first_return.range_bins() + 1;
        let mut probs = Array2::zeros((first_return.azimuth_bins(), n));
        for (a, &b) in first_return.bins().iter().enumerate() {
            probs[[a, b]] = 1.0;
        }
        FirstReturnDistribution { probs }
    }

    /// Number of azimuth columns A.
    pub fn azimuth_bins(&self) -> usize {
        self.probs.dim().0
    }
    /// Number of range bins R (the no-hit index).
    pub fn range_bins(&self) -> usize {
        self.probs.dim().1 - 1
    }
    /// The A × (R+1) probabilities.
    pub fn probabilities(&self) -> ArrayView2<'_, f64> {
        self.probs.view()
    }
    /// One column's R+1 probabilities.
    pub fn column(&self, azimuth_bin: usize) -> ArrayView1<'_, f64> {
        self.probs.row(azimuth_bin)
    }
    /// Argmax per column (ties → lowest index): the hard first return.
    pub fn argmax(&self) -> FirstReturn {
        let bins = self
            .probs
            .outer_iter()
            .map(|row| {
                let mut best = 0;
                for (k, &p) in row.iter().enumerate() {
                    if p > row[best] {
                        best = k;
                    }
                }
                best
            })
            .collect();
        FirstReturn { bins, range_bins: self.range_bins() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn softmax_is_stable_and_normalised() {
        let logits = array![[1000.0f32, 1000.0, -1000.0], [0.0, 1.0, 2.0]];
        let d = FirstReturnDistribution::from_logits(logits.view()).unwrap();
        assert!((d.probabilities()[[0, 0]] - 0.5).abs() < 1e-12);
        for row in d.probabilities().outer_iter() {
            assert!((row.sum() - 1.0).abs() < 1e-12);
        }
        assert_eq!(d.argmax().bins(), &[0, 2]);
        assert!(d.argmax().is_no_hit(1));
    }

    #[test]
    fn rejects_unnormalised_rows_saying_by_how_much() {
        let p = array![[0.5, 0.4, 0.0]];
        let e = FirstReturnDistribution::from_probabilities(p, 1e-4).unwrap_err();
        assert!(matches!(e, Error::NotNormalised { row: 0, .. }));
        assert!(e.to_string().contains("off by 1.000e-1"), "{e}");
        assert!(FirstReturnDistribution::from_logits(array![[f32::NAN, 0.0]].view()).is_err());
        assert!(FirstReturn::new(vec![0, 5], 4).is_err());
    }
}
