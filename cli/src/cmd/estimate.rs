//! `radar-ogm estimate`: one estimator over a scene folder's frames (cubes, with the scene's
//! odometry), writing what a user embeds: the per-frame first returns as `first_return.npy`
//! ((T, A) int16 range bins, R = no-hit, the layout of the scene labels), and optionally each
//! frame's grid as a ROS `nav_msgs/OccupancyGrid` JSON (`ros/NNNNNN.json`) and as a bird's-eye
//! PNG (`bev/NNNNNN.png`: free white, occupied black, unknown grey, radar frame, x up).

use std::path::PathBuf;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use radar_ogm::render::{BevRenderer, BevSpec, RosExporter};
use radar_ogm::{CellState, Estimate, EstimatorInput, FrameSource, GridRenderer, SensorFrame};

/// Run one estimator over a scene and write its per-frame first returns.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene folder (DESIGN.md §4).
    #[arg(long)]
    pub scene: PathBuf,
    /// Registry name of the estimator (`radar-ogm compare`'s registry: cfar-ism, first-return,
    /// polarnet, temporal, learned-ism, always-no-hit, column-prior, …).
    #[arg(long, default_value = "cfar-ism")]
    pub estimator: String,
    /// Estimator parameters as JSON (as for `radar-ogm evaluate`).
    #[arg(long, value_name = "EST.json")]
    pub config: Option<PathBuf>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// At most this many frames.
    #[arg(long)]
    pub frames: Option<usize>,
    /// Also write `ros/NNNNNN.json` (nav_msgs/OccupancyGrid, frame `radar`).
    #[arg(long)]
    pub ros: bool,
    /// Also write `bev/NNNNNN.png`.
    #[arg(long)]
    pub bev_png: bool,
    /// BEV / ROS cell size, m.
    #[arg(long, default_value_t = 0.2)]
    pub resolution: f64,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut reader = crate::scene::open(&args.scene)?;
    let geometry = reader.meta().geometry.clone();
    let registry = crate::compare::default_registry();
    let config = super::evaluate::estimator_config(&args.estimator, args.config.as_deref())?;
    let mut estimator = registry.build(&config, &geometry).with_context(|| format!("building `{}`", config.kind))?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let spec = BevSpec::covering(&geometry, args.resolution);
    let ros = if args.ros {
        std::fs::create_dir_all(args.out.join("ros"))?;
        Some(RosExporter::new(&geometry, spec, "radar")?)
    } else {
        None
    };
    let bev = if args.bev_png {
        std::fs::create_dir_all(args.out.join("bev"))?;
        Some(BevRenderer::new(&geometry, spec)?)
    } else {
        None
    };
    let total = args.frames.map_or(reader.len(), |m| m.min(reader.len()));
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message(format!("{} on {}", estimator.name(), reader.meta().name));
    let extrinsic = reader.radar_extrinsic_pose()?;
    let mut frame = SensorFrame::empty();
    let mut estimate = Estimate::empty(&geometry);
    let mut rows: Vec<i16> = Vec::with_capacity(total * geometry.azimuth_bins());
    estimator.reset();
    while rows.len() < total * geometry.azimuth_bins() && reader.next_frame_into(&mut frame)? {
        let k = frame.index;
        let cube = match &frame.radar {
            radar_ogm::RadarData::Cube(c) => c,
            radar_ogm::RadarData::Adc(_) => {
                anyhow::bail!("frame {k} of {} holds ADC samples, not a cube", args.scene.display())
            }
        };
        let mut input = EstimatorInput::new(cube, frame.timestamp).with_extrinsic(extrinsic);
        if let Ok(pose) = reader.odometry().pose_at(frame.timestamp) {
            input = input.with_pose(pose);
        }
        estimator
            .estimate_into(&input, &mut estimate)
            .with_context(|| format!("{} on frame {k} of {}", estimator.name(), args.scene.display()))?;
        rows.extend(estimate.first_return.to_i16());
        if let Some(ros) = &ros {
            let mut grid = ros.render(&estimate.grid)?;
            grid.stamp_s = frame.timestamp;
            let path = args.out.join("ros").join(format!("{k:06}.json"));
            std::fs::write(&path, serde_json::to_string(&grid)?)
                .with_context(|| format!("writing {}", path.display()))?;
        }
        if let Some(bev) = &bev {
            let grid = bev.render(&estimate.grid)?;
            let (ny, nx) = grid.cells.dim();
            // Image row 0 at the far x, column 0 at the left (+y): x up, left on the left.
            let img = image::RgbImage::from_fn(ny as u32, nx as u32, |px, py| {
                let (iy, ix) = (ny - 1 - px as usize, nx - 1 - py as usize);
                match grid.cells.get([iy, ix]).copied().unwrap_or(CellState::Unknown) {
                    CellState::Free => image::Rgb([255, 255, 255]),
                    CellState::Occupied => image::Rgb([0, 0, 0]),
                    CellState::Unknown => image::Rgb([150, 150, 150]),
                }
            });
            let path = args.out.join("bev").join(format!("{k:06}.png"));
            img.save(&path).with_context(|| format!("writing {}", path.display()))?;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let a = geometry.azimuth_bins();
    let array = ndarray::Array2::from_shape_vec((rows.len() / a, a), rows)?;
    let path = args.out.join("first_return.npy");
    radar_ogm::npy::write(&path, &array).with_context(|| format!("writing {}", path.display()))?;
    println!(
        "{} frames of {} by `{}` written to {}",
        array.nrows(),
        args.scene.display(),
        estimator.name(),
        path.display()
    );
    Ok(())
}
