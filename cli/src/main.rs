//! The `radar-ogm` command-line tool.

use radar_ogm_cli::cmd;

use clap::{Parser, Subcommand};

/// radar-ogm: radar-only first-return occupancy grid mapping.
#[derive(Parser, Debug)]
#[command(name = "radar-ogm", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run the radar frontend: ADC frame(s) → range–Doppler–azimuth cube(s).
    Frontend(cmd::frontend::Args),
    /// Write a synthetic dataset (DESIGN.md §4) of N scenes × M frames.
    Simulate(cmd::simulate::Args),
    /// Print the simulator's realism report per preset.
    Realism(cmd::realism::Args),
    /// Reference predictors per scene of a dataset: always no-hit, column prior, 3× median, cfar-ism.
    Baselines(cmd::baselines::Args),
    /// Patchwork++ ground segmentation of LiDAR scans → per-point ground masks.
    Ground(cmd::ground::Args),
    /// Label a sequence: LiDAR → first-return target and validity mask.
    Label(cmd::label::Args),
    /// Two-stage OS-CFAR detection on a cube, or the 2-D stage on a power map.
    Detect(cmd::detect::Args),
    /// Run an estimator over a scene folder (or score a prediction file) and print its metrics.
    Evaluate(cmd::evaluate::Args),
    /// The main job: every estimator side by side on the test scenes, tables, report and pictures.
    Compare(cmd::compare::Args),
    /// Fit the `column-prior` baseline on a dataset's training scenes and write its model file.
    FitPrior(cmd::fit_prior::Args),
    /// Run one estimator over a scene: per-frame first returns (.npy), optional ROS grids and BEV PNGs.
    Estimate(cmd::estimate::Args),
    /// Prepare RaDelft scenes: labels, cube index (cubes stay in their .mat files), poses, scene.json.
    Prepare(cmd::prepare::Args),
}

fn main() {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Frontend(a) => cmd::frontend::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Realism(a) => cmd::realism::run(a),
        Command::Baselines(a) => cmd::baselines::run(a),
        Command::Ground(a) => cmd::ground::run(a),
        Command::Label(a) => cmd::label::run(a),
        Command::Detect(a) => cmd::detect::run(a),
        Command::Evaluate(a) => cmd::evaluate::run(a),
        Command::Compare(a) => cmd::compare::run(a),
        Command::FitPrior(a) => cmd::fit_prior::run(a),
        Command::Estimate(a) => cmd::estimate::run(a),
        Command::Prepare(a) => cmd::prepare::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {}", radar_ogm_cli::output::error_message(&e));
        std::process::exit(1);
    }
}
