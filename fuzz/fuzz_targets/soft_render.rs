//! Fuzz target: arbitrary bytes → first-return logits → soft and hard polar rendering, checking
//! the invariants rather than only "no panic":
//!
//! * every soft cell is non-negative and its three probabilities sum to 1 within 1e-6;
//! * P_occ equals the distribution's range part (eq. 3.31) within 1e-6;
//! * the hard grid of the argmax is visibility-consistent (free*, at most one occupied,
//!   unknown* per column; a no-hit column all free);
//! * the one-hot distribution of that first return renders soft exactly to the hard grid.
//!
//! Input layout: byte 0 → A = 1 + b % 48 (up to three of soft rendering's 16-column blocks, so
//! multi-block and partial-block widths occur), byte 1 → R = 1 + b % 64, then one byte per
//! logit (A·(R+1) of them, missing bytes read as 0) mapped to [−80, 79.375] in steps of 0.625
//! (the property tests' `LOGIT_BOUND`); bytes 0xFD / 0xFE become huge (±1e30) logits, which
//! must be accepted, and 0xFF a NaN logit, which must be rejected with an error.
//!
//! Run (nightly): `cd fuzz && cargo fuzz run soft_render`. Without cargo-fuzz installed, the
//! same build by hand: `RUSTFLAGS="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4
//! -Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table
//! -Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing -Cdebug-assertions"
//! cargo +nightly build --release --target x86_64-unknown-linux-gnu --bin soft_render`, then
//! `./target/x86_64-unknown-linux-gnu/release/soft_render corpus/soft_render -max_total_time=60`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use ndarray::Array2;
use radar_ogm::render::{render_hard, render_soft};
use radar_ogm::{CellState, FirstReturnDistribution};

fuzz_target!(|data: &[u8]| {
    if data.len() < 2 {
        return;
    }
    let azimuth_bins = 1 + data[0] as usize % 48;
    let range_bins = 1 + data[1] as usize % 64;
    let body = &data[2..];
    let mut non_finite = false;
    let logits = Array2::from_shape_fn((azimuth_bins, range_bins + 1), |(a, k)| {
        let b = body.get(a * (range_bins + 1) + k).copied().unwrap_or(0);
        match b {
            0xFD => 1e30,
            0xFE => -1e30,
            0xFF => {
                non_finite = true;
                f32::NAN
            }
            _ => (b as f32 - 128.0) * 0.625,
        }
    });
    let dist = match FirstReturnDistribution::from_logits(logits.view()) {
        Ok(d) => d,
        Err(e) => {
            assert!(non_finite, "finite logits rejected: {e}");
            return;
        }
    };
    assert!(!non_finite, "NaN logits accepted");

    let soft = render_soft(&dist);
    assert_eq!(soft.dim(), (range_bins, azimuth_bins));
    for ((r, a), &f) in soft.free.indexed_iter() {
        let (o, u) = (soft.occupied[[r, a]], soft.unknown[[r, a]]);
        assert!(f >= 0.0 && o >= 0.0 && u >= 0.0, "negative probability at ({r}, {a}): {f} {o} {u}");
        let sum = f as f64 + o as f64 + u as f64;
        assert!((sum - 1.0).abs() <= 1e-6, "cell ({r}, {a}) sums to {sum}");
        assert!((o as f64 - dist.column(a)[r]).abs() <= 1e-6, "P_occ({r}, {a}) differs from p_r");
    }

    let first_return = dist.argmax();
    let hard = render_hard(&first_return);
    for a in 0..azimuth_bins {
        let column = hard.cells.column(a);
        let mut phase = 0u8; // 0 free run, 1 after the occupied cell, 2 unknown run
        for &s in column.iter() {
            phase = match (phase, s) {
                (0, CellState::Free) => 0,
                (0, CellState::Occupied) => 1,
                (_, CellState::Unknown) => 2,
                (p, s) => panic!("column {a}: {s:?} after phase {p}"),
            };
        }
        if first_return.is_no_hit(a) {
            assert!(column.iter().all(|&s| s == CellState::Free), "no-hit column {a} not all free");
        }
    }

    let one_hot = render_soft(&FirstReturnDistribution::one_hot(&first_return));
    for ((r, a), &state) in hard.cells.indexed_iter() {
        let expect = |s: CellState| if state == s { 1.0f32 } else { 0.0 };
        assert_eq!(one_hot.free[[r, a]], expect(CellState::Free));
        assert_eq!(one_hot.occupied[[r, a]], expect(CellState::Occupied));
        assert_eq!(one_hot.unknown[[r, a]], expect(CellState::Unknown));
    }
});
