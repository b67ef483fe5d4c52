//! World-side tests: ray casting against the brute-force reference, the LiDAR beam model,
//! ground points on the road surface, determinism and typed errors for bad configurations.

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use radar_ogm_sim::ego::{EgoParams, EgoTrajectory};
use radar_ogm_sim::extract::{ExtractParams, Extractor};
use radar_ogm_sim::lidar::{BeamModel, EgoBody, HitKind, Lidar, LidarParams, BEAMS};
use radar_ogm_sim::raycast::HitTarget;
use radar_ogm_sim::scene::presets::{generate, SceneParams};
use radar_ogm_sim::scene::{Preset, Ray};
use radar_ogm_sim::SimError;

fn params(len: f64) -> SceneParams {
    SceneParams { route_length_m: len, ..SceneParams::default() }
}

#[test]
fn grid_cast_agrees_with_brute_force_on_random_rays() {
    for preset in [Preset::UrbanCanyon, Preset::SuburbanTrees, Preset::JunctionTraffic] {
        let scene = generate(preset, 11, &params(300.0)).unwrap();
        let snap = scene.snapshot(2.0);
        let caster = snap.caster(&scene.terrain);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut hits = 0;
        for i in 0..3000 {
            let s = rng.gen_range(0.0..scene.ego_route.length());
            let p = scene.ego_route.at(s);
            let z = scene.terrain.height(p.position[0], p.position[1]) + rng.gen_range(0.3..3.0);
            let origin =
                Point3::new(p.position[0] + rng.gen_range(-2.0..2.0), p.position[1] + rng.gen_range(-2.0..2.0), z);
            let el: f64 = rng.gen_range(-0.5..0.3);
            let az: f64 = rng.gen_range(-3.2..3.2);
            let dir = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
            let ray = Ray { origin, direction: dir };
            // Half the rays with a pass-through filter, as the LiDAR uses.
            let filter = |prim: &radar_ogm_sim::raycast::PlacedPrim, _t: f64| i % 2 == 0 || prim.object % 3 != 0;
            let a = caster.cast(&ray, 120.0, filter);
            let b = caster.cast_brute_force(&ray, 120.0, filter);
            match (a, b) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    hits += 1;
                    assert!((a.t - b.t).abs() < 1e-9, "ray {i}: grid t {} vs brute {}", a.t, b.t);
                    if a.target != b.target {
                        // Only ties (coincident surfaces) may differ.
                        assert!((a.t - b.t).abs() < 1e-12, "ray {i}: targets {:?} vs {:?}", a.target, b.target);
                    }
                }
                (a, b) => panic!("ray {i}: grid {a:?} vs brute {b:?}"),
            }
        }
        assert!(hits > 1500, "{preset:?}: only {hits} hits of 3000 rays");
    }
}

#[test]
fn terrain_intersection_lies_on_the_surface() {
    let scene = generate(Preset::SuburbanTrees, 3, &params(300.0)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut n = 0;
    for _ in 0..2000 {
        let origin = Point3::new(rng.gen_range(-100.0..100.0), rng.gen_range(-100.0..100.0), 0.0);
        let origin =
            Point3::new(origin.x, origin.y, scene.terrain.height(origin.x, origin.y) + rng.gen_range(0.5..2.5));
        let el: f64 = rng.gen_range(-0.6..-0.005);
        let az: f64 = rng.gen_range(-3.2..3.2);
        let ray = Ray { origin, direction: Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin()) };
        if let Some(t) = scene.terrain.intersect(&ray, 300.0) {
            let p = ray.at(t);
            assert!((p.z - scene.terrain.height(p.x, p.y)).abs() < 2e-3);
            // No earlier crossing: sample the ray densely before t.
            let mut k = 0.0;
            while k < t - 0.05 {
                let q = ray.at(k);
                assert!(q.z > scene.terrain.height(q.x, q.y) - 1e-9, "ray dips below the surface before the hit");
                k += 0.05;
            }
            n += 1;
        }
    }
    assert!(n > 1500);
}

fn lidar(dropouts: bool, noise: f64) -> Lidar {
    let p = LidarParams { dropouts, range_noise_m: noise, ..LidarParams::default() };
    let ext = nalgebra::Vector3::new(1.3, 0.0, 1.85);
    Lidar::new(p, BeamModel::ruby_plus(), EgoBody::rig(&ext)).unwrap()
}

fn mount(p: [f64; 3], yaw_deg: f64) -> nalgebra::Isometry3<f64> {
    nalgebra::Isometry3::new(Vector3::new(p[0], p[1], p[2]), Vector3::new(0.0, 0.0, yaw_deg.to_radians()))
}

fn lidar_extrinsic() -> nalgebra::Isometry3<f64> {
    mount([1.3, 0.0, 1.85], 7.0)
}

#[test]
fn beam_table_matches_the_ruby_plus_model() {
    let b = BeamModel::ruby_plus();
    assert_eq!(b.elevations_deg.len(), BEAMS);
    assert_eq!(b.elevations_deg[0], 15.0);
    assert_eq!(*b.elevations_deg.last().unwrap(), -25.0);
    assert!(b.elevations_deg.windows(2).all(|w| w[0] > w[1]), "strictly descending");
    let finest = b.elevations_deg.windows(2).map(|w| w[0] - w[1]).fold(f64::INFINITY, f64::min);
    assert!((finest - 0.1).abs() < 1e-9);
    // Dense near the horizon: more than half of the beams within −5°…+2°.
    assert!(b.elevations_deg.iter().filter(|&&e| (-5.0..=2.0).contains(&e)).count() > 64);
}

#[test]
fn sweep_point_count_and_vertical_histogram_match_the_beam_model() {
    // The open road without its static objects (no far structure, no roadside objects): what
    // the beams see is then the road, the sky and the actors.
    let scene = generate(Preset::OpenRoad, 2, &SceneParams { object_density: 0.0, ..params(400.0) }).unwrap();
    let snap = scene.snapshot(0.0);
    let pose = radar_ogm_sim::ego::pose_on_route(&scene.ego_route, &scene.terrain, 30.0);
    let mut l = lidar(false, 0.0);
    assert_eq!(l.rays_per_sweep(), 128 * 1800);
    l.sweep(&snap.caster(&scene.terrain), &pose, &lidar_extrinsic(), 1);
    let pts = l.points();
    let truth = l.truth();
    assert_eq!(pts.len(), truth.len());
    assert!(pts.len() <= 128 * 1800);
    let beams = BeamModel::ruby_plus();
    let mut per_beam = [0usize; BEAMS];
    for (p, t) in pts.iter().zip(truth) {
        let el = (p[2] as f64).atan2((p[0] as f64).hypot(p[1] as f64)).to_degrees();
        assert!((el - beams.elevations_deg[t.beam as usize]).abs() < 1e-3, "point elevation {el} vs beam {}", t.beam);
        let az = (p[1] as f64).atan2(p[0] as f64).to_degrees();
        let expect = t.column as f64 * 0.2 + beams.azimuth_offsets_deg[t.beam as usize];
        let d = ((az - expect + 540.0) % 360.0) - 180.0;
        assert!(d.abs() < 1e-3, "azimuth {az} vs column {}", t.column);
        per_beam[t.beam as usize] += 1;
    }
    for (b, &n) in per_beam.iter().enumerate() {
        assert!(n <= 1800);
        let el = beams.elevations_deg[b];
        // Beams between −6° and −20° hit the ground all around except where the radar mount
        // bracket (26° of azimuth = 130 columns) blocks them.
        if (-20.0..=-6.0).contains(&el) {
            assert!((1800 - 140..=1800).contains(&n), "beam {b} ({el}°): {n} points");
        }
        // Upward beams on an empty open road see (almost) only sky.
        if el >= 10.0 {
            assert!(n < 200, "beam {b} ({el}°): {n} points");
        }
    }
    // Ego-body returns exist (roof and mount) and lie in the mount sector for mid beams.
    assert!(truth.iter().any(|t| t.kind == HitKind::EgoBody));
}

#[test]
fn ground_points_lie_on_the_road_surface() {
    let scene = generate(Preset::SuburbanTrees, 4, &params(400.0)).unwrap();
    let snap = scene.snapshot(1.0);
    let pose = radar_ogm_sim::ego::pose_on_route(&scene.ego_route, &scene.terrain, 60.0);
    let mut l = lidar(true, 0.0);
    let ext = lidar_extrinsic();
    l.sweep(&snap.caster(&scene.terrain), &pose, &ext, 7);
    let world_from_lidar = pose * ext;
    let mut ground = 0;
    let mut objects = 0;
    for (p, t) in l.points().iter().zip(l.truth()) {
        let w = world_from_lidar * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        let h = scene.terrain.height(w.x, w.y);
        match t.kind {
            HitKind::Ground => {
                ground += 1;
                assert!((w.z - h).abs() < 3e-3, "ground point {:.3} m off the surface", w.z - h);
                assert!(t.height_above_road_m.abs() < 3e-3);
            }
            HitKind::Object => {
                objects += 1;
                // The point is stored in f32 (≈ 1 µm off the true hit); where that crosses the
                // end of a speed hump (a step in the height field) the surface height under it
                // jumps, so the step is allowed for there.
                let step = [(1e-5, 0.0), (-1e-5, 0.0), (0.0, 1e-5), (0.0, -1e-5)]
                    .iter()
                    .map(|&(dx, dy)| (scene.terrain.height(w.x + dx, w.y + dy) - h).abs())
                    .fold(0.0, f64::max);
                assert!((t.height_above_road_m as f64 - (w.z - h)).abs() < 1e-3 + step);
                assert!(t.class.is_some() && (t.object_id as usize) < scene.objects.len());
            }
            HitKind::EgoBody => {}
        }
    }
    assert!(ground > 15_000 && objects > 1000, "ground {ground}, objects {objects}");
    // The ground is not one plane: heights along the route vary by more than 0.2 m.
    let hs: Vec<f64> = (0..40)
        .map(|k| {
            let p = scene.ego_route.at(k as f64 * 10.0).position;
            scene.terrain.height(p[0], p[1])
        })
        .collect();
    let span = hs.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - hs.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(span > 0.2, "terrain height span along the route {span}");
}

#[test]
fn same_seed_same_bytes_different_seed_different_scene() {
    let run = |seed: u64| {
        let scene = generate(Preset::Mixed, seed, &params(300.0)).unwrap();
        let traj = EgoTrajectory::simulate(
            &scene.ego_route,
            &scene.terrain,
            scene.ego_cruise_mps,
            &EgoParams::default(),
            100.0,
            3.0,
            0.0,
        )
        .unwrap();
        let t = 1.05;
        let ego = traj.state_at(t);
        let snap = scene.snapshot(t);
        let mut l = lidar(true, 0.015);
        l.sweep(&snap.caster(&scene.terrain), &ego.pose, &lidar_extrinsic(), seed);
        let mut ex = Extractor::new(&scene, ExtractParams::default()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut sc = Vec::new();
        let radar_ext = mount([3.7, 0.0, 0.8], 0.0);
        ex.extract(&scene, &snap, &ego, &radar_ext, &mut rng, &mut sc);
        let mut bytes = Vec::new();
        for p in l.points() {
            for v in p {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
        for s in &sc {
            for v in [
                s.position.x,
                s.position.y,
                s.position.z,
                s.velocity.x,
                s.velocity.y,
                s.velocity.z,
                s.rcs_m2,
                s.phase_rad,
            ] {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
        (bytes, scene.objects.len(), sc.len())
    };
    let a = run(42);
    let b = run(42);
    assert!(a.2 > 100, "only {} scatterers", a.2);
    assert_eq!(a.0, b.0, "same seed must give identical bytes");
    let c = run(43);
    assert_ne!(a.0, c.0);
    assert_ne!(a.1, c.1, "different seeds should give different object counts");
}

#[test]
fn bad_scene_and_ego_parameters_are_typed_errors() {
    let bad = SceneParams { object_density: -1.0, ..SceneParams::default() };
    assert!(
        matches!(generate(Preset::UrbanCanyon, 0, &bad), Err(SimError::InvalidParams { field, .. }) if field == "scene.object_density")
    );
    let empty = SceneParams { object_density: 0.0, actor_density: 0.0, ..SceneParams::default() };
    assert!(matches!(generate(Preset::OpenRoad, 0, &empty), Err(SimError::EmptyScene { .. })));
    assert!(matches!(Preset::from_name("moon-base"), Err(SimError::InvalidParams { .. })));
    assert!(matches!(Preset::from_scene_number(8), Err(SimError::InvalidParams { .. })));
    let scene = generate(Preset::UrbanCanyon, 0, &params(200.0)).unwrap();
    let ego = EgoParams { max_accel_mps2: -1.0, ..EgoParams::default() };
    assert!(matches!(
        EgoTrajectory::simulate(&scene.ego_route, &scene.terrain, 8.0, &ego, 100.0, 2.0, 0.0),
        Err(SimError::InvalidParams { field, .. }) if field == "ego.max_accel_mps2"
    ));
    // A route too short for the drive.
    assert!(matches!(
        EgoTrajectory::simulate(&scene.ego_route, &scene.terrain, 8.0, &EgoParams::default(), 100.0, 200.0, 0.0),
        Err(SimError::InvalidParams { field, .. }) if field == "scene.route_length_m"
    ));
    let lp = LidarParams { max_range_m: -5.0, ..LidarParams::default() };
    assert!(matches!(
        Lidar::new(lp, BeamModel::ruby_plus(), EgoBody { shapes: vec![] }),
        Err(SimError::InvalidParams { .. })
    ));
}

#[test]
fn scene_numbers_and_split_follow_radelft() {
    use radar_ogm_sim::scene::presets::Split;
    let splits: Vec<Split> = (1..=7).map(|n| Preset::from_scene_number(n).unwrap().split()).collect();
    assert_eq!(splits[1], Split::Validation);
    assert_eq!(splits[5], Split::Test);
    assert_eq!(splits.iter().filter(|s| **s == Split::Train).count(), 5);
    for p in Preset::ALL {
        assert_eq!(Preset::from_name(p.name()).unwrap(), p);
        assert_eq!(Preset::from_scene_number(p.scene_number()).unwrap(), p);
    }
    let _ = HitTarget::Ground;
}

/// World points on the low outline of a static object's parts (boxes every ≤ 0.5 m, cylinder
/// and sphere rims), skipping parts that start above 2.5 m (crowns, sign plates).
fn low_outline(o: &radar_ogm_sim::scene::Object) -> Vec<[f64; 2]> {
    use radar_ogm_sim::scene::{Motion, Shape};
    let Motion::Static { position, yaw } = o.motion else { return Vec::new() };
    let (sy, cy) = yaw.sin_cos();
    let world = |x: f64, y: f64| [position[0] + cy * x - sy * y, position[1] + sy * x + cy * y];
    let mut out = Vec::new();
    for part in &o.parts {
        match part.shape {
            Shape::Box { centre, half, yaw: py } if centre[2] - half[2] <= 2.5 => {
                let (sp, cp) = py.sin_cos();
                let n = |l: f64| (4.0 * l).ceil().max(1.0) as usize;
                for (nu, nv) in [(n(half[0]), 1), (1, n(half[1]))] {
                    for i in 0..=nu {
                        for j in 0..=nv {
                            let u = -half[0] + 2.0 * half[0] * i as f64 / nu as f64;
                            let v = -half[1] + 2.0 * half[1] * j as f64 / nv as f64;
                            out.push(world(centre[0] + cp * u - sp * v, centre[1] + sp * u + cp * v));
                        }
                    }
                }
            }
            Shape::Cylinder { centre, radius, z0, .. } if z0 <= 2.5 => {
                for d in [[radius, 0.0], [0.0, radius], [-radius, 0.0], [0.0, -radius]] {
                    out.push(world(centre[0] + d[0], centre[1] + d[1]));
                }
            }
            Shape::Sphere { centre, radius } if centre[2] - radius <= 2.5 => {
                for d in [[radius, 0.0], [0.0, radius], [-radius, 0.0], [0.0, -radius]] {
                    out.push(world(centre[0] + d[0], centre[1] + d[1]));
                }
            }
            _ => {}
        }
    }
    out
}

#[test]
fn nothing_static_stands_in_the_middle_of_the_road() {
    // Objects are placed by lateral offset from the centreline; on the inside of a bend sharper
    // than the offset they used to land across the road (suburban seed 3: a tree 0.8 m from the
    // centreline, kerbs at 1.8 m). Every half-width is ≥ 2.5 m and an object may reach 0.5 m onto
    // the carriageway's edge, so nothing low comes within 2 m of the centreline.
    let mut checked = 0;
    for preset in Preset::ALL {
        for seed in 0..4 {
            let scene = generate(preset, seed, &params(1000.0)).unwrap();
            let centre = &scene.roads[0].centreline;
            for o in &scene.objects {
                for p in low_outline(o) {
                    checked += 1;
                    let d = centre.distance_to(p);
                    assert!(
                        d >= 2.0,
                        "{} seed {seed}: {:?} #{} reaches {d:.2} m from the road's centreline at {p:?}",
                        preset.name(),
                        o.class,
                        o.id
                    );
                }
            }
        }
    }
    assert!(checked > 100_000, "only {checked} outline points checked");
}

/// For each static building of one scene: how far its face nearest the main road's centreline
/// (`roads[0]`, sampled every 0.25 m) stands from it, m — the distance from the box centre to its
/// nearest centreline point less the box's half extent in that direction (its support), so that
/// a straight block beside a bend is measured at its face, not at a corner the bend swings by.
fn building_clearances(preset: Preset, seed: u64) -> Vec<f64> {
    use radar_ogm_sim::scene::{Motion, ObjectClass, Shape};
    let scene = generate(preset, seed, &params(400.0)).unwrap();
    let centre = &scene.roads[0].centreline;
    let samples: Vec<[f64; 2]> =
        (0..=(centre.length() / 0.25) as usize).map(|i| centre.at(i as f64 * 0.25).position).collect();
    let mut out = Vec::new();
    for o in scene.objects.iter().filter(|o| o.class == ObjectClass::Building) {
        let Motion::Static { position, yaw } = o.motion else { continue };
        for part in &o.parts {
            let Shape::Box { centre: c, half, yaw: part_yaw } = part.shape else { continue };
            let (ys, yc) = yaw.sin_cos();
            let mid = [position[0] + c[0] * yc - c[1] * ys, position[1] + c[0] * ys + c[1] * yc];
            let (d, q) = samples
                .iter()
                .map(|q| ((mid[0] - q[0]).hypot(mid[1] - q[1]), *q))
                .fold((f64::INFINITY, [0.0, 0.0]), |a, b| if b.0 < a.0 { b } else { a });
            let u = [(q[0] - mid[0]) / d, (q[1] - mid[1]) / d];
            let (s, k) = (yaw + part_yaw).sin_cos();
            let support = (u[0] * k + u[1] * s).abs() * half[0] + (-u[0] * s + u[1] * k).abs() * half[1];
            out.push(d - support);
        }
    }
    out
}

/// Junction-traffic (issue 11, 2026-12-24) has detached buildings set back 6–26 m from the
/// sidewalk on every side, and corner buildings at the cross roads that follow the street's
/// setback, so no building stands near the street it lines: a street building's face is at
/// least the narrowest kerb line (3.0 m half-width + 2.2 m parking lane) + 2.5 m sidewalk +
/// 5.05 m (0.3 × 3.5 m + 6 m − the 2 m recess) = 12.75 m from the centreline, a corner building
/// ≥ 15.75 m; 11 m leaves room for faces a bend turns slightly. Measured: 15.9–19.8 m on seeds
/// 0–3; the earlier layout (setbacks from 1 m, every corner at 3.5 m) failed here with a face
/// 7.17 m from the centreline on seed 0. The urban canyon, built close (8.5–10.1 m), is the control.
#[test]
fn junction_traffic_buildings_stand_back_from_the_street() {
    for seed in 0..4 {
        let near = building_clearances(Preset::JunctionTraffic, seed);
        assert!(near.len() > 10, "seed {seed}: only {} buildings", near.len());
        let min = near.iter().cloned().fold(f64::INFINITY, f64::min);
        eprintln!("junction-traffic seed {seed}: {} buildings, nearest face {min:.2} m", near.len());
        assert!(min > 11.0, "seed {seed}: a building face {min:.2} m from the centreline");
        let canyon = building_clearances(Preset::UrbanCanyon, seed);
        let cmin = canyon.iter().cloned().fold(f64::INFINITY, f64::min);
        eprintln!("urban-canyon seed {seed}: nearest face {cmin:.2} m");
        assert!(cmin < 11.0, "seed {seed}: the control's nearest building face is {cmin:.2} m away");
    }
}
