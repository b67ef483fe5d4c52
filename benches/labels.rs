//! The whole label pipeline (Patchwork++, radar frame, crop, ground plane, height filter,
//! projection, obstacle map, first return) on a synthetic 128-beam sweep of ~230 k points on
//! the RaDelft grid. Target: ≤ 40 ms per sweep in release.

use criterion::{criterion_group, criterion_main, Criterion};
use radar_ogm::labels::{LabelParams, Labeler};
use radar_ogm::{PointCloud, PolarGeometry};
use radar_ogm_patchwork::Patchwork;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Axis-aligned box (min, max), LiDAR frame, m.
type Aabb = ([f32; 3], [f32; 3]);

fn ray_box(d: &[f32; 3], b: &Aabb) -> Option<f32> {
    let (mut t0, mut t1) = (0.0f32, f32::INFINITY);
    for ((&dk, &lo), &hi) in d.iter().zip(&b.0).zip(&b.1) {
        if dk.abs() < 1e-9 {
            if 0.0 < lo || 0.0 > hi {
                return None;
            }
            continue;
        }
        let (a, c) = (lo / dk, hi / dk);
        t0 = t0.max(a.min(c));
        t1 = t1.min(a.max(c));
    }
    (t0 <= t1 && t0 > 0.0).then_some(t0)
}

/// 128 beams (−25°…+15°) × 1800 azimuth steps, ray cast onto a road 1.8 m below the sensor,
/// building fronts 14 m either side, and a few parked cars; 1 cm range noise, seeded.
fn sweep_128() -> PointCloud {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut boxes: Vec<Aabb> =
        vec![([-100.0, 14.0, -1.8], [100.0, 30.0, 8.0]), ([-100.0, -30.0, -1.8], [100.0, -14.0, 8.0])];
    for k in 0..12 {
        let x = -50.0 + k as f32 * 9.0;
        let y = if k % 2 == 0 { 5.0 } else { -7.0 };
        boxes.push(([x, y, -1.8], [x + 4.5, y + 1.8, -0.3]));
    }
    let mut pts = Vec::with_capacity(230_400);
    for beam in 0..128 {
        let el = (-25.0f32 + beam as f32 * 40.0 / 127.0).to_radians();
        for step in 0..1800 {
            let az = (step as f32 * 0.2).to_radians();
            let d = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
            let mut t = if d[2] < 0.0 { 1.8 / -d[2] } else { f32::INFINITY };
            for b in &boxes {
                if let Some(tb) = ray_box(&d, b) {
                    t = t.min(tb);
                }
            }
            if t < 120.0 {
                let t = t + rng.gen_range(-0.01..0.01);
                pts.push([t * d[0], t * d[1], t * d[2], rng.gen_range(0.0..0.9)]);
            }
        }
    }
    PointCloud::new(pts).unwrap_or_else(|e| panic!("{e}"))
}

fn bench(c: &mut Criterion) {
    let cloud = sweep_128();
    let geometry = PolarGeometry::radelft();
    let mut labeler = Labeler::new(LabelParams::default(), geometry, Box::new(Patchwork::with_defaults()))
        .unwrap_or_else(|e| panic!("{e}"));
    let mut group = c.benchmark_group("labels");
    group.bench_function(format!("sweep_128beam_{}k_points", cloud.len() / 1000), |b| {
        b.iter(|| labeler.label_sweep(&cloud).unwrap_or_else(|e| panic!("{e}")).first_return)
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
