//! The `cfar-ism` estimator: multi-frame accumulation on a synthetic scene, odometry errors,
//! history resets, registry.

use nalgebra::{Isometry3, Vector3};
use radar_ogm::{Estimate, EstimatorInput, EstimatorRegistry, OccupancyEstimator, PolarGeometry, RdaCube};
use radar_ogm_cfar::{CfarIsm, CfarIsmParams, GridOutput, NoHitRendering};

use crate::scene::{first_return_mae, render_truth, score, Frame, Scene};

fn frames() -> (Scene, Vec<Frame>) {
    let scene = Scene::corridor(PolarGeometry::compact(), 20.0);
    let frames = scene.drive(30, 6.0, 21);
    (scene, frames)
}

/// Run an estimator over frames with the given (reported) radar poses; return the last estimate.
fn run(est: &mut CfarIsm, frames: &[Frame], poses: &[Isometry3<f64>]) -> radar_ogm::Estimate {
    let mut last = None;
    for (f, p) in frames.iter().zip(poses) {
        last = Some(est.estimate(&EstimatorInput::new(&f.cube, f.timestamp).with_pose(*p)).unwrap());
    }
    last.unwrap()
}

#[test]
fn multi_frame_is_sharper_than_one_frame_and_wrong_odometry_hurts() {
    let (scene, frames) = frames();
    let g = &scene.geometry;
    let last = frames.last().unwrap();
    let truth = render_truth(&last.truth);
    let true_poses: Vec<_> = frames.iter().map(|f| f.pose).collect();

    let mut single = CfarIsm::new(CfarIsmParams { frames: 1, ..CfarIsmParams::default() }, g).unwrap();
    let one = run(&mut single, &frames, &true_poses);
    let mut multi = CfarIsm::new(CfarIsmParams::default(), g).unwrap();
    let many = run(&mut multi, &frames, &true_poses);
    assert_eq!(multi.frames_stored(), 25);
    // Wrong odometry: a lateral drift of 0.25 m and a yaw drift of 1° per frame.
    let wrong_poses: Vec<_> = frames
        .iter()
        .enumerate()
        .map(|(i, f)| {
            f.pose
                * Isometry3::new(
                    Vector3::new(0.0, 0.25 * i as f64, 0.0),
                    Vector3::new(0.0, 0.0, (i as f64).to_radians()),
                )
        })
        .collect();
    let mut drifting = CfarIsm::new(CfarIsmParams::default(), g).unwrap();
    let bad = run(&mut drifting, &frames, &wrong_poses);

    let (c1, u1) = score(&one.grid, &truth, g);
    let (cm, um) = score(&many.grid, &truth, g);
    let (cb, ub) = score(&bad.grid, &truth, g);
    let (m1, mm, mb) = (
        first_return_mae(&one.first_return, &last.truth, g),
        first_return_mae(&many.first_return, &last.truth, g),
        first_return_mae(&bad.first_return, &last.truth, g),
    );
    eprintln!("single: correct {c1} unknown {u1} MAE {m1:.2} bins");
    eprintln!("multi:  correct {cm} unknown {um} MAE {mm:.2} bins");
    eprintln!("drift:  correct {cb} unknown {ub} MAE {mb:.2} bins");
    assert!(cm > c1, "multi-frame must get more cells right ({cm} vs {c1})");
    assert!(um < u1, "multi-frame must leave fewer cells unknown ({um} vs {u1})");
    assert!(mm < m1, "multi-frame first returns must be closer ({mm} vs {m1})");
    assert!(cb < cm, "wrong odometry must get fewer cells right ({cb} vs {cm})");
    assert!(mb > mm, "wrong odometry must move first returns away ({mb} vs {mm})");
    let lo = many.log_odds.as_ref().unwrap();
    let b = CfarIsmParams::default().bounds;
    assert!(lo.iter().all(|&v| v >= b.min && v <= b.max));
}

#[test]
fn history_resets_on_gap_backwards_time_missing_pose_and_reset() {
    let (scene, frames) = frames();
    let g = &scene.geometry;
    let mut est = CfarIsm::new(CfarIsmParams::default(), g).unwrap();
    fn input(f: &Frame, t: f64) -> EstimatorInput<'_> {
        EstimatorInput::new(&f.cube, t).with_pose(f.pose)
    }
    for f in &frames[..3] {
        est.estimate(&input(f, f.timestamp)).unwrap();
    }
    assert_eq!(est.frames_stored(), 3);
    // A 0.6 s gap (> 0.5 s default).
    est.estimate(&input(&frames[3], 0.2 + 0.6)).unwrap();
    assert_eq!(est.frames_stored(), 1);
    est.estimate(&input(&frames[4], 0.9)).unwrap();
    assert_eq!(est.frames_stored(), 2);
    // Time going backwards.
    est.estimate(&input(&frames[5], 0.85)).unwrap();
    assert_eq!(est.frames_stored(), 1);
    est.estimate(&input(&frames[6], 0.95)).unwrap();
    assert_eq!(est.frames_stored(), 2);
    // A missing pose: estimated alone; the next posed frame does not combine with it.
    est.estimate(&EstimatorInput::new(&frames[7].cube, 1.05)).unwrap();
    assert_eq!(est.frames_stored(), 1);
    est.estimate(&input(&frames[8], 1.15)).unwrap();
    assert_eq!(est.frames_stored(), 1);
    est.estimate(&input(&frames[9], 1.25)).unwrap();
    assert_eq!(est.frames_stored(), 2);
    est.reset();
    assert_eq!(est.frames_stored(), 0);
    // Bad input is a typed error, not a panic.
    let other = RdaCube::zeros(&PolarGeometry::radelft());
    assert!(est.estimate(&EstimatorInput::new(&other, 2.0)).is_err());
    assert!(est.estimate(&EstimatorInput::new(&frames[0].cube, f64::NAN)).is_err());
}

#[test]
fn registry_builds_cfar_ism_from_json() {
    let mut reg = EstimatorRegistry::new();
    radar_ogm_cfar::register(&mut reg);
    assert!(reg.names().contains(&"cfar-ism".to_string()));
    let g = PolarGeometry::compact();
    let mut est =
        reg.build_from_json(r#"{"kind": "cfar-ism", "params": {"frames": 5, "no_hit": "free"}}"#, &g).unwrap();
    assert_eq!(est.name(), "cfar-ism");
    let cube = RdaCube::zeros(&g);
    let e = est.estimate(&EstimatorInput::new(&cube, 0.0)).unwrap();
    // An all-zero cube has no detections: every column no-hit, rendered free as configured.
    assert!(e.first_return.bins().iter().all(|&b| b == g.range_bins()));
    assert!(e.grid.cells.iter().all(|&s| s == radar_ogm::CellState::Free));
    assert!(reg.build_from_json(r#"{"kind": "cfar-ism", "params": null}"#, &g).is_ok());
    assert!(reg.build_from_json(r#"{"kind": "cfar-ism", "params": {"framez": 5}}"#, &g).is_err());
    assert!(reg.build_from_json(r#"{"kind": "cfar-ism", "params": {"frames": 0}}"#, &g).is_err());
    assert!(reg.build_from_json(r#"{"kind": "cfar-ism", "params": {"cfar2d": {"rank": 0}}}"#, &g).is_err());
    let round: CfarIsmParams =
        serde_json::from_str(&serde_json::to_string(&CfarIsmParams::default()).unwrap()).unwrap();
    assert_eq!(round, CfarIsmParams::default());
}

/// The shared conformance suite (shapes, determinism after `reset()`, wrong-shape rejection),
/// on both shipped geometries. `cfar-ism` claims the rendered first return as its grid, so the
/// grid must also be the hard render of its first return — except that no-hit columns are
/// rendered unknown by default; with `no_hit: free` the output follows DESIGN.md §2 exactly.
#[test]
fn conformance_suite() {
    use radar_ogm::testkit::{check_estimator, check_estimator_with, ConformanceOptions};
    for g in [PolarGeometry::compact(), PolarGeometry::radelft()] {
        let mut est = CfarIsm::new(CfarIsmParams::default(), &g).unwrap();
        let report = check_estimator(&mut est, &g).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(report.frames, ConformanceOptions::default().fixtures.len(), "every fixture estimated");
        assert_eq!(report.with_log_odds, report.frames);
        println!(
            "{}: wall {:?}, targets {:?}, noise no-hit {:?} (accuracy floor held)",
            g.name(),
            report.wall_columns_found,
            report.target_columns_found,
            report.noise_columns_no_hit
        );
        if g.name() == "radelft" {
            // The second variant differs only in rendering; once on the small grid is enough
            // (keeps the test within the unoptimised test profile's time budget).
            continue;
        }
        let params = CfarIsmParams { no_hit: NoHitRendering::Free, ..CfarIsmParams::default() };
        let mut est = CfarIsm::new(params, &g).unwrap();
        let options = ConformanceOptions { require_grid_is_hard_render: true, ..ConformanceOptions::default() };
        check_estimator_with(&mut est, &g, &options).unwrap_or_else(|e| panic!("{e}"));
        let params = CfarIsmParams { grid: GridOutput::Thresholded, ..CfarIsmParams::default() };
        check_estimator(&mut CfarIsm::new(params, &g).unwrap(), &g).unwrap_or_else(|e| panic!("{e}"));
    }
}

/// `estimate_into` into one reused buffer gives exactly what `estimate` gives, frame by frame,
/// over a 30-frame drive with a time gap and a frame without a pose (both reset the history),
/// for every grid output and no-hit rendering.
#[test]
fn estimate_into_equals_estimate_over_a_sequence() {
    let (scene, frames) = frames();
    let g = &scene.geometry;
    let variants = [
        CfarIsmParams::default(),
        CfarIsmParams { no_hit: NoHitRendering::Free, ..CfarIsmParams::default() },
        CfarIsmParams { grid: GridOutput::Thresholded, ..CfarIsmParams::default() },
    ];
    for params in variants {
        let mut allocating = CfarIsm::new(params, g).unwrap();
        let mut buffered = CfarIsm::new(params, g).unwrap();
        // Dirty on entry: the wrong geometry and a stale distribution; then each frame's estimate.
        let mut buffer = Estimate::empty(&PolarGeometry::radelft());
        buffer.distribution = Some(radar_ogm::FirstReturnDistribution::one_hot(&buffer.first_return));
        let mut hits = 0;
        for (i, f) in frames.iter().enumerate() {
            let t = if i >= 20 { f.timestamp + 1.0 } else { f.timestamp };
            let input = EstimatorInput::new(&f.cube, t);
            let input = if i == 12 { input } else { input.with_pose(f.pose) };
            let expected = allocating.estimate(&input).unwrap();
            buffered.estimate_into(&input, &mut buffer).unwrap();
            assert_eq!(buffer, expected, "{params:?}: frame {i}");
            assert_eq!(allocating.frames_stored(), buffered.frames_stored());
            hits += expected.first_return.bins().iter().filter(|&&b| b < g.range_bins()).count();
        }
        assert!(hits > 100, "the drive must produce first returns to compare ({hits})");
        assert!(buffer.distribution.is_none() && buffer.log_odds.is_some());
    }
}

/// A closed-form scene: unit-σ Rayleigh noise (seeded) plus five point targets (magnitude 300,
/// zero Doppler and its two neighbours) at known cells — one column holds two, of which the
/// nearer is the first return. The truth is written down by hand: those columns at those
/// bins, every other column no-hit. One frame (`frames: 1`, no history), no-hit rendered free,
/// so the grid is the hard render of the first return. Each target column's first return lies
/// within the ISM's σ = 2 range bins before the target (the occupied Gaussian reaches the
/// threshold there), and absolute bars hold MAE and mIoU (the measured figures are printed;
/// the bars are ≈ 2–3× the error measured).
#[test]
fn point_targets_at_known_ranges_score_an_absolute_bar() {
    use radar_ogm::metrics::Evaluator;
    use radar_ogm::testkit::fixtures::SplitMix64;
    use radar_ogm::{FirstReturn, ValidMask};
    let g = PolarGeometry::compact();
    let (r, d, a) = g.cube_shape();
    // (azimuth column, range bin): column 30 has a target at 40 and one behind it at 95.
    let targets = [(12usize, 18usize), (30, 40), (30, 95), (45, 70), (57, 110)];
    let mut rng = SplitMix64(17);
    let mut data = ndarray::Array3::<f32>::zeros((r, d, a));
    for v in data.iter_mut() {
        *v = rng.rayleigh() as f32;
    }
    for &(col, bin) in &targets {
        for dd in [d / 2 - 1, d / 2, d / 2 + 1] {
            data[[bin, dd, col]] += 300.0;
        }
    }
    let cube = RdaCube::from_array(data, &g).unwrap();
    let mut truth_bins = vec![r; a];
    for &(col, bin) in &targets {
        truth_bins[col] = truth_bins[col].min(bin);
    }
    let truth = FirstReturn::new(truth_bins, r).unwrap();
    let params = CfarIsmParams { frames: 1, no_hit: NoHitRendering::Free, ..CfarIsmParams::default() };
    let mut est = CfarIsm::new(params, &g).unwrap();
    let e = est.estimate(&EstimatorInput::new(&cube, 0.0)).unwrap();
    let sigma = CfarIsmParams::default().ism.occupied_sigma_bins as usize;
    for &(col, bin) in &targets {
        if truth.bins()[col] == bin {
            let got = e.first_return.bins()[col];
            assert!(got <= bin && bin - got <= sigma, "column {col}: first return {got}, the target is at bin {bin}");
        }
    }
    let mask = ValidMask::from_geometry(&g);
    let m = Evaluator::new(&g, mask).unwrap().frame(&e.grid, &e.first_return, &truth).unwrap();
    let wrong = (0..a).filter(|&c| g.column_is_valid(c) && e.first_return.bins()[c] != truth.bins()[c]).count();
    println!(
        "cfar-ism on {} point targets: MAE {:.3} m, mIoU {:.4} (IoU free {:.4}, unfree {:.4}), {wrong} valid columns wrong",
        targets.len(),
        m.mae_m,
        m.miou,
        m.iou_free,
        m.iou_unfree
    );
    assert!(m.mae_m < MAE_BAR_M, "MAE {:.3} m ≥ {MAE_BAR_M} m", m.mae_m);
    assert!(m.miou > MIOU_BAR, "mIoU {:.4} ≤ {MIOU_BAR}", m.miou);
}

/// Bars of `point_targets_at_known_ranges_score_an_absolute_bar`: measured MAE 0.022 m and mIoU
/// 0.9940 (three target columns answer one bin early, within the ISM's σ), held at ≈ 2.5× the
/// error. Always no-hit on the same scene would miss all four target columns.
const MAE_BAR_M: f64 = 0.06;
const MIOU_BAR: f64 = 0.985;
