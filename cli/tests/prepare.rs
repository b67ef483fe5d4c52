//! `radar-ogm prepare --radelft` on a fixture scene in the RaDelft layout (written here: MATLAB
//! v5 compressed cubes, LiDAR sweeps, an odometry topic), then `compare` and `estimate` on its
//! output, end to end; `--shard` splits scenes deterministically.

use std::path::Path;
use std::process::Command;

use radar_ogm::dataset::SceneReader;
use radar_ogm::FrameSource;

#[path = "../../plugins/radelft/tests/radelft/fixtures.rs"]
mod fixtures;

use fixtures::{code, geometry, good_spec, write_scene, T0};

fn radar_ogm(args: &[&str], paths: &[(&str, &Path)]) -> std::process::Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_radar-ogm"));
    c.args(args);
    for (flag, p) in paths {
        c.arg(flag).arg(p);
    }
    c.output().expect("run radar-ogm")
}

#[test]
fn prepare_then_compare_and_estimate_on_a_fixture_scene() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("RaDelft");
    let mut spec = good_spec(6);
    spec.lidar_ns[3] = T0 + 3 * 100_000_000 + 80_000_000; // frame 4: sweep 80 ms away → skipped
    write_scene(&root, 6, &geometry(), &spec);
    let data = tmp.path().join("DATA");
    let out = radar_ogm(&["prepare", "--sensor", "compact", "--quiet"], &[("--radelft", &root), ("--out", &data)]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("Scene6: 5 frames, skipped 1: lidar-offset 1"), "{stdout}");
    assert!(stdout.contains("frame 4: lidar-offset"), "{stdout}");

    let scene = data.join("scene_6");
    for f in ["scene.json", "cube_index.json", "timestamps.npy", "poses.npy", "first_return.npy", "valid_mask.npy"] {
        assert!(scene.join(f).is_file(), "{f}");
    }
    assert!(!scene.join("cubes.npy").exists(), "cubes are not copied");
    // Without a .mat reader the scene opens, but cube reads say what is needed.
    let plain = SceneReader::open(&scene).unwrap();
    assert_eq!(plain.len(), 5);
    assert!(plain.cube(0).unwrap_err().to_string().contains("radelft-mat-v7"));
    // Through the CLI's reader, frame 3 is devkit frame 5 and its cube reads back exactly.
    let mut reader = radar_ogm_cli::scene::open(&scene).unwrap();
    assert_eq!(reader.cube_index().unwrap().frames[3].source_frame, 5);
    assert_eq!(reader.cube(3).unwrap().view()[[2, 1, 7]], code(5, 2, 1, 7));
    let report = radar_ogm::testkit::check_source(&mut reader).unwrap_or_else(|e| panic!("{e}"));
    let _ = report;
    let labels = reader.first_returns().unwrap();
    assert_eq!(labels.len(), 5);
    let hits = (0..labels[0].azimuth_bins()).filter(|&a| !labels[0].is_no_hit(a)).count();
    assert!(hits > 0, "the fixture's wall 10 m ahead is labelled");
    let meta = reader.meta();
    assert_eq!(meta.provenance["skipped"][0]["kind"], "lidar-offset");
    let _ = reader.len_hint();

    let cmp = tmp.path().join("OUT");
    let out = radar_ogm(
        &["compare", "--test-scenes", "6", "--estimators", "cfar-ism,always-no-hit", "--no-pictures", "--quiet"],
        &[("--data", &data), ("--out", &cmp)],
    );
    assert!(out.status.success(), "{}\n{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cmp.join("report.json")).unwrap()).unwrap();
    let methods = report["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 2);
    for m in methods {
        assert_eq!(m["frames"], 5, "{m}");
    }
    let est = tmp.path().join("EST");
    let out = radar_ogm(&["estimate", "--estimator", "cfar-ism"], &[("--scene", &scene), ("--out", &est)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(est.join("first_return.npy").is_file());
}

#[test]
fn shards_split_the_scenes_deterministically() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("RaDelft");
    for n in [1, 2, 3] {
        write_scene(&root, n, &geometry(), &good_spec(1));
    }
    let all = radar_ogm_cli::cmd::prepare::list_scenes(&root).unwrap();
    let pick = |i| {
        radar_ogm_cli::cmd::prepare::select_scenes(&all, &[], Some((i, 2)))
            .unwrap()
            .into_iter()
            .map(|s| s.0)
            .collect::<Vec<_>>()
    };
    assert_eq!((pick(0), pick(1)), (vec![1, 3], vec![2]));
    assert!(radar_ogm_cli::cmd::prepare::parse_shard("2/2").is_err());
    assert!(radar_ogm_cli::cmd::prepare::select_scenes(&all, &[9], None).is_err());
    let data = tmp.path().join("DATA");
    let out = radar_ogm(
        &["prepare", "--sensor", "compact", "--quiet", "--shard", "1/2"],
        &[("--radelft", &root), ("--out", &data)],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        data.join("scene_2/scene.json").is_file() && !data.join("scene_1").exists() && !data.join("scene_3").exists()
    );
}
