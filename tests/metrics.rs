//! Hand-computed cases of every metric (thesis §3.2.4), the absent-class rule, the report and
//! typed errors.

use ndarray::Array2;
use radar_ogm::geometry::GeometrySpec;
use radar_ogm::metrics::{Evaluator, SequenceMetrics};
use radar_ogm::render::render_hard;
use radar_ogm::{Error, Estimate, FirstReturn, MetricsReport, PolarGeometry, ValidMask};

/// R = 4, A = 3, Δr = 0.5 m.
fn tiny() -> PolarGeometry {
    PolarGeometry::from_spec(GeometrySpec {
        name: "tiny".into(),
        range_bins: 4,
        range_bin_m: 0.5,
        range_offset_bins: 2,
        doppler_bins: 2,
        doppler_bin_mps: 0.1,
        azimuth_bins: 3,
        azimuth_fft_size: 8,
        azimuth_offset_bins: 2,
        element_spacing_wavelengths: 0.5,
        padding: Default::default(),
        excluded_sectors: vec![],
    })
    .unwrap()
}

/// Column 2 invalid (an excluded sector), and cell (3, 0) invalid.
fn mask() -> ValidMask {
    let mut m = Array2::from_elem((4, 3), true);
    m.column_mut(2).fill(false);
    m[[3, 0]] = false;
    ValidMask::from_array(m)
}

fn fr(bins: &[usize]) -> FirstReturn {
    FirstReturn::new(bins.to_vec(), 4).unwrap()
}

#[test]
fn hand_case_iou_and_mae() {
    // Target t = [1, no-hit, 0], prediction t̂ = [2, 2, 3]. Columns (rows 0..3, F/O/U):
    //   target: col 0 F O U U, col 1 F F F F, col 2 O U U U
    //   pred:   col 0 F F O U, col 1 F F O U, col 2 F F F O
    // Valid cells: col 0 rows 0..2, col 1 rows 0..3, col 2 none.
    //   col 0: (F,F) (F,O→unfree) (O,U)  → FF 1, FU 1, UU 1
    //   col 1: (F,F) (F,F) (O,F) (U,F)   → FF 2, UF 2
    // FF 3, FU 1, UF 2, UU 1:
    //   IoU_free = 3 / (3 + 1 + 2) = 0.5; IoU_unfree = 1 / (1 + 1 + 2) = 0.25; mIoU = 0.375.
    // MAE over valid columns {0, 1}: (|2 − 1| + |2 − 4|)·0.5 m / 2 = 0.75 m.
    let ev = Evaluator::new(&tiny(), mask()).unwrap();
    assert_eq!(ev.valid_columns(), &[0, 1]);
    let (pred, target) = (fr(&[2, 2, 3]), fr(&[1, 4, 0]));
    let m = ev.frame(&render_hard(&pred), &pred, &target).unwrap();
    assert_eq!((m.counts.free_free, m.counts.free_unfree, m.counts.unfree_free, m.counts.unfree_unfree), (3, 1, 2, 1));
    assert_eq!((m.iou_free, m.iou_unfree, m.miou, m.mae_m), (0.5, 0.25, 0.375, 0.75));
    assert!(!m.free_absent && !m.unfree_absent);
    assert_eq!(ev.frame_first_returns(&pred, &target).unwrap(), m);
    assert_eq!(ev.first_return_mae(&pred, &target).unwrap(), 0.75);
    // Through an estimate.
    let estimate =
        Estimate { first_return: pred.clone(), grid: render_hard(&pred), distribution: None, log_odds: None };
    assert_eq!(ev.estimate(&estimate, &target).unwrap(), m);
}

#[test]
fn the_grid_the_method_claims_is_what_iou_scores() {
    // A prediction whose grid is not the hard render of its first return (a grid method):
    // grid all unknown, first return = target. IoU counts the grid, MAE the first return.
    // Target [1, no-hit, 0] valid cells: free = col 0 row 0 + col 1 rows 0..3 = 5, unfree 2.
    // Pred all unfree: IoU_free = 0 / 5 = 0; IoU_unfree = 2 / (2 + 5) = 2/7.
    let ev = Evaluator::new(&tiny(), mask()).unwrap();
    let target = fr(&[1, 4, 0]);
    let grid = radar_ogm::ThreeStateGrid::filled(4, 3, radar_ogm::CellState::Unknown);
    let m = ev.frame(&grid, &target, &target).unwrap();
    assert_eq!((m.iou_free, m.iou_unfree, m.mae_m), (0.0, 2.0 / 7.0, 0.0));
}

#[test]
fn absent_classes_count_as_one_and_missed_no_hits_cost_their_distance() {
    let ev = Evaluator::new(&tiny(), mask()).unwrap();
    // Everything no-hit in both: no unfree cell anywhere → IoU_unfree := 1, IoU_free = 7/7.
    let none = fr(&[4, 4, 4]);
    let m = ev.frame_first_returns(&none, &none).unwrap();
    assert_eq!((m.iou_free, m.iou_unfree, m.miou, m.mae_m), (1.0, 1.0, 1.0, 0.0));
    assert!(m.unfree_absent && !m.free_absent);
    // Predicting an obstacle at bin 0 everywhere against all no-hit: no free cell predicted,
    // all 7 valid cells free in the target → IoU_free = 0/7, IoU_unfree = 0/7.
    // MAE = |0 − 4|·0.5 = 2.0 m per valid column (a missed no-hit costs its full distance).
    let wall = fr(&[0, 0, 0]);
    let m = ev.frame_first_returns(&wall, &none).unwrap();
    assert_eq!((m.iou_free, m.iou_unfree, m.miou, m.mae_m), (0.0, 0.0, 0.0, 2.0));
    assert!(!m.free_absent && !m.unfree_absent);
    // Everything unfree in both (obstacle at bin 0): no free cell → IoU_free := 1.
    let m = ev.frame_first_returns(&wall, &wall).unwrap();
    assert!(m.free_absent && m.iou_free == 1.0 && m.iou_unfree == 1.0);
}

#[test]
fn sequence_means_population_variance_and_report() {
    let ev = Evaluator::new(&tiny(), mask()).unwrap();
    let mut seq = SequenceMetrics::new("toy");
    // Frames: the hand case (mIoU 0.375, MAE 0.75), all no-hit perfect (1, 0), wall vs none (0, 2.0).
    let (pred, target) = (fr(&[2, 2, 3]), fr(&[1, 4, 0]));
    seq.push(ev.frame_first_returns(&pred, &target).unwrap());
    seq.push(ev.frame_first_returns(&fr(&[4, 4, 4]), &fr(&[4, 4, 4])).unwrap());
    seq.push(ev.frame_first_returns(&fr(&[0, 0, 0]), &fr(&[4, 4, 4])).unwrap());
    let s = seq.summary().unwrap();
    // IoU_free mean (0.5 + 1 + 0)/3 = 0.5; IoU_unfree mean (0.25 + 1 + 0)/3 = 0.416667;
    // mIoU (0.375 + 1 + 0)/3 = 0.458333; MAE mean (0.75 + 0 + 2)/3 = 0.916667 m;
    // population variance ((−0.166667)² + 0.916667² + 1.083333²)/3 = 0.680556 m².
    let close = |a: f64, b: f64| (a - b).abs() < 1e-6;
    assert_eq!(s.frames, 3);
    assert!(close(s.iou_free, 0.5) && close(s.iou_unfree, 0.416_667) && close(s.miou, 0.458_333));
    assert!(close(s.mae_m, 0.916_667) && close(s.mae_var_m2, 0.680_556), "{s:?}");
    assert_eq!((s.frames_without_free, s.frames_without_unfree), (0, 1));

    let mut report = MetricsReport::new("tiny");
    report.push(s.clone());
    let mut other = SequenceMetrics::new("a-much-longer-method-name");
    other.push(ev.frame_first_returns(&target, &target).unwrap());
    report.push_sequence(&other).unwrap();
    let table = report.to_string();
    let lines: Vec<&str> = table.lines().collect();
    assert!(lines[1].starts_with("method") && lines[1].contains("IoU_unfree"), "{table}");
    assert!(lines[2].starts_with("toy ") && lines[2].contains("0.4583") && lines[2].contains("0.917"), "{table}");
    assert!(lines[3].starts_with("a-much-longer-method-name"), "{table}");
    // Aligned: the header and both rows have the same width.
    let width = |l: &str| l.chars().count();
    assert_eq!(width(lines[1]), width(lines[2]), "{table}");
    assert_eq!(width(lines[2]), width(lines[3]), "{table}");
    assert!(table.contains("counted with IoU 1"), "{table}");
    let json = report.to_json().unwrap();
    let back: MetricsReport = serde_json::from_str(&json).unwrap();
    assert_eq!(back, report);
}

#[test]
fn typed_errors_on_bad_shapes_and_empty_inputs() {
    let ev = Evaluator::new(&tiny(), mask()).unwrap();
    let good = fr(&[1, 4, 0]);
    let short = FirstReturn::new(vec![1, 2], 4).unwrap();
    let deeper = FirstReturn::new(vec![1, 2, 3], 5).unwrap();
    for bad in [&short, &deeper] {
        assert!(matches!(ev.first_return_mae(bad, &good), Err(Error::Shape { .. })));
        assert!(matches!(ev.first_return_mae(&good, bad), Err(Error::Shape { .. })));
        assert!(matches!(ev.frame_first_returns(bad, &good), Err(Error::Shape { .. })));
    }
    let e = ev.frame(&radar_ogm::ThreeStateGrid::filled(5, 3, radar_ogm::CellState::Free), &good, &good).unwrap_err();
    assert!(matches!(e, Error::Shape { .. }) && e.to_string().contains("predicted grid"), "{e}");
    // Mask of the wrong shape, and a mask without a valid cell.
    let wrong = ValidMask::from_array(Array2::from_elem((3, 3), true));
    assert!(matches!(Evaluator::new(&tiny(), wrong), Err(Error::Shape { .. })));
    let empty = ValidMask::from_array(Array2::from_elem((4, 3), false));
    assert!(matches!(Evaluator::new(&tiny(), empty), Err(Error::InvalidParams { .. })));
    // No frames: no mean.
    assert!(matches!(SequenceMetrics::new("none").summary(), Err(Error::InvalidParams { .. })));
    // The shipped geometry's mask excludes the −63°…−37° sector from MAE.
    let g = PolarGeometry::radelft();
    let ev = Evaluator::for_geometry(&g).unwrap();
    assert_eq!(ev.valid_columns().len(), g.valid_columns().iter().filter(|&&v| v).count());
    assert!(ev.valid_columns().len() < 240);
}
