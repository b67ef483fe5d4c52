//! `radar-ogm label`: Label a sequence: LiDAR → first-return target and validity mask.

use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressStyle};
use radar_ogm::dataset::write_labels;
use radar_ogm::labels::io::write_mask_npy;
use radar_ogm::labels::{LabelParams, Labeler, PlaneSource};
use radar_ogm::PolarGeometry;
use radar_ogm_patchwork::{Patchwork, PatchworkMode};

use crate::output::Staging;

/// A [`Labeler`] with the Patchwork++ plugin as its ground segmenter: the `patchwork` section
/// and `patchwork_mode` of the label parameters are mapped onto
/// [`radar_ogm_patchwork::PatchworkParams`] (errors name the offending field).
pub fn patchwork_labeler(params: LabelParams, geometry: PolarGeometry) -> anyhow::Result<Labeler> {
    let segmenter = Patchwork::from_label_params(&params)?;
    Ok(Labeler::new(params, geometry, Box::new(segmenter))?)
}

/// Where the radar ← LiDAR transform comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ExtrinsicChoice {
    /// The scene's own extrinsics (scene.json: radar_extrinsic⁻¹ · lidar_extrinsic).
    Scene,
    /// The label parameters' extrinsic (default RaDelft's Rz(−7°)).
    Params,
}

/// Label a sequence: LiDAR → first-return target and validity mask.
///
/// Reads a DESIGN.md §4 scene folder with its LiDAR sweeps (`lidar/NNNNNN.npy`), labels every
/// frame and writes `first_return.npy` ((T, A) int16, R = no-hit) and `valid_mask.npy`
/// ((R, A) uint8) into the scene folder — **replacing the scene's labels in place** — or into
/// `--out DIR`. Nothing is written until every frame is labelled, and every file is written
/// under a temporary name and renamed when complete, so a bad sweep leaves the earlier labels
/// (and intermediate products) as they were.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene folder.
    #[arg(long)]
    pub scene: PathBuf,
    /// Keep Patchwork++'s adaptive state across the sequence (default: fresh per sweep).
    #[arg(long)]
    pub sequential: bool,
    /// Label parameters as JSON (any subset of `LabelParams`).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Source of the radar ← LiDAR extrinsic.
    #[arg(long, value_enum, default_value_t = ExtrinsicChoice::Scene)]
    pub extrinsic: ExtrinsicChoice,
    /// Initial LiDAR height above the ground for Patchwork++, m (overrides the params).
    #[arg(long)]
    pub sensor_height: Option<f64>,
    /// Also write per-frame ground masks (`labels_intermediate/ground/NNNNNN.npy`, bool (N,)
    /// in sweep order) and the per-frame ground plane and its fallback step
    /// (`labels_intermediate/planes.json`).
    #[arg(long)]
    pub write_intermediate: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Write the labels (and `labels_intermediate/`) into this folder (created) instead of the
    /// scene folder. Default: the scene folder, replacing its `first_return.npy` and
    /// `valid_mask.npy`.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut params = match &args.params {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            radar_ogm::json::from_str::<LabelParams>(&text, &p.display().to_string())?
        }
        None => LabelParams::default(),
    };
    if args.sequential {
        params.patchwork_mode = PatchworkMode::Sequential;
    }
    if let Some(h) = args.sensor_height {
        params.validate()?;
        match &mut params.patchwork {
            serde_json::Value::Object(section) => {
                section.insert("sensor_height".into(), serde_json::json!(h));
            }
            other => *other = serde_json::json!({ "sensor_height": h }),
        }
    }
    let reader = crate::scene::open(&args.scene)?;
    let geometry = reader.meta().geometry.clone();
    let mut labeler = patchwork_labeler(params, geometry)?;
    if args.extrinsic == ExtrinsicChoice::Scene {
        let t = reader.radar_extrinsic_pose()?.inverse() * reader.lidar_extrinsic_pose()?;
        if t == nalgebra::Isometry3::identity() {
            log::warn!(
                "scene {} has identical radar and LiDAR extrinsics; pass --extrinsic params for RaDelft's Rz(−7°)",
                args.scene.display()
            );
        }
        labeler.set_radar_from_lidar(t);
    }
    let frames = reader.len();
    let out_dir = args.out.clone().unwrap_or_else(|| args.scene.clone());
    // Every output is staged and renamed only when all frames are labelled (output::Staging).
    let mut staging = Staging::new();
    staging.create_dir_all(&out_dir)?;
    let inter = out_dir.join("labels_intermediate");
    if args.write_intermediate {
        staging.create_dir_all(&inter.join("ground"))?;
    }
    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(frames as u64) };
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message(format!("labelling {}", reader.meta().name));
    let mut first_returns = Vec::with_capacity(frames);
    let mut planes = Vec::new();
    let (mut fallback_prev, mut fallback_const) = (0usize, 0usize);
    for t in 0..frames {
        let Some(sweep) = reader.lidar(t)? else {
            bail!("{}: frame {t} has no LiDAR sweep (lidar/{t:06}.npy); every frame needs one", args.scene.display());
        };
        let label = labeler.label_sweep(&sweep.cloud).with_context(|| format!("labelling frame {t}"))?;
        match label.plane.source {
            PlaneSource::Fitted(_) => {}
            PlaneSource::PreviousFrame { .. } => fallback_prev += 1,
            PlaneSource::Constant { .. } => fallback_const += 1,
        }
        if args.write_intermediate {
            let dest = inter.join("ground").join(format!("{t:06}.npy"));
            write_mask_npy(&staging.stage(&dest), &labeler.products().ground_mask)
                .with_context(|| format!("writing {}", dest.display()))?;
            planes.push(serde_json::json!({"frame": t, "plane": label.plane}));
        }
        first_returns.push(label.first_return);
        bar.inc(1);
    }
    bar.finish_and_clear();
    if args.write_intermediate {
        let path = inter.join("planes.json");
        std::fs::write(staging.stage(&path), serde_json::to_string_pretty(&planes)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    write_labels(&out_dir, &first_returns, &labeler.valid_mask())?;
    staging.commit()?;
    let hits: usize = first_returns.iter().map(|f| (0..f.azimuth_bins()).filter(|&a| !f.is_no_hit(a)).count()).sum();
    println!(
        "{}: {frames} frames labelled, {:.1} % of columns hit, ground plane reused from an earlier frame {fallback_prev}×, constant fallback {fallback_const}×",
        out_dir.display(),
        if frames == 0 { 0.0 } else { 100.0 * hits as f64 / (frames * labeler.geometry().azimuth_bins()) as f64 }
    );
    Ok(())
}
