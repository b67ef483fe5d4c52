//! The learned estimators on tiny exported models: parity with PyTorch, rendering, buffer
//! path, streaming temporal vs no-cache, learned ISM, bad input, registry, conformance.

mod common;

use std::path::Path;

use common::{cube_from_dra, geometry, max_abs_diff, models, npy};
use ndarray::{Array3, Ix3};
use radar_ogm::render::polar::{render_hard, render_soft};
use radar_ogm::testkit::{check_estimator_with, ConformanceOptions};
use radar_ogm::{
    CellState, Estimate, EstimatorInput, EstimatorRegistry, FirstReturnDistribution, OccupancyEstimator, PolarGeometry,
    RdaCube,
};
use radar_ogm_onnx::{
    FirstReturnEstimator, FirstReturnParams, LearnedIsm, LearnedIsmParams, ModelKind, OnnxError, OnnxModel,
    PolarNetEstimator, PolarNetParams, SessionParams, TemporalEstimator, TemporalParams,
};

const PARITY_TOL: f32 = 1e-4;

fn first_return(dir: &Path, file: &str, g: &PolarGeometry) -> FirstReturnEstimator {
    let params = FirstReturnParams {
        model: dir.join(file),
        session: SessionParams { intra_threads: 1, ..SessionParams::default() },
        ..Default::default()
    };
    FirstReturnEstimator::new(&params, g).expect("first-return estimator")
}

fn temporal_params(dir: &Path) -> TemporalParams {
    TemporalParams {
        encoder: dir.join("temporal_encoder.onnx"),
        fusion_head: dir.join("temporal_fusion_head.onnx"),
        session: SessionParams { intra_threads: 1, ..SessionParams::default() },
        ..Default::default()
    }
}

/// The parity input of a first-return-style model as a cube.
fn parity_cube(dir: &Path, stem: &str, g: &PolarGeometry) -> RdaCube {
    let x = npy(&dir.join(format!("{stem}.parity_input.npy")));
    let dra = x.index_axis(ndarray::Axis(0), 0).into_dimensionality::<Ix3>().unwrap().to_owned();
    cube_from_dra(dra.view(), g)
}

fn noise_cube(g: &PolarGeometry, seed: u64) -> RdaCube {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (r, d, a) = g.cube_shape();
    let data = Array3::from_shape_fn((r, d, a), |_| rng.gen::<f32>() * 0.2);
    RdaCube::from_array(data, g).unwrap()
}

#[test]
fn first_return_parity_with_pytorch_both_variants() {
    let Some(dir) = models() else { return };
    let g = geometry(dir);
    for stem in ["first_return", "first_return_dmax"] {
        let mut est = first_return(dir, &format!("{stem}.onnx"), &g);
        let cube = parity_cube(dir, stem, &g);
        let want = npy(&dir.join(format!("{stem}.parity_output.npy")));
        let got = est.logits(&EstimatorInput::new(&cube, 0.0)).unwrap().to_vec();
        let err = max_abs_diff(&got, want.as_slice().unwrap());
        assert!(err <= PARITY_TOL, "{stem}: Rust vs PyTorch max |Δ| = {err}");
        assert_eq!(est.model().variant(), if stem == "first_return" { "dse" } else { "doppler_max" });
    }
}

#[test]
fn polarnet_parity_and_first_return_rule() {
    let Some(dir) = models() else { return };
    let g = geometry(dir);
    let params = PolarNetParams { model: dir.join("polarnet.onnx"), ..Default::default() };
    let mut est = PolarNetEstimator::new(&params, &g).unwrap();
    // Parity input is ra_max (1, 1, R, A): a cube with that map at every Doppler bin has it as
    // its Doppler max.
    let x = npy(&dir.join("polarnet.parity_input.npy"));
    let (r, d, a) = g.cube_shape();
    let cube = RdaCube::from_array(Array3::from_shape_fn((r, d, a), |(ri, _, ai)| x[[0, 0, ri, ai]]), &g).unwrap();
    let want = npy(&dir.join("polarnet.parity_output.npy"));
    let input = EstimatorInput::new(&cube, 0.0);
    let got = est.logits(&input).unwrap().to_vec();
    let err = max_abs_diff(&got, want.as_slice().unwrap());
    assert!(err <= PARITY_TOL, "polarnet: Rust vs PyTorch max |Δ| = {err}");
    // First return = nearest non-open valid cell; all open → no-hit.
    let e = est.estimate(&input).unwrap();
    let mask = radar_ogm::ValidMask::from_geometry(&g);
    for col in 0..a {
        let expected = (0..r).find(|&row| mask.is_valid(row, col) && got[row * a + col] <= 0.0).unwrap_or(r);
        assert_eq!(e.first_return.bins()[col], expected, "column {col}");
    }
    assert_eq!(e.grid, render_hard(&e.first_return));
    assert!(e.distribution.is_none() && e.log_odds.is_none());
}

#[test]
fn temporal_graphs_parity_with_pytorch() {
    let Some(dir) = models() else { return };
    let g = geometry(dir);
    for (stem, kind) in
        [("temporal_encoder", ModelKind::TemporalEncoder), ("temporal_fusion_head", ModelKind::TemporalFusionHead)]
    {
        let mut m = OnnxModel::load(&dir.join(format!("{stem}.onnx")), kind, &g, &SessionParams::default()).unwrap();
        let x = npy(&dir.join(format!("{stem}.parity_input.npy")));
        let want = npy(&dir.join(format!("{stem}.parity_output.npy")));
        let got = m.run(x.as_slice().unwrap()).unwrap();
        let err = max_abs_diff(got, want.as_slice().unwrap());
        assert!(err <= PARITY_TOL, "{stem}: Rust vs PyTorch max |Δ| = {err}");
    }
}

#[test]
fn first_return_grid_is_the_hard_render_of_its_distribution() {
    let Some(dir) = models() else { return };
    let g = geometry(dir);
    let mut est = first_return(dir, "first_return.onnx", &g);
    let cube = parity_cube(dir, "first_return", &g);
    let input = EstimatorInput::new(&cube, 0.0);
    let e = est.estimate(&input).unwrap();
    let logits = est.logits(&input).unwrap().to_vec();
    let (r, a) = g.grid_shape();
    let want =
        FirstReturnDistribution::from_logits(ndarray::ArrayView2::from_shape((a, r + 1), &logits).unwrap()).unwrap();
    let dist = e.distribution.as_ref().expect("distribution");
    assert_eq!(dist, &want);
    assert_eq!(e.first_return, dist.argmax());
    assert_eq!(e.grid, render_hard(&dist.argmax()));
    // Visibility consistency: free… occupied, unknown… along every column.
    for col in 0..a {
        let states: Vec<CellState> = (0..r).map(|row| e.grid.get(row, col).unwrap()).collect();
        let first_not_free = states.iter().position(|s| *s != CellState::Free).unwrap_or(r);
        if first_not_free < r {
            assert_eq!(states[first_not_free], CellState::Occupied, "column {col}");
            assert!(states[first_not_free + 1..].iter().all(|s| *s == CellState::Unknown), "column {col}");
        }
    }
    let soft = FirstReturnEstimator::soft_grid(&e).unwrap();
    assert_eq!(soft, render_soft(dist));
    // estimate_into on a dirty buffer of another geometry = estimate.
    let mut buf = Estimate::empty(&PolarGeometry::compact());
    buf.log_odds = Some(ndarray::Array2::ones((3, 3)));
    est.estimate_into(&input, &mut buf).unwrap();
    assert_eq!(buf, e);
}

#[test]
fn streaming_temporal_equals_no_cache_over_a_sequence() {
    let Some(dir) = models() else { return };
    let g = geometry(dir);
    let cubes = npy(&dir.join("temporal_cubes.npy")).into_dimensionality::<ndarray::Ix4>().unwrap();
    let torch_logits = npy(&dir.join("temporal_logits.npy"));
    let mut est = TemporalEstimator::new(&temporal_params(dir), &g).unwrap();
    let mut encoder =
        OnnxModel::load(&dir.join("temporal_encoder.onnx"), ModelKind::TemporalEncoder, &g, &SessionParams::default())
            .unwrap();
    let mut head = OnnxModel::load(
        &dir.join("temporal_fusion_head.onnx"),
        ModelKind::TemporalFusionHead,
        &g,
        &SessionParams::default(),
    )
    .unwrap();
    let frames = cubes.dim().0;
    let (r, d, a) = g.cube_shape();
    // Network-layout inputs of every frame.
    let dra: Vec<Vec<f32>> = (0..frames)
        .map(|t| cubes.index_axis(ndarray::Axis(0), t).permuted_axes([1, 0, 2]).iter().copied().collect())
        .collect();
    for t in 0..frames {
        let cube = RdaCube::from_array(cubes.index_axis(ndarray::Axis(0), t).to_owned(), &g).unwrap();
        let e = est.estimate(&EstimatorInput::new(&cube, 0.1 * t as f64)).unwrap();
        let streamed = est.fusion_head().last_output().to_vec();
        // No cache: encode all three frames (warm-up: missing frames repeat the oldest).
        let idx = if t >= 2 { [t - 2, t - 1, t] } else { [0, 0, t] };
        let mut features = Vec::new();
        for &i in &idx {
            features.extend_from_slice(encoder.run(&dra[i]).unwrap());
        }
        let reference = head.run(&features).unwrap().to_vec();
        let err = max_abs_diff(&streamed, &reference);
        assert!(err <= 1e-5, "frame {t}: streaming vs no-cache max |Δ| = {err}");
        if t >= 1 {
            // The history matters: the current frame alone, three times, gives something else
            // (so the comparison above can tell a wrong cache from a right one).
            let current = encoder.run(&dra[t]).unwrap().to_vec();
            let alone: Vec<f32> = [&current, &current, &current].iter().flat_map(|f| f.iter().copied()).collect();
            let diff = max_abs_diff(head.run(&alone).unwrap(), &reference);
            assert!(diff > 1e-4, "frame {t}: history changes the output by only {diff}");
        }
        let torch = torch_logits.index_axis(ndarray::Axis(0), t);
        let err = max_abs_diff(&streamed, torch.as_slice().unwrap());
        assert!(err <= PARITY_TOL, "frame {t}: Rust vs PyTorch (no-cache) max |Δ| = {err}");
        assert_eq!(e.grid, render_hard(&e.first_return));
        assert_eq!(est.cached_frames(), (t + 1).min(3));
    }
    assert_eq!(est.encoder_runs(), frames, "one encoder run per frame");
    assert_eq!((r, d, a), (12, 8, 10));
    // A time gap clears the cache: the frame after it equals a fresh estimator's first frame.
    let cube = RdaCube::from_array(cubes.index_axis(ndarray::Axis(0), 1).to_owned(), &g).unwrap();
    let after_gap = est.estimate(&EstimatorInput::new(&cube, 100.0)).unwrap();
    assert_eq!(est.cached_frames(), 1);
    let mut fresh = TemporalEstimator::new(&temporal_params(dir), &g).unwrap();
    assert_eq!(fresh.estimate(&EstimatorInput::new(&cube, 0.0)).unwrap(), after_gap);
    est.reset();
    assert_eq!(est.cached_frames(), 0);
}

#[test]
fn learned_ism_with_one_frame_is_its_single_frame_evidence() {
    let Some(dir) = models() else { return };
    let g = geometry(dir);
    let params = LearnedIsmParams {
        inner: radar_ogm_onnx::InnerEstimator::FirstReturn(FirstReturnParams {
            model: dir.join("first_return.onnx"),
            ..Default::default()
        }),
        frames: 1,
        ..Default::default()
    };
    let mut ism = LearnedIsm::new(&params, &g).unwrap();
    let mut single = first_return(dir, "first_return.onnx", &g);
    let pose = nalgebra::Isometry3::translation(1.0, 0.0, 0.0);
    for t in 0..3 {
        let cube = noise_cube(&g, t);
        let input = EstimatorInput::new(&cube, 0.1 * t as f64).with_pose(pose);
        let e = ism.estimate(&input).unwrap();
        let soft = render_soft(single.estimate(&input).unwrap().distribution.as_ref().unwrap());
        let b = params.bounds;
        let log_odds = e.log_odds.as_ref().unwrap();
        for ((ri, ai), &l) in log_odds.indexed_iter() {
            let (occ, free, unk) = (soft.occupied[[ri, ai]], soft.free[[ri, ai]], soft.unknown[[ri, ai]]);
            let evidence = ((occ + 0.5 * unk).max(f32::MIN_POSITIVE) / (free + 0.5 * unk).max(f32::MIN_POSITIVE))
                .ln()
                .clamp(-params.max_evidence, params.max_evidence);
            assert!((ism.last_evidence()[[ri, ai]] - evidence).abs() <= 1e-6);
            let want = evidence.clamp(b.min, b.max);
            assert!((l - want).abs() <= 1e-6, "frame {t} cell ({ri}, {ai}): {l} vs {want}");
        }
        assert_eq!(e.grid, radar_ogm::render::polar::render_hard_with(&e.first_return, params.no_hit));
    }
}

#[test]
fn bad_models_are_typed_errors() {
    let Some(dir) = models() else { return };
    let g = geometry(dir);
    let tmp = tempfile::tempdir().unwrap();
    let load =
        |path: &Path| FirstReturnEstimator::new(&FirstReturnParams { model: path.into(), ..Default::default() }, &g);
    // Truncated.
    let bytes = std::fs::read(dir.join("first_return.onnx")).unwrap();
    let truncated = tmp.path().join("truncated.onnx");
    std::fs::write(&truncated, &bytes[..bytes.len() / 3]).unwrap();
    assert!(matches!(load(&truncated), Err(OnnxError::Runtime { .. })), "{:?}", load(&truncated).err());
    // Not ONNX at all.
    let text = tmp.path().join("text.onnx");
    std::fs::write(&text, "this is not a model").unwrap();
    assert!(matches!(load(&text), Err(OnnxError::Runtime { .. })));
    // Missing.
    assert!(matches!(load(&tmp.path().join("missing.onnx")), Err(OnnxError::Model { .. })));
    // Wrong geometry: the error names both.
    let e = load(&dir.join("other_geometry.onnx")).unwrap_err();
    assert!(matches!(e, OnnxError::GeometryMismatch { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("`other`") && msg.contains("`tiny-onnx`") && msg.contains("R 14") && msg.contains("R 12"),
        "{msg}"
    );
    // Wrong input name.
    let e = load(&dir.join("wrong_input_name.onnx")).unwrap_err();
    assert!(matches!(e, OnnxError::Model { .. }) && e.to_string().contains("radar_cube"), "{e}");
    // Wrong kind (a PolarNet model as first-return).
    let e = load(&dir.join("polarnet.onnx")).unwrap_err();
    assert!(e.to_string().contains("radar_ogm.kind is `polarnet`"), "{e}");
    // Through the trait's error type.
    let core: radar_ogm::Error = load(&text).unwrap_err().into();
    assert!(matches!(core, radar_ogm::Error::Plugin { .. }));
}

#[test]
fn bad_frames_are_typed_errors_and_the_estimator_recovers() {
    let Some(dir) = models() else { return };
    let g = geometry(dir);
    let good = parity_cube(dir, "first_return", &g);
    let mut nan = good.clone();
    nan.as_slice_mut()[17] = f32::NAN;
    let mut negative = good.clone();
    negative.as_slice_mut()[17] = -0.5;
    let mut bigger_spec = g.spec().clone();
    bigger_spec.range_bins += 1;
    let wrong = RdaCube::zeros(&PolarGeometry::from_spec(bigger_spec).unwrap());
    let mut estimators: Vec<Box<dyn OccupancyEstimator>> = vec![
        Box::new(first_return(dir, "first_return.onnx", &g)),
        Box::new(
            PolarNetEstimator::new(&PolarNetParams { model: dir.join("polarnet.onnx"), ..Default::default() }, &g)
                .unwrap(),
        ),
        Box::new(TemporalEstimator::new(&temporal_params(dir), &g).unwrap()),
    ];
    for est in &mut estimators {
        let reference = est.estimate(&EstimatorInput::new(&good, 0.0)).unwrap();
        est.reset();
        let e = est.estimate(&EstimatorInput::new(&nan, 0.0)).unwrap_err();
        assert!(matches!(e, radar_ogm::Error::NonFinite { .. }), "{}: {e}", est.name());
        assert!(e.to_string().contains("range 0, doppler 1, azimuth 7"), "{e}");
        let e = est.estimate(&EstimatorInput::new(&wrong, 0.0)).unwrap_err();
        assert!(matches!(e, radar_ogm::Error::Shape { .. }), "{}: {e}", est.name());
        let e = est.estimate(&EstimatorInput::new(&good, f64::NAN)).unwrap_err();
        assert!(matches!(e, radar_ogm::Error::NonFinite { .. }), "{}: {e}", est.name());
        let e = est.estimate(&EstimatorInput::new(&negative, 0.0)).unwrap_err();
        assert!(matches!(e, radar_ogm::Error::InvalidValue { .. }), "{}: {e}", est.name());
        assert!(e.to_string().contains("range 0, doppler 1, azimuth 7") && e.to_string().contains("-0.5"), "{e}");
        // Usable on the next good frame, and unaffected by the bad ones.
        assert_eq!(est.estimate(&EstimatorInput::new(&good, 0.0)).unwrap(), reference, "{}", est.name());
    }
}

fn registry() -> EstimatorRegistry {
    let mut r = EstimatorRegistry::new();
    radar_ogm_onnx::register(&mut r);
    r
}

#[test]
fn registry_builds_all_four_and_rejects_bad_params() {
    let Some(dir) = models() else { return };
    let g = geometry(dir);
    let reg = registry();
    assert_eq!(reg.names(), ["first-return", "learned-ism", "polarnet", "temporal"]);
    let d = dir.display();
    let configs = [
        format!(
            r#"{{"kind": "first-return", "params": {{"model": "{d}/first_return_dmax.onnx", "session": {{"intra_threads": 1, "optimization": "basic"}}}}}}"#
        ),
        format!(r#"{{"kind": "polarnet", "params": {{"model": "{d}/polarnet.onnx", "open_threshold": 0.6}}}}"#),
        format!(
            r#"{{"kind": "temporal", "params": {{"encoder": "{d}/temporal_encoder.onnx", "fusion_head": "{d}/temporal_fusion_head.onnx"}}}}"#
        ),
        format!(
            r#"{{"kind": "learned-ism", "params": {{"frames": 3, "inner": {{"kind": "temporal", "params": {{"encoder": "{d}/temporal_encoder.onnx", "fusion_head": "{d}/temporal_fusion_head.onnx"}}}}}}}}"#
        ),
    ];
    for c in &configs {
        let mut est = reg.build_from_json(c, &g).unwrap_or_else(|e| panic!("{c}: {e}"));
        est.estimate(&EstimatorInput::new(&noise_cube(&g, 3), 0.0)).unwrap();
    }
    let bad = [
        (
            format!(r#"{{"kind": "polarnet", "params": {{"model": "{d}/polarnet.onnx", "open_threshold": 1.5}}}}"#),
            "polarnet.open_threshold",
        ),
        (r#"{"kind": "first-return", "params": {"model": ""}}"#.to_string(), "first-return.model"),
        (
            format!(
                r#"{{"kind": "first-return", "params": {{"model": "{d}/first_return.onnx", "session": {{"intra_threads": 100000}}}}}}"#
            ),
            "first-return.session.intra_threads",
        ),
        (r#"{"kind": "learned-ism", "params": {"frames": 0}}"#.to_string(), "learned-ism.frames"),
        (r#"{"kind": "temporal", "params": {"max_gap_s": -1}}"#.to_string(), "temporal.max_gap_s"),
    ];
    for (c, field) in &bad {
        match reg.build_from_json(c, &g) {
            Err(radar_ogm::Error::InvalidParams { field: f, .. }) => assert_eq!(&f, field, "{c}"),
            other => panic!("{c}: expected InvalidParams for {field}, got {:?}", other.err()),
        }
    }
    // Unknown fields are refused.
    let e = reg.build_from_json(r#"{"kind": "polarnet", "params": {"modle": "x"}}"#, &g).err().unwrap();
    assert!(e.to_string().contains("modle"), "{e}");
}

#[test]
fn conformance_suite() {
    let Some(dir) = models() else { return };
    let g = geometry(dir);
    // No accuracy floor: the test models carry random weights (training/export_test_models.py),
    // so they answer the fixtures arbitrarily; the floor is for estimators that can read a cube.
    let hard = ConformanceOptions { require_grid_is_hard_render: true, accuracy: None, ..Default::default() };
    let mut fr = first_return(dir, "first_return.onnx", &g);
    check_estimator_with(&mut fr, &g, &hard).unwrap_or_else(|e| panic!("{e}"));
    let mut pn =
        PolarNetEstimator::new(&PolarNetParams { model: dir.join("polarnet.onnx"), ..Default::default() }, &g).unwrap();
    check_estimator_with(&mut pn, &g, &hard).unwrap_or_else(|e| panic!("{e}"));
    let mut tp = TemporalEstimator::new(&temporal_params(dir), &g).unwrap();
    check_estimator_with(&mut tp, &g, &hard).unwrap_or_else(|e| panic!("{e}"));
    let params = LearnedIsmParams {
        inner: radar_ogm_onnx::InnerEstimator::FirstReturn(FirstReturnParams {
            model: dir.join("first_return.onnx"),
            ..Default::default()
        }),
        frames: 4,
        ..Default::default()
    };
    let mut ism = LearnedIsm::new(&params, &g).unwrap();
    let untrained = ConformanceOptions { accuracy: None, ..Default::default() };
    let report = check_estimator_with(&mut ism, &g, &untrained).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(report.frames, untrained.fixtures.len(), "every fixture estimated");
    assert_eq!(report.with_log_odds, report.frames);
}
