//! The comparison (issue 14) on a tiny hand-written dataset: every row present with finite
//! metrics or an explicit skip; the oracle scores mIoU 1 / MAE 0 through the same path; an
//! outside prediction equal to the labels scores the same through `evaluate --pred`;
//! `report.json` parses back with exactly the stated fields; `--split loso` has one block per
//! scene and the macro row; the pictures are non-trivial.
//!
//! The ONNX rows run on the tiny random models of `training/export_test_models.py` when Python
//! (torch) and ONNX Runtime are there; otherwise they must be listed as skipped with the reason
//! (and in CI — `CI=true`, as `scripts/test-all.sh` sets — their absence is a failure).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use nalgebra::Isometry3;
use radar_ogm::bootstrap::BlockBootstrap;
use radar_ogm::dataset::{write_labels, SceneMeta, SceneWriter};
use radar_ogm::{FirstReturn, PolarGeometry, RdaCube, ValidMask};
use radar_ogm_cli::compare::{self, builtin_rows, CompareOptions, Report, SplitKind};

const FRAMES: usize = 8;
const SCENES: [usize; 3] = [1, 2, 6];

/// In CI a missing prerequisite fails the test (`radar_ogm::testkit::in_ci`).
fn required() -> bool {
    radar_ogm::testkit::in_ci()
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").canonicalize().expect("workspace root")
}

/// The exported tiny models, renamed to the comparison's file names, or `None` (loud skip).
fn test_models(root: &Path) -> Option<(PathBuf, PolarGeometry)> {
    if let Err(e) = radar_ogm_onnx::runtime::environment() {
        assert!(!required(), "CI is set but ONNX Runtime is unavailable: {e}");
        eprintln!("\n******** SKIPPED (compare test, ONNX rows run as skipped): ONNX Runtime: {e} ********\n");
        return None;
    }
    let python = std::env::var_os("RADAR_OGM_PYTHON")
        .filter(|p| !p.is_empty())
        .map(PathBuf::from)
        .or_else(|| Some(workspace().join(".venv/bin/python")).filter(|p| p.exists()))
        .unwrap_or_else(|| PathBuf::from("python3"));
    let export = root.join("export");
    let status = Command::new(&python)
        .arg(workspace().join("training/export_test_models.py"))
        .arg(&export)
        .env("PYTHONPATH", workspace().join("training"))
        .output();
    match status {
        Ok(o) if o.status.success() => {}
        other => {
            let why = match other {
                Ok(o) => String::from_utf8_lossy(&o.stderr).lines().last().unwrap_or("").to_string(),
                Err(e) => e.to_string(),
            };
            assert!(!required(), "CI is set but the test models could not be exported: {why}");
            eprintln!("\n******** SKIPPED (compare test, ONNX rows run as skipped): export failed: {why} ********\n");
            return None;
        }
    }
    let models = root.join("models");
    std::fs::create_dir_all(&models).unwrap();
    for (from, to) in [
        ("first_return", "first_return"),
        ("first_return_dmax", "first_return_doppler_max"),
        ("polarnet", "polarnet"),
        ("temporal_encoder", "temporal_encoder"),
        ("temporal_fusion_head", "temporal_fusion_head"),
    ] {
        std::fs::copy(export.join(format!("{from}.onnx")), models.join(format!("{to}.onnx"))).unwrap();
        let _ = std::fs::copy(export.join(format!("{from}.card.json")), models.join(format!("{to}.card.json")));
    }
    let text = std::fs::read_to_string(export.join("geometry.json")).unwrap();
    Some((models, serde_json::from_str(&text).unwrap()))
}

/// Label of frame k of scene n: per column a range bin on a smooth curve (every seventh column
/// no-hit), shifted by (k + n) mod 3 bins.
fn label(g: &PolarGeometry, n: usize, k: usize) -> FirstReturn {
    let (r, a) = g.grid_shape();
    let bins = (0..a)
        .map(|c| {
            if c % 7 == 3 {
                return r;
            }
            let base = (r as f64 * (0.3 + 0.4 * (0.5 + 0.5 * (c as f64 * 0.4).sin()))) as usize;
            (base + (k + n) % 3).min(r - 1)
        })
        .collect();
    FirstReturn::new(bins, r).unwrap()
}

/// A deterministic cube: a pseudo-random noise floor and, on frames where `strong`, a strong
/// return at the label's range in the zero-Doppler bin.
fn cube(g: &PolarGeometry, label: &FirstReturn, seed: u64, strong: bool) -> RdaCube {
    let (r, d, a) = g.cube_shape();
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let data = ndarray::Array3::from_shape_fn((r, d, a), |(ri, di, ai)| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let noise = (state >> 40) as f32 / (1u64 << 24) as f32;
        let hit = strong && di == d / 2 && label.bins()[ai] == ri;
        noise + if hit { 30.0 } else { 0.0 }
    });
    RdaCube::from_array(data, g).unwrap()
}

fn write_dataset(dir: &Path, g: &PolarGeometry) {
    for n in SCENES {
        let d = dir.join(format!("scene_{n}"));
        let mut w = SceneWriter::create(&d, SceneMeta::new(format!("scene_{n}"), g.clone(), FRAMES)).unwrap();
        let mut labels = Vec::new();
        for k in 0..FRAMES {
            let l = label(g, n, k);
            let c = cube(g, &l, (n * 100 + k) as u64, (k + n) % 3 != 0);
            w.push_frame(&c, 0.1 * k as f64, &Isometry3::translation(0.4 * k as f64, 0.0, 0.0)).unwrap();
            labels.push(l);
        }
        w.finish().unwrap();
        write_labels(&d, &labels, &ValidMask::from_geometry(g)).unwrap();
    }
}

struct Fixture {
    _tmp: tempfile::TempDir,
    data: PathBuf,
    models: PathBuf,
    onnx: bool,
    root: PathBuf,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().to_path_buf();
        let (models, geometry, onnx) = match test_models(&root) {
            Some((m, g)) => (m, g, true),
            None => (root.join("no-models"), PolarGeometry::compact(), false),
        };
        let data = root.join("data");
        write_dataset(&data, &geometry);
        Fixture { _tmp: tmp, data, models, onnx, root }
    })
}

fn all_keys() -> Vec<String> {
    let mut keys: Vec<String> = builtin_rows(Path::new("m")).iter().map(|r| r.key().to_string()).collect();
    keys.push("oracle".into());
    keys
}

const REPORT_FIELDS: [&str; 10] = [
    "name",
    "iou_free",
    "iou_unfree",
    "miou",
    "mae_m",
    "frame_mae_var_m2",
    "frames",
    "ms_per_frame",
    "params",
    "gmacs",
];

/// A thesis-split run on the fixture's scene 6, rows `estimators`, with `rows` (JSON) as its
/// `--config` file; output under the fixture's `NAME/`.
fn thesis_options(name: &str, rows: &str, estimators: Vec<String>) -> CompareOptions {
    let f = fixture();
    let config = f.root.join(format!("{name}.json"));
    std::fs::write(&config, rows).unwrap();
    CompareOptions {
        config: Some(config),
        data: Some(f.data.clone()),
        out: f.root.join(name),
        split: SplitKind::Thesis,
        test_scenes: vec![6],
        estimators: Some(estimators),
        models: f.models.clone(),
        progress: false,
        print: false,
        ..CompareOptions::default()
    }
}

fn distinct_colours(path: &Path) -> (u32, u32, usize) {
    let img = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8();
    let colours: BTreeSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    (img.width(), img.height(), colours.len())
}

#[test]
fn thesis_comparison_has_every_row_the_oracle_is_perfect_and_the_pictures_are_real() {
    let f = fixture();
    // A `--config` row replacing the built-in cfar-ism with windows that fit the tiny test
    // geometry (R 12, D 8, A 10) as well as the compact one.
    let options = thesis_options(
        "thesis",
        r#"{"rows": [{"name": "cfar-ism", "key": "cfar-ism", "kind": "cfar-ism", "params":
            {"cfar2d": {"train_range": 3, "train_azimuth": 3, "rank": 20},
             "doppler": {"train_each_side": 2, "rank": 3}}}]}"#,
        all_keys(),
    );
    // Two-frame blocks: with the default 20 a block covers all 8 frames and every resample is
    // a rotation of them, so each interval would collapse onto its estimate.
    let options =
        CompareOptions { bootstrap: Some(BlockBootstrap { block: 2, ..BlockBootstrap::default() }), ..options };
    let out = options.out.clone();
    let outcome = compare::run(&options, &compare::default_registry()).unwrap();
    let report = &outcome.report;
    assert_eq!(report.split.train, vec![1]);
    assert_eq!(report.split.validation, vec![2]);
    assert_eq!(report.split.test, vec![6]);
    let methods = report.methods.as_ref().unwrap();
    for row in builtin_rows(&f.models).iter().chain(std::iter::once(&compare::oracle_row())) {
        let scored = methods.iter().find(|m| m.name == row.name);
        let skipped = report.skipped.iter().find(|s| s.name == row.name);
        match (scored, skipped) {
            (Some(m), None) => {
                assert_eq!(m.frames, FRAMES, "{}", m.name);
                for v in [m.iou_free, m.iou_unfree, m.miou, m.mae_m, m.frame_mae_var_m2, m.ms_per_frame] {
                    assert!(v.is_finite(), "{}: {m:?}", m.name);
                }
                assert!((0.0..=1.0).contains(&m.miou), "{m:?}");
            }
            (None, Some(s)) => {
                assert!(!s.reason.is_empty());
                assert!(!f.onnx, "with the test models every row must run; `{}` skipped: {}", s.name, s.reason);
                assert!(s.reason.contains("not found"), "{}: {}", s.name, s.reason);
            }
            other => panic!("row `{}` is neither scored nor skipped exactly once: {other:?}", row.name),
        }
    }
    let n_onnx = methods.iter().filter(|m| m.name.contains("first-return") || m.name == "polarnet").count();
    assert_eq!(n_onnx > 0, f.onnx);
    let oracle = methods.iter().find(|m| m.name == "oracle").unwrap();
    assert_eq!((oracle.miou, oracle.iou_free, oracle.iou_unfree, oracle.mae_m), (1.0, 1.0, 1.0, 0.0));
    let no_hit = methods.iter().find(|m| m.name == "always-no-hit").unwrap();
    assert!(no_hit.miou < 1.0 && no_hit.mae_m > 0.0, "{no_hit:?}");
    // The column prior was refitted on scene 1 and written.
    assert!(out.join("column_prior.json").is_file());

    // report.json parses back, with exactly the stated fields per method.
    let text = std::fs::read_to_string(out.join("report.json")).unwrap();
    let back: Report = serde_json::from_str(&text).unwrap();
    // Equal up to serde_json's last-digit float parsing.
    assert_eq!((&back.geometry, &back.split, &back.skipped), (&report.geometry, &report.split, &report.skipped));
    let back_methods = back.methods.as_ref().unwrap();
    assert_eq!(back_methods.len(), methods.len());
    for (b, m) in back_methods.iter().zip(methods) {
        assert_eq!((&b.name, b.frames, b.params), (&m.name, m.frames, m.params));
        for (x, y) in [(b.miou, m.miou), (b.iou_free, m.iou_free), (b.iou_unfree, m.iou_unfree), (b.mae_m, m.mae_m)]
            .into_iter()
            .chain([(b.frame_mae_var_m2, m.frame_mae_var_m2), (b.ms_per_frame, m.ms_per_frame)])
        {
            assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{}: {x} vs {y}", m.name);
        }
    }
    check_margins(report, methods);
    assert_eq!(
        back.margins.as_ref().map(|m| (&m.references, m.methods.len())),
        report.margins.as_ref().map(|m| (&m.references, m.methods.len()))
    );
    let raw: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(raw["geometry"], report.geometry.as_str());
    assert_eq!(raw["margins"]["bootstrap"]["block"], 2);
    for key in ["train", "validation", "test"] {
        assert!(raw["split"][key].is_array(), "split.{key}");
    }
    for m in raw["methods"].as_array().unwrap() {
        let keys: BTreeSet<&str> = m.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        assert_eq!(keys, REPORT_FIELDS.into_iter().collect(), "{m}");
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("| oracle | 1.000 | 1.000 | 1.000 | 0.00 |"), "{md}");
    assert!(md.contains("peak RSS"), "{md}");
    assert!(md.contains("## Margins") && md.contains("| MAE / cfar-ism | mIoU − cfar-ism |"), "{md}");
    assert!(md.contains("| oracle | 8 | 0.00 [0.00, 0.00] | 1.000 [1.000, 1.000] |"), "{md}");

    // Pictures: the two curves and the chosen frames, big, colourful, with every row in the legend.
    let names: Vec<&str> = methods.iter().map(|m| m.name.as_str()).collect();
    assert!(outcome.pictures.len() >= 3, "{:?}", outcome.pictures);
    for p in &outcome.pictures {
        let (w, h, colours) = distinct_colours(&p.path);
        assert_eq!((w, h), (p.width, p.height));
        assert!(w >= 1000 && h >= 500, "{}: {w}×{h}", p.path.display());
        assert!(colours >= names.len() + 3, "{}: only {colours} colours", p.path.display());
        for n in &names {
            assert!(p.legend.iter().any(|l| l.starts_with(n)), "{}: legend {:?} lacks {n}", p.path.display(), p.legend);
        }
    }
    let panel = outcome.pictures.iter().find(|p| p.path.to_string_lossy().contains("frame_scene6")).unwrap();
    assert!(
        panel.legend.iter().any(|l| l.contains("ground truth")) && panel.legend.iter().any(|l| l == "excluded sector")
    );
    assert!(distinct_colours(&panel.path).2 >= 40, "the radar heat map has few colours");
}

/// The Margins of a thesis run: one entry per scored row whose estimates are the table's
/// figures, inside their intervals, paired against every reference that ran except itself.
fn check_margins(report: &Report, methods: &[compare::MethodRow]) {
    let m = report.margins.as_ref().expect("a thesis run has margins");
    let expected: Vec<String> =
        compare::default_margin_references().into_iter().filter(|r| methods.iter().any(|x| &x.name == r)).collect();
    assert_eq!(m.references, expected);
    assert_eq!(
        m.methods.iter().map(|r| r.name.as_str()).collect::<Vec<_>>(),
        methods.iter().map(|r| r.name.as_str()).collect::<Vec<_>>()
    );
    let by_name = |n: &str| methods.iter().find(|x| x.name == n).unwrap();
    let mut spread = 0;
    for row in &m.methods {
        let t = by_name(&row.name);
        assert_eq!(row.frames, t.frames);
        for (iv, v) in [(row.mae_m, t.mae_m), (row.miou, t.miou)] {
            assert!((iv.estimate - v).abs() <= 1e-12 * (1.0 + v.abs()), "{}: {iv:?} vs {v}", row.name);
            assert!(iv.lo <= iv.estimate + 1e-12 && iv.estimate <= iv.hi + 1e-12, "{}: {iv:?}", row.name);
            spread += usize::from(iv.hi > iv.lo);
        }
        let refs: Vec<&str> = m.references.iter().map(|r| r.as_str()).filter(|r| *r != row.name).collect();
        assert_eq!(row.against.iter().map(|a| a.reference.as_str()).collect::<Vec<_>>(), refs, "{}", row.name);
        for a in &row.against {
            let r = by_name(&a.reference);
            assert_eq!(a.frames, t.frames.min(r.frames));
            let ratio = a.mae_ratio.expect("the references' MAE is > 0 on these frames");
            let want = t.mae_m / r.mae_m;
            assert!((ratio.estimate - want).abs() <= 1e-9 * (1.0 + want), "{}: {a:?}", row.name);
            assert!(ratio.lo <= ratio.estimate + 1e-12 && ratio.estimate <= ratio.hi + 1e-12, "{}: {a:?}", row.name);
            let d = t.miou - r.miou;
            assert!((a.miou_difference.estimate - d).abs() <= 1e-12, "{}: {a:?}", row.name);
            assert!(a.miou_difference.lo <= a.miou_difference.hi);
        }
    }
    assert!(spread > 0, "every interval collapsed onto its estimate: {m:?}");
    let oracle = m.methods.iter().find(|r| r.name == "oracle").unwrap();
    assert_eq!((oracle.mae_m.lo, oracle.mae_m.hi, oracle.miou.lo, oracle.miou.hi), (0.0, 0.0, 1.0, 1.0));
}

#[test]
fn bad_bootstrap_settings_are_refused_and_zero_resamples_leave_margins_out() {
    let f = fixture();
    let run = |extra: &[&str], out: &str| {
        Command::new(env!("CARGO_BIN_EXE_radar-ogm"))
            .args(["compare", "--quiet", "--no-pictures", "--estimators", "always-no-hit,column-prior,oracle"])
            .args(extra)
            .arg("--data")
            .arg(&f.data)
            .arg("--out")
            .arg(f.root.join(out))
            .arg("--models")
            .arg(&f.models)
            .output()
            .unwrap()
    };
    let bad = run(&["--bootstrap-block", "0"], "bootstrap_bad");
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && err.contains("bootstrap.block"), "{err}");
    let off = run(&["--bootstrap-resamples", "0"], "bootstrap_off");
    assert!(off.status.success(), "{}", String::from_utf8_lossy(&off.stderr));
    let text = std::fs::read_to_string(f.root.join("bootstrap_off/report.json")).unwrap();
    let raw: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert!(raw.get("margins").is_none(), "{text}");
    assert!(!String::from_utf8_lossy(&off.stdout).contains("## Margins"));
    // A named reference: the margins are taken against it.
    let named = run(&["--margin-against", "oracle"], "bootstrap_named");
    assert!(named.status.success(), "{}", String::from_utf8_lossy(&named.stderr));
    let report: Report =
        serde_json::from_str(&std::fs::read_to_string(f.root.join("bootstrap_named/report.json")).unwrap()).unwrap();
    let m = report.margins.unwrap();
    assert_eq!(m.references, vec!["oracle".to_string()]);
    let prior = m.methods.iter().find(|r| r.name == "column-prior").unwrap();
    // Against a perfect reference (MAE 0 on every frame) the ratio is undefined, the mIoU
    // difference is not; the run does not fail.
    assert_eq!(prior.against.len(), 1, "{prior:?}");
    assert!(prior.against[0].mae_ratio.is_none(), "{prior:?}");
    assert!(prior.against[0].miou_difference.estimate < 0.0, "{prior:?}");
    let md = std::fs::read_to_string(f.root.join("bootstrap_named/report.md")).unwrap();
    assert!(md.contains("undefined (its MAE is 0)"), "{md}");
}

#[test]
fn evaluate_pred_on_the_labels_scores_perfectly_in_report_format() {
    let f = fixture();
    let scene = f.data.join("scene_6");
    let reader = radar_ogm::dataset::SceneReader::open(&scene).unwrap();
    let labels = reader.first_returns().unwrap();
    let a = labels[0].azimuth_bins();
    let rows: Vec<i16> = labels.iter().flat_map(|l| l.to_i16()).collect();
    let pred = f.root.join("labels_as_pred.npy");
    radar_ogm::npy::write(&pred, &ndarray::Array2::from_shape_vec((labels.len(), a), rows).unwrap()).unwrap();
    let json = f.root.join("pred_report.json");
    let status = Command::new(env!("CARGO_BIN_EXE_radar-ogm"))
        .args(["evaluate", "--pred"])
        .arg(&pred)
        .arg("--scene")
        .arg(&scene)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
    let report: Report = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let m = &report.methods.as_ref().unwrap()[0];
    assert_eq!((m.name.as_str(), m.frames), ("labels_as_pred", FRAMES));
    assert_eq!((m.miou, m.mae_m), (1.0, 0.0));
    assert_eq!(report.split.test, vec![6]);
    // A prediction that is off scores worse, and a malformed one is refused with where.
    let off: Vec<i16> = labels.iter().flat_map(|l| l.to_i16()).map(|b| (b / 2).max(0)).collect();
    radar_ogm::npy::write(&pred, &ndarray::Array2::from_shape_vec((labels.len(), a), off).unwrap()).unwrap();
    let worse = compare::score_prediction(&scene, &pred, None).unwrap();
    assert!(worse.methods.unwrap()[0].mae_m > 0.0);
    let bad = ndarray::Array2::from_elem((labels.len(), a), -3i16);
    radar_ogm::npy::write(&pred, &bad).unwrap();
    let err = compare::score_prediction(&scene, &pred, None).unwrap_err().to_string();
    assert!(err.contains("frame 0, column 0") && err.contains("-3"), "{err}");
}

#[test]
fn loso_has_one_block_per_scene_and_the_macro_row() {
    let f = fixture();
    let out = f.root.join("loso");
    let status = Command::new(env!("CARGO_BIN_EXE_radar-ogm"))
        .args([
            "compare",
            "--split",
            "loso",
            "--quiet",
            "--no-pictures",
            "--estimators",
            "always-no-hit,column-prior,oracle",
        ])
        .arg("--data")
        .arg(&f.data)
        .arg("--out")
        .arg(&out)
        .arg("--models")
        .arg(&f.models)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&status.stdout);
    assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
    assert!(stdout.contains("Macro mean ± std over 3 folds"), "{stdout}");
    let report: Report = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert!(report.methods.is_none());
    assert!(report.margins.is_none(), "margins are for the thesis split");
    let folds = report.folds.unwrap();
    assert_eq!(folds.iter().map(|f| f.test_scene).collect::<Vec<_>>(), SCENES.to_vec());
    for fold in &folds {
        assert_eq!(fold.methods.len(), 3, "fold {}", fold.test_scene);
    }
    let macro_rows = report.macro_.unwrap().methods;
    let oracle = macro_rows.iter().find(|m| m.name == "oracle").unwrap();
    assert_eq!((oracle.folds, oracle.miou_mean, oracle.miou_std, oracle.mae_m_mean), (3, 1.0, 0.0, 0.0));
    let prior = macro_rows.iter().find(|m| m.name == "column-prior").unwrap();
    let per_fold: Vec<f64> =
        folds.iter().map(|f| f.methods.iter().find(|m| m.name == "column-prior").unwrap().mae_m).collect();
    let mean = per_fold.iter().sum::<f64>() / 3.0;
    let std = (per_fold.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
    assert!((prior.mae_m_mean - mean).abs() < 1e-12 && (prior.mae_m_std - std).abs() < 1e-12);
    let raw: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert!(raw["macro"]["methods"][0]["miou_mean"].is_number() && raw["macro"]["methods"][0]["miou_std"].is_number());
}

#[test]
fn an_unknown_row_is_an_error_naming_the_known_ones() {
    let f = fixture();
    let options = CompareOptions {
        data: Some(f.data.clone()),
        out: f.root.join("unknown"),
        estimators: Some(vec!["no-such-row".into()]),
        progress: false,
        print: false,
        pictures: false,
        ..CompareOptions::default()
    };
    let err = compare::run(&options, &compare::default_registry()).unwrap_err().to_string();
    assert!(err.contains("no-such-row") && err.contains("cfar-ism") && err.contains("oracle"), "{err}");
}

/// Wraps `always-no-hit` and fails on every third frame (by timestamp: the fixture's frames are
/// 0.1 s apart), as a broken model would.
struct FailsEveryThird {
    inner: Box<dyn radar_ogm::OccupancyEstimator>,
}

impl radar_ogm::OccupancyEstimator for FailsEveryThird {
    fn name(&self) -> &str {
        "fails-every-third"
    }
    fn geometry(&self) -> &PolarGeometry {
        self.inner.geometry()
    }
    fn estimate_into(
        &mut self,
        input: &radar_ogm::EstimatorInput<'_>,
        out: &mut radar_ogm::Estimate,
    ) -> radar_ogm::Result<()> {
        let k = (input.timestamp / 0.1).round() as usize;
        if k % 3 == 1 {
            return Err(radar_ogm::Error::params("cube", format!("test failure at frame {k}")));
        }
        self.inner.estimate_into(input, out)
    }
    fn reset(&mut self) {
        self.inner.reset()
    }
}

#[test]
fn frames_an_estimator_fails_on_are_listed_in_the_report_and_not_scored() {
    let mut options = thesis_options(
        "skips",
        r#"{"rows": [{"name": "broken", "key": "broken", "kind": "fails-every-third", "params": null}]}"#,
        vec!["broken".into(), "always-no-hit".into()],
    );
    options.pictures = false;
    let out = options.out.clone();
    let mut registry = compare::default_registry();
    registry.register(
        "fails-every-third",
        Box::new(|_params: &serde_json::Value, g: &PolarGeometry| {
            let inner = compare::default_registry().build(
                &radar_ogm::EstimatorConfig { kind: "always-no-hit".into(), params: serde_json::Value::Null },
                g,
            )?;
            Ok(Box::new(FailsEveryThird { inner }) as Box<dyn radar_ogm::OccupancyEstimator>)
        }),
    );
    let outcome = compare::run(&options, &registry).unwrap();
    let expected: Vec<usize> = (0..FRAMES).filter(|k| k % 3 == 1).collect();
    let report = &outcome.report;
    let methods = report.methods.as_ref().unwrap();
    let broken = methods.iter().find(|m| m.name == "broken").unwrap();
    let healthy = methods.iter().find(|m| m.name == "always-no-hit").unwrap();
    assert_eq!(broken.frames, FRAMES - expected.len());
    assert_eq!(healthy.frames, FRAMES);
    let listed: Vec<usize> = report.skipped_frames.iter().map(|s| s.frame).collect();
    assert_eq!(listed, expected);
    for s in &report.skipped_frames {
        assert_eq!((s.name.as_str(), s.scene), ("broken", 6));
        assert!(s.reason.contains(&format!("test failure at frame {}", s.frame)), "{}", s.reason);
    }
    // The same in report.json (which has no such key when nothing was skipped) and report.md.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let frames = json["skipped_frames"].as_array().unwrap();
    assert_eq!(frames.len(), expected.len());
    assert_eq!(frames[0]["frame"], expected[0]);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let line = format!("| broken | 6 | {} | 1, 4, 7 |", expected.len());
    assert!(md.contains("## Skipped frames") && md.contains(&line), "{md}");
}
