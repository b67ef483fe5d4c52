//! `radar-ogm detect`: Two-stage OS-CFAR detection on a cube, or the 2-D stage on a power map.

/// Two-stage OS-CFAR detection on a cube, or the 2-D stage on a power map.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Run the command.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`radar-ogm detect` is not implemented yet")
}
