//! `radar-ogm realism`: Print the simulator's realism report per preset.

/// Print the simulator's realism report per preset.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Run the command.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`radar-ogm realism` is not implemented yet")
}
