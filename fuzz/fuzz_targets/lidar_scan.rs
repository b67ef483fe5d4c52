//! Fuzz target: arbitrary bytes as a KITTI `.bin` and as an `.npy` LiDAR scan.
//!
//! Invariants: an accepted scan has ≥ 1 point and finite coordinates (and intensities when the
//! file has them); a `.bin` is accepted exactly when its length is a non-zero multiple of 16
//! and every value is finite; every error names the file.
#![no_main]

#[path = "common.rs"]
mod common;

use libfuzzer_sys::fuzz_target;
use radar_ogm::labels::io::read_lidar_scan;

fuzz_target!(|data: &[u8]| {
    for name in ["scan.bin", "scan.npy"] {
        let path = common::file(name, data);
        match read_lidar_scan(&path) {
            Ok(scan) => {
                assert!(!scan.points.is_empty(), "an empty scan was accepted");
                let fields = if scan.has_intensity { 4 } else { 3 };
                assert!(scan.points.iter().all(|p| p[..fields].iter().all(|v| v.is_finite())));
                if name.ends_with(".bin") {
                    assert_eq!(data.len(), scan.points.len() * 16);
                }
            }
            Err(e) => {
                common::assert_names(&e.to_string(), &path);
                if name.ends_with(".bin") && !data.is_empty() && data.len() % 16 == 0 {
                    let all_finite =
                        data.chunks_exact(4).all(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]).is_finite());
                    assert!(!all_finite, "a well-formed finite .bin was refused: {e}");
                }
            }
        }
    }
});
