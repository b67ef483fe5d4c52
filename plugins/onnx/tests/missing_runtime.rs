//! A missing ONNX Runtime library is a typed error naming the fix, never a panic. Its own test
//! binary: the runtime is loaded (or not) once per process.

use radar_ogm::{EstimatorRegistry, PolarGeometry};
use radar_ogm_onnx::{FirstReturnEstimator, FirstReturnParams, OnnxError, SETUP_COMMAND};

#[test]
fn missing_library_is_a_typed_error_naming_the_setup_command() {
    let dir = tempfile::tempdir().unwrap();
    // A file that exists but is no shared library, then (same process) the cached outcome.
    let fake = dir.path().join("libonnxruntime.so.1.31.1");
    std::fs::write(&fake, b"not a library").unwrap();
    std::env::set_var("ORT_DYLIB_PATH", &fake);
    let e = radar_ogm_onnx::runtime::environment().unwrap_err();
    assert!(matches!(e, OnnxError::RuntimeUnavailable { .. }), "{e}");
    let msg = e.to_string();
    assert!(msg.contains(SETUP_COMMAND) && msg.contains(&fake.display().to_string()), "{msg}");
    assert!(!radar_ogm_onnx::runtime::is_available());
    // Building an estimator fails the same way, through the trait's error type too.
    let g = PolarGeometry::compact();
    let model = dir.path().join("m.onnx");
    std::fs::write(&model, b"x").unwrap();
    let e =
        FirstReturnEstimator::new(&FirstReturnParams { model: model.clone(), ..Default::default() }, &g).unwrap_err();
    assert!(matches!(e, OnnxError::RuntimeUnavailable { .. }), "{e}");
    let mut reg = EstimatorRegistry::new();
    radar_ogm_onnx::register(&mut reg);
    let json = format!(r#"{{"kind": "first-return", "params": {{"model": "{}"}}}}"#, model.display());
    let e = reg.build_from_json(&json, &g).err().unwrap();
    assert!(e.to_string().contains(SETUP_COMMAND), "{e}");
}
