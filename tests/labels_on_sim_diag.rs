//! TEMPORARY diagnostic: why do labels of simulated sweeps disagree with the truth rule?
//! `cargo test --release --test labels_on_sim_diag -- --ignored --nocapture`

use std::collections::BTreeMap;

use radar_ogm::labels::{spatial, FieldOfView, LabelParams, Labeler};
use radar_ogm::{FrameSource, PointCloud, ValidMask};
use radar_ogm_sim::lidar::HitKind;
use radar_ogm_sim::realism::first_return_from_truth_where;
use radar_ogm_sim::scene::presets::Preset;
use radar_ogm_sim::scene::ObjectClass;
use radar_ogm_sim::{SimConfig, SimSource};

#[test]
#[ignore = "diagnostic"]
fn diagnose() {
    let frames = std::env::var("RADAR_OGM_SIM_FRAMES").ok().and_then(|v| v.parse().ok()).unwrap_or(50);
    let only = std::env::var("DIAG_PRESET").ok();
    let verbose = std::env::var("DIAG_VERBOSE").is_ok();
    for preset in Preset::ALL {
        if only.as_deref().is_some_and(|o| o != preset.name()) {
            continue;
        }
        let config = SimConfig { preset, seed: 11, frames, ..Default::default() };
        let lidar_height = config.lidar_mount.position_m[2];
        let mut sim = SimSource::new(config).unwrap();
        let g = sim.geometry().clone();
        let rfl = sim.radar_extrinsic().inverse() * sim.lidar_extrinsic();
        let mut params = LabelParams::default();
        params.patchwork.sensor_height = lidar_height;
        params.ego_box = radar_ogm::labels::EgoBox { min_m: [-6.0, -1.1, -3.0], max_m: [0.05, 1.1, 3.0] };
        if std::env::var("RADAR_OGM_SIM_SEQUENTIAL").is_ok() {
            params.patchwork_mode = radar_ogm::patchwork::PatchworkMode::Sequential;
        }
        let fov = FieldOfView::new(&g, &params.fov);
        let ego = params.ego_box.clone();
        let band = params.height.clone();
        let mut labeler = Labeler::new(params, g.clone()).unwrap();
        labeler.set_radar_from_lidar(rfl);
        let mask = ValidMask::from_geometry(&g);
        let r = g.range_bins();
        let mut truth = Vec::new();
        let mut causes: BTreeMap<String, usize> = BTreeMap::new();
        let (mut cols, mut bad) = (0usize, 0usize);
        for k in 0..frames {
            let (points, pt) = sim.lidar_at(k).unwrap();
            first_return_from_truth_where(points, pt, &rfl, &g, |q| fov.contains(q) && !ego.contains(q), &mut truth);
            let cloud = PointCloud::new(points.to_vec()).unwrap();
            let lab = labeler.label_sweep(&cloud).unwrap();
            let ours = lab.first_return.bins().to_vec();
            let plane = lab.plane.plane;
            let gm = labeler.products().ground_mask.clone();
            if let Ok(dir) = std::env::var("DIAG_DUMP") {
                let n = points.len();
                let pts = ndarray::Array2::from_shape_fn((n, 4), |(i, j)| points[i][j]);
                ndarray_npy::write_npy(format!("{dir}/{}_{k}_points.npy", preset.name()), &pts).unwrap();
                let info = ndarray::Array2::from_shape_fn((n, 4), |(i, j)| match j {
                    0 => gm[i] as u8 as f32,
                    1 => pt[i].kind as u8 as f32,
                    2 => pt[i].class.map_or(-1.0, |c| c as u8 as f32),
                    _ => pt[i].height_above_road_m,
                });
                ndarray_npy::write_npy(format!("{dir}/{}_{k}_info.npy", preset.name()), &info).unwrap();
            }
            // per point: radar frame, bin, pipeline obstacle?, truth obstacle?
            let mut q3 = Vec::new();
            spatial::to_radar_frame(points, 0..points.len(), &rfl, &mut q3);
            struct P {
                bin: Option<(usize, usize)>,
                ours: bool,
                tru: bool,
                cropped: bool,
                h_plane: f64,
            }
            let info: Vec<P> = (0..points.len())
                .map(|i| {
                    let q = q3[i];
                    let cropped = !(fov.contains(&q) && !ego.contains(&q));
                    let h_plane = plane.height_of(&q);
                    let ours = !gm[i] && !cropped && h_plane >= band.min_m && h_plane <= band.max_m;
                    let t = &pt[i];
                    let tru = t.kind == HitKind::Object
                        && t.class != Some(ObjectClass::Kerb)
                        && t.height_above_road_m >= 0.1
                        && t.height_above_road_m <= 2.5
                        && !cropped;
                    P { bin: g.nearest_bin_of_point(q[0] as f64, q[1] as f64, q[2] as f64), ours, tru, cropped, h_plane }
                })
                .collect();
            for (a, &t) in truth.iter().enumerate() {
                if !mask.column_is_valid(a) {
                    continue;
                }
                cols += 1;
                let o = ours[a];
                let ok = if t == r || o == r { t == o } else { t.abs_diff(o) <= 1 };
                if ok {
                    continue;
                }
                bad += 1;
                let cause;
                if o < t {
                    // ours nearer: our nearest evidence point(s) in this column that are not truth obstacles
                    let lim = if t == r { r } else { t - 1 };
                    let cand = (0..points.len())
                        .filter(|&i| info[i].ours && matches!(info[i].bin, Some((rb, ab)) if ab == a && rb < lim))
                        .min_by_key(|&i| info[i].bin.unwrap().0)
                        .unwrap();
                    let tt = &pt[cand];
                    let p = &info[cand];
                    cause = if info[cand].tru {
                        "e:ours-near-but-truth-obstacle".to_string()
                    } else {
                        match tt.kind {
                            HitKind::EgoBody => "c:egobody-kept".into(),
                            HitKind::Ground => format!(
                                "d:ground-as-obstacle(htrue {:.2}, hplane {:.2})",
                                (tt.height_above_road_m * 10.0).round() / 10.0,
                                (p.h_plane * 10.0).round() / 10.0
                            ),
                            HitKind::Object if tt.class == Some(ObjectClass::Kerb) => "d:kerb-as-obstacle".into(),
                            HitKind::Object => format!(
                                "b:object-{:?}-htrue{}-hplane-in-band",
                                tt.class.unwrap(),
                                if tt.height_above_road_m < 0.1 { "<0.1" } else { ">2.5" }
                            ),
                        }
                    };
                    if verbose {
                        let q = q3[cand];
                        println!(
                            "  f{k} a{a} t{t} o{o} {cause} q=({:.2},{:.2},{:.2}) htrue {:.3} hplane {:.3} plane {:?}",
                            q[0], q[1], q[2], tt.height_above_road_m, p.h_plane, plane
                        );
                    }
                } else {
                    let lim = if o == r { r } else { o - 1 };
                    let cand = (0..points.len())
                        .filter(|&i| info[i].tru && matches!(info[i].bin, Some((rb, ab)) if ab == a && rb < lim))
                        .min_by_key(|&i| info[i].bin.unwrap().0)
                        .unwrap();
                    let tt = &pt[cand];
                    let p = &info[cand];
                    cause = if p.cropped {
                        "c:truth-point-cropped-by-fov/ego".into()
                    } else if gm[cand] {
                        format!("a:object-{:?}-as-ground", tt.class.unwrap())
                    } else if p.h_plane < band.min_m || p.h_plane > band.max_m {
                        format!(
                            "b:object-{:?}-hplane-{}",
                            tt.class.unwrap(),
                            if p.h_plane < band.min_m { "<0.1" } else { ">2.5" }
                        )
                    } else {
                        "e:other".into()
                    };
                    if verbose {
                        let q = q3[cand];
                        println!(
                            "  f{k} a{a} t{t} o{o} {cause} q=({:.2},{:.2},{:.2}) htrue {:.3} hplane {:.3} plane {:?}",
                            q[0], q[1], q[2], tt.height_above_road_m, p.h_plane, plane
                        );
                    }
                }
                *causes.entry(cause).or_default() += 1;
            }
        }
        println!(
            "{:16} {frames} frames: {:.2} % agree, {bad} bad of {cols}",
            preset.name(),
            100.0 * (1.0 - bad as f64 / cols as f64)
        );
        for (c, n) in &causes {
            println!("    {n:5}  {c}");
        }
    }
}
