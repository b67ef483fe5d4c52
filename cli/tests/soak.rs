//! Soak (issue 16): one process, many frames, memory flat, outputs finite, bad frames rejected
//! and counted, the next good frame processed normally.
//!
//! * `estimator_soak`: `cfar-ism` (default parameters) on 10 000 compact frames
//!   (`RADAR_OGM_SOAK_FRAMES` changes it, [`soak_frames`]).
//!   Simulating 10 000 frames in a test would take most of an hour, so [`BASE_FRAMES`]
//!   simulated frames (the simulator's `compact` world, seed 16) are made once and cycled, each
//!   use with fresh multiplicative noise (±10 %, seeded) and its own timestamp and pose (the
//!   vehicle drives on at 5 m/s, so the multi-frame history keeps warping). Every
//!   [`NAN_EVERY`]-th frame gets a NaN: it must be refused with a typed error, and the next frame
//!   must give exactly what a fresh estimator gives on it (no state left from the bad frame).
//! * `frame_path_soak`: the frame path with the frontend in the loop
//!   (`Pipeline` + `CascadeFrontend` + `cfar-ism`) on 1 000 cycled ADC frames
//!   (the frontend is the slow stage); every [`NAN_EVERY`]-th ADC frame holds a
//!   NaN sample and must be skipped as `frontend-failed`, every other frame processed.
//!
//! RSS is read from `/proc/self/status` after a warm-up and at the end; the end may exceed the
//! start by at most [`RSS_GROWTH_LIMIT_KIB`]. Figures are printed (`--nocapture`).

use std::time::Instant;

use nalgebra::{Isometry3, Vector3};
use radar_ogm::odometry::OdometryTrack;
use radar_ogm::pipeline::{FrameOutcome, Pipeline, SceneLabels, SkipKind};
use radar_ogm::source::{FrameSource, SensorFrame};
use radar_ogm::{AdcFrame, Estimate, EstimatorInput, FirstReturn, OccupancyEstimator, PolarGeometry, RdaCube};
use radar_ogm::{SensorConfig, ValidMask};
use radar_ogm_cfar::{CfarIsm, CfarIsmParams};
use radar_ogm_frontend::{CascadeFrontend, FrontendParams};
use radar_ogm_sim::{RadarLevel, SimConfig, SimSource};

const BASE_FRAMES: usize = 6;
const NAN_EVERY: usize = 37;
const WARM_UP: usize = 100;

/// Frames of a soak: `RADAR_OGM_SOAK_FRAMES` (estimator soak; the frame path gets a tenth, at
/// least 200), else the 10 000 (1 000 with the frontend). In the workspace's test profile
/// (opt-level 1, dependencies 3) `cfar-ism` takes ~13 ms a frame and the frame path ~36 ms on a
/// loaded 2-core machine: about three minutes for both.
fn soak_frames(frontend: bool) -> usize {
    let estimator = std::env::var("RADAR_OGM_SOAK_FRAMES").ok().and_then(|v| v.parse::<usize>().ok()).unwrap_or(10_000);
    let n = if frontend { (estimator / 10).max(200) } else { estimator };
    n.max(2 * WARM_UP)
}
const RSS_GROWTH_LIMIT_KIB: u64 = 8 * 1024;
const FRAME_INTERVAL_S: f64 = 0.1;
const SPEED_M_S: f64 = 5.0;

fn rss_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

/// xorshift32: cheap seeded noise.
struct Noise(u32);
impl Noise {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 17;
        self.0 ^= self.0 << 5;
        (self.0 >> 8) as f32 / (1u32 << 24) as f32
    }
    /// A factor in [0.9, 1.1].
    fn factor(&mut self) -> f32 {
        0.9 + 0.2 * self.next()
    }
}

fn sim(level: RadarLevel) -> SimSource {
    let mut config = SimConfig {
        geometry: "compact".into(),
        frames: BASE_FRAMES,
        seed: 16,
        radar_level: level,
        ..SimConfig::default()
    };
    config.lidar.enabled = false;
    SimSource::new(config).expect("compact simulator")
}

fn pose_at(k: usize) -> Isometry3<f64> {
    Isometry3::new(Vector3::new(SPEED_M_S * FRAME_INTERVAL_S * k as f64, 0.0, 0.0), Vector3::zeros())
}

fn assert_finite(est: &Estimate, geometry: &PolarGeometry, k: usize) {
    let r = geometry.range_bins();
    assert_eq!(est.first_return.azimuth_bins(), geometry.azimuth_bins(), "frame {k}");
    assert!(est.first_return.bins().iter().all(|&b| b <= r), "frame {k}: first return out of 0..=R");
    if let Some(l) = &est.log_odds {
        assert!(l.iter().all(|v| !v.is_nan()), "frame {k}: NaN in the log-odds");
    }
    if let Some(d) = &est.distribution {
        assert!(d.probabilities().iter().all(|v| v.is_finite()), "frame {k}: non-finite distribution");
    }
}

#[test]
fn estimator_soak() {
    let geometry = PolarGeometry::compact();
    let mut source = sim(RadarLevel::Cube);
    let mut base = Vec::new();
    for k in 0..BASE_FRAMES {
        let mut cube = RdaCube::zeros(&geometry);
        source.render_frame(k, Some(&mut cube), None).unwrap();
        base.push(cube);
    }
    let estimator_frames = soak_frames(false);
    let mut est = CfarIsm::new(CfarIsmParams::default(), &geometry).unwrap();
    let mut fresh = CfarIsm::new(CfarIsmParams::default(), &geometry).unwrap();
    let mut cube = RdaCube::zeros(&geometry);
    let mut out = Estimate::empty(&geometry);
    let mut reference = Estimate::empty(&geometry);
    let mut noise = Noise(0x5eed_0016);
    let (mut rejected, mut processed, mut recovered) = (0usize, 0usize, 0usize);
    let mut after_bad = false;
    let (mut rss_start, start) = (0, Instant::now());
    let mut warm_time = start;
    for k in 0..estimator_frames {
        if k == WARM_UP {
            rss_start = rss_kib();
            warm_time = Instant::now();
        }
        let src = &base[k % BASE_FRAMES];
        for (o, s) in cube.as_slice_mut().iter_mut().zip(src.as_slice()) {
            *o = s * noise.factor();
        }
        let bad = k % NAN_EVERY == NAN_EVERY - 1;
        if bad {
            let n = cube.as_slice().len();
            cube.as_slice_mut()[(k * 7919) % n] = f32::NAN;
        }
        let t = FRAME_INTERVAL_S * k as f64;
        let input = EstimatorInput::new(&cube, t).with_pose(pose_at(k));
        match est.estimate_into(&input, &mut out) {
            Err(e) => {
                assert!(bad, "frame {k}: a good frame was refused: {e}");
                assert!(e.to_string().contains("NaN"), "frame {k}: {e}");
                rejected += 1;
                // The pipeline's policy after an estimator error: reset (CONTRIBUTING.md).
                est.reset();
                after_bad = true;
            }
            Ok(()) => {
                assert!(!bad, "frame {k}: a NaN frame was accepted");
                processed += 1;
                assert_finite(&out, &geometry, k);
                if after_bad {
                    // The first frame after a rejected one is processed normally: exactly what a
                    // fresh estimator gives on it.
                    fresh.reset();
                    fresh.estimate_into(&input, &mut reference).unwrap();
                    assert_eq!(out, reference, "frame {k}: the frame after a rejected one differs from a fresh run");
                    recovered += 1;
                    after_bad = false;
                }
            }
        }
    }
    let rss_end = rss_kib();
    let elapsed = warm_time.elapsed().as_secs_f64();
    println!(
        "estimator soak (cfar-ism, compact, {BASE_FRAMES} simulated frames cycled with ±10 % noise): {estimator_frames} \
         frames, {processed} processed, {rejected} NaN frames rejected, {recovered} recoveries checked; RSS {rss_start} KiB \
         after {WARM_UP} frames → {rss_end} KiB at the end ({:+} KiB); {:.2} ms/frame",
        rss_end as i64 - rss_start as i64,
        elapsed * 1e3 / (estimator_frames - WARM_UP) as f64
    );
    assert_eq!(rejected, estimator_frames / NAN_EVERY);
    assert_eq!(processed + rejected, estimator_frames);
    assert_eq!(recovered, rejected, "every rejected frame is followed by a checked good one");
    assert!(
        rss_end <= rss_start + RSS_GROWTH_LIMIT_KIB,
        "RSS grew from {rss_start} KiB to {rss_end} KiB (limit +{RSS_GROWTH_LIMIT_KIB} KiB)"
    );
}

/// Cycled ADC frames with noise, one NaN sample every [`NAN_EVERY`] frames; odometry covers all.
struct CycledAdc {
    sensor: SensorConfig,
    geometry: PolarGeometry,
    base: Vec<AdcFrame>,
    odometry: OdometryTrack,
    frames: usize,
    next: usize,
    noise: Noise,
}

impl FrameSource for CycledAdc {
    fn name(&self) -> &str {
        "cycled-adc"
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn next_frame_into(&mut self, frame: &mut SensorFrame) -> radar_ogm::Result<bool> {
        if self.next >= self.frames {
            return Ok(false);
        }
        let k = self.next;
        self.next += 1;
        frame.index = k;
        frame.timestamp = FRAME_INTERVAL_S * k as f64;
        frame.lidar = None;
        let adc = frame.radar.reuse_adc(&self.sensor);
        for (o, s) in adc.data.iter_mut().zip(self.base[k % self.base.len()].data.iter()) {
            *o = *s * self.noise.factor();
        }
        if k % NAN_EVERY == NAN_EVERY - 1 {
            let n = adc.data.len();
            if let Some(x) = adc.data.iter_mut().nth((k * 7919) % n) {
                x.re = f32::NAN;
            }
        }
        Ok(true)
    }
    fn odometry(&self) -> &OdometryTrack {
        &self.odometry
    }
    fn radar_extrinsic(&self) -> Isometry3<f64> {
        Isometry3::identity()
    }
    fn lidar_extrinsic(&self) -> Isometry3<f64> {
        Isometry3::identity()
    }
    fn len_hint(&self) -> Option<usize> {
        Some(self.frames)
    }
}

#[test]
fn frame_path_soak() {
    let mut sim = sim(RadarLevel::Adc);
    let sensor = sim.sensor().clone();
    let geometry = sim.geometry().clone();
    let base: Vec<AdcFrame> = (0..BASE_FRAMES)
        .map(|k| {
            let mut adc = AdcFrame::zeros(&sensor);
            sim.render_frame(k, None, Some(&mut adc)).unwrap();
            adc
        })
        .collect();
    let frame_path_frames = soak_frames(true);
    let times: Vec<f64> = (0..frame_path_frames).map(|k| FRAME_INTERVAL_S * k as f64).collect();
    let poses: Vec<Isometry3<f64>> = (0..frame_path_frames).map(pose_at).collect();
    let odometry = OdometryTrack::new(times, poses).unwrap();
    let mut source = CycledAdc {
        sensor: sensor.clone(),
        geometry: geometry.clone(),
        base,
        odometry,
        frames: frame_path_frames,
        next: 0,
        noise: Noise(0xadc0_0016),
    };
    let (r, a) = geometry.grid_shape();
    let mut labels =
        SceneLabels::new(vec![FirstReturn::all_no_hit(a, r); frame_path_frames], ValidMask::from_geometry(&geometry));
    let mut frontend = CascadeFrontend::new(sensor, FrontendParams::default()).unwrap();
    let mut est = CfarIsm::new(CfarIsmParams::default(), &geometry).unwrap();
    let (mut rss_start, mut processed, mut after_skip_ok, mut pending_skip) = (0u64, 0usize, 0usize, false);
    let start = Instant::now();
    let report = Pipeline::new(&mut est, &mut labels)
        .frontend(&mut frontend)
        .run_with(&mut source, |event| {
            if event.done == WARM_UP {
                rss_start = rss_kib();
            }
            match &event.outcome {
                FrameOutcome::Processed { estimate, .. } => {
                    assert!(
                        event.index % NAN_EVERY != NAN_EVERY - 1,
                        "frame {}: a NaN ADC frame was processed",
                        event.index
                    );
                    assert_finite(estimate, &geometry, event.index);
                    processed += 1;
                    if pending_skip {
                        after_skip_ok += 1;
                        pending_skip = false;
                    }
                }
                FrameOutcome::Skipped { reason, .. } => {
                    assert_eq!(event.index % NAN_EVERY, NAN_EVERY - 1, "frame {}: skipped: {reason}", event.index);
                    pending_skip = true;
                }
            }
        })
        .unwrap();
    let rss_end = rss_kib();
    let skips = report.skip_counts();
    let failed = skips.get(&SkipKind::FrontendFailed).copied().unwrap_or(0);
    println!(
        "frame-path soak (CascadeFrontend + cfar-ism, compact ADC, {BASE_FRAMES} simulated frames cycled with noise): \
         {frame_path_frames} frames, {processed} processed, {failed} NaN frames skipped as frontend-failed, \
         {after_skip_ok} next-frame recoveries; RSS {rss_start} KiB after {WARM_UP} frames → {rss_end} KiB ({:+} KiB); \
         {:.2} ms/frame",
        rss_end as i64 - rss_start as i64,
        start.elapsed().as_secs_f64() * 1e3 / frame_path_frames as f64
    );
    assert_eq!(failed, frame_path_frames / NAN_EVERY);
    assert_eq!(skips.values().sum::<usize>(), failed, "no other skip: {skips:?}");
    assert_eq!(processed + failed, frame_path_frames);
    assert_eq!(after_skip_ok, failed);
    assert!(
        rss_end <= rss_start + RSS_GROWTH_LIMIT_KIB,
        "RSS grew from {rss_start} KiB to {rss_end} KiB (limit +{RSS_GROWTH_LIMIT_KIB} KiB)"
    );
}
