//! Full 128-beam LiDAR sweeps (128 × 1800 = 230 400 rays, rayon over columns) on three presets.
//! Target: ≥ 10 sweeps/s in release on 2 cores. Run:
//! `cargo bench -p radar-ogm-sim --bench lidar -- --sample-size 10`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

use radar_ogm_sim::config::Mount;
use radar_ogm_sim::ego::pose_on_route;
use radar_ogm_sim::lidar::{BeamModel, EgoBody, Lidar, LidarParams};
use radar_ogm_sim::scene::presets::{generate, SceneParams};
use radar_ogm_sim::scene::Preset;

fn sweeps(c: &mut Criterion) {
    let mut group = c.benchmark_group("lidar_sweep");
    group.throughput(Throughput::Elements(128 * 1800));
    for preset in [Preset::UrbanCanyon, Preset::SuburbanTrees, Preset::OpenRoad] {
        let scene = generate(preset, 1, &SceneParams { route_length_m: 600.0, ..SceneParams::default() }).unwrap();
        let snap = scene.snapshot(3.0);
        let pose = pose_on_route(&scene.ego_route, &scene.terrain, 100.0);
        let mount = Mount { position_m: [1.3, 0.0, 1.85], yaw_deg: 7.0 };
        let ext = mount.isometry();
        let mut lidar =
            Lidar::new(LidarParams::default(), BeamModel::ruby_plus(), EgoBody::rig(&ext.translation.vector)).unwrap();
        let caster = snap.caster(&scene.terrain);
        let mut seed = 0u64;
        group.bench_function(preset.name(), |b| {
            b.iter(|| {
                seed += 1;
                lidar.sweep(&caster, &pose, &ext, seed);
                lidar.points().len()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, sweeps);
criterion_main!(benches);
