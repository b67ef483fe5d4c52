//! One full RaDelft frame (256 × 128 × 192 complex samples → 500 × 128 × 240 cube) through
//! the cascade chain, with and without the TDMA correction; then a same-process comparison
//! with the NumPy implementation in `scripts/frontend_numpy_bench.py` on the same frame
//! (skipped when Python or NumPy is missing; set `PYTHON` to choose the interpreter).
//!
//! `cargo bench -p radar-ogm-frontend --bench frontend` (add `-- --sample-size 10` to shorten).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use criterion::{criterion_group, Criterion};
use ndarray::Array3;
use num_complex::Complex32;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use radar_ogm::{AdcFrame, RadarFrontend, RdaCube, SensorConfig};
use radar_ogm_frontend::{CascadeFrontend, FrontendParams};

/// A seeded synthetic frame: 20 point targets (random range, velocity up to ±30 m/s, azimuth)
/// over complex noise, per the DESIGN.md §2 ADC model.
fn synthetic_frame(sensor: &SensorConfig) -> AdcFrame {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let (n_s, n_l, n_v) = (sensor.samples_per_chirp, sensor.chirp_loops, sensor.virtual_channels());
    let mut data = Array3::<Complex32>::zeros((n_s, n_l, n_v));
    for x in data.iter_mut() {
        *x = Complex32::new(rng.gen_range(-0.1..0.1), rng.gen_range(-0.1..0.1));
    }
    let tau = 2.0 * std::f64::consts::PI;
    let lambda = sensor.wavelength_m();
    for _ in 0..20 {
        let range = rng.gen_range(2.0..50.0);
        let v: f64 = rng.gen_range(-30.0..30.0);
        let sin_az: f64 = rng.gen_range(-0.9..0.9);
        let beat =
            sensor.chirp_slope_hz_per_s * 2.0 * range / radar_ogm::geometry::SPEED_OF_LIGHT / sensor.sample_rate_hz;
        let dop = 2.0 * v / lambda * sensor.chirp_interval_s;
        for ((n, l, ch), x) in data.indexed_iter_mut() {
            let (p, _) = sensor.virtual_array.position(ch);
            let chirp = (sensor.tx_slots() * l + sensor.virtual_array.tx_slot_of(ch)) as f64;
            let phase = tau * (beat * n as f64 + dop * chirp - sensor.element_spacing_wavelengths * p as f64 * sin_az);
            *x += Complex32::new(phase.cos() as f32, phase.sin() as f32);
        }
    }
    AdcFrame { data }
}

fn median_ms(mut f: impl FnMut(), runs: usize) -> f64 {
    f();
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn bench(c: &mut Criterion) {
    let sensor = SensorConfig::radelft();
    let adc = synthetic_frame(&sensor);
    let mut group = c.benchmark_group("frontend_radelft_frame");
    for (name, params) in [("tdma", FrontendParams::default()), ("no_tdma", FrontendParams::without_tdma())] {
        let mut fe = CascadeFrontend::new(sensor.clone(), params).expect("radelft is valid");
        let mut cube = RdaCube::zeros(fe.geometry());
        group.bench_function(name, |b| b.iter(|| fe.process(&adc, &mut cube).expect("process")));
    }
    group.finish();
}

criterion_group!(benches, bench);

fn python() -> String {
    if let Ok(p) = std::env::var("PYTHON") {
        return p;
    }
    if Path::new("/work/venv/bin/python").exists() {
        return "/work/venv/bin/python".into();
    }
    "python3".into()
}

/// Median ms/frame of the NumPy chain on `frame`, or why it could not run.
fn numpy_median_ms(frame: &Path, runs: usize) -> Result<f64, String> {
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scripts/frontend_numpy_bench.py");
    let out = Command::new(python())
        .arg(&script)
        .args(["--adc", &frame.to_string_lossy(), "--runs", &runs.to_string(), "--median-only"])
        .output()
        .map_err(|e| format!("cannot run {}: {e}", python()))?;
    let text = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        return Err(format!("script failed: {}", String::from_utf8_lossy(&out.stderr).trim()));
    }
    let last = text.lines().last().unwrap_or("").trim().to_string();
    last.strip_prefix("median_ms=")
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| format!("NumPy benchmark skipped: {}", text.trim()))
}

fn compare_with_numpy() {
    let sensor = SensorConfig::radelft();
    let adc = synthetic_frame(&sensor);
    let mut fe = CascadeFrontend::new(sensor, FrontendParams::default()).expect("radelft is valid");
    let mut cube = RdaCube::zeros(fe.geometry());
    let rust_ms = median_ms(|| fe.process(&adc, &mut cube).expect("process"), 15);
    println!("radar-ogm-frontend radelft frame (TDMA on): median {rust_ms:.1} ms/frame over 15 runs");
    let dir = std::env::temp_dir().join(format!("radar-ogm-frontend-bench-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let frame = dir.join("frame.npy");
    let result =
        radar_ogm::npy::write(&frame, &adc.data).map_err(|e| e.to_string()).and_then(|_| numpy_median_ms(&frame, 5));
    match result {
        Ok(np_ms) => println!(
            "NumPy chain on the same frame: median {np_ms:.1} ms/frame over 5 runs → Rust is {:.1}× faster",
            np_ms / rust_ms
        ),
        Err(why) => println!("NumPy comparison skipped ({why})"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    // `cargo bench -- <filter>` and `cargo test --benches` pass arguments; only compare on a
    // plain bench run.
    if std::env::args().any(|a| a == "--bench") && !std::env::args().any(|a| a == "--test") {
        compare_with_numpy();
    }
}
