//! Every `radar-ogm` subcommand through the built binary (`std::process::Command` on
//! `CARGO_BIN_EXE_radar-ogm`): the happy path on tiny inputs, the directory modes, `--frames`
//! parsing, label write-back, and bad input → exit code 1 with a message naming the file and no
//! output left behind. `help_lists_every_subcommand` fails when a subcommand is added without a
//! test here.
//!
//! A failing directory-mode run leaves nothing half-written (outputs are staged and renamed when
//! complete, issue 16); the `*_leaves_nothing_half_written` tests hold it.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use ndarray::{Array1, Array2, Array3};
use num_complex::Complex32;
use radar_ogm::dataset::SceneReader;
use radar_ogm::{AdcFrame, PolarGeometry, SensorConfig};

/// The subcommands these tests cover; must equal the list `radar-ogm --help` prints. (`prepare`'s
/// happy path on a written RaDelft fixture is `cli/tests/prepare.rs`; its bad input is here.)
const COVERED: [&str; 12] = [
    "prepare",
    "frontend",
    "simulate",
    "realism",
    "baselines",
    "ground",
    "label",
    "detect",
    "evaluate",
    "compare",
    "fit-prior",
    "estimate",
];

/// The simulated dataset's size: scenes 1..=SCENES of FRAMES frames each (compact).
const SCENES: usize = 2;
const FRAMES: usize = 2;

struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn run<I, S>(args: I) -> Run
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let out = Command::new(env!("CARGO_BIN_EXE_radar-ogm"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("the radar-ogm binary runs");
    Run {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Run and require success.
fn ok<I, S>(args: I) -> Run
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let r = run(args);
    assert_eq!(r.code, Some(0), "expected success\nstdout:\n{}\nstderr:\n{}", r.stdout, r.stderr);
    r
}

/// Run and require exit code 1 with an `error:` line that contains every one of `names`.
fn fails<I, S>(args: I, names: &[&str]) -> Run
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let r = run(args);
    assert_eq!(r.code, Some(1), "expected exit code 1\nstdout:\n{}\nstderr:\n{}", r.stdout, r.stderr);
    assert!(r.stderr.contains("error:"), "no error line: {}", r.stderr);
    for name in names {
        assert!(r.stderr.contains(name), "the message does not name `{name}`: {}", r.stderr);
    }
    r
}

fn p(path: &Path) -> &OsStr {
    path.as_os_str()
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|it| it.filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned())).collect())
        .unwrap_or_default();
    v.sort();
    v
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

/// A compact dataset written once by `radar-ogm simulate` (LiDAR labels, sweeps saved).
fn dataset() -> &'static Path {
    static DATA: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    let (_, dir) = DATA.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("data");
        ok([
            OsStr::new("simulate"),
            OsStr::new("--geometry"),
            OsStr::new("compact"),
            OsStr::new("--scenes"),
            OsStr::new(&SCENES.to_string()),
            OsStr::new("--frames"),
            OsStr::new(&FRAMES.to_string()),
            OsStr::new("--seed"),
            OsStr::new("3"),
            OsStr::new("--out"),
            p(&dir),
        ]);
        (tmp, dir)
    });
    dir
}

#[test]
fn help_lists_every_subcommand() {
    let r = ok(["--help"]);
    let listed: Vec<&str> = r
        .stdout
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|&name| name != "help")
        .collect();
    let mut covered = COVERED.to_vec();
    covered.sort_unstable();
    let mut listed_sorted = listed.clone();
    listed_sorted.sort_unstable();
    assert_eq!(listed_sorted, covered, "--help lists {listed:?}; every subcommand needs a test here");
    // Usage errors are clap's (exit code 2), not ours.
    assert_eq!(run(["no-such-command"]).code, Some(2));
}

#[test]
fn simulate_writes_the_scenes_it_was_asked_for() {
    let dir = dataset();
    assert_eq!(files_in(dir), (1..=SCENES).map(|n| format!("scene_{n}")).collect::<Vec<_>>());
    for n in 1..=SCENES {
        let reader = SceneReader::open(dir.join(format!("scene_{n}"))).unwrap();
        assert_eq!(reader.len(), FRAMES, "scene_{n}");
        assert_eq!(reader.meta().geometry.name(), "compact");
        let labels = reader.first_returns().unwrap();
        assert_eq!(labels.len(), FRAMES, "one LiDAR label per frame in scene_{n}");
        assert!(reader.lidar(FRAMES - 1).unwrap().is_some(), "--save-lidar defaults to true");
    }
}

#[test]
fn simulate_refuses_a_bad_geometry_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("sim");
    fails(
        ["simulate", "--geometry", "no-such-geometry", "--scenes", "1", "--frames", "1", "--out"]
            .map(OsStr::new)
            .into_iter()
            .chain([p(&out)]),
        &["no-such-geometry"],
    );
    assert!(!out.exists(), "nothing written for a refused geometry");
    let config = tmp.path().join("sim.json");
    std::fs::write(&config, "{ not json").unwrap();
    fails(
        ["simulate", "--scenes", "1", "--frames", "1", "--config"].map(OsStr::new).into_iter().chain([
            p(&config),
            OsStr::new("--out"),
            p(&out),
        ]),
        &["sim.json"],
    );
    assert!(!out.exists(), "nothing written for an unreadable config");
}

#[test]
fn realism_prints_json_for_one_preset() {
    let r = ok(["realism", "--frames", "1", "--presets", "open-road", "--json"]);
    let json: serde_json::Value = serde_json::from_str(&r.stdout).expect("--json prints JSON");
    assert!(json.to_string().contains("open-road"), "{}", r.stdout);
    fails(["realism", "--frames", "1", "--presets", "no-such-preset"], &["no-such-preset"]);
}

#[test]
fn label_writes_the_labels_back_into_the_scene() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("scene_1");
    copy_dir(&dataset().join("scene_1"), &scene);
    let simulated = SceneReader::open(&scene).unwrap().first_returns().unwrap();
    std::fs::remove_file(scene.join("first_return.npy")).unwrap();
    std::fs::remove_file(scene.join("valid_mask.npy")).unwrap();
    let r = ok([
        OsStr::new("label"),
        OsStr::new("--scene"),
        p(&scene),
        OsStr::new("--quiet"),
        OsStr::new("--write-intermediate"),
    ]);
    assert!(r.stdout.contains(&format!("{FRAMES} frames labelled")), "{}", r.stdout);
    let reader = SceneReader::open(&scene).unwrap();
    let labels = reader.first_returns().unwrap();
    assert_eq!(labels.len(), FRAMES);
    // `simulate --labels lidar` runs the same pipeline with the same defaults.
    assert_eq!(labels, simulated, "label reproduces the simulator's LiDAR labels");
    reader.valid_mask().unwrap();
    let ground = files_in(&scene.join("labels_intermediate/ground"));
    assert_eq!(ground, (0..FRAMES).map(|k| format!("{k:06}.npy")).collect::<Vec<_>>());
    let planes: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scene.join("labels_intermediate/planes.json")).unwrap()).unwrap();
    assert_eq!(planes.as_array().map(Vec::len), Some(FRAMES));
}

#[test]
fn label_without_a_sweep_fails_naming_it_and_keeps_the_old_labels() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("scene_1");
    copy_dir(&dataset().join("scene_1"), &scene);
    let before = std::fs::read(scene.join("first_return.npy")).unwrap();
    std::fs::remove_file(scene.join(format!("lidar/{:06}.npy", FRAMES - 1))).unwrap();
    fails(
        [OsStr::new("label"), OsStr::new("--scene"), p(&scene), OsStr::new("--quiet")],
        &[&format!("lidar/{:06}.npy", FRAMES - 1)],
    );
    assert_eq!(std::fs::read(scene.join("first_return.npy")).unwrap(), before, "labels untouched");
    fails([OsStr::new("label"), OsStr::new("--scene"), p(&tmp.path().join("nope"))], &["nope"]);
}

#[test]
fn label_with_intermediates_leaves_nothing_half_written() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("scene_1");
    copy_dir(&dataset().join("scene_1"), &scene);
    std::fs::remove_file(scene.join(format!("lidar/{:06}.npy", FRAMES - 1))).unwrap();
    fails(
        [
            OsStr::new("label"),
            OsStr::new("--scene"),
            p(&scene),
            OsStr::new("--quiet"),
            OsStr::new("--write-intermediate"),
        ],
        &["lidar/"],
    );
    assert!(!scene.join("labels_intermediate").exists(), "{:?}", files_in(&scene.join("labels_intermediate/ground")));
}

#[test]
fn evaluate_runs_an_estimator_over_a_scene_and_writes_its_report() {
    let tmp = tempfile::tempdir().unwrap();
    let json = tmp.path().join("eval.json");
    let scene = dataset().join("scene_1");
    let frames = FRAMES - 1;
    ok([
        OsStr::new("evaluate"),
        OsStr::new("--scene"),
        p(&scene),
        OsStr::new("--estimator"),
        OsStr::new("cfar-ism"),
        OsStr::new("--frames"),
        OsStr::new(&frames.to_string()),
        OsStr::new("--quiet"),
        OsStr::new("--json"),
        p(&json),
    ]);
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["report"]["frames"].as_array().map(Vec::len), Some(frames), "--frames {frames}");
    assert!(report["summary"].is_object(), "{report}");
    fails(
        [
            OsStr::new("evaluate"),
            OsStr::new("--scene"),
            p(&scene),
            OsStr::new("--estimator"),
            OsStr::new("no-such-estimator"),
        ],
        &["no-such-estimator"],
    );
    let missing = tmp.path().join("missing_scene");
    fails([OsStr::new("evaluate"), OsStr::new("--scene"), p(&missing)], &["missing_scene"]);
}

#[test]
fn estimate_writes_first_returns_ros_grids_and_pictures() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("est");
    let scene = dataset().join("scene_2");
    ok([
        OsStr::new("estimate"),
        OsStr::new("--scene"),
        p(&scene),
        OsStr::new("--estimator"),
        OsStr::new("always-no-hit"),
        OsStr::new("--out"),
        p(&out),
        OsStr::new("--ros"),
        OsStr::new("--bev-png"),
    ]);
    let g = PolarGeometry::compact();
    let fr: Array2<i16> = radar_ogm::npy::read(&out.join("first_return.npy")).unwrap();
    assert_eq!(fr.dim(), (FRAMES, g.azimuth_bins()));
    assert!(fr.iter().all(|&b| b as usize == g.range_bins()), "always-no-hit answers R everywhere");
    let names: Vec<String> = (0..FRAMES).map(|k| format!("{k:06}")).collect();
    assert_eq!(files_in(&out.join("ros")), names.iter().map(|n| format!("{n}.json")).collect::<Vec<_>>());
    assert_eq!(files_in(&out.join("bev")), names.iter().map(|n| format!("{n}.png")).collect::<Vec<_>>());
    let ros: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("ros/000000.json")).unwrap()).unwrap();
    assert!(ros.is_object(), "a nav_msgs/OccupancyGrid as JSON");
    let bad = tmp.path().join("bad");
    fails(
        [OsStr::new("estimate"), OsStr::new("--scene"), p(&tmp.path().join("nope")), OsStr::new("--out"), p(&bad)],
        &["nope"],
    );
    assert!(!bad.exists(), "no output folder for a missing scene");
}

#[test]
fn fit_prior_writes_a_model_that_estimate_uses() {
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("column_prior.json");
    let r = ok([
        OsStr::new("fit-prior"),
        OsStr::new("--data"),
        p(dataset()),
        OsStr::new("--train"),
        OsStr::new("1,2"),
        OsStr::new("--out"),
        p(&model),
    ]);
    assert!(r.stdout.contains(&format!("on {} frames", SCENES * FRAMES)), "{}", r.stdout);
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    assert_eq!(json["first_return"].as_array().map(Vec::len), Some(PolarGeometry::compact().azimuth_bins()));
    let bad = tmp.path().join("bad.json");
    fails(
        [
            OsStr::new("fit-prior"),
            OsStr::new("--data"),
            p(dataset()),
            OsStr::new("--train"),
            OsStr::new("7"),
            OsStr::new("--out"),
            p(&bad),
        ],
        &["scene_7"],
    );
    assert!(!bad.exists());
}

#[test]
fn baselines_report_every_scene() {
    let tmp = tempfile::tempdir().unwrap();
    let json = tmp.path().join("baselines.json");
    ok([
        OsStr::new("baselines"),
        OsStr::new("--data"),
        p(dataset()),
        OsStr::new("--train"),
        OsStr::new("1"),
        OsStr::new("--no-cfar"),
        OsStr::new("--json"),
        p(&json),
    ]);
    let text = std::fs::read_to_string(&json).unwrap();
    let report: serde_json::Value = serde_json::from_str(&text).unwrap();
    // `prior-self` (the scene's own per-column median) is the least-MAE constant profile, so it
    // is no worse than the train-scene prior or the leave-one-out prior on any scene.
    for scene in report.as_array().unwrap() {
        let mae = |name: &str| {
            scene["methods"].as_array().unwrap().iter().find(|m| m["method"] == name).unwrap()["mae_m"]
                .as_f64()
                .unwrap()
        };
        assert!(mae("prior-self") <= mae("prior") + 1e-9, "{scene}");
        assert!(mae("prior-self") <= mae("prior-loso") + 1e-9, "{scene}");
        assert!(mae("prior-self") <= mae("always-no-hit") + 1e-9, "{scene}");
    }
    for n in 1..=SCENES {
        assert!(text.contains(&format!("scene_{n}")) || text.contains(&format!("\"scene\": {n}")), "scene {n}: {text}");
    }
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    fails([OsStr::new("baselines"), OsStr::new("--data"), p(&empty)], &["empty"]);
}

#[test]
fn compare_runs_a_chosen_row_on_the_test_scene() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("cmp");
    ok([
        OsStr::new("compare"),
        OsStr::new("--data"),
        p(dataset()),
        OsStr::new("--out"),
        p(&out),
        OsStr::new("--test-scenes"),
        OsStr::new("2"),
        OsStr::new("--estimators"),
        OsStr::new("always-no-hit"),
        OsStr::new("--models"),
        p(&tmp.path().join("no-models")),
        OsStr::new("--no-pictures"),
        OsStr::new("--quiet"),
    ]);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert!(report.to_string().contains("always-no-hit"), "{report}");
    let missing = tmp.path().join("no-data");
    fails(
        [OsStr::new("compare"), OsStr::new("--data"), p(&missing), OsStr::new("--out"), p(&tmp.path().join("cmp2"))],
        &["no-data"],
    );
}

/// A compact ADC frame: complex noise plus one tone, seeded.
fn adc_frame(sensor: &SensorConfig, seed: u32) -> AdcFrame {
    let mut adc = AdcFrame::zeros(sensor);
    let mut state = seed.wrapping_mul(2_654_435_761) | 1;
    for ((n, l, v), x) in adc.data.indexed_iter_mut() {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        let noise = (state as f32 / u32::MAX as f32) - 0.5;
        let phase = 0.7 * n as f32 + 0.3 * l as f32 + 0.9 * v as f32;
        *x = Complex32::new(noise + 20.0 * phase.cos(), noise + 20.0 * phase.sin());
    }
    adc
}

#[test]
fn frontend_processes_one_frame_and_a_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let sensor = SensorConfig::compact();
    let (r, d, a) = PolarGeometry::compact().cube_shape();
    let frame = tmp.path().join("adc.npy");
    radar_ogm_radelft::adc_file::write_adc_npy(&frame, &adc_frame(&sensor, 1)).unwrap();
    let cube = tmp.path().join("cube.npy");
    ok([
        OsStr::new("frontend"),
        OsStr::new("--sensor"),
        OsStr::new("compact"),
        OsStr::new("--adc"),
        p(&frame),
        OsStr::new("--out"),
        p(&cube),
    ]);
    let c: Array3<f32> = radar_ogm::npy::read(&cube).unwrap();
    assert_eq!(c.dim(), (r, d, a));
    assert!(c.iter().all(|v| v.is_finite() && *v >= 0.0));

    let dir = tmp.path().join("adc");
    std::fs::create_dir_all(&dir).unwrap();
    for k in 0..3u32 {
        radar_ogm_radelft::adc_file::write_adc_npy(&dir.join(format!("{k:06}.npy")), &adc_frame(&sensor, k + 2))
            .unwrap();
    }
    let (cubes, folds) = (tmp.path().join("cubes"), tmp.path().join("folds"));
    ok([
        OsStr::new("frontend"),
        OsStr::new("--sensor"),
        OsStr::new("compact"),
        OsStr::new("--adc"),
        p(&dir),
        OsStr::new("--out"),
        p(&cubes),
        OsStr::new("--doppler-fold"),
        p(&folds),
    ]);
    assert_eq!(files_in(&cubes), files_in(&dir));
    assert_eq!(files_in(&folds), files_in(&dir));
    let fold: Array2<i16> = radar_ogm::npy::read(&folds.join("000000.npy")).unwrap();
    assert_eq!(fold.dim(), (r, d));
}

#[test]
fn frontend_refuses_a_corrupt_frame_naming_it() {
    let tmp = tempfile::tempdir().unwrap();
    let frame = tmp.path().join("corrupt.npy");
    std::fs::write(&frame, b"\x93NUMPY junk").unwrap();
    let out = tmp.path().join("cube.npy");
    fails(
        [
            OsStr::new("frontend"),
            OsStr::new("--sensor"),
            OsStr::new("compact"),
            OsStr::new("--adc"),
            p(&frame),
            OsStr::new("--out"),
            p(&out),
        ],
        &["corrupt.npy"],
    );
    assert!(!out.exists());
    fails(
        [
            OsStr::new("frontend"),
            OsStr::new("--sensor"),
            p(&tmp.path().join("sensor.json")),
            OsStr::new("--adc"),
            p(&frame),
            OsStr::new("--out"),
            p(&out),
        ],
        &["sensor.json"],
    );
}

#[test]
fn frontend_directory_mode_leaves_nothing_half_written() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("adc");
    std::fs::create_dir_all(&dir).unwrap();
    radar_ogm_radelft::adc_file::write_adc_npy(&dir.join("000000.npy"), &adc_frame(&SensorConfig::compact(), 1))
        .unwrap();
    std::fs::write(dir.join("000001.npy"), b"\x93NUMPY junk").unwrap();
    let cubes = tmp.path().join("cubes");
    fails(
        [
            OsStr::new("frontend"),
            OsStr::new("--sensor"),
            OsStr::new("compact"),
            OsStr::new("--adc"),
            p(&dir),
            OsStr::new("--out"),
            p(&cubes),
        ],
        &["000001.npy"],
    );
    assert!(files_in(&cubes).is_empty(), "left behind: {:?}", files_in(&cubes));
}

/// The RaDelft array (12 TX slots, 16 RX) cut to 32 samples and 8 loops: a TI cascade capture of
/// a few frames stays under a megabyte.
fn small_ti_sensor() -> SensorConfig {
    let mut s = SensorConfig::radelft();
    s.name = "radelft-small".into();
    s.samples_per_chirp = 32;
    s.chirp_loops = 8;
    s.range_fft_size = 64;
    s.range_crop = radar_ogm::geometry::BinCrop { start: 4, len: 58 };
    s.doppler_fft_size = 8;
    s.validate().expect("the reduced sensor is consistent");
    s
}

/// An all-zero TI MMWCAS capture (capture index 0) of `file_frames` frames per device; the
/// reader drops file frame 0, so it has `file_frames − 1` output frames.
fn write_zero_capture(dir: &Path, sensor: &SensorConfig, file_frames: u32) {
    use radar_ogm_radelft::ti::{frame_bytes_per_device, DEVICES};
    std::fs::create_dir_all(dir).unwrap();
    let bytes = vec![0u8; file_frames as usize * frame_bytes_per_device(sensor) as usize];
    for device in DEVICES {
        std::fs::write(dir.join(format!("{device}_0000_data.bin")), &bytes).unwrap();
        let mut idx = Vec::new();
        for w in [0xdead_beef_u32, 1, 24, file_frames, 0, 0] {
            idx.extend_from_slice(&w.to_le_bytes());
        }
        idx.extend_from_slice(&0u64.to_le_bytes());
        std::fs::write(dir.join(format!("{device}_0000_idx.bin")), idx).unwrap();
    }
}

#[test]
fn frontend_ti_capture_honours_and_checks_frames() {
    let tmp = tempfile::tempdir().unwrap();
    let sensor = small_ti_sensor();
    let sensor_json = tmp.path().join("sensor.json");
    std::fs::write(&sensor_json, serde_json::to_string(&sensor).unwrap()).unwrap();
    let capture = tmp.path().join("capture");
    write_zero_capture(&capture, &sensor, 5); // 4 output frames
    let out = tmp.path().join("cubes");
    let frontend = |frames: &str, out: &Path| {
        vec![
            OsStr::new("frontend").to_owned(),
            "--sensor".into(),
            sensor_json.clone().into_os_string(),
            "--ti-capture".into(),
            capture.clone().into_os_string(),
            "--frames".into(),
            frames.into(),
            "--out".into(),
            out.as_os_str().to_owned(),
        ]
    };
    ok(frontend("1..3", &out));
    assert_eq!(files_in(&out), ["000001.npy", "000002.npy"]);
    let tail = tmp.path().join("tail");
    ok(frontend("2..", &tail));
    assert_eq!(files_in(&tail), ["000002.npy", "000003.npy"]);
    let head = tmp.path().join("head");
    ok(frontend("..1", &head));
    assert_eq!(files_in(&head), ["000000.npy"]);
    for bad in ["3..1", "0..9", "x..2", "2", "1..y"] {
        let never = tmp.path().join(format!("never-{}", bad.replace('.', "_")));
        fails(frontend(bad, &never), &["--frames", bad]);
        assert!(!never.exists(), "--frames {bad}: output folder created");
    }
    // `--frames` without a capture is refused (by clap or by the command) before anything is
    // read or written.
    let never = tmp.path().join("never.npy");
    let r = run([
        OsStr::new("frontend"),
        OsStr::new("--adc"),
        p(&tmp.path().join("x.npy")),
        OsStr::new("--frames"),
        OsStr::new("0..1"),
        OsStr::new("--out"),
        p(&never),
    ]);
    assert!(matches!(r.code, Some(1 | 2)), "exit code {:?}: {}", r.code, r.stderr);
    assert!(r.stderr.contains("--ti-capture"), "{}", r.stderr);
    assert!(!never.exists());
}

/// A synthetic LiDAR scan: a flat ground grid 1.7 m below the sensor and a 1 m-high box.
fn scan(seed: usize) -> Array2<f32> {
    let mut rows = Vec::new();
    for i in 0..60 {
        for j in 0..60 {
            let (x, y) = (3.0 + 0.5 * i as f32, -15.0 + 0.5 * j as f32 + 0.01 * seed as f32);
            rows.extend_from_slice(&[x, y, -1.7, 0.2]);
        }
    }
    for i in 0..10 {
        for k in 0..10 {
            rows.extend_from_slice(&[10.0, -1.0 + 0.2 * i as f32, -1.6 + 0.1 * k as f32, 0.5]);
        }
    }
    Array2::from_shape_vec((rows.len() / 4, 4), rows).unwrap()
}

#[test]
fn ground_segments_one_scan_and_several_into_a_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a.npy"), tmp.path().join("b.npy"));
    radar_ogm::npy::write(&a, &scan(0)).unwrap();
    radar_ogm::npy::write(&b, &scan(1)).unwrap();
    let mask = tmp.path().join("mask.npy");
    ok([OsStr::new("ground"), OsStr::new("--in"), p(&a), OsStr::new("--out"), p(&mask)]);
    let m: Array1<bool> = radar_ogm::npy::read(&mask).unwrap();
    assert_eq!(m.len(), scan(0).nrows());
    let ground_on_plane = m.iter().take(3600).filter(|&&g| g).count();
    let ground_on_box = m.iter().skip(3600).filter(|&&g| g).count();
    assert!(ground_on_plane > 3000, "{ground_on_plane} of 3600 plane points ground");
    assert!(ground_on_box < 30, "{ground_on_box} of 100 box points ground");
    let dir = tmp.path().join("masks");
    ok([
        OsStr::new("ground"),
        OsStr::new("--in"),
        p(&a),
        p(&b),
        OsStr::new("--out"),
        p(&dir),
        OsStr::new("--sequential"),
    ]);
    assert_eq!(files_in(&dir), ["a.npy", "b.npy"]);
    let missing = tmp.path().join("missing.npy");
    let out = tmp.path().join("never.npy");
    fails([OsStr::new("ground"), OsStr::new("--in"), p(&missing), OsStr::new("--out"), p(&out)], &["missing.npy"]);
    assert!(!out.exists());
}

#[test]
fn ground_directory_mode_leaves_nothing_half_written() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, bad) = (tmp.path().join("a.npy"), tmp.path().join("bad.npy"));
    radar_ogm::npy::write(&a, &scan(0)).unwrap();
    std::fs::write(&bad, b"not a scan").unwrap();
    let dir = tmp.path().join("masks");
    fails([OsStr::new("ground"), OsStr::new("--in"), p(&a), p(&bad), OsStr::new("--out"), p(&dir)], &["bad.npy"]);
    assert!(files_in(&dir).is_empty(), "left behind: {:?}", files_in(&dir));
}

#[test]
fn detect_finds_a_planted_target_on_a_map_and_in_a_cube() {
    let tmp = tempfile::tempdir().unwrap();
    let (rows, cols) = (60, 50);
    let mut state = 7u64;
    let mut uniform = move || {
        state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        ((state >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    };
    let mut map = Array2::from_shape_simple_fn((rows, cols), || -uniform().ln() as f32);
    map[[30, 20]] = 1e4;
    let map_path = tmp.path().join("map.npy");
    radar_ogm::npy::write(&map_path, &map).unwrap();
    let mask_path = tmp.path().join("mask.npy");
    ok([OsStr::new("detect"), OsStr::new("--power-map"), p(&map_path), OsStr::new("--out"), p(&mask_path)]);
    let mask: Array2<bool> = radar_ogm::npy::read(&mask_path).unwrap();
    assert_eq!(mask.dim(), (rows, cols));
    assert!(mask[[30, 20]], "the planted cell is detected");
    let hits = mask.iter().filter(|&&m| m).count();
    assert!(hits < rows * cols / 20, "{hits} detections at Pfa 1e-2");

    let mut cube = Array3::from_shape_simple_fn((rows, 32, cols), || (-uniform().ln()).sqrt() as f32);
    cube[[30, 5, 20]] = 100.0;
    let cube_path = tmp.path().join("cube.npy");
    radar_ogm::npy::write(&cube_path, &cube).unwrap();
    let det_path = tmp.path().join("det.npy");
    ok([OsStr::new("detect"), OsStr::new("--cube"), p(&cube_path), OsStr::new("--out"), p(&det_path)]);
    let det: Array2<i32> = radar_ogm::npy::read(&det_path).unwrap();
    assert_eq!(det.ncols(), 3);
    assert!(det.outer_iter().any(|row| row.to_vec() == [30, 5, 20]), "{det:?}");

    map[[3, 4]] = f32::NAN;
    let nan_path = tmp.path().join("nan_map.npy");
    radar_ogm::npy::write(&nan_path, &map).unwrap();
    let never = tmp.path().join("never.npy");
    fails(
        [OsStr::new("detect"), OsStr::new("--power-map"), p(&nan_path), OsStr::new("--out"), p(&never)],
        &["nan_map.npy"],
    );
    assert!(!never.exists());
}

#[test]
fn prepare_refuses_a_missing_dataset_naming_it() {
    let tmp = tempfile::tempdir().unwrap();
    let (missing, out) = (tmp.path().join("no-radelft-here"), tmp.path().join("prepared"));
    fails(
        [
            OsStr::new("prepare"),
            OsStr::new("--radelft"),
            p(&missing),
            OsStr::new("--out"),
            p(&out),
            OsStr::new("--quiet"),
        ],
        &["no-radelft-here"],
    );
    assert!(files_in(&out).is_empty(), "nothing prepared: {:?}", files_in(&out));
}
