//! The baselines plugin: conformance of all three estimators, the prior's median rule and file
//! checks, the oracle's look-up, the registry.

use radar_ogm::render::polar::render_hard;
use radar_ogm::testkit::{check_estimator_with, fixtures, ConformanceOptions};
use radar_ogm::{EstimatorConfig, EstimatorInput, EstimatorRegistry, FirstReturn, OccupancyEstimator, PolarGeometry};
use radar_ogm_baselines::{
    always_no_hit, fit_column_prior, AlwaysNoHit, BaselinesError, ColumnPrior, ColumnPriorEstimator, ColumnPriorParams,
    Oracle,
};

/// The suite's shape, determinism and buffer checks. No accuracy floor: these estimators do not
/// read the cube by design (a constant, a per-column prior, the labels), which is exactly what the
/// floor rejects — `ignoring_the_cube_fails_the_default_floor` shows it does.
fn strict() -> ConformanceOptions {
    ConformanceOptions { require_grid_is_hard_render: true, accuracy: None, ..ConformanceOptions::default() }
}

#[test]
fn ignoring_the_cube_fails_the_default_floor() {
    let g = PolarGeometry::compact();
    let failure = radar_ogm::testkit::check_estimator(&mut AlwaysNoHit::new(&g), &g).unwrap_err();
    assert!(failure.failures.iter().all(|f| f.starts_with("accuracy:")), "{failure}");
    assert!(failure.failures.iter().any(|f| f.contains("wall fixture")), "{failure}");
}

#[test]
fn always_no_hit_conforms_and_predicts_no_hit_everywhere() {
    let g = PolarGeometry::compact();
    let mut e = AlwaysNoHit::new(&g);
    check_estimator_with(&mut e, &g, &strict()).unwrap();
    let cube = fixtures::cube(&g, fixtures::FixtureKind::Wall);
    let est = e.estimate(&EstimatorInput::new(&cube, 0.0)).unwrap();
    assert!(est.first_return.bins().iter().all(|&b| b == g.range_bins()));
    assert_eq!(est.first_return, always_no_hit(&g));
}

#[test]
fn column_prior_is_the_lower_median_per_column() {
    let g = PolarGeometry::compact();
    let (r, a) = g.grid_shape();
    // Column c of label k is (k·7 + c) mod (R + 1): the lower median of 4 values per column.
    let labels: Vec<FirstReturn> =
        (0..4).map(|k| FirstReturn::new((0..a).map(|c| (k * 7 + c) % (r + 1)).collect(), r).unwrap()).collect();
    let refs: Vec<&FirstReturn> = labels.iter().collect();
    let prior = fit_column_prior(&refs, &g).unwrap();
    for c in 0..a {
        let mut col: Vec<usize> = labels.iter().map(|l| l.bins()[c]).collect();
        col.sort_unstable();
        assert_eq!(prior.bins()[c], col[1], "column {c}");
    }
    assert!(matches!(fit_column_prior(&[], &g), Err(BaselinesError::NoTrainingFrames)));
}

#[test]
fn column_prior_file_round_trips_and_refuses_another_geometry() {
    let g = PolarGeometry::compact();
    let label = fixtures::wall_first_return(&g);
    let prior = ColumnPrior::fit(&[&label], &g, serde_json::json!({"test": true})).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("column_prior.json");
    prior.save(&path).unwrap();
    let mut e = ColumnPriorEstimator::new(&ColumnPriorParams { model: path.clone() }, &g).unwrap();
    check_estimator_with(&mut e, &g, &strict()).unwrap();
    let cube = fixtures::cube(&g, fixtures::FixtureKind::NoiseFloor);
    let est = e.estimate(&EstimatorInput::new(&cube, 0.0)).unwrap();
    assert_eq!(est.first_return, label);
    assert_eq!(est.grid, render_hard(&label));

    let err = ColumnPriorEstimator::new(&ColumnPriorParams { model: path.clone() }, &PolarGeometry::radelft())
        .unwrap_err()
        .to_string();
    assert!(err.contains("fitted for geometry `compact`") && err.contains("column_prior.json"), "{err}");
    let mut bad = prior.clone();
    bad.first_return[3] = g.range_bins() + 1;
    bad.save(&path).unwrap();
    let err = ColumnPriorEstimator::new(&ColumnPriorParams { model: path.clone() }, &g).unwrap_err().to_string();
    assert!(err.contains("first_return[3]"), "{err}");
    let missing = ColumnPriorParams { model: dir.path().join("nope.json") };
    let err = ColumnPriorEstimator::new(&missing, &g).unwrap_err().to_string();
    assert!(err.contains("nope.json"), "{err}");
}

#[test]
fn oracle_answers_with_the_label_of_the_matching_timestamp_only() {
    let g = PolarGeometry::compact();
    let (r, a) = g.grid_shape();
    // The conformance fixtures come at t = 0.0, 0.1, 0.2, …
    let labels: Vec<FirstReturn> =
        (0..8).map(|k| FirstReturn::new((0..a).map(|c| (k * 5 + c) % (r + 1)).collect(), r).unwrap()).collect();
    let times: Vec<f64> = (0..8).map(|k| k as f64 * 0.1).collect();
    let mut oracle = Oracle::new(&g, "memory", times, labels.clone(), 1e-6).unwrap();
    check_estimator_with(&mut oracle, &g, &strict()).unwrap();
    let cube = fixtures::cube(&g, fixtures::FixtureKind::NoiseFloor);
    for (k, label) in labels.iter().enumerate().rev() {
        let est = oracle.estimate(&EstimatorInput::new(&cube, k as f64 * 0.1)).unwrap();
        assert_eq!(&est.first_return, label, "frame {k}");
    }
    let err = oracle.estimate(&EstimatorInput::new(&cube, 0.05)).unwrap_err().to_string();
    assert!(err.contains("no label at timestamp 0.05"), "{err}");
    assert!(Oracle::new(&g, "m", vec![0.0, 0.0], labels[..2].to_vec(), 0.0).is_err(), "non-increasing times");
}

#[test]
fn register_adds_the_two_baselines_and_diagnostics_adds_the_oracle() {
    let mut registry = EstimatorRegistry::new();
    radar_ogm_baselines::register(&mut registry);
    assert_eq!(registry.names(), vec!["always-no-hit", "column-prior"]);
    let g = PolarGeometry::compact();
    let e = registry.build(&EstimatorConfig { kind: "always-no-hit".into(), params: serde_json::Value::Null }, &g);
    assert_eq!(e.unwrap().name(), "always-no-hit");
    let bad = EstimatorConfig { kind: "always-no-hit".into(), params: serde_json::json!({"x": 1}) };
    assert!(registry.build(&bad, &g).is_err());
    radar_ogm_baselines::register_diagnostics(&mut registry);
    assert!(registry.names().contains(&"oracle".to_string()));
    let err = registry.build_from_json(r#"{"kind": "oracle"}"#, &g).err().unwrap().to_string();
    assert!(err.contains("oracle.scene"), "{err}");
}
