//! The learned ISM against its single-frame model on one scene folder (DESIGN.md §4, with
//! `first_return.npy` labels), both through the frame pipeline and scored on the valid mask:
//! `first-return` alone, then `learned-ism` (the model's soft rendering as per-frame evidence in
//! the odometry-warped log-odds accumulator) for each K given.
//!
//! ```sh
//! cargo run --release -p radar-ogm-onnx --example learned_ism_compare -- \
//!     data/sim/scene_6 [models/first_return.onnx] [1,5,25]
//! ```
use std::path::PathBuf;

use radar_ogm::dataset::SceneReader;
use radar_ogm::pipeline::{Pipeline, SceneLabels};
use radar_ogm::{EstimatorRegistry, FrameSource};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene = PathBuf::from(args.first().ok_or("usage: SCENE_DIR [MODEL.onnx] [K,K,…]")?);
    let model = PathBuf::from(args.get(1).map(String::as_str).unwrap_or("models/first_return.onnx"));
    let ks: Vec<usize> =
        args.get(2).map(String::as_str).unwrap_or("1,5,25").split(',').map(str::parse).collect::<Result<_, _>>()?;
    let mut registry = EstimatorRegistry::new();
    radar_ogm_onnx::register(&mut registry);
    let model_json = serde_json::to_value(&model)?;
    let mut configs = vec![(
        "first-return".to_string(),
        serde_json::json!({"kind": "first-return", "params": {"model": model_json}}),
    )];
    for k in ks {
        configs.push((
            format!("learned-ism K={k}"),
            serde_json::json!({"kind": "learned-ism", "params": {
                "inner": {"kind": "first-return", "params": {"model": model_json}}, "frames": k}}),
        ));
    }
    println!(
        "{:<20} {:>8} {:>8} {:>8} {:>9} {:>7} {:>9}",
        "method", "IoU_free", "IoU_unf", "mIoU", "MAE [m]", "frames", "ms/frame"
    );
    for (name, json) in configs {
        let mut source = SceneReader::open(&scene)?;
        let mut labels = SceneLabels::from_scene(&source)?;
        let mut estimator = registry.build_from_json(&json.to_string(), source.geometry())?;
        let report = Pipeline::new(estimator.as_mut(), &mut labels).run(&mut source)?;
        let s = report.summary()?;
        println!(
            "{name:<20} {:>8.3} {:>8.3} {:>8.3} {:>9.2} {:>7} {:>9.2}",
            s.iou_free,
            s.iou_unfree,
            s.miou,
            s.mae_m,
            report.frames.len(),
            report.mean_times().estimate_ms
        );
        if !report.skipped.is_empty() {
            println!("  skipped: {}", report.skip_summary());
        }
    }
    Ok(())
}
