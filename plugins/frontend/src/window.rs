//! Window coefficients for the chain's FFTs with the fftshift folded in: multiplying the input
//! by e^{j2π⌊N/2⌋k/N} shifts its N-point DFT by ⌊N/2⌋ bins, so the Doppler and azimuth spectra
//! come out in fftshifted order with no shift pass. The plain coefficients are
//! [`Window::coefficients`](crate::Window::coefficients).

use std::f64::consts::PI;

use num_complex::Complex32;

/// Window coefficients w[k] / scale, modulated by e^{j2π⌊N/2⌋k/N}: the N-point DFT of the
/// modulated input is the fftshifted DFT of the plain one (X[b − ⌊N/2⌋] at b), for any N, so
/// the spectra come out in shifted order and no shift or index table is needed afterwards.
pub(crate) fn shifting_window(window: &[f64], n: usize, scale: f64) -> Vec<Complex32> {
    let half = (n / 2) as u64;
    window
        .iter()
        .enumerate()
        .map(|(k, &w)| {
            // Reduce the phase index exactly in integers before the trig call.
            let phase = 2.0 * PI * ((half * k as u64) % n as u64) as f64 / n as f64;
            Complex32::new((w * phase.cos() / scale) as f32, (w * phase.sin() / scale) as f32)
        })
        .collect()
}
