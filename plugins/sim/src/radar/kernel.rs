//! The point-spread function of one Hann-windowed, zero-padded FFT axis, in closed form.
//!
//! For a tone of fractional FFT bin `c` sampled `M` times and windowed by the symmetric Hann
//! window w[n] = 0.5·(1 − cos(2πn/(M−1))) (MATLAB `hann(M)`, end samples 0), the N-point DFT at
//! bin `k` is W(ω) with ω = 2π(k − c)/N and
//!
//! W(ω) = Σ_n w[n]·e^{−jωn} = e^{−jω(M−1)/2} · [½·Dr(ω) + ¼·Dr(ω − ω₀) + ¼·Dr(ω + ω₀)],
//!
//! where ω₀ = 2π/(M−1) and Dr(ω) = sin(Mω/2)/sin(ω/2) is the real Dirichlet kernel. W is
//! 2π-periodic (the DFT is cyclic), W(0) = Σw = (M−1)/2. This is exact, not an approximation
//! of the window: the cube-level synthesis evaluates it bin by bin.
#![allow(
    clippy::indexing_slicing,
    reason = "the simulator indexes buffers it allocates from a validated SimConfig (`SimConfig::validate`; fuzzed by `json_configs`); it reads no untrusted files"
)]

use num_complex::Complex64;
use std::f64::consts::PI;

/// Closed-form PSF of one axis plus its truncation table.
#[derive(Clone, Debug)]
pub(crate) struct AxisKernel {
    /// Window length (samples, loops or ULA elements).
    m: f64,
    /// FFT size.
    n_fft: usize,
    /// ω₀ = 2π/(M−1).
    omega0: f64,
    /// H(0) = Σw = (M−1)/2.
    peak: f64,
    /// `tail[h]` = max |H(x)|/H(0) over offsets |x| ≥ h + 0.5 FFT bins: the largest value a
    /// window of half-width h FFT bins around the nearest bin leaves out.
    tail: Vec<f64>,
    /// Largest half-width allowed (FFT bins).
    h_cap: usize,
}

/// Real Dirichlet kernel sin(Mx/2)/sin(x/2), with its limit M·cos(Mx/2)/cos(x/2) at the poles.
#[inline]
fn dirichlet(m: f64, x: f64) -> f64 {
    let s = (0.5 * x).sin();
    if s.abs() < 1e-9 {
        m * (0.5 * m * x).cos() / (0.5 * x).cos()
    } else {
        (0.5 * m * x).sin() / s
    }
}

impl AxisKernel {
    /// `m` window samples, `n_fft`-point FFT, truncation cap `max_half_width_native` native
    /// resolution bins (one native bin = N/M FFT bins). `m ≥ 3` (checked by the caller).
    pub(crate) fn new(m: usize, n_fft: usize, max_half_width_native: usize) -> Self {
        let mf = m as f64;
        let native = n_fft as f64 / mf;
        // A half-width of N/2 covers the whole period (the window is clamped to N positions).
        let h_cap = ((max_half_width_native as f64 * native).ceil() as usize).min(n_fft / 2);
        let mut k =
            AxisKernel { m: mf, n_fft, omega0: 2.0 * PI / (mf - 1.0), peak: 0.5 * (mf - 1.0), tail: vec![], h_cap };
        // Sample |H| finely over half a period (H is even and periodic) and take suffix maxima.
        let per_bin = 32usize;
        let half = n_fft / 2;
        let samples: Vec<f64> =
            (0..=half * per_bin).map(|i| k.real(i as f64 / per_bin as f64).abs() / k.peak).collect();
        let mut suffix = vec![0.0f64; samples.len() + 1];
        for i in (0..samples.len()).rev() {
            suffix[i] = suffix[i + 1].max(samples[i]);
        }
        k.tail = (0..=h_cap)
            .map(|h| {
                if 2 * h + 1 >= n_fft {
                    return 0.0; // the window holds every lattice position
                }
                let start = ((h as f64 + 0.5) * per_bin as f64).floor() as usize;
                // Widen by the sampling step: the true maximum may sit between samples.
                suffix[start.saturating_sub(1).min(samples.len())] * 1.01
            })
            .collect();
        k
    }

    /// The real part H(ω) of the kernel at an offset of `x` FFT bins (ω = 2πx/N).
    #[inline]
    pub(crate) fn real(&self, x: f64) -> f64 {
        let w = 2.0 * PI * x / self.n_fft as f64;
        0.5 * dirichlet(self.m, w)
            + 0.25 * dirichlet(self.m, w - self.omega0)
            + 0.25 * dirichlet(self.m, w + self.omega0)
    }

    /// The complex kernel W(ω) at an offset of `x` FFT bins (bin minus tone position).
    #[inline]
    pub(crate) fn value(&self, x: f64) -> Complex64 {
        let w = 2.0 * PI * x / self.n_fft as f64;
        let h = self.real(x);
        Complex64::from_polar(h, -0.5 * w * (self.m - 1.0))
    }

    /// Write W at the lattice positions lo, lo+1, …, lo+len−1 for a tone at `c` (FFT bins)
    /// into `out[..len]`, as f32. The angles ω/2, Mω/2 and ω(M−1)/2 advance by fixed steps
    /// from one position to the next, so the trigonometry is done by rotating three unit
    /// phasors (re-anchored exactly at every position whose Dirichlet denominators come near
    /// a pole); `value` is the exact reference.
    pub(crate) fn fill(&self, lo: i64, len: usize, c: f64, out: &mut [num_complex::Complex32]) {
        let n = self.n_fft as f64;
        let m = self.m;
        let step = 2.0 * PI / n; // ω step per lattice position
        let x0 = lo as f64 - c;
        let w0 = step * x0;
        // Running phasors: a = e^{jω/2}, b = e^{jMω/2}, p = e^{−jω(M−1)/2}.
        let mut a = Complex64::from_polar(1.0, 0.5 * w0);
        let mut b = Complex64::from_polar(1.0, 0.5 * m * w0);
        let mut p = Complex64::from_polar(1.0, -0.5 * (m - 1.0) * w0);
        let (da, db, dp) = (
            Complex64::from_polar(1.0, 0.5 * step),
            Complex64::from_polar(1.0, 0.5 * m * step),
            Complex64::from_polar(1.0, -0.5 * (m - 1.0) * step),
        );
        // Shifts by ±ω₀ of the Dirichlet arguments.
        let (ha, hb) =
            (Complex64::from_polar(1.0, 0.5 * self.omega0), Complex64::from_polar(1.0, 0.5 * m * self.omega0));
        for (i, o) in out.iter_mut().take(len).enumerate() {
            let (s0, sp, sm) = (a.im, (a * ha).im, (a * ha.conj()).im);
            let v = if s0.abs() < 1e-6 || sp.abs() < 1e-6 || sm.abs() < 1e-6 {
                self.value(x0 + i as f64)
            } else {
                let h = 0.5 * b.im / s0 + 0.25 * (b * hb.conj()).im / sm + 0.25 * (b * hb).im / sp;
                p * h
            };
            *o = num_complex::Complex32::new(v.re as f32, v.im as f32);
            a *= da;
            b *= db;
            p *= dp;
        }
    }

    /// Window length M (samples, loops or elements).
    pub(crate) fn window_len(&self) -> f64 {
        self.m
    }

    /// H(0) = Σw.
    pub(crate) fn peak(&self) -> f64 {
        self.peak
    }

    /// FFT size.
    pub(crate) fn n_fft(&self) -> usize {
        self.n_fft
    }

    /// Number of lattice positions of a window of half-width `h`: 2h + 1, at most one period.
    #[inline]
    pub(crate) fn win_len(&self, h: usize) -> usize {
        (2 * h + 1).min(self.n_fft)
    }

    /// Largest half-width (FFT bins).
    pub(crate) fn h_cap(&self) -> usize {
        self.h_cap
    }

    /// Relative level (linear, of H(0)) of the largest value left out at the cap.
    pub(crate) fn cap_level(&self) -> f64 {
        self.tail[self.h_cap]
    }

    /// Smallest half-width h (FFT bins) such that everything outside it is below `cutoff`
    /// for a response whose peak is `peak_abs` (same units), capped at the maximum.
    #[inline]
    pub(crate) fn half_width(&self, peak_abs: f64, cutoff: f64) -> usize {
        if cutoff <= 0.0 {
            return self.h_cap;
        }
        let rel = cutoff / peak_abs;
        // tail is non-increasing: first index where tail[h] ≤ rel.
        self.tail.partition_point(|&t| t > rel).min(self.h_cap)
    }
}

/// Split a cyclic window of lattice positions `lo ..= lo + len − 1` (period `n`) into at most
/// two runs that land on output indices `0 .. out_len` (output index = lattice mod n). Returns
/// (output start, offset into the window, run length) runs via the callback.
#[inline]
pub(crate) fn cyclic_runs(lo: i64, len: usize, n: usize, out_len: usize, mut f: impl FnMut(usize, usize, usize)) {
    let n_i = n as i64;
    let start = lo.rem_euclid(n_i) as usize;
    // First run: from `start` up to the end of the period (or the window).
    let first = len.min(n - start);
    emit(start, 0, first, out_len, &mut f);
    if first < len {
        emit(0, first, len - first, out_len, &mut f);
    }
}

#[inline]
fn emit(out_start: usize, offset: usize, len: usize, out_len: usize, f: &mut impl FnMut(usize, usize, usize)) {
    if out_start >= out_len {
        return;
    }
    let l = len.min(out_len - out_start);
    if l > 0 {
        f(out_start, offset, l);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn direct(m: usize, n_fft: usize, x: f64) -> Complex64 {
        (0..m)
            .map(|n| {
                let w = 0.5 * (1.0 - (2.0 * PI * n as f64 / (m as f64 - 1.0)).cos());
                Complex64::from_polar(w, -2.0 * PI * x * n as f64 / n_fft as f64)
            })
            .sum()
    }

    #[test]
    fn closed_form_matches_direct_sum() {
        for &(m, n) in &[(256usize, 512usize), (128, 128), (86, 256), (10, 68), (3, 8)] {
            let k = AxisKernel::new(m, n, 16);
            for i in 0..200 {
                let x = -(n as f64) * 0.6 + i as f64 * n as f64 * 1.2 / 199.0 + 0.013;
                let (a, b) = (k.value(x), direct(m, n, x));
                assert!((a - b).norm() < 1e-9 * k.peak().max(1.0), "m {m} n {n} x {x}: {a} vs {b}");
            }
            // The rotating-phasor fill agrees with the exact value.
            let mut out = vec![num_complex::Complex32::default(); 97];
            for c in [0.0f64, 0.37, -5.5, 123.25] {
                let lo = c.round() as i64 - 48;
                k.fill(lo, 97.min(n), c, &mut out);
                for (i, o) in out.iter().take(97.min(n)).enumerate() {
                    let e = k.value((lo + i as i64) as f64 - c);
                    let d = ((o.re as f64 - e.re).powi(2) + (o.im as f64 - e.im).powi(2)).sqrt();
                    assert!(d < 1e-6 * k.peak() + 1e-6 * e.norm(), "fill m {m} n {n} c {c} i {i}: {o} vs {e}");
                }
            }
            // Exactly on a pole of the Dirichlet terms.
            for x in [0.0, n as f64 / (m as f64 - 1.0), 1.0] {
                assert!((k.value(x) - direct(m, n, x)).norm() < 1e-9 * k.peak());
            }
        }
    }

    #[test]
    fn hann_sidelobe_level() {
        // Harris: highest sidelobe −31.5 dB.
        let k = AxisKernel::new(256, 512, 16);
        let first_side = (0..2000).map(|i| k.real(4.0 + i as f64 * 0.004).abs()).fold(0.0, f64::max) / k.peak();
        let db = 20.0 * first_side.log10();
        assert!((db + 31.47).abs() < 0.1, "{db}");
        assert!(k.cap_level() < 1e-4, "cap {}", k.cap_level());
    }

    #[test]
    fn runs_wrap() {
        let mut got = vec![];
        cyclic_runs(-3, 7, 10, 10, |o, off, l| got.push((o, off, l)));
        assert_eq!(got, vec![(7, 0, 3), (0, 3, 4)]);
        got.clear();
        cyclic_runs(5, 4, 10, 6, |o, off, l| got.push((o, off, l)));
        assert_eq!(got, vec![(5, 0, 1)]);
    }
}
