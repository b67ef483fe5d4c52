//! Dataset scene folders (DESIGN.md §4), written by Rust and read by the Python training.
//!
//! One folder per scene:
//!
//! | file | content |
//! |---|---|
//! | `scene.json` | [`SceneMeta`]: format version, name, geometry, sensor config, frame count, extrinsics, provenance |
//! | `cubes.npy` | (T, R, D, A) f32 linear magnitude, C order, memory-mappable |
//! | `cube_index.json` | instead of `cubes.npy` (prepared RaDelft scenes): [`CubeIndex`], frame → cube file |
//! | `timestamps.npy` | (T,) f64 radar timestamps, s |
//! | `poses.npy` | (T, 7) f64 vehicle pose (world ← vehicle) at the radar timestamps: x, y, z, qx, qy, qz, qw |
//! | `first_return.npy` | (T, A) int16, R = no-hit (written by the labeller) |
//! | `valid_mask.npy` | (R, A) uint8 (written by the labeller) |
//! | `lidar/NNNNNN.npy` | optional: (N, 4) f32 x, y, z, intensity in the LiDAR frame, frame NNNNNN (0-based) |
//! | `lidar_timestamps.npy` | optional: (T,) f64 sweep time per frame (NaN where a frame has no sweep) |
//!
//! `cubes.npy` is streamed frame by frame with a fixed-size header, so a writer never holds
//! more than one cube.
//!
//! # `cube_index.json`
//!
//! A scene prepared from a dataset that keeps its cubes in files of its own (RaDelft's
//! `RadarCubes/Pow_Frame_<n>.mat`) has no `cubes.npy`; `cube_index.json` maps each frame to its
//! file instead, so the cubes are not copied:
//!
//! ```json
//! {
//!   "version": 1,
//!   "format": "radelft-mat-v7",          // how to read a file: the reader's `format()`
//!   "root": "/data/RaDelft/Scene1",      // absolute; entries are relative to it
//!   "layout": "MATLAB column-major [range, doppler, azimuth], variable radarCube, single",
//!   "frames": [
//!     {"frame": 0, "source_frame": 1, "cube": "RadarCubes/Pow_Frame_1.mat",
//!      "elevation": "RadarCubes/Ele_Frame_1.mat"},          // elevation/doppler_fold: null if absent
//!     …
//!   ]
//! }
//! ```
//!
//! `frames[t]` is frame t of `timestamps.npy`, `poses.npy` and `first_return.npy` (`frame` = t,
//! `source_frame` = the dataset's own number). The core parses and checks the index; reading a
//! file takes a [`CubeFileReader`] for its `format` ([`SceneReader::open_with`]; the
//! `radar-ogm-radelft` plugin provides `radelft-mat-v7`). [`SceneReader::open`] opens such a
//! scene too — metadata, labels and poses work — but its cube reads fail with an error that says
//! which reader is needed. The Python training reads the same files with `scipy.io.loadmat`.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use ndarray::{Array1, Array2};
use serde::{Deserialize, Serialize};

use crate::cube::RdaCube;
use crate::error::{Error, Result};
use crate::first_return::FirstReturn;
use crate::geometry::{PolarGeometry, SensorConfig};
use crate::grid::ValidMask;
use crate::npy::{self, Dtype};
use crate::odometry::OdometryTrack;
use crate::pointcloud::PointCloud;
use crate::source::{FrameSource, LidarSweep, SensorFrame};

/// Version of the scene-folder format written by this crate.
pub const FORMAT_VERSION: u32 = 1;

/// A pose as (x, y, z, qx, qy, qz, qw), the row layout of `poses.npy`.
pub type Pose7 = [f64; 7];

/// Pose → (x, y, z, qx, qy, qz, qw).
pub fn pose_to_row(p: &Isometry3<f64>) -> Pose7 {
    let t = p.translation.vector;
    let q = p.rotation.quaternion().coords; // (i, j, k, w)
    [t.x, t.y, t.z, q.x, q.y, q.z, q.w]
}

/// (x, y, z, qx, qy, qz, qw) → pose; the quaternion is normalised, a zero or non-finite one is
/// an error.
pub fn row_to_pose(row: &[f64], what: &str) -> Result<Isometry3<f64>> {
    let &[x, y, z, qx, qy, qz, qw] = row else {
        return Err(Error::shape(what, "7 values (x, y, z, qx, qy, qz, qw)", row.len()));
    };
    if let Some((i, &value)) = row.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Error::NonFinite { what: what.into(), location: format!("component {i}"), value });
    }
    let q = Quaternion::new(qw, qx, qy, qz);
    let norm = q.norm();
    if norm < 1e-9 {
        return Err(Error::InvalidValue {
            what: what.into(),
            location: "quaternion (qx, qy, qz, qw)".into(),
            value: norm,
            requirement: "the quaternion's norm must be > 1e-9 (a rotation)".into(),
        });
    }
    Ok(Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_quaternion(q)))
}

/// `scene.json` (unknown fields are refused, like every JSON we read).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneMeta {
    /// Format version ([`FORMAT_VERSION`]).
    pub version: u32,
    /// Scene name.
    pub name: String,
    /// The polar grid of the cubes and labels.
    pub geometry: PolarGeometry,
    /// The sensor configuration that produced the cubes, if known.
    pub sensor: Option<SensorConfig>,
    /// Number of frames T.
    pub frames: usize,
    /// Element type of `cubes.npy` (`"f32"`).
    pub cube_dtype: String,
    /// Radar extrinsic, vehicle ← radar.
    pub radar_extrinsic: Pose7,
    /// LiDAR extrinsic, vehicle ← LiDAR.
    pub lidar_extrinsic: Pose7,
    /// Dataset split (`"train"`, `"val"`, `"test"`), if assigned.
    #[serde(default)]
    pub split: Option<String>,
    /// Free-form provenance: generator, preset, seed, command line, …
    #[serde(default)]
    pub provenance: serde_json::Value,
}

impl SceneMeta {
    /// A new description with identity extrinsics and no provenance.
    pub fn new(name: impl Into<String>, geometry: PolarGeometry, frames: usize) -> Self {
        let id = pose_to_row(&Isometry3::identity());
        SceneMeta {
            version: FORMAT_VERSION,
            name: name.into(),
            geometry,
            sensor: None,
            frames,
            cube_dtype: "f32".into(),
            radar_extrinsic: id,
            lidar_extrinsic: id,
            split: None,
            provenance: serde_json::Value::Null,
        }
    }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io { path: path.to_path_buf(), source }
}

fn npy_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Format { path: path.to_path_buf(), reason: e.to_string() }
}

/// Fixed total size of the streamed `cubes.npy` header (magic + length + dict + padding).
const CUBE_HEADER_LEN: usize = 128;

fn cube_header(path: &Path, frames: usize, r: usize, d: usize, a: usize) -> Result<Vec<u8>> {
    npy::header_bytes_fixed(Dtype::F32, &[frames, r, d, a], CUBE_HEADER_LEN, path)
}

/// Writes one scene folder frame by frame.
pub struct SceneWriter {
    dir: PathBuf,
    meta: SceneMeta,
    /// `cubes.npy` under a temporary name until [`finish`](Self::finish) (crate::atomic).
    cubes: File,
    cubes_temp: PathBuf,
    timestamps: Vec<f64>,
    poses: Vec<Pose7>,
    lidar_times: Vec<f64>,
    wrote_lidar: bool,
    bytes: Vec<u8>,
}

impl SceneWriter {
    /// Create the folder (and parents) and start `cubes.npy`. `meta.frames` is the expected
    /// frame count; [`finish`](Self::finish) fixes the header if fewer frames were pushed.
    pub fn create(dir: impl AsRef<Path>, meta: SceneMeta) -> Result<Self> {
        let dir = dir.as_ref().to_path_buf();
        std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
        let path = dir.join("cubes.npy");
        let cubes_temp = crate::atomic::temp_path(&path);
        let mut cubes = File::create(&cubes_temp).map_err(io_err(&path))?;
        let (r, d, a) = meta.geometry.cube_shape();
        cubes.write_all(&cube_header(&path, meta.frames, r, d, a)?).map_err(io_err(&path))?;
        Ok(SceneWriter {
            dir,
            meta,
            cubes,
            cubes_temp,
            timestamps: Vec::new(),
            poses: Vec::new(),
            lidar_times: Vec::new(),
            wrote_lidar: false,
            bytes: Vec::new(),
        })
    }

    /// The scene folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Number of frames pushed so far.
    pub fn len(&self) -> usize {
        self.timestamps.len()
    }

    /// Whether no frame was pushed yet.
    pub fn is_empty(&self) -> bool {
        self.timestamps.is_empty()
    }

    /// Append one frame: its cube, radar timestamp (s) and vehicle pose (world ← vehicle).
    pub fn push_frame(&mut self, cube: &RdaCube, timestamp: f64, vehicle_pose: &Isometry3<f64>) -> Result<()> {
        cube.check_geometry(&self.meta.geometry)?;
        let index = self.timestamps.len();
        if index >= self.meta.frames {
            return Err(Error::shape(
                "scene frames",
                format!("at most {} (scene.json frames)", self.meta.frames),
                index + 1,
            ));
        }
        if !timestamp.is_finite() {
            return Err(Error::NonFinite {
                what: "frame timestamp".into(),
                location: format!("frame {index}"),
                value: timestamp,
            });
        }
        if let Some(&prev) = self.timestamps.last() {
            if timestamp <= prev {
                return Err(Error::NonMonotonicTime {
                    what: "scene frames".into(),
                    index,
                    previous: prev,
                    next: timestamp,
                });
            }
        }
        self.bytes.clear();
        self.bytes.reserve(cube.as_slice().len() * 4);
        for v in cube.as_slice() {
            self.bytes.extend_from_slice(&v.to_le_bytes());
        }
        let path = self.dir.join("cubes.npy");
        self.cubes.write_all(&self.bytes).map_err(io_err(&path))?;
        self.timestamps.push(timestamp);
        self.poses.push(pose_to_row(vehicle_pose));
        self.lidar_times.push(f64::NAN);
        Ok(())
    }

    /// Save the LiDAR sweep of frame `index` (already pushed) as `lidar/NNNNNN.npy`.
    pub fn push_lidar(&mut self, index: usize, sweep: &LidarSweep) -> Result<()> {
        if index >= self.timestamps.len() {
            return Err(Error::shape(
                "LiDAR frame index",
                format!("< {} (frames pushed)", self.timestamps.len()),
                index,
            ));
        }
        let dir = self.dir.join("lidar");
        std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
        let n = sweep.cloud.len();
        let flat: Vec<f32> = sweep.cloud.points.iter().flatten().copied().collect();
        let arr = Array2::from_shape_vec((n, 4), flat).map_err(|e| npy_err(&dir, e))?;
        npy::write(&dir.join(format!("{index:06}.npy")), &arr)?;
        // `lidar_times` has one entry per pushed frame, and index < frames pushed (checked above).
        let slot = self
            .lidar_times
            .get_mut(index)
            .ok_or_else(|| Error::shape("LiDAR frame index", "a pushed frame", index))?;
        *slot = sweep.timestamp;
        self.wrote_lidar = true;
        Ok(())
    }

    /// Flush everything and write `scene.json`, `timestamps.npy`, `poses.npy` (and
    /// `lidar_timestamps.npy` if sweeps were saved).
    pub fn finish(mut self) -> Result<SceneMeta> {
        let path = self.dir.join("cubes.npy");
        self.cubes.flush().map_err(io_err(&path))?;
        let frames = self.timestamps.len();
        if frames != self.meta.frames {
            let (r, d, a) = self.meta.geometry.cube_shape();
            let f = &mut self.cubes;
            f.seek(SeekFrom::Start(0)).map_err(io_err(&path))?;
            f.write_all(&cube_header(&path, frames, r, d, a)?).map_err(io_err(&path))?;
            self.meta.frames = frames;
        }
        std::fs::rename(&self.cubes_temp, &path).map_err(io_err(&path))?;
        self.cubes_temp = PathBuf::new();
        npy::write(&self.dir.join("timestamps.npy"), &Array1::from(self.timestamps.clone()))?;
        let flat: Vec<f64> = self.poses.iter().flatten().copied().collect();
        let poses = Array2::from_shape_vec((frames, 7), flat).map_err(|e| npy_err(&self.dir, e))?;
        npy::write(&self.dir.join("poses.npy"), &poses)?;
        if self.wrote_lidar {
            npy::write(&self.dir.join("lidar_timestamps.npy"), &Array1::from(self.lidar_times.clone()))?;
        }
        write_meta(&self.dir, &self.meta)?;
        Ok(self.meta.clone())
    }
}

impl Drop for SceneWriter {
    /// An unfinished scene leaves no `cubes.npy`: its temporary file is removed.
    fn drop(&mut self) {
        if !self.cubes_temp.as_os_str().is_empty() {
            let _ = std::fs::remove_file(&self.cubes_temp);
        }
    }
}

/// Write `scene.json` (atomically: temporary name, then rename).
pub fn write_meta(dir: &Path, meta: &SceneMeta) -> Result<()> {
    let path = dir.join("scene.json");
    let json =
        serde_json::to_string_pretty(meta).map_err(|source| Error::Json { what: "scene.json".into(), source })?;
    crate::atomic::write(&path, json.as_bytes())
}

/// Write `first_return.npy` ((T, A) int16) and `valid_mask.npy` ((R, A) uint8).
pub fn write_labels(dir: &Path, first_returns: &[FirstReturn], mask: &ValidMask) -> Result<()> {
    let a = first_returns.first().map(|f| f.azimuth_bins()).unwrap_or(mask.dim().1);
    let mut arr = Array2::<i16>::zeros((first_returns.len(), a));
    for (t, fr) in first_returns.iter().enumerate() {
        if fr.azimuth_bins() != a {
            return Err(Error::shape(format!("first return of frame {t}"), a, fr.azimuth_bins()));
        }
        arr.row_mut(t).assign(&Array1::from(fr.to_i16()));
    }
    npy::write(&dir.join("first_return.npy"), &arr)?;
    npy::write(&dir.join("valid_mask.npy"), &mask.to_u8())
}

/// `timestamps.npy`: finite and strictly increasing (a backwards or repeated time is refused,
/// naming the file and the frame).
fn check_timestamps(path: &Path, times: &[f64]) -> Result<()> {
    if let Some((i, t)) = times.iter().enumerate().find(|(_, t)| !t.is_finite()) {
        return Err(npy_err(path, format!("frame {i}: timestamp {t} is not a finite number of seconds")));
    }
    if let Some((i, (prev, next))) = times.iter().zip(times.iter().skip(1)).enumerate().find(|(_, (p, n))| n <= p) {
        let what = if next == prev { "repeats" } else { "goes back from" };
        return Err(npy_err(
            path,
            format!("timestamps must be strictly increasing: frame {} at {next} s {what} frame {i} at {prev} s", i + 1),
        ));
    }
    Ok(())
}

/// Every `lidar/NNNNNN.npy` belongs to a radar frame (NNNNNN < frames): a sweep without a radar
/// frame is left over from another run, or the frame count is wrong.
fn check_lidar_frames(dir: &Path, frames: usize) -> Result<()> {
    let lidar = dir.join("lidar");
    let Ok(entries) = std::fs::read_dir(&lidar) else {
        return Ok(());
    };
    for entry in entries {
        let path = entry.map_err(io_err(&lidar))?.path();
        let index = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_suffix(".npy"))
            .and_then(|stem| stem.parse::<usize>().ok());
        if let Some(index) = index.filter(|&i| i >= frames) {
            return Err(npy_err(
                &path,
                format!(
                    "a LiDAR sweep for frame {index}, but the scene has {frames} radar frame(s) (scene.json frames)"
                ),
            ));
        }
    }
    Ok(())
}

/// File name of the cube index.
pub const CUBE_INDEX_FILE: &str = "cube_index.json";

/// One frame of a [`CubeIndex`]; paths are relative to [`CubeIndex::root`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CubeIndexEntry {
    /// Frame index t in this scene folder (0-based).
    pub frame: usize,
    /// The dataset's own frame number (RaDelft: n of `Pow_Frame_<n>.mat`, 1-based).
    pub source_frame: usize,
    /// The cube file.
    pub cube: PathBuf,
    /// An elevation-index file, if the dataset has one.
    #[serde(default)]
    pub elevation: Option<PathBuf>,
    /// A Doppler-fold file, if the dataset has one.
    #[serde(default)]
    pub doppler_fold: Option<PathBuf>,
}

/// `cube_index.json` (module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CubeIndex {
    /// Format version ([`FORMAT_VERSION`]).
    pub version: u32,
    /// File format of the cubes (a [`CubeFileReader::format`]).
    pub format: String,
    /// Folder the entries are relative to (absolute).
    pub root: PathBuf,
    /// Free-form description of the layout inside a file.
    #[serde(default)]
    pub layout: String,
    /// One entry per frame, in frame order.
    pub frames: Vec<CubeIndexEntry>,
}

impl CubeIndex {
    /// Absolute path of frame `t`'s cube file.
    pub fn cube_path(&self, t: usize) -> Option<PathBuf> {
        self.frames.get(t).map(|e| self.root.join(&e.cube))
    }

    /// Read and check `dir/cube_index.json` against `frames` (entries 0 … frames − 1 in order).
    pub fn read(dir: &Path, frames: usize) -> Result<Self> {
        let path = dir.join(CUBE_INDEX_FILE);
        let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
        let index: CubeIndex = crate::json::from_str(&text, &path.display().to_string())?;
        if index.frames.len() != frames {
            return Err(npy_err(&path, format!("{} entries for {frames} frames (scene.json)", index.frames.len())));
        }
        if let Some((t, e)) = index.frames.iter().enumerate().find(|(t, e)| e.frame != *t) {
            return Err(npy_err(
                &path,
                format!("entry {t} is for frame {}; entries must be frames 0, 1, … in order", e.frame),
            ));
        }
        Ok(index)
    }

    /// Write `dir/cube_index.json`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let path = dir.join(CUBE_INDEX_FILE);
        let text = serde_json::to_string_pretty(self)
            .map_err(|source| Error::Json { what: path.display().to_string(), source })?;
        crate::atomic::write(&path, text.as_bytes())
    }
}

/// Reads one cube file of a [`CubeIndex`] (implemented by dataset plugins).
pub trait CubeFileReader: Send + Sync {
    /// The `format` string of the indices this reader understands.
    fn format(&self) -> &str;
    /// Read the cube in `path` into `out` (replace `out` by a zero cube of `geometry` when its
    /// shape differs); errors name the file.
    fn read_cube_into(&self, path: &Path, geometry: &PolarGeometry, out: &mut RdaCube) -> Result<()>;
}

enum CubeStore {
    Npy { offset: u64 },
    Index { index: CubeIndex, reader: Option<std::sync::Arc<dyn CubeFileReader>> },
}

/// Reads a scene folder; also a [`FrameSource`] over its frames (cubes plus saved LiDAR).
pub struct SceneReader {
    dir: PathBuf,
    meta: SceneMeta,
    timestamps: Vec<f64>,
    odometry: OdometryTrack,
    cubes: CubeStore,
    lidar_times: Option<Vec<f64>>,
    cursor: usize,
}

impl SceneReader {
    /// Open a scene folder, checking `scene.json`, `cubes.npy`'s header (or `cube_index.json`),
    /// `timestamps.npy` and `poses.npy` against each other. A scene with `cube_index.json` opens
    /// without a reader for its files: everything but its cubes can be read (module docs).
    pub fn open(dir: impl AsRef<Path>) -> Result<Self> {
        Self::open_with(dir, &[])
    }

    /// [`open`](Self::open), with readers for `cube_index.json` scenes: the one whose
    /// [`format`](CubeFileReader::format) is the index's reads its cubes.
    pub fn open_with(dir: impl AsRef<Path>, readers: &[std::sync::Arc<dyn CubeFileReader>]) -> Result<Self> {
        let dir = dir.as_ref().to_path_buf();
        let meta_path = dir.join("scene.json");
        let text = std::fs::read_to_string(&meta_path).map_err(io_err(&meta_path))?;
        let meta: SceneMeta = crate::json::from_str(&text, &meta_path.display().to_string())?;
        let cubes = dir.join("cubes.npy");
        let store = if !cubes.exists() && dir.join(CUBE_INDEX_FILE).exists() {
            let index = CubeIndex::read(&dir, meta.frames)?;
            let reader = readers.iter().find(|r| r.format() == index.format).cloned();
            CubeStore::Index { index, reader }
        } else {
            CubeStore::Npy { offset: Self::check_cubes_npy(&cubes, &meta)? }
        };
        Self::finish_open(dir, meta, store)
    }

    fn check_cubes_npy(cubes: &Path, meta: &SceneMeta) -> Result<u64> {
        let header = npy::read_header(cubes)?;
        let (r, d, a) = meta.geometry.cube_shape();
        if header.dtype != Dtype::F32
            || header.big_endian
            || header.fortran_order
            || header.shape != [meta.frames, r, d, a]
        {
            return Err(npy_err(
                cubes,
                format!(
                    "expected little-endian C-order float32 (`<f4`) of shape ({}, {r}, {d}, {a}) (scene.json frames \
                     and geometry), found `{}` {}{}",
                    meta.frames,
                    header.descr,
                    header.shape_text(),
                    if header.fortran_order { " in Fortran order" } else { "" }
                ),
            ));
        }
        Ok(header.data_offset)
    }

    fn finish_open(dir: PathBuf, meta: SceneMeta, cubes: CubeStore) -> Result<Self> {
        let ts_path = dir.join("timestamps.npy");
        let timestamps: Array1<f64> = npy::read(&ts_path)?;
        if timestamps.len() != meta.frames {
            return Err(npy_err(&ts_path, format!("{} timestamps for {} frames", timestamps.len(), meta.frames)));
        }
        let poses_path = dir.join("poses.npy");
        let poses: Array2<f64> = npy::read(&poses_path)?;
        if poses.dim() != (meta.frames, 7) {
            return Err(npy_err(&poses_path, format!("shape {:?}, expected ({}, 7)", poses.dim(), meta.frames)));
        }
        let poses = poses
            .outer_iter()
            .enumerate()
            .map(|(t, row)| row_to_pose(row.as_slice().unwrap_or(&[]), &format!("{} row {t}", poses_path.display())))
            .collect::<Result<Vec<_>>>()?;
        let timestamps = timestamps.to_vec();
        check_timestamps(&ts_path, &timestamps)?;
        let odometry = OdometryTrack::new(timestamps.clone(), poses)
            .map_err(|e| npy_err(&poses_path, format!("with {}: {e}", ts_path.display())))?;
        let lt_path = dir.join("lidar_timestamps.npy");
        let lidar_times = if lt_path.exists() {
            let times = npy::read::<f64, ndarray::Ix1>(&lt_path)?.to_vec();
            if times.len() != meta.frames {
                return Err(npy_err(&lt_path, format!("{} sweep times for {} frames", times.len(), meta.frames)));
            }
            if let Some((i, t)) = times.iter().enumerate().find(|(_, t)| t.is_infinite()) {
                return Err(npy_err(&lt_path, format!("frame {i}: sweep time {t} (finite, or NaN for no sweep)")));
            }
            Some(times)
        } else {
            None
        };
        check_lidar_frames(&dir, meta.frames)?;
        Ok(SceneReader { dir, meta, timestamps, odometry, cubes, lidar_times, cursor: 0 })
    }

    /// The cube index, for a scene that has one instead of `cubes.npy`.
    pub fn cube_index(&self) -> Option<&CubeIndex> {
        match &self.cubes {
            CubeStore::Index { index, .. } => Some(index),
            CubeStore::Npy { .. } => None,
        }
    }

    /// The scene description.
    pub fn meta(&self) -> &SceneMeta {
        &self.meta
    }
    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
    /// Number of frames T.
    pub fn len(&self) -> usize {
        self.meta.frames
    }
    /// Whether the scene has no frames.
    pub fn is_empty(&self) -> bool {
        self.meta.frames == 0
    }
    /// Radar timestamps, s.
    pub fn timestamps(&self) -> &[f64] {
        &self.timestamps
    }
    /// Vehicle poses at the radar timestamps.
    pub fn poses(&self) -> &[Isometry3<f64>] {
        self.odometry.poses()
    }

    /// Read the cube of frame `t` (seek + read, no full-file load) into a new cube.
    pub fn cube(&self, t: usize) -> Result<RdaCube> {
        let mut cube = RdaCube::zeros(&self.meta.geometry);
        self.cube_into(t, &mut cube)?;
        Ok(cube)
    }

    /// Read the cube of frame `t` into a caller-owned cube (replaced by a zero cube of the
    /// scene's geometry first if its shape differs); no heap allocation when the shape fits.
    /// Errors name the file and frame: index out of range, truncated file, a NaN, infinite or
    /// negative magnitude.
    pub fn cube_into(&self, t: usize, out: &mut RdaCube) -> Result<()> {
        if t >= self.meta.frames {
            return Err(Error::shape("scene frame index", format!("< {}", self.meta.frames), t));
        }
        let geometry = &self.meta.geometry;
        if out.dim() != geometry.cube_shape() {
            *out = RdaCube::zeros(geometry);
        }
        let (_, d, a) = geometry.cube_shape();
        let offset = match &self.cubes {
            CubeStore::Npy { offset } => *offset,
            CubeStore::Index { index, reader } => {
                let path = index.cube_path(t).unwrap_or_else(|| self.dir.join(CUBE_INDEX_FILE));
                let Some(reader) = reader else {
                    return Err(npy_err(
                        &self.dir.join(CUBE_INDEX_FILE),
                        format!(
                            "frame {t}: the cubes of this scene are `{}` files ({}); open it with a reader for that \
                             format (`SceneReader::open_with`, e.g. radar_ogm_radelft::MatCubes; the radar-ogm CLI does)",
                            index.format,
                            path.display()
                        ),
                    ));
                };
                return reader.read_cube_into(&path, geometry, out);
            }
        };
        let dst = out.as_slice_mut();
        let path = self.dir.join("cubes.npy");
        let mut f = File::open(&path).map_err(io_err(&path))?;
        f.seek(SeekFrom::Start(offset + (t * dst.len() * 4) as u64)).map_err(io_err(&path))?;
        // Little-endian f32 through a fixed stack buffer: no per-frame heap allocation.
        let mut bytes = [0u8; 1 << 16];
        for chunk in dst.chunks_mut(bytes.len() / 4) {
            // chunk.len() ≤ bytes.len() / 4 by the chunking above.
            let raw = bytes.get_mut(..chunk.len() * 4).ok_or_else(|| npy_err(&path, "internal: read buffer size"))?;
            f.read_exact(raw).map_err(|_| npy_err(&path, format!("truncated: frame {t} is incomplete")))?;
            npy::decode_slice(&path, raw, false, chunk)?;
        }
        if let Some((i, v)) = dst.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v >= 0.0)) {
            return Err(npy_err(
                &path,
                format!(
                    "frame {t}: RdaCube magnitude (must be finite and ≥ 0): value {v} at (range {}, doppler {}, azimuth {})",
                    i / (d * a),
                    (i / a) % d,
                    i % a
                ),
            ));
        }
        Ok(())
    }

    /// The saved LiDAR sweep of frame `t`, if any.
    pub fn lidar(&self, t: usize) -> Result<Option<LidarSweep>> {
        let Some(&radar_time) = self.timestamps.get(t) else {
            return Err(Error::shape("scene frame index", format!("< {}", self.meta.frames), t));
        };
        let path = self.dir.join("lidar").join(format!("{t:06}.npy"));
        if !path.exists() {
            return Ok(None);
        }
        let arr: Array2<f32> = npy::read(&path)?;
        if arr.dim().1 != 4 && arr.dim().1 != 3 {
            return Err(npy_err(&path, format!("expected (N, 4) or (N, 3), found {:?}", arr.dim())));
        }
        let points: Vec<[f32; 4]> = arr
            .outer_iter()
            .map(|row| {
                let mut p = [0.0; 4];
                p.iter_mut().zip(row.iter()).for_each(|(o, &v)| *o = v);
                p
            })
            .collect();
        let cloud = PointCloud::new(points).map_err(|e| npy_err(&path, e))?;
        let timestamp = self.lidar_times.as_ref().and_then(|v| v.get(t).copied()).filter(|v| v.is_finite());
        Ok(Some(LidarSweep { timestamp: timestamp.unwrap_or(radar_time), cloud }))
    }

    /// `first_return.npy` as per-frame first returns.
    pub fn first_returns(&self) -> Result<Vec<FirstReturn>> {
        let path = self.dir.join("first_return.npy");
        let arr: Array2<i16> = npy::read(&path)?;
        let (r, a) = self.meta.geometry.grid_shape();
        if arr.dim() != (self.meta.frames, a) {
            return Err(npy_err(&path, format!("shape {:?}, expected ({}, {a})", arr.dim(), self.meta.frames)));
        }
        arr.outer_iter()
            .enumerate()
            .map(|(t, row)| {
                FirstReturn::from_i16(&row.to_vec(), r).map_err(|e| npy_err(&path, format!("frame {t}: {e}")))
            })
            .collect()
    }

    /// `valid_mask.npy`.
    pub fn valid_mask(&self) -> Result<ValidMask> {
        let path = self.dir.join("valid_mask.npy");
        let arr: Array2<u8> = npy::read(&path)?;
        let m = ValidMask::from_u8(&arr).map_err(|e| npy_err(&path, e))?;
        m.check_dim(&path.display().to_string(), self.meta.geometry.grid_shape())?;
        Ok(m)
    }

    /// Radar extrinsic (vehicle ← radar).
    pub fn radar_extrinsic_pose(&self) -> Result<Isometry3<f64>> {
        row_to_pose(&self.meta.radar_extrinsic, "scene.json radar_extrinsic")
    }
    /// LiDAR extrinsic (vehicle ← LiDAR).
    pub fn lidar_extrinsic_pose(&self) -> Result<Isometry3<f64>> {
        row_to_pose(&self.meta.lidar_extrinsic, "scene.json lidar_extrinsic")
    }
}

impl FrameSource for SceneReader {
    fn name(&self) -> &str {
        &self.meta.name
    }
    fn geometry(&self) -> &PolarGeometry {
        &self.meta.geometry
    }
    fn next_frame_into(&mut self, frame: &mut SensorFrame) -> Result<bool> {
        if self.cursor >= self.meta.frames {
            return Ok(false);
        }
        let t = self.cursor;
        // Advance first: a corrupt frame is an error for this frame only (FrameSource contract).
        self.cursor += 1;
        frame.index = t;
        frame.timestamp = self
            .timestamps
            .get(t)
            .copied()
            .ok_or_else(|| Error::shape("timestamps.npy entries", format!("> frame {t}"), self.timestamps.len()))?;
        self.cube_into(t, frame.radar.reuse_cube(&self.meta.geometry))?;
        frame.lidar = self.lidar(t)?;
        Ok(true)
    }
    fn odometry(&self) -> &OdometryTrack {
        &self.odometry
    }
    fn radar_extrinsic(&self) -> Isometry3<f64> {
        self.radar_extrinsic_pose().unwrap_or_else(|_| Isometry3::identity())
    }
    fn lidar_extrinsic(&self) -> Isometry3<f64> {
        self.lidar_extrinsic_pose().unwrap_or_else(|_| Isometry3::identity())
    }
    fn len_hint(&self) -> Option<usize> {
        Some(self.meta.frames)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn round_trip_scene_folder() {
        let dir = std::env::temp_dir().join(format!("radar-ogm-dataset-{}", std::process::id()));
        let g = PolarGeometry::compact();
        let mut meta = SceneMeta::new("unit", g.clone(), 3);
        meta.radar_extrinsic = pose_to_row(&Isometry3::translation(3.5, 0.0, 0.6));
        let mut w = SceneWriter::create(&dir, meta).unwrap();
        for t in 0..2 {
            let mut c = RdaCube::zeros(&g);
            c.view_mut()[[t, 1, 2]] = 5.0 + t as f32;
            let pose = Isometry3::new(Vector3::new(t as f64, 0.0, 0.0), Vector3::new(0.0, 0.0, 0.1 * t as f64));
            w.push_frame(&c, 0.1 * t as f64, &pose).unwrap();
        }
        w.push_lidar(1, &LidarSweep { timestamp: 0.12, cloud: PointCloud::new(vec![[1.0, 2.0, 3.0, 0.5]]).unwrap() })
            .unwrap();
        assert!(w.push_frame(&RdaCube::zeros(&g), 0.05, &Isometry3::identity()).is_err());
        let meta = w.finish().unwrap();
        assert_eq!(meta.frames, 2, "header fixed to the frames actually written");
        let fr = vec![FirstReturn::new(vec![5; 64], 128).unwrap(), FirstReturn::all_no_hit(64, 128)];
        write_labels(&dir, &fr, &ValidMask::from_geometry(&g)).unwrap();

        let mut r = SceneReader::open(&dir).unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r.cube(1).unwrap().view()[[1, 1, 2]], 6.0);
        assert!(r.cube(2).is_err());
        assert_eq!(r.first_returns().unwrap(), fr);
        assert_eq!(r.valid_mask().unwrap(), ValidMask::from_geometry(&g));
        assert!((r.radar_extrinsic().translation.x - 3.5).abs() < 1e-12);
        let f0 = r.next_frame().unwrap().unwrap();
        assert!(f0.lidar.is_none());
        let f1 = r.next_frame().unwrap().unwrap();
        let sweep = f1.lidar.unwrap();
        assert_eq!(sweep.timestamp, 0.12);
        assert_eq!(sweep.cloud.points[0], [1.0, 2.0, 3.0, 0.5]);
        assert!(r.next_frame().unwrap().is_none());
        assert!((r.poses()[1].rotation.angle() - 0.1).abs() < 1e-12);
        let h = npy::read_header(&dir.join("cubes.npy")).unwrap();
        assert_eq!(h.shape, vec![2, 128, 32, 64]);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn bad_folder_is_a_typed_error() {
        assert!(matches!(SceneReader::open("/nonexistent/scene"), Err(Error::Io { .. })));
    }

    #[test]
    fn fortran_order_poses_and_truncated_cubes() {
        let dir = tempfile::tempdir().unwrap();
        let g = PolarGeometry::compact();
        let mut w = SceneWriter::create(dir.path(), SceneMeta::new("s", g.clone(), 2)).unwrap();
        let cube = RdaCube::zeros(&g);
        for t in 0..2 {
            let pose = Isometry3::translation(t as f64, 0.0, 0.0);
            w.push_frame(&cube, t as f64 * 0.1, &pose).unwrap();
        }
        w.finish().unwrap();
        // numpy's np.asfortranarray(poses) saved with np.save: must be read, not refused.
        let poses_path = dir.path().join("poses.npy");
        let poses: Array2<f64> = npy::read(&poses_path).unwrap();
        let opts = npy::WriteOptions { fortran_order: true, big_endian: false };
        npy::write_with(&poses_path, &poses, opts).unwrap();
        let r = SceneReader::open(dir.path()).unwrap();
        assert_eq!(r.poses()[1].translation.vector.x, 1.0);
        // A truncated cubes.npy is refused at open, naming the file.
        let cubes = dir.path().join("cubes.npy");
        let bytes = std::fs::read(&cubes).unwrap();
        std::fs::write(&cubes, &bytes[..bytes.len() - 4]).unwrap();
        let e = SceneReader::open(dir.path()).err().unwrap().to_string();
        assert!(e.contains("cubes.npy") && e.contains("truncated"), "{e}");
    }

    #[test]
    fn scene_json_with_an_unknown_field_is_refused() {
        let meta = SceneMeta::new("s", PolarGeometry::compact(), 3);
        let mut json = serde_json::to_value(&meta).unwrap();
        assert_eq!(serde_json::from_value::<SceneMeta>(json.clone()).unwrap(), meta);
        json["frame_count"] = 3.into();
        let e = serde_json::from_value::<SceneMeta>(json).unwrap_err().to_string();
        assert!(e.contains("unknown field `frame_count`"), "{e}");
    }
}
