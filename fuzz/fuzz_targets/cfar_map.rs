//! Fuzz target: the 2-D OS-CFAR on arbitrary small power maps and window parameters, against
//! the slow reference (explicit padding, sorting per cell).
//!
//! Invariants: parameters are accepted or refused without a panic (checked window arithmetic);
//! on a finite, non-negative map the fast detector equals the reference cell for cell; a map
//! with a NaN, an infinity or a negative value is refused with an error naming the cell.
#![no_main]

use libfuzzer_sys::fuzz_target;
use ndarray::Array2;
use radar_ogm_cfar::oscfar::detect_2d_reference;
use radar_ogm_cfar::{EdgeMode, OsCfar2d, OsCfar2dParams};

fuzz_target!(|data: &[u8]| {
    if data.len() < 8 {
        return;
    }
    let (rows, cols) = (1 + data[0] as usize % 24, 1 + data[1] as usize % 24);
    let params = OsCfar2dParams {
        train_range: data[2] as usize % 6,
        train_azimuth: data[3] as usize % 6,
        guard_range: data[4] as usize % 3,
        guard_azimuth: data[5] as usize % 3,
        rank: 1 + data[6] as usize % 40,
        pfa: [1e-1, 1e-2, 1e-4, 0.5][data[7] as usize % 4],
        edge: if data[7] & 0x80 == 0 { EdgeMode::Symmetric } else { EdgeMode::Circular },
    };
    let body = &data[8..];
    let mut bad = false;
    let map = Array2::from_shape_fn((rows, cols), |(r, c)| match body.get(r * cols + c).copied().unwrap_or(0) {
        0xFF => {
            bad = true;
            f32::NAN
        }
        0xFE => {
            bad = true;
            -1.0
        }
        b => (b as f32).powi(2) * 0.01,
    });
    let Ok(mut det) = OsCfar2d::new(params.clone()) else { return };
    let mut mask = Array2::from_elem((rows, cols), false);
    match det.detect_into(map.view(), mask.view_mut()) {
        Ok(count) => {
            assert!(!bad, "a NaN or negative power was accepted");
            let reference =
                detect_2d_reference(&params, map.view()).expect("the reference accepts what the detector did");
            assert_eq!(mask, reference, "fast and reference OS-CFAR differ");
            assert_eq!(count, mask.iter().filter(|&&m| m).count());
        }
        Err(e) => {
            let m = e.to_string();
            assert!(bad || m.contains("too small"), "a valid map was refused: {m}");
            if bad && !m.contains("too small") {
                assert!(m.contains("(row "), "the error does not name the cell: {m}");
            }
        }
    }
});
