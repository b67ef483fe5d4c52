//! `radar-ogm simulate`: Write a synthetic dataset (DESIGN.md §4) of N scenes × M frames.
//!
//! One folder per scene, `scene_1` … `scene_N`, preset by scene number (1 open-road,
//! 2 suburban-trees, 3 urban-canyon, 4 campus-cyclists, 5 parking-lot, 6 junction-traffic,
//! 7 mixed; split train 1, 3, 4, 5, 7 / val 2 / test 6). Each holds `cubes.npy`,
//! `timestamps.npy`, `poses.npy` (the noisy odometry at the radar timestamps), `scene.json`,
//! the LiDAR sweeps under `lidar/` (`--save-lidar`, on by default, so `radar-ogm label` can
//! relabel them) and `first_return.npy` / `valid_mask.npy`: with `--labels lidar` (the
//! default) from the LiDAR label pipeline (`radar_ogm::labels::Labeler`: Patchwork++, local
//! ground plane, 0.1–2.5 m band), as for RaDelft; with `--labels truth` from the simulator's
//! per-point truth with the same rule on the true road height; `--labels none` writes none.
//!
//! `--radar-level cube` (the default) synthesises cubes directly; `--radar-level adc`
//! synthesises ADC frames, writes them to `adc/NNNNNN.npy` (complex64 (samples, loops,
//! channels)) and makes the cubes with the project's frontend
//! (`radar_ogm_frontend::CascadeFrontend`, default parameters). A `radar_level` in `--config`
//! is used unless the flag is given.

use std::path::PathBuf;

use anyhow::Context;
use clap::ArgAction;
use indicatif::{ProgressBar, ProgressStyle};

use radar_ogm::adc::AdcFrame;
use radar_ogm::dataset::{pose_to_row, write_labels, SceneMeta, SceneWriter};
use radar_ogm::frontend::RadarFrontend;
use radar_ogm::geometry::SensorConfig;
use radar_ogm::labels::LabelParams;
use radar_ogm::{FirstReturn, FrameSource, LidarSweep, PointCloud, RdaCube, ValidMask};
use radar_ogm_frontend::{CascadeFrontend, FrontendParams};
use radar_ogm_sim::realism::first_return_from_truth;
use radar_ogm_sim::scene::presets::Split;
use radar_ogm_sim::scene::Preset;
use radar_ogm_sim::{RadarLevel, SimConfig, SimSource};

/// Radar synthesis level on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// Cube-level synthesis.
    Cube,
    /// ADC frames through the frontend.
    Adc,
}

/// Write a synthetic dataset (DESIGN.md §4) of N scenes × M frames.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Radar geometry: `compact` or `radelft`.
    #[arg(long, default_value = "compact")]
    pub geometry: String,
    /// Number of scenes (1..7): scenes 1..N.
    #[arg(long, default_value_t = 7)]
    pub scenes: usize,
    /// Frames per scene.
    #[arg(long, default_value_t = 100)]
    pub frames: usize,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Save the LiDAR sweeps (`lidar/NNNNNN.npy`, LiDAR frame).
    #[arg(long, default_value_t = true, action = ArgAction::Set)]
    pub save_lidar: bool,
    /// Labels to write: `lidar` (the LiDAR label pipeline), `truth` (the simulator's point
    /// truth) or `none`.
    #[arg(long, default_value = "lidar")]
    pub labels: String,
    /// Radar synthesis level: `cube` (direct) or `adc` (ADC frames → frontend → cubes, and
    /// `adc/NNNNNN.npy`). Default: the config's `radar_level` (cube without `--config`).
    #[arg(long, value_enum)]
    pub radar_level: Option<Level>,
    /// Optional JSON file with a base `SimConfig` (geometry, preset, seed and frames are
    /// overridden by the flags).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Write only these scene numbers (comma-separated, each in 1..N); default all of 1..N.
    /// A scene's world depends only on its preset and the seed, so `--only 6` writes the same
    /// `scene_6` as a full run.
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<usize>,
    /// Overwrite scene folders left by an earlier run: each `scene_N` this run writes is removed
    /// first. Without it, an existing non-empty `scene_N` is refused (its stale files — another
    /// frame count's labels, sweeps beyond the new last frame — would be mixed with the new ones).
    #[arg(long)]
    pub force: bool,
}

/// Refuse (or, with `force`, remove) the scene folders of an earlier run that this run would
/// write into; checked for every scene before anything is written.
fn prepare_scene_dirs(out: &std::path::Path, scenes: &[usize], force: bool) -> anyhow::Result<()> {
    let existing: Vec<PathBuf> = scenes
        .iter()
        .map(|n| out.join(format!("scene_{n}")))
        .filter(|d| d.exists() && (d.is_file() || std::fs::read_dir(d).map(|mut e| e.next().is_some()).unwrap_or(true)))
        .collect();
    if existing.is_empty() {
        return Ok(());
    }
    if !force {
        let names: Vec<String> = existing.iter().map(|d| d.display().to_string()).collect();
        anyhow::bail!(
            "{} already hold(s) an earlier run ({}); pass --force to replace them, or choose another --out",
            out.display(),
            names.join(", ")
        );
    }
    for dir in existing {
        let removed = if dir.is_dir() { std::fs::remove_dir_all(&dir) } else { std::fs::remove_file(&dir) };
        removed.with_context(|| format!("--force: removing the earlier run's {}", dir.display()))?;
    }
    Ok(())
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    if !(1..=7).contains(&args.scenes) {
        anyhow::bail!("--scenes must be in 1..7, got {}", args.scenes);
    }
    let (truth_labels, lidar_labels) = match args.labels.as_str() {
        "lidar" => (false, true),
        "truth" => (true, false),
        "none" => (false, false),
        other => anyhow::bail!("--labels must be `lidar`, `truth` or `none`, got `{other}`"),
    };
    let any_labels = truth_labels || lidar_labels;
    let base: SimConfig = match &args.config {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            radar_ogm::json::from_str(&text, &p.display().to_string())?
        }
        None => SimConfig::default(),
    };
    let sensor = SensorConfig::by_name(&args.geometry)?;
    let n_scenes = if args.only.is_empty() { args.scenes } else { args.only.len() };
    let bar = ProgressBar::new((n_scenes as u64).saturating_mul(args.frames as u64));
    bar.set_style(
        ProgressStyle::with_template("{msg:24} [{bar:40}] {pos}/{len} frames, {elapsed} elapsed, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    if let Some(bad) = args.only.iter().find(|n| !(1..=args.scenes).contains(*n)) {
        anyhow::bail!("--only: scene {bad} is outside 1..{}", args.scenes);
    }
    let scenes: Vec<usize> = if args.only.is_empty() { (1..=args.scenes).collect() } else { args.only.clone() };
    prepare_scene_dirs(&args.out, &scenes, args.force)?;
    for &n in &scenes {
        let preset = Preset::from_scene_number(n)?;
        bar.set_message(format!("scene_{n} {}", preset.name()));
        let mut cfg = base.clone();
        cfg.geometry = args.geometry.clone();
        cfg.preset = preset;
        cfg.seed = args.seed;
        cfg.frames = args.frames;
        cfg.lidar.enabled = args.save_lidar || any_labels;
        if let Some(level) = args.radar_level {
            cfg.radar_level = match level {
                Level::Cube => RadarLevel::Cube,
                Level::Adc => RadarLevel::Adc,
            };
        }
        let mut src = SimSource::new(cfg.clone()).with_context(|| format!("building scene {n} ({})", preset.name()))?;
        let geometry = src.geometry().clone();
        let mut meta = SceneMeta::new(format!("scene_{n}"), geometry.clone(), args.frames);
        meta.sensor = Some(sensor.clone());
        meta.radar_extrinsic = pose_to_row(&src.radar_extrinsic());
        meta.lidar_extrinsic = pose_to_row(&src.lidar_extrinsic());
        meta.split = Some(
            match preset.split() {
                Split::Train => "train",
                Split::Validation => "val",
                Split::Test => "test",
            }
            .into(),
        );
        meta.provenance = serde_json::json!({
            "generator": "radar-ogm-sim",
            "preset": preset.name(),
            "scene_number": n,
            "seed": args.seed,
            "labels": match (truth_labels, lidar_labels) {
                (true, _) => "simulator truth: objects 0.1-2.5 m above the true road, nearest bin",
                (_, true) => "radar_ogm::labels::Labeler (default LabelParams, extrinsics from the rig)",
                _ => "none",
            },
            "poses": "odometry (noisy) at the radar timestamps",
            "radar_level": match cfg.radar_level {
                RadarLevel::Cube => "cube: synthesised directly (radar_ogm_sim::RadarModel::synthesize_cube)",
                RadarLevel::Adc => "adc: adc/NNNNNN.npy through radar_ogm_frontend::CascadeFrontend (FrontendParams::exact_tdma_index: the devkit chain with the exact 0-based TDMA step, the chain the cube level models)",
            },
            "config": serde_json::to_value(&cfg)?,
        });
        let dir = args.out.join(format!("scene_{n}"));
        let mut writer = SceneWriter::create(&dir, meta)?;
        let mut cube = RdaCube::zeros(&geometry);
        let mut adc_level = match cfg.radar_level {
            RadarLevel::Cube => None,
            RadarLevel::Adc => {
                let fe = CascadeFrontend::new(sensor.clone(), FrontendParams::exact_tdma_index())
                    .with_context(|| format!("frontend for `{}`", sensor.name))?;
                std::fs::create_dir_all(dir.join("adc")).with_context(|| format!("creating {}/adc", dir.display()))?;
                Some((fe, AdcFrame::zeros(&sensor)))
            }
        };
        let lidar_to_radar = src.radar_extrinsic().inverse() * src.lidar_extrinsic();
        let mut labeler = if lidar_labels {
            let mut l = super::label::patchwork_labeler(LabelParams::default(), geometry.clone())?;
            l.set_radar_from_lidar(lidar_to_radar);
            Some(l)
        } else {
            None
        };
        let mut labels = Vec::with_capacity(args.frames);
        let mut fr = Vec::new();
        for k in 0..args.frames {
            match adc_level.as_mut() {
                None => src.render_frame(k, Some(&mut cube), None)?,
                Some((fe, adc)) => {
                    src.render_frame(k, None, Some(adc))?;
                    let path = dir.join("adc").join(format!("{k:06}.npy"));
                    radar_ogm_radelft::adc_file::write_adc_npy(&path, adc)
                        .with_context(|| format!("writing {}", path.display()))?;
                    fe.process(adc, &mut cube).with_context(|| format!("frontend, scene {n} frame {k}"))?;
                }
            }
            let t = src.frame_time(k);
            let pose = src.odometry().pose_at(t)?;
            writer.push_frame(&cube, t, &pose)?;
            if let (Some(points), Some(truth)) = (src.last_lidar_points(), src.last_lidar_truth()) {
                if truth_labels {
                    first_return_from_truth(points, truth, &lidar_to_radar, &geometry, &mut fr);
                    labels.push(FirstReturn::new(fr.clone(), geometry.range_bins())?);
                }
                let sweep = LidarSweep { timestamp: src.lidar_time(k), cloud: PointCloud::new(points.to_vec())? };
                if let Some(l) = labeler.as_mut() {
                    labels.push(l.label_sweep(&sweep.cloud)?.first_return);
                }
                if args.save_lidar {
                    writer.push_lidar(k, &sweep)?;
                }
            }
            bar.inc(1);
        }
        writer.finish()?;
        if any_labels {
            write_labels(&dir, &labels, &ValidMask::from_geometry(&geometry))?;
        }
    }
    bar.finish_with_message("done");
    eprintln!("wrote {} scene(s) to {}", n_scenes, args.out.display());
    Ok(())
}
