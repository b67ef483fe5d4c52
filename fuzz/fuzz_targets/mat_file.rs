//! Fuzz target: arbitrary bytes as a RaDelft `.mat` file (MATLAB v5/v7, `plugins/radelft`),
//! through the parser and the four readers (Pow cube, elevation index, Doppler fold,
//! timestamps) on a small geometry (R 4, D 4, A 3).
//!
//! Invariants: parsing never panics or allocates without bound (libFuzzer's RSS limit catches a
//! decompression bomb); every error names the file; an accepted Pow cube has the geometry's
//! shape and finite, non-negative magnitudes; an accepted elevation index is 1-based and at
//! most `MAX_ELEVATION_INDEX`; accepted timestamps are finite; a reader accepts only what the
//! parser accepts.
//!
//! Seeds: `fuzz/make_seeds.py` writes valid files of each kind (scipy `savemat`, compressed and
//! not) under `fuzz/corpus/mat_file/`.
#![no_main]

#[path = "common.rs"]
mod common;

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use radar_ogm::PolarGeometry;
use radar_ogm_radelft::mat;

/// The small geometry of the seeds: the compact grid cut to R 4, D 4, A 3.
fn geometry() -> &'static PolarGeometry {
    static G: OnceLock<PolarGeometry> = OnceLock::new();
    G.get_or_init(|| {
        let mut spec = PolarGeometry::compact().spec().clone();
        spec.name = "fuzz-mat".into();
        spec.range_bins = 4;
        spec.doppler_bins = 4;
        spec.azimuth_bins = 3;
        spec.excluded_sectors.clear();
        PolarGeometry::from_spec(spec).expect("the fuzz geometry")
    })
}

fuzz_target!(|data: &[u8]| {
    let g = geometry();
    let path = common::file("Pow_Frame_1.mat", data);
    let parsed = mat::parse_mat(&path, data);
    if let Err(e) = &parsed {
        common::assert_names(&e.to_string(), &path);
    }
    match mat::read_pow(&path, g) {
        Ok(cube) => {
            assert!(parsed.is_ok(), "read_pow accepted what parse_mat refused");
            assert_eq!(cube.dim(), g.cube_shape());
            assert!(cube.as_slice().iter().all(|v| v.is_finite() && *v >= 0.0), "a bad magnitude was accepted");
        }
        Err(e) => common::assert_names(&e.to_string(), &path),
    }
    match mat::read_ele(&path, g) {
        Ok(ele) => {
            assert!(parsed.is_ok(), "read_ele accepted what parse_mat refused");
            assert_eq!(ele.dim(), g.cube_shape());
            assert!(ele.iter().all(|&v| (1..=mat::MAX_ELEVATION_INDEX).contains(&v)), "a bad elevation index");
        }
        Err(e) => common::assert_names(&e.to_string(), &path),
    }
    match mat::read_dopfold(&path, g) {
        Ok(fold) => {
            assert!(parsed.is_ok(), "read_dopfold accepted what parse_mat refused");
            assert_eq!(fold.dim(), (g.range_bins(), g.doppler_bins()));
        }
        Err(e) => common::assert_names(&e.to_string(), &path),
    }
    match mat::read_timestamps(&path) {
        Ok(t) => {
            assert!(parsed.is_ok(), "read_timestamps accepted what parse_mat refused");
            assert!(t.iter().all(|v| v.is_finite()), "a non-finite timestamp was accepted");
        }
        Err(e) => common::assert_names(&e.to_string(), &path),
    }
});
