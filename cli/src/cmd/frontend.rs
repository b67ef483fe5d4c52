//! `radar-ogm frontend`: Run the radar frontend: ADC frame(s) → range–Doppler–azimuth cube(s).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use ndarray::Array2;

use radar_ogm::{RadarFrontend, RdaCube, SensorConfig};
use radar_ogm_frontend::{io, CascadeFrontend, FrontendParams};

/// Run the radar frontend: ADC frame(s) → range–Doppler–azimuth cube(s).
///
/// Input frames are complex64 `.npy` (samples, loops, channels), channel = rx_count·tx_slot + rx,
/// or raw headerless little-endian f32 I/Q in the same order (any other extension). Outputs
/// are `.npy` f32 (R, D, A) linear-magnitude cubes and, with `--doppler-fold`, `.npy` int16
/// (R, D) unfolded Doppler indices (the devkit's 1-based `dopplerFold`).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Sensor: `radelft`, `compact`, or a path to a JSON `SensorConfig`.
    #[arg(long, default_value = "radelft")]
    pub sensor: String,
    /// ADC frame file, or a directory: every `.npy` in it is processed (sorted by name).
    #[arg(long)]
    pub adc: PathBuf,
    /// Output cube `.npy`; a directory (created) when `--adc` is a directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the unfolded Doppler index (int16 (R, D)); a directory in directory mode.
    #[arg(long)]
    pub doppler_fold: Option<PathBuf>,
    /// Disable the TDMA motion-induced phase correction.
    #[arg(long)]
    pub no_tdma: bool,
    /// Frontend parameters as JSON (`FrontendParams`); `--no-tdma` overrides its TDMA switch.
    #[arg(long)]
    pub params: Option<PathBuf>,
}

fn load_sensor(spec: &str) -> anyhow::Result<SensorConfig> {
    match spec {
        "radelft" | "compact" => Ok(SensorConfig::by_name(spec)?),
        path => {
            let text = std::fs::read_to_string(path).with_context(|| {
                format!("--sensor `{path}` is neither `radelft`, `compact` nor a readable JSON file")
            })?;
            let cfg: SensorConfig =
                serde_json::from_str(&text).with_context(|| format!("{path}: not a JSON SensorConfig"))?;
            cfg.validate().with_context(|| format!("{path}: invalid sensor config"))?;
            Ok(cfg)
        }
    }
}

fn process_one(
    fe: &mut CascadeFrontend,
    cube: &mut RdaCube,
    fold: &mut Array2<i16>,
    adc_path: &Path,
    out: &Path,
    fold_out: Option<&Path>,
) -> anyhow::Result<()> {
    let adc = io::read_adc(adc_path, fe.sensor())?;
    fe.process_with_fold(&adc, cube, fold).with_context(|| format!("processing {}", adc_path.display()))?;
    io::write_cube_npy(out, cube)?;
    if let Some(p) = fold_out {
        io::write_fold_npy(p, fold)?;
    }
    Ok(())
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let sensor = load_sensor(&args.sensor)?;
    let mut params = match &args.params {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            serde_json::from_str(&text).with_context(|| format!("{}: not a JSON FrontendParams", p.display()))?
        }
        None => FrontendParams::default(),
    };
    if args.no_tdma {
        params.tdma_correction = false;
    }
    let mut fe = CascadeFrontend::new(sensor, params)?;
    let mut cube = RdaCube::zeros(fe.geometry());
    let (r, d, _) = fe.geometry().cube_shape();
    let mut fold = Array2::<i16>::zeros((r, d));

    if !args.adc.is_dir() {
        process_one(&mut fe, &mut cube, &mut fold, &args.adc, &args.out, args.doppler_fold.as_deref())?;
        eprintln!("wrote {} ({r}×{d}×{})", args.out.display(), cube.dim().2);
        return Ok(());
    }
    let mut frames: Vec<PathBuf> = std::fs::read_dir(&args.adc)
        .with_context(|| format!("listing {}", args.adc.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy")))
        .collect();
    frames.sort();
    if frames.is_empty() {
        bail!("{}: no .npy frames in the directory", args.adc.display());
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    if let Some(p) = &args.doppler_fold {
        std::fs::create_dir_all(p).with_context(|| format!("creating {}", p.display()))?;
    }
    let bar = ProgressBar::new(frames.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames [{elapsed_precise} < {eta_precise}] {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    for frame in &frames {
        let name = frame.file_name().map(PathBuf::from).unwrap_or_default();
        bar.set_message(name.display().to_string());
        let fold_out = args.doppler_fold.as_ref().map(|d| d.join(&name));
        process_one(&mut fe, &mut cube, &mut fold, frame, &args.out.join(&name), fold_out.as_deref())?;
        bar.inc(1);
    }
    bar.finish_with_message("done");
    eprintln!("wrote {} cubes to {}", frames.len(), args.out.display());
    Ok(())
}
