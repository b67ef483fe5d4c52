//! Reference ladder: the fast chain equals the naive direct-DFT chain.

use num_complex::Complex64;
use radar_ogm::geometry::{BinCrop, VirtualArray};
use radar_ogm::SensorConfig;
use radar_ogm_frontend::FrontendParams;

use crate::naive::{naive_chain, naive_chain_rows, NaiveOptions};
use crate::run_fast;
use crate::sim::{azimuth_of_column, range_of_row, simulate, Target};

/// A seeded noisy frame with a few targets, some of them fast (folded) movers.
fn frame(sensor: &SensorConfig) -> radar_ogm::AdcFrame {
    let dv = sensor.doppler_bin_mps();
    let (rows, cols) = (sensor.range_crop.len as f64, sensor.azimuth_crop.len as f64);
    let targets = [
        Target::new(range_of_row(sensor, 0.16 * rows), 0.0, azimuth_of_column(sensor, 0.18 * cols)),
        Target {
            amplitude: Complex64::new(0.3, -0.7),
            ..Target::new(range_of_row(sensor, 0.45 * rows), 21.4 * dv, azimuth_of_column(sensor, 0.63 * cols))
        },
        Target {
            amplitude: Complex64::new(-0.5, 0.2),
            ..Target::new(range_of_row(sensor, 0.7 * rows), -27.7 * dv, azimuth_of_column(sensor, 0.39 * cols))
        },
    ];
    simulate(sensor, &targets, 0.05, 7)
}

fn compare(sensor: &SensorConfig, params: FrontendParams, opt: NaiveOptions) {
    let adc = frame(sensor);
    let (fast, fast_fold) = run_fast(sensor, params, &adc);
    let (slow, slow_fold) = naive_chain(sensor, &adc, opt);
    assert_eq!(fast.dim(), slow.dim());
    let peak = slow.iter().cloned().fold(0.0f64, f64::max);
    assert!(peak > 0.0);
    let mut worst = 0.0f64;
    for (f, s) in fast.view().iter().zip(slow.iter()) {
        worst = worst.max((*f as f64 - s).abs() / peak);
    }
    assert!(worst <= 1e-4, "{}: max |fast − naive| / peak = {worst:.3e}", sensor.name);
    let mismatched = fast_fold.iter().zip(slow_fold.iter()).filter(|(a, b)| a != b).count();
    assert_eq!(mismatched, 0, "{}: {mismatched} Doppler-fold cells differ", sensor.name);
}

#[test]
fn compact_with_tdma_matches_naive() {
    compare(&SensorConfig::compact(), FrontendParams::default(), NaiveOptions { tdma: true, devkit_offset: true });
}

#[test]
fn compact_without_tdma_matches_naive() {
    compare(
        &SensorConfig::compact(),
        FrontendParams::without_tdma(),
        NaiveOptions { tdma: false, devkit_offset: true },
    );
}

#[test]
fn compact_exact_tdma_index_matches_naive() {
    let params = FrontendParams { tdma_devkit_index_offset: false, ..Default::default() };
    compare(&SensorConfig::compact(), params, NaiveOptions { tdma: true, devkit_offset: false });
}

/// The full-sized RaDelft sensor (12 TX slots, 16 RX, 256 × 128 × 192 → 500 × 128 × 240, the
/// devkit's TDMA index): the fast chain against the naive one on 16 output range rows — the
/// three target rows, both crop edges and eleven spread between — which covers every Doppler
/// bin, every azimuth column and the TDMA test of each of those rows.
#[test]
fn radelft_matches_naive_on_sampled_rows() {
    let sensor = SensorConfig::radelft();
    let adc = frame(&sensor);
    let (fast, fast_fold) = run_fast(&sensor, FrontendParams::default(), &adc);
    let rows_total = sensor.range_crop.len;
    let mut rows: Vec<usize> = [0.16, 0.45, 0.7].iter().map(|f| (f * rows_total as f64).round() as usize).collect();
    rows.extend([0, rows_total - 1]);
    rows.extend((1..12).map(|i| i * rows_total / 12 + 7));
    rows.sort_unstable();
    rows.dedup();
    let (slow, slow_fold) = naive_chain_rows(&sensor, &adc, NaiveOptions { tdma: true, devkit_offset: true }, &rows);
    let peak = slow.iter().cloned().fold(0.0f64, f64::max);
    assert!(peak > 0.0);
    let (mut worst, mut fold_mismatch) = (0.0f64, 0usize);
    for (i, &row) in rows.iter().enumerate() {
        let f = fast.view();
        for ((d, a), s) in slow.index_axis(ndarray::Axis(0), i).indexed_iter() {
            worst = worst.max((f[[row, d, a]] as f64 - s).abs() / peak);
        }
        fold_mismatch += (0..sensor.doppler_fft_size).filter(|&d| fast_fold[[row, d]] != slow_fold[[i, d]]).count();
    }
    println!(
        "radelft, {} rows: max |fast − naive| / peak = {worst:.3e}, {fold_mismatch} fold cells differ",
        rows.len()
    );
    assert!(worst <= 1e-4, "radelft: max |fast − naive| / peak = {worst:.3e}");
    assert_eq!(fold_mismatch, 0, "radelft: Doppler-fold cells differ");
}

/// An odd-sized sensor: even TX count (4), odd and non-power-of-two FFT sizes, zero padding on every
/// axis, overlapping pairs between every consecutive slot.
fn odd_sensor() -> SensorConfig {
    let mut s = SensorConfig::compact();
    s.name = "odd".into();
    s.samples_per_chirp = 90;
    s.range_fft_size = 120;
    s.range_crop = BinCrop { start: 5, len: 100 };
    s.chirp_loops = 14;
    s.doppler_fft_size = 17; // odd: the fftshift is a complex modulation
    s.virtual_array = VirtualArray {
        tx_azimuth: vec![0, 2, 4, 6],
        tx_elevation: vec![0; 4],
        rx_azimuth: vec![0, 1, 2],
        rx_elevation: vec![0; 3],
    };
    s.azimuth_fft_size = 39;
    s.azimuth_crop = BinCrop { start: 2, len: 36 };
    s
}

#[test]
fn odd_sizes_and_even_tx_match_naive() {
    let s = odd_sensor();
    s.validate().unwrap();
    assert_eq!(s.virtual_array.overlap_pairs().len(), 3);
    compare(&s, FrontendParams::default(), NaiveOptions { tdma: true, devkit_offset: true });
}

/// Scratch reuse: a frontend that processed another frame in between gives bit-identical
/// output, and so does one built inside a single-thread pool (fewer scratch slots than workers).
#[test]
fn repeated_frames_are_bit_identical() {
    use radar_ogm::{RadarFrontend, RdaCube};
    use radar_ogm_frontend::CascadeFrontend;
    let s = SensorConfig::compact();
    let a = frame(&s);
    let b = simulate(&s, &[Target::new(range_of_row(&s, 33.0), 3.0, 0.2)], 0.2, 99);
    let mut fe = CascadeFrontend::new(s.clone(), FrontendParams::default()).unwrap();
    let mut first = RdaCube::zeros(fe.geometry());
    let mut other = RdaCube::zeros(fe.geometry());
    let mut again = RdaCube::zeros(fe.geometry());
    fe.process(&a, &mut first).unwrap();
    let fold_first = fe.doppler_fold().to_owned();
    fe.process(&b, &mut other).unwrap();
    assert_ne!(first, other);
    fe.process(&a, &mut again).unwrap();
    assert_eq!(first, again);
    assert_eq!(fold_first, fe.doppler_fold());
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let mut single = pool.install(|| CascadeFrontend::new(s.clone(), FrontendParams::default()).unwrap());
    let mut out = RdaCube::zeros(single.geometry());
    single.process(&a, &mut out).unwrap();
    assert_eq!(first, out);
}
