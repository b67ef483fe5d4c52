//! The label pipeline, stage by stage, and the `Labeler` end to end on in-memory clouds.

use nalgebra::Isometry3;
use ndarray::Array2;
use proptest::prelude::*;
use radar_ogm::labels::ground_plane::{check_acceptance, fit_ground_plane, least_squares_plane};
use radar_ogm::labels::project::{first_return_of_map, obstacle_map, project_point, relative_height_filter};
use radar_ogm::labels::spatial::{crop, to_radar_frame};
use radar_ogm::labels::{
    EgoBox, FieldOfView, FovParams, GroundPlane, GroundPlaneParams, GroundPlaneTracker, HeightBand, LabelParams,
    Labeler, PlaneRejection, PlaneSource,
};
use radar_ogm::render::render_hard;
use radar_ogm::{
    CellState, Error, FrameSource, LidarSweep, OdometryTrack, PointCloud, PolarGeometry, RadarData, RdaCube, Result,
    SensorFrame, ValidMask,
};
use radar_ogm_patchwork::Patchwork;

fn plane_points(a: f64, b: f64, c: f64, n: usize) -> Vec<[f32; 3]> {
    let mut v = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (x, y) = (2.0 + i as f64 * 0.7, -8.0 + j as f64 * 0.6);
            v.push([x as f32, y as f32, (a * x + b * y + c) as f32]);
        }
    }
    v
}

// ---------- ground plane ----------

#[test]
fn plane_fit_recovers_a_known_plane_exactly() {
    let pts = plane_points(0.02, -0.01, -1.8, 12);
    let p = least_squares_plane(pts.iter()).unwrap();
    assert!((p.a - 0.02).abs() < 1e-6 && (p.b + 0.01).abs() < 1e-6 && (p.c + 1.8).abs() < 1e-5, "{p:?}");
    let stats = fit_ground_plane(&pts, &GroundPlaneParams::default(), &mut Vec::new()).unwrap();
    assert_eq!(stats.inliers, pts.len());
    assert!(stats.rmse_m < 1e-5 && stats.median_m < 1e-5);
}

#[test]
fn refinement_rejects_planted_outliers() {
    let mut pts = plane_points(0.0, 0.03, -1.7, 10);
    let clean = pts.len();
    // Mis-segmented points 0.5 m above the road, 5 % of the points, spread over the patch.
    for k in 0..5 {
        let (x, y) = (3.0 + 1.3 * k as f32, -7.0 + 1.1 * k as f32);
        pts.push([x, y, -1.7 + 0.03 * y + 0.5]);
    }
    let naive = least_squares_plane(pts.iter()).unwrap();
    let bias = pts[..clean].iter().map(|p| naive.height_of(p)).sum::<f64>() / clean as f64;
    assert!(bias < -0.01, "the outliers do bias a plain fit ({bias})");
    let stats = fit_ground_plane(&pts, &GroundPlaneParams::default(), &mut Vec::new()).unwrap();
    assert_eq!(stats.inliers, clean, "every planted outlier dropped, every road point kept");
    assert!(stats.rmse_m < 1e-5, "rmse {}", stats.rmse_m);
    assert!((stats.plane.b - 0.03).abs() < 1e-5 && (stats.plane.c + 1.7).abs() < 1e-4, "{:?}", stats.plane);
}

#[test]
fn too_few_inliers_and_degenerate_are_rejected() {
    let p = GroundPlaneParams::default();
    let few = plane_points(0.0, 0.0, -1.8, 4); // 16 < 20
    assert_eq!(
        fit_ground_plane(&few, &p, &mut Vec::new()),
        Err(PlaneRejection::TooFewInliers { inliers: 16, needed: 20 })
    );
    let line: Vec<[f32; 3]> = (0..50).map(|i| [i as f32, 0.0, -1.8]).collect();
    assert!(matches!(fit_ground_plane(&line, &p, &mut Vec::new()), Err(PlaneRejection::Degenerate { .. })));
    assert!(matches!(fit_ground_plane(&[], &p, &mut Vec::new()), Err(PlaneRejection::Degenerate { points: 0 })));
}

/// Points alternating ±`amp` about z = −1.8 on a checkerboard (the fit stays at −1.8).
fn noisy_plane(amp: f32) -> Vec<[f32; 3]> {
    let mut v = plane_points(0.0, 0.0, -1.8, 10);
    for (k, p) in v.iter_mut().enumerate() {
        let (i, j) = (k / 10, k % 10);
        p[2] += if (i + j) % 2 == 0 { amp } else { -amp };
    }
    v
}

#[test]
fn median_criterion_rejects() {
    // Every residual 0.06 m: inside the 0.08 m refinement band and RMSE 0.06 ≤ 0.08, but the
    // median 0.06 > 0.05.
    let r = fit_ground_plane(&noisy_plane(0.06), &GroundPlaneParams::default(), &mut Vec::new());
    match r {
        Err(PlaneRejection::MedianTooLarge { median_m, limit_m }) => {
            assert!((median_m - 0.06).abs() < 1e-4 && limit_m == 0.05)
        }
        other => panic!("{other:?}"),
    }
    // 0.04 m passes both.
    assert!(fit_ground_plane(&noisy_plane(0.04), &GroundPlaneParams::default(), &mut Vec::new()).is_ok());
}

#[test]
fn rmse_criterion_rejects() {
    // On the residuals directly: one large residual lifts the RMSE, not the median.
    let mut res = vec![0.0; 9];
    res.push(0.5);
    assert!(matches!(
        check_acceptance(&mut res, &GroundPlaneParams::default()),
        Err(PlaneRejection::RmseTooLarge { .. })
    ));
    // Through the fit, with a tighter RMSE limit than the refinement band.
    let p = GroundPlaneParams { max_rmse_m: 0.05, max_median_m: 0.1, ..Default::default() };
    match fit_ground_plane(&noisy_plane(0.06), &p, &mut Vec::new()) {
        Err(PlaneRejection::RmseTooLarge { rmse_m, .. }) => assert!((rmse_m - 0.06).abs() < 1e-4),
        other => panic!("{other:?}"),
    }
}

#[test]
fn fallback_chain_previous_frame_then_constant() {
    let p = GroundPlaneParams::default();
    let good = plane_points(0.0, 0.0, -1.75, 10);
    let bad = noisy_plane(0.06);
    // No accepted plane yet: the constant.
    let mut t = GroundPlaneTracker::new();
    let e = t.estimate(&bad, 0, &p);
    assert_eq!(e.plane, GroundPlane::constant(-1.8223));
    assert!(matches!(e.source, PlaneSource::Constant { rejection: PlaneRejection::MedianTooLarge { .. } }));
    // Accepted on frame 1, rejected on frames 2 and 3: frame 1's plane is reused.
    let e = t.estimate(&good, 1, &p);
    assert!(matches!(e.source, PlaneSource::Fitted(_)));
    let fitted = e.plane;
    for f in 2..4 {
        let e = t.estimate(&[], f, &p);
        assert_eq!(e.plane, fitted);
        assert!(matches!(e.source, PlaneSource::PreviousFrame { frame: 1, .. }), "{:?}", e.source);
    }
    t.reset();
    assert_eq!(t.estimate(&[], 4, &p).plane.c, -1.8223);
}

#[test]
fn relative_height_band_is_inclusive() {
    let plane = GroundPlane { a: 0.1, b: 0.0, c: -1.8 };
    let at = |x: f32, h: f32| [x, 0.0, (0.1 * x as f64 - 1.8) as f32 + h];
    let pts = vec![at(10.0, 0.05), at(10.0, 0.1), at(20.0, 1.0), at(20.0, 2.5), at(5.0, 2.6), at(5.0, -0.5)];
    let mut out = Vec::new();
    // f32 rounding can put the exact band edges a hair outside; use a band widened by 1e-6.
    let band = HeightBand { min_m: 0.1 - 1e-6, max_m: 2.5 + 1e-6 };
    assert_eq!(relative_height_filter(&pts, &plane, &band, &mut out), 3);
    assert_eq!(out, vec![pts[1], pts[2], pts[3]]);
}

// ---------- projection and first return ----------

fn at_polar(r: f64, az: f64) -> [f32; 3] {
    [(r * az.cos()) as f32, (r * az.sin()) as f32, 0.0]
}

#[test]
fn points_at_bin_centres_land_in_their_bin() {
    for g in [PolarGeometry::radelft(), PolarGeometry::compact()] {
        let (rs, az) = (g.range_centres().to_vec(), g.azimuth_centres().to_vec());
        for r in (0..rs.len()).step_by(7) {
            for a in (0..az.len()).step_by(5) {
                assert_eq!(project_point(&g, &at_polar(rs[r], az[a])), Some((r, a)), "{} r {r} a {a}", g.name());
            }
        }
    }
}

#[test]
fn between_two_azimuth_bins_the_nearer_in_angle_wins() {
    let g = PolarGeometry::radelft();
    let az = g.azimuth_centres();
    let r = 20.0;
    // Near the edge the grid is strongly non-uniform: halfway in angle is not halfway in sin θ.
    for lo in [0usize, 3, 30, 119, 200] {
        let (a0, a1) = (az[lo], az[lo + 1]);
        let mid = 0.5 * (a0 + a1);
        let eps = 1e-4 * (a0 - a1);
        assert_eq!(project_point(&g, &at_polar(r, mid + eps)).map(|b| b.1), Some(lo), "just nearer to {lo}");
        assert_eq!(project_point(&g, &at_polar(r, mid - eps)).map(|b| b.1), Some(lo + 1), "just nearer to {}", lo + 1);
    }
    // The case where rounding in sin θ would pick the other column.
    let (a0, a1) = (az[0], az[1]);
    let theta = 0.5 * (a0 + a1) - 1e-3 * (a0 - a1);
    assert!(g.fractional_azimuth_bin(theta) < 0.5, "precondition: nearest in sin θ is column 0");
    assert_eq!(project_point(&g, &at_polar(r, theta)).map(|b| b.1), Some(1));
}

#[test]
fn points_outside_the_grid_are_dropped() {
    let g = PolarGeometry::radelft();
    let last = *g.range_centres().last().unwrap();
    let (min_az, max_az) = g.azimuth_limits();
    let outside = [
        at_polar(last + 0.1, 0.0),
        at_polar(10.0, max_az + 0.01),
        at_polar(10.0, min_az - 0.01),
        at_polar(10.0, std::f64::consts::PI),
        at_polar(0.3, 0.0), // before the first range bin
    ];
    for p in &outside {
        assert_eq!(project_point(&g, p), None, "{p:?}");
    }
    let mut map = Array2::from_elem((1, 1), true);
    let inside = at_polar(last, 0.0);
    assert_eq!(obstacle_map(&g, &[outside[0], outside[1], inside], &mut map), 1);
    assert_eq!(map.dim(), g.grid_shape());
    assert_eq!(map.iter().filter(|&&v| v).count(), 1);
}

#[test]
fn first_return_of_hand_built_maps() {
    let mut map = Array2::from_elem((6, 4), false);
    map[(2, 0)] = true;
    map[(4, 0)] = true; // behind the first return: ignored
    map[(0, 1)] = true;
    map[(5, 3)] = true;
    let fr = first_return_of_map(&map).unwrap();
    assert_eq!(fr.bins(), &[2, 0, 6, 5]);
    assert!(fr.is_no_hit(2));
    assert_eq!(fr.range_bins(), 6);
    let empty = first_return_of_map(&Array2::from_elem((6, 4), false)).unwrap();
    assert!((0..4).all(|a| empty.is_no_hit(a)));
}

proptest! {
    #[test]
    fn target_is_visibility_consistent(cells in proptest::collection::vec(any::<bool>(), 12 * 7), density in 0.0f64..1.0) {
        let (r, a) = (12usize, 7usize);
        // Thin the map by `density` deterministically from the cell bits and position.
        let map = Array2::from_shape_fn((r, a), |(i, j)| cells[i * a + j] && ((i * 31 + j * 17) % 100) as f64 / 100.0 < density);
        let fr = first_return_of_map(&map).unwrap();
        let grid = render_hard(&fr);
        for col in 0..a {
            let t = fr.bins()[col];
            prop_assert!(t <= r);
            for row in 0..r {
                let state = grid.cells[(row, col)];
                if t == r {
                    prop_assert!(!map[(row, col)]);
                    prop_assert_eq!(state, CellState::Free);
                } else if row < t {
                    prop_assert!(!map[(row, col)], "obstacle before the first return");
                    prop_assert_eq!(state, CellState::Free);
                } else if row == t {
                    prop_assert!(map[(row, col)]);
                    prop_assert_eq!(state, CellState::Occupied);
                } else {
                    prop_assert_eq!(state, CellState::Unknown);
                }
            }
        }
    }
}

// ---------- spatial filtering ----------

#[test]
fn transform_and_crop_both_sets() {
    let g = PolarGeometry::radelft();
    let fov = FieldOfView::new(&g, &FovParams::default());
    let iso = LabelParams::default().extrinsic.isometry();
    // LiDAR frame: a point at +7° ends on the radar boresight; one behind; one on the body.
    let lidar = [
        [10.0 * 7f32.to_radians().cos(), 10.0 * 7f32.to_radians().sin(), -1.0, 0.0],
        [-5.0, 0.0, 0.0, 0.0],
        [0.5, 0.0, -0.5, 0.0],
    ];
    let mut pts = Vec::new();
    to_radar_frame(&lidar, 0..3, &iso, &mut pts);
    assert!(pts[0][1].abs() < 1e-5 && (pts[0][0] - 10.0).abs() < 1e-5);
    assert_eq!(crop(&mut pts, &fov, &EgoBox::default()), 2);
    assert_eq!(pts.len(), 1);
}

// ---------- the Labeler ----------

/// A LiDAR sweep (LiDAR frame) of a flat road 1.8 m below the sensor and a wall 1 m thick
/// of points 12 m ahead along the radar boresight (LiDAR azimuth +7°), 0.3–1.5 m above the road.
fn road_and_wall() -> (PointCloud, f64) {
    let mut pts = Vec::new();
    for ri in 0..120 {
        let r = 3.0 + ri as f32 * 0.35;
        for ai in -80..80 {
            let a = (ai as f32 + 7.0).to_radians();
            pts.push([r * a.cos(), r * a.sin(), -1.8, 0.5]);
        }
    }
    let wall_range = 12.0f64;
    for k in -10..=10 {
        for h in 0..8 {
            let a = (7.0 + k as f64 * 0.5).to_radians();
            let z = -1.8 + 0.3 + h as f64 * 0.15;
            pts.push([(wall_range * a.cos()) as f32, (wall_range * a.sin()) as f32, z as f32, 0.5]);
        }
    }
    (PointCloud::new(pts).unwrap(), wall_range)
}

#[test]
fn labeler_finds_the_wall_and_leaves_the_rest_no_hit() {
    let g = PolarGeometry::radelft();
    let mut lab = Labeler::new(LabelParams::default(), g.clone(), Box::new(Patchwork::with_defaults())).unwrap();
    let (cloud, wall) = road_and_wall();
    let out = lab.label_sweep(&cloud).unwrap();
    let fr = &out.first_return;
    let boresight = g.nearest_azimuth_bin(0.0).unwrap();
    let hit = fr.get(boresight).expect("the wall is hit on boresight");
    let expected = g.nearest_range_bin((wall * wall + 1.5f64.powi(2)).sqrt()).unwrap();
    assert!((hit as i64 - g.nearest_range_bin(wall).unwrap() as i64).abs() <= 3 && hit <= expected + 1, "hit {hit}");
    // Columns 30° away see only road: no-hit.
    let side = g.nearest_azimuth_bin(30f64.to_radians()).unwrap();
    assert!(fr.is_no_hit(side));
    let p = lab.products();
    assert!(matches!(out.plane.source, PlaneSource::Fitted(_)), "{:?}", out.plane.source);
    assert!((out.plane.plane.c + 1.8).abs() < 0.02, "{:?}", out.plane.plane);
    assert!(!p.ground.is_empty() && !p.obstacles.is_empty());
    assert_eq!(p.ground_mask.len(), cloud.len());
    assert!(p.obstacle_map.iter().any(|&v| v));
    assert_eq!(lab.valid_mask(), ValidMask::from_geometry(&g));
}

#[test]
fn bad_sweeps_give_documented_results_or_typed_errors() {
    let g = PolarGeometry::radelft();
    let mut lab = Labeler::new(LabelParams::default(), g.clone(), Box::new(Patchwork::with_defaults())).unwrap();
    // Empty: all no-hit, constant plane.
    let out = lab.label_sweep(&PointCloud::default()).unwrap();
    assert!((0..g.azimuth_bins()).all(|a| out.first_return.is_no_hit(a)));
    assert!(matches!(out.plane.source, PlaneSource::Constant { .. }));
    // All on the ground: all no-hit, plane fitted.
    let road: Vec<[f32; 4]> =
        (0..60).flat_map(|i| (0..40).map(move |j| [3.0 + i as f32 * 0.5, -10.0 + j as f32 * 0.5, -1.8, 0.4])).collect();
    let out = lab.label_sweep(&PointCloud::new(road).unwrap()).unwrap();
    assert!((0..g.azimuth_bins()).all(|a| out.first_return.is_no_hit(a)));
    assert!(matches!(out.plane.source, PlaneSource::Fitted(_)));
    // NaN: typed error.
    let bad = PointCloud { points: vec![[1.0, f32::NAN, 0.0, 0.0]] };
    assert!(matches!(lab.label_sweep(&bad), Err(Error::NonFinite { .. })));
    assert!(matches!(lab.label_segmented(&bad, &[false]), Err(Error::NonFinite { .. })));
    // Mask of the wrong length.
    assert!(matches!(lab.label_segmented(&PointCloud::default(), &[true]), Err(Error::Shape { .. })));
}

#[test]
fn wrong_field_counts_in_files_are_typed_errors() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("scan.bin");
    std::fs::write(&p, [0u8; 12 * 5]).unwrap(); // 3 floats per point: not KITTI
    assert!(matches!(radar_ogm::labels::io::read_lidar_scan(&p), Err(Error::Format { .. })));
    let q = dir.path().join("scan.npy");
    radar_ogm::npy::write(&q, &Array2::<f32>::zeros((4, 2))).unwrap();
    assert!(matches!(radar_ogm::labels::io::read_lidar_scan(&q), Err(Error::Format { .. })));
}

struct MockSource {
    geometry: PolarGeometry,
    odometry: OdometryTrack,
    frames: Vec<Option<PointCloud>>,
    next: usize,
}

impl FrameSource for MockSource {
    fn name(&self) -> &str {
        "mock"
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn next_frame_into(&mut self, frame: &mut SensorFrame) -> Result<bool> {
        let Some(cloud) = self.frames.get(self.next).cloned() else { return Ok(false) };
        let index = self.next;
        self.next += 1;
        *frame = SensorFrame {
            index,
            timestamp: index as f64 * 0.1,
            radar: RadarData::Cube(RdaCube::zeros(&self.geometry)),
            lidar: cloud.map(|cloud| LidarSweep { timestamp: index as f64 * 0.1, cloud }),
        };
        Ok(true)
    }
    fn odometry(&self) -> &OdometryTrack {
        &self.odometry
    }
    fn radar_extrinsic(&self) -> Isometry3<f64> {
        Isometry3::identity()
    }
    fn lidar_extrinsic(&self) -> Isometry3<f64> {
        // LiDAR yawed +7° relative to the radar: radar ← LiDAR = Rz(+7°)… so that
        // `extrinsic_from_source` visibly differs from the default Rz(−7°).
        Isometry3::rotation(nalgebra::Vector3::z() * 7f64.to_radians())
    }
    fn len_hint(&self) -> Option<usize> {
        Some(self.frames.len())
    }
}

fn mock(frames: Vec<Option<PointCloud>>) -> MockSource {
    let geometry = PolarGeometry::compact();
    let odometry = OdometryTrack::new(vec![0.0, 10.0], vec![Isometry3::identity(); 2]).unwrap();
    MockSource { geometry, odometry, frames, next: 0 }
}

#[test]
fn label_source_labels_every_frame_and_keeps_the_fallback() {
    let (cloud, _) = road_and_wall();
    let mut src = mock(vec![Some(cloud.clone()), Some(PointCloud::default()), Some(cloud)]);
    let mut lab =
        Labeler::new(LabelParams::default(), PolarGeometry::compact(), Box::new(Patchwork::with_defaults())).unwrap();
    let mut calls = 0;
    let frs = lab
        .label_source_with_progress(&mut src, |done, total| {
            calls += 1;
            assert_eq!(total, Some(3));
            assert_eq!(done, calls);
        })
        .unwrap();
    assert_eq!(frs.len(), 3);
    assert_eq!(frs[0], frs[2]);
    assert!((0..frs[1].azimuth_bins()).all(|a| frs[1].is_no_hit(a)));
    assert_eq!(lab.frames_labelled(), 3);
    assert_eq!(lab.tracker().last_accepted().map(|p| p.1), Some(2));

    // A frame without LiDAR is an error naming the frame.
    let mut src = mock(vec![None]);
    let err = lab.label_source(&mut src).unwrap_err();
    assert!(err.to_string().contains("frame 0"), "{err}");
    // Geometry mismatch is refused.
    let mut rd =
        Labeler::new(LabelParams::default(), PolarGeometry::radelft(), Box::new(Patchwork::with_defaults())).unwrap();
    assert!(matches!(rd.label_source(&mut mock(vec![])), Err(Error::GeometryMismatch { .. })));
}

#[test]
fn extrinsic_from_source_moves_the_wall() {
    let (cloud, _) = road_and_wall();
    let params = LabelParams { extrinsic_from_source: true, ..Default::default() };
    let mut lab = Labeler::new(params, PolarGeometry::compact(), Box::new(Patchwork::with_defaults())).unwrap();
    let fr = lab.label_source(&mut mock(vec![Some(cloud)])).unwrap().remove(0);
    // The wall is at LiDAR azimuth +7°; with radar ← LiDAR = Rz(+7°) it appears at +14°.
    let g = PolarGeometry::compact();
    assert!(fr.get(g.nearest_azimuth_bin(14f64.to_radians()).unwrap()).is_some());
    assert!(fr.is_no_hit(g.nearest_azimuth_bin(-6f64.to_radians()).unwrap()));
}

#[test]
fn scene_folder_round_trip_through_scene_reader() {
    use radar_ogm::dataset::{pose_to_row, write_labels, SceneMeta, SceneReader, SceneWriter};
    let g = PolarGeometry::compact();
    let dir = match std::env::var("RADAR_OGM_KEEP_SCENE") {
        Ok(d) => {
            let _ = std::fs::remove_dir_all(&d);
            std::path::PathBuf::from(d)
        }
        Err(_) => tempfile::tempdir().unwrap().keep(),
    };
    let mut meta = SceneMeta::new("labels-test", g.clone(), 3);
    // Radar ← LiDAR = Rz(−7°): vehicle ← radar identity, vehicle ← LiDAR Rz(−7°).
    meta.lidar_extrinsic = pose_to_row(&Isometry3::rotation(nalgebra::Vector3::z() * (-7f64).to_radians()));
    let mut w = SceneWriter::create(&dir, meta).unwrap();
    let (cloud, _) = road_and_wall();
    for t in 0..3 {
        w.push_frame(&RdaCube::zeros(&g), t as f64 * 0.1, &Isometry3::identity()).unwrap();
        w.push_lidar(t, &LidarSweep { timestamp: t as f64 * 0.1, cloud: cloud.clone() }).unwrap();
    }
    w.finish().unwrap();
    let mut reader = SceneReader::open(&dir).unwrap();
    let params = LabelParams { extrinsic_from_source: true, ..Default::default() };
    let mut lab = Labeler::new(params, g.clone(), Box::new(Patchwork::with_defaults())).unwrap();
    let frs = lab.label_source(&mut reader).unwrap();
    write_labels(&dir, &frs, &lab.valid_mask()).unwrap();
    let back = SceneReader::open(&dir).unwrap();
    assert_eq!(back.first_returns().unwrap(), frs);
    assert_eq!(back.valid_mask().unwrap(), ValidMask::from_geometry(&g));
    // The wall (LiDAR +7°) is on the radar boresight with this extrinsic.
    assert!(frs[0].get(g.nearest_azimuth_bin(0.0).unwrap()).is_some());
    if std::env::var("RADAR_OGM_KEEP_SCENE").is_err() {
        let _ = std::fs::remove_dir_all(&dir);
    }
}
