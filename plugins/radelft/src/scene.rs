//! A RaDelft scene folder (radelft.md §8.1) as a [`FrameSource`].
//!
//! ```text
//! Scene<N>/RadarCubes/Pow_Frame_<n>.mat   (Ele_Frame_<n>.mat, DopFold_Frame_<n>.mat optional)
//!          RadarCubes/timestamps.mat       unixDateTime: radar frame n (1-based) ↔ entry n
//!          rosDS/rslidar_points/<ts>.npy   raw LiDAR sweeps ([`crate::lidar`])
//!          rosDS/<topic>.topic.json        odometry ([`crate::odometry`], default `gps_odom`)
//! ```
//!
//! # Synchronisation
//!
//! Radar frames are the reference. Frame n has time `unixDateTime(n)` and cube
//! `Pow_Frame_<n>.mat`, for n = 1 … number of timestamps. Each is paired with the LiDAR sweep of
//! the **nearest** timestamp (as the devkit's `closest_timestamp`), but, unlike the devkit,
//! only within [`RadelftParams::max_lidar_offset_s`]; its pose is interpolated from the
//! odometry only where the bracketing odometry messages are at most
//! [`RadelftParams::max_odometry_gap_s`] apart. A frame that fails any test is **skipped and
//! reported** ([`RadelftScene::skipped`], a [`SkippedRadarFrame`] with its [`RadarSkip`]
//! reason), never silently paired:
//!
//! | reason | when |
//! |---|---|
//! | `missing-cube` | no `Pow_Frame_<n>.mat` for a timestamp |
//! | `duplicate-timestamp` | the same time as an earlier frame (the earlier one is kept) |
//! | `time-not-increasing` | earlier than the last kept frame |
//! | `lidar-offset` | nearest sweep further than the limit (or no sweep at all) |
//! | `outside-odometry` | before the first or after the last odometry message |
//! | `odometry-gap` | the bracketing odometry messages are further apart than the limit |
//!
//! `Pow_Frame_<n>.mat` files beyond the last timestamp are counted in
//! [`RadelftScene::cubes_without_timestamp`]. The kept frames are yielded with indices 0, 1, …
//! ([`RadelftScene::frame_numbers`] maps them back to the devkit's n).

use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use radar_ogm::{FrameSource, OdometryTrack, PolarGeometry, SensorFrame};

use crate::error::RadelftError;
use crate::lidar;
use crate::mat;
use crate::odometry::{self, OdometryTopic};
use crate::rig;

/// Parameters of a scene reader.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RadelftParams {
    /// Largest |radar time − LiDAR sweep time| of a kept frame, s. Default 0.05: half the
    /// period of a 10 Hz sweep (the RoboSense Ruby Plus's rate; the devkit states none,
    /// radelft.md §10.2), so every sweep can serve the radar frames nearest to it.
    pub max_lidar_offset_s: f64,
    /// Largest gap between the two odometry messages bracketing a kept frame, s. Default 0.1:
    /// ten periods of the ~100 Hz odometry (radelft.md §6), so an interpolated pose never
    /// spans a dropout.
    pub max_odometry_gap_s: f64,
    /// Odometry topic (file `rosDS/<topic>.topic.json`). `None`: `gps_odom` if present, else
    /// the one topic whose name contains `odom`.
    pub odometry_topic: Option<String>,
    /// LiDAR folder under `rosDS/`. Default `rslidar_points` (the raw sweeps: the label
    /// pipeline needs the ground, which `rslidar_points_clean` has removed).
    pub lidar_folder: String,
}

impl Default for RadelftParams {
    fn default() -> Self {
        RadelftParams {
            max_lidar_offset_s: 0.05,
            max_odometry_gap_s: 0.1,
            odometry_topic: None,
            lidar_folder: "rslidar_points".into(),
        }
    }
}

impl RadelftParams {
    /// Check the fields.
    pub fn validate(&self) -> Result<(), RadelftError> {
        radar_ogm::check::positive("max_lidar_offset_s", self.max_lidar_offset_s)?;
        radar_ogm::check::positive("max_odometry_gap_s", self.max_odometry_gap_s)?;
        if self.lidar_folder.is_empty() {
            return Err(RadelftError::params("lidar_folder", "empty"));
        }
        Ok(())
    }
}

/// Why a radar frame was skipped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum RadarSkip {
    /// No `Pow_Frame_<n>.mat` for this timestamp.
    MissingCube {
        /// The file that is missing.
        path: PathBuf,
    },
    /// Same time as an earlier (kept) frame.
    DuplicateTimestamp {
        /// The devkit number of the earlier frame.
        same_as_frame: usize,
    },
    /// Earlier than the last kept frame.
    TimeNotIncreasing {
        /// Time of the last kept frame, s.
        previous_s: f64,
    },
    /// No LiDAR sweep within the limit.
    LidarOffset {
        /// |Δt| to the nearest sweep, s (`None`: no sweep at all).
        nearest_s: Option<f64>,
        /// The limit, s.
        limit_s: f64,
    },
    /// Outside the odometry's time span.
    OutsideOdometry {
        /// (first, last) odometry time, s.
        span_s: (f64, f64),
    },
    /// The bracketing odometry messages are too far apart.
    OdometryGap {
        /// Gap, s.
        gap_s: f64,
        /// The limit, s.
        limit_s: f64,
    },
}

impl RadarSkip {
    /// Short kebab-case name.
    pub fn kind(&self) -> &'static str {
        match self {
            RadarSkip::MissingCube { .. } => "missing-cube",
            RadarSkip::DuplicateTimestamp { .. } => "duplicate-timestamp",
            RadarSkip::TimeNotIncreasing { .. } => "time-not-increasing",
            RadarSkip::LidarOffset { .. } => "lidar-offset",
            RadarSkip::OutsideOdometry { .. } => "outside-odometry",
            RadarSkip::OdometryGap { .. } => "odometry-gap",
        }
    }
}

impl std::fmt::Display for RadarSkip {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RadarSkip::MissingCube { path } => write!(f, "missing-cube: {} does not exist", path.display()),
            RadarSkip::DuplicateTimestamp { same_as_frame } => {
                write!(f, "duplicate-timestamp: same time as frame {same_as_frame}")
            }
            RadarSkip::TimeNotIncreasing { previous_s } => {
                write!(f, "time-not-increasing: earlier than the previous frame at {previous_s:.6} s")
            }
            RadarSkip::LidarOffset { nearest_s: Some(d), limit_s } => {
                write!(f, "lidar-offset: nearest LiDAR sweep {:.1} ms away (limit {:.1} ms)", d * 1e3, limit_s * 1e3)
            }
            RadarSkip::LidarOffset { nearest_s: None, .. } => write!(f, "lidar-offset: the scene has no LiDAR sweep"),
            RadarSkip::OutsideOdometry { span_s } => {
                write!(f, "outside-odometry: odometry covers {:.6} … {:.6} s", span_s.0, span_s.1)
            }
            RadarSkip::OdometryGap { gap_s, limit_s } => {
                write!(f, "odometry-gap: odometry messages {:.1} ms apart (limit {:.1} ms)", gap_s * 1e3, limit_s * 1e3)
            }
        }
    }
}

/// A skipped radar frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SkippedRadarFrame {
    /// Devkit frame number n (1-based, `Pow_Frame_<n>.mat`).
    pub frame: usize,
    /// Radar time, s.
    pub timestamp: f64,
    /// Why.
    pub reason: RadarSkip,
}

/// A kept radar frame and what it was paired with.
#[derive(Clone, Debug, PartialEq)]
pub struct MatchedFrame {
    /// Devkit frame number n (1-based).
    pub frame: usize,
    /// Radar time, s.
    pub timestamp: f64,
    /// Index of the paired LiDAR sweep in the scene's sweep list.
    pub lidar: usize,
    /// Radar time − sweep time, s.
    pub lidar_offset_s: f64,
    /// Vehicle pose (world ← vehicle) at the radar time.
    pub pose: Isometry3<f64>,
}

/// A LiDAR sweep file with its time.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepFile {
    /// Time from the file name, s.
    pub timestamp: f64,
    /// The file.
    pub path: PathBuf,
}

/// Pair radar frames (devkit number, time, cube exists) with sweeps (sorted by time) and the
/// odometry; the rules are in the module docs.
pub fn synchronise(
    radar: &[(usize, f64, Option<PathBuf>)],
    sweeps: &[f64],
    odometry: &OdometryTopic,
    params: &RadelftParams,
) -> (Vec<MatchedFrame>, Vec<SkippedRadarFrame>) {
    let mut kept: Vec<MatchedFrame> = Vec::new();
    let mut skipped = Vec::new();
    let mut seen: BTreeMap<u64, usize> = BTreeMap::new();
    let track = OdometryTrack::new(odometry.times.clone(), odometry.poses.clone()).ok();
    for &(frame, t, ref missing) in radar {
        let skip = |reason| SkippedRadarFrame { frame, timestamp: t, reason };
        if let Some(path) = missing {
            skipped.push(skip(RadarSkip::MissingCube { path: path.clone() }));
            continue;
        }
        if let Some(&first) = seen.get(&t.to_bits()) {
            skipped.push(skip(RadarSkip::DuplicateTimestamp { same_as_frame: first }));
            continue;
        }
        seen.insert(t.to_bits(), frame);
        if let Some(last) = kept.last() {
            if t <= last.timestamp {
                skipped.push(skip(RadarSkip::TimeNotIncreasing { previous_s: last.timestamp }));
                continue;
            }
        }
        // Nearest sweep by bisection (ties → the earlier sweep).
        let i = sweeps.partition_point(|&s| s < t);
        let best = [i.checked_sub(1), (i < sweeps.len()).then_some(i)]
            .into_iter()
            .flatten()
            .filter_map(|k| sweeps.get(k).map(|&s| (k, s)))
            .min_by(|&(_, a), &(_, b)| (t - a).abs().total_cmp(&(t - b).abs()));
        let Some((li, sweep_time)) = best else {
            skipped.push(skip(RadarSkip::LidarOffset { nearest_s: None, limit_s: params.max_lidar_offset_s }));
            continue;
        };
        let offset = t - sweep_time;
        if offset.abs() > params.max_lidar_offset_s {
            skipped.push(skip(RadarSkip::LidarOffset {
                nearest_s: Some(offset.abs()),
                limit_s: params.max_lidar_offset_s,
            }));
            continue;
        }
        let times = &odometry.times;
        let (first, last) = (times.first().copied().unwrap_or(f64::NAN), times.last().copied().unwrap_or(f64::NAN));
        if !(first..=last).contains(&t) {
            skipped.push(skip(RadarSkip::OutsideOdometry { span_s: (first, last) }));
            continue;
        }
        let j = times.partition_point(|&s| s < t);
        // first ≤ t ≤ last and times[j] ≠ t ⇒ 1 ≤ j < len: both neighbours exist.
        let gap = match (j.checked_sub(1).and_then(|i| times.get(i)), times.get(j)) {
            (_, Some(&next)) if next == t => 0.0,
            (Some(&prev), Some(&next)) => next - prev,
            _ => f64::INFINITY,
        };
        if gap > params.max_odometry_gap_s {
            skipped.push(skip(RadarSkip::OdometryGap { gap_s: gap, limit_s: params.max_odometry_gap_s }));
            continue;
        }
        let Some(pose) = track.as_ref().and_then(|tr| tr.pose_at(t).ok()) else {
            skipped.push(skip(RadarSkip::OutsideOdometry { span_s: (first, last) }));
            continue;
        };
        kept.push(MatchedFrame { frame, timestamp: t, lidar: li, lidar_offset_s: offset, pose });
    }
    (kept, skipped)
}

/// `RadarCubes/Pow_Frame_<n>.mat` etc. of a scene.
pub fn cube_file(scene: &Path, kind: &str, n: usize) -> PathBuf {
    scene.join("RadarCubes").join(format!("{kind}_Frame_{n}.mat"))
}

/// A RaDelft scene folder, synchronised, as a [`FrameSource`] (module docs).
pub struct RadelftScene {
    dir: PathBuf,
    name: String,
    geometry: PolarGeometry,
    frames: Vec<MatchedFrame>,
    skipped: Vec<SkippedRadarFrame>,
    sweeps: Vec<SweepFile>,
    odometry: OdometryTrack,
    odometry_topic: PathBuf,
    odometry_duplicates: usize,
    cubes_without_timestamp: usize,
    lidar_duplicates: usize,
    cursor: usize,
    next_index: usize,
}

impl RadelftScene {
    /// Open a scene with the RaDelft geometry.
    pub fn open(dir: impl AsRef<Path>, params: &RadelftParams) -> Result<Self, RadelftError> {
        Self::open_with_geometry(dir, rig::geometry(), params)
    }

    /// Open a scene whose cubes have `geometry`'s (R, D, A) shape (a reduced sensor in tests).
    pub fn open_with_geometry(
        dir: impl AsRef<Path>,
        geometry: PolarGeometry,
        params: &RadelftParams,
    ) -> Result<Self, RadelftError> {
        params.validate()?;
        let dir = dir.as_ref().to_path_buf();
        let scene_err = |path: &Path, reason: String| RadelftError::Scene { path: path.to_path_buf(), reason };
        let cubes_dir = dir.join("RadarCubes");
        if !cubes_dir.is_dir() {
            return Err(scene_err(&dir, "no RadarCubes/ folder (radelft.md §8.1 layout)".into()));
        }
        let times = mat::read_timestamps(&cubes_dir.join("timestamps.mat"))?;
        let mut pow_numbers = HashSet::new();
        for e in std::fs::read_dir(&cubes_dir).map_err(|source| RadelftError::Io { path: cubes_dir.clone(), source })? {
            let e = e.map_err(|source| RadelftError::Io { path: cubes_dir.clone(), source })?;
            let name = e.file_name().to_string_lossy().to_string();
            if let Some(n) = name
                .strip_prefix("Pow_Frame_")
                .and_then(|s| s.strip_suffix(".mat"))
                .and_then(|s| s.parse::<usize>().ok())
            {
                pow_numbers.insert(n);
            }
        }
        let cubes_without_timestamp = pow_numbers.iter().filter(|&&n| n == 0 || n > times.len()).count();
        let radar: Vec<(usize, f64, Option<PathBuf>)> = times
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let p = cube_file(&dir, "Pow", i + 1);
                (i + 1, t, (!pow_numbers.contains(&(i + 1))).then_some(p))
            })
            .collect();

        let ros = dir.join("rosDS");
        let lidar_dir = ros.join(&params.lidar_folder);
        if !lidar_dir.is_dir() {
            return Err(scene_err(&lidar_dir, "no LiDAR folder (set `lidar_folder`)".into()));
        }
        let mut sweeps = Vec::new();
        let mut ignored = Vec::new();
        for e in std::fs::read_dir(&lidar_dir).map_err(|source| RadelftError::Io { path: lidar_dir.clone(), source })? {
            let e = e.map_err(|source| RadelftError::Io { path: lidar_dir.clone(), source })?;
            let name = e.file_name().to_string_lossy().to_string();
            match lidar::parse_timestamp(&name) {
                Some((t, ns)) => sweeps.push((ns, t, e.path())),
                None => ignored.push(name),
            }
        }
        if sweeps.is_empty() {
            return Err(scene_err(
                &lidar_dir,
                format!(
                    "no `<sec>.<nsec>.npy` LiDAR sweep (found {} other entries: {:?})",
                    ignored.len(),
                    ignored.iter().take(5).collect::<Vec<_>>()
                ),
            ));
        }
        sweeps.sort_by(|a, b| a.0.cmp(&b.0).then_with(|| a.2.cmp(&b.2)));
        let before = sweeps.len();
        sweeps.dedup_by_key(|s| s.0);
        let lidar_duplicates = before - sweeps.len();
        let sweeps: Vec<SweepFile> = sweeps.into_iter().map(|(_, t, path)| SweepFile { timestamp: t, path }).collect();

        let topic_path = Self::find_topic(&ros, params)?;
        let topic = odometry::read_topic(&topic_path)?;
        let sweep_times: Vec<f64> = sweeps.iter().map(|s| s.timestamp).collect();
        let (frames, skipped) = synchronise(&radar, &sweep_times, &topic, params);
        let odometry = OdometryTrack::new(topic.times.clone(), topic.poses.clone())
            .map_err(|e| RadelftError::Odometry { path: topic_path.clone(), reason: e.to_string() })?;
        let name = dir.file_name().and_then(|n| n.to_str()).unwrap_or("radelft").to_string();
        Ok(RadelftScene {
            dir,
            name,
            geometry,
            frames,
            skipped,
            sweeps,
            odometry,
            odometry_topic: topic_path,
            odometry_duplicates: topic.duplicates_dropped,
            cubes_without_timestamp,
            lidar_duplicates,
            cursor: 0,
            next_index: 0,
        })
    }

    fn find_topic(ros: &Path, params: &RadelftParams) -> Result<PathBuf, RadelftError> {
        if let Some(t) = &params.odometry_topic {
            let p = ros.join(format!("{t}.topic.json"));
            return if p.is_file() {
                Ok(p)
            } else {
                Err(RadelftError::Scene { path: p, reason: "odometry topic file not found".into() })
            };
        }
        let default = ros.join("gps_odom.topic.json");
        if default.is_file() {
            return Ok(default);
        }
        let mut topics: Vec<String> = std::fs::read_dir(ros)
            .map_err(|source| RadelftError::Io { path: ros.to_path_buf(), source })?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| n.ends_with(".topic.json"))
            .collect();
        topics.sort();
        let odom: Vec<&String> = topics.iter().filter(|n| n.contains("odom")).collect();
        match odom[..] {
            [one] => Ok(ros.join(one)),
            _ => Err(RadelftError::Scene {
                path: ros.to_path_buf(),
                reason: format!(
                    "no single odometry topic: expected gps_odom.topic.json or one `*odom*.topic.json` (set `odometry_topic`); topics found: {topics:?}"
                ),
            }),
        }
    }

    /// The scene folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
    /// Kept frames, in order.
    pub fn frames(&self) -> &[MatchedFrame] {
        &self.frames
    }
    /// Devkit frame numbers n of the kept frames.
    pub fn frame_numbers(&self) -> Vec<usize> {
        self.frames.iter().map(|f| f.frame).collect()
    }
    /// Skipped frames with their reasons.
    pub fn skipped(&self) -> &[SkippedRadarFrame] {
        &self.skipped
    }
    /// LiDAR sweep files, by time.
    pub fn sweeps(&self) -> &[SweepFile] {
        &self.sweeps
    }
    /// The odometry topic file used.
    pub fn odometry_topic(&self) -> &Path {
        &self.odometry_topic
    }
    /// Odometry messages dropped for a duplicate time.
    pub fn odometry_duplicates(&self) -> usize {
        self.odometry_duplicates
    }
    /// LiDAR files dropped for a duplicate time.
    pub fn lidar_duplicates(&self) -> usize {
        self.lidar_duplicates
    }
    /// `Pow_Frame_<n>.mat` files without a timestamp.
    pub fn cubes_without_timestamp(&self) -> usize {
        self.cubes_without_timestamp
    }
    /// Path of a kept frame's `Pow_Frame_<n>.mat` (k = kept index).
    pub fn pow_path(&self, k: usize) -> Option<PathBuf> {
        self.frames.get(k).map(|f| cube_file(&self.dir, "Pow", f.frame))
    }
}

impl FrameSource for RadelftScene {
    fn name(&self) -> &str {
        &self.name
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.geometry
    }
    fn next_frame_into(&mut self, frame: &mut SensorFrame) -> radar_ogm::Result<bool> {
        let Some(m) = self.frames.get(self.cursor).cloned() else { return Ok(false) };
        self.cursor += 1; // advance first: a corrupt file loses this frame only
        let index = self.next_index;
        self.next_index += 1;
        frame.index = index;
        frame.timestamp = m.timestamp;
        mat::read_pow_into(
            &cube_file(&self.dir, "Pow", m.frame),
            &self.geometry,
            frame.radar.reuse_cube(&self.geometry),
        )?;
        // `m.lidar` was chosen from `self.sweeps` when the frames were matched.
        let sweep = self.sweeps.get(m.lidar).ok_or_else(|| {
            radar_ogm::Error::shape("RaDelft matched LiDAR sweep", format!("< {}", self.sweeps.len()), m.lidar)
        })?;
        let points = lidar::read_sweep(&sweep.path)?;
        frame.set_lidar(sweep.timestamp, &points.points)?;
        Ok(true)
    }
    fn odometry(&self) -> &OdometryTrack {
        &self.odometry
    }
    fn radar_extrinsic(&self) -> Isometry3<f64> {
        rig::radar_extrinsic()
    }
    fn lidar_extrinsic(&self) -> Isometry3<f64> {
        rig::lidar_extrinsic()
    }
    fn len_hint(&self) -> Option<usize> {
        Some(self.frames.len())
    }
}
