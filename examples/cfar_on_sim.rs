//! End to end on simulated sequences: the `cfar-ism` estimator on the simulator's test scene
//! (preset `junction-traffic`, scene 6 — the thesis' test split) in both shipped geometries,
//! labelled from the simulated LiDAR by the core's label pipeline, scored with the core metrics
//! (thesis §3.2.4) over the valid mask.
//!
//! `cargo run --release --example cfar_on_sim [compact_frames] [radelft_frames]` (defaults 60
//! and 30). The estimator gets the source's (noisy) odometry interpolated at each radar
//! timestamp, and the source's radar extrinsic. Four variants share one simulated pass (the
//! frame pipeline, `radar_ogm::pipeline`, runs one estimator per pass; see `examples/usage.rs`),
//! so this loop feeds them by hand — and still refuses, rather than skips, a frame it cannot use.
//!
//! It lives in the root `examples/` because it uses two plugins (cfar and sim), and a plugin
//! depends on the core only.

use std::time::Instant;

use radar_ogm::labels::{LabelParams, Labeler};
use radar_ogm::metrics::{Evaluator, MetricsReport, SequenceMetrics};
use radar_ogm::{EstimatorInput, FrameSource, OccupancyEstimator, RadarData};
use radar_ogm_cfar::{CfarIsm, CfarIsmParams, NoHitRendering};
use radar_ogm_patchwork::Patchwork;
use radar_ogm_sim::scene::Preset;
use radar_ogm_sim::{SimConfig, SimSource};

fn run(geometry: &str, frames: usize) -> Result<(), Box<dyn std::error::Error>> {
    let config =
        SimConfig { geometry: geometry.into(), preset: Preset::JunctionTraffic, frames, ..SimConfig::default() };
    let mut source = SimSource::new(config)?;
    let g = source.geometry().clone();
    let mut labeler = Labeler::new(LabelParams::default(), g.clone(), Box::new(Patchwork::with_defaults()))?;
    labeler.set_radar_from_lidar(source.radar_extrinsic().inverse() * source.lidar_extrinsic());
    let evaluator = Evaluator::for_geometry(&g)?;
    let variants = [
        ("cfar-ism (K=25, no-hit unknown)", CfarIsmParams::default()),
        ("cfar-ism (K=25, no-hit free)", CfarIsmParams { no_hit: NoHitRendering::Free, ..CfarIsmParams::default() }),
        ("cfar-ism (K=1, no-hit unknown)", CfarIsmParams { frames: 1, ..CfarIsmParams::default() }),
        // Same as the first, but fed a frozen pose: the history is summed without motion
        // compensation (shows what the warping contributes).
        ("cfar-ism (K=25, no warping)", CfarIsmParams::default()),
    ];
    let frozen = variants.len() - 1;
    let mut estimators: Vec<CfarIsm> = variants.iter().map(|(_, p)| CfarIsm::new(*p, &g)).collect::<Result<_, _>>()?;
    let mut sequences: Vec<SequenceMetrics> = variants.iter().map(|(n, _)| SequenceMetrics::new(*n)).collect();
    let (extrinsic, start) = (source.radar_extrinsic(), Instant::now());
    let mut estimate_time = 0.0;
    while let Some(frame) = source.next_frame()? {
        let RadarData::Cube(cube) = &frame.radar else {
            return Err(format!("frame {}: the simulator was asked for cubes", frame.index).into());
        };
        let Some(sweep) = frame.lidar.as_ref() else {
            return Err(format!("frame {} has no LiDAR sweep to label", frame.index).into());
        };
        let target = labeler.label_sweep(&sweep.cloud)?.first_return;
        let pose = source.odometry().pose_at(frame.timestamp).ok();
        let input = EstimatorInput { cube, timestamp: frame.timestamp, vehicle_pose: pose, radar_extrinsic: extrinsic };
        let frozen_input = EstimatorInput { vehicle_pose: Some(nalgebra::Isometry3::identity()), ..input };
        for (i, (est, seq)) in estimators.iter_mut().zip(sequences.iter_mut()).enumerate() {
            let t0 = Instant::now();
            let estimate = est.estimate(if i == frozen { &frozen_input } else { &input })?;
            estimate_time += t0.elapsed().as_secs_f64();
            seq.push(evaluator.estimate(&estimate, &target)?);
        }
    }
    let mut report = MetricsReport::new(g.name());
    for seq in &sequences {
        report.push_sequence(seq)?;
    }
    println!(
        "== {} ({} frames of junction-traffic, {:.1} s total, {:.1} ms per estimate) ==",
        g.describe(),
        frames,
        start.elapsed().as_secs_f64(),
        estimate_time / (frames * variants.len()).max(1) as f64 * 1e3
    );
    println!("{report}");
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1).map(|a| a.parse::<usize>());
    let compact = args.next().transpose()?.unwrap_or(60);
    let radelft = args.next().transpose()?.unwrap_or(30);
    run("compact", compact)?;
    run("radelft", radelft)?;
    Ok(())
}
