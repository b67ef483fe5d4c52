//! `radar-ogm label`: Label a sequence: LiDAR → first-return target and validity mask.

/// Label a sequence: LiDAR → first-return target and validity mask.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Run the command.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`radar-ogm label` is not implemented yet")
}
