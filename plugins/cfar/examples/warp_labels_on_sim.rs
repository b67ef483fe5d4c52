//! Checks the warping convention against the simulator: LiDAR-derived first-return labels of
//! frame t−5, warped into frame t with the simulated odometry (interpolated at the radar
//! timestamps, times the radar extrinsic), should overlap the labels of frame t better than the
//! unwarped labels, and much better than labels warped with the inverse transform.
//!
//! `cargo run --release -p radar-ogm-cfar --example warp_labels_on_sim` (compact, urban-canyon,
//! 40 frames). Prints the summed overlap (occupied label cells of frame t hit within ±1 range bin
//! by warped occupied cells of frame t−5).

use ndarray::Array2;
use radar_ogm::labels::{LabelParams, Labeler};
use radar_ogm::warp::PolarWarper;
use radar_ogm::{FirstReturn, FrameSource};
use radar_ogm_sim::scene::Preset;
use radar_ogm_sim::{SimConfig, SimSource};
/// A one-hot occupied grid of a first return.
fn grid(fr: &FirstReturn, r: usize) -> Array2<f32> {
    let a = fr.azimuth_bins();
    Array2::from_shape_fn((r, a), |(i, k)| if fr.bins()[k] == i { 1.0 } else { 0.0 })
}
fn main() {
    let config =
        SimConfig { geometry: "compact".into(), preset: Preset::UrbanCanyon, frames: 40, ..SimConfig::default() };
    let mut source = SimSource::new(config).unwrap();
    let g = source.geometry().clone();
    let (r, a) = g.grid_shape();
    let mut labeler = Labeler::new(LabelParams::default(), g.clone()).unwrap();
    labeler.set_radar_from_lidar(source.radar_extrinsic().inverse() * source.lidar_extrinsic());
    let ext = source.radar_extrinsic();
    let w = PolarWarper::new(&g);
    let mut hist: Vec<(FirstReturn, nalgebra::Isometry3<f64>)> = Vec::new();
    let (mut e_w, mut e_n, mut e_i, mut n) = (0.0, 0.0, 0.0, 0);
    while let Some(frame) = source.next_frame().unwrap() {
        let label = labeler.label_sweep(&frame.lidar.as_ref().unwrap().cloud).unwrap().first_return;
        let pose = source.odometry().pose_at(frame.timestamp).unwrap() * ext;
        if hist.len() >= 5 {
            let (old, old_pose) = &hist[hist.len() - 5];
            let src = grid(old, r);
            let t = PolarWarper::source_from_target(old_pose, &pose);
            let mut out = Array2::zeros((r, a));
            // Compare occupied cells: overlap of warped old labels with the current label.
            let score = |m: &Array2<f32>| -> f64 {
                (0..a)
                    .filter(|&k| label.bins()[k] < r)
                    .map(|k| {
                        m[[label.bins()[k], k]] as f64
                            + if label.bins()[k] > 0 { m[[label.bins()[k] - 1, k]] as f64 } else { 0.0 }
                            + if label.bins()[k] + 1 < r { m[[label.bins()[k] + 1, k]] as f64 } else { 0.0 }
                    })
                    .sum()
            };
            w.warp_into(src.view(), &t, 0.0, out.view_mut()).unwrap();
            e_w += score(&out);
            e_n += score(&src);
            w.warp_into(src.view(), &t.inverse(), 0.0, out.view_mut()).unwrap();
            e_i += score(&out);
            n += 1;
        }
        hist.push((label, pose));
    }
    println!("overlap of 5-frame-old labels with current labels (higher = aligned), {n} frames: warped {e_w:.1}, unwarped {e_n:.1}, inverse {e_i:.1}");
}
