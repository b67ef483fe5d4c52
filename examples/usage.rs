//! The README's usage example: simulate a short sequence, label it from LiDAR, run the
//! classical estimator built by name from the registry through the frame pipeline, and print
//! the metrics, the time per stage and the skipped frames.
//!
//! `cargo run --release --example usage`

use radar_ogm::labels::{LabelParams, Labeler};
use radar_ogm::metrics::MetricsReport;
use radar_ogm::pipeline::Pipeline;
use radar_ogm::prelude::*;
use radar_ogm_patchwork::Patchwork;
use radar_ogm_sim::{SimConfig, SimSource};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut source = SimSource::new(SimConfig { frames: 30, ..SimConfig::default() })?; // compact, urban canyon
    let geometry = source.geometry().clone();
    let mut registry = EstimatorRegistry::new();
    radar_ogm_cfar::register(&mut registry);
    let mut estimator = registry.build_from_json(r#"{"kind": "cfar-ism"}"#, &geometry)?;
    let mut labeler = Labeler::new(LabelParams::default(), geometry.clone(), Box::new(Patchwork::with_defaults()))?; // LiDAR supervision
    labeler.set_radar_from_lidar(source.radar_extrinsic().inverse() * source.lidar_extrinsic());
    // source → (frontend, for ADC frames) → estimator → metrics; every skipped frame is counted.
    let report = Pipeline::new(&mut *estimator, &mut labeler).run(&mut source)?;
    let mut table = MetricsReport::new(geometry.name());
    table.push(report.summary()?);
    println!("{table}");
    println!("per frame: {}", report.mean_times());
    print!("{}", report.skip_summary());
    Ok(())
}
