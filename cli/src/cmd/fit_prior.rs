//! `radar-ogm fit-prior`: fit the `column-prior` baseline (per-column median label first
//! return, no-hit = R) on a dataset's training scenes and write its model file
//! (`radar_ogm_baselines::ColumnPrior`, default `models/column_prior.json`).

use std::path::PathBuf;

use anyhow::{bail, Context};
use radar_ogm::FirstReturn;
use radar_ogm_baselines::ColumnPrior;

/// Fit the column prior on the train scenes' labels.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Dataset folder with `scene_N` folders carrying `first_return.npy`.
    #[arg(long)]
    pub data: PathBuf,
    /// Training scenes.
    #[arg(long, value_delimiter = ',', default_value = "1,3,4,5,7")]
    pub train: Vec<usize>,
    /// The model file to write.
    #[arg(long, default_value = "models/column_prior.json")]
    pub out: PathBuf,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut labels: Vec<FirstReturn> = Vec::new();
    let mut geometry = None;
    for &n in &args.train {
        let dir = args.data.join(format!("scene_{n}"));
        let reader = crate::scene::open(&dir).with_context(|| format!("opening {}", dir.display()))?;
        let g = reader.meta().geometry.clone();
        if let Some(first) = &geometry {
            radar_ogm::PolarGeometry::check_same(first, &format!("scene {}", dir.display()), &g)?;
        }
        geometry.get_or_insert(g);
        labels.extend(reader.first_returns().with_context(|| format!("labels of {}", dir.display()))?);
    }
    let Some(geometry) = geometry else { bail!("--train names no scene") };
    let refs: Vec<&FirstReturn> = labels.iter().collect();
    let training = serde_json::json!({
        "data": args.data.display().to_string(),
        "train_scenes": args.train,
        "frames": labels.len(),
        "command": std::env::args().collect::<Vec<_>>().join(" "),
    });
    let prior = ColumnPrior::fit(&refs, &geometry, training)?;
    prior.save(&args.out)?;
    let r = geometry.range_bins();
    let no_hit = prior.first_return.iter().filter(|&&b| b >= r).count();
    println!(
        "column prior on {} frames of scenes {:?} ({} geometry): {} of {} columns no-hit; written to {}",
        labels.len(),
        args.train,
        geometry.name(),
        no_hit,
        prior.first_return.len(),
        args.out.display()
    );
    Ok(())
}
