//! `CfarIsm::estimate_into` allocates nothing per frame once warm (K frames stored, a reused
//! `Estimate`), while the allocating `estimate` path does allocate — the control that shows the
//! counter sees allocations at all.
//!
//! Its own test binary because it installs a counting global allocator. Everything runs inside
//! a one-thread rayon pool, so that the count covers the detector's and ISM's parallel loops and
//! no other test's threads.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::Isometry3;
use radar_ogm::testkit::fixtures;
use radar_ogm::{Estimate, EstimatorInput, OccupancyEstimator, PolarGeometry};
use radar_ogm_cfar::{CfarIsm, CfarIsmParams, GridOutput, NoHitRendering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn estimate_into_does_not_allocate_once_warm() {
    let g = PolarGeometry::compact();
    let cubes: Vec<_> = fixtures::ALL.iter().map(|&k| fixtures::cube(&g, k)).collect();
    assert_eq!(cubes.len(), 3);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    for params in [
        CfarIsmParams::default(),
        CfarIsmParams { no_hit: NoHitRendering::Free, ..CfarIsmParams::default() },
        CfarIsmParams { grid: GridOutput::Thresholded, ..CfarIsmParams::default() },
    ] {
        let (into, allocating) = pool.install(|| {
            let mut est = CfarIsm::new(params, &g).unwrap();
            let mut out = Estimate::empty(&g);
            let mut frame = 0usize;
            let mut step = |est: &mut CfarIsm, out: &mut Estimate, buffered: bool| {
                let t = frame as f64 * 0.1;
                let input =
                    EstimatorInput::new(&cubes[frame % 3], t).with_pose(Isometry3::translation(0.5 * t, 0.0, 0.0));
                frame += 1;
                if buffered {
                    est.estimate_into(&input, out).unwrap();
                } else {
                    *out = est.estimate(&input).unwrap();
                }
            };
            // Warm-up: fill the K-frame ring buffer and every scratch buffer.
            for _ in 0..params.frames + 2 {
                step(&mut est, &mut out, true);
            }
            let before = ALLOCATIONS.load(Ordering::Relaxed);
            for _ in 0..10 {
                step(&mut est, &mut out, true);
            }
            let into = ALLOCATIONS.load(Ordering::Relaxed) - before;
            let before = ALLOCATIONS.load(Ordering::Relaxed);
            for _ in 0..10 {
                step(&mut est, &mut out, false);
            }
            (into, ALLOCATIONS.load(Ordering::Relaxed) - before)
        });
        assert_eq!(into, 0, "{params:?}: estimate_into allocated {into} times in 10 warm frames");
        assert!(allocating >= 10, "{params:?}: the control path allocated only {allocating} times");
    }
}
