//! `radar-ogm realism`: Print the simulator's realism report per preset (and, with
//! `--pictures DIR`, one bird's-eye PNG per preset).

use std::path::PathBuf;

use anyhow::Context;
use indicatif::ProgressBar;
use nalgebra::Point3;

use radar_ogm::{FrameSource, RdaCube};
use radar_ogm_sim::picture::{render, PictureInput};
use radar_ogm_sim::realism::{evaluate, first_return_from_truth, PresetRealism};
use radar_ogm_sim::scene::Preset;
use radar_ogm_sim::{SimConfig, SimSource};

/// Print the simulator's realism report per preset.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Radar geometry: `compact` or `radelft`.
    #[arg(long, default_value = "compact")]
    pub geometry: String,
    /// Frames per preset.
    #[arg(long, default_value_t = 5)]
    pub frames: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write one PNG per preset into this folder.
    #[arg(long)]
    pub pictures: Option<PathBuf>,
    /// Only these presets (comma-separated names); default all seven.
    #[arg(long, value_delimiter = ',')]
    pub presets: Vec<String>,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let presets: Vec<Preset> = if args.presets.is_empty() {
        Preset::ALL.to_vec()
    } else {
        args.presets.iter().map(|p| Preset::from_name(p)).collect::<Result<_, _>>()?
    };
    let bar = ProgressBar::new(presets.len() as u64);
    let mut reports: Vec<PresetRealism> = Vec::new();
    for &preset in &presets {
        bar.set_message(preset.name());
        let cfg = SimConfig {
            geometry: args.geometry.clone(),
            preset,
            seed: args.seed,
            frames: args.frames,
            ..SimConfig::default()
        };
        reports.push(evaluate(cfg.clone()).with_context(|| format!("preset {}", preset.name()))?);
        if let Some(dir) = &args.pictures {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let path = dir.join(format!("scene_{}_{}.png", preset.scene_number(), preset.name()));
            picture(&cfg, &path)?;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&reports)?);
        return Ok(());
    }
    println!(
        "{:>2} {:17} {:>7} {:>20} {:>8} {:>17} {:>7} {:>31} {:>7}",
        "#",
        "preset",
        "no-hit",
        "first return q1/2/3 m",
        "noise",
        "car SNR 10/30/50",
        "peaks",
        "energy static/veg/gnd/act/ghost",
        "ghosts"
    );
    for r in &reports {
        let q = r.first_return_quartiles_m;
        let e = r.energy_share;
        println!(
            "{:>2} {:17} {:>6.1}% {:>6.1} {:>6.1} {:>6.1} {:>8.3} {:>5.1} {:>5.1} {:>5.1} {:>7.1} {:>5.2} {:>5.2} {:>5.2} {:>5.2} {:>5.2} {:>7.1}",
            r.scene_number,
            r.preset,
            100.0 * r.no_hit_share,
            q[0],
            q[1],
            q[2],
            r.noise_floor,
            r.car_snr_db[0],
            r.car_snr_db[1],
            r.car_snr_db[2],
            r.peaks_per_frame,
            e.static_structure,
            e.vegetation,
            e.ground,
            e.actors,
            e.ghosts,
            r.ghosts_per_frame
        );
    }
    println!();
    println!("{:>2} {:17} {:>9}", "#", "preset", "visible");
    for r in &reports {
        println!(
            "{:>2} {:17} {:>8.1}%   (label first returns with radar energy above the noise p99 within ±2 bins; invisible {:.1}%)",
            r.scene_number,
            r.preset,
            100.0 * r.visible_first_return_share,
            100.0 * (1.0 - r.visible_first_return_share)
        );
    }
    if let Some(r) = reports.first() {
        let c = &r.sensor;
        println!();
        println!("sensor `{}`:", args.geometry);
        println!(
            "  noise lag-1 power correlation range/Doppler/azimuth: {:.3} / {:.3} / {:.3}",
            c.noise_lag1_power_correlation[0], c.noise_lag1_power_correlation[1], c.noise_lag1_power_correlation[2]
        );
        println!(
            "  azimuth floor under a strong return: {:.1} dB (ideal sensor: {:.1} dB)",
            c.azimuth_floor_db, c.azimuth_floor_ideal_db
        );
        println!(
            "  leakage + DC: peak {:.1} dB above the mean noise at (row {}, Doppler {}, column {}); zero Doppler = bin {}",
            c.leakage_peak_db_above_noise, c.leakage_peak_bin[0], c.leakage_peak_bin[1], c.leakage_peak_bin[2], c.zero_doppler_bin
        );
    }
    Ok(())
}

/// Render the middle frame of a preset to a PNG.
fn picture(cfg: &SimConfig, path: &std::path::Path) -> anyhow::Result<()> {
    let mut src = SimSource::new(cfg.clone())?;
    let k = cfg.frames / 2;
    let geometry = src.geometry().clone();
    let mut cube = RdaCube::zeros(&geometry);
    src.render_frame(k, Some(&mut cube), None)?;
    let t = src.frame_time(k);
    let vehicle = src.true_vehicle_pose(t);
    let inv = vehicle.inverse();
    let traj = src.trajectory();
    let path_pts: Vec<[f64; 2]> = traj
        .poses()
        .iter()
        .step_by(10)
        .map(|p| {
            let q = inv * Point3::from(p.translation.vector);
            [q.x, q.y]
        })
        .collect();
    let lidar_to_radar = src.radar_extrinsic().inverse() * src.lidar_extrinsic();
    let mut fr = Vec::new();
    let lidar = match (src.last_lidar_points(), src.last_lidar_truth()) {
        (Some(p), Some(t)) => {
            first_return_from_truth(p, t, &lidar_to_radar, &geometry, &mut fr);
            Some((p, t))
        }
        _ => None,
    };
    let img = render(&PictureInput {
        cube: &cube,
        geometry: &geometry,
        noise_floor: src.radar_model().noise_floor(),
        lidar,
        lidar_extrinsic: src.lidar_extrinsic(),
        radar_extrinsic: src.radar_extrinsic(),
        scatterers: src.last_scatterers(),
        ego_path: &path_pts,
        first_return: &fr,
    });
    img.save(path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
