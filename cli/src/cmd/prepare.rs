//! `radar-ogm prepare --radelft ROOT --out DIR`: turn RaDelft scenes into DESIGN.md §4 scene
//! folders without copying the cubes.
//!
//! Per scene `ROOT/Scene<N>` → `DIR/scene_<N>/`:
//!
//! | file | content |
//! |---|---|
//! | `scene.json` | geometry, sensor, extrinsics of the rig (`radar_ogm_radelft::rig`), split (RaDelft: test = 2, 6), provenance with every skipped frame and why |
//! | `cube_index.json` | frame → `RadarCubes/Pow_Frame_<n>.mat` (and `Ele_Frame_<n>.mat`), relative to the absolute scene root (`radar_ogm::dataset` docs) |
//! | `timestamps.npy`, `poses.npy` | radar times and the interpolated vehicle poses at them |
//! | `lidar_timestamps.npy` | the paired sweep's time per frame |
//! | `first_return.npy`, `valid_mask.npy` | labels from the LiDAR sweeps (the `label` command's pipeline, Patchwork++) |
//!
//! Frames are synchronised by `radar_ogm_radelft::scene` (nearest sweep within
//! `max_lidar_offset_s`, odometry gaps up to `max_odometry_gap_s`); skipped frames are printed
//! in a summary. `--shard i/n` keeps the scenes whose position in the sorted scene list is
//! ≡ i (mod n), so `n` batch jobs (a Slurm array, a Kubernetes indexed job) split the work.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use ndarray::{Array1, Array2};

use radar_ogm::dataset::{pose_to_row, write_labels, write_meta, CubeIndex, CubeIndexEntry, SceneMeta, FORMAT_VERSION};
use radar_ogm::labels::LabelParams;
use radar_ogm::{npy, SensorConfig};
use radar_ogm_radelft::scene::{cube_file, RadelftParams, RadelftScene};
use radar_ogm_radelft::{cube_index, lidar, rig};

/// Prepare RaDelft scenes: labels, cube index, poses, scene.json (cubes stay in their `.mat` files).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The RaDelft dataset root (holding `Scene1/`, `Scene2/`, …).
    #[arg(long)]
    pub radelft: PathBuf,
    /// Output dataset folder (`scene_<N>/` per scene).
    #[arg(long)]
    pub out: PathBuf,
    /// Only these scene numbers (comma-separated, e.g. `2,6`); default every `Scene<N>`.
    #[arg(long, value_delimiter = ',')]
    pub scenes: Vec<usize>,
    /// `i/n`: keep the scenes at positions ≡ i (mod n) of the sorted list (0 ≤ i < n).
    #[arg(long)]
    pub shard: Option<String>,
    /// Reader parameters as JSON (`RadelftParams`: `max_lidar_offset_s` (0.05),
    /// `max_odometry_gap_s` (0.1), `odometry_topic`, `lidar_folder`).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Label parameters as JSON (any subset of `LabelParams`).
    #[arg(long)]
    pub label_params: Option<PathBuf>,
    /// Sensor of the cubes: `radelft` (default), `compact`, or a JSON `SensorConfig`.
    #[arg(long, default_value = "radelft")]
    pub sensor: String,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Parse `i/n`.
pub fn parse_shard(text: &str) -> anyhow::Result<(usize, usize)> {
    let (i, n) = text.split_once('/').with_context(|| format!("--shard `{text}`: expected i/n, e.g. 0/4"))?;
    let (i, n): (usize, usize) = (
        i.trim().parse().with_context(|| format!("--shard `{text}`: i is not a number"))?,
        n.trim().parse().with_context(|| format!("--shard `{text}`: n is not a number"))?,
    );
    if n == 0 || i >= n {
        bail!("--shard `{text}`: need 0 ≤ i < n");
    }
    Ok((i, n))
}

/// `Scene<N>` folders of a RaDelft root, by number.
pub fn list_scenes(root: &Path) -> anyhow::Result<BTreeMap<usize, PathBuf>> {
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(root).with_context(|| format!("reading {}", root.display()))? {
        let e = e?;
        let name = e.file_name().to_string_lossy().to_string();
        if let Some(n) = name.strip_prefix("Scene").and_then(|n| n.parse::<usize>().ok()) {
            if e.path().join("RadarCubes").is_dir() {
                out.insert(n, e.path());
            }
        }
    }
    if out.is_empty() {
        bail!("{}: no Scene<N>/RadarCubes folder (RaDelft layout, reference/radelft.md §8.1)", root.display());
    }
    Ok(out)
}

/// The scenes one shard prepares, in order.
pub fn select_scenes(
    all: &BTreeMap<usize, PathBuf>,
    only: &[usize],
    shard: Option<(usize, usize)>,
) -> anyhow::Result<Vec<(usize, PathBuf)>> {
    for n in only {
        if !all.contains_key(n) {
            bail!("scene {n} is not in the dataset (has {:?})", all.keys().collect::<Vec<_>>());
        }
    }
    let chosen: Vec<(usize, PathBuf)> =
        all.iter().filter(|(n, _)| only.is_empty() || only.contains(n)).map(|(n, p)| (*n, p.clone())).collect();
    Ok(match shard {
        None => chosen,
        Some((i, n)) => chosen.into_iter().enumerate().filter(|(k, _)| k % n == i).map(|(_, s)| s).collect(),
    })
}

fn read_json<T: serde::de::DeserializeOwned + Default>(p: &Option<PathBuf>) -> anyhow::Result<T> {
    match p {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            Ok(radar_ogm::json::from_str(&text, &p.display().to_string())?)
        }
        None => Ok(T::default()),
    }
}

/// One skipped frame of the summary.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Skip {
    /// Devkit frame number n.
    pub frame: usize,
    /// Kind (kebab-case).
    pub kind: String,
    /// Full reason.
    pub reason: String,
}

/// Prepare one scene; returns (frames written, skipped frames).
pub fn prepare_scene(
    number: usize,
    src: &Path,
    out: &Path,
    sensor: &SensorConfig,
    params: &RadelftParams,
    label_params: &LabelParams,
    bar: &ProgressBar,
) -> anyhow::Result<(usize, Vec<Skip>)> {
    let geometry = sensor.geometry()?;
    let scene = RadelftScene::open_with_geometry(src, geometry.clone(), params)
        .with_context(|| format!("opening {}", src.display()))?;
    let mut skips: Vec<Skip> = scene
        .skipped()
        .iter()
        .map(|s| Skip { frame: s.frame, kind: s.reason.kind().into(), reason: s.reason.to_string() })
        .collect();
    let mut labeler = super::label::patchwork_labeler(label_params.clone(), geometry.clone())?;
    labeler.set_radar_from_lidar(rig::radar_from_lidar());
    bar.set_length(scene.frames().len() as u64);
    bar.set_position(0);
    bar.set_message(format!("Scene{number}"));
    let root = std::fs::canonicalize(src).with_context(|| format!("resolving {}", src.display()))?;
    let (mut times, mut poses, mut lidar_times, mut labels, mut entries) = (vec![], vec![], vec![], vec![], vec![]);
    for m in scene.frames() {
        bar.inc(1);
        let sweep = scene
            .sweeps()
            .get(m.lidar)
            .with_context(|| format!("frame {}: matched LiDAR sweep {} is not in the scene", m.frame, m.lidar))?;
        let points = match lidar::read_sweep(&sweep.path) {
            Ok(p) => p,
            Err(e) => {
                skips.push(Skip { frame: m.frame, kind: "lidar-unreadable".into(), reason: e.to_string() });
                continue;
            }
        };
        let cloud = match radar_ogm::PointCloud::new(points.points) {
            Ok(c) => c,
            Err(e) => {
                skips.push(Skip { frame: m.frame, kind: "lidar-unreadable".into(), reason: e.to_string() });
                continue;
            }
        };
        let label = match labeler.label_sweep(&cloud) {
            Ok(l) => l,
            Err(e) => {
                skips.push(Skip { frame: m.frame, kind: "label-failed".into(), reason: e.to_string() });
                continue;
            }
        };
        let rel = |kind: &str| cube_file(Path::new(""), kind, m.frame);
        let ele = cube_file(src, "Ele", m.frame).is_file().then(|| rel("Ele"));
        let fold = cube_file(src, "DopFold", m.frame).is_file().then(|| rel("DopFold"));
        entries.push(CubeIndexEntry {
            frame: times.len(),
            source_frame: m.frame,
            cube: rel("Pow"),
            elevation: ele,
            doppler_fold: fold,
        });
        times.push(m.timestamp);
        poses.push(pose_to_row(&m.pose));
        lidar_times.push(sweep.timestamp);
        labels.push(label.first_return);
    }
    skips.sort_by_key(|s| s.frame);
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut meta = SceneMeta::new(format!("scene_{number}"), geometry.clone(), times.len());
    meta.sensor = Some(sensor.clone());
    meta.radar_extrinsic = pose_to_row(&rig::radar_extrinsic());
    meta.lidar_extrinsic = pose_to_row(&rig::lidar_extrinsic());
    // RaDelft's split (radelft.md §8.1): test = scenes 2 and 6, the rest train/val.
    meta.split = Some(if number == 2 || number == 6 { "test" } else { "train" }.into());
    meta.provenance = serde_json::json!({
        "generator": "radar-ogm prepare --radelft",
        "dataset": "RaDelft",
        "source": root,
        "scene_number": number,
        "odometry_topic": scene.odometry_topic(),
        "reader_params": params,
        "labels": "radar_ogm::labels::Labeler with Patchwork++ on rosDS/<lidar_folder> sweeps, radar ← LiDAR Rz(−7°)",
        "poses": "odometry topic interpolated at the radar timestamps (world ← vehicle)",
        "duplicates_dropped": {"odometry": scene.odometry_duplicates(), "lidar": scene.lidar_duplicates()},
        "cubes_without_timestamp": scene.cubes_without_timestamp(),
        "skipped": skips,
    });
    write_meta(out, &meta)?;
    CubeIndex {
        version: FORMAT_VERSION,
        format: cube_index::FORMAT.into(),
        root,
        layout: cube_index::LAYOUT.into(),
        frames: entries,
    }
    .write(out)?;
    npy::write(&out.join("timestamps.npy"), &Array1::from(times.clone()))?;
    let flat: Vec<f64> = poses.iter().flatten().copied().collect();
    npy::write(&out.join("poses.npy"), &Array2::from_shape_vec((poses.len(), 7), flat)?)?;
    npy::write(&out.join("lidar_timestamps.npy"), &Array1::from(lidar_times))?;
    write_labels(out, &labels, &labeler.valid_mask())?;
    Ok((times.len(), skips))
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let params: RadelftParams = read_json(&args.params)?;
    params.validate()?;
    let label_params: LabelParams = read_json(&args.label_params)?;
    let sensor = super::frontend::load_sensor(&args.sensor)?;
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    let all = list_scenes(&args.radelft)?;
    let scenes = select_scenes(&all, &args.scenes, shard)?;
    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(0) };
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut summary = Vec::new();
    for (n, src) in &scenes {
        let out = args.out.join(format!("scene_{n}"));
        let (frames, skips) = prepare_scene(*n, src, &out, &sensor, &params, &label_params, &bar)?;
        summary.push((n, frames, skips));
    }
    bar.finish_and_clear();
    println!(
        "prepared {} scene(s) into {}{}",
        summary.len(),
        args.out.display(),
        shard.map(|(i, n)| format!(" (shard {i}/{n})")).unwrap_or_default()
    );
    for (n, frames, skips) in &summary {
        let mut kinds: BTreeMap<&str, usize> = BTreeMap::new();
        for s in skips {
            *kinds.entry(s.kind.as_str()).or_default() += 1;
        }
        let counts = if kinds.is_empty() {
            "none".to_string()
        } else {
            kinds.iter().map(|(k, c)| format!("{k} {c}")).collect::<Vec<_>>().join(", ")
        };
        println!("  Scene{n}: {frames} frames, skipped {}: {counts}", skips.len());
        for s in skips.iter().take(5) {
            println!("    frame {}: {}", s.frame, s.reason);
        }
        if skips.len() > 5 {
            println!("    … {} more in scene_{n}/scene.json (provenance.skipped)", skips.len() - 5);
        }
    }
    Ok(())
}
