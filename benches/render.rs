//! Soft + hard polar rendering on the `radelft` grid (A = 240, R = 500) against naive per-cell
//! reference loops (DESIGN.md §7 reference ladder).
//!
//! The naive soft renderer evaluates eqs. 3.31–3.33 literally for every cell (an O(R) sum per
//! cell, O(R²·A) per frame); the naive hard renderer compares every cell with its column's first
//! return through `Array2` indexing in column-major traversal. After the criterion groups the
//! bench times both in this process and prints the speed-up ratios.
//!
//! Run: `cargo bench -p radar-ogm --bench render -- --sample-size 10`.

use std::hint::black_box;
use std::time::Instant;

use criterion::Criterion;
use ndarray::Array2;
use radar_ogm::render::{render_hard_into, render_soft_into};
use radar_ogm::{CellState, FirstReturn, FirstReturnDistribution, PolarGeometry, SoftGrid, ThreeStateGrid};

fn inputs() -> (FirstReturnDistribution, FirstReturn) {
    let g = PolarGeometry::radelft();
    let (r, a) = g.grid_shape();
    // Deterministic smooth logits: a peak per column at a column-dependent range.
    let logits = Array2::from_shape_fn((a, r + 1), |(col, k)| {
        let peak = 50.0 + 400.0 * (col as f32 / a as f32);
        -0.5 * ((k as f32 - peak) / 6.0).powi(2) + 0.01 * ((col * 7 + k * 13) % 17) as f32
    });
    let dist = FirstReturnDistribution::from_logits(logits.view()).expect("finite logits");
    let fr = dist.argmax();
    (dist, fr)
}

fn naive_soft(dist: &FirstReturnDistribution, out: &mut SoftGrid) {
    let p = dist.probabilities();
    let r = dist.range_bins();
    for a in 0..dist.azimuth_bins() {
        for row in 0..r {
            let unknown: f64 = (0..row).map(|k| p[[a, k]]).sum();
            let upto: f64 = (0..=row).map(|k| p[[a, k]]).sum();
            out.occupied[[row, a]] = p[[a, row]] as f32;
            out.unknown[[row, a]] = unknown as f32;
            out.free[[row, a]] = (1.0 - upto) as f32;
        }
    }
}

fn naive_hard(fr: &FirstReturn, out: &mut ThreeStateGrid) {
    for a in 0..fr.azimuth_bins() {
        let t = fr.bins()[a];
        for row in 0..fr.range_bins() {
            out.cells[[row, a]] = if row < t {
                CellState::Free
            } else if row == t {
                CellState::Occupied
            } else {
                CellState::Unknown
            };
        }
    }
}

fn time_per_call(iterations: u32, mut f: impl FnMut()) -> f64 {
    f();
    let start = Instant::now();
    for _ in 0..iterations {
        f();
    }
    start.elapsed().as_secs_f64() / iterations as f64
}

fn main() {
    let (dist, fr) = inputs();
    let (r, a) = (dist.range_bins(), dist.azimuth_bins());
    let mut soft = SoftGrid::zeros(r, a);
    let mut hard = ThreeStateGrid::filled(r, a, CellState::Unknown);

    let mut c = Criterion::default().configure_from_args();
    {
        let mut group = c.benchmark_group("polar_render_radelft");
        group.bench_function("soft", |b| b.iter(|| render_soft_into(black_box(&dist), &mut soft).unwrap()));
        group.bench_function("soft_naive", |b| b.iter(|| naive_soft(black_box(&dist), &mut soft)));
        group.bench_function("hard", |b| b.iter(|| render_hard_into(black_box(&fr), &mut hard).unwrap()));
        group.bench_function("hard_naive", |b| b.iter(|| naive_hard(black_box(&fr), &mut hard)));
        group.finish();
    }
    c.final_summary();

    // Same-process ratios (and a check that fast and naive agree).
    let mut reference = SoftGrid::zeros(r, a);
    naive_soft(&dist, &mut reference);
    render_soft_into(&dist, &mut soft).unwrap();
    let max_diff = soft
        .free
        .iter()
        .zip(&reference.free)
        .chain(soft.unknown.iter().zip(&reference.unknown))
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f32, f32::max);
    let soft_fast = time_per_call(200, || render_soft_into(black_box(&dist), &mut soft).unwrap());
    let soft_naive = time_per_call(3, || naive_soft(black_box(&dist), &mut reference));
    let hard_fast = time_per_call(500, || render_hard_into(black_box(&fr), &mut hard).unwrap());
    let hard_naive = time_per_call(100, || naive_hard(black_box(&fr), &mut hard));
    println!(
        "radelft {a}×{r}: soft {:.3} ms vs naive {:.3} ms → {:.1}× (max |Δ| {max_diff:.1e})",
        soft_fast * 1e3,
        soft_naive * 1e3,
        soft_naive / soft_fast
    );
    println!(
        "radelft {a}×{r}: hard {:.3} ms vs naive {:.3} ms → {:.1}×",
        hard_fast * 1e3,
        hard_naive * 1e3,
        hard_naive / hard_fast
    );
}
