//! Criterion benchmarks on the RaDelft geometry (R 500, D 128, A 240).
//!
//! * `oscfar2d_radelft` — the 2-D OS-CFAR alone (devkit parameters) on a 500 × 240 exponential
//!   noise map with planted targets. The NumPy comparison is `scripts/cfar_numpy_bench.py`,
//!   which times a sliding-window NumPy implementation and this detector (through
//!   `radar-ogm detect --power-map … --repeat N`) in one script and prints the ratio.
//! * `oscfar2d_reference_radelft` — the sort-per-cell reference on the **same** 500 × 240 map.
//!   After the criterion runs both are timed again in this process, interleaved, and the ratio
//!   is printed (reference / fast), with a check that the two masks are identical.
//! * `warp_radelft` — one polar warp of a 500 × 240 grid.
//! * `accumulate25_radelft` — warping and summing 25 stored frames.
//! * `frame_step_radelft` — the whole per-frame `CfarIsm::estimate` with a full 25-frame history
//!   (the same figures in CPU time as well as wall time: `examples/frame_cpu_time.rs`):
//!   Doppler integration, both CFAR stages, ISM, accumulation, thresholding, first return. It
//!   returns a new `Estimate` per frame (the allocating path).
//! * `frame_step_into_radelft` — the same step through `estimate_into` into one reused
//!   `Estimate` (no allocation per frame; `tests/no_alloc.rs` counts it). After the criterion
//!   runs, both paths are timed again in this process, interleaved, and the ratio is printed
//!   (`estimate_into` vs `estimate`).
//!
//! Run one group: `cargo bench -p radar-ogm-cfar --bench cfar -- frame`.

use std::time::Instant;

use criterion::{black_box, Criterion};
use nalgebra::Isometry3;
use ndarray::{Array2, Array3};
use radar_ogm::accumulate::{LogOddsAccumulator, LogOddsBounds};
use radar_ogm::warp::PolarWarper;
use radar_ogm::{Estimate, EstimatorInput, OccupancyEstimator, PolarGeometry, RdaCube};
use radar_ogm_cfar::oscfar::detect_2d_reference;
use radar_ogm_cfar::{CfarIsm, CfarIsmParams, OsCfar2d, OsCfar2dParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp1};

fn noise_map(rows: usize, cols: usize, seed: u64) -> Array2<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut m = Array2::from_shape_simple_fn((rows, cols), || {
        let v: f64 = Exp1.sample(&mut rng);
        v as f32
    });
    for _ in 0..300 {
        let (r, c) = (rng.gen_range(0..rows), rng.gen_range(0..cols));
        m[[r, c]] *= 100.0;
    }
    m
}

/// A RaDelft-sized cube: exponential noise power plus a ring of Doppler-peaked scatterers at
/// 15–25 m (one per column, so every column has a first hit to process).
fn cube(g: &PolarGeometry, seed: u64) -> RdaCube {
    let (nr, nd, na) = g.cube_shape();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut power = Array3::from_shape_simple_fn((nr, nd, na), || {
        let v: f64 = Exp1.sample(&mut rng);
        v as f32
    });
    for a in 0..na {
        let r = rng.gen_range(150..250);
        let d = rng.gen_range(0..nd);
        power[[r, d, a]] += 5000.0;
    }
    RdaCube::from_array(power.mapv(f32::sqrt), g).expect("finite")
}

fn bench(c: &mut Criterion) {
    let g = PolarGeometry::radelft();
    let (nr, na) = g.grid_shape();

    let map = noise_map(nr, na, 1);
    let mut det = OsCfar2d::new(OsCfar2dParams::default()).unwrap();
    let mut mask = Array2::from_elem((nr, na), false);
    c.bench_function("oscfar2d_radelft", |b| {
        b.iter(|| det.detect_into(black_box(map.view()), mask.view_mut()).unwrap())
    });

    let mut group = c.benchmark_group("reference");
    group.sample_size(10);
    group.bench_function("oscfar2d_reference_radelft", |b| {
        b.iter(|| detect_2d_reference(&OsCfar2dParams::default(), black_box(map.view())).unwrap())
    });
    group.finish();
    cfar_reference_ratio(&map, &mut det);

    let warper = PolarWarper::new(&g);
    let grid = noise_map(nr, na, 3);
    let mut out = Array2::zeros((nr, na));
    let t = Isometry3::new(nalgebra::Vector3::new(0.8, 0.1, 0.0), nalgebra::Vector3::new(0.0, 0.0, 0.02));
    c.bench_function("warp_radelft", |b| {
        b.iter(|| warper.warp_into(black_box(grid.view()), &t, 0.0, out.view_mut()).unwrap())
    });

    let mut acc = LogOddsAccumulator::new(&g, 25, LogOddsBounds::default()).unwrap();
    for i in 0..25 {
        let pose = Isometry3::translation(0.5 * i as f64, 0.0, 0.0);
        acc.push(grid.view(), &pose, i as f64 * 0.1).unwrap();
    }
    c.bench_function("accumulate25_radelft", |b| b.iter(|| acc.accumulate_into(out.view_mut()).unwrap()));

    let cubes = [cube(&g, 4), cube(&g, 5)];
    let input = |frame: usize| {
        let t = frame as f64 * 0.1;
        let pose = Isometry3::translation(0.6 * frame as f64, 0.0, 0.0);
        EstimatorInput::new(&cubes[frame % 2], t).with_pose(pose)
    };
    let mut est = CfarIsm::new(CfarIsmParams::default(), &g).unwrap();
    let mut frame = 0usize;
    let mut out = Estimate::empty(&g);
    for _ in 0..25 {
        est.estimate_into(&input(frame), &mut out).unwrap();
        frame += 1;
    }
    assert_eq!(est.frames_stored(), 25);
    let mut group = c.benchmark_group("frame");
    group.sample_size(20);
    group.bench_function("frame_step_radelft", |b| {
        b.iter(|| {
            frame += 1;
            black_box(est.estimate(&input(frame)).unwrap())
        })
    });
    group.bench_function("frame_step_into_radelft", |b| {
        b.iter(|| {
            frame += 1;
            est.estimate_into(&input(frame), &mut out).unwrap();
            black_box(&out);
        })
    });
    group.finish();
    c.final_summary();

    // Same-process ratio: the two paths interleaved (so drift in machine load hits both), the
    // median of per-round means.
    let rounds = 7;
    let per_round = 5;
    let (mut alloc_ms, mut into_ms) = (Vec::new(), Vec::new());
    for _ in 0..rounds {
        let start = Instant::now();
        for _ in 0..per_round {
            frame += 1;
            black_box(est.estimate(&input(frame)).unwrap());
        }
        alloc_ms.push(start.elapsed().as_secs_f64() * 1e3 / per_round as f64);
        let start = Instant::now();
        for _ in 0..per_round {
            frame += 1;
            est.estimate_into(&input(frame), &mut out).unwrap();
            black_box(&out);
        }
        into_ms.push(start.elapsed().as_secs_f64() * 1e3 / per_round as f64);
    }
    let (a, i) = (median(&mut alloc_ms), median(&mut into_ms));
    println!(
        "radelft frame step, K = 25: estimate {a:.2} ms, estimate_into {i:.2} ms → estimate_into / estimate = {:.3} \
         ({rounds} interleaved rounds of {per_round} frames, medians)",
        i / a
    );
}

/// The fast 2-D OS-CFAR against the sort-per-cell reference on the same map, interleaved
/// (3 rounds: one reference call, then the median of 5 fast calls), printing both medians and
/// the ratio. The masks must be identical.
fn cfar_reference_ratio(map: &Array2<f32>, det: &mut OsCfar2d) {
    let params = OsCfar2dParams::default();
    let mut mask = Array2::from_elem(map.dim(), false);
    let (mut reference_ms, mut fast_ms) = (Vec::new(), Vec::new());
    for _ in 0..3 {
        let start = Instant::now();
        let reference = detect_2d_reference(&params, black_box(map.view())).unwrap();
        reference_ms.push(start.elapsed().as_secs_f64() * 1e3);
        let mut round = Vec::new();
        for _ in 0..5 {
            let start = Instant::now();
            det.detect_into(black_box(map.view()), mask.view_mut()).unwrap();
            round.push(start.elapsed().as_secs_f64() * 1e3);
        }
        fast_ms.push(median(&mut round));
        assert_eq!(mask, reference, "fast and reference OS-CFAR masks differ");
    }
    let (r, f) = (median(&mut reference_ms), median(&mut fast_ms));
    println!(
        "2-D OS-CFAR on the same {}×{} map: reference {r:.1} ms, fast {f:.2} ms → fast is {:.0}× faster \
         (3 interleaved rounds, medians; masks identical)",
        map.nrows(),
        map.ncols(),
        r / f
    );
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
}
