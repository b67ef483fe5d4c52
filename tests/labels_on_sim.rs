//! End to end on the simulator: the label pipeline (Patchwork++ included) against the first
//! return the simulator computes from its per-point LiDAR truth (object points 0.1–2.5 m above
//! the true road, kerbs counted as ground surface), over whole scenes of every preset.
//!
//! Pass criterion: on ≥ 98 % of the valid columns of a scene (all frames together) our label
//! is within ±1 range bin of the truth label (no-hit equals no-hit only). The truth rule gets
//! the pipeline's own field-of-view crop and ego box
//! ([`first_return_from_truth_where`]), so the two differ only in what ground segmentation and
//! the plane fit decide.
//!
//! - `labels_match_simulator_truth_on_every_preset`: whole scenes, the simulator's default 50
//!   frames (350 simulated sweeps; the presets run in parallel, the LiDAR ray casting
//!   dominates).
//! - `miss_causes_per_preset`: counts the cause of every disagreeing column. In the default
//!   suite it runs on mixed over 6 frames (5 misses) and checks that its counts are
//!   the criterion's (every miss has one cause, as many misses as the score counts, none caused
//!   by the crop); `RADAR_OGM_SIM_PRESET=all` (or a preset name) and `RADAR_OGM_SIM_FRAMES`
//!   widen it into the whole-scene diagnostic that produced the figures below.
//!
//! `RADAR_OGM_SIM_FRAMES` sets the frames per scene; `RADAR_OGM_SIM_GEOMETRY` the sensor
//! (`compact` default, or `radelft`); `RADAR_OGM_SIM_SEQUENTIAL` runs Patchwork++ sequentially.
//! Both tests run in the default suite: `cargo test --test labels_on_sim -- --nocapture`.
//!
//! Measured on the current default world (random start phase, 3× actors, road users yielding
//! to the ego, junction stops, rough ground, the junction-traffic layout of 2026-12-24; compact,
//! seed 11, 50 frames, fresh; `RADAR_OGM_SIM_PRESET=junction-traffic RADAR_OGM_SIM_FRAMES=50
//! cargo test --release --test labels_on_sim -- --nocapture`, 2026-12-24): open-road 100.00 %, suburban-trees 99.78 %,
//! urban-canyon 99.89 %, campus-cyclists 99.89 %, parking-lot 99.63 %, junction-traffic 99.74 %
//! (99.70 % with the earlier junction layout; 96.93 % before road users yielded: a crossing car
//! drove through the ego), mixed 99.56 %. The table and the analysis below are from the earlier world (fixed start
//! phase, 1× actors); sequential mode was not re-measured.
//!
//! Measured (compact, seed 11, 50 frames = whole scenes, 2700 valid columns per preset),
//! fresh Patchwork++ per sweep (the criterion) / sequential:
//!
//! | preset           | fresh   | sequential |
//! |------------------|---------|------------|
//! | open-road        | 99.96 % | 99.96 %    |
//! | suburban-trees   | 99.85 % | 99.85 %    |
//! | urban-canyon     | 99.85 % | **95.56 %** |
//! | campus-cyclists  | 99.52 % | **95.48 %** |
//! | parking-lot      | 99.78 % | 99.96 %    |
//! | junction-traffic | 99.59 % | 98.30 %    |
//! | mixed            | 98.85 % | 98.81 %    |
//!
//! What remains (fresh): (a) object points Patchwork++ calls ground — 5 car, 1 pole,
//! 1 pedestrian columns; (b) the single local plane against undulating roads — 23 columns
//! where far tree crowns (true 2.6–2.9 m above the road, 35–50 m out; 21 of them in mixed)
//! and 1 where a building's top fall inside the band above the plane, 2 where a car's lowest
//! points fall below 0.1 m; (d) 12 cm kerbs (34 columns) and road points (3) that Patchwork++
//! leaves non-ground and that lie 0.1 m or more above our plane. Sequential mode misses the bar on two presets for one reason: A-GLE
//! tightens the thresholds over the sequence and then rejects kerb patches (120 kerb columns
//! in urban-canyon, 119 in campus-cyclists, 46 in junction-traffic). That is Patchwork++'s own
//! behaviour: on these sweeps the port agrees with `pypatchworkpp` 1.4.1 point for point
//! (≥ 99.98 % of the points of every sweep; checked on mixed and parking-lot fresh and on
//! urban-canyon and campus-cyclists sequential).
//!
//! With `RADAR_OGM_SIM_GEOMETRY=radelft` (10150 valid columns per preset, fresh): open-road
//! 99.98 %, suburban-trees 99.81 %, urban-canyon 99.89 %, campus-cyclists 99.77 %, parking-lot
//! 99.39 %, junction-traffic 99.80 %, mixed 98.96 %.
//!
//! Before the simulated ego body got a bonnet below its roof, the body hid the road up to
//! ≈ 7–11 m ahead, so zone-0 Patchwork++ patches ahead held only the tops (0.95 m) of cars
//! parked alongside, which it took for ground: parking-lot was at 91.5 %, suburban-trees at
//! 97.0 %, urban-canyon at 98.0 % (fresh, whole scenes).

use std::collections::BTreeMap;

use radar_ogm::labels::{spatial, EgoBox, FieldOfView, LabelParams, Labeler};
use radar_ogm::{FrameSource, PointCloud, PolarGeometry, ValidMask};
use radar_ogm_patchwork::Patchwork;
use radar_ogm_sim::lidar::{HitKind, PointTruth};
use radar_ogm_sim::realism::{first_return_from_truth_where, LABEL_HEIGHT_M};
use radar_ogm_sim::scene::presets::Preset;
use radar_ogm_sim::scene::ObjectClass;
use radar_ogm_sim::{SimConfig, SimSource};

const MIN_AGREEMENT: f64 = 0.98;

struct SceneScore {
    columns: usize,
    within_one: usize,
    truth_hits: usize,
    our_hits: usize,
}

/// One preset's simulator and a labeller set up as the pipeline is used on it.
struct Setup {
    sim: SimSource,
    geometry: PolarGeometry,
    radar_from_lidar: nalgebra::Isometry3<f64>,
    fov: FieldOfView,
    ego_box: EgoBox,
    labeler: Labeler,
}

impl Setup {
    fn new(preset: Preset, frames: usize, geometry: &str) -> Setup {
        let config = SimConfig { preset, seed: 11, frames, geometry: geometry.into(), ..Default::default() };
        let lidar_height = config.lidar_mount.position_m[2];
        let sim = SimSource::new(config).unwrap_or_else(|e| panic!("{preset:?}: {e}"));
        let g = sim.geometry().clone();
        let radar_from_lidar = sim.radar_extrinsic().inverse() * sim.lidar_extrinsic();
        let mut params = LabelParams {
            // The label parameters' JSON form, mapped onto the plugin as the CLI does.
            patchwork: serde_json::json!({ "sensor_height": lidar_height }),
            // The simulated radar sits on the front bumper: the body is behind it (radar x < 0),
            // not in RaDelft's x < 1 m box, which would drop real obstacles right in front of it.
            ego_box: EgoBox { min_m: [-6.0, -1.1, -3.0], max_m: [0.05, 1.1, 3.0] },
            ..Default::default()
        };
        if std::env::var("RADAR_OGM_SIM_SEQUENTIAL").is_ok() {
            params.patchwork_mode = radar_ogm_patchwork::PatchworkMode::Sequential;
        }
        let fov = FieldOfView::new(&g, &params.fov);
        let ego_box = params.ego_box.clone();
        let segmenter = Patchwork::from_label_params(&params).unwrap();
        let mut labeler = Labeler::new(params, g.clone(), Box::new(segmenter)).unwrap();
        labeler.set_radar_from_lidar(radar_from_lidar);
        Setup { sim, geometry: g, radar_from_lidar, fov, ego_box, labeler }
    }

    /// The pipeline's spatial crop (radar frame): inside the field of view, outside the ego box.
    fn kept(&self, q: &[f32; 3]) -> bool {
        self.fov.contains(q) && !self.ego_box.contains(q)
    }
}

/// Whether our first return `o` matches the truth `t` (±1 bin; no-hit R only matches no-hit).
fn agrees(t: usize, o: usize, r: usize) -> bool {
    if t == r || o == r {
        t == o
    } else {
        t.abs_diff(o) <= 1
    }
}

fn score_preset(preset: Preset, frames: usize, geometry: &str) -> SceneScore {
    let mut su = Setup::new(preset, frames, geometry);
    let g = su.geometry.clone();
    let mask = ValidMask::from_geometry(&g);
    let mut truth = Vec::new();
    let mut s = SceneScore { columns: 0, within_one: 0, truth_hits: 0, our_hits: 0 };
    let r = g.range_bins();
    for k in 0..frames {
        let Some((points, point_truth)) = su.sim.lidar_at(k) else { panic!("LiDAR disabled") };
        // The truth rule gets the pipeline's own crop (field of view, ego box), so that the two
        // differ only in what ground segmentation and the plane fit decide.
        let (fov, ego_box) = (&su.fov, &su.ego_box);
        let keep = |q: &[f32; 3]| fov.contains(q) && !ego_box.contains(q);
        first_return_from_truth_where(points, point_truth, &su.radar_from_lidar, &g, keep, &mut truth);
        let cloud = PointCloud::new(points.to_vec()).unwrap();
        let ours = su.labeler.label_sweep(&cloud).unwrap().first_return;
        for (a, &t) in truth.iter().enumerate() {
            if !mask.column_is_valid(a) {
                continue;
            }
            let o = ours.bins()[a];
            s.columns += 1;
            s.truth_hits += usize::from(t < r);
            s.our_hits += usize::from(o < r);
            s.within_one += usize::from(agrees(t, o, r));
        }
    }
    s
}

/// Per-point facts of one labelled sweep, for explaining a disagreeing column.
struct PointFacts {
    /// (range bin, azimuth bin) of the radar-frame point.
    bin: Option<(usize, usize)>,
    /// Obstacle evidence in our pipeline (non-ground, kept by the crop, inside the band).
    ours: bool,
    /// Obstacle by the truth rule (and kept by the crop).
    truth: bool,
    /// Dropped by the crop.
    cropped: bool,
    /// Patchwork++ said ground.
    ground: bool,
    /// Height above our local plane, m.
    h_plane: f64,
}

/// Why a column disagrees: the nearest point that decides it, classified. (a) a truth obstacle
/// point Patchwork++ called ground; (b) the plane and the true road disagree on whether a
/// point lies in the 0.1–2.5 m band; (c) the crop (cannot happen: the truth uses the same
/// crop); (d) a ground or kerb point that our pipeline keeps as an obstacle; (e) other.
fn cause(
    a: usize,
    t: usize,
    o: usize,
    r: usize,
    facts: &[PointFacts],
    truth: &[PointTruth],
    band: (f64, f64),
) -> String {
    let in_column_before = |f: &PointFacts, lim: usize| matches!(f.bin, Some((rb, ab)) if ab == a && rb < lim);
    let nearest = |pick: &dyn Fn(&PointFacts) -> bool, lim: usize| {
        (0..facts.len()).filter(|&i| pick(&facts[i]) && in_column_before(&facts[i], lim)).min_by_key(|&i| facts[i].bin)
    };
    let class = |i: usize| truth[i].class.map_or("-".to_string(), |c| format!("{c:?}"));
    if o < t {
        // Ours is nearer: the nearest of our evidence points that the truth does not count.
        let lim = if t == r { r } else { t - 1 };
        let Some(i) = nearest(&|f| f.ours && !f.truth, lim) else { return "e: other (ours nearer)".into() };
        match truth[i].kind {
            HitKind::EgoBody => "c: ego body kept".into(),
            HitKind::Ground => "d: road surface kept as obstacle".into(),
            HitKind::Object if truth[i].class == Some(ObjectClass::Kerb) => "d: kerb kept as obstacle".into(),
            HitKind::Object => {
                let h = truth[i].height_above_road_m as f64;
                let side = if h < band.0 { "below 0.1 m" } else { "above 2.5 m" };
                format!("b: {} truly {side} but inside the band above our plane", class(i))
            }
        }
    } else {
        // The truth is nearer: why the nearest truth obstacle point is not our evidence.
        let lim = if o == r { r } else { o - 1 };
        let Some(i) = nearest(&|f| f.truth && !f.ours, lim) else { return "e: other (truth nearer)".into() };
        let f = &facts[i];
        if f.cropped {
            "c: cropped".into()
        } else if f.ground {
            format!("a: {} called ground by Patchwork++", class(i))
        } else if f.h_plane < band.0 {
            format!("b: {} below 0.1 m above our plane", class(i))
        } else if f.h_plane > band.1 {
            format!("b: {} above 2.5 m above our plane", class(i))
        } else {
            "e: other (truth nearer)".into()
        }
    }
}

/// Count the causes of every disagreeing column over `frames` frames of `preset`.
fn miss_causes(preset: Preset, frames: usize, geometry: &str) -> (usize, usize, BTreeMap<String, usize>) {
    let mut su = Setup::new(preset, frames, geometry);
    let g = su.geometry.clone();
    let mask = ValidMask::from_geometry(&g);
    let band = (su.labeler.params().height.min_m, su.labeler.params().height.max_m);
    let r = g.range_bins();
    let (mut truth, mut radar) = (Vec::new(), Vec::new());
    let (mut columns, mut misses, mut causes) = (0, 0, BTreeMap::new());
    for k in 0..frames {
        su.sim.lidar_at(k);
        let (Some(points), Some(pt)) = (su.sim.last_lidar_points(), su.sim.last_lidar_truth()) else {
            panic!("LiDAR disabled")
        };
        let (points, pt) = (points.to_vec(), pt.to_vec());
        first_return_from_truth_where(&points, &pt, &su.radar_from_lidar, &g, |q| su.kept(q), &mut truth);
        let label = su.labeler.label_sweep(&PointCloud::new(points.clone()).unwrap()).unwrap();
        let ground = &su.labeler.products().ground_mask;
        radar.clear();
        spatial::to_radar_frame(&points, 0..points.len(), &su.radar_from_lidar, &mut radar);
        let facts: Vec<PointFacts> = radar
            .iter()
            .enumerate()
            .map(|(i, q)| {
                let cropped = !su.kept(q);
                let h_plane = label.plane.plane.height_of(q);
                let h_true = pt[i].height_above_road_m;
                PointFacts {
                    bin: g.nearest_bin_of_point(q[0] as f64, q[1] as f64, q[2] as f64),
                    ours: !ground[i] && !cropped && h_plane >= band.0 && h_plane <= band.1,
                    truth: pt[i].kind == HitKind::Object
                        && pt[i].class != Some(ObjectClass::Kerb)
                        && (LABEL_HEIGHT_M.0..=LABEL_HEIGHT_M.1).contains(&h_true)
                        && !cropped,
                    cropped,
                    ground: ground[i],
                    h_plane,
                }
            })
            .collect();
        for (a, &t) in truth.iter().enumerate() {
            if !mask.column_is_valid(a) {
                continue;
            }
            columns += 1;
            let o = label.first_return.bins()[a];
            if !agrees(t, o, r) {
                misses += 1;
                *causes.entry(cause(a, t, o, r, &facts, &pt, band)).or_insert(0) += 1;
            }
        }
    }
    (columns, misses, causes)
}

/// Diagnostic: the cause of every disagreeing column, counted per preset. Default: mixed,
/// 6 frames (it has misses there); `RADAR_OGM_SIM_PRESET` = a preset name or `all`, and
/// `RADAR_OGM_SIM_FRAMES`, widen it. Its counts must be the criterion's own.
#[test]
fn miss_causes_per_preset() {
    let default_run = std::env::var_os("RADAR_OGM_SIM_PRESET").is_none();
    let only = std::env::var("RADAR_OGM_SIM_PRESET").unwrap_or_else(|_| "mixed".into());
    let frames = std::env::var("RADAR_OGM_SIM_FRAMES").ok().and_then(|v| v.parse().ok()).unwrap_or(6);
    let geometry = geometry_from_env();
    let mut ran = 0;
    for preset in Preset::ALL {
        if only != "all" && only != preset.name() {
            continue;
        }
        ran += 1;
        let (columns, misses, causes) = miss_causes(preset, frames, &geometry);
        println!(
            "{:16} {frames} frames: {misses} of {columns} columns disagree ({:.2} % agree)",
            preset.name(),
            100.0 * (1.0 - misses as f64 / columns as f64)
        );
        for (c, n) in &causes {
            println!("    {n:5}  {c}");
        }
        // Measured on the default run (mixed, 6 frames, seed 11): 5 of 324 columns, 3 tree
        // crowns truly above 2.5 m but inside the band above our plane and 2 kerbs kept as
        // obstacles — so the checks below have misses to count. (Open road, the default run
        // before, has none left in its first 6 frames in today's world.)
        if default_run {
            assert!(misses > 0, "the default run should meet disagreeing columns to classify");
        }
        // Every miss has exactly one cause, and the diagnostic counts what the criterion counts.
        assert_eq!(causes.values().sum::<usize>(), misses, "{preset:?}: {causes:?}");
        let score = score_preset(preset, frames, &geometry);
        assert_eq!((columns, misses), (score.columns, score.columns - score.within_one), "{preset:?}");
        // The truth rule applies the pipeline's crop, so the crop can never explain a miss.
        assert!(!causes.keys().any(|c| c.starts_with("c:")), "{preset:?}: {causes:?}");
    }
    assert!(ran > 0, "RADAR_OGM_SIM_PRESET={only} names no preset");
}

fn frames_from_env() -> usize {
    std::env::var("RADAR_OGM_SIM_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| SimConfig::default().frames)
}

/// Score every preset over `frames` frames; panics naming each preset below the bar.
fn check_every_preset(frames: usize, geometry: &str) {
    let started = std::time::Instant::now();
    let mut failures = Vec::new();
    // The presets are independent (the LiDAR ray casting dominates): score them in parallel.
    let scores: Vec<SceneScore> = std::thread::scope(|scope| {
        let handles: Vec<_> =
            Preset::ALL.iter().map(|&preset| scope.spawn(move || score_preset(preset, frames, geometry))).collect();
        handles.into_iter().map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))).collect()
    });
    for (preset, s) in Preset::ALL.into_iter().zip(scores) {
        let agreement = s.within_one as f64 / s.columns as f64;
        println!(
            "{:16} {frames} frames: {:.2} % of {} valid columns within ±1 bin (truth hits {}, ours {})",
            preset.name(),
            100.0 * agreement,
            s.columns,
            s.truth_hits,
            s.our_hits
        );
        assert!(s.truth_hits > 0, "{preset:?}: the scene has obstacles, or the test proves nothing");
        if agreement < MIN_AGREEMENT {
            failures.push(format!("{}: {:.2} %", preset.name(), 100.0 * agreement));
        }
    }
    println!("{} presets in {:.1} s", Preset::ALL.len(), started.elapsed().as_secs_f64());
    assert!(failures.is_empty(), "below {} %: {failures:?}", 100.0 * MIN_AGREEMENT);
}

fn geometry_from_env() -> String {
    std::env::var("RADAR_OGM_SIM_GEOMETRY").unwrap_or_else(|_| "compact".into())
}

/// The criterion: whole scenes (the simulator's default sequence length).
#[test]
fn labels_match_simulator_truth_on_every_preset() {
    check_every_preset(frames_from_env(), &geometry_from_env());
}
