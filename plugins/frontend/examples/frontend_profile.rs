//! Time the cascade chain on a noise frame of the RaDelft size (for profiling with `perf`):
//! `cargo run --release -p radar-ogm-frontend --example frontend_profile -- [frames] [--no-tdma]`.

use std::time::Instant;

use ndarray::Array3;
use num_complex::Complex32;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use radar_ogm::{AdcFrame, RadarFrontend, RdaCube, SensorConfig};
use radar_ogm_frontend::{CascadeFrontend, FrontendParams};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let frames: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(20);
    let params = if std::env::args().any(|a| a == "--no-tdma") {
        FrontendParams::without_tdma()
    } else {
        FrontendParams::default()
    };
    let sensor = SensorConfig::radelft();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut data =
        Array3::<Complex32>::zeros((sensor.samples_per_chirp, sensor.chirp_loops, sensor.virtual_channels()));
    for x in data.iter_mut() {
        *x = Complex32::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
    }
    let adc = AdcFrame { data };
    let mut fe = CascadeFrontend::new(sensor, params)?;
    let mut cube = RdaCube::zeros(fe.geometry());
    let mut times = Vec::new();
    for _ in 0..frames {
        let t = Instant::now();
        fe.process(&adc, &mut cube)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    println!("median {:.1} ms/frame (min {:.1}) over {frames} frames", times[frames / 2], times[0]);
    Ok(())
}
