//! Conformance kit for estimators and renderers (feature `testkit`).
//!
//! * [`strategies`]: proptest strategies with **bounded floats** (never NaN or infinite) for
//!   first-return distributions (random logits → softmax, one-hot, spread), first returns and
//!   grids.
//! * [`fixtures`]: small deterministic inputs — seeded radar cubes of any geometry (noise floor,
//!   a wall, point targets) and a wall-like first return.
//! * [`check_estimator`]: the conformance suite every [`OccupancyEstimator`] plugin runs in
//!   its tests (including `estimate_into` on a reused, dirty buffer = `estimate`).
//! * [`check_source`] and [`check_sources_agree`]: the conformance suite of a [`FrameSource`]
//!   (time order, indices, radar data that fit the geometry, odometry covering the frames, a
//!   sticky end, `next_frame_into` on a reused, dirty buffer = `next_frame`).
//! * [`check_visibility_consistent`]: the structural invariant of first-return grids.
//! * [`in_ci`] and [`prerequisite_missing`]: how a test whose prerequisite (KITTI scans, a
//!   Python with the reference packages, ONNX Runtime) is absent behaves — it **fails** in CI
//!   (`CI=true`, exported by `scripts/test-all.sh`) and skips loudly, naming what is missing,
//!   only outside it.
//!
//! A plugin enables it as a dev-dependency:
//! `radar-ogm = { workspace = true, features = ["testkit"] }`.
#![allow(
    clippy::indexing_slicing,
    reason = "test helpers over arrays they create (feature `testkit`, not used at run time)"
)]

use std::panic::{catch_unwind, AssertUnwindSafe};

use nalgebra::Isometry3;

use crate::adc::AdcFrame;
use crate::cube::RdaCube;
use crate::estimator::{Estimate, EstimatorInput, OccupancyEstimator};
use crate::first_return::{FirstReturn, FirstReturnDistribution};
use crate::geometry::PolarGeometry;
use crate::grid::{CellState, ThreeStateGrid};
use crate::pointcloud::PointCloud;
use crate::render::render_hard;
use crate::source::{FrameSource, LidarSweep, RadarData, SensorFrame};

/// Whether the tests run in CI: the environment variable `CI` is `true` or `1` (any case).
/// `scripts/test-all.sh`, hence `.ci/run`, exports `CI=true`; most CI services set it too.
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v.eq_ignore_ascii_case("true") || v == "1")
}

/// A test cannot run its check because a prerequisite is missing. In CI ([`in_ci`]) this
/// panics, so the test fails naming `test` and `what`; outside CI it writes a loud SKIPPED
/// line to the process's stderr (not through `eprintln!`, which libtest captures and hides for
/// passing tests) and returns, and the caller returns without asserting anything.
///
/// # Panics
/// In CI, always: that is its purpose.
pub fn prerequisite_missing(test: &str, what: &str) {
    assert!(!in_ci(), "CI is set, so `{test}` must run its check, but {what}");
    use std::io::Write;
    let _ = writeln!(
        std::io::stderr(),
        "\n******** SKIPPED `{test}` (not in CI; with CI=true this fails): {what} ********\n"
    );
}

/// Check the visibility structure of a three-state grid: along every column (near to far)
/// zero or more free cells, then at most one occupied cell, then zero or more unknown cells.
/// Returns the first offending (range bin, azimuth bin) and why.
pub fn check_visibility_consistent(grid: &ThreeStateGrid) -> Result<(), String> {
    for (azimuth_bin, column) in grid.cells.columns().into_iter().enumerate() {
        // Phase 0: free run; 1: just saw the occupied cell; 2: unknown run.
        let mut phase = 0u8;
        for (range_bin, &state) in column.iter().enumerate() {
            let next = match (phase, state) {
                (0, CellState::Free) => 0,
                (0, CellState::Occupied) => 1,
                (_, CellState::Unknown) => 2,
                (p, s) => {
                    return Err(format!(
                        "column {azimuth_bin}, range bin {range_bin}: {s:?} after {}",
                        ["free", "the occupied cell", "unknown"][p as usize]
                    ))
                }
            };
            phase = next;
        }
    }
    Ok(())
}

/// Proptest strategies with bounded floats (no NaN, no infinity).
pub mod strategies {
    use ndarray::Array2;
    use proptest::prelude::*;

    use crate::first_return::{FirstReturn, FirstReturnDistribution};
    use crate::grid::{CellState, ThreeStateGrid};

    /// Logits are drawn from [−LOGIT_BOUND, LOGIT_BOUND]. `FirstReturnDistribution::from_logits`
    /// accepts any finite logits (it subtracts the row maximum in f64); ±80 spans
    /// probabilities down to e^−160, far below f32's smallest normal, so the renderers meet
    /// exact zeros and ones as well as ordinary values.
    pub const LOGIT_BOUND: f32 = 80.0;

    /// The most azimuth columns [`small_shape`] draws: more than two of soft rendering's
    /// 16-column blocks, so single-block, multi-block and partial-block paths all occur.
    pub const MAX_SHAPE_AZIMUTH_BINS: usize = 40;

    /// Small grid shapes (A, R): 1..=[`MAX_SHAPE_AZIMUTH_BINS`] azimuth columns, 1..=40 range
    /// bins.
    pub fn small_shape() -> impl Strategy<Value = (usize, usize)> {
        (1usize..=MAX_SHAPE_AZIMUTH_BINS, 1usize..=40)
    }

    /// A × (R+1) logits in [−LOGIT_BOUND, LOGIT_BOUND].
    pub fn logits(azimuth_bins: usize, range_bins: usize) -> impl Strategy<Value = Array2<f32>> {
        let n = range_bins + 1;
        proptest::collection::vec(-LOGIT_BOUND..=LOGIT_BOUND, azimuth_bins * n).prop_map(move |v| {
            Array2::from_shape_vec((azimuth_bins, n), v).unwrap_or_else(|_| Array2::zeros((azimuth_bins, n)))
        })
    }

    /// Softmax of bounded random logits.
    pub fn softmax_distribution(
        azimuth_bins: usize,
        range_bins: usize,
    ) -> impl Strategy<Value = FirstReturnDistribution> {
        logits(azimuth_bins, range_bins)
            .prop_filter_map("finite logits", |l| FirstReturnDistribution::from_logits(l.view()).ok())
    }

    /// A first return per column: a hit in 0..R (weight 3) or no-hit R (weight 1).
    pub fn first_return(azimuth_bins: usize, range_bins: usize) -> impl Strategy<Value = FirstReturn> {
        let bin = prop_oneof![3 => 0..range_bins, 1 => Just(range_bins)];
        proptest::collection::vec(bin, azimuth_bins)
            .prop_filter_map("bins within 0..=R", move |bins| FirstReturn::new(bins, range_bins).ok())
    }

    /// The one-hot distribution of a random first return.
    pub fn one_hot_distribution(
        azimuth_bins: usize,
        range_bins: usize,
    ) -> impl Strategy<Value = FirstReturnDistribution> {
        first_return(azimuth_bins, range_bins).prop_map(|fr| FirstReturnDistribution::one_hot(&fr))
    }

    /// A spread distribution per column: a Gaussian bump over the range bins (centre anywhere
    /// in 0..R, width 0.3–R/2 bins) carrying mass 1 − q, plus no-hit mass q ∈ [0, 1].
    pub fn spread_distribution(
        azimuth_bins: usize,
        range_bins: usize,
    ) -> impl Strategy<Value = FirstReturnDistribution> {
        let r = range_bins as f64;
        let column = (0.0..r, 0.3..(0.5 * r).max(0.31), 0.0..=1.0f64);
        proptest::collection::vec(column, azimuth_bins).prop_filter_map("normalisable bump", move |cols| {
            let n = range_bins + 1;
            let mut probs = Array2::<f64>::zeros((azimuth_bins, n));
            for (a, (centre, width, no_hit)) in cols.into_iter().enumerate() {
                let bump: Vec<f64> =
                    (0..range_bins).map(|k| (-0.5 * ((k as f64 - centre) / width).powi(2)).exp()).collect();
                let total: f64 = bump.iter().sum();
                for (k, b) in bump.iter().enumerate() {
                    probs[[a, k]] = (1.0 - no_hit) * b / total;
                }
                probs[[a, range_bins]] = no_hit;
            }
            FirstReturnDistribution::from_probabilities(probs, 1e-9).ok()
        })
    }

    /// Any of the three distribution families.
    pub fn distribution(azimuth_bins: usize, range_bins: usize) -> impl Strategy<Value = FirstReturnDistribution> {
        prop_oneof![
            softmax_distribution(azimuth_bins, range_bins),
            one_hot_distribution(azimuth_bins, range_bins),
            spread_distribution(azimuth_bins, range_bins),
        ]
    }

    /// A distribution of a random small shape.
    pub fn any_distribution() -> impl Strategy<Value = FirstReturnDistribution> {
        small_shape().prop_flat_map(|(a, r)| distribution(a, r))
    }

    /// A first return of a random small shape.
    pub fn any_first_return() -> impl Strategy<Value = FirstReturn> {
        small_shape().prop_flat_map(|(a, r)| first_return(a, r))
    }

    /// A random cell state.
    pub fn cell_state() -> impl Strategy<Value = CellState> {
        prop_oneof![Just(CellState::Free), Just(CellState::Occupied), Just(CellState::Unknown)]
    }

    /// An (R, A) grid of independent random states (not visibility-consistent in general).
    pub fn three_state_grid(range_bins: usize, azimuth_bins: usize) -> impl Strategy<Value = ThreeStateGrid> {
        proptest::collection::vec(cell_state(), range_bins * azimuth_bins).prop_map(move |v| ThreeStateGrid {
            cells: Array2::from_shape_vec((range_bins, azimuth_bins), v)
                .unwrap_or_else(|_| Array2::from_elem((range_bins, azimuth_bins), CellState::Unknown)),
        })
    }
}

/// Small deterministic inputs.
pub mod fixtures {
    use crate::cube::RdaCube;
    use crate::first_return::FirstReturn;
    use crate::geometry::PolarGeometry;

    /// The kinds of fixture cube.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum FixtureKind {
        /// Rayleigh noise floor only (σ = 1).
        NoiseFloor,
        /// Noise plus a static wall: one strong return per column at a smoothly varying range,
        /// in the zero-Doppler bin and its neighbours; some columns have no wall (no-hit).
        Wall,
        /// Noise plus three point targets at fixed fractions of the grid, one of them moving.
        PointTargets,
    }

    /// All fixture kinds, in the order [`check_estimator`](super::check_estimator) feeds them.
    pub const ALL: [FixtureKind; 3] = [FixtureKind::NoiseFloor, FixtureKind::Wall, FixtureKind::PointTargets];

    /// A tiny seeded generator (SplitMix64), so fixtures need no `rand` dependency.
    #[derive(Clone, Debug)]
    pub struct SplitMix64(pub u64);

    impl SplitMix64 {
        /// Next 64 random bits.
        pub fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in (0, 1].
        pub fn uniform(&mut self) -> f64 {
            ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
        }
        /// Rayleigh-distributed magnitude with scale σ = 1 (|complex Gaussian| of unit σ per part).
        pub fn rayleigh(&mut self) -> f64 {
            (-2.0 * self.uniform().ln()).sqrt()
        }
    }

    /// The wall fixture's first return on a geometry: per column a range bin following a
    /// smooth curve between 20 % and 80 % of the range span; every seventh column is no-hit.
    pub fn wall_first_return(geometry: &PolarGeometry) -> FirstReturn {
        let (r, a) = geometry.grid_shape();
        let bins = (0..a)
            .map(|col| {
                if col % 7 == 3 {
                    return r;
                }
                let phase = col as f64 / a.max(1) as f64 * std::f64::consts::TAU;
                let frac = 0.5 + 0.3 * phase.sin();
                ((frac * r as f64) as usize).min(r - 1)
            })
            .collect();
        FirstReturn::new(bins, r).unwrap_or_else(|_| FirstReturn::all_no_hit(a, r))
    }

    /// A seeded fixture cube (linear magnitude) for a geometry.
    pub fn cube(geometry: &PolarGeometry, kind: FixtureKind) -> RdaCube {
        let (_, d, a) = geometry.cube_shape();
        let mut cube = RdaCube::zeros(geometry);
        let seed = match kind {
            FixtureKind::NoiseFloor => 1,
            FixtureKind::Wall => 2,
            FixtureKind::PointTargets => 3,
        };
        let mut rng = SplitMix64(seed);
        for v in cube.as_slice_mut() {
            *v = rng.rayleigh() as f32;
        }
        let mut view = cube.view_mut();
        let zero_doppler = d / 2;
        match kind {
            FixtureKind::NoiseFloor => {}
            FixtureKind::Wall => {
                let wall = wall_first_return(geometry);
                for col in 0..a {
                    if let Some(t) = wall.get(col) {
                        for (dd, gain) in [(0isize, 200.0f32), (-1, 60.0), (1, 60.0)] {
                            let db = (zero_doppler as isize + dd).rem_euclid(d as isize) as usize;
                            view[[t, db, col]] += gain;
                        }
                    }
                }
            }
            FixtureKind::PointTargets => {
                for t in point_targets(geometry) {
                    view[[t.range_bin, t.doppler_bin, t.azimuth_bin]] += t.gain;
                }
            }
        }
        cube
    }

    /// One point target of the [`FixtureKind::PointTargets`] cube.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct PointTarget {
        /// Range bin of the target's cell.
        pub range_bin: usize,
        /// Doppler bin (the zero-Doppler bin is D/2).
        pub doppler_bin: usize,
        /// Azimuth bin.
        pub azimuth_bin: usize,
        /// Linear magnitude added on top of the unit-σ Rayleigh noise.
        pub gain: f32,
    }

    /// The three point targets of the [`FixtureKind::PointTargets`] cube of a geometry: at 25 %,
    /// 50 % and 80 % of the range span, 30 %, 60 % and 90 % of the azimuth span, magnitudes 300,
    /// 150 and 80 (noise σ = 1); the second one moving (Doppler bin 3D/4). On a geometry with
    /// few azimuth bins two of them can share a column.
    pub fn point_targets(geometry: &PolarGeometry) -> Vec<PointTarget> {
        let (r, d, a) = geometry.cube_shape();
        [(0.25, 0.5, 0.3, 300.0f32), (0.5, 0.75, 0.6, 150.0), (0.8, 0.5, 0.9, 80.0)]
            .into_iter()
            .map(|(fr, fd, fa, gain)| PointTarget {
                range_bin: ((fr * r as f64) as usize).min(r.saturating_sub(1)),
                doppler_bin: ((fd * d as f64) as usize).min(d.saturating_sub(1)),
                azimuth_bin: ((fa * a as f64) as usize).min(a.saturating_sub(1)),
                gain,
            })
            .collect()
    }
}

/// What [`check_estimator_with`] checks beyond the always-on checks.
#[derive(Clone, Debug)]
pub struct ConformanceOptions {
    /// The fixtures fed, in order, as one sequence (timestamps 0, 0.1, 0.2 … s; vehicle
    /// moving forward at 5 m/s along world x).
    pub fixtures: Vec<fixtures::FixtureKind>,
    /// Also require the claimed grid to be the hard rendering of the claimed first return
    /// (true for first-return methods; false by default, because grid-based methods such as a
    /// log-odds ISM claim a grid of their own).
    pub require_grid_is_hard_render: bool,
    /// The accuracy floor on the wall, point-target and noise fixtures (on by default). Only
    /// an estimator that by design does not read the cube (a prior, an oracle, an untrained
    /// network) may set it to `None`, saying why where it does.
    pub accuracy: Option<AccuracyFloor>,
}

impl Default for ConformanceOptions {
    fn default() -> Self {
        ConformanceOptions {
            fixtures: fixtures::ALL.to_vec(),
            require_grid_is_hard_render: false,
            accuracy: Some(AccuracyFloor::default()),
        }
    }
}

/// How well an estimator must find what the fixture cubes hold (targets 80–300 × the unit-σ
/// Rayleigh noise, so any detector that reads the cube finds them). An estimator that ignores
/// its input — always no-hit, a constant range — fails it: no-hit misses the wall and the
/// targets, a constant range misses the wall, which varies between 20 % and 80 % of the range
/// span.
#[derive(Clone, Debug, PartialEq)]
pub struct AccuracyFloor {
    /// A first return counts as right within this many range bins of the truth.
    pub tolerance_bins: usize,
    /// [`FixtureKind::Wall`](fixtures::FixtureKind::Wall): the least fraction of the wall's
    /// columns (those with a wall) whose first return is within tolerance of the wall.
    pub min_wall_fraction: f64,
    /// [`FixtureKind::PointTargets`](fixtures::FixtureKind::PointTargets): the least fraction
    /// of the targets' columns whose first return is a hit no farther than the target
    /// (+ tolerance) — the target, or something nearer that the estimator remembers.
    pub min_target_fraction: f64,
    /// [`FixtureKind::NoiseFloor`](fixtures::FixtureKind::NoiseFloor) when it is the first
    /// fixture (nothing remembered yet): the least fraction of columns that are no-hit.
    pub min_noise_no_hit_fraction: f64,
}

impl Default for AccuracyFloor {
    fn default() -> Self {
        AccuracyFloor {
            tolerance_bins: 2,
            min_wall_fraction: 0.8,
            min_target_fraction: 1.0,
            min_noise_no_hit_fraction: 0.8,
        }
    }
}

/// What a passing conformance run observed.
#[derive(Clone, Debug, PartialEq)]
pub struct ConformanceReport {
    /// The estimator's name.
    pub name: String,
    /// Number of fixture frames estimated (per pass).
    pub frames: usize,
    /// Frames whose estimate carried a first-return distribution.
    pub with_distribution: usize,
    /// Frames whose estimate carried log-odds.
    pub with_log_odds: usize,
    /// Frames whose grid equals the hard rendering of their first return.
    pub grid_is_hard_render: usize,
    /// Wall fixtures: (columns with the wall found within the floor's tolerance, wall columns).
    /// Measured always; held to the floor when [`ConformanceOptions::accuracy`] is set.
    pub wall_columns_found: (usize, usize),
    /// Point-target fixtures: (target columns with a hit at or before the target, target
    /// columns).
    pub target_columns_found: (usize, usize),
    /// A noise-floor fixture fed first: (no-hit columns, columns).
    pub noise_columns_no_hit: (usize, usize),
}

/// A failed conformance run: every violated check, each naming the fixture (or frame) and the
/// field.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ConformanceFailure {
    /// The estimator's or source's name.
    pub name: String,
    /// One line per violation.
    pub failures: Vec<String>,
}

impl std::fmt::Display for ConformanceFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "`{}` failed {} conformance check(s):", self.name, self.failures.len())?;
        for line in &self.failures {
            writeln!(f, "  - {line}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ConformanceFailure {}

/// The conformance suite with default options; see [`check_estimator_with`].
pub fn check_estimator(
    estimator: &mut dyn OccupancyEstimator,
    geometry: &PolarGeometry,
) -> Result<ConformanceReport, ConformanceFailure> {
    check_estimator_with(estimator, geometry, &ConformanceOptions::default())
}

/// Run the conformance suite. It checks:
///
/// 1. `name()` is non-empty and `geometry()` is the same grid as `geometry`;
/// 2. after `reset()`, every fixture frame estimates without error or panic, and each
///    estimate has a first return of A columns over R bins (every entry in 0..=R), a grid of
///    shape (R, A), a distribution (if present) of shape A × (R+1) with finite entries in
///    [0, 1] and rows summing to 1 within 1e-6, and log-odds (if present) of shape (R, A),
///    all finite;
/// 3. optionally ([`ConformanceOptions::require_grid_is_hard_render`]) the grid is the hard
///    rendering of the first return (hence visibility-consistent);
/// 4. determinism: `reset()` then the same sequence gives identical estimates;
/// 5. the buffer path: `reset()` then the same sequence through `estimate_into` into **one**
///    reused buffer — dirty on entry (another shape, a stale distribution and log-odds) and
///    then holding the previous frame's estimate — gives exactly the estimates of `estimate`;
/// 6. a cube of the wrong shape (one range bin more; half the Doppler bins) is rejected with an
///    error, not a panic and not an estimate;
/// 7. accuracy ([`ConformanceOptions::accuracy`], on by default, see [`AccuracyFloor`]): the
///    first pass finds the wall of the wall fixture, a hit in every point target's column, and
///    mostly no-hit on a first noise-only frame — so an estimator that ignores its input fails.
///
/// The report's counts are what the run observed (frames that estimated, the accuracy counts),
/// not echoes of the options.
pub fn check_estimator_with(
    estimator: &mut dyn OccupancyEstimator,
    geometry: &PolarGeometry,
    options: &ConformanceOptions,
) -> Result<ConformanceReport, ConformanceFailure> {
    let name = estimator.name().to_owned();
    let mut failures = Vec::new();
    if name.trim().is_empty() {
        failures.push("name() is empty".to_owned());
    }
    if !estimator.geometry().same_grid(geometry) {
        failures.push(format!(
            "geometry() is `{}`, expected `{}`",
            estimator.geometry().describe(),
            geometry.describe()
        ));
    }

    let mut report = ConformanceReport {
        name: name.clone(),
        frames: 0,
        with_distribution: 0,
        with_log_odds: 0,
        grid_is_hard_render: 0,
        wall_columns_found: (0, 0),
        target_columns_found: (0, 0),
        noise_columns_no_hit: (0, 0),
    };
    let first = run_sequence(estimator, geometry, options, "first pass", &mut failures);
    for (frame, (kind, estimate)) in options.fixtures.iter().zip(&first).enumerate() {
        let Some(estimate) = estimate else { continue };
        report.frames += 1;
        check_estimate(geometry, *kind, estimate, options, &mut report, &mut failures);
        score_estimate(geometry, *kind, frame, estimate, options, &mut report);
    }
    if let Some(floor) = &options.accuracy {
        check_accuracy(floor, &report, &mut failures);
    }
    let second = run_sequence(estimator, geometry, options, "after reset()", &mut failures);
    for ((kind, a), b) in options.fixtures.iter().zip(&first).zip(&second) {
        if let (Some(a), Some(b)) = (a, b) {
            if a != b {
                failures.push(format!("fixture {kind:?}: estimate after reset() differs (not deterministic)"));
            }
        }
    }
    let buffered = run_sequence_into(estimator, geometry, options, &mut failures);
    for ((kind, a), b) in options.fixtures.iter().zip(&first).zip(&buffered) {
        if let (Some(a), Some(b)) = (a, b) {
            if a != b {
                failures.push(format!(
                    "fixture {kind:?}: estimate_into on a reused buffer differs from estimate ({})",
                    estimate_difference(a, b)
                ));
            }
        }
    }

    // Wrong shapes: the estimator must refuse them with an error.
    let spec = geometry.spec();
    let mut wrong = Vec::new();
    let mut longer = spec.clone();
    longer.range_bins += 1;
    wrong.push(("one range bin more", longer));
    if spec.doppler_bins > 1 {
        let mut fewer = spec.clone();
        fewer.doppler_bins /= 2;
        wrong.push(("half the Doppler bins", fewer));
    }
    for (what, spec) in wrong {
        let Ok(other) = PolarGeometry::from_spec(spec) else { continue };
        let cube = RdaCube::zeros(&other);
        let input = EstimatorInput::new(&cube, 100.0);
        match catch_unwind(AssertUnwindSafe(|| estimator.estimate(&input))) {
            Ok(Err(_)) => {}
            Ok(Ok(_)) => failures.push(format!("cube with {what} {:?} was accepted", cube.dim())),
            Err(_) => failures.push(format!("cube with {what} {:?} caused a panic", cube.dim())),
        }
    }
    estimator.reset();

    if failures.is_empty() {
        Ok(report)
    } else {
        Err(ConformanceFailure { name, failures })
    }
}

/// Count, for one first-pass estimate, what the accuracy floor looks at.
fn score_estimate(
    geometry: &PolarGeometry,
    kind: fixtures::FixtureKind,
    frame: usize,
    estimate: &Estimate,
    options: &ConformanceOptions,
    report: &mut ConformanceReport,
) {
    let tolerance = options.accuracy.as_ref().map_or(AccuracyFloor::default().tolerance_bins, |f| f.tolerance_bins);
    let (r, a) = geometry.grid_shape();
    let answer = estimate.first_return.bins();
    if answer.len() != a {
        return; // already a shape failure
    }
    match kind {
        fixtures::FixtureKind::Wall => {
            let wall = fixtures::wall_first_return(geometry);
            for (col, &truth) in wall.bins().iter().enumerate().filter(|(_, &t)| t < r) {
                report.wall_columns_found.1 += 1;
                if answer[col] < r && answer[col].abs_diff(truth) <= tolerance {
                    report.wall_columns_found.0 += 1;
                }
            }
        }
        fixtures::FixtureKind::PointTargets => {
            let mut columns: Vec<(usize, usize)> = Vec::new();
            for t in fixtures::point_targets(geometry) {
                // Two targets in one column: the nearer one is that column's truth.
                match columns.iter_mut().find(|(col, _)| *col == t.azimuth_bin) {
                    Some(entry) => entry.1 = entry.1.min(t.range_bin),
                    None => columns.push((t.azimuth_bin, t.range_bin)),
                }
            }
            for (col, truth) in columns {
                report.target_columns_found.1 += 1;
                if answer[col] < r && answer[col] <= truth + tolerance {
                    report.target_columns_found.0 += 1;
                }
            }
        }
        fixtures::FixtureKind::NoiseFloor if frame == 0 => {
            report.noise_columns_no_hit.1 += a;
            report.noise_columns_no_hit.0 += answer.iter().filter(|&&b| b >= r).count();
        }
        fixtures::FixtureKind::NoiseFloor => {}
    }
}

fn check_accuracy(floor: &AccuracyFloor, report: &ConformanceReport, failures: &mut Vec<String>) {
    let checks = [
        ("wall fixture: columns whose first return is the wall", report.wall_columns_found, floor.min_wall_fraction),
        (
            "point-target fixture: target columns with a hit at or before the target",
            report.target_columns_found,
            floor.min_target_fraction,
        ),
        ("noise fixture (first frame): no-hit columns", report.noise_columns_no_hit, floor.min_noise_no_hit_fraction),
    ];
    for (what, (found, of), min) in checks {
        if of > 0 && (found as f64) < min * of as f64 {
            failures.push(format!(
                "accuracy: {what}: {found} of {of} ({:.1} %), the floor is {:.1} % (within ±{} bins)",
                100.0 * found as f64 / of as f64,
                100.0 * min,
                floor.tolerance_bins
            ));
        }
    }
}

fn run_sequence(
    estimator: &mut dyn OccupancyEstimator,
    geometry: &PolarGeometry,
    options: &ConformanceOptions,
    pass: &str,
    failures: &mut Vec<String>,
) -> Vec<Option<Estimate>> {
    estimator.reset();
    let mut out = Vec::with_capacity(options.fixtures.len());
    for (frame, &kind) in options.fixtures.iter().enumerate() {
        let cube = fixtures::cube(geometry, kind);
        let t = frame as f64 * 0.1;
        let pose = Isometry3::translation(5.0 * t, 0.0, 0.0);
        let input = EstimatorInput::new(&cube, t).with_pose(pose);
        match catch_unwind(AssertUnwindSafe(|| estimator.estimate(&input))) {
            Ok(Ok(e)) => out.push(Some(e)),
            Ok(Err(e)) => {
                failures.push(format!("{pass}, fixture {kind:?} (frame {frame}): estimate failed: {e}"));
                out.push(None);
            }
            Err(_) => {
                failures.push(format!("{pass}, fixture {kind:?} (frame {frame}): estimate panicked"));
                out.push(None);
            }
        }
    }
    out
}

/// A buffer that fits no geometry and carries stale optional parts, so that an
/// `estimate_into` which does not overwrite every field is caught.
fn dirty_estimate(geometry: &PolarGeometry) -> Estimate {
    let (r, a) = geometry.grid_shape();
    let (r, a) = (r + 1, a.max(1) + 1);
    let stale = FirstReturn::all_no_hit(a, r);
    Estimate {
        distribution: Some(FirstReturnDistribution::one_hot(&stale)),
        first_return: stale,
        grid: ThreeStateGrid::filled(r, a, CellState::Occupied),
        log_odds: Some(ndarray::Array2::from_elem((r, a), 123.0)),
    }
}

fn estimate_difference(a: &Estimate, b: &Estimate) -> &'static str {
    if a.first_return != b.first_return {
        "first return"
    } else if a.grid != b.grid {
        "grid"
    } else if a.distribution != b.distribution {
        "distribution"
    } else {
        "log-odds"
    }
}

fn run_sequence_into(
    estimator: &mut dyn OccupancyEstimator,
    geometry: &PolarGeometry,
    options: &ConformanceOptions,
    failures: &mut Vec<String>,
) -> Vec<Option<Estimate>> {
    estimator.reset();
    let mut buffer = dirty_estimate(geometry);
    let mut out = Vec::with_capacity(options.fixtures.len());
    for (frame, &kind) in options.fixtures.iter().enumerate() {
        let cube = fixtures::cube(geometry, kind);
        let t = frame as f64 * 0.1;
        let pose = Isometry3::translation(5.0 * t, 0.0, 0.0);
        let input = EstimatorInput::new(&cube, t).with_pose(pose);
        match catch_unwind(AssertUnwindSafe(|| estimator.estimate_into(&input, &mut buffer))) {
            Ok(Ok(())) => out.push(Some(buffer.clone())),
            Ok(Err(e)) => {
                failures.push(format!("estimate_into, fixture {kind:?} (frame {frame}): failed: {e}"));
                out.push(None);
            }
            Err(_) => {
                failures.push(format!("estimate_into, fixture {kind:?} (frame {frame}): panicked"));
                out.push(None);
            }
        }
    }
    out
}

fn check_estimate(
    geometry: &PolarGeometry,
    kind: fixtures::FixtureKind,
    estimate: &Estimate,
    options: &ConformanceOptions,
    report: &mut ConformanceReport,
    failures: &mut Vec<String>,
) {
    let (r, a) = geometry.grid_shape();
    let fr: &FirstReturn = &estimate.first_return;
    if (fr.range_bins(), fr.azimuth_bins()) != (r, a) {
        failures.push(format!(
            "fixture {kind:?}: first return has R = {}, A = {}; expected R = {r}, A = {a}",
            fr.range_bins(),
            fr.azimuth_bins()
        ));
    }
    if let Some((col, &b)) = fr.bins().iter().enumerate().find(|(_, &b)| b > r) {
        failures.push(format!("fixture {kind:?}: first return of column {col} is {b} > R = {r}"));
    }
    if estimate.grid.dim() != (r, a) {
        failures.push(format!("fixture {kind:?}: grid is {:?}, expected ({r}, {a})", estimate.grid.dim()));
    }
    let is_hard = fr.range_bins() == r && render_hard(fr) == estimate.grid;
    if is_hard {
        report.grid_is_hard_render += 1;
    } else if options.require_grid_is_hard_render {
        let why = check_visibility_consistent(&estimate.grid).err().unwrap_or_else(|| "structure differs".into());
        failures.push(format!("fixture {kind:?}: grid is not the hard rendering of the first return ({why})"));
    }
    if let Some(dist) = &estimate.distribution {
        report.with_distribution += 1;
        if (dist.azimuth_bins(), dist.range_bins()) != (a, r) {
            failures.push(format!(
                "fixture {kind:?}: distribution is {} × {}, expected {a} × {}",
                dist.azimuth_bins(),
                dist.range_bins() + 1,
                r + 1
            ));
        }
        for (col, row) in dist.probabilities().outer_iter().enumerate() {
            if let Some((k, p)) = row.iter().enumerate().find(|(_, p)| !(p.is_finite() && (0.0..=1.0).contains(*p))) {
                failures.push(format!("fixture {kind:?}: distribution column {col}, bin {k} is {p}"));
                break;
            }
            let sum: f64 = row.sum();
            if (sum - 1.0).abs() > 1e-6 {
                failures.push(format!("fixture {kind:?}: distribution column {col} sums to {sum}"));
                break;
            }
        }
    }
    if let Some(lo) = &estimate.log_odds {
        report.with_log_odds += 1;
        if lo.dim() != (r, a) {
            failures.push(format!("fixture {kind:?}: log-odds are {:?}, expected ({r}, {a})", lo.dim()));
        }
        if let Some(((rr, aa), v)) = lo.indexed_iter().find(|(_, v)| !v.is_finite()) {
            failures.push(format!("fixture {kind:?}: log-odds at ({rr}, {aa}) is {v}"));
        }
    }
}

/// Options of [`check_source_with`] and [`check_sources_agree`].
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SourceCheckOptions {
    /// Read at most this many frames (`None`: to the end, which also checks `len_hint` and the
    /// sticky end).
    pub max_frames: Option<usize>,
}

/// What a passing source conformance run observed.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SourceReport {
    /// The source's name.
    pub name: String,
    /// Frames read.
    pub frames: usize,
    /// Frames with a cube.
    pub cube_frames: usize,
    /// Frames with ADC samples.
    pub adc_frames: usize,
    /// Frames with a LiDAR sweep.
    pub with_lidar: usize,
    /// Frames read through `next_frame_into` into a reused, deliberately dirty buffer.
    pub into_reused_buffer: usize,
    /// Whether the end was reached (and checked to be sticky).
    pub reached_end: bool,
}

/// A sweep no source produces: left in a buffer to catch a `next_frame_into` that does not
/// clear or overwrite the LiDAR part.
fn sentinel_sweep() -> LidarSweep {
    LidarSweep { timestamp: -123_456.0, cloud: PointCloud { points: vec![[9.0e6, -9.0e6, 9.0e6, -1.0]] } }
}

/// Make a reused buffer dirty: a sentinel sweep always, and every other time radar data of the
/// wrong variant and shape (so the source must replace, not assume, its buffer).
fn dirty_frame(frame: &mut SensorFrame, round: usize) {
    frame.lidar = Some(sentinel_sweep());
    frame.index = usize::MAX;
    frame.timestamp = f64::NAN;
    if round % 2 == 1 {
        frame.radar = match frame.radar {
            RadarData::Cube(_) => RadarData::Adc(AdcFrame { data: ndarray::Array3::zeros((1, 2, 3)) }),
            RadarData::Adc(_) => RadarData::Cube(RdaCube::default()),
        };
    }
}

/// Checks of one frame against the source's contract; `previous` = (index, timestamp) of the
/// frame before, `adc_shape` the first ADC frame's shape.
fn check_frame(
    source: &dyn FrameSource,
    frame: &SensorFrame,
    previous: Option<(usize, f64)>,
    adc_shape: &mut Option<(usize, usize, usize)>,
    how: &str,
    failures: &mut Vec<String>,
) {
    let at = format!("frame {} ({how})", frame.index);
    let expected_index = previous.map_or(0, |(i, _)| i + 1);
    if frame.index != expected_index {
        failures.push(format!("{at}: index {} where {expected_index} was expected", frame.index));
    }
    if !frame.timestamp.is_finite() {
        failures.push(format!("{at}: timestamp {} is not finite", frame.timestamp));
    } else if let Some((_, t)) = previous {
        if frame.timestamp <= t {
            failures.push(format!("{at}: timestamp {} s not after the previous frame's {t} s", frame.timestamp));
        }
    }
    match &frame.radar {
        RadarData::Cube(cube) => {
            let expected = source.geometry().cube_shape();
            if cube.dim() != expected {
                failures.push(format!("{at}: cube {:?}, the geometry says {expected:?}", cube.dim()));
            } else if let Some(i) = cube.as_slice().iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
                failures.push(format!(
                    "{at}: cube value {} at flat index {i} (must be finite and ≥ 0)",
                    cube.as_slice()[i]
                ));
            }
        }
        RadarData::Adc(adc) => {
            let (s, l, c) = adc.dim();
            if s == 0 || l == 0 || c == 0 {
                failures.push(format!("{at}: empty ADC frame {:?}", adc.dim()));
            }
            match adc_shape {
                Some(shape) if *shape != adc.dim() => {
                    failures.push(format!("{at}: ADC frame {:?}, earlier frames {shape:?}", adc.dim()))
                }
                Some(_) => {}
                None => *adc_shape = Some(adc.dim()),
            }
            if adc.data.iter().any(|v| !(v.re.is_finite() && v.im.is_finite())) {
                failures.push(format!("{at}: non-finite ADC sample"));
            }
        }
    }
    if let Some(sweep) = &frame.lidar {
        if *sweep == sentinel_sweep() {
            failures.push(format!("{at}: the buffer's stale LiDAR sweep was left in place"));
        } else {
            if !sweep.timestamp.is_finite() {
                failures.push(format!("{at}: LiDAR timestamp {} is not finite", sweep.timestamp));
            }
            if sweep.cloud.points.iter().any(|p| !p.iter().all(|v| v.is_finite())) {
                failures.push(format!("{at}: non-finite LiDAR point"));
            }
        }
    }
    if let Err(e) = source.odometry().pose_at(frame.timestamp) {
        failures.push(format!("{at}: the odometry does not cover the frame ({e})"));
    }
}

/// The source conformance suite with default options; see [`check_source_with`].
pub fn check_source(source: &mut dyn FrameSource) -> Result<SourceReport, ConformanceFailure> {
    check_source_with(source, &SourceCheckOptions::default())
}

/// Run the source conformance suite on a freshly built source. It reads two frames through
/// `next_frame_into` (into one reused buffer, made dirty before every call: a stale sentinel
/// LiDAR sweep, and every other time radar data of the wrong variant and shape), then one
/// through `next_frame`, and so on, and checks:
///
/// 1. `name()` is non-empty, the geometry's grid is non-empty, the extrinsics are finite;
/// 2. no call errors or panics;
/// 3. indices 0, 1, 2, …; timestamps finite and strictly increasing;
/// 4. a cube has the geometry's (R, D, A) shape and finite values ≥ 0; ADC frames are non-empty,
///    finite and all of one shape;
/// 5. a LiDAR sweep has a finite time and finite points, and a stale sweep in the buffer is never
///    passed off as the frame's (a frame without a sweep must clear it);
/// 6. the odometry covers every frame's timestamp;
/// 7. at the end: as many frames as `len_hint` said, and the end is sticky (`next_frame_into`
///    keeps returning `Ok(false)` and leaves the buffer alone, `next_frame` returns `Ok(None)`).
///
/// [`check_sources_agree`] adds the check that the two paths give the same frames.
pub fn check_source_with(
    source: &mut dyn FrameSource,
    options: &SourceCheckOptions,
) -> Result<SourceReport, ConformanceFailure> {
    let name = source.name().to_owned();
    let mut failures = Vec::new();
    if name.trim().is_empty() {
        failures.push("name() is empty".to_owned());
    }
    let (r, a) = source.geometry().grid_shape();
    if r == 0 || a == 0 {
        failures.push(format!("geometry() has an empty grid ({r} × {a})"));
    }
    for (which, e) in [("radar", source.radar_extrinsic()), ("LiDAR", source.lidar_extrinsic())] {
        if e.translation.vector.iter().chain(e.rotation.coords.iter()).any(|v| !v.is_finite()) {
            failures.push(format!("{which} extrinsic is not finite"));
        }
    }
    let mut report = SourceReport { name: name.clone(), ..SourceReport::default() };
    let mut buffer = SensorFrame::empty();
    let mut previous: Option<(usize, f64)> = None;
    let mut adc_shape = None;
    let limit = options.max_frames.unwrap_or(usize::MAX);
    while report.frames < limit {
        // Two frames through the buffer path, then one through `next_frame`, so that either
        // path meets frames of every kind.
        let use_into = report.frames % 3 != 2;
        let frame = if use_into {
            dirty_frame(&mut buffer, report.into_reused_buffer);
            match catch_unwind(AssertUnwindSafe(|| source.next_frame_into(&mut buffer))) {
                Ok(Ok(true)) => Some(buffer.clone()),
                Ok(Ok(false)) => None,
                Ok(Err(e)) => {
                    failures.push(format!("next_frame_into after {} frame(s) failed: {e}", report.frames));
                    break;
                }
                Err(_) => {
                    failures.push(format!("next_frame_into after {} frame(s) panicked", report.frames));
                    break;
                }
            }
        } else {
            match catch_unwind(AssertUnwindSafe(|| source.next_frame())) {
                Ok(Ok(frame)) => frame,
                Ok(Err(e)) => {
                    failures.push(format!("next_frame after {} frame(s) failed: {e}", report.frames));
                    break;
                }
                Err(_) => {
                    failures.push(format!("next_frame after {} frame(s) panicked", report.frames));
                    break;
                }
            }
        };
        let Some(frame) = frame else {
            report.reached_end = true;
            break;
        };
        let how = if use_into { "next_frame_into, reused dirty buffer" } else { "next_frame" };
        check_frame(&*source, &frame, previous, &mut adc_shape, how, &mut failures);
        previous = Some((frame.index, frame.timestamp));
        report.frames += 1;
        report.into_reused_buffer += usize::from(use_into);
        match frame.radar {
            RadarData::Cube(_) => report.cube_frames += 1,
            RadarData::Adc(_) => report.adc_frames += 1,
        }
        report.with_lidar += usize::from(frame.lidar.is_some());
    }
    if !report.reached_end && options.max_frames.is_none() && failures.is_empty() {
        failures.push("the source did not end".to_owned());
    }
    if report.reached_end {
        if let Some(n) = source.len_hint() {
            if n != report.frames {
                failures.push(format!("len_hint() says {n} frames, the source gave {}", report.frames));
            }
        }
        let before = buffer.clone();
        for attempt in 1..=2 {
            match catch_unwind(AssertUnwindSafe(|| source.next_frame_into(&mut buffer))) {
                Ok(Ok(false)) => {}
                Ok(Ok(true)) => failures.push(format!("next_frame_into call {attempt} after the end gave a frame")),
                Ok(Err(e)) => failures.push(format!("next_frame_into call {attempt} after the end failed: {e}")),
                Err(_) => failures.push(format!("next_frame_into call {attempt} after the end panicked")),
            }
        }
        // NaN timestamps of the dirty buffer never compare equal; compare the rest.
        if buffer.radar != before.radar || buffer.lidar != before.lidar || buffer.index != before.index {
            failures.push("next_frame_into at the end changed the buffer".to_owned());
        }
        match catch_unwind(AssertUnwindSafe(|| source.next_frame())) {
            Ok(Ok(None)) => {}
            Ok(Ok(Some(_))) => failures.push("next_frame after the end gave a frame".to_owned()),
            Ok(Err(e)) => failures.push(format!("next_frame after the end failed: {e}")),
            Err(_) => failures.push("next_frame after the end panicked".to_owned()),
        }
    }
    if failures.is_empty() {
        Ok(report)
    } else {
        Err(ConformanceFailure { name, failures })
    }
}

/// The buffer path agrees with the allocating one: `into` (read with `next_frame_into` into one
/// reused buffer, dirty before every call) and `owned` (read with `next_frame`) must be two
/// identically built sources, and every frame — index, timestamp, radar data bit for bit, LiDAR
/// sweep — must be equal, and both must end together. Returns the number of frames compared.
pub fn check_sources_agree(
    into: &mut dyn FrameSource,
    owned: &mut dyn FrameSource,
    options: &SourceCheckOptions,
) -> Result<usize, ConformanceFailure> {
    let name = into.name().to_owned();
    let mut failures = Vec::new();
    let mut buffer = SensorFrame::empty();
    let mut frames = 0usize;
    let limit = options.max_frames.unwrap_or(usize::MAX);
    while frames < limit {
        dirty_frame(&mut buffer, frames);
        let a = match catch_unwind(AssertUnwindSafe(|| into.next_frame_into(&mut buffer))) {
            Ok(Ok(more)) => more,
            Ok(Err(e)) => {
                failures.push(format!("next_frame_into after {frames} frame(s) failed: {e}"));
                break;
            }
            Err(_) => {
                failures.push(format!("next_frame_into after {frames} frame(s) panicked"));
                break;
            }
        };
        let b = match catch_unwind(AssertUnwindSafe(|| owned.next_frame())) {
            Ok(Ok(frame)) => frame,
            Ok(Err(e)) => {
                failures.push(format!("next_frame after {frames} frame(s) failed: {e}"));
                break;
            }
            Err(_) => {
                failures.push(format!("next_frame after {frames} frame(s) panicked"));
                break;
            }
        };
        match (a, b) {
            (false, None) => break,
            (true, None) => {
                failures.push(format!("next_frame_into gave frame {} where next_frame had ended", buffer.index));
                break;
            }
            (false, Some(f)) => {
                failures.push(format!("next_frame_into ended where next_frame gave frame {}", f.index));
                break;
            }
            (true, Some(f)) => {
                let what = if buffer.index != f.index {
                    Some("index")
                } else if buffer.timestamp.to_bits() != f.timestamp.to_bits() {
                    Some("timestamp")
                } else if buffer.radar != f.radar {
                    Some("radar data")
                } else if buffer.lidar != f.lidar {
                    Some("LiDAR sweep")
                } else {
                    None
                };
                if let Some(what) = what {
                    failures.push(format!("frame {}: next_frame_into and next_frame differ in the {what}", f.index));
                }
            }
        }
        frames += 1;
    }
    if failures.is_empty() {
        Ok(frames)
    } else {
        Err(ConformanceFailure { name, failures })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Result;

    /// A minimal first-return estimator: per column, the nearest range bin whose Doppler maximum
    /// exceeds a threshold.
    struct Threshold {
        geometry: PolarGeometry,
        threshold: f32,
        /// Misbehaviours to exercise the suite.
        panic_on_bad_shape: bool,
        drift: bool,
        stale_log_odds: bool,
        frames_seen: usize,
    }

    impl Threshold {
        fn new(geometry: &PolarGeometry) -> Self {
            Threshold {
                geometry: geometry.clone(),
                threshold: 30.0,
                panic_on_bad_shape: false,
                drift: false,
                stale_log_odds: false,
                frames_seen: 0,
            }
        }
    }

    impl OccupancyEstimator for Threshold {
        fn name(&self) -> &str {
            "threshold"
        }
        fn geometry(&self) -> &PolarGeometry {
            &self.geometry
        }
        fn estimate_into(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> Result<()> {
            let estimate = self.compute(input)?;
            if self.stale_log_odds {
                // Misbehaviour: leaves the reused buffer's log-odds as they were (fine on a fresh
                // `Estimate::empty`, wrong on a reused one).
                out.first_return = estimate.first_return;
                out.grid = estimate.grid;
                out.distribution = estimate.distribution;
            } else {
                *out = estimate;
            }
            Ok(())
        }
        fn reset(&mut self) {}
    }

    impl Threshold {
        fn compute(&mut self, input: &EstimatorInput<'_>) -> Result<Estimate> {
            if self.panic_on_bad_shape {
                assert_eq!(input.cube.dim(), self.geometry.cube_shape());
            }
            input.cube.check_geometry(&self.geometry)?;
            self.frames_seen += 1;
            let max = input.cube.doppler_max();
            let (r, a) = self.geometry.grid_shape();
            // A "drifting" estimator lowers its threshold with every frame it has ever seen,
            // even across reset(): not deterministic.
            let threshold = if self.drift { self.threshold / self.frames_seen as f32 } else { self.threshold };
            let bins = (0..a).map(|col| (0..r).find(|&row| max[[row, col]] > threshold).unwrap_or(r)).collect();
            let first_return = FirstReturn::new(bins, r)?;
            let grid = render_hard(&first_return);
            Ok(Estimate { first_return, grid, distribution: None, log_odds: None })
        }
    }

    #[test]
    fn a_well_behaved_estimator_passes() {
        let g = PolarGeometry::compact();
        let mut est = Threshold::new(&g);
        let options = ConformanceOptions { require_grid_is_hard_render: true, ..Default::default() };
        let report = check_estimator_with(&mut est, &g, &options).unwrap();
        assert_eq!(report.frames, options.fixtures.len(), "every fixture estimated");
        assert_eq!(report.grid_is_hard_render, report.frames);
        println!(
            "threshold estimator: wall {:?}, targets {:?}, noise no-hit {:?}",
            report.wall_columns_found, report.target_columns_found, report.noise_columns_no_hit
        );
        // The counts are the fixtures' own: every wall column, every target column, every column.
        let wall_columns = fixtures::wall_first_return(&g).bins().iter().filter(|&&b| b < g.range_bins()).count();
        assert_eq!(report.wall_columns_found.1, wall_columns);
        assert_eq!(report.target_columns_found.1, fixtures::point_targets(&g).len());
        assert_eq!(report.noise_columns_no_hit.1, g.azimuth_bins());
        // The wall fixture is found where it was put, except for columns where noise wins.
        let cube = fixtures::cube(&g, fixtures::FixtureKind::Wall);
        let e = est.estimate(&EstimatorInput::new(&cube, 0.0)).unwrap();
        let wall = fixtures::wall_first_return(&g);
        let agree = (0..g.azimuth_bins()).filter(|&c| e.first_return.bins()[c] == wall.bins()[c]).count();
        assert!(agree >= g.azimuth_bins() - 2, "{agree} of {}", g.azimuth_bins());
    }

    /// An estimator that never looks at the cube: one answer for every frame.
    struct Ignorant {
        geometry: PolarGeometry,
        /// The range bin of every column (R = no-hit).
        bin: usize,
    }

    impl OccupancyEstimator for Ignorant {
        fn name(&self) -> &str {
            "ignorant"
        }
        fn geometry(&self) -> &PolarGeometry {
            &self.geometry
        }
        fn estimate_into(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> Result<()> {
            input.cube.check_geometry(&self.geometry)?;
            let (r, a) = self.geometry.grid_shape();
            let first_return = FirstReturn::new(vec![self.bin.min(r); a], r)?;
            *out = Estimate { grid: render_hard(&first_return), first_return, distribution: None, log_odds: None };
            Ok(())
        }
        fn reset(&mut self) {}
    }

    /// Always no-hit, and a constant range anywhere in the wall's span, fail the accuracy floor
    /// (and pass everything else: only the floor catches them); without the floor they pass.
    #[test]
    fn estimators_that_ignore_their_input_fail_the_accuracy_floor() {
        {
            let g = PolarGeometry::compact();
            let r = g.range_bins();
            for bin in [r, 0, r / 5, r / 2, 4 * r / 5] {
                let mut est = Ignorant { geometry: g.clone(), bin };
                let failure = check_estimator(&mut est, &g).unwrap_err();
                assert!(failure.failures.iter().all(|f| f.starts_with("accuracy:")), "{failure}");
                assert!(failure.failures.iter().any(|f| f.contains("wall fixture")), "{failure}");
                let no_floor = ConformanceOptions { accuracy: None, ..Default::default() };
                let report = check_estimator_with(&mut est, &g, &no_floor).unwrap();
                println!(
                    "{} constant bin {bin}: wall {:?}, targets {:?}, noise no-hit {:?}",
                    g.name(),
                    report.wall_columns_found,
                    report.target_columns_found,
                    report.noise_columns_no_hit
                );
            }
        }
    }

    #[test]
    fn misbehaving_estimators_fail_with_reasons() {
        let g = PolarGeometry::compact();
        let mut panicky = Threshold::new(&g);
        panicky.panic_on_bad_shape = true;
        let failure = check_estimator(&mut panicky, &g).unwrap_err();
        assert!(failure.failures.iter().any(|f| f.contains("panic")), "{failure}");

        let mut drifting = Threshold::new(&g);
        drifting.drift = true;
        let failure = check_estimator(&mut drifting, &g).unwrap_err();
        assert!(failure.failures.iter().any(|f| f.contains("not deterministic")), "{failure}");

        // Different results only on the buffer path (but deterministic): caught by check 5.
        let mut sloppy = Threshold::new(&g);
        sloppy.stale_log_odds = true;
        let failure = check_estimator(&mut sloppy, &g).unwrap_err();
        assert!(failure.failures.iter().any(|f| f.contains("estimate_into on a reused buffer")), "{failure}");

        let mut wrong_geometry = Threshold::new(&PolarGeometry::radelft());
        let failure = check_estimator(&mut wrong_geometry, &g).unwrap_err();
        assert!(failure.failures.iter().any(|f| f.starts_with("geometry()")), "{failure}");
    }

    /// A tiny cube source: fixture cubes, a sweep on even frames; misbehaviours to exercise
    /// the source suite.
    struct Tiny {
        geometry: PolarGeometry,
        odometry: crate::odometry::OdometryTrack,
        frames: usize,
        next: usize,
        keep_stale_lidar: bool,
        restart_after_end: bool,
        repeat_time_at: Option<usize>,
    }

    impl Tiny {
        fn new(frames: usize) -> Self {
            let odometry =
                crate::odometry::OdometryTrack::new(vec![0.0, 10.0], vec![Isometry3::identity(); 2]).unwrap();
            Tiny {
                geometry: PolarGeometry::compact(),
                odometry,
                frames,
                next: 0,
                keep_stale_lidar: false,
                restart_after_end: false,
                repeat_time_at: None,
            }
        }
    }

    impl FrameSource for Tiny {
        fn name(&self) -> &str {
            "tiny"
        }
        fn geometry(&self) -> &PolarGeometry {
            &self.geometry
        }
        fn next_frame_into(&mut self, frame: &mut SensorFrame) -> Result<bool> {
            if self.next >= self.frames {
                if self.restart_after_end {
                    self.next = 0;
                }
                return Ok(false);
            }
            let k = self.next;
            self.next += 1;
            frame.index = k;
            frame.timestamp = if self.repeat_time_at == Some(k) { (k - 1) as f64 * 0.1 } else { k as f64 * 0.1 };
            let kind = fixtures::ALL[k % 3];
            *frame.radar.reuse_cube(&self.geometry) = fixtures::cube(&self.geometry, kind);
            if k % 2 == 0 {
                frame.set_lidar(frame.timestamp + 0.01, &[[1.0, 2.0, 0.5, k as f32]])?;
            } else if !self.keep_stale_lidar {
                frame.lidar = None;
            }
            Ok(true)
        }
        fn odometry(&self) -> &crate::odometry::OdometryTrack {
            &self.odometry
        }
        fn radar_extrinsic(&self) -> Isometry3<f64> {
            Isometry3::identity()
        }
        fn lidar_extrinsic(&self) -> Isometry3<f64> {
            Isometry3::identity()
        }
        fn len_hint(&self) -> Option<usize> {
            Some(self.frames)
        }
    }

    #[test]
    fn a_well_behaved_source_passes() {
        let report = check_source(&mut Tiny::new(5)).unwrap();
        assert_eq!((report.frames, report.cube_frames, report.with_lidar, report.into_reused_buffer), (5, 5, 3, 4));
        assert!(report.reached_end);
        let n = check_sources_agree(&mut Tiny::new(5), &mut Tiny::new(5), &SourceCheckOptions::default()).unwrap();
        assert_eq!(n, 5);
        let short = check_source_with(&mut Tiny::new(5), &SourceCheckOptions { max_frames: Some(2) }).unwrap();
        assert!(!short.reached_end);
    }

    #[test]
    fn misbehaving_sources_fail_with_reasons() {
        let mut stale = Tiny::new(4);
        stale.keep_stale_lidar = true;
        let failure = check_source(&mut stale).unwrap_err();
        assert!(failure.failures.iter().any(|f| f.contains("stale LiDAR sweep")), "{failure}");
        let mut a = Tiny::new(4);
        a.keep_stale_lidar = true;
        let failure = check_sources_agree(&mut a, &mut Tiny::new(4), &SourceCheckOptions::default()).unwrap_err();
        assert!(failure.failures.iter().any(|f| f.contains("LiDAR sweep")), "{failure}");

        let mut restarting = Tiny::new(3);
        restarting.restart_after_end = true;
        let failure = check_source(&mut restarting).unwrap_err();
        assert!(failure.failures.iter().any(|f| f.contains("after the end gave a frame")), "{failure}");

        let mut repeating = Tiny::new(4);
        repeating.repeat_time_at = Some(2);
        let failure = check_source(&mut repeating).unwrap_err();
        assert!(failure.failures.iter().any(|f| f.contains("frame 2") && f.contains("not after")), "{failure}");

        let mut uncovered = Tiny::new(3);
        uncovered.odometry =
            crate::odometry::OdometryTrack::new(vec![0.05, 10.0], vec![Isometry3::identity(); 2]).unwrap();
        let failure = check_source(&mut uncovered).unwrap_err();
        assert!(failure.failures.iter().any(|f| f.starts_with("frame 0") && f.contains("odometry")), "{failure}");
    }

    #[test]
    fn visibility_checker_names_the_offending_cell() {
        let mut grid = ThreeStateGrid::filled(4, 2, CellState::Free);
        assert!(check_visibility_consistent(&grid).is_ok());
        grid.cells[[1, 1]] = CellState::Occupied;
        grid.cells[[2, 1]] = CellState::Occupied;
        let e = check_visibility_consistent(&grid).unwrap_err();
        assert!(e.contains("column 1, range bin 2"), "{e}");
        grid.cells[[2, 1]] = CellState::Unknown;
        grid.cells[[3, 1]] = CellState::Free;
        assert!(check_visibility_consistent(&grid).unwrap_err().contains("range bin 3"));
    }
}
