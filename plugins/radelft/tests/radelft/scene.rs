//! A scene as a FrameSource: synchronisation limits, skips with reasons, conformance.

use radar_ogm::testkit::check_source;
use radar_ogm::FrameSource;
use radar_ogm_radelft::scene::{RadarSkip, RadelftParams, RadelftScene};
use radar_ogm_radelft::{lidar, odometry, RadelftError};

use crate::fixtures::{code, geometry, good_spec, write_scene, T0};

fn open(dir: &std::path::Path) -> RadelftScene {
    RadelftScene::open_with_geometry(dir, geometry(), &RadelftParams::default()).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn a_good_scene_passes_check_source_and_reads_back() {
    let root = tempfile::tempdir().unwrap();
    let dir = write_scene(root.path(), 1, &geometry(), &good_spec(4));
    let mut scene = open(&dir);
    assert!(scene.skipped().is_empty(), "{:?}", scene.skipped());
    assert_eq!(scene.frame_numbers(), vec![1, 2, 3, 4]);
    let report = check_source(&mut scene).unwrap_or_else(|e| panic!("{e}"));
    let _ = report;
    let mut scene = open(&dir);
    let f = scene.next_frame().unwrap().unwrap();
    assert_eq!(f.index, 0);
    assert!((f.timestamp - T0 as f64 * 1e-9).abs() < 1e-6);
    let radar_ogm::source::RadarData::Cube(c) = &f.radar else { panic!("cube expected") };
    assert_eq!(c.view()[[7, 3, 5]], code(1, 7, 3, 5));
    let sweep = f.lidar.as_ref().unwrap();
    assert!((sweep.timestamp - f.timestamp - 0.010).abs() < 1e-6, "sweep 10 ms after the radar frame");
    assert_eq!(sweep.cloud.points, crate::fixtures::sweep_points(0));
}

#[test]
fn offsets_beyond_the_limits_missing_odometry_and_duplicates_are_skipped_with_reasons() {
    let mut spec = good_spec(8);
    // frame 3 (k = 2, 200 ms): its sweep moved to 260 ms, beyond the 50 ms limit
    spec.lidar_ns[2] = T0 + 2 * 100_000_000 + 60_000_000;
    // frame 2 (k = 1, 100 ms): its sweep moved to 51 ms, 49 ms away, within the limit
    spec.lidar_ns[1] = T0 + 100_000_000 - 49_000_000;
    // frame 5 duplicates frame 4's time
    spec.radar_ns[4] = spec.radar_ns[3];
    // frame 6 (k = 5, 0.5 s): no odometry from 0.43 s to 0.57 s (a 140 ms hole)
    spec.odometry_ns.retain(|&t| !(T0 + 440_000_000..=T0 + 560_000_000).contains(&t));
    // frame 8: its cube file is missing
    spec.missing_cubes = vec![8];
    let root = tempfile::tempdir().unwrap();
    let dir = write_scene(root.path(), 2, &geometry(), &spec);
    let mut scene = open(&dir);
    let reasons: Vec<(usize, &'static str)> = scene.skipped().iter().map(|s| (s.frame, s.reason.kind())).collect();
    assert_eq!(
        reasons,
        vec![(3, "lidar-offset"), (5, "duplicate-timestamp"), (6, "odometry-gap"), (8, "missing-cube")]
    );
    assert_eq!(scene.frame_numbers(), vec![1, 2, 4, 7]);
    match &scene.skipped()[0].reason {
        RadarSkip::LidarOffset { nearest_s: Some(d), limit_s } => {
            assert!((d - 0.060).abs() < 1e-6, "nearest is the moved sweep, 60 ms away: {d}");
            assert_eq!(*limit_s, 0.05);
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(scene.skipped()[1].reason, RadarSkip::DuplicateTimestamp { same_as_frame: 4 }));
    assert!(scene.skipped()[2].reason.to_string().contains("limit 100.0 ms"), "{}", scene.skipped()[2].reason);
    check_source(&mut scene).unwrap_or_else(|e| panic!("{e}"));

    // A wider LiDAR limit keeps frame 3; the odometry limit can be widened too.
    let params = RadelftParams { max_lidar_offset_s: 0.07, max_odometry_gap_s: 0.2, ..RadelftParams::default() };
    let scene = RadelftScene::open_with_geometry(&dir, geometry(), &params).unwrap();
    assert_eq!(scene.frame_numbers(), vec![1, 2, 3, 4, 6, 7]);

    // Outside the odometry altogether.
    let mut spec = good_spec(3);
    spec.odometry_ns.retain(|&t| t < T0 + 150_000_000);
    let dir = write_scene(root.path(), 3, &geometry(), &spec);
    let scene = open(&dir);
    assert_eq!(scene.skipped().iter().map(|s| s.reason.kind()).collect::<Vec<_>>(), vec!["outside-odometry"]);
}

#[test]
fn duplicate_odometry_times_keep_the_first_message() {
    let root = tempfile::tempdir().unwrap();
    let p = root.path().join("odom.topic.json");
    let poses = [1.0, 2.0, 3.0].map(|x| nalgebra::Isometry3::translation(x, 0.0, 0.0));
    odometry::write_topic(&p, "odom", &[10, 20, 20], &poses).unwrap();
    let t = odometry::read_topic(&p).unwrap();
    assert_eq!(t.times, vec![10e-9, 20e-9]);
    assert_eq!(t.duplicates_dropped, 1);
    assert_eq!(t.poses[1].translation.x, 2.0);
}

#[test]
fn odometry_variants_and_bad_topics() {
    let root = tempfile::tempdir().unwrap();
    let p = root.path().join("a.topic.json");
    // PoseStamped-shaped, ROS 1 header stamps, JSON Lines
    std::fs::write(
        &p,
        "{\"header\": {\"stamp\": {\"secs\": 5, \"nsecs\": 500000000}}, \"pose\": {\"position\": {\"x\": 1, \"y\": 2, \"z\": 3}, \"orientation\": {\"x\": 0, \"y\": 0, \"z\": 0, \"w\": 1}}}\n\
         {\"header\": {\"stamp\": {\"secs\": 6, \"nsecs\": 0}}, \"pose\": {\"position\": {\"x\": 2, \"y\": 2, \"z\": 3}, \"orientation\": {\"x\": 0, \"y\": 0, \"z\": 0, \"w\": 1}}}\n",
    )
    .unwrap();
    let t = odometry::read_topic(&p).unwrap();
    assert_eq!(t.times, vec![5.5, 6.0]);
    std::fs::write(&p, "{\"topic_info\": {\"name\": \"x\"}, \"messages\": [{\"_timestamp_ns\": 1, \"speed\": 3}]}")
        .unwrap();
    let e = odometry::read_topic(&p).unwrap_err();
    assert!(matches!(e, RadelftError::Odometry { .. }), "{e}");
    assert!(e.to_string().contains("a.topic.json") && e.to_string().contains("\"speed\""), "{e}");
}

#[test]
fn lidar_files_structured_plain_fortran_and_unreadable() {
    let dir = tempfile::tempdir().unwrap();
    assert_eq!(lidar::parse_timestamp("001700000000.250000000.npy").map(|t| t.1), Some(1_700_000_000_250_000_000));
    assert!(lidar::parse_timestamp("notes.txt").is_none());
    // A structured array with padding and extra fields, as ros_numpy writes PointCloud2.
    let header = "{'descr': [('x', '<f4'), ('y', '<f4'), ('z', '<f4'), ('', '|V4'), ('intensity', '<f4'), ('ring', '<u2'), ('timestamp', '<f8')], 'fortran_order': False, 'shape': (2,), }";
    let mut bytes = npy_preamble(header);
    for (i, p) in [[1.0f32, 2.0, 3.0, 9.0], [f32::NAN, 0.0, 0.0, 1.0]].iter().enumerate() {
        for v in &p[..3] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        bytes.extend_from_slice(&[0; 4]);
        bytes.extend_from_slice(&p[3].to_le_bytes());
        bytes.extend_from_slice(&(i as u16).to_le_bytes());
        bytes.extend_from_slice(&0.5f64.to_le_bytes());
    }
    let p = dir.path().join("s.npy");
    std::fs::write(&p, &bytes).unwrap();
    let s = lidar::read_sweep(&p).unwrap();
    assert_eq!(s.points, vec![[1.0, 2.0, 3.0, 9.0]]);
    assert_eq!(s.dropped_non_finite, 1);
    // Plain (N, 3) float64 in Fortran order.
    let mut bytes = npy_preamble("{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }");
    for v in [1.0f64, 4.0, 2.0, 5.0, 3.0, 6.0] {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(&p, &bytes).unwrap();
    assert_eq!(lidar::read_sweep(&p).unwrap().points, vec![[1.0, 2.0, 3.0, 0.0], [4.0, 5.0, 6.0, 0.0]]);
    // A float64 coordinate beyond f32's range is dropped, not passed on as an infinity (the
    // `radelft_files` fuzz target's finding); a huge intensity becomes 0.
    let mut bytes = npy_preamble("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 4), }");
    for v in [1.0f64, 2.0, 3.0, 1e300, 1e300, 0.0, 0.0, 1.0] {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(&p, &bytes).unwrap();
    let s = lidar::read_sweep(&p).unwrap();
    assert_eq!(s.points, vec![[1.0, 2.0, 3.0, 0.0]]);
    assert_eq!(s.dropped_non_finite, 1);
    // Unreadable: no x/y/z fields, truncated, not npy.
    std::fs::write(
        &p,
        npy_preamble("{'descr': [('a', '<f4'), ('b', '<f4')], 'fortran_order': False, 'shape': (1,), }"),
    )
    .unwrap();
    let e = lidar::read_sweep(&p).unwrap_err();
    assert!(
        matches!(e, RadelftError::Lidar { .. }) && e.to_string().contains("s.npy") && e.to_string().contains("a: <f4"),
        "{e}"
    );
    let mut bytes = npy_preamble("{'descr': '<f4', 'fortran_order': False, 'shape': (10, 4), }");
    bytes.extend_from_slice(&[0; 12]);
    std::fs::write(&p, &bytes).unwrap();
    assert!(lidar::read_sweep(&p).unwrap_err().to_string().contains("truncated"));
    std::fs::write(&p, b"garbage").unwrap();
    assert!(matches!(lidar::read_sweep(&p).unwrap_err(), RadelftError::Lidar { .. }));
}

#[test]
fn an_unreadable_sweep_loses_its_frame_only() {
    let root = tempfile::tempdir().unwrap();
    let spec = good_spec(3);
    let dir = write_scene(root.path(), 4, &geometry(), &spec);
    let bad = dir.join("rosDS/rslidar_points").join(crate::fixtures::sweep_name(spec.lidar_ns[1]));
    std::fs::write(&bad, b"not npy").unwrap();
    let mut scene = open(&dir);
    assert_eq!(scene.next_frame().unwrap().unwrap().index, 0);
    let e = scene.next_frame().unwrap_err();
    assert!(e.to_string().contains(&bad.display().to_string()), "{e}");
    assert_eq!(scene.next_frame().unwrap().unwrap().index, 2, "the next frame follows (a gap)");
    assert!(scene.next_frame().unwrap().is_none());
}

fn npy_preamble(dict: &str) -> Vec<u8> {
    let mut h = dict.to_string();
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend_from_slice(&(h.len() as u16).to_le_bytes());
    b.extend_from_slice(h.as_bytes());
    b
}
