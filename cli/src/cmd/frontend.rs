//! `radar-ogm frontend`: Run the radar frontend: ADC frame(s) → range–Doppler–azimuth cube(s).

/// Run the radar frontend: ADC frame(s) → range–Doppler–azimuth cube(s).
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Run the command.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`radar-ogm frontend` is not implemented yet")
}
