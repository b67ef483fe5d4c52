//! Patchwork++ port per KITTI scan (fresh segmenter per sweep, default parameters).
//!
//! Compare with `scripts/patchwork_agreement.py`, which times pypatchworkpp 1.4.1 on the same
//! scans in one process and prints the port/pypatchworkpp ratio (target ≤ 1.2). Without the
//! KITTI scans (`../shared/data/kitti`, any ancestor's `shared/data/kitti`, or
//! `RADAR_OGM_KITTI_DIR`) the bench uses a synthetic 64-beam sweep instead.

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use radar_ogm::labels::io::read_lidar_scan;
use radar_ogm_patchwork::Patchwork;

fn kitti() -> Vec<(String, Vec<[f32; 4]>)> {
    let dir = std::env::var("RADAR_OGM_KITTI_DIR").map(PathBuf::from).ok().or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).ancestors().map(|a| a.join("shared/data/kitti")).find(|p| p.is_dir())
    });
    let Some(dir) = dir else { return Vec::new() };
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .map(|r| {
            r.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|e| e == "bin")).collect()
        })
        .unwrap_or_default();
    files.sort();
    files
        .iter()
        .filter_map(|p| Some((p.file_stem()?.to_string_lossy().into_owned(), read_lidar_scan(p).ok()?.points)))
        .collect()
}

fn synthetic() -> Vec<[f32; 4]> {
    let mut pts = Vec::new();
    for beam in 0..64 {
        let el = (-24.8f32 + beam as f32 * 0.42).to_radians();
        for step in 0..1900 {
            let az = (step as f32 * 360.0 / 1900.0).to_radians();
            let d = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
            let t_ground = if d[2] < 0.0 { 1.73 / -d[2] } else { f32::INFINITY };
            let t_wall = if d[1].abs() > 1e-3 { 12.0 / d[1].abs() } else { f32::INFINITY };
            let t = t_ground.min(t_wall);
            if t < 80.0 {
                pts.push([t * d[0], t * d[1], t * d[2], 0.4]);
            }
        }
    }
    pts
}

fn bench(c: &mut Criterion) {
    let mut scans = kitti();
    if scans.is_empty() {
        scans.push(("synthetic64".into(), synthetic()));
    }
    let mut group = c.benchmark_group("patchwork");
    let mut pw = Patchwork::with_defaults();
    let mut mask = Vec::new();
    for (name, pts) in &scans {
        group.bench_with_input(BenchmarkId::new("fresh", name), pts, |b, pts| {
            b.iter(|| {
                pw.segment_into(pts, true, &mut mask).unwrap_or_else(|e| panic!("{e}"));
                mask.len()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
