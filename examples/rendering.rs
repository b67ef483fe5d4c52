//! Rendering demo (not the main job — that is `radar-ogm compare`, `examples/compare.rs`): the
//! core rendering and metrics end to end on hand-made distributions, `radelft` geometry, no plugin.
//!
//! 1. A synthetic street scene (walls left and right, a car ahead moving away) gives the
//!    target first return per azimuth column, as LiDAR labels would.
//! 2. Two synthetic "methods" produce first-return distributions around it (seeded noise):
//!    a sharp one and a noisy one with outlier columns.
//! 3. Each distribution is rendered soft (eqs. 3.29–3.34) and hard (argmax, eqs. 3.35–3.36).
//! 4. Metrics (thesis §3.2.4) over 10 frames are printed as a table and written as JSON.
//! 5. A bird's-eye view of the last frame (soft prediction and target) is written as PNG, and
//!    the target as a ROS `nav_msgs/OccupancyGrid` JSON.
//!
//! Run: `cargo run --example rendering -- --out out/` (default `out/`). Takes about a second.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use ndarray::Array2;
use radar_ogm::metrics::{Evaluator, SequenceMetrics};
use radar_ogm::render::{render_hard_into, render_soft_into, BevRenderer, BevSoftGrid, BevSpec, RosExporter};
use radar_ogm::{
    CellState, FirstReturn, FirstReturnDistribution, GridRenderer, MetricsReport, PolarGeometry, SoftGrid,
    ThreeStateGrid,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const FRAMES: usize = 10;

fn main() -> Result<()> {
    let out_dir = parse_out()?;
    std::fs::create_dir_all(&out_dir).with_context(|| format!("creating {}", out_dir.display()))?;

    let geometry = PolarGeometry::radelft();
    let (range_bins, azimuth_bins) = geometry.grid_shape();
    let evaluator = Evaluator::for_geometry(&geometry)?;
    let mut rng = ChaCha8Rng::seed_from_u64(7);

    // Buffers owned here and reused every frame: no allocation in the per-frame rendering.
    let mut soft = SoftGrid::zeros(range_bins, azimuth_bins);
    let mut hard = ThreeStateGrid::filled(range_bins, azimuth_bins, CellState::Unknown);
    let methods = [("synthetic-sharp", 1.5, 0.0), ("synthetic-noisy", 6.0, 0.08)];
    let mut sequences: Vec<SequenceMetrics> = methods.iter().map(|(name, _, _)| SequenceMetrics::new(*name)).collect();
    let mut worst_sum_error = 0.0f64;
    let mut last_soft = None;
    let mut target = FirstReturn::all_no_hit(azimuth_bins, range_bins);

    for frame in 0..FRAMES {
        target = street_scene(&geometry, frame);
        for ((_, sigma_bins, outliers), sequence) in methods.iter().zip(&mut sequences) {
            let distribution = synthetic_distribution(&target, *sigma_bins, *outliers, &mut rng)?;
            render_soft_into(&distribution, &mut soft)?;
            let predicted = distribution.argmax();
            render_hard_into(&predicted, &mut hard)?;
            sequence.push(evaluator.frame(&hard, &predicted, &target)?);
            for ((&f, &o), &u) in soft.free.iter().zip(&soft.occupied).zip(&soft.unknown) {
                worst_sum_error = worst_sum_error.max((f as f64 + o as f64 + u as f64 - 1.0).abs());
            }
        }
        if frame + 1 == FRAMES {
            last_soft = Some(soft.clone());
        }
    }

    let mut report = MetricsReport::new(geometry.describe());
    for sequence in &sequences {
        report.push_sequence(sequence)?;
    }
    println!("{report}");
    println!(
        "soft rendering: worst |P_free + P_occ + P_unknown − 1| over all cells and frames = {worst_sum_error:.2e}"
    );
    std::fs::write(out_dir.join("metrics.json"), report.to_json()?)?;

    // Bird's-eye view of the last frame, 0.1 m cells over the whole field of view.
    let spec = BevSpec { x_min: 0.0, x_max: 52.0, y_min: -40.0, y_max: 40.0, resolution_m: 0.1 };
    let bev = BevRenderer::new(&geometry, spec)?;
    let soft_polar = last_soft.context("no frame rendered")?;
    let soft_bev: BevSoftGrid = bev.render(&soft_polar)?;
    save_png(&soft_bev, &out_dir.join("bev_prediction_soft.png"))?;
    let target_polar = radar_ogm::render::render_hard(&target);
    let target_bev = bev.render(&target_polar)?;
    let as_soft = BevSoftGrid {
        spec,
        free: target_bev.cells.mapv(|s| f32::from(s == CellState::Free)),
        occupied: target_bev.cells.mapv(|s| f32::from(s == CellState::Occupied)),
        unknown: target_bev.cells.mapv(|s| f32::from(s == CellState::Unknown)),
    };
    save_png(&as_soft, &out_dir.join("bev_target.png"))?;

    // The target as a ROS occupancy grid (0.5 m cells, radar frame).
    let ros = RosExporter::new(&geometry, BevSpec { resolution_m: 0.5, ..spec }, "radar")?;
    let grid = ros.render(&target)?;
    std::fs::write(out_dir.join("target_occupancy_grid.json"), serde_json::to_string(&grid)?)?;

    println!(
        "wrote {}/{{metrics.json, bev_prediction_soft.png, bev_target.png, target_occupancy_grid.json}}",
        out_dir.display()
    );
    Ok(())
}

fn parse_out() -> Result<PathBuf> {
    let mut out = PathBuf::from("out");
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--out" => out = PathBuf::from(args.next().context("--out needs a directory")?),
            s if s.starts_with("--out=") => out = PathBuf::from(&s[6..]),
            "-h" | "--help" => {
                println!("usage: rendering [--out DIR]   (default out/)");
                std::process::exit(0);
            }
            other => bail!("unknown argument `{other}` (usage: rendering [--out DIR])"),
        }
    }
    Ok(out)
}

/// A street: walls 6 m to the left and 8 m to the right of the radar, a car (2.4 m wide) ahead
/// whose rear is at 18 m + 0.5 m per frame. Per column the nearest surface in the radar's
/// horizontal plane; beyond the last range bin → no-hit.
fn street_scene(geometry: &PolarGeometry, frame: usize) -> FirstReturn {
    let car_x = 18.0 + 0.5 * frame as f64;
    let bins = geometry
        .azimuth_centres()
        .iter()
        .map(|&theta| {
            let (s, c) = theta.sin_cos();
            let mut range = f64::INFINITY;
            if s > 1e-9 {
                range = range.min(6.0 / s);
            }
            if s < -1e-9 {
                range = range.min(8.0 / -s);
            }
            // The car's rear face x = car_x, |y| ≤ 1.2.
            let y_at_car = car_x * s / c;
            if y_at_car.abs() <= 1.2 {
                range = range.min(car_x / c);
            }
            geometry.nearest_range_bin(range).unwrap_or(geometry.range_bins())
        })
        .collect();
    FirstReturn::new(bins, geometry.range_bins()).unwrap_or_else(|_| FirstReturn::all_no_hit(0, 0))
}

/// A first-return distribution around the target: per column a Gaussian in range centred at
/// the target ± N(0, σ) bins (width 2 + σ bins), or mostly no-hit mass where the target is
/// no-hit; with probability `outliers` a column's peak is moved to a random range.
fn synthetic_distribution(
    target: &FirstReturn,
    sigma_bins: f64,
    outliers: f64,
    rng: &mut ChaCha8Rng,
) -> Result<FirstReturnDistribution> {
    let (range_bins, azimuth_bins) = (target.range_bins(), target.azimuth_bins());
    let mut logits = Array2::<f32>::zeros((azimuth_bins, range_bins + 1));
    for (col, mut row) in logits.outer_iter_mut().enumerate() {
        let centre = if rng.gen::<f64>() < outliers {
            Some(rng.gen_range(0.0..range_bins as f64))
        } else {
            target.get(col).map(|t| t as f64 + sigma_bins * gaussian(rng))
        };
        let width = 2.0 + sigma_bins;
        match centre {
            Some(mu) => {
                for (k, v) in row.iter_mut().take(range_bins).enumerate() {
                    *v = (-0.5 * ((k as f64 - mu) / width).powi(2)) as f32;
                }
                row[range_bins] = -3.0;
            }
            None => {
                row.fill(-8.0);
                row[range_bins] = 0.0;
            }
        }
    }
    Ok(FirstReturnDistribution::from_logits(logits.view())?)
}

/// Standard normal (Box–Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.gen_range(f64::EPSILON..1.0);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Colour = P_free·green + P_occ·red + P_unknown·grey; forward (x) up, left (y) left.
fn save_png(grid: &BevSoftGrid, path: &std::path::Path) -> Result<()> {
    let (ny, nx) = grid.free.dim();
    let mut img = image::RgbImage::new(ny as u32, nx as u32);
    for iy in 0..ny {
        for ix in 0..nx {
            let (f, o, u) = (grid.free[[iy, ix]], grid.occupied[[iy, ix]], grid.unknown[[iy, ix]]);
            let mix = |free: f32, occ: f32, unk: f32| (f * free + o * occ + u * unk).clamp(0.0, 255.0) as u8;
            let pixel = image::Rgb([mix(40.0, 255.0, 70.0), mix(190.0, 40.0, 70.0), mix(70.0, 40.0, 70.0)]);
            img.put_pixel((ny - 1 - iy) as u32, (nx - 1 - ix) as u32, pixel);
        }
    }
    img.save(path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
