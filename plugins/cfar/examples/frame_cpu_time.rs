//! Per-frame cost of `CfarIsm` on the RaDelft geometry in **CPU time** as well as wall time.
//!
//! On a shared machine the wall-clock figures of the criterion benches (`benches/cfar.rs`)
//! include time spent waiting for a core; the process CPU time (user + system, from
//! `/proc/self/stat`, Linux only) is what the work costs on an idle machine, summed over the
//! rayon threads. Run: `cargo run --release -p radar-ogm-cfar --example frame_cpu_time [frames]`
//! (prefix `RAYON_NUM_THREADS=1` for the single-core cost).

use std::time::Instant;

use nalgebra::Isometry3;
use ndarray::{Array2, Array3};
use radar_ogm::accumulate::{LogOddsAccumulator, LogOddsBounds};
use radar_ogm::warp::PolarWarper;
use radar_ogm::{EstimatorInput, OccupancyEstimator, PolarGeometry, RdaCube};
use radar_ogm_cfar::{
    CfarIsm, CfarIsmParams, DopplerIntegration, OsCfar1dParams, OsCfar2d, OsCfar2dParams, TwoStageDetector,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp1};

/// Process CPU time (user + system), s, or NaN where /proc is unavailable.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else { return f64::NAN };
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else { return f64::NAN };
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
    // fields[0] is field 3 (state), so field n is fields[n − 3]; clock ticks are 100 Hz on Linux.
    (ticks(14 - 3) + ticks(15 - 3)) / 100.0
}

fn measure(label: &str, iterations: usize, mut f: impl FnMut()) {
    f();
    let (w0, c0) = (Instant::now(), cpu_seconds());
    for _ in 0..iterations {
        f();
    }
    let wall = w0.elapsed().as_secs_f64() / iterations as f64 * 1e3;
    let cpu = (cpu_seconds() - c0) / iterations as f64 * 1e3;
    println!("{label:<34} wall {wall:8.2} ms   cpu {cpu:8.2} ms   ({iterations} iterations)");
}

fn main() {
    let frames: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(40);
    let g = PolarGeometry::radelft();
    let (nr, nd, na) = g.cube_shape();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let make_cube = |rng: &mut ChaCha8Rng| {
        let mut power = Array3::from_shape_simple_fn((nr, nd, na), || {
            let v: f64 = Exp1.sample(rng);
            v as f32
        });
        for a in 0..na {
            let (r, d) = (rng.gen_range(150..250), rng.gen_range(0..nd));
            power[[r, d, a]] += 5000.0;
        }
        RdaCube::from_array(power.mapv(f32::sqrt), &g).expect("finite")
    };
    let cubes = [make_cube(&mut rng), make_cube(&mut rng)];
    println!("radelft {nr}×{nd}×{na}, rayon threads {}", rayon::current_num_threads());

    let power = cubes[0].doppler_power_sum();
    let mut det = OsCfar2d::new(OsCfar2dParams::default()).expect("defaults are valid");
    let mut mask = Array2::from_elem((nr, na), false);
    measure("2-D OS-CFAR (500×240)", frames, || {
        det.detect_into(power.view(), mask.view_mut()).expect("valid map");
    });

    let mut integrated = Array2::zeros((nr, na));
    measure("Doppler integration Σ|X|² (cube)", frames, || {
        radar_ogm_cfar::oscfar::doppler_integrate_into(cubes[0].view(), DopplerIntegration::PowerSum, &mut integrated)
            .expect("valid cube");
    });
    let mut two_stage =
        TwoStageDetector::new(OsCfar2dParams::default(), OsCfar1dParams::default(), DopplerIntegration::PowerSum)
            .expect("defaults are valid");
    let mut hits = vec![0usize; na];
    measure("two-stage first hits (cube)", frames, || {
        two_stage.first_hits_into(cubes[0].view(), &mut hits).expect("valid cube");
    });

    let warper = PolarWarper::new(&g);
    let mut out = Array2::zeros((nr, na));
    let t = Isometry3::new(nalgebra::Vector3::new(0.8, 0.1, 0.0), nalgebra::Vector3::new(0.0, 0.0, 0.02));
    measure("one polar warp (500×240)", frames * 5, || {
        warper.warp_into(power.view(), &t, 0.0, out.view_mut()).expect("shapes match");
    });

    let mut acc = LogOddsAccumulator::new(&g, 25, LogOddsBounds::default()).expect("valid");
    for i in 0..25 {
        acc.push(power.view(), &Isometry3::translation(0.5 * i as f64, 0.0, 0.0), i as f64 * 0.1).expect("valid");
    }
    measure("accumulate 25 frames", frames, || acc.accumulate_into(out.view_mut()).expect("shapes match"));

    let mut est = CfarIsm::new(CfarIsmParams::default(), &g).expect("defaults are valid");
    let mut frame = 0usize;
    let mut step = || {
        let input = EstimatorInput::new(&cubes[frame % 2], frame as f64 * 0.1).with_pose(Isometry3::translation(
            0.6 * frame as f64,
            0.0,
            0.0,
        ));
        frame += 1;
        est.estimate(&input).expect("valid input");
    };
    for _ in 0..25 {
        step();
    }
    measure("CfarIsm::estimate, K = 25 (full)", frames, step);
}
