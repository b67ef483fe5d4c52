//! Weak-scatterer aggregation (`RadarModelParams::weak_aggregation_threshold`): a clutter-heavy
//! frame synthesised with aggregation against the exact synthesis (threshold 0), same noise.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use radar_ogm::cube::RdaCube;
use radar_ogm::geometry::SensorConfig;
use radar_ogm_sim::radar::{RadarModel, RadarModelParams};
use radar_ogm_sim::scatterer::{Scatterer, ScattererKind};

/// ~90 % weak road clutter (σ0 ≈ −30 dB patches, density ∝ 1/R over 1.5–50 m, 0.8 m below the
/// radar), the rest strong: parked-car and pole scatterers of −5…+10 dBsm. Ego 10 m/s.
fn clutter_frame(count: usize, seed: u64) -> (Vec<Scatterer>, Vec<Scatterer>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let ego = Vector3::new(-10.0, 0.0, 0.0);
    let (mut weak, mut strong) = (Vec::new(), Vec::new());
    for i in 0..count {
        let phase_rad = rng.gen::<f64>() * std::f64::consts::TAU;
        if i % 10 != 0 {
            let r = 1.5 * (50.0f64 / 1.5).powf(rng.gen::<f64>());
            let az = rng.gen_range(-1.2..1.2f64);
            let rcs_m2 = 1e-3 * rng.gen_range(0.05..0.2);
            let position = Vector3::new(r * az.cos(), r * az.sin(), -0.8);
            weak.push(Scatterer { position, velocity: ego, rcs_m2, phase_rad, kind: ScattererKind::Ground });
        } else {
            let side = if i % 20 == 0 { 3.5 } else { -6.0 };
            let position = Vector3::new(rng.gen_range(4.0..45.0), side, rng.gen_range(-0.5..1.0));
            let rcs_m2 = 10f64.powf(rng.gen_range(-0.5..1.0));
            strong.push(Scatterer { position, velocity: ego, rcs_m2, phase_rad, kind: ScattererKind::Static });
        }
    }
    (weak, strong)
}

fn cube_of(params: RadarModelParams, scatterers: &[Scatterer], seed: u64) -> (RadarModel, RdaCube) {
    let mut model = RadarModel::new(SensorConfig::compact(), params).unwrap();
    let mut cube = RdaCube::zeros(model.geometry());
    model.synthesize_cube(scatterers, &mut ChaCha8Rng::seed_from_u64(seed), &mut cube).unwrap();
    (model, cube)
}

fn median(mut v: Vec<f32>) -> f32 {
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

#[test]
fn aggregated_clutter_matches_the_exact_synthesis() {
    let (weak, strong) = clutter_frame(6000, 7);
    let all: Vec<Scatterer> = weak.iter().chain(&strong).copied().collect();
    let exact_params = RadarModelParams { weak_aggregation_threshold: 0.0, ..Default::default() };
    let (model, exact) = cube_of(exact_params, &all, 11);
    let (_, agg) = cube_of(RadarModelParams::default(), &all, 11);
    // The clutter really is weak (each one individually below the threshold at ≥ ~3 m) and
    // aggregation really happened.
    assert_ne!(exact.as_slice(), agg.as_slice(), "aggregation changed nothing");
    let floor = model.noise_floor() as f32;

    // Cells clearly above the noise: the level agrees on average and almost everywhere. The
    // crate docs (`radar/mod.rs`, "Weak-scatterer aggregation") state the measured figures:
    // mean |dB difference| 0.039 dB, 0.15 % of the cells > 1 dB, worst 2.1 dB (none > 3 dB),
    // median and mean moved by 0.005 % and 0.008 %. Held at ≈ 2.5× each, the 3 dB as stated.
    let (mut sum_db, mut n, mut big, mut worst_db) = (0.0f64, 0usize, 0usize, 0.0f64);
    for (&e, &a) in exact.as_slice().iter().zip(agg.as_slice()) {
        if e > 3.0 * floor {
            let d = (20.0 * (a as f64 / e as f64).log10()).abs();
            sum_db += d;
            n += 1;
            worst_db = worst_db.max(d);
            if d > 1.0 {
                big += 1;
            }
        }
    }
    let mean_db = sum_db / n as f64;
    let big_share = big as f64 / n as f64;
    println!(
        "{n} cells above 3× the floor: mean |dB difference| {mean_db:.4} (bound 0.1), {big} ({:.3} %, bound 0.4 %) \
         differ by > 1 dB, worst {worst_db:.3} dB (bound 3)",
        100.0 * big_share
    );
    assert!(n > 500, "only {n} cells above 3× the noise floor");
    assert!(mean_db < 0.1, "mean |dB difference| {mean_db:.4} over {n} cells above the noise");
    assert!(big_share < 0.004, "{big} of {n} cells differ by > 1 dB");
    assert!(worst_db < 3.0, "a cell differs by {worst_db:.3} dB");

    // The noise floor statistics are unchanged: overall median and mean within 0.025 %.
    let (me, ma) = (median(exact.as_slice().to_vec()), median(agg.as_slice().to_vec()));
    let mean = |c: &RdaCube| c.as_slice().iter().map(|&x| x as f64).sum::<f64>() / c.as_slice().len() as f64;
    let (mean_e, mean_a) = (mean(&exact), mean(&agg));
    let (median_move, mean_move) = ((ma as f64 / me as f64 - 1.0).abs(), (mean_a / mean_e - 1.0).abs());
    println!(
        "median {me} vs {ma} ({:.4} %), mean {mean_e:.5} vs {mean_a:.5} ({:.4} %) (floor {floor}; bound 0.025 %)",
        100.0 * median_move,
        100.0 * mean_move
    );
    assert!(median_move < 2.5e-4, "median {me} vs {ma}");
    assert!(mean_move < 2.5e-4, "mean {mean_e} vs {mean_a}");

    // The strong scatterers alone are painted exactly: their frame without clutter is
    // identical with and without aggregation.
    let (_, e2) = cube_of(RadarModelParams { weak_aggregation_threshold: 0.0, ..Default::default() }, &strong, 3);
    let (_, a2) = cube_of(RadarModelParams::default(), &strong, 3);
    assert_eq!(e2.as_slice(), a2.as_slice());
}

#[test]
fn aggregation_is_deterministic_and_off_without_noise() {
    let (weak, strong) = clutter_frame(3000, 5);
    let all: Vec<Scatterer> = weak.iter().chain(&strong).copied().collect();
    let (mut model, a) = cube_of(RadarModelParams::default(), &all, 9);
    // Same model reused (accumulators emptied between frames) and a fresh one: same bytes.
    let mut b = RdaCube::zeros(model.geometry());
    model.synthesize_cube(&all, &mut ChaCha8Rng::seed_from_u64(9), &mut b).unwrap();
    assert_eq!(a.as_slice(), b.as_slice());
    let (_, c) = cube_of(RadarModelParams::default(), &all, 9);
    assert_eq!(a.as_slice(), c.as_slice());
    // Noise-free: the threshold is relative to σ_c = 0, so nothing is aggregated.
    let (_, exact) =
        cube_of(RadarModelParams { weak_aggregation_threshold: 0.0, ..Default::default() }.noise_free(), &all, 1);
    let (_, nf) = cube_of(RadarModelParams::default().noise_free(), &all, 1);
    assert_eq!(exact.as_slice(), nf.as_slice());
}

#[test]
fn negative_threshold_is_a_typed_error() {
    let p = RadarModelParams { weak_aggregation_threshold: -0.5, ..Default::default() };
    let e = RadarModel::new(SensorConfig::compact(), p).unwrap_err();
    assert!(e.to_string().contains("weak_aggregation_threshold"), "{e}");
}

#[test]
fn aggregation_keeps_the_sub_bin_phase() {
    // Two boresight scatterers in one range row (fractional rows 19.65 and 20.35), aggregated
    // (threshold far above them). The kernel's linear phase makes their responses at row 20
    // differ by 2θ, θ = π·0.35·(M_r − 1)/N_r: with φ₂ = φ₁ + π − 2θ they cancel there exactly,
    // with φ₂ = φ₁ − 2θ they add. Aggregation must reproduce both (a wrong sign of the sub-bin
    // phase would leave |1 − e^{−j4θ}| ≈ 1.5 of the amplitude in the cancelling case).
    let sensor = SensorConfig::compact();
    let bin = sensor.range_bin_m();
    let crop = sensor.range_crop.start as f64;
    let theta = std::f64::consts::PI * 0.35 * (sensor.samples_per_chirp as f64 - 1.0) / sensor.range_fft_size as f64;
    let pair = |extra: f64| {
        [(19.65, 0.3), (20.35, 0.3 + extra - 2.0 * theta)].map(|(rho, phase_rad): (f64, f64)| Scatterer {
            position: Vector3::new((rho + crop) * bin, 0.0, 0.0),
            velocity: Vector3::zeros(),
            // Equal amplitudes: RCS ∝ R⁴ undoes the (R_ref/R)² of the radar equation.
            rcs_m2: ((rho + crop) / (19.65 + crop)).powi(4),
            phase_rad,
            kind: ScattererKind::Static,
        })
    };
    let exact_params = RadarModelParams { weak_aggregation_threshold: 0.0, ..Default::default() };
    let agg_params = RadarModelParams { weak_aggregation_threshold: 1e4, ..Default::default() };
    let (model, exact_add) = cube_of(exact_params.clone(), &pair(0.0), 4);
    let (_, agg_add) = cube_of(agg_params.clone(), &pair(0.0), 4);
    assert_ne!(exact_add.as_slice(), agg_add.as_slice(), "not aggregated");
    let v = exact_add.view();
    let (mut best, mut cell) = (0.0f32, (0, 0, 0));
    for ((r, d, a), &x) in v.indexed_iter() {
        if x > best {
            (best, cell) = (x, (r, d, a));
        }
    }
    assert_eq!(cell.0, 20, "peak row");
    let floor = model.noise_floor() as f32;
    assert!(best > 100.0 * floor, "pair peak {best} vs floor {floor}");
    let at = |c: &RdaCube| c.view()[[cell.0, cell.1, cell.2]];
    let db = 20.0 * (at(&agg_add) / best).log10();
    assert!(db.abs() < 0.5, "adding pair: aggregated {} vs exact {best} ({db} dB)", at(&agg_add));
    let (_, exact_cancel) = cube_of(exact_params, &pair(std::f64::consts::PI), 4);
    let (_, agg_cancel) = cube_of(agg_params, &pair(std::f64::consts::PI), 4);
    assert!(at(&exact_cancel) < 5.0 * floor, "exact cancelling pair {}", at(&exact_cancel));
    assert!(at(&agg_cancel) < 5.0 * floor, "aggregated cancelling pair {} (floor {floor})", at(&agg_cancel));
}
