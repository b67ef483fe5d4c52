//! `SimSource` end to end: frames, timestamps, odometry, truth access, determinism, errors.

use radar_ogm::source::{FrameSource, RadarData};
use radar_ogm_sim::scatterer::ScattererKind;
use radar_ogm_sim::scene::Preset;
use radar_ogm_sim::{RadarLevel, SimConfig, SimError, SimSource};

fn config(preset: Preset, frames: usize) -> SimConfig {
    SimConfig { preset, frames, seed: 3, ..SimConfig::default() }
}

#[test]
fn yields_cubes_lidar_and_odometry_for_every_preset() {
    for preset in Preset::ALL {
        let t0 = std::time::Instant::now();
        let frames = if preset == Preset::UrbanCanyon { 2 } else { 1 };
        let mut src = SimSource::new(config(preset, frames)).unwrap();
        let (r, d, a) = src.geometry().cube_shape();
        let f0 = src.next_frame().unwrap().unwrap();
        let kinds = |k: ScattererKind| src.last_scatterers().iter().filter(|s| s.kind == k).count();
        eprintln!(
            "{:18} objects {:5} scatterers {:6} (static {} veg {} ground {} actor {} ghost {}) lidar {} in {:.2?}",
            preset.name(),
            src.scene().objects.len(),
            src.last_scatterers().len(),
            kinds(ScattererKind::Static),
            kinds(ScattererKind::Vegetation),
            kinds(ScattererKind::Ground),
            kinds(ScattererKind::Actor),
            kinds(ScattererKind::Ghost),
            f0.lidar.as_ref().map(|l| l.cloud.len()).unwrap_or(0),
            t0.elapsed()
        );
        match &f0.radar {
            RadarData::Cube(c) => assert_eq!(c.dim(), (r, d, a)),
            RadarData::Adc(_) => panic!("cube level is the default"),
        }
        let lidar = f0.lidar.as_ref().unwrap();
        assert_eq!(src.last_lidar_truth().unwrap().len(), lidar.cloud.len());
        assert!(lidar.timestamp > f0.timestamp, "LiDAR and radar timestamps differ");
        let last = if frames == 2 {
            let f1 = src.next_frame().unwrap().unwrap();
            assert!((f1.timestamp - f0.timestamp - 0.1).abs() < 1e-12);
            f1.timestamp
        } else {
            f0.timestamp
        };
        assert!(src.next_frame().unwrap().is_none());
        let odo = src.odometry();
        assert!(odo.contains(last) && odo.contains(lidar.timestamp));
        assert!((odo.times()[1] - odo.times()[0] - 0.01).abs() < 1e-12, "odometry at 100 Hz");
        assert!(src.last_scatterers().iter().any(|s| s.kind == ScattererKind::Ground));
    }
}

#[test]
fn adc_level_yields_adc_frames() {
    let mut c = config(Preset::ParkingLot, 1);
    c.radar_level = RadarLevel::Adc;
    c.lidar.enabled = false;
    let mut src = SimSource::new(c).unwrap();
    let f = src.next_frame().unwrap().unwrap();
    assert!(matches!(f.radar, RadarData::Adc(_)));
    assert!(f.lidar.is_none() && src.last_lidar_truth().is_none());
}

#[test]
fn bad_configs_are_typed_errors() {
    let mut c = config(Preset::UrbanCanyon, 1);
    c.geometry = "hexagonal".into();
    assert!(matches!(SimSource::new(c), Err(SimError::InvalidParams { field, .. }) if field == "geometry"));
    let mut c = config(Preset::UrbanCanyon, 1);
    c.frames = 0;
    assert!(matches!(SimSource::new(c), Err(SimError::InvalidParams { field, .. }) if field == "frames"));
    let mut c = config(Preset::UrbanCanyon, 1);
    c.geometry = "radelft".into();
    c.ego.max_speed_mps = 40.0;
    assert!(matches!(SimSource::new(c), Err(SimError::SpeedBeyondDoppler { .. })));
    let mut c = config(Preset::UrbanCanyon, 1);
    c.scene.object_density = 0.0;
    c.scene.actor_density = 0.0;
    assert!(matches!(SimSource::new(c), Err(SimError::EmptyScene { .. })));
    let mut c = config(Preset::UrbanCanyon, 1);
    c.lidar.columns = 0;
    assert!(matches!(SimSource::new(c), Err(SimError::InvalidParams { field, .. }) if field == "lidar.columns"));
    let mut c = config(Preset::UrbanCanyon, 1);
    c.radar_mount.position_m[2] = -1.0;
    assert!(matches!(SimSource::new(c), Err(SimError::InvalidParams { .. })));
    let json = r#"{"geometry": "compact", "preset": "open-road", "frames": 3, "bogus": 1}"#;
    assert!(serde_json::from_str::<SimConfig>(json).is_err());
    let ok: SimConfig = serde_json::from_str(r#"{"geometry": "compact", "preset": "open-road", "frames": 3}"#).unwrap();
    assert_eq!(ok.preset, Preset::OpenRoad);
}

/// RaDelft's open scene vs its urban scene: over two seeds × five frames spread over 16 s of
/// driving, the open road must have clearly more no-hit columns and longer first returns than
/// the urban canyon (label rule on the LiDAR truth). Single frames vary: a guard-rail run, a
/// bend or a car close ahead shortens the open road's first returns, and since routes start
/// at a random phase of their first straight (issue 11) the first frames of a scene are often
/// in a bend, so the frames are spread along the scene rather than taken at its start. Whole
/// scenes (`radar-ogm baselines`, seed 0): open-road no-hit 49–54 %, urban canyon 4–6 %.
#[test]
fn open_road_has_more_no_hit_and_longer_first_returns_than_urban() {
    use radar_ogm_sim::realism::first_return_from_truth;
    let src_limit = {
        let g = SimSource::new(config(Preset::OpenRoad, 1)).unwrap().geometry().clone();
        g.range_of(g.range_bins() - 1)
    };
    let stats = |preset: Preset| {
        let (mut no_hit, mut valid, mut ranges) = (0usize, 0usize, Vec::new());
        for seed in [0, 5] {
            let mut c = config(preset, 161);
            c.seed = seed;
            let mut src = SimSource::new(c).unwrap();
            let geometry = src.geometry().clone();
            let to_radar = src.radar_extrinsic().inverse() * src.lidar_extrinsic();
            let mut fr = Vec::new();
            for k in [0, 40, 80, 120, 160] {
                let (points, truth) = src.lidar_at(k).unwrap();
                first_return_from_truth(points, truth, &to_radar, &geometry, &mut fr);
                for (a, &rb) in fr.iter().enumerate() {
                    if geometry.column_is_valid(a) {
                        valid += 1;
                        if rb == geometry.range_bins() {
                            no_hit += 1;
                        } else {
                            ranges.push(geometry.range_of(rb));
                        }
                    }
                }
            }
        }
        ranges.sort_by(|a, b| a.total_cmp(b));
        let median = if ranges.is_empty() { f64::INFINITY } else { ranges[ranges.len() / 2] };
        // Mean first return over all valid columns, no-hit at the range limit (what the
        // first-return MAE of a column-blind predictor sees).
        let limit = src_limit;
        let mean = (ranges.iter().sum::<f64>() + no_hit as f64 * limit) / valid as f64;
        (no_hit as f64 / valid as f64, median, mean)
    };
    let (open_nh, open_med, open_mean) = stats(Preset::OpenRoad);
    let (urban_nh, urban_med, urban_mean) = stats(Preset::UrbanCanyon);
    eprintln!(
        "no-hit open {open_nh:.3} urban {urban_nh:.3}; median hit first return open {open_med:.1} m urban \
         {urban_med:.1} m; mean with no-hit at the limit open {open_mean:.1} m urban {urban_mean:.1} m"
    );
    assert!(open_nh > urban_nh + 0.3, "no-hit share: open {open_nh:.2} vs urban {urban_nh:.2}");
    // The open road's sparse far structure (issue 11) sits at 4–40 m, so its few hits are not
    // much farther than the canyon's; counting no-hit columns at the range limit it is far
    // more open.
    assert!(open_med > urban_med, "median hit first return: open {open_med:.1} m vs urban {urban_med:.1} m");
    assert!(open_mean > 1.5 * urban_mean, "mean first return: open {open_mean:.1} m vs urban {urban_mean:.1} m");
}

/// Whether any footprint corner of a moving object lies inside the ego's body box (vehicle
/// frame x −1 … bumper, y ±0.95 m) at any of the trajectory's samples.
fn actors_inside_the_ego(src: &SimSource) -> Vec<(u32, f64)> {
    use radar_ogm_sim::scene::Shape;
    let bumper = src.config().radar_mount.position_m[0];
    let traj = src.trajectory();
    let scene = src.scene();
    let mut hits = Vec::new();
    for o in scene.objects.iter().filter(|o| o.is_moving()) {
        for (t, pose) in traj.times().iter().zip(traj.poses()).step_by(5) {
            let st = o.state_at(*t, &scene.terrain);
            let (oc, os) = (st.yaw.cos(), st.yaw.sin());
            let inv = pose.inverse();
            let inside = o.parts.iter().any(|p| {
                let Shape::Box { centre, half, yaw } = p.shape else { return false };
                let (sn, c) = yaw.sin_cos();
                [(-1.0, -1.0), (-1.0, 1.0), (1.0, 1.0), (1.0, -1.0), (1.0, 0.0), (-1.0, 0.0)].iter().any(|&(u, v)| {
                    let (x, y) = (u * half[0], v * half[1]);
                    let q = [centre[0] + c * x - sn * y, centre[1] + sn * x + c * y];
                    let w = nalgebra::Point3::new(
                        st.position[0] + oc * q[0] - os * q[1],
                        st.position[1] + os * q[0] + oc * q[1],
                        pose.translation.z,
                    );
                    let v = inv * w;
                    (-1.0..=bumper).contains(&v.x) && (-0.95..=0.95).contains(&v.y)
                })
            });
            if inside {
                hits.push((o.id, *t));
                break;
            }
        }
    }
    hits
}

/// Road users yield to the ego: no car, cyclist or pedestrian drives through its body. Seed 11
/// junction-traffic (50 frames, before the ego stopped at junctions) is the case that found
/// it: a crossing car passed through the ego's bonnet at frames 47–49, and its LiDAR sweep
/// showed a car 1.2 m ahead across the whole field of view (labels vs truth fell to 96.9 %).
/// With the yield pass switched off, this test fails on junction-traffic seed 1 (two crossing
/// cars inside the ego at 6.1 s and 6.3 s).
#[test]
fn road_users_never_drive_through_the_ego() {
    for (preset, seed, frames) in [
        (Preset::JunctionTraffic, 11, 50),
        (Preset::JunctionTraffic, 0, 100),
        (Preset::JunctionTraffic, 1, 100),
        (Preset::Mixed, 0, 100),
        (Preset::UrbanCanyon, 2, 100),
        (Preset::CampusCyclists, 2, 100),
    ] {
        let src = SimSource::new(SimConfig { preset, seed, frames, ..SimConfig::default() }).unwrap();
        let hits = actors_inside_the_ego(&src);
        assert!(hits.is_empty(), "{} seed {seed}: objects inside the ego (id, time s): {hits:?}", preset.name());
    }
}

/// At a junction with a stop line the ego halts with its bumper at the line, stands still for
/// the drawn wait, then drives on.
#[test]
fn ego_stops_at_junction_stop_lines() {
    let mut checked = 0;
    for seed in 0..6 {
        let src =
            SimSource::new(SimConfig { preset: Preset::JunctionTraffic, seed, frames: 100, ..SimConfig::default() })
                .unwrap();
        let traj = src.trajectory();
        let (times, arc) = (traj.times(), traj.arc_lengths());
        let front = src.config().radar_mount.position_m[0] + 0.05;
        for &(line, wait) in &src.scene().ego_stops {
            // Samples whose bumper stands within 0.5 m before the line.
            let at: Vec<usize> =
                (1..arc.len()).filter(|&i| (arc[i] + front - line).abs() < 0.5 && arc[i] == arc[i - 1]).collect();
            let (Some(&first), Some(&last)) = (at.first(), at.last()) else { continue };
            if last + 1 >= arc.len() {
                continue; // the drive ends during the wait
            }
            let stood = times[last] - times[first - 1];
            assert!((stood - wait).abs() < 0.05, "seed {seed}: stood {stood:.2} s at the line, wait {wait:.2} s");
            assert!(arc[last + 1] > arc[last], "seed {seed}: the ego drives on after the wait");
            checked += 1;
        }
    }
    assert!(checked > 0, "no stop inside the driven stretch of seeds 0..6");
}
