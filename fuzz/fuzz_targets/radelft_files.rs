//! Fuzz target: the RaDelft plugin's other parsers — LiDAR sweep `.npy` files (structured or
//! plain arrays, either byte order, C or Fortran order), odometry topic files (one JSON object
//! or JSON Lines) and sweep file names (`SSSSSSSSSSSS.NNNNNNNNN`).
//!
//! Byte 0 picks the parser; the rest is the file (or the name, as lossy UTF-8).
//!
//! Invariants: nothing panics; every error names the file; an accepted sweep has finite
//! coordinates and finite intensities (non-finite points are dropped and counted, never
//! passed on) and round-trips through `write_sweep_plain`; an accepted topic has as many times
//! as poses, strictly increasing finite times and finite poses with unit quaternions; a parsed
//! name's seconds equal its integer nanoseconds.
#![no_main]

#[path = "common.rs"]
mod common;

use libfuzzer_sys::fuzz_target;
use radar_ogm_radelft::{lidar, odometry};

fuzz_target!(|data: &[u8]| {
    let Some((&which, body)) = data.split_first() else { return };
    match which % 3 {
        0 => {
            let path = common::file("000000000001.000000001.npy", body);
            match lidar::parse_sweep(&path, body) {
                Ok(sweep) => {
                    assert!(
                        sweep.points.iter().all(|p| p.iter().all(|v| v.is_finite())),
                        "a non-finite point was kept"
                    );
                    let back = common::scratch().join("back.npy");
                    lidar::write_sweep_plain(&back, &sweep.points).expect("write back");
                    let again = lidar::read_sweep(&back).expect("read back");
                    assert_eq!(again.points, sweep.points, "a sweep changed in a write/read round trip");
                    assert_eq!(again.dropped_non_finite, 0);
                }
                Err(e) => common::assert_names(&e.to_string(), &path),
            }
        }
        1 => {
            let path = common::file("gps_odom.topic.json", body);
            match odometry::read_topic(&path) {
                Ok(topic) => {
                    assert_eq!(topic.times.len(), topic.poses.len());
                    assert!(topic.times.iter().all(|t| t.is_finite()));
                    assert!(topic.times.windows(2).all(|w| w[0] < w[1]), "times not strictly increasing");
                    for p in &topic.poses {
                        assert!(p.translation.vector.iter().all(|v| v.is_finite()));
                        assert!((p.rotation.norm() - 1.0).abs() < 1e-9, "a non-unit quaternion");
                    }
                }
                Err(e) => common::assert_names(&e.to_string(), &path),
            }
        }
        _ => {
            let name = String::from_utf8_lossy(body);
            if let Some((seconds, ns)) = lidar::parse_timestamp(&name) {
                assert!(seconds.is_finite() && ns >= 0);
                assert!(
                    (seconds - ns as f64 * 1e-9).abs() <= 1e-6 * seconds.abs().max(1.0),
                    "{name}: {seconds} vs {ns}"
                );
            }
        }
    }
});
