//! Adaptive ground likelihood estimation (A-GLE) state and the temporal-ground-revert (TGR)
//! statistics.
//!
//! A-GLE keeps, per ring of interest, a history of the elevation (m) and flatness (m²) of the
//! patches it judged ground-like, and after every sweep sets the per-ring thresholds from it:
//! elevation m + 3σ (ring 0, which also re-estimates the sensor height as −m) or m + 2σ, and
//! flatness m + σ. These carry over from sweep to sweep — the only state Patchwork++ keeps.
#![allow(clippy::indexing_slicing, reason = "per-zone tables are sized by the validated zone layout (4 zones)")]

use super::params::PatchworkParams;

/// Mean and sample standard deviation (divisor n − 1); (0, 0) for ≤ 1 values.
pub fn mean_stdev(values: &[f64]) -> (f64, f64) {
    if values.len() <= 1 {
        return (0.0, 0.0);
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// The adaptive state that persists across sweeps.
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptiveState {
    /// Current sensor-height estimate, m.
    pub sensor_height: f64,
    /// Per-ring elevation thresholds, m (sensor frame).
    pub elevation_thr: Vec<f64>,
    /// Per-ring flatness thresholds, m².
    pub flatness_thr: Vec<f64>,
    /// Per-ring elevation histories, oldest first.
    pub elevation_history: Vec<Vec<f64>>,
    /// Per-ring flatness histories, oldest first.
    pub flatness_history: Vec<Vec<f64>>,
}

impl AdaptiveState {
    /// The initial state of the parameters.
    pub fn new(params: &PatchworkParams) -> Self {
        let k = params.num_rings_of_interest;
        AdaptiveState {
            sensor_height: params.sensor_height,
            elevation_thr: params.elevation_thr.clone(),
            flatness_thr: params.flatness_thr.clone(),
            elevation_history: vec![Vec::new(); k],
            flatness_history: vec![Vec::new(); k],
        }
    }

    /// Update the thresholds at the end of a sweep (A-GLE).
    pub fn update(&mut self, params: &PatchworkParams) {
        for ring in 0..params.num_rings_of_interest {
            let hist = &mut self.elevation_history[ring];
            if hist.is_empty() {
                continue;
            }
            let (m, s) = mean_stdev(hist);
            if ring == 0 {
                self.elevation_thr[ring] = m + 3.0 * s;
                self.sensor_height = -m;
            } else {
                self.elevation_thr[ring] = m + 2.0 * s;
            }
            trim_oldest(hist, params.max_elevation_storage);
        }
        for ring in 0..params.num_rings_of_interest {
            let hist = &mut self.flatness_history[ring];
            // Upstream stops at the first ring without at least two samples.
            if hist.len() <= 1 {
                break;
            }
            let (m, s) = mean_stdev(hist);
            self.flatness_thr[ring] = m + s;
            trim_oldest(hist, params.max_flatness_storage);
        }
    }
}

fn trim_oldest(hist: &mut Vec<f64>, cap: usize) {
    if hist.len() > cap {
        let excess = hist.len() - cap;
        hist.drain(..excess);
    }
}

/// A TGR candidate: an upright, heading-outside near patch that failed the elevation and
/// flatness tests.
#[derive(Clone, Copy, Debug)]
pub struct RevertCandidate {
    /// Flatness (smallest covariance eigenvalue), m².
    pub flatness: f64,
    /// Line variable s₀/s₁.
    pub line_variable: f64,
    /// Range of its ground points in the candidate point buffer.
    pub start: usize,
    /// End of that range.
    pub end: usize,
}

/// Points above which a very flat candidate is reverted regardless of the ring statistics.
pub const TGR_MIN_POINTS_OVERRIDE: usize = 1500;
/// Line-variable limit: candidates more elongated than this are not reverted.
pub const TGR_LINE_RATIO: f64 = 8.0;

/// TGR decision for one candidate given the ring's flatness statistics (m, σ).
pub fn revert(candidate: &RevertCandidate, ring_mean: f64, ring_stdev: f64, th_dist: f64) -> bool {
    let mu = ring_mean + 1.5 * ring_stdev;
    let mut p_flat = 1.0 / (1.0 + ((candidate.flatness - mu) / (mu / 10.0)).exp());
    if candidate.end - candidate.start > TGR_MIN_POINTS_OVERRIDE && candidate.flatness < th_dist * th_dist {
        p_flat = 1.0;
    }
    let p_line = if candidate.line_variable > TGR_LINE_RATIO { 0.0 } else { 1.0 };
    p_line * p_flat > 0.5
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_stdev_small_cases() {
        assert_eq!(mean_stdev(&[]), (0.0, 0.0));
        assert_eq!(mean_stdev(&[3.0]), (0.0, 0.0));
        let (m, s) = mean_stdev(&[1.0, 3.0]);
        assert_eq!(m, 2.0);
        assert!((s - 2f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn agle_sets_thresholds_and_height() {
        let p = PatchworkParams::default();
        let mut st = AdaptiveState::new(&p);
        st.elevation_history[0] = vec![-1.7, -1.8];
        st.flatness_history[0] = vec![0.001, 0.003];
        st.flatness_history[2] = vec![0.01, 0.02]; // unreachable: ring 1 has < 2 samples
        st.update(&p);
        let (m, s) = mean_stdev(&[-1.7, -1.8]);
        assert!((st.elevation_thr[0] - (m + 3.0 * s)).abs() < 1e-15);
        assert!((st.sensor_height + m).abs() < 1e-15);
        assert!((st.flatness_thr[0] - 0.002 - mean_stdev(&[0.001, 0.003]).1).abs() < 1e-15);
        assert_eq!(st.flatness_thr[2], 0.0);
    }

    #[test]
    fn histories_are_capped_oldest_first() {
        let p = PatchworkParams { max_elevation_storage: 3, ..Default::default() };
        let mut st = AdaptiveState::new(&p);
        st.elevation_history[1] = vec![1.0, 2.0, 3.0, 4.0, 5.0];
        st.update(&p);
        assert_eq!(st.elevation_history[1], vec![3.0, 4.0, 5.0]);
    }

    #[test]
    fn revert_rules() {
        let c = |f: f64, l: f64, n: usize| RevertCandidate { flatness: f, line_variable: l, start: 0, end: n };
        assert!(revert(&c(0.001, 2.0, 50), 0.002, 0.0, 0.125));
        assert!(!revert(&c(0.003, 2.0, 50), 0.002, 0.0, 0.125));
        assert!(!revert(&c(0.001, 9.0, 50), 0.002, 0.0, 0.125), "line-like");
        assert!(revert(&c(0.01, 2.0, 1501), 0.002, 0.0, 0.125), "override");
        // Degenerate statistics: μ_f = 0.
        assert!(!revert(&c(0.001, 2.0, 50), 0.0, 0.0, 0.125));
        assert!(!revert(&c(0.0, 2.0, 50), 0.0, 0.0, 0.125), "NaN is not reverted");
    }
}
