//! The main job as an example: every estimator side by side (the library code of
//! `radar-ogm compare`, `radar_ogm_cli::compare`), with the same flags.
//!
//! `cargo run --release --example compare -- --out out/compare` (no `--data`: generates the
//! compact test scene 6 once under `data/main-job/` and uses `models/`), or
//! `… -- --data data/sim --out out/compare --split loso`.

use clap::Parser;
use radar_ogm_cli::compare;

/// Every estimator over the test scenes: tables, report and pictures.
#[derive(Parser, Debug)]
#[command(name = "compare")]
struct Cli {
    #[command(flatten)]
    args: radar_ogm_cli::cmd::compare::Args,
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    let outcome = compare::run(&cli.args.options(), &compare::default_registry())?;
    eprintln!("{} rows scored, {} skipped", outcome.efficiency.len(), outcome.report.skipped.len());
    Ok(())
}
