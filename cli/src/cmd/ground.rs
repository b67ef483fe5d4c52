//! `radar-ogm ground`: Patchwork++ ground segmentation of LiDAR scans → per-point ground masks.

/// Patchwork++ ground segmentation of LiDAR scans → per-point ground masks.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Run the command.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`radar-ogm ground` is not implemented yet")
}
