//! The per-frame inverse sensor model on hand-built detection masks.

use ndarray::Array2;
use radar_ogm_cfar::ism::first_hits_of_mask;
use radar_ogm_cfar::{InverseSensorModel, IsmParams};

#[test]
fn hand_built_masks_give_expected_columns() {
    let params = IsmParams { occupied_log_odds: 1.0, free_log_odds: -0.5, occupied_sigma_bins: 1.0 };
    let ism = InverseSensorModel::new(params).unwrap();
    assert_eq!(ism.half_width(), 3);
    let (r, a) = (14, 4);
    let mut mask = Array2::from_elem((r, a), false);
    // Column 0: one detection at 6. Column 1: none. Column 2: detections at 2 and 9 (first wins).
    // Column 3: detection at row 0.
    mask[[6, 0]] = true;
    mask[[2, 2]] = true;
    mask[[9, 2]] = true;
    mask[[0, 3]] = true;
    let mut hits = vec![0; a];
    let mut out = Array2::from_elem((r, a), f32::NAN);
    ism.evidence_from_mask_into(mask.view(), &mut hits, out.view_mut()).unwrap();
    assert_eq!(hits, vec![6, r, 2, 0]);

    let g = |d: i32| if d.abs() <= 3 { (-(d * d) as f32 / 2.0).exp() } else { 0.0 };
    let expected = |row: usize, hit: usize| -> f32 {
        let d = row as i32 - hit as i32;
        if d < 0 {
            -0.5 * (1.0 - g(d)) + g(d)
        } else {
            g(d)
        }
    };
    // Written out for column 0 (hit 6) so the formula itself is pinned.
    let col0: Vec<f32> = out.column(0).to_vec();
    let e = |x: f32| x.exp();
    let hand = [
        -0.5,
        -0.5,
        -0.5,
        -0.5 * (1.0 - e(-4.5)) + e(-4.5),
        -0.5 * (1.0 - e(-2.0)) + e(-2.0),
        -0.5 * (1.0 - e(-0.5)) + e(-0.5),
        1.0,
        e(-0.5),
        e(-2.0),
        e(-4.5),
        0.0,
        0.0,
        0.0,
        0.0,
    ];
    for (row, (&got, &want)) in col0.iter().zip(hand.iter()).enumerate() {
        assert!((got - want).abs() < 1e-6, "column 0 row {row}: {got} vs {want}");
    }
    for row in 0..r {
        assert_eq!(out[[row, 1]], 0.0, "column without detection gets no evidence");
        assert!((out[[row, 2]] - expected(row, 2)).abs() < 1e-6, "column 2 row {row}");
        assert!((out[[row, 3]] - expected(row, 0)).abs() < 1e-6, "column 3 row {row}");
    }
    // Free before, occupied peak at the hit, nothing far behind it.
    assert!(out[[0, 2]] < 0.0 && out[[2, 2]] == 1.0 && out[[9, 2]] == 0.0);
}

#[test]
fn rejects_bad_parameters_and_shapes() {
    assert!(InverseSensorModel::new(IsmParams { free_log_odds: 0.1, ..IsmParams::default() }).is_err());
    assert!(InverseSensorModel::new(IsmParams { occupied_log_odds: -1.0, ..IsmParams::default() }).is_err());
    assert!(InverseSensorModel::new(IsmParams { occupied_sigma_bins: 0.0, ..IsmParams::default() }).is_err());
    let ism = InverseSensorModel::new(IsmParams::default()).unwrap();
    let mut out = Array2::zeros((10, 3));
    assert!(ism.evidence_into(&[0, 1], out.view_mut()).is_err());
    assert!(ism.evidence_into(&[0, 1, 11], out.view_mut()).is_err());
    let mut hits = vec![0; 2];
    assert!(first_hits_of_mask(Array2::from_elem((10, 3), false).view(), &mut hits).is_err());
}
