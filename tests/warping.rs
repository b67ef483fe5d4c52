//! Polar warping and multi-frame log-odds accumulation: identity, round trips with a derived
//! interpolation bound, a known translation, and the accumulator's sum-and-clamp.

use nalgebra::{Isometry3, Point3, Vector3};
use ndarray::Array2;
use proptest::prelude::*;
use radar_ogm::accumulate::{LogOddsAccumulator, LogOddsBounds};
use radar_ogm::warp::PolarWarper;
use radar_ogm::{OdometryTrack, PolarGeometry};

fn planar(x: f64, y: f64, yaw: f64) -> Isometry3<f64> {
    Isometry3::new(Vector3::new(x, y, 0.0), Vector3::new(0.0, 0.0, yaw))
}

/// A smooth Cartesian field f(x, y) = A·sin(k·x + φ)·cos(k·y) sampled at the polar cell centres
/// (grid in the plane z = 0).
fn smooth_field(g: &PolarGeometry, amplitude: f64, wavenumber: f64, phase: f64) -> Array2<f32> {
    let (r, a) = g.grid_shape();
    Array2::from_shape_fn((r, a), |(i, k)| {
        let (rho, th) = (g.range_centres()[i], g.azimuth_centres()[k]);
        let (x, y) = (rho * th.cos(), rho * th.sin());
        (amplitude * (wavenumber * x + phase).sin() * (wavenumber * y).cos()) as f32
    })
}

/// Upper bound on the bilinear interpolation error of the field of `smooth_field` on `g`.
///
/// Bilinear (tensor-product linear) interpolation on a unit cell in index coordinates (u, v)
/// errs by at most (1/8)(max|f_uu| + max|f_vv|). With u = range index, f_uu = Δr²·f_rr and
/// |f_rr| ≤ A k². With v = azimuth index and θ(v) = asin(s₀ − c·v) (c = 1/(N·d), the sin θ step),
/// f_vv = f_θθ·θ'² + f_θ·θ'', |f_θ| ≤ r·A·k, |f_θθ| ≤ A(r²k² + r k), θ' = c / cos θ,
/// |θ''| = c²|sin θ| / cos³ θ. Taking the worst range and the worst angle of the grid (plus the
/// next half column, since a warped sample may fall anywhere in a cell) gives the bound.
fn interpolation_bound(g: &PolarGeometry, amplitude: f64, wavenumber: f64) -> f64 {
    let dr = g.range_bin_m();
    let rmax = g.range_centres()[g.range_bins() - 1];
    let s = g.azimuth_sines();
    let c = (s[0] - s[1]).abs();
    let smax = s.iter().fold(0.0f64, |m, v| m.max(v.abs())) + c;
    let cos_min = (1.0 - smax * smax).sqrt();
    let d1 = c / cos_min;
    let d2 = c * c * smax / cos_min.powi(3);
    let (rk, k2) = (rmax * wavenumber, wavenumber * wavenumber);
    let f_uu = dr * dr * amplitude * k2;
    let f_vv = amplitude * ((rk * rk + rk) * d1 * d1 + rk * d2);
    (f_uu + f_vv) / 8.0
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, .. ProptestConfig::default() })]

    /// Warping by the identity reproduces every cell exactly.
    #[test]
    fn identity_warp_is_identity(values in proptest::collection::vec(-10.0f32..10.0, 128 * 64)) {
        let g = PolarGeometry::compact();
        let w = PolarWarper::new(&g);
        let src = Array2::from_shape_vec(g.grid_shape(), values).unwrap();
        let mut out = Array2::from_elem(g.grid_shape(), f32::NAN);
        w.warp_into(src.view(), &Isometry3::identity(), f32::NAN, out.view_mut()).unwrap();
        // Bit for bit: the kernel computes offsets from the target cell, which are exactly 0.
        for (a, b) in src.iter().zip(out.iter()) {
            prop_assert_eq!(a.to_bits(), b.to_bits(), "{} vs {}", a, b);
        }
    }

    /// warp(T) then warp(T⁻¹) returns the original inside the common field of view within twice
    /// the single-warp bilinear bound (|I₂(I₁f) − f| ≤ max|I₁f − f| + max|I₂f − f|, because
    /// bilinear interpolation is a convex combination).
    #[test]
    fn round_trip_within_interpolation_bound(
        dx in -2.0f64..2.0, dy in -1.0f64..1.0, yaw in -0.08f64..0.08,
        wavelength in 60.0f64..200.0, phase in 0.0f64..std::f64::consts::TAU,
    ) {
        let g = PolarGeometry::radelft();
        let w = PolarWarper::new(&g);
        let (amp, k) = (1.0, std::f64::consts::TAU / wavelength);
        let f = smooth_field(&g, amp, k, phase);
        let t = planar(dx, dy, yaw);
        let mut there = Array2::zeros(g.grid_shape());
        let mut back = Array2::zeros(g.grid_shape());
        w.warp_into(f.view(), &t, f32::NAN, there.view_mut()).unwrap();
        w.warp_into(there.view(), &t.inverse(), f32::NAN, back.view_mut()).unwrap();
        let bound = 2.0 * interpolation_bound(&g, amp, k) + 1e-5;
        let mut compared = 0usize;
        for (a, b) in f.iter().zip(back.iter()) {
            if b.is_nan() { continue; }
            compared += 1;
            prop_assert!(((a - b).abs() as f64) <= bound, "error {} > bound {}", (a - b).abs(), bound);
        }
        // The common field of view is most of the grid for these small motions.
        prop_assert!(compared > f.len() / 2, "only {} cells compared", compared);
    }

    /// With identity poses the accumulator is the clamped sum of the stored frames (the last K).
    #[test]
    fn accumulator_identity_poses_is_clamped_sum(
        frames in proptest::collection::vec(proptest::collection::vec(-2.0f32..2.0, 128 * 64), 1..6),
        k in 1usize..5,
    ) {
        let g = PolarGeometry::compact();
        let bounds = LogOddsBounds::default();
        let mut acc = LogOddsAccumulator::new(&g, k, bounds).unwrap();
        let grids: Vec<Array2<f32>> =
            frames.into_iter().map(|v| Array2::from_shape_vec(g.grid_shape(), v).unwrap()).collect();
        for (i, grid) in grids.iter().enumerate() {
            acc.push(grid.view(), &Isometry3::identity(), i as f64 * 0.1).unwrap();
        }
        let mut out = Array2::zeros(g.grid_shape());
        acc.accumulate_into(out.view_mut()).unwrap();
        let kept = &grids[grids.len().saturating_sub(k)..];
        for ((r, a), &v) in out.indexed_iter() {
            let sum: f32 = kept.iter().map(|grid| grid[[r, a]]).sum();
            let expected = sum.clamp(bounds.min, bounds.max);
            prop_assert!((v - expected).abs() <= 1e-4, "cell ({}, {}): {} vs {}", r, a, v, expected);
        }
    }
}

/// Index of the maximum of a grid.
fn argmax(grid: &Array2<f32>) -> (usize, usize) {
    let mut best = ((0, 0), f32::NEG_INFINITY);
    for (idx, &v) in grid.indexed_iter() {
        if v > best.1 {
            best = (idx, v);
        }
    }
    best.0
}

/// A point-like blob at a static world point seen from frame t−1 lands, after warping into frame
/// t (the vehicle drove 2 m forward and 0.5 m left and yawed 3°), at the cell where the point is
/// seen from frame t. The relative transform comes from the odometry track with `from = t`,
/// `to = t − 1`, which pins its direction.
#[test]
fn known_motion_moves_blob_to_expected_cell() {
    let g = PolarGeometry::radelft();
    let w = PolarWarper::new(&g);
    let extrinsic = Isometry3::translation(1.5, 0.0, 0.8);
    let pose_prev = planar(10.0, 5.0, 0.2);
    let pose_now = pose_prev * planar(2.0, 0.5, 3f64.to_radians());
    let track = OdometryTrack::new(vec![0.0, 0.1], vec![pose_prev, pose_now]).unwrap();
    // A static point 20 m ahead and 3 m left of the previous radar position.
    let world_point = (pose_prev * extrinsic) * Point3::new(20.0, 3.0, 0.0);
    let in_prev = (pose_prev * extrinsic).inverse() * world_point;
    let in_now = (pose_now * extrinsic).inverse() * world_point;
    let blob_centre = (
        g.fractional_range_bin(in_prev.coords.xy().norm()),
        g.fractional_azimuth_bin_of_sin(in_prev.y / in_prev.coords.xy().norm()),
    );
    // Gaussian blob of a few bins on the source grid.
    let src = Array2::from_shape_fn(g.grid_shape(), |(r, a)| {
        let (dr, da) = (r as f64 - blob_centre.0, a as f64 - blob_centre.1);
        (-(dr * dr / (2.0 * 2.0 * 2.0) + da * da / (2.0 * 1.0))).exp() as f32
    });
    let source_from_target = track.relative_radar_transform(0.1, 0.0, &extrinsic).unwrap();
    let by_poses = PolarWarper::source_from_target(&(pose_prev * extrinsic), &(pose_now * extrinsic));
    assert!((source_from_target.to_homogeneous() - by_poses.to_homogeneous()).abs().max() < 1e-12);
    let mut out = Array2::zeros(g.grid_shape());
    w.warp_into(src.view(), &source_from_target, 0.0, out.view_mut()).unwrap();
    let expected = g.nearest_bin_of_point(in_now.x, in_now.y, 0.0).expect("point stays in view");
    let found = argmax(&out);
    assert!(
        found.0.abs_diff(expected.0) <= 1 && found.1.abs_diff(expected.1) <= 1,
        "blob at {found:?}, expected {expected:?}"
    );
    // It moved: the source blob's cell is not the target cell.
    let source_peak = argmax(&src);
    assert!(source_peak.0.abs_diff(found.0) > 5, "source {source_peak:?} vs warped {found:?}");
    // Using the inverse direction by mistake puts the blob somewhere else entirely.
    let mut wrong = Array2::zeros(g.grid_shape());
    w.warp_into(src.view(), &source_from_target.inverse(), 0.0, wrong.view_mut()).unwrap();
    let wrong_peak = argmax(&wrong);
    assert!(wrong_peak.0.abs_diff(expected.0) > 5, "inverse transform also lands at {wrong_peak:?}");
}

/// Pure forward motion on the boresight: a blob at 20 m is at 18 m after driving 2 m.
#[test]
fn forward_translation_shifts_range() {
    let g = PolarGeometry::radelft();
    let w = PolarWarper::new(&g);
    let boresight = g.nearest_azimuth_bin(0.0).unwrap();
    let r20 = g.nearest_range_bin(20.0).unwrap();
    let mut src = Array2::zeros(g.grid_shape());
    src[[r20, boresight]] = 1.0;
    let t = PolarWarper::source_from_target(&Isometry3::identity(), &Isometry3::translation(2.0, 0.0, 0.0));
    let mut out = Array2::zeros(g.grid_shape());
    w.warp_into(src.view(), &t, 0.0, out.view_mut()).unwrap();
    let r18 = g.nearest_range_bin(18.0).unwrap();
    assert_eq!(argmax(&out), (r18, boresight));
}

/// Skipping target rows beyond a source's last non-zero row adds exactly what the full warp
/// adds, for sources that are zero behind a random row and random planar motions.
#[test]
fn nonzero_row_skipping_is_exact() {
    use rand::{Rng, SeedableRng};
    let g = PolarGeometry::radelft();
    let w = PolarWarper::new(&g);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for _ in 0..6 {
        let last = rng.gen_range(0..g.range_bins());
        let src =
            Array2::from_shape_fn(
                g.grid_shape(),
                |(r, a)| {
                    if r <= last {
                        ((r * 7 + a * 13) % 11) as f32 - 5.0
                    } else {
                        0.0
                    }
                },
            );
        let t = planar(rng.gen_range(-3.0..3.0), rng.gen_range(-1.0..1.0), rng.gen_range(-0.1..0.1));
        let mut full = Array2::from_elem(g.grid_shape(), 1.0f32);
        let mut skipped = full.clone();
        w.warp_add_into(src.view(), &t, 0.0, full.view_mut()).unwrap();
        w.warp_add_nonzero_rows_into(src.view(), &t, Some(last), skipped.view_mut()).unwrap();
        assert_eq!(full, skipped, "last non-zero row {last}");
    }
    // An all-zero source adds nothing.
    let mut out = Array2::from_elem(g.grid_shape(), 2.0f32);
    w.warp_add_nonzero_rows_into(Array2::zeros(g.grid_shape()).view(), &planar(1.0, 0.0, 0.0), None, out.view_mut())
        .unwrap();
    assert!(out.iter().all(|&v| v == 2.0));
}

/// The warping convention against the simulator (moved here from the cfar plugin's
/// `warp_labels_on_sim` example, which used no CFAR code): LiDAR-derived first-return labels of
/// frame t−5, warped into frame t with the simulated (noisy) odometry interpolated at the radar
/// timestamps times the radar extrinsic, overlap the labels of frame t better than the unwarped
/// labels and than labels warped with the inverse transform. Overlap: occupied label cells of
/// frame t hit within ±1 range bin by warped occupied cells of frame t−5, summed over frames.
#[test]
fn warped_lidar_labels_align_on_the_simulator() {
    use radar_ogm::labels::{LabelParams, Labeler};
    use radar_ogm::{FirstReturn, FrameSource};
    use radar_ogm_patchwork::Patchwork;
    use radar_ogm_sim::scene::Preset;
    use radar_ogm_sim::{SimConfig, SimSource};

    let config =
        SimConfig { geometry: "compact".into(), preset: Preset::UrbanCanyon, frames: 20, ..SimConfig::default() };
    let mut source = SimSource::new(config).unwrap();
    let g = source.geometry().clone();
    let (r, a) = g.grid_shape();
    let mut labeler = Labeler::new(LabelParams::default(), g.clone(), Box::new(Patchwork::with_defaults())).unwrap();
    labeler.set_radar_from_lidar(source.radar_extrinsic().inverse() * source.lidar_extrinsic());
    let extrinsic = source.radar_extrinsic();
    let warper = PolarWarper::new(&g);
    let occupied = |fr: &FirstReturn| Array2::from_shape_fn((r, a), |(i, k)| f32::from(fr.bins()[k] == i));
    let mut history: Vec<(FirstReturn, Isometry3<f64>)> = Vec::new();
    let (mut warped, mut unwarped, mut inverse, mut compared) = (0.0, 0.0, 0.0, 0);
    while let Some(frame) = source.next_frame().unwrap() {
        let sweep = frame.lidar.as_ref().expect("the simulator's LiDAR is on by default");
        let label = labeler.label_sweep(&sweep.cloud).unwrap().first_return;
        let pose = source.odometry().pose_at(frame.timestamp).unwrap() * extrinsic;
        if history.len() >= 5 {
            let (old, old_pose) = &history[history.len() - 5];
            let src = occupied(old);
            let t = PolarWarper::source_from_target(old_pose, &pose);
            let score = |m: &Array2<f32>| -> f64 {
                (0..a)
                    .filter_map(|k| label.get(k).map(|b| (k, b)))
                    .map(|(k, b)| (b.saturating_sub(1)..=(b + 1).min(r - 1)).map(|i| m[[i, k]] as f64).sum::<f64>())
                    .sum()
            };
            let mut out = Array2::zeros((r, a));
            warper.warp_into(src.view(), &t, 0.0, out.view_mut()).unwrap();
            warped += score(&out);
            unwarped += score(&src);
            warper.warp_into(src.view(), &t.inverse(), 0.0, out.view_mut()).unwrap();
            inverse += score(&out);
            compared += 1;
        }
        history.push((label, pose));
    }
    println!("overlap of 5-frame-old labels, {compared} frames: warped {warped:.1}, unwarped {unwarped:.1}, inverse {inverse:.1}");
    assert_eq!(compared, 15);
    assert!(warped > unwarped, "warping must align old labels better than not warping ({warped} vs {unwarped})");
    assert!(warped > inverse, "the forward transform must beat its inverse ({warped} vs {inverse})");
}
