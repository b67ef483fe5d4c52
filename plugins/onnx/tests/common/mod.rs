//! Test support: the exported tiny models and the runtime, found per DESIGN.md §6.
//!
//! Models are exported by `training/export_test_models.py` (random weights, tiny geometry)
//! with the Python of `RADAR_OGM_PYTHON`, else the project `.venv`, else `python3`. Where
//! Python (with torch and radar_ogm_train) or ONNX Runtime is missing, a test prints a loud
//! SKIPPED line and returns — unless it runs in CI (`CI=true`, exported by
//! `scripts/test-all.sh`, hence `.ci/run`), where absence is a failure
//! (`radar_ogm::testkit::prerequisite_missing`).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use ndarray::{Array3, ArrayD};
use radar_ogm::{PolarGeometry, RdaCube};

pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().expect("workspace root")
}

pub fn skip(what: &str) {
    radar_ogm::testkit::prerequisite_missing("radar-ogm-onnx test", what);
}

fn python() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("RADAR_OGM_PYTHON").filter(|p| !p.is_empty()) {
        return Some(PathBuf::from(p));
    }
    let venv = workspace().join(".venv/bin/python");
    if venv.exists() {
        return Some(venv);
    }
    Some(PathBuf::from("python3"))
}

fn export() -> Result<PathBuf, String> {
    let python = python().ok_or("no Python")?;
    let root = workspace();
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    // Earlier runs' exports (one directory per process, ~0.5 MB) older than an hour go.
    if let Ok(entries) = std::fs::read_dir(&tmp) {
        for e in entries.flatten() {
            let old = e.metadata().and_then(|m| m.modified()).ok().and_then(|t| t.elapsed().ok());
            if e.file_name().to_string_lossy().starts_with("onnx-test-models-")
                && old.is_some_and(|age| age.as_secs() > 3600)
            {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
    let out = tmp.join(format!("onnx-test-models-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let status = Command::new(&python)
        .arg(root.join("training/export_test_models.py"))
        .arg(&out)
        .env("PYTHONPATH", root.join("training"))
        .output()
        .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
    if !status.status.success() {
        return Err(format!(
            "{} training/export_test_models.py failed: {}",
            python.display(),
            String::from_utf8_lossy(&status.stderr).lines().last().unwrap_or("")
        ));
    }
    Ok(out)
}

static MODELS: OnceLock<Result<PathBuf, String>> = OnceLock::new();

/// The directory of exported test models, or `None` (after a loud skip message) when Python or
/// ONNX Runtime is unavailable and the tests are not required.
pub fn runtime_available() -> bool {
    match radar_ogm_onnx::runtime::environment() {
        Ok(_) => true,
        Err(e) => {
            skip(&format!("ONNX Runtime is not available: {e}"));
            false
        }
    }
}

/// The directory of exported test models, or `None` (after a loud skip message) when Python or
/// ONNX Runtime is unavailable and the tests are not required.
pub fn models() -> Option<&'static Path> {
    if let Err(e) = radar_ogm_onnx::runtime::environment() {
        skip(&format!("ONNX Runtime is not available: {e}"));
        return None;
    }
    match MODELS.get_or_init(export) {
        Ok(p) => Some(p),
        Err(e) => {
            skip(&format!("the test models could not be exported: {e}"));
            None
        }
    }
}

pub fn geometry(dir: &Path) -> PolarGeometry {
    let text = std::fs::read_to_string(dir.join("geometry.json")).expect("geometry.json");
    serde_json::from_str(&text).expect("geometry JSON")
}

pub fn npy(path: &Path) -> ArrayD<f32> {
    radar_ogm::npy::read::<f32, ndarray::IxDyn>(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A (D, R, A) network-layout array → an (R, D, A) cube.
pub fn cube_from_dra(dra: ndarray::ArrayView3<'_, f32>, geometry: &PolarGeometry) -> RdaCube {
    let rda: Array3<f32> = dra.permuted_axes([1, 0, 2]).as_standard_layout().to_owned();
    RdaCube::from_array(rda, geometry).expect("cube")
}

pub fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len(), "lengths differ");
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}
