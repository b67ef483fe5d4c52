//! Cube-level radar synthesis speed on street-scene-like scatterer sets.
//!
//! `cargo bench -p radar-ogm-sim --bench radar -- --sample-size 10`
//!
//! Scenes (see `street_scene`): a radar 0.8 m above the road, ego at 10 m/s, road clutter
//! (σ0 ≈ −30 dB patches, denser near the sensor), two facades 8 m left and right (diffuse
//! patches plus a few specular flashes), parked cars along both kerbs, poles every 10 m and two
//! moving cars of 30 centres each. Counts: 500 and 2 000 scatterers on `compact`, 2 000 and
//! 10 000 on `radelft`; the `empty` cases time the noise alone (the baseline every frame pays).

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use radar_ogm::cube::RdaCube;
use radar_ogm::geometry::SensorConfig;
use radar_ogm_sim::radar::{RadarModel, RadarModelParams};
use radar_ogm_sim::scatterer::{Scatterer, ScattererKind};

fn street_scene(count: usize, seed: u64) -> Vec<Scatterer> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let ego = Vector3::new(10.0, 0.0, 0.0);
    let height = -0.8;
    let mut out = Vec::with_capacity(count);
    let db = |x: f64| 10f64.powf(x / 10.0);
    let push = |out: &mut Vec<Scatterer>, p: Vector3<f64>, v: Vector3<f64>, rcs: f64, kind, rng: &mut ChaCha8Rng| {
        out.push(Scatterer {
            position: p,
            velocity: v - ego,
            rcs_m2: rcs,
            phase_rad: rng.gen::<f64>() * std::f64::consts::TAU,
            kind,
        })
    };
    // Shares of the scene: 45 % road, 35 % facades, 12 % parked cars, 3 % poles, 5 % movers.
    let n_road = count * 45 / 100;
    let n_wall = count * 35 / 100;
    let n_parked = count * 12 / 100;
    let n_pole = count * 3 / 100;
    let n_move = count - n_road - n_wall - n_parked - n_pole;
    for _ in 0..n_road {
        // Density ∝ 1/R: range log-uniform over 1.5…50 m.
        let r = 1.5 * (50.0f64 / 1.5).powf(rng.gen::<f64>());
        let az = rng.gen_range(-1.2..1.2f64);
        let p = Vector3::new(r * az.cos(), r * az.sin(), height);
        push(&mut out, p, Vector3::zeros(), db(-30.0) * rng.gen_range(0.05..0.2), ScattererKind::Ground, &mut rng);
    }
    for i in 0..n_wall {
        let side = if i % 2 == 0 { 8.0 } else { -8.0 };
        let p = Vector3::new(rng.gen_range(2.0..50.0), side, rng.gen_range(height..4.0));
        let rcs = if rng.gen::<f64>() < 0.02 { db(10.0) } else { db(-15.0) * rng.gen_range(0.05..0.5) };
        push(&mut out, p, Vector3::zeros(), rcs, ScattererKind::Static, &mut rng);
    }
    for i in 0..n_parked {
        let side = if i % 2 == 0 { 3.5 } else { -3.5 };
        let p = Vector3::new(rng.gen_range(3.0..50.0), side + rng.gen_range(-0.9..0.9), rng.gen_range(height..0.7));
        push(&mut out, p, Vector3::zeros(), db(rng.gen_range(-10.0..5.0)), ScattererKind::Static, &mut rng);
    }
    for i in 0..n_pole {
        let side = if i % 2 == 0 { 6.0 } else { -6.0 };
        let p = Vector3::new(5.0 + 10.0 * (i / 2) as f64 % 45.0, side, rng.gen_range(height..3.0));
        push(&mut out, p, Vector3::zeros(), db(5.0), ScattererKind::Static, &mut rng);
    }
    for i in 0..n_move {
        // Oncoming car at y = −1.8, 25 m; lead car at 15 m driving 8 m/s.
        let (centre, v) = if i % 2 == 0 {
            (Vector3::new(25.0, -1.8, 0.0), Vector3::new(-12.0, 0.0, 0.0))
        } else {
            (Vector3::new(15.0, 0.0, 0.0), Vector3::new(8.0, 0.0, 0.0))
        };
        let p = centre + Vector3::new(rng.gen_range(-2.2..2.2), rng.gen_range(-0.9..0.9), rng.gen_range(height..0.7));
        push(&mut out, p, v, db(rng.gen_range(-10.0..8.0)), ScattererKind::Actor, &mut rng);
    }
    out
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("radar_cube");
    for (sensor, counts) in
        [(SensorConfig::compact(), [0usize, 500, 2000]), (SensorConfig::radelft(), [0, 2000, 10000])]
    {
        let name = sensor.name.clone();
        let mut model = RadarModel::new(sensor, RadarModelParams::default()).expect("valid model");
        let mut cube = RdaCube::zeros(model.geometry());
        for count in counts {
            let scene = street_scene(count, 1);
            let mut rng = ChaCha8Rng::seed_from_u64(2);
            let label = if count == 0 { format!("{name}/empty") } else { format!("{name}/{count}") };
            group.bench_function(label, |b| {
                b.iter(|| model.synthesize_cube(&scene, &mut rng, &mut cube).expect("synthesis"));
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
