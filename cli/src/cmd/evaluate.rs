//! `radar-ogm evaluate`: run an estimator over a scene folder through the frame pipeline
//! (`radar_ogm::pipeline`) and print the metrics table, the time per stage and every skipped
//! frame with its reason.

use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressStyle};
use radar_ogm::dataset::SceneReader;
use radar_ogm::labels::{LabelParams, Labeler};
use radar_ogm::metrics::MetricsReport;
use radar_ogm::pipeline::{FrameOutcome, LabelSource, Pipeline, PipelineOptions, SceneLabels};
use radar_ogm::{EstimatorConfig, FrameSource};

/// Where the target first returns come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum LabelChoice {
    /// The scene's `first_return.npy` and `valid_mask.npy` (written by `radar-ogm label`).
    Scene,
    /// Label each frame's LiDAR sweep (`lidar/NNNNNN.npy`) now, with the scene's extrinsics.
    Lidar,
}

/// Run an estimator over a scene folder and score it (valid mask only; thesis §3.2.4), or
/// score an outside prediction with `--pred`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Score this (T, A) integer `.npy` of predicted first returns (range bins, R = no-hit)
    /// instead of running an estimator; `--json` then writes `report.json`'s format
    /// (`radar-ogm compare`).
    #[arg(long, value_name = "PRED.npy")]
    pub pred: Option<PathBuf>,
    /// The scene folder (DESIGN.md §4).
    #[arg(long)]
    pub scene: PathBuf,
    /// Registry name of the estimator.
    #[arg(long, default_value = "cfar-ism")]
    pub estimator: String,
    /// Estimator parameters as JSON: the estimator's own parameters (any subset), or a whole
    /// `{"kind": …, "params": …}` config (its kind must then match `--estimator`).
    #[arg(long, value_name = "EST.json")]
    pub config: Option<PathBuf>,
    /// Label source.
    #[arg(long, value_enum, default_value_t = LabelChoice::Scene)]
    pub labels: LabelChoice,
    /// Write the whole report (per-frame metrics and times, skipped frames, summary) as JSON.
    #[arg(long, value_name = "OUT.json")]
    pub json: Option<PathBuf>,
    /// Evaluate at most this many frames.
    #[arg(long)]
    pub frames: Option<usize>,
    /// Estimate frames whose time the odometry does not cover without a pose (default: skip
    /// them).
    #[arg(long)]
    pub allow_missing_pose: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// The estimator config of `--estimator NAME [--config EST.json]`: the file holds the
/// estimator's own parameters (any subset) or a whole `{"kind": …, "params": …}` config whose
/// kind must be `estimator`.
pub fn estimator_config(estimator: &str, config: Option<&std::path::Path>) -> anyhow::Result<EstimatorConfig> {
    let Some(path) = config else {
        return Ok(EstimatorConfig { kind: estimator.to_string(), params: serde_json::Value::Null });
    };
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let value: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    if value.get("kind").is_some() {
        let config: EstimatorConfig =
            radar_ogm::json::from_value(value, &format!("{} (an estimator config)", path.display()))?;
        if config.kind != estimator {
            bail!("{} configures `{}`, but --estimator is `{}`", path.display(), config.kind, estimator);
        }
        return Ok(config);
    }
    Ok(EstimatorConfig { kind: estimator.to_string(), params: value })
}

fn lidar_labels(reader: &SceneReader) -> anyhow::Result<Labeler> {
    let mut labeler = super::label::patchwork_labeler(LabelParams::default(), reader.meta().geometry.clone())?;
    labeler.set_radar_from_lidar(reader.radar_extrinsic_pose()?.inverse() * reader.lidar_extrinsic_pose()?);
    Ok(labeler)
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(pred) = &args.pred {
        return run_prediction(&args, pred);
    }
    let mut reader = crate::scene::open(&args.scene)?;
    let geometry = reader.meta().geometry.clone();
    let registry = crate::compare::default_registry();
    let config = estimator_config(&args.estimator, args.config.as_deref())?;
    let mut estimator = registry.build(&config, &geometry).with_context(|| format!("building `{}`", config.kind))?;
    let mut labels: Box<dyn LabelSource> = match args.labels {
        LabelChoice::Scene => Box::new(SceneLabels::from_scene(&reader).with_context(|| {
            format!(
                "reading the labels of {} (run `radar-ogm label` first, or pass --labels lidar)",
                args.scene.display()
            )
        })?),
        LabelChoice::Lidar => Box::new(lidar_labels(&reader)?),
    };
    let total = reader.len_hint().map(|n| args.frames.map_or(n, |m| n.min(m))).unwrap_or(0);
    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(total as u64) };
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message(format!("{} on {}", estimator.name(), reader.meta().name));
    let options = PipelineOptions {
        require_pose: !args.allow_missing_pose,
        max_frames: args.frames,
        ..PipelineOptions::default()
    };
    let report = Pipeline::new(&mut *estimator, &mut *labels).options(options).run_with(&mut reader, |event| {
        bar.set_position(event.done as u64);
        if let FrameOutcome::Skipped { reason, .. } = &event.outcome {
            bar.println(format!("frame {} skipped: {reason}", event.index));
        }
    })?;
    bar.finish_and_clear();

    let mut table = MetricsReport::new(geometry.name());
    let summary = report.summary().ok();
    if let Some(row) = &summary {
        table.push(row.clone());
        print!("{table}");
    } else {
        println!("no frame reached the metrics");
    }
    println!("mean time per frame: {}", report.mean_times());
    print!("{}", report.skip_summary());
    if let Some(path) = &args.json {
        let json = serde_json::json!({
            "scene": args.scene.display().to_string(),
            "labels": report.labels,
            "summary": summary,
            "mean_times": report.mean_times(),
            "skip_counts": report.skip_counts().iter().map(|(k, v)| (k.as_str(), *v)).collect::<std::collections::BTreeMap<_, _>>(),
            "report": report,
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("writing {}", path.display()))?;
        println!("report written to {}", path.display());
    }
    Ok(())
}

fn run_prediction(args: &Args, pred: &std::path::Path) -> anyhow::Result<()> {
    let report = crate::compare::score_prediction(&args.scene, pred, args.frames)
        .with_context(|| format!("scoring {} on {}", pred.display(), args.scene.display()))?;
    let methods = report.methods.as_deref().unwrap_or(&[]);
    print!("{}", crate::compare::accuracy_table(methods, &report.skipped));
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
        println!("report written to {}", path.display());
    }
    Ok(())
}
