//! The per-element kernels of the hot loops: the magnitude |x| of the cube (a scalar loop and
//! an AVX2 kernel with non-temporal stores, bit-identical to it), the branch-free polynomial
//! atan2 of the TDMA vote (written so loops over it vectorise), and the run-time check that
//! picks the AVX2 + FMA code paths.
#![allow(clippy::indexing_slicing, reason = "element-wise kernels over slices of equal, caller-checked length")]

use num_complex::Complex32;

/// atan2 to about 1e-5 rad (octant reduction and an odd polynomial on [0, 1]); returns 0 for
/// (0, 0) like the exact function with +0.
#[inline(always)]
pub(crate) fn fast_atan2(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, PI};
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = (ax.min(ay), ax.max(ay));
    // Written with selects only, so that loops over it vectorise.
    let a = if hi > 0.0 { lo / hi } else { 0.0 };
    let s = a * a;
    // Abramowitz & Stegun 4.4.49 on [0, 1] (|error| ≤ 1e-5 rad).
    let r = ((((0.0208351 * s - 0.085133) * s + 0.180141) * s - 0.3302995) * s + 0.999866) * a;
    let r = if ay > ax { FRAC_PI_2 - r } else { r };
    let r = if x < 0.0 { PI - r } else { r };
    if y < 0.0 {
        -r
    } else {
        r
    }
}

/// |x| for each x: sqrt(re² + im²), not `norm()` (libm hypot is several times slower; the
/// magnitudes are far from f32 overflow).
#[inline(always)]
pub(crate) fn magnitudes(dst: &mut [f32], src: &[Complex32]) {
    for (o, x) in dst.iter_mut().zip(src) {
        *o = (x.re * x.re + x.im * x.im).sqrt();
    }
}

/// [`magnitudes`] with AVX2, 8 values per step (the correctly rounded square root, so the
/// result is bit-identical to the scalar loop whatever the alignment).
///
/// The output goes out with non-temporal stores from the first 32-byte boundary of `dst` on
/// (the cube is written once and is far larger than the caches, so this saves reading each
/// line in before overwriting it); the caller must `_mm_sfence` before other threads read it.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(crate) unsafe fn magnitudes_avx2(dst: &mut [f32], src: &[Complex32]) {
    use std::arch::x86_64::*;
    let n = dst.len().min(src.len());
    // Elements before the first 32-byte boundary (f32 pointers are 4-aligned).
    let head = ((32 - dst.as_ptr() as usize % 32) % 32 / 4).min(n);
    magnitudes(&mut dst[..head], &src[..head]);
    let full = head + (n - head) / 8 * 8;
    let mut k = head;
    while k < full {
        // SAFETY: k + 8 ≤ n, so the 16 floats read from src (Complex32 is two f32, repr(C))
        // and the 8 written to dst are in bounds; dst + k is 32-byte aligned.
        let p = src.as_ptr().add(k) as *const f32;
        let (a, b) = (_mm256_loadu_ps(p), _mm256_loadu_ps(p.add(8)));
        // hadd of the squares gives the powers in complex order 0 1 4 5 | 2 3 6 7.
        let h = _mm256_hadd_ps(_mm256_mul_ps(a, a), _mm256_mul_ps(b, b));
        let power = _mm256_castpd_ps(_mm256_permute4x64_pd(_mm256_castps_pd(h), 0b11_01_10_00));
        _mm256_stream_ps(dst.as_mut_ptr().add(k), _mm256_sqrt_ps(power));
        k += 8;
    }
    magnitudes(&mut dst[full..n], &src[full..n]);
}

/// Whether the AVX2 + FMA kernels can run on this CPU.
pub(crate) fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;

    #[test]
    fn fast_atan2_is_accurate_everywhere() {
        let mut worst = 0.0f64;
        for k in 0..100_000 {
            let a = k as f64 * 2.0 * PI / 100_000.0 - PI;
            for r in [1e-20f64, 1e-3, 1.0, 1e6] {
                let (y, x) = ((r * a.sin()) as f32, (r * a.cos()) as f32);
                let exact = (y as f64).atan2(x as f64);
                let mut d = (fast_atan2(y, x) as f64 - exact).abs();
                d = d.min((d - 2.0 * PI).abs());
                worst = worst.max(d);
            }
        }
        assert!(worst < 2e-5, "worst error {worst:e}");
        assert_eq!(fast_atan2(0.0, 0.0), 0.0);
    }
}
