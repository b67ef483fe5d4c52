//! Metric fixtures for the Python training package: seeded first returns, claimed grids and a
//! mask, scored by the core's `Evaluator`, so that `training/tests/test_metrics.py` can check
//! that `radar_ogm_train.metrics` gives the same numbers.
//!
//! Always checks the fixtures' own invariants; when `RADAR_OGM_METRICS_FIXTURES` names a
//! folder, also writes `metrics_fixtures.json` there (scripts/test-all.sh does that before
//! running pytest).

use ndarray::Array2;
use radar_ogm::geometry::{AzimuthSector, GeometrySpec};
use radar_ogm::grid::{CellState, ThreeStateGrid};
use radar_ogm::metrics::{Evaluator, SequenceMetrics};
use radar_ogm::{FirstReturn, PolarGeometry, ValidMask};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};

const R: usize = 20;
const A: usize = 16;

fn geometry() -> PolarGeometry {
    PolarGeometry::from_spec(GeometrySpec {
        name: "fixture".into(),
        range_bins: R,
        range_bin_m: 0.37,
        range_offset_bins: 1,
        doppler_bins: 4,
        doppler_bin_mps: 0.1,
        azimuth_bins: A,
        azimuth_fft_size: 20,
        azimuth_offset_bins: 2,
        element_spacing_wavelengths: 0.5,
        padding: Default::default(),
        excluded_sectors: vec![AzimuthSector { min_deg: -40.0, max_deg: -20.0 }],
    })
    .expect("fixture geometry")
}

/// The geometry's mask with the last two range rows invalid too (as padding would be).
fn mask(g: &PolarGeometry) -> ValidMask {
    let mut m = ValidMask::from_geometry(g).as_array().clone();
    m.row_mut(R - 1).fill(false);
    m.row_mut(R - 2).fill(false);
    ValidMask::from_array(m)
}

fn states() -> [CellState; 3] {
    [CellState::Free, CellState::Occupied, CellState::Unknown]
}

/// One fixture frame: predicted first return, target first return, and optionally the grid the
/// prediction claims (otherwise its hard rendering).
type FixtureFrame = (Vec<usize>, Vec<usize>, Option<Array2<CellState>>);

/// Frames: random, perfect, all no-hit on both sides (unfree absent), all-at-zero (free
/// absent) and random claimed grids that are not the hard rendering of the first return.
fn frames(rng: &mut ChaCha8Rng) -> Vec<FixtureFrame> {
    let mut out = Vec::new();
    let random_fr = |rng: &mut ChaCha8Rng| -> Vec<usize> {
        (0..A).map(|_| if rng.gen_bool(0.2) { R } else { rng.gen_range(0..R) }).collect()
    };
    for _ in 0..6 {
        out.push((random_fr(rng), random_fr(rng), None));
    }
    let t = random_fr(rng);
    out.push((t.clone(), t, None));
    out.push((vec![R; A], vec![R; A], None));
    out.push((vec![0; A], vec![0; A], None));
    for _ in 0..3 {
        let grid = Array2::from_shape_fn((R, A), |_| states()[rng.gen_range(0..3)]);
        out.push((random_fr(rng), random_fr(rng), Some(grid)));
    }
    out
}

fn metrics_json(m: &radar_ogm::metrics::FrameMetrics) -> Value {
    json!({
        "iou_free": m.iou_free, "iou_unfree": m.iou_unfree, "miou": m.miou, "mae_m": m.mae_m,
        "free_absent": m.free_absent, "unfree_absent": m.unfree_absent,
        "free_free": m.counts.free_free, "free_unfree": m.counts.free_unfree,
        "unfree_free": m.counts.unfree_free, "unfree_unfree": m.counts.unfree_unfree,
    })
}

#[test]
fn metrics_fixtures_for_python() {
    let g = geometry();
    let mask = mask(&g);
    let evaluator = Evaluator::new(&g, mask.clone()).expect("evaluator");
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mut sequence = SequenceMetrics::new("fixture");
    let mut records = Vec::new();
    for (pred, target, grid) in frames(&mut rng) {
        let p = FirstReturn::new(pred.clone(), R).expect("prediction");
        let t = FirstReturn::new(target.clone(), R).expect("target");
        let m = match &grid {
            Some(cells) => evaluator.frame(&ThreeStateGrid { cells: cells.clone() }, &p, &t).expect("frame"),
            None => evaluator.frame_first_returns(&p, &t).expect("frame"),
        };
        assert!((0.0..=1.0).contains(&m.iou_free) && (0.0..=1.0).contains(&m.iou_unfree) && m.mae_m >= 0.0);
        if pred == target && grid.is_none() {
            assert_eq!((m.iou_free, m.iou_unfree, m.mae_m), (1.0, 1.0, 0.0), "a perfect frame scores 1, 1, 0");
        }
        sequence.push(m);
        records.push(json!({
            "pred_first_return": pred,
            "target_first_return": target,
            "pred_grid": grid.map(|c| c.outer_iter().map(|row| row.iter().map(|&s| s as u8).collect::<Vec<_>>()).collect::<Vec<_>>()),
            "metrics": metrics_json(&m),
        }));
    }
    let s = sequence.summary().expect("summary");
    assert!(s.frames_without_free >= 1 && s.frames_without_unfree >= 1, "fixtures cover both absent-class cases");
    let doc = json!({
        "range_bins": R, "azimuth_bins": A, "range_bin_m": g.range_bin_m(),
        "mask": mask.to_u8().outer_iter().map(|r| r.to_vec()).collect::<Vec<_>>(),
        "frames": records,
        "summary": {
            "frames": s.frames, "iou_free": s.iou_free, "iou_unfree": s.iou_unfree, "miou": s.miou,
            "mae_m": s.mae_m, "mae_var_m2": s.mae_var_m2,
            "frames_without_free": s.frames_without_free, "frames_without_unfree": s.frames_without_unfree,
        },
    });
    if let Some(dir) = std::env::var_os("RADAR_OGM_METRICS_FIXTURES") {
        let dir = std::path::PathBuf::from(dir);
        std::fs::create_dir_all(&dir).expect("fixture folder");
        let text = serde_json::to_string_pretty(&doc).expect("json");
        std::fs::write(dir.join("metrics_fixtures.json"), text).expect("write fixtures");
    }
}
