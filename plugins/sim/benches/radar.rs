//! Cube-level radar synthesis speed on street-scene-like scatterer sets.
//!
//! `cargo bench -p radar-ogm-sim --bench radar -- --sample-size 10`
//!
//! Scenes (see `street_scene`): a radar 0.8 m above the road, ego at 10 m/s, road clutter
//! (σ0 ≈ −30 dB patches, denser near the sensor), two facades 8 m left and right (diffuse
//! patches plus a few specular flashes), parked cars along both kerbs, poles every 10 m and two
//! moving cars. Counts: 500, 2 000 and 10 000 scatterers on `compact`, 2 000 and 10 000 on
//! `radelft` (the world side's presets give 4 700–11 700 per frame, 80–98 % weak road
//! clutter); the `empty` cases time the noise alone (the baseline every frame pays).
//!
//! Realistic frames: `simulator_frame` is frame 10 of the default `SimSource` preset (its real
//! scatterer list, ≈ 5 200 scatterers, ≈ 78 % ground); the line printed before it gives
//! frames/s over frames 10, 20 and 30 with weak-scatterer aggregation (the default) and with
//! every scatterer painted exactly, interleaved in the same process. `*_exact` cases time the
//! same frame without aggregation (the before/after comparison; targets: ≥ 50 frames/s compact,
//! ≥ 2 frames/s radelft).

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use radar_ogm::cube::RdaCube;
use radar_ogm::geometry::SensorConfig;
use radar_ogm_sim::radar::{RadarModel, RadarModelParams, SensorErrors};
use radar_ogm_sim::scatterer::{Scatterer, ScattererKind};
use radar_ogm_sim::{SimConfig, SimSource};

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

/// Scatterer lists of real simulator frames (frames 10, 20 and 30 of the default preset; frame 0 is empty) for a
/// geometry, with their share of weak (ground) scatterers.
fn simulator_frames(geometry: &str) -> Vec<Vec<Scatterer>> {
    let config = SimConfig { geometry: geometry.into(), ..Default::default() };
    let mut source = SimSource::new(config).expect("simulator");
    [10usize, 20, 30].iter().map(|&k| source.scatterers_at(k).to_vec()).collect()
}

/// Frames per second of `a` and `b` over `frames` (median of 9 passes each, the passes of the two
/// models interleaved so that both see the same machine load), printed beside criterion.
fn frames_per_second(
    a: &mut RadarModel,
    b: &mut RadarModel,
    frames: &[Vec<Scatterer>],
    cube: &mut RdaCube,
) -> (f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut pass = |model: &mut RadarModel| {
        let t = std::time::Instant::now();
        for f in frames {
            model.synthesize_cube(f, &mut rng, cube).expect("synthesis");
        }
        t.elapsed().as_secs_f64() / frames.len() as f64
    };
    let (mut ta, mut tb) = (Vec::new(), Vec::new());
    for _ in 0..9 {
        ta.push(pass(a));
        tb.push(pass(b));
    }
    ta.sort_by(f64::total_cmp);
    tb.sort_by(f64::total_cmp);
    (1.0 / ta[4], 1.0 / tb[4])
}

/// Default parameters without weak-scatterer aggregation (every scatterer painted exactly).
fn exact_params() -> RadarModelParams {
    RadarModelParams { weak_aggregation_threshold: 0.0, ..Default::default() }
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("radar_cube");
    // Real simulator frames: the target case (≥ 50 frames/s compact, ≥ 2 radelft).
    for geometry in ["compact", "radelft"] {
        let frames = simulator_frames(geometry);
        let sensor = SensorConfig::by_name(geometry).expect("sensor");
        let mut model = RadarModel::new(sensor, RadarModelParams::default()).expect("valid model");
        let mut cube = RdaCube::zeros(model.geometry());
        let counts: Vec<usize> = frames.iter().map(Vec::len).collect();
        let weak: Vec<usize> =
            frames.iter().map(|f| f.iter().filter(|s| s.kind == ScattererKind::Ground).count()).collect();
        // Baseline in the same process: every scatterer painted exactly (no aggregation).
        let mut exact = RadarModel::new(model.sensor().clone(), exact_params()).expect("valid model");
        let (fps, fps_exact) = frames_per_second(&mut model, &mut exact, &frames, &mut cube);
        println!(
            "{geometry} simulator frames: {counts:?} scatterers ({weak:?} ground): {fps:.1} frames/s \
             (exact painting: {fps_exact:.1} frames/s, ratio {:.2})",
            fps / fps_exact
        );
        if geometry == "radelft" {
            // The channel-error term of radelft's closed-form azimuth (`AzimuthError`) against
            // the same model without channel errors (the cost of radelft frames before the
            // term existed), interleaved in the same process.
            let no_errors = RadarModelParams {
                errors: SensorErrors {
                    channel_phase_deg_rms: 0.0,
                    channel_amplitude_db_rms: 0.0,
                    ..Default::default()
                },
                ..Default::default()
            };
            let mut plain = RadarModel::new(model.sensor().clone(), no_errors).expect("valid model");
            let (fps, fps_plain) = frames_per_second(&mut model, &mut plain, &frames, &mut cube);
            println!(
                "radelft simulator frames: {fps:.1} frames/s with channel errors, {fps_plain:.1} without \
                 (ratio {:.2})",
                fps / fps_plain
            );
        }
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        group.bench_function(format!("{geometry}/simulator_frame"), |b| {
            b.iter(|| model.synthesize_cube(&frames[0], &mut rng, &mut cube).expect("synthesis"));
        });
        group.bench_function(format!("{geometry}/simulator_frame_exact"), |b| {
            b.iter(|| exact.synthesize_cube(&frames[0], &mut rng, &mut cube).expect("synthesis"));
        });
    }
    for (sensor, counts) in
        [(SensorConfig::compact(), [0usize, 500, 2000, 10000]), (SensorConfig::radelft(), [0, 2000, 10000, 0])]
    {
        let name = sensor.name.clone();
        let mut model = RadarModel::new(sensor, RadarModelParams::default()).expect("valid model");
        let mut cube = RdaCube::zeros(model.geometry());
        for (k, count) in counts.into_iter().enumerate() {
            if k > 0 && count == 0 {
                continue; // padding of the fixed-size case list
            }
            let scene = street_scene(count, 1);
            let mut rng = ChaCha8Rng::seed_from_u64(2);
            let label = if count == 0 { format!("{name}/empty") } else { format!("{name}/{count}") };
            group.bench_function(label.clone(), |b| {
                b.iter(|| model.synthesize_cube(&scene, &mut rng, &mut cube).expect("synthesis"));
            });
            if count == 10000 && name == "compact" {
                // The same frame painted exactly, for the before/after comparison.
                let mut exact = RadarModel::new(model.sensor().clone(), exact_params()).expect("valid model");
                group.bench_function(format!("{label}_exact"), |b| {
                    b.iter(|| exact.synthesize_cube(&scene, &mut rng, &mut cube).expect("synthesis"));
                });
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
