//! `radar-ogm frontend`: Run the radar frontend: ADC frame(s) → range–Doppler–azimuth cube(s).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use ndarray::Array2;

use radar_ogm::{AdcFrame, RadarFrontend, RdaCube, SensorConfig};
use radar_ogm_frontend::{io, CascadeFrontend, FrontendParams};
use radar_ogm_radelft::{adc_file, TiCalibration, TiCapture};

use crate::output::Staging;

/// Run the radar frontend: ADC frame(s) → range–Doppler–azimuth cube(s).
///
/// Input frames are complex64 `.npy` (samples, loops, channels), channel = rx_count·tx_slot + rx,
/// or raw headerless little-endian f32 I/Q in the same order (any other extension). Outputs
/// are `.npy` f32 (R, D, A) linear-magnitude cubes and, with `--doppler-fold`, `.npy` int16
/// (R, D) unfolded Doppler indices (the devkit's 1-based `dopplerFold`).
///
/// With `--ti-capture DIR` instead of `--adc`, reads a TI MMWCAS cascade raw capture folder
/// (`master/slave1/slave2/slave3_<idx>_data.bin` + `_idx.bin`, layout in
/// `radar_ogm_radelft::ti`), optionally calibrated with `--calibration CAL.json`, and writes
/// every frame (frame 1 of each capture file skipped, numbered from 0 across files) as
/// `OUT/NNNNNN.npy` (and `DOPPLER_FOLD/NNNNNN.npy`); `--frames A..B` limits it to output
/// frames A (inclusive) to B (exclusive).
#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["adc", "ti_capture"])))]
pub struct Args {
    /// Sensor: `radelft`, `compact`, or a path to a JSON `SensorConfig`.
    #[arg(long, default_value = "radelft")]
    pub sensor: String,
    /// ADC frame file, or a directory: every `.npy` in it is processed (sorted by name).
    #[arg(long)]
    pub adc: Option<PathBuf>,
    /// TI MMWCAS cascade capture folder (four device `*_<idx>_data.bin` + `*_<idx>_idx.bin` per
    /// capture index); every frame is processed into `--out` (a directory) as `NNNNNN.npy`.
    #[arg(long)]
    pub ti_capture: Option<PathBuf>,
    /// TI calibration JSON (`RangeMat`, `PeakValMat`, `Sampling_Rate_sps`, `Slope_MHzperus`,
    /// `TxToEnable`; see `radar_ogm_radelft::ti`): frequency and phase correction.
    #[arg(long, requires = "ti_capture")]
    pub calibration: Option<PathBuf>,
    /// Output frames to process with `--ti-capture`: `A..B` (0-based, B exclusive), `A..` or `..B`.
    #[arg(long, requires = "ti_capture")]
    pub frames: Option<String>,
    /// Output cube `.npy`; a directory (created) when `--adc` is a directory or with `--ti-capture`.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the unfolded Doppler index (int16 (R, D)); a directory in directory mode and
    /// with `--ti-capture`.
    #[arg(long)]
    pub doppler_fold: Option<PathBuf>,
    /// Disable the TDMA motion-induced phase correction.
    #[arg(long)]
    pub no_tdma: bool,
    /// Frontend parameters as JSON (`FrontendParams`); `--no-tdma` overrides its TDMA switch.
    #[arg(long)]
    pub params: Option<PathBuf>,
}

/// `--sensor`: a shipped name (`radelft`, `compact`) or a JSON `SensorConfig` file, validated
/// (also used by `prepare`).
pub(crate) fn load_sensor(spec: &str) -> anyhow::Result<SensorConfig> {
    match spec {
        "radelft" | "compact" => Ok(SensorConfig::by_name(spec)?),
        path => {
            let text = std::fs::read_to_string(path).with_context(|| {
                format!("--sensor `{path}` is neither `radelft`, `compact` nor a readable JSON file")
            })?;
            let cfg: SensorConfig = radar_ogm::json::from_str(&text, &format!("{path} (a SensorConfig)"))?;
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
    let adc = adc_file::read_adc(adc_path, fe.sensor())?;
    fe.process_with_fold(&adc, cube, fold).with_context(|| format!("processing {}", adc_path.display()))?;
    io::write_cube_npy(out, cube)?;
    if let Some(p) = fold_out {
        io::write_fold_npy(p, fold)?;
    }
    Ok(())
}

/// Parse `A..B`, `A..`, `..B` (0-based output frames, B exclusive) against `frames` available.
fn parse_frame_range(spec: &str, frames: usize) -> anyhow::Result<std::ops::Range<usize>> {
    let Some((a, b)) = spec.split_once("..") else {
        bail!("--frames `{spec}`: expected A..B, A.. or ..B (0-based, B exclusive)");
    };
    let parse = |t: &str, default: usize| -> anyhow::Result<usize> {
        let t = t.trim();
        if t.is_empty() {
            Ok(default)
        } else {
            t.parse().with_context(|| format!("--frames `{spec}`: `{t}` is not a frame number"))
        }
    };
    let (a, b) = (parse(a, 0)?, parse(b, frames)?);
    if a > b || b > frames {
        bail!("--frames `{spec}`: not a range within the capture's {frames} frames (0..{frames})");
    }
    Ok(a..b)
}

fn progress_bar(len: usize) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames [{elapsed_precise} < {eta_precise}] {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

fn run_ti_capture(
    args: &Args,
    dir: &Path,
    fe: &mut CascadeFrontend,
    cube: &mut RdaCube,
    fold: &mut Array2<i16>,
) -> anyhow::Result<()> {
    let mut capture = TiCapture::open(dir, fe.sensor())?;
    if let Some(p) = &args.calibration {
        let cal = TiCalibration::from_json_file(p)?;
        cal.validate(fe.sensor(), p)?;
        capture = capture.with_calibration(&cal)?;
    }
    let range = match &args.frames {
        Some(spec) => parse_frame_range(spec, capture.frames())?,
        None => 0..capture.frames(),
    };
    if range.is_empty() {
        bail!("{}: no frames to process ({} in the capture, range {range:?})", dir.display(), capture.frames());
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    if let Some(p) = &args.doppler_fold {
        std::fs::create_dir_all(p).with_context(|| format!("creating {}", p.display()))?;
    }
    let mut adc = AdcFrame::zeros(fe.sensor());
    let bar = progress_bar(range.len());
    for k in range.clone() {
        let name = format!("{k:06}.npy");
        bar.set_message(name.clone());
        capture.read_frame(k, &mut adc).with_context(|| format!("{}: reading frame {k}", dir.display()))?;
        fe.process_with_fold(&adc, cube, fold).with_context(|| format!("processing frame {k}"))?;
        io::write_cube_npy(&args.out.join(&name), cube)?;
        if let Some(p) = &args.doppler_fold {
            io::write_fold_npy(&p.join(&name), fold)?;
        }
        bar.inc(1);
    }
    bar.finish_with_message("done");
    eprintln!(
        "wrote {} cubes (frames {}..{}) from {} capture indices{} to {}",
        range.len(),
        range.start,
        range.end,
        capture.captures().len(),
        if capture.is_calibrated() { ", calibrated" } else { "" },
        args.out.display()
    );
    Ok(())
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let sensor = load_sensor(&args.sensor)?;
    let mut params = match &args.params {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            radar_ogm::json::from_str(&text, &format!("{} (FrontendParams)", p.display()))?
        }
        None => FrontendParams::default(),
    };
    if args.no_tdma {
        params.tdma_correction = false;
    }
    let mut fe = CascadeFrontend::new(sensor, params).with_context(|| match &args.params {
        Some(p) => format!("{}: invalid frontend parameters for sensor `{}`", p.display(), args.sensor),
        None => format!("invalid frontend parameters for sensor `{}`", args.sensor),
    })?;
    let mut cube = RdaCube::zeros(fe.geometry());
    let (r, d, _) = fe.geometry().cube_shape();
    let mut fold = Array2::<i16>::zeros((r, d));

    if let Some(dir) = &args.ti_capture {
        return run_ti_capture(&args, dir, &mut fe, &mut cube, &mut fold);
    }
    let Some(adc_path) = args.adc.clone() else {
        bail!("one of --adc or --ti-capture is required");
    };
    if args.calibration.is_some() || args.frames.is_some() {
        bail!("--calibration and --frames apply to --ti-capture only");
    }
    if !adc_path.is_dir() {
        process_one(&mut fe, &mut cube, &mut fold, &adc_path, &args.out, args.doppler_fold.as_deref())?;
        eprintln!("wrote {} ({r}×{d}×{})", args.out.display(), cube.dim().2);
        return Ok(());
    }
    let mut frames: Vec<PathBuf> = std::fs::read_dir(&adc_path)
        .with_context(|| format!("listing {}", adc_path.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy")))
        .collect();
    frames.sort();
    if frames.is_empty() {
        bail!("{}: no .npy frames in the directory", adc_path.display());
    }
    // Every output is staged under a temporary name and renamed only when all frames have
    // succeeded: a bad frame leaves no cube of this run behind (crate::output::Staging).
    let mut staging = Staging::new();
    staging.create_dir_all(&args.out)?;
    if let Some(p) = &args.doppler_fold {
        staging.create_dir_all(p)?;
    }
    let bar = progress_bar(frames.len());
    for frame in &frames {
        let name = frame.file_name().map(PathBuf::from).unwrap_or_default();
        bar.set_message(name.display().to_string());
        let fold_out = args.doppler_fold.as_ref().map(|d| staging.stage(&d.join(&name)));
        let out = staging.stage(&args.out.join(&name));
        process_one(&mut fe, &mut cube, &mut fold, frame, &out, fold_out.as_deref())?;
        bar.inc(1);
    }
    staging.commit()?;
    bar.finish_with_message("done");
    eprintln!("wrote {} cubes to {}", frames.len(), args.out.display());
    Ok(())
}
