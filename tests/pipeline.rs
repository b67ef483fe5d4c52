//! The frame path (`radar_ogm::pipeline`) end to end, and the source conformance suite on the
//! shipped sources.
//!
//! * ADC level (simulated ADC frames through `CascadeFrontend`) against cube level on the same
//!   simulated sequence: the same metrics within a stated tolerance.
//! * Fault injection: a wrapper source corrupts chosen frames (pose outside the odometry, a NaN
//!   cube value, a source error, an ADC frame without a frontend, a missing sweep or label); each
//!   is skipped and counted with its reason, and every other frame gives exactly the estimate
//!   and metrics of the clean run.
//! * The documented history policy (reset at start and after an estimator error only).
//! * `check_source` / `check_sources_agree` on `SimSource` (cube and ADC level) and
//!   `SceneReader`; a corrupt frame in a scene file is skipped and the next one read.

use std::collections::BTreeMap;

use nalgebra::Isometry3;
use radar_ogm::adc::AdcFrame;
use radar_ogm::dataset::{write_labels, SceneMeta, SceneReader, SceneWriter};
use radar_ogm::labels::{LabelParams, Labeler};
use radar_ogm::pipeline::{
    FrameOutcome, LabelSource, Pipeline, PipelineOptions, PipelineReport, ResetPolicy, SceneLabels, SkipKind,
    SkipReason,
};
use radar_ogm::testkit::{check_source, check_sources_agree, fixtures, SourceCheckOptions};
use radar_ogm::{
    Error, Estimate, EstimatorInput, FirstReturn, FrameSource, OccupancyEstimator, OdometryTrack, PolarGeometry,
    RadarData, RadarFrontend, Result, SensorConfig, SensorFrame, ValidMask,
};
use radar_ogm_cfar::{CfarIsm, CfarIsmParams};
use radar_ogm_frontend::{CascadeFrontend, FrontendParams};
use radar_ogm_patchwork::Patchwork;
use radar_ogm_sim::{RadarLevel, SimConfig, SimSource};

fn sim(frames: usize, level: RadarLevel) -> SimSource {
    SimSource::new(SimConfig { frames, radar_level: level, seed: 3, ..SimConfig::default() }).unwrap()
}

fn lidar_labeler(source: &dyn FrameSource) -> Labeler {
    let mut labeler =
        Labeler::new(LabelParams::default(), source.geometry().clone(), Box::new(Patchwork::with_defaults())).unwrap();
    labeler.set_radar_from_lidar(source.radar_extrinsic().inverse() * source.lidar_extrinsic());
    labeler
}

/// A pipeline run that also keeps every processed frame's estimated first return and target.
struct Run {
    report: PipelineReport,
    estimates: BTreeMap<usize, FirstReturn>,
    targets: BTreeMap<usize, FirstReturn>,
    events: Vec<(usize, Option<usize>, usize)>,
}

fn run_pipeline(
    source: &mut dyn FrameSource,
    frontend: Option<&mut dyn RadarFrontend>,
    estimator: &mut dyn OccupancyEstimator,
    labels: &mut dyn LabelSource,
) -> Run {
    let (mut estimates, mut targets, mut events) = (BTreeMap::new(), BTreeMap::new(), Vec::new());
    let mut pipeline = Pipeline::new(estimator, labels);
    if let Some(frontend) = frontend {
        pipeline = pipeline.frontend(frontend);
    }
    let report = pipeline
        .run_with(source, |event| {
            events.push((event.done, event.total, event.index));
            if let FrameOutcome::Processed { estimate, target, .. } = &event.outcome {
                estimates.insert(event.index, estimate.first_return.clone());
                targets.insert(event.index, (*target).clone());
            }
        })
        .unwrap();
    Run { report, estimates, targets, events }
}

/// The simulator's ADC frames through `CascadeFrontend` with the exact TDMA index
/// (`FrontendParams::exact_tdma_index`, the chain the cube level models and the one `simulate
/// --radar-level adc` runs) against its cube-level synthesis of the same 6 frames (same scene,
/// scatterers, LiDAR, labels), both through the pipeline into `cfar-ism` (K = 25).
///
/// The two paths share everything but the thermal noise: the ADC path draws white ADC noise and
/// the chain shapes it, the cube path draws the chain-shaped noise directly, so the two are
/// **independent noise realisations** of the same floor (`tests/sim_frontend_agreement.rs`:
/// peaks within 0.5 dB, cells within 20 dB of the strongest peak within 1.5 dB). Detections
/// near the CFAR threshold flip with the realisation, and `cfar-ism` carries each flip into
/// later frames. So the tolerance is not guessed: it is measured as the spread of the cube path
/// against itself over [`NOISE_REPLICAS`] other noise seeds (`SimConfig::noise_seed`), and the
/// ADC path must stay inside that envelope (×1.5, plus one bin-sized slack for MAE):
///
/// * per frame, |ΔMAE| and |ΔmIoU| (ADC − cube) ≤ 1.5 × the largest cube-replica difference of
///   any frame, + ½·Δr·R/|Θ_valid| for MAE, + 0.005 for mIoU;
/// * sequence means: |ΔMAE| ≤ 1.5 × the largest replica difference of the means + the same
///   slack; |ΔmIoU| ≤ 1.5 × the replicas' + 0.01;
/// * per frame, the share of columns whose first return agrees within ±1 bin with the
///   reference is ≥ the smallest replica share − 5 percentage points.
///
/// A systematic difference between the paths (a gain error, a shifted bin, a wrong window)
/// moves strong detections, which no noise realisation does, and breaks these bounds. One did:
/// with the frontend's default devkit TDMA index (1-based Δφ, a 2π/96-per-slot ramp across
/// compact's ULA that shifts every azimuth by ≈ 0.2 padded columns, which the cube level does
/// not model) the ADC path's mIoU was the higher in all six frames, per frame by up to 0.0221
/// (bound 0.0219 on the rough-ground world) and by 0.0112 on the means (0.7039 vs 0.6927).
/// Single-frame OS-CFAR first hits then differed from the cube path's in 2–9 of 64 columns per
/// frame against 0–5 for the noise replicas; with the exact index in 0–6, as the replicas.
///
/// Measured (seed 3, urban canyon, 3 replicas, rough ground +10 dB, exact index): replica
/// envelope per frame |ΔMAE| 0.615 m, |ΔmIoU| 0.0113, ≥ 95.3 % of columns within one bin; of
/// the means 0.158 m and 0.0062. ADC vs cube: per frame |ΔMAE| ≤ 0.65 m, |ΔmIoU| ≤ 0.0102 (the
/// ADC path higher in 4 of 6 frames), ≥ 92.2 % of columns; means mIoU 0.6959 vs 0.6927, MAE
/// 6.68 vs 6.45 m. (On dense asphalt, 0 dB: means 0.6894 vs 0.6868, envelope 0.0032; devkit
/// index 0.6904.)
#[test]
fn adc_level_through_the_frontend_matches_cube_level() {
    const NOISE_REPLICAS: u64 = 3;
    let frames = 6;
    let mut cube_source = sim(frames, RadarLevel::Cube);
    let g = cube_source.geometry().clone();
    let mut labeler = lidar_labeler(&cube_source);
    let mut estimator = CfarIsm::new(CfarIsmParams::default(), &g).unwrap();
    let cube = run_pipeline(&mut cube_source, None, &mut estimator, &mut labeler);
    let replicas: Vec<Run> = (1..=NOISE_REPLICAS)
        .map(|i| {
            let mut src = SimSource::new(SimConfig {
                frames,
                radar_level: RadarLevel::Cube,
                seed: 3,
                noise_seed: Some(1000 + i),
                ..SimConfig::default()
            })
            .unwrap();
            run_pipeline(&mut src, None, &mut estimator, &mut labeler)
        })
        .collect();
    let mut adc_source = sim(frames, RadarLevel::Adc);
    let mut frontend = CascadeFrontend::new(adc_source.sensor().clone(), FrontendParams::exact_tdma_index()).unwrap();
    let adc = run_pipeline(&mut adc_source, Some(&mut frontend), &mut estimator, &mut labeler);
    for run in replicas.iter().chain([&cube, &adc]) {
        assert_eq!(run.report.frames.len(), frames, "{}", run.report.skip_summary());
        assert_eq!(cube.targets, run.targets, "same LiDAR, same labels");
    }
    assert!(adc.report.frames.iter().all(|f| f.times.frontend_ms > 0.0));
    // The replicas really are other realisations (otherwise the envelope would be zero).
    assert!(replicas.iter().any(|r| r.estimates != cube.estimates), "noise_seed changed nothing");

    let valid_columns = radar_ogm::Evaluator::for_geometry(&g).unwrap().valid_columns().len();
    let mae_slack = 0.5 * g.range_bin_m() * g.range_bins() as f64 / valid_columns as f64;
    let diffs = |run: &Run| -> Vec<(f64, f64)> {
        cube.report
            .frames
            .iter()
            .zip(&run.report.frames)
            .map(|(x, y)| ((x.metrics.mae_m - y.metrics.mae_m).abs(), (x.metrics.miou - y.metrics.miou).abs()))
            .collect()
    };
    let near_share = |run: &Run| -> Vec<f64> {
        cube.estimates
            .values()
            .zip(run.estimates.values())
            .map(|(x, y)| {
                x.bins().iter().zip(y.bins()).filter(|(p, q)| p.abs_diff(**q) <= 1).count() as f64
                    / x.bins().len() as f64
            })
            .collect()
    };
    let (mut env_mae, mut env_miou, mut env_near) = (0.0f64, 0.0f64, 1.0f64);
    let (c, a) = (cube.report.summary().unwrap(), adc.report.summary().unwrap());
    let (mut env_seq_mae, mut env_seq_miou) = (0.0f64, 0.0f64);
    for r in &replicas {
        for (m, i) in diffs(r) {
            env_mae = env_mae.max(m);
            env_miou = env_miou.max(i);
        }
        env_near = near_share(r).into_iter().fold(env_near, f64::min);
        let s = r.report.summary().unwrap();
        env_seq_mae = env_seq_mae.max((s.mae_m - c.mae_m).abs());
        env_seq_miou = env_seq_miou.max((s.miou - c.miou).abs());
    }
    println!(
        "noise envelope over {NOISE_REPLICAS} replicas: per frame |ΔMAE| {env_mae:.3} m, |ΔmIoU| {env_miou:.4}, \
         near share {env_near:.3}; sequence |ΔMAE| {env_seq_mae:.3} m, |ΔmIoU| {env_seq_miou:.4}"
    );
    for ((x, y), (d_mae, d_miou)) in cube.report.frames.iter().zip(&adc.report.frames).zip(diffs(&adc)) {
        println!(
            "frame {}: mIoU {:.4} vs {:.4}, MAE {:.3} vs {:.3} m",
            x.index, x.metrics.miou, y.metrics.miou, x.metrics.mae_m, y.metrics.mae_m
        );
        assert!(d_mae <= 1.5 * env_mae + mae_slack, "frame {}: |ΔMAE| = {d_mae:.3} m", x.index);
        assert!(d_miou <= 1.5 * env_miou + 0.005, "frame {}: |ΔmIoU| = {d_miou:.4}", x.index);
    }
    for (k, share) in near_share(&adc).into_iter().enumerate() {
        println!("frame {k}: ADC first returns within one bin of the cube path's in {:.1} % of columns", 100.0 * share);
        assert!(share >= env_near - 0.05, "frame {k}: near share {share:.3} < replica minimum {env_near:.3} − 0.05");
    }
    println!("cube: mIoU {:.4}, MAE {:.3} m; adc: mIoU {:.4}, MAE {:.3} m", c.miou, c.mae_m, a.miou, a.mae_m);
    assert!(
        (c.mae_m - a.mae_m).abs() <= 1.5 * env_seq_mae + mae_slack,
        "sequence |ΔMAE| = {:.3} m > 1.5 × {env_seq_mae:.3} + {mae_slack:.3} m",
        (c.mae_m - a.mae_m).abs()
    );
    assert!(
        (c.miou - a.miou).abs() <= 1.5 * env_seq_miou + 0.01,
        "sequence |ΔmIoU| = {:.4} > 1.5 × {env_seq_miou:.4} + 0.01",
        (c.miou - a.miou).abs()
    );
    println!("per frame: cube {}\nper frame: adc  {}", cube.report.mean_times(), adc.report.mean_times());
}

/// What a [`Corrupt`] source does to a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Fault {
    /// One cube value becomes NaN.
    NanCube,
    /// The frame is read (the inner source advances) and then reported as an error.
    SourceError,
    /// The frame's LiDAR sweep is dropped.
    DropSweep,
    /// The radar data become an ADC frame.
    AdcInstead,
}

/// A source that corrupts chosen frames of another and can replace its odometry.
struct Corrupt<S> {
    inner: S,
    faults: BTreeMap<usize, Fault>,
    odometry: Option<OdometryTrack>,
}

impl<S: FrameSource> FrameSource for Corrupt<S> {
    fn name(&self) -> &str {
        "corrupt"
    }
    fn geometry(&self) -> &PolarGeometry {
        self.inner.geometry()
    }
    fn next_frame_into(&mut self, frame: &mut SensorFrame) -> Result<bool> {
        if !self.inner.next_frame_into(frame)? {
            return Ok(false);
        }
        match self.faults.get(&frame.index) {
            None => {}
            Some(Fault::NanCube) => {
                if let RadarData::Cube(cube) = &mut frame.radar {
                    cube.view_mut()[[5, 3, 7]] = f32::NAN;
                }
            }
            Some(Fault::SourceError) => {
                return Err(Error::Format {
                    path: "corrupt/cubes.npy".into(),
                    reason: format!("frame {} unreadable", frame.index),
                })
            }
            Some(Fault::DropSweep) => frame.lidar = None,
            Some(Fault::AdcInstead) => frame.radar = RadarData::Adc(AdcFrame::zeros(&SensorConfig::compact())),
        }
        Ok(true)
    }
    fn odometry(&self) -> &OdometryTrack {
        self.odometry.as_ref().unwrap_or_else(|| self.inner.odometry())
    }
    fn radar_extrinsic(&self) -> Isometry3<f64> {
        self.inner.radar_extrinsic()
    }
    fn lidar_extrinsic(&self) -> Isometry3<f64> {
        self.inner.lidar_extrinsic()
    }
    fn len_hint(&self) -> Option<usize> {
        self.inner.len_hint()
    }
}

/// Scene labels with holes: the chosen frames have no label.
struct Holes {
    labels: SceneLabels,
    missing: Vec<usize>,
}

impl LabelSource for Holes {
    fn name(&self) -> &str {
        "scene with holes"
    }
    fn valid_mask(&self) -> Result<ValidMask> {
        self.labels.valid_mask()
    }
    fn begin(&mut self, source: &dyn FrameSource) -> Result<()> {
        self.labels.begin(source)
    }
    fn label_into(&mut self, frame: &SensorFrame, out: &mut FirstReturn) -> std::result::Result<(), SkipReason> {
        if self.missing.contains(&frame.index) {
            return Err(SkipReason::NoLabel { labels: self.labels.len() });
        }
        self.labels.label_into(frame, out)
    }
}

fn skipped(report: &PipelineReport) -> Vec<(usize, SkipKind, bool)> {
    report.skipped.iter().map(|s| (s.index, s.reason.kind(), s.estimated)).collect()
}

/// Faults before estimation (pose outside the odometry, NaN cube, source error, ADC without a
/// frontend) and after it (no label): each frame is skipped with its reason, and every other
/// frame is processed exactly as in the clean run. A one-frame `cfar-ism` (K = 1) has no
/// history, so its estimates must match the clean run's bit for bit.
#[test]
fn faulty_frames_are_skipped_with_their_reason_and_the_rest_is_untouched() {
    let frames = 9;
    let params = CfarIsmParams { frames: 1, ..CfarIsmParams::default() };
    let mut clean_source = sim(frames, RadarLevel::Cube);
    let g = clean_source.geometry().clone();
    let mut labeler = lidar_labeler(&clean_source);
    let clean = run_pipeline(&mut clean_source, None, &mut CfarIsm::new(params, &g).unwrap(), &mut labeler);
    assert_eq!(clean.report.frames.len(), frames, "{}", clean.report.skip_summary());
    let targets: Vec<FirstReturn> = clean.targets.values().cloned().collect();

    // Frame 0 before the odometry starts; frames 2, 3, 5 corrupted; frame 6 without a label.
    let inner = sim(frames, RadarLevel::Cube);
    let start = inner.frame_time(0) + 0.01;
    let odometry = inner.odometry();
    let kept: Vec<usize> = (0..odometry.len()).filter(|&i| odometry.times()[i] > start).collect();
    let odometry = OdometryTrack::new(
        kept.iter().map(|&i| odometry.times()[i]).collect(),
        kept.iter().map(|&i| odometry.poses()[i]).collect(),
    )
    .unwrap();
    let faults = BTreeMap::from([(2, Fault::NanCube), (3, Fault::SourceError), (5, Fault::AdcInstead)]);
    let mut source = Corrupt { inner, faults, odometry: Some(odometry) };
    let mut labels = Holes { labels: SceneLabels::new(targets, ValidMask::from_geometry(&g)), missing: vec![6] };
    let faulty = run_pipeline(&mut source, None, &mut CfarIsm::new(params, &g).unwrap(), &mut labels);
    print!("{}", faulty.report.skip_summary());
    assert_eq!(
        skipped(&faulty.report),
        vec![
            (0, SkipKind::PoseOutsideOdometry, false),
            (2, SkipKind::InvalidCubeValue, false),
            (3, SkipKind::SourceFailed, false),
            (5, SkipKind::AdcWithoutFrontend, false),
            (6, SkipKind::NoLabel, true),
        ]
    );
    assert!(matches!(
        &faulty.report.skipped[1].reason,
        SkipReason::InvalidCubeValue { location, value } if location == "(range 5, doppler 3, azimuth 7)" && value.is_nan()
    ));
    assert!(faulty.report.skipped[2].reason.to_string().contains("frame 3 unreadable"));
    let counts = faulty.report.skip_counts();
    assert_eq!(counts.values().sum::<usize>(), 5);
    assert_eq!(counts.get(&SkipKind::SourceFailed), Some(&1));
    // Every frame after a skipped one is processed, with the clean run's estimate and metrics.
    let processed: Vec<usize> = faulty.report.frames.iter().map(|f| f.index).collect();
    assert_eq!(processed, vec![1, 4, 7, 8]);
    for record in &faulty.report.frames {
        let reference = &clean.report.frames[record.index];
        assert_eq!(record.metrics, reference.metrics, "frame {}", record.index);
        assert_eq!(faulty.estimates[&record.index], clean.estimates[&record.index], "frame {}", record.index);
    }
    // The callback saw every frame once, in order, with the source's frame count.
    let expected: Vec<_> = (0..frames).map(|i| (i + 1, Some(frames), i)).collect();
    assert_eq!(faulty.events, expected);
    // The summary counts the processed frames only.
    assert_eq!(faulty.report.summary().unwrap().frames, 4);
}

/// A frame without a LiDAR sweep is skipped as `no-lidar-sweep` after estimation: the
/// multi-frame estimator (K = 25) still saw it, so every later frame's estimate equals the clean
/// run's.
#[test]
fn a_frame_without_a_sweep_is_estimated_but_not_scored() {
    let frames = 7;
    let mut clean_source = sim(frames, RadarLevel::Cube);
    let g = clean_source.geometry().clone();
    let mut labeler = lidar_labeler(&clean_source);
    let mut estimator = CfarIsm::new(CfarIsmParams::default(), &g).unwrap();
    let clean = run_pipeline(&mut clean_source, None, &mut estimator, &mut labeler);
    let mut source = Corrupt {
        inner: sim(frames, RadarLevel::Cube),
        faults: BTreeMap::from([(3, Fault::DropSweep)]),
        odometry: None,
    };
    let faulty = run_pipeline(&mut source, None, &mut estimator, &mut labeler);
    assert_eq!(skipped(&faulty.report), vec![(3, SkipKind::NoLidarSweep, true)]);
    assert_eq!(faulty.report.frames.len(), frames - 1);
    for (index, estimate) in &faulty.estimates {
        assert_eq!(estimate, &clean.estimates[index], "frame {index}");
    }
    assert_eq!(faulty.estimates.len(), frames - 1);
}

/// A cube estimator that records what it saw and fails on chosen timestamps.
struct Recording {
    geometry: PolarGeometry,
    fail_at: Vec<usize>,
    seen: Vec<usize>,
    resets: usize,
}

impl OccupancyEstimator for Recording {
    fn name(&self) -> &str {
        "recording"
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn estimate_into(&mut self, input: &EstimatorInput<'_>, out: &mut Estimate) -> Result<()> {
        input.cube.check_geometry(&self.geometry)?;
        let frame = (input.timestamp * 10.0).round() as usize;
        self.seen.push(frame);
        if self.fail_at.contains(&frame) {
            return Err(Error::params("recording", format!("told to fail at frame {frame}")));
        }
        *out = Estimate::empty(&self.geometry);
        Ok(())
    }
    fn reset(&mut self) {
        self.resets += 1;
    }
}

/// Fixture cubes at 0, 0.1, 0.2, … s with a covering odometry; NaN cubes at chosen frames.
struct Fixtures {
    geometry: PolarGeometry,
    odometry: OdometryTrack,
    frames: usize,
    nan_at: Vec<usize>,
    next: usize,
}

impl Fixtures {
    fn new(frames: usize, nan_at: Vec<usize>) -> Self {
        let odometry = OdometryTrack::new(vec![0.0, 100.0], vec![Isometry3::identity(); 2]).unwrap();
        Fixtures { geometry: PolarGeometry::compact(), odometry, frames, nan_at, next: 0 }
    }
}

impl FrameSource for Fixtures {
    fn name(&self) -> &str {
        "fixtures"
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn next_frame_into(&mut self, frame: &mut SensorFrame) -> Result<bool> {
        if self.next >= self.frames {
            return Ok(false);
        }
        let k = self.next;
        self.next += 1;
        frame.index = k;
        frame.timestamp = k as f64 * 0.1;
        let cube = frame.radar.reuse_cube(&self.geometry);
        *cube = fixtures::cube(&self.geometry, fixtures::ALL[k % 3]);
        if self.nan_at.contains(&k) {
            cube.as_slice_mut()[11] = f32::NAN;
        }
        frame.lidar = None;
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

/// The history policy of the module docs: reset at the start of a run, after an estimator error
/// by default, never for a frame skipped before estimation; the other two policies.
#[test]
fn the_estimator_is_reset_at_start_and_after_its_own_errors_only() {
    let g = PolarGeometry::compact();
    let labels: Vec<FirstReturn> = (0..8).map(|_| fixtures::wall_first_return(&g)).collect();
    for (policy, expected_resets) in
        [(ResetPolicy::AfterEstimatorError, 2), (ResetPolicy::Never, 1), (ResetPolicy::AfterEverySkip, 3)]
    {
        let mut estimator = Recording { geometry: g.clone(), fail_at: vec![3], seen: Vec::new(), resets: 0 };
        let mut scene = SceneLabels::new(labels.clone(), ValidMask::from_geometry(&g));
        let report = Pipeline::new(&mut estimator, &mut scene)
            .options(PipelineOptions { reset: policy, ..PipelineOptions::default() })
            .run(&mut Fixtures::new(8, vec![5]))
            .unwrap();
        assert_eq!(
            skipped(&report),
            vec![(3, SkipKind::EstimatorFailed, true), (5, SkipKind::InvalidCubeValue, false)],
            "{policy:?}"
        );
        assert_eq!(estimator.resets, expected_resets, "{policy:?}");
        assert_eq!(estimator.seen, vec![0, 1, 2, 3, 4, 6, 7], "{policy:?}: the NaN frame never reaches it");
        assert_eq!(report.frames.len(), 6);
    }
}

#[test]
fn mismatched_geometries_and_runaway_sources_stop_the_run() {
    let g = PolarGeometry::compact();
    let labels = || SceneLabels::new(vec![], ValidMask::from_geometry(&g));
    let mut wrong = Recording { geometry: PolarGeometry::radelft(), fail_at: vec![], seen: vec![], resets: 0 };
    let err = Pipeline::new(&mut wrong, &mut labels()).run(&mut Fixtures::new(2, vec![])).unwrap_err();
    assert!(matches!(err, Error::GeometryMismatch { .. }), "{err}");
    let mut frontend = CascadeFrontend::new(SensorConfig::radelft(), FrontendParams::default()).unwrap();
    let mut estimator = Recording { geometry: g.clone(), fail_at: vec![], seen: vec![], resets: 0 };
    let err = Pipeline::new(&mut estimator, &mut labels())
        .frontend(&mut frontend)
        .run(&mut Fixtures::new(2, vec![]))
        .unwrap_err();
    assert!(err.to_string().contains("frontend"), "{err}");
    // A source that fails every frame: stopped after max_consecutive_source_errors.
    let faults = (0..100).map(|i| (i, Fault::SourceError)).collect();
    let mut source = Corrupt { inner: Fixtures::new(100, vec![]), faults, odometry: None };
    let err = Pipeline::new(&mut estimator, &mut labels())
        .options(PipelineOptions { max_consecutive_source_errors: 4, ..PipelineOptions::default() })
        .run(&mut source)
        .unwrap_err();
    assert!(err.to_string().contains("failed 4 frames in a row"), "{err}");
    // Labels and mask of the wrong grid are refused before the first frame.
    let mut bad = SceneLabels::new(vec![], ValidMask::from_geometry(&PolarGeometry::radelft()));
    assert!(Pipeline::new(&mut estimator, &mut bad).run(&mut Fixtures::new(2, vec![])).is_err());
}

/// The conformance suite on the simulator, cube and ADC level, and its buffer path against
/// `next_frame` on a twin.
#[test]
fn sim_source_conforms() {
    for (level, frames) in [(RadarLevel::Cube, 5), (RadarLevel::Adc, 3)] {
        let report = check_source(&mut sim(frames, level)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(report.frames, frames);
        assert_eq!(report.with_lidar, frames, "the simulator's LiDAR is on by default");
        assert_eq!(report.adc_frames, if level == RadarLevel::Adc { frames } else { 0 });
        let n = check_sources_agree(&mut sim(frames, level), &mut sim(frames, level), &SourceCheckOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(n, frames);
    }
    let mut no_lidar = SimConfig { frames: 3, seed: 3, ..SimConfig::default() };
    no_lidar.lidar.enabled = false;
    let report = check_source(&mut SimSource::new(no_lidar).unwrap()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(report.with_lidar, 0);
}

/// A small scene folder: fixture cubes, sweeps on frames 1 and 3, labels.
fn write_scene(dir: &std::path::Path, frames: usize) -> PolarGeometry {
    let g = PolarGeometry::compact();
    let mut writer = SceneWriter::create(dir, SceneMeta::new("pipeline-test", g.clone(), frames)).unwrap();
    for k in 0..frames {
        let cube = fixtures::cube(&g, fixtures::ALL[k % 3]);
        writer.push_frame(&cube, 0.1 * k as f64, &Isometry3::translation(0.5 * k as f64, 0.0, 0.0)).unwrap();
        if k % 2 == 1 {
            let sweep = radar_ogm::LidarSweep {
                timestamp: 0.1 * k as f64 + 0.02,
                cloud: radar_ogm::PointCloud::new(vec![[5.0, 1.0, 0.2, 0.3], [9.0, -2.0, 0.4, 0.1]]).unwrap(),
            };
            writer.push_lidar(k, &sweep).unwrap();
        }
    }
    writer.finish().unwrap();
    let labels: Vec<FirstReturn> = (0..frames).map(|_| fixtures::wall_first_return(&g)).collect();
    write_labels(dir, &labels, &ValidMask::from_geometry(&g)).unwrap();
    g
}

#[test]
fn scene_reader_conforms_and_a_corrupt_frame_is_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let g = write_scene(dir.path(), 5);
    let report = check_source(&mut SceneReader::open(dir.path()).unwrap()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((report.frames, report.with_lidar), (5, 2));
    let n = check_sources_agree(
        &mut SceneReader::open(dir.path()).unwrap(),
        &mut SceneReader::open(dir.path()).unwrap(),
        &SourceCheckOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(n, 5);

    // Overwrite one value of frame 2 in cubes.npy with NaN: the reader reports that frame, moves
    // on, and the pipeline counts it and evaluates the others against the scene's labels.
    let header = radar_ogm::npy::read_header(&dir.path().join("cubes.npy")).unwrap();
    let (r, d, a) = g.cube_shape();
    let offset = header.data_offset as usize + (2 * r * d * a + 17) * 4;
    let path = dir.path().join("cubes.npy");
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[offset..offset + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(&path, bytes).unwrap();
    let mut reader = SceneReader::open(dir.path()).unwrap();
    let mut labels = SceneLabels::from_scene(&reader).unwrap();
    let mut estimator = CfarIsm::new(CfarIsmParams::default(), &g).unwrap();
    let report = Pipeline::new(&mut estimator, &mut labels).run(&mut reader).unwrap();
    assert_eq!(skipped(&report), vec![(2, SkipKind::SourceFailed, false)]);
    let message = report.skipped[0].reason.to_string();
    assert!(message.contains("cubes.npy") && message.contains("frame 2"), "{message}");
    assert_eq!(report.frames.iter().map(|f| f.index).collect::<Vec<_>>(), vec![0, 1, 3, 4]);
    assert_eq!(report.labels, "scene");
}
