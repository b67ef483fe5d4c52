//! Patchwork++ port: agreement with pypatchworkpp 1.4.1 on the six KITTI scans, and the
//! segmenter contract.
//!
//! The agreement test needs the KITTI scans (`../shared/data/kitti` beside the repository, or
//! any ancestor's `shared/data/kitti`, or `RADAR_OGM_KITTI_DIR`) and a Python with
//! `pypatchworkpp` (`RADAR_OGM_PYTHON`, then `.venv/bin/python`, then `python3`). Without
//! either it fails in CI (`CI=true`, as `scripts/test-all.sh` sets) and skips loudly outside it
//! (`radar_ogm::testkit::prerequisite_missing`). With both it holds what the READMEs claim:
//! measured 100 % per-point agreement on five of the six scans and 99.981 % on the sixth, in
//! both modes; the test requires every scan ≥ 99.95 % (at most 2.6× the measured 0.019 %
//! disagreement) and at least five scans at exactly 100 %.

use std::path::{Path, PathBuf};
use std::process::Command;

use radar_ogm::labels::io::read_lidar_scan;
use radar_ogm::{GroundSegmenter, PointCloud};
use radar_ogm_patchwork::{Patchwork, PatchworkMode, PatchworkParams};

/// Per-scan floor: measured worst 99.981 % (0.019 % of the points differ); 0.05 % may.
const MIN_AGREEMENT: f64 = 0.9995;
/// Scans (of six) whose masks must agree on every point, per mode: measured five.
const MIN_EXACT_SCANS: usize = 5;

fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn kitti_dir() -> Option<PathBuf> {
    if let Ok(d) = std::env::var("RADAR_OGM_KITTI_DIR") {
        return Some(PathBuf::from(d));
    }
    repo_root().ancestors().map(|a| a.join("shared/data/kitti")).find(|p| p.is_dir())
}

/// The KITTI scans, or `None` after [`prerequisite_missing`](radar_ogm::testkit::prerequisite_missing)
/// said why (a failure in CI).
fn kitti_scans_or_skip(test: &str) -> Option<Vec<PathBuf>> {
    let scans = kitti_scans();
    if scans.is_none() {
        radar_ogm::testkit::prerequisite_missing(
            test,
            "the KITTI scans were not found (../shared/data/kitti beside the repository or RADAR_OGM_KITTI_DIR)",
        );
    }
    scans
}

fn kitti_scans() -> Option<Vec<PathBuf>> {
    let dir = kitti_dir()?;
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "bin"))
        .collect();
    v.sort();
    (!v.is_empty()).then_some(v)
}

fn python() -> PathBuf {
    if let Ok(p) = std::env::var("RADAR_OGM_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = repo_root().join(".venv/bin/python");
    if venv.exists() {
        return venv;
    }
    PathBuf::from("python3")
}

fn agreement(a: &[bool], b: &[bool]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).filter(|(x, y)| x == y).count() as f64 / a.len() as f64
}

fn read_mask(path: &Path) -> Vec<bool> {
    let arr: ndarray::Array1<bool> = radar_ogm::npy::read(path).unwrap();
    arr.to_vec()
}

#[test]
fn agrees_with_pypatchworkpp_on_kitti() {
    const TEST: &str = "agrees_with_pypatchworkpp_on_kitti";
    let Some(scans) = kitti_scans_or_skip(TEST) else { return };
    let py = python();
    let probe = Command::new(&py).args(["-c", "import numpy, pypatchworkpp"]).output();
    match probe {
        Ok(o) if o.status.success() => {}
        Ok(o) => {
            let why = format!(
                "`import numpy, pypatchworkpp` failed with {}: {}",
                py.display(),
                String::from_utf8_lossy(&o.stderr).trim()
            );
            radar_ogm::testkit::prerequisite_missing(TEST, &why);
            return;
        }
        Err(e) => {
            radar_ogm::testkit::prerequisite_missing(TEST, &format!("cannot run {}: {e}", py.display()));
            return;
        }
    }
    let tmp = tempfile::tempdir().unwrap();
    let out = Command::new(&py)
        .arg(repo_root().join("scripts/patchwork_agreement.py"))
        .arg("--data")
        .arg(scans[0].parent().unwrap())
        .arg("--write-reference")
        .arg(tmp.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "reference script failed: {}", String::from_utf8_lossy(&out.stderr));

    assert_eq!(scans.len(), 6, "the six KITTI scans of the claim, found {scans:?}");
    let mut failures = Vec::new();
    for mode in [PatchworkMode::PerSweep, PatchworkMode::Sequential] {
        let mut exact = 0;
        let mut pw = Patchwork::new(PatchworkParams::with_sensor_height(1.723), mode).unwrap();
        let sub = if mode == PatchworkMode::PerSweep { "fresh" } else { "sequential" };
        let mut mask = Vec::new();
        for scan in &scans {
            let s = read_lidar_scan(scan).unwrap();
            pw.segment_into(&s.points, s.has_intensity, &mut mask).unwrap();
            let stem = scan.file_stem().unwrap().to_str().unwrap();
            let reference = read_mask(&tmp.path().join(sub).join(format!("{stem}.npy")));
            let a = agreement(&mask, &reference);
            println!("{sub:10} {stem}: {:.3} % agreement ({} points)", 100.0 * a, mask.len());
            // The target is fresh mode; sequential is held to the same bar because it met it.
            if a < MIN_AGREEMENT {
                failures.push(format!("{sub} {stem}: {:.3} % < {} %", 100.0 * a, 100.0 * MIN_AGREEMENT));
            }
            exact += usize::from(mask == reference);
        }
        println!("{sub}: {exact} of {} scans agree on every point", scans.len());
        if exact < MIN_EXACT_SCANS {
            failures.push(format!("{sub}: {exact} scans agree exactly, the READMEs claim {MIN_EXACT_SCANS}"));
        }
    }
    assert!(failures.is_empty(), "agreement below the claimed figures: {failures:?}");
}

#[test]
fn reset_then_segment_equals_a_fresh_segmenter() {
    let Some(scans) = kitti_scans_or_skip("reset_then_segment_equals_a_fresh_segmenter") else { return };
    let s0 = PointCloud::new(read_lidar_scan(&scans[0]).unwrap().points).unwrap();
    let s1 = PointCloud::new(read_lidar_scan(&scans[1]).unwrap().points).unwrap();
    let mut seq = Patchwork::new(PatchworkParams::default(), PatchworkMode::Sequential).unwrap();
    let mut fresh = Patchwork::new(PatchworkParams::default(), PatchworkMode::PerSweep).unwrap();
    seq.segment(&s0).unwrap();
    let adapted = seq.adaptive_state().clone();
    assert_ne!(adapted.elevation_thr, vec![0.0; 4], "A-GLE adapted the thresholds");
    assert!((adapted.sensor_height - 1.72).abs() < 0.1, "self-estimated height {}", adapted.sensor_height);
    seq.reset();
    let a = seq.segment(&s1).unwrap();
    let b = fresh.segment(&s1).unwrap();
    assert_eq!(a, b);
    // Ground points lie low: the mean ground z is near −sensor height on KITTI.
    let g: Vec<f32> = a.ground_indices().iter().map(|&i| s1.points[i][2]).collect();
    let mean = g.iter().sum::<f32>() / g.len() as f32;
    assert!((mean + 1.73).abs() < 0.15, "mean ground z {mean}");
}

#[test]
fn segmenter_is_object_safe_and_handles_edge_cases() {
    let mut seg: Box<dyn GroundSegmenter> = Box::new(Patchwork::with_defaults());
    assert!(seg.segment(&PointCloud::default()).unwrap().is_ground.is_empty());
    // All points inside min_range: every one non-ground.
    let near = PointCloud::from_xyz(&[[1.0, 0.0, -1.7], [0.5, 0.5, -1.7]]).unwrap();
    assert_eq!(seg.segment(&near).unwrap().is_ground, vec![false, false]);
    // A NaN smuggled past PointCloud::new is a typed error, not a panic.
    let bad = PointCloud { points: vec![[1.0, 2.0, f32::NAN, 0.0]] };
    assert!(matches!(seg.segment(&bad), Err(radar_ogm::Error::NonFinite { .. })));
}
