//! The trained models shipped in `models/` (compact geometry): each one listed in
//! `models/SHIPPED` loads against the compact `PolarGeometry` with its contract checked, and its
//! Rust output on the fixed parity input saved at export equals PyTorch's to 1e-4.
//!
//! A model listed in `models/SHIPPED` but missing, or missing its parity fixtures, fails the
//! test: the list is the promise the README and the comparison make.

mod common;

use std::path::PathBuf;

use common::{max_abs_diff, npy, runtime_available, workspace};
use radar_ogm::SensorConfig;
use radar_ogm_onnx::{ModelKind, OnnxModel, SessionParams};

const PARITY_TOL: f32 = 1e-4;

fn kind_of(stem: &str) -> ModelKind {
    if stem.ends_with("_encoder") {
        ModelKind::TemporalEncoder
    } else if stem.ends_with("_fusion_head") {
        ModelKind::TemporalFusionHead
    } else if stem.starts_with("polarnet") {
        ModelKind::PolarNet
    } else {
        ModelKind::FirstReturn
    }
}

#[test]
fn shipped_models_match_pytorch_on_their_parity_fixtures() {
    let dir: PathBuf = workspace().join("models");
    let list = std::fs::read_to_string(dir.join("SHIPPED")).expect("models/SHIPPED lists the shipped models");
    let stems: Vec<&str> =
        list.lines().map(|l| l.split('#').next().unwrap_or("").trim()).filter(|l| !l.is_empty()).collect();
    assert!(!stems.is_empty(), "models/SHIPPED is empty");
    for stem in &stems {
        for ext in ["onnx", "card.json", "parity_input.npy", "parity_output.npy"] {
            let p = dir.join(format!("{stem}.{ext}"));
            assert!(p.is_file(), "models/SHIPPED lists `{stem}` but {} is missing", p.display());
        }
    }
    if !runtime_available() {
        return;
    }
    let g = SensorConfig::by_name("compact").unwrap().geometry().unwrap();
    for stem in stems {
        let mut m = OnnxModel::load(&dir.join(format!("{stem}.onnx")), kind_of(stem), &g, &SessionParams::default())
            .unwrap_or_else(|e| panic!("{stem}: {e}"));
        let x = npy(&dir.join(format!("{stem}.parity_input.npy")));
        let want = npy(&dir.join(format!("{stem}.parity_output.npy")));
        let got = m.run(x.as_slice().expect("contiguous parity input")).unwrap_or_else(|e| panic!("{stem}: {e}"));
        let err = max_abs_diff(got, want.as_slice().expect("contiguous parity output"));
        println!("{stem}: Rust vs PyTorch max |Δ| = {err:.2e}");
        assert!(err <= PARITY_TOL, "{stem}: Rust vs PyTorch max |Δ| = {err} > {PARITY_TOL}");
    }
}
