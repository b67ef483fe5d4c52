//! The TDMA motion-induced phase correction of the cascade chain: [`TdmaPlan`] holds, per
//! shifted Doppler bin, the N_tx candidate Doppler folds with their per-slot phase steps and
//! devkit `dopplerFold` indices. The chain's second stage (see [`crate::CascadeFrontend`])
//! tests the hypotheses per range–Doppler cell with the plan's majority vote over the
//! cumulative overlap-pair sums, then applies the winner's row of the plan's correction table
//! (e^{−j·slot·Δφ}) to the ULA channels.
#![allow(
    clippy::indexing_slicing,
    reason = "the hypothesis tables are built for the validated sensor's TX slots and Doppler size; indices are reduced modulo those sizes"
)]

use std::f64::consts::PI;

use num_complex::Complex32;

use crate::simd::fast_atan2;

/// Ceiling of a / b for b > 0.
fn ceil_div(a: i64, b: i64) -> i64 {
    a.div_euclid(b) + i64::from(a.rem_euclid(b) != 0)
}

/// The TDMA Doppler-hypothesis plan for one sensor.
///
/// Per (fftshifted, 0-based) Doppler bin b0 with x = b0 − ⌊D/2⌋, the hypotheses are the N_tx
/// consecutive folds m = m_min(b0) + h, h = 0..N_tx−1, with m_min the smallest m for which
/// x + D·m ≥ −N_tx·D/2: the unfolded index then spans [−N_tx·D/2, N_tx·D/2) bins around zero
/// Doppler. For N_tx = 12, D = 128 this is exactly the devkit's m = h − 7 (b > 64) and
/// m = h − 6 (b ≤ 64) with its 1-based h; for even N_tx in general m = h − (N_tx/2 + 1) /
/// h − N_tx/2; for odd N_tx, m = h − (N_tx + 1)/2 in both halves (symmetric ±(N_tx·D)/2).
/// The per-slot phase step of hypothesis h is Δφ = 2π·(x + q + D·m)/(N_tx·D), where q = 1
/// reproduces the devkit's 1-based b (its `(u − 64)` with u = b + 128·m) and q = 0 is exact.
#[derive(Clone, Debug)]
pub struct TdmaPlan {
    tx_slots: usize,
    doppler_bins: usize,
    /// m_min per shifted Doppler bin.
    fold_min: Vec<i64>,
    /// Δφ of hypothesis 0 per shifted Doppler bin, radians.
    base_phase: Vec<f64>,
    /// x + q per shifted Doppler bin (the numerator offset of Δφ).
    offset: Vec<f64>,
    /// base_phase·(−T/2π) + T + 2.5 per bin, f32: the rounding argument's constant part,
    /// offset so that it is positive and a truncating cast is a floor.
    vote_base: Vec<f32>,
    /// (k − T − 2) mod T for k = 0..3T+6.
    residue: Vec<usize>,
}

impl TdmaPlan {
    /// Build the plan for `tx_slots` TX slots and a `doppler_bins`-point Doppler FFT.
    pub fn new(tx_slots: usize, doppler_bins: usize, devkit_index_offset: bool) -> Self {
        let (t, d) = (tx_slots as i64, doppler_bins as i64);
        let q = if devkit_index_offset { 1.0 } else { 0.0 };
        let mut fold_min = Vec::with_capacity(doppler_bins);
        let mut base_phase = Vec::with_capacity(doppler_bins);
        let mut offset = Vec::with_capacity(doppler_bins);
        for b0 in 0..d {
            let x = b0 - d / 2;
            // smallest m with x + D·m ≥ −T·D/2  ⇔  m ≥ (−T·D − 2x) / (2D)
            let m_min = ceil_div(-t * d - 2 * x, 2 * d);
            fold_min.push(m_min);
            offset.push(x as f64 + q);
            base_phase.push(2.0 * PI * (x as f64 + q + (d * m_min) as f64) / (t * d) as f64);
        }
        let scale = -(tx_slots as f64) / (2.0 * PI);
        let vote_base = base_phase.iter().map(|b| (b * scale + t as f64 + 2.5) as f32).collect();
        let residue = (0..3 * t + 6).map(|k| (k - t - 2).rem_euclid(t) as usize).collect();
        TdmaPlan { tx_slots, doppler_bins, fold_min, base_phase, offset, vote_base, residue }
    }

    /// Number of hypotheses (= TX slots).
    pub fn hypotheses(&self) -> usize {
        self.tx_slots
    }

    /// Fold m of hypothesis `h` (0-based) at shifted Doppler bin `b0`.
    pub fn fold(&self, b0: usize, h: usize) -> i64 {
        self.fold_min[b0] + h as i64
    }

    /// Per-slot phase step Δφ of hypothesis `h` at shifted Doppler bin `b0`, radians.
    pub fn phase_step(&self, b0: usize, h: usize) -> f64 {
        let (t, d) = (self.tx_slots as f64, self.doppler_bins as f64);
        2.0 * PI * (self.offset[b0] + d * self.fold(b0, h) as f64) / (t * d)
    }

    /// The devkit's `dopplerFold` value: the 1-based unfolded Doppler index u = b0 + 1 + D·m.
    /// Its velocity is (u − 1 − ⌊D/2⌋)·Δv.
    pub fn unfolded_index(&self, b0: usize, h: usize) -> i64 {
        b0 as i64 + 1 + self.doppler_bins as i64 * self.fold(b0, h)
    }

    /// The hypothesis (0-based) whose corrected overlap phase arg(C·e^{jΔφ_h}) is closest to 0,
    /// for a cumulative overlap sum C = Σ x_A·conj(x_B) at shifted bin `b0`.
    ///
    /// The Δφ_h are equally spaced by 2π/N_tx, so the minimiser is a rounding of the angle
    /// (one atan2 instead of N_tx of them); exact ties, a measure-zero event, may resolve
    /// differently from the devkit's "first minimum".
    #[inline]
    pub fn nearest_hypothesis(&self, sum: Complex32, b0: usize) -> usize {
        let t = self.tx_slots as i64;
        let scale = -(self.tx_slots as f64) / (2.0 * PI);
        // Fast path: a polynomial atan2 (|error| < 2e-5 rad); if the rounding is within a
        // safe margin of a half-integer, redo it with the exact atan2 so the choice is the
        // exact one. f lies in about [−T − 1, T + 1], so the offset makes the truncating cast
        // a floor (no libm round/floor calls).
        const OFFSET: f64 = 1024.0;
        let f = (fast_atan2(sum.im, sum.re) as f64 + self.base_phase[b0]) * scale;
        let shifted = f + OFFSET + 0.5;
        let mut k = shifted as i64;
        let frac = shifted - k as f64; // 0 or 1 ↔ f exactly halfway between two hypotheses
        if !(1e-3..=1.0 - 1e-3).contains(&frac) {
            let exact = (((sum.im as f64).atan2(sum.re as f64) + self.base_phase[b0]) * scale) + OFFSET + 0.5;
            k = exact.floor() as i64;
        }
        let mut h = k - OFFSET as i64;
        while h < 0 {
            h += t;
        }
        while h >= t {
            h -= t;
        }
        h as usize
    }
}

// The hot-path half, for the chain only (crate-private).
impl TdmaPlan {
    /// One step of the majority vote for many cells of one shifted Doppler bin `b0`: `sums[i]`
    /// is the cumulative overlap sum Σ_{p≤n} x_A·conj(x_B) of cell i; adds one vote to its
    /// nearest hypothesis (as [`nearest_hypothesis`](Self::nearest_hypothesis)) in
    /// `votes[i·T + h]`. `arg` is scratch of at least `sums.len()`. The first loop is
    /// branch-free and vectorises; the exact atan2 runs only within 1e-3 of a half-way point.
    #[inline(always)]
    pub(crate) fn vote(&self, b0: usize, sums: &[Complex32], votes: &mut [u16], arg: &mut [f32]) {
        let t = self.tx_slots;
        let scale = -(t as f32) / std::f32::consts::TAU;
        let base = self.vote_base[b0];
        for (a, s) in arg.iter_mut().zip(sums) {
            *a = fast_atan2(s.im, s.re) * scale + base;
        }
        for (i, (&a, s)) in arg.iter().zip(sums).enumerate() {
            let mut k = a as usize;
            let frac = a - k as f32;
            if !(1e-3..=1.0 - 1e-3).contains(&frac) {
                let exact = ((s.im as f64).atan2(s.re as f64) + self.base_phase[b0]) * (-(t as f64) / (2.0 * PI))
                    + t as f64
                    + 2.5;
                k = exact.floor().max(0.0) as usize;
            }
            let h = self.residue[k.min(self.residue.len() - 1)];
            votes[i * t + h] += 1;
        }
    }

    /// The per-slot corrections of every hypothesis at shifted Doppler bin `b0`:
    /// `table[h·T + slot]` = e^{−j·slot·Δφ_h}, accumulated in f64 by repeated rotation and
    /// stored as f32. `table` holds at least T² values.
    pub(crate) fn correction_table(&self, b0: usize, table: &mut [Complex32]) {
        let t_slots = self.tx_slots;
        for h in 0..t_slots {
            let step = self.phase_step(b0, h);
            let (sin, cos) = (-step).sin_cos();
            let rot = num_complex::Complex64::new(cos, sin);
            let mut acc = num_complex::Complex64::new(1.0, 0.0);
            for slot in 0..t_slots {
                table[h * t_slots + slot] = Complex32::new(acc.re as f32, acc.im as f32);
                acc *= rot;
            }
        }
    }

    /// The hypothesis a cell's votes `v[h]` (T of them, from [`vote`](Self::vote)) select: the
    /// most votes, the first (smallest h) on ties, as MATLAB's `mode`.
    #[inline(always)]
    pub(crate) fn majority(&self, v: &[u16]) -> usize {
        let mut best = 0;
        for h in 1..self.tx_slots {
            if v[h] > v[best] {
                best = h;
            }
        }
        best
    }
}
