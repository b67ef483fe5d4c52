//! `radar-ogm simulate`: Write a synthetic dataset (DESIGN.md §4) of N scenes × M frames.

/// Write a synthetic dataset (DESIGN.md §4) of N scenes × M frames.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Run the command.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`radar-ogm simulate` is not implemented yet")
}
