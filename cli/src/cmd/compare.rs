//! `radar-ogm compare`: the main job — every estimator side by side on the test scenes
//! (driver: [`crate::compare`]).

use std::path::PathBuf;

use radar_ogm::bootstrap::BlockBootstrap;

use crate::compare::{self, CompareOptions, SplitKind};

/// Every estimator over the test scenes: tables, `OUT/report.md`, `OUT/report.json`, pictures.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Folder of scene folders (`scene_N`, DESIGN.md §4). Without it, the main job generates
    /// (once, cached under `data/main-job/`) the compact test scene 6 and uses `models/`.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "out/compare")]
    pub out: PathBuf,
    /// `thesis` (train 1,3,4,5,7 / val 2 / test --test-scenes) or `loso` (one fold per scene).
    #[arg(long, value_enum, default_value_t = SplitKind::Thesis)]
    pub split: SplitKind,
    /// Test scenes of the thesis split.
    #[arg(long, value_delimiter = ',', default_value = "6")]
    pub test_scenes: Vec<usize>,
    /// Rows to run, by key (default all built-in rows; `oracle` only when named here).
    #[arg(long, value_delimiter = ',')]
    pub estimators: Option<Vec<String>>,
    /// Extra or replacing rows: `{"rows": [{"name", "kind", "params", …}]}`.
    #[arg(long, value_name = "estimators.json")]
    pub config: Option<PathBuf>,
    /// Folder of the shipped models (ONNX files with their cards, `column_prior.json`).
    #[arg(long, default_value = "models")]
    pub models: PathBuf,
    /// At most this many frames per test scene (main job: also the generated length, default
    /// 200).
    #[arg(long)]
    pub frames: Option<usize>,
    /// No pictures.
    #[arg(long)]
    pub no_pictures: bool,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
    /// Frames per block of the bootstrap behind the Margins table (2 s at 10 Hz by default).
    #[arg(long, default_value_t = BlockBootstrap::default().block)]
    pub bootstrap_block: usize,
    /// Resamples of that bootstrap; 0 leaves the Margins table (and `margins` in report.json) out.
    #[arg(long, default_value_t = BlockBootstrap::default().resamples)]
    pub bootstrap_resamples: usize,
    /// Rows the Margins table compares every row with (ratio of MAEs, difference of mIoUs).
    #[arg(long, value_delimiter = ',', default_values_t = compare::default_margin_references())]
    pub margin_against: Vec<String>,
}

impl Args {
    /// The driver's options.
    pub fn options(&self) -> CompareOptions {
        CompareOptions {
            data: self.data.clone(),
            out: self.out.clone(),
            split: self.split,
            test_scenes: self.test_scenes.clone(),
            estimators: self.estimators.clone(),
            config: self.config.clone(),
            models: self.models.clone(),
            frames: self.frames,
            progress: !self.quiet,
            pictures: !self.no_pictures,
            print: true,
            bootstrap: (self.bootstrap_resamples > 0).then(|| BlockBootstrap {
                block: self.bootstrap_block,
                resamples: self.bootstrap_resamples,
                ..BlockBootstrap::default()
            }),
            margin_references: self.margin_against.clone(),
        }
    }
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    compare::run(&args.options(), &compare::default_registry())?;
    Ok(())
}
