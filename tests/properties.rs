//! Property tests of rendering, metrics and the geometry's look-ups (DESIGN.md §7).
//!
//! Generators come from `radar_ogm::testkit::strategies` (bounded floats, never NaN).

use ndarray::Array2;
use proptest::prelude::*;
use radar_ogm::metrics::Evaluator;
use radar_ogm::render::{render_hard, render_soft, render_soft_into, BevRenderer, BevSpec, PolarRenderer};
use radar_ogm::testkit::check_visibility_consistent;
use radar_ogm::testkit::strategies::{
    any_distribution, any_first_return, distribution, first_return, one_hot_distribution, small_shape,
    three_state_grid, LOGIT_BOUND, MAX_SHAPE_AZIMUTH_BINS,
};
use radar_ogm::{CellState, FirstReturn, GridRenderer, PolarGeometry, SoftGrid, ValidMask};

fn config() -> ProptestConfig {
    ProptestConfig { cases: 128, ..ProptestConfig::default() }
}

proptest! {
    #![proptest_config(config())]

    /// Eq. 3.34: every cell's three probabilities are non-negative and sum to one.
    #[test]
    fn soft_rendering_sums_to_one_and_is_non_negative(dist in any_distribution()) {
        let grid = render_soft(&dist);
        prop_assert_eq!(grid.dim(), (dist.range_bins(), dist.azimuth_bins()));
        for ((&f, &o), &u) in grid.free.iter().zip(&grid.occupied).zip(&grid.unknown) {
            prop_assert!(f >= 0.0 && o >= 0.0 && u >= 0.0, "negative: {} {} {}", f, o, u);
            let sum = f as f64 + o as f64 + u as f64;
            prop_assert!((sum - 1.0).abs() <= 1e-6, "sum {}", sum);
        }
    }

    /// The buffer variant writes exactly what the allocating one returns, whatever the buffer held.
    #[test]
    fn soft_render_into_overwrites_a_dirty_buffer(dist in any_distribution(), junk in -5.0f32..5.0) {
        let (r, a) = (dist.range_bins(), dist.azimuth_bins());
        let mut buffer = SoftGrid { free: Array2::from_elem((r, a), junk), occupied: Array2::from_elem((r, a), junk),
            unknown: Array2::from_elem((r, a), junk) };
        render_soft_into(&dist, &mut buffer).unwrap();
        prop_assert_eq!(buffer, render_soft(&dist));
    }

    /// Along every column: free*, at most one occupied, unknown*; the occupied cell is at the
    /// first return; no-hit columns are all free.
    #[test]
    fn hard_grids_are_visibility_consistent(fr in any_first_return()) {
        let grid = render_hard(&fr);
        prop_assert!(check_visibility_consistent(&grid).is_ok(), "{:?}", check_visibility_consistent(&grid));
        for a in 0..fr.azimuth_bins() {
            let column = grid.cells.column(a);
            match fr.get(a) {
                None => prop_assert!(column.iter().all(|&s| s == CellState::Free)),
                Some(t) => {
                    prop_assert_eq!(column[t], CellState::Occupied);
                    prop_assert_eq!(column.iter().filter(|&&s| s == CellState::Occupied).count(), 1);
                }
            }
        }
    }

    /// For a one-hot distribution the soft grid is the hard grid of its first return, exactly.
    #[test]
    fn one_hot_soft_equals_hard(dist in small_shape().prop_flat_map(|(a, r)| one_hot_distribution(a, r))) {
        let soft = render_soft(&dist);
        let hard = render_hard(&dist.argmax());
        for ((r, a), &state) in hard.cells.indexed_iter() {
            let indicator = |s: CellState| if state == s { 1.0f32 } else { 0.0 };
            prop_assert_eq!(soft.free[[r, a]], indicator(CellState::Free));
            prop_assert_eq!(soft.occupied[[r, a]], indicator(CellState::Occupied));
            prop_assert_eq!(soft.unknown[[r, a]], indicator(CellState::Unknown));
        }
    }

    /// Each soft cell is eqs. 3.31–3.33 evaluated directly, and the unknown probability is
    /// non-decreasing with range (eq. 3.32 is a prefix sum).
    #[test]
    fn soft_rendering_matches_the_equations(dist in any_distribution()) {
        let soft = render_soft(&dist);
        for a in 0..dist.azimuth_bins() {
            let column = dist.column(a);
            for r in 0..dist.range_bins() {
                prop_assert!((soft.occupied[[r, a]] as f64 - column[r]).abs() <= 1e-6);
                // Eqs. 3.32–3.33 summed directly.
                let before: f64 = column.iter().take(r).sum();
                prop_assert!((soft.unknown[[r, a]] as f64 - before).abs() <= 1e-6);
                prop_assert!((soft.free[[r, a]] as f64 - (1.0 - before - column[r])).abs() <= 1e-6);
                if r > 0 {
                    prop_assert!(soft.unknown[[r, a]] + 1e-6 >= soft.unknown[[r - 1, a]]);
                }
            }
        }
    }

    /// The equations again on widths at and around soft rendering's 16-column block edges
    /// (one column, a block less one, one block, a block plus one, two blocks ± 1, 40
    /// columns), so the multi-block and partial-block paths are each met on every run.
    #[test]
    fn soft_rendering_matches_the_equations_at_block_edges(
        dist in (prop::sample::select(vec![1usize, 15, 16, 17, 31, 32, 33, 40]), 1usize..=24)
            .prop_flat_map(|(a, r)| distribution(a, r))
    ) {
        let soft = render_soft(&dist);
        prop_assert_eq!(soft.dim(), (dist.range_bins(), dist.azimuth_bins()));
        for a in 0..dist.azimuth_bins() {
            let column = dist.column(a);
            for r in 0..dist.range_bins() {
                let before: f64 = column.iter().take(r).sum();
                prop_assert!((soft.occupied[[r, a]] as f64 - column[r]).abs() <= 1e-6, "P_occ({}, {})", r, a);
                prop_assert!((soft.unknown[[r, a]] as f64 - before).abs() <= 1e-6, "P_unknown({}, {})", r, a);
                prop_assert!((soft.free[[r, a]] as f64 - (1.0 - before - column[r])).abs() <= 1e-6, "P_free({}, {})", r, a);
            }
        }
    }

    /// Metrics lie in [0, 1] (IoU) and [0, R·Δr] (MAE) for any prediction, target and mask.
    #[test]
    fn metrics_are_bounded(
        (pred_grid, pred_fr, target, mask) in (1usize..=8, 1usize..=16).prop_flat_map(|(a, r)| (
            three_state_grid(r, a),
            first_return(a, r),
            first_return(a, r),
            proptest::collection::vec(any::<bool>(), r * a),
        ))
    ) {
        let (r, a) = pred_grid.dim();
        let mut mask = Array2::from_shape_vec((r, a), mask).unwrap();
        mask[[0, 0]] = true; // an evaluator needs at least one valid cell
        let geometry = tiny_geometry(r, a);
        let evaluator = Evaluator::new(&geometry, ValidMask::from_array(mask)).unwrap();
        let m = evaluator.frame(&pred_grid, &pred_fr, &target).unwrap();
        for v in [m.iou_free, m.iou_unfree, m.miou] {
            prop_assert!((0.0..=1.0).contains(&v), "{:?}", m);
        }
        prop_assert!(m.mae_m >= 0.0 && m.mae_m <= r as f64 * geometry.range_bin_m() + 1e-12);
        // The on-the-fly target rendering equals rendering it first.
        let explicit = evaluator.frame_from_grids(&pred_grid, &pred_fr, &render_hard(&target), &target).unwrap();
        prop_assert_eq!(m, explicit);
    }

    /// A perfect prediction scores IoU 1 and MAE 0, whatever the mask (absent classes count as 1).
    #[test]
    fn perfect_prediction_scores_one(
        (target, mask) in (1usize..=8, 1usize..=16)
            .prop_flat_map(|(a, r)| (first_return(a, r), proptest::collection::vec(any::<bool>(), r * a)))
    ) {
        let (r, a) = (target.range_bins(), target.azimuth_bins());
        let mut mask = Array2::from_shape_vec((r, a), mask).unwrap();
        mask[[r - 1, a - 1]] = true;
        let evaluator = Evaluator::new(&tiny_geometry(r, a), ValidMask::from_array(mask)).unwrap();
        let m = evaluator.frame(&render_hard(&target), &target, &target).unwrap();
        prop_assert_eq!((m.iou_free, m.iou_unfree, m.miou, m.mae_m), (1.0, 1.0, 1.0, 0.0));
    }

    /// Nearest-bin look-ups agree with a brute-force scan over all bins (both shipped geometries).
    #[test]
    fn nearest_bins_agree_with_brute_force(
        which in 0usize..2,
        azimuth in -1.45f64..1.45,
        range in -1.0f64..60.0,
    ) {
        let geometry = if which == 0 { PolarGeometry::radelft() } else { PolarGeometry::compact() };
        let fast = geometry.nearest_azimuth_bin(azimuth);
        let (min, max) = geometry.azimuth_limits();
        let centres = geometry.azimuth_centres();
        let brute = (azimuth >= min && azimuth <= max).then(|| brute_nearest(centres, azimuth));
        agree(fast, brute, centres, azimuth)?;

        let fast = geometry.nearest_range_bin(range);
        let centres = geometry.range_centres();
        let half = 0.5 * geometry.range_bin_m();
        let inside = range >= centres[0] - half && range < centres[centres.len() - 1] + half;
        let brute = inside.then(|| brute_nearest(centres, range));
        agree(fast, brute, centres, range)?;
    }

    /// A BEV view of a soft grid is still a distribution per cell (outside the view: unknown = 1).
    #[test]
    fn bev_of_soft_grid_sums_to_one(logit_seed in 0u64..1000) {
        let geometry = PolarGeometry::compact();
        let (r, a) = geometry.grid_shape();
        let logits = Array2::from_shape_fn((a, r + 1), |(i, k)| {
            (((i as u64 * 31 + k as u64 * 17 + logit_seed) % 97) as f32 - 48.0) * 0.2
        });
        let dist = radar_ogm::FirstReturnDistribution::from_logits(logits.view()).unwrap();
        let soft = PolarRenderer::new(&geometry).render(&dist).unwrap();
        let bev = BevRenderer::new(&geometry, BevSpec { x_min: -5.0, x_max: 55.0, y_min: -40.0, y_max: 40.0,
            resolution_m: 2.0 }).unwrap();
        let out = bev.render(&soft).unwrap();
        for ((&f, &o), &u) in out.free.iter().zip(&out.occupied).zip(&out.unknown) {
            prop_assert!(f >= 0.0 && o >= 0.0 && u >= 0.0);
            prop_assert!(((f + o + u) as f64 - 1.0).abs() <= 1e-6);
        }
    }
}

/// Index of the centre nearest `value`, ties to the lowest index (a linear scan).
fn brute_nearest(centres: &[f64], value: f64) -> usize {
    let mut best = 0;
    for (i, &c) in centres.iter().enumerate() {
        if (value - c).abs() < (value - centres[best]).abs() {
            best = i;
        }
    }
    best
}

/// Equal, or (at a floating-point tie between two centres) equally near.
fn agree(fast: Option<usize>, brute: Option<usize>, centres: &[f64], value: f64) -> Result<(), TestCaseError> {
    match (fast, brute) {
        (Some(f), Some(b)) if f != b => {
            let (df, db) = ((value - centres[f]).abs(), (value - centres[b]).abs());
            prop_assert!((df - db).abs() < 1e-9, "value {}: fast {} ({}) vs brute {} ({})", value, f, df, b, db);
        }
        (f, b) => prop_assert_eq!(f, b, "value {}", value),
    }
    Ok(())
}

/// A small geometry of shape (R, A) with Δr = 0.5 m (only the shape and Δr matter to metrics).
fn tiny_geometry(range_bins: usize, azimuth_bins: usize) -> PolarGeometry {
    let mut spec = PolarGeometry::compact().spec().clone();
    spec.name = "tiny".into();
    spec.range_bins = range_bins;
    spec.range_bin_m = 0.5;
    spec.azimuth_bins = azimuth_bins;
    spec.excluded_sectors.clear();
    PolarGeometry::from_spec(spec).unwrap()
}

#[test]
fn first_return_strategy_covers_no_hit() {
    // Sanity of the generator used above: hits and no-hits both occur.
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let (mut hits, mut misses) = (0, 0);
    for _ in 0..50 {
        let fr: FirstReturn = first_return(8, 10).new_tree(&mut runner).unwrap().current();
        hits += (0..8).filter(|&a| fr.get(a).is_some()).count();
        misses += (0..8).filter(|&a| fr.is_no_hit(a)).count();
    }
    assert!(hits > 0 && misses > 0, "{hits} hits, {misses} no-hits");
}

/// The shape generator reaches past one 16-column block, including partial last blocks, and
/// the logits generator reaches its documented bound (sanity of the generators used above).
#[test]
fn generators_cover_multi_and_partial_blocks_and_wide_logits() {
    use proptest::strategy::ValueTree;
    use radar_ogm::testkit::strategies::logits;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let (mut single, mut multi, mut partial) = (0, 0, 0);
    for _ in 0..200 {
        let (a, r) = small_shape().new_tree(&mut runner).unwrap().current();
        assert!((1..=MAX_SHAPE_AZIMUTH_BINS).contains(&a) && (1..=40).contains(&r), "({a}, {r})");
        if a <= 16 {
            single += 1;
        } else {
            multi += 1;
            partial += usize::from(a % 16 != 0);
        }
    }
    println!("200 shapes: {single} single-block, {multi} multi-block ({partial} with a partial last block)");
    assert!(single > 20 && multi > 50 && partial > 40, "{single} single, {multi} multi, {partial} partial");
    let mut widest = 0.0f32;
    for _ in 0..20 {
        let l = logits(4, 10).new_tree(&mut runner).unwrap().current();
        widest = l.iter().fold(widest, |m, v| m.max(v.abs()));
    }
    assert!(widest > 0.9 * LOGIT_BOUND && widest <= LOGIT_BOUND, "widest logit {widest}");
}

/// The conformance kit on a real plugin: the CFAR-ISM estimator built through the registry.
#[test]
fn cfar_ism_passes_the_conformance_suite() {
    let geometry = PolarGeometry::compact();
    let mut registry = radar_ogm::EstimatorRegistry::new();
    radar_ogm_cfar::register(&mut registry);
    let mut estimator = registry.build_from_json(r#"{"kind": "cfar-ism"}"#, &geometry).unwrap();
    let report = radar_ogm::testkit::check_estimator(estimator.as_mut(), &geometry).unwrap_or_else(|f| panic!("{f}"));
    let fed = radar_ogm::testkit::ConformanceOptions::default().fixtures.len();
    assert_eq!(report.frames, fed, "every fixture estimated");
    println!(
        "cfar-ism: wall {:?}, targets {:?}, noise no-hit {:?}",
        report.wall_columns_found, report.target_columns_found, report.noise_columns_no_hit
    );
}
