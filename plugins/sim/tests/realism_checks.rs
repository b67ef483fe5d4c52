//! Issue 11's sensor imperfections and layout diversity, measured on simulated cubes and
//! scenes (not assumed): chain-correlated noise, the azimuth floor that channel errors put
//! under a strong return, the leakage/DC return at zero Doppler in the first rows, layouts
//! that differ between seeds and within a scene, frozen speckle for a stopped radar, and the
//! ground roughness that scales the diffuse clutter.

use nalgebra::{Isometry3, Vector3};
use num_complex::Complex64;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use radar_ogm::cube::RdaCube;
use radar_ogm::geometry::SensorConfig;
use radar_ogm_sim::ego::EgoState;
use radar_ogm_sim::extract::{ExtractParams, Extractor};
use radar_ogm_sim::radar::{RadarModel, RadarModelParams};
use radar_ogm_sim::realism::{lag1_power_correlation, sensor_checks};
use radar_ogm_sim::scene::presets::{generate, SceneParams};
use radar_ogm_sim::scene::{ObjectClass, Preset};

/// |Σw²·e^{j2πn/N}|² / (Σw²)² of the symmetric Hann window of M samples on an N-point FFT:
/// the lag-1 power correlation of white noise after that axis of the chain.
fn hann_lag1(m: usize, n: usize) -> f64 {
    let w: Vec<f64> = (0..m).map(|k| 0.5 * (1.0 - (std::f64::consts::TAU * k as f64 / (m - 1) as f64).cos())).collect();
    let s: Complex64 = w
        .iter()
        .enumerate()
        .map(|(k, x)| Complex64::from_polar(x * x, std::f64::consts::TAU * k as f64 / n as f64))
        .sum();
    let t: f64 = w.iter().map(|x| x * x).sum();
    (s.norm() / t).powi(2)
}

/// Lag-1 power correlation of the cube noise per axis against the ADC → frontend path's
/// values (issue 11; measured again in the root `tests/sim_frontend_agreement.rs`): the azimuth
/// axis is the Hann window's own correlation; range and Doppler are lower because the
/// frontend's per-cell TDMA hypothesis applies an arbitrary per-slot phase to noise cells.
#[test]
fn cube_noise_has_the_frontend_correlation() {
    // The TDMA-pick model (random share, range persistence) is fitted per sensor
    // (`chain_noise::tdma_pick_model`): compact 0.26 / 0, radelft 0.72 / 0.22.
    for (sensor, target) in
        [(SensorConfig::compact(), [0.69, 0.36, 0.99]), (SensorConfig::radelft(), [0.30, 0.09, 0.92])]
    {
        let mut model = RadarModel::new(sensor.clone(), RadarModelParams::default().ideal()).unwrap();
        let mut cube = RdaCube::zeros(model.geometry());
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let frames = if sensor.name == "compact" { 4 } else { 1 };
        let mut got = [0.0; 3];
        for _ in 0..frames {
            model.synthesize_cube(&[], &mut rng, &mut cube).unwrap();
            for (ax, g) in got.iter_mut().enumerate() {
                *g += lag1_power_correlation(&cube, ax) / frames as f64;
            }
        }
        let hann_az = hann_lag1(model.ula_channels().len(), sensor.azimuth_fft_size);
        println!(
            "{}: noise lag-1 power correlation {got:.3?} (target {target:?}; Hann azimuth {hann_az:.3})",
            sensor.name
        );
        for ax in 0..3 {
            assert!(
                (got[ax] - target[ax]).abs() < 0.05,
                "{} axis {ax}: {:.3} vs {:.2}",
                sensor.name,
                got[ax],
                target[ax]
            );
        }
        assert!((got[2] - hann_az).abs() < 0.02);
        // The mean magnitude is still the white model's Rayleigh mean.
        let mean = cube.as_slice().iter().map(|&x| x as f64).sum::<f64>() / cube.as_slice().len() as f64;
        assert!((mean / model.noise_floor() - 1.0).abs() < 0.03, "mean {mean} vs floor {}", model.noise_floor());
    }
}

#[test]
fn channel_errors_raise_the_azimuth_floor() {
    // Compact at cube level (array-domain azimuth): measured on a simulated cube.
    let c = sensor_checks(&SensorConfig::compact(), &RadarModelParams::default()).unwrap();
    println!("compact: floor {:.1} dB with errors, {:.1} dB ideal", c.azimuth_floor_db, c.azimuth_floor_ideal_db);
    assert!(c.azimuth_floor_ideal_db < -40.0, "ideal Hann floor {:.1} dB", c.azimuth_floor_ideal_db);
    // 10 elements, 6° / 0.6 dB rms: (δa² + δφ²)/(0.67·10) ≈ −26 dB.
    assert!((-32.0..=-20.0).contains(&c.azimuth_floor_db), "compact floor {:.1} dB", c.azimuth_floor_db);
    // RaDelft's 86-element ULA with the same per-channel errors: the array factor of the
    // windowed, error-carrying channels (what its ADC level synthesises) sits at −30…−40 dB.
    let model = RadarModel::new(SensorConfig::radelft(), RadarModelParams::default()).unwrap();
    let ula = model.ula_channels();
    let m = ula.len();
    let n = model.sensor().azimuth_fft_size;
    let w: Vec<f64> = (0..m).map(|k| 0.5 * (1.0 - (std::f64::consts::TAU * k as f64 / (m - 1) as f64).cos())).collect();
    let spectrum = |gain: &dyn Fn(usize) -> Complex64| -> Vec<f64> {
        (0..n)
            .map(|k| {
                let z: Complex64 = (0..m)
                    .map(|p| {
                        gain(ula[p])
                            * w[p]
                            * Complex64::from_polar(1.0, -std::f64::consts::TAU * (k * p) as f64 / n as f64)
                    })
                    .sum();
                z.norm_sqr()
            })
            .collect()
    };
    let with = spectrum(&|c| model.channel_gains()[c]);
    let peak = with.iter().cloned().fold(0.0, f64::max);
    let guard = 3 * n / m + 1;
    let mut far: Vec<f64> = (guard..n - guard).map(|k| with[k] / peak).collect();
    far.sort_by(f64::total_cmp);
    let floor_db = 10.0 * far[far.len() / 2].log10();
    println!("radelft: array-factor floor {floor_db:.1} dB");
    assert!((-40.0..=-30.0).contains(&floor_db), "radelft floor {floor_db:.1} dB");
    // And at cube level, where radelft's azimuth is the closed-form kernel plus the channel-
    // error term (`AzimuthError`): measured on a simulated cube, as for compact.
    let r = sensor_checks(&SensorConfig::radelft(), &RadarModelParams::default()).unwrap();
    println!("radelft cube: floor {:.1} dB with errors, {:.1} dB ideal", r.azimuth_floor_db, r.azimuth_floor_ideal_db);
    assert!(r.azimuth_floor_ideal_db < -60.0, "radelft ideal floor {:.1} dB", r.azimuth_floor_ideal_db);
    assert!((-40.0..=-30.0).contains(&r.azimuth_floor_db), "radelft cube floor {:.1} dB", r.azimuth_floor_db);
    assert!(
        (r.azimuth_floor_db - floor_db).abs() < 3.0,
        "cube {:.1} dB vs array factor {floor_db:.1} dB",
        r.azimuth_floor_db
    );
}

#[test]
fn leakage_sits_at_zero_doppler_in_the_first_rows() {
    for sensor in [SensorConfig::compact(), SensorConfig::radelft()] {
        let c = sensor_checks(&sensor, &RadarModelParams::default()).unwrap();
        println!(
            "{}: leakage {:.1} dB above noise at {:?}",
            sensor.name, c.leakage_peak_db_above_noise, c.leakage_peak_bin
        );
        // Within a row of either end of the range axis: the complex-baseband range FFT is
        // cyclic, so the DC's sidelobes also wrap into the last rows (RaDelft keeps FFT bins
        // 10..509 of 512: bin 509 is 3 bins from DC, bin 10 ten).
        let r = c.leakage_peak_bin[0];
        let rows = sensor.geometry().unwrap().range_bins();
        assert!(r.min(rows - 1 - r) <= 1, "{}: leakage peak at row {r} of {rows}", sensor.name);
        assert_eq!(c.leakage_peak_bin[1], c.zero_doppler_bin, "{}: leakage not at zero Doppler", sensor.name);
        assert!(
            c.leakage_peak_db_above_noise > 6.0,
            "{}: leakage only {:.1} dB",
            sensor.name,
            c.leakage_peak_db_above_noise
        );
        // An ideal sensor has none.
        let ideal = sensor_checks(&sensor, &RadarModelParams::default().ideal()).unwrap();
        assert!(ideal.leakage_peak_db_above_noise < -100.0, "{}: ideal sensor shows leakage", sensor.name);
    }
}

fn lateral_offsets(preset: Preset, seed: u64) -> Vec<f64> {
    let scene = generate(preset, seed, &SceneParams { route_length_m: 600.0, ..SceneParams::default() }).unwrap();
    let route = &scene.ego_route;
    scene
        .objects
        .iter()
        .filter(|o| o.class == ObjectClass::Kerb)
        .map(|o| {
            let p = o.state_at(0.0, &scene.terrain).position;
            route.distance_to([p[0], p[1]])
        })
        .collect()
}

#[test]
fn layouts_differ_between_seeds_and_along_a_scene() {
    let a = generate(Preset::UrbanCanyon, 1, &SceneParams::default()).unwrap();
    let b = generate(Preset::UrbanCanyon, 2, &SceneParams::default()).unwrap();
    let count = |s: &radar_ogm_sim::scene::Scene, c: ObjectClass| s.objects.iter().filter(|o| o.class == c).count();
    let classes = [ObjectClass::Building, ObjectClass::Car, ObjectClass::Pole, ObjectClass::Wall, ObjectClass::Hedge];
    let ca: Vec<usize> = classes.iter().map(|&c| count(&a, c)).collect();
    let cb: Vec<usize> = classes.iter().map(|&c| count(&b, c)).collect();
    assert_ne!(ca, cb, "two seeds gave the same object counts {ca:?}");
    // Road width varies per 100 m segment: the kerbs' distance to the ego lane spans metres.
    let d = lateral_offsets(Preset::UrbanCanyon, 1);
    let (lo, hi) = d.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
    println!("kerb distance to the ego lane {lo:.2}…{hi:.2} m over {} kerb pieces", d.len());
    assert!(hi - lo > 3.0, "kerb offsets {lo:.2}…{hi:.2} m: no width variation");
    // The open road gains far structure: hedges, tree lines or farm buildings.
    let open = generate(Preset::OpenRoad, 4, &SceneParams { route_length_m: 800.0, ..SceneParams::default() }).unwrap();
    let far = open
        .objects
        .iter()
        .filter(|o| matches!(o.class, ObjectClass::Hedge | ObjectClass::TreeTrunk | ObjectClass::Building))
        .count();
    assert!(far >= 5, "open road has only {far} far-structure objects over 800 m");
}

/// The ego standing still on its route at arc length `s` (m), and the bumper radar mount.
fn stopped_at(scene: &radar_ogm_sim::scene::Scene, s: f64) -> (EgoState, Isometry3<f64>) {
    let p = scene.ego_route.at(s);
    let z = scene.terrain.height(p.position[0], p.position[1]);
    let pose = Isometry3::new(Vector3::new(p.position[0], p.position[1], z), Vector3::new(0.0, 0.0, p.heading));
    (EgoState { pose, velocity: Vector3::zeros(), yaw_rate: 0.0, speed: 0.0 }, Isometry3::translation(3.7, 0.0, 0.8))
}

#[test]
fn frozen_speckle_for_a_stopped_radar() {
    // A scene without moving actors, the ego stopped at one pose: two frames (different
    // per-frame streams) must give the same scatterers and the same noise-free cube.
    let params = SceneParams { actor_density: 0.0, route_length_m: 300.0, ..SceneParams::default() };
    let scene = generate(Preset::UrbanCanyon, 7, &params).unwrap();
    let mut ex = Extractor::new(&scene, ExtractParams::default()).unwrap();
    let (ego, mount) = stopped_at(&scene, 40.0);
    let pose = ego.pose;
    let (mut s1, mut s2) = (Vec::new(), Vec::new());
    ex.extract(&scene, &scene.snapshot(1.0), &ego, &mount, &mut ChaCha8Rng::seed_from_u64(1), &mut s1);
    ex.extract(&scene, &scene.snapshot(3.5), &ego, &mount, &mut ChaCha8Rng::seed_from_u64(2), &mut s2);
    assert!(s1.len() > 500, "only {} scatterers", s1.len());
    assert_eq!(s1.len(), s2.len());
    for (a, b) in s1.iter().zip(&s2) {
        assert_eq!((a.position, a.rcs_m2, a.phase_rad), (b.position, b.rcs_m2, b.phase_rad));
    }
    let mut model = RadarModel::new(SensorConfig::compact(), RadarModelParams::default().noise_free()).unwrap();
    let (mut c1, mut c2) = (RdaCube::zeros(model.geometry()), RdaCube::zeros(model.geometry()));
    model.synthesize_cube(&s1, &mut ChaCha8Rng::seed_from_u64(10), &mut c1).unwrap();
    model.synthesize_cube(&s2, &mut ChaCha8Rng::seed_from_u64(11), &mut c2).unwrap();
    assert_eq!(c1.as_slice(), c2.as_slice(), "noise-free cubes of a stopped radar differ");
    // Moving the radar by 1 m changes the speckle.
    let moved = EgoState { pose: Isometry3::translation(1.0, 0.0, 0.0) * pose, ..ego };
    let mut s3 = Vec::new();
    ex.extract(&scene, &scene.snapshot(1.0), &moved, &mount, &mut ChaCha8Rng::seed_from_u64(1), &mut s3);
    let mut c3 = RdaCube::zeros(model.geometry());
    model.synthesize_cube(&s3, &mut ChaCha8Rng::seed_from_u64(10), &mut c3).unwrap();
    assert_ne!(c1.as_slice(), c3.as_slice());
}

#[test]
fn ground_roughness_scales_the_diffuse_ground_clutter_only() {
    // The same scene and pose extracted at 0 dB and at the default 10 dB of roughness: every
    // scatterer keeps its position and phase; diffuse ground patches gain exactly 10×, the
    // discrete strong road points and everything that is not ground keep their RCS.
    let params = SceneParams { actor_density: 0.0, route_length_m: 300.0, ..SceneParams::default() };
    let scene = generate(Preset::UrbanCanyon, 3, &params).unwrap();
    assert_eq!(ExtractParams::default().ground_roughness_db, 10.0);
    let smooth = ExtractParams { ground_roughness_db: 0.0, ..ExtractParams::default() };
    let mut ex_rough = Extractor::new(&scene, ExtractParams::default()).unwrap();
    let mut ex_smooth = Extractor::new(&scene, smooth).unwrap();
    let (ego, mount) = stopped_at(&scene, 60.0);
    let (mut rough, mut plain) = (Vec::new(), Vec::new());
    ex_rough.extract(&scene, &scene.snapshot(1.0), &ego, &mount, &mut ChaCha8Rng::seed_from_u64(1), &mut rough);
    ex_smooth.extract(&scene, &scene.snapshot(1.0), &ego, &mount, &mut ChaCha8Rng::seed_from_u64(1), &mut plain);
    assert_eq!(rough.len(), plain.len());
    let (mut scaled, mut kept_ground, mut other) = (0usize, 0usize, 0usize);
    for (r, s) in rough.iter().zip(&plain) {
        assert_eq!((r.position, r.phase_rad, r.kind), (s.position, s.phase_rad, s.kind));
        let ratio = r.rcs_m2 / s.rcs_m2;
        if r.kind == radar_ogm_sim::scatterer::ScattererKind::Ground {
            if (ratio - 10.0).abs() < 1e-9 {
                scaled += 1;
            } else {
                assert!((ratio - 1.0).abs() < 1e-12, "ground scatterer scaled by {ratio}");
                kept_ground += 1;
            }
        } else {
            assert_eq!(r.rcs_m2, s.rcs_m2, "{:?} changed with the ground roughness", r.kind);
            other += 1;
        }
    }
    assert!(scaled > 1000, "only {scaled} diffuse ground patches");
    assert!(kept_ground < scaled / 20, "{kept_ground} unscaled ground scatterers against {scaled} scaled");
    assert!(other > 100, "only {other} non-ground scatterers");
    for bad in [f64::NAN, 25.0, -21.0] {
        let err = ExtractParams { ground_roughness_db: bad, ..ExtractParams::default() }.validate().unwrap_err();
        assert!(err.to_string().contains("extract.ground_roughness_db"), "{err}");
    }
}
