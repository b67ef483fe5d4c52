//! The README's usage example: simulate a short sequence, label it from LiDAR, run the
//! classical estimator built by name from the registry, and print the metrics.
//!
//! `cargo run --release --example usage`

use radar_ogm::labels::{LabelParams, Labeler};
use radar_ogm::metrics::{Evaluator, MetricsReport, SequenceMetrics};
use radar_ogm::prelude::*;
use radar_ogm_sim::{SimConfig, SimSource};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut source = SimSource::new(SimConfig { frames: 30, ..SimConfig::default() })?; // compact, urban canyon
    let geometry = source.geometry().clone();
    let mut registry = EstimatorRegistry::new();
    radar_ogm_cfar::register(&mut registry);
    let mut estimator = registry.build_from_json(r#"{"kind": "cfar-ism"}"#, &geometry)?;
    let mut labeler = Labeler::new(LabelParams::default(), geometry.clone())?;
    labeler.set_radar_from_lidar(source.radar_extrinsic().inverse() * source.lidar_extrinsic());
    let (evaluator, mut sequence) = (Evaluator::for_geometry(&geometry)?, SequenceMetrics::new(estimator.name()));
    while let Some(frame) = source.next_frame()? {
        let (RadarData::Cube(cube), Some(sweep)) = (&frame.radar, &frame.lidar) else { continue };
        let target = labeler.label_sweep(&sweep.cloud)?.first_return; // LiDAR supervision
        let input = EstimatorInput::new(cube, frame.timestamp)
            .with_pose(source.odometry().pose_at(frame.timestamp)?)
            .with_extrinsic(source.radar_extrinsic());
        let estimate = estimator.estimate(&input)?; // first return + three-state grid
        sequence.push(evaluator.estimate(&estimate, &target)?);
    }
    let mut report = MetricsReport::new(geometry.name());
    report.push_sequence(&sequence)?;
    println!("{report}");
    Ok(())
}
