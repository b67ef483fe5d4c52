//! Reader of TI MMWCAS 4-chip cascade raw captures (the RaDelft `RawData` folders), per
//! `radelft.md` §1 (the devkit's `read_ADC_bin_TDA2_separateFiles.m`, `getBinFileNames_withIdx.m`,
//! `getUniqueFileIdx.m`, `getValidNumFrames.m`, `Load_and_Calibrate_Frame.m`).
//!
//! # Files
//!
//! A capture folder holds, per **capture index** `IDX` (printed `%04d`), one data file and one
//! index file per radar chip: names containing `master`, `slave1`, `slave2`, `slave3`, ending
//! `_IDX_data.bin` and `_IDX_idx.bin` (e.g. `master_0000_data.bin`, `master_0000_idx.bin`). The
//! index is the number between the first and second underscore of the name and must equal the
//! one before `_data.bin`. Capture indices are read in ascending order; every device must have
//! the same set of indices.
//!
//! The number of valid frames of a capture index is the **4th uint32 of the master `_idx.bin`
//! header**, little-endian (the byte order of the TDA2 capture and of MATLAB's `fread` on x86),
//! i.e. bytes 12..16; the slaves' index files must exist but are not read (the devkit reads only
//! the master's). A data file must hold a whole number of frames and at least the valid ones.
//!
//! **Frame 1 of every capture file is skipped** (the devkit's "due to TDA2"); output frames are
//! numbered consecutively across capture files: with V₁, V₂, … valid frames, output frame
//! k = 0 … V₁−2 is file frame k+1 (0-based) of the first index, k = V₁−1 … V₁+V₂−3 the second's,
//! and so on. (The devkit numbers the same frames from 1: its `Pow_Frame_<k+1>`.)
//!
//! # Frame layout
//!
//! With N samples per chirp, T TX slots, L chirp loops from the [`SensorConfig`] (RaDelft: 256,
//! 12, 128) and 4 RX per device, one frame of one device is N·T·L·4·2 little-endian int16
//! (two's complement; RaDelft 6 291 456 bytes); file frame f (0-based) starts at byte
//! f·N·T·L·16. Memory order inside a frame, fastest first: I/Q, RX (4), sample (N), TX slot
//! (T), loop (L). So I of (sample n, loop l, TX slot t, device RX r) is at byte
//!
//! ```text
//! 4·(r + 4·(n + N·(t + T·l)))      and Q two bytes later   (see [`sample_byte_offset`])
//! ```
//!
//! Devices are concatenated into the device-order RX g = 4·device + r (0-based): master → RX
//! 1–4, slave1 → 5–8, slave2 → 9–12, slave3 → 13–16 (1-based). Calibration (below), if any, is
//! applied in this device order. Then the RX axis is reordered by
//! `TI_Cascade_RX_ID = [13 14 15 16 1 2 3 4 9 10 11 12 5 6 7 8]` ([`TI_CASCADE_RX_ID`]): new RX k
//! takes device-order RX `TI_Cascade_RX_ID(k)`. The result fills an [`AdcFrame`]
//! (samples, loops, channels) with channel v = 16·t + k (0-based), the order of
//! [`crate::adc_file::read_adc_npy`] and the `radar-ogm-frontend` plugin's `CascadeFrontend`. Samples are the raw ADC counts as
//! f32 (no scaling).
//!
//! # Calibration (optional)
//!
//! The devkit's `calibrateResults_sen_calib.mat` is MAT v7.3 (HDF5), which this crate does not
//! read; convert it once to a JSON object with these fields (the devkit's names):
//!
//! ```json
//! {
//!   "RangeMat":   [[161.2, 161.9, ...], ...],     // TX id rows (12) × device-order RX (16), f64:
//!                                                 // peak bin on the 5×-interpolated range FFT
//!   "PeakValMat": [[[re, im], [re, im], ...], ...],// same shape, complex peak values
//!   "Sampling_Rate_sps": 12e6,                    // f_s of the calibration capture, samples/s
//!   "Slope_MHzperus": 35.003,                     // chirp slope of the calibration capture, MHz/µs
//!   "TxToEnable": [12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1],  // 1-based TX id of each TX slot
//!   "calibrationInterp": 5                        // optional, default 5: range-FFT interpolation
//! }
//! ```
//!
//! (e.g. with h5py: `RangeMat`, `PeakValMat` from `calibResult`, transposed to TX × RX; TI's
//! `params` give `TxToEnable`.) For TX slot t with TX id `TxToEnable(t)`, reference TX
//! `TxToEnable(1)`, reference RX 1 and each device-order RX r (1-based indices as in §1):
//!
//! 1. frequency: δ = (RangeMat(tx, r) − RangeMat(ref, 1))·(f_s,calib/f_s)·(S/S_calib), with f_s
//!    and S the sensor's; ω = 2π·δ/(N·calibrationInterp) (RaDelft: 256·5); sample n (0-based) is
//!    multiplied by exp(−j·ω·n);
//! 2. phase: multiplied by PeakValMat(ref, 1)/PeakValMat(tx, r) normalised to unit magnitude
//!    (`phaseCalibOnly = 1`: no amplitude calibration).
//!
//! The product of both is tabulated once per (TX slot, device RX, sample) when the calibration
//! is attached ([`TiCapture::with_calibration`]) and applied before the RX reorder.
//!
//! ```no_run
//! use radar_ogm::{AdcFrame, SensorConfig};
//! use radar_ogm_radelft::ti::{TiCalibration, TiCapture};
//!
//! let sensor = SensorConfig::radelft();
//! let cal = TiCalibration::from_json_file(std::path::Path::new("calib.json"))?;
//! let mut capture = TiCapture::open(std::path::Path::new("Scene1/RawData"), &sensor)?.with_calibration(&cal)?;
//! let mut adc = AdcFrame::zeros(&sensor); // reused for every frame
//! for k in 0..capture.frames() {
//!     capture.read_frame(k, &mut adc)?;
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![allow(
    clippy::indexing_slicing,
    reason = "calibration tables are validated against the sensor (`TiCalibration::validate`: 12 TX × 16 RX, TX ids 1..=12) before use, device indices are < 4 (the MMWCAS's fixed device count), and raw samples are read from buffers sized by the checked chirp layout"
)]

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use ndarray::Array3;
use num_complex::{Complex32, Complex64};
use serde::{Deserialize, Serialize};

use radar_ogm::{AdcFrame, SensorConfig};

use crate::error::RadelftError;

/// The four radar chips of the cascade, in device-concatenation order (master → RX 1–4, …).
pub const DEVICES: [&str; 4] = ["master", "slave1", "slave2", "slave3"];
/// Receivers per radar chip.
pub const RX_PER_DEVICE: usize = 4;
/// Receivers of the cascade (4 devices × 4).
pub const RX_COUNT: usize = DEVICES.len() * RX_PER_DEVICE;
/// `TI_Cascade_RX_ID` (`module_param.m`), 1-based: new RX k (0-based position) takes the
/// device-order RX `TI_CASCADE_RX_ID[k]`.
pub const TI_CASCADE_RX_ID: [usize; RX_COUNT] = [13, 14, 15, 16, 1, 2, 3, 4, 9, 10, 11, 12, 5, 6, 7, 8];
/// Bytes of the `_idx.bin` header needed to read the valid-frame count (4th uint32).
pub const IDX_HEADER_BYTES: u64 = 16;
/// Default range-FFT interpolation factor of the calibration (`calibrationInterp`).
pub const DEFAULT_CALIBRATION_INTERP: f64 = 5.0;

/// Bytes of one frame of one device: N samples · T TX slots · L loops · 4 RX · 2 (I/Q) · 2 bytes.
pub fn frame_bytes_per_device(sensor: &SensorConfig) -> u64 {
    (sensor.samples_per_chirp * sensor.tx_slots() * sensor.chirp_loops * RX_PER_DEVICE * 4) as u64
}

/// Byte offset, within one device frame, of the I value of (sample n, loop l, TX slot t,
/// device RX r ∈ 0..4), all 0-based: 4·(r + 4·(n + N·(t + T·l))). Q follows at +2.
pub fn sample_byte_offset(sensor: &SensorConfig, n: usize, l: usize, t: usize, r: usize) -> u64 {
    let (n_s, n_t) = (sensor.samples_per_chirp as u64, sensor.tx_slots() as u64);
    4 * (r as u64 + RX_PER_DEVICE as u64 * (n as u64 + n_s * (t as u64 + n_t * l as u64)))
}

/// Reorder map: device-order RX g (0-based) → output RX k (0-based) with
/// `TI_CASCADE_RX_ID[k] = g + 1`.
pub fn device_rx_to_output() -> [usize; RX_COUNT] {
    let mut map = [0usize; RX_COUNT];
    for (k, &id) in TI_CASCADE_RX_ID.iter().enumerate() {
        map[id - 1] = k;
    }
    map
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RadelftError + '_ {
    move |source| RadelftError::Io { path: path.to_path_buf(), source }
}

fn check_sensor(sensor: &SensorConfig) -> Result<(), RadelftError> {
    sensor.validate()?;
    if sensor.rx_count() != RX_COUNT {
        return Err(RadelftError::params(
            "virtual_array.rx_azimuth",
            format!(
                "a TI MMWCAS cascade capture has {} devices × {RX_PER_DEVICE} RX = {RX_COUNT} receivers; sensor `{}` has {}",
                DEVICES.len(),
                sensor.name,
                sensor.rx_count()
            ),
        ));
    }
    if frame_bytes_per_device(sensor) == 0 {
        return Err(RadelftError::params("virtual_array.tx_azimuth", "a TI capture needs at least one TX slot"));
    }
    Ok(())
}

fn default_interp() -> f64 {
    DEFAULT_CALIBRATION_INTERP
}

/// The devkit's cascade calibration (`calibResult` of `calibrateResults_sen_calib.mat` plus
/// `TxToEnable`), as JSON (format in the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TiCalibration {
    /// `RangeMat`: rows = TX id (1-based id − 1), columns = device-order RX (16); peak positions
    /// on the `calibrationInterp`× interpolated range FFT, bins.
    #[serde(rename = "RangeMat")]
    pub range_mat: Vec<Vec<f64>>,
    /// `PeakValMat`: same shape, complex peak values as `[re, im]`.
    #[serde(rename = "PeakValMat")]
    pub peak_val_mat: Vec<Vec<[f64; 2]>>,
    /// `Sampling_Rate_sps` of the calibration capture, samples/s.
    #[serde(rename = "Sampling_Rate_sps")]
    pub sampling_rate_sps: f64,
    /// `Slope_MHzperus` of the calibration capture, MHz/µs.
    #[serde(rename = "Slope_MHzperus")]
    pub slope_mhz_per_us: f64,
    /// `TxToEnable`: the 1-based TX id of each TX slot, in transmission order.
    #[serde(rename = "TxToEnable")]
    pub tx_to_enable: Vec<usize>,
    /// `calibrationInterp`: range-FFT interpolation factor of `RangeMat` (default 5).
    #[serde(rename = "calibrationInterp", default = "default_interp")]
    pub calibration_interp: f64,
}

impl TiCalibration {
    /// Parse the JSON text of a calibration; `path` only names the source in errors.
    pub fn from_json_str(text: &str, path: &Path) -> Result<Self, RadelftError> {
        radar_ogm::json::from_str_field(text).map_err(|(field, e)| RadelftError::Calibration {
            path: path.to_path_buf(),
            field: if field.is_empty() { "<json>".into() } else { field },
            reason: e.to_string(),
        })
    }

    /// Read a calibration JSON file.
    pub fn from_json_file(path: &Path) -> Result<Self, RadelftError> {
        let text = std::fs::read_to_string(path).map_err(io_err(path))?;
        Self::from_json_str(&text, path)
    }

    /// Check the calibration against a sensor: `TxToEnable` has one id per TX slot, ids index
    /// `RangeMat` rows, both matrices are rows × 16 with finite entries, the peak values used
    /// are non-zero, rates and slopes positive. `path` names the source in errors.
    pub fn validate(&self, sensor: &SensorConfig, path: &Path) -> Result<(), RadelftError> {
        let bad = |field: &str, reason: String| RadelftError::Calibration {
            path: path.to_path_buf(),
            field: field.into(),
            reason,
        };
        for (field, v) in [
            ("Sampling_Rate_sps", self.sampling_rate_sps),
            ("Slope_MHzperus", self.slope_mhz_per_us),
            ("calibrationInterp", self.calibration_interp),
        ] {
            if let Err(radar_ogm::Error::InvalidParams { reason, .. }) = radar_ogm::check::positive(field, v) {
                return Err(bad(field, reason));
            }
        }
        let rows = self.range_mat.len();
        if rows == 0 {
            return Err(bad("RangeMat", "no rows".into()));
        }
        if self.peak_val_mat.len() != rows {
            return Err(bad("PeakValMat", format!("{} rows, RangeMat has {rows}", self.peak_val_mat.len())));
        }
        for (i, (rm, pv)) in self.range_mat.iter().zip(&self.peak_val_mat).enumerate() {
            if rm.len() != RX_COUNT {
                return Err(bad("RangeMat", format!("row {i} has {} columns, expected {RX_COUNT} RX", rm.len())));
            }
            if pv.len() != RX_COUNT {
                return Err(bad("PeakValMat", format!("row {i} has {} columns, expected {RX_COUNT} RX", pv.len())));
            }
            if let Some(j) = rm.iter().position(|x| !x.is_finite()) {
                return Err(bad("RangeMat", format!("entry ({i}, {j}) is not finite")));
            }
            if let Some(j) = pv.iter().position(|x| !(x[0].is_finite() && x[1].is_finite())) {
                return Err(bad("PeakValMat", format!("entry ({i}, {j}) is not finite")));
            }
        }
        if self.tx_to_enable.len() != sensor.tx_slots() {
            return Err(bad(
                "TxToEnable",
                format!(
                    "{} TX ids, sensor `{}` has {} TX slots",
                    self.tx_to_enable.len(),
                    sensor.name,
                    sensor.tx_slots()
                ),
            ));
        }
        if let Some((t, &id)) = self.tx_to_enable.iter().enumerate().find(|(_, &id)| id == 0 || id > rows) {
            return Err(bad("TxToEnable", format!("slot {t}: TX id {id} is outside 1..={rows} (RangeMat rows)")));
        }
        for &id in &self.tx_to_enable {
            if let Some(j) = self.peak_val_mat[id - 1].iter().position(|x| x[0] == 0.0 && x[1] == 0.0) {
                return Err(bad(
                    "PeakValMat",
                    format!("entry (TX id {id}, RX {}) is zero: no phase to divide by", j + 1),
                ));
            }
        }
        Ok(())
    }

    /// The per-sample correction factors, index `(t·16 + g)·N + n` for TX slot t, device-order
    /// RX g (0-based, before the reorder) and sample n: exp(−j·ω(t,g)·n) · P(ref,1)/P(tx,g)
    /// normalised to unit magnitude (module docs). Validates first.
    pub fn correction_table(&self, sensor: &SensorConfig) -> Result<Vec<Complex32>, RadelftError> {
        self.validate(sensor, Path::new("<calibration>"))?;
        let n_s = sensor.samples_per_chirp;
        let tx_ref = self.tx_to_enable[0] - 1;
        // δ scales from the calibration capture's f_s and slope to this capture's:
        // bins ∝ beat frequency / f_s, beat frequency ∝ slope.
        let scale = (self.sampling_rate_sps / sensor.sample_rate_hz)
            * (sensor.chirp_slope_hz_per_s / (self.slope_mhz_per_us * 1e12));
        let p_ref = Complex64::new(self.peak_val_mat[tx_ref][0][0], self.peak_val_mat[tx_ref][0][1]);
        let mut table = Vec::with_capacity(sensor.tx_slots() * RX_COUNT * n_s);
        for &id in &self.tx_to_enable {
            let tx = id - 1;
            for g in 0..RX_COUNT {
                let delta = (self.range_mat[tx][g] - self.range_mat[tx_ref][0]) * scale;
                let omega = 2.0 * std::f64::consts::PI * delta / (n_s as f64 * self.calibration_interp);
                let p = Complex64::new(self.peak_val_mat[tx][g][0], self.peak_val_mat[tx][g][1]);
                let ratio = p_ref / p;
                let phase = ratio / ratio.norm();
                for n in 0..n_s {
                    let c = phase * Complex64::from_polar(1.0, -omega * n as f64);
                    table.push(Complex32::new(c.re as f32, c.im as f32));
                }
            }
        }
        Ok(table)
    }
}

/// One capture index of a capture folder.
#[derive(Debug)]
pub struct TiCaptureFile {
    /// The capture index (the `%04d` number in the names).
    pub index: u32,
    /// Valid frames declared by the master `_idx.bin` (frame 1 of them is skipped on output).
    pub valid_frames: u64,
    /// Data files, [`DEVICES`] order.
    pub data_paths: [PathBuf; 4],
    /// The master index file.
    pub master_idx_path: PathBuf,
    files: [File; 4],
}

impl TiCaptureFile {
    /// Output frames this capture index contributes (valid frames less the skipped first one).
    pub fn output_frames(&self) -> usize {
        self.valid_frames.saturating_sub(1) as usize
    }
}

/// An opened TI MMWCAS cascade capture folder: every frame of every capture index, frame 1 of
/// each skipped, numbered consecutively from 0 (module docs).
#[derive(Debug)]
pub struct TiCapture {
    dir: PathBuf,
    sensor: SensorConfig,
    frame_bytes: u64,
    captures: Vec<TiCaptureFile>,
    /// First output frame of each capture index.
    starts: Vec<usize>,
    total: usize,
    /// One device frame of raw bytes, reused for every read.
    buf: Vec<u8>,
    /// Device-order RX → output RX.
    rx_out: [usize; RX_COUNT],
    correction: Option<Vec<Complex32>>,
}

/// Per device ([`DEVICES`] order): capture index → data file.
type DeviceFiles = [BTreeMap<u32, PathBuf>; 4];

fn scan_folder(dir: &Path) -> Result<DeviceFiles, RadelftError> {
    let mut found: DeviceFiles = Default::default();
    for entry in std::fs::read_dir(dir).map_err(io_err(dir))? {
        let entry = entry.map_err(io_err(dir))?;
        let path = entry.path();
        let Some(name) = path.file_name().and_then(|n| n.to_str()).map(str::to_owned) else { continue };
        if !name.ends_with("_data.bin") {
            continue;
        }
        let devices: Vec<usize> = (0..DEVICES.len()).filter(|&d| name.contains(DEVICES[d])).collect();
        let d = match devices.as_slice() {
            [] => continue,
            [d] => *d,
            _ => {
                return Err(RadelftError::TiBadFileName {
                    path,
                    reason: "the name contains more than one device name (master, slave1, slave2, slave3)".into(),
                })
            }
        };
        let idx_str = name.split('_').nth(1).unwrap_or("");
        if idx_str.is_empty() || !idx_str.bytes().all(|b| b.is_ascii_digit()) {
            return Err(RadelftError::TiBadFileName {
                path,
                reason: format!(
                    "the text between the first and second underscore, `{idx_str}`, is not a capture index"
                ),
            });
        }
        if !name.ends_with(&format!("_{idx_str}_data.bin")) {
            return Err(RadelftError::TiBadFileName {
                path,
                reason: format!(
                    "capture index `{idx_str}` (between the first and second underscore) does not match the `_<idx>_data.bin` ending"
                ),
            });
        }
        let idx: u32 = idx_str.parse().map_err(|_| RadelftError::TiBadFileName {
            path: path.clone(),
            reason: format!("capture index `{idx_str}` is too large"),
        })?;
        if let Some(other) = found[d].insert(idx, path.clone()) {
            return Err(RadelftError::TiBadFileName {
                path,
                reason: format!("{} also has {} capture index {idx:04}: {}", DEVICES[d], DEVICES[d], other.display()),
            });
        }
    }
    Ok(found)
}

fn list_indices(map: &BTreeMap<u32, PathBuf>) -> String {
    let v: Vec<String> = map.keys().map(|i| format!("{i:04}")).collect();
    format!("[{}]", v.join(", "))
}

fn idx_path_of(data_path: &Path) -> PathBuf {
    let name = data_path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let stem = name.strip_suffix("_data.bin").unwrap_or(name);
    data_path.with_file_name(format!("{stem}_idx.bin"))
}

/// The valid-frame count: the 4th little-endian uint32 of the header.
fn read_valid_frames(path: &Path) -> Result<u64, RadelftError> {
    let file = File::open(path).map_err(io_err(path))?;
    let mut head = Vec::with_capacity(IDX_HEADER_BYTES as usize);
    file.take(IDX_HEADER_BYTES).read_to_end(&mut head).map_err(io_err(path))?;
    if (head.len() as u64) < IDX_HEADER_BYTES {
        return Err(RadelftError::TiIdxHeaderTooShort {
            path: path.to_path_buf(),
            bytes: head.len() as u64,
            needed: IDX_HEADER_BYTES,
        });
    }
    Ok(u32::from_le_bytes([head[12], head[13], head[14], head[15]]) as u64)
}

impl TiCapture {
    /// Open a capture folder for `sensor` (which must have 16 RX; sizes N, L, T come from it).
    /// Checks every file named in the module docs; reads no sample data.
    pub fn open(dir: &Path, sensor: &SensorConfig) -> Result<Self, RadelftError> {
        check_sensor(sensor)?;
        let found = scan_folder(dir)?;
        if found[0].is_empty() {
            return Err(RadelftError::TiMissingFile {
                dir: dir.to_path_buf(),
                device: DEVICES[0].into(),
                index: None,
                what: "data file `*master*_<idx>_data.bin`".into(),
            });
        }
        for d in 1..DEVICES.len() {
            if found[d].keys().eq(found[0].keys()) {
                continue;
            }
            // A device lacking some of the master's indices (and no others) misses files; any extra index is a mismatch.
            if let Some(&idx) = found[0].keys().find(|i| !found[d].contains_key(i)) {
                if found[d].keys().all(|i| found[0].contains_key(i)) {
                    return Err(RadelftError::TiMissingFile {
                        dir: dir.to_path_buf(),
                        device: DEVICES[d].into(),
                        index: Some(format!("{idx:04}")),
                        what: format!("data file `*{}*_{idx:04}_data.bin`", DEVICES[d]),
                    });
                }
            }
            return Err(RadelftError::TiMismatchedIndices {
                dir: dir.to_path_buf(),
                device: DEVICES[d].into(),
                master: list_indices(&found[0]),
                found: list_indices(&found[d]),
            });
        }
        let frame_bytes = frame_bytes_per_device(sensor);
        let layout = format!(
            "{} samples × {} TX slots × {} loops × {RX_PER_DEVICE} RX × I/Q int16 per device frame (sensor `{}`)",
            sensor.samples_per_chirp,
            sensor.tx_slots(),
            sensor.chirp_loops,
            sensor.name
        );
        let mut captures = Vec::with_capacity(found[0].len());
        for &idx in found[0].keys() {
            let data_paths: [PathBuf; 4] = std::array::from_fn(|d| found[d][&idx].clone());
            for (d, p) in data_paths.iter().enumerate() {
                let ip = idx_path_of(p);
                if !ip.is_file() {
                    return Err(RadelftError::TiMissingFile {
                        dir: dir.to_path_buf(),
                        device: DEVICES[d].into(),
                        index: Some(format!("{idx:04}")),
                        what: format!("index file {}", ip.display()),
                    });
                }
            }
            let master_idx_path = idx_path_of(&data_paths[0]);
            let valid_frames = read_valid_frames(&master_idx_path)?;
            let mut files = Vec::with_capacity(4);
            for p in &data_paths {
                let file = File::open(p).map_err(io_err(p))?;
                let file_bytes = file.metadata().map_err(io_err(p))?.len();
                if file_bytes % frame_bytes != 0 {
                    return Err(RadelftError::TiPartialFrame {
                        path: p.clone(),
                        file_bytes,
                        frame_bytes,
                        what: layout.clone(),
                    });
                }
                if file_bytes / frame_bytes < valid_frames {
                    return Err(RadelftError::TiTooFewFrames {
                        path: p.clone(),
                        frames_in_file: file_bytes / frame_bytes,
                        valid_frames,
                        idx_path: master_idx_path.clone(),
                    });
                }
                files.push(file);
            }
            let files: [File; 4] = files.try_into().map_err(|_| RadelftError::params("ti", "internal: not 4 files"))?;
            captures.push(TiCaptureFile { index: idx, valid_frames, data_paths, master_idx_path, files });
        }
        let mut starts = Vec::with_capacity(captures.len());
        let mut total = 0usize;
        for c in &captures {
            starts.push(total);
            total += c.output_frames();
        }
        Ok(TiCapture {
            dir: dir.to_path_buf(),
            sensor: sensor.clone(),
            frame_bytes,
            captures,
            starts,
            total,
            buf: vec![0u8; frame_bytes as usize],
            rx_out: device_rx_to_output(),
            correction: None,
        })
    }

    /// Attach the frequency and phase calibration (validated against the sensor); it is
    /// tabulated once here and applied to every frame read afterwards.
    pub fn with_calibration(mut self, cal: &TiCalibration) -> Result<Self, RadelftError> {
        self.correction = Some(cal.correction_table(&self.sensor)?);
        Ok(self)
    }

    /// Output frames in the capture (valid frames of every index, less one each).
    pub fn frames(&self) -> usize {
        self.total
    }

    /// The capture folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The sensor the capture is read for.
    pub fn sensor(&self) -> &SensorConfig {
        &self.sensor
    }

    /// The capture indices, in reading order.
    pub fn captures(&self) -> &[TiCaptureFile] {
        &self.captures
    }

    /// Whether a calibration is attached.
    pub fn is_calibrated(&self) -> bool {
        self.correction.is_some()
    }

    /// Where output frame `k` (0-based) comes from: (position in [`Self::captures`], 0-based
    /// frame in its data files, ≥ 1 because file frame 0 is skipped).
    pub fn locate(&self, k: usize) -> Result<(usize, u64), RadelftError> {
        if k >= self.total {
            return Err(RadelftError::FrameOutOfRange { index: k, frames: self.total });
        }
        // The last capture starting at or before k that contributes frames.
        let c = (0..self.captures.len())
            .rev()
            .find(|&c| self.starts[c] <= k && self.captures[c].output_frames() > 0)
            .ok_or(RadelftError::FrameOutOfRange { index: k, frames: self.total })?;
        Ok((c, (k - self.starts[c]) as u64 + 1))
    }

    /// Read output frame `k` (0-based) into `out` (shape (samples, loops, 16·T) of the sensor),
    /// calibrated if a calibration is attached. Reuses one byte buffer; no allocation, except
    /// once if `out` is not in standard (C) layout.
    pub fn read_frame(&mut self, k: usize, out: &mut AdcFrame) -> Result<(), RadelftError> {
        let (c, file_frame) = self.locate(k)?;
        out.check_shape(&self.sensor)?;
        if !out.data.is_standard_layout() {
            out.data = Array3::zeros(out.data.dim());
        }
        let (n_s, n_l, n_t) = (self.sensor.samples_per_chirp, self.sensor.chirp_loops, self.sensor.tx_slots());
        let n_v = RX_COUNT * n_t;
        let offset = file_frame * self.frame_bytes;
        let TiCapture { captures, buf, rx_out, correction, .. } = self;
        let dst = out.data.as_slice_mut().ok_or_else(|| RadelftError::params("ti", "internal: layout"))?;
        for d in 0..DEVICES.len() {
            let TiCaptureFile { data_paths, files, .. } = &mut captures[c];
            let (path, file) = (&data_paths[d], &mut files[d]);
            file.seek(SeekFrom::Start(offset)).map_err(io_err(path))?;
            file.read_exact(buf).map_err(io_err(path))?;
            decode_device(buf, d, (n_s, n_l, n_t, n_v), rx_out, correction.as_deref(), dst);
        }
        Ok(())
    }
}

/// Decode one device frame into the (samples, loops, channels) C-order slice `dst`.
fn decode_device(
    buf: &[u8],
    device: usize,
    (n_s, n_l, n_t, n_v): (usize, usize, usize, usize),
    rx_out: &[usize; RX_COUNT],
    correction: Option<&[Complex32]>,
    dst: &mut [Complex32],
) {
    let mut src = buf.chunks_exact(4);
    // Memory order: I/Q, RX, sample, TX slot, loop (fastest first).
    for l in 0..n_l {
        for t in 0..n_t {
            for n in 0..n_s {
                let out_base = (n * n_l + l) * n_v + RX_COUNT * t;
                for r in 0..RX_PER_DEVICE {
                    let Some(b) = src.next() else { return };
                    let g = RX_PER_DEVICE * device + r;
                    let x = Complex32::new(
                        i16::from_le_bytes([b[0], b[1]]) as f32,
                        i16::from_le_bytes([b[2], b[3]]) as f32,
                    );
                    let x = match correction {
                        Some(table) => x * table[(t * RX_COUNT + g) * n_s + n],
                        None => x,
                    };
                    dst[out_base + rx_out[g]] = x;
                }
            }
        }
    }
}
