//! Hand-computed cases of the polar (soft and hard), BEV and ROS renderers, and their errors.

use ndarray::array;
use radar_ogm::render::{
    render_hard, render_hard_into, render_soft, render_soft_into, BevRenderer, BevSpec, PolarRenderer, RosExporter,
    RosOccupancyGrid,
};
use radar_ogm::{
    CellState, Error, FirstReturn, FirstReturnDistribution, GridRenderer, PolarGeometry, SoftGrid, ThreeStateGrid,
};

use CellState::{Free as F, Occupied as O, Unknown as U};

#[test]
fn soft_polar_hand_case() {
    // R = 3, two columns.
    // Column 0: p = [0.5, 0.25, 0 | no-hit 0.25]
    //   occ = p_r                 = [0.5, 0.25, 0]
    //   unknown = Σ_{k<r} p_k     = [0, 0.5, 0.75]
    //   free = p_nohit + Σ_{k>r}  = [0.5, 0.25, 0.25]
    // Column 1: p = [0, 0, 1 | 0]: free [1, 1, 0], occ [0, 0, 1], unknown [0, 0, 0].
    let d = FirstReturnDistribution::from_probabilities(array![[0.5, 0.25, 0.0, 0.25], [0.0, 0.0, 1.0, 0.0]], 1e-12)
        .unwrap();
    let g = render_soft(&d);
    assert_eq!(g.occupied, array![[0.5f32, 0.0], [0.25, 0.0], [0.0, 1.0]]);
    assert_eq!(g.unknown, array![[0.0f32, 0.0], [0.5, 0.0], [0.75, 0.0]]);
    assert_eq!(g.free, array![[0.5f32, 1.0], [0.25, 1.0], [0.25, 0.0]]);

    let mut buffer = SoftGrid::zeros(3, 2);
    render_soft_into(&d, &mut buffer).unwrap();
    assert_eq!(buffer, g);
}

#[test]
fn soft_polar_from_logits_hand_case() {
    // Logits [0, 0, ln 2] over R = 2: softmax = [1/4, 1/4, 1/2] (no-hit 1/2).
    // occ = [1/4, 1/4]; unknown = [0, 1/4]; free = [3/4, 1/2].
    let d = FirstReturnDistribution::from_logits(array![[0.0f32, 0.0, std::f32::consts::LN_2]].view()).unwrap();
    let g = render_soft(&d);
    let close = |a: f32, b: f32| (a - b).abs() < 1e-6;
    assert!(close(g.occupied[[0, 0]], 0.25) && close(g.occupied[[1, 0]], 0.25));
    assert!(close(g.unknown[[0, 0]], 0.0) && close(g.unknown[[1, 0]], 0.25));
    assert!(close(g.free[[0, 0]], 0.75) && close(g.free[[1, 0]], 0.5));
}

#[test]
fn hard_polar_hand_case() {
    // R = 3, first returns [1, no-hit (3), 0].
    let fr = FirstReturn::new(vec![1, 3, 0], 3).unwrap();
    let expected = ThreeStateGrid { cells: array![[F, F, O], [O, F, U], [U, F, U]] };
    assert_eq!(render_hard(&fr), expected);
    let mut buffer = ThreeStateGrid::filled(3, 3, U);
    render_hard_into(&fr, &mut buffer).unwrap();
    assert_eq!(buffer, expected);
}

#[test]
fn buffers_and_inputs_of_the_wrong_shape_are_typed_errors() {
    let fr = FirstReturn::new(vec![1, 3, 0], 3).unwrap();
    let mut wrong = ThreeStateGrid::filled(3, 2, U);
    assert!(matches!(render_hard_into(&fr, &mut wrong), Err(Error::Shape { .. })));
    let d = FirstReturnDistribution::one_hot(&fr);
    let mut wrong = SoftGrid::zeros(4, 3);
    let e = render_soft_into(&d, &mut wrong).unwrap_err();
    assert!(matches!(e, Error::Shape { .. }) && e.to_string().contains("free"), "{e}");

    // The polar renderer checks its geometry.
    let renderer = PolarRenderer::new(&PolarGeometry::compact());
    assert!(matches!(renderer.render(&fr), Err(Error::Shape { .. })));
    assert!(matches!(renderer.render(&d), Err(Error::Shape { .. })));

    // NaN logits never reach a renderer.
    let e = FirstReturnDistribution::from_logits(array![[0.0f32, f32::NAN, 1.0]].view()).unwrap_err();
    assert!(matches!(e, Error::NonFinite { .. }) && e.to_string().contains("bin 1"), "{e}");
}

#[test]
fn polar_renderer_through_trait_objects() {
    let g = PolarGeometry::compact();
    let (r, a) = g.grid_shape();
    let fr = radar_ogm::testkit::fixtures::wall_first_return(&g);
    let hard: Box<dyn GridRenderer<FirstReturn, Output = ThreeStateGrid>> = Box::new(PolarRenderer::new(&g));
    assert_eq!(hard.name(), "polar-hard");
    assert_eq!(hard.render(&fr).unwrap(), render_hard(&fr));
    let soft: &dyn GridRenderer<FirstReturnDistribution, Output = SoftGrid> = &PolarRenderer::new(&g);
    let out = soft.render(&FirstReturnDistribution::one_hot(&fr)).unwrap();
    assert_eq!(out.dim(), (r, a));
}

/// The compact geometry: row r at (r + 3)·0.4 m; column i at sin θ = (32 − i)/34, so column 31
/// is θ = asin(1/34) = 0.029416 rad, column 32 is θ = 0 and column 33 is −0.029416 rad.
///
/// BEV x ∈ [9.8, 10.6), y ∈ [−0.4, 0.4), 0.4 m cells: 2 × 2, centres x ∈ {10.0, 10.4},
/// y ∈ {−0.2, +0.2}.
/// * ranges: hypot(10.0, 0.2) = 10.002 → 10.002/0.4 − 3 = 22.005 → row 22;
///   hypot(10.4, 0.2) = 10.4019 → 23.005 → row 23.
/// * azimuths: atan2(0.2, 10.0) = 0.0200 rad: |0.0200 − 0.0294| = 0.0094 < 0.0200 → column 31;
///   atan2(0.2, 10.4) = 0.0192: 0.0102 < 0.0192 → column 31. By symmetry y = −0.2 → column 33.
fn bev_case() -> (PolarGeometry, BevSpec, FirstReturn) {
    let g = PolarGeometry::compact();
    let spec = BevSpec { x_min: 9.8, x_max: 10.6, y_min: -0.4, y_max: 0.4, resolution_m: 0.4 };
    // Column 31 (left, iy = 1) hits at row 23; column 33 (right, iy = 0) hits at row 22;
    // every other column is no-hit.
    let mut fr = FirstReturn::all_no_hit(g.azimuth_bins(), g.range_bins());
    fr.set(31, 23).unwrap();
    fr.set(33, 22).unwrap();
    (g, spec, fr)
}

#[test]
fn bev_hand_case() {
    let (g, spec, fr) = bev_case();
    let bev = BevRenderer::new(&g, spec).unwrap();
    assert_eq!((spec.width(), spec.height()), (2, 2));
    assert_eq!(bev.polar_cell(0, 0), Some((22, 33)));
    assert_eq!(bev.polar_cell(1, 0), Some((23, 33)));
    assert_eq!(bev.polar_cell(0, 1), Some((22, 31)));
    assert_eq!(bev.polar_cell(1, 1), Some((23, 31)));
    let out = bev.render(&fr).unwrap();
    // Row iy = 0 (y = −0.2, column 33, hit at 22): row 22 occupied, row 23 unknown.
    // Row iy = 1 (y = +0.2, column 31, hit at 23): row 22 free, row 23 occupied.
    assert_eq!(out.cells, array![[O, U], [F, O]]);
    assert_eq!(out.at_point(10.5, 0.3), Some(O));
    // The same from the hard polar grid.
    assert_eq!(bev.render(&render_hard(&fr)).unwrap(), out);
    // Soft: a cell shows its polar cell's probabilities.
    let soft_polar = render_soft(&FirstReturnDistribution::one_hot(&fr));
    let soft = bev.render(&soft_polar).unwrap();
    assert_eq!((soft.occupied[[0, 0]], soft.unknown[[0, 1]], soft.free[[1, 0]]), (1.0, 1.0, 1.0));
}

#[test]
fn bev_outside_the_field_of_view_is_unknown() {
    let g = PolarGeometry::compact();
    let all_free = FirstReturn::all_no_hit(g.azimuth_bins(), g.range_bins());
    // x ∈ [−1, 1), y ∈ [−1, 1), 1 m cells. Centres (±0.5, ±0.5): behind the radar (x < 0) is
    // outside the ±70° field of view; in front, range 0.707 m is below the first range bin's
    // lower edge (2.5 bins · 0.4 m = 1.0 m). All four unknown although every column is free.
    let near =
        BevRenderer::new(&g, BevSpec { x_min: -1.0, x_max: 1.0, y_min: -1.0, y_max: 1.0, resolution_m: 1.0 }).unwrap();
    assert_eq!(near.render(&all_free).unwrap().cells, array![[U, U], [U, U]]);
    // x ∈ [10, 12): centre 11 m, y = 0: row 11/0.4 − 3 = 24.5 → 25, inside → free; x ∈ [60, 62):
    // beyond the last range bin (130·0.4 + 0.2 = 52.2 m) → unknown.
    let strip = BevSpec { x_min: 10.0, x_max: 62.0, y_min: -1.0, y_max: 1.0, resolution_m: 2.0 };
    let out = BevRenderer::new(&g, strip).unwrap().render(&all_free).unwrap();
    assert_eq!(out.cells.dim(), (1, 26));
    assert_eq!(out.get(0, 0), Some(F));
    assert_eq!(out.get(25, 0), Some(U));
}

#[test]
fn bad_bev_specs_are_typed_errors() {
    let g = PolarGeometry::compact();
    let ok = BevSpec { x_min: 0.0, x_max: 10.0, y_min: -5.0, y_max: 5.0, resolution_m: 0.5 };
    for (field, spec) in [
        ("bev.x_min", BevSpec { x_min: f64::NAN, ..ok }),
        ("bev.resolution_m", BevSpec { resolution_m: 0.0, ..ok }),
        ("bev.x_max", BevSpec { x_max: -1.0, ..ok }),
        ("bev.y_max", BevSpec { y_max: -5.0, ..ok }),
        ("bev", BevSpec { resolution_m: 1e-4, ..ok }),
    ] {
        match BevRenderer::new(&g, spec) {
            Err(Error::InvalidParams { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: expected InvalidParams, got {other:?}"),
        }
    }
    let bev = BevRenderer::new(&g, ok).unwrap();
    let wrong = FirstReturn::all_no_hit(3, 4);
    assert!(matches!(bev.render(&wrong), Err(Error::Shape { .. })));
}

#[test]
fn ros_export_hand_case() {
    let (g, spec, fr) = bev_case();
    let ros = RosExporter::new(&g, spec, "radar").unwrap();
    let out = ros.render(&fr).unwrap();
    // Same cells as the BEV case, x fastest, row 0 at y_min: [O, U, F, O] → [100, −1, 0, 100].
    assert_eq!(out.data, vec![100, -1, 0, 100]);
    assert_eq!((out.width, out.height, out.resolution), (2, 2, 0.4f32));
    assert_eq!((out.origin.x, out.origin.y, out.origin.yaw), (9.8, -0.4, 0.0));
    assert_eq!(out.origin.quaternion(), [0.0, 0.0, 0.0, 1.0]);
    assert_eq!(out.frame_id, "radar");
    assert_eq!(out.get(1, 1), Some(100));
    // From the BEV grid, and from the polar grid: identical.
    let bev = BevRenderer::new(&g, spec).unwrap().render(&fr).unwrap();
    assert_eq!(RosOccupancyGrid::from_bev(&bev, "radar"), out);
    assert_eq!(ros.render(&render_hard(&fr)).unwrap(), out);
    // serde round trip.
    let json = serde_json::to_string(&out).unwrap();
    assert!(json.contains("\"data\":[100,-1,0,100]"), "{json}");
    let back: RosOccupancyGrid = serde_json::from_str(&json).unwrap();
    assert_eq!(back, out);
    assert!(matches!(RosExporter::new(&g, spec, ""), Err(Error::InvalidParams { .. })));
}
