//! The comparison driver behind `radar-ogm compare` and `examples/compare.rs` (issue 14): every
//! estimator side by side over the test scenes, each through the one frame path
//! ([`radar_ogm::pipeline::Pipeline`], scene labels, valid mask), scored with the thesis'
//! protocol ([`radar_ogm::metrics`]), with printed tables, `OUT/report.md`, `OUT/report.json`
//! (DESIGN.md §7) and pictures ([`crate::plot`]).
//!
//! # Rows
//!
//! | key (`--estimators`) | row name | estimator |
//! |---|---|---|
//! | `always-no-hit` | always-no-hit | every column no-hit (no radar) |
//! | `column-prior` | column-prior | per-column median label of the train scenes (no radar) |
//! | `cfar-ism` | cfar-ism | two-stage OS-CFAR + multi-frame log-odds ISM |
//! | `polarnet` | polarnet | `MODELS/polarnet.onnx` |
//! | `first-return-doppler-max` | first-return (Doppler max) | `MODELS/first_return_doppler_max.onnx` |
//! | `first-return` | first-return (full cube) | `MODELS/first_return.onnx` |
//! | `temporal` | temporal | `MODELS/temporal_encoder.onnx` + `temporal_fusion_head.onnx` |
//! | `learned-ism` | learned-ism | first-return (full cube) evidence in the K-frame log-odds accumulator |
//! | `first-return-shuffled` | first-return (shuffled radar) | first-return (full cube) fed another scene's cubes ([`ShuffledRadar`]) |
//! | `oracle` (only when asked for) | oracle | the label itself (test / diagnostic, `radar-ogm-baselines`) |
//!
//! A `--config estimators.json` adds rows or replaces built-in ones by key:
//! `{"rows": [{"name": "my-method", "kind": "my-method", "params": {...}}]}` (fields of
//! [`RowSpec`]). A row that cannot be built — a model file that is missing, ONNX Runtime that is
//! unavailable, a model for another geometry — is **listed as skipped with the reason** in the
//! tables and the report; an unknown estimator kind is an error. A frame a scored row could not
//! estimate or score (an estimator error, a non-finite output) is left out of that row's means,
//! named on stderr as it happens and listed in `report.json` under `skipped_frames`
//! ([`SkippedFrame`]) and in `report.md` under "Skipped frames"; the row's `frames` counts the
//! frames that reached the metrics.
//!
//! # The shuffled-radar ablation
//!
//! `first-return (shuffled radar)` runs the full-cube first-return model on the cubes of a
//! *different* scene, frame for frame: the n-th frame the estimator sees in a run gets the cube
//! of frame n (mod its length) of the **donor** scene, while labels, timestamps and poses stay the
//! test scene's. The donor is the validation scene (2) when the dataset has it and it is not the
//! scene under test, otherwise the next scene number present after it, cyclically. The gap
//! between this row and the real one is what the radar contributes; what is left is layout
//! the model learned.
//!
//! # Splits
//!
//! `thesis`: train 1, 3, 4, 5, 7 / validation 2 / test `--test-scenes` (default 6); the
//! column prior is refitted on the train scenes' labels (written to `OUT/column_prior.json`).
//! `loso`: one fold per labelled scene (test = that scene, train = all others, prior refitted per
//! fold) plus the macro mean ± sample standard deviation over folds (thesis Table 4.2). The
//! learned rows use the shipped models in every fold — they were trained on the thesis split, so
//! for them only the thesis test scene is truly held out (said in the report).
//!
//! # No `--data`: the main job
//!
//! [`ensure_main_job_data`] writes (once; cached under `data/main-job/`) the compact test scene 6
//! with LiDAR labels through `radar-ogm simulate`'s own code, and the donor scene 2 (cubes only),
//! and the comparison uses the shipped `models/` including `models/column_prior.json`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};
use radar_ogm::bootstrap::{BlockBootstrap, Interval};
use radar_ogm::dataset::SceneReader;
use radar_ogm::metrics::{FrameMetrics, MethodSummary, SequenceMetrics};
use radar_ogm::pipeline::{FrameOutcome, Pipeline, PipelineOptions, SceneLabels};
use radar_ogm::{
    Estimate, EstimatorConfig, EstimatorInput, EstimatorRegistry, FirstReturn, OccupancyEstimator, PolarGeometry,
    RdaCube,
};
use radar_ogm_baselines::{ColumnPrior, ColumnPriorEstimator, COLUMN_PRIOR, ORACLE};
use serde::{Deserialize, Serialize};

use crate::plot::{self, Frontier, PlotError, PlotInfo, Series};

/// The thesis split's training scenes.
pub const THESIS_TRAIN: [usize; 5] = [1, 3, 4, 5, 7];
/// The thesis split's validation scene.
pub const THESIS_VALIDATION: usize = 2;
/// The thesis split's test scene.
pub const THESIS_TEST: usize = 6;
/// Frames of the main job's test scene (fits the ≤ 10 min budget on 2 cores, README).
pub const MAIN_JOB_FRAMES: usize = 200;
/// Where the main job caches its generated scenes.
pub const MAIN_JOB_DATA: &str = "data/main-job";
/// The simulator config of the main job's scenes: the world the shipped models were trained on
/// (`training/sim_data.json`: road users at 3× the presets' base rates, routes starting at a random phase).
pub const MAIN_JOB_SIM_CONFIG: &str = r#"{"scene": {"actor_density": 3.0, "random_start_phase": true}}"#;
/// Moving-average window of the per-frame curves, frames (thesis Figs. 4.1–4.2).
pub const CURVE_WINDOW: usize = 30;

/// Everything that can stop a comparison.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CompareError {
    /// An error of the core (files, shapes, geometry, pipeline).
    #[error(transparent)]
    Core(#[from] radar_ogm::Error),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The `--config` file is not a row list.
    #[error("estimator config `{path}`: {reason}")]
    Config {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The dataset does not have what the split needs.
    #[error("dataset `{dir}`: {reason}")]
    Data {
        /// The dataset folder.
        dir: PathBuf,
        /// What is missing.
        reason: String,
    },
    /// `--estimators` names a row that does not exist.
    #[error("unknown row `{key}` in --estimators (known: {})", known.join(", "))]
    UnknownRow {
        /// The key given.
        key: String,
        /// The keys available.
        known: Vec<String>,
    },
    /// The main job's data could not be generated.
    #[error("generating the main job's scene {scene} under `{dir}`: {message}")]
    Generate {
        /// Scene number.
        scene: usize,
        /// Cache folder.
        dir: PathBuf,
        /// The simulator's error chain.
        message: String,
    },
    /// A picture failed.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// JSON could not be written.
    #[error("{what}: {source}")]
    Json {
        /// What was written.
        what: String,
        /// The error.
        #[source]
        source: serde_json::Error,
    },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> CompareError + '_ {
    move |source| CompareError::Io { path: path.to_path_buf(), source }
}

/// Result alias.
pub type Result<T, E = CompareError> = std::result::Result<T, E>;

/// How scenes are split.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum SplitKind {
    /// Train 1, 3, 4, 5, 7 / validation 2 / test `--test-scenes`.
    #[default]
    Thesis,
    /// Leave one scene out: one fold per labelled scene, plus the macro mean ± std.
    Loso,
}

/// Options of [`run`] (the flags of `radar-ogm compare`).
#[derive(Clone, Debug)]
pub struct CompareOptions {
    /// Folder of scene folders (`scene_N`); `None` = the main job ([`ensure_main_job_data`]).
    pub data: Option<PathBuf>,
    /// Output folder.
    pub out: PathBuf,
    /// The split.
    pub split: SplitKind,
    /// Test scenes of the thesis split.
    pub test_scenes: Vec<usize>,
    /// Row keys to run (default: every built-in row, plus the config's).
    pub estimators: Option<Vec<String>>,
    /// Extra or replacing rows ([`RowSpec`] list).
    pub config: Option<PathBuf>,
    /// Folder of the shipped models.
    pub models: PathBuf,
    /// At most this many frames per test scene (and, for the main job, the generated length).
    pub frames: Option<usize>,
    /// Show progress bars.
    pub progress: bool,
    /// Make the pictures.
    pub pictures: bool,
    /// Print the tables to stdout.
    pub print: bool,
    /// Block-bootstrap intervals and paired margins of the thesis split ([`Margins`]); `None`:
    /// none computed.
    pub bootstrap: Option<BlockBootstrap>,
    /// Row names the paired margins are taken against (those that ran).
    pub margin_references: Vec<String>,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions {
            data: None,
            out: PathBuf::from("out/compare"),
            split: SplitKind::Thesis,
            test_scenes: vec![THESIS_TEST],
            estimators: None,
            config: None,
            models: PathBuf::from("models"),
            frames: None,
            progress: true,
            pictures: true,
            print: true,
            bootstrap: Some(BlockBootstrap::default()),
            margin_references: default_margin_references(),
        }
    }
}

/// The rows margins are taken against by default: the classical estimator and the no-radar
/// baseline.
pub fn default_margin_references() -> Vec<String> {
    vec!["cfar-ism".into(), "column-prior".into()]
}

/// One row of the comparison: a named estimator config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RowSpec {
    /// Row name in the tables and `report.json`.
    pub name: String,
    /// Key for `--estimators` (default: the name).
    #[serde(default)]
    pub key: Option<String>,
    /// Registry name of the estimator.
    pub kind: String,
    /// Its parameters (`null` = defaults).
    #[serde(default)]
    pub params: serde_json::Value,
    /// Feed it the donor scene's cubes (the shuffled-radar ablation).
    #[serde(default)]
    pub shuffled_radar: bool,
    /// Model files the row needs; a missing one makes the row skipped with that reason. The
    /// first one's model card (`NAME.card.json`) gives params and GMACs.
    #[serde(default)]
    pub models: Vec<PathBuf>,
}

impl RowSpec {
    /// The `--estimators` key.
    pub fn key(&self) -> &str {
        self.key.as_deref().unwrap_or(&self.name)
    }
    fn new(key: &str, name: &str, kind: &str, params: serde_json::Value, models: Vec<PathBuf>) -> Self {
        RowSpec { name: name.into(), key: Some(key.into()), kind: kind.into(), params, shuffled_radar: false, models }
    }
}

/// The built-in rows (module docs), models under `models`.
pub fn builtin_rows(models: &Path) -> Vec<RowSpec> {
    let m = |f: &str| models.join(f);
    let path = |p: PathBuf| serde_json::Value::String(p.display().to_string());
    let fr = m("first_return.onnx");
    let dmax = m("first_return_doppler_max.onnx");
    let (enc, head) = (m("temporal_encoder.onnx"), m("temporal_fusion_head.onnx"));
    let mut shuffled = RowSpec::new(
        "first-return-shuffled",
        "first-return (shuffled radar)",
        "first-return",
        serde_json::json!({"model": path(fr.clone())}),
        vec![fr.clone()],
    );
    shuffled.shuffled_radar = true;
    vec![
        RowSpec::new("always-no-hit", "always-no-hit", "always-no-hit", serde_json::Value::Null, vec![]),
        RowSpec::new("column-prior", "column-prior", COLUMN_PRIOR, serde_json::Value::Null, vec![]),
        RowSpec::new("cfar-ism", "cfar-ism", "cfar-ism", serde_json::Value::Null, vec![]),
        RowSpec::new(
            "polarnet",
            "polarnet",
            "polarnet",
            serde_json::json!({"model": path(m("polarnet.onnx"))}),
            vec![m("polarnet.onnx")],
        ),
        RowSpec::new(
            "first-return-doppler-max",
            "first-return (Doppler max)",
            "first-return",
            serde_json::json!({"model": path(dmax.clone())}),
            vec![dmax],
        ),
        RowSpec::new(
            "first-return",
            "first-return (full cube)",
            "first-return",
            serde_json::json!({"model": path(fr.clone())}),
            vec![fr.clone()],
        ),
        RowSpec::new(
            "temporal",
            "temporal",
            "temporal",
            serde_json::json!({"encoder": path(enc.clone()), "fusion_head": path(head.clone())}),
            vec![enc, head],
        ),
        RowSpec::new(
            "learned-ism",
            "learned-ism",
            "learned-ism",
            serde_json::json!({"inner": {"kind": "first-return", "params": {"model": path(fr.clone())}}}),
            vec![fr],
        ),
        shuffled,
    ]
}

/// The diagnostic oracle row (only when `--estimators` asks for `oracle`).
pub fn oracle_row() -> RowSpec {
    RowSpec::new(ORACLE, ORACLE, ORACLE, serde_json::Value::Null, vec![])
}

/// A `--config` file: `{"rows": [RowSpec, …]}`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RowConfig {
    /// The rows.
    pub rows: Vec<RowSpec>,
}

/// Read a `--config` file.
pub fn load_config(path: &Path) -> Result<RowConfig> {
    let text = std::fs::read_to_string(path).map_err(io_err(path))?;
    radar_ogm::json::from_str_field(&text).map_err(|(field, e)| CompareError::Config {
        path: path.to_path_buf(),
        reason: if field.is_empty() { e.to_string() } else { format!("field {field}: {e}") },
    })
}

/// The rows to run: built-ins with config rows replacing them by key (others appended), then
/// filtered and ordered by `estimators` when given (`oracle` is available there).
pub fn select_rows(builtin: Vec<RowSpec>, config: &RowConfig, estimators: Option<&[String]>) -> Result<Vec<RowSpec>> {
    let mut rows = builtin;
    for row in &config.rows {
        match rows.iter_mut().find(|r| r.key() == row.key()) {
            Some(slot) => *slot = row.clone(),
            None => rows.push(row.clone()),
        }
    }
    let Some(keys) = estimators else { return Ok(rows) };
    if !rows.iter().any(|r| r.key() == ORACLE) {
        rows.push(oracle_row());
    }
    let mut out = Vec::with_capacity(keys.len());
    for key in keys {
        let key = key.trim();
        match rows.iter().find(|r| r.key() == key) {
            Some(r) => out.push(r.clone()),
            None => {
                return Err(CompareError::UnknownRow {
                    key: key.into(),
                    known: rows.iter().map(|r| r.key().to_string()).collect(),
                })
            }
        }
    }
    Ok(out)
}

/// Every estimator the comparison knows: cfar-ism, the ONNX estimators, the baselines and the
/// diagnostic oracle. Add your own with `register` before calling [`run`].
pub fn default_registry() -> EstimatorRegistry {
    let mut registry = EstimatorRegistry::new();
    radar_ogm_cfar::register(&mut registry);
    radar_ogm_onnx::register(&mut registry);
    radar_ogm_baselines::register(&mut registry);
    radar_ogm_baselines::register_diagnostics(&mut registry);
    registry
}

/// The scenes of a dataset folder: `scene_N` sub-folders by number.
#[derive(Clone, Debug)]
pub struct Dataset {
    /// The folder.
    pub dir: PathBuf,
    /// Scene number → folder.
    pub scenes: BTreeMap<usize, PathBuf>,
}

impl Dataset {
    /// List `dir/scene_N`.
    pub fn open(dir: &Path) -> Result<Self> {
        let entries = std::fs::read_dir(dir).map_err(io_err(dir))?;
        let mut scenes = BTreeMap::new();
        for entry in entries {
            let entry = entry.map_err(io_err(dir))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if let Some(n) = name.strip_prefix("scene_").and_then(|n| n.parse::<usize>().ok()) {
                if entry.path().join("scene.json").is_file() {
                    scenes.insert(n, entry.path());
                }
            }
        }
        if scenes.is_empty() {
            return Err(CompareError::Data { dir: dir.into(), reason: "no scene_N folder with a scene.json".into() });
        }
        Ok(Dataset { dir: dir.to_path_buf(), scenes })
    }
    /// Scenes that carry labels (`first_return.npy`).
    pub fn labelled(&self) -> Vec<usize> {
        self.scenes.iter().filter(|(_, d)| d.join("first_return.npy").is_file()).map(|(&n, _)| n).collect()
    }
    fn scene(&self, n: usize) -> Result<&PathBuf> {
        self.scenes.get(&n).ok_or_else(|| CompareError::Data {
            dir: self.dir.clone(),
            reason: format!("scene {n} is not in the dataset (has {:?})", self.scenes.keys().collect::<Vec<_>>()),
        })
    }
    /// The shuffled-radar donor of test scene `test` (module docs).
    pub fn donor(&self, test: usize) -> Option<usize> {
        if test != THESIS_VALIDATION && self.scenes.contains_key(&THESIS_VALIDATION) {
            return Some(THESIS_VALIDATION);
        }
        self.scenes.range(test + 1..).next().or_else(|| self.scenes.range(..test).next()).map(|(&n, _)| n)
    }
}

/// Train / validation / test scene numbers (report.json's `split`).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SplitSpec {
    /// Scenes the column prior (and the learned models) were fitted on.
    pub train: Vec<usize>,
    /// Validation scenes.
    pub validation: Vec<usize>,
    /// Scenes scored.
    pub test: Vec<usize>,
}

/// One scored row of `report.json` (DESIGN.md §7).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodRow {
    /// Row name.
    pub name: String,
    /// Mean IoU_free over frames.
    pub iou_free: f64,
    /// Mean IoU_unfree over frames.
    pub iou_unfree: f64,
    /// Mean mIoU over frames.
    pub miou: f64,
    /// Mean first-return MAE, m.
    pub mae_m: f64,
    /// Population variance of the per-frame MAE, m².
    pub frame_mae_var_m2: f64,
    /// Frames scored.
    pub frames: usize,
    /// Mean `estimate_into` time per frame, ms.
    pub ms_per_frame: f64,
    /// Network parameters (model card), if known.
    pub params: Option<u64>,
    /// Network GMACs per frame (model card), if known.
    pub gmacs: Option<f64>,
}

/// A row that did not run, and why.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SkippedRow {
    /// Row name.
    pub name: String,
    /// Why.
    pub reason: String,
}

/// A frame of a scored row that did not reach the metrics (the row's other frames did).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SkippedFrame {
    /// Row name.
    pub name: String,
    /// Scene number.
    pub scene: usize,
    /// Frame index in the scene (0-based).
    pub frame: usize,
    /// Why (the pipeline's skip reason).
    pub reason: String,
}

/// One held-out scene of `--split loso`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fold {
    /// The held-out scene.
    pub test_scene: usize,
    /// Its rows.
    pub methods: Vec<MethodRow>,
}

/// Macro mean ± sample standard deviation of one row over the folds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct MacroRow {
    pub name: String,
    /// Folds the row ran in.
    pub folds: usize,
    pub iou_free_mean: f64,
    pub iou_free_std: f64,
    pub iou_unfree_mean: f64,
    pub iou_unfree_std: f64,
    pub miou_mean: f64,
    pub miou_std: f64,
    pub mae_m_mean: f64,
    pub mae_m_std: f64,
    pub frame_mae_var_m2_mean: f64,
    pub frame_mae_var_m2_std: f64,
    pub ms_per_frame_mean: f64,
    pub ms_per_frame_std: f64,
}

/// `report.json`'s `macro`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Macro {
    /// One row per method.
    pub methods: Vec<MacroRow>,
}

/// `OUT/report.json` (DESIGN.md §7), plus `skipped`: the rows that could not run, with why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Geometry name.
    pub geometry: String,
    /// The split (for `loso`: test = every fold's scene, train = validation = []).
    pub split: SplitSpec,
    /// Rows (thesis split).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub methods: Option<Vec<MethodRow>>,
    /// Folds (`loso`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub folds: Option<Vec<Fold>>,
    /// Macro mean ± std over folds (`loso`).
    #[serde(default, rename = "macro", skip_serializing_if = "Option::is_none")]
    pub macro_: Option<Macro>,
    /// Rows that did not run.
    pub skipped: Vec<SkippedRow>,
    /// Frames of scored rows that did not reach the metrics (absent when there are none, so a
    /// clean run's `report.json` is exactly DESIGN.md §7 plus `skipped`). With `--split loso`
    /// the frames of every fold.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub skipped_frames: Vec<SkippedFrame>,
    /// Block-bootstrap intervals and paired margins (thesis split; absent with `--split loso`
    /// or `--bootstrap-resamples 0`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margins: Option<Margins>,
}

/// `report.json`'s `margins`: how much each figure depends on which frames were scored
/// ([`radar_ogm::bootstrap`]: circular blocks of consecutive frames, resampled per test scene).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Margins {
    /// The bootstrap's settings (block length in frames, resamples, level, seed).
    pub bootstrap: BlockBootstrap,
    /// The rows the paired margins are taken against (those that ran).
    pub references: Vec<String>,
    /// One entry per scored row, in table order.
    pub methods: Vec<MarginRow>,
}

/// A row's intervals.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarginRow {
    /// Row name.
    pub name: String,
    /// Frames of the row.
    pub frames: usize,
    /// Mean first-return MAE, m.
    pub mae_m: Interval,
    /// Mean mIoU.
    pub miou: Interval,
    /// Paired margins against each reference (not against itself).
    pub against: Vec<PairedMargin>,
}

/// A row against a reference row over the frames both scored, resampled together.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairedMargin {
    /// The reference row.
    pub reference: String,
    /// Frames both rows scored.
    pub frames: usize,
    /// MAE(row) / MAE(reference); `null` where the reference's MAE is 0 (on the frames or on
    /// a resample of them), so that the ratio is undefined.
    pub mae_ratio: Option<Interval>,
    /// mIoU(row) − mIoU(reference).
    pub miou_difference: Interval,
}

/// One row's per-frame values, paired by (scene, frame) with another's where asked: the scene
/// lengths (in order) and the aligned series.
fn aligned(frames: &[FrameScore], other: Option<&[FrameScore]>) -> (Vec<usize>, Vec<FrameMetrics>, Vec<FrameMetrics>) {
    let theirs: BTreeMap<(usize, usize), FrameMetrics> =
        other.map(|o| o.iter().map(|f| ((f.0, f.1), f.2)).collect()).unwrap_or_default();
    let mut groups: Vec<usize> = Vec::new();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let mut last_scene = None;
    for &(scene, frame, m) in frames {
        let pair = match other {
            Some(_) => match theirs.get(&(scene, frame)) {
                Some(&t) => Some(t),
                None => continue,
            },
            None => None,
        };
        if last_scene != Some(scene) {
            groups.push(0);
            last_scene = Some(scene);
        }
        if let Some(g) = groups.last_mut() {
            *g += 1;
        }
        a.push(m);
        if let Some(t) = pair {
            b.push(t);
        }
    }
    (groups, a, b)
}

/// The intervals of every row and its paired margins against each reference row present in
/// `per_frame` (per-frame metrics per row, frames in scene order).
pub fn margins(
    per_frame: &[(String, Vec<FrameScore>)],
    references: &[String],
    bootstrap: &BlockBootstrap,
) -> Result<Margins> {
    bootstrap.validate()?;
    let present: Vec<String> = references.iter().filter(|r| per_frame.iter().any(|(n, _)| n == *r)).cloned().collect();
    let mut methods = Vec::new();
    for (name, frames) in per_frame {
        let (groups, a, _) = aligned(frames, None);
        let mae: Vec<f64> = a.iter().map(|m| m.mae_m).collect();
        let miou: Vec<f64> = a.iter().map(|m| m.miou).collect();
        let mut against = Vec::new();
        for r in &present {
            if r == name {
                continue;
            }
            let Some((_, theirs)) = per_frame.iter().find(|(n, _)| n == r) else { continue };
            let (groups, a, b) = aligned(frames, Some(theirs));
            if a.is_empty() {
                continue;
            }
            let col = |v: &[FrameMetrics], f: fn(&FrameMetrics) -> f64| v.iter().map(f).collect::<Vec<f64>>();
            let (num, den) = (col(&a, |m| m.mae_m), col(&b, |m| m.mae_m));
            // Inputs are finite (metrics) and of equal length, and the settings were checked
            // above, so the only failure left is a zero MAE of the reference: undefined, not an error.
            let mae_ratio = bootstrap.ratio_of_means(&format!("MAE of `{name}` / `{r}`"), &groups, &num, &den).ok();
            against.push(PairedMargin {
                reference: r.clone(),
                frames: a.len(),
                mae_ratio,
                miou_difference: bootstrap.difference_of_means(
                    &format!("mIoU of `{name}` − `{r}`"),
                    &groups,
                    &col(&a, |m| m.miou),
                    &col(&b, |m| m.miou),
                )?,
            });
        }
        methods.push(MarginRow {
            name: name.clone(),
            frames: a.len(),
            mae_m: bootstrap.mean(&format!("MAE of `{name}`"), &groups, &mae)?,
            miou: bootstrap.mean(&format!("mIoU of `{name}`"), &groups, &miou)?,
            against,
        });
    }
    Ok(Margins { bootstrap: *bootstrap, references: present, methods })
}

/// The margins as a Markdown table (one column pair per reference).
pub fn margins_table(m: &Margins) -> String {
    let mut s = String::new();
    let iv = |i: &Interval, p: usize| format!("{:.p$} [{:.p$}, {:.p$}]", i.estimate, i.lo, i.hi);
    let mut head = "| method | frames | MAE (m) | mIoU |".to_string();
    let mut rule = "|---|---:|---:|---:|".to_string();
    for r in &m.references {
        let _ = write!(head, " MAE / {r} | mIoU − {r} |");
        rule.push_str("---:|---:|");
    }
    let _ = writeln!(s, "{head}\n{rule}");
    for row in &m.methods {
        let _ = write!(s, "| {} | {} | {} | {} |", row.name, row.frames, iv(&row.mae_m, 2), iv(&row.miou, 3));
        for r in &m.references {
            match row.against.iter().find(|a| &a.reference == r) {
                Some(a) => {
                    let ratio = a.mae_ratio.as_ref().map_or("undefined (its MAE is 0)".into(), |r| iv(r, 3));
                    let _ = write!(s, " {} | {} |", ratio, iv(&a.miou_difference, 3));
                }
                None => s.push_str(" – | – |"),
            }
        }
        s.push('\n');
    }
    s
}

/// The paragraph above the margins table: what the brackets are.
fn margins_note(m: &Margins) -> String {
    format!(
        "Brackets: {:.0} % percentile intervals of a circular block bootstrap over the scored frames \
         ({} resamples, blocks of {} consecutive frames resampled within each test scene, seed {}; \
         `radar_ogm::bootstrap`). A ratio or difference resamples the same frames for both rows. \
         They show how much a figure depends on which frames of this drive were scored, not on \
         the training seed or the world's layout.\n",
        100.0 * m.bootstrap.level,
        m.bootstrap.resamples,
        m.bootstrap.block,
        m.bootstrap.seed
    )
}

/// Efficiency of a row (the second table; not in `report.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Efficiency {
    /// Row name.
    pub name: String,
    /// Network parameters, if known.
    pub params: Option<u64>,
    /// GMACs per frame, if known.
    pub gmacs: Option<f64>,
    /// Mean ms per frame (`estimate_into`).
    pub ms_per_frame: f64,
    /// 1000 / ms per frame.
    pub frames_per_s: f64,
    /// Peak resident set size of the process after this row ran (VmHWM), MiB.
    pub peak_rss_mib: Option<f64>,
}

/// One scored frame: (scene number, frame index, metrics).
pub type FrameScore = (usize, usize, FrameMetrics);

/// What [`run`] returns besides the files it wrote.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The report (as written to `report.json`).
    pub report: Report,
    /// Efficiency rows (first fold for `loso`).
    pub efficiency: Vec<Efficiency>,
    /// The printed tables (as in `report.md`).
    pub tables: String,
    /// The pictures written.
    pub pictures: Vec<PlotInfo>,
    /// Per row: per-frame metrics of the (first) fold, for curves and tests.
    pub per_frame: Vec<(String, Vec<FrameScore>)>,
}

/// Peak RSS of this process (VmHWM of /proc/self/status), MiB; `None` where unavailable.
pub fn peak_rss_mib() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = text.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// `params` and `gmacs` from a model's card (`NAME.card.json` next to `NAME.onnx`:
/// `complexity.params`, `complexity.gmacs`), where present.
pub fn model_complexity(model: &Path) -> (Option<u64>, Option<f64>) {
    let card = model.with_extension("card.json");
    let Ok(text) = std::fs::read_to_string(&card) else { return (None, None) };
    let Ok(json) = serde_json::from_str::<serde_json::Value>(&text) else { return (None, None) };
    let c = json.get("complexity").unwrap_or(&json);
    (c.get("params").and_then(|v| v.as_u64()), c.get("gmacs").and_then(|v| v.as_f64()))
}

/// The shuffled-radar wrapper (module docs): the inner estimator sees, as the n-th frame of a
/// run, the cube of donor frame n mod T_donor; timestamp and pose stay the test frame's.
pub struct ShuffledRadar {
    name: String,
    inner: Box<dyn OccupancyEstimator>,
    donor: SceneReader,
    cube: RdaCube,
    seen: usize,
}

impl ShuffledRadar {
    /// Wrap `inner`, feeding it `donor`'s cubes (geometry checked).
    pub fn new(name: impl Into<String>, inner: Box<dyn OccupancyEstimator>, donor: SceneReader) -> Result<Self> {
        inner
            .geometry()
            .check_same(&format!("shuffled-radar donor `{}`", donor.dir().display()), &donor.meta().geometry)?;
        if donor.is_empty() {
            return Err(CompareError::Data {
                dir: donor.dir().to_path_buf(),
                reason: "donor scene has no frame".into(),
            });
        }
        let cube = RdaCube::zeros(inner.geometry());
        Ok(ShuffledRadar { name: name.into(), inner, donor, cube, seen: 0 })
    }
}

impl OccupancyEstimator for ShuffledRadar {
    fn name(&self) -> &str {
        &self.name
    }
    fn geometry(&self) -> &PolarGeometry {
        self.inner.geometry()
    }
    fn estimate_into(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> radar_ogm::Result<()> {
        let k = self.seen % self.donor.len();
        self.seen += 1;
        self.donor.cube_into(k, &mut self.cube)?;
        let shuffled = EstimatorInput { cube: &self.cube, ..*input };
        self.inner.estimate_into(&shuffled, out)
    }
    fn reset(&mut self) {
        self.seen = 0;
        self.inner.reset();
    }
}

/// Write the main job's scenes under `dir` unless already there with `frames` frames: scene 6
/// (test, LiDAR labels, no sweeps kept) and scene 2 (donor of the shuffled row, cubes only),
/// both through `radar-ogm simulate`'s code (seed 0, compact geometry).
pub fn ensure_main_job_data(dir: &Path, frames: usize) -> Result<()> {
    let stamp = dir.join("main-job.json");
    // `version` changes whenever the simulated world does, so that a cache of an older world is
    // regenerated (3: road users yield to the ego, stops at junctions, per-sensor noise picks;
    // 4: busy junction-traffic test scene, nothing static on the carriageway; 5: rough ground,
    // σ0 + 10 dB; 6: junction-traffic with twice the traffic, detached buildings on every side,
    // corners that follow the layout, fewer parked cars).
    let want = serde_json::json!({"frames": frames, "seed": 0, "geometry": "compact", "scenes": [2, 6], "version": 6,
        "config": serde_json::from_str::<serde_json::Value>(MAIN_JOB_SIM_CONFIG).unwrap_or_default()});
    // A cache with at least `frames` frames of the same world is reused (runs are capped by
    // `--frames`).
    if let Ok(text) = std::fs::read_to_string(&stamp) {
        if let Ok(mut have) = serde_json::from_str::<serde_json::Value>(&text) {
            let cached = have.get("frames").and_then(|f| f.as_u64()).unwrap_or(0);
            if let (Some(obj), Some(f)) = (have.as_object_mut(), want.get("frames")) {
                obj.insert("frames".into(), f.clone());
            }
            if have == want && cached >= frames as u64 && dir.join("scene_6/first_return.npy").is_file() {
                return Ok(());
            }
        }
    }
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let config_path = dir.join("sim_config.json");
    std::fs::write(&config_path, MAIN_JOB_SIM_CONFIG).map_err(io_err(&config_path))?;
    for (scene, labels) in [(THESIS_TEST, "lidar"), (THESIS_VALIDATION, "none")] {
        let args = crate::cmd::simulate::Args {
            geometry: "compact".into(),
            scenes: 7,
            frames,
            out: dir.to_path_buf(),
            seed: 0,
            save_lidar: false,
            labels: labels.into(),
            radar_level: None,
            config: Some(config_path.clone()),
            only: vec![scene],
            // The cache is stale (checked above): its scene folders are regenerated.
            force: true,
        };
        eprintln!("main job: generating scene_{scene} ({frames} frames, labels: {labels}) under {}", dir.display());
        crate::cmd::simulate::run(args).map_err(|e| CompareError::Generate {
            scene,
            dir: dir.to_path_buf(),
            message: format!("{e:#}"),
        })?;
    }
    std::fs::write(&stamp, want.to_string()).map_err(io_err(&stamp))?;
    Ok(())
}

/// How a fold gets its column prior.
enum PriorSource {
    /// Fit on these scenes' labels.
    Fit(Vec<usize>),
    /// Use the row's own parameters (the shipped file).
    Row,
}

struct FoldPlan {
    test: Vec<usize>,
    prior: PriorSource,
}

/// A row's outcome in one fold.
struct RowRun {
    row: RowSpec,
    frames: Vec<(usize, usize, FrameMetrics)>,
    estimate_ms: Vec<f64>,
    chosen: BTreeMap<(usize, usize), FirstReturn>,
    peak_rss_mib: Option<f64>,
    skipped_frames: Vec<SkippedFrame>,
}

struct FoldResult {
    rows: Vec<RowRun>,
    skipped: Vec<SkippedRow>,
    targets: BTreeMap<(usize, usize), FirstReturn>,
}

fn summary(run: &RowRun) -> Result<MethodRow> {
    let seq = SequenceMetrics { method: run.row.name.clone(), frames: run.frames.iter().map(|f| f.2).collect() };
    let s: MethodSummary = seq.summary()?;
    let (params, gmacs) = run.row.models.first().map(|m| model_complexity(m)).unwrap_or((None, None));
    Ok(MethodRow {
        name: run.row.name.clone(),
        iou_free: s.iou_free,
        iou_unfree: s.iou_unfree,
        miou: s.miou,
        mae_m: s.mae_m,
        frame_mae_var_m2: s.mae_var_m2,
        frames: s.frames,
        ms_per_frame: run.estimate_ms.iter().sum::<f64>() / run.estimate_ms.len().max(1) as f64,
        params,
        gmacs,
    })
}

/// Why a row cannot run before building it: a missing model file, or ONNX Runtime unavailable
/// for a kind that needs it.
fn precheck(row: &RowSpec) -> Option<String> {
    if let Some(missing) = row.models.iter().find(|m| !m.is_file()) {
        return Some(format!(
            "model file `{}` not found (train and export it: training/README.md, or pass --models DIR)",
            missing.display()
        ));
    }
    if matches!(row.kind.as_str(), "first-return" | "polarnet" | "temporal" | "learned-ism") {
        if let Err(e) = radar_ogm_onnx::runtime::environment() {
            return Some(e.to_string());
        }
    }
    None
}

struct Context<'a> {
    dataset: &'a Dataset,
    registry: &'a EstimatorRegistry,
    options: &'a CompareOptions,
    geometry: PolarGeometry,
}

fn bar(options: &CompareOptions, total: usize, message: String) -> ProgressBar {
    let bar = if options.progress { ProgressBar::new(total as u64) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template("{msg:48} [{bar:30}] {pos}/{len} frames ({per_sec}, eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message(message);
    bar
}

fn build(
    ctx: &Context<'_>,
    row: &RowSpec,
    scene: usize,
    prior: Option<&ColumnPrior>,
) -> Result<Box<dyn OccupancyEstimator>> {
    let g = &ctx.geometry;
    let mut estimator: Box<dyn OccupancyEstimator> = if row.kind == COLUMN_PRIOR && row.params.is_null() {
        match prior {
            Some(p) => Box::new(ColumnPriorEstimator::from_prior(p.clone(), g).map_err(radar_ogm::Error::from)?),
            None => ctx.registry.build(
                &EstimatorConfig {
                    kind: COLUMN_PRIOR.into(),
                    params: serde_json::json!({"model": ctx.options.models.join("column_prior.json")}),
                },
                g,
            )?,
        }
    } else if row.kind == ORACLE && row.params.is_null() {
        let dir = ctx.dataset.scene(scene)?;
        ctx.registry.build(&EstimatorConfig { kind: ORACLE.into(), params: serde_json::json!({"scene": dir}) }, g)?
    } else {
        ctx.registry.build(&EstimatorConfig { kind: row.kind.clone(), params: row.params.clone() }, g)?
    };
    if row.shuffled_radar {
        let donor = ctx.dataset.donor(scene).ok_or_else(|| CompareError::Data {
            dir: ctx.dataset.dir.clone(),
            reason: format!("the shuffled-radar row needs a second scene besides scene {scene}"),
        })?;
        let reader = crate::scene::open(ctx.dataset.scene(donor)?)?;
        estimator = Box::new(ShuffledRadar::new(format!("{} ← scene_{donor}", row.name), estimator, reader)?);
    }
    Ok(estimator)
}

fn chosen_frames(n: usize) -> Vec<usize> {
    let mut v: Vec<usize> = [n / 4, n / 2, (3 * n) / 4].into_iter().filter(|&k| k < n).collect();
    v.dedup();
    v
}

fn fit_prior(ctx: &Context<'_>, scenes: &[usize]) -> Result<Option<ColumnPrior>> {
    let mut labels = Vec::new();
    let mut used = Vec::new();
    for &n in scenes {
        let Ok(dir) = ctx.dataset.scene(n) else { continue };
        if !dir.join("first_return.npy").is_file() {
            continue;
        }
        let reader = crate::scene::open(dir)?;
        labels.extend(reader.first_returns()?);
        used.push(n);
    }
    if labels.is_empty() {
        return Ok(None);
    }
    let refs: Vec<&FirstReturn> = labels.iter().collect();
    let training = serde_json::json!({
        "data": ctx.dataset.dir.display().to_string(),
        "train_scenes": used,
        "frames": labels.len(),
        "fitted_by": "radar-ogm compare",
    });
    Ok(Some(ColumnPrior::fit(&refs, &ctx.geometry, training).map_err(radar_ogm::Error::from)?))
}

fn run_fold(ctx: &Context<'_>, plan: &FoldPlan, rows: &[RowSpec], keep_pictures: bool) -> Result<FoldResult> {
    let prior = match &plan.prior {
        PriorSource::Fit(scenes) => fit_prior(ctx, scenes)?,
        PriorSource::Row => None,
    };
    if let (Some(p), PriorSource::Fit(_)) = (&prior, &plan.prior) {
        if keep_pictures {
            let path = ctx.options.out.join("column_prior.json");
            p.save(&path).map_err(radar_ogm::Error::from)?;
        }
    }
    let mut result = FoldResult { rows: Vec::new(), skipped: Vec::new(), targets: BTreeMap::new() };
    let first_scene = plan.test.first().copied();
    for row in rows {
        if let Some(reason) = precheck(row) {
            result.skipped.push(SkippedRow { name: row.name.clone(), reason });
            continue;
        }
        if row.kind == COLUMN_PRIOR
            && row.params.is_null()
            && prior.is_none()
            && matches!(plan.prior, PriorSource::Fit(_))
        {
            result.skipped.push(SkippedRow {
                name: row.name.clone(),
                reason: "no labelled training scene to fit the column prior on".into(),
            });
            continue;
        }
        let mut run = RowRun {
            row: row.clone(),
            frames: Vec::new(),
            estimate_ms: Vec::new(),
            chosen: BTreeMap::new(),
            peak_rss_mib: None,
            skipped_frames: Vec::new(),
        };
        let mut skipped = None;
        for &scene in &plan.test {
            let dir = ctx.dataset.scene(scene)?;
            let mut estimator = match build(ctx, row, scene, prior.as_ref()) {
                Ok(e) => e,
                Err(CompareError::Core(radar_ogm::Error::UnknownEstimator { name, known })) => {
                    return Err(radar_ogm::Error::UnknownEstimator { name, known }.into())
                }
                Err(e) => {
                    skipped = Some(format!("{e}"));
                    break;
                }
            };
            let mut reader = crate::scene::open(dir)?;
            let mut labels = SceneLabels::from_scene(&reader)?;
            let n = ctx.options.frames.map_or(reader.len(), |m| m.min(reader.len()));
            let chosen = if keep_pictures && Some(scene) == first_scene { chosen_frames(n) } else { vec![] };
            let options = PipelineOptions { max_frames: ctx.options.frames, ..PipelineOptions::default() };
            let progress = bar(ctx.options, n, format!("{} on scene_{scene}", row.name));
            let mut kept = BTreeMap::new();
            let mut targets = BTreeMap::new();
            let report =
                Pipeline::new(&mut *estimator, &mut labels).options(options).run_with(&mut reader, |event| {
                    progress.set_position(event.done as u64);
                    match &event.outcome {
                        FrameOutcome::Processed { estimate, target, .. } if chosen.contains(&event.index) => {
                            kept.insert((scene, event.index), estimate.first_return.clone());
                            targets.insert((scene, event.index), (*target).clone());
                        }
                        FrameOutcome::Skipped { reason, .. } => {
                            let line = format!("{} scene_{scene} frame {} skipped: {reason}", row.name, event.index);
                            // A hidden bar (no TTY, or progress off) drops `println`; the skip must
                            // still reach the user.
                            if progress.is_hidden() {
                                if ctx.options.print {
                                    eprintln!("warning: {line}");
                                }
                            } else {
                                progress.println(line);
                            }
                        }
                        _ => {}
                    }
                })?;
            progress.finish_and_clear();
            if report.frames.is_empty() {
                skipped = Some(format!("no frame of scene_{scene} reached the metrics: {}", report.skip_summary()));
                break;
            }
            run.frames.extend(report.frames.iter().map(|f| (scene, f.index, f.metrics)));
            run.estimate_ms.extend(report.frames.iter().map(|f| f.times.estimate_ms));
            run.chosen.extend(kept);
            run.skipped_frames.extend(report.skipped.iter().map(|k| SkippedFrame {
                name: row.name.clone(),
                scene,
                frame: k.index,
                reason: k.reason.to_string(),
            }));
            result.targets.extend(targets);
        }
        if let Some(reason) = skipped {
            if ctx.options.print {
                eprintln!("warning: row `{}` skipped: {reason}", row.name);
            }
            result.skipped.push(SkippedRow { name: row.name.clone(), reason });
            continue;
        }
        run.peak_rss_mib = peak_rss_mib();
        result.rows.push(run);
    }
    Ok(result)
}

fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n.max(1.0);
    let var = if values.len() > 1 { values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (mean, var.sqrt())
}

/// Macro mean ± sample std over folds, rows in first-seen order.
pub fn macro_rows(folds: &[Fold]) -> Vec<MacroRow> {
    let mut names: Vec<&str> = Vec::new();
    for f in folds {
        for m in &f.methods {
            if !names.contains(&m.name.as_str()) {
                names.push(&m.name);
            }
        }
    }
    names
        .into_iter()
        .map(|name| {
            let rows: Vec<&MethodRow> =
                folds.iter().flat_map(|f| f.methods.iter().filter(|m| m.name == name)).collect();
            let ms = |f: fn(&MethodRow) -> f64| mean_std(&rows.iter().map(|r| f(r)).collect::<Vec<_>>());
            let (iou_free_mean, iou_free_std) = ms(|r| r.iou_free);
            let (iou_unfree_mean, iou_unfree_std) = ms(|r| r.iou_unfree);
            let (miou_mean, miou_std) = ms(|r| r.miou);
            let (mae_m_mean, mae_m_std) = ms(|r| r.mae_m);
            let (frame_mae_var_m2_mean, frame_mae_var_m2_std) = ms(|r| r.frame_mae_var_m2);
            let (ms_per_frame_mean, ms_per_frame_std) = ms(|r| r.ms_per_frame);
            MacroRow {
                name: name.to_string(),
                folds: rows.len(),
                iou_free_mean,
                iou_free_std,
                iou_unfree_mean,
                iou_unfree_std,
                miou_mean,
                miou_std,
                mae_m_mean,
                mae_m_std,
                frame_mae_var_m2_mean,
                frame_mae_var_m2_std,
                ms_per_frame_mean,
                ms_per_frame_std,
            }
        })
        .collect()
}

fn opt_int(v: Option<u64>) -> String {
    v.map_or("–".into(), |p| if p >= 1_000_000 { format!("{:.2} M", p as f64 / 1e6) } else { format!("{p}") })
}

/// The accuracy table (Markdown, also printed).
pub fn accuracy_table(methods: &[MethodRow], skipped: &[SkippedRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "| method | IoU_free | IoU_unfree | mIoU | MAE (m) | frame-MAE var (m²) | frames |");
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|");
    for m in methods {
        let _ = writeln!(
            s,
            "| {} | {:.3} | {:.3} | {:.3} | {:.2} | {:.2} | {} |",
            m.name, m.iou_free, m.iou_unfree, m.miou, m.mae_m, m.frame_mae_var_m2, m.frames
        );
    }
    for k in skipped {
        let _ = writeln!(s, "| {} | skipped: {} | | | | | |", k.name, k.reason.replace('|', "/"));
    }
    s
}

/// Frames of scored rows that did not reach the metrics: per row and scene the count, the
/// first frames and the first reason (Markdown, also printed; every frame is in `report.json`).
pub fn skipped_frames_table(frames: &[SkippedFrame]) -> String {
    let mut groups: Vec<((&str, usize), Vec<&SkippedFrame>)> = Vec::new();
    for f in frames {
        let key = (f.name.as_str(), f.scene);
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(f),
            None => groups.push((key, vec![f])),
        }
    }
    let mut s = String::new();
    let _ = writeln!(s, "| method | scene | frames skipped | first frames | first reason |");
    let _ = writeln!(s, "|---|---:|---:|---|---|");
    for ((name, scene), v) in &groups {
        let first: Vec<String> = v.iter().take(5).map(|f| f.frame.to_string()).collect();
        let more = if v.len() > 5 { ", …" } else { "" };
        let reason = v.first().map_or(String::new(), |f| f.reason.replace('|', "/"));
        let _ = writeln!(s, "| {name} | {scene} | {} | {}{more} | {reason} |", v.len(), first.join(", "));
    }
    s
}

/// The efficiency table (Markdown, also printed).
pub fn efficiency_table(rows: &[Efficiency], skipped: &[SkippedRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "| method | params | GMACs | ms / frame | frames / s | peak RSS of the process (MiB) |");
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|");
    for e in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.2} | {:.1} | {} |",
            e.name,
            opt_int(e.params),
            e.gmacs.map_or("–".into(), |g| format!("{g:.3}")),
            e.ms_per_frame,
            e.frames_per_s,
            e.peak_rss_mib.map_or("–".into(), |m| format!("{m:.0}")),
        );
    }
    for k in skipped {
        let _ = writeln!(s, "| {} | skipped | | | | |", k.name);
    }
    s
}

/// The LOSO macro table (Markdown).
pub fn macro_table(rows: &[MacroRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "| method | folds | IoU_free | IoU_unfree | mIoU | MAE (m) | frame-MAE var (m²) |");
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|");
    for m in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {:.3} ± {:.3} | {:.3} ± {:.3} | {:.3} ± {:.3} | {:.2} ± {:.2} | {:.2} ± {:.2} |",
            m.name,
            m.folds,
            m.iou_free_mean,
            m.iou_free_std,
            m.iou_unfree_mean,
            m.iou_unfree_std,
            m.miou_mean,
            m.miou_std,
            m.mae_m_mean,
            m.mae_m_std,
            m.frame_mae_var_m2_mean,
            m.frame_mae_var_m2_std
        );
    }
    s
}

fn efficiency(fold: &FoldResult, methods: &[MethodRow]) -> Vec<Efficiency> {
    fold.rows
        .iter()
        .zip(methods)
        .map(|(run, m)| Efficiency {
            name: m.name.clone(),
            params: m.params,
            gmacs: m.gmacs,
            ms_per_frame: m.ms_per_frame,
            frames_per_s: if m.ms_per_frame > 0.0 { 1e3 / m.ms_per_frame } else { f64::INFINITY },
            peak_rss_mib: run.peak_rss_mib,
        })
        .collect()
}

fn pictures(ctx: &Context<'_>, fold: &FoldResult) -> Result<Vec<PlotInfo>> {
    let out = &ctx.options.out;
    let mut infos = Vec::new();
    let scene_of_curves = fold.rows.first().and_then(|r| r.frames.first()).map(|f| f.0);
    let series = |value: fn(&FrameMetrics) -> f64| -> Vec<Series> {
        fold.rows
            .iter()
            .map(|r| Series {
                name: r.row.name.clone(),
                points: r.frames.iter().filter(|f| Some(f.0) == scene_of_curves).map(|f| (f.1, value(&f.2))).collect(),
            })
            .collect()
    };
    if fold.rows.is_empty() {
        return Ok(infos);
    }
    let scene_label = scene_of_curves.map_or(String::new(), |s| format!(", scene_{s}"));
    infos.push(plot::curves(
        &out.join("miou_per_frame.png"),
        &format!("mIoU per frame{scene_label} (thin) and {CURVE_WINDOW}-frame moving average (thick)"),
        "mIoU",
        &series(|m| m.miou),
        CURVE_WINDOW,
    )?);
    infos.push(plot::curves(
        &out.join("mae_per_frame.png"),
        &format!("first-return MAE per frame{scene_label} (thin) and {CURVE_WINDOW}-frame moving average (thick)"),
        "MAE (m)",
        &series(|m| m.mae_m),
        CURVE_WINDOW,
    )?);
    for (&(scene, index), target) in &fold.targets {
        let reader = crate::scene::open(ctx.dataset.scene(scene)?)?;
        let cube = reader.cube(index)?;
        let radar_db = plot::doppler_max_db(&cube);
        let methods: Vec<Frontier> = fold
            .rows
            .iter()
            .filter_map(|r| {
                r.chosen.get(&(scene, index)).map(|fr| Frontier { name: r.row.name.clone(), first_return: fr.clone() })
            })
            .collect();
        let panels = plot::FramePanels {
            geometry: &ctx.geometry,
            title: format!("scene_{scene} frame {index}"),
            radar_db: &radar_db,
            target,
            methods: &methods,
        };
        infos.push(plot::frame_panels(&out.join(format!("frame_scene{scene}_{index:04}.png")), &panels)?);
    }
    Ok(infos)
}

fn report_md(
    options: &CompareOptions,
    report: &Report,
    tables: &str,
    pictures: &[PlotInfo],
    donor_note: &str,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# radar-ogm comparison\n");
    let data = options
        .data
        .as_ref()
        .map_or(format!("{MAIN_JOB_DATA} (generated by the main job)"), |d| d.display().to_string());
    let _ = writeln!(
        s,
        "Geometry `{}`, data `{}`, split {:?}: train {:?}, validation {:?}, test {:?}. Metrics on the valid mask \
         only (thesis §3.2.4; an empty union counts as IoU 1); ms / frame is `estimate_into` alone.\n",
        report.geometry, data, options.split, report.split.train, report.split.validation, report.split.test
    );
    let _ = writeln!(s, "{donor_note}\n");
    s.push_str(tables);
    if !pictures.is_empty() {
        let _ = writeln!(s, "\n## Pictures\n");
        for p in pictures {
            let name = p.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            let _ = writeln!(s, "![{name}]({name})\n");
        }
    }
    s
}

/// Run the comparison (module docs); writes `OUT/report.json`, `OUT/report.md`, the pictures
/// and (when refitted) `OUT/column_prior.json`, and prints the tables when `options.print`.
pub fn run(options: &CompareOptions, registry: &EstimatorRegistry) -> Result<Outcome> {
    std::fs::create_dir_all(&options.out).map_err(io_err(&options.out))?;
    let (dataset, main_job) = match &options.data {
        Some(d) => (Dataset::open(d)?, false),
        None => {
            let dir = PathBuf::from(MAIN_JOB_DATA);
            ensure_main_job_data(&dir, options.frames.unwrap_or(MAIN_JOB_FRAMES))?;
            (Dataset::open(&dir)?, true)
        }
    };
    let config = match &options.config {
        Some(p) => load_config(p)?,
        None => RowConfig::default(),
    };
    let rows = select_rows(builtin_rows(&options.models), &config, options.estimators.as_deref())?;
    let first = *dataset
        .scenes
        .keys()
        .next()
        .ok_or_else(|| CompareError::Data { dir: dataset.dir.clone(), reason: "no scene".into() })?;
    let geometry = crate::scene::open(dataset.scene(first)?)?.meta().geometry.clone();
    let ctx = Context { dataset: &dataset, registry, options, geometry: geometry.clone() };

    let labelled = dataset.labelled();
    let (plans, split): (Vec<FoldPlan>, SplitSpec) = match options.split {
        SplitKind::Thesis => {
            let test: Vec<usize> = if main_job { vec![THESIS_TEST] } else { options.test_scenes.clone() };
            if test.is_empty() {
                return Err(CompareError::Data { dir: dataset.dir.clone(), reason: "no test scene given".into() });
            }
            for t in &test {
                if !labelled.contains(t) {
                    return Err(CompareError::Data {
                        dir: dataset.dir.clone(),
                        reason: format!("test scene {t} has no labels (first_return.npy); labelled: {labelled:?}"),
                    });
                }
            }
            let (train, validation, prior) = if main_job {
                (THESIS_TRAIN.to_vec(), vec![THESIS_VALIDATION], PriorSource::Row)
            } else {
                let validation: Vec<usize> = [THESIS_VALIDATION]
                    .into_iter()
                    .filter(|v| dataset.scenes.contains_key(v) && !test.contains(v))
                    .collect();
                let train: Vec<usize> =
                    labelled.iter().copied().filter(|n| !test.contains(n) && !validation.contains(n)).collect();
                (train.clone(), validation, PriorSource::Fit(train))
            };
            (vec![FoldPlan { test: test.clone(), prior }], SplitSpec { train, validation, test })
        }
        SplitKind::Loso => {
            if labelled.len() < 2 {
                return Err(CompareError::Data {
                    dir: dataset.dir.clone(),
                    reason: format!("--split loso needs at least two labelled scenes, found {labelled:?}"),
                });
            }
            let plans = labelled
                .iter()
                .map(|&s| FoldPlan {
                    test: vec![s],
                    prior: PriorSource::Fit(labelled.iter().copied().filter(|&n| n != s).collect()),
                })
                .collect();
            (plans, SplitSpec { train: vec![], validation: vec![], test: labelled.clone() })
        }
    };

    let mut folds = Vec::new();
    let mut skipped: Vec<SkippedRow> = Vec::new();
    let mut skipped_frames: Vec<SkippedFrame> = Vec::new();
    let mut first_fold: Option<(FoldResult, Vec<MethodRow>)> = None;
    for (i, plan) in plans.iter().enumerate() {
        let fold = run_fold(&ctx, plan, &rows, i == 0)?;
        let methods: Vec<MethodRow> = fold.rows.iter().map(summary).collect::<Result<_>>()?;
        skipped_frames.extend(fold.rows.iter().flat_map(|r| r.skipped_frames.iter().cloned()));
        for k in &fold.skipped {
            if !skipped.iter().any(|s| s.name == k.name) {
                skipped.push(k.clone());
            }
        }
        // Every plan has ≥ 1 test scene (thesis: checked above; LOSO: one per labelled scene).
        folds.push(Fold { test_scene: plan.test.first().copied().unwrap_or_default(), methods: methods.clone() });
        if i == 0 {
            first_fold = Some((fold, methods));
        }
    }
    let Some((fold0, methods0)) = first_fold else {
        return Err(CompareError::Data { dir: dataset.dir.clone(), reason: "no fold to run".into() });
    };
    let efficiency = efficiency(&fold0, &methods0);
    let donor_note = match options.split {
        SplitKind::Thesis => split
            .test
            .iter()
            .map(|&t| match dataset.donor(t) {
                Some(d) => {
                    format!("The shuffled-radar row of scene {t} is fed the cubes of scene {d}, frame for frame.")
                }
                None => format!("Scene {t} has no donor scene for the shuffled-radar row."),
            })
            .collect::<Vec<_>>()
            .join(" "),
        SplitKind::Loso => {
            "Each fold's shuffled-radar row is fed the cubes of the validation scene 2 (scene 3 for the fold \
                            of scene 2). The learned rows use the shipped models in every fold; they were trained on \
                            the thesis split, so only their scene-6 fold is truly held out. The column prior is \
                            refitted per fold."
                .into()
        }
    };
    let (report, tables) = match options.split {
        SplitKind::Thesis => {
            let per_frame: Vec<(String, Vec<FrameScore>)> =
                fold0.rows.iter().map(|r| (r.row.name.clone(), r.frames.clone())).collect();
            let margins = match &options.bootstrap {
                Some(b) => Some(margins(&per_frame, &options.margin_references, b)?),
                None => None,
            };
            let margin_section = margins
                .as_ref()
                .map_or(String::new(), |m| format!("\n## Margins\n\n{}\n{}", margins_note(m), margins_table(m)));
            let tables = format!(
                "## Accuracy\n\n{}{}\n## Efficiency\n\n{}",
                accuracy_table(&methods0, &skipped),
                margin_section,
                efficiency_table(&efficiency, &skipped)
            );
            let report = Report {
                geometry: geometry.name().into(),
                split,
                methods: Some(methods0.clone()),
                folds: None,
                macro_: None,
                skipped: skipped.clone(),
                skipped_frames: skipped_frames.clone(),
                margins,
            };
            (report, tables)
        }
        SplitKind::Loso => {
            let macro_rows = macro_rows(&folds);
            let mut tables =
                format!("## Macro mean ± std over {} folds\n\n{}\n", folds.len(), macro_table(&macro_rows));
            for f in &folds {
                let _ = write!(tables, "## Fold: test scene {}\n\n{}\n", f.test_scene, accuracy_table(&f.methods, &[]));
            }
            if !skipped.is_empty() {
                let _ = write!(tables, "## Skipped rows\n\n{}\n", accuracy_table(&[], &skipped));
            }
            let _ = write!(
                tables,
                "## Efficiency (fold of scene {})\n\n{}",
                folds.first().map_or(0, |f| f.test_scene),
                efficiency_table(&efficiency, &skipped)
            );
            let report = Report {
                geometry: geometry.name().into(),
                split,
                methods: None,
                folds: Some(folds),
                macro_: Some(Macro { methods: macro_rows }),
                skipped: skipped.clone(),
                skipped_frames: skipped_frames.clone(),
                margins: None,
            };
            (report, tables)
        }
    };
    let (report, tables) = if skipped_frames.is_empty() {
        (report, tables)
    } else {
        let t = format!("{tables}\n## Skipped frames\n\n{}", skipped_frames_table(&skipped_frames));
        (report, t)
    };
    let pics = if options.pictures { pictures(&ctx, &fold0)? } else { vec![] };
    if options.print {
        println!("{tables}");
    }
    let json_path = options.out.join("report.json");
    let json = serde_json::to_string_pretty(&report)
        .map_err(|source| CompareError::Json { what: "report.json".into(), source })?;
    std::fs::write(&json_path, json + "\n").map_err(io_err(&json_path))?;
    let md_path = options.out.join("report.md");
    std::fs::write(&md_path, report_md(options, &report, &tables, &pics, &donor_note)).map_err(io_err(&md_path))?;
    if options.print {
        println!("report: {} and {}", json_path.display(), md_path.display());
    }
    let per_frame = fold0.rows.iter().map(|r| (r.row.name.clone(), r.frames.clone())).collect();
    Ok(Outcome { report, efficiency, tables, pictures: pics, per_frame })
}

/// Replays first returns predicted by an outside tool, one row per frame in order: the n-th
/// frame of a run gets row n (`radar-ogm evaluate --pred`). Scored through the same
/// [`Pipeline`] and metrics as every estimator.
pub struct Replay {
    name: String,
    geometry: PolarGeometry,
    rows: Vec<FirstReturn>,
    seen: usize,
}

impl Replay {
    /// From per-frame first returns on `geometry` (each checked for (R, A)).
    pub fn new(name: impl Into<String>, geometry: &PolarGeometry, rows: Vec<FirstReturn>) -> Result<Self> {
        let (r, a) = geometry.grid_shape();
        if let Some((k, bad)) = rows.iter().enumerate().find(|(_, f)| (f.range_bins(), f.azimuth_bins()) != (r, a)) {
            return Err(radar_ogm::Error::shape(
                format!("prediction row {k}"),
                format!("A = {a} columns over R = {r}"),
                format!("A = {} over R = {}", bad.azimuth_bins(), bad.range_bins()),
            )
            .into());
        }
        Ok(Replay { name: name.into(), geometry: geometry.clone(), rows, seen: 0 })
    }

    /// Read a (T, A) integer `.npy` of range bins (R = no-hit; int16, int32 or int64; a negative
    /// value is an error naming the frame and column).
    pub fn read_npy(path: &Path, geometry: &PolarGeometry) -> Result<Vec<FirstReturn>> {
        use ndarray::Ix2;
        let values: ndarray::Array2<i64> = match radar_ogm::npy::read::<i16, Ix2>(path) {
            Ok(a) => a.mapv(i64::from),
            Err(_) => match radar_ogm::npy::read::<i32, Ix2>(path) {
                Ok(a) => a.mapv(i64::from),
                Err(_) => radar_ogm::npy::read::<i64, Ix2>(path)?,
            },
        };
        let (r, a) = geometry.grid_shape();
        if values.ncols() != a {
            return Err(radar_ogm::Error::shape(
                format!("{}", path.display()),
                format!("(T, {a})"),
                format!("{:?}", values.dim()),
            )
            .into());
        }
        let mut out = Vec::with_capacity(values.nrows());
        for (t, row) in values.outer_iter().enumerate() {
            let mut bins = Vec::with_capacity(a);
            for (col, &v) in row.iter().enumerate() {
                if v < 0 || v as u64 > r as u64 {
                    return Err(radar_ogm::Error::Format {
                        path: path.to_path_buf(),
                        reason: format!("frame {t}, column {col}: range bin {v} outside 0..={r} (R = no-hit)"),
                    }
                    .into());
                }
                bins.push(v as usize);
            }
            out.push(FirstReturn::new(bins, r)?);
        }
        Ok(out)
    }
}

impl OccupancyEstimator for Replay {
    fn name(&self) -> &str {
        &self.name
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn estimate_into(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> radar_ogm::Result<()> {
        input.cube.check_geometry(&self.geometry)?;
        let k = self.seen;
        self.seen += 1;
        let Some(row) = self.rows.get(k) else {
            return Err(radar_ogm::Error::params(
                format!("prediction `{}`", self.name),
                format!("has {} rows, frame {k} asked for", self.rows.len()),
            ));
        };
        out.prepare(&self.geometry);
        out.first_return.clone_from(row);
        radar_ogm::render::polar::render_hard_into(&out.first_return, &mut out.grid)?;
        out.distribution = None;
        out.log_odds = None;
        Ok(())
    }
    fn reset(&mut self) {
        self.seen = 0;
    }
}

/// Score an outside prediction (`PRED.npy`, (T, A)) on a scene folder with the comparison's
/// protocol; the result has `report.json`'s format (one row named after the file).
pub fn score_prediction(scene: &Path, prediction: &Path, frames: Option<usize>) -> Result<Report> {
    let mut reader = crate::scene::open(scene)?;
    let geometry = reader.meta().geometry.clone();
    let rows = Replay::read_npy(prediction, &geometry)?;
    if rows.len() < reader.len().min(frames.unwrap_or(usize::MAX)) {
        return Err(radar_ogm::Error::Format {
            path: prediction.to_path_buf(),
            reason: format!("{} rows for {} frames of `{}`", rows.len(), reader.len(), scene.display()),
        }
        .into());
    }
    let name = prediction.file_stem().map_or("prediction".into(), |s| s.to_string_lossy().into_owned());
    let mut replay = Replay::new(name.clone(), &geometry, rows)?;
    let mut labels = SceneLabels::from_scene(&reader)?;
    let options = PipelineOptions { max_frames: frames, ..PipelineOptions::default() };
    let report = Pipeline::new(&mut replay, &mut labels).options(options).run(&mut reader)?;
    let run = RowRun {
        row: RowSpec::new(&name, &name, "replay", serde_json::Value::Null, vec![]),
        frames: report.frames.iter().map(|f| (0, f.index, f.metrics)).collect(),
        estimate_ms: report.frames.iter().map(|f| f.times.estimate_ms).collect(),
        chosen: BTreeMap::new(),
        peak_rss_mib: None,
        skipped_frames: Vec::new(),
    };
    let test: Vec<usize> = scene
        .file_name()
        .and_then(|n| n.to_str())
        .and_then(|n| n.strip_prefix("scene_"))
        .and_then(|n| n.parse().ok())
        .map_or(vec![], |n| vec![n]);
    let (methods, skipped) = if run.frames.is_empty() {
        (
            vec![],
            vec![SkippedRow {
                name: name.clone(),
                reason: format!("no frame reached the metrics: {}", report.skip_summary()),
            }],
        )
    } else {
        (vec![summary(&run)?], vec![])
    };
    Ok(Report {
        geometry: geometry.name().into(),
        split: SplitSpec { train: vec![], validation: vec![], test: test.clone() },
        methods: Some(methods),
        folds: None,
        macro_: None,
        skipped_frames: report
            .skipped
            .iter()
            .map(|k| SkippedFrame {
                name: name.clone(),
                scene: test.first().copied().unwrap_or_default(),
                frame: k.index,
                reason: k.reason.to_string(),
            })
            .collect(),
        skipped,
        margins: None,
    })
}
