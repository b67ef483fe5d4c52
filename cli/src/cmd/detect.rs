//! `radar-ogm detect`: two-stage OS-CFAR detection on a cube, or the 2-D stage on a power map.
//!
//! * `--cube CUBE.npy`: an (R, D, A) f32 linear-magnitude cube → the two-stage detector → the
//!   (range, Doppler, azimuth) bin triples of every detection, int32 (N, 3).
//! * `--power-map MAP.npy`: an (R, A) f32 power map → the 2-D stage alone → a bool (R, A) mask.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use ndarray::{Array2, Array3};
use radar_ogm::npy::{read as read_npy, write as write_npy};
use radar_ogm_cfar::{DopplerIntegration, EdgeMode, OsCfar1dParams, OsCfar2d, OsCfar2dParams, TwoStageDetector};

/// Edge handling of a detector window.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Edge {
    /// Mirror including the edge sample (MATLAB/NumPy 'symmetric').
    Symmetric,
    /// Wrap around (periodic axis).
    Circular,
}

impl From<Edge> for EdgeMode {
    fn from(e: Edge) -> Self {
        match e {
            Edge::Symmetric => EdgeMode::Symmetric,
            Edge::Circular => EdgeMode::Circular,
        }
    }
}

/// Doppler integration of the cube into the 2-D stage's power map.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Integration {
    /// Σ_d |X|² (Doppler-summed power).
    PowerSum,
    /// (Σ_d |X|)² (the RaDelft devkit's map).
    SquaredMagnitudeSum,
}

/// Two-stage OS-CFAR detection on a cube, or the 2-D stage on a power map.
#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["cube", "power_map"])))]
pub struct Args {
    /// (R, D, A) f32 linear-magnitude cube (.npy); writes int32 (N, 3) (range, Doppler, azimuth) bins.
    #[arg(long, value_name = "CUBE.npy")]
    pub cube: Option<PathBuf>,
    /// (R, A) f32 power map (.npy); runs the 2-D stage alone and writes a bool (R, A) mask.
    #[arg(long, value_name = "MAP.npy")]
    pub power_map: Option<PathBuf>,
    /// Output .npy.
    #[arg(long, value_name = "DET.npy")]
    pub out: PathBuf,
    /// 2-D stage: training cells on each side along range.
    #[arg(long, default_value_t = 10)]
    pub train_range: usize,
    /// 2-D stage: training cells on each side along azimuth.
    #[arg(long, default_value_t = 10)]
    pub train_azimuth: usize,
    /// 2-D stage: guard cells on each side along range.
    #[arg(long, default_value_t = 0)]
    pub guard_range: usize,
    /// 2-D stage: guard cells on each side along azimuth.
    #[arg(long, default_value_t = 0)]
    pub guard_azimuth: usize,
    /// 2-D stage: rank k (1-based) of the order statistic among the training cells.
    #[arg(long, default_value_t = 300)]
    pub rank: usize,
    /// 2-D stage: false-alarm probability (exponential noise) that sets the threshold factor.
    #[arg(long, default_value_t = 1e-2)]
    pub pfa: f64,
    /// 2-D stage: edge handling.
    #[arg(long, value_enum, default_value_t = Edge::Symmetric)]
    pub edge: Edge,
    /// Doppler stage: training cells on each side.
    #[arg(long, default_value_t = 8)]
    pub doppler_train: usize,
    /// Doppler stage: guard cells on each side.
    #[arg(long, default_value_t = 0)]
    pub doppler_guard: usize,
    /// Doppler stage: rank k among the 2·train training cells.
    #[arg(long, default_value_t = 12)]
    pub doppler_rank: usize,
    /// Doppler stage: false-alarm probability.
    #[arg(long, default_value_t = 1e-2)]
    pub doppler_pfa: f64,
    /// Doppler stage: edge handling (the spectrum is periodic).
    #[arg(long, value_enum, default_value_t = Edge::Circular)]
    pub doppler_edge: Edge,
    /// Doppler integration feeding the 2-D stage (cube input only).
    #[arg(long, value_enum, default_value_t = Integration::PowerSum)]
    pub integration: Integration,
    /// Run the detection this many times and print the median time of one run (file I/O
    /// excluded) — used by scripts/cfar_numpy_bench.py.
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
}

impl Args {
    fn cfar2d(&self) -> OsCfar2dParams {
        OsCfar2dParams {
            train_range: self.train_range,
            train_azimuth: self.train_azimuth,
            guard_range: self.guard_range,
            guard_azimuth: self.guard_azimuth,
            rank: self.rank,
            pfa: self.pfa,
            edge: self.edge.into(),
        }
    }
    fn doppler(&self) -> OsCfar1dParams {
        OsCfar1dParams {
            train_each_side: self.doppler_train,
            guard_each_side: self.doppler_guard,
            rank: self.doppler_rank,
            pfa: self.doppler_pfa,
            edge: self.doppler_edge.into(),
        }
    }
}

fn median_ms(mut times: Vec<f64>) -> f64 {
    times.sort_by(f64::total_cmp);
    times.get(times.len() / 2).map_or(f64::NAN, |t| t * 1e3)
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let repeat = args.repeat.max(1);
    if let Some(path) = &args.power_map {
        let map: Array2<f32> = read_npy(path).context("reading the (R, A) f32 power map")?;
        let mut det = OsCfar2d::new(args.cfar2d()).context("2-D OS-CFAR parameters")?;
        let mut mask = Array2::from_elem(map.dim(), false);
        let mut times = Vec::with_capacity(repeat);
        let mut count = 0;
        for _ in 0..repeat {
            let start = Instant::now();
            count = det
                .detect_into(map.view(), mask.view_mut())
                .with_context(|| format!("detecting on {}", path.display()))?;
            times.push(start.elapsed().as_secs_f64());
        }
        write_npy(&args.out, &mask).with_context(|| format!("writing {}", args.out.display()))?;
        println!(
            "2-D OS-CFAR on {:?}: {count} detections (α = {:.4}), median {:.3} ms over {repeat} run(s) → {}",
            map.dim(),
            det.alpha(),
            median_ms(times),
            args.out.display()
        );
    } else if let Some(path) = &args.cube {
        let cube: Array3<f32> = read_npy(path).context("reading the (R, D, A) f32 cube")?;
        let integration = match args.integration {
            Integration::PowerSum => DopplerIntegration::PowerSum,
            Integration::SquaredMagnitudeSum => DopplerIntegration::SquaredMagnitudeSum,
        };
        let cube = cube.as_standard_layout().to_owned();
        let mut det =
            TwoStageDetector::new(args.cfar2d(), args.doppler(), integration).context("OS-CFAR parameters")?;
        let mut times = Vec::with_capacity(repeat);
        let mut found = Vec::new();
        for _ in 0..repeat {
            let start = Instant::now();
            found = det.detections(cube.view()).with_context(|| format!("detecting on {}", path.display()))?;
            times.push(start.elapsed().as_secs_f64());
        }
        let mut out = Array2::<i32>::zeros((found.len(), 3));
        for (row, t) in out.outer_iter_mut().zip(&found) {
            let mut row = row;
            for (o, &v) in row.iter_mut().zip(t) {
                *o = i32::try_from(v).context("bin index exceeds int32")?;
            }
        }
        write_npy(&args.out, &out).with_context(|| format!("writing {}", args.out.display()))?;
        let candidates = det.candidates().iter().filter(|&&c| c).count();
        println!(
            "two-stage OS-CFAR on {:?}: {candidates} range–azimuth candidates, {} (range, Doppler, azimuth) \
             detections, median {:.3} ms over {repeat} run(s) → {}",
            cube.dim(),
            found.len(),
            median_ms(times),
            args.out.display()
        );
    }
    Ok(())
}
