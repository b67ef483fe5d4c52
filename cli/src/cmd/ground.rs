//! `radar-ogm ground`: Patchwork++ ground segmentation of LiDAR scans → per-point ground masks.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use radar_ogm::labels::io::{read_lidar_scan, write_mask_npy};
use radar_ogm_patchwork::{Patchwork, PatchworkMode, PatchworkParams};

use crate::output::Staging;

/// Patchwork++ ground segmentation of LiDAR scans → per-point ground masks.
///
/// Each SCAN is a KITTI `.bin` (float32 x, y, z, intensity) or an `.npy` (N, 3) or (N, 4)
/// float32 in the LiDAR frame; each mask is a bool (N,) `.npy` in input order (true = ground).
/// Scans are processed in the order given.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Input scans (`.bin` or `.npy`).
    #[arg(long = "in", required = true, num_args = 1..)]
    pub inputs: Vec<PathBuf>,
    /// Output mask `.npy` (one scan) or a directory (masks named `<scan stem>.npy`).
    #[arg(long)]
    pub out: PathBuf,
    /// Initial sensor height above the ground, m (Patchwork++ default 1.723, KITTI).
    #[arg(long)]
    pub sensor_height: Option<f64>,
    /// Keep the adaptive state across the scans (one segmenter for the sequence) instead of a
    /// fresh segmenter per scan.
    #[arg(long)]
    pub sequential: bool,
    /// Patchwork++ parameters as a JSON file (any subset of the fields).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Print the per-scan segmentation time (ms) and ground count.
    #[arg(long)]
    pub timing: bool,
    /// Segment each scan this many times and report the median time (per-scan mode only;
    /// used by `scripts/patchwork_agreement.py` to time the port).
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
}

fn output_paths(args: &Args, staging: &mut Staging) -> anyhow::Result<Vec<PathBuf>> {
    let is_file = args.out.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy"));
    if is_file {
        if args.inputs.len() != 1 {
            bail!(
                "--out {} is a single .npy but {} scans were given; pass a directory",
                args.out.display(),
                args.inputs.len()
            );
        }
        return Ok(vec![args.out.clone()]);
    }
    staging.create_dir_all(&args.out)?;
    let mut names = std::collections::HashSet::new();
    args.inputs
        .iter()
        .map(|p| {
            let stem =
                p.file_stem().and_then(|s| s.to_str()).with_context(|| format!("no file name in {}", p.display()))?;
            if !names.insert(stem.to_string()) {
                bail!("two inputs share the name `{stem}`; their masks would overwrite each other");
            }
            Ok(args.out.join(format!("{stem}.npy")))
        })
        .collect()
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut params = match &args.params {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            radar_ogm::json::from_str::<PatchworkParams>(&text, &p.display().to_string())?
        }
        None => PatchworkParams::default(),
    };
    if let Some(h) = args.sensor_height {
        params.sensor_height = h;
    }
    if args.repeat == 0 || (args.repeat > 1 && args.sequential) {
        bail!("--repeat must be ≥ 1, and > 1 only without --sequential (repeats would change the adaptive state)");
    }
    let mode = if args.sequential { PatchworkMode::Sequential } else { PatchworkMode::PerSweep };
    let mut pw = Patchwork::new(params, mode).with_context(|| match &args.params {
        Some(p) => format!("{}: invalid Patchwork++ parameters", p.display()),
        None => "invalid Patchwork++ parameters".into(),
    })?;
    // Masks are staged under temporary names and renamed only when every scan has succeeded:
    // a bad scan leaves no mask of this run behind (crate::output::Staging).
    let mut staging = Staging::new();
    let outputs = output_paths(&args, &mut staging)?;
    let mut mask = Vec::new();
    for (input, output) in args.inputs.iter().zip(&outputs) {
        // One .npy output is written atomically by the npy writer itself; a folder is staged.
        let single_file = args.out.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy"));
        let temp = if single_file { output.clone() } else { staging.stage(output) };
        segment_one(&mut pw, input, &temp, &mut mask, args.timing, args.repeat)?;
    }
    staging.commit()
}

fn segment_one(
    pw: &mut Patchwork,
    input: &Path,
    output: &Path,
    mask: &mut Vec<bool>,
    timing: bool,
    repeat: usize,
) -> anyhow::Result<()> {
    let scan = read_lidar_scan(input)?;
    let mut times = Vec::with_capacity(repeat);
    for _ in 0..repeat {
        let t = Instant::now();
        pw.segment_into(&scan.points, scan.has_intensity, mask)
            .with_context(|| format!("segmenting {}", input.display()))?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    let ms = times.get(times.len() / 2).copied().unwrap_or(0.0);
    write_mask_npy(output, mask)?;
    if timing {
        println!("{}\t{} points\t{} ground\t{ms:.3} ms", input.display(), mask.len(), pw.report().ground);
    }
    Ok(())
}
