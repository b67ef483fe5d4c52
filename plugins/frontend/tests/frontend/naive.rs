//! The naive reference chain: direct DFTs in f64, no FFT, no parallelism, the TDMA test with
//! one atan2 per hypothesis exactly as `TDMAPhaseCorrectionVector.m` reads, all channels
//! corrected. Written from radelft.md §3–§4, independently of the fast implementation.

use ndarray::{Array2, Array3};
use num_complex::Complex64;

use radar_ogm::{AdcFrame, SensorConfig};

const TAU: f64 = 2.0 * std::f64::consts::PI;

fn hann(n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![1.0];
    }
    (0..n).map(|k| 0.5 - 0.5 * (TAU * k as f64 / (n as f64 - 1.0)).cos()).collect()
}

fn cis(angle: f64) -> Complex64 {
    Complex64::from_polar(1.0, angle)
}

/// Options of the reference chain.
#[derive(Clone, Copy)]
pub struct NaiveOptions {
    pub tdma: bool,
    /// Use the devkit's 1-based Doppler index in Δφ.
    pub devkit_offset: bool,
}

/// Output: cube (R, D, A) magnitude and the devkit-style Doppler fold (R, D).
pub fn naive_chain(sensor: &SensorConfig, adc: &AdcFrame, opt: NaiveOptions) -> (Array3<f64>, Array2<i16>) {
    let all: Vec<usize> = (0..sensor.range_crop.len).collect();
    naive_chain_rows(sensor, adc, opt, &all)
}

/// The same chain for the listed output range rows only (row i of the result is cube row
/// `rows[i]`): every stage after the range DFT works per range row, so this is exact, and it
/// keeps the full-sized RaDelft sensor affordable in the unoptimised test profile.
pub fn naive_chain_rows(
    sensor: &SensorConfig,
    adc: &AdcFrame,
    opt: NaiveOptions,
    selected_rows: &[usize],
) -> (Array3<f64>, Array2<i16>) {
    let n_s = sensor.samples_per_chirp;
    let n_l = sensor.chirp_loops;
    let n_v = sensor.virtual_channels();
    let nr = sensor.range_fft_size;
    let nd = sensor.doppler_fft_size;
    let na = sensor.azimuth_fft_size;
    let rows = selected_rows.len();
    let n_tx = sensor.tx_slots();
    let rx = sensor.rx_count();

    // 1. Range: X[r, l, v] = (1/Nr) Σ_n w[n] x[n, l, v] e^{−j2π k n / Nr}, k = r + crop_start.
    let w_r = hann(n_s);
    let mut range = Array3::<Complex64>::zeros((rows, n_l, n_v));
    for (r, &row) in selected_rows.iter().enumerate() {
        let k = row + sensor.range_crop.start;
        let tw: Vec<Complex64> = (0..n_s).map(|n| cis(-TAU * ((k * n) % nr) as f64 / nr as f64)).collect();
        for l in 0..n_l {
            for v in 0..n_v {
                let mut acc = Complex64::new(0.0, 0.0);
                for n in 0..n_s {
                    let x = adc.data[[n, l, v]];
                    acc += Complex64::new(x.re as f64, x.im as f64) * w_r[n] * tw[n];
                }
                range[[r, l, v]] = acc / nr as f64;
            }
        }
    }

    // 2. Doppler, already in fftshifted order: bin b has frequency index b − ⌊Nd/2⌋.
    let w_d = hann(n_l);
    let mut rd = Array3::<Complex64>::zeros((rows, nd, n_v));
    for b in 0..nd {
        let f = b as i64 - (nd / 2) as i64;
        let tw: Vec<Complex64> =
            (0..n_l).map(|l| cis(-TAU * (f * l as i64).rem_euclid(nd as i64) as f64 / nd as f64)).collect();
        for r in 0..rows {
            for v in 0..n_v {
                let mut acc = Complex64::new(0.0, 0.0);
                for l in 0..n_l {
                    acc += range[[r, l, v]] * w_d[l] * tw[l];
                }
                rd[[r, b, v]] = acc / nd as f64;
            }
        }
    }

    // 3. TDMA: overlap pairs found by brute force (same position, consecutive slots).
    let mut pairs = Vec::new();
    for k in 0..n_tx.saturating_sub(1) {
        for ra in 0..rx {
            for rb in 0..rx {
                let (a, b) = (k * rx + ra, (k + 1) * rx + rb);
                if sensor.virtual_array.position(a) == sensor.virtual_array.position(b) {
                    pairs.push((a, b));
                }
            }
        }
    }
    let mut fold = Array2::<i16>::zeros((rows, nd));
    for r in 0..rows {
        for b0 in 0..nd {
            let b1 = b0 as i64 + 1; // the devkit's 1-based bin
            let half = (nd / 2) as i64;
            if !opt.tdma {
                fold[[r, b0]] = b1 as i16;
                continue;
            }
            // Fold range: the smallest m whose unfolded bin (b0 − half) + D·m is ≥ −T·D/2
            // (for T = 12, D = 128: m = h − 7 above bin 64 [1b], h − 6 at or below).
            let mut m_min = -(n_tx as i64) - 1;
            while 2 * ((b0 as i64 - half) + nd as i64 * m_min) < -((n_tx * nd) as i64) {
                m_min += 1;
            }
            let hyp: Vec<(i64, f64)> = (0..n_tx as i64)
                .map(|h| {
                    let u = b1 + nd as i64 * (m_min + h);
                    let numerator = if opt.devkit_offset { u - half } else { u - 1 - half };
                    (u, TAU * numerator as f64 / (n_tx * nd) as f64)
                })
                .collect();
            let mut counts = vec![0usize; n_tx];
            for n in 1..=pairs.len() {
                let mut best = 0;
                let mut best_abs = f64::INFINITY;
                for (h, &(_, dphi)) in hyp.iter().enumerate() {
                    let mut s = Complex64::new(0.0, 0.0);
                    for &(a, b) in &pairs[..n] {
                        s += rd[[r, b0, a]] * (rd[[r, b0, b]] * cis(-dphi)).conj();
                    }
                    let theta = s.im.atan2(s.re).abs();
                    if theta < best_abs {
                        best_abs = theta;
                        best = h;
                    }
                }
                counts[best] += 1;
            }
            let mut h_star = 0;
            for h in 0..n_tx {
                if counts[h] > counts[h_star] {
                    h_star = h;
                }
            }
            let (u, dphi) = hyp[h_star];
            fold[[r, b0]] = u as i16;
            for v in 0..n_v {
                let t = (v / rx) as f64;
                rd[[r, b0, v]] *= cis(-t * dphi);
            }
        }
    }

    // 4. Azimuth: row-0 ULA, lowest channel id per position, by position.
    let mut ula: Vec<(i32, usize)> = Vec::new();
    for v in 0..n_v {
        let (p, e) = sensor.virtual_array.position(v);
        if e == 0 && !ula.iter().any(|&(q, _)| q == p) {
            ula.push((p, v));
        }
    }
    ula.sort();
    let w_a = hann(ula.len());
    let cols = sensor.azimuth_crop.len;
    let mut cube = Array3::<f64>::zeros((rows, nd, cols));
    for i in 0..cols {
        let f = (i + sensor.azimuth_crop.start) as i64 - (na / 2) as i64;
        let tw: Vec<Complex64> =
            (0..ula.len()).map(|e| cis(-TAU * (f * e as i64).rem_euclid(na as i64) as f64 / na as f64)).collect();
        for r in 0..rows {
            for b in 0..nd {
                let mut acc = Complex64::new(0.0, 0.0);
                for (e, &(_, v)) in ula.iter().enumerate() {
                    acc += rd[[r, b, v]] * w_a[e] * tw[e];
                }
                cube[[r, b, i]] = acc.norm();
            }
        }
    }
    (cube, fold)
}
