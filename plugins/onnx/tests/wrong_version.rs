//! A runtime library of another version than the pinned 1.31.x is refused with a typed error
//! naming both versions and the fix. Own test binary: the runtime is loaded once per process.

use radar_ogm_onnx::{OnnxError, SETUP_COMMAND};

#[test]
fn other_version_is_refused_before_loading() {
    let dir = tempfile::tempdir().unwrap();
    let lib = dir.path().join("libonnxruntime.so.1.20.0");
    std::fs::write(&lib, b"never loaded: refused by its version").unwrap();
    std::env::set_var("ORT_DYLIB_PATH", &lib);
    let e = radar_ogm_onnx::runtime::environment().unwrap_err();
    assert!(matches!(e, OnnxError::RuntimeUnavailable { .. }), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("1.20.0") && msg.contains("pins 1.31.1") && msg.contains(SETUP_COMMAND), "{msg}");
    assert!(radar_ogm_onnx::runtime::loaded_library().is_none());
}
