//! Fuzz target: arbitrary bytes as an `.npy` file through every reader the project uses.
//!
//! Invariants: a read never allocates more than the file holds (the header's shape × item size
//! must equal the data length, checked before allocating); an accepted array has exactly the
//! header's shape and round-trips through the writer (C order, little endian) to the same
//! values; every error names the file.
#![no_main]

#[path = "common.rs"]
mod common;

use libfuzzer_sys::fuzz_target;
use ndarray::{Ix1, Ix2, Ix3};
use num_complex::Complex32;
use radar_ogm::npy;

fuzz_target!(|data: &[u8]| {
    let path = common::file("input.npy", data);
    let header = npy::read_header(&path);
    match &header {
        Ok(h) => {
            assert_eq!(h.data_offset + h.data_bytes(), data.len() as u64, "accepted header with the wrong data length");
        }
        Err(e) => common::assert_names(&e.to_string(), &path),
    }
    macro_rules! check {
        ($t:ty, $d:ty) => {
            match npy::read::<$t, $d>(&path) {
                Ok(a) => {
                    let h = header.as_ref().expect("read accepted what read_header refused");
                    assert_eq!(a.shape(), &h.shape[..]);
                    let back = common::scratch().join("back.npy");
                    npy::write(&back, &a).expect("write back");
                    let again = npy::read::<$t, $d>(&back).expect("read back");
                    #[allow(clippy::eq_op, reason = "x != x is the NaN test for every element type")]
                    let same = a.iter().zip(again.iter()).all(|(x, y)| x == y || (x != x && y != y));
                    assert!(same, "the array changed in a write/read round trip");
                }
                Err(e) => common::assert_names(&e.to_string(), &path),
            }
        };
    }
    check!(f32, ndarray::IxDyn);
    check!(f64, Ix1);
    check!(f64, Ix2);
    check!(i16, Ix2);
    check!(u8, Ix2);
    check!(bool, Ix1);
    check!(Complex32, Ix3);
});
