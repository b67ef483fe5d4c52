//! The bad-input corpus (issue 16): every input format the `radar-ogm` command reads, broken in
//! every way the issue lists, run through the real binary.
//!
//! The corpus is generated here, at test time, into a temporary folder (or into
//! `$RADAR_OGM_BAD_INPUTS_DIR` when set, to keep it, e.g. as fuzzing seeds); nothing is committed.
//! Each case states the documented outcome:
//!
//! * a refused input exits with status 1 (not 101 = panic, not 134 = abort) and its message
//!   (`error: …` on stderr) names the file (or the field) and the problem — every phrase in
//!   `expect` must appear, none in `forbid` may (raw library wording, a repeated OS error, …);
//! * a valid but unusual input (Fortran order, big endian) exits with status 0;
//! * every run is bounded: killed after [`TIME_LIMIT`] (a failure), and run with its data
//!   segment limited to [`MEMORY_LIMIT_BYTES`] (`ulimit -d`, i.e. `RLIMIT_DATA`: heap and
//!   anonymous mappings), so an input that makes the binary allocate what a header declares
//!   aborts the run and fails the case. The peak resident memory (VmHWM, sampled from
//!   `/proc`) of every case is printed.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use nalgebra::Isometry3;
use ndarray::{Array1, Array2, Array3};
use radar_ogm::dataset::{write_labels, SceneMeta, SceneWriter};
use radar_ogm::npy::{self, Dtype, WriteOptions};
use radar_ogm::{AdcFrame, FirstReturn, LidarSweep, PointCloud, PolarGeometry, RdaCube, SensorConfig, ValidMask};

/// Wall-clock bound of one case (a debug binary on a loaded 2-core machine; the slowest
/// valid case, a compact ADC frame through the frontend, takes well under a second).
const TIME_LIMIT: Duration = Duration::from_secs(20);
/// Data-segment bound of one case: 1 GiB. The largest legitimate allocation of a case is a
/// compact cube (1 MiB); an allocation of a declared (1e5, 1e3, 1e3) f32 cube is 400 GB.
const MEMORY_LIMIT_BYTES: u64 = 1 << 30;

const BIN: &str = env!("CARGO_BIN_EXE_radar-ogm");

/// What a case must do.
#[derive(Clone, Debug)]
enum Outcome {
    /// Exit status 1 with every phrase on stderr.
    Refused(Vec<String>),
    /// Exit status 0.
    Accepted,
}

struct Case {
    name: String,
    args: Vec<String>,
    outcome: Outcome,
    /// Phrases that must not appear on stderr.
    forbid: Vec<String>,
    /// Run after the command: checks on what it left on disk (partial outputs).
    after: Option<Box<dyn Fn() -> Result<(), String>>>,
}

/// Phrases no message may contain: raw ndarray-npy wording and doubled OS errors.
const ALWAYS_FORBIDDEN: &[&str] = &["NDIM = Some", "failed to fill whole buffer", "panicked", "expected shape a "];

/// "non-finite value -1": a finite value called non-finite.
fn calls_finite_non_finite(stderr: &str) -> bool {
    stderr.match_indices("non-finite value ").any(|(i, m)| {
        let rest = stderr[i + m.len()..].trim_start_matches('-');
        rest.starts_with(|c: char| c.is_ascii_digit())
    })
}

struct Corpus {
    root: PathBuf,
    cases: Vec<Case>,
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

impl Corpus {
    fn path(&self, rel: &str) -> PathBuf {
        let p = self.root.join(rel);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent).unwrap();
        }
        p
    }

    fn refused(&mut self, name: &str, args: Vec<String>, expect: &[&str]) {
        self.cases.push(Case {
            name: name.into(),
            args,
            outcome: Outcome::Refused(strings(expect)),
            forbid: vec![],
            after: None,
        });
    }

    fn accepted(&mut self, name: &str, args: Vec<String>) {
        self.cases.push(Case { name: name.into(), args, outcome: Outcome::Accepted, forbid: vec![], after: None });
    }

    fn last(&mut self) -> &mut Case {
        self.cases.last_mut().unwrap()
    }
}

// ---------------------------------------------------------------------------------------------
// Raw file builders.

/// An npy file: a header declaring `descr`/`shape`/order, then `data` (whatever the header says).
fn npy_raw(dtype: Dtype, shape: &[usize], options: WriteOptions, data: &[u8]) -> Vec<u8> {
    let mut bytes = npy::header_bytes(dtype, shape, options);
    bytes.extend_from_slice(data);
    bytes
}

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// The classes every `.npy` input goes through, from one valid file of element type `dtype`:
/// (case suffix, bytes, outcome phrases). `shape` is the valid shape; `wrong_shape` one the
/// reader must refuse; `nan_at`: where a NaN lands, as the message names it (None: the format
/// has no finiteness rule).
struct NpyClasses<'a> {
    valid: &'a [u8],
    dtype: Dtype,
    shape: &'a [usize],
    wrong_shape: &'a [usize],
    huge_shape: &'a [usize],
}

fn npy_class_files(c: &NpyClasses<'_>) -> Vec<(&'static str, Vec<u8>, Vec<&'static str>)> {
    let header_len = npy::header_bytes(c.dtype, c.shape, WriteOptions::default()).len();
    let data = &c.valid[header_len..];
    let other = if c.dtype == Dtype::F64 { Dtype::F32 } else { Dtype::F64 };
    let mut wrong_dtype_data = data.to_vec();
    wrong_dtype_data.extend_from_slice(data);
    let item = c.dtype.item_size();
    let n = data.len() / item;
    let wrong_len = c.wrong_shape.iter().product::<usize>() * item;
    let v = vec![
        ("empty", vec![], vec!["not an npy file", "shorter than the 8-byte npy preamble"]),
        ("truncated-header", c.valid[..12].to_vec(), vec!["npy header is truncated"]),
        ("truncated-data", c.valid[..c.valid.len() - 3].to_vec(), vec!["truncated", "data bytes"]),
        ("trailing-bytes", [c.valid, &[0u8; 8]].concat(), vec!["trailing bytes"]),
        ("wrong-magic", [b"\x93NUMPZ".as_slice(), &c.valid[6..]].concat(), vec!["npy magic"]),
        ("bad-version", [&c.valid[..6], &[9u8, 0], &c.valid[8..]].concat(), vec!["format version 9"]),
        (
            "wrong-dtype",
            npy_raw(other, c.shape, WriteOptions::default(), &wrong_dtype_data[..n * other.item_size()]),
            vec!["element type", other.numpy_name()],
        ),
        (
            "unsupported-dtype",
            [
                b"\x93NUMPY\x01\x00".as_slice(),
                &{
                    let dict =
                        format!("{{'descr': '<U8', 'fortran_order': False, 'shape': ({},), }}{}\n", n, " ".repeat(40));
                    let mut h = (dict.len() as u16).to_le_bytes().to_vec();
                    h.extend_from_slice(dict.as_bytes());
                    h
                },
                data,
            ]
            .concat(),
            vec!["`<U8` is not supported"],
        ),
        (
            "wrong-shape",
            npy_raw(c.dtype, c.wrong_shape, WriteOptions::default(), &vec![0u8; wrong_len]),
            vec!["expected"],
        ),
        ("huge-declared-shape", npy_raw(c.dtype, c.huge_shape, WriteOptions::default(), data), vec!["truncated"]),
        (
            "overflowing-shape",
            {
                let mut shape = c.shape.to_vec();
                shape[0] = usize::MAX / 2;
                npy_raw(c.dtype, &shape, WriteOptions::default(), data)
            },
            vec!["more elements than can be addressed"],
        ),
    ];
    v
}

/// Valid files in the two other layouts numpy writes: Fortran order and big endian (read).
fn npy_layouts<T: npy::NpyElement, D: ndarray::Dimension>(
    array: &ndarray::Array<T, D>,
) -> Vec<(&'static str, Vec<u8>)> {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.npy");
    let mut out = vec![];
    for (name, opts) in [
        ("fortran-order", WriteOptions { fortran_order: true, big_endian: false }),
        ("big-endian", WriteOptions { fortran_order: false, big_endian: true }),
    ] {
        npy::write_with(&p, array, opts).unwrap();
        out.push((name, std::fs::read(&p).unwrap()));
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Valid inputs.

fn compact_sensor() -> SensorConfig {
    SensorConfig::by_name("compact").unwrap()
}

/// A small cube for `detect --cube` (windows of the defaults fit: D > 16 for the circular
/// Doppler window, R and A ≥ 10).
fn small_cube(seed: u32) -> Array3<f32> {
    let (r, d, a) = (24, 20, 24);
    let mut x = seed.wrapping_mul(2654435761).wrapping_add(12345);
    Array3::from_shape_fn((r, d, a), |_| {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        (x % 1000) as f32 / 100.0
    })
}

/// A LiDAR sweep Patchwork++ can segment: a ground grid and a wall (LiDAR frame, z = −1.7 m road).
fn sweep_points() -> Vec<[f32; 4]> {
    let mut points = Vec::new();
    for i in 0..40 {
        for j in 0..20 {
            let (x, y) = (2.0 + i as f32 * 0.5, -5.0 + j as f32 * 0.5);
            points.push([x, y, -1.7, 0.3]);
        }
    }
    for k in 0..10 {
        for j in 0..20 {
            points.push([12.0, -5.0 + j as f32 * 0.5, -1.5 + k as f32 * 0.2, 0.8]);
        }
    }
    points
}

/// A compact scene folder of `frames` frames: cubes, timestamps, poses, sweeps, labels.
fn write_scene(dir: &Path, frames: usize) {
    let g = PolarGeometry::compact();
    let mut meta = SceneMeta::new("bad-inputs", g.clone(), frames);
    meta.sensor = Some(compact_sensor());
    let mut w = SceneWriter::create(dir, meta).unwrap();
    let mut cube = RdaCube::zeros(&g);
    cube.view_mut().fill(0.5);
    for t in 0..frames {
        let pose = Isometry3::translation(t as f64, 0.0, 0.0);
        w.push_frame(&cube, 0.1 * t as f64, &pose).unwrap();
        let sweep = LidarSweep { timestamp: 0.1 * t as f64, cloud: PointCloud::new(sweep_points()).unwrap() };
        w.push_lidar(t, &sweep).unwrap();
    }
    w.finish().unwrap();
    let a = g.azimuth_bins();
    let fr: Vec<FirstReturn> = (0..frames).map(|_| FirstReturn::all_no_hit(a, g.range_bins())).collect();
    write_labels(dir, &fr, &ValidMask::from_geometry(&g)).unwrap();
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let dest = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &dest);
        } else {
            std::fs::copy(e.path(), dest).unwrap();
        }
    }
}

fn evaluate_args(scene: &Path) -> Vec<String> {
    strings(&["evaluate", "--estimator", "always-no-hit", "--quiet", "--scene"]).into_iter().chain([s(scene)]).collect()
}

// ---------------------------------------------------------------------------------------------
// The corpus.

/// Builds the command line for (input file, output folder).
type Cmd = Box<dyn Fn(&Path, &Path) -> Vec<String>>;
/// An `.npy` input format: name, a valid file, its dtype, its shape, a shape the reader refuses,
/// a huge declared shape, and the command that reads it.
type FormatRow = (&'static str, Vec<u8>, Dtype, Vec<usize>, Vec<usize>, Vec<usize>, Cmd);

fn build(root: &Path) -> Corpus {
    let mut c = Corpus { root: root.to_path_buf(), cases: vec![] };
    let sensor = compact_sensor();

    // --- every .npy input format, every class --------------------------------------------
    let mut adc = AdcFrame::zeros(&sensor).data;
    for ((n, l, v), x) in adc.indexed_iter_mut() {
        (x.re, x.im) = ((n + l) as f32 * 0.01, v as f32 * 0.01);
    }
    let cube = small_cube(1);
    let map = Array2::<f32>::from_shape_fn((24, 24), |(r, a)| ((r * 7 + a * 3) % 11) as f32);
    let scan = Array2::<f32>::from_shape_vec((sweep_points().len(), 4), sweep_points().concat()).unwrap();
    let adc_shape = [adc.dim().0, adc.dim().1, adc.dim().2];
    let formats: Vec<FormatRow> = vec![
        (
            "adc",
            {
                let p = c.path("valid/adc.npy");
                npy::write(&p, &adc).unwrap();
                std::fs::read(&p).unwrap()
            },
            Dtype::Complex64,
            adc_shape.to_vec(),
            vec![adc_shape[0], adc_shape[1] + 1, adc_shape[2]],
            vec![100_000, 1_000, 1_000],
            Box::new(|input, out| {
                strings(&["frontend", "--sensor", "compact", "--adc", &s(input), "--out", &s(&out.join("cube.npy"))])
            }),
        ),
        (
            "cube",
            {
                let p = c.path("valid/cube.npy");
                npy::write(&p, &cube).unwrap();
                std::fs::read(&p).unwrap()
            },
            Dtype::F32,
            vec![24, 20, 24],
            vec![24, 20],
            vec![100_000, 1_000, 1_000],
            Box::new(|input, out| strings(&["detect", "--cube", &s(input), "--out", &s(&out.join("det.npy"))])),
        ),
        (
            "power-map",
            {
                let p = c.path("valid/map.npy");
                npy::write(&p, &map).unwrap();
                std::fs::read(&p).unwrap()
            },
            Dtype::F32,
            vec![24, 24],
            vec![24, 24, 1],
            vec![3_000_000_000, 3],
            Box::new(|input, out| strings(&["detect", "--power-map", &s(input), "--out", &s(&out.join("mask.npy"))])),
        ),
        (
            "lidar-npy",
            {
                let p = c.path("valid/scan.npy");
                npy::write(&p, &scan).unwrap();
                std::fs::read(&p).unwrap()
            },
            Dtype::F32,
            vec![scan.dim().0, 4],
            vec![scan.dim().0, 5],
            vec![3_000_000_000, 4],
            Box::new(|input, out| strings(&["ground", "--in", &s(input), "--out", &s(&out.join("mask.npy"))])),
        ),
    ];
    for (format, valid, dtype, shape, wrong_shape, huge_shape, cmd) in &formats {
        let classes = NpyClasses { valid, dtype: *dtype, shape, wrong_shape, huge_shape };
        for (class, bytes, mut expect) in npy_class_files(&classes) {
            // The frontend's ADC reader (radar_ogm_frontend::io) checks the shape against the
            // sensor first and words dtype and length errors its own way.
            if *format == "adc" {
                match class {
                    "trailing-bytes" => expect = vec!["393224 data bytes, expected 393216"],
                    "wrong-dtype" => expect = vec!["wrong dtype `<f8`", "expected complex64"],
                    "huge-declared-shape" => {
                        expect = vec!["wrong shape (100000, 1000, 1000)", "expected (128, 32, 12)"]
                    }
                    _ => {}
                }
            }
            let input = c.path(&format!("{format}/{class}.npy"));
            std::fs::write(&input, bytes).unwrap();
            let out = c.path(&format!("{format}/{class}.out/x")).parent().unwrap().to_path_buf();
            let mut e = vec![format!("{class}.npy")];
            e.extend(expect.iter().map(|x| x.to_string()));
            let e: Vec<&str> = e.iter().map(String::as_str).collect();
            c.refused(&format!("{format}: {class}"), cmd(&input, &out), &e);
            let out_file = out.clone();
            c.last().after = Some(Box::new(move || {
                let left: Vec<_> =
                    std::fs::read_dir(&out_file).map(|d| d.flatten().map(|e| e.path()).collect()).unwrap_or_default();
                if left.is_empty() {
                    Ok(())
                } else {
                    Err(format!("a refused input left output files: {left:?}"))
                }
            }));
        }
        let out = c.path(&format!("{format}/layouts.out/x")).parent().unwrap().to_path_buf();
        let layouts = match *format {
            "adc" => npy_layouts(&adc),
            "cube" => npy_layouts(&cube),
            "power-map" => npy_layouts(&map),
            _ => npy_layouts(&scan),
        };
        for (layout, bytes) in layouts {
            let input = c.path(&format!("{format}/{layout}.npy"));
            std::fs::write(&input, bytes).unwrap();
            c.accepted(&format!("{format}: {layout} (valid, read)"), cmd(&input, &out));
        }
    }

    // --- NaN / Inf / negative values, reported where they are ------------------------------
    let mut nan_cube = small_cube(2);
    nan_cube[[2, 3, 4]] = f32::NAN;
    let p = c.path("cube/nan.npy");
    npy::write(&p, &nan_cube).unwrap();
    c.refused(
        "cube: NaN at its cube index",
        strings(&["detect", "--cube", &s(&p), "--out", &s(&c.path("cube/nan.out.npy"))]),
        &["nan.npy", "non-finite value NaN", "(range 2, doppler 3, azimuth 4)"],
    );
    let mut neg_cube = small_cube(3);
    neg_cube[[5, 1, 7]] = -1.0;
    let p = c.path("cube/negative.npy");
    npy::write(&p, &neg_cube).unwrap();
    c.refused(
        "cube: negative magnitude at its cube index",
        strings(&["detect", "--cube", &s(&p), "--out", &s(&c.path("cube/negative.out.npy"))]),
        &["negative.npy", "value -1", "(range 5, doppler 1, azimuth 7)", "must be ≥ 0"],
    );
    let mut inf_map = map.clone();
    inf_map[[3, 9]] = f32::INFINITY;
    let p = c.path("power-map/inf.npy");
    npy::write(&p, &inf_map).unwrap();
    c.refused(
        "power map: +inf",
        strings(&["detect", "--power-map", &s(&p), "--out", &s(&c.path("power-map/inf.out.npy"))]),
        &["inf.npy", "non-finite value inf", "(row 3, column 9)"],
    );
    let mut nan_adc = adc.clone();
    nan_adc[[1, 2, 3]].re = f32::NAN;
    let p = c.path("adc/nan.npy");
    npy::write(&p, &nan_adc).unwrap();
    c.refused(
        "adc: NaN sample",
        strings(&["frontend", "--sensor", "compact", "--adc", &s(&p), "--out", &s(&c.path("adc/nan.out.npy"))]),
        &["nan.npy", "(sample 1, loop 2, channel 3)"],
    );
    // Finite but beyond any ADC's range: the chain's output would overflow f32 (found by the
    // `adc_file` fuzz target: 1e30 gave infinite magnitudes).
    let mut huge_adc = adc.clone();
    huge_adc[[4, 0, 5]].im = 1e30;
    let p = c.path("adc/huge.npy");
    npy::write(&p, &huge_adc).unwrap();
    c.refused(
        "adc: finite sample beyond MAX_ADC_SAMPLE",
        strings(&["frontend", "--sensor", "compact", "--adc", &s(&p), "--out", &s(&c.path("adc/huge.out.npy"))]),
        &["huge.npy", "(sample 4, loop 0, channel 5)", "MAX_ADC_SAMPLE"],
    );
    let mut nan_scan = scan.clone();
    nan_scan[[7, 1]] = f32::NAN;
    let p = c.path("lidar-npy/nan.npy");
    npy::write(&p, &nan_scan).unwrap();
    c.refused(
        "lidar npy: NaN coordinate",
        strings(&["ground", "--in", &s(&p), "--out", &s(&c.path("lidar-npy/nan.out.npy"))]),
        &["nan.npy", "point 7"],
    );

    // --- raw ADC and KITTI .bin ------------------------------------------------------------
    let raw_len = sensor.samples_per_chirp * sensor.chirp_loops * sensor.virtual_channels() * 8;
    for (class, bytes, expect) in [
        ("empty", vec![], vec!["empty.bin"]),
        ("truncated", vec![0u8; raw_len - 4], vec!["truncated.bin", &*format!("{}", raw_len - 4)]),
        ("too-long", vec![0u8; raw_len + 8], vec!["too-long.bin"]),
    ] {
        let p = c.path(&format!("adc-raw/{class}.bin"));
        std::fs::write(&p, bytes).unwrap();
        let expect: Vec<&str> = expect.to_vec();
        c.refused(
            &format!("adc raw: {class}"),
            strings(&["frontend", "--sensor", "compact", "--adc", &s(&p), "--out", &s(&c.path("adc-raw/out.npy"))]),
            &expect,
        );
    }
    let kitti = f32_bytes(&sweep_points().concat());
    let mut kitti_nan = kitti.clone();
    kitti_nan[16 * 3 + 4..16 * 3 + 8].copy_from_slice(&f32::NAN.to_le_bytes());
    for (class, bytes, expect) in [
        ("empty", vec![], vec!["empty.bin", "no points", "empty KITTI .bin"]),
        ("truncated", kitti[..kitti.len() - 5].to_vec(), vec!["truncated.bin", "not a multiple of 16"]),
        ("nan", kitti_nan, vec!["nan.bin", "point 3", "non-finite"]),
    ] {
        let p = c.path(&format!("kitti/{class}.bin"));
        std::fs::write(&p, bytes).unwrap();
        c.refused(
            &format!("kitti: {class}"),
            strings(&["ground", "--in", &s(&p), "--out", &s(&c.path(&format!("kitti/{class}.out.npy")))]),
            &expect,
        );
    }
    let p = c.path("kitti/missing.bin");
    c.refused(
        "kitti: missing file, OS error once",
        strings(&["ground", "--in", &s(&p), "--out", &s(&c.path("kitti/missing.out.npy"))]),
        &["missing.bin", "No such file or directory"],
    );
    c.last().forbid = strings(&["No such file or directory (os error 2): No such file"]);

    // --- JSON configurations ---------------------------------------------------------------
    let sensor_json = serde_json::to_value(&sensor).unwrap();
    let adc_in = c.root.join("valid/adc.npy");
    let sensor_case = |c: &mut Corpus, name: &str, edit: &dyn Fn(&mut serde_json::Value), expect: &[&str]| {
        let mut v = sensor_json.clone();
        edit(&mut v);
        let p = c.path(&format!("sensor/{name}.json"));
        std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
        let mut e = vec![format!("{name}.json")];
        e.extend(expect.iter().map(|x| x.to_string()));
        let e: Vec<&str> = e.iter().map(String::as_str).collect();
        c.refused(
            &format!("sensor json: {name}"),
            strings(&["frontend", "--sensor", &s(&p), "--adc", &s(&adc_in), "--out", &s(&c.path("sensor/out.npy"))]),
            &e,
        );
    };
    sensor_case(
        &mut c,
        "range-crop-near-max",
        &|v| v["range_crop"]["start"] = serde_json::json!(u64::MAX - 2),
        &["range_crop"],
    );
    sensor_case(
        &mut c,
        "samples-2pow30",
        &|v| v["samples_per_chirp"] = serde_json::json!(1u64 << 30),
        &["samples_per_chirp", "1073741824"],
    );
    sensor_case(
        &mut c,
        "wrong-type-nested",
        &|v| v["range_crop"]["start"] = serde_json::json!("three"),
        &["field range_crop.start", "invalid type: string \"three\""],
    );
    sensor_case(
        &mut c,
        "unknown-field",
        &|v| v["chirp_slop"] = serde_json::json!(1.0),
        &["unknown field `chirp_slop`"],
    );
    sensor_case(
        &mut c,
        "nan-like-string",
        &|v| v["sample_rate_hz"] = serde_json::json!("NaN"),
        &["invalid type: string \"NaN\", expected f64"],
    );
    sensor_case(&mut c, "negative-rate", &|v| v["sample_rate_hz"] = serde_json::json!(-1.0), &["sample_rate_hz", "-1"]);
    let p = c.path("sensor/not-json.json");
    std::fs::write(&p, "{ \"name\": ").unwrap();
    c.refused(
        "sensor json: truncated",
        strings(&["frontend", "--sensor", &s(&p), "--adc", &s(&adc_in), "--out", &s(&c.path("sensor/out.npy"))]),
        &["not-json.json", "EOF"],
    );
    let json_cases: Vec<(&str, &str, Vec<String>, Vec<&str>)> = vec![
        (
            "patchwork-num-iter-1e8",
            r#"{"num_iter": 100000000}"#,
            strings(&[
                "ground",
                "--in",
                &s(&c.root.join("valid/scan.npy")),
                "--out",
                &s(&c.root.join("json/pw.out.npy")),
                "--params",
            ]),
            vec!["num_iter", "100000000"],
        ),
        (
            "patchwork-unknown",
            r#"{"num_iters": 3}"#,
            strings(&[
                "ground",
                "--in",
                &s(&c.root.join("valid/scan.npy")),
                "--out",
                &s(&c.root.join("json/pw.out.npy")),
                "--params",
            ]),
            vec!["unknown field `num_iters`"],
        ),
        (
            "frontend-params-unknown",
            r#"{"tdma": false}"#,
            strings(&[
                "frontend",
                "--sensor",
                "compact",
                "--adc",
                &s(&adc_in),
                "--out",
                &s(&c.root.join("json/fe.out.npy")),
                "--params",
            ]),
            vec!["unknown field `tdma`"],
        ),
        (
            "estimator-config-unknown",
            r#"{"kind": "cfar-ism", "params": null, "parms": {}}"#,
            vec![],
            vec!["unknown field `parms`"],
        ),
    ];
    let scene = c.root.join("scene/valid");
    write_scene(&scene, 3);
    for (name, text, args, expect) in json_cases {
        let p = c.path(&format!("json/{name}.json"));
        std::fs::write(&p, text).unwrap();
        let args = if args.is_empty() {
            strings(&["evaluate", "--quiet", "--estimator", "cfar-ism", "--scene", &s(&scene), "--config"])
        } else {
            args
        };
        let mut e = vec![format!("{name}.json")];
        e.extend(expect.iter().map(|x| x.to_string()));
        let e: Vec<&str> = e.iter().map(String::as_str).collect();
        c.refused(&format!("json: {name}"), args.into_iter().chain([s(&p)]).collect(), &e);
    }
    c.refused(
        "detect: train range near usize::MAX",
        strings(&[
            "detect",
            "--power-map",
            &s(&c.root.join("valid/map.npy")),
            "--out",
            &s(&c.root.join("json/det.out.npy")),
            "--train-range",
            "18446744073709551615",
            "--guard-range",
            "1",
            "--rank",
            "5",
        ]),
        &["train_range", "overflow"],
    );

    // --- scene folders -----------------------------------------------------------------------
    c.accepted("scene: valid", evaluate_args(&scene));
    let scene_case = |c: &mut Corpus, name: &str, edit: &dyn Fn(&Path), expect: &[&str]| {
        let dir = c.root.join(format!("scene/{name}"));
        copy_dir(&scene, &dir);
        edit(&dir);
        c.refused(&format!("scene: {name}"), evaluate_args(&dir), expect);
    };
    let meta_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scene.join("scene.json")).unwrap()).unwrap();
    let edit_meta = |edit: fn(&mut serde_json::Value)| {
        let mut m = meta_json.clone();
        edit(&mut m);
        move |dir: &Path| std::fs::write(dir.join("scene.json"), serde_json::to_string(&m).unwrap()).unwrap()
    };
    scene_case(
        &mut c,
        "scene-json-unknown-field",
        &edit_meta(|m| m["frame_count"] = 3.into()),
        &["scene.json", "unknown field `frame_count`"],
    );
    scene_case(
        &mut c,
        "geometry-1e12-azimuth-bins",
        &edit_meta(|m| m["geometry"]["azimuth_bins"] = serde_json::json!(1_000_000_000_000u64)),
        &["scene.json", "azimuth_bins", "1000000000000"],
    );
    scene_case(
        &mut c,
        "geometry-unknown-field",
        &edit_meta(|m| m["geometry"]["azimuth_binz"] = 3.into()),
        &["scene.json", "unknown field `azimuth_binz`"],
    );
    scene_case(
        &mut c,
        "frames-more-than-cubes",
        &edit_meta(|m| m["frames"] = 4.into()),
        &["cubes.npy", "(4, 128, 32, 64)"],
    );
    scene_case(
        &mut c,
        "scene-json-empty",
        &|d| std::fs::write(d.join("scene.json"), "").unwrap(),
        &["scene.json", "EOF"],
    );
    scene_case(
        &mut c,
        "scene-json-missing",
        &|d| std::fs::remove_file(d.join("scene.json")).unwrap(),
        &["scene.json", "No such file"],
    );
    c.last().forbid = strings(&["(os error 2): No such file"]);
    scene_case(
        &mut c,
        "cubes-truncated",
        &|d| {
            let b = std::fs::read(d.join("cubes.npy")).unwrap();
            std::fs::write(d.join("cubes.npy"), &b[..b.len() - 1]).unwrap();
        },
        &["cubes.npy", "truncated"],
    );
    scene_case(
        &mut c,
        "cubes-big-endian",
        &|d| {
            let mut b = std::fs::read(d.join("cubes.npy")).unwrap();
            let at = b.windows(3).position(|w| w == b"<f4").unwrap();
            b[at] = b'>';
            std::fs::write(d.join("cubes.npy"), b).unwrap();
        },
        &["cubes.npy", "expected little-endian C-order float32", "`>f4`"],
    );
    let write_ts =
        |ts: Vec<f64>| move |d: &Path| npy::write(&d.join("timestamps.npy"), &Array1::from(ts.clone())).unwrap();
    scene_case(
        &mut c,
        "timestamps-backwards",
        &write_ts(vec![0.0, 0.2, 0.1]),
        &["timestamps.npy", "strictly increasing", "frame 2", "goes back"],
    );
    scene_case(
        &mut c,
        "timestamps-duplicated",
        &write_ts(vec![0.0, 0.1, 0.1]),
        &["timestamps.npy", "frame 2", "repeats"],
    );
    scene_case(&mut c, "timestamps-nan", &write_ts(vec![0.0, f64::NAN, 0.2]), &["timestamps.npy", "frame 1", "NaN"]);
    scene_case(
        &mut c,
        "timestamps-too-few",
        &write_ts(vec![0.0, 0.1]),
        &["timestamps.npy", "2 timestamps for 3 frames"],
    );
    scene_case(
        &mut c,
        "timestamps-wrong-dtype",
        &|d| npy::write(&d.join("timestamps.npy"), &Array1::from(vec![0.0f32, 0.1, 0.2])).unwrap(),
        &["timestamps.npy", "element type is float32", "expected float64"],
    );
    let edit_poses = |edit: fn(&mut Array2<f64>)| {
        move |d: &Path| {
            let mut p: Array2<f64> = npy::read(&d.join("poses.npy")).unwrap();
            edit(&mut p);
            npy::write(&d.join("poses.npy"), &p).unwrap();
        }
    };
    scene_case(
        &mut c,
        "poses-zero-quaternion",
        &edit_poses(|p| p.row_mut(1).slice_mut(ndarray::s![3..]).fill(0.0)),
        &["poses.npy row 1", "quaternion", "norm"],
    );
    scene_case(
        &mut c,
        "poses-odometry-gap-nan",
        &edit_poses(|p| p[[2, 0]] = f64::NAN),
        &["poses.npy row 2", "non-finite value NaN"],
    );
    scene_case(
        &mut c,
        "poses-wrong-shape",
        &|d| npy::write(&d.join("poses.npy"), &Array2::<f64>::zeros((3, 6))).unwrap(),
        &["poses.npy", "expected (3, 7)"],
    );
    scene_case(
        &mut c,
        "lidar-without-radar",
        &|d| std::fs::copy(d.join("lidar/000000.npy"), d.join("lidar/000007.npy")).map(|_| ()).unwrap(),
        &["000007.npy", "frame 7", "3 radar frame"],
    );
    scene_case(
        &mut c,
        "first-return-wrong-shape",
        &|d| npy::write(&d.join("first_return.npy"), &Array2::<i16>::zeros((2, 64))).unwrap(),
        &["first_return.npy", "expected (3, 64)"],
    );
    scene_case(
        &mut c,
        "first-return-out-of-range",
        &|d| npy::write(&d.join("first_return.npy"), &Array2::<i16>::from_elem((3, 64), 500)).unwrap(),
        &["first_return.npy", "frame 0", "value 500 at azimuth column 0", "0..=128"],
    );
    // A valid Fortran-order poses.npy (np.asfortranarray + np.save) is read.
    let fortran = c.root.join("scene/poses-fortran");
    copy_dir(&scene, &fortran);
    let poses: Array2<f64> = npy::read(&fortran.join("poses.npy")).unwrap();
    npy::write_with(&fortran.join("poses.npy"), &poses, WriteOptions { fortran_order: true, big_endian: false })
        .unwrap();
    c.accepted("scene: poses.npy in Fortran order (valid, read)", evaluate_args(&fortran));

    // --- partial outputs ---------------------------------------------------------------------
    // frontend, directory mode: a good frame then a bad one; nothing of the run is left.
    let frames_dir = c.path("partial/adc/x").parent().unwrap().to_path_buf();
    std::fs::copy(c.root.join("valid/adc.npy"), frames_dir.join("000000.npy")).unwrap();
    std::fs::write(frames_dir.join("000001.npy"), b"\x93NUMPY").unwrap();
    let fe_out = c.root.join("partial/frontend-out");
    c.refused(
        "frontend directory mode: a bad frame after a good one",
        strings(&["frontend", "--sensor", "compact", "--adc", &s(&frames_dir), "--out", &s(&fe_out)]),
        &["000001.npy"],
    );
    let fe_out2 = fe_out.clone();
    c.last().after = Some(Box::new(move || {
        if fe_out2.exists() {
            Err(format!("{} was left behind: {:?}", fe_out2.display(), std::fs::read_dir(&fe_out2).unwrap().count()))
        } else {
            Ok(())
        }
    }));
    // ground, directory mode into an existing folder: its other files stay, no mask appears.
    let ground_out = c.path("partial/ground-out/keep.txt").parent().unwrap().to_path_buf();
    std::fs::write(ground_out.join("keep.txt"), "earlier").unwrap();
    c.refused(
        "ground directory mode: a bad scan after a good one",
        strings(&[
            "ground",
            "--out",
            &s(&ground_out),
            "--in",
            &s(&c.root.join("valid/scan.npy")),
            &s(&c.root.join("kitti/empty.bin")),
        ]),
        &["empty.bin", "no points"],
    );
    let g2 = ground_out.clone();
    c.last().after = Some(Box::new(move || {
        let names: Vec<String> =
            std::fs::read_dir(&g2).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
        if names == ["keep.txt"] {
            Ok(())
        } else {
            Err(format!("ground left {names:?} (expected only keep.txt)"))
        }
    }));
    // label --write-intermediate with a bad sweep in frame 1: the old labels stay, no intermediates.
    let label_scene = c.root.join("partial/label-scene");
    copy_dir(&scene, &label_scene);
    npy::write(&label_scene.join("lidar/000001.npy"), &Array2::<f32>::zeros((5, 5))).unwrap();
    let before = std::fs::read(label_scene.join("first_return.npy")).unwrap();
    c.refused(
        "label --write-intermediate: a bad sweep in frame 1",
        strings(&["label", "--quiet", "--write-intermediate", "--scene", &s(&label_scene)]),
        &["000001.npy", "(N, 4) or (N, 3)"],
    );
    let ls = label_scene.clone();
    c.last().after = Some(Box::new(move || {
        if ls.join("labels_intermediate").exists() {
            return Err("labels_intermediate/ was left behind".into());
        }
        if std::fs::read(ls.join("first_return.npy")).unwrap() != before {
            return Err("first_return.npy was changed".into());
        }
        Ok(())
    }));
    // label --out DIR: the labels go there, the scene's own stay as they were.
    let label_out = c.root.join("partial/label-out");
    let scene_fr = std::fs::read(scene.join("first_return.npy")).unwrap();
    c.accepted(
        "label --out DIR (valid): the scene folder is untouched",
        strings(&["label", "--quiet", "--write-intermediate", "--scene", &s(&scene), "--out", &s(&label_out)]),
    );
    let (lo, sc) = (label_out.clone(), scene.clone());
    c.last().after = Some(Box::new(move || {
        for f in [
            "first_return.npy",
            "valid_mask.npy",
            "labels_intermediate/planes.json",
            "labels_intermediate/ground/000002.npy",
        ] {
            if !lo.join(f).exists() {
                return Err(format!("label --out did not write {f}"));
            }
        }
        if std::fs::read(sc.join("first_return.npy")).unwrap() != scene_fr || sc.join("labels_intermediate").exists() {
            return Err("label --out changed the scene folder".into());
        }
        Ok(())
    }));
    c
}

// ---------------------------------------------------------------------------------------------
// Running a case.

struct Run {
    code: Option<i32>,
    signal: Option<i32>,
    stderr: String,
    elapsed: Duration,
    peak_rss_kib: u64,
    timed_out: bool,
}

fn vm_hwm_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn run(args: &[String]) -> Run {
    use std::os::unix::process::ExitStatusExt;
    let limit_kib = MEMORY_LIMIT_BYTES / 1024;
    let stderr_file = tempfile::NamedTempFile::new().unwrap();
    let start = Instant::now();
    // `ulimit -d` in a POSIX shell, then exec: the limit applies to the binary itself.
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -d {limit_kib} && exec \"$0\" \"$@\""))
        .arg(BIN)
        .args(args)
        .env("RUST_BACKTRACE", "0")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(stderr_file.reopen().unwrap())
        .spawn()
        .expect("spawn radar-ogm");
    let pid = child.id();
    let mut peak = 0;
    let mut timed_out = false;
    let status = loop {
        if let Some(kib) = vm_hwm_kib(pid) {
            peak = peak.max(kib);
        }
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > TIME_LIMIT {
            timed_out = true;
            let _ = child.kill();
            break child.wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    Run {
        code: status.code(),
        signal: status.signal(),
        stderr: std::fs::read_to_string(stderr_file.path()).unwrap_or_default(),
        elapsed: start.elapsed(),
        peak_rss_kib: peak,
        timed_out,
    }
}

fn check(case: &Case, r: &Run) -> Result<(), String> {
    if r.timed_out {
        return Err(format!("did not finish within {TIME_LIMIT:?} (killed)"));
    }
    if let Some(sig) = r.signal {
        return Err(format!("killed by signal {sig} (6 = abort, e.g. an allocation over the limit)"));
    }
    let expected_code = match case.outcome {
        Outcome::Refused(_) => 1,
        Outcome::Accepted => 0,
    };
    if r.code != Some(expected_code) {
        return Err(format!("exit status {:?}, expected {expected_code} (101 = panic)", r.code));
    }
    if let Outcome::Refused(phrases) = &case.outcome {
        let error_lines: Vec<&str> = r.stderr.lines().filter(|l| l.starts_with("error: ")).collect();
        if error_lines.len() != 1 {
            return Err(format!("expected one `error: …` line, found {}", error_lines.len()));
        }
        for p in phrases {
            if !r.stderr.contains(p.as_str()) {
                return Err(format!("the message lacks `{p}`"));
            }
        }
    }
    for p in case.forbid.iter().map(String::as_str).chain(ALWAYS_FORBIDDEN.iter().copied()) {
        if r.stderr.contains(p) {
            return Err(format!("the message contains `{p}`"));
        }
    }
    if calls_finite_non_finite(&r.stderr) {
        return Err("a finite value is called non-finite".into());
    }
    if let Some(after) = &case.after {
        after()?;
    }
    Ok(())
}

#[test]
fn every_bad_input_is_a_typed_error_in_bounded_time_and_memory() {
    let keep = std::env::var_os("RADAR_OGM_BAD_INPUTS_DIR").map(PathBuf::from);
    let temp = tempfile::tempdir().unwrap();
    let root = keep.unwrap_or_else(|| temp.path().to_path_buf());
    if root.exists() && root != temp.path() {
        std::fs::remove_dir_all(&root).unwrap();
    }
    std::fs::create_dir_all(&root).unwrap();
    let corpus = build(&root);
    let mut failures = Vec::new();
    let (mut max_rss, mut max_time) = (0u64, Duration::ZERO);
    for case in &corpus.cases {
        let r = run(&case.args);
        max_rss = max_rss.max(r.peak_rss_kib);
        max_time = max_time.max(r.elapsed);
        let verdict = check(case, &r);
        let msg = r.stderr.lines().find(|l| l.starts_with("error: ")).unwrap_or("").to_string();
        println!(
            "{:<62} {:>6.0} ms {:>7} KiB  {}  {}",
            case.name,
            r.elapsed.as_secs_f64() * 1e3,
            r.peak_rss_kib,
            if verdict.is_ok() { "ok  " } else { "FAIL" },
            msg
        );
        if let Err(why) = verdict {
            failures.push(format!("{}: {why}\n    args: {:?}\n    stderr: {}", case.name, case.args, r.stderr.trim()));
        }
    }
    println!(
        "{} cases; slowest {:.0} ms (limit {TIME_LIMIT:?}); largest peak RSS {max_rss} KiB (data limit {} MiB)",
        corpus.cases.len(),
        max_time.as_secs_f64() * 1e3,
        MEMORY_LIMIT_BYTES >> 20
    );
    assert!(corpus.cases.len() >= 60, "the corpus shrank to {} cases", corpus.cases.len());
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), corpus.cases.len(), failures.join("\n"));
}

/// `simulate` into a folder holding an earlier run: refused without `--force`; with it, the
/// earlier run's files are gone.
#[test]
fn simulate_refuses_an_earlier_run_unless_forced() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("data");
    let sim = |extra: &[&str]| {
        let mut args = strings(&[
            "simulate",
            "--scenes",
            "1",
            "--frames",
            "2",
            "--labels",
            "none",
            "--save-lidar",
            "false",
            "--out",
            &s(&out),
        ]);
        args.extend(strings(extra));
        run(&args)
    };
    let first = sim(&[]);
    assert_eq!(first.code, Some(0), "{}", first.stderr);
    let stale = out.join("scene_1/first_return.npy");
    npy::write(&stale, &Array2::<i16>::zeros((10, 64))).unwrap();
    let again = sim(&[]);
    assert_eq!(again.code, Some(1), "{}", again.stderr);
    assert!(again.stderr.contains("scene_1") && again.stderr.contains("--force"), "{}", again.stderr);
    assert!(stale.exists(), "a refused run must not touch the earlier one");
    let forced = sim(&["--force"]);
    assert_eq!(forced.code, Some(0), "{}", forced.stderr);
    assert!(!stale.exists(), "--force must remove the earlier run's files");
    let leftovers: Vec<_> = std::fs::read_dir(out.join("scene_1"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".partial-"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}
