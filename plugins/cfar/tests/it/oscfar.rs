//! OS-CFAR: threshold factor, false-alarm rates, fast = sort-per-cell reference, planted
//! targets, masking.

use ndarray::Array2;
use radar_ogm_cfar::oscfar::{
    detect_1d_reference, detect_2d_reference, false_alarm_probability, threshold_factor, OsCfar1d, OsCfar2d,
};
use radar_ogm_cfar::{EdgeMode, OsCfar1dParams, OsCfar2dParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp1};

fn exp_map(rng: &mut ChaCha8Rng, rows: usize, cols: usize) -> Array2<f32> {
    Array2::from_shape_simple_fn((rows, cols), || {
        let v: f64 = Exp1.sample(rng);
        v as f32
    })
}

#[test]
fn threshold_factor_reproduces_target_pfa() {
    for &(n, k) in &[(440usize, 300usize), (16, 12), (48, 36), (1, 1), (100, 100)] {
        for &pfa in &[1e-1, 1e-2, 1e-3, 1e-6] {
            let alpha = threshold_factor(n, k, pfa).unwrap();
            let back = false_alarm_probability(n, k, alpha);
            assert!((back / pfa - 1.0).abs() < 1e-9, "N {n} k {k} pfa {pfa}: α {alpha} gives {back}");
        }
    }
    // The devkit's figures (radelft.md §7, derived there independently).
    assert!((threshold_factor(440, 300, 1e-2).unwrap() - 4.0647).abs() < 1e-3);
    assert!((threshold_factor(16, 12, 1e-2).unwrap() - 4.4251).abs() < 1e-3);
    // Closed form for k = 1: P_FA = N/(N+α) → α = N(1/P_FA − 1).
    assert!((threshold_factor(10, 1, 0.2).unwrap() - 40.0).abs() < 1e-9);
    assert!(threshold_factor(10, 11, 0.1).is_err());
    assert!(threshold_factor(10, 5, 0.0).is_err());
    assert!(threshold_factor(10, 5, 1.0).is_err());
}

/// Measured false-alarm rate of the devkit's 2-D detector on i.i.d. exponential noise, counted
/// over cells whose window lies inside the map (at the edges the symmetric padding repeats
/// cells, so the design rate does not apply there).
fn measured_pfa_2d(pfa: f64, maps: usize, seed: u64) -> f64 {
    let params = OsCfar2dParams { pfa, ..OsCfar2dParams::default() };
    let mut det = OsCfar2d::new(params).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (rows, cols, h) = (300, 300, 10);
    let (mut alarms, mut cells) = (0usize, 0usize);
    for _ in 0..maps {
        let map = exp_map(&mut rng, rows, cols);
        let mask = det.detect(map.view()).unwrap();
        for r in h..rows - h {
            for c in h..cols - h {
                alarms += usize::from(mask[[r, c]]);
                cells += 1;
            }
        }
    }
    alarms as f64 / cells as f64
}

#[test]
fn false_alarm_rate_2d_matches_design() {
    let m = measured_pfa_2d(1e-2, 1, 1);
    eprintln!("2-D P_FA 1e-2: measured {m:.3e} over 78400 interior cells");
    assert!((m / 1e-2 - 1.0).abs() < 0.2, "P_FA 1e-2: measured {m}");
    let m = measured_pfa_2d(1e-3, 5, 2);
    eprintln!("2-D P_FA 1e-3: measured {m:.3e} over 392000 interior cells");
    assert!((m / 1e-3 - 1.0).abs() < 0.2, "P_FA 1e-3: measured {m}");
}

#[test]
fn false_alarm_rate_1d_matches_design() {
    for (pfa, profiles, seed) in [(1e-2, 1000, 3u64), (1e-3, 5000, 4)] {
        let det = OsCfar1d::new(OsCfar1dParams { pfa, ..OsCfar1dParams::default() }).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut out = vec![false; 128];
        let (mut alarms, mut cells) = (0usize, 0usize);
        for _ in 0..profiles {
            let p: Vec<f32> = (0..128).map(|_| Exp1.sample(&mut rng)).map(|v: f64| v as f32).collect();
            alarms += det.detect_into(&p, &mut out).unwrap();
            cells += 128;
        }
        let m = alarms as f64 / cells as f64;
        eprintln!("1-D P_FA {pfa:e}: measured {m:.3e} over {cells} bins");
        assert!((m / pfa - 1.0).abs() < 0.2, "1-D P_FA {pfa}: measured {m}");
    }
}

/// Random maps: exponential noise with planted strong cells, and integer-valued maps full of
/// ties; several window shapes, guard bands, ranks and both edge modes.
#[test]
fn fast_2d_equals_sort_per_cell_reference_exactly() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let configs = [
        OsCfar2dParams::default(),
        OsCfar2dParams {
            train_range: 3,
            train_azimuth: 2,
            guard_range: 1,
            guard_azimuth: 2,
            rank: 20,
            pfa: 1e-2,
            edge: EdgeMode::Symmetric,
        },
        OsCfar2dParams {
            train_range: 2,
            train_azimuth: 4,
            guard_range: 0,
            guard_azimuth: 1,
            rank: 1,
            pfa: 0.3,
            edge: EdgeMode::Circular,
        },
        OsCfar2dParams {
            train_range: 4,
            train_azimuth: 4,
            guard_range: 2,
            guard_azimuth: 2,
            rank: 56,
            pfa: 1e-3,
            edge: EdgeMode::Circular,
        },
        OsCfar2dParams {
            train_range: 1,
            train_azimuth: 1,
            guard_range: 0,
            guard_azimuth: 0,
            rank: 8,
            pfa: 0.05,
            edge: EdgeMode::Symmetric,
        },
    ];
    let mut total_detections = 0;
    for (i, params) in configs.iter().enumerate() {
        let mut det = OsCfar2d::new(*params).unwrap();
        for trial in 0..4 {
            let (rows, cols) = (rng.gen_range(25..50), rng.gen_range(25..45));
            let map = if trial % 2 == 0 {
                let mut m = exp_map(&mut rng, rows, cols);
                for _ in 0..20 {
                    let (r, c) = (rng.gen_range(0..rows), rng.gen_range(0..cols));
                    m[[r, c]] *= rng.gen_range(1.0..50.0);
                }
                m
            } else {
                Array2::from_shape_simple_fn((rows, cols), || rng.gen_range(0u8..6) as f32)
            };
            let fast = det.detect(map.view()).unwrap();
            let slow = detect_2d_reference(params, map.view()).unwrap();
            assert_eq!(fast, slow, "config {i} trial {trial} ({rows}×{cols})");
            total_detections += fast.iter().filter(|&&d| d).count();
        }
    }
    assert!(total_detections > 100, "the comparison must include detections, got {total_detections}");
}

#[test]
fn fast_1d_equals_sort_per_cell_reference_exactly() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let configs = [
        OsCfar1dParams::default(),
        OsCfar1dParams { edge: EdgeMode::Symmetric, ..OsCfar1dParams::default() },
        OsCfar1dParams { train_each_side: 5, guard_each_side: 2, rank: 7, pfa: 1e-2, edge: EdgeMode::Circular },
        OsCfar1dParams { train_each_side: 3, guard_each_side: 1, rank: 1, pfa: 0.2, edge: EdgeMode::Symmetric },
    ];
    let mut detections = 0;
    for params in &configs {
        let det = OsCfar1d::new(*params).unwrap();
        for trial in 0..50 {
            let n = rng.gen_range(40..140);
            let p: Vec<f32> = if trial % 2 == 0 {
                (0..n)
                    .map(|_| {
                        let v: f64 = Exp1.sample(&mut rng);
                        (v * rng.gen_range(1.0..3.0)) as f32
                    })
                    .collect()
            } else {
                (0..n).map(|_| rng.gen_range(0u8..5) as f32).collect()
            };
            let mut fast = vec![false; n];
            detections += det.detect_into(&p, &mut fast).unwrap();
            assert_eq!(fast, detect_1d_reference(params, &p).unwrap(), "{params:?} trial {trial}");
        }
    }
    assert!(detections > 50);
}

#[test]
fn planted_targets_are_detected_at_their_cells() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut map = exp_map(&mut rng, 200, 120);
    let targets: Vec<(usize, usize)> = (0..30).map(|i| (15 + (i % 6) * 30, 12 + (i / 6) * 22)).collect();
    for &(r, c) in &targets {
        map[[r, c]] = 1000.0; // 30 dB over the mean noise power
    }
    let mut det = OsCfar2d::new(OsCfar2dParams::default()).unwrap();
    let mask = det.detect(map.view()).unwrap();
    for &(r, c) in &targets {
        assert!(mask[[r, c]], "target at ({r}, {c}) missed");
    }
    let others = mask.iter().filter(|&&d| d).count() - targets.len();
    assert!(others < 2 * 240, "{others} false alarms on 24000 cells at P_FA 1e-2");
}

/// OS-CFAR's known masking behaviour: with rank k among N training cells, up to N − k
/// interfering targets in the training window leave X_(k) a noise sample, so the CUT is still
/// detected; with N − k + 1 interferers stronger than CUT/α, X_(k) is an interferer and the CUT
/// is masked.
#[test]
fn masking_follows_os_cfar_tolerance() {
    let params = OsCfar2dParams {
        train_range: 3,
        train_azimuth: 3,
        guard_range: 0,
        guard_azimuth: 0,
        rank: 36,
        pfa: 1e-2,
        edge: EdgeMode::Symmetric,
    };
    assert_eq!(params.training_cells(), 48);
    let tolerated = 48 - 36;
    let mut det = OsCfar2d::new(params).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let base = exp_map(&mut rng, 21, 21);
    let cut = (10, 10);
    // Training-window cells around the CUT, in a fixed order.
    let window: Vec<(usize, usize)> =
        (7..=13).flat_map(|r| (7..=13).map(move |c| (r, c))).filter(|&rc| rc != cut).collect();
    for interferers in [0, tolerated / 2, tolerated, tolerated + 1, tolerated + 5] {
        let mut map = base.clone();
        map[cut] = 100.0;
        for &rc in window.iter().take(interferers) {
            map[rc] = 1000.0;
        }
        let detected = det.detect(map.view()).unwrap()[cut];
        assert_eq!(detected, interferers <= tolerated, "{interferers} interferers");
    }
}

#[test]
fn rejects_bad_input() {
    let mut det = OsCfar2d::new(OsCfar2dParams::default()).unwrap();
    let mut map = Array2::from_elem((30, 30), 1.0f32);
    map[[3, 4]] = f32::NAN;
    assert!(det.detect(map.view()).is_err());
    // Too small for the 10-cell symmetric padding.
    assert!(det.detect(Array2::from_elem((5, 30), 1.0f32).view()).is_err());
    assert!(OsCfar2d::new(OsCfar2dParams { rank: 441, ..OsCfar2dParams::default() }).is_err());
    let det1 = OsCfar1d::new(OsCfar1dParams::default()).unwrap();
    let mut out = vec![false; 16];
    // Circular window of 17 cells does not fit 16 bins.
    assert!(det1.detect_into(&[1.0; 16], &mut out).is_err());
    assert!(det1.detect_into(&[-1.0; 16], &mut out).is_err());
}

/// `detect --train-range 18446744073709551615 --guard-range 1 --rank 5` used to wrap in
/// `train + guard` and panic; every window size is now checked arithmetic and bounded.
#[test]
fn huge_windows_are_typed_errors_not_panics() {
    use radar_ogm_cfar::CfarIsmError;
    let field_of = |e: CfarIsmError| match e {
        CfarIsmError::InvalidParams { field, .. } => field,
        other => panic!("expected InvalidParams, got {other:?}"),
    };
    let p = OsCfar2dParams { train_range: usize::MAX, guard_range: 1, rank: 5, ..OsCfar2dParams::default() };
    assert_eq!(field_of(OsCfar2d::new(p).unwrap_err()), "cfar2d.train_range + cfar2d.guard_range");
    let p = OsCfar2dParams { train_azimuth: usize::MAX / 2, rank: 5, ..OsCfar2dParams::default() };
    assert!(OsCfar2d::new(p).is_err());
    let p = OsCfar2dParams { train_range: 5000, train_azimuth: 5000, rank: 5, ..OsCfar2dParams::default() };
    assert!(field_of(OsCfar2d::new(p).unwrap_err()).starts_with("cfar2d window"));
    let p = OsCfar1dParams { train_each_side: usize::MAX, guard_each_side: 1, rank: 5, ..OsCfar1dParams::default() };
    assert!(OsCfar1d::new(p).is_err());
    let p = OsCfar2dParams { pfa: 1.0, ..OsCfar2dParams::default() };
    assert_eq!(field_of(OsCfar2d::new(p).unwrap_err()), "cfar2d.pfa");
}

/// Two stages on a cube: a Doppler-peaked target is confirmed at its (range, Doppler, azimuth);
/// a cell that is strong in the Doppler-summed map but flat along Doppler is a 2-D candidate
/// that the Doppler stage rejects.
#[test]
fn two_stage_confirms_doppler_peaks_and_rejects_flat_spectra() {
    use radar_ogm_cfar::{DopplerIntegration, TwoStageDetector};
    let (nr, nd, na) = (128, 32, 64);
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let mut power = ndarray::Array3::from_shape_simple_fn((nr, nd, na), || {
        let v: f64 = Exp1.sample(&mut rng);
        v as f32
    });
    power[[40, 5, 20]] += 1e4;
    for d in 0..nd {
        power[[80, d, 30]] += 100.0;
    }
    let cube = power.mapv(f32::sqrt);
    let mut det =
        TwoStageDetector::new(OsCfar2dParams::default(), OsCfar1dParams::default(), DopplerIntegration::PowerSum)
            .unwrap();
    let found = det.detections(cube.view()).unwrap();
    assert!(found.contains(&[40, 5, 20]), "{found:?}");
    assert!(det.candidates()[[80, 30]], "the flat cell is a 2-D candidate");
    assert!(!found.iter().any(|t| t[0] == 80 && t[2] == 30), "flat spectrum must be rejected: {found:?}");
    let mut mask = Array2::from_elem((nr, na), false);
    det.detect_mask_into(cube.view(), mask.view_mut()).unwrap();
    assert!(mask[[40, 20]] && !mask[[80, 30]]);
    let mut hits = vec![0; na];
    det.first_hits_into(cube.view(), &mut hits).unwrap();
    let nearest = (0..nr).find(|&r| mask[[r, 20]]).unwrap();
    assert_eq!(hits[20], nearest);
    assert_eq!(hits[30], (0..nr).find(|&r| mask[[r, 30]]).unwrap_or(nr));
    // Every confirmed mask cell has a detection triple and vice versa.
    for (r, a) in mask.indexed_iter().filter(|(_, &m)| m).map(|(i, _)| i) {
        assert!(found.iter().any(|t| t[0] == r && t[2] == a));
    }
    assert!(found.iter().all(|t| mask[[t[0], t[2]]]));
}
