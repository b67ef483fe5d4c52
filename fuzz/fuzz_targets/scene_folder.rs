//! Fuzz target: a valid two-frame compact scene folder with one of its files replaced by
//! arbitrary bytes (byte 0 picks the file), read through `SceneReader` and every frame.
//!
//! Invariants: opening either fails with an error naming a file of the folder, or yields a
//! reader whose timestamps are finite and strictly increasing; every cube read is finite and
//! ≥ 0 or an error naming `cubes.npy`; LiDAR sweeps are finite; labels are in 0..=R.
#![no_main]

#[path = "common.rs"]
mod common;

use libfuzzer_sys::fuzz_target;
use nalgebra::Isometry3;
use radar_ogm::dataset::{write_labels, SceneMeta, SceneReader, SceneWriter};
use radar_ogm::{FirstReturn, LidarSweep, PointCloud, PolarGeometry, RdaCube, ValidMask};

const FILES: [&str; 7] = [
    "scene.json",
    "cubes.npy",
    "timestamps.npy",
    "poses.npy",
    "first_return.npy",
    "valid_mask.npy",
    "lidar/000001.npy",
];

fn valid_scene(dir: &std::path::Path) {
    let g = PolarGeometry::compact();
    let mut w = SceneWriter::create(dir, SceneMeta::new("fuzz", g.clone(), 2)).expect("scene writer");
    let cube = RdaCube::zeros(&g);
    for t in 0..2 {
        w.push_frame(&cube, 0.1 * t as f64, &Isometry3::translation(t as f64, 0.0, 0.0)).expect("push");
        let cloud = PointCloud::new(vec![[5.0, 0.0, -1.0, 0.1], [6.0, 1.0, 0.5, 0.2]]).expect("cloud");
        w.push_lidar(t, &LidarSweep { timestamp: 0.1 * t as f64, cloud }).expect("lidar");
    }
    w.finish().expect("finish");
    let fr = vec![FirstReturn::all_no_hit(g.azimuth_bins(), g.range_bins()); 2];
    write_labels(dir, &fr, &ValidMask::from_geometry(&g)).expect("labels");
}

fuzz_target!(|data: &[u8]| {
    let Some((&pick, body)) = data.split_first() else { return };
    let dir = common::scratch().join("scene");
    let _ = std::fs::remove_dir_all(&dir);
    valid_scene(&dir);
    let file = FILES[pick as usize % FILES.len()];
    std::fs::write(dir.join(file), body).expect("replace file");
    let reader = match SceneReader::open(&dir) {
        Ok(r) => r,
        Err(e) => {
            let m = e.to_string();
            assert!(FILES.iter().any(|f| m.contains(f.rsplit('/').next().unwrap_or(f))), "error names no file: {m}");
            return;
        }
    };
    assert!(reader.timestamps().iter().all(|t| t.is_finite()));
    assert!(reader.timestamps().windows(2).all(|w| w[0] < w[1]));
    let r = reader.meta().geometry.range_bins();
    for t in 0..reader.len() {
        match reader.cube(t) {
            Ok(c) => assert!(c.as_slice().iter().all(|v| v.is_finite() && *v >= 0.0)),
            Err(e) => common::assert_names(&e.to_string(), &dir.join("cubes.npy")),
        }
        if let Ok(Some(sweep)) = reader.lidar(t) {
            assert!(sweep.cloud.points.iter().all(|p| p.iter().all(|v| v.is_finite())));
        }
    }
    if let Ok(labels) = reader.first_returns() {
        assert!(labels.iter().all(|f| f.bins().iter().all(|&b| b <= r)));
    }
});
