//! The RaDelft-specific tables agree with the devkit (radelft.md §2–§3).

use radar_ogm::SensorConfig;
use radar_ogm_frontend::{CascadeFrontend, FrontendParams, TdmaPlan};

/// `antenna_azimuthonly` of module_param.m, 1-based, position 0 first.
const DEVKIT_ULA_1B: [usize; 86] = [
    1, 2, 3, 4, 17, 18, 19, 20, 33, 34, 35, 5, 6, 7, 8, 21, 22, 23, 24, 37, 38, 39, 40, 53, 54, 55, 56, 69, 70, 71, 72,
    85, 86, 87, 88, 101, 102, 103, 104, 117, 118, 119, 120, 133, 134, 135, 9, 10, 11, 12, 13, 14, 15, 16, 29, 30, 31,
    32, 45, 46, 47, 48, 61, 62, 63, 64, 77, 78, 79, 80, 93, 94, 95, 96, 109, 110, 111, 112, 125, 126, 127, 128, 141,
    142, 143, 144,
];

#[test]
fn azimuth_only_channels_are_the_devkit_list() {
    let ula = SensorConfig::radelft().virtual_array.azimuth_only_channels().unwrap();
    let expected: Vec<usize> = DEVKIT_ULA_1B.iter().map(|c| c - 1).collect();
    assert_eq!(ula, expected);
    // Only the ULA and the 32 second channels of the overlap pairs go through the FFTs.
    let fe = CascadeFrontend::new(SensorConfig::radelft(), FrontendParams::default()).unwrap();
    assert_eq!(fe.processed_channels().len(), 86 + 32);
    let fe = CascadeFrontend::new(SensorConfig::radelft(), FrontendParams::without_tdma()).unwrap();
    assert_eq!(fe.processed_channels().len(), 86);
}

#[test]
fn radelft_hypotheses_are_the_devkit_folds() {
    let plan = TdmaPlan::new(12, 128, true);
    assert_eq!(plan.hypotheses(), 12);
    for b in 1..=128usize {
        for h in 1..=12i64 {
            let m = if b > 64 { h - 7 } else { h - 6 };
            let u = b as i64 + 128 * m;
            assert_eq!(plan.fold(b - 1, (h - 1) as usize), m, "b = {b}, h = {h}");
            assert_eq!(plan.unfolded_index(b - 1, (h - 1) as usize), u);
            let dphi = 2.0 * std::f64::consts::PI * (u - 64) as f64 / (12.0 * 128.0);
            assert!((plan.phase_step(b - 1, (h - 1) as usize) - dphi).abs() < 1e-12);
        }
    }
    // Unfolded span: u − 65 covers −768..767 exactly once per bin.
    let mut seen = vec![0u8; 1536];
    for b0 in 0..128 {
        for h in 0..12 {
            seen[(plan.unfolded_index(b0, h) - 65 + 768) as usize] += 1;
        }
    }
    assert!(seen.iter().all(|&n| n == 1));
}

#[test]
fn odd_tx_count_folds_are_symmetric() {
    // 3 TX, 32 bins: m ∈ {−1, 0, 1} in both halves; unfolded span −48..47 once each.
    let plan = TdmaPlan::new(3, 32, false);
    let mut seen = [0u8; 96];
    for b0 in 0..32 {
        for h in 0..3 {
            assert_eq!(plan.fold(b0, h), h as i64 - 1);
            seen[(plan.unfolded_index(b0, h) - 17 + 48) as usize] += 1;
        }
    }
    assert!(seen.iter().all(|&n| n == 1));
}
